//! LIGGGHTS 3.8 as the particle side through files (`--particles liggghts-files`): the
//! stock `liggghts` binary as a child process on the deck of [`super::deck`], exchanging
//! with fluidize through `fix couple/cfd couple_every N file DIR/` and
//! `fix couple/cfd/force/implicit` (coupled scenes), or writing a full-precision dump that
//! fluidize reads (scenes without a fluid, which send nothing back).
//!
//! The file protocol of LIGGGHTS 3.8 (`cfd_datacoupling_file.cpp`), one file per property,
//! the suffix being the token:
//! - LIGGGHTS pushes `x`, `v`, `radius`, `omega` at the end of every step where
//!   step % N == 0: it writes `DIR/name0` (6 significant digits: the particle count, then
//!   one row per atom in local index order, no ids) and renames it to `DIR/name1`; after its
//!   first exchange it first waits for `name0` to exist again, i.e. for the peer to have
//!   consumed `name1` by renaming it back. We read `name1` and rename it to `name0`.
//! - Then it pulls `dragforce`, `hdtorque`, `Ksl`, `uf`, `KslRotation`, `KslExtra`, `ex`: it
//!   waits for `DIR/name0`, reads it and renames it to `name1` (consumed). We write each
//!   answer to a temporary file and rename it to `name0` (never seen half written), at full
//!   precision, `ex` first and `dragforce` last so that all are there once `dragforce0` is.
//! - A file LIGGGHTS looks for and does not find costs a `sleep(10)`: 10 s of nothing.
//!
//! How that stall is avoided: **the fluid forces lag by one coupling interval**. The answer
//! LIGGGHTS reads at exchange k + 1 is on disk before it gets there: it is the load computed
//! from the particles of exchange k, written while LIGGGHTS runs its N DEM steps (which also
//! overlaps the fluid step with the DEM). The native and in-process sides apply the load
//! of exchange k during the interval that follows it; here it applies one interval later
//! (the first interval has the forces of the initial particles: the deck moves the coupling
//! fix's creation off step 0 so that it exchanges at step 0, during setup). Whenever our
//! answer is late anyway (the fluid step took longer than LIGGGHTS's N DEM steps),
//! LIGGGHTS sleeps 10 s: such stalls are counted, and every run reports in summary.json
//! (`exchange`) and on its last line what the exchanges cost.
//!
//! Without a fluid there is nothing to answer, and a lock-step exchange every few DEM steps
//! (the restitution case observes every step) would stall whenever we are microseconds
//! late. Such scenes run the deck unchanged with `dump custom` of every step the engine
//! looks at, with ids and 17 significant digits, and the side reads the frames as they are
//! flushed: the same trajectory as the in-process side, bit for bit.
//!
//! The child runs in its own process group (a Ctrl-C reaches fluidize only; LIGGGHTS traps
//! SIGINT and SIGTERM and would go on) and gets SIGKILL if fluidize dies; it is killed and
//! reaped on every other exit path (`Drop`). A child that exits or stops answering is an
//! error within seconds: the wait for a file checks the process between polls and gives
//! up after [`ANSWER_TIMEOUT`].

