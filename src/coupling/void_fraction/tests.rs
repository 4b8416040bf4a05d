//! Tests of the void-fraction models: volume conservation for every kernel, the clamp, the
//! closed cells and the smoothing.

use super::*;
use crate::grid::{CellIndex, Grid};
use crate::vec3::Vec3;
use std::f64::consts::PI;

#[test]
fn void_fraction_in_cut_cells_counts_the_open_volume() {
    // Two cells of 1 m^3: one whole, one half open, each holding 0.2 m^3 of particles:
    // the packing is 0.8 porous in the first, 0.6 in the second; a third, 0.25 open with
    // 0.24 m^3, clamps at 0.1 and reports the 0.24 - 0.9 * 0.25 m^3 it loses.
    let grid = Grid::new([0.0; 3], [3.0, 1.0, 1.0], [3, 1, 1], [false; 3]);
    let mut eps = Vec::new();
    let r = void_fraction_in_open_cells_into(
        &grid,
        &[0.2, 0.2, 0.24],
        &[1.0, 0.5, 0.25],
        0.1,
        &mut eps,
    );
    assert!((eps[0] - 0.8).abs() < 1e-15 && (eps[1] - 0.6).abs() < 1e-15);
    assert_eq!(eps[2], 0.1);
    assert_eq!(r.cells_clamped, 1);
    assert!((r.volume_lost - (0.24 - 0.9 * 0.25)).abs() < 1e-15);
    // Whole cells: the same as the plain function.
    let mut plain = Vec::new();
    void_fraction_from_solid_into(&grid, &[0.2, 0.3, 0.5], 0.1, &mut plain);
    void_fraction_in_open_cells_into(&grid, &[0.2, 0.3, 0.5], &[1.0; 3], 0.1, &mut eps);
    assert_eq!(plain, eps);
}

/// A small deterministic generator (SplitMix64), enough for test positions.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn all_spreadings(sigma: f64) -> Vec<Spreading> {
    VoidFractionModel::TABLE
        .iter()
        .map(|(m, _)| Spreading::new(*m, sigma))
        .collect()
}

fn volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

#[test]
fn names_and_unknown_name() {
    assert_eq!(
        VoidFractionModel::from_name("big_particle"),
        Ok(VoidFractionModel::BigParticle)
    );
    let e = VoidFractionModel::from_name("center").unwrap_err();
    assert!(e.contains("unknown void fraction model `center`"), "{e}");
    assert!(e.contains("did you mean `centre`"), "{e}");
    for n in VoidFractionModel::names() {
        assert!(e.contains(n));
    }
    for (m, _) in VoidFractionModel::TABLE {
        assert_eq!(Spreading::new(*m, 1.0).model(), *m);
    }
}

#[test]
fn divided_points_have_equal_weight_and_unit_directions() {
    for d in DIVIDED_DIRECTIONS {
        assert!((d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - 1.0).abs() < 1e-15);
    }
    assert_eq!(1 + 2 * DIVIDED_DIRECTIONS.len(), DIVIDED_POINTS);
    // The shells sit near the volume centroids of equal-volume shells (1/29, 14/29, 14/29 of
    // the sphere): 3/4 (b^4 - a^4) / (b^3 - a^3) = 0.628 and 0.909 of R.
    let a = (1.0f64 / 29.0).cbrt();
    let b = (15.0f64 / 29.0).cbrt();
    let m1 = 0.75 * (b.powi(4) - a.powi(4)) / (b.powi(3) - a.powi(3));
    let m2 = 0.75 * (1.0 - b.powi(4)) / (1.0 - b.powi(3));
    assert!((DIVIDED_SHELL_RADII[0] - m1).abs() < 0.01, "{m1}");
    assert!((DIVIDED_SHELL_RADII[1] - m2).abs() < 0.01, "{m2}");
}

