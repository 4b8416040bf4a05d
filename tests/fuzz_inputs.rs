//! Property tests of the two readers of outside bytes, the scene loader and the checkpoint
//! reader: whatever they are given -- arbitrary bytes, a shipped scene with keys deleted or
//! values replaced by random numbers, strings and shapes, a checkpoint truncated, bit
//! flipped or with a rewritten body under a valid frame -- they answer with an error (or a
//! valid result), never a panic. A scene that loads is planned too, and a checkpoint that
//! reads is restarted from, so the checks downstream of the readers are covered as well.
//!
//! Bounded: a fixed number of cases per property (see `config`), the whole file well under
//! 10 s in release. proptest prints the smallest failing input when one panics.

use fluidize::engine::{self, RunOptions, CHECKPOINT_FILE};
use fluidize::output::checkpoint::Checkpoint;
use fluidize::plan::Plan;
use fluidize::scene;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        // Nothing written into the repository when a case fails: the failure prints it.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every shipped scene: its path and its text.
fn shipped_scenes() -> &'static [(PathBuf, String)] {
    static SCENES: OnceLock<Vec<(PathBuf, String)>> = OnceLock::new();
    SCENES.get_or_init(|| {
        let mut scenes: Vec<(PathBuf, String)> = std::fs::read_dir(root().join("cases"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| {
                let text = std::fs::read_to_string(&p).unwrap();
                (p, text)
            })
            .collect();
        scenes.sort();
        assert!(scenes.len() >= 10, "the shipped cases are missing");
        scenes
    })
}

/// Loads a scene from text and, when it is valid, plans it: either may refuse, neither may
/// panic.
fn load_and_plan(text: &str, path: &Path) {
    if let Ok(sc) = scene::from_str(text, path, &[]) {
        let _ = Plan::new(&sc);
    }
}

/// One step of a path into a TOML document.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// The path of every value in `v` (tables and arrays included), depth first.
fn paths(v: &toml::Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, child) in t {
                at.push(Step::Key(k.clone()));
                out.push(at.clone());
                paths(child, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                at.push(Step::Index(i));
                out.push(at.clone());
                paths(child, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

/// The value a mutation puts in place of another.
#[derive(Debug, Clone)]
enum Replacement {
    Delete,
    Float(f64),
    Integer(i64),
    Text(String),
    Bool(bool),
    EmptyTable,
    Floats(Vec<f64>),
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        -10.0..10.0f64,
        Just(0.0),
        Just(-1.0),
        Just(1e-300),
        Just(1e300),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
    ]
}

fn replacement() -> impl Strategy<Value = Replacement> {
    prop_oneof![
        3 => Just(Replacement::Delete),
        3 => number().prop_map(Replacement::Float),
        2 => prop_oneof![any::<i64>(), -3..1_000_000i64].prop_map(Replacement::Integer),
        2 => "[a-z_ ]{0,12}".prop_map(Replacement::Text),
        1 => any::<bool>().prop_map(Replacement::Bool),
        1 => Just(Replacement::EmptyTable),
        1 => prop::collection::vec(number(), 0..5).prop_map(Replacement::Floats),
    ]
}

/// Applies `r` at `path` in `doc` (a path that no longer exists after an earlier mutation
/// is skipped).
fn mutate(doc: &mut toml::Value, path: &[Step], r: &Replacement) {
    let Some((last, parents)) = path.split_last() else {
        return;
    };
    let mut v = doc;
    for s in parents {
        let next = match (s, v) {
            (Step::Key(k), toml::Value::Table(t)) => t.get_mut(k),
            (Step::Index(i), toml::Value::Array(a)) => a.get_mut(*i),
            _ => None,
        };
        match next {
            Some(n) => v = n,
            None => return,
        }
    }
    let new = match r {
        Replacement::Delete => None,
        Replacement::Float(x) => Some(toml::Value::Float(*x)),
        Replacement::Integer(n) => Some(toml::Value::Integer(*n)),
        Replacement::Text(s) => Some(toml::Value::String(s.clone())),
        Replacement::Bool(b) => Some(toml::Value::Boolean(*b)),
        Replacement::EmptyTable => Some(toml::Value::Table(toml::Table::new())),
        Replacement::Floats(xs) => Some(toml::Value::Array(
            xs.iter().map(|x| toml::Value::Float(*x)).collect(),
        )),
    };
    match (last, v, new) {
        (Step::Key(k), toml::Value::Table(t), None) => {
            t.remove(k);
        }
        (Step::Key(k), toml::Value::Table(t), Some(n)) => {
            t.insert(k.clone(), n);
        }
        (Step::Index(i), toml::Value::Array(a), None) if *i < a.len() => {
            a.remove(*i);
        }
        (Step::Index(i), toml::Value::Array(a), Some(n)) if *i < a.len() => {
            a[*i] = n;
        }
        _ => {}
    }
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn arbitrary_bytes_as_a_scene_are_an_error_never_a_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..512)
    ) {
        let path = root().join("cases").join("fuzz.toml");
        let text = String::from_utf8_lossy(&bytes);
        prop_assert!(scene::from_str(&text, &path, &[]).is_err());
    }

    #[test]
    fn arbitrary_toml_like_text_as_a_scene_is_an_error_never_a_panic(
        text in "(\\[[a-z_.]{1,12}\\]\n|[a-z_]{1,12} = (-?[0-9.e]{1,8}|\"[a-z]{0,6}\"|\\[[0-9., ]{0,12}\\]|true)\n){0,12}"
    ) {
        let path = root().join("cases").join("fuzz.toml");
        load_and_plan(&text, &path);
    }
}

