//! Fluid frames for ParaView: cell-centred fields on the structured grid as one VTK XML
//! ImageData file (`.vti`) per frame, in binary (see data_array.rs).

use std::io::Write;
use std::path::Path;

use crate::output::atomic::write_atomic;
use crate::output::vtk::data_array::f64_array;
use crate::output::xml::xml_escape;
use crate::output::OutputError;

/// One named cell field of the fluid: scalars (`components` 1) or vectors (3), flattened.
pub struct CellField<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: &'a [f64],
}

/// Writes cell-centred fluid fields on a structured grid as VTK XML ImageData (.vti) with
/// binary arrays, atomically: origin at the grid's min corner (m), spacing per axis (m),
/// one value (or 3-vector) per cell (CellData), x fastest.
pub fn write_fluid_vti(
    path: &Path,
    grid: &crate::grid::Grid,
    fields: &[CellField<'_>],
) -> Result<(), OutputError> {
    for f in fields {
        if f.values.len() != grid.len() * f.components {
            return Err(OutputError::Io {
                path: path.to_path_buf(),
                reason: format!(
                    "cell field `{}` has {} values, the grid needs {} x {}",
                    f.name,
                    f.values.len(),
                    grid.len(),
                    f.components
                ),
            });
        }
    }
    write_atomic(path, |out| {
        let [nx, ny, nz] = grid.cells;
        writeln!(out, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            out,
            r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(
            out,
            r#"  <ImageData WholeExtent="0 {nx} 0 {ny} 0 {nz}" Origin="{:?} {:?} {:?}" Spacing="{:?} {:?} {:?}">"#,
            grid.min[0],
            grid.min[1],
            grid.min[2],
            grid.spacing[0],
            grid.spacing[1],
            grid.spacing[2]
        )?;
        writeln!(out, r#"    <Piece Extent="0 {nx} 0 {ny} 0 {nz}">"#)?;
        writeln!(out, "      <CellData>")?;
        for f in fields {
            f64_array(
                out,
                &xml_escape(f.name),
                f.components,
                f.values.iter().copied(),
            )?;
        }
        writeln!(out, "      </CellData>")?;
        writeln!(out, "    </Piece>")?;
        writeln!(out, "  </ImageData>")?;
        writeln!(out, "</VTKFile>")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fluid_fields_write_as_image_data() {
        let grid = crate::grid::Grid::new([0.0; 3], [1.0, 2.0, 3.0], [2, 3, 4], [false; 3]);
        let eps: Vec<f64> = (0..grid.len()).map(|c| c as f64 / 24.0).collect();
        let u = vec![0.5; 3 * grid.len()];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("fluid.vti");
        write_fluid_vti(
            &path,
            &grid,
            &[
                CellField {
                    name: "void_fraction",
                    components: 1,
                    values: &eps,
                },
                CellField {
                    name: "velocity",
                    components: 3,
                    values: &u,
                },
            ],
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        let image = doc
            .descendants()
            .find(|n| n.has_tag_name("ImageData"))
            .unwrap();
        assert_eq!(image.attribute("WholeExtent"), Some("0 2 0 3 0 4"));
        let arrays: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("DataArray"))
            .collect();
        assert_eq!(arrays.len(), 2);
        assert_eq!(arrays[0].attribute("format"), Some("binary"));
        let values = crate::output::vtk::data_array::decode_f64(arrays[0].text().unwrap());
        assert_eq!(values, eps);
        assert!(write_fluid_vti(
            &path,
            &grid,
            &[CellField {
                name: "bad",
                components: 1,
                values: &u
            }]
        )
        .is_err());
    }
}
