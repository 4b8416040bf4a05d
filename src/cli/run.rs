//! `fluidize run CASE`: one run of a scene on the chosen sides, its summary on stderr.

use crate::case;
use crate::cli::error::CliError;
use crate::engine::{self, FluidBackend, ParticleBackend, RunOptions};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The scene file (TOML).
    case: PathBuf,
    /// Override a key: dotted TOML path and TOML value, e.g. --set dem.time_step=1e-6.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Continue a run from its checkpoint (DIR/checkpoint.bin of an earlier run).
    #[arg(long, value_name = "CHECKPOINT")]
    restart: Option<PathBuf>,
    /// Stop after this many DEM steps (writing a checkpoint), e.g. to restart later; with a
    /// fluid, at the first CFD step boundary at or after them.
    #[arg(long, value_name = "STEPS", allow_negative_numbers = true)]
    stop_after: Option<u64>,
    /// Particle side: `native`, `liggghts` (LIGGGHTS 3.8 in-process) or `liggghts-files`
    /// (the stock liggghts binary, coupled through files).
    #[arg(long, default_value = "native")]
    particles: String,
    /// Fluid side (scenes with a [fluid]): `native` or `openfoam` (our solver in
    /// adapters/openfoam, built by adapters/openfoam/build.sh).
    #[arg(long, default_value = "native")]
    fluid: String,
}

/// Runs the scene; unless `--quiet`, prints the steps, times and metrics to stderr.
pub fn run(args: RunArgs) -> Result<(), CliError> {
    let fluid: FluidBackend = args.fluid.parse().map_err(|message| CliError::Side {
        flag: "--fluid",
        message,
    })?;
    let (_, plan) = case::load(&args.case, &args.set)?;
    if fluid != FluidBackend::Native && plan.fluid.is_none() {
        return Err(CliError::NoFluidToRun {
            side: fluid.name(),
            case: args.case,
        });
    }
    let particles = args
        .particles
        .parse::<ParticleBackend>()
        .map_err(|message| CliError::Side {
            flag: "--particles",
            message,
        })?;
    let out_dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&plan.name));
    crate::cli::out_dir::prepare("--out", &out_dir)?;
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        quiet: args.quiet,
        restart: args.restart,
        stop_after_steps: args.stop_after,
        particles,
        fluid,
    };
    // Without the handlers a signal ends the process at once, as before.
    let _ = engine::interrupt::install();
    let summary = engine::run(&plan, &opts).map_err(|source| CliError::Run {
        case: args.case.clone(),
        source: Box::new(source),
    })?;
    if summary.status == "interrupted" {
        return Err(CliError::Interrupted {
            case: args.case,
            checkpoint: out_dir.join(engine::CHECKPOINT_FILE).exists(),
            out: out_dir,
            time: summary.sim_time_s,
        });
    }
    if !args.quiet {
        eprintln!(
            "{}: {} DEM steps, {:.3} s simulated in {:.2} s wall; {}",
            plan.name,
            summary.steps.particles,
            summary.sim_time_s,
            summary.wall_time_s,
            out_dir.join(engine::SUMMARY_FILE).display()
        );
        for (k, v) in &summary.metrics {
            eprintln!("  {k} = {v:.6e}");
        }
    }
    Ok(())
}
