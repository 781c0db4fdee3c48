//! Coupled rails checked without the coupled model (issue 20): its
//! antisymmetric half against closed forms, and the coupled track against
//! its two halves.
//!
//! A track symmetric about its centre line, loaded on one rail only, is the
//! sum of a symmetric load (half on each rail) and an antisymmetric one
//! (half up, half down). The symmetric half is the thesis's single-rail
//! model; the antisymmetric half ([`Rails::Antisymmetric`]) pins the half
//! tie at its centre and holds its pitch by twice the tie's torsional
//! stiffness. So the coupled track's point and cross-rail receptances are
//! `(H_s + H_a) / 2` and `(H_s - H_a) / 2`, and the antisymmetric half's tie
//! is a beam pinned at one end and free at the other, on the ballast.

use faer::c64;
use faer::linalg::solvers::Solve;
use std::f64::consts::PI;
use wildtwin::model::assembly::{Assembler, DofCounter, EndCondition};
use wildtwin::model::beam::BeamTheory;
use wildtwin::model::modal::ModalModel;
use wildtwin::model::tie::{TieBeam, TieSpan};
use wildtwin::model::track::{Rails, TieModel, Track};
use wildtwin::model::wheelset::Wheelset;
use wildtwin::run::receptance::{Point, hammer_track, log_spaced, receptance};
use wildtwin::scenario::presets::{self, CT3_TBEF_FOUNDATION_N_PER_M2, builtin_site};

/// The CN Type-A tie of Table 3.1 (uniform) as an Euler beam.
fn euler_tie() -> TieBeam {
    let mut tie = presets::cn_type_a_tie();
    tie.theory = BeamTheory::Euler;
    tie
}

/// `E I` and `rho A` of a uniform tie.
fn rigidity_and_mass(tie: &TieBeam) -> (f64, f64) {
    let s = tie.section(0.0);
    (s.bending_rigidity(), s.mass_per_length())
}

/// The free-free modes of a uniform Euler beam of length `L` are
/// `f = (beta L)^2 / (2 pi L^2) sqrt(E I / (rho A))`; the antisymmetric ones
/// (the whole tie's modes 2, 4, 6, ...) have `cos(b) cosh(b) = 1` with
/// `b = beta L` = 7.8532, 14.1372, 20.4204, 26.7035, and they are the modes
/// of the half tie pinned at its centre and free at its end. Tolerance
/// 0.1%; measured below.
#[test]
fn the_antisymmetric_half_tie_has_the_free_free_beams_antisymmetric_modes() {
    let tie = euler_tie();
    let (ei, rho_a) = rigidity_and_mass(&tie);
    let h = tie.half_mesh(0.0, 0.0);
    let model = ModalModel::beam(
        h.nodes,
        h.elements,
        EndCondition::Antisymmetric,
        EndCondition::Free,
    );
    let f = model.frequencies(5).unwrap();
    assert!(f[0].abs() < 0.5, "the rigid rotation about the centre: {f:?}");
    let l = tie.length;
    let mut worst = 0.0_f64;
    for (got, beta_l) in f[1..]
        .iter()
        .zip([7.853_204_6, 14.137_165_5, 20.420_352_2, 26.703_537_6])
    {
        let exact = beta_l * beta_l / (2.0 * PI * l * l) * (ei / rho_a).sqrt();
        worst = worst.max((got - exact).abs() / exact);
    }
    eprintln!(
        "antisymmetric half tie vs closed form: worst {:.4}%",
        worst * 100.0
    );
    assert!(worst < 1e-3, "worst {worst:e}: {f:?}");
}

