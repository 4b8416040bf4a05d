//! `fluidize study`: what accuracy costs in time. Runs a scene once per setting (the
//! Cartesian product of the varied keys' values), takes each run's relative error in one
//! metric against a reference (analytic, the finest setting, or another run's summary) and
//! its wall time, and writes `study.csv` and `study.svg` (error against wall time, log-log,
//! the Pareto front ringed). Relative error: |m - ref| / |ref|.

use crate::engine::{self, RunOptions};
use crate::output::checkpoint::write_atomic;
use crate::output::plot::{line_plot_svg, PlotOptions, Series};
use crate::output::summary::Summary;
use crate::output::OutputError;
use crate::plan::{Plan, PlanError};
use crate::scene::names::closest;
use crate::scene::study::{ReferenceFormula, StudySpec};
use crate::scene::{self, Diameter, MetricName, Scene, SceneError};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// File names in the study's output directory (each run goes to `run_NNN/`).
pub const CSV_FILE: &str = "study.csv";
pub const SVG_FILE: &str = "study.svg";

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

/// One varied key and its values, as TOML text, coarse to fine.
#[derive(Debug, Clone, PartialEq)]
pub struct Varied {
    pub key: String,
    pub values: Vec<String>,
}

/// Where the reference value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// Computed from each run's own metrics and scene.
    Formula(ReferenceFormula),
    /// A value the case declares in `[study] reference`.
    Declared(f64),
    /// The run with the finest setting: the last value of every varied key.
    Finest,
    /// The metric in another run's summary.json.
    File { path: PathBuf, value: f64 },
}

impl Reference {
    /// How the report names it.
    pub fn describe(&self) -> String {
        match self {
            Reference::Formula(f) => format!("analytic, {}", f.name()),
            Reference::Declared(v) => format!("analytic, declared {v}"),
            Reference::Finest => "finest setting (the last run)".into(),
            Reference::File { path, value } => format!("{} = {value}", path.display()),
        }
    }
}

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
        self.setting
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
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
}

/// Why a study could not be made. Exit code 2 (bad input) except where noted.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error(transparent)]
    Scene(#[from] Box<SceneError>),
    #[error("--vary `{arg}`: {message}")]
    BadVary { arg: String, message: String },
    #[error("nothing to vary: give --vary KEY=V1,V2,... or declare `[study] vary` in {}", case.display())]
    NothingToVary { case: PathBuf },
    /// A setting the scene refuses (an unknown key, a value out of range).
    #[error("setting {setting}: {source}")]
    BadSetting {
        setting: String,
        #[source]
        source: Box<SceneError>,
    },
    #[error("setting {setting}: {source}")]
    BadSettingPlan {
        setting: String,
        #[source]
        source: Box<PlanError>,
    },
    #[error("--metric `{metric}`: {message}")]
    UnknownMetric { metric: String, message: String },
    #[error("{0}")]
    NoMetric(String),
    #[error("--reference {reference}: {message}")]
    BadReference { reference: String, message: String },
    #[error("--target-error {0}: must be a finite number > 0")]
    BadTarget(f64),
    /// The run that gives the `finest` reference failed. Exit code 1.
    #[error("{run} ({setting}), the reference run, failed: {message}")]
    ReferenceRunFailed {
        run: String,
        setting: String,
        message: String,
    },
    /// Exit code 1.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl StudyError {
    /// 2 for bad input, 1 for a failed run or output.
    pub fn exit_code(&self) -> i32 {
        match self {
            StudyError::ReferenceRunFailed { .. } | StudyError::Output(_) => 1,
            _ => 2,
        }
    }
}

/// Entry point of the subcommand; returns the exit code.
pub fn main(opts: &StudyOptions) -> i32 {
    match run(opts) {
        Ok(report) => {
            print_report(&report);
            0
        }
        Err(e) => {
            // Scene errors name the file already.
            let message = crate::cli::chain(&e);
            let case = opts.case.display().to_string();
            if message.contains(&case) {
                eprintln!("error: study: {message}");
            } else {
                eprintln!("error: study {case}: {message}");
            }
            e.exit_code()
        }
    }
}

