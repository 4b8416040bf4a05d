//! One coupling step between a particle side and a fluid side, as a visible sequence of
//! the coupling models: locate and spread (void fraction) -> interpolate the fluid to the
//! particles -> drag and other fluid forces -> set them on the particles -> momentum exchange
//! -> advance the fluid. The same step on every fluid side: on the box grid the particles are
//! located and spread by the scene's void-fraction model; on an unstructured mesh (an
//! OpenFOAM case's own) the side locates them and each goes whole into its cell. The step
//! struct owns reusable buffers and the little history the virtual mass needs (the previous
//! fluid velocity and particle velocities); the models are in [`crate::coupling`].
//!
//! Fluid forces and what goes back to the fluid (model A, Zhou et al. 2010): the particle
//! feels drag + the listed forces. The fluid's own equations already hold -eps grad p and
//! div(eps tau), i.e. the pressure-gradient and viscous forces on the particles' volume
//! (and buoyancy, the hydrostatic part of grad p), so those are *not* sent back; drag,
//! virtual mass and lift are not in the fluid equations and are: the fluid's source is
//! minus (drag + virtual mass + lift) summed over the particles, spread with the weights of
//! the void fraction. The derived cell fields (vorticity for lift, div(tau) for the viscous
//! force, Du/Dt for virtual mass, [`crate::coupling::fields`]) are computed only when a listed
//! force needs them and reach the particles as the velocity does (gather over the particle's
//! cells, or trilinear). With `smoothing_length`, grad p and div(tau) reach the particles
//! through the transposed smoothing, so that the particles' shares add up to what the fluid's
//! eps-weighted terms leave to the smoothed solid volume. This is model A's split; the
//! coupling plan does not carry the formulation, and under model B (fluid with grad p, not
//! eps grad p) the pressure-gradient and viscous forces would be handed over too (see
//! [`crate::coupling::exchange`]).
//!
//! Rooms: [`spread`] (the void-fraction stage on either kind of cells), [`derived`] (the
//! derived fields and the transposed smoothing), [`history`] (the virtual mass's memory).

mod checkpoint;
mod derived;
mod history;
mod neighbourhood;
mod spread;

use crate::coupling::drag::{drag_coefficient, DragInput};
use crate::coupling::exchange::{
    exchange_on_cells_into, force_on_cells, CellVolumes, ExchangeFields, ExchangeMode,
    ParticleExchange,
};
use crate::coupling::forces;
use crate::coupling::interpolate::{gather, interpolate_all, InterpolationMethod};
use crate::coupling::virtual_mass::{implicit_virtual_mass_force, VirtualMassInput};
use crate::coupling::void_fraction::{DragVoidFraction, SolidVolume};
use crate::engine::body_coupling::{BodyCoupler, BodyFluid, BodyOutputs};
use crate::fluid::{FluidCells, FluidError, FluidExchange, FluidSide, FluidStepReport};
use crate::grid::CellIndex;
use crate::particles::{FluidLoad, ParticleState};
use crate::plan::CouplingPlan;
use crate::scene::names::FluidForceName;
use crate::vec3::{self, Vec3};
use std::time::Instant;

use derived::DerivedFields;
use history::VirtualMassHistory;
use neighbourhood::{split_local_drag, NeighbourhoodDrag};

/// What the coupling lost or clamped so far (reported, never silent).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CouplingLosses {
    /// Particle volume that fell outside the fluid grid, m^3 (summed over coupling steps).
    pub volume_outside: f64,
    /// Particle volume that clamping at the minimum void fraction dropped, m^3 (summed).
    pub volume_clamped: f64,
    /// Cell-steps that were clamped.
    pub cells_clamped: u64,
    /// The largest single-step clamp loss as a fraction of the particle volume.
    pub worst_clamp_fraction: f64,
    /// Particle volume left in closed cells (particles with no open cell): the fluid sees
    /// neither it nor its drag, m^3 (summed).
    pub volume_stranded: f64,
}

