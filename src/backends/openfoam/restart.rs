//! Checkpoints of the OpenFOAM side: the copy of the solver's time directory a checkpoint
//! keeps beside checkpoint.bin (each file's size and hash in the checkpoint), checked and
//! put back into a new case as the time it starts from. The fields are written at 17
//! digits, so the restart continues bit for bit.

use super::OpenFoamError;
use std::path::{Path, PathBuf};

/// The copy of the solver's time directory a checkpoint keeps, beside checkpoint.bin.
pub const RESTART_DIR: &str = "openfoam.restart";
/// The checkpoint section that names that copy, its files and the side's fields.
pub const CHECKPOINT_SECTION: &str = "openfoam.restart";
/// Fields of the case the solver reads but never writes (set by every exchange): a
/// restart's time directory takes them from `0/`.
const READ_ONLY_FIELDS: [&str; 3] = ["ksl", "Us", "source"];

/// Where a restarted OpenFOAM side starts: a checkpoint's copy of the solver's time
/// directory, checked file by file against the checkpoint.
#[derive(Debug, Clone)]
pub struct OpenFoamResume {
    /// The copy (`DIR/openfoam.restart`).
    pub saved: PathBuf,
    /// The time directory's name in the case (OpenFOAM's `timeName`).
    pub time_name: String,
}

use crate::output::checkpoint::fnv1a_hex as hash;

