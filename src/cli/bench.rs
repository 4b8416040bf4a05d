//! `fluidize bench [CASE]`: the DEM benchmark and, with `--fluid-case`, the fluid one;
//! their tables on stdout.

use crate::bench::{dem, dem_sweep, fluid, BenchReport, FluidBenchReport};
use crate::cli::error::CliError;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The benchmark scene.
    #[arg(default_value = "cases/bench_pour.toml")]
    case: PathBuf,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Thread counts of the native runs.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Whether to run LIGGGHTS: auto (when installed), yes (fail without it), no.
    #[arg(long, default_value = "auto")]
    liggghts: String,
    /// Output directory (default out/bench).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also benchmark the fluid sides on this coupled scene: native against OpenFOAM,
    /// time per fluid step, and the exchange overhead per coupling step.
    #[arg(long)]
    fluid_case: Option<PathBuf>,
    /// Overrides for the fluid scene (as --set).
    #[arg(long = "fluid-set", value_name = "KEY=VALUE")]
    fluid_set: Vec<String>,
    /// Skip the DEM benchmark (with --fluid-case: the fluid sides only).
    #[arg(long)]
    no_dem: bool,
    /// Skip the OpenFOAM fluid run of --fluid-case (the native rows only, e.g. at 1e6 cells).
    #[arg(long)]
    no_openfoam: bool,
    /// With --fluid-case: the cost curve, the case's grid scaled to about 1e3, 1e4, 1e5 and
    /// 1e6 cells (bench_fluid_sweep.json and a log-log bench_fluid_sweep.svg).
    #[arg(long, requires = "fluid_case")]
    cells_sweep: bool,
    /// The DEM's cost curve: the case's particles scaled to about 1e3, 1e4, 1e5 and 2e5 (the
    /// box stretched with them), native at the first --threads count beside LIGGGHTS
    /// (bench_dem_sweep.json and a log-log bench_dem_sweep.svg).
    #[arg(long, conflicts_with = "no_dem")]
    particles_sweep: bool,
    /// With --particles-sweep: DEM steps each size runs.
    #[arg(long, default_value_t = dem_sweep::SWEEP_STEPS, requires = "particles_sweep")]
    sweep_steps: u64,
    /// With --cells-sweep: OpenFOAM runs the grids up to this many cells.
    #[arg(long, default_value_t = fluid::SWEEP_OPENFOAM_MAX_CELLS, requires = "cells_sweep")]
    sweep_openfoam_max_cells: usize,
}

/// Runs the benchmarks asked for, the DEM one first, and prints each table.
pub fn bench(args: BenchArgs) -> Result<(), CliError> {
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join("bench"));
    crate::cli::out_dir::prepare("--out", &out)?;
    if args.particles_sweep {
        let report = dem_sweep::sweep(
            &args.case,
            &args.set,
            &args.threads,
            &args.liggghts,
            args.sweep_steps,
            &out,
        )
        .map_err(|source| CliError::Bench {
            case: args.case.clone(),
            source: Box::new(source),
        })?;
        print_dem_sweep_report(&report);
    } else if !args.no_dem {
        let report = dem::run(&args.case, &args.set, &args.threads, &args.liggghts, &out).map_err(
            |source| CliError::Bench {
                case: args.case.clone(),
                source: Box::new(source),
            },
        )?;
        print_dem_report(&report);
    }
    if let (Some(case), true) = (&args.fluid_case, args.cells_sweep) {
        let openfoam_max = if args.no_openfoam {
            0
        } else {
            args.sweep_openfoam_max_cells
        };
        let report = fluid::sweep(case, &args.fluid_set, &args.threads, openfoam_max, &out)
            .map_err(|source| CliError::FluidBench {
                case: case.clone(),
                source: Box::new(source),
            })?;
        print_sweep_report(&report);
        return Ok(());
    }
    if let Some(case) = args.fluid_case {
        let report = fluid::run(
            &case,
            &args.fluid_set,
            &args.threads,
            !args.no_openfoam,
            &out,
        )
        .map_err(|source| CliError::FluidBench {
            case,
            source: Box::new(source),
        })?;
        print_fluid_report(&report);
    }
    Ok(())
}

