//! The exchange rows of `fluidize bench`: what one coupling exchange costs (particles out,
//! fluid forces in) with LIGGGHTS in-process and with the stock binary through files, from
//! the same deck, measured apart from the DEM work, per exchange and per 1,000 particles.
//!
//! - in-process: the seconds the library side spends reading x, v, r (and omega, mass,
//!   type) out of LIGGGHTS's arrays and writing Ksl, uf and dragforce into them, over the
//!   exchanges done;
//! - files: LIGGGHTS's loop time with `couple_every N file` minus its loop time on the same
//!   deck and steps with the same fixes never exchanging, over the
//!   exchanges: its writing and reading the files plus the time it waits on our reading,
//!   parsing and writing them (our own share is reported beside it).

use super::files::{LiggghtsFiles, FILES_INPUT};
use super::{run_liggghts, DeckFiles, LiggghtsError, LiggghtsLibrary};
use crate::particles::{FluidLoad, ParticleSide};
use crate::plan::Plan;
use serde::Serialize;
use std::path::Path;

/// The cost of one exchange on one path.
#[derive(Debug, Clone, Serialize)]
pub struct ExchangeRow {
    /// `liggghts` (in-process) or `liggghts-files`.
    pub side: String,
    pub particles: usize,
    pub exchanges: u64,
    /// DEM steps between two exchanges.
    pub interval: u64,
    /// Milliseconds per exchange, both directions.
    pub ms_per_exchange: f64,
    /// The same per 1,000 particles.
    pub ms_per_exchange_per_1000: f64,
    /// Of it, our own side (files: reading, parsing, writing), ms per exchange.
    pub ours_ms_per_exchange: f64,
    /// 10 s stalls seen (files).
    pub stalls: u64,
}

fn row(
    side: &str,
    n: usize,
    exchanges: u64,
    interval: u64,
    seconds: f64,
    ours: f64,
) -> ExchangeRow {
    let ms = 1e3 * seconds / exchanges as f64;
    ExchangeRow {
        side: side.into(),
        particles: n,
        exchanges,
        interval,
        ms_per_exchange: ms,
        ms_per_exchange_per_1000: ms * 1000.0 / n.max(1) as f64,
        ours_ms_per_exchange: 1e3 * ours / exchanges as f64,
        stalls: 0,
    }
}

fn bench_error(e: impl std::fmt::Display) -> LiggghtsError {
    LiggghtsError::Unsupported {
        what: "the exchange benchmark".into(),
        why: e.to_string(),
    }
}

/// Runs `exchanges` exchanges every `interval` DEM steps of the scene's initial particles
/// on both paths (decks and logs in `dir/library`, `dir/files`, `dir/files_baseline`).
pub fn exchange_rows(
    plan: &Plan,
    dir: &Path,
    interval: u64,
    exchanges: u64,
) -> Result<Vec<ExchangeRow>, LiggghtsError> {
    let n = plan.initial.len();
    let zero = FluidLoad {
        explicit: vec![[0.0; 3]; n],
        drag_coefficient: vec![0.0; n],
        fluid_velocity: vec![[0.0; 3]; n],
        explicit_torque: Vec::new(),
    };
    let mut rows = Vec::new();

    eprintln!(
        "exchange, in-process: {n} particles, {exchanges} exchanges every {interval} steps ..."
    );
    {
        let mut lib = LiggghtsLibrary::with_coupling(plan, &dir.join("library"), true, None)
            .map_err(bench_error)?;
        for _ in 0..exchanges {
            lib.set_fluid_load(zero.clone());
            lib.advance(interval).map_err(bench_error)?;
        }
        let seconds = lib
            .timing()
            .iter()
            .find(|(k, _)| *k == "liggghts_exchange")
            .map(|(_, v)| *v)
            .unwrap_or(f64::NAN);
        rows.push(row("liggghts", n, exchanges, interval, seconds, seconds));
    }

    eprintln!("exchange, files: {n} particles, {exchanges} exchanges every {interval} steps ...");
    let steps = interval * exchanges;
    let files_dir = dir.join("files");
    let mut files = LiggghtsFiles::coupled(plan, &files_dir, interval, steps)?;
    for _ in 0..exchanges {
        files.set_fluid_load(zero.clone());
        files.advance(interval).map_err(bench_error)?;
    }
    let cost = files.cost();
    drop(files);
    let coupled_log =
        std::fs::read_to_string(files_dir.join(super::files::FILES_LOG)).map_err(|e| {
            LiggghtsError::Io {
                action: "reading",
                path: files_dir.join(super::files::FILES_LOG),
                source: e,
            }
        })?;
    let coupled = super::parse_log(&coupled_log).map_err(bench_error)?;

    // The same deck and steps, the coupling fix never exchanging.
    let base_dir = dir.join("files_baseline");
    std::fs::create_dir_all(&base_dir).map_err(|e| LiggghtsError::Io {
        action: "creating",
        path: base_dir.clone(),
        source: e,
    })?;
    let script =
        std::fs::read_to_string(files_dir.join(FILES_INPUT)).map_err(|e| LiggghtsError::Io {
            action: "reading",
            path: files_dir.join(FILES_INPUT),
            source: e,
        })?;
    // Created at step 0 (no reset) and coupling every steps + 1: it never exchanges.
    let baseline_script = script
        .replace(
            &format!("couple_every {interval} file"),
            &format!("couple_every {} file", steps + 1),
        )
        .replace(&format!("reset_timestep {}\n", steps + 1), "");
    let input = base_dir.join(FILES_INPUT);
    std::fs::write(&input, baseline_script).map_err(|e| LiggghtsError::Io {
        action: "writing",
        path: input.clone(),
        source: e,
    })?;
    let deck = DeckFiles {
        dir: base_dir.clone(),
        input,
        data: files_dir.join(super::DATA_FILE),
        particles: n,
        steps,
        time_step: plan.dem.dt,
    };
    let base = run_liggghts(&deck, &base_dir)?;
    // Exchanges: one at step 0 and one every interval.
    let count = cost.count;
    let mut r = row(
        "liggghts-files",
        n,
        count,
        interval,
        (coupled.loop_time_s - base.loop_time_s).max(0.0),
        cost.io_s,
    );
    r.stalls = cost.stalls;
    rows.push(r);
    Ok(rows)
}
