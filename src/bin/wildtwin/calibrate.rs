//! `wildtwin calibrate [SITE]`: the static calibration of a site's load
//! circuits ([`wildtwin::run::calibrate`]).

use super::simulate::site_input;
use anyhow::Result;
use std::path::PathBuf;
use wildtwin::run;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin calibrate                         # the default site's 16 circuits
  wildtwin calibrate sites/sbb-checkpoint.toml --json")]
pub struct CalibrateArgs {
    /// The site file [default: the built-in sites/cp-mountain-sub.toml].
    site: Option<PathBuf>,
    /// Print a JSON object with `circuits` instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &CalibrateArgs) -> Result<()> {
    let (input, site) = site_input(args.site.as_deref())?;
    let circuits = run::calibrate(&site, &input.name).map_err(|e| match e {
        e if e.is_input() => super::input_error(e.to_string()),
        e => e.into(),
    })?;
    let rail = site.track.rail.section;
    let kga = rail.shear_coefficient * rail.shear_modulus * rail.area;
    let load = site.instruments.calibration.load;
    let tolerance = site.instruments.calibration.tolerance;
    if args.json {
        let list: Vec<serde_json::Value> = circuits.iter().map(wildtwin::record::calibration_json).collect();
        let out = serde_json::json!({
            "site": site.name,
            "calibration_load_n": load,
            "window_tolerance": tolerance,
            "rail_kappa_g_a_n": kga,
            "circuits": list,
        });
        say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    say!(
        "{}: static calibration with {:.1} kN at each crib centre; window within {}% of the load",
        site.name,
        load / 1e3,
        tolerance * 100.0
    );
    say!("rail kappa G A = {kga:.5e} N (the constant of a rail with no support between its gauges)");
    say!(
        "{:>5} {:>6} {:>11} {:>16} {:>8} {:>12} {:>10} {:>10}",
        "rail",
        "crib",
        "centre_m",
        "constant_N",
        "vs_kGA",
        "linearity",
        "window_mm",
        "from_m"
    );
    for c in &circuits {
        say!(
            "{:>5} {:>6} {:>11.4} {:>16.6e} {:>+7.3}% {:>12.2e} {:>10.1} {:>10.4}",
            c.side.name(),
            c.name,
            c.crib_centre,
            c.constant,
            (c.constant / kga - 1.0) * 100.0,
            c.linearity_error,
            c.window * 1e3,
            c.window_from
        );
    }
    if circuits.is_empty() {
        say!("(the site has no load circuits)");
    }
    Ok(())
}
