//! Running a study: every setting loaded and planned first (a bad key or value stops the
//! study before any run), then one quiet run per setting into `DIR/run_NNN`, each row's
//! reference and error, the Pareto front and the target, and the CSV and SVG written.
//! Prints one progress line per run to stderr.

use crate::engine::{self, ParticleBackend, RunOptions};
use crate::output::OutputError;
use crate::plan::Plan;
use crate::scene::{self, MetricName};
use crate::study::error::StudyError;
use crate::study::pareto::{best_error, cheapest_meeting, pareto_front, relative_error};
use crate::study::reference::{
    choose_metric, choose_reference, formula_applies, formula_reference, Reference,
};
use crate::study::report::{
    write_csv, write_svg, StudyReport, StudyRow, TargetOutcome, CSV_FILE, SVG_FILE,
};
use crate::study::values_plot::{write_values_svg, VALUES_SVG_FILE};
use crate::study::vary::{cartesian, label, parse_vary, particle_side, Varied, BACKEND_KEY};
use std::path::PathBuf;
use std::time::Instant;

/// What to study: the command line's arguments.
#[derive(Debug, Clone, Default)]
pub struct StudyOptions {
    /// The scene file.
    pub case: PathBuf,
    /// `KEY=V1,V2,...` per varied key; empty: the case's `[study] vary`.
    pub vary: Vec<String>,
    /// `analytic`, `finest` or the path of a summary.json. None: analytic when the case
    /// declares a reference for the metric, else finest.
    pub reference: Option<String>,
    /// The metric; None: the case's `[study] metric`, its formula's metric, its only declared
    /// reference, or the first metric it reports.
    pub metric: Option<String>,
    /// The relative error to reach; None: the case's `[study] target_error`, if any.
    pub target_error: Option<f64>,
    /// Output directory; None: `out/study/<scene name>`.
    pub out: Option<PathBuf>,
    /// `--set KEY=VALUE` overrides applied to every run (before the varied values).
    pub set: Vec<String>,
}

