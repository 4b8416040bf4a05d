//! Placement of a particle group in its region: random sequential addition (largest
//! first, refused above [`RANDOM_FILL_LIMIT`]) or a simple cubic lattice, each sphere wholly
//! inside the region and clear of every sphere placed before.

use crate::particles::insert::messages::{computed, out_of_range};
use crate::particles::insert::packing::{max_of, Packing};
use crate::particles::insert::rng::Rng;
use crate::scene::validate::{number, vector, AXES};
use crate::scene::{ParticleGroup, Region, Scene, SceneError};
use crate::vec3::{self, Vec3};
use std::f64::consts::PI;

/// Highest solid fraction random placement is asked for. Random sequential addition of
/// equal spheres jams near 0.38 (Feder 1980, J. Theor. Biol. 87, 237; Torquato, *Random
/// Heterogeneous Materials*, 2002, sec. 3.4); above 0.35 it slows to a crawl before that.
pub const RANDOM_FILL_LIMIT: f64 = 0.35;

/// Random placement gives up after this many attempts per requested particle.
pub const ATTEMPTS_PER_PARTICLE: usize = 1000;

/// Lattice spacing over the largest diameter: a small gap, so that lattice neighbours do
/// not start in contact.
pub const LATTICE_GAP_FACTOR: f64 = 1.0001;

fn sphere_volume(diameter: f64) -> f64 {
    PI / 6.0 * diameter.powi(3)
}

fn extent(region: &Region) -> Vec3 {
    vec3::sub(region.max, region.min)
}

/// Refuses a region narrower than the largest diameter on some axis.
fn check_fits(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: &Region,
    largest: f64,
) -> Result<(), SceneError> {
    let size = extent(region);
    match (0..3).find(|&a| size[a] < largest) {
        None => Ok(()),
        Some(a) => Err(out_of_range(
            scene,
            format!("{key}.region"),
            region_text(group, region),
            format!(
                "the region is {} m wide on {}, narrower than the largest diameter {} m; enlarge the region",
                number(size[a]),
                AXES[a],
                number(largest)
            ),
        )),
    }
}

fn region_text(group: &ParticleGroup, region: &Region) -> String {
    let whole = if group.region.is_none() {
        " (the whole domain)"
    } else {
        ""
    };
    format!("{} .. {}{whole}", vector(region.min), vector(region.max))
}

/// Refuses random placement of `solid` m^3 of spheres above [`RANDOM_FILL_LIMIT`] of the
/// region (also before the diameters are drawn, from the smallest, in room.rs).
pub fn check_fill(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: &Region,
    solid: f64,
) -> Result<(), SceneError> {
    let size = extent(region);
    let region_volume = size[0] * size[1] * size[2];
    let fraction = solid / region_volume;
    if fraction > RANDOM_FILL_LIMIT {
        return Err(out_of_range(
            scene,
            format!("{key}.count"),
            group.count.to_string(),
            format!(
                "the region is too small for random placement: {} particles take {} m^3 of solid in \
                 {} m^3 ({}), a solid fraction of {fraction:.3}, above the limit {RANDOM_FILL_LIMIT} \
                 (random sequential addition jams near 0.38: Feder 1980, Torquato 2002); lower {key}.count \
                 to at most {}, enlarge {key}.region, or use placement = \"lattice\"",
                group.count,
                computed(solid),
                computed(region_volume),
                region_text(group, region),
                (group.count as f64 * RANDOM_FILL_LIMIT / fraction).floor() as usize,
            ),
        ));
    }
    Ok(())
}

