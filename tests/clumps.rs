//! Rigid clumps of spheres in the native DEM: torque-free rotation of an asymmetric
//! triplet (angular momentum and energy), a clump dropped on a plane coming to rest, members
//! of one clump never in contact with each other, `fluidize check`'s report, and the
//! shortened pipe bed of triplets (`cases/triplets_pipe.toml`).

use fluidize::particles::native::clump::rotate_back;
use fluidize::particles::native::NativeDem;
use fluidize::particles::ParticleSide;
use fluidize::plan::{Effect, Plan};
use fluidize::scene;
use fluidize::vec3;
use std::path::Path;

/// An L-shaped triplet of unequal spheres (4.8, 4.8, 3.6 mm, touching): three distinct
/// principal moments, so its free rotation is a genuine asymmetric-top precession.
const FREE: &str = r#"
[scene]
name = "free_triplet"
duration = 0.1
gravity = [0.0, 0.0, 0.0]
[domain]
min = [-0.05, -0.05, -0.05]
max = [0.05, 0.05, 0.05]
[materials.alu]
density = 2700.0
youngs_modulus = 1e8
poisson_ratio = 0.3
restitution = 0.5
friction = 0.3
[dem]
time_step = 1e-5
[[clumps]]
name = "L"
material = "alu"
members = [
  { offset = [0.0, 0.0, 0.0], diameter = 0.0048 },
  { offset = [0.0048, 0.0, 0.0], diameter = 0.0048 },
  { offset = [0.0, 0.0042, 0.0], diameter = 0.0036 },
]
count = 1
region = { min = [-0.01, -0.01, -0.01], max = [0.01, 0.01, 0.01] }
angular_velocity = [60.0, -40.0, 70.0]
"#;

fn load(text: &str, overrides: &[&str]) -> Plan {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let sc =
        scene::from_str(text, Path::new("clumps_test.toml"), &o).unwrap_or_else(|e| panic!("{e}"));
    Plan::new(&sc).unwrap_or_else(|e| panic!("{e}"))
}

/// Largest relative energy deviation and angular momentum drift of the free triplet over
/// 0.1 s with step `dt`; also checks that the members move rigidly.
fn free_rotation(dt: f64) -> (f64, f64, f64, f64, f64) {
    let dts = format!("dem.time_step={dt}");
    let plan = load(FREE, &[&dts]);
    let mut dem = NativeDem::new(&plan).unwrap();
    let c = dem.clumps().expect("one clump");
    let e0 = c.kinetic_energy();
    let l0 = c.angular_momentum[0];
    let omega = vec3::norm(c.angular_velocity(0));
    let pairs = |d: &NativeDem| -> Vec<f64> {
        let x = &d.state().position;
        let m = &d.clumps().unwrap().members;
        vec![
            vec3::norm(vec3::sub(x[m[0]], x[m[1]])),
            vec3::norm(vec3::sub(x[m[0]], x[m[2]])),
            vec3::norm(vec3::sub(x[m[1]], x[m[2]])),
        ]
    };
    let d0 = pairs(&dem);
    let inertia = c.template_of(0).inertia;
    let mut pi = rotate_back(c.orientation[0], l0);
    let steps = (0.1 / dt).round() as u64;
    let mut worst_e: f64 = 0.0;
    for _ in 0..100 {
        dem.advance(steps / 100).unwrap();
        let c = dem.clumps().unwrap();
        worst_e = worst_e.max((c.kinetic_energy() - e0).abs() / e0);
    }
    // Reference: Euler's equations dpi/dt = pi x (pi / I) in the body frame by RK4 at a
    // twentieth of the step (error ~1e-20, far below the splitting's).
    let euler = |p: [f64; 3]| vec3::cross(p, std::array::from_fn(|a| p[a] / inertia[a]));
    let h = dt / 20.0;
    for _ in 0..steps * 20 {
        let k1 = euler(pi);
        let k2 = euler(vec3::add(pi, vec3::scale(k1, 0.5 * h)));
        let k3 = euler(vec3::add(pi, vec3::scale(k2, 0.5 * h)));
        let k4 = euler(vec3::add(pi, vec3::scale(k3, h)));
        for a in 0..3 {
            pi[a] += h / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a]);
        }
    }
    let c = dem.clumps().unwrap();
    let body = rotate_back(c.orientation[0], c.angular_momentum[0]);
    let body_error = vec3::norm(vec3::sub(body, pi)) / vec3::norm(pi);
    let dl = vec3::norm(vec3::sub(c.angular_momentum[0], l0)) / vec3::norm(l0);
    for (a, b) in pairs(&dem).iter().zip(&d0) {
        // Members are placed from the body each step: distances hold to round-off.
        assert!((a - b).abs() < 1e-12, "member distance {a} vs {b}");
    }
    assert_eq!(dem.diagnostics().active_contacts, 0);
    (worst_e, dl, omega * dt, body_error, omega * 0.1)
}

