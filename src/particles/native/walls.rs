//! Particle-wall geometry of the native DEM: the overlap and contact normal of a sphere
//! with a plane or with the inside of a cylinder, and the particle-wall candidates with
//! their contact histories.

use crate::plan::walls::WallGeometry;
use crate::vec3::{self, Vec3};

/// The overlap (m, > 0) and the unit normal from the wall to the sphere's centre, if the
/// sphere at `x` with radius `r` touches the wall.
#[inline(always)]
pub fn contact(wall: &WallGeometry, x: Vec3, r: f64) -> Option<(f64, Vec3)> {
    match *wall {
        WallGeometry::Plane { point, normal } => {
            let dist = vec3::dot(vec3::sub(x, point), normal);
            let overlap = r - dist;
            (overlap > 0.0).then_some((overlap, normal))
        }
        WallGeometry::Cylinder {
            point,
            axis,
            radius,
        } => {
            let radial = vec3::from_axis(x, point, axis);
            let rho = vec3::norm(radial);
            let overlap = r - (radius - rho);
            if overlap <= 0.0 {
                return None;
            }
            if rho == 0.0 {
                // On the axis every radial direction is as near, and the overlap r - radius
                // is positive only for a sphere wider than the cylinder, which the plan
                // refuses (plan::wall_start). Should one get here (a restart, a file) the
                // wall pushes along a fixed direction perpendicular to the axis instead of
                // being ignored.
                return Some((overlap, across(axis)));
            }
            Some((overlap, vec3::scale(radial, -1.0 / rho)))
        }
    }
}

/// A unit vector perpendicular to the unit `axis`: its cross product with the coordinate
/// axis least aligned with it.
fn across(axis: Vec3) -> Vec3 {
    let a = axis.map(f64::abs);
    let k = if a[0] <= a[1] && a[0] <= a[2] {
        0
    } else if a[1] <= a[2] {
        1
    } else {
        2
    };
    let mut e = [0.0; 3];
    e[k] = 1.0;
    vec3::normalize(vec3::cross(axis, e))
}

/// Signed distance from the sphere's surface to the wall (negative when overlapping), m.
pub fn gap(wall: &WallGeometry, x: Vec3, r: f64) -> f64 {
    match *wall {
        WallGeometry::Plane { point, normal } => vec3::dot(vec3::sub(x, point), normal) - r,
        WallGeometry::Cylinder {
            point,
            axis,
            radius,
        } => radius - vec3::norm(vec3::from_axis(x, point, axis)) - r,
    }
}

/// The particle-wall candidates: every (particle, wall) closer than the skin at the last
/// neighbour build, ascending by particle then wall, with their contact histories (empty
/// when the plan has no friction / EPSD rolling). Between builds no particle moves more
/// than half the skin, so no other pair can touch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WallList {
    pub particle: Vec<u32>,
    pub wall: Vec<u16>,
    pub shear: Vec<Vec3>,
    pub roll: Vec<Vec3>,
}

impl WallList {
    /// Rebuilds the candidates, carrying the histories of pairs that stay.
    pub fn rebuild(
        &mut self,
        walls: &[WallGeometry],
        x: &[Vec3],
        r: &[f64],
        skin: f64,
        shear: bool,
        roll: bool,
    ) {
        let mut particle = Vec::new();
        let mut wall = Vec::new();
        for i in 0..x.len() {
            for (k, w) in walls.iter().enumerate() {
                if gap(w, x[i], r[i]) < skin {
                    particle.push(i as u32);
                    wall.push(k as u16);
                }
            }
        }
        let carry = |old: &[Vec3]| -> Vec<Vec3> {
            let mut out = vec![[0.0; 3]; particle.len()];
            let mut k = 0;
            for e in 0..particle.len() {
                let key = (particle[e], wall[e]);
                while k < self.particle.len() && (self.particle[k], self.wall[k]) < key {
                    k += 1;
                }
                if k < self.particle.len()
                    && (self.particle[k], self.wall[k]) == key
                    && k < old.len()
                {
                    out[e] = old[k];
                }
            }
            out
        };
        let new_shear = if shear {
            carry(&self.shear)
        } else {
            Vec::new()
        };
        let new_roll = if roll { carry(&self.roll) } else { Vec::new() };
        *self = WallList {
            particle,
            wall,
            shear: new_shear,
            roll: new_roll,
        };
    }

