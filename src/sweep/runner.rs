//! Running a sweep into an output folder, resuming it, sharding it over a
//! cluster's array job, and merging the shards.
//!
//! ```text
//! DIR/manifest.json      the sweep: its name, every run's identity in plan order,
//!                        the dimension columns, and the shard this folder holds
//! DIR/sweep.toml         the spec it was run from
//! DIR/runs/ID.json       one finished run: its values and its wheels' rows (or its error)
//! DIR/recordings/ID.mcap with --recordings
//! DIR/results.csv        the table, rebuilt from runs/ in plan order at the end
//! DIR/results.parquet
//! ```
//!
//! Each run's file is written atomically when the run ends, so a sweep
//! killed at any moment restarts with the runs it finished and runs the
//! rest; the table is rebuilt from the files in plan order, so it does
//! not depend on the order runs finished in, nor on the threads. A shard
//! `I/N` holds the runs whose plan index is `I` modulo `N`, which spreads
//! slow and fast scenarios evenly.

use super::execute::{self, RunStats, WheelRow};
use super::spec::{Run, Spec};
use super::table::Cell;
use super::table::{Row, Table};
use crate::record::write_atomically;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Why a sweep cannot run or merge.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SweepError(pub String);

fn error(what: impl Into<String>) -> SweepError {
    SweepError(what.into())
}

/// Which part of the run list a process runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `I/N`, with `I` from 0 to `N - 1`.
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let bad = || error(format!("--shard {text}: must be I/N with 0 <= I < N (e.g. 0/4)"));
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        Self::new(index, count).map_err(|e| error(format!("--shard {text}: {e}")))
    }

    fn new(index: usize, count: usize) -> Result<Self, String> {
        match (index, count) {
            (_, 0) => Err("the shard count must be at least 1".into()),
            (i, n) if i >= n => Err(format!(
                "shard index {i} is out of range: the indices of {n} shards are 0 to {}",
                n - 1
            )),
            (index, count) => Ok(Self { index, count }),
        }
    }

    /// The shard of an array job, from its environment: Slurm's
    /// `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`, so `--array=1-8`
    /// works too) of `SLURM_ARRAY_TASK_COUNT`, or a Kubernetes Indexed
    /// Job's `JOB_COMPLETION_INDEX` of `WILDTWIN_SHARD_COUNT` (the Job's
    /// `completions`, which Kubernetes does not put in the environment).
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, SweepError> {
        let number = |name: &str| -> Result<Option<usize>, SweepError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| error(format!("environment {name}={v}: must be a whole number"))),
            }
        };
        let (index, count, from) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = number("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                error("environment SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not")
            })?;
            let index = id.checked_sub(min).ok_or_else(|| {
                error(format!(
                    "environment SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}"
                ))
            })?;
            (index, count, "SLURM_ARRAY_TASK_ID")
        } else if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let count = number("WILDTWIN_SHARD_COUNT")?.ok_or_else(|| {
                error("environment JOB_COMPLETION_INDEX is set but WILDTWIN_SHARD_COUNT (the Job's completions) is not")
            })?;
            (index, count, "JOB_COMPLETION_INDEX")
        } else {
            return Ok(None);
        };
        Self::new(index, count)
            .map(Some)
            .map_err(|e| error(format!("the shard from {from}: {e}")))
    }

    pub fn owns(&self, run: &Run) -> bool {
        run.index % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A dimension column of the results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColumnInfo {
    pub name: String,
    pub numeric: bool,
}

/// What an output folder holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub sweep: String,
    pub wildtwin: String,
    /// Every run's identity, in plan order.
    pub runs: Vec<String>,
    pub columns: Vec<ColumnInfo>,
    /// The part of the runs this folder holds (`None`: merged, all).
    pub shard: Option<Shard>,
}

