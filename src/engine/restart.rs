//! What a checkpoint carries for a run to continue, besides the sides' own state: the
//! fingerprint of the plan it was written for, the totals of the run so far (the checks,
//! the rows of the time series); the coupled run's own state is saved by the run loop.
//! A restart is refused (exit 2, naming what differs) unless the plan is the checkpoint's in
//! everything that shapes the physics.
//!
//! The fingerprint is a hash (FNV-1a 64) of the `Debug` text of each part of the resolved
//! plan (`Debug` prints every f64 as the shortest text that reads back to it, so any change
//! of a bit shows), one hash per part so that the error can say which part differs. What may
//! change on a restart, and why it is safe:
//! - `[output]` (interval, vtk, csv, checkpoint_interval): what is written, not what is
//!   computed (the metrics observed at samples follow the new interval from the restart on);
//! - without a fluid, a longer `scene.duration` (more DEM steps at the same step);
//! - from the checkpoint of a failed run (its last good sample, marked [`AFTER_FAILURE`]),
//!   the DEM step (`dem.time_step`, `dem.auto_fraction`), as the failure's advice says: a
//!   recovery, not an exact continuation.
//!
//! Everything else is refused, the duration of a run with a fluid too: its averages span the
//! second half of the planned run, and its CFD step may depend on the duration. The plan's
//! warnings and the limits' texts are left out (they are derived from what is hashed).

use crate::engine::RunError;
use crate::output::checkpoint::Checkpoint;
use crate::plan::Plan;
use crate::stability::RunChecks;
use serde_json::{json, Value};
use std::path::Path;

/// Section of the fingerprint.
pub const FINGERPRINT: &str = "engine.fingerprint";
/// Section of the totals of the run so far.
pub const TOTALS: &str = "engine.totals";
/// Section that marks the checkpoint of a failed run (its last good sample).
pub const AFTER_FAILURE: &str = "engine.after_failure";

/// The parts a restart from a failed run's checkpoint may change: the DEM step, as the
/// failure's advice says (and the run-time bounds that follow from it).
const RECOVERY: [&str; 2] = ["dem step", "stability"];

/// The parts of the plan hashed, with the scene keys that shape each.
fn parts(plan: &Plan) -> Vec<(&'static str, &'static str, String)> {
    let mut dem = plan.dem.clone();
    dem.steps = 0;
    dem.limits.clear();
    dem.dt = 0.0;
    dem.fraction_of_limit = 0.0;
    let fluid = plan.fluid.as_ref().map(|f| {
        let mut f = f.clone();
        f.steps = 0;
        f.limits.clear();
        f
    });
    vec![
        ("gravity", "scene.gravity", format!("{:?}", plan.gravity)),
        (
            "domain",
            "[domain] (min, max, faces, on_exit)",
            format!(
                "{:?}",
                (
                    plan.domain_min,
                    plan.domain_max,
                    plan.periodic,
                    plan.open,
                    plan.on_exit
                )
            ),
        ),
        ("walls", "[[walls]]", format!("{:?}", plan.walls)),
        ("materials", "[materials]", format!("{:?}", plan.materials)),
        (
            "particles",
            "[[particles]], [[bodies]], [[clumps]] (counts, sizes, places, velocities)",
            format!("{:?}", (&plan.initial, &plan.bodies, &plan.clumps)),
        ),
        (
            "dem step",
            "dem.time_step, dem.auto_fraction",
            format!("{:?}", (plan.dem.dt, plan.dem.fraction_of_limit)),
        ),
        (
            "dem",
            "[dem] (skin, threads, contact settings)",
            format!("{dem:?}"),
        ),
        (
            "fluid",
            "[fluid] (its settings and the CFD step)",
            format!("{fluid:?}"),
        ),
        (
            "coupling",
            "[coupling]",
            format!("{:?}", (&plan.coupling, plan.frozen)),
        ),
        (
            "metrics",
            "scene.metrics",
            format!("{:?}", (&plan.metrics, plan.observe_every_step)),
        ),
        ("stability", "[stability]", format!("{:?}", plan.stability)),
    ]
}

fn fnv1a(text: &str) -> String {
    crate::output::checkpoint::fnv1a_hex(text.as_bytes())
}

/// The intervals of the planned run (CFD steps with a fluid, DEM steps without) and the
/// simulated time they make.
fn planned(plan: &Plan) -> (u64, f64) {
    match &plan.fluid {
        Some(f) => (f.steps, f.steps as f64 * f.dt),
        None => (plan.dem.steps, plan.dem.steps as f64 * plan.dem.dt),
    }
}

