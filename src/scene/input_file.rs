//! Reading the files a scene consists of and refers to (the scene itself, particle CSV
//! files, velocity histories) with a size limit: only regular files, at most
//! [`MAX_SCENE_BYTES`] or [`MAX_DATA_BYTES`], so that `fluidize check /dev/zero` is refused
//! at once instead of reading forever. A UTF-8 byte-order mark is dropped.

use std::io::Read;
use std::path::Path;

/// The largest scene file read: 16 MiB (the shipped scenes are a few kB).
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// The largest data file read (a particle CSV, a velocity history): 1 GiB, about 15
/// million particles at 70 bytes a line.
pub const MAX_DATA_BYTES: u64 = 1 << 30;

/// The text of the regular file at `path`, at most `limit` bytes; the error says why not
/// (it names neither the file nor its key: the caller does).
pub fn read_text(path: &Path, limit: u64) -> Result<String, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err(format!(
            "not a regular file (a {}): only regular files are read",
            kind(&meta)
        ));
    }
    if meta.len() > limit {
        return Err(format!(
            "{} bytes, above the limit of {limit} bytes ({} MiB) for this kind of file",
            meta.len(),
            limit >> 20
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // `take`: a file that grows while it is read still stops at the limit.
    std::fs::File::open(path)
        .and_then(|f| f.take(limit + 1).read_to_end(&mut bytes))
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "it grew beyond the limit of {limit} bytes while it was read"
        ));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        format!(
            "not UTF-8 text (byte {} is not)",
            e.utf8_error().valid_up_to()
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

fn kind(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "directory"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else if t.is_fifo() {
        "named pipe"
    } else if t.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_large_files_and_marks() {
        let e = read_text(Path::new("/dev/zero"), MAX_SCENE_BYTES).unwrap_err();
        assert!(e.contains("not a regular file (a character device)"), "{e}");
        let dir = std::env::temp_dir().join(format!("fluidize-input-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_text(&dir, MAX_SCENE_BYTES).unwrap_err();
        assert!(e.contains("(a directory)"), "{e}");
        let big = dir.join("big.csv");
        std::fs::write(&big, vec![b'x'; 2048]).unwrap();
        let e = read_text(&big, 1024).unwrap_err();
        assert!(
            e.contains("2048 bytes, above the limit of 1024 bytes"),
            "{e}"
        );
        let bom = dir.join("bom.csv");
        std::fs::write(&bom, "\u{feff}x,y\n").unwrap();
        assert_eq!(read_text(&bom, 1024).unwrap(), "x,y\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
