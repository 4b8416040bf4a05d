//! The plan: what a scene calls for and nothing more. From a validated [`Scene`] it derives
//! the list of effects, the contact property table, the walls, the DEM time step with the
//! stability limits that bound it (Rayleigh and Hertz or linear contact times), and the
//! output schedule. `fluidize check` prints it; the engine builds only its stages.

use crate::coupling::void_fraction::Spreading;
use crate::fluid::native::{Boundary, Formulation, NativeFluidConfig, TimeFunction};
use crate::grid::Grid;
use crate::particles::insert::insert_particles;
use crate::particles::InitialParticles;
use crate::scene::fluid::{
    BoundarySpec, DragLaw, ExchangeMode, FormulationName, InterpolationMethod, SolidRegion,
    TimeFunctionSpec, VoidFractionModel,
};
use crate::scene::names::FluidForceName;
use crate::scene::{
    AutoOr, ContactModel, FaceKind, Material, MetricName, RollingModel, Scene, SceneError, WallSpec,
};
use crate::vec3::{self, Vec3};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Largest DEM step as a fraction of the smallest contact time limit that the plan accepts.
/// DEM practice (design.md; LIGGGHTS warns likewise) is 10-20 % of the Rayleigh time.
pub const MAX_STEP_FRACTION: f64 = 0.2;
/// Above this fraction the plan warns.
pub const WARN_STEP_FRACTION: f64 = 0.1;
/// Coefficient of the Hertz contact duration, 2.87 (Johnson 1985, eq. 11.24: 2.868).
pub const HERTZ_TIME_COEFFICIENT: f64 = 2.87;

/// One effect a scene calls for. Effects not in the plan are never computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Effect {
    Gravity,
    NormalContact,
    TangentialFriction,
    RollingResistance,
    Rotation,
    Walls,
    Periodicity,
    OpenFaces,
    /// Particles that never move (a fixed bed): no DEM stage runs.
    FrozenParticles,
    /// The fluid side at all.
    Fluid,
    /// Drag on the particles.
    Drag,
    /// The pressure-gradient force on the particles.
    PressureGradientForce,
    /// Buoyancy on the particles.
    BuoyancyForce,
    /// The viscous force V_p div(tau) on the particles.
    ViscousForce,
    /// The virtual (added) mass force on the particles, sent back to the fluid.
    VirtualMassForce,
    /// Saffman-Mei shear lift on the particles, sent back to the fluid.
    LiftForce,
    /// The particles act back on the fluid (void fraction and momentum exchange).
    TwoWayCoupling,
    /// Rigid clumps of spheres (`[[clumps]]`).
    RigidClumps,
}

impl Effect {
    pub fn name(self) -> &'static str {
        match self {
            Effect::Gravity => "gravity",
            Effect::NormalContact => "normal_contact",
            Effect::TangentialFriction => "tangential_friction",
            Effect::RollingResistance => "rolling_resistance",
            Effect::Rotation => "rotation",
            Effect::Walls => "walls",
            Effect::Periodicity => "periodicity",
            Effect::OpenFaces => "open_faces",
            Effect::FrozenParticles => "frozen_particles",
            Effect::Fluid => "fluid",
            Effect::Drag => "drag",
            Effect::PressureGradientForce => "pressure_gradient_force",
            Effect::BuoyancyForce => "buoyancy_force",
            Effect::ViscousForce => "viscous_force",
            Effect::VirtualMassForce => "virtual_mass_force",
            Effect::LiftForce => "lift_force",
            Effect::TwoWayCoupling => "two_way_coupling",
            Effect::RigidClumps => "rigid_clumps",
        }
    }

    /// Why the plan includes this effect, for `fluidize check`.
    fn reason(self) -> &'static str {
        match self {
            Effect::Gravity => "scene.gravity is not zero",
            Effect::NormalContact => "the scene has particles",
            Effect::TangentialFriction => "a material or pair has friction > 0",
            Effect::RollingResistance => "contact.rolling is set and a rolling_friction > 0",
            Effect::Rotation => {
                "friction or rolling resistance can apply torques, or a particle starts spinning"
            }
            Effect::Walls => "a domain face is a wall, or [[walls]] are given",
            Effect::Periodicity => "a pair of domain faces is periodic",
            Effect::OpenFaces => "a domain face is open: particles leaving through it are removed",
            Effect::FrozenParticles => {
                "dem.frozen = true: the particles stay where they were inserted"
            }
            Effect::Fluid => "the scene has a [fluid]",
            Effect::Drag => "a fluid and particles: coupling.drag",
            Effect::PressureGradientForce => "coupling.forces lists pressure_gradient",
            Effect::BuoyancyForce => "coupling.forces lists buoyancy",
            Effect::ViscousForce => "coupling.forces lists viscous",
            Effect::VirtualMassForce => "coupling.forces lists virtual_mass",
            Effect::LiftForce => "coupling.forces lists lift",
            Effect::TwoWayCoupling => "coupling.two_way = true",
            Effect::RigidClumps => {
                "[[clumps]] are given: members contact as spheres, move as rigid bodies (their rotation is integrated whether or not `rotation` is listed)"
            }
        }
    }
}

/// Contact properties of one pair of materials (or a material and a wall).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairProperties {
    /// Effective Young's modulus E*, Pa: 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2.
    pub youngs_effective: f64,
    /// Effective shear modulus G*, Pa: 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2.
    pub shear_effective: f64,
    /// Restitution of the pair.
    pub restitution: f64,
    /// Damping factor beta = ln(e) / sqrt(ln(e)^2 + pi^2) (<= 0).
    pub beta: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Rolling friction coefficient.
    pub rolling_friction: f64,
}

