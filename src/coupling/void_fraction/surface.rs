//! The void fraction the particles of a bed's surface cell see (`coupling.bed_surface`): the
//! cell's solid resolved along gravity, so that the particles below a bed surface that cuts a
//! cell see the bed's packing, not the cell's average over the bed and the empty part above
//! it (and those above a gap the layer's, not the average with the gap). The fluid keeps the
//! cell's own void fraction (its volume balance); only the particles' drag is resolved.
//!
//! Per cell of the box grid, along the grid axis of gravity ("up" against it): the solid
//! volume of the particles whose centres lie in the cell's column and its first moment along
//! up, integrated exactly over each sphere's slabs ([`SolidColumns::fill`]), give the height of
//! the solid's centroid in the cell, zeta (0 at the cell's bottom, 1 at its top). A cell
//! whose solid sits low (zeta < 1/2) under an emptier cell is filled from its bottom to
//! h = 2 zeta (the bed continues below it: a surface); one whose solid sits high over an
//! emptier cell below is filled from its top down to 1 - h, h = 2 (1 - zeta) (the bottom of a
//! layer over a gap). The particles there see phi_c / h instead of phi_c, the cell's solid
//! fraction over the height the solid fills. How much of this applies grows with the
//! contrast to the emptier neighbour: fully when it is empty, not at all when its solid
//! fraction is half the cell's or more ([`CONTRAST`]), so cells inside a bed, in a dilute
//! suspension or in a smooth gradient keep their own void fraction, and a cell's value does
//! not jump as particles move. This is the first moment of the vertical solid distribution
//! (centroid-based interface reconstruction, as VOF's for a planar interface in one cell:
//! Hirt & Nichols, J. Comput. Phys. 39, 1981); no sub-cell noise enters the bulk.
//!
//! The particles' drag then uses this void fraction and the interstitial velocity the
//! fluid's superficial velocity gives there (the coupler: u_p = (eps_cell / eps_p) u_cell),
//! and hands the fluid exactly minus that drag.

use crate::grid::Grid;
use crate::scene::names::{named_enum, unknown_name_message};
use crate::vec3::Vec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

named_enum!(
    /// The void fraction the particles of a bed's surface cell see.
    BedSurface, "bed surface model", default = Cell, {
        /// The cell's own (the void-fraction model's) value (default).
        Cell => "cell",
        /// The cell's solid resolved along gravity (module doc).
        Resolved => "resolved",
    }
);

/// Above this ratio of the emptier neighbour's solid fraction to the cell's, the cell is
/// taken as uniform; at 0 (an empty neighbour) it is resolved fully; linear in between.
pub const CONTRAST: f64 = 0.5;

/// The grid axis gravity lies along and the sign of "up" along it (+1: up is +axis), if
/// gravity lies along an axis.
pub fn gravity_axis(gravity: Vec3) -> Option<(usize, f64)> {
    let n = (gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2]).sqrt();
    if n == 0.0 {
        return None;
    }
    (0..3)
        .find(|&a| (0..3).all(|b| b == a || gravity[b].abs() <= 1e-12 * n))
        .map(|a| (a, -gravity[a].signum()))
}

/// Volume (m^3) and first moment about the plane z = 0 (m^4) of a sphere of radius `r`
/// centred at `zc` between the planes `z1 < z2` (clipped to the sphere):
/// int pi (r^2 - (z - zc)^2) dz and int pi (r^2 - (z - zc)^2) z dz.
pub fn sphere_slab(zc: f64, r: f64, z1: f64, z2: f64) -> (f64, f64) {
    let a = (z1 - zc).max(-r);
    let b = (z2 - zc).min(r);
    if b <= a {
        return (0.0, 0.0);
    }
    // In s = z - zc: V = pi [r^2 s - s^3 / 3], M = zc V + pi [r^2 s^2 / 2 - s^4 / 4].
    let v = PI * (r * r * (b - a) - (b * b * b - a * a * a) / 3.0);
    let m1 = PI * (r * r * (b * b - a * a) / 2.0 - (b.powi(4) - a.powi(4)) / 4.0);
    (v, zc * v + m1)
}

