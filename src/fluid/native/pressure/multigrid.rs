//! The geometric multigrid preconditioner of the pressure solve: one V-cycle per CG
//! iteration, on a hierarchy of grids each of which merges 2 x 2 x 2 cells of the one below
//! (2 x 2 on a grid one cell thick, pairs on a line: only the axes with more than one cell
//! are coarsened; an odd count leaves a last aggregate one cell wide; a periodic axis stays
//! periodic), down to at most [`COARSEST`] cells, which are solved directly (dense Cholesky).
//!
//! The cycle, after Trottenberg, Oosterlee & Schueller, "Multigrid" (Academic Press, 2001):
//! on each level from a zero guess [`SWEEPS`] forward Gauss-Seidel sweeps, the residual
//! summed over each aggregate into the next level's right-hand side (restriction R = P^T,
//! P the piecewise-constant prolongation), the coarse correction added back by P, then as
//! many backward sweeps. Backward after forward sweeps and R = P^T make the cycle a
//! symmetric positive definite operator, so it can precondition CG (TOS 2001; Briggs,
//! Henson & McCormick, "A Multigrid Tutorial", 2nd ed., SIAM 2000). Piecewise-constant
//! transfers are too crude for a stand-alone V-cycle on a second-order equation (the orders
//! of P and R must sum to more than 2, TOS 2001); inside CG they cost a few iterations, not
//! robustness, and they keep the coarse operators 7-point, which higher-order transfers
//! would not (27 points on every coarse level).
//!
//! The coarse operators are rediscretised from the fine face coefficients: the coupling of
//! two coarse cells is the sum of the couplings W_f of the fine faces between them (what
//! the Galerkin product P^T A P gives with piecewise-constant P, and what conserves the
//! flux through the coarse face with the fine coefficients, jumps included), halved when
//! the axis was coarsened, since the coarse cell centres are twice as far apart as the fine
//! ones across that face; the fixed-pressure (outlet) part of the diagonal,
//! A_cc - sum_f W_f, is summed and halved alike (the face is twice as far from the coarse
//! centre). This is the 7-point operator a discretisation on the coarse grid gives for
//! uniform coefficients; the plain Galerkin product with piecewise-constant P is that same
//! operator without the halving, twice too stiff per level, which makes the coarse
//! corrections too small (Braess, "Towards algebraic multigrid for elliptic problems of
//! second order", Computing 55, 1995, who scales the correction instead). Measured in
//! `tests.rs` on a bed-like matrix (coefficients 1e-3 below 40 % of the height, 1 above,
//! times a random factor within a decade), CG iterations to 1e-12 from 12^3 to 48^3 cells:
//! with one sweep each way 25 -> 31 with the halving, 23 -> 46 without it; with two sweeps
//! (the choice: fewer passes over the grid in all) 15 -> 17. The coarse
//! levels keep the fine one's structure ([`PressureMatrix`]), so one smoother serves every
//! level.
//!
//! Threads (`par`): the smoother sweeps a level of at least [`par::SLABS_FROM`] cells and 16
//! planes in slabs of [`par::SLAB`] planes (k), even slabs first, then odd ones (each slab in
//! index order; backward: the reverse), so that the slabs of one colour run at once; smaller
//! levels keep the lexicographic sweep. The ordering depends on the grid only, so the cycle
//! is the same for any thread count; it is still a forward sweep whose backward one is its
//! adjoint, so the cycle stays symmetric (test). The restriction runs on pieces of coarse
//! planes (each coarse cell summed over its members in index order, as one pass would),
//! the prolongation on pieces of fine planes.
//!
//! Cells without any coupling (solid cells, identity rows) are solved exactly by the
//! smoother and left out of the aggregates. The singular matrix of a closed domain (the
//! constants) needs nothing: the coarse operators stay singular on their constants, and the
//! dense factorisation pins the unknown whose pivot vanishes (one per closed component) to
//! 0, a symmetric semi-definite inverse on the coarsest level; the caller restores the mean.

use super::matrix::PressureMatrix;
use crate::fluid::native::par::{self, Par, SharedMut};

/// Gauss-Seidel sweeps before (forward) and after (backward) the coarse correction.
pub(super) const SWEEPS: usize = 2;

/// The coarsest level has at most this many cells.
pub(super) const COARSEST: usize = 100;

