//! The one time loop every run goes through. Each pass advances one interval and then
//! records: with a fluid, an interval is one CFD step (locate on a mesh, the coupling step
//! and the fluid step, then the particles' DEM steps with the forces of this coupling, so that
//! the first interval already feels the fluid); without one, it is a chunk of DEM steps up to
//! the next sample or checkpoint. After each interval the engine's checks run (the native DEM
//! checks itself every step; other sides and the fluid are checked here), the observers see
//! the state, and every `output.sample_every` intervals a time-series row, VTK frames and the
//! state kept for a failure's checkpoint are written. A run that fails stops with a diagnosis,
//! writes that checkpoint and a summary with status `failed`, and keeps what it had written.

mod checkpoint;
mod finish;
mod interval;

use crate::engine::bed_stats::{self, BedStats};
use crate::engine::coupler::Coupler;
use crate::engine::fluid_metrics::FluidAverages;
use crate::engine::records;
use crate::engine::sides::{self, Dem};
use crate::engine::{
    io, RunError, RunOptions, COUPLED_COLUMNS, FLUID_PVD_FILE, PVD_FILE, TIME_SERIES_COLUMNS,
    TIME_SERIES_FILE,
};
use crate::fluid::{EmptyExchange, FluidCells, FluidError, FluidSide, FluidStepReport};
use crate::grid::CellIndex;
use crate::metrics::Observer;
use crate::output::checkpoint::Checkpoint;
use crate::output::csv::TimeSeries;
use crate::output::progress::Progress;
use crate::output::summary::Summary;
use crate::output::vtk::PvdCollection;
use crate::particles::DemError;
use crate::plan::Plan;
use crate::stability::{Failure, RunChecks};
use std::path::Path;
use std::time::Instant;

/// Runs a planned scene (see the module doc).
pub fn run(plan: &Plan, opts: &RunOptions) -> Result<Summary, RunError> {
    sides::check(plan, opts)?;
    let mut run = Run::start(plan, opts)?;
    while let Some(chunk) = run.next_chunk() {
        if !run.interval(chunk)? {
            break;
        }
        run.record()?;
    }
    run.finish()
}

/// The fluid part of a run with a fluid.
pub(super) struct FluidRun {
    side: Box<dyn FluidSide>,
    /// The coupling (scenes with particles and a `[coupling]`).
    coupler: Option<Coupler>,
    /// The exchange of a fluid without coupling.
    empty: EmptyExchange,
    /// CFD steps done.
    steps_done: u64,
    /// Each particle's cell on a mesh (the side locates them).
    located: Vec<CellIndex>,
    /// Particles removed for being outside every cell of a mesh.
    outside_mesh: u64,
    averages: FluidAverages,
    /// The last fluid step's report and pressure drop.
    report: FluidStepReport,
    pressure_drop: f64,
    pvd: Option<PvdCollection>,
    /// Bed height and plugs (bed_stats.rs), when the metrics ask for them.
    bed: Option<BedStats>,
    bed_series: Option<TimeSeries>,
}

pub(super) struct Run<'a> {
    plan: &'a Plan,
    opts: &'a RunOptions,
    out: &'a Path,
    wall: Instant,
    dem: Option<Dem>,
    fluid: Option<FluidRun>,
    observer: Observer,
    series: Option<TimeSeries>,
    pvd: Option<PvdCollection>,
    progress: Progress,
    warnings: Vec<String>,
    checks: RunChecks,
    /// Why the run stopped early: the error to return (none: the engine's own check found
    /// it diverging) and the diagnosis.
    error: Option<RunError>,
    diagnosis: Option<Failure>,
    /// The state at the last sample, kept for the checkpoint written if the run fails.
    last_good: (Checkpoint, f64),
    /// Intervals in the run, and where this run stops (`--stop-after`).
    total: u64,
    stop_at: u64,
    /// Whether the run writes checkpoints it restarts from ([`sides::not_restartable`]).
    restartable: bool,
    /// A signal asked the run to stop ([`crate::engine::interrupt`]).
    interrupted: bool,
}