/// The DEM benchmark's table: throughput per side, where the time goes, the ratios and the
/// exchange rows.
fn print_dem_report(r: &BenchReport) {
    println!("benchmark `{}`", r.case);
    println!(
        "{:<10} {:>7} {:>10} {:>8} {:>12} {:>16} {:>14}",
        "side",
        "threads",
        "particles",
        "steps",
        "loop time s",
        "particle-steps/s",
        "bytes/particle"
    );
    for row in &r.rows {
        println!(
            "{:<10} {:>7} {:>10} {:>8} {:>12.2} {:>16.4e} {:>14}",
            row.side,
            row.threads,
            row.particles,
            row.steps,
            row.loop_time_s,
            row.particle_steps_per_s,
            row.memory_bytes_per_particle
                .map_or("-".to_string(), |b| format!("{b:.0}"))
        );
    }
    for row in &r.rows {
        let total: f64 = row.breakdown_s.values().sum();
        let parts: Vec<String> = row
            .breakdown_s
            .iter()
            .map(|(k, v)| format!("{k} {:.0}%", 100.0 * v / total))
            .collect();
        println!(
            "  {} ({} threads): {}",
            row.side,
            row.threads,
            parts.join(", ")
        );
    }
    for (k, v) in &r.ratio_to_liggghts {
        println!("{k} / liggghts = {v:.2}");
    }
    if r.ratio_to_liggghts.is_empty() {
        println!("LIGGGHTS: {}", r.liggghts);
    }
    if !r.exchange.is_empty() {
        println!("coupling exchange (particles out, fluid forces in; DEM work excluded):");
        println!(
            "{:<16} {:>10} {:>10} {:>9} {:>14} {:>20} {:>10} {:>7}",
            "side",
            "particles",
            "exchanges",
            "interval",
            "ms/exchange",
            "ms/exchange/1000 p",
            "ours ms",
            "stalls"
        );
        for e in &r.exchange {
            println!(
                "{:<16} {:>10} {:>10} {:>9} {:>14.3} {:>20.4} {:>10.3} {:>7}",
                e.side,
                e.particles,
                e.exchanges,
                e.interval,
                e.ms_per_exchange,
                e.ms_per_exchange_per_1000,
                e.ours_ms_per_exchange,
                e.stalls
            );
        }
    }
}

/// The DEM sweep's table: one row per side and size, with memory and the ratio.
fn print_dem_sweep_report(r: &dem_sweep::DemSweepReport) {
    println!("DEM cost curve `{}` ({} steps each)", r.case, r.steps);
    println!(
        "{:<10} {:>7} {:>10} {:>16} {:>14} {:>12}",
        "side", "threads", "particles", "particle-steps/s", "bytes/particle", "native/ligg."
    );
    for size in &r.sizes {
        for row in &size.report.rows {
            let memory = row
                .memory_bytes_per_particle
                .map_or("-".to_string(), |b| format!("{b:.0}"));
            let ratio = match row.side.as_str() {
                "native" => format!("{:.2}", size.ratio_to_liggghts),
                _ => String::new(),
            };
            println!(
                "{:<10} {:>7} {:>10} {:>16.4e} {:>14} {:>12}",
                row.side, row.threads, row.particles, row.particle_steps_per_s, memory, ratio
            );
        }
    }
}

/// The sweep's table: one row per side and grid.
fn print_sweep_report(r: &crate::bench::fluid::FluidSweepReport) {
    println!("fluid cost curve `{}`", r.case);
    println!(
        "{:<10} {:>8} {:>14} {:>14} {:>18} {:>11}",
        "fluid", "cells", "fluid step s", "cell-steps/s", "pressure it./step", "bytes/cell"
    );
    for row in &r.rows {
        println!(
            "{:<10} {:>8} {:>14.4e} {:>14.4e} {:>18.1} {:>11}",
            row.side,
            row.cells,
            row.fluid_step_s,
            row.cell_steps_per_s,
            row.pressure_iterations_per_step,
            row.memory_bytes_per_cell
                .map_or("-".to_string(), |b| format!("{b:.0}"))
        );
    }
    for (n, why) in &r.failures {
        println!("{n} cells: failed: {why}");
    }
}

/// The fluid benchmark's table: time per fluid step on each side, and the exchange overhead.
fn print_fluid_report(r: &FluidBenchReport) {
    println!("fluid benchmark `{}`", r.case);
    println!(
        "{:<10} {:>7} {:>8} {:>6} {:>14} {:>16} {:>14}",
        "fluid", "threads", "cells", "steps", "fluid step s", "coupled step s", "cell-steps/s"
    );
    for row in &r.rows {
        println!(
            "{:<10} {:>7} {:>8} {:>6} {:>14.4e} {:>16.4e} {:>14.4e}",
            row.side,
            row.threads,
            row.cells,
            row.steps,
            row.fluid_step_s,
            row.coupled_step_s,
            row.cell_steps_per_s
        );
    }
    for (k, v) in &r.threads_speedup {
        println!("native fluid step, first thread count / {k} = {v:.2}");
    }
    if r.openfoam_over_native.is_nan() {
        return;
    }
    println!(
        "openfoam / native fluid step = {:.2}",
        r.openfoam_over_native
    );
    println!(
        "exchange per coupling step: copies {:.3e} s + handshake {:.3e} s = {:.3} % of a coupled step (goal <= 1 %)",
        r.exchange_copy_s,
        r.handshake_s,
        100.0 * r.exchange_fraction
    );
}
