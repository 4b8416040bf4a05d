//! The engine: the time loop of one run. It builds the sides the plan names ([`sides`]),
//! runs the one loop every scene goes through ([`run_loop`]: with a fluid, one coupling step
//! per CFD step, the particles advanced by the plan's DEM steps before the next; without one,
//! the particles in chunks between samples), feeds the metric observers, writes the time
//! series, VTK frames and checkpoints ([`records`]), measures on the fluid
//! ([`fluid_metrics`]) and returns the [`Summary`] ([`report`]). It knows the side traits,
//! never a concrete solver's internals beyond construction.

pub mod bed_stats;
pub mod body_coupling;
pub mod calibrate;
mod coupler;
pub mod failure;
pub mod fluid_metrics;
pub mod interrupt;
mod records;
mod report;
pub mod restart;
mod run_loop;
mod sides;

pub use coupler::{Coupler, CouplingLosses, COUPLING_STAGES};
pub use fluid_metrics::{flow_area, pressure_drop};

use crate::backends::liggghts::LibraryError;
use crate::fluid::FluidError;
use crate::output::summary::Summary;
use crate::output::OutputError;
use crate::particles::DemError;
use crate::plan::Plan;
use crate::stability::Failure;
use std::path::{Path, PathBuf};

/// How a run is carried out (not physics: that is the plan's).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// No progress bar.
    pub quiet: bool,
    /// Continue from this checkpoint.
    pub restart: Option<PathBuf>,
    /// Stop (with a checkpoint) once this many DEM steps are done, before the scene's end.
    pub stop_after_steps: Option<u64>,
    /// Which particle side runs the scene.
    pub particles: ParticleBackend,
    /// Which fluid side runs the scene (scenes with a fluid).
    pub fluid: FluidBackend,
}

/// The fluid side of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum FluidBackend {
    /// The native volume-averaged solver.
    #[default]
    Native,
    /// Our OpenFOAM solver fluidizeFoam (adapters/openfoam), its case in `OUT/openfoam/`.
    OpenFoam,
}

impl FluidBackend {
    /// The name of `--fluid` and of summary.json's `backends.fluid`.
    pub fn name(self) -> &'static str {
        match self {
            FluidBackend::Native => "native",
            FluidBackend::OpenFoam => "openfoam",
        }
    }
}

/// A fluid side by its [`FluidBackend::name`] (`native`, `openfoam`); the error names the
/// word and every valid name.
impl std::str::FromStr for FluidBackend {
    type Err = String;

    fn from_str(word: &str) -> Result<Self, String> {
        let sides = [FluidBackend::Native, FluidBackend::OpenFoam];
        sides.into_iter().find(|s| s.name() == word).ok_or_else(|| {
            format!(
                "`{word}`: valid fluid sides are {}",
                sides.map(FluidBackend::name).join(", ")
            )
        })
    }
}

/// The particle side of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ParticleBackend {
    /// The native DEM.
    #[default]
    Native,
    /// LIGGGHTS 3.8 in-process (`--particles liggghts`): its deck is written from the
    /// plan into `OUT/liggghts/`.
    Liggghts,
    /// The stock LIGGGHTS 3.8 binary as a child process, through files
    /// (`--particles liggghts-files`): deck and exchange files in `OUT/liggghts-files/`.
    LiggghtsFiles,
}

impl ParticleBackend {
    /// Every particle side.
    pub const ALL: [ParticleBackend; 3] = [
        ParticleBackend::Native,
        ParticleBackend::Liggghts,
        ParticleBackend::LiggghtsFiles,
    ];

    /// The name of `--particles` and of summary.json's `backends.particles`.
    pub fn name(self) -> &'static str {
        match self {
            ParticleBackend::Native => "native",
            ParticleBackend::Liggghts => "liggghts",
            ParticleBackend::LiggghtsFiles => "liggghts-files",
        }
    }
}

/// A particle side by its [`ParticleBackend::name`]; the error names the word and every
/// valid name.
impl std::str::FromStr for ParticleBackend {
    type Err = String;

    fn from_str(word: &str) -> Result<Self, String> {
        let sides = ParticleBackend::ALL;
        sides.into_iter().find(|s| s.name() == word).ok_or_else(|| {
            format!(
                "`{word}`: valid particle sides are {}",
                sides.map(ParticleBackend::name).join(", ")
            )
        })
    }
}

/// Why a run failed. Exit code 1.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{source} ({})", kept(out_dir))]
    Dem {
        #[source]
        source: DemError,
        out_dir: PathBuf,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("restart from {}: {reason}", path.display())]
    Restart { path: PathBuf, reason: String },
    #[error("{source} ({})", kept(out_dir))]
    Liggghts {
        #[source]
        source: Box<LibraryError>,
        out_dir: PathBuf,
    },
    /// An option the chosen side cannot honour. Exit code 2.
    #[error("{0}")]
    Unsupported(String),
    /// The engine's own checks between steps found the run diverging. Exit code 1.
    #[error("{} ({})", failure.message, kept(out_dir))]
    Unstable {
        failure: Box<Failure>,
        out_dir: PathBuf,
    },
    #[error("{source} ({})", kept(out_dir))]
    Fluid {
        #[source]
        source: Box<FluidError>,
        out_dir: PathBuf,
    },
}

/// What a failed run's directory holds, as its message says it: the files kept, or that
/// nothing was written (a run that fails at its first step).
fn kept(out_dir: &Path) -> String {
    let mut names: Vec<String> = std::fs::read_dir(out_dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    if names.is_empty() {
        format!("nothing was written to {}", out_dir.display())
    } else {
        format!(
            "output so far kept in {}: {}",
            out_dir.display(),
            names.join(", ")
        )
    }
}

/// File names in the output directory.
pub const SUMMARY_FILE: &str = "summary.json";
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
pub const TIME_SERIES_FILE: &str = "timeseries.csv";
pub const TIME_SERIES_PLOT: &str = "timeseries.svg";
pub const PVD_FILE: &str = "particles.pvd";
pub const FLUID_PVD_FILE: &str = "fluid.pvd";

/// Columns of `timeseries.csv` for scenes without a fluid.
pub const TIME_SERIES_COLUMNS: [&str; 8] = [
    "time",
    "kinetic_energy",
    "max_speed",
    "mean_height",
    "contacts",
    "particles",
    "z0",
    "vz0",
];

/// Columns of `timeseries.csv` for scenes with a fluid.
pub const COUPLED_COLUMNS: [&str; 9] = [
    "time",
    "kinetic_energy",
    "mean_height",
    "z0",
    "vz0",
    "pressure_drop",
    "max_fluid_speed",
    "pressure_iterations",
    "continuity_error",
];

/// Runs a planned scene with the sides `opts` names and writes its output into
/// `opts.out_dir`.
pub fn run(plan: &Plan, opts: &RunOptions) -> Result<Summary, RunError> {
    run_loop::run(plan, opts)
}

/// An I/O error on `path` as the engine's.
fn io(path: &std::path::Path, e: std::io::Error) -> RunError {
    RunError::Output(OutputError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}