/// The pair property table, `n x n` over the scene's materials (alphabetical order).
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialTable {
    pub names: Vec<String>,
    pub density: Vec<f64>,
    pub pairs: Vec<PairProperties>,
}

impl MaterialTable {
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Properties of the pair (a, b).
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairProperties {
        &self.pairs[a as usize * self.names.len() + b as usize]
    }
    pub fn index(&self, name: &str) -> Option<u16> {
        self.names.iter().position(|n| n == name).map(|i| i as u16)
    }
}

/// The damping factor beta of the Hertz and linear models from a restitution coefficient.
pub fn damping_beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// The effective moduli of two materials.
pub fn effective_moduli(a: &Material, b: &Material) -> (f64, f64) {
    let e = 1.0
        / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
            + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
    let g = 1.0
        / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus
            + 2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus);
    (e, g)
}

/// A wall the particles collide with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WallGeometry {
    /// Plane through `point` with unit `normal` pointing into the particle side.
    Plane { point: Vec3, normal: Vec3 },
    /// Inside of a cylinder: axis through `point` along unit `axis`, radius, m.
    Cylinder {
        point: Vec3,
        axis: Vec3,
        radius: f64,
    },
}

/// A wall with its material and where it came from (for messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub geometry: WallGeometry,
    pub material: u16,
    pub label: String,
}

/// One stability limit of the time step, with the numbers behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    pub name: &'static str,
    /// The limiting time, s.
    pub value: f64,
    /// The formula and the numbers that gave it.
    pub detail: String,
}

/// Contact model settings the kernels need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPlan {
    pub model: ContactModel,
    pub rolling: RollingModel,
    /// Linear model: a fixed normal stiffness, N/m (else LIGGGHTS's hooke formula).
    pub stiffness: Option<f64>,
    pub tangential_stiffness_ratio: f64,
    pub characteristic_velocity: f64,
    pub rolling_damping: f64,
}

/// The DEM part of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct DemPlan {
    /// Time step, s.
    pub dt: f64,
    /// Steps to run.
    pub steps: u64,
    /// The limits that bound dt.
    pub limits: Vec<Limit>,
    /// The fraction of the smallest limit dt is.
    pub fraction_of_limit: f64,
    /// Verlet skin, m.
    pub skin: f64,
    pub threads: usize,
    pub contact: ContactPlan,
    /// The impact speed used for the Hertz limit, m/s.
    pub impact_velocity: f64,
}

/// Output schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputPlan {
    /// DEM steps between samples (time series rows, VTK frames).
    pub sample_every: u64,
    pub vtk: bool,
    pub csv: bool,
    /// DEM steps between checkpoints (0: only at the end).
    pub checkpoint_every: u64,
}

/// The fluid part of the plan.
#[derive(Debug, Clone)]
pub struct FluidPlan {
    /// The native solver's configuration (grid, properties, boundaries, solid cells).
    pub config: NativeFluidConfig,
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

/// The coupling models the scene chose.
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingPlan {
    pub drag: DragLaw,
    pub spreading: Spreading,
    pub smoothing_length: f64,
    pub min_void_fraction: f64,
    pub interpolation: InterpolationMethod,
    pub forces: Vec<FluidForceName>,
    pub exchange: ExchangeMode,
    pub two_way: bool,
}

/// Most DEM steps per CFD step "auto" picks: CFD-DEM practice couples every 10-100 DEM
/// steps (CFDEMcoupling's tutorials), so that the void fraction and the drag follow the
/// particles.
pub const MAX_AUTO_COUPLING_INTERVAL: u64 = 100;
/// Largest Courant number accepted for the CFD step (PISO is accurate below 1).
pub const MAX_CFL: f64 = 1.0;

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
    pub stability: crate::stability::StabilityBounds,
    /// What happens to particles leaving through an open face.
    pub on_exit: crate::scene::OnExit,
    /// The large bodies (`[[bodies]]`): particle ids 0.. in the initial particles.
    pub bodies: Vec<crate::bodies::BodyPlan>,
    /// The rigid clumps (`[[clumps]]`): templates and bodies, members among the particles.
    pub clumps: crate::particles::native::clump::ClumpPlan,
}

/// What makes a valid scene unrunnable: a step beyond the stable limit. Exit code 2.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(
        "{}: key `dem.time_step` = {dt:e}: above the stable limit: {fraction:.3} of the {limit} ({value:.4e} s, {detail}); at most {max:.2} of it is stable, i.e. dem.time_step <= {allowed:.4e} s, or use \"auto\"",
        file.display()
    )]
    StepTooLarge {
        file: PathBuf,
        dt: f64,
        fraction: f64,
        limit: &'static str,
        value: f64,
        detail: String,
        max: f64,
        allowed: f64,
    },
    #[error("{}: the scene has no particles and no fluid: nothing to simulate", file.display())]
    Empty { file: PathBuf },
    /// A fluid or coupling setting that cannot run, with the numbers.
    #[error("{}: key `{key}` = {value}: {reason}", file.display())]
    Fluid {
        file: PathBuf,
        key: &'static str,
        value: String,
        reason: String,
    },
}

