//! Sweep specifications (`sweeps/*.toml`): a base scenario, grid and random
//! dimensions over it, and their expansion into runs, each with a stable
//! identity.
//!
//! ```toml
//! [sweep]
//! name = "flats-example"
//! seed = 1                 # of the random dimensions
//! draws = 0                # random draws per grid point (0 with no [[random]])
//! max_runs = 1000000       # optional: the most runs it may expand to (counted first)
//!
//! [base]
//! site = "../sites/cp-mountain-sub.toml"       # relative to this file
//! consist = "../consists/cp-test-wheelset.toml"
//! detector = "detector.toml"                   # optional: the built-in configuration
//! speed_km_h = 88.5
//! dt_s = 5.0e-5
//! approach_ties = "rigid"                      # optional: the site's
//! window_ties = 40                             # optional: the train's own
//! start_m = 1.0                                # optional: the leading axle's start (m, tie 0 at 0);
//! distance_m = 8.4                             #   and the run's length (default: the whole site)
//!
//! [[grid]]                 # one value per run from each grid dimension
//! name = "flat_mm"         # its column in the results
//! key = "consist.wheel.0.length_mm"
//! values = [50.0, 75.0]    # or range = { from = 0.0, step = 15.0, count = 24 }
//!
//! [[grid]]                 # or cases, each setting several keys
//! name = "load"
//! cases = [{ label = "loaded", set = { "consist.car.0.load" = "loaded" } }]
//!
//! [[random]]               # drawn `draws` times for every grid point
//! name = "pad_stiffness"
//! key = "site.pad.stiffness_n_per_m"
//! uniform = [1.0e8, 3.0e8] # or log_uniform = [a, b], or choice = [...]
//! ```
//!
//! The base is a scenario file ([`crate::scenario`]): a missing run key
//! takes its default. A key is a dotted path into one of the base
//! documents, `site.`, `consist.` or `detector.` (a number steps into an
//! array: `consist.wheel.0`), or one of the scenario's own keys
//! ([`crate::scenario::Key`]: `speed_km_h`, `dt_s`, `approach_ties`,
//! `rails`, `tie_model`, `wheelsets`, `window_ties`, `elements_per_span`, `start_m`, `distance_m`,
//! `duration_s`, `rail_defects`, `contact`, `springs`). Every run's documents are parsed and
//! validated when the sweep is planned, so a bad value is found before any
//! run starts, and named with its dimension.
//!
//! The runs are the grid's cartesian product (the last dimension varying
//! fastest), each repeated for draws 0..`draws`. Draw `d` takes its values
//! from its own generator (SplitMix64 seeded by the sweep's seed and `d`),
//! the same at every grid point: the grid points are compared on common
//! random numbers.
//!
//! A run's identity is its scenario's ([`Scenario::identity`]): the
//! CRC-64/XZ of every document after its overrides, keys sorted, numbers
//! in Rust's shortest round-trip form, then the run's keys. The same
//! scenario has the same identity in any sweep, whatever its file names or
//! its order.

use super::table::{Cell, reserved_names};
use crate::model::irregularity::SplitMix64;
use crate::scenario::{DOCUMENTS, Files, Key, Scenario, Source};
use std::path::PathBuf;

/// The scenario keys a dimension may set besides the documents' keys.
fn run_keys() -> Vec<&'static str> {
    Key::ALL.iter().map(|k| k.name()).collect()
}

/// A sweep specification that breaks a rule.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {what}")]
pub struct SpecError {
    pub file: String,
    pub what: String,
}

/// One of the base documents, as TOML, with the file it came from.
#[derive(Clone, Debug)]
pub struct Document {
    /// The file as messages name it.
    pub name: String,
    pub table: toml::Table,
    /// Where the document's relative paths (wheel profiles) start.
    pub dir: PathBuf,
}

/// One setting of a dimension: its label in the results and the keys it
/// sets.
#[derive(Clone, Debug)]
struct Level {
    cell: Cell,
    set: Vec<(String, toml::Value)>,
}

