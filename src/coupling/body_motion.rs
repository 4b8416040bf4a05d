//! The motion of a large body in the partitioned coupling step, as pure functions of cell
//! data: the fluid's force and torque on the body from the fluid's response to the step, and
//! the body's step with a virtual mass that keeps it stable at any density ratio.
//!
//! **The fluid's force.** A penalized body is filled with fluid that the coupling forces to
//! move with it. The momentum balance of that inner fluid, rho dI/dt = F_s + J / dt + rho V g
//! (I = int_Vp u dV, F_s the outer fluid's force on the body's surface, J the impulse the
//! step's coupling handed the fluid in the body's cells), gives the body's equation
//! (Uhlmann, J. Comput. Phys. 209, 2005; Kempe & Froehlich, J. Comput. Phys. 231, 2012):
//!
//!     m dU/dt = (m - rho V) g + F_h,    F_h = -J / dt + rho (I' - I) / dt
//!     I dw/dt = T_h,                    T_h = -sum_c r_c x J_c / dt + rho (L' - L) / dt
//!
//! with I = sum_c V_c u_c and L = sum_c V_c r_c x u_c over the body's volume V_c in each cell,
//! taken from the fluid field before (u) and after (u') the step, as Kempe & Froehlich do
//! (not as the rigid-body value rho V dU/dt, whose (m - rho V) dU/dt on the left makes the
//! scheme unstable near rho_s = rho). The inner fluid's inertia then cancels exactly: the
//! part of J that accelerated it is rho (I' - I), and F_h is the outer fluid's force, whatever
//! the density ratio. A fictitious-particle or big-particle body is porous, or a particle: the
//! fluid in its cells is real fluid of the model, and F_h = -J / dt.
//!
//! **The body's step.** F_h of a step is the fluid's response to the body's velocity at its
//! start. It holds, lagging one step, the reaction -M_e a of the fluid the step moved outside
//! the body's volume to the body's last acceleration a: the added mass, and the shell of cut
//! cells over which the forcing smears the body's surface. Applied explicitly it amplifies an
//! error by -M_e / m a step and diverges for a light body (M_e > m). A virtual mass C on both
//! sides (Schwarz, Kempe & Froehlich, "A temporal discretization scheme to compute the motion
//! of light particles in viscous flows by an immersed boundary method", J. Comput. Phys. 281,
//! 2015),
//!
//!     (m + C) a' = G + F_h + C a,
//!
//! G the body's other known forces (weight, buoyancy), changes the equation by C (a - a'),
//! O(dt), and amplifies an error by (C - M_e) / (m + C): stable for any m once
//! C > (M_e - m) / 2, and exact after one step when C = M_e. C is the estimate of M_e
//! ([`forced_fluid`]): the fluid the step moved along outside the body's volume plus, for a
//! penalized body, the potential-flow added mass of a sphere, C_m rho V, and the viscous
//! layer the step drags along ([`viscous_layer_mass`]). The force held over
//! the coming interval is F_h + C (a - a') (and the same for the rotation, without added mass:
//! a sphere turning in potential flow moves no fluid).

use crate::coupling::large_body::cell_offset;
use crate::grid::{CellIndex, Grid};
use crate::vec3::{self, Vec3};

/// Added-mass coefficient of a sphere in potential flow: its added mass is C_m rho V.
pub const SPHERE_ADDED_MASS_COEFFICIENT: f64 = 0.5;

/// The fluid's momentum in the body's volume over the density: (sum_c V_c u_c,
/// sum_c V_c r_c x u_c), m^4/s and m^5/s, r_c from the body's centre `x` to the cell's centre
/// (minimum image on periodic axes); `cells` are the body's cells with its volume in each, m^3.
pub fn inside_momentum(
    grid: &Grid,
    cells: &[(CellIndex, f64)],
    u: &[Vec3],
    x: Vec3,
) -> (Vec3, Vec3) {
    let (mut linear, mut angular) = ([0.0; 3], [0.0; 3]);
    for (c, v) in cells {
        let uc = u[c.0 as usize];
        vec3::add_assign(&mut linear, vec3::scale(uc, *v));
        let rc = cell_offset(grid, *c, x);
        vec3::add_assign(&mut angular, vec3::scale(vec3::cross(rc, uc), *v));
    }
    (linear, angular)
}

/// The fluid's force and torque on a body over the step (module doc): `drag` and
/// `drag_torque` are -J / dt and -sum_c r_c x J_c / dt (what the fluid received, minus);
/// with `inside` the fluid's momentum in the body's volume before and after the step
/// ([`inside_momentum`], for a body whose inside is fluid) its change is added, times
/// `density`.
pub fn hydrodynamic_load(
    drag: Vec3,
    drag_torque: Vec3,
    inside: Option<((Vec3, Vec3), (Vec3, Vec3))>,
    density: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    match inside {
        None => (drag, drag_torque),
        Some((before, after)) => {
            let k = density / dt;
            (
                vec3::add(drag, vec3::scale(vec3::sub(after.0, before.0), k)),
                vec3::add(drag_torque, vec3::scale(vec3::sub(after.1, before.1), k)),
            )
        }
    }
}

/// The fluid a step of `dt` moved along with a body beyond its own volume: the explicit
/// mass M_e (kg) and moment of inertia about its centre (kg m^2) of [`virtual_mass_step`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForcedFluid {
    pub mass: f64,
    pub inertia: f64,
}

