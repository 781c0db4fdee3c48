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
//! sweeps); either gives what the recording's [`TruthRecord`] keeps (by
//! default the wheels near the site, at every step), and the evaluation
//! reduces it as it comes, sample by sample, to a few numbers a wheel
//! ([`Truth`], built for the report): its memory does not grow with the
//! recording's length.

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

/// One instant of a wheel's truth: the time, its contact force and its
/// contact position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    pub t: f64,
    pub force: f64,
    pub x: f64,
}

/// A simulated wheel's truth reduced, a sample at a time in time order, to
/// what the evaluation scores: its first and last positions, its true peak
/// on the instrumented stretch and in each of its rail's crib windows, and
/// (through [`RailTruth::meet`]) where it was at each detected wheel's
/// time.
#[derive(Clone, Debug)]
struct WheelTruth {
    first_x: f64,
    last: TruthSample,
    site_peak: f64,
    window_peaks: Vec<f64>,
    /// The first of the rail's detected wheels (by time) not yet passed.
    next_detected: usize,
}

/// A detected wheel as its rail's truth is scored for it.
#[derive(Clone, Debug)]
struct Detected {
    time_s: f64,
    /// Its readings' windows, as indices into [`RailTruth::windows`].
    windows: Vec<usize>,
    /// The simulated wheel nearest the reference point at its time, within
    /// [`MATCH_M`], and how near.
    nearest: Option<(f64, String)>,
}

/// One rail's truth as the evaluation holds it: per simulated wheel (named
/// as on the truth topics) what it scores, and the static loads. It holds
/// a few numbers a wheel, never the series.
#[derive(Clone, Debug)]
struct RailTruth {
    /// The instrumented stretch: from the rail's first gauge to its last.
    zone: [f64; 2],
    /// The distinct crib windows the report read the rail's wheels in.
    windows: Vec<[f64; 2]>,
    /// The rail's detected wheels, by time.
    detected: Vec<Detected>,
    wheels: BTreeMap<String, WheelTruth>,
    static_load: BTreeMap<String, f64>,
}

/// Whether `x` lies between `a` and `b`.
fn inside([a, b]: [f64; 2], x: f64) -> bool {
    (a.min(b)..=a.max(b)).contains(&x)
}

/// The position between samples `a` and `b` at time `t` (linear).
fn position_at(a: TruthSample, b: TruthSample, t: f64) -> f64 {
    let f = (t - a.t) / (b.t - a.t);
    a.x + f * (b.x - a.x)
}

impl RailTruth {
    fn new(zone: [f64; 2]) -> Self {
        Self {
            zone,
            windows: Vec::new(),
            detected: Vec::new(),
            wheels: BTreeMap::new(),
            static_load: BTreeMap::new(),
        }
    }

    /// Take in the detected wheel `w`, the next by time.
    fn detect(&mut self, w: &WheelReading) {
        let mut windows = Vec::new();
        for reading in &w.readings {
            let window = reading.window_m;
            let k = match self.windows.iter().position(|v| *v == window) {
                Some(k) => k,
                None => {
                    self.windows.push(window);
                    self.windows.len() - 1
                }
            };
            windows.push(k);
        }
        self.detected.push(Detected {
            time_s: w.time_s,
            windows,
            nearest: None,
        });
    }

    /// Take in a sample of `wheel`'s truth, the next in its time order.
    fn add(&mut self, wheel: &str, s: TruthSample, reference: f64) {
        let Self {
            zone,
            windows,
            detected,
            wheels,
            ..
        } = self;
        let (w, previous) = match wheels.get_mut(wheel) {
            Some(w) => {
                let previous = w.last;
                w.last = s;
                (w, Some(previous))
            }
            None => {
                let w = WheelTruth {
                    first_x: s.x,
                    last: s,
                    site_peak: f64::NAN,
                    window_peaks: vec![f64::NAN; windows.len()],
                    next_detected: detected.partition_point(|d| d.time_s < s.t),
                };
                (wheels.entry(wheel.to_string()).or_insert(w), None)
            }
        };
        while let Some(d) = detected.get_mut(w.next_detected).filter(|d| d.time_s <= s.t) {
            let x = previous.map_or(s.x, |p| position_at(p, s, d.time_s));
            Self::meet(d, wheel, (x - reference).abs());
            w.next_detected += 1;
        }
        if inside(*zone, s.x) {
            w.site_peak = w.site_peak.max(s.force);
        }
        for (peak, window) in w.window_peaks.iter_mut().zip(windows.iter()) {
            if inside(*window, s.x) {
                *peak = peak.max(s.force);
            }
        }
    }

