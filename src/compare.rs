//! `fluidize compare CASE --particles A,B --fluid A,B`: the same scene (the same initial
//! particles, steps and models) run on two pairs of sides, each into `DIR/<label>`, and
//! the agreement of every metric: both values and the relative difference
//! |a - b| / max(|a|, |b|). Prints a table and writes `DIR/compare.json`.

use crate::cli::{chain, load_scene_plan, particle_backend};
use crate::engine::{self, RunOptions};
use crate::output::summary::Summary;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// File name of the comparison in the output directory.
pub const COMPARE_FILE: &str = "compare.json";

/// One of the two runs.
#[derive(Debug, Clone, Serialize)]
pub struct CompareSide {
    pub label: String,
    pub fluid: String,
    pub particles: String,
    pub out_dir: PathBuf,
    pub wall_time_s: f64,
    pub steps_particles: u64,
}

/// One metric on both sides.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MetricComparison {
    pub a: Option<f64>,
    pub b: Option<f64>,
    /// |a - b| / max(|a|, |b|); 0 when both are 0; null when either is missing or NaN.
    pub relative_difference: Option<f64>,
}

/// The whole comparison (compare.json).
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub case: String,
    pub sides: [CompareSide; 2],
    pub metrics: BTreeMap<String, MetricComparison>,
}

/// |a - b| / max(|a|, |b|) (0 when both are 0), or None when either is not finite.
pub fn relative_difference(a: f64, b: f64) -> Option<f64> {
    if !a.is_finite() || !b.is_finite() {
        return None;
    }
    let scale = a.abs().max(b.abs());
    Some(if scale == 0.0 {
        0.0
    } else {
        (a - b).abs() / scale
    })
}

/// Metric by metric, over the union of both runs' metric names.
pub fn compare_metrics(a: &Summary, b: &Summary) -> BTreeMap<String, MetricComparison> {
    let finite = |x: Option<&f64>| x.copied().filter(|v| v.is_finite());
    let mut names: Vec<&String> = a.metrics.keys().chain(b.metrics.keys()).collect();
    names.sort();
    names.dedup();
    names
        .into_iter()
        .map(|name| {
            let (va, vb) = (finite(a.metrics.get(name)), finite(b.metrics.get(name)));
            let rel = match (va, vb) {
                (Some(x), Some(y)) => relative_difference(x, y),
                _ => None,
            };
            (
                name.clone(),
                MetricComparison {
                    a: va,
                    b: vb,
                    relative_difference: rel,
                },
            )
        })
        .collect()
}

/// Labels of the two runs: the side names that differ (`native`, `liggghts`), both when
/// both differ (`native-liggghts`), `first`/`second` when the pairs are the same.
fn labels(fluid: &[String; 2], particles: &[String; 2]) -> [String; 2] {
    let pf = fluid[0] != fluid[1];
    let pp = particles[0] != particles[1];
    std::array::from_fn(|i| match (pf, pp) {
        (true, true) => format!("{}-{}", fluid[i], particles[i]),
        (true, false) => fluid[i].clone(),
        (false, true) => particles[i].clone(),
        (false, false) => ["first", "second"][i].to_string(),
    })
}

fn pair(values: &[String], flag: &str) -> Result<[String; 2], String> {
    match values {
        [a, b] => Ok([a.clone(), b.clone()]),
        _ => Err(format!(
            "{flag} takes two sides separated by a comma (e.g. {flag} native,liggghts), got `{}`",
            values.join(",")
        )),
    }
}

