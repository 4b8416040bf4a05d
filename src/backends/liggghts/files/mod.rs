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

mod child;
mod exchange;
mod pipes;
pub mod wire;

use self::pipes::{io_err, make_pipe, Pipe};
use self::wire::{coupled_tail, gcd};
use super::{find_liggghts, write_deck, LiggghtsError};
use crate::particles::{
    ContactDiagnostics, DemError, FluidLoad, ParticleId, ParticleSide, ParticleState,
};
use crate::plan::{Plan, WallGeometry};
use crate::vec3::{self, Vec3};
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::Duration;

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
pub const ANSWER_TIMEOUT: Duration = crate::backends::peer::IDLE_TIMEOUT;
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

impl LiggghtsFiles {
    /// The side for a run: writes the deck into `dir`, replaces the exchange files of an
    /// earlier run by fresh pipes and starts LIGGGHTS, exchanging every CFD step (coupled
    /// scenes) or every sample (scenes without a fluid).
    pub fn new(plan: &Plan, dir: &Path) -> Result<LiggghtsFiles, LiggghtsError> {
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
        Self::coupled(plan, dir, interval, total)
    }

    /// As [`LiggghtsFiles::new`], exchanging every `interval` DEM steps for `total` steps
    /// whatever the scene (the benchmark measures the exchange this way).
    pub fn coupled(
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
        if plan.open.iter().flatten().any(|o| *o) {
            return Err(LiggghtsError::Unsupported {
                what: "open domain faces with --particles liggghts-files".into(),
                why: "LIGGGHTS's file coupling cannot lose particles during a run (its files have no ids); use --particles liggghts".into(),
            });
        }
        let deck = write_deck(plan, &plan.initial, plan.dem.dt, total, dir)?;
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

        let density = plan.materials.density.clone();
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

    pub(super) fn update_diagnostics(&mut self) {
        self.diagnostics = crate::backends::liggghts::diagnostics::contact_diagnostics(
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

    pub(super) fn advance_files(&mut self, steps: u64) -> Result<(), LiggghtsError> {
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

    pub(super) fn check_finite(&self) -> Result<(), DemError> {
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
mod tests;
