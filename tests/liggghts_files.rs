//! `--particles liggghts-files`: the stock LIGGGHTS 3.8 binary as the particle side through
//! `fix couple/cfd ... file` (named pipes, see `src/backends/liggghts/files.rs`), against
//! the native and in-process sides on the same scenes:
//!
//! - the restitution case (Hertz): restitution and impact speed within 2e-5, contact time
//!   within one DEM step;
//! - the coupled settling sphere: the settling velocity within 1e-4;
//! - a child killed mid-run: a clear error within seconds, exit code 1, output kept;
//! - a deck LIGGGHTS refuses: its own ERROR line; LIGGGHTS not installed: how to install.
//!
//! Why those tolerances: LIGGGHTS writes the particles with 6 significant digits (a
//! relative rounding of at most 5e-6 per number), which is all the file side sees; our
//! answers go back at full precision and the forces are not lagged, so LIGGGHTS itself
//! integrates the same trajectory as in-process. A ratio of two rounded speeds
//! (restitution) is off by at most 1e-5; the settling velocity is a relaxation to a fixed
//! point whose drag is computed from the rounded velocity each CFD step, so the rounding
//! does not accumulate: 1e-4 leaves a margin of 20 over the rounding.
//!
//! Without LIGGGHTS each test is skipped with a note, except when FLUIDIZE_REQUIRE_EXTERNAL
//! is set (CI installs LIGGGHTS and sets it): then a missing LIGGGHTS fails the test.

use fluidize::backends::liggghts::LiggghtsFiles;
use fluidize::engine::{FluidBackend, ParticleBackend};
use fluidize::output::summary::Summary;
use fluidize::particles::{InitialParticles, ParticleSide};
use fluidize::plan::Plan;
use fluidize::scene::Scene;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::*;

