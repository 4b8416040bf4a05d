//! Checkpoints of LIGGGHTS in-process: the checkpoint section that names LIGGGHTS's own
//! `write_restart` file (its size and hash) and the step it was written at, and the resume
//! read back from it, refused unless the file is the one written with the checkpoint
//! (src/backends/liggghts/library.rs says why a restart is exact).

use crate::output::checkpoint::Checkpoint;
use std::path::{Path, PathBuf};

/// LIGGGHTS's restart file, beside fluidize's checkpoint.bin.
pub const RESTART_FILE: &str = "liggghts.restart";
/// The checkpoint section that names the restart file and the side's counters.
pub const CHECKPOINT_SECTION: &str = "liggghts.restart";

/// Where a resumed in-process run starts: LIGGGHTS's restart file and what fluidize counted.
#[derive(Debug, Clone)]
pub struct Resume {
    /// The restart file (checked against the checkpoint's size and hash).
    pub file: PathBuf,
    /// DEM steps done.
    pub step: u64,
    /// Atoms in the file.
    pub atoms: usize,
}

pub(super) use crate::output::checkpoint::fnv1a_hex as file_hash;

impl Resume {
    /// The restart named by the checkpoint `cp` read from `checkpoint` (its file in the same
    /// directory), refused unless the file is the one the checkpoint was written with.
    pub fn from_checkpoint(cp: &Checkpoint, checkpoint: &Path) -> Result<Resume, String> {
        let v = cp.get_json(CHECKPOINT_SECTION).map_err(|_| {
            format!("the checkpoint was not written by --particles liggghts (it has no section {CHECKPOINT_SECTION}); restart it with the particle side that wrote it")
        })?;
        let name = v["file"].as_str().unwrap_or(RESTART_FILE);
        let dir = checkpoint.parent().unwrap_or(Path::new("."));
        let file = dir.join(name);
        let bytes = std::fs::read(&file).map_err(|e| {
            format!(
                "LIGGGHTS's restart file {} (written with the checkpoint): {e}",
                file.display()
            )
        })?;
        let (want_bytes, want_hash) = (v["bytes"].as_u64(), v["fnv1a"].as_str());
        if want_bytes != Some(bytes.len() as u64) || want_hash != Some(file_hash(&bytes).as_str()) {
            return Err(format!(
                "LIGGGHTS's restart file {} is not the one written with this checkpoint ({} bytes, the checkpoint says {}): put back the pair written together",
                file.display(),
                bytes.len(),
                want_bytes.map_or("nothing".into(), |b| b.to_string())
            ));
        }
        let (Some(step), Some(atoms)) = (v["step"].as_u64(), v["atoms"].as_u64()) else {
            return Err(format!(
                "section {CHECKPOINT_SECTION}: no step or atom count"
            ));
        };
        Ok(Resume {
            file,
            step,
            atoms: atoms as usize,
        })
    }
}
