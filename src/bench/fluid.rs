//! The fluid benchmark of `fluidize bench --fluid-case CASE`: the same coupled scene run
//! with the native fluid and with OpenFOAM (same mesh, same particles and coupling, each
//! solver at the tolerance fluidize sets for it), timed per fluid step; and the exchange
//! overhead per coupling step: the copies into and out of the segment (the OpenFOAM run's
//! `fluid_exchange` stage) plus the handshake (timed by the OpenFOAM side,
//! [`crate::backends::openfoam::bench`]), against the wall time of one coupled step.
//! Writes `bench_fluid.json`, with the pressure iterations per fluid step of each side
//! (the `pressure_iterations` column of the runs' `timeseries.csv`, sampled every step).

use crate::backends::openfoam::bench::handshake_seconds;
use crate::bench::error::BenchError;
use crate::case;
use crate::engine::{self, FluidBackend, RunOptions};
use serde::Serialize;
use std::path::Path;

/// Fluid steps each side runs.
pub const FLUID_BENCH_STEPS: u64 = 50;

/// File name of the report in the output directory.
pub const FLUID_BENCH_FILE: &str = "bench_fluid.json";

/// One fluid side's timing.
#[derive(Debug, Clone, Serialize)]
pub struct FluidBenchRow {
    pub side: String,
    /// The run's threads (`dem.threads`): the native fluid's (OpenFOAM's solver is serial).
    pub threads: usize,
    pub cells: usize,
    pub steps: u64,
    /// Seconds in the fluid side per step (the solver's stages).
    pub fluid_step_s: f64,
    /// Seconds per coupled step (the sum of the loop's stages: DEM, coupling models, fluid;
    /// start-up excluded).
    pub coupled_step_s: f64,
    pub cell_steps_per_s: f64,
    /// Pressure iterations per fluid step (all correctors), mean over the steps.
    pub pressure_iterations_per_step: f64,
    /// The native side's pressure preconditioner (`mic` or `multigrid`); empty for OpenFOAM.
    pub pressure_preconditioner: String,
}

/// The fluid benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct FluidBenchReport {
    pub case: String,
    pub rows: Vec<FluidBenchRow>,
    /// OpenFOAM's fluid step over the native one on the first thread count (NaN without
    /// OpenFOAM).
    pub openfoam_over_native: f64,
    /// The native fluid step on the first thread count over that on each other count,
    /// `native_T_threads`: the speed-up of the threads.
    pub threads_speedup: std::collections::BTreeMap<String, f64>,
    /// Seconds per coupling step copying the fields into and out of the segment.
    pub exchange_copy_s: f64,
    /// Seconds per handshake (publish, the peer's answer), from shmEcho round trips.
    pub handshake_s: f64,
    /// (copy + handshake) / coupled step of the OpenFOAM run.
    pub exchange_fraction: f64,
}

/// The mean of the `pressure_iterations` column of `dir`'s time series over its rows after
/// time 0 (NaN without one).
fn mean_pressure_iterations(dir: &Path) -> f64 {
    let Ok(text) = std::fs::read_to_string(dir.join(engine::TIME_SERIES_FILE)) else {
        return f64::NAN;
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(t), Some(it)) = (col("time"), col("pressure_iterations")) else {
        return f64::NAN;
    };
    let (mut sum, mut n) = (0.0, 0.0);
    for line in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        if v.get(t).is_some_and(|t| *t > 0.0) {
            sum += v.get(it).copied().unwrap_or(f64::NAN);
            n += 1.0;
        }
    }
    sum / n
}

