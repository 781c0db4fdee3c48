//! `wildtwin fit-site SITE MEASURED.csv`: the site parameters that make
//! the model's receptance match a hammer test's ([`wildtwin::run::fit`]),
//! written into a new site file, with an HTML report.

use super::{check_output, input_error, write_atomically};
use anyhow::Result;
use std::path::{Path, PathBuf};
use wildtwin::plot::{Plot, Scale, Series, Style, escape, page_head};
use wildtwin::run::fit::{self, Fit, FitSettings, Measured, Parameter};

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin fit-site sites/cp-mountain-sub.toml measurements/cp-mountain-sub-hammer.csv
  wildtwin fit-site sites/cp-mountain-sub.toml measurements/cp-mountain-sub-hammer.csv --parameters pad_stiffness,ballast_stiffness --out fitted.toml --report fit.html --json

The measured CSV has the header x_m,frequency_hz,magnitude_m_per_n (and optionally
,phase_deg): the rail's point receptance (m/N) at x_m (the site's coordinates, tie 0
at 0 m) at each frequency; lines starting with # are comments.")]
pub struct FitSiteArgs {
    /// The site file to start from.
    site: PathBuf,
    /// The measured receptance (CSV).
    measured: PathBuf,
    /// The parameters to fit, comma-separated: pad_stiffness, pad_damping,
    /// ballast_stiffness, ballast_damping, tie_mass [default: all five].
    #[arg(long, value_delimiter = ',')]
    parameters: Vec<String>,
    /// Each parameter stays within this factor of the site's value.
    #[arg(long, default_value_t = fit::DEFAULT_BOUND_FACTOR)]
    bound_factor: f64,
    /// Ties laid beyond each end of the site, as the site's own, so that
    /// the waves leaving it die out (as `receptance --extra-ties`).
    #[arg(long, default_value_t = 40)]
    extra_ties: usize,
    /// The fitted site file to write [default: SITE's name with -fitted,
    /// in the current directory].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write an HTML report: the measured receptance against the
    /// model's at the start and fitted, at each position [default: none].
    #[arg(long)]
    report: Option<PathBuf>,
    /// Print a JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

/// The most ties laid beyond each end (as `receptance`).
const MAX_EXTRA_TIES: usize = 1000;

fn parameters(args: &FitSiteArgs) -> Result<Vec<Parameter>> {
    if args.parameters.is_empty() {
        return Ok(fit::DEFAULT_PARAMETERS.to_vec());
    }
    let mut out = Vec::new();
    for name in &args.parameters {
        let p = Parameter::from_name(name.trim()).ok_or_else(|| {
            input_error(format!(
                "--parameters: `{name}` is none of {}",
                Parameter::NAMES.join(", ")
            ))
        })?;
        if out.contains(&p) {
            return Err(input_error(format!("--parameters: `{name}` is named twice")));
        }
        out.push(p);
    }
    Ok(out)
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path)
        .map_err(|e| input_error(format!("{}: cannot read the file: {e}", path.display())))
}

