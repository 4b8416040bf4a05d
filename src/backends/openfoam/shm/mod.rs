//! The shared-memory exchange with the OpenFOAM solver: one file mapped by both processes
//! (memmap2 here, mmap in C++), laid out as adapters/openfoam/fluidizeShm.H says -- that
//! header is the single authority; the constants below copy it and a test
//! (tests/openfoam_shm.rs) parses the header and checks that they agree.
//!
//! [`Segment::create`] makes the file (mode 0600, a name unique to this run, stale segments of
//! dead runs removed), fills the header and the array offsets (each a multiple of 64 bytes);
//! dropping the [`Segment`] removes the file, also after a failure. A side publishes by writing
//! its arrays and then its counter (release); [`Segment::wait_solver`] waits for the solver's
//! counter (acquire), spinning briefly and then sleeping, with a timeout and a liveness check.
//! Before each write and publish, [`Segment::check`] reads the header back from the mapped
//! file (the solver reads its arrays through it): the array offsets against the segment's
//! size, the used count of points against the capacity; a corrupt header is an error.

use super::OpenFoamError;
use memmap2::MmapMut;
use std::fs::OpenOptions;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

pub const MAGIC: u64 = 0x004d48535a444c46;
pub const LAYOUT_VERSION: u32 = 3;
pub const ALIGN: u64 = 64;
pub const HEADER_BYTES: u64 = 1024;
pub const MESSAGE_BYTES: u64 = 256;

pub const OFF_MAGIC: u64 = 0;
pub const OFF_LAYOUT_VERSION: u64 = 8;
pub const OFF_HEADER_BYTES: u64 = 12;
pub const OFF_N_CELLS: u64 = 16;
pub const OFF_N_POINTS: u64 = 24;
pub const OFF_HOST_PID: u64 = 32;
pub const OFF_SOLVER_PID: u64 = 40;
pub const OFF_TIME: u64 = 48;
pub const OFF_DT: u64 = 56;
pub const OFF_HOST_SEQ: u64 = 64;
pub const OFF_SOLVER_SEQ: u64 = 128;
pub const OFF_STATUS: u64 = 192;
pub const OFF_SOLVER_STATUS: u64 = 196;
pub const OFF_SOLVER_VERSION: u64 = 200;
pub const OFF_N_POINTS_USED: u64 = 208;
pub const OFF_OFFSETS: u64 = 256;
pub const OFF_MESSAGE: u64 = 512;

pub const STATUS_RUNNING: u32 = 1;
pub const STATUS_SHUTDOWN: u32 = 2;
pub const STATUS_WRITE: u32 = 3;

pub const SOLVER_STARTING: u32 = 0;
pub const SOLVER_READY: u32 = 1;
pub const SOLVER_ERROR: u32 = 2;
pub const SOLVER_STOPPED: u32 = 3;

/// The arrays of the segment, by their index in the offsets table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Array {
    CellCentres = 0,
    CellVolumes = 1,
    Velocity = 2,
    Pressure = 3,
    PressureGradient = 4,
    PointCells = 5,
    PatchFlow = 6,
    SolverStats = 7,
    Points = 8,
    VoidFraction = 9,
    VoidFractionOld = 10,
    Ksl = 11,
    ParticleVelocity = 12,
    ExplicitSource = 13,
    InletVelocity = 14,
}
pub const N_ARRAYS: u64 = 15;
pub const N_FACES: u64 = 6;
pub const N_STATS: u64 = 8;

// The header's parts do not overlap and fit.
const _: () = assert!(OFF_MESSAGE + MESSAGE_BYTES <= HEADER_BYTES);
const _: () = assert!(OFF_OFFSETS + 8 * N_ARRAYS <= OFF_MESSAGE);
const _: () = assert!(OFF_N_POINTS_USED + 8 <= OFF_OFFSETS);