/// Reusable buffers and the running state of the coupling.
pub struct Coupler {
    plan: CouplingPlan,
    density: f64,
    viscosity: f64,
    gravity: Vec3,
    /// The cells' volumes on an unstructured mesh (empty on the box grid).
    mesh_volumes: Vec<f64>,
    solid: SolidVolume,
    scratch: Vec<f64>,
    /// The packing's void fraction (particle volume over the open volume of a cell): what
    /// the drag, the bodies and the outputs use.
    pub eps: Vec<f64>,
    pub eps_old: Vec<f64>,
    /// Share of each cell open to the fluid (`FluidPlan::open_fraction`; empty: all open).
    open: Vec<f64>,
    /// What the fluid sees where cells are cut by a solid boundary: open share x `eps`.
    eps_fluid: Vec<f64>,
    eps_fluid_old: Vec<f64>,
    uf: Vec<Vec3>,
    eps_p: Vec<f64>,
    /// The drag's void fraction from each particle's neighbourhood (neighbourhood.rs).
    neighbourhood: NeighbourhoodDrag,
    gradp_p: Vec<Vec3>,
    /// The pressure gradient smoothed for the solids (with smoothing only), and a buffer.
    gradp_cells: Vec<Vec3>,
    component: Vec<f64>,
    k_p: Vec<f64>,
    other: Vec<Vec3>,
    exchange_other: Vec<Vec3>,
    fields: ExchangeFields,
    needs: ForceSet,
    derived: DerivedFields,
    history: VirtualMassHistory,
    ones: Vec<f64>,
    zeros: Vec<f64>,
    zero_vectors: Vec<Vec3>,
    pub losses: CouplingLosses,
    /// The last step's balances ([`crate::stability`]): void-fraction volume and momentum
    /// exchange (NaN before the first step, and the exchange without two-way coupling).
    pub last_volume_imbalance: f64,
    pub last_exchange_imbalance: f64,
    /// Seconds per coupling stage.
    pub seconds: [f64; 5],
    first: bool,
    /// Restored from a checkpoint and not stepped since: a frozen bed, which spreads only at
    /// its first step, spreads once more (see [`Coupler::step`]).
    restored: bool,
    /// The large bodies' part of the step (scenes with `[[bodies]]` only).
    bodies: Option<BodyCoupler>,
    /// The spreading's threads ([`Coupler::with_threads`]).
    threads: spread::SpreadThreads,
}

/// The forces a scene lists, decided once from the plan (no name is matched per particle).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct ForceSet {
    pressure_gradient: bool,
    buoyancy: bool,
    viscous: bool,
    virtual_mass: bool,
    lift: bool,
}

impl ForceSet {
    fn of(forces: &[FluidForceName]) -> ForceSet {
        let mut set = ForceSet::default();
        for f in forces {
            match f {
                FluidForceName::PressureGradient => set.pressure_gradient = true,
                FluidForceName::Buoyancy => set.buoyancy = true,
                FluidForceName::Viscous => set.viscous = true,
                FluidForceName::VirtualMass => set.virtual_mass = true,
                FluidForceName::Lift => set.lift = true,
            }
        }
        set
    }
}

/// Names of the coupling stages, for timing.
pub const COUPLING_STAGES: [&str; 5] = [
    "void_fraction",
    "interpolate",
    "fluid_forces_model",
    "exchange",
    "fluid",
];

/// The models that need the box grid (a mesh's cells have no neighbours to spread to,
/// interpolate between or difference over).
pub(super) const NEEDS_THE_GRID: &str =
    "needs fluidize's box grid (the scene's checks refuse it on an OpenFOAM case's own mesh)";

