//! The plan's check of an explicit momentum exchange: the interphase number
//! dt K_sl / (eps rho_f) of the densest cell, refused above
//! [`MAX_EXPLICIT_INTERPHASE_NUMBER`] (forward Euler on the fluid's relaxation to the
//! particles' velocity diverges there), a warning above 1.

use crate::coupling::exchange::ExchangeMode;
use crate::grid::Grid;
use crate::particles::InitialParticles;
use crate::plan::coupling::CouplingPlan;
use crate::plan::error::PlanError;
use crate::scene::Scene;
use crate::vec3::Vec3;

/// Above this interphase number dt K_sl / (eps rho_f) the explicit exchange diverges: the
/// fluid's update u += dt K_sl / (eps rho_f) (U_s - u) is forward Euler on a relaxation,
/// stable for a factor below 2 (and free of overshoot below 1).
pub const MAX_EXPLICIT_INTERPHASE_NUMBER: f64 = 2.0;
/// Above this one it overshoots (the plan warns).
pub const WARN_EXPLICIT_INTERPHASE_NUMBER: f64 = 1.0;

/// The solid fraction of the densest cell of `grid` with each particle's volume in the
/// cell of its centre (what `centre` assignment gives; an upper bound of the spread ones).
pub fn densest_solid_fraction(grid: &Grid, position: &[Vec3], radius: &[f64]) -> f64 {
    let mut solid = vec![0.0; grid.len()];
    for (x, r) in position.iter().zip(radius) {
        if let Some(c) = grid.locate(*x) {
            solid[c.0 as usize] += 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        }
    }
    solid.iter().cloned().fold(0.0, f64::max) / grid.cell_volume()
}

/// The interphase momentum number dt K_sl / (eps rho_f) of a cell of solid fraction `phi`
/// full of spheres of diameter `d` with drag coefficient `k_p` each (kg/s):
/// K_sl = phi K_p / V_p.
pub fn interphase_number(dt: f64, phi: f64, k_p: f64, d: f64, fluid_density: f64) -> f64 {
    let v_p = std::f64::consts::PI / 6.0 * d * d * d;
    dt * phi * k_p / v_p / ((1.0 - phi) * fluid_density)
}

/// Refuses `coupling.exchange = "explicit"` where it diverges: the interphase number
/// dt K_sl / (eps rho_f) of the densest cell (initial particles, smallest diameter, slip at
/// the fluid's reference speed or 1 cm/s) above
/// [`MAX_EXPLICIT_INTERPHASE_NUMBER`]; warns above 1.
pub fn explicit_exchange_check(
    scene: &Scene,
    initial: &InitialParticles,
    grid: &Grid,
    c: &CouplingPlan,
    dt: f64,
    reference_speed: f64,
    warnings: &mut Vec<String>,
) -> Result<(), PlanError> {
    if c.exchange != ExchangeMode::Explicit || !c.two_way || initial.is_empty() {
        return Ok(());
    }
    let f = scene.fluid.as_ref().expect("a coupling has a fluid");
    let (rho, mu) = (
        f.density.unwrap_or(f64::NAN),
        f.viscosity.unwrap_or(f64::NAN),
    );
    let phi = densest_solid_fraction(grid, &initial.position, &initial.radius)
        .min(1.0 - c.min_void_fraction);
    if phi <= 0.0 {
        return Ok(());
    }
    let d = 2.0 * initial.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    let slip = reference_speed.max(1e-2);
    let k_p = crate::coupling::drag::drag_coefficient(
        c.drag,
        &crate::coupling::drag::DragInput {
            void_fraction: 1.0 - phi,
            slip_speed: slip,
            diameter: d,
            fluid_density: rho,
            viscosity: mu,
        },
    );
    let number = interphase_number(dt, phi, k_p, d, rho);
    let detail = format!(
        "dt K_sl / (eps rho_f) = {number:.3e} with dt = {dt:.3e} s, K_sl = phi K_p / V_p for the densest cell (solid fraction {phi:.3}), d = {d:.3e} m, slip {slip:.3e} m/s, drag {}",
        c.drag
    );
    if number > MAX_EXPLICIT_INTERPHASE_NUMBER {
        return Err(PlanError::Fluid {
            file: scene.source.clone(),
            key: "coupling.exchange",
            value: "\"explicit\"".into(),
            reason: format!(
                "the explicit momentum exchange diverges for these particles: {detail}; it is stable below {MAX_EXPLICIT_INTERPHASE_NUMBER}: use coupling.exchange = \"implicit\" (the default), or a CFD step below {:.3e} s",
                dt * WARN_EXPLICIT_INTERPHASE_NUMBER / number
            ),
        });
    }
    if number > WARN_EXPLICIT_INTERPHASE_NUMBER {
        warnings.push(format!(
            "coupling.exchange = \"explicit\": {detail} is above {WARN_EXPLICIT_INTERPHASE_NUMBER}: the fluid's slip overshoots each step; \"implicit\" is safe"
        ));
    }
    Ok(())
}
