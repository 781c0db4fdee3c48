//! `wildtwin simulate [--site SITE] [--consist CONSIST]`: a whole train on
//! both rails over an instrumented site, recorded to MCAP (detector
//! channels, ground truth, scene), with a progress bar and the per-wheel
//! table. Without arguments: the default train over the default site.

use super::{SimulateArgs, contact_model, input_error, rail_defect};
use anyhow::Result;
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use wildtwin::calibration::{self, CircuitCalibration, StaticTrack};
use wildtwin::presets;
use wildtwin::record::memory::{DaqMemory, detector_recording};
use wildtwin::record::pass::{self as pass_run, PassError, tread_label};
use wildtwin::record::{InputFile, Recorder};
use wildtwin::sim::SimError;
use wildtwin::site::Site;
use wildtwin::track::{Approach, Line, Rails};
use wildtwin::train::{self, Pass, Train, TrainError, TrainRun};
use wildtwin::truth::WheelExtremes;

/// The speed of a consist run unless given: 88.5 km/h (55 mph), the CP
/// tests' (section 4.5).
const DEFAULT_SPEED_KM_H: f64 = 88.5;

/// Runs expected to take longer than this show a progress bar.
const PROGRESS_AFTER: Duration = Duration::from_secs(2);

/// An input file: its name for messages, its text, and the directory its
/// relative paths start from.
pub struct Input {
    name: String,
    stem: String,
    text: String,
    dir: PathBuf,
}

impl Input {
    pub fn name(&self) -> &str {
        &self.name
    }

    fn file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| wildtwin::site::FileError::Read {
            file: path.display().to_string(),
            source,
        })?;
        Ok(Self {
            name: path.display().to_string(),
            stem: stem(path),
            text,
            dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        })
    }

    /// The file as a recording's attachment `KIND/STEM.toml`.
    fn attachment(&self, kind: &str) -> InputFile {
        InputFile {
            name: format!("{kind}/{}.toml", self.stem),
            data: self.text.clone().into_bytes(),
        }
    }

    fn built_in(folder: &str, (file, text): (&str, &str)) -> Self {
        Self {
            name: format!("{folder}/{file} (built in)"),
            stem: stem(Path::new(file)),
            text: text.to_string(),
            dir: PathBuf::from(folder),
        }
    }
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or("run".into(), |s| s.to_string_lossy().into_owned())
}

