//! LIGGGHTS 3.8 in-process as the particle side (`--particles liggghts`): libliggghts.so.3
//! loaded at run time, opened without MPI, fed the deck of [`super::deck`] command by
//! command, advanced with `run N pre no post no`; particles read in place through
//! `lammps_extract_atom`, fluid forces written into the per-atom arrays of
//! `couple/cfd/force/implicit` (`Ksl`, `uf`, `dragforce`), rows in LIGGGHTS's own local
//! order (each row's id is its atom id - 1; read sequentially, 0.03 ms per 1,000 particles
//! at 2e5, where gathering the rows in id order cost 0.33).
//!
//! What differs from the native side, and why:
//! - LIGGGHTS's implicit fix adds K (u_f - v) with the velocity of the half step in its
//!   post-force stage (explicit in v), where the native side solves the drag backward in
//!   time in each half kick. Both give the same terminal velocity; LIGGGHTS needs
//!   dt < 2 m / K to stay stable.
//! - Contact counts are not exported by LIGGGHTS's C API: [`ContactDiagnostics`] is
//!   computed from the geometry (a sphere touches a wall or another sphere when they
//!   overlap, the same test the native force loops make), for the particle with id 0
//!   always, for all pairs only up to [`PAIR_COUNT_LIMIT`] particles (above it
//!   `active_contacts` counts wall contacts only). The elastic energy is not computed (0).
//! - LIGGGHTS ends the whole process (`exit(1)`) on an error. Before opening it in-process
//!   the setup is tried with the stock `liggghts` binary in a child process, so that a deck
//!   LIGGGHTS refuses comes back as an error with its own message; an error during the run
//!   itself still ends the process, and an exit hook then prints LIGGGHTS's `ERROR` line
//!   and the log it is in.
//!
//! Checkpoints ([`LiggghtsLibrary::save`], [`Resume`]): LIGGGHTS's own `write_restart` file
//! beside fluidize's checkpoint, which carries its name, size and hash. LIGGGHTS redoes its
//! setup (neighbour lists, forces) on the first run after `read_restart`, and a setup is not
//! neutral in LIGGGHTS: measured on the 3,000-bead pour at step 3,000 with the stock binary,
//! one `run 0` changes the next step's velocities of the 134 beads in contact by up to
//! 1.3e-3 m/s (a continuous run carries its forces over, `pre no`). So the run that writes a
//! checkpoint does the same setup (`run 0`) right after `write_restart`, and a restart
//! continues that run bit for bit (tests/restart_liggghts.rs); a run that writes
//! checkpoints differs from one that writes none by those setups.

pub use super::ffi::LIBRARY;
use super::ffi::{stdout_to, Api};
use super::restart::file_hash;
pub use super::restart::{Resume, CHECKPOINT_SECTION, RESTART_FILE};
use super::{run_liggghts, DeckFiles, LiggghtsError};
use crate::backends::liggghts::diagnostics::contact_diagnostics;
use crate::output::checkpoint::Checkpoint;
use crate::particles::{
    ContactDiagnostics, DemError, FluidLoad, ParticleId, ParticleSide, ParticleState,
};
use crate::plan::{Plan, WallGeometry};
use crate::vec3::{self, Vec3};
use std::ffi::{c_char, c_int, c_void, CString};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::Instant;

/// How to install it, as the not-loaded error says it.
pub const LIBRARY_INSTALL_HINT: &str =
    "install it with `sudo bash scripts/install-external.sh --liggghts-only`";
/// The LIGGGHTS log of an in-process run, in its directory.
pub const LIBRARY_LOG: &str = "log.liggghts";
/// LIGGGHTS's screen output of an in-process run, in its directory.
pub const LIBRARY_SCREEN: &str = "screen.liggghts";
/// Up to this many particles `active_contacts` counts particle pairs too (O(n^2) test).
pub const PAIR_COUNT_LIMIT: usize = 512;
/// Errors of opening LIGGGHTS in-process. Exit code 1.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    /// libliggghts.so.3 cannot be loaded or lacks a symbol.
    #[error("LIGGGHTS is not installed: cannot load {LIBRARY} ({reason}); {LIBRARY_INSTALL_HINT}")]
    NotLoaded { reason: String },
    /// Writing the deck, or LIGGGHTS (stock binary) refusing its setup.
    #[error(transparent)]
    Deck(#[from] LiggghtsError),
    /// The in-process instance did not give what the coupling needs.
    #[error("LIGGGHTS in-process ({}): {message}", log.display())]
    Setup { message: String, log: PathBuf },
}

