//! A run's restartable checkpoint: written (the sides' complete state, the coupled run's
//! own state, the observer, the plan's fingerprint and the totals so far) and read back on
//! `--restart`, the outputs resumed at the checkpoint's time. What a restart may change is
//! [`crate::engine::restart`]'s to say.

use crate::engine::records::vtk_collection;
use crate::engine::restart::{self, Totals};
use crate::engine::run_loop::{FluidRun, Run};
use crate::engine::sides::Dem;
use crate::engine::{RunError, CHECKPOINT_FILE};
use crate::metrics::Observer;
use crate::output::checkpoint::Checkpoint;
use crate::output::csv::TimeSeries;
use crate::output::vtk::PvdCollection;
use crate::particles::ParticleSide;
use crate::plan::Plan;
use std::path::{Path, PathBuf};

/// A checkpoint read for `--restart`, checked against the plan.
pub(super) struct Restart {
    pub cp: Checkpoint,
    pub totals: Totals,
    pub path: PathBuf,
}

/// Reads the checkpoint at `path` and checks it against `plan` ([`restart::check`]).
pub(super) fn read(plan: &Plan, path: &Path) -> Result<Restart, RunError> {
    let cp = Checkpoint::read(path).map_err(|e| RunError::Restart {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let totals = restart::check(plan, &cp, path)?;
    Ok(Restart {
        cp,
        totals,
        path: path.to_path_buf(),
    })
}

fn restart_error(r: &Restart, reason: String) -> RunError {
    RunError::Restart {
        path: r.path.clone(),
        reason,
    }
}

/// Restores the native DEM and the observer; the particles' time.
pub(super) fn restore_particles(
    r: &Restart,
    dem: Option<&mut Dem>,
    observer: &mut Observer,
) -> Result<f64, RunError> {
    let json =
        r.cp.get_json("engine.observer")
            .map_err(|e| restart_error(r, e.to_string()))?;
    *observer = serde_json::from_value(json.clone())
        .map_err(|e| restart_error(r, format!("engine.observer: {e}")))?;
    match dem {
        Some(Dem::Native(native)) => {
            native
                .restore(&r.cp)
                .map_err(|e| restart_error(r, e.to_string()))?;
            Ok(native.time())
        }
        // Built from its restart file (sides::Dem::build).
        Some(Dem::Liggghts(l)) => Ok(l.time()),
        Some(_) => unreachable!("restart is refused for other sides (sides::check)"),
        None => Ok(f64::NAN),
    }
}

/// Restores a coupled run: the particles, the fluid side, the coupling, the averages, the
/// bed statistics and the loop's counters.
pub(super) fn restore(
    r: &Restart,
    dem: Option<&mut Dem>,
    fluid: &mut FluidRun,
    observer: &mut Observer,
) -> Result<(), RunError> {
    restore_particles(r, dem, observer)?;
    let e = |e: crate::output::OutputError| restart_error(r, e.to_string());
    fluid
        .side
        .restore(&r.cp)
        .map_err(|x| restart_error(r, x.to_string()))?;
    if let Some(c) = &mut fluid.coupler {
        c.restore(&r.cp).map_err(e)?;
    }
    fluid.averages.restore(&r.cp).map_err(e)?;
    if let Some(b) = &mut fluid.bed {
        b.restore(&r.cp).map_err(e)?;
    }
    let counters = r.cp.get_u64("engine.coupled").map_err(e)?;
    if counters.len() != 2 {
        return Err(restart_error(
            r,
            "engine.coupled: expected 2 counters".into(),
        ));
    }
    fluid.steps_done = counters[0];
    fluid.outside_mesh = counters[1];
    Ok(())
}

/// A time series: new, or resumed at the restart's time `t`. With `rows` (the rows the
/// checkpoint's run had written, and the checkpoint), a file that holds fewer rows up to
/// `t` (cut short) is refused: the series would have a gap. A longer file is cut at `t`.
pub(super) fn series(
    path: &Path,
    columns: &[&str],
    t: Option<f64>,
    rows: Option<(u64, &PathBuf)>,
) -> Result<TimeSeries, RunError> {
    let Some(t) = t else {
        return Ok(TimeSeries::create(path, columns)?);
    };
    let existed = path.exists();
    let series = TimeSeries::resume(path, columns, t)?;
    if let (Some((want, cp)), true) = (rows, existed) {
        if series.rows() != want {
            return Err(RunError::Restart {
                path: cp.clone(),
                reason: format!(
                    "{} holds {} row(s) up to the checkpoint's time t = {t:e} s, where the run that wrote the checkpoint had written {want}: the file was cut short or replaced, and the resumed series would have a gap; restart into a new --out directory, or put back the whole file",
                    path.display(),
                    series.rows()
                ),
            });
        }
    }
    Ok(series)
}

/// A VTK collection: none, new, or resumed at the restart's time `t`.
pub(super) fn collection(
    enabled: bool,
    out: &Path,
    file: &str,
    t: Option<f64>,
) -> Result<Option<PvdCollection>, RunError> {
    let pvd = vtk_collection(enabled, out, file)?;
    match (pvd, t) {
        (Some(_), Some(t)) => Ok(Some(PvdCollection::resume(&out.join(file), t)?)),
        (pvd, _) => Ok(pvd),
    }
}

impl Run<'_> {
    /// The totals so far.
    fn totals(&self) -> Totals {
        Totals {
            checks: self.checks,
            series_rows: self.series.as_ref().map_or(0, TimeSeries::rows),
        }
    }

    /// The restartable checkpoint of the run's present state ([`Run::restartable`] runs).
    pub(super) fn checkpoint(&self) -> Result<Checkpoint, RunError> {
        let mut cp = Checkpoint::new();
        if let Some(Dem::Native(native)) = &self.dem {
            native.save(&mut cp);
        }
        let json = serde_json::to_value(&self.observer).map_err(|e| RunError::Restart {
            path: self.out.join(CHECKPOINT_FILE),
            reason: e.to_string(),
        })?;
        cp.put_json("engine.observer", &json);
        if let Some(f) = &self.fluid {
            f.side.save(&mut cp);
            if let Some(c) = &f.coupler {
                c.save(&mut cp);
            }
            f.averages.save(&mut cp);
            if let Some(b) = &f.bed {
                b.save(&mut cp);
            }
            cp.put_u64("engine.coupled", &[f.steps_done, f.outside_mesh]);
        }
        restart::put(&mut cp, self.plan, &self.totals());
        Ok(cp)
    }

    /// Writes [`Run::checkpoint`] to `OUT/checkpoint.bin`; LIGGGHTS in-process writes its
    /// restart file beside it, OpenFOAM a copy of its fields.
    pub(super) fn write_checkpoint(&mut self) -> Result<(), RunError> {
        if let Some(f) = &mut self.fluid {
            f.side
                .prepare_checkpoint(self.out)
                .map_err(|source| RunError::Fluid {
                    source: Box::new(source),
                    out_dir: self.out.to_path_buf(),
                })?;
        }
        let mut cp = self.checkpoint()?;
        if let Some(Dem::Liggghts(l)) = &mut self.dem {
            l.save(&mut cp, self.out)
                .map_err(|source| RunError::Liggghts {
                    source: Box::new(source),
                    out_dir: self.out.to_path_buf(),
                })?;
        }
        cp.write(&self.out.join(CHECKPOINT_FILE))?;
        Ok(())
    }
}
