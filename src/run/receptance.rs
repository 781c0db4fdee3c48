//! Track receptance: what a track engineer's hammer test measures, the
//! rail's (or a tie's) displacement per unit harmonic force against
//! frequency, by direct frequency response of the FE track:
//!
//! ```text
//! (K - omega^2 M + i omega C) w = F,    H(omega) = w_response / F_drive
//! ```
//!
//! with the track's own mass, damping and stiffness (Dong 1994, sections
//! 2.2-2.3: rail, pads, ties, ballast; every support closed, as in the
//! small-amplitude response about the loaded track). A force or a response
//! on the rail at `x` is spread on the element there by its Hermite shape
//! functions, the consistent load of a point force, so a point receptance
//! is symmetric (reciprocity) and the value at `x` is the FE field's. A
//! point on a tie is its rail-seat freedom.
//!
//! The closed form it is checked against ([`InfiniteBeam`]): an infinite
//! Timoshenko (or Euler-Bernoulli) beam on a damped Winkler foundation
//! under a point harmonic force, the thesis's TBEF and EBEF tracks (section
//! 3.3, chapter 6), by the inverse Fourier transform in the wavenumber.

use crate::model::assembly::{BeamMesh, SystemMatrices};
use crate::model::beam;
use crate::model::track::{Line, Track};
use crate::scenario::site::Site;
use faer::c64;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, Triplet};
use std::f64::consts::PI;

/// Where a force is applied or a response taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Point {
    /// On rail `rail` (0, or with coupled rails 0 the left and 1 the right)
    /// at `x` (m, the track's coordinates).
    Rail { rail: usize, x: f64 },
    /// On tie `tie` (0-based) at its rail seat under rail `rail`.
    Tie { tie: usize, rail: usize },
}

/// A point the track does not have.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReceptanceError {
    #[error("x = {x} m is not on the rail, which runs from {from} m to {to} m")]
    OffRail { x: f64, from: f64, to: f64 },
    #[error("tie {tie}: the track has ties 0 to {last}")]
    NoSuchTie { tie: usize, last: usize },
    #[error("rail {rail}: the track has {rails} rail(s) (two only with coupled rails)")]
    NoSuchRail { rail: usize, rails: usize },
    #[error("a frequency must be a finite number > 0 Hz (got {0})")]
    BadFrequency(f64),
    #[error("the dynamic stiffness at {0} Hz cannot be factorised: the track is unsupported there")]
    Singular(f64),
}

/// The track a hammer test on `site` excites: the site's own track and
/// boundary (a continuous site, or `extra_ties = 0`), or a discrete site's
/// ties with `extra_ties` more laid beyond each end as the site's own
/// (with the window's end damping and boundary springs,
/// [`crate::model::track::Line::window`]), so that the waves leaving the
/// site die out instead of reflecting off its ends. Tie `k` of the site is
/// tie `k + extra_ties` of the track.
pub fn hammer_track(site: &Site, extra_ties: usize) -> Track {
    match Line::new(site.track.clone()) {
        Some(line) if extra_ties > 0 => {
            let count = site.track.support.ties().len() + 2 * extra_ties;
            Track::build(line.window(-(extra_ties as i64), count))
        }
        _ => Track::build(site.track.clone()),
    }
}

/// The global freedoms and weights that make up the displacement at
/// `point` (and the consistent load of a unit force there).
fn weights(track: &Track, point: &Point) -> Result<Vec<(usize, f64)>, ReceptanceError> {
    let rails = track.rails.len();
    match *point {
        Point::Rail { rail, .. } | Point::Tie { rail, .. } if rail >= rails => {
            Err(ReceptanceError::NoSuchRail { rail, rails })
        }
        Point::Rail { rail, x } => rail_weights(&track.rails[rail], x),
        Point::Tie { tie, rail } => {
            let last = track.ties.iter().map(|t| t.tie).max();
            let seat = track.ties.iter().find(|t| t.tie == tie && t.rail == rail);
            seat.map(|t| vec![(t.seat, 1.0)])
                .ok_or(ReceptanceError::NoSuchTie {
                    tie,
                    last: last.unwrap_or(0),
                })
        }
    }
}

