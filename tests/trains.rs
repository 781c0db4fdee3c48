//! Whole consists on both rails: the example consists load and run, the
//! influences read from the selected inverse agree with one solve per
//! wheel, perfect wheels read their static loads while defective ones
//! strike, coupled rails reduce to the single-rail model under a symmetric
//! train and carry an impact across otherwise, and bad consists are
//! refused with the file and the entry.

use std::path::Path;
use std::sync::atomic::AtomicUsize;
use wildtwin::model::track::Line;
use wildtwin::scenario::site::Site;
use wildtwin::sim::train::{Pass, Side, TrainRun, observe_rails, run_rails, run_rails_in_turn};
use wildtwin::sim::truth::Extremes;

fn line(site: &str) -> Line {
    Site::load(Path::new(site)).unwrap().line().unwrap()
}

/// Run a consist `distance` metres at 88.5 km/h from the start of a pass.
fn run(consist: &str, site: &str, distance: f64, dt: f64) -> (TrainRun, Vec<Extremes>) {
    let train = wildtwin::scenario::consist::load(Path::new(consist)).unwrap();
    let line = line(site);
    let pass = Pass::over_site(&train, &line, None, Some(distance), None).unwrap();
    let speed = 88.5 / 3.6;
    let mut rails = pass.build(&train, &line, &[], speed, dt).unwrap();
    let mut observers = vec![Extremes::default(); 2];
    let steps = wildtwin::run::steps_for(distance, speed, dt);
    observe_rails(&rails, &mut observers);
    run_rails(&mut rails, &mut observers, steps, &AtomicUsize::new(0)).unwrap();
    (rails, observers)
}

#[test]
fn every_example_consist_loads_and_runs() {
    let mut seen = 0;
    for entry in std::fs::read_dir("consists").unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if path.extension().is_none_or(|e| e != "toml") || name == "car-types.toml" {
            continue;
        }
        seen += 1;
        // the long trains on the rigid-tie Table 6.1 track, a few steps
        let site = if name.starts_with("unit-coal") {
            "sites/table-6-1-steady-state.toml"
        } else if name.starts_with("br-") {
            "sites/br-newton-clark.toml"
        } else {
            "sites/cp-mountain-sub.toml"
        };
        let (rails, obs) = run(path.to_str().unwrap(), site, 0.01, 5e-5);
        let train = wildtwin::scenario::consist::load(&path).unwrap();
        assert_eq!(rails.rails[0].wheels.len(), train.axles(), "{name}");
        for (rail, o) in rails.rails.iter().zip(&obs) {
            for (w, e) in rail.wheels.iter().zip(&o.wheels) {
                // settled: every wheel starts on its static load
                assert!(
                    (e.static_load - w.static_load).abs() < 1e-6 * w.static_load,
                    "{name} {}",
                    w.id
                );
                assert!(e.peak.is_finite() && e.min >= 0.0);
            }
        }
    }
    assert_eq!(seen, 8, "the eight example consists");
}

#[test]
fn the_130_car_train_has_seeded_defects_of_a_realistic_share() {
    let t = wildtwin::scenario::consist::load(Path::new("consists/unit-coal-130-loaded.toml")).unwrap();
    let again = wildtwin::scenario::consist::load(Path::new("consists/unit-coal-130-loaded.toml")).unwrap();
    let wheels = 2 * t.axles();
    assert_eq!(t.axles(), 532);
    // 3.3% of the wheels drawn: 1064 wheels, so 35 expected
    assert!(
        (15..=60).contains(&t.treads.len()),
        "{} defective wheels",
        t.treads.len()
    );
    assert_eq!(
        t.treads.keys().collect::<Vec<_>>(),
        again.treads.keys().collect::<Vec<_>>()
    );
    assert!(t.treads.len() < wheels / 10);
    let empty = wildtwin::scenario::consist::load(Path::new("consists/unit-coal-130-empty.toml")).unwrap();
    assert!((empty.cars[5].wheel_load - 23.2e3).abs() < 1e-6);
    assert!((t.cars[5].wheel_load - 159.0e3).abs() < 1e-6);
}

