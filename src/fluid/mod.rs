//! The fluid side: the [`FluidSide`] trait the engine drives, the cells its fields live on
//! ([`FluidCells`]: fluidize's box grid or an unstructured mesh's cells), the per-cell coupling
//! fields it is handed ([`FluidExchange`]), the step report and errors; the side-neutral
//! [`spec`] of a scene's fluid and its [`boundary`] conditions; the native volume-averaged
//! Navier-Stokes solver ([`native`]).

pub mod boundary;
pub mod native;
pub mod spec;

use crate::grid::{CellIndex, Grid};
use crate::output::checkpoint::Checkpoint;
use crate::vec3::Vec3;

/// The cells of an unstructured mesh (an OpenFOAM case's own mesh), in the mesh's order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshCells {
    /// Cell centres, m.
    pub centres: Vec<Vec3>,
    /// Cell volumes, m^3.
    pub volumes: Vec<f64>,
}

/// The cells a fluid side's fields live on.
#[derive(Debug, Clone, Copy)]
pub enum FluidCells<'a> {
    /// fluidize's uniform box grid (the native fluid, OpenFOAM on the exported box mesh): the
    /// coupling locates particles and spreads their volume on it itself.
    Grid(&'a Grid),
    /// An unstructured mesh's cells: the side locates points ([`FluidSide::locate`]); the
    /// coupling puts each particle in the cell of its centre.
    Mesh(&'a MeshCells),
}

impl FluidCells<'_> {
    /// Number of cells.
    pub fn len(&self) -> usize {
        match self {
            FluidCells::Grid(g) => g.len(),
            FluidCells::Mesh(m) => m.volumes.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The centre of cell `c`, m.
    pub fn centre(&self, c: usize) -> Vec3 {
        match self {
            FluidCells::Grid(g) => g.centre(g.ijk(c)),
            FluidCells::Mesh(m) => m.centres[c],
        }
    }
}

/// Per-cell coupling fields the engine hands the fluid each step (all slices of one value per
/// cell, in the side's cell order: [`Grid::index`] on the box grid).
#[derive(Debug, Clone, Copy)]
pub struct FluidExchange<'a> {
    /// Void fraction eps in (0, 1] at the end of this step.
    pub void_fraction: &'a [f64],
    /// Void fraction of the previous step (for d(eps)/dt).
    pub void_fraction_old: &'a [f64],
    /// Implicit drag coefficient K_sl, kg/(m^3 s): the force on the fluid per unit volume is
    /// f_pf = K_sl (U_s - u).
    pub ksl: &'a [f64],
    /// U_s, the cell's mean particle velocity, m/s.
    pub particle_velocity: &'a [Vec3],
    /// Other particle forces on the fluid, N/m^3 (added to the momentum equation as is).
    pub explicit_source: &'a [Vec3],
}

/// Owned storage for an exchange with no particles: eps = 1, K_sl = 0, no sources.
/// [`EmptyExchange::view`] lends it as a [`FluidExchange`].
#[derive(Debug, Clone, Default)]
pub struct EmptyExchange {
    pub void_fraction: Vec<f64>,
    pub ksl: Vec<f64>,
    pub particle_velocity: Vec<Vec3>,
    pub explicit_source: Vec<Vec3>,
}

impl EmptyExchange {
    /// Fields for a fluid-only run on a grid of `cells` cells.
    pub fn new(cells: usize) -> EmptyExchange {
        EmptyExchange {
            void_fraction: vec![1.0; cells],
            ksl: vec![0.0; cells],
            particle_velocity: vec![[0.0; 3]; cells],
            explicit_source: vec![[0.0; 3]; cells],
        }
    }

    /// The exchange (eps the same this step and the last).
    pub fn view(&self) -> FluidExchange<'_> {
        FluidExchange {
            void_fraction: &self.void_fraction,
            void_fraction_old: &self.void_fraction,
            ksl: &self.ksl,
            particle_velocity: &self.particle_velocity,
            explicit_source: &self.explicit_source,
        }
    }
}

