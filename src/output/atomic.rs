//! Writing a file atomically (a temporary file, synced, renamed over the target), shared by
//! every writer of the output layer, and the `Io` error that names the file.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use super::OutputError;

/// An `Io` error for `path`.
pub(crate) fn io_error(path: &Path, reason: impl std::fmt::Display) -> OutputError {
    OutputError::Io {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Writes a file atomically: `write` fills `<path>.tmp` through a buffered writer, the
/// data is flushed and synced, then the temporary file is renamed over `path`, so readers
/// (and a run cut short) only ever see the old or the new complete file.
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let mut tmp_name = path.file_name().unwrap_or_default().to_os_string();
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut out = BufWriter::new(file);
        write(&mut out)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_error(
            path,
            format!("cannot write (through {}): {e}", tmp.display()),
        )
    })
}