/// Solid volume in cells plus the reported outside volume is the particle volume, for
/// random particles (some straddling the non-periodic sides, some wrapping).
#[test]
fn volume_is_conserved_for_every_model() {
    for periodic in [[false, false, false], [true, false, true]] {
        let grid = Grid::new([0.0; 3], [1.0, 0.8, 0.6], [10, 8, 6], periodic);
        let mut rng = Rng(7);
        let n = 400;
        let positions: Vec<Vec3> = (0..n)
            .map(|_| {
                [
                    1.2 * rng.next() - 0.1,
                    1.0 * rng.next() - 0.1,
                    0.8 * rng.next() - 0.1,
                ]
            })
            .collect();
        let radii: Vec<f64> = (0..n).map(|_| 0.01 + 0.09 * rng.next()).collect();
        let total: f64 = radii.iter().map(|&r| volume(r)).sum();
        for s in all_spreadings(0.07) {
            let out = spread_solid_volume(&grid, s, &positions, &radii);
            let inside: f64 = out.solid_volume.iter().sum();
            let err = (inside + out.report.volume_outside - total).abs() / total;
            assert!(err < 1e-13, "{s:?} {periodic:?}: {err}");
            assert!(out.report.particles_outside > 0, "{s:?}");
            assert_eq!(out.particle_cells.len(), n);
            // Per-particle weights: in (0, 1], no repeated cell, summing to <= 1.
            for p in 0..n {
                let cells = out.particle_cells.cells_of(p);
                let w = out.particle_cells.weights_of(p);
                let sum: f64 = w.iter().sum();
                assert!(sum <= 1.0 + 1e-12);
                assert!(w.iter().all(|&x| x > 0.0 && x <= 1.0 + 1e-12));
                let mut sorted = cells.to_vec();
                sorted.sort();
                sorted.dedup();
                assert_eq!(sorted.len(), cells.len(), "{s:?}: repeated cell");
            }
        }
    }
}

/// The threaded spreading gives the sequential result to the last bit, on two threads and
/// with particles spanning several pieces.
#[test]
fn threaded_spreading_is_the_sequential_one_bit_for_bit() {
    use crate::coupling::void_fraction::spread::SPREAD_PIECE;
    let grid = Grid::new([0.0; 3], [1.0, 0.8, 0.6], [10, 8, 6], [true, false, false]);
    let mut rng = Rng(11);
    let n = 2 * SPREAD_PIECE + 37;
    let positions: Vec<Vec3> = (0..n)
        .map(|_| [1.2 * rng.next() - 0.1, 0.8 * rng.next(), 0.6 * rng.next()])
        .collect();
    let radii: Vec<f64> = (0..n).map(|_| 0.01 + 0.05 * rng.next()).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for s in all_spreadings(0.05) {
        let sequential = spread_solid_volume(&grid, s, &positions, &radii);
        let mut threaded = SolidVolume::default();
        let mut pieces = Vec::new();
        pool.install(|| {
            spread_solid_volume_threaded(&grid, s, &positions, &radii, &mut threaded, &mut pieces)
        });
        assert_eq!(threaded, sequential, "{s:?}");
        assert_eq!(pieces.len(), 3);
    }
}

#[test]
fn particles_inside_have_weights_summing_to_one() {
    let grid = Grid::new([0.0; 3], [1.0; 3], [10, 10, 10], [false; 3]);
    let mut rng = Rng(3);
    let positions: Vec<Vec3> = (0..200)
        .map(|_| {
            [
                0.15 + 0.7 * rng.next(),
                0.15 + 0.7 * rng.next(),
                0.15 + 0.7 * rng.next(),
            ]
        })
        .collect();
    let radii = vec![0.12; 200];
    for s in all_spreadings(0.04) {
        let out = spread_solid_volume(&grid, s, &positions, &radii);
        assert_eq!(out.report, SpreadReport::default(), "{s:?}");
        for p in 0..200 {
            let sum: f64 = out.particle_cells.weights_of(p).iter().sum();
            assert!((sum - 1.0).abs() < 1e-13, "{s:?}: {sum}");
        }
    }
}

