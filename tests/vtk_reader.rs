//! The VTK files read back: XML structure, array sizes and exact values (the binary
//! arrays decoded from their base64) checked with roxmltree, the `.pvd` collection's
//! frames, and, when `FLUIDIZE_VTK_PYTHON` is set, VTK's own `vtkXMLPolyDataReader` and
//! `vtkXMLImageDataReader` through Python.

use std::path::Path;
use std::process::Command;

use base64::Engine as _;
use fluidize::grid::Grid;
use fluidize::output::vtk::{write_fluid_vti, write_particles_vtp, CellField, PvdCollection};
use fluidize::particles::{ParticleId, ParticleState};

fn sample_state() -> ParticleState {
    ParticleState {
        id: [7u64, 3, 1_000_000_000_000, 0, 42]
            .into_iter()
            .map(ParticleId)
            .collect(),
        position: vec![
            [0.0, 0.0, 0.0],
            [0.1 + 0.2, -1.0 / 3.0, 2.5e-7],
            [1e-300, 123456.789, -0.0],
            [std::f64::consts::PI, -std::f64::consts::E, 1e300],
            [0.5, 0.25, 0.125],
        ],
        velocity: vec![
            [1.0, 2.0, 3.0],
            [-0.0, 1e-12, -9.81],
            [0.1, 0.2, 0.3],
            [4.9e-324, -1.7976931348623157e308, 0.0],
            [1.0 / 7.0, 2.0 / 7.0, 3.0 / 7.0],
        ],
        angular_velocity: vec![
            [0.0; 3],
            [10.0, -20.0, 30.5],
            [1e-5, 1e5, 1e15],
            [0.3, 0.0, -0.3],
            [2.0f64.sqrt(), 3.0f64.sqrt(), 5.0f64.sqrt()],
        ],
        radius: vec![1e-3, 1.234567890123456e-4, 5e-4, 2.0e-3 / 3.0, 0.1 + 0.2],
        mass: vec![1.0; 5],
        inertia: vec![1.0; 5],
        material: vec![0, 1, 2, 65535, 1],
    }
}

/// The data bytes of a binary DataArray: inline base64 of a UInt64 byte count (the files'
/// `header_type`), then the values, little-endian.
fn data(node: roxmltree::Node) -> Vec<u8> {
    let name = node.attribute("Name").unwrap_or("?");
    assert_eq!(node.attribute("format"), Some("binary"), "DataArray {name}");
    let text = node.text().unwrap_or("").trim();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(text)
        .unwrap_or_else(|e| panic!("DataArray {name}: not base64: {e}"));
    assert!(bytes.len() >= 8, "DataArray {name}: no byte count");
    let (count, data) = bytes.split_at(8);
    let count = u64::from_le_bytes(count.try_into().unwrap());
    assert_eq!(count as usize, data.len(), "DataArray {name}: byte count");
    data.to_vec()
}

/// The number of values of a binary DataArray, by its type.
fn value_count(node: roxmltree::Node) -> usize {
    let width = match node.attribute("type") {
        Some("Float64" | "Int64" | "UInt64") => 8,
        Some("Float32" | "Int32" | "UInt32") => 4,
        other => panic!("DataArray of type {other:?}"),
    };
    let bytes = data(node).len();
    assert_eq!(bytes % width, 0, "DataArray {:?}", node.attribute("Name"));
    bytes / width
}

