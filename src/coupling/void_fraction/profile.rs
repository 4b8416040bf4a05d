//! The void fraction a particle's drag sees from its cell's solid resolved along gravity
//! (`coupling.drag_void_fraction = "profile"`): the cell's solid is taken as a uniform slab
//! across the cell, as high as its centroid and its spread along gravity say, and the
//! particles in it see that slab's packing instead of the cell's average. The drag at that
//! packing and how it is handed to the fluid are the coupler's
//! (`src/engine/coupler/neighbourhood.rs`).
//!
//! Why: a cell that a bed's surface cuts averages the packed part below the surface with the
//! empty part above, and its particles get a loose suspension's drag; with 3-10 cells over a
//! bed's height, as real CFD-DEM beds have, the packed bed's pressure drop comes out several
//! per cent to 20 % below Ergun's (docs/models.md, "The bed's surface"). A packed layer that
//! straddles a face is not cured by it (each half is no denser than the other half beside
//! it): that is the `neighbourhood` kernel's case.
//!
//! How, per cell c of height dz along the gravity axis: each share V_pc = w_pc V_p a
//! particle's void-fraction model put in c is taken with the particle's own volume profile
//! along that axis (exact sphere slabs, pi (r^2 - t^2) dt) clipped to the cell, which gives
//! the share's mean height m_pc and its own variance s_pc. The slab's height is
//!
//!   L = min(dz, max(2 mu, sqrt(12 var), dz s_c / s_n)),
//!   var = N / (N - 1) (sum V m^2 / sum V - (sum V m / sum V)^2) + sum V s / sum V,
//!   N = (sum V)^2 / sum V^2,
//!
//! with mu the solid's centroid above the face towards the denser of the two neighbours
//! along the axis (a non-periodic end of the grid counts as solid below, where a bed rests,
//! and as empty above), s_c the cell's solid fraction and s_n that neighbour's:
//! - 2 mu is the bed-height definition Ergun's reference uses (twice the centroid), exact
//!   for a layer of spheres resting on a face;
//! - sqrt(12 var) is the height of a uniform slab of the solid's spread: no thinner than
//!   that (the factor N / (N - 1) takes the scatter of N shares about their own mean to the
//!   population's, so a cell of randomly placed shares reads L = dz on average; a cell of
//!   one share keeps L = dz);
//! - dz s_c / s_n: no denser than the neighbour the slab lies on, so that only a transition
//!   cell is read as a slab and a few particles in a freeboard are not packed into one.
//!
//! The cell's solid fraction over the slab is (1 - eps_c) dz / L; a particle sees the mean of
//! that over its cells, weighted as its volume went. A packed bed's top cell holding solid up
//! to a fraction f of its height gives L = f dz: the bed's own packing.
//!
//! Cells that are cut by walls or solid regions keep their own void fraction (their open
//! volume is not a box). The estimate needs the shares to lie where the particle is, which
//! `centre` and `divided` give; the kernels that put volume where the particle is not
//! (`trilinear`, `gaussian`, `big_particle`) and the smoothing are refused with it by the
//! scene's checks.

use crate::coupling::particle_cells::ParticleCells;
use crate::grid::Grid;
use crate::vec3::Vec3;

/// The volume profile of a sphere of radius `r` along one axis, clipped to [a, b] (relative
/// to its centre): (the clipped volume's share of the sphere, its mean, its variance). A
/// clip that misses the sphere gives a zero share at the nearest end of [a, b].
pub fn clipped_sphere_moments(r: f64, a: f64, b: f64) -> (f64, f64, f64) {
    let lo = a.max(-r);
    let hi = b.min(r);
    if hi <= lo {
        let at = if b <= -r { b } else { a };
        return (0.0, at, 0.0);
    }
    let r2 = r * r;
    // Antiderivatives of (r^2 - t^2) t^k for k = 0, 1, 2.
    let m0 = |t: f64| r2 * t - t * t * t / 3.0;
    let m1 = |t: f64| 0.5 * r2 * t * t - 0.25 * t.powi(4);
    let m2 = |t: f64| r2 * t.powi(3) / 3.0 - 0.2 * t.powi(5);
    let v0 = m0(hi) - m0(lo);
    let mean = (m1(hi) - m1(lo)) / v0;
    let var = ((m2(hi) - m2(lo)) / v0 - mean * mean).max(0.0);
    (v0 / (4.0 / 3.0 * r2 * r), mean, var)
}

