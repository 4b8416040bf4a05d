//! SIGINT or SIGTERM during a run: the run stops at the next step boundary, writes
//! summary.json with `status = "interrupted"` and a checkpoint that continues the run bit for
//! bit, and exits 130; a second signal ends the process at once. The runs are child processes
//! of the binary, sent the signals with `kill`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn case(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(format!("{name}.toml"))
}

const BED: [&str; 4] = [
    "particles.0.count=600",
    "scene.duration=0.15",
    "output.interval=0.005",
    "output.csv=true",
];

fn fluidize(name: &str, set: &[&str], out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fluidize"));
    c.arg("run").arg(case(name));
    for s in set {
        c.args(["--set", s]);
    }
    c.args(["--quiet", "--out"]).arg(out).args(extra);
    c
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill")
        .success();
    assert!(ok, "kill -{name} failed");
}

/// Sends SIGINT to the run's whole process group (as a terminal's Ctrl-C does) and checks
/// that it exits 130 with an interrupted summary in `dir`.
fn interrupt_group(child: &mut Child, dir: &Path) {
    let pid = child.id();
    let group = Command::new("kill")
        .args(["-INT", "--", &format!("-{pid}")])
        .status()
        .expect("kill");
    assert!(group.success());
    let (code, stderr) = wait(child, Duration::from_secs(60));
    assert_eq!(code, Some(130), "{stderr}");
    assert_eq!(summary(dir)["status"], "interrupted");
}

