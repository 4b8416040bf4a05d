//! `fluidize export liggghts CASE DIR`: the deck (input script and data file) of a scene's
//! plan for the stock `liggghts -in`: its initial particles, time step and steps.
//! A scene with a fluid is exported as its DEM alone: the fluid forces need fluidize.

use super::{write_deck, DeckFiles, LiggghtsError};
use crate::plan::Plan;
use std::path::Path;

/// DEM steps of the whole scene: the DEM plan's, or for a coupled scene the CFD steps
/// times the DEM steps per CFD step.
pub fn scene_steps(plan: &Plan) -> u64 {
    let coupled = plan
        .fluid
        .as_ref()
        .map(|f| f.steps * f.dem_steps_per_cfd)
        .unwrap_or(0);
    plan.dem.steps.max(coupled)
}

/// What a coupled run on LIGGGHTS cannot carry: large bodies (`[[bodies]]`) with a fluid.
/// LIGGGHTS 3.8's `couple/cfd/force/implicit` adds `Ksl (uf - v)` and `dragforce` but no
/// fluid torque (its `hdtorque` is read only by the explicit `couple/cfd/force`), so a body
/// would not turn with the fluid; rather than lose that torque, such runs are refused.
pub fn check_coupled_run(plan: &Plan) -> Result<(), LiggghtsError> {
    if plan.coupling.is_some() && !plan.bodies.is_empty() {
        return Err(LiggghtsError::Unsupported {
            what: format!("large bodies ([[bodies]], {}) with a fluid", plan.bodies.len()),
            why: "LIGGGHTS 3.8's couple/cfd/force/implicit applies no fluid torque (hdtorque), so the bodies would not turn with the fluid; run them with --particles native".into(),
        });
    }
    Ok(())
}

/// Writes `DIR/in.fluidize` and `DIR/particles.data` for the scene.
pub fn export_deck(plan: &Plan, dir: &Path) -> Result<DeckFiles, LiggghtsError> {
    if !plan.clumps.bodies.is_empty() {
        return Err(LiggghtsError::Unsupported {
            what: format!("{} rigid clumps ([[clumps]])", plan.clumps.bodies.len()),
            why: "fluidize does not yet write LIGGGHTS multisphere templates; run the clumps with --particles native".into(),
        });
    }
    write_deck(plan, &plan.initial, plan.dem.dt, scene_steps(plan), dir)
}
