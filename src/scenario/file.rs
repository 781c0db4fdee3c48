//! Validation of the files a user writes (sites, consists): one error type
//! naming the file, the key and the rule broken, and a validator of one
//! file's values that builds those errors.

/// An input file (a site, a consist) that breaks a rule.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{file}: cannot read the file: {source}")]
    Read { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: key `{key}`: {rule}")]
    Invalid { file: String, key: String, rule: String },
}

/// " (line N, key `table.key`)" for a TOML error's span, if known: the
/// line the span starts on (counted from 1), and the dotted key that line
/// sets, when it is a `key = value` line.
pub(crate) fn location(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(span) = span else {
        return String::new();
    };
    let start = span.start.min(text.len());
    let line = text[..start].matches('\n').count() + 1;
    match dotted_key(text, line) {
        Some(key) => format!(" (line {line}, key `{key}`)"),
        None => format!(" (line {line})"),
    }
}

/// The dotted key that line `line` (from 1) of a TOML `text` sets: the
/// path of the table header above it and the key before its `=`.
fn dotted_key(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let (key, _) = lines.get(line.checked_sub(1)?)?.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('#') || key.starts_with('[') {
        return None;
    }
    let header = lines[..line - 1]
        .iter()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .rfind(|l| l.starts_with('['));
    let table = header.map(|h| h.trim_matches(|c| c == '[' || c == ']').trim());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_beyond_railway_practice_are_named_furthest_first() {
        let text = "[pad]\nstiffness_n_per_m = 2e11\n[ballast]\nstiffness_n_per_m = 4e7\n\
                    damping_n_s_per_m = 2e-3\n[[car]]\nmass_kg = [0.0, 1e6]\n";
        let found = outliers(text);
        let keys: Vec<&str> = found.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "car[0].mass_kg[1]",
                "ballast.damping_n_s_per_m",
                "pad.stiffness_n_per_m"
            ]
        );
    }

    #[test]
    fn the_shipped_sites_and_consists_lie_within_railway_practice() {
        for folder in ["sites", "consists"] {
            let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(folder);
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_some_and(|e| e == "toml") {
                    let text = std::fs::read_to_string(&path).unwrap();
                    assert_eq!(outliers(&text), [], "{}", path.display());
                }
            }
        }
    }

    #[test]
    fn a_span_is_located_on_its_own_line_with_its_dotted_key() {
        let text = "[site]\nname = \"x\"\n\n[track]   # the ties\ntie_count = \"twenty-one\"\n";
        let at = text.find("\"twenty-one\"").unwrap();
        assert_eq!(
            location(text, Some(at..at + 12)),
            " (line 5, key `track.tie_count`)"
        );
        // a span at the very start of a line is on that line, not the one before
        let at = text.find("tie_count").unwrap();
        assert_eq!(
            location(text, Some(at..at + 9)),
            " (line 5, key `track.tie_count`)"
        );
        let at = text.find("[track]").unwrap();
        assert_eq!(location(text, Some(at..at + 7)), " (line 4)");
    }
}

