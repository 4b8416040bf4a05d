//! The native DEM side, [`NativeDem`]: its state and one velocity-Verlet step as a visible
//! sequence of stages (module doc of [`crate::particles::native`]), the force evaluation
//! (neighbours, pair contacts, walls, fluid forces) with the run-time checks, and the
//! [`ParticleSide`] the engine drives.

use crate::particles::native::clump;
use crate::particles::native::config::Config;
use crate::particles::native::integrate::{
    add_rows_on, kick, kick_checked, kick_drift, kick_implicit, rotation_kick_on,
};
use crate::particles::native::neighbour::{HistoryKinds, NeighbourList};
use crate::particles::native::rigid_contact::RigidContacts;
use crate::particles::native::stage_clock::{Stage, StageClock, STAGES};
use crate::particles::native::walls::WallList;
use crate::particles::{
    ContactDiagnostics, DemError, FluidLoad, ParticleId, ParticleSide, ParticleState,
};
use crate::plan::scene_plan::Plan;
use crate::plan::walls::WallGeometry;
use crate::scene::RollingModel;
use crate::vec3::Vec3;
use std::time::Instant;

/// The native DEM side.
pub struct NativeDem {
    pub(super) cfg: Config,
    pub(super) state: ParticleState,
    pub(super) force: Vec<Vec3>,
    pub(super) torque: Vec<Vec3>,
    pub(super) inv_mass: Vec<f64>,
    pub(super) inv_inertia: Vec<f64>,
    pub(super) list: NeighbourList,
    /// Particle-wall candidates with their histories.
    pub(super) wall_list: WallList,
    /// The wall geometries, in the plan's order.
    pub(super) wall_geometry: Vec<WallGeometry>,
    /// What each thread adds to rows beyond its chunk of the pair loop (threads > 1 only).
    pub(super) spills: Vec<crate::particles::native::spill::Spill>,
    pub(super) pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    pub(super) step: u64,
    pub(super) start_time: f64,
    pub(super) diagnostics: ContactDiagnostics,
    pub(super) clock: StageClock,
    pub(super) removed: u64,
    /// Dense index of the particle with id 0 (whose contacts the metrics follow).
    pub(super) tracked: usize,
    /// Fluid forces set by the engine (coupled scenes only).
    pub(super) fluid: Option<FluidLoad>,
    /// Rigid clumps, when the scene has `[[clumps]]` (their members are among the particles).
    pub(super) clumps: Option<clump::ClumpSet>,
    /// What a contact on a clump member sees of its body (the effective mass along the
    /// normal, the rolling inertia): rows refreshed whenever they move
    /// ([`NativeDem::refresh_rigid_rows`]), bodies at every force evaluation; `None` without
    /// clumps (the contacts then read the state's masses).
    pub(super) rigid: Option<RigidContacts>,
}

impl NativeDem {
    /// Builds the native DEM from a plan and computes the initial forces.
    pub fn new(plan: &Plan) -> Result<NativeDem, DemError> {
        let init = &plan.initial;
        let n = init.len();
        let mut mass = Vec::with_capacity(n);
        let mut inertia = Vec::with_capacity(n);
        for (r, m) in init.radius.iter().zip(&init.material) {
            let ms =
                plan.materials.density[*m as usize] * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            mass.push(ms);
            inertia.push(0.4 * ms * r * r);
        }
        let cfg = Config::new(plan);
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();
        let inv_inertia = inertia.iter().map(|i| 1.0 / i).collect();
        let state = ParticleState {
            id: (0..n as u64).map(ParticleId).collect(),
            position: init.position.clone(),
            velocity: init.velocity.clone(),
            angular_velocity: init.angular_velocity.clone(),
            radius: init.radius.clone(),
            mass,
            inertia,
            material: init.material.clone(),
        };
        let wall_geometry = cfg.walls.iter().map(|w| w.geometry).collect();
        let pool = crate::machine::shared_pool(cfg.threads).map_err(|e| {
            DemError::Checkpoint(format!("cannot start {} threads: {e}", cfg.threads))
        })?;
        let mut dem = NativeDem {
            force: vec![[0.0; 3]; n],
            torque: if cfg.rotation {
                vec![[0.0; 3]; n]
            } else {
                Vec::new()
            },
            inv_mass,
            inv_inertia,
            list: NeighbourList::default(),
            wall_list: WallList::default(),
            wall_geometry,
            spills: Vec::new(),
            pool,
            step: 0,
            start_time: 0.0,
            diagnostics: ContactDiagnostics::default(),
            clock: StageClock::default(),
            removed: 0,
            tracked: if n > 0 { 0 } else { usize::MAX },
            fluid: None,
            clumps: if plan.clumps.bodies.is_empty() {
                None
            } else {
                Some(clump::ClumpSet::new(&plan.clumps))
            },
            rigid: None,
            state,
            cfg,
        };
        dem.refresh_rigid_rows();
        dem.rebuild_neighbours();
        dem.compute_forces()?;
        Ok(dem)
    }