/// Per cell of the box grid, the solid of the particles whose centres lie in its column,
/// resolved along gravity's axis: its volume and its first moment (module doc).
#[derive(Debug, Clone, Default)]
pub struct SolidColumns {
    /// The grid axis gravity lies along and the sign of up along it (+1: up is +axis).
    pub axis: usize,
    pub up: f64,
    /// Per cell: the solid volume (m^3) and its first moment along `axis` about the cell's
    /// bottom plane, in units of the cell height (m^3).
    pub volume: Vec<f64>,
    pub moment: Vec<f64>,
}

impl SolidColumns {
    /// Empty columns along gravity's axis, or none if gravity is not along an axis.
    pub fn along(gravity: Vec3) -> Option<SolidColumns> {
        gravity_axis(gravity).map(|(axis, up)| SolidColumns {
            axis,
            up,
            ..SolidColumns::default()
        })
    }

    /// Fill the columns from the particles: per cell the sum of int A(z) dz and
    /// int A(z) (z - z_lo) / dz dz over the cell's height (z_lo its bottom) of every sphere
    /// whose centre lies in the cell's column. Particles whose centre is outside the grid
    /// are left out.
    pub fn fill(&mut self, grid: &Grid, positions: &[Vec3], radii: &[f64]) {
        let axis = self.axis;
        self.volume.clear();
        self.volume.resize(grid.len(), 0.0);
        self.moment.clear();
        self.moment.resize(grid.len(), 0.0);
        let h = grid.spacing[axis];
        let n = grid.cells[axis];
        for (x, &r) in positions.iter().zip(radii) {
            if r <= 0.0 {
                continue;
            }
            let Some(c) = grid.locate(*x) else {
                continue;
            };
            let mut ijk = grid.ijk(c.0 as usize);
            let z = x[axis] - grid.min[axis];
            let lo = ((z - r) / h).floor().max(0.0) as usize;
            let hi = (((z + r) / h).floor() as usize).min(n - 1);
            for k in lo..=hi {
                let z_lo = k as f64 * h;
                let (v, m) = sphere_slab(z, r, z_lo, z_lo + h);
                if v <= 0.0 {
                    continue;
                }
                ijk[axis] = k;
                let cell = grid.index(ijk[0], ijk[1], ijk[2]);
                self.volume[cell] += v;
                self.moment[cell] += (m - z_lo * v) / h;
            }
        }
    }

