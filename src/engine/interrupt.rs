//! SIGINT and SIGTERM during a run: the first asks the loop to stop at the next step
//! boundary (it then writes its checkpoint, where the sides allow one, and summary.json with
//! `status = "interrupted"`, and the sides stop cleanly: an OpenFOAM side removes its
//! shared-memory segment and pipes); a second one ends the process at once (exit 130).
//!
//! signal-hook (maintained, MIT/Apache-2.0) does this with its documented pattern:
//! `flag::register_conditional_shutdown` (exit when the flag is already set) then
//! `flag::register` (set the flag); the handlers only store to an atomic, which is
//! async-signal-safe. ctrlc (the other common crate) runs the handler on a thread of its
//! own and has no second-signal exit; hand-written `sigaction` through libc would be unsafe
//! code for what signal-hook already gets right.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Exit code of a second signal: 128 + SIGINT, as shells report an interrupted command.
pub const SECOND_SIGNAL_EXIT: i32 = 130;

/// Installs the handlers (once per process; the command line does it for `fluidize run`).
/// An error means the signals keep their default action (the process ends at once).
pub fn install() -> std::io::Result<()> {
    let flag = FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(
            signal,
            SECOND_SIGNAL_EXIT,
            Arc::clone(flag),
        )?;
        signal_hook::flag::register(signal, Arc::clone(flag))?;
    }
    Ok(())
}

/// Whether a signal asked the run to stop (never without [`install`]).
pub fn requested() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::Relaxed))
}