    /// `wheel` was `distance` from the reference point at `d`'s time: the
    /// nearest within [`MATCH_M`] is `d`'s, the first by name of equals.
    fn meet(d: &mut Detected, wheel: &str, distance: f64) {
        let nearer = distance < MATCH_M
            && match &d.nearest {
                None => true,
                Some((best, name)) => distance < *best || (distance == *best && wheel < name.as_str()),
            };
        if nearer {
            d.nearest = Some((distance, wheel.to_string()));
        }
    }

    /// The largest true force of `wheel` while inside any of the windows
    /// `d` was read in.
    fn windows_peak(&self, wheel: &str, d: &Detected) -> f64 {
        let Some(w) = self.wheels.get(wheel) else {
            return f64::NAN;
        };
        d.windows
            .iter()
            .map(|&k| w.window_peaks[k])
            .fold(f64::NAN, f64::max)
    }
}

/// The truth of a pass as the evaluation scores it, per rail: built for a
/// report ([`Truth::new`]), fed the truth's samples wheel by wheel in time
/// order ([`Truth::add`], from [`read_truth`] or [`TruthMemory`]) and the
/// static loads. It holds a few numbers a wheel, so its memory does not
/// grow with the length of the recording.
#[derive(Clone, Debug)]
pub struct Truth {
    reference: f64,
    rails: BTreeMap<Rail, RailTruth>,
    /// Each of the report's wheels' place in its rail's `detected`.
    slots: Vec<usize>,
}

impl Truth {
    /// The truth to be gathered for `report`, the detector's reading of
    /// `recording`.
    pub fn new<S>(recording: &Recording<S>, report: &Report) -> Self {
        let mut rails: BTreeMap<Rail, RailTruth> = Rail::BOTH
            .into_iter()
            .map(|rail| (rail, RailTruth::new(instrumented_zone(recording, rail))))
            .collect();
        let mut order: Vec<usize> = (0..report.wheels.len()).collect();
        order.sort_by(|&a, &b| report.wheels[a].time_s.total_cmp(&report.wheels[b].time_s));
        let mut slots = vec![0; report.wheels.len()];
        for k in order {
            let w = &report.wheels[k];
            let rail = rails.get_mut(&w.side).expect("both rails");
            slots[k] = rail.detected.len();
            rail.detect(w);
        }
        Self {
            reference: report.train.reference_m,
            rails,
            slots,
        }
    }

    /// Take in a sample of `wheel`'s truth on `rail`, the next in its time
    /// order.
    pub fn add(&mut self, rail: Rail, wheel: &str, s: TruthSample) {
        let reference = self.reference;
        self.rails
            .get_mut(&rail)
            .expect("both rails")
            .add(wheel, s, reference);
    }

    /// Set `wheel`'s static load on `rail` (N).
    pub fn set_static_load(&mut self, rail: Rail, wheel: &str, load: f64) {
        let r = self.rails.get_mut(&rail).expect("both rails");
        r.static_load.insert(wheel.to_string(), load);
    }

    /// `wheel`'s true peak while it was on the instrumented stretch of
    /// `rail` (NaN if it was never recorded there).
    pub fn site_peak(&self, rail: Rail, wheel: &str) -> f64 {
        self.rails[&rail]
            .wheels
            .get(wheel)
            .map_or(f64::NAN, |w| w.site_peak)
    }

    /// `wheel`'s static load on `rail`, if known.
    pub fn static_load(&self, rail: Rail, wheel: &str) -> Option<f64> {
        self.rails[&rail].static_load.get(wheel).copied()
    }
}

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

/// A rail's contact forces at one step, held until their positions come
/// (a step's `contact_force` and `wheel_x` messages follow each other).
#[derive(Default)]
struct HeldForces {
    t: Option<f64>,
    names: Vec<String>,
    forces: Vec<f64>,
}