/// `SITE-fitted.toml` in the current directory.
fn default_out(site: &Path) -> PathBuf {
    let stem = site
        .file_stem()
        .map_or("site".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{stem}-fitted.toml"))
}

pub fn run(args: &FitSiteArgs) -> Result<()> {
    let parameters = parameters(args)?;
    if args.extra_ties > MAX_EXTRA_TIES {
        return Err(input_error(format!(
            "--extra-ties {}: must be at most {MAX_EXTRA_TIES}",
            args.extra_ties
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| default_out(&args.site));
    if out == args.site {
        return Err(input_error(format!(
            "--out {}: would overwrite the site file fitted",
            out.display()
        )));
    }
    for path in std::iter::once(&out).chain(&args.report) {
        check_output(path)?;
    }
    let site_name = args.site.display().to_string();
    let site_text = read(&args.site)?;
    let measured = Measured::parse(&read(&args.measured)?, &args.measured.display().to_string())
        .map_err(|e| input_error(e.to_string()))?;
    let settings = FitSettings {
        parameters,
        bound_factor: args.bound_factor,
        extra_ties: args.extra_ties,
    };
    let result =
        fit::fit(&site_text, &site_name, &measured, &settings).map_err(|e| input_error(e.to_string()))?;
    let fitted_text = result
        .fitted_text(&measured)
        .map_err(|e| input_error(e.to_string()))?;
    write_atomically(&out, fitted_text)?;
    if let Some(path) = &args.report {
        write_atomically(path, report(&site_name, &measured, &result))?;
    }
    if args.json {
        return super::print_json(&serde_json::json!({
            "site": site_name,
            "measured": measured.file,
            "samples": measured.samples.len(),
            "positions_m": measured.positions(),
            "iterations": result.iterations,
            "start_rms_ln_magnitude": result.start_rms,
            "rms_ln_magnitude": result.rms,
            "parameters": result.fitted.iter().map(|f| serde_json::json!({
                "name": f.parameter.name(),
                "key": f.key,
                "start": f.start,
                "fitted": f.value,
                "sigma_relative": f.sigma,
                "at_bound": f.at_bound,
            })).collect::<Vec<_>>(),
            "correlation": result.correlation,
            "out": out.display().to_string(),
            "report": args.report.as_ref().map(|p| p.display().to_string()),
        }));
    }
    say!(
        "{site_name} fitted to {} ({} samples at x = {} m) in {} iterations: rms residual of ln|H| {:.4} (start {:.4})",
        measured.file,
        measured.samples.len(),
        measured.listed_positions(),
        result.iterations,
        result.rms,
        result.start_rms
    );
    say!(
        "{:<18} {:>13} {:>13} {:>10}",
        "parameter",
        "start",
        "fitted",
        "1 sigma"
    );
    for f in &result.fitted {
        say!(
            "{:<18} {:>13.5e} {:>13.5e} {:>9.1}%{}",
            f.parameter.name(),
            f.start,
            f.value,
            f.sigma * 100.0,
            if f.at_bound { "  (at its bound)" } else { "" }
        );
    }
    say!("wrote {}", out.display());
    if let Some(path) = &args.report {
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// The fit as an HTML page: at each position, the measured magnitude
/// (markers, drawn last) against the model's at the start and fitted
/// (log-log), the
/// phases likewise where measured, and the table of parameters.
fn report(site: &str, measured: &Measured, fit: &Fit) -> String {
    let described = format!("{site} fitted to {}", measured.file);
    let mut s = page_head(&format!("wildtwin fit-site: {described}"));
    s += &format!(
        "<h1>Site fitted to a hammer test</h1>\n<p>{}: {} samples, {} iterations, rms residual of ln|H| {:.4} \
         (start {:.4}).</p>\n<table><tr><th>parameter</th><th>key</th><th>start</th><th>fitted</th>\
         <th>1 sigma</th></tr>\n",
        escape(&described),
        measured.samples.len(),
        fit.iterations,
        fit.rms,
        fit.start_rms
    );
    for f in &fit.fitted {
        s += &format!(
            "<tr><td>{}</td><td>{}</td><td>{:.5e}</td><td>{:.5e}</td><td>{:.1}%{}</td></tr>\n",
            f.parameter.name(),
            escape(&f.key),
            f.start,
            f.value,
            f.sigma * 100.0,
            if f.at_bound { " (at its bound)" } else { "" }
        );
    }
    s += "</table>\n";
    for x in measured.positions() {
        let rows: Vec<usize> = (0..measured.samples.len())
            .filter(|&i| measured.samples[i].x_m == x)
            .collect();
        let series = |name: &str, value: &dyn Fn(usize) -> Option<f64>, style: Style, colour: usize| Series {
            name: name.into(),
            points: rows
                .iter()
                .filter_map(|&i| value(i).map(|v| (measured.samples[i].frequency_hz, v)))
                .collect(),
            style,
            colour,
        };
        let mut plots = vec![Plot::against_frequency(
            &format!("Point receptance at x = {x} m: magnitude"),
            "|H| (m/N)",
            vec![
                series("start", &|i| Some(fit.start_model[i].0), Style::Dashed, 1),
                series("fitted", &|i| Some(fit.model[i].0), Style::Curve, 2),
                series(
                    "measured",
                    &|i| Some(measured.samples[i].magnitude),
                    Style::Markers,
                    0,
                ),
            ],
            Scale::Log,
        )];
        if rows.iter().any(|&i| measured.samples[i].phase_deg.is_some()) {
            plots.push(Plot::against_frequency(
                &format!("Point receptance at x = {x} m: phase"),
                "phase (deg)",
                vec![
                    series("start", &|i| Some(fit.start_model[i].1), Style::Dashed, 1),
                    series("fitted", &|i| Some(fit.model[i].1), Style::Curve, 2),
                    series("measured", &|i| measured.samples[i].phase_deg, Style::Markers, 0),
                ],
                Scale::Linear,
            ));
        }
        for p in &plots {
            s += &p.figure();
        }
    }
    s + "</body></html>\n"
}
