//! Tests of the deck: the script's commands for one and for several materials, pairs,
//! rolling resistance, periodic and open faces and walls; an oblique wall refused by name;
//! the data file round-trips every particle.

use super::*;
use crate::scene::{self, Scene, WallSpec};

pub(crate) const SMALL_SCENE: &str = r#"
[scene]
name = "small"
duration = 0.004

[domain]
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.04]

[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.9
friction = 0.3

[[particles]]
material = "glass"
count = 300
diameter = 0.002

[dem]
time_step = 1e-5
"#;

/// Two materials, a pair override, EPSD rolling, periodic x, open top, extra walls.
pub(crate) const MIX_SCENE: &str = r#"
[scene]
name = "mix"
duration = 0.01
gravity = [0.0, -2.0, 0.0]

[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.2, 0.3]
wall_material = "steel"
[domain.faces]
x_min = "periodic"
x_max = "periodic"
z_max = "open"

[materials.steel]
density = 7800.0
youngs_modulus = 2e11
poisson_ratio = 0.29
restitution = 0.8
friction = 0.2
rolling_friction = 0.1

[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.6
friction = 0.4
rolling_friction = 0.05

[[material_pairs]]
materials = ["steel", "glass"]
friction = 0.5

[[walls]]
type = "cylinder"
point = [0.05, 0.0, 0.15]
axis = [0.0, 1.0, 0.0]
radius = 0.04
material = "glass"

[[walls]]
type = "plane"
point = [0.0, 0.0, 0.1]
normal = [0.0, 0.0, -1.0]

[contact]
rolling = "epsd"
rolling_damping = 0.3
"#;

pub(crate) fn scene_from(text: &str) -> Scene {
    scene::from_str(text, Path::new("test.toml"), &[]).expect("test scene parses")
}

/// The plan of a test scene (from its own particles; a scene without any is planned with
/// one glass sphere of 2 mm at the box's centre).
pub(crate) fn plan_from(scene: &Scene) -> Plan {
    if !scene.particles.is_empty() {
        return Plan::new(scene).expect("test scene plans");
    }
    let mut one = InitialParticles::default();
    let centre = std::array::from_fn(|a| 0.5 * (scene.domain.min[a] + scene.domain.max[a]));
    one.position.push(centre);
    one.velocity.push([0.0; 3]);
    one.angular_velocity.push([0.0; 3]);
    one.radius.push(0.001);
    one.material.push(0);
    Plan::with_particles(scene, one).expect("test scene plans")
}

/// Random non-overlapping spheres of one radius, material 0, in `[lo + r, hi - r]`
/// (random sequential addition on a cell grid; seeded splitmix64).
pub(crate) fn random_packing(
    n: usize,
    radius: f64,
    lo: [f64; 3],
    hi: [f64; 3],
    seed: u64,
) -> InitialParticles {
    let mut state = seed;
    let mut uniform = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let d = 2.0 * radius;
    let cells: Vec<usize> = (0..3)
        .map(|a| (((hi[a] - lo[a]) / d).floor() as usize).max(1))
        .collect();
    let size: Vec<f64> = (0..3).map(|a| (hi[a] - lo[a]) / cells[a] as f64).collect();
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); cells[0] * cells[1] * cells[2]];
    let cell_of = |x: [f64; 3]| -> [usize; 3] {
        let mut c = [0; 3];
        for a in 0..3 {
            c[a] = (((x[a] - lo[a]) / size[a]) as usize).min(cells[a] - 1);
        }
        c
    };
    let mut p = InitialParticles::default();
    let mut attempts = 0u64;
    while p.len() < n {
        attempts += 1;
        assert!(
            attempts < 10_000 * n as u64 + 1_000_000,
            "packing too dense"
        );
        let x: [f64; 3] = std::array::from_fn(|a| lo[a] + radius + uniform() * (hi[a] - lo[a] - d));
        let c = cell_of(x);
        let mut free = true;
        'search: for i in c[0].saturating_sub(1)..(c[0] + 2).min(cells[0]) {
            for j in c[1].saturating_sub(1)..(c[1] + 2).min(cells[1]) {
                for k in c[2].saturating_sub(1)..(c[2] + 2).min(cells[2]) {
                    for &q in &grid[(i * cells[1] + j) * cells[2] + k] {
                        let y = p.position[q];
                        let r2 = (0..3).map(|a| (x[a] - y[a]).powi(2)).sum::<f64>();
                        if r2 < d * d {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if free {
            grid[(c[0] * cells[1] + c[1]) * cells[2] + c[2]].push(p.len());
            p.position.push(x);
            p.velocity.push([0.0; 3]);
            p.angular_velocity.push([0.0; 3]);
            p.radius.push(radius);
            p.material.push(0);
        }
    }
    p
}

#[test]
fn script_has_the_expected_commands() {
    let plan = plan_from(&scene_from(SMALL_SCENE));
    let p = random_packing(20, 0.001, [0.0; 3], [0.02, 0.02, 0.04], 1);
    let s = input_script(&plan, &p, 1e-5, 400, Path::new("/deck/particles.data")).unwrap();
    for expected in [
        "atom_style granular\n",
        "atom_modify map array\n",
        "boundary f f f\n",
        "newton off\n",
        "communicate single vel yes\n",
        "units si\n",
        "read_data /deck/particles.data\n",
        "neighbor 2e-4 bin\n",
        "neigh_modify delay 0\n",
        "fix m1 all property/global youngsModulus peratomtype 1e7\n",
        "fix m2 all property/global poissonsRatio peratomtype 0.3\n",
        "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.9\n",
        "fix m4 all property/global coefficientFriction peratomtypepair 1 0.3\n",
        "pair_style gran model hertz tangential history\n",
        "pair_coeff * *\n",
        "timestep 1e-5\n",
        "fix gravi all gravity 9.81 vector 0 0 -1\n",
        "fix wall_x_min all wall/gran model hertz tangential history primitive type 1 xplane 0\n",
        "fix wall_z_max all wall/gran model hertz tangential history primitive type 1 zplane 0.04\n",
        "fix integr all nve/sphere\n",
        "run 400\n",
    ] {
        assert!(s.contains(expected), "missing `{expected}` in\n{s}");
    }
    assert_eq!(s.matches("wall/gran").count(), 6);
    assert!(!s.contains("rolling"));
    assert!(!s.contains("hard_particles"), "only above 1e9 Pa");
    // Gravity before the integrator, the run last.
    assert!(s.find("gravity").unwrap() < s.find("nve/sphere").unwrap());
    assert!(s.trim_end().ends_with("run 400"));
}

#[test]
fn materials_pairs_rolling_periodic_and_walls() {
    let plan = plan_from(&scene_from(MIX_SCENE));
    let p = InitialParticles::default();
    let s = input_script(&plan, &p, 2e-6, 10, Path::new("/a b/particles.data")).unwrap();
    // glass = type 1, steel = type 2 (alphabetical).
    for expected in [
        "read_data \"/a b/particles.data\"\n",
        "boundary p f f\n",
        "hard_particles yes\n",
        "youngsModulus peratomtype 1e7 2e11\n",
        "poissonsRatio peratomtype 0.3 0.29\n",
        "coefficientRestitution peratomtypepair 2 0.6 0.7 0.7 0.8\n",
        "coefficientFriction peratomtypepair 2 0.4 0.5 0.5 0.2\n",
        "coefficientRollingFriction peratomtypepair 2 0.05 0.07500000000000001 0.07500000000000001 0.1\n",
        "coefficientRollingViscousDamping peratomtypepair 2 0.3 0.3 0.3 0.3\n",
        "pair_style gran model hertz tangential history rolling_friction epsd\n",
        "fix gravi all gravity 2 vector 0 -1 0\n",
    ] {
        assert!(s.contains(expected), "missing `{expected}` in\n{s}");
    }
    assert!(s.contains("fix wall_y_min all wall/gran model hertz tangential history rolling_friction epsd primitive type 2 yplane 0\n"));
    assert!(s.contains("fix wall_z_min"));
    assert!(!s.contains("wall_z_max"), "open face has no wall");
    assert!(!s.contains("wall_x_"), "periodic faces have no wall");
    // ycylinder: centre given as (z, x).
    assert!(s.contains("fix wall_0 all wall/gran model hertz tangential history rolling_friction epsd primitive type 1 ycylinder 0.04 0.15 0.05\n"), "{s}");
    assert!(s.contains("primitive type 2 zplane 0.1\n"));
    assert!(s.contains("thermo_modify lost ignore norm no\n"));
}

#[test]
fn oblique_wall_is_refused_by_name() {
    let mut scene = scene_from(SMALL_SCENE);
    scene.walls.push(WallSpec::Plane {
        point: [0.0; 3],
        normal: [1.0, 1.0, 0.0],
        material: None,
    });
    let plan = plan_from(&scene);
    let err = input_script(&plan, &InitialParticles::default(), 1e-5, 1, Path::new("d"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("walls[0]"), "{err}");
    assert!(err.contains("xplane, yplane and zplane"), "{err}");
}

#[test]
fn data_file_round_trips_every_particle() {
    let plan = plan_from(&scene_from(SMALL_SCENE));
    let mut p = random_packing(50, 0.001, [0.0; 3], [0.02, 0.02, 0.04], 7);
    p.velocity[3] = [0.1, -1.0 / 3.0, 2.5e-7];
    p.angular_velocity[4] = [1.0 / 7.0, 0.0, -3.0];
    let text = data_file(&plan, &p).unwrap();
    assert!(text.contains("\n50 atoms\n1 atom types\n"));
    assert!(text.contains("\n0 0.02 xlo xhi\n0 0.02 ylo yhi\n0 0.04 zlo zhi\n"));
    let atoms = text.split("\nAtoms\n\n").nth(1).unwrap();
    let (atoms, velocities) = atoms.split_once("\nVelocities\n\n").unwrap();
    let atom_lines: Vec<&str> = atoms.lines().filter(|l| !l.is_empty()).collect();
    let vel_lines: Vec<&str> = velocities.lines().filter(|l| !l.is_empty()).collect();
    assert_eq!(atom_lines.len(), 50);
    assert_eq!(vel_lines.len(), 50);
    for i in 0..50 {
        let a: Vec<f64> = atom_lines[i]
            .split(' ')
            .map(|t| t.parse().unwrap())
            .collect();
        assert_eq!(a.len(), 7);
        assert_eq!(a[0], (i + 1) as f64);
        assert_eq!(a[1], 1.0);
        assert_eq!(a[2], 2.0 * p.radius[i]);
        assert_eq!(a[3], 2500.0);
        assert_eq!([a[4], a[5], a[6]], p.position[i], "exact round trip");
        let v: Vec<f64> = vel_lines[i]
            .split(' ')
            .map(|t| t.parse().unwrap())
            .collect();
        assert_eq!(v[0], (i + 1) as f64);
        assert_eq!([v[1], v[2], v[3]], p.velocity[i]);
        assert_eq!([v[4], v[5], v[6]], p.angular_velocity[i]);
    }
}

#[test]
fn bad_material_index_is_an_error() {
    let plan = plan_from(&scene_from(SMALL_SCENE));
    let mut p = random_packing(2, 0.001, [0.0; 3], [0.02, 0.02, 0.04], 1);
    p.material[1] = 3;
    let err = data_file(&plan, &p).unwrap_err().to_string();
    assert!(err.contains("particle 1 has material index 3"), "{err}");
}

#[test]
fn write_deck_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_from(&scene_from(SMALL_SCENE));
    let p = random_packing(10, 0.001, [0.0; 3], [0.02, 0.02, 0.04], 1);
    let deck = write_deck(&plan, &p, 1e-5, 100, &dir.path().join("deck")).unwrap();
    assert!(deck.dir.is_absolute());
    let script = std::fs::read_to_string(&deck.input).unwrap();
    assert!(script.contains(&format!("read_data {}\n", deck.data.display())));
    assert!(std::fs::read_to_string(&deck.data)
        .unwrap()
        .contains("10 atoms"));
    assert_eq!((deck.particles, deck.steps), (10, 100));
}