/// A grid dimension: its name and levels.
#[derive(Clone, Debug)]
struct GridDimension {
    name: String,
    levels: Vec<Level>,
}

/// The most runs a sweep may expand to unless its `sweep.max_runs` says
/// otherwise: a million passes is months of a cluster's time at the
/// example's 0.25 passes a second a core (engineering judgement), and the
/// plan of a sweep is built in memory.
pub const DEFAULT_MAX_RUNS: usize = 1_000_000;

/// How a random dimension draws.
#[derive(Clone, Debug)]
enum Law {
    Uniform(f64, f64),
    LogUniform(f64, f64),
    Choice(Vec<toml::Value>),
}

#[derive(Clone, Debug)]
struct RandomDimension {
    name: String,
    key: String,
    law: Law,
}

/// A parsed sweep specification.
#[derive(Clone, Debug)]
pub struct Spec {
    pub file: String,
    pub name: String,
    pub seed: u64,
    pub draws: usize,
    /// The most runs it may expand to ([`DEFAULT_MAX_RUNS`]).
    pub max_runs: usize,
    pub text: String,
    site: Document,
    consist: Document,
    detector: Document,
    run: toml::Table,
    grid: Vec<GridDimension>,
    random: Vec<RandomDimension>,
}

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Run {
    /// Its place in the plan, from 0.
    pub index: usize,
    /// CRC-64/XZ of the canonical scenario.
    pub id: u64,
    /// The random draw it belongs to (0 without random dimensions).
    pub draw: usize,
    /// The value of every dimension, in the order of [`Spec::columns`].
    pub values: Vec<Cell>,
    pub scenario: Scenario,
}

impl Run {
    /// The identity as 16 hex digits, as results and file names carry it.
    pub fn id_hex(&self) -> String {
        format!("{:016x}", self.id)
    }
}

