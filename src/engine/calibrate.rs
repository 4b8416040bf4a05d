//! The cost of a coupling step measured on the scene itself, for `fluidize check`'s
//! wall-time estimate (src/estimate.rs): a few steps of the coupler on the native sides
//! at the initial particles (the coupling models, the exchange and the fluid step it
//! drives), timed. The fluid timed alone misses the coupling models, which cost as much as
//! the rest in a dense bed; the DEM steps between two couplings are timed on their own.

use crate::engine::coupler::Coupler;
use crate::fluid::native::NativeFluid;
use crate::fluid::FluidSide;
use crate::particles::native::NativeDem;
use crate::particles::ParticleSide;
use crate::plan::Plan;
use std::time::Instant;

/// Seconds per coupling step (coupling models, exchange, fluid step) at the initial
/// particles, timed over `steps` steps; None when the plan has no coupled particles or a
/// side cannot be built or fails.
pub fn coupling_step_seconds(plan: &Plan, steps: u64) -> Option<f64> {
    let fplan = plan.fluid.as_ref()?;
    let coupling = plan.coupling.as_ref()?;
    if plan.initial.is_empty() || fplan.openfoam_case.is_some() || steps == 0 {
        return None;
    }
    let mut fluid = NativeFluid::new(fplan.config.clone()).ok()?;
    let dem = NativeDem::new(plan).ok()?;
    let mut coupler = Coupler::new(
        coupling.clone(),
        fplan.config.density,
        fplan.config.viscosity,
        plan.gravity,
        fluid.cells(),
    )
    .with_bodies(&plan.bodies)
    .with_open_fraction(&fplan.config.open_fraction)
    .with_threads(plan.dem.threads);
    let k = steps.min(fplan.steps).max(1);
    let t = Instant::now();
    for _ in 0..k {
        coupler
            .step(&mut fluid, dem.state(), None, fplan.dt, plan.frozen)
            .ok()?;
    }
    Some(t.elapsed().as_secs_f64() / k as f64)
}