#[test]
fn kernels_put_the_volume_where_expected() {
    let grid = Grid::new([0.0; 3], [1.0; 3], [4, 4, 4], [false; 3]);
    let x = [0.3, 0.3, 0.3];
    let r = 0.01;
    // Centre: one cell, (1, 1, 1).
    let out = spread_solid_volume(&grid, Spreading::Centre, &[x], &[r]);
    assert_eq!(
        out.particle_cells.cells_of(0),
        &[CellIndex(grid.index(1, 1, 1) as u32)]
    );
    // Trilinear at a cell centre: all in that cell; halfway between two centres along x:
    // half each.
    let c = grid.centre([1, 2, 3]);
    let out = spread_solid_volume(&grid, Spreading::Trilinear, &[c], &[r]);
    assert_eq!(
        out.particle_cells.cells_of(0),
        &[CellIndex(grid.index(1, 2, 3) as u32)]
    );
    let h = [0.5, c[1], c[2]];
    let out = spread_solid_volume(&grid, Spreading::Trilinear, &[h], &[r]);
    assert_eq!(out.particle_cells.weights_of(0), &[0.5, 0.5]);
    // Trilinear between the wall and the first centre folds onto the boundary cell.
    let out = spread_solid_volume(&grid, Spreading::Trilinear, &[[0.05, c[1], c[2]]], &[r]);
    assert_eq!(
        out.particle_cells.cells_of(0),
        &[CellIndex(grid.index(0, 2, 3) as u32)]
    );
    // Big particle: a sphere of radius 0.3 about the grid centre covers the 8 cell
    // centres at distance sqrt(3) * 0.125 = 0.2165 (the next ring is at 0.415).
    let out = spread_solid_volume(&grid, Spreading::BigParticle, &[[0.5; 3]], &[0.3]);
    assert_eq!(out.particle_cells.cells_of(0).len(), 8);
    assert!(out.particle_cells.weights_of(0).iter().all(|&w| w == 0.125));
    // ... and a small one falls back to the centre's cell.
    let out = spread_solid_volume(&grid, Spreading::BigParticle, &[x], &[r]);
    assert_eq!(out.particle_cells.weights_of(0), &[1.0]);
    // Divided: a small particle well inside one cell keeps all 29 points there.
    let out = spread_solid_volume(&grid, Spreading::Divided, &[c], &[r]);
    assert_eq!(out.particle_cells.cells_of(0).len(), 1);
    assert!((out.particle_cells.weights_of(0)[0] - 1.0).abs() < 1e-15);
    // Gaussian: symmetric about a cell centre, largest there.
    let out = spread_solid_volume(&grid, Spreading::Gaussian { sigma: 0.2 }, &[c], &[r]);
    let w = out.particle_cells.weights_of(0);
    let cells = out.particle_cells.cells_of(0);
    let at = cells
        .iter()
        .position(|&q| q.0 as usize == grid.index(1, 2, 3))
        .unwrap();
    assert!(w.iter().all(|&v| v <= w[at]));
}

