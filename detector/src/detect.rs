//! From the channels to per-wheel readings, as a wayside wheel impact load
//! detector reports them.
//!
//! 1. **Passages.** Each crib's load signal ([`crate::signal`]) gives the
//!    times its wheels were over its centre.
//! 2. **Wheels.** Along each rail the passages are linked into wheels: the
//!    rail's speed `v0` is the median of `dx / dt` between the nearest
//!    passages of neighbouring cribs, and a wheel's passage at the next
//!    crib is the one nearest its predicted arrival, within the match
//!    tolerance. Each wheel's motion is the least-squares line
//!    `x(t) = x_m + v (t - t_m)` through its arrivals (less one whose
//!    timing an impact moved, found by leaving each out); the train's speed
//!    and acceleration are one quadratic speed history fitted to all the
//!    wheels' arrivals.
//! 3. **Readings** (per crib): the mean and the maximum of the load over
//!    the samples at which the wheel was inside the crib's valid window.
//!    Per wheel: `average` is the median of its cribs' means (robust to a
//!    crib struck by an impact), `maximum` the largest sample in any
//!    window, `dynamic = maximum - average`, `ratio = maximum / average`;
//!    the peak `|a|` of the rail's accelerometers while the wheel is near
//!    them; and the coverage: the share of the circumference `pi D` that
//!    the windows saw, the union of the windows' positions modulo `pi D`.
//!    A linked wheel whose average is below the passage's upper level is
//!    not a wheel (a wheel between the gauges reads its own load, 23 kN
//!    or more for an empty car) but the rail's ringing after an impact,
//!    linked from crib to crib: it is left out, and counted in an issue.
//! 4. **Axles, trucks, cars.** The rails' wheels pair into axles by their
//!    time at the site's reference point; the distance between successive
//!    axles is the train's speed integrated between them. A car's two
//!    trucks are further apart than any axles of one truck or of the
//!    coupled trucks of neighbouring cars, so the long gaps split the train
//!    into a car's trailing truck and the next car's leading truck, and
//!    those split at their largest gap, the coupling. Numbering follows the
//!    order of passing: car 1 is the first.
//! 5. **Alarms**: each rule whose measure reaches its threshold.

use crate::config::{Config, Measure};
use crate::input::{InvalidInput, Issue, Rail, Recording, Series};
use crate::samples::Samples;
use crate::signal::{self, CribLoad, Dead, Passage, Zeroed};
use serde::Serialize;

/// A crib's reading of one wheel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CribReading {
    pub crib: String,
    /// When the wheel was over the crib's centre (s).
    pub time_s: f64,
    /// The valid window the reading is over (m along the rail).
    pub window_m: [f64; 2],
    pub average_n: f64,
    pub maximum_n: f64,
}

/// A wheel's readings. Values a wheel could not be read for are `NaN`
/// (`null` in JSON).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WheelReading {
    pub car: usize,
    pub truck: usize,
    pub axle: usize,
    pub side: Rail,
    pub speed_m_s: f64,
    pub average_n: f64,
    pub maximum_n: f64,
    pub dynamic_n: f64,
    pub dynamic_ratio: f64,
    pub peak_accel_m_s2: f64,
    pub cribs: usize,
    pub coverage: f64,
    pub alarms: Vec<String>,
    /// When the wheel passed the site's reference point (s).
    pub time_s: f64,
    /// Its axle's distance behind the train's first axle (m).
    pub train_position_m: f64,
    pub readings: Vec<CribReading>,
}

/// The train as detected.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrainSummary {
    pub axles: usize,
    pub trucks: usize,
    pub cars: usize,
    /// Mean speed of the wheels (m/s).
    pub speed_m_s: f64,
    pub acceleration_m_s2: f64,
    /// `+1` for a train moving to increasing positions, `-1` for the other way.
    pub direction: i8,
    /// The site's reference point, where `time_s` is taken (m).
    pub reference_m: f64,
}

/// The detector's report of one train.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub train: TrainSummary,
    pub wheels: Vec<WheelReading>,
    /// The alarm levels of the configuration, in its order.
    pub levels: Vec<String>,
    pub issues: Vec<Issue>,
}