impl Manifest {
    pub fn of(spec: &Spec, plan: &[Run], shard: Option<Shard>) -> Self {
        let columns = spec
            .columns()
            .into_iter()
            .enumerate()
            .map(|(k, name)| ColumnInfo {
                numeric: plan.iter().all(|r| matches!(r.values[k], Cell::Number(_))),
                name,
            })
            .collect();
        Self {
            sweep: spec.name.clone(),
            wildtwin: env!("CARGO_PKG_VERSION").to_string(),
            runs: plan.iter().map(Run::id_hex).collect(),
            columns,
            shard,
        }
    }

    fn read(dir: &Path) -> Result<Option<Self>, SweepError> {
        let path = dir.join("manifest.json");
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| error(format!("{}: not a wildtwin sweep manifest: {e}", path.display()))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(error(format!("{}: {e}", path.display()))),
        }
    }

    /// Whether `other` is the same sweep (the same runs in the same order).
    fn same_sweep(&self, other: &Manifest) -> bool {
        self.runs == other.runs && self.columns == other.columns
    }
}

/// A finished run, as `runs/ID.json` holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub id: String,
    pub index: usize,
    pub values: Vec<Cell>,
    pub speed_km_h: f64,
    pub rows: Vec<WheelRow>,
    pub stats: RunStats,
    /// Why the run failed (then it has no rows).
    pub error: Option<String>,
    /// Wall time of the run (s): not part of the results.
    pub wall_s: f64,
}

/// Make `dir` the output folder of `manifest`'s sweep, or check that it
/// already is one (for a restart). Returns the runs already finished.
pub fn prepare(
    dir: &Path,
    manifest: &Manifest,
    spec_text: &str,
) -> Result<BTreeMap<String, RunRecord>, SweepError> {
    let io = |p: &Path, e: std::io::Error| error(format!("{}: {e}", p.display()));
    match Manifest::read(dir)? {
        Some(found) if !found.same_sweep(manifest) => {
            return Err(error(format!(
                "{}: holds a different sweep (`{}`, {} runs; this one is `{}`, {} runs): give another --out \
                 or remove the folder",
                dir.display(),
                found.sweep,
                found.runs.len(),
                manifest.sweep,
                manifest.runs.len()
            )));
        }
        Some(found) if found.shard != manifest.shard => {
            let name = |s: Option<Shard>| s.map_or("all (merged)".to_string(), |s| format!("shard {s}"));
            return Err(error(format!(
                "{}: holds {} of this sweep, not {}: give each shard its own --out",
                dir.display(),
                name(found.shard),
                name(manifest.shard)
            )));
        }
        Some(_) => {}
        None => {
            if dir.exists() && std::fs::read_dir(dir).map_err(|e| io(dir, e))?.next().is_some() {
                return Err(error(format!(
                    "{}: is not empty and holds no sweep (no manifest.json): give another --out",
                    dir.display()
                )));
            }
            std::fs::create_dir_all(dir.join("runs")).map_err(|e| io(dir, e))?;
            write(&dir.join("sweep.toml"), spec_text.as_bytes())?;
            let json = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
            write(&dir.join("manifest.json"), json.as_bytes())?;
        }
    }
    std::fs::create_dir_all(dir.join("runs")).map_err(|e| io(dir, e))?;
    finished_runs(dir, &manifest.runs)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    write_atomically(path, bytes).map_err(|e| error(e.to_string()))
}

