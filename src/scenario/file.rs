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

/// Plausible magnitudes of a number by the unit its key's name ends in,
/// the first match winning: `(suffix, least, most, what)`. The bounds lie a
/// decade or more beyond any railway value (engineering judgement; the
/// typical values are those of the thesis's Tables 3.1-4.2 and 6.1), so a
/// value outside them is a typing error, not a track or a train: it would
/// give a singular matrix, an overflow or a run that never ends. Zero
/// passes where the key's own rule allows it; the magnitude is checked.
pub(crate) const PLAUSIBLE: &[(&str, f64, f64, &str)] = &[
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
pub(crate) fn implausible(key: &str, v: f64) -> Option<String> {
    let (lo, hi, what) = plausible_range(key)?;
    let m = v.abs();
    (m != 0.0 && !(lo..=hi).contains(&m))
        .then(|| format!("{v:e} is out of the plausible range of {what}: a magnitude from {lo:e} to {hi:e}"))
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
