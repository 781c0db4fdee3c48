//! What watches a pass and what its recording is told first: each rail's
//! observers (the DAQ of its sensors, zeroed on the unloaded track, and the
//! truth trace with the scene's rail shape) and the recording's setup (the
//! scenario's metadata, the sensors, the wheels, the scene's cars).

use super::PassError;
use crate::instrument::calibration::CircuitCalibration;
use crate::instrument::{Daq, Measurand, Sensor};
use crate::model::track::Line;
use crate::record::{InputFile, RailSetup, RecordedWheel, SceneCar, Setup, TruthRecord};
use crate::scenario::site::Site;
use crate::sim::train::{RailRun, Side, Train, WheelId};
use crate::sim::truth::{Stretch, Trace, stretch_of};
use std::collections::BTreeMap;

/// Scene frames (transforms and the rail's shape) per simulated second.
pub const SCENE_RATE_HZ: f64 = 100.0;

/// The scene's rail shape: stations this far beyond the site's end ties,
/// this far apart (m).
const SHAPE_MARGIN_M: f64 = 2.0;
const SHAPE_STEP_M: f64 = 0.05;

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
/// the DAQ of the rail's sensors, zeroed at their readings on the unloaded
/// track (`zeros`, per rail in the order of [`Side::BOTH`]), and the truth
/// trace with scene shapes at [`SCENE_RATE_HZ`].
pub fn observers(
    site: &Site,
    line: &Line,
    zeros: &[Vec<f64>],
    dt: f64,
) -> Result<Vec<RailObserver>, PassError> {
    let stations = shape_stations(line);
    let shape_every = ((1.0 / SCENE_RATE_HZ) / dt).round().max(1.0) as usize;
    let mut out = Vec::new();
    for ((k, side), zero) in Side::BOTH.into_iter().enumerate().zip(zeros) {
        let sensors = site.instruments.on(side);
        let stretch = instrumented_stretch(&sensors);
        let daq = Daq::new(sensors, zero, &site.instruments.chain, dt, k as u64)?;
        out.push((daq, Trace::new(stations.clone(), shape_every, stretch)));
    }
    Ok(out)
}

/// A rail's instrumented stretch: from the first gauge of its load circuits
/// to the last, as `evaluate` scores the site's true peak over it; none
/// without circuits.
fn instrumented_stretch(sensors: &[Sensor]) -> Stretch {
    let gauges = sensors.iter().filter_map(|s| match s.measurand {
        Measurand::ShearDifference { gauges } => Some(gauges),
        _ => None,
    });
    stretch_of(gauges.flatten())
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
            format!(
                "Dong 1994 FE vehicle-track model, {} rails",
                line.site.rails.name()
            ),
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
        truth: TruthRecord::near(&site.instruments.sensors),
    }
}
