//! The detector scored against the truth: each detected wheel is matched
//! to the simulated wheel that was at the site's reference point when the
//! detector says it passed, and its readings are compared with that
//! wheel's true contact force (the `/truth/{rail}/contact_force` and
//! `wheel_x` topics) and its static load (the `wheels` metadata).
//!
//! - the **windows' true peak**: the largest true contact force while the
//!   wheel's contact was inside one of the windows the detector read it in;
//!   the detector's maximum is compared with it (`maximum_error`);
//! - the **site's true peak**: the largest while the wheel was on the
//!   instrumented stretch, from the first gauge to the last of its rail;
//!   `maximum / site peak` below one is the coverage effect: an impact that
//!   lands between windows is not seen;
//! - the average against the static load (`average_error`);
//! - every simulated wheel that crossed the instrumented stretch is to be
//!   detected, with its car, truck and axle;
//! - each alarm rule against its truth label, the same rule applied to the
//!   truth (the site's true peak for `maximum`, that less the static load
//!   for `dynamic`, over it for `ratio`, the static load for `average`;
//!   `acceleration` has no truth and is not scored): a missed alarm is a
//!   labelled wheel without the alarm, a false alarm the converse.
//!
//! The truth comes from a recording's truth topics ([`read_truth`], in one
//! streaming pass), or from a run kept in memory ([`TruthMemory`], for
//! sweeps); either holds what the recording's [`TruthRecord`] keeps: by
//! default the wheels near the site, at every step.

use crate::instrument::DaqSamples;
use crate::record::Sink;
use crate::record::read::{Content, Contents, Ends, TopicMessage, doubles};
use crate::record::{RecordError, Setup, TruthRecord, wheel_field};
use crate::sim::truth::{TraceBlock, WheelExtremes};
use detector::{Measure, Rail, Recording, Report, WheelReading};
use serde::Serialize;
use std::collections::BTreeMap;

/// Why a recording cannot be evaluated.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {what}")]
pub struct EvaluateError {
    pub file: String,
    pub what: String,
}

/// A wheel's truth where it was recorded: the instants, and at each its
/// contact force and contact position.
#[derive(Clone, Debug, Default)]
pub struct WheelTruth {
    pub time: Vec<f64>,
    pub force: Vec<f64>,
    pub x: Vec<f64>,
}

impl WheelTruth {
    /// Whether `t` lies within the instants it was recorded at.
    fn covers(&self, t: f64) -> bool {
        self.time.first().is_some_and(|&a| a <= t) && self.time.last().is_some_and(|&b| t <= b)
    }

    /// Cut to the instants it has both values for (a recording cut between
    /// a step's force and position messages has one more of one).
    fn cut_to_common_instants(&mut self) {
        let n = self.time.len().min(self.force.len()).min(self.x.len());
        self.time.truncate(n);
        self.force.truncate(n);
        self.x.truncate(n);
    }
}

/// One rail's truth: per wheel (named as on the truth topics) its series,
/// and its static load.
#[derive(Clone, Debug, Default)]
pub struct RailTruth {
    pub wheels: BTreeMap<String, WheelTruth>,
    /// Static loads from the `wheels` metadata (N).
    pub static_load: BTreeMap<String, f64>,
}

/// The truth of a recording, per rail.
pub type Truth = BTreeMap<Rail, RailTruth>;

/// One message of a truth topic the evaluation reads: its rail, whether it
/// is the contact force (else the contact positions), its time, and its
/// wheels' values by name.
pub struct TruthMessage<'a> {
    pub rail: Rail,
    pub force: bool,
    pub t: f64,
    pub values: Vec<(&'a str, f64)>,
}

impl<'a> TruthMessage<'a> {
    /// The truth message `m` is, if it is one of a truth topic the
    /// evaluation reads.
    pub fn of(m: &'a TopicMessage) -> Option<Self> {
        let (rail, force) = truth_topic(&m.channel.topic)?;
        let fields = doubles(&m.data);
        let &(1, t) = fields.first()? else {
            return None;
        };
        let values = fields[1..]
            .iter()
            .filter_map(|&(number, v)| Some((m.channel.fields.get(number as usize)?.as_str(), v)))
            .collect();
        Some(TruthMessage {
            rail,
            force,
            t,
            values,
        })
    }
}