impl Report {
    /// How many wheels raised each level, in the configuration's order.
    pub fn alarm_counts(&self) -> Vec<(String, usize)> {
        self.levels
            .iter()
            .map(|l| {
                (
                    l.clone(),
                    self.wheels.iter().filter(|w| w.alarms.contains(l)).count(),
                )
            })
            .collect()
    }
}

/// Why there is no report.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DetectError {
    #[error(transparent)]
    Input(#[from] InvalidInput),
    #[error("no crib channel to detect with")]
    NoCribs,
}

/// A crib ready for detection.
struct CribSignal<'a> {
    name: &'a str,
    rail: Rail,
    centre: f64,
    /// The gauges' distance apart (m).
    span: f64,
    window: [f64; 2],
    passages: Vec<Passage>,
    /// Runs above the passage level too short for a wheel.
    short: usize,
}

/// An accelerometer's signal less its median (m/s^2).
struct AccelSignal<'a, S> {
    rail: Rail,
    x_m: f64,
    series: Series<Zeroed<'a, S>>,
}

/// Each working accelerometer's zeroed signal; dead ones become issues.
fn accel_signals<'a, S: Samples>(
    recording: &'a Recording<S>,
    issues: &mut Vec<Issue>,
) -> Vec<AccelSignal<'a, S>> {
    let mut out = Vec::new();
    for a in &recording.accelerometers {
        match signal::zeroed(&a.series, a.scale.per_unit(), 1.0) {
            Ok(series) => out.push(AccelSignal {
                rail: a.rail,
                x_m: a.x_m,
                series,
            }),
            Err(dead) => issues.push(Issue {
                source: source(a.rail, &a.name),
                message: match dead {
                    Dead::NoSamples => "has no samples; not used".into(),
                    Dead::Constant => "reads a constant: a dead channel; not used".into(),
                },
            }),
        }
    }
    out
}

/// A wheel on one rail: its passages (crib index, passage) and its motion.
#[derive(Clone, Debug)]
struct Track {
    passages: Vec<(usize, Passage)>,
    /// A passage (index) whose timing is left out of the motion.
    outlier: Option<usize>,
    x_m: f64,
    t_m: f64,
    v: f64,
}

impl Track {
    /// The arrivals `(time, crib centre)` the motion is fitted to.
    fn arrivals<'a>(&'a self, cribs: &'a [CribSignal]) -> impl Iterator<Item = (f64, f64)> + 'a {
        self.passages
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != self.outlier)
            .map(|(_, (c, p))| (p.time_s, cribs[*c].centre))
    }

    fn time_at(&self, x: f64) -> f64 {
        self.t_m + (x - self.x_m) / self.v
    }
}

/// Run the detector on `recording`.
pub fn detect<S: Samples>(recording: &Recording<S>, config: &Config) -> Result<Report, DetectError> {
    recording.validate()?;
    if recording.cribs.is_empty() {
        return Err(DetectError::NoCribs);
    }
    let mut issues = recording.issues.clone();
    let accels = accel_signals(recording, &mut issues);
    let (mut cribs, loads) = crib_signals(recording, &accels, config, &mut issues);
    let reference = recording.cribs.iter().map(|c| c.centre()).sum::<f64>() / recording.cribs.len() as f64;
    let mut rails: Vec<(Rail, Vec<Track>)> = Vec::new();
    for rail in Rail::BOTH {
        if let Some(tracks) = wheels_on(rail, &mut cribs, config, &mut issues) {
            let loaded = loaded_tracks(rail, tracks, (&cribs, &loads), &accels, config, &mut issues);
            rails.push((rail, loaded));
        }
    }
    let direction: i8 = match rails.iter().flat_map(|(_, t)| t).map(|t| t.v).sum::<f64>() {
        s if s < 0.0 => -1,
        _ => 1,
    };
    let axles = pair_sides(&rails, reference, config.match_tolerance_m);
    let motion = TrainMotion::fit(rails.iter().flat_map(|(_, t)| t), &cribs);
    let numbering = number(&axles, &motion, config.car_truck_gap_min_m, &mut issues);
    let mut wheels = Vec::new();
    for (axle, ids) in axles.iter().zip(&numbering) {
        let mut sides = axle.wheels.clone();
        sides.sort_by_key(|&(r, _)| rails[r].0);
        for (r, w) in sides {
            let (rail, tracks) = &rails[r];
            let mut reading = read_wheel(&tracks[w], (&cribs, &loads), &accels, *rail, config);
            reading.car = ids.car;
            reading.truck = ids.truck;
            reading.axle = ids.axle;
            reading.time_s = tracks[w].time_at(reference);
            reading.train_position_m = ids.position;
            reading.alarms = alarms(&reading, config);
            wheels.push(reading);
        }
    }
    let trucks = numbering
        .iter()
        .map(|n| (n.car, n.truck))
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    Ok(Report {
        train: TrainSummary {
            axles: axles.len(),
            trucks,
            cars: numbering.last().map_or(0, |n| n.car),
            speed_m_s: motion.speed,
            acceleration_m_s2: motion.acceleration,
            direction,
            reference_m: reference,
        },
        wheels,
        levels: config.rules.iter().map(|r| r.level.clone()).collect(),
        issues,
    })
}

