//! `wildtwin sweep plan|run|merge` and `wildtwin tune`: many passes into a
//! results table, on one machine or as shards of an array job, and the
//! alarm thresholds tuned on the table.

use super::{input_error, progress};
use anyhow::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use wildtwin::scenario::{BuiltIn, OnDisk};
use wildtwin::sweep::runner::{self, Manifest, Shard};
use wildtwin::sweep::spec::{Run, Spec};
use wildtwin::sweep::tune::{self, Results};
use wildtwin::sweep::{EXAMPLE, report};

#[derive(clap::Subcommand)]
pub enum SweepCommand {
    /// List the runs a sweep expands to, with their identities.
    Plan(PlanArgs),
    /// Run a sweep's passes on every core into an output folder (CSV and
    /// Parquet results); a restart skips the runs already done.
    Run(RunArgs),
    /// Join shard folders into one, checking every run is there once.
    Merge(MergeArgs),
}

#[derive(clap::Args)]
pub struct SpecArgs {
    /// The sweep file (sweeps/*.toml) [default: the built-in
    /// sweeps/flats-example.toml].
    spec: Option<PathBuf>,
    /// Run only shard I of N (0 <= I < N): the runs whose index is I
    /// modulo N [default: from SLURM_ARRAY_TASK_ID and
    /// SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX and
    /// WILDTWIN_SHARD_COUNT, else all runs].
    #[arg(long)]
    shard: Option<String>,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin sweep plan                        # the built-in example's 288 runs
  wildtwin sweep plan sweeps/track-and-sensors.toml --shard 0/4 --json")]
pub struct PlanArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin sweep run sweeps/flats-quick.toml # two passes, to try the machinery
  wildtwin sweep run --out sweep-results/flats --threads 2   # the example: about 20 min
  wildtwin sweep run sweeps/flats-quick.toml --shard 1/2 --recordings")]
pub struct RunArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// The output folder [default: sweep-results/NAME, or
    /// sweep-results/NAME-shard-I-of-N for a shard].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Threads; 0 is one per core. The results do not depend on it
    /// [default: one per core].
    #[arg(long, default_value_t = 0, hide_default_value = true)]
    threads: usize,
    /// Also write each run's MCAP recording into OUT/recordings/.
    #[arg(long)]
    recordings: bool,
    /// Progress bar on stderr: auto (when stderr is a terminal), always or never.
    #[arg(long, default_value = "auto", value_parser = ["auto", "always", "never"])]
    progress: String,
    /// Stop after this many runs (the folder resumes later) [default: none,
    /// every run].
    #[arg(long)]
    limit: Option<usize>,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin sweep run sweeps/flats-quick.toml --shard 0/2
  wildtwin sweep run sweeps/flats-quick.toml --shard 1/2
  wildtwin sweep merge sweep-results/flats-quick-shard-0-of-2 sweep-results/flats-quick-shard-1-of-2 --out sweep-results/flats-quick-merged")]
pub struct MergeArgs {
    /// The shard folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// The merged folder.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  wildtwin sweep run sweeps/flats-quick.toml
  wildtwin tune sweep-results/flats-quick    # ROC, thresholds, report.html
  wildtwin tune sweep-results/flats-quick/results.csv --miss-rate 0.01 --json")]
pub struct TuneArgs {
    /// A sweep's output folder, or its results.csv.
    results: PathBuf,
    /// The detector configuration whose alarm rules to tune [default: the
    /// built-in rules].
    #[arg(long)]
    config: Option<PathBuf>,
    /// The share of labelled wheels the recommended threshold may miss.
    #[arg(long, default_value_t = 0.05)]
    miss_rate: f64,
    /// The HTML report [default: report.html beside the results].
    #[arg(long)]
    html: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// The spec and its plan.
fn load(args: &SpecArgs) -> Result<(Spec, Vec<Run>)> {
    let spec = match &args.spec {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| input_error(format!("{}: cannot read: {e}", path.display())))?;
            let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
            Spec::parse(&text, &path.display().to_string(), &OnDisk(dir))
        }
        None => Spec::parse(EXAMPLE.1, &format!("sweeps/{} (built in)", EXAMPLE.0), &BuiltIn),
    }
    .map_err(|e| input_error(e.to_string()))?;
    let plan = spec.plan().map_err(|e| input_error(e.to_string()))?;
    Ok((spec, plan))
}

/// The shard of `--shard` or of the array job's environment.
fn shard(args: &SpecArgs) -> Result<Option<Shard>> {
    match &args.shard {
        Some(s) => Shard::parse(s).map(Some),
        None => Shard::from_env(|k| std::env::var(k).ok()),
    }
    .map_err(|e| input_error(e.to_string()))
}

pub fn run(command: &SweepCommand) -> Result<()> {
    match command {
        SweepCommand::Plan(args) => plan(args),
        SweepCommand::Run(args) => run_sweep(args),
        SweepCommand::Merge(args) => merge(args),
    }
}

fn plan(args: &PlanArgs) -> Result<()> {
    let (spec, plan) = load(&args.spec)?;
    let shard = shard(&args.spec)?.unwrap_or(Shard::ALL);
    let runs: Vec<&Run> = plan.iter().filter(|r| shard.owns(r)).collect();
    let columns = spec.columns();
    if args.json {
        let list: Vec<serde_json::Value> = runs
            .iter()
            .map(|r| {
                let values: serde_json::Map<String, serde_json::Value> = columns
                    .iter()
                    .zip(&r.values)
                    .map(|(c, v)| (c.clone(), serde_json::to_value(v).expect("a value serialises")))
                    .collect();
                serde_json::json!({
                    "run": r.index, "id": r.id_hex(), "draw": r.draw,
                    "speed_km_h": r.scenario.speed_km_h, "values": values,
                })
            })
            .collect();
        let out = serde_json::json!({
            "sweep": spec.name, "file": spec.file, "runs_in_sweep": plan.len(),
            "shard": shard.to_string(), "runs": list,
        });
        say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    say!(
        "sweep `{}` ({}): {} runs{}",
        spec.name,
        spec.file,
        plan.len(),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!("; shard {shard} holds {}", runs.len())
        }
    );
    let mut header = format!("{:>6} {:>16} {:>10}", "run", "id", "km/h");
    for c in &columns {
        let _ = write!(header, " {c:>12}");
    }
    say!("{header}");
    for r in runs {
        let mut line = format!(
            "{:>6} {:>16} {:>10.1}",
            r.index,
            r.id_hex(),
            r.scenario.speed_km_h
        );
        for v in &r.values {
            let _ = write!(line, " {:>12}", v.short());
        }
        say!("{line}");
    }
    Ok(())
}

fn run_sweep(args: &RunArgs) -> Result<()> {
    let (spec, plan) = load(&args.spec)?;
    let shard = shard(&args.spec)?;
    let out = args.out.clone().unwrap_or_else(|| {
        let name = match shard {
            Some(s) => format!("{}-shard-{}-of-{}", spec.name, s.index, s.count),
            None => spec.name.clone(),
        };
        PathBuf::from("sweep-results").join(name)
    });
    let manifest = Manifest::of(&spec, &plan, shard);
    let finished = runner::prepare(&out, &manifest, &spec.text).map_err(|e| input_error(e.to_string()))?;
    let mine: Vec<Run> = plan
        .into_iter()
        .filter(|r| shard.unwrap_or(Shard::ALL).owns(r))
        .collect();
    let pending: Vec<Run> = {
        let left = mine
            .iter()
            .filter(|r| !finished.contains_key(&r.id_hex()))
            .cloned();
        match args.limit {
            Some(n) => left.take(n).collect(),
            None => left.collect(),
        }
    };
    let total = pending.len();
    // a signal lets the runs in flight finish and starts no more
    let control = runner::SweepControl::default();
    let signal = super::stop_on_signals(&control.stop)?;
    let over = AtomicBool::new(false);
    let summary = std::thread::scope(|scope| {
        if let Some(always) = progress::mode(&args.progress) {
            let bar = progress::Bar {
                done: &control.done,
                finished: &over,
                total,
                what: |n, seconds| {
                    format!(
                        "{n}/{total} runs, {:.2} runs/min",
                        n as f64 / seconds.max(1e-9) * 60.0
                    )
                },
            };
            scope.spawn(move || bar.draw(always));
        }
        let r = runner::run(
            &out,
            &manifest,
            &pending,
            &finished,
            args.threads,
            args.recordings,
            &control,
        );
        over.store(true, Ordering::Relaxed);
        r
    })?;
    let left = mine.len() - finished.len() - summary.ran;
    say!(
        "sweep `{}`{}: {} done now, {} were done before, {} left; {:.1} s wall, {:.2} runs/s",
        spec.name,
        shard.map_or(String::new(), |s| format!(" shard {s}")),
        super::plural(summary.ran, "run"),
        finished.len(),
        left,
        summary.wall_s,
        summary.ran as f64 / summary.wall_s.max(1e-9)
    );
    say!(
        "results: {}, {}",
        out.join("results.csv").display(),
        out.join("results.parquet").display()
    );
    for (index, e) in &summary.failed {
        eprintln!("run {index} failed: {e}");
    }
    if !summary.failed.is_empty() {
        anyhow::bail!(
            "{} of {} runs failed (their records say why)",
            summary.failed.len(),
            summary.ran
        );
    }
    if control.stop.load(Ordering::Relaxed) {
        return Err(super::Interrupted {
            signal: signal.load(Ordering::Relaxed) as i32,
            done: format!(
                "{} of {total}; the runs in flight finished, and the folder resumes where it stopped",
                super::plural(summary.ran, "run")
            ),
        }
        .into());
    }
    Ok(())
}

fn merge(args: &MergeArgs) -> Result<()> {
    let table = runner::merge(&args.dirs, &args.out).map_err(|e| input_error(e.to_string()))?;
    let runs: std::collections::BTreeSet<usize> = table.rows.iter().map(|r| r.run).collect();
    say!(
        "merged {} folders: {} runs, {} rows into {}",
        args.dirs.len(),
        runs.len(),
        table.rows.len(),
        args.out.join("results.csv").display()
    );
    Ok(())
}

pub fn tune(args: &TuneArgs) -> Result<()> {
    let csv = if args.results.is_dir() {
        args.results.join("results.csv")
    } else {
        args.results.clone()
    };
    let name = csv.display().to_string();
    let text = std::fs::read_to_string(&csv).map_err(|e| input_error(format!("{name}: cannot read: {e}")))?;
    let results = Results::parse(&text, &name).map_err(input_error)?;
    if !(args.miss_rate > 0.0 && args.miss_rate < 1.0) {
        return Err(input_error(format!(
            "--miss-rate must be between 0 and 1 (got {})",
            args.miss_rate
        )));
    }
    let config = super::detect::config(args.config.as_deref())?;
    let tuning = tune::tune(&results, &config.rules, args.miss_rate);
    let html_path = args
        .html
        .clone()
        .unwrap_or_else(|| csv.parent().unwrap_or(Path::new(".")).join("report.html"));
    let page = report::html(&results, &tuning, &name);
    super::write_atomically(&html_path, page)?;
    if args.json {
        let mut value = serde_json::to_value(&tuning)?;
        value["report"] = serde_json::json!(html_path.display().to_string());
        say!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    say!(
        "{} wheels from {name}; recommended thresholds miss under {:.1}% of the labelled wheels",
        tuning.wheels,
        args.miss_rate * 100.0
    );
    say!(
        "{:<24} {:>9} {:>16} {:>8} {:>8} {:>8} {:>8} {:>16} {:>8} {:>8}",
        "rule",
        "measure",
        "threshold",
        "label",
        "missed",
        "false",
        "DR %",
        "recommended",
        "DR %",
        "FAR %"
    );
    let value = |x: f64, unit: &str| {
        if unit == "N" {
            format!("{:.1} kips", x / detector::N_PER_KIP)
        } else {
            format!("{x:.3}")
        }
    };
    let pct = |r: Option<f64>| r.map_or("-".into(), |r| format!("{:.1}", r * 100.0));
    for r in &tuning.rules {
        say!(
            "{:<24} {:>9} {:>16} {:>8} {:>8} {:>8} {:>8} {:>16} {:>8} {:>8}",
            r.name,
            r.measure,
            value(r.threshold_n, &r.unit),
            r.labelled,
            r.confusion.missed,
            r.confusion.false_alarms,
            pct(r.detection_rate),
            r.recommended_threshold_n
                .map_or("-".into(), |t| value(t, &r.unit)),
            pct(r.recommended_detection_rate),
            pct(r.recommended_false_alarm_rate)
        );
    }
    if !tuning.not_tuned.is_empty() {
        say!("not tuned (no truth label): {}", tuning.not_tuned.join(", "));
    }
    say!("report: {}", html_path.display());
    Ok(())
}
