//! Benchmark: time steps of the vehicle-track interaction.
//!
//! - the British Rail haversine test (Table 4.1, 1-DOF wheel, Hertz) on its
//!   21-tie track, the whole run;
//! - a 5-DOF bogie side (Table 6.1) on a moving 40-tie window of the
//!   Table 6.1 track, Hertz and adaptive contact;
//!
//! reporting steps per second, microseconds per step, freedoms,
//! nanoseconds per freedom per step, and the step against the work it
//! cannot avoid (`Simulation::solves_and_products`: the Newmark
//! right-hand side, two solves of `K_eff`, the commit) timed on the same
//! simulation. Run with
//! `cargo bench --bench interaction`; nothing is asserted.

use std::hint::black_box;
use std::time::Instant;
use wildtwin::model::contact::ContactModel;
use wildtwin::model::track::{Line, Track};
use wildtwin::scenario::presets;
use wildtwin::sim::{Rider, Simulation};

fn report(name: &str, sim: &mut Simulation, steps: usize, seconds: f64) {
    let per_step = seconds / steps as f64;
    let yardstick = solves_and_products(sim, steps.min(2000));
    println!(
        "{name:<52} {:>6} dof {:>9.0} steps/s {:>8.2} us/step {:>6.1} ns/dof/step, {:.2}x its two solves and products",
        sim.dof(),
        1.0 / per_step,
        per_step * 1e6,
        per_step * 1e9 / sim.dof() as f64,
        per_step / yardstick
    );
}

/// Seconds a step's unavoidable work takes (the mean of `n`
/// [`Simulation::solves_and_products`]).
fn solves_and_products(sim: &mut Simulation, n: usize) -> f64 {
    let start = Instant::now();
    for _ in 0..n {
        sim.solves_and_products();
    }
    black_box(sim.contact_forces());
    start.elapsed().as_secs_f64() / n as f64
}

fn time_steps(sim: &mut Simulation, steps: usize) -> f64 {
    let start = Instant::now();
    for _ in 0..steps {
        sim.step().expect("the benchmark case runs");
    }
    black_box(sim.contact_forces());
    start.elapsed().as_secs_f64()
}

fn main() {
    let dt = 2e-5;
    let case = presets::br_haversine().expect("preset");
    let steps = (case.distance / case.speed / dt) as usize;
    for _ in 0..3 {
        let mut sim = Simulation::new(
            Track::build(case.track.clone()),
            case.riders.clone(),
            case.rail_defects.clone(),
            case.speed,
            dt,
        )
        .expect("preset");
        let t = time_steps(&mut sim, steps);
        report(
            "BR haversine test, 1-DOF wheel, Hertz (Table 4.1)",
            &mut sim,
            steps,
            t,
        );
    }
    let site = presets::builtin_site("table-6-1-steady-state.toml").expect("site");
    let (vehicle, _) = presets::vehicle("table-6.1").expect("vehicle");
    for (label, contact) in [
        (
            "5-DOF bogie, 40-tie window, Hertz (Table 6.1)",
            ContactModel::Point(wildtwin::model::contact::ContactLaw::Hertz { constant: 1e11 }),
        ),
        (
            "5-DOF bogie, 40-tie window, adaptive (Table 6.1)",
            ContactModel::Adaptive {
                constant: 1e11,
                springs: 20,
            },
        ),
    ] {
        let rider = Rider {
            rail: 0,
            vehicle: vehicle.clone(),
            start: 6.0,
            contact,
            defects: vec![vec![], vec![]],
        };
        let line = Line::new(site.track.clone()).expect("discrete");
        let mut sim = Simulation::on_line(line, 40, vec![rider], vec![], 30.0, dt).expect("case");
        let steps = 20_000; // 12 m at 30 m/s, 20 window shifts
        let t = time_steps(&mut sim, steps);
        report(label, &mut sim, steps, t);
    }
}
