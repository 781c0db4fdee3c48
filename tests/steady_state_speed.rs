//! Steady running up to 400 m/s on the Table 6.1 track at 0.7 m tie spacing
//! (Dong 1994, section 6.3, Figs 6.7-6.8, eq 6.1).
//!
//! With bonded supports the run is steady at every speed, and the rail's
//! largest deflection grows with speed up to the critical speed and falls
//! beyond it, lagging further behind the wheel the faster it runs, as the
//! thesis reports. With liftable supports (eqs 2.35-2.36) the rail ahead of
//! the wheel, held down only by its own weight and the ties', lifts off and
//! its uplift grows without bound from about 0.6 of the critical speed; that
//! growth is the same under a halved time step and a halved element, so it
//! is the model's, not the integration's or the mesh's.

use wildtwin::model::contact::{ContactLaw, ContactModel};
use wildtwin::model::track::{Track, TrackSpec};
use wildtwin::model::vehicle::Vehicle;
use wildtwin::scenario::presets;
use wildtwin::sim::{Rider, Simulation};

/// The Table 6.1 track at its 0.7 m spacing, `ties` long, `elements` a span.
fn track_0_7(ties: usize, elements: usize) -> TrackSpec {
    let text = presets::builtin_site_text("table-6-1-steady-state.toml")
        .expect("built in")
        .replace("tie_spacing_m = 0.6 ", "tie_spacing_m = 0.7 ")
        .replace("tie_count = 21", &format!("tie_count = {ties}"))
        .replace(
            "elements_per_span = 4",
            &format!("elements_per_span = {elements}"),
        )
        .replace("end_damping_length_m = 0.6 ", "end_damping_length_m = 0.7 ");
    let mut spec = wildtwin::scenario::site::Site::parse(&text, "table-6-1-at-0.7-m.toml")
        .unwrap()
        .track;
    assert_eq!(spec.support.ties()[1].x - spec.support.ties()[0].x, 0.7);
    spec.set_elements_per_span(elements);
    spec
}

/// What a steady run of Table 6.1's wheel (500 kg, 85 kN, Hertz) shows
/// beyond 20 m.
#[derive(Debug)]
struct Run {
    /// The rail's largest downward deflection anywhere behind or ahead of
    /// the wheel (m), and how far behind the wheel it lies (m).
    deflection: f64,
    lag: f64,
    /// Extremes of the contact force (N).
    contact: (f64, f64),
    /// Where the rail under the wheel first stands 5 mm above its
    /// undeformed level (m), if it does; `None` also if the run diverged
    /// before (`diverged` then says where).
    uplift_at: Option<f64>,
    diverged_at: Option<f64>,
}

fn run(spec: TrackSpec, speed: f64, dt: f64, bonded: bool, to: f64) -> Run {
    let rider = Rider {
        rail: 0,
        vehicle: Vehicle::loaded_wheel(500.0, 85e3, 0.4572).unwrap(),
        start: 6.0,
        contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }),
        defects: vec![vec![]],
    };
    let mut sim = Simulation::new(Track::build(spec), vec![rider], vec![], speed, dt).unwrap();
    if bonded {
        sim = sim.without_lift_off().unwrap();
    }
    let mut out = Run {
        deflection: 0.0,
        lag: 0.0,
        contact: (f64::MAX, 0.0),
        uplift_at: None,
        diverged_at: None,
    };
    let sample_every = (0.05 / (speed * dt)).max(1.0) as usize;
    for step in 0.. {
        let x = sim.wheel_x(0);
        if x > to {
            break;
        }
        if sim.step().is_err() {
            out.diverged_at = Some(x);
            break;
        }
        let view = sim.rail(0);
        let u = view.state().0;
        let under = view.rail_field(x, u).unwrap().displacement;
        if out.uplift_at.is_none() && under > 5e-3 {
            out.uplift_at = Some(x);
        }
        if x < 20.0 {
            continue;
        }
        let p = view.contact_forces()[0];
        out.contact = (out.contact.0.min(p), out.contact.1.max(p));
        if step % sample_every == 0 {
            for k in 0..300 {
                let behind = 12.0 - 0.05 * k as f64;
                let d = -view.rail_field(x - behind, u).unwrap().displacement;
                if d > out.deflection {
                    (out.deflection, out.lag) = (d, behind);
                }
            }
        }
    }
    out
}