impl Plan {
    /// Derives the plan of a validated scene (this inserts the particles).
    pub fn new(scene: &Scene) -> Result<Plan, PlanError> {
        let bed = insert_particles(scene)?;
        let materials = material_table(scene);
        let (mut initial, left_out) =
            crate::bodies::with_bodies(scene, bed, |name| materials.index(name).unwrap_or(0));
        let clumps = crate::particles::native::clump::insert(scene, &mut initial, &materials)?;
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
                threads: 1,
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
        let sample_every = ((scene.output_interval() / master_dt).round() as u64).max(1);
        let checkpoint_every = scene
            .output
            .checkpoint_interval
            .map(|c| ((c / master_dt).round() as u64).max(1))
            .unwrap_or(0);
        let stability =
            crate::stability::plan_bounds(scene, &initial, &materials, &dem, fluid.as_ref());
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

    /// The plan as `fluidize check` prints it.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "scene `{}` ({})", self.name, self.source.display());
        let _ = writeln!(
            s,
            "particles: {} in {} material(s); walls: {}",
            self.initial.len(),
            self.materials.len(),
            self.walls.len()
        );
        let _ = writeln!(s, "effects:");
        for e in &self.effects {
            let _ = writeln!(s, "  {:<20} {}", e.name(), e.reason());
        }
        let absent: Vec<&str> = ALL_EFFECTS
            .iter()
            .filter(|e| !self.effects.contains(e))
            .map(|e| e.name())
            .collect();
        if !absent.is_empty() {
            let _ = writeln!(s, "not computed: {}", absent.join(", "));
        }
        let c = &self.dem.contact;
        let _ = writeln!(s, "contact model: {}, rolling: {}", c.model, c.rolling);
        let _ = writeln!(s, "time step limits:");
        for l in &self.dem.limits {
            let _ = writeln!(s, "  {:<26} {:.4e} s   {}", l.name, l.value, l.detail);
        }
        if self.initial.is_empty() {
            let _ = writeln!(s, "DEM: no particles");
        } else if self.frozen {
            let _ = writeln!(s, "DEM: particles frozen, no DEM step is computed");
        } else {
            let steps = match &self.fluid {
                Some(f) => f.steps * f.dem_steps_per_cfd,
                None => self.dem.steps,
            };
            let _ = writeln!(
                s,
                "DEM step: {:.4e} s = {:.3} of the smallest limit (refused above {:.2}); {} steps",
                self.dem.dt, self.dem.fraction_of_limit, MAX_STEP_FRACTION, steps
            );
        }
        let _ = writeln!(
            s,
            "neighbour skin: {:.3e} m; threads: {}",
            self.dem.skin, self.dem.threads
        );
        if let Some(f) = &self.fluid {
            let g = &f.config.grid;
            let _ = writeln!(
                s,
                "fluid: {} x {} x {} cells of {:.3e} x {:.3e} x {:.3e} m, rho = {} kg/m3, mu = {} Pa s, formulation {:?}",
                g.cells[0], g.cells[1], g.cells[2], g.spacing[0], g.spacing[1], g.spacing[2],
                f.config.density, f.config.viscosity, f.config.formulation
            );
            if !f.config.solid.is_empty() {
                let solid = f.config.solid.iter().filter(|x| **x).count();
                let open = &f.config.open_fraction;
                let cut = open.iter().filter(|o| **o > 0.0 && **o < 1.0).count();
                let volume: f64 = open.iter().sum::<f64>() * g.cell_volume();
                let _ = writeln!(
                    s,
                    "fluid.solid: {solid} solid cells; {cut} fluid cells cut by the solid boundary (open share {:.3} to {:.3}); open volume {volume:.4e} m3",
                    open.iter().filter(|o| **o > 0.0).cloned().fold(f64::INFINITY, f64::min),
                    open.iter().filter(|o| **o < 1.0 && **o > 0.0).cloned().fold(0.0, f64::max),
                );
            }
            let _ = writeln!(s, "fluid and coupling limits:");
            for l in &f.limits {
                let _ = writeln!(s, "  {:<26} {:.4e}   {}", l.name, l.value, l.detail);
            }
            let cfl = if f.reference_speed > 0.0 {
                f.reference_speed * f.dt / g.spacing.iter().cloned().fold(f64::INFINITY, f64::min)
            } else {
                0.0
            };
            let _ = writeln!(
                s,
                "CFD step: {:.4e} s (Courant {:.3} at {:.4} m/s; refused above {MAX_CFL}); {} steps; {} DEM steps per CFD step",
                f.dt, cfl, f.reference_speed, f.steps, f.dem_steps_per_cfd
            );
        }
        if let Some(c) = &self.coupling {
            let forces: Vec<&str> = c.forces.iter().map(|f| f.name()).collect();
            let _ = writeln!(
                s,
                "coupling: drag {}, void fraction {} (min {}, smoothing {} m), interpolation {}, forces [{}], exchange {}, two-way {}",
                c.drag,
                c.spreading.model(),
                c.min_void_fraction,
                c.smoothing_length,
                c.interpolation,
                forces.join(", "),
                c.exchange,
                c.two_way
            );
        }
        s.push_str(&crate::bodies::report(
            &self.bodies,
            self.coupling.is_some(),
        ));
        s.push_str(&crate::particles::native::clump::report(&self.clumps));
        if !self.metrics.is_empty() {
            let names: Vec<&str> = self.metrics.iter().map(|m| m.name()).collect();
            let _ = writeln!(s, "metrics: {}", names.join(", "));
        }
        s.push_str(&self.stability.report());
        if self.warnings.is_empty() {
            let _ = writeln!(s, "warnings: none");
        } else {
            for w in &self.warnings {
                let _ = writeln!(s, "warning: {w}");
            }
        }
        s
    }
}

