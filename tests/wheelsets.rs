//! Trains on complete wheelsets (issue 20): the CP test consist on coupled
//! rails with each truck's two axles as the reduced Table 3.3 wheelset
//! ([`wildtwin::model::wheelset`]) instead of each truck side's two wheels
//! on their own.

use std::path::Path;
use std::sync::atomic::AtomicUsize;
use wildtwin::model::track::{Line, Rails};
use wildtwin::model::wheelset::Wheelset;
use wildtwin::scenario::site::Site;
use wildtwin::sim::train::{Pass, Train, TrainError, observe_rails, run_rails};
use wildtwin::sim::truth::Trace;

const STATIC: f64 = 146.8e3;

fn line(rails: Rails) -> Line {
    let mut site = Site::load(Path::new("sites/cp-mountain-sub.toml")).unwrap();
    site.track.rails = rails;
    site.line().unwrap()
}

fn consist(wheelset: Option<Wheelset>) -> Train {
    let mut train =
        wildtwin::scenario::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).unwrap();
    train.wheelset = wheelset;
    train
}

/// The contact forces of every step, per rail, of `train` running
/// `distance` on `line` from the start of its pass at 88.5 km/h, and each
/// rail's wheels' static loads.
fn contact_histories(train: &Train, line: &Line, distance: f64, dt: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let pass = Pass::over_site(train, line, None, Some(distance), None).unwrap();
    let speed = 88.5 / 3.6;
    let mut rails = pass.build(train, line, &[], speed, dt).unwrap();
    let statics: Vec<Vec<f64>> = rails
        .rails
        .iter()
        .map(|r| r.wheels.iter().map(|w| w.static_load).collect())
        .collect();
    let mut observers = vec![Trace::default(), Trace::default()];
    observe_rails(&rails, &mut observers);
    let steps = wildtwin::run::steps_for(distance, speed, dt);
    run_rails(&mut rails, &mut observers, steps, &AtomicUsize::new(0)).unwrap();
    observers
        .into_iter()
        .zip(statics)
        .map(|(mut o, s)| (o.take().contact, s))
        .collect()
}

/// The most any wheel's contact force strays from its static load in a
/// history of `statics.len()` wheels, as a share of that load.
fn swing(history: &[f64], statics: &[f64]) -> f64 {
    let n = statics.len();
    history
        .iter()
        .enumerate()
        .map(|(i, p)| (p - statics[i % n]).abs() / statics[i % n])
        .fold(0.0, f64::max)
}

/// Settled on the CP site, every wheel of the consist on complete wheelsets
/// carries its static load (the truck's level reactions) within 1e-6, the
/// trucks' weights are the consist's (the wheelsets' 1319 kg each taken out
/// of the body shares), and the side-to-side imbalance reaches the wheels
/// shifted by the axle's lever: with 8 kN more on each left wheel, the
/// journals' loads differ by 8 kN, and the wheels', the journals outboard
/// of them, by `8 kN y_j / y_w` (1.03 m against 0.75 m: 10.99 kN), within
/// 1e-6 (the axle's weight is shared evenly).
#[test]
fn a_train_on_complete_wheelsets_settles_on_its_trucks_reactions() {
    let imbalanced = |wheelset| {
        let mut train = consist(wheelset);
        for car in &mut train.cars {
            car.side_imbalance = 8e3;
        }
        train
    };
    let line = line(Rails::Coupled);
    let history = contact_histories(&imbalanced(Some(Wheelset::aar_type_c())), &line, 0.0, 5e-5);
    let split = contact_histories(&imbalanced(None), &line, 0.0, 5e-5);
    let mut total = [0.0, 0.0];
    for (rail, (forces, statics)) in history.iter().enumerate() {
        for (p, s) in forces.iter().zip(statics) {
            assert!((p - s).abs() < 1e-6 * s, "rail {rail}: {p} vs {s}");
        }
        total[0] += statics.iter().sum::<f64>();
        total[1] += split[rail].1.iter().sum::<f64>();
    }
    assert!((total[0] - total[1]).abs() < 1e-6 * total[1], "{total:?}");
    let (left, right) = (&history[0].1, &history[1].1);
    let (left_split, right_split) = (&split[0].1, &split[1].1);
    eprintln!(
        "first truck's leading wheels: {:.0} / {:.0} N on wheelsets, {:.0} / {:.0} N on their own",
        left[0], right[0], left_split[0], right_split[0]
    );
    let w = Wheelset::aar_type_c();
    let lever = w.journal_from_centre / w.wheel_from_centre;
    let (joined, split) = (left[0] - right[0], left_split[0] - right_split[0]);
    assert!((split - 8e3).abs() < 1e-6 * STATIC, "{split}");
    assert!(
        (joined - split * lever).abs() < 1e-6 * STATIC,
        "{joined} vs {}",
        split * lever
    );
}

