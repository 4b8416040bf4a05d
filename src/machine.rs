//! What this machine has, for the checks that refuse a scene before any work starts: its
//! cores ([`cores`], and the most threads a run may ask for, [`max_threads`]) and its memory
//! ([`memory_bytes`], and the bytes a particle takes, [`BYTES_PER_PARTICLE`]). Knows nothing
//! of scenes or plans.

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
    fn mem_total_reads_kilobytes() {
        let text = "MemFree:  100 kB\nMemTotal:       8000000 kB\n";
        assert_eq!(mem_total(text), Some(8_192_000_000));
        assert_eq!(mem_total("MemFree: 1 kB\n"), None);
        assert!(max_threads() >= THREADS_PER_CORE);
        assert!(memory_bytes() > 0);
    }
}