/// The Hermite weights of the rail's displacement at `x` on its element.
fn rail_weights(mesh: &BeamMesh, x: f64) -> Result<Vec<(usize, f64)>, ReceptanceError> {
    let (e, xi) = mesh.locate(x).ok_or(ReceptanceError::OffRail {
        x,
        from: mesh.nodes[0],
        to: mesh.nodes[mesh.nodes.len() - 1],
    })?;
    let value = beam::hermite(xi, mesh.element_length(e)).value;
    let links = mesh.element_links(e);
    Ok(beam::U_DOFS
        .iter()
        .zip(value)
        .filter_map(|(&k, a)| links[k].map(|g| (g, a)))
        .collect())
}

/// The receptance `H(f)` (m/N) between a unit force at `drive` and the
/// displacement at `response`, at each frequency of `frequencies_hz`: one
/// sparse complex LU of the dynamic stiffness a frequency, its ordering
/// analysed once.
pub fn receptance(
    track: &Track,
    drive: &Point,
    response: &Point,
    frequencies_hz: &[f64],
) -> Result<Vec<c64>, ReceptanceError> {
    let (force, read) = (weights(track, drive)?, weights(track, response)?);
    if let Some(&f) = frequencies_hz.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
        return Err(ReceptanceError::BadFrequency(f));
    }
    let n = track.matrices.dof();
    let mut symbolic = None;
    let mut out = Vec::with_capacity(frequencies_hz.len());
    for &f in frequencies_hz {
        let a = dynamic_stiffness(&track.matrices, 2.0 * PI * f);
        let symbolic = match &symbolic {
            Some(s) => s,
            None => {
                symbolic.insert(SymbolicLu::try_new(a.symbolic()).map_err(|_| ReceptanceError::Singular(f))?)
            }
        };
        let lu = Lu::try_new_with_symbolic(symbolic.clone(), a.as_ref())
            .map_err(|_| ReceptanceError::Singular(f))?;
        let mut rhs = faer::Mat::<c64>::zeros(n, 1);
        for &(g, w) in &force {
            rhs[(g, 0)] += c64::new(w, 0.0);
        }
        let w = lu.solve(&rhs);
        let h: c64 = read.iter().map(|&(g, a)| w[(g, 0)] * a).sum();
        if !(h.re.is_finite() && h.im.is_finite()) {
            return Err(ReceptanceError::Singular(f));
        }
        out.push(h);
    }
    Ok(out)
}

/// `K - omega^2 M + i omega C`, complete (both triangles).
fn dynamic_stiffness(m: &SystemMatrices, omega: f64) -> SparseColMat<usize, c64> {
    let n = m.dof();
    let mut entries = Vec::new();
    let mut add = |matrix: &SparseColMat<usize, f64>, scale: c64| {
        let (pattern, values) = (matrix.symbolic(), matrix.val());
        for col in 0..n {
            let stored = pattern.col_ptr()[col]..pattern.col_ptr()[col + 1];
            for (&row, &v) in pattern.row_idx()[stored.clone()].iter().zip(&values[stored]) {
                entries.push(Triplet::new(row, col, scale * v));
            }
        }
    };
    add(&m.stiffness, c64::new(1.0, 0.0));
    add(&m.mass, c64::new(-omega * omega, 0.0));
    add(&m.damping, c64::new(0.0, omega));
    SparseColMat::try_new_from_triplets(n, n, &entries).expect("the indices are the matrices' own")
}

/// `count` frequencies from `from_hz` to `to_hz`, evenly spaced on a log
/// scale (a hammer test's usual axis), both ends included.
pub fn log_spaced(from_hz: f64, to_hz: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![from_hz],
        _ => (0..count)
            .map(|i| from_hz * (to_hz / from_hz).powf(i as f64 / (count - 1) as f64))
            .collect(),
    }
}

/// The peaks of a magnitude curve: the frequencies (refined by a parabola
/// through the three samples about each local maximum, in log frequency)
/// where `|H|` is larger than both neighbours.
pub fn peaks(frequencies_hz: &[f64], h: &[c64]) -> Vec<f64> {
    let mag: Vec<f64> = h.iter().map(|v| v.norm()).collect();
    (1..mag.len().saturating_sub(1))
        .filter(|&i| mag[i] > mag[i - 1] && mag[i] >= mag[i + 1])
        .map(|i| {
            let (x0, x1, x2) = (
                frequencies_hz[i - 1].ln(),
                frequencies_hz[i].ln(),
                frequencies_hz[i + 1].ln(),
            );
            let (y0, y1, y2) = (mag[i - 1], mag[i], mag[i + 1]);
            let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
            let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
            let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
            if a < 0.0 {
                (-b / (2.0 * a)).exp()
            } else {
                frequencies_hz[i]
            }
        })
        .collect()
}

