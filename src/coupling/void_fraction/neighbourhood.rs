//! The void fraction a particle's drag sees, from its own neighbourhood instead of the fluid's
//! cells (`coupling.drag_void_fraction = "neighbourhood"`): a tent (cloud-in-cell) kernel of
//! half-width h centred on the particle,
//!
//!   eps_i = 1 - sum_j V_j W(x_j - x_i) / N(x_i),  W(r) = prod_k max(0, 1 - |r_k| / h) / h,
//!
//! over every particle j within h along each axis (the particle itself included), N(x_i) the
//! kernel's integral over the domain (1 in the bulk; its share inside the box next to a wall,
//! so that a wall is not counted as fluid), periodic axes by the nearest image.
//!
//! Why: a drag law gives the force in a homogeneous suspension of the local packing. The
//! packing averaged over a fluid cell is piecewise constant: a particle feels a jump in drag
//! as it crosses a face, and where a denser cell lies below a looser one the particles of
//! both are pushed towards the face between them. In a liquid-fluidized bed on cells of 2-3
//! diameters that traps packed layers two diameters thick on every other face, which the
//! cell average sees at a loose packing and so does not blow apart (docs/models.md, "Liquid-
//! fluidized bed expansion"). The kernel moves with the particle: no place is preferred and
//! a packed layer is seen as packed. Including the particle itself is what an unbiased
//! estimate needs: with hard spheres, the hole its neighbours leave around it (the pair
//! correlation's sum rule, n int (g - 1) dV = S(0) - 1) takes back all but the small
//! fraction S(0) of its own weight (Hansen & McDonald, "Theory of Simple Liquids", 2013, ch. 3).
//! This is the particle-centred averaging of the porous-cube model of Link, Cuypers, Deen &
//! Kuipers (Chem. Eng. Sci. 60, 2005, 3425-3442), with a tent kernel so that eps_i varies
//! continuously with the positions. The cost is a cell list of side h: about
//! 27 phi (h / d)^3 / (pi / 6) candidates per particle.

use crate::grid::Grid;
use crate::vec3::Vec3;

/// The kernel's integral over [lo, hi] along one axis for a centre x, in units of h:
/// int max(0, 1 - |y - x| / h) dy / h, 1 when the whole tent is inside.
fn tent_share(x: f64, lo: f64, hi: f64, h: f64) -> f64 {
    // Integral of the unit tent from -1 to t (t in [-1, 1]).
    let cumulative = |t: f64| {
        let t = t.clamp(-1.0, 1.0);
        if t <= 0.0 {
            0.5 * (1.0 + t) * (1.0 + t)
        } else {
            1.0 - 0.5 * (1.0 - t) * (1.0 - t)
        }
    };
    cumulative((hi - x) / h) - cumulative((lo - x) / h)
}

