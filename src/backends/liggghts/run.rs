//! Running the stock `liggghts` binary on a deck as a child process, and reading from its
//! log the loop time (`Loop time of X on P procs for N steps with M atoms`) and the
//! breakdown of that time by stage (Pair, Neigh, Comm, Modify, Output, Other).

use super::{DeckFiles, LiggghtsError, RunFailure};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// The log LIGGGHTS writes in the working directory (`-log`).
pub const LOG_FILE: &str = "log.liggghts";
/// Where LIGGGHTS's screen output (stdout and stderr) goes, in the working directory.
pub const STDOUT_FILE: &str = "screen.liggghts";
/// Lines of the log carried by an error.
const TAIL_LINES: usize = 20;

/// Seconds and share of the loop time of one stage of the LIGGGHTS breakdown.
#[derive(Debug, Clone, PartialEq)]
pub struct StageTime {
    /// Stage name as LIGGGHTS groups it: Pair, Neigh, Comm, Modify, Output, Other
    /// (the log's abbreviations `Outpt`, `Modfy` spelled out).
    pub stage: String,
    /// Seconds (average over processes).
    pub seconds: f64,
    /// Percent of the loop time.
    pub percent: f64,
}

/// The timing of one LIGGGHTS run, as its log reports it, plus our own wall clock.
#[derive(Debug, Clone, PartialEq)]
pub struct LiggghtsRun {
    /// `Loop time of X`: seconds of the time loop (the `run` command), s.
    pub loop_time_s: f64,
    /// MPI processes.
    pub procs: u32,
    /// Steps of the run.
    pub steps: u64,
    /// Atoms at the end of the run.
    pub atoms: u64,
    /// The breakdown of the loop time, in the log's order.
    pub stages: Vec<StageTime>,
    /// `Memory usage per processor = X Mbytes` before the last run: LIGGGHTS's own count of
    /// the arrays it allocated (not the process's resident set), MiB; None without the line.
    pub memory_mbytes: Option<f64>,
    /// Wall time of the whole child process (start-up and reading the data file
    /// included), measured by us, s.
    pub wall_time_s: f64,
    /// The log file.
    pub log: PathBuf,
}

impl LiggghtsRun {
    /// Particle-steps per second of the loop: atoms * steps / loop time.
    pub fn particle_steps_per_second(&self) -> f64 {
        self.atoms as f64 * self.steps as f64 / self.loop_time_s
    }

    /// Seconds of one stage by name (`"Pair"`, `"Neigh"`, ...), if the log had it.
    pub fn stage_seconds(&self, stage: &str) -> Option<f64> {
        self.stages
            .iter()
            .find(|s| s.stage == stage)
            .map(|s| s.seconds)
    }
}

/// The `liggghts` executable on PATH.
pub fn find_liggghts() -> Result<PathBuf, LiggghtsError> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    find_in(&path)
}

fn find_in(path: &std::ffi::OsStr) -> Result<PathBuf, LiggghtsError> {
    for dir in std::env::split_paths(path) {
        let candidate = dir.join("liggghts");
        if is_executable(&candidate) {
            return Ok(candidate);
        }
    }
    Err(LiggghtsError::NotInstalled {
        searched: path.to_string_lossy().into_owned(),
    })
}

fn is_executable(path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::metadata(path)
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    }
    #[cfg(not(unix))]
    {
        path.is_file()
    }
}