/// The `tracks` on `rail` that read a wheel's load: an average below the
/// passage's upper level is the rail's ringing linked from crib to crib.
fn loaded_tracks<S: Samples>(
    rail: Rail,
    tracks: Vec<Track>,
    cribs: (&[CribSignal], &[CribLoad<S>]),
    accels: &[AccelSignal<S>],
    config: &Config,
    issues: &mut Vec<Issue>,
) -> Vec<Track> {
    let count = tracks.len();
    let kept: Vec<Track> = tracks
        .into_iter()
        .filter(|t| {
            let average = read_wheel(t, cribs, accels, rail, config).average_n;
            average.is_nan() || average >= config.passage_on_n
        })
        .collect();
    if kept.len() < count {
        issues.push(Issue {
            source: rail.name().into(),
            message: format!(
                "{} linked passages read an average below {:.1} kN, less than any wheel's load (the rail's ringing after an impact): not used",
                count - kept.len(),
                config.passage_on_n / 1e3
            ),
        });
    }
    kept
}

/// The wheels seen on `rail`: its cribs' plausible passages linked along
/// the direction of travel (none if no crib saw a wheel).
fn wheels_on(
    rail: Rail,
    cribs: &mut [CribSignal],
    config: &Config,
    issues: &mut Vec<Issue>,
) -> Option<Vec<Track>> {
    let on: Vec<usize> = (0..cribs.len()).filter(|&i| cribs[i].rail == rail).collect();
    if on.is_empty() {
        return None;
    }
    let mut order: Vec<usize> = on.clone();
    order.sort_by(|&a, &b| cribs[a].centre.total_cmp(&cribs[b].centre));
    let Some(v0) = rail_speed(cribs, &order) else {
        report_silent(cribs, &on, issues);
        return None;
    };
    let implausible = keep_plausible(cribs, &on, v0) + on.iter().map(|&i| cribs[i].short).sum::<usize>();
    if implausible > 0 {
        issues.push(Issue {
            source: rail.name().into(),
            message: format!(
                "{implausible} runs above {:.1} kN were too short or too long for a wheel crossing the gauges at {:.1} km/h (rail vibration or glitches): not used",
                config.passage_on_n / 1e3,
                v0.abs() * 3.6
            ),
        });
    }
    report_silent(cribs, &on, issues);
    if v0 < 0.0 {
        order.reverse();
    }
    Some(link(cribs, &order, v0, config.match_tolerance_m))
}

/// Whether `x` lies between the two gauges.
fn between(x: f64, [a, b]: [f64; 2]) -> bool {
    a.min(b) <= x && x <= a.max(b)
}

fn source(rail: Rail, name: &str) -> String {
    format!("{}/{}", rail.name(), name)
}