use super::{
    export::scene_steps, find_liggghts, write_deck, DeckFiles, LiggghtsError, RunFailure,
};
use crate::particles::{
    ContactDiagnostics, DemError, FluidLoad, ParticleId, ParticleSide, ParticleState,
};
use crate::plan::{Plan, WallGeometry};
use crate::scene::{FaceKind, Scene};
use crate::vec3::{self, Vec3};
use std::fmt::Write as _;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The input script of a file-coupled run, in the side's directory.
pub const FILES_INPUT: &str = "in.files";
/// The directory of the exchange files, in the side's directory.
pub const COUPLING_DIR: &str = "coupling";
/// The dump a run without a fluid writes, in the side's directory.
pub const DUMP_FILE: &str = "particles.dump";
/// LIGGGHTS's log, in the side's directory.
pub const FILES_LOG: &str = "log.liggghts";
/// LIGGGHTS's screen output, in the side's directory.
pub const FILES_SCREEN: &str = "screen.liggghts";
/// The child's process id, in the side's directory (for the user, and the kill test).
pub const PID_FILE: &str = "liggghts.pid";
/// How long a wait for LIGGGHTS's next file may last before it counts as not answering.
/// Longer than one 10 s sleep of LIGGGHTS plus the DEM steps of an interval.
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(60);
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
    /// Coupling exchanges done (coupled) or dump frames read (no fluid).
    pub count: u64,
    /// Seconds blocked waiting for LIGGGHTS's files (its DEM steps not overlapped with
    /// ours, and any stall).
    pub wait_s: f64,
    /// Seconds reading, parsing and writing the files on our side.
    pub io_s: f64,
    /// Answers that were not on disk when LIGGGHTS looked: each costs it up to 10 s.
    pub stalls: u64,
}

/// How the side talks to LIGGGHTS.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// `couple/cfd` file exchange every `interval` DEM steps.
    Coupled { interval: u64 },
    /// A dump every `every` steps; nothing goes back.
    Dump { every: u64 },
}

