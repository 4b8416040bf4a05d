//! The scene: serde types for one TOML scene file, its defaults, and its loading
//! (`--set` overrides, then validation). SI units everywhere. Nothing downstream
//! re-validates what [`load`] accepted.
//!
//! Every default lives in this file, next to the key it belongs to (the `default_*`
//! functions and `#[serde(default)]`), so that docs/scene-format.md's table and the code agree.

pub mod bodies;
pub mod clump;
pub mod error;
pub mod fluid;
pub mod input_file;
pub mod names;
pub mod overrides;
pub mod study;
pub mod validate;

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use error::SceneError;
pub use names::{
    ContactModel, DiameterDistributionKind, FaceKind, MetricName, OnExit, Placement, RollingModel,
};

/// Three components of a vector in SI units.
pub type Vec3 = [f64; 3];

/// A whole scene file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub scene: SceneHeader,
    pub domain: Domain,
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Materials by name (none needed by a fluid-only scene).
    #[serde(default)]
    pub materials: std::collections::BTreeMap<String, Material>,
    /// Optional per-pair overrides of the mixing rules.
    #[serde(default)]
    pub material_pairs: Vec<MaterialPair>,
    #[serde(default)]
    pub particles: Vec<ParticleGroup>,
    /// Large spheres among the particles (`[[bodies]]`, [`bodies::BodySpec`]).
    #[serde(default)]
    pub bodies: Vec<bodies::BodySpec>,
    /// Rigid clumps of spheres (`[[clumps]]`, [`clump::ClumpSpec`]).
    #[serde(default)]
    pub clumps: Vec<clump::ClumpSpec>,
    #[serde(default)]
    pub contact: ContactSpec,
    #[serde(default)]
    pub dem: DemSpec,
    #[serde(default)]
    pub output: OutputSpec,
    /// The fluid; without it the scene is DEM only.
    #[serde(default)]
    pub fluid: Option<fluid::FluidSpec>,
    /// The coupling models (used when there is a fluid and particles).
    #[serde(default)]
    pub coupling: Option<fluid::CouplingSpec>,
    /// The case's default study for `fluidize study` (what to vary, metric, reference).
    #[serde(default)]
    pub study: Option<study::StudySpec>,
    /// Where the scene came from (not part of the file).
    #[serde(skip)]
    pub source: PathBuf,
}

/// `[scene]`: name, duration, gravity and the metrics to report.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneHeader {
    /// Used for the default output directory `out/<name>`.
    pub name: String,
    /// Simulated time, s. Must be positive.
    pub duration: f64,
    /// Gravitational acceleration, m/s^2. Default [0, 0, -9.81].
    #[serde(default = "default_gravity")]
    pub gravity: Vec3,
    /// Metrics written to summary.json (`fluidize check` lists the valid names).
    #[serde(default)]
    pub metrics: Vec<MetricName>,
}

/// Standard gravity, m/s^2 (CGPM 1901).
pub const STANDARD_GRAVITY: f64 = 9.80665;

fn default_gravity() -> Vec3 {
    [0.0, 0.0, -9.81]
}

/// `[domain]`: the bounding box and what each of its six faces is.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner, m.
    pub min: Vec3,
    /// Upper corner, m.
    pub max: Vec3,
    #[serde(default)]
    pub faces: Faces,
    /// Material of the box faces that are walls (and default for `[[walls]]`).
    /// Default: the first material in alphabetical order.
    #[serde(default)]
    pub wall_material: Option<String>,
    /// What happens to a particle leaving through an open face: `remove` (default: removed
    /// and counted) or `error` (the run stops, naming the particle).
    #[serde(default)]
    pub on_exit: OnExit,
}

/// The kind of each box face. Default: all walls. Periodic faces come in pairs.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Faces {
    #[serde(default)]
    pub x_min: FaceKind,
    #[serde(default)]
    pub x_max: FaceKind,
    #[serde(default)]
    pub y_min: FaceKind,
    #[serde(default)]
    pub y_max: FaceKind,
    #[serde(default)]
    pub z_min: FaceKind,
    #[serde(default)]
    pub z_max: FaceKind,
}

impl Default for Faces {
    fn default() -> Self {
        Faces {
            x_min: FaceKind::Wall,
            x_max: FaceKind::Wall,
            y_min: FaceKind::Wall,
            y_max: FaceKind::Wall,
            z_min: FaceKind::Wall,
            z_max: FaceKind::Wall,
        }
    }
}

impl Faces {
    /// Faces as `[[min, max]; 3]` per axis.
    pub fn by_axis(&self) -> [[FaceKind; 2]; 3] {
        [
            [self.x_min, self.x_max],
            [self.y_min, self.y_max],
            [self.z_min, self.z_max],
        ]
    }
}

/// `[[walls]]`: an extra wall, a plane or a cylinder (inside of a pipe).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallSpec {
    /// An infinite plane through `point`; particles live on the side `normal` points to.
    Plane {
        point: Vec3,
        normal: Vec3,
        #[serde(default)]
        material: Option<String>,
    },
    /// The inside of an infinite cylinder: axis through `point` along `axis`, radius, m.
    Cylinder {
        point: Vec3,
        axis: Vec3,
        radius: f64,
        #[serde(default)]
        material: Option<String>,
    },
}

