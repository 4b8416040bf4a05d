//! The stages of a native DEM step, by name, and the clock that times them and counts their
//! calls (summary.json's `timing_s` and `stage_calls`).

use std::time::Instant;

/// The stages of a step, by name, for timing and call counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Integrate,
    Rotation,
    OpenFaces,
    Neighbours,
    Contacts,
    Walls,
    FluidForces,
}

pub const STAGES: [(Stage, &str); 7] = [
    (Stage::Integrate, "integrate"),
    (Stage::Rotation, "rotation"),
    (Stage::OpenFaces, "open_faces"),
    (Stage::Neighbours, "neighbours"),
    (Stage::Contacts, "contacts"),
    (Stage::Walls, "walls"),
    (Stage::FluidForces, "fluid_forces"),
];

#[derive(Debug, Clone, Default)]
pub struct StageClock {
    pub seconds: [f64; 7],
    pub calls: [u64; 7],
}

impl StageClock {
    #[inline(always)]
    pub(super) fn record(&mut self, stage: Stage, since: Instant) -> Instant {
        let now = Instant::now();
        let k = stage as usize;
        self.seconds[k] += (now - since).as_secs_f64();
        self.calls[k] += 1;
        now
    }
}
