//! Wheel tread profile files: a circumferential radius deviation against
//! angle, as a profilometer measures it (Dong 1994, section 4.2, Fig 4.14).
//!
//! ```text
//! # wildtwin wheel profile
//! # diameter_m: 0.9144
//! # source: measured, Salient profilometer, wheel L12      (or: synthetic ...)
//! angle_deg,radius_deviation_mm
//! 0.0,0.000
//! 0.5,-0.012
//! ...
//! ```
//!
//! Comment lines start with `#`; `# key: value` comments carry metadata, of
//! which `diameter_m` is required. The column header is required. Angles are
//! in degrees, increasing, within `[0, 360)`, with no gap wider than
//! [`MAX_ANGLE_GAP_DEG`] (the wrap from the last back to the first included);
//! the deviation is in millimetres, negative where the tread is below the
//! nominal circle (a flat), positive where material stands proud (built-up
//! tread, which the contact sees as a negative depth), at most
//! [`MAX_DEVIATION_MM`] either way. The diameter is a wheel's (0.1-3 m).

pub use crate::model::treads::{MAX_DEVIATION_MM, Tread, TreadParams};

use crate::model::irregularity::WheelProfile;
use std::f64::consts::PI;
use std::path::Path;

/// Widest gap between successive samples a profile may have (degrees).
pub const MAX_ANGLE_GAP_DEG: f64 = 2.0;

/// The column header a profile file must carry.
pub const HEADER: &str = "angle_deg,radius_deviation_mm";

/// A profile file that breaks a rule.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("{file}: cannot read the file: {source}")]
    Read { file: String, source: std::io::Error },
    #[error("{file}: line {line}: {rule}")]
    Invalid { file: String, line: usize, rule: String },
}

/// A parsed profile file.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileFile {
    pub diameter: f64,
    pub source: String,
    pub profile: WheelProfile,
}

/// Read a profile file.
pub fn load(path: &Path) -> Result<ProfileFile, ProfileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Read {
        file: file.clone(),
        source,
    })?;
    parse(&text, &file)
}

/// Parse profile text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<ProfileFile, ProfileError> {
    let bad = |line: usize, rule: String| ProfileError::Invalid {
        file: file.to_string(),
        line,
        rule,
    };
    let (mut diameter, mut source, mut header_seen) = (None, String::new(), false);
    let (mut angles, mut depths) = (Vec::new(), Vec::new());
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            if let Some((key, value)) = comment.split_once(':') {
                match key.trim() {
                    "diameter_m" => {
                        let d: f64 = value
                            .trim()
                            .parse()
                            .map_err(|_| bad(n, format!("diameter_m `{}` is not a number", value.trim())))?;
                        if !(d.is_finite() && d > 0.0) {
                            return Err(bad(
                                n,
                                format!("diameter_m must be a finite number > 0 (got {d})"),
                            ));
                        }
                        if let Some(why) = crate::scenario::file::implausible("wheel_diameter_m", d) {
                            return Err(bad(n, format!("diameter_m: {why}")));
                        }
                        diameter = Some(d);
                    }
                    "source" => source = value.trim().to_string(),
                    _ => {}
                }
            }
            continue;
        }
        if !header_seen {
            if line != HEADER {
                return Err(bad(
                    n,
                    format!("expected the column header `{HEADER}`, found `{line}`"),
                ));
            }
            header_seen = true;
            continue;
        }
        let (a, d) = line
            .split_once(',')
            .ok_or_else(|| bad(n, "expected two comma-separated numbers".into()))?;
        let parse_num = |s: &str, what: &str| -> Result<f64, ProfileError> {
            let v: f64 = s
                .trim()
                .parse()
                .map_err(|_| bad(n, format!("{what} `{}` is not a number", s.trim())))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad(n, format!("{what} must be finite")))
            }
        };
        let angle = parse_num(a, "angle_deg")?;
        let deviation = parse_num(d, "radius_deviation_mm")?;
        if deviation.abs() > MAX_DEVIATION_MM {
            return Err(bad(
                n,
                format!(
                    "radius_deviation_mm must be within +-{MAX_DEVIATION_MM} mm, about a worn wheel's rim (got {deviation:e})"
                ),
            ));
        }
        if !(0.0..360.0).contains(&angle) {
            return Err(bad(n, format!("angle_deg must lie in [0, 360) (got {angle})")));
        }
        if let Some(&prev) = angles.last() {
            let prev_deg = prev * 180.0 / PI;
            if angle <= prev_deg {
                return Err(bad(
                    n,
                    format!("angles must increase (previous {prev_deg}, got {angle})"),
                ));
            }
            if angle - prev_deg > MAX_ANGLE_GAP_DEG {
                return Err(bad(
                    n,
                    format!("gap in angle from {prev_deg} to {angle} degrees exceeds {MAX_ANGLE_GAP_DEG}"),
                ));
            }
        }
        angles.push(angle * PI / 180.0);
        depths.push(-deviation / 1000.0);
    }
    let end = text.lines().count();
    let diameter = diameter.ok_or_else(|| bad(1, "missing the `# diameter_m: ...` comment".into()))?;
    if angles.len() < 2 {
        return Err(bad(end, "a profile needs at least 2 samples".into()));
    }
    let wrap = (angles[0] + 2.0 * PI - angles[angles.len() - 1]) * 180.0 / PI;
    if wrap > MAX_ANGLE_GAP_DEG {
        return Err(bad(
            end,
            format!(
                "gap in angle of {wrap:.3} degrees from the last sample round to the first exceeds {MAX_ANGLE_GAP_DEG}"
            ),
        ));
    }
    Ok(ProfileFile {
        diameter,
        source,
        profile: WheelProfile { angles, depths },
    })
}

