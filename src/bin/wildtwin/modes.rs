//! `wildtwin modes`: natural frequencies and mode shapes of a tie, a
//! track, or a car-wheel-track system (Dong 1994, chapter 3).

use super::{input_error, write_atomically};
use anyhow::Result;
use std::path::{Path, PathBuf};
use wildtwin::model::modal::{self, AttachedWheel, ModalModel, Mode};
use wildtwin::model::track::{Support, TieBody, Track};
use wildtwin::scenario::presets::{self, MODAL_PRESETS, ModalSubject};
use wildtwin::scenario::site::Site;

#[derive(clap::Args)]
pub struct ModesArgs {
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

pub fn run(args: &ModesArgs) -> Result<()> {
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
            let end = wildtwin::model::assembly::EndCondition::Free; // eq 3.1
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

/// `--elements-per-span`: at least 1, on a discretely supported track.
pub fn set_elements_per_span(track: &mut wildtwin::model::track::TrackSpec, n: usize) -> Result<()> {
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
