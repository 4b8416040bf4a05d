//! Output of a run: summary.json, time series CSV and SVG plots, particle and fluid VTK
//! files for ParaView, checkpoints, and the progress bar.

pub(crate) mod atomic;
pub mod checkpoint;
pub mod csv;
pub mod finite_or_null;
pub mod plot;
pub mod progress;
pub mod summary;
pub mod vtk;
mod xml;

/// Errors of the output layer: a file that cannot be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{}: {reason}", path.display())]
    Io {
        path: std::path::PathBuf,
        reason: String,
    },
    #[error("{}: not a valid checkpoint: {reason}", path.display())]
    BadCheckpoint {
        path: std::path::PathBuf,
        reason: String,
    },
}