impl<'a> Run<'a> {
    /// Builds the sides and the outputs (or resumes them from a checkpoint).
    fn start(plan: &'a Plan, opts: &'a RunOptions) -> Result<Run<'a>, RunError> {
        let wall = Instant::now();
        let out = opts.out_dir.as_path();
        let restart = match &opts.restart {
            Some(path) => Some(checkpoint::read(plan, path)?),
            None => None,
        };
        let (liggghts_resume, openfoam_resume) = match &restart {
            Some(r) => sides::resumes(&r.cp, &r.path, opts)?,
            None => (None, None),
        };
        std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
        let has_particles = plan.fluid.is_none() || !plan.initial.is_empty();
        let mut dem = if has_particles {
            Some(Dem::build(plan, opts, liggghts_resume.as_ref())?)
        } else {
            None
        };
        let mut observer = Observer::new(&plan.metrics);
        observer.bodies = plan.bodies.len() as u64;
        let mut warnings = plan.warnings.clone();
        let (fluid, series, pvd, total) = match &plan.fluid {
            Some(fplan) => {
                let particles = dem.as_ref().map_or(0, |d| d.side().state().len());
                let side = sides::build_fluid(plan, opts, particles, openfoam_resume)?;
                let coupler = plan.coupling.as_ref().map(|c| {
                    Coupler::new(
                        c.clone(),
                        fplan.config.density,
                        fplan.config.viscosity,
                        plan.gravity,
                        side.cells(),
                    )
                    .with_bodies(&plan.bodies)
                    .with_open_fraction(&fplan.config.open_fraction)
                    .with_threads(plan.dem.threads)
                });
                let bed = BedStats::new(plan);
                let cells = side.cells().len();
                let mut fluid = FluidRun {
                    side,
                    coupler,
                    empty: EmptyExchange::new(cells),
                    steps_done: 0,
                    located: Vec::new(),
                    outside_mesh: 0,
                    averages: FluidAverages::new(plan, fplan.steps),
                    report: FluidStepReport::default(),
                    pressure_drop: f64::NAN,
                    pvd: None,
                    bed,
                    bed_series: None,
                };
                let t = match &restart {
                    Some(r) => {
                        checkpoint::restore(r, dem.as_mut(), &mut fluid, &mut observer)?;
                        Some(fluid.side.time())
                    }
                    None => None,
                };
                let rows = restart.as_ref().map(|r| (r.totals.series_rows, &r.path));
                if let (Some(_), true) = (&fluid.bed, plan.output.csv) {
                    let path = out.join(bed_stats::BED_FILE);
                    fluid.bed_series =
                        Some(checkpoint::series(&path, &bed_stats::BED_COLUMNS, t, None)?);
                }
                let series = if plan.output.csv {
                    let path = out.join(TIME_SERIES_FILE);
                    Some(checkpoint::series(&path, &COUPLED_COLUMNS, t, rows)?)
                } else {
                    None
                };
                let pvd =
                    checkpoint::collection(plan.output.vtk && dem.is_some(), out, PVD_FILE, t)?;
                if let FluidCells::Grid(_) = fluid.side.cells() {
                    fluid.pvd = checkpoint::collection(plan.output.vtk, out, FLUID_PVD_FILE, t)?;
                }
                (Some(fluid), series, pvd, fplan.steps)
            }
            None => {
                let (series, pvd) =
                    particle_outputs(plan, out, restart.as_ref(), dem.as_mut(), &mut observer)?;
                (None, series, pvd, plan.dem.steps)
            }
        };
        let sim_time = match &plan.fluid {
            Some(f) => total as f64 * f.dt,
            None => total as f64 * plan.dem.dt,
        };
        let mut progress = Progress::new(sim_time, opts.quiet);
        for w in &plan.warnings {
            progress.message(&format!("warning: {w}"));
        }
        if let (None, Some(d)) = (&fluid, &dem) {
            if plan.output.checkpoint_every > 0 && matches!(d, Dem::LiggghtsFiles(_)) {
                let w = format!(
                    "output.checkpoint_every: --particles {} writes no checkpoints",
                    d.name()
                );
                progress.message(&format!("warning: {w}"));
                warnings.push(w);
            }
        }
        let stop_at = sides::stop_at(plan, opts, total);
        if let (Some(k), Some(f)) = (opts.stop_after_steps, &plan.fluid) {
            let dem_steps = stop_at * f.dem_steps_per_cfd;
            if stop_at < total && dem_steps != k {
                let w = format!(
                    "--stop-after {k}: a run with a fluid stops at a CFD step boundary ({} DEM steps each): it stops after {dem_steps} DEM steps",
                    f.dem_steps_per_cfd
                );
                progress.message(&format!("warning: {w}"));
                warnings.push(w);
            }
        }
        let restartable = sides::not_restartable(plan, opts).is_none();
        let mut run = Run {
            plan,
            opts,
            out,
            wall,
            dem,
            fluid,
            observer,
            series,
            pvd,
            progress,
            warnings,
            checks: RunChecks::default(),
            error: None,
            diagnosis: None,
            last_good: (Checkpoint::new(), 0.0),
            total,
            stop_at,
            restartable,
            interrupted: false,
        };
        if let Some(r) = &restart {
            run.checks = r.totals.checks;
        }
        if run.fluid.is_none() {
            // A run without a fluid records its start (unless it continues one).
            if opts.restart.is_none() {
                run.observe();
                run.sample_particles()?;
            }
            let dem = run.dem.as_ref().expect("particles");
            run.checks.particles(dem.side().state());
        }
        run.last_good = run.good_state()?;
        Ok(run)
    }

    /// Simulated time reached.
    fn time(&self) -> f64 {
        match (&self.fluid, &self.dem) {
            (Some(f), _) => f.side.time(),
            (None, Some(d)) => d.side().time(),
            (None, None) => 0.0,
        }
    }

    /// Intervals done (CFD steps with a fluid, DEM steps without).
    fn done(&self) -> u64 {
        match &self.fluid {
            Some(f) => f.steps_done,
            None => self.dem.as_ref().map_or(0, |d| d.side().steps_done()),
        }
    }

    /// The next interval's length, or None at the end: one CFD step with a fluid; without
    /// one, the DEM steps up to the next sample or checkpoint (one with `observe_every_step`).
    fn next_chunk(&mut self) -> Option<u64> {
        let done = self.done();
        if done >= self.stop_at {
            return None;
        }
        if crate::engine::interrupt::requested() {
            self.interrupted = true;
            return None;
        }
        if self.fluid.is_some() {
            return Some(1);
        }
        let every = self.plan.output.sample_every;
        let mut chunk = (every - done % every).min(self.stop_at - done);
        let ce = self.plan.output.checkpoint_every;
        if ce > 0 {
            chunk = chunk.min(ce - done % ce);
        }
        if self.plan.observe_every_step {
            chunk = 1;
        }
        Some(chunk)
    }

    /// Stops the run with `diagnosis` (and `error`, else it is the engine's own check).
    fn stop(&mut self, diagnosis: Failure, error: Option<RunError>) -> Result<bool, RunError> {
        self.diagnosis = Some(diagnosis);
        self.error = error;
        Ok(false)
    }

    fn dem_error(&self, source: DemError) -> RunError {
        RunError::Dem {
            source,
            out_dir: self.out.to_path_buf(),
        }
    }

    fn fluid_error(&self, source: FluidError) -> RunError {
        RunError::Fluid {
            source: Box::new(source),
            out_dir: self.out.to_path_buf(),
        }
    }

    /// The observers see the particles.
    fn observe(&mut self) {
        let Some(d) = &self.dem else {
            return;
        };
        let t = match &self.fluid {
            Some(f) => f.side.time(),
            None => d.side().time(),
        };
        self.observer.observe(
            d.side().state(),
            &d.side().diagnostics(),
            t,
            self.plan.gravity,
        );
    }

    /// A run without a fluid: the time-series row and the particles' frame.
    fn sample_particles(&mut self) -> Result<(), RunError> {
        let d = self.dem.as_ref().expect("particles").side();
        records::write_row(&mut self.series, &records::particle_row(d))?;
        records::particle_frame(&mut self.pvd, self.out, d, d.steps_done(), d.time())
    }

    /// After an interval: the observers, and at a sample the records and the state kept for
    /// a failure; the native DEM's checkpoint when one is due.
    fn record(&mut self) -> Result<(), RunError> {
        self.observe();
        let done = self.done();
        let plan = self.plan;
        if done % plan.output.sample_every == 0 || done == self.total {
            match &mut self.fluid {
                None => {
                    self.sample_particles()?;
                    let d = self.dem.as_ref().expect("particles").side();
                    self.progress.update(d.time(), done);
                }
                Some(f) => {
                    let dem = self.dem.as_ref().map(|d| d.side());
                    let side = f.side.as_ref();
                    let row = records::coupled_row(dem, side, f.pressure_drop, &f.report);
                    records::write_row(&mut self.series, &row)?;
                    if let Some(d) = dem {
                        records::particle_frame(&mut self.pvd, self.out, d, done, side.time())?;
                    }
                    let eps = f.coupler.as_ref().map(|c| c.eps.as_slice());
                    records::fluid_frame(&mut f.pvd, self.out, side, eps, done)?;
                    self.progress.update(side.time(), done);
                }
            }
            self.last_good = self.good_state()?;
        }
        let ce = plan.output.checkpoint_every;
        if self.restartable && ce > 0 && done % ce == 0 && done < self.total {
            self.write_checkpoint()?;
        }
        Ok(())
    }

    fn good_state(&self) -> Result<(Checkpoint, f64), RunError> {
        if let (None, Some(Dem::Native(native))) = (&self.fluid, &self.dem) {
            let t = crate::particles::ParticleSide::time(native.as_ref());
            return Ok((self.checkpoint()?, t));
        }
        let fluid = self.fluid.as_ref().map(|f| {
            (
                f.side.as_ref(),
                f.coupler.as_ref().map(|c| c.eps.as_slice()),
            )
        });
        records::good_state(self.dem.as_ref(), fluid)
    }
}

/// The time series and the particles' collection of a run without a fluid: new, or resumed
/// with the native DEM's state and the observer from the checkpoint of `restart`.
fn particle_outputs(
    plan: &Plan,
    out: &Path,
    restart: Option<&checkpoint::Restart>,
    dem: Option<&mut Dem>,
    observer: &mut Observer,
) -> Result<(Option<TimeSeries>, Option<PvdCollection>), RunError> {
    let t = match restart {
        Some(r) => Some(checkpoint::restore_particles(r, dem, observer)?),
        None => None,
    };
    let rows = restart.map(|r| (r.totals.series_rows, &r.path));
    let series = if plan.output.csv {
        let path = out.join(TIME_SERIES_FILE);
        Some(checkpoint::series(&path, &TIME_SERIES_COLUMNS, t, rows)?)
    } else {
        None
    };
    let pvd = checkpoint::collection(plan.output.vtk, out, PVD_FILE, t)?;
    Ok((series, pvd))
}
