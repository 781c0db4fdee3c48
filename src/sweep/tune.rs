//! Alarm thresholds tuned on a sweep's results.
//!
//! Each alarm rule is a measure of the detector's reading (maximum,
//! dynamic, ratio or average) against a threshold. Its truth label is the
//! same rule applied to the truth, as [`crate::evaluate`] labels it: the
//! true peak over the instrumented stretch for `maximum`, that less the
//! static load for `dynamic`, over it for `ratio`, the static load for
//! `average` (`acceleration` has no truth and is not tuned). Over the
//! sweep's wheels, with `P` labelled and `N` not:
//!
//! - at a threshold `t` the detection rate is the share of the `P` whose
//!   reading is at least `t`, the false-alarm rate that of the `N`; a wheel
//!   the detector did not see never alarms, and a detection of no
//!   simulated wheel is unlabelled;
//! - the ROC is both rates as `t` falls through every reading, and its
//!   area the trapezoidal integral;
//! - the confusion matrix is taken at the configured threshold;
//! - the recommended threshold is the highest that misses fewer than the
//!   target share of the `P` (default 5%): with the `P` readings sorted
//!   `r_1 <= r_2 <= ...`, `t = r_j` misses the `j - 1` below it, so
//!   `j - 1` is the largest whole number under `target * P`.

use super::table::parse_csv;
use detector::{Measure, Rule};
use serde::Serialize;

/// The results as read from a table: column names and text fields.
pub struct Results {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Results {
    /// Parse a results CSV; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, String> {
        let (header, rows) = parse_csv(text).map_err(|e| format!("{file}: {e}"))?;
        let results = Self { header, rows };
        for c in REQUIRED {
            if results.column(c).is_none() {
                return Err(format!(
                    "{file}: has no column `{c}`: not a wildtwin sweep's results"
                ));
            }
        }
        Ok(results)
    }

    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The number in column `name` of row `i` (`None` if empty).
    pub fn number(&self, i: usize, name: &str) -> Option<f64> {
        let c = self.column(name)?;
        self.rows[i][c].parse().ok().filter(|x: &f64| x.is_finite())
    }

    pub fn text(&self, i: usize, name: &str) -> &str {
        self.column(name).map_or("", |c| self.rows[i][c].as_str())
    }

    /// The dimension columns: those between `run` and `speed_km_h`.
    pub fn dimensions(&self) -> Vec<String> {
        let (a, b) = (
            self.column("run").unwrap_or(0),
            self.column("speed_km_h").unwrap_or(0),
        );
        self.header
            .get(a + 1..b)
            .map(<[String]>::to_vec)
            .unwrap_or_default()
    }
}

const REQUIRED: [&str; 10] = [
    "run_id",
    "run",
    "speed_km_h",
    "tread",
    "static_load_n",
    "true_peak_n",
    "maximum_n",
    "dynamic_n",
    "ratio",
    "average_n",
];

/// A point of an ROC curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RocPoint {
    pub threshold: f64,
    pub detection_rate: f64,
    pub false_alarm_rate: f64,
}

/// Wheels by truth label and alarm.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Confusion {
    pub true_alarms: usize,
    pub missed: usize,
    pub false_alarms: usize,
    pub quiet: usize,
}

/// A rule tuned.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RuleTuning {
    pub name: String,
    pub measure: String,
    /// The unit of the thresholds: N, or 1 for the ratio.
    pub unit: String,
    /// The configured threshold; the truth label uses it too.
    pub threshold_n: f64,
    pub recommended_threshold_n: Option<f64>,
    /// At the configured threshold.
    pub detection_rate: Option<f64>,
    pub false_alarm_rate: Option<f64>,
    pub recommended_detection_rate: Option<f64>,
    pub recommended_false_alarm_rate: Option<f64>,
    pub labelled: usize,
    pub unlabelled: usize,
    pub confusion: Confusion,
    pub roc_area: Option<f64>,
    pub roc: Vec<RocPoint>,
}

/// The tuning of every rule.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tuning {
    pub wheels: usize,
    pub target_miss_rate: f64,
    pub rules: Vec<RuleTuning>,
    /// Rules that have no truth label (acceleration).
    pub not_tuned: Vec<String>,
}

