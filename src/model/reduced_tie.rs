//! A beam tie reduced to its rail seats and its lowest fixed-seat modes: the
//! component-mode synthesis of Craig and Bampton (1968, "Coupling of
//! substructures for dynamic analyses", AIAA J. 6(7)).
//!
//! The tie beam of [`crate::model::tie`] (its half under one rail, or the
//! whole tie under two) has the freedoms `q = (q_b, q_i)`: the vertical
//! displacement of each rail seat (`q_b`, where the pad acts) and every other
//! nodal freedom (`q_i`). Its motion is approximated as
//!
//! `q = T p`,  `T = [[I, 0], [Psi, Phi]]`,  `p = (q_b, eta)`,
//!
//! with the static constraint modes `Psi = -K_ii^-1 K_ib` (the shape the
//! beam takes when a seat moves by one and nothing else is loaded: rigid
//! motion, as the bare tie has no other support) and the fixed-interface
//! modes `Phi` (`K_ii phi = omega^2 M_ii phi`, the seats held) up to a
//! cut-off frequency, each normalised to unit modal mass. Every matrix and
//! load of the tie is projected, `K_r = T^T K T` and so on, so the reduced
//! tie is a Rayleigh-Ritz model of the full one: its frequencies lie above
//! the full tie's and converge to them as the cut-off rises (for a mode well
//! below the cut-off, the error falls as the square of their ratio). Kept
//! to `tie.modes_below_hz`, its own frequencies stay within 0.5% of the
//! full tie's up to half of it (tested on the ties of Tables 3.1 and 3.2);
//! close to the cut-off itself it is stiffer, by up to 12%.
//!
//! The component is the bare beam. The ballast, a foundation along the tie
//! (`k_f = K_b / (L / 2)`), is projected as well: `k_f T^T F T` with
//! `F = int N^T N dy` over the half the support owns, and its damping
//! likewise, so one reduction serves every ballast stiffness of a tie type
//! and is built once per tie type ([`crate::model::tie::TieBeam::reduced`]).
//! The tie's weight, the ballast's offset load and the mean displacement
//! over a half (for the ballast force) are the projections of the full
//! tie's consistent vectors (eq 2.17).
//!
//! The rail seats stay physical freedoms, so the pad and fastener couple to
//! the reduced tie exactly as to the full one, and lift-off is unchanged.
//! The tie's pitch is a rigid rotation outside the beam, as in the full model.

use crate::model::assembly::{Assembler, DofCounter};
use crate::model::modal::{ModalError, natural_modes};
use crate::model::tie::{NumberedTie, TieBeam, TieSpan};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use std::ops::Range;

/// A tie reduced by [`ReducedTie::new`]: `seats` interface freedoms, then
/// the retained modes, `n = seats + modes` in all.
#[derive(Clone, Debug)]
pub struct ReducedTie {
    /// Rail seats (interface freedoms): 1 for a half tie, 2 for a whole.
    pub seats: usize,
    /// Frequencies of the retained fixed-seat modes (Hz), ascending.
    pub mode_frequencies_hz: Vec<f64>,
    /// The projected matrices and loads of each half of the tie the
    /// supports own: one for a half tie, the left and right for a whole.
    pub halves: Vec<ReducedHalf>,
}

/// One half of a reduced tie, in the reduced freedoms `p` (row-major
/// `n x n` matrices).
#[derive(Clone, Debug)]
pub struct ReducedHalf {
    pub stiffness: Vec<f64>,
    pub mass: Vec<f64>,
    /// `T^T (int N^T N dy) T`: a unit foundation per length (ballast
    /// stiffness and damping per length multiply it).
    pub foundation: Vec<f64>,
    /// `T^T int N^T dy`: the consistent load of a unit load per length.
    pub unit_load: Vec<f64>,
    /// `T^T int N^T m(y) dy`: the consistent load of the tie's mass per
    /// length (times `-g`, its weight).
    pub mass_load: Vec<f64>,
    /// Length of the half (m).
    pub length: f64,
}

