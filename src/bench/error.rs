//! Why a benchmark could not be made: bad input (exit code 2) or a run, LIGGGHTS, OpenFOAM
//! or the report file that failed (exit code 1).

use crate::backends::liggghts::LiggghtsError;
use crate::backends::openfoam::OpenFoamError;
use crate::case::CaseError;
use crate::engine::RunError;
use std::path::{Path, PathBuf};

/// Why a benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// `--liggghts` is not auto, yes or no. Exit code 2.
    #[error("--liggghts `{0}`: valid values are auto, yes, no")]
    LiggghtsChoice(String),
    /// The scene or its plan. Exit code 2.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// A timed run failed.
    #[error(transparent)]
    Run(Box<RunError>),
    /// The LIGGGHTS row (its text only, as LIGGGHTS's own error says what went wrong).
    #[error("LIGGGHTS: {0}")]
    Liggghts(LiggghtsError),
    /// The exchange rows with LIGGGHTS.
    #[error("LIGGGHTS exchange: {0}")]
    Exchange(#[source] LiggghtsError),
    /// The fluid benchmark needs a scene with a `[fluid]`.
    #[error("{}: the scene has no [fluid]", case.display())]
    NoFluid { case: PathBuf },
    /// The fluid benchmark compares on the scene's grid; this fluid has its own mesh.
    #[error(
        "{}: fluid.openfoam_case = {}: the fluid benchmark compares the native fluid with OpenFOAM on the scene's grid, and this scene's fluid is an OpenFOAM case with its own mesh; time it with `fluidize run {} --fluid openfoam` (summary.json timing_s)",
        case.display(),
        openfoam_case.display(),
        case.display()
    )]
    OwnMesh {
        case: PathBuf,
        openfoam_case: PathBuf,
    },
    /// The particle sweep cannot scale this scene (or its step count). Exit code 2.
    #[error("{}: --particles-sweep: {reason}", case.display())]
    Sweep { case: PathBuf, reason: String },
    /// The handshake through shmEcho.
    #[error(transparent)]
    OpenFoam(#[from] OpenFoamError),
    /// Writing the report.
    #[error("{}: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
}

impl From<RunError> for BenchError {
    fn from(e: RunError) -> Self {
        BenchError::Run(Box::new(e))
    }
}

impl BenchError {
    /// The error of writing `path` (or its folder), for `map_err`.
    pub fn write(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError {
        let path = path.to_path_buf();
        move |e| BenchError::Write {
            path,
            reason: e.to_string(),
        }
    }

    /// 2 for bad input, 1 for anything that failed while benchmarking.
    pub fn exit_code(&self) -> i32 {
        match self {
            BenchError::LiggghtsChoice(_)
            | BenchError::Case(_)
            | BenchError::NoFluid { .. }
            | BenchError::OwnMesh { .. }
            | BenchError::Sweep { .. } => 2,
            _ => 1,
        }
    }
}