#[test]
fn eq_6_1_gives_the_thesis_critical_speed() {
    // section 6.3: 358 m/s from eq 6.1 for the 0.7 m spacing; tolerance 0.5%
    let v = track_0_7(21, 4).critical_speed().unwrap();
    assert!((v - 358.0).abs() / 358.0 < 0.005, "{v} m/s");
}

#[test]
fn on_bonded_supports_steady_running_holds_to_400_m_s_and_deflects_the_rail_most_near_340_m_s() {
    // Fig 6.8: the largest deflection grows with speed up to the critical
    // speed, "about 340 m/s" on the FE track (358 m/s by eq 6.1), then
    // falls; Fig 6.7: it lags further behind the wheel the faster it runs.
    // Measured: peak at 340-350 m/s (1.659 mm, against 1.116 mm at 100
    // m/s), lag 0 to 0.85 m; contact 49-122 kN of 85.
    let speeds = [100.0, 200.0, 300.0, 320.0, 340.0, 360.0, 380.0, 400.0];
    let runs: Vec<Run> = speeds
        .iter()
        .map(|&v| run(track_0_7(81, 4), v, 2e-5, true, 40.0))
        .collect();
    for (v, r) in speeds.iter().zip(&runs) {
        assert!(r.diverged_at.is_none() && r.uplift_at.is_none(), "{v} m/s: {r:?}");
        assert!(
            r.contact.0 > 0.4 * 85e3 && r.contact.1 < 1.6 * 85e3,
            "{v} m/s: {r:?}"
        );
    }
    let peak = (0..runs.len())
        .max_by(|&a, &b| runs[a].deflection.total_cmp(&runs[b].deflection))
        .unwrap();
    // the peak within 6% of 340 m/s: the sweep's step is 20 m/s
    assert!(
        (speeds[peak] - 340.0).abs() <= 20.0,
        "peak at {} m/s: {runs:?}",
        speeds[peak]
    );
    assert!(
        runs.windows(2)
            .take(peak)
            .all(|w| w[1].deflection > w[0].deflection),
        "{runs:?}"
    );
    assert!(
        runs.windows(2)
            .skip(peak)
            .all(|w| w[1].deflection < w[0].deflection),
        "{runs:?}"
    );
    assert!(runs.windows(2).all(|w| w[1].lag >= w[0].lag), "{runs:?}");
    assert!(runs[peak].deflection > 1.3 * runs[0].deflection, "{runs:?}");
}

#[test]
fn on_liftable_supports_the_rail_ahead_lifts_without_bound_from_0_6_of_the_critical_speed() {
    // 200 m/s (0.56 V_cr) runs steadily on liftable supports; at 225 m/s
    // (0.63 V_cr) the rail under the wheel rises 5 mm above its undeformed
    // level after 45 m (measured 44.9 m) and later diverges, where the
    // same run on bonded supports stays steady.
    let steady = run(track_0_7(121, 4), 200.0, 2e-5, false, 70.0);
    assert!(
        steady.diverged_at.is_none() && steady.uplift_at.is_none(),
        "{steady:?}"
    );
    assert!(steady.deflection < 1.5e-3, "{steady:?}");
    let bonded = run(track_0_7(121, 4), 225.0, 2e-5, true, 70.0);
    assert!(
        bonded.diverged_at.is_none() && bonded.uplift_at.is_none(),
        "{bonded:?}"
    );
    let lifted = run(track_0_7(121, 4), 225.0, 2e-5, false, 70.0);
    let onset = lifted.uplift_at.expect("the rail lifts under the wheel");
    // the onset is the model's: a halved time step and a halved element
    // move it by under 2% (measured 0.31% and 1.0%)
    for (what, r) in [
        ("dt/2", run(track_0_7(121, 4), 225.0, 1e-5, false, 70.0)),
        ("h/2", run(track_0_7(121, 8), 225.0, 2e-5, false, 70.0)),
    ] {
        let x = r.uplift_at.expect("the rail lifts under the wheel");
        assert!(
            (x - onset).abs() / onset < 0.02,
            "{what}: {x} m against {onset} m"
        );
    }
}
