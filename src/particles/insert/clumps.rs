//! The insertion of rigid clumps (`[[clumps]]`): each template's mass properties, then its
//! clumps at random non-overlapping positions inside the region, the domain and every wall,
//! with random orientations (Shoemake 1992) or as the template is written; members are
//! appended to the particles, consecutive per clump. The plan holds the result
//! ([`ClumpPlan`]) and `fluidize check` prints it ([`report`]); the native DEM integrates
//! the clumps from it.

use crate::particles::insert::clump_template::{template, Template};
use crate::particles::insert::rng::Rng;
use crate::particles::quaternion::{from_wxyz, rotate, Quat};
use crate::particles::InitialParticles;
use crate::plan::materials::MaterialTable;
use crate::scene::clump::ClumpOrientation;
use crate::scene::{Region, Scene, SceneError, WallSpec};
use crate::vec3::{self, Vec3};
use std::f64::consts::PI;

/// Random placement gives up after this many attempts per requested clump.
pub const ATTEMPTS_PER_CLUMP: usize = 2000;

/// A clump's initial state: which template, where its members are among the particles.
#[derive(Debug, Clone, PartialEq)]
pub struct ClumpInit {
    pub template: usize,
    /// Particle id (= initial index) of its first member; members are consecutive.
    pub first: usize,
    pub position: Vec3,
    pub velocity: Vec3,
    pub orientation: Quat,
    /// Space frame, rad/s.
    pub angular_velocity: Vec3,
}

/// The clumps of a plan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ClumpPlan {
    pub templates: Vec<Template>,
    pub bodies: Vec<ClumpInit>,
}

/// A uniformly random rotation (Shoemake 1992, Graphics Gems III, "Uniform random rotations").
fn random_rotation(rng: &mut Rng) -> Quat {
    let (u1, u2, u3) = (rng.uniform(), rng.uniform(), rng.uniform());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    from_wxyz([
        a * (2.0 * PI * u2).sin(),
        a * (2.0 * PI * u2).cos(),
        b * (2.0 * PI * u3).sin(),
        b * (2.0 * PI * u3).cos(),
    ])
}

/// Whether a sphere is on the particle side of every `[[walls]]` entry.
fn inside_walls(scene: &Scene, p: Vec3, r: f64) -> bool {
    scene.walls.iter().all(|w| match w {
        WallSpec::Plane { point, normal, .. } => {
            vec3::dot(vec3::sub(p, *point), vec3::normalize(*normal)) >= r
        }
        WallSpec::Cylinder {
            point,
            axis,
            radius,
            ..
        } => {
            let a = vec3::normalize(*axis);
            let d = vec3::sub(p, *point);
            let radial = vec3::sub(d, vec3::scale(a, vec3::dot(d, a)));
            vec3::norm(radial) + r <= *radius
        }
    })
}

