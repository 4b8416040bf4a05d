//! Both external codes together on the fluidized bed: OpenFOAM (our fluidizeFoam) for the
//! fluid, LIGGGHTS in-process for the particles, fluidize in between
//! (`fluidize run cases/fluidized_bed.toml --fluid openfoam --particles liggghts`).
//!
//! The reference is the bed's own momentum balance, as in tests/coupled_validation.rs:
//! once fluidized, the gas carries the bed's buoyant weight per unit area. The settling
//! sphere with the same pair is in tests/openfoam_crosscheck.rs; LIGGGHTS with the native
//! fluid on this bed in tests/liggghts_crosscheck.rs.
//!
//! Without OpenFOAM, the built adapter or LIGGGHTS the test is skipped with a note, except
//! when FLUIDIZE_REQUIRE_EXTERNAL is set (CI): then it fails.

use fluidize::engine::{FluidBackend, ParticleBackend};

mod common;
use common::*;

#[test]
fn fluidized_bed_with_openfoam_and_liggghts_carries_the_buoyant_weight() {
    let test = "fluidized_bed_with_openfoam_and_liggghts";
    if !openfoam_available(test) {
        return;
    }
    let Some(_lock) = liggghts_available(test) else {
        return;
    };
    // 0.3 s instead of the case's 1 s (about a minute with both external codes): the bed
    // fluidizes within 0.2 s and the run averages the pressure drop over its second half.
    let scene = load("fluidized_bed", &["scene.duration=0.3"]);
    let dir = tempfile::tempdir().unwrap();
    let s = run_on(
        &scene,
        FluidBackend::OpenFoam,
        ParticleBackend::Liggghts,
        dir.path(),
    );
    assert_eq!(s.backends.fluid, "openfoam");
    assert_eq!(s.backends.particles, "liggghts");
    assert_eq!(s.status, "completed");
    let dp = s.metrics["pressure_drop"];
    let w = s.metrics["buoyant_weight_per_area"];
    let e = (dp - w) / w;
    eprintln!(
        "fluidized bed, OpenFOAM + LIGGGHTS, 0.3 s: mean pressure drop {dp:.2} Pa, buoyant weight per area {w:.2} Pa ({:+.2} %)",
        100.0 * e
    );
    // Tolerance 5 %, as for the native pair (tests/coupled_validation.rs): bubbling swings
    // the instantaneous drop by about 10 % and a 0.15 s average leaves a few percent.
    // Measured here: 201.7 Pa against 204.8 Pa (-1.5 %); the native pair gives 198.9 Pa.
    assert!(
        e.abs() < 0.05,
        "pressure drop {dp} Pa against buoyant weight {w} Pa ({:+.2} %)",
        100.0 * e
    );
    // The exchange stays balanced with both external sides (checked every coupling step).
    assert!(
        s.checks.exchange_imbalance_max < 1e-9,
        "exchange imbalance {}",
        s.checks.exchange_imbalance_max
    );
}
