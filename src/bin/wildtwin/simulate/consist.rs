//! `wildtwin simulate [--site SITE] [--consist CONSIST]`: a whole train on
//! both rails over an instrumented site, recorded to MCAP (detector
//! channels, ground truth, scene), with a progress bar and the per-wheel
//! table. Without arguments: the default train over the default site.

use super::SimulateArgs;
use crate::{input_error, progress};
use anyhow::Result;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use wildtwin::model::wheelset::Wheelsets;
use wildtwin::record::memory::DaqMemory;
use wildtwin::record::{Output, TruthRecord};
use wildtwin::run::{self, PassOutcome, PreparedPass, RailThreads, RunControl, RunError};
use wildtwin::scenario::site::Site;
use wildtwin::scenario::{Approach, Rails, RunLength, Scenario, ScenarioError, Source, TieModel};
use wildtwin::sweep::runner::Shard;

/// The site to run on: the file given, or the default.
pub fn site_input(path: Option<&Path>) -> Result<(Source, Site)> {
    let source = match path {
        Some(p) => Source::read(p)?,
        None => Source::default_site(),
    };
    let site = Site::parse(&source.text, &source.name)?;
    Ok((source, site))
}

/// The scenario the arguments describe.
fn scenario(args: &SimulateArgs) -> Result<Scenario> {
    let read = |path: Option<&PathBuf>, default: fn() -> Source| -> Result<Source> {
        Ok(match path {
            Some(p) => Source::read(p)?,
            None => default(),
        })
    };
    let mut s = Scenario::new(
        read(args.site.as_ref(), Source::default_site)?,
        read(args.consist.as_ref(), Source::default_consist)?,
    );
    if args.detect {
        s.detector = read(args.detector_config.as_ref(), Source::default_detector)?;
    }
    if args.at.len() > 1 {
        return Err(input_error(
            "--at-m takes one position with --consist: the leading axle's",
        ));
    }
    s.start_m = args.at.first().copied();
    s.speed_km_h = args.speed_km_h.unwrap_or(s.speed_km_h);
    s.dt_s = args.dt;
    s.approach_ties = args.approach_ties.as_deref().and_then(Approach::from_name);
    s.rails = args.rails.as_deref().and_then(Rails::from_name);
    s.tie_model = args.tie_model.as_deref().and_then(TieModel::from_name);
    if let Some(w) = args.wheelsets.as_deref().and_then(Wheelsets::from_name) {
        s.wheelsets = w;
    }
    if let Some(segments) = args.segments {
        s.segments = segments;
    }
    s.cut.guard_trucks = args.guard_trucks.unwrap_or(s.cut.guard_trucks);
    s.cut.run_in_m = args.run_in_m.unwrap_or(s.cut.run_in_m);
    s.window_ties = args.window;
    s.elements_per_span = args.elements_per_span;
    s.length = match (args.distance_m, args.duration_s) {
        (Some(d), _) => RunLength::Distance(d),
        (None, Some(t)) => RunLength::Duration(t),
        (None, None) => RunLength::OverSite,
    };
    s.rail_defects = args.rail.clone();
    s.contact = args.contact.clone();
    s.springs = args.springs;
    s.max_dof = args.max_dof;
    Ok(s)
}

/// A run's error as the command line reports it: the user's inputs (exit
/// status 2) in the terms of the flags, or the run's failure.
fn run_error(e: RunError) -> anyhow::Error {
    match e {
        RunError::Scenario(ScenarioError::File(f)) => f.into(),
        RunError::Scenario(e) => input_error(e.in_flags()),
        e if e.is_input() => input_error(e.to_string()),
        e => e.into(),
    }
}

/// `--threads`: 1 runs in the caller's thread; more make rayon's pool
/// that size (a segmented pass's groups run on it) and run a whole train's
/// rails side by side.
fn threads(threads: Option<usize>) -> Result<RailThreads> {
    match threads {
        None => Ok(RailThreads::OnePerRail),
        Some(0) => Err(input_error("--threads 0: give at least 1 thread")),
        Some(1) => Ok(RailThreads::Caller),
        Some(n) => {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global()
                .map_err(|e| anyhow::anyhow!("--threads {n}: {e}"))?;
            Ok(RailThreads::OnePerRail)
        }
    }
}