proptest! {
    #![proptest_config(config(384))]

    #[test]
    fn mutated_shipped_scenes_are_refused_or_valid_never_a_panic(
        scene_pick in any::<prop::sample::Index>(),
        mutations in prop::collection::vec(
            (any::<prop::sample::Index>(), replacement()), 1..4
        ),
    ) {
        let (path, text) = scene_pick.get(shipped_scenes());
        let mut doc = toml::Value::Table(text.parse::<toml::Table>().unwrap());
        for (pick, r) in &mutations {
            let mut all = Vec::new();
            paths(&doc, &mut Vec::new(), &mut all);
            if all.is_empty() {
                break;
            }
            let at = pick.get(&all).clone();
            mutate(&mut doc, &at, r);
        }
        let toml::Value::Table(table) = doc else { unreachable!() };
        // A value TOML cannot write (none so far) would end the case here, not fail it.
        let Ok(mutated) = toml::to_string(&table) else { return Ok(()) };
        load_and_plan(&mutated, path);
    }
}

/// A finished short run of the restitution case: its plan and checkpoint bytes.
fn checkpoint() -> &'static (Plan, Vec<u8>) {
    static CHECKPOINT: OnceLock<(Plan, Vec<u8>)> = OnceLock::new();
    CHECKPOINT.get_or_init(|| {
        let sc = scene::load(
            &root().join("cases").join("restitution.toml"),
            &["scene.duration=0.01".to_string()],
        )
        .unwrap();
        let plan = Plan::new(&sc).unwrap();
        let dir = tempfile::tempdir().unwrap();
        engine::run(&plan, &run_options(dir.path(), None)).expect("short run");
        let bytes = std::fs::read(dir.path().join(CHECKPOINT_FILE)).unwrap();
        assert!(Checkpoint::from_bytes(&bytes, Path::new("good.bin")).is_ok());
        (plan, bytes)
    })
}

fn run_options(out: &Path, restart: Option<PathBuf>) -> RunOptions {
    RunOptions {
        out_dir: out.to_path_buf(),
        quiet: true,
        restart,
        ..Default::default()
    }
}

