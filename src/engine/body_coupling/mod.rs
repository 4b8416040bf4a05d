//! The coupling step's part for large bodies (`[[bodies]]`): their volume in the void
//! fraction (by their model's solid share), their drag coefficient, mean fluid velocity and
//! torque from the per-cell coefficients of [`crate::coupling::large_body`], the pressure
//! gradient and buoyancy over their volume, and the cells and weights K_c / K through which
//! the exchange hands the fluid exactly minus their drag. Bodies are the particles with ids
//! 0..n_bodies (the plan places them first); the native DEM may reorder rows, so their rows
//! are looked up every step.
//!
//! Fluid forces besides the drag: a fictitious-particle body feels the pressure gradient
//! over its solid share, -(1 - eps_s) grad p dV = -alpha_fic V_c grad p (Tsuji et al. 2014;
//! the fluid inside it hands the rest over through the drag), a big-particle body over its
//! whole volume, and a penalized body (whose inside is all fluid, taking the pressure
//! gradient itself) Archimedes' force -rho V g instead; `buoyancy`, when listed, acts on the
//! whole volume of the first two. The virtual-mass, lift and viscous forces are not applied
//! to bodies. The fluid receives the body's linear and angular momentum exactly (with
//! implicit exchange: the body's turning surface, w x r_c, as an explicit source per cell).
//!
//! After the fluid step ([`motion`]) the body's force for the coming interval is taken from
//! the fluid's response to the step ([`crate::coupling::body_motion`]: the impulse the fluid
//! received and, for a penalized body, the change of the fluid's momentum inside it), with a
//! virtual mass that keeps the step stable; the history that needs (each body's velocity at
//! the previous step, the fluid's momentum inside it before this one) is kept here.

use crate::bodies::BodyPlan;
use crate::coupling::body_motion::inside_momentum;
use crate::coupling::drag::{drag_coefficient, DragInput, DragLaw};
use crate::coupling::exchange::ExchangeFields;
use crate::coupling::forces;
use crate::coupling::large_body::{
    binary_sauter_diameter, body_load, body_other_force, cell_offset, fictitious_coefficient,
    penalization_coefficient, sphere_cell_volumes, BodyExchange, BodyForceInput,
};
use crate::coupling::particle_cells::ParticleCells;
use crate::coupling::penalized_surface::{
    add_surface_cells, has_inside_centre, surface_coefficient,
};
use crate::coupling::void_fraction::{spread_solid_volume, SolidVolume, Spreading};
use crate::grid::{CellIndex, Grid};
use crate::particles::ParticleState;
use crate::scene::bodies::BodyModel;
use crate::vec3::{self, Vec3};

/// The fluid and coupling data the body forces read.
pub struct BodyFluid<'a> {
    pub grid: &'a Grid,
    pub velocity: &'a [Vec3],
    pub pressure_gradient: &'a [Vec3],
    pub void_fraction: &'a [f64],
    pub density: f64,
    pub viscosity: f64,
    pub gravity: Vec3,
    pub pressure_gradient_force: bool,
    pub buoyancy: bool,
}

/// What the body part writes into the coupler's per-particle arrays (by row).
pub struct BodyOutputs<'a> {
    pub drag_coefficient: &'a mut [f64],
    pub fluid_velocity: &'a mut [Vec3],
    pub other: &'a mut [Vec3],
    pub exchange_other: &'a mut [Vec3],
}