/// Runs a study and writes its CSV and SVG.
pub fn run(opts: &StudyOptions) -> Result<StudyReport, StudyError> {
    let base = scene::load(&opts.case, &opts.set).map_err(Box::new)?;
    let spec = base.study.clone().unwrap_or_default();
    let varied = if opts.vary.is_empty() {
        spec.vary
            .iter()
            .map(|v| Varied {
                key: v.key.clone(),
                values: v.values.iter().map(|x| x.to_string()).collect(),
            })
            .collect()
    } else {
        let varied: Vec<Varied> = opts
            .vary
            .iter()
            .map(|a| parse_vary(a))
            .collect::<Result<_, _>>()?;
        for (i, v) in varied.iter().enumerate() {
            if varied[..i].iter().any(|w| w.key == v.key) {
                return Err(StudyError::BadVary {
                    arg: opts.vary[i].clone(),
                    message: format!(
                        "`{}` is varied twice: give all its values in one --vary",
                        v.key
                    ),
                });
            }
        }
        varied
    };
    if varied.is_empty() {
        return Err(StudyError::NothingToVary {
            case: opts.case.clone(),
        });
    }
    let metric = choose_metric(&base, &spec, opts.metric.as_deref())?;
    let reference = choose_reference(&spec, metric, opts.reference.as_deref())?;
    if let Reference::Formula(f) = reference {
        formula_applies(f, &base).map_err(|message| StudyError::BadReference {
            reference: format!("analytic ({})", f.name()),
            message,
        })?;
    }
    let target = match opts.target_error.or(spec.target_error) {
        Some(t) if !(t.is_finite() && t > 0.0) => return Err(StudyError::BadTarget(t)),
        t => t,
    };

    // Every setting is loaded and planned before the first run, so that a bad key or value
    // stops the study at once.
    let also: Vec<String> = spec.also.iter().map(|m| m.name().to_string()).collect();
    let settings = cartesian(&varied);
    let mut planned = Vec::with_capacity(settings.len());
    let mut sides = Vec::with_capacity(settings.len());
    for setting in &settings {
        let label = label(setting);
        let mut overrides = opts.set.clone();
        let mut side = None;
        for (k, v) in setting {
            if k == BACKEND_KEY {
                side = Some(v);
            } else {
                overrides.push(format!("{k}={v}"));
            }
        }
        let scene =
            scene::load(&opts.case, &overrides).map_err(|source| StudyError::BadSetting {
                setting: label.clone(),
                source: Box::new(source),
            })?;
        sides.push(match side {
            None => ParticleBackend::Native,
            Some(v) => particle_side(v).map_err(|message| StudyError::BadVary {
                arg: format!("{BACKEND_KEY}={v}"),
                message,
            })?,
        });
        if let Reference::Formula(f) = reference {
            formula_applies(f, &scene).map_err(|message| StudyError::BadReference {
                reference: format!("analytic ({}), setting {label}", f.name()),
                message,
            })?;
        }
        let plan = Plan::new(&scene).map_err(|source| StudyError::BadSettingPlan {
            setting: label.clone(),
            source: Box::new(source),
        })?;
        planned.push((scene, plan));
    }

    let out_dir = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join("study").join(&base.scene.name));
    let keys: Vec<String> = varied.iter().map(|v| v.key.clone()).collect();
    eprintln!(
        "study `{}`: {} runs varying {}; metric {}, reference {}",
        base.scene.name,
        settings.len(),
        keys.join(", "),
        metric.name(),
        reference.describe()
    );
    let count = settings.len();
    let mut rows = Vec::with_capacity(count);
    for (index, ((setting, (scene, plan)), side)) in
        settings.into_iter().zip(&planned).zip(sides).enumerate()
    {
        let run = format!("run_{index:03}");
        let run_opts = RunOptions {
            out_dir: out_dir.join(&run),
            quiet: true,
            particles: side,
            ..Default::default()
        };
        let started = Instant::now();
        let mut row = StudyRow {
            run,
            setting,
            value: f64::NAN,
            reference: f64::NAN,
            error: f64::NAN,
            wall_time_s: f64::NAN,
            particle_steps: 0,
            fluid_steps: 0,
            pareto: false,
            failure: None,
            also: vec![f64::NAN; also.len()],
        };
        match engine::run(plan, &run_opts) {
            Ok(summary) => {
                row.value = summary
                    .metrics
                    .get(metric.name())
                    .copied()
                    .unwrap_or(f64::NAN);
                for (slot, name) in row.also.iter_mut().zip(&also) {
                    *slot = summary.metrics.get(name).copied().unwrap_or(f64::NAN);
                }
                row.wall_time_s = summary.wall_time_s;
                row.particle_steps = summary.steps.particles;
                row.fluid_steps = summary.steps.fluid;
                row.reference = match &reference {
                    Reference::Formula(f) => formula_reference(*f, scene, plan, &summary.metrics)
                        .unwrap_or_else(|why| {
                            eprintln!("  {}: no reference: {why}", row.run);
                            f64::NAN
                        }),
                    Reference::Declared(v) | Reference::File { value: v, .. } => *v,
                    Reference::Finest => f64::NAN,
                };
                row.error = relative_error(row.value, row.reference);
            }
            Err(e) => {
                row.wall_time_s = started.elapsed().as_secs_f64();
                row.failure = Some(crate::case::chain(&e));
            }
        }
        eprintln!("{}", progress_line(index, count, metric, &row));
        rows.push(row);
    }

    if reference == Reference::Finest {
        let finest = rows.last().expect("a study has at least one setting");
        if let Some(message) = &finest.failure {
            return Err(StudyError::ReferenceRunFailed {
                run: finest.run.clone(),
                setting: finest.label(),
                message: message.clone(),
            });
        }
        let value = finest.value;
        for row in &mut rows {
            row.reference = value;
            row.error = relative_error(row.value, value);
        }
    }
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.error, r.wall_time_s)).collect();
    for (row, on_front) in rows.iter_mut().zip(pareto_front(&points)) {
        row.pareto = on_front;
    }
    let target = target.map(|t| TargetOutcome {
        target: t,
        cheapest: cheapest_meeting(&points, t),
        best: best_error(&points),
    });
    let mut report = StudyReport {
        case: base.scene.name.clone(),
        metric,
        reference,
        keys,
        rows,
        target,
        out_dir,
        also,
        values_svg: false,
    };
    std::fs::create_dir_all(&report.out_dir).map_err(|e| OutputError::Io {
        path: report.out_dir.clone(),
        reason: e.to_string(),
    })?;
    write_csv(&report.out_dir.join(CSV_FILE), &report)?;
    write_svg(&report.out_dir.join(SVG_FILE), &report)?;
    report.values_svg = write_values_svg(&report.out_dir.join(VALUES_SVG_FILE), &report)?;
    Ok(report)
}

fn progress_line(index: usize, count: usize, metric: MetricName, row: &StudyRow) -> String {
    let head = format!("[{}/{count}] {} {}", index + 1, row.run, row.label());
    match &row.failure {
        Some(why) => format!("{head}: FAILED after {:.2} s: {why}", row.wall_time_s),
        None if row.error.is_finite() => format!(
            "{head}: {} = {:.6e} (error {:.3e}) in {:.3} s",
            metric.name(),
            row.value,
            row.error,
            row.wall_time_s
        ),
        None => format!(
            "{head}: {} = {:.6e} in {:.3} s",
            metric.name(),
            row.value,
            row.wall_time_s
        ),
    }
}
