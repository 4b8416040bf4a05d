//! Momentum exchange of a large body (a sphere many cells wide) with the fluid, as pure
//! functions of cell data: the body's volume in each cell it covers, and per cell the drag
//! coefficient K_c of F_c = K_c (u_c - U_s), for three models:
//!
//! - **fictitious particles** (Tsuji, Higashida, Okuyama, Tanaka & Kawaguchi, "Fictitious
//!   particle method: a numerical model for flows including dense solids with large size
//!   differences", AIChE J. 60 (2014) 1606): for the fluid only, the body is an agglomerate
//!   of particles of diameter d_fic at solid fraction alpha_fic. In a cell holding real
//!   particles (solid fraction phi_r, Sauter diameter d_r) and fictitious ones
//!   (phi_f = alpha_fic V_body,c / V_cell) the mixture is locally homogeneous: the binary
//!   drag is Gidaspow's (Ergun for eps <= 0.8, Wen & Yu above) at eps = 1 - phi_r - phi_f
//!   with the cell's Sauter mean diameter <d> = (phi_r + phi_f) / (phi_r / d_r + phi_f / d_fic),
//!   i.e. beta / phi per unit solid volume, and the body's share is its fictitious volume:
//!   K_c = (beta / phi) alpha_fic V_body,c;
//! - **volume penalization** (Kolomenskiy & Schneider, J. Comput. Phys. 228 (2009) 5687),
//!   the limit of small, dense fictitious particles: the fluid inside the body is forced to
//!   its velocity by rho / eta (U_s - u), K_c = rho V_body,c / eta, eta the permeability
//!   over the viscosity (s);
//! - **big particle** (the conventional model for a particle larger than cells): one drag
//!   law for the whole body at its own diameter and the mean void fraction of its cells.
//!
//! The body's surface in cell c moves at U_s + w x r_c (r_c from the body's centre to the
//! cell's centre). Its force is sum_c K_c (u_c - U_s - w x r_c) = K (u_b - U_s), K = sum_c
//! K_c and u_b = sum_c K_c (u_c - w x r_c) / K, so the engine's implicit particle drag
//! applies unchanged; its torque is sum_c r_c x K_c (u_c - U_s - w x r_c). The fluid gets
//! back exactly -K_c (u_c - U_s - w x r_c) in cell c: implicitly through the weights
//! K_c / K at the body's velocity, and the turning part K_c w x r_c as an explicit source
//! (engine/body_coupling.rs), so that linear and angular momentum both balance to round-off.

use crate::coupling::drag::{drag_coefficient, DragInput, DragLaw};
use crate::coupling::forces::{buoyancy_force, pressure_gradient_force, sphere_volume};
use crate::grid::{CellIndex, Grid};
use crate::vec3::{self, Vec3};
use std::f64::consts::PI;

/// Sub-samples per axis of a cell the body's surface crosses: 4^3 = 64 points, so a cut
/// cell's volume is known to about 1/64 of it; the sum is then scaled to the exact sphere
/// volume (bookkeeping exact to round-off).
pub const CELL_SAMPLES: usize = 4;

/// How a body exchanges momentum with the fluid, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodyExchange {
    /// `d_fic` (m), `alpha_fic` (solid fraction).
    Fictitious { d_fic: f64, alpha_fic: f64 },
    /// The scene's drag law at the body's diameter.
    BigParticle { law: DragLaw },
    /// Penalization time `eta` (s).
    Penalization { eta: f64 },
}

impl BodyExchange {
    /// The part of the body's volume that counts as solid in the fluid's void fraction:
    /// alpha_fic for fictitious particles, all of it for the big particle, none for
    /// penalization (the fluid fills the body and is forced to move with it).
    pub fn solid_share(self) -> f64 {
        match self {
            BodyExchange::Fictitious { alpha_fic, .. } => alpha_fic,
            BodyExchange::BigParticle { .. } => 1.0,
            BodyExchange::Penalization { .. } => 0.0,
        }
    }

