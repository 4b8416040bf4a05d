//! `fluidize export openfoam|liggghts CASE DIR`: the external code's case or deck for a
//! scene, written by its back end; what to run it with on stderr, the files on stdout.

use crate::backends::{liggghts, openfoam};
use crate::case;
use crate::cli::error::CliError;
use clap::Subcommand;
use std::path::{Path, PathBuf};

#[derive(Subcommand, Debug)]
pub enum ExportTarget {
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

/// Writes the case or deck `target` names.
pub fn export(target: ExportTarget) -> Result<(), CliError> {
    match target {
        ExportTarget::Openfoam { case, dir, set } => export_openfoam(&case, &set, &dir),
        ExportTarget::Liggghts { case, dir, set } => export_liggghts(&case, &set, &dir),
    }
}

/// The OpenFOAM case of the scene's fluid on fluidize's grid.
fn export_openfoam(case: &Path, set: &[String], dir: &Path) -> Result<(), CliError> {
    let (_, plan) = case::load(case, set)?;
    let Some(fplan) = &plan.fluid else {
        return Err(CliError::ExportNoFluid {
            case: case.to_path_buf(),
        });
    };
    if let Some(of) = &fplan.openfoam_case {
        return Err(CliError::ExportOwnMesh {
            case: case.to_path_buf(),
            openfoam_case: of.clone(),
        });
    }
    openfoam::case::write_case(&fplan.config, fplan.dt, fplan.steps, dir).map_err(|source| {
        CliError::ExportOpenFoam {
            case: case.to_path_buf(),
            source: Box::new(source),
        }
    })?;
    let c = fplan.config.grid.cells;
    eprintln!(
        "{}: {} x {} x {} cells, {} steps of {:e} s; run it with `blockMesh -case {d}` and `fluidizeFoam -case {d}` (WM_PROJECT_DIR=/usr/share/openfoam; fluidizeFoam from adapters/openfoam/build.sh)",
        plan.name,
        c[0],
        c[1],
        c[2],
        fplan.steps,
        fplan.dt,
        d = dir.display()
    );
    println!("{}", dir.display());
    Ok(())
}

/// The LIGGGHTS deck and data file of the scene.
fn export_liggghts(case: &Path, set: &[String], dir: &Path) -> Result<(), CliError> {
    let (_, plan) = case::load(case, set)?;
    let deck = liggghts::export_deck(&plan, dir).map_err(|source| CliError::ExportLiggghts {
        case: case.to_path_buf(),
        source: Box::new(source),
    })?;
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
    Ok(())
}
