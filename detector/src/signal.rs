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
use crate::samples::{PAGE, SampleSink, Samples, Stored};

/// A crib's conditioned load signal (N; `NaN` where a sample is
/// missing), computed once from its channel's samples and kept as they are
/// ([`LoadSignal::store`]).
pub type CribLoad<S> = Series<Stored<S>>;

/// A crib's load of channels kept in `S`, to be computed.
pub type PendingLoad<'a, S> = LoadSignal<Zeroed<'a, S>, Zeroed<'a, S>>;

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

/// Bits of a key digit: four passes over a channel select one of its
/// values.
const DIGIT_BITS: u32 = 16;

/// `x` as an unsigned key in the order of [`f64::total_cmp`].
fn order_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | 1 << 63 }
}

fn from_order_key(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// The most keys a radix selection gathers to select among in memory
/// (4 MB): once the digits found leave no more candidates than this, one
/// pass collects them.
const GATHERED_KEYS: usize = 1 << 19;

/// The median of a channel's finite samples `x / per_unit`, the value
/// [`median`] gives, selected without holding the samples: a radix
/// selection on the values' order keys, 16 bits a pass, each pass counting
/// the samples whose key starts with the digits found so far, until the
/// candidates are few enough ([`GATHERED_KEYS`]) to be gathered in one more
/// pass and selected among (at most four passes and 2^16 counters,
/// whatever the channel's length; two for a channel whose values spread).
pub fn channel_median(values: &impl Samples, per_unit: f64) -> f64 {
    median_and_range(values, per_unit, GATHERED_KEYS).0
}

/// [`channel_median`], and the lowest and highest finite `x / per_unit`,
/// gathering at most `gathered` candidates.
fn median_and_range(values: &impl Samples, per_unit: f64, gathered: usize) -> (f64, [f64; 2]) {
    let digits = 1usize << DIGIT_BITS;
    let mut counts = vec![vec![0usize; digits]; 2];
    let all = 0..values.len();
    let mut range = [u64::MAX, 0];
    let mut count_digits = |counts: &mut [Vec<usize>], prefixes: &[u64], shift: u32| {
        for c in counts.iter_mut() {
            c.fill(0);
        }
        let high = if shift + DIGIT_BITS == 64 {
            0
        } else {
            !0u64 << (shift + DIGIT_BITS)
        };
        values.chunks(all.clone(), &mut |run| {
            for &v in run {
                let x = v / per_unit;
                if x.is_finite() {
                    let k = order_key(x);
                    range = [range[0].min(k), range[1].max(k)];
                    for (c, &prefix) in counts.iter_mut().zip(prefixes) {
                        if k & high == prefix {
                            c[((k >> shift) as usize) & (digits - 1)] += 1;
                        }
                    }
                }
            }
        });
    };
    let first_shift = 64 - DIGIT_BITS;
    count_digits(&mut counts[..1], &[0], first_shift);
    let n: usize = counts[0].iter().sum();
    if n == 0 {
        return (f64::NAN, [f64::NAN; 2]);
    }
    let mid = n / 2;
    let mut ranks = if n % 2 == 1 { vec![mid] } else { vec![mid - 1, mid] };
    let mut prefixes = vec![0u64; ranks.len()];
    // the first pass's counts serve both ranks
    let first = counts[0].clone();
    counts[1].copy_from_slice(&first);
    let mut shift = first_shift;
    loop {
        let mut candidates = 0;
        for (i, (rank, prefix)) in ranks.iter_mut().zip(prefixes.iter_mut()).enumerate() {
            let mut d = 0;
            while *rank >= counts[i][d] {
                *rank -= counts[i][d];
                d += 1;
            }
            *prefix |= (d as u64) << shift;
            candidates += counts[i][d];
        }
        if shift == 0 {
            break;
        }
        if candidates <= gathered {
            select_gathered(values, per_unit, shift, &ranks, &mut prefixes);
            break;
        }
        shift -= DIGIT_BITS;
        count_digits(&mut counts[..prefixes.len()], &prefixes, shift);
    }
    let median = match prefixes[..] {
        [m] => from_order_key(m),
        [below, m] => 0.5 * (from_order_key(below) + from_order_key(m)),
        _ => unreachable!("one rank or two"),
    };
    (median, range.map(from_order_key))
}

/// The radix selection's last step: gather, in one pass over `values`,
/// the finite keys of `x / per_unit` that start (above bit `shift`) as
/// each of `prefixes` does, and replace each prefix by the key of its rank
/// among them (`ranks`, counted within its prefix).
fn select_gathered(values: &impl Samples, per_unit: f64, shift: u32, ranks: &[usize], prefixes: &mut [u64]) {
    let high = !0u64 << shift;
    let mut near: Vec<Vec<u64>> = vec![Vec::new(); prefixes.len()];
    values.chunks(0..values.len(), &mut |run| {
        for &v in run {
            let x = v / per_unit;
            if x.is_finite() {
                let k = order_key(x);
                for (keys, &prefix) in near.iter_mut().zip(prefixes.iter()) {
                    if k & high == prefix {
                        keys.push(k);
                    }
                }
            }
        }
    });
    for ((keys, &rank), prefix) in near.iter_mut().zip(ranks).zip(prefixes.iter_mut()) {
        *prefix = *keys.select_nth_unstable(rank).1;
    }
}

/// A channel in physical units less its zero, times a gain,
/// `gain (x / per_unit - zero)`, computed as it is read.
#[derive(Debug)]
pub struct Zeroed<'a, S> {
    raw: &'a S,
    per_unit: f64,
    zero: f64,
    gain: f64,
}

