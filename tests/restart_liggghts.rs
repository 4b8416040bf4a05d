//! Restarts with LIGGGHTS in-process (`--particles liggghts`): a run stopped after k steps
//! and restarted from its checkpoint (fluidize's checkpoint.bin and LIGGGHTS's own
//! `write_restart` file beside it) ends bit for bit where the uninterrupted run ends that
//! writes its checkpoints at the same steps: the same time series, and the same LIGGGHTS
//! restart file at the end (every atom's position, velocity, contact history and the
//! coupling fix's arrays). Without a fluid (the packing pour) and with the native fluid
//! (the README's fluidized bed, shortened). The pair of files is checked: a restart file
//! that is not the one written with the checkpoint is refused, and so is a LIGGGHTS
//! checkpoint restarted on the native side. `--particles liggghts-files` stays refused.
//!
//! Why the uninterrupted run must write its checkpoints too: LIGGGHTS redoes its setup after
//! `read_restart`, and a setup is not neutral (src/backends/liggghts/library.rs); a run that
//! writes a checkpoint does the same setup there.

mod common;

use fluidize::backends::liggghts::library::RESTART_FILE;
use fluidize::engine::{self, ParticleBackend, RunOptions, CHECKPOINT_FILE};
use fluidize::plan::Plan;
use std::path::Path;

fn liggghts(dir: &Path) -> RunOptions {
    RunOptions {
        particles: ParticleBackend::Liggghts,
        ..common::quiet(dir)
    }
}

/// Runs `plan` uninterrupted into `a`, stopped after `k` DEM steps into `b` and restarted
/// there; the time series and LIGGGHTS's final restart files must be the same bytes.
fn stopped_and_restarted_equals_uninterrupted(plan: &Plan, k: u64, a: &Path, b: &Path) {
    let sa = engine::run(plan, &liggghts(a)).expect("uninterrupted run");
    let stopped = engine::run(
        plan,
        &RunOptions {
            stop_after_steps: Some(k),
            ..liggghts(b)
        },
    )
    .expect("stopped run");
    assert_eq!(stopped.status, "stopped");
    assert!(b.join(RESTART_FILE).exists(), "no LIGGGHTS restart file");
    let sb = engine::run(
        plan,
        &RunOptions {
            restart: Some(b.join(CHECKPOINT_FILE)),
            ..liggghts(b)
        },
    )
    .expect("restarted run");
    assert_eq!(sb.status, "completed");
    assert_eq!(sa.steps.particles, sb.steps.particles);
    common::same_series_and_metrics(a, b, &sa, &sb);
    let bytes = |d: &Path| std::fs::read(d.join(RESTART_FILE)).expect("restart file");
    assert!(
        bytes(a) == bytes(b),
        "LIGGGHTS's final state (its restart file) differs between the uninterrupted and the restarted run"
    );
}

#[test]
fn liggghts_pour_restarts_bit_for_bit() {
    let Some(_lock) = common::liggghts_available("liggghts_pour_restarts_bit_for_bit") else {
        return;
    };
    let plan = common::plan(
        "packing",
        &[
            "scene.duration=0.04",
            "output.interval=0.01",
            "output.checkpoint_interval=0.015",
        ],
    );
    let k = plan.output.checkpoint_every;
    assert!(k > 0 && k % plan.output.sample_every != 0 && k < plan.dem.steps);
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    stopped_and_restarted_equals_uninterrupted(&plan, k, a.path(), b.path());

    // A restart file that is not the checkpoint's is refused, naming it.
    let c = tempfile::tempdir().unwrap();
    engine::run(
        &plan,
        &RunOptions {
            stop_after_steps: Some(k),
            ..liggghts(c.path())
        },
    )
    .expect("stopped run");
    std::fs::copy(a.path().join(RESTART_FILE), c.path().join(RESTART_FILE)).unwrap();
    let msg = common::refused(
        &plan,
        &RunOptions {
            restart: Some(c.path().join(CHECKPOINT_FILE)),
            ..liggghts(c.path())
        },
        "a restart file of another run",
    );
    assert!(
        msg.contains(RESTART_FILE) && msg.contains("is not the one written with this checkpoint"),
        "{msg}"
    );

    // A LIGGGHTS checkpoint is not restarted on the native side.
    let err = common::refused(
        &plan,
        &RunOptions {
            restart: Some(b.path().join(CHECKPOINT_FILE)),
            ..common::quiet(b.path())
        },
        "a LIGGGHTS checkpoint on the native side",
    );
    assert!(
        err.contains("restart it with --particles liggghts"),
        "{err}"
    );
}

#[test]
fn liggghts_with_native_fluid_restarts_bit_for_bit() {
    let Some(_lock) = common::liggghts_available("liggghts_with_native_fluid_restarts_bit_for_bit")
    else {
        return;
    };
    let plan = common::plan(
        "fluidized_bed",
        &[
            "scene.duration=0.06",
            "output.interval=0.01",
            "output.checkpoint_interval=0.03",
        ],
    );
    let f = plan.fluid.as_ref().expect("a fluid");
    let k = plan.output.checkpoint_every * f.dem_steps_per_cfd;
    assert!(plan.output.checkpoint_every % plan.output.sample_every != 0);
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    stopped_and_restarted_equals_uninterrupted(&plan, k, a.path(), b.path());
}

#[test]
fn liggghts_files_is_not_restartable() {
    let plan = common::plan("packing", &["scene.duration=0.01"]);
    let dir = tempfile::tempdir().unwrap();
    let msg = common::refused(
        &plan,
        &RunOptions {
            stop_after_steps: Some(10),
            particles: ParticleBackend::LiggghtsFiles,
            ..common::quiet(dir.path())
        },
        "--stop-after with the stock binary",
    );
    assert!(
        msg.contains("--particles liggghts-files writes no checkpoint")
            && msg.contains("--particles liggghts (in-process) restarts"),
        "{msg}"
    );
}
