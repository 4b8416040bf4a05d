//! The limits of the DEM step: [`Limit`] (a time with the numbers behind it), how large a
//! fraction of the smallest one the plan accepts, the overlap a run stops at, and the contact
//! time limits of a scene's particles (Rayleigh, Hertz or linear contact times, over every
//! pair of materials present, particle-particle and particle-wall).

use crate::particles::contact_law::{
    hertz_contact_time, hooke_stiffness, linear_contact_time, rayleigh_time,
};
use crate::particles::InitialParticles;
use crate::plan::contact::ContactPlan;
use crate::plan::materials::MaterialTable;
use crate::plan::walls::Wall;
use crate::scene::{ContactModel, Material, Scene};

/// Largest DEM step as a fraction of the smallest contact time limit that the plan accepts.
/// DEM practice (design.md; LIGGGHTS warns likewise) is 10-20 % of the Rayleigh time.
pub const MAX_STEP_FRACTION: f64 = 0.2;
/// Above this fraction the plan warns.
pub const WARN_STEP_FRACTION: f64 = 0.1;

/// Overlap, as a fraction of the smaller radius, beyond which a run stops: far beyond the
/// 0.1-1 % of a well-resolved soft-sphere contact, it means the step or stiffness is wrong.
/// The one source of this bound: the plan's stability bounds carry it to the run-time
/// checks and the native DEM.
pub const OVERLAP_LIMIT: f64 = 0.5;

/// One stability limit of the time step, with the numbers behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    pub name: &'static str,
    /// The limiting time, s.
    pub value: f64,
    /// The formula and the numbers that gave it.
    pub detail: String,
}

pub fn contact_time_limits(
    scene: &Scene,
    initial: &InitialParticles,
    materials: &MaterialTable,
    walls: &[Wall],
    contact: &ContactPlan,
    impact_velocity: f64,
) -> Vec<Limit> {
    let mats: Vec<&Material> = scene.materials.values().collect();
    // Smallest radius of each material present.
    let mut r_min = vec![f64::INFINITY; mats.len()];
    for (r, m) in initial.radius.iter().zip(&initial.material) {
        r_min[*m as usize] = r_min[*m as usize].min(*r);
    }
    let present: Vec<usize> = (0..mats.len()).filter(|m| r_min[*m].is_finite()).collect();
    let mut limits = Vec::new();

    // Rayleigh: the smallest over the materials present.
    let ray = present
        .iter()
        .map(|&m| {
            let t = rayleigh_time(
                r_min[m],
                mats[m].density,
                mats[m].youngs_modulus,
                mats[m].poisson_ratio,
            );
            (t, m)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("particles present");
    let mr = mats[ray.1];
    // The Rayleigh time bounds elastic waves in Hertzian spheres; a linear spring's own
    // contact time is what bounds the linear model.
    if contact.model == ContactModel::Hertz {
        limits.push(Limit {
        name: "Rayleigh time",
        value: ray.0,
        detail: format!(
            "pi R sqrt(rho/G)/(0.1631 nu + 0.8766), R = {:.4e} m, rho = {} kg/m3, G = {:.4e} Pa, nu = {} ({})",
            r_min[ray.1],
            mr.density,
            mr.youngs_modulus / (2.0 * (1.0 + mr.poisson_ratio)),
            mr.poisson_ratio,
            materials.names[ray.1]
        ),
        });
    }

    // Contact durations over every pair present, particle-particle and particle-wall.
    let mass = |m: usize| mats[m].density * 4.0 / 3.0 * std::f64::consts::PI * r_min[m].powi(3);
    let mut candidates: Vec<(f64, f64, u16, u16, &str)> = Vec::new(); // (m*, R*, a, b, what)
    for &a in &present {
        for &b in &present {
            if b < a {
                continue;
            }
            let (ma, mb) = (mass(a), mass(b));
            let (ra, rb) = (r_min[a], r_min[b]);
            candidates.push((
                ma * mb / (ma + mb),
                ra * rb / (ra + rb),
                a as u16,
                b as u16,
                "particle-particle",
            ));
        }
        let mut wall_mats: Vec<u16> = walls.iter().map(|w| w.material).collect();
        wall_mats.sort();
        wall_mats.dedup();
        for w in wall_mats {
            candidates.push((mass(a), r_min[a], a as u16, w, "particle-wall"));
        }
    }
    let mut best: Option<Limit> = None;
    for (m_eff, r_eff, a, b, what) in candidates {
        let p = materials.pair(a, b);
        let (value, detail, name) = match contact.model {
            ContactModel::Hertz => (
                hertz_contact_time(m_eff, r_eff, p.youngs_effective, impact_velocity),
                format!(
                    "2.87 (m*^2/(R* E*^2 v))^(1/5), m* = {m_eff:.4e} kg, R* = {r_eff:.4e} m, E* = {:.4e} Pa, v = {impact_velocity:.4} m/s ({what}, {}-{})",
                    p.youngs_effective, materials.names[a as usize], materials.names[b as usize]
                ),
                "Hertz contact time",
            ),
            ContactModel::Linear => {
                let k = contact.stiffness.unwrap_or_else(|| {
                    hooke_stiffness(m_eff, r_eff, p.youngs_effective, contact.characteristic_velocity)
                });
                (
                    linear_contact_time(k, m_eff, p.restitution),
                    format!(
                        "pi/(sqrt(k/m*) sqrt(1-zeta^2)), k = {k:.4e} N/m, m* = {m_eff:.4e} kg, e = {} ({what}, {}-{})",
                        p.restitution, materials.names[a as usize], materials.names[b as usize]
                    ),
                    "linear contact time",
                )
            }
        };
        if best.as_ref().is_none_or(|l| value < l.value) {
            best = Some(Limit {
                name,
                value,
                detail,
            });
        }
    }
    if let Some(l) = best {
        limits.push(l);
    }
    limits
}
