//! Coupled native runs (native DEM + native fluid) stop with --stop-after at a CFD step
//! boundary, write a checkpoint, and continue from it bit for bit: a small fluidized bed
//! stopped and restarted ends with the same final checkpoint (particles, contacts, fluid
//! fields, coupling and virtual-mass history), time series and summary as the uninterrupted
//! run. Runs whose sides cannot checkpoint are refused clearly.

mod common;

use fluidize::engine::{
    self, FluidBackend, ParticleBackend, RunOptions, CHECKPOINT_FILE, SUMMARY_FILE,
    TIME_SERIES_FILE,
};
use fluidize::output::checkpoint::Checkpoint;
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use std::path::Path;

/// A small fluidized bed (600 of the case's 9240 particles, 0.06 s, about 130 CFD steps of
/// 100 DEM steps), with the virtual mass and lift so that their memory crosses the restart.
fn small_bed() -> Plan {
    common::plan(
        "fluidized_bed",
        &[
            "particles.0.count=600",
            "scene.duration=0.06",
            "output.interval=0.005",
            "coupling.forces=[\"pressure_gradient\", \"virtual_mass\", \"lift\", \"viscous\"]",
        ],
    )
}

#[test]
fn a_fluidized_bed_stopped_and_restarted_equals_the_uninterrupted_run_bit_for_bit() {
    let plan = small_bed();
    let fplan = plan.fluid.as_ref().unwrap();
    let per_cfd = fplan.dem_steps_per_cfd;
    assert!(
        per_cfd > 1 && fplan.steps > 40,
        "{per_cfd}, {}",
        fplan.steps
    );
    // Not on a CFD step boundary: the run stops at the next one.
    let k = per_cfd * (fplan.steps / 2) + per_cfd / 3;

    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = engine::run(&plan, &common::quiet(a.path())).expect("uninterrupted run");
    assert_eq!(sa.status, "completed");

    let stopped = common::run_stopped(&plan, k, b.path());
    assert_eq!(stopped.steps.particles, k.div_ceil(per_cfd) * per_cfd);
    assert!(stopped.steps.fluid < fplan.steps);
    assert!(
        stopped
            .warnings
            .iter()
            .any(|w| w.contains("CFD step boundary")),
        "{:?}",
        stopped.warnings
    );
    let cp = b.path().join(CHECKPOINT_FILE);
    let mid = Checkpoint::read(&cp).expect("the stopped run's checkpoint");
    for section in [
        "fluid.u_z",
        "fluid.p",
        "coupling.eps",
        "coupling.velocity_old",
        "coupling.history_force",
        "dem.position",
        "engine.fingerprint",
    ] {
        assert!(mid.contains(section), "no {section} in the checkpoint");
    }
    assert!(
        mid.get_f64("coupling.history_force")
            .unwrap()
            .iter()
            .any(|f| *f != 0.0),
        "no virtual-mass history to carry: the test is weak"
    );

    let sb = engine::run(
        &plan,
        &RunOptions {
            restart: Some(cp.clone()),
            ..common::quiet(b.path())
        },
    )
    .expect("restarted run");
    assert_eq!(sb.status, "completed");

    // The final state, every section bit for bit (the same bytes), and the totals across
    // the restart.
    assert_same_end("fluidized bed", (a.path(), &sa), (b.path(), &sb));
    assert_eq!(sa.metrics.len(), sb.metrics.len());
    assert_eq!(sa.steps.particles, sb.steps.particles);
    assert_eq!(sa.steps.fluid, sb.steps.fluid);
    assert_eq!(sa.sim_time_s.to_bits(), sb.sim_time_s.to_bits());
    assert!(common::read(&b.path().join(SUMMARY_FILE)).contains("\"status\": \"completed\""));
}

