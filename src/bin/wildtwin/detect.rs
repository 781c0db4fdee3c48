//! `wildtwin detect RECORDING`: run the wheel impact load detector on a
//! recording's channels alone (the `detector` crate), print the per-train
//! report, and optionally append its readings to the recording and write
//! the host telegram.

use anyhow::Result;
use detector::{Config, N_PER_KIP, Report};
use std::path::{Path, PathBuf};
use wildtwin::evaluate::{Truth, evaluate, read_truth};

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin detect recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap
  wildtwin detect recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap --json --telegram pass.wild
  wildtwin detect recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap --config detector/config/default.toml --append
  wildtwin detect --print-config             # the built-in settings and rules, to copy and edit")]
pub struct DetectArgs {
    /// The MCAP recording [default: none, with --print-config].
    #[arg(required_unless_present = "print_config")]
    recording: Option<PathBuf>,
    /// The detector's configuration (TOML): settings and alarm rules; keys
    /// left out keep the built-in values [default: the built-in
    /// detector/config/default.toml, `--print-config`].
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the built-in configuration, with the sources of its defaults.
    #[arg(long)]
    print_config: bool,
    /// Print a JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Append the readings and alarms to the recording as /detector topics
    /// (replacing any from an earlier run).
    #[arg(long)]
    append: bool,
    /// Write the per-train report as a framed binary telegram to this file
    /// [default: none].
    #[arg(long)]
    telegram: Option<PathBuf>,
}

/// The configuration of `--config`, or the built-in one.
pub fn config(path: Option<&Path>) -> Result<Config> {
    let Some(path) = path else {
        return Ok(Config::default());
    };
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| super::input_error(format!("{name}: cannot read the file: {e}")))?;
    Config::from_toml(&name, &text).map_err(|e| super::input_error(e.to_string()))
}

/// A recording read for the detector: its channels and the detector's
/// report of them.
struct Detected {
    recording: detector::Recording<detector::samples::Paged>,
    report: Report,
}

/// The detector's report of the recording at `path`, read in one streaming
/// pass, its channels paged out to a scratch file (memory that does not
/// grow with the recording).
fn detected(path: &Path, config: &Config) -> Result<Detected> {
    let name = path.display().to_string();
    let input = |e: detector::ReadError| super::input_error(e.to_string());
    let recording = detector::read_mcap_file_paged(path, &name).map_err(input)?;
    let report =
        detector::detect(&recording, config).map_err(|e| super::input_error(format!("{name}: {e}")))?;
    detector::reader::scratch_error(&recording, &name).map_err(input)?;
    Ok(Detected { recording, report })
}