/// What [`for_each_truth`] met besides the messages.
pub struct TruthRead {
    /// The `wheels` metadata, if it was read.
    pub wheels: Option<BTreeMap<String, String>>,
    /// What was lost to damage, if anything (`FILE: ...`).
    pub damage: Option<String>,
    /// Whether any truth message was met.
    pub any: bool,
    /// Whether the recording says which truth it keeps (the `truth`
    /// metadata): then no message means no wheel came near the site.
    pub declared: bool,
}

/// Read the truth topics of a recording in one streaming pass, handing
/// each message to `visit`: what is held is the visitor's, never the file.
/// A damaged or truncated recording gives the truth that precedes the
/// damage, and says so.
pub fn for_each_truth(
    source: impl std::io::Read,
    ends: &Ends,
    file: &str,
    mut visit: impl FnMut(TruthMessage),
) -> Result<TruthRead, EvaluateError> {
    let bad = |what: String| EvaluateError {
        file: file.into(),
        what,
    };
    detector::reader::check_mcap(ends, file).map_err(|e| bad(e.what))?;
    let mut read = TruthRead {
        wheels: None,
        damage: None,
        any: false,
        declared: false,
    };
    let (mut messages, mut stopped) = (0usize, None);
    let mut contents = Contents::new(source);
    for content in contents.by_ref() {
        let m = match content {
            Err(e) if messages == 0 => return Err(bad(format!("not a readable MCAP file: {e}"))),
            Err(e) => {
                stopped = Some(e);
                break;
            }
            Ok(Content::Message(m)) => m,
            Ok(Content::Metadata(m)) if m.name == "wheels" => {
                read.wheels = Some(m.metadata);
                continue;
            }
            Ok(Content::Metadata(m)) if m.name == "truth" => {
                read.declared = true;
                continue;
            }
            Ok(_) => continue,
        };
        messages += 1;
        if let Some(truth) = TruthMessage::of(&m) {
            read.any = true;
            visit(truth);
        }
    }
    read.damage = detector::reader::loss(ends, messages, stopped.as_ref(), contents.ended())
        .map(|loss| format!("{file}: {loss}"));
    Ok(read)
}

/// Read the truth topics and the wheels' static loads from the recording
/// at `path` (named `file`), streaming. A damaged or truncated recording
/// gives the truth that precedes the damage (every wheel cut to the
/// instants it has both values for), and says so in the second value.
pub fn read_truth(path: &std::path::Path, file: &str) -> Result<(Truth, Option<String>), EvaluateError> {
    let (ends, source) = detector::reader::open(path, file).map_err(|e| EvaluateError {
        file: file.into(),
        what: e.what,
    })?;
    let mut truth: Truth = BTreeMap::new();
    let read = for_each_truth(source, &ends, file, |m| {
        let wheels = &mut truth.entry(m.rail).or_default().wheels;
        for (name, v) in m.values {
            let w = wheels.entry(name.to_string()).or_default();
            if m.force {
                w.time.push(m.t);
                w.force.push(v);
            } else {
                w.x.push(v);
            }
        }
    })?;
    if !(read.any || read.declared) {
        return Err(EvaluateError {
            file: file.into(),
            what: "has no /truth topics: nothing to evaluate against".into(),
        });
    }
    if let Some(wheels) = &read.wheels {
        static_loads(&mut truth, wheels);
    }
    for (rail, r) in truth.iter_mut() {
        for (wheel, w) in r.wheels.iter_mut() {
            if read.damage.is_some() {
                w.cut_to_common_instants();
            } else if w.x.len() != w.time.len() {
                return Err(EvaluateError {
                    file: file.into(),
                    what: format!(
                        "/truth/{}: wheel {wheel} has {} contact forces and {} positions",
                        rail.name(),
                        w.time.len(),
                        w.x.len()
                    ),
                });
            }
        }
    }
    Ok((truth, read.damage))
}