    /// The clump of each row in [`NativeDem::rigid`] (at the start, after the rows moved).
    pub(super) fn refresh_rigid_rows(&mut self) {
        if let Some(c) = &self.clumps {
            let n = self.state.len();
            match &mut self.rigid {
                Some(r) => r.refresh_rows(c, n),
                None => self.rigid = Some(RigidContacts::new(c, n)),
            }
        }
    }

    /// How many contact histories are allocated: (pair tangential, pair rolling,
    /// wall tangential, wall rolling). Zero for effects the plan does not call for.
    pub fn history_sizes(&self) -> (usize, usize, usize, usize) {
        (
            self.list.shear.len(),
            self.list.roll.len(),
            self.wall_list.shear.len(),
            self.wall_list.roll.len(),
        )
    }

    /// How many times the neighbour list was built.
    pub fn neighbour_builds(&self) -> u64 {
        self.list.builds
    }

    /// The rigid clumps, when the scene has any.
    pub fn clumps(&self) -> Option<&clump::ClumpSet> {
        self.clumps.as_ref()
    }

    /// The DEM time step, s.
    pub fn dt(&self) -> f64 {
        self.cfg.dt
    }

    pub(super) fn kinds(&self) -> HistoryKinds {
        HistoryKinds {
            shear: self.cfg.friction,
            roll: self.cfg.rolling == RollingModel::Epsd,
        }
    }

    pub(super) fn rebuild_neighbours(&mut self) {
        self.reorder_if_due();
        let kinds = self.kinds();
        self.list.rebuild(
            &self.state.position,
            &self.state.radius,
            self.cfg.skin,
            &self.cfg.periodicity,
            kinds,
            self.cfg.threads,
        );
        if let Some(c) = &self.clumps {
            c.exclude_internal(&mut self.list, self.state.len());
        }
        if !self.wall_geometry.is_empty() {
            self.wall_list.rebuild(
                &self.wall_geometry,
                &self.state.position,
                &self.state.radius,
                self.cfg.skin,
                kinds.shear,
                kinds.roll,
            );
        }
    }

    /// Half kick of the velocities: with the implicit drag when fluid forces are set.
    /// `gravity` false skips adding g (zero then anyway; adding +0 is exact either way).
    pub(super) fn kick(&mut self, half: f64, gravity: bool) {
        match &self.fluid {
            Some(f) => kick_implicit(
                &mut self.state.velocity,
                &self.force,
                &self.inv_mass,
                half,
                self.cfg.gravity,
                &f.drag_coefficient,
                &f.fluid_velocity,
            ),
            None => kick(
                &mut self.state.velocity,
                &self.force,
                &self.inv_mass,
                half,
                self.cfg.gravity,
                gravity,
            ),
        }
    }

