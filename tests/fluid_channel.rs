//! Validation of the native fluid in a plane channel: laminar Poiseuille flow, Darcy-Brinkman
//! flow through a uniform porous medium (model A and B), stiff implicit drag, and a pulsed
//! inlet.

use fluidize::fluid::boundary::{Boundary, TimeFunction};
use fluidize::fluid::native::NativeFluid;
use fluidize::fluid::spec::{FluidSpec, Formulation};
use fluidize::fluid::{EmptyExchange, FluidSide};
use fluidize::grid::Grid;

const H: f64 = 1.0; // channel height, m

/// A channel periodic in x and z (one cell along z), no-slip walls at y = 0 and y = H,
/// driven by gravity along x (G = rho g_x, Pa/m).
fn channel(ny: usize, rho: f64, mu: f64, g: f64, formulation: Formulation) -> NativeFluid {
    let grid = Grid::new([0.0; 3], [0.5, H, 0.1], [4, ny, 1], [true, false, true]);
    let mut cfg = FluidSpec::new(grid, rho, mu);
    cfg.gravity = [g, 0.0, 0.0];
    cfg.formulation = formulation;
    cfg.pressure_tolerance = 1e-12;
    NativeFluid::new(cfg).unwrap()
}

fn profile(fluid: &NativeFluid) -> Vec<(f64, f64)> {
    let g = fluid.grid();
    (0..g.cells[1])
        .map(|j| {
            let c = g.index(1, j, 0);
            (g.centre([1, j, 0])[1], fluid.velocity()[c][0])
        })
        .collect()
}

/// max over cells |u - u_exact| / max |u_exact|.
fn max_relative_error(fluid: &NativeFluid, exact: impl Fn(f64) -> f64) -> f64 {
    let p = profile(fluid);
    let u_max = p.iter().map(|(y, _)| exact(*y).abs()).fold(0.0, f64::max);
    p.iter()
        .map(|(y, u)| (u - exact(*y)).abs())
        .fold(0.0, f64::max)
        / u_max
}

#[test]
fn plane_poiseuille_profile_within_one_percent() {
    let (rho, mu, gx) = (1.0, 1.0, 8.0);
    let ny = 20;
    let mut fluid = channel(ny, rho, mu, gx, Formulation::A);
    let empty = EmptyExchange::new(fluid.grid().len());
    // Diffusion time H^2 / nu = 1 s; the slowest mode decays like exp(-pi^2 t): t = 3 s
    // leaves 1e-13 of it. dt = 0.02 s is 16 times the explicit viscous limit (implicit).
    let dt = 0.02;
    assert!(dt > fluid.limits().viscous);
    // The physical transient is gone after 3 s; the predictor's two Gauss-Seidel sweeps at
    // a viscous number nu dt / dy^2 = 8 damp the slowest mode more slowly than that, so run
    // 10 s to reach the steady state to 1e-10.
    for _ in 0..500 {
        let report = fluid.advance(dt, &empty.view()).unwrap();
        assert!(report.continuity_error < 1e-11, "{report:?}");
    }
    let g = rho * gx;
    let exact = |y: f64| g / (2.0 * mu) * y * (H - y);
    let err = max_relative_error(&fluid, exact);
    // Tolerance: the central scheme with the wall half a cell away has the discrete solution
    // u_exact + G dy^2 / (8 mu) exactly (the parabola satisfies the interior equations; the
    // wall cells need the shift), i.e. a relative error of (dy / H)^2 = 0.25 % for 20 cells,
    // second order. 1 % leaves room and the check below pins the scheme's own error:
    // (dy^2 / 4) / max over cell centres of y (H - y) (the centre line falls between cells).
    assert!(err < 0.01, "max relative error {err}");
    let dy = H / ny as f64;
    let y_c = 0.5 * H - 0.5 * dy;
    let expected = 0.25 * dy * dy / (y_c * (H - y_c));
    assert!(
        (err - expected).abs() < 1e-8,
        "error {err}, expected {expected}"
    );
    // Fully developed: no cross-flow.
    let cross = fluid
        .velocity()
        .iter()
        .fold(0.0f64, |m, v| m.max(v[1].abs()).max(v[2].abs()));
    // Zero up to what the pressure tolerance (1e-12 per step) lets through.
    assert!(cross < 1e-10, "cross-flow {cross}");
}

/// u(y) of mu_e u'' - k_e u + g_e = 0 with u = 0 at y = 0 and H.
fn brinkman(mu_e: f64, k_e: f64, g_e: f64) -> impl Fn(f64) -> f64 {
    let a = (k_e / mu_e).sqrt();
    move |y: f64| g_e / k_e * (1.0 - (a * (y - 0.5 * H)).cosh() / (0.5 * a * H).cosh())
}