    /// Whether the body's inside is fluid that the coupling forces to move with it
    /// (penalization), rather than real fluid of the model (fictitious particles) or none.
    pub fn inside_is_fluid(self) -> bool {
        matches!(self, BodyExchange::Penalization { .. })
    }
}

/// The volume of the sphere (centre `x`, radius `r`) in each cell of `grid` it covers, into
/// `out` as (cell, m^3), and the volume outside a non-periodic side, m^3. Cells entirely
/// inside count whole, cells the surface crosses by [`CELL_SAMPLES`]^3 sub-points; then
/// everything is scaled so that inside + outside is 4/3 pi r^3 exactly. Cells repeat only
/// if the sphere is wider than a periodic axis (then they are merged).
pub fn sphere_cell_volumes(grid: &Grid, x: Vec3, r: f64, out: &mut Vec<(CellIndex, f64)>) -> f64 {
    out.clear();
    let h = grid.spacing;
    let mut lo = [0i64; 3];
    let mut hi = [0i64; 3];
    for a in 0..3 {
        lo[a] = ((x[a] - r - grid.min[a]) / h[a]).floor() as i64;
        hi[a] = ((x[a] + r - grid.min[a]) / h[a]).floor() as i64;
    }
    let r2 = r * r;
    let s = CELL_SAMPLES;
    let sub = grid.cell_volume() / (s * s * s) as f64;
    let mut outside = 0.0;
    let mut total = 0.0;
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                let idx = [i, j, k];
                // Nearest and farthest points of the cell box from the centre.
                let (mut near, mut far) = (0.0, 0.0);
                let mut corner = [0.0; 3];
                for a in 0..3 {
                    let c0 = grid.min[a] + idx[a] as f64 * h[a];
                    corner[a] = c0;
                    let c1 = c0 + h[a];
                    let dn = if x[a] < c0 {
                        c0 - x[a]
                    } else if x[a] > c1 {
                        x[a] - c1
                    } else {
                        0.0
                    };
                    let df = (x[a] - c0).abs().max((x[a] - c1).abs());
                    near += dn * dn;
                    far += df * df;
                }
                if near >= r2 {
                    continue;
                }
                let v = if far <= r2 {
                    grid.cell_volume()
                } else {
                    let mut count = 0usize;
                    for sk in 0..s {
                        let dz = corner[2] + (sk as f64 + 0.5) * h[2] / s as f64 - x[2];
                        for sj in 0..s {
                            let dy = corner[1] + (sj as f64 + 0.5) * h[1] / s as f64 - x[1];
                            for si in 0..s {
                                let dx = corner[0] + (si as f64 + 0.5) * h[0] / s as f64 - x[0];
                                if dx * dx + dy * dy + dz * dz < r2 {
                                    count += 1;
                                }
                            }
                        }
                    }
                    count as f64 * sub
                };
                if v == 0.0 {
                    continue;
                }
                total += v;
                match (
                    grid.axis_index(0, i),
                    grid.axis_index(1, j),
                    grid.axis_index(2, k),
                ) {
                    (Some(ii), Some(jj), Some(kk)) => {
                        let c = CellIndex(grid.index(ii, jj, kk) as u32);
                        if let Some(e) = out.iter_mut().find(|e| e.0 == c) {
                            e.1 += v;
                        } else {
                            out.push((c, v));
                        }
                    }
                    _ => outside += v,
                }
            }
        }
    }
    let exact = 4.0 / 3.0 * PI * r * r * r;
    if total == 0.0 {
        return exact;
    }
    let scale = exact / total;
    for e in out.iter_mut() {
        e.1 *= scale;
    }
    outside * scale
}

/// The Sauter mean diameter of a binary mixture, m: total solid fraction over
/// sum phi_k / d_k (Tsuji et al. 2014). A component with zero fraction drops out.
#[inline]
pub fn binary_sauter_diameter(phi_a: f64, d_a: f64, phi_b: f64, d_b: f64) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    if phi_a > 0.0 {
        num += phi_a;
        den += phi_a / d_a;
    }
    if phi_b > 0.0 {
        num += phi_b;
        den += phi_b / d_b;
    }
    num / den
}

