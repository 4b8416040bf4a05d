//! The end of a run: the metrics measured on the fluid, the warnings, the failure's
//! checkpoint (the last good sample) or the native DEM's final one, the summary, the plots.

use crate::engine::bed_stats;
use crate::engine::failure;
use crate::engine::report::{self, Ending};
use crate::engine::run_loop::Run;
use crate::engine::sides::Dem;
use crate::engine::{RunError, CHECKPOINT_FILE, SUMMARY_FILE, TIME_SERIES_FILE, TIME_SERIES_PLOT};
use crate::output::plot;
use crate::output::summary::Summary;
use std::collections::BTreeMap;

impl Run<'_> {
    /// The failure's checkpoint (the last good sample) and what it holds.
    pub(super) fn failure_checkpoint(&self) -> (&'static str, String) {
        let t = self.last_good.1;
        match (&self.fluid, &self.dem) {
            (None, Some(Dem::Native(_))) => (
                CHECKPOINT_FILE,
                format!(
                    "the native DEM's complete state at the last good sample, t = {t:.6e} s (restartable with --restart)"
                ),
            ),
            (None, _) => (
                failure::FAILURE_CHECKPOINT_FILE,
                format!(
                    "the particles (state.*: id, position, velocity, angular velocity, radius, mass) at the last good sample, t = {t:.6e} s"
                ),
            ),
            (Some(f), _) => (
                failure::FAILURE_CHECKPOINT_FILE,
                format!(
                    "the last good sample, t = {t:.6e} s: {}the fluid (fluid.velocity, fluid.pressure{}); for inspection (a coupled run cannot be restarted in this version)",
                    if self.dem.is_some() {
                        "the particles (state.*: id, position, velocity, angular velocity, radius, mass) and "
                    } else {
                        ""
                    },
                    if f.coupler.is_some() {
                        ", coupling.void_fraction"
                    } else {
                        ""
                    }
                ),
            ),
        }
    }

    /// The time series' plot, `(run failed)` in its title when it did.
    pub(super) fn plot(&mut self, failed: bool) -> Result<(), RunError> {
        if !self.plan.output.csv {
            return Ok(());
        }
        drop(self.series.take());
        let title = if failed {
            format!("{}: time series (run failed)", self.plan.name)
        } else {
            format!("{}: time series", self.plan.name)
        };
        let plotted = plot::plot_time_series(
            &self.out.join(TIME_SERIES_FILE),
            &self.out.join(TIME_SERIES_PLOT),
            &title,
        );
        // Best effort for a failed run: a plot of the rows so far (none, if it failed at once).
        if !failed {
            plotted?;
        }
        Ok(())
    }

    /// The end of the run: metrics measured on the fluid, warnings, the failure's checkpoint
    /// or the final one, the summary, the plots.
    pub(super) fn finish(mut self) -> Result<Summary, RunError> {
        self.progress.finish();
        let plan = self.plan;
        let mut coupled = BTreeMap::new();
        if let Some(f) = &self.fluid {
            let state = self.dem.as_ref().map(|d| d.side().state());
            f.averages.finish(
                plan,
                f.side.as_ref(),
                f.coupler.as_ref(),
                state,
                &mut coupled,
            );
            if let Some(b) = &f.bed {
                b.finish(&mut coupled);
                if f.bed_series.is_some() {
                    plot::plot_time_series(
                        &self.out.join(bed_stats::BED_FILE),
                        &self.out.join(bed_stats::BED_PLOT),
                        &format!("{}: bed height and plugs", plan.name),
                    )?;
                }
            }
            if let Some(c) = &f.coupler {
                report::loss_warnings(c, &mut self.warnings);
            }
            if f.outside_mesh > 0 {
                self.warnings.push(format!(
                    "{} particle(s) were outside every cell of the OpenFOAM mesh and were removed (domain.on_exit = \"remove\")",
                    f.outside_mesh
                ));
            }
        }
        if let Some(mut d) = self.diagnosis.take() {
            // Keep what was written; the state at the failure is not trustworthy, so the
            // checkpoint holds the last good sample.
            self.warnings.push(format!("run stopped: {}", d.message));
            let (file, contents) = self.failure_checkpoint();
            if self
                .last_good
                .0
                .contains(crate::engine::restart::FINGERPRINT)
            {
                let at = serde_json::json!({ "message": d.message });
                self.last_good
                    .0
                    .put_json(crate::engine::restart::AFTER_FAILURE, &at);
            }
            self.last_good.0.write(&self.out.join(file))?;
            d.checkpoint = Some(file.into());
            d.checkpoint_contents = Some(contents);
            self.diagnosis = Some(d);
        } else if self.restartable {
            self.write_checkpoint()?;
        }
        let failed = self.diagnosis.is_some();
        let status = if failed {
            "failed"
        } else if self.interrupted {
            self.warnings.push(format!(
                "run interrupted by a signal at t = {:.6e} s{}",
                self.time(),
                if self.restartable {
                    "; continue it with --restart OUT/checkpoint.bin"
                } else {
                    " (this run writes no checkpoint to continue from)"
                }
            ));
            "interrupted"
        } else if self.done() < self.total {
            "stopped"
        } else {
            "completed"
        };
        let summary = report::summary(Ending {
            plan,
            wall: self.wall,
            dem: self.dem.as_ref(),
            fluid: self
                .fluid
                .as_ref()
                .map(|f| (f.side.as_ref(), self.opts.fluid.name(), f.coupler.as_ref())),
            observer: &self.observer,
            coupled,
            warnings: std::mem::take(&mut self.warnings),
            failure: self.diagnosis.clone(),
            checks: self.checks,
            status,
        });
        // An external solver writes its last fields as it stops.
        let finished = match &mut self.fluid {
            Some(f) => f.side.finish(),
            None => Ok(()),
        };
        summary.write(&self.out.join(SUMMARY_FILE))?;
        self.plot(failed)?;
        if let Some(d) = self.diagnosis.take() {
            return Err(match self.error.take() {
                Some(e) => e,
                None => failure::unstable(d, self.out),
            });
        }
        finished.map_err(|e| self.fluid_error(e))?;
        Ok(summary)
    }
}
