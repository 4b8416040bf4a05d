//! The contacts of a LIGGGHTS side, from the geometry (its C API and its files export no
//! contact count): a sphere touches a wall or another sphere when they overlap, the same
//! test the native force loops make.

use crate::particles::native::walls;
use crate::particles::{ContactDiagnostics, ParticleId, ParticleState};
use crate::plan::WallGeometry;
use crate::vec3::{self, Vec3};

/// Contacts from the geometry: the particle with id 0 (in whichever row) against every
/// wall and particle; all particle pairs when there are at most `pair_limit` particles.
pub fn contact_diagnostics(
    s: &ParticleState,
    walls: &[WallGeometry],
    periodic: [bool; 3],
    box_length: Vec3,
    pair_limit: usize,
) -> ContactDiagnostics {
    let n = s.len();
    let first =
        s.id.iter()
            .position(|&i| i == ParticleId(0))
            .unwrap_or(usize::MAX);
    let touching = |i: usize, j: usize| -> bool {
        let mut d = vec3::sub(s.position[i], s.position[j]);
        for a in 0..3 {
            if periodic[a] {
                d[a] -= box_length[a] * (d[a] / box_length[a]).round();
            }
        }
        let sum = s.radius[i] + s.radius[j];
        vec3::dot(d, d) < sum * sum
    };
    let wall_contacts = |i: usize| {
        walls
            .iter()
            .filter(|w| walls::contact(w, s.position[i], s.radius[i]).is_some())
            .count()
    };
    let mut active = (0..n).map(wall_contacts).sum::<usize>();
    if n <= pair_limit {
        for i in 0..n {
            for j in i + 1..n {
                if touching(i, j) {
                    active += 1;
                }
            }
        }
    }
    let first_contacts = if first < n {
        wall_contacts(first) + (0..n).filter(|&j| j != first && touching(first, j)).count()
    } else {
        0
    };
    ContactDiagnostics {
        active_contacts: active,
        first_particle_contacts: first_contacts,
        first_particle_index: first,
        elastic_energy: 0.0,
        wall_force: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_from_geometry() {
        let s = ParticleState {
            id: vec![ParticleId(0), ParticleId(1), ParticleId(2)],
            position: vec![[0.0, 0.0, 0.0009], [0.0019, 0.0, 0.0009], [0.5, 0.5, 0.5]],
            velocity: vec![[0.0; 3]; 3],
            angular_velocity: vec![[0.0; 3]; 3],
            radius: vec![0.001; 3],
            mass: vec![1.0; 3],
            inertia: vec![1.0; 3],
            material: vec![0; 3],
        };
        let floor = WallGeometry::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        };
        let d = contact_diagnostics(&s, &[floor], [false; 3], [1.0; 3], 10);
        // 0-floor, 1-floor, 0-1.
        assert_eq!(d.active_contacts, 3);
        assert_eq!(d.first_particle_contacts, 2);
        assert_eq!(d.first_particle_index, 0);
        // Above the pair limit only walls count; the first particle still sees all.
        let d = contact_diagnostics(&s, &[floor], [false; 3], [1.0; 3], 2);
        assert_eq!((d.active_contacts, d.first_particle_contacts), (2, 2));
        // Periodic images touch across the box.
        let mut p = s.clone();
        p.position[1] = [0.999, 0.0, 0.5];
        p.position[0] = [0.0005, 0.0, 0.5];
        let d = contact_diagnostics(&p, &[], [true, false, false], [1.0; 3], 10);
        assert_eq!(d.first_particle_contacts, 1);
    }
}
