//! `wildtwin simulate`: a train over an instrumented site, recorded
//! ([`consist`]), or a single vehicle over a track with its ground truth
//! ([`vehicle`]).

mod consist;
mod vehicle;

pub use consist::site_input;

use super::input_error;
use anyhow::Result;
use std::path::PathBuf;
use wildtwin::model::wheelset::Wheelsets;
use wildtwin::scenario::{Approach, Rails, TieModel};
use wildtwin::sim::train::Segments;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin simulate                          # the main job: about 30 s
  wildtwin simulate --duration-s 0.2 --detect --json
  wildtwin simulate --site sites/cp-12-crib.toml --consist consists/cp-1988-test-loaded.toml --out pass.mcap
  wildtwin simulate --preset br-haversine --record-tie 10 --csv truth.csv
  wildtwin simulate --site sites/cp-mountain-sub.toml --vehicle cp-empty --tread 0:haversine:50 --speed-km-h 120")]
pub struct SimulateArgs {
    /// A built-in single-vehicle case instead of a train, with no recording:
    /// br-haversine, cp-loaded-flats, cp-empty-flats, steady-table-6.1,
    /// corrugation-table-7.1 [default: none, a train run].
    #[arg(long, conflicts_with_all = ["site", "consist"])]
    preset: Option<String>,
    /// A site file (sites/*.toml) to run the train (or --vehicle) over
    /// [default: the built-in sites/cp-mountain-sub.toml].
    #[arg(long)]
    site: Option<PathBuf>,
    /// A consist file (consists/*.toml) to run on both rails, from a settled
    /// state, over the site's ties (--at-m is the leading axle's start)
    /// [default: the built-in consists/cp-test-car-loaded.toml].
    #[arg(long, conflicts_with_all = ["vehicle", "tread", "csv", "ties", "gauges", "speed_profile"])]
    consist: Option<PathBuf>,
    /// The recording to write [default: recordings/CONSIST-on-SITE.mcap].
    #[arg(long, conflicts_with = "no_recording")]
    out: Option<PathBuf>,
    /// The ties laid beyond the site's ends: as-site (its end ties
    /// repeated) or rigid (a beam tie as its rigid half tie) [default: the
    /// site file's `track.approach_ties`].
    #[arg(long, value_parser = Approach::NAMES)]
    approach_ties: Option<String>,
    /// The rails: independent (each on its own half ties, the thesis's
    /// symmetric model) or coupled (both on whole beam ties) [default: the
    /// site file's `track.rails`].
    #[arg(long, value_parser = Rails::NAMES)]
    rails: Option<String>,
    /// Beam ties as their Craig-Bampton reduction (the rail seats and the
    /// fixed-seat modes below the tie's `modes_below_hz`) or as the full
    /// beam [default: the site file's `track.tie_model`].
    #[arg(long, value_parser = TieModel::NAMES)]
    tie_model: Option<String>,
    /// The trucks' wheels: split (each truck side's on their own, Model
    /// III) or complete (each axle the Table 3.3 wheelset joining its two
    /// wheels; needs coupled rails) [default: split].
    #[arg(long, value_parser = Wheelsets::NAMES)]
    wheelsets: Option<String>,
    /// One window for the whole train (`whole`), or the train cut at
    /// couplings into N groups of cars, each run in a window of its own and
    /// stitched into one pass; `auto` cuts trains of more than 8 cars into
    /// groups of 2 [default: auto].
    #[arg(long, value_parser = parse_segments)]
    segments: Option<Segments>,
    /// A segmented pass's guards: the trucks of each neighbouring group
    /// that a group carries along at each end, so that the rail about the
    /// cut is loaded as in the whole train; more bring struck wheels
    /// closer to the whole window at the cost of longer windows (README,
    /// Long trains) [default: 2].
    #[arg(long)]
    guard_trucks: Option<usize>,
    /// A segmented pass's run-in (m): how far each group runs, from its
    /// static equilibrium, before its cars are first stitched into the pass
    /// [default: 10].
    #[arg(long)]
    run_in_m: Option<f64>,
    /// Run the train without writing a recording.
    #[arg(long)]
    no_recording: bool,
    /// The wheels whose truth (contact force, position, rail displacement)
    /// the recording keeps: near (while a wheel's contact is within 3 m of
    /// the site's sensors: the wheels the detector is scored on) or all
    /// (every wheel at every instant; a long train's recording grows
    /// large) [default: near].
    #[arg(long, value_parser = ["near", "all"], conflicts_with = "no_recording")]
    truth: Option<String>,
    /// Keep the truth at about this rate (Hz): every whole number of
    /// simulation steps nearest it, no faster than the simulation; peaks
    /// between the kept instants are not in the recording, and `evaluate`
    /// scores against what is [default: every step, 1/dt].
    #[arg(long, conflicts_with = "no_recording")]
    truth_rate: Option<f64>,
    /// Threads to run on: a segmented pass's groups, or a whole train's two
    /// rails; 1 runs everything in turn [default: every core].
    #[arg(long)]
    threads: Option<usize>,
    /// Run a segmented pass's groups without writing a recording, storing
    /// each group's piece in this folder for --from-pieces to merge: the
    /// groups of this process's shard (--shard, or the Slurm or Kubernetes
    /// array variables); a shard run again keeps the pieces it finished
    /// [default: none].
    #[arg(long, conflicts_with_all = ["out", "no_recording", "rerun", "detect", "from_pieces", "truth", "truth_rate"])]
    pieces: Option<PathBuf>,
    /// With --pieces, run only shard I of N (0 <= I < N): the groups at
    /// places I, I+N, ... in the train's order [default: the array job's
    /// SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX and WILDTWIN_SHARD_COUNT;
    /// else every group].
    #[arg(long, requires = "pieces")]
    shard: Option<String>,
    /// Write the recording from the groups' pieces the shards stored in
    /// this folder (given the same scenario and flags as the shards), not
    /// running them; a missing piece is named with its shard [default:
    /// none].
    #[arg(long)]
    from_pieces: Option<PathBuf>,
    /// Also run the wheel impact load detector on the channels, kept in
    /// memory, and report its readings (`detector` in --json).
    #[arg(long)]
    detect: bool,
    /// The detector's configuration for --detect (TOML, as `detect --config`)
    /// [default: the built-in detector/config/default.toml].
    #[arg(long, requires = "detect")]
    detector_config: Option<PathBuf>,
    /// Also write the recording as a Rerun .rrd with a blueprint (needs the
    /// `rerun` cargo feature) [default: none].
    #[arg(long, conflicts_with = "no_recording")]
    rerun: Option<PathBuf>,
    /// Progress bar on stderr for runs longer than a few seconds: auto (when
    /// stderr is a terminal), always or never.
    #[arg(long, default_value = "auto", value_parser = ["auto", "always", "never"])]
    progress: String,
    /// With --site: a built-in vehicle (repeat for several): br-wheel,
    /// cp-loaded, cp-empty, table-6.1, table-7.1 [default: none].
    #[arg(long, requires = "site")]
    vehicle: Vec<String>,
    /// Where the leading axle (with --consist) or each --vehicle's reference
    /// point (repeat, in their order) starts, m along the track with tie 0
    /// at 0 [default: a train 3 m before the site's first tie; a vehicle at
    /// tie 4].
    #[arg(long = "at-m", alias = "at")]
    at: Vec<f64>,
    /// A tread defect, WHEEL:haversine:LENGTH_MM[:START_M],
    /// WHEEL:chord:LENGTH_MM[:START_M] or WHEEL:FILE.csv[:START_M] (a profile
    /// in the format of consists/wheels); WHEEL counts all wheels from 0,
    /// START_M is the arc position of the defect at t = 0 (repeat)
    /// [default: none, the preset's or vehicle's own].
    #[arg(long)]
    tread: Vec<String>,
    /// A rail defect (repeat): dip:START_M:LENGTH_MM:DEPTH_MM (haversine),
    /// joint:X_M:D1_MM:L1_M:D2_MM:L2_MM:GAP_MM (dipped joint, eq 5.4),
    /// corrugation:START_M:LENGTH_M:WAVELENGTH_MM:PEAK_TO_PEAK_MM, or
    /// roughness:FRA_CLASS:START_M:LENGTH_M:SEED (FRA PSD, 1-30 m wavelengths)
    /// [default: none, a smooth rail].
    #[arg(long = "rail-defect", alias = "rail")]
    rail: Vec<String>,
    /// Time to run (s), instead of --distance-m [default: the --distance-m
    /// default].
    #[arg(long, conflicts_with = "distance_m")]
    duration_s: Option<f64>,
    /// Run on a moving FE window of this many ties (section 2.4.2), the site
    /// extended beyond its ends, for any --distance-m [default: a train's
    /// window spans the train; a single vehicle runs on the fixed track].
    #[arg(long = "window-ties", alias = "window")]
    window: Option<usize>,
    /// Time step (s).
    #[arg(long = "dt-s", alias = "dt", default_value_t = wildtwin::scenario::defaults::DT_S)]
    dt: f64,
    /// Speed (km/h) [default: 88.5 for a train (the thesis's CP tests), 80
    /// for --site with --vehicle, a preset's own].
    #[arg(long)]
    speed_km_h: Option<f64>,
    /// Speed against time, T_S:KM_H,T_S:KM_H,... (piecewise linear, constant
    /// after the last point), instead of a constant speed [default: none].
    #[arg(long)]
    speed_profile: Option<String>,
    /// Distance to run (m) [default: a train from its start to 1 m past the
    /// site's last tie; a preset's own; a vehicle over the site].
    #[arg(long)]
    distance_m: Option<f64>,
    /// Rail elements per tie span [default: the site file's, or the
    /// preset's].
    #[arg(long)]
    elements_per_span: Option<usize>,
    /// Contact model: hertz (eq 1.1), linear-hertz (eq 1.2), tunna (maximum
    /// overlap), or adaptive (the multi-point model of section 2.5)
    /// [default: the consist's, or the preset's or vehicle's].
    #[arg(long)]
    contact: Option<String>,
    /// Springs over the static contact length for --contact adaptive.
    #[arg(long, default_value_t = wildtwin::scenario::defaults::ADAPTIVE_SPRINGS)]
    springs: usize,
    /// Record pad and ballast forces at this tie (0-based; repeat; single
    /// vehicles) [default: none].
    #[arg(long = "record-tie", alias = "tie")]
    ties: Vec<usize>,
    /// Record the rail's neutral-axis shear strain at this position along the
    /// track (m; repeat; single vehicles) [default: none].
    #[arg(long = "record-shear-at-m", alias = "gauge")]
    gauges: Vec<f64>,
    /// Write the ground-truth time histories to this CSV file (single
    /// vehicles) [default: none].
    #[arg(long)]
    csv: Option<PathBuf>,
    /// The most freedoms a simulation may have (a train's window, a single
    /// vehicle's track): a run that would need more is refused before it
    /// is built (a typing error in a consist or window would otherwise fill
    /// the memory); raise it on purpose for a longer window.
    #[arg(long, default_value_t = wildtwin::scenario::defaults::MAX_DOF)]
    max_dof: usize,
    /// The rail pads and ballast beds: liftable (unilateral, eqs 2.35-2.36)
    /// or bonded (bilateral springs, the linear track of a steady-state
    /// speed sweep past the speed at which a liftable track's rail lifts off
    /// without bound; single vehicles).
    #[arg(long, value_enum, default_value_t = Supports::Liftable)]
    supports: Supports,
    /// Print a JSON summary instead of a table.
    #[arg(long)]
    json: bool,
}