/// Plausible magnitudes of a number by its key's name or the unit the name
/// ends in, the first match winning: `(ending, least, most, what)`. The
/// bounds lie a decade or more beyond any railway value (engineering
/// judgement; the typical values are those of the thesis's Tables 3.1-4.2
/// and 6.1, and of the instrument makers' data named), so a value outside
/// them is a typing error, not a track or a train: it would give a singular
/// matrix, an overflow or a run that never ends. Zero passes where the
/// key's own rule allows it; the magnitude is checked.
pub(crate) const PLAUSIBLE: &[(&str, f64, f64, &str)] = &[
    (
        "wheel_diameter_m",
        0.1,
        3.0,
        "a wheel diameter (0.3-1.25 m, steam drivers up to 2.1 m)",
    ),
    (
        "shear_coefficient",
        0.05,
        1.5,
        "a Timoshenko shear coefficient (0.34 for the rail, Table 4.2; 0.845 for a tie, eq 3.4)",
    ),
    (
        "gauge_factor",
        0.5,
        200.0,
        "a strain gauge factor (foil gauges 2.0-2.2, semiconductor gauges up to 150)",
    ),
    (
        "bridge_factor",
        0.1,
        10.0,
        "a bridge factor (active arms: 1 quarter, 2 half, 4 full bridge; 2.6 for a shear bridge)",
    ),
    (
        "gain",
        1e-3,
        1e7,
        "an amplifier gain (1-10000 for strain bridges)",
    ),
    (
        "window_tolerance",
        1e-4,
        1.0,
        "a relative tolerance (a share of the static load)",
    ),
    (
        "_n_per_m1_5",
        1e10,
        1e12,
        "a Hertz constant (Table 4.2: 1.15e11 N/m^1.5; steel wheels on steel rails 0.8-1.2e11)",
    ),
    (
        "_v_per_m_s2",
        1e-7,
        1.0,
        "an accelerometer sensitivity (1-100 mV/g: 1e-4-1e-2 V per m/s^2)",
    ),
    (
        "_v",
        1e-9,
        1e3,
        "a voltage (bridge excitations 2-10 V, converter ranges 1-10 V)",
    ),
    (
        "_deg",
        1e-9,
        3600.0,
        "an angle (a phase round a wheel: 0-360 deg)",
    ),
    (
        "_n_per_m2",
        1e3,
        1e12,
        "a foundation modulus (Table 6.1: 1e7-1e8 N/m^2)",
    ),
    ("_n_s_per_m2", 1e-3, 1e9, "a distributed damping"),
    (
        "_n_s_per_m",
        1e-3,
        1e9,
        "a damping (pads, ballast: 1e4-1e5 N s/m)",
    ),
    ("_n_m_per_rad", 1e-3, 1e12, "a rotational stiffness"),
    (
        "_n_per_m",
        1e2,
        1e12,
        "a stiffness (pads and ballast 1e7-1e9, suspensions 1e5-1e7 N/m)",
    ),
    (
        "_kg_per_m3",
        10.0,
        1e5,
        "a density (wood 700-1000, concrete 2400, steel 7850 kg/m^3)",
    ),
    ("_kg_per_m", 1e-2, 1e4, "a mass per length (rails 50-70 kg/m)"),
    ("_kg_m2", 1e-6, 1e7, "a moment of inertia"),
    (
        "_kg",
        1e-3,
        1e6,
        "a mass (wheelsets 1000-2000 kg, cars up to 1.3e5 kg)",
    ),
    (
        "_pa",
        1e5,
        1e13,
        "a modulus (steel 2.1e11, concrete 3e10, wood 1e10 Pa)",
    ),
    ("_m4", 1e-12, 1.0, "a second moment of area (rails 2-4e-5 m^4)"),
    ("_m2", 1e-8, 100.0, "an area"),
    ("_hz", 1e-3, 1e7, "a frequency or rate"),
    ("_mm", 1e-6, 1e3, "a length in mm"),
    ("_m", 1e-7, 1e5, "a length or position (100 km at most)"),
    ("_kn", 1e-6, 1e5, "a force in kN"),
    ("_n", 1e-6, 1e9, "a force"),
    ("_k", 1e-6, 300.0, "a temperature difference"),
    ("_s", 1e-9, 1e5, "a time"),
];

/// The plausible range of key `key` ([`PLAUSIBLE`]), if its unit is known.
pub(crate) fn plausible_range(key: &str) -> Option<(f64, f64, &'static str)> {
    let name = key.rsplit('.').next().unwrap_or(key);
    let name = name.split('[').next().unwrap_or(name);
    PLAUSIBLE
        .iter()
        .find(|(suffix, ..)| name.ends_with(suffix))
        .map(|&(_, lo, hi, what)| (lo, hi, what))
}

/// Why `v` is out of the plausible range of `key`, if it is.
pub fn implausible(key: &str, v: f64) -> Option<String> {
    let (lo, hi, what) = plausible_range(key)?;
    let m = v.abs();
    (m != 0.0 && !(lo..=hi).contains(&m))
        .then(|| format!("{v:e} is out of the plausible range of {what}: a magnitude from {lo:e} to {hi:e}"))
}

/// The numbers of a TOML document beyond railway practice: those in the
/// outer decade of their plausible range (the decade [`PLAUSIBLE`] leaves
/// beyond any railway value), the furthest in first, with their dotted
/// keys. What a run that fails numerically names as the likely cause. The
/// narrow ranges (under three decades: the ratios, the diameters) are
/// bounds of practice themselves and name no outliers.
pub fn outliers(text: &str) -> Vec<(String, f64)> {
    let mut found = Vec::new();
    if let Ok(table) = text.parse::<toml::Table>() {
        collect_outliers("", &toml::Value::Table(table), &mut found);
    }
    found.sort_by(|a, b| b.2.total_cmp(&a.2));
    found.into_iter().map(|(key, v, _)| (key, v)).collect()
}

/// [`outliers`] of the document `text` as a message names them:
/// "FILE: `KEY` = VALUE".
pub fn named_outliers<'a>(file: &'a str, text: &str) -> impl Iterator<Item = String> + 'a {
    outliers(text)
        .into_iter()
        .map(move |(key, v)| format!("{file}: `{key}` = {v:e}"))
}