/// The files under `dir` (relative paths, sorted) with their sizes and hashes.
fn file_list(dir: &Path) -> Result<serde_json::Map<String, serde_json::Value>, OpenFoamError> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for e in std::fs::read_dir(dir)? {
            let p = e?.path();
            if p.is_dir() {
                walk(root, &p, out)?;
            } else {
                out.push(p.strip_prefix(root).expect("under root").to_path_buf());
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    walk(dir, dir, &mut files).map_err(|e| OpenFoamError::io(dir, e))?;
    files.sort();
    let mut map = serde_json::Map::new();
    for f in files {
        let path = dir.join(&f);
        let bytes = std::fs::read(&path).map_err(|e| OpenFoamError::io(&path, e))?;
        map.insert(
            f.display().to_string(),
            serde_json::json!([bytes.len(), hash(&bytes)]),
        );
    }
    Ok(map)
}

/// Copies the tree `from` into `to` (created).
fn copy_tree(from: &Path, to: &Path) -> Result<(), OpenFoamError> {
    std::fs::create_dir_all(to).map_err(|e| OpenFoamError::io(to, e))?;
    for e in std::fs::read_dir(from).map_err(|e| OpenFoamError::io(from, e))? {
        let p = e.map_err(|e| OpenFoamError::io(from, e))?.path();
        let dest = to.join(p.file_name().expect("an entry has a name"));
        if p.is_dir() {
            copy_tree(&p, &dest)?;
        } else {
            std::fs::copy(&p, &dest).map_err(|e| OpenFoamError::io(&p, e))?;
        }
    }
    Ok(())
}

impl OpenFoamResume {
    /// The resume named by the checkpoint `cp` read from `checkpoint` (its copy in the same
    /// directory), refused unless every file is the one the checkpoint was written with.
    pub fn from_checkpoint(
        cp: &crate::output::checkpoint::Checkpoint,
        checkpoint: &Path,
    ) -> Result<OpenFoamResume, String> {
        let v = cp.get_json(CHECKPOINT_SECTION).map_err(|_| {
            format!("the checkpoint was not written by --fluid openfoam (it has no section {CHECKPOINT_SECTION}); restart it with the fluid side that wrote it")
        })?;
        let dir = checkpoint.parent().unwrap_or(Path::new("."));
        let saved = dir.join(v["dir"].as_str().unwrap_or(RESTART_DIR));
        let time_name = v["time_name"]
            .as_str()
            .ok_or_else(|| format!("section {CHECKPOINT_SECTION}: no time_name"))?
            .to_string();
        let have = file_list(&saved).map_err(|e| {
            format!(
                "OpenFOAM's fields written with the checkpoint ({}): {e}",
                saved.display()
            )
        })?;
        let want = v["files"].as_object().cloned().unwrap_or_default();
        if have != want {
            let differ: std::collections::BTreeSet<&String> = want
                .keys()
                .chain(have.keys())
                .filter(|k| have.get(*k) != want.get(*k))
                .collect();
            return Err(format!(
                "OpenFOAM's fields in {} are not the ones written with this checkpoint ({} differ or are missing): put back the pair written together",
                saved.display(),
                differ
                    .iter()
                    .take(4)
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        Ok(OpenFoamResume { saved, time_name })
    }
}

/// Copies the time directory the solver just wrote at `time` in `case_dir` to
/// `out/openfoam.restart` (replacing an older copy); the checkpoint's section naming it,
/// with its files' sizes and hashes.
pub(super) fn copy_fields(
    case_dir: &Path,
    time: f64,
    out: &Path,
) -> Result<serde_json::Value, OpenFoamError> {
    // The directory the solver just wrote: the time closest to ours.
    let mut best: Option<(f64, String)> = None;
    for e in std::fs::read_dir(case_dir).map_err(|e| OpenFoamError::io(case_dir, e))? {
        let e = e.map_err(|e| OpenFoamError::io(case_dir, e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if let (Ok(t), true) = (name.parse::<f64>(), e.path().is_dir()) {
            let d = (t - time).abs();
            if best.as_ref().is_none_or(|(b, _)| d < *b) {
                best = Some((d, name));
            }
        }
    }
    let tol = 1e-9 * time.abs().max(1e-12);
    let Some((_, name)) = best.filter(|(d, _)| *d <= tol) else {
        return Err(OpenFoamError::io(
            case_dir,
            std::io::Error::other(format!(
                "the solver wrote no time directory at t = {} s",
                time
            )),
        ));
    };
    let written = case_dir.join(&name);
    let dest = out.join(RESTART_DIR);
    let tmp = out.join(format!("{RESTART_DIR}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    copy_tree(&written, &tmp)?;
    let files = file_list(&tmp)?;
    let _ = std::fs::remove_dir_all(&dest);
    std::fs::rename(&tmp, &dest).map_err(|e| OpenFoamError::io(&dest, e))?;
    Ok(serde_json::json!({
        "dir": RESTART_DIR,
        "time_name": name,
        "files": files,
    }))
}

/// Puts the checkpoint's copy of the solver's fields into the freshly written case as the
/// time directory it starts from (with the fields the solver reads but never writes, from
/// `0/`), and starts the case there.
pub(super) fn resume_case(case_dir: &Path, r: &OpenFoamResume) -> Result<(), OpenFoamError> {
    let start = case_dir.join(&r.time_name);
    if start.exists() {
        std::fs::remove_dir_all(&start).map_err(|e| OpenFoamError::io(&start, e))?;
    }
    copy_tree(&r.saved, &start)?;
    for f in READ_ONLY_FIELDS {
        let from = case_dir.join("0").join(f);
        let to = start.join(f);
        if !to.exists() {
            std::fs::copy(&from, &to).map_err(|e| OpenFoamError::io(&from, e))?;
        }
    }
    let control = case_dir.join("system/controlDict");
    let text = std::fs::read_to_string(&control).map_err(|e| OpenFoamError::io(&control, e))?;
    let resumed = text.replace(
        "\nstartTime 0;\n",
        &format!("\nstartTime {};\n", r.time_name),
    );
    if resumed == text {
        return Err(OpenFoamError::io(
            &control,
            std::io::Error::other("no `startTime 0;` line to start the restart from"),
        ));
    }
    std::fs::write(&control, resumed).map_err(|e| OpenFoamError::io(&control, e))?;
    Ok(())
}
