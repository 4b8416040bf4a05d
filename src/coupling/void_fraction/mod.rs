//! Void fraction (stage `void_fraction`): each particle's volume is spread over grid cells by
//! a kernel ([`VoidFractionModel`]), giving the solid volume per cell and, per particle, the
//! cells and weights it went to (the same weights later carry its drag back to the fluid,
//! the exchange); an optional diffusion step smooths the solid volume
//! ([`smooth_diffusion`]); then eps = 1 - solid / V_cell, clamped at a minimum with the lost
//! volume reported ([`void_fraction_from_solid`]). Where solid regions close cells to the
//! fluid (`fluid.solid`), the part of a particle that landed in a closed cell goes to its open
//! cells ([`move_out_of_closed_cells`]) and the smoothing works on the open volume.
//!
//! Volume bookkeeping is exact to round-off: for every model,
//! sum(solid volume) + [`SpreadReport::volume_outside`] = sum(V_p). Periodic axes wrap; what
//! falls outside a non-periodic side of the grid is counted as outside, never dropped silently.
//! Which part of a particle counts as "outside" depends on the model: the centre (`centre`,
//! `trilinear`, `gaussian`), each of the 29 satellite points (`divided`), or each cell centre
//! inside the sphere (`big_particle`).
//!
//! Rooms: [`model`] (the models by name and with their parameters), [`spread`] (the kernels),
//! [`clamp`] (void fraction from solid volume, closed cells), [`smoothing`] (diffusion),
//! [`mesh`] (the centre model on an unstructured mesh's cells), [`neighbourhood`] (the void
//! fraction a particle's drag sees from its own neighbourhood, `coupling.drag_void_fraction`),
//! [`profile`] (the same from its cell's solid resolved along gravity).

pub mod clamp;
pub mod mesh;
pub mod model;
pub mod neighbourhood;
pub mod profile;
pub mod smoothing;
pub mod spread;

pub use clamp::{
    move_out_of_closed_cells, void_fraction_from_solid, void_fraction_from_solid_into,
    void_fraction_in_open_cells_into, ClampReport, ClosedCellReport,
};
pub use model::{DragVoidFraction, Spreading, VoidFractionModel};
pub use smoothing::{smooth_diffusion, smooth_diffusion_transposed, SmoothingReport};
pub use spread::{
    spread_solid_volume, spread_solid_volume_into, spread_solid_volume_threaded, SolidVolume,
    SpreadReport, DIVIDED_DIRECTIONS, DIVIDED_POINTS, DIVIDED_SHELL_RADII,
};

#[cfg(test)]
mod tests;
