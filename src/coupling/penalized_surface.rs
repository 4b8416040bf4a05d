//! Where a penalized sphere's no-slip surface lies on the grid: the penalization coefficient
//! of each cell near it, as pure functions of the grid, the sphere and the fluid.
//!
//! Penalizing every cell the sphere touches by its volume there, K_c = rho V_c / eta, forces
//! a cut cell's whole fluid to the body's velocity as soon as K dt / (rho V_cell) >> 1 (any
//! sliver of body, for a stiff eta): the no-slip surface then lies at the outer edge of the
//! cut cells and the staggered faces beyond them, and the sphere drags like one about a cell
//! wider (measured: 20 % slow at 6 cells per diameter, docs/bodies-and-clumps.md).
//!
//! Instead, a cell whose centre lies inside the sphere is penalized stiffly,
//! K_c = rho V_cell / eta, and a cell outside it (signed distance d_c > 0 from the surface to
//! its centre) next to one inside gets the coefficient that makes a linear velocity profile
//! vanishing on the true surface an exact steady solution of the discrete viscous operator
//! (the 7-point Laplacian, exact for linear fields): with its face neighbours n inside at
//! distances d_n <= 0,
//!
//!     K_c = mu V_cell sum_n (-d_n / d_c) / h_n^2,
//!
//! h_n the spacing towards n. For a wall parallel to the grid this is
//! K_c = mu V_cell (1 - s) / (s h^2), s = d_c / h in (0, 1): no forcing for a centre one cell
//! out (s = 1), stiff as the surface reaches the centre (s -> 0). The surface moves smoothly
//! with the body across the cells, and the coefficient does not depend on the fluid step (no
//! dt in it: the same steady state at any step). This is an immersed-boundary closure of the
//! viscous sublayer (first cells within the viscous, linear part of the boundary layer); it
//! needs cells inside the sphere: a sphere whose cells all have their centres outside
//! (under about a cell across) falls back to the volume penalization rho V_c / eta.

use crate::coupling::large_body::cell_offset;
use crate::grid::{CellIndex, Grid};
use crate::vec3;

/// Signed distance from the sphere's surface (centre `x`, radius `r`) to the centre of cell
/// `c`, m: negative inside (minimum image along periodic axes).
pub fn surface_distance(grid: &Grid, c: CellIndex, x: crate::vec3::Vec3, r: f64) -> f64 {
    vec3::norm(cell_offset(grid, c, x)) - r
}

/// The face neighbours of cell `c` with the spacing towards each.
fn neighbours(grid: &Grid, c: CellIndex) -> impl Iterator<Item = (CellIndex, f64)> + '_ {
    let ijk = grid.ijk(c.0 as usize);
    (0..3).flat_map(move |axis| {
        [-1i64, 1].into_iter().filter_map(move |step| {
            let i = grid.axis_index(axis, ijk[axis] as i64 + step)?;
            let mut n = ijk;
            n[axis] = i;
            Some((
                CellIndex(grid.index(n[0], n[1], n[2]) as u32),
                grid.spacing[axis],
            ))
        })
    })
}

/// Whether any of the sphere's `cells` has its centre inside it (the surface closure needs
/// one; else the body keeps the volume penalization).
pub fn has_inside_centre(grid: &Grid, cells: &[(CellIndex, f64)], x: vec3::Vec3, r: f64) -> bool {
    cells
        .iter()
        .any(|(c, _)| surface_distance(grid, *c, x, r) <= 0.0)
}

/// Adds to the sphere's `cells` (cell, its volume there) the cells outside it, not yet
/// listed, next to a cell whose centre is inside, with volume zero: the cells the surface
/// closure forces beside those the sphere covers.
pub fn add_surface_cells(grid: &Grid, x: vec3::Vec3, r: f64, cells: &mut Vec<(CellIndex, f64)>) {
    let listed: std::collections::BTreeSet<u32> = cells.iter().map(|(c, _)| c.0).collect();
    let mut extra = std::collections::BTreeSet::new();
    for (c, _) in cells.iter() {
        if surface_distance(grid, *c, x, r) > 0.0 {
            continue;
        }
        for (n, _) in neighbours(grid, *c) {
            if !listed.contains(&n.0) && surface_distance(grid, n, x, r) > 0.0 {
                extra.insert(n.0);
            }
        }
    }
    cells.extend(extra.into_iter().map(|c| (CellIndex(c), 0.0)));
}