/// The bytes of a checkpoint with `body` under a valid frame (its length and checksum
/// rewritten), as a writer bug or a forged file would give: only the decoding and the
/// restart's own checks stand between it and the run.
fn framed(good: &[u8], body: &[u8]) -> Vec<u8> {
    let mut out = good[..12].to_vec();
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// CRC-32 (IEEE), bit by bit: the checkpoint's checksum without depending on its crate.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn the_frame_of_the_test_is_the_checkpoints_own() {
    let (_, good) = checkpoint();
    assert_eq!(&framed(good, &good[20..good.len() - 4]), good);
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn truncated_checkpoints_are_an_error(cut in any::<prop::sample::Index>()) {
        let (_, good) = checkpoint();
        let n = cut.index(good.len());
        let e = Checkpoint::from_bytes(&good[..n], Path::new("cut.bin"));
        prop_assert!(e.is_err(), "{n} of {} bytes accepted", good.len());
        prop_assert!(e.unwrap_err().to_string().contains("cut.bin"));
    }

    #[test]
    fn a_flipped_bit_in_a_checkpoint_is_an_error(
        at in any::<prop::sample::Index>(), bit in 0..8u8
    ) {
        let (_, good) = checkpoint();
        let mut bytes = good.clone();
        let i = at.index(bytes.len());
        bytes[i] ^= 1 << bit;
        // CRC-32 catches every single-bit error; the frame's own fields fail first.
        prop_assert!(Checkpoint::from_bytes(&bytes, Path::new("flip.bin")).is_err());
    }

    #[test]
    fn arbitrary_bytes_as_a_checkpoint_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..256),
        keep_magic in any::<bool>(),
    ) {
        let bytes = if keep_magic {
            [b"FLDZCKPT".as_slice(), &bytes].concat()
        } else {
            bytes
        };
        let _ = Checkpoint::from_bytes(&bytes, Path::new("noise.bin"));
    }
}

proptest! {
    #![proptest_config(config(48))]

    /// Changed body bytes under a valid frame: decoding may refuse them; when it does not,
    /// the restart from them must refuse or run, never panic.
    #[test]
    fn a_rewritten_body_under_a_valid_frame_never_panics_a_restart(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let (plan, good) = checkpoint();
        let mut body = good[20..good.len() - 4].to_vec();
        for (at, v) in &edits {
            let i = at.index(body.len());
            body[i] = *v;
        }
        if let Some(cut) = cut {
            body.truncate(cut.index(body.len() + 1));
        }
        let bytes = framed(good, &body);
        if Checkpoint::from_bytes(&bytes, Path::new("forged.bin")).is_ok() {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("forged.bin");
            std::fs::write(&path, &bytes).unwrap();
            let out = dir.path().join("out");
            let _ = engine::run(plan, &run_options(&out, Some(path)));
        }
    }
}

/// A new value for one entry of a checkpoint section.
#[derive(Debug, Clone)]
enum Entry {
    F64(f64),
    U64(u64),
    Json(f64),
}

proptest! {
    #![proptest_config(config(96))]

    /// A well-formed checkpoint of this plan with one entry of a section changed (a NaN
    /// position, a negative time, a count that does not match): the restart refuses it or
    /// runs from it, never panics.
    #[test]
    fn a_checkpoint_with_a_changed_entry_never_panics_a_restart(
        section in any::<prop::sample::Index>(),
        entry in any::<prop::sample::Index>(),
        value in prop_oneof![
            number().prop_map(Entry::F64),
            prop_oneof![any::<u64>(), 0..16u64].prop_map(Entry::U64),
            number().prop_map(Entry::Json),
        ],
    ) {
        let (plan, good) = checkpoint();
        let mut cp = Checkpoint::from_bytes(good, Path::new("good.bin")).unwrap();
        let names: Vec<String> = cp.section_names().iter().map(|s| s.to_string()).collect();
        let name = section.get(&names);
        match value {
            Entry::F64(x) => {
                if let Ok(v) = cp.get_f64(name) {
                    let mut v = v.to_vec();
                    if v.is_empty() {
                        v.push(x);
                    } else {
                        let i = entry.index(v.len());
                        v[i] = x;
                    }
                    cp.put_f64(name, &v);
                }
            }
            Entry::U64(n) => {
                if let Ok(v) = cp.get_u64(name) {
                    let mut v = v.to_vec();
                    if v.is_empty() {
                        v.push(n);
                    } else {
                        let i = entry.index(v.len());
                        v[i] = n;
                    }
                    cp.put_u64(name, &v);
                }
            }
            Entry::Json(x) => {
                if cp.get_json(name).is_ok() {
                    cp.put_json(name, &serde_json::json!(x));
                }
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("changed.bin");
        std::fs::write(&path, cp.to_bytes()).unwrap();
        let _ = engine::run(plan, &run_options(&dir.path().join("out"), Some(path)));
    }
}
