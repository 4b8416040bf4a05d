//! `fluidize study`: what accuracy costs in time. Runs a scene once per setting (the
//! Cartesian product of the varied keys' values), takes each run's relative error in one
//! metric against a reference (analytic, the finest setting, or another run's summary) and
//! its wall time, and writes `study.csv` and `study.svg` (error against wall time, log-log,
//! the Pareto front ringed), and, when the runs differ in one number, `study_values.svg` (the
//! metric and its reference against it). Relative error: |m - ref| / |ref|.
//!
//! [`vary`]: the settings; [`reference`]: the reference and the metric; [`pareto`]: error,
//! front and target; [`report`]: the rows and the files; [`values_plot`]: the metric against
//! the setting; [`runner`]: the runs.

pub mod error;
pub mod pareto;
pub mod reference;
pub mod report;
pub mod runner;
pub mod values_plot;
pub mod vary;

pub use error::StudyError;
pub use pareto::{best_error, cheapest_meeting, pareto_front, relative_error};
pub use reference::{formula_applies, formula_reference, Reference};
pub use report::{csv_columns, StudyReport, StudyRow, TargetOutcome, CSV_FILE, SVG_FILE};
pub use runner::{run, StudyOptions};
pub use values_plot::VALUES_SVG_FILE;
pub use vary::{cartesian, parse_vary, split_values, Varied, BACKEND_KEY};

/// Transitional: the formulas moved to the models ([`crate::coupling::reference`]); these
/// paths stay until their callers use the new ones.
pub use crate::coupling::reference::{ergun_pressure_drop, schiller_naumann_terminal_velocity};