/// The fictitious particles' drag coefficient in one cell, kg/s (Tsuji et al. 2014):
/// K_c = (beta / phi) alpha_fic V_body,c, with beta / phi = K_p / V_p of Gidaspow's law at
/// the cell's void fraction `eps`, slip speed |u_c - U_s| and the Sauter mean diameter.
#[inline]
pub fn fictitious_coefficient(
    eps: f64,
    slip_speed: f64,
    sauter_diameter: f64,
    alpha_fic: f64,
    body_volume_in_cell: f64,
    fluid_density: f64,
    viscosity: f64,
) -> f64 {
    let k_p = drag_coefficient(
        DragLaw::Gidaspow,
        &DragInput {
            void_fraction: eps,
            slip_speed,
            diameter: sauter_diameter,
            fluid_density,
            viscosity,
        },
    );
    k_p / sphere_volume(sauter_diameter) * alpha_fic * body_volume_in_cell
}

/// The penalization coefficient in one cell, kg/s: rho V_body,c / eta
/// (Kolomenskiy & Schneider 2009).
#[inline]
pub fn penalization_coefficient(fluid_density: f64, eta: f64, body_volume_in_cell: f64) -> f64 {
    fluid_density * body_volume_in_cell / eta
}

/// What the fluid does to one body, summed over its cells.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodyLoad {
    /// K = sum_c K_c, kg/s.
    pub drag_coefficient: f64,
    /// u_b = sum_c K_c (u_c - w x r_c) / K, m/s (the body's velocity where K = 0): the
    /// force on the body is K (u_b - U_s) = sum_c K_c (u_c - U_s - w x r_c).
    pub fluid_velocity: Vec3,
    /// sum_c r_c x K_c (u_c - U_s - w x r_c), N m.
    pub torque: Vec3,
}

/// Offset of the cell's centre from the body's centre `x`, m, the minimum image along
/// periodic axes.
pub fn cell_offset(grid: &Grid, c: CellIndex, x: Vec3) -> Vec3 {
    let mut rc = vec3::sub(grid.centre(grid.ijk(c.0 as usize)), x);
    for a in 0..3 {
        if grid.periodic[a] {
            let l = grid.max[a] - grid.min[a];
            rc[a] -= l * (rc[a] / l).round();
        }
    }
    rc
}

/// Sums the per-cell coefficients `k` of the body's `cells` into its load; `u` the cell
/// velocities, `x`, `velocity`, `omega` the body's centre, velocity and angular velocity.
/// Cell offsets from the centre take the minimum image along periodic axes.
pub fn body_load(
    grid: &Grid,
    cells: &[(CellIndex, f64)],
    k: &[f64],
    u: &[Vec3],
    x: Vec3,
    velocity: Vec3,
    omega: Vec3,
) -> BodyLoad {
    let mut total = 0.0;
    let mut ku = [0.0; 3];
    let mut torque = [0.0; 3];
    for ((c, _), &kc) in cells.iter().zip(k) {
        let uc = u[c.0 as usize];
        total += kc;
        let rc = cell_offset(grid, *c, x);
        // The fluid relative to the body's surface turning with it.
        let relative = vec3::sub(uc, vec3::cross(omega, rc));
        vec3::add_assign(&mut ku, vec3::scale(relative, kc));
        vec3::add_assign(
            &mut torque,
            vec3::cross(rc, vec3::scale(vec3::sub(relative, velocity), kc)),
        );
    }
    BodyLoad {
        drag_coefficient: total,
        fluid_velocity: if total > 0.0 {
            vec3::scale(ku, 1.0 / total)
        } else {
            velocity
        },
        torque,
    }
}

/// What [`body_other_force`] needs besides the body's cells.
#[derive(Debug, Clone, Copy)]
pub struct BodyForceInput {
    /// Fluid density, kg/m^3.
    pub density: f64,
    /// The body's volume, m^3.
    pub volume: f64,
    /// m/s^2.
    pub gravity: Vec3,
    /// Whether the scene lists the pressure-gradient force, and buoyancy.
    pub pressure_gradient_force: bool,
    pub buoyancy: bool,
}