impl Spec {
    /// Parse a spec; `files` finds its base documents.
    pub fn parse(text: &str, file: &str, files: &dyn Files) -> Result<Self, SpecError> {
        let err = |what: String| SpecError {
            file: file.to_string(),
            what,
        };
        let root: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            err(format!(
                "{}{}",
                e.message(),
                crate::scenario::file::location(text, e.span())
            ))
        })?;
        check_keys(&root, "", &["sweep", "base", "grid", "random", "report"]).map_err(err)?;
        let sweep = table(&root, "sweep").map_err(err)?;
        check_keys(
            sweep,
            "sweep.",
            &["name", "description", "seed", "draws", "max_runs"],
        )
        .map_err(err)?;
        let name = match sweep.get("name") {
            Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
            _ => return Err(err("key `sweep.name`: must be a non-empty string".into())),
        };
        if sweep.get("description").is_some_and(|d| !d.is_str()) {
            return Err(err("key `sweep.description`: must be a string".into()));
        }
        let seed = integer(sweep, "sweep.seed", "seed", Some(0)).map_err(err)? as u64;
        let max_runs =
            integer(sweep, "sweep.max_runs", "max_runs", Some(DEFAULT_MAX_RUNS as i64)).map_err(err)?;
        let max_runs = usize::try_from(max_runs)
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| err(format!("key `sweep.max_runs` = {max_runs}: must be at least 1")))?;
        let draws = integer(sweep, "sweep.draws", "draws", Some(0)).map_err(err)? as usize;
        if draws > max_runs {
            return Err(err(format!(
                "key `sweep.draws` = {draws}: more runs than the limit of {max_runs} \
                 (`sweep.max_runs` raises it on purpose)"
            )));
        }
        let base = table(&root, "base").map_err(err)?;
        let base_keys: Vec<&str> = DOCUMENTS.into_iter().chain(run_keys()).collect();
        check_keys(base, "base.", &base_keys).map_err(err)?;
        let document = |key: &str| -> Result<Option<Document>, SpecError> {
            let Some(v) = base.get(key) else { return Ok(None) };
            let path = v
                .as_str()
                .ok_or_else(|| err(format!("key `base.{key}`: must be a file path (string)")))?;
            let source = files
                .read(path)
                .map_err(|e| err(format!("key `base.{key}`: {e}")))?;
            let table = source
                .text
                .parse::<toml::Table>()
                .map_err(|e| err(format!("key `base.{key}`: {}: {}", source.name, e.message())))?;
            Ok(Some(Document {
                name: source.name,
                table,
                dir: source.dir,
            }))
        };
        let required =
            |key: &str| document(key)?.ok_or_else(|| err(format!("key `base.{key}`: missing (a file path)")));
        let site = required("site")?;
        let consist = required("consist")?;
        // without a file, the built-in configuration is the base, so that a
        // dimension may set any of its keys
        let detector = match document("detector")? {
            Some(d) => d,
            None => {
                let built_in = Source::default_detector();
                Document {
                    name: built_in.name,
                    table: built_in.text.parse().expect("the built-in configuration is TOML"),
                    dir: built_in.dir,
                }
            }
        };
        let run: toml::Table = base
            .iter()
            .filter(|(k, _)| Key::from_name(k).is_some())
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let grid = dimensions(&root, "grid", |t, i| grid_dimension(t, i, max_runs)).map_err(err)?;
        let random = dimensions(&root, "random", random_dimension).map_err(err)?;
        match (random.is_empty(), draws) {
            (false, 0) => {
                return Err(err(
                    "key `sweep.draws`: must be at least 1 when there are [[random]] dimensions".into(),
                ));
            }
            (true, d) if d > 0 => {
                return Err(err(format!(
                    "key `sweep.draws`: is {d}, but there is no [[random]] dimension to draw"
                )));
            }
            _ => {}
        }
        let mut names: Vec<&str> = Vec::new();
        for n in grid.iter().map(|g| &g.name).chain(random.iter().map(|r| &r.name)) {
            if names.contains(&n.as_str()) {
                return Err(err(format!("dimension `{n}`: named twice")));
            }
            names.push(n);
        }
        Ok(Self {
            file: file.to_string(),
            name,
            seed,
            draws,
            max_runs,
            text: text.to_string(),
            site,
            consist,
            detector,
            run,
            grid,
            random,
        })
    }

    /// The names of the dimension columns, in the order of
    /// [`Run::values`]: the grid's, then the random ones'. A dimension
    /// that sets the speed and is named `speed_km_h` has no column of its
    /// own (the results carry every run's speed).
    pub fn columns(&self) -> Vec<String> {
        self.dimension_names().filter(|n| n != "speed_km_h").collect()
    }

    fn dimension_names(&self) -> impl Iterator<Item = String> + '_ {
        self.grid
            .iter()
            .map(|g| g.name.clone())
            .chain(self.random.iter().map(|r| r.name.clone()))
    }

    /// Names of the grid dimensions whose values are all text (the
    /// categories the report draws a series for).
    pub fn categories(&self) -> Vec<String> {
        self.grid
            .iter()
            .filter(|g| g.levels.iter().all(|l| matches!(l.cell, Cell::Text(_))))
            .map(|g| g.name.clone())
            .collect()
    }

    /// Names of the grid dimensions with numeric values, other than the
    /// speed (the report plots the reading against each).
    pub fn numeric(&self) -> Vec<String> {
        self.grid
            .iter()
            .filter(|g| g.name != "speed_km_h")
            .filter(|g| g.levels.iter().all(|l| matches!(l.cell, Cell::Number(_))))
            .map(|g| g.name.clone())
            .chain(
                self.random
                    .iter()
                    .filter(|r| !matches!(r.law, Law::Choice(_)))
                    .map(|r| r.name.clone()),
            )
            .collect()
    }

    /// How many runs it expands to, counted without building them: `None`
    /// above [`Self::max_runs`].
    pub fn run_count(&self) -> Option<usize> {
        let points = self
            .grid
            .iter()
            .try_fold(1usize, |n, g| n.checked_mul(g.levels.len()))?;
        points
            .checked_mul(self.draws.max(1))
            .filter(|&n| n <= self.max_runs)
    }

    /// Expand into runs, each scenario resolved and validated.
    pub fn plan(&self) -> Result<Vec<Run>, SpecError> {
        let err = |what: String| SpecError {
            file: self.file.clone(),
            what,
        };
        let total = self.run_count().ok_or_else(|| {
            err(format!(
                "expands to more than {} runs, the limit (counted, not built): split it into several \
                 sweeps, or raise `sweep.max_runs` on purpose",
                self.max_runs
            ))
        })?;
        let points = total / self.draws.max(1);
        let draws = self.draws.max(1);
        let keep_speed_column = |name: &str| name != "speed_km_h";
        let mut runs = Vec::with_capacity(total);
        for point in 0..points {
            let levels = self.levels_of(point);
            for draw in 0..draws {
                let mut sets: Vec<(&str, String, toml::Value)> = Vec::new();
                let mut values = Vec::new();
                for (g, level) in self.grid.iter().zip(&levels) {
                    for (k, v) in &level.set {
                        sets.push((g.name.as_str(), k.clone(), v.clone()));
                    }
                    if keep_speed_column(&g.name) {
                        values.push(level.cell.clone());
                    }
                }
                let mut rng = SplitMix64(self.seed ^ (draw as u64 + 1).wrapping_mul(0xD6E8_FEB8_6659_FD93));
                for r in &self.random {
                    let v = r.law.draw(&mut rng);
                    if keep_speed_column(&r.name) {
                        values.push(Cell::of(&v));
                    }
                    sets.push((r.name.as_str(), r.key.clone(), v));
                }
                let scenario = self.resolve(&sets).map_err(err)?;
                let id = scenario.identity();
                runs.push(Run {
                    index: runs.len(),
                    id,
                    draw,
                    values,
                    scenario,
                });
            }
        }
        let mut seen = std::collections::HashMap::new();
        for r in &runs {
            if let Some(first) = seen.insert(r.id, r.index) {
                return Err(err(format!(
                    "runs {first} and {} are the same scenario (identity {}): a dimension sets \
                     nothing that differs",
                    r.index,
                    r.id_hex()
                )));
            }
        }
        Ok(runs)
    }

    /// The level of each grid dimension at grid point `point` (the last
    /// dimension varying fastest).
    fn levels_of(&self, mut point: usize) -> Vec<&Level> {
        let mut out = Vec::with_capacity(self.grid.len());
        for g in self.grid.iter().rev() {
            out.push(&g.levels[point % g.levels.len()]);
            point /= g.levels.len();
        }
        out.reverse();
        out
    }

    /// The scenario of the base with `sets` (dimension, key, value)
    /// applied, its documents validated.
    fn resolve(&self, sets: &[(&str, String, toml::Value)]) -> Result<Scenario, String> {
        let mut site = self.site.table.clone();
        let mut consist = self.consist.table.clone();
        let mut detector = self.detector.table.clone();
        let mut run = self.run.clone();
        for (dimension, key, value) in sets {
            let context = |e: String| format!("dimension `{dimension}`, key `{key}` = {value}: {e}");
            let (root, path) = key.split_once('.').unwrap_or((key.as_str(), ""));
            match root {
                "site" => set(&mut site, path, value.clone()),
                "consist" => set(&mut consist, path, value.clone()),
                "detector" => set(&mut detector, path, value.clone()),
                k if Key::from_name(k).is_some() && path.is_empty() => {
                    run.insert(k.to_string(), value.clone());
                    Ok(())
                }
                _ => Err(format!(
                    "a key starts with `site.`, `consist.` or `detector.`, or is one of {}",
                    run_keys().join(", ")
                )),
            }
            .map_err(context)?;
        }
        let source = |document: &Document, table: &toml::Table| -> Result<Source, String> {
            let text = toml::to_string(table).map_err(|e| e.to_string())?;
            Ok(Source::text(&document.name, &text, &document.dir))
        };
        let mut scenario = Scenario::new(source(&self.site, &site)?, source(&self.consist, &consist)?)
            .with_detector(source(&self.detector, &detector)?);
        for (key, value) in &run {
            scenario.set(key, value).map_err(|e| e.to_string())?;
        }
        validate(&scenario, sets)?;
        Ok(scenario)
    }
}