/// What one fluid step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FluidStepReport {
    /// Gauss-Seidel sweeps of the momentum predictor, summed over the three components.
    pub momentum_sweeps: usize,
    /// Pressure-solver iterations summed over the PISO correctors of the step.
    pub pressure_iterations: usize,
    /// Final residual of the last pressure solve, as a fluid volume fraction per step:
    /// max over cells of |d(eps)/dt + div(eps u)| dt.
    pub pressure_residual: f64,
    /// Largest Courant number over the cells, dt sum_axes |u_axis| / dx_axis.
    pub max_cfl: f64,
    /// Discrete continuity error after the step, as a fluid volume fraction per step:
    /// max over fluid cells of |(eps - eps_old)/dt + div(eps u)| dt.
    pub continuity_error: f64,
    /// In a domain without a pressure outlet, the mean of the pressure equation's right-hand
    /// side that had to be removed to make it solvable (1/s): the net volume the particles or
    /// the inlets pushed into a closed box per unit volume and time. 0 with an outlet.
    pub closed_domain_defect: f64,
}

/// A cell named in an error: (i, j, k) and its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellLocation {
    pub ijk: [usize; 3],
    /// Cell centre, m.
    pub centre: Vec3,
}

impl CellLocation {
    pub fn of(grid: &Grid, cell: usize) -> CellLocation {
        let ijk = grid.ijk(cell);
        CellLocation {
            ijk,
            centre: grid.centre(ijk),
        }
    }
}

impl std::fmt::Display for CellLocation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cell ({}, {}, {}) at ({:.4e}, {:.4e}, {:.4e}) m",
            self.ijk[0], self.ijk[1], self.ijk[2], self.centre[0], self.centre[1], self.centre[2]
        )
    }
}

/// Errors of the fluid side (native or external). Configuration mistakes are caught when the
/// side is built; blow-ups name the cell, the time, the limit broken and what to change.
#[derive(Debug, thiserror::Error)]
pub enum FluidError {
    #[error("fluid configuration: `{field}` = {value}: expected {expected}")]
    InvalidConfig {
        field: &'static str,
        value: String,
        expected: String,
    },
    #[error("fluid exchange: `{field}` has {len} entries, the grid has {expected} cells")]
    ExchangeLength {
        field: &'static str,
        len: usize,
        expected: usize,
    },
    #[error("fluid exchange: `{field}` = {value:e} in {cell}: expected {expected}")]
    InvalidExchange {
        field: &'static str,
        cell: CellLocation,
        value: f64,
        expected: &'static str,
    },
    /// An external fluid side (OpenFOAM) failed: its own message (process, log tail).
    #[error("{side} fluid side: {message}")]
    External { side: &'static str, message: String },
    #[error("fluid time step {dt:e} s: expected a positive, finite number")]
    InvalidTimeStep { dt: f64 },
    #[error(
        "fluid blow-up at t = {time:.6e} s: non-finite {quantity} in {cell} (CFL before the step {cfl:.3}, dt = {dt:.3e} s); lower the fluid time step (CFL <= 1 is safe) or raise fluid.piso_correctors"
    )]
    NonFinite {
        quantity: &'static str,
        cell: CellLocation,
        time: f64,
        dt: f64,
        cfl: f64,
    },
    #[error(
        "fluid blow-up at t = {time:.6e} s: Courant number {cfl:.3} in {cell} exceeds the limit {limit} (|u| = {speed:.4e} m/s, dt = {dt:.3e} s); lower the fluid time step to {suggested_dt:.3e} s or below"
    )]
    CflExceeded {
        cfl: f64,
        limit: f64,
        speed: f64,
        cell: CellLocation,
        time: f64,
        dt: f64,
        suggested_dt: f64,
    },
    #[error(
        "fluid pressure solve did not converge at t = {time:.6e} s: residual {residual:.3e} (volume fraction per step) in {cell} after {iterations} iterations, tolerance {tolerance:.3e}; lower the fluid time step, raise fluid.pressure_max_iterations or loosen fluid.pressure_tolerance"
    )]
    PressureNotConverged {
        iterations: usize,
        residual: f64,
        tolerance: f64,
        cell: CellLocation,
        time: f64,
    },
}