/// `--truth` and `--truth-rate`: which wheels' truth the recording keeps,
/// every how many steps.
fn truth_record(args: &SimulateArgs, prepared: &PreparedPass) -> Result<TruthRecord> {
    let mut record = prepared.setup.truth;
    if args.truth.as_deref() == Some("all") {
        record.zone = None;
    }
    if let Some(rate) = args.truth_rate {
        let simulation = 1.0 / prepared.scenario.dt_s;
        if !(rate.is_finite() && rate > 0.0 && rate <= simulation * (1.0 + 1e-9)) {
            return Err(input_error(format!(
                "--truth-rate {rate}: must be a rate in Hz above 0 and at most the simulation's, {simulation} Hz \
                 (1/dt)"
            )));
        }
        record.every = (simulation / rate).round().max(1.0) as usize;
    }
    Ok(record)
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    if let Some(rrd) = &args.rerun {
        crate::export::check_available(rrd)?;
        crate::check_output(rrd)?;
    }
    let scenario = scenario(args)?;
    let out = recording_path(args, &scenario)?;
    let started = Instant::now();
    let threads = threads(args.threads)?;
    let mut prepared = run::prepare(&scenario).map_err(run_error)?;
    if let Some(dir) = &args.pieces {
        return run_shard(args, &mut prepared, dir, threads);
    }
    prepared.setup.truth = truth_record(args, &prepared)?;
    for warning in prepared.coarse_settings() {
        eprintln!("warning: {warning}");
    }
    if out.is_some() && args.out.is_none() {
        std::fs::create_dir_all(DEFAULT_FOLDER)
            .map_err(|e| input_error(format!("{DEFAULT_FOLDER}: cannot make the folder: {e}")))?;
    }
    // from here Ctrl-C, and the TERM, HUP and QUIT that timeout, systemd,
    // Slurm and Kubernetes send, ask the run to stop at its next stretch and
    // finish the recording, never leaving a partial file
    let control = RunControl::new(threads);
    let signal = crate::stop_on_signals(&control.interrupt)?;
    let mut memory = args.detect.then(DaqMemory::default);
    let finished = AtomicBool::new(false);
    let result = std::thread::scope(|scope| {
        if let Some(always) = progress::mode(&args.progress) {
            let total = prepared.progress_total();
            let (distance, simulated) = (prepared.pass.distance, prepared.steps as f64 * scenario.dt_s);
            let bar = progress::Bar {
                done: &control.progress,
                finished: &finished,
                total,
                what: move |n: usize, seconds: f64| {
                    let fraction = n as f64 / total as f64;
                    format!(
                        "{:6.2}/{distance:.2} m simulated, {}",
                        fraction * distance,
                        progress::wall_per_simulated(seconds, fraction * simulated)
                    )
                },
            };
            scope.spawn(move || bar.draw(always));
        }
        let r = match &args.from_pieces {
            Some(dir) => prepared.record_from_pieces(dir, out.as_deref(), &mut memory, &control),
            None => prepared.record(out.as_deref(), &mut memory, &control),
        };
        finished.store(true, Ordering::Relaxed);
        r
    });
    let (outcome, written) = result.map_err(run_error)?;
    if let (Some(rrd), Some(mcap)) = (&args.rerun, &written) {
        crate::export::export_file(mcap, rrd)?;
    }
    let detected = match &memory {
        Some(memory) => {
            let input = prepared.detector_input(memory);
            let report = detector::detect(&input, &prepared.parsed.detector)
                .map_err(|e| input_error(format!("{}: --detect: {e}", scenario.site.name)))?;
            Some(report)
        }
        None => None,
    };
    let run = RunFacts {
        outcome: &outcome,
        wall: started.elapsed().as_secs_f64(),
        recording: written.as_deref(),
        detected: detected.as_ref(),
    };
    report(args, &prepared, &run)?;
    if outcome.interrupted {
        return Err(crate::Interrupted {
            signal: signal.load(Ordering::Relaxed) as i32,
            done: format!(
                "{:.3} s simulated{}",
                outcome.simulated_s,
                if written.is_some() {
                    "; the recording holds what was simulated"
                } else {
                    ""
                }
            ),
        }
        .into());
    }
    Ok(())
}