/// The neighbourhood void fraction of every particle (see the module doc), written into
/// `out`; `volume` is each particle's volume (m^3), `h` the half-width (m), the box and its
/// periodic axes those of `grid` (each periodic length must be at least 2 h: checked by the
/// plan). Values below `min_void_fraction` are raised to it.
pub fn neighbourhood_void_fraction_into(
    grid: &Grid,
    position: &[Vec3],
    volume: &[f64],
    h: f64,
    min_void_fraction: f64,
    out: &mut Vec<f64>,
) {
    let n = position.len();
    out.clear();
    out.resize(n, 1.0);
    if n == 0 {
        return;
    }
    let length = [
        grid.max[0] - grid.min[0],
        grid.max[1] - grid.min[1],
        grid.max[2] - grid.min[2],
    ];
    // A cell list of side >= h (a whole number of bins along periodic axes, so that the
    // nearest image is in a neighbouring bin).
    let bins: [i64; 3] = std::array::from_fn(|k| ((length[k] / h).floor() as i64).max(1));
    let bin_of = |x: &Vec3| -> [i64; 3] {
        std::array::from_fn(|k| {
            let b = ((x[k] - grid.min[k]) / length[k] * bins[k] as f64).floor() as i64;
            b.clamp(0, bins[k] - 1)
        })
    };
    // The particles sorted by bin (z, then y, then x), their rows copied in that order so
    // that a bin's particles lie together; a bin's range is found by binary search (no
    // table of every bin: a tall, empty domain costs nothing).
    let key_of = |b: [i64; 3]| (b[2] * bins[1] + b[1]) * bins[0] + b[0];
    let mut order: Vec<(i64, usize)> = position
        .iter()
        .enumerate()
        .map(|(j, x)| (key_of(bin_of(x)), j))
        .collect();
    order.sort_unstable();
    let keys: Vec<i64> = order.iter().map(|(k, _)| *k).collect();
    let sorted: Vec<(Vec3, f64)> = order
        .iter()
        .map(|(_, j)| (position[*j], volume[*j]))
        .collect();
    let half = length.map(|l| 0.5 * l);
    let h3 = h * h * h;
    // The particles of one bin lie together in `sorted` and share their neighbour bins:
    // the ranges of those bins are found once per bin, not once per particle (the binary
    // searches were most of the cost). Each particle sums its neighbours in the same order
    // as before (bins by dz, dy, dx, then sorted order), so the result is the same.
    let mut seen: Vec<i64> = Vec::with_capacity(27);
    let mut ranges: Vec<(usize, usize)> = Vec::with_capacity(27);
    let mut first = 0;
    while first < n {
        let key = keys[first];
        let last = first + keys[first..].partition_point(|k| *k == key);
        let b = bin_of(&position[order[first].1]);
        seen.clear();
        ranges.clear();
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let mut bin = [b[0] + dx, b[1] + dy, b[2] + dz];
                    let mut inside = true;
                    for k in 0..3 {
                        if grid.periodic[k] {
                            bin[k] = bin[k].rem_euclid(bins[k]);
                        } else if bin[k] < 0 || bin[k] >= bins[k] {
                            inside = false;
                        }
                    }
                    let key = key_of(bin);
                    // Few bins along a periodic axis: the same bin comes back; count it once.
                    if !inside || seen.contains(&key) {
                        continue;
                    }
                    seen.push(key);
                    let from = keys.partition_point(|k| *k < key);
                    let to = from + keys[from..].partition_point(|k| *k == key);
                    if to > from {
                        ranges.push((from, to));
                    }
                }
            }
        }
        for &(_, i) in &order[first..last] {
            let xi = position[i];
            let mut solid = 0.0;
            for &(from, to) in &ranges {
                for (xj, vj) in &sorted[from..to] {
                    // Without branches on the weights (a weight clamped to 0 adds +0): the
                    // same sum as stopping at the first axis out of reach, faster.
                    let mut w = 1.0;
                    for k in 0..3 {
                        let mut r = xj[k] - xi[k];
                        if grid.periodic[k] {
                            if r > half[k] {
                                r -= length[k];
                            } else if r < -half[k] {
                                r += length[k];
                            }
                        }
                        w *= (1.0 - r.abs() / h).max(0.0);
                    }
                    solid += vj * w;
                }
            }
            let mut share = 1.0;
            for k in 0..3 {
                if !grid.periodic[k] {
                    share *= tent_share(xi[k], grid.min[k], grid.max[k], h);
                }
            }
            out[i] = (1.0 - solid / (h3 * share)).clamp(min_void_fraction, 1.0);
        }
        first = last;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn lattice(n: usize, a: f64, d: f64, periodic: [bool; 3]) -> (Grid, Vec<Vec3>, Vec<f64>) {
        let l = n as f64 * a;
        let grid = Grid::new([0.0; 3], [l; 3], [1, 1, 1], periodic);
        let mut x = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    x.push([
                        (i as f64 + 0.5) * a,
                        (j as f64 + 0.5) * a,
                        (k as f64 + 0.5) * a,
                    ]);
                }
            }
        }
        let v = vec![PI / 6.0 * d * d * d; x.len()];
        (grid, x, v)
    }

    #[test]
    fn a_lattice_sees_its_own_packing_in_the_bulk_and_at_the_walls() {
        // Simple cubic lattice of spacing a: solid fraction (pi/6) (d/a)^3. A tent of
        // half-width a whole number of spacings sums the lattice exactly (its weights
        // along an axis add up to h / a), in the periodic bulk and, with the share inside
        // the box, next to the walls.
        let (a, d) = (1.0, 0.9);
        let phi = PI / 6.0 * d * d * d / (a * a * a);
        for periodic in [[true; 3], [false; 3], [true, true, false]] {
            let (grid, x, v) = lattice(8, a, d, periodic);
            let mut eps = Vec::new();
            for h in [2.0, 3.0] {
                neighbourhood_void_fraction_into(&grid, &x, &v, h, 0.0, &mut eps);
                for (i, e) in eps.iter().enumerate() {
                    let interior = x[i].iter().all(|c| *c > h && *c < 8.0 - h);
                    if periodic == [true; 3] || interior {
                        assert!((e - (1.0 - phi)).abs() < 1e-12, "{periodic:?} {h} {i} {e}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_packed_layer_is_seen_packed_wherever_it_lies() {
        // A layer two spacings thick in a periodic box: the particles in it see the same
        // packing at every height (no cell faces), denser than the box's mean.
        let d = 0.95;
        let mut eps = Vec::new();
        let mut seen = Vec::new();
        for z0 in [3.0, 3.3, 3.5, 3.77] {
            let grid = Grid::new([0.0; 3], [6.0, 6.0, 12.0], [1, 1, 1], [true; 3]);
            let mut x = Vec::new();
            for k in 0..2 {
                for j in 0..6 {
                    for i in 0..6 {
                        x.push([i as f64 + 0.5, j as f64 + 0.5, z0 + k as f64]);
                    }
                }
            }
            let v = vec![PI / 6.0 * d * d * d; x.len()];
            neighbourhood_void_fraction_into(&grid, &x, &v, 1.5, 0.0, &mut eps);
            seen.push(eps[0]);
        }
        for e in &seen {
            assert!((e - seen[0]).abs() < 1e-12, "{seen:?}");
        }
        // Tent of half-width 1.5 spacings: the neighbours at 0 and +-1 spacing weigh 1 and
        // 1/3, so 5/3 per in-plane axis, and along z the layer's two rows 1 + 1/3:
        // eps = 1 - V (5/3)^2 (4/3) / 1.5^3 = 0.507 (the box's mean: 0.925).
        let v = PI / 6.0 * d * d * d;
        let expected = 1.0 - v * (5.0f64 / 3.0).powi(2) * (4.0 / 3.0) / 3.375;
        assert!((seen[0] - expected).abs() < 1e-12, "{} {expected}", seen[0]);
    }

    #[test]
    fn the_share_inside_the_box_is_the_tent_integral() {
        assert!((tent_share(5.0, 0.0, 10.0, 1.0) - 1.0).abs() < 1e-15);
        assert!((tent_share(0.0, 0.0, 10.0, 1.0) - 0.5).abs() < 1e-15);
        // Centre 0.5 h inside the wall: 1 - (0.5)^2 / 2 = 0.875.
        assert!((tent_share(0.5, 0.0, 10.0, 1.0) - 0.875).abs() < 1e-15);
    }
}