/// Check every rule of a run's scenario, so a bad value stops the plan:
/// the error names the dimensions that set anything.
fn validate(scenario: &Scenario, sets: &[(&str, String, toml::Value)]) -> Result<(), String> {
    scenario.validate().map_err(|e| {
        if sets.is_empty() {
            e.to_string()
        } else {
            let set: Vec<String> = sets.iter().map(|(_, k, v)| format!("{k} = {v}")).collect();
            format!("the run with {}: {e}", set.join(", "))
        }
    })
}

/// Set the dotted `path` in `table` to `value`; a number steps into an
/// array. Every step but the last must exist.
fn set(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    if path.is_empty() {
        return Err("names a whole document: give a key inside it".into());
    }
    let steps: Vec<&str> = path.split('.').collect();
    let mut root = toml::Value::Table(std::mem::take(table));
    let result = set_in(&mut root, &steps, 0, value);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    result
}

/// Set `steps[at..]` below `here`, which `steps[..at]` led to.
fn set_in(here: &mut toml::Value, steps: &[&str], at: usize, value: toml::Value) -> Result<(), String> {
    let so_far = || steps[..=at].join(".");
    let last = at + 1 == steps.len();
    let next = match here {
        toml::Value::Table(t) if last => {
            t.insert(steps[at].to_string(), value);
            return Ok(());
        }
        toml::Value::Table(t) => t
            .get_mut(steps[at])
            .ok_or_else(|| format!("`{}` is not in the base document", so_far()))?,
        toml::Value::Array(a) => {
            let len = a.len();
            let k: usize = steps[at].parse().map_err(|_| {
                format!(
                    "`{}` is an array: step into it with an index from 0",
                    steps[..at].join(".")
                )
            })?;
            let item = a
                .get_mut(k)
                .ok_or_else(|| format!("`{}` has {len} entries: no index {k}", steps[..at].join(".")))?;
            if last {
                *item = value;
                return Ok(());
            }
            item
        }
        _ => return Err(format!("`{}` is a value, not a table", steps[..at].join("."))),
    };
    set_in(next, steps, at + 1, value)
}

