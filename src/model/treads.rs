//! Synthetic wheel treads: the depth below the nominal tread circle against
//! angle, for the wheel-profile library (`consists/wheels/`) and the
//! `wildtwin wheel-profile` generator. Positive depth is material missing
//! (flats, shells, spalls); negative depth is material standing proud
//! (built-up tread, the high lobes of an out-of-round wheel).
//!
//! - Haversine flat of length `L` (Dong 1994, eqs 4.3-4.4): depth
//!   `D/2 (1 - cos(2 pi s / L))` over arc `s` in `[0, L]`, `D = L^2 / 16R`.
//! - Fresh flat: the chord of length `L` (eqs 4.1-4.2 written exactly).
//! - Shelled tread: several shallow haversine pits (the shells of Fig 4.14c,
//!   where small pieces of tread have broken out), seeded positions.
//! - Spalled tread: one rough-bottomed cavity with steep edges: a haversine
//!   envelope of the spall's length filled with seeded random roughness.
//! - Out-of-round (polygonised) wheel: `sum a_k cos(k theta + phi_k)` over
//!   harmonic orders `k`, seeded phases.
//! - Built-up tread: material welded on by sliding, a haversine bump of a
//!   given height and length standing proud of the tread.

use crate::model::irregularity::{SplitMix64, WheelDefect, WheelProfile, haversine};
use std::f64::consts::PI;

/// A synthetic tread shape on a wheel of radius `radius` (m).
#[derive(Clone, Debug, PartialEq)]
pub enum Tread {
    HaversineFlat {
        length: f64,
    },
    FreshFlat {
        length: f64,
    },
    Shelled {
        pits: usize,
        length: f64,
        depth: f64,
        seed: u64,
    },
    Spalled {
        length: f64,
        depth: f64,
        seed: u64,
    },
    OutOfRound {
        orders: Vec<u32>,
        amplitudes: Vec<f64>,
        seed: u64,
    },
    BuiltUp {
        length: f64,
        height: f64,
    },
}

/// Haversine bump of `depth` over `length` starting at arc `start`, on a
/// circumference `c`, at arc `s`.
fn haversine_at(s: f64, start: f64, length: f64, depth: f64, c: f64) -> f64 {
    let a = (s - start).rem_euclid(c);
    if a < length {
        haversine(depth, a, length)
    } else {
        0.0
    }
}

/// The kinds of synthetic tread, by the names the generator and the consist
/// files use.
pub const KINDS: [&str; 6] = [
    "haversine-flat",
    "fresh-flat",
    "shelled",
    "spalled",
    "out-of-round",
    "built-up",
];

/// The deepest defect or the highest build-up a tread may have (mm): 25
/// mm, about the rim a worn freight wheel has left (engineering judgement).
/// The defects of the thesis are far shallower: a 100 mm flat on a 36-in
/// wheel is 2.7 mm deep (eq 4.1).
pub const MAX_DEVIATION_MM: f64 = 25.0;

/// The sizes of a tread as a user gives them (mm, counts, seeds); anything
/// left out takes the kind's default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TreadParams {
    pub length_mm: Option<f64>,
    pub depth_mm: Option<f64>,
    pub pits: Option<usize>,
    pub orders: Option<Vec<f64>>,
    pub amplitudes_mm: Option<Vec<f64>>,
    pub seed: Option<u64>,
}

/// A tread size that breaks a rule: the parameter (as `length_mm`) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{param}: {rule}")]
pub struct TreadError {
    pub param: &'static str,
    pub rule: String,
}

fn tread_error(param: &'static str, rule: impl Into<String>) -> TreadError {
    TreadError {
        param,
        rule: rule.into(),
    }
}

