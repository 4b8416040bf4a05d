//! The end of a run: the warnings of what the coupling lost, the timings and the
//! [`Summary`] (summary.json).

use crate::engine::coupler::{Coupler, COUPLING_STAGES};
use crate::engine::sides::Dem;
use crate::fluid::FluidSide;
use crate::metrics::Observer;
use crate::output::summary::{Backends, Steps, Summary};
use crate::particles::{ParticleSide, ParticleState};
use crate::plan::Plan;
use crate::stability::{Failure, RunChecks};
use std::collections::BTreeMap;
use std::time::Instant;

/// The warnings of the volume the coupling clamped, left outside the grid or stranded in
/// closed cells.
pub fn loss_warnings(coupler: &Coupler, warnings: &mut Vec<String>) {
    let l = coupler.losses;
    if l.volume_clamped > 0.0 {
        warnings.push(format!(
            "void fraction clamped at coupling.min_void_fraction in {} cell-steps; particle volume lost to clamping: {:.4e} m^3 summed over steps (worst step {:.3e} of the particle volume)",
            l.cells_clamped, l.volume_clamped, l.worst_clamp_fraction
        ));
    }
    if l.volume_outside > 0.0 {
        warnings.push(format!(
            "particle volume outside the fluid grid: {:.4e} m^3 summed over steps",
            l.volume_outside
        ));
    }
    if l.volume_stranded > 0.0 {
        warnings.push(format!(
            "particle volume in cells closed to the fluid (fluid.solid) with no open cell to go to: {:.4e} m^3 summed over steps; the fluid saw neither it nor its drag (keep the particles' walls inside the fluid's open cells)",
            l.volume_stranded
        ));
    }
}

/// An external side's exchange cost for summary.json, and its line printed at the end of
/// the run (whatever `--quiet` says: the user must see what the files cost).
fn exchange_cost(dem: &dyn ParticleSide) -> BTreeMap<String, f64> {
    if let Some(note) = dem.exchange_note() {
        eprintln!("{note}");
    }
    dem.exchange_cost()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

/// What a run ends with.
pub struct Ending<'a> {
    pub plan: &'a Plan,
    pub wall: Instant,
    pub dem: Option<&'a Dem>,
    /// The fluid side, its name (`--fluid`) and its coupler.
    pub fluid: Option<(&'a dyn FluidSide, &'a str, Option<&'a Coupler>)>,
    pub observer: &'a Observer,
    /// The metrics measured on the fluid.
    pub coupled: BTreeMap<String, f64>,
    pub warnings: Vec<String>,
    pub failure: Option<Failure>,
    pub checks: RunChecks,
    /// `completed`, `stopped` (`--stop-after`), `interrupted` (a signal) or `failed`.
    pub status: &'static str,
}

/// The run's summary.
pub fn summary(e: Ending) -> Summary {
    let plan = e.plan;
    let mut timing_s: BTreeMap<String, f64> = BTreeMap::new();
    let mut stage_calls: BTreeMap<String, u64> = BTreeMap::new();
    if let Some(d) = e.dem {
        timing_s.extend(
            d.side()
                .timing()
                .into_iter()
                .map(|(k, v)| (k.to_string(), v)),
        );
        stage_calls.extend(
            d.side()
                .stage_calls()
                .into_iter()
                .map(|(k, v)| (k.to_string(), v)),
        );
    }
    if let Some((fluid, _, coupler)) = e.fluid {
        if let Some(c) = coupler {
            for (k, v) in COUPLING_STAGES.iter().zip(c.seconds) {
                if *k != "fluid" {
                    timing_s.insert(k.to_string(), v);
                }
            }
        }
        timing_s.extend(fluid.timing().into_iter().map(|(k, v)| (k.to_string(), v)));
    }
    let empty_state = ParticleState::default();
    let state = e.dem.map(|d| d.side().state()).unwrap_or(&empty_state);
    let metrics = e.observer.finish(
        &plan.metrics,
        state,
        plan.domain_min,
        plan.domain_max,
        &e.coupled,
    );
    let (fluid_name, sim_time, fluid_steps) = match e.fluid {
        Some((fluid, name, _)) => {
            let dt = plan.fluid.as_ref().map_or(f64::NAN, |f| f.dt);
            (name, fluid.time(), (fluid.time() / dt).round() as u64)
        }
        None => ("none", e.dem.map_or(0.0, |d| d.side().time()), 0),
    };
    Summary {
        case: plan.name.clone(),
        backends: Backends {
            fluid: fluid_name.into(),
            particles: e.dem.map_or("none", |d| d.name()).into(),
        },
        effects: plan.effect_names(),
        wall_time_s: e.wall.elapsed().as_secs_f64(),
        sim_time_s: sim_time,
        steps: Steps {
            fluid: fluid_steps,
            particles: e.dem.map_or(0, |d| d.side().steps_done()),
        },
        metrics,
        timing_s,
        stage_calls,
        warnings: e.warnings,
        removed_particles: e.dem.map_or(0, |d| d.side().removed()),
        exchange: e.dem.map(|d| exchange_cost(d.side())).unwrap_or_default(),
        status: e.status.into(),
        failure: e.failure,
        checks: e.checks,
    }
}
