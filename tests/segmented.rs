//! Segmented passes against the whole train's window (`run::segmented`):
//! the 5-car CP test consist with perfect wheels, the 5-car CP test
//! consists as shipped (loaded and empty, a defect on every left wheel) and
//! a 20-car coal train over the default site, each run whole and cut into
//! groups of cars.
//!
//! What is compared, and why the 5-car consists' struck wheels do not
//! agree to 0.5% where the perfect wheels and the 20-car train's do:
//! - every wheel's peak and minimum contact force on the site's ties, as a
//!   share of its static load;
//! - every load circuit's reading at every DAQ sample while a wheel is
//!   within [`NEAR_M`] of the circuit (what the detector reads), as a share
//!   of the circuit's full scale. Farther from the wheels the whole
//!   window's own ends move the readings: a window's end zone absorbs the
//!   rail's waves where it lies, so that the loaded consist in a window 20
//!   ties longer reads up to 7.2% of full scale otherwise where an impact's
//!   ringing meets the shorter window's end, and no cut of the train could
//!   agree with the whole window there better than the whole window agrees
//!   with itself (the numerical burst an end once set off on leaving a
//!   crib is gone: [`a_window_end_leaving_a_crib_leaves_its_circuits_quiet`]);
//! - the detector's wheels, in order, with their alarms, and its readings.
//!
//! A struck wheel also feels the rail ringing from the impacts of wheels
//! farther away than the guards (each empty CP wheel with a defect flies
//! and lands at every revolution): in groups of one car, most of the
//! train has to ride along as guards before its extremes come within
//! 0.6% ([`the_cp_consists_cut_into_cars_detect_as_the_whole_train`]),
//! where the 20-car train's, a tenth of its wheels flat, come within 0.5%
//! with the default two guard trucks a side.
//!
//! The runs use rigid approach ties and a step of 5e-5 s to keep the test
//! short; the cut (guards, run-in) does not depend on them.

use std::path::Path;
use wildtwin::instrument::{DaqSamples, SensorKind};
use wildtwin::record::memory::DaqMemory;
use wildtwin::record::{RecordError, Sink};
use wildtwin::run::{self, RunControl};
use wildtwin::scenario::{Approach, Scenario, Source};
use wildtwin::sim::train::{Cut, Segments};
use wildtwin::sim::truth::TraceBlock;

/// A circuit's reading is compared while a wheel is this near its centre (m).
const NEAR_M: f64 = 3.0;

/// A circuit is quiet while every wheel is farther than this from its
/// centre (m): 6.5 decay lengths on the default site.
const FAR_M: f64 = 5.0;

/// What a pass's truth gives the comparison, per rail: each wheel's
/// extremes of contact force while on the site's ties, and per step
/// the distance from each circuit to its nearest wheel.
#[derive(Default)]
struct Watch {
    ties: [f64; 2],
    /// Per rail, the circuits' centres.
    circuits: Vec<Vec<f64>>,
    /// Per rail, per wheel: (max, min).
    extremes: Vec<Vec<(f64, f64)>>,
    /// Per rail, per step, per circuit (m).
    nearest: Vec<Vec<Vec<f64>>>,
}

impl Sink for Watch {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], _rate: f64) -> Result<(), RecordError> {
        self.extremes.resize(rails.len(), Vec::new());
        self.nearest.resize(rails.len(), Vec::new());
        for (r, (_, block)) in rails.iter().enumerate() {
            let n = block.wheels;
            self.extremes[r].resize(n, (f64::NEG_INFINITY, f64::INFINITY));
            for k in 0..block.times.len() {
                let xs = &block.x[k * n..(k + 1) * n];
                for (w, e) in self.extremes[r].iter_mut().enumerate() {
                    let p = block.contact[k * n + w];
                    if (self.ties[0]..=self.ties[1]).contains(&xs[w]) && !p.is_nan() {
                        *e = (e.0.max(p), e.1.min(p));
                    }
                }
                let nearest = self.circuits[r]
                    .iter()
                    .map(|c| xs.iter().map(|x| (x - c).abs()).fold(f64::INFINITY, f64::min))
                    .collect();
                self.nearest[r].push(nearest);
            }
        }
        Ok(())
    }
}

