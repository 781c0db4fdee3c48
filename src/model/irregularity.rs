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
//! - Measured tread: a radius deviation against angle (a profilometer
//!   trace, [`WheelProfile`]), interpolated linearly and periodically.
//! - Rail dip: the same haversine ground into the rail (the British Rail test
//!   of Newton and Clark, Table 4.1: 2.15 mm deep, 150 mm long).
//! - Dipped joint (eqs 5.3-5.4): the rail ends droop by `D_1` over `L_1/4`
//!   either side of the joint, with a local dip `D_2` over `L_2/4` either
//!   side, and the rail gap itself, where the tread finds no rail.
//! - Corrugation: `mu/2 (1 - cos(2 pi (x - x_0) / lambda))` over its extent,
//!   `mu` the peak-to-peak depth (Table 7.1: 0.2 mm, 60 mm).
//! - Random roughness: a sum of cosines with random phases whose amplitudes
//!   follow the FRA vertical-profile PSD of a track class,
//!   `S(W) = k A_v W_c^2 / (W^2 (W^2 + W_c^2))`, `k = 0.25`, `W_c = 0.8245 rad/m`
//!   (FRA track classes 1-6; Hamid and Yang 1981), seeded.

use std::f64::consts::PI;
use std::sync::Arc;

/// A measured tread: depth below the nominal circle (m) at increasing
/// angles (rad) covering one revolution.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelProfile {
    pub angles: Vec<f64>,
    pub depths: Vec<f64>,
}

impl WheelProfile {
    /// The index of the first angle past `a`: where an even grid puts it,
    /// if it is there (a profile is usually sampled evenly), else by
    /// bisection.
    fn first_after(&self, a: f64) -> usize {
        let n = self.angles.len();
        let (first, last) = (self.angles[0], self.angles[n - 1]);
        if last > first {
            let guess = (((a - first) / (last - first)) * (n - 1) as f64).ceil();
            let k = guess.clamp(0.0, n as f64) as usize;
            let below = k == 0 || self.angles[k - 1] <= a;
            let above = k == n || self.angles[k] > a;
            if below && above {
                return k;
            }
        }
        self.angles.partition_point(|&x| x <= a)
    }

    /// Depth at `angle` (rad), periodic, linearly interpolated.
    pub fn depth(&self, angle: f64) -> f64 {
        let a = wrap(angle, 2.0 * PI);
        self.interpolate(a, self.first_after(a))
    }

    /// Add [`Self::depth`] at each of `angles` to `out`, the interval of
    /// each angle found by walking on from the last one's while they rise
    /// (the points of a contact patch, wrapping at most once), not by a
    /// search from the start.
    pub fn add_depths(&self, angles: impl Iterator<Item = f64>, out: &mut [f64]) {
        let mut last: Option<(f64, usize)> = None;
        for (o, angle) in out.iter_mut().zip(angles) {
            let a = wrap(angle, 2.0 * PI);
            let k = match last {
                Some((before, mut k)) if a >= before => {
                    while k < self.angles.len() && self.angles[k] <= a {
                        k += 1;
                    }
                    k
                }
                _ => self.first_after(a),
            };
            *o += self.interpolate(a, k);
            last = Some((a, k));
        }
    }

    /// Depth at the wrapped angle `a`, whose first sample past it is `k`.
    fn interpolate(&self, a: f64, k: usize) -> f64 {
        let n = self.angles.len();
        let (i, j) = if k == 0 || k == n { (n - 1, 0) } else { (k - 1, k) };
        let (a0, mut a1) = (self.angles[i], self.angles[j]);
        if a1 <= a0 {
            a1 += 2.0 * PI;
        }
        let aa = if a < a0 { a + 2.0 * PI } else { a };
        let t = (aa - a0) / (a1 - a0);
        self.depths[i] + t * (self.depths[j] - self.depths[i])
    }
}

/// `x` modulo `period`, in `[0, period)`: `rem_euclid` by a floor, which
/// is several times faster than the exact remainder and differs from it
/// only in rounding.
fn wrap(x: f64, period: f64) -> f64 {
    let r = x - (x / period).floor() * period;
    if r >= period {
        r - period
    } else if r < 0.0 {
        r + period
    } else {
        r
    }
}

/// A defect on a wheel tread.
#[derive(Clone, Debug, PartialEq)]
pub enum WheelDefect {
    /// Rounded flat; `start` is the arc position (m) where it begins.
    Haversine { start: f64, length: f64, depth: f64 },
    /// Fresh flat: a chord of `length` starting at arc position `start`.
    Chord { start: f64, length: f64 },
    /// A measured tread, its angle 0 at arc position `start`.
    Measured { start: f64, profile: Arc<WheelProfile> },
}