/// The whole tie's free-free modes are the symmetric half's and the
/// antisymmetric half's together (the whole mesh is the half mesh and its
/// mirror image): Timoshenko, CT-3 tie (trapezoidal), free and on Table
/// 3.2's foundation. Tolerance 1e-7 of each frequency.
#[test]
fn the_whole_ties_modes_are_its_two_halves_modes() {
    let tie = presets::ct3_tie().unwrap();
    for k_f in [0.0, CT3_TBEF_FOUNDATION_N_PER_M2] {
        let whole = tie.whole_mesh(k_f, 0.0);
        let model = ModalModel::beam(
            whole.nodes,
            whole.elements,
            EndCondition::Free,
            EndCondition::Free,
        );
        let all = model.frequencies(12).unwrap();
        let half = |centre| {
            let h = tie.half_mesh(k_f, 0.0);
            ModalModel::beam(h.nodes, h.elements, centre, EndCondition::Free)
                .frequencies(6)
                .unwrap()
        };
        let mut both: Vec<f64> = half(EndCondition::Symmetric);
        both.extend(half(EndCondition::Antisymmetric));
        both.sort_by(f64::total_cmp);
        for (a, b) in all.iter().zip(&both).skip(2) {
            assert!((a - b).abs() < 1e-7 * a, "k_f {k_f}: {all:?} vs {both:?}");
        }
    }
}

/// A uniform Timoshenko beam on a damped Winkler foundation (the
/// foundation on `w`), harmonic at `omega`: its bending rigidity, shear
/// stiffness `kappa G A`, mass and rotary inertia per length, foundation.
struct Beam {
    ei: f64,
    shear: f64,
    rho_a: f64,
    rho_i: f64,
    k: f64,
    c: f64,
}

impl Beam {
    /// The tie's beam as its FE elements see it: with the Euler switch,
    /// the switch's shear modulus and no rotary inertia.
    fn of(tie: &TieBeam, k: f64, c: f64) -> Self {
        let s = tie.section(0.0);
        let (g, rho_i) = match tie.theory {
            BeamTheory::Euler => (wildtwin::model::beam::EULER_SWITCH_SHEAR_PA, 0.0),
            BeamTheory::Timoshenko => (s.shear_modulus, s.density * s.second_moment),
        };
        Beam {
            ei: s.bending_rigidity(),
            shear: s.shear_coefficient * g * s.area,
            rho_a: s.mass_per_length(),
            rho_i,
            k,
            c,
        }
    }

    /// The closed-form receptance at `s` of the beam on `[0, l]`, pinned at
    /// `0` (`w = 0`, `M = E I phi' = 0`) and free at `l` (`M = 0`, shear
    /// `Q = kappa G A (w' - phi) = 0`), under a harmonic point force at
    /// `s`. With `k~ = k + i omega c`, the equations
    /// `kappa G A (w'' - phi') - k~ w + rho A omega^2 w + F delta(x - s) = 0`
    /// and `E I phi'' + kappa G A (w' - phi) + rho I omega^2 phi = 0` have on
    /// each side of the force the solutions `(w, phi) = (1, r) exp(lambda x)`,
    /// `lambda^2` a root of
    /// `kGA EI mu^2 + (kGA rho I omega^2 + EI (rho A omega^2 - k~)) mu
    ///  + (rho A omega^2 - k~)(rho I omega^2 - kGA) = 0` and
    /// `r = (kGA lambda^2 - k~ + rho A omega^2) / (kGA lambda)`; the four end
    /// conditions, the continuity of `w`, `phi`, `phi'` at `s` and the jump
    /// `[Q] = -F` fix the eight amplitudes.
    fn pinned_free_receptance(&self, l: f64, s: f64, f: f64) -> c64 {
        let omega = 2.0 * PI * f;
        let load = c64::new(self.rho_a * omega * omega - self.k, -omega * self.c);
        let (a, b) = (
            self.shear * self.ei,
            load * self.ei + self.shear * self.rho_i * omega * omega,
        );
        let c = load * (self.rho_i * omega * omega - self.shear);
        let disc = (b * b - c * a * 4.0).sqrt();
        let mus = [(-b + disc) / (2.0 * a), (-b - disc) / (2.0 * a)];
        let lambdas = [mus[0].sqrt(), -mus[0].sqrt(), mus[1].sqrt(), -mus[1].sqrt()];
        let ratio = |la: c64| (la * la * self.shear + load) / (la * self.shear);
        // unknowns: a_j on [0, s] about x = 0, b_j on [s, l] about x = l
        let mut m = faer::Mat::<c64>::zeros(8, 8);
        let mut rhs = faer::Mat::<c64>::zeros(8, 1);
        for (j, &la) in lambdas.iter().enumerate() {
            let r = ratio(la);
            let (ea, eb) = ((la * s).exp(), (la * (s - l)).exp());
            m[(0, j)] = c64::new(1.0, 0.0); // w(0)
            m[(1, j)] = r * la; // phi'(0)
            m[(2, 4 + j)] = r * la; // phi'(l)
            m[(3, 4 + j)] = la - r; // Q(l)
            let fields = [c64::new(1.0, 0.0), r, r * la, (la - r) * self.shear];
            for (row, field) in (4..8).zip(fields) {
                m[(row, j)] = -field * ea;
                m[(row, 4 + j)] = field * eb;
            }
        }
        rhs[(7, 0)] = c64::new(-1.0, 0.0);
        let x = m.partial_piv_lu().solve(&rhs);
        (0..4).map(|j| x[(j, 0)] * (lambdas[j] * s).exp()).sum()
    }
}