/// Each working crib's load signal and passages; dead channels and
/// rejected runs become issues.
fn crib_signals<'a, S: Samples>(
    recording: &'a Recording<S>,
    accels: &[AccelSignal<'a, S>],
    config: &Config,
    issues: &mut Vec<Issue>,
) -> (Vec<CribSignal<'a>>, Vec<CribLoad<S>>) {
    let (mut out, mut loads) = (Vec::new(), Vec::new());
    for c in &recording.cribs {
        let src = source(c.rail, &c.name);
        let mut load = match signal::load(
            &c.series,
            c.scale.per_unit(),
            c.constant_n_per_strain,
            config.spike_threshold_n,
        ) {
            Ok(l) => l,
            Err(dead) => {
                let why = match dead {
                    Dead::NoSamples => "has no samples",
                    Dead::Constant => "reads a constant: a dead channel",
                };
                issues.push(Issue {
                    source: src,
                    message: format!("{why}; not used"),
                });
                continue;
            }
        };
        let mut uncompensated = false;
        if config.inertia_compensation_kg_per_m > 0.0 {
            match accels
                .iter()
                .filter(|a| a.rail == c.rail)
                .find(|a| between(a.x_m, c.gauges_m))
            {
                Some(a) => {
                    let mass = config.inertia_compensation_kg_per_m * (c.gauges_m[1] - c.gauges_m[0]).abs();
                    load = load.compensated(a.series.clone(), mass);
                }
                None => uncompensated = true,
            }
        }
        let (load, despiked) = load.store(c.series.values.sink());
        let (passages, rejected) = signal::passages(
            &load,
            config.passage_on_n,
            config.passage_off_n,
            config.min_passage_s,
            config.max_flight_s,
        );
        if despiked > 0 {
            issues.push(Issue {
                source: src.clone(),
                message: format!(
                    "{despiked} samples stood out from their neighbours by more than {:.0} kN (spikes) and were replaced",
                    config.spike_threshold_n / 1e3
                ),
            });
        }
        if uncompensated {
            issues.push(Issue {
                source: src.clone(),
                message: "has no accelerometer between its gauges: its load is not compensated for the rail's inertia"
                    .into(),
            });
        }
        if rejected.cut > 0 {
            issues.push(Issue {
                source: src.clone(),
                message: format!(
                    "{} passages cut by the recording's start or end or by missing samples were not used",
                    rejected.cut
                ),
            });
        }
        let [a, b] = c.gauges_m;
        let window = c.window_m.unwrap_or_else(|| {
            let half = 0.5 * config.window_share * (b - a).abs();
            [c.centre() - half, c.centre() + half]
        });
        out.push(CribSignal {
            name: &c.name,
            rail: c.rail,
            centre: c.centre(),
            span: (b - a).abs(),
            window,
            passages,
            short: rejected.short,
        });
        loads.push(load);
    }
    (out, loads)
}

/// A working crib that saw nothing while the rail's others saw wheels is
/// reported.
fn report_silent(cribs: &[CribSignal], on: &[usize], issues: &mut Vec<Issue>) {
    let most = on.iter().map(|&i| cribs[i].passages.len()).max().unwrap_or(0);
    for &i in on {
        let n = cribs[i].passages.len();
        if most > 0 && n == 0 {
            issues.push(Issue {
                source: source(cribs[i].rail, cribs[i].name),
                message: format!("saw no wheel while another crib of its rail saw {most}: a dead channel?"),
            });
        }
    }
}

/// The rail's signed speed: the median of `dx / dt` between each passage
/// and the nearest passage at the neighbouring crib (in `order` along the
/// rail); with one crib, its gauge spacing over the passages' durations.
fn rail_speed(cribs: &[CribSignal], order: &[usize]) -> Option<f64> {
    let order: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&i| !cribs[i].passages.is_empty())
        .collect();
    let mut estimates = Vec::new();
    for pair in order.windows(2) {
        let (a, b) = (&cribs[pair[0]], &cribs[pair[1]]);
        let dx = b.centre - a.centre;
        for p in &a.passages {
            let nearest = b
                .passages
                .iter()
                .map(|q| q.time_s - p.time_s)
                .min_by(|x, y| x.abs().total_cmp(&y.abs()));
            if let Some(dt) = nearest.filter(|dt| *dt != 0.0) {
                estimates.push(dx / dt);
            }
        }
    }
    let v = signal::median(estimates);
    if v.is_finite() {
        return Some(v);
    }
    let c = &cribs[*order.first()?];
    let v = signal::median(c.passages.iter().map(|p| c.span / p.duration_s));
    v.is_finite().then_some(v)
}

