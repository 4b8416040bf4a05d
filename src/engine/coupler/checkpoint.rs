//! The coupling's running state in a checkpoint (bit-exact restart of a coupled run): the
//! void fractions of this and the previous step (the fluid's d(eps)/dt), the virtual mass's
//! memory (the previous fluid velocity and, by particle id, the particles' velocities and
//! forces), what the coupling lost so far, the last balances and the large bodies' memory
//! ([`crate::engine::body_coupling`]), and the particles' cells and weights (a frozen bed
//! spreads only at its first step). The other buffers are rebuilt by every step; a frozen
//! bed spreads once more after a restart, which rebuilds what its first step derived from
//! the positions (the neighbourhood's void fractions, the large bodies' cells).

use crate::engine::coupler::Coupler;
use crate::grid::CellIndex;
use crate::output::checkpoint::Checkpoint;
use crate::output::OutputError;
use crate::particles::ParticleId;
use crate::vec3::{flatten, unflatten};

impl Coupler {
    /// Saves the running state into `cp`.
    pub fn save(&self, cp: &mut Checkpoint) {
        cp.put_f64("coupling.eps", &self.eps);
        cp.put_f64("coupling.eps_old", &self.eps_old);
        cp.put_f64("coupling.eps_fluid", &self.eps_fluid);
        cp.put_f64("coupling.eps_fluid_old", &self.eps_fluid_old);
        cp.put_f64(
            "coupling.velocity_old",
            &flatten(&self.derived.velocity_old),
        );
        let (id, velocity, force) = self.history.parts();
        cp.put_u64(
            "coupling.history_id",
            &id.iter().map(|i| i.0).collect::<Vec<_>>(),
        );
        cp.put_f64("coupling.history_velocity", &flatten(velocity));
        cp.put_f64("coupling.history_force", &flatten(force));
        let l = &self.losses;
        cp.put_f64(
            "coupling.losses",
            &[
                l.volume_outside,
                l.volume_clamped,
                l.worst_clamp_fraction,
                l.volume_stranded,
                self.last_volume_imbalance,
                self.last_exchange_imbalance,
            ],
        );
        cp.put_u64(
            "coupling.counters",
            &[l.cells_clamped, u64::from(self.first)],
        );
        if let Some(b) = &self.bodies {
            b.save(cp);
        }
        // A frozen bed spreads once, at its first step: its cells and weights are kept.
        let solid = &self.solid;
        cp.put_f64("coupling.solid_volume", &solid.solid_volume);
        let pc = &solid.particle_cells;
        cp.put_u64(
            "coupling.particle_offsets",
            &pc.offsets.iter().map(|o| *o as u64).collect::<Vec<_>>(),
        );
        cp.put_u64(
            "coupling.particle_cells",
            &pc.cells.iter().map(|c| u64::from(c.0)).collect::<Vec<_>>(),
        );
        cp.put_f64("coupling.particle_weights", &pc.weights);
        cp.put_f64(
            "coupling.spread_report",
            &[
                solid.report.particles_outside as f64,
                solid.report.volume_outside,
            ],
        );
    }

    /// Restores the state [`Coupler::save`] wrote.
    pub fn restore(&mut self, cp: &Checkpoint) -> Result<(), OutputError> {
        let cells = self.eps.len();
        let sized = |name: &str, len: usize| -> Result<Vec<f64>, OutputError> {
            let v = cp.get_f64(name)?;
            if v.len() != len {
                return Err(OutputError::BadCheckpoint {
                    path: "checkpoint".into(),
                    reason: format!(
                        "{name} has {} values where this scene's coupling needs {len}: the checkpoint was written by another scene or plan",
                        v.len()
                    ),
                });
            }
            Ok(v.to_vec())
        };
        self.eps = sized("coupling.eps", cells)?;
        self.eps_old = sized("coupling.eps_old", cells)?;
        self.eps_fluid = cp.get_f64("coupling.eps_fluid")?.to_vec();
        self.eps_fluid_old = cp.get_f64("coupling.eps_fluid_old")?.to_vec();
        self.derived.velocity_old = unflatten(cp.get_f64("coupling.velocity_old")?);
        let id: Vec<ParticleId> = cp
            .get_u64("coupling.history_id")?
            .iter()
            .map(|i| ParticleId(*i))
            .collect();
        let velocity = unflatten(cp.get_f64("coupling.history_velocity")?);
        let force = unflatten(cp.get_f64("coupling.history_force")?);
        self.history.set_parts(id, velocity, force);
        let losses = sized("coupling.losses", 6)?;
        let counters = cp.get_u64("coupling.counters")?;
        let l = &mut self.losses;
        l.volume_outside = losses[0];
        l.volume_clamped = losses[1];
        l.worst_clamp_fraction = losses[2];
        l.volume_stranded = losses[3];
        self.last_volume_imbalance = losses[4];
        self.last_exchange_imbalance = losses[5];
        l.cells_clamped = counters.first().copied().unwrap_or(0);
        self.first = counters.get(1).copied().unwrap_or(1) != 0;
        self.restored = true;
        if let Some(b) = &mut self.bodies {
            b.restore(cp)?;
        }
        let solid = &mut self.solid;
        solid.solid_volume = cp.get_f64("coupling.solid_volume")?.to_vec();
        let pc = &mut solid.particle_cells;
        pc.offsets = cp
            .get_u64("coupling.particle_offsets")?
            .iter()
            .map(|o| *o as usize)
            .collect();
        pc.cells = cp
            .get_u64("coupling.particle_cells")?
            .iter()
            .map(|c| CellIndex(*c as u32))
            .collect();
        pc.weights = cp.get_f64("coupling.particle_weights")?.to_vec();
        let report = sized("coupling.spread_report", 2)?;
        solid.report.particles_outside = report[0] as usize;
        solid.report.volume_outside = report[1];
        let (entries, weights) = (pc.offsets.last().copied().unwrap_or(0), pc.weights.len());
        if pc.cells.len() != weights
            || entries != weights
            || pc.cells.iter().any(|c| c.0 as usize >= cells)
        {
            return Err(OutputError::BadCheckpoint {
                path: "checkpoint".into(),
                reason: "coupling.particle_*: the particles' cells do not fit this scene's grid"
                    .into(),
            });
        }
        Ok(())
    }
}
