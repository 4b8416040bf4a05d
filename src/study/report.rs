//! A study's results: one row per run (its setting, the metric, reference, error, wall
//! time, steps, whether it is on the Pareto front), the target's outcome, and the two files
//! written from them, `study.csv` (the csv crate: RFC 4180 quoting of settings such as
//! `[5, 5, 15]`) and `study.svg` (error against wall time, log-log, the front ringed).

use crate::output::checkpoint::write_atomic;
use crate::output::plot::{line_plot_svg, PlotOptions, Series};
use crate::scene::MetricName;
use crate::study::error::StudyError;
use crate::study::reference::Reference;
use crate::study::vary::label;
use std::path::{Path, PathBuf};

/// File names in the study's output directory (each run goes to `run_NNN/`).
pub const CSV_FILE: &str = "study.csv";
pub const SVG_FILE: &str = "study.svg";

/// One run of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// `run_000`, `run_001`, ...: the run's directory under the study's.
    pub run: String,
    /// The varied keys and their values (TOML text), in the order of the keys.
    pub setting: Vec<(String, String)>,
    /// The metric's value (NaN when the run failed or the metric never happened).
    pub value: f64,
    pub reference: f64,
    /// |value - reference| / |reference|.
    pub error: f64,
    pub wall_time_s: f64,
    pub particle_steps: u64,
    pub fluid_steps: u64,
    /// Not beaten on both error and wall time by another run.
    pub pareto: bool,
    /// Why the run failed, if it did (its error counts as NaN).
    pub failure: Option<String>,
    /// The `[study] also` metrics of the run, in that order (NaN when missing).
    pub also: Vec<f64>,
}

impl StudyRow {
    /// `key=value, key=value`.
    pub fn label(&self) -> String {
        label(&self.setting)
    }
}

/// What `--target-error` found.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetOutcome {
    pub target: f64,
    /// Index of the cheapest row whose error is at most the target.
    pub cheapest: Option<usize>,
    /// Index of the row with the smallest error.
    pub best: Option<usize>,
}

/// The whole study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyReport {
    pub case: String,
    pub metric: MetricName,
    pub reference: Reference,
    /// The varied keys, outermost first.
    pub keys: Vec<String>,
    pub rows: Vec<StudyRow>,
    pub target: Option<TargetOutcome>,
    pub out_dir: PathBuf,
    /// The `[study] also` metrics recorded beside the studied one.
    pub also: Vec<String>,
    /// Whether `study_values.svg` was written (the runs differ in one number).
    pub values_svg: bool,
}

/// The CSV columns: run, the varied keys, the metric, reference, error, wall_time_s,
/// particle_steps, fluid_steps, pareto (1 or 0), status (ok or failed: why).
pub fn csv_columns(report: &StudyReport) -> Vec<String> {
    let mut columns = vec!["run".to_string()];
    columns.extend(report.keys.iter().cloned());
    columns.push(report.metric.name().to_string());
    for c in [
        "reference",
        "error",
        "wall_time_s",
        "particle_steps",
        "fluid_steps",
        "pareto",
        "status",
    ] {
        columns.push(c.to_string());
    }
    columns.extend(report.also.iter().cloned());
    columns
}

/// One run's fields, in the order of [`csv_columns`].
fn csv_record(row: &StudyRow) -> Vec<String> {
    let mut fields = vec![row.run.clone()];
    fields.extend(row.setting.iter().map(|(_, v)| v.clone()));
    fields.extend([
        row.value.to_string(),
        row.reference.to_string(),
        row.error.to_string(),
        row.wall_time_s.to_string(),
        row.particle_steps.to_string(),
        row.fluid_steps.to_string(),
        u8::from(row.pareto).to_string(),
        match &row.failure {
            None => "ok".to_string(),
            Some(why) => format!("failed: {why}"),
        },
    ]);
    fields.extend(row.also.iter().map(|v| v.to_string()));
    fields
}

/// Writes `study.csv`: the header of [`csv_columns`], one record per run.
pub fn write_csv(path: &Path, report: &StudyReport) -> Result<(), StudyError> {
    write_atomic(path, |out| {
        let mut csv = csv::Writer::from_writer(out);
        csv.write_record(csv_columns(report))?;
        for row in &report.rows {
            csv.write_record(csv_record(row))?;
        }
        csv.flush()
    })?;
    Ok(())
}

/// Error against wall time, log-log. The plot module draws no point labels, so each run is
/// its own one-point series named by its setting in the legend; the Pareto front is a line
/// through its runs and ringed. A run with zero error (the finest run against itself) or a
/// failed run has no point on a log axis: its legend entry says "no data".
pub fn write_svg(path: &Path, report: &StudyReport) -> Result<(), StudyError> {
    let mut front: Vec<(f64, f64)> = report
        .rows
        .iter()
        .filter(|r| r.pareto)
        .map(|r| (r.wall_time_s, r.error))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The front first, so that the runs' own markers are drawn over its line.
    let mut series = vec![Series {
        name: "Pareto front".into(),
        points: front.clone(),
    }];
    series.extend(report.rows.iter().map(|r| {
        let values: Vec<&str> = r.setting.iter().map(|(_, v)| v.as_str()).collect();
        let mut name = format!("{}: {}", &r.run[4..], values.join(", "));
        if report.reference == Reference::Finest && r.error == 0.0 {
            name.push_str(" (ref.)");
        }
        Series {
            name,
            points: vec![(r.wall_time_s, r.error)],
        }
    }));
    let title = format!(
        "{}: error of {} against wall time",
        report.case,
        report.metric.name()
    );
    line_plot_svg(
        path,
        &title,
        &format!("wall time (s); runs by ({})", report.keys.join(", ")),
        &format!("relative error of {}", report.metric.name()),
        &series,
        PlotOptions {
            log_x: true,
            log_y: true,
            markers: true,
            highlight: front,
        },
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    /// A field as the csv crate writes it, alone in a record.
    fn csv_field(text: &str) -> String {
        let mut csv = csv::Writer::from_writer(Vec::new());
        csv.write_record([text]).unwrap();
        let bytes = csv.into_inner().unwrap();
        String::from_utf8(bytes)
            .unwrap()
            .trim_end_matches('\n')
            .to_string()
    }

    #[test]
    fn csv_fields_with_commas_are_quoted() {
        assert_eq!(csv_field("[5, 5, 15]"), "\"[5, 5, 15]\"");
        assert_eq!(csv_field("\"ergun\""), "\"\"\"ergun\"\"\"");
        assert_eq!(csv_field("0.1"), "0.1");
    }
}