/// Buffers and per-body state of the body coupling.
pub struct BodyCoupler {
    exchange: Vec<BodyExchange>,
    /// Row of each body in the current state (usize::MAX: gone).
    rows: Vec<usize>,
    /// The state's radii with the bodies' set to zero (what the bed's kernel spreads).
    pub radii: Vec<f64>,
    /// Per body, its cells and its volume in each, m^3.
    cells: Vec<Vec<(CellIndex, f64)>>,
    /// Per body, K_c per cell of `cells`, kg/s.
    k: Vec<Vec<f64>>,
    /// Per penalized body, whether its cells carry the surface closure
    /// ([`crate::coupling::penalized_surface`]; else the volume penalization).
    surface: Vec<bool>,
    /// The real particles' solid volume and sum of V_p / d_p per cell.
    real_solid: Vec<f64>,
    real_volume_over_d: Vec<f64>,
    /// The exchange's cells and weights: the bed's, with each body's K_c / K.
    pub exchange_cells: ParticleCells,
    /// Fluid torque per row (zero for bed particles), N m.
    pub torque: Vec<Vec3>,
    /// The fluid's force on each body (in `[[bodies]]` order): at the fluid of the last
    /// `forces` call, drag sum_c K_c (u_c - U) plus the other fluid forces; with two-way
    /// coupling, after the fluid step, the force of [`crate::coupling::body_motion`] plus the
    /// other fluid forces, N.
    pub fluid_force: Vec<Vec3>,
    /// Per body, the fluid's momentum over the density in its volume at the last `forces`
    /// call, before the fluid step (penalized bodies; zero for the others).
    inside_before: Vec<(Vec3, Vec3)>,
    /// Per body, its velocity and angular velocity at the previous step after the fluid,
    /// and that step's length (None before the first, or once the body was gone).
    previous: Vec<Option<motion::Previous>>,
}

impl BodyCoupler {
    /// The coupling of `bodies`; `law` is the scene's drag law (big-particle bodies use it).
    pub fn new(bodies: &[BodyPlan], law: DragLaw) -> BodyCoupler {
        let exchange = bodies
            .iter()
            .map(|b| match b.model {
                BodyModel::Fictitious | BodyModel::Auto => BodyExchange::Fictitious {
                    d_fic: b.d_fic,
                    alpha_fic: b.alpha_fic,
                },
                BodyModel::BigParticle => BodyExchange::BigParticle { law },
                BodyModel::Penalization => BodyExchange::Penalization { eta: b.eta },
            })
            .collect::<Vec<_>>();
        let n = exchange.len();
        BodyCoupler {
            exchange,
            rows: vec![usize::MAX; n],
            radii: Vec::new(),
            cells: vec![Vec::new(); n],
            k: vec![Vec::new(); n],
            surface: vec![false; n],
            real_solid: Vec::new(),
            real_volume_over_d: Vec::new(),
            exchange_cells: ParticleCells::default(),
            torque: Vec::new(),
            fluid_force: vec![[0.0; 3]; n],
            inside_before: vec![([0.0; 3], [0.0; 3]); n],
            previous: vec![None; n],
        }
    }

    /// Finds the bodies' rows and the radii the bed's kernel spreads.
    pub fn prepare(&mut self, s: &ParticleState) {
        let nb = self.exchange.len();
        self.rows.iter_mut().for_each(|r| *r = usize::MAX);
        self.radii.clear();
        self.radii.extend_from_slice(&s.radius);
        for (i, id) in s.id.iter().enumerate() {
            if (id.0 as usize) < nb {
                self.rows[id.0 as usize] = i;
                self.radii[i] = 0.0;
            }
        }
    }

    /// The solid volume the bodies put in the void fraction: each body's volume times its
    /// model's solid share (alpha_fic for a fictitious-particle body, all of a big-particle
    /// body, none of a penalized one), m^3.
    pub fn solid_volume(&self, s: &ParticleState) -> f64 {
        self.exchange
            .iter()
            .zip(&self.rows)
            .filter(|(_, &i)| i != usize::MAX)
            .map(|(model, &i)| model.solid_share() * forces::sphere_volume(2.0 * s.radius[i]))
            .sum()
    }

