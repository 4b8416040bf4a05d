//! What the face equations' drag took from each cell's solids beyond the cell's drag
//! (model A on the staggered grid), as a velocity: the coupling adds its drag to the
//! particles so that they get exactly the opposite of what the fluid took.
//!
//! The face equations (momentum.rs) count the drag of a cell's solids per half of a face's
//! control volume, each half at its own cell's packing: with r = eps_f / eps_c the half
//! holds r K_c (U_s - r u_f) (model A's pressure term there is eps_c grad p and the face's
//! equation is written with eps_f grad p). The particles of cell c get K_c (u_c - U_s) V_c
//! with u_c = (r_1 u_1 + r_2 u_2) / 2 (step.rs). Summed over the cell's two halves along each
//! axis the fluid took K_c V_c delta_c more, with
//!
//!   delta_c = sum_h (r_h - 1) (r_h u_h - U_s) / 2,
//!
//! zero where eps is uniform (r = 1). In a steady packed bed whose top lies on a face it is
//! the pressure force the bed's top half cell misses in the cell's averaged gradient (the
//! upper face straddles the empty cell above): with it the particles' support is
//! K u / eps exactly, Ergun's, and the exchange balances. The coupling gives each particle
//! k_p delta at its cells (the weights its drag was spread with), so the particles' sum is
//! the fluid's to round-off whatever the void-fraction model or smoothing. Fixed faces
//! (walls, inlets) carry no equation and no correction. Model B's halves count
//! K_c / eps_c (U_s - r u_f), whose sum is the particles' drag already: no correction.

use super::faces::FaceKind;
use super::NativeFluid;
use crate::fluid::spec::Formulation;
use crate::fluid::FluidExchange;

impl NativeFluid {
    /// Updates delta from this step's exchange and the new face velocities (model A with a
    /// drag; otherwise it stays empty: no correction).
    pub(super) fn update_drag_correction(&mut self, ex: &FluidExchange) {
        self.drag_correction.clear();
        if self.formulation != Formulation::A || ex.ksl.iter().all(|k| *k == 0.0) {
            return;
        }
        let g = &self.grid;
        self.drag_correction.resize(g.len(), [0.0; 3]);
        for k in 0..g.cells[2] {
            for j in 0..g.cells[1] {
                for i in 0..g.cells[0] {
                    let c = g.index(i, j, k);
                    if self.solid[c] || ex.ksl[c] == 0.0 {
                        continue;
                    }
                    let eps_c = ex.void_fraction[c];
                    for d in 0..3 {
                        let fs = &self.faces[d];
                        let mut sum = 0.0;
                        for f in [fs.of_cell([i, j, k], 0), fs.of_cell([i, j, k], 1)] {
                            if fs.kind[f] == FaceKind::Fixed {
                                continue;
                            }
                            let r = self.eps_face[d][f] / eps_c;
                            sum += (r - 1.0) * (r * self.u[d][f] - ex.particle_velocity[c][d]);
                        }
                        self.drag_correction[c][d] = 0.5 * sum;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::spec::FluidSpec;
    use crate::fluid::{EmptyExchange, FluidSide};
    use crate::grid::Grid;

    /// The drag the face equations take from the solids (momentum.rs, model A: each half of
    /// a face's control volume, V_c / 2, holds r K_c (U_s - r u_f)), summed over the faces of
    /// component `d`, N.
    fn face_drag(fluid: &NativeFluid, ex: &EmptyExchange, d: usize) -> f64 {
        let fs = &fluid.faces[d];
        let v = fluid.grid.cell_volume();
        let mut total = 0.0;
        for f in 0..fs.len() {
            if fs.kind[f] == FaceKind::Fixed {
                continue;
            }
            for c in fs.cells[f] {
                if c != super::super::faces::NONE {
                    let c = c as usize;
                    let r = fluid.eps_face[d][f] / ex.void_fraction[c];
                    total += 0.5
                        * v
                        * r
                        * ex.ksl[c]
                        * (ex.particle_velocity[c][d] - r * fluid.u[d][f]);
                }
            }
        }
        total
    }

    /// On a periodic box whose void fraction and drag jump from cell to cell, the faces'
    /// drag equals the cells' drag at their velocity, sum_c V_c K_c (U_s - u_c), minus
    /// K_c V_c delta_c, to round-off, along every axis; with a uniform void fraction delta
    /// vanishes.
    #[test]
    fn the_correction_makes_the_cells_drag_the_faces_drag() {
        let grid = Grid::new([0.0; 3], [0.03, 0.04, 0.05], [3, 4, 5], [true; 3]);
        let n = grid.len();
        let mut cfg = FluidSpec::new(grid.clone(), 1.2, 1.8e-5);
        cfg.gravity = [0.0, 0.0, -9.81];
        cfg.formulation = Formulation::A;
        let mut fluid = NativeFluid::new(cfg).unwrap();
        for uniform in [false, true] {
            let mut ex = EmptyExchange::new(n);
            for c in 0..n {
                let jump = ((c * 7919) % 13) as f64 / 13.0;
                ex.void_fraction[c] = if uniform { 0.45 } else { 0.36 + 0.6 * jump };
                ex.ksl[c] = 1e4 * (1.0 + jump);
                ex.particle_velocity[c] = [0.1 * jump, -0.05, 0.2 - 0.3 * jump];
            }
            for _ in 0..5 {
                fluid.advance(1e-4, &ex.view()).unwrap();
            }
            let v = grid.cell_volume();
            for d in 0..3 {
                let cells: f64 = (0..n)
                    .map(|c| {
                        v * ex.ksl[c]
                            * (ex.particle_velocity[c][d]
                                - fluid.velocity()[c][d]
                                - fluid.drag_correction()[c][d])
                    })
                    .sum();
                let faces = face_drag(&fluid, &ex, d);
                let scale: f64 = (0..n)
                    .map(|c| v * ex.ksl[c] * ex.particle_velocity[c][d].abs())
                    .sum();
                assert!(
                    (cells - faces).abs() < 1e-12 * scale,
                    "axis {d}: cells {cells} N, faces {faces} N"
                );
                let largest = fluid
                    .drag_correction()
                    .iter()
                    .fold(0.0f64, |m, x| m.max(x[d].abs()));
                if uniform {
                    assert!(largest < 1e-14, "uniform eps: delta {largest} m/s");
                } else {
                    assert!(largest > 1e-3, "jumping eps: delta {largest} m/s");
                }
            }
        }
    }
}
