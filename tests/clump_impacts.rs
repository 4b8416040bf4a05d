//! Off-centre impacts of rigid clumps on a wall: the normal velocity of the contact point
//! restitutes with the material's restitution when the contact is damped with the body's
//! effective mass at that point, 1/m_eff = 1/M + (r x n) . I^-1 (r x n) (Brach 1991;
//! Stronge 2000), not only for a contact through the centre of mass.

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
    let sc = scene::from_str(text, Path::new("clump_impacts.toml"), &o)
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
