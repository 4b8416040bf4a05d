//! The particle side: the [`ParticleSide`] trait the engine drives, the plain particle
//! arrays it hands out, the initial particles a scene inserts, and the native DEM.

pub mod contact_law;
pub mod insert;
pub mod native;
pub mod quaternion;

use crate::vec3::Vec3;

/// Stable identity of a particle across the API and backend boundary (dense indices are
/// used inside kernels).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct ParticleId(pub u64);

/// Initial particles, one entry per particle in every array (structure of arrays).
/// Material is the index into the scene's `materials` table in its (alphabetical) order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InitialParticles {
    pub position: Vec<Vec3>,
    pub velocity: Vec<Vec3>,
    pub angular_velocity: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub material: Vec<u16>,
}

impl InitialParticles {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// The particle state a side exposes after each advance: positions, velocities and sizes
/// in SI units, by dense index, with the stable id of each row.
#[derive(Debug, Clone, Default)]
pub struct ParticleState {
    pub id: Vec<ParticleId>,
    pub position: Vec<Vec3>,
    pub velocity: Vec<Vec3>,
    pub angular_velocity: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Moment of inertia of each sphere, kg m^2.
    pub inertia: Vec<f64>,
    pub material: Vec<u16>,
}

impl ParticleState {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Contact bookkeeping the metrics may ask for, computed at the last force evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactDiagnostics {
    /// Number of active particle-particle and particle-wall contacts.
    pub active_contacts: usize,
    /// Contacts that involve the particle with id 0.
    pub first_particle_contacts: usize,
    /// Dense index of the particle with id 0 in the current state (`usize::MAX`: gone).
    pub first_particle_index: usize,
    /// Elastic energy stored in the normal springs, J.
    pub elastic_energy: f64,
    /// Total force the walls (`[[walls]]` and the domain's solid faces) put on the
    /// particles, N; `None` where the particle side does not report it (LIGGGHTS).
    pub wall_force: Option<Vec3>,
}

/// Fluid forces on the particles for the coming DEM steps, by dense index of the current
/// state: an explicit force (N), and the implicit drag F = K_p (u_f - v) with the particle's
/// drag coefficient K_p (kg/s) and the fluid velocity it sees (m/s), applied implicitly in v
/// at every DEM step (what keeps particles with response times m/K_p below the DEM step
/// stable; as LIGGGHTS's `couple/cfd/force/implicit`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FluidLoad {
    pub explicit: Vec<Vec3>,
    pub drag_coefficient: Vec<f64>,
    pub fluid_velocity: Vec<Vec3>,
    /// Fluid torque on each particle, N m (large bodies only); empty when no particle has
    /// one. Applied when the plan integrates rotation.
    pub explicit_torque: Vec<Vec3>,
}

/// Errors of the particle side (native or external). Exit code 1.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    #[error(
        "particle {id} at {} m, t = {time:.6e} s, has a non-finite {quantity}; the DEM step {dt:.3e} s is probably too large for the contact stiffness: lower dem.time_step or dem.auto_fraction",
        fmt_position(position)
    )]
    NonFinite {
        id: u64,
        position: Vec3,
        time: f64,
        quantity: &'static str,
        dt: f64,
    },
    #[error(
        "particle {a} at {} m and {with} overlap by {overlap_fraction:.3} of the smaller radius at t = {time:.6e} s (limit {limit:.2}); the step is too large or the particles are too soft: lower dem.time_step or raise youngs_modulus",
        fmt_position(position)
    )]
    ExcessiveOverlap {
        a: u64,
        position: Vec3,
        /// `particle ID` or `wall `LABEL``.
        with: String,
        overlap_fraction: f64,
        limit: f64,
        time: f64,
    },
    #[error(
        "particle {id} at {} m moves at {speed:.4e} m/s at t = {time:.6e} s, beyond the speed bound {limit:.4e} m/s ({source_detail}); the integration is diverging: lower dem.time_step (now {dt:.3e} s) or dem.auto_fraction, or check the initial overlaps and velocities",
        fmt_position(position)
    )]
    SpeedBound {
        id: u64,
        position: Vec3,
        speed: f64,
        limit: f64,
        source_detail: String,
        time: f64,
        dt: f64,
    },
    #[error(
        "particle {id} left the domain through the open face {face} at {} m, t = {time:.6e} s, and domain.on_exit = \"error\"; set domain.on_exit = \"remove\" to remove and count such particles, or close the face",
        fmt_position(position)
    )]
    LeftDomain {
        id: u64,
        position: Vec3,
        face: &'static str,
        time: f64,
    },
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// An external particle side failed (its process died, stopped answering, refused
    /// the deck); the message names the command, the log and the code's own error.
    #[error("--particles {side}: {message}")]
    External { side: &'static str, message: String },
}

/// `(x, y, z)` with four significant digits.
pub fn fmt_position(x: &Vec3) -> String {
    format!("({:.4e}, {:.4e}, {:.4e})", x[0], x[1], x[2])
}

/// One particle side, driven by the engine (it never calls the engine).
pub trait ParticleSide {
    /// Advances `steps` DEM steps.
    fn advance(&mut self, steps: u64) -> Result<(), DemError>;
    /// The current particles.
    fn state(&self) -> &ParticleState;
    /// Simulated time, s.
    fn time(&self) -> f64;
    /// DEM steps done since the start (including before a restart).
    fn steps_done(&self) -> u64;
    /// Contact bookkeeping from the last force evaluation.
    fn diagnostics(&self) -> ContactDiagnostics;
    /// Seconds spent per stage so far, by stage name.
    fn timing(&self) -> Vec<(&'static str, f64)>;
    /// How many times each stage has run, by stage name.
    fn stage_calls(&self) -> Vec<(&'static str, u64)>;
    /// Particles removed through open faces so far.
    fn removed(&self) -> u64;
    /// Sets the fluid forces for the following steps (arrays by the current dense index).
    fn set_fluid_load(&mut self, load: FluidLoad);
    /// Removes the particles flagged in `gone` (by the current dense index) and counts them
    /// in [`ParticleSide::removed`]; used when the fluid mesh lost them (an OpenFOAM case's
    /// own mesh, `domain.on_exit = "remove"`). Sides that cannot remove on request say so.
    fn remove_particles(&mut self, gone: &[bool]) -> Result<(), DemError> {
        let _ = gone;
        Err(DemError::External {
            side: "liggghts",
            message: "this particle side cannot remove particles on request in this version; set domain.on_exit = \"error\" or use the native particle side".into(),
        })
    }
    /// What exchanging with an external side cost, for summary.json's `exchange` (empty
    /// for a side in this process).
    fn exchange_cost(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// One line on that cost for the end of the run.
    fn exchange_note(&self) -> Option<String> {
        None
    }
}
