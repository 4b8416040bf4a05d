//! The periodic geometry of the native DEM: which axes wrap and the box, the
//! minimum-image displacement and the wrap of a position back into the box.

use crate::vec3::{self, Vec3};

/// The periodic geometry: which axes wrap, and the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodicity {
    pub periodic: [bool; 3],
    pub min: Vec3,
    pub length: Vec3,
}

impl Periodicity {
    /// The minimum-image displacement `a - b`.
    #[inline(always)]
    pub fn displacement(&self, a: Vec3, b: Vec3) -> Vec3 {
        let mut d = vec3::sub(a, b);
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.length[k];
                d[k] -= l * (d[k] / l).round();
            }
        }
        d
    }

    /// Whether any axis wraps.
    pub fn any(&self) -> bool {
        self.periodic.iter().any(|p| *p)
    }

    /// Maps a position back into the box along periodic axes.
    #[inline(always)]
    pub fn wrap(&self, x: &mut Vec3) {
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.length[k];
                let mut r = (x[k] - self.min[k]).rem_euclid(l);
                if r >= l {
                    r -= l;
                }
                x[k] = self.min[k] + r;
            }
        }
    }
}
