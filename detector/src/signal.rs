//! A crib's load signal and the wheel passages in it.
//!
//! The load circuit reads the shear-strain differential between its two
//! gauges, which a wheel between them makes `P / (kappa G A)` whatever its
//! position (Dong 1994, eq 2.22: the Timoshenko beam's shear force jumps by
//! the load at the load point), and which is near zero for a wheel outside
//! them. So the load is
//!
//! `F(t) = C (s(t) / S - z)`
//!
//! with `C` the static calibration constant (N per unit strain
//! differential), `S` the chain's volts per unit strain and `z` the
//! channel's zero. The zero is the median of the signal (auto-zero: wheels
//! cover the crib a small share of the time, so the median is the unloaded
//! reading, temperature drift and amplifier offset included). A Hampel
//! filter over five samples replaces isolated spikes by the local median.
//!
//! A passage is a run of samples between the load rising above the
//! hysteresis's upper level and falling below its lower level, through any
//! drop below the lower level short enough to be the wheel's flight off the
//! rail (a flat lifts an empty wheel for about a millisecond, and its
//! impact comes as it lands) between two runs each as long as a passage's
//! least: the wheel is still between the gauges. The rail's ringing after
//! an impact crosses the levels in runs far shorter, which stay apart. Its
//! time is
//! the midpoint of the two instants the load crosses half its plateau (the
//! median load of the passage): the wheel is then at each gauge, so the
//! midpoint is the wheel over the crib's centre, whatever an impact does
//! to the plateau in between.

use crate::input::Series;

/// A conditioned load signal (N; `NaN` where a sample is missing).
#[derive(Clone, Debug)]
pub struct Load {
    pub series: Series,
    /// Samples the spike filter replaced.
    pub despiked: usize,
}

/// Why a channel gives no load signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dead {
    NoSamples,
    Constant,
}

/// The median of the finite values (`NaN` if none).
pub fn median(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let m = *m;
    if v.len() % 2 == 1 {
        m
    } else {
        let below = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (below + m)
    }
}

/// The channel's samples in physical units less their median, times
/// `gain`: `gain (x / per_unit - median)`.
pub fn zeroed(series: &Series, per_unit: f64, gain: f64) -> Result<Series, Dead> {
    let zero = median(series.values.iter().map(|v| v / per_unit));
    if zero.is_nan() {
        return Err(Dead::NoSamples);
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let values = series
        .values
        .iter()
        .map(|v| {
            let y = gain * (v / per_unit - zero);
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
            y
        })
        .collect();
    if hi <= lo {
        return Err(Dead::Constant);
    }
    Ok(Series {
        start_s: series.start_s,
        rate_hz: series.rate_hz,
        values,
    })
}

/// How many median absolute deviations of its five-sample neighbourhood a
/// spike stands out by, at least (Hampel's rule with a wide margin, so that
/// the rail's ringing, which moves the whole neighbourhood, is kept).
const SPIKE_DEVIATIONS: f64 = 6.0;

/// Replace each sample further than `threshold`, and than
/// [`SPIKE_DEVIATIONS`] median absolute deviations, from the median of the
/// five samples about it by that median (a Hampel filter); returns how
/// many were replaced.
pub fn despike(values: &mut [f64], threshold: f64) -> usize {
    if values.len() < 5 {
        return 0;
    }
    let original = values.to_vec();
    let mut replaced = 0;
    for i in 2..values.len() - 2 {
        // the median of five lies within `threshold` of a sample that is
        // within it of both neighbours (three of the five are then above
        // `x - threshold` and three below `x + threshold`)
        let x = original[i];
        if (x - original[i - 1]).abs() <= threshold && (x - original[i + 1]).abs() <= threshold {
            continue;
        }
        let mut w = [
            original[i - 2],
            original[i - 1],
            original[i],
            original[i + 1],
            original[i + 2],
        ];
        if w.iter().any(|x| !x.is_finite()) {
            continue;
        }
        w.sort_unstable_by(f64::total_cmp);
        let m = w[2];
        let mut dev = w.map(|x| (x - m).abs());
        dev.sort_unstable_by(f64::total_cmp);
        let off = (original[i] - m).abs();
        if off > threshold && off > SPIKE_DEVIATIONS * dev[2] {
            values[i] = w[2];
            replaced += 1;
        }
    }
    replaced
}

/// A crib's load signal: zeroed, calibrated and despiked.
pub fn load(series: &Series, per_unit: f64, constant: f64, spike_threshold: f64) -> Result<Load, Dead> {
    let mut series = zeroed(series, per_unit, constant)?;
    let despiked = despike(&mut series.values, spike_threshold);
    Ok(Load { series, despiked })
}

/// A wheel's passage over a crib: its samples `[first, end)` and the time
/// the wheel was over the crib's centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Passage {
    pub first: usize,
    pub end: usize,
    pub time_s: f64,
    /// Time between the half-plateau crossings (s): the gauge spacing over
    /// the speed.
    pub duration_s: f64,
}

