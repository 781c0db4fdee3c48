//! Convergence of a pass's results in the time step and the rail's mesh, on
//! the default job (the CP test car, a 63.5 mm flat and a shelled tread on
//! its left wheels, over the 12-crib CP site): the default step 2e-5 s
//! against its double and its half, the default 4 rail elements a span
//! against 8 and 2, the window's margin, the reduced ties' cut-off. What
//! moves is each wheel's contact extremes (peak, minimum,
//! peak on the site) and the detector's readings (maximum and average over
//! the cribs), as shares of the static wheel load.

use wildtwin::record::memory::DaqMemory;
use wildtwin::run::{self, RunControl};
use wildtwin::scenario::{RunLength, Scenario, Source, TieModel, defaults, presets};
use wildtwin::sim::train::Side;

/// Each wheel's contact extremes, and the detector's maximum and average
/// readings, at step `dt`.
struct Results {
    contact: Vec<[f64; 3]>,
    maxima: Vec<f64>,
    averages: Vec<f64>,
    static_load: f64,
}

fn default_job(dt: f64) -> Results {
    run_job(&Scenario::default().with_dt_s(dt))
}

fn run_job(scenario: &Scenario) -> Results {
    let mut pass = run::prepare(scenario).unwrap();
    let mut memory = DaqMemory::default();
    let (outcome, _) = pass.record(None, &mut memory, &RunControl::default()).unwrap();
    let report = detector::detect(&pass.detector_input(&memory), &pass.parsed.detector).unwrap();
    let wheels = pass.wheel_results(&outcome);
    assert_eq!(
        report.wheels.len(),
        wheels.len(),
        "the detector finds every wheel"
    );
    Results {
        contact: wheels
            .iter()
            .map(|w| [w.extremes.peak, w.extremes.min, w.extremes.site_peak])
            .collect(),
        maxima: report.wheels.iter().map(|w| w.maximum_n).collect(),
        averages: report.wheels.iter().map(|w| w.average_n).collect(),
        static_load: wheels[0].extremes.static_load,
    }
}

/// The largest change from `a` to `b` of the contact extremes, the maxima
/// and the averages, as shares of the static load.
fn change(a: &Results, b: &Results) -> [f64; 3] {
    let worst = |x: &mut dyn Iterator<Item = (f64, f64)>| {
        x.map(|(p, q)| (p - q).abs() / a.static_load).fold(0.0, f64::max)
    };
    [
        worst(
            &mut a
                .contact
                .iter()
                .flatten()
                .copied()
                .zip(b.contact.iter().flatten().copied()),
        ),
        worst(&mut a.maxima.iter().copied().zip(b.maxima.iter().copied())),
        worst(&mut a.averages.iter().copied().zip(b.averages.iter().copied())),
    ]
}

/// Doubling the default step moves the contact extremes and the maxima by
/// less than the bounds the coarse-step warning quotes
/// ([`defaults::DT_DOUBLED_CONTACT_CHANGE`], 4%; measured 3.8% and 3.9%)
/// but by more than 1%, so the warning is due; halving it moves them by
/// less (measured 0.90% and 0.70%), under 1.5%. The impact peaks are not
/// converged to 0.5% of the static load at the default (the maxima sample a
/// 1 ms impact at 10 kHz, and the contact's springs resolve a shell's pits
/// at their spacing), while the average readings are: 0.13% (under 0.5%).
#[test]
fn the_default_time_step_against_its_double_and_its_half() {
    let dt = defaults::DT_S;
    let (coarse, default, fine) = (default_job(2.0 * dt), default_job(dt), default_job(dt / 2.0));
    let doubled = change(&coarse, &default);
    let halved = change(&default, &fine);
    eprintln!(
        "dt {dt:e} s: doubled, contact {:.2}% maxima {:.2}% averages {:.2}%; halved, {:.2}% {:.2}% {:.2}% \
         of static",
        doubled[0] * 100.0,
        doubled[1] * 100.0,
        doubled[2] * 100.0,
        halved[0] * 100.0,
        halved[1] * 100.0,
        halved[2] * 100.0
    );
    assert!(
        (0.01..defaults::DT_DOUBLED_CONTACT_CHANGE).contains(&doubled[0]),
        "{doubled:?}"
    );
    assert!(
        (0.01..defaults::DT_DOUBLED_READING_CHANGE).contains(&doubled[1]),
        "{doubled:?}"
    );
    assert!(
        halved[0] < doubled[0] && halved[1] < doubled[1],
        "{halved:?} after {doubled:?}"
    );
    assert!(halved[0] < 0.015 && halved[1] < 0.015, "{halved:?}");
    assert!(halved[2] < 0.005, "average readings: {halved:?}");
}