/// Every constant of fluidizeShm.H, by its name there (for the test that parses it).
pub const LAYOUT_CONSTANTS: &[(&str, u64)] = &[
    ("MAGIC", MAGIC),
    ("LAYOUT_VERSION", LAYOUT_VERSION as u64),
    ("ALIGN", ALIGN),
    ("HEADER_BYTES", HEADER_BYTES),
    ("MESSAGE_BYTES", MESSAGE_BYTES),
    ("OFF_MAGIC", OFF_MAGIC),
    ("OFF_LAYOUT_VERSION", OFF_LAYOUT_VERSION),
    ("OFF_HEADER_BYTES", OFF_HEADER_BYTES),
    ("OFF_N_CELLS", OFF_N_CELLS),
    ("OFF_N_POINTS", OFF_N_POINTS),
    ("OFF_HOST_PID", OFF_HOST_PID),
    ("OFF_SOLVER_PID", OFF_SOLVER_PID),
    ("OFF_TIME", OFF_TIME),
    ("OFF_DT", OFF_DT),
    ("OFF_HOST_SEQ", OFF_HOST_SEQ),
    ("OFF_SOLVER_SEQ", OFF_SOLVER_SEQ),
    ("OFF_STATUS", OFF_STATUS),
    ("OFF_SOLVER_STATUS", OFF_SOLVER_STATUS),
    ("OFF_SOLVER_VERSION", OFF_SOLVER_VERSION),
    ("OFF_N_POINTS_USED", OFF_N_POINTS_USED),
    ("OFF_OFFSETS", OFF_OFFSETS),
    ("OFF_MESSAGE", OFF_MESSAGE),
    ("STATUS_RUNNING", STATUS_RUNNING as u64),
    ("STATUS_SHUTDOWN", STATUS_SHUTDOWN as u64),
    ("STATUS_WRITE", STATUS_WRITE as u64),
    ("SOLVER_STARTING", SOLVER_STARTING as u64),
    ("SOLVER_READY", SOLVER_READY as u64),
    ("SOLVER_ERROR", SOLVER_ERROR as u64),
    ("SOLVER_STOPPED", SOLVER_STOPPED as u64),
    ("ARRAY_CELL_CENTRES", Array::CellCentres as u64),
    ("ARRAY_CELL_VOLUMES", Array::CellVolumes as u64),
    ("ARRAY_VELOCITY", Array::Velocity as u64),
    ("ARRAY_PRESSURE", Array::Pressure as u64),
    ("ARRAY_PRESSURE_GRADIENT", Array::PressureGradient as u64),
    ("ARRAY_POINT_CELLS", Array::PointCells as u64),
    ("ARRAY_PATCH_FLOW", Array::PatchFlow as u64),
    ("ARRAY_SOLVER_STATS", Array::SolverStats as u64),
    ("ARRAY_POINTS", Array::Points as u64),
    ("ARRAY_VOID_FRACTION", Array::VoidFraction as u64),
    ("ARRAY_VOID_FRACTION_OLD", Array::VoidFractionOld as u64),
    ("ARRAY_KSL", Array::Ksl as u64),
    ("ARRAY_PARTICLE_VELOCITY", Array::ParticleVelocity as u64),
    ("ARRAY_EXPLICIT_SOURCE", Array::ExplicitSource as u64),
    ("ARRAY_INLET_VELOCITY", Array::InletVelocity as u64),
    ("N_ARRAYS", N_ARRAYS),
    ("N_FACES", N_FACES),
    ("N_STATS", N_STATS),
];

/// Entries and bytes per entry of each array for `cells` cells and `points` points.
fn array_shape(which: u64, cells: u64, points: u64) -> (u64, u64) {
    match which {
        0 | 2 | 4 | 12 | 13 => (3 * cells, 8),
        1 | 3 | 9 | 10 | 11 => (cells, 8),
        5 => (points, 4),
        6 => (N_FACES, 8),
        7 => (N_STATS, 8),
        8 => (3 * points, 8),
        14 => (3 * N_FACES, 8),
        _ => unreachable!("array index {which} >= N_ARRAYS"),
    }
}

/// The byte offset of every array and the total size, arrays 64-byte aligned after the header.
pub fn layout(cells: u64, points: u64) -> ([u64; N_ARRAYS as usize], u64) {
    let mut offsets = [0u64; N_ARRAYS as usize];
    let mut at = HEADER_BYTES;
    for (which, off) in offsets.iter_mut().enumerate() {
        *off = at;
        let (n, bytes) = array_shape(which as u64, cells, points);
        at += (n * bytes).div_ceil(ALIGN) * ALIGN;
    }
    (offsets, at.max(HEADER_BYTES + ALIGN))
}

/// How long a wait spins before it sleeps: an answer this fast (the exchange of a small
/// mesh) costs no wake-up latency; a longer one costs at most this much of a core.
pub const SPIN: Duration = Duration::from_micros(50);

/// What a wait for the solver ended with.
#[derive(Debug, Clone, PartialEq)]
pub enum WaitError {
    /// The solver wrote SOLVER_ERROR with this message.
    SolverError(String),
    /// The liveness check said the peer is gone (its reason).
    PeerGone(String),
    /// No answer within the timeout.
    Timeout(Duration),
}

/// A mapped exchange segment, created by fluidize; removed from disk when dropped.
pub struct Segment {
    path: PathBuf,
    map: MmapMut,
    offsets: [u64; N_ARRAYS as usize],
    cells: usize,
    points: usize,
}

