//! A LIGGGHTS 3.8 deck from the plan and its initial particles: the input script
//! `in.fluidize` ([`script`]) and a LAMMPS data file `particles.data` ([`data`], atom_style
//! granular), so that LIGGGHTS starts from exactly the particles the native side starts
//! from. Everything comes from the plan (the one source of the materials, the contact
//! settings, the walls, the box and the skin the native DEM runs with), never the scene.
//!
//! Mapping: one atom type per material (type = index + 1, materials in the plan's order,
//! as `InitialParticles::material`); atom id = particle index + 1; pair properties from the
//! plan's pair table (the mean of the two materials unless `[[material_pairs]]` overrides
//! them); box axes become `boundary` letters (`p` periodic, `f` otherwise) and the plan's
//! walls primitive `wall/gran` planes and cylinders (`xplane`/`yplane`/`zplane`,
//! `xcylinder`/`ycylinder`/`zcylinder`). Numbers are written with Rust's shortest
//! round-trip formatting, so they read back bit-for-bit.

mod data;
mod script;

pub use data::data_file;
pub use script::input_script;
pub(crate) use script::script_path;

use super::LiggghtsError;
use crate::particles::InitialParticles;
use crate::plan::Plan;
use std::path::{Path, PathBuf};

/// File name of the input script inside the deck directory.
pub const INPUT_FILE: &str = "in.fluidize";
/// File name of the data file inside the deck directory.
pub const DATA_FILE: &str = "particles.data";

/// A deck written to disk.
#[derive(Debug, Clone, PartialEq)]
pub struct DeckFiles {
    /// The directory holding the deck (absolute).
    pub dir: PathBuf,
    /// The input script, `dir/in.fluidize`.
    pub input: PathBuf,
    /// The data file, `dir/particles.data`.
    pub data: PathBuf,
    /// Number of particles (atoms) in the data file.
    pub particles: usize,
    /// DEM steps the deck runs.
    pub steps: u64,
    /// DEM time step, s.
    pub time_step: f64,
}

/// Writes `in.fluidize` and `particles.data` into `dir` (created if missing) for a run of
/// `steps` DEM steps of `dt` seconds of the plan's scene from `particles`.
pub fn write_deck(
    plan: &Plan,
    particles: &InitialParticles,
    dt: f64,
    steps: u64,
    dir: &Path,
) -> Result<DeckFiles, LiggghtsError> {
    std::fs::create_dir_all(dir).map_err(|source| LiggghtsError::Io {
        action: "creating the deck directory",
        path: dir.to_path_buf(),
        source,
    })?;
    let dir = std::path::absolute(dir).map_err(|source| LiggghtsError::Io {
        action: "resolving the deck directory",
        path: dir.to_path_buf(),
        source,
    })?;
    let input = dir.join(INPUT_FILE);
    let data = dir.join(DATA_FILE);
    let script = input_script(plan, particles, dt, steps, &data)?;
    let table = data_file(plan, particles)?;
    for (path, text) in [(&data, &table), (&input, &script)] {
        std::fs::write(path, text).map_err(|source| LiggghtsError::Io {
            action: "writing",
            path: path.clone(),
            source,
        })?;
    }
    Ok(DeckFiles {
        dir,
        input,
        data,
        particles: particles.len(),
        steps,
        time_step: dt,
    })
}

/// A number in the shorter of Rust's two round-trip forms (`0.003` or `3e-3`); both parse
/// with C's `atof` and LIGGGHTS's numeric check.
pub(crate) fn num(x: f64) -> String {
    let plain = format!("{x}");
    let sci = format!("{x:e}");
    if sci.len() < plain.len() {
        sci
    } else {
        plain
    }
}

/// The axes' letters in LIGGGHTS's commands.
pub(crate) const AXES: [char; 3] = ['x', 'y', 'z'];

#[cfg(test)]
pub(crate) mod tests;