/// The first key of `t` that is not one of `allowed`.
fn unknown_key<'t>(t: &'t toml::Table, allowed: &[&str]) -> Option<&'t String> {
    t.keys().find(|k| !allowed.contains(&k.as_str()))
}

fn check_keys(t: &toml::Table, prefix: &str, allowed: &[&str]) -> Result<(), String> {
    match unknown_key(t, allowed) {
        Some(k) => Err(format!(
            "key `{prefix}{k}`: unknown (allowed here: {})",
            allowed.join(", ")
        )),
        None => Ok(()),
    }
}

fn table<'a>(t: &'a toml::Table, key: &str) -> Result<&'a toml::Table, String> {
    match t.get(key) {
        Some(toml::Value::Table(t)) => Ok(t),
        Some(_) => Err(format!("key `{key}`: must be a table ([{key}])")),
        None => Err(format!("[{key}]: missing")),
    }
}

fn tables<'a>(v: &'a toml::Value, key: &str) -> Result<Vec<&'a toml::Table>, String> {
    let toml::Value::Array(a) = v else {
        return Err(format!("key `{key}`: must be an array of tables ([[{key}]])"));
    };
    a.iter()
        .map(|v| {
            v.as_table()
                .ok_or_else(|| format!("key `{key}`: must be an array of tables ([[{key}]])"))
        })
        .collect()
}

/// The dimensions of the array of tables `key` (none if absent).
fn dimensions<T>(
    root: &toml::Table,
    key: &str,
    parse: impl Fn(&toml::Table, usize) -> Result<T, String>,
) -> Result<Vec<T>, String> {
    match root.get(key) {
        None => Ok(Vec::new()),
        Some(v) => tables(v, key)?
            .iter()
            .enumerate()
            .map(|(i, t)| parse(t, i))
            .collect(),
    }
}

