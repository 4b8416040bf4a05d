//! The velocity-Verlet kicks of the native DEM's spheres: v += h (F/m + g), the kick with
//! the fluid's drag implicit (backward Euler in the drag, stable for any K h / m), and the
//! rotation kick w += h T / I; the first kick fused with the drift and the second with the
//! speed check (one pass over the rows instead of two: at 2e5 particles the rows do not fit
//! the cache and each pass streams them from memory), on the DEM's threads when it has
//! more than one (rayon: element-wise, so the same bits for any thread count).

use crate::vec3::Vec3;
use rayon::prelude::*;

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

/// Rows per parallel piece of the element-wise passes below: at least [`MIN_PIECE`] (a
/// piece must cost far more than handing it to a thread), else four pieces per thread.
fn piece(rows: usize, pool: &rayon::ThreadPool) -> usize {
    rows.div_ceil(4 * pool.current_num_threads()).max(MIN_PIECE)
}

/// The fewest rows worth a parallel piece.
const MIN_PIECE: usize = 2048;

/// The fewest rows for which the element-wise passes go to the threads at all: each pass
/// costs a few nanoseconds a row, and waking the pool costs about what 10^4 rows do; at
/// 9,240 rows (cases/fluidized_bed.toml) two threads made the kicks and the rotation kicks
/// slower than one (integrate 16.3 -> 18.2 s, rotation 5.5 -> 13.6 s), at 2e5 faster.
const MIN_PARALLEL_ROWS: usize = 65_536;

/// The first half kick and the drift in one pass: v += h (F/m + g), then x += dt v (the
/// same operations as [`kick`] followed by the drift, so the same bits), on `pool`'s
/// threads when given (element-wise: the same bits for any thread count).
#[allow(clippy::too_many_arguments)]
pub fn kick_drift(
    velocity: &mut [Vec3],
    position: &mut [Vec3],
    force: &[Vec3],
    inv_mass: &[f64],
    h: f64,
    g: Vec3,
    dt: f64,
    pool: Option<&rayon::ThreadPool>,
) {
    let one = |v: &mut [Vec3], x: &mut [Vec3], f: &[Vec3], im: &[f64]| {
        for (((v, x), f), im) in v.iter_mut().zip(x.iter_mut()).zip(f).zip(im) {
            for k in 0..3 {
                v[k] += h * (f[k] * im + g[k]);
                x[k] += dt * v[k];
            }
        }
    };
    match pool {
        Some(p) if velocity.len() >= MIN_PARALLEL_ROWS => p.install(|| {
            let c = piece(velocity.len(), p);
            velocity
                .par_chunks_mut(c)
                .zip(position.par_chunks_mut(c))
                .zip(force.par_chunks(c))
                .zip(inv_mass.par_chunks(c))
                .for_each(|(((v, x), f), im)| one(v, x, f, im))
        }),
        _ => one(velocity, position, force, inv_mass),
    }
}

/// The second half kick ([`kick`], the same bits) and, in the same pass, whether any row
/// is now faster than `bound` or has a position that is not finite (then
/// [`crate::stability::bounds::first_too_fast`] names the first). On `pool`'s threads when
/// given.
#[allow(clippy::too_many_arguments)]
pub fn kick_checked(
    velocity: &mut [Vec3],
    position: &[Vec3],
    force: &[Vec3],
    inv_mass: &[f64],
    h: f64,
    g: Vec3,
    gravity: bool,
    bound: f64,
    pool: Option<&rayon::ThreadPool>,
) -> bool {
    let b2 = bound * bound;
    let one = |v: &mut [Vec3], x: &[Vec3], f: &[Vec3], im: &[f64]| -> bool {
        let mut bad = false;
        for (((v, x), f), im) in v.iter_mut().zip(x).zip(f).zip(im) {
            for k in 0..3 {
                v[k] += if gravity {
                    h * (f[k] * im + g[k])
                } else {
                    h * f[k] * im
                };
            }
            let v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            // As first_too_fast: a NaN speed is not within the bound either.
            let within = (v2 <= b2) & x[0].is_finite() & x[1].is_finite() & x[2].is_finite();
            bad |= !within;
        }
        bad
    };
    match pool {
        Some(p) if velocity.len() >= MIN_PARALLEL_ROWS => p.install(|| {
            let c = piece(velocity.len(), p);
            velocity
                .par_chunks_mut(c)
                .zip(position.par_chunks(c))
                .zip(force.par_chunks(c))
                .zip(inv_mass.par_chunks(c))
                .map(|(((v, x), f), im)| one(v, x, f, im))
                .reduce(|| false, |a, b| a | b)
        }),
        _ => one(velocity, position, force, inv_mass),
    }
}

