//! Neighbour search of the native DEM: a linked-cell grid (cell size >= the largest contact
//! distance plus the skin) builds a half Verlet list in CSR form (`offsets`, `neighbours`),
//! each particle's neighbours sorted by index, with the contact histories kept alongside and
//! carried over from the previous list. Rebuilt only when a particle moved more than half
//! the skin. Never O(N^2).

use crate::vec3::{self, Vec3};
use rayon::prelude::*;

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

/// The half neighbour list: for particle i, `neighbours[offsets[i]..offsets[i+1]]` are the
/// particles j > i within r_i + r_j + skin at the last build, ascending. `shear` and `roll`
/// hold one history per entry when the plan calls for friction or EPSD rolling (else empty).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NeighbourList {
    pub offsets: Vec<u32>,
    pub neighbours: Vec<u32>,
    pub shear: Vec<Vec3>,
    pub roll: Vec<Vec3>,
    /// Positions at the last build, for the skin test.
    pub reference: Vec<Vec3>,
    /// How many times the list was built.
    pub builds: u64,
}

/// What the list keeps per entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryKinds {
    pub shear: bool,
    pub roll: bool,
}

impl NeighbourList {
    /// Whether any particle moved more than half the skin since the last build; the first
    /// particle with a non-finite position is returned as an error.
    pub fn needs_rebuild(
        &self,
        positions: &[Vec3],
        skin: f64,
        periodicity: &Periodicity,
    ) -> Result<bool, usize> {
        if self.reference.len() != positions.len() {
            return Ok(true);
        }
        let limit2 = 0.25 * skin * skin;
        let mut rebuild = false;
        for (i, (x, r)) in positions.iter().zip(&self.reference).enumerate() {
            let d = periodicity.displacement(*x, *r);
            let d2 = vec3::dot(d, d);
            if !d2.is_finite() {
                return Err(i);
            }
            if d2 > limit2 {
                rebuild = true;
            }
        }
        Ok(rebuild)
    }

    /// Rebuilds the list, carrying histories of pairs that stay in it.
    pub fn rebuild(
        &mut self,
        positions: &[Vec3],
        radii: &[f64],
        skin: f64,
        periodicity: &Periodicity,
        kinds: HistoryKinds,
        threads: usize,
    ) {
        let n = positions.len();
        let r_max = radii.iter().cloned().fold(0.0, f64::max);
        let threshold = large_radius_threshold(radii);
        let (offsets, neighbours) = if r_max <= threshold {
            build_uniform(positions, radii, skin, periodicity, threads)
        } else {
            build_with_large(positions, radii, threshold, skin, periodicity, threads)
        };

        let old_shear = std::mem::take(&mut self.shear);
        let old_roll = std::mem::take(&mut self.roll);
        let carry = |old: &[Vec3]| -> Vec<Vec3> {
            let mut out = vec![[0.0; 3]; neighbours.len()];
            if old.is_empty() || self.offsets.len() != n + 1 {
                return out;
            }
            for i in 0..n {
                let old_range = self.offsets[i] as usize..self.offsets[i + 1] as usize;
                let old_nb = &self.neighbours[old_range.clone()];
                let mut k = 0;
                for e in offsets[i] as usize..offsets[i + 1] as usize {
                    let j = neighbours[e];
                    while k < old_nb.len() && old_nb[k] < j {
                        k += 1;
                    }
                    if k < old_nb.len() && old_nb[k] == j {
                        out[e] = old[old_range.start + k];
                    }
                }
            }
            out
        };
        self.shear = if kinds.shear {
            carry(&old_shear)
        } else {
            Vec::new()
        };
        self.roll = if kinds.roll {
            carry(&old_roll)
        } else {
            Vec::new()
        };
        self.offsets = offsets;
        self.neighbours = neighbours;
        self.reference = positions.to_vec();
        self.builds += 1;
    }