/// The 5-car CP consist on the CP site, both rails, 1.5 m of the pass at
/// 88.5 km/h: the right rail's perfect wheels stay within 5% of their
/// static loads; the left rail's flats strike (the 63.5 mm flat of car 1's
/// first axle, phase 0, meets the rail within the first metre).
#[test]
fn cp_consist_perfect_wheels_read_static_and_flats_strike() {
    let (rails, obs) = run(
        "consists/cp-1988-test-loaded.toml",
        "sites/cp-mountain-sub.toml",
        1.5,
        5e-5,
    );
    for (rail, o) in rails.rails.iter().zip(&obs) {
        for (w, e) in rail.wheels.iter().zip(&o.wheels) {
            if rail.side == Side::Right {
                let ratio = e.peak / e.static_load;
                assert!((0.95..1.05).contains(&ratio), "{}: peak {ratio}", w.id);
                assert!(e.min / e.static_load > 0.95, "{}: min {}", w.id, e.min);
            }
        }
    }
    let left = &obs[0].wheels;
    assert_eq!(rails.rails[0].side, Side::Left);
    assert!(
        left[0].peak > 1.5 * left[0].static_load,
        "flat peak {}",
        left[0].peak
    );
    assert!(
        left[0].min < 0.5 * left[0].static_load,
        "unloading {}",
        left[0].min
    );
}

/// The CP consist's first simulation on `line` twice, with the influences
/// read from the selected inverse and with one solve per wheel, both run
/// `steps` steps at 88.5 km/h and dt = 5e-5 s: their solves a step and
/// their largest difference of contact force, as a share of the static
/// load.
fn selected_against_exact(line: &Line, steps: usize) -> ((usize, usize), f64) {
    let train = wildtwin::scenario::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).unwrap();
    let pass = Pass::over_site(&train, line, None, None, None).unwrap();
    let build = || {
        pass.build(&train, line, &[], 88.5 / 3.6, 5e-5)
            .unwrap()
            .sims
            .remove(0)
    };
    let mut selected = build();
    let mut exact = build().with_one_solve_per_wheel().unwrap();
    let solves = (selected.solves_per_step(), exact.solves_per_step());
    let mut worst = 0.0_f64;
    for _ in 0..steps {
        selected.step().unwrap();
        exact.step().unwrap();
        worst = worst.max(worst_difference(
            selected.contact_forces(),
            exact.contact_forces(),
            146.8e3,
        ));
    }
    (solves, worst)
}

/// The influences read from the selected inverse (module doc of `sim`)
/// give the contact forces of one solve per wheel: 20 wheels a rail,
/// adaptive contact, dt = 5e-5 s (a bogie's axles 13.5 decay lengths
/// apart).
/// The two rails stepped side by side on one thread (their substitutions in
/// one pass, `Simulation::step_pair`) against each on a thread of its own:
/// the default car over the CP site, its flat striking on the left rail,
/// the window shifting; every wheel's extremes and both rails' final
/// states the same bit for bit.
#[test]
fn rails_stepped_side_by_side_are_the_rails_stepped_alone_bit_for_bit() {
    let train = wildtwin::scenario::consist::load(Path::new("consists/cp-test-car-loaded.toml")).unwrap();
    let line = line("sites/cp-mountain-sub.toml");
    let (speed, dt, distance) = (88.5 / 3.6, 5e-5, 10.0);
    let steps = wildtwin::run::steps_for(distance, speed, dt);
    let run = |side_by_side: bool| {
        let pass = Pass::over_site(&train, &line, None, Some(distance), None).unwrap();
        let mut rails = pass.build(&train, &line, &[], speed, dt).unwrap();
        let mut observers = vec![Extremes::default(); 2];
        observe_rails(&rails, &mut observers);
        let progress = AtomicUsize::new(0);
        // in stretches, as a pass runs: each stretch pairs its rails anew
        for stretch in [steps / 3, steps - steps / 3] {
            if side_by_side {
                run_rails_in_turn(&mut rails, &mut observers, stretch, &progress).unwrap();
            } else {
                run_rails(&mut rails, &mut observers, stretch, &progress).unwrap();
            }
        }
        assert_eq!(progress.into_inner(), 2 * steps);
        (rails, observers)
    };
    let ((alone, alone_extremes), (paired, paired_extremes)) = (run(false), run(true));
    assert!(alone.sims[0].window_shifts() > 5, "the window shifts");
    let flat = &alone_extremes[0].wheels[0];
    assert!(
        flat.peak > 1.5 * flat.static_load,
        "the flat strikes: {} of {}",
        flat.peak,
        flat.static_load
    );
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (a, p) in alone_extremes.iter().zip(&paired_extremes) {
        for (wa, wp) in a.wheels.iter().zip(&p.wheels) {
            let fields = |w: &wildtwin::sim::truth::WheelExtremes| {
                [w.peak, w.peak_time, w.min, w.site_peak, w.site_peak_x]
            };
            assert_eq!(bits(&fields(wa)), bits(&fields(wp)));
        }
    }
    for (a, p) in alone.sims.iter().zip(&paired.sims) {
        let ((ua, va, aa), (up, vp, ap)) = (a.state(), p.state());
        assert_eq!((bits(ua), bits(va), bits(aa)), (bits(up), bits(vp), bits(ap)));
    }
}

