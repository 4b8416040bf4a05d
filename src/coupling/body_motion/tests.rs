//! Tests of the body's motion: the virtual-mass step on a model fluid (stable at any
//! density ratio, the added-mass acceleration from rest, first-order convergence to the
//! exact motion; the explicit step diverges), the fluid's momentum inside a body, and the
//! estimate of the fluid a step moves along with it.

use super::*;
use crate::coupling::large_body::{penalization_coefficient, sphere_cell_volumes};
use std::f64::consts::PI;

/// A model fluid around a body of volume 1 and fluid density 1: its response to the step
/// that forced the body's cells to U^n is the reaction of an explicit mass `m_e` to the
/// body's last acceleration and a linear drag, F_h = -m_e (U^n - U^(n-1)) / dt - b U^n.
/// The body's exact motion from rest is then (m + m_e) dU/dt = G - b U. Returns the body's
/// velocity at each step's end (one component), with the virtual mass `c`.
fn model_run(m: f64, m_e: f64, c: f64, g: f64, b: f64, dt: f64, steps: usize) -> Vec<f64> {
    let (mut u_prev, mut u) = (0.0, 0.0);
    let mut a_prev = 0.0;
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        let f_h = -m_e * (u - u_prev) / dt - b * u;
        let f = virtual_mass_step(m, c, [0.0, 0.0, g], [0.0, 0.0, f_h], [0.0, 0.0, a_prev]);
        let next = u + dt * (g + f[2]) / m;
        a_prev = (next - u) / dt;
        u_prev = u;
        u = next;
        out.push(u);
    }
    out
}

/// The exact velocity of the model at time t.
fn model_exact(m: f64, m_e: f64, g: f64, b: f64, t: f64) -> f64 {
    g / b * (1.0 - (-t * b / (m + m_e)).exp())
}

#[test]
fn virtual_mass_step_is_stable_and_converges_at_any_density_ratio() {
    // Density ratios 0.3 to 10 (m = rho_s / rho), settling and rising (G = (m - 1) g), an
    // explicit mass of the added mass alone (0.5) or with a shell of cut cells (1.5), and a
    // virtual mass C = M_e or misjudged by a factor of 2 either way.
    let g = -9.81;
    for m in [0.3, 0.6, 1.2, 3.0, 10.0] {
        for m_e in [0.5, 1.5] {
            for c in [m_e, 0.5 * m_e, 2.0 * m_e] {
                let weight = (m - 1.0) * g;
                let b = 2.0;
                let tau = (m + m_e) / b;
                let mut errors = Vec::new();
                for n in [20, 40, 80] {
                    let dt = tau / n as f64;
                    let run = model_run(m, m_e, c, weight, b, dt, 4 * n);
                    let exact = model_exact(m, m_e, weight, b, 4.0 * tau);
                    let worst = run
                        .iter()
                        .enumerate()
                        .map(|(k, u)| {
                            (u - model_exact(m, m_e, weight, b, (k + 1) as f64 * dt)).abs()
                        })
                        .fold(0.0, f64::max);
                    assert!(
                        (run.last().unwrap() - exact).abs() < 0.05 * exact.abs(),
                        "m {m}, m_e {m_e}, C {c}, n {n}: {} vs {exact}",
                        run.last().unwrap()
                    );
                    errors.push(worst / (weight / b).abs());
                }
                // First order: halving the step halves the largest error (within 20 %).
                for w in errors.windows(2) {
                    let ratio = w[0] / w[1];
                    assert!(
                        ratio > 1.6 && ratio < 2.4,
                        "m {m}, m_e {m_e}, C {c}: errors {errors:?}"
                    );
                }
                assert!(errors[2] < 0.03, "m {m}, m_e {m_e}, C {c}: {errors:?}");
            }
        }
    }
}

