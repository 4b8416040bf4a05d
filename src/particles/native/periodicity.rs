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
                // Most pairs are within half a box: round(q) is then 0 and the libm call
                // (not inlined on baseline x86-64) is skipped, with the same result.
                let q = d[k] / l;
                if q.abs() >= 0.5 {
                    d[k] -= l * q.round();
                }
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
                let t = x[k] - self.min[k];
                // Inside the box rem_euclid returns t itself: skip its fmod there.
                let mut r = if (0.0..l).contains(&t) {
                    t
                } else {
                    t.rem_euclid(l)
                };
                if r >= l {
                    r -= l;
                }
                x[k] = self.min[k] + r;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_paths_give_the_bits_of_the_plain_formulas() {
        let p = Periodicity {
            periodic: [true, true, false],
            min: [-0.013, 0.1, 0.0],
            length: [0.036, 0.0254, 1.0],
        };
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let a: Vec3 = std::array::from_fn(|k| p.min[k] + (3.0 * next() - 1.0) * p.length[k]);
            let b: Vec3 = std::array::from_fn(|k| p.min[k] + (3.0 * next() - 1.0) * p.length[k]);
            let d = p.displacement(a, b);
            let mut x = a;
            p.wrap(&mut x);
            for k in 0..3 {
                let mut plain = a[k] - b[k];
                let mut xk = a[k];
                if p.periodic[k] {
                    let l = p.length[k];
                    plain -= l * (plain / l).round();
                    let mut r = (a[k] - p.min[k]).rem_euclid(l);
                    if r >= l {
                        r -= l;
                    }
                    xk = p.min[k] + r;
                }
                assert_eq!(d[k].to_bits(), plain.to_bits(), "displacement {a:?} {b:?}");
                assert_eq!(x[k].to_bits(), xk.to_bits(), "wrap {a:?}");
            }
        }
    }
}
