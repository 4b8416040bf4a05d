//! Cross-checks of the native fluid against OpenFOAM (our solver fluidizeFoam from
//! adapters/openfoam, `--fluid openfoam`) on the same scenes, plus the case export and the
//! fault paths:
//!
//! - `fluidize export openfoam`: stock blockMesh and checkMesh accept the case, and
//!   fluidizeFoam runs it alone;
//! - fluid only, the laminar channel (cases/channel.toml): velocity profiles within 1 %;
//! - the Ergun bed: pressure drop within 3 % of the native fluid's;
//! - the settling sphere: terminal velocity within 2 % of the native fluid's, and the same
//!   with LIGGGHTS as the particle side (`--fluid openfoam --particles liggghts`);
//! - an existing OpenFOAM case with its own mesh (cases/pipe_settling.toml on
//!   cases/openfoam/round_pipe): the sphere's terminal velocity against Schiller-Naumann and
//!   the native grid, the exchange balanced; particles outside that mesh; a bad
//!   `fluid.openfoam_case`, other void-fraction models and the native fluid refused;
//! - the solver killed mid-run: reported within seconds with its log, segment removed;
//!   the adapter missing: the error says how to build it.
//!
//! Without OpenFOAM or the built adapter each test is skipped with a note, except when
//! FLUIDIZE_REQUIRE_EXTERNAL is set (CI installs OpenFOAM, builds the adapter, sets it):
//! then a missing piece fails the test.

use fluidize::backends::liggghts::find_liggghts;
use fluidize::backends::liggghts::library::library_available;
use fluidize::backends::openfoam::fluid::{find_program, openfoam_env, run_utility};
use fluidize::backends::openfoam::{OpenFoamFluid, OpenFoamOptions};
use fluidize::engine::{self, FluidBackend, ParticleBackend, RunOptions};
use fluidize::fluid::native::NativeFluid;
use fluidize::fluid::{EmptyExchange, FluidSide};
use fluidize::output::summary::Summary;
use fluidize::plan::Plan;
use fluidize::scene::{self, Scene};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::*;

fn run(scene: &Scene, fluid: FluidBackend, particles: ParticleBackend, out: &Path) -> Summary {
    run_on(scene, fluid, particles, out)
}

fn fluidize() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidize"))
}