#[test]
fn selected_inverse_influences_match_one_solve_per_wheel() {
    let (solves, worst) = selected_against_exact(&line("sites/cp-mountain-sub.toml"), 600);
    assert_eq!(solves, (1, 41), "u* and 20 wheels' forces and moments");
    // measured: 2.7e-10 of the static load (40 mN) over 0.74 m (600
    // steps): the contact Newton's 1e-10 tolerance, not the influences
    // neglected between wheels or the track clamped 30 decay lengths ahead
    assert!(worst < 1e-8, "worst difference {worst:e} of the static load");
}

/// Rigid approach ties (`track.approach_ties = "rigid"`) leave what happens
/// on the site as it was with the site's beam ties repeated. The default
/// car over the CP site: on the right rail (perfect wheels) the contact
/// forces while the wheels are on the site's ties agree within 2% of the
/// static load (measured 1.1%: the wheels feel the change of track
/// stiffness where the beam ties begin); on the left, whose flat and shell also strike on the
/// approach (and so excite their neighbours differently), each wheel's
/// largest force on the site agrees within 3%.
#[test]
fn rigid_approach_ties_leave_the_site_as_it_was() {
    use wildtwin::model::track::Approach;
    use wildtwin::sim::truth::Trace;
    let train = wildtwin::scenario::consist::load(Path::new("consists/cp-test-car-loaded.toml")).unwrap();
    let site = Site::load(Path::new("sites/cp-mountain-sub.toml")).unwrap();
    let (speed, dt, distance) = (88.5 / 3.6, 5e-5, 16.0);
    let forces = |approach: Approach| {
        let line = site.line().unwrap().with_approach(approach);
        let pass = Pass::over_site(&train, &line, None, Some(distance), None).unwrap();
        let mut rails = pass.build(&train, &line, &[], speed, dt).unwrap();
        let mut observers = vec![Trace::default(), Trace::default()];
        observe_rails(&rails, &mut observers);
        let steps = wildtwin::run::steps_for(distance, speed, dt);
        run_rails(&mut rails, &mut observers, steps, &AtomicUsize::new(0)).unwrap();
        (
            rails.sims[0].dof(),
            observers.into_iter().map(|mut o| o.take()).collect::<Vec<_>>(),
        )
    };
    let (beam_dof, beam) = forces(Approach::AsSite);
    let (rigid_dof, rigid) = forces(Approach::Rigid);
    // a reduced beam tie has 12 freedoms a rail (the seat, 10 modes, the
    // pitch), a rigid one 2
    assert!(
        rigid_dof + 10 * 25 < beam_dof,
        "{rigid_dof} vs {beam_dof} freedoms"
    );
    let site_x = 0.0..=site.track.support.ties().last().unwrap().x;
    let on_site = |t: &wildtwin::sim::truth::TraceBlock| {
        (0..t.contact.len())
            .filter(|&i| site_x.contains(&t.x[i]))
            .collect::<Vec<_>>()
    };
    // the right rail, value by value
    let (a, b) = (&beam[1], &rigid[1]);
    let indices = on_site(a);
    assert!(indices.len() > 10_000, "{} values on the site", indices.len());
    let worst = indices
        .iter()
        .map(|&i| (a.contact[i] - b.contact[i]).abs() / 146.8e3)
        .fold(0.0, f64::max);
    assert!(
        worst < 0.02,
        "right rail: largest difference {:.3}% of the static load",
        worst * 100.0
    );
    // the left rail, each wheel's largest force on the site
    let (a, b) = (&beam[0], &rigid[0]);
    let peak = |t: &wildtwin::sim::truth::TraceBlock, w: usize| {
        on_site(t)
            .into_iter()
            .filter(|i| i % t.wheels == w)
            .map(|i| t.contact[i])
            .fold(0.0, f64::max)
    };
    let mut worst_peak = 0.0_f64;
    for w in 0..a.wheels {
        let (pa, pb) = (peak(a, w), peak(b, w));
        if pa == 0.0 {
            continue; // not on the site yet
        }
        assert!(
            (pa - pb).abs() < 0.03 * pa,
            "left wheel {w}: peak on the site {pa:.0} N vs {pb:.0} N"
        );
        worst_peak = worst_peak.max((pa - pb).abs() / pa);
    }
    eprintln!(
        "rigid vs beam approach ties: right rail {:.3}% of static, left peaks {:.2}%",
        worst * 100.0,
        worst_peak * 100.0
    );
}

