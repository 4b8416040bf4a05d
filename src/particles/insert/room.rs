//! The room checks made before any particle is allocated: the machine's memory against
//! every group's count ([`check_memory`]), and a group's count against what its region can
//! hold at the group's smallest possible diameter, which double precision must resolve
//! ([`check_room`]). A count of 10^12 is
//! refused here with exit 2, not by an allocation failure.

use crate::machine::{bytes_text, memory_bytes, BYTES_PER_PARTICLE};
use crate::particles::insert::messages::out_of_range;
use crate::particles::insert::placement::{check_fill, lattice_full, lattice_sites};
use crate::scene::validate::{number, vector};
use crate::scene::{Diameter, DiameterDistributionKind, ParticleGroup, Placement, Region};
use crate::scene::{Scene, SceneError};
use std::f64::consts::PI;

/// The most a group's coordinates may span in its smallest diameters: double precision
/// resolves 16 digits, and contacts need the overlaps (1e-3 of a diameter and below) to be
/// resolved with digits to spare.
pub const MAX_REACH_PER_DIAMETER: f64 = 1e12;

/// Refuses groups whose particles together would not fit in the machine's memory, at
/// [`BYTES_PER_PARTICLE`] each; names the largest group.
pub fn check_memory(scene: &Scene) -> Result<(), SceneError> {
    let total: f64 = scene.particles.iter().map(|g| g.count as f64).sum();
    let need = total * BYTES_PER_PARTICLE as f64;
    let have = memory_bytes() as f64;
    if need <= have {
        return Ok(());
    }
    let (index, group) = scene
        .particles
        .iter()
        .enumerate()
        .max_by_key(|(_, g)| g.count)
        .expect("a total above the memory has a group");
    let at_most = (have / BYTES_PER_PARTICLE as f64).floor();
    Err(out_of_range(
        scene,
        format!("particles.{index}.count"),
        group.count.to_string(),
        format!(
            "{total:.0} particles in all would take about {} of memory ({BYTES_PER_PARTICLE} B each), \
             more than this machine's {}: at most {at_most:.0} particles in all",
            bytes_text(need),
            bytes_text(have)
        ),
    ))
}

/// The smallest diameter a group can draw, m (`None`: no positive lower bound is known,
/// an untruncated normal distribution).
fn smallest_diameter(group: &ParticleGroup) -> Option<f64> {
    let d = match group.diameter.as_ref()? {
        Diameter::Fixed(d) => *d,
        Diameter::Distribution(dist) => match dist.distribution {
            DiameterDistributionKind::Uniform => dist.min?,
            DiameterDistributionKind::Normal => dist.min?,
            DiameterDistributionKind::Discrete => dist
                .values
                .iter()
                .zip(&dist.weights)
                .filter(|(_, w)| **w > 0.0)
                .map(|(v, _)| *v)
                .fold(f64::INFINITY, f64::min),
        },
    };
    (d.is_finite() && d > 0.0).then_some(d)
}

/// Refuses a count the region cannot hold even at the group's smallest diameter: above the
/// random fill limit, or above the lattice sites at that diameter (placement's own
/// messages), and a diameter too small for double precision at the region's coordinates.
/// Made before the diameters are drawn; placement checks the drawn sizes exactly.
pub fn check_room(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: &Region,
) -> Result<(), SceneError> {
    let Some(d) = smallest_diameter(group) else {
        return Ok(());
    };
    let size: [f64; 3] = std::array::from_fn(|a| region.max[a] - region.min[a]);
    let reach = (0..3)
        .map(|a| region.min[a].abs().max(region.max[a].abs()).max(size[a]))
        .fold(0.0, f64::max);
    let per_diameter = reach / d;
    if per_diameter.is_nan() || per_diameter > MAX_REACH_PER_DIAMETER {
        return Err(out_of_range(
            scene,
            format!("{key}.diameter"),
            number(d),
            format!(
                "positions reach {} m in the region {} .. {}, {:.3e} diameters: double precision \
                 (16 digits) cannot place or move particles smaller than 1/{MAX_REACH_PER_DIAMETER:e} \
                 of their coordinates; give a diameter of at least {} m",
                number(reach),
                vector(region.min),
                vector(region.max),
                reach / d,
                number(reach / MAX_REACH_PER_DIAMETER)
            ),
        ));
    }
    if size.iter().any(|s| *s < d) {
        // Narrower than a particle: placement says so, by axis.
        return Ok(());
    }
    match group.placement {
        Placement::Random => {
            // A lower bound of the solid: every sphere at the smallest diameter.
            let solid = group.count as f64 * PI / 6.0 * d.powi(3);
            check_fill(scene, key, group, region, solid)
        }
        Placement::Lattice => {
            // An upper bound of the sites: the lattice at the smallest diameter.
            let sites = lattice_sites(region, d);
            let total = sites.iter().fold(1u64, |acc, &n| acc.saturating_mul(n));
            if group.count as u64 <= total {
                Ok(())
            } else {
                Err(lattice_full(scene, key, group, region, d, 0))
            }
        }
    }
}