/// Torque-free precession: the splitting rotates the body exactly about one principal axis
/// per sub-step, so |L| and its direction in space are conserved to round-off (1e-10 over
/// 10^4 steps of ~1e-16 each, with margin); the energy error of a symmetric second-order
/// splitting is bounded (no drift) and of order (omega dt)^2 times an anisotropy factor
/// below 1 (the leading error term is a double commutator of the sub-flows, each bounded by
/// the relative inertia differences, < 1). Halving the step must cut it by about 4. The
/// body-frame angular momentum follows Euler's equations (a fine RK4 reference).
#[test]
fn free_triplet_conserves_angular_momentum_and_energy() {
    let t = std::time::Instant::now();
    let (e1, l1, wdt1, b1, turn) = free_rotation(1e-5);
    let (e2, l2, wdt2, b2, _) = free_rotation(5e-6);
    eprintln!(
        "energy error {e1:.3e} (omega dt {wdt1:.2e}), {e2:.3e} (omega dt {wdt2:.2e}); L drift {l1:.2e}, {l2:.2e}; {:.2} s",
        t.elapsed().as_secs_f64()
    );
    eprintln!("body-frame angular momentum against RK4 of Euler's equations: {b1:.3e}, {b2:.3e} after {turn:.1} rad");
    // Its phase error grows as (omega dt)^2 (omega t): allow 10 times that product.
    assert!(
        b1 < 10.0 * wdt1 * wdt1 * turn,
        "body-frame L off the reference by {b1:e}"
    );
    assert!(
        (b1 / b2).log2() > 1.6,
        "body-frame error not second order: {b1:e}, {b2:e}"
    );
    assert!(
        l1 < 1e-10 && l2 < 1e-10,
        "angular momentum drift {l1:e}, {l2:e}"
    );
    assert!(
        e1 < wdt1 * wdt1,
        "energy error {e1:e} above (omega dt)^2 = {:e}",
        wdt1 * wdt1
    );
    assert!(
        e1 > 0.0,
        "the energy is exactly constant: the rotation did not run?"
    );
    let order = (e1 / e2).log2();
    assert!(
        (1.6..2.4).contains(&order),
        "energy error order {order:.2} (expected 2: {e1:e} at dt, {e2:e} at dt/2)"
    );
}

/// Triplets of touching 4.8 mm spheres in a line-free triangle, dropped on the floor of a
/// box (soft aluminium-like material so that the run is short).
const DROP: &str = r#"
[scene]
name = "drop_triplet"
duration = 0.4
[domain]
min = [-0.02, -0.02, 0.0]
max = [0.02, 0.02, 0.04]
[materials.alu]
density = 2700.0
youngs_modulus = 1e8
poisson_ratio = 0.3
restitution = 0.5
friction = 0.4
[[clumps]]
name = "triplet"
material = "alu"
members = [
  { offset = [0.0, 0.0, 0.0], diameter = 0.0048 },
  { offset = [0.0048, 0.0, 0.0], diameter = 0.0048 },
  { offset = [0.0024, 0.0041569219381653, 0.0], diameter = 0.0048 },
]
count = 1
seed = 3
region = { min = [-0.01, -0.01, 0.008], max = [0.01, 0.01, 0.025] }
"#;

