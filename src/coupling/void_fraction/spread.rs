//! Spreading each particle's volume over the grid's cells by the model's kernel: the solid
//! volume per cell and, per particle, its cells and weights ([`SolidVolume`]). What falls
//! outside a non-periodic side is counted ([`SpreadReport`]), never dropped silently.

use crate::coupling::particle_cells::ParticleCells;
use crate::coupling::void_fraction::model::Spreading;
use crate::grid::{CellIndex, Grid};
use crate::vec3::Vec3;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SpreadReport {
    /// Particles with some of their volume outside.
    pub particles_outside: usize,
    /// Their volume outside, m^3.
    pub volume_outside: f64,
}

/// Output of [`spread_solid_volume`]; reusable across steps with
/// [`spread_solid_volume_into`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolidVolume {
    /// Solid volume per cell, m^3 (dense cell index).
    pub solid_volume: Vec<f64>,
    /// Per particle, its cells and weights.
    pub particle_cells: ParticleCells,
    pub report: SpreadReport,
}

/// Radii (over the particle radius R) of CFDEMcoupling's two satellite shells: its
/// dividedVoidFraction loops `r = 0.623926 R; r < R; r += 0.293976 R`.
pub const DIVIDED_SHELL_RADII: [f64; 2] = [0.623926, 0.623926 + 0.293976];

