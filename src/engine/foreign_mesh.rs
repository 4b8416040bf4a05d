//! The coupled loop on an OpenFOAM case's own mesh (`fluid.openfoam_case`, `--fluid
//! openfoam`): the particle side as in every coupled run, the fluid and the coupling step
//! from [`crate::backends::openfoam::mesh_coupler`]. Per CFD step: OpenFOAM locates every
//! particle; particles outside every cell stop the run (`domain.on_exit = "error"`) or are
//! removed and counted (`"remove"`); the coupling step; the particles advance. The time
//! series has the coupled columns (the pressure drop is NaN: there are no box faces on a
//! foreign mesh); the fluid's fields are in `OUT/openfoam/` (written by OpenFOAM at the end),
//! not in fluid VTK frames.

use super::{
    exchange_cost, failure, io, Dem, FluidBackend, RunError, RunOptions, COUPLED_COLUMNS, PVD_FILE,
    SUMMARY_FILE, TIME_SERIES_FILE, TIME_SERIES_PLOT,
};
use crate::backends::openfoam::mesh_coupler::{MeshCoupler, MeshFluid, MESH_COUPLING_STAGES};
use crate::backends::openfoam::{OpenFoamError, OpenFoamOptions};
use crate::fluid::FluidError;
use crate::metrics::{kinetic_energy, Observer};
use crate::output::csv::TimeSeries;
use crate::output::plot;
use crate::output::progress::Progress;
use crate::output::summary::{Backends, Steps, Summary};
use crate::output::vtk::write_particles_vtp;
use crate::particles::fmt_position;
use crate::plan::Plan;
use crate::scene::OnExit;
use crate::stability::{BrokenLimit, Failure, RunChecks};
use crate::vec3;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

fn fluid_error(e: OpenFoamError, out: &Path) -> RunError {
    RunError::Fluid {
        source: Box::new(FluidError::External {
            side: "openfoam",
            message: e.to_string(),
        }),
        out_dir: out.to_path_buf(),
    }
}

/// The run's speed bound checked on the OpenFOAM cells (the grid path's check, with the
/// cell named by its index and centre in the case's mesh).
fn fast_cell(fluid: &MeshFluid, plan: &Plan) -> Option<Failure> {
    let bound = plan.stability.speed.value;
    let (c, speed) = crate::stability::first_fast_cell(fluid.velocity(), bound)?;
    let x = fluid.centres()[c];
    let time = fluid.time();
    let advice = "lower fluid.time_step or fluid.cfl (the plan sizes the CFD step on fluid.cells; make them as small as the mesh's smallest cells)".to_string();
    Some(Failure {
        kind: "fluid_speed_bound".into(),
        time,
        message: format!(
            "fluid speed {speed:.4e} m/s in OpenFOAM cell {c} at {} m at t = {time:.6e} s is beyond the speed bound {bound:.4e} m/s ({}); the coupled solution is diverging: {advice}",
            fmt_position(&x),
            plan.stability.speed.detail
        ),
        particle: None,
        cell: None,
        limit: Some(BrokenLimit {
            name: "fluid speed, m/s".into(),
            value: bound,
            observed: speed,
            source: plan.stability.speed.detail.clone(),
        }),
        advice,
        checkpoint: None,
        checkpoint_contents: None,
    })
}

