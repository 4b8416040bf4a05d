//! Unit tests of the exchange segment: its layout, its header, stale segments, waits and
//! the checks of a corrupt header.

use super::*;

#[test]
fn arrays_are_aligned_disjoint_and_inside() {
    let (offsets, bytes) = layout(1201, 17);
    for w in 0..N_ARRAYS {
        let (n, b) = array_shape(w, 1201, 17);
        assert_eq!(offsets[w as usize] % ALIGN, 0);
        assert!(offsets[w as usize] + n * b <= bytes);
        if w + 1 < N_ARRAYS {
            assert!(offsets[w as usize] + n * b <= offsets[w as usize + 1]);
        }
    }
}

#[test]
fn create_fills_header_and_drop_removes() {
    let dir = tempfile::tempdir().unwrap();
    let seg = Segment::create(dir.path(), 10, 3).unwrap();
    let path = seg.path().to_path_buf();
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    assert_eq!(seg.header_u64(OFF_MAGIC), MAGIC);
    assert_eq!(seg.header_u64(OFF_N_CELLS), 10);
    assert_eq!(seg.header_u64(OFF_HOST_PID), std::process::id() as u64);
    assert_eq!(seg.f64s(Array::Velocity).len(), 30);
    assert_eq!(seg.point_cells().len(), 3);
    drop(seg);
    assert!(!path.exists());
}

#[test]
fn stale_segment_of_a_dead_pid_is_removed_and_a_live_one_kept() {
    let dir = tempfile::tempdir().unwrap();
    // A pid above the kernel's pid_max (4194304 at most) is never alive.
    let dead = dir.path().join(format!("{NAME_PREFIX}4999999-1-0.shm"));
    std::fs::write(&dead, b"stale").unwrap();
    let live = dir
        .path()
        .join(format!("{NAME_PREFIX}{}-1-0.shm", std::process::id()));
    std::fs::write(&live, b"ours").unwrap();
    let seg = Segment::create(dir.path(), 4, 0).unwrap();
    assert!(!dead.exists());
    assert!(live.exists());
    assert_ne!(seg.path(), live.as_path());
}

#[test]
fn wait_times_out_and_reports_a_gone_peer() {
    let dir = tempfile::tempdir().unwrap();
    let seg = Segment::create(dir.path(), 4, 0).unwrap();
    let t = Duration::from_millis(30);
    assert_eq!(seg.wait_solver(1, t, || Ok(())), Err(WaitError::Timeout(t)));
    assert_eq!(
        seg.wait_solver(1, Duration::from_secs(5), || Err("gone".into())),
        Err(WaitError::PeerGone("gone".into()))
    );
}

fn scribble(seg: &mut Segment, off: u64, v: u64) {
    seg.corrupt_header(off, v);
}

#[test]
fn a_corrupt_header_is_a_clear_error_before_any_write() {
    let dir = tempfile::tempdir().unwrap();
    let mut seg = Segment::create(dir.path(), 10, 3).unwrap();
    seg.check().unwrap();
    let size = seg.map.len() as u64;
    let velocity = OFF_OFFSETS + 8 * Array::Velocity as u64;
    let points = OFF_OFFSETS + 8 * Array::Points as u64;
    let good_velocity = seg.header_u64(velocity);
    let cases: Vec<(u64, u64, String)> = vec![
        // An offset past the end, one whose entries run past the end, an unaligned one,
        // one inside the header, one that wraps around u64.
        (velocity, size + 4096, "array 2's offset".into()),
        (points, size - ALIGN, "array 8's offset".into()),
        (velocity, good_velocity + 8, "multiple of 64".into()),
        (velocity, 0, "array 2's offset 0".into()),
        (velocity, u64::MAX - 7, "outside the segment".into()),
        // In range but not where the arrays were laid out.
        (velocity, good_velocity + ALIGN, "was laid out with".into()),
        // Used points beyond the capacity, sizes not the segment's, a wrong magic.
        (
            OFF_N_POINTS_USED,
            4,
            "4 points to locate, the segment holds 3".into(),
        ),
        (OFF_N_POINTS_USED, u64::MAX, "the segment holds 3".into()),
        (OFF_N_CELLS, 1 << 40, "n_cells = 1099511627776".into()),
        (OFF_N_POINTS, 0, "n_points = 0".into()),
        (OFF_MAGIC, 1, "magic".into()),
    ];
    for (off, value, expected) in cases {
        let old = seg.header_u64(off);
        scribble(&mut seg, off, value);
        let e = seg.check().unwrap_err().to_string();
        assert!(
            e.contains(&expected) && e.contains("exchange segment"),
            "{value} at {off}: {e}"
        );
        assert!(e.contains(&seg.path().display().to_string()), "{e}");
        // set_points checks the count it writes, not the header: a corrupt count in
        // the header is caught by check() before the next write and publish.
        scribble(&mut seg, off, old);
        seg.check().unwrap();
    }
    // More points than the capacity: refused, not cut silently, nothing written.
    let before = seg.f64s(Array::Points).to_vec();
    let e = seg.set_points(&[[1.0; 3]; 4]).unwrap_err().to_string();
    assert!(e.contains("4 points to locate, the segment holds 3"), "{e}");
    assert_eq!(seg.f64s(Array::Points), &before[..]);
    assert!(seg.set_points_used(4).is_err());
    seg.set_points(&[[1.0; 3]; 3]).unwrap();
    assert_eq!(seg.header_u64(OFF_N_POINTS_USED), 3);
    // The header_bytes field (u32).
    seg.put_u32(OFF_HEADER_BYTES, 7);
    let e = seg.check().unwrap_err().to_string();
    assert!(e.contains("header_bytes = 7, expected 1024"), "{e}");
}