#[test]
fn periodic_axes_wrap() {
    let grid = Grid::new([0.0; 3], [1.0; 3], [4, 4, 4], [true, false, false]);
    let c = grid.centre([0, 1, 1]);
    // A trilinear particle just inside the low x side shares with the last x cell.
    let x = [0.05, c[1], c[2]];
    let out = spread_solid_volume(&grid, Spreading::Trilinear, &[x], &[0.01]);
    let cells: Vec<usize> = out
        .particle_cells
        .cells_of(0)
        .iter()
        .map(|q| q.0 as usize)
        .collect();
    assert_eq!(cells.len(), 2);
    assert!(cells.contains(&grid.index(3, 1, 1)) && cells.contains(&grid.index(0, 1, 1)));
    // The same position shifted by one period gives the same split.
    let shifted = spread_solid_volume(&grid, Spreading::Trilinear, &[[1.05, c[1], c[2]]], &[0.01]);
    assert_eq!(shifted.particle_cells.cells, out.particle_cells.cells);
    for (a, b) in shifted
        .particle_cells
        .weights
        .iter()
        .zip(&out.particle_cells.weights)
    {
        assert!((a - b).abs() < 1e-14);
    }
    // A big particle wider than the periodic length does not repeat cells.
    let g1 = Grid::new([0.0; 3], [0.2, 1.0, 1.0], [2, 10, 10], [true, false, false]);
    let out = spread_solid_volume(&g1, Spreading::BigParticle, &[[0.1, 0.5, 0.5]], &[0.3]);
    let s: f64 = out.solid_volume.iter().sum();
    assert!((s - volume(0.3)).abs() < 1e-14);
}

/// Moves one particle across a cell face in small steps and records the largest change
/// of one cell's solid volume between steps, as a fraction of V_p.
fn largest_jump(s: Spreading) -> f64 {
    let grid = Grid::new([0.0; 3], [1.0; 3], [10, 10, 10], [false; 3]);
    let r = 0.04; // diameter 0.8 cells
    let steps = 400;
    let mut last: Option<Vec<f64>> = None;
    let mut worst = 0.0f64;
    for n in 0..=steps {
        // From x = 0.43 to 0.57 across the face at x = 0.5.
        let x = [0.43 + 0.14 * n as f64 / steps as f64, 0.55, 0.55];
        let out = spread_solid_volume(&grid, s, &[x], &[r]);
        if let Some(prev) = &last {
            for (a, b) in prev.iter().zip(&out.solid_volume) {
                worst = worst.max((a - b).abs() / volume(r));
            }
        }
        last = Some(out.solid_volume);
    }
    worst
}

#[test]
fn centre_jumps_while_divided_and_trilinear_are_smoother() {
    let centre = largest_jump(Spreading::Centre);
    let divided = largest_jump(Spreading::Divided);
    let trilinear = largest_jump(Spreading::Trilinear);
    let gaussian = largest_jump(Spreading::Gaussian { sigma: 0.05 });
    // Centre: the whole volume changes cell at once.
    assert!((centre - 1.0).abs() < 1e-12, "{centre}");
    // Divided: at most the points that share an x offset cross together: the centre and
    // the 4 axis points per shell off x (9 of 29 = 0.31), or 4 diagonal points (0.14).
    assert!(divided <= 9.0 / 29.0 + 1e-12 && divided > 0.1, "{divided}");
    // Trilinear: continuous; a step of 0.14/400 = 0.0035 cells moves at most 0.0035 V_p.
    assert!(trilinear < 0.004, "{trilinear}");
    // Gaussian: continuous except where cell centres enter the 3 sigma ball, each with
    // e^-4.5 = 0.011 of the peak weight (measured: 0.010 of V_p).
    assert!(gaussian < 0.02, "{gaussian}");
}

#[test]
fn clamp_reports_the_excess() {
    let grid = Grid::new([0.0; 3], [1.0; 3], [2, 1, 1], [false; 3]);
    let v = grid.cell_volume(); // 0.5
    let solid = [0.45, 0.1];
    let (eps, report) = void_fraction_from_solid(&grid, &solid, 0.2);
    // Cell 0 may hold at most 0.8 * 0.5 = 0.4: 0.05 lost.
    assert_eq!(eps[0], 0.2);
    assert!((eps[1] - (1.0 - 0.1 / v)).abs() < 1e-15);
    assert_eq!(report.cells_clamped, 1);
    assert!((report.volume_lost - 0.05).abs() < 1e-15);
    // Kept + lost = solid.
    let kept: f64 = eps.iter().map(|e| (1.0 - e) * v).sum();
    assert!((kept + report.volume_lost - 0.55).abs() < 1e-15);
    let (_, none) = void_fraction_from_solid(&grid, &[0.1, 0.1], 0.2);
    assert_eq!(none, ClampReport::default());
}