/// Share of the gauge spacing by which a wheel's time between the gauges,
/// times the rail's speed, may differ from the spacing.
const SPAN_TOLERANCE: f64 = 0.5;

/// Drop the passages of the cribs `on` that do not last the time a wheel
/// at speed `v0` takes to cross the gauges; returns how many.
fn keep_plausible(cribs: &mut [CribSignal], on: &[usize], v0: f64) -> usize {
    let mut dropped = 0;
    for &i in on {
        let span = cribs[i].span;
        let before = cribs[i].passages.len();
        cribs[i]
            .passages
            .retain(|p| (p.duration_s * v0.abs() - span).abs() <= SPAN_TOLERANCE * span);
        dropped += before - cribs[i].passages.len();
    }
    dropped
}

/// Link the passages of the rail's cribs, taken in the direction of travel
/// `order`, into wheels.
fn link(cribs: &[CribSignal], order: &[usize], v0: f64, tolerance: f64) -> Vec<Track> {
    let mut tracks: Vec<Track> = Vec::new();
    for &c in order {
        let crib = &cribs[c];
        let mut predicted: Vec<(f64, usize)> = tracks
            .iter()
            .enumerate()
            .map(|(i, t)| (t.time_at(crib.centre), i))
            .collect();
        predicted.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut taken = vec![false; tracks.len()];
        let mut fresh = Vec::new();
        for p in &crib.passages {
            let at = predicted.partition_point(|q| q.0 < p.time_s);
            let best = [at.wrapping_sub(1), at]
                .into_iter()
                .filter_map(|k| predicted.get(k))
                .filter(|q| !taken[q.1] && ((q.0 - p.time_s) * v0).abs() < tolerance)
                .min_by(|a, b| (a.0 - p.time_s).abs().total_cmp(&(b.0 - p.time_s).abs()));
            match best {
                Some(&(_, i)) => {
                    taken[i] = true;
                    tracks[i].passages.push((c, *p));
                }
                None => fresh.push(Track {
                    passages: vec![(c, *p)],
                    outlier: None,
                    x_m: crib.centre,
                    t_m: p.time_s,
                    v: v0,
                }),
            }
        }
        for (i, t) in tracks.iter_mut().enumerate() {
            if taken[i] {
                fit(t, cribs, v0);
            }
        }
        tracks.extend(fresh);
    }
    tracks.sort_by(|a, b| a.t_m.total_cmp(&b.t_m));
    tracks
}

/// An arrival this far (s) off its wheel's line, and five times further
/// than the wheel's typical arrival, is left out of the motion: an impact
/// inside the passage moved its half-plateau crossings (2 ms for a
/// shelled tread on the CP site, where good arrivals sit within 0.05 ms).
const OUTLIER_S: f64 = 0.5e-3;

/// The track's motion: the least-squares line through its arrivals, less
/// one outlier if it has four or more. Each arrival in turn is left out
/// and measured against the line through the others; the one furthest off
/// goes if it passes [`OUTLIER_S`] and five times the others' median.
fn fit(track: &mut Track, cribs: &[CribSignal], v0: f64) {
    let mut worst: Option<(usize, f64)> = None;
    if track.passages.len() >= 4 {
        for k in 0..track.passages.len() {
            track.outlier = Some(k);
            line(track, cribs, v0);
            let off = |(c, p): &(usize, Passage)| (p.time_s - track.time_at(cribs[*c].centre)).abs();
            let own = off(&track.passages[k]);
            let typical = signal::median(
                track
                    .passages
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, a)| off(a)),
            );
            if own > OUTLIER_S && own > 5.0 * typical && worst.is_none_or(|w| own > w.1) {
                worst = Some((k, own));
            }
        }
    }
    track.outlier = worst.map(|w| w.0);
    line(track, cribs, v0);
}