/// Entry point of the subcommand; returns the exit code (2 bad usage, 1 a failed run).
pub fn main(
    case: &Path,
    set: &[String],
    particles: &[String],
    fluid: &[String],
    out: Option<PathBuf>,
    quiet: bool,
) -> i32 {
    let (particles, fluid) = match (pair(particles, "--particles"), pair(fluid, "--fluid")) {
        (Ok(p), Ok(f)) => (p, f),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: compare {}: {e}", case.display());
            return 2;
        }
    };
    let mut fluid_backends = [crate::engine::FluidBackend::Native; 2];
    for (b, f) in fluid_backends.iter_mut().zip(&fluid) {
        match crate::cli::fluid_backend(f) {
            Ok(x) => *b = x,
            Err(code) => return code,
        }
    }
    let (scene, plan) = match load_scene_plan(case, set) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&plan.name).join("compare"));
    let labels = labels(&fluid, &particles);
    let mut summaries = Vec::new();
    let mut sides = Vec::new();
    for i in 0..2 {
        let backend = match particle_backend(&particles[i], scene.clone()) {
            Ok(b) => b,
            Err(code) => return code,
        };
        let out_dir = dir.join(&labels[i]);
        if !quiet {
            eprintln!(
                "compare: {} with fluid {} and particles {} into {}",
                plan.name,
                fluid[i],
                particles[i],
                out_dir.display()
            );
        }
        let opts = RunOptions {
            out_dir: out_dir.clone(),
            quiet,
            particles: backend,
            fluid: fluid_backends[i],
            ..Default::default()
        };
        match engine::run(&plan, &opts) {
            Ok(s) => {
                sides.push(CompareSide {
                    label: labels[i].clone(),
                    fluid: fluid[i].clone(),
                    particles: particles[i].clone(),
                    out_dir,
                    wall_time_s: s.wall_time_s,
                    steps_particles: s.steps.particles,
                });
                summaries.push(s);
            }
            Err(e) => {
                eprintln!(
                    "error: compare {}: the {} run: {}",
                    case.display(),
                    labels[i],
                    chain(&e)
                );
                return match e {
                    engine::RunError::Unsupported(_) => 2,
                    _ => 1,
                };
            }
        }
    }
    let comparison = Comparison {
        case: plan.name.clone(),
        metrics: compare_metrics(&summaries[0], &summaries[1]),
        sides: [sides[0].clone(), sides[1].clone()],
    };
    print!("{}", table(&comparison));
    let path = dir.join(COMPARE_FILE);
    let json = serde_json::to_string_pretty(&comparison).expect("plain data serialises");
    if let Err(e) = std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&path, json + "\n")) {
        eprintln!("error: compare: writing {}: {e}", path.display());
        return 1;
    }
    if !quiet {
        eprintln!("{}", path.display());
    }
    0
}

/// The table the command prints: one row per metric and the wall time.
pub fn table(c: &Comparison) -> String {
    let fmt = |x: Option<f64>| x.map(|v| format!("{v:.6e}")).unwrap_or_else(|| "-".into());
    let [a, b] = &c.sides;
    let mut rows: Vec<[String; 4]> = vec![[
        "metric".into(),
        a.label.clone(),
        b.label.clone(),
        "rel. difference".into(),
    ]];
    for (name, m) in &c.metrics {
        rows.push([
            name.clone(),
            fmt(m.a),
            fmt(m.b),
            m.relative_difference
                .map(|r| format!("{r:.3e}"))
                .unwrap_or_else(|| "-".into()),
        ]);
    }
    rows.push([
        "wall_time_s".into(),
        format!("{:.3}", a.wall_time_s),
        format!("{:.3}", b.wall_time_s),
        format!(
            "x{:.2}",
            if a.wall_time_s > 0.0 {
                b.wall_time_s / a.wall_time_s
            } else {
                f64::NAN
            }
        ),
    ]);
    let width: [usize; 4] =
        std::array::from_fn(|k| rows.iter().map(|r| r[k].len()).max().unwrap_or(0));
    let mut s = format!("{}\n", c.case);
    for r in &rows {
        s.push_str(&format!(
            "  {:<w0$}  {:>w1$}  {:>w2$}  {:>w3$}\n",
            r[0],
            r[1],
            r[2],
            r[3],
            w0 = width[0],
            w1 = width[1],
            w2 = width[2],
            w3 = width[3]
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_difference_is_symmetric_and_safe() {
        assert_eq!(relative_difference(1.0, 1.0), Some(0.0));
        assert_eq!(relative_difference(0.0, 0.0), Some(0.0));
        assert!((relative_difference(1.0, 0.99).unwrap() - 0.01).abs() < 1e-12);
        assert_eq!(
            relative_difference(1.0, 0.99),
            relative_difference(0.99, 1.0)
        );
        assert_eq!(relative_difference(f64::NAN, 1.0), None);
    }

    #[test]
    fn labels_name_what_differs() {
        let n = || "native".to_string();
        let l = || "liggghts".to_string();
        assert_eq!(labels(&[n(), n()], &[n(), l()]), ["native", "liggghts"]);
        assert_eq!(labels(&[n(), n()], &[n(), n()]), ["first", "second"]);
        assert_eq!(
            labels(&[n(), "openfoam".into()], &[n(), l()]),
            ["native-native", "openfoam-liggghts"]
        );
    }

    #[test]
    fn a_single_side_is_bad_usage() {
        let err = pair(&["native".into()], "--particles").unwrap_err();
        assert!(err.contains("--particles takes two sides"), "{err}");
    }
}