/// The LIGGGHTS particle side, the stock binary over files.
pub struct LiggghtsFiles {
    exe: PathBuf,
    dir: PathBuf,
    coupling: PathBuf,
    input: PathBuf,
    log: PathBuf,
    screen: PathBuf,
    mode: Mode,
    child: Option<Child>,
    dt: f64,
    step: u64,
    total_steps: u64,
    /// Exchanges completed (coupled).
    exchanges: u64,
    density_of_type: Vec<f64>,
    state: ParticleState,
    diagnostics: ContactDiagnostics,
    walls: Vec<WallGeometry>,
    periodic: [bool; 3],
    box_length: Vec3,
    initial_count: usize,
    /// The load LIGGGHTS reads at its next exchange (the lag's memory).
    last_load: FluidLoad,
    /// Bytes of the dump not yet parsed, and the open dump.
    dump_buffer: String,
    dump: Option<std::fs::File>,
    cost: ExchangeCost,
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
/// rows of 1 or 3 numbers. `None` when it is incomplete or malformed.
pub fn parse_rows(text: &str, scalar: bool) -> Option<Vec<Vec3>> {
    let body: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    let mut tokens = body.split_whitespace();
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
    if !text.ends_with('\n') {
        return None;
    }
    Some(rows)
}

/// The commands that replace the deck's final `run`: no atom sorting (the files carry no
/// ids: rows stay in data-file order), the coupling fixes created at step 1 so that the
/// first exchange happens at step 0 (setup), then the run.
pub fn coupled_tail(coupling_dir: &Path, interval: u64, steps: u64) -> String {
    let mut dir = coupling_dir.display().to_string();
    if !dir.ends_with('/') {
        dir.push('/');
    }
    format!(
        "atom_modify sort 0 0.0\n\
         # created at step 1, so that it exchanges at step 0 (LIGGGHTS skips the step a\n\
         # couple/cfd fix is created on): the first interval feels the initial forces\n\
         reset_timestep 1\n\
         fix fluidize_cfd all couple/cfd couple_every {interval} file {dir}\n\
         fix fluidize_force all couple/cfd/force/implicit\n\
         reset_timestep 0\n\
         run {steps}\n"
    )
}

/// The commands that replace the deck's final `run` for a scene without a fluid: a dump
/// of every `every` steps with ids and 17 significant digits.
pub fn dump_tail(dump: &Path, every: u64, steps: u64) -> String {
    let g = "%.17g";
    format!(
        "dump fluidize_dump all custom {every} {} id type x y z vx vy vz omegax omegay omegaz radius mass\n\
         dump_modify fluidize_dump sort id format \"%d %d {g} {g} {g} {g} {g} {g} {g} {g} {g} {g} {g}\"\n\
         run {steps}\n",
        dump.display()
    )
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl LiggghtsFiles {
    /// The side for a run: coupled through files when the scene has a fluid (and moving
    /// particles), a dump otherwise. Writes the deck into `dir`, clears the exchange files
    /// of an earlier run and, for a dump, starts LIGGGHTS (a coupled run starts it with
    /// the first load).
    pub fn new(scene: &Scene, plan: &Plan, dir: &Path) -> Result<LiggghtsFiles, LiggghtsError> {
        let coupled = plan.coupling.is_some() && !plan.frozen;
        let mode = match (&plan.fluid, coupled) {
            (Some(f), true) => Mode::Coupled {
                interval: f.dem_steps_per_cfd,
            },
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
                Mode::Dump { every }
            }
        };
        Self::with_mode(scene, plan, dir, mode)
    }

    /// As [`LiggghtsFiles::new`], coupled through files every `interval` DEM steps for
    /// `plan.dem.steps` steps whatever the scene (the benchmark's exchange cost).
    pub fn coupled(
        scene: &Scene,
        plan: &Plan,
        dir: &Path,
        interval: u64,
    ) -> Result<LiggghtsFiles, LiggghtsError> {
        Self::with_mode(scene, plan, dir, Mode::Coupled { interval })
    }

    fn with_mode(
        scene: &Scene,
        plan: &Plan,
        dir: &Path,
        mode: Mode,
    ) -> Result<LiggghtsFiles, LiggghtsError> {
        let exe = find_liggghts()?;
        let total_steps = match mode {
            Mode::Coupled { .. } if plan.fluid.is_some() => scene_steps(plan),
            _ => plan.dem.steps,
        };
        if let Mode::Coupled { interval } = mode {
            if interval == 0 || total_steps % interval != 0 {
                return Err(LiggghtsError::Unsupported {
                    what: format!("a coupling interval of {interval} DEM steps for {total_steps} steps"),
                    why: "the file exchange needs a whole number of intervals".into(),
                });
            }
            let faces = scene.domain.faces.by_axis();
            if faces.iter().flatten().any(|f| *f == FaceKind::Open) {
                return Err(LiggghtsError::Unsupported {
                    what: "open domain faces with --particles liggghts-files".into(),
                    why: "LIGGGHTS's file coupling cannot lose particles during a coupled run (its files have no ids); use --particles liggghts".into(),
                });
            }
        }
        let deck: DeckFiles = write_deck(scene, &plan.initial, plan.dem.dt, total_steps, dir)?;
        let dir = deck.dir.clone();
        let coupling = dir.join(COUPLING_DIR);
        // Stale exchange files of an earlier run would be read as fresh data.
        match std::fs::remove_dir_all(&coupling) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(io_err("clearing the old exchange files", &coupling, e))
            }
            _ => {}
        }
        std::fs::create_dir_all(&coupling)
            .map_err(|e| io_err("creating the exchange directory", &coupling, e))?;
        let dump_path = dir.join(DUMP_FILE);
        let log = dir.join(FILES_LOG);
        let screen = dir.join(FILES_SCREEN);
        for stale in [&dump_path, &log, &screen, &dir.join(PID_FILE)] {
            match std::fs::remove_file(stale) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(io_err("removing the old file", stale, e))
                }
                _ => {}
            }
        }
        let script = std::fs::read_to_string(&deck.input)
            .map_err(|e| io_err("reading", &deck.input, e))?;
        let head = script
            .trim_end()
            .rsplit_once('\n')
            .map(|(head, last)| {
                debug_assert!(last.starts_with("run "));
                head
            })
            .unwrap_or("");
        let tail = match mode {
            Mode::Coupled { interval } => coupled_tail(&coupling, interval, total_steps),
            Mode::Dump { every } => dump_tail(&dump_path, every, total_steps),
        };
        let input = dir.join(FILES_INPUT);
        std::fs::write(&input, format!("{head}\n{tail}"))
            .map_err(|e| io_err("writing", &input, e))?;

        let density_of_type = scene.materials.values().map(|m| m.density).collect();
        let mut me = LiggghtsFiles {
            exe,
            dir,
            coupling,
            input,
            log,
            screen,
            mode,
            child: None,
            dt: plan.dem.dt,
            step: 0,
            total_steps,
            exchanges: 0,
            density_of_type,
            state: ParticleState::default(),
            diagnostics: ContactDiagnostics::default(),
            walls: plan.walls.iter().map(|w| w.geometry).collect(),
            periodic: plan.periodic,
            box_length: vec3::sub(plan.domain_max, plan.domain_min),
            initial_count: plan.initial.len(),
            last_load: FluidLoad::default(),
            dump_buffer: String::new(),
            dump: None,
            cost: ExchangeCost::default(),
            pending_error: None,
        };
        me.initial_state(plan);
        if let Mode::Dump { .. } = mode {
            me.start()?;
            // The frame of step 0 (written at setup) checks that LIGGGHTS took the deck.
            me.read_dump_until(0)?;
        }
        Ok(me)
    }

    /// The particles as the data file gives them (ids 0.., masses from the densities).
    fn initial_state(&mut self, plan: &Plan) {
        let p = &plan.initial;
        let s = &mut self.state;
        *s = ParticleState::default();
        for i in 0..p.len() {
            let r = p.radius[i];
            let m = self.density_of_type[p.material[i] as usize]
                * 4.0
                / 3.0
                * std::f64::consts::PI
                * r.powi(3);
            s.id.push(ParticleId(i as u64));
            s.position.push(p.position[i]);
            s.velocity.push(p.velocity.get(i).copied().unwrap_or_default());
            s.angular_velocity
                .push(p.angular_velocity.get(i).copied().unwrap_or_default());
            s.radius.push(r);
            s.mass.push(m);
            s.inertia.push(0.4 * m * r * r);
            s.material.push(p.material[i]);
        }
        self.update_diagnostics();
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

    /// The directory with the deck, the exchange files, the log and the screen output.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What the exchanges cost so far.
    pub fn cost(&self) -> ExchangeCost {
        self.cost
    }

    /// Whether the fluid forces lag one coupling interval (the coupled mode).
    pub fn lagged(&self) -> bool {
        matches!(self.mode, Mode::Coupled { .. })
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
        let out = std::fs::File::create(&self.screen)
            .map_err(|e| io_err("creating", &self.screen, e))?;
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
        std::fs::write(&pid, format!("{}\n", child.id())).map_err(|e| io_err("writing", &pid, e))?;
        self.child = Some(child);
        Ok(())
    }

    /// The failure of a child that has exited (or was killed): its status, its own ERROR
    /// line and the end of its log.
    fn failure(&mut self, status: String, why: &str) -> LiggghtsError {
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
            status: format!("{status}; {why} at DEM step {}", self.step),
            error_line,
            log: shown,
            log_tail: tail,
        }))
    }

    /// Checks that the child still runs; an exit before we are done is an error.
    fn check_child(&mut self, waiting_for: &str) -> Result<(), LiggghtsError> {
        let Some(child) = self.child.as_mut() else {
            return Ok(());
        };
        match child.try_wait() {
            Ok(None) => Ok(()),
            Ok(Some(status)) => {
                self.child = None;
                Err(self.failure(
                    status.to_string(),
                    &format!("LIGGGHTS exited while fluidize waited for {waiting_for}"),
                ))
            }
            Err(e) => Err(io_err("watching the liggghts process", &self.dir, e)),
        }
    }

    /// Waits until `ready()` holds, polling (briefly spinning, then sleeping up to 1 ms),
    /// checking the child between polls, at most [`ANSWER_TIMEOUT`].
    fn wait_for(
        &mut self,
        what: &str,
        mut ready: impl FnMut() -> bool,
    ) -> Result<(), LiggghtsError> {
        let start = Instant::now();
        let mut polls = 0u32;
        while !ready() {
            polls += 1;
            if polls % 16 == 0 {
                self.check_child(what)?;
                if start.elapsed() > ANSWER_TIMEOUT {
                    let why = format!(
                        "LIGGGHTS stopped answering: no {what} within {} s",
                        ANSWER_TIMEOUT.as_secs()
                    );
                    let e = self.failure("still running, killed".into(), &why);
                    self.kill();
                    return Err(e);
                }
            }
            if polls < 200 {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(if polls < 2000 { 100 } else { 1000 }));
            }
        }
        Ok(())
    }

    fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    fn path(&self, name: &str, token: u8) -> PathBuf {
        self.coupling.join(format!("{name}{token}"))
    }

    /// Waits for the pushed files of the next exchange, reads them into `state` and hands
    /// the tokens back (`name1` -> `name0`).
    fn receive(&mut self) -> Result<(), LiggghtsError> {
        let names: Vec<PathBuf> = PUSHED.iter().map(|(n, _)| self.path(n, 1)).collect();
        let t = Instant::now();
        let what = format!("the particles of exchange {}", self.exchanges);
        self.wait_for(&what, || names.iter().all(|p| p.exists()))?;
        self.cost.wait_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut columns: Vec<Vec<Vec3>> = Vec::with_capacity(PUSHED.len());
        for ((name, scalar), path) in PUSHED.iter().zip(&names) {
            // Renamed into place after its rows were flushed; a read that comes up short
            // is retried (a few times) rather than trusted.
            let mut rows = None;
            for _ in 0..100 {
                let text = std::fs::read_to_string(path).map_err(|e| io_err("reading", path, e))?;
                rows = parse_rows(&text, *scalar);
                if rows.is_some() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            let rows = rows.ok_or_else(|| LiggghtsError::LogFormat {
                log: path.clone(),
                message: format!("LIGGGHTS's `{name}` file is not a count followed by that many rows"),
            })?;
            if rows.len() != self.state.len() {
                return Err(LiggghtsError::LogFormat {
                    log: path.clone(),
                    message: format!(
                        "{} rows, but the run has {} particles (file coupling cannot add or lose particles)",
                        rows.len(),
                        self.state.len()
                    ),
                });
            }
            columns.push(rows);
        }
        for (name, _) in PUSHED {
            let (from, to) = (self.path(name, 1), self.path(name, 0));
            std::fs::rename(&from, &to).map_err(|e| io_err("handing back", &from, e))?;
        }
        let s = &mut self.state;
        s.position.copy_from_slice(&columns[0]);
        s.velocity.copy_from_slice(&columns[1]);
        for (r, row) in s.radius.iter_mut().zip(&columns[2]) {
            *r = row[0];
        }
        s.angular_velocity.copy_from_slice(&columns[3]);
        self.exchanges += 1;
        self.cost.count += 1;
        self.cost.io_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Publishes `load` for LIGGGHTS's next pull, once it consumed the previous one (when
    /// `after_first`); counts a stall when LIGGGHTS had already pushed its next exchange.
    fn publish(&mut self, load: &FluidLoad, after_first: bool) -> Result<(), LiggghtsError> {
        if after_first {
            let consumed: Vec<PathBuf> = PULLED.iter().map(|(n, _)| self.path(n, 1)).collect();
            let t = Instant::now();
            self.wait_for("LIGGGHTS to read the fluid forces", || {
                consumed.iter().all(|p| p.exists())
            })?;
            self.cost.wait_s += t.elapsed().as_secs_f64();
            for p in &consumed {
                std::fs::remove_file(p).map_err(|e| io_err("removing", p, e))?;
            }
        }
        let t = Instant::now();
        let n = self.state.len();
        let get = |v: &[Vec3], i: usize| v.get(i).copied().unwrap_or([0.0; 3]);
        let zeros = vec![[0.0; 3]; n];
        let ksl: Vec<Vec3> = (0..n)
            .map(|i| [load.drag_coefficient.get(i).copied().unwrap_or(0.0), 0.0, 0.0])
            .collect();
        let uf: Vec<Vec3> = (0..n).map(|i| get(&load.fluid_velocity, i)).collect();
        let drag: Vec<Vec3> = (0..n).map(|i| get(&load.explicit, i)).collect();
        // Last pulled first: once `dragforce0` is there, all are.
        for (name, scalar) in PULLED.iter().rev() {
            let rows = match *name {
                "dragforce" => &drag,
                "Ksl" => &ksl,
                "uf" => &uf,
                _ => &zeros,
            };
            let tmp = self.coupling.join(format!("{name}.fluidize-tmp"));
            std::fs::write(&tmp, format_rows(rows, *scalar))
                .map_err(|e| io_err("writing", &tmp, e))?;
            let to = self.path(name, 0);
            std::fs::rename(&tmp, &to).map_err(|e| io_err("publishing", &to, e))?;
        }
        // LIGGGHTS pushes before it pulls: its next particles already there means it found
        // (or is about to find) no answer, and sleeps 10 s.
        if after_first && self.path(PUSHED[PUSHED.len() - 1].0, 1).exists() {
            self.cost.stalls += 1;
        }
        self.cost.io_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Coupled: the first advance. LIGGGHTS exchanged at step 0 with the load of the
    /// initial particles; it gets that load again for the second interval (the lag).
    fn advance_coupled(&mut self, steps: u64, interval: u64) -> Result<(), LiggghtsError> {
        if steps != interval {
            return Err(LiggghtsError::Unsupported {
                what: format!("an advance of {steps} DEM steps"),
                why: format!("the file-coupled run exchanges every {interval} steps"),
            });
        }
        if self.child.is_none() && self.exchanges == 0 {
            // No load was set (a scene whose load the engine never sets): zero forces.
            let load = FluidLoad::default();
            self.publish(&load, false)?;
            self.last_load = load;
            self.start()?;
        }
        if self.exchanges == 0 {
            self.receive()?; // step 0, as we started it
            let load = self.last_load.clone();
            self.publish(&load, true)?;
        }
        self.receive()?;
        self.step += steps;
        if self.step >= self.total_steps {
            self.finish_child()?;
        }
        Ok(())
    }

    /// After the last exchange LIGGGHTS ends its run: wait (briefly) for it to exit cleanly.
    fn finish_child(&mut self) -> Result<(), LiggghtsError> {
        let start = Instant::now();
        while let Some(child) = self.child.as_mut() {
            match child.try_wait() {
                Ok(Some(status)) => {
                    self.child = None;
                    if !status.success() {
                        return Err(self.failure(status.to_string(), "LIGGGHTS failed at the end of its run"));
                    }
                }
                Ok(None) if start.elapsed() < Duration::from_secs(20) => {
                    std::thread::sleep(Duration::from_millis(2))
                }
                Ok(None) => {
                    self.kill();
                }
                Err(e) => return Err(io_err("watching the liggghts process", &self.dir, e)),
            }
        }
        Ok(())
    }

    /// Dump: reads frames until the one of `target` step, into `state`.
    fn read_dump_until(&mut self, target: u64) -> Result<(), LiggghtsError> {
        let path = self.dir.join(DUMP_FILE);
        loop {
            if self.dump.is_none() {
                if path.exists() {
                    self.dump = Some(
                        std::fs::File::open(&path).map_err(|e| io_err("opening", &path, e))?,
                    );
                } else {
                    let p = path.clone();
                    let tw = Instant::now();
                    self.wait_for("the first dump frame", || p.exists())?;
                    self.cost.wait_s += tw.elapsed().as_secs_f64();
                    continue;
                }
            }
            let ti = Instant::now();
            let mut chunk = String::new();
            self.dump
                .as_mut()
                .expect("opened above")
                .read_to_string(&mut chunk)
                .map_err(|e| io_err("reading", &path, e))?;
            self.dump_buffer.push_str(&chunk);
            let mut found = false;
            while let Some((frame_step, consumed)) = self.parse_frame(&path)? {
                self.dump_buffer.drain(..consumed);
                self.cost.count += 1;
                if frame_step == target {
                    found = true;
                    break;
                }
                if frame_step > target {
                    return Err(LiggghtsError::LogFormat {
                        log: path.clone(),
                        message: format!("frame of step {frame_step} where step {target} was expected"),
                    });
                }
            }
            self.cost.io_s += ti.elapsed().as_secs_f64();
            if found {
                self.update_diagnostics();
                return Ok(());
            }
            // Nothing complete yet: wait for the file to grow (the check comes before the
            // one on the child, so a last frame written just before it exits is read).
            let before = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let p = path.clone();
            let tw = Instant::now();
            let what = format!("the dump frame of step {target}");
            self.wait_for(&what, || {
                std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0) > before
            })?;
            self.cost.wait_s += tw.elapsed().as_secs_f64();
        }
    }

    /// Parses one complete frame at the start of the dump buffer into `state`: its step
    /// and the bytes it took; `None` when the buffer holds no complete frame yet.
    fn parse_frame(&mut self, path: &Path) -> Result<Option<(u64, usize)>, LiggghtsError> {
        let bad = |message: String| LiggghtsError::LogFormat {
            log: path.to_path_buf(),
            message,
        };
        let buf = &self.dump_buffer;
        // Lines with their end offsets; only complete lines count.
        let mut lines = Vec::new();
        let mut start = 0;
        for (i, b) in buf.bytes().enumerate() {
            if b == b'\n' {
                lines.push((&buf[start..i], i + 1));
                start = i + 1;
                if lines.len() >= 9 {
                    let n: usize = lines[3].0.trim().parse().unwrap_or(usize::MAX);
                    if n != usize::MAX && lines.len() >= 9 + n {
                        break;
                    }
                }
            }
        }
        if lines.len() < 9 {
            return Ok(None);
        }
        if lines[0].0 != "ITEM: TIMESTEP" || lines[2].0 != "ITEM: NUMBER OF ATOMS" {
            return Err(bad(format!("not a LIGGGHTS dump frame: `{}`", lines[0].0)));
        }
        let step: u64 = lines[1].0.trim().parse().map_err(|_| bad(format!("bad step `{}`", lines[1].0)))?;
        let n: usize = lines[3].0.trim().parse().map_err(|_| bad(format!("bad count `{}`", lines[3].0)))?;
        if lines.len() < 9 + n {
            return Ok(None);
        }
        let consumed = lines[8 + n].1;
        let mut s = ParticleState::default();
        for (line, _) in &lines[9..9 + n] {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(format!("bad atom row `{line}`")))?;
            if v.len() != 13 {
                return Err(bad(format!("atom row with {} columns, expected 13: `{line}`", v.len())));
            }
            let (r, m) = (v[11], v[12]);
            s.id.push(ParticleId((v[0] as u64).saturating_sub(1)));
            s.material.push((v[1] as u16).saturating_sub(1));
            s.position.push([v[2], v[3], v[4]]);
            s.velocity.push([v[5], v[6], v[7]]);
            s.angular_velocity.push([v[8], v[9], v[10]]);
            s.radius.push(r);
            s.mass.push(m);
            s.inertia.push(0.4 * m * r * r);
        }
        self.state = s;
        Ok(Some((step, consumed)))
    }

    fn check_finite(&self) -> Result<(), DemError> {
        let s = &self.state;
        if let Some(k) = (0..s.len()).find(|&k| {
            !(s.position[k].iter().all(|c| c.is_finite())
                && s.velocity[k].iter().all(|c| c.is_finite()))
        }) {
            return Err(DemError::NonFinite {
                id: s.id[k].0,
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
        let mean_ms = if c.count > 0 {
            1e3 * c.wait_s / c.count as f64
        } else {
            0.0
        };
        match self.mode {
            Mode::Coupled { interval } => format!(
                "liggghts-files: {} exchanges (every {interval} DEM steps): waited {:.3} s for LIGGGHTS (mean {mean_ms:.3} ms), file I/O {:.3} s, {} stall(s) of {LIGGGHTS_POLL_S} s; fluid forces lag one coupling interval",
                c.count, c.wait_s, c.io_s, c.stalls
            ),
            Mode::Dump { every } => format!(
                "liggghts-files: {} dump frames read (every {every} DEM steps): waited {:.3} s for LIGGGHTS (mean {mean_ms:.3} ms), file I/O {:.3} s; no fluid, so no exchange back and no stalls",
                c.count, c.wait_s, c.io_s
            ),
        }
    }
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
        if let Some(e) = self.pending_error.take() {
            self.kill();
            return Err(dem_error(e));
        }
        if steps == 0 {
            return Ok(());
        }
        match self.mode {
            Mode::Coupled { interval } => self.advance_coupled(steps, interval).map_err(dem_error)?,
            Mode::Dump { .. } => {
                let target = self.step + steps;
                self.read_dump_until(target).map_err(dem_error)?;
                self.step = target;
                if self.step >= self.total_steps {
                    self.finish_child().map_err(dem_error)?;
                }
            }
        }
        if let Mode::Coupled { .. } = self.mode {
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
        // The trait gives no error path here: a failure is kept and reported by the next
        // advance (which then finds the child gone or the files missing).
        let first = self.child.is_none() && self.exchanges == 0;
        let result = if first {
            self.publish(&load, false).and_then(|_| self.start())
        } else {
            self.publish(&load, true)
        };
        if let Err(e) = result {
            self.pending_error = Some(e);
        }
        self.last_load = load;
    }
    fn exchange_cost(&self) -> Vec<(&'static str, f64)> {
        let c = self.cost;
        let mean = if c.count > 0 { c.wait_s / c.count as f64 } else { 0.0 };
        let mut v = vec![
            ("count", c.count as f64),
            ("wait_total_s", c.wait_s),
            ("wait_mean_s", mean),
            ("io_total_s", c.io_s),
            (
                "io_mean_s",
                if c.count > 0 { c.io_s / c.count as f64 } else { 0.0 },
            ),
        ];
        if let Mode::Coupled { interval } = self.mode {
            v.push(("stalls_10s", c.stalls as f64));
            v.push(("interval_dem_steps", interval as f64));
            v.push(("force_lag_intervals", 1.0));
        }
        v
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
        assert!(parse_rows("2\n0.1 0.2 0.3 \n", false).is_none(), "one row short");
        assert!(parse_rows("1\n0.1 0.2 0.3", false).is_none(), "no final newline");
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
                "reset_timestep 1",
                "fix fluidize_cfd all couple/cfd couple_every 100 file /o/coupling/",
                "fix fluidize_force all couple/cfd/force/implicit",
                "reset_timestep 0",
                "run 2000"
            ]
        );
    }

    #[test]
    fn dump_tail_has_ids_and_17_digits() {
        let t = dump_tail(Path::new("/o/particles.dump"), 5, 100);
        assert!(t.contains("custom 5 /o/particles.dump id type x y z vx vy vz omegax omegay omegaz radius mass\n"), "{t}");
        assert_eq!(t.matches("%.17g").count(), 11, "{t}");
        assert!(t.contains("sort id"));
        assert!(t.ends_with("run 100\n"));
    }
}