/// A dimer of two touching 10 mm glass spheres, its axis vertical (`orientation =
/// "template"`), falling without gravity onto the floor at 0.1 m/s: the lower member's
/// contact acts through the centre of mass, so the clump bounces as one body of its whole
/// mass. Reference: the linear spring-dashpot's restitution is the set one (0.8) when the
/// damping is designed for the mass that bounces (e = exp(-pi zeta / sqrt(1 - zeta^2)),
/// zeta from the effective mass); damped with one member's mass instead, zeta falls by
/// sqrt 2 and e would be 0.854 (+6.8 %; measured 0.857). Tolerance 1 %: as for a single sphere
/// (tests/dem_validation.rs), velocity Verlet's error with the contact resolved by some
/// tens of steps.
const DIMER_DROP: &str = r#"
[scene]
name = "dimer_bounce"
duration = 0.025
gravity = [0.0, 0.0, 0.0]
[domain]
min = [-0.05, -0.05, 0.0]
max = [0.05, 0.05, 0.1]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.8
[contact]
model = "linear"
[dem]
time_step = "auto"
auto_fraction = 0.05
[[clumps]]
name = "dimer"
material = "glass"
members = [
  { offset = [0.0, 0.0, 0.0], diameter = 0.01 },
  { offset = [0.0, 0.0, 0.01], diameter = 0.01 },
]
orientation = "template"
velocity = [0.0, 0.0, -0.1]
region = { min = [-0.0101, -0.0101, 0.0005], max = [0.0101, 0.0101, 0.0206] }
"#;

#[test]
fn dimer_bounces_with_the_material_restitution() {
    let plan = load(DIMER_DROP, &[]);
    let mut dem = NativeDem::new(&plan).unwrap();
    let c = dem.clumps().unwrap();
    let z0 = c.position[0][2];
    // As written: axis vertical, the lower member 0.5 mm above the floor at the most.
    let lowest = dem
        .state()
        .position
        .iter()
        .map(|x| x[2])
        .fold(f64::INFINITY, f64::min);
    assert!(
        (lowest - 0.005) > 0.0 && lowest - 0.005 < 0.0006,
        "{lowest}"
    );
    assert!((z0 - lowest - 0.005).abs() < 1e-12, "{z0} {lowest}");
    let v_in = c.velocity[0][2];
    dem.advance(plan.dem.steps).unwrap();
    let c = dem.clumps().unwrap();
    let v_out = c.velocity[0][2];
    let e = -v_out / v_in;
    let set = 0.8;
    eprintln!(
        "dimer: e = {e:.5} ({:+.3} % of {set})",
        100.0 * (e / set - 1.0)
    );
    assert!(v_out > 0.0, "still falling: {v_out} m/s");
    assert!((e / set - 1.0).abs() < 0.01, "restitution {e}, set {set}");
    // Through the centre of mass: no spin, no sideways motion.
    assert!(vec3::norm(c.angular_velocity(0)) < 1e-9);
    assert!(c.velocity[0][0].abs() < 1e-12 && c.velocity[0][1].abs() < 1e-12);
}

