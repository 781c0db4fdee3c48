//! Natural frequencies and mode shapes (Dong 1994, chapter 3).
//!
//! Solves `K x = omega^2 M x` (eq 3.2) for a structure whose stiffness may be
//! singular (a free-free tie or wheelset: rigid-body modes) and whose mass
//! may be singular too (the Euler switch drops the rotary inertia, so the
//! rotation freedoms carry no mass). Instead of the thesis's soft springs
//! (Fig 3.1), which perturb the lowest modes, a spectral shift is exact:
//! with `A = K + sigma M` positive definite for `sigma > 0`, the problem
//! `M x = mu A x` is symmetric-definite, `mu = 1 / (omega^2 + sigma)`, and
//! massless freedoms give `mu = 0` (infinite frequency) and drop out.
//! `A = L L^T` (Cholesky), `B = L^-1 M L^-T`, `B y = mu y`, `x = L^-T y`.
//! Both matrices are first scaled symmetrically by `diag(A)^-1/2`.
//!
//! A dense solver is used: modal models here have up to a few thousand
//! freedoms, where a dense symmetric eigensolver is exact and quick.

use crate::model::assembly::{Assembler, BeamMesh, DofCounter, EndCondition, Link, SystemMatrices, Target};
use crate::model::beam;
use crate::model::track::Track;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Mat, Par, Side};

/// Errors of the eigen solution.
#[derive(Debug, thiserror::Error)]
pub enum ModalError {
    #[error("the shifted stiffness K + sigma M is not positive definite: a mechanism without mass")]
    NotPositiveDefinite,
    #[error("the symmetric eigensolver did not converge")]
    NoConvergence,
    #[error("the wheel at x = {x} m is not on the rail")]
    WheelOffRail { x: f64 },
    #[error(
        "the eigensolution gave a frequency of {frequency:.3e} Hz: the stiffnesses and masses are too \
         far out of proportion to solve"
    )]
    IllConditioned { frequency: f64 },
}

/// One natural mode.
#[derive(Clone, Debug)]
pub struct Mode {
    pub frequency_hz: f64,
    /// Mass-normalised shape over the model's freedoms.
    pub shape: Vec<f64>,
}

/// The problem `K x = omega^2 M x` reduced to the standard symmetric form
/// `B y = mu y` (module doc).
struct Reduced {
    sigma: f64,
    scale: Vec<f64>,
    l: Mat<f64>,
    b: Mat<f64>,
}

impl Reduced {
    fn new(stiffness: &Mat<f64>, mass: &Mat<f64>) -> Result<Self, ModalError> {
        let n = stiffness.nrows();
        let sigma = shift(stiffness, mass);
        let a = Mat::from_fn(n, n, |i, j| stiffness[(i, j)] + sigma * mass[(i, j)]);
        let scale: Vec<f64> = (0..n)
            .map(|i| 1.0 / a[(i, i)].abs().max(f64::MIN_POSITIVE).sqrt())
            .collect();
        let a = Mat::from_fn(n, n, |i, j| a[(i, j)] * scale[i] * scale[j]);
        let mut b = Mat::from_fn(n, n, |i, j| mass[(i, j)] * scale[i] * scale[j]);
        let l = a
            .llt(Side::Lower)
            .map_err(|_| ModalError::NotPositiveDefinite)?
            .L()
            .to_owned();
        // B <- L^-1 B L^-T, using the symmetry of B: L^-1 (L^-1 B)^T
        solve_lower_triangular_in_place(l.as_ref(), b.as_mut(), Par::Seq);
        let mut bt = b.transpose().to_owned();
        solve_lower_triangular_in_place(l.as_ref(), bt.as_mut(), Par::Seq);
        Ok(Self {
            sigma,
            scale,
            l,
            b: symmetrise(&bt),
        })
    }

    /// Frequency (Hz) of the eigenvalue `mu`, `None` for a massless freedom.
    fn frequency_hz(&self, mu: f64, mu_max: f64) -> Option<f64> {
        if mu <= mu_max * 1e-13 {
            return None;
        }
        let omega2 = 1.0 / mu - self.sigma;
        Some(omega2.abs().sqrt().copysign(omega2) / (2.0 * std::f64::consts::PI))
    }

    /// The shape `x = D L^-T y` of the eigenvector `y`.
    fn shape(&self, y: faer::ColRef<'_, f64>) -> Vec<f64> {
        let mut x = y.to_owned();
        solve_upper_triangular_in_place(self.l.transpose(), x.as_mat_mut(), Par::Seq);
        (0..x.nrows()).map(|i| x[i] * self.scale[i]).collect()
    }
}