/// What a pass gives the comparison.
struct Outcome {
    statics: Vec<Vec<f64>>,
    watch: Watch,
    memory: DaqMemory,
    report: detector::Report,
    /// Per rail, the circuit channels and their full scale (output units).
    circuits: Vec<Vec<(usize, f64)>>,
    /// DAQ samples per simulation step.
    samples_per_step: f64,
    groups: usize,
}

impl Outcome {
    /// The simulation step of DAQ sample `k`.
    fn step_of(&self, k: u64) -> usize {
        let steps = self.watch.nearest[0].len();
        ((k as f64 / self.samples_per_step).round() as usize).min(steps - 1)
    }

    /// Per rail, each circuit's largest departure from its median while
    /// every wheel is farther than [`FAR_M`], as a share of full scale.
    fn quiet_departures(&self) -> Vec<Vec<f64>> {
        (0..self.circuits.len())
            .map(|r| {
                self.circuits[r]
                    .iter()
                    .enumerate()
                    .map(|(i, &(j, full_scale))| {
                        let mut quiet: Vec<f64> = self.memory.rails[r]
                            .iter()
                            .flat_map(|s| (0..s.len()).map(move |k| (s.first + k as u64, s.row(k)[j])))
                            .filter(|&(k, _)| self.watch.nearest[r][self.step_of(k)][i] > FAR_M)
                            .map(|(_, v)| v)
                            .collect();
                        assert!(quiet.len() > 1000, "the circuit is quiet for a while");
                        quiet.sort_by(f64::total_cmp);
                        let median = quiet[quiet.len() / 2];
                        quiet.iter().map(|v| (v - median).abs()).fold(0.0, f64::max) / full_scale
                    })
                    .collect()
            })
            .collect()
    }
}

fn scenario(consist: Source) -> Scenario {
    let mut s = Scenario::new(Source::default_site(), consist);
    s.approach_ties = Some(Approach::Rigid);
    s.dt_s = 5e-5;
    s
}

fn pass(scenario: &Scenario) -> Outcome {
    let mut prepared = run::prepare(scenario).unwrap();
    let ties = prepared.setup.ties.clone();
    let chain = prepared.setup.chain.clone();
    let circuit = |s: &wildtwin::instrument::Sensor| s.kind() == SensorKind::Circuit;
    let rails = &prepared.setup.rails;
    let mut watch = Watch {
        ties: [ties[0], ties[ties.len() - 1]],
        circuits: rails
            .iter()
            .map(|r| {
                r.sensors
                    .iter()
                    .filter(|s| circuit(s))
                    .map(|s| s.positions().iter().sum::<f64>() / 2.0)
                    .collect()
            })
            .collect(),
        ..Watch::default()
    };
    let circuits = rails
        .iter()
        .map(|r| {
            r.sensors
                .iter()
                .enumerate()
                .filter(|(_, s)| circuit(s))
                .map(|(j, s)| {
                    (
                        j,
                        chain
                            .stages(s.kind())
                            .adc
                            .expect("the site's circuits have an ADC")
                            .range,
                    )
                })
                .collect()
        })
        .collect();
    let mut memory = DaqMemory::default();
    let outcome = prepared
        .run(&mut (&mut memory, &mut watch), &RunControl::default())
        .unwrap();
    assert!(!outcome.interrupted);
    let input = prepared.detector_input(&memory);
    let report = detector::detect(&input, &prepared.parsed.detector).unwrap();
    Outcome {
        statics: outcome
            .extremes
            .iter()
            .map(|r| r.iter().map(|e| e.static_load).collect())
            .collect(),
        watch,
        memory,
        report,
        circuits,
        samples_per_step: chain.sample_rate * scenario.dt_s,
        groups: prepared.groups(),
    }
}

