//! Building the sides a run names: the particle side ([`Dem`]: the native DEM, LIGGGHTS
//! in-process or the stock LIGGGHTS binary through files) and the fluid side (the native
//! solver, OpenFOAM on the box grid, or OpenFOAM on a case's own mesh).

use crate::backends::liggghts::library::Resume;
use crate::backends::liggghts::{LibraryError, LiggghtsFiles, LiggghtsLibrary};
use crate::backends::openfoam::fluid::{OpenFoamResume, CHECKPOINT_SECTION as OPENFOAM_SECTION};
use crate::backends::openfoam::mesh_fluid::MeshFluid;
use crate::backends::openfoam::{OpenFoamFluid, OpenFoamOptions};
use crate::engine::{FluidBackend, ParticleBackend, RunError, RunOptions};
use crate::fluid::native::NativeFluid;
use crate::fluid::{FluidError, FluidSide};
use crate::output::checkpoint::Checkpoint;
use crate::particles::native::NativeDem;
use crate::particles::ParticleSide;
use crate::plan::Plan;
use std::path::Path;

/// The checkpoint section of LIGGGHTS in-process.
const LIGGGHTS_SECTION: &str = crate::backends::liggghts::library::CHECKPOINT_SECTION;

/// The particle side built for a run: the engine drives it through [`ParticleSide`]; only
/// checkpoints need the native side's own state.
pub enum Dem {
    Native(Box<NativeDem>),
    Liggghts(Box<LiggghtsLibrary>),
    LiggghtsFiles(Box<LiggghtsFiles>),
}

impl Dem {
    /// The side of `opts.particles`; LIGGGHTS in-process resumed from `resume` (its
    /// restart file, [`resumes`]) when given.
    pub fn build(
        plan: &Plan,
        opts: &RunOptions,
        liggghts_resume: Option<&Resume>,
    ) -> Result<Dem, RunError> {
        let out_dir = opts.out_dir.clone();
        match opts.particles {
            ParticleBackend::Native => NativeDem::new(plan)
                .map(|d| Dem::Native(Box::new(d)))
                .map_err(|source| RunError::Dem { source, out_dir }),
            ParticleBackend::Liggghts => crate::backends::liggghts::check_coupled_run(plan)
                .map_err(LibraryError::Deck)
                .and_then(|()| {
                    let dir = opts.out_dir.join("liggghts");
                    match liggghts_resume {
                        Some(r) => LiggghtsLibrary::resume(plan, &dir, r),
                        None => LiggghtsLibrary::new(plan, &dir),
                    }
                })
                .map(|d| Dem::Liggghts(Box::new(d)))
                .map_err(|source| RunError::Liggghts {
                    source: Box::new(source),
                    out_dir,
                }),
            ParticleBackend::LiggghtsFiles => crate::backends::liggghts::check_coupled_run(plan)
                .and_then(|()| LiggghtsFiles::new(plan, &opts.out_dir.join("liggghts-files")))
                .map(|d| Dem::LiggghtsFiles(Box::new(d)))
                .map_err(|source| RunError::Liggghts {
                    source: Box::new(LibraryError::Deck(source)),
                    out_dir,
                }),
        }
    }
    pub fn side(&self) -> &dyn ParticleSide {
        match self {
            Dem::Native(d) => d.as_ref(),
            Dem::Liggghts(d) => d.as_ref(),
            Dem::LiggghtsFiles(d) => d.as_ref(),
        }
    }
    pub fn side_mut(&mut self) -> &mut dyn ParticleSide {
        match self {
            Dem::Native(d) => d.as_mut(),
            Dem::Liggghts(d) => d.as_mut(),
            Dem::LiggghtsFiles(d) => d.as_mut(),
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Dem::Native(_) => "native",
            Dem::Liggghts(_) => "liggghts",
            Dem::LiggghtsFiles(_) => "liggghts-files",
        }
    }
    /// Whether the side checks its particles every step itself (the native DEM does).
    pub fn checks_itself(&self) -> bool {
        matches!(self, Dem::Native(_))
    }
}

/// What the external sides of `opts` restart from, read from the checkpoint `cp` at `path`
/// and checked before any work starts: LIGGGHTS's restart file, OpenFOAM's fields (each
/// refused unless it is the one written with the checkpoint), and a checkpoint of one side
/// refused on another.
pub fn resumes(
    cp: &Checkpoint,
    path: &Path,
    opts: &RunOptions,
) -> Result<(Option<Resume>, Option<OpenFoamResume>), RunError> {
    let refuse = |reason: String| RunError::Restart {
        path: path.to_path_buf(),
        reason,
    };
    let liggghts = match opts.particles {
        ParticleBackend::Liggghts => Some(Resume::from_checkpoint(cp, path).map_err(refuse)?),
        _ if cp.contains(LIGGGHTS_SECTION) => {
            return Err(refuse(
                "the checkpoint was written by --particles liggghts: restart it with --particles liggghts".into(),
            ))
        }
        _ => None,
    };
    let openfoam =
        match opts.fluid {
            FluidBackend::OpenFoam if cp.contains("engine.coupled") => {
                Some(OpenFoamResume::from_checkpoint(cp, path).map_err(refuse)?)
            }
            FluidBackend::Native if cp.contains(OPENFOAM_SECTION) => return Err(refuse(
                "the checkpoint was written by --fluid openfoam: restart it with --fluid openfoam"
                    .into(),
            )),
            _ => None,
        };
    Ok((liggghts, openfoam))
}

