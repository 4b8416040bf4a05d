//! The native fluid side: volume-averaged incompressible Navier-Stokes (Anderson & Jackson
//! 1967; model A and model B after Zhou, Kuang, Chu & Yu, J. Fluid Mech. 661, 2010), finite
//! volume on the uniform Cartesian [`Grid`], PISO pressure-velocity coupling (Issa, J. Comput.
//! Phys. 62, 1986).
//!
//! Equations (rho constant, u interstitial, eps the void fraction, K = K_sl):
//!
//!   d(eps)/dt + div(eps u) = 0
//!   rho [d(eps u)/dt + div(eps u u)] = -c_p grad p + div(c_v mu grad u) + c_g rho g
//!                                      + K_e (U_s - u) + S
//!
//! model A: c_p = c_v = c_g = eps, K_e = K; model B: c_p = c_v = c_g = 1, K_e = K / eps
//! (docs/models.md). Only the Laplacian part of div(tau) is kept (the transpose part vanishes where
//! eps is uniform). Gravity acts on the fluid, so p includes the hydrostatic part (along the
//! non-periodic axes; along a periodic axis gravity drives the flow).
//!
//! Numerics, and why:
//! - Staggered (MAC) arrangement: velocity components on the faces normal to them, pressure
//!   and eps at cell centres. No checkerboarding and no Rhie-Chow term; the discrete
//!   continuity d(eps)/dt + div(eps u) = 0 holds exactly up to the pressure tolerance, and a
//!   fluid at rest in gravity stays at rest to round-off (c_p = c_g face by face, and the
//!   initial pressure is hydrostatic). eps and S at a face are the averages of its two
//!   cells; the drag is taken per half of the face's control volume at each half's own
//!   packing (`momentum`), the cell-centred velocity for the coupling is the cell's
//!   interstitial one from its faces' superficial velocities, and the solids feel the
//!   gradient of their cell's halves (`solids_gradient`, model A).
//! - Time: implicit (backward) Euler in the momentum matrix; the drag K_e sits on the
//!   diagonal, so K dt / rho >> 1 (dense beds of small particles) is stable and relaxes to
//!   the Darcy velocity in one step.
//! - Convection: first-order upwind, implicit (in the matrix), with last step's mass fluxes,
//!   in the non-conservative form that subtracts u times the mass balance: the matrix stays
//!   diagonally dominant at any Courant number, so it cannot produce new extrema. It is
//!   first order in space; fully developed channel flow has no convection, and beds are
//!   dominated by the drag. The CFL limit (dx / |u|) is an accuracy limit for PISO, not a
//!   stability one; [`NativeFluid::stable_time_step`] applies it.
//! - Viscous term: central, implicit (in the matrix), so its explicit limit
//!   dx^2 / (2 d nu) is reported by [`TimeStepLimits`] for information only. Walls are half a
//!   spacing away from the tangential velocities (second order: the plane Poiseuille
//!   solution is exact up to G dy^2 / (8 mu)).
//! - PISO: a momentum predictor (Gauss-Seidel sweeps of the implicit system with the old
//!   pressure, to a tolerance), then `piso_correctors` >= 2 corrector steps, each u = H(u)/a_P - (c_p/a_P)
//!   grad p with the pressure equation div(eps c_p/a_P grad p) = div(eps H/a_P) + d(eps)/dt
//!   solved by conjugate gradients preconditioned by a geometric multigrid V-cycle from 500
//!   cells, by modified incomplete Cholesky MIC(0) below (module `pressure`: both cope with
//!   coefficients that jump by decades across a bed; multigrid's iterations stay about flat
//!   with the grid, MIC's grow like h^-1/2). The tolerance is the continuity error left in
//!   any cell, as a fluid volume fraction per step.
//! - Boundaries: velocity inlet (Dirichlet; the value is the superficial velocity, so the
//!   interstitial face velocity is U / eps of the adjacent cell and the inflow is rho U),
//!   pressure outlet (p fixed at the face, zero normal gradient of u), no-slip
//!   and slip walls, periodic (wraps). Solid cells are no-slip walls at their faces (a round
//!   pipe in the box grid: the scene's solid regions); their pressure is left as it is.
//!
//! A closed domain (no pressure outlet) must be connected; the mean of its pressure equation
//! is removed and reported ([`FluidStepReport::closed_domain_defect`]).

//!
//! Threads: the solver runs its costly stages (assembly, momentum predictor, the pressure
//! solve's product, smoother, transfers and vector updates, the correction and the checks)
//! on the run's threads (`FluidSpec::threads`, the plan's `threads`), on the process's
//! shared pool, with results that are the same to the last bit for any thread count (`par`).
//!
//! Rooms: [`setup`] (from the spec to the fields), [`step`] (one PISO step), [`limits`]
//! (time-step limits, Courant number, the checks of the exchange), `faces`, `momentum`,
//! `pressure` and `solids_gradient` (the staggered faces, the momentum systems, the pressure
//! solver, the gradient the solids of a cell feel), `par` (the threads and the deterministic
//! pieces, sums and slab-ordered sweeps).

