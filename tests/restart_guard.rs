//! A restart continues the run its checkpoint was written for, or is refused: another scene,
//! or `--set` values that change the physics (gravity, a count, the step's fraction, a shorter
//! duration), exit 2 naming what differs; output settings and, without a fluid, a longer
//! duration are allowed. The summary of a restarted run carries the totals of the whole run
//! and a stopped run says `stopped`; a time series cut short is refused, a longer one cut
//! back to the checkpoint's time.

mod common;

use fluidize::engine::{self, RunOptions, CHECKPOINT_FILE, TIME_SERIES_FILE};
use fluidize::output::checkpoint::{Checkpoint, FORMAT_VERSION};
use fluidize::plan::Plan;
use std::path::{Path, PathBuf};
use std::process::Command;

const PACKING: [&str; 2] = ["scene.duration=0.04", "output.interval=0.01"];

fn plan_of(name: &str, base: &[&str], extra: &[&str]) -> Plan {
    let set: Vec<&str> = base.iter().chain(extra).copied().collect();
    common::plan(name, &set)
}

fn restart(plan: &Plan, cp: &Path, out: &Path) -> Result<engine::RunOptions, String> {
    let o = RunOptions {
        restart: Some(cp.to_path_buf()),
        ..common::quiet(out)
    };
    engine::run(plan, &o).map(|_| o).map_err(|e| e.to_string())
}

/// The packing case stopped after `k` steps, in a directory of its own.
fn stopped_packing(k: u64) -> (tempfile::TempDir, PathBuf) {
    let plan = plan_of("packing", &PACKING, &[]);
    let dir = tempfile::tempdir().unwrap();
    common::run_stopped(&plan, k, dir.path());
    let cp = dir.path().join(CHECKPOINT_FILE);
    (dir, cp)
}

fn copy_of(cp: &Path, dir: &Path) -> PathBuf {
    let to = dir.join("kept.bin");
    std::fs::copy(cp, &to).unwrap();
    to
}

#[test]
fn a_restart_with_other_physics_or_another_scene_is_refused_naming_what_differs() {
    let (dir, cp) = stopped_packing(1500);
    let cp = copy_of(&cp, dir.path());
    for (extra, names) in [
        (
            vec!["scene.gravity=[0.0, 0.0, -9.0]"],
            "gravity (scene.gravity)",
        ),
        (vec!["particles.0.count=150"], "particles ("),
        (vec!["dem.auto_fraction=0.09"], "dem step ("),
        (vec!["materials.glass.restitution=0.6"], "materials"),
        (vec!["scene.duration=0.03"], "shorter than the checkpoint's"),
    ] {
        let plan = plan_of("packing", &PACKING, &extra);
        let out = tempfile::tempdir().unwrap();
        let err = restart(&plan, &cp, out.path())
            .map(|_| ())
            .expect_err(&format!("{extra:?}: accepted"));
        assert!(err.contains(names), "{extra:?}: {err}");
        assert!(err.contains("kept.bin"), "{extra:?}: {err}");
    }
    // Another scene.
    let plan = plan_of("restitution", &["scene.duration=0.01"], &[]);
    let out = tempfile::tempdir().unwrap();
    let err = restart(&plan, &cp, out.path())
        .map(|_| ())
        .expect_err("another scene was accepted");
    assert!(err.contains("another scene"), "{err}");
    // Output settings and a longer duration are allowed.
    let plan = plan_of(
        "packing",
        &PACKING,
        &[
            "scene.duration=0.05",
            "output.interval=0.005",
            "output.vtk=true",
        ],
    );
    let out = tempfile::tempdir().unwrap();
    restart(&plan, &cp, out.path()).expect("output settings and a longer duration");
}

#[test]
fn the_command_line_refuses_a_restart_with_other_physics_with_exit_2() {
    let (dir, cp) = stopped_packing(800);
    let o = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .arg("run")
        .arg(common::case("packing"))
        .args([
            "--set",
            "scene.duration=0.04",
            "--set",
            "output.interval=0.01",
        ])
        .args([
            "--set",
            "scene.gravity=[0.0, 0.0, -1.0]",
            "--quiet",
            "--out",
        ])
        .arg(dir.path())
        .arg("--restart")
        .arg(&cp)
        .output()
        .expect("run the binary");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("scene.gravity"), "{stderr}");
}