/// The site to run on: the file given, or the default.
pub fn site_input(path: Option<&Path>) -> Result<(Input, Site)> {
    let input = match path {
        Some(p) => Input::file(p)?,
        None => {
            let text =
                presets::builtin_site_text(presets::DEFAULT_SITE).expect("the default site is built in");
            Input::built_in("sites", (presets::DEFAULT_SITE, text))
        }
    };
    let site = Site::parse(&input.text, &input.name)?;
    Ok((input, site))
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    if let Some(rrd) = &args.rerun {
        super::export::check_available(rrd)?;
    }
    let (site_in, site) = site_input(args.site.as_deref())?;
    let consist_in = match &args.consist {
        Some(p) => Input::file(p)?,
        None => Input::built_in("consists", presets::DEFAULT_CONSIST),
    };
    let mut train = wildtwin::consist::parse(&consist_in.text, &consist_in.name, &consist_in.dir)?;
    if let Some(name) = &args.contact {
        train.contact = contact_model(name, &train.contact, 0.0, args.springs)?;
    }
    let mut track = site.track.clone();
    if let Some(n) = args.elements_per_span {
        super::set_elements_per_span(&mut track, n)?;
    }
    if let Some(rails) = args.rails.as_deref().and_then(Rails::from_name) {
        track.rails = rails;
    }
    let approach = args
        .approach_ties
        .as_deref()
        .and_then(Approach::from_name)
        .unwrap_or(site.approach);
    let line = Line::new(track)
        .ok_or_else(|| {
            input_error(format!(
                "{}: a consist runs on discrete ties; this site is continuously supported",
                site_in.name
            ))
        })?
        .with_approach(approach);
    let speed = args.speed_km_h.unwrap_or(DEFAULT_SPEED_KM_H);
    if !(speed.is_finite() && speed > 0.0) {
        return Err(input_error(format!(
            "--speed-km-h must be a finite number > 0 (got {speed})"
        )));
    }
    let speed = speed / 3.6;
    if args.at.len() > 1 {
        return Err(input_error(
            "--at takes one position with --consist: the leading axle's",
        ));
    }
    let distance = match (args.distance_m, args.duration_s) {
        (Some(d), _) if !(d.is_finite() && d > 0.0) => {
            return Err(input_error(format!(
                "--distance-m must be a finite number > 0 (got {d})"
            )));
        }
        (Some(d), _) => Some(d),
        (None, Some(t)) if !(t.is_finite() && t > 0.0) => {
            return Err(input_error(format!(
                "--duration-s must be a finite number > 0 (got {t})"
            )));
        }
        (None, Some(t)) => Some(t * speed),
        (None, None) => None,
    };
    let pass = Pass::over_site(&train, &line, args.at.first().copied(), distance, args.window)
        .map_err(|e| input_error(format!("{}: {e}", consist_in.name)))?;
    let rail_defects = args
        .rail
        .iter()
        .map(|r| rail_defect(r))
        .collect::<Result<Vec<_>>>()?;
    let steps = (pass.distance / speed / args.dt).ceil() as usize;
    let out = recording_path(args, &consist_in, &site_in)?;
    // from here Ctrl-C asks the run to stop at its next stretch and finish
    // the recording, never leaving a partial file
    let interrupt = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&interrupt))?;
    let started = Instant::now();
    let mut statics = StaticTrack::for_instruments(&line, &site.instruments)?;
    let calibration = calibration::calibrate(&mut statics, &site.instruments)?;
    let mut observers = pass_run::observers(&site, &line, &mut statics, args.dt).map_err(|e| match e {
        PassError::Rate(e) => input_error(format!("{}: key `chain.sample_rate_hz`: {e}", site_in.name)),
        e => e.into(),
    })?;
    let mut rails = pass
        .build(&train, &line, &rail_defects, speed, args.dt)
        .map_err(|e| match e {
            TrainError::Sim {
                source: SimError::TimeStepTooCoarse { .. } | SimError::Solver(_),
                ..
            }
            | TrainError::Vehicle { .. } => input_error(format!("{}: {e}", consist_in.name)),
            e => e.into(),
        })?;
    let detector_config = match args.detect {
        true => Some(super::detect::config(args.detector_config.as_deref())?),
        false => None,
    };
    let scenario: BTreeMap<String, String> = [
        ("site_file", site_in.name.clone()),
        ("consist_file", consist_in.name.clone()),
        ("speed_m_s", speed.to_string()),
        ("dt_s", args.dt.to_string()),
        ("rails", line.site.rails.name().to_string()),
        ("approach_ties", line.approach.name().to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let inputs = vec![site_in.attachment("site"), consist_in.attachment("consist")];
    let setup = pass_run::setup(&site, &line, &train, &rails.rails, &calibration, scenario, inputs);
    let mut memory = args.detect.then(DaqMemory::default);
    let mut recorder = match &out {
        Some(path) => Some(Recorder::create(path, setup.clone()).map_err(|e| input_error(e.to_string()))?),
        None => None,
    };
    let rate = site.instruments.chain.sample_rate;
    let done = AtomicUsize::new(0);
    let finished = AtomicBool::new(false);
    let result = std::thread::scope(|scope| {
        if let Some(always) = show_progress(args) {
            let (done, finished) = (&done, &finished);
            let total = steps * rails.rails.len();
            scope.spawn(move || progress_bar(done, finished, total, pass.distance, args.dt, steps, always));
        }
        let r = pass_run::run(
            &mut rails,
            &mut observers,
            steps,
            args.dt,
            &mut (&mut recorder, &mut memory),
            &interrupt,
            &done,
            pass_run::RailThreads::OnePerRail,
        );
        finished.store(true, Ordering::Relaxed);
        r
    });
    let done_steps = match result {
        Ok(n) => n,
        Err(e) => {
            if let Some(r) = recorder {
                r.abandon();
            }
            return Err(e.into());
        }
    };
    let interrupted = done_steps < steps;
    let extremes: Vec<Vec<WheelExtremes>> = observers.iter().map(|(_, t)| t.extremes.clone()).collect();
    let end = done_steps as f64 * args.dt;
    let written = match recorder {
        Some(r) => Some(r.finish(&extremes, end, rate, interrupted)?),
        None => None,
    };
    if let (Some(rrd), Some(mcap)) = (&args.rerun, &written) {
        super::export::export_file(mcap, rrd)?;
    }
    let detected = match (&detector_config, &memory) {
        (Some(config), Some(memory)) => {
            let input = detector_recording(&setup, memory);
            let report = detector::detect(&input, config)
                .map_err(|e| input_error(format!("{}: --detect: {e}", site_in.name)))?;
            Some(report)
        }
        _ => None,
    };
    let wall = started.elapsed().as_secs_f64();
    let run = RunFacts {
        site: &site.name,
        pass: &pass,
        steps: done_steps,
        wall,
        recording: written.as_deref(),
        calibration: &calibration,
        detected: detected.as_ref(),
    };
    report(args, &train, &rails, &extremes, &run)?;
    if interrupted {
        return Err(Interrupted(end).into());
    }
    Ok(())
}

/// A run stopped by Ctrl-C: exit status 130, after the report.
#[derive(Debug, thiserror::Error)]
#[error("interrupted after {0:.3} s simulated; the recording holds what was simulated")]
pub struct Interrupted(f64);

/// Where the recording goes: `--out`, or `recordings/CONSIST-on-SITE.mcap`
/// (the folder made if missing); none with `--no-recording`.
fn recording_path(args: &SimulateArgs, consist: &Input, site: &Input) -> Result<Option<PathBuf>> {
    if args.no_recording {
        return Ok(None);
    }
    let path = match &args.out {
        Some(p) => p.clone(),
        None => {
            let dir = PathBuf::from("recordings");
            std::fs::create_dir_all(&dir)
                .map_err(|e| input_error(format!("{}: cannot make the folder: {e}", dir.display())))?;
            dir.join(format!("{}-on-{}.mcap", consist.stem, site.stem))
        }
    };
    if path.is_dir() {
        return Err(input_error(format!(
            "--out {}: is a folder; give a file name",
            path.display()
        )));
    }
    Ok(Some(path))
}

/// Whether to draw the progress bar, and whether at once (`always`) or
/// after [`PROGRESS_AFTER`].
fn show_progress(args: &SimulateArgs) -> Option<bool> {
    match args.progress.as_str() {
        "always" => Some(true),
        "never" => None,
        _ => std::io::stderr().is_terminal().then_some(false),
    }
}

/// Redraw a progress line on stderr about four times a second: simulated
/// distance, simulation speed against real time, time left. Shown once the
/// run has taken [`PROGRESS_AFTER`] (at once with `always`).
fn progress_bar(
    done: &AtomicUsize,
    finished: &AtomicBool,
    total: usize,
    distance: f64,
    dt: f64,
    steps: usize,
    always: bool,
) {
    let start = Instant::now();
    let mut shown = false;
    let mut stderr = std::io::stderr();
    loop {
        let over = finished.load(Ordering::Relaxed);
        let elapsed = start.elapsed();
        if (always || elapsed >= PROGRESS_AFTER) && total > 0 {
            let fraction = done.load(Ordering::Relaxed) as f64 / total as f64;
            let simulated = fraction * steps as f64 * dt;
            let rate = simulated / elapsed.as_secs_f64().max(1e-9);
            let left = if fraction > 0.0 {
                elapsed.as_secs_f64() * (1.0 - fraction) / fraction
            } else {
                f64::NAN
            };
            let width = 30;
            let filled = ((fraction * width as f64) as usize).min(width);
            let _ = write!(
                stderr,
                "\r[{}{}] {:6.2}/{:.2} m simulated, {:.3}x real time, {} left ",
                "#".repeat(filled),
                ".".repeat(width - filled),
                fraction * distance,
                distance,
                rate,
                clock(left)
            );
            shown = true;
        }
        if over {
            if shown {
                let _ = writeln!(stderr);
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// Seconds as `1m05s`, or `?` when unknown.
pub fn clock(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.round() as u64;
    format!("{}m{:02}s", s / 60, s % 60)
}

/// What the run did, for the report.
struct RunFacts<'a> {
    site: &'a str,
    pass: &'a Pass,
    steps: usize,
    wall: f64,
    recording: Option<&'a Path>,
    calibration: &'a [CircuitCalibration],
    detected: Option<&'a detector::Report>,
}

/// The per-wheel table, or the JSON summary.
fn report(
    args: &SimulateArgs,
    train: &Train,
    rails: &TrainRun,
    extremes: &[Vec<WheelExtremes>],
    run: &RunFacts,
) -> Result<()> {
    let mut rows = Vec::new();
    for (r, (rail, ext)) in rails.rails.iter().zip(extremes).enumerate() {
        let work = rails.view(r).longitudinal_work().to_vec();
        for (w, (placed, e)) in rail.wheels.iter().zip(ext).enumerate() {
            rows.push((placed, e, work[w]));
        }
    }
    let first = &rails.sims[0];
    let model = first.track().spec.rails;
    let dof_per_rail = first.dof() / first.track().rails.len();
    rows.sort_by_key(|(p, _, _)| p.id);
    let tread = |id: &train::WheelId| tread_label(train, id);
    let simulated = run.steps as f64 * args.dt;
    let site = run.site;
    if args.json {
        let wheels: Vec<serde_json::Value> = rows
            .iter()
            .map(|(p, e, work)| {
                serde_json::json!({
                    "car": p.id.car,
                    "truck": p.id.truck,
                    "axle": p.id.axle,
                    "side": p.id.side.name(),
                    "tread": tread(&p.id),
                    "static_load_n": e.static_load,
                    "peak_contact_n": e.peak,
                    "min_contact_n": e.min,
                    "peak_time_s": e.peak_time,
                    "peak_x_m": e.peak_x,
                    "start_x_m": p.x,
                    "longitudinal_work_j": work,
                })
            })
            .collect();
        let out = serde_json::json!({
            "model": format!("{} on {site}", train.name),
            "consist": train.name,
            "cars": train.cars.len(),
            "axles": train.axles(),
            "speed_m_s": first.speed_at(0.0),
            "wheels": wheels,
            "recording": run.recording.map(|p| p.display().to_string()),
            "detector": run.detected,
            "run": {
                "rails": model.name(),
                "dof_per_rail": dof_per_rail,
                "window_ties": run.pass.window_ties,
                "steps": run.steps,
                "dt_s": args.dt,
                "distance_m": run.pass.distance,
                "simulated_s": simulated,
                "wall_s": run.wall,
                "wall_per_simulated": run.wall / simulated.max(1e-12),
                "window_shifts": first.window_shifts(),
            },
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} on {site}: {} cars, {} axles, {:.1} km/h, both rails ({}); {dof_per_rail} dof per rail in a {}-tie window",
        train.name,
        train.cars.len(),
        train.axles(),
        first.speed_at(0.0) * 3.6,
        model.name(),
        run.pass.window_ties
    );
    println!(
        "{} steps of {:e} s ({:.3} s, {:.1} m) in {:.1} s wall: {:.1}x real time",
        run.steps,
        args.dt,
        simulated,
        run.pass.distance,
        run.wall,
        run.wall / simulated.max(1e-12)
    );
    println!(
        "{:>4} {:>5} {:>4} {:>5} {:>10} {:>10} {:>10} {:>8} {:>10}  tread",
        "car", "truck", "axle", "side", "static_kN", "peak_kN", "min_kN", "ratio", "peak_x_m"
    );
    for (p, e, _) in &rows {
        println!(
            "{:>4} {:>5} {:>4} {:>5} {:>10.1} {:>10.1} {:>10.1} {:>8.2} {:>10.3}  {}",
            p.id.car,
            p.id.truck,
            p.id.axle,
            p.id.side.name(),
            e.static_load / 1e3,
            e.peak / 1e3,
            e.min / 1e3,
            e.peak / e.static_load,
            e.peak_x,
            tread(&p.id)
        );
    }
    if let Some(c) = run.calibration.first() {
        println!(
            "{} load circuits calibrated: constant {:.4e} N/strain, detecting window {:.0} mm (circuit {} {})",
            run.calibration.len(),
            c.constant,
            c.window * 1e3,
            c.side.name(),
            c.name
        );
    }
    if let Some(report) = run.detected {
        println!("the detector, on the channels in memory:");
        print!("{}", super::detect::table(report));
    }
    if let Some(path) = run.recording {
        println!("recording: {}", path.display());
        if let Some(rrd) = &args.rerun {
            println!("  Rerun .rrd with a blueprint: {}", rrd.display());
        }
        println!("  Foxglove: open https://app.foxglove.dev, then \"Open local file\" and choose it");
        println!("  Rerun:    rerun {}   (pip install rerun-sdk)", path.display());
        println!("  summary:  wildtwin inspect {}", path.display());
    }
    Ok(())
}
