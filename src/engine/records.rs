//! What a run writes as it goes: the rows of `timeseries.csv` (without and with a fluid), the
//! VTK frames of the particles and the fluid with their ParaView collections, and the state
//! kept at each sample for the checkpoint of a run that fails (the restartable checkpoint is
//! the run loop's, `run_loop/checkpoint.rs`).

use crate::engine::failure;
use crate::engine::sides::Dem;
use crate::engine::{io, RunError};
use crate::fluid::{FluidSide, FluidStepReport};
use crate::metrics::kinetic_energy;
use crate::output::checkpoint::Checkpoint;
use crate::output::csv::TimeSeries;
use crate::output::vtk::{write_fluid_vti, write_particles_vtp, CellField, PvdCollection};
use crate::particles::ParticleSide;
use crate::vec3;
use std::path::Path;

/// A ParaView collection `out/FILE` with its frames in `out/vtk/`, when `enabled`.
pub fn vtk_collection(
    enabled: bool,
    out: &Path,
    file: &str,
) -> Result<Option<PvdCollection>, RunError> {
    if !enabled {
        return Ok(None);
    }
    std::fs::create_dir_all(out.join("vtk")).map_err(|e| io(out, e))?;
    Ok(Some(PvdCollection::new(&out.join(file))))
}

/// The particle side's row of a run without a fluid: time, kinetic energy, largest speed,
/// mean height, contacts, particles, the first particle's height and vertical velocity.
pub fn particle_row(dem: &dyn ParticleSide) -> [f64; 8] {
    let s = dem.state();
    let n = s.len().max(1) as f64;
    let max_speed = s
        .velocity
        .iter()
        .map(|v| vec3::norm(*v))
        .fold(0.0, f64::max);
    let mean_height = s.position.iter().map(|x| x[2]).sum::<f64>() / n;
    let k = dem.diagnostics().first_particle_index;
    let (z0, vz0) = if k < s.len() {
        (s.position[k][2], s.velocity[k][2])
    } else {
        (f64::NAN, f64::NAN)
    };
    [
        dem.time(),
        kinetic_energy(s),
        max_speed,
        mean_height,
        dem.diagnostics().active_contacts as f64,
        s.len() as f64,
        z0,
        vz0,
    ]
}

/// The row of a run with a fluid: time, the particles' kinetic energy, mean height and first
/// particle (NaN without particles), the pressure drop `dp`, the largest fluid speed and the
/// last fluid step's pressure iterations and continuity error.
pub fn coupled_row(
    dem: Option<&dyn ParticleSide>,
    fluid: &dyn FluidSide,
    dp: f64,
    report: &FluidStepReport,
) -> [f64; 9] {
    let (ke, mean_h, z0, vz0) = match dem {
        Some(d) => {
            let s = d.state();
            let k = d.diagnostics().first_particle_index;
            let n = s.len().max(1) as f64;
            let (z0, vz0) = if k < s.len() {
                (s.position[k][2], s.velocity[k][2])
            } else {
                (f64::NAN, f64::NAN)
            };
            (
                kinetic_energy(s),
                s.position.iter().map(|x| x[2]).sum::<f64>() / n,
                z0,
                vz0,
            )
        }
        None => (0.0, f64::NAN, f64::NAN, f64::NAN),
    };
    let max_u = fluid
        .velocity()
        .iter()
        .map(|u| vec3::norm(*u))
        .fold(0.0, f64::max);
    [
        fluid.time(),
        ke,
        mean_h,
        z0,
        vz0,
        dp,
        max_u,
        report.pressure_iterations as f64,
        report.continuity_error,
    ]
}

/// Writes a row if there is a time series.
pub fn write_row(series: &mut Option<TimeSeries>, row: &[f64]) -> Result<(), RunError> {
    if let Some(ts) = series {
        ts.row(row)?;
    }
    Ok(())
}

/// The particles' frame `vtk/particles_STEP.vtp` at time `t`, added to the collection.
pub fn particle_frame(
    pvd: &mut Option<PvdCollection>,
    out: &Path,
    dem: &dyn ParticleSide,
    step: u64,
    t: f64,
) -> Result<(), RunError> {
    if let Some(p) = pvd {
        let name = format!("vtk/particles_{step:09}.vtp");
        write_particles_vtp(&out.join(&name), dem.state(), &[])?;
        p.add(t, &name)?;
    }
    Ok(())
}

/// The fluid's frame `vtk/fluid_STEP.vti` (void fraction, velocity, pressure, its gradient)
/// on the box grid, added to the collection. Nothing on a mesh (OpenFOAM writes its fields
/// into its case).
pub fn fluid_frame(
    pvd: &mut Option<PvdCollection>,
    out: &Path,
    fluid: &dyn FluidSide,
    void_fraction: Option<&[f64]>,
    step: u64,
) -> Result<(), RunError> {
    let (Some(p), Some(grid)) = (pvd, fluid.grid()) else {
        return Ok(());
    };
    let name = format!("vtk/fluid_{step:09}.vti");
    let ones;
    let eps = match void_fraction {
        Some(e) => e,
        None => {
            ones = vec![1.0; grid.len()];
            &ones
        }
    };
    write_fluid_vti(
        &out.join(&name),
        grid,
        &[
            CellField {
                name: "void_fraction",
                components: 1,
                values: eps,
            },
            CellField {
                name: "velocity",
                components: 3,
                values: &vec3::flatten(fluid.velocity()),
            },
            CellField {
                name: "pressure",
                components: 1,
                values: fluid.pressure(),
            },
            CellField {
                name: "pressure_gradient",
                components: 3,
                values: &vec3::flatten(fluid.pressure_gradient()),
            },
        ],
    )?;
    p.add(fluid.time(), &name)?;
    Ok(())
}

/// The state kept at a sample for the checkpoint written if the run fails later, with its
/// time (a side without a restartable checkpoint): without a fluid, the side's particle
/// arrays; with a fluid, the particles, the fluid's fields and the void fraction, for
/// inspection.
pub fn good_state(
    dem: Option<&Dem>,
    fluid: Option<(&dyn FluidSide, Option<&[f64]>)>,
) -> Result<(Checkpoint, f64), RunError> {
    let mut cp = Checkpoint::new();
    let Some((fluid, void_fraction)) = fluid else {
        let dem = dem.expect("a run without a fluid has particles");
        let t = dem.side().time();
        failure::put_state(&mut cp, dem.side().state(), t);
        return Ok((cp, t));
    };
    if let Some(d) = dem {
        failure::put_state(&mut cp, d.side().state(), fluid.time());
    }
    cp.put_f64("fluid.time", &[fluid.time()]);
    cp.put_f64("fluid.velocity", &vec3::flatten(fluid.velocity()));
    cp.put_f64("fluid.pressure", fluid.pressure());
    if let Some(eps) = void_fraction {
        cp.put_f64("coupling.void_fraction", eps);
    }
    Ok((cp, fluid.time()))
}
