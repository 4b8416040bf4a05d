//! The builds of the half Verlet list in CSR form (`offsets`, `neighbours`, each particle's
//! neighbours ascending): over one linked-cell grid by the 13 forward cells (or all 27 when
//! a periodic axis has under three cells), and with large particles kept out of the grid,
//! each searching the cells its own reach covers. Never O(N^2).

use crate::particles::native::cell_grid::CellGrid;
use crate::particles::native::periodicity::Periodicity;
use crate::vec3::{self, Vec3};
use rayon::prelude::*;

/// Particles larger than this many times the median radius are "large": they are kept out
/// of the linked-cell grid (whose cells are sized by the largest *small* particle) and each
/// searches the cells its own reach covers. Without the split, one 40 mm sphere among 2 mm
/// beads makes cells 20 bead diameters wide, and every bead tests thousands of others.
pub const LARGE_RADIUS_RATIO: f64 = 4.0;

/// The radius above which a particle is large ([`LARGE_RADIUS_RATIO`] times the median).
pub fn large_radius_threshold(radii: &[f64]) -> f64 {
    if radii.len() < 2 {
        return f64::INFINITY;
    }
    let mut r = radii.to_vec();
    let mid = r.len() / 2;
    let (_, median, _) = r.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    LARGE_RADIUS_RATIO * *median
}

/// The list over one linked-cell grid sized by the largest particle.
pub fn build_uniform(
    positions: &[Vec3],
    radii: &[f64],
    skin: f64,
    periodicity: &Periodicity,
    threads: usize,
) -> (Vec<u32>, Vec<u32>) {
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::new(positions, 2.0 * r_max + skin, periodicity);
    let (cell_start, cell_particles) = grid.bin(positions);
    if grid.forward_stencil_is_exact() {
        build_forward(
            &grid,
            &cell_start,
            &cell_particles,
            positions,
            radii,
            skin,
            periodicity,
            threads,
        )
    } else {
        build_full(
            &grid,
            &cell_start,
            &cell_particles,
            positions,
            radii,
            skin,
            periodicity,
            threads,
        )
    }
}