/// The contact forces of every step, per rail, of `train` running
/// `distance` on `line` from the start of its pass at 88.5 km/h.
fn contact_histories(
    train: &wildtwin::sim::train::Train,
    line: &Line,
    distance: f64,
    dt: f64,
) -> Vec<Vec<f64>> {
    use wildtwin::sim::truth::Trace;
    let pass = Pass::over_site(train, line, None, Some(distance), None).unwrap();
    let speed = 88.5 / 3.6;
    let mut rails = pass.build(train, line, &[], speed, dt).unwrap();
    let mut observers = vec![Trace::default(), Trace::default()];
    observe_rails(&rails, &mut observers);
    let steps = wildtwin::run::steps_for(distance, speed, dt);
    run_rails(&mut rails, &mut observers, steps, &AtomicUsize::new(0)).unwrap();
    observers.into_iter().map(|mut o| o.take().contact).collect()
}

/// `line` with its rails coupled through whole beam ties.
fn coupled(mut line: Line) -> Line {
    line.site.rails = wildtwin::model::track::Rails::Coupled;
    line
}

/// Largest difference of two histories, as a share of `scale`.
fn worst_difference(a: &[f64], b: &[f64], scale: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

/// Under a train symmetric side to side (no side imbalance, the left
/// rail's flats mirrored on the right) whole beam ties bend symmetrically,
/// their centres level and flat: the coupled track is the single-rail
/// model, step by step, and its two rails agree.
#[test]
fn coupled_rails_under_a_symmetric_train_are_the_single_rail_model() {
    let mut train =
        wildtwin::scenario::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).unwrap();
    for car in &mut train.cars {
        car.side_imbalance = 0.0;
    }
    let left: Vec<_> = train
        .treads
        .iter()
        .filter(|(id, _)| id.side == Side::Left)
        .map(|(id, t)| (*id, t.clone()))
        .collect();
    for (id, t) in left {
        train.treads.insert(
            wildtwin::sim::train::WheelId {
                side: Side::Right,
                ..id
            },
            t,
        );
    }
    let line = line("sites/cp-mountain-sub.toml");
    let (distance, dt) = (1.2, 5e-5);
    let independent = contact_histories(&train, &line, distance, dt);
    let both = contact_histories(&train, &coupled(line), distance, dt);
    let peak = independent[0].iter().fold(0.0, |m: f64, p| m.max(*p));
    assert!(peak > 1.5 * 146.8e3, "a flat strikes: {peak}");
    // measured: 2.0e-6 and 5.1e-11 of the static load: the coupled run
    // neglects the load one rail's wheels put on the other's within a step,
    // which the reduced whole tie's modes carry across (module doc of
    // `sim`); with full ties, 7.0e-11, the contact Newton's tolerance
    let to_single = worst_difference(&both[0], &independent[0], 146.8e3);
    let side_to_side = worst_difference(&both[0], &both[1], 146.8e3);
    assert!(
        to_single < 1e-5,
        "coupled against single rail: {to_single:e} of the static load"
    );
    assert!(
        side_to_side < 1e-8,
        "left against right: {side_to_side:e} of the static load"
    );
}

