//! The instrumented site: calibration against the closed form and the
//! thesis's detecting window, the measurement chain, and a quasi-static
//! pass read through the calibrated channels.

use std::path::Path;
use std::sync::atomic::AtomicUsize;
use wildtwin::instrument::calibration::{self, StaticTrack};
use wildtwin::instrument::{Chain, Daq, Sensor};
use wildtwin::scenario::site::Site;
use wildtwin::sim::RailView;
use wildtwin::sim::train::{Pass, Side, observe_rails, run_rails};
use wildtwin::sim::truth::Observer;

fn site(file: &str) -> Site {
    Site::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("sites").join(file)).expect("site loads")
}

/// Test wheels (Model I, eq 2.1) of the given loads (kN), 2 m apart.
fn test_wheels(loads_kn: &[f64]) -> wildtwin::sim::train::Train {
    let mut text = String::from(
        r#"
[consist]
name = "test wheels"
contact = "hertz"
hertz_constant_n_per_m1_5 = 1.15e11
"#,
    );
    for (i, load) in loads_kn.iter().enumerate() {
        text += &format!(
            r#"
[car_type.w{i}]
model = "loaded-wheel"
length_over_couplers_m = 2.0
wheel_diameter_m = 0.9144
wheel_mass_kg = 650.0
loaded_wheel_load_kn = {load}
empty_wheel_load_kn = {load}
[[car]]
type = "w{i}"
"#
        );
    }
    wildtwin::scenario::consist::parse(&text, "test wheels", Path::new(".")).expect("consist parses")
}

#[test]
fn cp_site_calibration_is_kappa_g_a_with_the_thesis_detecting_window() {
    let s = site("cp-mountain-sub.toml");
    let line = s.line().unwrap();
    let mut statics = StaticTrack::for_instruments(&line, &s.instruments).unwrap();
    let circuits = calibration::calibrate(&mut statics, &s.instruments).unwrap();
    assert_eq!(circuits.len(), 16, "two bars of four cribs on each rail");
    let r = s.track.rail.section;
    let kga = r.shear_coefficient * r.shear_modulus * r.area;
    for c in &circuits {
        // no support between the gauges: d = P / (kappa G A) exactly, up to the mesh
        let error = (c.constant / kga - 1.0).abs();
        assert!(
            error < 1e-3,
            "{} {}: constant {:.6e} vs kGA {kga:.6e}",
            c.side.name(),
            c.name,
            c.constant
        );
        assert!(
            c.linearity_error < 1e-4,
            "{}: linearity {}",
            c.name,
            c.linearity_error
        );
        // the Fig 4.15 paragraph: a detecting range of about 280 mm (10% here)
        assert!(
            (0.252..=0.308).contains(&c.window),
            "{}: window {} m",
            c.name,
            c.window
        );
        assert!(c.window_from < c.crib_centre && c.crib_centre < c.window_to);
    }
}

/// Every sensor's physical signal after every step.
struct Physical {
    sensors: Vec<Sensor>,
    rows: Vec<Vec<f64>>,
}

impl Observer for Physical {
    fn observe(&mut self, sim: &RailView) {
        let (u, _, a) = sim.state();
        let row = self
            .sensors
            .iter()
            .map(|s| {
                s.read(sim.track(), sim.index(), u, a)
                    .expect("the sensors lie in the window")
            })
            .collect();
        self.rows.push(row);
    }
}

#[test]
fn with_every_stage_off_a_channel_is_the_physical_signal() {
    let s = site("cp-mountain-sub.toml");
    let line = s.line().unwrap();
    let train = test_wheels(&[146.8]);
    let dt = 2e-5;
    let pass = Pass::over_site(&train, &line, Some(3.5), Some(1.0), Some(40)).unwrap();
    let mut rails = pass.build(&train, &line, &[], 24.6, dt).unwrap();
    rails.rails.truncate(1);
    rails.sims.truncate(1);
    let sensors = s.instruments.on(Side::Left);
    let zero = vec![0.0; sensors.len()];
    let daq = Daq::new(sensors.clone(), &zero, &Chain::off(10_000.0), dt, 0).unwrap();
    let physical = Physical {
        sensors,
        rows: Vec::new(),
    };
    let mut observers = vec![(daq, physical)];
    let steps = 2000;
    observe_rails(&rails, &mut observers);
    run_rails(&mut rails, &mut observers, steps, &AtomicUsize::new(0)).unwrap();
    let (daq, physical) = &mut observers[0];
    let samples = daq.take();
    assert_eq!(
        samples.len(),
        steps / 5 + 1,
        "10 kHz from 50 kHz: every fifth step"
    );
    let scale = physical
        .rows
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0_f64;
    for k in 0..samples.len() {
        for (got, want) in samples.row(k).iter().zip(&physical.rows[5 * k]) {
            worst = worst.max((got - want).abs());
        }
    }
    assert!(worst <= 1e-12 * scale, "worst difference {worst:e} of {scale:e}");
}

