//! The body coupling after the fluid step: each body's fluid force and torque for the coming
//! interval from the fluid's response to the step, with the virtual mass of
//! [`crate::coupling::body_motion`], and the history that needs (each body's velocity at the
//! previous step).

use super::BodyCoupler;
use crate::coupling::body_motion::{
    forced_fluid, hydrodynamic_load, inside_momentum, virtual_mass_step, viscous_layer_mass,
    SPHERE_ADDED_MASS_COEFFICIENT,
};
use crate::coupling::forces;
use crate::coupling::large_body::body_load;
use crate::grid::Grid;
use crate::particles::{FluidLoad, ParticleState};
use crate::vec3::{self, Vec3};

/// A body at the previous step after the fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Previous {
    velocity: Vec3,
    angular_velocity: Vec3,
    /// The step's length, s.
    dt: f64,
}

impl BodyCoupler {
    /// After the fluid step of `dt` (two-way coupling; `velocity` the fluid's new cell
    /// velocities): each body's fluid force for the coming interval (module doc of
    /// [`crate::coupling::body_motion`]). F_h = sum_c K_c (u_c' - U - w x r_c), minus what the
    /// fluid received, plus for a penalized body rho (I' - I) / dt, the change of the fluid's
    /// momentum in its volume; then the virtual-mass step with C the fluid the step moved
    /// along outside the body's volume (plus, for a penalized sphere, C_m rho V and the viscous
    /// layer the step drags along; `viscosity` the fluid's, Pa s) and the body's
    /// acceleration over the previous interval, with the body's weight and its other fluid
    /// forces as the known forces (contacts are not known here). The torque likewise; the
    /// implicit drag coefficient is set to zero (the force is explicit).
    #[allow(clippy::too_many_arguments)]
    pub fn after_fluid(
        &mut self,
        grid: &Grid,
        velocity: &[Vec3],
        void_fraction: &[f64],
        density: f64,
        viscosity: f64,
        gravity: Vec3,
        dt: f64,
        s: &ParticleState,
        load: &mut FluidLoad,
    ) {
        for (b, &i) in self.rows.iter().enumerate() {
            if i == usize::MAX {
                self.previous[b] = None;
                continue;
            }
            let model = self.exchange[b];
            let cells = &self.cells[b];
            let (x, u, w) = (s.position[i], s.velocity[i], s.angular_velocity[i]);
            let l = body_load(grid, cells, &self.k[b], velocity, x, u, w);
            let drag = vec3::scale(vec3::sub(l.fluid_velocity, u), l.drag_coefficient);
            let fluid_inside = model.inside_is_fluid();
            let inside = fluid_inside.then(|| {
                (
                    self.inside_before[b],
                    inside_momentum(grid, cells, velocity, x),
                )
            });
            let (f_h, t_h) = hydrodynamic_load(drag, l.torque, inside, density, dt);
            let forced = forced_fluid(
                grid,
                cells,
                &self.k[b],
                void_fraction,
                density,
                dt,
                x,
                fluid_inside,
            );
            let volume = forces::sphere_volume(2.0 * s.radius[i]);
            let added = if fluid_inside {
                SPHERE_ADDED_MASS_COEFFICIENT * density * volume
                    + viscous_layer_mass(density, viscosity, s.radius[i], dt)
            } else {
                0.0
            };
            let (a, alpha) = match self.previous[b] {
                Some(p) if p.dt > 0.0 => (
                    vec3::scale(vec3::sub(u, p.velocity), 1.0 / p.dt),
                    vec3::scale(vec3::sub(w, p.angular_velocity), 1.0 / p.dt),
                ),
                _ => ([0.0; 3], [0.0; 3]),
            };
            let other = load.explicit[i];
            let known = vec3::add(vec3::scale(gravity, s.mass[i]), other);
            let force = virtual_mass_step(s.mass[i], forced.mass + added, known, f_h, a);
            let torque = virtual_mass_step(s.inertia[i], forced.inertia, [0.0; 3], t_h, alpha);
            self.fluid_force[b] = vec3::add(other, f_h);
            load.drag_coefficient[i] = 0.0;
            load.explicit[i] = vec3::add(other, force);
            if !load.explicit_torque.is_empty() {
                load.explicit_torque[i] = torque;
            }
            self.previous[b] = Some(Previous {
                velocity: u,
                angular_velocity: w,
                dt,
            });
        }
    }
}

impl BodyCoupler {
    /// Saves what a body keeps from one step to the next into `cp`: its velocities after the
    /// previous fluid step with that step's length (the virtual-mass step's memory) and the
    /// fluid's force on it. The rest is rebuilt by every step.
    pub fn save(&self, cp: &mut crate::output::checkpoint::Checkpoint) {
        let mut previous = Vec::with_capacity(8 * self.previous.len());
        for p in &self.previous {
            match p {
                Some(p) => {
                    previous.push(1.0);
                    previous.extend(p.velocity);
                    previous.extend(p.angular_velocity);
                    previous.push(p.dt);
                }
                None => previous.extend([0.0; 8]),
            }
        }
        cp.put_f64("bodies.previous", &previous);
        cp.put_vec3("bodies.fluid_force", &self.fluid_force);
    }

    /// Restores what [`BodyCoupler::save`] wrote.
    pub fn restore(
        &mut self,
        cp: &crate::output::checkpoint::Checkpoint,
    ) -> Result<(), crate::output::OutputError> {
        let previous = cp.get_f64("bodies.previous")?;
        let force = cp.get_vec3("bodies.fluid_force")?;
        let n = self.previous.len();
        if previous.len() != 8 * n || force.len() != self.fluid_force.len() {
            return Err(crate::output::OutputError::BadCheckpoint {
                path: "checkpoint".into(),
                reason: format!(
                    "bodies.*: sections for another number of bodies than this scene's {n}"
                ),
            });
        }
        for (p, c) in self.previous.iter_mut().zip(previous.chunks_exact(8)) {
            *p = (c[0] != 0.0).then_some(Previous {
                velocity: [c[1], c[2], c[3]],
                angular_velocity: [c[4], c[5], c[6]],
                dt: c[7],
            });
        }
        self.fluid_force = force;
        Ok(())
    }
}
