//! The DEM part of the plan: the effects of a scene with particles, the impact speed and
//! the DEM step with the limits that bound it (refused above [`MAX_STEP_FRACTION`] of the
//! smallest), the step count (through [`checked`]), the Verlet skin and the threads (at most
//! [`machine::max_threads`]).

use crate::machine;
use crate::particles::InitialParticles;
use crate::plan::checked;
use crate::plan::contact::{contact_plan, ContactPlan};
use crate::plan::effects::Effect;
use crate::plan::error::PlanError;
use crate::plan::limits::{contact_time_limits, Limit, MAX_STEP_FRACTION, WARN_STEP_FRACTION};
use crate::plan::materials::MaterialTable;
use crate::plan::walls::Wall;
use crate::scene::validate::number;
use crate::scene::{AutoOr, RollingModel, Scene};
use crate::vec3;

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

/// The radii of the bed particles (those after the bodies), or of all particles when there
/// is no bed.
pub fn bed_radii<'a>(scene: &Scene, initial: &'a InitialParticles) -> &'a [f64] {
    let nb = scene.bodies.len().min(initial.len());
    if initial.len() > nb {
        &initial.radius[nb..]
    } else {
        &initial.radius
    }
}

/// The DEM effects, limits and step of a scene with particles.
#[allow(clippy::too_many_arguments)]
pub fn dem_plan(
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
        AutoOr::Value(v) => checked::speed(
            scene,
            "dem.impact_velocity",
            number(v),
            "the impact speed",
            v,
        )?,
        AutoOr::Auto => {
            let g = vec3::norm(scene.scene.gravity);
            let extent = vec3::norm(vec3::sub(scene.domain.max, scene.domain.min));
            let fall = (2.0 * g * extent).sqrt();
            let (key, value) = checked::fall_key(scene);
            checked::speed(
                scene,
                key,
                value,
                "free fall over the domain, sqrt(2 |g| L)",
                fall,
            )?;
            let initial_speed = initial
                .velocity
                .iter()
                .map(|v| vec3::norm(*v))
                .fold(0.0, f64::max);
            let (key, value) = checked::fastest_group(scene);
            checked::speed(
                scene,
                &key,
                value,
                "the largest initial particle speed",
                initial_speed,
            )?;
            fall.max(initial_speed).max(1e-3)
        }
    };
    let limits = contact_time_limits(scene, initial, materials, walls, &contact, impact_velocity);
    let step_value = match scene.dem.time_step {
        AutoOr::Auto => "\"auto\"".to_string(),
        AutoOr::Value(dt) => number(dt),
    };
    for limit in &limits {
        checked::check_limit(scene, "dem.time_step", step_value.clone(), limit)?;
    }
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
    let (key, value, what) = match scene.dem.time_step {
        AutoOr::Auto => (
            "scene.duration",
            number(scene.scene.duration),
            format!(
                "DEM steps (dem.time_step = \"auto\": {} of the {}, {})",
                scene.dem.auto_fraction, smallest.name, smallest.detail
            ),
        ),
        AutoOr::Value(_) => ("dem.time_step", step_value, "DEM steps".to_string()),
    };
    let steps = checked::step_count(scene, key, value, &what, scene.scene.duration, dt)?;
    // The skin is a fraction of the largest *bed* particle: one of a large body's diameter
    // would make every bead's neighbour list huge.
    let r_max = bed_radii(scene, initial)
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    let skin = scene.dem.skin * 2.0 * r_max;
    let threads = threads(scene)?;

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

/// The run's thread count (`dem.threads`, `--threads`; 0: one per core), at most
/// [`machine::max_threads`]: the DEM's and the native fluid's.
pub fn threads(scene: &Scene) -> Result<usize, PlanError> {
    Ok(match scene.dem.threads {
        0 => machine::cores(),
        n if n > machine::max_threads() => {
            return Err(checked::refuse(
                scene,
                "dem.threads",
                n.to_string(),
                format!(
                    "this machine has {} cores; at most {} threads ({} per core) are accepted, \
                     0 for one per core",
                    machine::cores(),
                    machine::max_threads(),
                    machine::THREADS_PER_CORE
                ),
            ))
        }
        n => n,
    })
}
