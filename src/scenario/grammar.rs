//! The one-line grammars of a scenario's defects and models, as a command
//! line writes them and a scenario file stores them:
//!
//! - a rail defect: `dip:START_M:LENGTH_MM:DEPTH_MM` (a haversine dip),
//!   `joint:X_M:D1_MM:L1_M:D2_MM:L2_MM:GAP_MM` (a dipped joint, eq 5.4),
//!   `corrugation:START_M:LENGTH_M:WAVELENGTH_MM:PEAK_TO_PEAK_MM`, or
//!   `roughness:FRA_CLASS:START_M:LENGTH_M:SEED` (the FRA PSD over 1-30 m
//!   wavelengths, section 5.3);
//! - a tread defect of one wheel: `WHEEL:haversine:LENGTH_MM[:START_M]`,
//!   `WHEEL:chord:LENGTH_MM[:START_M]` or `WHEEL:FILE.csv[:START_M]` (a
//!   measured profile, the format of `consists/wheels`);
//! - a contact model by name: `hertz` (eq 1.1), `linear-hertz` (eq 1.2),
//!   `tunna` (maximum overlap) or `adaptive` (the multi-point model of
//!   section 2.5, with its number of springs);
//! - a speed profile: `T_S:KM_H,T_S:KM_H,...` (piecewise linear);
//! - a wheel attached rigidly to the rail for the modes of a car-wheel-track
//!   system (chapter 3, Fig 3.9): `X_M:MASS_KG[:SPRUNG_KG:SPRING_N_PER_M]`.

use crate::model::contact::{ContactLaw, ContactModel};
use crate::model::irregularity::{RailDefect, Roughness, WheelDefect};
use crate::model::modal::AttachedWheel;
use std::path::Path;
use std::sync::Arc;

/// The contact models by name.
pub const CONTACT_MODELS: [&str; 4] = ["hertz", "linear-hertz", "tunna", "adaptive"];

/// A spec that breaks its grammar: the flag (or key) it was given as, the
/// spec, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{flag} {spec}: {why}")]
pub struct GrammarError {
    pub flag: &'static str,
    pub spec: String,
    pub why: String,
}

fn bad(flag: &'static str, spec: &str, why: impl Into<String>) -> GrammarError {
    GrammarError {
        flag,
        spec: spec.to_string(),
        why: why.into(),
    }
}

/// The first of a spec's fields, named as the grammar names them
/// (`LENGTH_MM`), out of the plausible range of its unit
/// ([`crate::scenario::file::PLAUSIBLE`]), and why.
fn implausible_field(names: &[&str], values: &[f64]) -> Option<String> {
    names.iter().zip(values).find_map(|(name, &v)| {
        crate::scenario::file::implausible(&name.to_lowercase(), v).map(|why| format!("{name}: {why}"))
    })
}