/// The most any wheel's contact force strays from its start (its static
/// load) in a history of `wheels` wheels, as a share of that load.
fn swing(history: &[f64], wheels: usize) -> f64 {
    (0..wheels)
        .map(|w| {
            let start = history[w];
            history
                .iter()
                .skip(w)
                .step_by(wheels)
                .map(|p| (p - start).abs() / start)
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// With the flats on the left rail only (the consist as filed), the ties
/// carry the impacts across: the right rail's perfect wheels, within 3% of
/// their static loads on independent rails (measured 2.6%), swing by more
/// than 10% on coupled rails (measured 22.0%, with the ties' torsion as
/// without it: the first flat's strike rings the tie under the wheelset at
/// about 400 Hz, and the right wheel of the same axle follows it; the two
/// wheels of an axle stand at the same x, so their pitches hardly twist
/// the tie). The struck wheel's own peak moves little (measured 0.45%).
#[test]
fn coupled_rails_carry_an_impact_across_the_ties() {
    let train = wildtwin::scenario::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).unwrap();
    let line = line("sites/cp-mountain-sub.toml");
    let (distance, dt) = (1.2, 5e-5);
    let independent = contact_histories(&train, &line, distance, dt);
    let both = contact_histories(&train, &coupled(line), distance, dt);
    let wheels = train.axles();
    let (alone, across) = (swing(&independent[1], wheels), swing(&both[1], wheels));
    eprintln!(
        "right rail's perfect wheels swing by {:.1}% of static (independent {:.1}%)",
        across * 100.0,
        alone * 100.0
    );
    assert!(alone < 0.03, "right rail on its own: {alone}");
    assert!(across > 0.10, "right rail coupled: {across}");
    let peak = |h: &[f64]| h.iter().fold(0.0, |m: f64, p| m.max(*p));
    let (p_both, p_alone) = (peak(&both[0]), peak(&independent[0]));
    eprintln!(
        "struck wheel's peak coupled / independent: {:.4}",
        p_both / p_alone
    );
    assert!((p_both / p_alone - 1.0).abs() < 0.05, "{p_both} vs {p_alone}");
}

/// On coupled rails too, the influences read from the selected inverse
/// (which neglect the load of one rail's wheels on the other's within a
/// step, through pads and a mass-dominated tie) give the contact forces of
/// one solve per wheel: 40 wheels in one simulation.
#[test]
fn coupled_rails_selected_inverse_influences_match_one_solve_per_wheel() {
    let (solves, worst) = selected_against_exact(&coupled(line("sites/cp-mountain-sub.toml")), 300);
    assert_eq!(solves, (1, 81), "u* and 40 wheels' forces and moments");
    // measured: 2.0e-6 of the static load over 300 steps (0.3 N): the
    // load one rail's wheels put on the other's within a step through the
    // reduced whole tie's modes, which the selected inverse neglects (module
    // doc of `sim`); with full ties, 2.7e-10
    assert!(worst < 1e-5, "worst difference {worst:e} of the static load");
}