impl<S> Clone for Zeroed<'_, S> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S> Copy for Zeroed<'_, S> {}

impl<S: Samples> Samples for Zeroed<'_, S> {
    type Sink = S::Sink;

    fn sink(&self) -> S::Sink {
        self.raw.sink()
    }

    fn len(&self) -> usize {
        self.raw.len()
    }

    fn get(&self, k: usize) -> f64 {
        self.gain * (self.raw.get(k) / self.per_unit - self.zero)
    }

    fn chunks(&self, range: std::ops::Range<usize>, f: &mut dyn FnMut(&[f64])) {
        let mut out = Vec::new();
        self.raw.chunks(range, &mut |run| {
            out.clear();
            out.extend(run.iter().map(|v| self.gain * (v / self.per_unit - self.zero)));
            f(&out);
        });
    }
}

/// The channel's samples in physical units less their median, times
/// `gain`: `gain (x / per_unit - median)`.
pub fn zeroed<S: Samples>(
    series: &Series<S>,
    per_unit: f64,
    gain: f64,
) -> Result<Series<Zeroed<'_, S>>, Dead> {
    let (zero, [lowest, highest]) = median_and_range(&series.values, per_unit, GATHERED_KEYS);
    if zero.is_nan() {
        return Err(Dead::NoSamples);
    }
    let values = Zeroed {
        raw: &series.values,
        per_unit,
        zero,
        gain,
    };
    // a positive gain keeps the order, so the extremes of the finite
    // values are those of the lowest and highest samples if both are
    // finite; else they are sought
    let ends = [lowest, highest].map(|x| gain * (x - zero));
    let [mut lo, mut hi] = ends;
    if !(gain > 0.0 && ends.iter().all(|y| y.is_finite())) {
        (lo, hi) = (f64::INFINITY, f64::NEG_INFINITY);
        values.chunks(0..values.len(), &mut |run| {
            for &y in run.iter().filter(|y| y.is_finite()) {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        });
    }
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

/// What the middle sample of five, `x = w[2]`, becomes in the spike
/// filter: their median if `x` lies further than `threshold`, and than
/// [`SPIKE_DEVIATIONS`] median absolute deviations, from it (a Hampel
/// filter on the samples as they were); `None` if it stays. The first and
/// last two samples of a signal stay.
#[inline]
pub fn despiked(w: &[f64], threshold: f64) -> Option<f64> {
    // the median of five lies within `threshold` of a sample that is
    // within it of both neighbours (three of the five are then above
    // `x - threshold` and three below `x + threshold`)
    let (before, x, after) = (w[1], w[2], w[3]);
    if (x - before).abs() <= threshold && (x - after).abs() <= threshold {
        return None;
    }
    hampel(w, threshold)
}

/// [`despiked`] for a sample that stands out from a neighbour.
#[inline(never)]
fn hampel(w: &[f64], threshold: f64) -> Option<f64> {
    let x = w[2];
    let mut w = [w[0], w[1], x, w[3], w[4]];
    if w.iter().any(|x| !x.is_finite()) {
        return None;
    }
    w.sort_unstable_by(f64::total_cmp);
    let m = w[2];
    let mut dev = w.map(|x| (x - m).abs());
    dev.sort_unstable_by(f64::total_cmp);
    let off = (x - m).abs();
    (off > threshold && off > SPIKE_DEVIATIONS * dev[2]).then_some(m)
}

/// The rail's inertia added back to a load: the rail's mass between the
/// gauges (kg) and the acceleration in the crib (m/s^2, up positive).
#[derive(Clone, Debug)]
pub struct Inertia<A> {
    accel: Series<A>,
    mass: f64,
}

/// A crib's load as it is to be computed: the zeroed and calibrated
/// signal, each spike replaced ([`despiked`]), less the rail's inertia if
/// compensated ([`LoadSignal::compensated`]); computed once, a page
/// ([`PAGE`] samples) at a time, into where its channel is kept
/// ([`LoadSignal::store`]).
#[derive(Clone, Debug)]
pub struct LoadSignal<Z, A> {
    signal: Z,
    spike_threshold: f64,
    start_s: f64,
    rate_hz: f64,
    inertia: Option<Inertia<A>>,
}

impl<Z: Samples, A: Samples> LoadSignal<Z, A> {
    /// `signal` (N) with its spikes replaced.
    pub fn new(signal: Z, start_s: f64, rate_hz: f64, spike_threshold: f64) -> Self {
        Self {
            signal,
            spike_threshold,
            start_s,
            rate_hz,
            inertia: None,
        }
    }

    /// The load compensated for the inertia of the rail between the
    /// gauges, `F + m a` at each sample: `m` the rail's mass between them
    /// (kg), `a` the acceleration measured in the crib (m/s^2, down
    /// positive once negated: the accelerometer reads up positive),
    /// interpolated to the load's instants. The circuit reads the
    /// shear-force jump across the rail between its gauges, which is the
    /// contact force less the force that accelerates that rail:
    /// `Q_2 - Q_1 = P - m u''` (`u` down), so a sharp impact, which
    /// accelerates the rail at thousands of m/s^2, reads low.
    pub fn compensated(self, accel: Series<A>, mass: f64) -> Self {
        Self {
            inertia: Some(Inertia { accel, mass }),
            ..self
        }
    }

    /// The load computed once, page by page, into `sink`, as a series at
    /// the signal's instants; and how many of its samples the spike filter
    /// replaced.
    pub fn store<W: SampleSink>(&self, mut sink: W) -> (Series<W::Storage>, usize) {
        let (mut signal, mut page) = (Vec::new(), Vec::with_capacity(PAGE));
        let mut replaced = 0;
        for p in 0..self.signal.len().div_ceil(PAGE) {
            replaced += self.compute_page(p, &mut signal, &mut page);
            sink.extend_from_slice(&page);
        }
        let series = Series {
            start_s: self.start_s,
            rate_hz: self.rate_hz,
            values: sink.finish(),
        };
        (series, replaced)
    }

    /// Page `p` of the load into `out`, reading the signal into `signal`;
    /// returns how many of its samples the spike filter replaced.
    fn compute_page(&self, p: usize, signal: &mut Vec<f64>, out: &mut Vec<f64>) -> usize {
        let n = self.signal.len();
        let (first, end) = (p * PAGE, ((p + 1) * PAGE).min(n));
        // the page and the two samples either side that its filter reads
        let from = first.saturating_sub(2);
        signal.clear();
        self.signal
            .chunks(from..(end + 2).min(n), &mut |run| signal.extend_from_slice(run));
        out.clear();
        let mut replaced = 0;
        for k in first..end {
            let local = k - from;
            let spike = (k >= 2 && k + 2 < n)
                .then(|| despiked(&signal[local - 2..local + 3], self.spike_threshold))
                .flatten();
            let x = match spike {
                Some(m) => {
                    replaced += 1;
                    m
                }
                None => signal[local],
            };
            out.push(match &self.inertia {
                Some(i) => x - i.mass * sample_at(&i.accel, self.start_s + k as f64 / self.rate_hz),
                None => x,
            });
        }
        replaced
    }
}

/// A crib's load signal, to be computed: zeroed, calibrated and despiked.
pub fn load<S: Samples>(
    series: &Series<S>,
    per_unit: f64,
    constant: f64,
    spike_threshold: f64,
) -> Result<PendingLoad<'_, S>, Dead> {
    let signal = zeroed(series, per_unit, constant)?;
    Ok(LoadSignal::new(
        signal.values,
        series.start_s,
        series.rate_hz,
        spike_threshold,
    ))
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

/// `series` at time `t` by linear interpolation (`NaN` outside it).
fn sample_at(series: &Series<impl Samples>, t: f64) -> f64 {
    let f = (t - series.start_s) * series.rate_hz;
    let i = f.floor();
    let n = series.values.len();
    if !(i >= 0.0 && (i as usize) < n) {
        return f64::NAN;
    }
    let i = i as usize;
    let here = series.values.get(i);
    if i + 1 >= n {
        return if f == i as f64 { here } else { f64::NAN };
    }
    let w = f - i as f64;
    here * (1.0 - w) + series.values.get(i + 1) * w
}

/// Whether a sample is at or above `off` (or missing): the wheel is still
/// between the gauges.
fn holds(x: f64, off: f64) -> bool {
    x.is_nan() || x >= off
}

/// The passages in `load` by hysteresis between `on` and `off`, each at
/// least `min_s` long, each running on through drops below `off` that end
/// above `on` within `max_flight_s` between two runs at least `min_s` long.
pub fn passages(
    load: &Series<impl Samples>,
    on: f64,
    off: f64,
    min_s: f64,
    max_flight_s: f64,
) -> (Vec<Passage>, Rejected) {
    let v = &load.values;
    let n = v.len();
    let flight = (max_flight_s * load.rate_hz).floor() as usize;
    let least = (min_s * load.rate_hz).ceil() as usize;
    let mut out = Vec::new();
    let mut rejected = Rejected::default();
    let mut k = 0;
    while k < n {
        let x = v.get(k);
        if x.is_nan() || x <= on {
            k += 1;
            continue;
        }
        let first = k;
        let mut cut = first == 0 || !v.get(first - 1).is_finite();
        loop {
            while k < n {
                let x = v.get(k);
                if !holds(x, off) {
                    break;
                }
                cut |= !x.is_finite();
                k += 1;
            }
            // a flight parts two wheel-long runs; the rail's ringing after
            // an impact crosses the levels in runs far shorter
            if k - first < least {
                break;
            }
            let landing = (k..(k + flight + 1).min(n)).find(|&i| {
                let x = v.get(i);
                x.is_nan() || x > on
            });
            match landing {
                Some(i) if v.get(i).is_finite() && holds_for(v, i, off, least) => k = i,
                _ => break,
            }
        }
        cut |= k == n;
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

/// Whether the `least` samples from `i` on stay at or above `off` (or
/// are missing).
fn holds_for(v: &impl Samples, i: usize, off: f64, least: usize) -> bool {
    (i..v.len())
        .take(least)
        .take_while(|&j| holds(v.get(j), off))
        .count()
        >= least
}

/// The passage `[first, end)` timed at the midpoint of its half-plateau
/// crossings.
fn centre(load: &Series<impl Samples>, first: usize, end: usize) -> Passage {
    let v = &load.values;
    let half = 0.5 * median((first..end).map(|i| v.get(i)));
    let lo = first.saturating_sub(1);
    let hi = (end + 1).min(v.len());
    let up = (lo + 1..hi).find(|&i| v.get(i) >= half && v.get(i - 1) < half);
    let down = (lo..hi - 1)
        .rev()
        .find(|&i| v.get(i) >= half && v.get(i + 1) < half);
    let crossing = |i: usize, j: usize| {
        let (vi, vj) = (v.get(i), v.get(j));
        let f = (half - vi) / (vj - vi);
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
        let accel = Series {
            start_s: -0.0005,
            rate_hz: 1000.0,
            values: vec![0.0, -2000.0, 0.0, 0.0, 1000.0],
        };
        let load = LoadSignal::new(vec![10e3; 4], 0.0, 1000.0, f64::INFINITY).compensated(accel, 20.0);
        assert_eq!(load.store(Vec::new()).0.values[..], [30e3, 30e3, 10e3, 0.0]);
        let outside =
            LoadSignal::new(vec![1.0; 2], 0.0, 1000.0, f64::INFINITY).compensated(series(vec![0.0]), 1.0);
        let (outside, _) = outside.store(Vec::new());
        assert!(outside.values[0] == 1.0 && outside.values[1].is_nan());
    }

    /// `v` through the spike filter, and how many samples it replaced.
    fn despike(v: Vec<f64>, threshold: f64) -> (Vec<f64>, usize) {
        let load: LoadSignal<_, Vec<f64>> = LoadSignal::new(v, 0.0, 1000.0, threshold);
        let (load, replaced) = load.store(Vec::new());
        (load.values, replaced)
    }

    #[test]
    fn a_lone_spike_goes_and_a_broad_peak_stays() {
        let mut v = vec![0.0; 30];
        v[5] = 500.0;
        for (i, x) in v.iter_mut().enumerate().skip(12).take(11) {
            *x = 100.0 * (1.0 - ((i as f64 - 17.0) / 6.0).powi(2));
        }
        let broad = v[17];
        let (v, replaced) = despike(v, 300.0);
        assert_eq!(replaced, 1);
        assert_eq!(v[5], 0.0);
        assert_eq!(v[17], broad);
        // two samples of a glitch go too
        let mut v = vec![1.0; 12];
        v[6] = 300.0;
        v[7] = 310.0;
        assert_eq!(despike(v, 50.0), (vec![1.0; 12], 2));
    }

    #[test]
    fn ringing_is_not_a_spike() {
        // a 2 kHz oscillation sampled at 10 kHz, 130 kN peak to peak
        let v: Vec<f64> = (0..40)
            .map(|i| 65.0 * (2.0 * std::f64::consts::PI * i as f64 / 5.0).sin())
            .collect();
        assert_eq!(despike(v.clone(), 50.0), (v, 0));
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

    /// The channel's median, selected digit by digit, is the sorted
    /// median bit for bit: odd and even counts, ties, signed zeros,
    /// infinities and `NaN`s left out, values of every sign and scale, and
    /// a channel paged out to a scratch file.
    #[test]
    fn a_channel_s_median_is_the_median_of_its_values() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let mut cases: Vec<Vec<f64>> = vec![
            vec![3.0, 1.0, 2.0],
            vec![4.0, 1.0, 3.0, 2.0, f64::NAN],
            vec![f64::NAN, f64::INFINITY],
            vec![-0.0, 0.0, 0.0, -0.0],
            vec![0.0, -0.0],
            vec![-1e-300, 1e300, -5.0, f64::NEG_INFINITY, 7.0, 7.0],
            vec![2.0; 9],
        ];
        for len in [1, 2, 101, 1000, 40_001] {
            // noise about an offset, with a share of large loads
            let v = (0..len)
                .map(|_| {
                    let r = next();
                    let noise = (r % 2001) as f64 * 1e-9 - 1e-6;
                    if r % 7 == 0 { 3e-4 + noise } else { 2.5e-5 + noise }
                })
                .collect();
            cases.push(v);
            cases.push((0..len).map(|_| f64::from_bits(next())).collect());
        }
        for v in cases {
            for per_unit in [1.0, 2.0e3, -0.5] {
                let sorted = median(v.iter().map(|x| x / per_unit));
                // gathering the candidates at once, after each digit, never
                for gathered in [GATHERED_KEYS, 100, 0] {
                    let (selected, _) = median_and_range(&v, per_unit, gathered);
                    assert_eq!(
                        selected.to_bits(),
                        sorted.to_bits(),
                        "{per_unit}, {gathered}: {v:?}"
                    );
                }
            }
        }
        let v: Vec<f64> = (0..3 * crate::samples::PAGE + 11)
            .map(|_| (next() % 1000) as f64)
            .collect();
        let scratch = crate::samples::Scratch::create().unwrap();
        let mut paged = crate::samples::PagedWriter::new(scratch);
        crate::samples::SampleSink::extend_from_slice(&mut paged, &v);
        let paged = crate::samples::SampleSink::finish(paged);
        assert_eq!(
            channel_median(&paged, 3.0).to_bits(),
            median(v.iter().map(|x| x / 3.0)).to_bits()
        );
    }
}
