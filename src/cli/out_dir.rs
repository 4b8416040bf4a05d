//! The output directory a subcommand is given (`--out DIR`, or its default), checked before
//! any work starts: created if missing, a directory, writable. The error names the flag, the
//! path and why it cannot be used (exit 2), instead of "File exists" after the run began.

use crate::cli::error::CliError;
use std::path::Path;

/// Creates `dir` if missing and checks that a file can be made in it.
pub fn prepare(flag: &'static str, dir: &Path) -> Result<(), CliError> {
    let bad = |reason: String| CliError::OutDir {
        flag,
        path: dir.to_path_buf(),
        reason,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(bad(
            "it exists and is not a directory: give a directory, or a path to create one at".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        bad(format!(
            "cannot create the directory ({e}): give a directory that can be created and written"
        ))
    })?;
    let probe = dir.join(format!(".fluidize-write-check-{}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| {
            bad(format!(
                "cannot write in the directory ({e}): give a writable one"
            ))
        })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}
