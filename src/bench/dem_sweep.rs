//! The DEM's cost curve, `fluidize bench [CASE] --particles-sweep`: the case's particles
//! scaled to about 1e3, 1e4, 1e5 and 2e5, the domain (and every group's region) stretched by
//! the cube root of the count's ratio about its lower corner, so that the solid fraction and
//! the fall heights' share of the box stay the case's, each size run for the same number of
//! steps from its first (the same phase of a pour) through the DEM benchmark ([`dem::run`]:
//! native at the first thread count beside LIGGGHTS, with the exchange rows). Writes
//! `bench_dem_sweep.json` (throughput, memory per particle, the ratios per size) and the
//! log-log `bench_dem_sweep.svg` of particle-steps per second against particles.

use crate::bench::dem::{self, BenchReport, BenchRow};
use crate::bench::error::BenchError;
use crate::bench::sweep_output::{write_sweep, SweepPlot};
use crate::output::plot::line::Series;
use crate::scene::Scene;
use serde::Serialize;
use std::path::Path;

/// The particle counts `--particles-sweep` aims at.
pub const SWEEP_PARTICLES: [f64; 4] = [1e3, 1e4, 1e5, 2e5];
/// DEM steps each size runs unless told otherwise.
pub const SWEEP_STEPS: u64 = 2000;
/// File names of the sweep's report and plot in the output directory.
pub const SWEEP_FILE: &str = "bench_dem_sweep.json";
pub const SWEEP_PLOT: &str = "bench_dem_sweep.svg";

/// One size of the sweep: its rows and what they compare.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSize {
    pub particles: usize,
    /// Native over LIGGGHTS particle-steps per second (NaN without LIGGGHTS).
    pub ratio_to_liggghts: f64,
    /// The size's whole benchmark report (rows, exchange rows).
    pub report: BenchReport,
}

/// The DEM's cost curve.
#[derive(Debug, Clone, Serialize)]
pub struct DemSweepReport {
    pub case: String,
    /// Steps every size ran.
    pub steps: u64,
    pub threads: usize,
    pub sizes: Vec<SweepSize>,
}

/// The `--set` overrides that scale `scene` to about `target` particles (each group's count
/// in proportion, the domain and the regions stretched about the domain's lower corner by
/// the cube root of the ratio), and the count they give. Refused, with the reason, for what
/// does not scale with the box: walls inside it, large bodies, clumps, a fluid, particles
/// read from files.
pub fn scaled_overrides(sc: &Scene, target: f64) -> Result<(usize, Vec<String>), String> {
    let why = if !sc.walls.is_empty() {
        Some("it has [[walls]], which do not scale with the box")
    } else if !sc.bodies.is_empty() {
        Some("it has [[bodies]]")
    } else if !sc.clumps.is_empty() {
        Some("it has [[clumps]]")
    } else if sc.fluid.is_some() {
        Some("it has a [fluid] (the DEM sweep times the particles alone)")
    } else if sc.particles.iter().any(|g| g.file.is_some()) {
        Some("a particle group is read from a file")
    } else {
        None
    };
    if let Some(why) = why {
        return Err(format!(
            "the particle sweep scales the scene's box, and {why}"
        ));
    }
    let n0: usize = sc.particles.iter().map(|g| g.count).sum();
    if n0 == 0 {
        return Err("the particle sweep needs particles".into());
    }
    let ratio = target / n0 as f64;
    let f = ratio.cbrt();
    let lo = sc.domain.min;
    let stretch = |x: [f64; 3]| -> String {
        let v: Vec<String> = (0..3)
            .map(|a| format!("{:e}", lo[a] + f * (x[a] - lo[a])))
            .collect();
        format!("[{}]", v.join(","))
    };
    let mut set = vec![format!("domain.max={}", stretch(sc.domain.max))];
    let mut n = 0;
    for (i, g) in sc.particles.iter().enumerate() {
        let count = ((g.count as f64 * ratio).round() as usize).max(1);
        n += count;
        set.push(format!("particles.{i}.count={count}"));
        if let Some(r) = &g.region {
            set.push(format!("particles.{i}.region.min={}", stretch(r.min)));
            set.push(format!("particles.{i}.region.max={}", stretch(r.max)));
        }
    }
    Ok((n, set))
}