fn api() -> Result<&'static Api, LibraryError> {
    super::ffi::api().map_err(|reason| LibraryError::NotLoaded { reason })
}

/// Whether libliggghts.so.3 can be loaded here.
pub fn library_available() -> Result<(), LibraryError> {
    api().map(|_| ())
}

/// One LIGGGHTS instance per process at a time: MPI_COMM_WORLD and LIGGGHTS's statics are
/// shared, so concurrent instances (parallel tests) would interfere.
static INSTANCE: Mutex<()> = Mutex::new(());

/// The log of the running instance, for the exit hook.
static RUNNING_LOG: Mutex<Option<PathBuf>> = Mutex::new(None);

/// Runs when LIGGGHTS calls `exit` on an error: passes its own `ERROR` line on.
extern "C" fn report_liggghts_exit() {
    let Ok(guard) = RUNNING_LOG.try_lock() else {
        return;
    };
    let Some(log) = guard.as_ref() else { return };
    let text = std::fs::read_to_string(log).unwrap_or_default();
    if let Some(line) = text.lines().find(|l| l.trim_start().starts_with("ERROR")) {
        eprintln!(
            "error: LIGGGHTS stopped the process: {} (log: {})",
            line.trim(),
            log.display()
        );
    }
}

fn register_exit_hook() {
    static ONCE: OnceLock<()> = OnceLock::new();
    ONCE.get_or_init(|| unsafe {
        super::ffi::atexit(report_liggghts_exit);
    });
}

/// The fix ids the coupled deck adds (the per-atom arrays keep LIGGGHTS's names).
const COUPLING_FIXES: [&str; 2] = [
    "fix fluidize_cfd all couple/cfd couple_every 0 mpi",
    "fix fluidize_force all couple/cfd/force/implicit",
];

/// Up to this many particles the neighbour list is built by all pairs (`neighbor ... nsq`)
/// instead of bins: LIGGGHTS clears every bin of the box at each build, and a few small
/// particles in a large box (the settling sphere: 24 million bins) cost milliseconds a
/// build that way.
pub const NSQ_LIMIT: usize = 100;

/// The setup commands: the deck's script without its final `run`, plus the coupling fixes
/// for coupled scenes; all-pairs neighbour lists for at most [`NSQ_LIMIT`] particles.
fn setup_commands(script: &str, coupled: bool, particles: usize) -> Vec<String> {
    let mut lines: Vec<String> = script
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| match l.strip_suffix(" bin") {
            Some(head) if particles <= NSQ_LIMIT && l.starts_with("neighbor ") => {
                format!("{head} nsq")
            }
            _ => l.to_string(),
        })
        .collect();
    if lines.last().is_some_and(|l| l.starts_with("run ")) {
        lines.pop();
    }
    if coupled {
        lines.extend(COUPLING_FIXES.iter().map(|s| s.to_string()));
    }
    lines
}

/// The LIGGGHTS particle side, in-process.
pub struct LiggghtsLibrary {
    api: &'static Api,
    lmp: *mut c_void,
    _instance: MutexGuard<'static, ()>,
    dir: PathBuf,
    log: PathBuf,
    dt: f64,
    step: u64,
    coupled: bool,
    initial_count: usize,
    /// Local index of each row of `state` (rows in LIGGGHTS's local order).
    local_of_row: Vec<usize>,
    state: ParticleState,
    diagnostics: ContactDiagnostics,
    walls: Vec<WallGeometry>,
    periodic: [bool; 3],
    box_length: Vec3,
    run_seconds: f64,
    runs: u64,
    exchange_seconds: f64,
    exchanges: u64,
}

impl LiggghtsLibrary {
    /// Writes the deck for `plan.initial` into `dir`, tries its setup with the stock binary
    /// (when installed), opens LIGGGHTS in-process with its log and screen output in `dir`,
    /// feeds it the deck and runs `run 0` (forces at the initial state).
    pub fn new(plan: &Plan, dir: &Path) -> Result<LiggghtsLibrary, LibraryError> {
        Self::with_coupling(plan, dir, plan.coupling.is_some() && !plan.frozen, None)
    }

    /// As [`LiggghtsLibrary::new`], the particles read from the restart file of `resume`
    /// (`read_restart` in place of the deck's `read_data`) and the steps counted on from it.
    pub fn resume(
        plan: &Plan,
        dir: &Path,
        resume: &Resume,
    ) -> Result<LiggghtsLibrary, LibraryError> {
        Self::with_coupling(
            plan,
            dir,
            plan.coupling.is_some() && !plan.frozen,
            Some(resume),
        )
    }

