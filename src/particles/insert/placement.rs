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
    let region_volume = size[0] * size[1] * size[2];
    let solid: f64 = diameters.iter().map(|&d| sphere_volume(d)).sum();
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
                region_text(group, &region),
                (group.count as f64 * RANDOM_FILL_LIMIT / fraction).floor() as usize,
            ),
        ));
    }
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
    let size = extent(&region);
    // Site k's sphere ends at min + 2 r_max + k spacing, which must not pass max.
    let sites: [u64; 3] =
        std::array::from_fn(|a| ((size[a] - largest) / spacing).floor() as u64 + 1);
    let total = sites.iter().fold(1u64, |acc, &n| acc.saturating_mul(n));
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
    let taken = if blocked > 0 {
        format!(", {blocked} of them taken by earlier groups' particles")
    } else {
        String::new()
    };
    Err(out_of_range(
        scene,
        format!("{key}.count"),
        group.count.to_string(),
        format!(
            "the region {} holds only {total} lattice sites ({} x {} x {} at spacing {} m){taken}; \
             lower {key}.count to at most {}, or enlarge {key}.region",
            region_text(group, &region),
            sites[0],
            sites[1],
            sites[2],
            number(spacing),
            total - blocked
        ),
    ))
}

#[cfg(test)]
mod tests {
    use crate::particles::insert::groups::insert_particles;
    use crate::particles::insert::placement::LATTICE_GAP_FACTOR;
    use crate::particles::insert::test_scenes::*;
    use crate::particles::InitialParticles;
    use crate::scene::{ParticleGroup, Region};

    #[test]
    fn lattice_fills_x_first_and_counts_sites() {
        let s = scene(
            "[[particles]]\nmaterial = \"steel\"\ncount = 12\ndiameter = 0.01\nplacement = \"lattice\"\n\
             region = { min = [0.0, 0.0, 0.0], max = [0.03, 0.02, 0.1] }\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 12);
        let spacing = 0.01 * LATTICE_GAP_FACTOR;
        assert_eq!(p.position[0], [0.005, 0.005, 0.005]);
        assert!((p.position[1][0] - (0.005 + spacing)).abs() < 1e-15);
        assert_eq!(p.position[1][1], 0.005);
        assert_no_overlap(&p);
        assert!(
            p.material.iter().all(|&m| m == 1),
            "steel is the second material"
        );

        // 0.03 m fits 2 sites on x (3 would need 0.030002 m), 0.02 m fits 1 on y, 0.1 m fits 9 on z.
        let too_many = s.particles[0].clone();
        let mut s2 = s.clone();
        s2.particles[0] = ParticleGroup {
            count: 19,
            ..too_many
        };
        let e = message(insert_particles(&s2).unwrap_err());
        assert!(e.contains("holds only 18 lattice sites (2 x 1 x 9"), "{e}");
        assert!(e.contains("particles.0.count"), "{e}");
    }

    #[test]
    fn random_placement_is_inside_and_clear() {
        let s = scene(
            "[[particles]]\nmaterial = \"glass\"\ncount = 400\ndiameter = 0.004\n\
             region = { min = [0.0, 0.0, 0.05], max = [0.1, 0.1, 0.1] }\n\
             [[particles]]\nmaterial = \"steel\"\ncount = 300\n\
             diameter = { distribution = \"uniform\", min = 0.002, max = 0.006 }\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 700);
        assert_no_overlap(&p);
        let first = InitialParticles {
            position: p.position[..400].to_vec(),
            radius: p.radius[..400].to_vec(),
            ..Default::default()
        };
        assert_inside(&first, s.particles[0].region.unwrap());
        assert_inside(
            &p,
            Region {
                min: s.domain.min,
                max: s.domain.max,
            },
        );
        assert_eq!(p.velocity.len(), 700);
        assert_eq!(p.angular_velocity.len(), 700);
        assert_eq!(&p.material[..400], &[0; 400][..]);
        assert_eq!(&p.material[400..], &[1; 300][..]);
    }

    #[test]
    fn random_placement_is_reproducible() {
        let group = |seed: u64| {
            format!("[[particles]]\nmaterial = \"glass\"\ncount = 50\ndiameter = 0.005\nseed = {seed}\n")
        };
        let a = insert_particles(&scene(&group(7))).unwrap();
        let b = insert_particles(&scene(&group(7))).unwrap();
        let c = insert_particles(&scene(&group(8))).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.position, c.position);
    }

    #[test]
    fn too_dense_random_placement_is_refused() {
        // 0.1^3 m^3 region; 4000 spheres of 6 mm take 0.452 of it.
        let s = scene("[[particles]]\nmaterial = \"glass\"\ncount = 4000\ndiameter = 0.006\n");
        let e = message(insert_particles(&s).unwrap_err());
        assert!(
            e.contains("particles.0.count") && e.contains("= 4000"),
            "{e}"
        );
        assert!(
            e.contains("solid fraction of 0.452") && e.contains("limit 0.35"),
            "{e}"
        );
    }
}
