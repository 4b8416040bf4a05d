//! The contact settings of the plan: the normal model, rolling resistance and the linear
//! model's parameters, as the kernels need them.

use crate::scene::{ContactModel, RollingModel, Scene};

/// Contact model settings the kernels need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPlan {
    pub model: ContactModel,
    pub rolling: RollingModel,
    /// Linear model: a fixed normal stiffness, N/m (else LIGGGHTS's hooke formula).
    pub stiffness: Option<f64>,
    pub tangential_stiffness_ratio: f64,
    pub characteristic_velocity: f64,
    pub rolling_damping: f64,
}

/// The contact settings of the kernels.
pub fn contact_plan(scene: &Scene, any_rolling: bool) -> ContactPlan {
    ContactPlan {
        model: scene.contact.model,
        rolling: if any_rolling {
            scene.contact.rolling
        } else {
            RollingModel::None
        },
        stiffness: scene.contact.stiffness,
        tangential_stiffness_ratio: scene.contact.tangential_stiffness_ratio,
        characteristic_velocity: scene.contact.characteristic_velocity,
        rolling_damping: scene.contact.rolling_damping,
    }
}