fn integer(t: &toml::Table, full: &str, key: &str, default: Option<i64>) -> Result<i64, String> {
    match (t.get(key), default) {
        (Some(toml::Value::Integer(i)), _) if *i >= 0 => Ok(*i),
        (None, Some(d)) => Ok(d),
        (v, _) => Err(format!(
            "key `{full}`: must be an integer >= 0 (got {})",
            v.map_or("nothing".into(), |v| v.to_string())
        )),
    }
}

fn dimension_name(t: &toml::Table, at: &str) -> Result<String, String> {
    let name = match t.get("name") {
        Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
        _ => {
            return Err(format!(
                "key `{at}.name`: must be a non-empty string (the results' column)"
            ));
        }
    };
    let speed_dimension = name == "speed_km_h" && t.get("key").and_then(|k| k.as_str()) == Some("speed_km_h");
    if reserved_names().any(|r| r == name) && !speed_dimension {
        return Err(format!(
            "key `{at}.name`: `{name}` is a column of the results already; choose another name"
        ));
    }
    Ok(name)
}

/// "key `AT.KEY` (dimension `NAME`): RULE", the form of every error of a
/// dimension.
fn dimension_error(at: &str, key: &str, name: &str, rule: impl std::fmt::Display) -> String {
    format!("key `{at}.{key}` (dimension `{name}`): {rule}")
}

fn grid_dimension(t: &toml::Table, i: usize, max_runs: usize) -> Result<GridDimension, String> {
    let at = format!("grid[{i}]");
    check_keys(t, &format!("{at}."), &["name", "key", "values", "range", "cases"])?;
    let name = dimension_name(t, &at)?;
    let bad = |key: &str, rule: &str| dimension_error(&at, key, &name, rule);
    let levels: Vec<Level> = match (t.get("key"), t.get("values"), t.get("range"), t.get("cases")) {
        (Some(key), values, range, None) => {
            let key = key
                .as_str()
                .ok_or_else(|| bad("key", "must be a string"))?
                .to_string();
            let values = match (values, range) {
                (Some(toml::Value::Array(a)), None) => a.clone(),
                (None, Some(toml::Value::Table(r))) => range_values(r, max_runs)
                    .map_err(|(k, rule)| dimension_error(&at, &format!("range.{k}"), &name, rule))?,
                _ => {
                    return Err(bad(
                        "values",
                        "give `values = [...]` or `range = { from, step, count }`",
                    ));
                }
            };
            values
                .into_iter()
                .map(|v| Level {
                    cell: Cell::of(&v),
                    set: vec![(key.clone(), v)],
                })
                .collect()
        }
        (None, None, None, Some(toml::Value::Array(cases))) => cases
            .iter()
            .enumerate()
            .map(|(j, c)| {
                case(c).map_err(|(k, rule)| dimension_error(&at, &format!("cases[{j}]{k}"), &name, rule))
            })
            .collect::<Result<_, _>>()?,
        _ => {
            return Err(bad(
                "key",
                "give `key` with `values` or `range`, or `cases = [{ label, set }]`",
            ));
        }
    };
    if levels.is_empty() {
        return Err(bad("values", "is empty: a dimension needs at least one value"));
    }
    Ok(GridDimension { name, levels })
}

/// The values of `range = { from, step, count }`, or the key (of the
/// range) and the rule it breaks.
fn range_values(r: &toml::Table, max_runs: usize) -> Result<Vec<toml::Value>, (String, String)> {
    if let Some(k) = unknown_key(r, &["from", "step", "count"]) {
        return Err((
            k.clone(),
            "is not a key of a range; the keys are from, step, count".into(),
        ));
    }
    let number = |k: &str| {
        r.get(k)
            .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
            .filter(|x| x.is_finite())
            .ok_or_else(|| (k.to_string(), "must be a finite number".to_string()))
    };
    let (from, step) = (number("from")?, number("step")?);
    let count = match r.get("count") {
        Some(toml::Value::Integer(n)) if *n >= 0 => *n as usize,
        _ => return Err(("count".into(), "must be an integer >= 0".into())),
    };
    if count > max_runs {
        return Err((
            "count".into(),
            format!(
                "{count} is more runs than the limit of {max_runs} (`sweep.max_runs` raises it on purpose)"
            ),
        ));
    }
    Ok((0..count)
        .map(|k| toml::Value::Float(from + step * k as f64))
        .collect())
}

