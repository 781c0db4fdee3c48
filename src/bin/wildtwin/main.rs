//! The `wildtwin` command line: parse arguments, load files, call the
//! library, print. Bad input exits with status 2.

use anyhow::Result;
use clap::{Parser, Subcommand};
use signals::{Interrupted, stop_on_signals};
use std::path::Path;
use std::process::ExitCode;
use terminal::{own_command, plural, print_json, print_text, shell_word};
use wildtwin::numerics::vectors::{self, Vectors};
use wildtwin::scenario::site::SiteError;

#[macro_use]
mod terminal;
mod calibrate;
mod detect;
mod export;
mod fit_site;
mod inspect;
mod modes;
mod progress;
mod receptance;
mod signals;
mod simulate;
mod sweep;
mod wheel_profile;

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
    Modes(modes::ModesArgs),
    /// Run a train over an instrumented site in the time domain (Dong 1994,
    /// section 2.6) and record the detector's channels beside the true
    /// wheel/rail contact forces to MCAP. Without arguments: the default
    /// train (consists/cp-test-car-loaded.toml) over the default site
    /// (sites/cp-mountain-sub.toml), recorded in recordings/.
    Simulate(Box<simulate::SimulateArgs>),
    /// Calibrate a site's load circuits statically, as a detector is before
    /// service: constant, linearity and detecting window per circuit.
    Calibrate(calibrate::CalibrateArgs),
    /// Summarise a recording: topics, message counts, time span, rates, the
    /// scenario, and every wheel's true contact force.
    Inspect(inspect::InspectArgs),
    /// The rail's point or transfer receptance of a site's track, as a
    /// hammer test measures it (direct frequency response with the track's
    /// own damping): magnitude, phase and peaks, 20 Hz to 3 kHz.
    Receptance(receptance::ReceptanceArgs),
    /// Fit a site's pad, ballast and tie parameters to a measured point
    /// receptance (a hammer test) by least squares on log magnitude, and
    /// write the fitted site file with their uncertainty.
    FitSite(fit_site::FitSiteArgs),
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
    WheelProfile(wheel_profile::WheelProfileArgs),
}

/// An error in what the user gave: exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct InputError(String);

fn main() -> ExitCode {
    restore_default_sigpipe();
    keep_freed_memory();
    let cli = Cli::parse();
    let result = choose_vectors().and_then(|()| match cli.command {
        Command::Modes(args) => modes::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Receptance(args) => receptance::run(&args),
        Command::FitSite(args) => fit_site::run(&args),
        Command::ExportRrd(args) => export::run(&args),
        Command::Detect(args) => detect::run(&args),
        Command::Evaluate(args) => detect::run_evaluate(&args),
        Command::WheelProfile(args) => wheel_profile::run(&args),
        Command::Sweep(command) => sweep::run(&command),
        Command::Tune(args) => sweep::tune(&args),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => {
            eprintln!("{e}");
            let signal = e.downcast_ref::<Interrupted>().map_or(libc::SIGINT, |i| i.signal);
            ExitCode::from(128 + signal as u8)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            let input = e.downcast_ref::<SiteError>().is_some() || e.downcast_ref::<InputError>().is_some();
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

/// Keep 16 MiB of the heap's freed top mapped, rather than handing it
/// back to the system at once: a window's shift frees its old matrices and
/// assembles new ones of the same sizes, and with glibc's default padding
/// every shift faulted the pages of its assembly in anew, about 50,000
/// faults in the default job (9,000 with the padding). Only for glibc,
/// whose `mallopt` this is.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets a parameter of glibc's allocator; called
    // first thing in main, before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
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

/// The vectors the kernels run on, as `WILDTWIN_VECTORS` names them
/// ([`wildtwin::numerics::vectors`]); unset, the widest the processor has.
fn choose_vectors() -> Result<()> {
    const VARIABLE: &str = "WILDTWIN_VECTORS";
    let Some(name) = std::env::var_os(VARIABLE) else {
        return Ok(());
    };
    let name = name.to_string_lossy();
    let names: Vec<&str> = Vectors::ALL.iter().map(|v| v.name()).collect();
    let vectors = Vectors::from_name(&name)
        .ok_or_else(|| input_error(format!("{VARIABLE}={name}: expected one of {}", names.join(", "))))?;
    vectors::choose(vectors).map_err(|e| input_error(format!("{VARIABLE}={name}: {e}")))
}

fn input_error(msg: impl Into<String>) -> anyhow::Error {
    InputError(msg.into()).into()
}

/// Write `bytes` to `path` whole or not at all ([`wildtwin::record::Output`]):
/// a failure is the user's path (exit status 2).
fn write_atomically(path: &Path, bytes: impl AsRef<[u8]>) -> Result<()> {
    wildtwin::record::write_atomically(path, bytes.as_ref()).map_err(|e| input_error(e.to_string()))
}

/// Check before any work that `path` can be written (exit status 2).
fn check_output(path: &Path) -> Result<()> {
    wildtwin::record::Output::check(path)
        .map(drop)
        .map_err(|e| input_error(e.to_string()))
}
