//! What the contacts of a rigid clump see of its body. Off-centre impacts on a wall: the
//! normal velocity of the contact point restitutes with the material's restitution when the
//! contact is damped with the body's effective mass at that point,
//! 1/m_eff = 1/M + (r x n) . I^-1 (r x n) (Brach 1991; Stronge 2000), not only for a contact
//! through the centre of mass. Rolling resistance (EPSD): a clump of one sphere slides, rolls
//! and slows down as the free sphere does (its body's inertia about the contact point is the
//! sphere's I + m r^2 of Ai et al. 2011).

use fluidize::particles::native::NativeDem;
use fluidize::particles::ParticleSide;
use fluidize::plan::Plan;
use fluidize::scene;
use fluidize::vec3::{self, Vec3};
use std::path::Path;

/// A dimer of two touching 10 mm spheres, its axis 45 degrees from the vertical (as written,
/// `orientation = "template"`), falling without gravity at 0.01 m/s onto the floor: only the
/// lower member touches, off the centre of mass by r sin 45 across the normal.
/// Frictionless, so that the only force is the normal one.
const TILTED_DIMER: &str = r#"
[scene]
name = "tilted_dimer"
duration = 0.3
gravity = [0.0, 0.0, 0.0]
[domain]
min = [-0.05, -0.05, 0.0]
max = [0.05, 0.05, 0.1]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.5
[contact]
model = "linear"
[dem]
time_step = "auto"
auto_fraction = 0.005
[[clumps]]
name = "dimer"
material = "glass"
members = [
  { offset = [0.0, 0.0, 0.0], diameter = 0.01 },
  { offset = [0.0070710678118655, 0.0, 0.0070710678118655], diameter = 0.01 },
]
orientation = "template"
velocity = [0.0, 0.0, -0.01]
region = { min = [-0.012, -0.012, 0.0005], max = [0.012, 0.012, 0.0206] }
"#;

/// A triplet of touching 10 mm spheres turned 30 degrees about y and 40 about x (as
/// written): one member 0.75 radii below the centre of mass, the next 0.77 radii higher, a body-frame inertia tensor with products in
/// the space frame.
const TILTED_TRIPLET_MEMBERS: &str = r#"members = [
  { offset = [0.0, 0.0, 0.0], diameter = 0.01 },
  { offset = [0.0086602540378444, 0.0032139380484327, -0.0038302222155949], diameter = 0.01 },
  { offset = [0.0043301270189222, 0.0082411085059057, 0.0036515928844667], diameter = 0.01 },
]"#;

/// The tilted dimer's scene with the tilted triplet in its place.
fn tilted_triplet() -> String {
    let start = TILTED_DIMER.find("members = [").unwrap();
    let end = start + TILTED_DIMER[start..].find("]\n").unwrap() + 2;
    format!(
        "{}{}\n{}",
        &TILTED_DIMER[..start],
        TILTED_TRIPLET_MEMBERS,
        &TILTED_DIMER[end..]
    )
    .replace("0.0206] }", "0.0222] }")
}

fn load(text: &str, overrides: &[&str]) -> Plan {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let sc = scene::from_str(text, Path::new("clump_contacts.toml"), &o)
        .unwrap_or_else(|e| panic!("{e}"));
    Plan::new(&sc).unwrap_or_else(|e| panic!("{e}"))
}

/// The lowest member's index and the normal (z) velocity of its lowest point, the contact
/// point on the floor: v_z + (omega x r_c)_z, r_c from the centre of mass.
fn contact_point_velocity(dem: &NativeDem) -> (usize, f64) {
    let c = dem.clumps().unwrap();
    let x = &dem.state().position;
    let r = dem.state().radius[0];
    let lowest = (0..x.len())
        .min_by(|a, b| x[*a][2].total_cmp(&x[*b][2]))
        .unwrap();
    let rc: Vec3 = vec3::sub(vec3::sub(x[lowest], c.position[0]), [0.0, 0.0, r]);
    let w = c.angular_velocity(0);
    (lowest, c.velocity[0][2] + vec3::cross(w, rc)[2])
}