/// The reading and the truth label of every wheel for `rule`.
fn samples(results: &Results, rule: &Rule) -> Vec<(Option<f64>, bool)> {
    let column = match rule.measure {
        Measure::Maximum => "maximum_n",
        Measure::Dynamic => "dynamic_n",
        Measure::Ratio => "ratio",
        Measure::Average => "average_n",
        Measure::Acceleration => "acceleration_m_s2",
    };
    (0..results.rows.len())
        .map(|i| {
            let (peak, load) = (
                results.number(i, "true_peak_n"),
                results.number(i, "static_load_n"),
            );
            let truth = match (peak, load) {
                (Some(p), Some(s)) => crate::evaluate::truth_value(rule.measure, p, s),
                _ => None,
            };
            (
                results.number(i, column),
                truth.is_some_and(|v| v >= rule.threshold),
            )
        })
        .collect()
}

/// Detection and false-alarm rates at threshold `t`.
fn rates(samples: &[(Option<f64>, bool)], t: f64) -> (Confusion, Option<f64>, Option<f64>) {
    let mut c = Confusion::default();
    for &(reading, label) in samples {
        let alarm = reading.is_some_and(|r| r >= t);
        match (label, alarm) {
            (true, true) => c.true_alarms += 1,
            (true, false) => c.missed += 1,
            (false, true) => c.false_alarms += 1,
            (false, false) => c.quiet += 1,
        }
    }
    let share = |a: usize, b: usize| (a + b > 0).then(|| a as f64 / (a + b) as f64);
    let detection = share(c.true_alarms, c.missed);
    let false_alarm = share(c.false_alarms, c.quiet);
    (c, detection, false_alarm)
}

/// Tune `rules` over `results` for a miss rate under `target`.
pub fn tune(results: &Results, rules: &[Rule], target: f64) -> Tuning {
    let mut tuned = Vec::new();
    let mut not_tuned = Vec::new();
    for rule in rules {
        if rule.measure == Measure::Acceleration {
            not_tuned.push(rule.level.clone());
            continue;
        }
        let s = samples(results, rule);
        let (confusion, detection_rate, false_alarm_rate) = rates(&s, rule.threshold);
        let mut positives: Vec<f64> = s.iter().filter(|(_, l)| *l).filter_map(|(r, _)| *r).collect();
        positives.sort_by(f64::total_cmp);
        let labelled = s.iter().filter(|(_, l)| *l).count();
        let allowed_misses = ((target * labelled as f64).ceil() as usize).saturating_sub(1);
        // the wheels not seen are misses at any threshold
        let unseen = labelled - positives.len();
        let recommended = allowed_misses
            .checked_sub(unseen)
            .and_then(|j| positives.get(j).copied());
        let (_, rec_detection, rec_false) =
            recommended.map_or((Confusion::default(), None, None), |t| rates(&s, t));
        let roc = roc(&s);
        tuned.push(RuleTuning {
            name: rule.level.clone(),
            measure: format!("{:?}", rule.measure).to_lowercase(),
            unit: if rule.measure == Measure::Ratio { "1" } else { "N" }.into(),
            threshold_n: rule.threshold,
            recommended_threshold_n: recommended,
            detection_rate,
            false_alarm_rate,
            recommended_detection_rate: rec_detection,
            recommended_false_alarm_rate: rec_false,
            labelled,
            unlabelled: s.len() - labelled,
            confusion,
            roc_area: area(&roc, labelled, s.len() - labelled),
            roc,
        });
    }
    Tuning {
        wheels: results.rows.len(),
        target_miss_rate: target,
        rules: tuned,
        not_tuned,
    }
}

