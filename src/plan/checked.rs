//! Checked conversions of the plan's derived numbers: every step count, sample interval and
//! stability time goes through here, so that none saturates (`1e300 as u64`), wraps or is
//! NaN. A number out of range is refused with the number it would take ([`PlanError::Derived`]).

use crate::plan::error::PlanError;
use crate::plan::limits::Limit;
use crate::scene::validate::number;
use crate::scene::Scene;

/// The most steps (DEM or CFD) a run may take: 10^12, over a day at the fastest step this
/// engine takes (one particle, about 0.1 us per step); beyond it a run cannot finish.
pub const MAX_STEPS: u64 = 1_000_000_000_000;

/// The refusal of `key` = `value` for `reason`.
pub fn refuse(
    scene: &Scene,
    key: impl Into<String>,
    value: impl Into<String>,
    reason: String,
) -> PlanError {
    PlanError::Derived {
        file: scene.source.clone(),
        key: key.into(),
        value: value.into(),
        reason,
    }
}

/// `total / step` rounded, at least 1, as a step count: refused (naming `key` = `value`)
/// when not finite or above [`MAX_STEPS`]. `what` names the steps ("DEM steps").
pub fn step_count(
    scene: &Scene,
    key: &str,
    value: String,
    what: &str,
    total: f64,
    step: f64,
) -> Result<u64, PlanError> {
    let ratio = (total / step).round().max(1.0);
    if ratio.is_finite() && ratio <= MAX_STEPS as f64 {
        return Ok(ratio as u64);
    }
    Err(refuse(
        scene,
        key,
        value,
        format!(
            "the run would take {ratio:.4e} {what} of {step:.4e} s over {} s, more than the \
             {MAX_STEPS:e} a run can take; lengthen the step or shorten scene.duration",
            number(total)
        ),
    ))
}

/// `interval / step` rounded, at least 1, as a count of steps between two events (samples,
/// checkpoints): refused when not finite or above [`MAX_STEPS`] (a count beyond the run's
/// own steps is accepted: the event never comes).
pub fn every(scene: &Scene, key: &str, interval: f64, step: f64) -> Result<u64, PlanError> {
    let ratio = (interval / step).round().max(1.0);
    if ratio.is_finite() && ratio <= MAX_STEPS as f64 {
        return Ok(ratio as u64);
    }
    Err(refuse(
        scene,
        key,
        number(interval),
        format!(
            "it is {ratio:.4e} steps of {step:.4e} s, more than the {MAX_STEPS:e} a run can take; \
             give an interval of at most scene.duration"
        ),
    ))
}

/// Refuses a stability limit that is not a positive finite time (an underflowed mass, a
/// modulus that overflows), naming it with the numbers behind it.
pub fn check_limit(
    scene: &Scene,
    key: &str,
    value: String,
    limit: &Limit,
) -> Result<(), PlanError> {
    if limit.value.is_finite() && limit.value > 0.0 {
        return Ok(());
    }
    Err(refuse(
        scene,
        key,
        value,
        format!(
            "the {} evaluates to {} s ({}): not a positive finite time, so no step can be sized \
             from it; the densities, moduli, diameters or speeds behind it are beyond what double \
             precision resolves: give physical values",
            limit.name,
            number(limit.value),
            limit.detail
        ),
    ))
}

/// The speed of light, m/s: no speed scale of a run may pass it.
pub const SPEED_OF_LIGHT: f64 = 299_792_458.0;

/// Refuses a speed (a speed scale, an impact speed) that is not finite or above
/// [`SPEED_OF_LIGHT`]: the run's speed checks square it, and nothing in a scene moves so.
pub fn speed(
    scene: &Scene,
    key: &str,
    value: String,
    what: &str,
    v: f64,
) -> Result<f64, PlanError> {
    if v.is_finite() && v <= SPEED_OF_LIGHT {
        return Ok(v);
    }
    Err(refuse(
        scene,
        key,
        value,
        format!(
            "{what} is {} m/s, faster than light ({SPEED_OF_LIGHT:e} m/s): no run can bound its \
             speeds; give physical values",
            number(v)
        ),
    ))
}

/// The key and value behind free fall over the domain, sqrt(2 g L): `scene.gravity` or
/// `domain.max`, whichever is further from ordinary (9.81 m/s^2, 1 m).
pub fn fall_key(scene: &Scene) -> (&'static str, String) {
    use crate::scene::validate::vector;
    use crate::vec3;
    let g = vec3::norm(scene.scene.gravity) / 9.81;
    let l = vec3::norm(vec3::sub(scene.domain.max, scene.domain.min));
    if g >= l {
        ("scene.gravity", vector(scene.scene.gravity))
    } else {
        ("domain.max", vector(scene.domain.max))
    }
}

/// The particle group with the fastest initial velocity: its key and value.
pub fn fastest_group(scene: &Scene) -> (String, String) {
    use crate::scene::validate::vector;
    use crate::vec3;
    scene
        .particles
        .iter()
        .enumerate()
        .max_by(|a, b| vec3::norm(a.1.velocity).total_cmp(&vec3::norm(b.1.velocity)))
        .map(|(i, g)| (format!("particles.{i}.velocity"), vector(g.velocity)))
        .unwrap_or_else(|| ("particles".into(), "(from a file)".into()))
}
