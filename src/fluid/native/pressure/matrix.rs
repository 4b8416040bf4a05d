//! The matrix of the pressure equation, stored by faces: the diagonal and one coupling per
//! face, with the row visitor every solver and smoother of the folder sweeps with (on all
//! planes or on a range of them, so that pieces of planes run on the fluid's threads).

use crate::fluid::native::par::{Par, PIECE};
use rayon::prelude::*;
use std::ops::Range;

/// The matrix: for every cell the diagonal and the coupling (>= 0) to its neighbour at -1
/// along each axis (wrapped on periodic axes; 0 where there is none). The coupling to the +1
/// neighbour is that neighbour's `low` entry, so each face is stored once.
#[derive(Debug, Clone)]
pub(crate) struct PressureMatrix {
    pub cells: [usize; 3],
    pub periodic: [bool; 3],
    pub diag: Vec<f64>,
    pub low: [Vec<f64>; 3],
}

impl PressureMatrix {
    pub fn new(cells: [usize; 3], periodic: [bool; 3]) -> PressureMatrix {
        let n = cells[0] * cells[1] * cells[2];
        PressureMatrix {
            cells,
            periodic,
            diag: vec![0.0; n],
            low: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        }
    }

    pub fn len(&self) -> usize {
        self.diag.len()
    }

    /// Visits every cell in index order (or reversed) with its six neighbours as (index, coupling);
    /// missing neighbours have coupling 0 (and index equal to the cell).
    #[inline(always)]
    pub(super) fn for_each_row(&self, reverse: bool, f: impl FnMut(usize, [(usize, f64); 6])) {
        self.for_each_row_in(0..self.cells[2], reverse, f);
    }

    /// [`PressureMatrix::for_each_row`] on the cells of the planes (k) `planes` only.
    #[inline(always)]
    pub(super) fn for_each_row_in(
        &self,
        planes: Range<usize>,
        reverse: bool,
        mut f: impl FnMut(usize, [(usize, f64); 6]),
    ) {
        let [nx, ny, nz] = self.cells;
        let [px, py, pz] = self.periodic;
        let [lx, ly, lz] = &self.low;
        let (first, count) = (planes.start, planes.len());
        for kk in 0..count {
            let k = first + if reverse { count - 1 - kk } else { kk };
            for jj in 0..ny {
                let j = if reverse { ny - 1 - jj } else { jj };
                let row = nx * (j + ny * k);
                let ym = if j > 0 {
                    Some(row - nx)
                } else if py && ny > 1 {
                    Some(row + (ny - 1) * nx)
                } else {
                    None
                };
                let yp = if j + 1 < ny {
                    Some(row + nx)
                } else if py && ny > 1 {
                    Some(row - (ny - 1) * nx)
                } else {
                    None
                };
                let plane = nx * ny;
                let zm = if k > 0 {
                    Some(row - plane)
                } else if pz && nz > 1 {
                    Some(row + (nz - 1) * plane)
                } else {
                    None
                };
                let zp = if k + 1 < nz {
                    Some(row + plane)
                } else if pz && nz > 1 {
                    Some(row - (nz - 1) * plane)
                } else {
                    None
                };
                for ii in 0..nx {
                    let i = if reverse { nx - 1 - ii } else { ii };
                    let c = row + i;
                    let xm = if i > 0 {
                        c - 1
                    } else if px && nx > 1 {
                        row + nx - 1
                    } else {
                        c
                    };
                    let xp = if i + 1 < nx {
                        c + 1
                    } else if px && nx > 1 {
                        row
                    } else {
                        c
                    };
                    let wxm = if xm != c { lx[c] } else { 0.0 };
                    let wxp = if xp != c { lx[xp] } else { 0.0 };
                    let (ym_c, wym) = match ym {
                        Some(r) => (r + i, ly[c]),
                        None => (c, 0.0),
                    };
                    let (yp_c, wyp) = match yp {
                        Some(r) => (r + i, ly[r + i]),
                        None => (c, 0.0),
                    };
                    let (zm_c, wzm) = match zm {
                        Some(r) => (r + i, lz[c]),
                        None => (c, 0.0),
                    };
                    let (zp_c, wzp) = match zp {
                        Some(r) => (r + i, lz[r + i]),
                        None => (c, 0.0),
                    };
                    f(
                        c,
                        [
                            (xm, wxm),
                            (xp, wxp),
                            (ym_c, wym),
                            (yp_c, wyp),
                            (zm_c, wzm),
                            (zp_c, wzp),
                        ],
                    );
                }
            }
        }
    }

    /// Cells per plane.
    pub fn plane(&self) -> usize {
        self.cells[0] * self.cells[1]
    }

    /// Planes per piece of an element-wise loop (about [`PIECE`] cells).
    pub fn planes_per_piece(&self) -> usize {
        (PIECE / self.plane().max(1)).max(1)
    }

    /// `f(planes, y)` on pieces of whole planes of the cell vector `y` (`y` of those planes).
    pub fn for_plane_pieces(
        &self,
        par: Par,
        y: &mut [f64],
        f: impl Fn(Range<usize>, &mut [f64]) + Sync + Send,
    ) {
        let (plane, per, nz) = (self.plane(), self.planes_per_piece(), self.cells[2]);
        let chunk = plane * per;
        if par != Par::SEQUENTIAL && nz > per {
            y.par_chunks_mut(chunk).enumerate().for_each(|(p, y)| {
                f(p * per..((p + 1) * per).min(nz), y);
            });
        } else {
            for (p, y) in y.chunks_mut(chunk).enumerate() {
                f(p * per..((p + 1) * per).min(nz), y);
            }
        }
    }

    /// y = A x.
    #[cfg(test)]
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.apply_par(Par::SEQUENTIAL, x, y);
    }

    /// y = A x, on pieces of planes.
    pub fn apply_par(&self, par: Par, x: &[f64], y: &mut [f64]) {
        let diag = &self.diag;
        let plane = self.plane();
        self.for_plane_pieces(par, y, |planes, y| {
            let offset = planes.start * plane;
            self.for_each_row_in(planes, false, |c, nb| {
                let mut s = diag[c] * x[c];
                for (n, w) in nb {
                    s -= w * x[n];
                }
                y[c - offset] = s;
            });
        });
    }
}