/// The finished runs in `dir/runs` that belong to `runs` (the plan's
/// identities in plan order); a file left half-written by a kill
/// (`*.partial`) is removed. A record is trusted only if the identity and
/// the plan index inside it agree with its file name and with the plan (a
/// record copied over another's name would otherwise stand for a run it is
/// not).
fn finished_runs(dir: &Path, runs: &[String]) -> Result<BTreeMap<String, RunRecord>, SweepError> {
    let folder = dir.join("runs");
    let mut out = BTreeMap::new();
    let entries = std::fs::read_dir(&folder).map_err(|e| error(format!("{}: {e}", folder.display())))?;
    for entry in entries {
        let path = entry
            .map_err(|e| error(format!("{}: {e}", folder.display())))?
            .path();
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name.ends_with(".partial") {
            let _ = std::fs::remove_file(&path);
            continue;
        }
        let Some(id) = name.strip_suffix(".json") else {
            continue;
        };
        if !runs.iter().any(|r| r == id) {
            return Err(error(format!(
                "{}: is not a run of this sweep (its identity is not in the manifest)",
                path.display()
            )));
        }
        let text = std::fs::read_to_string(&path).map_err(|e| error(format!("{}: {e}", path.display())))?;
        let record: RunRecord = serde_json::from_str(&text).map_err(|e| {
            error(format!(
                "{}: not a run record: {e}; remove it to run it again",
                path.display()
            ))
        })?;
        if record.id != id || runs.get(record.index).map(String::as_str) != Some(id) {
            return Err(error(format!(
                "{}: holds the record of run {} (identity {}), but its name says identity {id}{}; \
                 a record copied or renamed: remove it to run it again",
                path.display(),
                record.index,
                record.id,
                runs.iter()
                    .position(|r| r == id)
                    .map_or(String::new(), |k| format!(", run {k} of the plan"))
            )));
        }
        out.insert(id.to_string(), record);
    }
    Ok(out)
}

/// What a call of [`run`] did.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    pub ran: usize,
    pub skipped: usize,
    /// `(plan index, error)` of the runs that failed.
    pub failed: Vec<(usize, String)>,
    pub wall_s: f64,
}

/// How a sweep is driven: a count of the runs finished, and a stop request
/// (a signal) after which no run starts while those in flight finish, so
/// that the folder resumes where it stopped.
#[derive(Debug, Default)]
pub struct SweepControl {
    pub done: AtomicUsize,
    pub stop: Arc<AtomicBool>,
}

