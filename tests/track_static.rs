//! Static checks of the assembled track against closed-form results.

use wildtwin::model::beam::BeamTheory;
use wildtwin::model::track::{Support, Track, TrackSpec};
use wildtwin::numerics::solver::SparseCholesky;
use wildtwin::scenario::presets;

fn static_solution(track: &Track, f: &[f64]) -> Vec<f64> {
    let mut chol = SparseCholesky::factorise(&track.matrices.stiffness).unwrap();
    let mut u = f.to_vec();
    chol.solve_in_place(&mut u);
    u
}

/// Deflection of the rail under a downward point load `p` at `x`.
fn deflection_under(track: &Track, x: f64, p: f64) -> f64 {
    let f = track.rail_point_load(0, x, -p).unwrap();
    let u = static_solution(track, &f);
    -track.rail_field(0, x, &u).unwrap().displacement
}

/// Track effective stiffness of eq 3.9 with k_f from eqs 3.11-3.12.
fn effective_stiffness_eq_3_9(spec: &TrackSpec) -> f64 {
    let ties = spec.support.ties();
    let (kp, kb) = (ties[0].pad.stiffness, ties[0].ballast.stiffness);
    let spacing = ties[1].x - ties[0].x;
    let k_s = kp * kb / (kp + kb); // eq 3.12 with point layers
    let k_f = k_s / spacing; // eq 3.11
    let ei = spec.rail.section.bending_rigidity();
    2.0 * (4.0 * ei * k_f.powi(3)).powf(0.25) // eq 3.9
}

fn br_track(theory: BeamTheory, elements_per_span: usize) -> (TrackSpec, Track) {
    let mut site = presets::builtin_site("br-newton-clark.toml").unwrap();
    site.track.rail.theory = theory;
    if let Support::Discrete {
        elements_per_span: n, ..
    } = &mut site.track.support
    {
        *n = elements_per_span;
    }
    (site.track.clone(), Track::build(site.track))
}

/// Deflections under 82 kN (Table 4.1) over tie 10 and at the midspan after
/// it, and eq 3.9's P / K_e.
fn br_deflections(theory: BeamTheory) -> (f64, f64, f64) {
    let (spec, track) = br_track(theory, 4);
    let p = 82e3;
    let x_tie = track.ties[10].x;
    let x_mid = (track.ties[10].x + track.ties[11].x) / 2.0;
    (
        deflection_under(&track, x_tie, p),
        deflection_under(&track, x_mid, p),
        p / effective_stiffness_eq_3_9(&spec),
    )
}

#[test]
fn br_track_deflection_matches_the_beam_on_elastic_foundation_formula() {
    // Eq 3.9 is the Euler beam on a continuous foundation. With the Euler
    // switch, the discrete BR track (beta L_t = 0.91) brackets it: stiffer
    // over a tie, softer at midspan, by the smearing of the supports, which
    // at this beta L_t is worth about 1-2% (measured: -0.7%, +1.3%).
    let (over_tie, midspan, formula) = br_deflections(BeamTheory::Euler);
    assert!(
        over_tie < formula && formula < midspan,
        "{over_tie} < {formula} < {midspan}"
    );
    for w in [over_tie, midspan] {
        assert!(
            ((w - formula) / formula).abs() < 0.02,
            "deflection {w} m vs eq 3.9 {formula} m"
        );
    }
}

#[test]
fn rail_shear_deformation_adds_to_the_deflection() {
    // The Timoshenko rail (kappa = 0.34, Table 4.1) is softer than eq 3.9's
    // Euler beam by its shear deformation (measured against the Euler switch:
    // +3.4% over a tie, +6.1% at midspan; against eq 3.9: +2.7%, +7.4%).
    let (tie_e, mid_e, formula) = br_deflections(BeamTheory::Euler);
    let (tie_t, mid_t, _) = br_deflections(BeamTheory::Timoshenko);
    for (t, e) in [(tie_t, tie_e), (mid_t, mid_e)] {
        let extra = (t - e) / e;
        assert!(extra > 0.02 && extra < 0.08, "shear adds {extra:.4}");
    }
    assert!(((mid_t - formula) / formula).abs() < 0.08);
}