/// Unit directions of the 14 satellite points of one shell, as CFDEMcoupling places them:
/// 8 at polar angles pi/4, 3pi/4 and azimuths pi/4 + k pi/2, i.e. (+-1/2, +-1/2, +-1/sqrt 2),
/// and 6 along the axes.
pub const DIVIDED_DIRECTIONS: [Vec3; 14] = [
    [0.5, 0.5, FRAC_1_SQRT_2],
    [0.5, 0.5, -FRAC_1_SQRT_2],
    [-0.5, 0.5, FRAC_1_SQRT_2],
    [-0.5, 0.5, -FRAC_1_SQRT_2],
    [-0.5, -0.5, FRAC_1_SQRT_2],
    [-0.5, -0.5, -FRAC_1_SQRT_2],
    [0.5, -0.5, FRAC_1_SQRT_2],
    [0.5, -0.5, -FRAC_1_SQRT_2],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

/// Number of satellite points of the divided model (centre + 2 shells of 14).
pub const DIVIDED_POINTS: usize = 29;

/// Adds (cell, w) to the current particle's segment starting at `start`, merging repeats.
#[inline(always)]
fn push_merged(out: &mut ParticleCells, start: usize, cell: CellIndex, w: f64) {
    for e in start..out.cells.len() {
        if out.cells[e] == cell {
            out.weights[e] += w;
            return;
        }
    }
    out.cells.push(cell);
    out.weights.push(w);
}

/// Merges repeated cells in the segment starting at `start` (only needed when a kernel is
/// wider than a periodic axis and wraps onto itself).
fn merge_segment(out: &mut ParticleCells, start: usize) {
    let mut end = out.cells.len();
    let mut a = start;
    while a < end {
        let mut b = a + 1;
        while b < end {
            if out.cells[b] == out.cells[a] {
                out.weights[a] += out.weights[b];
                out.cells.swap_remove(b);
                out.weights.swap_remove(b);
                end -= 1;
            } else {
                b += 1;
            }
        }
        a += 1;
    }
}

/// Spreads every particle's volume over the cells of `grid` (see the module doc).
pub fn spread_solid_volume(
    grid: &Grid,
    spreading: Spreading,
    positions: &[Vec3],
    radii: &[f64],
) -> SolidVolume {
    let mut out = SolidVolume::default();
    spread_solid_volume_into(grid, spreading, positions, radii, &mut out);
    out
}

/// As [`spread_solid_volume`], reusing `out`'s buffers (no allocation once they have grown).
pub fn spread_solid_volume_into(
    grid: &Grid,
    spreading: Spreading,
    positions: &[Vec3],
    radii: &[f64],
    out: &mut SolidVolume,
) {
    assert_eq!(positions.len(), radii.len());
    out.particle_cells.clear();
    for (x, &r) in positions.iter().zip(radii) {
        spread_one(grid, spreading, *x, r, &mut out.particle_cells);
    }
    add_volumes(grid, radii, out);
}

/// Particles per piece of [`spread_solid_volume_threaded`].
pub const SPREAD_PIECE: usize = 2048;

/// As [`spread_solid_volume_into`], each particle's cells found on the current rayon pool's
/// threads, in pieces of [`SPREAD_PIECE`] particles (`pieces` keeps their buffers); the
/// pieces are joined and the volumes added after, in particle order, so the result is the
/// sequential one to the last bit, whatever the thread count.
pub fn spread_solid_volume_threaded(
    grid: &Grid,
    spreading: Spreading,
    positions: &[Vec3],
    radii: &[f64],
    out: &mut SolidVolume,
    pieces: &mut Vec<ParticleCells>,
) {
    use rayon::prelude::*;
    assert_eq!(positions.len(), radii.len());
    let n_pieces = positions.len().div_ceil(SPREAD_PIECE);
    pieces.resize_with(n_pieces, ParticleCells::default);
    pieces.par_iter_mut().enumerate().for_each(|(k, pc)| {
        pc.clear();
        let range = k * SPREAD_PIECE..((k + 1) * SPREAD_PIECE).min(positions.len());
        for (x, &r) in positions[range.clone()].iter().zip(&radii[range]) {
            spread_one(grid, spreading, *x, r, pc);
        }
    });
    let all = &mut out.particle_cells;
    all.clear();
    for pc in pieces.iter() {
        let base = all.cells.len();
        all.offsets.extend(pc.offsets[1..].iter().map(|o| base + o));
        all.cells.extend_from_slice(&pc.cells);
        all.weights.extend_from_slice(&pc.weights);
    }
    add_volumes(grid, radii, out);
}

/// One particle's cells and weights by the model's kernel, appended to `pc` as its segment.
#[inline]
fn spread_one(grid: &Grid, spreading: Spreading, x: Vec3, r: f64, pc: &mut ParticleCells) {
    let start = pc.cells.len();
    match spreading {
        Spreading::Centre => {
            if let Some(c) = grid.locate(x) {
                pc.cells.push(c);
                pc.weights.push(1.0);
            }
        }
        Spreading::Divided => spread_divided(grid, x, r, pc, start),
        Spreading::BigParticle => spread_big_particle(grid, x, r, pc, start),
        Spreading::Trilinear => spread_trilinear(grid, x, pc, start),
        Spreading::Gaussian { sigma } => spread_gaussian(grid, x, sigma, pc, start),
    }
    pc.offsets.push(pc.cells.len());
}

/// The solid volume per cell from the particles' cells and weights, in particle order, and
/// what fell outside the grid.
fn add_volumes(grid: &Grid, radii: &[f64], out: &mut SolidVolume) {
    out.solid_volume.clear();
    out.solid_volume.resize(grid.len(), 0.0);
    out.report = SpreadReport::default();
    let pc = &out.particle_cells;
    for (p, &r) in radii.iter().enumerate() {
        let volume = 4.0 / 3.0 * PI * r * r * r;
        let mut inside = 0.0;
        for e in pc.offsets[p]..pc.offsets[p + 1] {
            inside += pc.weights[e];
            out.solid_volume[pc.cells[e].0 as usize] += volume * pc.weights[e];
        }
        // Compare the weights with 1 to round-off only: a particle fully inside has weights
        // summing to 1 up to a few ulps.
        if inside < 1.0 - 1e-12 {
            out.report.particles_outside += 1;
            out.report.volume_outside += volume * (1.0 - inside);
        }
    }
}

fn spread_divided(grid: &Grid, x: Vec3, r: f64, pc: &mut ParticleCells, start: usize) {
    let w = 1.0 / DIVIDED_POINTS as f64;
    if let Some(c) = grid.locate(x) {
        push_merged(pc, start, c, w);
    }
    for shell in DIVIDED_SHELL_RADII {
        let rs = shell * r;
        for d in DIVIDED_DIRECTIONS {
            let p = [x[0] + rs * d[0], x[1] + rs * d[1], x[2] + rs * d[2]];
            if let Some(c) = grid.locate(p) {
                push_merged(pc, start, c, w);
            }
        }
    }
}

/// The unwrapped index range of cell centres within `reach` of `x` along each axis, and
/// whether some periodic axis is covered more than once.
#[inline]
fn index_box(grid: &Grid, x: Vec3, reach: f64) -> ([i64; 3], [i64; 3], bool) {
    let mut lo = [0i64; 3];
    let mut hi = [0i64; 3];
    let mut wraps = false;
    for a in 0..3 {
        let f_lo = (x[a] - reach - grid.min[a]) / grid.spacing[a] - 0.5;
        let f_hi = (x[a] + reach - grid.min[a]) / grid.spacing[a] - 0.5;
        lo[a] = f_lo.ceil() as i64;
        hi[a] = f_hi.floor() as i64;
        if grid.periodic[a] && hi[a] - lo[a] + 1 > grid.cells[a] as i64 {
            wraps = true;
        }
    }
    (lo, hi, wraps)
}

#[inline(always)]
fn unwrapped_centre(grid: &Grid, a: usize, i: i64) -> f64 {
    grid.min[a] + (i as f64 + 0.5) * grid.spacing[a]
}

fn spread_big_particle(grid: &Grid, x: Vec3, r: f64, pc: &mut ParticleCells, start: usize) {
    let (lo, hi, wraps) = index_box(grid, x, r);
    let mut count = 0usize;
    for k in lo[2]..=hi[2] {
        let dz = unwrapped_centre(grid, 2, k) - x[2];
        let kk = grid.axis_index(2, k);
        for j in lo[1]..=hi[1] {
            let dy = unwrapped_centre(grid, 1, j) - x[1];
            let jj = grid.axis_index(1, j);
            for i in lo[0]..=hi[0] {
                let dx = unwrapped_centre(grid, 0, i) - x[0];
                if dx * dx + dy * dy + dz * dz > r * r {
                    continue;
                }
                count += 1;
                if let (Some(ii), Some(jj), Some(kk)) = (grid.axis_index(0, i), jj, kk) {
                    pc.cells.push(CellIndex(grid.index(ii, jj, kk) as u32));
                    pc.weights.push(1.0);
                }
            }
        }
    }
    if count == 0 {
        // No cell centre inside the sphere (a particle smaller than a cell): the centre's cell.
        if let Some(c) = grid.locate(x) {
            pc.cells.push(c);
            pc.weights.push(1.0);
        }
        return;
    }
    let w = 1.0 / count as f64;
    for e in start..pc.cells.len() {
        pc.weights[e] = w;
    }
    if wraps {
        merge_segment(pc, start);
    }
}

fn spread_trilinear(grid: &Grid, x: Vec3, pc: &mut ParticleCells, start: usize) {
    if grid.locate(x).is_none() {
        return;
    }
    // Per axis: the two neighbouring cell indices (folded onto the boundary cell on a
    // non-periodic side, which conserves the volume) and their weights.
    let mut idx = [[0usize; 2]; 3];
    let mut wt = [[0f64; 2]; 3];
    for a in 0..3 {
        let n = grid.cells[a] as i64;
        let f = (x[a] - grid.min[a]) / grid.spacing[a] - 0.5;
        let i0 = f.floor();
        let t = f - i0;
        let i0 = i0 as i64;
        for (s, i) in [i0, i0 + 1].into_iter().enumerate() {
            idx[a][s] = if grid.periodic[a] {
                i.rem_euclid(n) as usize
            } else {
                i.clamp(0, n - 1) as usize
            };
        }
        wt[a] = [1.0 - t, t];
    }
    for sk in 0..2 {
        for sj in 0..2 {
            for si in 0..2 {
                let w = wt[0][si] * wt[1][sj] * wt[2][sk];
                if w == 0.0 {
                    continue;
                }
                let c = CellIndex(grid.index(idx[0][si], idx[1][sj], idx[2][sk]) as u32);
                push_merged(pc, start, c, w);
            }
        }
    }
}

fn spread_gaussian(grid: &Grid, x: Vec3, sigma: f64, pc: &mut ParticleCells, start: usize) {
    assert!(
        sigma > 0.0,
        "gaussian void fraction needs sigma > 0, got {sigma}"
    );
    if grid.locate(x).is_none() {
        return;
    }
    let reach = 3.0 * sigma;
    let (lo, hi, wraps) = index_box(grid, x, reach);
    let inv = 1.0 / (2.0 * sigma * sigma);
    let mut total = 0.0;
    for k in lo[2]..=hi[2] {
        let dz = unwrapped_centre(grid, 2, k) - x[2];
        let Some(kk) = grid.axis_index(2, k) else {
            continue;
        };
        for j in lo[1]..=hi[1] {
            let dy = unwrapped_centre(grid, 1, j) - x[1];
            let Some(jj) = grid.axis_index(1, j) else {
                continue;
            };
            for i in lo[0]..=hi[0] {
                let dx = unwrapped_centre(grid, 0, i) - x[0];
                let r2 = dx * dx + dy * dy + dz * dz;
                if r2 > reach * reach {
                    continue;
                }
                let Some(ii) = grid.axis_index(0, i) else {
                    continue;
                };
                let w = (-r2 * inv).exp();
                total += w;
                pc.cells.push(CellIndex(grid.index(ii, jj, kk) as u32));
                pc.weights.push(w);
            }
        }
    }
    if total == 0.0 {
        // No cell centre within 3 sigma: the centre's cell.
        if let Some(c) = grid.locate(x) {
            pc.cells.push(c);
            pc.weights.push(1.0);
        }
        return;
    }
    // Normalised over the cells inside the grid: near a wall the kernel is folded back
    // rather than losing the part beyond it (the particle's centre is inside).
    let inv_total = 1.0 / total;
    for e in start..pc.cells.len() {
        pc.weights[e] *= inv_total;
    }
    if wraps {
        merge_segment(pc, start);
    }
}
