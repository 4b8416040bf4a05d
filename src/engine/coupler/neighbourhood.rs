//! The coupler's part of `coupling.drag_void_fraction = "neighbourhood"` and `"profile"`:
//! each particle's void fraction from the kernel of
//! [`crate::coupling::void_fraction::neighbourhood`] or from its cells' solid resolved along
//! gravity ([`crate::coupling::void_fraction::profile`]), and the fluid velocity it sees there. The fluid's superficial velocity is what the cells
//! carry; through a denser or looser neighbourhood than its cell's the same superficial
//! flow is faster or slower, so the particle sees u_c eps_c / eps_i (u_c the cell's
//! interstitial velocity at the particle, eps_c the cell's void fraction there). The drag
//! K_i (u_seen - v) is handed over as its implicit part K_i (u_c - v), which the fluid takes
//! on its diagonal as for the cell void fraction, plus the explicit rest K_i (u_seen - u_c),
//! which both sides get (the particle as a force, the fluid as minus a source): the
//! exchange still balances to round-off.

use crate::coupling::void_fraction::neighbourhood::neighbourhood_void_fraction_into;
use crate::coupling::void_fraction::profile::{profile_void_fraction_into, ProfileInput};
use crate::coupling::void_fraction::DragVoidFraction;
use crate::engine::coupler::{Coupler, NEEDS_THE_GRID};
use crate::grid::Grid;
use crate::particles::ParticleState;
use crate::vec3::{self, Vec3};

/// The drag's own void fraction per particle, with the kernel's scratch.
#[derive(Debug, Clone, Default)]
pub(super) struct NeighbourhoodDrag {
    /// Void fraction at each particle, in [min_void_fraction, 1].
    pub eps: Vec<f64>,
    volume: Vec<f64>,
    sums: Vec<[f64; 5]>,
}

impl NeighbourhoodDrag {
    /// Recomputes the void fraction of every particle of `s` with half-width `h` (m).
    pub(super) fn update(&mut self, grid: &Grid, s: &ParticleState, h: f64, min_eps: f64) {
        self.volume.clear();
        self.volume.extend(
            s.radius
                .iter()
                .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r),
        );
        neighbourhood_void_fraction_into(
            grid,
            &s.position,
            &self.volume,
            h,
            min_eps,
            &mut self.eps,
        );
    }

    /// Recomputes the void fraction of every particle from its cells' profile along gravity.
    pub(super) fn update_profile(&mut self, input: &ProfileInput) {
        profile_void_fraction_into(input, &mut self.sums, &mut self.eps);
    }

    /// The velocity particle `i` sees: its cells' interstitial velocity `u_cell` at their
    /// void fraction `eps_cell`, taken to its neighbourhood's, u_cell eps_cell / eps_i.
    pub(super) fn seen_velocity(&self, i: usize, u_cell: Vec3, eps_cell: f64) -> Vec3 {
        vec3::scale(u_cell, eps_cell / self.eps[i])
    }
}

impl Coupler {
    /// The drag's own void fraction of every particle, after the void-fraction stage (the
    /// cells' void fraction and the particles' shares are this step's).
    pub(super) fn update_local_void_fraction(&mut self, grid: Option<&Grid>, s: &ParticleState) {
        match self.plan.drag_void_fraction {
            DragVoidFraction::Cell => {}
            DragVoidFraction::Neighbourhood => self.neighbourhood.update(
                grid.expect(NEEDS_THE_GRID),
                s,
                self.plan.neighbourhood_width,
                self.plan.min_void_fraction,
            ),
            DragVoidFraction::Profile => {
                let axis = gravity_axis(self.gravity);
                self.neighbourhood.update_profile(&ProfileInput {
                    grid: grid.expect(NEEDS_THE_GRID),
                    axis,
                    down_is_minus: self.gravity[axis] < 0.0,
                    position: &s.position,
                    radius: &s.radius,
                    cells: &self.solid.particle_cells,
                    cell_void_fraction: &self.eps,
                    open: &self.open,
                    min_void_fraction: self.plan.min_void_fraction,
                })
            }
        }
    }
}

/// The drag K (u_seen - v) of a particle whose drag sees its own void fraction, as handed to
/// the fluid: (the implicit coefficient on u_c - v, the explicit rest that both sides get),
/// from the law's coefficient `k` at that void fraction, the velocity it sees, the cells'
/// velocity `u_cell` at the particle, its own velocity `v` and q = eps_c / eps_i.
/// - `neighbourhood`: K (u_c - v) plus K (u_seen - u_c): q stays near 1, the rest is small.
/// - `profile`: the slab's drag times q, its share under the cells' equations: the fluid's
///   pressure term is eps_c grad p over the whole cell, so a steady cell's pressure drop is
///   its particles' drag over eps_c, and their support (drag plus their share 1 - eps_c of
///   the gradient) the same; in the slab of packing eps_s both are the slab's drag over
///   eps_s, and the factor eps_c / eps_s makes both the slab's (the split between drag and
///   pressure force stays the cell's; docs/models.md, "The bed's surface"). Handed over as
///   K q (u_c - v), implicit in the fluid's velocity (the slab's coefficient can be several
///   times the cell's, and an explicit share of it drove the README's bubbling bed
///   unstable), plus K (q - 1) v (u_seen = q u_c).
pub(super) fn split_local_drag(
    kind: DragVoidFraction,
    k: f64,
    u_seen: Vec3,
    u_cell: Vec3,
    v: Vec3,
    q: f64,
) -> (f64, Vec3) {
    match kind {
        DragVoidFraction::Cell => (k, [0.0; 3]),
        DragVoidFraction::Neighbourhood => (k, vec3::scale(vec3::sub(u_seen, u_cell), k)),
        DragVoidFraction::Profile => {
            let k = k * q;
            (k * q, vec3::scale(v, k * (q - 1.0)))
        }
    }
}

/// The axis gravity acts along most (the `profile` drag void fraction resolves the cells'
/// solid along it; the scene's checks refuse it without gravity).
fn gravity_axis(g: Vec3) -> usize {
    (0..3).fold(
        0,
        |best, k| if g[k].abs() > g[best].abs() { k } else { best },
    )
}
