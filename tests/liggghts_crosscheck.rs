//! Cross-checks of the native sides against LIGGGHTS 3.8 on the same scenes (the deck of
//! `fluidize export liggghts`, LIGGGHTS in-process through `--particles liggghts`):
//!
//! - a head-on Hertz collision of two spheres (gravity off, frictionless, e = 0.9):
//!   trajectories agree to 1e-6 relative (the two codes use the same contact law, damping
//!   and velocity-Verlet order, so only round-off separates them);
//! - the restitution case with the Hertz model: the restitution within 1 %;
//! - the settling sphere with the native fluid: the settling velocity within 1 %;
//! - the packing case (shortened): the poured bed's solid fraction within 2 %;
//! - the fluidized bed with the native fluid (shortened to 0.3 s): the mean pressure drop
//!   within 5 % of native-native;
//! - the exported deck runs in the stock `liggghts -in`; `fluidize compare` writes its table
//!   and compare.json; a deck LIGGGHTS refuses comes back with LIGGGHTS's own message.
//!
//! Without LIGGGHTS each test is skipped with a note, except when FLUIDIZE_REQUIRE_EXTERNAL
//! is set (CI installs LIGGGHTS and sets it): then a missing LIGGGHTS fails the test.

use fluidize::backends::liggghts::{find_liggghts, LiggghtsLibrary};
use fluidize::particles::native::NativeDem;
use fluidize::particles::{InitialParticles, ParticleSide};
use fluidize::plan::Plan;
use fluidize::scene;
use std::path::Path;
use std::process::Command;

mod common;
use common::*;

/// Runs the scene with the native fluid (when it has one) and the given particle side.
const HEAD_ON: &str = r#"
[scene]
name = "head_on"
duration = 0.004
gravity = [0.0, 0.0, 0.0]

[domain]
min = [-0.05, -0.05, -0.05]
max = [0.05, 0.05, 0.05]

