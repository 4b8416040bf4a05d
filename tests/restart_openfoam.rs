//! Restarts with OpenFOAM as the fluid (`--fluid openfoam`, on the box grid): a checkpoint
//! has the solver write its fields at the present time (U, p with its fixedFluxPressure
//! gradients, phi, eps, at 17 digits: every double reads back exactly) and keeps a copy of
//! that time directory beside checkpoint.bin; the restart writes the case anew, starts it
//! from the copy and goes on bit for bit:
//!
//! - native DEM + OpenFOAM: a small fluidized bed stopped and restarted ends with the time
//!   series, metrics, particles and fluid fields of the run that was never stopped (which
//!   wrote no checkpoint: writing the fields changes nothing in the solver);
//! - LIGGGHTS in-process + OpenFOAM: the same against a run that wrote its checkpoints at
//!   the same steps (LIGGGHTS redoes its setup after `read_restart`);
//! - a copy that is not the checkpoint's is refused, naming the file; so is an OpenFOAM
//!   checkpoint restarted on the native fluid, and a native one on OpenFOAM.

mod common;

use fluidize::backends::liggghts::library::RESTART_FILE;
use fluidize::backends::openfoam::fluid::RESTART_DIR;
use fluidize::engine::{self, FluidBackend, ParticleBackend, RunOptions, CHECKPOINT_FILE};
use fluidize::output::checkpoint::Checkpoint;
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use std::path::Path;

/// The small bed of tests/restart_coupled.rs (600 beads, 0.06 s), with its checkpoints every
/// `checkpoint` s when given.
fn small_bed(checkpoint: Option<&str>) -> Plan {
    let mut sets = vec![
        "particles.0.count=600".to_string(),
        "scene.duration=0.06".into(),
        "output.interval=0.005".into(),
        "coupling.forces=[\"pressure_gradient\", \"virtual_mass\", \"lift\", \"viscous\"]".into(),
    ];
    if let Some(c) = checkpoint {
        sets.push(format!("output.checkpoint_interval={c}"));
    }
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    common::plan("fluidized_bed", &sets)
}

fn opts(dir: &Path, particles: ParticleBackend) -> RunOptions {
    RunOptions {
        fluid: FluidBackend::OpenFoam,
        particles,
        ..common::quiet(dir)
    }
}

/// Stops `plan` after `k` DEM steps in `b`, restarts it there, and returns the summary.
fn stop_and_restart(plan: &Plan, k: u64, b: &Path, particles: ParticleBackend) -> Summary {
    let stopped = engine::run(
        plan,
        &RunOptions {
            stop_after_steps: Some(k),
            ..opts(b, particles)
        },
    )
    .expect("stopped run");
    assert_eq!(stopped.status, "stopped");
    assert!(b.join(RESTART_DIR).join("U").is_file(), "no copy of U");
    let s = engine::run(
        plan,
        &RunOptions {
            restart: Some(b.join(CHECKPOINT_FILE)),
            ..opts(b, particles)
        },
    )
    .expect("restarted run");
    assert_eq!(s.status, "completed");
    s
}

#[test]
fn native_dem_with_openfoam_restarts_bit_for_bit() {
    if !common::openfoam_available("native_dem_with_openfoam_restarts_bit_for_bit") {
        return;
    }
    let plan = small_bed(None);
    let f = plan.fluid.as_ref().unwrap();
    let k = f.dem_steps_per_cfd * (f.steps / 2) + f.dem_steps_per_cfd / 3;
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let sa = engine::run(&plan, &opts(a.path(), ParticleBackend::Native)).expect("run");
    let sb = stop_and_restart(&plan, k, b.path(), ParticleBackend::Native);
    common::same_series_and_metrics(a.path(), b.path(), &sa, &sb);
    // The final particles and fluid, bit for bit.
    let ca = Checkpoint::read(&a.path().join(CHECKPOINT_FILE)).unwrap();
    let cb = Checkpoint::read(&b.path().join(CHECKPOINT_FILE)).unwrap();
    for name in [
        "dem.position",
        "dem.velocity",
        "dem.shear",
        "openfoam.velocity",
        "openfoam.pressure",
        "openfoam.pressure_gradient",
        "openfoam.time",
    ] {
        assert!(
            common::section_bits(&ca, name) == common::section_bits(&cb, name),
            "{name} differs after the restart"
        );
    }

    // The copy of the fields is checked against the checkpoint.
    let c = tempfile::tempdir().unwrap();
    engine::run(
        &plan,
        &RunOptions {
            stop_after_steps: Some(k),
            ..opts(c.path(), ParticleBackend::Native)
        },
    )
    .expect("stopped run");
    let p = c.path().join(RESTART_DIR).join("p");
    let text = common::read(&p);
    std::fs::write(&p, format!("{text}// edited\n")).unwrap();
    let msg = common::refused(
        &plan,
        &RunOptions {
            restart: Some(c.path().join(CHECKPOINT_FILE)),
            ..opts(c.path(), ParticleBackend::Native)
        },
        "an edited field file",
    );
    assert!(
        msg.contains("are not the ones written with this checkpoint") && msg.contains("(p differ"),
        "{msg}"
    );
    // An OpenFOAM checkpoint on the native fluid, a native one on OpenFOAM.
    let err = common::refused(
        &plan,
        &RunOptions {
            restart: Some(b.path().join(CHECKPOINT_FILE)),
            ..common::quiet(b.path())
        },
        "an OpenFOAM checkpoint on the native fluid",
    );
    assert!(err.contains("restart it with --fluid openfoam"), "{err}");
    let d = tempfile::tempdir().unwrap();
    common::run_stopped(&plan, k, d.path());
    let err = common::refused(
        &plan,
        &RunOptions {
            restart: Some(d.path().join(CHECKPOINT_FILE)),
            ..opts(d.path(), ParticleBackend::Native)
        },
        "a native checkpoint on OpenFOAM",
    );
    assert!(
        err.contains("the checkpoint was not written by --fluid openfoam"),
        "{err}"
    );
}

#[test]
fn liggghts_with_openfoam_restarts_bit_for_bit() {
    if !common::openfoam_available("liggghts_with_openfoam_restarts_bit_for_bit") {
        return;
    }
    let Some(_lock) = common::liggghts_available("liggghts_with_openfoam_restarts_bit_for_bit")
    else {
        return;
    };
    let plan = small_bed(Some("0.03"));
    let f = plan.fluid.as_ref().unwrap();
    let k = plan.output.checkpoint_every * f.dem_steps_per_cfd;
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let sa = engine::run(&plan, &opts(a.path(), ParticleBackend::Liggghts)).expect("run");
    let sb = stop_and_restart(&plan, k, b.path(), ParticleBackend::Liggghts);
    common::same_series_and_metrics(a.path(), b.path(), &sa, &sb);
    let bytes = |d: &Path| std::fs::read(d.join(RESTART_FILE)).unwrap();
    assert!(
        bytes(a.path()) == bytes(b.path()),
        "LIGGGHTS's final state differs after the restart"
    );
}