/// The contact settings of the kernels.
fn contact_plan(scene: &Scene, any_rolling: bool) -> ContactPlan {
    ContactPlan {
        model: scene.contact.model,
        rolling: if any_rolling {
            scene.contact.rolling
        } else {
            RollingModel::None
        },
        stiffness: scene.contact.stiffness,
        tangential_stiffness_ratio: scene.contact.tangential_stiffness_ratio,
        characteristic_velocity: scene.contact.characteristic_velocity,
        rolling_damping: scene.contact.rolling_damping,
    }
}

/// The radii of the bed particles (those after the bodies), or of all particles when there
/// is no bed.
fn bed_radii<'a>(scene: &Scene, initial: &'a InitialParticles) -> &'a [f64] {
    let nb = scene.bodies.len().min(initial.len());
    if initial.len() > nb {
        &initial.radius[nb..]
    } else {
        &initial.radius
    }
}

/// The DEM effects, limits and step of a scene with particles.
#[allow(clippy::too_many_arguments)]
fn dem_plan(
    scene: &Scene,
    initial: &InitialParticles,
    materials: &MaterialTable,
    walls: &[Wall],
    periodic: [bool; 3],
    open: [[bool; 2]; 3],
    moving: bool,
    effects: &mut Vec<Effect>,
    warnings: &mut Vec<String>,
) -> Result<DemPlan, PlanError> {
    let any_friction = materials.pairs.iter().any(|p| p.friction > 0.0);
    let any_rolling = scene.contact.rolling != RollingModel::None
        && materials.pairs.iter().any(|p| p.rolling_friction > 0.0);
    let spinning = initial
        .angular_velocity
        .iter()
        .any(|w| vec3::norm(*w) > 0.0);

    if moving {
        effects.push(Effect::NormalContact);
    }
    if moving && any_friction {
        effects.push(Effect::TangentialFriction);
    }
    if moving && any_rolling {
        effects.push(Effect::RollingResistance);
    }
    if moving && (any_friction || any_rolling || spinning) {
        effects.push(Effect::Rotation);
    }
    if moving && !walls.is_empty() {
        effects.push(Effect::Walls);
    }
    if moving && periodic.iter().any(|p| *p) {
        effects.push(Effect::Periodicity);
    }
    if moving && open.iter().flatten().any(|o| *o) {
        effects.push(Effect::OpenFaces);
    }

    if scene.contact.rolling != RollingModel::None && !any_rolling {
        warnings.push(format!(
                "contact.rolling = \"{}\" but every rolling_friction is 0: no rolling resistance is computed",
                scene.contact.rolling
            ));
    }

    let contact = contact_plan(scene, any_rolling);
    let impact_velocity = match scene.dem.impact_velocity {
        AutoOr::Value(v) => v,
        AutoOr::Auto => {
            let g = vec3::norm(scene.scene.gravity);
            let extent = vec3::norm(vec3::sub(scene.domain.max, scene.domain.min));
            let fall = (2.0 * g * extent).sqrt();
            let initial_speed = initial
                .velocity
                .iter()
                .map(|v| vec3::norm(*v))
                .fold(0.0, f64::max);
            fall.max(initial_speed).max(1e-3)
        }
    };
    let limits = time_limits(scene, initial, materials, walls, &contact, impact_velocity);
    let smallest = limits
        .iter()
        .min_by(|a, b| a.value.total_cmp(&b.value))
        .expect("a contact time limit exists when particles do")
        .clone();
    let dt = match scene.dem.time_step {
        AutoOr::Auto => scene.dem.auto_fraction * smallest.value,
        AutoOr::Value(dt) => dt,
    };
    let fraction = dt / smallest.value;
    if fraction > MAX_STEP_FRACTION * (1.0 + 1e-12) && scene.dem.allow_unstable_step {
        warnings.push(format!(
            "dem.time_step = {dt:.4e} s is {fraction:.3} of the {} ({:.4e} s), above the stable {MAX_STEP_FRACTION:.2}, run anyway because dem.allow_unstable_step = true: the run-time checks will stop it if it diverges",
            smallest.name, smallest.value
        ));
    } else if fraction > MAX_STEP_FRACTION * (1.0 + 1e-12) {
        return Err(PlanError::StepTooLarge {
            file: scene.source.clone(),
            dt,
            fraction,
            limit: smallest.name,
            value: smallest.value,
            detail: smallest.detail.clone(),
            max: MAX_STEP_FRACTION,
            allowed: MAX_STEP_FRACTION * smallest.value,
        });
    }
    if fraction > WARN_STEP_FRACTION * (1.0 + 1e-12)
        && fraction <= MAX_STEP_FRACTION * (1.0 + 1e-12)
    {
        warnings.push(format!(
                "dem.time_step = {dt:.4e} s is {fraction:.3} of the {} ({:.4e} s): stable, but contacts are resolved by few steps; {:.2} or less is usual",
                smallest.name, smallest.value, WARN_STEP_FRACTION
            ));
    }
    let steps = (scene.scene.duration / dt).round().max(1.0) as u64;
    // The skin is a fraction of the largest *bed* particle: one of a large body's diameter
    // would make every bead's neighbour list huge.
    let r_max = bed_radii(scene, initial)
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    let skin = scene.dem.skin * 2.0 * r_max;
    let threads = if scene.dem.threads == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        scene.dem.threads
    };

    Ok(DemPlan {
        dt,
        steps,
        limits,
        fraction_of_limit: fraction,
        skin,
        threads,
        contact,
        impact_velocity,
    })
}

