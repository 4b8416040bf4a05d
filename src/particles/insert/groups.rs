//! The particle groups of a scene (`[[particles]]`), inserted in order, each from a file or
//! placed in its region with its sizes, velocity, spin and material; groups never overlap.

use crate::particles::insert::file::read_file;
use crate::particles::insert::messages::out_of_range;
use crate::particles::insert::packing::{max_of, Packing};
use crate::particles::insert::placement::{place_lattice, place_random};
use crate::particles::insert::rng::Rng;
use crate::particles::insert::room::{check_memory, check_room};
use crate::particles::insert::sizes::draw_diameters;
use crate::particles::InitialParticles;
use crate::scene::{Placement, Region, Scene, SceneError};

/// Inserts every group of the scene, in order. Errors name the group's keys.
pub fn insert_particles(scene: &Scene) -> Result<InitialParticles, SceneError> {
    insert_groups(scene).map(|(particles, _)| particles)
}

/// As [`insert_particles`], with the first row of each group (for messages naming a
/// group).
pub fn insert_groups(scene: &Scene) -> Result<(InitialParticles, Vec<usize>), SceneError> {
    check_memory(scene)?;
    let mut out = InitialParticles::default();
    let mut group_starts = Vec::with_capacity(scene.particles.len());
    for (index, group) in scene.particles.iter().enumerate() {
        let key = format!("particles.{index}");
        let material = material_index(scene, &key, &group.material)?;
        let start = out.len();
        group_starts.push(start);
        match &group.file {
            Some(file) => read_file(scene, &key, file, group, &group_starts, &mut out)?,
            None => {
                let region = group.region.unwrap_or(Region {
                    min: scene.domain.min,
                    max: scene.domain.max,
                });
                check_room(scene, &key, group, &region)?;
                let mut rng = Rng::new(group.seed, index as u64);
                let diameters = draw_diameters(scene, &key, group, &mut rng)?;
                let mut packing = Packing::new(&mut out, max_of(&diameters));
                match group.placement {
                    Placement::Random => place_random(
                        scene,
                        &key,
                        group,
                        region,
                        diameters,
                        &mut rng,
                        &mut packing,
                    )?,
                    Placement::Lattice => {
                        place_lattice(scene, &key, group, region, &diameters, &mut packing)?
                    }
                }
                let n = out.len();
                out.velocity.resize(n, group.velocity);
            }
        }
        let n = out.len();
        out.angular_velocity.resize(n, group.angular_velocity);
        out.material.resize(n, material);
    }
    Ok((out, group_starts))
}

/// Index of a material in the scene's (alphabetical) `materials` order.
fn material_index(scene: &Scene, key: &str, name: &str) -> Result<u16, SceneError> {
    let names: Vec<&str> = scene.materials.keys().map(String::as_str).collect();
    let bad = |expected: String| {
        out_of_range(
            scene,
            format!("{key}.material"),
            format!("{name:?}"),
            expected,
        )
    };
    let index = names.iter().position(|n| *n == name).ok_or_else(|| {
        bad(format!(
            "no material of that name; valid names: {}",
            names.join(", ")
        ))
    })?;
    u16::try_from(index).map_err(|_| {
        bad(format!(
            "at most {} materials are supported",
            u16::MAX as usize + 1
        ))
    })
}
