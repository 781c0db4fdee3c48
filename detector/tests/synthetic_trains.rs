//! The detector on synthetic channels of an ideal site (`detector::synthetic`):
//! the numbering, speed and loads it must recover exactly, and its
//! robustness to noise, a dead channel, glitches, gaps and a cut recording.

use detector::synthetic::{self, Site, Train};
use detector::{Config, Rail, Report, detect};

/// Three CP test cars (Table 4.2's 146.8 kN wheels), 16.18 m over
/// couplers, trucks 12.34 m apart, axles 1.78 m, at 88.5 km/h, the first
/// axle 2 m before the site.
fn cp_train() -> Train {
    let mut t = Train::cars(3, 16.18, 12.34, 1.78, 146.8e3);
    t.start_m = 2.0;
    t.speed_m_s = 88.5 / 3.6;
    t
}

/// How long the whole train takes to clear the site (s).
fn duration(t: &Train, site: &Site) -> f64 {
    let last = t.axles.last().unwrap().0;
    let end = site.first_crib_m + site.crib_spacing_m * site.cribs_per_rail as f64 + 1.0;
    t.time_at(last, end).unwrap()
}

/// The crib `name` on `rail`.
fn crib<'a>(rec: &'a mut detector::Recording, rail: Rail, name: &str) -> &'a mut detector::Crib {
    rec.cribs
        .iter_mut()
        .find(|c| c.rail == rail && c.name == name)
        .unwrap()
}

fn run(site: &Site, train: &Train) -> Report {
    let rec = synthetic::record(site, train, duration(train, site));
    detect(&rec, &Config::default()).unwrap()
}

fn ids(r: &Report) -> Vec<(usize, usize, usize, Rail)> {
    r.wheels
        .iter()
        .map(|w| (w.car, w.truck, w.axle, w.side))
        .collect()
}

fn expected_ids(cars: usize) -> Vec<(usize, usize, usize, Rail)> {
    let mut out = Vec::new();
    for c in 1..=cars {
        for t in 1..=2 {
            for a in 1..=2 {
                for s in Rail::BOTH {
                    out.push((c, t, a, s));
                }
            }
        }
    }
    out
}

#[test]
fn every_wheel_is_found_and_numbered_in_train_order() {
    let site = Site::default();
    let train = cp_train();
    let r = run(&site, &train);
    assert!(r.issues.is_empty(), "{:?}", r.issues);
    assert_eq!((r.train.axles, r.train.trucks, r.train.cars), (12, 6, 3));
    let mut got = ids(&r);
    got.sort();
    let mut want = expected_ids(3);
    want.sort();
    assert_eq!(got, want);
    // train order: each wheel's time at the reference after the one before (per side)
    for side in Rail::BOTH {
        let times: Vec<f64> = r
            .wheels
            .iter()
            .filter(|w| w.side == side)
            .map(|w| w.time_s)
            .collect();
        assert!(times.windows(2).all(|p| p[0] < p[1]));
    }
    // speed within 0.1 %, loads within 0.1 % (noise-free, flat windows)
    assert!(
        (r.train.speed_m_s / train.speed_m_s - 1.0).abs() < 1e-3,
        "{}",
        r.train.speed_m_s
    );
    for w in &r.wheels {
        assert!((w.average_n / 146.8e3 - 1.0).abs() < 1e-3, "{w:?}");
        assert!((w.maximum_n / 146.8e3 - 1.0).abs() < 1e-3);
        assert_eq!(w.cribs, 8);
        assert!(w.alarms.is_empty());
    }
    // axle spacings: 1.78 within the truck, 12.34 - 1.78 between trucks
    let left: Vec<f64> = r
        .wheels
        .iter()
        .filter(|w| w.side == Rail::Left)
        .map(|w| w.train_position_m)
        .collect();
    assert!((left[1] - left[0] - 1.78).abs() < 0.01, "{left:?}");
    assert!((left[2] - left[1] - 10.56).abs() < 0.02, "{left:?}");
}

#[test]
fn an_accelerating_train_reads_its_acceleration() {
    let site = Site::default();
    let mut train = cp_train();
    train.speed_m_s = 15.0;
    train.acceleration_m_s2 = 0.8;
    let r = run(&site, &train);
    assert_eq!(r.train.axles, 12);
    assert!(
        (r.train.acceleration_m_s2 - 0.8).abs() < 0.02,
        "{}",
        r.train.acceleration_m_s2
    );
    let mut got = ids(&r);
    got.sort();
    let mut want = expected_ids(3);
    want.sort();
    assert_eq!(got, want);
}

