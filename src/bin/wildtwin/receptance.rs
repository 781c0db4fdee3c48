//! `wildtwin receptance [SITE]`: the rail's point or transfer receptance
//! of a site's track, as a hammer test measures it
//! ([`wildtwin::run::receptance`]).

use super::simulate::site_input;
use super::{check_output, input_error, write_atomically};
use anyhow::Result;
use std::path::PathBuf;
use wildtwin::model::track::Rails;
use wildtwin::plot::{Plot, Scale, Series, Style, escape, page_head};
use wildtwin::run::receptance::{self, Point, WheelOnRail};
use wildtwin::scenario::file::implausible;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin receptance                        # over the CP site's middle tie, 20 Hz to 3 kHz
  wildtwin receptance sites/br-newton-clark.toml --midspan --json
  wildtwin receptance --at-m 6.096 --response-at-m 6.4 --csv receptance.csv
  wildtwin receptance --on-tie --from-hz 50 --to-hz 500 --points 40
  wildtwin receptance --rails coupled --other-rail   # cross-rail: hammer on the left rail, response on the right
  wildtwin receptance --midspan --plot receptance.html  # magnitude and phase plots
  wildtwin receptance --wheel-mass-kg 650 --contact-stiffness-n-per-m 1.4e9 --from-hz 20 --to-hz 500")]
pub struct ReceptanceArgs {
    /// The site file [default: the built-in sites/cp-mountain-sub.toml].
    site: Option<PathBuf>,
    /// Where the hammer strikes the rail (m, the site's coordinates: tie 0
    /// at 0 m) [default: over the site's middle tie].
    #[arg(long)]
    at_m: Option<f64>,
    /// Strike at the midspan after the site's middle tie instead.
    #[arg(long, conflicts_with = "at_m")]
    midspan: bool,
    /// Where the response is taken on the rail, for a transfer receptance
    /// [default: where the hammer strikes].
    #[arg(long)]
    response_at_m: Option<f64>,
    /// Take the response on the tie nearest the hammer (its rail seat)
    /// instead of the rail [default: off].
    #[arg(long, conflicts_with = "response_at_m")]
    on_tie: bool,
    /// The rails: independent (the site's single-rail model) or coupled
    /// (both on whole beam ties) [default: the site file's `track.rails`].
    #[arg(long, value_parser = Rails::NAMES)]
    rails: Option<String>,
    /// Take the response on the other rail (the right; the hammer strikes
    /// the left), for the cross-rail receptance of coupled rails [default:
    /// off].
    #[arg(long)]
    other_rail: bool,
    /// The lowest frequency (Hz).
    #[arg(long, default_value_t = 20.0)]
    from_hz: f64,
    /// The highest frequency (Hz).
    #[arg(long, default_value_t = 3000.0)]
    to_hz: f64,
    /// Frequencies from --from-hz to --to-hz, evenly spaced on a log scale.
    #[arg(long, default_value_t = 200)]
    points: usize,
    /// Ties laid beyond each end of a discrete site, as the site's own, so
    /// that the waves leaving it die out instead of reflecting.
    #[arg(long, default_value_t = 40)]
    extra_ties: usize,
    /// A wheel of this unsprung mass on the rail where the hammer strikes:
    /// its receptance, and the coupled wheel/rail resonances, where
    /// `H_wheel + H_contact + H_rail = 0` [default: none].
    #[arg(long)]
    wheel_mass_kg: Option<f64>,
    /// With --wheel-mass-kg: the contact's linearised stiffness, in series
    /// (about 1.4e9 N/m for a loaded freight wheel, eq 1.2) [default:
    /// rigid, as `modes --wheel` attaches a wheel].
    #[arg(long, requires = "wheel_mass_kg")]
    contact_stiffness_n_per_m: Option<f64>,
    /// Print a JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write every frequency's receptance to this CSV file [default: none].
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write an HTML page with the magnitude (log-log) and phase plots and
    /// the peaks [default: none].
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// The highest frequency asked for (Hz): a decade above a hammer test's
/// 3 kHz and the rail's second Timoshenko branch (about 4.4 kHz).
const MAX_HZ: f64 = 1e5;

/// The most ties laid beyond each end: 1000, hundreds of decay lengths
/// of the rail (the 40 of the default already quench the waves leaving
/// the site).
const MAX_EXTRA_TIES: usize = 1000;

/// The most frequencies one run computes (one factorisation each).
const MAX_POINTS: usize = 100_000;

fn check_band(args: &ReceptanceArgs) -> Result<()> {
    let (lo, hi) = (args.from_hz, args.to_hz);
    if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi && hi <= MAX_HZ) {
        return Err(input_error(format!(
            "--from-hz {lo} --to-hz {hi}: need 0 < --from-hz < --to-hz <= {MAX_HZ}"
        )));
    }
    if args.extra_ties > MAX_EXTRA_TIES {
        return Err(input_error(format!(
            "--extra-ties {}: must be at most {MAX_EXTRA_TIES}",
            args.extra_ties
        )));
    }
    if !(2..=MAX_POINTS).contains(&args.points) {
        return Err(input_error(format!(
            "--points {}: must be from 2 to {MAX_POINTS}",
            args.points
        )));
    }
    Ok(())
}

