//! The commands of issue 15 ("nothing bad gets in"), as written, from the repository's
//! root: each is refused with exit 2 and a message naming the key or file, the value and
//! what is valid, before any work starts, and without hanging (every command has a
//! deadline: `/dev/zero` and `dem.threads = 1000000` used to hang).

mod common;

use common::{root, text};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The fluidize binary with `args`, from the repository's root, killed after 60 s.
fn fluidize_within(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run the fluidize binary");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("fluidize {args:?} did not end within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// `fluidize check CASE --set SET` exits 2 naming every fragment, with no panic.
fn refused(args: &[&str], fragments: &[&str]) {
    let o = fluidize_within(args);
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{args:?}: exit {:?}\n{err}",
        o.status
    );
    assert!(!err.contains("panicked"), "{args:?}: panic\n{err}");
    for f in fragments {
        assert!(
            err.contains(f),
            "{args:?}: stderr does not mention {f:?}:\n{err}"
        );
    }
}

/// `cases/restitution.toml` run at DEM step `dt` (s) with `dem.allow_unstable_step`, into
/// `out`.
fn restitution_at_unstable_step(dt: &str, out: &Path) -> Output {
    let step = format!("dem.time_step={dt}");
    fluidize_within(&[
        "run",
        "cases/restitution.toml",
        "--set",
        &step,
        "--set",
        "dem.allow_unstable_step=true",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
}

fn check_set(case: &str, set: &str, fragments: &[&str]) {
    let path = format!("cases/{case}.toml");
    let mut all = vec![path.as_str()];
    all.extend_from_slice(fragments);
    refused(&["check", &path, "--set", set], &all);
}

#[test]
fn item_1_a_huge_count_is_refused_before_allocating() {
    check_set(
        "restitution",
        "particles.0.count=1000000000000",
        &[
            "key `particles.0.count` = 1000000000000",
            "of memory",
            "at most",
        ],
    );
}

#[test]
fn item_2_a_nan_dem_step_is_refused() {
    check_set(
        "restitution",
        "materials.glass.density=1e-300",
        &[
            "key `dem.time_step`",
            "linear contact time evaluates to NaN s",
            "not a positive finite time",
        ],
    );
    check_set(
        "restitution",
        "particles.0.diameter=5e-324",
        &["key `particles.0.diameter` = 5e-324", "double precision"],
    );
}

#[test]
fn item_3_a_cell_product_that_wraps_is_refused() {
    check_set(
        "settling_sphere",
        "fluid.cells=[4294967296,4294967296,1]",
        &[
            "key `fluid.cells` = [4294967296, 4294967296, 1]",
            "at most 5e7",
        ],
    );
}

#[test]
fn item_4_saturating_step_counts_and_infinite_speed_bounds_are_refused() {
    for (set, key) in [
        ("scene.duration=1e300", "key `scene.duration` = 1e300"),
        ("dem.time_step=1e-300", "key `dem.time_step` = 1e-300"),
        (
            "materials.glass.youngs_modulus=1e300",
            "key `scene.duration` = 0.2",
        ),
    ] {
        check_set(
            "restitution",
            set,
            &[key, "more than the 1e12 a run can take"],
        );
    }
    for (set, key) in [
        (
            "scene.gravity=[0,0,-1e300]",
            "key `scene.gravity` = [0, 0, -1e300]",
        ),
        (
            "domain.max=[1e300,1e300,1e300]",
            "key `domain.max` = [1e300, 1e300, 1e300]",
        ),
        (
            "particles.0.velocity=[1e300,0,0]",
            "key `particles.0.velocity` = [1e300, 0, 0]",
        ),
    ] {
        check_set("restitution", set, &[key, "faster than light"]);
    }
}

#[test]
fn item_5_threads_beyond_the_machine_are_refused() {
    check_set(
        "restitution",
        "dem.threads=1000000",
        &["key `dem.threads` = 1000000", "cores; at most", "per core"],
    );
    let o = fluidize_within(&["check", "cases/restitution.toml", "--set", "dem.threads=2"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn item_6_devices_and_directories_are_not_read() {
    refused(
        &["check", "/dev/zero"],
        &["/dev/zero: cannot read the scene file: not a regular file (a character device)"],
    );
    refused(
        &["check", "cases"],
        &["cases: cannot read the scene file", "(a directory)"],
    );
}

#[test]
fn item_6_a_particle_file_that_is_a_device_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "[scene]\nname = \"s\"\nduration = 0.1\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.1, 0.1, 0.1]\n\
         [materials.glass]\ndensity = 2500.0\nyoungs_modulus = 1e7\npoisson_ratio = 0.3\nrestitution = 0.9\n\
         [[particles]]\nmaterial = \"glass\"\nfile = \"/dev/zero\"\n",
    )
    .unwrap();
    refused(
        &["check", scene.to_str().unwrap()],
        &[
            "key `particles.0.file`",
            "/dev/zero",
            "not a regular file (a character device)",
        ],
    );
}

#[test]
fn item_7_a_cylinder_narrower_than_the_particle_is_refused_by_run_and_check() {
    let wall = "walls=[{type=\"cylinder\",point=[0,0,0],axis=[0,0,1],radius=0.001}]";
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for args in [
        vec!["check", "cases/restitution.toml", "--set", wall],
        vec![
            "run",
            "cases/restitution.toml",
            "--set",
            wall,
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        refused(
            &args,
            &[
                "key `particles.0.region`",
                "starts against walls.0 (a cylinder of radius 0.001 m",
                "smaller than the particle's radius 0.005 m",
            ],
        );
    }
    assert!(
        !out.join("summary.json").exists(),
        "a refused run wrote a summary"
    );
}

#[test]
fn item_8_particles_behind_a_plane_wall_are_refused_by_check() {
    check_set(
        "restitution",
        "walls=[{type=\"plane\",point=[0,0,0.08],normal=[0,0,1]}]",
        &[
            "particle 0 of particles.0",
            "walls.0 (a plane through [0, 0, 0.08]",
            "behind the plane",
        ],
    );
}

#[test]
fn item_8_a_failed_run_says_what_it_wrote() {
    // A step far above the stable one, run anyway: the run-time checks stop it.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = restitution_at_unstable_step("4e-3", &out);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    if names.is_empty() {
        assert!(err.contains("nothing was written to"), "{err}");
    } else {
        let said = format!(
            "output so far kept in {}: {}",
            out.display(),
            names.join(", ")
        );
        assert!(err.contains(&said), "{said:?} not in\n{err}");
    }
}

#[test]
fn item_17_bench_with_its_default_relative_output_directory() {
    // `fluidize bench CASE` as the README gives it, from another working directory (a
    // temporary one) so that the default `out/bench` is relative: the LIGGGHTS runs (when
    // installed) get absolute paths, although they run in out/bench/liggghts.
    let cwd = tempfile::tempdir().unwrap();
    let case = root().join("cases/bench_pour.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_fluidize"))
        .args([
            "bench",
            case.to_str().unwrap(),
            "--set",
            "scene.duration=0.001",
            "--threads",
            "1",
        ])
        .current_dir(cwd.path())
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(cwd.path().join("out/bench/bench.json").is_file(), "{err}");
    if err.contains("liggghts:") {
        assert!(
            cwd.path().join("out/bench/liggghts/log.liggghts").is_file(),
            "{err}"
        );
    }
}

/// A scene in `dir` whose one particle group is read from `file`.
fn scene_with_file(dir: &std::path::Path, file: &str) -> std::path::PathBuf {
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        format!(
            "[scene]\nname = \"s\"\nduration = 0.1\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.1, 0.1, 0.1]\n\
             [materials.glass]\ndensity = 2500.0\nyoungs_modulus = 1e7\npoisson_ratio = 0.3\nrestitution = 0.9\n\
             [[particles]]\nmaterial = \"glass\"\nfile = \"{file}\"\n"
        ),
    )
    .unwrap();
    scene
}

#[test]
fn item_16_a_particle_csv_with_a_byte_order_mark_reads_as_without() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("p.csv"),
        "\u{feff}x,y,z,diameter\n0.05,0.05,0.05,0.01\n",
    )
    .unwrap();
    let scene = scene_with_file(dir.path(), "p.csv");
    let o = fluidize_within(&["check", scene.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn item_16_an_output_directory_that_cannot_be_used_names_out() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "").unwrap();
    let under_file = file.join("x");
    for (out, why) in [
        (file.to_str().unwrap(), "it exists and is not a directory"),
        (under_file.to_str().unwrap(), "cannot create the directory"),
    ] {
        for command in ["run", "compare"] {
            refused(
                &[command, "cases/restitution.toml", "--quiet", "--out", out],
                &[&format!("--out {out}: {why}")],
            );
        }
    }
}

