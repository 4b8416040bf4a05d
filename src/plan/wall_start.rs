//! Where the particles start against the walls: a cylinder narrower than a particle, a
//! particle whose centre starts behind a plane wall or outside a cylinder, or one that
//! starts overlapping a wall beyond [`OVERLAP_LIMIT`] of its radius (where the run would
//! stop at its first step) is refused, naming the particle group and the wall.

use crate::particles::InitialParticles;
use crate::plan::checked::refuse;
use crate::plan::error::PlanError;
use crate::plan::limits::OVERLAP_LIMIT;
use crate::plan::walls::{Wall, WallGeometry};
use crate::scene::validate::{number, vector};
use crate::scene::Scene;
use crate::vec3::{self, Vec3};

/// What is wrong with one particle against one wall, if anything.
fn problem(wall: &WallGeometry, x: Vec3, r: f64) -> Option<String> {
    let (centre_side, surface_gap) = match *wall {
        WallGeometry::Plane { point, normal } => {
            let dist = vec3::dot(vec3::sub(x, point), normal);
            (
                (dist < 0.0).then(|| format!("its centre is {:.4e} m behind the plane", -dist)),
                dist - r,
            )
        }
        WallGeometry::Cylinder {
            point,
            axis,
            radius,
        } => {
            if radius < r {
                return Some(format!(
                    "the cylinder's radius {} m is smaller than the particle's radius {} m: \
                     the particle cannot fit inside it",
                    number(radius),
                    number(r)
                ));
            }
            let rho = vec3::norm(vec3::from_axis(x, point, axis));
            (
                (rho > radius).then(|| {
                    format!(
                        "its centre is {rho:.4e} m from the axis, outside the radius {} m",
                        number(radius)
                    )
                }),
                radius - rho - r,
            )
        }
    };
    centre_side.or_else(|| {
        (-surface_gap > OVERLAP_LIMIT * r).then(|| {
            format!(
                "it overlaps the wall by {:.4e} m, more than {OVERLAP_LIMIT} of its radius, where a run stops",
                -surface_gap
            )
        })
    })
}

/// The wall's geometry as a message shows it.
fn describe(wall: &Wall) -> String {
    match wall.geometry {
        WallGeometry::Plane { point, normal } => {
            format!(
                "{} (a plane through {} with normal {})",
                wall.label,
                vector(point),
                vector(normal)
            )
        }
        WallGeometry::Cylinder {
            point,
            axis,
            radius,
        } => format!(
            "{} (a cylinder of radius {} m about the axis through {} along {})",
            wall.label,
            number(radius),
            vector(point),
            vector(axis)
        ),
    }
}

/// Refuses the first particle of the bed (rows from `starts[g]` on belong to
/// `particles.g`) that starts behind, outside or deep in a wall.
pub fn check_start(
    scene: &Scene,
    walls: &[Wall],
    bed: &InitialParticles,
    starts: &[usize],
) -> Result<(), PlanError> {
    for wall in walls {
        for i in 0..bed.len() {
            let (x, r) = (bed.position[i], bed.radius[i]);
            let Some(why) = problem(&wall.geometry, x, r) else {
                continue;
            };
            let group = starts.iter().rposition(|&s| s <= i).unwrap_or(0);
            let g = &scene.particles[group];
            let key = if g.file.is_some() {
                format!("particles.{group}.file")
            } else {
                format!("particles.{group}.region")
            };
            let value = match (&g.file, &g.region) {
                (Some(f), _) => format!("{:?}", f.display().to_string()),
                (None, Some(region)) => format!("{} .. {}", vector(region.min), vector(region.max)),
                (None, None) => "(the whole domain)".into(),
            };
            return Err(refuse(
                scene,
                key,
                value,
                format!(
                    "particle {} of particles.{group} (at {}, diameter {} m) starts against {}: {why}; \
                     move the group's particles to the wall's particle side (inside a cylinder, where a plane's normal points) or move the wall",
                    i - starts[group],
                    vector(x),
                    number(2.0 * r),
                    describe(wall)
                ),
            ));
        }
    }
    Ok(())
}
