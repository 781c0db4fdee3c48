//! Mesh convergence: halving the element length changes the first ten
//! natural frequencies by under 0.5%.

use wildtwin::model::assembly::EndCondition;
use wildtwin::model::modal::ModalModel;
use wildtwin::model::track::{Support, Track};
use wildtwin::scenario::presets;
use wildtwin::scenario::site::Site;

const TOLERANCE: f64 = 0.005;

fn track_frequencies(site: &Site, refine: usize) -> Vec<f64> {
    let mut spec = site.track.clone();
    match &mut spec.support {
        Support::Discrete {
            elements_per_span, ..
        } => *elements_per_span *= refine,
        Support::Continuous { element_length, .. } => *element_length /= refine as f64,
    }
    ModalModel::track(&Track::build(spec)).frequencies(10).unwrap()
}

fn largest_change(coarse: &[f64], fine: &[f64]) -> f64 {
    coarse
        .iter()
        .zip(fine)
        .map(|(c, f)| ((c - f) / f).abs())
        .fold(0.0, f64::max)
}

fn assert_converged(file: &str) {
    let site = presets::builtin_site(file).unwrap();
    let (coarse, fine) = (track_frequencies(&site, 1), track_frequencies(&site, 2));
    let change = largest_change(&coarse, &fine);
    assert!(change < TOLERANCE, "{file}: {change:.5}\n{coarse:?}\n{fine:?}");
}

#[test]
fn br_track_rail_mesh_converged() {
    assert_converged("br-newton-clark.toml");
}

#[test]
fn table_6_1_track_rail_mesh_converged() {
    assert_converged("table-6-1-steady-state.toml");
}

#[test]
fn cp_track_rail_mesh_converged() {
    assert_converged("cp-mountain-sub.toml");
}

#[test]
fn fig_3_9_continuous_track_mesh_converged() {
    assert_converged("fig-3-9-car-wheel-track.toml");
}

#[test]
fn ct3_tie_mesh_converged() {
    let tie = presets::ct3_tie().unwrap();
    let frequencies = |elements: usize| {
        let mut t = tie.clone();
        t.elements = elements;
        let (nodes, els) = t.full_mesh(0.0);
        ModalModel::beam(nodes, els, EndCondition::Free, EndCondition::Free)
            .frequencies(12)
            .unwrap()[2..]
            .to_vec()
    };
    let change = largest_change(&frequencies(tie.elements), &frequencies(2 * tie.elements));
    assert!(change < TOLERANCE, "{change:.5}");
}
