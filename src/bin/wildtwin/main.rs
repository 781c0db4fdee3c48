//! The `wildtwin` command line: parse arguments, load files, call the
//! library, print. Bad input exits with status 2.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use wildtwin::modal::{self, AttachedWheel, ModalModel, Mode};
use wildtwin::presets::InteractionCase;
use wildtwin::presets::{self, MODAL_PRESETS, ModalSubject};
use wildtwin::scenario::grammar;
use wildtwin::sim::Rider;
use wildtwin::sim::{SimError, Simulation};
use wildtwin::site::{Site, SiteError};
use wildtwin::track::{Approach, Line, Rails, Support, TieBody, Track};
use wildtwin::treads::Tread;
use wildtwin::truth::{self, GroundTruth};

mod calibrate;
mod consist_run;
mod detect;
mod export;
mod inspect;
mod sweep;

#[derive(Parser)]
#[command(
    name = "wildtwin",
    version,
    about = "Digital twin of a wayside wheel impact load detector"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Natural frequencies and mode shapes of a tie, a track, or a
    /// car-wheel-track system (Dong 1994, chapter 3).
    Modes(ModesArgs),
    /// Run a train over an instrumented site in the time domain (Dong 1994,
    /// section 2.6) and record the detector's channels beside the true
    /// wheel/rail contact forces to MCAP. Without arguments: the default
    /// train (consists/cp-test-car-loaded.toml) over the default site
    /// (sites/cp-mountain-sub.toml), recorded in recordings/.
    Simulate(Box<SimulateArgs>),
    /// Calibrate a site's load circuits statically, as a detector is before
    /// service: constant, linearity and detecting window per circuit.
    Calibrate(calibrate::CalibrateArgs),
    /// Summarise a recording: topics, message counts, time span, rates, the
    /// scenario, and every wheel's true contact force.
    Inspect(inspect::InspectArgs),
    /// Rewrite a recording as a Rerun .rrd, logged natively with a
    /// blueprint (needs the `rerun` cargo feature).
    ExportRrd(export::ExportArgs),
    /// Run the wheel impact load detector on a recording's channels alone:
    /// per-wheel average, maximum, dynamic and ratio, acceleration, crib
    /// count, coverage and alarms; optionally append them to the recording
    /// and write the host telegram.
    Detect(detect::DetectArgs),
    /// Score the detector against a recording's truth: each wheel's maximum
    /// against its true peak inside the windows and over the site, its
    /// average against its static load, every axle found, and each alarm
    /// level's missed and false alarms.
    Evaluate(detect::EvaluateArgs),
    /// Sweeps of many passes: `plan` lists the runs of a sweep file, `run`
    /// runs them on every core (or one shard of an array job) into CSV and
    /// Parquet results, `merge` joins shards. Without a file: the built-in
    /// sweeps/flats-example.toml.
    #[command(subcommand)]
    Sweep(sweep::SweepCommand),
    /// Tune the alarm rules on a sweep's results: ROC, confusion matrix and
    /// the threshold that meets a target miss rate, with an HTML report.
    Tune(sweep::TuneArgs),
    /// Write a synthetic wheel tread profile (the CSV format of
    /// consists/wheels): flats, shells, spalls, out-of-round, built-up tread.
    WheelProfile(WheelProfileArgs),
}

