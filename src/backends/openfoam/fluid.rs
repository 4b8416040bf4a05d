//! [`OpenFoamFluid`]: the fluid side run by our OpenFOAM solver `fluidizeFoam` as a child
//! process, stepped through the shared-memory [`Segment`]. Start: the case is written
//! ([`super::case`]) into the run directory, `blockMesh` makes the mesh, the solver starts with
//! the environment Debian's OpenFOAM needs (WM_PROJECT_DIR), logging to the case folder, and
//! its cell centres are checked against the scene's grid (same cells, same order). Each step:
//! eps, K_sl, U_s, sources and the inlet velocities go in; U, p, grad p and the boundary
//! flows come back. A solver that dies is reported within about a second, one that uses no
//! CPU time while we wait for it (stopped, hung) after [`crate::backends::peer::IDLE_TIMEOUT`],
//! with the tail of its log; the segment is removed (Drop) and the output so far kept.
//! [`SolverProcess`] is the process control on its own (also used with `shmEcho` in tests).
//! Checkpoints: the solver writes its fields at the present time on request, fluidize keeps
//! a copy of that time directory beside checkpoint.bin ([`RESTART_DIR`], each file's size
//! and hash in the checkpoint), and a restart starts the new case from it
//! ([`OpenFoamResume`]); bit for bit, as the fields are written at 17 digits.

use super::case::write_case;
use super::restart::resume_case;
pub use super::restart::{OpenFoamResume, CHECKPOINT_SECTION, RESTART_DIR};
use super::shm::{Array, Segment, WaitError, LAYOUT_VERSION, SOLVER_READY};
use super::{log_tail, OpenFoamError, BUILD_HINT};
use crate::backends::peer::{IdleWatch, IDLE_TIMEOUT};
use crate::fluid::boundary::Boundary;
use crate::fluid::spec::FluidSpec;
use crate::fluid::{FluidCells, FluidError, FluidExchange, FluidSide, FluidStepReport};
use crate::grid::Grid;
use crate::vec3::Vec3;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Debian's OpenFOAM tree (its `etc`), the WM_PROJECT_DIR every OpenFOAM program needs
/// unless the environment already sets one.
pub const DEBIAN_OPENFOAM_DIR: &str = "/usr/share/openfoam";
/// Environment variable naming the folder with fluidizeFoam and shmEcho.
pub const BIN_ENV: &str = "FLUIDIZE_OPENFOAM_BIN";
/// Lines of the solver's log shown when it fails.
pub const LOG_TAIL_LINES: usize = 25;
/// Longest wait for the solver to start (read the mesh, map the segment), s.
pub const START_TIMEOUT: Duration = Duration::from_secs(120);
/// Longest wait for one step; a dead solver is noticed much sooner (liveness check).
pub const STEP_TIMEOUT: Duration = Duration::from_secs(600);
/// Longest wait for a clean stop before the solver is killed.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(10);

/// The folder holding the adapter's programs: `$FLUIDIZE_OPENFOAM_BIN`, else
/// adapters/openfoam/build/bin of this source tree (where build.sh puts them).
pub fn adapter_bin_dir() -> PathBuf {
    match std::env::var_os(BIN_ENV) {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("adapters/openfoam/build/bin"),
    }
}

/// The adapter's program `name`, or how to build it.
pub fn find_program(name: &str) -> Result<PathBuf, OpenFoamError> {
    let p = adapter_bin_dir().join(name);
    if p.is_file() {
        Ok(p)
    } else {
        Err(OpenFoamError::NotFound {
            what: format!("the adapter program `{name}`"),
            looked: p.display().to_string(),
            hint: BUILD_HINT,
        })
    }
}

/// A stock OpenFOAM utility (blockMesh, checkMesh) on PATH, or how to install it.
pub fn find_utility(name: &str) -> Result<PathBuf, OpenFoamError> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .ok_or_else(|| OpenFoamError::NotFound {
            what: format!("OpenFOAM's `{name}`"),
            looked: "PATH".into(),
            hint: BUILD_HINT,
        })
}

