//! The coupling step's void-fraction stage: the particles' volume into the fluid's cells,
//! by the scene's model on the box grid (bodies by their own model, closed cells emptied,
//! optional smoothing), or whole into each particle's located cell on a mesh; with the
//! volume balance and the losses kept.

use crate::coupling::interpolate::gather;
use crate::coupling::void_fraction::mesh::centre_void_fraction_on_cells;
use crate::coupling::void_fraction::{
    move_out_of_closed_cells, smooth_diffusion, spread_solid_volume_into,
    void_fraction_in_open_cells_into,
};
use crate::engine::coupler::{Coupler, SurfaceBuffers};
use crate::fluid::{FluidCells, FluidSide};
use crate::grid::{CellIndex, Grid};
use crate::particles::ParticleState;
use crate::vec3::{self, Vec3};

impl Coupler {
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
        spread_solid_volume_into(
            grid,
            self.plan.spreading,
            &s.position,
            radii,
            &mut self.solid,
        );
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
        if let Some(sf) = &mut self.surface {
            let radii: &[f64] = match &self.bodies {
                Some(b) => &b.radii,
                None => &s.radius,
            };
            sf.columns.fill(grid, &s.position, radii);
            sf.columns.void_fraction_seen(
                grid,
                &self.eps,
                self.plan.min_void_fraction,
                &mut sf.eps_seen,
            );
        }
    }

    /// With the resolved bed surface: each particle's void fraction the one its cells' solid
    /// gives below the surface, and its fluid velocity the interstitial one there,
    /// alpha u with alpha = eps_cell / eps_seen (the fluid's superficial velocity kept).
    /// Large bodies keep theirs (their own models set their drag).
    pub(super) fn resolve_surface(&mut self, s: &ParticleState) {
        let Some(sf) = &mut self.surface else {
            return;
        };
        let n = s.len();
        sf.eps_p.resize(n, 1.0);
        gather(&sf.eps_seen, &self.solid.particle_cells, &mut sf.eps_p);
        sf.alpha.clear();
        sf.alpha.resize(n, 1.0);
        sf.pressure_factor.clear();
        sf.pressure_factor.resize(n, 1.0);
        let body_rows = self.bodies.as_ref().map(|b| &b.radii);
        for i in 0..n {
            if body_rows.is_some_and(|r| r[i] == 0.0 && s.radius[i] > 0.0) {
                continue;
            }
            let seen = sf.eps_p[i];
            if seen > 0.0 && seen < self.eps_p[i] {
                let a = self.eps_p[i] / seen;
                sf.alpha[i] = a;
                sf.pressure_factor[i] = (1.0 - seen) / (1.0 - self.eps_p[i]);
                self.eps_p[i] = seen;
                self.uf[i] = vec3::scale(self.uf[i], a);
            }
        }
    }
}

impl SurfaceBuffers {
    /// What the exchange hands the fluid with the resolved surface: alpha times the drag
    /// the particle got. Implicit: alpha^2 K_p with the velocity v / alpha, minus
    /// alpha K_p (alpha u_cell - v); explicit: alpha K_p with v and the velocity seen,
    /// alpha u_cell. The fluid's -eps_cell grad p balances it with the pressure drop the
    /// drag makes over the filled height (eps_seen grad p_seen there); the particles'
    /// pressure-gradient force over that height (`pressure_factor`) takes the rest, so
    /// fluid and particles together still get the cell's pressure force.
    pub(super) fn exchange(
        &mut self,
        k_p: &[f64],
        velocity: &[Vec3],
        implicit: bool,
    ) -> (&[f64], &[Vec3]) {
        self.k_exchange.clear();
        self.v_exchange.clear();
        for ((&a, &k), &v) in self.alpha.iter().zip(k_p).zip(velocity) {
            if implicit {
                self.k_exchange.push(a * a * k);
                self.v_exchange.push(vec3::scale(v, 1.0 / a));
            } else {
                self.k_exchange.push(a * k);
                self.v_exchange.push(v);
            }
        }
        (&self.k_exchange, &self.v_exchange)
    }
}