/// On complete wheelsets too, the influences read from the selected inverse
/// give the contact forces of one solve per wheel within 1e-5 of the static
/// load over 300 steps (what they neglect within a step: one rail's wheels'
/// load on the other's through the track, as on coupled rails without
/// wheelsets; the wheels of a truck load each other through its freedoms,
/// exactly).
#[test]
fn complete_wheelsets_selected_inverse_matches_one_solve_per_wheel() {
    let train = consist(Some(Wheelset::aar_type_c()));
    let line = line(Rails::Coupled);
    let pass = Pass::over_site(&train, &line, None, None, None).unwrap();
    let build = || {
        pass.build(&train, &line, &[], 88.5 / 3.6, 5e-5)
            .unwrap()
            .sims
            .remove(0)
    };
    let mut selected = build();
    let mut exact = build().with_one_solve_per_wheel().unwrap();
    let mut worst = 0.0_f64;
    for _ in 0..300 {
        selected.step().unwrap();
        exact.step().unwrap();
        for (a, b) in selected.contact_forces().iter().zip(exact.contact_forces()) {
            worst = worst.max((a - b).abs() / STATIC);
        }
    }
    eprintln!("selected inverse vs one solve per wheel: {worst:e} of the static load");
    assert!(worst < 1e-5, "{worst:e}");
}

/// What the axle adds in the time domain: with the CP consist's flats on
/// the left, the right rail's perfect wheels on coupled rails swing by 22%
/// of their static loads with each truck side's wheels on their own (the
/// ties alone carry the impacts across), and by more on complete
/// wheelsets, the axle carrying the flats' P2 (measured below). The struck
/// wheels' own peaks move by under 10%.
#[test]
fn complete_wheelsets_carry_the_flats_to_the_other_rail() {
    let line = line(Rails::Coupled);
    let (distance, dt) = (1.2, 5e-5);
    let split = contact_histories(&consist(None), &line, distance, dt);
    let joined = contact_histories(&consist(Some(Wheelset::aar_type_c())), &line, distance, dt);
    let (alone, axle) = (swing(&split[1].0, &split[1].1), swing(&joined[1].0, &joined[1].1));
    let peak = |h: &[f64]| h.iter().fold(0.0, |m: f64, p| m.max(*p));
    let (p_split, p_joined) = (peak(&split[0].0), peak(&joined[0].0));
    eprintln!(
        "right rail's perfect wheels swing by {:.1}% (on their own {:.1}%); struck peak {:.0} vs {:.0} N",
        axle * 100.0,
        alone * 100.0,
        p_joined,
        p_split
    );
    assert!(axle > alone, "{axle} vs {alone}");
    assert!((p_joined / p_split - 1.0).abs() < 0.10, "{p_joined} vs {p_split}");
}

/// Complete wheelsets join the two rails' wheels: on independent rails a
/// pass refuses them, naming the rule.
#[test]
fn complete_wheelsets_need_coupled_rails() {
    let train = consist(Some(Wheelset::aar_type_c()));
    let line = line(Rails::Independent);
    let pass = Pass::over_site(&train, &line, None, None, None).unwrap();
    let e = pass.build(&train, &line, &[], 20.0, 5e-5).err().unwrap();
    assert!(matches!(e, TrainError::WheelsetNeedsCoupledRails), "{e}");
    assert!(e.to_string().contains("need coupled rails"), "{e}");
}

/// The truck on complete wheelsets reduces to the two bogie sides of
/// Model III when its axles are massless, its wheels' masses the bogie
/// sides' 650 kg without rotary inertia, and its journals at the wheels:
/// the axle then carries no load, and a bar with its mass at the ends is
/// two independent masses (module doc of `wheelset`). The 1.2 m of the CP
/// consist over the CP site on coupled rails, both ways: every contact
/// force within 1e-8 of the static load (measured 8.5e-11, the contact
/// Newton's tolerance). With the journals 1 cm outboard of the wheels the
/// axle's lever moves them by 2.9e-3 (not tested).
#[test]
fn a_massless_wheelset_with_its_journals_at_the_wheels_is_the_bogie_sides_own_wheels() {
    let mut bare = Wheelset::aar_type_c();
    bare.density = 1e-6;
    bare.wheel_mass = 650.0;
    bare.wheel_rotary_inertia = 0.0;
    bare.journal_from_centre = bare.wheel_from_centre;
    let line = line(Rails::Coupled);
    let (distance, dt) = (1.2, 5e-5);
    let split = contact_histories(&consist(None), &line, distance, dt);
    let joined = contact_histories(&consist(Some(bare)), &line, distance, dt);
    let mut worst = 0.0_f64;
    for (a, b) in split.iter().zip(&joined) {
        assert_eq!(a.0.len(), b.0.len());
        for (p, q) in a.0.iter().zip(&b.0) {
            worst = worst.max((p - q).abs() / STATIC);
        }
    }
    eprintln!("massless wheelsets, journals at the wheels, vs the bogie sides' own wheels: {worst:e}");
    assert!(worst < 1e-8, "{worst:e}");
}
