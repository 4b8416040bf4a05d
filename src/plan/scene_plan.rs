//! The plan of one scene, [`Plan`]: everything the engine needs to run it, derived from a
//! validated scene room by room (materials, walls, DEM, fluid and coupling, output,
//! stability bounds, bodies and clumps).

use crate::particles::insert::clumps::insert_clumps;
use crate::particles::insert::groups::insert_groups;
use crate::particles::InitialParticles;
use crate::plan::checked;
use crate::plan::contact::contact_plan;
use crate::plan::coupling::CouplingPlan;
use crate::plan::dem::{dem_plan, DemPlan};
use crate::plan::effects::Effect;
use crate::plan::error::PlanError;
use crate::plan::fluid::{fluid_plan, FluidPlan};
use crate::plan::materials::{material_table, MaterialTable};
use crate::plan::output::OutputPlan;
use crate::plan::wall_start::check_start;
use crate::plan::walls::{walls, Wall};
use crate::scene::{FaceKind, MetricName, Scene};
use crate::vec3::{self, Vec3};
use std::path::PathBuf;

/// Everything the engine needs to run a scene.
#[derive(Debug, Clone)]
pub struct Plan {
    pub name: String,
    pub source: PathBuf,
    pub effects: Vec<Effect>,
    pub gravity: Vec3,
    pub domain_min: Vec3,
    pub domain_max: Vec3,
    pub periodic: [bool; 3],
    pub open: [[bool; 2]; 3],
    pub walls: Vec<Wall>,
    pub materials: MaterialTable,
    pub initial: InitialParticles,
    pub dem: DemPlan,
    pub output: OutputPlan,
    pub metrics: Vec<MetricName>,
    /// Whether the metrics need a look at every DEM step (single-collision metrics).
    pub observe_every_step: bool,
    pub warnings: Vec<String>,
    /// The fluid, when the scene has one.
    pub fluid: Option<FluidPlan>,
    /// The coupling, when the scene has a fluid and particles.
    pub coupling: Option<CouplingPlan>,
    /// Particles never move (no DEM stage runs).
    pub frozen: bool,
    /// What the run checks as it goes (speed bound, overlap), [`crate::stability`].
    pub stability: crate::stability::bounds::StabilityBounds,
    /// What happens to particles leaving through an open face.
    pub on_exit: crate::scene::OnExit,
    /// The large bodies (`[[bodies]]`): particle ids 0.. in the initial particles.
    pub bodies: Vec<crate::bodies::BodyPlan>,
    /// The rigid clumps (`[[clumps]]`): templates and bodies, members among the particles.
    pub clumps: crate::particles::insert::clumps::ClumpPlan,
}

impl Plan {
    /// Derives the plan of a validated scene (this inserts the particles).
    pub fn new(scene: &Scene) -> Result<Plan, PlanError> {
        let (bed, starts) = insert_groups(scene)?;
        let materials = material_table(scene);
        check_start(scene, &walls(scene, &materials), &bed, &starts)?;
        let (mut initial, left_out) =
            crate::bodies::with_bodies(scene, bed, |name| materials.index(name).unwrap_or(0));
        let clumps = insert_clumps(scene, &mut initial, &materials)?;
        let mut plan = Plan::with_particles(scene, initial)?;
        if !clumps.bodies.is_empty() {
            plan.effects.push(Effect::RigidClumps);
        }
        plan.clumps = clumps;
        if left_out > 0 {
            plan.warnings.push(format!(
                "{left_out} bed particles inserted inside a body were left out"
            ));
        }
        Ok(plan)
    }

    /// As [`Plan::new`] with already inserted particles (a restart).
    pub fn with_particles(scene: &Scene, initial: InitialParticles) -> Result<Plan, PlanError> {
        let file = scene.source.clone();
        if initial.is_empty() && scene.fluid.is_none() {
            return Err(PlanError::Empty { file });
        }
        let materials = material_table(scene);
        let walls = walls(scene, &materials);
        let faces = scene.domain.faces.by_axis();
        let periodic = [0, 1, 2].map(|a| faces[a][0] == FaceKind::Periodic);
        let open = [0, 1, 2].map(|a| [0, 1].map(|s| faces[a][s] == FaceKind::Open));
        let has_particles = !initial.is_empty();
        let frozen = has_particles && scene.dem.frozen;
        let moving = has_particles && !frozen;

        let mut effects = Vec::new();
        let mut warnings = Vec::new();
        if vec3::norm(scene.scene.gravity) > 0.0 {
            effects.push(Effect::Gravity);
        }
        let dem = if has_particles {
            dem_plan(
                scene,
                &initial,
                &materials,
                &walls,
                periodic,
                open,
                moving,
                &mut effects,
                &mut warnings,
            )?
        } else {
            DemPlan {
                dt: f64::NAN,
                steps: 0,
                limits: Vec::new(),
                fraction_of_limit: f64::NAN,
                skin: 0.0,
                threads: crate::plan::dem::threads(scene)?,
                contact: contact_plan(scene, false),
                impact_velocity: f64::NAN,
            }
        };
        if frozen {
            effects.push(Effect::FrozenParticles);
        }

        let (fluid, coupling) = match &scene.fluid {
            None => (None, None),
            Some(_) => {
                let (f, c) =
                    fluid_plan(scene, &initial, &dem, moving, &mut effects, &mut warnings)?;
                (Some(f), c)
            }
        };

        // The engine's step: DEM steps without a fluid, CFD steps with one.
        let master_dt = match &fluid {
            Some(f) => f.dt,
            None => dem.dt,
        };
        let sample_every =
            checked::every(scene, "output.interval", scene.output_interval(), master_dt)?;
        let checkpoint_every = match scene.output.checkpoint_interval {
            Some(c) => checked::every(scene, "output.checkpoint_interval", c, master_dt)?,
            None => 0,
        };
        let stability = crate::stability::bounds::plan_bounds(
            scene,
            &initial,
            &materials,
            &dem,
            fluid.as_ref(),
        );
        checked::speed(
            scene,
            "scene",
            format!("{:?}", scene.scene.name),
            &format!("the speed scale of the run ({})", stability.speed.detail),
            stability.speed.scale,
        )?;
        let observe_every_step = fluid.is_none()
            && scene.scene.metrics.iter().any(|m| {
                matches!(
                    m,
                    MetricName::Restitution
                        | MetricName::ContactTime
                        | MetricName::ImpactVelocity
                        | MetricName::RollingTime
                        | MetricName::EnergyDrift
                        | MetricName::BounceCount
                )
            });

        Ok(Plan {
            name: scene.scene.name.clone(),
            source: scene.source.clone(),
            effects,
            gravity: scene.scene.gravity,
            domain_min: scene.domain.min,
            domain_max: scene.domain.max,
            periodic,
            open,
            walls,
            materials,
            initial,
            dem,
            output: OutputPlan {
                sample_every,
                vtk: scene.output.vtk,
                csv: scene.output.csv,
                checkpoint_every,
            },
            metrics: scene.scene.metrics.clone(),
            observe_every_step,
            warnings,
            fluid,
            coupling,
            frozen,
            stability,
            on_exit: scene.domain.on_exit,
            bodies: crate::bodies::body_plans(scene),
            clumps: Default::default(),
        })
    }

    pub fn has(&self, effect: Effect) -> bool {
        self.effects.contains(&effect)
    }

    /// Effect names, for summary.json.
    pub fn effect_names(&self) -> Vec<String> {
        self.effects.iter().map(|e| e.name().to_string()).collect()
    }
}