/// The fluid (and coupling) part of the plan: the native solver's configuration, the CFD
/// step with the limits that bound it, and the coupling interval.
fn fluid_plan(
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
    let mut config = NativeFluidConfig::new(grid.clone(), density, viscosity);
    config.formulation = match f.formulation {
        FormulationName::A => Formulation::A,
        FormulationName::B => Formulation::B,
    };
    config.convection = f.convection;
    config.gravity = scene.scene.gravity;
    config.initial_velocity = f.initial_velocity;
    config.piso_correctors = f.correctors;
    config.pressure_tolerance = f.pressure_tolerance;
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
    effects.push(Effect::Fluid);

    // Limits of the CFD step.
    let dx_min = grid.spacing.iter().cloned().fold(f64::INFINITY, f64::min);
    let reference_speed = inlet_speed.max(vec3::norm(f.initial_velocity));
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
    let has_particles = !initial.is_empty();
    let coupling = if has_particles {
        let c = scene.coupling.clone().unwrap_or_default();
        // Particle response time (Stokes) of the smallest particle.
        let d_min = 2.0 * initial.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        // The bed's largest particle (bodies have their own models): none without a bed.
        let d_max = if scene.bodies.len() >= initial.len() {
            0.0
        } else {
            2.0 * bed_radii(scene, initial)
                .iter()
                .cloned()
                .fold(0.0, f64::max)
        };
        let rho_p_min = initial
            .material
            .iter()
            .map(|m| {
                scene
                    .materials
                    .values()
                    .nth(*m as usize)
                    .map(|mm| mm.density)
                    .unwrap_or(f64::NAN)
            })
            .fold(f64::INFINITY, f64::min);
        let tau_p = rho_p_min * d_min * d_min / (18.0 * viscosity);
        limits.push(Limit {
            name: "particle response time",
            value: tau_p,
            detail: format!(
                "rho_p d^2 / (18 mu), d = {d_min:.4e} m, rho_p = {rho_p_min} kg/m3 (Stokes); the drag is implicit in the DEM, so it bounds accuracy, not stability"
            ),
        });
        let cell_per_d = dx_min / d_max;
        let spreading = Spreading::new(c.void_fraction, c.gaussian_sigma.unwrap_or(0.5 * d_max));
        match c.void_fraction {
            VoidFractionModel::BigParticle if d_max / dx_min < 8.0 => warnings.push(format!(
                "coupling.void_fraction = \"big_particle\" needs about 8 cells per particle diameter; the largest particle spans {:.2} cells",
                d_max / dx_min
            )),
            VoidFractionModel::Centre | VoidFractionModel::Divided if cell_per_d < 2.0 && c.smoothing_length == 0.0 => {
                warnings.push(format!(
                    "the cells ({dx_min:.3e} m) are {cell_per_d:.2} particle diameters ({d_max:.3e} m): centre and divided void fractions need cells of at least ~2 diameters; use big_particle, trilinear or smoothing_length"
                ))
            }
            _ => {}
        }
        limits.push(Limit {
            name: "cells per particle",
            value: cell_per_d,
            detail: format!(
                "cell size / largest diameter = {dx_min:.4e} / {d_max:.4e} (void fraction model {})",
                c.void_fraction
            ),
        });
        for force in &c.forces {
            match force {
                FluidForceName::PressureGradient => effects.push(Effect::PressureGradientForce),
                FluidForceName::Buoyancy => effects.push(Effect::BuoyancyForce),
                FluidForceName::Viscous => effects.push(Effect::ViscousForce),
                FluidForceName::VirtualMass => effects.push(Effect::VirtualMassForce),
                FluidForceName::Lift => effects.push(Effect::LiftForce),
            }
        }
        effects.push(Effect::Drag);
        if c.two_way {
            effects.push(Effect::TwoWayCoupling);
        }
        Some((
            CouplingPlan {
                drag: c.drag,
                spreading,
                smoothing_length: c.smoothing_length,
                min_void_fraction: c.min_void_fraction,
                interpolation: c.interpolation,
                forces: c.forces.clone(),
                exchange: c.exchange,
                two_way: c.two_way,
            },
            tau_p,
            c.interval,
        ))
    } else {
        None
    };

    // The CFD step.
    let duration = scene.scene.duration;
    let (dt, dem_steps_per_cfd) = if moving {
        let dt_dem = dem.dt;
        let interval = coupling.as_ref().map(|c| c.2).unwrap_or(AutoOr::Auto);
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
                let tau = coupling.as_ref().map(|c| c.1).unwrap_or(f64::INFINITY);
                let target = (f.cfl * cfl_limit).min(0.1 * tau).min(duration / 50.0);
                ((target / dt_dem).floor() as u64).clamp(1, MAX_AUTO_COUPLING_INTERVAL)
            }
        };
        (n as f64 * dt_dem, n)
    } else {
        let dt = match f.time_step {
            AutoOr::Value(dt) => dt,
            AutoOr::Auto => {
                let tau = coupling.as_ref().map(|c| c.1).unwrap_or(f64::INFINITY);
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
    if let Some((c, _, _)) = &coupling {
        crate::stability::explicit_exchange_check(
            scene,
            initial,
            &grid,
            c,
            dt,
            reference_speed,
            warnings,
        )?;
    }
    let steps = (duration / dt).round().max(1.0) as u64;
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
        coupling.map(|c| c.0),
    ))
}