/// What [`profile_void_fraction_into`] reads.
pub struct ProfileInput<'a> {
    pub grid: &'a Grid,
    /// The gravity axis (0, 1, 2).
    pub axis: usize,
    /// Whether gravity points along -axis (true) or +axis.
    pub down_is_minus: bool,
    pub position: &'a [Vec3],
    pub radius: &'a [f64],
    /// Each particle's cells and weights (the void-fraction stage's).
    pub cells: &'a ParticleCells,
    /// The cells' void fraction.
    pub cell_void_fraction: &'a [f64],
    /// The cells' open share (empty: every cell is whole).
    pub open: &'a [f64],
    pub min_void_fraction: f64,
}

/// Per-cell sums of the shares: volume, volume x mean, volume x mean^2, volume x own
/// variance, volume^2.
type Sums = [f64; 5];

/// The profile void fraction of every particle (see the module doc) into `out`, in
/// [min_void_fraction, 1]; `sums` is scratch, one entry per cell.
pub fn profile_void_fraction_into(p: &ProfileInput, sums: &mut Vec<Sums>, out: &mut Vec<f64>) {
    let g = p.grid;
    let a = p.axis;
    let dz = g.spacing[a];
    let length = g.max[a] - g.min[a];
    sums.clear();
    sums.resize(g.len(), [0.0; 5]);
    let n = p.position.len();
    for i in 0..n {
        let r = p.radius[i];
        let volume = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        for (cell, w) in p.cells.cells_of(i).iter().zip(p.cells.weights_of(i)) {
            let c = cell.0 as usize;
            let lo = g.min[a] + g.ijk(c)[a] as f64 * dz;
            // The cell's lower face relative to the centre, by the nearest image on a
            // periodic axis.
            let mut below = lo - p.position[i][a];
            if g.periodic[a] {
                below -= length * ((below + 0.5 * dz) / length).round();
            }
            let (_, mean, var) = clipped_sphere_moments(r, below, below + dz);
            // Heights within the cell, from its lower face.
            let m = mean - below;
            let v = w * volume;
            let s = &mut sums[c];
            s[0] += v;
            s[1] += v * m;
            s[2] += v * m * m;
            s[3] += v * var;
            s[4] += v * v;
        }
    }
    // The slab packing per cell, kept in the sums' first entry (a cell's slab reads its own
    // sums and its neighbours' void fractions, not their sums: one pass, in place).
    for (c, s) in sums.iter_mut().enumerate() {
        let eps_c = p.cell_void_fraction[c];
        let whole = p.open.is_empty() || p.open[c] >= 1.0;
        s[0] = if whole && s[0] > 0.0 {
            let height = slab_height(s, dz).max(anchored_height(p, c, s, dz));
            (1.0 - (1.0 - eps_c) * dz / height).max(p.min_void_fraction)
        } else {
            eps_c
        };
    }
    out.clear();
    out.extend((0..n).map(|i| {
        let (mut num, mut den) = (0.0, 0.0);
        for (cell, w) in p.cells.cells_of(i).iter().zip(p.cells.weights_of(i)) {
            num += w * sums[cell.0 as usize][0];
            den += w;
        }
        if den > 0.0 {
            (num / den).clamp(p.min_void_fraction, 1.0)
        } else {
            1.0
        }
    }));
}

/// The height of the slab the cell's solid fills from the face towards its denser
/// neighbour along the axis (a non-periodic end of the grid counts as solid below, where a
/// bed rests on it, and as empty above): twice the solid's centroid height above that face,
/// no less than the slab of the denser neighbour's packing; in (0, dz].
fn anchored_height(p: &ProfileInput, c: usize, s: &Sums, dz: f64) -> f64 {
    let g = p.grid;
    let a = p.axis;
    let ijk = g.ijk(c);
    let solid_of = |step: i64| -> f64 {
        match g.axis_index(a, ijk[a] as i64 + step) {
            Some(k) => {
                let mut n = ijk;
                n[a] = k;
                1.0 - p.cell_void_fraction[g.index(n[0], n[1], n[2])]
            }
            None if (step < 0) == p.down_is_minus => 1.0,
            None => 0.0,
        }
    };
    let mean = s[1] / s[0];
    let (below, above) = (solid_of(-1), solid_of(1));
    let from = if below >= above { mean } else { dz - mean };
    // No denser than the packing it lies on.
    let dense = below.max(above);
    let least = dz * (1.0 - p.cell_void_fraction[c]) / dense;
    (2.0 * from).max(least).clamp(f64::MIN_POSITIVE, dz)
}

