//! `wildtwin modes`: natural frequencies and mode shapes of a tie, a
//! track, or a car-wheel-track system (Dong 1994, chapter 3).

use super::{input_error, write_atomically};
use anyhow::Result;
use std::path::{Path, PathBuf};
use wildtwin::run::modes::{self, ModalError};
use wildtwin::scenario::grammar;
use wildtwin::scenario::presets::{self, MODAL_PRESETS, ModalSubject};
use wildtwin::scenario::site::Site;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin modes                             # the CN Type-A tie, free-free (Table 3.1)
  wildtwin modes --preset fig-3.9-car-wheel-track --count 10
  wildtwin modes --site sites/cp-mountain-sub.toml --tie --tie-foundation-n-per-m2 2.977e7 --json")]
pub struct ModesArgs {
    /// Built-in model, one of: cn-type-a-tie, ct3-tie, ct3-tie-tbef,
    /// fig-3.9-car-wheel-track, br-track, cp-track, table-6.1-track,
    /// table-7.1-track [default: cn-type-a-tie].
    #[arg(long, conflicts_with = "site")]
    preset: Option<String>,
    /// A site file (sites/*.toml): analyse its track [default: none, the
    /// preset].
    #[arg(long)]
    site: Option<PathBuf>,
    /// With --site: attach a wheel rigidly to the rail (infinite contact
    /// stiffness), as X_M:MASS_KG, or with a sprung mass on a spring as
    /// X_M:MASS_KG:SPRUNG_KG:SPRING_N_PER_M. X is in the site's coordinates
    /// (tie 0 at 0 m). Repeat for more wheels [default: none].
    #[arg(long, requires = "site", conflicts_with = "tie", value_name = "SPEC")]
    wheel: Vec<String>,
    /// With --site: analyse the site's tie alone, free-free.
    #[arg(long, requires = "site")]
    tie: bool,
    /// With --tie: put the tie on an elastic foundation (N/m^2) [default:
    /// none, free-free].
    #[arg(long, requires = "tie")]
    tie_foundation_n_per_m2: Option<f64>,
    /// Use Euler-Bernoulli beams (G = 2e13 Pa, no rotary inertia).
    #[arg(long)]
    euler: bool,
    /// How many modes to report, lowest first.
    #[arg(long, default_value_t = 20)]
    count: usize,
    /// Rail elements per tie span of a discrete track, or elements over a
    /// lone beam [default: the model's own].
    #[arg(long)]
    elements_per_span: Option<usize>,
    /// Print a JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the mode shapes (beam deflection at every node) to this CSV file
    /// [default: none].
    #[arg(long)]
    shapes: Option<PathBuf>,
}