/// A rail defect from its spec (module docs).
pub fn rail_defect(spec: &str) -> Result<RailDefect, GrammarError> {
    let bad = |why: &str| bad("--rail-defect", spec, why);
    let mut parts = spec.split(':');
    let kind = parts.next().unwrap_or("");
    let v: Vec<f64> = parts
        .map(|p| p.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("every field after the kind must be a finite number"))?;
    let fields: &[&str] = match kind {
        "dip" => &["START_M", "LENGTH_MM", "DEPTH_MM"],
        "joint" => &["X_M", "D1_MM", "L1_M", "D2_MM", "L2_MM", "GAP_MM"],
        "corrugation" => &["START_M", "LENGTH_M", "WAVELENGTH_MM", "PEAK_TO_PEAK_MM"],
        _ => &["FRA_CLASS", "START_M", "LENGTH_M", "SEED"],
    };
    if let Some(why) = implausible_field(fields, &v) {
        return Err(bad(&why));
    }
    let positive = |i: usize| v[i] > 0.0;
    let defect = match (kind, v.len()) {
        ("dip", 3) if positive(1) && positive(2) => RailDefect::HaversineDip {
            start: v[0],
            length: v[1] / 1e3,
            depth: v[2] / 1e3,
        },
        ("joint", 6) if positive(2) && v[1] >= 0.0 && v[3] >= 0.0 && v[4] >= 0.0 && v[5] >= 0.0 => {
            RailDefect::DippedJoint {
                joint: v[0],
                d1: v[1] / 1e3,
                l1: v[2],
                d2: v[3] / 1e3,
                l2: v[4],
                gap: v[5] / 1e3,
            }
        }
        ("corrugation", 4) if positive(1) && positive(2) && positive(3) => RailDefect::Corrugation {
            start: v[0],
            length: v[1],
            wavelength: v[2] / 1e3,
            peak_to_peak: v[3] / 1e3,
        },
        ("roughness", 4)
            if (1.0..=6.0).contains(&v[0]) && v[0].fract() == 0.0 && positive(2) && v[3] >= 0.0 =>
        {
            let r = Roughness::fra(v[0] as usize, v[1], v[2], 1.0, 30.0, 300, v[3] as u64);
            RailDefect::Random(Arc::new(r))
        }
        ("dip" | "joint" | "corrugation" | "roughness", _) => {
            return Err(bad(
                "wrong number of fields, or a length, depth or class out of range",
            ));
        }
        _ => return Err(bad("the kind must be dip, joint, corrugation or roughness")),
    };
    Ok(defect)
}

/// A tread defect's spec: the wheel it is on (counting every wheel from
/// 0) and the rest of the spec, to be read against that wheel's radius by
/// [`tread_defect`].
pub fn tread_wheel(spec: &str) -> Result<usize, GrammarError> {
    spec.split(':')
        .next()
        .and_then(|w| w.parse().ok())
        .ok_or_else(|| bad("--tread", spec, "WHEEL must be a wheel number from 0"))
}

/// The tread defect of `spec` on a wheel of `radius` (m).
pub fn tread_defect(spec: &str, radius: f64) -> Result<WheelDefect, GrammarError> {
    let bad = |why: String| bad("--tread", spec, why);
    let parts: Vec<&str> = spec.split(':').collect();
    let number = |s: &str, what: &str| -> Result<f64, GrammarError> {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(format!("{what} `{s}` is not a finite number")))
    };
    let start_at = |i: usize| -> Result<f64, GrammarError> {
        parts
            .get(i)
            .map(|s| number(s, "START_M"))
            .transpose()
            .map(|s| s.unwrap_or(0.0))
    };
    match parts.get(1).copied() {
        Some(kind @ ("haversine" | "chord")) => {
            let length = number(parts.get(2).copied().unwrap_or(""), "LENGTH_MM")? / 1000.0;
            if !(length > 0.0 && length < radius) {
                return Err(bad(format!(
                    "LENGTH_MM must be > 0 and below the wheel radius ({radius} m)"
                )));
            }
            let start = start_at(3)?;
            if let Some(why) = implausible_field(&["START_M"], &[start]) {
                return Err(bad(why));
            }
            Ok(if kind == "haversine" {
                WheelDefect::Haversine {
                    start,
                    length,
                    depth: WheelDefect::haversine_depth(length, radius),
                }
            } else {
                WheelDefect::Chord { start, length }
            })
        }
        Some(file) => {
            let profile = crate::scenario::profile::load(Path::new(file)).map_err(|e| bad(e.to_string()))?;
            Ok(WheelDefect::Measured {
                start: start_at(2)?,
                profile: Arc::new(profile.profile),
            })
        }
        None => Err(bad("expected WHEEL:KIND...".into())),
    }
}

/// The contact model `name` with the Hertz constant of `current`;
/// `static_load` is the linearisation point of `linear-hertz`, `springs`
/// the adaptive model's springs over the static contact length.
pub fn contact_model(
    name: &str,
    current: &ContactModel,
    static_load: f64,
    springs: usize,
) -> Result<ContactModel, GrammarError> {
    let constant = current.hertz_constant();
    match name {
        "hertz" => Ok(ContactModel::Point(ContactLaw::Hertz { constant })),
        "linear-hertz" => Ok(ContactModel::Point(ContactLaw::LinearHertz {
            constant,
            static_load,
        })),
        "tunna" => Ok(ContactModel::Tunna { constant }),
        "adaptive" if springs >= 2 => Ok(ContactModel::Adaptive { constant, springs }),
        "adaptive" => Err(bad("--springs", &springs.to_string(), "must be at least 2")),
        _ => Err(bad(
            "--contact",
            name,
            format!("must be one of {}", CONTACT_MODELS.join(", ")),
        )),
    }
}