/// The scale of the summed fine coefficients on a coarsened axis (see the module doc).
const COARSE_SCALE: f64 = 0.5;

/// Fine cells left out of the aggregates.
const NONE: u32 = u32::MAX;

/// A pivot below this fraction of its diagonal is a null direction of the coarsest level.
const PIVOT_TOLERANCE: f64 = 1e-10;

/// The hierarchy for the current matrix, and the vectors of the cycle.
#[derive(Debug, Clone, Default)]
pub(super) struct Multigrid {
    /// Levels 1.. (level 0 is the caller's matrix).
    coarse: Vec<PressureMatrix>,
    /// `map[l][c]`: the cell of level l + 1 that cell c of level l belongs to.
    map: Vec<Vec<u32>>,
    /// 1 / diagonal of every level (index l).
    inv_diag: Vec<Vec<f64>>,
    /// Corrections and right-hand sides of levels 1.. (index l - 1).
    x: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    /// The coarsest level's factor.
    dense: Dense,
    /// How the cycle's loops run (the result is the same either way).
    pub par: Par,
}

/// The coarser grid's cell counts, and which axes were halved; None when no axis has two
/// cells.
fn coarser(cells: [usize; 3]) -> Option<([usize; 3], [bool; 3])> {
    let halve = cells.map(|n| n > 1);
    if !halve.iter().any(|h| *h) {
        return None;
    }
    Some((cells.map(|n| n.div_ceil(2)), halve))
}

/// The cell counts of every level from `cells` down.
pub(super) fn level_cells(cells: [usize; 3]) -> Vec<[usize; 3]> {
    let mut out = vec![cells];
    let mut c = cells;
    while c.iter().product::<usize>() > COARSEST {
        match coarser(c) {
            Some((next, _)) => {
                out.push(next);
                c = next;
            }
            None => break,
        }
    }
    out
}

impl Multigrid {
    /// Builds the hierarchy of `m` (reusing the storage of the previous one).
    pub fn setup(&mut self, m: &PressureMatrix) {
        let dims = level_cells(m.cells);
        let levels = dims.len() - 1;
        let same = self.coarse.len() == levels
            && self
                .coarse
                .iter()
                .zip(&dims[1..])
                .all(|(c, d)| c.cells == *d)
            && self.map.first().is_some_and(|v| v.len() == m.len());
        if !same {
            self.coarse = dims[1..]
                .iter()
                .map(|d| PressureMatrix::new(*d, m.periodic))
                .collect();
            self.map = dims[..levels]
                .iter()
                .map(|d| vec![NONE; d.iter().product()])
                .collect();
            self.x = dims[1..]
                .iter()
                .map(|d| vec![0.0; d.iter().product()])
                .collect();
            self.b = self.x.clone();
        }
        for l in 0..levels {
            let (done, rest) = self.coarse.split_at_mut(l);
            let fine = if l == 0 { m } else { &done[l - 1] };
            let halve = dims[l].map(|n| n > 1);
            coarsen(fine, &mut self.map[l], &mut rest[0], halve);
        }
        self.inv_diag.resize(levels + 1, Vec::new());
        for (l, inv) in self.inv_diag.iter_mut().enumerate() {
            let a = if l == 0 { m } else { &self.coarse[l - 1] };
            inv.clear();
            inv.extend(a.diag.iter().map(|d| 1.0 / d));
        }
        let last = self.coarse.last().unwrap_or(m);
        self.dense.factor(last);
    }

