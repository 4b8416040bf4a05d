//! The triplet pipe (`cases/triplets_pipe.toml`) with the friction of the experiment
//! (particle-particle 0.5, particle-wall 0.9, rho_p = 2760 kg/m3): what can lock the bed,
//! and its momentum balance.
//!
//! A cohesionless bed in a straight pipe pushed up by a body force f that is uniform has
//! no static state: Janssen's slice balance dsigma/dz = f - (4 mu_w K / D) sigma with a
//! free top (sigma(H) = 0) gives sigma < 0 below the top, a tension no contact carries, so
//! the bed must move whatever the wall friction. It can lock only when its top gets less
//! push than its weight (a lid): then the stress grows downward as
//! exp(4 mu_w K z / D) and the wall holds any push below the lid; the experiment's wall
//! friction 0.9 makes that amplification large. Whether the coupled bed forms such a lid
//! depends on the seed (docs/bodies-and-clumps.md, "The triplet pipe with the experiment's
//! friction"); its momentum balances either way.

use fluidize::output::checkpoint::Checkpoint;
use fluidize::particles::native::NativeDem;
use fluidize::particles::ParticleSide;
use fluidize::plan::Plan;
use fluidize::scene;
use std::path::Path;

/// The experiment's coefficients on the shipped case: particle-particle friction 0.5,
/// particle-wall 0.9 (the floor and the pipe wall: a `pipe` material and its pair entry),
/// aluminium of 2760 kg/m3.
const EXPERIMENT: [&str; 6] = [
    "materials.aluminium.friction=0.5",
    "materials.aluminium.density=2760.0",
    "materials.pipe={density=2760.0,youngs_modulus=1e7,poisson_ratio=0.33,restitution=0.5,friction=0.9}",
    "domain.wall_material=\"pipe\"",
    "walls.0.material=\"pipe\"",
    "material_pairs=[{materials=[\"aluminium\",\"pipe\"],friction=0.9}]",
];

fn case() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/triplets_pipe.toml")
}

fn plan(extra: &[&str]) -> Plan {
    let o: Vec<String> = EXPERIMENT
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect();
    let sc = scene::load(&case(), &o).unwrap_or_else(|e| panic!("{e}"));
    Plan::new(&sc).unwrap_or_else(|e| panic!("{e}"))
}

/// Mean height of the clumps' centres of mass, m.
fn mean_height(dem: &NativeDem) -> f64 {
    let c = dem.clumps().expect("clumps");
    c.position.iter().map(|p| p[2]).sum::<f64>() / c.position.len() as f64
}

/// Without a fluid: the triplets settle in the pipe under their buoyant weight
/// ((rho_p - rho) / rho_p g = 6.26 m/s^2 down, the stress state they have in water), then
/// gravity turns to 1 m/s^2 up: a uniform push of a sixth of the buoyant weight. By
/// Janssen's balance (module doc) no static state exists, so the bed leaves however high
/// the wall friction: after 0.3 s its mean height has risen by more than a member diameter
/// (measured 18.6 mm; free flight would be 45 mm; the locked bed of the coupled run moves
/// by under 1e-6 m).
#[test]
fn a_uniform_push_does_not_lock_the_bed() {
    // The case without its fluid (and the metrics that need one).
    let text = std::fs::read_to_string(case()).unwrap();
    let cut = text.find("[fluid]").unwrap();
    let output = text.find("[output]").unwrap();
    let dem_only = format!("{}{}", &text[..cut], &text[output..]).replace(
        "metrics = [\"bed_height\", \"bed_height_mean\", \"bed_height_std\", \"plug_count_mean\", \"plug_length_mean\", \"pressure_drop\", \"pressure_drop_std\", \"buoyant_weight_per_area\", \"wall_support_per_area\", \"superficial_velocity\"]",
        "metrics = [\"bed_height\"]",
    );
    let load = |gravity: &str, duration: &str| {
        let o: Vec<String> = EXPERIMENT
            .iter()
            .chain(&[gravity, duration])
            .map(|s| s.to_string())
            .collect();
        let sc = scene::from_str(&dem_only, &case(), &o).unwrap_or_else(|e| panic!("{e}"));
        Plan::new(&sc).unwrap_or_else(|e| panic!("{e}"))
    };
    let settle = load("scene.gravity=[0.0, 0.0, -6.2554]", "scene.duration=0.6");
    let mut dem = NativeDem::new(&settle).unwrap();
    dem.advance(settle.dem.steps).unwrap();
    let h0 = mean_height(&dem);
    let mut cp = Checkpoint::new();
    dem.save(&mut cp);
    let push = load("scene.gravity=[0.0, 0.0, 1.0]", "scene.duration=0.9");
    let mut pushed = NativeDem::new(&push).unwrap();
    pushed.restore(&cp).unwrap();
    let steps = (0.3 / push.dem.dt).round() as u64;
    pushed.advance(steps).unwrap();
    let h = mean_height(&pushed);
    eprintln!("settled at a mean height {h0:.4} m; 0.3 s of a uniform push up: {h:.4} m");
    assert!(
        h - h0 > 0.0048,
        "the bed did not leave under a uniform push: {h0} -> {h} m"
    );
}

