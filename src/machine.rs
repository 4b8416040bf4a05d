//! What this machine has, for the checks that refuse a scene before any work starts: its
//! cores ([`cores`], and the most threads a run may ask for, [`max_threads`]) and its memory
//! ([`memory_bytes`], and the bytes a particle takes, [`BYTES_PER_PARTICLE`]), and the
//! process's worker threads ([`shared_pool`]). Knows nothing of scenes or plans.

/// Threads a run may ask for, as a multiple of the cores: a little oversubscription is
/// allowed (a two-thread reproducibility test on a one-core machine), beyond it a thread
/// count only loads the machine (`dem.threads = 1000000` did).
pub const THREADS_PER_CORE: usize = 4;

/// Bytes of memory one particle takes during a run, an upper estimate: the initial state
/// (position, velocity, spin, radius, material: about 110 B) and the run's copies of it,
/// forces, torques, neighbour lists and contact history (about 10 neighbours of about
/// 40 B each).
pub const BYTES_PER_PARTICLE: u64 = 1024;

/// Memory assumed where the machine's is unknown (not Linux): 64 GiB.
pub const UNKNOWN_MEMORY_BYTES: u64 = 64 << 30;

/// The cores this process may use (1 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// The most threads a run may ask for: [`THREADS_PER_CORE`] per core.
pub fn max_threads() -> usize {
    cores().saturating_mul(THREADS_PER_CORE)
}

/// The process's rayon pool of `threads` workers (None for one thread: the caller's own):
/// one pool per count, made at its first call and kept, shared by the DEM, the fluid and the
/// coupling of a run. Separate pools on the same cores compete: a pool's idle workers spin
/// before they sleep, so the DEM's spun while the coupling's worked. Every threaded loop
/// splits its work by index, never by worker, so sharing a pool cannot change a result.
pub fn shared_pool(
    threads: usize,
) -> Result<Option<std::sync::Arc<rayon::ThreadPool>>, rayon::ThreadPoolBuildError> {
    use std::sync::{Arc, Mutex, OnceLock};
    type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;
    static POOLS: OnceLock<Pools> = OnceLock::new();
    if threads <= 1 {
        return Ok(None);
    }
    let mut pools = POOLS
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = pools.iter().find(|(t, _)| *t == threads) {
        return Ok(Some(Arc::clone(p)));
    }
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?,
    );
    pools.push((threads, Arc::clone(&pool)));
    Ok(Some(pool))
}

/// The machine's memory, bytes: MemTotal of /proc/meminfo, else [`UNKNOWN_MEMORY_BYTES`].
pub fn memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| mem_total(&text))
        .unwrap_or(UNKNOWN_MEMORY_BYTES)
}

/// MemTotal (kB in the file) of a /proc/meminfo text, in bytes.
fn mem_total(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// A byte count as a message shows it: `1.5 GB`.
pub fn bytes_text(bytes: f64) -> String {
    format!("{:.3} GB", bytes / 1e9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_pool_per_thread_count() {
        assert!(shared_pool(1).unwrap().is_none());
        let a = shared_pool(2).unwrap().unwrap();
        let b = shared_pool(2).unwrap().unwrap();
        assert!(std::sync::Arc::ptr_eq(&a, &b));
        assert_eq!(a.current_num_threads(), 2);
        let c = shared_pool(3).unwrap().unwrap();
        assert_eq!(c.current_num_threads(), 3);
    }

    #[test]
    fn mem_total_reads_kilobytes() {
        let text = "MemFree:  100 kB\nMemTotal:       8000000 kB\n";
        assert_eq!(mem_total(text), Some(8_192_000_000));
        assert_eq!(mem_total("MemFree: 1 kB\n"), None);
        assert!(max_threads() >= THREADS_PER_CORE);
        assert!(memory_bytes() > 0);
    }
}