/// The study axis that is not a scene key: the particle side of each run, as
/// `--particles` takes it (`--vary backend.particles=native,liggghts`).
pub const BACKEND_KEY: &str = "backend.particles";

/// A particle side a study can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ParticleSideChoice {
    Native,
    Liggghts,
}

impl ParticleSideChoice {
    /// `native` or `liggghts`, bare or as a TOML string.
    fn parse(value: &str) -> Result<Self, String> {
        match value.trim().trim_matches('"') {
            "native" => Ok(ParticleSideChoice::Native),
            "liggghts" => Ok(ParticleSideChoice::Liggghts),
            other => Err(format!(
                "`{other}` is not a particle side a study can run: valid are native, liggghts"
            )),
        }
    }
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
        let mut side = ParticleSideChoice::Native;
        for (k, v) in setting {
            if k == BACKEND_KEY {
                side = ParticleSideChoice::parse(v).map_err(|message| StudyError::BadVary {
                    arg: format!("{k}={v}"),
                    message,
                })?;
            } else {
                overrides.push(format!("{k}={v}"));
            }
        }
        sides.push(side);
        let scene =
            scene::load(&opts.case, &overrides).map_err(|source| StudyError::BadSetting {
                setting: label.clone(),
                source: Box::new(source),
            })?;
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
        settings.into_iter().zip(&planned).zip(&sides).enumerate()
    {
        let run = format!("run_{index:03}");
        let run_opts = RunOptions {
            out_dir: out_dir.join(&run),
            quiet: true,
            particles: match side {
                ParticleSideChoice::Native => engine::ParticleBackend::Native,
                ParticleSideChoice::Liggghts => {
                    engine::ParticleBackend::Liggghts(Box::new(scene.clone()))
                }
            },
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
                row.failure = Some(crate::cli::chain(&e));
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
    let report = StudyReport {
        case: base.scene.name.clone(),
        metric,
        reference,
        keys,
        rows,
        target,
        out_dir,
        also,
    };
    std::fs::create_dir_all(&report.out_dir).map_err(|e| OutputError::Io {
        path: report.out_dir.clone(),
        reason: e.to_string(),
    })?;
    write_csv(&report.out_dir.join(CSV_FILE), &report)?;
    write_svg(&report.out_dir.join(SVG_FILE), &report)?;
    Ok(report)
}

/// `|value - reference| / |reference|` (NaN when either is not finite or the reference is 0).
pub fn relative_error(value: f64, reference: f64) -> f64 {
    if value.is_finite() && reference.is_finite() && reference != 0.0 {
        (value - reference).abs() / reference.abs()
    } else {
        f64::NAN
    }
}

/// Parses `KEY=V1,V2,...`.
pub fn parse_vary(arg: &str) -> Result<Varied, StudyError> {
    let bad = |message: String| StudyError::BadVary {
        arg: arg.to_string(),
        message,
    };
    let (key, list) = arg.split_once('=').ok_or_else(|| {
        bad("expected KEY=V1,V2,..., e.g. --vary dem.auto_fraction=0.2,0.1,0.05".into())
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(bad(format!(
            "`{key}` is not a dotted key path (e.g. dem.auto_fraction or fluid.cells)"
        )));
    }
    let values = split_values(list).map_err(bad)?;
    Ok(Varied {
        key: key.to_string(),
        values,
    })
}

/// Splits a list of TOML values at the commas outside brackets, braces and strings:
/// `[5,5,15],[5,5,30]` is two values.
pub fn split_values(list: &str) -> Result<Vec<String>, String> {
    if list.trim().is_empty() {
        return Err("the value list is empty: give one or more values, coarse to fine".into());
    }
    let mut values = Vec::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    let mut escaped = false;
    let mut start = 0;
    for (i, ch) in list.char_indices() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if ch == '\\' && q == '"' {
                escaped = true;
            } else if ch == q {
                quote = None;
            }
            continue;
        }
        match ch {
            '"' | '\'' => quote = Some(ch),
            '[' | '{' => depth += 1,
            ']' | '}' => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("unbalanced `{ch}` at character {}", i + 1));
                }
            }
            ',' if depth == 0 => {
                values.push(list[start..i].trim().to_string());
                start = i + 1;
            }
            _ => {}
        }
    }
    if quote.is_some() {
        return Err("a string is not closed".into());
    }
    if depth != 0 {
        return Err("a `[` or `{` is not closed".into());
    }
    values.push(list[start..].trim().to_string());
    if let Some(i) = values.iter().position(String::is_empty) {
        return Err(format!(
            "value {} of the list is empty (two commas in a row, or one at an end)",
            i + 1
        ));
    }
    Ok(values)
}

