//! The native fluid's state in a checkpoint (bit-exact restart): the face velocities, the
//! pressure, the cell fields derived from them (the solids' gradient among them, which also
//! depends on the last exchange), the face void fractions and mass fluxes of
//! the last step, the time and the last Courant number. The momentum systems, the pressure
//! matrix and its factor are rebuilt by every step, so they are not kept.

use crate::fluid::native::NativeFluid;
use crate::fluid::FluidError;
use crate::output::checkpoint::Checkpoint;
use crate::vec3::{flatten, unflatten};

const AXES: [&str; 3] = ["x", "y", "z"];

fn bad(reason: String) -> FluidError {
    FluidError::InvalidConfig {
        field: "checkpoint",
        value: reason,
        expected: "a checkpoint of this scene's native fluid".into(),
    }
}

impl NativeFluid {
    pub(super) fn save_state(&self, cp: &mut Checkpoint) {
        for d in 0..3 {
            cp.put_f64(&format!("fluid.u_{}", AXES[d]), &self.u[d]);
            cp.put_f64(&format!("fluid.eps_face_{}", AXES[d]), &self.eps_face[d]);
            cp.put_f64(&format!("fluid.mass_flux_{}", AXES[d]), &self.mass_flux[d]);
        }
        cp.put_f64("fluid.p", &self.p);
        cp.put_f64("fluid.velocity", &flatten(&self.velocity));
        cp.put_f64("fluid.pressure_gradient", &flatten(&self.pressure_gradient));
        cp.put_f64(
            "fluid.solids_pressure_gradient",
            &flatten(&self.solids_pressure_gradient),
        );
        cp.put_f64("fluid.clock", &[self.time, self.last_cfl]);
    }

    pub(super) fn restore_state(&mut self, cp: &Checkpoint) -> Result<(), FluidError> {
        let get = |name: &str, len: usize| -> Result<Vec<f64>, FluidError> {
            let v = cp.get_f64(name).map_err(|e| bad(e.to_string()))?;
            if v.len() != len {
                return Err(bad(format!(
                    "{name} has {} values where this scene's grid needs {len}: the checkpoint was written by another scene or plan",
                    v.len()
                )));
            }
            Ok(v.to_vec())
        };
        for d in 0..3 {
            let n = self.u[d].len();
            self.u[d] = get(&format!("fluid.u_{}", AXES[d]), n)?;
            self.eps_face[d] = get(&format!("fluid.eps_face_{}", AXES[d]), n)?;
            self.mass_flux[d] = get(&format!("fluid.mass_flux_{}", AXES[d]), n)?;
        }
        let cells = self.p.len();
        self.p = get("fluid.p", cells)?;
        self.velocity = unflatten(&get("fluid.velocity", 3 * cells)?);
        self.pressure_gradient = unflatten(&get("fluid.pressure_gradient", 3 * cells)?);
        // Empty where the solids feel the cell's gradient (solids_gradient.rs).
        let solids = cp
            .get_f64("fluid.solids_pressure_gradient")
            .map_err(|e| bad(e.to_string()))?;
        if !(solids.is_empty() || solids.len() == 3 * cells) {
            return Err(bad(format!(
                "fluid.solids_pressure_gradient has {} values where this scene's grid needs 0 or {}",
                solids.len(),
                3 * cells
            )));
        }
        self.solids_pressure_gradient = unflatten(solids);
        let clock = get("fluid.clock", 2)?;
        self.time = clock[0];
        self.last_cfl = clock[1];
        self.pcg.invalidate();
        Ok(())
    }
}