    /// Drops the entries of removed particles and renumbers the rest (`u32::MAX`: removed).
    pub fn remap(&mut self, new_index: &[u32]) {
        let keep: Vec<bool> = self
            .particle
            .iter()
            .map(|p| new_index[*p as usize] != u32::MAX)
            .collect();
        let filter = |v: &[Vec3]| -> Vec<Vec3> {
            v.iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(h, _)| *h)
                .collect()
        };
        self.shear = filter(&self.shear);
        self.roll = filter(&self.roll);
        self.wall = self
            .wall
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(w, _)| *w)
            .collect();
        self.particle = self
            .particle
            .iter()
            .filter(|p| new_index[**p as usize] != u32::MAX)
            .map(|p| new_index[*p as usize])
            .collect();
    }

    /// Renumbers the particles (`new_index[old] = new`, none removed), re-sorting entries.
    pub fn renumber(&mut self, new_index: &[u32]) {
        let mut order: Vec<usize> = (0..self.particle.len()).collect();
        order.sort_unstable_by_key(|&e| (new_index[self.particle[e] as usize], self.wall[e]));
        let pick = |v: &[Vec3]| -> Vec<Vec3> {
            if v.is_empty() {
                Vec::new()
            } else {
                order.iter().map(|&e| v[e]).collect()
            }
        };
        self.shear = pick(&self.shear);
        self.roll = pick(&self.roll);
        self.wall = order.iter().map(|&e| self.wall[e]).collect();
        self.particle = order
            .iter()
            .map(|&e| new_index[self.particle[e] as usize])
            .collect();
    }

    pub fn len(&self) -> usize {
        self.particle.len()
    }
    pub fn is_empty(&self) -> bool {
        self.particle.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_contact() {
        let w = WallGeometry::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        };
        assert!(contact(&w, [0.0, 0.0, 0.2], 0.1).is_none());
        let (d, n) = contact(&w, [1.0, 2.0, 0.09], 0.1).unwrap();
        assert!((d - 0.01).abs() < 1e-15);
        assert_eq!(n, [0.0, 0.0, 1.0]);
    }

    #[test]
    fn cylinder_contact_points_inward() {
        let w = WallGeometry::Cylinder {
            point: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            radius: 1.0,
        };
        assert!(contact(&w, [0.5, 0.0, 3.0], 0.1).is_none());
        let (d, n) = contact(&w, [0.95, 0.0, 3.0], 0.1).unwrap();
        assert!((d - 0.05).abs() < 1e-12);
        assert!((n[0] + 1.0).abs() < 1e-15);
        assert!((gap(&w, [0.5, 0.0, 0.0], 0.1) - 0.4).abs() < 1e-15);
    }

    #[test]
    fn a_sphere_on_the_axis_of_a_narrower_cylinder_is_pushed_not_ignored() {
        let axis = vec3::normalize([1.0, 1.0, 1.0]);
        let w = WallGeometry::Cylinder {
            point: [0.0; 3],
            axis,
            radius: 0.001,
        };
        // Exactly on the axis (its point): rho = 0.
        let (d, n) = contact(&w, [0.0; 3], 0.005).unwrap();
        assert!((d - 0.004).abs() < 1e-15);
        assert!((vec3::norm(n) - 1.0).abs() < 1e-15);
        assert!(vec3::dot(n, axis).abs() < 1e-15);
        // Wide enough: no contact on the axis.
        let wide = WallGeometry::Cylinder {
            point: [0.0; 3],
            axis,
            radius: 0.01,
        };
        assert!(contact(&wide, [0.0; 3], 0.005).is_none());
    }
}
