//! Vehicle-track interaction in the time domain (Dong 1994, chapters 2, 4, 6).

use wildtwin::model::contact::{ContactLaw, ContactModel};
use wildtwin::model::irregularity::WheelDefect;
use wildtwin::model::track::{Support, Track};
use wildtwin::model::vehicle::Vehicle;
use wildtwin::scenario::presets::{self, InteractionCase};
use wildtwin::sim::truth::{self, GroundTruth};
use wildtwin::sim::{Rider, SimError, Simulation};

fn run_case(case: &InteractionCase, dt: f64) -> GroundTruth {
    let track = Track::build(case.track.clone());
    let mut sim = Simulation::new(
        track,
        case.riders.clone(),
        case.rail_defects.clone(),
        case.speed,
        dt,
    )
    .unwrap();
    let steps = wildtwin::run::steps_for(case.distance, case.speed, dt);
    let mut truth = GroundTruth::new(sim.wheel_count(), vec![], vec![]);
    truth::run(&mut sim, steps, &mut truth).unwrap();
    truth
}

fn refine_rail(case: &mut InteractionCase, factor: usize) {
    if let Support::Discrete {
        elements_per_span, ..
    } = &mut case.track.support
    {
        *elements_per_span *= factor;
    }
}

#[test]
fn br_haversine_impact_converges_in_time_step_and_element_length() {
    // The bound: halving dt, and halving the element length, each
    // change the peak impact force by under 2% (measured 0.08% and 0.26%).
    let case = presets::br_haversine().unwrap();
    let base = run_case(&case, 2e-5).wheels[0].peak;
    let half_dt = run_case(&case, 1e-5).wheels[0].peak;
    let mut fine = case.clone();
    refine_rail(&mut fine, 2);
    let half_h = run_case(&fine, 2e-5).wheels[0].peak;
    for (what, p) in [("dt/2", half_dt), ("h/2", half_h)] {
        assert!(((p - base) / base).abs() < 0.02, "{what}: {p} vs {base}");
    }
    // the dip throws the wheel: an impact well above the static load, and a
    // loss of contact before it (Fig 4.23's sequence)
    let w = run_case(&case, 2e-5).wheels[0];
    assert!(w.peak > 2.5 * 82e3 && w.min == 0.0, "{w:?}");
}

fn table_6_1_wheel(speed_km_h: f64) -> InteractionCase {
    let site = presets::builtin_site("table-6-1-steady-state.toml").unwrap();
    let ties = site.track.support.ties();
    let start = ties[4].x;
    InteractionCase {
        description: "perfect 1-DOF wheel on the Table 6.1 track".into(),
        riders: vec![Rider {
            rail: 0,
            vehicle: Vehicle::loaded_wheel(500.0, 85e3, 0.4572).unwrap(),
            start,
            contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }),
            defects: vec![vec![]],
        }],
        rail_defects: vec![],
        speed: speed_km_h / 3.6,
        distance: ties[16].x - start,
        track: site.track,
    }
}

#[test]
fn steady_state_at_20_km_h_stays_within_1_percent_of_the_static_load() {
    // Section 6.2: with perfect wheel and rail only the tie-passing
    // variation of the track stiffness excites the wheel; at 20 km/h it stays
    // within 1% of the static load.
    let truth = run_case(&table_6_1_wheel(20.0), 5e-5);
    let w = truth.wheels[0];
    for p in [w.peak, w.min] {
        assert!(((p - 85e3) / 85e3).abs() < 0.01, "{w:?}");
    }
    // and it does vary, at the tie-passing period
    assert!(w.peak - w.min > 1.0, "{w:?}");
}