/// A checkpoint of format 2 (before the fingerprint) is refused as written by an older
/// version; one whose fingerprint section is missing is refused saying so.
#[test]
fn a_checkpoint_without_a_fingerprint_is_refused_clearly() {
    assert_eq!(FORMAT_VERSION, 3);
    let (dir, cp) = stopped_packing(500);
    let plan = plan_of("packing", &PACKING, &[]);
    let mut bytes = std::fs::read(&cp).unwrap();
    bytes[8..12].copy_from_slice(&2u32.to_le_bytes());
    let old = dir.path().join("v2.bin");
    std::fs::write(&old, &bytes).unwrap();
    let out = tempfile::tempdir().unwrap();
    let err = restart(&plan, &old, out.path())
        .map(|_| ())
        .expect_err("a version-2 checkpoint was accepted");
    assert!(err.contains("written by an older version"), "{err}");

    let full = Checkpoint::read(&cp).unwrap();
    let mut bare = Checkpoint::new();
    for name in full.section_names() {
        if name == "engine.fingerprint" {
            continue;
        }
        if let Ok(v) = full.get_f64(name) {
            bare.put_f64(name, v);
        } else if let Ok(v) = full.get_u64(name) {
            bare.put_u64(name, v);
        } else {
            bare.put_json(name, full.get_json(name).unwrap());
        }
    }
    let path = dir.path().join("bare.bin");
    bare.write(&path).unwrap();
    let err = restart(&plan, &path, out.path())
        .map(|_| ())
        .expect_err("a checkpoint without a fingerprint was accepted");
    assert!(err.contains("no fingerprint"), "{err}");
}

#[test]
fn a_restarted_run_reports_the_totals_of_the_whole_run() {
    let plan = plan_of("packing", &PACKING, &[]);
    let a = tempfile::tempdir().unwrap();
    let sa = engine::run(&plan, &common::quiet(a.path())).expect("uninterrupted run");
    // At a sample, so that both runs check the same intervals (`checks.steps` counts the
    // intervals checked, and a stop between two samples splits one).
    let (dir, cp) = stopped_packing(2 * plan.output.sample_every);
    let sb = engine::run(
        &plan,
        &RunOptions {
            restart: Some(cp),
            ..common::quiet(dir.path())
        },
    )
    .expect("restarted run");
    assert_eq!(sb.status, "completed");
    assert_eq!(sa.steps.particles, sb.steps.particles);
    assert_eq!(sa.stage_calls, sb.stage_calls, "stage_calls");
    assert_eq!(sa.checks.steps, sb.checks.steps, "checks.steps");
    assert_eq!(
        sa.checks.kinetic_energy_max.to_bits(),
        sb.checks.kinetic_energy_max.to_bits()
    );
}

#[test]
fn a_time_series_cut_short_is_refused_and_a_longer_one_is_cut_back() {
    let plan = plan_of("packing", &PACKING, &[]);
    let a = tempfile::tempdir().unwrap();
    engine::run(&plan, &common::quiet(a.path())).expect("uninterrupted run");
    let whole = std::fs::read_to_string(a.path().join(TIME_SERIES_FILE)).unwrap();

    let (dir, cp) = stopped_packing(2600);
    let kept = copy_of(&cp, dir.path());
    let series = dir.path().join(TIME_SERIES_FILE);
    // Longer than the checkpoint: the run went on to its end, then restarts from `kept`.
    restart(&plan, &cp, dir.path()).expect("first restart");
    assert_eq!(std::fs::read_to_string(&series).unwrap(), whole);
    restart(&plan, &kept, dir.path()).expect("restart into a longer series");
    assert_eq!(
        std::fs::read_to_string(&series).unwrap(),
        whole,
        "the rows after the checkpoint's time were not cut back"
    );
    // Cut short: a row before the checkpoint's time is missing.
    let text = std::fs::read_to_string(&series).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let short = lines[..2].join("\n") + "\n";
    std::fs::write(&series, short).unwrap();
    let err = restart(&plan, &kept, dir.path())
        .map(|_| ())
        .expect_err("a series cut short was accepted");
    assert!(
        err.contains("cut short") && err.contains("timeseries.csv"),
        "{err}"
    );
}
