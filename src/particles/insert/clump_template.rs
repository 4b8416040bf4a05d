//! The mass properties of a clump template (`[[clumps]]`): mass, centre of mass and
//! principal moments of inertia with the principal frame, and the members in that frame.
//!
//! With no overlapping members, the exact sum of the members' spheres (mass, centre of
//! mass, inertia with the parallel-axis theorem); with overlapping members, a midpoint-rule
//! integral of the union over a grid of [`GRID_CELLS`] cells along the longest side of its
//! bounding box (the lens volumes are counted once; relative error of order one cell over a
//! diameter). The inertia tensor is diagonalised to the principal frame the body is
//! integrated in, its axes ordered and signed nearest the template's own (a template
//! written in its principal frame keeps it).
//!
//! nalgebra holds the inertia tensor (`Matrix3`) and gives its eigen decomposition
//! (`SymmetricEigen`) and the principal frame's quaternion, in place of a hand-written
//! Jacobi iteration.

use crate::particles::quaternion::{of_matrix, rotate_back, Quat};
use crate::scene::clump::{ClumpSpec, TOUCH_TOLERANCE};
use crate::vec3::{self, Vec3};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use std::f64::consts::PI;

/// Grid cells along the longest side of a clump's bounding box for the union integral of
/// overlapping members (about 50 cells per diameter for a triplet).
pub const GRID_CELLS: usize = 150;

/// Mass properties of a clump template.
#[derive(Debug, Clone, PartialEq)]
pub struct Template {
    pub name: String,
    pub material: u16,
    /// kg.
    pub mass: f64,
    /// Principal moments of inertia about the centre of mass, kg m^2.
    pub inertia: Vec3,
    /// Member centres in the principal frame (origin at the centre of mass), m.
    pub offsets: Vec<Vec3>,
    pub radii: Vec<f64>,
    /// Orientation of the principal frame in the template's frame.
    pub principal: Quat,
    /// Centre of mass in the template's frame, m.
    pub centre: Vec3,
    /// `exact sphere sum` or `grid integral of the union`.
    pub method: &'static str,
    /// Radius of the sphere about the centre of mass enclosing every member, m.
    pub bounding_radius: f64,
}

/// The principal moments and axes (columns, right-handed) of a symmetric tensor, each
/// axis the eigenvector nearest a template axis: the assignment of eigenvectors to axes
/// that maximises the sum of |axis component|, each signed positive along its axis.
fn principal_axes(tensor: Matrix3<f64>) -> (Vec3, Matrix3<f64>) {
    let eigen = SymmetricEigen::new(tensor);
    let v = eigen.eigenvectors;
    const PERMUTATIONS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let alignment = |p: &[usize; 3]| (0..3).map(|k| v[(k, p[k])].abs()).sum::<f64>();
    let best = PERMUTATIONS.iter().fold(PERMUTATIONS[0], |best, p| {
        if alignment(p) > alignment(&best) {
            *p
        } else {
            best
        }
    });
    let mut axes = Matrix3::zeros();
    for k in 0..3 {
        let column = v.column(best[k]);
        let sign = if column[k] < 0.0 { -1.0 } else { 1.0 };
        axes.set_column(k, &(column * sign));
    }
    // A right-handed principal frame.
    if axes.determinant() < 0.0 {
        axes.set_column(2, &(-axes.column(2)));
    }
    let values = std::array::from_fn(|k| eigen.eigenvalues[best[k]]);
    (values, axes)
}

/// Whether any two members overlap (beyond touching).
fn any_overlap(offsets: &[Vec3], radii: &[f64]) -> bool {
    (0..offsets.len()).any(|i| {
        (i + 1..offsets.len()).any(|j| {
            vec3::norm(vec3::sub(offsets[i], offsets[j]))
                < (radii[i] + radii[j]) * (1.0 - TOUCH_TOLERANCE)
        })
    })
}

/// Mass, centre of mass and inertia tensor (about the centre) of a template.
fn mass_moments(offsets: &[Vec3], radii: &[f64], density: f64) -> (f64, Vec3, Matrix3<f64>, bool) {
    let mut tensor = Matrix3::zeros();
    if !any_overlap(offsets, radii) {
        let masses: Vec<f64> = radii
            .iter()
            .map(|r| density * 4.0 / 3.0 * PI * r * r * r)
            .collect();
        let mass: f64 = masses.iter().sum();
        let mut c = [0.0; 3];
        for (o, m) in offsets.iter().zip(&masses) {
            vec3::add_assign(&mut c, vec3::scale(*o, m / mass));
        }
        for ((o, m), r) in offsets.iter().zip(&masses).zip(radii) {
            // Parallel axes: 2/5 m r^2 1 + m (|d|^2 1 - d d^T).
            let d = Vector3::from(vec3::sub(*o, c));
            let own = Matrix3::from_diagonal_element(0.4 * m * r * r + m * d.dot(&d));
            tensor += own - (d * *m) * d.transpose();
        }
        return (mass, c, tensor, true);
    }
    // Midpoint rule over the bounding box of the union.
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (o, r) in offsets.iter().zip(radii) {
        for a in 0..3 {
            lo[a] = lo[a].min(o[a] - r);
            hi[a] = hi[a].max(o[a] + r);
        }
    }
    let longest = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    let h = longest / GRID_CELLS as f64;
    let n: [usize; 3] = std::array::from_fn(|a| ((hi[a] - lo[a]) / h).ceil() as usize);
    let (mut count, mut first, mut second) = (0.0, Vector3::zeros(), Matrix3::zeros());
    for i in 0..n[0] {
        let x = lo[0] + (i as f64 + 0.5) * h;
        for j in 0..n[1] {
            let y = lo[1] + (j as f64 + 0.5) * h;
            for k in 0..n[2] {
                let p = [x, y, lo[2] + (k as f64 + 0.5) * h];
                let inside = offsets.iter().zip(radii).any(|(o, r)| {
                    let d = vec3::sub(p, *o);
                    vec3::dot(d, d) <= r * r
                });
                if inside {
                    let p = Vector3::from(p);
                    count += 1.0;
                    first += p;
                    second += p * p.transpose();
                }
            }
        }
    }
    let dm = density * h * h * h;
    let mass = count * dm;
    let c = first * (1.0 / count);
    // Second moments about the centre, then I = tr(S) 1 - S, plus each cell's own inertia
    // h^2/6 dm about its centre (a cube), summed.
    let s = (second - (c * count) * c.transpose()) * dm;
    tensor = Matrix3::from_diagonal_element(s.trace()) - s;
    tensor += Matrix3::from_diagonal_element(count * dm * h * h / 6.0);
    (mass, c.into(), tensor, false)
}