/// Add the outliers under `value` (at dotted key `key`) to `found`, each
/// with how many decades into the outer decade it lies.
fn collect_outliers(key: &str, value: &toml::Value, found: &mut Vec<(String, f64, f64)>) {
    let join = |k: &str| {
        if key.is_empty() {
            k.to_string()
        } else {
            format!("{key}.{k}")
        }
    };
    match value {
        toml::Value::Table(t) => t.iter().for_each(|(k, v)| collect_outliers(&join(k), v, found)),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, v)| collect_outliers(&format!("{key}[{i}]"), v, found)),
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            let v = value
                .as_float()
                .unwrap_or_else(|| value.as_integer().unwrap_or(0) as f64);
            let (m, Some((lo, hi, _))) = (v.abs(), plausible_range(key)) else {
                return;
            };
            if hi / lo < 1e3 {
                return; // a narrow range (a ratio, a diameter) has no outer decade
            }
            let depth = (m / (hi / 10.0)).log10().max((lo * 10.0 / m).log10());
            if m != 0.0 && depth > 0.0 {
                found.push((key.to_string(), v, depth));
            }
        }
        _ => {}
    }
}

/// The rule a number must obey.
#[derive(Clone, Copy)]
pub(crate) enum Rule {
    Positive,
    NonNegative,
    Finite,
}

/// Checks values of one file, naming the file and key in its errors.
pub(crate) struct Validator<'a> {
    pub(crate) file: &'a str,
}

type Result<T, E = FileError> = std::result::Result<T, E>;

impl Validator<'_> {
    pub(crate) fn invalid(&self, key: &str, rule: impl Into<String>) -> FileError {
        FileError::Invalid {
            file: self.file.to_string(),
            key: key.to_string(),
            rule: rule.into(),
        }
    }

    pub(crate) fn required<T>(&self, key: &str, v: Option<T>) -> Result<T> {
        v.ok_or_else(|| self.invalid(key, "missing (required)"))
    }

    pub(crate) fn check(&self, key: &str, v: f64, rule: Rule) -> Result<f64> {
        let ok = v.is_finite()
            && match rule {
                Rule::Positive => v > 0.0,
                Rule::NonNegative => v >= 0.0,
                Rule::Finite => true,
            };
        if ok {
            return match implausible(key, v) {
                Some(why) => Err(self.invalid(key, why)),
                None => Ok(v),
            };
        }
        let text = match rule {
            Rule::Positive => "must be a finite number > 0",
            Rule::NonNegative => "must be a finite number >= 0",
            Rule::Finite => "must be a finite number",
        };
        Err(self.invalid(key, format!("{text} (got {v})")))
    }

    pub(crate) fn num(&self, key: &str, v: Option<f64>, rule: Rule) -> Result<f64> {
        self.check(key, self.required(key, v)?, rule)
    }

    pub(crate) fn num_or(&self, key: &str, v: Option<f64>, default: f64, rule: Rule) -> Result<f64> {
        self.check(key, v.unwrap_or(default), rule)
    }

    pub(crate) fn count(&self, key: &str, v: Option<i64>, default: Option<i64>, min: i64) -> Result<usize> {
        let n = match v.or(default) {
            Some(n) => n,
            None => return Err(self.invalid(key, "missing (required)")),
        };
        if n < min {
            return Err(self.invalid(key, format!("must be an integer >= {min} (got {n})")));
        }
        Ok(n as usize)
    }

    /// A count of beam elements: [`Validator::count`], at most
    /// [`crate::scenario::defaults::MAX_ELEMENTS`].
    pub(crate) fn elements(
        &self,
        key: &str,
        v: Option<i64>,
        default: Option<i64>,
        min: i64,
    ) -> Result<usize> {
        let n = self.count(key, v, default, min)?;
        let most = crate::scenario::defaults::MAX_ELEMENTS;
        if n > most {
            return Err(self.invalid(
                key,
                format!("{n} elements, more than the limit of {most}: beam theory ends far above that"),
            ));
        }
        Ok(n)
    }

    pub(crate) fn choice<'s>(
        &self,
        key: &str,
        v: Option<&'s str>,
        default: Option<&'s str>,
        allowed: &[&str],
    ) -> Result<&'s str> {
        let s = self.required(key, v.or(default))?;
        if allowed.contains(&s) {
            Ok(s)
        } else {
            Err(self.invalid(key, format!("must be one of {allowed:?} (got \"{s}\")")))
        }
    }
}
