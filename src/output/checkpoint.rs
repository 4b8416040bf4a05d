//! Checkpoints for bit-exact restarts: named sections (f64 arrays, u64 arrays, JSON values)
//! serialised with serde as postcard, framed by a header and a CRC-32, written atomically
//! and verified on read, so a truncated, corrupt or foreign file is refused naming it.
//!
//! File layout (integers of the frame little-endian):
//!
//! ```text
//! magic        8 bytes  b"FLDZCKPT"
//! version      u32      FORMAT_VERSION (1 was the hand-written layout of before; 2 had no
//!                       fingerprint of the plan, `engine::restart`)
//! body length  u64      bytes of the body
//! body                  postcard of the sections, a map by name (sorted) of
//!                       F64(Vec<f64>) | U64(Vec<u64>) | Json(compact JSON text)
//! checksum     u32      CRC-32 (IEEE, as zlib and PNG) of every byte before it
//! ```
//!
//! postcard (serde, a documented wire format stable since 1.0, maintained) writes an f64 as
//! its 8 bit-pattern bytes, so NaN payloads, -0.0 and subnormals come back exactly, and
//! integers and lengths as varints; rmp-serde (MessagePack) spends 9 bytes per f64 and is
//! looking for a maintainer; bincode is no longer maintained (its last release is a
//! compile error). crc32fast computes the checksum.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub(crate) use super::atomic::{io_error, write_atomic};
use super::OutputError;
use crate::vec3::Vec3;

/// Magic bytes at the start of every checkpoint.
pub const MAGIC: &[u8; 8] = b"FLDZCKPT";
/// The format version this build writes and the only one it reads.
pub const FORMAT_VERSION: u32 = 3;

/// magic + version + body length.
const HEADER_LEN: usize = 8 + 4 + 8;
const CHECKSUM_LEN: usize = 4;

/// FNV-1a 64 of `bytes`, as 16 hex digits: the identity of what a checkpoint names and
/// does not hold itself (the plan's parts, an external side's restart files). Not the
/// file's own checksum, which is CRC-32 (module doc).
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Flattens 3-vectors to `x0 y0 z0 x1 y1 z1 ...`.
pub fn flatten_vec3(vectors: &[Vec3]) -> Vec<f64> {
    vectors.iter().flatten().copied().collect()
}

