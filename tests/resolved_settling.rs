//! A resolved (penalized) sphere settling at a low density ratio, against measurements and
//! the Stokes limit:
//!
//! - ten Cate et al. (2002), fluid E4 (`cases/settling_resolved.toml`, density ratio 1.17,
//!   Re 32) at 4 cells per diameter: the speed after 1 s against the measured plateau, the
//!   velocity history against the measured one, and the same with half the fluid step
//!   (the result converges as the step shrinks);
//! - a sphere on the axis of a tube in a very viscous liquid (`cases/settling_resolved_stokes
//!   .toml`, density ratio 1.2, Re 0.003) against Haberman & Sayre's wall-corrected Stokes
//!   speed.
//!
//! The study over cells per diameter and fluid step behind the tolerances:
//! docs/bodies-and-clumps.md, "A resolved sphere settling: ten Cate et al. (2002)".

mod common;

use common::{load, metric, run_on};
use fluidize::engine::{FluidBackend, ParticleBackend};
use fluidize::output::summary::Summary;
use std::sync::OnceLock;

/// The measured plateau of E4 (the largest speed of cases/data/ten_cate_2002_E4.csv, at
/// 1.11 s; 0.1221 at 0.98 s), m/s.
const TEN_CATE_E4_PLATEAU: f64 = 0.1222;

/// 4 cells per diameter: 27 cells over the box's 100 mm (3.7 mm, d / h = 4.05), odd so that
/// the sphere's centre lies on a cell centre.
const FOUR_CELLS_PER_DIAMETER: &str = "fluid.cells=[27,27,43]";

/// The case with overrides on the native sides, into a temporary folder.
fn run(name: &str, overrides: &[&str]) -> Summary {
    let dir = tempfile::tempdir().expect("temporary directory");
    run_on(
        &load(name, overrides),
        FluidBackend::Native,
        ParticleBackend::Native,
        dir.path(),
    )
}

/// E4 at 4 cells per diameter with the automatic fluid step (100 DEM steps, 6.3 ms), shared
/// by the tests that need it.
fn ten_cate_e4() -> &'static Summary {
    static RUN: OnceLock<Summary> = OnceLock::new();
    RUN.get_or_init(|| run("settling_resolved", &[FOUR_CELLS_PER_DIAMETER]))
}

#[test]
fn ten_cate_e4_reaches_the_measured_plateau_at_four_cells_per_diameter() {
    let s = ten_cate_e4();
    let v = metric(s, "terminal_velocity");
    let history = metric(s, "velocity_history_error");
    let error = (v - TEN_CATE_E4_PLATEAU) / TEN_CATE_E4_PLATEAU;
    eprintln!("E4, 4 cells per diameter: {v:.4} m/s ({error:+.4}), history {history:.4}");
    // Tolerance 6 %: the discretisation at 4 cells per diameter and the automatic fluid step
    // (6.3 ms), -4.0 % here; the study (docs/bodies-and-clumps.md) has -2.1 % at 8 cells per
    // diameter and -1.2 % there with half the step, and at 4 cells -2.9 % and -2.2 % at half
    // and a quarter of the step: most of the 4 % is the step's, and it shrinks. The digitised
    // plateau itself is uncertain by +-5 % (the paper's velocity and trajectory figures
    // disagree by 3-7 % in mid-fall speed), so a much tighter test would test the
    // digitisation; 6 % is the measured error and half of it again.
    assert!(
        error.abs() < 0.06,
        "{v} m/s against {TEN_CATE_E4_PLATEAU}: {error:+.4}"
    );
    // The history: the largest difference over the top speed, 7.5 % here (the coarse sphere
    // lags in mid-fall by about its plateau's 4 %, and the step's lag of the acceleration);
    // 6.3 % at 6 cells per diameter, 4.6 % at 8. 10 % allows the 4-cell sphere and the
    // digitisation's scatter (2-3 % of the top speed between neighbouring points).
    assert!(history < 0.10, "velocity history error {history}");
}

#[test]
fn ten_cate_e4_converges_as_the_fluid_step_halves() {
    let coarse = metric(ten_cate_e4(), "terminal_velocity");
    let fine = metric(
        &run(
            "settling_resolved",
            &[FOUR_CELLS_PER_DIAMETER, "coupling.interval=50"],
        ),
        "terminal_velocity",
    );
    let change = (fine - coarse) / coarse;
    eprintln!("E4, 4 cells per diameter: {coarse:.5} m/s, half the step {fine:.5} ({change:+.4})");
    // The failure: a smaller step made the sphere slower (0.0556 against 0.059 m/s
    // at a tenth of the step), away from the measurement. Now a smaller step moves it
    // towards it by a shrinking amount: +1.1 % from 100 to 50 DEM steps per fluid step
    // (6.3 to 3.1 ms), +0.7 % from 50 to 25 (docs/bodies-and-clumps.md). 2 % bounds the
    // first halving with room for a changed solver tolerance (the run is deterministic).
    assert!(
        change > 0.0,
        "half the step made the sphere slower: {coarse} -> {fine}"
    );
    assert!(
        change < 0.02,
        "half the step changed the speed by {change:+.4}"
    );
}

/// Haberman & Sayre's wall factor for a sphere on the axis of a tube, l = d / D (Stokes flow).
fn haberman_sayre(l: f64) -> f64 {
    (1.0 - 2.105 * l + 2.0865 * l.powi(3) - 1.7068 * l.powi(5) + 0.72603 * l.powi(6))
        / (1.0 - 0.75857 * l.powi(5))
}

#[test]
fn stokes_sphere_in_a_tube_settles_at_haberman_and_sayres_speed() {
    let s = run("settling_resolved_stokes", &[]);
    let v = metric(&s, "terminal_velocity");
    let (rho_s, rho, mu, d, tube, g) = (1200.0, 1000.0, 5.0, 0.01, 0.06, 9.81);
    let stokes = (rho_s - rho) * g * d * d / (18.0 * mu);
    let reference = stokes * haberman_sayre(d / tube);
    let re = rho * reference * d / mu;
    assert!(re < 0.01, "Re = {re}: not the Stokes limit");
    let error = (v - reference) / reference;
    eprintln!("Stokes sphere in a tube: {v:.6e} m/s against {reference:.6e} ({error:+.4})");
    // Tolerance 5 %: the 4-cell sphere's discretisation, -2.5 % here and -1.5 % on 6 cells
    // per diameter (first order in the cell size); the speed's creep with the sphere's place
    // in its cell (+1.2 % over the run's sixth of a cell); and the staircase tube, whose
    // wall lies within half a cell of the true one (0.7 % in the wall factor at l = 1/6).
    // The fluid step does not enter (the same within 0.01 % at an eighth of it).
    assert!(
        error.abs() < 0.05,
        "{v} m/s against {reference} m/s: {error:+.4}"
    );
}
