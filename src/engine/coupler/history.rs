//! What the virtual mass keeps of the previous coupling step, by particle id: each
//! particle's velocity and the virtual-mass force it was given (the model itself is
//! [`crate::coupling::virtual_mass`]).

use crate::coupling::virtual_mass::PreviousStep;
use crate::particles::{ParticleId, ParticleState};
use crate::vec3::Vec3;
use std::collections::HashMap;

/// Rows of the previous state's order; `index` maps an id to its row when the order changed.
#[derive(Debug, Default)]
pub(super) struct VirtualMassHistory {
    id: Vec<ParticleId>,
    velocity: Vec<Vec3>,
    force: Vec<Vec3>,
    /// This step's virtual-mass forces, by row of this step (becomes `force`).
    pub current_force: Vec<Vec3>,
    index: HashMap<ParticleId, usize>,
    /// Whether this step's particles are the previous ones in the same order.
    same_order: bool,
}

impl VirtualMassHistory {
    /// Prepares the look-ups for the particles `ids` of this step.
    pub fn prepare(&mut self, ids: &[ParticleId]) {
        self.current_force.resize(ids.len(), [0.0; 3]);
        self.same_order = self.id.as_slice() == ids;
        if !self.same_order {
            self.index.clear();
            self.index
                .extend(self.id.iter().enumerate().map(|(row, id)| (*id, row)));
        }
    }

    /// What the particle at row `i` of this step (id `id`) had at the previous step, if it
    /// was there.
    #[inline]
    pub fn previous(&self, i: usize, id: ParticleId) -> Option<PreviousStep> {
        let j = if self.same_order {
            Some(i)
        } else {
            self.index.get(&id).copied()
        }?;
        Some(PreviousStep {
            velocity: self.velocity[j],
            force: self.force[j],
        })
    }

    /// Keeps this step's particles and their virtual-mass forces for the next step.
    pub fn store(&mut self, s: &ParticleState) {
        self.id.clone_from(&s.id);
        self.velocity.clone_from(&s.velocity);
        std::mem::swap(&mut self.force, &mut self.current_force);
    }

    /// The kept ids, velocities and forces (for a checkpoint).
    pub fn parts(&self) -> (&[ParticleId], &[Vec3], &[Vec3]) {
        (&self.id, &self.velocity, &self.force)
    }

    /// Sets what [`VirtualMassHistory::parts`] gave (a restart).
    pub fn set_parts(&mut self, id: Vec<ParticleId>, velocity: Vec<Vec3>, force: Vec<Vec3>) {
        self.id = id;
        self.velocity = velocity;
        self.force = force;
        self.same_order = false;
    }

    /// Capacity of the kept velocities and forces.
    pub fn capacity(&self) -> usize {
        self.velocity.capacity() + self.force.capacity()
    }
}
