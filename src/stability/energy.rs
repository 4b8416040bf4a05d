//! The energy check of scenes whose energy cannot grow (no fluid, no inflow or outflow, no
//! moving walls or driven bodies, no clumps, no particle files, no periodic face along
//! gravity): the mechanical energy, kinetic (translation and rotation) + potential (from
//! the domain's lowest corner) + elastic (the contacts' springs, where the side reports
//! them), may not rise above its initial value by more than [`ENERGY_GROWTH_TOLERANCE`].
//! Contacts, damping and friction only take energy out; a gain means the integration is
//! unstable (a step of 0.73 of the contact time run with `dem.allow_unstable_step`
//! "completed" with a restitution of 2.5 before this check).

use crate::particles::{InitialParticles, ParticleState};
use crate::plan::materials::MaterialTable;
use crate::scene::{FaceKind, Scene};
use crate::stability::failure::{dem_advice, BrokenLimit, Failure};
use crate::vec3::{self, Vec3};
use std::f64::consts::PI;

/// The gain, as a fraction of the initial mechanical energy, beyond which a run whose
/// energy cannot grow stops. Velocity Verlet conserves energy to O(dt^2) of the contact
/// time between contacts; the shipped elastic cases stay well within it, and an unstable
/// step gains several times the energy in one collision.
pub const ENERGY_GROWTH_TOLERANCE: f64 = 0.05;

/// The energy check of a plan: the reference point of the potential energy and the
/// initial energy.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyBound {
    /// The domain's lowest corner along gravity: potential energy m (-g).(x - reference).
    pub reference: Vec3,
    /// The initial mechanical energy, J (no contacts at insertion: no elastic part).
    pub initial: f64,
}

/// The bound of a scene whose energy cannot grow (module doc), `None` for any other.
pub fn energy_bound(
    scene: &Scene,
    initial: &InitialParticles,
    materials: &MaterialTable,
    fluid: bool,
) -> Option<EnergyBound> {
    let g = scene.scene.gravity;
    let faces = scene.domain.faces.by_axis();
    let closed = (0..3).all(|a| {
        faces[a].iter().all(|f| *f != FaceKind::Open)
            && (faces[a][0] != FaceKind::Periodic || g[a] == 0.0)
    });
    let can_grow = fluid
        || !closed
        || initial.is_empty()
        || scene.dem.frozen
        || !scene.bodies.is_empty()
        || !scene.clumps.is_empty()
        || scene.particles.iter().any(|p| p.file.is_some());
    if can_grow {
        return None;
    }
    let reference: Vec3 = std::array::from_fn(|a| {
        if g[a] <= 0.0 {
            scene.domain.min[a]
        } else {
            scene.domain.max[a]
        }
    });
    let mut e = 0.0;
    for i in 0..initial.len() {
        let r = initial.radius[i];
        let m = materials.density[initial.material[i] as usize] * 4.0 / 3.0 * PI * r.powi(3);
        let inertia = 0.4 * m * r * r;
        let (v, w) = (initial.velocity[i], initial.angular_velocity[i]);
        e += 0.5 * m * vec3::dot(v, v) + 0.5 * inertia * vec3::dot(w, w);
        e -= m * vec3::dot(g, vec3::sub(initial.position[i], reference));
    }
    (e.is_finite() && e > 0.0).then_some(EnergyBound {
        reference,
        initial: e,
    })
}

/// The mechanical energy of a state, J: kinetic + potential from `reference` + `elastic`.
pub fn mechanical_energy(s: &ParticleState, g: Vec3, reference: Vec3, elastic: f64) -> f64 {
    let potential: f64 = s
        .position
        .iter()
        .zip(&s.mass)
        .map(|(x, m)| -m * vec3::dot(g, vec3::sub(*x, reference)))
        .sum();
    crate::metrics::kinetic_energy(s) + potential + elastic
}

/// The failure of a state whose mechanical energy rose beyond the bound, if it did.
#[allow(clippy::too_many_arguments)]
pub fn check_energy(
    bound: &EnergyBound,
    s: &ParticleState,
    g: Vec3,
    elastic: f64,
    time: f64,
    dt: f64,
    fraction: f64,
) -> Option<Failure> {
    let energy = mechanical_energy(s, g, bound.reference, elastic);
    let limit = bound.initial * (1.0 + ENERGY_GROWTH_TOLERANCE);
    if energy <= limit {
        return None;
    }
    let message = format!(
        "the mechanical energy (kinetic + potential + elastic) rose to {energy:.4e} J at t = {time:.6e} s, {:.3} times the initial {:.4e} J, beyond the {ENERGY_GROWTH_TOLERANCE} gain allowed in a scene whose energy cannot grow (no fluid, no inflow, no moving walls): the integration is unstable",
        energy / bound.initial,
        bound.initial
    );
    Some(Failure {
        kind: "energy_growth".into(),
        time,
        message,
        limit: Some(BrokenLimit {
            name: "mechanical energy".into(),
            value: limit,
            observed: energy,
            source: format!(
                "initial energy {:.4e} J x (1 + {ENERGY_GROWTH_TOLERANCE})",
                bound.initial
            ),
        }),
        advice: dem_advice(dt, fraction, false),
        ..Default::default()
    })
}
