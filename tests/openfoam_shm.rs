//! The shared-memory exchange with the OpenFOAM side, from both ends:
//!
//! - the constants of src/backends/openfoam/shm/mod.rs against adapters/openfoam/fluidizeShm.H,
//!   the layout's single authority (parsed here; runs everywhere);
//! - a round trip through `shmEcho` (the C++ side of the exchange without OpenFOAM, built by
//!   adapters/openfoam/build.sh): every array we send comes back transformed as shmEcho
//!   documents, over several steps, then a clean shutdown and the segment removed;
//! - a layout version mismatch refused by the C++ side, naming both versions;
//! - a solver that crashes mid-run is reported within seconds with its log's tail, and the
//!   segment is removed.
//!
//! Without the built adapter the C++ tests are skipped with a note, except when
//! FLUIDIZE_REQUIRE_EXTERNAL is set (CI builds the adapter and sets it): then they fail.

use fluidize::backends::openfoam::fluid::{find_program, SolverProcess};
use fluidize::backends::openfoam::shm::{self, Array, Segment};
use fluidize::backends::openfoam::OpenFoamError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn adapter_program(test: &str, name: &str) -> Option<PathBuf> {
    match find_program(name) {
        Ok(p) => Some(p),
        Err(e) => {
            if std::env::var_os("FLUIDIZE_REQUIRE_EXTERNAL").is_some() {
                panic!("{test}: FLUIDIZE_REQUIRE_EXTERNAL is set but {e}");
            }
            eprintln!("OpenFOAM adapter not built: skipping {test} ({e})");
            None
        }
    }
}

/// `constexpr std::uintNN_t NAME = VALUE;` lines of the header.
fn header_constants() -> BTreeMap<String, u64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("adapters/openfoam/fluidizeShm.H");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let Some(rest) = line.trim().strip_prefix("constexpr std::uint") else {
            continue;
        };
        let (_, rest) = rest.split_once(' ').expect("type then name");
        let (name, value) = rest.split_once('=').expect("NAME = VALUE;");
        let value = value.trim().trim_end_matches(';').trim();
        let v = match value.strip_prefix("0x") {
            Some(hex) => u64::from_str_radix(hex, 16),
            None => value.parse::<u64>(),
        }
        .unwrap_or_else(|e| panic!("{line}: {e}"));
        out.insert(name.trim().to_string(), v);
    }
    out
}

#[test]
fn rust_constants_match_the_layout_header() {
    let c = header_constants();
    assert!(c.len() >= 40, "parsed only {} constants", c.len());
    for (name, value) in shm::LAYOUT_CONSTANTS {
        assert_eq!(
            c.get(*name),
            Some(value),
            "{name}: fluidizeShm.H says {:?}, shm.rs {value}",
            c.get(*name)
        );
    }
    // And nothing in the header that Rust lacks.
    for name in c.keys() {
        assert!(
            shm::LAYOUT_CONSTANTS.iter().any(|(n, _)| n == name),
            "{name} of fluidizeShm.H has no Rust counterpart in LAYOUT_CONSTANTS"
        );
    }
}

fn start_echo(
    program: &Path,
    dir: &Path,
    cells: usize,
    points: usize,
    extra: &[&str],
) -> Result<SolverProcess, OpenFoamError> {
    let seg = Segment::create(dir, cells, points)?;
    let args: Vec<std::ffi::OsString> = extra.iter().map(|s| s.into()).collect();
    SolverProcess::start(program, &args, dir, &dir.join("log.shmEcho"), seg)
}

#[test]
fn round_trip_through_the_cpp_side() {
    let Some(echo) = adapter_program("round_trip_through_the_cpp_side", "shmEcho") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let cells = 7;
    let mut p = start_echo(&echo, dir.path(), cells, 4, &[]).unwrap();
    let seg_path = p.segment().path().to_path_buf();
    assert!(seg_path.exists());
    // Written once by the C++ side.
    let cc = p.segment().f64s(Array::CellCentres).to_vec();
    let cv = p.segment().f64s(Array::CellVolumes).to_vec();
    for i in 0..cells {
        assert_eq!(
            &cc[3 * i..3 * i + 3],
            &[i as f64, 2.0 * i as f64, 3.0 * i as f64]
        );
        assert_eq!(cv[i], i as f64 + 0.5);
    }
    for step in 1..=3u32 {
        let s = step as f64;
        let seg = p.segment_mut();
        for i in 0..cells {
            let x = i as f64;
            seg.f64s_mut(Array::VoidFraction)[i] = 0.5 + 0.01 * x;
            seg.f64s_mut(Array::VoidFractionOld)[i] = 0.4 + 0.001 * s;
            seg.f64s_mut(Array::Ksl)[i] = 1e3 * s + x;
            for a in 0..3 {
                seg.f64s_mut(Array::ParticleVelocity)[3 * i + a] = x + a as f64 + s;
                seg.f64s_mut(Array::ExplicitSource)[3 * i + a] = -0.5 * x * (a as f64 + 1.0);
            }
        }
        for f in 0..6 {
            seg.f64s_mut(Array::InletVelocity)[3 * f] = 10.0 * f as f64 + s;
        }
        seg.set_points(&[[2.5, 0.0, 0.0], [-1.0, 0.0, 0.0], [6.9, 1.0, 1.0]])
            .unwrap();
        seg.set_time(0.1 * s, 0.1);
        p.step(0.1 * s).unwrap();
        let seg = p.segment();
        for i in 0..cells {
            let e = seg.f64s(Array::VoidFraction)[i];
            let e0 = seg.f64s(Array::VoidFractionOld)[i];
            let k = seg.f64s(Array::Ksl)[i];
            assert_eq!(seg.f64s(Array::Pressure)[i], e + 10.0 * e0 + 100.0 * k);
            for a in 0..3 {
                let us = seg.f64s(Array::ParticleVelocity)[3 * i + a];
                let src = seg.f64s(Array::ExplicitSource)[3 * i + a];
                assert_eq!(seg.f64s(Array::Velocity)[3 * i + a], us + src);
                assert_eq!(seg.f64s(Array::PressureGradient)[3 * i + a], 2.0 * src);
            }
        }
        assert_eq!(&seg.point_cells()[..3], &[2, -1, 6]);
        for f in 0..6 {
            assert_eq!(seg.f64s(Array::PatchFlow)[f], 10.0 * f as f64 + s);
        }
        let st = seg.f64s(Array::SolverStats);
        assert_eq!(&st[..4], &[s, 0.1 * s, 0.1, 3.0]);
    }
    let status = p.stop().unwrap();
    assert!(status.success(), "shmEcho exit {status}");
    let log = std::fs::read_to_string(dir.path().join("log.shmEcho")).unwrap();
    assert!(log.contains("shutdown after 3 steps"), "log: {log}");
    drop(p);
    assert!(!seg_path.exists(), "segment left behind");
}

