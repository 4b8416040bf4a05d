//! `fluidize compare CASE --particles A,B --fluid A,B`: the same scene (the same initial
//! particles, steps and models) run on two pairs of sides, each into `DIR/<label>`, and
//! the agreement of every metric: both values and the relative difference
//! |a - b| / max(|a|, |b|), as a table ([`table`]) and `DIR/compare.json` ([`write`]).

use crate::engine::{self, FluidBackend, ParticleBackend, RunError, RunOptions};
use crate::output::summary::Summary;
use crate::plan::Plan;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// File name of the comparison in the output directory.
pub const COMPARE_FILE: &str = "compare.json";

/// Why a comparison failed.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// One of the runs failed. Exit code 1, or 2 for an option its side cannot honour.
    #[error("the {label} run: {source}")]
    Run {
        label: String,
        source: Box<RunError>,
    },
    /// compare.json could not be written. Exit code 1.
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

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

/// Runs `plan` on the two pairs of sides, each into `dir/<label>` (progress lines on
/// stderr unless `quiet`), and compares every metric.
pub fn run(
    plan: &Plan,
    fluid: [FluidBackend; 2],
    particles: [ParticleBackend; 2],
    dir: &Path,
    quiet: bool,
) -> Result<Comparison, CompareError> {
    let fluid_names = fluid.map(|f| f.name().to_string());
    let particle_names = [0, 1].map(|i| particles[i].name().to_string());
    let labels = labels(&fluid_names, &particle_names);
    let mut summaries = Vec::new();
    let mut sides = Vec::new();
    for (i, backend) in particles.into_iter().enumerate() {
        let out_dir = dir.join(&labels[i]);
        if !quiet {
            eprintln!(
                "compare: {} with fluid {} and particles {} into {}",
                plan.name,
                fluid_names[i],
                particle_names[i],
                out_dir.display()
            );
        }
        let opts = RunOptions {
            out_dir: out_dir.clone(),
            quiet,
            particles: backend,
            fluid: fluid[i],
            ..Default::default()
        };
        let s = engine::run(plan, &opts).map_err(|source| CompareError::Run {
            label: labels[i].clone(),
            source: Box::new(source),
        })?;
        sides.push(CompareSide {
            label: labels[i].clone(),
            fluid: fluid_names[i].clone(),
            particles: particle_names[i].clone(),
            out_dir,
            wall_time_s: s.wall_time_s,
            steps_particles: s.steps.particles,
        });
        summaries.push(s);
    }
    Ok(Comparison {
        case: plan.name.clone(),
        metrics: compare_metrics(&summaries[0], &summaries[1]),
        sides: [sides[0].clone(), sides[1].clone()],
    })
}

/// Writes `dir/compare.json` atomically (a reader, or a second compare into the same
/// directory, sees the old or the new complete file); returns its path.
pub fn write(comparison: &Comparison, dir: &Path) -> Result<PathBuf, CompareError> {
    let path = dir.join(COMPARE_FILE);
    let json = serde_json::to_string_pretty(comparison).expect("plain data serialises");
    std::fs::create_dir_all(dir)
        .and_then(|_| {
            crate::output::atomic::write_atomic_io(&path, |out| {
                std::io::Write::write_all(out, (json + "\n").as_bytes())
            })
        })
        .map_err(|source| CompareError::Write {
            path: path.clone(),
            source,
        })?;
    Ok(path)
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
    fn compare_json_is_replaced_atomically_not_rewritten_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let side = |label: &str| CompareSide {
            label: label.into(),
            fluid: "native".into(),
            particles: "native".into(),
            out_dir: dir.path().join(label),
            wall_time_s: 1.0,
            steps_particles: 10,
        };
        let c = Comparison {
            case: "case".into(),
            sides: [side("first"), side("second")],
            metrics: BTreeMap::new(),
        };
        // A reader's hard link to the old compare.json: written in place (truncated and
        // refilled), the reader would see the new (or a half-written) text; replaced by a
        // rename, it keeps the old complete file.
        let path = dir.path().join(COMPARE_FILE);
        std::fs::write(&path, "old\n").unwrap();
        let reader = dir.path().join("reader");
        std::fs::hard_link(&path, &reader).unwrap();
        assert_eq!(write(&c, dir.path()).unwrap(), path);
        assert_eq!(std::fs::read_to_string(&reader).unwrap(), "old\n");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(json["case"], "case");
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(
            names,
            ["compare.json", "reader"],
            "no temporary left behind"
        );
    }
}