/// Inserts the clumps of every `[[clumps]]` entry after the particles of `out` (members
/// appended as particles, consecutive per clump), at random non-overlapping positions inside
/// the region, the domain and every wall, with random orientations or as the template is
/// written (`orientation`).
pub fn insert_clumps(
    scene: &Scene,
    out: &mut InitialParticles,
    materials: &MaterialTable,
) -> Result<ClumpPlan, SceneError> {
    let mut plan = ClumpPlan::default();
    for (k, spec) in scene.clumps.iter().enumerate() {
        let key = format!("clumps.{k}");
        let material = materials.index(&spec.material).unwrap_or(0);
        let t = template(spec, material, materials.density[material as usize]);
        let region = spec.region.unwrap_or(Region {
            min: scene.domain.min,
            max: scene.domain.max,
        });
        // Centres where the bounding sphere fits in the region and the domain.
        let lo: Vec3 =
            std::array::from_fn(|a| region.min[a].max(scene.domain.min[a]) + t.bounding_radius);
        let hi: Vec3 =
            std::array::from_fn(|a| region.max[a].min(scene.domain.max[a]) - t.bounding_radius);
        if (0..3).any(|a| lo[a] > hi[a]) {
            return Err(SceneError::OutOfRange {
                file: scene.source.clone(),
                key: format!("{key}.region"),
                value: format!("min {:?} max {:?}", region.min, region.max),
                expected: format!(
                    "a region (within the domain) wider than the clump ({:.4e} m across) on every axis",
                    2.0 * t.bounding_radius
                ),
            });
        }
        let mut rng = Rng::new(spec.seed, 1000 + k as u64);
        let budget = ATTEMPTS_PER_CLUMP * spec.count.max(1);
        let mut placed = 0;
        let mut attempts = 0;
        while placed < spec.count {
            if attempts >= budget {
                return Err(SceneError::OutOfRange {
                    file: scene.source.clone(),
                    key: format!("{key}.count"),
                    value: spec.count.to_string(),
                    expected: format!(
                        "at most the {placed} clumps random placement found room for after \
                         {budget} attempts (inside the region, the domain and the walls, not \
                         overlapping other particles): lower the count or enlarge the region"
                    ),
                });
            }
            attempts += 1;
            let c: Vec3 = std::array::from_fn(|a| lo[a] + rng.uniform() * (hi[a] - lo[a]));
            let q = match spec.orientation {
                ClumpOrientation::Random => random_rotation(&mut rng),
                ClumpOrientation::Template => t.principal,
            };
            let members: Vec<Vec3> = t
                .offsets
                .iter()
                .map(|d| vec3::add(c, rotate(q, *d)))
                .collect();
            let fits = members.iter().zip(&t.radii).all(|(p, r)| {
                inside_walls(scene, *p, *r)
                    && out.position.iter().zip(&out.radius).all(|(x, rx)| {
                        let d = vec3::sub(*p, *x);
                        vec3::dot(d, d) >= (r + rx) * (r + rx)
                    })
            });
            if !fits {
                continue;
            }
            let first = out.len();
            for (p, (d, r)) in members.iter().zip(t.offsets.iter().zip(&t.radii)) {
                out.position.push(*p);
                out.velocity.push(vec3::add(
                    spec.velocity,
                    vec3::cross(spec.angular_velocity, rotate(q, *d)),
                ));
                out.angular_velocity.push(spec.angular_velocity);
                out.radius.push(*r);
                out.material.push(material);
            }
            plan.bodies.push(ClumpInit {
                template: k,
                first,
                position: c,
                velocity: spec.velocity,
                orientation: q,
                angular_velocity: spec.angular_velocity,
            });
            placed += 1;
        }
        plan.templates.push(t);
    }
    Ok(plan)
}

/// The clumps as `fluidize check` prints them: per template its members, mass, principal
/// inertia and the method that gave them, and the model the clumps use.
pub fn report(plan: &ClumpPlan) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    for (k, t) in plan.templates.iter().enumerate() {
        let count = plan.bodies.iter().filter(|b| b.template == k).count();
        let _ = writeln!(
            s,
            "clump `{}`: {count} inserted, {} members (diameters {}), mass {:.4e} kg, principal inertia [{:.4e}, {:.4e}, {:.4e}] kg m^2 ({})",
            t.name,
            t.radii.len(),
            t.radii
                .iter()
                .map(|r| format!("{:.4e}", 2.0 * r))
                .collect::<Vec<_>>()
                .join(", "),
            t.mass,
            t.inertia[0],
            t.inertia[1],
            t.inertia[2],
            t.method
        );
        let _ = writeln!(
            s,
            "  model: rigid clump (why: a [[clumps]] template): contact per member sphere, members of one clump never contact each other, member forces and torques summed to the body; with a fluid, each member is a particle for void fraction and drag"
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::quaternion::rotate_back;

    #[test]
    fn rotations_round_trip() {
        let mut rng = Rng::new(3, 0);
        for _ in 0..10 {
            let q = random_rotation(&mut rng);
            let v = [0.3, -1.2, 2.0];
            let back = rotate_back(q, rotate(q, v));
            assert!(vec3::norm(vec3::sub(back, v)) < 1e-14);
            assert!((vec3::norm(rotate(q, v)) - vec3::norm(v)).abs() < 1e-14);
        }
    }
}