    /// As [`LiggghtsLibrary::new`], with the coupling fixes whether or not the scene has a
    /// fluid (the benchmark measures the exchange of a scene without one).
    pub fn with_coupling(
        plan: &Plan,
        dir: &Path,
        coupled: bool,
        resume: Option<&Resume>,
    ) -> Result<LiggghtsLibrary, LibraryError> {
        let api = api()?;
        let deck = super::export_deck(plan, dir)?;
        let script = std::fs::read_to_string(&deck.input).map_err(|source| LiggghtsError::Io {
            action: "reading",
            path: deck.input.clone(),
            source,
        })?;
        let mut commands = setup_commands(&script, coupled, plan.initial.len());
        if let Some(r) = resume {
            let file = std::path::absolute(&r.file).unwrap_or_else(|_| r.file.clone());
            for c in commands.iter_mut().filter(|c| c.starts_with("read_data ")) {
                *c = format!("read_restart {}", super::deck::script_path(&file));
            }
        }
        let atoms = resume.map_or(plan.initial.len(), |r| r.atoms);
        commands.push("run 0".into());
        preflight(&deck, &commands)?;

        let guard = INSTANCE.lock().unwrap_or_else(|p| p.into_inner());
        let log = deck.dir.join(LIBRARY_LOG);
        let screen = deck.dir.join(LIBRARY_SCREEN);
        let _ = std::fs::remove_file(&log);
        register_exit_hook();
        *RUNNING_LOG.lock().unwrap_or_else(|p| p.into_inner()) = Some(log.clone());
        let args: Vec<CString> = [
            "fluidize".to_string(),
            "-log".into(),
            log.display().to_string(),
            "-screen".into(),
            screen.display().to_string(),
        ]
        .into_iter()
        .map(|a| CString::new(a).expect("paths have no NUL"))
        .collect();
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        let mut lmp: *mut c_void = std::ptr::null_mut();
        unsafe { (api.open_no_mpi)(argv.len() as c_int, argv.as_mut_ptr(), &mut lmp) };
        if lmp.is_null() {
            return Err(LibraryError::Setup {
                message: "lammps_open_no_mpi returned no instance".into(),
                log,
            });
        }
        let walls = plan.walls.iter().map(|w| w.geometry).collect();
        let mut me = LiggghtsLibrary {
            api,
            lmp,
            _instance: guard,
            dir: deck.dir.clone(),
            log,
            dt: plan.dem.dt,
            step: resume.map_or(0, |r| r.step),
            coupled,
            initial_count: plan.initial.len(),
            local_of_row: Vec::new(),
            state: ParticleState::default(),
            diagnostics: ContactDiagnostics::default(),
            walls,
            periodic: plan.periodic,
            box_length: vec3::sub(plan.domain_max, plan.domain_min),
            run_seconds: 0.0,
            runs: 0,
            exchange_seconds: 0.0,
            exchanges: 0,
        };
        let screen_file = deck.dir.join(LIBRARY_SCREEN);
        stdout_to(&screen_file, || {
            for c in &commands {
                me.command(c);
            }
        });
        if let Some(line) = me.log_error() {
            return Err(LibraryError::Setup {
                message: line,
                log: me.log.clone(),
            });
        }
        let natoms = unsafe { (api.get_natoms)(lmp) } as usize;
        if natoms != atoms {
            return Err(LibraryError::Setup {
                message: format!(
                    "read {natoms} atoms from {}, expected {atoms}",
                    resume.map_or(&deck.data, |r| &r.file).display(),
                ),
                log: me.log.clone(),
            });
        }
        if coupled {
            for (name, kind) in [("Ksl", 1), ("uf", 2), ("dragforce", 2)] {
                if me.fix_array(name, kind).is_null() {
                    return Err(LibraryError::Setup {
                        message: format!("the per-atom array `{name}` of couple/cfd/force/implicit is missing after `run 0`"),
                        log: me.log.clone(),
                    });
                }
            }
        }
        me.refresh().map_err(|e| LibraryError::Setup {
            message: e.to_string(),
            log: me.log.clone(),
        })?;
        Ok(me)
    }

    /// The directory with the deck, the log and the screen output.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// LIGGGHTS's log of this instance.
    pub fn log(&self) -> &Path {
        &self.log
    }

