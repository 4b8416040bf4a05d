//! Run-time stability: the speed bound a plan derives (with its source), the checks the
//! engine makes after every step chunk (non-finite values, speeds beyond the bound, the
//! volume and momentum balances of the coupling), and the diagnosis a failed run reports
//! on stderr and in summary.json (`status = "failed"`, `failure`).
//!
//! One file each: the plan's [`bounds`] (speed and overlap) and the first particle or cell
//! beyond them, the coupling's [`balances`], the [`energy`] check of scenes whose energy cannot grow, the [`run_checks`] summary.json records, the
//! [`failure`] diagnosis with its advice, and the plan-time [`explicit_exchange`] check.

pub mod balances;
pub mod bounds;
pub mod energy;
pub mod explicit_exchange;
pub mod failure;
pub mod run_checks;

pub use balances::{exchange_imbalance, volume_imbalance, BALANCE_TOLERANCE};
pub use bounds::{
    first_fast_cell, first_too_fast, plan_bounds, speed_bound, SpeedBound, SpeedScales,
    StabilityBounds, SPEED_SAFETY_FACTOR,
};
pub use explicit_exchange::{
    densest_solid_fraction, explicit_exchange_check, interphase_number,
    MAX_EXPLICIT_INTERPHASE_NUMBER, WARN_EXPLICIT_INTERPHASE_NUMBER,
};
pub use failure::{
    dem_advice, fluid_advice, position_of, BrokenLimit, CellAt, Failure, ParticleAt,
};
pub use run_checks::RunChecks;