    /// z = M^-1 r: one V-cycle from a zero guess.
    pub fn apply(&mut self, m: &PressureMatrix, r: &[f64], z: &mut [f64]) {
        let levels = self.coarse.len();
        if levels == 0 {
            self.dense.solve(r, z);
            return;
        }
        let par = self.par;
        // Down: smooth, restrict the residual.
        for l in 0..levels {
            let xf = &mut self.x[..l];
            let (bf, bc) = self.b.split_at_mut(l);
            let (a, b, x) = if l == 0 {
                (m, r, &mut *z)
            } else {
                (&self.coarse[l - 1], &bf[l - 1][..], &mut xf[l - 1][..])
            };
            a.for_plane_pieces(par, x, |_, x| x.iter_mut().for_each(|v| *v = 0.0));
            for _ in 0..SWEEPS {
                gauss_seidel(par, a, &self.inv_diag[l], b, x, false);
            }
            restrict_residual(par, a, b, x, &self.map[l], &self.coarse[l], &mut bc[0]);
        }
        // The coarsest level.
        self.dense
            .solve(&self.b[levels - 1], &mut self.x[levels - 1]);
        // Up: correct, smooth.
        for l in (0..levels).rev() {
            let (xf, xc) = self.x.split_at_mut(l);
            let (a, b, x) = if l == 0 {
                (m, r, &mut *z)
            } else {
                (&self.coarse[l - 1], &self.b[l - 1][..], &mut xf[l - 1][..])
            };
            let (map, xc, plane) = (&self.map[l], &xc[0], a.plane());
            a.for_plane_pieces(par, x, |planes, x| {
                let offset = planes.start * plane;
                for (v, &to) in x.iter_mut().zip(&map[offset..]) {
                    if to != NONE {
                        *v += xc[to as usize];
                    }
                }
            });
            for _ in 0..SWEEPS {
                gauss_seidel(par, a, &self.inv_diag[l], b, x, true);
            }
        }
    }
}

/// One Gauss-Seidel sweep of `a x = b`, in index order or reversed; slab-ordered
/// ([`par::slab_phases`]) on the larger levels, its slabs of one phase at once.
fn gauss_seidel(
    par: Par,
    a: &PressureMatrix,
    inv_diag: &[f64],
    b: &[f64],
    x: &mut [f64],
    reverse: bool,
) {
    let nz = a.cells[2];
    if !par::slab_ordered(a.len(), nz) {
        a.for_each_row(reverse, |c, nb| {
            let mut s = b[c];
            for (n, w) in nb {
                s += w * x[n];
            }
            x[c] = s * inv_diag[c];
        });
        return;
    }
    let phases = par::slab_phases(nz, a.periodic[2]);
    let x = SharedMut::new(x);
    let order: [usize; 3] = if reverse { [2, 1, 0] } else { [0, 1, 2] };
    for p in order {
        let slabs = &phases[p];
        par.for_each(slabs.len(), |s| {
            // SAFETY: a slab writes its own cells only and reads its own and the planes
            // next to it, which belong to slabs of other phases (`slab_phases`): no other
            // thread writes them meanwhile.
            a.for_each_row_in(slabs[s].clone(), reverse, |c, nb| unsafe {
                let mut v = b[c];
                for (n, w) in nb {
                    v += w * x.get(n);
                }
                x.set(c, v * inv_diag[c]);
            });
        });
    }
}

/// bc = P^T (b - a x), on pieces of the coarse planes (`coarse`'s grid), each coarse cell
/// summed over its members in index order.
fn restrict_residual(
    par: Par,
    a: &PressureMatrix,
    b: &[f64],
    x: &[f64],
    map: &[u32],
    coarse: &PressureMatrix,
    bc: &mut [f64],
) {
    let diag = &a.diag;
    let (nz, coarse_plane) = (a.cells[2], coarse.plane());
    let halved = nz > 1;
    coarse.for_plane_pieces(par, bc, |planes, bc| {
        bc.iter_mut().for_each(|v| *v = 0.0);
        let offset = planes.start * coarse_plane;
        let fine = if halved {
            2 * planes.start..(2 * planes.end).min(nz)
        } else {
            planes
        };
        a.for_each_row_in(fine, false, |c, nb| {
            let to = map[c];
            if to != NONE {
                let mut s = b[c] - diag[c] * x[c];
                for (n, w) in nb {
                    s += w * x[n];
                }
                bc[to as usize - offset] += s;
            }
        });
    });
}