/// The worst differences of `cut` against `whole`.
struct Differences {
    /// Contact extremes on the site, share of static load.
    contact: f64,
    /// Circuit readings near a wheel, share of full scale.
    reading: f64,
    /// Detector maxima and averages, share of the wheel's average.
    detected: f64,
    /// Whether the detector found the same wheels with the same alarms.
    same_wheels: bool,
}

fn compare(whole: &Outcome, cut: &Outcome) -> Differences {
    let mut contact: f64 = 0.0;
    let pairs = whole
        .watch
        .extremes
        .iter()
        .zip(&cut.watch.extremes)
        .zip(&whole.statics);
    for ((w, c), statics) in pairs {
        for ((a, b), s) in w.iter().zip(c).zip(statics) {
            assert!(
                a.0.is_finite() && b.0.is_finite(),
                "every wheel is seen on the site"
            );
            contact = contact.max((a.0 - b.0).abs() / s).max((a.1 - b.1).abs() / s);
        }
    }
    let mut reading: f64 = 0.0;
    for (r, circuits) in whole.circuits.iter().enumerate() {
        let rows = |m: &Vec<DaqSamples>| {
            m.iter()
                .flat_map(|s| (0..s.len()).map(move |k| (s.first + k as u64, s.row(k).to_vec())))
                .collect::<Vec<_>>()
        };
        let (w, c) = (rows(&whole.memory.rails[r]), rows(&cut.memory.rails[r]));
        assert_eq!(w.len(), c.len(), "as many DAQ samples");
        let nearest = &whole.watch.nearest[r];
        for ((kw, rw), (kc, rc)) in w.iter().zip(&c) {
            assert_eq!(kw, kc);
            let step = whole.step_of(*kw);
            for (i, &(j, full_scale)) in circuits.iter().enumerate() {
                if nearest[step][i] < NEAR_M {
                    reading = reading.max((rw[j] - rc[j]).abs() / full_scale);
                }
            }
        }
    }
    let ids = |o: &Outcome| {
        o.report
            .wheels
            .iter()
            .map(|w| (w.car, w.truck, w.axle, w.side, w.alarms.clone()))
            .collect::<Vec<_>>()
    };
    let mut detected: f64 = 0.0;
    for (a, b) in whole.report.wheels.iter().zip(&cut.report.wheels) {
        let d = (a.maximum_n - b.maximum_n)
            .abs()
            .max((a.average_n - b.average_n).abs());
        detected = detected.max(d / a.average_n);
    }
    Differences {
        contact,
        reading,
        detected,
        same_wheels: ids(whole) == ids(cut),
    }
}

/// `consist` whole and in `groups` groups cut by each of `cuts`: the
/// differences of each.
fn cuts_against_whole(consist: Source, groups: usize, cuts: &[Cut]) -> Vec<Differences> {
    let whole = pass(&Scenario {
        segments: Segments::Whole,
        ..scenario(consist.clone())
    });
    cuts.iter()
        .map(|&cut| {
            let segmented = pass(&Scenario {
                segments: Segments::Groups(groups),
                cut,
                ..scenario(consist.clone())
            });
            assert_eq!((whole.groups, segmented.groups), (1, groups));
            assert_eq!(segmented.report.train.axles, whole.report.train.axles);
            let d = compare(&whole, &segmented);
            println!(
                "{groups} groups, {cut:?}: contact extremes on the site {:.3}% of static, circuits near wheels \
                 {:.3}% of full scale, detector readings {:.3}%, same wheels and alarms: {}",
                d.contact * 100.0,
                d.reading * 100.0,
                d.detected * 100.0,
                d.same_wheels
            );
            d
        })
        .collect()
}