/// Runs a scene whose fluid is the OpenFOAM case `case` with its own mesh.
pub(super) fn run(plan: &Plan, opts: &RunOptions, case: &Path) -> Result<Summary, RunError> {
    let wall = Instant::now();
    let out = &opts.out_dir;
    if opts.fluid != FluidBackend::OpenFoam {
        return Err(RunError::Unsupported(format!(
            "fluid.openfoam_case = {}: the scene's fluid is an OpenFOAM case with its own mesh, which the native fluid cannot use; run it with --fluid openfoam",
            case.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    let fplan = plan.fluid.as_ref().expect("a fluid plan");
    let Some(cplan) = plan.coupling.clone() else {
        return Err(RunError::Unsupported(
            "fluid.openfoam_case: a scene on an OpenFOAM case's own mesh needs particles and a [coupling] section in this version".into(),
        ));
    };
    if plan.initial.is_empty() {
        return Err(RunError::Unsupported(
            "fluid.openfoam_case: a scene on an OpenFOAM case's own mesh needs particles in this version".into(),
        ));
    }
    let mut dem = Dem::build(plan, opts)?;
    let mut fluid = MeshFluid::start(
        &fplan.config,
        case,
        fplan.dt,
        fplan.steps,
        dem.side().state().len(),
        &OpenFoamOptions {
            run_dir: out.clone(),
            segment_dir: None,
        },
    )
    .map_err(|e| fluid_error(e, out))?;
    let mut coupler = MeshCoupler::new(
        cplan,
        fplan.config.density,
        fplan.config.viscosity,
        plan.gravity,
        fluid.volumes().to_vec(),
    );
    let mut observer = Observer::new(&plan.metrics);
    let mut series = if plan.output.csv {
        Some(TimeSeries::create(
            &out.join(TIME_SERIES_FILE),
            &COUPLED_COLUMNS,
        )?)
    } else {
        None
    };
    let mut pvd = super::vtk_collection(plan.output.vtk, out, PVD_FILE)?;
    let total = fplan.steps;
    let mut progress = Progress::new(total as f64 * fplan.dt, opts.quiet);
    for w in &plan.warnings {
        progress.message(&format!("warning: {w}"));
    }
    let mut checks = RunChecks::default();
    let mut failure: Option<RunError> = None;
    let mut diagnosis: Option<Failure> = None;
    let mut outside_mesh = 0u64;
    let mut cells: Vec<i32> = Vec::new();
    for step in 0..total {
        // Locate (OpenFOAM), and deal with the particles outside the mesh.
        if coupler.needs_locating(plan.frozen) {
            let located = match fluid.locate(&dem.side().state().position) {
                Ok(c) => c.to_vec(),
                Err(e) => {
                    failure = Some(fluid_error(e, out));
                    break;
                }
            };
            let gone: Vec<bool> = located.iter().map(|c| *c < 0).collect();
            if let Some(i) = gone.iter().position(|g| *g) {
                let s = dem.side().state();
                if plan.on_exit == OnExit::Error {
                    let message = format!(
                        "particle {} at {} m is outside every cell of the OpenFOAM mesh of {} at t = {:.6e} s, and domain.on_exit = \"error\"; set domain.on_exit = \"remove\" to remove and count such particles, or keep them inside the mesh (e.g. a cylinder wall of the pipe's radius)",
                        s.id[i].0,
                        fmt_position(&s.position[i]),
                        case.display(),
                        fluid.time()
                    );
                    diagnosis = Some(Failure {
                        kind: "left_domain".into(),
                        time: fluid.time(),
                        message: message.clone(),
                        particle: None,
                        cell: None,
                        limit: None,
                        advice:
                            "set domain.on_exit = \"remove\", or keep the particles inside the mesh"
                                .into(),
                        checkpoint: None,
                        checkpoint_contents: None,
                    });
                    failure = Some(fluid_error(OpenFoamError::Unsupported(message), out));
                    break;
                }
                let count = gone.iter().filter(|g| **g).count() as u64;
                if let Err(e) = dem.side_mut().remove_particles(&gone) {
                    failure = Some(RunError::Dem {
                        source: e,
                        out_dir: out.clone(),
                    });
                    break;
                }
                outside_mesh += count;
            }
            cells.clear();
            cells.extend(located.iter().copied().filter(|c| *c >= 0));
        }
        let result = coupler.step(
            &mut fluid,
            dem.side().state(),
            &cells,
            fplan.dt,
            plan.frozen,
        );
        let report = match result {
            Ok((load, report)) => {
                if !plan.frozen {
                    dem.side_mut().set_fluid_load(load);
                }
                report
            }
            Err(e) => {
                failure = Some(fluid_error(e, out));
                break;
            }
        };
        let exchange = coupler.last_exchange_imbalance;
        checks.coupling(
            &coupler.eps,
            coupler.last_volume_imbalance,
            (!exchange.is_nan()).then_some(exchange),
        );
        if !plan.frozen {
            if let Err(e) = dem.side_mut().advance(fplan.dem_steps_per_cfd) {
                diagnosis = Some(failure::of_dem(&e, plan));
                failure = Some(RunError::Dem {
                    source: e,
                    out_dir: out.clone(),
                });
                break;
            }
        }
        checks.step();
        checks.fluid(fluid.velocity());
        if let Some(f) = fast_cell(&fluid, plan) {
            diagnosis = Some(f);
            break;
        }
        checks.particles(dem.side().state());
        if !matches!(dem, Dem::Native(_)) {
            let t = fluid.time();
            let s = dem.side();
            if let Some(f) = failure::check_particles(s.state(), plan, t)
                .or_else(|| failure::check_removed(s.removed(), plan, t))
            {
                diagnosis = Some(f);
                break;
            }
        }
        observer.observe(
            dem.side().state(),
            &dem.side().diagnostics(),
            fluid.time(),
            plan.gravity,
        );
        let done = step + 1;
        if done % plan.output.sample_every == 0 || done == total {
            let s = dem.side().state();
            if let Some(ts) = &mut series {
                let k = dem.side().diagnostics().first_particle_index;
                let n = s.len().max(1) as f64;
                let (z0, vz0) = if k < s.len() {
                    (s.position[k][2], s.velocity[k][2])
                } else {
                    (f64::NAN, f64::NAN)
                };
                let max_u = fluid
                    .velocity()
                    .iter()
                    .map(|u| vec3::norm(*u))
                    .fold(0.0, f64::max);
                ts.row(&[
                    fluid.time(),
                    kinetic_energy(s),
                    s.position.iter().map(|x| x[2]).sum::<f64>() / n,
                    z0,
                    vz0,
                    f64::NAN,
                    max_u,
                    report.pressure_iterations as f64,
                    report.continuity_error,
                ])?;
            }
            if let Some(p) = &mut pvd {
                let name = format!("vtk/particles_{:09}.vtp", done);
                write_particles_vtp(&out.join(&name), s, &[])?;
                p.add(fluid.time(), &name)?;
            }
            progress.update(fluid.time(), done);
        }
    }
    progress.finish();

    let mut warnings = plan.warnings.clone();
    let l = coupler.losses;
    if l.volume_clamped > 0.0 {
        warnings.push(format!(
            "void fraction clamped at coupling.min_void_fraction in {} cell-steps; particle volume lost to clamping: {:.4e} m^3 summed over steps (worst step {:.3e} of the particle volume)",
            l.cells_clamped, l.volume_clamped, l.worst_clamp_fraction
        ));
    }
    if outside_mesh > 0 {
        warnings.push(format!(
            "{outside_mesh} particle(s) were outside every cell of the OpenFOAM mesh and were removed (domain.on_exit = \"remove\")"
        ));
    }
    if let Some(d) = &diagnosis {
        warnings.push(format!("run stopped: {}", d.message));
        if failure.is_none() {
            failure = Some(failure::unstable(d.clone(), out));
        }
    } else if let Some(e) = &failure {
        warnings.push(format!("run stopped: {e}"));
    }
    // The balances are in summary.json's `checks`; no metric is measured on a foreign mesh.
    let coupled = BTreeMap::new();
    let mut timing_s: BTreeMap<String, f64> = dem
        .side()
        .timing()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let stage_calls: BTreeMap<String, u64> = dem
        .side()
        .stage_calls()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    for (k, v) in MESH_COUPLING_STAGES.iter().zip(coupler.seconds) {
        timing_s.insert(k.to_string(), v);
    }
    timing_s.extend(fluid.timing().into_iter().map(|(k, v)| (k.to_string(), v)));
    let state = dem.side().state();
    let metrics = observer.finish(
        &plan.metrics,
        state,
        plan.domain_min,
        plan.domain_max,
        &coupled,
    );
    let sim_time = fluid.time();
    let failed = failure.is_some();
    let summary = Summary {
        case: plan.name.clone(),
        backends: Backends {
            fluid: "openfoam".into(),
            particles: dem.name().into(),
        },
        effects: plan.effect_names(),
        wall_time_s: wall.elapsed().as_secs_f64(),
        sim_time_s: sim_time,
        steps: Steps {
            fluid: (sim_time / fplan.dt).round() as u64,
            particles: dem.side().steps_done(),
        },
        metrics,
        timing_s,
        stage_calls,
        warnings,
        removed_particles: dem.side().removed(),
        exchange: exchange_cost(dem.side()),
        status: if failed { "failed" } else { "completed" }.into(),
        failure: diagnosis,
        checks,
    };
    // The solver writes its last fields into the case as it stops.
    let stopped = fluid.stop();
    summary.write(&out.join(SUMMARY_FILE))?;
    if plan.output.csv {
        drop(series.take());
        let plotted = plot::plot_time_series(
            &out.join(TIME_SERIES_FILE),
            &out.join(TIME_SERIES_PLOT),
            &format!("{}: time series", plan.name),
        );
        if !failed {
            plotted?;
        }
    }
    if let Some(e) = failure {
        return Err(e);
    }
    stopped.map_err(|e| fluid_error(e, out))?;
    Ok(summary)
}