/// `--supports`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Supports {
    Liftable,
    Bonded,
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    let single = args.preset.is_some() || !args.vehicle.is_empty();
    if !single {
        let only_single = [
            ("--tread", !args.tread.is_empty()),
            ("--record-tie", !args.ties.is_empty()),
            ("--record-shear-at-m", !args.gauges.is_empty()),
            ("--csv", args.csv.is_some()),
            ("--speed-profile", args.speed_profile.is_some()),
            ("--supports", args.supports == Supports::Bonded),
        ];
        if let Some((flag, _)) = only_single.iter().find(|(_, given)| *given) {
            return Err(input_error(format!(
                "{flag} applies to a single-vehicle run: give --preset, or --site with --vehicle"
            )));
        }
        return consist::run(args);
    }
    let recording_flags = [
        args.out.is_some(),
        args.no_recording,
        args.rerun.is_some(),
        args.detect,
        args.truth.is_some(),
        args.truth_rate.is_some(),
        args.threads.is_some(),
        args.pieces.is_some(),
        args.from_pieces.is_some(),
    ];
    if recording_flags.into_iter().any(|given| given) {
        return Err(input_error(
            "--out, --rerun, --no-recording, --detect, --truth, --truth-rate, --threads, --pieces and \
             --from-pieces apply to train runs; a --preset or --vehicle run has no site channels",
        ));
    }
    if args.wheelsets.is_some() {
        return Err(input_error(
            "--wheelsets applies to train runs: a --preset or --vehicle run has no trucks on two rails",
        ));
    }
    if args.segments.is_some() || args.guard_trucks.is_some() || args.run_in_m.is_some() {
        return Err(input_error(
            "--segments, --guard-trucks and --run-in-m apply to train runs: a --preset or --vehicle run has no \
             cars to cut",
        ));
    }
    vehicle::run(args)
}

/// `--segments`: `whole`, `auto` or a number of groups.
fn parse_segments(text: &str) -> Result<Segments, String> {
    Segments::parse(text).ok_or_else(|| format!("{text:?}: {}", Segments::RULE))
}