/// On a track that does not move with the wheel, the selected inverse is
/// taken anew as the wheel runs on: over 12 ties of the Table 6.1 track at
/// 100 km/h (a 1-DOF wheel, dt = 5e-5 s) the contact force is that of one
/// solve per wheel (measured: 1e-12 of the static load; 0.9% if the
/// inverse stayed where the wheel started).
#[test]
fn on_a_fixed_track_the_selected_inverse_follows_the_wheel() {
    let case = table_6_1_wheel(100.0);
    let build = || {
        let track = Track::build(case.track.clone());
        Simulation::new(track, case.riders.clone(), vec![], case.speed, 5e-5).unwrap()
    };
    let mut selected = build();
    let mut exact = build().with_one_solve_per_wheel().unwrap();
    assert_eq!(selected.solves_per_step(), 1);
    let steps = (case.distance / case.speed / 5e-5) as usize;
    let mut worst = 0.0_f64;
    for _ in 0..steps {
        selected.step().unwrap();
        exact.step().unwrap();
        worst = worst.max((selected.contact_forces()[0] - exact.contact_forces()[0]).abs() / 85e3);
    }
    assert!(worst < 1e-8, "{worst:e} of the static load");
}

#[test]
fn at_rest_the_static_equilibrium_holds() {
    let mut case = table_6_1_wheel(0.0);
    case.distance = 1.0;
    let track = Track::build(case.track.clone());
    let mut sim = Simulation::new(track, case.riders, vec![], 0.0, 5e-5).unwrap();
    let start = sim.state().0.to_vec();
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    let p = sim.contact_forces()[0];
    assert!(((p - 85e3) / 85e3).abs() < 1e-9, "{p}");
    // no drift from the settled state (round-off of a 1e-3 m deflection)
    let drift = sim
        .state()
        .0
        .iter()
        .zip(&start)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-12, "drift {drift} m");
}

#[test]
fn a_bogie_side_carries_its_static_load_on_each_wheel() {
    // Model III with Table 7.1's vehicle on its track: at rest each wheel
    // carries the static load it was built for.
    let site = presets::builtin_site("table-7-1-corrugation.toml").unwrap();
    let bogie = presets::table_7_1_bogie();
    let centre = site.track.support.ties()[10].x;
    let rider = Rider {
        rail: 0,
        vehicle: Vehicle::bogie_side(&bogie).unwrap(),
        start: centre,
        contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }),
        defects: vec![vec![], vec![]],
    };
    let mut sim = Simulation::new(Track::build(site.track.clone()), vec![rider], vec![], 10.0, 2e-5).unwrap();
    for p in sim.contact_forces() {
        assert!(((p - 85e3) / 85e3).abs() < 1e-6, "{p}");
    }
    assert!((sim.wheel_x(0) - sim.wheel_x(1) - 2.4).abs() < 1e-12);
    // an end-to-end imbalance of 10 kN: 90 and 80 kN at rest
    let mut uneven = bogie;
    uneven.load_imbalance = 10e3;
    let site = presets::builtin_site("table-7-1-corrugation.toml").unwrap();
    let rider2 = Rider {
        rail: 0,
        vehicle: Vehicle::bogie_side(&uneven).unwrap(),
        start: centre,
        contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }),
        defects: vec![vec![], vec![]],
    };
    let sim2 = Simulation::new(Track::build(site.track), vec![rider2], vec![], 10.0, 2e-5).unwrap();
    let p = sim2.contact_forces();
    assert!(
        (p[0] - 90e3).abs() < 1e-6 * 90e3 && (p[1] - 80e3).abs() < 1e-6 * 80e3,
        "{p:?}"
    );
    for _ in 0..500 {
        sim.step().unwrap();
    }
    for p in sim.contact_forces() {
        assert!(((p - 85e3) / 85e3).abs() < 0.05, "rolling on: {p}");
    }
}

