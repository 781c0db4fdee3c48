//! Modal validation against the thesis (Dong 1994, chapter 3): Tables 3.1,
//! 3.2 and 3.4, and the pinned-pinned frequency of eq 7.1.

use wildtwin::model::assembly::EndCondition;
use wildtwin::model::beam::BeamTheory;
use wildtwin::model::modal::{self, ModalModel};
use wildtwin::model::tie::TieBeam;
use wildtwin::model::track::{PadModel, Support, Track};
use wildtwin::scenario::presets::{self, CT3_TBEF_FOUNDATION_N_PER_M2};
use wildtwin::scenario::site::Site;

fn free_free(beam: &TieBeam, foundation: f64, count: usize) -> Vec<f64> {
    let (nodes, elements) = beam.full_mesh(foundation);
    ModalModel::beam(nodes, elements, EndCondition::Free, EndCondition::Free)
        .frequencies(count)
        .unwrap()
}

/// Largest relative error of `got[offset + i]` against `want[i]`.
fn worst_error(got: &[f64], offset: usize, want: &[f64]) -> f64 {
    want.iter()
        .enumerate()
        .map(|(i, w)| ((got[offset + i] - w) / w).abs())
        .fold(0.0, f64::max)
}

#[test]
fn table_3_1_cn_type_a_tie_timoshenko_within_1_percent() {
    let f = free_free(&presets::cn_type_a_tie(), 0.0, 9);
    assert!(
        f[0].abs() < 0.5 && f[1].abs() < 0.5,
        "two rigid-body modes: {f:?}"
    );
    let thesis = [82.6, 219.0, 407.0, 634.0, 888.0, 1161.0, 1448.0];
    let e = worst_error(&f, 2, &thesis);
    assert!(e < 0.01, "worst error {e:.4}: {f:?}");
}

#[test]
fn table_3_1_cn_type_a_tie_euler_within_1_percent() {
    let mut beam = presets::cn_type_a_tie();
    beam.theory = BeamTheory::Euler;
    let f = free_free(&beam, 0.0, 9);
    let thesis = [83.92, 233.0, 457.0, 755.0, 1128.0, 1576.0, 2098.0];
    assert!(worst_error(&f, 2, &thesis[..1]) < 0.015, "mode 1: {}", f[2]);
    let e = worst_error(&f, 3, &thesis[1..]);
    assert!(e < 0.01, "modes 2-7 worst error {e:.4}: {f:?}");
}

#[test]
fn table_3_2_ct3_tie_free_free_within_5_percent() {
    let f = free_free(&presets::ct3_tie().unwrap(), 0.0, 9);
    let ftb = [109.0, 291.0, 518.0, 868.0, 1282.0]; // modes 3-7
    let e = worst_error(&f, 2, &ftb);
    assert!(e < 0.05, "worst error {e:.4}: {f:?}");
}

#[test]
fn table_3_2_ct3_tie_on_foundation_within_5_percent() {
    let f = free_free(&presets::ct3_tie().unwrap(), CT3_TBEF_FOUNDATION_N_PER_M2, 9);
    let tbef = [131.0, 299.0, 522.0, 871.0, 1283.0]; // modes 3-7
    let e = worst_error(&f, 2, &tbef);
    assert!(e < 0.05, "worst error {e:.4}: {f:?}");
    // the foundation lifts the two rigid-body modes near the table's 70-72 Hz
    assert!(f[0] > 60.0 && f[1] < 90.0, "{f:?}");
}

const TABLE_3_4: [f64; 15] = [
    2.69, 2.69, 2.70, 2.70, 53.60, 54.50, 56.92, 57.92, 138.31, 138.39, 156.22, 158.80, 162.96, 201.08,
    203.33,
];

