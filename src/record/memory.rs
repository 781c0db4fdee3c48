//! The detector's input straight from a run, without a file: each rail's
//! DAQ samples kept in memory, and the [`detector::Recording`] they make
//! with the setup's channel layout and calibration, the same numbers
//! `detector::read_mcap` reads back from the recording.

use super::Sink;
use super::{RecordError, Setup};
use crate::instrument::{DaqSamples, SensorKind};
use crate::sim::truth::TraceBlock;
use detector::{Accelerometer, Crib, Issue, Rail, Recording, Scale, SeriesBuilder};

/// Each rail's DAQ samples, stretch by stretch, in the order of the
/// setup's rails.
#[derive(Clone, Debug, Default)]
pub struct DaqMemory {
    pub rails: Vec<Vec<DaqSamples>>,
}

impl Sink for DaqMemory {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], _rate: f64) -> Result<(), RecordError> {
        self.rails.resize(rails.len().max(self.rails.len()), Vec::new());
        for (kept, (daq, _)) in self.rails.iter_mut().zip(rails) {
            if !daq.is_empty() {
                kept.push(daq.clone());
            }
        }
        Ok(())
    }
}

/// The detector's input of the run whose samples `memory` kept.
pub fn detector_recording(setup: &Setup, memory: &DaqMemory) -> Recording {
    let rate = setup.chain.sample_rate;
    let mut recording = Recording::default();
    for (rail, stretches) in setup.rails.iter().zip(&memory.rails) {
        let side = Rail::parse(rail.side.name()).expect("a rail is left or right");
        for (j, sensor) in rail.sensors.iter().enumerate() {
            let source = format!("{}/{}", side.name(), sensor.name);
            let mut builder = SeriesBuilder::new(source.clone(), rate);
            let mut column = Vec::new();
            for s in stretches {
                column.clear();
                column.extend((0..s.len()).map(|k| s.row(k)[j]));
                builder.push(s.first as f64 / rate, &column);
            }
            let (series, mut issues) = builder.finish();
            recording.issues.append(&mut issues);
            let scale = Scale::of(setup.chain.stages(sensor.kind()).scale());
            let positions = sensor.positions();
            match sensor.kind() {
                SensorKind::Circuit => {
                    let Some(c) = setup
                        .calibration
                        .iter()
                        .find(|c| c.side == rail.side && c.name == sensor.name)
                    else {
                        recording.issues.push(Issue {
                            source,
                            message: "has no calibration record: not used".into(),
                        });
                        continue;
                    };
                    recording.cribs.push(Crib {
                        name: sensor.name.clone(),
                        rail: side,
                        gauges_m: [positions[0], positions[1]],
                        window_m: Some([c.window_from, c.window_to]),
                        constant_n_per_strain: c.constant,
                        scale,
                        series,
                    });
                }
                SensorKind::Accelerometer => recording.accelerometers.push(Accelerometer {
                    name: sensor.name.clone(),
                    rail: side,
                    x_m: positions[0],
                    scale,
                    series,
                }),
                SensorKind::FootGauge => {}
            }
        }
    }
    recording
}