    /// The void fraction the particles of each cell see (module doc), from the cells' void
    /// fraction `eps` and the filled columns; clamped below at `min_eps`.
    pub fn void_fraction_seen(&self, grid: &Grid, eps: &[f64], min_eps: f64, out: &mut Vec<f64>) {
        let (axis, up) = (self.axis, self.up);
        out.clear();
        out.extend_from_slice(eps);
        for c in 0..grid.len() {
            let phi = 1.0 - eps[c];
            if phi <= 0.0 || self.volume[c] <= 0.0 {
                continue;
            }
            let ijk = grid.ijk(c);
            let neighbour = |step: i64| -> Option<f64> {
                let mut nb = ijk;
                nb[axis] = grid.axis_index(axis, ijk[axis] as i64 + step)?;
                Some(1.0 - eps[grid.index(nb[0], nb[1], nb[2])])
            };
            // Centroid height over the cell in the up direction.
            let zeta_axis = self.moment[c] / self.volume[c];
            let zeta = if up > 0.0 { zeta_axis } else { 1.0 - zeta_axis };
            let (step_up, step_down) = if up > 0.0 { (1, -1) } else { (-1, 1) };
            let weight = |nb: Option<f64>| match nb {
                Some(p) => (1.0 - p / (CONTRAST * phi)).clamp(0.0, 1.0),
                None => 0.0,
            };
            let filled = if zeta < 0.5 {
                // Solid low: a surface if the cell above is emptier.
                let s = weight(neighbour(step_up));
                1.0 - s * (1.0 - 2.0 * zeta)
            } else {
                // Solid high: the bottom of a layer if the cell below is emptier.
                let s = weight(neighbour(step_down));
                1.0 - s * (1.0 - 2.0 * (1.0 - zeta))
            };
            if filled < 1.0 {
                out[c] = (1.0 - phi / filled.max(f64::MIN_POSITIVE)).max(min_eps);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_slabs_add_up_to_the_sphere_and_its_centre() {
        let (r, zc) = (0.3, 1.1);
        let (v, m) = sphere_slab(zc, r, 0.0, 2.0);
        assert!((v - 4.0 / 3.0 * PI * r.powi(3)).abs() < 1e-15);
        assert!((m / v - zc).abs() < 1e-14);
        let (a, ma) = sphere_slab(zc, r, 0.0, 1.0);
        let (b, mb) = sphere_slab(zc, r, 1.0, 2.0);
        assert!((a + b - v).abs() < 1e-15 && (ma + mb - m).abs() < 1e-15);
        assert!(a < b, "most of the sphere is above 1.0");
    }

    #[test]
    fn a_half_filled_surface_cell_sees_the_packing_below() {
        // A column of 3 cells of height 1: the bottom one full at phi 0.6, the middle one
        // filled to half its height (phi_c 0.3, centroid 0.25), the top one empty.
        let grid = Grid::new([0.0; 3], [1.0, 1.0, 3.0], [1, 1, 3], [false; 3]);
        let eps = [0.4, 0.7, 1.0];
        let mut columns = SolidColumns {
            axis: 2,
            up: 1.0,
            volume: vec![0.6, 0.3, 0.0],
            moment: vec![0.3, 0.3 * 0.25, 0.0],
        };
        let mut out = Vec::new();
        columns.void_fraction_seen(&grid, &eps, 0.1, &mut out);
        assert_eq!(out[0], 0.4, "inside the bed: its own");
        assert!((out[1] - 0.4).abs() < 1e-12, "{out:?}");
        assert_eq!(out[2], 1.0);
        // Gravity the other way: the same cell is then the bottom of a hanging layer only
        // if the cell on its (new) underside is emptier: it is not (0.6), so it stays.
        columns.up = -1.0;
        columns.moment = vec![0.3, 0.3 * 0.75, 0.0];
        columns.void_fraction_seen(&grid, &eps, 0.1, &mut out);
        assert!((out[1] - 0.7).abs() < 1e-12, "{out:?}");
    }

    #[test]
    fn cells_in_a_uniform_bed_or_a_gradient_keep_their_value() {
        let grid = Grid::new([0.0; 3], [1.0, 1.0, 3.0], [1, 1, 3], [false; 3]);
        // A smooth gradient (0.5, 0.4, 0.3): neighbours above half the cell's: no change.
        let eps = [0.5, 0.6, 0.7];
        let columns = SolidColumns {
            axis: 2,
            up: 1.0,
            volume: vec![0.5, 0.4, 0.3],
            moment: vec![0.2, 0.18, 0.13],
        };
        let mut out = Vec::new();
        columns.void_fraction_seen(&grid, &eps, 0.1, &mut out);
        assert_eq!(out, eps.to_vec());
    }

    #[test]
    fn gravity_axis_and_up() {
        assert_eq!(gravity_axis([0.0, 0.0, -9.81]), Some((2, 1.0)));
        assert_eq!(gravity_axis([0.0, 2.0, 0.0]), Some((1, -1.0)));
        assert_eq!(gravity_axis([1.0, 0.0, -9.81]), None);
        assert_eq!(gravity_axis([0.0; 3]), None);
    }
}
