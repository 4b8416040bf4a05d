//! The coupling step's void-fraction stage: the particles' volume into the fluid's cells,
//! by the scene's model on the box grid (bodies by their own model, closed cells emptied,
//! optional smoothing), or whole into each particle's located cell on a mesh; with the
//! volume balance and the losses kept. On the run's threads the particles' cells are found
//! in pieces at once ([`spread_solid_volume_threaded`]): the same bits as one thread.

use crate::coupling::particle_cells::ParticleCells;
use crate::coupling::void_fraction::mesh::centre_void_fraction_on_cells;
use crate::coupling::void_fraction::{
    move_out_of_closed_cells, smooth_diffusion, spread_solid_volume_into,
    spread_solid_volume_threaded, void_fraction_in_open_cells_into,
};
use crate::engine::coupler::Coupler;
use crate::fluid::{FluidCells, FluidSide};
use crate::grid::{CellIndex, Grid};
use crate::particles::ParticleState;

/// The spreading's rayon pool (the run's shared one, none for one thread) and its pieces'
/// buffers.
#[derive(Default)]
pub(super) struct SpreadThreads {
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    pieces: Vec<ParticleCells>,
}

impl Coupler {
    /// Spreads on `threads` threads (the run's count, `dem.threads`). The result is the
    /// same for any count, so a pool that cannot start leaves the spreading on the caller's
    /// thread, slower and otherwise unchanged.
    pub fn with_threads(mut self, threads: usize) -> Coupler {
        self.threads.pool = crate::machine::shared_pool(threads).ok().flatten();
        self
    }

    /// The void fraction of the particles now (also the first call's "old" one). On a mesh,
    /// `located` holds each particle's cell.
    pub fn update_void_fraction<F: FluidSide + ?Sized>(
        &mut self,
        fluid: &F,
        s: &ParticleState,
        located: Option<&[CellIndex]>,
    ) {
        std::mem::swap(&mut self.eps, &mut self.eps_old);
        match fluid.cells() {
            FluidCells::Grid(grid) => self.spread_on_grid(grid, s),
            FluidCells::Mesh(_) => self.spread_on_mesh(
                s,
                located.expect("the particles' cells on a mesh (the side locates them)"),
            ),
        }
        if self.first {
            self.eps_old.clone_from(&self.eps);
            self.eps_fluid_old.clone_from(&self.eps_fluid);
            self.first = false;
        }
    }

    /// The void fractions (now, before) the fluid solves with: the packing's where every
    /// cell is open.
    pub(super) fn fluid_void_fractions(&self) -> (&[f64], &[f64]) {
        if self.open.is_empty() {
            (&self.eps, &self.eps_old)
        } else {
            (&self.eps_fluid, &self.eps_fluid_old)
        }
    }

    fn spread_on_mesh(&mut self, s: &ParticleState, located: &[CellIndex]) {
        let r = centre_void_fraction_on_cells(
            &self.mesh_volumes,
            located,
            &s.radius,
            self.plan.min_void_fraction,
            &mut self.eps,
            &mut self.solid.particle_cells,
        );
        self.losses.volume_clamped += r.volume_lost;
        self.losses.cells_clamped += r.cells_clamped as u64;
        if r.particle_volume > 0.0 {
            self.losses.worst_clamp_fraction = self
                .losses
                .worst_clamp_fraction
                .max(r.volume_lost / r.particle_volume);
        }
        self.last_volume_imbalance = r.volume_imbalance;
    }

    fn spread_on_grid(&mut self, grid: &Grid, s: &ParticleState) {
        // Bodies are spread by their own model, after the bed (with their radii zeroed).
        let radii: &[f64] = match &mut self.bodies {
            Some(b) => {
                b.prepare(s);
                &b.radii
            }
            None => &s.radius,
        };
        let (solid, spreading) = (&mut self.solid, self.plan.spreading);
        match &self.threads.pool {
            Some(pool) => {
                let pieces = &mut self.threads.pieces;
                pool.install(|| {
                    spread_solid_volume_threaded(grid, spreading, &s.position, radii, solid, pieces)
                })
            }
            None => spread_solid_volume_into(grid, spreading, &s.position, radii, solid),
        }
        let mut outside = self.solid.report.volume_outside;
        let closed = move_out_of_closed_cells(&self.open, radii, &mut self.solid);
        self.losses.volume_stranded += closed.volume_stranded;
        let bed: f64 = radii
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .sum();
        if let Some(b) = &mut self.bodies {
            outside += b.spread(grid, s, &mut self.solid);
        }
        self.losses.volume_outside += outside;
        if self.plan.smoothing_length > 0.0 {
            smooth_diffusion(
                grid,
                &mut self.solid.solid_volume,
                &self.open,
                self.plan.smoothing_length,
                &mut self.scratch,
            );
        }
        let clamp = void_fraction_in_open_cells_into(
            grid,
            &self.solid.solid_volume,
            &self.open,
            self.plan.min_void_fraction,
            &mut self.eps,
        );
        if !self.open.is_empty() {
            std::mem::swap(&mut self.eps_fluid, &mut self.eps_fluid_old);
            self.eps_fluid.clear();
            let seen = self.eps.iter().zip(&self.open);
            self.eps_fluid
                .extend(seen.map(|(e, o)| if *o > 0.0 { e * o } else { *e }));
        }
        self.losses.volume_clamped += clamp.volume_lost;
        self.losses.cells_clamped += clamp.cells_clamped as u64;
        // The solid volume the void fraction should hold: the bed's, and the bodies' by
        // their model's solid share.
        let total = bed + self.bodies.as_ref().map_or(0.0, |b| b.solid_volume(s));
        self.last_volume_imbalance = crate::stability::volume_imbalance(
            grid,
            &self.eps,
            &self.open,
            total,
            clamp.volume_lost,
            outside,
        );
        if total > 0.0 {
            self.losses.worst_clamp_fraction = self
                .losses
                .worst_clamp_fraction
                .max(clamp.volume_lost / total);
        }
    }
}