#[test]
fn without_the_virtual_mass_a_light_body_diverges() {
    // The explicit step (C = 0) amplifies by -M_e / m: a body of density ratio 0.3 with the
    // added mass alone (M_e = 0.5) diverges; the same with C = M_e does not.
    let (m, m_e, b) = (0.3, 0.5, 2.0);
    let g = (m - 1.0) * -9.81;
    let dt = 0.01;
    let explicit = model_run(m, m_e, 0.0, g, b, dt, 200);
    assert!(
        explicit
            .iter()
            .any(|u| !u.is_finite() || u.abs() > 100.0 * g / b),
        "the explicit step should diverge: {:?}",
        &explicit[190..]
    );
    let stable = model_run(m, m_e, m_e, g, b, dt, 200);
    assert!((stable.last().unwrap() - g / b).abs() < 0.01 * g / b);
}

#[test]
fn a_body_released_in_fluid_at_rest_takes_the_added_mass_acceleration() {
    // From rest the fluid's response is still zero; with C = C_m rho V the first step gives
    // a = g (rho_s - rho) / (rho_s + C_m rho), heavy or light.
    let g = -9.81;
    for ratio in [0.3, 0.9, 1.2, 2.0, 10.0] {
        let (m, c) = (ratio, SPHERE_ADDED_MASS_COEFFICIENT);
        let known = [0.0, 0.0, (m - 1.0) * g];
        let f = virtual_mass_step(m, c, known, [0.0; 3], [0.0; 3]);
        let a = (known[2] + f[2]) / m;
        let expected = g * (ratio - 1.0) / (ratio + SPHERE_ADDED_MASS_COEFFICIENT);
        assert!(
            (a - expected).abs() < 1e-12 * expected.abs(),
            "ratio {ratio}: {a} vs {expected}"
        );
    }
}

fn grid(n: usize) -> Grid {
    Grid::new([0.0; 3], [0.1; 3], [n, n, n], [false; 3])
}

#[test]
fn inside_momentum_of_uniform_and_rigidly_turning_fluid() {
    // Uniform u: I = V u exactly (the cells' volumes sum to the sphere's). Rigid rotation
    // u = w x r about the centre: L = (2/5) V R^2 w, the sphere's moment of inertia over its
    // density, to the cells' resolution (cell centres stand for their volume).
    let (x, r) = ([0.05, 0.05, 0.05], 0.02);
    let volume = 4.0 / 3.0 * PI * r * r * r;
    let mut errors = Vec::new();
    for n in [10, 20, 40] {
        let g = grid(n);
        let mut cells = Vec::new();
        sphere_cell_volumes(&g, x, r, &mut cells);
        let uniform = vec![[0.1, -0.2, 0.3]; g.len()];
        let (lin, ang) = inside_momentum(&g, &cells, &uniform, x);
        for a in 0..3 {
            assert!((lin[a] - volume * uniform[0][a]).abs() < 1e-12 * volume);
            assert!(ang[a].abs() < 1e-12 * volume * r, "{ang:?}");
        }
        let w = [0.0, 0.0, 3.0];
        let turning: Vec<Vec3> = (0..g.len())
            .map(|c| vec3::cross(w, vec3::sub(g.centre(g.ijk(c)), x)))
            .collect();
        let (lin, ang) = inside_momentum(&g, &cells, &turning, x);
        assert!(vec3::norm(lin) < 1e-12 * volume * r * 3.0);
        let exact = 0.4 * volume * r * r * w[2];
        errors.push((ang[2] - exact).abs() / exact);
    }
    assert!(errors[2] < 0.01 && errors[2] < errors[0], "{errors:?}");
}

