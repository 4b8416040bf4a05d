//! The balances the engine checks after each coupling step: the void fraction's volume
//! against the particles' solid volume, and the momentum the exchange puts on the fluid
//! against what the particles feel (sums of the same numbers in another order: equal to
//! round-off, [`BALANCE_TOLERANCE`]).

use crate::grid::Grid;
use crate::vec3::{self, Vec3};

/// Relative imbalance of the void fraction's volume or of the momentum exchange beyond
/// which a step counts as unbalanced in [`RunChecks`]: both are sums of the same numbers
/// in a different order, so anything above round-off (1e-12 of ~1e6 terms) is a bug.
pub const BALANCE_TOLERANCE: f64 = 1e-9;

/// Volume balance of the void fraction, relative to the solid volume it should hold
/// (`total`: the particles' volume, a large body's by its model's solid share):
/// |sum_c (1 - eps_c) theta_c V_c + clamped + outside - total| / total, with the volume the
/// clamp at the minimum void fraction and the grid's edge lost in this step and theta_c the
/// cell's open share (`open`; empty: every cell open).
pub fn volume_imbalance(
    grid: &Grid,
    void_fraction: &[f64],
    open: &[f64],
    total: f64,
    clamped: f64,
    outside: f64,
) -> f64 {
    if total == 0.0 {
        return 0.0;
    }
    let v = grid.cell_volume();
    let solid: f64 = void_fraction
        .iter()
        .enumerate()
        .map(|(c, e)| {
            // The packing's void fraction counts over the cell's open part.
            let share = match open.get(c) {
                Some(o) if *o > 0.0 => *o,
                _ => 1.0,
            };
            (1.0 - e) * share * v
        })
        .sum();
    (solid + clamped + outside - total).abs() / total
}

/// Relative imbalance |F_fluid + F_particles| / max(|F_fluid|, |F_particles|) (0 when both
/// vanish).
pub fn exchange_imbalance(on_fluid: Vec3, on_particles: Vec3) -> f64 {
    let scale = vec3::norm(on_fluid).max(vec3::norm(on_particles));
    if scale == 0.0 {
        0.0
    } else {
        vec3::norm(vec3::add(on_fluid, on_particles)) / scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::exchange::ExchangeFields;

    #[test]
    fn volume_balance_counts_clamp_and_outside() {
        let g = Grid::new([0.0; 3], [1.0; 3], [1, 1, 1], [false; 3]);
        let r = 0.1f64;
        let vp = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        // Half of it in the cell, a quarter clamped, a quarter outside.
        let eps = [1.0 - 0.5 * vp];
        assert!(volume_imbalance(&g, &eps, &[], vp, 0.25 * vp, 0.25 * vp) < 1e-12);
        assert!((volume_imbalance(&g, &eps, &[], vp, 0.0, 0.25 * vp) - 0.25).abs() < 1e-9);
    }

    #[test]
    fn exchange_balance_of_opposite_forces_is_zero() {
        let g = Grid::new([0.0; 3], [2.0, 1.0, 1.0], [2, 1, 1], [false; 3]);
        let fields = ExchangeFields {
            k_sl: vec![2.0, 0.0],
            u_s: vec![[1.0, 0.0, 0.0], [0.0; 3]],
            explicit_source: vec![[0.0; 3], [0.0, 0.0, -3.0]],
        };
        let u = [[0.5, 0.0, 0.0], [0.0; 3]];
        // Cell volume 1: 2 * (1 - 0.5) = 1 in x, -3 in z.
        let f = crate::coupling::exchange::force_on_cells(
            &crate::coupling::exchange::CellVolumes::of_grid(&g),
            &fields,
            &u,
        );
        assert!((f[0] - 1.0).abs() < 1e-12 && (f[2] + 3.0).abs() < 1e-12);
        assert!(exchange_imbalance(f, [-1.0, 0.0, 3.0]) < 1e-12);
        assert!(exchange_imbalance(f, [1.0, 0.0, 3.0]) > 0.5);
        assert_eq!(exchange_imbalance([0.0; 3], [0.0; 3]), 0.0);
    }
}
