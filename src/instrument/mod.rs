//! The instrumented site: what a Salient-style wheel impact load detector
//! measures on the rail, and the measurement chain that turns it into
//! recorded channels.
//!
//! Sensors read the FE rail field at their exact position along the track:
//! - a **load circuit** is a pair of rail-web shear gauges in one crib; its
//!   output is the net shear-strain differential `gamma(x_2) - gamma(x_1)`
//!   at the neutral axis (eq 2.22, `gamma = du/dx - phi`), positive for a
//!   downward load between the gauges. By the beam's
//!   equilibrium `dQ/dx = -q`, with `Q = kappa G A gamma`, the differential
//!   is proportional to the load between the gauges (section 4.3.2, the
//!   Fig 4.15 paragraph): a wheel between them reads its contact force; one
//!   outside reads nothing, less the rail's inertia between the gauges.
//! - an **accelerometer** reads the rail's vertical acceleration at its `x`;
//! - a **foot gauge** reads the longitudinal normal strain at height `Y`
//!   above the neutral axis, `-Y d phi/dx + N / (E A)` (eq 2.21).
//!
//! The measurement chain, each stage optional ([`Stages`], [`Chain`]): an
//! apparent-strain offset (temperature), the transducer (bridge excitation,
//! gauge factor and bridge factor to volts; an accelerometer's
//! sensitivity), the amplifier gain, a Butterworth anti-alias low-pass run
//! at the simulation rate, resampling to the DAQ rate by linear
//! interpolation between simulation steps, additive Gaussian noise (seeded),
//! and the ADC's range and resolution. With every stage off the channel is
//! the physical signal sampled at the DAQ instants.

pub mod calibration;

use crate::model::irregularity::SplitMix64;
use crate::model::track::Track;
use crate::sim::RailView;
use crate::sim::train::Side;
use crate::sim::truth::Observer;
use std::f64::consts::PI;

/// What a sensor measures, at fixed positions along the track (m).
#[derive(Clone, Debug, PartialEq)]
pub enum Measurand {
    /// A load circuit: the shear-strain differential between two gauges,
    /// `x_1 < x_2`.
    ShearDifference { gauges: [f64; 2] },
    /// Vertical rail acceleration (m/s^2), up positive.
    Acceleration { x: f64 },
    /// Longitudinal strain at `height` above the neutral axis (< 0 on the
    /// foot), tension positive.
    BendingStrain { x: f64, height: f64 },
}

/// The three kinds of sensor, which have their own chain settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorKind {
    Circuit,
    Accelerometer,
    FootGauge,
}

impl SensorKind {
    pub fn name(self) -> &'static str {
        match self {
            SensorKind::Circuit => "circuit",
            SensorKind::Accelerometer => "accelerometer",
            SensorKind::FootGauge => "foot_gauge",
        }
    }

    /// Unit of the physical signal.
    pub fn unit(self) -> &'static str {
        match self {
            SensorKind::Accelerometer => "m/s^2",
            _ => "strain",
        }
    }
}

/// One sensor on one rail.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    pub name: String,
    pub side: Side,
    pub measurand: Measurand,
}

impl Sensor {
    pub fn kind(&self) -> SensorKind {
        match self.measurand {
            Measurand::ShearDifference { .. } => SensorKind::Circuit,
            Measurand::Acceleration { .. } => SensorKind::Accelerometer,
            Measurand::BendingStrain { .. } => SensorKind::FootGauge,
        }
    }

    /// The positions along the track the sensor reads.
    pub fn positions(&self) -> Vec<f64> {
        match self.measurand {
            Measurand::ShearDifference { gauges } => gauges.to_vec(),
            Measurand::Acceleration { x } | Measurand::BendingStrain { x, .. } => vec![x],
        }
    }