#[derive(clap::Args)]
struct WheelProfileArgs {
    /// haversine-flat, fresh-flat, shelled, spalled, out-of-round or built-up.
    kind: String,
    /// Wheel diameter (m); 0.9144 is the 36 in freight wheel.
    #[arg(long, default_value_t = 0.9144)]
    diameter_m: f64,
    /// Length of the flat, pit, spall or build-up (mm); defaults by kind:
    /// flats 50, shell pits 30, spall 60, build-up 40.
    #[arg(long)]
    length_mm: Option<f64>,
    /// Depth of shell pits or spall, or height of build-up (mm); defaults
    /// 0.5, 1.0 and 0.3.
    #[arg(long)]
    depth_mm: Option<f64>,
    /// Number of shell pits.
    #[arg(long, default_value_t = 4)]
    pits: usize,
    /// Harmonic orders of an out-of-round wheel, comma-separated.
    #[arg(long, default_value = "3")]
    orders: String,
    /// Radius amplitude of each order (mm), comma-separated.
    #[arg(long, default_value = "0.1")]
    amplitudes_mm: String,
    /// Seed of the random parts (pit positions, spall texture, phases).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Angle between samples (degrees).
    #[arg(long, default_value_t = 0.1)]
    step_deg: f64,
    /// Output file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// A built-in single-vehicle case instead of a train, with no recording:
    /// br-haversine, cp-loaded-flats, cp-empty-flats, steady-table-6.1,
    /// corrugation-table-7.1.
    #[arg(long, conflicts_with_all = ["site", "consist"])]
    preset: Option<String>,
    /// A site file (sites/*.toml) to run the train (or --vehicle) over
    /// (default: the built-in sites/cp-mountain-sub.toml).
    #[arg(long)]
    site: Option<PathBuf>,
    /// A consist file (consists/*.toml) to run on both rails, from a settled
    /// state, over the site's ties (88.5 km/h unless --speed-km-h; --at is
    /// the leading axle's start). Default: the built-in
    /// consists/cp-test-car-loaded.toml.
    #[arg(long, conflicts_with_all = ["vehicle", "tread", "csv", "ties", "gauges", "speed_profile"])]
    consist: Option<PathBuf>,
    /// The recording to write (default: recordings/CONSIST-on-SITE.mcap).
    #[arg(long, conflicts_with = "no_recording")]
    out: Option<PathBuf>,
    /// The ties laid beyond the site's ends: as-site (its end ties
    /// repeated) or rigid (a beam tie as its rigid half tie); default: the
    /// site file's `track.approach_ties`.
    #[arg(long, value_parser = Approach::NAMES)]
    approach_ties: Option<String>,
    /// The rails: independent (each on its own half ties, the thesis's
    /// symmetric model) or coupled (both on whole beam ties); default: the
    /// site file's `track.rails`.
    #[arg(long, value_parser = Rails::NAMES)]
    rails: Option<String>,
    /// Run the train without writing a recording.
    #[arg(long)]
    no_recording: bool,
    /// Also run the wheel impact load detector on the channels, kept in
    /// memory, and report its readings (`detector` in --json).
    #[arg(long)]
    detect: bool,
    /// The detector's configuration for --detect (TOML, as `detect --config`).
    #[arg(long, requires = "detect")]
    detector_config: Option<PathBuf>,
    /// Also write the recording as a Rerun .rrd with a blueprint (needs the
    /// `rerun` cargo feature).
    #[arg(long, conflicts_with = "no_recording")]
    rerun: Option<PathBuf>,
    /// Progress bar on stderr for runs longer than a few seconds: auto (when
    /// stderr is a terminal), always or never.
    #[arg(long, default_value = "auto", value_parser = ["auto", "always", "never"])]
    progress: String,
    /// With --site: a built-in vehicle (repeat for several): br-wheel,
    /// cp-loaded, cp-empty, table-6.1, table-7.1.
    #[arg(long, requires = "site")]
    vehicle: Vec<String>,
    /// With --site: where each vehicle's reference point starts (m along the
    /// track, tie 0 at 0; repeat in the order of --vehicle). Default: tie 4.
    #[arg(long = "at")]
    at: Vec<f64>,
    /// A tread defect, WHEEL:haversine:LENGTH_MM[:START_M],
    /// WHEEL:chord:LENGTH_MM[:START_M] or WHEEL:FILE.csv[:START_M] (a profile
    /// in the format of consists/wheels); WHEEL counts all wheels from 0,
    /// START_M is the arc position of the defect at t = 0 (repeat).
    #[arg(long)]
    tread: Vec<String>,
    /// A rail defect (repeat): dip:START_M:LENGTH_MM:DEPTH_MM (haversine),
    /// joint:X_M:D1_MM:L1_M:D2_MM:L2_MM:GAP_MM (dipped joint, eq 5.4),
    /// corrugation:START_M:LENGTH_M:WAVELENGTH_MM:PEAK_TO_PEAK_MM, or
    /// roughness:FRA_CLASS:START_M:LENGTH_M:SEED (FRA PSD, 1-30 m wavelengths).
    #[arg(long = "rail")]
    rail: Vec<String>,
    /// Time to run (s), instead of --distance-m.
    #[arg(long, conflicts_with = "distance_m")]
    duration_s: Option<f64>,
    /// Run on a moving FE window of this many ties (section 2.4.2), the site
    /// extended beyond its ends, for any --distance-m.
    #[arg(long)]
    window: Option<usize>,
    /// Time step (s).
    #[arg(long, default_value_t = 2.0e-5)]
    dt: f64,
    /// Speed (km/h), overriding the case's.
    #[arg(long)]
    speed_km_h: Option<f64>,
    /// Speed against time, T_S:KM_H,T_S:KM_H,... (piecewise linear, constant
    /// after the last point), instead of a constant speed.
    #[arg(long)]
    speed_profile: Option<String>,
    /// Distance to run (m), overriding the case's.
    #[arg(long)]
    distance_m: Option<f64>,
    /// Rail elements per tie span, overriding the site's.
    #[arg(long)]
    elements_per_span: Option<usize>,
    /// Contact model: hertz (eq 1.1), linear-hertz (eq 1.2), tunna (maximum
    /// overlap), or adaptive (the multi-point model of section 2.5).
    #[arg(long)]
    contact: Option<String>,
    /// Springs over the static contact length for --contact adaptive.
    #[arg(long, default_value_t = 20)]
    springs: usize,
    /// Record pad and ballast forces at these ties (0-based; repeat).
    #[arg(long = "tie")]
    ties: Vec<usize>,
    /// Record the rail's neutral-axis shear strain at this position along the
    /// track (m; repeat).
    #[arg(long = "gauge")]
    gauges: Vec<f64>,
    /// Write the ground-truth time histories to this CSV file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Print a JSON summary instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ModesArgs {
    /// Built-in model (default: cn-type-a-tie). One of: cn-type-a-tie, ct3-tie,
    /// ct3-tie-tbef, fig-3.9-car-wheel-track, br-track, cp-track,
    /// table-6.1-track, table-7.1-track.
    #[arg(long, conflicts_with = "site")]
    preset: Option<String>,
    /// A site file (sites/*.toml): analyse its track.
    #[arg(long)]
    site: Option<PathBuf>,
    /// With --site: attach a wheel rigidly to the rail (infinite contact
    /// stiffness), as X_M:MASS_KG, or with a sprung mass on a spring as
    /// X_M:MASS_KG:SPRUNG_KG:SPRING_N_PER_M. X is in the site's coordinates
    /// (tie 0 at 0 m). Repeat for more wheels.
    #[arg(long, requires = "site", conflicts_with = "tie", value_name = "SPEC")]
    wheel: Vec<String>,
    /// With --site: analyse the site's tie alone, free-free.
    #[arg(long, requires = "site")]
    tie: bool,
    /// With --tie: put the tie on an elastic foundation (N/m^2).
    #[arg(long, requires = "tie")]
    tie_foundation_n_per_m2: Option<f64>,
    /// Use Euler-Bernoulli beams (G = 2e13 Pa, no rotary inertia).
    #[arg(long)]
    euler: bool,
    /// How many modes to report, lowest first.
    #[arg(long, default_value_t = 20)]
    count: usize,
    /// Rail elements per tie span of a discrete track, or elements over a
    /// lone beam, overriding the model's own.
    #[arg(long)]
    elements_per_span: Option<usize>,
    /// Print a JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the mode shapes (beam deflection at every node) to this CSV file.
    #[arg(long)]
    shapes: Option<PathBuf>,
}