pub fn run(args: &DetectArgs) -> Result<()> {
    let Some(recording) = &args.recording else {
        super::print_text(detector::config::DEFAULT_TOML)?;
        return Ok(());
    };
    let config = config(args.config.as_deref())?;
    if let Some(path) = &args.telegram {
        super::check_output(path)?;
    }
    let Detected { report, .. } = detected(recording, &config)?;
    if let Some(path) = &args.telegram {
        let telegram = detector::telegram::Telegram::from_report(&report)?;
        super::write_atomically(path, telegram.encode())?;
    }
    if args.append {
        wildtwin::record::append::detector_topics(recording, &report).map_err(|e| match e {
            wildtwin::record::RecordError::Output(e) => super::input_error(e.to_string()),
            e => e.into(),
        })?;
    }
    if args.json {
        say!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    super::print_text(&table(&report))?;
    if let Some(path) = &args.telegram {
        say!("telegram: {}", path.display());
    }
    if args.append {
        say!(
            "appended /detector/wheels, /detector/train and /detector/log to {}",
            recording.display()
        );
    }
    Ok(())
}

fn kn(n: f64) -> String {
    if n.is_finite() {
        format!("{:.1}", n / 1e3)
    } else {
        "-".into()
    }
}

fn kips(n: f64) -> String {
    if n.is_finite() {
        format!("{:.1}", n / N_PER_KIP)
    } else {
        "-".into()
    }
}

fn fixed(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

/// The per-train table: a row per wheel, a summary line, the issues.
pub fn table(report: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>3} {:>3} {:>3} {:<5} {:>6} {:>7} {:>7} {:>6} {:>7} {:>6} {:>7} {:>5} {:>5}  alarms",
        "car",
        "trk",
        "axl",
        "side",
        "km/h",
        "avg kN",
        "max kN",
        "kips",
        "dyn kN",
        "ratio",
        "acc m/s2",
        "cribs",
        "cov %"
    );
    for w in &report.wheels {
        let _ = writeln!(
            s,
            "{:>3} {:>3} {:>3} {:<5} {:>6} {:>7} {:>7} {:>6} {:>7} {:>6} {:>8} {:>5} {:>5}  {}",
            w.car,
            w.truck,
            w.axle,
            w.side.name(),
            fixed(w.speed_m_s * 3.6, 1),
            kn(w.average_n),
            kn(w.maximum_n),
            kips(w.maximum_n),
            kn(w.dynamic_n),
            fixed(w.dynamic_ratio, 2),
            fixed(w.peak_accel_m_s2, 0),
            w.cribs,
            fixed(100.0 * w.coverage, 0),
            if w.alarms.is_empty() {
                String::new()
            } else {
                format!("** {}", w.alarms.join(", "))
            }
        );
    }
    let t = &report.train;
    let alarms: Vec<String> = report
        .alarm_counts()
        .iter()
        .map(|(l, n)| format!("{l} {n}"))
        .collect();
    if report.wheels.is_empty() {
        let _ = writeln!(
            s,
            "no wheel detected: no crib channel rose above the passage threshold for the time a wheel \
             takes to cross its gauges (a recording that ends before the train reaches the site, or \
             a train too light for the threshold, has none)"
        );
    }
    let _ = writeln!(
        s,
        "{}, {}, {} km/h ({} mph), acceleration {} m/s^2; alarms: {}",
        super::plural(t.axles, "axle"),
        super::plural(t.cars, "car"),
        fixed(t.speed_m_s * 3.6, 1),
        fixed(t.speed_m_s * 3.6 / 1.609344, 1),
        fixed(t.acceleration_m_s2, 3),
        if alarms.is_empty() {
            "no rules".into()
        } else {
            alarms.join(", ")
        }
    );
    for i in &report.issues {
        let _ = writeln!(s, "issue: {i}");
    }
    s
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin evaluate recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap
  wildtwin evaluate recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap --json")]
pub struct EvaluateArgs {
    /// The MCAP recording (with its truth topics).
    recording: PathBuf,
    /// The detector's configuration (TOML), as for `detect` [default: the
    /// built-in detector/config/default.toml].
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print a JSON object instead of the tables.
    #[arg(long)]
    json: bool,
}

fn percent(v: f64) -> String {
    fixed(100.0 * v, 1)
}

pub fn run_evaluate(args: &EvaluateArgs) -> Result<()> {
    let config = config(args.config.as_deref())?;
    let name = args.recording.display().to_string();
    let Detected { recording, report } = detected(&args.recording, &config)?;
    let mut truth = Truth::new(&recording, &report);
    // a damaged file's loss is the detector's issue already
    let facts = read_truth(&args.recording, &name, |rail, wheel, s| truth.add(rail, wheel, s))
        .map_err(|e| super::input_error(e.to_string()))?;
    for (rail, wheel, load) in &facts.static_loads {
        truth.set_static_load(*rail, wheel, *load);
    }
    let evaluation = evaluate(&report, &truth, &config.rules);
    if args.json {
        let out = serde_json::json!({
            "recording": name,
            "train": report.train,
            "wheels": evaluation.wheels,
            "aggregate": evaluation.aggregate,
            "alarms": evaluation.alarms,
            "issues": report.issues,
        });
        say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    say!(
        "{:>3} {:>3} {:>3} {:<5} {:<9} {:>7} {:>7} {:>9} {:>8} {:>8} {:>7} {:>9} {:>12} {:>5}  alarms / truth",
        "car",
        "trk",
        "axl",
        "side",
        "truth",
        "max kN",
        "win kN",
        "max-win %",
        "site kN",
        "max/site",
        "avg kN",
        "static kN",
        "avg-static %",
        "cov %"
    );
    for s in &evaluation.wheels {
        say!(
            "{:>3} {:>3} {:>3} {:<5} {:<9} {:>7} {:>7} {:>9} {:>8} {:>8} {:>7} {:>9} {:>12} {:>5}  {} / {}{}",
            s.car,
            s.truck,
            s.axle,
            s.side.name(),
            s.truth_wheel.as_deref().unwrap_or("-"),
            kn(s.maximum_n),
            kn(s.true_peak_windows_n),
            percent(s.maximum_error),
            kn(s.true_peak_site_n),
            fixed(s.maximum_to_site_peak, 2),
            kn(s.average_n),
            kn(s.static_load_n),
            percent(s.average_error),
            fixed(100.0 * s.coverage, 0),
            if s.alarms.is_empty() {
                "-".into()
            } else {
                s.alarms.join(",")
            },
            if s.truth_alarms.is_empty() {
                "-".into()
            } else {
                s.truth_alarms.join(",")
            },
            if s.id_match {
                ""
            } else {
                "  (numbered differently)"
            }
        );
    }
    say!(
        "win: the true peak while the wheel was inside the windows it was read in; site: on the \
         instrumented stretch, the truth the alarms are labelled by (truth); max-win %, avg-static %: \
         the detector's error against them"
    );
    let a = &evaluation.aggregate;
    say!(
        "wheels: {} simulated crossed the site, {} detected, {} matched, {} numbered right; axles {} of {}",
        a.true_wheels,
        a.detected_wheels,
        a.matched_wheels,
        a.ids_correct,
        a.detected_axles,
        a.true_axles
    );
    if !a.missed_wheels.is_empty() {
        say!("not detected: {}", a.missed_wheels.join(", "));
    }
    say!(
        "maximum vs windows' true peak: mean error {} %, worst {} %; average vs static load: mean {} %, worst {} %",
        percent(a.maximum_error_mean),
        percent(a.maximum_error_worst),
        percent(a.average_error_mean),
        percent(a.average_error_worst)
    );
    for l in &evaluation.alarms {
        if l.scored {
            say!(
                "alarm {}: {} labelled by the truth, {} raised, {} missed, {} false",
                l.level,
                super::plural(l.labelled, "wheel"),
                l.raised,
                l.missed,
                l.false_alarms
            );
        } else {
            say!(
                "alarm {}: {} raised (no truth for {})",
                l.level,
                l.raised,
                l.measure.name()
            );
        }
    }
    for i in &report.issues {
        say!("issue: {i}");
    }
    Ok(())
}
