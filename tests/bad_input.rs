//! Bad input: each kind of mistake in a scene gets an error whose text names the file, the
//! key, the bad value and what would be valid. Never a panic.
//!
//! Scene files under `tests/bad/` carry their expected message as `#^ fragment` lines (each
//! fragment must appear in the error's text); `#! insert` means the scene is valid and the
//! error comes from inserting its particles, `#! plan` that it comes from planning it (a
//! derived number out of range). The other mistakes (overrides, missing files,
//! particle files) are tested one by one below.

mod common;

use common::fixtures::MINIMAL;
use fluidize::particles::insert::insert_particles;
use fluidize::plan::Plan;
use fluidize::scene::{self, SceneError};
use std::path::{Path, PathBuf};

fn assert_mentions(error: &str, fragments: &[&str], context: &str) {
    for f in fragments {
        assert!(
            error.contains(f),
            "{context}: the error does not mention {f:?}:\n  {error}"
        );
    }
}

/// Loads a scene file, then inserts its particles (`insert`), or plans it (`plan`); the
/// first error's text.
fn first_error(path: &Path, insert: bool, plan: bool) -> Result<String, String> {
    let scene = match scene::load(path, &[]) {
        Ok(s) => s,
        Err(e) if insert || plan => return Err(format!("the scene should be valid, but: {e}")),
        Err(e) => return Ok(e.to_string()),
    };
    if plan {
        return match Plan::new(&scene) {
            Ok(_) => Err("the scene was planned without error".into()),
            Err(e) => Ok(e.to_string()),
        };
    }
    if !insert {
        return Err("the scene loaded without error".into());
    }
    match insert_particles(&scene) {
        Ok(p) => Err(format!("{} particles were inserted without error", p.len())),
        Err(e) => Ok(e.to_string()),
    }
}

#[test]
fn every_bad_scene_file_gets_its_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 15, "only {} bad scene files", files.len());
    let mut failures = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let fragments: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("#^ ")).collect();
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            !fragments.is_empty(),
            "{name} has no `#^ expected message` line"
        );
        let insert = text.lines().any(|l| l.trim() == "#! insert");
        let plan = text.lines().any(|l| l.trim() == "#! plan");
        match first_error(path, insert, plan) {
            Err(why) => failures.push(format!("{name}: {why}")),
            Ok(error) => {
                for f in fragments.iter().copied().chain([name.as_ref()]) {
                    if !error.contains(f) {
                        failures.push(format!(
                            "{name}: the error does not mention {f:?}:\n    {error}"
                        ));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

fn from_str_error(text: &str, overrides: &[&str]) -> SceneError {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match scene::from_str(text, Path::new("cases/demo.toml"), &overrides) {
        Ok(_) => panic!("the scene with {overrides:?} loaded without error"),
        Err(e) => e,
    }
}

#[test]
fn override_into_a_missing_array_element() {
    let e = from_str_error(MINIMAL, &["particles.5.count=3"]).to_string();
    assert_mentions(
        &e,
        &[
            "cases/demo.toml",
            "--set `particles.5.count=3`",
            "index 5 is out of range",
            "1 elements",
        ],
        "--set particles.5.count=3",
    );
}

#[test]
fn override_into_a_number() {
    let e = from_str_error(MINIMAL, &["scene.duration.x=1"]).to_string();
    assert_mentions(
        &e,
        &[
            "cases/demo.toml",
            "--set `scene.duration.x=1`",
            "`scene.duration` is a float, not a table",
            "no key `x`",
        ],
        "--set scene.duration.x=1",
    );
}

#[test]
fn override_without_a_value() {
    let e = from_str_error(MINIMAL, &["nothing"]).to_string();
    assert_mentions(
        &e,
        &[
            "cases/demo.toml",
            "--set `nothing`",
            "expected KEY=VALUE",
            "--set scene.duration=0.5",
        ],
        "--set nothing",
    );
}

#[test]
fn override_with_a_bad_value_is_checked_like_the_file() {
    let e = from_str_error(MINIMAL, &["materials.glass.restitution=1.5"]).to_string();
    assert_mentions(
        &e,
        &[
            "cases/demo.toml",
            "key `materials.glass.restitution` = 1.5",
            "must be in (0, 1]",
        ],
        "--set materials.glass.restitution=1.5",
    );
    let e = from_str_error(MINIMAL, &["contact.model=herz"]).to_string();
    assert_mentions(
        &e,
        &[
            "key `contact.model`",
            "`herz`",
            "hertz, linear",
            "did you mean `hertz`?",
        ],
        "herz",
    );
}

#[test]
fn unreadable_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing.toml");
    let e = scene::load(&path, &[]).unwrap_err();
    assert!(matches!(e, SceneError::Unreadable { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &["missing.toml", "cannot read the scene file"],
        "load",
    );
}

#[test]
fn overlapping_particles_in_a_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bed.csv"),
        "# two spheres of 1 cm, 8 mm apart\nx, y, z, diameter\n0.05, 0.05, 0.02, 0.01\n0.05, 0.05, 0.028, 0.01\n",
    )
    .unwrap();
    let text = MINIMAL.replace("count = 100\ndiameter = 0.003", "file = \"bed.csv\"");
    let scene_path = dir.path().join("bed.toml");
    std::fs::write(&scene_path, text).unwrap();
    let scene = scene::load(&scene_path, &[]).unwrap_or_else(|e| panic!("{e}"));
    let e = insert_particles(&scene).unwrap_err();
    assert!(matches!(e, SceneError::ReferencedFile { .. }), "{e:?}");
    assert_mentions(
        &e.to_string(),
        &[
            "bed.toml",
            "key `particles.0.file`",
            "bed.csv",
            "line 4: the particle at [0.05, 0.05, 0.028]",
            "overlaps the particle on line 3 by 2.000e-3 m",
            "must not overlap",
        ],
        "overlapping file particles",
    );
}

#[test]
fn missing_particle_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = MINIMAL.replace("count = 100\ndiameter = 0.003", "file = \"nowhere.csv\"");
    let scene = scene::from_str(&text, &dir.path().join("scene.toml"), &[])
        .unwrap_or_else(|e| panic!("{e}"));
    let e = insert_particles(&scene).unwrap_err().to_string();
    assert_mentions(
        &e,
        &[
            "scene.toml",
            "key `particles.0.file`",
            "nowhere.csv",
            "cannot read it",
        ],
        "missing csv",
    );
}

#[test]
fn lattice_too_small_for_the_count() {
    let text = MINIMAL.replace(
        "diameter = 0.003",
        "diameter = 0.01\nplacement = \"lattice\"\nregion = { min = [0.0, 0.0, 0.0], max = [0.1, 0.1, 0.01] }",
    );
    let scene =
        scene::from_str(&text, Path::new("cases/demo.toml"), &[]).unwrap_or_else(|e| panic!("{e}"));
    let e = insert_particles(&scene).unwrap_err().to_string();
    assert_mentions(
        &e,
        &[
            "cases/demo.toml",
            "key `particles.0.count` = 100",
            "holds only 81 lattice sites (9 x 9 x 1",
            "at most 81",
        ],
        "lattice",
    );
}