/// Whether the point lies in the solid region (a cell is solid when its centre does).
fn region_contains(r: &SolidRegion, x: Vec3) -> bool {
    match r {
        SolidRegion::Box { min, max } => (0..3).all(|k| x[k] >= min[k] && x[k] <= max[k]),
        SolidRegion::OutsideCylinder {
            point,
            axis,
            radius,
        } => radial_distance(x, *point, *axis) > *radius,
    }
}

/// Distance of `x` from the line through `point` along `axis`, m.
fn radial_distance(x: Vec3, point: Vec3, axis: Vec3) -> f64 {
    vec3::norm(vec3::from_axis(x, point, vec3::normalize(axis)))
}

/// Whether the region's boundary may pass within `reach` of `x` (a cheap, conservative
/// test: only the cells it selects are sampled).
fn region_boundary_near(r: &SolidRegion, x: Vec3, reach: f64) -> bool {
    match r {
        SolidRegion::Box { min, max } => {
            let inside_grown = (0..3).all(|k| x[k] >= min[k] - reach && x[k] <= max[k] + reach);
            let inside_shrunk = (0..3).all(|k| x[k] >= min[k] + reach && x[k] <= max[k] - reach);
            inside_grown && !inside_shrunk
        }
        SolidRegion::OutsideCylinder {
            point,
            axis,
            radius,
        } => (radial_distance(x, *point, *axis) - radius).abs() <= reach,
    }
}

/// Sub-cell samples per axis for [`open_fractions`]: the fraction is exact to about
/// 1 / (2 n) of the cut length, 2 % of a cell here, well below the void fraction's own
/// resolution of one particle per cell.
pub const OPEN_FRACTION_SAMPLES: usize = 16;

/// The share of each cell's volume outside every solid region: 0 for solid cells, 1 for
/// cells no region boundary comes near, else the share of an n x n x n sub-grid of sample
/// points (cell-centred) outside every region. Without it a box grid in a round pipe lets
/// the fluid flow through the part of the wall cells beyond the pipe wall, a bypass free
/// of particles that robs the bed of drag (cases/triplets_pipe.toml).
pub fn open_fractions(grid: &Grid, regions: &[SolidRegion], solid: &[bool]) -> Vec<f64> {
    let n = OPEN_FRACTION_SAMPLES;
    let h = grid.spacing;
    let reach = 0.5 * vec3::norm(h);
    (0..grid.len())
        .map(|c| {
            if solid[c] {
                return 0.0;
            }
            let x0 = grid.centre(grid.ijk(c));
            if !regions.iter().any(|r| region_boundary_near(r, x0, reach)) {
                return 1.0;
            }
            let mut open = 0usize;
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let f = |m: usize, a: usize| ((m as f64 + 0.5) / n as f64 - 0.5) * h[a];
                        let x = [x0[0] + f(i, 0), x0[1] + f(j, 1), x0[2] + f(k, 2)];
                        if !regions.iter().any(|r| region_contains(r, x)) {
                            open += 1;
                        }
                    }
                }
            }
            open as f64 / (n * n * n) as f64
        })
        .collect()
}

/// Every effect, in report order.
pub const ALL_EFFECTS: [Effect; 18] = [
    Effect::Gravity,
    Effect::NormalContact,
    Effect::TangentialFriction,
    Effect::RollingResistance,
    Effect::Rotation,
    Effect::Walls,
    Effect::Periodicity,
    Effect::OpenFaces,
    Effect::FrozenParticles,
    Effect::Fluid,
    Effect::Drag,
    Effect::PressureGradientForce,
    Effect::BuoyancyForce,
    Effect::ViscousForce,
    Effect::VirtualMassForce,
    Effect::LiftForce,
    Effect::TwoWayCoupling,
    Effect::RigidClumps,
];

fn material_table(scene: &Scene) -> MaterialTable {
    let names: Vec<String> = scene.materials.keys().cloned().collect();
    let mats: Vec<&Material> = scene.materials.values().collect();
    let n = names.len();
    let mut pairs = Vec::with_capacity(n * n);
    for a in 0..n {
        for b in 0..n {
            let (ma, mb) = (mats[a], mats[b]);
            let over = scene.material_pairs.iter().find(|p| {
                (p.materials[0] == names[a] && p.materials[1] == names[b])
                    || (p.materials[0] == names[b] && p.materials[1] == names[a])
            });
            let restitution = over
                .and_then(|p| p.restitution)
                .unwrap_or(0.5 * (ma.restitution + mb.restitution));
            let friction = over
                .and_then(|p| p.friction)
                .unwrap_or(0.5 * (ma.friction + mb.friction));
            let rolling_friction = over
                .and_then(|p| p.rolling_friction)
                .unwrap_or(0.5 * (ma.rolling_friction + mb.rolling_friction));
            let (e, g) = effective_moduli(ma, mb);
            pairs.push(PairProperties {
                youngs_effective: e,
                shear_effective: g,
                restitution,
                beta: damping_beta(restitution),
                friction,
                rolling_friction,
            });
        }
    }
    MaterialTable {
        names,
        density: mats.iter().map(|m| m.density).collect(),
        pairs,
    }
}

