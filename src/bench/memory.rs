//! What a benchmarked run holds in memory: the growth of this process's peak resident set
//! over one run, read from Linux's `/proc/self/status` (`VmHWM`, `VmRSS`) after the peak is
//! reset through `/proc/self/clear_refs` (Linux 4.0 and later). Read from the kernel, not
//! summed from our arrays, so it counts everything the run allocates and touches. None where
//! the kernel does not offer it: the benchmark then leaves memory out rather than guess.

/// A run's memory watch, started before the run.
pub struct PeakMemory {
    /// Resident bytes when the watch started.
    start_rss: u64,
}

/// A `Vm...:  1234 kB` value of `/proc/self/status`, in bytes.
fn status_bytes(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_status_bytes(&text, key)
}

/// The value of `key` (e.g. `VmHWM`) in a `/proc/PID/status` text, in bytes.
fn parse_status_bytes(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(&format!("{key}:")))?;
    let mut words = line.split_whitespace().skip(1);
    let value: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => Some(value * 1024),
        _ => None,
    }
}

impl PeakMemory {
    /// Resets the process's peak to its current resident set and remembers that; None
    /// where the peak cannot be reset or read.
    pub fn start() -> Option<PeakMemory> {
        std::fs::write("/proc/self/clear_refs", "5").ok()?;
        let start_rss = status_bytes("VmRSS")?;
        status_bytes("VmHWM")?;
        Some(PeakMemory { start_rss })
    }

    /// Bytes the peak resident set rose above the start (0 when it did not).
    pub fn growth(&self) -> Option<u64> {
        Some(status_bytes("VmHWM")?.saturating_sub(self.start_rss))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_status_line_in_bytes() {
        let text = "Name:\tfluidize\nVmHWM:\t  204800 kB\nVmRSS:\t   10240 kB\n";
        assert_eq!(parse_status_bytes(text, "VmHWM"), Some(204800 * 1024));
        assert_eq!(parse_status_bytes(text, "VmRSS"), Some(10240 * 1024));
        assert_eq!(parse_status_bytes(text, "VmSwap"), None);
        assert_eq!(parse_status_bytes("VmHWM:\t12 pages\n", "VmHWM"), None);
    }

    #[test]
    fn a_large_allocation_shows_as_growth() {
        let Some(watch) = PeakMemory::start() else {
            eprintln!("no /proc/self/clear_refs here: nothing to measure");
            return;
        };
        let bytes = 64 << 20;
        let block = vec![1u8; bytes];
        std::hint::black_box(&block);
        let grown = watch.growth().unwrap();
        drop(block);
        // Touched pages are resident: at least most of the 64 MiB.
        assert!(grown >= (bytes as u64) * 3 / 4, "grew {grown} bytes");
    }
}
