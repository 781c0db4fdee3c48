//! Convergence of a pass's results in the time step, on the default job
//! (the CP test car, a 63.5 mm flat and a shelled tread on its left wheels,
//! over the 12-crib CP site): the default step 2e-5 s against its double
//! and its half. What moves is each wheel's contact extremes (peak,
//! minimum, peak on the site) and the detector's readings (maximum and
//! average over the cribs), as shares of the static wheel load.

use wildtwin::record::memory::DaqMemory;
use wildtwin::run::{self, RunControl};
use wildtwin::scenario::{Scenario, defaults};

/// Each wheel's contact extremes, and the detector's maximum and average
/// readings, at step `dt`.
struct Results {
    contact: Vec<[f64; 3]>,
    maxima: Vec<f64>,
    averages: Vec<f64>,
    static_load: f64,
}

fn default_job(dt: f64) -> Results {
    let mut pass = run::prepare(&Scenario::default().with_dt_s(dt)).unwrap();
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
