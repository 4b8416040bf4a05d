//! Checkpoint and restart continue a run exactly: a run stopped after k steps and restarted
//! from its checkpoint ends bit for bit where the uninterrupted run ends, with the same time
//! series and the same VTK frames. A damaged checkpoint is refused with an error, never a
//! panic.

mod common;

use fluidize::engine::{self, RunOptions, CHECKPOINT_FILE, PVD_FILE, TIME_SERIES_FILE};
use fluidize::output::checkpoint::Checkpoint;
use fluidize::plan::Plan;
use fluidize::scene;
use std::path::PathBuf;
use std::process::Command;

const SHORT_PACKING: [&str; 3] = [
    "scene.duration=0.04",
    "output.vtk=true",
    "output.interval=0.01",
];

fn packing_plan() -> Plan {
    common::plan("packing", &SHORT_PACKING)
}

/// Sections of the final checkpoint that hold the particle and contact state.
const F64_SECTIONS: [&str; 11] = [
    "dem.start_time",
    "dem.position",
    "dem.velocity",
    "dem.angular_velocity",
    "dem.radius",
    "dem.mass",
    "dem.force",
    "dem.torque",
    "dem.shear",
    "dem.reference",
    "dem.wall_shear",
];
const U64_SECTIONS: [&str; 5] = [
    "dem.step",
    "dem.id",
    "dem.material",
    "dem.offsets",
    "dem.neighbours",
];

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn restarted_run_ends_bit_for_bit_where_the_uninterrupted_run_ends() {
    let plan = packing_plan();
    let every = plan.output.sample_every;
    let total = plan.dem.steps;
    // Stop between two samples, well inside the run and after the first contacts.
    let k = every + every / 3;
    assert!(
        k % every != 0 && k < total,
        "k = {k}, sample every {every}, {total} steps"
    );

    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = engine::run(&plan, &common::quiet(a.path())).expect("uninterrupted run");

    let stopped = common::run_stopped(&plan, k, b.path());
    assert_eq!(stopped.steps.particles, k);
    let cp_b = b.path().join(CHECKPOINT_FILE);
    assert!(cp_b.exists(), "the stopped run left no checkpoint");
    let sb = engine::run(
        &plan,
        &RunOptions {
            restart: Some(cp_b.clone()),
            ..common::quiet(b.path())
        },
    )
    .expect("restarted run");
    assert_eq!(sb.steps.particles, total);
    assert_eq!(sa.steps.particles, total);
    assert_eq!(sa.sim_time_s.to_bits(), sb.sim_time_s.to_bits());

    // The final state, bit for bit.
    let ca = Checkpoint::read(&a.path().join(CHECKPOINT_FILE)).expect("checkpoint A");
    let cb = Checkpoint::read(&cp_b).expect("checkpoint B");
    for name in F64_SECTIONS {
        let (x, y) = (ca.get_f64(name).unwrap(), cb.get_f64(name).unwrap());
        assert_eq!(x.len(), y.len(), "{name}: lengths differ");
        let differ = x
            .iter()
            .zip(y)
            .filter(|(p, q)| p.to_bits() != q.to_bits())
            .count();
        assert_eq!(differ, 0, "{name}: {differ} of {} values differ", x.len());
        assert_eq!(bits(x), bits(y), "{name}");
    }
    for name in U64_SECTIONS {
        assert_eq!(
            ca.get_u64(name).unwrap(),
            cb.get_u64(name).unwrap(),
            "{name}"
        );
    }
    // There are contacts with history to carry across the restart (else the test is weak).
    assert!(ca.get_f64("dem.shear").unwrap().iter().any(|s| *s != 0.0));
    assert_eq!(
        ca.get_json("engine.observer").unwrap(),
        cb.get_json("engine.observer").unwrap()
    );
    assert_eq!(sa.metrics.len(), sb.metrics.len());
    for (name, v) in &sa.metrics {
        assert_eq!(v.to_bits(), sb.metrics[name].to_bits(), "metric {name}");
    }

    // A sample at the start, at every multiple of the interval and at the end.
    let samples = (total / every + 1 + u64::from(total % every != 0)) as usize;

    // The same time series, row for row.
    let (ta, tb) = (
        common::read(&a.path().join(TIME_SERIES_FILE)),
        common::read(&b.path().join(TIME_SERIES_FILE)),
    );
    assert_eq!(ta.lines().count(), 1 + samples, "rows of the time series");
    assert_eq!(ta, tb, "timeseries.csv differs");

    // The same frames in the collection, and the same frame files.
    let (pa, pb) = (
        common::read(&a.path().join(PVD_FILE)),
        common::read(&b.path().join(PVD_FILE)),
    );
    assert_eq!(pa, pb, "particles.pvd differs");
    let frames: Vec<&str> = pa
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1))
        .filter_map(|rest| rest.split('"').next())
        .collect();
    assert_eq!(frames.len(), samples, "frames in {pa}");
    for f in frames {
        let (fa, fb) = (
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
        );
        assert!(fa == fb, "frame {f} differs");
    }
}