impl Tread {
    /// A tread of `kind` ([`KINDS`]) on a wheel of `radius` with the given
    /// sizes. Defaults: flats 50 mm; shells 4 pits 30 mm long, 0.5 mm deep;
    /// a spall 60 mm long, 1.0 mm deep; out-of-round order 3, 0.1 mm;
    /// build-up 40 mm long, 0.3 mm proud; seed 1.
    pub fn from_kind(kind: &str, p: &TreadParams, radius: f64) -> Result<Tread, TreadError> {
        let positive = |param: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v / 1e3)
            } else {
                Err(tread_error(
                    param,
                    format!("must be a finite number > 0 (got {v})"),
                ))
            }
        };
        let length = |default_mm: f64| {
            let length = positive("length_mm", p.length_mm.unwrap_or(default_mm))?;
            if length >= radius {
                return Err(tread_error("length_mm", "must be shorter than the wheel radius"));
            }
            Ok(length)
        };
        let depth = |default_mm: f64| {
            let depth = positive("depth_mm", p.depth_mm.unwrap_or(default_mm))?;
            if depth * 1e3 > MAX_DEVIATION_MM {
                return Err(tread_error(
                    "depth_mm",
                    format!(
                        "must be at most {MAX_DEVIATION_MM} mm, about a worn wheel's rim (got {})",
                        depth * 1e3
                    ),
                ));
            }
            Ok(depth)
        };
        let seed = p.seed.unwrap_or(1);
        let tread = match kind {
            "haversine-flat" => Tread::HaversineFlat {
                length: length(50.0)?,
            },
            "fresh-flat" => Tread::FreshFlat {
                length: length(50.0)?,
            },
            "shelled" => Tread::Shelled {
                pits: match p.pits.unwrap_or(4) {
                    0 => return Err(tread_error("pits", "must be at least 1")),
                    n => n,
                },
                length: length(30.0)?,
                depth: depth(0.5)?,
                seed,
            },
            "spalled" => Tread::Spalled {
                length: length(60.0)?,
                depth: depth(1.0)?,
                seed,
            },
            "out-of-round" => {
                let orders = p.orders.clone().unwrap_or_else(|| vec![3.0]);
                let amplitudes = p.amplitudes_mm.clone().unwrap_or_else(|| vec![0.1]);
                if orders.is_empty()
                    || orders
                        .iter()
                        .any(|k| !(k.fract() == 0.0 && *k >= 1.0 && *k <= 1e4))
                {
                    return Err(tread_error("orders", "must be whole numbers from 1 to 10000"));
                }
                if orders.len() != amplitudes.len()
                    || amplitudes.iter().any(|a| !(a.is_finite() && *a >= 0.0))
                {
                    return Err(tread_error(
                        "amplitudes_mm",
                        "must be finite numbers >= 0, one for each order",
                    ));
                }
                if amplitudes.iter().sum::<f64>() > MAX_DEVIATION_MM {
                    return Err(tread_error(
                        "amplitudes_mm",
                        format!("must add up to at most {MAX_DEVIATION_MM} mm, about a worn wheel's rim"),
                    ));
                }
                Tread::OutOfRound {
                    orders: orders.iter().map(|k| *k as u32).collect(),
                    amplitudes: amplitudes.iter().map(|a| a / 1e3).collect(),
                    seed,
                }
            }
            "built-up" => Tread::BuiltUp {
                length: length(40.0)?,
                height: depth(0.3)?,
            },
            other => {
                return Err(tread_error(
                    "kind",
                    format!("unknown kind `{other}`; the kinds are {}", KINDS.join(", ")),
                ));
            }
        };
        Ok(tread)
    }

    /// The tread as a defect for the simulation, its angle 0 at arc
    /// position `start`: flats exactly (eqs 4.1-4.4), the other shapes
    /// sampled every 0.05 degrees into a measured profile.
    pub fn defect(&self, start: f64, radius: f64) -> WheelDefect {
        match *self {
            Tread::HaversineFlat { length } => WheelDefect::Haversine {
                start,
                length,
                depth: WheelDefect::haversine_depth(length, radius),
            },
            Tread::FreshFlat { length } => WheelDefect::Chord { start, length },
            _ => {
                let n = 7200;
                let angles: Vec<f64> = (0..n).map(|i| 2.0 * PI * i as f64 / n as f64).collect();
                let depths = angles.iter().map(|a| self.depth(*a, radius)).collect();
                WheelDefect::Measured {
                    start,
                    profile: std::sync::Arc::new(WheelProfile { angles, depths }),
                }
            }
        }
    }

    /// A one-line description for the profile file's `source` header.
    pub fn describe(&self) -> String {
        let mm = |v: f64| v * 1e3;
        match self {
            Tread::HaversineFlat { length } => {
                format!("synthetic haversine flat {:.1} mm (eqs 4.3-4.4)", mm(*length))
            }
            Tread::FreshFlat { length } => {
                format!("synthetic fresh (chord) flat {:.1} mm (eqs 4.1-4.2)", mm(*length))
            }
            Tread::Shelled {
                pits,
                length,
                depth,
                seed,
            } => {
                format!(
                    "synthetic shelled tread, {pits} pits {:.1} mm long {:.2} mm deep, seed {seed}",
                    mm(*length),
                    mm(*depth)
                )
            }
            Tread::Spalled { length, depth, seed } => {
                format!(
                    "synthetic spalled tread {:.1} mm long up to {:.2} mm deep, seed {seed}",
                    mm(*length),
                    mm(*depth)
                )
            }
            Tread::OutOfRound {
                orders,
                amplitudes,
                seed,
            } => {
                let terms: Vec<String> = orders
                    .iter()
                    .zip(amplitudes)
                    .map(|(k, a)| format!("order {k} {:.3} mm", mm(*a)))
                    .collect();
                format!("synthetic out-of-round wheel, {}, seed {seed}", terms.join(", "))
            }
            Tread::BuiltUp { length, height } => {
                format!(
                    "synthetic built-up tread {:.1} mm long {:.2} mm proud",
                    mm(*length),
                    mm(*height)
                )
            }
        }
    }

    /// Depth below the tread circle (m) at `angle` (rad) from the profile's
    /// zero, on a wheel of radius `radius`.
    pub fn depth(&self, angle: f64, radius: f64) -> f64 {
        let c = 2.0 * PI * radius;
        let s = angle.rem_euclid(2.0 * PI) * radius;
        match self {
            Tread::HaversineFlat { .. } | Tread::FreshFlat { .. } => {
                self.defect(0.0, radius).depth(s, radius)
            }
            Tread::Shelled {
                pits,
                length,
                depth,
                seed,
            } => {
                let mut rng = SplitMix64(*seed);
                // pits spread round the tread, each jittered within its sector
                (0..*pits)
                    .map(|i| {
                        let sector = c / *pits as f64;
                        let start = i as f64 * sector + rng.unit() * (sector - length).max(0.0);
                        let d = depth * (0.6 + 0.4 * rng.unit());
                        haversine_at(s, start, *length, d, c)
                    })
                    .sum()
            }
            Tread::Spalled { length, depth, seed } => {
                let a = s.rem_euclid(c);
                if a >= *length {
                    return 0.0;
                }
                // steep-edged envelope (haversine to the power 1/4) times a
                // seeded roughness of 8 random-phase components
                let envelope = (0.5 * (1.0 - (2.0 * PI * a / length).cos())).powf(0.25);
                let mut rng = SplitMix64(*seed);
                let texture: f64 = (1..=8)
                    .map(|k| {
                        let phase = 2.0 * PI * rng.unit();
                        (2.0 * PI * k as f64 * a / length + phase).cos() / k as f64
                    })
                    .sum::<f64>();
                depth * envelope * (0.75 + 0.25 * texture / 2.72)
            }
            Tread::OutOfRound {
                orders,
                amplitudes,
                seed,
            } => {
                let mut rng = SplitMix64(*seed);
                orders
                    .iter()
                    .zip(amplitudes)
                    .map(|(k, amp)| amp * (*k as f64 * angle + 2.0 * PI * rng.unit()).cos())
                    .sum()
            }
            Tread::BuiltUp { length, height } => -haversine_at(s, 0.0, *length, *height, c),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.4572;

    #[test]
    fn flats_have_their_length_and_depth() {
        let h = Tread::HaversineFlat { length: 0.05 };
        let centre = 0.025 / R;
        assert!((h.depth(centre, R) - 0.05f64.powi(2) / (16.0 * R)).abs() < 1e-12);
        assert_eq!(h.depth(0.06 / R, R), 0.0);
        let f = Tread::FreshFlat { length: 0.05 };
        assert!(
            f.depth(0.025 / R, R) > h.depth(centre, R),
            "a chord flat is deeper"
        );
    }

    #[test]
    fn sizes_beyond_a_wheel_are_refused_naming_the_size() {
        let sizes = |length_mm, depth_mm| TreadParams {
            length_mm: Some(length_mm),
            depth_mm: Some(depth_mm),
            ..TreadParams::default()
        };
        let refused = |kind, p: &TreadParams| Tread::from_kind(kind, p, R).unwrap_err().to_string();
        assert!(Tread::from_kind("spalled", &sizes(60.0, MAX_DEVIATION_MM), R).is_ok());
        assert_eq!(
            refused("spalled", &sizes(60.0, 500.0)),
            "depth_mm: must be at most 25 mm, about a worn wheel's rim (got 500)"
        );
        assert_eq!(
            refused("spalled", &sizes(500.0, 1.0)),
            "length_mm: must be shorter than the wheel radius"
        );
        let lumpy = TreadParams {
            orders: Some(vec![3.0, 6.0]),
            amplitudes_mm: Some(vec![20.0, 20.0]),
            ..TreadParams::default()
        };
        assert!(refused("out-of-round", &lumpy).starts_with("amplitudes_mm: must add up to at most 25 mm"));
    }

    #[test]
    fn seeded_shapes_repeat_and_stay_within_their_bounds() {
        let shell = Tread::Shelled {
            pits: 4,
            length: 0.03,
            depth: 0.5e-3,
            seed: 3,
        };
        let spall = Tread::Spalled {
            length: 0.06,
            depth: 1.0e-3,
            seed: 3,
        };
        let oor = Tread::OutOfRound {
            orders: vec![3, 6],
            amplitudes: vec![0.1e-3, 0.05e-3],
            seed: 3,
        };
        for t in [&shell, &spall, &oor] {
            let samples: Vec<f64> = (0..3600).map(|i| t.depth(i as f64 * PI / 1800.0, R)).collect();
            let again: Vec<f64> = (0..3600).map(|i| t.depth(i as f64 * PI / 1800.0, R)).collect();
            assert_eq!(samples, again);
            let max = samples.iter().cloned().fold(f64::MIN, f64::max);
            let min = samples.iter().cloned().fold(f64::MAX, f64::min);
            assert!(
                max <= 1.0e-3 + 1e-12 && min >= -0.15e-3 - 1e-12,
                "{t:?}: {min} .. {max}"
            );
        }
        // four pits: four separate dips
        let dips = (0..3600)
            .map(|i| shell.depth(i as f64 * PI / 1800.0, R) > 0.0)
            .collect::<Vec<_>>()
            .windows(2)
            .filter(|w| !w[0] && w[1])
            .count();
        assert!((3..=4).contains(&dips), "{dips} pits");
        let built = Tread::BuiltUp {
            length: 0.04,
            height: 0.3e-3,
        };
        assert!(
            (built.depth(0.02 / R, R) + 0.3e-3).abs() < 1e-12,
            "material stands proud"
        );
    }
}