/// The fingerprint of `plan` (see the module doc).
pub fn fingerprint(plan: &Plan) -> Value {
    let parts: serde_json::Map<String, Value> = parts(plan)
        .into_iter()
        .map(|(name, _, text)| (name.to_string(), Value::String(fnv1a(&text))))
        .collect();
    let (steps, time) = planned(plan);
    json!({ "parts": parts, "steps": steps, "time": time, "fluid": plan.fluid.is_some() })
}

/// The totals of the run so far that a restart carries on.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Totals {
    /// The engine's checks so far.
    pub checks: RunChecks,
    /// Data rows of timeseries.csv written so far (its header left out).
    pub series_rows: u64,
}

/// Puts the plan's fingerprint and the run's totals into `cp`.
pub fn put(cp: &mut Checkpoint, plan: &Plan, totals: &Totals) {
    cp.put_json(FINGERPRINT, &fingerprint(plan));
    cp.put_json(
        TOTALS,
        &serde_json::to_value(totals).expect("the totals serialise"),
    );
}

/// Refuses a restart from `cp` (read from `path`) into `plan` unless the plan is the one the
/// checkpoint was written for, up to what may change (module doc); the totals so far.
pub fn check(plan: &Plan, cp: &Checkpoint, path: &Path) -> Result<Totals, RunError> {
    let refuse = |reason: String| RunError::Restart {
        path: path.to_path_buf(),
        reason,
    };
    let Ok(stored) = cp.get_json(FINGERPRINT) else {
        return Err(refuse(
            "the checkpoint carries no fingerprint of the scene it was written for, so it cannot be checked against this one; rerun the case to get a checkpoint to restart from".into(),
        ));
    };
    let now = fingerprint(plan);
    if stored["fluid"] != now["fluid"] {
        return Err(refuse(format!(
            "the checkpoint was written for a scene {} a fluid, this scene has {}: it is another scene",
            if stored["fluid"] == json!(true) { "with" } else { "without" },
            if plan.fluid.is_some() { "one" } else { "none" }
        )));
    }
    let recovery = cp.contains(AFTER_FAILURE);
    let differ: Vec<String> = parts(plan)
        .into_iter()
        .filter(|(name, _, _)| stored["parts"][*name] != now["parts"][*name])
        .filter(|(name, _, _)| !(recovery && RECOVERY.contains(name)))
        .map(|(name, keys, _)| format!("{name} ({keys})"))
        .collect();
    if !differ.is_empty() {
        return Err(refuse(format!(
            "the checkpoint was written for another scene or other --set values: {} differ{}; a restart may change only [output] and, without a fluid, lengthen scene.duration (and, from a failed run's checkpoint, the DEM step; docs/commands.md, \"Restarts\")",
            differ.join(", "),
            if differ.len() == 1 { "s" } else { "" }
        )));
    }
    let (steps, time) = planned(plan);
    let old = stored["steps"].as_u64().unwrap_or(0);
    let old_time = stored["time"].as_f64().unwrap_or(f64::NAN);
    if recovery && stored["parts"]["dem step"] != now["parts"]["dem step"] {
        // Another step: the run's length is compared in time, not steps.
        if plan.fluid.is_none() && time < old_time * (1.0 - 1e-9) {
            return Err(refuse(format!(
                "scene.duration: this run ends at {time} s, before the checkpoint's {old_time} s; a restart may only lengthen a run"
            )));
        }
        return totals(cp, refuse);
    }
    if plan.fluid.is_some() && steps != old {
        return Err(refuse(format!(
            "scene.duration: this run is {steps} CFD steps ({time} s), the checkpoint's {old}; with a fluid the duration may not change on a restart (the averages span the second half of the planned run)"
        )));
    }
    if steps < old {
        return Err(refuse(format!(
            "scene.duration: this run is {steps} DEM steps ({time} s), shorter than the checkpoint's {old}; a restart may only lengthen a run"
        )));
    }
    totals(cp, refuse)
}

fn totals(cp: &Checkpoint, refuse: impl Fn(String) -> RunError) -> Result<Totals, RunError> {
    match cp.get_json(TOTALS) {
        Ok(v) => {
            serde_json::from_value(v.clone()).map_err(|e| refuse(format!("section {TOTALS}: {e}")))
        }
        Err(e) => Err(refuse(e.to_string())),
    }
}
