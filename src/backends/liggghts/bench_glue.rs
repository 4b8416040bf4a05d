//! The LIGGGHTS row of `fluidize bench`: the plan's initial particles, time step and step
//! count written as a deck, run with the stock binary, and its loop time and breakdown
//! (LIGGGHTS's own stages: pair, neigh, comm, output, other) reported as a [`BenchRow`],
//! with its memory per particle from its own `Memory usage per processor` line.

use super::{find_liggghts, run_liggghts, write_deck, LiggghtsError};
use crate::bench::BenchRow;
use crate::plan::Plan;
use std::path::Path;

/// Bytes in LIGGGHTS's "Mbytes" (it divides by 1024 twice).
const MIB: f64 = 1024.0 * 1024.0;

/// Runs the scene in LIGGGHTS from exactly `plan.initial`, for `plan.dem.steps` steps of
/// `plan.dem.dt`, with the deck, log and screen output in `dir`.
pub fn bench_row(plan: &Plan, dir: &Path) -> Result<BenchRow, LiggghtsError> {
    find_liggghts()?;
    let deck = write_deck(plan, &plan.initial, plan.dem.dt, plan.dem.steps, dir)?;
    eprintln!(
        "liggghts: {} particles, {} steps (deck and log in {}) ...",
        deck.particles,
        deck.steps,
        deck.dir.display()
    );
    let run = run_liggghts(&deck, dir)?;
    Ok(BenchRow {
        side: "liggghts".into(),
        threads: run.procs as usize,
        particles: plan.initial.len(),
        steps: run.steps,
        loop_time_s: run.loop_time_s,
        particle_steps_per_s: run.particle_steps_per_second(),
        breakdown_s: run
            .stages
            .iter()
            .map(|s| (s.stage.to_lowercase(), s.seconds))
            .collect(),
        memory_bytes_per_particle: run
            .memory_mbytes
            .map(|m| m * MIB / plan.initial.len().max(1) as f64),
    })
}
