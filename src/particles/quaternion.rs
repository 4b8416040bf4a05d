//! The orientation of rigid clumps, body to space: nalgebra's unit quaternions
//! ([`Quat`]), with the bridge to the crate's `[f64; 3]` vectors (rotation to the space
//! frame and back) and the `[w, x, y, z]` components a checkpoint stores. nalgebra is used
//! so that the quaternion algebra (products, the quaternion of a rotation matrix) is a
//! maintained library's rather than this crate's own. Two operations keep a hand-written
//! order of the same sums, [`rotate`] (v + 2w (u x v) + 2u x (u x v)) and [`renormalize`]:
//! nalgebra's summation order differs in the last bits, and over a clump bed's thousands of
//! steps that changes the trajectories (by 1e-9 in a bed's metrics): with these two, every
//! run gives the numbers it gave before nalgebra.

use crate::vec3::{self, Vec3};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion};

/// A unit quaternion, body to space.
pub type Quat = UnitQuaternion<f64>;

/// The identity orientation.
pub fn identity() -> Quat {
    UnitQuaternion::identity()
}

/// The quaternion of components `[w, x, y, z]`, taken as unit (a checkpoint's, or one
/// built unit).
pub fn from_wxyz(q: [f64; 4]) -> Quat {
    UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// The components `[w, x, y, z]`.
pub fn wxyz(q: Quat) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// Rotates body-frame `v` to the space frame: v + w t + u x t with t = 2 u x v (u the
/// quaternion's vector part, w its scalar part).
pub fn rotate(q: Quat, v: Vec3) -> Vec3 {
    rotate_by([q.w, q.i, q.j, q.k], v)
}

/// Rotates space-frame `v` to the body frame (by the conjugate).
pub fn rotate_back(q: Quat, v: Vec3) -> Vec3 {
    rotate_by([q.w, -q.i, -q.j, -q.k], v)
}

fn rotate_by(q: [f64; 4], v: Vec3) -> Vec3 {
    let u = [q[1], q[2], q[3]];
    let t = vec3::scale(vec3::cross(u, v), 2.0);
    vec3::add(vec3::add(v, vec3::scale(t, q[0])), vec3::cross(u, t))
}

/// `q` divided by its norm, component by component (after the products of a step).
pub fn renormalize(q: Quat) -> Quat {
    let n = (q.w * q.w + q.i * q.i + q.j * q.j + q.k * q.k).sqrt();
    from_wxyz([q.w / n, q.i / n, q.j / n, q.k / n])
}

/// The quaternion of a proper rotation matrix (columns = body axes in space), normalised.
pub fn of_matrix(m: Matrix3<f64>) -> Quat {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    UnitQuaternion::new_normalize(q.into_inner())
}
