//! Hard cases that must stay numerically stable, each built here as a small scene and run
//! through the engine as `fluidize run` runs it. Each asserts what applies of:
//!
//! - no NaN or infinity (the run completes: the engine stops any run with a non-finite
//!   value; every time-series value and every check is finite);
//! - bounded kinetic energy, with a bound derived from the case in the test (potential
//!   energy released, buoyant energy, drag work limited by the fluid's speed);
//! - particle volume conserved in the void fraction: sum (1 - eps) V_cell + clamped +
//!   outside = sum V_p at every coupling step (summary `checks.volume_imbalance_max`);
//! - the momentum exchange balanced: the force the exchange fields put on the fluid equals
//!   minus the drag and handed-over forces on the particles at every step
//!   (`checks.exchange_imbalance_max`);
//! - the void fraction within [coupling.min_void_fraction, 1].
//!
//! Both balances are the same numbers summed in a different order, so they hold to
//! round-off: [`BALANCE`] (1e-9) is far above double round-off over ~1e4 terms (1e-12) and
//! far below any real loss (one particle of hundreds is 1e-3).
//!
//! The last tests run a deliberately unstable scene (a DEM step 3x the stable limit, the
//! plan's refusal overridden with `dem.allow_unstable_step`) and check the diagnosis,
//! the exit code, and the output and checkpoint kept.

use fluidize::engine::{self, RunOptions};
use fluidize::output::checkpoint::Checkpoint;
use fluidize::output::csv::read_columns;
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use fluidize::scene;
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

const G: f64 = 9.81;
/// Relative tolerance of the volume and momentum balances (module doc).
const BALANCE: f64 = 1e-9;

/// Writes `toml` as a scene file in a fresh temporary directory and plans it.
fn plan_of(toml: &str) -> (tempfile::TempDir, Result<Plan, String>) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, toml).unwrap();
    let plan = scene::load(&path, &[])
        .map_err(|e| e.to_string())
        .and_then(|s| Plan::new(&s).map_err(|e| e.to_string()));
    (dir, plan)
}

struct Ran {
    dir: tempfile::TempDir,
    plan: Plan,
    result: Result<Summary, String>,
}

impl Ran {
    fn out(&self) -> std::path::PathBuf {
        self.dir.path().join("out")
    }
    fn summary(&self) -> &Summary {
        match &self.result {
            Ok(s) => s,
            Err(e) => panic!("{}: the run failed: {e}", self.plan.name),
        }
    }
}

fn run(toml: &str) -> Ran {
    let (dir, plan) = plan_of(toml);
    let plan = plan.unwrap_or_else(|e| panic!("plan: {e}"));
    let opts = RunOptions {
        out_dir: dir.path().join("out"),
        quiet: true,
        ..Default::default()
    };
    let result = engine::run(&plan, &opts).map_err(|e| e.to_string());
    Ran { dir, plan, result }
}

/// Sum over particles of m g (z - r - z_min): the most potential energy a fall to the floor
/// releases.
fn fall_energy(plan: &Plan) -> f64 {
    let p = &plan.initial;
    (0..p.len())
        .map(|i| {
            let m = plan.materials.density[p.material[i] as usize] * 4.0 / 3.0
                * PI
                * p.radius[i].powi(3);
            m * G * (p.position[i][2] - p.radius[i] - plan.domain_min[2])
        })
        .sum()
}

fn masses(plan: &Plan) -> Vec<f64> {
    let p = &plan.initial;
    (0..p.len())
        .map(|i| {
            plan.materials.density[p.material[i] as usize] * 4.0 / 3.0 * PI * p.radius[i].powi(3)
        })
        .collect()
}

