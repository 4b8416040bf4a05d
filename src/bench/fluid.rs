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
use crate::bench::memory::PeakMemory;
use crate::bench::sweep_output::{write_sweep, SweepPlot};
use crate::case;
use crate::engine::{self, FluidBackend, RunOptions};
use crate::output::plot::line::Series;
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
    /// Native: the growth of the process's peak resident set over the run per cell, bytes
    /// (the scene's particles included; [`crate::bench::memory`]). None for OpenFOAM (its
    /// own process) and where it could not be read.
    pub memory_bytes_per_cell: Option<f64>,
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

/// The plan of the fluid benchmark's scene, refused without a fluid or on an OpenFOAM
/// case's own mesh (the benchmark compares the two sides on fluidize's grid).
fn fluid_case_plan(case: &Path, set: &[String]) -> Result<crate::plan::Plan, BenchError> {
    let (_, plan) = case::load(case, set)?;
    let Some(f) = &plan.fluid else {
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
    Ok(plan)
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
    let plan0 = fluid_case_plan(case, set)?;
    let f = plan0.fluid.as_ref().expect("checked");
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
        let watch = PeakMemory::start().filter(|_| side == FluidBackend::Native);
        let s = engine::run(&plan, &opts)?;
        let grown = watch.and_then(|w| w.growth());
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
            memory_bytes_per_cell: grown.map(|b| b as f64 / cells as f64),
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

/// The cell counts `--cells-sweep` aims at (the case's grid scaled, same shape).
pub const SWEEP_CELLS: [f64; 4] = [1e3, 1e4, 1e5, 1e6];
/// Largest grid OpenFOAM runs in the sweep unless told otherwise (its serial solver takes
/// minutes per 50 steps above it on a small machine).
pub const SWEEP_OPENFOAM_MAX_CELLS: usize = 200_000;
/// File names of the sweep's report and plot in the output directory.
pub const SWEEP_FILE: &str = "bench_fluid_sweep.json";
pub const SWEEP_PLOT: &str = "bench_fluid_sweep.svg";

/// The cost curve of the fluid sides: one benchmark per grid.
#[derive(Debug, Clone, Serialize)]
pub struct FluidSweepReport {
    pub case: String,
    /// Every size's rows (native first, then OpenFOAM where it ran).
    pub rows: Vec<FluidBenchRow>,
    /// OpenFOAM ran on the grids up to this many cells.
    pub openfoam_max_cells: usize,
    /// The grids whose benchmark failed (cells, why); the sweep goes on without them.
    pub failures: Vec<(usize, String)>,
}

/// The grid `cells` scaled to about `target` cells in the same shape: every axis times
/// (target / cells)^(1/3), rounded, at least 1.
pub fn scaled_cells(cells: [usize; 3], target: f64) -> [usize; 3] {
    let n = (cells[0] * cells[1] * cells[2]) as f64;
    let f = (target / n).cbrt();
    cells.map(|c| ((c as f64 * f).round() as usize).max(1))
}

/// Runs [`run`] on the case's grid scaled to each of [`SWEEP_CELLS`] (the first thread
/// count; OpenFOAM too on grids up to `openfoam_max_cells`, none when 0), into
/// `out/sweep_CELLS`, and writes [`SWEEP_FILE`] and the log-log [`SWEEP_PLOT`] of
/// cell-steps/s against cells into `out`. A grid that fails (a coupled bed can blow up on
/// cells far below its beads' size) is reported and left out; an error only when all do.
pub fn sweep(
    case: &Path,
    set: &[String],
    threads: &[usize],
    openfoam_max_cells: usize,
    out: &Path,
) -> Result<FluidSweepReport, BenchError> {
    let plan0 = fluid_case_plan(case, set)?;
    let base = plan0.fluid.as_ref().expect("checked").config.grid.cells;
    let threads = &threads[..threads.len().min(1)];
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for target in SWEEP_CELLS {
        let c = scaled_cells(base, target);
        let n = c[0] * c[1] * c[2];
        let mut s = set.to_vec();
        s.push(format!("fluid.cells=[{},{},{}]", c[0], c[1], c[2]));
        let with_openfoam = n <= openfoam_max_cells;
        match run(
            case,
            &s,
            threads,
            with_openfoam,
            &out.join(format!("sweep_{n}")),
        ) {
            Ok(r) => rows.extend(r.rows),
            Err(e) => {
                eprintln!("warning: the sweep's grid of {n} cells failed, going on: {e}");
                failures.push((n, e.to_string()));
            }
        }
    }
    if rows.is_empty() {
        if let Some((n, why)) = failures.first() {
            return Err(BenchError::Write {
                path: out.to_path_buf(),
                reason: format!("every grid of the sweep failed; the first ({n} cells): {why}"),
            });
        }
    }
    let report = FluidSweepReport {
        case: plan0.name.clone(),
        rows,
        openfoam_max_cells,
        failures,
    };
    write_sweep_report(&report, out)?;
    Ok(report)
}

/// Writes the sweep's [`SWEEP_FILE`] and its log-log [`SWEEP_PLOT`] of cell-steps per second
/// of the fluid step against cells, one line per side, into `out`.
fn write_sweep_report(report: &FluidSweepReport, out: &Path) -> Result<(), BenchError> {
    let series = ["native", "openfoam"]
        .iter()
        .map(|side| Series {
            name: side.to_string(),
            points: report
                .rows
                .iter()
                .filter(|r| r.side == *side)
                .map(|r| (r.cells as f64, r.cell_steps_per_s))
                .collect(),
        })
        .collect();
    let title = format!(
        "{}: fluid step throughput against grid size ({FLUID_BENCH_STEPS} coupled steps each)",
        report.case
    );
    write_sweep(
        out,
        SWEEP_FILE,
        report,
        SWEEP_PLOT,
        SweepPlot {
            title,
            x_label: "cells",
            y_label: "fluid cell-steps per second (1/s)",
            series,
        },
    )?;
    Ok(())
}

#[cfg(test)]
mod sweep_tests {
    use super::*;

    #[test]
    fn grids_scale_in_shape_to_about_the_target() {
        assert_eq!(scaled_cells([5, 5, 30], 750.0), [5, 5, 30]);
        assert_eq!(scaled_cells([5, 5, 30], 1e3), [6, 6, 33]);
        assert_eq!(scaled_cells([5, 5, 30], 1e6), [55, 55, 330]);
        // An axis never drops below one cell.
        assert_eq!(scaled_cells([1, 5, 30], 10.0), [1, 2, 12]);
    }

    #[test]
    fn the_plot_draws_one_line_per_side() {
        let row = |side: &str, cells: usize, rate: f64| FluidBenchRow {
            side: side.into(),
            threads: 1,
            cells,
            steps: 50,
            fluid_step_s: 1.0,
            coupled_step_s: 1.0,
            cell_steps_per_s: rate,
            pressure_iterations_per_step: 8.0,
            pressure_preconditioner: String::new(),
            memory_bytes_per_cell: None,
        };
        let report = FluidSweepReport {
            case: "bed".into(),
            rows: vec![
                row("native", 1000, 5e5),
                row("openfoam", 1000, 2e5),
                row("native", 100_000, 4e5),
            ],
            openfoam_max_cells: 1000,
            failures: vec![],
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(SWEEP_PLOT);
        write_sweep_report(&report, dir.path()).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert_eq!(svg.matches("<polyline").count(), 2, "{svg}");
        for text in ["native", "openfoam", "cells", "cell-steps per second (1/s)"] {
            assert!(svg.contains(text), "{text}");
        }
    }
}
