//! Unit tests of the native fluid: hydrostatic rest, mass conservation with a moving void
//! fraction field, boundary values, time-step limits and the errors.

use super::*;
use crate::fluid::boundary::TimeFunction;
use crate::fluid::spec::FluidSpec;
use crate::fluid::EmptyExchange;

fn box_grid(cells: [usize; 3], periodic: [bool; 3]) -> Grid {
    Grid::new([0.0; 3], [0.06, 0.05, 0.08], cells, periodic)
}

/// A static, non-uniform void fraction (a packed layer with a gradient).
fn layered_eps(grid: &Grid) -> Vec<f64> {
    (0..grid.len())
        .map(|c| {
            let x = grid.centre(grid.ijk(c));
            0.4 + 0.6 * (x[2] / 0.08) * (0.7 + 0.3 * (40.0 * x[0]).sin())
        })
        .collect()
}

#[test]
fn fluid_at_rest_in_gravity_stays_at_rest() {
    for formulation in [Formulation::A, Formulation::B] {
        for outlet in [true, false] {
            let grid = box_grid([6, 5, 8], [false; 3]);
            let mut cfg = FluidSpec::new(grid.clone(), 1000.0, 1e-3);
            cfg.gravity = [0.0, 0.0, -9.81];
            cfg.formulation = formulation;
            if outlet {
                cfg.boundaries[2][1] = Boundary::PressureOutlet(1e5);
            }
            let mut fluid = NativeFluid::new(cfg).unwrap();
            let mut ex = EmptyExchange::new(grid.len());
            ex.void_fraction = layered_eps(&grid);
            for _ in 0..50 {
                let r = fluid.advance(1e-3, &ex.view()).unwrap();
                assert!(r.continuity_error < 1e-13, "{r:?}");
            }
            let umax = fluid
                .velocity()
                .iter()
                .flatten()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            // Round-off: p ~ 1e5 Pa carries 1e-11 Pa of it, 1e-9 Pa/m over a cell, which
            // moves the fluid by dt / rho * 1e-9 = 1e-15 m/s a step: 5e-14 in 50 steps.
            assert!(
                umax < 1e-12,
                "{formulation:?} outlet {outlet}: |u| = {umax}"
            );
            for c in 0..grid.len() {
                let z = grid.centre(grid.ijk(c))[2];
                if outlet {
                    let p = 1e5 + 1000.0 * 9.81 * (0.08 - z);
                    assert!(
                        (fluid.pressure()[c] - p).abs() < 1e-9 * p,
                        "{} vs {p}",
                        fluid.pressure()[c]
                    );
                }
                let g = fluid.pressure_gradient()[c];
                assert!(
                    (g[2] + 9810.0).abs() < 1e-9 && g[0].abs() < 1e-9 && g[1].abs() < 1e-9,
                    "{g:?}"
                );
            }
        }
    }
}

/// A blob of particles (eps down to 0.5) moving through the box, in the exchange's form.
fn moving_blob(grid: &Grid, t: f64) -> Vec<f64> {
    let centre = [0.02 + 0.25 * t, 0.025, 0.03 + 0.3 * t];
    (0..grid.len())
        .map(|c| {
            let x = grid.centre(grid.ijk(c));
            let r2: f64 = (0..3).map(|a| (x[a] - centre[a]).powi(2)).sum();
            1.0 - 0.5 * (-r2 / (0.012f64 * 0.012)).exp()
        })
        .collect()
}