/// The rail's mesh outside the instrumented cribs (which have 32 elements a
/// span of their own): the default 4 elements a span against 8 and against
/// 2. Refined, the detector's readings, taken in the cribs, move by under
/// 0.5% of the static load (measured 0.33%); the contact extremes, the
/// flat's impact peak on the approach among them, by under 3% (measured
/// 2.65%; 6 elements a span: 1.40%), so they are no more converged in the
/// mesh than in the time step. Halved, they move by more than 1% and by
/// less than the bounds the coarse-mesh warning quotes
/// ([`defaults::MESH_HALVED_CONTACT_CHANGE`], measured 4.4%, and
/// [`defaults::MESH_HALVED_READING_CHANGE`], measured 1.0%).
#[test]
fn the_default_rail_mesh_against_a_mesh_twice_as_fine_and_half_as_fine() {
    let default = run_job(&Scenario::default());
    let fine = run_job(&Scenario::default().with_elements_per_span(8));
    let coarse = run_job(&Scenario::default().with_elements_per_span(2));
    let [contact, maxima, averages] = change(&default, &fine);
    let [halved_contact, halved_maxima, _] = change(&default, &coarse);
    eprintln!(
        "4 -> 8 elements a span: contact {:.2}% maxima {:.2}% averages {:.2}% of static; 4 -> 2: contact {:.2}% \
         maxima {:.2}%",
        contact * 100.0,
        maxima * 100.0,
        averages * 100.0,
        halved_contact * 100.0,
        halved_maxima * 100.0
    );
    assert!(
        maxima < 0.005 && averages < 0.005,
        "readings: {maxima} {averages}"
    );
    assert!(contact < 0.03, "contact extremes: {contact}");
    assert!(
        (0.01..defaults::MESH_HALVED_CONTACT_CHANGE).contains(&halved_contact),
        "{halved_contact}"
    );
    assert!(
        halved_maxima < defaults::MESH_HALVED_READING_CHANGE,
        "{halved_maxima}"
    );
}

/// The default job on the CP site with its site file's text `from`
/// replaced by `to`.
fn with_site_edit(from: &str, to: &str) -> Scenario {
    let text = presets::builtin_site_text(presets::DEFAULT_SITE).unwrap();
    assert!(text.contains(from), "the site has {from:?}");
    let text = text.replacen(from, to, 1);
    let site = Source::text("cp-mountain-sub.toml", &text, std::path::Path::new("sites"));
    Scenario::new(site, Source::default_consist())
}

/// The default job with `per_span` rail elements in each instrumented
/// crib (the site file's `instrumentation.elements_per_span`).
fn with_instrumented_mesh(per_span: usize) -> Scenario {
    let key = "[instrumentation]\nelements_per_span =";
    let default = wildtwin::scenario::site::INSTRUMENTED_ELEMENTS_PER_SPAN;
    with_site_edit(&format!("{key} {default}"), &format!("{key} {per_span}"))
}

/// The instrumented cribs' own mesh (the circuits' shear gauges read the
/// field between its nodes): the default 32 elements a span against 64,
/// and 16 against 64. The detector's average readings move by under 0.5%
/// of the static load from 32 to 64 (measured 0.26%) and by more from 16
/// (0.78%; 16 to 32, 0.52%), so 32 is the coarsest of the three that is
/// converged: 16 would save 22% of the default job's freedoms on the site
/// (1826 against 2338 a rail) and 18% of its time. A mesh graded about the
/// gauges (the fine elements within 2-4 of them of each gauge, coarser
/// ones between) was tried by hand: 23 elements a crib moved the averages
/// by 0.43% with 12% fewer freedoms (2050), 17 by 0.46% (1922), 12 by 1.0%
/// (1698); within the bound with little margin, not kept. The crib maxima
/// are not converged in this mesh, on perfect wheels either: they sit
/// 2-5% above the averages where the anti-alias filter rings on the shear
/// step at a window's edge, and move by up to 4% between 32 and 64.
#[test]
fn the_default_crib_mesh_against_a_finer_and_a_coarser_one() {
    let default = run_job(&Scenario::default());
    let finer = run_job(&with_instrumented_mesh(64));
    let coarser = run_job(&with_instrumented_mesh(16));
    let [_, refined_maxima, refined] = change(&default, &finer);
    let [_, _, coarse] = change(&coarser, &finer);
    eprintln!(
        "crib mesh 32 -> 64 elements a span: averages {:.2}% (maxima {:.2}%); 16 -> 64: averages {:.2}% of static",
        refined * 100.0,
        refined_maxima * 100.0,
        coarse * 100.0
    );
    assert!(refined < 0.005, "32 -> 64: {refined}");
    assert!(coarse > 0.005, "16 -> 64: {coarse}");
}