impl Coupler {
    /// The coupling of `plan` on the fluid's `cells`.
    pub fn new(
        plan: CouplingPlan,
        density: f64,
        viscosity: f64,
        gravity: Vec3,
        cells: FluidCells,
    ) -> Coupler {
        let needs = ForceSet::of(&plan.forces);
        let n = cells.len();
        Coupler {
            plan,
            density,
            viscosity,
            gravity,
            mesh_volumes: match cells {
                FluidCells::Grid(_) => Vec::new(),
                FluidCells::Mesh(m) => m.volumes.clone(),
            },
            solid: SolidVolume::default(),
            scratch: Vec::new(),
            eps: vec![1.0; n],
            eps_old: vec![1.0; n],
            open: Vec::new(),
            eps_fluid: Vec::new(),
            eps_fluid_old: Vec::new(),
            uf: Vec::new(),
            eps_p: Vec::new(),
            neighbourhood: NeighbourhoodDrag::default(),
            gradp_p: Vec::new(),
            gradp_cells: Vec::new(),
            component: Vec::new(),
            k_p: Vec::new(),
            other: Vec::new(),
            exchange_other: Vec::new(),
            fields: ExchangeFields::default(),
            needs,
            derived: DerivedFields::default(),
            history: VirtualMassHistory::default(),
            ones: vec![1.0; n],
            zeros: vec![0.0; n],
            zero_vectors: vec![[0.0; 3]; n],
            losses: CouplingLosses::default(),
            last_volume_imbalance: f64::NAN,
            last_exchange_imbalance: f64::NAN,
            seconds: [0.0; 5],
            first: true,
            restored: false,
            bodies: None,
            threads: spread::SpreadThreads::default(),
        }
    }

    /// Couples the large bodies of the plan too (nothing changes without any).
    pub fn with_bodies(mut self, bodies: &[crate::bodies::BodyPlan]) -> Coupler {
        if !bodies.is_empty() {
            self.bodies = Some(BodyCoupler::new(bodies, self.plan.drag));
        }
        self
    }

    /// Cells cut by a solid boundary (`FluidPlan::open_fraction`): the fluid sees the
    /// void fraction times the cell's open share; the particles' drag keeps the packing's
    /// own void fraction, their volume over the open part of the cell.
    pub fn with_open_fraction(mut self, open: &[f64]) -> Coupler {
        if open.iter().any(|o| *o < 1.0) {
            self.open = open.to_vec();
        }
        self
    }

    /// Whether this step spreads the particles anew (and so needs them located on a mesh):
    /// every step, but only the first for a frozen bed (and the first after a restart).
    pub fn needs_locating(&self, frozen: bool) -> bool {
        !frozen || self.first || self.restored
    }

    /// The fluid's force on the first body at the last step ([`crate::engine::body_coupling`]), N.
    pub fn first_body_fluid_force(&self) -> Option<Vec3> {
        self.bodies
            .as_ref()
            .and_then(|b| b.fluid_force.first().copied())
    }

