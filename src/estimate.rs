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

/// Up to this many particles are packed for the packed calibration ([`packed_dem_step`]);
/// its time per particle-step is scaled to the scene's count.
pub const PACKED_CALIBRATION_PARTICLES: usize = 8000;
/// DEM steps timed on the packed lattice.
pub const PACKED_CALIBRATION_STEPS: u64 = 100;
/// Overlap of neighbours on the packed lattice, as a share of the diameter.
const PACKED_OVERLAP: f64 = 1e-3;

/// Whether the sphere at `x` of radius `r` lies inside every wall.
fn inside_walls(plan: &Plan, x: crate::vec3::Vec3, r: f64) -> bool {
    use crate::plan::WallGeometry;
    use crate::vec3::{dot, from_axis, norm, sub};
    plan.walls.iter().all(|w| match w.geometry {
        WallGeometry::Plane { point, normal } => dot(sub(x, point), normal) > r,
        WallGeometry::Cylinder {
            point,
            axis,
            radius,
        } => norm(from_axis(x, point, axis)) < radius - r,
    })
}

/// Seconds per DEM step of the scene's particles packed: up to
/// [`PACKED_CALIBRATION_PARTICLES`] of its largest spheres on a simple cubic lattice from the
/// domain's floor, each touching its six neighbours (overlap [`PACKED_OVERLAP`] of the
/// diameter), inside the walls, at rest; timed over [`PACKED_CALIBRATION_STEPS`] steps and
/// scaled to the scene's count. What a bed costs once it has settled or packed, where the
/// first steps of a pour or a bed inserted apart see few contacts. None without particles
/// that move, with clumps, or when the lattice does not fit.
pub fn packed_dem_step(plan: &Plan) -> Option<f64> {
    let n = plan.initial.len();
    if n < 2 || !plan.clumps.bodies.is_empty() || plan.frozen {
        return None;
    }
    let r = plan.initial.radius.iter().cloned().fold(0.0, f64::max);
    let spacing = 2.0 * r * (1.0 - PACKED_OVERLAP);
    let (lo, hi) = (plan.domain_min, plan.domain_max);
    let count = |a: usize| ((hi[a] - lo[a] - 2.0 * r) / spacing).floor() as i64 + 1;
    let (nx, ny, nz) = (count(0), count(1), count(2));
    if nx < 1 || ny < 1 || nz < 1 {
        return None;
    }
    let want = n.min(PACKED_CALIBRATION_PARTICLES);
    let mut position = Vec::with_capacity(want);
    'fill: for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let x = [
                    lo[0] + r + i as f64 * spacing,
                    lo[1] + r + j as f64 * spacing,
                    lo[2] + r + k as f64 * spacing,
                ];
                if inside_walls(plan, x, r * (1.0 - PACKED_OVERLAP)) {
                    position.push(x);
                    if position.len() == want {
                        break 'fill;
                    }
                }
            }
        }
    }
    if position.len() < want {
        return None;
    }
    let mut packed = plan.clone();
    packed.initial = crate::particles::InitialParticles {
        velocity: vec![[0.0; 3]; want],
        angular_velocity: vec![[0.0; 3]; want],
        radius: vec![r; want],
        material: plan.initial.material[..want].to_vec(),
        position,
    };
    packed.bodies.clear();
    let mut dem = NativeDem::new(&packed).ok()?;
    dem.advance(1).ok()?;
    let t = Instant::now();
    dem.advance(PACKED_CALIBRATION_STEPS).ok()?;
    let per_step = t.elapsed().as_secs_f64() / PACKED_CALIBRATION_STEPS as f64;
    Some(per_step * n as f64 / want as f64)
}

/// The estimated cost of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    pub particle_steps: f64,
    pub cell_steps: f64,
    /// Seconds per DEM step and per fluid step measured here (NaN when not measured).
    pub dem_step_s: f64,
    /// Seconds per DEM step of the particles packed ([`packed_dem_step`]; NaN when not
    /// measured).
    pub packed_dem_step_s: f64,
    /// The wall time with the packed DEM steps, s (NaN when not measured).
    pub packed_wall_time_s: f64,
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
    let packed_dem_step_s = if dem_steps > 0 {
        packed_dem_step(plan).unwrap_or(f64::NAN)
    } else {
        f64::NAN
    };
    let packed_wall_time_s = if packed_dem_step_s.is_finite() {
        packed_dem_step_s * dem_steps as f64 + fluid_part
    } else {
        f64::NAN
    };
    Cost {
        particle_steps: particles * dem_steps as f64,
        cell_steps: cells * fluid_steps as f64,
        dem_step_s,
        packed_dem_step_s,
        packed_wall_time_s,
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
        parts.push(format!("{:.3e} s per DEM step as inserted", c.dem_step_s));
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
            "estimated wall time: {:.1} s as inserted ({}; calibrated here on the first steps)",
            c.wall_time_s,
            parts.join(", ")
        );
    }
    if c.packed_wall_time_s.is_finite() {
        let _ = writeln!(
            s,
            "  packed: {:.1} s ({:.3e} s per DEM step with every particle touching six others, as a settled or dense bed; a bed that packs runs near this one)",
            c.packed_wall_time_s, c.packed_dem_step_s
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
        assert_eq!(
            c.packed_wall_time_s,
            c.packed_dem_step_s * p.dem.steps as f64
        );
        let text = report(&c);
        assert!(!text.contains("coupling step"), "{text}");
        assert!(text.contains("packed: "), "{text}");
    }

    #[test]
    fn the_packed_lattice_stays_inside_a_pipe() {
        // The packing case inside a vertical pipe of radius 15 mm through the box's centre.
        let p = plan(
            "packing.toml",
            &[
                "scene.duration=0.01",
                "particles.0.count=500",
                "particles.0.region={min=[0.01, 0.01, 0.0], max=[0.03, 0.03, 0.15]}",
                "walls=[{type=\"cylinder\", point=[0.02, 0.02, 0.0], axis=[0.0, 0.0, 1.0], radius=0.019}]",
            ],
        );
        let r = p.initial.radius[0];
        assert!(inside_walls(&p, [0.02, 0.02, 0.05], r));
        assert!(!inside_walls(&p, [0.002, 0.002, 0.05], r));
        assert!(!inside_walls(&p, [0.02, 0.02, 0.0], r), "below the floor");
        assert!(packed_dem_step(&p).is_some_and(|t| t > 0.0));
    }
}