/// Assert `d` within `contact` (share of static load), `reading` (share
/// of full scale) and `detected` (share of the wheel's average), with the
/// detector's wheels and alarms the same.
fn assert_within(d: &Differences, contact: f64, reading: f64, detected: f64) {
    assert!(
        d.contact < contact,
        "contact extremes moved by {:.3}% of static",
        d.contact * 100.0
    );
    assert!(
        d.reading < reading,
        "circuit readings moved by {:.3}% of full scale",
        d.reading * 100.0
    );
    assert!(d.same_wheels, "the detector's wheels and alarms differ");
    assert!(
        d.detected < detected,
        "detector readings moved by {:.3}%",
        d.detected * 100.0
    );
}

fn consist(file: &str) -> Source {
    Source::read(Path::new(file)).unwrap()
}

/// The CP test consist, loaded, with perfect wheels.
const SMOOTH_FIVE: &str = r#"
[consist]
name = "CP test cars, loaded, perfect wheels"
contact = "adaptive"
hertz_constant_n_per_m1_5 = 1.15e11

[[car]]
type = "cp-1988-test-car"
load = "loaded"
count = 5
"#;

/// Perfect wheels: the cut reproduces the whole window within 0.5%
/// (measured with two guard trucks a side, the default: contact 0.145% of
/// static, circuits 0.36% of full scale, detector 0.047%; with one 0.056%,
/// 0.37%, 0.038%). Without guards the contact extremes move more (0.160%,
/// detector 0.23%) than with one; a run-in of 3 m is as good as 10 m for
/// these wheels (two guards: 0.113%, 0.30%, 0.028%).
#[test]
fn perfect_wheels_cut_into_cars_run_as_the_whole_train() {
    let smooth = Source::text("consists/smooth.toml", SMOOTH_FIVE, Path::new("consists"));
    let guards = |guard_trucks| Cut {
        guard_trucks,
        ..Cut::default()
    };
    let short_run_in = Cut {
        run_in_m: 3.0,
        ..Cut::default()
    };
    let d = cuts_against_whole(smooth, 5, &[Cut::default(), guards(1), guards(0), short_run_in]);
    assert_within(&d[0], 0.005, 0.005, 0.005);
    assert_within(&d[1], 0.005, 0.005, 0.005);
    assert!(d[2].contact > 1.5 * d[1].contact, "the guards do not matter");
    assert_within(&d[3], 0.005, 0.005, 0.005);
}

/// A window's end leaving an instrumented crib leaves its circuits quiet:
/// two cars of perfect wheels in one window over the default site, at
/// 5e-5 s (where the trapezoidal rule maps the fine mesh's shear modes
/// near 8 kHz, inside the anti-alias filter's skirt). While every wheel is
/// farther than [`FAR_M`], no circuit departs from its quiet level by more
/// than 0.5% of full scale (measured: 0.28%, the noise and the far field;
/// without the end zones' stiffness damping,
/// `model::track::WINDOW_END_STIFFNESS_DAMPING`, 4.2% as the rear end
/// left crib A1, and then the end pads chattered for 3 ms).
#[test]
fn a_window_end_leaving_a_crib_leaves_its_circuits_quiet() {
    let two = SMOOTH_FIVE.replace("count = 5", "count = 2");
    let smooth = Source::text("consists/smooth-two.toml", &two, Path::new("consists"));
    let whole = pass(&Scenario {
        segments: Segments::Whole,
        ..scenario(smooth)
    });
    let departures = whole.quiet_departures();
    let worst = departures.iter().flatten().fold(0.0, |a: f64, &b| a.max(b));
    println!(
        "quiet circuits depart by up to {:.3}% of full scale",
        worst * 100.0
    );
    assert_eq!(
        departures.iter().map(Vec::len).sum::<usize>(),
        16,
        "8 circuits a rail"
    );
    assert!(
        worst < 0.005,
        "a quiet circuit departed by {:.3}% of full scale",
        worst * 100.0
    );
}

/// Twenty loaded coal gondolas, a tenth of their wheels flat.
const TWENTY_CARS: &str = r#"
[consist]
name = "20-car coal train, loaded"
seed = 20
contact = "hertz"
hertz_constant_n_per_m1_5 = 1.15e11