#[test]
fn forced_fluid_is_the_shell_for_penalization_and_shrinks_with_the_cells() {
    // Stiff penalization (dt / eta = 1000): the step moves every cell the body touches and
    // half of each neighbour across a forced face. Left out for penalization: the body's own
    // volume; what remains is a shell about a cell thick, so it shrinks as the cells do. A
    // fictitious-particle body's count includes its inside.
    let (x, r, rho, eta, dt) = ([0.05, 0.05, 0.05], 0.02, 1000.0, 1e-5, 1e-2);
    let volume = 4.0 / 3.0 * PI * r * r * r;
    let mut shells = Vec::new();
    for n in [10, 20, 40] {
        let g = grid(n);
        let mut cells = Vec::new();
        sphere_cell_volumes(&g, x, r, &mut cells);
        let k: Vec<f64> = cells
            .iter()
            .map(|(_, v)| penalization_coefficient(rho, eta, *v))
            .collect();
        let eps = vec![1.0; g.len()];
        let shell = forced_fluid(&g, &cells, &k, &eps, rho, dt, x, true);
        let all = forced_fluid(&g, &cells, &k, &eps, rho, dt, x, false);
        let h = 0.1 / n as f64;
        // The shell lies within a cell and a half outside the surface.
        let outer = 4.0 / 3.0 * PI * ((r + 1.5 * 3f64.sqrt() * h).powi(3) - r.powi(3));
        assert!(
            shell.mass > 0.0 && shell.mass < rho * outer,
            "n {n}: {shell:?}"
        );
        assert!((all.mass - shell.mass - rho * volume).abs() < 0.01 * rho * volume);
        assert!(shell.inertia > 2.0 / 3.0 * shell.mass * r * r * 0.9);
        shells.push(shell.mass / (rho * volume));
    }
    for w in shells.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 1.6 && ratio < 2.4, "shell / (rho V): {shells:?}");
    }
}

#[test]
fn the_inside_fluid_inertia_cancels() {
    // A penalized body's cells forced from rest to U in one step, nothing else moving: the
    // fluid received J = rho sum_c eps V_cell (U - 0) in the body's cells and the inside
    // momentum changed by sum_c V_c U: F_h is minus the shell's part only, and zero when the
    // cells lie wholly inside.
    let (rho, dt, u) = (1000.0, 1e-3, [0.0, 0.0, -0.01]);
    let g = grid(10);
    let v_cell = g.cell_volume();
    let cells: Vec<(CellIndex, f64)> = [0usize, 1, 2]
        .map(|c| (CellIndex(c as u32), v_cell))
        .to_vec();
    let mut after = vec![[0.0; 3]; g.len()];
    for (c, _) in &cells {
        after[c.0 as usize] = u;
    }
    let before = vec![[0.0; 3]; g.len()];
    let x = g.centre([1, 0, 0]);
    let drag = vec3::scale(u, -rho * 3.0 * v_cell / dt);
    let inside = (
        inside_momentum(&g, &cells, &before, x),
        inside_momentum(&g, &cells, &after, x),
    );
    let (f, t) = hydrodynamic_load(drag, [0.0; 3], Some(inside), rho, dt);
    assert!(vec3::norm(f) < 1e-12 * vec3::norm(drag), "{f:?}");
    assert!(vec3::norm(t) < 1e-12 * vec3::norm(drag) * 0.01, "{t:?}");
    // Without the inside term (a porous body) the body carries the fluid's whole inertia.
    let (f, _) = hydrodynamic_load(drag, [0.0; 3], None, rho, dt);
    assert_eq!(f, drag);
}

#[test]
fn viscous_layer_mass_is_basset_and_the_lagged_stokes_drag() {
    // Against the sphere's fluid mass rho V: 12 sqrt(pi) r^2 delta / (4/3 pi r^3) = 9 delta
    // / (sqrt(pi) r) = 5.08 s, and 6 pi mu r dt / (rho 4/3 pi r^3) = 4.5 s^2, s = delta / r,
    // delta = sqrt(nu dt).
    let (rho, mu, r): (f64, f64, f64) = (1000.0, 5.0, 0.005);
    let fluid_mass = rho * 4.0 / 3.0 * PI * r.powi(3);
    for dt in [1e-4, 1e-3, 4e-3] {
        let s = (mu / rho * dt).sqrt() / r;
        let expected = fluid_mass * (9.0 / PI.sqrt() * s + 4.5 * s * s);
        let got = viscous_layer_mass(rho, mu, r, dt);
        assert!(
            (got - expected).abs() < 1e-12 * expected,
            "{got} vs {expected}"
        );
    }
    // A step a quarter as long drags about half the layer along.
    let ratio = viscous_layer_mass(rho, 1e-3, r, 1e-3) / viscous_layer_mass(rho, 1e-3, r, 4e-3);
    assert!((ratio - 0.5).abs() < 0.01, "{ratio}");
}
