//! LIGGGHTS 3.8 as the particle side through files (`--particles liggghts-files`): the
//! stock `liggghts` binary as a child process on the deck of [`super::deck`], exchanging
//! with fluidize through `fix couple/cfd couple_every N file DIR/` and
//! `fix couple/cfd/force/implicit`, the same fixes and arrays as the in-process side.
//!
//! The file protocol of LIGGGHTS 3.8 (`cfd_datacoupling_file.cpp`), one file per property,
//! the suffix being the token:
//! - at the end of every step where step % N == 0, LIGGGHTS pushes `x`, `v`, `radius`,
//!   `omega`: it opens `DIR/name0` for writing (after its first exchange only once that
//!   name exists again), writes the particle count and one row per atom in local index
//!   order (no ids, 6 significant digits) and renames it to `DIR/name1`. The peer reads
//!   `name1` and renames it back to `name0`;
//! - then it pulls `dragforce`, `hdtorque`, `Ksl`, `uf`, `KslRotation`, `KslExtra`, `ex`:
//!   it waits for `DIR/name0` to exist, reads it and renames it to `name1`; the peer
//!   writes the next answer to `name0`;
//! - a name it looks for and does not find costs a `sleep(10)`: ten seconds of nothing.
//!
//! How that stall is avoided, with no lag in the forces: **every exchange name is a named
//! pipe (FIFO)** that fluidize creates before LIGGGHTS starts and holds open for reading
//! and writing. LIGGGHTS's `stat` always finds the name, its writes go into the pipe, and
//! its reads block, without polling, until our answer is written: LIGGGHTS waits exactly
//! as long as our fluid step takes, never 10 s. The tokens are kept as LIGGGHTS expects:
//! each time it renames a pipe to `name1` we read (or write) it and rename it back to
//! `name0`, always before LIGGGHTS can look for that name again (it cannot leave an
//! exchange before we answered its pulls, and we answer only after restoring the names of
//! its pushes; each pull's name is restored before we write the next pull's answer, and
//! the last one before we read the next exchange). Our answers are written at full
//! precision (shortest round-trip form); its particles come with its 6 digits.
//!
//! The forces of exchange k (computed from the particles of step kN) act during the N
//! steps after it, as on the native and in-process sides: the deck creates the coupling
//! fix at a step after the run and resets the step to 0, so that LIGGGHTS exchanges at
//! step 0 (during setup) and at every N-th step (it skips the step a couple/cfd fix is
//! created on). Without a fluid the answers are zeros and N is the engine's sampling
//! interval (1 when a metric observes every step).
//!
//! The child runs in its own process group (a Ctrl-C reaches fluidize only; LIGGGHTS traps
//! SIGINT and SIGTERM and would go on) and, on Linux, gets SIGKILL if fluidize dies; it is
//! killed and reaped on every other exit path (`Drop`). All waits poll without blocking
//! and check the process between polls: a child that dies is a clear error within
//! milliseconds; one that uses no CPU time for [`ANSWER_TIMEOUT`] while we wait for it is
//! killed as not answering.

use super::{find_liggghts, write_deck, LiggghtsError, RunFailure};
use crate::particles::{
    ContactDiagnostics, DemError, FluidLoad, ParticleId, ParticleSide, ParticleState,
};
use crate::plan::{Plan, WallGeometry};
use crate::scene::{FaceKind, Scene};
use crate::vec3::{self, Vec3};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{ErrorKind, Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The input script of a file-coupled run, in the side's directory.
pub const FILES_INPUT: &str = "in.files";
/// The directory of the exchange pipes, in the side's directory.
pub const COUPLING_DIR: &str = "coupling";
/// LIGGGHTS's log, in the side's directory.
pub const FILES_LOG: &str = "log.liggghts";
/// LIGGGHTS's screen output, in the side's directory.
pub const FILES_SCREEN: &str = "screen.liggghts";
/// The child's process id, in the side's directory (for the user, and the kill test).
pub const PID_FILE: &str = "liggghts.pid";
/// How long LIGGGHTS may use no CPU time while we wait for it before it counts as not
/// answering: longer than one of its 10 s sleeps on a missing file (which the pipes
/// prevent), short enough to be "within seconds".
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(15);
/// LIGGGHTS's poll interval for a missing file (`sleep(10)` in cfd_datacoupling_file.cpp).
pub const LIGGGHTS_POLL_S: f64 = 10.0;

/// Properties LIGGGHTS pushes (scalar when true), in its order.
pub const PUSHED: [(&str, bool); 4] = [
    ("x", false),
    ("v", false),
    ("radius", true),
    ("omega", false),
];
/// Properties `couple/cfd/force/implicit` of LIGGGHTS 3.8 pulls (scalar when true), in
/// its order.
pub const PULLED: [(&str, bool); 7] = [
    ("dragforce", false),
    ("hdtorque", false),
    ("Ksl", true),
    ("uf", false),
    ("KslRotation", false),
    ("KslExtra", false),
    ("ex", false),
];

/// What one run's exchanges cost, as summary.json's `exchange` reports it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExchangeCost {
    /// Coupling exchanges done.
    pub count: u64,
    /// Seconds blocked waiting for LIGGGHTS: its particles (its DEM steps and its writing)
    /// and its reading of our answers.
    pub wait_s: f64,
    /// Seconds of our own side of the exchange: reading, parsing, formatting, writing.
    pub io_s: f64,
    /// Waits of 10 s or more (LIGGGHTS slept on a missing name: never expected here).
    pub stalls: u64,
}