/// The wheel the arguments put on the rail, its numbers checked.
fn wheel(args: &ReceptanceArgs) -> Result<Option<WheelOnRail>> {
    let Some(mass) = args.wheel_mass_kg else {
        return Ok(None);
    };
    let checked = |flag: &str, key: &str, v: f64| -> Result<f64> {
        match implausible(key, v) {
            _ if !(v.is_finite() && v > 0.0) => {
                Err(input_error(format!("{flag} {v}: must be a finite number > 0")))
            }
            Some(why) => Err(input_error(format!("{flag}: {why}"))),
            None => Ok(v),
        }
    };
    Ok(Some(WheelOnRail {
        mass: checked("--wheel-mass-kg", "wheel_mass_kg", mass)?,
        contact_stiffness: args
            .contact_stiffness_n_per_m
            .map(|k| checked("--contact-stiffness-n-per-m", "contact_stiffness_n_per_m", k))
            .transpose()?,
    }))
}

pub fn run(args: &ReceptanceArgs) -> Result<()> {
    check_band(args)?;
    let wheel = wheel(args)?;
    for path in [&args.csv, &args.plot].into_iter().flatten() {
        check_output(path)?;
    }
    let (input, mut site) = site_input(args.site.as_deref())?;
    if let Some(rails) = args.rails.as_deref().and_then(Rails::from_name) {
        if rails == Rails::Coupled && site.track.support.ties().is_empty() {
            return Err(input_error(format!(
                "--rails coupled: {} is a continuous foundation, with no ties to couple the rails",
                input.name
            )));
        }
        site.track.rails = rails;
    }
    let extra = if site.line().is_some() { args.extra_ties } else { 0 };
    let track = receptance::hammer_track(&site, extra);
    let (drive_x, tie) = strike(&site, args);
    let drive_x = (drive_x * 1e6).round() / 1e6; // no float noise in what is printed
    let drive = Point::Rail { rail: 0, x: drive_x };
    let rail = usize::from(args.other_rail);
    if track.rails.len() <= rail {
        return Err(input_error(format!(
            "--other-rail: {} models one rail (rails = \"{}\"); add --rails coupled",
            input.name,
            site.track.rails.name()
        )));
    }
    let response = match (args.response_at_m, args.on_tie) {
        (Some(x), _) => Point::Rail { rail, x },
        (None, true) => match tie {
            Some(t) => Point::Tie { tie: t + extra, rail },
            None => return Err(input_error(format!("--on-tie: {} has no ties", input.name))),
        },
        (None, false) => Point::Rail { rail, x: drive_x },
    };
    let frequencies = receptance::log_spaced(args.from_hz, args.to_hz, args.points);
    let h = receptance::receptance(&track, &drive, &response, &frequencies)
        .map_err(|e| input_error(format!("{}: {e}", input.name)))?;
    let peaks = receptance::peaks(&frequencies, &h);
    let coupled = match &wheel {
        Some(w) => receptance::coupled_resonances(&track, &drive, w, &frequencies, &h)
            .map_err(|e| input_error(format!("{}: {e}", input.name)))?,
        None => Vec::new(),
    };
    let wheel_magnitude: Vec<f64> = match &wheel {
        Some(w) => frequencies.iter().map(|&f| w.receptance(f).norm()).collect(),
        None => Vec::new(),
    };
    let magnitude: Vec<f64> = h.iter().map(|v| v.norm()).collect();
    let phase: Vec<f64> = h.iter().map(|v| v.arg().to_degrees()).collect();
    let side = ["", " under the other rail"][rail];
    let response_name = match response {
        Point::Tie { tie, .. } => format!("tie {} (rail seat{side})", tie - extra),
        Point::Rail { x, .. } => format!("{}rail at {x} m", ["", "other "][rail]),
    };
    if let Some(path) = &args.csv {
        let mut text = String::from("frequency_hz,magnitude_m_per_n,phase_deg,real_m_per_n,imag_m_per_n\n");
        for ((f, v), (m, p)) in frequencies.iter().zip(&h).zip(magnitude.iter().zip(&phase)) {
            text += &format!("{f},{m:e},{p},{:e},{:e}\n", v.re, v.im);
        }
        write_atomically(path, text)?;
    }
    let described = format!(
        "{}: hammer on the rail at {drive_x} m, response on the {response_name}",
        site.name
    );
    if let Some(path) = &args.plot {
        let wheel_curve = wheel.map(|w| {
            let contact = w.contact_receptance();
            let rail_and_contact: Vec<f64> = h.iter().map(|v| (v + contact).norm()).collect();
            (wheel_magnitude.clone(), rail_and_contact, coupled.clone())
        });
        let curves = Curves {
            frequencies: &frequencies,
            magnitude: &magnitude,
            phase: &phase,
            peaks: &peaks,
            wheel: wheel_curve,
        };
        write_atomically(path, page(&described, &curves))?;
    }
    if args.json {
        return super::print_json(&serde_json::json!({
            "site": site.name,
            "drive": format!("rail at {drive_x} m"),
            "response": response_name,
            "dof": track.matrices.dof(),
            "frequencies_hz": frequencies,
            "magnitude_m_per_n": magnitude,
            "phase_deg": phase,
            "peaks_hz": peaks,
            "wheel": wheel.map(|w| serde_json::json!({
                "mass_kg": w.mass,
                "contact_stiffness_n_per_m": w.contact_stiffness,
                "magnitude_m_per_n": wheel_magnitude,
                "coupled_resonances_hz": coupled,
            })),
        }));
    }
    say!("{described}; {} freedoms", track.matrices.dof());
    say!("{:>12} {:>14} {:>10}", "frequency_hz", "|H|_m_per_N", "phase_deg");
    let every = frequencies.len().div_ceil(25);
    for i in (0..frequencies.len()).filter(|i| i % every == 0 || *i == frequencies.len() - 1) {
        say!(
            "{:>12.1} {:>14.4e} {:>10.1}",
            frequencies[i],
            magnitude[i],
            phase[i]
        );
    }
    say!("peaks (Hz): {}", frequency_list(&peaks, 1, "", "none"));
    if let Some(w) = &wheel {
        let contact = w
            .contact_stiffness
            .map_or("held rigidly".into(), |k| format!("on a {k:e} N/m contact"));
        say!(
            "a {} kg wheel {contact}: coupled wheel/rail resonances (Hz): {}",
            w.mass,
            frequency_list(&coupled, 2, "", "none in the band")
        );
    }
    Ok(())
}

