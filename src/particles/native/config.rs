//! The fixed configuration of the native DEM, taken from the plan once: step, gravity, the
//! effects that select the kernels, contact settings and material table (with the Hertz
//! factors precomputed per pair), walls, periodic and open faces, skin, threads and the
//! run-time bounds.

use crate::particles::native::contact::HertzPair;
use crate::particles::native::periodicity::Periodicity;
use crate::plan::contact::ContactPlan;
use crate::plan::effects::Effect;
use crate::plan::materials::MaterialTable;
use crate::plan::scene_plan::Plan;
use crate::plan::walls::Wall;
use crate::scene::RollingModel;
use crate::vec3::{self, Vec3};

/// The fixed configuration of the native DEM, from the plan.
#[derive(Debug, Clone)]
pub struct Config {
    pub dt: f64,
    pub gravity: Vec3,
    pub has_gravity: bool,
    pub friction: bool,
    pub rotation: bool,
    pub rolling: RollingModel,
    pub contact: ContactPlan,
    pub materials: MaterialTable,
    /// Precomputed Hertz factors per material pair (same layout as `materials.pairs`).
    pub hertz: Vec<HertzPair>,
    pub walls: Vec<Wall>,
    pub periodicity: Periodicity,
    pub open: [[bool; 2]; 3],
    pub any_open: bool,
    pub domain_min: Vec3,
    pub domain_max: Vec3,
    pub skin: f64,
    pub threads: usize,
    /// The plan's speed bound, m/s, and where it comes from ([`crate::stability`]).
    pub speed_bound: f64,
    pub speed_source: String,
    /// Stop (instead of removing) when a particle leaves through an open face.
    pub exit_is_error: bool,
    /// Overlap, as a fraction of the smaller radius, the run stops at (the plan's
    /// [`crate::plan::limits::OVERLAP_LIMIT`], carried by its stability bounds).
    pub overlap_limit: f64,
}

impl Config {
    pub fn new(plan: &Plan) -> Config {
        Config {
            dt: plan.dem.dt,
            gravity: plan.gravity,
            has_gravity: plan.has(Effect::Gravity),
            friction: plan.has(Effect::TangentialFriction),
            rotation: plan.has(Effect::Rotation),
            rolling: plan.dem.contact.rolling,
            contact: plan.dem.contact,
            materials: plan.materials.clone(),
            hertz: plan.materials.pairs.iter().map(HertzPair::new).collect(),
            walls: plan.walls.clone(),
            periodicity: Periodicity {
                periodic: plan.periodic,
                min: plan.domain_min,
                length: vec3::sub(plan.domain_max, plan.domain_min),
            },
            open: plan.open,
            any_open: plan.has(Effect::OpenFaces),
            domain_min: plan.domain_min,
            domain_max: plan.domain_max,
            skin: plan.dem.skin,
            threads: plan.dem.threads.max(1),
            speed_bound: plan.stability.speed.value,
            speed_source: plan.stability.speed.detail.clone(),
            exit_is_error: plan.on_exit == crate::scene::OnExit::Error,
            overlap_limit: plan.stability.overlap_fraction,
        }
    }
}