    /// Renumbers the particles (`new_index[old] = new`), keeping every entry and its
    /// histories. A pair whose order flips is stored from the other particle's side, so its
    /// histories change sign (the tangential spring and rolling torque of j on i are minus
    /// those of i on j).
    pub fn renumber(&mut self, new_index: &[u32]) {
        let n = new_index.len();
        let mut entries: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(self.neighbours.len());
        for i in 0..n {
            for e in self.offsets[i] as usize..self.offsets[i + 1] as usize {
                let (a, b) = (new_index[i], new_index[self.neighbours[e] as usize]);
                if a < b {
                    entries.push((a, b, e as u32, false));
                } else {
                    entries.push((b, a, e as u32, true));
                }
            }
        }
        entries.sort_unstable_by_key(|t| (t.0, t.1));
        let mut offsets = vec![0u32; n + 1];
        for t in &entries {
            offsets[t.0 as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let pick = |old: &[Vec3]| -> Vec<Vec3> {
            if old.is_empty() {
                return Vec::new();
            }
            entries
                .iter()
                .map(|t| {
                    let h = old[t.2 as usize];
                    if t.3 {
                        [-h[0], -h[1], -h[2]]
                    } else {
                        h
                    }
                })
                .collect()
        };
        self.shear = pick(&self.shear);
        self.roll = pick(&self.roll);
        self.neighbours = entries.iter().map(|t| t.1).collect();
        self.offsets = offsets;
        let mut reference = vec![[0.0; 3]; self.reference.len()];
        for (old, x) in self.reference.iter().enumerate() {
            reference[new_index[old] as usize] = *x;
        }
        self.reference = reference;
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.neighbours.len()
    }
    pub fn is_empty(&self) -> bool {
        self.neighbours.is_empty()
    }
}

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
fn build_uniform(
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
fn build_with_large(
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

/// A spatial order of the particles: by cell of a grid of `cell`-sized cells (z, then y,
/// then x), ties by index, so that particles near in space are near in memory.
/// Returns `order` with `order[new] = old`.
pub fn spatial_order(positions: &[Vec3], cell: f64, periodicity: &Periodicity) -> Vec<u32> {
    let grid = CellGrid::new(positions, cell, periodicity);
    let mut keyed: Vec<(usize, u32)> = positions
        .iter()
        .enumerate()
        .map(|(i, x)| (grid.cell_of(*x), i as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The list by visiting, for every particle, all 27 cells around it and keeping j > i.
/// Used when a periodic axis has fewer than three cells (the forward stencil would meet
/// the same cell twice).
#[allow(clippy::too_many_arguments)]
fn build_full(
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
fn build_forward(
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

/// A uniform grid of cells over the particles' bounding box (the box along periodic axes).
struct CellGrid {
    origin: Vec3,
    inv_size: Vec3,
    dims: [usize; 3],
    periodic: [bool; 3],
}

impl CellGrid {
    fn new(positions: &[Vec3], min_cell: f64, periodicity: &Periodicity) -> CellGrid {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for x in positions {
            for k in 0..3 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        let n = positions.len().max(1);
        // Enough cells to keep a few particles per cell, never more than 8 per particle.
        let max_cells = (8 * n).max(27) as f64;
        let mut dims = [1usize; 3];
        let mut origin = [0.0; 3];
        let mut size = [min_cell; 3];
        for k in 0..3 {
            let (a, b) = if periodicity.periodic[k] {
                (
                    periodicity.min[k],
                    periodicity.min[k] + periodicity.length[k],
                )
            } else {
                (lo[k], hi[k].max(lo[k] + min_cell))
            };
            let len = b - a;
            // An integer number of cells of at least min_cell (exact along periodic axes).
            let cells = ((len / min_cell).floor() as usize).max(1);
            dims[k] = cells;
            origin[k] = a;
            size[k] = len / cells as f64;
        }
        // Coarsen if the grid would be far larger than the particle count.
        while (dims[0] * dims[1] * dims[2]) as f64 > max_cells {
            let k = (0..3).max_by_key(|&k| dims[k]).unwrap_or(0);
            let len = size[k] * dims[k] as f64;
            dims[k] = (dims[k] / 2).max(1);
            size[k] = len / dims[k] as f64;
        }
        CellGrid {
            origin,
            inv_size: [1.0 / size[0], 1.0 / size[1], 1.0 / size[2]],
            dims,
            periodic: periodicity.periodic,
        }
    }

    /// Whether the 13 forward neighbour cells are distinct from each other, from the cell
    /// itself and from the backward ones: true unless a periodic axis has under 3 cells.
    fn forward_stencil_is_exact(&self) -> bool {
        (0..3).all(|k| !self.periodic[k] || self.dims[k] >= 3)
    }

    /// The forward half of the neighbour cells of `c` (offsets (dx, dy, dz) after (0, 0, 0)
    /// in z-major order), into `out`.
    #[inline(always)]
    fn forward_cells(&self, c: usize, out: &mut Vec<u32>) {
        out.clear();
        let d = self.dims;
        let cell = [c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1])];
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    if (dz, dy, dx) <= (0, 0, 0) {
                        continue;
                    }
                    let off = [dx, dy, dz];
                    let mut idx = [0usize; 3];
                    let mut ok = true;
                    for k in 0..3 {
                        let v = cell[k] as i64 + off[k];
                        let m = d[k] as i64;
                        if v < 0 || v >= m {
                            if self.periodic[k] {
                                idx[k] = v.rem_euclid(m) as usize;
                            } else {
                                ok = false;
                                break;
                            }
                        } else {
                            idx[k] = v as usize;
                        }
                    }
                    if ok {
                        out.push((idx[0] + d[0] * (idx[1] + d[1] * idx[2])) as u32);
                    }
                }
            }
        }
    }

    /// The distinct cells next to cell `c` (itself included), into `out`. Along a periodic
    /// axis with fewer than three cells the wrapped offsets repeat; they are removed.
    #[inline(always)]
    fn neighbour_cells(&self, c: usize, out: &mut Vec<u32>) {
        out.clear();
        let d0 = self.dims[0];
        let d1 = self.dims[1];
        let cell = [c % d0, (c / d0) % d1, c / (d0 * d1)];
        let mut ranges = [[0usize; 3]; 3];
        let mut counts = [0usize; 3];
        for k in 0..3 {
            let m = self.dims[k] as i64;
            for d in -1i64..=1 {
                let v = cell[k] as i64 + d;
                let idx = if v < 0 || v >= m {
                    if self.periodic[k] {
                        v.rem_euclid(m) as usize
                    } else {
                        continue;
                    }
                } else {
                    v as usize
                };
                if !ranges[k][..counts[k]].contains(&idx) {
                    ranges[k][counts[k]] = idx;
                    counts[k] += 1;
                }
            }
        }
        for &z in &ranges[2][..counts[2]] {
            for &y in &ranges[1][..counts[1]] {
                for &x in &ranges[0][..counts[0]] {
                    out.push((x + d0 * (y + d1 * z)) as u32);
                }
            }
        }
    }

    /// The distinct cells that hold points within `reach` of `x` (the index box of
    /// x +- reach, wrapped along periodic axes, clamped to the grid elsewhere), into `out`.
    fn cells_within(&self, x: Vec3, reach: f64, out: &mut Vec<usize>) {
        out.clear();
        let mut ranges: [Vec<usize>; 3] = Default::default();
        for k in 0..3 {
            let m = self.dims[k] as i64;
            let lo = ((x[k] - reach - self.origin[k]) * self.inv_size[k]).floor() as i64;
            let hi = ((x[k] + reach - self.origin[k]) * self.inv_size[k]).floor() as i64;
            if self.periodic[k] {
                if hi - lo + 1 >= m {
                    ranges[k] = (0..m as usize).collect();
                } else {
                    ranges[k] = (lo..=hi).map(|v| v.rem_euclid(m) as usize).collect();
                }
            } else {
                // Points beyond the grid's box are binned into its edge cells.
                let a = lo.clamp(0, m - 1) as usize;
                let b = hi.clamp(0, m - 1) as usize;
                ranges[k] = (a..=b).collect();
            }
        }
        for &z in &ranges[2] {
            for &y in &ranges[1] {
                for &xx in &ranges[0] {
                    out.push(xx + self.dims[0] * (y + self.dims[1] * z));
                }
            }
        }
    }

    #[inline(always)]
    fn cell_of(&self, x: Vec3) -> usize {
        let mut idx = [0usize; 3];
        for k in 0..3 {
            let v = ((x[k] - self.origin[k]) * self.inv_size[k]).floor();
            idx[k] = if v <= 0.0 || v.is_nan() {
                0
            } else {
                (v as usize).min(self.dims[k] - 1)
            };
        }
        idx[0] + self.dims[0] * (idx[1] + self.dims[1] * idx[2])
    }

    /// Counting sort of particles into cells: `start[c]..start[c+1]` into `members`.
    fn bin(&self, positions: &[Vec3]) -> (Vec<u32>, Vec<u32>) {
        let total = self.dims[0] * self.dims[1] * self.dims[2];
        let cells: Vec<usize> = positions.iter().map(|x| self.cell_of(*x)).collect();
        let mut start = vec![0u32; total + 1];
        for &c in &cells {
            start[c + 1] += 1;
        }
        for c in 0..total {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; positions.len()];
        for (i, &c) in cells.iter().enumerate() {
            members[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        (start, members)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(positions: &[Vec3], radii: &[f64], skin: f64, p: &Periodicity) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                let d = p.displacement(positions[i], positions[j]);
                let cut = radii[i] + radii[j] + skin;
                if vec3::dot(d, d) < cut * cut {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out
    }

    fn pseudo_random(n: usize, seed: u64) -> Vec<Vec3> {
        let mut s = seed;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| [next(), next(), next()]).collect()
    }

    fn pairs(list: &NeighbourList) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for i in 0..list.offsets.len() - 1 {
            for e in list.offsets[i]..list.offsets[i + 1] {
                out.push((i as u32, list.neighbours[e as usize]));
            }
        }
        out
    }

    #[test]
    fn matches_brute_force_open_and_periodic() {
        let x = pseudo_random(800, 7);
        let radii: Vec<f64> = (0..800)
            .map(|i| 0.01 + 0.02 * ((i % 5) as f64 / 4.0))
            .collect();
        for periodic in [[false; 3], [true, false, true], [true; 3]] {
            let p = Periodicity {
                periodic,
                min: [0.0; 3],
                length: [1.0; 3],
            };
            for threads in [1, 2] {
                let mut list = NeighbourList::default();
                let kinds = HistoryKinds {
                    shear: true,
                    roll: false,
                };
                list.rebuild(&x, &radii, 0.01, &p, kinds, threads);
                assert_eq!(
                    pairs(&list),
                    brute(&x, &radii, 0.01, &p),
                    "periodic {periodic:?}"
                );
                assert_eq!(list.shear.len(), list.len());
                assert!(list.roll.is_empty());
            }
        }
    }

    #[test]
    fn large_particles_match_brute_force() {
        // Size ratios 17 and 1000 among small particles, open and periodic: the split
        // search must find exactly the brute-force pairs.
        for (ratio, periodic) in [
            (17.0, [false; 3]),
            (1000.0, [false; 3]),
            (17.0, [true, false, true]),
            (40.0, [true; 3]),
        ] {
            let mut x = pseudo_random(1500, 11);
            let mut radii = vec![0.004; 1500];
            let big: f64 = 0.004 * ratio;
            // A few large ones, one near a face (it wraps when periodic).
            x[0] = [0.5, 0.5, 0.5];
            radii[0] = big.min(0.3);
            x[700] = [0.02, 0.5, 0.98];
            radii[700] = big.min(0.3) * 0.5;
            x[1499] = [0.9, 0.1, 0.3];
            radii[1499] = 0.1;
            let p = Periodicity {
                periodic,
                min: [0.0; 3],
                length: [1.0; 3],
            };
            assert!(large_radius_threshold(&radii) < 0.1);
            for threads in [1, 2] {
                let mut list = NeighbourList::default();
                let kinds = HistoryKinds {
                    shear: true,
                    roll: false,
                };
                list.rebuild(&x, &radii, 0.002, &p, kinds, threads);
                assert_eq!(
                    pairs(&list),
                    brute(&x, &radii, 0.002, &p),
                    "ratio {ratio}, periodic {periodic:?}"
                );
            }
        }
    }

    #[test]
    fn histories_are_carried_over() {
        let x = pseudo_random(200, 3);
        let radii = vec![0.05; 200];
        let p = Periodicity {
            periodic: [false; 3],
            min: [0.0; 3],
            length: [1.0; 3],
        };
        let kinds = HistoryKinds {
            shear: true,
            roll: true,
        };
        let mut list = NeighbourList::default();
        list.rebuild(&x, &radii, 0.01, &p, kinds, 1);
        for (e, h) in list.shear.iter_mut().enumerate() {
            *h = [e as f64, 0.0, 0.0];
        }
        let before = pairs(&list);
        let values: Vec<f64> = list.shear.iter().map(|h| h[0]).collect();
        list.rebuild(&x, &radii, 0.01, &p, kinds, 1);
        assert_eq!(pairs(&list), before);
        let after: Vec<f64> = list.shear.iter().map(|h| h[0]).collect();
        assert_eq!(after, values);
    }

    #[test]
    fn two_cells_periodic_axis_has_no_duplicates() {
        // A periodic axis only a little longer than two cells must not list pairs twice.
        let x = vec![[0.1, 0.5, 0.5], [0.9, 0.5, 0.5], [0.5, 0.5, 0.5]];
        let radii = vec![0.12; 3];
        let p = Periodicity {
            periodic: [true, false, false],
            min: [0.0; 3],
            length: [1.0; 3],
        };
        let mut list = NeighbourList::default();
        list.rebuild(
            &x,
            &radii,
            0.01,
            &p,
            HistoryKinds {
                shear: false,
                roll: false,
            },
            1,
        );
        assert_eq!(pairs(&list), brute(&x, &radii, 0.01, &p));
    }
}
