//! Serde helper for one f64 in JSON, which has no NaN or infinity: a non-finite value is
//! written as `null`, and `null` reads back as NaN (`#[serde(with = "...")]`). Used by
//! summary.json and by the run-time checks and failure diagnosis it holds.

use serde::{Deserialize, Deserializer, Serializer};

pub fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() {
        serializer.serialize_f64(*value)
    } else {
        serializer.serialize_none()
    }
}

pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::NAN))
}
