//! The fluid part of the plan: the native solver's configuration (grid, properties,
//! boundaries, solid cells and their open shares), the CFD step with the limits that bound
//! it (refused above [`MAX_CFL`]), and the coupling interval.

use crate::fluid::boundary::{Boundary, TimeFunction};
use crate::fluid::spec::{FluidSpec, Formulation};
use crate::grid::Grid;
use crate::particles::InitialParticles;
use crate::plan::checked;
use crate::plan::coupling::{coupling_plan, CouplingPlan, MAX_AUTO_COUPLING_INTERVAL};
use crate::plan::dem::DemPlan;
use crate::plan::effects::Effect;
use crate::plan::error::PlanError;
use crate::plan::limits::Limit;
use crate::plan::solid_regions::{open_fractions, region_contains};
use crate::scene::fluid::{BoundarySpec, FormulationName, TimeFunctionSpec};
use crate::scene::validate::{number, vector};
use crate::scene::{AutoOr, FaceKind, Scene};
use crate::vec3;

/// The fluid part of the plan.
#[derive(Debug, Clone)]
pub struct FluidPlan {
    /// The native solver's configuration (grid, properties, boundaries, solid cells).
    pub config: FluidSpec,
    /// CFD step, s (a whole number of DEM steps when particles move).
    pub dt: f64,
    /// CFD steps to run.
    pub steps: u64,
    /// DEM steps per CFD step (0 when no particle moves).
    pub dem_steps_per_cfd: u64,
    /// The limits that bound the CFD step and the coupling, with their numbers.
    pub limits: Vec<Limit>,
    /// The speed the CFL limit is computed from, m/s.
    pub reference_speed: f64,
    /// `fluid.openfoam_case` resolved against the scene's folder: an OpenFOAM case whose
    /// own mesh is the fluid (`--fluid openfoam` only).
    pub openfoam_case: Option<std::path::PathBuf>,
}

/// Largest Courant number accepted for the CFD step (PISO is accurate below 1).
pub const MAX_CFL: f64 = 1.0;

