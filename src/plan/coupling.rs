//! The coupling part of the plan: the models the scene chose (drag, void fraction,
//! interpolation, forces, exchange), their effects, and the limits a coupled step adds
//! (the particles' Stokes response time, cells per particle diameter).

use crate::coupling::void_fraction::{DragVoidFraction, Spreading};
use crate::particles::InitialParticles;
use crate::plan::dem::bed_radii;
use crate::plan::effects::Effect;
use crate::plan::error::PlanError;
use crate::plan::limits::Limit;
use crate::scene::fluid::{DragLaw, ExchangeMode, InterpolationMethod, VoidFractionModel};
use crate::scene::names::FluidForceName;
use crate::scene::{AutoOr, Scene};

/// The coupling models the scene chose.
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingPlan {
    pub drag: DragLaw,
    pub spreading: Spreading,
    pub smoothing_length: f64,
    /// The void fraction the drag laws see.
    pub drag_void_fraction: DragVoidFraction,
    /// Half-width of the `neighbourhood` kernel, m (0 with `cell`).
    pub neighbourhood_width: f64,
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

/// The coupling of a scene with a fluid and particles, with what sizes the CFD step.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedCoupling {
    pub plan: CouplingPlan,
    /// Stokes response time of the smallest, lightest particle, s.
    pub particle_response_time: f64,
    /// `coupling.interval`: DEM steps per CFD step, or "auto".
    pub interval: AutoOr,
}

/// The coupling part of the plan; pushes its limits, effects and warnings after the
/// fluid's own.
pub fn coupling_plan(
    scene: &Scene,
    initial: &InitialParticles,
    viscosity: f64,
    dx_min: f64,
    limits: &mut Vec<Limit>,
    effects: &mut Vec<Effect>,
    warnings: &mut Vec<String>,
) -> Result<PlannedCoupling, PlanError> {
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
    let neighbourhood_width = match c.drag_void_fraction {
        DragVoidFraction::Cell | DragVoidFraction::Profile => 0.0,
        DragVoidFraction::Neighbourhood => neighbourhood_width(scene, &c, d_max)?,
    };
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
    Ok(PlannedCoupling {
        plan: CouplingPlan {
            drag: c.drag,
            spreading,
            smoothing_length: c.smoothing_length,
            drag_void_fraction: c.drag_void_fraction,
            neighbourhood_width,
            min_void_fraction: c.min_void_fraction,
            interpolation: c.interpolation,
            forces: c.forces.clone(),
            exchange: c.exchange,
            two_way: c.two_way,
        },
        particle_response_time: tau_p,
        interval: c.interval,
    })
}

/// The `neighbourhood` kernel's half-width (default twice the largest bed diameter), refused
/// where the kernel cannot work: no bed, or a periodic length shorter than two half-widths
/// (a neighbour would be counted through two images).
fn neighbourhood_width(
    scene: &Scene,
    c: &crate::scene::fluid::CouplingSpec,
    d_max: f64,
) -> Result<f64, PlanError> {
    let h = c.neighbourhood_width.unwrap_or(2.0 * d_max);
    let fail = |reason: String| PlanError::Fluid {
        file: scene.source.clone(),
        key: "coupling.neighbourhood_width",
        value: format!("{h:e}"),
        reason,
    };
    if !(h.is_finite() && h > 0.0) {
        return Err(fail(
            "coupling.drag_void_fraction = \"neighbourhood\" needs bed particles (the default half-width is twice the largest diameter) or a positive width, m".into(),
        ));
    }
    if h < 0.5 * d_max {
        return Err(fail(format!(
            "the kernel must reach past the particle itself: at least half the largest diameter, {:e} m (twice the diameter is the default)",
            0.5 * d_max
        )));
    }
    let faces = scene.domain.faces.by_axis();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let length = scene.domain.max[k] - scene.domain.min[k];
        if faces[k][0] == crate::scene::FaceKind::Periodic && length < 2.0 * h {
            return Err(fail(format!(
                "the domain is periodic along {axis} over {length:e} m, shorter than two half-widths ({:e} m): a neighbour would count twice; use a smaller width or a longer domain",
                2.0 * h
            )));
        }
    }
    Ok(h)
}
