//! A train's pass recorded: the observers that feed a recording (each
//! rail's DAQ and truth trace), the recording's setup, and the run loop
//! that simulates in short stretches while the previous stretch is written,
//! so that writing overlaps simulation and an interrupt stops within a
//! stretch.

use super::{InputFile, RailSetup, RecordError, RecordedWheel, Recorder, SceneCar, Setup};
use crate::calibration::{self, CalibrationError, CircuitCalibration, StaticTrack};
use crate::instrument::{Daq, DaqSamples, RateTooHigh};
use crate::sim::SimError;
use crate::site::Site;
use crate::track::Line;
use crate::train::{self, RailRun, Side, Train, TrainRun, WheelId};
use crate::truth::{Trace, TraceBlock};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Scene frames (transforms and the rail's shape) per simulated second.
pub const SCENE_RATE_HZ: f64 = 100.0;

/// Simulated time per stretch between writes (s): short, so that an
/// interrupt stops within about a second of wall time.
pub const STRETCH_S: f64 = 0.01;

/// The scene's rail shape: stations this far beyond the site's end ties,
/// this far apart (m).
const SHAPE_MARGIN_M: f64 = 2.0;
const SHAPE_STEP_M: f64 = 0.05;

/// Errors of a recorded pass.
#[derive(Debug, thiserror::Error)]
pub enum PassError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error(transparent)]
    Rate(#[from] RateTooHigh),
}

/// What one rail's run is watched by: its DAQ and its truth trace.
pub type RailObserver = (Daq, Trace);

/// Rail stations for the scene's deflected shape around the site's ties.
pub fn shape_stations(line: &Line) -> Vec<f64> {
    let ties = line.site.support.ties();
    let (a, z) = (
        ties[0].x - SHAPE_MARGIN_M,
        ties[ties.len() - 1].x + SHAPE_MARGIN_M,
    );
    let n = ((z - a) / SHAPE_STEP_M).round() as usize;
    (0..=n).map(|i| a + (z - a) * i as f64 / n as f64).collect()
}

/// Each rail's observers for a run of step `dt` on the site of `line`:
/// the DAQ of the rail's sensors, zeroed on the unloaded track `statics`,
/// and the truth trace with scene shapes at [`SCENE_RATE_HZ`].
pub fn observers(
    site: &Site,
    line: &Line,
    statics: &mut StaticTrack,
    dt: f64,
) -> Result<Vec<RailObserver>, PassError> {
    let stations = shape_stations(line);
    let shape_every = ((1.0 / SCENE_RATE_HZ) / dt).round().max(1.0) as usize;
    let mut out = Vec::new();
    for (k, side) in Side::BOTH.into_iter().enumerate() {
        let sensors = site.instruments.on(side);
        let zero = calibration::baselines(statics, &sensors)?;
        let daq = Daq::new(sensors, &zero, &site.instruments.chain, dt, k as u64)?;
        out.push((daq, Trace::new(stations.clone(), shape_every)));
    }
    Ok(out)
}

/// The treads of a wheel as reports and recordings name them.
pub fn tread_label(train: &Train, id: &WheelId) -> String {
    train.treads.get(id).map_or("perfect".to_string(), |t| {
        t.iter()
            .map(|d| d.description.clone())
            .collect::<Vec<_>>()
            .join("; ")
    })
}

/// The setup of a recording of `train`'s pass over `site` on `rails`:
/// `scenario` is completed with the site, the train and the software.
pub fn setup(
    site: &Site,
    line: &Line,
    train: &Train,
    rails: &[RailRun],
    calibration: &[CircuitCalibration],
    mut scenario: BTreeMap<String, String>,
    inputs: Vec<InputFile>,
) -> Setup {
    let rail_setups = rails
        .iter()
        .map(|r| RailSetup {
            side: r.side,
            sensors: site.instruments.on(r.side),
            wheels: r
                .wheels
                .iter()
                .map(|w| RecordedWheel {
                    id: w.id,
                    radius: w.radius,
                    tread: tread_label(train, &w.id),
                })
                .collect(),
        })
        .collect();
    let cars = (1..=train.cars.len())
        .zip(&train.cars)
        .map(|(n, c)| SceneCar {
            length: c.kind.length_over_couplers,
            wheels: rails[0]
                .wheels
                .iter()
                .enumerate()
                .filter(|(_, w)| w.id.car == n)
                .map(|(k, _)| k)
                .collect(),
        })
        .collect();
    for (k, v) in [
        ("scenario", format!("{} on {}", train.name, site.name)),
        ("site", site.name.clone()),
        ("consist", train.name.clone()),
        ("cars", train.cars.len().to_string()),
        ("axles", train.axles().to_string()),
        ("seed", site.instruments.chain.seed.to_string()),
        ("software", format!("wildtwin {}", env!("CARGO_PKG_VERSION"))),
        (
            "model",
            "Dong 1994 FE vehicle-track model, independent rails".to_string(),
        ),
    ] {
        scenario.insert(k.to_string(), v);
    }
    Setup {
        scenario,
        chain: site.instruments.chain.clone(),
        calibration: calibration.to_vec(),
        rails: rail_setups,
        cars,
        ties: line.site.support.ties().iter().map(|t| t.x).collect(),
        stations: shape_stations(line),
        inputs,
    }
}

/// Where each stretch of a run goes: per rail (in the order of the setup)
/// its DAQ samples (at `rate`) and its truth.
pub trait Sink {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError>;
}

impl Sink for Recorder {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        Recorder::write(self, rails, rate)
    }
}

impl<S: Sink> Sink for Option<S> {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.write(rails, rate))
    }
}

impl<S: Sink> Sink for &mut S {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        (**self).write(rails, rate)
    }
}

impl<A: Sink, B: Sink> Sink for (A, B) {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        self.0.write(rails, rate)?;
        self.1.write(rails, rate)
    }
}

/// Where the rails of a pass run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RailThreads {
    /// Each rail on its own thread, and the sink on the caller's: a lone
    /// pass on all the cores.
    OnePerRail,
    /// The rails in turn and then the sink, all on the caller's thread:
    /// for many passes run side by side (a sweep), one a core.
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