/// Run the runs of `todo` not in `finished` on `threads` threads (0: one
/// per core), each writing its record into `dir/runs` (and its recording
/// into `dir/recordings` with `recordings`), until done or stopped
/// ([`SweepControl`]). Then rebuild the folder's table.
pub fn run(
    dir: &Path,
    manifest: &Manifest,
    todo: &[Run],
    finished: &BTreeMap<String, RunRecord>,
    threads: usize,
    recordings: bool,
    control: &SweepControl,
) -> Result<Summary, SweepError> {
    let started = Instant::now();
    let pending: Vec<&Run> = todo
        .iter()
        .filter(|r| !finished.contains_key(&r.id_hex()))
        .collect();
    if recordings {
        std::fs::create_dir_all(dir.join("recordings"))
            .map_err(|e| error(format!("{}: {e}", dir.join("recordings").display())))?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| error(format!("cannot start the threads: {e}")))?;
    let failures = pool.install(|| {
        pending
            .par_iter()
            .map(|run| -> Result<Option<(usize, String)>, SweepError> {
                if control.stop.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                let record = run_one(dir, run, recordings);
                let failure = record.error.clone().map(|e| (run.index, e));
                let json = serde_json::to_string(&record).expect("a run record serialises");
                write(
                    &dir.join("runs").join(format!("{}.json", record.id)),
                    json.as_bytes(),
                )?;
                control.done.fetch_add(1, Ordering::Relaxed);
                Ok(failure)
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    assemble(dir, manifest)?;
    Ok(Summary {
        ran: control.done.load(Ordering::Relaxed),
        skipped: todo.len() - pending.len(),
        failed: failures.into_iter().flatten().collect(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

fn run_one(dir: &Path, run: &Run, recordings: bool) -> RunRecord {
    let started = Instant::now();
    let recording: Option<PathBuf> =
        recordings.then(|| dir.join("recordings").join(format!("{}.mcap", run.id_hex())));
    let (rows, stats, error) = match execute::run(&run.scenario, recording.as_deref()) {
        Ok((rows, stats)) => (rows, stats, None),
        Err(e) => (Vec::new(), RunStats::default(), Some(e.0)),
    };
    RunRecord {
        id: run.id_hex(),
        index: run.index,
        values: run.values.clone(),
        speed_km_h: run.scenario.speed_km_h,
        rows,
        stats,
        error,
        wall_s: started.elapsed().as_secs_f64(),
    }
}

/// The table of the runs finished in `dir`, in plan order.
pub fn table(dir: &Path, manifest: &Manifest) -> Result<Table, SweepError> {
    let records = finished_runs(dir, &manifest.runs)?;
    let mut ordered: Vec<&RunRecord> = records.values().collect();
    ordered.sort_by_key(|r| r.index);
    let rows = ordered
        .into_iter()
        .flat_map(|r| {
            r.rows.iter().map(|w| Row {
                run_id: r.id.clone(),
                run: r.index,
                values: r.values.clone(),
                speed_km_h: r.speed_km_h,
                wheel: w.clone(),
            })
        })
        .collect();
    Ok(Table {
        dimensions: manifest
            .columns
            .iter()
            .map(|c| (c.name.clone(), c.numeric))
            .collect(),
        rows,
    })
}

/// Rebuild `dir/results.csv` and `dir/results.parquet` from its runs.
pub fn assemble(dir: &Path, manifest: &Manifest) -> Result<Table, SweepError> {
    let table = table(dir, manifest)?;
    write(&dir.join("results.csv"), table.csv().as_bytes())?;
    let parquet = table
        .parquet()
        .map_err(|e| error(format!("{}: {e}", dir.join("results.parquet").display())))?;
    write(&dir.join("results.parquet"), &parquet)?;
    Ok(table)
}

/// The manifest of an output folder.
pub fn manifest(dir: &Path) -> Result<Manifest, SweepError> {
    Manifest::read(dir)?.ok_or_else(|| error(format!("{}: holds no sweep (no manifest.json)", dir.display())))
}

/// Join the shard folders `dirs` into `out`, checking that they are of one
/// sweep and hold every run exactly once.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Table, SweepError> {
    let first = dirs
        .first()
        .ok_or_else(|| error("sweep merge: give the shard folders to merge"))?;
    let base = manifest(first)?;
    let mut owner: BTreeMap<String, (&Path, RunRecord)> = BTreeMap::new();
    for dir in dirs {
        let m = manifest(dir)?;
        if !m.same_sweep(&base) {
            return Err(error(format!(
                "{}: holds sweep `{}` ({} runs), not the sweep of {} (`{}`, {} runs)",
                dir.display(),
                m.sweep,
                m.runs.len(),
                first.display(),
                base.sweep,
                base.runs.len()
            )));
        }
        for (id, record) in finished_runs(dir, &m.runs)? {
            if let Some((other, _)) = owner.get(&id) {
                return Err(error(format!(
                    "run {} (identity {id}) is in both {} and {}: each run must be in one shard",
                    record.index,
                    other.display(),
                    dir.display()
                )));
            }
            owner.insert(id, (dir.as_path(), record));
        }
    }
    let missing: Vec<(usize, &String)> = base
        .runs
        .iter()
        .enumerate()
        .filter(|(_, id)| !owner.contains_key(*id))
        .collect();
    if let Some((index, id)) = missing.first() {
        return Err(error(format!(
            "{} of {} runs are in none of the folders, the first run {index} (identity {id}): run its shard \
             again (it resumes)",
            missing.len(),
            base.runs.len()
        )));
    }
    let merged = Manifest { shard: None, ..base };
    let spec_text = std::fs::read_to_string(first.join("sweep.toml"))
        .map_err(|e| error(format!("{}: {e}", first.join("sweep.toml").display())))?;
    prepare(out, &merged, &spec_text)?;
    for (id, (_, record)) in &owner {
        let json = serde_json::to_string(record).expect("a run record serialises");
        write(&out.join("runs").join(format!("{id}.json")), json.as_bytes())?;
    }
    assemble(out, &merged)
}