/// The bed's momentum balance with the fluid, the experiment's coefficients, 3 s (the inlet
/// ramped over the first second, averages over t = 1.5-3 s) and the given smoothing
/// length, m: (pressure drop + wall support - buoyant weight, buoyant weight), Pa.
fn balance(smoothing_length: f64) -> (f64, f64) {
    let l = format!("coupling.smoothing_length={smoothing_length}");
    let plan = plan(&["scene.duration=3.0", &l]);
    let dir = tempfile::tempdir().expect("temporary directory");
    let opts = fluidize::engine::RunOptions {
        out_dir: dir.path().to_path_buf(),
        quiet: true,
        ..Default::default()
    };
    let m = fluidize::engine::run(&plan, &opts)
        .unwrap_or_else(|e| panic!("{e}"))
        .metrics;
    let (dp, walls, weight) = (
        m["pressure_drop"],
        m["wall_support_per_area"],
        m["buoyant_weight_per_area"],
    );
    eprintln!(
        "smoothing {smoothing_length} m: pressure drop {dp:.1} Pa = {:.3} W (W = {weight:.1} Pa), walls {walls:.1} Pa, bed {:.4} m (std {:.2e} m), {:.2} plugs of {:.4} m",
        dp / weight,
        m["bed_height_mean"],
        m["bed_height_std"],
        m["plug_count_mean"],
        m["plug_length_mean"]
    );
    (dp + walls - weight, weight)
}

/// With the experiment's friction the bed's momentum balances, with the shipped smoothing
/// (5 mm over cells one sphere wide) and without it: pressure drop + wall support = buoyant
/// weight within 1 %, as in tests/clumps.rs (the shipped case's seed spread 1 Pa). Without smoothing the void fraction jumps
/// from cell to cell, and the drag per half face took from the fluid what the particles did
/// not get until they felt their own halves' gradient (fluid/native/solids_gradient.rs):
/// +54 Pa of W = 609.7 Pa (9 %). Measured over 4 s, seeds 7, 10007, 10009: -0.5, +0.8,
/// +2.7 Pa with smoothing, +1.5, +1.9, +2.1 Pa without. Whether the bed locks depends on
/// the seed in both (walls -257, +2, -451 Pa with smoothing; -684, -5, -12 Pa without), so
/// that is not asserted (docs/bodies-and-clumps.md). Two tests, so that the harness runs
/// them side by side.
#[test]
fn with_the_shipped_smoothing_the_experiments_bed_balances_its_momentum() {
    let (b, w) = balance(0.005);
    assert!(
        b.abs() < 0.01 * w,
        "smoothing 5 mm: balance {b} Pa of {w} Pa"
    );
}

/// The other half of the above: without smoothing.
#[test]
fn without_the_smoothing_the_experiments_bed_balances_its_momentum() {
    let (b, w) = balance(0.0);
    assert!(b.abs() < 0.01 * w, "no smoothing: balance {b} Pa of {w} Pa");
}
