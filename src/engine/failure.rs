//! What a failed run leaves behind: the diagnosis of summary.json (`failure`: kind, time,
//! particle or cell, the broken limit with its number, what to change) built from the side's
//! error, the engine's own checks between steps (speed bound on any side and on the fluid),
//! and the last good state kept for the checkpoint written at the failure.

use crate::engine::RunError;
use crate::fluid::{CellLocation, FluidCells, FluidError, MeshCells};
use crate::grid::Grid;
use crate::output::checkpoint::Checkpoint;
use crate::particles::{fmt_position, DemError, ParticleState};
use crate::plan::Plan;
use crate::stability::{
    dem_advice, fluid_advice, position_of, BrokenLimit, CellAt, Failure, ParticleAt,
};
use crate::vec3::{self, Vec3};

/// File name of the checkpoint written at a failure of a coupled run (a DEM-only native run
/// writes its restartable `checkpoint.bin`).
pub const FAILURE_CHECKPOINT_FILE: &str = "failure_checkpoint.bin";

fn particle(id: u64, x: Vec3) -> Option<ParticleAt> {
    Some(ParticleAt {
        id,
        position: position_of(x),
    })
}

fn cell_at(grid: &Grid, c: &CellLocation) -> Option<CellAt> {
    let [i, j, k] = c.ijk;
    Some(CellAt {
        index: grid.index(i, j, k),
        ijk: c.ijk,
        centre: c.centre,
    })
}

fn coupled(plan: &Plan) -> (f64, u64) {
    plan.fluid
        .as_ref()
        .map(|f| (f.dt, f.dem_steps_per_cfd))
        .unwrap_or((f64::NAN, 0))
}

/// The diagnosis of a particle-side error.
pub fn of_dem(e: &DemError, plan: &Plan) -> Failure {
    let advice = dem_advice(
        plan.dem.dt,
        plan.dem.fraction_of_limit,
        plan.fluid.is_some(),
    );
    let mut f = Failure {
        message: e.to_string(),
        advice,
        time: f64::NAN,
        ..Failure::default()
    };
    match e {
        DemError::NonFinite {
            id,
            position,
            time,
            quantity,
            dt,
        } => {
            f.kind = "non_finite".into();
            f.time = *time;
            f.particle = particle(*id, *position);
            f.limit = Some(BrokenLimit {
                name: format!("finite {quantity}"),
                value: f64::NAN,
                observed: f64::NAN,
                source: format!("DEM step {dt:.3e} s"),
            });
        }
        DemError::ExcessiveOverlap {
            a,
            position,
            with,
            overlap_fraction,
            limit,
            time,
        } => {
            f.kind = "overlap".into();
            f.time = *time;
            f.particle = particle(*a, *position);
            f.limit = Some(BrokenLimit {
                name: "overlap / smaller radius".into(),
                value: *limit,
                observed: *overlap_fraction,
                source: format!("contact with {with}; the plan's OVERLAP_LIMIT"),
            });
        }
        DemError::SpeedBound {
            id,
            position,
            speed,
            limit,
            source_detail,
            time,
            ..
        } => {
            f.kind = "speed_bound".into();
            f.time = *time;
            f.particle = particle(*id, *position);
            f.limit = Some(BrokenLimit {
                name: "particle speed, m/s".into(),
                value: *limit,
                observed: *speed,
                source: source_detail.clone(),
            });
        }
        DemError::LeftDomain {
            id,
            position,
            face,
            time,
        } => {
            f.kind = "left_domain".into();
            f.time = *time;
            f.particle = particle(*id, *position);
            f.limit = Some(BrokenLimit {
                name: format!("domain.faces.{face} (open)"),
                value: f64::NAN,
                observed: f64::NAN,
                source: "domain.on_exit = \"error\"".into(),
            });
            f.advice =
                "set domain.on_exit = \"remove\" (removed and counted), or make the face a wall"
                    .into();
        }
        DemError::Checkpoint(_) | DemError::External { .. } => {
            f.kind = "backend".into();
            f.advice = "see the message".into();
        }
    }
    f
}