impl ReducedTie {
    /// The reduction of `tie`'s `span` (a half tie for one rail, the whole
    /// tie for two) keeping the fixed-seat modes below `modes_below_hz`.
    pub fn new(tie: &TieBeam, span: TieSpan, modes_below_hz: f64) -> Result<Self, ModalError> {
        let component = Component::of(tie, span);
        let (seats, mesh) = (&component.tie.seats, &component.tie.mesh);
        let whole = component.matrices(0..mesh.elements.len());
        let (t, mode_frequencies_hz) = craig_bampton(&whole.stiffness, &whole.mass, seats, modes_below_hz)?;
        let halves = component
            .tie
            .halves
            .iter()
            .map(|elements| component.reduced_half(elements.clone(), &t))
            .collect();
        Ok(Self {
            seats: seats.len(),
            mode_frequencies_hz,
            halves,
        })
    }

    /// Reduced freedoms: the seats and the retained modes.
    pub fn dof(&self) -> usize {
        self.seats + self.mode_frequencies_hz.len()
    }

    /// The bare tie's reduced stiffness and mass, both halves summed
    /// (for its free-free modes).
    pub fn bare_matrices(&self) -> (Mat<f64>, Mat<f64>) {
        let n = self.dof();
        let sum = |pick: fn(&ReducedHalf) -> &Vec<f64>| {
            Mat::from_fn(n, n, |i, j| self.halves.iter().map(|h| pick(h)[i * n + j]).sum())
        };
        (sum(|h| &h.stiffness), sum(|h| &h.mass))
    }
}

/// The full tie beam on no foundation, numbered locally, with its seats
/// and halves.
struct Component {
    tie: NumberedTie,
    dof: usize,
}

/// Dense matrices of a set of elements, and their consistent loads.
struct ElementSet {
    stiffness: Mat<f64>,
    mass: Mat<f64>,
    foundation: Mat<f64>,
    unit_load: Vec<f64>,
    mass_load: Vec<f64>,
    length: f64,
}

impl Component {
    fn of(tie: &TieBeam, span: TieSpan) -> Self {
        let mut counter = DofCounter::default();
        let tie = tie.numbered_mesh(span, 0.0, 0.0, &mut counter);
        Self {
            tie,
            dof: counter.count(),
        }
    }

    /// The bare beam's matrices over `elements`, the foundation matrix (the
    /// damping of a unit foundation damping) and the consistent loads.
    fn matrices(&self, elements: Range<usize>) -> ElementSet {
        let mesh = &self.tie.mesh;
        let mut asm = Assembler::default();
        mesh.assemble_elements_into(&mut asm, elements.clone());
        let mut unit_foundation = mesh.clone();
        for p in &mut unit_foundation.elements[elements.clone()] {
            p.foundation_damping = 1.0;
        }
        let mut foundation = Assembler::default();
        unit_foundation.assemble_elements_into(&mut foundation, elements.clone());
        let (bare, with_foundation) = (asm.finish(self.dof), foundation.finish(self.dof));
        let mut unit_load = vec![0.0; self.dof];
        mesh.add_distributed_load_over(&mut unit_load, elements.clone(), |_| 1.0);
        let mut mass_load = vec![0.0; self.dof];
        mesh.add_distributed_load_over(&mut mass_load, elements.clone(), |e| {
            mesh.elements[e].section.mass_per_length()
        });
        ElementSet {
            stiffness: bare.stiffness.to_dense(),
            mass: bare.mass.to_dense(),
            foundation: with_foundation.damping.to_dense(),
            unit_load,
            mass_load,
            length: elements.map(|e| mesh.element_length(e)).sum(),
        }
    }

