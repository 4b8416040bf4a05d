//! The command line's error: what the subcommand was doing, the error of the layer below,
//! and the exit code (2 bad usage or input, 1 a run that failed). `main` prints it once.

use crate::backends::liggghts::LiggghtsError;
use crate::backends::openfoam::OpenFoamError;
use crate::bench::BenchError;
use crate::case::{chain, CaseError};
use crate::compare::CompareError;
use crate::engine::RunError;
use crate::output::OutputError;
use crate::study::StudyError;
use std::path::{Path, PathBuf};

/// Why a subcommand failed; its text is the line after `error: `.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scene or its plan. Exit code 2.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// `--particles` or `--fluid` names no side. Exit code 2.
    #[error("{flag} {message}")]
    Side { flag: &'static str, message: String },
    /// An output directory that cannot be created or written. Exit code 2.
    #[error("{flag} {}: {reason}", path.display())]
    OutDir {
        flag: &'static str,
        path: PathBuf,
        reason: String,
    },
    /// An external fluid side asked for a scene without a fluid. Exit code 2.
    #[error(
        "--fluid {side}: {} has no [fluid] section, so there is no fluid to run",
        case.display()
    )]
    NoFluidToRun { side: &'static str, case: PathBuf },
    /// The run failed. Exit code 1; 2 for a checkpoint that cannot be restarted from or an
    /// option the chosen side cannot honour.
    #[error("running {}: {}", case.display(), chain(source))]
    Run {
        case: PathBuf,
        source: Box<RunError>,
    },
    /// A signal stopped the run at a step boundary; what it wrote is kept. Exit code 130.
    #[error(
        "running {}: interrupted by a signal at t = {time:e} s; {} (status \"interrupted\"){}",
        case.display(),
        out.join(crate::engine::SUMMARY_FILE).display(),
        if *checkpoint { format!(" and {} written: continue with --restart", out.join(crate::engine::CHECKPOINT_FILE).display()) } else { " written (no checkpoint: this run's sides write none)".to_string() }
    )]
    Interrupted {
        case: PathBuf,
        out: PathBuf,
        time: f64,
        checkpoint: bool,
    },
    /// `fluidize bench`. Exit code of the benchmark's error.
    #[error("bench {}: {}", case.display(), chain(source))]
    Bench {
        case: PathBuf,
        source: Box<BenchError>,
    },
    /// `fluidize bench --fluid-case`. Exit code 1.
    #[error("bench --fluid-case {}: {}", case.display(), chain(source))]
    FluidBench {
        case: PathBuf,
        source: Box<BenchError>,
    },
    /// `fluidize study`. Exit code of the study's error.
    #[error("{}", study_message(case, source))]
    Study {
        case: PathBuf,
        source: Box<StudyError>,
    },
    /// `fluidize compare` with sides that are not two. Exit code 2.
    #[error("compare {}: {message}", case.display())]
    CompareUsage { case: PathBuf, message: String },
    /// `fluidize compare`: a run or the report.
    #[error("{}", compare_message(case, source))]
    Compare {
        case: PathBuf,
        source: Box<CompareError>,
    },
    /// `fluidize export liggghts`. Exit code 2 for a scene LIGGGHTS cannot express, else 1.
    #[error("export liggghts {}: {}", case.display(), chain(source))]
    ExportLiggghts {
        case: PathBuf,
        source: Box<LiggghtsError>,
    },
    /// `fluidize export openfoam` of a scene without a fluid. Exit code 2.
    #[error(
        "export openfoam {}: the scene has no [fluid] section: nothing for OpenFOAM to solve",
        case.display()
    )]
    ExportNoFluid { case: PathBuf },
    /// `fluidize export openfoam` of a scene whose fluid is an OpenFOAM case already. Exit
    /// code 2.
    #[error(
        "export openfoam {}: the scene's fluid is already an OpenFOAM case with its own mesh (fluid.openfoam_case = {}); `fluidize run {} --fluid openfoam` prepares it in OUT/openfoam",
        case.display(),
        openfoam_case.display(),
        case.display()
    )]
    ExportOwnMesh {
        case: PathBuf,
        openfoam_case: PathBuf,
    },
    /// `fluidize export openfoam`. Exit code 2 for what the OpenFOAM side cannot run, else 1.
    #[error("export openfoam {}: {source}", case.display())]
    ExportOpenFoam {
        case: PathBuf,
        source: Box<OpenFoamError>,
    },
}

impl CliError {
    /// The process's exit code: 2 bad usage or input, 1 a run that failed.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Case(_)
            | CliError::Side { .. }
            | CliError::OutDir { .. }
            | CliError::NoFluidToRun { .. }
            | CliError::CompareUsage { .. }
            | CliError::ExportNoFluid { .. }
            | CliError::ExportOwnMesh { .. } => 2,
            CliError::Run { source, .. } => run_exit_code(source),
            CliError::Compare { source, .. } => match source.as_ref() {
                CompareError::Run { source, .. } => run_exit_code(source),
                CompareError::Write { .. } => 1,
            },
            CliError::FluidBench { source, .. } => source.exit_code(),
            CliError::Interrupted { .. } => crate::engine::interrupt::SECOND_SIGNAL_EXIT,
            CliError::Bench { source, .. } => source.exit_code(),
            CliError::Study { source, .. } => source.exit_code(),
            CliError::ExportLiggghts { source, .. } => match source.as_ref() {
                LiggghtsError::Unsupported { .. } | LiggghtsError::UnknownMaterial { .. } => 2,
                _ => 1,
            },
            CliError::ExportOpenFoam { source, .. } => match source.as_ref() {
                OpenFoamError::Unsupported(_) => 2,
                _ => 1,
            },
        }
    }
}

/// 2 for a checkpoint given with --restart that cannot be used and for an option the side
/// cannot honour (bad input), 1 for a run that failed.
fn run_exit_code(e: &RunError) -> i32 {
    match e {
        RunError::Restart { .. }
        | RunError::Unsupported(_)
        | RunError::Output(OutputError::BadCheckpoint { .. }) => 2,
        _ => 1,
    }
}

/// The study's error after `study CASE: `, or after `study: ` when it names the case file
/// itself (the scene's errors do).
fn study_message(case: &Path, e: &StudyError) -> String {
    let message = chain(e);
    let case = case.display().to_string();
    if message.contains(&case) {
        format!("study: {message}")
    } else {
        format!("study {case}: {message}")
    }
}

/// A failed run after `compare CASE: `; the report that could not be written after
/// `compare: `.
fn compare_message(case: &Path, e: &CompareError) -> String {
    match e {
        CompareError::Run { .. } => format!("compare {}: {}", case.display(), chain(e)),
        CompareError::Write { .. } => format!("compare: {e}"),
    }
}