fn walls(scene: &Scene, materials: &MaterialTable) -> Vec<Wall> {
    let wall_material = materials.index(scene.wall_material()).unwrap_or(0);
    let mut walls = Vec::new();
    let faces = scene.domain.faces.by_axis();
    let axis_names = ["x", "y", "z"];
    for (axis, sides) in faces.iter().enumerate() {
        for (side, kind) in sides.iter().enumerate() {
            if *kind != FaceKind::Wall {
                continue;
            }
            let mut normal = [0.0; 3];
            normal[axis] = if side == 0 { 1.0 } else { -1.0 };
            let point = if side == 0 {
                scene.domain.min
            } else {
                scene.domain.max
            };
            walls.push(Wall {
                geometry: WallGeometry::Plane { point, normal },
                material: wall_material,
                label: format!(
                    "domain.faces.{}_{}",
                    axis_names[axis],
                    if side == 0 { "min" } else { "max" }
                ),
            });
        }
    }
    for (i, w) in scene.walls.iter().enumerate() {
        let (geometry, material) = match w {
            WallSpec::Plane {
                point,
                normal,
                material,
            } => (
                WallGeometry::Plane {
                    point: *point,
                    normal: vec3::normalize(*normal),
                },
                material,
            ),
            WallSpec::Cylinder {
                point,
                axis,
                radius,
                material,
            } => (
                WallGeometry::Cylinder {
                    point: *point,
                    axis: vec3::normalize(*axis),
                    radius: *radius,
                },
                material,
            ),
        };
        let material = material
            .as_deref()
            .and_then(|m| materials.index(m))
            .unwrap_or(wall_material);
        walls.push(Wall {
            geometry,
            material,
            label: format!("walls.{i}"),
        });
    }
    walls
}

/// Rayleigh time of a sphere, s: t_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766)
/// (Li, Xu & Thornton 2005; as used by LIGGGHTS and EDEM).
pub fn rayleigh_time(radius: f64, density: f64, youngs: f64, poisson: f64) -> f64 {
    let shear = youngs / (2.0 * (1.0 + poisson));
    std::f64::consts::PI * radius * (density / shear).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Hertz contact duration of an elastic impact, s: t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5)
/// (Johnson 1985, Contact Mechanics, sec. 11.4).
pub fn hertz_contact_time(m_eff: f64, r_eff: f64, e_eff: f64, impact_velocity: f64) -> f64 {
    HERTZ_TIME_COEFFICIENT * (m_eff * m_eff / (r_eff * e_eff * e_eff * impact_velocity)).powf(0.2)
}

/// Normal stiffness of LIGGGHTS's `model hooke`, N/m:
/// k_n = 16/15 sqrt(R*) E* (15 m* V^2 / (16 sqrt(R*) E*))^(1/5), V the characteristic velocity.
pub fn hooke_stiffness(m_eff: f64, r_eff: f64, e_eff: f64, characteristic_velocity: f64) -> f64 {
    let s = r_eff.sqrt();
    16.0 / 15.0
        * s
        * e_eff
        * (15.0 * m_eff * characteristic_velocity * characteristic_velocity / (16.0 * s * e_eff))
            .powf(0.2)
}

/// Damped contact duration of the linear spring-dashpot, s: pi / (omega_0 sqrt(1 - zeta^2)).
pub fn linear_contact_time(stiffness: f64, m_eff: f64, restitution: f64) -> f64 {
    let b = damping_beta(restitution);
    let zeta = -b; // zeta = -ln e / sqrt(ln^2 e + pi^2)
    std::f64::consts::PI / ((stiffness / m_eff).sqrt() * (1.0 - zeta * zeta).sqrt())
}

