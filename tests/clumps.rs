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
    let sc = scene::from_str(text, Path::new("clumps_test.toml"), &o)
        .unwrap_or_else(|e| panic!("{e}"));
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
    assert!(b1 < 10.0 * wdt1 * wdt1 * turn, "body-frame L off the reference by {b1:e}");
    assert!((b1 / b2).log2() > 1.6, "body-frame error not second order: {b1:e}, {b2:e}");
    assert!(l1 < 1e-10 && l2 < 1e-10, "angular momentum drift {l1:e}, {l2:e}");
    assert!(e1 < wdt1 * wdt1, "energy error {e1:e} above (omega dt)^2 = {:e}", wdt1 * wdt1);
    assert!(e1 > 0.0, "the energy is exactly constant: the rotation did not run?");
    let order = (e1 / e2).log2();
    assert!(
        (1.6..2.4).contains(&order),
        "energy error order {order:.2} (expected 2: {e1:e} at dt, {e2:e} at dt/2)"
    );
}