/// The coarse operator of `fine` on `coarse`'s grid, and the aggregation `map`; `halve`:
/// the axes merged in pairs.
fn coarsen(fine: &PressureMatrix, map: &mut [u32], coarse: &mut PressureMatrix, halve: [bool; 3]) {
    let [nx, ny, _] = fine.cells;
    let [cx, cy, _] = coarse.cells;
    let shift = halve.map(usize::from);
    // The aggregates: coupled cells only.
    fine.for_each_row(false, |c, nb| {
        if nb.iter().all(|(_, w)| *w == 0.0) {
            map[c] = NONE;
        } else {
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            let (i, j, k) = (i >> shift[0], j >> shift[1], k >> shift[2]);
            map[c] = (i + cx * (j + cy * k)) as u32;
        }
    });
    coarse.diag.iter_mut().for_each(|v| *v = 0.0);
    for l in coarse.low.iter_mut() {
        l.iter_mut().for_each(|v| *v = 0.0);
    }
    let scale = halve.map(|h| if h { COARSE_SCALE } else { 1.0 });
    let fixed_scale = COARSE_SCALE;
    let diag = &fine.diag;
    fine.for_each_row(false, |c, nb| {
        let to = map[c];
        if to == NONE {
            return;
        }
        let to = to as usize;
        for a in 0..3 {
            let (n, w) = nb[2 * a];
            if w != 0.0 && map[n] != to as u32 {
                coarse.low[a][to] += scale[a] * w;
            }
        }
        let couplings: f64 = nb.iter().map(|(_, w)| w).sum();
        let fixed = diag[c] - couplings;
        // Round-off of a row without a fixed-pressure face is not one.
        if fixed > 1e-12 * diag[c] {
            // Stored in diag for now; the couplings are added below.
            coarse.diag[to] += fixed_scale * fixed;
        }
    });
    let mut sums = vec![0.0; coarse.len()];
    coarse.for_each_row(false, |c, nb| {
        sums[c] = nb.iter().map(|(_, w)| w).sum();
    });
    let mut empty = vec![false; coarse.len()];
    for ((d, s), e) in coarse.diag.iter_mut().zip(&sums).zip(&mut empty) {
        *d += s;
        if *d == 0.0 {
            // No member, or members whose couplings are all inside: an identity row.
            *d = 1.0;
            *e = true;
        }
    }
    if empty.iter().any(|e| *e) {
        // Members of a coarse cell with neither couplings nor a fixed pressure (a closed
        // component inside one aggregate) get no correction.
        for to in map.iter_mut() {
            if *to != NONE && empty[*to as usize] {
                *to = NONE;
            }
        }
    }
}

/// A dense Cholesky factor L L^T of the coarsest level, with null pivots pinned to 0.
#[derive(Debug, Clone, Default)]
struct Dense {
    n: usize,
    /// Row-major lower triangle (full square storage).
    l: Vec<f64>,
    pinned: Vec<bool>,
    y: Vec<f64>,
}

impl Dense {
    fn factor(&mut self, m: &PressureMatrix) {
        let n = m.len();
        self.n = n;
        self.l.clear();
        self.l.resize(n * n, 0.0);
        self.pinned.clear();
        self.pinned.resize(n, false);
        self.y.resize(n, 0.0);
        let a = &mut self.l;
        m.for_each_row(false, |c, nb| {
            a[c * n + c] += m.diag[c];
            for (j, w) in nb {
                if j != c {
                    a[c * n + j] -= w;
                }
            }
        });
        for k in 0..n {
            let akk = a[k * n + k];
            let mut d = akk;
            for j in 0..k {
                d -= a[k * n + j] * a[k * n + j];
            }
            if d <= PIVOT_TOLERANCE * akk.abs() || d.is_nan() {
                self.pinned[k] = true;
                for i in k..n {
                    a[i * n + k] = 0.0;
                }
                continue;
            }
            let lkk = d.sqrt();
            a[k * n + k] = lkk;
            for i in k + 1..n {
                let mut s = a[i * n + k];
                for j in 0..k {
                    s -= a[i * n + j] * a[k * n + j];
                }
                a[i * n + k] = s / lkk;
            }
        }
    }

    fn solve(&mut self, b: &[f64], x: &mut [f64]) {
        let (n, l, y) = (self.n, &self.l, &mut self.y);
        for k in 0..n {
            if self.pinned[k] {
                y[k] = 0.0;
                continue;
            }
            let mut s = b[k];
            for j in 0..k {
                s -= l[k * n + j] * y[j];
            }
            y[k] = s / l[k * n + k];
        }
        for k in (0..n).rev() {
            if self.pinned[k] {
                x[k] = 0.0;
                continue;
            }
            let mut s = y[k];
            for i in k + 1..n {
                s -= l[i * n + k] * x[i];
            }
            x[k] = s / l[k * n + k];
        }
    }
}
