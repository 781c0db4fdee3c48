//! The detector's configuration: its signal-processing settings and its
//! alarm rules, from TOML (`config/default.toml` is built in, with the
//! sources of its North American defaults).
//!
//! A rule raises its alarm level on a wheel whose measure reaches the
//! threshold: `measure >= threshold`.

use serde::Deserialize;

/// Newtons per kip (1 kip = 1000 lbf = 4448.222 N).
pub const N_PER_KIP: f64 = 4448.221615;

/// The built-in configuration file.
pub const DEFAULT_TOML: &str = include_str!("../config/default.toml");

/// The plausible range of each setting and threshold, in the file's unit:
/// `(key, least, most, what)`. The bounds lie a decade or more beyond the
/// values a detector is set to (engineering judgement, from the sources in
/// `config/default.toml`), so a value outside them is a typing error.
const PLAUSIBLE: &[(&str, f64, f64, &str)] = &[
    (
        "passage_on_kn",
        0.1,
        2000.0,
        "a wheel load (empty cars 23-31 kN a wheel, impacts up to about 700 kN)",
    ),
    ("passage_off_kn", 0.05, 2000.0, "a wheel load"),
    (
        "min_passage_ms",
        0.01,
        1000.0,
        "a wheel's time in a crib (11 ms at 88.5 km/h, 1 s at 1 km/h)",
    ),
    (
        "max_flight_ms",
        0.01,
        100.0,
        "a flatted wheel's flight off the rail (about 1 ms; the next wheel is 18 ms behind at 300 km/h)",
    ),
    (
        "spike_threshold_kn",
        1.0,
        1e5,
        "a jump between samples (impacts stand up to 209 kN off their neighbours)",
    ),
    ("window_share", 0.01, 1.0, "a share of the gauge spacing"),
    (
        "wheel_diameter_m",
        0.1,
        3.0,
        "a wheel diameter (0.3-1.25 m, steam drivers up to 2.1 m)",
    ),
    (
        "car_truck_gap_min_m",
        0.1,
        100.0,
        "a distance between trucks (2-16 m; cars are under 30 m long)",
    ),
    (
        "match_tolerance_m",
        1e-3,
        10.0,
        "a distance along the site (cribs 0.6 m apart)",
    ),
    (
        "accel_half_window_m",
        1e-3,
        10.0,
        "a distance along the site (cribs 0.6 m apart)",
    ),
    (
        "inertia_compensation_kg_per_m",
        5.0,
        200.0,
        "a rail's mass per length (136 RE 67.6 kg/m, UIC 60 60.2 kg/m), or 0 for off",
    ),
    (
        "threshold_kn",
        0.1,
        1e4,
        "a wheel load (alarms at 290-400 kN, 65-90 kips)",
    ),
    (
        "threshold_kips",
        0.02,
        2000.0,
        "a wheel load (alarms at 65-90 kips)",
    ),
    ("threshold", 1e-3, 1e3, "a ratio of peak to average (alarms at 3)"),
    (
        "threshold_m_s2",
        1e-3,
        1e7,
        "a rail acceleration (impacts reach about 1e4 m/s^2)",
    ),
];

/// Why `value` (in the file's unit) is out of the plausible range of `key`,
/// if it is.
fn implausible(key: &str, value: f64) -> Option<String> {
    let &(_, lo, hi, what) = PLAUSIBLE.iter().find(|(k, ..)| *k == key)?;
    (!(lo..=hi).contains(&value))
        .then(|| format!("{value:e} is out of the plausible range of {what}: from {lo:e} to {hi:e}"))
}

/// A bad configuration: the file, the key and the rule it breaks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: key `{key}`: {rule}")]
pub struct ConfigError {
    pub file: String,
    pub key: String,
    pub rule: String,
}

/// What a rule measures on a wheel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Measure {
    Maximum,
    Dynamic,
    Ratio,
    Average,
    Acceleration,
}