/// Why a run of `plan` on the sides of `opts` cannot write a checkpoint it restarts from
/// (None: it can). The native DEM and the native fluid save their complete state; LIGGGHTS
/// in-process writes its own restart file beside the checkpoint, OpenFOAM on the box grid
/// its fields; the stock LIGGGHTS binary and OpenFOAM on a case's own mesh keep their
/// state in their own processes.
pub fn not_restartable(plan: &Plan, opts: &RunOptions) -> Option<String> {
    let has_particles = plan.fluid.is_none() || !plan.initial.is_empty();
    if has_particles && opts.particles == ParticleBackend::LiggghtsFiles {
        return Some(
            "--particles liggghts-files writes no checkpoint: the stock binary runs its deck in one `run` and exchanges its particles with 6 digits; --particles liggghts (in-process) restarts from LIGGGHTS's own restart file".into(),
        );
    }
    let fplan = plan.fluid.as_ref()?;
    if fplan.openfoam_case.is_some() {
        return Some(
            "a fluid on an OpenFOAM case's own mesh (fluid.openfoam_case) writes no checkpoint in this version; the solver's time directories in OUT/openfoam/ hold its fields, which a new run would start from, not continue exactly".into(),
        );
    }
    None
}

/// What the options cannot do with this plan, refused before any work starts.
pub fn check(plan: &Plan, opts: &RunOptions) -> Result<(), RunError> {
    if let Some(why) = not_restartable(plan, opts) {
        if let Some(path) = &opts.restart {
            return Err(RunError::Restart {
                path: path.clone(),
                reason: format!("cannot restart: {why}"),
            });
        }
        if let Some(k) = opts.stop_after_steps {
            return Err(RunError::Unsupported(format!(
                "--stop-after {k}: a run stopped early is continued from its checkpoint, and {why}"
            )));
        }
    }
    if let (Some(k), Some(fplan)) = (opts.stop_after_steps, &plan.fluid) {
        if fplan.dem_steps_per_cfd == 0 {
            return Err(RunError::Unsupported(format!(
                "--stop-after {k} counts DEM steps, and this scene has no moving particles (no DEM steps); let it run to scene.duration"
            )));
        }
    }
    if let Some(fplan) = &plan.fluid {
        if let Some(case) = &fplan.openfoam_case {
            if opts.fluid != FluidBackend::OpenFoam {
                return Err(RunError::Unsupported(format!(
                    "fluid.openfoam_case = {}: the scene's fluid is an OpenFOAM case with its own mesh, which the native fluid cannot use; run it with --fluid openfoam",
                    case.display()
                )));
            }
            if plan.coupling.is_none() {
                return Err(RunError::Unsupported(
                    "fluid.openfoam_case: a scene on an OpenFOAM case's own mesh needs particles and a [coupling] section in this version".into(),
                ));
            }
            if plan.initial.is_empty() {
                return Err(RunError::Unsupported(
                    "fluid.openfoam_case: a scene on an OpenFOAM case's own mesh needs particles in this version".into(),
                ));
            }
        }
    }
    Ok(())
}

/// Where a run stops (`--stop-after K` DEM steps), in the loop's intervals: without a fluid
/// the DEM step K; with one, the first CFD step boundary at or after K DEM steps. Never past
/// the run's `total` intervals.
pub fn stop_at(plan: &Plan, opts: &RunOptions, total: u64) -> u64 {
    let Some(k) = opts.stop_after_steps else {
        return total;
    };
    match &plan.fluid {
        Some(f) if f.dem_steps_per_cfd > 0 => k.div_ceil(f.dem_steps_per_cfd).min(total),
        Some(_) => total,
        None => k.min(total),
    }
}

/// The fluid side of a scene with a fluid ([`check`]ed): the native solver or OpenFOAM on
/// the scene's box grid, or OpenFOAM on the case's own mesh (`fluid.openfoam_case`, sized to
/// locate `particles` points per exchange); OpenFOAM started from the fields of
/// `openfoam_resume` ([`resumes`]) when given.
pub fn build_fluid(
    plan: &Plan,
    opts: &RunOptions,
    particles: usize,
    openfoam_resume: Option<OpenFoamResume>,
) -> Result<Box<dyn FluidSide>, RunError> {
    let fplan = plan.fluid.as_ref().expect("a scene with a fluid");
    let out = &opts.out_dir;
    let fluid_err = |source: FluidError| RunError::Fluid {
        source: Box::new(source),
        out_dir: out.clone(),
    };
    let external = |e: crate::backends::openfoam::OpenFoamError| {
        fluid_err(FluidError::External {
            side: "openfoam",
            message: e.to_string(),
        })
    };
    let openfoam = OpenFoamOptions {
        run_dir: out.clone(),
        segment_dir: None,
        resume: openfoam_resume,
    };
    if let Some(case) = &fplan.openfoam_case {
        return MeshFluid::start(
            &fplan.config,
            case,
            fplan.dt,
            fplan.steps,
            particles,
            &openfoam,
        )
        .map(|f| Box::new(f) as Box<dyn FluidSide>)
        .map_err(external);
    }
    Ok(match opts.fluid {
        FluidBackend::Native => {
            Box::new(NativeFluid::new(fplan.config.clone()).map_err(fluid_err)?)
        }
        FluidBackend::OpenFoam => Box::new(
            OpenFoamFluid::start(&fplan.config, fplan.dt, fplan.steps, &openfoam)
                .map_err(external)?,
        ),
    })
}
