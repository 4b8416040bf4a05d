//! The DEM benchmark of `fluidize bench`: whole-run throughput of a scene, native (at each
//! thread count) beside LIGGGHTS on the same initial particles, in one run, as
//! particle-steps per second and as ratios, with where the time goes; and the cost of one
//! coupling exchange with LIGGGHTS in-process and through files. Writes `bench.json`.

use crate::bench::error::BenchError;
use crate::bench::memory::PeakMemory;
use crate::case::{self, CaseError};
use crate::engine::{self, RunOptions};
use crate::plan::Plan;
use crate::scene;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One side's result.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    pub side: String,
    pub threads: usize,
    pub particles: usize,
    pub steps: u64,
    /// Seconds of the time loop (setup excluded).
    pub loop_time_s: f64,
    pub particle_steps_per_s: f64,
    /// Seconds per stage.
    pub breakdown_s: BTreeMap<String, f64>,
    /// Memory per particle, bytes: native, the growth of the process's peak resident set
    /// over the run ([`crate::bench::memory`]); LIGGGHTS, its own count of its arrays
    /// (`Memory usage per processor`). None where it could not be read.
    pub memory_bytes_per_particle: Option<f64>,
}

/// The whole benchmark report.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub case: String,
    pub rows: Vec<BenchRow>,
    /// Native throughput over LIGGGHTS's, per native thread count.
    pub ratio_to_liggghts: BTreeMap<String, f64>,
    pub liggghts: String,
    /// The cost of one coupling exchange, LIGGGHTS in-process and through files, from
    /// the same deck, apart from the DEM work (empty without LIGGGHTS).
    pub exchange: Vec<crate::backends::liggghts::ExchangeRow>,
}

/// Exchanges the exchange rows time, and the DEM steps between two of them.
pub const EXCHANGE_BENCH: (u64, u64) = (20, 10);

/// File name of the report in the output directory.
pub const BENCH_FILE: &str = "bench.json";

/// Runs the DEM benchmark of `case` (with `set`) at each of `threads`, LIGGGHTS as
/// `liggghts` says (auto: when installed, yes: fail without it, no), into `out`.
pub fn run(
    case: &Path,
    set: &[String],
    threads: &[usize],
    liggghts: &str,
    out: &Path,
) -> Result<BenchReport, BenchError> {
    if !["auto", "yes", "no"].contains(&liggghts) {
        return Err(BenchError::LiggghtsChoice(liggghts.to_string()));
    }
    let scene0 = scene::load(case, set).map_err(CaseError::from)?;
    let mut rows = Vec::new();
    let mut base_plan: Option<Plan> = None;
    for &t in threads {
        let mut set_t = set.to_vec();
        set_t.push(format!("dem.threads={t}"));
        set_t.push("output.csv=false".into());
        set_t.push("output.vtk=false".into());
        let (_, plan) = case::load(case, &set_t)?;
        eprintln!(
            "native, {t} thread(s): {} particles, {} steps ...",
            plan.initial.len(),
            plan.dem.steps
        );
        let opts = RunOptions {
            out_dir: out.join(format!("native_{t}")),
            quiet: false,
            ..Default::default()
        };
        let watch = PeakMemory::start();
        let summary = engine::run(&plan, &opts)?;
        let grown = watch.and_then(|w| w.growth());
        let loop_time: f64 = summary.timing_s.values().sum();
        rows.push(BenchRow {
            side: "native".into(),
            threads: t,
            particles: plan.initial.len(),
            steps: summary.steps.particles,
            loop_time_s: loop_time,
            particle_steps_per_s: plan.initial.len() as f64 * summary.steps.particles as f64
                / loop_time,
            breakdown_s: summary.timing_s.clone(),
            memory_bytes_per_particle: grown.map(|b| b as f64 / plan.initial.len().max(1) as f64),
        });
        base_plan.get_or_insert(plan);
    }
    let plan = match base_plan {
        Some(p) => p,
        None => Plan::new(&scene0).map_err(CaseError::from)?,
    };
    let liggghts_status = match liggghts {
        "no" => "not run (--liggghts no)".to_string(),
        _ => match crate::backends::liggghts::bench_row(&plan, &out.join("liggghts")) {
            Ok(row) => {
                rows.push(row);
                "run".to_string()
            }
            Err(e) if liggghts == "auto" && e.is_not_installed() => {
                eprintln!("LIGGGHTS not run: {e}");
                format!("not installed: {e}")
            }
            Err(e) => return Err(BenchError::Liggghts(e)),
        },
    };
    let mut exchange = Vec::new();
    if liggghts_status == "run" {
        let (exchanges, interval) = EXCHANGE_BENCH;
        exchange = crate::backends::liggghts::exchange_rows(
            &plan,
            &out.join("exchange"),
            interval,
            exchanges,
        )
        .map_err(BenchError::Exchange)?;
    }
    let mut ratio = BTreeMap::new();
    if let Some(l) = rows.iter().find(|r| r.side == "liggghts").cloned() {
        for r in rows.iter().filter(|r| r.side == "native") {
            ratio.insert(
                format!("native_{}_threads", r.threads),
                r.particle_steps_per_s / l.particle_steps_per_s,
            );
        }
    }
    let report = BenchReport {
        case: plan.name.clone(),
        rows,
        ratio_to_liggghts: ratio,
        liggghts: liggghts_status,
        exchange,
    };
    std::fs::create_dir_all(out).map_err(BenchError::write(out))?;
    let json = serde_json::to_string_pretty(&report).expect("plain data serialises");
    std::fs::write(out.join(BENCH_FILE), json).map_err(BenchError::write(out))?;
    eprintln!("wrote {}", out.join(BENCH_FILE).display());
    Ok(report)
}