/// A triplet dropped from ~1.5 cm comes to rest lying flat: the kinetic energy decays to
/// below 1e-6 of the potential energy it fell through, no blow-up, and its centre of mass
/// rests at one member radius above the floor within 1 % (the Hertz overlap under its weight
/// is ~2.6 um, 0.1 % of the radius). The box is widened to 10 cm for this test so that the
/// triplet cannot end propped against a side wall (in the 4 cm box it bounced there and
/// rested on the floor and the wall, tilted: a rest, but not the one this test is about).
#[test]
fn dropped_triplet_comes_to_rest_flat() {
    let plan = load(
        DROP,
        &[
            "domain.min=[-0.05, -0.05, 0.0]",
            "domain.max=[0.05, 0.05, 0.04]",
        ],
    );
    assert!(plan.has(Effect::RigidClumps));
    let mut dem = NativeDem::new(&plan).unwrap();
    let z0 = dem.clumps().unwrap().position[0][2];
    let t = dem.clumps().unwrap().template_of(0).clone();
    let fall = t.mass * 9.81 * (z0 - 0.0024);
    let steps = plan.dem.steps;
    let mut peak: f64 = 0.0;
    for _ in 0..40 {
        dem.advance(steps / 40).unwrap();
        let c = dem.clumps().unwrap();
        let e = c.kinetic_energy();
        assert!(
            e.is_finite() && e < 1.01 * fall,
            "kinetic energy {e:e} J above the fall's {fall:e} J"
        );
        peak = peak.max(e);
    }
    let c = dem.clumps().unwrap();
    let e_end = c.kinetic_energy();
    let z = c.position[0][2];
    eprintln!("fall {fall:.3e} J, peak {peak:.3e} J, end {e_end:.3e} J, z {z:.5e} m");
    assert!(peak > 0.5 * fall, "it never fell: peak {peak:e} J");
    assert!(
        e_end < 1e-6 * fall,
        "still moving: {e_end:e} J of {fall:e} J"
    );
    assert!(
        (z - 0.0024).abs() < 0.01 * 0.0024,
        "centre of mass at {z} m, not lying flat at 0.0024 m"
    );
    // Three members on the floor, none with each other.
    assert_eq!(dem.diagnostics().active_contacts, 3);
}

/// Members of one clump never contact each other: an overlapping triplet (members 10 %
/// into each other) at rest, without gravity, clear of the walls, has no active contact and no elastic energy, and
/// does not move; the same spheres as free particles would be three contacts.
#[test]
fn members_of_one_clump_never_touch() {
    let text = DROP
        .replace("offset = [0.0048, 0.0, 0.0]", "offset = [0.0043, 0.0, 0.0]")
        .replace(
            "offset = [0.0024, 0.0041569219381653, 0.0]",
            "offset = [0.00215, 0.0037239092362730, 0.0]",
        );
    let plan = load(&text, &["scene.gravity=[0.0, 0.0, 0.0]"]);
    assert!(plan.clumps.templates[0].method.starts_with("grid"));
    let mut dem = NativeDem::new(&plan).unwrap();
    let x0 = dem.state().position.clone();
    dem.advance(1000).unwrap();
    let d = dem.diagnostics();
    assert_eq!(d.active_contacts, 0);
    assert_eq!(d.elastic_energy, 0.0);
    assert_eq!(
        dem.state().position,
        x0,
        "the clump moved without any force"
    );
    let r = &plan.initial.radius;
    let x = &plan.initial.position;
    let overlapping = (0..3)
        .flat_map(|i| (i + 1..3).map(move |j| (i, j)))
        .filter(|&(i, j)| vec3::norm(vec3::sub(x[i], x[j])) < r[i] + r[j])
        .count();
    assert_eq!(
        overlapping, 3,
        "the test clump's members should overlap pairwise"
    );
}

/// `fluidize check` lists each clump template (members, mass, inertia, method) and the
/// model its bodies use with the reason.
#[test]
fn check_lists_the_clumps() {
    let plan = load(DROP, &[]);
    let report = plan.report();
    for f in [
        "clump `triplet`: 1 inserted, 3 members",
        "mass 4.6904e-4 kg",
        "principal inertia",
        "exact sphere sum",
        "model: rigid clump (why:",
        "rigid_clumps",
    ] {
        assert!(report.contains(f), "check's report lacks {f:?}:\n{report}");
    }
    // The pipe case: 4 solid corner cells of 25 per layer (60 layers), 12 cut ones.
    let pipe = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/triplets_pipe.toml");
    let sc = scene::load(&pipe, &[]).unwrap_or_else(|e| panic!("{e}"));
    let report = Plan::new(&sc).unwrap_or_else(|e| panic!("{e}")).report();
    assert!(
        report.contains("fluid.solid: 240 solid cells; 720 fluid cells cut by the solid boundary"),
        "{report}"
    );
}