/// Natural modes in increasing frequency, at most `count` of them (rigid-body
/// modes included, as near-zero frequencies).
pub fn natural_modes(stiffness: &Mat<f64>, mass: &Mat<f64>, count: usize) -> Result<Vec<Mode>, ModalError> {
    let r = Reduced::new(stiffness, mass)?;
    let evd =
        r.b.self_adjoint_eigen(Side::Lower)
            .map_err(|_| ModalError::NoConvergence)?;
    let (mu, y) = (evd.S().column_vector(), evd.U());
    let n = mu.nrows();
    let mu_max = mu[n - 1];
    // eigenvalues ascending: the largest mu are the lowest frequencies
    Ok((0..n)
        .rev()
        .map_while(|k| {
            r.frequency_hz(mu[k], mu_max).map(|frequency_hz| Mode {
                frequency_hz,
                shape: r.shape(y.col(k)),
            })
        })
        .take(count)
        .collect())
}

/// The lowest `count` natural frequencies (Hz) alone, without shapes.
pub fn natural_frequencies(
    stiffness: &Mat<f64>,
    mass: &Mat<f64>,
    count: usize,
) -> Result<Vec<f64>, ModalError> {
    let r = Reduced::new(stiffness, mass)?;
    let mut mu =
        r.b.self_adjoint_eigenvalues(Side::Lower)
            .map_err(|_| ModalError::NoConvergence)?;
    mu.reverse();
    let mu_max = mu.first().copied().unwrap_or(0.0);
    Ok(mu
        .iter()
        .map_while(|&m| r.frequency_hz(m, mu_max))
        .take(count)
        .collect())
}

fn symmetrise(m: &Mat<f64>) -> Mat<f64> {
    let n = m.nrows();
    Mat::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

/// A shift of the order of the structure's own stiffness-to-mass scale,
/// `trace(K) / trace(M)` times a small factor, so that `K + sigma M` is well
/// conditioned and rigid-body modes resolve to near zero.
fn shift(k: &Mat<f64>, m: &Mat<f64>) -> f64 {
    let n = k.nrows();
    let (mut tk, mut tm) = (0.0, 0.0);
    for i in 0..n {
        tk += k[(i, i)];
        tm += m[(i, i)];
    }
    if tm > 0.0 { 1e-6 * tk / tm } else { 1.0 }
}

/// A wheel rigidly attached to the rail (infinite contact stiffness,
/// section 3.3.1), optionally carrying a sprung mass on a spring (Fig 3.9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttachedWheel {
    /// Position along the rail (m).
    pub x: f64,
    pub mass: f64,
    /// Sprung mass on the primary spring: (mass kg, stiffness N/m).
    pub sprung: Option<(f64, f64)>,
}

/// A linear structure ready for modal analysis.
#[derive(Clone, Debug)]
pub struct ModalModel {
    pub matrices: SystemMatrices,
    /// The main beam (the rail, or the lone beam), for mode-shape output.
    pub line: BeamMesh,
}

impl ModalModel {
    /// A lone beam (a tie, an axle) with the given end conditions.
    pub fn beam(
        nodes: Vec<f64>,
        elements: Vec<beam::ElementProperties>,
        start: EndCondition,
        finish: EndCondition,
    ) -> Self {
        let mut mesh = BeamMesh::new(nodes, elements);
        let mut counter = DofCounter::default();
        mesh.number_all(&mut counter, start, finish);
        let mut asm = Assembler::default();
        mesh.assemble_into(&mut asm);
        Self {
            matrices: asm.finish(counter.count()),
            line: mesh,
        }
    }

    /// The track alone.
    pub fn track(track: &Track) -> Self {
        Self {
            matrices: track.matrices.clone(),
            line: track.rails[0].clone(),
        }
    }

    /// The track with wheels attached at the contact points: each wheel
    /// mass moves with the rail at `x` (`u_w = alpha(x) . eta`), each sprung
    /// mass is an extra freedom on its spring.
    pub fn track_with_wheels(track: &Track, wheels: &[AttachedWheel]) -> Result<Self, ModalError> {
        let n_track = track.dof();
        let n_sprung = wheels.iter().filter(|w| w.sprung.is_some()).count();
        let n = n_track + n_sprung;
        let mut asm = Assembler::default();
        asm.add_matrix(Target::Mass, &track.matrices.mass);
        asm.add_matrix(Target::Damping, &track.matrices.damping);
        asm.add_matrix(Target::Stiffness, &track.matrices.stiffness);
        let mut next_sprung = n_track;
        for w in wheels {
            let (e, xi) = track.rails[0]
                .locate(w.x)
                .ok_or(ModalError::WheelOffRail { x: w.x })?;
            let alpha = beam::shape_functions(xi, track.rails[0].element_length(e)).alpha;
            let mut links: [Link; 9] = [None; 9];
            links[..8].copy_from_slice(&track.rails[0].element_links(e));
            asm.add_coupling(Target::Mass, &links[..8], &alpha, w.mass);
            if let Some((m_s, k_1)) = w.sprung {
                links[8] = Some(next_sprung);
                let mut weights = [0.0; 9];
                weights[..8].copy_from_slice(&alpha);
                weights[8] = -1.0;
                asm.add_coupling(Target::Stiffness, &links, &weights, k_1);
                asm.add_diagonal(Target::Mass, next_sprung, m_s);
                next_sprung += 1;
            }
        }
        Ok(Self {
            matrices: asm.finish(n),
            line: track.rails[0].clone(),
        })
    }