/// The diagnosis of a fluid-side error.
/// `grid`: the fluid's box grid, to name a cell by its index (none on a mesh).
pub fn of_fluid(e: &FluidError, plan: &Plan, grid: Option<&Grid>) -> Failure {
    let (dt, n) = coupled(plan);
    let mut f = Failure {
        message: e.to_string(),
        advice: fluid_advice(dt, n),
        time: f64::NAN,
        ..Failure::default()
    };
    match e {
        FluidError::NonFinite {
            quantity,
            cell,
            time,
            cfl,
            ..
        } => {
            f.kind = "fluid_non_finite".into();
            f.time = *time;
            f.cell = grid.and_then(|g| cell_at(g, cell));
            f.limit = Some(BrokenLimit {
                name: format!("finite {quantity}"),
                value: f64::NAN,
                observed: *cfl,
                source: "observed: the Courant number before the step".into(),
            });
        }
        FluidError::CflExceeded {
            cfl,
            limit,
            cell,
            time,
            ..
        } => {
            f.kind = "fluid_courant".into();
            f.time = *time;
            f.cell = grid.and_then(|g| cell_at(g, cell));
            f.limit = Some(BrokenLimit {
                name: "Courant number".into(),
                value: *limit,
                observed: *cfl,
                source: "the fluid solver's largest accepted Courant number".into(),
            });
        }
        FluidError::PressureNotConverged {
            residual,
            tolerance,
            cell,
            time,
            ..
        } => {
            f.kind = "pressure_not_converged".into();
            f.time = *time;
            f.cell = grid.and_then(|g| cell_at(g, cell));
            f.limit = Some(BrokenLimit {
                name: "pressure residual".into(),
                value: *tolerance,
                observed: *residual,
                source: "fluid.pressure_tolerance".into(),
            });
        }
        _ => {
            // An external solver that died, hung or refused: not an instability, so no
            // advice about steps; its message carries the log's tail.
            f.kind = "backend".into();
            f.advice = "the fluid side failed outside the numerics: read the message and the solver's log it quotes (a killed or missing solver, a full disk, a bad case)".into();
        }
    }
    f
}

/// The engine's energy check of a DEM-only chunk, in scenes whose energy cannot grow.
pub fn check_energy(side: &dyn crate::particles::ParticleSide, plan: &Plan) -> Option<Failure> {
    let bound = plan.stability.energy.as_ref()?;
    let elastic = side.diagnostics().elastic_energy;
    crate::stability::energy::check_energy(
        bound,
        side.state(),
        plan.gravity,
        elastic,
        side.time(),
        plan.dem.dt,
        plan.dem.fraction_of_limit,
    )
}

/// The engine's check of any particle side after a chunk: the plan's speed bound.
pub fn check_particles(s: &ParticleState, plan: &Plan, time: f64) -> Option<Failure> {
    let bound = plan.stability.speed.value;
    let (i, speed) = crate::stability::first_too_fast(s, bound)?;
    let e = if speed.is_finite() && s.position[i].iter().all(|x| x.is_finite()) {
        DemError::SpeedBound {
            id: s.id[i].0,
            position: s.position[i],
            speed,
            limit: bound,
            source_detail: plan.stability.speed.detail.clone(),
            time,
            dt: plan.dem.dt,
        }
    } else {
        DemError::NonFinite {
            id: s.id[i].0,
            position: s.position[i],
            time,
            quantity: "position or velocity",
            dt: plan.dem.dt,
        }
    };
    Some(of_dem(&e, plan))
}

/// With `domain.on_exit = "error"`, a side that does not stop itself (LIGGGHTS) and removed
/// particles: the failure (which particle is not known here).
pub fn check_removed(removed: u64, plan: &Plan, time: f64) -> Option<Failure> {
    if removed == 0 || plan.on_exit != crate::scene::OnExit::Error {
        return None;
    }
    Some(Failure {
        kind: "left_domain".into(),
        time,
        message: format!(
            "{removed} particle(s) left the domain through an open face by t = {time:.6e} s, and domain.on_exit = \"error\""
        ),
        limit: Some(BrokenLimit {
            name: "open face".into(),
            value: f64::NAN,
            observed: removed as f64,
            source: "domain.on_exit = \"error\"".into(),
        }),
        advice: "set domain.on_exit = \"remove\" (removed and counted), or make the face a wall"
            .into(),
        ..Failure::default()
    })
}