/// The pipe case as it ships (inlet ramped to 0.137 m/s over 1 s, 4 s), against the same
/// bed without flow (0.8 s: settled by 0.5 s). References:
/// - the inlet delivers 0.137 m/s over the pipe's open area: `superficial_velocity` (inflow
///   over the open share of the bottom cells) equals it to round-off;
/// - a fluidized bed's weight is carried by the fluid: the pressure drop averaged over the
///   second half equals the buoyant weight N (rho_p - rho) g V_p over the flow area
///   (`buoyant_weight_per_area`). The slugging bed's pressure drop swings by about half its
///   mean (std ~220-300 Pa); the ~100 samples of timeseries.csv in the window are close to
///   independent (lag-one autocorrelation -0.04), so the test asks for agreement within
///   three standard errors of their mean (measured: 1.9, 547.7 Pa against 588.9 Pa with a
///   standard error of 21.9 Pa), and that the standard error is
///   below 10 % of the weight (so that a bed the fluid does not carry, 25 % short before the
///   pipe's cut cells were closed to the flow, fails);
/// - the bed expands: its mean height is at least 1.2 times the settled one (measured 1.46)
///   and it moves (height spread > 0, at least one plug);
/// - the momentum balance of the bed closes (below).
#[test]
fn triplet_bed_in_the_pipe_fluidizes() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/triplets_pipe.toml");
    let run = |o: Vec<String>| {
        let sc = scene::load(&case, &o).unwrap_or_else(|e| panic!("{e}"));
        let plan = Plan::new(&sc).unwrap_or_else(|e| panic!("{e}"));
        let dir = tempfile::tempdir().expect("temporary directory");
        let opts = fluidize::engine::RunOptions {
            out_dir: dir.path().to_path_buf(),
            quiet: true,
            ..Default::default()
        };
        let s = fluidize::engine::run(&plan, &opts).unwrap_or_else(|e| panic!("{e}"));
        assert!(dir.path().join("bed.csv").exists() && dir.path().join("bed.svg").exists());
        let series = std::fs::read_to_string(dir.path().join("timeseries.csv")).unwrap();
        let mut lines = series.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
        let (t, p) = (col("time"), col("pressure_drop"));
        let half =
            0.5 * plan.fluid.as_ref().unwrap().steps as f64 * plan.fluid.as_ref().unwrap().dt;
        let samples: Vec<f64> = lines
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .filter(|r| r[t] >= half)
            .map(|r| r[p])
            .collect();
        (s.metrics, samples)
    };
    let (still, _) = run(vec![
        "scene.duration=0.8".to_string(),
        "fluid.boundaries.z_min.velocity=[0.0, 0.0, 0.0]".to_string(),
    ]);
    let (flow, samples) = run(Vec::new());
    let weight = flow["buoyant_weight_per_area"];
    let u = flow["superficial_velocity"];
    assert!(
        (u - 0.137).abs() < 1e-9,
        "inflow over the open area: {u} m/s"
    );
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let sd = (samples.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = sd / n.sqrt();
    let dp = flow["pressure_drop"];
    let (h0, h) = (still["bed_height_mean"], flow["bed_height_mean"]);
    eprintln!(
        "pressure drop {dp:.1} Pa (samples: mean {mean:.1}, std {sd:.1}, standard error {se:.1}, n {n}) vs buoyant weight per flow area {weight:.1} Pa; bed {h0:.4} -> {h:.4} m (std {:.2e}); plugs {:.2} of mean length {:.4} m",
        flow["bed_height_std"], flow["plug_count_mean"], flow["plug_length_mean"]
    );
    assert!(n >= 50.0, "{n} samples in the second half");
    assert!(se < 0.1 * weight, "standard error {se} Pa of {weight} Pa");
    assert!(
        (mean - weight).abs() < 3.0 * se,
        "pressure drop {mean} Pa, weight {weight} Pa, standard error {se} Pa"
    );
    assert!(h > 1.2 * h0, "the bed did not expand: {h0} -> {h} m");
    assert!(flow["bed_height_std"] > 0.0 && flow["plug_count_mean"] >= 1.0);
    // The bed's momentum balance, mean over the window: fluid (pressure drop times flow
    // area) + walls (floor and pipe, `wall_support_per_area`) = buoyant weight. What is
    // left is the bed's momentum change over the window and the sampling of the wall force
    // (one DEM step per CFD step), each under 1 Pa: over 8 seeds the balance is
    // -0.6 +- 0.8 Pa of 589 Pa (-0.2 Pa here), so 1 % of the weight allows 7 of its
    // standard deviations. It fails without the transposed smoothing of the pressure
    // gradient the particles see (-19 Pa, -3.3 %: the fluid's -eps grad p and the
    // particles' -V grad p then disagree about where the smoothed solid is).
    let walls = flow["wall_support_per_area"];
    let balance = dp + walls - weight;
    eprintln!(
        "walls carry {walls:.2} Pa (at rest {:.1} Pa): balance {balance:+.2} Pa",
        still["wall_support_per_area"]
    );
    assert!(
        balance.abs() < 0.01 * weight,
        "pressure drop {dp} Pa + wall support {walls} Pa - weight {weight} Pa = {balance} Pa"
    );
    // Without flow the floor carries the bed (and the fluid its buoyancy): the walls hold
    // the buoyant weight, within the same 1 %.
    let rest = still["wall_support_per_area"];
    assert!(
        (rest - weight).abs() < 0.01 * weight,
        "bed at rest: walls carry {rest} Pa of {weight} Pa"
    );
}