/// `[materials.NAME]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// kg/m^3, > 0.
    pub density: f64,
    /// Young's modulus, Pa, > 0.
    pub youngs_modulus: f64,
    /// In (-1, 0.5).
    pub poisson_ratio: f64,
    /// Coefficient of restitution, in (0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient, >= 0. Default 0 (frictionless).
    #[serde(default)]
    pub friction: f64,
    /// Rolling friction coefficient (dimensionless), >= 0. Default 0.
    #[serde(default)]
    pub rolling_friction: f64,
}

/// `[[material_pairs]]`: contact properties of one pair of materials. Without an
/// entry, a pair uses the arithmetic mean of the two materials' values.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialPair {
    pub materials: [String; 2],
    #[serde(default)]
    pub restitution: Option<f64>,
    #[serde(default)]
    pub friction: Option<f64>,
    #[serde(default)]
    pub rolling_friction: Option<f64>,
}

/// `[[particles]]`: one insertion group.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleGroup {
    pub material: String,
    /// Number of particles (ignored with `file`, which gives its own rows).
    #[serde(default)]
    pub count: usize,
    /// A number (m), or a size distribution table. Required unless `file` is given.
    #[serde(default)]
    pub diameter: Option<Diameter>,
    /// Insertion region. Default: the whole domain.
    #[serde(default)]
    pub region: Option<Region>,
    #[serde(default)]
    pub placement: Placement,
    /// Seed of the random placement and size draw. Default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Initial velocity, m/s. Default zero.
    #[serde(default)]
    pub velocity: Vec3,
    /// Initial angular velocity, rad/s. Default zero.
    #[serde(default)]
    pub angular_velocity: Vec3,
    /// A CSV file of particles (columns `x,y,z,diameter` and optionally
    /// `vx,vy,vz`), relative to the scene file.
    #[serde(default)]
    pub file: Option<PathBuf>,
}

fn default_seed() -> u64 {
    1
}

/// A diameter: one value or a distribution.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Diameter {
    Fixed(f64),
    Distribution(DiameterDistribution),
}

/// By hand rather than `untagged`, whose error ("data did not match any variant") names
/// neither the wrong type nor the bad key inside a distribution table.
impl<'de> Deserialize<'de> for Diameter {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Diameter;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a diameter in m (a number) or a distribution table such as \
                     { distribution = \"uniform\", min = 0.001, max = 0.002 }",
                )
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Diameter, E> {
                Ok(Diameter::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Diameter, E> {
                Ok(Diameter::Fixed(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Diameter, E> {
                Ok(Diameter::Fixed(v as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Diameter, A::Error> {
                DiameterDistribution::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(Diameter::Distribution)
            }
        }
        d.deserialize_any(V)
    }
}

/// A size distribution: `uniform` (min, max), `normal` (mean, std, truncated at min, max)
/// or `discrete` (values, weights).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DiameterDistribution {
    pub distribution: DiameterDistributionKind,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
    #[serde(default)]
    pub mean: Option<f64>,
    #[serde(default)]
    pub std: Option<f64>,
    #[serde(default)]
    pub values: Vec<f64>,
    #[serde(default)]
    pub weights: Vec<f64>,
}

/// An axis-aligned box region, m.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Region {
    pub min: Vec3,
    pub max: Vec3,
}

/// `[contact]`: the contact force model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// `hertz` (Hertz-Mindlin, default) or `linear` (spring-dashpot).
    #[serde(default)]
    pub model: ContactModel,
    /// `none` (default), `constant_torque` or `epsd`.
    #[serde(default)]
    pub rolling: RollingModel,
    /// Linear model: normal stiffness, N/m. Default: derived from Young's modulus and
    /// `characteristic_velocity` as LIGGGHTS's `model hooke` does.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Linear model: tangential over normal stiffness. Default 1 (as LIGGGHTS hooke).
    #[serde(default = "default_tangential_stiffness_ratio")]
    pub tangential_stiffness_ratio: f64,
    /// Linear model without `stiffness`: the impact speed the stiffness is designed for, m/s.
    #[serde(default = "default_characteristic_velocity")]
    pub characteristic_velocity: f64,
    /// EPSD rolling model: viscous damping ratio of the rolling spring, in [0, 1]. Default 0.
    #[serde(default)]
    pub rolling_damping: f64,
}

fn default_tangential_stiffness_ratio() -> f64 {
    1.0
}
fn default_characteristic_velocity() -> f64 {
    1.0
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            model: ContactModel::default(),
            rolling: RollingModel::default(),
            stiffness: None,
            tangential_stiffness_ratio: default_tangential_stiffness_ratio(),
            characteristic_velocity: default_characteristic_velocity(),
            rolling_damping: 0.0,
        }
    }
}

/// A number, or the word `"auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AutoOr {
    #[default]
    Auto,
    Value(f64),
}