    /// Writes LIGGGHTS's restart file into `dir` (then a `run 0`, the setup a restart does:
    /// module doc) and names it, with its size and hash, in `cp`.
    pub fn save(&mut self, cp: &mut Checkpoint, dir: &Path) -> Result<(), LibraryError> {
        let file =
            std::path::absolute(dir.join(RESTART_FILE)).unwrap_or_else(|_| dir.join(RESTART_FILE));
        let tmp = file.with_file_name(format!("{RESTART_FILE}.{}.tmp", std::process::id()));
        self.command(&format!("write_restart {}", super::deck::script_path(&tmp)));
        // The setup a restart does after `read_restart` (module doc). What the side reads
        // is read anew after it, as a restarted run reads it after its setup: in a coupled
        // run the setup changes it (measured: without this read the fluidized bed's
        // restart left the uninterrupted run within 100 steps).
        self.command("run 0 post no");
        self.refresh().map_err(|e| LibraryError::Setup {
            message: e.to_string(),
            log: self.log.clone(),
        })?;
        if let Some(line) = self.log_error() {
            return Err(LibraryError::Setup {
                message: line,
                log: self.log.clone(),
            });
        }
        let io = |e: std::io::Error| LibraryError::Setup {
            message: format!("LIGGGHTS's restart file {}: {e}", tmp.display()),
            log: self.log.clone(),
        };
        let bytes = std::fs::read(&tmp).map_err(io)?;
        std::fs::rename(&tmp, &file).map_err(io)?;
        cp.put_json(
            CHECKPOINT_SECTION,
            &serde_json::json!({
                "file": RESTART_FILE,
                "bytes": bytes.len(),
                "fnv1a": file_hash(&bytes),
                "step": self.step,
                "atoms": self.state.len(),
            }),
        );
        Ok(())
    }

    fn command(&mut self, text: &str) {
        let c = CString::new(text).expect("commands have no NUL");
        unsafe { (self.api.command)(self.lmp, c.as_ptr()) };
    }

    /// The first `ERROR` line of the log (LIGGGHTS exits right after writing one; this
    /// catches what is written without exiting).
    fn log_error(&self) -> Option<String> {
        let text = std::fs::read_to_string(&self.log).ok()?;
        text.lines()
            .find(|l| l.trim_start().starts_with("ERROR"))
            .map(|l| l.trim().to_string())
    }

    fn atom(&self, name: &str) -> *mut c_void {
        let c = CString::new(name).expect("no NUL");
        unsafe { (self.api.extract_atom)(self.lmp, c.as_ptr()) }
    }

    /// A per-atom array of a fix: `kind` 1 for a vector (double*), 2 for an array (double**).
    fn fix_array(&self, id: &str, kind: c_int) -> *mut c_void {
        let c = CString::new(id).expect("no NUL");
        unsafe { (self.api.extract_fix)(self.lmp, c.as_ptr(), 1, kind, 0, 0) }
    }

    fn nlocal(&self) -> usize {
        let c = CString::new("nlocal").expect("no NUL");
        let p = unsafe { (self.api.extract_global)(self.lmp, c.as_ptr()) } as *const c_int;
        if p.is_null() {
            0
        } else {
            unsafe { *p }.max(0) as usize
        }
    }

    /// Reads the particles in place (pointers extracted anew: a run may reallocate them)
    /// into `state`, rows in LIGGGHTS's local order (atom id - 1 as each row's id), and
    /// computes the contact diagnostics.
    fn refresh(&mut self) -> Result<(), DemError> {
        let t = Instant::now();
        let n = self.nlocal();
        let id = self.atom("id") as *const c_int;
        let ty = self.atom("type") as *const c_int;
        let x = self.atom("x") as *const *const f64;
        let v = self.atom("v") as *const *const f64;
        let omega = self.atom("omega") as *const *const f64;
        let radius = self.atom("radius") as *const f64;
        let rmass = self.atom("rmass") as *const f64;
        let s = &mut self.state;
        s.id.clear();
        s.position.clear();
        s.velocity.clear();
        s.angular_velocity.clear();
        s.radius.clear();
        s.mass.clear();
        s.inertia.clear();
        s.material.clear();
        self.local_of_row.clear();
        if n > 0 {
            assert!(
                ![
                    id as *const c_void,
                    ty as _,
                    x as _,
                    v as _,
                    omega as _,
                    radius as _,
                    rmass as _
                ]
                .iter()
                .any(|p| p.is_null()),
                "atom_style granular provides id, type, x, v, omega, radius and rmass"
            );
            // In LIGGGHTS's own local order: sequential reads (ids carry the identity; the
            // engine keys what it keeps across steps by id).
            let row3 = |p: *const *const f64, i: usize| -> Vec3 {
                unsafe {
                    let r = *p.add(i);
                    [*r, *r.add(1), *r.add(2)]
                }
            };
            for i in 0..n {
                let k = (unsafe { *id.add(i) } - 1).max(0) as usize;
                let (r, m) = unsafe { (*radius.add(i), *rmass.add(i)) };
                s.id.push(ParticleId(k as u64));
                s.position.push(row3(x, i));
                s.velocity.push(row3(v, i));
                s.angular_velocity.push(row3(omega, i));
                s.radius.push(r);
                s.mass.push(m);
                s.inertia.push(0.4 * m * r * r);
                s.material.push((unsafe { *ty.add(i) } - 1).max(0) as u16);
                self.local_of_row.push(i);
            }
        }
        self.exchange_seconds += t.elapsed().as_secs_f64();
        self.exchanges += 1;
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
        self.diagnostics = contact_diagnostics(
            &self.state,
            &self.walls,
            self.periodic,
            self.box_length,
            PAIR_COUNT_LIMIT,
        );
        Ok(())
    }
}