#[test]
fn mass_is_conserved_with_a_moving_void_fraction() {
    for formulation in [Formulation::A, Formulation::B] {
        let grid = box_grid([12, 10, 16], [false; 3]);
        let mut cfg = FluidSpec::new(grid.clone(), 1.2, 1.8e-5);
        cfg.formulation = formulation;
        cfg.gravity = [0.0, 0.0, -9.81];
        cfg.boundaries[2][1] = Boundary::PressureOutlet(0.0);
        cfg.pressure_tolerance = 1e-10;
        let mut fluid = NativeFluid::new(cfg).unwrap();
        let mut ex = EmptyExchange::new(grid.len());
        let dt = 1e-3;
        let mut eps_old = moving_blob(&grid, 0.0);
        let volume = grid.cell_volume();
        let mut outflow = 0.0;
        let mut displaced = 0.0;
        for n in 1..=40 {
            let eps = moving_blob(&grid, n as f64 * dt);
            ex.void_fraction.clone_from(&eps);
            let view = FluidExchange {
                void_fraction: &eps,
                void_fraction_old: &eps_old,
                ..ex.view()
            };
            let r = fluid.advance(dt, &view).unwrap();
            // The discrete continuity error is what the pressure solve leaves: <= tolerance.
            assert!(r.continuity_error <= 1e-10 * (1.0 + 1e-6), "{r:?}");
            assert!(r.pressure_iterations > 0);
            outflow += fluid.boundary_flow_rate(2, 1) * dt;
            displaced -= eps
                .iter()
                .zip(&eps_old)
                .map(|(a, b)| (a - b) * volume)
                .sum::<f64>();
            eps_old = eps;
        }
        // Globally: the fluid volume the particles displace leaves through the outlet.
        assert!(
            displaced.abs() > 1e-8,
            "the blob must change the fluid volume: {displaced}"
        );
        let cells = grid.len() as f64;
        assert!(
            (outflow - displaced).abs() < 40.0 * cells * 1e-10 * volume,
            "{formulation:?}: outflow {outflow:e}, displaced {displaced:e}"
        );
    }
}

#[test]
fn boundary_values_hold() {
    // Inlet at z min with a ramp, outlet at z max, no-slip x, slip y.
    let grid = box_grid([4, 4, 8], [false; 3]);
    let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-3);
    cfg.boundaries[1] = [Boundary::Slip, Boundary::Slip];
    cfg.boundaries[2] = [
        Boundary::VelocityInlet {
            direction: [0.0, 0.0, 1.0],
            speed: TimeFunction::Ramp {
                from: 0.0,
                to: 0.2,
                duration: 0.01,
            },
        },
        Boundary::PressureOutlet(50.0),
    ];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let ex = EmptyExchange::new(grid.len());
    let dt = 1e-3;
    for n in 1..=20 {
        fluid.advance(dt, &ex.view()).unwrap();
        let t = n as f64 * dt;
        let expected = 0.2 * (t / 0.01).min(1.0);
        let fz = &fluid.faces[2];
        for i in 0..4 {
            for j in 0..4 {
                assert!((fluid.u[2][fz.index([i, j, 0])] - expected).abs() < 1e-15);
            }
        }
        // What comes in goes out.
        let q_in = -fluid.boundary_flow_rate(2, 0);
        let q_out = fluid.boundary_flow_rate(2, 1);
        assert!((q_in - expected * 0.06 * 0.05).abs() < 1e-15);
        // Each cell may keep the pressure tolerance, 1e-9 of its volume per step.
        let bound = 128.0 * 1e-9 * grid.cell_volume() / dt;
        assert!((q_in - q_out).abs() < bound, "{q_in} {q_out}");
    }
    // Walls: zero normal velocity on x faces at the box and no normal flow through slip y.
    let fx = &fluid.faces[0];
    let fy = &fluid.faces[1];
    for k in 0..8 {
        for j in 0..4 {
            assert_eq!(fluid.u[0][fx.index([0, j, k])], 0.0);
            assert_eq!(fluid.u[0][fx.index([4, j, k])], 0.0);
        }
        for i in 0..4 {
            assert_eq!(fluid.u[1][fy.index([i, 0, k])], 0.0);
        }
    }
    // The outlet pressure: the top cells sit half a cell below the fixed 50 Pa, with a small
    // viscous and inertial drop.
    for i in 0..4 {
        let p = fluid.pressure()[grid.index(i, 1, 7)];
        assert!((p - 50.0).abs() < 0.05, "{p}");
    }
}

