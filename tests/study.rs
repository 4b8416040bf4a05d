//! `fluidize study`: a small study of the restitution case (three DEM step fractions, each
//! run well under a second) through the library, its CSV, Pareto front, SVG and target;
//! and the command line: the case's default study, and each kind of bad input refused with
//! exit 2 and a message naming it.

mod common;

use common::{fluidize, root, text};
use fluidize::study::{self, Reference, StudyOptions, StudyReport};
use std::path::{Path, PathBuf};
use std::process::Output;

fn restitution() -> PathBuf {
    root().join("cases").join("restitution.toml")
}

fn small_study(out: &Path, target: f64) -> StudyReport {
    study::run(&StudyOptions {
        case: restitution(),
        vary: vec!["dem.auto_fraction=0.2,0.1,0.05".into()],
        target_error: Some(target),
        out: Some(out.to_path_buf()),
        ..Default::default()
    })
    .expect("the study runs")
}

#[test]
fn restitution_study_writes_csv_svg_front_and_target() {
    let dir = tempfile::tempdir().unwrap();
    let report = small_study(dir.path(), 0.01);
    assert_eq!(report.metric.name(), "restitution");
    assert!(matches!(report.reference, Reference::Formula(_)));

    // The CSV: a header with the varied key and the columns, one row per setting.
    let text = std::fs::read_to_string(dir.path().join(study::CSV_FILE)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "run,dem.auto_fraction,restitution,reference,error,wall_time_s,particle_steps,fluid_steps,pareto,status"
    );
    assert_eq!(lines.len(), 4, "{text}");
    let columns = lines[0].split(',').count();
    for (i, (line, value)) in lines[1..].iter().zip(["0.2", "0.1", "0.05"]).enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), columns, "{line}");
        assert_eq!(fields[0], format!("run_{i:03}"));
        assert_eq!(fields[1], value);
        assert_eq!(fields[3], "0.8", "the set restitution is the reference");
        assert_eq!(fields[9], "ok");
        let error: f64 = fields[4].parse().unwrap();
        let wall: f64 = fields[5].parse().unwrap();
        assert!(error.is_finite() && wall > 0.0, "{line}");
        assert!(dir.path().join(fields[0]).join("summary.json").is_file());
    }

    // Accuracy: the error shrinks with the step; the finest is the most accurate.
    let errors: Vec<f64> = report.rows.iter().map(|r| r.error).collect();
    assert!(errors[2] < errors[0], "{errors:?}");
    assert!(errors[2] <= errors[1], "{errors:?}");
    assert!(errors[2] < 0.01, "{errors:?}");
    let steps: Vec<u64> = report.rows.iter().map(|r| r.particle_steps).collect();
    assert!(steps[0] < steps[1] && steps[1] < steps[2], "{steps:?}");

    // The Pareto front: at least one run, and the most accurate run is on it.
    assert!(report.rows.iter().any(|r| r.pareto));
    assert!(report.rows[2].pareto);

    // The SVG is well-formed, with a point per run and the front ringed.
    let svg = std::fs::read_to_string(dir.path().join(study::SVG_FILE)).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let rings = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("highlight"))
        .count();
    assert_eq!(rings, report.rows.iter().filter(|r| r.pareto).count());
    for label in ["0: 0.2", "1: 0.1", "2: 0.05", "Pareto front"] {
        assert!(svg.contains(label), "legend lacks {label}");
    }

    // One number varies: the restitution and its reference against dem.auto_fraction.
    assert!(
        report.values_svg,
        "the report says study_values.svg was written"
    );
    let values = std::fs::read_to_string(dir.path().join(study::VALUES_SVG_FILE)).unwrap();
    roxmltree::Document::parse(&values).expect("well-formed SVG");
    for label in [
        "restitution against dem.auto_fraction",
        "restitution, runs",
        "reference: analytic, linear_restitution",
    ] {
        assert!(values.contains(label), "study_values.svg lacks {label}");
    }

    // The target: the cheapest of the runs that meet it.
    let t = report.target.as_ref().unwrap();
    let meeting: Vec<usize> = (0..3).filter(|&i| errors[i] <= 0.01).collect();
    let cheapest = *meeting
        .iter()
        .min_by(|&&a, &&b| {
            report.rows[a]
                .wall_time_s
                .total_cmp(&report.rows[b].wall_time_s)
        })
        .unwrap();
    assert_eq!(t.cheapest, Some(cheapest));
    assert_eq!(t.best, Some(2));
}

