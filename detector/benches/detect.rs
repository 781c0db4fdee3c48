//! How fast the detector reads a long train, against the time the train
//! takes to pass: a 130-car unit coal train (286k lb gondolas, 16.18 m
//! over couplers, trucks 12.34 m apart, axles 1.778 m, 159 kN wheels) at
//! 88.5 km/h over the CP site's 8 cribs a rail, 10 kHz, with the chain's
//! noise: 1.4 million samples a channel, 16 channels.
//!
//! With a recording's path in `WILDTWIN_BENCH_RECORDING`, it also times
//! reading that file (`read_mcap`) and detecting on it.
//!
//! `cargo bench -p detector --bench detect`

use detector::synthetic::{self, Site, Train};
use detector::{Config, detect, read_mcap};
use std::time::Instant;

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..n {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("n > 0"))
}

fn main() {
    let site = Site {
        noise_n: 90.0,
        ..Site::default()
    };
    let mut train = Train::cars(130, 16.18, 12.34, 1.778, 159.0e3);
    train.start_m = 2.0;
    train.speed_m_s = 88.5 / 3.6;
    let last = train.axles.last().expect("axles").0;
    let pass_s = train.time_at(last, 10.0).expect("the train passes");
    let recording = synthetic::record(&site, &train, pass_s);
    let samples: usize = recording.cribs.iter().map(|c| c.series.values.len()).sum();
    let config = Config::default();
    let (wall, report) = best_of(5, || detect(&recording, &config).expect("detects"));
    println!(
        "130 cars, {} axles found of {}: {pass_s:.1} s of train, {} samples, detected in {:.1} ms: {:.0}x faster than the train passes ({:.1} ns a sample)",
        report.train.axles,
        train.axles.len(),
        samples,
        wall * 1e3,
        pass_s / wall,
        wall / samples as f64 * 1e9
    );
    if let Ok(path) = std::env::var("WILDTWIN_BENCH_RECORDING") {
        let bytes = std::fs::read(&path).expect("the recording reads");
        let (read, rec) = best_of(3, || read_mcap(&bytes, &path).expect("a recording"));
        let span = rec
            .cribs
            .first()
            .map_or(0.0, |c| c.series.values.len() as f64 / c.series.rate_hz);
        let (wall, _) = best_of(3, || detect(&rec, &config).expect("detects"));
        println!(
            "{path}: {:.1} MB, {span:.2} s recorded: read in {:.1} ms ({:.0} MB/s, {:.3} s wall per recorded s), detected in {:.1} ms",
            bytes.len() as f64 / 1e6,
            read * 1e3,
            bytes.len() as f64 / 1e6 / read,
            read / span,
            wall * 1e3
        );
    }
}