    /// Number of freedoms.
    pub fn dof(&self) -> usize {
        self.matrices.dof()
    }

    /// The lowest `count` modes.
    pub fn modes(&self, count: usize) -> Result<Vec<Mode>, ModalError> {
        natural_modes(
            &self.matrices.stiffness.to_dense(),
            &self.matrices.mass.to_dense(),
            count,
        )
    }

    /// The lowest `count` frequencies (Hz), without shapes (faster).
    pub fn frequencies(&self, count: usize) -> Result<Vec<f64>, ModalError> {
        natural_frequencies(
            &self.matrices.stiffness.to_dense(),
            &self.matrices.mass.to_dense(),
            count,
        )
    }
}

/// Eq 7.1, the Euler estimate of the pinned-pinned frequency of a rail on
/// supports `spacing` apart: `f = (pi / L_t)^2 sqrt(E I / m) / 2 pi`.
pub fn pinned_pinned_euler_estimate_hz(section: &beam::Section, spacing: f64) -> f64 {
    let pi = std::f64::consts::PI;
    (pi / spacing).powi(2) * (section.bending_rigidity() / section.mass_per_length()).sqrt() / (2.0 * pi)
}

/// The rail's pinned-pinned mode among `modes` of a discretely supported
/// `track`: the rail bends with a wavelength of two spans and nodes over the
/// ties (Dong 1994, section 1.2 and eq 7.1). Of the modes in which the rail
/// moves at the midspans at least five times more than any tie, between 0.4
/// and 1.1 times the eq 7.1 estimate (an upper bound: Euler theory is
/// stiffer), it is the one whose RMS rail deflection over the inner ties is
/// the smallest fraction (under 0.3) of that at the inner midspans. Ties
/// within three spacings of a rail end are left out.
pub fn pinned_pinned_hz(track: &Track, modes: &[Mode]) -> Option<f64> {
    let ties = track.ties.get(3..track.ties.len().checked_sub(3)?)?;
    if ties.len() < 2 {
        return None;
    }
    let xs: Vec<f64> = ties.iter().map(|t| t.x).collect();
    let mids: Vec<f64> = xs.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect();
    let spacing = (xs[xs.len() - 1] - xs[0]) / (xs.len() - 1) as f64;
    let bound = pinned_pinned_euler_estimate_hz(&track.spec.rail.section, spacing);
    let rms = |values: &mut dyn Iterator<Item = f64>| {
        let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
        (sum / n as f64).sqrt()
    };
    let rail_rms = |shape: &[f64], at: &[f64]| {
        rms(&mut at
            .iter()
            .map(|&x| track.rails[0].field(x, shape).map_or(0.0, |f| f.displacement)))
    };
    modes
        .iter()
        .filter(|m| (0.4 * bound..=1.1 * bound).contains(&m.frequency_hz))
        .filter_map(|m| {
            let mid = rail_rms(&m.shape, &mids);
            let tie = rms(&mut ties.iter().map(|t| m.shape[t.seat]));
            let ratio = rail_rms(&m.shape, &xs) / mid;
            (mid > 5.0 * tie && ratio < 0.3).then_some((ratio, m.frequency_hz))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, f)| f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::beam::{BeamTheory, ElementProperties, Section};

    /// Guided-guided Euler beam (slope and shear force zero at both ends):
    /// modes cos(n pi x / L) exactly, with an axial force N (tension
    /// positive) `omega^2 = (EI k^4 + N k^2) / m`, `k = n pi / L`: the
    /// geometric stiffness of eq 2.20. The compression used shifts omega^2 of
    /// mode 1 by 30%; the Euler switch's finite G (2e13 Pa) leaves a shear
    /// softening of about 1e-4 in f, hence the 5e-4 tolerance.
    #[test]
    fn axial_force_shifts_the_frequencies_as_the_closed_form() {
        let section = Section {
            density: 7850.0,
            ..crate::model::beam::TABLE_4_1_RAIL
        };
        let (length, n_el) = (6.0, 60);
        let m = section.mass_per_length();
        let ei = section.bending_rigidity();
        for axial in [0.0, -4.0e5, 1.0e6] {
            let mut p = ElementProperties::bare(section, BeamTheory::Euler);
            p.axial_force = axial;
            let nodes: Vec<f64> = (0..=n_el).map(|i| length * i as f64 / n_el as f64).collect();
            let model = ModalModel::beam(
                nodes,
                vec![p; n_el],
                EndCondition::Symmetric,
                EndCondition::Symmetric,
            );
            let f = model.frequencies(4).unwrap();
            assert!(f[0].abs() < 1e-3, "rigid translation first: {f:?}");
            for (n, fe) in f.iter().enumerate().skip(1) {
                let k = n as f64 * std::f64::consts::PI / length;
                let exact = ((ei * k.powi(4) + axial * k * k) / m).sqrt() / (2.0 * std::f64::consts::PI);
                assert!(
                    ((fe - exact) / exact).abs() < 5e-4,
                    "N = {axial}, mode {n}: {fe} vs {exact}"
                );
            }
        }
    }
}
