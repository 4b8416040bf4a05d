//! `study_values.svg`: the studied metric and its reference against the varied setting, for
//! a study whose runs differ in one number (one key takes several values, each a number or
//! an array of numbers of which one component changes): a bed's expansion against the inlet
//! velocity, a restitution against the step fraction. The reference is drawn beside the
//! runs, so a trend (an error growing with the setting) shows at a glance, where study.svg
//! shows what the accuracy costs. A study varying anything else gets study.svg only.

use crate::output::plot::{line_plot_svg, PlotOptions, Series};
use crate::study::error::StudyError;
use crate::study::reference::Reference;
use crate::study::report::StudyReport;
use std::path::Path;

/// File name in the study's output directory.
pub const VALUES_SVG_FILE: &str = "study_values.svg";

/// The numbers of a TOML value: a number, or an array of numbers; None for anything else.
fn numbers(text: &str) -> Option<Vec<f64>> {
    let table: toml::Table = format!("v = {text}").parse().ok()?;
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    match table.get("v")? {
        toml::Value::Array(items) => items.iter().map(number).collect(),
        v => number(v).map(|x| vec![x]),
    }
}

/// Where each run lies on the x axis, and the axis' name, when the runs differ in one number:
/// one key with more than one value among the rows (the others fixed), its values all
/// numbers or arrays of numbers of one length that differ in one component.
pub fn varied_number(report: &StudyReport) -> Option<(String, Vec<f64>)> {
    let first = report.rows.first()?;
    let mut varying = (0..first.setting.len()).filter(|&k| {
        report
            .rows
            .iter()
            .any(|r| r.setting.get(k) != first.setting.get(k))
    });
    let k = varying.next()?;
    if varying.next().is_some() {
        return None;
    }
    let values: Vec<Vec<f64>> = report
        .rows
        .iter()
        .map(|r| numbers(&r.setting.get(k)?.1))
        .collect::<Option<_>>()?;
    let n = values[0].len();
    if n == 0 || values.iter().any(|v| v.len() != n) {
        return None;
    }
    let mut components = (0..n).filter(|&c| values.iter().any(|v| v[c] != values[0][c]));
    let c = components.next()?;
    if components.next().is_some() {
        return None;
    }
    let key = &first.setting[k].0;
    let name = if n == 1 {
        key.clone()
    } else {
        format!("{key}[{c}]")
    };
    Some((name, values.iter().map(|v| v[c]).collect()))
}

/// Writes study_values.svg when the runs differ in one number; Ok(false) when they do not.
pub fn write_values_svg(path: &Path, report: &StudyReport) -> Result<bool, StudyError> {
    let Some((axis, x)) = varied_number(report) else {
        return Ok(false);
    };
    let finite = |pick: fn(&crate::study::report::StudyRow) -> f64| -> Vec<(f64, f64)> {
        let mut points: Vec<(f64, f64)> = report
            .rows
            .iter()
            .zip(&x)
            .map(|(r, &x)| (x, pick(r)))
            .filter(|(_, y)| y.is_finite())
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        points
    };
    let metric = report.metric.name();
    let reference_name = match &report.reference {
        Reference::Finest => "the finest run (reference)".to_string(),
        r => format!("reference: {}", r.describe()),
    };
    let series = [
        Series {
            name: format!("{metric}, runs"),
            points: finite(|r| r.value),
        },
        Series {
            name: reference_name,
            points: finite(|r| r.reference),
        },
    ];
    line_plot_svg(
        path,
        &format!("{}: {metric} against {axis}", report.case),
        &format!("{axis} (SI units of the scene key)"),
        &format!("{metric} (SI units of the metric)"),
        &series,
        PlotOptions {
            markers: true,
            ..PlotOptions::default()
        },
    )?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::MetricName;
    use crate::study::report::StudyRow;

    fn row(setting: &[(&str, &str)], value: f64) -> StudyRow {
        StudyRow {
            run: "run_000".into(),
            setting: setting
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            value,
            reference: 0.5,
            error: 0.0,
            wall_time_s: 1.0,
            particle_steps: 1,
            fluid_steps: 1,
            pareto: false,
            failure: None,
            also: vec![],
        }
    }

    fn report(rows: Vec<StudyRow>) -> StudyReport {
        StudyReport {
            case: "case".into(),
            metric: MetricName::BedVoidFractionMean,
            reference: Reference::Finest,
            keys: rows[0].setting.iter().map(|(k, _)| k.clone()).collect(),
            rows,
            target: None,
            out_dir: "out".into(),
            also: vec![],
            values_svg: false,
        }
    }

    #[test]
    fn the_one_changing_component_of_an_array_is_the_axis() {
        let key = "fluid.boundaries.z_min.velocity";
        let r = report(vec![
            row(
                &[
                    ("backend.particles", "\"native\""),
                    (key, "[0.0, 0.0, 0.1]"),
                ],
                0.6,
            ),
            row(
                &[("backend.particles", "\"native\""), (key, "[0, 0, 0.2]")],
                0.7,
            ),
        ]);
        let (axis, x) = varied_number(&r).expect("one number varies");
        assert_eq!(axis, format!("{key}[2]"));
        assert_eq!(x, vec![0.1, 0.2]);
    }

    #[test]
    fn a_scalar_key_is_its_own_axis() {
        let r = report(vec![
            row(&[("dem.auto_fraction", "0.2")], 0.8),
            row(&[("dem.auto_fraction", "0.1")], 0.81),
        ]);
        assert_eq!(
            varied_number(&r),
            Some(("dem.auto_fraction".to_string(), vec![0.2, 0.1]))
        );
    }

    #[test]
    fn runs_differing_in_two_numbers_or_in_words_have_no_axis() {
        let cells = "fluid.cells";
        let two_components = report(vec![
            row(&[(cells, "[5, 5, 15]")], 1.0),
            row(&[(cells, "[6, 6, 15]")], 1.0),
        ]);
        assert_eq!(varied_number(&two_components), None);
        let two_keys = report(vec![
            row(&[("a", "1"), ("b", "1")], 1.0),
            row(&[("a", "2"), ("b", "2")], 1.0),
        ]);
        assert_eq!(varied_number(&two_keys), None);
        let words = report(vec![
            row(&[("backend.particles", "\"native\"")], 1.0),
            row(&[("backend.particles", "\"liggghts\"")], 1.0),
        ]);
        assert_eq!(varied_number(&words), None);
    }
}
