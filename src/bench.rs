//! `fluidize bench`: whole-run DEM throughput of a scene, native (at each thread count)
//! beside LIGGGHTS on the same initial particles, in one run, reported as particle-steps
//! per second and as ratios, with where the time goes. Writes `bench.json`.

use crate::engine::{self, RunOptions};
use crate::plan::Plan;
use crate::scene;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

/// Entry point of the subcommand; returns the exit code.
pub fn main(
    case: &Path,
    set: &[String],
    threads: &[usize],
    liggghts: &str,
    out: Option<PathBuf>,
) -> i32 {
    match run(case, set, threads, liggghts, out) {
        Ok(report) => {
            print_report(&report);
            0
        }
        Err((code, message)) => {
            eprintln!("error: bench {}: {message}", case.display());
            code
        }
    }
}

/// `fluidize bench --fluid-case CASE`: the fluid sides (see
/// [`crate::backends::openfoam::bench`]); returns the exit code.
pub fn fluid_main(case: &Path, set: &[String], out: Option<PathBuf>) -> i32 {
    let out = out.unwrap_or_else(|| PathBuf::from("out").join("bench"));
    match crate::backends::openfoam::bench::run(case, set, &out) {
        Ok(report) => {
            crate::backends::openfoam::bench::print_report(&report);
            0
        }
        Err(message) => {
            eprintln!("error: bench --fluid-case {}: {message}", case.display());
            1
        }
    }
}

fn run(
    case: &Path,
    set: &[String],
    threads: &[usize],
    liggghts: &str,
    out: Option<PathBuf>,
) -> Result<BenchReport, (i32, String)> {
    if !["auto", "yes", "no"].contains(&liggghts) {
        return Err((
            2,
            format!("--liggghts `{liggghts}`: valid values are auto, yes, no"),
        ));
    }
    let scene0 = scene::load(case, set).map_err(|e| (2, e.to_string()))?;
    let out = out.unwrap_or_else(|| PathBuf::from("out").join("bench"));
    let mut rows = Vec::new();
    let mut base_plan: Option<Plan> = None;
    for &t in threads {
        let mut set_t = set.to_vec();
        set_t.push(format!("dem.threads={t}"));
        set_t.push("output.csv=false".into());
        set_t.push("output.vtk=false".into());
        let scene = scene::load(case, &set_t).map_err(|e| (2, e.to_string()))?;
        let plan = Plan::new(&scene).map_err(|e| (2, e.to_string()))?;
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
        let summary = engine::run(&plan, &opts).map_err(|e| (1, crate::cli::chain(&e)))?;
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
        });
        base_plan.get_or_insert(plan);
    }
    let plan = match base_plan {
        Some(p) => p,
        None => Plan::new(&scene0).map_err(|e| (2, e.to_string()))?,
    };
    let liggghts_status = match liggghts {
        "no" => "not run (--liggghts no)".to_string(),
        _ => match crate::backends::liggghts::bench_row(&scene0, &plan, &out.join("liggghts")) {
            Ok(row) => {
                rows.push(row);
                "run".to_string()
            }
            Err(e) if liggghts == "auto" && e.is_not_installed() => {
                eprintln!("LIGGGHTS not run: {e}");
                format!("not installed: {e}")
            }
            Err(e) => return Err((1, format!("LIGGGHTS: {e}"))),
        },
    };
    let mut exchange = Vec::new();
    if liggghts_status == "run" {
        let (exchanges, interval) = EXCHANGE_BENCH;
        exchange = crate::backends::liggghts::exchange_rows(
            &scene0,
            &plan,
            &out.join("exchange"),
            interval,
            exchanges,
        )
        .map_err(|e| (1, format!("LIGGGHTS exchange: {}", crate::cli::chain(&e))))?;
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
    std::fs::create_dir_all(&out).map_err(|e| (1, format!("{}: {e}", out.display())))?;
    let json = serde_json::to_string_pretty(&report).map_err(|e| (1, e.to_string()))?;
    std::fs::write(out.join("bench.json"), json)
        .map_err(|e| (1, format!("{}: {e}", out.display())))?;
    eprintln!("wrote {}", out.join("bench.json").display());
    Ok(report)
}

fn print_report(r: &BenchReport) {
    println!("benchmark `{}`", r.case);
    println!(
        "{:<10} {:>7} {:>10} {:>8} {:>12} {:>16}",
        "side", "threads", "particles", "steps", "loop time s", "particle-steps/s"
    );
    for row in &r.rows {
        println!(
            "{:<10} {:>7} {:>10} {:>8} {:>12.2} {:>16.4e}",
            row.side,
            row.threads,
            row.particles,
            row.steps,
            row.loop_time_s,
            row.particle_steps_per_s
        );
    }
    for row in &r.rows {
        let total: f64 = row.breakdown_s.values().sum();
        let parts: Vec<String> = row
            .breakdown_s
            .iter()
            .map(|(k, v)| format!("{k} {:.0}%", 100.0 * v / total))
            .collect();
        println!(
            "  {} ({} threads): {}",
            row.side,
            row.threads,
            parts.join(", ")
        );
    }
    for (k, v) in &r.ratio_to_liggghts {
        println!("{k} / liggghts = {v:.2}");
    }
    if r.ratio_to_liggghts.is_empty() {
        println!("LIGGGHTS: {}", r.liggghts);
    }
    if !r.exchange.is_empty() {
        println!("coupling exchange (particles out, fluid forces in; DEM work excluded):");
        println!(
            "{:<16} {:>10} {:>10} {:>9} {:>14} {:>20} {:>10} {:>7}",
            "side",
            "particles",
            "exchanges",
            "interval",
            "ms/exchange",
            "ms/exchange/1000 p",
            "ours ms",
            "stalls"
        );
        for e in &r.exchange {
            println!(
                "{:<16} {:>10} {:>10} {:>9} {:>14.3} {:>20.4} {:>10.3} {:>7}",
                e.side,
                e.particles,
                e.exchanges,
                e.interval,
                e.ms_per_exchange,
                e.ms_per_exchange_per_1000,
                e.ours_ms_per_exchange,
                e.stalls
            );
        }
    }
}