fn initial_kinetic_energy(plan: &Plan) -> f64 {
    let m = masses(plan);
    (0..m.len())
        .map(|i| {
            let v = plan.initial.velocity[i];
            0.5 * m[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        })
        .sum()
}

/// Kinetic energy bound of particles dragged by a fluid whose interstitial speed is at most
/// `u_max / eps_min` and that may also fall the whole domain height: each particle's speed
/// is at most u_max / eps_min + sqrt(2 g H); the factor 7/5 allows rotation (a rolling
/// sphere holds 2/5 of its translational energy in spin).
fn fluid_driven_energy(plan: &Plan, u_max: f64) -> f64 {
    let eps_min = plan.coupling.as_ref().unwrap().min_void_fraction;
    let h = plan.domain_max[2] - plan.domain_min[2];
    let v = u_max / eps_min + (2.0 * G * h).sqrt();
    1.4 * masses(plan).iter().map(|m| 0.5 * m * v * v).sum::<f64>()
}

/// The assertions of the module doc; `ke_bound` None for a scene without particles.
fn assert_stable(r: &Ran, ke_bound: Option<f64>) {
    let s = r.summary();
    let name = &r.plan.name;
    assert_eq!(s.status, "completed", "{name}");
    let c = &s.checks;
    assert!(c.steps > 0, "{name}: nothing was checked");
    // No NaN or infinity anywhere in the time series.
    let (names, columns) = read_columns(&r.out().join(engine::TIME_SERIES_FILE)).unwrap();
    assert!(columns[0].len() > 2, "{name}: {} rows", columns[0].len());
    let one_layer = r
        .plan
        .fluid
        .as_ref()
        .is_some_and(|f| f.config.grid.cells[2] < 2);
    for (col, values) in names.iter().zip(&columns) {
        // z0/vz0 are NaN once particle 0 is gone, mean_height without particles, the
        // pressure drop over a single cell layer.
        if matches!(col.as_str(), "z0" | "vz0" | "mean_height")
            || (one_layer && col == "pressure_drop")
        {
            continue;
        }
        for v in values {
            assert!(v.is_finite(), "{name}: {col} = {v}");
        }
    }
    if let Some(bound) = ke_bound {
        assert!(
            c.kinetic_energy_max.is_finite() && c.kinetic_energy_max <= bound,
            "{name}: kinetic energy {:e} J beyond the bound {bound:e} J",
            c.kinetic_energy_max
        );
        assert!(
            c.particle_speed_max <= r.plan.stability.speed.value,
            "{name}"
        );
    }
    let Some(coupling) = &r.plan.coupling else {
        return;
    };
    if r.plan.initial.is_empty() {
        return;
    }
    let eps_min = coupling.min_void_fraction;
    assert!(
        c.void_fraction_min >= eps_min - 1e-12 && c.void_fraction_max <= 1.0 + 1e-12,
        "{name}: void fraction in [{}, {}], expected within [{eps_min}, 1]",
        c.void_fraction_min,
        c.void_fraction_max
    );
    assert!(
        c.volume_imbalance_max <= BALANCE,
        "{name}: particle volume not conserved in the void fraction: worst {:e}",
        c.volume_imbalance_max
    );
    if coupling.two_way {
        assert!(
            c.exchange_imbalance_max <= BALANCE,
            "{name}: momentum exchange unbalanced: worst {:e}",
            c.exchange_imbalance_max
        );
    }
}

// ---------------------------------------------------------------------------------------
// The hard cases.

/// Aluminium (E = 71 GPa) spheres thrown at the floor at 1 m/s with the automatic step.
#[test]
fn stiff_aluminium_spheres_with_the_automatic_step() {
    let r = run(r#"
[scene]
name = "stiff_aluminium"
duration = 0.02
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.03]
[materials.aluminium]
density = 2700.0
youngs_modulus = 71e9
poisson_ratio = 0.33
restitution = 0.8
friction = 0.3
[[particles]]
material = "aluminium"
count = 27
diameter = 0.004
placement = "lattice"
region = { min = [0.002, 0.002, 0.004], max = [0.018, 0.018, 0.020] }
velocity = [0.0, 0.0, -1.0]
[output]
interval = 1e-4
"#);
    // The automatic step is 0.1 of the Rayleigh time, ~2e-7 s for these spheres.
    assert!((r.plan.dem.fraction_of_limit - 0.1).abs() < 1e-12);
    assert!(r.plan.dem.dt < 3e-7, "dt = {}", r.plan.dem.dt);
    // Dissipative contacts: never more than the initial energy plus the fall.
    let bound = initial_kinetic_energy(&r.plan) + fall_energy(&r.plan);
    assert_stable(&r, Some(bound));
    // They did reach the floor and bounce (the case is not trivially at rest): particle 0,
    // thrown down at 1 m/s, moves up later (its contacts last ~10 us, between samples).
    let (names, columns) = read_columns(&r.out().join(engine::TIME_SERIES_FILE)).unwrap();
    let vz0 = &columns[names.iter().position(|c| c == "vz0").unwrap()];
    assert!(vz0.iter().any(|v| *v > 0.1), "{vz0:?}");
}

/// 64 frictional sand spheres in a simple cubic stack (which must collapse) under a layer of
/// 16 spheres forty times as dense.
#[test]
fn dense_frictional_packing_under_load() {
    let r = run(r#"
[scene]
name = "loaded_packing"
duration = 0.1
metrics = ["kinetic_energy", "bed_height"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.0097, 0.0097, 0.03]
[materials.sand]
density = 2500.0
youngs_modulus = 5e7
poisson_ratio = 0.3
restitution = 0.5
friction = 0.5
[materials.weight]
density = 100000.0
youngs_modulus = 5e7
poisson_ratio = 0.3
restitution = 0.5
friction = 0.5
[[particles]]
material = "sand"
count = 64
diameter = 0.0024
placement = "lattice"
region = { min = [0.0, 0.0, 0.0], max = [0.0097, 0.0097, 0.0097] }
[[particles]]
material = "weight"
count = 16
diameter = 0.0024
placement = "lattice"
region = { min = [0.0, 0.0, 0.0098], max = [0.0097, 0.0097, 0.0123] }
[output]
interval = 5e-4
"#);
    assert_eq!(r.plan.initial.len(), 80);
    assert_stable(&r, Some(fall_energy(&r.plan)));
    // The stack holds together: the bed stays below its initial top.
    let h = r.summary().metrics["bed_height"];
    assert!(h > 0.005 && h < 0.0123, "bed height {h}");
}

/// A steel sphere (rho_p / rho = 6500) falling through air onto the floor.
#[test]
fn heavy_particle_in_a_light_gas() {
    let r = run(r#"
[scene]
name = "steel_in_air"
duration = 0.12
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.05]
[materials.steel]
density = 7800.0
youngs_modulus = 2e11
poisson_ratio = 0.3
restitution = 0.7
[[particles]]
material = "steel"
count = 1
diameter = 0.002
placement = "lattice"
region = { min = [0.004, 0.004, 0.039], max = [0.006, 0.006, 0.041] }
[fluid]
density = 1.2
viscosity = 1.8e-5
cells = [2, 2, 10]
[coupling]
drag = "schiller_naumann"
void_fraction = "divided"
[output]
interval = 0.002
"#);
    // Drag only takes energy from a particle falling through a gas at rest.
    assert_stable(&r, Some(fall_energy(&r.plan)));
}

/// A sphere half as dense as water rising under buoyancy with the virtual mass.
#[test]
fn light_particle_in_water_with_virtual_mass() {
    let r = run(r#"
[scene]
name = "light_in_water"
duration = 0.3
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.015, 0.015, 0.06]
[materials.plastic]
density = 500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
[[particles]]
material = "plastic"
count = 1
diameter = 0.003
placement = "lattice"
region = { min = [0.0055, 0.0055, 0.008], max = [0.0095, 0.0095, 0.012] }
[fluid]
density = 1000.0
viscosity = 1e-3
cells = [2, 2, 8]
[coupling]
drag = "schiller_naumann"
void_fraction = "divided"
forces = ["pressure_gradient", "virtual_mass"]
[output]
interval = 0.003
"#);
    assert!(r
        .plan
        .effects
        .contains(&fluidize::plan::Effect::VirtualMassForce));
    // The buoyant energy of a rise to the lid: (rho - rho_p) V g (z_max - r - z0); drag
    // only dissipates it.
    let p = &r.plan.initial;
    let v = 4.0 / 3.0 * PI * p.radius[0].powi(3);
    let bound = (1000.0 - 500.0) * v * G * (r.plan.domain_max[2] - p.radius[0] - p.position[0][2]);
    assert_stable(&r, Some(bound));
    // It did rise (the light particle is not held).
    let (names, columns) = read_columns(&r.out().join(engine::TIME_SERIES_FILE)).unwrap();
    let z = names.iter().position(|c| c == "z0").unwrap();
    assert!(*columns[z].last().unwrap() > p.position[0][2] + 0.01);
}

/// 100 um glass beads in a glycerol-like liquid: response time rho_p d^2 / (18 mu) = 1.4 us,
/// a third of the DEM step and 1/300 of the CFD step (coupling.interval = 100).
const TINY: &str = r#"
[scene]
name = "tiny_particles"
duration = 0.02
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.001, 0.001, 0.002]
[materials.glass]
density = 2500.0
youngs_modulus = 1e5
poisson_ratio = 0.3
restitution = 0.5
[[particles]]
material = "glass"
count = 190
diameter = 1e-4
[fluid]
density = 1260.0
viscosity = 1.41
cells = [2, 2, 4]
[coupling]
drag = "gidaspow"
void_fraction = "divided"
interval = 100
[output]
interval = 0.001
"#;

#[test]
fn tiny_particles_with_implicit_drag_stay_stable() {
    let r = run(TINY);
    let tau = 2500.0 * 1e-8 / (18.0 * 1.41);
    let fplan = r.plan.fluid.as_ref().unwrap();
    assert!(
        r.plan.dem.dt > 2.0 * tau,
        "the DEM step {} must exceed 2 tau",
        r.plan.dem.dt
    );
    assert!(fplan.dt > 100.0 * tau);
    assert_stable(&r, Some(fall_energy(&r.plan)));
    // Stokes settling v_t = tau g (1 - rho / rho_p): the drag laws tend to Stokes as Re -> 0
    // and hinder settling when eps < 1, so no particle's slip exceeds v_t; the fluid's
    // return flow in the closed box is phi / (1 - phi) v_t, ~5 %: 10 % in all.
    let v_t = tau * G * (1.0 - 1260.0 / 2500.0);
    let v = r.summary().checks.particle_speed_max;
    assert!(
        v <= 1.1 * v_t,
        "particle speed {v:e} m/s, Stokes {v_t:e} m/s"
    );
}

#[test]
fn tiny_particles_refuse_an_explicit_exchange() {
    let toml = TINY.replace(
        "interval = 100\n",
        "interval = 100\nexchange = \"explicit\"\n",
    );
    let (_dir, plan) = plan_of(&toml);
    let e = plan.expect_err("the plan must refuse the explicit exchange");
    assert!(
        e.contains("coupling.exchange") && e.contains("diverges") && e.contains("implicit"),
        "{e}"
    );
}

/// Spheres of 4 mm in cells of 2.2 mm with the divided void fraction and a minimum void
/// fraction of 0.5: unsmoothed, cells inside a sphere clamp and the loss is reported;
/// smoothed over one diameter, the same bed needs no clamp.
fn larger_than_cells(smoothing: f64) -> String {
    format!(
        r#"
[scene]
name = "larger_than_cells"
duration = 0.05
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.013, 0.013, 0.026]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
friction = 0.3
[[particles]]
material = "glass"
count = 27
diameter = 0.004
placement = "lattice"
region = {{ min = [0.0, 0.0, 0.0], max = [0.013, 0.013, 0.013] }}
[fluid]
density = 1.2
viscosity = 1.8e-5
cells = [6, 6, 12]
[coupling]
void_fraction = "divided"
smoothing_length = {smoothing}
min_void_fraction = 0.5
[output]
interval = 0.001
"#
    )
}