    fn reduced_half(&self, elements: Range<usize>, t: &Mat<f64>) -> ReducedHalf {
        let set = self.matrices(elements);
        ReducedHalf {
            stiffness: project(t, &set.stiffness),
            mass: project(t, &set.mass),
            foundation: project(t, &set.foundation),
            unit_load: project_vector(t, &set.unit_load),
            mass_load: project_vector(t, &set.mass_load),
            length: set.length,
        }
    }
}

/// The Craig-Bampton transformation of a structure `(k, m)` onto its
/// `interface` freedoms and its fixed-interface modes below
/// `modes_below_hz` (module doc): `T`, and the modes' frequencies (Hz).
pub(crate) fn craig_bampton(
    k: &Mat<f64>,
    m: &Mat<f64>,
    interface: &[usize],
    modes_below_hz: f64,
) -> Result<(Mat<f64>, Vec<f64>), ModalError> {
    let n = k.nrows();
    let interior: Vec<usize> = (0..n).filter(|i| !interface.contains(i)).collect();
    let k_ii = submatrix(k, &interior, &interior);
    let m_ii = submatrix(m, &interior, &interior);
    let k_ib = submatrix(k, &interior, interface);
    let constraint = constraint_modes(&k_ii, &k_ib)?;
    let modes: Vec<_> = natural_modes(&k_ii, &m_ii, interior.len())?
        .into_iter()
        .take_while(|m| m.frequency_hz < modes_below_hz)
        .collect();
    let shapes: Vec<&[f64]> = modes.iter().map(|m| m.shape.as_slice()).collect();
    let t = transformation(n, interface, &interior, &constraint, &shapes, &m_ii);
    Ok((t, modes.iter().map(|m| m.frequency_hz).collect()))
}

/// `T = [[I, 0], [Psi, Phi]]` over the component's `n` freedoms: each seat
/// maps to itself, the interior to the constraint modes and the
/// fixed-seat mode shapes, each scaled to unit modal mass on `m_ii`.
fn transformation(
    n: usize,
    seats: &[usize],
    interior: &[usize],
    constraint: &Mat<f64>,
    shapes: &[&[f64]],
    m_ii: &Mat<f64>,
) -> Mat<f64> {
    let mut t = Mat::<f64>::zeros(n, seats.len() + shapes.len());
    for (b, &s) in seats.iter().enumerate() {
        t[(s, b)] = 1.0;
    }
    for (row, &i) in interior.iter().enumerate() {
        for b in 0..seats.len() {
            t[(i, b)] = constraint[(row, b)];
        }
    }
    for (k, shape) in shapes.iter().enumerate() {
        let scale = 1.0 / quadratic(m_ii, shape).sqrt();
        for (row, &i) in interior.iter().enumerate() {
            t[(i, seats.len() + k)] = shape[row] * scale;
        }
    }
    t
}

fn submatrix(m: &Mat<f64>, rows: &[usize], cols: &[usize]) -> Mat<f64> {
    Mat::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
}

/// `Psi = -K_ii^-1 K_ib`.
fn constraint_modes(k_ii: &Mat<f64>, k_ib: &Mat<f64>) -> Result<Mat<f64>, ModalError> {
    let llt = k_ii
        .llt(Side::Lower)
        .map_err(|_| ModalError::NotPositiveDefinite)?;
    let mut psi = llt.solve(k_ib);
    psi *= faer::Scale(-1.0);
    Ok(psi)
}

fn quadratic(m: &Mat<f64>, x: &[f64]) -> f64 {
    (0..x.len())
        .map(|i| x[i] * (0..x.len()).map(|j| m[(i, j)] * x[j]).sum::<f64>())
        .sum()
}

/// `T^T A T`, row-major, symmetrised.
pub(crate) fn project(t: &Mat<f64>, a: &Mat<f64>) -> Vec<f64> {
    let p = t.transpose() * a * t;
    let r = p.nrows();
    let mut out = vec![0.0; r * r];
    for i in 0..r {
        for j in 0..r {
            out[i * r + j] = 0.5 * (p[(i, j)] + p[(j, i)]);
        }
    }
    out
}