/// The window's margin (track beyond the outermost wheels): the default
/// of at least 8 m ([`wildtwin::sim::train::WINDOW_MARGIN`]; 51 ties and
/// 8.2 m for the CP test car) against 11.3 m (61 ties) and 7.0 m (47 ties). Lengthened, the
/// right rail's (perfect) wheels' contact extremes and every detector
/// average reading move by under 0.5% of the static load (measured 0.02%
/// and 0.16%; the impact maxima of the shelled tread move by 1.7%, as they
/// do when the step is refined). Shortened by 1.2 m a side, the perfect
/// wheels move by more than 1% and less than the bound the short-window
/// warning quotes ([`defaults::SHORT_WINDOW_CHANGE`], measured 1.7%; 8.3%
/// before the window's end zones were stiffness-damped). In
/// decay lengths of the rail (0.88 m) the margins are 9.3 and 8.0: the
/// Table 6.1 track draws the line there too (`tests/interaction.rs`).
#[test]
fn the_default_window_against_a_longer_and_a_shorter_one() {
    let right_wheels =
        |r: &Results| -> Vec<[f64; 3]> { r.contact.iter().skip(1).step_by(2).copied().collect() };
    let worst = |a: &Results, b: &Results| {
        right_wheels(a)
            .iter()
            .flatten()
            .zip(right_wheels(b).iter().flatten())
            .map(|(p, q)| (p - q).abs() / a.static_load)
            .fold(0.0, f64::max)
    };
    let in_decay_lengths = |s: Scenario| {
        let p = run::prepare(&s).unwrap();
        p.pass.window_margin(&p.parsed.train, &p.parsed.line) / p.parsed.line.decay_length()
    };
    let margins = [
        in_decay_lengths(Scenario::default()),
        in_decay_lengths(Scenario::default().with_window_ties(47)),
    ];
    assert!(
        (9.2..9.4).contains(&margins[0]) && (7.9..8.1).contains(&margins[1]),
        "margins in decay lengths: {margins:?}"
    );
    let default = run_job(&Scenario::default());
    assert_eq!(
        default.contact.len(),
        8,
        "the CP test car's wheels, left and right by axle"
    );
    let longer = run_job(&Scenario::default().with_window_ties(61));
    let shorter = run_job(&Scenario::default().with_window_ties(47));
    let (lengthened, shortened) = (worst(&default, &longer), worst(&default, &shorter));
    let averages = change(&default, &longer)[2];
    eprintln!(
        "window 51 -> 61 ties: perfect wheels {:.2}%, averages {:.2}% of static; 51 -> 47: {:.2}%",
        lengthened * 100.0,
        averages * 100.0,
        shortened * 100.0
    );
    assert!(lengthened < 0.005 && averages < 0.005, "{lengthened} {averages}");
    assert!(
        (0.01..defaults::SHORT_WINDOW_CHANGE).contains(&shortened),
        "{shortened}"
    );
}

/// The default job on the CP site with its beam ties reduced at a cut-off
/// of `hz` (the site file's `tie.modes_below_hz`).
fn with_tie_cut_off(hz: f64) -> Scenario {
    with_site_edit("[tie]\n", &format!("[tie]\nmodes_below_hz = {hz}\n"))
}