/// Runs `liggghts -in DECK/in.fluidize -log WORKDIR/log.liggghts` in `workdir` (created if
/// missing), its screen output to `WORKDIR/screen.liggghts`, waits for it and reads the
/// timing from the log. A non-zero exit or an `ERROR` line in the log is an error carrying
/// LIGGGHTS's own error line and the last lines of the log.
pub fn run_liggghts(deck: &DeckFiles, workdir: &Path) -> Result<LiggghtsRun, LiggghtsError> {
    let exe = find_liggghts()?;
    std::fs::create_dir_all(workdir).map_err(|source| LiggghtsError::Io {
        action: "creating the working directory",
        path: workdir.to_path_buf(),
        source,
    })?;
    // Absolute: LIGGGHTS runs in `workdir`, so a relative `-log workdir/log.liggghts` would
    // point below it (the README's `fluidize bench` with its default out/bench did).
    let workdir = &std::path::absolute(workdir).map_err(|source| LiggghtsError::Io {
        action: "resolving the working directory",
        path: workdir.to_path_buf(),
        source,
    })?;
    let input = &std::path::absolute(&deck.input).map_err(|source| LiggghtsError::Io {
        action: "resolving the input script",
        path: deck.input.clone(),
        source,
    })?;
    let log = workdir.join(LOG_FILE);
    let screen_path = workdir.join(STDOUT_FILE);
    // A stale log from an earlier run must not be read as this run's.
    match std::fs::remove_file(&log) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(LiggghtsError::Io {
                action: "removing the old log",
                path: log,
                source: e,
            })
        }
        _ => {}
    }
    let screen = std::fs::File::create(&screen_path).map_err(|source| LiggghtsError::Io {
        action: "creating",
        path: screen_path.clone(),
        source,
    })?;
    let screen_err = screen.try_clone().map_err(|source| LiggghtsError::Io {
        action: "opening",
        path: screen_path.clone(),
        source,
    })?;
    let mut command = Command::new(&exe);
    command
        .arg("-in")
        .arg(input)
        .arg("-log")
        .arg(&log)
        .current_dir(workdir)
        .stdin(Stdio::null())
        .stdout(screen)
        .stderr(screen_err);
    let shown = format!(
        "{} -in {} -log {}",
        exe.display(),
        input.display(),
        log.display()
    );
    let start = Instant::now();
    let status = command.status().map_err(|source| LiggghtsError::Spawn {
        command: shown.clone(),
        workdir: workdir.to_path_buf(),
        source,
    })?;
    let wall_time_s = start.elapsed().as_secs_f64();

    // The log may be missing when LIGGGHTS died before opening it: fall back to the screen.
    let (text, shown_log) = match std::fs::read_to_string(&log) {
        Ok(t) => (t, log.clone()),
        Err(_) => (
            std::fs::read_to_string(&screen_path).unwrap_or_default(),
            screen_path.clone(),
        ),
    };
    // LIGGGHTS writes its ERROR line to the screen and the log; the log of a process that
    // exits on an error is not always flushed, so look at both.
    let screen_text = std::fs::read_to_string(&screen_path).unwrap_or_default();
    let error_line = text
        .lines()
        .chain(screen_text.lines())
        .find(|l| l.trim_start().starts_with("ERROR"))
        .map(|l| l.trim().to_string());
    if !status.success() || error_line.is_some() {
        return Err(LiggghtsError::Rejected(Box::new(RunFailure {
            command: shown,
            workdir: workdir.to_path_buf(),
            status: status.to_string(),
            error_line,
            log: shown_log,
            log_tail: tail(&text, TAIL_LINES),
        })));
    }
    let mut run = parse_log(&text).map_err(|message| LiggghtsError::LogFormat {
        log: log.clone(),
        message,
    })?;
    run.wall_time_s = wall_time_s;
    run.log = log;
    Ok(run)
}

