//! `fluidize bench`: what the sides cost. [`dem`]: DEM throughput, native beside LIGGGHTS,
//! and the cost of one coupling exchange with LIGGGHTS; [`dem_sweep`]: the DEM's cost curve
//! over particle counts; [`fluid`]: the fluid sides, native against OpenFOAM per fluid step,
//! the exchange overhead per coupling step and the cost curve over grids; [`memory`]: what
//! a run holds; [`sweep_output`]: a sweep's report and plot. Each run
//! writes its JSON report and returns it; the command line prints the tables.

pub mod dem;
pub mod dem_sweep;
pub mod error;
pub mod fluid;
pub mod memory;
pub mod sweep_output;

pub use dem::{BenchReport, BenchRow, EXCHANGE_BENCH};
pub use error::BenchError;
pub use fluid::{FluidBenchReport, FluidBenchRow, FLUID_BENCH_STEPS};