#[test]
fn particles_larger_than_cells() {
    let r = run(&larger_than_cells(0.0));
    assert_eq!(r.plan.initial.len(), 27);
    assert!(r
        .plan
        .warnings
        .iter()
        .any(|w| w.contains("particle diameters")));
    assert_stable(&r, Some(fall_energy(&r.plan)));
    let s = r.summary();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("particle volume lost to clamping")),
        "the clamp loss must be reported: {:?}",
        s.warnings
    );
    assert_eq!(s.checks.void_fraction_min, 0.5);

    let r = run(&larger_than_cells(0.004));
    assert_stable(&r, Some(fall_energy(&r.plan)));
    let s = r.summary();
    assert!(s.checks.void_fraction_min > 0.5, "{:?}", s.checks);
    assert!(!s.warnings.iter().any(|w| w.contains("clamping")));
}

/// A bed of 1.2 mm beads in air under U0 / Umf = 2.64 + 2.14 sin(2 pi 5 t), Umf = 0.339 m/s
/// (Wen & Yu, as cases/fluidized_bed.toml): the inflow falls to 0.5 Umf each cycle.
fn bed(name: &str, inlet_function: &str, duration: f64) -> String {
    format!(
        r#"
[scene]
name = "{name}"
duration = {duration}
metrics = ["kinetic_energy", "pressure_drop"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.06]
[materials.beads]
density = 1000.0
youngs_modulus = 5e6
poisson_ratio = 0.3
restitution = 0.9
friction = 0.3
[[particles]]
material = "beads"
count = 300
diameter = 0.0012
region = {{ min = [0.0, 0.0, 0.0], max = [0.01, 0.01, 0.015] }}
seed = 5
[fluid]
density = 1.2
viscosity = 1.8e-5
cells = [4, 4, 24]
boundaries = {{ z_min = {{ type = "velocity_inlet", velocity = [0.0, 0.0, 0.339], function = {inlet_function} }}, z_max = {{ type = "pressure_outlet" }} }}
[coupling]
drag = "gidaspow"
void_fraction = "divided"
[output]
interval = 0.002
"#
    )
}