/// Where the hammer strikes (m) and the site tie nearest it, if the site
/// has ties: `--at-m`, the midspan after the middle tie, or over it.
fn strike(site: &wildtwin::scenario::site::Site, args: &ReceptanceArgs) -> (f64, Option<usize>) {
    let ties = site.track.support.ties();
    if ties.is_empty() {
        let rail_length = match &site.track.support {
            wildtwin::model::track::Support::Continuous { length, .. } => *length,
            _ => 0.0,
        };
        return (args.at_m.unwrap_or(rail_length / 2.0), None);
    }
    let middle = ties.len() / 2;
    let x = match (args.at_m, args.midspan) {
        (Some(x), _) => x,
        (None, true) if middle + 1 < ties.len() => (ties[middle].x + ties[middle + 1].x) / 2.0,
        _ => ties[middle].x,
    };
    let nearest = (0..ties.len())
        .min_by(|&a, &b| (ties[a].x - x).abs().total_cmp(&(ties[b].x - x).abs()))
        .unwrap_or(middle);
    (x, Some(nearest))
}

/// What the page plots: the rail's receptance and, with a wheel, its
/// receptance, the rail's and the contact's together, and the coupled
/// resonances.
struct Curves<'a> {
    frequencies: &'a [f64],
    magnitude: &'a [f64],
    phase: &'a [f64],
    peaks: &'a [f64],
    wheel: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

/// The receptance as an HTML page: magnitude on log-log axes and phase on
/// a log frequency axis ([`wildtwin::plot`]), the peaks, and with a wheel
/// its receptance against the rail's and the contact's, whose crossings
/// are the coupled resonances.
fn page(described: &str, c: &Curves) -> String {
    let curve = |name: &str, values: &[f64], colour: usize| Series {
        name: name.into(),
        points: c
            .frequencies
            .iter()
            .copied()
            .zip(values.iter().copied())
            .collect(),
        style: Style::Curve,
        colour,
    };
    let plot = Plot::against_frequency;
    let mut magnitudes = vec![curve("|H| rail", c.magnitude, 0)];
    if let Some((wheel, rail_and_contact, _)) = &c.wheel {
        magnitudes.push(curve("|H| wheel", wheel, 1));
        magnitudes.push(curve("|H| rail + contact", rail_and_contact, 2));
    }
    let plots = [
        plot("Receptance magnitude", "|H| (m/N)", magnitudes, Scale::Log),
        plot(
            "Receptance phase",
            "phase (deg)",
            vec![curve("phase", c.phase, 0)],
            Scale::Linear,
        ),
    ];
    let hz = |list: &[f64]| frequency_list(list, 1, " Hz", "none");
    let mut s = page_head(&format!("wildtwin receptance: {described}"));
    s += &format!(
        "<h1>Track receptance</h1>\n<p>{}</p>\n<p>Peaks: {}.</p>\n",
        escape(described),
        hz(c.peaks)
    );
    if let Some((_, _, coupled)) = &c.wheel {
        s += &format!("<p>Coupled wheel/rail resonances: {}.</p>\n", hz(coupled));
    }
    for p in &plots {
        s += &p.figure();
    }
    s + "</body></html>\n"
}

/// `list` as "f1, f2, ..." with `decimals` decimals and `unit` after each,
/// or `none` when it is empty.
fn frequency_list(list: &[f64], decimals: usize, unit: &str, none: &str) -> String {
    if list.is_empty() {
        return none.into();
    }
    let listed: Vec<String> = list.iter().map(|f| format!("{f:.decimals$}{unit}")).collect();
    listed.join(", ")
}