/// The list when some particles are large (radius above `threshold`): the small ones pair
/// up on a grid sized by the largest small particle; each large one visits the cells of that
/// grid within its reach r_L + r_small_max + skin (and the other large ones directly). The
/// cost is O(N + sum over large particles of the cells they cover), whatever the size ratio.
pub fn build_with_large(
    positions: &[Vec3],
    radii: &[f64],
    threshold: f64,
    skin: f64,
    periodicity: &Periodicity,
    threads: usize,
) -> (Vec<u32>, Vec<u32>) {
    let n = positions.len();
    let (large, small): (Vec<u32>, Vec<u32>) =
        (0..n as u32).partition(|&i| radii[i as usize] > threshold);
    let small_x: Vec<Vec3> = small.iter().map(|&i| positions[i as usize]).collect();
    let small_r: Vec<f64> = small.iter().map(|&i| radii[i as usize]).collect();
    // Pairs (a < b) in global indices; `small` is ascending, so local order is global order.
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    let mut grid_parts = None;
    if !small.is_empty() {
        let (off, nb) = build_uniform(&small_x, &small_r, skin, periodicity, threads);
        for a in 0..small.len() {
            for e in off[a] as usize..off[a + 1] as usize {
                pairs.push((small[a], small[nb[e] as usize]));
            }
        }
        let r_small = small_r.iter().cloned().fold(0.0, f64::max);
        let grid = CellGrid::new(&small_x, 2.0 * r_small + skin, periodicity);
        let (start, members) = grid.bin(&small_x);
        grid_parts = Some((grid, start, members, r_small));
    }
    let mut found: Vec<u32> = Vec::new();
    let mut cells: Vec<usize> = Vec::new();
    for (a, &l) in large.iter().enumerate() {
        let xl = positions[l as usize];
        let rl = radii[l as usize];
        found.clear();
        if let Some((grid, start, members, r_small)) = &grid_parts {
            grid.cells_within(xl, rl + r_small + skin, &mut cells);
            for &c in &cells {
                for &k in &members[start[c] as usize..start[c + 1] as usize] {
                    let d = periodicity.displacement(xl, small_x[k as usize]);
                    let cut = rl + small_r[k as usize] + skin;
                    if vec3::dot(d, d) < cut * cut {
                        found.push(small[k as usize]);
                    }
                }
            }
        }
        for &o in &large[a + 1..] {
            let d = periodicity.displacement(xl, positions[o as usize]);
            let cut = rl + radii[o as usize] + skin;
            if vec3::dot(d, d) < cut * cut {
                found.push(o);
            }
        }
        found.sort_unstable();
        found.dedup();
        for &j in &found {
            pairs.push(if l < j { (l, j) } else { (j, l) });
        }
    }
    let mut offsets = vec![0u32; n + 1];
    for &(a, _) in &pairs {
        offsets[a as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill: Vec<u32> = offsets[..n].to_vec();
    let mut neighbours = vec![0u32; offsets[n] as usize];
    for &(a, b) in &pairs {
        neighbours[fill[a as usize] as usize] = b;
        fill[a as usize] += 1;
    }
    for i in 0..n {
        neighbours[offsets[i] as usize..offsets[i + 1] as usize].sort_unstable();
    }
    (offsets, neighbours)
}

/// The list by visiting, for every particle, all 27 cells around it and keeping j > i.
/// Used when a periodic axis has fewer than three cells (the forward stencil would meet
/// the same cell twice).
#[allow(clippy::too_many_arguments)]
pub fn build_full(
    grid: &CellGrid,
    cell_start: &[u32],
    cell_particles: &[u32],
    positions: &[Vec3],
    radii: &[f64],
    skin: f64,
    periodicity: &Periodicity,
    threads: usize,
) -> (Vec<u32>, Vec<u32>) {
    let n = positions.len();
    let build_one = |i: usize, out: &mut Vec<u32>, cells: &mut Vec<u32>| {
        let xi = positions[i];
        let ri = radii[i];
        let c = grid.cell_of(xi);
        grid.neighbour_cells(c, cells);
        for &nc in cells.iter() {
            let nc = nc as usize;
            let members = &cell_particles[cell_start[nc] as usize..cell_start[nc + 1] as usize];
            for &j in members {
                if (j as usize) <= i {
                    continue;
                }
                let d = periodicity.displacement(xi, positions[j as usize]);
                let cut = ri + radii[j as usize] + skin;
                if vec3::dot(d, d) < cut * cut {
                    out.push(j);
                }
            }
        }
    };

    // Build per chunk of particles (in parallel when asked), then concatenate in order.
    let chunk = n.div_ceil(threads.max(1) * 4).max(64);
    let chunks: Vec<std::ops::Range<usize>> = (0..n.div_ceil(chunk))
        .map(|c| c * chunk..((c + 1) * chunk).min(n))
        .collect();
    let lists: Vec<(Vec<u32>, Vec<u32>)> = if threads > 1 {
        chunks
            .into_par_iter()
            .map(|idx| build_chunk(idx, &build_one))
            .collect()
    } else {
        chunks
            .into_iter()
            .map(|idx| build_chunk(idx, &build_one))
            .collect()
    };
    let mut offsets = Vec::with_capacity(n + 1);
    let mut neighbours = Vec::with_capacity(lists.iter().map(|l| l.1.len()).sum());
    offsets.push(0u32);
    for (counts, nb) in &lists {
        let base = neighbours.len() as u32;
        for c in counts {
            offsets.push(base + c);
        }
        neighbours.extend_from_slice(nb);
    }

    (offsets, neighbours)
}

/// The list by visiting each cell's own particles and its 13 forward neighbour cells, so
/// that every pair is met once; pairs are stored under the smaller index, then each
/// particle's neighbours are sorted. About half the distance tests of [`build_full`].
#[allow(clippy::too_many_arguments)]
pub fn build_forward(
    grid: &CellGrid,
    cell_start: &[u32],
    cell_particles: &[u32],
    positions: &[Vec3],
    radii: &[f64],
    skin: f64,
    periodicity: &Periodicity,
    threads: usize,
) -> (Vec<u32>, Vec<u32>) {
    let n = positions.len();
    let total = grid.dims[0] * grid.dims[1] * grid.dims[2];
    let pairs_of_cells = |cells: std::ops::Range<usize>| -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        let mut forward = Vec::with_capacity(13);
        for c in cells {
            let own = &cell_particles[cell_start[c] as usize..cell_start[c + 1] as usize];
            if own.is_empty() {
                continue;
            }
            grid.forward_cells(c, &mut forward);
            for (a, &i) in own.iter().enumerate() {
                let xi = positions[i as usize];
                let ri = radii[i as usize] + skin;
                let mut test = |j: u32| {
                    let d = periodicity.displacement(xi, positions[j as usize]);
                    let cut = ri + radii[j as usize];
                    if vec3::dot(d, d) < cut * cut {
                        out.push(if i < j { (i, j) } else { (j, i) });
                    }
                };
                for &j in &own[a + 1..] {
                    test(j);
                }
                for &nc in &forward {
                    let nc = nc as usize;
                    for &j in &cell_particles[cell_start[nc] as usize..cell_start[nc + 1] as usize]
                    {
                        test(j);
                    }
                }
            }
        }
        out
    };
    let chunk = total.div_ceil(threads.max(1) * 8).max(64);
    let ranges: Vec<std::ops::Range<usize>> = (0..total.div_ceil(chunk))
        .map(|c| c * chunk..((c + 1) * chunk).min(total))
        .collect();
    let parts: Vec<Vec<(u32, u32)>> = if threads > 1 {
        ranges.into_par_iter().map(pairs_of_cells).collect()
    } else {
        ranges.into_iter().map(pairs_of_cells).collect()
    };
    let mut offsets = vec![0u32; n + 1];
    for part in &parts {
        for &(a, _) in part {
            offsets[a as usize + 1] += 1;
        }
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill: Vec<u32> = offsets[..n].to_vec();
    let mut neighbours = vec![0u32; offsets[n] as usize];
    for part in &parts {
        for &(a, b) in part {
            neighbours[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
        }
    }
    for i in 0..n {
        neighbours[offsets[i] as usize..offsets[i + 1] as usize].sort_unstable();
    }
    (offsets, neighbours)
}

/// Builds the lists of one chunk: per particle its count (cumulative within the chunk) and
/// the sorted neighbours.
fn build_chunk(
    idx: std::ops::Range<usize>,
    build_one: &(impl Fn(usize, &mut Vec<u32>, &mut Vec<u32>) + Sync),
) -> (Vec<u32>, Vec<u32>) {
    let mut counts = Vec::with_capacity(idx.len());
    let mut nb = Vec::new();
    let mut cells = Vec::with_capacity(27);
    for i in idx {
        let start = nb.len();
        build_one(i, &mut nb, &mut cells);
        nb[start..].sort_unstable();
        counts.push(nb.len() as u32);
    }
    (counts, nb)
}