/// Profile text for `depth_m(angle_rad)` sampled every `step_deg`, with
/// the header and metadata of the format above.
pub fn write(diameter: f64, source: &str, step_deg: f64, depth_m: impl Fn(f64) -> f64) -> String {
    let mut out =
        format!("# wildtwin wheel profile\n# diameter_m: {diameter}\n# source: {source}\n{HEADER}\n");
    let n = (360.0 / step_deg).round() as usize;
    for i in 0..n {
        let a = i as f64 * 360.0 / n as f64;
        let deviation = -depth_m(a * PI / 180.0) * 1000.0 + 0.0; // + 0.0: no "-0"
        out += &format!("{a:.4},{deviation:.6}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_profiles_read_back() {
        let text = write(
            0.9144,
            "synthetic test",
            0.5,
            |a| if a < 0.1 { 1e-3 } else { 0.0 },
        );
        let p = parse(&text, "w.csv").unwrap();
        assert_eq!(p.diameter, 0.9144);
        assert_eq!(p.source, "synthetic test");
        assert_eq!(p.profile.angles.len(), 720);
        assert!((p.profile.depth(0.05) - 1e-3).abs() < 1e-9);
    }

    #[test]
    fn a_gap_in_angle_is_refused_with_its_line() {
        let text = "# diameter_m: 0.9\nangle_deg,radius_deviation_mm\n0,0\n1,0\n5,0\n";
        let e = parse(text, "g.csv").unwrap_err().to_string();
        assert_eq!(e, "g.csv: line 5: gap in angle from 1 to 5 degrees exceeds 2");
        let text = "# diameter_m: 0.9\nangle_deg,radius_deviation_mm\n0,0\n1,0\n2,0\n";
        let e = parse(text, "w.csv").unwrap_err().to_string();
        assert!(
            e.contains("gap in angle of 358.000 degrees from the last sample round to the first"),
            "{e}"
        );
    }

    #[test]
    fn deviations_deeper_than_a_rim_and_implausible_diameters_are_refused() {
        let profile = |diameter: &str, deviation: &str| {
            let text = format!("# diameter_m: {diameter}\n{HEADER}\n0,0\n1,{deviation}\n2,0\n");
            let text = text + &(3..360).map(|a| format!("{a},0\n")).collect::<String>();
            parse(&text, "p.csv").map(|_| ()).map_err(|e| e.to_string())
        };
        assert_eq!(profile("0.9144", "-24.9"), Ok(()));
        assert_eq!(
            profile("0.9144", "-500"),
            Err("p.csv: line 4: radius_deviation_mm must be within +-25 mm, about a worn wheel's rim (got -5e2)".into())
        );
        assert!(
            profile("0.9144", "1e300")
                .unwrap_err()
                .contains("line 4: radius_deviation_mm must be within")
        );
        assert!(
            profile("914.4", "0")
                .unwrap_err()
                .contains("line 1: diameter_m: 9.144e2 is out of the plausible range of a wheel diameter"),
            "{:?}",
            profile("914.4", "0")
        );
    }

    #[test]
    fn missing_diameter_and_bad_numbers_are_named() {
        let e = parse("angle_deg,radius_deviation_mm\n0,0\n", "d.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "d.csv: line 1: missing the `# diameter_m: ...` comment");
        let e = parse("# diameter_m: 0.9\nangle_deg,radius_deviation_mm\n0,x\n", "n.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "n.csv: line 3: radius_deviation_mm `x` is not a number");
    }
}