/// A case `{ label, set }`, or the key within it (".label", ".set", or
/// "" for the case itself) and the rule it breaks.
fn case(c: &toml::Value) -> Result<Level, (String, String)> {
    let bad = |key: &str, rule: &str| (key.to_string(), rule.to_string());
    let t = c
        .as_table()
        .ok_or_else(|| bad("", "must be a table { label, set }"))?;
    if let Some(k) = unknown_key(t, &["label", "set"]) {
        return Err((
            format!(".{k}"),
            "is not a key of a case; the keys are label, set".into(),
        ));
    }
    let label = t
        .get("label")
        .and_then(|l| l.as_str())
        .filter(|l| !l.is_empty())
        .ok_or_else(|| bad(".label", "must be a non-empty string"))?;
    let set = match t.get("set") {
        Some(toml::Value::Table(s)) if !s.is_empty() => {
            s.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
        }
        _ => {
            return Err(bad(
                ".set",
                "must be a table of at least one `\"dotted.key\" = value`",
            ));
        }
    };
    Ok(Level {
        cell: Cell::Text(label.to_string()),
        set,
    })
}

fn random_dimension(t: &toml::Table, i: usize) -> Result<RandomDimension, String> {
    let at = format!("random[{i}]");
    check_keys(
        t,
        &format!("{at}."),
        &["name", "key", "uniform", "log_uniform", "choice"],
    )?;
    let name = dimension_name(t, &at)?;
    let bad = |key: &str, rule: &str| dimension_error(&at, key, &name, rule);
    let key = t
        .get("key")
        .and_then(|k| k.as_str())
        .ok_or_else(|| bad("key", "must be a string"))?
        .to_string();
    let pair = |v: &toml::Value, law: &str, positive: bool| -> Result<(f64, f64), String> {
        let a: Vec<f64> = v
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                    .collect()
            })
            .unwrap_or_default();
        match a[..] {
            [lo, hi] if lo.is_finite() && hi.is_finite() && lo < hi && (!positive || lo > 0.0) => {
                Ok((lo, hi))
            }
            _ => Err(bad(
                law,
                if positive {
                    "must be [low, high] with low < high and low > 0"
                } else {
                    "must be [low, high] with low < high"
                },
            )),
        }
    };
    let law = match (t.get("uniform"), t.get("log_uniform"), t.get("choice")) {
        (Some(v), None, None) => {
            let (a, b) = pair(v, "uniform", false)?;
            Law::Uniform(a, b)
        }
        (None, Some(v), None) => {
            let (a, b) = pair(v, "log_uniform", true)?;
            Law::LogUniform(a, b)
        }
        (None, None, Some(toml::Value::Array(a))) if !a.is_empty() => Law::Choice(a.clone()),
        (None, None, Some(_)) => {
            return Err(bad("choice", "is empty: give at least one value"));
        }
        _ => return Err(bad("uniform", "give one of `uniform`, `log_uniform` or `choice`")),
    };
    Ok(RandomDimension { name, key, law })
}

impl Law {
    fn draw(&self, rng: &mut SplitMix64) -> toml::Value {
        let u = rng.unit();
        match self {
            Law::Uniform(a, b) => toml::Value::Float(a + (b - a) * u),
            Law::LogUniform(a, b) => toml::Value::Float((a.ln() + (b.ln() - a.ln()) * u).exp()),
            Law::Choice(values) => values[((u * values.len() as f64) as usize).min(values.len() - 1)].clone(),
        }
    }
}