    /// The physical signal on rail `rail` of `track` for displacements `u`
    /// and accelerations `a`, or `None` where a position lies off the rail.
    pub fn read(&self, track: &Track, rail: usize, u: &[f64], a: &[f64]) -> Option<f64> {
        match self.measurand {
            Measurand::ShearDifference { gauges: [x1, x2] } => {
                Some(track.rail_shear_strain(rail, x2, u)? - track.rail_shear_strain(rail, x1, u)?)
            }
            Measurand::Acceleration { x } => Some(track.rail_field(rail, x, a)?.displacement),
            Measurand::BendingStrain { x, height } => track.rail_normal_strain(rail, x, height, u),
        }
    }
}

/// An analog-to-digital converter: `+-range` in `bits`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adc {
    pub range: f64,
    pub bits: u32,
}

impl Adc {
    /// The value the converter reports for `v`: clipped to its range and
    /// rounded to its step `2 range / 2^bits`.
    pub fn convert(&self, v: f64) -> f64 {
        let step = 2.0 * self.range / 2f64.powi(self.bits as i32);
        let top = 2f64.powi(self.bits as i32 - 1);
        (v / step).round().clamp(-top, top - 1.0) * step
    }
}

/// The chain stages of one kind of sensor. The defaults are all off: no
/// offset, no transducer (the signal stays in its physical unit), unit
/// gain, no noise, no ADC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stages {
    /// Added to the physical signal (apparent strain of a temperature
    /// change, in the signal's unit).
    pub offset: f64,
    /// Transducer output per unit of the signal (V/strain, V per m/s^2).
    pub transducer: Option<f64>,
    /// Amplifier gain.
    pub gain: f64,
    /// RMS of the additive Gaussian noise at the ADC input (output units).
    pub noise_rms: f64,
    pub adc: Option<Adc>,
}

impl Default for Stages {
    fn default() -> Self {
        Self {
            offset: 0.0,
            transducer: None,
            gain: 1.0,
            noise_rms: 0.0,
            adc: None,
        }
    }
}

impl Stages {
    /// Output units per unit of the physical signal.
    pub fn scale(&self) -> f64 {
        self.transducer.unwrap_or(1.0) * self.gain
    }

    /// Whether the channel comes out in volts (a transducer is set).
    pub fn in_volts(&self) -> bool {
        self.transducer.is_some()
    }
}

/// A Butterworth low-pass of `order` with its -3 dB point at `cutoff` (Hz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Butterworth {
    pub order: usize,
    pub cutoff: f64,
}

/// The measurement chain of a site.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// The DAQ rate (Hz).
    pub sample_rate: f64,
    pub anti_alias: Option<Butterworth>,
    pub seed: u64,
    pub circuit: Stages,
    pub accelerometer: Stages,
    pub foot_gauge: Stages,
}

impl Chain {
    /// A chain with every stage off, sampling at `sample_rate`.
    pub fn off(sample_rate: f64) -> Self {
        Self {
            sample_rate,
            anti_alias: None,
            seed: 0,
            circuit: Stages::default(),
            accelerometer: Stages::default(),
            foot_gauge: Stages::default(),
        }
    }

    pub fn stages(&self, kind: SensorKind) -> &Stages {
        match kind {
            SensorKind::Circuit => &self.circuit,
            SensorKind::Accelerometer => &self.accelerometer,
            SensorKind::FootGauge => &self.foot_gauge,
        }
    }
}

/// How the site's circuits are calibrated (see [`crate::instrument::calibration`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationSpec {
    /// The static load applied at each crib centre (N).
    pub load: f64,
    /// The detecting window is where the reading stays within this share
    /// of the true load.
    pub tolerance: f64,
}

/// Everything installed at a site.
#[derive(Clone, Debug, PartialEq)]
pub struct Instrumentation {
    pub sensors: Vec<Sensor>,
    pub chain: Chain,
    pub calibration: CalibrationSpec,
}

impl Instrumentation {
    /// The sensors on one rail, in site order.
    pub fn on(&self, side: Side) -> Vec<Sensor> {
        self.sensors.iter().filter(|s| s.side == side).cloned().collect()
    }
}

