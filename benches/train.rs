//! Benchmark: whole consists on both rails at 88.5 km/h on the CP site
//! (beam ties, adaptive contact), as wall time per simulated time: the
//! factor by which the run is slower than the train in reality.
//!
//! - the 5-car CP test consist (20 axles);
//! - the same cars repeated to 20 (80 axles);
//!
//! each over a stretch of its pass (several window shifts), at the
//! command line's default step 2e-5 s and at 5e-5 s, with the site's beam
//! ties repeated along the approaches and with rigid approach ties. The
//! whole pass of the issue (the train over 20 m of track) takes the train's
//! length plus 20 m of running; the ratio is the same per metre, so the
//! stretch measures it.
//! Run with `cargo bench --bench train`; nothing is asserted. Arguments
//! after `--` keep only the cases whose label contains them all (`cargo
//! bench --bench train -- "5 cars" Rigid 5e-5`).

use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;
use wildtwin::site::Site;
use wildtwin::track::Approach;
use wildtwin::train::{Pass, observe_rails, run_rails};
use wildtwin::truth::Extremes;

fn main() {
    let site = Site::load(Path::new("sites/cp-mountain-sub.toml")).expect("site");
    let site_line = site.line().expect("discrete");
    let five = wildtwin::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).expect("consist");
    let mut twenty = five.clone();
    twenty.cars = (0..4).flat_map(|_| five.cars.clone()).collect();
    let speed = 88.5 / 3.6;
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    for (label, train, stretch) in [("5 cars", &five, 2.0), ("20 cars", &twenty, 1.0)] {
        for (dt, approach) in [
            (2e-5, Approach::AsSite),
            (5e-5, Approach::AsSite),
            (2e-5, Approach::Rigid),
            (5e-5, Approach::Rigid),
        ] {
            let case = format!("{label:<8} {approach:?} approach, dt {dt:e} s");
            if !filters.iter().all(|f| case.contains(f.as_str())) {
                continue;
            }
            let line = site_line.clone().with_approach(approach);
            let pass = Pass::over_site(train, &line, None, Some(stretch), None).expect("pass");
            let start = Instant::now();
            let mut rails = pass.build(train, &line, &[], speed, dt).expect("build");
            let setup = start.elapsed().as_secs_f64();
            let steps = (stretch / speed / dt).ceil() as usize;
            let mut obs = vec![Extremes::default(); 2];
            let start = Instant::now();
            observe_rails(&rails, &mut obs);
            run_rails(&mut rails, &mut obs, steps, &AtomicUsize::new(0)).expect("run");
            let wall = start.elapsed().as_secs_f64();
            let simulated = steps as f64 * dt;
            let pass_s = (train.wheel_span() + 20.0) / speed;
            println!(
                "{case}: {} dof/rail, {} solves/step, setup {setup:.2} s, {:.2} ms/step/rail, {:.1}x real time; whole pass over 20 m ({pass_s:.2} s real) about {:.0} s",
                rails[0].sim.dof(),
                rails[0].sim.solves_per_step(),
                wall / steps as f64 * 1e3,
                wall / simulated,
                wall / simulated * pass_s + setup
            );
        }
    }
}