#[test]
fn a_wheel_flat_strikes_once_a_revolution() {
    let mut case = table_6_1_wheel(60.0);
    let radius = 0.4572;
    let length = 0.05;
    case.riders[0].defects = vec![vec![WheelDefect::Haversine {
        start: 1.0,
        length,
        depth: WheelDefect::haversine_depth(length, radius),
    }]];
    let truth = run_case(&case, 2e-5);
    let w = truth.wheels[0];
    assert!(w.peak > 1.5 * 85e3, "{w:?}");
    // the strike comes just after the flat has passed the contact point
    let travelled = w.peak_x - case.riders[0].start;
    let circumference = 2.0 * std::f64::consts::PI * radius;
    let since_flat = (travelled - 1.0).rem_euclid(circumference);
    assert!(since_flat < 0.15, "peak {since_flat} m after the flat's start");
}

#[test]
fn a_too_coarse_time_step_is_refused() {
    let case = presets::br_haversine().unwrap();
    let track = Track::build(case.track.clone());
    match Simulation::new(track, case.riders, vec![], case.speed, 5e-4) {
        Err(SimError::TimeStepTooCoarse { frequency, limit, .. }) => {
            assert!(frequency > 500.0 && frequency < 2000.0, "{frequency}");
            assert!(limit < 2e-4);
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted"),
    }
}

fn with_contact(case: &InteractionCase, model: ContactModel) -> InteractionCase {
    let mut c = case.clone();
    for r in &mut c.riders {
        r.contact = model;
    }
    c
}

#[test]
fn contact_models_rank_as_in_fig_4_20() {
    // Section 4.3.1, Fig 4.20: the Hertz point contact gives the lowest first
    // peak; Tunna's maximum overlap overestimates it against the adaptive
    // model (measured here: 332, 379 and 369 kN). The dip's concave bottom
    // (radius 0.53 m) nearly conforms to the 0.5 m wheel, so the patch
    // models see a wider, stiffer contact than a point law can.
    let case = presets::br_haversine().unwrap();
    let peak = |m: ContactModel| run_case(&with_contact(&case, m), 2e-5).wheels[0].peak;
    let hertz = peak(ContactModel::Point(ContactLaw::Hertz { constant: 1e11 }));
    let tunna = peak(ContactModel::Tunna { constant: 1e11 });
    let adaptive = peak(ContactModel::Adaptive {
        constant: 1e11,
        springs: 20,
    });
    assert!(hertz < adaptive && adaptive < tunna, "{hertz} {adaptive} {tunna}");
}

#[test]
fn adaptive_contact_on_a_perfect_wheel_behaves_as_hertz() {
    // eq 2.42 reproduces eq 2.37, so on a perfect wheel and rail the two
    // models give the same steady response (within 0.1% of the load).
    let case = table_6_1_wheel(60.0);
    let hertz = run_case(&case, 2e-5).wheels[0];
    let adaptive = run_case(
        &with_contact(
            &case,
            ContactModel::Adaptive {
                constant: 1e11,
                springs: 20,
            },
        ),
        2e-5,
    )
    .wheels[0];
    for (a, h) in [(adaptive.peak, hertz.peak), (adaptive.min, hertz.min)] {
        assert!(((a - h) / 85e3).abs() < 1e-3, "{a} vs {h}");
    }
}

#[test]
fn a_void_under_a_tie_opens_its_pad_until_a_wheel_presses_the_rail_down() {
    // Section 6.6, eqs 2.35-2.36: the bed under tie 10 lies 1 mm low; the tie
    // settles into it and the rail spans the gap above, until the wheel's
    // deflection closes it.
    // (the wheel starts 4.8 m away, beyond the uplift of its deflection bowl,
    // which on this track lifts the rail off the pads 1.7-4 m from a wheel)
    let mut case = case_without_void();
    if let Support::Discrete { ties, .. } = &mut case.track.support {
        ties[10].height_offset = -1.0e-3;
    }
    let track = Track::build(case.track.clone());
    let mut sim = Simulation::new(track, case.riders.clone(), vec![], case.speed, 5e-5).unwrap();
    assert!(
        !sim.pad_in_contact(10) && sim.ballast_in_contact(10),
        "the rail spans the void"
    );
    assert!(sim.pad_in_contact(11) && sim.pad_in_contact(12));
    let (mut closed, mut peak) = (false, 0.0_f64);
    let steps = (case.distance / case.speed / 5e-5) as usize;
    for _ in 0..steps {
        sim.step().unwrap();
        closed |= sim.pad_in_contact(10);
        peak = peak.max(sim.contact_forces()[0]);
    }
    assert!(closed, "the wheel pressed the rail onto the tie");
    // running over the void costs some dynamic load, even at 20 km/h
    let intact = run_case(&case_without_void(), 5e-5).wheels[0].peak;
    assert!(peak > intact, "{peak} vs {intact}");
}

fn case_without_void() -> InteractionCase {
    let mut case = table_6_1_wheel(20.0);
    let ties = case.track.support.ties();
    let start = ties[2].x;
    case.distance += case.riders[0].start - start;
    case.riders[0].start = start;
    case
}

/// The BR wheel and dip, the dip 100 spans in, on a line of `ties` site
/// ties (extended beyond by the line).
fn long_br(ties: usize) -> (InteractionCase, f64) {
    let mut case = presets::br_haversine().unwrap();
    let Support::Discrete { ties: t, .. } = &mut case.track.support else {
        panic!()
    };
    let template = t[0].clone();
    *t = (0..ties)
        .map(|i| wildtwin::model::track::TieSupport {
            x: i as f64 * 0.79,
            ..template.clone()
        })
        .collect();
    let dip = 100.0 * 0.79 + 0.395;
    case.rail_defects = vec![wildtwin::model::irregularity::RailDefect::HaversineDip {
        start: dip - 0.075,
        length: 0.15,
        depth: 2.15e-3,
    }];
    case.riders[0].start = 10.0 * 0.79;
    case.distance = 190.0 * 0.79 - case.riders[0].start;
    (case, dip)
}

fn run_recorded(mut sim: Simulation, case: &InteractionCase, dt: f64) -> (GroundTruth, usize) {
    let steps = wildtwin::run::steps_for(case.distance, case.speed, dt);
    let mut truth = GroundTruth::new(sim.wheel_count(), vec![], vec![]);
    truth::run(&mut sim, steps, &mut truth).unwrap();
    (truth, sim.window_shifts())
}

#[test]
fn a_moving_window_matches_a_long_fixed_track() {
    // Section 2.4.2: a 21-tie window cut and merged along 180 spans against
    // the same run on a fixed 200-tie track, lift-off on. The peak at the
    // dip agrees within 1% (measured 0.001%), and the shifts do not disturb
    // the contact force on the perfect track before the dip: within 0.5% of
    // the static load of the fixed track's at the same positions (measured
    // 228 N, 0.28%; without lift-off 15 N).
    let dt = 2e-5;
    let (case, dip) = long_br(200);
    let fixed = Simulation::new(
        Track::build(case.track.clone()),
        case.riders.clone(),
        case.rail_defects.clone(),
        case.speed,
        dt,
    )
    .unwrap();
    let (fixed, _) = run_recorded(fixed, &case, dt);
    let line = wildtwin::model::track::Line::new(long_br(21).0.track).unwrap();
    let moving = Simulation::on_line(
        line,
        21,
        case.riders.clone(),
        case.rail_defects.clone(),
        case.speed,
        dt,
    )
    .unwrap();
    let (moving, shifts) = run_recorded(moving, &case, dt);
    assert!(shifts >= 170, "the window moved {shifts} times");
    let (pf, pm) = (fixed.wheels[0].peak, moving.wheels[0].peak);
    assert!(
        ((pm - pf) / pf).abs() < 0.01,
        "peak {pm} on the window vs {pf} fixed"
    );
    assert!((fixed.wheels[0].peak_x - dip).abs() < 0.3);
    // before the dip (and past the start-up transient): same force throughout
    let worst = fixed
        .rows
        .iter()
        .zip(&moving.rows)
        .filter(|(f, _)| f[1] > 20.0 && f[1] < dip - 2.0)
        .map(|(f, m)| (f[2] - m[2]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.005 * 82e3, "largest difference {worst} N");
}

#[test]
fn speed_may_vary_in_time() {
    // braking from 80 to 40 km/h over 0.2 s, then steady: distance is the
    // integral of the profile
    let case = table_6_1_wheel(80.0);
    let track = Track::build(case.track.clone());
    let mut sim = Simulation::new(track, case.riders, vec![], case.speed, 5e-5).unwrap();
    let (v0, v1) = (80.0 / 3.6, 40.0 / 3.6);
    sim.set_speed_profile(vec![(0.0, v0), (0.2, v1)]).unwrap();
    for _ in 0..6000 {
        sim.step().unwrap();
    }
    let expected = 0.5 * (v0 + v1) * 0.2 + v1 * 0.1;
    assert!(
        (sim.distance() - expected).abs() < 1e-9,
        "{} vs {expected}",
        sim.distance()
    );
    assert!((sim.speed_at(0.3) - v1).abs() < 1e-12);
    assert!(sim.set_speed_profile(vec![(0.1, 5.0), (0.0, 5.0)]).is_err());
}

/// Table 7.1's bogie side on the Table 6.1 track at 80 km/h with 100 mm,
/// 1 mm deep haversine flats (section 4.6) on the wheels flagged.
fn two_wheel_case(lead: bool, trail: bool) -> InteractionCase {
    let site = presets::builtin_site("table-6-1-steady-state.toml").unwrap();
    let (vehicle, _) = presets::vehicle("table-7.1").unwrap();
    let ties = site.track.support.ties();
    let start = ties[5].x + 1.2;
    let flat = |strike_after: f64| WheelDefect::Haversine {
        start: strike_after - 0.05,
        length: 0.1,
        depth: 1e-3,
    };
    InteractionCase {
        description: "two-wheel interaction".into(),
        riders: vec![Rider {
            rail: 0,
            vehicle,
            start,
            contact: ContactModel::Point(ContactLaw::Hertz { constant: 1.0e11 }),
            defects: vec![
                if lead { vec![flat(1.0)] } else { vec![] },
                if trail { vec![flat(1.25)] } else { vec![] },
            ],
        }],
        rail_defects: vec![],
        speed: 80.0 / 3.6,
        distance: 2.2,
        track: site.track,
    }
}

#[test]
fn dynamic_forces_of_two_flatted_wheels_superpose() {
    // Section 4.6, Fig 4.37: the dynamic force of each wheel with flats on
    // both equals, nearly, the sum of those of the runs with one flat each,
    // the nonlinear contact notwithstanding; and the impact reaches the other
    // wheel through the rail, delayed by the wave travel over the 2.4 m axle
    // spacing (the thesis: about 1.3 ms, 1850 m/s; measured 1.18 ms,
    // 2030 m/s).
    let dt = 2e-5;
    let both = run_case(&two_wheel_case(true, true), dt);
    let lead = run_case(&two_wheel_case(true, false), dt);
    let trail = run_case(&two_wheel_case(false, true), dt);
    let col = |w: usize| 1 + 7 * w + 1; // contact force of wheel w
    let p0 = 85e3;
    for w in 0..2 {
        let c = col(w);
        let superposed: Vec<f64> = lead
            .rows
            .iter()
            .zip(&trail.rows)
            .map(|(l, t)| l[c] + t[c] - p0)
            .collect();
        let direct: Vec<f64> = both.rows.iter().map(|r| r[c]).collect();
        let peak = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
        let (dp, sp) = (peak(&direct), peak(&superposed));
        assert!(dp > 1.3 * p0, "wheel {w}: an impact ({dp} N)");
        // the dynamic peaks agree within 5% (measured: 0.1% leading, 3.1%
        // trailing); pointwise the loss of contact, which a sum of runs
        // cannot clip, leaves a few per cent
        assert!(
            ((sp - dp) / (dp - p0)).abs() < 0.05,
            "wheel {w}: peak {dp} direct vs {sp} superposed"
        );
        let rms = (direct
            .iter()
            .zip(&superposed)
            .map(|(d, s)| (d - s).powi(2))
            .sum::<f64>()
            / direct.len() as f64)
            .sqrt();
        assert!(rms < 0.05 * (dp - p0), "wheel {w}: RMS difference {rms} N");
    }
    // across-wheel force: against a run without flats, the lead-only run's
    // disturbance reaches the trailing wheel one rail-wave transit after it
    // starts at the leading wheel
    let base = run_case(&two_wheel_case(false, false), dt);
    let onset = |c: usize, fraction: f64| {
        let d: Vec<f64> = lead
            .rows
            .iter()
            .zip(&base.rows)
            .map(|(l, b)| (l[c] - b[c]).abs())
            .collect();
        let max = d.iter().copied().fold(0.0, f64::max);
        lead.rows[d.iter().position(|&x| x > fraction * max).expect("a disturbance")][0]
    };
    let arrival = onset(col(1), 0.02) - onset(col(0), 0.02);
    let speed = 2.4 / arrival;
    assert!(
        (500.0..4000.0).contains(&speed),
        "across-wheel delay {arrival} s: {speed} m/s"
    );
}

/// How much track a moving window must leave beyond the wheel, in decay
/// lengths of the rail (`Line::decay_length`, 0.74 m here): the Table 6.1
/// wheel at 148 km/h (the steady-state preset) on windows of 21, 31 and
/// 61 ties (0.6 m apart). 31 ties (9 m beyond the wheel, 12.2 decay
/// lengths) agree with 61 within 0.5% of the static load in the peak and
/// the minimum (measured 0.069%); 21 ties (6 m, 8.2 decay lengths) miss by
/// more than 1% (measured 1.42%; 8.3% of false tie-passing dynamics before
/// the window's end zones were stiffness-damped,
/// `model::track::WINDOW_END_STIFFNESS_DAMPING`). With the CP
/// test car (`tests/convergence.rs`) 9.3 decay lengths converge and 8.0 do
/// not, and the BR window test above passes at 9.1: about 9 decay lengths
/// are needed on each of these tracks.
#[test]
fn a_window_leaves_nine_decay_lengths_beyond_the_wheel() {
    let case = presets::interaction_preset("steady-table-6.1").unwrap().unwrap();
    let line = wildtwin::model::track::Line::new(case.track.clone()).unwrap();
    let decay = line.decay_length();
    assert!((0.70..0.78).contains(&decay), "{decay}");
    let extremes = |ties: usize| {
        let sim = Simulation::on_line(
            line.clone(),
            ties,
            case.riders.clone(),
            case.rail_defects.clone(),
            case.speed,
            2e-5,
        )
        .unwrap();
        let (truth, _) = run_recorded(sim, &case, 2e-5);
        truth.wheels[0]
    };
    let (short, enough, long) = (extremes(21), extremes(31), extremes(61));
    let s = long.static_load;
    let off = |w: &wildtwin::sim::truth::WheelExtremes| {
        ((w.peak - long.peak).abs().max((w.min - long.min).abs())) / s
    };
    let margin = |ties: usize| (ties - 1) as f64 * 0.6 / 2.0 / decay;
    eprintln!(
        "21 ties ({:.1} decay lengths): {:.2}%; 31 ({:.1}): {:.3}% of static",
        margin(21),
        off(&short) * 100.0,
        margin(31),
        off(&enough) * 100.0
    );
    assert!(off(&enough) < 0.005, "31 ties: {}", off(&enough));
    assert!(off(&short) > 0.01, "21 ties: {}", off(&short));
}