#[test]
fn slip_walls_carry_no_shear() {
    // Periodic along x, slip walls in y and z, gravity along x: plug flow accelerating as
    // u = g t exactly (backward Euler is exact for a constant force); any wall shear would
    // bend the profile.
    let grid = box_grid([4, 5, 3], [true, false, false]);
    let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-2);
    cfg.boundaries[1] = [Boundary::Slip, Boundary::Slip];
    cfg.boundaries[2] = [Boundary::Slip, Boundary::Slip];
    cfg.gravity = [0.5, 0.0, 0.0];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let ex = EmptyExchange::new(grid.len());
    for _ in 0..10 {
        fluid.advance(1e-3, &ex.view()).unwrap();
    }
    // Exact up to the momentum predictor's tolerance (1e-6 of the velocity per sweep,
    // reduced further by the correctors).
    for v in fluid.velocity() {
        assert!(
            (v[0] - 0.5 * 1e-2).abs() < 1e-8 * 0.5e-2 && v[1] == 0.0 && v[2] == 0.0,
            "{v:?}"
        );
    }
    // The same with no-slip walls is not a plug.
    let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-2);
    cfg.gravity = [0.5, 0.0, 0.0];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    for _ in 0..10 {
        fluid.advance(1e-3, &ex.view()).unwrap();
    }
    let wall = fluid.velocity()[grid.index(0, 0, 0)][0];
    let middle = fluid.velocity()[grid.index(0, 2, 1)][0];
    assert!(wall < 0.8 * middle, "{wall} {middle}");
}

#[test]
fn solid_cells_stay_at_rest_in_a_round_pipe() {
    let grid = Grid::new(
        [0.0; 3],
        [0.02, 0.02, 0.05],
        [10, 10, 10],
        [false, false, true],
    );
    let solid = round_pipe(&grid, 2, [0.01, 0.01], 0.008);
    let fluid_cells = solid.iter().filter(|s| !**s).count();
    // pi r^2 / dx^2 = 50.3 cells of a cross-section: 52 with the staircase.
    assert_eq!(fluid_cells, 520, "{fluid_cells}");
    let (rho, mu) = (1000.0, 0.1);
    let mut cfg = FluidSpec::new(grid.clone(), rho, mu);
    // The box faces are walls; the pipe is periodic along z, driven by gravity.
    cfg.solid = solid.clone();
    cfg.gravity = [0.0, 0.0, -0.1];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let ex = EmptyExchange::new(grid.len());
    // The slowest mode decays like exp(-5.78 nu t / R^2): 3 s = 4.7 R^2 / nu leaves 1e-12.
    for _ in 0..300 {
        fluid.advance(0.01, &ex.view()).unwrap();
    }
    let v = fluid.velocity();
    let mut q = 0.0;
    for c in 0..grid.len() {
        if solid[c] {
            assert_eq!(v[c], [0.0; 3]);
        } else {
            assert!(v[c][2] <= 0.0);
            if grid.ijk(c)[2] == 0 {
                q += v[c][2] * 0.002 * 0.002;
            }
        }
    }
    // Hagen-Poiseuille Q = pi G R^4 / (8 mu) with G = rho g = 100 Pa/m, R = 8 mm. The
    // staircase pipe has 4 cells across its radius and 3.5 % more area than the circle
    // (Q goes like area^2): within 15 %.
    let hp = std::f64::consts::PI * rho * 0.1 * 0.008f64.powi(4) / (8.0 * mu);
    eprintln!("pipe: Q / Q_HP = {}", -q / hp);
    assert!(
        q < 0.0 && (-q / hp - 1.0).abs() < 0.15,
        "Q = {q:e}, Hagen-Poiseuille {hp:e}"
    );
}

#[test]
fn limits_and_stable_time_step() {
    let grid = box_grid([6, 5, 8], [false; 3]);
    let mut cfg = FluidSpec::new(grid.clone(), 1.2, 1.8e-5);
    cfg.boundaries[2][0] = Boundary::inlet([0.0, 0.0, 2.0]);
    cfg.boundaries[2][1] = Boundary::PressureOutlet(0.0);
    let fluid = NativeFluid::new(cfg).unwrap();
    let l = fluid.limits();
    // dx = 0.01 m: the inlet at 2 m/s gives 5 ms at CFL 1.
    assert!((l.convective - 0.005).abs() < 1e-12, "{l:?}");
    assert!((fluid.stable_time_step(0.5) - 0.0025).abs() < 1e-12);
    let nu = 1.8e-5 / 1.2;
    let inv: f64 = grid.spacing.iter().map(|h| 1.0 / (h * h)).sum();
    assert!((l.viscous - 1.0 / (2.0 * nu * inv)).abs() < 1e-9);
    assert!(l.viscous_is_implicit);
    // At rest with no inlet: no convective limit.
    let rest = NativeFluid::new(FluidSpec::new(grid, 1.2, 1.8e-5)).unwrap();
    assert!(rest.stable_time_step(0.5).is_infinite());
}