/// What the passage search found besides the passages.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rejected {
    /// Runs above the upper level shorter than the minimum.
    pub short: usize,
    /// Passages cut by the recording's start or end or by missing samples.
    pub cut: usize,
}

/// The load compensated for the inertia of the rail between the gauges,
/// `F + m a` at each sample: `m` the rail's mass between them (kg), `a` the
/// acceleration measured in the crib (m/s^2, down positive once negated:
/// the accelerometer reads up positive), interpolated to the load's
/// instants. The circuit reads the shear-force jump across the rail
/// between its gauges, which is the contact force less the force that
/// accelerates that rail: `Q_2 - Q_1 = P - m u''` (`u` down), so a sharp
/// impact, which accelerates the rail at thousands of m/s^2, reads low.
pub fn compensate_inertia(load: &mut Series, accel: &Series, mass: f64) {
    for k in 0..load.values.len() {
        load.values[k] -= mass * sample_at(accel, load.time(k));
    }
}

/// `series` at time `t` by linear interpolation (`NaN` outside it).
fn sample_at(series: &Series, t: f64) -> f64 {
    let f = (t - series.start_s) * series.rate_hz;
    let i = f.floor();
    if !(i >= 0.0 && (i as usize) < series.values.len()) {
        return f64::NAN;
    }
    let i = i as usize;
    let Some(&next) = series.values.get(i + 1) else {
        return if f == i as f64 { series.values[i] } else { f64::NAN };
    };
    let w = f - i as f64;
    series.values[i] * (1.0 - w) + next * w
}

/// The passages in `load` by hysteresis between `on` and `off`, each at
/// least `min_s` long, each running on through drops below `off` that end
/// above `on` within `max_flight_s` between two runs at least `min_s` long.
pub fn passages(load: &Series, on: f64, off: f64, min_s: f64, max_flight_s: f64) -> (Vec<Passage>, Rejected) {
    let v = &load.values;
    let flight = (max_flight_s * load.rate_hz).floor() as usize;
    let least = (min_s * load.rate_hz).ceil() as usize;
    let mut out = Vec::new();
    let mut rejected = Rejected::default();
    let mut k = 0;
    while k < v.len() {
        if v[k].is_nan() || v[k] <= on {
            k += 1;
            continue;
        }
        let first = k;
        let mut cut = first == 0 || !v[first - 1].is_finite();
        loop {
            while k < v.len() && (v[k].is_nan() || v[k] >= off) {
                cut |= !v[k].is_finite();
                k += 1;
            }
            // a flight parts two wheel-long runs; the rail's ringing after
            // an impact crosses the levels in runs far shorter
            if k - first < least {
                break;
            }
            let landing = (k..(k + flight + 1).min(v.len())).find(|&i| v[i].is_nan() || v[i] > on);
            match landing {
                Some(i) if v[i].is_finite() && run_above(v, i, off) >= least => k = i,
                _ => break,
            }
        }
        cut |= k == v.len();
        let end = k;
        if cut {
            rejected.cut += 1;
        } else if end - first < least {
            rejected.short += 1;
        } else {
            out.push(centre(load, first, end));
        }
    }
    (out, rejected)
}

