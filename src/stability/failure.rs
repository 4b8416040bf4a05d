//! The diagnosis of a failed run (summary.json `failure`): what broke, where (particle or
//! cell), the limit and what the run reached, the checkpoint written, and what to change.

use crate::vec3::Vec3;
use serde::{Deserialize, Serialize};

/// Where a failure happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParticleAt {
    pub id: u64,
    /// m (components may be null when not finite).
    pub position: [Option<f64>; 3],
}

/// The cell a fluid failure happened in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellAt {
    pub index: usize,
    pub ijk: [usize; 3],
    /// Cell centre, m.
    pub centre: Vec3,
}

/// The limit a failed run broke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BrokenLimit {
    pub name: String,
    /// The limit's value, in the unit of `observed`.
    #[serde(with = "crate::output::finite_or_null")]
    pub value: f64,
    /// What the run reached.
    #[serde(with = "crate::output::finite_or_null")]
    pub observed: f64,
    /// Where the limit comes from.
    pub source: String,
}

/// The diagnosis of a failed run (summary.json `failure`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Failure {
    /// `non_finite`, `speed_bound`, `overlap`, `left_domain`, `fluid_non_finite`,
    /// `fluid_courant`, `fluid_speed_bound`, `pressure_not_converged`, `energy_growth`,
    /// `backend`.
    pub kind: String,
    /// Simulated time of the failure, s.
    #[serde(with = "crate::output::finite_or_null")]
    pub time: f64,
    /// The whole message, as printed.
    pub message: String,
    #[serde(default)]
    pub particle: Option<ParticleAt>,
    #[serde(default)]
    pub cell: Option<CellAt>,
    #[serde(default)]
    pub limit: Option<BrokenLimit>,
    /// What to change.
    pub advice: String,
    /// The checkpoint written at the failure: file name in the output directory, and what
    /// it holds.
    #[serde(default)]
    pub checkpoint: Option<String>,
    #[serde(default)]
    pub checkpoint_contents: Option<String>,
}

/// A position for the summary (non-finite components as null).
pub fn position_of(x: Vec3) -> [Option<f64>; 3] {
    x.map(|c| c.is_finite().then_some(c))
}

/// What to change after a particle-side instability, with the plan's numbers.
pub fn dem_advice(dt: f64, fraction: f64, coupled: bool) -> String {
    let mut a = format!(
        "lower dem.time_step (now {dt:.3e} s = {fraction:.3} of the smallest contact limit) or dem.auto_fraction; check youngs_modulus, the initial overlaps and velocities"
    );
    if coupled {
        a.push_str(
            "; in a coupled run also lower coupling.interval, keep coupling.exchange = \"implicit\" and raise coupling.min_void_fraction",
        );
    }
    a
}

/// What to change after a fluid-side instability.
pub fn fluid_advice(dt: f64, dem_steps_per_cfd: u64) -> String {
    let mut a = format!(
        "lower fluid.time_step / fluid.cfl (now dt = {dt:.3e} s){}",
        if dem_steps_per_cfd > 0 {
            format!(" or coupling.interval (now {dem_steps_per_cfd})")
        } else {
            String::new()
        }
    );
    a.push_str(
        "; use coupling.exchange = \"implicit\", raise coupling.min_void_fraction, or coarsen cells smaller than the particles (or smooth the void fraction: coupling.smoothing_length)",
    );
    a
}