#[test]
fn smoothing_conserves_and_lowers_the_maximum() {
    for periodic in [[false; 3], [true, true, false]] {
        let grid = Grid::new([0.0; 3], [1.0, 1.0, 0.5], [10, 10, 5], periodic);
        let mut field = vec![0.0; grid.len()];
        field[grid.index(0, 5, 2)] = 1.0; // at a side, so the boundary matters
        field[grid.index(7, 7, 4)] = 0.5;
        let before: f64 = field.iter().sum();
        let mut scratch = Vec::new();
        let rep = smooth_diffusion(&grid, &mut field, &[], 0.15, &mut scratch);
        let after: f64 = field.iter().sum();
        assert!((after - before).abs() < 1e-14, "{before} {after}");
        let max = field.iter().cloned().fold(0.0, f64::max);
        assert!(max < 0.5, "{max}");
        assert!(field.iter().all(|&f| f >= 0.0));
        // 2 L^2 sum 1/dx^2 = 2 * 0.0225 * 300 = 13.5 -> 14 sub-steps.
        assert_eq!(rep.substeps, 14);
    }
}

#[test]
fn smoothing_keeps_out_of_closed_cells_and_an_even_packing_in_cut_ones() {
    // A row of 6 cells: the first closed, the second half open, the rest whole.
    let grid = Grid::new([0.0; 3], [6.0, 1.0, 1.0], [6, 1, 1], [false; 3]);
    let open = [0.0, 0.5, 1.0, 1.0, 1.0, 1.0];
    // The same solid fraction 0.3 of the open volume everywhere: nothing moves.
    let even: Vec<f64> = open.iter().map(|o| 0.3 * o).collect();
    let mut field = even.clone();
    smooth_diffusion(&grid, &mut field, &open, 1.5, &mut Vec::new());
    for (a, b) in field.iter().zip(&even) {
        assert!((a - b).abs() < 1e-15, "{field:?}");
    }
    // A lump next to the closed cell spreads, conserved, and none of it enters there.
    let mut field = vec![0.0, 0.4, 0.0, 0.0, 0.0, 0.0];
    let rep = smooth_diffusion(&grid, &mut field, &open, 1.5, &mut Vec::new());
    assert!(rep.substeps > 1);
    assert_eq!(field[0], 0.0);
    assert!((field.iter().sum::<f64>() - 0.4).abs() < 1e-15, "{field:?}");
    // Monotone in the open volume's solid fraction: no new extremum (the lump's 0.8).
    let phi: Vec<f64> = (1..6).map(|c| field[c] / open[c]).collect();
    assert!(phi.iter().all(|f| (0.0..0.8).contains(f)), "{phi:?}");
    assert!(phi.windows(2).all(|w| w[0] >= w[1]), "{phi:?}");
}

#[test]
fn transposed_smoothing_is_the_adjoint() {
    // <S s, g> = <s, S^T g> to round-off, whole cells and cut ones, periodic or not.
    let grid = Grid::new([0.0; 3], [1.0, 0.8, 0.6], [6, 5, 4], [true, false, false]);
    let n = grid.len();
    let pseudo = |c: usize, a: f64| ((c as f64 * a).sin() + 1.3).abs();
    let s0: Vec<f64> = (0..n).map(|c| pseudo(c, 0.7)).collect();
    let g0: Vec<f64> = (0..n).map(|c| pseudo(c, 1.9) - 0.6).collect();
    let cut: Vec<f64> = (0..n)
        .map(|c| match c % 7 {
            0 => 0.0,
            1 => 0.35,
            2 => 0.8,
            _ => 1.0,
        })
        .collect();
    for open in [Vec::new(), cut] {
        let (mut s, mut g) = (s0.clone(), g0.clone());
        smooth_diffusion(&grid, &mut s, &open, 0.2, &mut Vec::new());
        smooth_diffusion_transposed(&grid, &mut g, &open, 0.2, &mut Vec::new());
        let lhs: f64 = s.iter().zip(&g0).map(|(a, b)| a * b).sum();
        let rhs: f64 = s0.iter().zip(&g).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-12 * lhs.abs(), "{lhs} {rhs}");
        assert!(s != s0 && g != g0);
    }
}

