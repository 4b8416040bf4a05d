//! Particle frames for ParaView: one VTK XML PolyData file (`.vtp`) per frame with one
//! vertex per particle and its properties as point data, in binary (see data_array.rs).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::output::atomic::{io_error, write_atomic};
use crate::output::vtk::data_array::{f64_array, i32_array, i64_array};
use crate::output::xml::xml_escape;
use crate::output::OutputError;
use crate::particles::ParticleState;

/// Names of the point-data arrays every `.vtp` carries; extra arrays may not reuse them.
pub const STANDARD_ARRAYS: [&str; 6] = [
    "id",
    "radius",
    "diameter",
    "velocity",
    "angular_velocity",
    "material",
];

fn check_lengths(
    path: &Path,
    state: &ParticleState,
    extra: &[(&str, &[f64])],
) -> Result<(), OutputError> {
    let n = state.len();
    let arrays = [
        ("id", state.id.len()),
        ("velocity", state.velocity.len()),
        ("angular_velocity", state.angular_velocity.len()),
        ("radius", state.radius.len()),
        ("material", state.material.len()),
    ];
    for (name, len) in arrays {
        if len != n {
            return Err(io_error(
                path,
                format!("particle array '{name}' has {len} entries for {n} positions"),
            ));
        }
    }
    for (i, (name, values)) in extra.iter().enumerate() {
        if values.len() != n {
            return Err(io_error(
                path,
                format!(
                    "extra array '{name}' has {} values for {n} particles",
                    values.len()
                ),
            ));
        }
        if name.is_empty()
            || STANDARD_ARRAYS.contains(name)
            || extra[..i].iter().any(|(other, _)| other == name)
        {
            return Err(io_error(
                path,
                format!(
                    "extra array name '{name}' is empty or already used (standard arrays: {})",
                    STANDARD_ARRAYS.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// Writes the particles as VTK XML PolyData with binary arrays, atomically: positions as
/// Points, one Verts cell per particle, and point data `id` (Int64; ids are far below
/// 2^63), `radius` and `diameter` (m), `velocity` (m/s, 3 components), `angular_velocity`
/// (rad/s, 3 components), `material` (Int32, index into the scene's materials) and each
/// `extra` scalar array (one value per particle, in state order).
pub fn write_particles_vtp(
    path: &Path,
    state: &ParticleState,
    extra: &[(&str, &[f64])],
) -> Result<(), OutputError> {
    check_lengths(path, state, extra)?;
    write_atomic(path, |out| write_vtp_body(out, state, extra))
}

/// The components of 3-vectors in order, `x0 y0 z0 x1 ...`.
fn flat(vectors: &[[f64; 3]]) -> impl ExactSizeIterator<Item = f64> + '_ {
    vectors.as_flattened().iter().copied()
}

fn write_vtp_body(
    out: &mut BufWriter<File>,
    state: &ParticleState,
    extra: &[(&str, &[f64])],
) -> std::io::Result<()> {
    let n = state.len();
    writeln!(out, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        out,
        r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(out, "  <PolyData>")?;
    writeln!(
        out,
        r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">"#
    )?;
    writeln!(
        out,
        r#"      <PointData Scalars="radius" Vectors="velocity">"#
    )?;
    i64_array(out, "id", state.id.iter().map(|id| id.0 as i64))?;
    f64_array(out, "radius", 1, state.radius.iter().copied())?;
    f64_array(out, "diameter", 1, state.radius.iter().map(|r| 2.0 * r))?;
    f64_array(out, "velocity", 3, flat(&state.velocity))?;
    f64_array(out, "angular_velocity", 3, flat(&state.angular_velocity))?;
    i32_array(
        out,
        "material",
        state.material.iter().map(|&m| i32::from(m)),
    )?;
    for (name, values) in extra {
        f64_array(out, &xml_escape(name), 1, values.iter().copied())?;
    }
    writeln!(out, "      </PointData>")?;
    writeln!(out, "      <Points>")?;
    f64_array(out, "position", 3, flat(&state.position))?;
    writeln!(out, "      </Points>")?;
    writeln!(out, "      <Verts>")?;
    i64_array(out, "connectivity", (0..n).map(|k| k as i64))?;
    i64_array(out, "offsets", (1..n + 1).map(|k| k as i64))?;
    writeln!(out, "      </Verts>")?;
    writeln!(out, "    </Piece>")?;
    writeln!(out, "  </PolyData>")?;
    writeln!(out, "</VTKFile>")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::ParticleId;

    fn state(n: usize) -> ParticleState {
        ParticleState {
            id: (0..n as u64).map(|i| ParticleId(i + 10)).collect(),
            position: (0..n).map(|i| [i as f64, 0.1, -0.0]).collect(),
            velocity: vec![[1.0, 2.0, 3.0]; n],
            angular_velocity: vec![[0.0; 3]; n],
            radius: vec![1e-3; n],
            mass: vec![1.0; n],
            inertia: vec![1.0; n],
            material: vec![1; n],
        }
    }

    #[test]
    fn length_mismatches_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.vtp");
        let mut s = state(3);
        s.radius.pop();
        let err = write_particles_vtp(&path, &s, &[]).unwrap_err().to_string();
        assert!(err.contains("'radius' has 2 entries for 3"), "{err}");
        let s = state(3);
        let short = [1.0, 2.0];
        let err = write_particles_vtp(&path, &s, &[("force", &short)])
            .unwrap_err()
            .to_string();
        assert!(err.contains("'force' has 2 values for 3"), "{err}");
        let ok = [1.0, 2.0, 3.0];
        let err = write_particles_vtp(&path, &s, &[("radius", &ok)])
            .unwrap_err()
            .to_string();
        assert!(err.contains("already used"), "{err}");
        assert!(!path.exists());
    }

    #[test]
    fn empty_state_writes_a_valid_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.vtp");
        write_particles_vtp(&path, &ParticleState::default(), &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        roxmltree::Document::parse(&text).unwrap();
        assert!(text.contains(r#"NumberOfPoints="0""#));
    }
}