/// The Cartesian product of the varied values, the first key outermost: the last setting
/// holds the last value of every key.
pub fn cartesian(varied: &[Varied]) -> Vec<Vec<(String, String)>> {
    let mut settings: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for v in varied {
        settings = settings
            .into_iter()
            .flat_map(|s| {
                v.values.iter().map(move |value| {
                    let mut next = s.clone();
                    next.push((v.key.clone(), value.clone()));
                    next
                })
            })
            .collect();
    }
    settings
}

fn label(setting: &[(String, String)]) -> String {
    setting
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Which points `(error, wall time)` no other point beats on both: another point is at
/// least as good on both and better on one. Points with a non-finite coordinate are never
/// on the front.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points
        .iter()
        .map(|p| {
            finite(p)
                && !points
                    .iter()
                    .any(|q| finite(q) && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
        })
        .collect()
}

/// The index of the cheapest point `(error, wall time)` with error <= `target`.
pub fn cheapest_meeting(points: &[(f64, f64)], target: f64) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.0 <= target && p.1.is_finite())
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map(|(i, _)| i)
}

/// The index of the point with the smallest finite error.
pub fn best_error(points: &[(f64, f64)]) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.0.is_finite())
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .map(|(i, _)| i)
}

/// The metric: `--metric`, else the case's study metric, its formula's, its only declared
/// reference, or the first the case reports.
fn choose_metric(
    scene: &Scene,
    spec: &StudySpec,
    asked: Option<&str>,
) -> Result<MetricName, StudyError> {
    let reported = &scene.scene.metrics;
    let names: Vec<&str> = reported.iter().map(|m| m.name()).collect();
    if let Some(word) = asked {
        return match MetricName::from_name(word) {
            Ok(m) if reported.contains(&m) => Ok(m),
            _ => {
                let mut message = if names.is_empty() {
                    "the case reports no metric (scene.metrics is empty)".to_string()
                } else {
                    format!("the case reports {}", names.join(", "))
                };
                if let Some(c) = closest(word, &names) {
                    message.push_str(&format!(" (did you mean `{c}`?)"));
                }
                Err(StudyError::UnknownMetric {
                    metric: word.to_string(),
                    message,
                })
            }
        };
    }
    let declared = spec
        .metric
        .or(spec.reference_formula.map(ReferenceFormula::metric))
        .or_else(|| {
            let mut keys = spec.reference.keys();
            match (keys.next(), keys.next()) {
                (Some(&m), None) => Some(m),
                _ => None,
            }
        })
        .or(reported.first().copied());
    let Some(m) = declared else {
        return Err(StudyError::NoMetric(format!(
            "{}: the case reports no metric: add scene.metrics (`fluidize models` lists them)",
            scene.source.display()
        )));
    };
    if !reported.contains(&m) {
        return Err(StudyError::NoMetric(format!(
            "{}: the study's metric `{}` (from [study]) is not one the case reports: {} (scene.metrics)",
            scene.source.display(),
            m.name(),
            names.join(", ")
        )));
    }
    Ok(m)
}

