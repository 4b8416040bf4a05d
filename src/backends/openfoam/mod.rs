//! OpenFOAM as the fluid side: the case writer ([`case`]), the shared-memory exchange with
//! our solver `fluidizeFoam` ([`shm`]), and [`OpenFoamFluid`], the [`crate::fluid::FluidSide`]
//! that runs the solver as a child process ([`fluid`]); an existing case with its own mesh as
//! the fluid ([`mesh_fluid`]). The solver and the layout document
//! live in adapters/openfoam (built by adapters/openfoam/build.sh).

pub mod bench;
pub mod case;
pub mod fluid;
pub mod mesh_fluid;
pub mod restart;
pub mod shm;

pub use fluid::{OpenFoamFluid, OpenFoamOptions};

use std::path::{Path, PathBuf};

/// How to build the adapter, for messages.
pub const BUILD_HINT: &str = "build it with `bash adapters/openfoam/build.sh` (installs Debian's openfoam when missing, as root), or point FLUIDIZE_OPENFOAM_BIN at the folder holding fluidizeFoam";

/// Errors of the OpenFOAM back end.
#[derive(Debug, thiserror::Error)]
pub enum OpenFoamError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("OpenFOAM fluid side: {0}")]
    Unsupported(String),
    #[error("OpenFOAM fluid side: {what} not found ({looked}); {hint}")]
    NotFound {
        what: String,
        looked: String,
        hint: &'static str,
    },
    #[error("OpenFOAM: `{command}` in {dir} failed ({status}); log {log}:\n{tail}")]
    Command {
        command: String,
        dir: PathBuf,
        status: String,
        log: PathBuf,
        tail: String,
    },
    #[error("exchange segment: layout version mismatch: fluidize speaks version {ours}, the solver version {theirs}; rebuild the adapter (bash adapters/openfoam/build.sh)")]
    LayoutVersion { ours: u32, theirs: u32 },
    #[error("exchange segment {path}: {reason}")]
    Segment { path: PathBuf, reason: String },
    #[error("OpenFOAM solver (pid {pid}) {what} at t = {time:.6e} s; solver log {log}, last lines:\n{tail}")]
    SolverFailed {
        pid: u32,
        what: String,
        time: f64,
        log: PathBuf,
        tail: String,
    },
    #[error("OpenFOAM mesh does not match the scene's grid: {0}")]
    MeshMismatch(String),
}

impl OpenFoamError {
    pub fn io(path: &Path, source: std::io::Error) -> OpenFoamError {
        OpenFoamError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The last `lines` lines of a text file (empty when it cannot be read).
pub fn log_tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}