impl Measure {
    fn parse(s: &str) -> Option<Measure> {
        Some(match s {
            "maximum" => Measure::Maximum,
            "dynamic" => Measure::Dynamic,
            "ratio" => Measure::Ratio,
            "average" => Measure::Average,
            "acceleration" => Measure::Acceleration,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Measure::Maximum => "maximum",
            Measure::Dynamic => "dynamic",
            Measure::Ratio => "ratio",
            Measure::Average => "average",
            Measure::Acceleration => "acceleration",
        }
    }

    /// Whether the threshold is a force (kN or kips in the file, N here).
    pub fn is_force(self) -> bool {
        matches!(self, Measure::Maximum | Measure::Dynamic | Measure::Average)
    }
}

/// An alarm rule: the level it raises when `measure >= threshold` (SI:
/// N, m/s^2, or a ratio).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Rule {
    pub level: String,
    pub measure: Measure,
    pub threshold: f64,
}

/// The detector's settings, SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    pub passage_on_n: f64,
    pub passage_off_n: f64,
    pub min_passage_s: f64,
    pub max_flight_s: f64,
    pub spike_threshold_n: f64,
    pub window_share: f64,
    pub wheel_diameter_m: f64,
    pub car_truck_gap_min_m: f64,
    pub match_tolerance_m: f64,
    pub accel_half_window_m: f64,
    /// The rail's mass per length for the inertia-compensated load
    /// ([`crate::signal::LoadSignal::compensated`]); 0: off.
    pub inertia_compensation_kg_per_m: f64,
    pub rules: Vec<Rule>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    detector: Option<DetectorFile>,
    rule: Option<Vec<RuleFile>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct DetectorFile {
    passage_on_kn: Option<f64>,
    passage_off_kn: Option<f64>,
    min_passage_ms: Option<f64>,
    max_flight_ms: Option<f64>,
    spike_threshold_kn: Option<f64>,
    window_share: Option<f64>,
    wheel_diameter_m: Option<f64>,
    car_truck_gap_min_m: Option<f64>,
    match_tolerance_m: Option<f64>,
    accel_half_window_m: Option<f64>,
    inertia_compensation_kg_per_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleFile {
    level: Option<String>,
    measure: Option<String>,
    threshold_kn: Option<f64>,
    threshold_kips: Option<f64>,
    threshold: Option<f64>,
    threshold_m_s2: Option<f64>,
}

impl Default for Config {
    fn default() -> Self {
        Config::parse("config/default.toml", DEFAULT_TOML, None).expect("the built-in configuration is valid")
    }
}

impl Config {
    /// The configuration of `text` (named `file` in errors): the built-in
    /// settings with the file's keys in their place; the file's rules, if
    /// it has a `[[rule]]`, replace the built-in ones.
    pub fn from_toml(file: &str, text: &str) -> Result<Config, ConfigError> {
        Config::parse(file, text, Some(&Config::default()))
    }

    /// `text` over `base`; with no base every key is required.
    fn parse(file: &str, text: &str, base: Option<&Config>) -> Result<Config, ConfigError> {
        let err = |key: &str, rule: String| ConfigError {
            file: file.to_string(),
            key: key.to_string(),
            rule,
        };
        let raw: ConfigFile = toml::from_str(text).map_err(|e| {
            let key = e
                .span()
                .map_or(String::new(), |s| text[s].chars().take(40).collect());
            err(&key, e.message().to_string())
        })?;
        let d = raw.detector.unwrap_or_default();
        let pick =
            |key: &str, v: Option<f64>, fallback: Option<f64>, scale: f64| -> Result<f64, ConfigError> {
                let v = match (v, fallback) {
                    (Some(v), _) => v * scale,
                    (None, Some(f)) => f,
                    (None, None) => return Err(err(&format!("detector.{key}"), "is required".into())),
                };
                if !(v.is_finite() && v > 0.0) {
                    return Err(err(
                        &format!("detector.{key}"),
                        format!("must be positive (got {})", v / scale),
                    ));
                }
                match implausible(key, v / scale) {
                    Some(why) => Err(err(&format!("detector.{key}"), why)),
                    None => Ok(v),
                }
            };
        // a setting: the file's key (times its unit's scale) or the base's
        macro_rules! setting {
            ($key:ident, $field:ident, $scale:expr) => {
                pick(stringify!($key), d.$key, base.map(|b| b.$field), $scale)?
            };
        }
        let mut config = Config {
            passage_on_n: setting!(passage_on_kn, passage_on_n, 1e3),
            passage_off_n: setting!(passage_off_kn, passage_off_n, 1e3),
            min_passage_s: setting!(min_passage_ms, min_passage_s, 1e-3),
            max_flight_s: setting!(max_flight_ms, max_flight_s, 1e-3),
            spike_threshold_n: setting!(spike_threshold_kn, spike_threshold_n, 1e3),
            window_share: setting!(window_share, window_share, 1.0),
            wheel_diameter_m: setting!(wheel_diameter_m, wheel_diameter_m, 1.0),
            car_truck_gap_min_m: setting!(car_truck_gap_min_m, car_truck_gap_min_m, 1.0),
            match_tolerance_m: setting!(match_tolerance_m, match_tolerance_m, 1.0),
            accel_half_window_m: setting!(accel_half_window_m, accel_half_window_m, 1.0),
            // 0 turns the compensation off, and is no typing error
            inertia_compensation_kg_per_m: match (d.inertia_compensation_kg_per_m, base) {
                (Some(0.0), _) => 0.0,
                (None, Some(b)) => b.inertia_compensation_kg_per_m,
                (m, _) => pick("inertia_compensation_kg_per_m", m, None, 1.0)?,
            },
            rules: base.map(|b| b.rules.clone()).unwrap_or_default(),
        };
        if config.passage_off_n >= config.passage_on_n {
            return Err(err(
                "detector.passage_off_kn",
                format!(
                    "must be below passage_on_kn ({} kN) for hysteresis",
                    config.passage_on_n / 1e3
                ),
            ));
        }
        if config.window_share > 1.0 {
            return Err(err("detector.window_share", "must be at most 1".into()));
        }
        if let Some(rules) = raw.rule {
            config.rules = rules
                .into_iter()
                .enumerate()
                .map(|(i, r)| rule(&|k, m| err(&format!("rule[{i}].{k}"), m), r))
                .collect::<Result<_, _>>()?;
        }
        let mut levels = std::collections::BTreeSet::new();
        for (i, r) in config.rules.iter().enumerate() {
            if !levels.insert(r.level.clone()) {
                return Err(err(
                    &format!("rule[{i}].level"),
                    format!("\"{}\" is named twice", r.level),
                ));
            }
        }
        Ok(config)
    }
}

/// A rule of the file, its threshold in SI.
fn rule(err: &dyn Fn(&str, String) -> ConfigError, r: RuleFile) -> Result<Rule, ConfigError> {
    let level = r.level.ok_or_else(|| err("level", "is required".into()))?;
    if level.trim().is_empty() {
        return Err(err("level", "must not be empty".into()));
    }
    let name = r.measure.ok_or_else(|| err("measure", "is required".into()))?;
    let measure = Measure::parse(&name).ok_or_else(|| {
        err(
            "measure",
            format!("\"{name}\" is not one of maximum, dynamic, ratio, average, acceleration"),
        )
    })?;
    let given: Vec<(&str, f64, f64)> = [
        ("threshold_kn", r.threshold_kn, 1e3),
        ("threshold_kips", r.threshold_kips, N_PER_KIP),
        ("threshold", r.threshold, 1.0),
        ("threshold_m_s2", r.threshold_m_s2, 1.0),
    ]
    .into_iter()
    .filter_map(|(k, v, s)| v.map(|v| (k, v, s)))
    .collect();
    let allowed: &[&str] = match measure {
        Measure::Ratio => &["threshold"],
        Measure::Acceleration => &["threshold_m_s2"],
        _ => &["threshold_kn", "threshold_kips"],
    };
    let [(key, value, scale)] = given[..] else {
        return Err(err(
            allowed[0],
            format!(
                "a {} rule needs exactly one of {} (got {})",
                measure.name(),
                allowed.join(", "),
                given.len()
            ),
        ));
    };
    if !allowed.contains(&key) {
        return Err(err(
            key,
            format!(
                "does not fit a {} rule: give {}",
                measure.name(),
                allowed.join(" or ")
            ),
        ));
    }
    if !(value.is_finite() && value > 0.0) {
        return Err(err(key, format!("must be positive (got {value})")));
    }
    if let Some(why) = implausible(key, value) {
        return Err(err(key, why));
    }
    Ok(Rule {
        level,
        measure,
        threshold: value * scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_north_american_practice() {
        let c = Config::default();
        let levels: Vec<(&str, f64)> = c.rules.iter().map(|r| (r.level.as_str(), r.threshold)).collect();
        assert_eq!(levels.len(), 4);
        assert!(
            (levels[0].1 - 400.34e3).abs() < 10.0,
            "90 kips is 400.3 kN: {levels:?}"
        );
        assert!((levels[1].1 - 80.0 * N_PER_KIP).abs() < 1e-6);
        assert!((levels[2].1 - 65.0 * N_PER_KIP).abs() < 1e-6);
        assert_eq!((c.rules[3].measure, c.rules[3].threshold), (Measure::Ratio, 3.0));
        assert_eq!(c.passage_on_n, 15e3);
    }

    #[test]
    fn a_file_overrides_keys_and_replaces_the_rules() {
        let c = Config::from_toml(
            "mine.toml",
            "[detector]\npassage_on_kn = 20\n[[rule]]\nlevel = \"hot\"\nmeasure = \"acceleration\"\nthreshold_m_s2 = 500\n",
        )
        .unwrap();
        assert_eq!(c.passage_on_n, 20e3);
        assert_eq!(c.passage_off_n, 7.5e3);
        assert_eq!(c.rules.len(), 1);
        assert_eq!(c.rules[0].threshold, 500.0);
    }

    #[test]
    fn bad_files_name_the_key_and_the_rule() {
        let e = |t: &str| Config::from_toml("mine.toml", t).unwrap_err().to_string();
        assert_eq!(
            e("[[rule]]\nlevel = \"x\"\nmeasure = \"ratio\"\nthreshold_kn = 3\n"),
            "mine.toml: key `rule[0].threshold_kn`: does not fit a ratio rule: give threshold"
        );
        assert_eq!(
            e("[[rule]]\nlevel = \"x\"\nmeasure = \"peak\"\nthreshold_kn = 3\n"),
            "mine.toml: key `rule[0].measure`: \"peak\" is not one of maximum, dynamic, ratio, average, acceleration"
        );
        assert_eq!(
            e("[detector]\npassage_off_kn = 30\n"),
            "mine.toml: key `detector.passage_off_kn`: must be below passage_on_kn (15 kN) for hysteresis"
        );
        assert_eq!(
            e("[[rule]]\nlevel = \"x\"\nmeasure = \"maximum\"\nthreshold_kn = 3\nthreshold_kips = 1\n"),
            "mine.toml: key `rule[0].threshold_kn`: a maximum rule needs exactly one of threshold_kn, threshold_kips (got 2)"
        );
        assert_eq!(
            e(
                "[[rule]]\nlevel = \"x\"\nmeasure = \"maximum\"\nthreshold_kn = 3\n[[rule]]\nlevel = \"x\"\nmeasure = \"dynamic\"\nthreshold_kn = 3\n"
            ),
            "mine.toml: key `rule[1].level`: \"x\" is named twice"
        );
        assert!(
            e("[detector]\nwheel_diameter = 1\n").starts_with("mine.toml: key `wheel_diameter"),
            "{}",
            e("[detector]\nwheel_diameter = 1\n")
        );
        assert_eq!(
            e("[detector]\nmin_passage_ms = 1e300\n"),
            "mine.toml: key `detector.min_passage_ms`: 1e300 is out of the plausible range of a wheel's time in a crib (11 ms at 88.5 km/h, 1 s at 1 km/h): from 1e-2 to 1e3"
        );
        assert!(
            e("[[rule]]\nlevel = \"x\"\nmeasure = \"maximum\"\nthreshold_kips = 1e300\n").starts_with(
                "mine.toml: key `rule[0].threshold_kips`: 1e300 is out of the plausible range of a wheel load"
            )
        );
        for (key, value) in PLAUSIBLE.iter().map(|&(k, lo, hi, _)| (k, (lo * hi).sqrt())) {
            assert!(implausible(key, value).is_none(), "{key} = {value}");
        }
        assert_eq!(
            e("[detector]\nwheel_diameter_m = -1\n"),
            "mine.toml: key `detector.wheel_diameter_m`: must be positive (got -1)"
        );
        assert!(
            e("[detector]\ninertia_compensation_kg_per_m = 1\n")
                .contains("out of the plausible range of a rail's mass per length")
        );
        assert!(
            e("[detector]\ninertia_compensation_kg_per_m = -60\n").contains("must be positive (got -60)")
        );
        let off = Config::from_toml("mine.toml", "[detector]\ninertia_compensation_kg_per_m = 0\n");
        assert_eq!(off.unwrap().inertia_compensation_kg_per_m, 0.0);
    }
}