/// The height L of the uniform slab with the cell's solid spread (see the module doc), in
/// (0, dz].
fn slab_height(s: &Sums, dz: f64) -> f64 {
    let total = s[0];
    let shares = total * total / s[4];
    if shares <= 1.0 + 1e-9 {
        return dz;
    }
    let mean = s[1] / total;
    let scatter = (s[2] / total - mean * mean).max(0.0) * shares / (shares - 1.0);
    let var = scatter + s[3] / total;
    (12.0 * var).sqrt().clamp(f64::MIN_POSITIVE, dz)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_sphere_has_the_moments_of_its_slabs() {
        // Whole: all of it, mean 0, variance r^2 / 5.
        let (share, mean, var) = clipped_sphere_moments(2.0, -5.0, 5.0);
        assert!((share - 1.0).abs() < 1e-14);
        assert!(mean.abs() < 1e-14);
        assert!((var - 0.8).abs() < 1e-14);
        // The upper half: half of it, mean 3 r / 8.
        let (share, mean, _) = clipped_sphere_moments(2.0, 0.0, 5.0);
        assert!((share - 0.5).abs() < 1e-14);
        assert!((mean - 0.75).abs() < 1e-14);
        // Missed: nothing, at the nearest end.
        assert_eq!(clipped_sphere_moments(1.0, 2.0, 3.0), (0.0, 2.0, 0.0));
        assert_eq!(clipped_sphere_moments(1.0, -3.0, -2.0), (0.0, -2.0, 0.0));
    }

    /// One column of `nz` cells of side `dx`; particles at `z` of radius `r`, each whole in
    /// the cell of its centre (the centre model).
    fn column(nz: usize, dx: f64, z: &[f64], r: f64) -> (Vec<f64>, Vec<f64>) {
        let grid = Grid::new(
            [0.0; 3],
            [dx, dx, dx * nz as f64],
            [1, 1, nz],
            [true, true, false],
        );
        let position: Vec<Vec3> = z.iter().map(|z| [0.5 * dx, 0.5 * dx, *z]).collect();
        let radius = vec![r; z.len()];
        let mut cells = ParticleCells::default();
        cells.clear();
        let mut solid = vec![0.0; nz];
        let v = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        for x in &position {
            let c = grid.locate(*x).unwrap();
            cells.cells.push(c);
            cells.weights.push(1.0);
            cells.offsets.push(cells.cells.len());
            solid[c.0 as usize] += v;
        }
        let eps: Vec<f64> = solid.iter().map(|s| 1.0 - s / grid.cell_volume()).collect();
        let input = ProfileInput {
            grid: &grid,
            axis: 2,
            down_is_minus: true,
            position: &position,
            radius: &radius,
            cells: &cells,
            cell_void_fraction: &eps,
            open: &[],
            min_void_fraction: 0.0,
        };
        let mut out = Vec::new();
        profile_void_fraction_into(&input, &mut Vec::new(), &mut out);
        (eps, out)
    }

    #[test]
    fn a_cell_filled_evenly_keeps_its_void_fraction_and_a_filled_bottom_is_seen_packed() {
        // 400 small spheres evenly through a cell of 1 m: the slab is the cell (to the
        // discreteness of the layers, 1 / 400).
        let r = 1e-3;
        let even: Vec<f64> = (0..400).map(|k| (k as f64 + 0.5) / 400.0).collect();
        let (eps, seen) = column(1, 1.0, &even, r);
        assert!(
            (seen[0] - eps[0]).abs() < 1e-3 * (1.0 - eps[0]),
            "{seen:?} {eps:?}"
        );
        // The same spheres in the bottom fifth: the slab is a fifth of the cell, and the
        // particles see five times the cell's solid fraction.
        let low: Vec<f64> = even.iter().map(|z| 0.2 * z).collect();
        let (eps, seen) = column(1, 1.0, &low, r);
        let packed = 1.0 - 5.0 * (1.0 - eps[0]);
        assert!(
            (seen[10] - packed).abs() < 0.01 * (1.0 - packed),
            "{} {packed}",
            seen[10]
        );
    }

    #[test]
    fn a_slab_is_no_denser_than_the_cell_it_lies_on() {
        // 80 spheres through the lower cell, 20 in the lowest tenth of the upper one: the
        // upper cell's slab is its lowest tenth by its centroid, but it cannot be packed
        // beyond the lower cell's solid fraction, four times the upper cell's.
        let r = 1e-3;
        let mut z: Vec<f64> = (0..80).map(|k| (k as f64 + 0.5) / 80.0).collect();
        z.extend((0..20).map(|k| 1.0 + 0.1 * (k as f64 + 0.5) / 20.0));
        let (eps, seen) = column(2, 1.0, &z, r);
        let lower = 1.0 - eps[0];
        assert!(
            (seen[90] - (1.0 - lower)).abs() < 1e-12,
            "{} {}",
            seen[90],
            1.0 - lower
        );
    }

    #[test]
    fn a_lone_particle_sees_its_cell() {
        let (eps, seen) = column(3, 0.01, &[0.011], 0.001);
        assert_eq!(seen[0], eps[1]);
    }
}
