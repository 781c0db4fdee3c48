//! `wildtwin wheel-profile KIND`: a synthetic wheel tread profile in the
//! CSV format of consists/wheels.

use super::{input_error, write_atomically};
use anyhow::Result;
use std::io::Write;
use std::path::PathBuf;
use wildtwin::scenario::profile::{self, Tread, TreadParams};

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin wheel-profile haversine-flat --length-mm 63.5 --out flat.csv
  wildtwin wheel-profile out-of-round --orders 3,6 --amplitudes-mm 0.1,0.05 --out oor.csv
  wildtwin wheel-profile shelled --pits 6 --seed 7 --out shelled.csv")]
pub struct WheelProfileArgs {
    /// haversine-flat, fresh-flat, shelled, spalled, out-of-round or built-up.
    kind: String,
    /// Wheel diameter (m); 0.9144 is the 36 in freight wheel.
    #[arg(long, default_value_t = 0.9144)]
    diameter_m: f64,
    /// Length of the flat, pit, spall or build-up (mm) [default: by kind,
    /// flats 50, shell pits 30, spall 60, build-up 40].
    #[arg(long)]
    length_mm: Option<f64>,
    /// Depth of shell pits or spall, or height of build-up (mm) [default: by
    /// kind, 0.5, 1.0 and 0.3].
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
    /// Output file [default: standard output].
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: &WheelProfileArgs) -> Result<()> {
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
    if step > profile::MAX_ANGLE_GAP_DEG {
        return Err(input_error(format!(
            "--step-deg must not exceed {} degrees",
            profile::MAX_ANGLE_GAP_DEG
        )));
    }
    let list = |text: &str, what: &str| -> Result<Vec<f64>> {
        text.split(',')
            .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| input_error(format!("{what} `{text}`: expected comma-separated numbers")))
    };
    let params = TreadParams {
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
    let text = profile::write(diameter, &tread.describe(), step, |a| tread.depth(a, radius));
    match &args.out {
        Some(path) => write_atomically(path, &text),
        None => match std::io::stdout().lock().write_all(text.as_bytes()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
            _ => Ok(()),
        },
    }
}
