//! The run-time bounds a plan sets (the speed bound with the term that set it, and the
//! overlap bound the plan carries), and the first particle or fluid cell beyond the speed
//! bound.
//!
//! A run's particles and fluid move at most at a speed scale U* the scene
//! itself sets (every term is printed by `fluidize check`):
//! - the impact speed the DEM step was sized for (`dem.impact_velocity`: the Hertz limit
//!   is computed at it);
//! - the largest initial particle speed;
//! - free fall, or buoyant rise, over the whole domain: sqrt(2 a L) with L the domain
//!   diagonal and a = g max(1, rho_f / rho_p,min - 1) (a particle lighter than the fluid
//!   rises at most with (rho_f / rho_p - 1) g, less with drag and added mass);
//! - the fluid's reference speed (largest inlet or initial speed, the CFL's U).
//!
//! Energy arguments bound each of these (potential energy released, inflow work), but a
//! single particle can gather more than its share in collisions and the interstitial
//! fluid speed is U / eps (about 3 U in a bed), so the run stops only beyond
//! [`SPEED_SAFETY_FACTOR`] U*: a factor 100 in kinetic energy, which no stable run of a
//! scene reaches, while a diverging explicit integration (growth by a constant factor per
//! step) crosses it a few steps before it overflows to infinity or NaN.

use crate::particles::{InitialParticles, ParticleState};
use crate::plan::dem::DemPlan;
use crate::plan::fluid::FluidPlan;
use crate::plan::limits::OVERLAP_LIMIT;
use crate::plan::materials::MaterialTable;
use crate::scene::Scene;
use crate::vec3::{self, Vec3};
use std::fmt::Write as _;

/// The run stops at this multiple of the speed scale U* (module doc).
pub const SPEED_SAFETY_FACTOR: f64 = 10.0;

/// The inputs of the speed scale, from the scene and plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedScales {
    /// The impact speed the DEM step was sized for, m/s (NaN without particles).
    pub impact_velocity: f64,
    /// Largest initial particle speed, m/s.
    pub initial_speed: f64,
    /// |g|, m/s^2.
    pub gravity: f64,
    /// Domain diagonal, m.
    pub domain_extent: f64,
    /// rho_f / rho_p of the lightest particle (0 without fluid or particles).
    pub density_ratio: f64,
    /// The fluid's reference speed, m/s (0 without fluid).
    pub fluid_speed: f64,
}

/// The largest speed a run may reach, with the term that set it.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedBound {
    /// The bound, m/s: [`SPEED_SAFETY_FACTOR`] times `scale`.
    pub value: f64,
    /// The speed scale U*, m/s.
    pub scale: f64,
    /// Which term set U*.
    pub source: &'static str,
    /// Every term with its number.
    pub detail: String,
}

/// The bound of the module doc.
pub fn speed_bound(s: &SpeedScales) -> SpeedBound {
    let a = s.gravity * 1f64.max(s.density_ratio - 1.0);
    let fall = (2.0 * a * s.domain_extent).sqrt();
    let impact = if s.impact_velocity.is_finite() {
        s.impact_velocity
    } else {
        0.0
    };
    let terms: [(&'static str, f64); 4] = [
        (
            "dem.impact_velocity (the speed the DEM step was sized for)",
            impact,
        ),
        ("the largest initial particle speed", s.initial_speed),
        (
            "free fall / buoyant rise over the domain, sqrt(2 a L)",
            fall,
        ),
        (
            "the fluid's reference speed (largest inlet or initial)",
            s.fluid_speed,
        ),
    ];
    let (source, scale) =
        terms.iter().copied().fold(
            ("none", 0.0),
            |best, t| if t.1 >= best.1 { t } else { best },
        );
    // A scene with nothing moving at all (no gravity, no inflow, at rest): 1 mm/s.
    let (source, scale) = if scale > 0.0 {
        (source, scale)
    } else {
        ("a floor of 1 mm/s (nothing in the scene moves)", 1e-3)
    };
    let mut detail = format!(
        "{SPEED_SAFETY_FACTOR} x max(impact {impact:.4} m/s, initial {:.4} m/s, sqrt(2 a L) = {fall:.4} m/s with a = {a:.4} m/s2 and L = {:.4e} m, fluid {:.4} m/s)",
        s.initial_speed, s.domain_extent, s.fluid_speed
    );
    let _ = write!(detail, "; set by {source}");
    SpeedBound {
        value: SPEED_SAFETY_FACTOR * scale,
        scale,
        source,
        detail,
    }
}

/// What a run checks as it goes.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityBounds {
    /// Particle and fluid speeds.
    pub speed: SpeedBound,
    /// Overlap as a fraction of the smaller radius (the native DEM's check).
    pub overlap_fraction: f64,
    /// The energy check, in scenes whose energy cannot grow ([`crate::stability::energy`]).
    pub energy: Option<crate::stability::energy::EnergyBound>,
}