/// The least-squares line `x = x_m + v (t - t_m)` through the track's
/// arrivals but its outlier (`v0` for a single one).
fn line(track: &mut Track, cribs: &[CribSignal], v0: f64) {
    let used: Vec<(f64, f64)> = track.arrivals(cribs).collect();
    let n = used.len() as f64;
    let t_m = used.iter().map(|a| a.0).sum::<f64>() / n;
    let x_m = used.iter().map(|a| a.1).sum::<f64>() / n;
    let (mut stt, mut stx) = (0.0, 0.0);
    for (t, x) in &used {
        stt += (t - t_m) * (t - t_m);
        stx += (t - t_m) * (x - x_m);
    }
    track.t_m = t_m;
    track.x_m = x_m;
    track.v = if stt > 0.0 && used.len() > 1 {
        stx / stt
    } else {
        v0
    };
}

/// The train's speed against time, `|v| = speed + acceleration (t - t_m)`:
/// one speed history for the whole (rigid) train, fitted by least squares
/// to every wheel's arrivals with an offset per wheel,
/// `x_k = s_i + v0 (t_k - T) + A (t_k - T)^2 / 2`. Within each wheel the
/// offset drops out (deviations from the wheel's means), leaving two
/// normal equations for `v0` and `A`: the curvature of each wheel's
/// arrivals and the growth of speed from wheel to wheel both inform `A`.
struct TrainMotion {
    speed: f64,
    acceleration: f64,
    t_m: f64,
}

impl TrainMotion {
    fn fit<'a>(tracks: impl Iterator<Item = &'a Track>, cribs: &[CribSignal]) -> TrainMotion {
        let wheels: Vec<Vec<(f64, f64)>> = tracks
            .map(|t| t.arrivals(cribs).collect::<Vec<_>>())
            .filter(|a| a.len() > 1)
            .collect();
        let count = wheels.iter().map(Vec::len).sum::<usize>();
        if count == 0 {
            return TrainMotion {
                speed: f64::NAN,
                acceleration: 0.0,
                t_m: 0.0,
            };
        }
        let t_m = wheels.iter().flatten().map(|p| p.0).sum::<f64>() / count as f64;
        let (mut stt, mut stq, mut sqq, mut stx, mut sqx) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for w in &wheels {
            let n = w.len() as f64;
            let tb = w.iter().map(|p| p.0).sum::<f64>() / n;
            let xb = w.iter().map(|p| p.1).sum::<f64>() / n;
            let qb = w.iter().map(|p| (p.0 - t_m).powi(2)).sum::<f64>() / n;
            for &(t, x) in w {
                let (dt, dq, dx) = (t - tb, (t - t_m).powi(2) - qb, x - xb);
                stt += dt * dt;
                stq += dt * dq;
                sqq += dq * dq;
                stx += dt * dx;
                sqx += dq * dx;
            }
        }
        let det = stt * sqq - stq * stq;
        let (v0, half_a) = if det > 1e-9 * stt * sqq {
            ((stx * sqq - sqx * stq) / det, (sqx * stt - stx * stq) / det)
        } else {
            (stx / stt, 0.0)
        };
        TrainMotion {
            speed: v0.abs(),
            acceleration: 2.0 * half_a * v0.signum(),
            t_m,
        }
    }

    /// Distance travelled between times `a` and `b` (m).
    fn distance(&self, a: f64, b: f64) -> f64 {
        let (ta, tb) = (a - self.t_m, b - self.t_m);
        self.speed * (b - a) + 0.5 * self.acceleration * (tb * tb - ta * ta)
    }
}

/// An axle: its wheels (rail index, track index) and its time at the
/// reference point.
struct Axle {
    wheels: Vec<(usize, usize)>,
    time_s: f64,
}