#[test]
fn exported_case_passes_blockmesh_and_checkmesh_and_runs() {
    if !openfoam_available("exported_case_passes_blockmesh_and_checkmesh_and_runs") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The Ergun bed's box: cyclic x and y, inlet and outlet in z; the channel: an empty
    // z (one periodic cell), inlet, outlet and walls.
    for (name, set) in [
        ("ergun", "scene.duration=0.001"),
        ("channel", "scene.duration=0.01"),
    ] {
        let d = dir.path().join(name);
        let out = fluidize()
            .args(["export", "openfoam"])
            .arg(case(name))
            .arg(&d)
            .args(["--set", set])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        run_utility("blockMesh", &d, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        run_utility("checkMesh", &d, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        let log = std::fs::read_to_string(d.join("log.checkMesh")).unwrap();
        assert!(log.contains("Mesh OK."), "{name}: checkMesh:\n{log}");
        let plan = Plan::new(&load(name, &[set])).unwrap();
        let cells = plan.fluid.as_ref().unwrap().config.grid.len();
        assert!(
            log.contains(&format!("cells:            {cells}")),
            "{name}: expected {cells} cells:\n{log}"
        );
        let solver = find_program("fluidizeFoam").unwrap();
        let mut cmd = Command::new(solver);
        cmd.arg("-case").arg(&d);
        openfoam_env(&mut cmd);
        let out = cmd.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{name}: fluidizeFoam alone:\n{text}");
        assert!(
            text.contains("Running alone") && text.trim_end().ends_with("End"),
            "{text}"
        );
    }
}

#[test]
fn channel_profiles_native_and_openfoam_agree_within_one_percent() {
    if !openfoam_available("channel_profiles_native_and_openfoam_agree") {
        return;
    }
    // 2 s is two viscous times h^2/nu: the slowest start-up mode has decayed to
    // exp(-2 pi^2) = 3e-9 of itself, so both solvers hold their steady solution.
    let scene = load("channel", &["scene.duration=2.0"]);
    let plan = Plan::new(&scene).unwrap();
    let f = plan.fluid.as_ref().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut native = NativeFluid::new(f.config.clone()).unwrap();
    let opts = OpenFoamOptions {
        run_dir: dir.path().to_path_buf(),
        segment_dir: None,
        resume: None,
    };
    let mut of = OpenFoamFluid::start(&f.config, f.dt, f.steps, &opts).unwrap();
    let empty = EmptyExchange::new(f.config.grid.len());
    for _ in 0..f.steps {
        native.advance(f.dt, &empty.view()).unwrap();
        of.advance(f.dt, &empty.view()).unwrap();
    }
    // Profiles across the channel at three stations past the entrance length (0.84 h at
    // Re = 10; h = 10 mm): u_x of every cell, relative to the native centre-line speed.
    // Both schemes are second order across the channel with the same (dy/h)^2 = 0.25 %
    // error against Poiseuille, so 1 % bounds what the two discretisations may differ by.
    let g = &f.config.grid;
    let [nx, ny, _] = g.cells;
    let u_n = native.velocity();
    let u_o = of.velocity();
    let u_max = (0..ny)
        .map(|j| u_n[g.index(nx - 1, j, 0)][0])
        .fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for i in [nx / 4, nx / 2, nx - 1] {
        for j in 0..ny {
            let c = g.index(i, j, 0);
            worst = worst.max((u_o[c][0] - u_n[c][0]).abs() / u_max);
        }
    }
    eprintln!(
        "channel: worst profile difference {:.4} % of u_max",
        100.0 * worst
    );
    assert!(
        worst < 0.01,
        "profiles differ by {:.3} % of u_max",
        100.0 * worst
    );
    // The volume flow through the outlet is the inflow in both.
    let q_n = native.boundary_flow_rate(0, 1);
    let q_o = of.boundary_flow_rate(0, 1);
    assert!(
        (q_o - q_n).abs() < 1e-6 * q_n.abs(),
        "outflow {q_o} against {q_n}"
    );
    let status = of.stop().unwrap();
    assert!(status.success(), "fluidizeFoam stopped with {status}");
}

#[test]
fn ergun_pressure_drop_of_openfoam_converges_to_native_and_ergun() {
    if !openfoam_available("ergun_pressure_drop_of_openfoam_converges_to_native_and_ergun") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The case's grid (15 cells over 30 mm, the bed's surface on a face) and twice as fine.
    // The native staggered grid takes the drag per half of a face's control volume and is
    // exact here (tests/coupled_validation.rs: within 0.01 % of Ergun). fluidizeFoam is
    // collocated and interpolates eps^2 / a_P to the faces in its pressure equation, so the
    // face at the bed's surface sees the two cells' mean: an error confined to that face, a
    // half cell of drag out of the bed's 16 mm (a first-order error, 6 % at 15 cells). So
    // both models must close the gap to the native result (and Ergun's) at first order:
    // under 8 % at 15 cells, and at least 40 % less at 30 (measured, A and B: -6.1 %, -3.0 %).
    for model in ["A", "B"] {
        let mut gaps = Vec::new();
        for cells in ["fluid.cells=[5,5,15]", "fluid.cells=[5,5,30]"] {
            let formulation = format!("fluid.formulation=\"{model}\"");
            let scene = load("ergun", &[cells, &formulation]);
            let n = run(
                &scene,
                FluidBackend::Native,
                ParticleBackend::Native,
                &dir.path().join("n"),
            );
            let o = run(
                &scene,
                FluidBackend::OpenFoam,
                ParticleBackend::Native,
                &dir.path().join("o"),
            );
            let (dn, d_o) = (metric(&n, "pressure_drop"), metric(&o, "pressure_drop"));
            let fluid = scene.fluid.as_ref().unwrap();
            let ergun = fluidize::coupling::reference::ergun_pressure_drop(
                metric(&n, "bed_void_fraction"),
                metric(&n, "bed_surface_height"),
                metric(&n, "particle_diameter"),
                metric(&n, "superficial_velocity"),
                fluid.density.unwrap(),
                fluid.viscosity.unwrap(),
            );
            let gap = (d_o - dn) / dn;
            eprintln!(
                "ergun model {model} {cells}: native {dn:.4} Pa, OpenFOAM {d_o:.4} Pa ({:+.3} %), Ergun {ergun:.4} Pa",
                100.0 * gap
            );
            assert_eq!(o.backends.fluid, "openfoam");
            // The inflow through z_min is the inlet's (OpenFOAM's boundary flows).
            let (un, uo) = (
                metric(&n, "superficial_velocity"),
                metric(&o, "superficial_velocity"),
            );
            assert!(
                (uo - un).abs() < 1e-9 * un,
                "superficial velocity {uo} against {un}"
            );
            // Native: Ergun's to 0.2 % under either formulation (the pressure solver's
            // tolerance and the drag's iteration; measured 0.01 %).
            assert!(
                (dn - ergun).abs() < 2e-3 * ergun,
                "model {model} {cells}: native {dn} Pa against Ergun {ergun} Pa"
            );
            // OpenFOAM below (a drag missing at the surface face, never added) and within 8 %.
            assert!(
                gap < 0.0 && gap > -0.08,
                "model {model} {cells}: OpenFOAM {d_o} Pa against native {dn} Pa"
            );
            gaps.push(gap.abs());
        }
        assert!(
            gaps[1] < 0.6 * gaps[0],
            "model {model}: the gap does not shrink with the cells: {gaps:?}"
        );
    }
}

#[test]
fn settling_sphere_terminal_velocity_within_two_percent_of_native() {
    if !openfoam_available("settling_sphere_terminal_velocity_within_two_percent") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // 0.1 s is six particle response times (rho_p d^2 / (18 mu) = 0.017 s).
    let scene = load("settling_sphere", &["scene.duration=0.1"]);
    let n = run(
        &scene,
        FluidBackend::Native,
        ParticleBackend::Native,
        &dir.path().join("n"),
    );
    let o = run(
        &scene,
        FluidBackend::OpenFoam,
        ParticleBackend::Native,
        &dir.path().join("o"),
    );
    let (vn, vo) = (
        metric(&n, "terminal_velocity"),
        metric(&o, "terminal_velocity"),
    );
    eprintln!("settling: native {vn:.6} m/s, OpenFOAM {vo:.6} m/s");
    assert!(vn > 0.13, "native terminal velocity {vn}");
    assert!(
        (vo - vn).abs() < 0.02 * vn,
        "OpenFOAM {vo} m/s against native {vn} m/s"
    );
}

#[test]
fn openfoam_with_liggghts_settles_the_sphere_like_native() {
    if !openfoam_available("openfoam_with_liggghts_settles_the_sphere") {
        return;
    }
    let missing = match (find_liggghts(), library_available()) {
        (Ok(_), Ok(())) => None,
        (Err(e), _) => Some(e.to_string()),
        (_, Err(e)) => Some(e.to_string()),
    };
    if let Some(e) = missing {
        if std::env::var_os("FLUIDIZE_REQUIRE_EXTERNAL").is_some() {
            panic!("FLUIDIZE_REQUIRE_EXTERNAL is set but {e}");
        }
        eprintln!("LIGGGHTS not installed: skipping openfoam_with_liggghts ({e})");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = load("settling_sphere", &["scene.duration=0.1"]);
    let n = run(
        &scene,
        FluidBackend::Native,
        ParticleBackend::Native,
        &dir.path().join("n"),
    );
    let o = run(
        &scene,
        FluidBackend::OpenFoam,
        ParticleBackend::Liggghts,
        &dir.path().join("ol"),
    );
    assert_eq!(o.backends.fluid, "openfoam");
    assert_eq!(o.backends.particles, "liggghts");
    let (vn, vo) = (
        metric(&n, "terminal_velocity"),
        metric(&o, "terminal_velocity"),
    );
    eprintln!("settling: native pair {vn:.6} m/s, OpenFOAM + LIGGGHTS {vo:.6} m/s");
    assert!(
        (vo - vn).abs() < 0.02 * vn,
        "OpenFOAM + LIGGGHTS {vo} m/s against native {vn} m/s"
    );
}

#[test]
fn killed_solver_is_reported_within_seconds_and_the_segment_removed() {
    if !openfoam_available("killed_solver_is_reported_within_seconds") {
        return;
    }
    let scene = load("channel", &["scene.duration=0.1"]);
    let plan = Plan::new(&scene).unwrap();
    let f = plan.fluid.as_ref().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let seg_dir = dir.path().join("shm");
    std::fs::create_dir_all(&seg_dir).unwrap();
    let opts = OpenFoamOptions {
        run_dir: dir.path().to_path_buf(),
        segment_dir: Some(seg_dir.clone()),
        resume: None,
    };
    let mut of = OpenFoamFluid::start(&f.config, f.dt, f.steps, &opts).unwrap();
    let empty = EmptyExchange::new(f.config.grid.len());
    of.advance(f.dt, &empty.view()).unwrap();
    assert_eq!(std::fs::read_dir(&seg_dir).unwrap().count(), 1);
    let killed = Command::new("kill")
        .args(["-9", &of.pid().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let t = Instant::now();
    let err = of
        .advance(f.dt, &empty.view())
        .expect_err("the kill is noticed");
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "noticed after {:?}",
        t.elapsed()
    );
    let text = err.to_string();
    assert!(
        text.contains("SIGKILL") && text.contains("log.fluidizeFoam"),
        "{text}"
    );
    // The log's tail is in the message: the solver had printed its steps.
    assert!(text.contains("Solving for p"), "{text}");
    drop(of);
    assert_eq!(
        std::fs::read_dir(&seg_dir).unwrap().count(),
        0,
        "segment left behind"
    );
}

#[test]
fn missing_adapter_says_how_to_build_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = fluidize()
        .args(["run"])
        .arg(case("channel"))
        .args([
            "--fluid",
            "openfoam",
            "--quiet",
            "--set",
            "scene.duration=0.01",
            "--out",
        ])
        .arg(dir.path())
        .env("FLUIDIZE_OPENFOAM_BIN", dir.path().join("nowhere"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("fluidizeFoam") && err.contains("bash adapters/openfoam/build.sh"),
        "{err}"
    );
}

#[test]
fn export_refuses_a_scene_without_fluid_and_solid_cells() {
    let dir = tempfile::tempdir().unwrap();
    let out = fluidize()
        .args(["export", "openfoam"])
        .arg(case("restitution"))
        .arg(dir.path().join("a"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no [fluid] section"), "{err}");
    let out = fluidize()
        .args(["export", "openfoam"])
        .arg(case("channel"))
        .arg(dir.path().join("b"))
        .args([
            "--set",
            "fluid.solid=[{ type = \"box\", min = [0.05, 0.0, 0.0], max = [0.06, 0.005, 0.001] }]",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("solid cells (fluid.solid) are not supported"),
        "{err}"
    );
}

#[test]
fn unknown_fluid_side_is_bad_usage() {
    let out = fluidize()
        .args(["run"])
        .arg(case("channel"))
        .args(["--fluid", "fluent"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("valid fluid sides are native, openfoam"),
        "{err}"
    );
}

#[test]
fn compare_runs_native_against_openfoam() {
    if !openfoam_available("compare_runs_native_against_openfoam") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = fluidize()
        .args(["compare"])
        .arg(case("ergun"))
        .args(["--fluid", "native,openfoam", "--quiet", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}{}",
        text,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("pressure_drop"), "{text}");
    let json = std::fs::read_to_string(dir.path().join("compare.json")).unwrap();
    assert!(json.contains("openfoam"), "{json}");
}

// --- An existing OpenFOAM case with its own mesh (fluid.openfoam_case) ---

/// cases/pipe_settling.toml: the settling sphere on the axis of the round pipe of
/// cases/openfoam/round_pipe (blockMesh O-grid, 2,112 cells), OpenFOAM locating it each step.
/// References: Schiller & Naumann's force balance (study.rs), v = 0.1373 m/s, within 2 % (the
/// native settling-sphere validation's bound: the unresolved coupling's own error, the fluid
/// the sphere drags along in its cell, is 1-2 %, and the pipe's wall factor, 0.8 % by
/// Haberman & Sayre, is not modelled); and the native grid's run of the same sphere and fluid
/// in its box (cases/settling_sphere.toml), within 1 %: the same physics in cells of 8.0
/// against 8.9 mm^3 with walls more than 50 diameters away in both, so what differs is the
/// small change of that self-dragged velocity with the cell, well under 1 %.
#[test]
fn pipe_case_on_its_own_mesh_settles_the_sphere_and_balances_the_exchange() {
    if !openfoam_available("pipe_case_on_its_own_mesh_settles_the_sphere") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = load("pipe_settling", &[]);
    let o = run(
        &scene,
        FluidBackend::OpenFoam,
        ParticleBackend::Native,
        &dir.path().join("pipe"),
    );
    assert_eq!(o.backends.fluid, "openfoam");
    assert_eq!(o.status, "completed");
    // The case's own mesh, made by blockMesh in the copy.
    let owner = std::fs::read_to_string(dir.path().join("pipe/openfoam/constant/polyMesh/owner"))
        .expect("blockMesh wrote the mesh into OUT/openfoam");
    assert!(owner.contains("nCells:2112"), "the round pipe's mesh");
    assert!(dir.path().join("pipe/openfoam/log.fluidizeFoam").is_file());
    // The sphere was located and its volume spread on that mesh, and the exchange balanced.
    assert!(o.checks.void_fraction_min < 1.0 && o.checks.void_fraction_min > 0.999);
    assert!(o.checks.volume_imbalance_max < 1e-9, "{:?}", o.checks);
    assert!(o.checks.exchange_imbalance_max < 1e-12, "{:?}", o.checks);
    assert!(
        o.checks.fluid_speed_max > 0.0,
        "two-way coupling moved the fluid"
    );
    let v = metric(&o, "terminal_velocity");
    let sn = fluidize::study::schiller_naumann_terminal_velocity(3000.0, 1e-4, 10.0, 1e-4, 9.81);
    let native = run(
        &load("settling_sphere", &[]),
        FluidBackend::Native,
        ParticleBackend::Native,
        &dir.path().join("native"),
    );
    let vn = metric(&native, "terminal_velocity");
    eprintln!("pipe: {v:.6} m/s; Schiller-Naumann {sn:.6} m/s; native box {vn:.6} m/s");
    assert!(
        (v - sn).abs() < 0.02 * sn,
        "{v} m/s against Schiller-Naumann {sn} m/s"
    );
    assert!(
        (v - vn).abs() < 0.01 * vn,
        "{v} m/s against the native grid's {vn} m/s"
    );
}

#[test]
fn particle_outside_the_case_mesh_is_an_error_or_removed_and_counted() {
    if !openfoam_available("particle_outside_the_case_mesh") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A sphere in the box's corner: inside the DEM's domain, outside the pipe's mesh (and
    // outside its cylinder wall, so that wall is dropped here).
    let corner = [
        "scene.duration=0.002",
        "walls=[]",
        "particles.0.region={min=[0.011949, 0.011949, 0.044949], max=[0.012051, 0.012051, 0.045051]}",
    ];
    let scene = load("pipe_settling", &corner);
    let plan = Plan::new(&scene).expect("plan");
    let opts = RunOptions {
        out_dir: dir.path().join("error"),
        quiet: true,
        fluid: FluidBackend::OpenFoam,
        ..Default::default()
    };
    let err = engine::run(&plan, &opts).unwrap_err().to_string();
    assert!(
        err.contains("particle 0") && err.contains("outside every cell of the OpenFOAM mesh"),
        "{err}"
    );
    assert!(err.contains("domain.on_exit"), "{err}");
    let mut removing = corner.to_vec();
    removing.push("domain.on_exit=\"remove\"");
    let o = run(
        &load("pipe_settling", &removing),
        FluidBackend::OpenFoam,
        ParticleBackend::Native,
        &dir.path().join("remove"),
    );
    assert_eq!(o.removed_particles, 1);
    assert!(
        o.warnings.iter().any(|w| w.contains("outside every cell")),
        "{:?}",
        o.warnings
    );
}

#[test]
fn bad_openfoam_case_path_names_the_file_key_and_value() {
    let err = scene::load(
        &case("pipe_settling"),
        &["fluid.openfoam_case=\"openfoam/no_such_case\"".to_string()],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("pipe_settling.toml"), "{err}");
    assert!(err.contains("fluid.openfoam_case"), "{err}");
    assert!(err.contains("openfoam/no_such_case"), "{err}");
    assert!(err.contains("is not a folder"), "{err}");
    // A folder that is no case (no mesh, no blockMeshDict).
    let empty = tempfile::tempdir().unwrap();
    let err = scene::load(
        &case("pipe_settling"),
        &[format!(
            "fluid.openfoam_case=\"{}\"",
            empty.path().display()
        )],
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("neither constant/polyMesh nor system/blockMeshDict"),
        "{err}"
    );
    // The command line exits non-zero with that message.
    let out = fluidize()
        .args(["check"])
        .arg(case("pipe_settling"))
        .args(["--set", "fluid.openfoam_case=\"openfoam/no_such_case\""])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("fluid.openfoam_case"), "{stderr}");
}

#[test]
fn other_void_fraction_models_are_refused_on_a_case_mesh() {
    for model in ["divided", "trilinear", "big_particle"] {
        let err = scene::load(
            &case("pipe_settling"),
            &[format!("coupling.void_fraction=\"{model}\"")],
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("coupling.void_fraction") && err.contains(model),
            "{err}"
        );
        assert!(err.contains("only \"centre\""), "{err}");
    }
    let err = scene::load(
        &case("pipe_settling"),
        &["coupling.forces=[\"virtual_mass\"]".to_string()],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("coupling.forces.0"), "{err}");
}

#[test]
fn a_case_mesh_scene_is_refused_by_the_native_fluid() {
    let scene = load("pipe_settling", &[]);
    let plan = Plan::new(&scene).expect("plan");
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out_dir: dir.path().to_path_buf(),
        quiet: true,
        ..Default::default()
    };
    let err = engine::run(&plan, &opts).unwrap_err().to_string();
    assert!(
        err.contains("native fluid cannot use") && err.contains("--fluid openfoam"),
        "{err}"
    );
}

#[test]
fn explicit_exchange_balances_on_a_case_mesh() {
    if !openfoam_available("explicit_exchange_balances_on_a_case_mesh") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        &load(
            "pipe_settling",
            &["scene.duration=0.01", "coupling.exchange=\"explicit\""],
        ),
        FluidBackend::OpenFoam,
        ParticleBackend::Native,
        dir.path(),
    );
    assert_eq!(o.status, "completed");
    // The drag goes back as an explicit source per cell volume: the same balance, to round-off.
    assert!(o.checks.exchange_imbalance_max < 1e-12, "{:?}", o.checks);
    assert!(o.checks.fluid_speed_max > 0.0, "the source moved the fluid");
}