/// Each rail's true contact force and contact position at every step of
/// the wheels a recording's [`TruthRecord`] keeps, kept in memory: the truth
/// topics of a recording, for evaluating a run without writing it.
#[derive(Clone, Debug)]
pub struct TruthMemory {
    record: TruthRecord,
    /// Per rail, per wheel (in the rail's order).
    rails: Vec<Vec<WheelTruth>>,
}

impl TruthMemory {
    /// The memory of the truth `record` keeps.
    pub fn new(record: TruthRecord) -> Self {
        Self {
            record,
            rails: Vec::new(),
        }
    }

    /// The truth as [`read_truth`] reads it from the recording of this
    /// run: per rail and wheel (named as on the truth topics) the force
    /// and position series, and the static loads.
    pub fn truth(&self, setup: &Setup, extremes: &[Vec<WheelExtremes>]) -> Truth {
        let mut truth = Truth::new();
        for ((rail, wheels), ext) in setup.rails.iter().zip(&self.rails).zip(extremes) {
            let side = Rail::parse(rail.side.name()).expect("a rail is left or right");
            let mut r = RailTruth::default();
            for ((wheel, w), e) in rail.wheels.iter().zip(wheels).zip(ext) {
                let name = wheel_field(&wheel.id);
                if !w.time.is_empty() {
                    r.wheels.insert(name.clone(), w.clone());
                }
                r.static_load.insert(name, e.static_load);
            }
            truth.insert(side, r);
        }
        truth
    }
}

impl Sink for TruthMemory {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], _rate: f64) -> Result<(), RecordError> {
        self.rails.resize(rails.len().max(self.rails.len()), Vec::new());
        for (wheels, (_, block)) in self.rails.iter_mut().zip(rails) {
            let n = block.wheels;
            wheels.resize(n.max(wheels.len()), WheelTruth::default());
            for (k, &t) in block.times.iter().enumerate() {
                for (w, truth) in wheels.iter_mut().enumerate().take(n) {
                    let x = block.x[k * n + w];
                    if self.record.keeps_wheel_at(x) {
                        truth.time.push(t);
                        truth.force.push(block.contact[k * n + w]);
                        truth.x.push(x);
                    }
                }
            }
        }
        Ok(())
    }
}

/// The rail of a truth topic the evaluation reads, and whether it is the
/// contact force (else the wheel positions).
fn truth_topic(topic: &str) -> Option<(Rail, bool)> {
    let (side, what) = topic.strip_prefix("/truth/")?.split_once('/')?;
    let force = match what {
        "contact_force" => true,
        "wheel_x" => false,
        _ => return None,
    };
    Some((Rail::parse(side)?, force))
}

/// The wheels' static loads from the `wheels` metadata (`rail/wheel` ->
/// JSON with `static_load_n`).
fn static_loads(truth: &mut Truth, metadata: &BTreeMap<String, String>) {
    for (key, value) in metadata {
        let (Some((side, wheel)), Ok(v)) = (
            key.split_once('/'),
            serde_json::from_str::<serde_json::Value>(value),
        ) else {
            continue;
        };
        if let (Some(rail), Some(load)) = (Rail::parse(side), v["static_load_n"].as_f64()) {
            truth
                .entry(rail)
                .or_default()
                .static_load
                .insert(wheel.to_string(), load);
        }
    }
}

/// A detected wheel scored.
#[derive(Clone, Debug, Serialize)]
pub struct WheelScore {
    pub car: usize,
    pub truck: usize,
    pub axle: usize,
    pub side: Rail,
    /// The simulated wheel it is matched to (`c1_t1_a1`), if any.
    pub truth_wheel: Option<String>,
    pub id_match: bool,
    pub maximum_n: f64,
    pub average_n: f64,
    pub true_peak_windows_n: f64,
    pub true_peak_site_n: f64,
    pub static_load_n: f64,
    /// `maximum / windows' true peak - 1`.
    pub maximum_error: f64,
    /// `maximum / site's true peak`.
    pub maximum_to_site_peak: f64,
    /// `average / static load - 1`.
    pub average_error: f64,
    pub coverage: f64,
    pub alarms: Vec<String>,
    pub truth_alarms: Vec<String>,
}

