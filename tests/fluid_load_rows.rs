//! The native DEM's fluid load follows its particles when the DEM reorders its rows in the
//! middle of a coupling interval (every `REORDER_EVERY` neighbour-list builds). Before the
//! fix the load stayed in its rows, so after a reorder a bed particle could get a large
//! body's drag and pressure force (issue 7: the 40 mm sphere's run stopped with two beads
//! overlapping by half a radius).

use fluidize::particles::native::{NativeDem, REORDER_EVERY};
use fluidize::particles::{FluidLoad, ParticleSide};
use fluidize::plan::Plan;
use std::path::Path;

/// Two groups of 2 mm beads, far apart in x, without gravity in a box periodic along z:
/// they start at the velocities their fluid load keeps them at (the first group up, the
/// second down), so they cross cells of the spatial order and the rows are reordered.
const SCENE: &str = r#"
[scene]
name = "fluid_load_rows"
duration = 1.0
gravity = [0.0, 0.0, 0.0]

[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.05, 0.1]
faces = { z_min = "periodic", z_max = "periodic" }

[materials.glass]
density = 2500.0
youngs_modulus = 5e6
poisson_ratio = 0.3
restitution = 0.9
friction = 0.3

[[particles]]
material = "glass"
count = 30
diameter = 0.002
region = { min = [0.005, 0.005, 0.0], max = [0.04, 0.045, 0.1] }
seed = 3
velocity = [0.0, 0.0, 0.5]

[[particles]]
material = "glass"
count = 30
diameter = 0.002
region = { min = [0.06, 0.005, 0.0], max = [0.095, 0.045, 0.1] }
seed = 4
velocity = [0.0, 0.0, -0.5]
"#;

/// The fluid velocity the load drives particle `id` to: up for the first group, down for
/// the second (ids 0..30 and 30..60).
fn target(id: u64) -> f64 {
    if id < 30 {
        0.5
    } else {
        -0.5
    }
}

#[test]
fn fluid_load_follows_reordered_particles() {
    let scene = fluidize::scene::from_str(SCENE, Path::new("test.toml"), &[])
        .unwrap_or_else(|e| panic!("{e}"));
    let plan = Plan::new(&scene).unwrap_or_else(|e| panic!("{e}"));
    let mut dem = NativeDem::new(&plan).unwrap();
    let dt = dem.dt();
    let s = dem.state();
    let n = s.len();
    assert_eq!(n, 60);
    // A drag coefficient of 1e4 m / dt: the implicit kick brings each particle to its
    // fluid velocity within 1e-4 relative in one step, whatever its contacts.
    let load = FluidLoad {
        explicit: vec![[0.0; 3]; n],
        drag_coefficient: s.mass.iter().map(|m| 1e4 * m / dt).collect(),
        fluid_velocity: s.id.iter().map(|id| [0.0, 0.0, target(id.0)]).collect(),
        explicit_torque: Vec::new(),
    };
    dem.set_fluid_load(load);
    let builds0 = dem.neighbour_builds();
    // Until two reorders have happened (or a bound on the steps).
    let mut steps = 0;
    while dem.neighbour_builds() <= builds0 + 2 * REORDER_EVERY && steps < 200_000 {
        dem.advance(1)
            .unwrap_or_else(|e| panic!("step {steps}: {e}"));
        steps += 1;
    }
    assert!(
        dem.neighbour_builds() > builds0 + 2 * REORDER_EVERY,
        "only {} builds in {steps} steps",
        dem.neighbour_builds() - builds0
    );
    let s = dem.state();
    let mut rows_moved = 0;
    for (row, id) in s.id.iter().enumerate() {
        if row as u64 != id.0 {
            rows_moved += 1;
        }
        let vz = s.velocity[row][2];
        // 1e-3 relative: the kick's 1e-4 plus contact forces, which are far weaker.
        assert!(
            (vz - target(id.0)).abs() < 1e-3 * target(id.0).abs(),
            "particle {} (row {row}) moves at {vz} m/s, its load says {}",
            id.0,
            target(id.0)
        );
    }
    // The test means something only if the rows were reordered.
    assert!(rows_moved > 0, "no row was reordered");
}