/// Whether `scene` can feed `formula`: the metrics it reads, a fluid, particle 0 with one
/// diameter, the linear contact model.
pub fn formula_applies(formula: ReferenceFormula, scene: &Scene) -> Result<(), String> {
    use crate::scene::ContactModel;
    let reported = &scene.scene.metrics;
    for &m in std::iter::once(&formula.metric()).chain(formula.inputs()) {
        if !reported.contains(&m) {
            return Err(format!(
                "{} needs the metric `{}`, which the scene does not report (scene.metrics)",
                formula.name(),
                m.name()
            ));
        }
    }
    let needs_fluid = matches!(
        formula,
        ReferenceFormula::SchillerNaumannTerminalVelocity
            | ReferenceFormula::ErgunPressureDrop
            | ReferenceFormula::BuoyantWeight
    );
    if needs_fluid && scene.fluid.is_none() {
        return Err(format!(
            "{} needs the fluid's density and viscosity: the scene has no [fluid]",
            formula.name()
        ));
    }
    let needs_particle = formula != ReferenceFormula::ErgunPressureDrop;
    if needs_particle && scene.particles.is_empty() && scene.bodies.is_empty() {
        return Err(format!(
            "{} needs particle 0: the scene has no [[particles]]",
            formula.name()
        ));
    }
    if formula == ReferenceFormula::SchillerNaumannTerminalVelocity
        && scene.bodies.is_empty()
        && !matches!(scene.particles[0].diameter, Some(Diameter::Fixed(_)))
    {
        return Err(format!(
            "{} needs particles.0.diameter to be one number (m), not a distribution or a file",
            formula.name()
        ));
    }
    if formula == ReferenceFormula::LinearRestitution && scene.contact.model != ContactModel::Linear
    {
        return Err(format!(
            "{} is exact only for contact.model = \"linear\"; this scene uses \"{}\" (declare [study] reference = {{ restitution = VALUE }} or use --reference finest)",
            formula.name(),
            scene.contact.model.name()
        ));
    }
    Ok(())
}

/// The reference: `--reference`, else analytic when the case declares one for the metric,
/// else the finest setting.
fn choose_reference(
    spec: &StudySpec,
    metric: MetricName,
    asked: Option<&str>,
) -> Result<Reference, StudyError> {
    let analytic = spec
        .reference_formula
        .filter(|f| f.metric() == metric)
        .map(Reference::Formula)
        .or_else(|| spec.reference.get(&metric).map(|&v| Reference::Declared(v)));
    match asked {
        None => Ok(analytic.unwrap_or(Reference::Finest)),
        Some("finest") => Ok(Reference::Finest),
        Some("analytic") => analytic.ok_or_else(|| StudyError::BadReference {
            reference: "analytic".into(),
            message: format!(
                "the case declares no analytic reference for `{}`: add `[study] reference = {{ {} = VALUE }}` or a reference_formula ({}), or use --reference finest or a summary.json",
                metric.name(),
                metric.name(),
                ReferenceFormula::names().join(", ")
            ),
        }),
        Some(file) => {
            let bad = |message: String| StudyError::BadReference {
                reference: file.to_string(),
                message,
            };
            let path = PathBuf::from(file);
            if !path.exists() {
                return Err(bad(
                    "not `analytic`, `finest` or the path of a summary.json (no such file)".into(),
                ));
            }
            let summary = Summary::read(&path).map_err(|e| bad(e.to_string()))?;
            match summary.metrics.get(metric.name()) {
                Some(&v) if v.is_finite() && v != 0.0 => Ok(Reference::File { path, value: v }),
                Some(&v) => Err(bad(format!(
                    "its `{}` is {v}: a reference must be finite and non-zero",
                    metric.name()
                ))),
                None => Err(bad(format!(
                    "the summary has no metric `{}`; it has {}",
                    metric.name(),
                    summary
                        .metrics
                        .keys()
                        .map(String::as_str)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))),
            }
        }
    }
}