impl std::fmt::Debug for Segment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Segment")
            .field("path", &self.path)
            .field("cells", &self.cells)
            .field("points", &self.points)
            .finish()
    }
}

/// Linux's memory-backed file system, where segments go by default.
pub const SHM_DIR: &str = "/dev/shm";

/// The folder segments go to by default: [`SHM_DIR`] when there is one, else `fallback`.
pub fn default_dir(fallback: &Path) -> PathBuf {
    let shm = Path::new(SHM_DIR);
    if shm.is_dir() {
        shm.to_path_buf()
    } else {
        fallback.to_path_buf()
    }
}

const NAME_PREFIX: &str = "fluidize-of-";

/// Is process `pid` alive (Linux: /proc/PID exists)?
pub fn process_alive(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

/// Removes segments in `dir` left by runs whose process is gone (names carry the creator's
/// pid); returns how many.
pub fn remove_stale(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(NAME_PREFIX) else {
            continue;
        };
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid {
            if pid != std::process::id()
                && !process_alive(pid)
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    removed
}

impl Segment {
    /// Creates a new segment in `dir` for `cells` cells and up to `points` points: a name
    /// unique to this process and moment (`fluidize-of-PID-NANOS-N.shm`, created exclusively,
    /// mode 0600), the header filled (magic, version, sizes, offsets, our pid, status
    /// RUNNING, both counters 0). Stale segments of dead runs in `dir` are removed first.
    pub fn create(dir: &Path, cells: usize, points: usize) -> Result<Segment, OpenFoamError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        remove_stale(dir);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let name = format!(
            "{NAME_PREFIX}{}-{nanos}-{}.shm",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        );
        let path = dir.join(name);
        let (offsets, bytes) = layout(cells as u64, points as u64);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&path)
            .map_err(|e| OpenFoamError::io(&path, e))?;
        file.set_len(bytes)
            .map_err(|e| OpenFoamError::io(&path, e))?;
        // SAFETY: the file is ours (created exclusively, mode 0600); the only other process
        // mapping it is the solver we start, which follows fluidizeShm.H.
        let map = unsafe { MmapMut::map_mut(&file) }.map_err(|e| OpenFoamError::io(&path, e))?;
        let mut seg = Segment {
            path,
            map,
            offsets,
            cells,
            points,
        };
        seg.put_u64(OFF_MAGIC, MAGIC);
        seg.put_u32(OFF_LAYOUT_VERSION, LAYOUT_VERSION);
        seg.put_u32(OFF_HEADER_BYTES, HEADER_BYTES as u32);
        seg.put_u64(OFF_N_CELLS, cells as u64);
        seg.put_u64(OFF_N_POINTS, points as u64);
        seg.put_u64(OFF_HOST_PID, std::process::id() as u64);
        for (i, off) in offsets.iter().enumerate() {
            seg.put_u64(OFF_OFFSETS + 8 * i as u64, *off);
        }
        seg.atomic32(OFF_STATUS)
            .store(STATUS_RUNNING, Ordering::Release);
        seg.map
            .flush()
            .map_err(|e| OpenFoamError::io(&seg.path, e))?;
        Ok(seg)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Overwrites the layout version in the header: only for tests that check a solver
    /// refuses a version it does not speak.
    pub fn set_layout_version(&mut self, version: u32) {
        self.put_u32(OFF_LAYOUT_VERSION, version);
    }

    /// Overwrites a u64 field of the header, as a stray writer would: only for tests that
    /// check both sides refuse a corrupt header.
    pub fn corrupt_header(&mut self, off: u64, value: u64) {
        self.put_u64(off, value);
    }

    /// Writes the points to locate and their count; more points than the capacity are
    /// refused (never cut silently).
    pub fn set_points(&mut self, points: &[[f64; 3]]) -> Result<(), OpenFoamError> {
        self.check_points_used(points.len() as u64)?;
        let dst = self.f64s_mut(Array::Points);
        for (d, p) in dst.chunks_exact_mut(3).zip(points) {
            d.copy_from_slice(p);
        }
        self.set_points_used(points.len())
    }

    fn corrupt(&self, reason: String) -> OpenFoamError {
        OpenFoamError::Segment {
            path: self.path.clone(),
            reason,
        }
    }

    fn check_points_used(&self, n: u64) -> Result<(), OpenFoamError> {
        if n > self.points as u64 {
            return Err(self.corrupt(format!(
                "{n} points to locate, the segment holds {} (its capacity)",
                self.points
            )));
        }
        Ok(())
    }

    /// Checks the header as it is in the mapped file (the solver maps it too, and reads its
    /// arrays through these offsets) before we write: the magic and sizes are ours, every
    /// array's offset is 64-byte aligned, past the header and its entries inside the
    /// mapping, and the used count of points is within the capacity. A corrupt header is a
    /// clear error naming the field, its value and what is valid; nothing is written
    /// through it.
    pub fn check(&self) -> Result<(), OpenFoamError> {
        let size = self.map.len() as u64;
        if size < HEADER_BYTES {
            return Err(self.corrupt(format!(
                "{size} bytes, less than its {HEADER_BYTES}-byte header"
            )));
        }
        let magic = self.header_u64(OFF_MAGIC);
        if magic != MAGIC {
            return Err(self.corrupt(format!(
                "magic {magic:#018x} in the header, expected {MAGIC:#018x}"
            )));
        }
        let header = self.get_u32(OFF_HEADER_BYTES);
        if u64::from(header) != HEADER_BYTES {
            return Err(self.corrupt(format!("header_bytes = {header}, expected {HEADER_BYTES}")));
        }
        for (field, off, ours) in [
            ("n_cells", OFF_N_CELLS, self.cells),
            ("n_points", OFF_N_POINTS, self.points),
        ] {
            let v = self.header_u64(off);
            if v != ours as u64 {
                return Err(self.corrupt(format!(
                    "{field} = {v} in the header, the segment was made for {ours}"
                )));
            }
        }
        for which in 0..N_ARRAYS {
            let off = self.header_u64(OFF_OFFSETS + 8 * which);
            let (n, bytes) = array_shape(which, self.cells as u64, self.points as u64);
            let end = n.checked_mul(bytes).and_then(|b| b.checked_add(off));
            if off % ALIGN != 0 || off < HEADER_BYTES || end.is_none_or(|e| e > size) {
                return Err(self.corrupt(format!(
                    "array {which}'s offset {off} in the header is outside the segment: valid is a multiple of {ALIGN} from {HEADER_BYTES} with its {n} entries of {bytes} bytes ending by the segment's size, {size} bytes"
                )));
            }
            if off != self.offsets[which as usize] {
                return Err(self.corrupt(format!(
                    "array {which}'s offset {off} in the header, the segment was laid out with {}",
                    self.offsets[which as usize]
                )));
            }
        }
        self.check_points_used(self.header_u64(OFF_N_POINTS_USED))
    }

    pub fn cells(&self) -> usize {
        self.cells
    }

    pub fn points(&self) -> usize {
        self.points
    }

    fn put_u64(&mut self, off: u64, v: u64) {
        let o = off as usize;
        self.map[o..o + 8].copy_from_slice(&v.to_le_bytes());
    }

    fn get_u32(&self, off: u64) -> u32 {
        let o = off as usize;
        u32::from_le_bytes(self.map[o..o + 4].try_into().expect("4 bytes"))
    }

    fn put_u32(&mut self, off: u64, v: u32) {
        let o = off as usize;
        self.map[o..o + 4].copy_from_slice(&v.to_le_bytes());
    }

    /// A plain header field (not a counter), read as u64.
    pub fn header_u64(&self, off: u64) -> u64 {
        let o = off as usize;
        u64::from_le_bytes(self.map[o..o + 8].try_into().expect("8 bytes"))
    }

    /// Writes the time and step of the step asked for.
    pub fn set_time(&mut self, time: f64, dt: f64) {
        self.put_u64(OFF_TIME, time.to_bits());
        self.put_u64(OFF_DT, dt.to_bits());
    }

    /// Points to locate this step (the first `n` of the points array); more than the
    /// capacity is refused.
    pub fn set_points_used(&mut self, n: usize) -> Result<(), OpenFoamError> {
        self.check_points_used(n as u64)?;
        self.put_u64(OFF_N_POINTS_USED, n as u64);
        Ok(())
    }

    fn atomic64(&self, off: u64) -> &AtomicU64 {
        // SAFETY: off is one of the 8-aligned counter offsets inside the header of a
        // page-aligned map; AtomicU64 has the layout of u64.
        unsafe { AtomicU64::from_ptr(self.map.as_ptr().add(off as usize) as *mut u64) }
    }

    fn atomic32(&self, off: u64) -> &AtomicU32 {
        // SAFETY: as atomic64, 4-aligned.
        unsafe { AtomicU32::from_ptr(self.map.as_ptr().add(off as usize) as *mut u32) }
    }

    /// The solver's counter (acquire).
    pub fn solver_seq(&self) -> u64 {
        self.atomic64(OFF_SOLVER_SEQ).load(Ordering::Acquire)
    }

    /// The solver's status word (acquire).
    pub fn solver_status(&self) -> u32 {
        self.atomic32(OFF_SOLVER_STATUS).load(Ordering::Acquire)
    }

    /// The layout version the solver said it speaks (0 before it has).
    pub fn solver_version(&self) -> u32 {
        self.atomic32(OFF_SOLVER_VERSION).load(Ordering::Acquire)
    }

    /// The solver's error text (empty when none).
    pub fn message(&self) -> String {
        let o = OFF_MESSAGE as usize;
        let raw = &self.map[o..o + MESSAGE_BYTES as usize];
        let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
        String::from_utf8_lossy(&raw[..end]).into_owned()
    }

    /// Publishes our step `seq`: everything written before it becomes visible to the solver.
    pub fn publish(&self, seq: u64) {
        self.atomic64(OFF_HOST_SEQ).store(seq, Ordering::Release);
    }

    /// Asks the solver to write its fields at its present time, publishing `seq`; the
    /// status goes back to running with [`Segment::set_running`] once it answered.
    pub fn request_write(&self, seq: u64) {
        self.atomic32(OFF_STATUS)
            .store(STATUS_WRITE, Ordering::Release);
        self.publish(seq);
    }

    /// The status of a running exchange again (after a write).
    pub fn set_running(&self) {
        self.atomic32(OFF_STATUS)
            .store(STATUS_RUNNING, Ordering::Release);
    }

    /// Asks the solver to stop after `seq - 1` steps, publishing `seq`.
    pub fn request_shutdown(&self, seq: u64) {
        self.atomic32(OFF_STATUS)
            .store(STATUS_SHUTDOWN, Ordering::Release);
        self.publish(seq);
    }

    /// Waits until the solver's counter reaches `want`: spins for [`SPIN`], then sleeps
    /// 20 us per look, calling `alive` every 10 ms (it returns Err(reason) when the
    /// peer is gone). SOLVER_ERROR ends the wait with the solver's message.
    pub fn wait_solver(
        &self,
        want: u64,
        timeout: Duration,
        mut alive: impl FnMut() -> Result<(), String>,
    ) -> Result<(), WaitError> {
        let start = Instant::now();
        while start.elapsed() < SPIN {
            if self.solver_seq() >= want {
                return Ok(());
            }
            std::hint::spin_loop();
        }
        let mut last_check = start;
        loop {
            if self.solver_seq() >= want {
                return Ok(());
            }
            if self.solver_status() == SOLVER_ERROR {
                return Err(WaitError::SolverError(self.message()));
            }
            std::thread::sleep(Duration::from_micros(20));
            let now = Instant::now();
            if now.duration_since(last_check) >= Duration::from_millis(10) {
                last_check = now;
                alive().map_err(WaitError::PeerGone)?;
                if now.duration_since(start) > timeout {
                    return Err(WaitError::Timeout(timeout));
                }
            }
        }
    }

    fn range(&self, which: Array) -> (usize, usize) {
        let (n, bytes) = array_shape(which as u64, self.cells as u64, self.points as u64);
        let off = self.offsets[which as usize];
        // layout() made the map this size: never false, but never an access outside it.
        assert!(
            off + n * bytes <= self.map.len() as u64,
            "array inside the map"
        );
        (off as usize, n as usize)
    }

    /// An f64 array, read (after the solver's counter was acquired).
    pub fn f64s(&self, which: Array) -> &[f64] {
        assert!(which != Array::PointCells, "PointCells holds i32");
        let (off, n) = self.range(which);
        // SAFETY: the offset is 64-aligned inside the map and n entries fit (layout()).
        unsafe { std::slice::from_raw_parts(self.map.as_ptr().add(off) as *const f64, n) }
    }

    /// An f64 array to write (before our counter is published).
    pub fn f64s_mut(&mut self, which: Array) -> &mut [f64] {
        assert!(which != Array::PointCells, "PointCells holds i32");
        let (off, n) = self.range(which);
        // SAFETY: as f64s; &mut self gives exclusive access on our side.
        unsafe { std::slice::from_raw_parts_mut(self.map.as_mut_ptr().add(off) as *mut f64, n) }
    }

    /// The cell of each located point (-1: outside the mesh).
    pub fn point_cells(&self) -> &[i32] {
        let (off, n) = self.range(Array::PointCells);
        // SAFETY: as f64s, i32 entries.
        unsafe { std::slice::from_raw_parts(self.map.as_ptr().add(off) as *const i32, n) }
    }
}

impl Drop for Segment {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests;