#[test]
fn configuration_errors_name_the_field() {
    let grid = box_grid([4, 4, 4], [false; 3]);
    let err = |f: &dyn Fn(&mut FluidSpec)| {
        let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-3);
        f(&mut cfg);
        NativeFluid::new(cfg).unwrap_err().to_string()
    };
    let m = err(&|c| c.density = -1.0);
    assert!(
        m.contains("`density` = -1") && m.contains("positive"),
        "{m}"
    );
    let m = err(&|c| c.viscosity = 0.0);
    assert!(m.contains("`viscosity` = 0") && m.contains("Pa s"), "{m}");
    let m = err(&|c| c.piso_correctors = 1);
    assert!(
        m.contains("`piso_correctors` = 1") && m.contains("2 or more"),
        "{m}"
    );
    let m = err(&|c| c.solid = vec![false; 3]);
    assert!(m.contains("`solid` = 3 cells") && m.contains("(64)"), "{m}");
    let m = err(&|c| c.solid = vec![true; 64]);
    assert!(m.contains("at least one fluid cell"), "{m}");
    let m = err(&|c| c.boundaries[0][0] = Boundary::Periodic);
    assert!(
        m.contains("boundaries.x_min") && m.contains("not periodic"),
        "{m}"
    );
    let m = err(&|c| c.boundaries[2][1] = Boundary::PressureOutlet(f64::NAN));
    assert!(m.contains("boundaries.z_max"), "{m}");
}

#[test]
fn exchange_errors_name_the_cell() {
    let grid = box_grid([4, 4, 4], [false; 3]);
    let mut fluid = NativeFluid::new(FluidSpec::new(grid.clone(), 1.0, 1e-3)).unwrap();
    let mut ex = EmptyExchange::new(grid.len());
    ex.void_fraction[grid.index(1, 2, 3)] = 0.0;
    let m = fluid.advance(1e-3, &ex.view()).unwrap_err().to_string();
    assert!(
        m.contains("`void_fraction` = 0e0") && m.contains("cell (1, 2, 3)") && m.contains("(0, 1]"),
        "{m}"
    );
    let short = EmptyExchange::new(5);
    let m = fluid.advance(1e-3, &short.view()).unwrap_err().to_string();
    assert!(
        m.contains("`void_fraction` has 5 entries, the grid has 64"),
        "{m}"
    );
    let ex = EmptyExchange::new(grid.len());
    let m = fluid.advance(-1.0, &ex.view()).unwrap_err().to_string();
    assert!(m.contains("time step -1"), "{m}");
}

#[test]
fn a_step_far_beyond_the_cfl_limit_is_reported_with_a_remedy() {
    let grid = box_grid([8, 4, 4], [false; 3]);
    let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-3);
    cfg.boundaries[0] = [
        Boundary::inlet([10.0, 0.0, 0.0]),
        Boundary::PressureOutlet(0.0),
    ];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let ex = EmptyExchange::new(grid.len());
    // 10 m/s through 7.5 mm cells with dt = 0.01 s: CFL ~ 13.
    let m = fluid.advance(0.01, &ex.view()).unwrap_err().to_string();
    assert!(
        m.contains("Courant number")
            && m.contains("exceeds the limit 5")
            && m.contains("lower the fluid time step to"),
        "{m}"
    );
    assert!(m.contains("cell ("), "{m}");
}

#[test]
fn pressure_solve_failure_is_reported() {
    let grid = box_grid([8, 8, 8], [false; 3]);
    let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-3);
    cfg.boundaries[2] = [
        Boundary::inlet([0.0, 0.0, 0.1]),
        Boundary::PressureOutlet(0.0),
    ];
    cfg.pressure_max_iterations = 1;
    cfg.pressure_tolerance = 1e-14;
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let ex = EmptyExchange::new(grid.len());
    let m = fluid.advance(1e-3, &ex.view()).unwrap_err().to_string();
    assert!(
        m.contains("did not converge")
            && m.contains("after 1 iterations")
            && m.contains("pressure_max_iterations"),
        "{m}"
    );
}