/// The fluid forces on a body besides the drag, N: a penalized body (its inside is all
/// fluid, which takes the pressure gradient itself) feels Archimedes' force -rho V g on its
/// whole volume; a fictitious-particle or big-particle body feels, when listed, the pressure
/// gradient over its solid share, -sum_c alpha V_c grad p_c (Tsuji et al. 2014: the fluid
/// inside the body hands the rest over through the drag; alpha = 1 for a big particle), and
/// buoyancy on its whole volume. `cells` are the body's cells with its volume in each, m^3;
/// `pressure_gradient` the cells' grad p, Pa/m.
pub fn body_other_force(
    model: &BodyExchange,
    cells: &[(CellIndex, f64)],
    pressure_gradient: &[Vec3],
    p: &BodyForceInput,
) -> Vec3 {
    let mut other = [0.0; 3];
    let penalized = matches!(model, BodyExchange::Penalization { .. });
    if penalized {
        vec3::add_assign(&mut other, buoyancy_force(p.density, p.volume, p.gravity));
    } else if p.pressure_gradient_force {
        let share = model.solid_share();
        for (c, v) in cells {
            vec3::add_assign(
                &mut other,
                pressure_gradient_force(share * v, pressure_gradient[c.0 as usize]),
            );
        }
    }
    if p.buoyancy && !penalized {
        vec3::add_assign(&mut other, buoyancy_force(p.density, p.volume, p.gravity));
    }
    other
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::drag::ergun::ergun_beta;

    fn grid(n: usize, periodic: [bool; 3]) -> Grid {
        Grid::new([0.0; 3], [0.1, 0.1, 0.1], [n, n, n], periodic)
    }

    #[test]
    fn cell_volumes_sum_to_the_sphere_and_converge() {
        // Inside: exact sum by construction; the distribution converges: the volume in the
        // half-space x < centre is half the sphere to within the sampling error.
        for n in [10, 20, 40] {
            let g = grid(n, [false; 3]);
            let mut out = Vec::new();
            let x = [0.05, 0.05, 0.05];
            let r = 0.031;
            let outside = sphere_cell_volumes(&g, x, r, &mut out);
            let exact = 4.0 / 3.0 * PI * r * r * r;
            let sum: f64 = out.iter().map(|e| e.1).sum();
            assert_eq!(outside, 0.0);
            assert!((sum - exact).abs() < 1e-12 * exact, "{sum} vs {exact}");
            let lower: f64 = out
                .iter()
                .filter(|e| g.centre(g.ijk(e.0 .0 as usize))[0] < 0.05)
                .map(|e| e.1)
                .sum();
            assert!((lower / exact - 0.5).abs() < 1e-9, "{}", lower / exact);
        }
    }

    #[test]
    fn volume_outside_is_reported_and_periodic_axes_wrap() {
        let g = grid(20, [false; 3]);
        let mut out = Vec::new();
        let r = 0.02;
        let exact = 4.0 / 3.0 * PI * r * r * r;
        // Centre on the x_min face: half outside (to the sampling of cut cells, 1/64 of a
        // cut cell each; the cut cells hold about 60 % of the sphere here).
        let outside = sphere_cell_volumes(&g, [0.0, 0.05, 0.05], r, &mut out);
        let inside: f64 = out.iter().map(|e| e.1).sum();
        assert!((inside + outside - exact).abs() < 1e-12 * exact);
        assert!((outside / exact - 0.5).abs() < 0.02, "{}", outside / exact);
        let gp = grid(20, [true, false, false]);
        let outside = sphere_cell_volumes(&gp, [0.0, 0.05, 0.05], r, &mut out);
        let inside: f64 = out.iter().map(|e| e.1).sum();
        assert_eq!(outside, 0.0);
        assert!((inside - exact).abs() < 1e-12 * exact);
    }

    #[test]
    fn sauter_diameter_of_a_binary_mixture() {
        assert_eq!(binary_sauter_diameter(0.3, 2e-3, 0.0, 1e-3), 2e-3);
        assert_eq!(binary_sauter_diameter(0.0, 2e-3, 0.74, 1e-3), 1e-3);
        // Equal volumes of 1 and 2 mm: 2 / (1/1 + 1/2) = 4/3 mm.
        let d = binary_sauter_diameter(0.2, 1e-3, 0.2, 2e-3);
        assert!((d - 4.0e-3 / 3.0).abs() < 1e-18);
    }

    #[test]
    fn fictitious_coefficient_is_ergun_per_unit_body_volume() {
        // A cell wholly inside the body, no real particles: eps = 1 - alpha = 0.26 <= 0.8,
        // so K_c / V_body = alpha beta_Ergun / phi with phi = alpha, i.e. beta_Ergun.
        let (rho, mu, d, alpha, slip) = (1.2, 1.8e-5, 1e-3, 0.74, 0.3);
        let eps = 1.0 - alpha;
        let v = 1e-6;
        let k = fictitious_coefficient(eps, slip, d, alpha, v, rho, mu);
        let beta = ergun_beta(eps, slip, d, rho, mu);
        assert!((k / v / beta - 1.0).abs() < 1e-12, "{}", k / v / beta);
    }

    #[test]
    fn penalization_is_the_dense_small_limit() {
        // As d_fic -> 0 the viscous Ergun term 150 alpha^2 mu / (eps d^2) per unit volume
        // grows as 1/d^2: the coefficient per volume tends to rho / eta with
        // eta = rho eps d^2 / (150 alpha^2 mu): penalization with that eta.
        let (rho, mu, alpha) = (1000.0, 1e-3, 0.74);
        let eps = 1.0 - alpha;
        for d in [1e-3, 1e-4, 1e-5] {
            let k = fictitious_coefficient(eps, 0.0, d, alpha, 1.0, rho, mu);
            let eta = rho * eps * d * d / (150.0 * alpha * alpha * mu);
            let kp = penalization_coefficient(rho, eta, 1.0);
            assert!((k / kp - 1.0).abs() < 1e-9, "d {d}: {}", k / kp);
        }
    }

    #[test]
    fn body_load_sums_and_balances() {
        let g = grid(10, [false; 3]);
        let mut cells = Vec::new();
        sphere_cell_volumes(&g, [0.05, 0.05, 0.05], 0.03, &mut cells);
        let u: Vec<Vec3> = (0..g.len())
            .map(|c| {
                let x = g.centre(g.ijk(c));
                [0.1 + x[1], -0.2, 3.0 * x[0]]
            })
            .collect();
        let k: Vec<f64> = cells.iter().map(|e| 2.0 * e.1 + 1e-7).collect();
        let v = [0.01, 0.02, -0.03];
        let load = body_load(&g, &cells, &k, &u, [0.05, 0.05, 0.05], v, [0.0; 3]);
        // The body's force K (u_b - v) equals the sum of the cells' K_c (u_c - v).
        let mut direct = [0.0; 3];
        for ((c, _), kc) in cells.iter().zip(&k) {
            vec3::add_assign(&mut direct, vec3::scale(vec3::sub(u[c.0 as usize], v), *kc));
        }
        let f = vec3::scale(vec3::sub(load.fluid_velocity, v), load.drag_coefficient);
        for a in 0..3 {
            assert!((f[a] - direct[a]).abs() < 1e-12 * vec3::norm(direct));
        }
        // A fluid in rigid rotation with the body at rest: the torque drives it that way.
        let w = [0.0, 0.0, 2.0];
        let ur: Vec<Vec3> = (0..g.len())
            .map(|c| vec3::cross(w, vec3::sub(g.centre(g.ijk(c)), [0.05; 3])))
            .collect();
        let load = body_load(&g, &cells, &k, &ur, [0.05; 3], [0.0; 3], [0.0; 3]);
        assert!(load.torque[2] > 0.0);
        // ... and none when the body turns with it.
        let load = body_load(&g, &cells, &k, &ur, [0.05; 3], [0.0; 3], w);
        assert!(vec3::norm(load.torque) < 1e-12);
        let f = vec3::scale(load.fluid_velocity, load.drag_coefficient);
        assert!(vec3::norm(f) < 1e-12, "no force either: {f:?}");
    }
}