impl StabilityBounds {
    /// Lines for `fluidize check`.
    pub fn report(&self) -> String {
        let mut text = format!(
            "run-time stability checks (the run stops with a diagnosis and a checkpoint):\n  speed bound                {:.4e} m/s   {}\n  overlap bound              {:.2} of the smaller radius\n  non-finite values          any position, velocity or fluid field\n",
            self.speed.value, self.speed.detail, self.overlap_fraction
        );
        if let Some(e) = &self.energy {
            let _ = writeln!(
                text,
                "  mechanical energy          at most {:.4e} J: the initial {:.4e} J x (1 + {}), as nothing in the scene adds energy",
                e.initial * (1.0 + crate::stability::energy::ENERGY_GROWTH_TOLERANCE),
                e.initial,
                crate::stability::energy::ENERGY_GROWTH_TOLERANCE
            );
        }
        text
    }
}

/// The first particle faster than `bound` (or with a non-finite velocity): its row and speed.
pub fn first_too_fast(s: &ParticleState, bound: f64) -> Option<(usize, f64)> {
    let b2 = bound * bound;
    s.velocity.iter().enumerate().find_map(|(i, v)| {
        let v2 = vec3::dot(*v, *v);
        // A NaN speed is not within the bound either.
        let within = v2 <= b2 && s.position[i].iter().all(|x| x.is_finite());
        (!within).then(|| (i, v2.sqrt()))
    })
}

/// The first cell whose fluid speed exceeds `bound` (or is not finite): its index and speed.
pub fn first_fast_cell(velocity: &[Vec3], bound: f64) -> Option<(usize, f64)> {
    let b2 = bound * bound;
    velocity.iter().enumerate().find_map(|(c, u)| {
        let u2 = vec3::dot(*u, *u);
        let within = u2 <= b2;
        (!within).then(|| (c, u2.sqrt()))
    })
}

/// The run-time bounds of this module: the speed scale from the step's impact
/// speed, the initial speeds, free fall (or buoyant rise) over the domain and the fluid's
/// reference speed.
pub fn plan_bounds(
    scene: &Scene,
    initial: &InitialParticles,
    materials: &MaterialTable,
    dem: &DemPlan,
    fluid: Option<&FluidPlan>,
) -> StabilityBounds {
    let rho_p_min = initial
        .material
        .iter()
        .map(|m| materials.density[*m as usize])
        .fold(f64::INFINITY, f64::min);
    let density_ratio = match fluid {
        Some(f) if rho_p_min.is_finite() => f.config.density / rho_p_min,
        _ => 0.0,
    };
    let speed = speed_bound(&SpeedScales {
        impact_velocity: dem.impact_velocity,
        initial_speed: initial
            .velocity
            .iter()
            .map(|v| vec3::norm(*v))
            .fold(0.0, f64::max),
        gravity: vec3::norm(scene.scene.gravity),
        domain_extent: vec3::norm(vec3::sub(scene.domain.max, scene.domain.min)),
        density_ratio,
        fluid_speed: fluid.map(|f| f.reference_speed).unwrap_or(0.0),
    });
    StabilityBounds {
        speed,
        overlap_fraction: OVERLAP_LIMIT,
        energy: crate::stability::energy::energy_bound(scene, initial, materials, fluid.is_some()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scales() -> SpeedScales {
        SpeedScales {
            impact_velocity: 1.0,
            initial_speed: 0.0,
            gravity: 9.81,
            domain_extent: 0.1,
            density_ratio: 0.0,
            fluid_speed: 0.0,
        }
    }

    #[test]
    fn speed_bound_takes_the_largest_term() {
        let b = speed_bound(&scales());
        // sqrt(2 * 9.81 * 0.1) = 1.4007 m/s > 1 m/s impact.
        assert!((b.scale - (2.0f64 * 9.81 * 0.1).sqrt()).abs() < 1e-12);
        assert_eq!(b.value, SPEED_SAFETY_FACTOR * b.scale);
        assert!(b.source.starts_with("free fall"));
        let b = speed_bound(&SpeedScales {
            fluid_speed: 3.0,
            ..scales()
        });
        assert_eq!(b.scale, 3.0);
        assert!(b.source.contains("fluid"));
    }

    #[test]
    fn light_particles_rise_faster_than_they_fall() {
        // rho_f / rho_p = 11: a = 10 g.
        let b = speed_bound(&SpeedScales {
            density_ratio: 11.0,
            impact_velocity: 0.0,
            ..scales()
        });
        assert!((b.scale - (2.0f64 * 98.1 * 0.1).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn nothing_moving_gets_a_floor() {
        let b = speed_bound(&SpeedScales {
            impact_velocity: f64::NAN,
            gravity: 0.0,
            ..scales()
        });
        assert_eq!(b.scale, 1e-3);
    }

    #[test]
    fn too_fast_finds_nan_and_speed() {
        let mut s = ParticleState {
            position: vec![[0.0; 3]; 3],
            velocity: vec![[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            ..Default::default()
        };
        assert_eq!(first_too_fast(&s, 2.0), None);
        s.velocity[1] = [0.0, 3.0, 0.0];
        assert_eq!(first_too_fast(&s, 2.0), Some((1, 3.0)));
        s.velocity[0] = [f64::NAN, 0.0, 0.0];
        assert_eq!(first_too_fast(&s, 2.0).map(|x| x.0), Some(0));
        assert_eq!(
            first_fast_cell(&[[0.0, 0.0, f64::INFINITY]], 1.0).map(|x| x.0),
            Some(0)
        );
    }
}