#[test]
fn an_unreachable_target_names_the_best_error() {
    let dir = tempfile::tempdir().unwrap();
    let report = small_study(dir.path(), 1e-9);
    let t = report.target.unwrap();
    assert_eq!(t.cheapest, None);
    assert_eq!(t.best, Some(2));
}

#[test]
fn finest_reference_is_the_last_run() {
    let dir = tempfile::tempdir().unwrap();
    let report = study::run(&StudyOptions {
        case: restitution(),
        vary: vec!["dem.auto_fraction=0.1,0.05".into()],
        reference: Some("finest".into()),
        out: Some(dir.path().to_path_buf()),
        ..Default::default()
    })
    .unwrap();
    let last = report.rows.last().unwrap();
    assert_eq!(last.error, 0.0);
    assert_eq!(report.rows[0].reference, last.value);
    assert!(report.rows[0].error > 0.0);
}

/// Exit code 2, every fragment in stderr, no panic.
fn assert_refused(o: &Output, fragments: &[&str]) {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for f in fragments {
        assert!(err.contains(f), "stderr does not mention {f:?}:\n{err}");
    }
}

#[test]
fn cli_runs_the_case_default_study() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = fluidize(&["study", "cases/restitution.toml", "--out", out]);
    let (stdout, stderr) = (text(&o.stdout), text(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("linear_restitution"), "{stdout}");
    assert!(stdout.contains("cheapest setting meeting it"), "{stdout}");
    assert!(
        stderr.contains("[1/5] run_000 dem.auto_fraction=0.2"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(dir.path().join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 6, "{csv}");
}

#[test]
fn cli_refuses_bad_studies_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let case = "cases/restitution.toml";
    let study = |extra: &[&str]| {
        let mut args = vec!["study", case, "--out", out];
        args.extend_from_slice(extra);
        fluidize(&args)
    };
    assert_refused(
        &study(&["--vary", "dem.auto_fractio=0.1,0.05"]),
        &["dem.auto_fractio", "unknown field", "auto_fraction"],
    );
    assert_refused(
        &study(&["--vary", "dem.auto_fraction="]),
        &["--vary `dem.auto_fraction=`", "empty"],
    );
    assert_refused(
        &study(&[
            "--vary",
            "dem.auto_fraction=0.1",
            "--metric",
            "terminal_velocity",
        ]),
        &[
            "terminal_velocity",
            "restitution, contact_time, impact_velocity",
        ],
    );
    assert_refused(
        &study(&[
            "--vary",
            "dem.auto_fraction=0.1",
            "--metric",
            "contact_time",
            "--reference",
            "analytic",
        ]),
        &["no analytic reference for `contact_time`"],
    );
    assert_refused(
        &study(&["--reference", "no/such/summary.json"]),
        &["no/such/summary.json", "analytic", "finest"],
    );
    // A value out of range in one setting stops the study before any run.
    assert_refused(
        &study(&["--vary", "dem.auto_fraction=0.1,0.5"]),
        &["dem.auto_fraction=0.5", "dem.auto_fraction"],
    );
    assert!(!dir.path().join("run_000").exists());
    // The study's metric must be one the case reports.
    assert_refused(
        &study(&[
            "--set",
            "study.metric=\"terminal_velocity\"",
            "--set",
            "study.reference_formula=\"schiller_naumann_terminal_velocity\"",
        ]),
        &[
            "terminal_velocity",
            "restitution, contact_time, impact_velocity",
        ],
    );
}

#[test]
fn the_study_section_is_validated_with_the_scene() {
    use fluidize::scene::{self, SceneError};
    let cases = [
        ("study.vary=[{key = \"dem.auto_fraction\", values = []}]", "study.vary.0.values"),
        ("study.vary=[{key = \"dem.\", values = [0.1]}]", "study.vary.0.key"),
        (
            "study.vary=[{key = \"dem.skin\", values = [0.1]}, {key = \"dem.skin\", values = [0.2]}]",
            "study.vary.1.key",
        ),
        ("study.reference={restitution = 0.0}", "study.reference.restitution"),
        ("study.reference={restitution = 0.8}", "study.reference_formula"),
        ("study.metric=\"contact_time\"", "study.reference_formula"),
        ("study.target_error=0", "study.target_error"),
    ];
    for (set, key) in cases {
        match scene::load(&restitution(), &[set.to_string()]) {
            Err(SceneError::OutOfRange { key: k, .. }) => assert_eq!(k, key, "--set {set}"),
            other => panic!("--set {set}: expected an error at {key}, got {other:?}"),
        }
    }
    // An unknown formula lists the valid ones.
    let e = scene::load(
        &restitution(),
        &["study.reference_formula=\"hertz\"".into()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("linear_restitution"), "{e}");
    // The study does not stop the scene from running otherwise: the Hertz model (whose
    // restitution is not exactly the set one) is refused by the study only.
    scene::load(&restitution(), &["contact.model=\"hertz\"".into()]).unwrap();
}

#[test]
fn cli_refuses_references_the_scene_cannot_feed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = fluidize(&[
        "study",
        "cases/restitution.toml",
        "--out",
        out,
        "--set",
        "contact.model=\"hertz\"",
    ]);
    assert_refused(&o, &["linear_restitution", "contact.model", "hertz"]);
    let o = fluidize(&[
        "study",
        "cases/restitution.toml",
        "--out",
        out,
        "--set",
        "study.reference_formula=\"ergun_pressure_drop\"",
        "--set",
        "study.metric=\"pressure_drop\"",
    ]);
    assert_refused(
        &o,
        &[
            "pressure_drop",
            "restitution, contact_time, impact_velocity",
        ],
    );
}

/// The particle side is a study axis (`backend.particles`, not a scene key): a side that
/// does not exist is refused before any run; `native` runs as without the axis. (Native
/// against LIGGGHTS on the same case: tests/liggghts_crosscheck.rs.) `[study] also` adds a
/// column per metric after `status`.
#[test]
fn particle_side_axis_and_also_columns() {
    let dir = tempfile::tempdir().unwrap();
    let err = study::run(&StudyOptions {
        case: restitution(),
        vary: vec!["backend.particles=native,lammps".into()],
        out: Some(dir.path().to_path_buf()),
        ..Default::default()
    })
    .expect_err("an unknown side is refused");
    let text = err.to_string();
    assert!(
        text.contains("lammps") && text.contains("native, liggghts"),
        "{text}"
    );
    assert!(!dir.path().join(study::CSV_FILE).exists());

    let report = study::run(&StudyOptions {
        case: restitution(),
        vary: vec!["backend.particles=native".into()],
        set: vec!["study.also=[\"contact_time\"]".into()],
        out: Some(dir.path().to_path_buf()),
        ..Default::default()
    })
    .expect("the study runs");
    assert_eq!(report.rows.len(), 1);
    assert!(report.rows[0].error < 5e-3, "{:?}", report.rows[0].error);
    let csv = std::fs::read_to_string(dir.path().join(study::CSV_FILE)).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].ends_with(",status,contact_time"), "{}", lines[0]);
    let contact_time: f64 = lines[1].rsplit(',').next().unwrap().parse().unwrap();
    // The linear contact of the case lasts about a millisecond.
    assert!(contact_time > 1e-4 && contact_time < 1e-2, "{contact_time}");
}