/// The last `n` lines of a text.
fn tail(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Reads the last `Loop time` line of a LIGGGHTS log and the breakdown table after it.
/// `wall_time_s` and `log` of the result are left empty for the caller.
pub fn parse_log(text: &str) -> Result<LiggghtsRun, String> {
    let lines: Vec<&str> = text.lines().collect();
    let at = lines
        .iter()
        .rposition(|l| l.starts_with("Loop time of "))
        .ok_or_else(|| "no `Loop time of ...` line (did the run finish?)".to_string())?;
    let (loop_time_s, procs, steps, atoms) = parse_loop_line(lines[at])?;
    let mut stages = Vec::new();
    for line in &lines[at + 1..] {
        let line = line.trim();
        if line.is_empty() {
            if stages.is_empty() {
                continue;
            }
            break;
        }
        match parse_stage_line(line) {
            Some(stage) => stages.push(stage),
            None if stages.is_empty() => continue,
            None => break,
        }
    }
    if stages.is_empty() {
        return Err(format!(
            "no `... time (%) = ...` breakdown after `{}`",
            lines[at]
        ));
    }
    let memory_mbytes = lines[..at]
        .iter()
        .rev()
        .find_map(|l| l.strip_prefix("Memory usage per processor = "))
        .and_then(|rest| rest.trim().strip_suffix("Mbytes"))
        .and_then(|v| v.trim().parse().ok());
    Ok(LiggghtsRun {
        loop_time_s,
        procs,
        steps,
        atoms,
        stages,
        memory_mbytes,
        wall_time_s: 0.0,
        log: PathBuf::new(),
    })
}

/// `Loop time of 0.28 on 1 procs for 400 steps with 300 atoms` (LAMMPS of 2013 writes
/// `procs`, later versions `procs (1 MPI x 1 OpenMP threads)`).
fn parse_loop_line(line: &str) -> Result<(f64, u32, u64, u64), String> {
    let bad = || format!("cannot read `{line}`");
    let words: Vec<&str> = line.split_whitespace().collect();
    let after = |key: &str| -> Result<&str, String> {
        words
            .iter()
            .position(|w| *w == key)
            .and_then(|i| words.get(i + 1).copied())
            .ok_or_else(bad)
    };
    let loop_time: f64 = after("of")?.parse().map_err(|_| bad())?;
    let procs: u32 = after("on")?.parse().map_err(|_| bad())?;
    let steps: u64 = after("for")?.parse().map_err(|_| bad())?;
    let atoms: u64 = after("with")?.parse().map_err(|_| bad())?;
    Ok((loop_time, procs, steps, atoms))
}

/// `Pair  time (%) = 0.2211 (78.9)`.
fn parse_stage_line(line: &str) -> Option<StageTime> {
    let (name, rest) = line.split_once(" time (%) = ")?;
    let name = name.trim();
    let (seconds, percent) = rest.split_once('(')?;
    let seconds: f64 = seconds.trim().parse().ok()?;
    let percent: f64 = percent.trim().trim_end_matches(')').trim().parse().ok()?;
    let stage = match name {
        "Outpt" => "Output",
        "Modfy" => "Modify",
        other => other,
    };
    Some(StageTime {
        stage: stage.to_string(),
        seconds,
        percent,
    })
}

#[cfg(test)]
mod tests {

    /// Runs of the stock binary in these tests are serialised: two LIGGGHTS processes
    /// starting at once (MPI singleton start-up) were seen to exit 1 with no output at all.
    static LIGGGHTS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

    /// The lock on LIGGGHTS runs when LIGGGHTS is there. Without it the test is skipped
    /// with a note, except when `FLUIDIZE_REQUIRE_EXTERNAL` is set (CI installs LIGGGHTS
    /// and sets it): then a missing LIGGGHTS fails the test, never a silent skip.
    pub(crate) fn liggghts_available(test: &str) -> Option<std::sync::MutexGuard<'static, ()>> {
        match find_liggghts() {
            Ok(_) => Some(LIGGGHTS_LOCK.lock().unwrap_or_else(|e| e.into_inner())),
            Err(e) if std::env::var_os("FLUIDIZE_REQUIRE_EXTERNAL").is_some() => {
                panic!("{test}: FLUIDIZE_REQUIRE_EXTERNAL is set but {e}")
            }
            Err(_) => {
                eprintln!("LIGGGHTS not installed: skipping {test}");
                None
            }
        }
    }

    use super::*;

    #[test]
    fn missing_binary_says_how_to_install() {
        let err = find_in(std::ffi::OsStr::new("/nonexistent/bin")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("LIGGGHTS is not installed"), "{msg}");
        assert!(
            msg.contains("sudo bash scripts/install-external.sh"),
            "{msg}"
        );
        assert!(
            msg.contains("apt-get install -y liggghts libliggghts-dev"),
            "{msg}"
        );
    }

    /// The end of a real log: LIGGGHTS-PUBLIC 3.8.0 (Debian), bench_pour, 20,000 steps.
    const REAL_LOG: &str = "\
Memory usage per processor = 12.9141 Mbytes
   18000    20000  3.0637436e-05 
   20000    20000  1.0283671e-05 
Loop time of 92.27 on 1 procs for 20000 steps with 20000 atoms, finish time Sun Dec 13 03:32:12 2026


Pair  time (%) = 67.1842 (72.8127)
Neigh time (%) = 7.48268 (8.10955)
Comm  time (%) = 0.232842 (0.252349)
Outpt time (%) = 0.00088761 (0.000961971)
Other time (%) = 17.3693 (18.8245)

Nlocal:    20000 ave 20000 max 20000 min
Histogram: 1 0 0 0 0 0 0 0 0 0
Nghost:    0 ave 0 max 0 min
Neighbor list builds = 566
Dangerous builds = 0
";

    #[test]
    fn parses_a_real_log() {
        let run = parse_log(REAL_LOG).unwrap();
        assert_eq!(run.loop_time_s, 92.27);
        assert_eq!((run.procs, run.steps, run.atoms), (1, 20000, 20000));
        let names: Vec<&str> = run.stages.iter().map(|s| s.stage.as_str()).collect();
        assert_eq!(names, ["Pair", "Neigh", "Comm", "Output", "Other"]);
        assert_eq!(run.stage_seconds("Pair"), Some(67.1842));
        assert_eq!(run.stages[0].percent, 72.8127);
        assert_eq!(run.stage_seconds("Output"), Some(0.00088761));
        assert_eq!(run.stages[4].percent, 18.8245);
        assert_eq!(run.memory_mbytes, Some(12.9141));
        let rate = run.particle_steps_per_second();
        assert!((rate - 4.0e8 / 92.27).abs() < 1e-6 * rate);
    }

    #[test]
    fn the_last_run_of_a_log_counts() {
        let two = format!(
            "Loop time of 1.5 on 1 procs for 10 steps with 5 atoms\n\nPair  time (%) = 1 (66.7)\nOther time (%) = 0.5 (33.3)\n\n{REAL_LOG}"
        );
        assert_eq!(parse_log(&two).unwrap().steps, 20000);
    }

    #[test]
    fn loop_line_of_later_lammps_versions() {
        let text = "Loop time of 2.5 on 4 procs (4 MPI x 1 OpenMP threads) for 100 steps with 64 atoms\n\nPair  time (%) = 2 (80)\n";
        let run = parse_log(text).unwrap();
        assert_eq!(
            (run.loop_time_s, run.procs, run.steps, run.atoms),
            (2.5, 4, 100, 64)
        );
    }

    #[test]
    fn log_without_breakdown_is_an_error() {
        let err = parse_log("Loop time of 1 on 1 procs for 10 steps with 5 atoms\n\nNlocal: 5\n")
            .unwrap_err();
        assert!(err.contains("breakdown"), "{err}");
    }

    #[test]
    fn log_without_loop_line_is_an_error() {
        let err = parse_log("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\nrun 10\n").unwrap_err();
        assert!(err.contains("Loop time"), "{err}");
    }

    /// Writes the small scene's deck and runs it when LIGGGHTS is installed (skipped, with
    /// a note, when it is not).
    #[test]
    fn small_scene_runs_in_liggghts() {
        use crate::backends::liggghts::deck::tests::{
            plan_from, random_packing, scene_from, SMALL_SCENE,
        };
        let Some(_serial) = liggghts_available("small_scene_runs_in_liggghts") else {
            return;
        };
        let dir = tempfile::tempdir().unwrap();
        let plan = plan_from(&scene_from(SMALL_SCENE));
        let p = random_packing(300, 0.001, [0.0; 3], [0.02, 0.02, 0.04], 3);
        let deck = crate::backends::liggghts::write_deck(&plan, &p, 1e-5, 400, dir.path()).unwrap();
        let run = run_liggghts(&deck, &dir.path().join("work")).unwrap();
        assert_eq!((run.steps, run.atoms, run.procs), (400, 300, 1));
        assert!(run.loop_time_s > 0.0 && run.wall_time_s >= run.loop_time_s);
        assert!(run.stage_seconds("Pair").is_some(), "{run:?}");
    }

    /// Every family the deck writer maps (two materials, pair override, EPSD and CDT
    /// rolling, periodic, open and wall faces, plane and cylinder walls, hooke) is
    /// accepted by the installed LIGGGHTS.
    #[test]
    fn deck_variants_are_accepted_by_liggghts() {
        use crate::backends::liggghts::deck::tests::{
            plan_from, random_packing, scene_from, MIX_SCENE,
        };
        use crate::scene::{ContactModel, RollingModel};
        let Some(_serial) = liggghts_available("deck_variants_are_accepted_by_liggghts") else {
            return;
        };
        let mut p = random_packing(40, 0.002, [0.04, 0.05, 0.13], [0.06, 0.15, 0.17], 5);
        for (i, m) in p.material.iter_mut().enumerate() {
            *m = (i % 2) as u16;
        }
        for (model, rolling) in [
            (ContactModel::Hertz, RollingModel::Epsd),
            (ContactModel::Hertz, RollingModel::ConstantTorque),
            (ContactModel::Linear, RollingModel::None),
        ] {
            let mut scene = scene_from(MIX_SCENE);
            scene.contact.model = model;
            scene.contact.rolling = rolling;
            let dir = tempfile::tempdir().unwrap();
            let deck =
                crate::backends::liggghts::write_deck(&plan_from(&scene), &p, 1e-6, 20, dir.path())
                    .unwrap();
            let run = run_liggghts(&deck, dir.path())
                .unwrap_or_else(|e| panic!("{model} {rolling}: {e}"));
            assert_eq!((run.steps, run.atoms), (20, 40), "{model} {rolling}");
            if std::env::var_os("FLUIDIZE_SHOW_WARNINGS").is_some() {
                let log = std::fs::read_to_string(&run.log).unwrap();
                let lines: Vec<&str> = log.lines().collect();
                for (i, w) in lines.iter().enumerate() {
                    if w.contains("WARNING") {
                        eprintln!(
                            "{model} {rolling}: {}",
                            lines[i..(i + 6).min(lines.len())].join(" | ")
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn rejected_deck_carries_liggghts_error_line() {
        use crate::backends::liggghts::deck::tests::{
            plan_from, random_packing, scene_from, SMALL_SCENE,
        };
        let Some(_serial) = liggghts_available("rejected_deck_carries_liggghts_error_line") else {
            return;
        };
        let dir = tempfile::tempdir().unwrap();
        let plan = plan_from(&scene_from(SMALL_SCENE));
        let p = random_packing(5, 0.001, [0.0; 3], [0.02, 0.02, 0.04], 3);
        let deck = crate::backends::liggghts::write_deck(&plan, &p, 1e-5, 10, dir.path()).unwrap();
        let script = std::fs::read_to_string(&deck.input).unwrap();
        std::fs::write(&deck.input, script.replace("nve/sphere", "nve/sphere_typo")).unwrap();
        // Under load, LIGGGHTS has been seen (a few times in many loaded test runs) to exit 1
        // at start-up before it opens its log or reads a line of the deck, printing nothing;
        // that failure is still reported (with the screen's tail instead of the log's). Such
        // a start-up failure is retried, at most five times; what is tested is that when LIGGGHTS
        // gets to the deck, its own ERROR line is carried in the error.
        // Seen to fail three times in a row on a loaded machine: up to six tries, a second apart.
        const START_ATTEMPTS: u32 = 6;
        let mut attempts = 0;
        let err = loop {
            let err = run_liggghts(&deck, dir.path()).unwrap_err();
            let LiggghtsError::Rejected(failure) = &err else {
                panic!("{err}")
            };
            let started = failure.log.file_name() == Some(std::ffi::OsStr::new(LOG_FILE));
            attempts += 1;
            if started || attempts == START_ATTEMPTS {
                break err;
            }
            eprintln!("LIGGGHTS did not start (attempt {attempts}), retrying: {err}");
            std::thread::sleep(std::time::Duration::from_secs(1));
        };
        let msg = err.to_string();
        let LiggghtsError::Rejected(failure) = &err else {
            unreachable!("checked in the loop")
        };
        let line = failure
            .error_line
            .as_deref()
            .expect("LIGGGHTS wrote an ERROR line");
        assert!(line.contains("nve/sphere_typo"), "{line}");
        eprintln!("{msg}");
        assert!(msg.contains("ERROR"), "{msg}");
        assert!(msg.contains("last lines of"), "{msg}");
    }

    /// The benchmark scene `cases/bench_pour.toml` in LIGGGHTS from the plan's particles
    /// (the inserter's, as the native side gets them), for measuring (about 90 s):
    /// `cargo test --lib bench_pour_in_liggghts -- --ignored --nocapture`.
    /// `FLUIDIZE_BENCH_STEPS` shortens the run; `FLUIDIZE_BENCH_DIR` keeps the deck and log.
    #[test]
    #[ignore = "runs LIGGGHTS for about 90 s"]
    fn bench_pour_in_liggghts() {
        let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/bench_pour.toml");
        let scene = crate::scene::load(&case, &[]).unwrap();
        let start = Instant::now();
        let plan = crate::plan::Plan::new(&scene).unwrap();
        let p = &plan.initial;
        eprintln!(
            "inserted {} particles in {:.1} s",
            p.len(),
            start.elapsed().as_secs_f64()
        );
        let steps = std::env::var("FLUIDIZE_BENCH_STEPS")
            .ok()
            .map(|s| s.parse().unwrap())
            .unwrap_or(plan.dem.steps);
        let keep = std::env::var_os("FLUIDIZE_BENCH_DIR").map(PathBuf::from);
        let tmp = tempfile::tempdir().unwrap();
        let dir = keep.unwrap_or_else(|| tmp.path().to_path_buf());
        let deck =
            crate::backends::liggghts::write_deck(&plan, p, plan.dem.dt, steps, &dir).unwrap();
        let run = run_liggghts(&deck, &dir).unwrap();
        eprintln!(
            "LIGGGHTS bench_pour: {} atoms, {} steps, loop {:.2} s (wall {:.2} s), {:.3e} particle-steps/s",
            run.atoms,
            run.steps,
            run.loop_time_s,
            run.wall_time_s,
            run.particle_steps_per_second()
        );
        for s in &run.stages {
            eprintln!("  {:<7} {:>9.3} s {:>6.2} %", s.stage, s.seconds, s.percent);
        }
        assert_eq!(run.atoms as usize, p.len(), "no particle lost");
    }
}