#[test]
fn pulsed_inflow_that_defluidizes_each_cycle() {
    let r = run(&bed(
        "pulsed_bed",
        r#"{ type = "pulsed", a = 2.64, b = 2.14, frequency = 5.0 }"#,
        0.2,
    ));
    // The inflow's range: 0.5 Umf (de-fluidized) to 4.78 Umf.
    let u_max = (2.64 + 2.14) * 0.339;
    assert!((r.plan.fluid.as_ref().unwrap().reference_speed - u_max).abs() < 1e-9);
    assert_stable(&r, Some(fluid_driven_energy(&r.plan, u_max)));
    // It does de-fluidize: thrown up at high inflow (the pressure drop falls far below the
    // bed's weight while it is airborne), it collapses at low inflow (the pressure drop climbs
    // back past the weight as it packs, the kinetic energy falls a hundredfold from its peak).
    let (names, columns) = read_columns(&r.out().join(engine::TIME_SERIES_FILE)).unwrap();
    let col = |name: &str| &columns[names.iter().position(|c| c == name).unwrap()];
    let weight = masses(&r.plan).iter().sum::<f64>() * G / 1e-4;
    let (dp, ke) = (col("pressure_drop"), col("kinetic_energy"));
    let dp_max = dp.iter().cloned().fold(f64::MIN, f64::max);
    let dp_min = dp.iter().cloned().fold(f64::MAX, f64::min);
    let ke_max = ke.iter().cloned().fold(0.0, f64::max);
    assert!(
        dp_max > weight && dp_min < 0.25 * weight,
        "{dp_min} .. {dp_max}, weight {weight}"
    );
    assert!(*ke.last().unwrap() < 0.05 * ke_max, "{ke:?}");
}

