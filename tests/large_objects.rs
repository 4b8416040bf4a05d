//! Large bodies among small particles (`[[bodies]]`): validation runs and bad input.
//!
//! - one large sphere settling in a viscous liquid with no bed (volume penalization),
//!   `cases/large_sphere_settling.toml`, against Schiller & Naumann's force balance with
//!   Di Felice's wall factor;
//! - a light and a heavy sphere in a bubbling bed of glass beads
//!   (`cases/large_sphere_light.toml`, `cases/large_sphere_heavy.toml`, fictitious particle
//!   model) scaled down to 20 mm, on a short run: the light one rises, the heavy one sinks;
//! - a fixed sphere in a packed bed: its fluid force rises towards Ergun's impermeable
//!   limit (Darcy flow round an impermeable sphere, 1.5 G V) as d_fic shrinks;
//! - `fluidize check` names each body's model and why; bad bodies get clear errors.
//!
//! The exchange's balance with bodies present and the fixed body's drag against the Ergun
//! drag of its fictitious packing are unit tests of `src/engine/body_coupling.rs`.

use fluidize::engine::{self, RunOptions};
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use fluidize::scene;
use std::path::PathBuf;
use std::process::Command;

fn case(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(format!("{name}.toml"))
}

fn run(name: &str, overrides: &[String]) -> Summary {
    let scene = scene::load(&case(name), overrides).unwrap_or_else(|e| panic!("{name}: {e}"));
    let plan = Plan::new(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    let dir = tempfile::tempdir().expect("temporary directory");
    let opts = RunOptions {
        out_dir: dir.path().to_path_buf(),
        quiet: true,
        ..Default::default()
    };
    engine::run(&plan, &opts).unwrap_or_else(|e| panic!("{name} {overrides:?}: {e}"))
}

fn metric(s: &Summary, name: &str) -> f64 {
    let v = s.metrics[name];
    assert!(v.is_finite(), "{}: {name} = {v}", s.case);
    v
}

/// Schiller & Naumann's terminal velocity, by bisection on
/// (rho_s - rho) g V = 3 pi mu d v (1 + 0.15 Re^0.687).
fn schiller_naumann(rho_s: f64, rho: f64, mu: f64, d: f64, g: f64) -> f64 {
    let weight = (rho_s - rho) * g * std::f64::consts::PI / 6.0 * d.powi(3);
    let f = |v: f64| {
        let re = rho * v * d / mu;
        3.0 * std::f64::consts::PI * mu * d * v * (1.0 + 0.15 * re.powf(0.687)) - weight
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn penalized_sphere_settles_at_the_wall_corrected_schiller_naumann_speed() {
    let s = run("large_sphere_settling", &[]);
    let v = metric(&s, "terminal_velocity");
    let (rho_s, rho, mu, d, wide) = (1500.0, 1000.0, 0.1, 0.01, 0.06);
    let v_sn = schiller_naumann(rho_s, rho, mu, d, 9.81);
    let re = rho * v_sn * d / mu;
    // Wall factor of Di Felice (Int. J. Multiphase Flow 22, 1996) for a sphere in a tube,
    // lambda = d / D: ((1 - lambda) / (1 - 0.33 lambda))^alpha,
    // alpha = (3.3 + 0.085 Re) / (1 + 0.1 Re); the box's side stands in for D.
    let wall_factor = |lambda: f64| {
        let alpha = (3.3 + 0.085 * re) / (1.0 + 0.1 * re);
        ((1.0 - lambda) / (1.0 - 0.33 * lambda)).powf(alpha)
    };
    let wall = wall_factor(d / wide);
    let reference = v_sn * wall;
    let error = (v - reference) / reference;
    // Tolerance: 12.5 %, the discretisation at 4 cells per diameter. The penalized surface
    // lies at the sphere's radius (coupling/penalized_surface.rs), so the error has no sign
    // of its own: 0.1200 m/s here (+7.3 %), 0.1190 m/s at 6 cells per diameter, 0.9 % apart
    // and 2.7 % above the first-order extrapolation to fine cells, 0.117 m/s
    // (docs/bodies-and-clumps.md, "What resolving the sphere costs"); the rest is the
    // reference's: a tube of the box's side stands in for the square box, whose corners
    // leave the fluid more room.
    assert!(
        error.abs() < 0.125,
        "terminal velocity {v:.4} m/s, Schiller-Naumann {v_sn:.4} x wall factor {wall:.3} = {reference:.4} m/s: error {error:+.3}"
    );
    // The box lies inside the tube through its corners (D = sqrt(2) x its side), and a
    // sphere in a smaller container drags more (Helmholtz's minimum dissipation in Stokes
    // flow; at Re = 14 by the same wall factor), so the converged speed is below that
    // tube's, 0.1206 m/s; 2 % above it allows the 4-cell sphere's discretisation (2.7 %
    // above the extrapolated speed, which is 3 % below that bound).
    let outer = v_sn * wall_factor(d / (wide * std::f64::consts::SQRT_2));
    assert!(
        v < outer * 1.02,
        "{v} m/s faster than the circumscribed tube's {outer} m/s"
    );
}

/// The bed cases scaled down (a 20 mm sphere in 5,460 beads, a 50 x 25 mm box, starting at
/// 30 mm) on a short run: 0.4 s (the inlet ramps up over the first 0.2 s). About a fifth of
/// the shipped 40 mm cases' cost.
fn short() -> Vec<String> {
    [
        "scene.duration=0.4",
        "domain.max=[0.05,0.025,0.15]",
        "particles.0.count=5460",
        "particles.0.region={min=[0,0,0],max=[0.05,0.025,0.065]}",
        "bodies.0.diameter=0.02",
        "bodies.0.position=[0.025,0.0125,0.03]",
        "fluid.cells=[6,3,20]",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn light_sphere_stays_above_heavy_sphere_in_a_bubbling_bed() {
    let light = run("large_sphere_light", &short());
    let heavy = run("large_sphere_heavy", &short());
    let hl = metric(&light, "sphere_height_mean");
    let hh = metric(&heavy, "sphere_height_mean");
    // Both 20 mm spheres start at 30 mm and settle with the loose lattice (to ~22 mm by
    // 0.08 s); the inlet ramps up over the first 0.2 s, and the mean is over the last 0.2 s.
    // The light one (0.75 x the bulk density) then rises towards the bed surface (measured
    // 30.1 mm), the heavy one (1.61 x) stays low (23.1 mm): a gap of over two bead
    // diameters, and the heavy one more than a bead diameter below its start.
    assert!(hl > hh + 0.0046, "light {hl:.4} m, heavy {hh:.4} m");
    assert!(
        hh < 0.03 - 0.0023,
        "heavy sphere at {hh:.4} m (light {hl:.4} m)"
    );
    // The bed is fluidized: the pressure drop carries most of its buoyant weight.
    let dp = metric(&light, "pressure_drop");
    assert!(dp > 400.0, "pressure drop {dp} Pa");
    // Every coupling step balanced to round-off with the body present (stability.rs): the
    // void fraction holds the beads' volume and alpha_fic of the body's (measured 5e-14),
    // the fluid gets minus the force on beads and body (6e-15).
    for s in [&light, &heavy] {
        let c = &s.checks;
        assert!(c.steps > 0);
        assert!(c.volume_imbalance_max < 1e-12, "{c:?}");
        assert!(c.exchange_imbalance_max < 1e-12, "{c:?}");
    }
}

fn fluidize(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .args(args)
        .output()
        .expect("fluidize runs")
}

/// Bodies with a fluid on LIGGGHTS are refused before LIGGGHTS starts (it would drop the
/// fluid torque), on both LIGGGHTS paths, with the reason and what to run instead.
#[test]
fn bodies_with_a_fluid_on_liggghts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let case = case("large_sphere_settling");
    for particles in ["liggghts", "liggghts-files"] {
        let out = fluidize(&[
            "run",
            case.to_str().unwrap(),
            "--quiet",
            "--particles",
            particles,
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{particles}: {err}");
        for part in ["[[bodies]]", "no fluid torque", "--particles native"] {
            assert!(err.contains(part), "{particles}: {err}");
        }
    }
}

#[test]
fn check_names_each_body_model_and_why() {
    let out = fluidize(&["check", case("large_sphere_light").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("body 0 (particle id 0, d = 4.0000e-2 m): model fictitious (d_fic = 1.1500e-3 m, alpha_fic = 0.74); auto: a bed is present"),
        "{text}"
    );
    let out = fluidize(&["check", case("large_sphere_settling").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("model penalization (eta = 1e-5 s); chosen in the scene"),
        "{text}"
    );
    let out = fluidize(&[
        "check",
        case("large_sphere_settling").to_str().unwrap(),
        "--set",
        "bodies.0.model=\"auto\"",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("model penalization (eta = 1e-5 s); auto: no bed particles"),
        "{text}"
    );
}

/// `fluidize check` with overrides: exit 2 and the message's parts on stderr.
fn refused(name: &str, set: &[&str], parts: &[&str]) {
    let path = case(name);
    let mut args = vec!["check", path.to_str().unwrap()];
    for s in set {
        args.push("--set");
        args.push(s);
    }
    let out = fluidize(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{set:?}: {err}");
    for p in parts {
        assert!(err.contains(p), "{set:?}: `{p}` not in: {err}");
    }
}

#[test]
fn bad_bodies_are_refused_with_clear_errors() {
    refused(
        "large_sphere_light",
        &["bodies.0.position=[0.005,0.0225,0.05]"],
        &[
            "key `bodies.0.position` = [0.005, 0.0225, 0.05]",
            "does not fit the domain along x: its centre must be in [0.02, 0.06]",
        ],
    );
    refused(
        "large_sphere_light",
        &["bodies.0.diameter=0.05"],
        &["key `bodies.0.position`", "does not fit the domain along y"],
    );
    refused(
        "large_sphere_light",
        &["bodies.0.alpha_fic=0.8"],
        &["key `bodies.0.alpha_fic` = 0.8", "must be in (0, 0.7405]"],
    );
    refused(
        "large_sphere_light",
        &["bodies.0.d_fic=0.03"],
        &["key `bodies.0.d_fic` = 0.03", "must be in (0, 0.02]"],
    );
    refused(
        "large_sphere_light",
        &["bodies.0.model=\"penalization\""],
        &[
            "key `bodies.0.model`",
            "with a bed use \"fictitious\" or \"big_particle\"",
        ],
    );
    refused(
        "large_sphere_light",
        &["bodies.0.model=\"fictitous\""],
        &["bodies.0.model", "fictitious"],
    );
    refused(
        "large_sphere_light",
        &["bodies.0.material=\"spere\""],
        &[
            "key `bodies.0.material` = \"spere\"",
            "did you mean \"sphere\"?",
        ],
    );
    refused(
        "large_sphere_settling",
        &["bodies.0.model=\"fictitious\""],
        &["key `bodies.0.d_fic` = (missing)", "no bed particles"],
    );
    refused(
        "large_sphere_settling",
        &["bodies.0.eta=0"],
        &["key `bodies.0.eta` = 0", "must be a finite number > 0"],
    );
    refused(
        "large_sphere_settling",
        &["walls=[{type=\"cylinder\",point=[0.03,0.03,0],axis=[0,0,1],radius=0.004}]"],
        &["key `bodies.0.position`", "crosses walls.0"],
    );
    // The body metrics need a body.
    refused(
        "settling_sphere",
        &[r#"scene.metrics=["sphere_fluid_force_z"]"#],
        &[
            "key `scene.metrics` = \"sphere_fluid_force_z\"",
            "needs a [[bodies]] entry and a [fluid]",
        ],
    );
    refused(
        "settling_sphere",
        &[r#"scene.metrics=["sphere_height_mean"]"#],
        &["needs a [[bodies]] entry"],
    );
}

/// A fixed 16 mm sphere (fictitious particle model) in a frozen bed of 1 mm spheres on a
/// simple cubic lattice (eps = 0.4766, Ergun's drag, `centre` void fraction: exactly 8 bed
/// particles per 2 mm cell), a viscous liquid (rho 1000, mu 0.1) through it upward at
/// U = 1 mm/s (Re_p = 0.01: Ergun's viscous term is 99.98 % of its gradient G, i.e. Darcy's
/// law with Ergun's permeability). Periodic sides, the box three diameters wide and high.
///
/// Reference: a sphere of permeability k_in in a porous medium of permeability k in Darcy
/// flow carries the force F = G V 3 kappa / (1 + 2 kappa), kappa = k / k_in (the pressure is
/// harmonic; the problem is Maxwell's sphere in a uniform field), and 1.5 G V when it is
/// impermeable. The fictitious packing (alpha_fic = 0.5234, the bed's own solid fraction)
/// has kappa = (d_p / d_fic)^2, so F rises with kappa as d_fic shrinks, towards Ergun's
/// impermeable limit 1.5 G V (docs/models.md, "Large bodies": the dense, small-d_fic limit is penalization).
///
/// What the test asserts, and why not closer: (1) F rises monotonically as d_fic halves
/// (d_p to d_p / 8); (2) at d_fic = d_p / 8 (kappa = 64, Maxwell: 1.488 G V) F lies between
/// the impermeable sphere's 1.5 G V and that of the sphere grown by half a cell,
/// 1.5 G V (1 + h / D)^3: in the cells the sphere's surface cuts the Sauter mean diameter
/// is dominated by the fictitious particles, so as d_fic shrinks those cells close to the
/// flow as well (the model's own resolution); (3) refining the grid from 8 to 16 cells per
/// diameter brings F closer to 1.5 G V (measured: 1.78 and 1.69 G V). At d_fic = d_p the
/// excluded shell of bed particles around the sphere (those that would overlap it) leaves
/// a more permeable layer: F = 0.87 G V, not 1.
#[test]
fn fixed_sphere_in_a_packed_bed_tends_to_ergun_impermeable_limit() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let s = 1.0001e-3; // the lattice spacing placement = "lattice" uses for 1 mm spheres
    let n = 48;
    let l = n as f64 * s;
    let a = 8.0 * s;
    let c = 0.5 * l;
    let mut csv = String::from("x,y,z,diameter\n");
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = [i, j, k].map(|m| (m as f64 + 0.5) * s);
                if x.iter().map(|q| (q - c) * (q - c)).sum::<f64>() > a * a {
                    csv.push_str(&format!("{:.9e},{:.9e},{:.9e},0.001\n", x[0], x[1], x[2]));
                }
            }
        }
    }
    std::fs::write(dir.path().join("bed.csv"), csv).unwrap();
    let (mu, u, eps, d_p): (f64, f64, f64, f64) = (
        0.1,
        1e-3,
        1.0 - 8.0 * std::f64::consts::PI / 6.0 * 1e-9 / (2.0 * s).powi(3),
        1e-3,
    );
    let g = 150.0 * (1.0 - eps).powi(2) * mu * u / (eps.powi(3) * d_p * d_p)
        + 1.75 * (1.0 - eps) * 1000.0 * u * u / (eps.powi(3) * d_p);
    let volume = 4.0 / 3.0 * std::f64::consts::PI * a.powi(3);
    let force = |d_fic: f64, cells: usize| -> f64 {
        let text = format!(
            r#"[scene]
name = "fixed_sphere_{cells}_{d_fic}"
duration = 0.02
gravity = [0.0, 0.0, 0.0]
metrics = ["sphere_fluid_force_z", "superficial_velocity"]
[domain]
min = [0.0, 0.0, 0.0]
max = [{l:?}, {l:?}, {l:?}]
faces = {{ x_min = "periodic", x_max = "periodic", y_min = "periodic", y_max = "periodic" }}
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
[[bodies]]
material = "glass"
diameter = {:?}
position = [{c:?}, {c:?}, {c:?}]
model = "fictitious"
d_fic = {d_fic:?}
alpha_fic = 0.5234
[[particles]]
material = "glass"
file = "bed.csv"
[dem]
frozen = true
[fluid]
density = 1000.0
viscosity = {mu:?}
cells = [{cells}, {cells}, {cells}]
time_step = 1e-3
boundaries = {{ z_min = {{ type = "velocity_inlet", velocity = [0.0, 0.0, {u:?}] }}, z_max = {{ type = "pressure_outlet" }} }}
[coupling]
drag = "ergun"
void_fraction = "centre"
forces = ["pressure_gradient"]
"#,
            2.0 * a
        );
        let path = dir.path().join(format!("fixed_{cells}_{d_fic}.toml"));
        std::fs::write(&path, text).unwrap();
        let sc = scene::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
        let plan = Plan::new(&sc).unwrap_or_else(|e| panic!("{e}"));
        let out = tempfile::tempdir().expect("temporary directory");
        let opts = RunOptions {
            out_dir: out.path().to_path_buf(),
            quiet: true,
            ..Default::default()
        };
        let sum = engine::run(&plan, &opts).unwrap_or_else(|e| panic!("{e}"));
        metric(&sum, "sphere_fluid_force_z") / (g * volume)
    };
    let coarse: Vec<f64> = [1.0, 0.5, 0.25, 0.125]
        .iter()
        .map(|f| force(f * d_p, 24))
        .collect();
    let fine = force(0.125 * d_p, 48);
    eprintln!(
        "F / (G V): d_fic = d_p .. d_p/8 on 8 cells per diameter {coarse:?}; d_p/8 on 16: {fine}"
    );
    for w in coarse.windows(2) {
        assert!(
            w[1] > w[0],
            "the force must rise as d_fic shrinks: {coarse:?}"
        );
    }
    for (ratio, cells_per_d) in [(coarse[3], 8.0f64), (fine, 16.0)] {
        let grown = 1.5 * (1.0 + 1.0 / cells_per_d).powi(3);
        assert!(
            ratio > 1.5 && ratio < grown,
            "{cells_per_d} cells per diameter: F / (G V) = {ratio}, expected in (1.5, {grown})"
        );
    }
    assert!(
        fine - 1.5 < coarse[3] - 1.5,
        "refining: {} -> {fine}",
        coarse[3]
    );
}