/// The engine's check of the fluid after a step: every cell's speed against the plan's bound.
pub fn check_fluid(
    velocity: &[Vec3],
    cells: FluidCells,
    plan: &Plan,
    time: f64,
) -> Option<Failure> {
    let grid = match cells {
        FluidCells::Grid(g) => g,
        FluidCells::Mesh(m) => return check_fluid_on_mesh(velocity, m, plan, time),
    };
    let bound = plan.stability.speed.value;
    let (c, speed) = crate::stability::first_fast_cell(velocity, bound)?;
    let loc = CellLocation::of(grid, c);
    let (dt, n) = coupled(plan);
    let finite = speed.is_finite();
    let message = if finite {
        format!(
            "fluid speed {speed:.4e} m/s in {loc} at t = {time:.6e} s is beyond the speed bound {bound:.4e} m/s ({}); the coupled solution is diverging",
            plan.stability.speed.detail
        )
    } else {
        format!("non-finite fluid velocity in {loc} at t = {time:.6e} s")
    };
    Some(Failure {
        kind: if finite {
            "fluid_speed_bound"
        } else {
            "fluid_non_finite"
        }
        .into(),
        time,
        message: format!("{message}: {}", fluid_advice(dt, n)),
        particle: None,
        cell: cell_at(grid, &loc),
        limit: Some(BrokenLimit {
            name: "fluid speed, m/s".into(),
            value: bound,
            observed: speed,
            source: plan.stability.speed.detail.clone(),
        }),
        advice: fluid_advice(dt, n),
        checkpoint: None,
        checkpoint_contents: None,
    })
}

/// [`check_fluid`] on an unstructured mesh's cells (named by index and centre).
fn check_fluid_on_mesh(
    velocity: &[Vec3],
    mesh: &MeshCells,
    plan: &Plan,
    time: f64,
) -> Option<Failure> {
    let bound = plan.stability.speed.value;
    let (c, speed) = crate::stability::first_fast_cell(velocity, bound)?;
    let x = mesh.centres[c];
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

/// The particle arrays of any side, as checkpoint sections `state.*` (for inspection: a
/// coupled run cannot be restarted in this version).
pub fn put_state(cp: &mut Checkpoint, s: &ParticleState, time: f64) {
    cp.put_f64("state.time", &[time]);
    cp.put_u64("state.id", &s.id.iter().map(|i| i.0).collect::<Vec<_>>());
    cp.put_f64("state.position", &vec3::flatten(&s.position));
    cp.put_f64("state.velocity", &vec3::flatten(&s.velocity));
    cp.put_f64(
        "state.angular_velocity",
        &vec3::flatten(&s.angular_velocity),
    );
    cp.put_f64("state.radius", &s.radius);
    cp.put_f64("state.mass", &s.mass);
}

/// The run error of a failure the engine itself detected.
pub fn unstable(failure: Failure, out_dir: &std::path::Path) -> RunError {
    RunError::Unstable {
        failure: Box::new(failure),
        out_dir: out_dir.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A killed external solver is diagnosed as a backend failure, with no advice about
    /// time steps (issue 15: the advice for a killed solver talked about them).
    #[test]
    fn a_failed_external_fluid_gets_no_time_step_advice() {
        let case =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/settling_sphere.toml");
        let scene = crate::scene::load(&case, &[]).unwrap();
        let plan = Plan::new(&scene).unwrap();
        let e = FluidError::External {
            side: "OpenFOAM",
            message: "fluidizeFoam was killed by SIGKILL; log.fluidizeFoam ends with: ...".into(),
        };
        let f = of_fluid(&e, &plan, None);
        assert_eq!(f.kind, "backend");
        assert!(!f.advice.contains("time_step"), "{}", f.advice);
        assert!(f.advice.contains("log"), "{}", f.advice);
    }
}