/// Estimates the fluid the implicit drag of one step of `dt` moved along with a body: in each
/// of its `cells` (with coefficients `k`, kg/s) the fraction a / (1 + a),
/// a = dt K_c / (rho eps V_cell), of the cell's fluid mass (a whole cell even when the body
/// covers a sliver of it, if K is stiff); on the staggered grid a face between a body cell and
/// its neighbour carries half the cell's K, so each neighbour counts with half its mass per
/// forced face (at most whole). With `inside_is_fluid` (penalization) the fluid in the body's
/// own volume is left out: its inertia cancels in [`hydrodynamic_load`]. The moment of inertia
/// takes each cell's mass at its centre, averaged over directions: 2/3 m |r_c|^2. Counting
/// too much is safe (the error then decays by (C - M_e) / (m + C) a step); too little, by
/// more than the body's own mass, is not.
#[allow(clippy::too_many_arguments)]
pub fn forced_fluid(
    grid: &Grid,
    cells: &[(CellIndex, f64)],
    k: &[f64],
    void_fraction: &[f64],
    density: f64,
    dt: f64,
    x: Vec3,
    inside_is_fluid: bool,
) -> ForcedFluid {
    use std::collections::BTreeMap;
    let v_cell = grid.cell_volume();
    let mut out = ForcedFluid::default();
    let add = |out: &mut ForcedFluid, c: CellIndex, mass: f64| {
        let rc = cell_offset(grid, c, x);
        out.mass += mass;
        out.inertia += 2.0 / 3.0 * mass * vec3::dot(rc, rc);
    };
    let body: BTreeMap<u32, ()> = cells.iter().map(|(c, _)| (c.0, ())).collect();
    // Ordered, so that the sum is the same in every run.
    let mut shell: BTreeMap<u32, f64> = BTreeMap::new();
    for ((c, v), kc) in cells.iter().zip(k) {
        let eps = void_fraction[c.0 as usize];
        let cell_mass = density * eps * v_cell;
        if cell_mass <= 0.0 {
            continue;
        }
        let a = dt * kc / cell_mass;
        let fraction = a / (1.0 + a);
        let outside = if inside_is_fluid {
            (eps * v_cell - v).max(0.0)
        } else {
            eps * v_cell
        };
        add(&mut out, *c, density * outside * fraction);
        let ijk = grid.ijk(c.0 as usize);
        for axis in 0..3 {
            for step in [-1i64, 1] {
                let Some(i) = grid.axis_index(axis, ijk[axis] as i64 + step) else {
                    continue;
                };
                let mut n = ijk;
                n[axis] = i;
                let nc = grid.index(n[0], n[1], n[2]) as u32;
                if !body.contains_key(&nc) {
                    let a_face = 0.5 * a;
                    *shell.entry(nc).or_insert(0.0) += 0.5 * a_face / (1.0 + a_face);
                }
            }
        }
    }
    for (nc, share) in shell {
        let mass = density * void_fraction[nc as usize] * v_cell * share.min(1.0);
        add(&mut out, CellIndex(nc), mass);
    }
    out
}

/// The fluid a viscous liquid drags along with a sphere of radius `r` in a step of `dt`
/// beyond its added mass, kg: the unsteady Stokes response to a step change of the
/// sphere's velocity (Basset's history force, 6 pi mu r^2 dU / sqrt(pi nu t), integrated
/// over the step: 12 sqrt(pi) rho r^2 sqrt(nu dt)), plus the step's lag of the Stokes drag,
/// 6 pi mu r dt (a force proportional to the velocity, held one step, acts as that mass on
/// the step's change). Against the sphere's fluid mass rho V it is 5.1 s + 4.5 s^2,
/// s = sqrt(nu dt) / r: small for a liquid of Re 30 on a step of a few ms (0.4 for ten
/// Cate's E4), several times the body's mass in a very viscous liquid (s about 1), where the
/// cut cells' shell of [`forced_fluid`] (about a cell thick, and thinner on finer cells)
/// misses it and the step diverges. An overestimate at higher Re, which is safe: the
/// virtual mass then only damps, by O(dt).
pub fn viscous_layer_mass(density: f64, viscosity: f64, r: f64, dt: f64) -> f64 {
    let nu = viscosity / density;
    12.0 * std::f64::consts::PI.sqrt() * density * r * r * (nu * dt).sqrt()
        + 6.0 * std::f64::consts::PI * viscosity * r * dt
}

/// One step of the body with the virtual mass `virtual_mass` = C (module doc): the fluid
/// force to hold over the coming interval, F_h + C (a - a') with
/// (m + C) a' = `known` + F_h + C a, where `known` is the sum of the body's other forces
/// besides contacts (weight, buoyancy), `fluid` F_h and `previous_acceleration` a, the body's
/// acceleration over the last interval. The same for the rotation, with moments of inertia,
/// torques and angular accelerations.
pub fn virtual_mass_step(
    mass: f64,
    virtual_mass: f64,
    known: Vec3,
    fluid: Vec3,
    previous_acceleration: Vec3,
) -> Vec3 {
    let total = mass + virtual_mass;
    if virtual_mass <= 0.0 || total <= 0.0 {
        return fluid;
    }
    let next = vec3::scale(
        vec3::add(
            vec3::add(known, fluid),
            vec3::scale(previous_acceleration, virtual_mass),
        ),
        1.0 / total,
    );
    vec3::add(
        fluid,
        vec3::scale(vec3::sub(previous_acceleration, next), virtual_mass),
    )
}

#[cfg(test)]
mod tests;