fn porous_run(
    formulation: Formulation,
    eps: f64,
    ksl: f64,
    ny: usize,
    dt: f64,
    steps: usize,
) -> NativeFluid {
    let (rho, mu, gx) = (1.0, 1.0, 10.0);
    let mut fluid = channel(ny, rho, mu, gx, formulation);
    let mut ex = EmptyExchange::new(fluid.grid().len());
    ex.void_fraction.iter_mut().for_each(|e| *e = eps);
    ex.ksl.iter_mut().for_each(|k| *k = ksl);
    for _ in 0..steps {
        let report = fluid.advance(dt, &ex.view()).unwrap();
        assert!(report.continuity_error < 1e-11, "{report:?}");
    }
    fluid
}

#[test]
fn darcy_brinkman_model_a_and_b() {
    // Uniform eps = 0.5 and K_sl = 200 kg/(m^3 s), U_s = 0, G = rho g = 10 Pa/m.
    // Model A: eps mu u'' - K u + eps G = 0.  Model B: mu u'' - (K / eps) u + G = 0.
    // Both give the Darcy velocity eps G / K = 0.025 m/s in the bulk (to 1e-4: a H / 2 = 10),
    // with boundary layers of thickness 1 / a = sqrt(mu_e / K_e) = 0.05, 4 cells of 80.
    let (eps, k, g, mu) = (0.5, 200.0, 10.0, 1.0);
    for (formulation, exact) in [
        (Formulation::A, brinkman(eps * mu, k, eps * g)),
        (Formulation::B, brinkman(mu, k / eps, g)),
    ] {
        let fluid = porous_run(formulation, eps, k, 80, 0.01, 200);
        let err = max_relative_error(&fluid, &exact);
        // Tolerance 1 %: second-order central differences, (a dy)^2 / 12 = 0.5 % in the
        // layers (a dy = 0.25), plus the wall treatment's O(dy^2).
        assert!(err < 0.01, "{formulation:?}: max relative error {err}");
        // Second order: twice the cells, a quarter of the error (once the layers are
        // resolved: a dy = 0.25 -> 0.125).
        let fine = porous_run(formulation, eps, k, 160, 0.01, 200);
        let err_fine = max_relative_error(&fine, &exact);
        let order = (err / err_fine).log2();
        eprintln!("{formulation:?}: Brinkman max relative error {err:.3e} (80 cells), {err_fine:.3e} (160), order {order:.2}");
        assert!(
            (order - 2.0).abs() < 0.2,
            "{formulation:?}: observed order {order}"
        );
        let centre = profile(&fluid)[40].1;
        assert!(
            (centre - eps * g / k).abs() / (eps * g / k) < 0.01,
            "{formulation:?}: bulk {centre}"
        );
    }
}

#[test]
fn stiff_drag_is_stable_and_gives_the_darcy_velocity() {
    // K_sl dt / rho = 1e4: an explicit drag would blow up at once. The drag sits on the
    // momentum diagonal, so the velocity relaxes to the Darcy value eps G / K in a step.
    let (rho, dt) = (1.0, 0.01);
    let k = 1e4 * rho / dt; // 1e6 kg/(m^3 s)
    let eps = 0.4;
    for formulation in [Formulation::A, Formulation::B] {
        let fluid = porous_run(formulation, eps, k, 20, dt, 50);
        let darcy = eps * 10.0 / k;
        for (y, u) in profile(&fluid) {
            // Boundary layers are sqrt(mu / K) = 1e-3 m thin, well inside the wall cells
            // (dy = 0.05 m): within 1 % everywhere but the wall cells, which see the wall
            // shear 2 mu / dy^2 = 1600 against K = 1e6 (0.2 %, 0.4 % for model B).
            assert!(u.is_finite());
            assert!(
                (u - darcy).abs() / darcy < 0.01,
                "{formulation:?} y = {y}: u = {u}, Darcy {darcy}"
            );
        }
    }
}

#[test]
fn stiff_drag_relaxes_to_the_particle_velocity() {
    // A dense bed moving at U_s: the fluid follows it (no pressure gradient along x).
    let (rho, dt) = (1.0, 0.01);
    let k = 1e4 * rho / dt;
    let grid = Grid::new([0.0; 3], [0.5, H, 0.1], [4, 10, 1], [true, false, true]);
    let mut cfg = FluidSpec::new(grid, rho, 1.0);
    cfg.boundaries[1] = [Boundary::Slip, Boundary::Slip];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let mut ex = EmptyExchange::new(fluid.grid().len());
    ex.void_fraction.iter_mut().for_each(|e| *e = 0.4);
    ex.ksl.iter_mut().for_each(|x| *x = k);
    ex.particle_velocity
        .iter_mut()
        .for_each(|v| *v = [0.3, 0.0, 0.0]);
    for _ in 0..5 {
        fluid.advance(dt, &ex.view()).unwrap();
    }
    for v in fluid.velocity() {
        assert!((v[0] - 0.3).abs() < 1e-9, "{v:?}");
    }
}