/// The reduced ties' cut-off at the pass level: the default 6 kHz against
/// 12 kHz and against the full beam ties move every wheel's contact
/// extremes and every detector reading by under 0.5% of the static load
/// (measured 0.075% and 0.019% against 12 kHz, 0.077% and 0.019% against
/// the full ties). A cut-off of 3 kHz
/// would still pass (0.42% and 0.45%) and save 12% of the freedoms, but
/// the tie's own modes are within 0.5% only below half the cut-off, and
/// the receptance and `modes` of a site use the same reduction up to a
/// hammer test's 3 kHz: the default keeps 6 kHz.
#[test]
fn the_default_tie_cut_off_against_a_finer_one_and_the_full_ties() {
    let default = run_job(&Scenario::default());
    let finer = run_job(&with_tie_cut_off(12000.0));
    let full = run_job(&Scenario::default().with_tie_model(TieModel::Full));
    let (to_finer, to_full) = (change(&default, &finer), change(&default, &full));
    eprintln!(
        "tie cut-off 6 -> 12 kHz: contact {:.3}% maxima {:.3}% averages {:.3}%; to full ties {:.3}% {:.3}% {:.3}%",
        to_finer[0] * 100.0,
        to_finer[1] * 100.0,
        to_finer[2] * 100.0,
        to_full[0] * 100.0,
        to_full[1] * 100.0,
        to_full[2] * 100.0
    );
    assert!(
        to_finer.iter().chain(&to_full).all(|c| *c < 0.005),
        "{to_finer:?} {to_full:?}"
    );
}

/// Every setting coarser than its default is warned, and the defaults are
/// not.
#[test]
fn each_coarse_setting_is_warned_and_the_defaults_are_not() {
    let warnings = |s: Scenario| run::prepare(&s).unwrap().coarse_settings();
    assert_eq!(warnings(Scenario::default()), Vec::<String>::new());
    let window = Scenario::default().with_window_ties(61);
    assert_eq!(
        warnings(window),
        Vec::<String>::new(),
        "a longer window is no coarser"
    );
    for (scenario, says) in [
        (Scenario::default().with_dt_s(4e-5), "time step"),
        (Scenario::default().with_window_ties(47), "7.0 m of track beyond"),
        (
            Scenario::default().with_elements_per_span(2),
            "2 rail elements a span",
        ),
        (
            Scenario::default().with_approach_ties(wildtwin::scenario::Approach::Rigid),
            "rigid approach ties",
        ),
        (Scenario::default().with_speed_km_h(1000.0), "critical speed"),
    ] {
        let w = warnings(scenario);
        assert!(w.len() == 1 && w[0].contains(says), "{says}: {w:?}");
    }
}

/// A window shift that merges a span ahead of a span meshed otherwise (the
/// last instrumented crib has 32 elements; 6 a span do not fall on its
/// nodes) starts the new span from the old rail's field a spacing behind.
/// It used to start the freedoms it found no node for at zero, a step in
/// the rail that shook every wheel on it: 4 ms after the shift at 0.149 s
/// the default car's leading right wheel carried 164.6 kN (12% over its
/// static load), and the right wheels' extremes differed from those with 4
/// elements a span by 14.7% of it.
/// Over the first 4.5 m (that shift and five more), the extremes of the
/// right rail's (perfect) wheels with 6 elements a span stay within 0.5% of
/// the static load of those with 4 (measured 0.28%).
#[test]
fn a_window_shift_past_a_finer_span_carries_the_rail_behind_it() {
    let short = |elements| {
        let scenario = Scenario::default()
            .with_elements_per_span(elements)
            .with_length(RunLength::Distance(4.5));
        let mut pass = run::prepare(&scenario).unwrap();
        let mut memory = DaqMemory::default();
        let (outcome, _) = pass.record(None, &mut memory, &RunControl::default()).unwrap();
        pass.wheel_results(&outcome)
    };
    let (aligned, finer) = (short(4), short(6));
    let perfect: Vec<_> = aligned
        .iter()
        .zip(&finer)
        .filter(|(a, _)| a.id.side == Side::Right)
        .collect();
    assert!(
        perfect.len() == 4 && perfect.iter().all(|(a, _)| a.tread == "perfect"),
        "the default car's right wheels are perfect"
    );
    let worst = perfect
        .iter()
        .flat_map(|(a, b)| {
            let s = a.extremes.static_load;
            [
                (a.extremes.peak - b.extremes.peak).abs() / s,
                (a.extremes.min - b.extremes.min).abs() / s,
            ]
        })
        .fold(0.0, f64::max);
    eprintln!(
        "right wheels, 6 against 4 elements a span: {:.3}% of static",
        worst * 100.0
    );
    assert!(worst < 0.005, "{worst}");
}