/// Runs the scene with the native fluid (when it has one) and the given particle side.
fn run(scene: &Scene, particles: ParticleBackend, out: &Path) -> Summary {
    run_on(scene, FluidBackend::Native, particles, out)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The cost report every file-coupled run writes: exchanges counted, none stalled.
fn assert_exchange_reported(s: &Summary, exchanges: f64) {
    let e = &s.exchange;
    assert_eq!(e.get("count"), Some(&exchanges), "{e:?}");
    assert_eq!(e.get("stalls_10s"), Some(&0.0), "{e:?}");
    assert_eq!(e.get("force_lag_intervals"), Some(&0.0), "{e:?}");
    let (total, mean) = (e["wait_total_s"], e["wait_mean_s"]);
    assert!(
        (mean * exchanges - total).abs() <= 1e-9 * total.max(1.0),
        "{e:?}"
    );
}

#[test]
fn restitution_through_files_matches_native_and_in_process() {
    let Some(_serial) =
        liggghts_available("restitution_through_files_matches_native_and_in_process")
    else {
        return;
    };
    let scene = load(
        "restitution",
        &["contact.model=\"hertz\"", "scene.duration=0.12"],
    );
    let dir = tempfile::tempdir().unwrap();
    let (n, l) = native_and_liggghts(&scene, dir.path());
    let f = run(
        &scene,
        ParticleBackend::LiggghtsFiles,
        &dir.path().join("files"),
    );
    assert_eq!(f.backends.particles, "liggghts-files");
    assert_eq!(f.steps.particles, n.steps.particles);
    // The restitution case observes every step: one exchange per step, plus step 0.
    assert_exchange_reported(&f, f.steps.particles as f64 + 1.0);
    let dt = Plan::new(&scene).unwrap().dem.dt;
    for other in [&n, &l] {
        for m in ["restitution", "impact_velocity"] {
            let (a, b) = (metric(&f, m), metric(other, m));
            assert!(
                rel(a, b) < 2e-5,
                "{m}: files {a}, {} {b}",
                other.backends.particles
            );
        }
        let (a, b) = (metric(&f, "contact_time"), metric(other, "contact_time"));
        assert!((a - b).abs() <= dt * 1.0001, "contact time: files {a}, {b}");
    }
    eprintln!(
        "restitution: files {:.7}, in-process {:.7}, native {:.7}",
        metric(&f, "restitution"),
        metric(&l, "restitution"),
        metric(&n, "restitution")
    );
}

#[test]
fn settling_sphere_through_files_matches_native_and_in_process() {
    let Some(_serial) =
        liggghts_available("settling_sphere_through_files_matches_native_and_in_process")
    else {
        return;
    };
    let scene = load(
        "settling_sphere",
        &[
            "scene.duration=0.03",
            "output.vtk=false",
            "output.csv=false",
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    let (n, l) = native_and_liggghts(&scene, dir.path());
    let f = run(
        &scene,
        ParticleBackend::LiggghtsFiles,
        &dir.path().join("files"),
    );
    assert_eq!(f.steps.particles, n.steps.particles);
    // One exchange per CFD step, one at step 0 and one after the last step.
    assert_exchange_reported(&f, f.steps.fluid as f64 + 1.0);
    let vf = metric(&f, "terminal_velocity");
    assert!(vf > 0.1, "the sphere settles: {vf}");
    for other in [&n, &l] {
        let v = metric(other, "terminal_velocity");
        assert!(
            rel(vf, v) < 1e-4,
            "settling velocity: files {vf}, {} {v}",
            other.backends.particles
        );
    }
    eprintln!(
        "settling sphere: files {vf:.7}, in-process {:.7}, native {:.7}",
        metric(&l, "terminal_velocity"),
        metric(&n, "terminal_velocity")
    );
}

#[test]
fn a_killed_liggghts_is_a_clear_error_and_the_output_is_kept() {
    let Some(_serial) =
        liggghts_available("a_killed_liggghts_is_a_clear_error_and_the_output_is_kept")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // The full settling run lasts a few seconds: long enough to be killed in the middle.
    let mut fluidize = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .arg("run")
        .arg(case("settling_sphere"))
        .args([
            "--particles",
            "liggghts-files",
            "--quiet",
            "--set",
            "output.vtk=false",
            "--set",
            "coupling.interval=25",
            "--out",
        ])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid_file = out.join("liggghts-files/liggghts.pid");
    let start = Instant::now();
    while !pid_file.exists() {
        if let Some(status) = fluidize.try_wait().unwrap() {
            panic!("fluidize ended ({status}) before LIGGGHTS started");
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "LIGGGHTS never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Let it exchange for a while, then kill LIGGGHTS (not fluidize).
    std::thread::sleep(Duration::from_millis(700));
    let pid = std::fs::read_to_string(&pid_file).unwrap();
    let killed = Command::new("kill")
        .args(["-9", pid.trim()])
        .status()
        .unwrap();
    assert!(killed.success(), "kill -9 {pid}");
    let killed_at = Instant::now();
    let result = fluidize.wait_with_output().unwrap();
    let noticed = killed_at.elapsed();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(
        noticed < Duration::from_secs(5),
        "noticed after {noticed:?}: {stderr}"
    );
    assert!(
        stderr.contains("LIGGGHTS exited while fluidize waited for"),
        "{stderr}"
    );
    assert!(stderr.contains("signal: 9"), "{stderr}");
    assert!(stderr.contains("output so far kept in"), "{stderr}");
    let summary = Summary::read(&out.join("summary.json")).expect("summary of the stopped run");
    assert!(
        summary.warnings.iter().any(|w| w.contains("run stopped")),
        "{:?}",
        summary.warnings
    );
    assert!(summary.exchange["count"] > 0.0, "{:?}", summary.exchange);
    assert!(out.join("timeseries.csv").is_file());
}

/// A LIGGGHTS that stops (SIGSTOP: alive, using no CPU) is given up after the answer
/// timeout (shortened here from 15 s to 1 s), killed and reaped.
#[test]
fn a_liggghts_that_stops_answering_is_given_up_and_killed() {
    let Some(_serial) =
        liggghts_available("a_liggghts_that_stops_answering_is_given_up_and_killed")
    else {
        return;
    };
    let scene = load("restitution", &["scene.duration=0.05"]);
    let plan = Plan::new(&scene).expect("plan");
    let dir = tempfile::tempdir().unwrap();
    let mut side = LiggghtsFiles::new(&plan, dir.path()).expect("started");
    side.set_answer_timeout(Duration::from_secs(1));
    side.advance(10).expect("the first steps");
    let pid = side.pid().expect("running");
    let stopped = Command::new("kill")
        .args(["-STOP", &pid.to_string()])
        .status()
        .unwrap();
    assert!(stopped.success());
    let start = Instant::now();
    let err = side
        .advance(10)
        .expect_err("a stopped LIGGGHTS answered")
        .to_string();
    assert!(err.contains("LIGGGHTS stopped answering"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(10), "{err}");
    assert!(side.pid().is_none(), "killed and reaped");
    // Reaped: no such process any more.
    let alive = Command::new("kill")
        .args(["-0", &pid.to_string()])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(!alive.success(), "process {pid} still exists");
}

#[test]
fn a_deck_liggghts_refuses_comes_back_with_its_error_line() {
    let Some(_serial) =
        liggghts_available("a_deck_liggghts_refuses_comes_back_with_its_error_line")
    else {
        return;
    };
    let scene = load("restitution", &["scene.duration=0.01"]);
    // Outside the box: LIGGGHTS's read_data cannot place it.
    let p = InitialParticles {
        position: vec![[0.5, 0.0, 0.05]],
        velocity: vec![[0.0; 3]],
        angular_velocity: vec![[0.0; 3]],
        radius: vec![0.005],
        material: vec![0],
    };
    let plan = Plan::with_particles(&scene, p).expect("plan");
    let dir = tempfile::tempdir().unwrap();
    let start = Instant::now();
    let mut side = LiggghtsFiles::new(&plan, dir.path()).expect("the deck is written");
    let err = side
        .advance(1)
        .expect_err("LIGGGHTS accepted an atom outside the box");
    let msg = err.to_string();
    assert!(msg.contains("ERROR"), "{msg}");
    assert!(msg.contains("--particles liggghts-files"), "{msg}");
    assert!(start.elapsed() < Duration::from_secs(20), "{msg}");
    eprintln!("{msg}");
}

/// Needs no LIGGGHTS: with none on PATH the run says how to install it.
#[test]
fn without_liggghts_the_error_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .arg("run")
        .arg(case("restitution"))
        .args(["--particles", "liggghts-files", "--quiet", "--out"])
        .arg(dir.path().join("run"))
        .env("PATH", dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("LIGGGHTS is not installed"), "{stderr}");
    assert!(
        stderr.contains("sudo bash scripts/install-external.sh"),
        "{stderr}"
    );
}