/// Waits until `file` has more than `lines` lines (the run is under way).
fn wait_for_rows(child: &mut Child, file: &Path, lines: usize) {
    let start = Instant::now();
    loop {
        let n = std::fs::read_to_string(file).map_or(0, |t| t.lines().count());
        if n > lines {
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before it could be interrupted");
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no rows in {file:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait(child: &mut Child, limit: Duration) -> (Option<i32>, String) {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            start.elapsed() < limit,
            "the run did not stop within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output_ref()
}

trait WaitRef {
    fn wait_with_output_ref(&mut self) -> (Option<i32>, String);
}

impl WaitRef for Child {
    fn wait_with_output_ref(&mut self) -> (Option<i32>, String) {
        let status = self.wait().unwrap();
        let mut err = String::new();
        if let Some(mut e) = self.stderr.take() {
            use std::io::Read;
            e.read_to_string(&mut err).unwrap();
        }
        (status.code(), err)
    }
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn an_interrupted_coupled_run_writes_its_summary_and_a_checkpoint_that_continues_it_exactly() {
    for sig in ["INT", "TERM"] {
        let a = tempfile::tempdir().unwrap();
        let b = tempfile::tempdir().unwrap();
        let ran = fluidize("fluidized_bed", &BED, a.path(), &[])
            .status()
            .expect("uninterrupted run");
        assert!(ran.success());

        let mut child = fluidize("fluidized_bed", &BED, b.path(), &[])
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the run");
        wait_for_rows(&mut child, &b.path().join("timeseries.csv"), 3);
        signal(&child, sig);
        let (code, stderr) = wait(&mut child, Duration::from_secs(30));
        assert_eq!(code, Some(130), "SIG{sig}: {stderr}");
        assert!(stderr.contains("interrupted"), "{stderr}");
        let s = summary(b.path());
        assert_eq!(s["status"], "interrupted", "SIG{sig}");
        let done = s["steps"]["fluid"].as_u64().unwrap();
        let total = summary(a.path())["steps"]["fluid"].as_u64().unwrap();
        assert!(done > 0 && done < total, "stopped at {done} of {total}");
        let cp = b.path().join("checkpoint.bin");
        assert!(cp.exists(), "no checkpoint");

        let o = fluidize("fluidized_bed", &BED, b.path(), &["--restart"])
            .arg(&cp)
            .output()
            .expect("restart");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(summary(b.path())["status"], "completed");
        let (ca, cb) = (
            std::fs::read(a.path().join("checkpoint.bin")).unwrap(),
            std::fs::read(&cp).unwrap(),
        );
        assert!(
            ca == cb,
            "SIG{sig}: the continued run's final state differs"
        );
        assert_eq!(
            std::fs::read_to_string(a.path().join("timeseries.csv")).unwrap(),
            std::fs::read_to_string(b.path().join("timeseries.csv")).unwrap()
        );
        assert_eq!(summary(a.path())["metrics"], summary(b.path())["metrics"]);
    }
}

/// Frozen beds interrupted and restarted: their particles' cells, spread once at the first
/// step, come back from the checkpoint, and what that spreading derived and the checkpoint
/// does not hold (the neighbourhood drag's void fractions, a large body's cells) is rebuilt
/// by spreading the unchanged particles once more; each run ends as the uninterrupted one.
#[test]
fn interrupted_frozen_beds_continue_exactly() {
    // The Ergun case on a finer grid, so that its 50 CFD steps take a while.
    frozen_bed_continues_exactly(
        "ergun",
        &[
            "scene.duration=0.3",
            "fluid.cells=[16, 16, 64]",
            "output.interval=0.006",
        ],
    );
    // The liquid bed held where it was poured, its drag at each bead's neighbourhood.
    frozen_bed_continues_exactly(
        "liquid_fluidized_bed",
        &[
            "dem.frozen=true",
            "scene.duration=30.0",
            "output.interval=0.5",
        ],
    );
    // A fictitious-particle sphere held in a held bed.
    frozen_bed_continues_exactly(
        "large_sphere_light",
        &[
            "dem.frozen=true",
            "scene.duration=1.0",
            "output.interval=0.02",
        ],
    );
}

fn frozen_bed_continues_exactly(name: &str, set: &[&str]) {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    assert!(fluidize(name, set, a.path(), &[])
        .status()
        .unwrap()
        .success());
    let mut child = fluidize(name, set, b.path(), &[])
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the run");
    wait_for_rows(&mut child, &b.path().join("timeseries.csv"), 3);
    signal(&child, "INT");
    let (code, stderr) = wait(&mut child, Duration::from_secs(30));
    assert_eq!(code, Some(130), "{name}: {stderr}");
    assert_eq!(summary(b.path())["status"], "interrupted", "{name}");
    let cp = b.path().join("checkpoint.bin");
    let o = fluidize(name, set, b.path(), &["--restart"])
        .arg(&cp)
        .output()
        .expect("restart");
    assert!(
        o.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (ca, cb) = (
        std::fs::read(a.path().join("checkpoint.bin")).unwrap(),
        std::fs::read(&cp).unwrap(),
    );
    assert!(
        ca == cb,
        "{name}: the continued frozen bed's final state differs"
    );
    assert_eq!(
        std::fs::read_to_string(a.path().join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(b.path().join("timeseries.csv")).unwrap(),
        "{name}: timeseries.csv differs"
    );
    assert_eq!(
        summary(a.path())["metrics"],
        summary(b.path())["metrics"],
        "{name}"
    );
}

/// A DEM-only run whose one sample interval is the whole run: the first signal is seen at
/// the next step boundary (the native DEM looks every few hundred steps), not at the end.
#[test]
fn a_dem_only_run_stops_soon_after_a_signal_and_a_second_signal_ends_it_at_once() {
    let set = ["scene.duration=5.0", "output.interval=5.0"];
    let dir = tempfile::tempdir().unwrap();
    let mut child = fluidize("packing", &set, dir.path(), &[])
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the run");
    wait_for_rows(&mut child, &dir.path().join("timeseries.csv"), 1);
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "INT");
    let (code, stderr) = wait(&mut child, Duration::from_secs(20));
    assert_eq!(code, Some(130), "{stderr}");
    let s = summary(dir.path());
    assert_eq!(s["status"], "interrupted");
    assert!(s["sim_time_s"].as_f64().unwrap() < 5.0);
    assert!(dir.path().join("checkpoint.bin").exists());

    // Two signals: the process ends at once, before it writes its summary. SIGSTOP holds
    // the process while SIGINT and SIGTERM are both made pending; SIGCONT delivers them one
    // after the other, so the second finds the first's request.
    let dir = tempfile::tempdir().unwrap();
    let mut child = fluidize("fluidized_bed", &BED, dir.path(), &[])
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the run");
    wait_for_rows(&mut child, &dir.path().join("timeseries.csv"), 2);
    signal(&child, "STOP");
    signal(&child, "INT");
    signal(&child, "TERM");
    signal(&child, "CONT");
    let (code, _) = wait(&mut child, Duration::from_secs(20));
    assert_eq!(code, Some(130));
    assert!(
        !dir.path().join("summary.json").exists(),
        "the second signal did not end the run at once"
    );
}

/// An OpenFOAM run interrupted as a Ctrl-C at a terminal does (SIGINT to the whole process
/// group): the solver, in a group of its own, is stopped by fluidize, the shared-memory
/// segment removed, and the summary says `interrupted` (the OpenFOAM side writes no
/// checkpoint).
#[test]
fn an_interrupted_openfoam_run_removes_its_segment_and_writes_its_summary() {
    if let Err(e) = fluidize::backends::openfoam::fluid::find_program("fluidizeFoam") {
        if std::env::var_os("FLUIDIZE_REQUIRE_EXTERNAL").is_some() {
            panic!("FLUIDIZE_REQUIRE_EXTERNAL is set but {e}");
        }
        eprintln!("OpenFOAM adapter not built: skipping ({e})");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let set = ["scene.duration=2.0", "output.interval=0.002"];
    let mut command = fluidize(
        "settling_sphere",
        &set,
        dir.path(),
        &["--fluid", "openfoam"],
    );
    std::os::unix::process::CommandExt::process_group(&mut command, 0);
    let mut child = command
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the run");
    wait_for_rows(&mut child, &dir.path().join("timeseries.csv"), 3);
    let pid = child.id();
    interrupt_group(&mut child, dir.path());
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(&format!("-{pid}-")) || n.contains(&format!("{pid}-")))
                .filter(|n| n.ends_with(".shm"))
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "segments left behind: {left:?}");
}

/// A run with the stock LIGGGHTS binary through named pipes, interrupted as a Ctrl-C at a
/// terminal does: LIGGGHTS is ended, its pipes removed, and the summary says `interrupted`.
#[test]
fn an_interrupted_liggghts_files_run_ends_liggghts_and_removes_its_pipes() {
    let found = Command::new("sh")
        .args(["-c", "command -v liggghts"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var_os("FLUIDIZE_REQUIRE_EXTERNAL").is_some() {
            panic!("FLUIDIZE_REQUIRE_EXTERNAL is set but liggghts is not on PATH");
        }
        eprintln!("liggghts not on PATH: skipping");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let set = ["scene.duration=5.0"];
    let extra = ["--particles", "liggghts-files"];
    let mut command = fluidize("settling_sphere", &set, dir.path(), &extra);
    std::os::unix::process::CommandExt::process_group(&mut command, 0);
    let mut child = command
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the run");
    wait_for_rows(&mut child, &dir.path().join("timeseries.csv"), 3);
    let side = dir.path().join("liggghts-files");
    let liggghts = std::fs::read_to_string(side.join("liggghts.pid")).expect("liggghts.pid");
    assert!(side.join("coupling").exists(), "no pipes while it runs");
    interrupt_group(&mut child, dir.path());
    assert!(
        !side.join("coupling").exists(),
        "the pipes were left behind"
    );
    let alive = Path::new("/proc").join(liggghts.trim()).exists();
    assert!(!alive, "LIGGGHTS (pid {}) still runs", liggghts.trim());
}