/// `--pieces DIR`: run this process's shard of the segmented pass's
/// groups into `dir`, and say what it did.
fn run_shard(
    args: &SimulateArgs,
    prepared: &mut PreparedPass,
    dir: &Path,
    threads: RailThreads,
) -> Result<()> {
    let shard = match &args.shard {
        Some(text) => Shard::parse(text).map_err(|e| input_error(e.to_string()))?,
        None => Shard::from_env(|v| std::env::var(v).ok())
            .map_err(|e| input_error(e.to_string()))?
            .unwrap_or(Shard::ALL),
    };
    std::fs::create_dir_all(dir)
        .map_err(|e| input_error(format!("--pieces {}: cannot make the folder: {e}", dir.display())))?;
    let control = RunControl::new(threads);
    let signal = crate::stop_on_signals(&control.interrupt)?;
    let started = Instant::now();
    let outcome = prepared
        .run_shard((shard.index, shard.count), dir, &control)
        .map_err(run_error)?;
    let wall = started.elapsed().as_secs_f64();
    if args.json {
        crate::print_json(&serde_json::json!({
            "shard": shard.to_string(),
            "pieces": dir,
            "groups": outcome.groups,
            "ran": outcome.ran,
            "kept": outcome.kept,
            "interrupted": outcome.interrupted,
            "wall_s": wall,
        }))?;
    } else {
        say!(
            "shard {shard}: {} groups, {} run now, {} kept from before, in {wall:.1} s; pieces in {}",
            outcome.groups,
            outcome.ran,
            outcome.kept,
            dir.display()
        );
    }
    if outcome.interrupted {
        return Err(crate::Interrupted {
            signal: signal.load(Ordering::Relaxed) as i32,
            done: format!(
                "{} of the shard's {} groups stored; run the shard again to finish it",
                outcome.ran + outcome.kept,
                outcome.groups
            ),
        }
        .into());
    }
    Ok(())
}

/// The folder of the default recording, made when missing.
const DEFAULT_FOLDER: &str = "recordings";

/// Where the recording goes: `--out`, or `recordings/CONSIST-on-SITE.mcap`;
/// none with `--no-recording`. Checked before any work
/// ([`wildtwin::record::Output`]): a path that cannot be written is refused,
/// and a `.partial` a killed run left is reported (it is replaced).
fn recording_path(args: &SimulateArgs, scenario: &Scenario) -> Result<Option<PathBuf>> {
    if args.no_recording {
        return Ok(None);
    }
    let path = match &args.out {
        Some(p) => p.clone(),
        None => Path::new(DEFAULT_FOLDER).join(format!(
            "{}-on-{}.mcap",
            scenario.consist.stem, scenario.site.stem
        )),
    };
    let folder_to_make = args.out.is_none() && !Path::new(DEFAULT_FOLDER).exists();
    if !folder_to_make {
        let output = Output::check(&path).map_err(|e| input_error(format!("--out {e}")))?;
        if output.stale_partial() {
            eprintln!(
                "note: {} is left from a run that did not finish; it is replaced",
                output.partial().display()
            );
        }
    }
    Ok(Some(path))
}

/// What the run did, for the report.
struct RunFacts<'a> {
    outcome: &'a PassOutcome,
    wall: f64,
    recording: Option<&'a Path>,
    detected: Option<&'a detector::Report>,
}

/// The per-wheel table, or the JSON summary.
fn report(args: &SimulateArgs, prepared: &PreparedPass, run: &RunFacts) -> Result<()> {
    if args.json {
        return crate::print_json(&summary_json(prepared, run));
    }
    let rows = prepared.wheel_results(run.outcome);
    let train = &prepared.parsed.train;
    let pass = &prepared.pass;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} on {}: {}, {}, {:.1} km/h, both rails ({}); {} dof per rail in {}",
        train.name,
        prepared.parsed.site.name,
        crate::plural(train.cars.len(), "car"),
        crate::plural(train.axles(), "axle"),
        prepared.start_speed() * 3.6,
        prepared.parsed.line.site.rails.name(),
        range_text(prepared.dof_per_rail_range()),
        match prepared.groups() {
            1 => format!("a {}-tie window", prepared.window_ties()),
            n => format!(
                "{n} groups of cars, each in a window of up to {} ties",
                prepared.window_ties()
            ),
        }
    );
    let simulated = run.outcome.simulated_s;
    let _ = write!(
        out,
        "{} steps of {:e} s ({simulated:.3} s, {:.1} m) in {:.1} s wall: {}",
        run.outcome.steps,
        prepared.scenario.dt_s,
        prepared.distance_run(),
        run.wall,
        progress::wall_per_simulated(run.wall, simulated)
    );
    if run.outcome.interrupted {
        let _ = write!(
            out,
            "; interrupted, of {} steps ({:.1} m) planned",
            run.outcome.planned_steps, pass.distance
        );
    }
    out.push('\n');
    let _ = writeln!(
        out,
        "{:>4} {:>5} {:>4} {:>5} {:>10} {:>10} {:>10} {:>8} {:>10} {:>12} {:>10}  tread",
        "car",
        "truck",
        "axle",
        "side",
        "static_kN",
        "peak_kN",
        "min_kN",
        "ratio",
        "peak_x_m",
        "site_peak_kN",
        "site_ratio"
    );
    for w in &rows {
        let e = &w.extremes;
        let _ = writeln!(
            out,
            "{:>4} {:>5} {:>4} {:>5} {:>10.1} {:>10.1} {:>10.1} {:>8.2} {:>10.3} {:>12.1} {:>10.2}  {}",
            w.id.car,
            w.id.truck,
            w.id.axle,
            w.id.side.name(),
            e.static_load / 1e3,
            e.peak / 1e3,
            e.min / 1e3,
            e.peak / e.static_load,
            e.peak_x,
            e.site_peak / 1e3,
            e.site_peak / e.static_load,
            w.tread
        );
    }
    out.push_str(
        "peak, min, ratio, peak_x: over the whole run, run-in included; site_peak, site_ratio: on the \
         instrumented stretch (first gauge to last) alone, the truth `evaluate` labels alarms by \
         (NaN: the wheel never reached it)\n",
    );
    if let Some(c) = prepared.calibration.first() {
        let _ = writeln!(
            out,
            "{} calibrated: constant {:.4e} N/strain, detecting window {:.0} mm (circuit {} {})",
            crate::plural(prepared.calibration.len(), "load circuit"),
            c.constant,
            c.window * 1e3,
            c.side.name(),
            c.name
        );
    }
    if let Some(report) = run.detected {
        out.push_str("the detector, on the channels in memory:\n");
        out.push_str(&crate::detect::table(report));
    }
    if let Some(path) = run.recording {
        let path = crate::shell_word(&path.display().to_string());
        let _ = writeln!(out, "recording: {path}");
        if let Some(rrd) = &args.rerun {
            let _ = writeln!(out, "  Rerun .rrd with a blueprint: {}", rrd.display());
        }
        let _ = writeln!(
            out,
            "  Foxglove: open https://app.foxglove.dev, \"Open local file\", choose it; \
             import the layout foxglove/wildtwin-layout.json"
        );
        let _ = writeln!(out, "  Rerun:    rerun {path}   (pip install rerun-sdk==0.41.0)");
        let _ = writeln!(out, "  summary:  {} inspect {path}", crate::own_command());
    }
    crate::print_text(&out)
}