/// `T^T f`.
pub(crate) fn project_vector(t: &Mat<f64>, f: &[f64]) -> Vec<f64> {
    (0..t.ncols())
        .map(|c| (0..t.nrows()).map(|r| t[(r, c)] * f[r]).sum())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::assembly::EndCondition;
    use crate::model::modal::{ModalModel, natural_frequencies};
    use crate::scenario::presets;

    /// The full tie's frequencies below `up_to`: the whole tie free-free
    /// or the half tie symmetric or antisymmetric at its centre, on a
    /// foundation `k_f` per length.
    fn full(tie: &TieBeam, span: TieSpan, k_f: f64, up_to: f64) -> Vec<f64> {
        let half = |centre| {
            let h = tie.half_mesh(k_f, 0.0);
            ModalModel::beam(h.nodes, h.elements, centre, EndCondition::Free)
        };
        let model = match span {
            TieSpan::SymmetricHalf => half(EndCondition::Symmetric),
            TieSpan::AntisymmetricHalf => half(EndCondition::Antisymmetric),
            TieSpan::Whole => {
                let w = tie.whole_mesh(k_f, 0.0);
                ModalModel::beam(w.nodes, w.elements, EndCondition::Free, EndCondition::Free)
            }
        };
        let f = model.frequencies(model.dof()).unwrap();
        f.into_iter().filter(|&f| f < up_to).collect()
    }

    fn reduced(tie: &TieBeam, span: TieSpan, k_f: f64) -> Vec<f64> {
        let r = tie.reduced(span).unwrap();
        let n = r.dof();
        let (mut k, m) = r.bare_matrices();
        for h in &r.halves {
            for i in 0..n {
                for j in 0..n {
                    k[(i, j)] += k_f * h.foundation[i * n + j];
                }
            }
        }
        natural_frequencies(&k, &m, n).unwrap()
    }

    /// Largest relative error of the reduced tie's frequencies against
    /// the full tie's below `up_to` (rigid-body modes, under 1 Hz, skipped).
    fn worst_error(tie: &TieBeam, span: TieSpan, k_f: f64, up_to: f64) -> f64 {
        let (f, g) = (full(tie, span, k_f, up_to), reduced(tie, span, k_f));
        assert!(
            g.len() >= f.len(),
            "{} reduced modes, {} full below {up_to} Hz",
            g.len(),
            f.len()
        );
        f.iter()
            .zip(&g)
            .filter(|(a, _)| **a > 1.0)
            .map(|(a, b)| ((b - a) / a).abs())
            .fold(0.0, f64::max)
    }

    fn ties() -> [(&'static str, TieBeam); 2] {
        [
            ("CN Type-A (Table 3.1)", presets::cn_type_a_tie()),
            ("CT-3 (Table 3.2)", presets::ct3_tie().unwrap()),
        ]
    }

    const SPANS: [TieSpan; 3] = [TieSpan::SymmetricHalf, TieSpan::AntisymmetricHalf, TieSpan::Whole];

    /// The reduced ties of Tables 3.1 and 3.2, free-free and on Table 3.2's
    /// foundation, as the half tie (symmetric and antisymmetric) and the
    /// whole: every natural frequency below half the cut-off (3 kHz by
    /// default) within 0.5% of the full beam's. Measured: 0.32% worst (CN,
    /// the whole tie's 14th mode at 2951 Hz); below 1.5 kHz, 0.03%.
    #[test]
    fn modes_below_half_the_cut_off_match_the_full_tie() {
        for (name, tie) in ties() {
            let up_to = tie.modes_below_hz / 2.0;
            for span in SPANS {
                for k_f in [0.0, presets::CT3_TBEF_FOUNDATION_N_PER_M2] {
                    let e = worst_error(&tie, span, k_f, up_to);
                    eprintln!("{name}, {span:?}, k_f {k_f:e}: worst {:.4}%", e * 100.0);
                    assert!(e < 5e-3, "{name}, {span:?}, k_f {k_f}: {:.3}%", e * 100.0);
                }
            }
        }
    }

    /// Raising the cut-off converges the reduced tie on the full one: the
    /// worst error below 3 kHz falls from 4.5 kHz to 6 kHz to 12 kHz, and
    /// at 12 kHz is under 0.05%. The reduced freedoms grow with it.
    #[test]
    fn reduced_ties_converge_with_their_cut_off() {
        for (name, tie) in ties() {
            let mut last = (f64::INFINITY, 0);
            for cut_off in [4500.0, 6000.0, 12000.0] {
                let t = TieBeam {
                    modes_below_hz: cut_off,
                    reductions: Default::default(),
                    ..tie.clone()
                };
                let e = worst_error(&t, TieSpan::Whole, 0.0, 3000.0);
                let dof = t.reduced(TieSpan::Whole).unwrap().dof();
                eprintln!(
                    "{name}, cut-off {cut_off} Hz: {dof} freedoms, worst below 3 kHz {:.4}%",
                    e * 100.0
                );
                assert!(
                    e < last.0 && dof > last.1,
                    "{name}: {e} at {cut_off} Hz after {last:?}"
                );
                last = (e, dof);
            }
            assert!(last.0 < 5e-4, "{name}: {:.4}% at 12 kHz", last.0 * 100.0);
        }
    }

    /// A tie changed after it was reduced (its theory switched, its cut-off
    /// moved) is reduced anew, not given the reduction of what it was.
    #[test]
    fn a_changed_tie_is_reduced_anew() {
        let mut tie = presets::ct3_tie().unwrap();
        let timoshenko = tie.reduced(TieSpan::SymmetricHalf).unwrap();
        assert!(
            std::sync::Arc::ptr_eq(&timoshenko, &tie.reduced(TieSpan::SymmetricHalf).unwrap()),
            "built once"
        );
        tie.theory = crate::model::beam::BeamTheory::Euler;
        let euler = tie.reduced(TieSpan::SymmetricHalf).unwrap();
        assert!(euler.mode_frequencies_hz[1] > 1.01 * timoshenko.mode_frequencies_hz[1]);
        tie.modes_below_hz = 3000.0;
        assert!(tie.reduced(TieSpan::SymmetricHalf).unwrap().dof() < euler.dof());
        let copy = tie.clone();
        assert!(
            std::sync::Arc::ptr_eq(
                &copy.reduced(TieSpan::SymmetricHalf).unwrap(),
                &tie.reduced(TieSpan::SymmetricHalf).unwrap()
            ),
            "shared by a copy"
        );
    }

    /// The reduced tie keeps the full tie's mass and the weight it carries
    /// to its seats: the projected mass load is the full load's total (the
    /// constraint mode is the rigid motion), and the projected unit load is
    /// the half's length.
    #[test]
    fn rigid_motion_carries_the_whole_mass_and_length() {
        for (name, tie) in ties() {
            for span in [TieSpan::SymmetricHalf, TieSpan::Whole] {
                let r = tie.reduced(span).unwrap();
                let mass: f64 = r.halves.iter().flat_map(|h| &h.mass_load[..r.seats]).sum();
                let expected = tie.mass() * span.seats() as f64 / 2.0;
                assert!(
                    (mass - expected).abs() < 1e-3 * expected,
                    "{name}, {span:?}: {mass} vs {expected}"
                );
                for h in &r.halves {
                    let length: f64 = h.unit_load[..r.seats].iter().sum();
                    assert!(
                        (length - h.length).abs() < 1e-9,
                        "{name}: {length} vs {}",
                        h.length
                    );
                }
            }
        }
    }
}
