//! Particles from a file: a CSV with a header naming the columns (x, y, z, diameter and
//! optionally vx, vy, vz), relative to the scene file; each sphere wholly inside the domain
//! and clear of every particle before it. Errors name the line.
//!
//! The `csv` crate splits the records (quoted fields included); blank lines and lines whose
//! first non-blank character is `#` are skipped, every field is trimmed, errors name the
//! file's own line, and the checks of the columns and numbers with their messages are this
//! file's.

use crate::particles::insert::messages::computed;
use crate::particles::insert::packing::Packing;
use crate::particles::InitialParticles;
use crate::scene::validate::{number, vector, AXES};
use crate::scene::{ParticleGroup, Scene, SceneError};
use crate::vec3::{self, Vec3};
use std::path::{Path, PathBuf};

/// Overlap of file-given particles tolerated, as a fraction of the sum of the radii: the
/// rounding of touching particles written with six significant digits.
pub const FILE_OVERLAP_TOLERANCE: f64 = 1e-6;

/// The columns of a particle file, by position in a row.
struct Columns {
    count: usize,
    position: [usize; 3],
    diameter: usize,
    velocity: Option<[usize; 3]>,
}

const COLUMN_NAMES: [&str; 7] = ["x", "y", "z", "diameter", "vx", "vy", "vz"];

impl Columns {
    fn parse(header: &csv::StringRecord) -> Result<Columns, String> {
        let names: Vec<&str> = header.iter().map(str::trim).collect();
        let mut at = [None; 7];
        for (i, name) in names.iter().enumerate() {
            let Some(c) = COLUMN_NAMES.iter().position(|n| n == name) else {
                let mut m = if name.parse::<f64>().is_ok() {
                    format!("`{name}` is a number, but the first line must be a header naming the columns")
                } else {
                    format!("unknown column `{name}`")
                };
                m.push_str(&format!("; valid columns: {}", COLUMN_NAMES.join(", ")));
                if let Some(c) = crate::scene::names::closest(name, &COLUMN_NAMES) {
                    m.push_str(&format!(" (did you mean `{c}`?)"));
                }
                m.push_str("; e.g. the header `x,y,z,diameter`");
                return Err(m);
            };
            if at[c].replace(i).is_some() {
                return Err(format!("column `{name}` is given twice"));
            }
        }
        let required = |c: usize| {
            at[c].ok_or_else(|| {
                format!(
                    "the header has no column `{}`; x, y, z and diameter are required",
                    COLUMN_NAMES[c]
                )
            })
        };
        let velocity = match (at[4], at[5], at[6]) {
            (Some(vx), Some(vy), Some(vz)) => Some([vx, vy, vz]),
            (None, None, None) => None,
            _ => return Err("give all three of vx, vy, vz, or none".into()),
        };
        Ok(Columns {
            count: names.len(),
            position: [required(0)?, required(1)?, required(2)?],
            diameter: required(3)?,
            velocity,
        })
    }
}

/// One particle of a file, with its line number.
struct Row {
    line: usize,
    position: Vec3,
    diameter: f64,
    velocity: Option<Vec3>,
}

fn parse_row(columns: &Columns, record: &csv::StringRecord) -> Result<Row, String> {
    let fields: Vec<&str> = record.iter().map(str::trim).collect();
    if fields.len() != columns.count {
        return Err(format!(
            "expected {} comma-separated values as in the header, found {}",
            columns.count,
            fields.len()
        ));
    }
    let value = |i: usize| -> Result<f64, String> {
        match fields[i].parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!(
                "`{}` in column {} is not a finite number",
                fields[i],
                i + 1
            )),
        }
    };
    let vector =
        |c: [usize; 3]| -> Result<Vec3, String> { Ok([value(c[0])?, value(c[1])?, value(c[2])?]) };
    Ok(Row {
        line: 0,
        position: vector(columns.position)?,
        diameter: value(columns.diameter)?,
        velocity: columns.velocity.map(vector).transpose()?,
    })
}