/// The penalization coefficient of cell `c` near a sphere (module doc), kg/s: stiff,
/// rho V_cell / eta, for a centre inside; mu V_cell sum_n (-d_n / d_c) / h_n^2 over the face
/// neighbours inside for a centre outside, at most the stiff value; zero without a
/// neighbour inside.
pub fn surface_coefficient(
    grid: &Grid,
    c: CellIndex,
    x: vec3::Vec3,
    r: f64,
    density: f64,
    viscosity: f64,
    eta: f64,
) -> f64 {
    let v = grid.cell_volume();
    let stiff = density * v / eta;
    let d = surface_distance(grid, c, x, r);
    if d <= 0.0 {
        return stiff;
    }
    let mut sum = 0.0;
    for (n, h) in neighbours(grid, c) {
        let dn = surface_distance(grid, n, x, r);
        if dn <= 0.0 {
            sum += -dn / (d * h * h);
        }
    }
    (viscosity * v * sum).min(stiff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_wall_parallel_to_the_grid_gets_the_one_dimensional_coefficient() {
        // A sphere so large that its surface is flat across a cell: the cell outside next to
        // an inside one gets mu V (1 - s) / (s h^2); none one cell further out.
        let n = 10;
        let grid = Grid::new([0.0; 3], [0.1; 3], [n, n, n], [false; 3]);
        let h = 0.01;
        let (rho, mu, eta) = (1000.0, 0.1, 1e-5);
        let r = 100.0;
        for s in [0.1, 0.5, 0.9] {
            // The surface s h below the centre of cell (5, 5, 5), the sphere below it.
            let top = grid.centre([5, 5, 5])[2] - s * h;
            let x = [0.055, 0.055, top - r];
            let c = CellIndex(grid.index(5, 5, 5) as u32);
            let k = surface_coefficient(&grid, c, x, r, rho, mu, eta);
            let v = grid.cell_volume();
            let expected = mu * v * (1.0 - s) / (s * h * h);
            assert!(
                (k / expected - 1.0).abs() < 1e-6,
                "s {s}: {k} vs {expected}"
            );
            let below = CellIndex(grid.index(5, 5, 4) as u32);
            assert_eq!(
                surface_coefficient(&grid, below, x, r, rho, mu, eta),
                rho * v / eta
            );
            let above = CellIndex(grid.index(5, 5, 6) as u32);
            assert_eq!(surface_coefficient(&grid, above, x, r, rho, mu, eta), 0.0);
        }
    }

    #[test]
    fn surface_cells_are_the_outside_neighbours_of_inside_centres() {
        let grid = Grid::new([0.0; 3], [0.1; 3], [20, 20, 20], [false; 3]);
        let (x, r) = ([0.051, 0.049, 0.05], 0.02);
        let mut cells = Vec::new();
        crate::coupling::large_body::sphere_cell_volumes(&grid, x, r, &mut cells);
        let covered = cells.len();
        assert!(has_inside_centre(&grid, &cells, x, r));
        add_surface_cells(&grid, x, r, &mut cells);
        for (c, v) in &cells[covered..] {
            assert_eq!(*v, 0.0);
            let d = surface_distance(&grid, *c, x, r);
            // Outside, and within a cell diagonal of the surface.
            assert!(d > 0.0 && d < 0.005 * 3f64.sqrt(), "{d}");
        }
        // Every cell with a coefficient is listed.
        let listed: std::collections::BTreeSet<u32> = cells.iter().map(|e| e.0 .0).collect();
        for c in 0..grid.len() {
            let k = surface_coefficient(&grid, CellIndex(c as u32), x, r, 1000.0, 0.1, 1e-5);
            if k > 0.0 {
                assert!(
                    listed.contains(&(c as u32)),
                    "cell {c} with K = {k} not listed"
                );
            }
        }
    }
}
