//! The plan: what a scene calls for and nothing more. From a validated scene it derives
//! the list of effects, the contact property table, the walls, the DEM time step with the
//! stability limits that bound it (Rayleigh and Hertz or linear contact times), the fluid
//! and coupling, and the output schedule. `fluidize check` prints it; the engine builds
//! only its stages.
//!
//! One file per room: [`effects`], [`materials`], [`walls`], [`contact`], [`limits`],
//! [`dem`], [`fluid`], [`coupling`], [`solid_regions`], [`output`], [`error`], the whole
//! [`scene_plan`] and its [`report`]; the [`checked`] conversions every derived number goes
//! through, and where the particles start against the walls ([`wall_start`]).

pub mod checked;
pub mod contact;
pub mod coupling;
pub mod dem;
pub mod effects;
pub mod error;
pub mod fluid;
pub mod limits;
pub mod materials;
pub mod output;
pub mod report;
pub mod scene_plan;
pub mod solid_regions;
pub mod wall_start;
pub mod walls;

pub use contact::ContactPlan;
pub use coupling::{CouplingPlan, MAX_AUTO_COUPLING_INTERVAL};
pub use dem::DemPlan;
pub use effects::{Effect, ALL_EFFECTS};
pub use error::PlanError;
pub use fluid::{FluidPlan, MAX_CFL};
pub use limits::{Limit, MAX_STEP_FRACTION, OVERLAP_LIMIT, WARN_STEP_FRACTION};
pub use materials::{MaterialTable, PairProperties};
pub use output::OutputPlan;
pub use scene_plan::Plan;
pub use solid_regions::{open_fractions, OPEN_FRACTION_SAMPLES};
pub use walls::{Wall, WallGeometry, WallOrigin};

/// Transitional: the contact laws were the plan's before they moved to
/// [`crate::particles::contact_law`]; use them from there.
pub use crate::particles::contact_law::{
    damping_beta, effective_moduli, hertz_contact_time, hooke_stiffness, linear_contact_time,
    rayleigh_time, HERTZ_TIME_COEFFICIENT,
};