/// The FE antisymmetric half tie on its ballast, driven at its seat:
/// `(K - omega^2 M + i omega C) w = e_seat`.
fn fe_seat_receptance(tie: &TieBeam, k: f64, c: f64, f: f64) -> c64 {
    let mut counter = DofCounter::default();
    let numbered = tie.numbered_mesh(TieSpan::AntisymmetricHalf, k, c, &mut counter);
    let mut asm = Assembler::default();
    numbered.mesh.assemble_into(&mut asm);
    let n = counter.count();
    let matrices = asm.finish(n);
    let (kk, mm, cc) = (
        matrices.stiffness.to_dense(),
        matrices.mass.to_dense(),
        matrices.damping.to_dense(),
    );
    let omega = 2.0 * PI * f;
    let a = faer::Mat::<c64>::from_fn(n, n, |i, j| {
        c64::new(kk[(i, j)] - omega * omega * mm[(i, j)], omega * cc[(i, j)])
    });
    let seat = numbered.seats[0];
    let mut rhs = faer::Mat::<c64>::zeros(n, 1);
    rhs[(seat, 0)] = c64::new(1.0, 0.0);
    a.partial_piv_lu().solve(&rhs)[(seat, 0)]
}

/// The worst difference of the FE antisymmetric half tie's seat receptance
/// (the tie meshed with `elements` over its whole length) from the closed
/// form, over `frequencies`: its share of the closed form's magnitude and
/// where.
fn worst_against_closed_form(theory: BeamTheory, elements: usize, frequencies: &[f64]) -> (f64, f64) {
    let (k, c) = (CT3_TBEF_FOUNDATION_N_PER_M2, 2.0e5);
    let mut tie = presets::cn_type_a_tie();
    tie.theory = theory;
    tie.elements = elements;
    let beam = Beam::of(&tie, k, c);
    let (l, s) = (tie.length / 2.0, tie.rail_seat_from_centre);
    frequencies
        .iter()
        .map(|&f| {
            let exact = beam.pinned_free_receptance(l, s, f);
            (
                (fe_seat_receptance(&tie, k, c, f) - exact).norm() / exact.norm(),
                f,
            )
        })
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The antisymmetric half tie on Table 3.2's ballast foundation (with
/// damping), driven at its rail seat, against the closed form of a beam
/// pinned at one end and free at the other on a damped elastic foundation,
/// 20 Hz to 3 kHz, the CN Type-A tie (uniform).
///
/// - With the Euler switch, at 160 elements: within 0.05% (measured
///   0.004%; at the tie's own 40 elements 0.39%, at 2.8 kHz).
/// - Timoshenko: the element converges at first order only, because its
///   nodal slope `u'` is continuous while a Timoshenko beam's kinks under
///   a point force (the shear force jumps, the rotation does not). Below
///   the tie's first antisymmetric bending resonances (to 300 Hz) the tie's
///   own 40 elements are within 0.3% (measured 0.22%); over the whole band
///   the worst error (at a resonance or antiresonance above 500 Hz) falls
///   from 29% at 40 elements to 7.2% at 160, a factor of at most 0.35
///   (first order: 0.25).
#[test]
fn the_antisymmetric_half_tie_on_ballast_has_the_closed_form_receptance() {
    let band = log_spaced(20.0, 3000.0, 60);
    let (euler, at) = worst_against_closed_form(BeamTheory::Euler, 160, &band);
    eprintln!("Euler, 160 elements: worst {:.4}% at {at:.0} Hz", euler * 100.0);
    assert!(euler < 5e-4, "Euler: worst {euler:e} at {at} Hz");

    let low: Vec<f64> = band.iter().copied().filter(|&f| f <= 300.0).collect();
    let (quasi_static, at) = worst_against_closed_form(BeamTheory::Timoshenko, 40, &low);
    eprintln!(
        "Timoshenko to 300 Hz, 40 elements: worst {:.4}% at {at:.0} Hz",
        quasi_static * 100.0
    );
    assert!(
        quasi_static < 3e-3,
        "Timoshenko to 300 Hz: {quasi_static:e} at {at} Hz"
    );
    let (coarse, _) = worst_against_closed_form(BeamTheory::Timoshenko, 40, &band);
    let (fine, at) = worst_against_closed_form(BeamTheory::Timoshenko, 160, &band);
    eprintln!(
        "Timoshenko, whole band: worst {:.2}% at 40 elements, {:.2}% at 160 ({at:.0} Hz)",
        coarse * 100.0,
        fine * 100.0
    );
    assert!(fine < 0.35 * coarse, "{fine} at 160 elements vs {coarse} at 40");
}

/// The CP site's track (distributed pads, so the ties pitch and twist) as
/// `rails`, its ties as `model`, with 20 ties beyond each end.
fn cp_track(rails: Rails, model: TieModel) -> Track {
    let mut site = builtin_site("cp-mountain-sub.toml").unwrap();
    site.track.rails = rails;
    site.track.tie_model = model;
    hammer_track(&site, 20)
}

/// The worst difference, over `frequencies`, of the coupled track's point
/// and cross-rail receptances from `(H_s + H_a) / 2` and `(H_s - H_a) / 2`,
/// as a share of the point receptance, for a hammer at `x` on the left rail
/// and responses at `x` (rail) and on tie `tie`'s seat.
fn worst_against_halves(model: TieModel, x: f64, tie: usize, frequencies: &[f64]) -> f64 {
    let (coupled, symmetric, antisymmetric) = (
        cp_track(Rails::Coupled, model),
        cp_track(Rails::Independent, model),
        cp_track(Rails::Antisymmetric, model),
    );
    let drive = Point::Rail { rail: 0, x };
    let mut worst = 0.0_f64;
    let responses = [
        (Point::Rail { rail: 0, x }, Point::Rail { rail: 1, x }),
        (Point::Tie { tie, rail: 0 }, Point::Tie { tie, rail: 1 }),
    ];
    for response in responses {
        let h = |track: &Track, at: &Point| receptance(track, &drive, at, frequencies).unwrap();
        let (same, other) = (h(&coupled, &response.0), h(&coupled, &response.1));
        let (hs, ha) = (h(&symmetric, &response.0), h(&antisymmetric, &response.0));
        for i in 0..frequencies.len() {
            let scale = same[i].norm();
            let point = (same[i] - (hs[i] + ha[i]) * 0.5).norm() / scale;
            let cross = (other[i] - (hs[i] - ha[i]) * 0.5).norm() / scale;
            worst = worst.max(point).max(cross);
        }
    }
    worst
}

/// The coupled CP track, whole CT-3 beam ties with their torsion, is its
/// symmetric and antisymmetric halves together, over a tie and at midspan,
/// at the rail and at the tie's seat, 20 Hz to 3 kHz, to 1e-8 of the point
/// receptance: the same equations, assembled apart (measured 1.3e-12). So
/// are the reduced ties (measured 1.0e-12): the whole tie's fixed-seat
/// modes are its halves' symmetric and antisymmetric ones, and one cut-off
/// keeps the same of each.
#[test]
fn the_coupled_track_is_its_symmetric_and_antisymmetric_halves() {
    let site = builtin_site("cp-mountain-sub.toml").unwrap();
    let ties = site.track.support.ties();
    let middle = ties.len() / 2;
    let extra = 20;
    let frequencies = log_spaced(20.0, 3000.0, 12);
    for model in [TieModel::Full, TieModel::Reduced] {
        for x in [ties[middle].x, (ties[middle].x + ties[middle + 1].x) / 2.0] {
            let worst = worst_against_halves(model, x, middle + extra, &frequencies);
            eprintln!("{model:?} ties, hammer at {x} m: worst {worst:e} of the point receptance");
            assert!(worst < 1e-8, "{model:?}, x = {x}: {worst:e}");
        }
    }
}

/// The torsion is in the model: the antisymmetric half's pitch is held by
/// `2 k_t` more than the symmetric half's, and the coupled track's two
/// pitches of a tie are joined by `k_t`, with `k_t = G J / (2 s)` for a
/// uniform tie (the CN Type-A: `J` of its 0.2667 x 0.3154 m rectangle).
/// Tolerance 1e-9 relative.
#[test]
fn the_ties_torsion_holds_the_antisymmetric_pitch_and_joins_the_coupled_pitches() {
    let tie = presets::cn_type_a_tie();
    let k_t = tie.torsional_stiffness();
    let s = tie.section(0.0);
    let station = tie.station(0.0);
    let (a, b) = (
        station.bottom_width.max(station.height),
        station.bottom_width.min(station.height),
    );
    let r = b / a;
    let j = a * b.powi(3) * (1.0 / 3.0 - 0.21 * r * (1.0 - r.powi(4) / 12.0));
    let expected = s.shear_modulus * j / (2.0 * tie.rail_seat_from_centre);
    assert!((k_t - expected).abs() < 1e-9 * expected, "{k_t} vs {expected}");

    let ct3 = presets::ct3_tie().unwrap();
    let k_t = ct3.torsional_stiffness();
    let (symmetric, antisymmetric, coupled) = (
        cp_track(Rails::Independent, TieModel::Full),
        cp_track(Rails::Antisymmetric, TieModel::Full),
        cp_track(Rails::Coupled, TieModel::Full),
    );
    let entry = |track: &Track, i: usize, j: usize| {
        let k = &track.matrices.stiffness;
        wildtwin::model::assembly::value_index(k, i.min(j), i.max(j))
            .or_else(|| wildtwin::model::assembly::value_index(k, i.max(j), i.min(j)))
            .map_or(0.0, |v| k.val()[v])
    };
    let pitch = |track: &Track, support: usize| track.ties[support].pitch.expect("distributed pads pitch");
    let (ps, pa) = (pitch(&symmetric, 30), pitch(&antisymmetric, 30));
    let extra = entry(&antisymmetric, pa, pa) - entry(&symmetric, ps, ps);
    assert!((extra - 2.0 * k_t).abs() < 1e-9 * k_t, "{extra} vs 2 x {k_t}");
    let (left, right) = (pitch(&coupled, 60), pitch(&coupled, 61));
    assert_eq!((coupled.ties[60].tie, coupled.ties[61].tie), (30, 30));
    let across = entry(&coupled, left, right);
    assert!((across + k_t).abs() < 1e-9 * k_t, "{across} vs -{k_t}");
    eprintln!("CT-3 tie's torsional stiffness between its seats: {k_t:.4e} N m/rad");
}

/// Table 3.3, the AAR Type C wheelset as a Timoshenko beam with lumped
/// wheels: free-free (FTB) and on the bearing springs of 2.2 MN/m (TBS).
/// Its axle's geometry (Fig 3.5, not in the text) is fitted to six of the
/// table's numbers within 5% (measured: 115 +3.4%, 287 -4.5%, 1027 and
/// 1032 -2.0%, 9.3 -1.7%, 12.9 -0.1%); the other three check it within 10%
/// (measured: 679 -9.7%, 1327 -7.8%, 2112 -5.3%). Its mass, 1319 kg, is
/// the CP car's two 650 kg wheels' within 1.5%; its roll inertia 0.956 of
/// `m (b/2)^2`.
#[test]
fn table_3_3_wheelset_frequencies() {
    let wheelset = Wheelset::aar_type_c();
    let model = wheelset.model();
    let free = model.frequencies(0.0, 9).unwrap();
    let springs = model.frequencies(2.2e6, 2).unwrap();
    assert!(
        free[0].abs() < 0.5 && free[1].abs() < 0.5,
        "bounce and roll: {free:?}"
    );
    let error = |got: f64, want: f64| (got - want) / want;
    let fitted = [
        (free[2], 115.0),
        (free[3], 287.0),
        (free[5], 1027.0),
        (free[6], 1032.0),
        (springs[0], 9.3),
        (springs[1], 12.9),
    ];
    let checks = [(free[4], 679.0), (free[7], 1327.0), (free[8], 2112.0)];
    for (got, want) in fitted {
        eprintln!("fitted {want} Hz: {got:.1} ({:+.1}%)", 100.0 * error(got, want));
        assert!(
            error(got, want).abs() < 0.05,
            "{got} vs {want}: {free:?} {springs:?}"
        );
    }
    for (got, want) in checks {
        eprintln!("check {want} Hz: {got:.1} ({:+.1}%)", 100.0 * error(got, want));
        assert!(error(got, want).abs() < 0.10, "{got} vs {want}: {free:?}");
    }
    let m = wheelset.mass();
    let point_masses = m * wheelset.wheel_from_centre.powi(2);
    eprintln!(
        "mass {m:.0} kg, roll inertia {:.0} kg m^2 = {:.3} m (b/2)^2",
        wheelset.roll_inertia(),
        wheelset.roll_inertia() / point_masses
    );
}

/// `(A^-1 r)` for the 2x2 complex `a` and `r = (1, 0)`: the contact forces
/// of a unit irregularity under the left wheel.
fn forces_of_a_left_irregularity(a: [[c64; 2]; 2]) -> [c64; 2] {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    [a[1][1] / det, -a[1][0] / det]
}

/// What crosses to the right wheel of an axle when an irregularity under
/// the left one excites it, in the frequency domain: the contact forces
/// `P = (H_wheels + H_contact + H_track)^-1 r` of the two wheels of a CP
/// car's axle on the CP site over its middle tie, for `r` a unit
/// irregularity on the left, the contact linearised
/// (`k_H = 1.5 C_H^(2/3) P_0^(1/3)`, 146.8 kN). The wheels are the model's
/// (each half the wheelset's mass on the primary spring to a held side
/// frame) or the complete wheelset (Table 3.3's, its journals on the same
/// springs); the track independent (`H_s` under each rail) or coupled
/// (`(H_s +- H_a) / 2`, with the ties' torsion). In three bands, the share
/// `sqrt(sum |P_R|^2 / sum |P_L|^2)` over 80 log-spaced frequencies
/// (measured):
///
/// | wheels, rails | 20-200 Hz | 200-600 Hz | 600 Hz-3 kHz |
/// | --- | --- | --- | --- |
/// | independent, independent | 0 | 0 | 0 |
/// | independent, coupled | 0.104 | 0.323 | 0.020 |
/// | wheelset, independent | 0.692 | 0.294 | 0.062 |
/// | wheelset, coupled | 0.711 | 0.311 | 0.061 |
///
/// So below 200 Hz (the P2 band) the axle carries most of what crosses
/// (at its coupled resonances near 71 and 196 Hz more than the left's own
/// force) and the ties a tenth; from 200 to 600 Hz each carries about a
/// third (the ties' ringing peaks near 290 Hz); above 600 Hz (the impact's
/// P1 band) each under a tenth. Asserted: those bounds, with margins.
#[test]
fn what_the_axle_and_the_ties_carry_to_the_other_wheel() {
    let site = builtin_site("cp-mountain-sub.toml").unwrap();
    let ties = site.track.support.ties();
    let x = ties[ties.len() / 2].x;
    let at = Point::Rail { rail: 0, x };
    let frequencies = log_spaced(20.0, 3000.0, 80);
    let h = |rails| receptance(&cp_track(rails, TieModel::Reduced), &at, &at, &frequencies).unwrap();
    let (hs, ha) = (h(Rails::Independent), h(Rails::Antisymmetric));
    let k_h = 1.5 * 1.15e11_f64.powf(2.0 / 3.0) * 146.8e3_f64.powf(1.0 / 3.0);
    let wheelset = Wheelset::aar_type_c().model();
    let half_mass = Wheelset::aar_type_c().mass() / 2.0;
    let primary = (788e6, 3.5e3);
    let zero = c64::new(0.0, 0.0);
    let bands = [20.0, 200.0, 600.0, 3001.0];
    // energy[case][band] = (sum |P_L|^2, sum |P_R|^2), case = 2 * wheelset + coupled
    let mut energy = [[[0.0_f64; 2]; 3]; 4];
    for (i, &f) in frequencies.iter().enumerate() {
        let omega = 2.0 * PI * f;
        let lone = c64::new(1.0, 0.0) / c64::new(primary.0 - half_mass * omega * omega, omega * primary.1);
        let wheels = [[[lone, zero], [zero, lone]], wheelset.receptance(f, primary)];
        let c = c64::new(1.0 / k_h, 0.0);
        let (sum, difference) = ((hs[i] + ha[i]) * 0.5, (hs[i] - ha[i]) * 0.5);
        let tracks = [
            [[hs[i], zero], [zero, hs[i]]],
            [[sum, difference], [difference, sum]],
        ];
        let band = bands.windows(2).position(|b| (b[0]..b[1]).contains(&f)).unwrap();
        for (w, wheel) in wheels.iter().enumerate() {
            for (t, track) in tracks.iter().enumerate() {
                let a = [
                    [wheel[0][0] + track[0][0] + c, wheel[0][1] + track[0][1]],
                    [wheel[1][0] + track[1][0], wheel[1][1] + track[1][1] + c],
                ];
                let p = forces_of_a_left_irregularity(a);
                let cell = &mut energy[2 * w + t][band];
                cell[0] += p[0].norm_sqr();
                cell[1] += p[1].norm_sqr();
            }
        }
    }
    let share = energy.map(|case| case.map(|[left, right]| (right / left).sqrt()));
    let names = [
        "independent, independent",
        "independent, coupled",
        "wheelset, independent",
        "wheelset, coupled",
    ];
    for (name, row) in names.iter().zip(share) {
        eprintln!("| {name} | {:.3} | {:.3} | {:.3} |", row[0], row[1], row[2]);
    }
    let [alone, ties_only, axle_only, both] = share;
    assert!(alone.iter().all(|&r| r < 1e-12), "nothing crosses: {alone:?}");
    assert!(
        ties_only[0] < 0.2 && axle_only[0] > 0.5 && both[0] > 0.5,
        "P2 band: {share:?}"
    );
    assert!(
        ties_only[1] > 0.2 && axle_only[1] > 0.2 && both[1] > 0.2,
        "200-600 Hz: {share:?}"
    );
    assert!(
        ties_only[2] < 0.1 && axle_only[2] < 0.1 && both[2] < 0.1,
        "P1 band: {share:?}"
    );
}
