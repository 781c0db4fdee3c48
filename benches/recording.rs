//! Benchmark: the cost and size of a recording. The default train (one
//! loaded CP test car) over the CP site at 88.5 km/h, dt 2e-5 s, over a
//! stretch of its pass, three ways:
//!
//! - the simulation alone (extremes only);
//! - with the instruments (both rails' DAQ through the site's chain, and
//!   the truth trace of every wheel and the rail's shape);
//! - with the MCAP recording written as well.
//!
//! Reports wall time per step, the overhead of instruments and recording
//! as a share of the simulation's, and the recording's size: bytes per
//! simulated second and per channel-second (a channel: one DAQ sensor, or
//! one wheel's contact force, position or rail displacement). Run with
//! `cargo bench --bench recording`; nothing is asserted.

use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;
use wildtwin::record::memory::DaqMemory;
use wildtwin::run::{self, RunControl};
use wildtwin::scenario::site::Site;
use wildtwin::scenario::{RunLength, Scenario};
use wildtwin::sim::train::{Pass, observe_rails, run_rails};
use wildtwin::sim::truth::Extremes;

fn main() {
    let site = Site::load(Path::new("sites/cp-mountain-sub.toml")).expect("site");
    let line = site.line().expect("discrete");
    let train =
        wildtwin::scenario::consist::load(Path::new("consists/cp-test-car-loaded.toml")).expect("consist");
    let (speed, dt, stretch) = (88.5 / 3.6, 2e-5, 6.0);
    let scenario = Scenario::default()
        .with_start_m(2.0)
        .with_length(RunLength::Distance(stretch))
        .with_dt_s(dt)
        .with_speed_km_h(speed * 3.6);
    let pass = Pass::over_site(&train, &line, Some(2.0), Some(stretch), None).expect("pass");
    let steps = run::steps_for(stretch, speed, dt);
    let simulated = steps as f64 * dt;

    let mut rails = pass.build(&train, &line, &[], speed, dt).expect("build");
    let mut obs = vec![Extremes::default(); 2];
    let start = Instant::now();
    observe_rails(&rails, &mut obs);
    run_rails(&mut rails, &mut obs, steps, &AtomicUsize::new(0)).expect("run");
    let bare = start.elapsed().as_secs_f64();

    let timed = |record: bool| {
        let mut prepared = run::prepare(&scenario).expect("prepare");
        let path = std::env::temp_dir().join("wildtwin-bench.mcap");
        let start = Instant::now();
        let (_, written) = prepared
            .record(
                record.then_some(path.as_path()),
                &mut None::<DaqMemory>,
                &RunControl::default(),
            )
            .expect("run");
        let bytes = written.map(|p| std::fs::metadata(p).expect("file").len());
        (start.elapsed().as_secs_f64(), bytes)
    };
    let (instrumented, _) = timed(false);
    let (recorded, bytes) = timed(true);
    let bytes = bytes.expect("a recording") as f64;
    let sensors = site.instruments.sensors.len();
    let wheel_channels = 3 * 2 * rails.rails[0].wheels.len();
    let channels = sensors + wheel_channels;
    let per_step = |t: f64| t / steps as f64 * 1e3;
    println!(
        "{} steps ({simulated:.3} s simulated, {} dof a rail), both rails on two threads:",
        steps,
        rails.sims[0].dof()
    );
    println!(
        "  simulation alone        {:.3} ms/step ({:.1} s wall per simulated s)",
        per_step(bare),
        bare / simulated
    );
    println!(
        "  + instruments and truth {:.3} ms/step ({:+.1}% of the simulation)",
        per_step(instrumented),
        (instrumented / bare - 1.0) * 100.0
    );
    println!(
        "  + MCAP recording        {:.3} ms/step ({:+.1}% of the simulation)",
        per_step(recorded),
        (recorded / bare - 1.0) * 100.0
    );
    // values written per simulated second: each DAQ sample twice (its
    // message and its block), each truth value once
    let rate = site.instruments.chain.sample_rate;
    let values = 2.0 * sensors as f64 * rate + wheel_channels as f64 / dt;
    let per_value = bytes / simulated / values;
    println!(
        "  recording: {:.2} MB, {:.2} MB per simulated second, {per_value:.1} bytes per value written;",
        bytes / 1e6,
        bytes / simulated / 1e6,
    );
    println!(
        "    a DAQ channel at {rate} Hz: {:.0} kB per channel-second ({sensors} of them); a truth channel at {:.0} Hz: {:.0} kB ({wheel_channels}); all {channels}: {:.0} kB on average",
        2.0 * rate * per_value / 1e3,
        1.0 / dt,
        per_value / dt / 1e3,
        bytes / simulated / channels as f64 / 1e3
    );
}