/// Sets the environment an OpenFOAM program of Debian's package needs.
pub fn openfoam_env(cmd: &mut Command) {
    if std::env::var_os("WM_PROJECT_DIR").is_none() {
        cmd.env("WM_PROJECT_DIR", DEBIAN_OPENFOAM_DIR);
    }
}

/// Runs an OpenFOAM utility in `case` with its output in `case/log.NAME`.
pub fn run_utility(name: &str, case: &Path, args: &[&str]) -> Result<(), OpenFoamError> {
    let program = find_utility(name)?;
    let case = &std::path::absolute(case).map_err(|e| OpenFoamError::io(case, e))?;
    let log = case.join(format!("log.{name}"));
    let out = std::fs::File::create(&log).map_err(|e| OpenFoamError::io(&log, e))?;
    let err = out.try_clone().map_err(|e| OpenFoamError::io(&log, e))?;
    let mut cmd = Command::new(&program);
    cmd.arg("-case").arg(case).args(args);
    cmd.stdout(out).stderr(err).stdin(Stdio::null());
    openfoam_env(&mut cmd);
    let status = cmd.status().map_err(|e| OpenFoamError::io(&program, e))?;
    if status.success() {
        Ok(())
    } else {
        Err(OpenFoamError::Command {
            command: format!("{name} -case {} {}", case.display(), args.join(" ")),
            dir: case.to_path_buf(),
            status: status.to_string(),
            log: log.clone(),
            tail: log_tail(&log, LOG_TAIL_LINES),
        })
    }
}

/// A solver process on the other side of a segment: started, stepped, stopped. Dropping it
/// stops the solver (killing it when it does not stop) and removes the segment.
pub struct SolverProcess {
    child: Option<Child>,
    pid: u32,
    segment: Segment,
    log: PathBuf,
    seq: u64,
    /// Simulated time of the last step asked for (for messages), s.
    time: f64,
}

impl SolverProcess {
    /// Starts `program args... -shm SEGMENT` in `dir` (stdout and stderr to `log`) and waits
    /// until it is ready (its counter at 1), checking the layout version it speaks.
    pub fn start(
        program: &Path,
        args: &[OsString],
        dir: &Path,
        log: &Path,
        segment: Segment,
    ) -> Result<SolverProcess, OpenFoamError> {
        // Absolute, as `PWD` is: the solver runs in `dir`.
        let dir = &std::path::absolute(dir).map_err(|e| OpenFoamError::io(dir, e))?;
        let out = std::fs::File::create(log).map_err(|e| OpenFoamError::io(log, e))?;
        let err = out.try_clone().map_err(|e| OpenFoamError::io(log, e))?;
        let mut cmd = Command::new(program);
        cmd.args(args)
            .arg("-shm")
            .arg(segment.path())
            .current_dir(dir)
            .env("PWD", dir)
            .stdout(out)
            .stderr(err)
            .stdin(Stdio::null());
        openfoam_env(&mut cmd);
        crate::backends::peer::child_safety(&mut cmd);
        let child = cmd.spawn().map_err(|e| OpenFoamError::io(program, e))?;
        let pid = child.id();
        let mut proc = SolverProcess {
            child: Some(child),
            pid,
            segment,
            log: log.to_path_buf(),
            seq: 1,
            time: 0.0,
        };
        proc.wait(1, START_TIMEOUT, "did not start")?;
        if proc.segment.solver_status() != SOLVER_READY
            || proc.segment.solver_version() != LAYOUT_VERSION
        {
            return Err(OpenFoamError::LayoutVersion {
                ours: LAYOUT_VERSION,
                theirs: proc.segment.solver_version(),
            });
        }
        Ok(proc)
    }

    pub fn segment(&self) -> &Segment {
        &self.segment
    }

    pub fn segment_mut(&mut self) -> &mut Segment {
        &mut self.segment
    }