impl HeldForces {
    /// Hold the contact forces `m`; what is wrong if the forces held before
    /// had no positions.
    fn hold(&mut self, m: &TruthMessage) -> Option<String> {
        let fault = self
            .t
            .map(|t| format!("the contact forces at {t} s have no positions"));
        self.t = Some(m.t);
        self.names.resize(m.values.len(), String::new());
        for (held, (name, _)) in self.names.iter_mut().zip(&m.values) {
            held.clear();
            held.push_str(name);
        }
        self.forces.clear();
        self.forces.extend(m.values.iter().map(|&(_, f)| f));
        fault
    }

    /// Pair the positions `m` with the forces held, handing each wheel's
    /// sample to `visit`; what is wrong if they are not the same step's.
    fn pair(&mut self, m: &TruthMessage, mut visit: impl FnMut(&str, TruthSample)) -> Option<String> {
        let same_wheels =
            self.names.len() == m.values.len() && self.names.iter().zip(&m.values).all(|(a, (b, _))| a == b);
        if self.t != Some(m.t) || !same_wheels {
            return Some(format!(
                "the wheel positions at {} s do not follow their step's contact forces",
                m.t
            ));
        }
        for ((name, &force), &(_, x)) in self.names.iter().zip(&self.forces).zip(&m.values) {
            visit(name, TruthSample { t: m.t, force, x });
        }
        self.t = None;
        None
    }
}

/// What [`read_truth`] read besides the truth's samples.
pub struct TruthFacts {
    /// Each wheel's static load from the `wheels` metadata: rail, wheel
    /// (named as on the truth topics), load (N).
    pub static_loads: Vec<(Rail, String, f64)>,
    /// What was lost to damage, if anything (`FILE: ...`).
    pub damage: Option<String>,
}

/// Read the truth topics of the recording at `path` (named `file`) in one
/// streaming pass, handing each wheel's samples to `visit` in time order
/// (rail, wheel named as on the truth topics, sample): what is held is the
/// visitor's, never the series. A damaged or truncated recording gives the
/// truth that precedes the damage (each step with both its forces and its
/// positions), and says so.
pub fn read_truth(
    path: &std::path::Path,
    file: &str,
    mut visit: impl FnMut(Rail, &str, TruthSample),
) -> Result<TruthFacts, EvaluateError> {
    let bad = |what: String| EvaluateError {
        file: file.into(),
        what,
    };
    let (ends, source) = detector::reader::open(path, file).map_err(|e| bad(e.what))?;
    let mut held: BTreeMap<Rail, HeldForces> = BTreeMap::new();
    let mut fault = None;
    let read = for_each_truth(source, &ends, file, |m| {
        let rail = m.rail;
        let h = held.entry(rail).or_default();
        let wrong = if m.force {
            h.hold(&m)
        } else {
            h.pair(&m, |name, s| visit(rail, name, s))
        };
        if let Some(wrong) = wrong {
            fault.get_or_insert(format!("/truth/{}: {wrong}", rail.name()));
        }
    })?;
    if !(read.any || read.declared) {
        return Err(bad("has no /truth topics: nothing to evaluate against".into()));
    }
    for (rail, h) in &held {
        if let Some(t) = h.t {
            fault.get_or_insert(format!(
                "/truth/{}: the contact forces at {t} s have no positions",
                rail.name()
            ));
        }
    }
    if let (Some(fault), None) = (fault, &read.damage) {
        return Err(bad(fault));
    }
    Ok(TruthFacts {
        static_loads: read.wheels.as_ref().map_or_else(Vec::new, static_loads),
        damage: read.damage,
    })
}

/// Each rail's true contact force and contact position at every step of
/// the wheels a recording's [`TruthRecord`] keeps, kept in memory: the truth
/// topics of a recording, for evaluating a run without writing it.
#[derive(Clone, Debug)]
pub struct TruthMemory {
    record: TruthRecord,
    /// Per rail, per wheel (in the rail's order), its samples.
    rails: Vec<Vec<Vec<TruthSample>>>,
}

impl TruthMemory {
    /// The memory of the truth `record` keeps.
    pub fn new(record: TruthRecord) -> Self {
        Self {
            record,
            rails: Vec::new(),
        }
    }