mod checkpoint;
mod faces;
pub mod limits;
mod momentum;
mod par;
mod pressure;
mod setup;
mod solids_gradient;
mod step;

use crate::fluid::boundary::Boundary;
use crate::fluid::spec::{Convection, Formulation};
pub use limits::TimeStepLimits;

use self::faces::FaceSet;
use self::momentum::MomentumSystem;
use self::pressure::{PcgSolver, PressureMatrix};
use crate::fluid::{FluidCells, FluidError, FluidExchange, FluidSide, FluidStepReport};
use crate::grid::Grid;
use crate::output::checkpoint::Checkpoint;
use crate::vec3::Vec3;

const STAGES: [&str; 4] = [
    "fluid_assemble",
    "fluid_momentum",
    "fluid_pressure",
    "fluid_update",
];

/// The native fluid side. See the module documentation for the numerics.
#[derive(Debug, Clone)]
pub struct NativeFluid {
    grid: Grid,
    density: f64,
    viscosity: f64,
    formulation: Formulation,
    convection: Convection,
    gravity: Vec3,
    boundaries: [[Boundary; 2]; 3],
    outlet_pressure: [[f64; 2]; 3],
    has_outlet: bool,
    piso_correctors: usize,
    momentum_max_sweeps: usize,
    momentum_tolerance: f64,
    pressure_tolerance: f64,
    pressure_relative_tolerance: f64,
    pressure_max_iterations: usize,
    max_cfl: f64,
    solid: Vec<bool>,
    faces: [FaceSet; 3],
    /// Fixed inlet faces of each component with their side.
    inlet_faces: [Vec<(u32, u8)>; 3],
    /// The open share of each inlet face's cell (`FluidSpec::open_fraction`), in
    /// the order of `inlet_faces`.
    inlet_open: [Vec<f64>; 3],
    /// Face velocities, m/s.
    u: [Vec<f64>; 3],
    /// H(u)/a_P of the current corrector.
    u_hat: [Vec<f64>; 3],
    /// Face pressure gradients (predictor), Pa/m.
    face_grad: [Vec<f64>; 3],
    mass_flux: [Vec<f64>; 3],
    eps_face: [Vec<f64>; 3],
    systems: [MomentumSystem; 3],
    p: Vec<f64>,
    rhs: Vec<f64>,
    /// Rows of the pressure matrix that are identities (solid or isolated cells).
    identity: Vec<bool>,
    matrix: PressureMatrix,
    pcg: PcgSolver,
    /// The solver's threads (the shared pool when more than one).
    threads: par::Threads,
    velocity: Vec<Vec3>,
    pressure_gradient: Vec<Vec3>,
    /// The pressure gradient the solids feel (`solids_gradient`), Pa/m; empty where it is
    /// the cell's.
    solids_pressure_gradient: Vec<Vec3>,
    /// The open share of each cell (`FluidSpec::open_fraction`; empty: all open), 1.
    open_fraction: Vec<f64>,
    time: f64,
    last_cfl: f64,
    seconds: [f64; 4],
}

/// The pressure preconditioner the native fluid takes on a grid of `cells` cells (`mic` or
/// `multigrid`, [`pressure::Preconditioner::for_cells`]), for the bench's report.
pub fn pressure_preconditioner(cells: usize) -> &'static str {
    match pressure::Preconditioner::for_cells(cells) {
        pressure::Preconditioner::Mic => "mic",
        pressure::Preconditioner::Multigrid => "multigrid",
    }
}

impl NativeFluid {
    /// The grid the fields live on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
}

impl FluidSide for NativeFluid {
    fn cells(&self) -> FluidCells<'_> {
        FluidCells::Grid(&self.grid)
    }
    fn advance(
        &mut self,
        dt: f64,
        exchange: &FluidExchange,
    ) -> Result<FluidStepReport, FluidError> {
        let threads = self.threads.clone();
        threads.install(|| self.step(dt, exchange))
    }
    fn velocity(&self) -> &[Vec3] {
        &self.velocity
    }
    fn pressure(&self) -> &[f64] {
        &self.p
    }
    fn pressure_gradient(&self) -> &[Vec3] {
        &self.pressure_gradient
    }
    fn solids_pressure_gradient(&self) -> &[Vec3] {
        if self.solids_pressure_gradient.is_empty() {
            &self.pressure_gradient
        } else {
            &self.solids_pressure_gradient
        }
    }
    fn solid(&self) -> &[bool] {
        &self.solid
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn boundary_flow_rate(&self, axis: usize, side: usize) -> f64 {
        NativeFluid::boundary_flow_rate(self, axis, side)
    }
    fn timing(&self) -> Vec<(&'static str, f64)> {
        STAGES.iter().copied().zip(self.seconds).collect()
    }
    fn save(&self, cp: &mut Checkpoint) -> bool {
        self.save_state(cp);
        true
    }
    fn restore(&mut self, cp: &Checkpoint) -> Result<(), FluidError> {
        self.restore_state(cp)
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod threads_tests;
