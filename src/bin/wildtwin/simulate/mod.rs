//! `wildtwin simulate`: a train over an instrumented site, recorded
//! ([`consist`]), or a single vehicle over a track with its ground truth
//! ([`vehicle`]).

mod consist;
mod vehicle;

pub use consist::{Interrupted, site_input};

use super::input_error;
use anyhow::Result;
use std::path::PathBuf;
use wildtwin::scenario::{Approach, Rails};

#[derive(clap::Args)]
pub struct SimulateArgs {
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

pub fn run(args: &SimulateArgs) -> Result<()> {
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
        return consist::run(args);
    }
    if args.out.is_some() || args.no_recording || args.rerun.is_some() || args.detect {
        return Err(input_error(
            "--out, --rerun, --no-recording and --detect apply to train runs; a --preset or --vehicle run has no site channels",
        ));
    }
    vehicle::run(args)
}