/// Runs the benchmark of the fluid sides on `case` (with `set` applied) into `out`: the
/// native fluid on each of `threads` (`dem.threads`, the run's one count), then OpenFOAM
/// (unless `openfoam` is false) on the first.
pub fn run(
    case: &Path,
    set: &[String],
    threads: &[usize],
    openfoam: bool,
    out: &Path,
) -> Result<FluidBenchReport, BenchError> {
    let (_, plan0) = case::load(case, set)?;
    let Some(f) = &plan0.fluid else {
        return Err(BenchError::NoFluid {
            case: case.to_path_buf(),
        });
    };
    if let Some(of) = &f.openfoam_case {
        return Err(BenchError::OwnMesh {
            case: case.to_path_buf(),
            openfoam_case: of.clone(),
        });
    }
    let mut set = set.to_vec();
    set.push(format!(
        "scene.duration={:e}",
        f.dt * FLUID_BENCH_STEPS as f64
    ));
    // A time-series row every step, for the pressure iterations.
    set.push(format!("output.interval={:e}", f.dt));
    set.push("output.csv=true".into());
    set.push("output.vtk=false".into());
    let threads = if threads.is_empty() {
        &[1][..]
    } else {
        threads
    };
    let mut runs: Vec<(FluidBackend, usize)> =
        threads.iter().map(|t| (FluidBackend::Native, *t)).collect();
    if openfoam {
        runs.push((FluidBackend::OpenFoam, threads[0]));
    }
    let mut rows = Vec::new();
    let mut copy_per_step = 0.0;
    let mut cells = 0;
    let mut name = String::new();
    for (side, t) in runs {
        let mut set = set.clone();
        set.push(format!("dem.threads={t}"));
        let (_, plan) = case::load(case, &set)?;
        cells = plan.fluid.as_ref().expect("a fluid").config.grid.len();
        name.clone_from(&plan.name);
        eprintln!(
            "fluid {} ({t} threads): {} cells, {} steps ...",
            side.name(),
            cells,
            FLUID_BENCH_STEPS
        );
        let opts = RunOptions {
            out_dir: out.join(format!("fluid_{}_{t}", side.name())),
            quiet: true,
            fluid: side,
            ..Default::default()
        };
        let s = engine::run(&plan, &opts)?;
        let steps = s.steps.fluid.max(1);
        let fluid_s: f64 = s
            .timing_s
            .iter()
            .filter(|(k, _)| {
                k.starts_with("fluid_")
                    && k.as_str() != "fluid_forces"
                    && k.as_str() != "fluid_forces_model"
            })
            .map(|(_, v)| v)
            .sum();
        if side == FluidBackend::OpenFoam {
            copy_per_step = s.timing_s.get("fluid_exchange").copied().unwrap_or(0.0) / steps as f64;
        }
        rows.push(FluidBenchRow {
            side: side.name().into(),
            threads: t,
            cells,
            steps,
            fluid_step_s: fluid_s / steps as f64,
            // The loop's stages, so that the start-up (blockMesh, the solver's start) is out.
            coupled_step_s: s.timing_s.values().sum::<f64>() / steps as f64,
            cell_steps_per_s: cells as f64 * steps as f64 / fluid_s,
            pressure_iterations_per_step: mean_pressure_iterations(&opts.out_dir),
            pressure_preconditioner: match side {
                FluidBackend::Native => {
                    crate::fluid::native::pressure_preconditioner(cells).to_string()
                }
                _ => String::new(),
            },
        });
    }
    let native = &rows[0];
    let threads_speedup = rows[1..]
        .iter()
        .filter(|r| r.side == FluidBackend::Native.name())
        .map(|r| {
            (
                format!("native_{}_threads", r.threads),
                native.fluid_step_s / r.fluid_step_s,
            )
        })
        .collect();
    let (of_over_native, handshake, fraction) = match rows.last().filter(|_| openfoam) {
        Some(of) => {
            let handshake = handshake_seconds(cells, out)?;
            (
                of.fluid_step_s / native.fluid_step_s,
                handshake,
                (copy_per_step + handshake) / of.coupled_step_s,
            )
        }
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    let report = FluidBenchReport {
        case: name,
        openfoam_over_native: of_over_native,
        threads_speedup,
        exchange_copy_s: copy_per_step,
        handshake_s: handshake,
        exchange_fraction: fraction,
        rows,
    };
    std::fs::create_dir_all(out).map_err(BenchError::write(out))?;
    let json = serde_json::to_string_pretty(&report).expect("plain data serialises");
    let path = out.join(FLUID_BENCH_FILE);
    std::fs::write(&path, json).map_err(BenchError::write(&path))?;
    eprintln!("wrote {}", path.display());
    Ok(report)
}
