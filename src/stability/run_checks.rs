//! What the engine checked over a run (summary.json `checks`): the extremes of kinetic
//! energy, particle and fluid speeds and void fraction, and the worst balances.

use crate::particles::ParticleState;
use crate::vec3::{self, Vec3};
use serde::{Deserialize, Serialize};

/// What the engine checked over a run (summary.json `checks`): each the worst over the
/// checked steps, which are every CFD step of a run with a fluid and every sample interval
/// of a DEM-only run (whose native DEM checks its speed bound at every step itself). The
/// void fraction and the balances are filled by coupled runs only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunChecks {
    /// Steps (or DEM-only sample intervals) checked.
    pub steps: u64,
    /// Largest kinetic energy (translation + rotation) after any checked step, J.
    #[serde(with = "crate::output::finite_or_null")]
    pub kinetic_energy_max: f64,
    /// Largest particle speed after any checked step, m/s.
    #[serde(with = "crate::output::finite_or_null")]
    pub particle_speed_max: f64,
    /// Largest fluid speed after any CFD step, m/s (NaN without fluid).
    #[serde(with = "crate::output::finite_or_null")]
    pub fluid_speed_max: f64,
    /// Smallest and largest void fraction of any cell (NaN without coupling).
    #[serde(with = "crate::output::finite_or_null")]
    pub void_fraction_min: f64,
    #[serde(with = "crate::output::finite_or_null")]
    pub void_fraction_max: f64,
    /// Worst [`volume_imbalance`] (NaN without coupling).
    #[serde(with = "crate::output::finite_or_null")]
    pub volume_imbalance_max: f64,
    /// Worst [`exchange_imbalance`] (NaN without two-way coupling).
    #[serde(with = "crate::output::finite_or_null")]
    pub exchange_imbalance_max: f64,
}

impl Default for RunChecks {
    fn default() -> Self {
        RunChecks {
            steps: 0,
            kinetic_energy_max: 0.0,
            particle_speed_max: 0.0,
            fluid_speed_max: f64::NAN,
            void_fraction_min: f64::NAN,
            void_fraction_max: f64::NAN,
            volume_imbalance_max: f64::NAN,
            exchange_imbalance_max: f64::NAN,
        }
    }
}

/// NaN-aware max/min: a NaN so far is replaced, a NaN value poisons (so it shows).
fn worse_max(acc: f64, x: f64) -> f64 {
    if acc.is_nan() || x.is_nan() || x > acc {
        x
    } else {
        acc
    }
}
fn worse_min(acc: f64, x: f64) -> f64 {
    if acc.is_nan() || x.is_nan() || x < acc {
        x
    } else {
        acc
    }
}

impl RunChecks {
    /// Counts a checked step (or chunk of DEM steps).
    pub fn step(&mut self) {
        self.steps += 1;
    }
    /// Records the particles after a step.
    pub fn particles(&mut self, s: &ParticleState) {
        let ke = crate::metrics::kinetic_energy(s);
        self.kinetic_energy_max = worse_max(self.kinetic_energy_max, ke);
        let v = s
            .velocity
            .iter()
            .map(|v| vec3::norm(*v))
            .fold(0.0, worse_max);
        self.particle_speed_max = worse_max(self.particle_speed_max, v);
    }
    /// Records the fluid velocity after a step.
    pub fn fluid(&mut self, velocity: &[Vec3]) {
        let u = velocity.iter().map(|u| vec3::norm(*u)).fold(0.0, worse_max);
        self.fluid_speed_max = worse_max(self.fluid_speed_max, u);
    }
    /// Records a coupling step's void fraction and balances.
    pub fn coupling(&mut self, void_fraction: &[f64], volume: f64, exchange: Option<f64>) {
        for e in void_fraction {
            self.void_fraction_min = worse_min(self.void_fraction_min, *e);
            self.void_fraction_max = worse_max(self.void_fraction_max, *e);
        }
        self.volume_imbalance_max = worse_max(self.volume_imbalance_max, volume);
        if let Some(x) = exchange {
            self.exchange_imbalance_max = worse_max(self.exchange_imbalance_max, x);
        }
    }
}