[[car]]
type = "coal-gondola-286k"
load = "loaded"
count = 20

[[random_defect]]
tread = "haversine-flat"
share = 0.1
length_mm = [40.0, 90.0]
"#;

fn twenty_cars() -> Source {
    Source::text("consists/twenty.toml", TWENTY_CARS, Path::new("consists"))
}

#[test]
fn the_cut_is_refused_with_a_window_and_auto_cuts_long_trains_only() {
    let mut s = scenario(twenty_cars());
    s.window_ties = Some(700);
    let e = run::prepare(&s).err().unwrap().to_string();
    assert!(
        e.contains("window_ties") && e.contains("segments = \"whole\""),
        "{e}"
    );
    s.window_ties = None;
    assert_eq!(run::prepare(&s).unwrap().groups(), 10);
    let five = scenario(consist("consists/cp-1988-test-loaded.toml"));
    assert_eq!(run::prepare(&five).unwrap().groups(), 1);
}

/// The shipped CP consists, a defect on every left wheel: the detector
/// finds the same wheels with the same alarms, and its readings and the
/// truth stay near the whole window's (measured with two guard trucks a
/// side, the default: loaded, contact 0.78% of static, circuits 1.3% of
/// full scale, detector 0.17%; empty 2.1%, 0.81%, 2.7%; with one guard,
/// loaded 0.88%, 5.7%, 0.92%, empty 2.6%, 2.1%, 2.6%).
///
/// What the struck wheels miss is the rail's ringing from the impacts of
/// the wheels beyond the guards: every left wheel of the empty cars leaves
/// the rail and lands on it at each revolution, and the landing's peak
/// follows the rail's motion there. With four guard trucks a side (the
/// neighbouring cars and theirs: in five groups of one car, most of the
/// train) the contact extremes come to 0.56% (loaded) and 0.55% (empty) of
/// static, the detector's readings to 0.21% and 0.22%. It is not the
/// window's ends: a group window with 16 m beyond its outermost wheels
/// instead of 8 m moved the empty consist's cut (one guard) by 0.01%, and
/// the whole window 20 ties longer moves its own extremes by 0.34%. Nor
/// the run-in (one guard): 40 m instead of 10 m moved the empty groups by
/// under 0.001%, the loaded by 0.34% (25 m: 0.18%).
#[test]
fn the_cp_consists_cut_into_cars_detect_as_the_whole_train() {
    let four = Cut {
        guard_trucks: 4,
        ..Cut::default()
    };
    for (file, default_cut) in [
        ("consists/cp-1988-test-loaded.toml", [0.0095, 0.02, 0.004]),
        ("consists/cp-1988-test-empty.toml", [0.025, 0.012, 0.032]),
    ] {
        let d = cuts_against_whole(consist(file), 5, &[Cut::default(), four]);
        assert_within(&d[0], default_cut[0], default_cut[1], default_cut[2]);
        assert_within(&d[1], 0.0065, 0.045, 0.003);
        assert!(
            d[1].contact < 0.8 * d[0].contact,
            "{file}: four guard trucks a side left the struck wheels {:.3}% of static from the whole window, two \
             {:.3}%",
            d[1].contact * 100.0,
            d[0].contact * 100.0
        );
    }
}

/// Twenty cars in ten groups of two, two guard trucks a side (the
/// default): the same wheels with the same alarms, every struck wheel's
/// contact extremes within 0.5% of static of the whole window's (measured:
/// contact 0.479%, circuits 1.10%, detector 0.130%; with one guard truck
/// 0.55%, 0.98%, 0.61%, with three 0.478%, 1.08%, 0.130%; before the
/// window's end zones were stiffness-damped, one guard: 2.3%, 3.9%, 5.5%).
#[test]
fn twenty_cars_cut_into_pairs_detect_as_the_whole_train() {
    let d = cuts_against_whole(twenty_cars(), 10, &[Cut::default()]);
    assert_within(&d[0], 0.005, 0.013, 0.002);
}
