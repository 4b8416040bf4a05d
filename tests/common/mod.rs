//! What the integration tests share: finding the shipped cases, loading a scene with
//! overrides, running it on a chosen pair of sides, reading a metric, running the
//! `fluidize` binary, the shared test scenes ([`fixtures`]), and the rule for LIGGGHTS and
//! OpenFOAM being absent (skip with a note, or fail when FLUIDIZE_REQUIRE_EXTERNAL is set,
//! as in CI).
//!
//! Each test binary compiles its own copy (`mod common;`) and uses part of it.
#![allow(dead_code)]

pub mod fixtures;

use fluidize::backends::liggghts::find_liggghts;
use fluidize::backends::liggghts::library::library_available;
use fluidize::backends::openfoam::fluid::{find_program, find_utility};
use fluidize::engine::{self, FluidBackend, ParticleBackend, RunOptions};
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use fluidize::scene::{self, Scene};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};

/// LIGGGHTS runs (stock binary or library) of one test binary go one at a time: two
/// LIGGGHTS processes starting at once were seen to exit 1 with no output.
static LIGGGHTS_LOCK: Mutex<()> = Mutex::new(());

/// A missing external code: fails the test when FLUIDIZE_REQUIRE_EXTERNAL is set, else
/// says that the test is skipped.
fn absent(test: &str, what: &str, missing: &str) {
    if std::env::var_os("FLUIDIZE_REQUIRE_EXTERNAL").is_some() {
        panic!("{test}: FLUIDIZE_REQUIRE_EXTERNAL is set but {missing}");
    }
    eprintln!("{what} missing: skipping {test} ({missing})");
}

/// The lock on LIGGGHTS runs when LIGGGHTS (binary and library) is there; `None` (test
/// skipped) when it is not.
pub fn liggghts_available(test: &str) -> Option<MutexGuard<'static, ()>> {
    let missing = match (find_liggghts(), library_available()) {
        (Ok(_), Ok(())) => return Some(LIGGGHTS_LOCK.lock().unwrap_or_else(|e| e.into_inner())),
        (Err(e), _) => e.to_string(),
        (_, Err(e)) => e.to_string(),
    };
    absent(test, "LIGGGHTS", &missing);
    None
}

/// Whether OpenFOAM's blockMesh and checkMesh and our built fluidizeFoam are there.
pub fn openfoam_available(test: &str) -> bool {
    let missing = match (
        find_utility("blockMesh"),
        find_utility("checkMesh"),
        find_program("fluidizeFoam"),
    ) {
        (Ok(_), Ok(_), Ok(_)) => return true,
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => e.to_string(),
    };
    absent(test, "OpenFOAM or the adapter", &missing);
    false
}

/// The root of this repository.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `cases/NAME.toml` of this repository.
pub fn case(name: &str) -> PathBuf {
    root().join("cases").join(format!("{name}.toml"))
}

/// The `fluidize` binary run with `args` from the repository's root, to its end.
pub fn fluidize(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run the fluidize binary")
}

/// A process's output as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The case with `--set` style overrides.
pub fn load(name: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    scene::load(&case(name), &overrides).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The case's plan with `--set` style overrides.
pub fn plan(name: &str, overrides: &[&str]) -> Plan {
    Plan::new(&load(name, overrides)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The options of a quiet run into `dir`.
pub fn quiet(dir: &Path) -> RunOptions {
    RunOptions {
        out_dir: dir.to_path_buf(),
        quiet: true,
        ..Default::default()
    }
}

/// Runs `plan` quietly into `dir`, stopped after `k` DEM steps (with a fluid, at the next
/// CFD step boundary); the summary must say `stopped`.
pub fn run_stopped(plan: &Plan, k: u64, dir: &Path) -> Summary {
    let s = engine::run(
        plan,
        &RunOptions {
            stop_after_steps: Some(k),
            ..quiet(dir)
        },
    )
    .unwrap_or_else(|e| panic!("run stopped after {k} steps: {e}"));
    assert_eq!(s.status, "stopped", "a run stopped by --stop-after says so");
    s
}

/// A file's text.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs the scene quietly into `out` on the given sides.
pub fn run_on(
    scene: &Scene,
    fluid: FluidBackend,
    particles: ParticleBackend,
    out: &Path,
) -> Summary {
    let plan = Plan::new(scene).expect("plan");
    let opts = RunOptions {
        out_dir: out.to_path_buf(),
        quiet: true,
        particles,
        fluid,
        ..Default::default()
    };
    engine::run(&plan, &opts).unwrap_or_else(|e| panic!("{}: {e}", out.display()))
}

/// The scene on the native fluid twice, into `dir/native` and `dir/liggghts`: with the
/// native particles, then with LIGGGHTS in-process.
pub fn native_and_liggghts(scene: &Scene, dir: &Path) -> (Summary, Summary) {
    let n = run_on(
        scene,
        FluidBackend::Native,
        ParticleBackend::Native,
        &dir.join("native"),
    );
    let l = run_on(
        scene,
        FluidBackend::Native,
        ParticleBackend::Liggghts,
        &dir.join("liggghts"),
    );
    (n, l)
}

/// A metric of the summary (the test fails when the run did not report it).
pub fn metric(s: &Summary, name: &str) -> f64 {
    *s.metrics
        .get(name)
        .unwrap_or_else(|| panic!("no metric {name}"))
}

/// Runs `plan` with `opts`, which must be refused (`what` says what was wrongly accepted);
/// the error's text.
pub fn refused(plan: &Plan, opts: &RunOptions, what: &str) -> String {
    engine::run(plan, opts)
        .map(|_| ())
        .expect_err(what)
        .to_string()
}

/// The bits of a checkpoint's f64 section (it must be there).
pub fn section_bits(cp: &fluidize::output::checkpoint::Checkpoint, name: &str) -> Vec<u64> {
    cp.get_f64(name)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .iter()
        .map(|x| x.to_bits())
        .collect()
}

/// Two runs in `a` and `b` wrote the same time series and the same metrics, bit for bit.
pub fn same_series_and_metrics(a: &Path, b: &Path, sa: &Summary, sb: &Summary) {
    assert_eq!(
        read(&a.join(engine::TIME_SERIES_FILE)),
        read(&b.join(engine::TIME_SERIES_FILE)),
        "the restarted run's time series is the uninterrupted run's"
    );
    assert_eq!(sa.steps.fluid, sb.steps.fluid);
    assert_eq!(sa.steps.particles, sb.steps.particles);
    assert_eq!(sa.metrics.len(), sb.metrics.len());
    for (name, va) in &sa.metrics {
        assert_eq!(
            va.to_bits(),
            sb.metrics[name].to_bits(),
            "metric {name}: {va} against {}",
            sb.metrics[name]
        );
    }
}
