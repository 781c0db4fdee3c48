//! The detector's input contract: what a wayside unit has, and nothing of
//! the simulator.
//!
//! Per rail, a set of **crib channels** (a load circuit's output: the
//! shear-strain differential `gamma(x2) - gamma(x1)` between two web gauges,
//! as strain or as volts with the chain's volts per strain) with the
//! circuit's calibration constant (N per unit strain differential, the
//! static fixture calibration) and its geometry: the gauge positions along
//! the rail and, if known, the valid detecting window (where the reading of
//! a wheel between the gauges is flat). Optional **rail accelerometers**
//! (m/s^2, or volts with the sensitivity) at a position along the rail.
//! Every channel is a uniformly sampled [`Series`]: a start time, a rate and
//! the samples, a missing sample being `NaN`.
//!
//! [`SeriesBuilder`] assembles a series from time-stamped pieces (single
//! samples or blocks) and reports, instead of silently using, the missing
//! (a gap: `NaN`s in its place), duplicated and non-monotonic (dropped)
//! samples.

use crate::samples::{SampleSink, Samples};
use serde::Serialize;

/// Which rail a channel is on, looking in the direction of travel of
/// increasing position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Rail {
    Left,
    Right,
}

impl Rail {
    pub const BOTH: [Rail; 2] = [Rail::Left, Rail::Right];

    pub fn name(self) -> &'static str {
        match self {
            Rail::Left => "left",
            Rail::Right => "right",
        }
    }

    pub fn parse(s: &str) -> Option<Rail> {
        match s {
            "left" => Some(Rail::Left),
            "right" => Some(Rail::Right),
            _ => None,
        }
    }
}

/// Uniform samples: sample `k` is at `start_s + k / rate_hz`; `NaN` marks a
/// missing sample. They are held in memory, or elsewhere
/// ([`crate::samples`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Series<S = Vec<f64>> {
    pub start_s: f64,
    pub rate_hz: f64,
    pub values: S,
}

impl<S: Samples> Series<S> {
    pub fn time(&self, k: usize) -> f64 {
        self.start_s + k as f64 / self.rate_hz
    }

    /// The sample indices whose times lie in `[t0, t1]`, clipped to the series.
    pub fn indices(&self, t0: f64, t1: f64) -> std::ops::Range<usize> {
        let n = self.values.len();
        let a = ((t0 - self.start_s) * self.rate_hz).ceil().clamp(0.0, n as f64) as usize;
        let b = (((t1 - self.start_s) * self.rate_hz).floor() + 1.0).clamp(0.0, n as f64) as usize;
        a..b.max(a)
    }

    pub fn end_s(&self) -> f64 {
        self.time(self.values.len())
    }
}

/// How a channel's numbers relate to its physical signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// The samples are the physical signal (strain, m/s^2).
    Physical,
    /// The samples are this many output units (volts) per unit of the
    /// physical signal: the chain's transducer and gain.
    Output { per_unit: f64 },
}

impl Scale {
    /// The scale of a channel giving `per_unit` of its output per unit of
    /// its physical signal (one: the signal itself).
    pub fn of(per_unit: f64) -> Scale {
        if per_unit == 1.0 {
            Scale::Physical
        } else {
            Scale::Output { per_unit }
        }
    }

    pub fn per_unit(self) -> f64 {
        match self {
            Scale::Physical => 1.0,
            Scale::Output { per_unit } => per_unit,
        }
    }
}

/// A load circuit in a crib.
#[derive(Clone, Debug, PartialEq)]
pub struct Crib<S = Vec<f64>> {
    pub name: String,
    pub rail: Rail,
    /// The two gauges' positions along the rail (m).
    pub gauges_m: [f64; 2],
    /// The valid detecting window (m); `None` takes the configured share of
    /// the gauge spacing about its centre.
    pub window_m: Option<[f64; 2]>,
    /// Static calibration: wheel load per unit strain differential (N).
    pub constant_n_per_strain: f64,
    pub scale: Scale,
    pub series: Series<S>,
}

impl<S> Crib<S> {
    pub fn centre(&self) -> f64 {
        0.5 * (self.gauges_m[0] + self.gauges_m[1])
    }
}

/// A rail accelerometer.
#[derive(Clone, Debug, PartialEq)]
pub struct Accelerometer<S = Vec<f64>> {
    pub name: String,
    pub rail: Rail,
    pub x_m: f64,
    pub scale: Scale,
    pub series: Series<S>,
}

/// Something wrong with the input, reported beside the readings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Issue {
    /// `rail/channel`, or the file or topic it concerns.
    pub source: String,
    pub message: String,
}

impl std::fmt::Display for Issue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.source, self.message)
    }
}

/// Everything the detector reads of one train pass.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording<S = Vec<f64>> {
    pub cribs: Vec<Crib<S>>,
    pub accelerometers: Vec<Accelerometer<S>>,
    /// What the reader found wrong with the samples.
    pub issues: Vec<Issue>,
}