/// The JSON summary: the keys of earlier releases kept, new ones beside them.
fn summary_json(prepared: &PreparedPass, run: &RunFacts) -> serde_json::Value {
    let rows = prepared.wheel_results(run.outcome);
    let train = &prepared.parsed.train;
    let pass = &prepared.pass;
    let simulated = run.outcome.simulated_s;
    let (dof_min, dof_max) = prepared.dof_per_rail_range();
    let wheels: Vec<serde_json::Value> = rows
        .iter()
        .map(|w| {
            let e = &w.extremes;
            serde_json::json!({
                "car": w.id.car,
                "truck": w.id.truck,
                "axle": w.id.axle,
                "side": w.id.side.name(),
                "tread": w.tread,
                "static_load_n": e.static_load,
                "peak_contact_n": e.peak,
                "min_contact_n": e.min,
                "peak_time_s": e.peak_time,
                "peak_x_m": e.peak_x,
                "site_peak_contact_n": e.site_peak,
                "site_peak_time_s": e.site_peak_time,
                "site_peak_x_m": e.site_peak_x,
                "start_x_m": w.start_x,
                "longitudinal_work_j": w.longitudinal_work,
            })
        })
        .collect();
    serde_json::json!({
        "model": format!("{} on {}", train.name, prepared.parsed.site.name),
        "consist": train.name,
        "cars": train.cars.len(),
        "axles": train.axles(),
        "speed_m_s": prepared.start_speed(),
        "wheels": wheels,
        "recording": run.recording.map(|p| p.display().to_string()),
        "detector": run.detected,
        "settings": prepared.settings(),
        "warnings": prepared.coarse_settings(),
        "run": {
            "rails": prepared.parsed.line.site.rails.name(),
            "tie_model": prepared.parsed.line.site.tie_model.name(),
            "dof_per_rail": prepared.dof_per_rail(),
            "dof_per_rail_min": dof_min,
            "dof_per_rail_max": dof_max,
            "window_ties": prepared.window_ties(),
            "groups": prepared.groups(),
            "steps": run.outcome.steps,
            "planned_steps": run.outcome.planned_steps,
            "interrupted": run.outcome.interrupted,
            "dt_s": prepared.scenario.dt_s,
            "distance_m": prepared.distance_run(),
            "planned_distance_m": pass.distance,
            "simulated_s": simulated,
            "wall_s": run.wall,
            "wall_per_simulated": run.wall / simulated.max(1e-12),
            "window_shifts": prepared.window_shifts(),
            "vectors": wildtwin::numerics::vectors::in_use().name(),
        },
    })
}

/// `lo-hi`, or one number when they agree.
fn range_text((lo, hi): (usize, usize)) -> String {
    if lo == hi {
        lo.to_string()
    } else {
        format!("{lo}-{hi}")
    }
}