/// The inverse of [`flatten_vec3`]; `None` when the length is not a multiple of 3.
pub fn unflatten_vec3(flat: &[f64]) -> Option<Vec<Vec3>> {
    if flat.len() % 3 != 0 {
        return None;
    }
    Some(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Section {
    F64(Vec<f64>),
    U64(Vec<u64>),
    Json(#[serde(with = "json_text")] serde_json::Value),
}

/// A JSON section is stored as its compact text (postcard is not self-describing, so it
/// cannot carry a `serde_json::Value` as such): the round trip of before.
mod json_text {
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(
        value: &serde_json::Value,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&value.to_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<serde_json::Value, D::Error> {
        let text = String::deserialize(deserializer)?;
        serde_json::from_str(&text).map_err(D::Error::custom)
    }
}

impl Section {
    fn kind_name(&self) -> &'static str {
        match self {
            Section::F64(_) => "f64 array",
            Section::U64(_) => "u64 array",
            Section::Json(_) => "JSON",
        }
    }
}

/// Named sections of restart state. Names are unique across kinds: putting a name again
/// replaces the earlier section, whatever its kind.
#[derive(Debug, Clone, Default)]
pub struct Checkpoint {
    sections: BTreeMap<String, Section>,
    /// The file this checkpoint was read from, for error messages.
    source: Option<PathBuf>,
}

impl Checkpoint {
    /// An empty checkpoint.
    pub fn new() -> Self {
        Self::default()
    }

    /// Stores an f64 array (bit-exact).
    pub fn put_f64(&mut self, name: &str, values: &[f64]) {
        self.sections
            .insert(name.to_string(), Section::F64(values.to_vec()));
    }

    /// Stores a u64 array.
    pub fn put_u64(&mut self, name: &str, values: &[u64]) {
        self.sections
            .insert(name.to_string(), Section::U64(values.to_vec()));
    }

    /// Stores a small structured value as JSON. Numbers keep serde_json's round trip
    /// (non-finite floats become null): put bit-exact floats in an f64 section instead.
    pub fn put_json(&mut self, name: &str, value: &serde_json::Value) {
        self.sections
            .insert(name.to_string(), Section::Json(value.clone()));
    }

    /// Stores 3-vectors as a flattened f64 array (see [`flatten_vec3`]).
    pub fn put_vec3(&mut self, name: &str, vectors: &[Vec3]) {
        self.sections
            .insert(name.to_string(), Section::F64(flatten_vec3(vectors)));
    }

    /// The f64 array `name`.
    pub fn get_f64(&self, name: &str) -> Result<&[f64], OutputError> {
        match self.sections.get(name) {
            Some(Section::F64(v)) => Ok(v),
            other => Err(self.lookup_error(name, "f64 array", other)),
        }
    }

    /// The u64 array `name`.
    pub fn get_u64(&self, name: &str) -> Result<&[u64], OutputError> {
        match self.sections.get(name) {
            Some(Section::U64(v)) => Ok(v),
            other => Err(self.lookup_error(name, "u64 array", other)),
        }
    }

    /// The JSON value `name`.
    pub fn get_json(&self, name: &str) -> Result<&serde_json::Value, OutputError> {
        match self.sections.get(name) {
            Some(Section::Json(v)) => Ok(v),
            other => Err(self.lookup_error(name, "JSON", other)),
        }
    }

    /// The 3-vectors stored by [`Checkpoint::put_vec3`].
    pub fn get_vec3(&self, name: &str) -> Result<Vec<Vec3>, OutputError> {
        let flat = self.get_f64(name)?;
        unflatten_vec3(flat).ok_or_else(|| {
            self.bad(format!(
                "section '{name}' holds {} values, not a multiple of 3 (expected 3-vectors)",
                flat.len()
            ))
        })
    }

    /// Names of all sections, sorted.
    pub fn section_names(&self) -> Vec<&str> {
        self.sections.keys().map(String::as_str).collect()
    }

    /// Whether a section called `name` exists (of any kind).
    pub fn contains(&self, name: &str) -> bool {
        self.sections.contains_key(name)
    }

    fn source_path(&self) -> PathBuf {
        self.source
            .clone()
            .unwrap_or_else(|| PathBuf::from("<checkpoint in memory>"))
    }

    fn bad(&self, reason: String) -> OutputError {
        OutputError::BadCheckpoint {
            path: self.source_path(),
            reason,
        }
    }

    fn lookup_error(&self, name: &str, wanted: &str, found: Option<&Section>) -> OutputError {
        match found {
            Some(section) => self.bad(format!(
                "section '{name}' is a {}, not a {wanted}",
                section.kind_name()
            )),
            None => {
                let present = if self.sections.is_empty() {
                    "none".to_string()
                } else {
                    self.section_names().join(", ")
                };
                self.bad(format!(
                    "no {wanted} section '{name}' (sections present: {present})"
                ))
            }
        }
    }

    /// Serialises to the byte layout described in the module doc.
    pub fn to_bytes(&self) -> Vec<u8> {
        let body = postcard::to_allocvec(&self.sections)
            .expect("postcard serialises a map of arrays and strings");
        let mut out = Vec::with_capacity(HEADER_LEN + body.len() + CHECKSUM_LEN);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        let checksum = crc32fast::hash(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        out
    }

    /// Writes the checkpoint atomically (`<path>.tmp`, then rename).
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        let bytes = self.to_bytes();
        write_atomic(path, |out| out.write_all(&bytes))
    }

    /// Reads and verifies a checkpoint written by [`Checkpoint::write`].
    pub fn read(path: &Path) -> Result<Self, OutputError> {
        let bytes = std::fs::read(path).map_err(|e| io_error(path, format!("cannot read: {e}")))?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses and verifies the bytes of a checkpoint; `path` is only used in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, OutputError> {
        let bad = |reason: String| OutputError::BadCheckpoint {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad(format!(
                "bad magic bytes (expected {:?}, found {:?})",
                String::from_utf8_lossy(MAGIC),
                String::from_utf8_lossy(&bytes[..bytes.len().min(MAGIC.len())])
            )));
        }
        if bytes.len() < MAGIC.len() + 4 {
            return Err(bad(format!(
                "truncated: {} bytes, shorter than the magic bytes and version",
                bytes.len()
            )));
        }
        let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        let version = u32_at(8);
        if version < FORMAT_VERSION {
            return Err(bad(format!(
                "format version {version}, written by an older version of fluidize: this build reads only version {FORMAT_VERSION}; rerun the case to get a checkpoint to restart from"
            )));
        }
        if version > FORMAT_VERSION {
            return Err(bad(format!(
                "format version {version}, written by a newer version of fluidize: this build reads only version {FORMAT_VERSION}"
            )));
        }
        if bytes.len() < HEADER_LEN + CHECKSUM_LEN {
            return Err(bad(format!(
                "truncated: {} bytes, shorter than the {HEADER_LEN}-byte header and the {CHECKSUM_LEN}-byte checksum",
                bytes.len()
            )));
        }
        let body_len = u64::from_le_bytes(bytes[12..HEADER_LEN].try_into().unwrap());
        let declared_len = body_len.saturating_add((HEADER_LEN + CHECKSUM_LEN) as u64);
        if declared_len != bytes.len() as u64 {
            let what = if (bytes.len() as u64) < declared_len {
                "truncated"
            } else {
                "trailing bytes"
            };
            return Err(bad(format!(
                "{what}: the header says {declared_len} bytes, the file has {}",
                bytes.len()
            )));
        }
        let body_end = bytes.len() - CHECKSUM_LEN;
        let stored = u32_at(body_end);
        let computed = crc32fast::hash(&bytes[..body_end]);
        if stored != computed {
            return Err(bad(format!(
                "checksum mismatch (stored CRC-32 {stored:#010x}, computed {computed:#010x}): the file is corrupt"
            )));
        }
        // The checksum matched, so a failure below is a writer bug, not corruption.
        let (sections, rest): (BTreeMap<String, Section>, &[u8]) =
            postcard::take_from_bytes(&bytes[HEADER_LEN..body_end])
                .map_err(|e| bad(format!("the sections cannot be decoded: {e}")))?;
        if !rest.is_empty() {
            return Err(bad(format!(
                "{} unexplained bytes after the {} sections",
                rest.len(),
                sections.len()
            )));
        }
        Ok(Self {
            sections,
            source: Some(path.to_path_buf()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn awkward_floats() -> Vec<f64> {
        vec![
            0.0,
            -0.0,
            1.0,
            -1.5e300,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0, // subnormal
            f64::from_bits(1),       // smallest subnormal
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::from_bits(0x7ff0_0000_dead_beef), // signalling NaN with a payload
            f64::from_bits(0xfff8_0000_0000_1234), // negative quiet NaN with a payload
            0.1 + 0.2,
        ]
    }

    fn sample() -> Checkpoint {
        let mut c = Checkpoint::new();
        c.put_f64("velocity", &awkward_floats());
        c.put_u64("id", &[0, 1, u64::MAX, 42]);
        c.put_f64("empty", &[]);
        c.put_json(
            "rng",
            &serde_json::json!({"state": [1u64, 2u64], "name": "xoshiro"}),
        );
        c.put_vec3("position", &[[1.0, 2.0, 3.0], [-0.0, 5e-324, 6.0]]);
        c
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.ckpt");
        let c = sample();
        c.write(&path).unwrap();
        assert!(!dir.path().join("state.ckpt.tmp").exists());
        let back = Checkpoint::read(&path).unwrap();
        assert_eq!(
            bits(back.get_f64("velocity").unwrap()),
            bits(&awkward_floats())
        );
        assert_eq!(back.get_u64("id").unwrap(), &[0, 1, u64::MAX, 42]);
        assert!(back.get_f64("empty").unwrap().is_empty());
        assert_eq!(back.get_json("rng").unwrap()["name"], "xoshiro");
        let pos = back.get_vec3("position").unwrap();
        assert_eq!(pos[1][0].to_bits(), (-0.0f64).to_bits());
        assert_eq!(pos[1][1].to_bits(), 1);
        assert_eq!(back.section_names(), c.section_names());
        // Writing what was read gives the same bytes.
        assert_eq!(back.to_bytes(), c.to_bytes());
    }

    #[test]
    fn missing_section_names_it_and_lists_the_others() {
        let c = sample();
        let err = c.get_f64("omega").unwrap_err().to_string();
        assert!(err.contains("'omega'"), "{err}");
        assert!(err.contains("empty, id, position, rng, velocity"), "{err}");
        let err = c.get_u64("velocity").unwrap_err().to_string();
        assert!(err.contains("is a f64 array, not a u64 array"), "{err}");
        let err = Checkpoint::new().get_json("x").unwrap_err().to_string();
        assert!(err.contains("sections present: none"), "{err}");
    }

    #[test]
    fn put_replaces_a_section_of_any_kind() {
        let mut c = Checkpoint::new();
        c.put_f64("a", &[1.0]);
        c.put_u64("a", &[2]);
        assert_eq!(c.get_u64("a").unwrap(), &[2]);
        assert!(c.get_f64("a").is_err());
        assert_eq!(c.section_names(), vec!["a"]);
    }

    fn read_err(bytes: &[u8]) -> String {
        match Checkpoint::from_bytes(bytes, Path::new("x.ckpt")) {
            Err(e @ OutputError::BadCheckpoint { .. }) => e.to_string(),
            other => panic!("expected BadCheckpoint, got {other:?}"),
        }
    }

    #[test]
    fn truncated_file_is_refused() {
        let bytes = sample().to_bytes();
        let err = read_err(&bytes[..bytes.len() - 5]);
        assert!(err.contains("truncated"), "{err}");
        assert!(err.contains("x.ckpt"), "{err}");
        let err = read_err(&bytes[..10]);
        assert!(err.contains("truncated"), "{err}");
        read_err(&[]);
    }

    #[test]
    fn bad_magic_is_refused() {
        let mut bytes = sample().to_bytes();
        bytes[0] = b'X';
        let err = read_err(&bytes);
        assert!(err.contains("bad magic"), "{err}");
    }

    #[test]
    fn bad_checksum_is_refused() {
        let mut bytes = sample().to_bytes();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x01;
        let err = read_err(&bytes);
        assert!(err.contains("checksum mismatch"), "{err}");
    }

    #[test]
    fn other_versions_are_refused_naming_both() {
        let mut bytes = sample().to_bytes();
        bytes[8..12].copy_from_slice(&7u32.to_le_bytes());
        let err = read_err(&bytes);
        assert!(err.contains("version 7"), "{err}");
        assert!(
            err.contains(&format!("only version {FORMAT_VERSION}")),
            "{err}"
        );
    }

    #[test]
    fn the_hand_written_format_of_before_is_refused_as_older() {
        // Version 1: magic, version, section count, file length, sections, FNV-1a 64.
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&1u32.to_le_bytes());
        bytes.extend_from_slice(&0u32.to_le_bytes());
        bytes.extend_from_slice(&32u64.to_le_bytes());
        bytes.extend_from_slice(&0xcbf2_9ce4_8422_2325u64.to_le_bytes());
        let err = read_err(&bytes);
        assert!(err.contains("written by an older version"), "{err}");
        assert!(err.contains("format version 1"), "{err}");
        assert!(err.contains("x.ckpt"), "{err}");
    }

    #[test]
    fn a_damaged_length_is_refused() {
        let mut bytes = sample().to_bytes();
        bytes[12] ^= 0x10;
        let err = read_err(&bytes);
        assert!(
            err.contains("truncated") || err.contains("trailing bytes"),
            "{err}"
        );
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let err = Checkpoint::read(Path::new("/nonexistent/dir/a.ckpt")).unwrap_err();
        assert!(matches!(err, OutputError::Io { .. }));
    }

    #[test]
    fn vec3_flattening_round_trips() {
        let v = vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]];
        let flat = flatten_vec3(&v);
        assert_eq!(flat, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(unflatten_vec3(&flat).unwrap(), v);
        assert!(unflatten_vec3(&[1.0, 2.0]).is_none());
        let mut c = Checkpoint::new();
        c.put_f64("odd", &[1.0, 2.0]);
        let err = c.get_vec3("odd").unwrap_err().to_string();
        assert!(err.contains("not a multiple of 3"), "{err}");
    }
}