#[test]
fn sudden_inflow_step() {
    // At rest for 20 ms, then 3 Umf within 0.1 ms (less than one CFD step).
    let r = run(&bed(
        "inflow_step",
        r#"{ type = "table", points = [[0.0, 0.0], [0.02, 0.0], [0.0201, 3.0]] }"#,
        0.08,
    ));
    assert_stable(&r, Some(fluid_driven_energy(&r.plan, 3.0 * 0.339)));
}

/// Heavy spheres falling out through the open floor of a box of air.
fn outlet(on_exit: &str) -> String {
    format!(
        r#"
[scene]
name = "outlet"
duration = 0.12
metrics = ["particle_count", "kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.03]
faces = {{ z_min = "open" }}
on_exit = "{on_exit}"
[materials.steel]
density = 7800.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
[[particles]]
material = "steel"
count = 20
diameter = 0.002
region = {{ min = [0.0, 0.0, 0.015], max = [0.01, 0.01, 0.025] }}
[fluid]
density = 1.2
viscosity = 1.8e-5
cells = [4, 4, 12]
[coupling]
drag = "schiller_naumann"
void_fraction = "centre"
[output]
interval = 0.002
"#
    )
}

#[test]
fn particles_leaving_through_an_outlet_are_removed_and_counted() {
    let r = run(&outlet("remove"));
    let s = r.summary();
    assert_eq!(s.removed_particles, 20, "{:?}", s.warnings);
    assert_eq!(s.metrics["particle_count"], 0.0);
    // Falling: at most the fall to the open floor (drag only dissipates).
    assert_stable(&r, Some(fall_energy(&r.plan)));
}

#[test]
fn particles_leaving_through_an_outlet_stop_the_run_when_the_scene_says_error() {
    let r = run(&outlet("error"));
    let e = r.result.as_ref().expect_err("the run must stop");
    assert!(e.contains("left the domain") && e.contains("z_min"), "{e}");
    let s = Summary::read(&r.out().join(engine::SUMMARY_FILE)).unwrap();
    assert_eq!(s.status, "failed");
    let f = s.failure.expect("a diagnosis");
    assert_eq!(f.kind, "left_domain");
    let p = f.particle.expect("the particle");
    assert!(p.position[2].unwrap() < 0.0);
    // A bad word names the valid ones.
    let (_d, plan) = plan_of(&outlet("vanish"));
    let e = plan.err().unwrap();
    assert!(
        e.contains("vanish") && e.contains("remove") && e.contains("error"),
        "{e}"
    );
}

#[test]
fn a_fluid_scene_with_no_particles() {
    let r = run(r#"
[scene]
name = "no_particles"
duration = 0.5
gravity = [0.0, 0.0, 0.0]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.01, 0.001]
faces = { z_min = "periodic", z_max = "periodic" }
[fluid]
density = 1.0
viscosity = 1e-4
cells = [30, 10, 1]
time_step = 2e-3
boundaries = { x_min = { type = "velocity_inlet", velocity = [0.1, 0.0, 0.0] }, x_max = { type = "pressure_outlet" } }
[output]
interval = 0.01
"#);
    assert_stable(&r, None);
    // Developing channel flow: the centreline tends to 1.5 U (Poiseuille) from below; 2 U
    // leaves room for the entrance overshoot, far below the run's bound of 10 U.
    let u = r.summary().checks.fluid_speed_max;
    assert!(u.is_finite() && u <= 2.0 * 0.1, "fluid speed {u}");
}

#[test]
fn all_particles_in_one_cell() {
    let r = run(r#"
[scene]
name = "one_cell"
duration = 0.05
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.0084, 0.0084, 0.0084]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
friction = 0.3
[[particles]]
material = "glass"
count = 64
diameter = 0.0005
placement = "lattice"
region = { min = [0.0, 0.0, 0.0], max = [0.00205, 0.00205, 0.00205] }
[fluid]
density = 1.2
viscosity = 1.8e-5
cells = [4, 4, 4]
[coupling]
void_fraction = "centre"
[output]
interval = 0.001
"#);
    assert_eq!(r.plan.initial.len(), 64);
    assert_stable(&r, Some(fall_energy(&r.plan)));
    // At the start all 64 sit in cell (0, 0, 0) (2.1 mm cells): eps = 1 - 64 V_p / V_cell
    // there; the run's smallest void fraction is that one or lower, never above.
    let v_p = PI / 6.0 * 0.0005f64.powi(3);
    let eps0 = 1.0 - 64.0 * v_p / 0.0021f64.powi(3);
    let c = &r.summary().checks;
    assert!(
        c.void_fraction_min <= eps0 + 1e-12,
        "{} > {eps0}",
        c.void_fraction_min
    );
    assert_eq!(c.void_fraction_max, 1.0);
}

// ---------------------------------------------------------------------------------------
// A deliberately unstable run.

/// 27 spheres dropped onto the floor with a DEM step three times the stable limit.
fn unstable(fluid: bool) -> String {
    let mut s = String::from(
        r#"
[scene]
name = "unstable"
duration = 0.2
metrics = ["kinetic_energy"]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.02]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.9
[[particles]]
material = "glass"
count = 27
diameter = 0.002
placement = "lattice"
region = { min = [0.002, 0.002, 0.0], max = [0.0081, 0.0081, 0.0061] }
[dem]
time_step = 2.6e-4
allow_unstable_step = true
[output]
interval = 0.002
"#,
    );
    if fluid {
        // Sampled every CFD step of two DEM steps, so that rows are written before it fails.
        s = s.replace("interval = 0.002", "interval = 5.2e-4");
        s.push_str(
            "[fluid]\ndensity = 1.2\nviscosity = 1.8e-5\ncells = [2, 2, 4]\n[coupling]\nvoid_fraction = \"centre\"\ninterval = 2\n",
        );
    }
    s
}