/// Tries the setup commands with the stock binary in `DECK/preflight`: a deck LIGGGHTS
/// refuses comes back as its own error message instead of ending this process. Skipped
/// (nothing to try with) when the binary is not installed.
fn preflight(deck: &DeckFiles, commands: &[String]) -> Result<(), LibraryError> {
    if super::find_liggghts().is_err() {
        return Ok(());
    }
    let input = deck.dir.join("in.setup");
    let mut text = String::from("# setup of the in-process run, tried with the stock binary\n");
    for c in commands {
        text.push_str(c);
        text.push('\n');
    }
    std::fs::write(&input, text).map_err(|source| LiggghtsError::Io {
        action: "writing",
        path: input.clone(),
        source,
    })?;
    let setup = DeckFiles {
        input,
        ..deck.clone()
    };
    run_liggghts(&setup, &deck.dir.join("preflight"))?;
    Ok(())
}

impl Drop for LiggghtsLibrary {
    fn drop(&mut self) {
        unsafe { (self.api.close)(self.lmp) };
        *RUNNING_LOG.lock().unwrap_or_else(|p| p.into_inner()) = None;
    }
}

impl ParticleSide for LiggghtsLibrary {
    fn advance(&mut self, steps: u64) -> Result<(), DemError> {
        if steps == 0 {
            return Ok(());
        }
        let t = Instant::now();
        // `pre no`: no new setup, so the first half kick uses the forces of the last step
        // (as the native side carries its forces over).
        self.command(&format!("run {steps} pre no post no"));
        self.run_seconds += t.elapsed().as_secs_f64();
        self.runs += 1;
        self.step += steps;
        self.refresh()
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
            ("liggghts_run", self.run_seconds),
            ("liggghts_exchange", self.exchange_seconds),
        ]
    }
    fn stage_calls(&self) -> Vec<(&'static str, u64)> {
        vec![
            ("liggghts_run", self.runs),
            ("liggghts_exchange", self.exchanges),
        ]
    }
    fn removed(&self) -> u64 {
        self.initial_count.saturating_sub(self.state.len()) as u64
    }
    fn set_fluid_load(&mut self, load: FluidLoad) {
        assert!(
            self.coupled,
            "set_fluid_load on a LIGGGHTS deck without couple/cfd fixes"
        );
        let t = Instant::now();
        let ksl = self.fix_array("Ksl", 1) as *mut f64;
        let uf = self.fix_array("uf", 2) as *const *mut f64;
        let drag = self.fix_array("dragforce", 2) as *const *mut f64;
        assert!(!ksl.is_null() && !uf.is_null() && !drag.is_null());
        let n = self.local_of_row.len();
        let k_of = |row: usize| load.drag_coefficient.get(row).copied().unwrap_or(0.0);
        for (row, &i) in self.local_of_row.iter().enumerate().take(n) {
            let u = load.fluid_velocity.get(row).copied().unwrap_or([0.0; 3]);
            let f = load.explicit.get(row).copied().unwrap_or([0.0; 3]);
            unsafe {
                *ksl.add(i) = k_of(row);
                let (ur, fr) = (*uf.add(i), *drag.add(i));
                for c in 0..3 {
                    *ur.add(c) = u[c];
                    *fr.add(c) = f[c];
                }
            }
        }
        self.exchange_seconds += t.elapsed().as_secs_f64();
    }
}

#[cfg(test)]
#[path = "library_tests.rs"]
mod tests;
