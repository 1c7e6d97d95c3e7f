//! Ctrl-C (SIGINT) during `mislab run`: the first one asks the run to stop
//! after the run in progress (its checkpoint is written, and the command
//! line says how to `--resume`, exit status 130); a second one ends the
//! process at once (status 130, the checkpoints of the completed runs are
//! kept). Without [`install`] SIGINT keeps its default action.
//!
//! The handler only stores to an atomic and, the second time, calls
//! `_exit`: both are async-signal-safe.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the first SIGINT.
static REQUESTED: AtomicBool = AtomicBool::new(false);

/// The exit status of an interrupted command: 128 + SIGINT, as shells
/// report a process ended by Ctrl-C.
pub const EXIT_INTERRUPTED: u8 = 130;

/// The error of a run stopped by Ctrl-C; the message says what was kept
/// and how to continue.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

extern "C" fn on_sigint(_: libc::c_int) {
    if REQUESTED.swap(true, Ordering::SeqCst) {
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(EXIT_INTERRUPTED as libc::c_int) };
    }
    let msg = b"\ninterrupted: stopping after the run in progress (Ctrl-C again to abort now)\n";
    // SAFETY: write(2) is async-signal-safe; the buffer outlives the call.
    unsafe {
        libc::write(2, msg.as_ptr().cast(), msg.len());
    }
}

/// Installs the SIGINT handler (for `mislab run`).
pub fn install() {
    #[cfg(unix)]
    // SAFETY: the handler is async-signal-safe (module doc).
    unsafe {
        libc::signal(
            libc::SIGINT,
            on_sigint as extern "C" fn(libc::c_int) as libc::sighandler_t,
        );
    }
}

/// Has Ctrl-C asked the run to stop?
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