/// One second-order section, direct form II transposed.
#[derive(Clone, Copy, Debug)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    fn run(&self, s: &mut [f64; 2], x: f64) -> f64 {
        let y = self.b[0] * x + s[0];
        s[0] = self.b[1] * x - self.a[0] * y + s[1];
        s[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// The state of a section that has seen `x` forever (its DC gain is 1).
    fn settled(&self, x: f64) -> [f64; 2] {
        let s1 = self.b[2] * x - self.a[1] * x;
        [self.b[1] * x - self.a[0] * x + s1, s1]
    }
}

/// The sections of a digital Butterworth low-pass at sampling rate `fs`,
/// by the bilinear transform with the cutoff prewarped: with
/// `K = tan(pi f_c / f_s)`, pole pair `k` of `n` has
/// `Q_k = 1 / (2 sin((2k - 1) pi / 2n))`; an odd order adds the first-order
/// section `(K, K; K - 1) / (K + 1)`.
fn butterworth_sections(filter: &Butterworth, fs: f64) -> Vec<Biquad> {
    let n = filter.order;
    let k = (PI * filter.cutoff / fs).tan();
    let mut sections: Vec<Biquad> = (1..=n / 2)
        .map(|i| {
            let q = 1.0 / (2.0 * ((2 * i - 1) as f64 * PI / (2 * n) as f64).sin());
            let norm = 1.0 / (1.0 + k / q + k * k);
            let b0 = k * k * norm;
            Biquad {
                b: [b0, 2.0 * b0, b0],
                a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            }
        })
        .collect();
    if n % 2 == 1 {
        let b0 = k / (k + 1.0);
        sections.push(Biquad {
            b: [b0, b0, 0.0],
            a: [(k - 1.0) / (k + 1.0), 0.0],
        });
    }
    sections
}

/// The gain of `sections` at frequency `f` for sampling rate `fs`.
#[cfg(test)]
fn gain_at(sections: &[Biquad], f: f64, fs: f64) -> f64 {
    let w = 2.0 * PI * f / fs;
    let z = |k: f64| (k * w).cos();
    let zs = |k: f64| -(k * w).sin();
    sections
        .iter()
        .map(|s| {
            let num = (
                s.b[0] + s.b[1] * z(1.0) + s.b[2] * z(2.0),
                s.b[1] * zs(1.0) + s.b[2] * zs(2.0),
            );
            let den = (
                1.0 + s.a[0] * z(1.0) + s.a[1] * z(2.0),
                s.a[0] * zs(1.0) + s.a[1] * zs(2.0),
            );
            (num.0.hypot(num.1)) / (den.0.hypot(den.1))
        })
        .product()
}

/// A standard normal deviate (Box-Muller) from `rng`.
fn gaussian(rng: &mut SplitMix64) -> f64 {
    let u1 = 1.0 - rng.unit();
    let u2 = rng.unit();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// One channel's chain state.
#[derive(Clone, Debug)]
struct Channel {
    stages: Stages,
    filter: Vec<[f64; 2]>,
    rng: SplitMix64,
    /// The filtered output at the previous simulation step.
    previous: f64,
}

/// The digitised channels of one rail, as the DAQ records them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DaqSamples {
    /// Index of the first sample held (sample `k` is at `k / rate` s).
    pub first: u64,
    pub channels: usize,
    /// The samples, one row of `channels` values per sample.
    pub values: Vec<f64>,
}

impl DaqSamples {
    pub fn len(&self) -> usize {
        self.values.len() / self.channels.max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Sample `k` of those held: one value per channel.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.values[k * self.channels..(k + 1) * self.channels]
    }
}

