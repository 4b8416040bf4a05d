//! The command line: `run`, `check`, `bench`, `compare`, `export` and `models`. Parses arguments (clap), adds
//! context to errors and prints the chain once to stderr. Exit codes: 0 success, 1 a run
//! that failed, 2 bad usage or input.

use crate::engine::{self, ParticleBackend, RunOptions};
use crate::plan::{Plan, PlanError};
use crate::scene::{self, ContactModel, FaceKind, MetricName, Placement, RollingModel, SceneError};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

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
    Run {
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
        /// Stop after this many DEM steps (writing a checkpoint), e.g. to restart later.
        #[arg(long, value_name = "STEPS")]
        stop_after: Option<u64>,
        /// Particle side: `native`, `liggghts` (LIGGGHTS 3.8 in-process) or `liggghts-files`
        /// (the stock liggghts binary, coupled through files).
        #[arg(long, default_value = "native")]
        particles: String,
        /// Fluid side (scenes with a [fluid]): `native` or `openfoam` (our solver in
        /// adapters/openfoam, built by adapters/openfoam/build.sh).
        #[arg(long, default_value = "native")]
        fluid: String,
    },
    /// Validate a scene and print its plan: effects, time step limits, chosen step, warnings.
    Check {
        case: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Benchmarks: DEM throughput native (1 and 2 threads) beside LIGGGHTS, the cost of one
    /// LIGGGHTS exchange in-process and through files, and (--fluid-case) native against
    /// OpenFOAM per fluid step.
    Bench {
        /// The benchmark scene.
        #[arg(default_value = "cases/bench_pour.toml")]
        case: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Thread counts of the native runs.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Whether to run LIGGGHTS: auto (when installed), yes (fail without it), no.
        #[arg(long, default_value = "auto")]
        liggghts: String,
        /// Output directory (default out/bench).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also benchmark the fluid sides on this coupled scene: native against OpenFOAM,
        /// time per fluid step, and the exchange overhead per coupling step.
        #[arg(long)]
        fluid_case: Option<PathBuf>,
        /// Overrides for the fluid scene (as --set).
        #[arg(long = "fluid-set", value_name = "KEY=VALUE")]
        fluid_set: Vec<String>,
        /// Skip the DEM benchmark (with --fluid-case: the fluid sides only).
        #[arg(long)]
        no_dem: bool,
    },
    /// Accuracy against time: run the scene once per setting (the Cartesian product of the
    /// --vary lists, quiet, each into DIR/run_NNN), take each run's relative error in one
    /// metric against a reference and its wall time; write DIR/study.csv and DIR/study.svg
    /// (error against wall time, log-log, Pareto front ringed). Without --vary, the case's
    /// [study] section says what to vary, the metric, the reference and the target.
    Study {
        /// The scene file.
        case: PathBuf,
        /// KEY=V1,V2,...: a dotted scene key and its TOML values, coarse to fine (commas
        /// inside [], {} and strings do not split: --vary fluid.cells=[5,5,15],[5,5,30]).
        /// Repeat for a Cartesian product; replaces the case's [study] vary.
        #[arg(long, value_name = "KEY=V1,V2,...")]
        vary: Vec<String>,
        /// analytic (the case's [study] reference or reference_formula), finest (the run
        /// with the finest setting, by convention the last value of every --vary list), or
        /// FILE, the summary.json of another run. Default: analytic when the case declares
        /// one for the metric, else finest.
        #[arg(long, value_name = "analytic|finest|FILE")]
        reference: Option<String>,
        /// The metric whose error is studied (one the case reports). Default: the case's
        /// [study] metric, or its reference's.
        #[arg(long, value_name = "NAME")]
        metric: Option<String>,
        /// Name the cheapest setting whose relative error is at most X.
        #[arg(long, value_name = "X", allow_negative_numbers = true)]
        target_error: Option<f64>,
        /// Output directory (default out/study/<scene name>).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Override a key in every run, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List the valid names of every model family and metric.
    Models,
    /// Write the external code's case or deck for a scene.
    Export {
        #[command(subcommand)]
        target: ExportTarget,
    },
    /// Run a scene on two pairs of sides and compare every metric (DIR/compare.json).
    Compare {
        case: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The two particle sides, e.g. native,liggghts.
        #[arg(long, value_delimiter = ',', default_value = "native,native")]
        particles: Vec<String>,
        /// The two fluid sides, e.g. native,native.
        #[arg(long, value_delimiter = ',', default_value = "native,native")]
        fluid: Vec<String>,
        /// Output directory (default out/<scene name>/compare); each run in DIR/<side>.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No progress bars.
        #[arg(long)]
        quiet: bool,
    },
}

#[derive(Subcommand, Debug)]
enum ExportTarget {
    /// The OpenFOAM case of the scene's fluid for our solver fluidizeFoam (adapters/openfoam):
    /// run it with `blockMesh -case DIR` and `fluidizeFoam -case DIR`.
    Openfoam {
        case: PathBuf,
        dir: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// A LIGGGHTS 3.8 deck (in.fluidize + particles.data); run it with `liggghts -in DIR/in.fluidize`.
    Liggghts {
        case: PathBuf,
        dir: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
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
    match cli.command {
        Command::Run {
            case,
            set,
            out,
            quiet,
            restart,
            stop_after,
            particles,
            fluid,
        } => {
            let fluid = match fluid_backend(&fluid) {
                Ok(f) => f,
                Err(code) => return code,
            };
            let (scene, plan) = match load_scene_plan(&case, &set) {
                Ok(p) => p,
                Err(code) => return code,
            };
            if fluid != engine::FluidBackend::Native && plan.fluid.is_none() {
                eprintln!(
                    "error: --fluid {}: {} has no [fluid] section, so there is no fluid to run",
                    fluid.name(),
                    case.display()
                );
                return 2;
            }
            let particles = match particle_backend(&particles, scene) {
                Ok(p) => p,
                Err(code) => return code,
            };
            let out_dir = out.unwrap_or_else(|| PathBuf::from("out").join(&plan.name));
            let opts = RunOptions {
                out_dir: out_dir.clone(),
                quiet,
                restart,
                stop_after_steps: stop_after,
                particles,
                fluid,
            };
            match engine::run(&plan, &opts) {
                Ok(summary) => {
                    if !quiet {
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
                    0
                }
                Err(e) => {
                    eprintln!("error: running {}: {}", case.display(), chain(&e));
                    // A checkpoint given with --restart that cannot be used is bad input.
                    match e {
                        engine::RunError::Restart { .. } => 2,
                        engine::RunError::Unsupported(_) => 2,
                        engine::RunError::Output(crate::output::OutputError::BadCheckpoint {
                            ..
                        }) => 2,
                        _ => 1,
                    }
                }
            }
        }
        Command::Check { case, set } => match load_plan(&case, &set) {
            Ok(plan) => {
                print!("{}", plan.report());
                print!(
                    "{}",
                    crate::estimate::report(&crate::estimate::estimate(&plan))
                );
                0
            }
            Err(code) => code,
        },
        Command::Bench {
            case,
            set,
            threads,
            liggghts,
            out,
            fluid_case,
            fluid_set,
            no_dem,
        } => {
            let code = if no_dem {
                0
            } else {
                crate::bench::main(&case, &set, &threads, &liggghts, out.clone())
            };
            match (code, fluid_case) {
                (0, Some(fc)) => crate::bench::fluid_main(&fc, &fluid_set, out),
                (code, _) => code,
            }
        }
        Command::Study {
            case,
            vary,
            reference,
            metric,
            target_error,
            out,
            set,
        } => crate::study::main(&crate::study::StudyOptions {
            case,
            vary,
            reference,
            metric,
            target_error,
            out,
            set,
        }),
        Command::Models => {
            print_models();
            0
        }
        Command::Export {
            target: ExportTarget::Liggghts { case, dir, set },
        } => export_liggghts(&case, &set, &dir),
        Command::Export {
            target: ExportTarget::Openfoam { case, dir, set },
        } => crate::backends::openfoam::case::export_command(&case, &set, &dir),
        Command::Compare {
            case,
            set,
            particles,
            fluid,
            out,
            quiet,
        } => crate::compare::main(&case, &set, &particles, &fluid, out, quiet),
    }
}

/// The particle side named by `--particles`; prints the error and returns exit code 2 for
/// a name that is not one.
pub fn particle_backend(name: &str, scene: scene::Scene) -> Result<ParticleBackend, i32> {
    match name {
        "native" => Ok(ParticleBackend::Native),
        "liggghts" => Ok(ParticleBackend::Liggghts(Box::new(scene))),
        "liggghts-files" => Ok(ParticleBackend::LiggghtsFiles(Box::new(scene))),
        other => {
            eprintln!("error: --particles `{other}`: valid particle sides are native, liggghts, liggghts-files");
            Err(2)
        }
    }
}

/// The fluid side named by `--fluid`; prints the error and returns exit code 2 for a name
/// that is not one.
pub fn fluid_backend(name: &str) -> Result<engine::FluidBackend, i32> {
    match name {
        "native" => Ok(engine::FluidBackend::Native),
        "openfoam" => Ok(engine::FluidBackend::OpenFoam),
        other => {
            eprintln!("error: --fluid `{other}`: valid fluid sides are native, openfoam");
            Err(2)
        }
    }
}

/// As [`load_plan`], keeping the scene (the LIGGGHTS side writes its deck from it).
pub fn load_scene_plan(
    case: &std::path::Path,
    set: &[String],
) -> Result<(scene::Scene, Plan), i32> {
    let scene = scene::load(case, set).map_err(|e: SceneError| {
        eprintln!("error: {e}");
        2
    })?;
    let plan = Plan::new(&scene).map_err(|e: PlanError| {
        eprintln!("error: {e}");
        2
    })?;
    Ok((scene, plan))
}

fn export_liggghts(case: &std::path::Path, set: &[String], dir: &std::path::Path) -> i32 {
    let (scene, plan) = match load_scene_plan(case, set) {
        Ok(p) => p,
        Err(code) => return code,
    };
    match crate::backends::liggghts::export_deck(&scene, &plan, dir) {
        Ok(deck) => {
            eprintln!(
                "{}: {} particles, {} steps of {:e} s; run it with `liggghts -in {}`",
                plan.name,
                deck.particles,
                deck.steps,
                deck.time_step,
                deck.input.display()
            );
            if plan.fluid.is_some() {
                eprintln!("note: the deck has the particles only: the fluid forces of this coupled scene come from fluidize (`fluidize run --particles liggghts`)");
            }
            println!("{}", deck.input.display());
            println!("{}", deck.data.display());
            0
        }
        Err(e) => {
            eprintln!("error: export liggghts {}: {}", case.display(), chain(&e));
            if matches!(
                e,
                crate::backends::liggghts::LiggghtsError::Unsupported { .. }
                    | crate::backends::liggghts::LiggghtsError::UnknownMaterial { .. }
            ) {
                2
            } else {
                1
            }
        }
    }
}

/// Loads, validates and plans a scene; on error prints it and returns exit code 2.
pub fn load_plan(case: &std::path::Path, set: &[String]) -> Result<Plan, i32> {
    let scene = scene::load(case, set).map_err(|e: SceneError| {
        eprintln!("error: {e}");
        2
    })?;
    Plan::new(&scene).map_err(|e: PlanError| {
        eprintln!("error: {e}");
        2
    })
}

/// The error and its sources, once.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(inner) = src {
        let t = inner.to_string();
        if !s.contains(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        src = inner.source();
    }
    s
}

fn print_models() {
    println!("contact.model:      {}", ContactModel::names().join(", "));
    println!("contact.rolling:    {}", RollingModel::names().join(", "));
    println!("domain.faces.*:     {}", FaceKind::names().join(", "));
    println!("particles.placement: {}", Placement::names().join(", "));
    println!(
        "bodies.model:       {}",
        crate::scene::bodies::BodyModel::names().join(", ")
    );
    println!("scene.metrics:      {}", MetricName::names().join(", "));
}