fn assert_diagnosed(r: &Ran) -> Summary {
    let e = r.result.as_ref().expect_err("the unstable run must stop");
    assert!(e.contains("lower dem.time_step"), "{e}");
    let s = Summary::read(&r.out().join(engine::SUMMARY_FILE)).unwrap();
    assert_eq!(s.status, "failed");
    let f = s.failure.clone().expect("a diagnosis");
    assert!(
        ["speed_bound", "overlap", "non_finite"].contains(&f.kind.as_str()),
        "{f:?}"
    );
    assert!(f.time > 0.0 && f.time < 0.2, "{f:?}");
    let p = f.particle.as_ref().expect("the particle");
    assert!(p.id < 27);
    let limit = f.limit.as_ref().expect("the broken limit");
    assert!(
        limit.value.is_finite() && limit.observed > limit.value,
        "{limit:?}"
    );
    assert!(f.advice.contains("dem.time_step"));
    // The output so far is kept.
    let (_, columns) = read_columns(&r.out().join(engine::TIME_SERIES_FILE)).unwrap();
    assert!(!columns[0].is_empty());
    s
}

#[test]
fn an_unstable_dem_run_stops_with_a_diagnosis_and_a_restartable_checkpoint() {
    let r = run(&unstable(false));
    assert!(r
        .plan
        .warnings
        .iter()
        .any(|w| w.contains("allow_unstable_step")));
    let s = assert_diagnosed(&r);
    let f = s.failure.unwrap();
    assert_eq!(f.checkpoint.as_deref(), Some(engine::CHECKPOINT_FILE));
    let cp = Checkpoint::read(&r.out().join(engine::CHECKPOINT_FILE)).unwrap();
    // The last good sample: every velocity within the bound.
    let v = cp.get_vec3("dem.velocity").unwrap();
    assert_eq!(v.len(), 27);
    let bound = r.plan.stability.speed.value;
    assert!(v.iter().all(|v| v.iter().all(|c| c.is_finite())
        && (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() <= bound));
    // What the advice says works: continued from that checkpoint with a stable step, the
    // run completes.
    let scene = scene::load(
        &r.dir.path().join("scene.toml"),
        &[
            "dem.time_step=8e-6".to_string(),
            "dem.allow_unstable_step=false".to_string(),
        ],
    )
    .unwrap();
    let plan = Plan::new(&scene).unwrap();
    let opts = RunOptions {
        out_dir: r.out(),
        quiet: true,
        restart: Some(r.out().join(engine::CHECKPOINT_FILE)),
        ..Default::default()
    };
    let s = engine::run(&plan, &opts).expect("the restarted run completes");
    assert_eq!(s.status, "completed");
    assert!((s.sim_time_s - 0.2).abs() < 1e-9, "{}", s.sim_time_s);
}

#[test]
fn an_unstable_coupled_run_keeps_the_particles_and_the_fluid() {
    let r = run(&unstable(true));
    let s = assert_diagnosed(&r);
    let f = s.failure.unwrap();
    assert_eq!(f.checkpoint.as_deref(), Some("failure_checkpoint.bin"));
    assert!(f.checkpoint_contents.unwrap().contains("for inspection"));
    let cp = Checkpoint::read(&r.out().join("failure_checkpoint.bin")).unwrap();
    assert_eq!(cp.get_vec3("state.position").unwrap().len(), 27);
    assert_eq!(cp.get_f64("fluid.pressure").unwrap().len(), 16);
    assert_eq!(cp.get_f64("coupling.void_fraction").unwrap().len(), 16);
}

#[test]
fn the_command_line_exits_1_with_the_diagnosis_and_check_lists_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unstable.toml");
    std::fs::write(&path, unstable(false)).unwrap();
    let bin = env!("CARGO_BIN_EXE_fluidize");
    let out = Command::new(bin)
        .args(["run", "--quiet", "--out"])
        .arg(dir.path().join("out"))
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("particle") && err.contains("lower dem.time_step"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let check = Command::new(bin).arg("check").arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&check.stdout);
    assert!(
        text.contains("speed bound") && text.contains("sqrt(2 a L)"),
        "{text}"
    );
    assert!(Path::new(&dir.path().join("out").join(engine::SUMMARY_FILE)).exists());
}

