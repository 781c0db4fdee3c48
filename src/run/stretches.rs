//! The run loop: a pass simulated in short stretches, each handed to the
//! sink while the next is simulated, so that writing overlaps simulation
//! and an interrupt stops within a stretch.

use super::PassError;
use super::observers::RailObserver;
use crate::instrument::DaqSamples;
use crate::record::Sink;
use crate::sim::train::{self, TrainRun};
use crate::sim::truth::TraceBlock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Simulated time per stretch between writes (s): short, so that an
/// interrupt stops within about a second of wall time.
pub const STRETCH_S: f64 = 0.01;

/// Where the rails of a pass run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RailThreads {
    /// Each rail on its own thread, and the sink on the caller's: a lone
    /// pass on all the cores.
    OnePerRail,
    /// The rails stepped side by side (`Simulation::step_pair`) and then
    /// the sink, all on the caller's thread: for many passes run at once
    /// (a sweep), one a core.
    Caller,
}

/// Run `steps` in stretches of [`STRETCH_S`], handing each stretch to
/// `sink` (while the next is simulated, with [`RailThreads::OnePerRail`]),
/// until done or `interrupt` is set; `progress` counts the steps of all
/// rails. The first observation is the settled start. Returns the steps
/// done.
#[allow(clippy::too_many_arguments)]
pub fn run(
    rails: &mut TrainRun,
    observers: &mut [RailObserver],
    steps: usize,
    dt: f64,
    sink: &mut impl Sink,
    interrupt: &AtomicBool,
    progress: &AtomicUsize,
    threads: RailThreads,
) -> Result<usize, PassError> {
    let stretch = ((STRETCH_S / dt).round() as usize).max(1);
    let rate = observers.first().map_or(1.0, |(d, _)| d.rate());
    train::observe_rails(rails, observers);
    let mut taken = 0;
    let mut pending = drain(observers);
    loop {
        let n = stretch.min(steps - taken);
        let stop = n == 0 || interrupt.load(Ordering::Relaxed);
        match threads {
            RailThreads::OnePerRail => std::thread::scope(|scope| -> Result<(), PassError> {
                let sim = (!stop).then(|| scope.spawn(|| train::run_rails(rails, observers, n, progress)));
                let written = sink.write(&pending, rate);
                if let Some(h) = sim {
                    h.join().expect("the rails' threads do not panic")?;
                }
                Ok(written?)
            })?,
            RailThreads::Caller => {
                sink.write(&pending, rate)?;
                if !stop {
                    train::run_rails_in_turn(rails, observers, n, progress)?;
                }
            }
        }
        if stop {
            return Ok(taken);
        }
        taken += n;
        pending = drain(observers);
    }
}

fn drain(observers: &mut [RailObserver]) -> Vec<(DaqSamples, TraceBlock)> {
    observers.iter_mut().map(|(d, t)| (d.take(), t.take())).collect()
}