/// Pair the rails' wheels into axles by their times at `reference`.
fn pair_sides(rails: &[(Rail, Vec<Track>)], reference: f64, tolerance: f64) -> Vec<Axle> {
    let mut all: Vec<(f64, f64, usize, usize)> = rails
        .iter()
        .enumerate()
        .flat_map(|(r, (_, tracks))| {
            tracks
                .iter()
                .enumerate()
                .map(move |(w, t)| (t.time_at(reference), t.v.abs(), r, w))
        })
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut axles: Vec<Axle> = Vec::new();
    for (t, v, r, w) in all {
        if let Some(last) = axles.last_mut() {
            let free = last.wheels.iter().all(|&(lr, _)| lr != r);
            if free && (t - last.time_s) * v < tolerance {
                last.time_s = 0.5 * (last.time_s + t);
                last.wheels.push((r, w));
                continue;
            }
        }
        axles.push(Axle {
            wheels: vec![(r, w)],
            time_s: t,
        });
    }
    axles
}

/// An axle's place in the train.
struct Numbering {
    car: usize,
    truck: usize,
    axle: usize,
    position: f64,
}

/// Number the axles car, truck, axle from their spacings. Gaps of at
/// least `car_gap` lie between a car's two trucks; the axles between two
/// such gaps are a car's trailing truck and the next car's leading truck,
/// split at their largest gap (the coupling); the first run is the first
/// car's leading truck and the last run the last car's trailing truck.
fn number(axles: &[Axle], motion: &TrainMotion, car_gap: f64, issues: &mut Vec<Issue>) -> Vec<Numbering> {
    let Some(first) = axles.first() else {
        return Vec::new();
    };
    let position: Vec<f64> = axles
        .iter()
        .map(|a| {
            if motion.speed.is_finite() {
                motion.distance(first.time_s, a.time_s)
            } else {
                0.0
            }
        })
        .collect();
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    let mut start = 0;
    for i in 1..=position.len() {
        if i == position.len() || position[i] - position[i - 1] >= car_gap {
            runs.push(start..i);
            start = i;
        }
    }
    let mut trucks: Vec<std::ops::Range<usize>> = Vec::new();
    let last = runs.len() - 1;
    for (k, run) in runs.iter().enumerate() {
        let inner = k > 0 && k < last;
        if !inner {
            trucks.push(run.clone());
            continue;
        }
        if run.len() < 2 {
            issues.push(Issue {
                source: "train".into(),
                message: format!(
                    "axle {} stands alone between two car-length gaps: taken for a car's trailing truck",
                    run.start + 1
                ),
            });
            trucks.push(run.clone());
            continue;
        }
        let split = (run.start + 1..run.end)
            .max_by(|&a, &b| (position[a] - position[a - 1]).total_cmp(&(position[b] - position[b - 1])))
            .expect("a run of two or more axles has a gap");
        trucks.push(run.start..split);
        trucks.push(split..run.end);
    }
    let mut out = Vec::with_capacity(axles.len());
    for (t, truck) in trucks.iter().enumerate() {
        for (a, i) in truck.clone().enumerate() {
            out.push(Numbering {
                car: t / 2 + 1,
                truck: t % 2 + 1,
                axle: a + 1,
                position: position[i],
            });
        }
    }
    out
}

