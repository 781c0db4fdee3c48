//! One run of a sweep: the scenario's train passes the site from a settled
//! state (as `wildtwin simulate --consist` runs it), the detector reads the
//! channels kept in memory, and each simulated wheel gets a result row:
//! its truth (static load, true peak over the instrumented stretch and
//! inside the windows the detector read it in, [`crate::evaluate`]) beside
//! the detector's readings. A detection that matches no simulated wheel
//! gets a row of its own, with no truth.

use crate::evaluate::{self, Evaluation, Truth, TruthMemory};
use crate::record::memory::DaqMemory;
use crate::record::wheel_field;
use crate::run::observers::tread_label;
use crate::run::{PreparedPass, RailThreads, RunControl};
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct RunError(pub String);

fn failed(e: impl std::fmt::Display) -> RunError {
    RunError(e.to_string())
}

/// One wheel's result: its identity, its truth and the detector's reading
/// (`None` where there is none: a wheel not detected, or a detection of no
/// simulated wheel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WheelRow {
    pub car: usize,
    pub truck: usize,
    pub axle: usize,
    pub side: String,
    pub tread: String,
    pub static_load_n: Option<f64>,
    /// The largest true contact force over the instrumented stretch.
    pub true_peak_n: Option<f64>,
    /// The largest inside the windows the detector read the wheel in.
    pub true_peak_windows_n: Option<f64>,
    pub detected: bool,
    /// Whether the row is a simulated wheel (false: a detection of none).
    pub matched: bool,
    pub average_n: Option<f64>,
    pub maximum_n: Option<f64>,
    pub dynamic_n: Option<f64>,
    pub ratio: Option<f64>,
    pub acceleration_m_s2: Option<f64>,
    pub cribs: Option<usize>,
    pub coverage: Option<f64>,
    /// The alarm levels raised, `;`-separated.
    pub alarms: String,
}

impl WheelRow {
    /// A wheel's row with no truth and no reading yet.
    fn unread(car: usize, truck: usize, axle: usize, side: &str) -> Self {
        Self {
            car,
            truck,
            axle,
            side: side.to_string(),
            tread: String::new(),
            static_load_n: None,
            true_peak_n: None,
            true_peak_windows_n: None,
            detected: false,
            matched: true,
            average_n: None,
            maximum_n: None,
            dynamic_n: None,
            ratio: None,
            acceleration_m_s2: None,
            cribs: None,
            coverage: None,
            alarms: String::new(),
        }
    }
}

/// What a run did besides its rows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunStats {
    pub steps: usize,
    pub dof_per_rail: usize,
    pub simulated_s: f64,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Run `scenario`, writing its recording to `recording` if given.
pub fn run(scenario: &Scenario, recording: Option<&Path>) -> Result<(Vec<WheelRow>, RunStats), RunError> {
    let mut prepared = crate::run::prepare(scenario).map_err(failed)?;
    let mut memory = (DaqMemory::default(), TruthMemory::new(prepared.setup.truth));
    let control = RunControl::new(RailThreads::Caller);
    let (outcome, _) = prepared
        .record(recording, &mut memory, &control)
        .map_err(failed)?;
    let (daq, truth) = memory;
    let input = prepared.detector_input(&daq);
    let report = detector::detect(&input, &prepared.parsed.detector).map_err(failed)?;
    let mut scored = Truth::new(&input, &report);
    truth.feed(&prepared.setup, &outcome.extremes, &mut scored);
    let scores = evaluate::evaluate(&report, &scored, &prepared.parsed.detector.rules);
    let stats = RunStats {
        steps: outcome.steps,
        dof_per_rail: prepared.dof_per_rail(),
        simulated_s: outcome.simulated_s,
    };
    Ok((rows(&prepared, &report, &scored, &scores), stats))
}

/// A row for every simulated wheel, with the detector's reading of it if
/// any, then one for every detection of no simulated wheel.
fn rows(pass: &PreparedPass, report: &detector::Report, truth: &Truth, scores: &Evaluation) -> Vec<WheelRow> {
    let mut rows = Vec::new();
    let mut used = vec![false; report.wheels.len()];
    for rail in &pass.setup.rails {
        let side = detector::Rail::parse(rail.side.name()).expect("a rail is left or right");
        for wheel in &rail.wheels {
            let name = wheel_field(&wheel.id);
            let found = scores.wheels.iter().enumerate().find(|(k, s)| {
                !used[*k] && s.side == side && s.truth_wheel.as_deref() == Some(name.as_str())
            });
            let site_peak = truth.site_peak(side, &name);
            let mut row = WheelRow::unread(wheel.id.car, wheel.id.truck, wheel.id.axle, rail.side.name());
            row.tread = tread_label(&pass.parsed.train, &wheel.id);
            row.static_load_n = truth.static_load(side, &name).and_then(finite);
            row.true_peak_n = finite(site_peak);
            if let Some((k, score)) = found {
                used[k] = true;
                row.true_peak_windows_n = finite(score.true_peak_windows_n);
                reading(&mut row, &report.wheels[k]);
            }
            rows.push(row);
        }
    }
    for (k, w) in report.wheels.iter().enumerate().filter(|(k, _)| !used[*k]) {
        let mut row = WheelRow::unread(w.car, w.truck, w.axle, w.side.name());
        row.matched = false;
        row.true_peak_windows_n = finite(scores.wheels[k].true_peak_windows_n);
        reading(&mut row, w);
        rows.push(row);
    }
    rows
}

/// Fill `row` with the detector's reading `w`.
fn reading(row: &mut WheelRow, w: &detector::WheelReading) {
    row.detected = true;
    row.average_n = finite(w.average_n);
    row.maximum_n = finite(w.maximum_n);
    row.dynamic_n = finite(w.dynamic_n);
    row.ratio = finite(w.dynamic_ratio);
    row.acceleration_m_s2 = finite(w.peak_accel_m_s2);
    row.cribs = Some(w.cribs);
    row.coverage = finite(w.coverage);
    row.alarms = w.alarms.join(";");
}