    pub fn pid(&self) -> u32 {
        self.pid
    }

    pub fn log(&self) -> &Path {
        &self.log
    }

    /// One exchange: publishes what was written into the segment, waits for the answer.
    pub fn step(&mut self, time: f64) -> Result<(), OpenFoamError> {
        self.time = time;
        self.segment.check()?;
        self.segment.publish(self.seq);
        self.seq += 1;
        self.wait(self.seq, STEP_TIMEOUT, "failed")
    }

    fn failed(&mut self, what: String) -> OpenFoamError {
        // Give a dying process a moment to flush its log.
        std::thread::sleep(Duration::from_millis(50));
        OpenFoamError::SolverFailed {
            pid: self.pid,
            what,
            time: self.time,
            log: self.log.clone(),
            tail: log_tail(&self.log, LOG_TAIL_LINES),
        }
    }

    fn wait(&mut self, want: u64, timeout: Duration, doing: &str) -> Result<(), OpenFoamError> {
        let Some(child) = self.child.as_mut() else {
            return Err(self.failed(format!("{doing}: it was stopped before")));
        };
        // A solver that uses no CPU time while we wait is stopped or hung: say so after
        // IDLE_TIMEOUT, not after the whole `timeout` (a busy solver has all of it).
        let mut idle = IdleWatch::new(self.pid, IDLE_TIMEOUT);
        let result = self
            .segment
            .wait_solver(want, timeout, || match child.try_wait() {
                Ok(Some(status)) => Err(format!("exited ({status})")),
                Ok(None) => idle.check().map_err(|s| {
                    format!(
                        "stopped answering: no answer, and no CPU time used, for {s:.1} s (the process is stopped, e.g. by SIGSTOP, or hung)"
                    )
                }),
                Err(e) => Err(format!("cannot be waited for: {e}")),
            });
        match result {
            Ok(()) => Ok(()),
            Err(WaitError::SolverError(msg)) => Err(self.failed(format!("{doing}: {msg}"))),
            Err(WaitError::PeerGone(why)) => Err(self.failed(format!("{doing}: {why}"))),
            Err(WaitError::Timeout(t)) => {
                Err(self.failed(format!("{doing}: no answer within {} s", t.as_secs_f64())))
            }
        }
    }

    /// Asks the solver to write its fields at its present time (no step) and waits for it.
    pub fn write_fields(&mut self) -> Result<(), OpenFoamError> {
        self.segment.check()?;
        self.segment.request_write(self.seq);
        self.seq += 1;
        let done = self.wait(self.seq, STEP_TIMEOUT, "failed writing its fields");
        self.segment.set_running();
        done
    }

    /// Asks the solver to stop, waits for it to exit (killing it after [`STOP_TIMEOUT`]).
    pub fn stop(&mut self) -> Result<ExitStatus, OpenFoamError> {
        let Some(mut child) = self.child.take() else {
            return Err(self.failed("was already stopped".into()));
        };
        self.segment.request_shutdown(self.seq);
        let start = Instant::now();
        loop {
            match child.try_wait() {
                Ok(Some(status)) => return Ok(status),
                Ok(None) if start.elapsed() < STOP_TIMEOUT => {
                    std::thread::sleep(Duration::from_millis(5))
                }
                _ => {
                    let _ = child.kill();
                    let status = child.wait().map_err(|e| OpenFoamError::io(&self.log, e))?;
                    return Ok(status);
                }
            }
        }
    }
}

impl Drop for SolverProcess {
    fn drop(&mut self) {
        if self.child.is_some() {
            let _ = self.stop();
        }
    }
}

/// Where the OpenFOAM side runs.
#[derive(Debug, Clone)]
pub struct OpenFoamOptions {
    /// The case goes to `RUN_DIR/openfoam` (kept after the run).
    pub run_dir: PathBuf,
    /// Folder for the segment (default: /dev/shm, else the run directory).
    pub segment_dir: Option<PathBuf>,
    /// Start from a checkpoint's copy of the solver's fields ([`OpenFoamResume`]).
    pub resume: Option<OpenFoamResume>,
}

