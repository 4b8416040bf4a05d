//! The velocity-Verlet kicks of the native DEM's spheres: v += h (F/m + g), the kick with
//! the fluid's drag implicit (backward Euler in the drag, stable for any K h / m), and the
//! rotation kick w += h T / I.

use crate::vec3::Vec3;

/// v += h (F/m + g).
pub fn kick(
    velocity: &mut [Vec3],
    force: &[Vec3],
    inv_mass: &[f64],
    h: f64,
    g: Vec3,
    gravity: bool,
) {
    if gravity {
        for ((v, f), im) in velocity.iter_mut().zip(force).zip(inv_mass) {
            for k in 0..3 {
                v[k] += h * (f[k] * im + g[k]);
            }
        }
    } else {
        for ((v, f), im) in velocity.iter_mut().zip(force).zip(inv_mass) {
            for k in 0..3 {
                v[k] += h * f[k] * im;
            }
        }
    }
}

/// The kick with the implicit drag: v' = (v + h (F/m + g + K u_f / m)) / (1 + h K / m),
/// i.e. the drag K (u_f - v') evaluated at the new velocity (backward Euler in the drag),
/// stable for any K h / m.
pub fn kick_implicit(
    velocity: &mut [Vec3],
    force: &[Vec3],
    inv_mass: &[f64],
    h: f64,
    g: Vec3,
    k: &[f64],
    uf: &[Vec3],
) {
    for i in 0..velocity.len() {
        let a = h * k[i] * inv_mass[i];
        let denom = 1.0 / (1.0 + a);
        for c in 0..3 {
            velocity[i][c] =
                (velocity[i][c] + h * (force[i][c] * inv_mass[i] + g[c]) + a * uf[i][c]) * denom;
        }
    }
}

/// w += h T / I (spheres).
pub fn rotation_kick(w: &mut [Vec3], torque: &[Vec3], inv_inertia: &[f64], h: f64) {
    for ((w, t), ii) in w.iter_mut().zip(torque).zip(inv_inertia) {
        for k in 0..3 {
            w[k] += h * t[k] * ii;
        }
    }
}