[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.9
friction = 0.0

[dem]
time_step = 2e-6
"#;

/// Two spheres (d = 10 mm) 1 mm apart approaching at 0.5 m/s each (0.6 m/s for the second,
/// so the pair also drifts), off-axis by 0.1 mm in y so that the normal is not an axis.
fn head_on_particles() -> InitialParticles {
    InitialParticles {
        position: vec![[-0.0055, 0.0, 0.0], [0.0055, 1e-4, 0.0]],
        velocity: vec![[0.5, 0.0, 0.0], [-0.6, 0.0, 0.0]],
        angular_velocity: vec![[0.0; 3]; 2],
        radius: vec![0.005; 2],
        material: vec![0; 2],
    }
}

#[test]
fn head_on_hertz_collision_trajectories_agree() {
    let Some(_serial) = liggghts_available("head_on_hertz_collision_trajectories_agree") else {
        return;
    };
    let scene = scene::from_str(HEAD_ON, Path::new("head_on.toml"), &[]).expect("scene");
    let plan = Plan::with_particles(&scene, head_on_particles()).expect("plan");
    let dir = tempfile::tempdir().unwrap();
    let mut native = NativeDem::new(&plan).expect("native");
    let mut liggghts = LiggghtsLibrary::new(&plan, dir.path()).expect("liggghts");
    let samples = 20;
    let chunk = plan.dem.steps / samples;
    let mut worst: f64 = 0.0;
    let mut in_contact_samples = 0;
    for k in 0..samples {
        native.advance(chunk).unwrap();
        liggghts.advance(chunk).unwrap();
        let (a, b) = (native.state(), liggghts.state());
        assert_eq!(a.id, b.id);
        for i in 0..2 {
            // Native rows may be reordered; find the same id.
            let ia = a.id.iter().position(|x| *x == b.id[i]).unwrap();
            for c in 0..3 {
                let scale = a.position[ia]
                    .iter()
                    .fold(0.0f64, |m, x| m.max(x.abs()))
                    .max(1e-12);
                let d = (a.position[ia][c] - b.position[i][c]).abs() / scale;
                worst = worst.max(d);
                let vscale = a.velocity[ia].iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let dv = (a.velocity[ia][c] - b.velocity[i][c]).abs() / vscale;
                assert!(
                    dv < 1e-6,
                    "sample {k}, id {}, v[{c}]: native {:?} liggghts {:?}",
                    b.id[i].0,
                    a.velocity[ia],
                    b.velocity[i]
                );
            }
        }
        if native.diagnostics().active_contacts > 0 {
            in_contact_samples += 1;
            assert_eq!(liggghts.diagnostics().first_particle_contacts, 1);
        }
    }
    assert!(
        worst < 1e-6,
        "largest relative position difference {worst:e}"
    );
    assert!(
        in_contact_samples > 0,
        "the spheres never touched at a sample"
    );
    // The collision happened: they separate with e ~ 0.9 of the approach speed.
    let v = &liggghts.state().velocity;
    let e = (v[1][0] - v[0][0]) / 1.1;
    assert!((e - 0.9).abs() < 0.02, "restitution {e}");
    eprintln!("head-on Hertz: largest relative position difference {worst:.3e}, e = {e:.5}");
}

#[test]
fn restitution_hertz_agrees_within_one_percent() {
    let Some(_serial) = liggghts_available("restitution_hertz_agrees_within_one_percent") else {
        return;
    };
    let scene = load(
        "restitution",
        &["contact.model=\"hertz\"", "scene.duration=0.12"],
    );
    let dir = tempfile::tempdir().unwrap();
    let (n, l) = native_and_liggghts(&scene, dir.path());
    assert_eq!(l.backends.particles, "liggghts");
    let (en, el) = (metric(&n, "restitution"), metric(&l, "restitution"));
    assert!(en.is_finite() && el.is_finite(), "{en} {el}");
    let rel = (en - el).abs() / en;
    assert!(
        rel < 0.01,
        "restitution native {en} liggghts {el} ({rel:e})"
    );
    let (tn, tl) = (metric(&n, "contact_time"), metric(&l, "contact_time"));
    assert!((tn - tl).abs() / tn < 0.01, "contact time {tn} {tl}");
    eprintln!("restitution (hertz): native {en:.6} liggghts {el:.6} ({rel:.2e})");
}

/// The settling sphere, shortened to 0.03 s (two response times: 86 % of the terminal
/// speed) to keep LIGGGHTS's fixed cost per step (about 0.1 ms for one particle) to
/// seconds; over the full 0.15 s the two agree to 4e-8.
#[test]
fn settling_sphere_with_liggghts_particles_agrees() {
    let Some(_serial) = liggghts_available("settling_sphere_with_liggghts_particles_agrees") else {
        return;
    };
    let scene = load(
        "settling_sphere",
        &[
            "scene.duration=0.03",
            "output.vtk=false",
            "output.csv=false",
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    let (n, l) = native_and_liggghts(&scene, dir.path());
    assert_eq!(l.backends.particles, "liggghts");
    assert_eq!(n.steps.particles, l.steps.particles);
    let (vn, vl) = (
        metric(&n, "terminal_velocity"),
        metric(&l, "terminal_velocity"),
    );
    let rel = (vn - vl).abs() / vn;
    assert!(rel < 0.01, "terminal velocity native {vn} liggghts {vl}");
    assert!(vn > 0.1, "the sphere settles: {vn}");
    eprintln!("settling sphere: native {vn:.7} liggghts {vl:.7} ({rel:.2e})");
}

/// The packing case with 2,000 spheres poured from up to 0.1 m and 0.25 s (settled: the
/// kinetic energy is down to 1e-7 J of the 0.02 J at impact), against the native DEM.
#[test]
fn packing_solid_fraction_agrees_within_two_percent() {
    let Some(_serial) = liggghts_available("packing_solid_fraction_agrees_within_two_percent")
    else {
        return;
    };
    let scene = load(
        "packing",
        &[
            "particles.0.count=2000",
            "particles.0.region.max=[0.04,0.04,0.1]",
            "scene.duration=0.25",
            "output.vtk=false",
            "output.csv=false",
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    let (n, l) = native_and_liggghts(&scene, dir.path());
    let (pn, pl) = (metric(&n, "solid_fraction"), metric(&l, "solid_fraction"));
    let rel = (pn - pl).abs() / pn;
    eprintln!("packing: solid fraction native {pn:.4}, liggghts {pl:.4} ({rel:.2e})");
    // Both are poured random packings (0.55-0.64 between random loose and close packing).
    for p in [pn, pl] {
        assert!((0.55..0.64).contains(&p), "solid fraction {p}");
    }
    // Tolerance 2 % (issue 4): the two codes start from the same spheres but part ways at
    // the first collisions (round-off grows chaotically), so the beds are two realisations
    // of the same random packing; measured here 1.0 % apart at this size (0.6 % at 3,000
    // spheres and 0.6 s), of the order of the scatter between realisations of a core of a
    // few hundred spheres.
    assert!(
        rel < 0.02,
        "solid fraction native {pn}, liggghts {pl} ({rel:e})"
    );
}

/// The fluidized bed (9,240 beads in air at 2 U_mf) with the native fluid, 0.3 s instead
/// of 1 s: fluidized from 0.2 s on, the pressure drop averaged over 0.15-0.3 s.
#[test]
fn fluidized_bed_pressure_drop_agrees_within_five_percent() {
    let Some(_serial) =
        liggghts_available("fluidized_bed_pressure_drop_agrees_within_five_percent")
    else {
        return;
    };
    let scene = load(
        "fluidized_bed",
        &["scene.duration=0.3", "output.vtk=false", "output.csv=false"],
    );
    let dir = tempfile::tempdir().unwrap();
    let (n, l) = native_and_liggghts(&scene, dir.path());
    let (dn, dl) = (metric(&n, "pressure_drop"), metric(&l, "pressure_drop"));
    let rel = (dn - dl).abs() / dn;
    eprintln!(
        "fluidized bed: mean pressure drop native {dn:.2} Pa, liggghts {dl:.2} Pa ({rel:.2e})"
    );
    // Tolerance 5 % (issue 4): the same fluid and coupling on both sides, the particles
    // from different DEM codes that part ways chaotically: bubbling makes the instantaneous
    // drop swing by about 10 %, and the two runs' bubbles are not in phase; the mean over
    // 0.15 s is carried by the bed's weight on both, which is the same.
    assert!(
        rel < 0.05,
        "pressure drop native {dn} Pa, liggghts {dl} Pa ({rel:e})"
    );
}

#[test]
fn exported_deck_runs_in_stock_liggghts() {
    let Some(_serial) = liggghts_available("exported_deck_runs_in_stock_liggghts") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let deck = dir.path().join("deck");
    let out = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .args(["export", "liggghts"])
        .arg(case("restitution"))
        .arg(&deck)
        .args(["--set", "scene.duration=0.01"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(deck.join("in.fluidize").is_file() && deck.join("particles.data").is_file());
    let run = Command::new(find_liggghts().unwrap())
        .arg("-in")
        .arg(deck.join("in.fluidize"))
        .arg("-log")
        .arg(dir.path().join("log"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    let log = std::fs::read_to_string(dir.path().join("log")).unwrap_or_default();
    assert!(run.status.success() && !log.contains("ERROR"), "{log}");
    assert!(log.contains("Loop time of"), "{log}");
}

#[test]
fn compare_prints_a_table_and_writes_compare_json() {
    let Some(_serial) = liggghts_available("compare_prints_a_table_and_writes_compare_json") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .arg("compare")
        .arg(case("restitution"))
        .args(["--particles", "native,liggghts", "--quiet", "--out"])
        .arg(dir.path())
        .args(["--set", "scene.duration=0.12"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("restitution") && stdout.contains("liggghts"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("compare.json")).unwrap())
            .unwrap();
    let rel = json["metrics"]["restitution"]["relative_difference"]
        .as_f64()
        .unwrap();
    assert!(rel < 0.01, "{json}");
    assert_eq!(json["sides"][1]["particles"], "liggghts");
    assert!(dir.path().join("native/summary.json").is_file());
    assert!(dir.path().join("liggghts/summary.json").is_file());
}

#[test]
fn a_deck_liggghts_refuses_comes_back_with_its_message() {
    let Some(_serial) = liggghts_available("a_deck_liggghts_refuses_comes_back_with_its_message")
    else {
        return;
    };
    let scene = scene::from_str(HEAD_ON, Path::new("head_on.toml"), &[]).expect("scene");
    let mut p = head_on_particles();
    // Outside the box: LIGGGHTS's read_data cannot place it.
    p.position[1] = [0.5, 0.0, 0.0];
    let plan = Plan::with_particles(&scene, p).expect("plan");
    let dir = tempfile::tempdir().unwrap();
    let err = match LiggghtsLibrary::new(&plan, dir.path()) {
        Ok(_) => panic!("LIGGGHTS accepted an atom outside the box"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("ERROR"), "{err}");
    eprintln!("{err}");
}

/// These need no LIGGGHTS: the choices are refused before it is opened.
#[test]
fn unknown_particle_side_and_restart_with_liggghts_files_are_bad_usage() {
    let fluidize = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_fluidize"))
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let restitution = case("restitution");
    let restitution = restitution.to_str().unwrap();
    let (code, err) = fluidize(&["run", restitution, "--particles", "lammps", "--quiet"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--particles `lammps`: valid particle sides are native, liggghts"),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = fluidize(&[
        "run",
        restitution,
        "--particles",
        "liggghts-files",
        "--quiet",
        "--restart",
        "x/checkpoint.bin",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--particles liggghts-files writes no checkpoint"),
        "{err}"
    );
    let (code, err) = fluidize(&["compare", restitution, "--particles", "native", "--quiet"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--particles takes two sides"), "{err}");
}
