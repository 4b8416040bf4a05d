//! `summary.json`, the record of one run that other tools read: case, backends, effects,
//! wall and simulated time, step counts, metrics, stage timings and warnings.
//!
//! JSON has no NaN or infinity. Every f64 here (times, metrics, timings) that is not finite
//! is written as `null`, and `null` reads back as NaN, so a diverged metric never makes
//! the file unreadable; the sign of an infinity is not kept.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::atomic::{io_error, write_atomic};
use super::OutputError;

/// Which implementation ran each side (`"native"`, `"openfoam"`, `"liggghts"`, ...).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Backends {
    pub fluid: String,
    pub particles: String,
}

/// Steps taken by each side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Steps {
    pub fluid: u64,
    pub particles: u64,
}

/// The summary of one run. The fields after `timing_s` are newer than the contract of
/// design.md and default when absent, so older files still read.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scene's name.
    pub case: String,
    pub backends: Backends,
    /// Names of the effects the plan called for.
    pub effects: Vec<String>,
    /// Wall-clock duration of the run, s.
    #[serde(with = "finite_or_null")]
    pub wall_time_s: f64,
    /// Simulated time reached, s.
    #[serde(with = "finite_or_null")]
    pub sim_time_s: f64,
    pub steps: Steps,
    /// The case's metrics by name (`terminal_velocity`, `pressure_drop`, ...), SI units.
    #[serde(with = "finite_or_null_map")]
    pub metrics: BTreeMap<String, f64>,
    /// Wall-clock seconds per stage.
    #[serde(with = "finite_or_null_map")]
    pub timing_s: BTreeMap<String, f64>,
    /// How many times each stage ran.
    #[serde(default)]
    pub stage_calls: BTreeMap<String, u64>,
    /// Warnings raised during the run, in order.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Particles removed through open faces.
    #[serde(default)]
    pub removed_particles: u64,
    /// What exchanging with an external side cost (`--particles liggghts-files`: count,
    /// wait_total_s, wait_mean_s, io_total_s, io_mean_s, stalls_10s, ...); absent otherwise.
    #[serde(
        default,
        skip_serializing_if = "BTreeMap::is_empty",
        with = "finite_or_null_map"
    )]
    pub exchange: BTreeMap<String, f64>,
    /// `completed`; `stopped` (by `--stop-after`, with a checkpoint to continue from);
    /// `interrupted` (by SIGINT or SIGTERM, at a step boundary); or `failed` (then `failure`
    /// says why, where and what to change).
    #[serde(default = "completed")]
    pub status: String,
    /// The diagnosis of a failed run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<crate::stability::Failure>,
    /// What the engine checked as the run went (extremes and balances).
    #[serde(default)]
    pub checks: crate::stability::RunChecks,
}

fn completed() -> String {
    "completed".into()
}

impl Summary {
    /// Writes pretty-printed JSON atomically (a uniquely named temporary, then rename).
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        let mut text = serde_json::to_string_pretty(self)
            .map_err(|e| io_error(path, format!("cannot serialise the summary: {e}")))?;
        text.push('\n');
        write_atomic(path, |out| out.write_all(text.as_bytes()))
    }

    /// Reads a summary written by [`Summary::write`] (or an older version of it).
    pub fn read(path: &Path) -> Result<Self, OutputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| io_error(path, format!("cannot read: {e}")))?;
        serde_json::from_str(&text).map_err(|e| io_error(path, format!("not a valid summary: {e}")))
    }
}

/// Transitional: moved to [`crate::output::finite_or_null`] (the stability checks use it
/// too, and this file uses theirs).
pub use crate::output::finite_or_null;

/// Serde helper for a map of f64 values: non-finite as `null`, `null` as NaN.
pub mod finite_or_null_map {
    use std::collections::BTreeMap;

    use serde::ser::SerializeMap;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(
        map: &BTreeMap<String, f64>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        let mut out = serializer.serialize_map(Some(map.len()))?;
        for (key, value) in map {
            let value = value.is_finite().then_some(*value);
            out.serialize_entry(key, &value)?;
        }
        out.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<BTreeMap<String, f64>, D::Error> {
        let map = BTreeMap::<String, Option<f64>>::deserialize(deserializer)?;
        Ok(map
            .into_iter()
            .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Summary {
        Summary {
            case: "settling_sphere".into(),
            backends: Backends {
                fluid: "native".into(),
                particles: "native".into(),
            },
            effects: vec!["gravity".into(), "drag".into()],
            wall_time_s: 1.25,
            sim_time_s: 0.5,
            steps: Steps {
                fluid: 500,
                particles: 50_000,
            },
            metrics: [("terminal_velocity".to_string(), 0.1 + 0.2)].into(),
            timing_s: [("contact".to_string(), 0.75)].into(),
            stage_calls: [("contact".to_string(), 50_000)].into(),
            warnings: vec!["clamped void fraction 3 times".into()],
            removed_particles: 2,
            exchange: [("stalls_10s".to_string(), 1.0)].into(),
            status: "completed".into(),
            failure: None,
            checks: crate::stability::RunChecks {
                steps: 500,
                kinetic_energy_max: 1e-6,
                particle_speed_max: 0.1,
                fluid_speed_max: 0.2,
                void_fraction_min: 0.4,
                void_fraction_max: 1.0,
                volume_imbalance_max: 1e-15,
                exchange_imbalance_max: 1e-14,
            },
        }
    }

    #[test]
    fn round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        let s = sample();
        s.write(&path).unwrap();
        assert!(!dir.path().join("summary.json.tmp").exists());
        assert_eq!(Summary::read(&path).unwrap(), s);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\n  \"case\": \"settling_sphere\""), "{text}");
    }

    #[test]
    fn non_finite_values_are_null_and_read_back_as_nan() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        let mut s = sample();
        s.metrics.insert("bed_height".into(), f64::NAN);
        s.metrics.insert("pressure_drop".into(), f64::INFINITY);
        s.wall_time_s = f64::NEG_INFINITY;
        s.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert!(json["metrics"]["bed_height"].is_null());
        assert!(json["metrics"]["pressure_drop"].is_null());
        assert!(json["wall_time_s"].is_null());
        assert_eq!(json["metrics"]["terminal_velocity"], 0.1 + 0.2);
        let back = Summary::read(&path).unwrap();
        assert!(back.metrics["bed_height"].is_nan());
        assert!(back.metrics["pressure_drop"].is_nan());
        assert!(back.wall_time_s.is_nan());
        assert_eq!(back.metrics["terminal_velocity"], 0.1 + 0.2);
    }

    #[test]
    fn older_files_without_the_newer_fields_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        std::fs::write(
            &path,
            r#"{"case": "ergun", "backends": {"fluid": "openfoam", "particles": "liggghts"},
                "effects": [], "wall_time_s": 3, "sim_time_s": 0.1,
                "steps": {"fluid": 10, "particles": 1000},
                "metrics": {"pressure_drop": 1234.5}, "timing_s": {}}"#,
        )
        .unwrap();
        let s = Summary::read(&path).unwrap();
        assert_eq!(s.case, "ergun");
        assert_eq!(s.metrics["pressure_drop"], 1234.5);
        assert!(s.warnings.is_empty() && s.stage_calls.is_empty());
        assert_eq!(s.removed_particles, 0);
    }

    #[test]
    fn invalid_file_names_path_and_reason() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        std::fs::write(&path, "{\"case\": 3}").unwrap();
        let err = Summary::read(&path).unwrap_err().to_string();
        assert!(
            err.contains("summary.json") && err.contains("not a valid summary"),
            "{err}"
        );
    }
}