#[test]
fn item_16_a_negative_stop_after_names_the_flag() {
    refused(
        &["run", "cases/restitution.toml", "--stop-after", "-5"],
        &["invalid value '-5' for '--stop-after <STEPS>'"],
    );
}

#[test]
fn item_16_the_speed_not_the_interval_is_blamed_when_one_step_is_too_long() {
    check_set(
        "settling_sphere",
        "fluid.initial_velocity=[0,0,1e7]",
        &[
            "key `fluid.initial_velocity` = [0, 0, 1e7]",
            "even one DEM step",
            "lower the speed",
        ],
    );
}

#[test]
fn item_10_an_unstable_step_that_gains_energy_stops_with_a_diagnosis() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = restitution_at_unstable_step("8e-4", &out);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "it completed:\n{err}");
    assert!(
        err.contains("the mechanical energy (kinetic + potential + elastic) rose to"),
        "{err}"
    );
    assert!(err.contains("a scene whose energy cannot grow"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed", "{summary}");
    assert_eq!(summary["failure"]["kind"], "energy_growth", "{summary}");
    // The check is printed by `check`, and a stable step completes.
    let o = fluidize_within(&["check", "cases/restitution.toml"]);
    assert!(
        text(&o.stdout).contains("mechanical energy          at most"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn the_particle_sweep_refuses_what_does_not_scale_with_the_box() {
    let out = tempfile::tempdir().unwrap();
    let (a, b) = (out.path().join("a"), out.path().join("b"));
    refused(
        &[
            "bench",
            "cases/fluidized_bed.toml",
            "--particles-sweep",
            "--out",
            a.to_str().unwrap(),
        ],
        &["cases/fluidized_bed.toml", "--particles-sweep", "[fluid]"],
    );
    refused(
        &[
            "bench",
            "cases/bench_pour.toml",
            "--particles-sweep",
            "--sweep-steps",
            "0",
            "--out",
            b.to_str().unwrap(),
        ],
        &["--sweep-steps 0", "at least one step"],
    );
}