/// [`rotation_kick`] on `pool`'s threads when given (element-wise: the same bits).
pub fn rotation_kick_on(
    w: &mut [Vec3],
    torque: &[Vec3],
    inv_inertia: &[f64],
    h: f64,
    pool: Option<&rayon::ThreadPool>,
) {
    match pool {
        Some(p) if w.len() >= MIN_PARALLEL_ROWS => p.install(|| {
            let c = piece(w.len(), p);
            w.par_chunks_mut(c)
                .zip(torque.par_chunks(c))
                .zip(inv_inertia.par_chunks(c))
                .for_each(|((w, t), ii)| rotation_kick(w, t, ii, h))
        }),
        _ => rotation_kick(w, torque, inv_inertia, h),
    }
}

/// `dst[i] += src[i]` over the rows both have (the fluid's explicit forces and torques onto
/// the contact sums), on `pool`'s threads when given: element-wise, the same bits.
pub fn add_rows_on(dst: &mut [Vec3], src: &[Vec3], pool: Option<&rayon::ThreadPool>) {
    let n = dst.len().min(src.len());
    let (dst, src) = (&mut dst[..n], &src[..n]);
    let add = |d: &mut [Vec3], s: &[Vec3]| {
        for (di, si) in d.iter_mut().zip(s) {
            crate::vec3::add_assign(di, *si);
        }
    };
    match pool {
        Some(p) if n >= MIN_PARALLEL_ROWS => p.install(|| {
            let c = piece(n, p);
            dst.par_chunks_mut(c)
                .zip(src.par_chunks(c))
                .for_each(|(d, s)| add(d, s))
        }),
        _ => add(dst, src),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threaded_passes_give_the_bits_of_one_thread() {
        let n = MIN_PARALLEL_ROWS + 4321;
        let row = |i: usize, s: f64| -> Vec3 {
            std::array::from_fn(|k| ((i * 7 + k * 13) % 101) as f64 * s - 0.3)
        };
        let force: Vec<Vec3> = (0..n).map(|i| row(i, 1e-3)).collect();
        let inv_mass: Vec<f64> = (0..n).map(|i| 1.0 + (i % 17) as f64).collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let (mut v1, mut x1) = (vec![[0.1, -0.2, 0.3]; n], vec![[0.0; 3]; n]);
        let (mut v2, mut x2) = (v1.clone(), x1.clone());
        let g = [0.0, 0.0, -9.81];
        kick_drift(&mut v1, &mut x1, &force, &inv_mass, 1e-5, g, 2e-5, None);
        kick_drift(
            &mut v2,
            &mut x2,
            &force,
            &inv_mass,
            1e-5,
            g,
            2e-5,
            Some(&pool),
        );
        assert!(v1 == v2 && x1 == x2);
        let (mut w1, mut w2) = (v1.clone(), v1);
        rotation_kick_on(&mut w1, &force, &inv_mass, 1e-5, None);
        rotation_kick_on(&mut w2, &force, &inv_mass, 1e-5, Some(&pool));
        assert!(w1 == w2);
    }
}
