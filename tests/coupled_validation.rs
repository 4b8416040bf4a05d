//! Coupled CFD-DEM and fluid-only validation: the shipped cases against correlations and
//! closed-form results, each tolerance stated and justified where it is asserted.
//!
//! - terminal settling of one sphere against Schiller & Naumann's force balance (two-way and
//!   one-way coupling), `cases/settling_sphere.toml`;
//! - the pressure drop of a fixed bed against Ergun (1952) at 0.002, 0.01, 0.02 m/s, its
//!   surface on a face, `cases/ergun.toml`;
//! - a bubbling bed's pressure drop against its buoyant weight per area,
//!   `cases/fluidized_bed.toml`;
//! - laminar plane channel flow against Poiseuille, `cases/channel.toml` (fluid only);
//! - a fluidization curve under a slow inlet ramp, its minimum fluidization velocity against
//!   Wen & Yu (1966), `cases/fluidization_curve.toml`.
//!
//! The two long runs (fluidized bed, fluidization curve: 1-3 minutes each) hold a lock so
//! that they never run at the same time.

use fluidize::engine::{self, RunOptions};
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use fluidize::scene::{self, Scene};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Held by the long runs.
static LONG_RUN: Mutex<()> = Mutex::new(());

const G: f64 = 9.81;

fn case(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(format!("{name}.toml"))
}