/// Watches one rail's simulation and records its sensors through the
/// measurement chain at the DAQ rate.
#[derive(Clone, Debug)]
pub struct Daq {
    pub sensors: Vec<Sensor>,
    sections: Vec<Biquad>,
    channels: Vec<Channel>,
    rate: f64,
    /// The next sample to take.
    next: u64,
    previous_time: f64,
    started: bool,
    /// Samples taken since the last [`Daq::take`].
    pub samples: DaqSamples,
    current: Vec<f64>,
    /// The sensors' unloaded readings ([`Self::baselines`]), and the
    /// physical values of the step being observed.
    baselines: Vec<f64>,
    physical: Vec<f64>,
}

/// The DAQ rate is above the simulation's: it cannot be resampled.
#[derive(Debug, thiserror::Error)]
#[error(
    "the DAQ rate {rate} Hz is above the simulation rate {sim_rate} Hz (time step {dt} s); \
     lower the rate or the time step",
    sim_rate = (sim_rate * 1e6).round() / 1e6
)]
pub struct RateTooHigh {
    pub rate: f64,
    pub sim_rate: f64,
    pub dt: f64,
}

impl Daq {
    /// A DAQ for `sensors` (one rail's) with `chain`, for a simulation of
    /// step `dt`; `baselines` are the sensors' unloaded readings and
    /// `rail` (0 or 1) seeds each rail's noise apart.
    pub fn new(
        sensors: Vec<Sensor>,
        baselines: &[f64],
        chain: &Chain,
        dt: f64,
        rail: u64,
    ) -> Result<Self, RateTooHigh> {
        assert_eq!(sensors.len(), baselines.len(), "a baseline for every sensor");
        let sim_rate = 1.0 / dt;
        if chain.sample_rate > sim_rate * (1.0 + 1e-9) {
            return Err(RateTooHigh {
                rate: chain.sample_rate,
                sim_rate,
                dt,
            });
        }
        let sections = chain
            .anti_alias
            .map_or_else(Vec::new, |f| butterworth_sections(&f, sim_rate));
        let channels = sensors
            .iter()
            .enumerate()
            .map(|(i, s)| Channel {
                stages: *chain.stages(s.kind()),
                filter: vec![[0.0; 2]; sections.len()],
                rng: SplitMix64(chain.seed ^ (rail << 48) ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)),
                previous: 0.0,
            })
            .collect();
        let sensors_len = sensors.len();
        Ok(Self {
            current: vec![0.0; sensors_len],
            baselines: baselines.to_vec(),
            physical: vec![0.0; sensors_len],
            sensors,
            sections,
            channels,
            rate: chain.sample_rate,
            next: 0,
            previous_time: 0.0,
            started: false,
            samples: DaqSamples {
                first: 0,
                channels: sensors_len,
                values: Vec::new(),
            },
        })
    }

    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The samples recorded since the last call.
    pub fn take(&mut self) -> DaqSamples {
        let next = DaqSamples {
            first: self.next,
            channels: self.channels.len(),
            values: Vec::with_capacity(self.samples.values.capacity()),
        };
        std::mem::replace(&mut self.samples, next)
    }

    /// The analog chain up to the filter's output, for each channel's
    /// physical value `physical` at this step.
    fn analog(&mut self, physical: &[f64]) {
        for (i, (c, &value)) in self.channels.iter_mut().zip(physical).enumerate() {
            let x = (value + c.stages.offset) * c.stages.scale();
            if !self.started {
                for (state, section) in c.filter.iter_mut().zip(&self.sections) {
                    *state = section.settled(x);
                }
            }
            let mut y = x;
            for (state, section) in c.filter.iter_mut().zip(&self.sections) {
                y = section.run(state, y);
            }
            self.current[i] = y;
        }
    }

    /// The sensors' unloaded readings, which they give while outside the
    /// moving window (where the track is at rest).
    pub fn baselines(&self) -> &[f64] {
        &self.baselines
    }

    /// Run the chain on the sensors' physical values `physical` at time
    /// `t` (the next simulation step's): what observing that step does,
    /// for values read elsewhere (the groups of a segmented pass).
    pub fn observe_values(&mut self, t: f64, physical: &[f64]) {
        self.analog(physical);
        self.sample(t);
        for (c, &now) in self.channels.iter_mut().zip(&self.current) {
            c.previous = now;
        }
        self.previous_time = t;
        self.started = true;
    }

    /// Take the samples due in `(previous step, t]`, each interpolated
    /// linearly between the two steps, with noise and the ADC.
    fn sample(&mut self, t: f64) {
        loop {
            let ts = self.next as f64 / self.rate;
            if ts > t + 1e-12 * t.abs().max(1.0) {
                break;
            }
            let span = t - self.previous_time;
            let share = if self.started && span > 0.0 {
                ((ts - self.previous_time) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            for (c, &now) in self.channels.iter_mut().zip(&self.current) {
                let mut v = c.previous + share * (now - c.previous);
                if c.stages.noise_rms > 0.0 {
                    v += c.stages.noise_rms * gaussian(&mut c.rng);
                }
                self.samples
                    .values
                    .push(c.stages.adc.map_or(v, |adc| adc.convert(v)));
            }
            self.next += 1;
        }
    }
}

/// Each of `sensors`' physical value on `sim` into `out`, or its
/// `baselines` value where it lies outside the window.
pub fn read_sensors(sensors: &[Sensor], baselines: &[f64], sim: &RailView, out: &mut [f64]) {
    let (u, _, a) = sim.state();
    let track = sim.track();
    for ((s, &baseline), value) in sensors.iter().zip(baselines).zip(out) {
        *value = s.read(track, sim.index(), u, a).unwrap_or(baseline);
    }
}

impl Observer for Daq {
    fn observe(&mut self, sim: &RailView) {
        let mut physical = std::mem::take(&mut self.physical);
        read_sensors(&self.sensors, &self.baselines, sim, &mut physical);
        self.observe_values(sim.time(), &physical);
        self.physical = physical;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_has_unit_dc_gain_and_minus_3_db_at_its_cutoff() {
        for order in 1..=6 {
            let f = Butterworth {
                order,
                cutoff: 2000.0,
            };
            let s = butterworth_sections(&f, 50_000.0);
            let dc = gain_at(&s, 0.0, 50_000.0);
            let cut = gain_at(&s, 2000.0, 50_000.0);
            assert!((dc - 1.0).abs() < 1e-12, "order {order}: dc {dc}");
            assert!(
                (cut - 0.5f64.sqrt()).abs() < 1e-9,
                "order {order}: cutoff gain {cut}"
            );
            // n-th order roll-off: a decade above, 20 n dB down (within 1 dB;
            // the bilinear transform only steepens it)
            let decade = 20.0 * gain_at(&s, 20_000.0, 50_000.0).log10();
            assert!(decade < -20.0 * order as f64 + 1.0, "order {order}: {decade} dB");
        }
    }

    #[test]
    fn a_settled_filter_passes_a_constant_unchanged() {
        let s = butterworth_sections(
            &Butterworth {
                order: 4,
                cutoff: 1000.0,
            },
            20_000.0,
        );
        let mut state: Vec<[f64; 2]> = s.iter().map(|b| b.settled(3.5)).collect();
        for _ in 0..100 {
            let mut y = 3.5;
            for (b, st) in s.iter().zip(&mut state) {
                y = b.run(st, y);
            }
            assert!((y - 3.5).abs() < 1e-12);
        }
    }

    #[test]
    fn the_adc_clips_and_rounds_to_its_step() {
        let adc = Adc {
            range: 10.0,
            bits: 16,
        };
        let step = 20.0 / 65536.0;
        for v in [0.0, 1.234_567, -3.3, 9.9995] {
            assert!((adc.convert(v) - v).abs() <= step / 2.0 + 1e-15, "{v}");
        }
        assert_eq!(adc.convert(50.0), 32767.0 * step);
        assert_eq!(adc.convert(-50.0), -10.0);
    }

    #[test]
    fn gaussian_noise_has_unit_variance() {
        let mut rng = SplitMix64(7);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| gaussian(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
    }
}
