//! Benchmark: whole passes of long trains, segmented (`run::segmented`),
//! over the 12-crib CP site at 88.5 km/h with the defaults (the site's own
//! ties on the approaches, or rigid ones, a step of 2e-5 s): loaded coal gondolas behind
//! nothing, 5, 20, 60 and 130 cars, each cut into groups of two cars
//! (`segments = "auto"`'s size), on all cores, no recording. Reports the
//! wall time, the wall time per car (linear cost: these should agree) and
//! per simulated second (the factor by which the run is slower than the
//! train), and the groups' window sizes.
//!
//! Run with `cargo bench --bench long_train`; nothing is asserted.
//! Arguments after `--` keep only the train lengths named, and `rigid`
//! puts rigid ties on the approaches (the site keeps its own): `cargo
//! bench --bench long_train -- rigid 5 20`; `unit` runs the shipped
//! `consists/unit-coal-130-loaded.toml` (three locomotives and 130
//! gondolas) with `segments = "auto"` instead; `dt=5e-5` sets the step.

use std::path::Path;
use std::time::Instant;
use wildtwin::record::memory::DaqMemory;
use wildtwin::run::{self, RunControl};
use wildtwin::scenario::{Approach, Scenario, Source};
use wildtwin::sim::train::Segments;

fn consist(cars: usize) -> String {
    format!(
        r#"
[consist]
name = "{cars} loaded coal gondolas"
seed = {cars}
contact = "hertz"
hertz_constant_n_per_m1_5 = 1.15e11

[[car]]
type = "coal-gondola-286k"
load = "loaded"
count = {cars}

[[random_defect]]
tread = "haversine-flat"
share = 0.012
length_mm = [25.0, 90.0]
"#
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lengths: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let approach_ties = args.iter().any(|a| a == "rigid").then_some(Approach::Rigid);
    let dt = args
        .iter()
        .find_map(|a| a.strip_prefix("dt=")?.parse::<f64>().ok());
    let site = Source::read(Path::new("sites/cp-12-crib.toml")).expect("the 12-crib site");
    if args.iter().any(|a| a == "unit") {
        let train = Source::read(Path::new("consists/unit-coal-130-loaded.toml")).expect("the unit train");
        let scenario = with_dt(
            Scenario {
                approach_ties,
                ..Scenario::new(site, train)
            },
            dt,
        );
        return time_pass("133 vehicles (unit train)", &scenario, 133);
    }
    for cars in [5, 20, 60, 130] {
        if !lengths.is_empty() && !lengths.contains(&cars) {
            continue;
        }
        let text = consist(cars);
        let train = Source::text("consists/gondolas.toml", &text, Path::new("consists"));
        let scenario = with_dt(
            Scenario {
                segments: Segments::Groups(cars.div_ceil(2)),
                approach_ties,
                ..Scenario::new(site.clone(), train)
            },
            dt,
        );
        time_pass(&format!("{cars:>4} cars"), &scenario, cars);
    }
}

/// `scenario` with the time step `dt` if given.
fn with_dt(scenario: Scenario, dt: Option<f64>) -> Scenario {
    Scenario {
        dt_s: dt.unwrap_or(scenario.dt_s),
        ..scenario
    }
}

/// Prepare and run `scenario` of `cars` cars, and report its cost.
fn time_pass(label: &str, scenario: &Scenario, cars: usize) {
    let start = Instant::now();
    let mut prepared = run::prepare(scenario).expect("the pass");
    let set_up = start.elapsed().as_secs_f64();
    let mut memory = DaqMemory::default();
    let outcome = prepared
        .run(&mut memory, &RunControl::default())
        .expect("the run");
    let wall = start.elapsed().as_secs_f64();
    let (lo, hi) = prepared.dof_per_rail_range();
    println!(
        "{label}, {:?} approach ties, dt {:e} s: {wall:8.1} s wall ({set_up:.1} s set-up), {:6.2} s a car, {:6.1} s per \
         simulated s ({:.2} s simulated); {} groups, windows of up to {} ties, {lo}-{hi} dof per rail",
        scenario.approach_ties.unwrap_or(Approach::AsSite),
        scenario.dt_s,
        wall / cars as f64,
        wall / outcome.simulated_s,
        outcome.simulated_s,
        prepared.groups(),
        prepared.window_ties(),
    );
}