fn fig_3_9_frequencies(theory: BeamTheory) -> Vec<f64> {
    let mut site = presets::builtin_site("fig-3-9-car-wheel-track.toml").unwrap();
    site.track.rail.theory = theory;
    let track = Track::build(site.track);
    ModalModel::track_with_wheels(&track, &presets::fig_3_9_wheels())
        .unwrap()
        .frequencies(15)
        .unwrap()
}

#[test]
fn table_3_4_car_wheel_track_within_4_percent() {
    let f = fig_3_9_frequencies(BeamTheory::Euler);
    let e = worst_error(&f, 0, &TABLE_3_4);
    assert!(e < 0.04, "worst error {e:.4}: {f:?}");
    // the coupled wheel/track group (modes 5-8) is reproduced closely
    let e = worst_error(&f, 4, &TABLE_3_4[4..8]);
    assert!(e < 0.005, "modes 5-8 worst error {e:.4}: {f:?}");
}

#[test]
fn table_3_4_with_a_timoshenko_rail_within_4_percent() {
    let f = fig_3_9_frequencies(BeamTheory::Timoshenko);
    let e = worst_error(&f, 0, &TABLE_3_4);
    assert!(e < 0.04, "worst error {e:.4}: {f:?}");
}

fn with_tie_count(site: &mut Site, n: usize) {
    let Support::Discrete { ties, .. } = &mut site.track.support else {
        panic!("discrete")
    };
    let template = ties[0].clone();
    let spacing = ties[1].x - ties[0].x;
    *ties = (0..n)
        .map(|i| wildtwin::model::track::TieSupport {
            x: i as f64 * spacing,
            ..template.clone()
        })
        .collect();
}

fn pinned_pinned(site: &Site) -> f64 {
    let track = Track::build(site.track.clone());
    let model = ModalModel::track(&track);
    let modes = model.modes(model.dof()).unwrap();
    modal::pinned_pinned_hz(&track, &modes).expect("a pinned-pinned mode")
}

#[test]
fn euler_rail_on_point_supports_has_the_pinned_pinned_frequency_of_eq_7_1() {
    // eq 7.1 is exact for an Euler rail on an infinite row of point supports;
    // a 40-span track comes within 1% (the finite track's modes approach the
    // band edge as it lengthens: 2.0% at 20 spans, 0.7% at 40, 0.2% at 80).
    let mut site = presets::builtin_site("br-newton-clark.toml").unwrap();
    site.track.rail.theory = BeamTheory::Euler;
    with_tie_count(&mut site, 41);
    let fe = pinned_pinned(&site);
    let eq = modal::pinned_pinned_euler_estimate_hz(&site.track.rail.section, 0.79);
    assert!((eq - 741.8).abs() < 0.5, "eq 7.1 for the BR rail: {eq}");
    assert!(((fe - eq) / eq).abs() < 0.01, "FE {fe} Hz vs eq 7.1 {eq} Hz");
}

#[test]
fn table_7_1_pinned_pinned_is_below_the_euler_estimate() {
    // Table 7.1 track, Timoshenko rail: the thesis observed 1167 Hz against
    // eq 7.1's 1470 Hz and explains the gap by shear and rotary inertia.
    let mut site = presets::builtin_site("table-7-1-corrugation.toml").unwrap();
    let eq = modal::pinned_pinned_euler_estimate_hz(&site.track.rail.section, 0.6096);
    assert!((eq - 1470.0).abs() < 2.0, "eq 7.1: {eq}");
    let distributed = pinned_pinned(&site);
    if let Support::Discrete { ties, .. } = &mut site.track.support {
        for t in ties {
            t.pad.model = PadModel::Point;
        }
    }
    let point = pinned_pinned(&site);
    for f in [distributed, point] {
        assert!(
            f > 0.6 * eq && f < 0.8 * eq,
            "pinned-pinned {f} Hz vs eq 7.1 {eq} Hz"
        );
    }
    // a pad spread over 0.18 m shortens the free span and stiffens the mode
    assert!(
        distributed > point,
        "distributed {distributed} Hz, point {point} Hz"
    );
}