fn time_limits(
    scene: &Scene,
    initial: &InitialParticles,
    materials: &MaterialTable,
    walls: &[Wall],
    contact: &ContactPlan,
    impact_velocity: f64,
) -> Vec<Limit> {
    let mats: Vec<&Material> = scene.materials.values().collect();
    // Smallest radius of each material present.
    let mut r_min = vec![f64::INFINITY; mats.len()];
    for (r, m) in initial.radius.iter().zip(&initial.material) {
        r_min[*m as usize] = r_min[*m as usize].min(*r);
    }
    let present: Vec<usize> = (0..mats.len()).filter(|m| r_min[*m].is_finite()).collect();
    let mut limits = Vec::new();

    // Rayleigh: the smallest over the materials present.
    let ray = present
        .iter()
        .map(|&m| {
            let t = rayleigh_time(
                r_min[m],
                mats[m].density,
                mats[m].youngs_modulus,
                mats[m].poisson_ratio,
            );
            (t, m)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("particles present");
    let mr = mats[ray.1];
    // The Rayleigh time bounds elastic waves in Hertzian spheres; a linear spring's own
    // contact time is what bounds the linear model.
    if contact.model == ContactModel::Hertz {
        limits.push(Limit {
        name: "Rayleigh time",
        value: ray.0,
        detail: format!(
            "pi R sqrt(rho/G)/(0.1631 nu + 0.8766), R = {:.4e} m, rho = {} kg/m3, G = {:.4e} Pa, nu = {} ({})",
            r_min[ray.1],
            mr.density,
            mr.youngs_modulus / (2.0 * (1.0 + mr.poisson_ratio)),
            mr.poisson_ratio,
            materials.names[ray.1]
        ),
        });
    }

    // Contact durations over every pair present, particle-particle and particle-wall.
    let mass = |m: usize| mats[m].density * 4.0 / 3.0 * std::f64::consts::PI * r_min[m].powi(3);
    let mut candidates: Vec<(f64, f64, u16, u16, &str)> = Vec::new(); // (m*, R*, a, b, what)
    for &a in &present {
        for &b in &present {
            if b < a {
                continue;
            }
            let (ma, mb) = (mass(a), mass(b));
            let (ra, rb) = (r_min[a], r_min[b]);
            candidates.push((
                ma * mb / (ma + mb),
                ra * rb / (ra + rb),
                a as u16,
                b as u16,
                "particle-particle",
            ));
        }
        let mut wall_mats: Vec<u16> = walls.iter().map(|w| w.material).collect();
        wall_mats.sort();
        wall_mats.dedup();
        for w in wall_mats {
            candidates.push((mass(a), r_min[a], a as u16, w, "particle-wall"));
        }
    }
    let mut best: Option<Limit> = None;
    for (m_eff, r_eff, a, b, what) in candidates {
        let p = materials.pair(a, b);
        let (value, detail, name) = match contact.model {
            ContactModel::Hertz => (
                hertz_contact_time(m_eff, r_eff, p.youngs_effective, impact_velocity),
                format!(
                    "2.87 (m*^2/(R* E*^2 v))^(1/5), m* = {m_eff:.4e} kg, R* = {r_eff:.4e} m, E* = {:.4e} Pa, v = {impact_velocity:.4} m/s ({what}, {}-{})",
                    p.youngs_effective, materials.names[a as usize], materials.names[b as usize]
                ),
                "Hertz contact time",
            ),
            ContactModel::Linear => {
                let k = contact.stiffness.unwrap_or_else(|| {
                    hooke_stiffness(m_eff, r_eff, p.youngs_effective, contact.characteristic_velocity)
                });
                (
                    linear_contact_time(k, m_eff, p.restitution),
                    format!(
                        "pi/(sqrt(k/m*) sqrt(1-zeta^2)), k = {k:.4e} N/m, m* = {m_eff:.4e} kg, e = {} ({what}, {}-{})",
                        p.restitution, materials.names[a as usize], materials.names[b as usize]
                    ),
                    "linear contact time",
                )
            }
        };
        if best.as_ref().is_none_or(|l| value < l.value) {
            best = Some(Limit {
                name,
                value,
                detail,
            });
        }
    }
    if let Some(l) = best {
        limits.push(l);
    }
    limits
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_fractions_of_a_round_pipe_sum_to_its_section() {
        // A 25.4 mm pipe on 5 x 5 x 2 cells (the triplet case's cross-section): the open
        // shares of the fluid cells sum to the pipe's area inside them. The pipe's area in
        // the four solid corner cells is what they miss; sampled independently here on a
        // fine lattice. Counting sub-grid points is exact but for the ~250 sub-squares the
        // circle crosses per layer, each off by at most half its area (s^2 / 2, s = h / 16)
        // with signs that vary: about sqrt(250) s^2 / 2 = 8e-7 m^2 in all; allowed 3 times
        // that, 0.5 % of the pipe's area (the fine lattice's own error is 50 times less).
        let r = 0.0127;
        let grid = Grid::new([-r, -r, 0.0], [r, r, 0.01], [5, 5, 2], [false; 3]);
        let pipe = [SolidRegion::OutsideCylinder {
            point: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            radius: r,
        }];
        let solid: Vec<bool> = (0..grid.len())
            .map(|c| region_contains(&pipe[0], grid.centre(grid.ijk(c))))
            .collect();
        assert_eq!(solid.iter().filter(|s| **s).count(), 8);
        let open = open_fractions(&grid, &pipe, &solid);
        let a = grid.spacing[0] * grid.spacing[1];
        let layer: f64 = (0..25).map(|c| open[c] * a).sum();
        let m = 1000;
        let h = 2.0 * r / m as f64;
        let mut corners = 0.0;
        for j in 0..m {
            for i in 0..m {
                let x = [-r + (i as f64 + 0.5) * h, -r + (j as f64 + 0.5) * h, 0.0];
                let c = grid.locate(x).unwrap().0 as usize;
                if x[0].hypot(x[1]) <= r && solid[c] {
                    corners += h * h;
                }
            }
        }
        let pipe_area = std::f64::consts::PI * r * r;
        assert!(
            (layer + corners - pipe_area).abs() < 0.005 * pipe_area,
            "{layer} + {corners} vs {pipe_area}"
        );
        // Interior cells are whole, solid ones closed, cut ones in between.
        assert_eq!(open[grid.index(2, 2, 0)], 1.0);
        assert!(open.iter().zip(&solid).all(|(o, s)| !*s || *o == 0.0));
        assert!(open[grid.index(1, 0, 0)] > 0.5 && open[grid.index(1, 0, 0)] < 1.0);
    }

    #[test]
    fn beta_limits() {
        assert_eq!(damping_beta(1.0), 0.0);
        assert!(damping_beta(0.5) < 0.0);
        // e -> 0: beta -> -1.
        assert!((damping_beta(1e-12) + 1.0).abs() < 0.01);
    }

    #[test]
    fn linear_contact_time_undamped_is_half_period() {
        let t = linear_contact_time(100.0, 1.0, 1.0);
        assert!((t - std::f64::consts::PI / 10.0).abs() < 1e-15);
    }

    #[test]
    fn rayleigh_time_of_glass() {
        // R = 1.5 mm, rho 2500, E 1e7, nu 0.3: G = 3.846e6, sqrt(rho/G) = 0.025495,
        // pi R sqrt = 1.2015e-4, / 0.92553 = 1.2982e-4 s.
        let t = rayleigh_time(1.5e-3, 2500.0, 1e7, 0.3);
        assert!((t - 1.2982e-4).abs() / 1.2982e-4 < 1e-3, "{t}");
    }
}
