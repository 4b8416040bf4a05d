//! One VTK XML `DataArray` in binary: inline base64 (`format="binary"`) of a UInt64 byte
//! count then the values, little-endian, as the files' `header_type` and `byte_order` say.
//!
//! Inline base64 rather than raw appended data: the file stays well-formed XML (any XML
//! tool, roxmltree in our tests, reads it) at 4/3 of the raw size, still smaller than the
//! ASCII of before; raw appended data would save that third but puts raw bytes after the
//! XML, which XML tools refuse. The `base64` crate encodes, streaming into the file.

use std::io::Write;

use base64::engine::general_purpose::STANDARD;
use base64::write::EncoderWriter;

/// Writes one `DataArray` element of `vtk_type` (`Float64`, `Int64`, `Int32`, ...) whose
/// values come as their little-endian bytes, `WIDTH` each.
fn binary_array<const WIDTH: usize>(
    out: &mut impl Write,
    vtk_type: &str,
    escaped_name: &str,
    components: usize,
    values: impl ExactSizeIterator<Item = [u8; WIDTH]>,
) -> std::io::Result<()> {
    writeln!(
        out,
        r#"        <DataArray type="{vtk_type}" Name="{escaped_name}" NumberOfComponents="{components}" format="binary">"#
    )?;
    out.write_all(b"          ")?;
    {
        let mut encoder = EncoderWriter::new(&mut *out, &STANDARD);
        encoder.write_all(&((values.len() * WIDTH) as u64).to_le_bytes())?;
        for v in values {
            encoder.write_all(&v)?;
        }
        encoder.finish()?;
    }
    writeln!(out)?;
    writeln!(out, "        </DataArray>")
}

/// A Float64 array of `values.len() / components` tuples (units are the caller's).
pub(crate) fn f64_array(
    out: &mut impl Write,
    escaped_name: &str,
    components: usize,
    values: impl ExactSizeIterator<Item = f64>,
) -> std::io::Result<()> {
    let bytes = values.map(f64::to_le_bytes);
    binary_array(out, "Float64", escaped_name, components, bytes)
}

/// A one-component Int64 array.
pub(crate) fn i64_array(
    out: &mut impl Write,
    escaped_name: &str,
    values: impl ExactSizeIterator<Item = i64>,
) -> std::io::Result<()> {
    binary_array(out, "Int64", escaped_name, 1, values.map(i64::to_le_bytes))
}

/// A one-component Int32 array.
pub(crate) fn i32_array(
    out: &mut impl Write,
    escaped_name: &str,
    values: impl ExactSizeIterator<Item = i32>,
) -> std::io::Result<()> {
    binary_array(out, "Int32", escaped_name, 1, values.map(i32::to_le_bytes))
}

/// Decoding for the tests of the writers: the bytes of a binary `DataArray`'s text after
/// its UInt64 byte count, checked against it.
#[cfg(test)]
pub(crate) fn decode(text: &str) -> Vec<u8> {
    use base64::Engine as _;
    let bytes = STANDARD.decode(text.trim()).expect("base64");
    let (count, data) = bytes.split_at(8);
    let count = u64::from_le_bytes(count.try_into().unwrap());
    assert_eq!(count as usize, data.len(), "byte count in the header");
    data.to_vec()
}

/// The f64 values of a binary Float64 `DataArray`'s text.
#[cfg(test)]
pub(crate) fn decode_f64(text: &str) -> Vec<f64> {
    decode(text)
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_bit_for_bit() {
        let values = [0.0, -0.0, 1.0 / 3.0, f64::NEG_INFINITY, f64::NAN, 5e-324];
        let mut out = Vec::new();
        f64_array(&mut out, "x", 2, values.iter().copied()).unwrap();
        let text = String::from_utf8(out).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        let node = doc.root_element();
        assert_eq!(node.attribute("format"), Some("binary"));
        assert_eq!(node.attribute("NumberOfComponents"), Some("2"));
        let back = decode_f64(node.text().unwrap());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&values));

        let mut out = Vec::new();
        i32_array(&mut out, "m", [1, -2, 65535].into_iter()).unwrap();
        let text = String::from_utf8(out).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        let data = decode(doc.root_element().text().unwrap());
        assert_eq!(data.len(), 12);
        assert_eq!(i32::from_le_bytes(data[4..8].try_into().unwrap()), -2);

        let mut out = Vec::new();
        i64_array(&mut out, "empty", std::iter::empty()).unwrap();
        let text = String::from_utf8(out).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        assert!(decode(doc.root_element().text().unwrap()).is_empty());
    }
}