/// Plans `toml`, lowers the speed bound to `bound` (a velocity spike relative to it) and runs.
fn run_with_bound(toml: &str, bound: f64) -> Ran {
    let (dir, plan) = plan_of(toml);
    let mut plan = plan.unwrap();
    plan.stability.speed.value = bound;
    let opts = RunOptions {
        out_dir: dir.path().join("out"),
        quiet: true,
        ..Default::default()
    };
    let result = engine::run(&plan, &opts).map_err(|e| e.to_string());
    Ran { dir, plan, result }
}

#[test]
fn the_speed_bound_stops_a_run_at_the_step_it_is_crossed() {
    // One sphere falling from rest: it crosses 0.3 m/s at t = 0.3 / g (no contact before:
    // it starts 5 cm above the floor, which it reaches at 0.1 s).
    let toml = r#"
[scene]
name = "falling"
duration = 0.1
[domain]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.06]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
[[particles]]
material = "glass"
count = 1
diameter = 0.002
placement = "lattice"
region = { min = [0.004, 0.004, 0.05], max = [0.0061, 0.0061, 0.0521] }
"#;
    let r = run_with_bound(toml, 0.3);
    let e = r.result.as_ref().expect_err("the run must stop");
    assert!(e.contains("speed bound") && e.contains("particle 0"), "{e}");
    let s = Summary::read(&r.out().join(engine::SUMMARY_FILE)).unwrap();
    let f = s.failure.unwrap();
    assert_eq!(f.kind, "speed_bound");
    // Detected at the first step beyond it: within one DEM step of 0.3 / g.
    let t = 0.3 / G;
    assert!(
        (f.time - t).abs() <= 1.0001 * r.plan.dem.dt,
        "stopped at {} s, crossing at {t} s",
        f.time
    );
    let limit = f.limit.unwrap();
    assert_eq!(limit.value, 0.3);
    assert!(limit.observed > 0.3 && limit.observed < 0.3 + 1.01 * G * r.plan.dem.dt);
}

