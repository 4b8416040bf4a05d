//! The collection files of a run (`particles.pvd`, `fluid.pvd`): the frames with their
//! simulated times, rewritten as each frame is added, cut back when a run is resumed.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::output::atomic::{io_error, write_atomic};
use crate::output::xml::{attribute, xml_escape};
use crate::output::OutputError;

/// One frame of a collection: simulated time (s) and the file name relative to the
/// collection file.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    pub time: f64,
    pub file: String,
}

/// The `particles.pvd` collection of a run: rewritten (atomically) each time a frame is
/// added, so a run cut short still leaves a valid collection of the frames written.
#[derive(Debug, Clone)]
pub struct PvdCollection {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl PvdCollection {
    /// An empty collection to be written at `path` (e.g. `out/case/particles.pvd`). Nothing
    /// is written until the first [`PvdCollection::add`].
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            entries: Vec::new(),
        }
    }

    /// The collection of a run being restarted at `up_to_time`: reads the existing file,
    /// keeps the frames with time `<= up_to_time` and rewrites it. A missing file gives an
    /// empty collection. Frame files beyond the restart time are left on disk (the resumed
    /// run overwrites them as it reaches them).
    pub fn resume(path: &Path, up_to_time: f64) -> Result<Self, OutputError> {
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Self::new(path)),
            Err(e) => return Err(io_error(path, format!("cannot read: {e}"))),
        };
        let mut collection = Self {
            path: path.to_path_buf(),
            entries: parse_pvd(&text).map_err(|reason| io_error(path, reason))?,
        };
        collection.entries.retain(|e| e.time <= up_to_time);
        collection.write()?;
        Ok(collection)
    }

    /// Adds a frame and rewrites the collection file.
    pub fn add(&mut self, time: f64, file_name: &str) -> Result<(), OutputError> {
        self.entries.push(PvdEntry {
            time,
            file: file_name.to_string(),
        });
        self.write()
    }

    /// The frames, in the order they were added.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// The collection file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write(&self) -> Result<(), OutputError> {
        let mut text = String::new();
        text.push_str("<?xml version=\"1.0\"?>\n");
        text.push_str(
            "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n",
        );
        text.push_str("  <Collection>\n");
        for e in &self.entries {
            let _ = writeln!(
                text,
                r#"    <DataSet timestep="{:?}" group="" part="0" file="{}"/>"#,
                e.time,
                xml_escape(&e.file)
            );
        }
        text.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(&self.path, |out| out.write_all(text.as_bytes()))
    }
}

/// Reads the `DataSet` entries of a collection file (ours, or one written the same way).
fn parse_pvd(text: &str) -> Result<Vec<PvdEntry>, String> {
    if !text.contains("type=\"Collection\"") {
        return Err("not a VTK collection file (no type=\"Collection\")".to_string());
    }
    let mut entries = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("<DataSet") {
        let tag_end = rest[start..]
            .find('>')
            .ok_or("unterminated <DataSet> tag")?
            + start;
        let tag = &rest[start + "<DataSet".len()..tag_end];
        let time_text = attribute(tag, "timestep").ok_or("a <DataSet> without timestep")?;
        let time = time_text
            .trim()
            .parse()
            .map_err(|_| format!("timestep {time_text:?} is not a number"))?;
        let file = attribute(tag, "file").ok_or("a <DataSet> without file")?;
        entries.push(PvdEntry { time, file });
        rest = &rest[tag_end..];
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pvd_is_valid_after_each_frame_and_resumes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("particles.pvd");
        let mut pvd = PvdCollection::new(&path);
        for (i, t) in [0.0, 0.1, 0.2, 0.30000000000000004].iter().enumerate() {
            pvd.add(*t, &format!("particles_{i:06}.vtp")).unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            let doc = roxmltree::Document::parse(&text).unwrap();
            let n = doc
                .descendants()
                .filter(|n| n.has_tag_name("DataSet"))
                .count();
            assert_eq!(n, i + 1);
        }
        pvd.add(0.4, "odd & \"name\".vtp").unwrap();
        let all = PvdCollection::resume(&path, 10.0).unwrap();
        assert_eq!(all.entries(), pvd.entries());
        let resumed = PvdCollection::resume(&path, 0.2).unwrap();
        assert_eq!(resumed.entries().len(), 3);
        assert_eq!(resumed.entries()[2].file, "particles_000002.vtp");
        // The file itself was cut back too.
        let reread = PvdCollection::resume(&path, 10.0).unwrap();
        assert_eq!(reread.entries(), resumed.entries());
        let missing = PvdCollection::resume(&dir.path().join("none.pvd"), 1.0).unwrap();
        assert!(missing.entries().is_empty());
    }

    #[test]
    fn pvd_parser_reads_other_attribute_orders() {
        let text = r#"<VTKFile type="Collection"><Collection>
            <DataSet file='a.vtp' part="0" timestep = "1.5e-3"/>
            <DataSet group="" timestep="2" file="b&amp;c.vtp"></DataSet>
        </Collection></VTKFile>"#;
        let entries = parse_pvd(text).unwrap();
        assert_eq!(
            entries,
            vec![
                PvdEntry {
                    time: 1.5e-3,
                    file: "a.vtp".into()
                },
                PvdEntry {
                    time: 2.0,
                    file: "b&c.vtp".into()
                },
            ]
        );
        assert!(parse_pvd("<VTKFile type=\"PolyData\"/>").is_err());
    }
}
