//! Wheel and rail irregularities (Dong 1994, sections 4.2 and 4.3.1).
//!
//! Each gives a depth `f >= 0` by which a surface lies below its nominal
//! shape at the contact point; it enters the overlap of eq 2.40 with a minus
//! sign. Wheel defects are functions of the arc length around the tread
//! measured from the defect's start, periodic with the circumference.
//!
//! - Haversine flat (eq 4.3): `f = D_f/2 (1 - cos(2 pi s / L_f))` over
//!   `0 <= s <= L_f`, with `D_f = L_f^2 / (16 R_w)` (eq 4.4) unless given.
//! - Fresh chord flat (eqs 4.1-4.2, written exactly): the tread is cut by a
//!   chord of length `L_f` at `h = sqrt(R^2 - (L_f/2)^2)` from the axis; at
//!   angle `psi` from the flat's centre the tread lies `R - h / cos psi` below
//!   the circle. (Sampled at the wheel's lowest point, as a single-point
//!   contact does.)
//! - Rail dip: the same haversine ground into the rail (the British Rail test
//!   of Newton and Clark, Table 4.1: 2.15 mm deep, 150 mm long).

use std::f64::consts::PI;

/// A defect on a wheel tread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WheelDefect {
    /// Rounded flat; `start` is the arc position (m) where it begins.
    Haversine { start: f64, length: f64, depth: f64 },
    /// Fresh flat: a chord of `length` starting at arc position `start`.
    Chord { start: f64, length: f64 },
}

impl WheelDefect {
    /// Eq 4.4: the effective depth of a haversine flat of length `l` on a
    /// wheel of radius `r`.
    pub fn haversine_depth(length: f64, radius: f64) -> f64 {
        length * length / (16.0 * radius)
    }

    /// Depth below the tread circle at arc position `s` on a wheel of radius `r`.
    pub fn depth(&self, s: f64, radius: f64) -> f64 {
        let circumference = 2.0 * PI * radius;
        match *self {
            WheelDefect::Haversine { start, length, depth } => {
                let a = (s - start).rem_euclid(circumference);
                if a < length {
                    0.5 * depth * (1.0 - (2.0 * PI * a / length).cos())
                } else {
                    0.0
                }
            }
            WheelDefect::Chord { start, length } => {
                let half_angle = (length / (2.0 * radius)).asin();
                let centre = start + half_angle * radius;
                let a = (s - centre + circumference / 2.0).rem_euclid(circumference) - circumference / 2.0;
                let psi = a / radius;
                if psi.abs() < half_angle {
                    let h = (radius * radius - length * length / 4.0).sqrt();
                    radius - h / psi.cos()
                } else {
                    0.0
                }
            }
        }
    }
}

/// A defect on the rail head.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RailDefect {
    /// A haversine dip starting at `start` (m along the track).
    HaversineDip { start: f64, length: f64, depth: f64 },
}

impl RailDefect {
    /// Depth below the nominal rail top at `x`.
    pub fn depth(&self, x: f64) -> f64 {
        match *self {
            RailDefect::HaversineDip { start, length, depth } => {
                let a = x - start;
                if (0.0..length).contains(&a) {
                    0.5 * depth * (1.0 - (2.0 * PI * a / length).cos())
                } else {
                    0.0
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn haversine_flat_depth_follows_eqs_4_3_4_4() {
        let (l, r) = (0.05, 0.4572);
        let d = WheelDefect::haversine_depth(l, r);
        assert!((d - 0.05f64.powi(2) / (16.0 * 0.4572)).abs() < 1e-15);
        let f = WheelDefect::Haversine {
            start: 1.0,
            length: l,
            depth: d,
        };
        assert!((f.depth(1.025, r) - d).abs() < 1e-15);
        assert_eq!(f.depth(0.99, r), 0.0);
        // one revolution later the flat comes round again
        assert!((f.depth(1.025 + 2.0 * PI * r, r) - d).abs() < 1e-12);
    }

    #[test]
    fn chord_flat_is_deepest_at_its_centre_and_meets_the_tread_at_its_ends() {
        let (l, r) = (0.05, 0.4572);
        let f = WheelDefect::Chord {
            start: 0.3,
            length: l,
        };
        let half = (l / (2.0 * r)).asin() * r;
        let centre_depth = r - (r * r - l * l / 4.0).sqrt();
        assert!((f.depth(0.3 + half, r) - centre_depth).abs() < 1e-12);
        assert!(f.depth(0.3 + 1e-9, r).abs() < 1e-9);
        assert!(f.depth(0.3 + 2.0 * half - 1e-9, r).abs() < 1e-9);
        // a chord flat of 50 mm is about as deep as a haversine of 50 mm
        // (L^2 / 8R against L^2 / 16R: twice as deep)
        assert!((centre_depth / WheelDefect::haversine_depth(l, r) - 2.0).abs() < 0.01);
    }

    #[test]
    fn rail_dip_of_the_british_rail_test() {
        let dip = RailDefect::HaversineDip {
            start: 8.0,
            length: 0.15,
            depth: 2.15e-3,
        };
        assert!((dip.depth(8.075) - 2.15e-3).abs() < 1e-15);
        assert_eq!(dip.depth(7.9), 0.0);
        assert_eq!(dip.depth(8.16), 0.0);
    }
}
