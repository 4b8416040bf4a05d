//! The insertion's error messages: a scene key out of range with its value and what is
//! expected, computed quantities with four significant digits.

use crate::scene::{Scene, SceneError};

/// A [`SceneError::OutOfRange`] of the scene's file.
pub fn out_of_range(scene: &Scene, key: String, value: String, expected: String) -> SceneError {
    SceneError::OutOfRange {
        file: scene.source.clone(),
        key,
        value,
        expected,
    }
}

/// A computed quantity in a message (four significant digits).
pub fn computed(v: f64) -> String {
    format!("{v:.3e}")
}
