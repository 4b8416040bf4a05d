//! LIGGGHTS 3.8: writing a deck (input script and data file) from a scene and its initial
//! particles ([`deck`]), and running the stock `liggghts` binary on it and reading its
//! timing back from the log ([`run`]); [`bench_row`] does both for `fluidize bench`;
//! LIGGGHTS in-process as the particle side ([`library`]); the stock binary as the
//! particle side through files ([`files`]).

mod bench_glue;
pub mod deck;
pub mod diagnostics;
pub mod exchange_bench;
pub mod export;
mod ffi;
pub mod files;
pub mod library;
pub mod restart;
pub mod run;

use std::path::PathBuf;

pub use bench_glue::bench_row;
pub use deck::{write_deck, DeckFiles, DATA_FILE, INPUT_FILE};
pub use exchange_bench::{exchange_rows, ExchangeRow};
pub use export::{check_coupled_run, export_deck};
pub use files::LiggghtsFiles;
pub use library::{LibraryError, LiggghtsLibrary};
pub use run::{
    find_liggghts, parse_log, run_liggghts, LiggghtsRun, StageTime, LOG_FILE, STDOUT_FILE,
};

/// How to install LIGGGHTS, as the not-installed error says it.
pub const INSTALL_HINT: &str = "install it with `sudo bash scripts/install-external.sh` (Debian's packages) or `sudo apt-get install -y liggghts libliggghts-dev`";

/// Everything that can go wrong in the LIGGGHTS backend. Exit code 1 (a backend failure),
/// except [`LiggghtsError::Unsupported`], which is a scene LIGGGHTS cannot express.
#[derive(Debug, thiserror::Error)]
pub enum LiggghtsError {
    /// No `liggghts` executable on PATH.
    #[error(
        "LIGGGHTS is not installed: no `liggghts` executable in PATH ({searched}); {INSTALL_HINT}"
    )]
    NotInstalled { searched: String },

    /// The scene asks for something the deck cannot express in LIGGGHTS 3.8.
    #[error("the LIGGGHTS backend cannot express {what}: {why}")]
    Unsupported { what: String, why: String },

    /// A material name the scene refers to that is not in `[materials]`.
    #[error("key `{key}`: unknown material `{name}`; materials: {known}")]
    UnknownMaterial {
        key: String,
        name: String,
        known: String,
    },

    /// An initial particle whose material index is not a material of the scene.
    #[error("particle {index} has material index {material}, but the scene has {count} materials")]
    BadParticleMaterial {
        index: usize,
        material: u16,
        count: usize,
    },

    /// Reading or writing a file of the deck or the run.
    #[error("{action} {}: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },

    /// The `liggghts` process could not be started.
    #[error("cannot start `{command}` in {}: {source}", workdir.display())]
    Spawn {
        command: String,
        workdir: PathBuf,
        source: std::io::Error,
    },

    /// LIGGGHTS refused the deck or failed while running it.
    #[error("{0}")]
    Rejected(Box<RunFailure>),

    /// The log of a finished run lacks what we read from it.
    #[error("cannot read the timing from the LIGGGHTS log {}: {message}", log.display())]
    LogFormat { log: PathBuf, message: String },
}

impl LiggghtsError {
    /// Whether LIGGGHTS is simply not installed (a benchmark may then go on without it).
    pub fn is_not_installed(&self) -> bool {
        matches!(self, LiggghtsError::NotInstalled { .. })
    }
}

/// What a failed LIGGGHTS run left behind: the command, where it ran, how it ended,
/// LIGGGHTS's own error line and the end of its log.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFailure {
    pub command: String,
    pub workdir: PathBuf,
    /// The exit status as the OS reports it (`exit status: 1`).
    pub status: String,
    /// LIGGGHTS's own `ERROR...` line, if it wrote one.
    pub error_line: Option<String>,
    /// The log the tail is from (the screen output when no log was written).
    pub log: PathBuf,
    pub log_tail: String,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "LIGGGHTS failed ({}) running `{}` in {}: {}\n--- last lines of {} ---\n{}",
            self.status,
            self.command,
            self.workdir.display(),
            self.error_line
                .as_deref()
                .unwrap_or("no ERROR line in its log"),
            self.log.display(),
            self.log_tail
        )
    }
}
