//! Per-step contact statistics of a kernel pass (pair or wall contacts): active contacts,
//! those of the followed particle, elastic energy, the worst overlap with its pair, and the
//! walls' total force; merged across threads and passes.

use crate::vec3::{self, Vec3};

/// Per-step contact statistics of a kernel pass.
#[derive(Debug, Clone, Copy, Default)]
pub struct PassStats {
    pub active: usize,
    pub first: usize,
    pub elastic: f64,
    pub worst_overlap: f64,
    pub worst_pair: (u32, u32),
    /// Sum of the wall contact forces on the particles, N (wall pass only).
    pub wall_force: Vec3,
}

impl PassStats {
    pub fn merge(&mut self, o: &PassStats) {
        vec3::add_assign(&mut self.wall_force, o.wall_force);
        self.active += o.active;
        self.first += o.first;
        self.elastic += o.elastic;
        if o.worst_overlap > self.worst_overlap {
            self.worst_overlap = o.worst_overlap;
            self.worst_pair = o.worst_pair;
        }
    }
}
