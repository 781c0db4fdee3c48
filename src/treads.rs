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

use crate::irregularity::{SplitMix64, WheelDefect, haversine};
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

impl Tread {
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
            Tread::HaversineFlat { length } => WheelDefect::Haversine {
                start: 0.0,
                length: *length,
                depth: WheelDefect::haversine_depth(*length, radius),
            }
            .depth(s, radius),
            Tread::FreshFlat { length } => WheelDefect::Chord {
                start: 0.0,
                length: *length,
            }
            .depth(s, radius),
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
