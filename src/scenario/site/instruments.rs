//! The instrumentation of a site file: load circuits, accelerometers, foot
//! gauges, the measurement chain and the calibration settings.
//!
//! ```toml
//! [instrumentation]  elements_per_span (rail elements in each instrumented
//!                    span, default 32), calibration_load_kn (default 146.8,
//!                    Table 4.2's loaded wheel), window_tolerance (default 0.05)
//! [[bar]]            consecutive instrumented cribs, one circuit each, named
//!                    NAME1, NAME2, ...: name, rails = ["left", "right"],
//!                    first_crib (crib k lies between site ties k and k+1),
//!                    cribs, gauge_from_tie_m (each gauge this far in from
//!                    its crib's tie centre), crib_accelerometers (true: an
//!                    accelerometer NAMEk_acc at each crib's centre, for the
//!                    detector's inertia-compensated load; default false)
//! [[circuit]]        one circuit at explicit positions: name, rails,
//!                    gauges_m = [x1, x2] (m along the site, x1 < x2)
//! [[accelerometer]]  name, rails, x_m
//! [[foot_gauge]]     name, rails, x_m, height_m (above the neutral axis)
//! [chain]            sample_rate_hz (default 10000), anti_alias_order
//!                    (0 off; default 4), anti_alias_cutoff_hz (default 0.4
//!                    x the rate), seed
//! [chain.circuit]    excitation_v, gauge_factor, bridge_factor, gain,
//! [chain.foot_gauge] noise_rms_v, adc_range_v, adc_bits,
//!                    temperature_change_k, apparent_strain_per_k
//! [chain.accelerometer] sensitivity_v_per_m_s2, gain, noise_rms_v,
//!                    adc_range_v, adc_bits
//! ```
//!
//! Every stage is off unless its keys are given: no transducer key, the
//! channel stays in its physical unit; no ADC keys, no quantisation.
//! Sensor names are identifiers (they name the recording's fields) and are
//! unique on each rail.

use super::{FileError, Rule, Validator};
use crate::instrument::{
    Adc, Butterworth, CalibrationSpec, Chain, Instrumentation, Measurand, Sensor, Stages,
};
use crate::model::track::TieSupport;
use crate::sim::train::Side;
use serde::Deserialize;

/// Rail elements in an instrumented span unless the site says: fine enough
/// that the shear gauges read the field of a wheel a few centimetres away
/// (the element under a load smears the shear step over its length).
pub const INSTRUMENTED_ELEMENTS_PER_SPAN: i64 = 32;

/// The calibration load unless the site says: Table 4.2's loaded wheel.
const CALIBRATION_LOAD_KN: f64 = 146.8;

/// The detecting window's tolerance unless the site says: 5% (the
/// Fig 4.15 paragraph's "more or less constant").
const WINDOW_TOLERANCE: f64 = 0.05;

/// The DAQ rate unless the site says (Hz).
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 10_000.0;