    /// One velocity-Verlet step.
    pub(super) fn step_once(&mut self) -> Result<(), DemError> {
        let dt = self.cfg.dt;
        let half = 0.5 * dt;
        let mut t = Instant::now();

        // Clumps: first half kick and drift of the bodies (members placed below).
        if let Some(c) = &mut self.clumps {
            let f = self.fluid.as_ref();
            c.gather(
                &self.state.position,
                &self.state.velocity,
                &self.force,
                &self.torque,
                f.map(|f| (&f.drag_coefficient[..], &f.fluid_velocity[..])),
            );
            c.kick(half, self.cfg.gravity);
            c.drift(dt);
        }

        // First half kick and drift (one pass without fluid forces).
        let pool = self.pool.as_deref();
        if self.fluid.is_some() {
            self.kick(half, true);
            for (x, v) in self.state.position.iter_mut().zip(&self.state.velocity) {
                for k in 0..3 {
                    x[k] += dt * v[k];
                }
            }
        } else {
            kick_drift(
                &mut self.state.velocity,
                &mut self.state.position,
                &self.force,
                &self.inv_mass,
                half,
                self.cfg.gravity,
                dt,
                pool,
            );
        }
        if self.cfg.periodicity.any() {
            for x in self.state.position.iter_mut() {
                self.cfg.periodicity.wrap(x);
            }
        }
        t = self.clock.record(Stage::Integrate, t);
        if self.cfg.rotation {
            rotation_kick_on(
                &mut self.state.angular_velocity,
                &self.torque,
                &self.inv_inertia,
                half,
                self.pool.as_deref(),
            );
            t = self.clock.record(Stage::Rotation, t);
        }
        if let Some(c) = &self.clumps {
            let s = &mut self.state;
            c.place_members(
                &mut s.position,
                &mut s.velocity,
                &mut s.angular_velocity,
                true,
            );
        }
        if self.cfg.any_open {
            self.remove_escaped()?;
            t = self.clock.record(Stage::OpenFaces, t);
        }

        self.step += 1;
        self.compute_forces_timed(&mut t)?;

        // The second half kick with the speed check of every row in the same pass (without
        // fluid forces); the check names the first row only when one fails.
        let bad = if self.fluid.is_some() {
            self.kick(half, self.cfg.has_gravity);
            true
        } else {
            kick_checked(
                &mut self.state.velocity,
                &self.state.position,
                &self.force,
                &self.inv_mass,
                half,
                self.cfg.gravity,
                self.cfg.has_gravity,
                self.cfg.speed_bound,
                self.pool.as_deref(),
            )
        };
        t = self.clock.record(Stage::Integrate, t);
        if self.cfg.rotation {
            rotation_kick_on(
                &mut self.state.angular_velocity,
                &self.torque,
                &self.inv_inertia,
                half,
                self.pool.as_deref(),
            );
            t = self.clock.record(Stage::Rotation, t);
        }
        // Every step: a diverging integration is caught at the step it crosses the bound.
        let check = if bad {
            crate::stability::bounds::first_too_fast(&self.state, self.cfg.speed_bound)
        } else {
            None
        };
        self.clock.record(Stage::Integrate, t);
        if let Some((i, speed)) = check {
            if !speed.is_finite() || !self.state.position[i].iter().all(|x| x.is_finite()) {
                return Err(self.non_finite(i, "velocity"));
            }
            return Err(DemError::SpeedBound {
                id: self.state.id[i].0,
                position: self.state.position[i],
                speed,
                limit: self.cfg.speed_bound,
                source_detail: self.cfg.speed_source.clone(),
                time: self.time(),
                dt: self.cfg.dt,
            });
        }
        if let Some(c) = &mut self.clumps {
            let f = self.fluid.as_ref();
            c.gather(
                &self.state.position,
                &self.state.velocity,
                &self.force,
                &self.torque,
                f.map(|f| (&f.drag_coefficient[..], &f.fluid_velocity[..])),
            );
            let g = if self.cfg.has_gravity {
                self.cfg.gravity
            } else {
                [0.0; 3]
            };
            c.kick(half, g);
            let s = &mut self.state;
            c.place_members(
                &mut s.position,
                &mut s.velocity,
                &mut s.angular_velocity,
                false,
            );
        }
        Ok(())
    }

    pub(super) fn compute_forces(&mut self) -> Result<(), DemError> {
        let mut t = Instant::now();
        self.compute_forces_timed(&mut t)
    }