    /// One coupling step: fluid forces on the particles (returned as their load) from the
    /// current fluid, then the exchange and one fluid step of `dt`. On a mesh, `located` is
    /// each particle's cell (the side located them; every particle has one).
    pub fn step<F: FluidSide + ?Sized>(
        &mut self,
        fluid: &mut F,
        s: &ParticleState,
        located: Option<&[CellIndex]>,
        dt: f64,
        frozen: bool,
    ) -> Result<(FluidLoad, FluidStepReport), FluidError> {
        let mut t = Instant::now();
        let n = s.len();
        if self.needs_locating(frozen) {
            // After a restart a frozen bed spreads its unchanged positions again: what the
            // spreading derives and the checkpoint does not hold (the neighbourhood's void
            // fractions, the large bodies' cells and coefficients) comes back bit for bit,
            // and its losses, counted at the first step, are not counted twice.
            let kept = (frozen && self.restored).then_some(self.losses);
            self.restored = false;
            self.update_void_fraction(&*fluid, s, located);
            self.update_local_void_fraction(fluid.grid(), s);
            if let Some(losses) = kept {
                self.losses = losses;
            }
        } else {
            self.eps_old.clone_from(&self.eps);
            self.eps_fluid_old.clone_from(&self.eps_fluid);
        }
        t = lap(&mut self.seconds[0], t);

        // Fluid at the particles: the weighted mean over the particle's own cells (so that
        // the exchange balances the particle forces exactly), or trilinear.
        let grid = fluid.grid().cloned();
        self.uf.resize(n, [0.0; 3]);
        self.eps_p.resize(n, 1.0);
        match self.plan.interpolation {
            InterpolationMethod::Cell => {
                gather(fluid.velocity(), &self.solid.particle_cells, &mut self.uf)
            }
            InterpolationMethod::Trilinear => interpolate_all(
                grid.as_ref().expect(NEEDS_THE_GRID),
                InterpolationMethod::Trilinear,
                fluid.velocity(),
                &s.position,
                &mut self.uf,
            ),
        }
        gather(&self.eps, &self.solid.particle_cells, &mut self.eps_p);
        // The pressure gradient the solids feel (the fluid side's
        // `solids_pressure_gradient`): with smoothing, the transposed smoothing of it, so that
        // the particles' pressure-gradient forces add up to what the fluid's -eps grad p
        // leaves to its (smoothed) solid volume; else the fluid side's own. (Bodies read it
        // only for the listed pressure-gradient force too.)
        let smoothed = self.plan.smoothing_length > 0.0 && self.needs.pressure_gradient;
        if smoothed {
            self.smooth_pressure_gradient(
                grid.as_ref().expect(NEEDS_THE_GRID),
                fluid.solids_pressure_gradient(),
            );
        }
        let gradp: &[Vec3] = if smoothed {
            &self.gradp_cells
        } else {
            fluid.solids_pressure_gradient()
        };
        if self.needs.pressure_gradient {
            self.gradp_p.resize(n, [0.0; 3]);
            gather(gradp, &self.solid.particle_cells, &mut self.gradp_p);
        }
        if self.needs.viscous || self.needs.lift || self.needs.virtual_mass {
            self.derive_fields(
                grid.as_ref().expect(NEEDS_THE_GRID),
                fluid.velocity(),
                &s.position,
                dt,
            );
        }
        t = lap(&mut self.seconds[1], t);

        self.particle_forces(s, dt, frozen);
        if let Some(b) = &mut self.bodies {
            if frozen {
                b.prepare(s);
            }
            b.forces(
                &BodyFluid {
                    grid: grid.as_ref().expect(NEEDS_THE_GRID),
                    velocity: fluid.velocity(),
                    pressure_gradient: if smoothed {
                        &self.gradp_cells
                    } else {
                        fluid.pressure_gradient()
                    },
                    void_fraction: &self.eps,
                    density: self.density,
                    viscosity: self.viscosity,
                    gravity: self.gravity,
                    pressure_gradient_force: self.needs.pressure_gradient,
                    buoyancy: self.needs.buoyancy,
                },
                s,
                &self.solid.particle_cells,
                BodyOutputs {
                    drag_coefficient: &mut self.k_p,
                    fluid_velocity: &mut self.uf,
                    other: &mut self.other,
                    exchange_other: &mut self.exchange_other,
                },
            );
        }
        t = lap(&mut self.seconds[2], t);

        let mut load = FluidLoad {
            explicit: self.other.clone(),
            drag_coefficient: self.k_p.clone(),
            fluid_velocity: self.uf.clone(),
            explicit_torque: match &self.bodies {
                Some(b) => b.torque.clone(),
                None => Vec::new(),
            },
        };
        if !self.plan.two_way {
            t = lap(&mut self.seconds[3], t);
            let report = fluid.advance(
                dt,
                &FluidExchange {
                    void_fraction: &self.ones,
                    void_fraction_old: &self.ones,
                    ksl: &self.zeros,
                    particle_velocity: &self.zero_vectors,
                    explicit_source: &self.zero_vectors,
                },
            )?;
            lap(&mut self.seconds[4], t);
            return Ok((load, report));
        }

        // Momentum exchange back to the fluid.
        let exchange_cells = match &self.bodies {
            Some(b) => &b.exchange_cells,
            None => &self.solid.particle_cells,
        };
        let volumes = match fluid.cells() {
            FluidCells::Grid(g) => CellVolumes::of_grid(g),
            FluidCells::Mesh(_) => CellVolumes::PerCell(&self.mesh_volumes),
        };
        exchange_on_cells_into(
            &volumes,
            self.plan.exchange,
            &ParticleExchange {
                drag_coefficient: &self.k_p,
                velocity: &s.velocity,
                fluid_velocity: &self.uf,
                other_forces: &self.exchange_other,
                cells: exchange_cells,
            },
            &mut self.fields,
        );
        if let (Some(b), ExchangeMode::Implicit) = (&self.bodies, self.plan.exchange) {
            b.add_rotation_sources(grid.as_ref().expect(NEEDS_THE_GRID), s, &mut self.fields);
        }
        // What the fields put on the fluid against what the particles were given.
        let on_fluid = force_on_cells(&volumes, &self.fields, fluid.velocity());
        let mut on_particles = [0.0; 3];
        for i in 0..n {
            let drag = vec3::scale(vec3::sub(self.uf[i], s.velocity[i]), self.k_p[i]);
            vec3::add_assign(&mut on_particles, vec3::add(drag, self.exchange_other[i]));
        }
        self.last_exchange_imbalance = crate::stability::exchange_imbalance(on_fluid, on_particles);
        t = lap(&mut self.seconds[3], t);
        let (void_fraction, void_fraction_old) = self.fluid_void_fractions();
        let report = fluid.advance(
            dt,
            &FluidExchange {
                void_fraction,
                void_fraction_old,
                ksl: &self.fields.k_sl,
                particle_velocity: &self.fields.u_s,
                explicit_source: &self.fields.explicit_source,
            },
        )?;
        // Bodies get exactly minus the impulse the fluid just took from them
        // (body_coupling.rs: stiff penalization needs it).
        if let Some(b) = &mut self.bodies {
            b.after_fluid(
                grid.as_ref().expect(NEEDS_THE_GRID),
                fluid.velocity(),
                &self.eps,
                self.density,
                self.viscosity,
                self.gravity,
                dt,
                s,
                &mut load,
            );
        }
        lap(&mut self.seconds[4], t);
        Ok((load, report))
    }