#[test]
fn euler_beam_on_continuous_foundation_is_exact() {
    // Winkler beam under a point load: w0 = P beta / (2 k), beta = (k / 4EI)^1/4.
    // A 30 m beam (beta L = 36) with 0.05 m elements: ends and mesh cost
    // far less than 0.1%.
    let mut site = presets::builtin_site("fig-3-9-car-wheel-track.toml").unwrap();
    site.track.rail.theory = BeamTheory::Euler;
    site.track.boundary = Default::default();
    site.track.support = Support::Continuous {
        length: 30.0,
        element_length: 0.05,
        stiffness: 4.0e7,
        damping: 0.0,
        added_mass_per_length: 0.0,
    };
    let ei = site.track.rail.section.bending_rigidity();
    let track = Track::build(site.track);
    let p = 1e5;
    let beta = (4.0e7 / (4.0 * ei)).powf(0.25);
    let exact = p * beta / (2.0 * 4.0e7);
    let w = deflection_under(&track, 15.0, p);
    assert!(((w - exact) / exact).abs() < 1e-3, "{w} vs {exact}");
    // and at 1 m away: w = w0 e^-bx (cos bx + sin bx)
    let f = track.rail_point_load(0, 15.0, -p).unwrap();
    let u = static_solution(&track, &f);
    let bx = beta * 1.0;
    let exact_1m = exact * (-bx).exp() * (bx.cos() + bx.sin());
    let w1 = -track.rail_field(0, 16.0, &u).unwrap().displacement;
    assert!(((w1 - exact_1m) / exact).abs() < 1e-3, "{w1} vs {exact_1m}");
    // eq 2.21: under the load the beam sags with M0 = P / (4 beta), so the
    // rail foot 80 mm below the neutral axis is in tension, M0 y / EI; the
    // moment's cusp under the load is rounded over an element, which costs
    // 0.5% with these 50 mm elements
    let foot = track.rail_normal_strain(0, 15.0, -0.08, &u).unwrap();
    let expected = p / (4.0 * beta) * 0.08 / ei;
    assert!(
        ((foot - expected) / expected).abs() < 1e-2,
        "{foot} vs {expected}"
    );
    assert!(
        track.rail_normal_strain(0, 15.0, 0.08, &u).unwrap() < 0.0,
        "the head is compressed"
    );
}

#[test]
fn shear_strain_steps_by_the_load_across_a_loaded_crib() {
    // Between two point-supported ties no force acts on the rail but the
    // wheel's, so the shear force V = kappa G A gamma (eq 2.22) at two
    // gauges either side of a load in the crib differs by the load: the
    // principle of the shear-strain load circuit (section 4.3.2). The
    // Thomas-Abbas element keeps du/dx, hence the shear strain, continuous
    // at nodes, so the exact jump under the load is smeared over about two
    // elements on each side; gauges outside that zone read the step exactly
    // as the mesh refines (measured at 0.15 m: 1.14 P with 4 elements per
    // span, 1.03 P with 8, 0.996 P with 16, 1.0000 P with 32).
    let step_at = |elements_per_span: usize, half_gap: f64| {
        let (spec, track) = br_track(BeamTheory::Timoshenko, elements_per_span);
        let s = spec.rail.section;
        let centre = (track.ties[10].x + track.ties[11].x) / 2.0;
        let p = 1e5;
        let u = static_solution(&track, &track.rail_point_load(0, centre, -p).unwrap());
        let v = |x: f64| {
            s.shear_coefficient * s.shear_modulus * s.area * track.rail_shear_strain(0, x, &u).unwrap()
        };
        (v(centre - half_gap) - v(centre + half_gap)) / -p
    };
    let fine = step_at(32, 0.15);
    assert!((fine - 1.0).abs() < 1e-3, "step {fine} P");
    let coarse = step_at(8, 0.15);
    assert!(
        (fine - 1.0).abs() < (coarse - 1.0).abs(),
        "refining the mesh converges: {coarse} -> {fine}"
    );
}

#[test]
fn gravity_load_carries_the_track_weight() {
    let site = presets::builtin_site("table-6-1-steady-state.toml").unwrap();
    let track = Track::build(site.track);
    let (x0, x1) = track.rail_extent();
    let rail = 56.0 * (x1 - x0);
    let ties = 143.0 * track.ties.len() as f64;
    // the vertical (u) components sum to the weight; moments cancel in pairs
    let total: f64 = track.rails[0]
        .links
        .iter()
        .filter_map(|l| l[0])
        .chain(track.ties.iter().map(|t| t.seat))
        .map(|g| track.gravity[g])
        .sum();
    let weight = (rail + ties) * wildtwin::model::track::GRAVITY;
    assert!(((total + weight) / weight).abs() < 1e-12, "{total} vs -{weight}");
}

#[test]
fn a_void_under_a_tie_lowers_it_by_the_offset_when_it_carries_no_load() {
    // A bed lowered by d under a lone rigid tie whose pad is removed: the tie
    // settles by exactly d (ballast force K_b (U_T - d) = 0).
    let mut site = presets::builtin_site("table-6-1-steady-state.toml").unwrap();
    let Support::Discrete { ties, .. } = &mut site.track.support else {
        panic!()
    };
    ties[10].height_offset = -0.002;
    ties[10].pad.stiffness = 0.0;
    let track = Track::build(site.track);
    let u = static_solution(&track, &track.support_offset_load);
    assert!(
        (u[track.ties[10].seat] + 0.002).abs() < 1e-12,
        "{}",
        u[track.ties[10].seat]
    );
    assert!(u[track.ties[9].seat].abs() < 1e-12);
}