impl WheelDefect {
    /// Eq 4.4: the effective depth of a haversine flat of length `l` on a
    /// wheel of radius `r`.
    pub fn haversine_depth(length: f64, radius: f64) -> f64 {
        length * length / (16.0 * radius)
    }

    /// Add [`Self::depth`] at each of the arc positions `s` (ascending: the
    /// points of a contact patch) to `out`.
    pub fn add_depths(&self, s: impl Iterator<Item = f64>, radius: f64, out: &mut [f64]) {
        match *self {
            WheelDefect::Measured { start, ref profile } => {
                profile.add_depths(s.map(|s| (s - start) / radius), out)
            }
            _ => {
                for (o, s) in out.iter_mut().zip(s) {
                    *o += self.depth(s, radius);
                }
            }
        }
    }

    /// Depth below the tread circle at arc position `s` on a wheel of radius `r`.
    pub fn depth(&self, s: f64, radius: f64) -> f64 {
        let circumference = 2.0 * PI * radius;
        match *self {
            WheelDefect::Haversine { start, length, depth } => {
                let a = wrap(s - start, circumference);
                if a < length {
                    0.5 * depth * (1.0 - (2.0 * PI * a / length).cos())
                } else {
                    0.0
                }
            }
            WheelDefect::Measured { start, ref profile } => profile.depth((s - start) / radius),
            WheelDefect::Chord { start, length } => {
                let half_angle = (length / (2.0 * radius)).asin();
                let centre = start + half_angle * radius;
                let a = wrap(s - centre + circumference / 2.0, circumference) - circumference / 2.0;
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

/// Depth of the rail where a gap leaves no rail to touch (m): deeper than
/// any tread reaches.
pub const NO_RAIL: f64 = 1.0;

/// A defect on the rail head.
#[derive(Clone, Debug, PartialEq)]
pub enum RailDefect {
    /// A haversine dip starting at `start` (m along the track).
    HaversineDip { start: f64, length: f64, depth: f64 },
    /// A dipped joint at `joint` (eq 5.4; eq 5.3 with `d2 = 0`), with a rail
    /// gap `gap` wide centred on it.
    DippedJoint {
        joint: f64,
        d1: f64,
        l1: f64,
        d2: f64,
        l2: f64,
        gap: f64,
    },
    /// Sinusoidal corrugation from `start` over `length`.
    Corrugation {
        start: f64,
        length: f64,
        wavelength: f64,
        peak_to_peak: f64,
    },
    /// Random roughness (see [`Roughness`]).
    Random(Arc<Roughness>),
}

/// A sampled random rail profile: `sum a_k cos(w_k x + phi_k)`, shifted to
/// be non-negative over `[start, start + length]` and zero outside.
#[derive(Clone, Debug, PartialEq)]
pub struct Roughness {
    pub start: f64,
    pub length: f64,
    amplitudes: Vec<f64>,
    wavenumbers: Vec<f64>,
    phases: Vec<f64>,
    offset: f64,
}

/// FRA vertical-profile roughness parameter `A_v` of track classes 1-6
/// (m^2 rad/m; 1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339 cm^2 rad/m).
pub const FRA_A_V: [f64; 6] = [1.2107e-4, 1.0181e-4, 0.6816e-4, 0.5376e-4, 0.2095e-4, 0.0339e-4];

impl Roughness {
    /// Roughness of FRA class `class` (1-6) over `[start, start + length]`,
    /// wavelengths from `shortest` to `longest` (m), `n` components, `seed`.
    pub fn fra(
        class: usize,
        start: f64,
        length: f64,
        shortest: f64,
        longest: f64,
        n: usize,
        seed: u64,
    ) -> Self {
        let a_v = FRA_A_V[class.clamp(1, 6) - 1];
        let (k, w_c) = (0.25, 0.8245);
        let psd = |w: f64| k * a_v * w_c * w_c / (w * w * (w * w + w_c * w_c));
        let (w0, w1) = (2.0 * PI / longest, 2.0 * PI / shortest);
        let dw = (w1 - w0) / n as f64;
        let mut rng = SplitMix64(seed);
        let mut r = Self {
            start,
            length,
            amplitudes: Vec::with_capacity(n),
            wavenumbers: Vec::with_capacity(n),
            phases: Vec::with_capacity(n),
            offset: 0.0,
        };
        for i in 0..n {
            let w = w0 + (i as f64 + 0.5) * dw;
            r.wavenumbers.push(w);
            r.amplitudes.push((2.0 * psd(w) * dw).sqrt());
            r.phases.push(2.0 * PI * rng.unit());
        }
        // the lowest point over the extent, on a fine grid, becomes depth 0
        let steps = (length / (shortest / 20.0)).ceil().max(1.0) as usize;
        r.offset = (0..=steps)
            .map(|i| r.raw(start + length * i as f64 / steps as f64))
            .fold(f64::INFINITY, f64::min);
        r
    }

    fn raw(&self, x: f64) -> f64 {
        self.amplitudes
            .iter()
            .zip(&self.wavenumbers)
            .zip(&self.phases)
            .map(|((a, w), p)| a * (w * x + p).cos())
            .sum()
    }

    /// Root-mean-square of the profile (m).
    pub fn rms(&self) -> f64 {
        (self.amplitudes.iter().map(|a| a * a / 2.0).sum::<f64>()).sqrt()
    }

    fn depth(&self, x: f64) -> f64 {
        if (self.start..=self.start + self.length).contains(&x) {
            (self.raw(x) - self.offset).max(0.0)
        } else {
            0.0
        }
    }
}

/// A small deterministic generator (SplitMix64), so a seed means the same
/// profile on every machine.
#[derive(Clone, Debug)]
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    /// The next number, uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A haversine of `depth` over `length` at `a` from its start.
pub(crate) fn haversine(depth: f64, a: f64, length: f64) -> f64 {
    0.5 * depth * (1.0 - (2.0 * PI * a / length).cos())
}

/// Eq 5.4 at `x` from the start of the joint's affected length `L_1/2`.
fn dipped_joint(x: f64, d1: f64, l1: f64, d2: f64, l2: f64) -> f64 {
    let q = l1 / 4.0;
    if !(0.0..=2.0 * q).contains(&x) {
        return 0.0;
    }
    let c1 = (2.0 * PI * x / l1).cos();
    let droop = if x <= q { d1 * (1.0 - c1) } else { d1 * (1.0 + c1) };
    let y = x - q + l2 / 4.0; // from the start of the local dip
    let local = if l2 > 0.0 && (0.0..=l2 / 2.0).contains(&y) {
        let c2 = (2.0 * PI * y / l2).cos();
        if x <= q { d2 * (1.0 - c2) } else { d2 * (1.0 + c2) }
    } else {
        0.0
    };
    droop + local
}

impl RailDefect {
    /// Depth below the nominal rail top at `x`.
    pub fn depth(&self, x: f64) -> f64 {
        match self {
            RailDefect::HaversineDip { start, length, depth } => {
                let a = x - start;
                if (0.0..*length).contains(&a) {
                    haversine(*depth, a, *length)
                } else {
                    0.0
                }
            }
            RailDefect::DippedJoint {
                joint,
                d1,
                l1,
                d2,
                l2,
                gap,
            } => {
                if (x - joint).abs() < gap / 2.0 {
                    NO_RAIL
                } else {
                    dipped_joint(x - joint + l1 / 4.0, *d1, *l1, *d2, *l2)
                }
            }
            RailDefect::Corrugation {
                start,
                length,
                wavelength,
                peak_to_peak,
            } => {
                let a = x - start;
                if (0.0..*length).contains(&a) {
                    haversine(*peak_to_peak, a, *wavelength)
                } else {
                    0.0
                }
            }
            RailDefect::Random(r) => r.depth(x),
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
    fn dipped_joint_follows_eq_5_4() {
        // CN joint of section 5.3: D1 = 10 mm over L1 = 3.654 m, D2 = 2 mm over 40 mm
        let j = RailDefect::DippedJoint {
            joint: 10.0,
            d1: 0.01,
            l1: 3.654,
            d2: 0.002,
            l2: 0.04,
            gap: 0.008,
        };
        assert_eq!(j.depth(10.0), NO_RAIL);
        // just outside the gap, 4.5 mm past the joint: eq 5.4's third branch
        let q = 3.654 / 4.0;
        let expected = 0.01 * (1.0 + (2.0 * PI * (q + 0.0045) / 3.654).cos())
            + 0.002 * (1.0 + (2.0 * PI * (0.0045 + 0.01) / 0.04).cos());
        assert!(
            (j.depth(10.0045) - expected).abs() < 1e-12,
            "{}",
            j.depth(10.0045)
        );
        // and the profile's deepest point, at the joint (inside the gap), is D1 + D2
        assert!((dipped_joint(q, 0.01, 3.654, 0.002, 0.04) - 0.012).abs() < 1e-15);
        // beyond the local dip only the droop: D1 (1 + cos(2 pi x / L1)) at x = L1/4 + 0.1
        let x = 3.654 / 4.0 + 0.1;
        let expected = 0.01 * (1.0 + (2.0 * PI * x / 3.654).cos());
        assert!((j.depth(10.1) - expected).abs() < 1e-12);
        assert_eq!(j.depth(10.0 - 3.654 / 4.0 - 0.01), 0.0);
        assert!(j.depth(10.0 - 3.654 / 4.0 + 0.01) > 0.0);
    }

    #[test]
    fn corrugation_has_its_peak_to_peak_depth_and_wavelength() {
        let c = RailDefect::Corrugation {
            start: 5.0,
            length: 3.0,
            wavelength: 0.06,
            peak_to_peak: 0.2e-3,
        };
        assert!((c.depth(5.03) - 0.2e-3).abs() < 1e-15);
        assert!(c.depth(5.06).abs() < 1e-15);
        assert_eq!(c.depth(8.5), 0.0);
    }

    #[test]
    fn random_roughness_is_seeded_and_has_the_psd_rms() {
        let a = Roughness::fra(4, 0.0, 20.0, 1.0, 30.0, 400, 7);
        let b = Roughness::fra(4, 0.0, 20.0, 1.0, 30.0, 400, 7);
        let c = Roughness::fra(4, 0.0, 20.0, 1.0, 30.0, 400, 8);
        assert_eq!(a, b);
        assert_ne!(a, c);
        // the RMS of the components equals the PSD's integral over the band
        let (k, wc, av) = (0.25, 0.8245, FRA_A_V[3]);
        let (w0, w1) = (2.0 * PI / 30.0, 2.0 * PI / 1.0);
        let n = 200_000;
        let dw = (w1 - w0) / n as f64;
        let var: f64 = (0..n)
            .map(|i| {
                let w = w0 + (i as f64 + 0.5) * dw;
                k * av * wc * wc / (w * w * (w * w + wc * wc)) * dw
            })
            .sum();
        assert!(
            (a.rms() - var.sqrt()).abs() < 0.01 * var.sqrt(),
            "{} vs {}",
            a.rms(),
            var.sqrt()
        );
        let r = RailDefect::Random(Arc::new(a));
        assert!((0..200).all(|i| r.depth(i as f64 * 0.1) >= 0.0));
    }

    #[test]
    fn measured_profile_interpolates_periodically() {
        let p = WheelProfile {
            angles: vec![0.0, PI / 2.0, PI, 1.5 * PI],
            depths: vec![0.0, 1e-3, 0.0, 0.0],
        };
        assert!((p.depth(PI / 4.0) - 0.5e-3).abs() < 1e-15);
        assert!((p.depth(PI / 4.0 + 2.0 * PI) - 0.5e-3).abs() < 1e-12);
        assert!(p.depth(1.75 * PI).abs() < 1e-15);
        let f = WheelDefect::Measured {
            start: 0.0,
            profile: Arc::new(p),
        };
        assert!((f.depth(0.5 * PI / 4.0, 0.5) - 0.5e-3).abs() < 1e-12);
    }

    /// The walk along a patch gives each point's depth exactly, on an even
    /// and an uneven profile, for patches that wrap past a revolution, fall
    /// between two samples, or start below the first sample.
    #[test]
    fn depths_along_a_patch_are_the_depths_at_its_points() {
        let even = WheelProfile {
            angles: (0..360).map(|i| i as f64 * PI / 180.0).collect(),
            depths: (0..360).map(|i| 1e-4 * ((i * 37 % 11) as f64)).collect(),
        };
        let uneven = WheelProfile {
            angles: vec![0.1, 0.5, 0.52, 2.0, 4.0, 6.2],
            depths: vec![1e-4, 3e-4, 0.0, 2e-4, 5e-4, 1e-4],
        };
        for profile in [even, uneven] {
            for first in [-0.3, 0.0, 0.05, 0.51, 3.0, 6.25, 2.0 * PI - 0.01, 40.0] {
                for step in [1e-4, 2e-3, 0.05] {
                    let angles: Vec<f64> = (0..121).map(|i| first + i as f64 * step).collect();
                    let mut walked = vec![0.5; angles.len()];
                    profile.add_depths(angles.iter().copied(), &mut walked);
                    for (a, w) in angles.iter().zip(&walked) {
                        assert_eq!(*w, 0.5 + profile.depth(*a), "angle {a}, from {first} by {step}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_grid_guess_finds_what_bisection_finds() {
        let even: Vec<f64> = (0..360).map(|i| i as f64 * PI / 180.0).collect();
        let uneven: Vec<f64> = (0..50).map(|i| (i as f64 / 50.0).powi(2) * 2.0 * PI).collect();
        for angles in [even, uneven] {
            let p = WheelProfile {
                depths: vec![0.0; angles.len()],
                angles,
            };
            for i in 0..2000 {
                let a = i as f64 * 2.0 * PI / 1999.0;
                assert_eq!(p.first_after(a), p.angles.partition_point(|&x| x <= a), "{a}");
            }
            for &a in &p.angles {
                assert_eq!(
                    p.first_after(a),
                    p.angles.partition_point(|&x| x <= a),
                    "grid {a}"
                );
            }
        }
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
