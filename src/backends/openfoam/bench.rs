//! The fluid half of `fluidize bench --fluid-case CASE`: the same coupled scene run with the
//! native fluid and with OpenFOAM (same mesh, same particles and coupling, each solver at the
//! tolerance fluidize sets for it), timed per fluid step; and the exchange overhead per
//! coupling step: the copies into and out of the segment (the OpenFOAM run's
//! `fluid_exchange` stage) plus the handshake, timed as round trips through `shmEcho` on a
//! segment of the same size, against the wall time of one coupled step.

use super::fluid::{find_program, SolverProcess};
use super::shm::{Array, Segment};
use crate::engine::{self, FluidBackend, RunOptions};
use crate::plan::Plan;
use crate::scene;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Fluid steps each side runs.
pub const FLUID_BENCH_STEPS: u64 = 50;
/// Round trips through shmEcho for the handshake time.
pub const ROUND_TRIPS: u64 = 2000;

/// One fluid side's timing.
#[derive(Debug, Clone, Serialize)]
pub struct FluidBenchRow {
    pub side: String,
    pub cells: usize,
    pub steps: u64,
    /// Seconds in the fluid side per step (the solver's stages).
    pub fluid_step_s: f64,
    /// Seconds per coupled step (the sum of the loop's stages: DEM, coupling models, fluid;
    /// start-up excluded).
    pub coupled_step_s: f64,
    pub cell_steps_per_s: f64,
}

/// The fluid benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct FluidBenchReport {
    pub case: String,
    pub rows: Vec<FluidBenchRow>,
    /// OpenFOAM's fluid step over the native one.
    pub openfoam_over_native: f64,
    /// Seconds per coupling step copying the fields into and out of the segment.
    pub exchange_copy_s: f64,
    /// Seconds per handshake (publish, the peer's answer), from shmEcho round trips.
    pub handshake_s: f64,
    /// (copy + handshake) / coupled step of the OpenFOAM run.
    pub exchange_fraction: f64,
}

/// Runs the benchmark of the fluid sides on `case` (with `set` applied) into `out`.
pub fn run(case: &Path, set: &[String], out: &Path) -> Result<FluidBenchReport, String> {
    let scene0 = scene::load(case, set).map_err(|e| e.to_string())?;
    let plan0 = Plan::new(&scene0).map_err(|e| e.to_string())?;
    let Some(f) = &plan0.fluid else {
        return Err(format!("{}: the scene has no [fluid]", case.display()));
    };
    if let Some(of) = &f.openfoam_case {
        return Err(format!(
            "{}: fluid.openfoam_case = {}: the fluid benchmark compares the native fluid with OpenFOAM on the scene's grid, and this scene's fluid is an OpenFOAM case with its own mesh; time it with `fluidize run {} --fluid openfoam` (summary.json timing_s)",
            case.display(),
            of.display(),
            case.display()
        ));
    }
    let mut set = set.to_vec();
    set.push(format!(
        "scene.duration={:e}",
        f.dt * FLUID_BENCH_STEPS as f64
    ));
    set.push("output.csv=false".into());
    set.push("output.vtk=false".into());
    let scene = scene::load(case, &set).map_err(|e| e.to_string())?;
    let plan = Plan::new(&scene).map_err(|e| e.to_string())?;
    let cells = plan.fluid.as_ref().expect("a fluid").config.grid.len();
    let mut rows = Vec::new();
    let mut copy_per_step = 0.0;
    for side in [FluidBackend::Native, FluidBackend::OpenFoam] {
        eprintln!(
            "fluid {}: {} cells, {} steps ...",
            side.name(),
            cells,
            FLUID_BENCH_STEPS
        );
        let opts = RunOptions {
            out_dir: out.join(format!("fluid_{}", side.name())),
            quiet: true,
            fluid: side,
            ..Default::default()
        };
        let s = engine::run(&plan, &opts).map_err(|e| crate::cli::chain(&e))?;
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
            cells,
            steps,
            fluid_step_s: fluid_s / steps as f64,
            // The loop's stages, so that the start-up (blockMesh, the solver's start) is out.
            coupled_step_s: s.timing_s.values().sum::<f64>() / steps as f64,
            cell_steps_per_s: cells as f64 * steps as f64 / fluid_s,
        });
    }
    let handshake = handshake_seconds(cells, out)?;
    let of = &rows[1];
    let report = FluidBenchReport {
        case: plan.name.clone(),
        openfoam_over_native: of.fluid_step_s / rows[0].fluid_step_s,
        exchange_copy_s: copy_per_step,
        handshake_s: handshake,
        exchange_fraction: (copy_per_step + handshake) / of.coupled_step_s,
        rows,
    };
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    let path = out.join("bench_fluid.json");
    std::fs::write(&path, json).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(report)
}

/// Seconds per publish-and-answer through shmEcho on a segment of `cells` cells (our side
/// writes the five per-cell inputs each time, as a coupling step does).
fn handshake_seconds(cells: usize, out: &Path) -> Result<f64, String> {
    let echo = find_program("shmEcho").map_err(|e| e.to_string())?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let seg =
        Segment::create(&super::shm::default_dir(out), cells, 0).map_err(|e| e.to_string())?;
    let mut p = SolverProcess::start(&echo, &[], out, &out.join("log.shmEcho"), seg)
        .map_err(|e| e.to_string())?;
    let t = Instant::now();
    for k in 0..ROUND_TRIPS {
        p.segment_mut().set_time(k as f64, 1.0);
        p.step(k as f64).map_err(|e| e.to_string())?;
    }
    let per = t.elapsed().as_secs_f64() / ROUND_TRIPS as f64;
    // shmEcho's own work per round trip is a pass over the cells, which a copy bounds:
    // the figure is the handshake plus at most one copy.
    let _ = p.segment().f64s(Array::Velocity);
    p.stop().map_err(|e| e.to_string())?;
    Ok(per)
}

/// Prints the table.
pub fn print_report(r: &FluidBenchReport) {
    println!("fluid benchmark `{}`", r.case);
    println!(
        "{:<10} {:>8} {:>6} {:>14} {:>16} {:>14}",
        "fluid", "cells", "steps", "fluid step s", "coupled step s", "cell-steps/s"
    );
    for row in &r.rows {
        println!(
            "{:<10} {:>8} {:>6} {:>14.4e} {:>16.4e} {:>14.4e}",
            row.side,
            row.cells,
            row.steps,
            row.fluid_step_s,
            row.coupled_step_s,
            row.cell_steps_per_s
        );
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