/// The OpenFOAM fluid side.
pub struct OpenFoamFluid {
    grid: Grid,
    boundaries: [[Boundary; 2]; 3],
    process: SolverProcess,
    case_dir: PathBuf,
    velocity: Vec<Vec3>,
    pressure: Vec<f64>,
    pressure_gradient: Vec<Vec3>,
    patch_flow: [f64; 6],
    time: f64,
    seconds: [f64; 2],
    /// What the last [`FluidSide::prepare_checkpoint`] copied (the checkpoint's section).
    saved: Option<serde_json::Value>,
}

const STAGES: [&str; 2] = ["fluid_openfoam", "fluid_exchange"];

/// The step report from the segment's solver statistics (fluidizeShm.H: pressure
/// iterations, residual, continuity error, Courant number, momentum sweeps).
pub(crate) fn solver_report(stats: &[f64]) -> FluidStepReport {
    FluidStepReport {
        momentum_sweeps: stats[4] as usize,
        pressure_iterations: stats[0] as usize,
        pressure_residual: stats[1],
        max_cfl: stats[3],
        continuity_error: stats[2],
        closed_domain_defect: 0.0,
    }
}

fn to_vec3(flat: &[f64]) -> Vec<Vec3> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

impl OpenFoamFluid {
    /// Writes the case for `steps` steps of `dt`, meshes it and starts the solver.
    pub fn start(
        config: &FluidSpec,
        dt: f64,
        steps: u64,
        opts: &OpenFoamOptions,
    ) -> Result<OpenFoamFluid, OpenFoamError> {
        let solver = find_program("fluidizeFoam")?;
        // Absolute: the solver runs in the case and gets it as `-case` too.
        let case_dir = opts.run_dir.join("openfoam");
        let case_dir =
            std::path::absolute(&case_dir).map_err(|e| OpenFoamError::io(&case_dir, e))?;
        std::fs::create_dir_all(&case_dir).map_err(|e| OpenFoamError::io(&case_dir, e))?;
        write_case(config, dt, steps, &case_dir)?;
        run_utility("blockMesh", &case_dir, &[])?;
        if let Some(r) = &opts.resume {
            resume_case(&case_dir, r)?;
        }
        let grid = config.grid.clone();
        let segment = match &opts.segment_dir {
            Some(d) => Segment::create(d, grid.len(), 0)?,
            // /dev/shm when it takes the file, else the run directory.
            None => Segment::create(&super::shm::default_dir(&opts.run_dir), grid.len(), 0)
                .or_else(|_| Segment::create(&opts.run_dir, grid.len(), 0))?,
        };
        let args: Vec<OsString> = vec!["-case".into(), case_dir.clone().into_os_string()];
        let log = case_dir.join("log.fluidizeFoam");
        let process = SolverProcess::start(&solver, &args, &case_dir, &log, segment)?;
        // The mesh must be the grid, cell by cell.
        let centres = process.segment().f64s(Array::CellCentres);
        let tol = 1e-9
            * (0..3)
                .map(|a| grid.max[a] - grid.min[a])
                .fold(0.0, f64::max);
        for c in 0..grid.len() {
            let want = grid.centre(grid.ijk(c));
            let got = &centres[3 * c..3 * c + 3];
            if (0..3).any(|a| (want[a] - got[a]).abs() > tol) {
                return Err(OpenFoamError::MeshMismatch(format!(
                    "cell {c}: OpenFOAM's centre ({:.6e}, {:.6e}, {:.6e}) m, the grid's ({:.6e}, {:.6e}, {:.6e}) m",
                    got[0], got[1], got[2], want[0], want[1], want[2]
                )));
            }
        }
        let n = grid.len();
        let mut fluid = OpenFoamFluid {
            grid,
            boundaries: config.boundaries.clone(),
            process,
            case_dir,
            velocity: vec![config.initial_velocity; n],
            pressure: vec![0.0; n],
            pressure_gradient: vec![[0.0; 3]; n],
            patch_flow: [0.0; 6],
            time: 0.0,
            seconds: [0.0; 2],
            saved: None,
        };
        // Until the first step the cells hold the initial state.
        fluid.process.segment_mut().set_points_used(0)?;
        Ok(fluid)
    }