/// An alarm level's score.
#[derive(Clone, Debug, Serialize)]
pub struct LevelScore {
    pub level: String,
    pub measure: Measure,
    pub threshold: f64,
    /// Wheels whose truth reaches the threshold.
    pub labelled: usize,
    pub raised: usize,
    pub missed: usize,
    pub false_alarms: usize,
    /// `false` for a measure without truth (acceleration).
    pub scored: bool,
}

/// The aggregate scores.
#[derive(Clone, Debug, Serialize)]
pub struct Aggregate {
    /// Simulated wheels that crossed the instrumented stretch.
    pub true_wheels: usize,
    pub detected_wheels: usize,
    pub matched_wheels: usize,
    pub ids_correct: usize,
    pub true_axles: usize,
    pub detected_axles: usize,
    pub maximum_error_mean: f64,
    pub maximum_error_worst: f64,
    pub average_error_mean: f64,
    pub average_error_worst: f64,
    /// The simulated wheels not detected (`left/c1_t1_a1`).
    pub missed_wheels: Vec<String>,
}

/// The evaluation of a report.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    pub wheels: Vec<WheelScore>,
    pub aggregate: Aggregate,
    pub alarms: Vec<LevelScore>,
}

/// How far (m) a truth wheel may be from the reference point at the
/// detected wheel's time and still be the same wheel.
const MATCH_M: f64 = 0.5;

/// The value of series `v` at time `t` (linear between instants).
fn at(time: &[f64], v: &[f64], t: f64) -> f64 {
    let k = time.partition_point(|&s| s < t);
    match k {
        0 => v[0],
        k if k == time.len() => v[k - 1],
        k => {
            let f = (t - time[k - 1]) / (time[k] - time[k - 1]);
            v[k - 1] + f * (v[k] - v[k - 1])
        }
    }
}

/// The instrumented stretch of `rail`: from its first gauge to its last (m).
pub fn instrumented_zone<S>(recording: &Recording<S>, rail: Rail) -> [f64; 2] {
    let xs = recording
        .cribs
        .iter()
        .filter(|c| c.rail == rail)
        .flat_map(|c| c.gauges_m);
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    [lo, hi]
}

/// The largest force while `x` is inside one of `zones`.
pub fn peak_inside(force: &[f64], x: &[f64], zones: &[[f64; 2]]) -> f64 {
    force
        .iter()
        .zip(x)
        .filter(|(_, x)| zones.iter().any(|[a, b]| (a.min(*b)..=a.max(*b)).contains(*x)))
        .map(|(f, _)| *f)
        .fold(f64::NAN, f64::max)
}

/// The rule's truth value for a wheel.
pub fn truth_value(measure: Measure, site_peak: f64, static_load: f64) -> Option<f64> {
    match measure {
        Measure::Maximum => Some(site_peak),
        Measure::Dynamic => Some(site_peak - static_load),
        Measure::Ratio => Some(site_peak / static_load),
        Measure::Average => Some(static_load),
        Measure::Acceleration => None,
    }
}

/// The simulated wheel `w` was: the one nearest the reference point at the
/// detected wheel's time, within [`MATCH_M`], among those recorded then.
fn matched<'a>(r: &'a RailTruth, w: &WheelReading, reference: f64) -> Option<&'a str> {
    r.wheels
        .iter()
        .filter(|(_, truth)| truth.covers(w.time_s))
        .map(|(name, truth)| {
            (
                name.as_str(),
                (at(&truth.time, &truth.x, w.time_s) - reference).abs(),
            )
        })
        .filter(|(_, d)| *d < MATCH_M)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, _)| n)
}

