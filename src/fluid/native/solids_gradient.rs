//! The pressure gradient the solids of each cell feel on the staggered grid (model A): each
//! face's gradient split between the two halves of its control volume by their drag, so
//! that a cell's particles feel the gradient of their own halves.
//!
//! The face equations (momentum.rs) take the drag per half of a face's control volume, each
//! half at its own cell's packing: with r = eps_f / eps_c, a half holds
//! D_c = K_c (U_s,c - r u_f) per unit volume at its interstitial velocity r u_f, and its
//! pressure term is eps_c grad p; the face's equation, written with eps_f grad p, counts
//! r D_c. In the drag-dominated steady state each half has its own gradient,
//! G_c = D_c / eps_c (up to the parts all terms share), and the face's gradient is their
//! mean. So the gradient of cell c's half of face f is taken as
//!
//!   G_{f,c} = G_f + D_c / eps_c - (1/|f|) sum_{c' of f} D_c' / eps_c'
//!
//! (|f| = 2, or 1 on an outlet face, where G_{f,c} = G_f), and the cell's solids feel the
//! mean of their halves' gradients over the cell's free faces along each axis. With the
//! particles' drag at the cell's interstitial velocity (step.rs) this hands the solids, summed
//! over each face, exactly what the face equations took from the fluid beyond its own
//! -eps_f grad p, drag and pressure together (unit test below), and each layer of a layered
//! steady bed its own support K u / eps. Where eps and the drag are uniform it is the cell's
//! gradient; where they vary smoothly the two faces' parts cancel to O(dz^2). The
//! averaged cell gradient instead gives a bed's top cell the mean of a face inside the bed
//! and a face straddling the empty cell above (3/4 of its gradient, the rest of the drag
//! missing from the particles), and pushes a loose cell next to a dense one with the dense
//! cell's gradient. Model B's pressure term is grad p, taken by the fluid whole: its solids
//! feel the cell's gradient.

use super::faces::{FaceKind, NONE};
use super::NativeFluid;
use crate::fluid::spec::Formulation;
use crate::fluid::FluidExchange;

impl NativeFluid {
    /// Updates the solids' pressure gradient from this step's exchange, the new face
    /// velocities and pressure (model A with a drag; otherwise it stays empty and the solids
    /// feel the cell's gradient).
    pub(super) fn update_solids_pressure_gradient(&mut self, ex: &FluidExchange) {
        self.solids_pressure_gradient.clear();
        if self.formulation != Formulation::A || ex.ksl.iter().all(|k| *k == 0.0) {
            return;
        }
        let g = &self.grid;
        self.solids_pressure_gradient.resize(g.len(), [0.0; 3]);
        // The drag per unit volume over the void fraction, D_c / eps_c, of the half of face
        // `f` in cell `c` (component d).
        let half = |d: usize, f: usize, c: usize| -> f64 {
            let eps_c = ex.void_fraction[c];
            let r = self.eps_face[d][f] / eps_c;
            ex.ksl[c] * (ex.particle_velocity[c][d] - r * self.u[d][f]) / eps_c
        };
        let mut out = std::mem::take(&mut self.solids_pressure_gradient);
        for k in 0..g.cells[2] {
            for j in 0..g.cells[1] {
                for i in 0..g.cells[0] {
                    let c = g.index(i, j, k);
                    if self.solid[c] {
                        continue;
                    }
                    for d in 0..3 {
                        let fs = &self.faces[d];
                        let (mut sum, mut n) = (0.0, 0.0);
                        for f in [fs.of_cell([i, j, k], 0), fs.of_cell([i, j, k], 1)] {
                            if fs.kind[f] == FaceKind::Fixed {
                                continue;
                            }
                            sum +=
                                self.face_gradient(d, f) + self.half_correction(ex, &half, d, f, c);
                            n += 1.0;
                        }
                        out[c][d] = if n > 0.0 { sum / n } else { 0.0 };
                    }
                }
            }
        }
        self.solids_pressure_gradient = out;
    }