/// A wheel on the rail, for the coupled wheel/rail resonance: an unsprung
/// mass (Model I, eq 2.1) on the contact's linearised stiffness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelOnRail {
    /// The unsprung mass (kg).
    pub mass: f64,
    /// The contact's stiffness (N/m), or `None` for a wheel held rigidly
    /// to the rail (as `modes --wheel` attaches it).
    pub contact_stiffness: Option<f64>,
}

impl WheelOnRail {
    /// The wheel's receptance at `f` (Hz): a free mass, `-1 / (M omega^2)`.
    pub fn receptance(&self, f: f64) -> c64 {
        c64::new(-1.0 / (self.mass * (2.0 * PI * f).powi(2)), 0.0)
    }

    /// The contact spring's receptance, `1 / k_H`.
    pub fn contact_receptance(&self) -> c64 {
        c64::new(self.contact_stiffness.map_or(0.0, |k| 1.0 / k), 0.0)
    }

    /// `H_w + H_c + H_r` at `f` for the rail's receptance `rail`: zero at a
    /// coupled resonance, where the wheel and the track through the contact
    /// spring vibrate with no force from outside (the frequency equation of
    /// the wheel-track system; eq 3.13 estimates its first root).
    pub fn coupled(&self, f: f64, rail: c64) -> c64 {
        self.receptance(f) + self.contact_receptance() + rail
    }
}

/// The coupled wheel/rail resonances of `wheel` on the rail at `at`: the
/// local minima of `|H_w + H_c + H_r|` over `frequencies_hz` (with the
/// rail's receptance `rail` there) where the wheel's part and the track's
/// cancel (the sum smaller than either: a crossing of the two curves, not
/// a dip of the rail's), each refined by a golden-section search between
/// its neighbours with a solve at each trial frequency, to a relative 1e-6.
pub fn coupled_resonances(
    track: &Track,
    at: &Point,
    wheel: &WheelOnRail,
    frequencies_hz: &[f64],
    rail: &[c64],
) -> Result<Vec<f64>, ReceptanceError> {
    let sum: Vec<f64> = frequencies_hz
        .iter()
        .zip(rail)
        .map(|(&f, &h)| wheel.coupled(f, h).norm())
        .collect();
    let mismatch = |f: f64| -> Result<f64, ReceptanceError> {
        let h = receptance(track, at, at, &[f])?[0];
        Ok(wheel.coupled(f, h).norm())
    };
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let mut found = Vec::new();
    let cancels = |i: usize| {
        let track_part = (rail[i] + wheel.contact_receptance()).norm();
        sum[i] < track_part && sum[i] < wheel.receptance(frequencies_hz[i]).norm()
    };
    let minima = (1..sum.len().saturating_sub(1)).filter(|&i| sum[i] < sum[i - 1] && sum[i] <= sum[i + 1]);
    for i in minima.filter(|&i| cancels(i)) {
        let (mut a, mut b) = (frequencies_hz[i - 1], frequencies_hz[i + 1]);
        let (mut c, mut d) = (b - golden * (b - a), a + golden * (b - a));
        let (mut fc, mut fd) = (mismatch(c)?, mismatch(d)?);
        while b - a > 1e-6 * b {
            if fc < fd {
                (b, d, fd) = (d, c, fc);
                c = b - golden * (b - a);
                fc = mismatch(c)?;
            } else {
                (a, c, fc) = (c, d, fd);
                d = a + golden * (b - a);
                fd = mismatch(d)?;
            }
        }
        found.push((a + b) / 2.0);
    }
    Ok(found)
}