/// Score `report` (the detector's reading of `recording`) against `truth`.
pub fn evaluate<S>(
    recording: &Recording<S>,
    report: &Report,
    truth: &Truth,
    rules: &[detector::Rule],
) -> Evaluation {
    let zone = |rail: Rail| instrumented_zone(recording, rail);
    let mut found: Vec<(Rail, String)> = Vec::new();
    let mut scores = Vec::new();
    for w in &report.wheels {
        let rail_truth = truth.get(&w.side);
        let name = rail_truth.and_then(|r| matched(r, w, report.train.reference_m));
        let series = rail_truth
            .zip(name)
            .and_then(|(r, n)| Some((r, r.wheels.get(n)?, n)));
        let (windows_peak, site_peak, static_load) = match series {
            Some((r, truth, n)) => {
                let windows: Vec<[f64; 2]> = w.readings.iter().map(|c| c.window_m).collect();
                (
                    peak_inside(&truth.force, &truth.x, &windows),
                    peak_inside(&truth.force, &truth.x, &[zone(w.side)]),
                    r.static_load.get(n).copied().unwrap_or(f64::NAN),
                )
            }
            None => (f64::NAN, f64::NAN, f64::NAN),
        };
        if let Some(n) = name {
            found.push((w.side, n.to_string()));
        }
        let truth_alarms = rules
            .iter()
            .filter(|rule| {
                truth_value(rule.measure, site_peak, static_load).is_some_and(|v| v >= rule.threshold)
            })
            .map(|rule| rule.level.clone())
            .collect();
        scores.push(WheelScore {
            car: w.car,
            truck: w.truck,
            axle: w.axle,
            side: w.side,
            id_match: name == Some(&format!("c{}_t{}_a{}", w.car, w.truck, w.axle)),
            truth_wheel: name.map(str::to_string),
            maximum_n: w.maximum_n,
            average_n: w.average_n,
            true_peak_windows_n: windows_peak,
            true_peak_site_n: site_peak,
            static_load_n: static_load,
            maximum_error: w.maximum_n / windows_peak - 1.0,
            maximum_to_site_peak: w.maximum_n / site_peak,
            average_error: w.average_n / static_load - 1.0,
            coverage: w.coverage,
            alarms: w.alarms.clone(),
            truth_alarms,
        });
    }
    let mut crossed = Vec::new();
    for (rail, r) in truth {
        let [lo, hi] = zone(*rail);
        for (name, truth) in &r.wheels {
            let x = &truth.x;
            let crossed_zone = x.first().is_some_and(|&a| a < lo) && x.last().is_some_and(|&b| b > hi);
            if crossed_zone {
                crossed.push((*rail, name.clone()));
            }
        }
    }
    let missed_wheels: Vec<String> = crossed
        .iter()
        .filter(|c| !found.contains(c))
        .map(|(r, n)| format!("{}/{n}", r.name()))
        .collect();
    let true_axles = crossed
        .iter()
        .map(|(_, n)| n)
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let errors = |f: fn(&WheelScore) -> f64| {
        let e: Vec<f64> = scores.iter().map(f).filter(|e| e.is_finite()).collect();
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let worst = e
            .iter()
            .copied()
            .fold(0.0f64, |w, x| if x.abs() > w.abs() { x } else { w });
        (if e.is_empty() { f64::NAN } else { mean }, worst)
    };
    let (max_mean, max_worst) = errors(|s| s.maximum_error);
    let (avg_mean, avg_worst) = errors(|s| s.average_error);
    let alarms = rules
        .iter()
        .map(|rule| {
            let scored = rule.measure != Measure::Acceleration;
            let labelled = |s: &&WheelScore| s.truth_alarms.contains(&rule.level);
            let raised = |s: &&WheelScore| s.alarms.contains(&rule.level);
            LevelScore {
                level: rule.level.clone(),
                measure: rule.measure,
                threshold: rule.threshold,
                labelled: scores.iter().filter(labelled).count(),
                raised: scores.iter().filter(raised).count(),
                missed: scores.iter().filter(|s| labelled(s) && !raised(s)).count(),
                false_alarms: if scored {
                    scores.iter().filter(|s| raised(s) && !labelled(s)).count()
                } else {
                    0
                },
                scored,
            }
        })
        .collect();
    Evaluation {
        aggregate: Aggregate {
            true_wheels: crossed.len(),
            detected_wheels: report.wheels.len(),
            matched_wheels: found.len(),
            ids_correct: scores.iter().filter(|s| s.id_match).count(),
            true_axles,
            detected_axles: report.train.axles,
            maximum_error_mean: max_mean,
            maximum_error_worst: max_worst,
            average_error_mean: avg_mean,
            average_error_worst: avg_worst,
            missed_wheels,
        },
        wheels: scores,
        alarms,
    }
}