    /// The correction of face `f`'s gradient in cell `c`'s half, Pa/m:
    /// D_c / eps_c - mean over the face's cells of D / eps, plus, in a cut cell, the share of
    /// the face's correction that the cell's wall part (1 - open) would hold, handed to the
    /// particles of the face's cells by their solid share s = open - eps: the face's
    /// particles then get sum_c s_c kappa_c = sum_c (1 - eps_c) (D_c / eps_c - mean), what
    /// the face's equation took beyond the plain average (the wall part takes no momentum).
    fn half_correction(
        &self,
        ex: &FluidExchange,
        half: &impl Fn(usize, usize, usize) -> f64,
        d: usize,
        f: usize,
        c: usize,
    ) -> f64 {
        let cells = self.faces[d].cells[f];
        let (mut mean, mut count) = (0.0, 0.0);
        for other in cells {
            if other != NONE {
                mean += half(d, f, other as usize);
                count += 1.0;
            }
        }
        let mean = mean / count;
        let own = half(d, f, c) - mean;
        if self.open_fraction.is_empty() {
            return own;
        }
        let (mut wall, mut solids) = (0.0, 0.0);
        for other in cells {
            if other != NONE {
                let o = other as usize;
                let open = self.open_fraction[o];
                wall += (1.0 - open) * (half(d, f, o) - mean);
                solids += (open - ex.void_fraction[o]).max(0.0);
            }
        }
        if solids > 0.0 {
            own + wall / solids
        } else {
            own
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::spec::FluidSpec;
    use crate::fluid::{EmptyExchange, FluidSide};
    use crate::grid::Grid;

    /// The solid share of cell `c` that particles hold: open share minus void fraction.
    fn solids(fluid: &NativeFluid, ex: &EmptyExchange, c: usize) -> f64 {
        fluid.open_fraction.get(c).copied().unwrap_or(1.0) - ex.void_fraction[c]
    }

    /// What the particles must get along axis `d`, N, as the face equations count it: minus
    /// the drag each half took (r K_c (U_s - r u_f) over V_c / 2) and the particles' share of
    /// the pressure force the fluid does not take, -s_c G_f V_c / 2 (a cut cell's wall part
    /// takes none).
    fn faces_take(fluid: &NativeFluid, ex: &EmptyExchange, d: usize) -> f64 {
        let fs = &fluid.faces[d];
        let v = fluid.grid.cell_volume();
        let mut total = 0.0;
        for f in 0..fs.len() {
            if fs.kind[f] == FaceKind::Fixed {
                continue;
            }
            for c in fs.cells[f] {
                if c != NONE {
                    let c = c as usize;
                    let r = fluid.eps_face[d][f] / ex.void_fraction[c];
                    let drag = r * ex.ksl[c] * (r * fluid.u[d][f] - ex.particle_velocity[c][d]);
                    let pressure = -solids(fluid, ex, c) * fluid.face_gradient(d, f);
                    total += 0.5 * v * (drag + pressure);
                }
            }
        }
        total
    }

    /// On a periodic box whose void fraction and drag jump from cell to cell (and with cut
    /// cells, open shares 0.5-1), the particles' drag at the cells' velocity plus their
    /// pressure force at the solids' gradient, sum_c V_c [K_c (u_c - U_s) - s_c G_s,c], is
    /// what the face equations took, to round-off, along every axis; with a uniform void
    /// fraction and drag the solids' gradient is the cell's.
    #[test]
    fn the_solids_get_what_the_faces_took() {
        let grid = Grid::new([0.0; 3], [0.03, 0.04, 0.05], [3, 4, 5], [true; 3]);
        let n = grid.len();
        for (uniform, cut) in [(false, false), (true, false), (false, true)] {
            let mut cfg = FluidSpec::new(grid.clone(), 1.2, 1.8e-5);
            cfg.gravity = [0.0, 0.0, -9.81];
            cfg.formulation = Formulation::A;
            if cut {
                cfg.open_fraction = (0..n)
                    .map(|c| 0.5 + 0.5 * ((c * 31) % 7) as f64 / 7.0)
                    .collect();
            }
            let open = cfg.open_fraction.clone();
            let mut fluid = NativeFluid::new(cfg).unwrap();
            let mut ex = EmptyExchange::new(n);
            for c in 0..n {
                let jump = if uniform {
                    0.5
                } else {
                    ((c * 7919) % 13) as f64 / 13.0
                };
                let o = open.get(c).copied().unwrap_or(1.0);
                // Solid share 0.04-0.64 of the cell, within its open share.
                let eps = if uniform { 0.45 } else { 0.36 + 0.6 * jump };
                ex.void_fraction[c] = o * eps;
                ex.ksl[c] = 1e4 * (1.0 + jump);
                ex.particle_velocity[c] = [0.1 * jump, -0.05, 0.2 - 0.3 * jump];
            }
            for _ in 0..5 {
                fluid.advance(1e-4, &ex.view()).unwrap();
            }
            let v = grid.cell_volume();
            for d in 0..3 {
                let particles: f64 = (0..n)
                    .map(|c| {
                        let drag =
                            ex.ksl[c] * (fluid.velocity()[c][d] - ex.particle_velocity[c][d]);
                        let pressure =
                            -solids(&fluid, &ex, c) * fluid.solids_pressure_gradient()[c][d];
                        v * (drag + pressure)
                    })
                    .sum();
                let faces = faces_take(&fluid, &ex, d);
                let scale: f64 = (0..n)
                    .map(|c| v * ex.ksl[c] * ex.particle_velocity[c][d].abs())
                    .sum();
                assert!(
                    (particles - faces).abs() < 1e-12 * scale,
                    "uniform {uniform}, cut {cut}, axis {d}: particles {particles} N, faces {faces} N"
                );
                let largest = (0..n).fold(0.0f64, |m, c| {
                    let s = fluid.solids_pressure_gradient()[c][d];
                    m.max((s - fluid.pressure_gradient()[c][d]).abs())
                });
                if uniform {
                    assert!(largest < 1e-9, "uniform: solids' gradient off by {largest}");
                } else {
                    assert!(largest > 1.0, "jumping: solids' gradient off by {largest}");
                }
            }
        }
    }
}
