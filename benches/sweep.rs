//! Benchmark: throughput of the built-in example sweep
//! (sweeps/flats-example.toml), in single-wheelset defect passes per second
//! per core: a sample of its runs, one at each speed, load and flat size (12
//! of the 288), each run whole (set-up, pass, detector, evaluation, rows) on
//! one rayon thread, then the same sample on one thread per core.
//! Run with `cargo bench --bench sweep`; nothing is asserted.

use std::time::Instant;
use wildtwin::scenario::OnDisk;
use wildtwin::sweep::runner::{self, Manifest};
use wildtwin::sweep::spec::Spec;

fn main() {
    let text = std::fs::read_to_string("sweeps/flats-example.toml").expect("the example sweep");
    let spec = Spec::parse(&text, "sweeps/flats-example.toml", &OnDisk("sweeps".into())).expect("spec");
    let plan = spec.plan().expect("plan");
    // phase 0 of every flat, load and speed: every 24th run
    let sample: Vec<_> = plan.iter().filter(|r| r.index % 24 == 0).cloned().collect();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for threads in [1, cores] {
        let dir = std::env::temp_dir().join(format!("wildtwin-bench-sweep-{}-{threads}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let manifest = Manifest::of(&spec, &plan, None);
        let finished = runner::prepare(&dir, &manifest, &spec.text).expect("folder");
        let start = Instant::now();
        let summary = runner::run(
            &dir,
            &manifest,
            &sample,
            &finished,
            threads,
            false,
            &runner::SweepControl::default(),
        )
        .expect("runs");
        let wall = start.elapsed().as_secs_f64();
        let records = runner::table(&dir, &manifest).expect("table");
        let steps: usize = sample.len();
        println!(
            "{threads} thread(s): {} passes in {wall:.1} s: {:.3} passes/s, {:.3} passes/s per core ({} rows, {} failed)",
            summary.ran,
            steps as f64 / wall,
            steps as f64 / wall / threads as f64,
            records.rows.len(),
            summary.failed.len()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