#[test]
fn pulsed_inlet_stays_bounded_and_conserves_mass() {
    // A 2-D channel, inlet at x = 0 with U0 = 0.5 + 0.3 sin(2 pi 4 t) along x, pressure
    // outlet at x = L, no-slip walls in y; rho = 1.2, mu = 1.8e-4 (Re = 0.5 * 0.1 / 1.5e-4 ~ 330 on
    // the height).
    let (rho, mu) = (1.2, 1.8e-4);
    let grid = Grid::new(
        [0.0; 3],
        [0.4, 0.1, 0.01],
        [40, 10, 1],
        [false, false, true],
    );
    let mut cfg = FluidSpec::new(grid, rho, mu);
    cfg.boundaries[0] = [
        Boundary::VelocityInlet {
            direction: [1.0, 0.0, 0.0],
            speed: TimeFunction::Pulsed {
                a: 0.5,
                b: 0.3,
                f: 4.0,
            },
        },
        Boundary::PressureOutlet(0.0),
    ];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let empty = EmptyExchange::new(fluid.grid().len());
    let dt = fluid.stable_time_step(0.5);
    // Inlet speed at most 0.8 m/s, dx = 0.01 m: dt = 0.5 * 0.01 / 0.8.
    assert!((dt - 0.5 * 0.01 / 0.8).abs() < 1e-12, "{dt}");
    let area = 0.1 * 0.01;
    let mut max_speed: f64 = 0.0;
    let steps = (0.5 / dt) as usize; // two periods
    for _ in 0..steps {
        let report = fluid.advance(dt, &empty.view()).unwrap();
        assert!(report.continuity_error < 1e-8, "{report:?}");
        assert!(report.max_cfl < 1.5, "{report:?}");
        let t = fluid.time();
        let inflow = -fluid.boundary_flow_rate(0, 0);
        let outflow = fluid.boundary_flow_rate(0, 1);
        let expected = (0.5 + 0.3 * (2.0 * std::f64::consts::PI * 4.0 * t).sin()) * area;
        assert!(
            (inflow - expected).abs() < 1e-12,
            "inflow {inflow} expected {expected}"
        );
        // Incompressible: what comes in goes out, every step.
        assert!(
            (inflow - outflow).abs() < 1e-8 * area,
            "in {inflow} out {outflow}"
        );
        for v in fluid.velocity() {
            max_speed = max_speed.max(v[0].hypot(v[1]));
        }
    }
    // Bounded: the centreline of a developing channel flow is at most 1.5 times the mean.
    assert!(max_speed < 1.6 * 0.8, "max speed {max_speed}");
}

/// Throughput of the native fluid on a bed-like box (not a timed test: run with
/// `cargo test --release --test fluid_channel -- --ignored --nocapture`).
#[test]
#[ignore]
fn throughput_bed_like_box() {
    let n = 40;
    let grid = Grid::new([0.0; 3], [0.1, 0.1, 0.1], [n, n, n], [false; 3]);
    let mut cfg = FluidSpec::new(grid, 1.2, 1.8e-5);
    cfg.gravity = [0.0, 0.0, -9.81];
    cfg.boundaries[2] = [
        Boundary::inlet([0.0, 0.0, 0.5]),
        Boundary::PressureOutlet(0.0),
    ];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let mut ex = EmptyExchange::new(fluid.grid().len());
    for (c, e) in ex.void_fraction.iter_mut().enumerate() {
        let k = c / (n * n);
        if k < n / 2 {
            *e = 0.45 + 0.1 * ((c % 7) as f64 / 7.0);
        }
    }
    for (c, k) in ex.ksl.iter_mut().enumerate() {
        if c / (n * n) < n / 2 {
            *k = 2e4;
        }
    }
    let dt = 2e-4;
    let steps = 20;
    let start = std::time::Instant::now();
    let mut its = 0;
    let mut sweeps = 0;
    for _ in 0..steps {
        let r = fluid.advance(dt, &ex.view()).unwrap();
        its += r.pressure_iterations;
        sweeps += r.momentum_sweeps;
    }
    let wall = start.elapsed().as_secs_f64();
    let cell_steps = (n * n * n * steps) as f64;
    eprintln!(
        "{n}^3 cells, {steps} steps: {:.3e} cell-steps/s, {:.1} pressure iterations and {:.1} momentum sweeps per step",
        cell_steps / wall,
        its as f64 / steps as f64,
        sweeps as f64 / steps as f64
    );
    eprintln!("{:?}", fluid.timing());
}
