//! The command line: `run`, `check`, `bench`, `study`, `models`, `export` and `compare`.
//! Parses the arguments (clap), runs the subcommand, and prints its error once, here, to
//! stderr. Exit codes: 0 success, 1 a run that failed, 2 bad usage or input.

pub mod bench;
pub mod check;
pub mod compare;
pub mod error;
pub mod export;
pub mod models;
pub mod out_dir;
pub mod run;
pub mod study;

pub use error::CliError;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "fluidize",
    version,
    about = "CFD-DEM coupling engine: native DEM, scenes, plans and benchmarks"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene and write DIR/summary.json (default DIR: out/<scene name>).
    Run(run::RunArgs),
    /// Validate a scene and print its plan: effects, time step limits, chosen step, warnings.
    Check(check::CheckArgs),
    /// Benchmarks: DEM throughput native (1 and 2 threads) beside LIGGGHTS, the cost of one
    /// LIGGGHTS exchange in-process and through files, and (--fluid-case) native against
    /// OpenFOAM per fluid step.
    Bench(bench::BenchArgs),
    /// Accuracy against time: run the scene once per setting (the Cartesian product of the
    /// --vary lists, quiet, each into DIR/run_NNN), take each run's relative error in one
    /// metric against a reference and its wall time; write DIR/study.csv and DIR/study.svg
    /// (error against wall time, log-log, Pareto front ringed). Without --vary, the case's
    /// [study] section says what to vary, the metric, the reference and the target.
    Study(study::StudyArgs),
    /// List the valid names of every model family and metric.
    Models,
    /// Write the external code's case or deck for a scene.
    Export {
        #[command(subcommand)]
        target: export::ExportTarget,
    },
    /// Run a scene on two pairs of sides and compare every metric (DIR/compare.json).
    Compare(compare::CompareArgs),
}

/// Runs the command line; returns the exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let outcome = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Check(args) => check::check(args),
        Command::Bench(args) => bench::bench(args),
        Command::Study(args) => study::study(args),
        Command::Models => {
            models::print_models();
            Ok(())
        }
        Command::Export { target } => export::export(target),
        Command::Compare(args) => compare::compare(args),
    };
    match outcome {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}