/// One fluid side, driven by the engine (it never calls the engine).
pub trait FluidSide {
    /// The cells the fields live on.
    fn cells(&self) -> FluidCells<'_>;
    /// The box grid the fields live on, if they do (not on an unstructured mesh).
    fn grid(&self) -> Option<&Grid> {
        match self.cells() {
            FluidCells::Grid(g) => Some(g),
            FluidCells::Mesh(_) => None,
        }
    }
    /// The cell of each point (None outside every cell), for sides whose cells the coupling
    /// cannot search itself ([`FluidCells::Mesh`]); a box-grid side is never asked.
    fn locate(&mut self, points: &[Vec3]) -> Result<&[Option<CellIndex>], FluidError> {
        let _ = points;
        Err(FluidError::External {
            side: "fluid",
            message:
                "this fluid side does not locate points: the coupling locates them on its grid"
                    .into(),
        })
    }
    /// Advances one fluid step of `dt` seconds with this step's coupling fields.
    fn advance(&mut self, dt: f64, exchange: &FluidExchange)
        -> Result<FluidStepReport, FluidError>;
    /// Interstitial velocity at cell centres, m/s (zero in solid cells).
    fn velocity(&self) -> &[Vec3];
    /// Pressure at cell centres, Pa (including the hydrostatic part when gravity acts on the
    /// fluid).
    fn pressure(&self) -> &[f64];
    /// Pressure gradient at cell centres, Pa/m.
    fn pressure_gradient(&self) -> &[Vec3];
    /// The pressure gradient the solids of each cell feel, Pa/m: the cell's own
    /// ([`FluidSide::pressure_gradient`]) unless the side takes the drag on other control
    /// volumes than the cells (the native staggered grid, model A:
    /// `fluid/native/solids_gradient.rs`), where it is the gradient of the cell's own halves
    /// of its faces' control volumes.
    fn solids_pressure_gradient(&self) -> &[Vec3] {
        self.pressure_gradient()
    }
    /// Cells marked solid.
    fn solid(&self) -> &[bool];
    /// Simulated time, s.
    fn time(&self) -> f64;
    /// Seconds spent per stage so far, by stage name.
    fn timing(&self) -> Vec<(&'static str, f64)>;
    /// Fluid volume flowing out through the box face `side` (0: min, 1: max) of `axis`,
    /// m^3/s (negative for inflow; 0 on a periodic axis; NaN where there is no box).
    fn boundary_flow_rate(&self, axis: usize, side: usize) -> f64;
    /// Ends the run cleanly (an external solver writes its last fields and stops).
    fn finish(&mut self) -> Result<(), FluidError> {
        Ok(())
    }
    /// Before [`FluidSide::save`]: an external solver writes what a restart starts from
    /// into the run directory `out` (OpenFOAM: its fields, copied beside checkpoint.bin).
    fn prepare_checkpoint(&mut self, _out: &std::path::Path) -> Result<(), FluidError> {
        Ok(())
    }
    /// Saves the side's complete state for a bit-exact restart into `cp`; false when the
    /// side cannot (an external solver keeps its state in its own process).
    fn save(&self, _cp: &mut Checkpoint) -> bool {
        false
    }
    /// Restores the state [`FluidSide::save`] wrote (same scene and plan).
    fn restore(&mut self, _cp: &Checkpoint) -> Result<(), FluidError> {
        Err(FluidError::External {
            side: "fluid",
            message: "this fluid side cannot restart from a checkpoint".into(),
        })
    }
}