/// An error in what the user gave: exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct InputError(String);

fn main() -> ExitCode {
    restore_default_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Modes(args) => run_modes(&args),
        Command::Simulate(args) => run_simulate(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::ExportRrd(args) => export::run(&args),
        Command::Detect(args) => detect::run(&args),
        Command::Evaluate(args) => detect::run_evaluate(&args),
        Command::WheelProfile(args) => run_wheel_profile(&args),
        Command::Sweep(command) => sweep::run(&command),
        Command::Tune(args) => sweep::tune(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<consist_run::Interrupted>().is_some() => {
            eprintln!("{e}");
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            let input = e.downcast_ref::<SiteError>().is_some() || e.downcast_ref::<InputError>().is_some();
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

/// End quietly when stdout's reader goes away (`wildtwin sweep plan | head`),
/// as command-line tools do: Rust ignores SIGPIPE, so printing would panic.
fn restore_default_sigpipe() {
    // SAFETY: setting a signal's disposition to its default at the start of
    // main, before any thread starts, has no other effect.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn input_error(msg: impl Into<String>) -> anyhow::Error {
    InputError(msg.into()).into()
}

/// The model the arguments ask for: a description and the subject.
fn modal_subject(args: &ModesArgs) -> Result<(String, ModalSubject)> {
    if let Some(path) = &args.site {
        let site = Site::load(path)?;
        if !args.tie {
            let name = format!("{} ({})", site.name, path.display());
            let wheels = args.wheel.iter().map(|w| parse_wheel(w)).collect::<Result<_>>()?;
            return Ok((
                name,
                ModalSubject::Track {
                    site: Box::new(site),
                    wheels,
                },
            ));
        }
        let beam = match site.track.support.ties().first().map(|t| &t.tie) {
            Some(TieBody::Beam(b)) => (**b).clone(),
            _ => {
                return Err(input_error(format!(
                    "{}: --tie needs a site whose [tie] has model = \"beam\"",
                    path.display()
                )));
            }
        };
        let foundation = args.tie_foundation_n_per_m2.unwrap_or(0.0);
        if !(foundation.is_finite() && foundation >= 0.0) {
            return Err(input_error(format!(
                "--tie-foundation-n-per-m2 must be a finite number >= 0 (got {foundation})"
            )));
        }
        return Ok((
            format!("tie of {}", site.name),
            ModalSubject::Beam { beam, foundation },
        ));
    }
    let name = args.preset.as_deref().unwrap_or(MODAL_PRESETS[0]);
    match presets::modal_preset(name)? {
        Some(p) => Ok((p.description, p.subject)),
        None => Err(input_error(format!(
            "unknown preset `{name}`; the presets are: {}",
            MODAL_PRESETS.join(", ")
        ))),
    }
}

/// `X_M:MASS_KG[:SPRUNG_KG:SPRING_N_PER_M]`.
fn parse_wheel(spec: &str) -> Result<AttachedWheel> {
    let bad = |why: &str| {
        input_error(format!(
            "--wheel {spec}: {why} (expected X_M:MASS_KG[:SPRUNG_KG:SPRING_N_PER_M])"
        ))
    };
    let values = spec
        .split(':')
        .map(|v| v.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| bad("every field must be a finite number"))?;
    let positive = |v: f64, name: &str| {
        if v > 0.0 {
            Ok(v)
        } else {
            Err(bad(&format!("{name} must be > 0")))
        }
    };
    match values[..] {
        [x, m] => Ok(AttachedWheel {
            x,
            mass: positive(m, "MASS_KG")?,
            sprung: None,
        }),
        [x, m, ms, k] => Ok(AttachedWheel {
            x,
            mass: positive(m, "MASS_KG")?,
            sprung: Some((positive(ms, "SPRUNG_KG")?, positive(k, "SPRING_N_PER_M")?)),
        }),
        _ => Err(bad("give 2 or 4 fields")),
    }
}

fn run_modes(args: &ModesArgs) -> Result<()> {
    if args.count == 0 {
        return Err(input_error("--count must be at least 1"));
    }
    let (name, mut subject) = modal_subject(args)?;
    if args.euler {
        subject.use_euler();
    }
    if let Some(n) = args.elements_per_span {
        set_modal_elements(&mut subject, n)?;
    }
    let (model, track) = build(&subject)?;
    let mut pinned = None;
    let frequencies: Vec<f64> = if track.is_some() || args.shapes.is_some() {
        // a track needs every mode to find the pinned-pinned one; output is cut to --count
        let wanted = if track.is_some() { model.dof() } else { args.count };
        let mut modes = model.modes(wanted)?;
        pinned = track.as_ref().and_then(|t| modal::pinned_pinned_hz(t, &modes));
        modes.truncate(args.count);
        if let Some(path) = &args.shapes {
            write_shapes(path, &model, &modes)?;
        }
        modes.iter().map(|m| m.frequency_hz).collect()
    } else {
        model.frequencies(args.count)?
    };
    let model_name = format!("{name}, {}", subject.theory_label());
    if args.json {
        let out = serde_json::json!({
            "model": model_name,
            "dof": model.dof(),
            "frequencies_hz": frequencies,
            "pinned_pinned_hz": pinned,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_table(&model_name, model.dof(), &frequencies, pinned);
    }
    Ok(())
}

fn set_modal_elements(subject: &mut ModalSubject, n: usize) -> Result<()> {
    match subject {
        ModalSubject::Track { site, .. } => set_elements_per_span(&mut site.track, n),
        ModalSubject::Beam { .. } if n == 0 => Err(input_error("--elements-per-span must be at least 1")),
        ModalSubject::Beam { beam, .. } => {
            beam.elements = n;
            Ok(())
        }
    }
}

fn build(subject: &ModalSubject) -> Result<(ModalModel, Option<Track>)> {
    Ok(match subject {
        ModalSubject::Beam { beam, foundation } => {
            let (nodes, elements) = beam.full_mesh(*foundation);
            let end = wildtwin::assembly::EndCondition::Free; // eq 3.1
            (ModalModel::beam(nodes, elements, end, end), None)
        }
        ModalSubject::Track { site, wheels } => {
            let track = Track::build(site.track.clone());
            let model = if wheels.is_empty() {
                ModalModel::track(&track)
            } else {
                ModalModel::track_with_wheels(&track, wheels)
                    .map_err(|e| input_error(format!("--wheel: {e}")))?
            };
            (model, Some(track))
        }
    })
}

/// A frequency for display: rigid-body round-off shown as 0.
fn tidy(f: f64) -> f64 {
    if f.abs() < 0.005 { 0.0 } else { f }
}

fn print_table(model: &str, dof: usize, frequencies: &[f64], pinned: Option<f64>) {
    println!("{model}: {dof} degrees of freedom");
    println!("{:>5}  {:>12}", "mode", "frequency_hz");
    for (i, f) in frequencies.iter().enumerate() {
        let note = if f.abs() < 1e-3 * frequencies.iter().cloned().fold(0.0, f64::max) {
            "  (rigid body)"
        } else {
            ""
        };
        println!("{:>5}  {:>12.2}{note}", i + 1, tidy(*f));
    }
    if let Some(p) = pinned {
        println!("pinned-pinned rail mode: {p:.1} Hz");
    }
}

/// Mode shapes as CSV: x, then the main beam's deflection in each mode,
/// scaled to a largest magnitude of 1. Written to a temporary file first and
/// renamed, so a failure never leaves half a file.
fn write_shapes(path: &Path, model: &ModalModel, modes: &[Mode]) -> Result<()> {
    let mut text = String::from("x_m");
    for (i, m) in modes.iter().enumerate() {
        text += &format!(",mode_{}_{:.2}_hz", i + 1, tidy(m.frequency_hz));
    }
    text.push('\n');
    let line = &model.line;
    let deflection = |m: &Mode| -> Vec<f64> {
        let u: Vec<f64> = line
            .nodes
            .iter()
            .map(|&x| line.field(x, &m.shape).map_or(0.0, |f| f.displacement))
            .collect();
        let peak = u.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        u.iter()
            .map(|v| if peak > 0.0 { v / peak } else { 0.0 })
            .collect()
    };
    let columns: Vec<Vec<f64>> = modes.iter().map(deflection).collect();
    for (i, x) in line.nodes.iter().enumerate() {
        text += &format!("{x:.6}");
        for c in &columns {
            text += &format!(",{:.6}", c[i]);
        }
        text.push('\n');
    }
    write_atomically(path, &text)
}

/// The case the arguments ask for: a preset, or vehicles on a site.
fn interaction_case(args: &SimulateArgs) -> Result<InteractionCase> {
    let Some(path) = &args.site else {
        let name = args.preset.as_deref().unwrap_or(presets::INTERACTION_PRESETS[0]);
        return presets::interaction_preset(name)?.ok_or_else(|| {
            input_error(format!(
                "unknown preset `{name}`; the presets are: {}",
                presets::INTERACTION_PRESETS.join(", ")
            ))
        });
    };
    let site = Site::load(path)?;
    let ties = site.track.support.ties();
    let default_start = ties.get(4.min(ties.len().saturating_sub(1))).map_or(0.0, |t| t.x);
    if args.at.len() > args.vehicle.len() {
        return Err(input_error("more --at than --vehicle"));
    }
    let mut riders = Vec::new();
    for (i, name) in args.vehicle.iter().enumerate() {
        let (vehicle, contact) = presets::vehicle(name).ok_or_else(|| {
            input_error(format!(
                "--vehicle {name}: the vehicles are: {}",
                presets::VEHICLES.join(", ")
            ))
        })?;
        let defects = vec![Vec::new(); vehicle.wheels.len()];
        let start = args.at.get(i).copied().unwrap_or(default_start);
        riders.push(Rider {
            vehicle,
            start,
            contact,
            defects,
            rail: 0,
        });
    }
    let end = ties.len().saturating_sub(5);
    let distance = ties.get(end).map_or(1.0, |t| t.x) - default_start;
    Ok(InteractionCase {
        description: format!("{} on {}", args.vehicle.join(", "), site.name),
        track: site.track,
        riders,
        rail_defects: vec![],
        speed: 80.0 / 3.6,
        distance: distance.max(1.0),
    })
}

/// A `--tread` defect on its wheel of `case`.
fn apply_tread(spec: &str, case: &mut InteractionCase) -> Result<()> {
    let wheel = grammar::tread_wheel(spec).map_err(spec_error)?;
    let count = case.riders.iter().map(|r| r.vehicle.wheels.len()).sum::<usize>();
    let mut slots = case.riders.iter_mut().flat_map(|r| {
        let radii: Vec<f64> = r.vehicle.wheels.iter().map(|w| w.radius).collect();
        r.defects.iter_mut().zip(radii)
    });
    let (defects, radius) = slots.nth(wheel).ok_or_else(|| {
        input_error(format!(
            "--tread {spec}: there are wheels 0 to {}",
            count.saturating_sub(1)
        ))
    })?;
    defects.push(grammar::tread_defect(spec, radius).map_err(spec_error)?);
    Ok(())
}

/// A flag's spec that breaks its grammar: exit status 2.
fn spec_error(e: grammar::GrammarError) -> anyhow::Error {
    input_error(e.to_string())
}

fn run_simulate(args: &SimulateArgs) -> Result<()> {
    let single = args.preset.is_some() || !args.vehicle.is_empty();
    if !single {
        let only_single = [
            ("--tread", !args.tread.is_empty()),
            ("--tie", !args.ties.is_empty()),
            ("--gauge", !args.gauges.is_empty()),
            ("--csv", args.csv.is_some()),
            ("--speed-profile", args.speed_profile.is_some()),
        ];
        if let Some((flag, _)) = only_single.iter().find(|(_, given)| *given) {
            return Err(input_error(format!(
                "{flag} applies to a single-vehicle run: give --preset, or --site with --vehicle"
            )));
        }
        return consist_run::run(args);
    }
    if args.out.is_some() || args.no_recording || args.rerun.is_some() || args.detect {
        return Err(input_error(
            "--out, --rerun, --no-recording and --detect apply to train runs; a --preset or --vehicle run has no site channels",
        ));
    }
    let mut case = interaction_case(args)?;
    for t in &args.tread {
        apply_tread(t, &mut case)?;
    }
    for r in &args.rail {
        case.rail_defects
            .push(grammar::rail_defect(r).map_err(spec_error)?);
    }
    if let Some(t) = args.duration_s
        && !(t.is_finite() && t > 0.0)
    {
        return Err(input_error(format!(
            "--duration-s must be a finite number > 0 (got {t})"
        )));
    }
    if let Some(v) = args.speed_km_h {
        if !(v.is_finite() && v >= 0.0) {
            return Err(input_error(format!(
                "--speed-km-h must be a finite number >= 0 (got {v})"
            )));
        }
        case.speed = v / 3.6;
    }
    if let Some(d) = args.distance_m {
        if !(d.is_finite() && d > 0.0) {
            return Err(input_error(format!(
                "--distance-m must be a finite number > 0 (got {d})"
            )));
        }
        case.distance = d;
    }
    if let Some(n) = args.elements_per_span {
        set_elements_per_span(&mut case.track, n)?;
    }
    if let Some(name) = &args.contact {
        for r in &mut case.riders {
            let static_load = r.vehicle.wheels[0].static_load;
            r.contact =
                grammar::contact_model(name, &r.contact, static_load, args.springs).map_err(spec_error)?;
        }
    }
    let track = Track::build(case.track.clone());
    let ties = track.spec.support.ties().len();
    if let Some(&bad) = args.ties.iter().find(|&&t| t >= ties) {
        return Err(input_error(format!(
            "--tie {bad}: the track has ties 0 to {}",
            ties.saturating_sub(1)
        )));
    }
    let started = std::time::Instant::now();
    let built = match args.window {
        None => Simulation::new(
            track,
            case.riders.clone(),
            case.rail_defects.clone(),
            case.speed,
            args.dt,
        ),
        Some(n) => {
            let line = Line::new(case.track.clone()).filter(|_| n >= 4).ok_or_else(|| {
                input_error("--window needs a discretely supported site and at least 4 ties")
            })?;
            Simulation::on_line(
                line,
                n,
                case.riders.clone(),
                case.rail_defects.clone(),
                case.speed,
                args.dt,
            )
        }
    };
    let mut sim = built.map_err(|e| match e {
        SimError::TimeStepTooCoarse { .. } | SimError::BadSpeed(_) | SimError::Solver(_) => {
            input_error(e.to_string())
        }
        e => e.into(),
    })?;
    if let Some(text) = &args.speed_profile {
        let points = grammar::speed_profile(text).map_err(spec_error)?;
        sim.set_speed_profile(points)
            .map_err(|_| input_error(format!("--speed-profile {text}: {}", grammar::SPEED_PROFILE_RULE)))?;
    }
    let duration = if let Some(t) = args.duration_s {
        t
    } else if args.speed_profile.is_some() {
        time_to_run(&sim, case.distance)
    } else if case.speed > 0.0 {
        case.distance / case.speed
    } else {
        0.0
    };
    if !duration.is_finite() {
        return Err(input_error(
            "the speed profile stops the vehicles before they run the distance",
        ));
    }
    let steps = (duration / args.dt).ceil() as usize;
    let (from, to) = sim.track().rail_extent();
    if let Some(&bad) = args.gauges.iter().find(|&&x| !(from..=to).contains(&x)) {
        return Err(input_error(format!(
            "--gauge {bad}: the rail runs from {from} to {to} m"
        )));
    }
    let mut truth = GroundTruth::new(sim.wheel_count(), args.ties.clone(), args.gauges.clone());
    truth::run(&mut sim, steps, &mut truth)?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = &args.csv {
        write_atomically(path, &truth_csv(&truth))?;
    }
    let wheels: Vec<serde_json::Value> = truth
        .wheels
        .iter()
        .enumerate()
        .map(|(i, w)| {
            serde_json::json!({
                "id": i,
                "static_load_n": w.static_load,
                "peak_contact_n": w.peak,
                "min_contact_n": w.min,
                "peak_time_s": w.peak_time,
                "peak_x_m": w.peak_x,
                "peak_rail_shear": truth.column_peak(&format!("wheel{i}_rail_shear"), true),
                "peak_bearing_n": truth.column_peak(&format!("wheel{i}_bearing_n"), false),
                "peak_longitudinal_n": truth.column_peak(&format!("wheel{i}_longitudinal_n"), true),
                "longitudinal_work_j": sim.longitudinal_work()[i],
            })
        })
        .collect();
    let ties: Vec<serde_json::Value> = args
        .ties
        .iter()
        .map(|t| {
            serde_json::json!({
                "tie": t,
                "peak_pad_n": truth.column_peak(&format!("tie{t}_pad_n"), false),
                "peak_ballast_n": truth.column_peak(&format!("tie{t}_ballast_n"), false),
            })
        })
        .collect();
    let gauges: Vec<serde_json::Value> = args
        .gauges
        .iter()
        .enumerate()
        .map(|(g, x)| serde_json::json!({"x_m": x, "peak_shear": truth.column_peak(&format!("gauge{g}_shear"), true)}))
        .collect();
    if args.json {
        let out = serde_json::json!({
            "model": case.description,
            "wheels": wheels,
            "ties": ties,
            "gauges": gauges,
            "run": {"dof": sim.dof(), "steps": steps, "dt_s": args.dt, "wall_s": wall, "window_shifts": sim.window_shifts()},
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: {} dof, {steps} steps of {:e} s in {wall:.2} s",
            case.description,
            sim.dof(),
            args.dt
        );
        println!(
            "{:>5} {:>12} {:>12} {:>12} {:>10} {:>10}",
            "wheel", "static_kN", "peak_kN", "min_kN", "peak_t_s", "peak_x_m"
        );
        for (i, w) in truth.wheels.iter().enumerate() {
            println!(
                "{i:>5} {:>12.1} {:>12.1} {:>12.1} {:>10.5} {:>10.3}",
                w.static_load / 1e3,
                w.peak / 1e3,
                w.min / 1e3,
                w.peak_time,
                w.peak_x
            );
        }
        for g in &gauges {
            println!(
                "gauge at {} m: peak |shear strain| {:.1} microstrain",
                g["x_m"],
                g["peak_shear"].as_f64().unwrap_or(0.0) * 1e6
            );
        }
        for t in &ties {
            println!(
                "tie {}: peak pad {:.1} kN, peak ballast {:.1} kN",
                t["tie"],
                t["peak_pad_n"].as_f64().unwrap_or(0.0) / 1e3,
                t["peak_ballast_n"].as_f64().unwrap_or(0.0) / 1e3
            );
        }
    }
    Ok(())
}

/// Time for the vehicles of `sim` to run `distance` under its speed profile
/// (infinite if they stop short of it).
fn time_to_run(sim: &Simulation, distance: f64) -> f64 {
    let (mut t, mut d, dt) = (0.0, 0.0, 1e-4);
    while d < distance {
        let (v0, v1) = (sim.speed_at(t), sim.speed_at(t + dt));
        if v0 == 0.0 && v1 == 0.0 && sim.speed_at(f64::MAX) == 0.0 {
            return f64::INFINITY;
        }
        d += 0.5 * (v0 + v1) * dt;
        t += dt;
    }
    t
}

/// `--elements-per-span`: at least 1, on a discretely supported track.
fn set_elements_per_span(track: &mut wildtwin::track::TrackSpec, n: usize) -> Result<()> {
    match &mut track.support {
        Support::Discrete {
            elements_per_span, ..
        } if n > 0 => {
            *elements_per_span = n;
            Ok(())
        }
        _ => Err(input_error(
            "--elements-per-span must be at least 1, on a discretely supported track",
        )),
    }
}

fn truth_csv(truth: &GroundTruth) -> String {
    let mut text = truth.columns.join(",");
    text.push('\n');
    for row in &truth.rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        text += &cells.join(",");
        text.push('\n');
    }
    text
}

/// Write `text` to `path` whole or not at all: a failure is the user's
/// path (exit status 2).
fn write_atomically(path: &Path, text: &str) -> Result<()> {
    wildtwin::record::write_atomically(path, text.as_bytes()).map_err(|e| input_error(e.to_string()))
}

fn run_wheel_profile(args: &WheelProfileArgs) -> Result<()> {
    let positive = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(input_error(format!(
                "{what} must be a finite number > 0 (got {v})"
            )))
        }
    };
    let diameter = positive(args.diameter_m, "--diameter-m")?;
    let step = positive(args.step_deg, "--step-deg")?;
    if step > wildtwin::profile::MAX_ANGLE_GAP_DEG {
        return Err(input_error(format!(
            "--step-deg must not exceed {} degrees",
            wildtwin::profile::MAX_ANGLE_GAP_DEG
        )));
    }
    let list = |text: &str, what: &str| -> Result<Vec<f64>> {
        text.split(',')
            .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| input_error(format!("{what} `{text}`: expected comma-separated numbers")))
    };
    let params = wildtwin::treads::TreadParams {
        length_mm: args.length_mm,
        depth_mm: args.depth_mm,
        pits: Some(args.pits),
        orders: Some(list(&args.orders, "--orders")?),
        amplitudes_mm: Some(list(&args.amplitudes_mm, "--amplitudes-mm")?),
        seed: Some(args.seed),
    };
    let tread = Tread::from_kind(&args.kind, &params, diameter / 2.0).map_err(|e| match e.param {
        "kind" => input_error(e.rule),
        param => input_error(format!("--{} {}", param.replace('_', "-"), e.rule)),
    })?;
    let radius = diameter / 2.0;
    let text = wildtwin::profile::write(diameter, &tread.describe(), step, |a| tread.depth(a, radius));
    match &args.out {
        Some(path) => write_atomically(path, &text),
        None => match std::io::stdout().lock().write_all(text.as_bytes()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
            _ => Ok(()),
        },
    }
}