fn f64s(node: roxmltree::Node) -> Vec<f64> {
    assert_eq!(node.attribute("type"), Some("Float64"));
    data(node)
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn i64s(node: roxmltree::Node) -> Vec<i64> {
    assert_eq!(node.attribute("type"), Some("Int64"));
    data(node)
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn i32s(node: roxmltree::Node) -> Vec<i32> {
    assert_eq!(node.attribute("type"), Some("Int32"));
    data(node)
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn assert_f64_exact(name: &str, back: &[f64], expected: &[f64]) {
    assert_eq!(back.len(), expected.len(), "{name}: number of values");
    for (i, (b, e)) in back.iter().zip(expected).enumerate() {
        assert_eq!(
            b.to_bits(),
            e.to_bits(),
            "{name}[{i}]: wrote {e:?}, read {b:?}"
        );
    }
}

fn flat(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

#[test]
fn vtp_structure_sizes_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("particles_000001.vtp");
    let state = sample_state();
    let n = state.len();
    let speed: Vec<f64> = state
        .velocity
        .iter()
        .map(|v| fluidize::vec3::norm(*v))
        .collect();
    let void = [0.4, 0.45, 5e-324, 1.0, -0.0];
    write_particles_vtp(
        &path,
        &state,
        &[("speed", &speed), ("void_fraction", &void)],
    )
    .unwrap();
    assert!(!dir.path().join("particles_000001.vtp.tmp").exists());

    let text = std::fs::read_to_string(&path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "VTKFile");
    assert_eq!(root.attribute("type"), Some("PolyData"));
    let piece = doc
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .expect("a Piece");
    assert_eq!(piece.attribute("NumberOfPoints"), Some("5"));
    assert_eq!(piece.attribute("NumberOfVerts"), Some("5"));

    let arrays: Vec<roxmltree::Node> = doc
        .descendants()
        .filter(|n| n.has_tag_name("DataArray"))
        .collect();
    let find = |parent: &str, name: &str| {
        *arrays
            .iter()
            .find(|a| {
                a.parent_element().unwrap().tag_name().name() == parent
                    && a.attribute("Name") == Some(name)
            })
            .unwrap_or_else(|| panic!("no {parent}/{name} DataArray"))
    };
    // Every array: declared components times the number of points (or cells).
    for a in &arrays {
        let components: usize = a
            .attribute("NumberOfComponents")
            .unwrap_or("1")
            .parse()
            .unwrap();
        assert_eq!(a.attribute("format"), Some("binary"));
        assert_eq!(
            value_count(*a),
            components * n,
            "DataArray {:?}",
            a.attribute("Name")
        );
    }
    let point_data: Vec<&str> = arrays
        .iter()
        .filter(|a| a.parent_element().unwrap().has_tag_name("PointData"))
        .map(|a| a.attribute("Name").unwrap())
        .collect();
    assert_eq!(
        point_data,
        [
            "id",
            "radius",
            "diameter",
            "velocity",
            "angular_velocity",
            "material",
            "speed",
            "void_fraction"
        ]
    );

    let position = find("Points", "position");
    assert_eq!(position.attribute("NumberOfComponents"), Some("3"));
    assert_eq!(position.attribute("type"), Some("Float64"));
    assert_f64_exact("position", &f64s(position), &flat(&state.position));
    let velocity = find("PointData", "velocity");
    assert_eq!(velocity.attribute("NumberOfComponents"), Some("3"));
    assert_f64_exact("velocity", &f64s(velocity), &flat(&state.velocity));
    let omega = find("PointData", "angular_velocity");
    assert_eq!(omega.attribute("NumberOfComponents"), Some("3"));
    assert_f64_exact(
        "angular_velocity",
        &f64s(omega),
        &flat(&state.angular_velocity),
    );
    assert_f64_exact("radius", &f64s(find("PointData", "radius")), &state.radius);
    let diameter: Vec<f64> = state.radius.iter().map(|r| 2.0 * r).collect();
    assert_f64_exact("diameter", &f64s(find("PointData", "diameter")), &diameter);
    assert_f64_exact("speed", &f64s(find("PointData", "speed")), &speed);
    assert_f64_exact(
        "void_fraction",
        &f64s(find("PointData", "void_fraction")),
        &void,
    );

    let id = find("PointData", "id");
    assert_eq!(id.attribute("type"), Some("Int64"));
    let ids: Vec<u64> = i64s(id).iter().map(|&v| v as u64).collect();
    assert_eq!(ids, state.id.iter().map(|i| i.0).collect::<Vec<_>>());
    let material = find("PointData", "material");
    assert_eq!(material.attribute("type"), Some("Int32"));
    let materials: Vec<u16> = i32s(material).iter().map(|&v| v as u16).collect();
    assert_eq!(materials, state.material);

    let connectivity: Vec<usize> = i64s(find("Verts", "connectivity"))
        .iter()
        .map(|&v| v as usize)
        .collect();
    assert_eq!(connectivity, (0..n).collect::<Vec<_>>());
    let offsets: Vec<usize> = i64s(find("Verts", "offsets"))
        .iter()
        .map(|&v| v as usize)
        .collect();
    assert_eq!(offsets, (1..=n).collect::<Vec<_>>());

    if let Some(python) = vtk_python() {
        check_with_vtk(&python, &path, &state);
    }
}

#[test]
fn pvd_lists_the_frames() {
    let dir = tempfile::tempdir().unwrap();
    let pvd_path = dir.path().join("particles.pvd");
    let mut pvd = PvdCollection::new(&pvd_path);
    let state = sample_state();
    let times = [0.0, 0.001, 0.1 + 0.2];
    for (i, &t) in times.iter().enumerate() {
        let name = format!("particles_{i:06}.vtp");
        write_particles_vtp(&dir.path().join(&name), &state, &[]).unwrap();
        pvd.add(t, &name).unwrap();
    }
    let text = std::fs::read_to_string(&pvd_path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert_eq!(doc.root_element().attribute("type"), Some("Collection"));
    let frames: Vec<(f64, String)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| {
            (
                n.attribute("timestep").unwrap().parse().unwrap(),
                n.attribute("file").unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        frames,
        times
            .iter()
            .enumerate()
            .map(|(i, &t)| (t, format!("particles_{i:06}.vtp")))
            .collect::<Vec<_>>()
    );
    for (_, file) in &frames {
        assert!(dir.path().join(file).exists(), "{file}");
    }

    // A restart at t = 0.001 keeps the first two frames.
    let resumed = PvdCollection::resume(&pvd_path, 0.001).unwrap();
    assert_eq!(resumed.entries().len(), 2);
    let text = std::fs::read_to_string(&pvd_path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert_eq!(
        doc.descendants()
            .filter(|n| n.has_tag_name("DataSet"))
            .count(),
        2
    );
    // (pip's vtk has no .pvd reader, that is ParaView's vtkPVDReader: XML check only.)
}

#[test]
fn vti_cell_fields_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fluid_000000001.vti");
    let grid = Grid::new([-0.5, 0.0, 0.25], [0.5, 2.0, 3.25], [2, 3, 4], [false; 3]);
    let n = grid.len();
    let mut pressure: Vec<f64> = (0..n).map(|c| 1e5 + c as f64 / 3.0).collect();
    pressure[1] = f64::NEG_INFINITY;
    pressure[2] = -0.0;
    pressure[3] = 5e-324;
    let velocity: Vec<f64> = (0..3 * n).map(|k| 0.1 * k as f64 - 1.0).collect();
    write_fluid_vti(
        &path,
        &grid,
        &[
            CellField {
                name: "pressure",
                components: 1,
                values: &pressure,
            },
            CellField {
                name: "velocity",
                components: 3,
                values: &velocity,
            },
        ],
    )
    .unwrap();

    let text = std::fs::read_to_string(&path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let image = doc
        .descendants()
        .find(|n| n.has_tag_name("ImageData"))
        .expect("an ImageData");
    assert_eq!(image.attribute("WholeExtent"), Some("0 2 0 3 0 4"));
    let arrays: Vec<roxmltree::Node> = doc
        .descendants()
        .filter(|n| n.has_tag_name("DataArray"))
        .collect();
    assert_eq!(arrays.len(), 2);
    assert!(arrays
        .iter()
        .all(|a| a.parent_element().unwrap().has_tag_name("CellData")));
    assert_eq!(arrays[0].attribute("Name"), Some("pressure"));
    assert_f64_exact("pressure", &f64s(arrays[0]), &pressure);
    assert_eq!(arrays[1].attribute("NumberOfComponents"), Some("3"));
    assert_f64_exact("velocity", &f64s(arrays[1]), &velocity);

    if let Some(python) = vtk_python() {
        let script = r#"
import sys, vtk
errors = []
class Catch:
    def __call__(self, caller, event):
        errors.append(event)
reader = vtk.vtkXMLImageDataReader()
reader.AddObserver("ErrorEvent", Catch())
reader.SetFileName(sys.argv[1])
reader.Update()
if errors or reader.GetErrorCode():
    sys.exit("vtkXMLImageDataReader failed: %s (error code %d)" % (errors, reader.GetErrorCode()))
image = reader.GetOutput()
cells = image.GetCellData()
p = cells.GetArray("pressure")
u = cells.GetArray("velocity")
print(image.GetNumberOfCells(), *image.GetDimensions(), *map(repr, image.GetOrigin()),
      *map(repr, image.GetSpacing()), u.GetNumberOfComponents(),
      *[repr(p.GetValue(i)) for i in range(p.GetNumberOfTuples())],
      *map(repr, u.GetTuple3(5)))
"#;
        let out = run_python(&python, script, &path);
        let fields: Vec<&str> = out.split_whitespace().collect();
        assert_eq!(
            fields.len(),
            11 + n + 3,
            "unexpected output from Python: {out}"
        );
        let number = |i: usize| -> f64 { fields[i].parse().unwrap() };
        assert_eq!(fields[0], n.to_string(), "cells read by VTK");
        assert_eq!(
            &fields[1..4],
            ["3", "4", "5"],
            "point dimensions read by VTK"
        );
        for axis in 0..3 {
            assert_eq!(number(4 + axis), grid.min[axis], "origin read by VTK");
            assert_eq!(number(7 + axis), grid.spacing[axis], "spacing read by VTK");
        }
        assert_eq!(fields[10], "3", "velocity components read by VTK");
        let back: Vec<f64> = (0..n).map(|i| number(11 + i)).collect();
        assert_f64_exact("pressure read by VTK", &back, &pressure);
        let u5: Vec<f64> = (0..3).map(|k| number(11 + n + k)).collect();
        assert_f64_exact("velocity[5] read by VTK", &u5, &velocity[15..18]);
    }
}

/// The Python interpreter to check the files with when `FLUIDIZE_VTK_PYTHON` is set: its
/// value names the interpreter, or is `1`, `true`, `yes` or empty for `python3`.
fn vtk_python() -> Option<String> {
    let value = std::env::var("FLUIDIZE_VTK_PYTHON").ok()?;
    let value = value.trim();
    Some(match value.to_ascii_lowercase().as_str() {
        "" | "1" | "true" | "yes" => "python3".to_string(),
        _ => value.to_string(),
    })
}

/// Runs `python -c script path` and returns its stdout; any failure (no interpreter, no
/// vtk module, a script error) fails the test: when asked to check, never skip.
fn run_python(python: &str, script: &str, path: &Path) -> String {
    let output = Command::new(python)
        .arg("-c")
        .arg(script)
        .arg(path)
        .output()
        .unwrap_or_else(|e| panic!("FLUIDIZE_VTK_PYTHON is set but `{python}` cannot be run: {e}"));
    assert!(
        output.status.success(),
        "FLUIDIZE_VTK_PYTHON is set but `{python} -c ...` failed ({}); is the vtk module installed (pip install vtk)?\nstdout:\n{}\nstderr:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

fn check_with_vtk(python: &str, path: &Path, state: &ParticleState) {
    let script = r#"
import sys, vtk
errors = []
class Catch:
    def __call__(self, caller, event):
        errors.append(event)
reader = vtk.vtkXMLPolyDataReader()
reader.AddObserver("ErrorEvent", Catch())
reader.SetFileName(sys.argv[1])
reader.Update()
if errors or reader.GetErrorCode():
    sys.exit("vtkXMLPolyDataReader failed: %s (error code %d)" % (errors, reader.GetErrorCode()))
poly = reader.GetOutput()
data = poly.GetPointData()
radius = data.GetArray("radius")
lo, hi = radius.GetRange()
velocity = data.GetArray("velocity")
print(poly.GetNumberOfPoints(), poly.GetNumberOfVerts(), repr(lo), repr(hi),
      velocity.GetNumberOfComponents(), repr(poly.GetPoint(1)[0]), data.GetNumberOfArrays())
"#;
    let out = run_python(python, script, path);
    let fields: Vec<&str> = out.split_whitespace().collect();
    assert_eq!(fields.len(), 7, "unexpected output from Python: {out}");
    let n = state.len();
    assert_eq!(fields[0], n.to_string(), "number of points read by VTK");
    assert_eq!(fields[1], n.to_string(), "number of verts read by VTK");
    let lo = state.radius.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = state
        .radius
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(
        fields[2].parse::<f64>().unwrap(),
        lo,
        "min radius read by VTK"
    );
    assert_eq!(
        fields[3].parse::<f64>().unwrap(),
        hi,
        "max radius read by VTK"
    );
    assert_eq!(fields[4], "3", "velocity components read by VTK");
    assert_eq!(
        fields[5].parse::<f64>().unwrap(),
        state.position[1][0],
        "x of point 1 read by VTK"
    );
    assert_eq!(fields[6], "8", "point-data arrays read by VTK");
}
