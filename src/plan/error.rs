//! The plan's error: a valid scene that cannot run (a step beyond the stable limit, nothing
//! to simulate, a fluid or coupling setting that cannot run). Exit code 2.

use crate::scene::SceneError;
use std::path::PathBuf;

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
    /// A number the plan derives (a step count, a limit, a bound) that is not finite or out
    /// of range, with the key it comes from and the number it would take.
    #[error("{}: key `{key}` = {value}: {reason}", file.display())]
    Derived {
        file: PathBuf,
        key: String,
        value: String,
        reason: String,
    },
}