#[test]
fn timing_lists_the_stages() {
    let grid = box_grid([4, 4, 4], [false; 3]);
    let mut fluid = NativeFluid::new(FluidSpec::new(grid.clone(), 1.0, 1e-3)).unwrap();
    let ex = EmptyExchange::new(grid.len());
    fluid.advance(1e-3, &ex.view()).unwrap();
    let names: Vec<_> = fluid.timing().iter().map(|t| t.0).collect();
    assert_eq!(names, STAGES);
    assert!((fluid.time() - 1e-3).abs() < 1e-18);
}

/// Solid cells outside a round pipe: the cells whose centres lie farther than `radius` from
/// the pipe's axis (along grid axis `axis`, through the point `centre` of the other two
/// coordinates in increasing axis order), m.
fn round_pipe(grid: &Grid, axis: usize, centre: [f64; 2], radius: f64) -> Vec<bool> {
    let others = [(axis + 1) % 3, (axis + 2) % 3];
    let (a1, a2) = if others[0] < others[1] {
        (others[0], others[1])
    } else {
        (others[1], others[0])
    };
    (0..grid.len())
        .map(|c| {
            let x = grid.centre(grid.ijk(c));
            let r2 = (x[a1] - centre[0]).powi(2) + (x[a2] - centre[1]).powi(2);
            r2 > radius * radius
        })
        .collect()
}

/// A transverse wave u_y = A sin(2 pi x / L) carried along x by a uniform u_x = U in a
/// periodic box, one period (nearly inviscid, Courant 0.02 so that the implicit Euler step's
/// own damping, about 2 pi^2 C / n, stays under 0.5 %): upwind's numerical viscosity U dx / 2
/// takes exp(-2 pi^2 / n) of the amplitude (0.54 at n = 32); van Leer's deferred correction
/// keeps far more of it, with an error that falls faster than first order as the cells
/// halve.
fn advected_wave_error(n: usize, convection: Convection) -> f64 {
    let length = 0.1;
    let grid = Grid::new([0.0; 3], [length, 0.0125, 0.0125], [n, 4, 4], [true; 3]);
    let mut cfg = FluidSpec::new(grid.clone(), 1.0, 1e-12);
    cfg.convection = convection;
    let speed = 1.0;
    cfg.initial_velocity = [speed, 0.0, 0.0];
    let mut fluid = NativeFluid::new(cfg).unwrap();
    let k = 2.0 * std::f64::consts::PI / length;
    let h = length / n as f64;
    let wave = |x: f64| 0.01 * (k * x).sin();
    let faces_y = fluid.faces[1].clone();
    for f in 0..faces_y.len() {
        let i = f % faces_y.dims[0];
        fluid.u[1][f] = wave((i as f64 + 0.5) * h);
    }
    let dt = 0.02 * h / speed;
    let steps = (length / speed / dt).round() as usize;
    let ex = EmptyExchange::new(grid.len());
    for _ in 0..steps {
        fluid.advance(dt, &ex.view()).unwrap();
    }
    let mut worst: f64 = 0.0;
    for f in 0..faces_y.len() {
        let i = f % faces_y.dims[0];
        worst = worst.max((fluid.u[1][f] - wave((i as f64 + 0.5) * h)).abs());
    }
    worst / 0.01
}

#[test]
fn van_leer_convection_is_more_accurate_than_upwind_and_converges_faster() {
    let upwind = advected_wave_error(32, Convection::Upwind);
    let coarse = advected_wave_error(16, Convection::VanLeer);
    let fine = advected_wave_error(32, Convection::VanLeer);
    eprintln!("wave error after a period: upwind {upwind:.4}; van Leer n = 16 {coarse:.4}, n = 32 {fine:.4}");
    // Upwind: 1 - exp(-2 pi^2 / 32) = 0.46 of the amplitude lost (plus the phase: none).
    assert!((upwind - 0.46).abs() < 0.05, "upwind error {upwind}");
    assert!(
        fine < 0.25 * upwind,
        "van Leer {fine} against upwind {upwind}"
    );
    // TVD limiters clip extrema (locally first order there), so between first order (a
    // factor 2) and second (4) overall; measured 0.197 and 0.079, a factor 2.5.
    assert!(
        coarse / fine > 2.2,
        "van Leer: n = 16: {coarse}, n = 32: {fine}"
    );
}
