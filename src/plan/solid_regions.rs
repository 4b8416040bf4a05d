//! The geometry of the fluid's solid regions: which cells are solid (their centre inside
//! a region) and the share of each cell's volume open to the flow (cut cells at a region's
//! boundary, sampled on a sub-grid).

use crate::grid::Grid;
use crate::scene::fluid::SolidRegion;
use crate::vec3::{self, Vec3};

/// Whether the point lies in the solid region (a cell is solid when its centre does).
pub fn region_contains(r: &SolidRegion, x: Vec3) -> bool {
    match r {
        SolidRegion::Box { min, max } => (0..3).all(|k| x[k] >= min[k] && x[k] <= max[k]),
        SolidRegion::OutsideCylinder {
            point,
            axis,
            radius,
        } => radial_distance(x, *point, *axis) > *radius,
    }
}

/// Distance of `x` from the line through `point` along `axis`, m.
fn radial_distance(x: Vec3, point: Vec3, axis: Vec3) -> f64 {
    vec3::norm(vec3::from_axis(x, point, vec3::normalize(axis)))
}

/// Whether the region's boundary may pass within `reach` of `x` (a cheap, conservative
/// test: only the cells it selects are sampled).
fn region_boundary_near(r: &SolidRegion, x: Vec3, reach: f64) -> bool {
    match r {
        SolidRegion::Box { min, max } => {
            let inside_grown = (0..3).all(|k| x[k] >= min[k] - reach && x[k] <= max[k] + reach);
            let inside_shrunk = (0..3).all(|k| x[k] >= min[k] + reach && x[k] <= max[k] - reach);
            inside_grown && !inside_shrunk
        }
        SolidRegion::OutsideCylinder {
            point,
            axis,
            radius,
        } => (radial_distance(x, *point, *axis) - radius).abs() <= reach,
    }
}

/// Sub-cell samples per axis for [`open_fractions`]: the fraction is exact to about
/// 1 / (2 n) of the cut length, 2 % of a cell here, well below the void fraction's own
/// resolution of one particle per cell.
pub const OPEN_FRACTION_SAMPLES: usize = 16;

/// The samples along each axis of a cell of sides `h`: [`OPEN_FRACTION_SAMPLES`], but no
/// closer than 1 / (16 n) of the cell's longest side. Cells within 16:1 keep n on every
/// axis; along the thin axis of a flat cell fewer samples place a cut as closely in metres
/// (the volume error stays below that of a cubic cell of the longest side), and the cost
/// stays that of a cubic cell: a grid of 4 x 4 x 10^6 cells in a round pipe, every cell cut,
/// took hours with 16^3 samples each.
pub fn samples_per_axis(h: Vec3) -> [usize; 3] {
    let n = OPEN_FRACTION_SAMPLES;
    let longest = h[0].max(h[1]).max(h[2]);
    std::array::from_fn(|a| {
        let wanted = (h[a] / longest * (n * n) as f64).ceil();
        if wanted.is_finite() && wanted >= 1.0 {
            (wanted as usize).min(n)
        } else {
            1
        }
    })
}