#[test]
fn a_train_the_other_way_is_numbered_from_its_front() {
    let site = Site::default();
    let mut train = cp_train();
    train.start_m = 12.0;
    train.speed_m_s = -train.speed_m_s;
    // the axles lie at increasing x behind the front when travelling to -x
    for a in &mut train.axles {
        a.0 = -a.0;
    }
    let last = train.axles.last().unwrap().0;
    let d = train.time_at(last, site.first_crib_m - 1.0).unwrap();
    let rec = synthetic::record(&site, &train, d);
    let r = detect(&rec, &Config::default()).unwrap();
    assert_eq!(r.train.direction, -1);
    assert_eq!((r.train.axles, r.train.cars), (12, 3));
    assert!((r.train.speed_m_s / 24.5833 - 1.0).abs() < 1e-3);
}

#[test]
fn noise_at_the_sensor_models_level_leaves_the_readings_within_half_a_percent() {
    // 2 mV RMS at 5250 V/strain and 2.37e8 N/strain is 90 N; take ten times that
    let site = Site {
        noise_n: 900.0,
        ..Site::default()
    };
    let r = run(&site, &cp_train());
    assert_eq!(r.train.axles, 12);
    for w in &r.wheels {
        assert!((w.average_n / 146.8e3 - 1.0).abs() < 5e-3, "{w:?}");
        // the maximum of ~70 noisy samples a window: about 3 sigma above
        assert!(w.maximum_n > w.average_n && w.maximum_n < 146.8e3 + 6.0 * 900.0);
    }
}

#[test]
fn a_dead_channel_is_reported_and_the_others_carry_on() {
    let site = Site::default();
    let train = cp_train();
    let mut rec = synthetic::record(&site, &train, duration(&train, &site));
    let dead = crib(&mut rec, Rail::Left, "C3");
    dead.series.values.iter_mut().for_each(|v| *v = 0.0);
    let r = detect(&rec, &Config::default()).unwrap();
    assert!(
        r.issues
            .iter()
            .any(|i| i.source == "left/C3" && i.message.contains("dead channel")),
        "{:?}",
        r.issues
    );
    assert_eq!(r.train.axles, 12);
    for w in &r.wheels {
        assert_eq!(w.cribs, if w.side == Rail::Left { 7 } else { 8 });
        assert!((w.average_n / 146.8e3 - 1.0).abs() < 1e-3);
    }
    // a channel that is not flat but never sees a wheel (a broken gauge wire reading noise)
    let mut rec = synthetic::record(&site, &train, duration(&train, &site));
    let quiet = crib(&mut rec, Rail::Right, "C5");
    quiet
        .series
        .values
        .iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = 1e-4 * (i % 7) as f64);
    let r = detect(&rec, &Config::default()).unwrap();
    assert!(
        r.issues
            .iter()
            .any(|i| i.source == "right/C5" && i.message.starts_with("saw no wheel")),
        "{:?}",
        r.issues
    );
    assert_eq!(r.train.axles, 12);
}

#[test]
fn a_glitch_spike_is_removed_and_reported() {
    let site = Site::default();
    let train = cp_train();
    let mut rec = synthetic::record(&site, &train, duration(&train, &site));
    let per_n = site.volts_per_strain / site.constant_n_per_strain;
    let c = crib(&mut rec, Rail::Left, "C2");
    // one 500 kN sample between wheels, and one on top of the first wheel's window
    c.series.values[200] += 500e3 * per_n;
    let t = train.time_at(0.0, 0.5 * (c.gauges_m[0] + c.gauges_m[1])).unwrap();
    let k = (t * site.rate_hz).round() as usize;
    c.series.values[k] += 500e3 * per_n;
    c.series.values[k + 1] += 480e3 * per_n;
    let r = detect(&rec, &Config::default()).unwrap();
    assert!(
        r.issues
            .iter()
            .any(|i| i.source == "left/C2" && i.message.contains("3 samples")),
        "{:?}",
        r.issues
    );
    assert_eq!(r.train.axles, 12);
    for w in &r.wheels {
        assert!((w.maximum_n / 146.8e3 - 1.0).abs() < 1e-3, "{w:?}");
    }
}

#[test]
fn a_cut_recording_reads_what_it_holds() {
    let site = Site::default();
    let train = cp_train();
    // stop while the second car's trailing truck is on the site, a wheel over crib 4's centre
    let cut = train
        .time_at(train.axles[6].0, site.first_crib_m + 3.0 * site.crib_spacing_m)
        .unwrap();
    let rec = synthetic::record(&site, &train, cut);
    let r = detect(&rec, &Config::default()).unwrap();
    assert!(
        r.issues
            .iter()
            .any(|i| i.message.contains("cut by the recording")),
        "{:?}",
        r.issues
    );
    assert!(r.train.axles >= 6 && r.train.axles <= 8, "{}", r.train.axles);
    for w in &r.wheels {
        assert!((w.average_n / 146.8e3 - 1.0).abs() < 1e-3, "{w:?}");
        assert!(w.cribs >= 1);
    }
    assert_eq!(r.wheels[0].car, 1);
    // nothing at all
    let empty = synthetic::record(&site, &train, 0.0);
    let r = detect(&empty, &Config::default()).unwrap();
    assert_eq!(r.train.axles, 0);
    assert!(
        r.issues.iter().all(|i| i.message.contains("no samples")),
        "{:?}",
        r.issues
    );
}