/// Runs the clump into the floor and back: the normal velocity of the contact point
/// before the first contact and when it ends, step by step; the number of steps in contact.
/// Asserts that the body turned by under half a degree in contact (rigid-body impact theory
/// takes the configuration as fixed during the impact).
fn bounce(plan: &Plan) -> (f64, f64, u64) {
    let mut dem = NativeDem::new(plan).unwrap();
    let (first, v_in) = contact_point_velocity(&dem);
    assert!(v_in < 0.0, "approaching: {v_in}");
    let mut touched = 0u64;
    for _ in 0..plan.dem.steps {
        dem.advance(1).unwrap();
        let contacts = dem.diagnostics().active_contacts;
        if contacts > 0 {
            assert_eq!(contacts, 1, "only the lowest member touches");
            touched += 1;
        } else if touched > 0 {
            let (lowest, v_out) = contact_point_velocity(&dem);
            assert_eq!(lowest, first, "the same member is still the lowest");
            let c = dem.clumps().unwrap();
            let turn = vec3::norm(c.angular_velocity(0)) * touched as f64 * plan.dem.dt;
            assert!(
                turn < 0.5_f64.to_radians(),
                "turned by {} degrees in contact",
                turn.to_degrees()
            );
            return (v_in, v_out, touched);
        }
    }
    panic!("the contact did not end in {} steps", plan.dem.steps);
}

/// The linear spring-dashpot with the damping of the effective mass: the normal relative
/// velocity at the contact point obeys m_eff x'' = -k x - gamma x' while the body keeps its
/// configuration (the premise of rigid-body impact theory), so its restitution is the set one
/// exactly in continuous time; damped with the body's mass M instead, zeta grows by
/// sqrt(M / m_eff) (M / m_eff = 1.357 for the dimer at 45 degrees: 1/m_eff = (1/2 + 1/(2 * 2.8))
/// / m) and e would be 0.443 instead of 0.5 (-11 %). The impact is slow (0.01 m/s), so that the
/// body turns by 0.1 degrees during the contact. Tolerance 0.5 %: the contact starts and ends
/// between steps, which moves e by up to about 1/N for N steps in contact (seen: 0.7 % at
/// N = 67, 0.1-0.4 % at N = 130-300, with no trend in the sign), and N is about 270 here.
#[test]
fn tilted_dimer_restitutes_at_the_contact_point() {
    let plan = load(TILTED_DIMER, &[]);
    let (v_in, v_out, steps) = bounce(&plan);
    let e = -v_out / v_in;
    eprintln!("tilted dimer (linear): e = {e:.5} at the contact point (set 0.5), {steps} steps in contact");
    assert!(steps >= 200, "contact resolved by {steps} steps only");
    assert!((e / 0.5 - 1.0).abs() < 0.005, "restitution {e}, set 0.5");
}

/// The same for a triplet whose space-frame inertia tensor is not diagonal: the lever arm's
/// cross product meets the full inverse tensor.
#[test]
fn tilted_triplet_restitutes_at_the_contact_point() {
    let text = tilted_triplet();
    let plan = load(&text, &[]);
    let (v_in, v_out, steps) = bounce(&plan);
    let e = -v_out / v_in;
    eprintln!("tilted triplet (linear): e = {e:.5} at the contact point (set 0.5), {steps} steps in contact");
    assert!(steps >= 200, "contact resolved by {steps} steps only");
    assert!((e / 0.5 - 1.0).abs() < 0.005, "restitution {e}, set 0.5");
}

/// Hertz with Tsuji's damping, gamma = 2 sqrt(5/6) beta sqrt(S_n m*): the equation
/// m* x'' = -k x^(3/2) - c sqrt(m*) x^(1/4) x' scales m* out (x = m*^(2/5) X, t = m*^(2/5) T at a
/// given impact speed), so the restitution does not depend on the mass the contact moves, and
/// an off-centre contact damped with its m_eff restitutes as one through the centre of mass:
/// the tilted dimer and the tilted triplet against the same dimer upright. Tolerance 0.5 %:
/// the Hertz contact lasts longer than the linear one here, and the body turns by 0.24
/// (dimer) and 0.32 (triplet) degrees during it, which changes the lever and so m_eff a
/// little (seen: +0.15 % and +0.26 %, the same at half and a quarter of the step).
#[test]
fn tilted_clumps_restitute_like_an_upright_dimer_with_hertz() {
    let hertz = ["contact.model=\"hertz\""];
    let upright_text = TILTED_DIMER.replace(
        "{ offset = [0.0070710678118655, 0.0, 0.0070710678118655], diameter = 0.01 }",
        "{ offset = [0.0, 0.0, 0.01], diameter = 0.01 }",
    );
    let (v_in, v_out, _) = bounce(&load(&upright_text, &hertz));
    let upright = -v_out / v_in;
    for (name, text) in [
        ("dimer", TILTED_DIMER.to_string()),
        ("triplet", tilted_triplet()),
    ] {
        let (v_in, v_out, _) = bounce(&load(&text, &hertz));
        let tilted = -v_out / v_in;
        eprintln!(
            "Hertz: tilted {name} e = {tilted:.5} at the contact point, upright dimer {upright:.5}"
        );
        assert!(
            (tilted / upright - 1.0).abs() < 0.005,
            "tilted {name} {tilted}, upright {upright}"
        );
    }
}