/// The anti-alias order unless the site says.
const DEFAULT_FILTER_ORDER: i64 = 4;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct InstrumentationFile {
    elements_per_span: Option<i64>,
    calibration_load_kn: Option<f64>,
    window_tolerance: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BarFile {
    name: Option<String>,
    rails: Option<Vec<String>>,
    first_crib: Option<i64>,
    cribs: Option<i64>,
    gauge_from_tie_m: Option<f64>,
    crib_accelerometers: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CircuitFile {
    name: Option<String>,
    rails: Option<Vec<String>>,
    gauges_m: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PointSensorFile {
    name: Option<String>,
    rails: Option<Vec<String>>,
    x_m: Option<f64>,
    height_m: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct ChainFile {
    sample_rate_hz: Option<f64>,
    anti_alias_order: Option<i64>,
    anti_alias_cutoff_hz: Option<f64>,
    seed: Option<u64>,
    circuit: Option<StagesFile>,
    accelerometer: Option<StagesFile>,
    foot_gauge: Option<StagesFile>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct StagesFile {
    excitation_v: Option<f64>,
    gauge_factor: Option<f64>,
    bridge_factor: Option<f64>,
    sensitivity_v_per_m_s2: Option<f64>,
    gain: Option<f64>,
    noise_rms_v: Option<f64>,
    adc_range_v: Option<f64>,
    adc_bits: Option<i64>,
    temperature_change_k: Option<f64>,
    apparent_strain_per_k: Option<f64>,
}

/// The instrumentation sections of a site file.
pub(super) struct Parts {
    pub instrumentation: Option<InstrumentationFile>,
    pub bars: Vec<BarFile>,
    pub circuits: Vec<CircuitFile>,
    pub accelerometers: Vec<PointSensorFile>,
    pub foot_gauges: Vec<PointSensorFile>,
    pub chain: Option<ChainFile>,
}

type Result<T> = std::result::Result<T, FileError>;

impl Validator<'_> {
    /// The site's instruments, with the spans they read refined in `ties`.
    pub(super) fn instruments(&self, parts: Parts, ties: &mut [TieSupport]) -> Result<Instrumentation> {
        let settings = parts.instrumentation.unwrap_or_default();
        let mut sensors = Vec::new();
        for (i, b) in parts.bars.iter().enumerate() {
            self.bar(i, b, ties, &mut sensors)?;
        }
        for (i, c) in parts.circuits.iter().enumerate() {
            let key = |k: &str| format!("circuit[{i}].{k}");
            let name = self.sensor_name(&key("name"), c.name.as_deref())?;
            let g = self.required(&key("gauges_m"), c.gauges_m.as_ref())?;
            let [x1, x2] = g[..] else {
                return Err(self.invalid(
                    &key("gauges_m"),
                    format!("must hold two positions (got {})", g.len()),
                ));
            };
            for x in [x1, x2] {
                self.on_site(&key("gauges_m"), x, ties)?;
            }
            if x1 >= x2 {
                return Err(self.invalid(&key("gauges_m"), format!("must be increasing (got [{x1}, {x2}])")));
            }
            for side in self.rails(&key("rails"), c.rails.as_deref())? {
                self.add(
                    &key("name"),
                    &mut sensors,
                    &name,
                    side,
                    Measurand::ShearDifference { gauges: [x1, x2] },
                )?;
            }
        }
        for (i, a) in parts.accelerometers.iter().enumerate() {
            let key = |k: &str| format!("accelerometer[{i}].{k}");
            if a.height_m.is_some() {
                return Err(self.invalid(&key("height_m"), "applies only to foot gauges"));
            }
            let (name, x) = self.point(&key, a, ties)?;
            for side in self.rails(&key("rails"), a.rails.as_deref())? {
                self.add(
                    &key("name"),
                    &mut sensors,
                    &name,
                    side,
                    Measurand::Acceleration { x },
                )?;
            }
        }
        for (i, f) in parts.foot_gauges.iter().enumerate() {
            let key = |k: &str| format!("foot_gauge[{i}].{k}");
            let (name, x) = self.point(&key, f, ties)?;
            let height = self.num(&key("height_m"), f.height_m, Rule::Finite)?;
            for side in self.rails(&key("rails"), f.rails.as_deref())? {
                self.add(
                    &key("name"),
                    &mut sensors,
                    &name,
                    side,
                    Measurand::BendingStrain { x, height },
                )?;
            }
        }
        let per_span = self.elements(
            "instrumentation.elements_per_span",
            settings.elements_per_span,
            Some(INSTRUMENTED_ELEMENTS_PER_SPAN),
            1,
        )?;
        refine_spans(ties, &sensors, per_span);
        let load = self.num_or(
            "instrumentation.calibration_load_kn",
            settings.calibration_load_kn,
            CALIBRATION_LOAD_KN,
            Rule::Positive,
        )? * 1e3;
        let tolerance = self.num_or(
            "instrumentation.window_tolerance",
            settings.window_tolerance,
            WINDOW_TOLERANCE,
            Rule::Positive,
        )?;
        Ok(Instrumentation {
            sensors,
            chain: self.chain(parts.chain.unwrap_or_default())?,
            calibration: CalibrationSpec { load, tolerance },
        })
    }

    fn bar(&self, i: usize, b: &BarFile, ties: &[TieSupport], sensors: &mut Vec<Sensor>) -> Result<()> {
        let key = |k: &str| format!("bar[{i}].{k}");
        let name = self.sensor_name(&key("name"), b.name.as_deref())?;
        let cribs = ties.len() as i64 - 1;
        let first = self.required(&key("first_crib"), b.first_crib)?;
        if !(0..cribs).contains(&first) {
            return Err(self.invalid(
                &key("first_crib"),
                format!("must be a crib of the site, 0 to {} (got {first})", cribs - 1),
            ));
        }
        let count = self.count(&key("cribs"), b.cribs, Some(1), 1)? as i64;
        if first + count > cribs {
            return Err(self.invalid(
                &key("cribs"),
                format!(
                    "cribs {first} to {} run past the site's last crib ({})",
                    first + count - 1,
                    cribs - 1
                ),
            ));
        }
        let inset = self.num(&key("gauge_from_tie_m"), b.gauge_from_tie_m, Rule::Positive)?;
        let sides = self.rails(&key("rails"), b.rails.as_deref())?;
        for k in first..first + count {
            let (a, z) = (ties[k as usize].x, ties[k as usize + 1].x);
            if 2.0 * inset >= z - a {
                return Err(self.invalid(
                    &key("gauge_from_tie_m"),
                    format!(
                        "must be less than half crib {k}'s span ({} m), got {inset}",
                        (z - a) / 2.0
                    ),
                ));
            }
            let circuit = format!("{name}{}", k - first + 1);
            for &side in &sides {
                let gauges = [a + inset, z - inset];
                self.add(
                    &key("name"),
                    sensors,
                    &circuit,
                    side,
                    Measurand::ShearDifference { gauges },
                )?;
                if b.crib_accelerometers == Some(true) {
                    let x = 0.5 * (a + z);
                    self.add(
                        &key("name"),
                        sensors,
                        &format!("{circuit}_acc"),
                        side,
                        Measurand::Acceleration { x },
                    )?;
                }
            }
        }
        Ok(())
    }

    fn point(
        &self,
        key: &dyn Fn(&str) -> String,
        p: &PointSensorFile,
        ties: &[TieSupport],
    ) -> Result<(String, f64)> {
        let name = self.sensor_name(&key("name"), p.name.as_deref())?;
        let x = self.num(&key("x_m"), p.x_m, Rule::Finite)?;
        self.on_site(&key("x_m"), x, ties)?;
        Ok((name, x))
    }

    fn sensor_name(&self, key: &str, name: Option<&str>) -> Result<String> {
        let name = self.required(key, name)?;
        let mut chars = name.chars();
        let ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic())
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(self.invalid(
                key,
                format!(
                    "must be a letter then letters, digits or _ (it names a recorded field), got \"{name}\""
                ),
            ));
        }
        Ok(name.to_string())
    }

    fn rails(&self, key: &str, rails: Option<&[String]>) -> Result<Vec<Side>> {
        let Some(rails) = rails else {
            return Ok(Side::BOTH.to_vec());
        };
        if rails.is_empty() {
            return Err(self.invalid(key, "must name at least one rail"));
        }
        rails
            .iter()
            .map(|r| match r.as_str() {
                "left" => Ok(Side::Left),
                "right" => Ok(Side::Right),
                other => Err(self.invalid(key, format!("must list \"left\" or \"right\" (got \"{other}\")"))),
            })
            .collect()
    }

    fn on_site(&self, key: &str, x: f64, ties: &[TieSupport]) -> Result<()> {
        let (a, z) = (ties[0].x, ties[ties.len() - 1].x);
        if !(x.is_finite() && (a..=z).contains(&x)) {
            return Err(self.invalid(
                key,
                format!("{x} m lies outside the site's track, which runs from tie 0 at {a} m to the last tie at {z} m"),
            ));
        }
        Ok(())
    }

    fn add(
        &self,
        key: &str,
        sensors: &mut Vec<Sensor>,
        name: &str,
        side: Side,
        measurand: Measurand,
    ) -> Result<()> {
        if sensors.iter().any(|s| s.side == side && s.name == name) {
            return Err(self.invalid(
                key,
                format!("two sensors on the {} rail are named \"{name}\"", side.name()),
            ));
        }
        sensors.push(Sensor {
            name: name.to_string(),
            side,
            measurand,
        });
        Ok(())
    }

    fn chain(&self, c: ChainFile) -> Result<Chain> {
        use Rule::*;
        let rate = self.num_or(
            "chain.sample_rate_hz",
            c.sample_rate_hz,
            DEFAULT_SAMPLE_RATE_HZ,
            Positive,
        )?;
        let order = self.count(
            "chain.anti_alias_order",
            c.anti_alias_order,
            Some(DEFAULT_FILTER_ORDER),
            0,
        )?;
        let cutoff = self.num_or(
            "chain.anti_alias_cutoff_hz",
            c.anti_alias_cutoff_hz,
            0.4 * rate,
            Positive,
        )?;
        if order > 0 && cutoff >= rate / 2.0 {
            return Err(self.invalid(
                "chain.anti_alias_cutoff_hz",
                format!(
                    "must be below half the sample rate ({} Hz), got {cutoff}",
                    rate / 2.0
                ),
            ));
        }
        Ok(Chain {
            sample_rate: rate,
            anti_alias: (order > 0).then_some(Butterworth { order, cutoff }),
            seed: c.seed.unwrap_or(0),
            circuit: self.strain_stages("chain.circuit", c.circuit.unwrap_or_default())?,
            accelerometer: self.accelerometer_stages(c.accelerometer.unwrap_or_default())?,
            foot_gauge: self.strain_stages("chain.foot_gauge", c.foot_gauge.unwrap_or_default())?,
        })
    }

    /// A strain bridge: `V = V_exc GF b strain` (b: the bridge factor, 1/4
    /// per active arm of a quarter bridge; a Salient-style circuit's two
    /// +-45 degree gauge pairs, each reading gamma / 2, give b = 1/2).
    fn strain_stages(&self, section: &str, s: StagesFile) -> Result<Stages> {
        use Rule::*;
        let key = |k: &str| format!("{section}.{k}");
        if s.sensitivity_v_per_m_s2.is_some() {
            return Err(self.invalid(
                &key("sensitivity_v_per_m_s2"),
                "applies only to chain.accelerometer",
            ));
        }
        let transducer = match (s.excitation_v, s.gauge_factor, s.bridge_factor) {
            (None, None, None) => None,
            (e, g, b) => Some(
                self.num(&key("excitation_v"), e, Positive)?
                    * self.num(&key("gauge_factor"), g, Positive)?
                    * self.num(&key("bridge_factor"), b, Positive)?,
            ),
        };
        let offset = self.num_or(&key("temperature_change_k"), s.temperature_change_k, 0.0, Finite)?
            * self.num_or(
                &key("apparent_strain_per_k"),
                s.apparent_strain_per_k,
                0.0,
                Finite,
            )?;
        self.common_stages(section, &s, transducer, offset)
    }

    fn accelerometer_stages(&self, s: StagesFile) -> Result<Stages> {
        let section = "chain.accelerometer";
        for (k, v) in [
            ("excitation_v", s.excitation_v),
            ("gauge_factor", s.gauge_factor),
            ("bridge_factor", s.bridge_factor),
            ("temperature_change_k", s.temperature_change_k),
            ("apparent_strain_per_k", s.apparent_strain_per_k),
        ] {
            if v.is_some() {
                return Err(self.invalid(&format!("{section}.{k}"), "applies only to strain channels"));
            }
        }
        let key = "chain.accelerometer.sensitivity_v_per_m_s2";
        let transducer = match s.sensitivity_v_per_m_s2 {
            None => None,
            Some(v) => Some(self.check(key, v, Rule::Positive)?),
        };
        self.common_stages(section, &s, transducer, 0.0)
    }

    fn common_stages(
        &self,
        section: &str,
        s: &StagesFile,
        transducer: Option<f64>,
        offset: f64,
    ) -> Result<Stages> {
        use Rule::*;
        let key = |k: &str| format!("{section}.{k}");
        let adc = match (s.adc_range_v, s.adc_bits) {
            (None, None) => None,
            (range, bits) => {
                let range = self.num(&key("adc_range_v"), range, Positive)?;
                let bits = self.required(&key("adc_bits"), bits)?;
                if !(2..=32).contains(&bits) {
                    return Err(self.invalid(&key("adc_bits"), format!("must be from 2 to 32 (got {bits})")));
                }
                Some(Adc {
                    range,
                    bits: bits as u32,
                })
            }
        };
        Ok(Stages {
            offset,
            transducer,
            gain: self.num_or(&key("gain"), s.gain, 1.0, Positive)?,
            noise_rms: self.num_or(&key("noise_rms_v"), s.noise_rms_v, 0.0, NonNegative)?,
            adc,
        })
    }
}

/// Mesh every span that holds a sensor position with `per_span` elements.
fn refine_spans(ties: &mut [TieSupport], sensors: &[Sensor], per_span: usize) {
    let xs: Vec<f64> = ties.iter().map(|t| t.x).collect();
    for s in sensors {
        for x in s.positions() {
            if let Some(k) = xs.windows(2).position(|w| (w[0]..=w[1]).contains(&x)) {
                ties[k].span_elements = Some(per_span);
            }
        }
    }
}