#[test]
fn particle_volume_leaves_closed_cells_for_its_open_ones() {
    // Cells of 1 m^3 in a row, the first closed: a divided sphere of radius 0.4 m on the
    // face between cells 0 and 1 puts some satellites in each. Afterwards cell 0 holds
    // nothing, the particle's weights sum to 1 over its open cells, in the same
    // proportions as before, and the total solid volume is the sphere's.
    let grid = Grid::new([0.0; 3], [3.0, 1.0, 1.0], [3, 1, 1], [false; 3]);
    let open = [0.0, 1.0, 1.0];
    let r = 0.4;
    let x = [[1.0 + 1e-9, 0.5, 0.5], [2.5, 0.5, 0.5]];
    let mut out = SolidVolume::default();
    spread_solid_volume_into(&grid, Spreading::Divided, &x, &[r, r], &mut out);
    assert!(out.solid_volume[0] > 0.0);
    let before = out.clone();
    let rep = move_out_of_closed_cells(&open, &[r, r], &mut out);
    let v = 4.0 / 3.0 * PI * r.powi(3);
    assert_eq!(rep.particles_moved, 1);
    assert!((rep.volume_moved - before.solid_volume[0]).abs() < 1e-15);
    assert_eq!(rep.volume_stranded, 0.0);
    assert_eq!(out.solid_volume[0], 0.0);
    assert!((out.solid_volume.iter().sum::<f64>() - 2.0 * v).abs() < 1e-14);
    assert!(out.particle_cells.cells_of(0).iter().all(|c| c.0 != 0));
    let w: f64 = out.particle_cells.weights_of(0).iter().sum();
    assert!((w - 1.0).abs() < 1e-14);
    // Cell 1 got all of the first particle's open share: it is its only open cell.
    assert!((out.solid_volume[1] - v).abs() < 1e-14);
    // The second particle is untouched.
    assert_eq!(
        out.particle_cells.cells_of(1),
        before.particle_cells.cells_of(1)
    );
    assert_eq!(
        out.particle_cells.weights_of(1),
        before.particle_cells.weights_of(1)
    );
    // A particle wholly in closed cells stays and is reported.
    let mut out = SolidVolume::default();
    spread_solid_volume_into(&grid, Spreading::Centre, &[[0.5; 3]], &[r], &mut out);
    let rep = move_out_of_closed_cells(&open, &[r], &mut out);
    assert_eq!(rep.particles_moved, 0);
    assert!((rep.volume_stranded - v).abs() < 1e-15);
    assert!((out.solid_volume[0] - v).abs() < 1e-15);
}

#[test]
fn smoothing_spreads_a_point_like_a_gaussian_of_sqrt2_l() {
    // 1-D check along x with a fine grid: variance after smoothing = 2 L^2.
    let n = 201;
    let grid = Grid::new([0.0; 3], [2.01, 0.01, 0.01], [n, 1, 1], [false; 3]);
    let mut field = vec![0.0; n];
    field[100] = 1.0;
    let l = 0.1;
    smooth_diffusion(&grid, &mut field, &[], l, &mut Vec::new());
    let x0 = grid.centre([100, 0, 0])[0];
    let var: f64 = (0..n)
        .map(|i| field[i] * (grid.centre([i, 0, 0])[0] - x0).powi(2))
        .sum();
    assert!((var - 2.0 * l * l).abs() < 1e-3 * 2.0 * l * l, "{var}");
}