/// Terminal settling velocity, m/s, of a sphere under Schiller & Naumann's drag with
/// buoyancy: (rho_p - rho) g pi d^3 / 6 = 3 pi mu d v (1 + 0.15 Re^0.687), Re = rho v d / mu
/// (C_d = 0.44 above Re = 1000), solved by bisection between 0 and the Stokes velocity
/// (rho_p - rho) g d^2 / (18 mu), which bounds it since the correction is >= 1.
/// L. Schiller, A. Naumann, Z. Ver. Dtsch. Ing. 77 (1933) 318-320. A sphere lighter than
/// the fluid rises: the speed is then that of the rise, and positive.
pub fn schiller_naumann_terminal_velocity(
    particle_density: f64,
    diameter: f64,
    fluid_density: f64,
    viscosity: f64,
    gravity: f64,
) -> f64 {
    use crate::coupling::drag::schiller_naumann::normalised;
    let buoyant_weight = (particle_density - fluid_density).abs()
        * gravity.abs()
        * std::f64::consts::PI
        * diameter.powi(3)
        / 6.0;
    let stokes = 3.0 * std::f64::consts::PI * viscosity * diameter;
    let excess =
        |v: f64| stokes * v * normalised(fluid_density * v * diameter / viscosity) - buoyant_weight;
    let (mut lo, mut hi) = (0.0, buoyant_weight / stokes);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if excess(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Ergun's pressure drop over a bed, Pa, U the superficial velocity:
/// dp = L (150 (1-eps)^2 mu U / (eps^3 d^2) + 1.75 (1-eps) rho U^2 / (eps^3 d)).
/// S. Ergun, Chem. Eng. Prog. 48 (1952) 89-94.
pub fn ergun_pressure_drop(
    void_fraction: f64,
    bed_height: f64,
    diameter: f64,
    superficial_velocity: f64,
    fluid_density: f64,
    viscosity: f64,
) -> f64 {
    let (eps, u) = (void_fraction, superficial_velocity.abs());
    let solid = 1.0 - eps;
    let eps3 = eps.powi(3);
    bed_height
        * (150.0 * solid * solid * viscosity * u / (eps3 * diameter * diameter)
            + 1.75 * solid * fluid_density * u * u / (eps3 * diameter))
}

/// The reference of `formula` for one run, from its scene, plan and metrics.
pub fn formula_reference(
    formula: ReferenceFormula,
    scene: &Scene,
    plan: &Plan,
    metrics: &BTreeMap<String, f64>,
) -> Result<f64, String> {
    let metric = |m: MetricName| match metrics.get(m.name()) {
        Some(&v) if v.is_finite() => Ok(v),
        Some(_) => Err(format!("the run's `{}` is not a number", m.name())),
        None => Err(format!("the run did not report `{}`", m.name())),
    };
    let fluid = || {
        scene
            .fluid
            .as_ref()
            .and_then(|f| Some((f.density?, f.viscosity?)))
            .ok_or_else(|| "the scene has no fluid density and viscosity".to_string())
    };
    let first_group = || {
        scene
            .particles
            .first()
            .ok_or_else(|| "the scene has no particles".to_string())
    };
    match formula {
        ReferenceFormula::SchillerNaumannTerminalVelocity => {
            let (rho, mu) = fluid()?;
            // The particle with id 0, whose speed `terminal_velocity` is: the first body
            // when there are bodies, else the first group's.
            let (d, material) = match scene.bodies.first() {
                Some(b) => (b.diameter, &b.material),
                None => {
                    let group = first_group()?;
                    let Some(Diameter::Fixed(d)) = group.diameter else {
                        return Err("particles.0.diameter is not one number".into());
                    };
                    (d, &group.material)
                }
            };
            let rho_p = scene
                .materials
                .get(material)
                .map(|m| m.density)
                .ok_or_else(|| format!("no material `{material}`"))?;
            let g = crate::vec3::norm(scene.scene.gravity);
            Ok(schiller_naumann_terminal_velocity(rho_p, d, rho, mu, g))
        }
        ReferenceFormula::BuoyantWeight => metric(MetricName::BuoyantWeightPerArea),
        ReferenceFormula::ErgunPressureDrop => {
            let (rho, mu) = fluid()?;
            Ok(ergun_pressure_drop(
                metric(MetricName::VoidFractionMean)?,
                metric(MetricName::BedHeight)?,
                metric(MetricName::ParticleDiameter)?,
                metric(MetricName::SuperficialVelocity)?,
                rho,
                mu,
            ))
        }
        ReferenceFormula::LinearRestitution => {
            let group = first_group()?;
            let index = |name: &str| {
                plan.materials
                    .index(name)
                    .ok_or_else(|| format!("no material `{name}` in the plan"))
            };
            let (a, b) = (index(&group.material)?, index(scene.wall_material())?);
            Ok(plan.materials.pair(a, b).restitution)
        }
    }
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

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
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

fn write_csv(path: &Path, report: &StudyReport) -> Result<(), StudyError> {
    let mut text = csv_columns(report)
        .iter()
        .map(|c| csv_field(c))
        .collect::<Vec<_>>()
        .join(",");
    text.push('\n');
    for row in &report.rows {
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
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    write_atomic(path, |out| out.write_all(text.as_bytes()))?;
    Ok(())
}

/// Error against wall time, log-log. The plot module draws no point labels, so each run is
/// its own one-point series named by its setting in the legend; the Pareto front is a line
/// through its runs and ringed. A run with zero error (the finest run against itself) or a
/// failed run has no point on a log axis: its legend entry says "no data".
fn write_svg(path: &Path, report: &StudyReport) -> Result<(), StudyError> {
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

fn print_report(r: &StudyReport) {
    println!(
        "study `{}`: {} against {}, {} runs",
        r.case,
        r.metric.name(),
        r.reference.describe(),
        r.rows.len()
    );
    let setting_width = r
        .rows
        .iter()
        .map(|row| row.label().len())
        .max()
        .unwrap_or(0)
        .max(7);
    println!(
        "{:<8} {:<setting_width$} {:>13} {:>13} {:>10} {:>9} {:>10} {:>9} {:>6}",
        "run",
        "setting",
        r.metric.name(),
        "reference",
        "error",
        "wall s",
        "DEM steps",
        "CFD steps",
        "pareto"
    );
    for row in &r.rows {
        println!(
            "{:<8} {:<setting_width$} {:>13.6e} {:>13.6e} {:>10.3e} {:>9.3} {:>10} {:>9} {:>6}",
            row.run,
            row.label(),
            row.value,
            row.reference,
            row.error,
            row.wall_time_s,
            row.particle_steps,
            row.fluid_steps,
            if row.pareto { "*" } else { "" }
        );
        if let Some(why) = &row.failure {
            println!("         failed: {why}");
        }
    }
    if let Some(t) = &r.target {
        match (t.cheapest, t.best) {
            (Some(i), _) => {
                let row = &r.rows[i];
                println!(
                    "target error {:e}: the cheapest setting meeting it is {} ({}): error {:.3e} in {:.3} s",
                    t.target,
                    row.run,
                    row.label(),
                    row.error,
                    row.wall_time_s
                );
            }
            (None, Some(b)) => {
                let row = &r.rows[b];
                println!(
                    "target error {:e}: no setting reaches it; the best is {} ({}) with error {:.3e}",
                    t.target,
                    row.run,
                    row.label(),
                    row.error
                );
            }
            (None, None) => println!(
                "target error {:e}: no setting reaches it; no run has a finite error",
                t.target
            ),
        }
    }
    println!(
        "wrote {} and {}",
        r.out_dir.join(CSV_FILE).display(),
        r.out_dir.join(SVG_FILE).display()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_outside_brackets_braces_and_strings() {
        assert_eq!(
            split_values("0.2,0.1, 0.05").unwrap(),
            ["0.2", "0.1", "0.05"]
        );
        assert_eq!(
            split_values("[5,5,15],[5,5,30]").unwrap(),
            ["[5,5,15]", "[5,5,30]"]
        );
        assert_eq!(
            split_values("{a = 1, b = [1,2]},\"x,y\",'p,q'").unwrap(),
            ["{a = 1, b = [1,2]}", "\"x,y\"", "'p,q'"]
        );
        assert_eq!(split_values("ergun").unwrap(), ["ergun"]);
        assert!(split_values("").unwrap_err().contains("empty"));
        assert!(split_values("0.1,,0.2").unwrap_err().contains("value 2"));
        assert!(split_values("[1,2").unwrap_err().contains("not closed"));
        assert!(split_values("1]").unwrap_err().contains("unbalanced"));
    }

    #[test]
    fn vary_needs_a_key_and_values() {
        let v = parse_vary("fluid.cells=[5,5,15],[5,5,30]").unwrap();
        assert_eq!(v.key, "fluid.cells");
        assert_eq!(v.values.len(), 2);
        for bad in [
            "dem.auto_fraction",
            "=0.1",
            "dem..x=1",
            "dem.auto_fraction=",
        ] {
            assert!(parse_vary(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn product_puts_the_first_key_outermost_and_the_finest_last() {
        let varied = [
            Varied {
                key: "a".into(),
                values: vec!["1".into(), "2".into()],
            },
            Varied {
                key: "b".into(),
                values: vec!["x".into(), "y".into(), "z".into()],
            },
        ];
        let s = cartesian(&varied);
        assert_eq!(s.len(), 6);
        assert_eq!(label(&s[0]), "a=1, b=x");
        assert_eq!(label(&s[1]), "a=1, b=y");
        assert_eq!(label(&s[5]), "a=2, b=z");
    }

    #[test]
    fn pareto_front_keeps_the_unbeaten() {
        // (error, time)
        let p = [
            (0.1, 1.0),
            (0.05, 2.0),
            (0.2, 3.0), // beaten by the first on both
            (0.01, 10.0),
            (0.05, 2.0), // a tie is not beaten
            (f64::NAN, 0.1),
        ];
        assert_eq!(pareto_front(&p), [true, true, false, true, true, false]);
        assert_eq!(cheapest_meeting(&p, 0.06), Some(1));
        assert_eq!(cheapest_meeting(&p, 0.001), None);
        assert_eq!(best_error(&p), Some(3));
    }

    #[test]
    fn relative_error_is_undefined_against_zero() {
        assert!((relative_error(1.1, 1.0) - 0.1).abs() < 1e-12);
        assert!((relative_error(-0.9, -1.0) - 0.1).abs() < 1e-12);
        assert!(relative_error(1.0, 0.0).is_nan());
        assert!(relative_error(f64::NAN, 1.0).is_nan());
    }

    #[test]
    fn terminal_velocity_balances_weight_and_drag() {
        // The settling sphere case: 0.1373 m/s at Re = 1.37.
        let v = schiller_naumann_terminal_velocity(3000.0, 1e-4, 10.0, 1e-4, 9.81);
        assert!((v - 0.1373).abs() < 5e-4, "{v}");
        let re = 10.0 * v * 1e-4 / 1e-4;
        let drag = 3.0 * std::f64::consts::PI * 1e-4 * 1e-4 * v * (1.0 + 0.15 * re.powf(0.687));
        let weight = 2990.0 * 9.81 * std::f64::consts::PI * 1e-12 / 6.0;
        assert!((drag / weight - 1.0).abs() < 1e-9);
        // Creeping flow: Stokes.
        let stokes = 2990.0 * 9.81 * 1e-12 / (18.0 * 1e-1);
        let v = schiller_naumann_terminal_velocity(3000.0, 1e-6, 10.0, 1e-1, 9.81);
        assert!((v / stokes - 1.0).abs() < 1e-6);
    }

    #[test]
    fn ergun_matches_the_case_comment() {
        // cases/ergun.toml: 91.4 Pa at eps = 0.4766, L = 16 mm, d = 1 mm, U = 0.01 m/s.
        let dp = ergun_pressure_drop(0.4766, 0.016, 1e-3, 0.01, 10.0, 1.5e-3);
        assert!((dp - 91.3).abs() < 0.2, "{dp}");
        // Viscous regime: linear in U.
        let a = ergun_pressure_drop(0.4, 0.1, 1e-3, 1e-6, 1.0, 1e-3);
        let b = ergun_pressure_drop(0.4, 0.1, 1e-3, 2e-6, 1.0, 1e-3);
        assert!((b / a - 2.0).abs() < 1e-4);
    }

    #[test]
    fn csv_fields_with_commas_are_quoted() {
        assert_eq!(csv_field("[5, 5, 15]"), "\"[5, 5, 15]\"");
        assert_eq!(csv_field("\"ergun\""), "\"\"\"ergun\"\"\"");
        assert_eq!(csv_field("0.1"), "0.1");
    }
}