/// The fluid (and coupling) part of the plan: the native solver's configuration, the CFD
/// step with the limits that bound it, and the coupling interval.
pub fn fluid_plan(
    scene: &Scene,
    initial: &InitialParticles,
    dem: &DemPlan,
    moving: bool,
    effects: &mut Vec<Effect>,
    warnings: &mut Vec<String>,
) -> Result<(FluidPlan, Option<CouplingPlan>), PlanError> {
    let file = scene.source.clone();
    let f = scene
        .fluid
        .as_ref()
        .expect("fluid_plan is called for scenes with a fluid");
    // Validation guarantees these are present and positive.
    let density = f.density.unwrap_or(f64::NAN);
    let viscosity = f.viscosity.unwrap_or(f64::NAN);
    let faces = scene.domain.faces.by_axis();
    let periodic = [0, 1, 2].map(|a| faces[a][0] == FaceKind::Periodic);
    let grid = Grid::new(scene.domain.min, scene.domain.max, f.cells, periodic);
    let mut config = FluidSpec::new(grid.clone(), density, viscosity);
    config.formulation = match f.formulation {
        FormulationName::A => Formulation::A,
        FormulationName::B => Formulation::B,
    };
    config.convection = f.convection;
    config.gravity = scene.scene.gravity;
    config.initial_velocity = f.initial_velocity;
    config.piso_correctors = f.correctors;
    config.pressure_tolerance = f.pressure_tolerance;
    // The run's one thread count (`dem.threads`, `--threads`), checked by the DEM plan.
    config.threads = dem.threads;
    let mut inlet_speed: f64 = 0.0;
    for (a, sides) in f.boundaries.by_axis().iter().enumerate() {
        for (side, (_, spec)) in sides.iter().enumerate() {
            let b = match spec {
                None if periodic[a] => Boundary::Periodic,
                None => Boundary::NoSlip,
                Some(BoundarySpec::Periodic) => Boundary::Periodic,
                Some(BoundarySpec::NoSlip) => Boundary::NoSlip,
                Some(BoundarySpec::Slip) => Boundary::Slip,
                Some(BoundarySpec::PressureOutlet { pressure }) => {
                    Boundary::PressureOutlet(*pressure)
                }
                Some(BoundarySpec::VelocityInlet { velocity, function }) => {
                    let speed = match function {
                        None => TimeFunction::Constant(1.0),
                        Some(TimeFunctionSpec::Constant { value }) => {
                            TimeFunction::Constant(*value)
                        }
                        Some(TimeFunctionSpec::Ramp { from, to, duration }) => TimeFunction::Ramp {
                            from: *from,
                            to: *to,
                            duration: *duration,
                        },
                        Some(TimeFunctionSpec::Table { points }) => {
                            TimeFunction::Table(points.iter().map(|p| (p[0], p[1])).collect())
                        }
                        Some(TimeFunctionSpec::Pulsed { a, b, frequency }) => {
                            TimeFunction::Pulsed {
                                a: *a,
                                b: *b,
                                f: *frequency,
                            }
                        }
                    };
                    inlet_speed = inlet_speed.max(vec3::norm(*velocity) * speed.max_abs());
                    Boundary::VelocityInlet {
                        direction: *velocity,
                        speed,
                    }
                }
            };
            config.boundaries[a][side] = b;
        }
    }
    effects.push(Effect::Fluid);

    // Limits of the CFD step.
    let dx_min = grid.spacing.iter().cloned().fold(f64::INFINITY, f64::min);
    let reference_speed = inlet_speed.max(vec3::norm(f.initial_velocity));
    let (speed_key, speed_value) = if vec3::norm(f.initial_velocity) >= inlet_speed {
        ("fluid.initial_velocity", vector(f.initial_velocity))
    } else {
        (
            "fluid.boundaries",
            format!("an inlet of {} m/s", number(inlet_speed)),
        )
    };
    checked::speed(
        scene,
        speed_key,
        speed_value.clone(),
        "the fluid's reference speed (largest inlet or initial)",
        reference_speed,
    )?;
    let mut limits = Vec::new();
    let cfl_limit = if reference_speed > 0.0 {
        dx_min / reference_speed
    } else {
        f64::INFINITY
    };
    limits.push(Limit {
        name: "CFL (Courant 1)",
        value: cfl_limit,
        detail: format!(
            "dx / U, dx = {dx_min:.4e} m, U = {reference_speed:.4} m/s (largest inlet or initial speed)"
        ),
    });
    let viscous = density * dx_min * dx_min / (6.0 * viscosity);
    limits.push(Limit {
        name: "viscous (explicit)",
        value: viscous,
        detail: format!(
            "rho dx^2 / (6 mu) = {viscous:.4e} s; not binding: the viscous term is implicit"
        ),
    });
    let coupling = if initial.is_empty() {
        None
    } else {
        Some(coupling_plan(
            scene,
            initial,
            viscosity,
            dx_min,
            &mut limits,
            effects,
            warnings,
        )?)
    };

    // The CFD step.
    let duration = scene.scene.duration;
    let (dt, dem_steps_per_cfd) = if moving {
        let dt_dem = dem.dt;
        let interval = coupling
            .as_ref()
            .map(|c| c.interval)
            .unwrap_or(AutoOr::Auto);
        let n = match (f.time_step, interval) {
            (_, AutoOr::Value(n)) => {
                let n = n as u64;
                if let AutoOr::Value(dt) = f.time_step {
                    if (dt - n as f64 * dt_dem).abs() > 1e-9 * dt {
                        return Err(PlanError::Fluid {
                            file,
                            key: "fluid.time_step",
                            value: format!("{dt:e}"),
                            reason: format!(
                                "coupling.interval = {n} DEM steps of {dt_dem:.6e} s makes a CFD step of {:.6e} s; give one of the two",
                                n as f64 * dt_dem
                            ),
                        });
                    }
                }
                n
            }
            (AutoOr::Value(dt), AutoOr::Auto) => {
                let ratio = dt / dt_dem;
                if (ratio - ratio.round()).abs() > 1e-6 * ratio || ratio.round() < 1.0 {
                    return Err(PlanError::Fluid {
                        file,
                        key: "fluid.time_step",
                        value: format!("{dt:e}"),
                        reason: format!(
                            "the CFD step must be a whole number of DEM steps ({dt_dem:.6e} s); it is {ratio:.4} of them: use {:.6e} s or {:.6e} s",
                            ratio.floor().max(1.0) * dt_dem,
                            ratio.ceil() * dt_dem
                        ),
                    });
                }
                ratio.round() as u64
            }
            (AutoOr::Auto, AutoOr::Auto) => {
                let tau = coupling
                    .as_ref()
                    .map(|c| c.particle_response_time)
                    .unwrap_or(f64::INFINITY);
                let target = (f.cfl * cfl_limit).min(0.1 * tau).min(duration / 50.0);
                ((target / dt_dem).floor() as u64).clamp(1, MAX_AUTO_COUPLING_INTERVAL)
            }
        };
        (n as f64 * dt_dem, n)
    } else {
        let dt = match f.time_step {
            AutoOr::Value(dt) => dt,
            AutoOr::Auto => {
                let tau = coupling
                    .as_ref()
                    .map(|c| c.particle_response_time)
                    .unwrap_or(f64::INFINITY);
                (f.cfl * cfl_limit).min(0.1 * tau).min(duration / 50.0)
            }
        };
        (dt, 0)
    };
    let cfl = dt / cfl_limit;
    if cfl > MAX_CFL * (1.0 + 1e-12) {
        let (key, value, fix) = if matches!(f.time_step, AutoOr::Value(_)) || dem_steps_per_cfd == 0
        {
            (
                "fluid.time_step",
                format!("{dt:e} s"),
                format!("dt <= {:.4e} s", MAX_CFL * cfl_limit),
            )
        } else if MAX_CFL * cfl_limit < dem.dt {
            // Not even one DEM step per CFD step is short enough: the speed is to blame,
            // not the interval.
            (
                speed_key,
                speed_value,
                format!(
                    "even one DEM step of {:.6e} s per CFD step is too long at this speed \
                     (dt <= {:.4e} s would be needed): lower the speed, or coarsen the cells",
                    dem.dt,
                    MAX_CFL * cfl_limit
                ),
            )
        } else {
            (
                "coupling.interval",
                dem_steps_per_cfd.to_string(),
                format!(
                    "at most {} DEM steps of {:.6e} s per CFD step (dt <= {:.4e} s)",
                    (MAX_CFL * cfl_limit / dem.dt).floor(),
                    dem.dt,
                    MAX_CFL * cfl_limit
                ),
            )
        };
        return Err(PlanError::Fluid {
            file,
            key,
            value,
            reason: format!(
                "the CFD step of {dt:.4e} s breaks the CFL limit: Courant number {cfl:.3} = U dt / dx with U = {reference_speed:.4} m/s, dx = {dx_min:.4e} m; at most {MAX_CFL} is accepted: {fix}"
            ),
        });
    }
    if let Some(c) = &coupling {
        crate::stability::explicit_exchange::explicit_exchange_check(
            scene,
            initial,
            &grid,
            &c.plan,
            dt,
            reference_speed,
            warnings,
        )?;
    }
    let (key, value) = match f.time_step {
        AutoOr::Value(v) => ("fluid.time_step", number(v)),
        AutoOr::Auto => ("scene.duration", number(duration)),
    };
    let steps = checked::step_count(scene, key, value.clone(), "CFD steps", duration, dt)?;
    if let Some(total) = steps.checked_mul(dem_steps_per_cfd) {
        checked::step_count(
            scene,
            key,
            value,
            "DEM steps",
            duration,
            duration / total as f64,
        )?;
    } else {
        checked::step_count(scene, key, value, "DEM steps", f64::INFINITY, 1.0)?;
    }
    // After every check above: the solid cells and the open shares cost a pass over the
    // grid (and samples in every cut cell), which a refused scene should not wait for.
    if !f.solid.is_empty() {
        let solid: Vec<bool> = (0..grid.len())
            .map(|c| {
                let x = grid.centre(grid.ijk(c));
                f.solid.iter().any(|r| region_contains(r, x))
            })
            .collect();
        // The share of each cell open to the flow, 1 to 0 (cut cells at the boundary): the
        // coupling multiplies the void fraction the fluid sees by it and inlets deliver
        // over it, so that the part of a cut cell beyond the wall carries no flow.
        config.open_fraction = open_fractions(&grid, &f.solid, &solid);
        config.solid = solid;
    }
    Ok((
        FluidPlan {
            config,
            dt,
            steps,
            dem_steps_per_cfd,
            limits,
            reference_speed,
            openfoam_case: f.openfoam_case.as_ref().map(|c| scene.base_dir().join(c)),
        },
        coupling.map(|c| c.plan),
    ))
}
