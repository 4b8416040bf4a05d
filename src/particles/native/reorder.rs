//! The spatial reordering of the native DEM's particles (memory locality of the pair loop):
//! every [`REORDER_EVERY`] neighbour builds the rows are put in cell order; ids, histories,
//! clump members and the fluid load follow their particles.

use crate::particles::native::cell_grid::spatial_order;
use crate::particles::native::dem::NativeDem;
use crate::particles::native::neighbour_build::large_radius_threshold;

/// Every how many neighbour builds the particles are put back in spatial order.
pub const REORDER_EVERY: u64 = 10;

impl NativeDem {
    /// Reorders before every [`REORDER_EVERY`]-th neighbour build (the first included).
    pub(super) fn reorder_if_due(&mut self) {
        if self.list.builds % REORDER_EVERY == 0 {
            self.reorder();
        }
    }

    /// Puts the particles in spatial order (memory locality of the pair loop). Ids stay with
    /// their particles; histories follow them.
    pub(super) fn reorder(&mut self) {
        let n = self.state.len();
        if n < 2 {
            return;
        }
        // Cells sized by the small particles: large bodies would make them coarse.
        let threshold = large_radius_threshold(&self.state.radius);
        let r_max = self
            .state
            .radius
            .iter()
            .cloned()
            .filter(|r| *r <= threshold)
            .fold(0.0, f64::max);
        let order = spatial_order(
            &self.state.position,
            2.0 * r_max + self.cfg.skin,
            &self.cfg.periodicity,
        );
        if order.iter().enumerate().all(|(k, o)| *o as usize == k) {
            return;
        }
        let mut new_index = vec![0u32; n];
        for (new, old) in order.iter().enumerate() {
            new_index[*old as usize] = new as u32;
        }
        if self.list.offsets.len() == n + 1 {
            self.list.renumber(&new_index);
        }
        self.wall_list.renumber(&new_index);
        if let Some(c) = &mut self.clumps {
            c.renumber(&new_index);
        }
        let s = &mut self.state;
        s.id = permute(&s.id, &order);
        s.position = permute(&s.position, &order);
        s.velocity = permute(&s.velocity, &order);
        s.angular_velocity = permute(&s.angular_velocity, &order);
        s.radius = permute(&s.radius, &order);
        s.mass = permute(&s.mass, &order);
        s.inertia = permute(&s.inertia, &order);
        s.material = permute(&s.material, &order);
        self.force = permute(&self.force, &order);
        if !self.torque.is_empty() {
            self.torque = permute(&self.torque, &order);
        }
        self.inv_mass = permute(&self.inv_mass, &order);
        self.inv_inertia = permute(&self.inv_inertia, &order);
        self.refresh_contact_mass();
        // The fluid load of the current coupling interval is per row too: it must follow
        // its particles (else a bed particle gets a large body's drag and pressure force).
        if let Some(f) = &mut self.fluid {
            f.explicit = permute(&f.explicit, &order);
            f.drag_coefficient = permute(&f.drag_coefficient, &order);
            f.fluid_velocity = permute(&f.fluid_velocity, &order);
            if !f.explicit_torque.is_empty() {
                f.explicit_torque = permute(&f.explicit_torque, &order);
            }
        }
        self.tracked = self
            .state
            .id
            .iter()
            .position(|i| i.0 == 0)
            .unwrap_or(usize::MAX);
    }
}

/// `new[k] = old[order[k]]`.
pub fn permute<T: Copy>(v: &[T], order: &[u32]) -> Vec<T> {
    order.iter().map(|&o| v[o as usize]).collect()
}
