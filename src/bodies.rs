//! Large bodies from the scene's `[[bodies]]` to the plan: each body becomes a DEM sphere
//! placed *first* in the initial particles (so that body k has particle id k, and the
//! per-particle outputs that follow id 0, `z0`, `vz0`, `terminal_velocity`, follow the first
//! body), bed particles that the insertion put inside a body are left out (and counted), and
//! each body's fluid model is resolved with the reason `fluidize check` prints.

use crate::particles::InitialParticles;
use crate::scene::bodies::{fictitious_diameter, read_velocity_series, resolve_model, BodyModel};
use crate::scene::Scene;
use crate::vec3;

/// One body as the engine and the coupling see it.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPlan {
    /// Its particle id (= its index in `scene.bodies`).
    pub id: u64,
    /// Radius, m.
    pub radius: f64,
    /// The model in use (never `auto`).
    pub model: BodyModel,
    /// Why this model (for `fluidize check`).
    pub reason: String,
    /// Fictitious particle diameter, m (fictitious model; NaN otherwise).
    pub d_fic: f64,
    /// Fictitious solid fraction (fictitious model).
    pub alpha_fic: f64,
    /// Penalization time, s (penalization model).
    pub eta: f64,
    /// Its measured vertical velocity history, (time s, velocity m/s) rows
    /// (`reference_velocity`; empty without one).
    pub reference_velocity: Vec<(f64, f64)>,
}

/// The bodies of a scene, in order.
pub fn body_plans(scene: &Scene) -> Vec<BodyPlan> {
    scene
        .bodies
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let (model, reason) = resolve_model(scene, b);
            BodyPlan {
                id: k as u64,
                radius: 0.5 * b.diameter,
                model,
                reason,
                d_fic: if model == BodyModel::Fictitious {
                    fictitious_diameter(scene, b).unwrap_or(f64::NAN)
                } else {
                    f64::NAN
                },
                alpha_fic: b.alpha_fic,
                eta: b.eta,
                // Checked when the scene was validated.
                reference_velocity: b
                    .reference_velocity
                    .as_ref()
                    .and_then(|f| read_velocity_series(&scene.base_dir().join(f)).ok())
                    .unwrap_or_default(),
            }
        })
        .collect()
}

/// The bodies followed by the bed particles that do not overlap any body; returns the
/// particles and how many bed particles were left out.
pub fn with_bodies(
    scene: &Scene,
    bed: InitialParticles,
    material_index: impl Fn(&str) -> u16,
) -> (InitialParticles, usize) {
    if scene.bodies.is_empty() {
        return (bed, 0);
    }
    let mut out = InitialParticles::default();
    for b in &scene.bodies {
        out.position.push(b.position);
        out.velocity.push(b.velocity);
        out.angular_velocity.push([0.0; 3]);
        out.radius.push(0.5 * b.diameter);
        out.material.push(material_index(&b.material));
    }
    let mut left_out = 0;
    for i in 0..bed.len() {
        let x = bed.position[i];
        let r = bed.radius[i];
        let inside = scene
            .bodies
            .iter()
            .any(|b| vec3::norm(vec3::sub(x, b.position)) < r + 0.5 * b.diameter);
        if inside {
            left_out += 1;
            continue;
        }
        out.position.push(x);
        out.velocity.push(bed.velocity[i]);
        out.angular_velocity.push(bed.angular_velocity[i]);
        out.radius.push(r);
        out.material.push(bed.material[i]);
    }
    (out, left_out)
}

/// One line per body for `fluidize check`.
pub fn report(bodies: &[BodyPlan], has_fluid: bool) -> String {
    let mut s = String::new();
    for b in bodies {
        let params = match b.model {
            BodyModel::Fictitious => {
                format!("d_fic = {:.4e} m, alpha_fic = {}", b.d_fic, b.alpha_fic)
            }
            BodyModel::Penalization => format!("eta = {:e} s", b.eta),
            BodyModel::BigParticle => "the scene's drag law at the body's diameter".into(),
            BodyModel::Auto => String::new(),
        };
        if has_fluid {
            s.push_str(&format!(
                "body {} (particle id {}, d = {:.4e} m): model {} ({params}); {}\n",
                b.id,
                b.id,
                2.0 * b.radius,
                b.model,
                b.reason
            ));
        } else {
            s.push_str(&format!(
                "body {} (particle id {}, d = {:.4e} m): DEM only, no fluid to exchange momentum with\n",
                b.id, b.id, 2.0 * b.radius
            ));
        }
    }
    s
}