    /// Neighbour update, pair contacts and walls, with stage timing.
    pub(super) fn compute_forces_timed(&mut self, t: &mut Instant) -> Result<(), DemError> {
        match self
            .list
            .needs_rebuild(&self.state.position, self.cfg.skin, &self.cfg.periodicity)
        {
            Ok(true) => self.rebuild_neighbours(),
            Ok(false) => {}
            Err(i) => return Err(self.non_finite(i, "position")),
        }
        *t = self.clock.record(Stage::Neighbours, *t);

        if let (Some(r), Some(c)) = (&mut self.rigid, &self.clumps) {
            r.refresh_bodies(c);
        }
        let mut stats = self.pair_forces();
        *t = self.clock.record(Stage::Contacts, *t);
        if !self.cfg.walls.is_empty() {
            let w = self.wall_forces();
            stats.merge(&w);
            *t = self.clock.record(Stage::Walls, *t);
        }
        if let Some(f) = &self.fluid {
            add_rows_on(&mut self.force, &f.explicit, self.pool.as_deref());
            if self.cfg.rotation {
                add_rows_on(&mut self.torque, &f.explicit_torque, self.pool.as_deref());
            }
            *t = self.clock.record(Stage::FluidForces, *t);
        }
        self.diagnostics = ContactDiagnostics {
            active_contacts: stats.active,
            first_particle_contacts: stats.first,
            first_particle_index: self.tracked,
            elastic_energy: stats.elastic,
            wall_force: Some(stats.wall_force),
        };
        if stats.worst_overlap > self.cfg.overlap_limit {
            let (a, b) = stats.worst_pair;
            // A wall contact records wall k as u32::MAX - k (see wall_forces).
            let with = if (b as usize) < self.state.len() {
                format!("particle {}", self.state.id[b as usize].0)
            } else {
                let k = (u32::MAX - b) as usize;
                format!(
                    "wall `{}`",
                    self.cfg
                        .walls
                        .get(k)
                        .map(|w| w.label.as_str())
                        .unwrap_or("?")
                )
            };
            return Err(DemError::ExcessiveOverlap {
                a: self.state.id[a as usize].0,
                position: self.state.position[a as usize],
                with,
                overlap_fraction: stats.worst_overlap,
                limit: self.cfg.overlap_limit,
                time: self.time(),
            });
        }
        Ok(())
    }

    pub(super) fn non_finite(&self, i: usize, quantity: &'static str) -> DemError {
        DemError::NonFinite {
            id: self.state.id[i].0,
            position: self.state.position[i],
            time: self.time(),
            quantity,
            dt: self.cfg.dt,
        }
    }
}

impl ParticleSide for NativeDem {
    fn advance(&mut self, steps: u64) -> Result<(), DemError> {
        for _ in 0..steps {
            self.step_once()?;
        }
        Ok(())
    }
    fn state(&self) -> &ParticleState {
        &self.state
    }
    fn time(&self) -> f64 {
        self.start_time + self.step as f64 * self.cfg.dt
    }
    fn steps_done(&self) -> u64 {
        self.step
    }
    fn diagnostics(&self) -> ContactDiagnostics {
        self.diagnostics
    }
    fn timing(&self) -> Vec<(&'static str, f64)> {
        STAGES
            .iter()
            .filter(|(s, _)| self.clock.calls[*s as usize] > 0)
            .map(|(s, name)| (*name, self.clock.seconds[*s as usize]))
            .collect()
    }
    fn stage_calls(&self) -> Vec<(&'static str, u64)> {
        let mut calls: Vec<(&'static str, u64)> = STAGES
            .iter()
            .filter(|(s, _)| self.clock.calls[*s as usize] > 0)
            .map(|(s, name)| (*name, self.clock.calls[*s as usize]))
            .collect();
        calls.push(("neighbour_builds", self.list.builds));
        calls
    }
    fn removed(&self) -> u64 {
        self.removed
    }
    fn remove_particles(&mut self, gone: &[bool]) -> Result<(), DemError> {
        let count = gone.iter().filter(|g| **g).count();
        if gone.len() == self.state.len() && count > 0 {
            self.drop_particles(gone, count);
        }
        Ok(())
    }
    fn set_fluid_load(&mut self, load: FluidLoad) {
        let n = self.state.len();
        debug_assert!(
            load.explicit.len() == n
                && load.drag_coefficient.len() == n
                && load.fluid_velocity.len() == n
        );
        self.fluid = Some(load);
    }
}