/// Reads a group's particle file: a CSV with a header, relative to the scene file.
pub fn read_file(
    scene: &Scene,
    key: &str,
    file: &Path,
    group: &ParticleGroup,
    group_starts: &[usize],
    out: &mut InitialParticles,
) -> Result<(), SceneError> {
    let path: PathBuf = scene.base_dir().join(file);
    let fail = |line: Option<usize>, message: String| SceneError::ReferencedFile {
        file: scene.source.clone(),
        key: format!("{key}.file"),
        referenced: path.clone(),
        message: match line {
            Some(line) => format!("line {line}: {message}"),
            None => message,
        },
    };
    let text = crate::scene::input_file::read_text(&path, crate::scene::input_file::MAX_DATA_BYTES)
        .map_err(|e| fail(None, format!("cannot read it: {e}")))?;
    // The lines the format skips (blank, or `#` first after blanks) emptied and CRLF ends as
    // LF: the csv reader then skips only empty lines, and a record's line is found from the
    // byte it starts at.
    let kept: Vec<&str> = text
        .lines()
        .map(|l| {
            let t = l.trim();
            if t.is_empty() || t.starts_with('#') {
                ""
            } else {
                l
            }
        })
        .collect();
    let kept = kept.join("\n");
    let bytes = kept.as_bytes();
    let (mut at, mut line) = (0usize, 1usize);
    let mut line_of = |start: u64| {
        let mut b = (start as usize).max(at);
        while bytes.get(b) == Some(&b'\n') {
            b += 1;
        }
        line += bytes[at..b].iter().filter(|c| **c == b'\n').count();
        at = b;
        line
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut records = reader.records().map(|record| {
        let record = record.map_err(|e| fail(None, format!("not a valid CSV file: {e}")))?;
        let start = record.position().map_or(0, |p| p.byte());
        Ok((line_of(start), record))
    });
    let (header_line, header) = records.next().transpose()?.ok_or_else(|| {
        fail(
            None,
            "the file is empty; it needs a header line naming the columns (x,y,z,diameter and optionally vx,vy,vz) \
             and one line per particle"
                .into(),
        )
    })?;
    let columns = Columns::parse(&header).map_err(|m| fail(Some(header_line), m))?;

    let domain = &scene.domain;
    let mut rows = Vec::new();
    for record in records {
        let (line, fields) = record?;
        let mut row = parse_row(&columns, &fields).map_err(|m| fail(Some(line), m))?;
        row.line = line;
        if row.diameter <= 0.0 {
            return Err(fail(
                Some(line),
                format!("diameter {} must be > 0", number(row.diameter)),
            ));
        }
        let r = 0.5 * row.diameter;
        if let Some(a) = (0..3)
            .find(|&a| row.position[a] - r < domain.min[a] || row.position[a] + r > domain.max[a])
        {
            return Err(fail(
                Some(line),
                format!(
                    "the particle at {} with diameter {} is not inside the domain {} .. {} on {}: \
                     the whole sphere must lie inside",
                    vector(row.position),
                    number(row.diameter),
                    vector(domain.min),
                    vector(domain.max),
                    AXES[a]
                ),
            ));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(fail(
            None,
            "the file has a header but no particle rows".into(),
        ));
    }

    let start = out.len();
    let largest = rows.iter().map(|r| r.diameter).fold(0.0, f64::max);
    let mut packing = Packing::new(out, largest);
    for row in &rows {
        let r = 0.5 * row.diameter;
        if let Some((j, overlap)) = packing.overlap(row.position, r, FILE_OVERLAP_TOLERANCE) {
            let other = if j >= start {
                format!("the particle on line {}", rows[j - start].line)
            } else {
                let g = group_starts.partition_point(|&s| s <= j) - 1;
                format!("particle {} of particles.{g}", j - group_starts[g])
            };
            let distance = vec3::norm(vec3::sub(row.position, packing.out.position[j]));
            return Err(fail(
                Some(row.line),
                format!(
                    "the particle at {} overlaps {other} by {} m (centres {} m apart, radii sum {} m); \
                     particles must not overlap at the start",
                    vector(row.position),
                    computed(overlap),
                    computed(distance),
                    computed(r + packing.out.radius[j])
                ),
            ));
        }
        packing.push(row.position, r);
    }
    out.velocity.extend(
        rows.iter()
            .map(|row| row.velocity.unwrap_or(group.velocity)),
    );
    Ok(())
}
