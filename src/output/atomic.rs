//! Writing a file atomically (a temporary file, synced, renamed over the target), shared by
//! every writer of the output layer, and the `Io` error that names the file.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use super::OutputError;

/// An `Io` error for `path`.
pub(crate) fn io_error(path: &Path, reason: impl std::fmt::Display) -> OutputError {
    OutputError::Io {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Temporary files made by this process so far: with the process id, each name is unique
/// to one write, so two runs (or two writers) sharing a directory never share `<path>.tmp`.
static TEMPORARIES: AtomicU64 = AtomicU64::new(0);

/// The temporary file of one write of `path`: `<path>.<pid>.<n>.tmp` beside it (the same
/// file system, so the rename is atomic).
fn temporary(path: &Path) -> std::path::PathBuf {
    let n = TEMPORARIES.fetch_add(1, Ordering::Relaxed);
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".{}.{n}.tmp", std::process::id()));
    path.with_file_name(name)
}

/// Writes a file atomically: `write` fills a temporary file of a unique name beside it
/// ([`temporary`]) through a buffered writer, the data is flushed and synced, then the
/// temporary file is renamed over `path`, so readers (and a run cut short) only ever see
/// the old or the new complete file.
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    write_atomic_io(path, write).map_err(|e| io_error(path, e))
}

/// [`write_atomic`] with the plain `io::Error` (its kind kept, the temporary file named in
/// its text), for the writers outside the output layer (compare.json, the exported
/// OpenFOAM case) that report through their own error types.
pub(crate) fn write_atomic_io(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temporary(path);
    let result = (|| {
        // create_new: never truncate a file someone else is writing.
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        let mut out = BufWriter::new(file);
        write(&mut out)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        std::io::Error::new(
            e.kind(),
            format!("cannot write (through {}): {e}", tmp.display()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn concurrent_writers_of_one_path_never_share_a_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shared.json");
        let texts: Vec<String> = (0..8).map(|k| format!("{k}").repeat(100_000)).collect();
        std::thread::scope(|scope| {
            for text in &texts {
                let path = &path;
                scope.spawn(move || {
                    for _ in 0..5 {
                        write_atomic(path, |out| out.write_all(text.as_bytes())).unwrap();
                    }
                });
            }
        });
        // One writer's complete text, and no temporary left behind.
        let got = std::fs::read_to_string(&path).unwrap();
        assert!(
            texts.contains(&got),
            "a mixed or cut file of {} bytes",
            got.len()
        );
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("shared.json")]);
        assert_ne!(temporary(&path), temporary(&path));
    }
}
