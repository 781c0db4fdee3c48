//! The signals that stop a run cleanly: INT (Ctrl-C), and the TERM, HUP
//! and QUIT that `timeout`, systemd, Slurm and Kubernetes send. A run that
//! receives one finishes its stretch and its files, then exits 128 + the
//! signal, as a shell reports a process the signal ended.

use anyhow::Result;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

/// A run stopped by a signal (Ctrl-C's INT, TERM, HUP or QUIT) after
/// finishing what it had written: exit status 128 + the signal, as a shell
/// reports a process the signal ended (130, 143, 129, 131).
#[derive(Debug, thiserror::Error)]
#[error("interrupted by {} after {done}", signal_name(*signal))]
pub struct Interrupted {
    pub signal: i32,
    /// What was done, and what the files hold.
    pub done: String,
}

/// The signals that stop a run cleanly.
const STOP_SIGNALS: [i32; 4] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT];

fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        libc::SIGQUIT => "SIGQUIT",
        _ => "SIGINT",
    }
}

/// From now on, each of [`STOP_SIGNALS`] sets `stop` (the run finishes its
/// stretch and its files) instead of killing the process; the returned
/// number is the last signal received.
pub fn stop_on_signals(stop: &Arc<AtomicBool>) -> Result<Arc<AtomicUsize>> {
    let which = Arc::new(AtomicUsize::new(libc::SIGINT as usize));
    for signal in STOP_SIGNALS {
        signal_hook::flag::register_usize(signal, which.clone(), signal as usize)?;
        signal_hook::flag::register(signal, stop.clone())?;
    }
    Ok(which)
}