/// What a speed profile must be.
pub const SPEED_PROFILE_RULE: &str = "expected T_S:KM_H,... with increasing times and speeds >= 0";

/// A speed profile: (time s, speed m/s) points from `T_S:KM_H,...`.
pub fn speed_profile(text: &str) -> Result<Vec<(f64, f64)>, GrammarError> {
    text.split(',')
        .map(|p| {
            let (t, v) = p.split_once(':')?;
            let (t, v) = (t.trim().parse::<f64>().ok()?, v.trim().parse::<f64>().ok()?);
            (t.is_finite() && v.is_finite()).then_some((t, v / 3.6))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| bad("--speed-profile", text, SPEED_PROFILE_RULE))
}

/// A wheel for the modes of a car-wheel-track system, from
/// `X_M:MASS_KG[:SPRUNG_KG:SPRING_N_PER_M]`.
pub fn attached_wheel(spec: &str) -> Result<AttachedWheel, GrammarError> {
    let bad = |why: &str| {
        bad(
            "--wheel",
            spec,
            format!("{why} (expected X_M:MASS_KG[:SPRUNG_KG:SPRING_N_PER_M])"),
        )
    };
    let values = spec
        .split(':')
        .map(|v| v.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| bad("every field must be a finite number"))?;
    if let Some(why) = implausible_field(&["X_M", "MASS_KG", "SPRUNG_KG", "SPRING_N_PER_M"], &values) {
        return Err(bad(&why));
    }
    let positive = |v: f64, name: &str| {
        if v > 0.0 {
            Ok(v)
        } else {
            Err(bad(&format!("{name} must be > 0")))
        }
    };
    match values[..] {
        [x, m] => Ok(AttachedWheel {
            x,
            mass: positive(m, "MASS_KG")?,
            sprung: None,
        }),
        [x, m, ms, k] => Ok(AttachedWheel {
            x,
            mass: positive(m, "MASS_KG")?,
            sprung: Some((positive(ms, "SPRUNG_KG")?, positive(k, "SPRING_N_PER_M")?)),
        }),
        _ => Err(bad("give 2 or 4 fields")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dip_is_read_in_millimetres() {
        match rail_defect("dip:1.5:150:2").unwrap() {
            RailDefect::HaversineDip { start, length, depth } => {
                assert_eq!((start, length, depth), (1.5, 0.15, 0.002));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_bad_rail_spec_names_the_flag_and_the_rule() {
        let e = rail_defect("dip:1:-150:2").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--rail-defect dip:1:-150:2: wrong number of fields"),
            "{e}"
        );
        assert!(
            rail_defect("kink:1:2")
                .unwrap_err()
                .why
                .contains("the kind must be")
        );
    }

    #[test]
    fn contact_names_keep_the_hertz_constant() {
        let current = ContactModel::Point(ContactLaw::Hertz { constant: 1e11 });
        let tunna = contact_model("tunna", &current, 0.0, 20).unwrap();
        assert_eq!(tunna, ContactModel::Tunna { constant: 1e11 });
        assert!(contact_model("adaptive", &current, 0.0, 1).is_err());
        assert!(
            contact_model("rigid", &current, 0.0, 20)
                .unwrap_err()
                .why
                .contains("tunna")
        );
    }

    #[test]
    fn a_speed_profile_is_in_km_h() {
        assert_eq!(
            speed_profile("0:36, 2:72").unwrap(),
            vec![(0.0, 10.0), (2.0, 20.0)]
        );
        assert!(speed_profile("0:36,x").is_err());
    }
}