impl<S> Default for Recording<S> {
    fn default() -> Self {
        Self {
            cribs: Vec::new(),
            accelerometers: Vec::new(),
            issues: Vec::new(),
        }
    }
}

/// A contract the input breaks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{channel}: {rule}")]
pub struct InvalidInput {
    pub channel: String,
    pub rule: String,
}

impl<S> Recording<S> {
    /// Check what the algorithm relies on: names unique per rail, finite
    /// geometry, distinct gauges, windows inside their cribs, positive
    /// constants, scales and rates.
    pub fn validate(&self) -> Result<(), InvalidInput> {
        let bad = |rail: Rail, name: &str, rule: String| InvalidInput {
            channel: format!("{}/{}", rail.name(), name),
            rule,
        };
        let mut seen = std::collections::BTreeSet::new();
        let names = self
            .cribs
            .iter()
            .map(|c| (c.rail, &c.name, &c.series, c.scale))
            .chain(
                self.accelerometers
                    .iter()
                    .map(|a| (a.rail, &a.name, &a.series, a.scale)),
            );
        for (rail, name, series, scale) in names {
            if !seen.insert((rail, name.clone())) {
                return Err(bad(rail, name, "is named twice on its rail".into()));
            }
            if !(series.rate_hz.is_finite() && series.rate_hz > 0.0 && series.start_s.is_finite()) {
                return Err(bad(
                    rail,
                    name,
                    format!(
                        "needs a finite start time and a positive sample rate (got {} s, {} Hz)",
                        series.start_s, series.rate_hz
                    ),
                ));
            }
            if !(scale.per_unit().is_finite() && scale.per_unit() != 0.0) {
                return Err(bad(rail, name, "needs a finite, non-zero scale".into()));
            }
        }
        for c in &self.cribs {
            let [a, b] = c.gauges_m;
            if !(a.is_finite() && b.is_finite() && a != b) {
                return Err(bad(
                    c.rail,
                    &c.name,
                    format!("needs two distinct gauge positions (got {a}, {b})"),
                ));
            }
            if !(c.constant_n_per_strain.is_finite() && c.constant_n_per_strain > 0.0) {
                return Err(bad(
                    c.rail,
                    &c.name,
                    format!(
                        "needs a positive calibration constant (got {})",
                        c.constant_n_per_strain
                    ),
                ));
            }
            if let Some([f, t]) = c.window_m {
                let (lo, hi) = (a.min(b), a.max(b));
                if !(f < t && f >= lo - 1e-9 && t <= hi + 1e-9) {
                    return Err(bad(
                        c.rail,
                        &c.name,
                        format!("its window [{f}, {t}] m must lie between its gauges [{lo}, {hi}] m"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The longest gap a series may have (s): a piece stamped later than
/// this after the last sample is taken for a corrupt time stamp.
pub const MAX_GAP_S: f64 = 600.0;

/// Assembles a [`Series`] from time-stamped pieces at a known rate, in
/// memory or in another [`SampleSink`].
#[derive(Clone, Debug)]
pub struct SeriesBuilder<W = Vec<f64>> {
    source: String,
    rate_hz: f64,
    start_s: Option<f64>,
    values: W,
    gaps: usize,
    missing: usize,
    dropped: usize,
    backwards: usize,
    unplaced: usize,
    first_gap_s: Option<f64>,
    first_dropped_s: Option<f64>,
}

impl SeriesBuilder {
    pub fn new(source: impl Into<String>, rate_hz: f64) -> Self {
        Self::into_sink(source, rate_hz, Vec::new())
    }
}

impl<W: SampleSink> SeriesBuilder<W> {
    /// A builder whose samples go to `sink`.
    pub fn into_sink(source: impl Into<String>, rate_hz: f64, sink: W) -> Self {
        Self {
            source: source.into(),
            rate_hz,
            start_s: None,
            values: sink,
            gaps: 0,
            missing: 0,
            dropped: 0,
            backwards: 0,
            unplaced: 0,
            first_gap_s: None,
            first_dropped_s: None,
        }
    }

    /// Samples from `t_s` on at the builder's rate: a gap before them is
    /// filled with `NaN`, samples at instants already held are dropped, and
    /// a piece at no believable time (not finite, or more than
    /// [`MAX_GAP_S`] after the last) is dropped whole.
    pub fn push(&mut self, t_s: f64, samples: &[f64]) {
        let start = *self.start_s.get_or_insert(t_s);
        let first = ((t_s - start) * self.rate_hz).round();
        let next = self.values.len() as f64;
        if !first.is_finite() || first - next > MAX_GAP_S * self.rate_hz {
            self.unplaced += samples.len();
            return;
        }
        if first < next {
            let held = ((next - first) as usize).min(samples.len());
            self.backwards += usize::from(held == samples.len());
            self.dropped += held;
            self.first_dropped_s.get_or_insert(t_s);
            self.values.extend_from_slice(&samples[held..]);
            return;
        }
        if first > next {
            let missing = (first - next) as usize;
            self.gaps += 1;
            self.missing += missing;
            self.first_gap_s.get_or_insert(start + next / self.rate_hz);
            self.values.extend_missing(missing);
        }
        self.values.extend_from_slice(samples);
    }

    /// The series, and what was wrong with its pieces.
    pub fn finish(self) -> (Series<W::Storage>, Vec<Issue>) {
        let mut issues = Vec::new();
        if self.gaps > 0 {
            issues.push(Issue {
                source: self.source.clone(),
                message: format!(
                    "{} missing samples in {} gaps (the first at {:.4} s), not used",
                    self.missing,
                    self.gaps,
                    self.first_gap_s.unwrap_or_default()
                ),
            });
        }
        if self.dropped > 0 {
            issues.push(Issue {
                source: self.source.clone(),
                message: format!(
                    "{} samples repeat instants already held (the first at {:.4} s; {} pieces go back in time), dropped",
                    self.dropped,
                    self.first_dropped_s.unwrap_or_default(),
                    self.backwards
                ),
            });
        }
        if self.unplaced > 0 {
            issues.push(Issue {
                source: self.source.clone(),
                message: format!(
                    "{} samples carry a time stamp that is not finite or lies more than {MAX_GAP_S} s past the series: dropped",
                    self.unplaced
                ),
            });
        }
        let series = Series {
            start_s: self.start_s.unwrap_or(0.0),
            rate_hz: self.rate_hz,
            values: self.values.finish(),
        };
        (series, issues)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_is_filled_with_nan_and_reported() {
        let mut b = SeriesBuilder::new("left/A1", 10.0);
        b.push(0.0, &[1.0, 2.0]);
        b.push(0.4, &[5.0]);
        let (s, issues) = b.finish();
        assert_eq!(s.values.len(), 5);
        assert!(s.values[2].is_nan() && s.values[3].is_nan());
        assert_eq!(s.values[4], 5.0);
        assert_eq!(issues.len(), 1);
        assert!(
            issues[0].message.starts_with("2 missing samples in 1 gaps"),
            "{}",
            issues[0]
        );
    }

    #[test]
    fn repeated_and_backward_samples_are_dropped_and_reported() {
        let mut b = SeriesBuilder::new("left/A1", 10.0);
        b.push(0.0, &[1.0, 2.0, 3.0]);
        b.push(0.2, &[9.0, 4.0]);
        b.push(0.0, &[7.0]);
        let (s, issues) = b.finish();
        assert_eq!(s.values, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(issues.len(), 1);
        assert!(issues[0].message.starts_with("2 samples repeat"), "{}", issues[0]);
        assert!(issues[0].message.contains("1 pieces go back"), "{}", issues[0]);
    }

    #[test]
    fn a_wild_time_stamp_drops_its_piece() {
        let mut b = SeriesBuilder::new("left/A1", 10.0);
        b.push(0.0, &[1.0]);
        b.push(1e300, &[2.0, 3.0]);
        b.push(f64::INFINITY, &[4.0]);
        b.push(0.1, &[5.0]);
        let (s, issues) = b.finish();
        assert_eq!(s.values, vec![1.0, 5.0]);
        assert_eq!(issues.len(), 1);
        assert!(
            issues[0].message.starts_with("3 samples carry a time stamp"),
            "{}",
            issues[0]
        );
    }

    /// The same pieces give the same series and issues in memory and
    /// paged out to a scratch file.
    #[test]
    fn a_paged_series_is_built_as_one_in_memory() {
        let scratch = crate::samples::Scratch::create().unwrap();
        let mut memory = SeriesBuilder::new("left/A1", 10.0);
        let mut paged = SeriesBuilder::into_sink("left/A1", 10.0, crate::samples::PagedWriter::new(scratch));
        let block: Vec<f64> = (0..5000).map(f64::from).collect();
        for (t, n) in [(0.0, 5000), (400.0, 5000), (1000.0, 3000), (1100.0, 10), (1e9, 4)] {
            memory.push(t, &block[..n]);
            paged.push(t, &block[..n]);
        }
        let ((m, mi), (p, pi)) = (memory.finish(), paged.finish());
        assert_eq!(mi, pi);
        assert_eq!(mi.len(), 3, "{mi:?}");
        assert_eq!(m.values.len(), p.values.len());
        assert!((0..m.values.len()).all(|k| m.values[k].to_bits() == p.values.get(k).to_bits()));
    }

    #[test]
    fn indices_cover_the_closed_interval() {
        let s = Series {
            start_s: 1.0,
            rate_hz: 10.0,
            values: vec![0.0; 10],
        };
        assert_eq!(s.indices(1.15, 1.41), 2..5);
        assert_eq!(s.indices(0.0, 0.5), 0..0);
        assert_eq!(s.indices(1.85, 9.0), 9..10);
    }
}
