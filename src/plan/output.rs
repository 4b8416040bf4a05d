//! The output schedule of the plan: how often the run samples (time series rows, VTK
//! frames) and writes checkpoints, in the engine's steps.

/// Output schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputPlan {
    /// DEM steps between samples (time series rows, VTK frames).
    pub sample_every: u64,
    pub vtk: bool,
    pub csv: bool,
    /// DEM steps between checkpoints (0: only at the end).
    pub checkpoint_every: u64,
}