/// An infinite uniform beam on a damped Winkler foundation (the thesis's
/// TBEF, or with `shear_stiffness = None` its EBEF), for the closed-form
/// point receptance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InfiniteBeam {
    /// Bending rigidity `E I` (N m^2).
    pub bending_rigidity: f64,
    /// Shear rigidity `kappa G A` (N), or `None` for Euler-Bernoulli.
    pub shear_stiffness: Option<f64>,
    /// Mass per length `rho A` (kg/m).
    pub mass_per_length: f64,
    /// Rotary inertia per length `rho I` (kg m), Timoshenko only.
    pub rotary_inertia: f64,
    /// Foundation stiffness and damping per length (N/m^2, N s/m^2).
    pub foundation_stiffness: f64,
    pub foundation_damping: f64,
}

impl InfiniteBeam {
    /// The point receptance at frequency `f` (Hz), m/N.
    ///
    /// With `w, phi ~ exp(i (xi x + omega t))`, the Timoshenko equations
    /// `kGA (w'' - phi') - k~ w + F delta(x) = 0` and
    /// `EI phi'' + kGA (w' - phi) + rho I omega^2 phi = 0`
    /// (`k~ = k + i omega c - rho A omega^2`) give
    /// `W(xi) = N(s) / D(s)` in `s = xi^2`, with
    /// `N = EI s + kGA - rho I omega^2` and
    /// `D = kGA EI s^2 + (k~ EI - kGA rho I omega^2) s + k~ (kGA - rho I omega^2)`.
    /// Partial fractions over the roots `s_j` of `D` and
    /// `(1/2 pi) int dxi / (xi^2 - s) = i / (2 sqrt s)` (the root with a
    /// positive imaginary part, the wave that decays away from the force)
    /// give `w(0)`. Euler-Bernoulli: `W = 1 / (EI xi^4 + k~)`, the same
    /// way, which is `1 / (8 EI lambda^3)`, `lambda^4 = k~ / (4 EI)`.
    pub fn point_receptance(&self, f: f64) -> c64 {
        let omega = 2.0 * PI * f;
        let ei = self.bending_rigidity;
        let k = c64::new(
            self.foundation_stiffness - self.mass_per_length * omega * omega,
            omega * self.foundation_damping,
        );
        let half_integral = |s: c64| {
            let mut q = s.sqrt();
            if q.im < 0.0 {
                q = -q;
            }
            c64::new(0.0, 1.0) / (q * 2.0)
        };
        match self.shear_stiffness {
            None => {
                // EI s^2 + k = 0: s = +- i sqrt(k / EI)
                let r = (-k / ei).sqrt();
                let (s1, s2) = (r, -r);
                (half_integral(s1) / (s1 - s2) + half_integral(s2) / (s2 - s1)) / ei
            }
            Some(kga) => {
                let ri = self.rotary_inertia * omega * omega;
                let a = c64::new(kga * ei, 0.0);
                let b = k * ei - kga * ri;
                let c = k * (kga - ri);
                let disc = (b * b - a * c * 4.0).sqrt();
                let (s1, s2) = ((-b + disc) / (a * 2.0), (-b - disc) / (a * 2.0));
                let numerator = |s: c64| s * ei + (kga - ri);
                (numerator(s1) / (s1 - s2) * half_integral(s1)
                    + numerator(s2) / (s2 - s1) * half_integral(s2))
                    / a
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rail() -> InfiniteBeam {
        InfiniteBeam {
            bending_rigidity: 2.07e11 * 3.95e-5,
            shear_stiffness: Some(0.34 * 8.1e10 * 8.61e-3),
            mass_per_length: 67.57,
            rotary_inertia: 7850.0 * 3.95e-5,
            foundation_stiffness: 5.0e7,
            foundation_damping: 5.0e4,
        }
    }

    #[test]
    fn the_euler_closed_form_is_the_static_winkler_deflection_at_low_frequency() {
        let b = InfiniteBeam {
            shear_stiffness: None,
            foundation_damping: 0.0,
            ..rail()
        };
        // static: w = F beta / (2 k), beta = (k / 4 EI)^(1/4) (Hetenyi)
        let beta = (b.foundation_stiffness / (4.0 * b.bending_rigidity)).powf(0.25);
        let static_w = beta / (2.0 * b.foundation_stiffness);
        let h = b.point_receptance(1e-3);
        assert!(
            (h.re / static_w - 1.0).abs() < 1e-9 && h.im.abs() < 1e-9 * static_w,
            "{h}"
        );
    }

    #[test]
    fn the_timoshenko_closed_form_tends_to_euler_as_shear_stiffens() {
        let stiff = InfiniteBeam {
            shear_stiffness: Some(1e18),
            rotary_inertia: 0.0,
            ..rail()
        };
        let euler = InfiniteBeam {
            shear_stiffness: None,
            ..rail()
        };
        for f in [20.0, 200.0, 1000.0, 3000.0] {
            let (t, e) = (stiff.point_receptance(f), euler.point_receptance(f));
            assert!((t - e).norm() < 1e-6 * e.norm(), "{f} Hz: {t} against {e}");
            // damping takes energy: the phase lags, Im H < 0
            assert!(e.im < 0.0, "{f} Hz: {e}");
        }
        // shear makes the rail softer at high frequency
        assert!(rail().point_receptance(3000.0).norm() > euler.point_receptance(3000.0).norm());
    }
}

#[cfg(test)]
mod against_closed_form {
    use super::*;

    /// A 120 m rail on a damped Winkler foundation, 5 mm elements: long
    /// enough that the waves of 20 Hz to 3 kHz die out before the ends
    /// (60 m reflects 1.8% back at 3 kHz). The elements are this short for
    /// the Timoshenko rail: a point force kinks its deflection (the slope
    /// jumps by `F / kappa G A` under it), which the C1 elements of the
    /// thesis smooth over an element, so its point receptance converges
    /// as the element length: 6.3% off at 3 kHz with 4 cm elements, 1.3%
    /// with 1 cm, 0.7% with 5 mm. The Euler rail has no kink: 0.08% off
    /// with 4 cm.
    fn beam_on_foundation(theory: &str) -> Track {
        let text = format!(
            "[site]\nname = \"beam on foundation\"\nsource = \"test\"\n\
             [rail]\nyoung_pa = 2.07e11\nshear_pa = 8.1e10\nshear_coefficient = 0.34\narea_m2 = 8.61e-3\n\
             second_moment_m4 = 3.95e-5\nmass_per_length_kg_per_m = 67.59\ntheory = \"{theory}\"\n\
             [track]\nsupport = \"continuous\"\nlength_m = 120.0\nelement_length_m = 0.005\n\
             [foundation]\nstiffness_n_per_m2 = 5.0e7\ndamping_n_s_per_m2 = 5.0e4\n"
        );
        Track::build(Site::parse(&text, "beam.toml").unwrap().track)
    }

    #[test]
    fn the_fe_receptance_of_a_long_beam_on_foundation_is_the_infinite_beams_within_1_percent() {
        let frequencies = log_spaced(20.0, 3000.0, 25);
        for (theory, shear) in [
            ("timoshenko", 0.34 * 8.1e10),
            ("euler", 0.34 * beam::EULER_SWITCH_SHEAR_PA),
        ] {
            let track = beam_on_foundation(theory);
            let section = track.spec.rail.section;
            let exact = InfiniteBeam {
                bending_rigidity: section.bending_rigidity(),
                shear_stiffness: Some(shear * section.area),
                mass_per_length: section.mass_per_length(),
                rotary_inertia: if theory == "euler" {
                    0.0
                } else {
                    section.density * section.second_moment
                },
                foundation_stiffness: 5.0e7,
                foundation_damping: 5.0e4,
            };
            let at = Point::Rail { rail: 0, x: 60.0 }; // a node
            let fe = receptance(&track, &at, &at, &frequencies).unwrap();
            let worst = frequencies
                .iter()
                .zip(&fe)
                .map(|(&f, h)| {
                    (
                        (h - exact.point_receptance(f)).norm() / exact.point_receptance(f).norm(),
                        f,
                    )
                })
                .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
            assert!(
                worst.0 < 0.01,
                "{theory}: {:.3}% off at {:.0} Hz",
                100.0 * worst.0,
                worst.1
            );
            eprintln!("{theory}: worst {:.4}% at {:.0} Hz", 100.0 * worst.0, worst.1);
        }
    }
}

#[cfg(test)]
mod against_modes {
    use super::*;
    use crate::run::modes;
    use crate::scenario::presets::{ModalSubject, builtin_site};

    #[test]
    fn the_midspan_receptance_peaks_at_the_pinned_pinned_mode_of_modes() {
        for file in ["cp-mountain-sub.toml", "br-newton-clark.toml"] {
            let site = builtin_site(file).unwrap();
            let subject = ModalSubject::Track {
                site: Box::new(site.clone()),
                wheels: vec![],
            };
            let pinned_pinned = modes::analyse(&subject, 1, false).unwrap().pinned_pinned.unwrap();
            let ties = site.track.support.ties();
            let middle = ties.len() / 2;
            let midspan = Point::Rail {
                rail: 0,
                x: (ties[middle].x + ties[middle + 1].x) / 2.0,
            };
            let frequencies = log_spaced(0.7 * pinned_pinned, 1.3 * pinned_pinned, 121);
            // the track `modes` analyses: the site's own, with its boundary
            let h = receptance(&hammer_track(&site, 0), &midspan, &midspan, &frequencies).unwrap();
            let peak = peaks(&frequencies, &h)
                .into_iter()
                .min_by(|a, b| (a - pinned_pinned).abs().total_cmp(&(b - pinned_pinned).abs()))
                .unwrap();
            let off = peak / pinned_pinned - 1.0;
            assert!(
                off.abs() < 0.01,
                "{file}: peak {peak:.1} Hz, modes {pinned_pinned:.1} Hz"
            );
            eprintln!(
                "{file}: receptance peak {peak:.1} Hz, modes {pinned_pinned:.1} Hz ({:+.3}%)",
                100.0 * off
            );
        }
    }

    #[test]
    fn a_point_receptance_is_reciprocal_and_bad_points_are_named() {
        let site = builtin_site("cp-mountain-sub.toml").unwrap();
        let track = hammer_track(&site, 10);
        let (a, b) = (Point::Rail { rail: 0, x: 3.1 }, Point::Rail { rail: 0, x: 4.0 });
        let f = [150.0, 900.0];
        let (ab, ba) = (
            receptance(&track, &a, &b, &f).unwrap(),
            receptance(&track, &b, &a, &f).unwrap(),
        );
        for (p, q) in ab.iter().zip(&ba) {
            assert!((p - q).norm() < 1e-9 * p.norm(), "{p} against {q}");
        }
        assert!(matches!(
            receptance(&track, &Point::Rail { rail: 0, x: 1e4 }, &a, &f),
            Err(ReceptanceError::OffRail { .. })
        ));
        assert!(matches!(
            receptance(&track, &Point::Tie { tie: 999, rail: 0 }, &a, &f),
            Err(ReceptanceError::NoSuchTie { .. })
        ));
        assert!(matches!(
            receptance(&track, &a, &a, &[-5.0]),
            Err(ReceptanceError::BadFrequency(_))
        ));
    }
}

#[cfg(test)]
mod coupled_wheel {
    use super::*;
    use crate::model::modal::AttachedWheel;
    use crate::run::modes;
    use crate::scenario::presets::{ModalSubject, builtin_site};

    #[test]
    fn a_rigid_wheels_coupled_resonance_is_the_mode_of_the_wheel_on_the_track() {
        // Fig 3.9's track, a 900 kg wheel rigidly on the rail at 8.12 m:
        // the zero of H_w + H_r is the first mode `modes --wheel` finds
        let site = builtin_site("fig-3-9-car-wheel-track.toml").unwrap();
        let subject = ModalSubject::Track {
            site: Box::new(site.clone()),
            wheels: vec![AttachedWheel {
                x: 8.12,
                mass: 900.0,
                sprung: None,
            }],
        };
        let mode = modes::analyse(&subject, 1, false).unwrap().frequencies[0];
        let track = hammer_track(&site, 0);
        let at = Point::Rail { rail: 0, x: 8.12 };
        let frequencies = log_spaced(20.0, 120.0, 41);
        let rail = receptance(&track, &at, &at, &frequencies).unwrap();
        let wheel = WheelOnRail {
            mass: 900.0,
            contact_stiffness: None,
        };
        let found = coupled_resonances(&track, &at, &wheel, &frequencies, &rail).unwrap();
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(
            (found[0] / mode - 1.0).abs() < 1e-4,
            "{} Hz against the mode's {mode} Hz",
            found[0]
        );
        // a contact spring in series softens the coupling: the resonance falls
        let soft = WheelOnRail {
            contact_stiffness: Some(1.0e9),
            ..wheel
        };
        let lower = coupled_resonances(&track, &at, &soft, &frequencies, &rail).unwrap();
        assert!(lower[0] < found[0], "{lower:?} against {found:?}");
    }
}