/// The model the arguments ask for: a description and the subject.
fn modal_subject(args: &ModesArgs) -> Result<(String, ModalSubject)> {
    if let Some(path) = &args.site {
        let site = Site::load(path)?;
        if !args.tie {
            let name = format!("{} ({})", site.name, path.display());
            let wheels = args
                .wheel
                .iter()
                .map(|w| grammar::attached_wheel(w).map_err(|e| input_error(e.to_string())))
                .collect::<Result<_>>()?;
            return Ok((
                name,
                ModalSubject::Track {
                    site: Box::new(site),
                    wheels,
                },
            ));
        }
        let foundation = args.tie_foundation_n_per_m2.unwrap_or(0.0);
        if !(foundation.is_finite() && foundation >= 0.0) {
            return Err(input_error(format!(
                "--tie-foundation-n-per-m2 must be a finite number >= 0 (got {foundation})"
            )));
        }
        if let Some(why) = wildtwin::scenario::file::implausible("tie_foundation_n_per_m2", foundation) {
            return Err(input_error(format!("--tie-foundation-n-per-m2: {why}")));
        }
        let tie = ModalSubject::tie_of(&site, foundation).ok_or_else(|| {
            input_error(format!(
                "{}: --tie needs a site whose [tie] has model = \"beam\"",
                path.display()
            ))
        })?;
        return Ok((format!("tie of {}", site.name), tie));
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

/// The inputs most likely at fault when the eigensolution fails: the
/// site's numbers beyond railway practice
/// ([`wildtwin::scenario::file::outliers`]), or the flags.
fn suspects(args: &ModesArgs) -> String {
    let named: Vec<String> = args
        .site
        .iter()
        .flat_map(|path| {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            let file = path.display().to_string();
            wildtwin::scenario::file::named_outliers(&file, &text).collect::<Vec<_>>()
        })
        .take(3)
        .collect();
    match named.is_empty() {
        true => "; the inputs most likely at fault: --wheel, --tie-foundation-n-per-m2, --elements-per-span"
            .into(),
        false => format!(
            "; the inputs most likely at fault, beyond railway practice: {}",
            named.join("; ")
        ),
    }
}

pub fn run(args: &ModesArgs) -> Result<()> {
    if args.count == 0 {
        return Err(input_error("--count must be at least 1"));
    }
    if let Some(path) = &args.shapes {
        super::check_output(path)?;
    }
    let (name, mut subject) = modal_subject(args)?;
    if args.euler {
        subject.use_euler();
    }
    let most = wildtwin::scenario::defaults::MAX_ELEMENTS;
    if let Some(n) = args.elements_per_span
        && !(n <= most && subject.set_elements(n))
    {
        return Err(input_error(format!(
            "--elements-per-span must be from 1 to {most}, on a discretely supported track"
        )));
    }
    let outcome = modes::analyse(&subject, args.count, args.shapes.is_some()).map_err(|e| match e {
        ModalError::WheelOffRail { .. } => input_error(format!("--wheel: {e}")),
        ModalError::IllConditioned { .. } => input_error(format!("{e}{}", suspects(args))),
        e => e.into(),
    })?;
    if let (Some(path), Some(shapes)) = (&args.shapes, &outcome.shapes) {
        write_shapes(path, &outcome.frequencies, shapes)?;
    }
    let model_name = format!("{name}, {}", subject.theory_label());
    if args.json {
        let out = serde_json::json!({
            "model": model_name,
            "dof": outcome.dof,
            "frequencies_hz": outcome.frequencies,
            "pinned_pinned_hz": outcome.pinned_pinned,
        });
        say!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_table(
            &model_name,
            outcome.dof,
            &outcome.frequencies,
            outcome.pinned_pinned,
        )?;
    }
    Ok(())
}

/// A frequency for display: rigid-body round-off shown as 0.
fn tidy(f: f64) -> f64 {
    if f.abs() < 0.005 { 0.0 } else { f }
}

fn print_table(model: &str, dof: usize, frequencies: &[f64], pinned: Option<f64>) -> Result<()> {
    say!("{model}: {dof} degrees of freedom");
    say!("{:>5}  {:>12}", "mode", "frequency_hz");
    for (i, f) in frequencies.iter().enumerate() {
        let note = if f.abs() < 1e-3 * frequencies.iter().cloned().fold(0.0, f64::max) {
            "  (rigid body)"
        } else {
            ""
        };
        say!("{:>5}  {:>12.2}{note}", i + 1, tidy(*f));
    }
    if let Some(p) = pinned {
        say!("pinned-pinned rail mode: {p:.1} Hz");
    }
    Ok(())
}

/// Mode shapes as CSV: x, then the main beam's deflection in each mode,
/// scaled to a largest magnitude of 1; written whole or not at all.
fn write_shapes(
    path: &Path,
    frequencies: &[f64],
    (nodes, columns): &(Vec<f64>, Vec<Vec<f64>>),
) -> Result<()> {
    let mut text = String::from("x_m");
    for (i, f) in frequencies.iter().enumerate() {
        text += &format!(",mode_{}_{:.2}_hz", i + 1, tidy(*f));
    }
    text.push('\n');
    for (i, x) in nodes.iter().enumerate() {
        text += &format!("{x:.6}");
        for c in columns {
            text += &format!(",{:.6}", c[i]);
        }
        text.push('\n');
    }
    write_atomically(path, &text)
}