/// The ROC: both rates at every distinct reading, from the highest down,
/// after the point (0, 0) of no alarm.
fn roc(samples: &[(Option<f64>, bool)]) -> Vec<RocPoint> {
    let p = samples.iter().filter(|(_, l)| *l).count();
    let n = samples.len() - p;
    let mut read: Vec<(f64, bool)> = samples.iter().filter_map(|(r, l)| r.map(|r| (r, *l))).collect();
    read.sort_by(|a, b| b.0.total_cmp(&a.0));
    let rate = |k: usize, of: usize| if of == 0 { 0.0 } else { k as f64 / of as f64 };
    let mut out = vec![RocPoint {
        threshold: f64::INFINITY,
        detection_rate: 0.0,
        false_alarm_rate: 0.0,
    }];
    let (mut tp, mut fp) = (0, 0);
    let mut k = 0;
    while k < read.len() {
        let t = read[k].0;
        while k < read.len() && read[k].0 == t {
            if read[k].1 {
                tp += 1;
            } else {
                fp += 1;
            }
            k += 1;
        }
        out.push(RocPoint {
            threshold: t,
            detection_rate: rate(tp, p),
            false_alarm_rate: rate(fp, n),
        });
    }
    out
}

/// The area under the ROC (trapezoids), completed to (1, 1) by the wheels
/// never read; `None` if either class is empty.
fn area(roc: &[RocPoint], labelled: usize, unlabelled: usize) -> Option<f64> {
    if labelled == 0 || unlabelled == 0 {
        return None;
    }
    let mut points: Vec<(f64, f64)> = roc
        .iter()
        .map(|p| (p.false_alarm_rate, p.detection_rate))
        .collect();
    points.push((1.0, 1.0));
    Some(
        points
            .windows(2)
            .map(|w| (w[1].0 - w[0].0) * (w[0].1 + w[1].1) / 2.0)
            .sum(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule(threshold: f64) -> Rule {
        Rule {
            level: "test".into(),
            measure: Measure::Maximum,
            threshold,
        }
    }

    fn results(rows: &[(f64, Option<f64>)]) -> Results {
        let header = REQUIRED.iter().map(|s| s.to_string()).collect();
        let rows = rows
            .iter()
            .enumerate()
            .map(|(i, (peak, reading))| {
                let r = reading.map_or(String::new(), |r| r.to_string());
                vec![
                    "x".into(),
                    i.to_string(),
                    "80".into(),
                    "perfect".into(),
                    "100".into(),
                    peak.to_string(),
                    r,
                    String::new(),
                    String::new(),
                    String::new(),
                ]
            })
            .collect();
        Results { header, rows }
    }

    #[test]
    fn the_recommended_threshold_misses_under_the_target() {
        // 20 labelled wheels (true peak 500) read 301..=320, 5 unlabelled read 290
        let mut rows: Vec<(f64, Option<f64>)> = (1..=20).map(|k| (500.0, Some(300.0 + k as f64))).collect();
        rows.extend((0..5).map(|_| (100.0, Some(290.0))));
        let t = tune(&results(&rows), &[rule(400.0)], 0.05);
        let r = &t.rules[0];
        assert_eq!(r.labelled, 20);
        // 5% of 20 is 1: no miss allowed, so the lowest labelled reading
        assert_eq!(r.recommended_threshold_n, Some(301.0));
        assert_eq!(r.recommended_detection_rate, Some(1.0));
        assert_eq!(r.recommended_false_alarm_rate, Some(0.0));
        // at the configured 400 every labelled wheel is missed
        assert_eq!(r.confusion.missed, 20);
        assert_eq!(r.detection_rate, Some(0.0));
        // 10%: one miss allowed
        let t = tune(&results(&rows), &[rule(400.0)], 0.10);
        assert_eq!(t.rules[0].recommended_threshold_n, Some(302.0));
        assert_eq!(t.rules[0].roc_area, Some(1.0));
    }

    #[test]
    fn an_unseen_wheel_counts_as_a_miss() {
        let mut rows: Vec<(f64, Option<f64>)> = (1..=9).map(|k| (500.0, Some(300.0 + k as f64))).collect();
        rows.push((500.0, None));
        // 20% of 10: one miss allowed, and the unseen wheel takes it
        let t = tune(&results(&rows), &[rule(400.0)], 0.2);
        assert_eq!(t.rules[0].recommended_threshold_n, Some(301.0));
        assert_eq!(t.rules[0].recommended_detection_rate, Some(0.9));
        // 5%: none allowed, and none can meet it
        let t = tune(&results(&rows), &[rule(400.0)], 0.05);
        assert_eq!(t.rules[0].recommended_threshold_n, None);
    }
}