    /// After the bed was spread (with [`BodyCoupler::radii`]): keeps the bed's solid volume
    /// and Sauter sums per cell, then adds each body's solid share. Returns the solid share
    /// of the bodies' volume outside the grid, m^3.
    pub fn spread(&mut self, grid: &Grid, s: &ParticleState, solid: &mut SolidVolume) -> f64 {
        self.real_solid.clone_from(&solid.solid_volume);
        self.real_volume_over_d.clear();
        self.real_volume_over_d.resize(grid.len(), 0.0);
        let pc = &solid.particle_cells;
        for p in 0..pc.len() {
            let r = self.radii[p];
            if r == 0.0 {
                continue;
            }
            let v_over_d = forces::sphere_volume(2.0 * r) / (2.0 * r);
            for (c, w) in pc.cells_of(p).iter().zip(pc.weights_of(p)) {
                self.real_volume_over_d[c.0 as usize] += w * v_over_d;
            }
        }
        let mut outside = 0.0;
        for (b, model) in self.exchange.iter().enumerate() {
            let cells = &mut self.cells[b];
            let i = self.rows[b];
            if i == usize::MAX {
                cells.clear();
                continue;
            }
            let (x, r) = (s.position[i], s.radius[i]);
            let share = model.solid_share();
            match model {
                BodyExchange::BigParticle { .. } => {
                    let one = spread_solid_volume(grid, Spreading::BigParticle, &[x], &[r]);
                    let v = forces::sphere_volume(2.0 * r);
                    cells.clear();
                    let pc = &one.particle_cells;
                    for (c, w) in pc.cells_of(0).iter().zip(pc.weights_of(0)) {
                        cells.push((*c, v * w));
                    }
                    outside += share * one.report.volume_outside;
                }
                BodyExchange::Penalization { .. } => {
                    outside += share * sphere_cell_volumes(grid, x, r, cells);
                    self.surface[b] = has_inside_centre(grid, cells, x, r);
                    if self.surface[b] {
                        add_surface_cells(grid, x, r, cells);
                    }
                }
                _ => outside += share * sphere_cell_volumes(grid, x, r, cells),
            }
            if share > 0.0 {
                for (c, v) in cells.iter() {
                    solid.solid_volume[c.0 as usize] += share * v;
                }
            }
        }
        outside
    }

    /// The bodies' drag, fluid velocity, torque and other forces into `out` (their rows),
    /// and the exchange cells (the bed's `base` with each body's own).
    pub fn forces(
        &mut self,
        f: &BodyFluid,
        s: &ParticleState,
        base: &ParticleCells,
        out: BodyOutputs,
    ) {
        let grid = f.grid;
        let v_cell = grid.cell_volume();
        self.torque.clear();
        self.torque.resize(s.len(), [0.0; 3]);
        for (b, model) in self.exchange.iter().enumerate() {
            let i = self.rows[b];
            if i == usize::MAX {
                continue;
            }
            let cells = &self.cells[b];
            let k = &mut self.k[b];
            k.clear();
            let ub = s.velocity[i];
            match *model {
                BodyExchange::Fictitious { d_fic, alpha_fic } => {
                    for (c, v) in cells {
                        let c = c.0 as usize;
                        let phi_r = self.real_solid[c] / v_cell;
                        let phi_f = alpha_fic * v / v_cell;
                        let d_r = if self.real_volume_over_d[c] > 0.0 {
                            self.real_solid[c] / self.real_volume_over_d[c]
                        } else {
                            d_fic
                        };
                        let d = binary_sauter_diameter(phi_r, d_r, phi_f, d_fic);
                        let slip = vec3::norm(vec3::sub(f.velocity[c], ub));
                        k.push(fictitious_coefficient(
                            f.void_fraction[c],
                            slip,
                            d,
                            alpha_fic,
                            *v,
                            f.density,
                            f.viscosity,
                        ));
                    }
                }
                BodyExchange::Penalization { eta } if self.surface[b] => {
                    for (c, _) in cells {
                        let (x, r) = (s.position[i], s.radius[i]);
                        k.push(surface_coefficient(
                            grid,
                            *c,
                            x,
                            r,
                            f.density,
                            f.viscosity,
                            eta,
                        ));
                    }
                }
                BodyExchange::Penalization { eta } => {
                    for (_, v) in cells {
                        k.push(penalization_coefficient(f.density, eta, *v));
                    }
                }
                BodyExchange::BigParticle { law } => {
                    let total: f64 = cells.iter().map(|e| e.1).sum();
                    let (mut u, mut eps) = ([0.0; 3], 0.0);
                    for (c, v) in cells {
                        vec3::add_assign(&mut u, vec3::scale(f.velocity[c.0 as usize], v / total));
                        eps += f.void_fraction[c.0 as usize] * v / total;
                    }
                    let kb = if total > 0.0 {
                        drag_coefficient(
                            law,
                            &DragInput {
                                void_fraction: eps.clamp(1e-6, 1.0),
                                slip_speed: vec3::norm(vec3::sub(u, ub)),
                                diameter: 2.0 * s.radius[i],
                                fluid_density: f.density,
                                viscosity: f.viscosity,
                            },
                        )
                    } else {
                        0.0
                    };
                    for (_, v) in cells {
                        k.push(kb * v / total);
                    }
                }
            }
            self.inside_before[b] = if model.inside_is_fluid() {
                inside_momentum(grid, cells, f.velocity, s.position[i])
            } else {
                ([0.0; 3], [0.0; 3])
            };
            let load = body_load(
                grid,
                cells,
                k,
                f.velocity,
                s.position[i],
                ub,
                s.angular_velocity[i],
            );
            out.drag_coefficient[i] = load.drag_coefficient;
            out.fluid_velocity[i] = load.fluid_velocity;
            self.torque[i] = load.torque;
            let other = body_other_force(
                model,
                cells,
                f.pressure_gradient,
                &BodyForceInput {
                    density: f.density,
                    volume: forces::sphere_volume(2.0 * s.radius[i]),
                    gravity: f.gravity,
                    pressure_gradient_force: f.pressure_gradient_force,
                    buoyancy: f.buoyancy,
                },
            );
            self.fluid_force[b] = vec3::add(
                vec3::scale(vec3::sub(load.fluid_velocity, ub), load.drag_coefficient),
                other,
            );
            out.other[i] = other;
            out.exchange_other[i] = [0.0; 3];
        }
        self.exchange_rows(s, base);
    }