#[test]
fn missing_samples_spoil_only_the_passages_they_fall_in() {
    let site = Site::default();
    let train = cp_train();
    let mut rec = synthetic::record(&site, &train, duration(&train, &site));
    let c = crib(&mut rec, Rail::Right, "C1");
    let t = train.time_at(0.0, 0.5 * (c.gauges_m[0] + c.gauges_m[1])).unwrap();
    let k = (t * site.rate_hz).round() as usize;
    c.series.values[k - 5..k + 5]
        .iter_mut()
        .for_each(|v| *v = f64::NAN);
    let r = detect(&rec, &Config::default()).unwrap();
    assert!(
        r.issues
            .iter()
            .any(|i| i.source == "right/C1" && i.message.contains("missing samples")),
        "{:?}",
        r.issues
    );
    let first_right = r.wheels.iter().find(|w| w.side == Rail::Right).unwrap();
    assert_eq!(first_right.cribs, 7);
    assert_eq!(r.train.axles, 12);
}

#[test]
fn an_impact_raises_the_alarms_it_reaches() {
    let site = Site::default();
    let train = cp_train();
    let mut rec = synthetic::record(&site, &train, duration(&train, &site));
    let per_n = site.volts_per_strain / site.constant_n_per_strain;
    // a 3 ms half-sine impact of 300 kN over the static load, in C4's window, on car 2's first wheel left
    let behind = train.axles[4].0;
    let c = crib(&mut rec, Rail::Left, "C4");
    let t = train
        .time_at(behind, 0.5 * (c.gauges_m[0] + c.gauges_m[1]))
        .unwrap();
    let k = (t * site.rate_hz).round() as usize;
    for i in 0..30 {
        c.series.values[k - 15 + i] += 300e3 * (std::f64::consts::PI * i as f64 / 30.0).sin() * per_n;
    }
    let r = detect(&rec, &Config::default()).unwrap();
    let hit = r
        .wheels
        .iter()
        .find(|w| w.car == 2 && w.truck == 1 && w.axle == 1 && w.side == Rail::Left)
        .unwrap();
    assert!((hit.maximum_n - 446.8e3).abs() < 2e3, "{hit:?}");
    assert_eq!(
        hit.alarms,
        vec![
            "replace-in-service",
            "replace-at-shop",
            "window-of-opportunity",
            "dynamic-ratio"
        ]
    );
    assert!(
        (hit.average_n / 146.8e3 - 1.0).abs() < 1e-3,
        "the median ignores the struck crib: {hit:?}"
    );
    assert_eq!(r.wheels.iter().filter(|w| !w.alarms.is_empty()).count(), 1);
    assert_eq!(r.alarm_counts()[0], ("replace-in-service".to_string(), 1));
}

#[test]
fn coverage_is_the_share_of_the_tread_the_windows_saw() {
    let r = run(&Site::default(), &cp_train());
    // 8 windows of 219.6 mm on a 2.873 m circumference, 609.6 mm apart:
    // 8 x 0.2196 = 1.757 m; wrapped they overlap where k x 0.6096 mod 2.873 collide
    let c = std::f64::consts::PI * 0.9144;
    let windows: Vec<[f64; 2]> = (0..8)
        .map(|k| {
            let centre = 3.9624 + 0.6096 * k as f64;
            [centre - 0.1398 + 0.03, centre + 0.1398 - 0.03]
        })
        .collect();
    let want = detector::detect::coverage(&windows, c);
    assert!(want > 0.5 && want < 8.0 * 0.2196 / c + 1e-9);
    for w in &r.wheels {
        assert!((w.coverage - want).abs() < 1e-9);
    }
}

#[test]
fn an_arrival_off_its_wheels_line_is_left_out_of_the_motion() {
    // every wheel's passage at left C5 comes 2 ms late (as an impact inside
    // the passage moves its half-plateau crossings)
    let site = Site::default();
    let train = cp_train();
    let mut rec = synthetic::record(&site, &train, duration(&train, &site));
    let late = crib(&mut rec, Rail::Left, "C5");
    late.series.values.rotate_right(20);
    let r = detect(&rec, &Config::default()).unwrap();
    assert_eq!(r.train.axles, 12);
    for w in &r.wheels {
        assert!((w.speed_m_s / train.speed_m_s - 1.0).abs() < 1e-3, "{w:?}");
        assert_eq!(w.cribs, 8);
    }
    assert!(
        r.train.acceleration_m_s2.abs() < 0.01,
        "{}",
        r.train.acceleration_m_s2
    );
}