#[test]
fn the_cpp_side_refuses_another_layout_version_naming_both() {
    let Some(echo) = adapter_program("the_cpp_side_refuses_another_layout_version", "shmEcho")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut seg = Segment::create(dir.path(), 3, 0).unwrap();
    seg.set_layout_version(999);
    let path = seg.path().to_path_buf();
    let err = SolverProcess::start(&echo, &[], dir.path(), &dir.path().join("log"), seg)
        .err()
        .expect("a refusal");
    let text = err.to_string();
    assert!(
        text.contains("fluidize wrote version 999")
            && text.contains(&format!(
                "this solver speaks version {}",
                shm::LAYOUT_VERSION
            )),
        "{text}"
    );
    assert!(!path.exists(), "segment left behind after the refusal");
}

#[test]
fn the_cpp_side_refuses_a_corrupt_header_before_writing() {
    let Some(echo) = adapter_program("the_cpp_side_refuses_a_corrupt_header", "shmEcho") else {
        return;
    };
    let velocity = shm::OFF_OFFSETS + 8 * Array::Velocity as u64;
    for (off, value, expected) in [
        (
            velocity,
            1 << 40,
            "array 2's offset 1099511627776 is outside the segment",
        ),
        (velocity, u64::MAX - 7, "array 2's offset"),
        (velocity, 1000, "array 2's offset 1000"),
        (
            shm::OFF_N_POINTS_USED,
            5,
            "5 points to locate, the segment holds 2",
        ),
        (shm::OFF_N_CELLS, u64::MAX / 2, "do not fit the segment"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let mut seg = Segment::create(dir.path(), 3, 2).unwrap();
        seg.corrupt_header(off, value);
        let path = seg.path().to_path_buf();
        let err = SolverProcess::start(&echo, &[], dir.path(), &dir.path().join("log"), seg)
            .err()
            .expect("a refusal");
        let text = err.to_string();
        assert!(
            text.contains("corrupt exchange segment header") && text.contains(expected),
            "{value} at {off}: {text}"
        );
        assert!(!path.exists(), "segment left behind after the refusal");
    }
}

#[test]
fn a_solver_crash_mid_run_is_reported_within_seconds_with_its_log() {
    let Some(echo) = adapter_program("a_solver_crash_mid_run_is_reported", "shmEcho") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut p = start_echo(&echo, dir.path(), 3, 0, &["--crash-after", "2"]).unwrap();
    let path = p.segment().path().to_path_buf();
    p.step(0.1).unwrap();
    let t = Instant::now();
    let err = p.step(0.2).expect_err("the crash");
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "noticed after {:?}",
        t.elapsed()
    );
    let text = err.to_string();
    assert!(
        text.contains("crashing at step 2"),
        "no log tail in: {text}"
    );
    assert!(text.contains("exited"), "{text}");
    drop(p);
    assert!(!path.exists(), "segment left behind after the crash");
}

/// A solver stopped with SIGSTOP (alive, using no CPU time) is reported after the idle
/// timeout (15 s) with its log tail, not after the step timeout (600 s).
#[test]
fn a_frozen_solver_is_reported_after_the_idle_timeout_with_its_log() {
    let Some(echo) = adapter_program("a_frozen_solver_is_reported", "shmEcho") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut p = start_echo(&echo, dir.path(), 3, 0, &[]).unwrap();
    let path = p.segment().path().to_path_buf();
    p.step(0.1).unwrap();
    let stopped = std::process::Command::new("kill")
        .args(["-STOP", &p.pid().to_string()])
        .status()
        .unwrap();
    assert!(stopped.success());
    let t = Instant::now();
    let err = p.step(0.2).expect_err("a frozen solver answered");
    let waited = t.elapsed();
    assert!(
        waited >= Duration::from_secs(14) && waited < Duration::from_secs(40),
        "noticed after {waited:?}"
    );
    let text = err.to_string();
    assert!(text.contains("no CPU time"), "{text}");
    assert!(text.contains("log"), "no log named in: {text}");
    drop(p);
    assert!(
        !path.exists(),
        "segment left behind after the frozen solver"
    );
}
