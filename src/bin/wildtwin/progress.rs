//! The one progress bar of the command line: a line on stderr redrawn a
//! few times a second, `[####....] WHAT, N left`, shown when stderr is a
//! terminal (or `--progress always`) once the work has taken two seconds.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Work expected to take longer than this shows a bar.
const SHOW_AFTER: Duration = Duration::from_secs(2);

/// Redraws per second.
const REDRAW: Duration = Duration::from_millis(250);

/// Whether `--progress MODE` (auto, always, never) draws a bar, and
/// whether at once (`Some(true)`) or after [`SHOW_AFTER`].
pub fn mode(mode: &str) -> Option<bool> {
    match mode {
        "always" => Some(true),
        "never" => None,
        _ => std::io::stderr().is_terminal().then_some(false),
    }
}

/// Progress of `total` units: `done` counts those done, `finished` ends
/// the bar, and `what` says what `done` units in `elapsed` seconds mean.
pub struct Bar<'a, F: Fn(usize, f64) -> String> {
    pub done: &'a AtomicUsize,
    pub finished: &'a AtomicBool,
    pub total: usize,
    pub what: F,
}

impl<F: Fn(usize, f64) -> String> Bar<'_, F> {
    /// Draw until finished; at once with `always`.
    pub fn draw(&self, always: bool) {
        let start = Instant::now();
        let mut shown = false;
        let mut stderr = std::io::stderr();
        loop {
            let over = self.finished.load(Ordering::Relaxed);
            let elapsed = start.elapsed();
            if (always || elapsed >= SHOW_AFTER) && self.total > 0 {
                let n = self.done.load(Ordering::Relaxed).min(self.total);
                let fraction = n as f64 / self.total as f64;
                let seconds = elapsed.as_secs_f64();
                let left = if n > 0 {
                    seconds * (1.0 - fraction) / fraction
                } else {
                    f64::NAN
                };
                let width = 30;
                let filled = ((fraction * width as f64) as usize).min(width);
                let _ = write!(
                    stderr,
                    "\r[{}{}] {}, {} left ",
                    "#".repeat(filled),
                    ".".repeat(width - filled),
                    (self.what)(n, seconds),
                    clock(left)
                );
                shown = true;
            }
            if over {
                if shown {
                    let _ = writeln!(stderr);
                }
                return;
            }
            std::thread::sleep(REDRAW);
        }
    }
}

/// Seconds as `1m05s`, or `?` when unknown.
pub fn clock(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.round() as u64;
    format!("{}m{:02}s", s / 60, s % 60)
}

/// The one measure of a run's speed on the command line, in the report,
/// the JSON (`wall_per_simulated`), the benches and the README: wall-clock
/// seconds per simulated second (above 1: slower than real time).
pub fn wall_per_simulated(wall_s: f64, simulated_s: f64) -> String {
    let ratio = wall_s / simulated_s.max(1e-12);
    let digits = if ratio >= 100.0 {
        0
    } else if ratio >= 1.0 {
        1
    } else {
        3
    };
    format!("{ratio:.digits$} s wall per simulated s")
}