/// The share of each cell's volume outside every solid region: 0 for solid cells, 1 for
/// cells no region boundary comes near, else the share of an n x n x n sub-grid of sample
/// points (cell-centred) outside every region. Without it a box grid in a round pipe lets
/// the fluid flow through the part of the wall cells beyond the pipe wall, a bypass free
/// of particles that robs the bed of drag (cases/triplets_pipe.toml).
pub fn open_fractions(grid: &Grid, regions: &[SolidRegion], solid: &[bool]) -> Vec<f64> {
    let h = grid.spacing;
    let n = samples_per_axis(h);
    let reach = 0.5 * vec3::norm(h);
    (0..grid.len())
        .map(|c| {
            if solid[c] {
                return 0.0;
            }
            let x0 = grid.centre(grid.ijk(c));
            if !regions.iter().any(|r| region_boundary_near(r, x0, reach)) {
                return 1.0;
            }
            let mut open = 0usize;
            for k in 0..n[2] {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let f = |m: usize, a: usize| ((m as f64 + 0.5) / n[a] as f64 - 0.5) * h[a];
                        let x = [x0[0] + f(i, 0), x0[1] + f(j, 1), x0[2] + f(k, 2)];
                        if !regions.iter().any(|r| region_contains(r, x)) {
                            open += 1;
                        }
                    }
                }
            }
            open as f64 / (n[0] * n[1] * n[2]) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A round pipe of radius `r` along z through the origin, and the cells of `grid` whose
    /// centres lie outside it.
    fn round_pipe(grid: &Grid, r: f64) -> ([SolidRegion; 1], Vec<bool>) {
        let pipe = [SolidRegion::OutsideCylinder {
            point: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            radius: r,
        }];
        let solid = (0..grid.len())
            .map(|c| region_contains(&pipe[0], grid.centre(grid.ijk(c))))
            .collect();
        (pipe, solid)
    }

    #[test]
    fn flat_cells_are_sampled_no_closer_than_cubic_ones() {
        assert_eq!(samples_per_axis([1e-3, 2e-3, 1.6e-2]), [16, 16, 16]);
        assert_eq!(samples_per_axis([1e-2, 1e-2, 1e-4]), [16, 16, 3]);
        assert_eq!(samples_per_axis([6e-3, 6e-3, 1e-9]), [16, 16, 1]);
        // A thin slab of a round pipe: the cut, along the slab, is placed as on a cube.
        let r = 0.0127;
        let grid = Grid::new([-r, -r, 0.0], [r, r, 1e-6], [5, 5, 1], [false; 3]);
        let (pipe, solid) = round_pipe(&grid, r);
        let cube = Grid::new([-r, -r, 0.0], [r, r, 2.0 * r / 5.0], [5, 5, 1], [false; 3]);
        assert_eq!(
            open_fractions(&grid, &pipe, &solid),
            open_fractions(&cube, &pipe, &solid)
        );
    }

    #[test]
    fn open_fractions_of_a_round_pipe_sum_to_its_section() {
        // A 25.4 mm pipe on 5 x 5 x 2 cells (the triplet case's cross-section): the open
        // shares of the fluid cells sum to the pipe's area inside them. The pipe's area in
        // the four solid corner cells is what they miss; sampled independently here on a
        // fine lattice. Counting sub-grid points is exact but for the ~250 sub-squares the
        // circle crosses per layer, each off by at most half its area (s^2 / 2, s = h / 16)
        // with signs that vary: about sqrt(250) s^2 / 2 = 8e-7 m^2 in all; allowed 3 times
        // that, 0.5 % of the pipe's area (the fine lattice's own error is 50 times less).
        let r = 0.0127;
        let grid = Grid::new([-r, -r, 0.0], [r, r, 0.01], [5, 5, 2], [false; 3]);
        let (pipe, solid) = round_pipe(&grid, r);
        assert_eq!(solid.iter().filter(|s| **s).count(), 8);
        let open = open_fractions(&grid, &pipe, &solid);
        let a = grid.spacing[0] * grid.spacing[1];
        let layer: f64 = (0..25).map(|c| open[c] * a).sum();
        let m = 1000;
        let h = 2.0 * r / m as f64;
        let mut corners = 0.0;
        for j in 0..m {
            for i in 0..m {
                let x = [-r + (i as f64 + 0.5) * h, -r + (j as f64 + 0.5) * h, 0.0];
                let c = grid.locate(x).unwrap().0 as usize;
                if x[0].hypot(x[1]) <= r && solid[c] {
                    corners += h * h;
                }
            }
        }
        let pipe_area = std::f64::consts::PI * r * r;
        assert!(
            (layer + corners - pipe_area).abs() < 0.005 * pipe_area,
            "{layer} + {corners} vs {pipe_area}"
        );
        // Interior cells are whole, solid ones closed, cut ones in between.
        assert_eq!(open[grid.index(2, 2, 0)], 1.0);
        assert!(open.iter().zip(&solid).all(|(o, s)| !*s || *o == 0.0));
        assert!(open[grid.index(1, 0, 0)] > 0.5 && open[grid.index(1, 0, 0)] < 1.0);
    }
}