    /// The turning part of each body's exchange (implicit exchange): the fluid in cell c
    /// gets K_c (w x r_c) / V_cell on top of the implicit K_c (U_s - u_c) the weights K_c / K
    /// hand it, so that it takes minus the body's force and torque (large_body.rs).
    pub fn add_rotation_sources(
        &self,
        grid: &Grid,
        s: &ParticleState,
        fields: &mut ExchangeFields,
    ) {
        let inv_v = 1.0 / grid.cell_volume();
        for (b, &i) in self.rows.iter().enumerate() {
            if i == usize::MAX || s.angular_velocity[i] == [0.0; 3] {
                continue;
            }
            let w = s.angular_velocity[i];
            for ((c, _), kc) in self.cells[b].iter().zip(&self.k[b]) {
                let rc = cell_offset(grid, *c, s.position[i]);
                vec3::add_assign(
                    &mut fields.explicit_source[c.0 as usize],
                    vec3::scale(vec3::cross(w, rc), kc * inv_v),
                );
            }
        }
    }

    /// The exchange cells: the bed's `base`, each body's segment replaced by K_c / K.
    fn exchange_rows(&mut self, s: &ParticleState, base: &ParticleCells) {
        let mut body_of_row = vec![usize::MAX; s.len()];
        for (b, &i) in self.rows.iter().enumerate() {
            if i != usize::MAX {
                body_of_row[i] = b;
            }
        }
        let ex = &mut self.exchange_cells;
        ex.offsets.clear();
        ex.offsets.push(0);
        ex.cells.clear();
        ex.weights.clear();
        for (p, &b) in body_of_row.iter().enumerate() {
            if b == usize::MAX {
                ex.cells.extend_from_slice(base.cells_of(p));
                ex.weights.extend_from_slice(base.weights_of(p));
            } else {
                let kb: f64 = self.k[b].iter().sum();
                if kb > 0.0 {
                    for ((c, _), kc) in self.cells[b].iter().zip(&self.k[b]) {
                        ex.cells.push(*c);
                        ex.weights.push(kc / kb);
                    }
                }
            }
            ex.offsets.push(ex.cells.len());
        }
    }
}

mod motion;
#[cfg(test)]
mod tests;