impl Serialize for AutoOr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            AutoOr::Auto => s.serialize_str("auto"),
            AutoOr::Value(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for AutoOr {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = AutoOr;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or \"auto\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<AutoOr, E> {
                if v == "auto" {
                    Ok(AutoOr::Auto)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// `[dem]`: time stepping and neighbour search of the DEM side.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DemSpec {
    /// DEM time step, s, or "auto" (`auto_fraction` of the smallest contact time limit).
    #[serde(default)]
    pub time_step: AutoOr,
    /// Fraction of the smallest limit used by `time_step = "auto"`. Default 0.1; at most 0.2.
    #[serde(default = "default_auto_fraction")]
    pub auto_fraction: f64,
    /// Highest impact speed expected, m/s, for the Hertz time limit. Default "auto": the
    /// largest initial speed or the free-fall speed over the domain height, whichever is larger.
    #[serde(default)]
    pub impact_velocity: AutoOr,
    /// Verlet skin as a fraction of the largest bed particle diameter (`[[bodies]]` left
    /// out). Default 0.1.
    #[serde(default = "default_skin")]
    pub skin: f64,
    /// Worker threads; 0 means all cores. Default 1.
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// Particles stay where they were inserted (a fixed bed): no DEM step is computed.
    /// Default false.
    #[serde(default)]
    pub frozen: bool,
    /// Run a `time_step` above the stable limit anyway (the plan warns instead of refusing;
    /// the run-time checks then stop a diverging run with a diagnosis). Default false.
    #[serde(default)]
    pub allow_unstable_step: bool,
}

fn default_auto_fraction() -> f64 {
    0.1
}
fn default_skin() -> f64 {
    0.1
}
fn default_threads() -> usize {
    1
}

impl Default for DemSpec {
    fn default() -> Self {
        DemSpec {
            time_step: AutoOr::Auto,
            auto_fraction: default_auto_fraction(),
            impact_velocity: AutoOr::Auto,
            skin: default_skin(),
            threads: default_threads(),
            frozen: false,
            allow_unstable_step: false,
        }
    }
}

/// `[output]`: what is written, and how often.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Simulated time between samples of the time series and VTK frames, s.
    /// Default: duration / 100.
    #[serde(default)]
    pub interval: Option<f64>,
    /// Write particle VTK files (`vtk/particles_NNNNNN.vtp` and `particles.pvd`). Default false.
    #[serde(default)]
    pub vtk: bool,
    /// Write `timeseries.csv` and `timeseries.svg`. Default true.
    #[serde(default = "default_true")]
    pub csv: bool,
    /// Simulated time between checkpoints, s. Default: none (only one at the end).
    #[serde(default)]
    pub checkpoint_interval: Option<f64>,
}

fn default_true() -> bool {
    true
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            interval: None,
            vtk: false,
            csv: true,
            checkpoint_interval: None,
        }
    }
}

/// Reads, overrides and validates a scene file.
///
/// `overrides` are `KEY=VALUE` strings (dotted TOML path, TOML value) applied before
/// deserialisation, as `fluidize run --set` passes them.
pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, SceneError> {
    let text = input_file::read_text(path, input_file::MAX_SCENE_BYTES).map_err(|reason| {
        SceneError::Unreadable {
            file: path.to_path_buf(),
            reason,
        }
    })?;
    from_str(&text, path, overrides)
}

/// As [`load`], from text; `path` is used in messages and to resolve relative files.
pub fn from_str(text: &str, path: &Path, overrides: &[String]) -> Result<Scene, SceneError> {
    let mut value: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| SceneError::Syntax {
            file: path.to_path_buf(),
            message: e.to_string(),
        })?;
    for o in overrides {
        overrides::apply(&mut value, o).map_err(|e| e.in_file(path))?;
    }
    let mut scene: Scene = serde_path_to_error::deserialize(toml::Value::Table(value)).map_err(
        |e: serde_path_to_error::Error<toml::de::Error>| SceneError::Invalid {
            file: path.to_path_buf(),
            key: dotted(e.path()),
            message: e.inner().message().to_string(),
        },
    )?;
    scene.source = path.to_path_buf();
    validate::validate(&scene)?;
    Ok(scene)
}

/// A serde path in the scene's own dotted form (`particles.0.diameter`), as `--set` and
/// the validation errors write it.
fn dotted(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let parts: Vec<String> = path
        .iter()
        .map(|s| match s {
            Segment::Seq { index } => index.to_string(),
            Segment::Map { key } => key.clone(),
            Segment::Enum { variant } => variant.clone(),
            Segment::Unknown => "?".into(),
        })
        .collect();
    if parts.is_empty() {
        "(top level)".into()
    } else {
        parts.join(".")
    }
}

impl Scene {
    /// Directory that relative paths in the scene are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.source
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// Name of the box wall material (explicit or the first material).
    pub fn wall_material(&self) -> &str {
        match &self.domain.wall_material {
            Some(m) => m,
            None => self
                .materials
                .keys()
                .next()
                .map(String::as_str)
                .unwrap_or(""),
        }
    }

    /// The output sampling interval, s.
    pub fn output_interval(&self) -> f64 {
        self.output.interval.unwrap_or(self.scene.duration / 100.0)
    }
}