/// The mass properties of a clump template of `density`.
pub fn template(spec: &ClumpSpec, material: u16, density: f64) -> Template {
    let offsets: Vec<Vec3> = spec.members.iter().map(|m| m.offset).collect();
    let radii: Vec<f64> = spec.members.iter().map(|m| 0.5 * m.diameter).collect();
    let (mass, centre, tensor, exact) = mass_moments(&offsets, &radii, density);
    let (values, axes) = principal_axes(tensor);
    let principal = of_matrix(axes);
    let body: Vec<Vec3> = offsets
        .iter()
        .map(|o| rotate_back(principal, vec3::sub(*o, centre)))
        .collect();
    // A single sphere (or a line of spheres) has equal or zero moments: keep them positive.
    let floor = 1e-12 * values.iter().cloned().fold(0.0, f64::max);
    let inertia = values.map(|v| v.max(floor));
    let bounding_radius = body
        .iter()
        .zip(&radii)
        .map(|(d, r)| vec3::norm(*d) + r)
        .fold(0.0, f64::max);
    Template {
        name: spec.name.clone(),
        material,
        mass,
        inertia,
        offsets: body,
        radii,
        principal,
        centre,
        method: if exact {
            "exact sphere sum (members do not overlap)"
        } else {
            "grid integral of the union (members overlap)"
        },
        bounding_radius,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(members: &[(Vec3, f64)]) -> ClumpSpec {
        ClumpSpec::of_members(members)
    }

    #[test]
    fn single_sphere_has_sphere_inertia() {
        let t = template(&spec(&[([1.0, 2.0, 3.0], 0.2)]), 0, 1000.0);
        let m = 1000.0 * 4.0 / 3.0 * PI * 0.001;
        assert!((t.mass - m).abs() < 1e-12 * m);
        for a in 0..3 {
            assert!((t.inertia[a] - 0.4 * m * 0.01).abs() < 1e-12 * m * 0.01);
        }
        assert!(vec3::norm(t.offsets[0]) < 1e-12);
    }

    /// Two touching equal spheres along x: I_axial = 2 (2/5 m r^2), I_perp = 2 (2/5 m r^2 +
    /// m r^2) (parallel axis), exact.
    #[test]
    fn dimer_parallel_axis() {
        let r = 0.1;
        let t = template(
            &spec(&[([0.0, 0.0, 0.0], 2.0 * r), ([2.0 * r, 0.0, 0.0], 2.0 * r)]),
            0,
            1000.0,
        );
        let m = 1000.0 * 4.0 / 3.0 * PI * r * r * r;
        let mut i = t.inertia;
        i.sort_by(f64::total_cmp);
        let axial = 0.8 * m * r * r;
        let perp = 2.0 * (0.4 * m * r * r + m * r * r);
        assert!((i[0] - axial).abs() < 1e-10 * axial, "{i:?}");
        assert!((i[1] - perp).abs() < 1e-10 * perp && (i[2] - perp).abs() < 1e-10 * perp);
        assert!(t.method.starts_with("exact"));
    }

    /// Overlapping dimer by the grid against the exact union (two spherical caps removed):
    /// volume V = 2 (4/3 pi r^3) - lens; lens of two radius-r spheres at distance d is
    /// pi (4r + d)(2r - d)^2 / 12. The midpoint rule at 150 cells over 3r is within 0.5 %.
    #[test]
    fn overlapping_dimer_grid_volume() {
        let (r, d) = (0.1, 0.1);
        let t = template(
            &spec(&[([0.0, 0.0, 0.0], 2.0 * r), ([d, 0.0, 0.0], 2.0 * r)]),
            0,
            1.0,
        );
        let lens = PI * (4.0 * r + d) * (2.0 * r - d).powi(2) / 12.0;
        let v = 2.0 * 4.0 / 3.0 * PI * r.powi(3) - lens;
        assert!((t.mass - v).abs() < 5e-3 * v, "{} vs {v}", t.mass);
        assert!(t.method.starts_with("grid"));
    }
}