    /// The case folder (mesh, logs, fields written at the end).
    pub fn case_dir(&self) -> &Path {
        &self.case_dir
    }

    /// The solver's process id.
    pub fn pid(&self) -> u32 {
        self.process.pid()
    }

    /// Stops the solver cleanly (it writes its last fields into the case).
    pub fn stop(mut self) -> Result<ExitStatus, OpenFoamError> {
        self.process.stop()
    }

    /// Has the solver write its fields at the present time and keeps a copy of them in
    /// `out` ([`super::restart::copy_fields`]) for the checkpoint's section.
    fn copy_fields(&mut self, out: &Path) -> Result<(), OpenFoamError> {
        self.process.write_fields()?;
        self.saved = Some(super::restart::copy_fields(&self.case_dir, self.time, out)?);
        Ok(())
    }

    fn exchange_error(&self, e: OpenFoamError) -> FluidError {
        FluidError::External {
            side: "openfoam",
            message: e.to_string(),
        }
    }
}

impl FluidSide for OpenFoamFluid {
    fn cells(&self) -> FluidCells<'_> {
        FluidCells::Grid(&self.grid)
    }

    fn advance(
        &mut self,
        dt: f64,
        exchange: &FluidExchange,
    ) -> Result<FluidStepReport, FluidError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(FluidError::InvalidTimeStep { dt });
        }
        let n = self.grid.len();
        for (field, len) in [
            ("void_fraction", exchange.void_fraction.len()),
            ("void_fraction_old", exchange.void_fraction_old.len()),
            ("ksl", exchange.ksl.len()),
            ("particle_velocity", exchange.particle_velocity.len()),
            ("explicit_source", exchange.explicit_source.len()),
        ] {
            if len != n {
                return Err(FluidError::ExchangeLength {
                    field,
                    len,
                    expected: n,
                });
            }
        }
        let t0 = Instant::now();
        let t_new = self.time + dt;
        {
            // A corrupt header: an error, nothing written through it.
            self.process
                .segment()
                .check()
                .map_err(|e| self.exchange_error(e))?;
            let seg = self.process.segment_mut();
            seg.f64s_mut(Array::VoidFraction)
                .copy_from_slice(exchange.void_fraction);
            seg.f64s_mut(Array::VoidFractionOld)
                .copy_from_slice(exchange.void_fraction_old);
            seg.f64s_mut(Array::Ksl).copy_from_slice(exchange.ksl);
            let us = seg.f64s_mut(Array::ParticleVelocity);
            for (dst, v) in us.chunks_exact_mut(3).zip(exchange.particle_velocity) {
                dst.copy_from_slice(v);
            }
            let src = seg.f64s_mut(Array::ExplicitSource);
            for (dst, v) in src.chunks_exact_mut(3).zip(exchange.explicit_source) {
                dst.copy_from_slice(v);
            }
            let inlet = seg.f64s_mut(Array::InletVelocity);
            for f in 0..6 {
                let v = self.boundaries[f / 2][f % 2].velocity(t_new);
                inlet[3 * f..3 * f + 3].copy_from_slice(&v);
            }
            seg.set_time(t_new, dt);
        }
        let t1 = Instant::now();
        let stepped = self.process.step(t_new);
        let t2 = Instant::now();
        stepped.map_err(|e| self.exchange_error(e))?;
        let seg = self.process.segment();
        self.velocity = to_vec3(seg.f64s(Array::Velocity));
        self.pressure.copy_from_slice(seg.f64s(Array::Pressure));
        self.pressure_gradient = to_vec3(seg.f64s(Array::PressureGradient));
        self.patch_flow.copy_from_slice(seg.f64s(Array::PatchFlow));
        let report = solver_report(seg.f64s(Array::SolverStats));
        self.time = t_new;
        let t3 = Instant::now();
        self.seconds[0] += (t2 - t1).as_secs_f64();
        self.seconds[1] += (t1 - t0).as_secs_f64() + (t3 - t2).as_secs_f64();
        if let Some((c, _)) = self
            .velocity
            .iter()
            .enumerate()
            .find(|(_, u)| !u.iter().all(|x| x.is_finite()))
        {
            return Err(FluidError::NonFinite {
                quantity: "velocity (OpenFOAM)",
                cell: crate::fluid::CellLocation::of(&self.grid, c),
                time: self.time,
                dt,
                cfl: report.max_cfl,
            });
        }
        Ok(report)
    }

    fn velocity(&self) -> &[Vec3] {
        &self.velocity
    }

    fn pressure(&self) -> &[f64] {
        &self.pressure
    }

    fn pressure_gradient(&self) -> &[Vec3] {
        &self.pressure_gradient
    }

    fn solid(&self) -> &[bool] {
        &[]
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn timing(&self) -> Vec<(&'static str, f64)> {
        STAGES.iter().copied().zip(self.seconds).collect()
    }

    fn boundary_flow_rate(&self, axis: usize, side: usize) -> f64 {
        self.patch_flow[2 * axis + side]
    }

    fn prepare_checkpoint(&mut self, out: &Path) -> Result<(), FluidError> {
        self.copy_fields(out).map_err(|e| self.exchange_error(e))
    }

    /// The fields fluidize holds (the solver's last answer) and the section naming the
    /// copy of the solver's own fields ([`FluidSide::prepare_checkpoint`]).
    fn save(&self, cp: &mut crate::output::checkpoint::Checkpoint) -> bool {
        let Some(saved) = &self.saved else {
            return false;
        };
        cp.put_json(CHECKPOINT_SECTION, saved);
        cp.put_vec3("openfoam.velocity", &self.velocity);
        cp.put_f64("openfoam.pressure", &self.pressure);
        cp.put_vec3("openfoam.pressure_gradient", &self.pressure_gradient);
        cp.put_f64("openfoam.patch_flow", &self.patch_flow);
        cp.put_f64("openfoam.time", &[self.time]);
        true
    }

    fn restore(&mut self, cp: &crate::output::checkpoint::Checkpoint) -> Result<(), FluidError> {
        let n = self.grid.len();
        let bad = |what: String| FluidError::External {
            side: "openfoam",
            message: format!("checkpoint: {what}"),
        };
        let vec3 = |name: &str| -> Result<Vec<Vec3>, FluidError> {
            let v = cp.get_vec3(name).map_err(|e| bad(e.to_string()))?;
            if v.len() != n {
                return Err(bad(format!("{name} has {} cells, the grid {n}", v.len())));
            }
            Ok(v)
        };
        self.velocity = vec3("openfoam.velocity")?;
        self.pressure_gradient = vec3("openfoam.pressure_gradient")?;
        let p = cp
            .get_f64("openfoam.pressure")
            .map_err(|e| bad(e.to_string()))?;
        let flow = cp
            .get_f64("openfoam.patch_flow")
            .map_err(|e| bad(e.to_string()))?;
        let time = cp
            .get_f64("openfoam.time")
            .map_err(|e| bad(e.to_string()))?;
        if p.len() != n || flow.len() != 6 || time.len() != 1 {
            return Err(bad(
                "openfoam.pressure, patch_flow or time has the wrong length".into(),
            ));
        }
        self.pressure.copy_from_slice(p);
        self.patch_flow.copy_from_slice(flow);
        self.time = time[0];
        Ok(())
    }
}