/// One exchange name: the pipe, held open for reading and writing, not blocking.
struct Pipe {
    name: &'static str,
    scalar: bool,
    file: File,
}

/// The LIGGGHTS particle side, the stock binary over files.
pub struct LiggghtsFiles {
    exe: PathBuf,
    dir: PathBuf,
    coupling: PathBuf,
    input: PathBuf,
    log: PathBuf,
    screen: PathBuf,
    interval: u64,
    child: Option<Child>,
    pushed: Vec<Pipe>,
    pulled: Vec<Pipe>,
    dt: f64,
    step: u64,
    total_steps: u64,
    /// Exchanges whose particles were read, and whose answers were written.
    received: u64,
    answered: u64,
    state: ParticleState,
    diagnostics: ContactDiagnostics,
    walls: Vec<WallGeometry>,
    periodic: [bool; 3],
    box_length: Vec3,
    initial_count: usize,
    cost: ExchangeCost,
    /// LIGGGHTS's CPU time (clock ticks) at the last check.
    last_cpu: Option<u64>,
    answer_timeout: Duration,
    /// An error of `set_fluid_load` (which cannot return one), for the next advance.
    pending_error: Option<LiggghtsError>,
}

fn io_err(action: &'static str, path: &Path, source: std::io::Error) -> LiggghtsError {
    LiggghtsError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// A number at full precision, in the shorter of Rust's two round-trip forms (C++'s `>>`
/// reads both).
fn num(x: f64) -> String {
    let plain = format!("{x}");
    let sci = format!("{x:e}");
    if sci.len() < plain.len() {
        sci
    } else {
        plain
    }
}

/// The text of one exchange file: the count, then one row per particle.
pub fn format_rows(rows: &[Vec3], scalar: bool) -> String {
    let mut s = String::with_capacity(rows.len() * if scalar { 24 } else { 72 } + 16);
    let _ = writeln!(s, "{}", rows.len());
    for r in rows {
        if scalar {
            let _ = writeln!(s, "{}", num(r[0]));
        } else {
            let _ = writeln!(s, "{} {} {}", num(r[0]), num(r[1]), num(r[2]));
        }
    }
    s
}

/// Reads one exchange file LIGGGHTS wrote: `#` lines skipped, the count, then `count`
/// rows of 1 or 3 numbers, ending with a newline. `None` when incomplete or malformed.
pub fn parse_rows(text: &str, scalar: bool) -> Option<Vec<Vec3>> {
    if !text.ends_with('\n') {
        return None;
    }
    let mut tokens = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .flat_map(str::split_whitespace);
    let count: usize = tokens.next()?.parse().ok()?;
    let width = if scalar { 1 } else { 3 };
    let mut rows = Vec::with_capacity(count);
    for _ in 0..count {
        let mut r = [0.0; 3];
        for c in r.iter_mut().take(width) {
            *c = tokens.next()?.parse().ok()?;
        }
        rows.push(r);
    }
    Some(rows)
}

/// The commands that replace the deck's final `run`: no atom sorting (the files carry no
/// ids: rows stay in data-file order), the coupling fixes created at a step after the run
/// (LIGGGHTS never exchanges on the step its couple/cfd fix was created on) so that the
/// first exchange happens at step 0 (setup) and every N steps after it, then the run.
pub fn coupled_tail(coupling_dir: &Path, interval: u64, steps: u64) -> String {
    let mut dir = coupling_dir.display().to_string();
    if !dir.ends_with('/') {
        dir.push('/');
    }
    format!(
        "atom_modify sort 0 0.0\n\
         # created after the run's last step, so that it exchanges at step 0 and every\n\
         # {interval} steps (LIGGGHTS skips the step a couple/cfd fix is created on)\n\
         reset_timestep {after}\n\
         fix fluidize_cfd all couple/cfd couple_every {interval} file {dir}\n\
         fix fluidize_force all couple/cfd/force/implicit\n\
         reset_timestep 0\n\
         run {steps}\n",
        after = steps + 1
    )
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Linux's O_NONBLOCK (x86-64 and aarch64).
const O_NONBLOCK: i32 = 0o4000;

/// Creates a named pipe at `path` and opens it for reading and writing without blocking
/// (on Linux such an open never waits for a peer).
fn make_pipe(path: &Path) -> Result<File, LiggghtsError> {
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::OpenOptionsExt;
    extern "C" {
        fn mkfifo(path: *const std::ffi::c_char, mode: u32) -> std::ffi::c_int;
    }
    let c = std::ffi::CString::new(path.as_os_str().as_bytes())
        .map_err(|_| io_err("creating", path, ErrorKind::InvalidInput.into()))?;
    if unsafe { mkfifo(c.as_ptr(), 0o600) } != 0 {
        return Err(io_err(
            "creating the pipe",
            path,
            std::io::Error::last_os_error(),
        ));
    }
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(O_NONBLOCK)
        .open(path)
        .map_err(|e| io_err("opening the pipe", path, e))
}

impl LiggghtsFiles {
    /// The side for a run: writes the deck into `dir`, replaces the exchange files of an
    /// earlier run by fresh pipes and starts LIGGGHTS, exchanging every CFD step (coupled
    /// scenes) or every sample (scenes without a fluid).
    pub fn new(scene: &Scene, plan: &Plan, dir: &Path) -> Result<LiggghtsFiles, LiggghtsError> {
        let coupled = plan.coupling.is_some() && !plan.frozen;
        let (interval, total) = match (&plan.fluid, coupled) {
            // The engine advances N DEM steps per CFD step, for every CFD step.
            (Some(f), true) => (f.dem_steps_per_cfd, f.steps * f.dem_steps_per_cfd),
            _ => {
                let o = &plan.output;
                let every = if plan.observe_every_step {
                    1
                } else {
                    let mut g = gcd(o.sample_every, plan.dem.steps);
                    if o.checkpoint_every > 0 {
                        g = gcd(g, o.checkpoint_every);
                    }
                    g.max(1)
                };
                if every < o.sample_every && !plan.observe_every_step {
                    eprintln!(
                        "note: --particles liggghts-files exchanges every {every} DEM steps, not once per output interval ({} steps): the run's {} steps are not a whole number of intervals (LIGGGHTS exchanges at a fixed period); a scene.duration that is a multiple of output.interval avoids it",
                        o.sample_every, plan.dem.steps
                    );
                }
                (every, plan.dem.steps)
            }
        };
        Self::coupled(scene, plan, dir, interval, total)
    }

    /// As [`LiggghtsFiles::new`], exchanging every `interval` DEM steps for `total` steps
    /// whatever the scene (the benchmark measures the exchange this way).
    pub fn coupled(
        scene: &Scene,
        plan: &Plan,
        dir: &Path,
        interval: u64,
        total: u64,
    ) -> Result<LiggghtsFiles, LiggghtsError> {
        let exe = find_liggghts()?;
        if interval == 0 || total % interval != 0 {
            return Err(LiggghtsError::Unsupported {
                what: format!("an exchange every {interval} DEM steps for {total} steps"),
                why: "the file exchange needs a whole number of intervals".into(),
            });
        }
        let faces = scene.domain.faces.by_axis();
        if faces.iter().flatten().any(|f| *f == FaceKind::Open) {
            return Err(LiggghtsError::Unsupported {
                what: "open domain faces with --particles liggghts-files".into(),
                why: "LIGGGHTS's file coupling cannot lose particles during a run (its files have no ids); use --particles liggghts".into(),
            });
        }
        let deck = write_deck(scene, &plan.initial, plan.dem.dt, total, dir)?;
        let dir = deck.dir.clone();
        let coupling = dir.join(COUPLING_DIR);
        // Exchange files of an earlier run would be read as fresh data.
        match std::fs::remove_dir_all(&coupling) {
            Err(e) if e.kind() != ErrorKind::NotFound => {
                return Err(io_err("clearing the old exchange files", &coupling, e))
            }
            _ => {}
        }
        std::fs::create_dir_all(&coupling)
            .map_err(|e| io_err("creating the exchange directory", &coupling, e))?;
        let log = dir.join(FILES_LOG);
        let screen = dir.join(FILES_SCREEN);
        for stale in [&log, &screen, &dir.join(PID_FILE)] {
            match std::fs::remove_file(stale) {
                Err(e) if e.kind() != ErrorKind::NotFound => {
                    return Err(io_err("removing the old file", stale, e))
                }
                _ => {}
            }
        }
        let script =
            std::fs::read_to_string(&deck.input).map_err(|e| io_err("reading", &deck.input, e))?;
        // The deck ends with its `run`; the coupled run replaces it.
        let head = script
            .trim_end()
            .rsplit_once('\n')
            .map(|(head, _run)| head)
            .unwrap_or("");
        // As the in-process side: all-pairs neighbour lists for a few particles (binning a
        // large box for them dominates LIGGGHTS's time otherwise).
        let head: String = head
            .lines()
            .map(|l| match l.strip_suffix(" bin") {
                Some(h)
                    if plan.initial.len() <= super::library::NSQ_LIMIT
                        && l.starts_with("neighbor ") =>
                {
                    format!("{h} nsq\n")
                }
                _ => format!("{l}\n"),
            })
            .collect();
        let input = dir.join(FILES_INPUT);
        std::fs::write(
            &input,
            format!("{head}{}", coupled_tail(&coupling, interval, total)),
        )
        .map_err(|e| io_err("writing", &input, e))?;
        let pipes = |names: &[(&'static str, bool)]| -> Result<Vec<Pipe>, LiggghtsError> {
            names
                .iter()
                .map(|&(name, scalar)| {
                    Ok(Pipe {
                        name,
                        scalar,
                        file: make_pipe(&coupling.join(format!("{name}0")))?,
                    })
                })
                .collect()
        };
        let pushed = pipes(&PUSHED)?;
        let pulled = pipes(&PULLED)?;

        let density: Vec<f64> = scene.materials.values().map(|m| m.density).collect();
        let mut me = LiggghtsFiles {
            exe,
            dir,
            coupling,
            input,
            log,
            screen,
            interval,
            child: None,
            pushed,
            pulled,
            dt: plan.dem.dt,
            step: 0,
            total_steps: total,
            received: 0,
            answered: 0,
            state: initial_state(plan, &density),
            diagnostics: ContactDiagnostics::default(),
            walls: plan.walls.iter().map(|w| w.geometry).collect(),
            periodic: plan.periodic,
            box_length: vec3::sub(plan.domain_max, plan.domain_min),
            initial_count: plan.initial.len(),
            cost: ExchangeCost::default(),
            last_cpu: None,
            answer_timeout: ANSWER_TIMEOUT,
            pending_error: None,
        };
        me.update_diagnostics();
        me.start()?;
        Ok(me)
    }

    fn update_diagnostics(&mut self) {
        self.diagnostics = super::library::contact_diagnostics(
            &self.state,
            &self.walls,
            self.periodic,
            self.box_length,
            super::library::PAIR_COUNT_LIMIT,
        );
    }

    /// The directory with the deck, the exchange pipes, the log and the screen output.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// How long LIGGGHTS may use no CPU time while we wait for it ([`ANSWER_TIMEOUT`]).
    pub fn set_answer_timeout(&mut self, timeout: Duration) {
        self.answer_timeout = timeout;
    }

    /// The process id of the running LIGGGHTS.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }

    /// What the exchanges cost so far.
    pub fn cost(&self) -> ExchangeCost {
        self.cost
    }

    fn command_line(&self) -> String {
        format!(
            "{} -in {} -log {}",
            self.exe.display(),
            self.input.display(),
            self.log.display()
        )
    }

    /// Starts `liggghts -in in.files` in the side's directory.
    fn start(&mut self) -> Result<(), LiggghtsError> {
        let out = File::create(&self.screen).map_err(|e| io_err("creating", &self.screen, e))?;
        let err = out
            .try_clone()
            .map_err(|e| io_err("opening", &self.screen, e))?;
        let mut command = Command::new(&self.exe);
        command
            .arg("-in")
            .arg(&self.input)
            .arg("-log")
            .arg(&self.log)
            .current_dir(&self.dir)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err);
        child_safety(&mut command);
        let child = command.spawn().map_err(|source| LiggghtsError::Spawn {
            command: self.command_line(),
            workdir: self.dir.clone(),
            source,
        })?;
        let pid = self.dir.join(PID_FILE);
        let written = std::fs::write(&pid, format!("{}\n", child.id()));
        self.child = Some(child);
        written.map_err(|e| io_err("writing", &pid, e))
    }

    /// The failure of a child that has exited (or was killed): its status, its own ERROR
    /// line and the end of its log.
    fn failure(&self, status: String, why: &str) -> LiggghtsError {
        let log_text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let screen_text = std::fs::read_to_string(&self.screen).unwrap_or_default();
        let error_line = log_text
            .lines()
            .chain(screen_text.lines())
            .find(|l| l.trim_start().starts_with("ERROR"))
            .map(|l| l.trim().to_string());
        let (text, shown) = if log_text.is_empty() {
            (screen_text, self.screen.clone())
        } else {
            (log_text, self.log.clone())
        };
        let lines: Vec<&str> = text.lines().collect();
        let tail = lines[lines.len().saturating_sub(20)..].join("\n");
        LiggghtsError::Rejected(Box::new(RunFailure {
            command: self.command_line(),
            workdir: self.dir.clone(),
            status: format!("{status}; {why}, at DEM step {}", self.step),
            error_line,
            log: shown,
            log_tail: tail,
        }))
    }

    /// Checks that the child still runs; an exit before we are done is an error.
    fn check_child(&mut self, waiting_for: &str) -> Result<(), LiggghtsError> {
        let Some(child) = self.child.as_mut() else {
            return Err(self.failure(
                "not running".into(),
                &format!("LIGGGHTS is gone while fluidize waits for {waiting_for}"),
            ));
        };
        match child.try_wait() {
            Ok(None) => Ok(()),
            Ok(Some(status)) => {
                self.child = None;
                // Its last words reach the log and screen files as it exits.
                Err(self.failure(
                    status.to_string(),
                    &format!("LIGGGHTS exited while fluidize waited for {waiting_for}"),
                ))
            }
            Err(e) => Err(io_err("watching the liggghts process", &self.dir, e)),
        }
    }

    /// One poll of a wait: every 16th poll checks the child and whether it is answering,
    /// then yields (first polls) or sleeps 50 µs, later 0.5 ms. "Not answering" is no
    /// CPU time used by LIGGGHTS for [`ANSWER_TIMEOUT`] while we wait for it (on Linux;
    /// elsewhere, or when /proc cannot be read, the wait itself is limited to that): a
    /// LIGGGHTS busy with a long interval of DEM steps is not cut short.
    fn pause(
        &mut self,
        polls: &mut u32,
        since: &mut Instant,
        what: &str,
    ) -> Result<(), LiggghtsError> {
        *polls += 1;
        if *polls % 16 == 0 {
            self.check_child(what)?;
            let cpu = self.child.as_ref().and_then(|c| child_cpu_ticks(c.id()));
            if cpu.is_some() && cpu != self.last_cpu {
                self.last_cpu = cpu;
                *since = Instant::now();
            }
            if since.elapsed() > self.answer_timeout {
                let e = self.failure(
                    "still running, killed".into(),
                    &format!(
                        "LIGGGHTS stopped answering: no {what}, and no CPU time used, for {:.1} s",
                        self.answer_timeout.as_secs_f64()
                    ),
                );
                self.kill();
                return Err(e);
            }
        }
        if *polls < 64 {
            std::thread::yield_now();
        } else if *polls < 4096 {
            std::thread::sleep(Duration::from_micros(50));
        } else {
            std::thread::sleep(Duration::from_micros(500));
        }
        Ok(())
    }

    fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// Renames `name1` back to `name0` once LIGGGHTS has renamed the pipe to `name1`.
    fn restore(&mut self, name: &str, what: &str) -> Result<(), LiggghtsError> {
        let (one, zero) = (
            self.coupling.join(format!("{name}1")),
            self.coupling.join(format!("{name}0")),
        );
        let (mut start, mut polls) = (Instant::now(), 0);
        while !one.exists() {
            self.pause(&mut polls, &mut start, what)?;
        }
        std::fs::rename(&one, &zero).map_err(|e| io_err("handing back", &one, e))
    }

    /// Reads LIGGGHTS's pushes of the next exchange into `state` and hands their names
    /// back.
    fn receive(&mut self) -> Result<(), LiggghtsError> {
        let n = self.state.len();
        let mut columns: Vec<Vec<Vec3>> = Vec::with_capacity(PUSHED.len());
        for k in 0..self.pushed.len() {
            let (name, scalar) = (self.pushed[k].name, self.pushed[k].scalar);
            let what = format!("`{name}` of exchange {}", self.received);
            let mut text = String::new();
            let mut buf = vec![0u8; 1 << 16];
            let (mut start, mut polls) = (Instant::now(), 0);
            let began = start;
            // Complete: the count line and n rows.
            while text.bytes().filter(|&b| b == b'\n').count() < n + 1 {
                match self.pushed[k].file.read(&mut buf) {
                    Ok(0) => self.pause(&mut polls, &mut start, &what)?,
                    Ok(got) => {
                        text.push_str(&String::from_utf8_lossy(&buf[..got]));
                        polls = 0;
                    }
                    Err(e) if e.kind() == ErrorKind::WouldBlock => {
                        self.pause(&mut polls, &mut start, &what)?
                    }
                    Err(e) if e.kind() == ErrorKind::Interrupted => {}
                    Err(e) => return Err(io_err("reading", &self.coupling.join(name), e)),
                }
            }
            let waited = began.elapsed().as_secs_f64();
            self.cost.wait_s += waited;
            if waited >= 0.95 * LIGGGHTS_POLL_S {
                self.cost.stalls += 1;
            }
            let t = Instant::now();
            let rows = parse_rows(&text, scalar).ok_or_else(|| LiggghtsError::LogFormat {
                log: self.coupling.join(format!("{name}1")),
                message: format!("LIGGGHTS's `{name}` is not a count and {n} rows of numbers"),
            })?;
            if rows.len() != n {
                return Err(LiggghtsError::LogFormat {
                    log: self.coupling.join(format!("{name}1")),
                    message: format!(
                        "{} rows, but the run has {n} particles (file coupling cannot add or lose particles)",
                        rows.len()
                    ),
                });
            }
            columns.push(rows);
            self.cost.io_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            self.restore(name, &format!("LIGGGHTS to hand over `{name}1`"))?;
            self.cost.wait_s += t.elapsed().as_secs_f64();
        }
        let s = &mut self.state;
        s.position.copy_from_slice(&columns[0]);
        s.velocity.copy_from_slice(&columns[1]);
        for (r, row) in s.radius.iter_mut().zip(&columns[2]) {
            *r = row[0];
        }
        s.angular_velocity.copy_from_slice(&columns[3]);
        self.received += 1;
        Ok(())
    }

    /// Writes `load` into the pull pipes, one after the other as LIGGGHTS reads them,
    /// handing each name back before the next.
    fn answer(&mut self, load: &FluidLoad) -> Result<(), LiggghtsError> {
        let t = Instant::now();
        let n = self.state.len();
        let get = |v: &[Vec3], i: usize| v.get(i).copied().unwrap_or([0.0; 3]);
        let texts: Vec<String> = PULLED
            .iter()
            .map(|&(name, scalar)| {
                let rows: Vec<Vec3> = match name {
                    "dragforce" => (0..n).map(|i| get(&load.explicit, i)).collect(),
                    "Ksl" => (0..n)
                        .map(|i| {
                            [
                                load.drag_coefficient.get(i).copied().unwrap_or(0.0),
                                0.0,
                                0.0,
                            ]
                        })
                        .collect(),
                    "uf" => (0..n).map(|i| get(&load.fluid_velocity, i)).collect(),
                    _ => vec![[0.0; 3]; n],
                };
                format_rows(&rows, scalar)
            })
            .collect();
        self.cost.io_s += t.elapsed().as_secs_f64();
        for (k, text) in texts.iter().enumerate() {
            let name = self.pulled[k].name;
            let what = format!("LIGGGHTS to read `{name}` of exchange {}", self.answered);
            let bytes = text.as_bytes();
            let mut at = 0;
            let (mut start, mut polls) = (Instant::now(), 0);
            let began = start;
            while at < bytes.len() {
                match self.pulled[k].file.write(&bytes[at..]) {
                    Ok(0) => self.pause(&mut polls, &mut start, &what)?,
                    Ok(put) => at += put,
                    Err(e) if e.kind() == ErrorKind::WouldBlock => {
                        self.pause(&mut polls, &mut start, &what)?
                    }
                    Err(e) if e.kind() == ErrorKind::Interrupted => {}
                    Err(e) => return Err(io_err("writing", &self.coupling.join(name), e)),
                }
            }
            self.restore(name, &what)?;
            self.cost.wait_s += began.elapsed().as_secs_f64();
        }
        self.answered += 1;
        self.cost.count += 1;
        Ok(())
    }

    /// Answers the current exchange (reading its particles first if not done yet).
    fn answer_current(&mut self, load: &FluidLoad) -> Result<(), LiggghtsError> {
        if self.received == self.answered {
            // Exchange 0 (setup): LIGGGHTS pushes the initial particles, which the engine
            // already has at full precision; they are read and kept as they were.
            let keep = self.state.clone();
            self.receive()?;
            self.state = keep;
        }
        self.answer(load)
    }

    /// After the last exchange LIGGGHTS ends its run: wait for it to exit cleanly.
    fn finish_child(&mut self) -> Result<(), LiggghtsError> {
        let (mut start, mut polls) = (Instant::now(), 0);
        while let Some(child) = self.child.as_mut() {
            match child.try_wait() {
                Ok(Some(status)) => {
                    self.child = None;
                    if !status.success() {
                        return Err(self
                            .failure(status.to_string(), "LIGGGHTS failed at the end of its run"));
                    }
                }
                Ok(None) => self.pause(&mut polls, &mut start, "LIGGGHTS to end its run")?,
                Err(e) => return Err(io_err("watching the liggghts process", &self.dir, e)),
            }
        }
        Ok(())
    }

    fn advance_files(&mut self, steps: u64) -> Result<(), LiggghtsError> {
        if let Some(e) = self.pending_error.take() {
            self.kill();
            return Err(e);
        }
        if steps % self.interval != 0 {
            return Err(LiggghtsError::Unsupported {
                what: format!("an advance of {steps} DEM steps"),
                why: format!(
                    "this run exchanges with LIGGGHTS every {} steps",
                    self.interval
                ),
            });
        }
        for _ in 0..steps / self.interval {
            if self.answered * self.interval <= self.step {
                // No load set for this interval (no fluid): zero forces.
                self.answer_current(&FluidLoad::default())?;
            }
            self.receive()?;
            self.step += self.interval;
        }
        if self.step >= self.total_steps {
            // LIGGGHTS exchanges once more at its last step; forces for after the end.
            self.answer_current(&FluidLoad::default())?;
            self.finish_child()?;
        }
        Ok(())
    }

    fn check_finite(&self) -> Result<(), DemError> {
        let s = &self.state;
        if let Some(k) = (0..s.len()).find(|&k| {
            !(s.position[k].iter().all(|c| c.is_finite())
                && s.velocity[k].iter().all(|c| c.is_finite()))
        }) {
            return Err(DemError::NonFinite {
                id: s.id[k].0,
                position: s.position[k],
                time: self.time(),
                quantity: "position or velocity",
                dt: self.dt,
            });
        }
        Ok(())
    }

    /// The line a run ends with: what the exchanges cost.
    pub fn cost_line(&self) -> String {
        let c = self.cost;
        let per = |x: f64| {
            if c.count > 0 {
                1e3 * x / c.count as f64
            } else {
                0.0
            }
        };
        format!(
            "liggghts-files: {} exchanges (every {} DEM steps) through named pipes: {:.3} s waiting for LIGGGHTS (mean {:.3} ms, its DEM steps included), {:.3} s our file I/O (mean {:.3} ms), {} stall(s) of {LIGGGHTS_POLL_S} s; no lag in the fluid forces",
            c.count,
            self.interval,
            c.wait_s,
            per(c.wait_s),
            c.io_s,
            per(c.io_s),
            c.stalls
        )
    }
}

/// User plus system CPU time of a process in clock ticks (`/proc/PID/stat` fields 14 and
/// 15), `None` where that cannot be read.
fn child_cpu_ticks(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &text[text.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // `rest` starts at field 3 (state): utime is field 14, stime 15.
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(utime + stime)
}

/// The particles as the data file gives them (ids 0.., masses from the densities).
fn initial_state(plan: &Plan, density: &[f64]) -> ParticleState {
    let p = &plan.initial;
    let mut s = ParticleState::default();
    for i in 0..p.len() {
        let r = p.radius[i];
        let rho = density
            .get(p.material[i] as usize)
            .copied()
            .unwrap_or(f64::NAN);
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        s.id.push(ParticleId(i as u64));
        s.position.push(p.position[i]);
        s.velocity
            .push(p.velocity.get(i).copied().unwrap_or_default());
        s.angular_velocity
            .push(p.angular_velocity.get(i).copied().unwrap_or_default());
        s.radius.push(r);
        s.mass.push(m);
        s.inertia.push(0.4 * m * r * r);
        s.material.push(p.material[i]);
    }
    s
}

/// The child in its own process group (a Ctrl-C goes to fluidize, which then kills it)
/// and, on Linux, killed by the kernel if fluidize dies first.
fn child_safety(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    command.process_group(0);
    #[cfg(target_os = "linux")]
    unsafe {
        extern "C" {
            fn prctl(option: std::ffi::c_int, arg2: std::ffi::c_ulong, ...) -> std::ffi::c_int;
        }
        const PR_SET_PDEATHSIG: std::ffi::c_int = 1;
        const SIGKILL: std::ffi::c_ulong = 9;
        // Only an async-signal-safe system call between fork and exec.
        command.pre_exec(|| {
            prctl(PR_SET_PDEATHSIG, SIGKILL);
            Ok(())
        });
    }
}

impl Drop for LiggghtsFiles {
    fn drop(&mut self) {
        self.kill();
    }
}

fn dem_error(e: LiggghtsError) -> DemError {
    DemError::External {
        side: "liggghts-files",
        message: e.to_string(),
    }
}

impl ParticleSide for LiggghtsFiles {
    fn advance(&mut self, steps: u64) -> Result<(), DemError> {
        if steps > 0 {
            self.advance_files(steps).map_err(|e| {
                self.kill();
                dem_error(e)
            })?;
            self.update_diagnostics();
        }
        self.check_finite()
    }
    fn state(&self) -> &ParticleState {
        &self.state
    }
    fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }
    fn steps_done(&self) -> u64 {
        self.step
    }
    fn diagnostics(&self) -> ContactDiagnostics {
        self.diagnostics
    }
    fn timing(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("liggghts_wait", self.cost.wait_s),
            ("liggghts_files_io", self.cost.io_s),
        ]
    }
    fn stage_calls(&self) -> Vec<(&'static str, u64)> {
        vec![("liggghts_exchange", self.cost.count)]
    }
    fn removed(&self) -> u64 {
        self.initial_count.saturating_sub(self.state.len()) as u64
    }
    fn set_fluid_load(&mut self, load: FluidLoad) {
        // The trait gives no error path here: a failure is kept for the next advance.
        if self.pending_error.is_none() {
            if let Err(e) = self.answer_current(&load) {
                self.pending_error = Some(e);
            }
        }
    }
    fn exchange_cost(&self) -> Vec<(&'static str, f64)> {
        let c = self.cost;
        let per = |x: f64| if c.count > 0 { x / c.count as f64 } else { 0.0 };
        vec![
            ("count", c.count as f64),
            ("wait_total_s", c.wait_s),
            ("wait_mean_s", per(c.wait_s)),
            ("io_total_s", c.io_s),
            ("io_mean_s", per(c.io_s)),
            ("stalls_10s", c.stalls as f64),
            ("interval_dem_steps", self.interval as f64),
            ("force_lag_intervals", 0.0),
        ]
    }
    fn exchange_note(&self) -> Option<String> {
        Some(self.cost_line())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_at_full_precision() {
        let rows = vec![[1.0 / 3.0, -2.5e-17, 1e300], [0.0, 7.0, -0.1]];
        let text = format_rows(&rows, false);
        assert!(text.starts_with("2\n"), "{text}");
        assert_eq!(parse_rows(&text, false).unwrap(), rows);
        let s = format_rows(&[[0.1 + 0.2, 9.0, 9.0]], true);
        assert_eq!(s, "1\n0.30000000000000004\n");
        assert_eq!(parse_rows(&s, true).unwrap()[0][0], 0.1 + 0.2);
    }

    #[test]
    fn liggghts_rows_parse_and_short_files_are_refused() {
        // As LIGGGHTS writes them: 6 digits, a space before each newline, `#` lines allowed.
        let text = "# x\n2\n0.004999 0.004999 0.034999 \n1e-05 2 3 \n";
        let rows = parse_rows(text, false).unwrap();
        assert_eq!(rows[1], [1e-5, 2.0, 3.0]);
        assert!(
            parse_rows("2\n0.1 0.2 0.3 \n", false).is_none(),
            "one row short"
        );
        assert!(
            parse_rows("1\n0.1 0.2 0.3", false).is_none(),
            "no final newline"
        );
        assert!(parse_rows("x\n", false).is_none());
    }

    #[test]
    fn coupled_tail_exchanges_from_step_zero() {
        let t = coupled_tail(Path::new("/o/coupling"), 100, 2000);
        let lines: Vec<&str> = t.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            lines,
            [
                "atom_modify sort 0 0.0",
                "reset_timestep 2001",
                "fix fluidize_cfd all couple/cfd couple_every 100 file /o/coupling/",
                "fix fluidize_force all couple/cfd/force/implicit",
                "reset_timestep 0",
                "run 2000"
            ]
        );
    }

    #[test]
    fn cpu_time_of_this_process_is_read() {
        let before = child_cpu_ticks(std::process::id()).expect("/proc/self/stat");
        let mut x = 0u64;
        let t = Instant::now();
        while t.elapsed() < Duration::from_millis(60) {
            x = x.wrapping_add(std::hint::black_box(1));
        }
        assert!(x > 0);
        assert!(
            child_cpu_ticks(std::process::id()).unwrap() > before,
            "60 ms of work is at least one 10 ms tick"
        );
    }

    #[test]
    fn a_pipe_opens_without_a_peer_and_carries_data() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x0");
        let mut a = make_pipe(&path).unwrap();
        assert!(matches!(a.read(&mut [0u8; 8]), Err(e) if e.kind() == ErrorKind::WouldBlock));
        // Another opener (as LIGGGHTS's ofstream) does not block either: we are a reader.
        let mut b = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        b.write_all(b"1\n0 0 0 \n").unwrap();
        std::fs::rename(&path, dir.path().join("x1")).unwrap();
        let mut got = [0u8; 16];
        let n = a.read(&mut got).unwrap();
        assert_eq!(&got[..n], b"1\n0 0 0 \n");
    }
}