#[test]
fn a_daq_faster_than_the_simulation_is_refused() {
    let s = site("cp-mountain-sub.toml");
    let e = Daq::new(
        s.instruments.on(Side::Left),
        &[0.0; 11],
        &Chain::off(100_000.0),
        2e-5,
        0,
    )
    .unwrap_err();
    assert!(e.to_string().contains("above the simulation rate 50000"), "{e}");
}

#[test]
fn a_quasi_static_pass_reads_each_static_load_within_2_percent_in_the_windows() {
    // two test wheels at 5 km/h over the CP site, through the site's whole
    // chain (bridge, gain, filter, 10 kHz, noise, 16-bit ADC)
    let s = site("cp-mountain-sub.toml");
    let line = s.line().unwrap();
    let loads = [146.8e3, 100.0e3];
    let train = test_wheels(&[146.8, 100.0]);
    let (dt, speed) = (5e-5, 5.0 / 3.6);
    let lead = 3.2;
    let distance = 3.2;
    let pass = Pass::over_site(&train, &line, Some(lead), Some(distance), None).unwrap();
    let mut rails = pass.build(&train, &line, &[], speed, dt).unwrap();
    rails.rails.truncate(1);
    rails.sims.truncate(1);
    let mut statics = StaticTrack::for_instruments(&line, &s.instruments).unwrap();
    let circuits = calibration::calibrate(&mut statics, &s.instruments).unwrap();
    let sensors = s.instruments.on(Side::Left);
    let zero = calibration::baselines(&mut statics, &sensors).unwrap();
    let chain = &s.instruments.chain;
    let daq = Daq::new(sensors.clone(), &zero, chain, dt, 0).unwrap();
    let mut observers = vec![daq];
    let steps = (distance / speed / dt).round() as usize;
    observe_rails(&rails, &mut observers);
    run_rails(&mut rails, &mut observers, steps, &AtomicUsize::new(0)).unwrap();
    let samples = observers[0].take();
    let starts: Vec<f64> = rails.rails[0].wheels.iter().map(|w| w.x).collect();
    // each sample in a window within the window's tolerance (5%, with the
    // noise), and each wheel's mean reading over each window within 2%
    let mut worst_mean = 0.0_f64;
    let mut windows = 0;
    for (c, sensor) in sensors.iter().enumerate() {
        let Some(cal) = circuits
            .iter()
            .find(|k| k.side == Side::Left && k.name == sensor.name)
        else {
            continue;
        };
        let stages = chain.stages(sensor.kind());
        let mut readings = [const { Vec::new() }; 2];
        for k in 0..samples.len() {
            let t = (samples.first + k as u64) as f64 / chain.sample_rate;
            let xs: Vec<f64> = starts.iter().map(|x0| x0 + speed * t).collect();
            let inside: Vec<usize> = (0..2)
                .filter(|&w| (cal.window_from..=cal.window_to).contains(&xs[w]))
                .collect();
            let [w] = inside[..] else { continue };
            let strain = samples.row(k)[c] / stages.scale() - stages.offset - cal.zero;
            let reading = cal.constant * strain;
            let error = (reading - loads[w]).abs() / loads[w];
            assert!(
                error < 1.1 * s.instruments.calibration.tolerance,
                "{} at t = {t:.4} s: wheel {w} reads {:.2} kN of {:.1} kN",
                sensor.name,
                reading / 1e3,
                loads[w] / 1e3
            );
            readings[w].push(reading);
        }
        for (w, r) in readings.iter().enumerate() {
            if r.len() < 100 {
                continue;
            }
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            let error = (mean - loads[w]).abs() / loads[w];
            assert!(
                error < 0.02,
                "{}: wheel {w} reads {:.2} kN on average of {:.1} kN",
                sensor.name,
                mean / 1e3,
                loads[w] / 1e3
            );
            worst_mean = worst_mean.max(error);
            windows += 1;
        }
    }
    assert!(windows >= 4, "wheel passages over a whole window: {windows}");
    eprintln!(
        "worst mean reading error {:.3}% over {windows} window passages",
        worst_mean * 100.0
    );
}