/// The wheel's readings at its cribs, its accelerations and coverage.
fn read_wheel<S: Samples>(
    track: &Track,
    (cribs, loads): (&[CribSignal], &[CribLoad<S>]),
    accels: &[AccelSignal<S>],
    rail: Rail,
    config: &Config,
) -> WheelReading {
    let mut readings = Vec::new();
    let mut samples = Vec::new();
    for (c, p) in &track.passages {
        let (crib, load) = (&cribs[*c], &loads[*c]);
        let (ta, tb) = (track.time_at(crib.window[0]), track.time_at(crib.window[1]));
        let window = load.indices(ta.min(tb), ta.max(tb));
        // the samples in both the window and the passage (none where the
        // fitted motion puts the window outside the passage linked to it)
        let first = window.start.max(p.first);
        samples.clear();
        load.values
            .chunks(first..window.end.min(p.end).max(first), &mut |run| {
                samples.extend_from_slice(run)
            });
        if samples.is_empty() || samples.iter().any(|v| !v.is_finite()) {
            continue;
        }
        readings.push(CribReading {
            crib: crib.name.to_string(),
            time_s: p.time_s,
            window_m: crib.window,
            average_n: samples.iter().sum::<f64>() / samples.len() as f64,
            maximum_n: samples.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        });
    }
    let average = signal::median(readings.iter().map(|r| r.average_n));
    let maximum = readings.iter().map(|r| r.maximum_n).fold(f64::NAN, f64::max);
    let peak_accel = accels
        .iter()
        .filter(|a| a.rail == rail)
        .filter_map(|a| {
            let t = track.time_at(a.x_m);
            let half = config.accel_half_window_m / track.v.abs();
            let mut peak = None;
            a.series
                .values
                .chunks(a.series.indices(t - half, t + half), &mut |run| {
                    let abs = run.iter().map(|v| v.abs()).filter(|v| v.is_finite());
                    peak = peak.into_iter().chain(abs).reduce(f64::max);
                });
            peak
        })
        .reduce(f64::max)
        .unwrap_or(f64::NAN);
    let windows: Vec<[f64; 2]> = readings.iter().map(|r| r.window_m).collect();
    WheelReading {
        car: 0,
        truck: 0,
        axle: 0,
        side: rail,
        speed_m_s: track.v.abs(),
        average_n: average,
        maximum_n: maximum,
        dynamic_n: maximum - average,
        dynamic_ratio: if average > 0.0 {
            maximum / average
        } else {
            f64::NAN
        },
        peak_accel_m_s2: peak_accel,
        cribs: readings.len(),
        coverage: coverage(&windows, std::f64::consts::PI * config.wheel_diameter_m),
        alarms: Vec::new(),
        time_s: f64::NAN,
        train_position_m: f64::NAN,
        readings,
    }
}

/// The share of a circumference `c` that the windows `[a, b]` (positions
/// along the rail) cover once wrapped onto the rolling wheel.
pub fn coverage(windows: &[[f64; 2]], c: f64) -> f64 {
    let mut arcs: Vec<(f64, f64)> = Vec::new();
    for &[a, b] in windows {
        if b - a >= c {
            return 1.0;
        }
        let start = a.rem_euclid(c);
        let end = start + (b - a);
        if end > c {
            arcs.push((start, c));
            arcs.push((0.0, end - c));
        } else {
            arcs.push((start, end));
        }
    }
    arcs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut covered = 0.0;
    let mut reach = f64::NEG_INFINITY;
    for (s, e) in arcs {
        let s = s.max(reach);
        if e > s {
            covered += e - s;
        }
        reach = reach.max(e);
    }
    (covered / c).min(1.0)
}

/// The levels of the rules the wheel's readings reach.
fn alarms(w: &WheelReading, config: &Config) -> Vec<String> {
    config
        .rules
        .iter()
        .filter(|r| {
            let value = match r.measure {
                Measure::Maximum => w.maximum_n,
                Measure::Dynamic => w.dynamic_n,
                Measure::Ratio => w.dynamic_ratio,
                Measure::Average => w.average_n,
                Measure::Acceleration => w.peak_accel_m_s2,
            };
            value >= r.threshold
        })
        .map(|r| r.level.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_wraps_round_the_wheel() {
        assert!((coverage(&[[0.0, 1.0]], 4.0) - 0.25).abs() < 1e-12);
        // the second window lands on the first after one turn
        assert!((coverage(&[[0.0, 1.0], [4.5, 5.5]], 4.0) - 1.5 / 4.0).abs() < 1e-12);
        // across the wrap
        assert!((coverage(&[[3.5, 4.5]], 4.0) - 0.25).abs() < 1e-12);
        assert_eq!(coverage(&[[0.0, 5.0]], 4.0), 1.0);
        assert_eq!(coverage(&[], 4.0), 0.0);
    }

    #[test]
    fn distance_integrates_the_speed() {
        let m = TrainMotion {
            speed: 20.0,
            acceleration: 1.0,
            t_m: 1.0,
        };
        // v = 20 + (t - 1): from 0 to 2, mean speed 20
        assert!((m.distance(0.0, 2.0) - 40.0).abs() < 1e-12);
        assert!((m.distance(1.0, 3.0) - 42.0).abs() < 1e-12);
    }
}