    /// Hand this run's truth to `truth` as [`read_truth`] reads it from
    /// the run's recording: each wheel's samples (named as on the truth
    /// topics) and its static load.
    pub fn feed(&self, setup: &Setup, extremes: &[Vec<WheelExtremes>], truth: &mut Truth) {
        for (r, (rail, ext)) in setup.rails.iter().zip(extremes).enumerate() {
            let side = Rail::parse(rail.side.name()).expect("a rail is left or right");
            for (w, (wheel, e)) in rail.wheels.iter().zip(ext).enumerate() {
                let name = wheel_field(&wheel.id);
                let samples = self.rails.get(r).and_then(|wheels| wheels.get(w));
                for &s in samples.into_iter().flatten() {
                    truth.add(side, &name, s);
                }
                truth.set_static_load(side, &name, e.static_load);
            }
        }
    }
}

impl Sink for TruthMemory {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], _rate: f64) -> Result<(), RecordError> {
        self.rails.resize(rails.len().max(self.rails.len()), Vec::new());
        for (wheels, (_, block)) in self.rails.iter_mut().zip(rails) {
            let n = block.wheels;
            wheels.resize(n.max(wheels.len()), Vec::new());
            for (k, &t) in block.times.iter().enumerate() {
                for (w, samples) in wheels.iter_mut().enumerate().take(n) {
                    let x = block.x[k * n + w];
                    if self.record.keeps_wheel_at(x) {
                        let force = block.contact[k * n + w];
                        samples.push(TruthSample { t, force, x });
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
fn static_loads(metadata: &BTreeMap<String, String>) -> Vec<(Rail, String, f64)> {
    metadata
        .iter()
        .filter_map(|(key, value)| {
            let (side, wheel) = key.split_once('/')?;
            let v = serde_json::from_str::<serde_json::Value>(value).ok()?;
            Some((
                Rail::parse(side)?,
                wheel.to_string(),
                v["static_load_n"].as_f64()?,
            ))
        })
        .collect()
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

/// The instrumented stretch of `rail`: from its first gauge to its last (m).
fn instrumented_zone<S>(recording: &Recording<S>, rail: Rail) -> [f64; 2] {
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

/// Score `report` (the detector's reading of a recording) against `truth`
/// (gathered for it).
pub fn evaluate(report: &Report, truth: &Truth, rules: &[detector::Rule]) -> Evaluation {
    let mut found: Vec<(Rail, String)> = Vec::new();
    let mut scores = Vec::new();
    for (w, &slot) in report.wheels.iter().zip(&truth.slots) {
        let rail = &truth.rails[&w.side];
        let detected = &rail.detected[slot];
        let name = detected.nearest.as_ref().map(|(_, name)| name.as_str());
        let (windows_peak, site_peak, static_load) = match name {
            Some(n) => (
                rail.windows_peak(n, detected),
                truth.site_peak(w.side, n),
                truth.static_load(w.side, n).unwrap_or(f64::NAN),
            ),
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
    for (side, rail) in &truth.rails {
        let [lo, hi] = rail.zone;
        for (name, w) in &rail.wheels {
            if w.first_x < lo && w.last.x > hi {
                crossed.push((*side, name.clone()));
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

#[cfg(test)]
mod tests {
    use super::*;
    use detector::CribReading;

    /// The value of series `v` at time `t`, linear between instants: the
    /// whole-series definition the streamed reduction must agree with.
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

    /// The largest of `samples`' forces while their position is in one of
    /// `zones`, over the whole series.
    fn peak_inside(samples: &[TruthSample], zones: &[[f64; 2]]) -> f64 {
        samples
            .iter()
            .filter(|s| zones.iter().any(|&z| inside(z, s.x)))
            .map(|s| s.force)
            .fold(f64::NAN, f64::max)
    }

    fn detected_wheel(time_s: f64, windows: &[[f64; 2]]) -> WheelReading {
        let reading = |window_m: [f64; 2]| CribReading {
            crib: String::new(),
            time_s,
            window_m,
            average_n: 0.0,
            maximum_n: 0.0,
        };
        WheelReading {
            car: 1,
            truck: 1,
            axle: 1,
            side: Rail::Left,
            speed_m_s: 20.0,
            average_n: 0.0,
            maximum_n: 0.0,
            dynamic_n: 0.0,
            dynamic_ratio: 0.0,
            peak_accel_m_s2: 0.0,
            cribs: windows.len(),
            coverage: 1.0,
            alarms: Vec::new(),
            time_s,
            train_position_m: 0.0,
            readings: windows.iter().copied().map(reading).collect(),
        }
    }

    /// Three wheels at 20 m/s sampled every 0.7 ms (one recorded only
    /// from 9 m on, as the truth zone keeps it), five detected wheels (one
    /// 0.3 m off its wheel, one at a time no wheel is near, one before any
    /// truth): the reduction gives, bit for bit, the match, the windows'
    /// peak, the site's peak and the crossing that the whole series give.
    #[test]
    fn the_streamed_truth_scores_as_the_whole_series_do() {
        let (zone, reference) = ([10.0, 14.0], 12.0);
        let (a, b) = ([10.5, 11.5], [13.5, 12.5]);
        let starts = [
            ("c1_t1_a1", 4.0, -f64::INFINITY),
            ("c1_t1_a2", 2.2, 9.0),
            ("c1_t2_a1", -6.0, -f64::INFINITY),
        ];
        let series: Vec<(&str, Vec<TruthSample>)> = starts
            .iter()
            .map(|&(name, x0, from)| {
                let samples = (0..2000)
                    .map(|k| {
                        let t = k as f64 * 7e-4;
                        let x = x0 + 20.0 * t;
                        let force = 1e5 + 4e3 * (7.0 * x + x0).sin() + 1e3 * (31.0 * x).cos();
                        TruthSample { t, force, x }
                    })
                    .filter(|s| s.x >= from)
                    .collect();
                (name, samples)
            })
            .collect();
        let wheel_time = |x0: f64| (reference - x0) / 20.0;
        let detections = [
            detected_wheel(wheel_time(4.0) + 0.3 / 20.0, &[a, b]),
            detected_wheel(wheel_time(2.2), &[b]),
            detected_wheel(wheel_time(-6.0) - 1e-4, &[a]),
            detected_wheel(0.1, &[a, b]),
            detected_wheel(-1.0, &[a]),
        ];
        let mut order: Vec<&WheelReading> = detections.iter().collect();
        order.sort_by(|p, q| p.time_s.total_cmp(&q.time_s));
        let mut rail = RailTruth::new(zone);
        for w in &order {
            rail.detect(w);
        }
        for (name, samples) in &series {
            for &s in samples {
                rail.add(name, s, reference);
            }
        }
        let mut matched = 0;
        for (d, w) in rail.detected.iter().zip(&order) {
            let nearest = series
                .iter()
                .filter(|(_, s)| s[0].t <= w.time_s && w.time_s <= s[s.len() - 1].t)
                .map(|(name, s)| {
                    let (time, x): (Vec<f64>, Vec<f64>) = s.iter().map(|s| (s.t, s.x)).unzip();
                    (*name, (at(&time, &x, w.time_s) - reference).abs())
                })
                .filter(|(_, d)| *d < MATCH_M)
                .min_by(|p, q| p.1.total_cmp(&q.1));
            assert_eq!(d.nearest.as_ref().map(|(_, n)| n.as_str()), nearest.map(|n| n.0));
            if let Some((name, _)) = nearest {
                matched += 1;
                let samples = &series.iter().find(|s| s.0 == name).unwrap().1;
                let windows: Vec<[f64; 2]> = w.readings.iter().map(|r| r.window_m).collect();
                let streamed = rail.windows_peak(name, d);
                assert_eq!(streamed.to_bits(), peak_inside(samples, &windows).to_bits());
            }
        }
        assert_eq!(
            matched, 3,
            "the three wheels, not the two detections away from them"
        );
        for (name, samples) in &series {
            let w = &rail.wheels[*name];
            assert_eq!(w.site_peak.to_bits(), peak_inside(samples, &[zone]).to_bits());
            assert!(w.site_peak > 1e5, "{name} crossed the site");
            assert_eq!(
                (w.first_x, w.last.x),
                (samples[0].x, samples[samples.len() - 1].x)
            );
        }
    }
}