#[test]
fn stop_after_and_restart_with_the_stock_liggghts_binary_are_refused_saying_why() {
    let plan = small_bed();
    let dir = tempfile::tempdir().unwrap();
    let word = "--particles liggghts-files";
    let side = || RunOptions {
        particles: ParticleBackend::LiggghtsFiles,
        fluid: FluidBackend::Native,
        ..common::quiet(dir.path())
    };
    let o = RunOptions {
        stop_after_steps: Some(1000),
        ..side()
    };
    let err = engine::run(&plan, &o)
        .map(|_| ())
        .expect_err("--stop-after with the stock binary was accepted")
        .to_string();
    assert!(
        err.contains("--stop-after 1000") && err.contains(word),
        "{err}"
    );
    let o = RunOptions {
        restart: Some(dir.path().join(CHECKPOINT_FILE)),
        ..side()
    };
    let err = engine::run(&plan, &o)
        .map(|_| ())
        .expect_err("--restart with the stock binary was accepted")
        .to_string();
    assert!(
        err.contains("cannot restart") && err.contains(word),
        "{err}"
    );
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "a refused run wrote into its directory"
    );
}

/// Stops `name` (with `set`) after `k` DEM steps, restarts it, and checks that it ends with
/// the same final checkpoint, time series and summary totals as the uninterrupted run.
fn stop_and_restart_equals_uninterrupted(name: &str, set: &[&str], k: u64) {
    let plan = common::plan(name, set);
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = engine::run(&plan, &common::quiet(a.path())).expect("uninterrupted run");
    common::run_stopped(&plan, k, b.path());
    let cp = b.path().join(CHECKPOINT_FILE);
    let sb = engine::run(
        &plan,
        &RunOptions {
            restart: Some(cp.clone()),
            ..common::quiet(b.path())
        },
    )
    .expect("restarted run");
    assert_same_end(name, (a.path(), &sa), (b.path(), &sb));
}

/// The uninterrupted run (directory, summary) and the restarted one end alike: the same
/// final checkpoint bytes and time series, every metric bit for bit, the same checks and
/// stage calls.
fn assert_same_end(label: &str, (da, sa): (&Path, &Summary), (db, sb): (&Path, &Summary)) {
    let (ca, cb) = (
        std::fs::read(da.join(CHECKPOINT_FILE)).unwrap(),
        std::fs::read(db.join(CHECKPOINT_FILE)).unwrap(),
    );
    assert!(ca == cb, "{label}: the final checkpoints differ");
    assert_eq!(
        common::read(&da.join(TIME_SERIES_FILE)),
        common::read(&db.join(TIME_SERIES_FILE)),
        "{label}: timeseries.csv differs"
    );
    for (m, v) in &sa.metrics {
        assert_eq!(v.to_bits(), sb.metrics[m].to_bits(), "{label}: metric {m}");
    }
    assert_eq!(sa.checks, sb.checks, "{label}: checks");
    assert_eq!(sa.stage_calls, sb.stage_calls, "{label}: stage_calls");
}

/// A large body (penalized, lighter than the fluid, in a bed) and rigid clumps in a pipe
/// carry their coupling memory (the body's velocities after the last fluid step, the fluid's
/// force on it) and their clump state across a restart.
#[test]
fn bodies_and_clumps_restart_bit_for_bit() {
    stop_and_restart_equals_uninterrupted("large_sphere_light", &["scene.duration=0.01"], 180);
    stop_and_restart_equals_uninterrupted("triplets_pipe", &["scene.duration=0.05"], 1200);
}

/// `--stop-after` counts DEM steps: a scene without moving particles (a fluid alone, a
/// frozen bed) is refused saying so.
#[test]
fn stop_after_without_moving_particles_is_refused_saying_why() {
    for (name, word) in [
        ("channel", "no moving particles"),
        ("ergun", "no moving particles"),
    ] {
        let sc = common::load(name, &["scene.duration=0.05"]);
        let plan = Plan::new(&sc).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let err = engine::run(
            &plan,
            &RunOptions {
                stop_after_steps: Some(100),
                ..common::quiet(dir.path())
            },
        )
        .map(|_| ())
        .expect_err("accepted")
        .to_string();
        assert!(
            err.contains("--stop-after 100") && err.contains(word),
            "{name}: {err}"
        );
    }
}