/// A run with clumps stopped and restarted from its checkpoint ends bit for bit where the
/// uninterrupted run ends (bodies and members): 20 triplets poured into the box, 0.1 s.
#[test]
fn restarted_clump_run_ends_bit_for_bit() {
    use fluidize::engine::{self, RunOptions, CHECKPOINT_FILE};
    use fluidize::output::checkpoint::Checkpoint;
    let text = DROP
        .replace("count = 1\n", "count = 20\n")
        .replace("min = [-0.01, -0.01, 0.008]", "min = [-0.02, -0.02, 0.0]")
        .replace("max = [0.01, 0.01, 0.025]", "max = [0.02, 0.02, 0.04]");
    let plan = load(&text, &["scene.duration=0.1"]);
    let opts = |dir: &Path| RunOptions {
        out_dir: dir.to_path_buf(),
        quiet: true,
        ..Default::default()
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    engine::run(&plan, &opts(a.path())).expect("uninterrupted run");
    let k = plan.dem.steps / 2 + 7;
    engine::run(
        &plan,
        &RunOptions {
            stop_after_steps: Some(k),
            ..opts(b.path())
        },
    )
    .expect("stopped run");
    let cp_b = b.path().join(CHECKPOINT_FILE);
    engine::run(
        &plan,
        &RunOptions {
            restart: Some(cp_b.clone()),
            ..opts(b.path())
        },
    )
    .expect("restarted run");
    let ca = Checkpoint::read(&a.path().join(CHECKPOINT_FILE)).unwrap();
    let cb = Checkpoint::read(&cp_b).unwrap();
    for name in [
        "clump.position",
        "clump.velocity",
        "clump.orientation",
        "clump.angular_momentum",
        "dem.position",
        "dem.velocity",
    ] {
        let bits = |c: &Checkpoint| -> Vec<u64> {
            c.get_f64(name)
                .unwrap()
                .iter()
                .map(|x| x.to_bits())
                .collect()
        };
        assert_eq!(bits(&ca), bits(&cb), "{name} differs after the restart");
    }
    // The clumps moved (else the test is weak).
    let z: Vec<f64> = ca.get_f64("clump.position").unwrap().to_vec();
    let z0 = &plan.clumps.bodies[0].position;
    assert!((z[2] - z0[2]).abs() > 1e-3);
}
