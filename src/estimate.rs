//! The cost of a planned run before it starts: particle-steps and cell-steps, and the wall
//! time extrapolated from a short calibration of the same scene on this machine (a few DEM
//! steps and a few fluid steps, timed; a coupled scene's fluid steps with the coupling
//! models that drive them, [`crate::engine::calibrate`]), for `fluidize check`.
//! What it cannot see: contacts that form later (a poured bed starts apart) make the DEM
//! steps dearer than the first ones.

use crate::fluid::native::NativeFluid;
use crate::fluid::{EmptyExchange, FluidSide};
use crate::particles::native::dem::NativeDem;
use crate::particles::ParticleSide;
use crate::plan::scene_plan::Plan;
use std::fmt::Write as _;
use std::time::Instant;

/// DEM steps timed by the calibration (fewer if the run is shorter).
pub const CALIBRATION_DEM_STEPS: u64 = 200;
/// Fluid steps timed by the calibration.
pub const CALIBRATION_FLUID_STEPS: u64 = 5;

/// The estimated cost of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    pub particle_steps: f64,
    pub cell_steps: f64,
    /// Seconds per DEM step and per fluid step measured here (NaN when not measured).
    pub dem_step_s: f64,
    pub fluid_step_s: f64,
    /// Seconds per coupling step (coupling models, exchange and the fluid step; NaN
    /// without coupled particles): it replaces the fluid step in the estimate.
    pub coupling_step_s: f64,
    /// Extrapolated wall time, s.
    pub wall_time_s: f64,
}

/// Counts the work of the plan and times a short calibration.
pub fn estimate(plan: &Plan) -> Cost {
    let particles = plan.initial.len() as f64;
    let dem_steps = match (&plan.fluid, plan.frozen) {
        (_, true) => 0,
        (Some(f), false) => f.steps * f.dem_steps_per_cfd,
        (None, false) => plan.dem.steps,
    };
    let (cells, fluid_steps) = match &plan.fluid {
        Some(f) => (f.config.grid.len() as f64, f.steps),
        None => (0.0, 0),
    };
    let mut dem_step_s = f64::NAN;
    if dem_steps > 0 && particles > 0.0 {
        if let Ok(mut dem) = NativeDem::new(plan) {
            let k = CALIBRATION_DEM_STEPS.min(dem_steps).max(1);
            let t = Instant::now();
            if dem.advance(k).is_ok() {
                dem_step_s = t.elapsed().as_secs_f64() / k as f64;
            }
        }
    }
    let mut fluid_step_s = f64::NAN;
    if let Some(f) = &plan.fluid {
        if let Ok(mut fluid) = NativeFluid::new(f.config.clone()) {
            let empty = EmptyExchange::new(f.config.grid.len());
            let k = CALIBRATION_FLUID_STEPS.min(f.steps).max(1);
            let t = Instant::now();
            let ok = (0..k).all(|_| fluid.advance(f.dt, &empty.view()).is_ok());
            if ok {
                fluid_step_s = t.elapsed().as_secs_f64() / k as f64;
            }
        }
    }
    let coupling_step_s =
        crate::engine::calibrate::coupling_step_seconds(plan, CALIBRATION_FLUID_STEPS)
            .unwrap_or(f64::NAN);
    let part = |per: f64, n: u64| if per.is_finite() { per * n as f64 } else { 0.0 };
    let fluid_part = if coupling_step_s.is_finite() {
        part(coupling_step_s, fluid_steps)
    } else {
        part(fluid_step_s, fluid_steps)
    };
    let wall_time_s = part(dem_step_s, dem_steps) + fluid_part;
    Cost {
        particle_steps: particles * dem_steps as f64,
        cell_steps: cells * fluid_steps as f64,
        dem_step_s,
        fluid_step_s,
        coupling_step_s,
        wall_time_s,
    }
}

/// The cost as `fluidize check` prints it.
pub fn report(c: &Cost) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "cost: {:.3e} particle-steps, {:.3e} cell-steps",
        c.particle_steps, c.cell_steps
    );
    let mut parts = Vec::new();
    if c.dem_step_s.is_finite() {
        parts.push(format!("{:.3e} s per DEM step", c.dem_step_s));
    }
    if c.fluid_step_s.is_finite() {
        parts.push(format!("{:.3e} s per fluid step", c.fluid_step_s));
    }
    if c.coupling_step_s.is_finite() {
        parts.push(format!(
            "{:.3e} s per coupling step (coupling models and the fluid step)",
            c.coupling_step_s
        ));
    }
    if !parts.is_empty() {
        let _ = writeln!(
            s,
            "estimated wall time: {:.1} s ({}; calibrated here on the first steps, before the contacts that form later)",
            c.wall_time_s,
            parts.join(", ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(case: &str, sets: &[&str]) -> Plan {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("cases")
            .join(case);
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Plan::new(&crate::scene::load(&path, &sets).expect("scene")).expect("plan")
    }

    #[test]
    fn a_coupled_scene_is_estimated_with_its_coupling_steps() {
        let p = plan(
            "fluidized_bed.toml",
            &["particles.0.count=500", "scene.duration=0.02"],
        );
        let c = estimate(&p);
        let f = p.fluid.as_ref().unwrap();
        assert!(c.coupling_step_s > 0.0 && c.dem_step_s > 0.0, "{c:?}");
        let dem_steps = (f.steps * f.dem_steps_per_cfd) as f64;
        assert_eq!(
            c.wall_time_s,
            c.dem_step_s * dem_steps + c.coupling_step_s * f.steps as f64
        );
        let text = report(&c);
        assert!(text.contains("s per coupling step"), "{text}");
    }

    #[test]
    fn a_scene_without_a_fluid_is_estimated_from_its_dem_steps() {
        let p = plan("packing.toml", &["scene.duration=0.01"]);
        let c = estimate(&p);
        assert!(c.coupling_step_s.is_nan() && c.dem_step_s > 0.0, "{c:?}");
        assert_eq!(c.wall_time_s, c.dem_step_s * p.dem.steps as f64);
        assert!(!report(&c).contains("coupling step"));
    }
}