fn load(name: &str, overrides: &[String]) -> Scene {
    scene::load(&case(name), overrides).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Loads, plans and runs a case with overrides into `out`.
fn run_in(name: &str, overrides: &[String], out: &Path) -> (Scene, Summary) {
    let scene = load(name, overrides);
    let plan = Plan::new(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    let opts = RunOptions {
        out_dir: out.to_path_buf(),
        quiet: true,
        ..Default::default()
    };
    let summary = engine::run(&plan, &opts).unwrap_or_else(|e| panic!("{name} {overrides:?}: {e}"));
    (scene, summary)
}

fn run(name: &str, overrides: &[String]) -> (Scene, Summary) {
    let dir = tempfile::tempdir().expect("temporary directory");
    run_in(name, overrides, dir.path())
}

fn metric(s: &Summary, name: &str) -> f64 {
    let v = *s.metrics.get(name).unwrap_or_else(|| {
        panic!(
            "summary of `{}` has no metric `{name}`: {:?}",
            s.case, s.metrics
        )
    });
    assert!(v.is_finite(), "{}: metric {name} = {v}", s.case);
    v
}

/// Signed relative difference (a - b) / b.
fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b.abs()
}

/// The root of a continuous `f` with a sign change in [lo, hi], by bisection.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let f_lo = f(lo);
    assert!(f_lo * f(hi) < 0.0, "no sign change in [{lo}, {hi}]");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (f_lo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

// ---------------------------------------------------------------------------------------
// Settling sphere

/// Terminal velocity of a sphere by Schiller & Naumann (1933): the root of
/// (rho_p - rho) g V = 3 pi mu d v (1 + 0.15 Re^0.687), Re = rho v d / mu < 1000.
fn schiller_naumann_terminal_velocity(d: f64, rho_p: f64, rho: f64, mu: f64) -> f64 {
    let volume = std::f64::consts::PI * d.powi(3) / 6.0;
    let balance = |v: f64| {
        let re = rho * v * d / mu;
        (rho_p - rho) * G * volume
            - 3.0 * std::f64::consts::PI * mu * d * v * (1.0 + 0.15 * re.powf(0.687))
    };
    // Stokes' velocity bounds it from above (the correction only adds drag).
    let stokes = (rho_p - rho) * G * d * d / (18.0 * mu);
    bisect(balance, 0.0, stokes)
}

/// The settling sphere's reference from the case's own parameters.
fn settling_reference() -> f64 {
    let scene = load("settling_sphere", &[]);
    let fluid = scene.fluid.as_ref().unwrap();
    let d = match &scene.particles[0].diameter {
        Some(scene::Diameter::Fixed(d)) => *d,
        other => panic!("settling sphere diameter {other:?}"),
    };
    let rho_p = scene.materials["particle"].density;
    assert_eq!(scene.scene.gravity, [0.0, 0.0, -G]);
    let v = schiller_naumann_terminal_velocity(
        d,
        rho_p,
        fluid.density.unwrap(),
        fluid.viscosity.unwrap(),
    );
    // The case file and issue quote 0.1373 m/s (Re = 1.37).
    assert!(
        (v - 0.1373).abs() < 5e-5,
        "Schiller-Naumann terminal velocity {v}"
    );
    v
}

#[test]
fn settling_sphere_reaches_schiller_naumann_terminal_velocity() {
    let reference = settling_reference();
    let (_, s) = run("settling_sphere", &[]);
    let v = metric(&s, "terminal_velocity");
    let e = rel(v, reference);
    eprintln!(
        "settling sphere, two-way: {v:.6} m/s against {reference:.6} m/s ({:+.3} %)",
        100.0 * e
    );
    // Tolerance 2 % (issue 3): after 9 response times the sphere is at terminal velocity to
    // e^-9 = 1e-4; what remains is the coupling. Two-way, the sphere's drag accelerates the
    // fluid in its own cell (2 mm, 20 diameters: a cell volume 1.5e4 times the sphere's),
    // and the drag is computed with that disturbed cell velocity, so the sphere settles
    // slightly faster (+0.95 % measured); CFDEM's settling test shows the same bias for a
    // cell-based (unresolved) velocity. 2 % bounds it with a factor two of margin.
    assert!(e.abs() < 0.02, "terminal velocity {v}, {:+.3} %", 100.0 * e);
    assert!(
        e > 0.0,
        "the self-induced fluid velocity can only speed the sphere up"
    );
}

#[test]
fn settling_sphere_one_way_is_closer() {
    let reference = settling_reference();
    let (_, two) = run("settling_sphere", &[]);
    let (_, one) = run("settling_sphere", &["coupling.two_way=false".into()]);
    assert!(
        !one.effects.iter().any(|e| e == "two_way_coupling"),
        "{:?}",
        one.effects
    );
    let v = metric(&one, "terminal_velocity");
    let e = rel(v, reference);
    eprintln!(
        "settling sphere, one-way: {v:.6} m/s against {reference:.6} m/s ({:+.4} %)",
        100.0 * e
    );
    // One-way, the fluid stays at rest (its hydrostatic pressure gives the buoyancy through
    // the pressure-gradient force), so the only errors left are the approach to terminal
    // velocity (e^-9 ~ 1e-4) and the DEM integration of the implicit drag. 0.5 %: a quarter
    // of the two-way tolerance; measured -0.0008 %.
    assert!(
        e.abs() < 0.005,
        "one-way terminal velocity {v}, {:+.4} %",
        100.0 * e
    );
    let e_two = rel(metric(&two, "terminal_velocity"), reference);
    assert!(
        e.abs() < e_two.abs(),
        "one-way {e:+.5} should be closer than two-way {e_two:+.5}"
    );
}

// ---------------------------------------------------------------------------------------
// Ergun

/// Ergun (1952): dp = L (150 phi^2 mu U / (eps^3 d^2) + 1.75 phi rho U^2 / (eps^3 d)),
/// U superficial, phi = 1 - eps.
fn ergun_pressure_drop(eps: f64, length: f64, d: f64, u: f64, rho: f64, mu: f64) -> f64 {
    let phi = 1.0 - eps;
    length
        * (150.0 * phi * phi * mu * u / (eps.powi(3) * d * d)
            + 1.75 * phi * rho * u * u / (eps.powi(3) * d))
}

/// Relative error of the Ergun case's pressure drop at inlet velocity `u` with `nz` z-cells
/// and the overrides `extra`, Ergun evaluated at the run's own void fraction (the bed's,
/// independent of the cells), bed height, diameter and velocity.
fn ergun_error(u: f64, nz: usize, extra: &[&str]) -> f64 {
    let mut overrides = vec![
        format!(
            "fluid.boundaries.z_min={{ type = \"velocity_inlet\", velocity = [0.0, 0.0, {u:e}] }}"
        ),
        format!("fluid.cells=[5,5,{nz}]"),
    ];
    overrides.extend(extra.iter().map(|s| s.to_string()));
    let (scene, s) = run("ergun", &overrides);
    let fluid = scene.fluid.as_ref().unwrap();
    let (rho, mu) = (fluid.density.unwrap(), fluid.viscosity.unwrap());
    let eps = metric(&s, "bed_void_fraction");
    let length = metric(&s, "bed_surface_height");
    let d = metric(&s, "particle_diameter");
    let u_s = metric(&s, "superficial_velocity");
    assert!(
        rel(u_s, u).abs() < 1e-9,
        "superficial velocity {u_s}, inlet {u}"
    );
    let reference = ergun_pressure_drop(eps, length, d, u_s, rho, mu);
    let dp = metric(&s, "pressure_drop");
    let e = rel(dp, reference);
    eprintln!(
        "Ergun: U = {u} m/s, {nz} z-cells {extra:?}: eps = {eps:.4}, L = {length:.5} m, dp = {dp:.3} Pa against {reference:.3} Pa ({:+.2} %)",
        100.0 * e
    );
    e
}

#[test]
fn ergun_pressure_drop_exact_when_the_bed_surface_lies_on_a_face() {
    for u in [0.002, 0.01, 0.02] {
        // The lattice is aligned with the cells (8 spheres per cell) and the bed's top on a
        // face: the bed's cells all hold its void fraction, and the drag per half of a
        // face's control volume (docs/models.md, "Grid and discretisation") makes the bed
        // and the free fluid above two resistances in series, so what is left is the
        // pressure solver's tolerance (1e-8) and the iteration of the quadratic drag:
        // measured within 0.01 %. 0.2 % leaves room for a different machine's rounding in
        // the CG and nothing for a first-order surface error (-3.7 % at 15 cells when a
        // face averaged the two cells' drag).
        for nz in [15, 30] {
            let e = ergun_error(u, nz, &[]);
            assert!(e.abs() < 0.002, "U = {u}, {nz} cells: {:+.3} %", 100.0 * e);
        }
    }
}

#[test]
fn ergun_pressure_drop_with_the_profile_when_the_bed_surface_lies_inside_a_cell() {
    // The bed's top inside a cell (the lattice's layers on the faces below it, so that only
    // the surface cell differs from the face case above): cells of 3 mm and 5 mm with the
    // top layer 1 mm into its cell, and of 6 mm with four layers in it. The cells' void
    // fraction gives that cell's particles a loose suspension's drag (-5.8 %, -6.1 % and
    // -18.5 % at U = 0.01 m/s); `drag_void_fraction = "profile"` (docs/models.md, "The
    // bed's surface") reads the cell's solid as a slab twice its centroid high, which for
    // a layer of spheres resting on a face is the layer: exact in the model, so the 0.2 %
    // of the face case. With four layers (16 shares) the spread, scaled by N / (N - 1) =
    // 16 / 15 as for random positions, makes the slab 1.9 % taller than the layers, the
    // surface cell's packing 0.486 for 0.476 and the bed's pressure drop 1.9 % low
    // (measured -1.9 % at U = 0.01 m/s): 2.5 %.
    let divided = "coupling.void_fraction=\"divided\"";
    let profile = "coupling.drag_void_fraction=\"profile\"";
    for u in [0.002, 0.01, 0.02] {
        for (nz, tolerance) in [(10, 0.002), (6, 0.002), (5, 0.025)] {
            let e = ergun_error(u, nz, &[divided, profile]);
            assert!(
                e.abs() < tolerance,
                "U = {u}, {nz} cells: {:+.3} %",
                100.0 * e
            );
        }
    }
}

#[test]
fn fluidization_curve_on_coarse_cells_with_the_profile_gives_ergun_minimum_fluidization() {
    // The 2 mm beads (432, bed about 21 mm) on cells of 8 mm (2.6 over the bed) and 6 mm
    // (3.7 over it, 2 x 2 across): with the cells' void fraction U_mf comes out +9.2 % at
    // 8 mm (the bed's top cell half empty); with the profile -1.0 % and -0.9 %. Tolerance
    // as for the finer cells (assert_ergun_minimum_fluidization).
    for cells in ["[3,3,10]", "[2,2,14]"] {
        let c = fluidization_curve(&[
            "particles.0.diameter=0.002".to_string(),
            "particles.0.count=432".to_string(),
            "fluid.boundaries.z_min.function.to=1.2".to_string(),
            format!("fluid.cells={cells}"),
            "coupling.drag_void_fraction=\"profile\"".to_string(),
        ]);
        assert_ergun_minimum_fluidization(&c);
        // Through the packed branch and the fluidized (slugging) plateau the particles'
        // volume and the momentum exchange balance to round-off, as with the cells' void
        // fraction (the slab's drag is handed over whole: docs/models.md).
        let (volume, exchange) = c.imbalances;
        assert!(
            volume < 1e-12 && exchange < 1e-12,
            "imbalances: volume {volume:e}, exchange {exchange:e}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Fluidized bed

#[test]
fn fluidized_bed_pressure_drop_carries_the_buoyant_weight() {
    let _long = LONG_RUN.lock().unwrap_or_else(|e| e.into_inner());
    // 0.6 s instead of the case's 1 s: the bed fluidizes within 0.2 s and the run averages
    // the pressure drop over its second half (0.3-0.6 s, every CFD step).
    let (_, s) = run("fluidized_bed", &["scene.duration=0.6".into()]);
    let dp = metric(&s, "pressure_drop");
    let w = metric(&s, "buoyant_weight_per_area");
    let e = rel(dp, w);
    eprintln!(
        "fluidized bed: mean pressure drop {dp:.2} Pa, buoyant weight per area {w:.2} Pa ({:+.2} %), bed height {:.4} m",
        100.0 * e,
        metric(&s, "bed_height")
    );
    // Tolerance 5 % (issue 3): once fluidized, the momentum balance of the bed says the gas
    // carries its buoyant weight exactly, up to the bed's mean acceleration and the weight
    // that rests on the floor at any moment; bubbling makes the instantaneous drop swing by
    // about 10 %, and an average over 0.3 s (a few bubble periods) leaves a few percent
    // (measured -0.85 % at 0.6 s, +1.1 % at 1 s, -0.4 % at 2 s).
    assert!(
        e.abs() < 0.05,
        "dp {dp} Pa, weight {w} Pa: {:+.2} %",
        100.0 * e
    );
}

// ---------------------------------------------------------------------------------------
// Channel (fluid only)

/// The staggered scheme's own steady solution of plane Poiseuille flow at a given flow rate,
/// as a fraction of u_max = 1.5 U, at cell centre y (fraction of h), n cells across: with the
/// wall half a cell away (ghost u = -u), the discrete solution is the parabola shifted by
/// G dy^2 / (8 mu), rescaled to carry the same flow: u_j / u_max - u_P / u_max =
/// delta^2 (1 - 8 y (1 - y)) / (1 + 2 delta^2), delta = 1 / n.
fn discrete_poiseuille_error(n: usize) -> f64 {
    let delta = 1.0 / n as f64;
    (0..n)
        .map(|j| {
            let y = (j as f64 + 0.5) * delta;
            (delta * delta * (1.0 - 8.0 * y * (1.0 - y)) / (1.0 + 2.0 * delta * delta)).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn channel_flow_matches_poiseuille() {
    let (_, s) = run("channel", &[]);
    assert_eq!(s.backends.particles, "none");
    assert_eq!(s.backends.fluid, "native");
    assert_eq!(s.effects, vec!["fluid".to_string()], "a fluid-only run");
    assert_eq!(s.steps.particles, 0);
    let err = metric(&s, "channel_profile_error");
    let expected = discrete_poiseuille_error(20);
    eprintln!(
        "channel, 20 cells across: max |u - u_P| / u_max = {err:.4e} (the scheme's own {expected:.4e})"
    );
    // Tolerance 1 % (issue 3). The scheme's known error is (dy / h)^2 of u_max: 0.25 % with
    // 20 cells across, a quarter of the tolerance. The run must reach exactly that discrete
    // solution: a difference above 1e-5 (0.4 % of it) would be an undeveloped profile (the
    // outlet is 12 entrance lengths downstream) or a start-up transient left after 6
    // viscous times.
    assert!(err < 0.01, "profile error {err}");
    assert!(
        (err - expected).abs() < 1e-5,
        "profile error {err}, the scheme's steady solution {expected}"
    );
    // Second order: twice the cells across, a quarter of the error.
    let (_, fine) = run("channel", &["fluid.cells=[60,40,1]".into()]);
    let err_fine = metric(&fine, "channel_profile_error");
    let order = (err / err_fine).log2();
    eprintln!("channel, 40 cells across: {err_fine:.4e}, observed order {order:.3}");
    assert!((order - 2.0).abs() < 0.05, "observed order {order}");
}

// ---------------------------------------------------------------------------------------
// Fluidization curve

/// Minimum fluidization velocity after Wen & Yu (1966):
/// Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7, Ar = rho (rho_p - rho) g d^3 / mu^2.
fn wen_yu_minimum_fluidization(d: f64, rho_p: f64, rho: f64, mu: f64) -> f64 {
    wen_yu_form(d, rho_p, rho, mu, 33.7, 0.0408)
}

/// The family Re_mf = sqrt(c1^2 + c2 Ar) - c1 of U_mf correlations.
fn wen_yu_form(d: f64, rho_p: f64, rho: f64, mu: f64, c1: f64, c2: f64) -> f64 {
    let ar = rho * (rho_p - rho) * G * d.powi(3) / (mu * mu);
    let re = (c1 * c1 + c2 * ar).sqrt() - c1;
    re * mu / (rho * d)
}

/// Columns `time`, `pressure_drop` and `mean_height` (the particles' mean centre height,
/// m) of a run's timeseries.csv.
fn pressure_drop_series(dir: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h.trim() == name)
            .unwrap_or_else(|| panic!("timeseries.csv has no column {name}: {header:?}"))
    };
    let (t, p, h) = (col("time"), col("pressure_drop"), col("mean_height"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (v[t], v[p], v[h])
        })
        .collect()
}

/// Ergun's minimum fluidization velocity at void fraction `eps`: the U at which Ergun's
/// pressure drop over a bed equals its buoyant weight per area,
/// (rho_p - rho) g = 150 phi mu U / (eps^3 d^2) + 1.75 rho U^2 / (eps^3 d) (both sides over
/// L phi), the positive root.
fn ergun_minimum_fluidization(eps: f64, d: f64, rho_p: f64, rho: f64, mu: f64) -> f64 {
    let phi = 1.0 - eps;
    let a2 = 1.75 * rho / (eps.powi(3) * d);
    let a1 = 150.0 * phi * mu / (eps.powi(3) * d * d);
    let c = (rho_p - rho) * G;
    (-a1 + (a1 * a1 + 4.0 * a2 * c).sqrt()) / (2.0 * a2)
}

/// Least-squares fit dp = a U + b U^2 (Ergun's form, through the origin).
fn fit_ergun_form(points: &[(f64, f64)]) -> (f64, f64) {
    let (mut s2, mut s3, mut s4, mut s1y, mut s2y) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (u, p) in points {
        s2 += u * u;
        s3 += u * u * u;
        s4 += u * u * u * u;
        s1y += u * p;
        s2y += u * u * p;
    }
    let det = s2 * s4 - s3 * s3;
    ((s1y * s4 - s2y * s3) / det, (s2 * s2y - s3 * s1y) / det)
}

/// What a fluidization-curve run gives (`fluidization_curve` with `overrides`).
struct Curve {
    u_mf: f64,
    /// Ergun's U_mf at the packed bed's void fraction, and that void fraction.
    ergun: f64,
    eps_packed: f64,
    wen_yu: f64,
    grace: f64,
    chitester: f64,
    packed_samples: usize,
    plateau_mean: f64,
    plateau_samples: usize,
    /// The run's largest relative volume and exchange imbalances (`checks`).
    imbalances: (f64, f64),
}

fn fluidization_curve(overrides: &[String]) -> Curve {
    let dir = tempfile::tempdir().unwrap();
    let (scene, s) = run_in("fluidization_curve", overrides, dir.path());
    let fluid = scene.fluid.as_ref().unwrap();
    let (rho, mu) = (fluid.density.unwrap(), fluid.viscosity.unwrap());
    let group = &scene.particles[0];
    let d = match &group.diameter {
        Some(scene::Diameter::Fixed(d)) => *d,
        other => panic!("diameter {other:?}"),
    };
    let count = group.count as f64;
    let rho_p = scene.materials["beads"].density;
    let area =
        (scene.domain.max[0] - scene.domain.min[0]) * (scene.domain.max[1] - scene.domain.min[1]);
    // The inlet: velocity [0, 0, 1] times a ramp from 0 to `top` over `ramp` seconds.
    let (top, ramp) = match &fluid.boundaries.z_min {
        Some(scene::fluid::BoundarySpec::VelocityInlet {
            velocity,
            function: Some(scene::fluid::TimeFunctionSpec::Ramp { from, to, duration }),
        }) => {
            assert_eq!((*velocity, *from), ([0.0, 0.0, 1.0], 0.0));
            (*to, *duration)
        }
        other => panic!("z_min {other:?}"),
    };
    let inlet = |t: f64| top * (t / ramp).min(1.0);
    let w = metric(&s, "buoyant_weight_per_area");
    let series = pressure_drop_series(dir.path());
    let curve: Vec<(f64, f64, f64, f64)> = series
        .iter()
        .map(|(t, p, h)| (*t, inlet(*t), *p, *h))
        .collect();

    // The standard construction (Kunii & Levenspiel, Fluidization Engineering, 2nd ed. 1991,
    // ch. 3): fit the rising packed-bed branch and intersect it with the plateau at the
    // buoyant weight per area. The packed branch: after the poured particles have settled
    // (free fall from the top of the 45 mm insertion region takes 0.1 s; t >= 0.15 s) and
    // below 0.8 W, before the first sample reaching it (the bed starts to loosen near W).
    let first_high = curve
        .iter()
        .position(|c| c.2 >= 0.8 * w)
        .expect("the pressure drop reaches the bed's weight");
    let packed: Vec<&(f64, f64, f64, f64)> =
        curve[..first_high].iter().filter(|c| c.0 >= 0.15).collect();
    let points: Vec<(f64, f64)> = packed.iter().map(|c| (c.1, c.2)).collect();
    let (a, b) = fit_ergun_form(&points);
    let worst_residual = points
        .iter()
        .map(|(u, p)| (p - a * u - b * u * u).abs())
        .fold(0.0, f64::max);
    let u_mf = (-a + (a * a + 4.0 * b * w).sqrt()) / (2.0 * b);
    // The packed bed's own void fraction over those samples: 1 - V_p / (A H), H twice the
    // particles' mean centre height (the solid's centroid; equal spheres).
    let solid = count * std::f64::consts::PI / 6.0 * d.powi(3);
    let eps_packed = packed
        .iter()
        .map(|c| 1.0 - solid / (area * 2.0 * c.3))
        .sum::<f64>()
        / packed.len() as f64;
    let plateau: Vec<f64> = curve
        .iter()
        .filter(|c| c.1 >= 1.3 * u_mf)
        .map(|c| c.2)
        .collect();
    let c = Curve {
        u_mf,
        ergun: ergun_minimum_fluidization(eps_packed, d, rho_p, rho, mu),
        eps_packed,
        wen_yu: wen_yu_minimum_fluidization(d, rho_p, rho, mu),
        // Two correlations of the same form with other constants, for the spread at this Ar:
        // Grace (1982): 27.2, 0.0408; Chitester, Kornosky, Fan & Danko (1984): 28.7, 0.0494.
        grace: wen_yu_form(d, rho_p, rho, mu, 27.2, 0.0408),
        chitester: wen_yu_form(d, rho_p, rho, mu, 28.7, 0.0494),
        packed_samples: packed.len(),
        plateau_mean: plateau.iter().sum::<f64>() / plateau.len() as f64,
        plateau_samples: plateau.len(),
        imbalances: (
            s.checks.volume_imbalance_max,
            s.checks.exchange_imbalance_max,
        ),
    };
    eprintln!(
        "fluidization curve {overrides:?}: packed branch dp = {a:.2} U + {b:.2} U^2 ({} samples, worst residual {:.2} % of W, eps {:.4}), W = {w:.2} Pa",
        c.packed_samples,
        100.0 * worst_residual / w,
        c.eps_packed
    );
    eprintln!(
        "  U_mf = {u_mf:.4} m/s; Ergun at the packed bed's eps {:.4} ({:+.1} %); Wen & Yu {:.4} m/s ({:+.1} %), Grace {:.4}, Chitester et al. {:.4}",
        c.ergun,
        100.0 * rel(u_mf, c.ergun),
        c.wen_yu,
        100.0 * rel(u_mf, c.wen_yu),
        c.grace,
        c.chitester
    );
    eprintln!(
        "  plateau above 1.3 U_mf: {:.2} Pa over {} samples ({:+.2} % of W)",
        c.plateau_mean,
        c.plateau_samples,
        100.0 * rel(c.plateau_mean, w)
    );
    // The packed branch has Ergun's form: the fit leaves under 2 % of W.
    assert!(a > 0.0 && b > 0.0, "fit a = {a}, b = {b}");
    assert!(
        c.packed_samples >= 20,
        "{} packed-bed samples",
        c.packed_samples
    );
    assert!(
        worst_residual < 0.02 * w,
        "packed-branch residual {worst_residual} Pa"
    );
    // The plateau: instantaneous samples (every 0.01 s) of a bed ten diameters or fewer
    // wide that slugs, near U_mf partly defluidized: within 10 % of W (the 5 % check on a
    // long average is the fluidized bed's).
    assert!(
        c.plateau_samples >= 10,
        "{} plateau samples",
        c.plateau_samples
    );
    assert!(
        rel(c.plateau_mean, w).abs() < 0.10,
        "plateau {} Pa, W {w} Pa",
        c.plateau_mean
    );
    c
}

/// The model's own U_mf is Ergun's at the packed bed's void fraction (the drag law is
/// Ergun's below eps 0.8): within 5 %, with about 5 cells over the bed's height (dz = 4 mm
/// over a 21 mm bed). 5 %: Ergun's U_mf moves about 9 % per 0.01 of void fraction, and the
/// packed bed's own void fraction is read to a few thousandths (its loose floor and top
/// layers); the fit and the plateau add under 1 %. Measured +0.6 % (1.2 mm beads) and
/// -1.1 % (2 mm); before the drag per half face (docs/models.md) +6 %, from the bed's top
/// cell.
fn assert_ergun_minimum_fluidization(c: &Curve) {
    let e = rel(c.u_mf, c.ergun);
    eprintln!(
        "U_mf {:.4} m/s, Ergun's at eps {:.4}: {:.4} m/s ({:+.2} %)",
        c.u_mf,
        c.eps_packed,
        c.ergun,
        100.0 * e
    );
    assert!(
        e.abs() < 0.05,
        "U_mf {} m/s against Ergun's {} at eps {}: {:+.1} %",
        c.u_mf,
        c.ergun,
        c.eps_packed,
        100.0 * e
    );
}

#[test]
fn fluidization_curve_gives_the_minimum_fluidization_velocity() {
    let _long = LONG_RUN.lock().unwrap_or_else(|e| e.into_inner());
    let c = fluidization_curve(&[]);
    assert_ergun_minimum_fluidization(&c);
    // Tolerance 20 % against Wen & Yu: their correlation reproduces its own data with a
    // standard deviation of about 34 % (Wen & Yu 1966, AIChE J. 12, 610; as quoted by
    // Kunii & Levenspiel 1991), and the correlations of the same form disagree by 25 % at
    // this Archimedes number (Wen & Yu 0.339, Grace 0.378, Chitester et al. 0.424 m/s).
    // Measured +9.4 %, between Grace's and Chitester's: Ergun's at the poured bed's void
    // fraction (0.405).
    let e = rel(c.u_mf, c.wen_yu);
    assert!(
        e.abs() < 0.20,
        "U_mf {} m/s against Wen & Yu {}: {:+.1} %",
        c.u_mf,
        c.wen_yu,
        100.0 * e
    );
}

#[test]
fn fluidization_curve_of_larger_beads_gives_ergun_minimum_fluidization() {
    // The same bed mass of 2 mm beads (432; Ar = 2.9e5, Wen & Yu's U_mf 0.60 m/s), the
    // inlet ramped to 1.2 m/s: cells of 2 diameters, 5 over the bed.
    let c = fluidization_curve(&[
        "particles.0.diameter=0.002".to_string(),
        "particles.0.count=432".to_string(),
        "fluid.boundaries.z_min.function.to=1.2".to_string(),
    ]);
    assert_ergun_minimum_fluidization(&c);
}