#[test]
fn the_fluid_speed_bound_names_the_cell() {
    // The channel of `a_fluid_scene_with_no_particles`, its inflow 0.1 m/s against a bound of
    // 0.05 m/s: the first step stops, naming a cell.
    let toml = r#"
[scene]
name = "fast_fluid"
duration = 0.1
gravity = [0.0, 0.0, 0.0]
[domain]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.01, 0.001]
faces = { z_min = "periodic", z_max = "periodic" }
[fluid]
density = 1.0
viscosity = 1e-4
cells = [30, 10, 1]
time_step = 2e-3
boundaries = { x_min = { type = "velocity_inlet", velocity = [0.1, 0.0, 0.0] }, x_max = { type = "pressure_outlet" } }
"#;
    let r = run_with_bound(toml, 0.05);
    let e = r.result.as_ref().expect_err("the run must stop");
    assert!(e.contains("fluid speed") && e.contains("cell ("), "{e}");
    let s = Summary::read(&r.out().join(engine::SUMMARY_FILE)).unwrap();
    assert_eq!(s.status, "failed");
    let f = s.failure.unwrap();
    assert_eq!(f.kind, "fluid_speed_bound");
    assert!((f.time - 2e-3).abs() < 1e-12);
    let cell = f.cell.unwrap();
    assert!(cell.index < 300 && cell.centre[0] > 0.0 && cell.centre[0] < 0.06);
    assert!(f.advice.contains("fluid.time_step"));
    assert!(r.out().join("failure_checkpoint.bin").exists());
}
