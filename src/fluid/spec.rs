//! The fluid a scene asks for, side-neutral ([`FluidSpec`]): grid, fluid properties,
//! formulation, boundaries, solid cells and open shares, initial state and solver settings.
//! The plan builds it; the native solver and the OpenFOAM backend both run it.

use crate::fluid::boundary::Boundary;
use crate::grid::Grid;
use crate::scene::names::{named_enum, unknown_name_message};
use crate::vec3::Vec3;
use serde::{Deserialize, Serialize};

named_enum!(
    /// How the momentum equation's convection term is discretised.
    Convection, "convection scheme", default = Upwind, {
        /// First-order upwind, implicit: bounded at any Courant number, first order in
        /// space (its numerical viscosity is |u| dx / 2).
        Upwind => "upwind",
        /// The upwind scheme plus a deferred correction to van Leer's TVD face value
        /// (van Leer, J. Comput. Phys. 14, 1974), from the previous step's velocities:
        /// second order where the velocity is smooth, bounded at extrema.
        VanLeer => "van_leer",
    }
);

/// Where the particle-fluid coupling terms go (Zhou et al. 2010).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// eps grad p, div(eps tau), eps rho g; drag K_sl (U_s - u).
    A,
    /// grad p, div(tau), rho g; drag K_sl (U_s - u) / eps.
    B,
}

/// Everything a fluid side needs to run the scene's fluid, SI units.
#[derive(Debug, Clone)]
pub struct FluidSpec {
    pub grid: Grid,
    /// kg/m^3.
    pub density: f64,
    /// Dynamic viscosity, Pa s.
    pub viscosity: f64,
    pub formulation: Formulation,
    /// The convection scheme of the momentum equation.
    pub convection: Convection,
    /// m/s^2.
    pub gravity: Vec3,
    /// `[axis][side]`: x min, x max, y min, ... (Periodic on both sides of the grid's
    /// periodic axes and only there).
    pub boundaries: [[Boundary; 2]; 3],
    /// Solid cells (no-slip walls at their faces), one per grid cell; empty for none.
    pub solid: Vec<bool>,
    /// Share of each cell's volume open to the flow (cells a solid boundary cuts: below 1;
    /// the plan's `open_fractions`), one per grid cell; empty: every fluid cell whole. An
    /// inlet face delivers its superficial velocity over the open share of its cell only.
    /// The coupling passes void fractions already multiplied by it.
    pub open_fraction: Vec<f64>,
    /// Uniform initial velocity of the fluid cells, m/s.
    pub initial_velocity: Vec3,
    /// PISO pressure correctors per step, >= 2.
    pub piso_correctors: usize,
    /// Most Gauss-Seidel sweeps of the momentum predictor per step (0: no predictor).
    pub momentum_max_sweeps: usize,
    /// The predictor stops when no face velocity changes by more than this fraction of the
    /// largest velocity (cells and inlets) in a sweep.
    pub momentum_tolerance: f64,
    /// Largest continuity error left in any cell by a pressure solve, as a fluid volume
    /// fraction per step (max |d(eps)/dt + div(eps u)| dt).
    pub pressure_tolerance: f64,
    /// The correctors before the last stop when the residual has dropped by this factor
    /// (or reached `pressure_tolerance`), as OpenFOAM's `relTol` for `p` against `pFinal`;
    /// only the last corrector sets the continuity error. 0: every corrector to tolerance.
    pub pressure_relative_tolerance: f64,
    pub pressure_max_iterations: usize,
    /// A step whose Courant number exceeds this is a blow-up (PISO is accurate below 1).
    pub max_cfl: f64,
    /// Threads of the native solver (the run's: the plan's `threads`); 1: none of its own.
    /// The results are the same to the bit for any count.
    pub threads: usize,
}

impl FluidSpec {
    /// Defaults: model A, upwind convection, no gravity, no-slip walls on the non-periodic faces (periodic
    /// faces where the grid is periodic), no solid cells, fluid at rest, 2 PISO correctors,
    /// a predictor of at most 20 sweeps to 1e-6, pressure tolerance 1e-9 (relative 0.01 in
    /// the correctors before the last) with at most 2000 iterations, CFL limit 5, one thread.
    pub fn new(grid: Grid, density: f64, viscosity: f64) -> FluidSpec {
        let boundaries = std::array::from_fn(|a| {
            if grid.periodic[a] {
                [Boundary::Periodic, Boundary::Periodic]
            } else {
                [Boundary::NoSlip, Boundary::NoSlip]
            }
        });
        FluidSpec {
            grid,
            density,
            viscosity,
            formulation: Formulation::A,
            convection: Convection::Upwind,
            gravity: [0.0; 3],
            boundaries,
            solid: Vec::new(),
            open_fraction: Vec::new(),
            initial_velocity: [0.0; 3],
            piso_correctors: 2,
            momentum_max_sweeps: 20,
            momentum_tolerance: 1e-6,
            pressure_tolerance: 1e-9,
            pressure_relative_tolerance: 0.01,
            pressure_max_iterations: 2000,
            max_cfl: 5.0,
            threads: 1,
        }
    }
}
