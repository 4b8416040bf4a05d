//! Watching an external code's process while we wait for it: its CPU time (Linux
//! `/proc/PID/stat`), and the rule both external sides apply: a peer that uses no CPU time
//! for [`IDLE_TIMEOUT`] while we wait for its answer has stopped answering (stopped with
//! SIGSTOP, deadlocked, waiting on something else); a peer busy computing is never cut short
//! by it. And how a peer is started: in its own process group, killed if fluidize dies.

use std::process::Command;
use std::time::{Duration, Instant};

/// How long a peer may use no CPU time while we wait for it.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(15);

/// User plus system CPU time of a process in clock ticks (`/proc/PID/stat` fields 14 and
/// 15), `None` where that cannot be read.
pub fn cpu_ticks(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &text[text.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // `rest` starts at field 3 (state): utime is field 14, stime 15.
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(utime + stime)
}

/// The CPU time of one peer over one wait.
#[derive(Debug)]
pub struct IdleWatch {
    pid: u32,
    timeout: Duration,
    last: Option<u64>,
    since: Instant,
}

impl IdleWatch {
    pub fn new(pid: u32, timeout: Duration) -> IdleWatch {
        IdleWatch {
            pid,
            timeout,
            last: cpu_ticks(pid),
            since: Instant::now(),
        }
    }

    /// Looks at the peer's CPU time: `Err(seconds idle)` once it has used none for the
    /// timeout (where /proc cannot be read, never).
    pub fn check(&mut self) -> Result<(), f64> {
        let cpu = cpu_ticks(self.pid);
        if cpu.is_none() {
            return Ok(());
        }
        if cpu != self.last {
            self.last = cpu;
            self.since = Instant::now();
            return Ok(());
        }
        let idle = self.since.elapsed();
        if idle > self.timeout {
            return Err(idle.as_secs_f64());
        }
        Ok(())
    }
}

/// The child in its own process group (a Ctrl-C at the terminal goes to fluidize, which
/// then stops it cleanly, `engine::interrupt`) and, on Linux, killed by the kernel if
/// fluidize dies first.
pub fn child_safety(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    command.process_group(0);
    #[cfg(target_os = "linux")]
    unsafe {
        extern "C" {
            fn prctl(option: std::ffi::c_int, arg2: std::ffi::c_ulong, ...) -> std::ffi::c_int;
        }
        const PR_SET_PDEATHSIG: std::ffi::c_int = 1;
        const SIGKILL: std::ffi::c_ulong = 9;
        // Only an async-signal-safe system call between fork and exec.
        command.pre_exec(|| {
            prctl(PR_SET_PDEATHSIG, SIGKILL);
            Ok(())
        });
    }
}
