//! Reduced beam ties (the Craig-Bampton model of `model::reduced_tie`, the
//! default) against the full beam ties they stand for, on the CP site: the
//! static calibration of every load circuit, and a whole pass of the
//! five-car CP test consist with the site's own ties on the approaches too:
//! every wheel's extremes, every circuit sample and every detector reading.

use wildtwin::record::memory::DaqMemory;
use wildtwin::run::{self, RunControl};
use wildtwin::scenario::site::Site;
use wildtwin::scenario::{Scenario, Source, TieModel};

/// Every circuit's calibration constant with reduced ties within 1e-4 of
/// the full ties'. Measured: 4e-6 worst.
#[test]
fn calibration_constants_agree_with_full_ties() {
    let site = |model: TieModel| {
        let mut s = Site::load(std::path::Path::new("sites/cp-12-crib.toml")).unwrap();
        s.track.tie_model = model;
        run::calibrate(&s, "sites/cp-12-crib.toml").unwrap()
    };
    let (full, reduced) = (site(TieModel::Full), site(TieModel::Reduced));
    assert_eq!(full.len(), reduced.len());
    assert!(full.len() >= 24, "{} circuits", full.len());
    let mut worst = 0.0_f64;
    for (a, b) in full.iter().zip(&reduced) {
        assert_eq!((a.side, &a.name), (b.side, &b.name));
        let e = ((a.constant - b.constant) / a.constant).abs();
        worst = worst.max(e);
        assert!(
            e < 1e-4,
            "{} {}: {} vs {} N per strain",
            a.side.name(),
            a.name,
            a.constant,
            b.constant
        );
    }
    eprintln!("calibration constants, reduced vs full ties: {worst:.2e} worst");
}

/// What a pass gave: each wheel's extremes, the circuits' samples (in
/// volts at the ADC) and the detector's report.
struct Pass {
    wheels: Vec<run::WheelResult>,
    circuits: Vec<(String, Vec<f64>)>,
    adc_range_v: f64,
    report: detector::Report,
    dof: usize,
}

fn pass(model: TieModel) -> Pass {
    let scenario = Scenario::default()
        .with_consist(Source::read(std::path::Path::new("consists/cp-1988-test-loaded.toml")).unwrap())
        .with_dt_s(5e-5)
        .with_tie_model(model);
    let mut pass = run::prepare(&scenario).unwrap();
    let mut memory = DaqMemory::default();
    let (outcome, _) = pass.record(None, &mut memory, &RunControl::default()).unwrap();
    assert!(!outcome.interrupted);
    let recording = pass.detector_input(&memory);
    let report = detector::detect(&recording, &pass.parsed.detector).unwrap();
    Pass {
        wheels: pass.wheel_results(&outcome),
        circuits: recording
            .cribs
            .iter()
            .map(|c| (format!("{}/{}", c.rail.name(), c.name), c.series.values.clone()))
            .collect(),
        adc_range_v: pass
            .setup
            .chain
            .circuit
            .adc
            .expect("the CP chain has an ADC")
            .range,
        report,
        dof: pass.dof_per_rail(),
    }
}

/// The five-car loaded CP consist over the 12-crib site, the site's ties
/// everywhere, reduced against full: every wheel's peak, minimum and site
/// peak within 0.3% of its static load; every circuit's every DAQ sample
/// within 0.3% of the ADC's full scale; the detector's wheels, readings
/// (within 0.3% of the static load) and alarms alike. Measured (dt 5e-5 s):
/// contact 0.1% worst, circuit samples 0.02% of full scale, readings 0.1%.
#[test]
fn a_five_car_pass_agrees_with_full_ties() {
    let (full, reduced) = (pass(TieModel::Full), pass(TieModel::Reduced));
    assert!(
        3 * reduced.dof < full.dof,
        "{} freedoms a rail against {}",
        reduced.dof,
        full.dof
    );
    assert_eq!(full.wheels.len(), 40);
    let mut worst_contact = 0.0_f64;
    for (a, b) in full.wheels.iter().zip(&reduced.wheels) {
        assert_eq!(a.id, b.id);
        let (x, y) = (&a.extremes, &b.extremes);
        for (what, p, q) in [
            ("peak", x.peak, y.peak),
            ("minimum", x.min, y.min),
            ("site peak", x.site_peak, y.site_peak),
        ] {
            let e = (p - q).abs() / x.static_load;
            worst_contact = worst_contact.max(e);
            assert!(e < 3e-3, "{:?} {what}: {p:.0} N full, {q:.0} N reduced", a.id);
        }
    }
    let mut worst_sample = 0.0_f64;
    assert_eq!(full.circuits.len(), reduced.circuits.len());
    for ((name, a), (_, b)) in full.circuits.iter().zip(&reduced.circuits) {
        assert_eq!(a.len(), b.len(), "{name}");
        for (k, (p, q)) in a.iter().zip(b).enumerate() {
            let e = (p - q).abs() / full.adc_range_v;
            worst_sample = worst_sample.max(e);
            assert!(e < 3e-3, "{name} sample {k}: {p} V full, {q} V reduced");
        }
    }
    let (r, s) = (&full.report, &reduced.report);
    assert_eq!(r.wheels.len(), 40, "the detector finds every wheel");
    assert_eq!(r.wheels.len(), s.wheels.len());
    let mut worst_reading = 0.0_f64;
    for (a, b) in r.wheels.iter().zip(&s.wheels) {
        assert_eq!((a.car, a.truck, a.axle, a.side), (b.car, b.truck, b.axle, b.side));
        assert_eq!(a.alarms, b.alarms, "car {} axle {} {:?}", a.car, a.axle, a.side);
        let static_load = full
            .wheels
            .iter()
            .find(|w| {
                (w.id.car, w.id.truck, w.id.axle, w.id.side.name()) == (a.car, a.truck, a.axle, a.side.name())
            })
            .map_or(146.8e3, |w| w.extremes.static_load);
        for (what, p, q) in [
            ("maximum", a.maximum_n, b.maximum_n),
            ("average", a.average_n, b.average_n),
        ] {
            let e = (p - q).abs() / static_load;
            worst_reading = worst_reading.max(e);
            assert!(
                e < 3e-3,
                "car {} axle {} {:?} {what}: {p:.0} N vs {q:.0} N",
                a.car,
                a.axle,
                a.side
            );
        }
    }
    eprintln!(
        "5-car pass, reduced ({} dof a rail) vs full ({}): contact {:.3}% of static, circuit samples {:.3}% \
         of full scale, readings {:.3}% of static",
        reduced.dof,
        full.dof,
        worst_contact * 100.0,
        worst_sample * 100.0,
        worst_reading * 100.0
    );
}