/// How many samples from `i` on stay at or above `off` (or are missing).
fn run_above(v: &[f64], i: usize, off: f64) -> usize {
    v[i..].iter().take_while(|x| x.is_nan() || **x >= off).count()
}

/// The passage `[first, end)` timed at the midpoint of its half-plateau
/// crossings.
fn centre(load: &Series, first: usize, end: usize) -> Passage {
    let v = &load.values;
    let half = 0.5 * median(v[first..end].iter().copied());
    let lo = first.saturating_sub(1);
    let hi = (end + 1).min(v.len());
    let up = (lo + 1..hi).find(|&i| v[i] >= half && v[i - 1] < half);
    let down = (lo..hi - 1).rev().find(|&i| v[i] >= half && v[i + 1] < half);
    let crossing = |i: usize, j: usize| {
        let f = (half - v[i]) / (v[j] - v[i]);
        load.time(i) + f * (j as f64 - i as f64) / load.rate_hz
    };
    let (t_up, t_down) = match (up, down) {
        (Some(u), Some(d)) => (crossing(u - 1, u), crossing(d, d + 1)),
        _ => (load.time(first), load.time(end - 1)),
    };
    Passage {
        first,
        end,
        time_s: 0.5 * (t_up + t_down),
        duration_s: t_down - t_up,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(values: Vec<f64>) -> Series {
        Series {
            start_s: 0.0,
            rate_hz: 1000.0,
            values,
        }
    }

    #[test]
    fn the_median_of_even_and_odd_counts() {
        assert_eq!(median([3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median([4.0, 1.0, 3.0, 2.0, f64::NAN]), 2.5);
        assert!(median([f64::NAN]).is_nan());
    }

    #[test]
    fn a_plateau_is_timed_at_its_half_crossings() {
        // 0 until 10, ramp to 100 over 10..14, flat to 30, down over 30..34
        let v: Vec<f64> = (0..50)
            .map(|i| match i {
                0..10 => 0.0,
                10..14 => 25.0 * (i - 9) as f64,
                14..30 => 100.0,
                30..34 => 100.0 - 25.0 * (i - 29) as f64,
                _ => 0.0,
            })
            .collect();
        let (p, r) = passages(&series(v), 15.0, 7.5, 0.001, 0.0);
        assert_eq!(r, Rejected::default());
        assert_eq!(p.len(), 1);
        // up: 50 at sample 11; down: 50 at sample 31
        assert!((p[0].time_s - 0.021).abs() < 1e-12, "{:?}", p[0]);
        assert!((p[0].duration_s - 0.020).abs() < 1e-12);
    }

    #[test]
    fn short_and_cut_runs_are_rejected() {
        let mut v = vec![0.0; 40];
        v[5] = 100.0;
        v[0] = 50.0;
        for x in &mut v[30..] {
            *x = 100.0;
        }
        let (p, r) = passages(&series(v), 15.0, 7.5, 0.002, 0.0);
        assert!(p.is_empty());
        assert_eq!(r, Rejected { short: 1, cut: 2 });
    }

    #[test]
    fn a_wheel_that_flies_and_lands_between_the_gauges_is_one_passage() {
        // 30 kN from 10 to 30, airborne (0) over 18..20, the landing's
        // impact 120 kN at 20: one passage through a 2 ms flight, two
        // (and the second too short) when flights are not bridged
        let mut v = vec![0.0; 50];
        for x in &mut v[10..30] {
            *x = 30.0;
        }
        v[18] = 0.0;
        v[19] = 0.0;
        v[20] = 120.0;
        let (p, r) = passages(&series(v.clone()), 15.0, 7.5, 0.005, 0.005);
        assert_eq!((p.len(), r), (1, Rejected::default()));
        assert_eq!((p[0].first, p[0].end), (10, 30));
        // the rail's ringing just after the wheel has left is not joined
        let mut rung = v.clone();
        rung[33] = 30.0;
        let (p, r) = passages(&series(rung), 15.0, 7.5, 0.005, 0.005);
        assert_eq!((p.len(), p[0].end, r.short), (1, 30, 1));
        let (p, r) = passages(&series(v.clone()), 15.0, 7.5, 0.005, 0.001);
        assert_eq!((p.len(), r.short), (2, 0), "{p:?}");
        // ringing: 1 ms runs 1 ms apart are not joined into a passage
        let ringing: Vec<f64> = (0..40).map(|i| if i % 2 == 0 { 30.0 } else { 0.0 }).collect();
        let (p, r) = passages(&series(ringing), 15.0, 7.5, 0.005, 0.005);
        assert_eq!((p.len(), r.short, r.cut), (0, 19, 1));
        // a longer drop is two wheels
        for x in &mut v[16..24] {
            *x = 0.0;
        }
        let (p, _) = passages(&series(v), 15.0, 7.5, 0.005, 0.005);
        assert_eq!(p.len(), 2, "{p:?}");
    }

    #[test]
    fn the_rail_s_inertia_is_added_back_at_the_load_s_instants() {
        // a 20 kg rail accelerating up at 1000 m/s^2 takes 20 kN off the
        // reading; the accelerometer's samples fall half-way between the
        // load's
        let mut load = series(vec![10e3; 4]);
        let accel = Series {
            start_s: -0.0005,
            rate_hz: 1000.0,
            values: vec![0.0, -2000.0, 0.0, 0.0, 1000.0],
        };
        compensate_inertia(&mut load, &accel, 20.0);
        assert_eq!(load.values[..3], [30e3, 30e3, 10e3]);
        assert_eq!(load.values[3], 0.0);
        let mut outside = series(vec![1.0; 2]);
        compensate_inertia(&mut outside, &series(vec![0.0]), 1.0);
        assert!(outside.values[0] == 1.0 && outside.values[1].is_nan());
    }

    #[test]
    fn a_lone_spike_goes_and_a_broad_peak_stays() {
        let mut v = vec![0.0; 30];
        v[5] = 500.0;
        for (i, x) in v.iter_mut().enumerate().skip(12).take(11) {
            *x = 100.0 * (1.0 - ((i as f64 - 17.0) / 6.0).powi(2));
        }
        let broad = v[17];
        assert_eq!(despike(&mut v, 300.0), 1);
        assert_eq!(v[5], 0.0);
        assert_eq!(v[17], broad);
        // two samples of a glitch go too
        let mut v = vec![1.0; 12];
        v[6] = 300.0;
        v[7] = 310.0;
        assert_eq!(despike(&mut v, 50.0), 2);
        assert_eq!(v, vec![1.0; 12]);
    }

    #[test]
    fn ringing_is_not_a_spike() {
        // a 2 kHz oscillation sampled at 10 kHz, 130 kN peak to peak
        let mut v: Vec<f64> = (0..40)
            .map(|i| 65.0 * (2.0 * std::f64::consts::PI * i as f64 / 5.0).sin())
            .collect();
        let before = v.clone();
        assert_eq!(despike(&mut v, 50.0), 0);
        assert_eq!(v, before);
    }

    #[test]
    fn a_constant_channel_is_dead() {
        assert_eq!(
            zeroed(&series(vec![2.0; 10]), 1.0, 1.0).unwrap_err(),
            Dead::Constant
        );
        assert_eq!(
            zeroed(&series(vec![f64::NAN; 10]), 1.0, 1.0).unwrap_err(),
            Dead::NoSamples
        );
    }
}