/// A 10 mm steel sphere launched at 0.3 m/s along a floor, friction 0.3, EPSD rolling
/// resistance 0.05 with a damping ratio 0.3 (the damping, C_r = 0.3 * 2 sqrt(I_r k_r), is where
/// the rolling inertia enters): it slides, rolls from 2 v / (7 mu g) = 29 ms on, and the
/// rolling resistance slows it down.
const ROLLING_SPHERE: &str = r#"
[scene]
name = "rolling_sphere"
duration = 0.08
[domain]
min = [-0.1, -0.05, 0.0]
max = [0.1, 0.05, 0.05]
[materials.steel]
density = 7800.0
youngs_modulus = 2e8
poisson_ratio = 0.3
restitution = 0.5
friction = 0.3
rolling_friction = 0.05
[contact]
rolling = "epsd"
rolling_damping = 0.3
[dem]
time_step = 2e-6
"#;

/// The free sphere and a clump of that one sphere from the same place: the same velocity and
/// spin along the way. The clump's contact sees its body's effective mass (r = 0: the sphere's
/// mass, through a different sum) and its rolling inertia about the contact point (I_c by the
/// parallel-axis tensor and its inverse: 7/5 m r^2), so the two differ by round-off, which the
/// contact's stick-slip does not amplify: 1e-9 of the launch speed (seen: 6.5e-15 m/s; with
/// the clump's rolling inertia scaled by 0.3 the two part by 3.6e-3 m/s).
#[test]
fn one_sphere_clump_rolls_like_the_sphere() {
    let free = format!(
        "{ROLLING_SPHERE}[[particles]]\nmaterial = \"steel\"\ncount = 1\ndiameter = 0.01\nplacement = \"lattice\"\nregion = {{ min = [-0.08, -0.0051, 0.0], max = [-0.0699, 0.0051, 0.0101] }}\nvelocity = [0.3, 0.0, 0.0]\n"
    );
    let plan = load(&free, &[]);
    let p = plan.initial.position[0];
    let r = plan.initial.radius[0];
    let clump = format!(
        "{ROLLING_SPHERE}[[clumps]]\nname = \"one\"\nmaterial = \"steel\"\nmembers = [{{ offset = [0.0, 0.0, 0.0], diameter = 0.01 }}]\nvelocity = [0.3, 0.0, 0.0]\nregion = {{ min = [{:e}, {:e}, {:e}], max = [{:e}, {:e}, {:e}] }}\n",
        p[0] - r,
        p[1] - r,
        p[2] - r,
        p[0] + r,
        p[1] + r,
        p[2] + r
    );
    let plan_c = load(&clump, &[]);
    assert!(vec3::norm(vec3::sub(plan_c.initial.position[0], p)) < 1e-15);
    let mut a = NativeDem::new(&plan).unwrap();
    let mut b = NativeDem::new(&plan_c).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..80 {
        a.advance(plan.dem.steps / 80).unwrap();
        b.advance(plan.dem.steps / 80).unwrap();
        let (sa, sb) = (a.state(), b.state());
        let dv = vec3::norm(vec3::sub(sa.velocity[0], sb.velocity[0]));
        let dw = vec3::norm(vec3::sub(sa.angular_velocity[0], sb.angular_velocity[0])) * r;
        worst = worst.max(dv).max(dw);
    }
    let v = a.state().velocity[0][0];
    let w = a.state().angular_velocity[0][1] * r;
    eprintln!(
        "end: v {v:.5} m/s, w r {w:.5} m/s; largest difference clump - sphere {worst:.2e} m/s"
    );
    assert!(
        (v - w).abs() < 1e-3 * v,
        "not rolling at the end: v {v}, w r {w}"
    );
    assert!(
        v < 0.3 * 5.0 / 7.0 * 0.999,
        "the rolling resistance did not slow it: {v}"
    );
    assert!(worst < 1e-9 * 0.3, "clump and sphere differ by {worst} m/s");
}