/// Random sequential addition, largest spheres first, each fully inside the region and
/// clear of every sphere placed before.
pub fn place_random(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: Region,
    mut diameters: Vec<f64>,
    rng: &mut Rng,
    packing: &mut Packing,
) -> Result<(), SceneError> {
    diameters.sort_by(|a, b| b.total_cmp(a));
    check_fits(scene, key, group, &region, max_of(&diameters))?;
    let size = extent(&region);
    let solid: f64 = diameters.iter().map(|&d| sphere_volume(d)).sum();
    check_fill(scene, key, group, &region, solid)?;
    let budget = ATTEMPTS_PER_PARTICLE.saturating_mul(diameters.len());
    let mut attempts = 0;
    for (placed, &d) in diameters.iter().enumerate() {
        let r = 0.5 * d;
        loop {
            if attempts == budget {
                return Err(out_of_range(
                    scene,
                    format!("{key}.count"),
                    group.count.to_string(),
                    format!(
                        "random placement found room for only {placed} of {} particles in {} after {budget} \
                         attempts (other groups' particles take room too); lower {key}.count, enlarge \
                         {key}.region, or use placement = \"lattice\"",
                        group.count,
                        region_text(group, &region)
                    ),
                ));
            }
            attempts += 1;
            let p: Vec3 =
                std::array::from_fn(|a| region.min[a] + r + (size[a] - d) * rng.uniform());
            if packing.overlap(p, r, 0.0).is_none() {
                packing.push(p, r);
                break;
            }
        }
    }
    Ok(())
}

/// A simple cubic lattice at spacing `LATTICE_GAP_FACTOR` times the largest diameter,
/// x fastest, then y, then z, from the region's min corner; sites taken by earlier groups
/// are skipped.
pub fn place_lattice(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: Region,
    diameters: &[f64],
    packing: &mut Packing,
) -> Result<(), SceneError> {
    let largest = max_of(diameters);
    check_fits(scene, key, group, &region, largest)?;
    let r_max = 0.5 * largest;
    let spacing = largest * LATTICE_GAP_FACTOR;
    let sites = lattice_sites(&region, largest);
    let mut next = 0;
    let mut blocked = 0u64;
    'sites: for k in 0..sites[2] {
        for j in 0..sites[1] {
            for i in 0..sites[0] {
                if next == diameters.len() {
                    break 'sites;
                }
                let p: Vec3 =
                    std::array::from_fn(|a| region.min[a] + r_max + [i, j, k][a] as f64 * spacing);
                let r = 0.5 * diameters[next];
                if packing.overlap(p, r, 0.0).is_some() {
                    blocked += 1;
                    continue;
                }
                packing.push(p, r);
                next += 1;
            }
        }
    }
    if next == diameters.len() {
        return Ok(());
    }
    Err(lattice_full(scene, key, group, &region, largest, blocked))
}

/// The sites of a simple cubic lattice of spheres of `largest` diameter on each axis of
/// the region (at least 1: a narrower region is refused before).
pub fn lattice_sites(region: &Region, largest: f64) -> [u64; 3] {
    let size = extent(region);
    let spacing = largest * LATTICE_GAP_FACTOR;
    // Site k's sphere ends at min + 2 r_max + k spacing, which must not pass max.
    std::array::from_fn(|a| (((size[a] - largest) / spacing).floor() as u64).saturating_add(1))
}

/// The refusal of a count above the lattice's sites at `largest` (also before the diameters
/// are drawn, from the smallest, in room.rs), `blocked` of them taken by earlier groups.
pub fn lattice_full(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: &Region,
    largest: f64,
    blocked: u64,
) -> SceneError {
    let sites = lattice_sites(region, largest);
    let total = sites.iter().fold(1u64, |acc, &n| acc.saturating_mul(n));
    let spacing = largest * LATTICE_GAP_FACTOR;
    let taken = if blocked > 0 {
        format!(", {blocked} of them taken by earlier groups' particles")
    } else {
        String::new()
    };
    out_of_range(
        scene,
        format!("{key}.count"),
        group.count.to_string(),
        format!(
            "the region {} holds only {total} lattice sites ({} x {} x {} at spacing {} m){taken}; \
             lower {key}.count to at most {}, or enlarge {key}.region",
            region_text(group, region),
            sites[0],
            sites[1],
            sites[2],
            number(spacing),
            total - blocked
        ),
    )
}