    /// The drag coefficient and the other fluid forces of each particle, from the fluid at
    /// the particles: `k_p`, `other` (on the particle) and `exchange_other` (the part sent
    /// back to the fluid: the forces model A's fluid equations do not already hold).
    fn particle_forces(&mut self, s: &ParticleState, dt: f64, frozen: bool) {
        let n = s.len();
        self.k_p.resize(n, 0.0);
        self.other.resize(n, [0.0; 3]);
        self.exchange_other.resize(n, [0.0; 3]);
        let needs = self.needs;
        if needs.virtual_mass {
            self.history.prepare(&s.id);
        }
        let d_fields = &self.derived;
        for i in 0..n {
            let d = 2.0 * s.radius[i];
            let (eps, u_seen) = match self.plan.drag_void_fraction {
                DragVoidFraction::Cell => (
                    self.eps_p[i].clamp(self.plan.min_void_fraction, 1.0),
                    self.uf[i],
                ),
                DragVoidFraction::Neighbourhood | DragVoidFraction::Profile => (
                    self.neighbourhood.eps[i],
                    self.neighbourhood
                        .seen_velocity(i, self.uf[i], self.eps_p[i]),
                ),
            };
            let slip_vector = vec3::sub(u_seen, s.velocity[i]);
            let slip = vec3::norm(slip_vector);
            self.k_p[i] = drag_coefficient(
                self.plan.drag,
                &DragInput {
                    void_fraction: eps,
                    slip_speed: slip,
                    diameter: d,
                    fluid_density: self.density,
                    viscosity: self.viscosity,
                },
            );
            // The implicit coefficient and the explicit rest of the drag K (u_seen - v).
            let rest = match self.plan.drag_void_fraction {
                DragVoidFraction::Cell => [0.0; 3],
                kind => {
                    let (k, rest) = split_local_drag(
                        kind,
                        self.k_p[i],
                        u_seen,
                        self.uf[i],
                        s.velocity[i],
                        self.eps_p[i] / eps,
                    );
                    self.k_p[i] = k;
                    rest
                }
            };
            let volume = forces::sphere_volume(d);
            let mut other = [0.0; 3];
            let mut sent_back = [0.0; 3];
            vec3::add_assign(&mut other, rest);
            vec3::add_assign(&mut sent_back, rest);
            if needs.pressure_gradient {
                vec3::add_assign(
                    &mut other,
                    forces::pressure_gradient_force(volume, self.gradp_p[i]),
                );
            }
            if needs.buoyancy {
                vec3::add_assign(
                    &mut other,
                    forces::buoyancy_force(self.density, volume, self.gravity),
                );
            }
            if needs.viscous {
                vec3::add_assign(
                    &mut other,
                    forces::viscous_force(volume, d_fields.div_tau_p[i]),
                );
            }
            if needs.lift {
                let lift = forces::saffman_mei_lift_force(
                    self.density,
                    self.viscosity,
                    d,
                    slip_vector,
                    d_fields.vorticity_p[i],
                );
                vec3::add_assign(&mut other, lift);
                vec3::add_assign(&mut sent_back, lift);
            }
            if needs.virtual_mass {
                // Last: its estimate of the particle's acceleration uses the forces above.
                // The implicit drag (`other` holds the neighbourhood's explicit rest).
                let drag = vec3::scale(vec3::sub(self.uf[i], s.velocity[i]), self.k_p[i]);
                let known = vec3::add(drag, other);
                let vm = implicit_virtual_mass_force(&VirtualMassInput {
                    velocity: s.velocity[i],
                    mass: s.mass[i],
                    fluid_density: self.density,
                    volume,
                    fluid_acceleration: d_fields.acceleration_p[i],
                    known_force: known,
                    gravity: self.gravity,
                    dt,
                    held: frozen,
                    previous: self.history.previous(i, s.id[i]),
                });
                vec3::add_assign(&mut other, vm);
                vec3::add_assign(&mut sent_back, vm);
                self.history.current_force[i] = vm;
            }
            self.other[i] = other;
            self.exchange_other[i] = sent_back;
        }
        if needs.virtual_mass {
            self.history.store(s);
        }
    }

    /// Capacity of each derived-field and history buffer (div(tau), vorticity, Du/Dt, the
    /// previous fluid velocity, the previous particle velocities), cells or particles: zero
    /// for the forces the scene does not list.
    pub fn derived_field_sizes(&self) -> [usize; 5] {
        let d = &self.derived;
        [
            d.div_tau.capacity() + d.div_tau_p.capacity(),
            d.vorticity.capacity() + d.vorticity_p.capacity(),
            d.acceleration.capacity() + d.acceleration_p.capacity(),
            d.velocity_old.capacity(),
            self.history.capacity(),
        ]
    }

    /// The exchange fields of the last step (for balance checks).
    pub fn fields(&self) -> &ExchangeFields {
        &self.fields
    }
}

fn lap(acc: &mut f64, since: Instant) -> Instant {
    let now = Instant::now();
    *acc += (now - since).as_secs_f64();
    now
}