/// Runs the DEM benchmark on the case scaled to each of [`SWEEP_PARTICLES`], `steps` steps
/// each, at the first of `threads`, LIGGGHTS as `liggghts` says, into `out/sweep_N`; writes
/// [`SWEEP_FILE`] and [`SWEEP_PLOT`] into `out`.
pub fn sweep(
    case: &Path,
    set: &[String],
    threads: &[usize],
    liggghts: &str,
    steps: u64,
    out: &Path,
) -> Result<DemSweepReport, BenchError> {
    let (sc, plan0) = crate::case::load(case, set)?;
    let refuse = |reason: String| BenchError::Sweep {
        case: case.to_path_buf(),
        reason,
    };
    if steps == 0 {
        return Err(refuse("--sweep-steps 0: at least one step".into()));
    }
    let threads = &threads[..threads.len().min(1)];
    let mut sizes = Vec::new();
    for target in SWEEP_PARTICLES {
        let (n, mut s) = scaled_overrides(&sc, target).map_err(refuse)?;
        s.splice(0..0, set.iter().cloned());
        s.push(format!("scene.duration={:e}", plan0.dem.dt * steps as f64));
        let report = dem::run(case, &s, threads, liggghts, &out.join(format!("sweep_{n}")))?;
        let rate = |side: &str| {
            report
                .rows
                .iter()
                .find(|r| r.side == side)
                .map_or(f64::NAN, |r| r.particle_steps_per_s)
        };
        sizes.push(SweepSize {
            particles: n,
            ratio_to_liggghts: rate("native") / rate("liggghts"),
            report,
        });
    }
    let report = DemSweepReport {
        case: plan0.name.clone(),
        steps,
        threads: threads.first().copied().unwrap_or(plan0.dem.threads),
        sizes,
    };
    let series = ["native", "liggghts"]
        .iter()
        .map(|side| Series {
            name: side.to_string(),
            points: side_rows(&report, side)
                .map(|r| (r.particles as f64, r.particle_steps_per_s))
                .collect(),
        })
        .collect();
    let title = format!(
        "{}: DEM throughput against particles ({} steps each)",
        report.case, report.steps
    );
    write_sweep(
        out,
        SWEEP_FILE,
        &report,
        SWEEP_PLOT,
        SweepPlot {
            title,
            x_label: "particles",
            y_label: "particle-steps per second (1/s)",
            series,
        },
    )?;
    Ok(report)
}

/// The sweep's rows of one side, in size order.
pub fn side_rows<'a>(
    report: &'a DemSweepReport,
    side: &'a str,
) -> impl Iterator<Item = &'a BenchRow> {
    report
        .sizes
        .iter()
        .flat_map(move |s| s.report.rows.iter().filter(move |r| r.side == side))
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::particles::insert::test_scenes::{scene, BASE};

    /// Two groups in the 0.1 m box, the second in the upper half of one side.
    const GROUPS: &str = r#"
[[particles]]
material = "glass"
count = 20000
diameter = 0.003
[[particles]]
material = "steel"
count = 5000
diameter = 0.002
region = { min = [0.0, 0.0, 0.05], max = [0.05, 0.1, 0.1] }
"#;

    #[test]
    fn the_box_stretches_by_the_cube_root_about_its_lower_corner() {
        let (n, set) = scaled_overrides(&scene(GROUPS), 2e5).unwrap();
        assert_eq!(n, 200_000);
        assert_eq!(
            set,
            [
                "domain.max=[2e-1,2e-1,2e-1]",
                "particles.0.count=160000",
                "particles.1.count=40000",
                "particles.1.region.min=[0e0,0e0,1e-1]",
                "particles.1.region.max=[1e-1,2e-1,2e-1]",
            ]
        );
        // The overrides load: the scaled scene is valid.
        let text = format!("{BASE}{GROUPS}");
        let scaled = crate::scene::from_str(&text, Path::new("sweep.toml"), &set).unwrap();
        assert_eq!(scaled.particles[1].count, 40000);
    }

    #[test]
    fn what_does_not_scale_with_the_box_is_refused() {
        let with_wall = format!(
            "{GROUPS}\n[[walls]]\ntype = \"plane\"\npoint = [0.0, 0.0, 0.05]\nnormal = [0.0, 0.0, 1.0]\n"
        );
        let err = scaled_overrides(&scene(&with_wall), 1e3).unwrap_err();
        assert!(err.contains("[[walls]]"), "{err}");
    }
}