/// A finished short run of the restitution case and its checkpoint.
fn small_run() -> (tempfile::TempDir, Plan, PathBuf) {
    let plan = common::plan("restitution", &["scene.duration=0.01"]);
    let dir = tempfile::tempdir().unwrap();
    engine::run(&plan, &common::quiet(dir.path())).expect("short run");
    let cp = dir.path().join(CHECKPOINT_FILE);
    assert!(cp.exists());
    (dir, plan, cp)
}

#[test]
fn restart_from_a_damaged_checkpoint_is_an_error() {
    let (dir, plan, cp) = small_run();
    let good = std::fs::read(&cp).unwrap();
    let damaged = [
        ("flipped", {
            let mut b = good.clone();
            let mid = b.len() / 2;
            b[mid] ^= 0x40;
            b
        }),
        ("truncated", good[..good.len() * 2 / 3].to_vec()),
        ("empty", Vec::new()),
        ("not a checkpoint", b"this is not a checkpoint\n".to_vec()),
    ];
    for (what, bytes) in damaged {
        let path = dir.path().join(format!("{}.bin", what.replace(' ', "_")));
        std::fs::write(&path, &bytes).unwrap();
        let out = tempfile::tempdir().unwrap();
        let result = engine::run(
            &plan,
            &RunOptions {
                restart: Some(path.clone()),
                ..common::quiet(out.path())
            },
        );
        let err = match result {
            Ok(_) => panic!("a {what} checkpoint was accepted"),
            Err(e) => e.to_string(),
        };
        assert!(
            err.contains(&path.display().to_string()),
            "{what}: the error does not name the file: {err}"
        );
    }
    // A missing checkpoint.
    let out = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.bin");
    let err = engine::run(
        &plan,
        &RunOptions {
            restart: Some(missing.clone()),
            ..common::quiet(out.path())
        },
    )
    .expect_err("a missing checkpoint was accepted")
    .to_string();
    assert!(err.contains("missing.bin"), "{err}");
}

/// A checkpoint of the hand-written layout of before (format 1: magic, version 1, section
/// count, file length, sections, FNV-1a 64) is refused as written by an older version.
#[test]
fn restart_from_a_checkpoint_of_the_old_format_says_so() {
    let (dir, plan, _cp) = small_run();
    let mut old = b"FLDZCKPT".to_vec();
    old.extend_from_slice(&1u32.to_le_bytes());
    old.extend_from_slice(&0u32.to_le_bytes());
    old.extend_from_slice(&32u64.to_le_bytes());
    old.extend_from_slice(&0xcbf2_9ce4_8422_2325u64.to_le_bytes());
    let path = dir.path().join("old.bin");
    std::fs::write(&path, &old).unwrap();
    let out = tempfile::tempdir().unwrap();
    let err = engine::run(
        &plan,
        &RunOptions {
            restart: Some(path.clone()),
            ..common::quiet(out.path())
        },
    )
    .expect_err("a checkpoint of the old format was accepted")
    .to_string();
    assert!(err.contains("written by an older version"), "{err}");
    assert!(err.contains(&path.display().to_string()), "{err}");
}

#[test]
fn cli_restart_from_a_damaged_checkpoint_fails_cleanly() {
    let (dir, _plan, cp) = small_run();
    let mut bytes = std::fs::read(&cp).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x01;
    let bad = dir.path().join("bad.bin");
    std::fs::write(&bad, &bytes).unwrap();
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .arg("run")
        .arg(common::case("restitution"))
        .args(["--set", "scene.duration=0.01", "--quiet", "--out"])
        .arg(out.path())
        .arg("--restart")
        .arg(&bad)
        .output()
        .expect("run the binary");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "exit {:?}", o.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("bad.bin"), "{stderr}");
}

/// Regression: NativeDem::restore once accepted a checkpoint whose arrays do not fit this
/// scene's plan (a frictionless single sphere restored into a frictional scene), and the
/// first step panicked indexing an empty tangential history.
#[test]
fn restart_from_another_scenes_checkpoint_is_an_error() {
    let (_dir, _plan, cp) = small_run();
    for (name, set) in [
        ("sliding_to_rolling", "scene.duration=0.01"),
        ("packing", "scene.duration=0.01"),
    ] {
        let sc = scene::load(&common::case(name), &[set.to_string()]).unwrap();
        let plan = Plan::new(&sc).unwrap();
        let out = tempfile::tempdir().unwrap();
        let result = std::panic::catch_unwind(|| {
            engine::run(
                &plan,
                &RunOptions {
                    restart: Some(cp.clone()),
                    ..common::quiet(out.path())
                },
            )
            .map(|_| ())
            .map_err(|e| e.to_string())
        });
        match result {
            Err(_) => panic!("{name}: restarting from the restitution case's checkpoint panicked"),
            Ok(Ok(())) => panic!("{name}: a checkpoint of another scene was accepted"),
            Ok(Err(e)) => assert!(e.contains("checkpoint"), "{name}: {e}"),
        }
    }
}
