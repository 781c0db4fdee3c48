//! Benchmark: whole consists on both rails at 88.5 km/h on the CP site
//! (beam ties on the site, adaptive contact), as wall time per simulated
//! time: the factor by which the run is slower than the train in reality.
//!
//! - the 5-car CP test consist (20 axles);
//! - the same cars repeated to 20 (80 axles);
//!
//! each over a stretch of its pass (several window shifts), at the
//! command line's default step 2e-5 s and at 5e-5 s, with the site's beam
//! ties (reduced, the default, or full) repeated along the approaches and
//! with rigid approach ties; the
//! 5 cars on coupled rails (one simulation, one thread, beam ties under
//! both rails along the whole window); and the
//! whole pass of the issue for the 5 cars at 5e-5 s with rigid approach
//! ties: the train passing the 20 m about the site, from its front's entry
//! to its rear's exit (its wheel span plus 20 m of running), timed from
//! set-up (assembly, static equilibrium) to the last step. Each stretch also
//! reports a rail's step against its unavoidable work
//! (`Simulation::solves_and_products`, timed on that rail's simulation
//! alone after the run).
//! Run with `cargo bench --bench train`; nothing is asserted. Arguments
//! after `--` keep only the cases whose label contains them all (`cargo
//! bench --bench train -- "5 cars" Rigid 5e-5 Reduced`).

use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;
use wildtwin::model::track::{Approach, Line, Rails, TieModel};
use wildtwin::scenario::site::Site;
use wildtwin::sim::train::{Pass, Train, observe_rails, run_rails};
use wildtwin::sim::truth::Extremes;

/// Length of track the whole pass crosses (m).
const STRETCH_M: f64 = 20.0;

fn main() {
    let site = Site::load(Path::new("sites/cp-mountain-sub.toml")).expect("site");
    let site_line = site.line().expect("discrete");
    let five =
        wildtwin::scenario::consist::load(Path::new("consists/cp-1988-test-loaded.toml")).expect("consist");
    let mut twenty = five.clone();
    twenty.cars = (0..4).flat_map(|_| five.cars.clone()).collect();
    let speed = 88.5 / 3.6;
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wanted = |case: &str| filters.iter().all(|f| case.contains(f.as_str()));
    for (label, train, stretch) in [("5 cars", &five, 3.0), ("20 cars", &twenty, 1.0)] {
        for ties in [TieModel::Reduced, TieModel::Full] {
            for (dt, approach) in [
                (2e-5, Approach::AsSite),
                (5e-5, Approach::AsSite),
                (2e-5, Approach::Rigid),
                (5e-5, Approach::Rigid),
            ] {
                let case = format!("{label:<8} {ties:?} ties, {approach:?} approach, dt {dt:e} s");
                if wanted(&case) {
                    let mut line = site_line.clone().with_approach(approach);
                    line.site.tie_model = ties;
                    stretch_of_pass(&case, train, &line, speed, dt, stretch);
                }
            }
        }
    }
    let case = "5 cars   coupled rails, AsSite approach, dt 5e-5 s";
    if wanted(case) {
        let mut line = site_line.clone();
        line.site.rails = Rails::Coupled;
        stretch_of_pass(case, &five, &line, speed, 5e-5, 1.0);
    }
    let case = "5 cars   whole pass, Rigid approach, dt 5e-5 s";
    if wanted(case) {
        let line = site_line.with_approach(Approach::Rigid);
        whole_pass(case, &five, &line, speed, 5e-5);
    }
}

/// Time `stretch` metres of the pass, after the set-up.
fn stretch_of_pass(case: &str, train: &Train, line: &Line, speed: f64, dt: f64, stretch: f64) {
    let pass = Pass::over_site(train, line, None, Some(stretch), None).expect("pass");
    let start = Instant::now();
    let mut rails = pass.build(train, line, &[], speed, dt).expect("build");
    let setup = start.elapsed().as_secs_f64();
    let steps = wildtwin::run::steps_for(stretch, speed, dt);
    let mut obs = vec![Extremes::default(); 2];
    let start = Instant::now();
    observe_rails(&rails, &mut obs);
    run_rails(&mut rails, &mut obs, steps, &AtomicUsize::new(0)).expect("run");
    let wall = start.elapsed().as_secs_f64();
    let simulated = steps as f64 * dt;
    let pass_s = (train.wheel_span() + STRETCH_M) / speed;
    let yardstick = solves_and_products(&mut rails.sims[0], steps.min(2000));
    // the rails step side by side, one thread each: a rail's step is the wall time's
    let step = wall / steps as f64;
    println!(
        "{case}: {} dof/simulation ({} in the factor), {} solves/step, setup {setup:.2} s, {:.3} ms/step, {:.1} s wall per simulated s; whole pass over {STRETCH_M} m ({pass_s:.2} s real) about {:.0} s; the step {:.2}x its two solves and products ({:.3} ms)",
        rails.sims[0].dof(),
        rails.sims[0].factor_entries(),
        rails.sims[0].solves_per_step(),
        wall / steps as f64 * 1e3,
        wall / simulated,
        wall / simulated * pass_s + setup,
        step / yardstick,
        yardstick * 1e3
    );
}

/// Seconds a step's unavoidable work takes on `sim` alone (one thread, as
/// each rail's simulation runs on its own): the mean of `n`
/// [`wildtwin::sim::Simulation::solves_and_products`].
fn solves_and_products(sim: &mut wildtwin::sim::Simulation, n: usize) -> f64 {
    let start = Instant::now();
    for _ in 0..n {
        sim.solves_and_products();
    }
    start.elapsed().as_secs_f64() / n as f64
}

/// Time the whole pass over [`STRETCH_M`], set-up included.
fn whole_pass(case: &str, train: &Train, line: &Line, speed: f64, dt: f64) {
    let distance = train.wheel_span() + STRETCH_M;
    let start = Instant::now();
    let pass = Pass::over_site(train, line, None, Some(distance), None).expect("pass");
    let mut rails = pass.build(train, line, &[], speed, dt).expect("build");
    let steps = wildtwin::run::steps_for(distance, speed, dt);
    let mut obs = vec![Extremes::default(); 2];
    observe_rails(&rails, &mut obs);
    run_rails(&mut rails, &mut obs, steps, &AtomicUsize::new(0)).expect("run");
    let wall = start.elapsed().as_secs_f64();
    let real = distance / speed;
    println!(
        "{case}: {distance:.1} m in {real:.2} s real, {steps} steps, {} window shifts: {wall:.1} s wall, {:.1} s wall per simulated s",
        rails.sims[0].window_shifts(),
        wall / real
    );
}
