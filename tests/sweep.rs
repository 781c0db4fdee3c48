//! Sweeps end to end through the binary: the plan and its identities, a
//! local run, shards and their merge, a killed run restarted, the Parquet
//! table read by pyarrow, the tuning and its report in headless Chromium,
//! and bad specs.

mod common;

use common::{READERS, text, wildtwin};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// A small sweep: a loaded and an empty wheelset with a 50 mm flat at two
/// phases, at 120 km/h (the quickest pass): 4 runs of about 4 s each.
fn tiny_spec(name: &str, phases: &str) -> String {
    let root = env!("CARGO_MANIFEST_DIR");
    format!(
        r#"
[sweep]
name = "{name}"

[base]
site = "{root}/sites/cp-mountain-sub.toml"
consist = "{root}/consists/cp-test-wheelset.toml"
speed_km_h = 120.0
dt_s = 5.0e-5
approach_ties = "rigid"

[[grid]]
name = "load"
key = "consist.car.0.load"
values = ["loaded", "empty"]

[[grid]]
name = "phase_deg"
key = "consist.wheel.0.phase_deg"
values = [{phases}]
"#
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wildtwin-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_spec(dir: &Path, text: &str) -> String {
    let path = dir.join("spec.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn ok(args: &[&str]) -> String {
    let o = wildtwin(args);
    assert!(
        o.status.success(),
        "wildtwin {args:?} failed: {}",
        text(&o.stderr)
    );
    text(&o.stdout)
}

/// The tiny sweep run once, locally on two threads: (folder, spec path).
fn local() -> &'static (PathBuf, String) {
    static LOCAL: OnceLock<(PathBuf, String)> = OnceLock::new();
    LOCAL.get_or_init(|| {
        let dir = scratch("local");
        let spec = write_spec(&dir, &tiny_spec("tiny", "90.0, 270.0"));
        let out = dir.join("out");
        ok(&[
            "sweep",
            "run",
            &spec,
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "2",
        ]);
        (out, spec)
    })
}

fn csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("results.csv")).unwrap()
}

#[test]
fn the_plan_expands_the_grid_with_stable_identities() {
    let dir = scratch("plan");
    let spec = write_spec(&dir, &tiny_spec("tiny", "90.0, 270.0"));
    let plan: serde_json::Value = serde_json::from_str(&ok(&["sweep", "plan", &spec, "--json"])).unwrap();
    let runs = plan["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    // the last dimension varies fastest
    let values: Vec<(String, f64)> = runs
        .iter()
        .map(|r| {
            (
                r["values"]["load"].as_str().unwrap().to_string(),
                r["values"]["phase_deg"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        values,
        [
            ("loaded".into(), 90.0),
            ("loaded".into(), 270.0),
            ("empty".into(), 90.0),
            ("empty".into(), 270.0)
        ]
    );
    let ids: Vec<&str> = runs.iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert!(ids.iter().all(|id| id.len() == 16));
    // the identity is the scenario's: the same run in another sweep, with
    // another name and order, has the same identity; another value not
    let other = scratch("plan-other");
    let spec2 = write_spec(&other, &tiny_spec("renamed", "270.0, 45.0"));
    let plan2: serde_json::Value = serde_json::from_str(&ok(&["sweep", "plan", &spec2, "--json"])).unwrap();
    let ids2: Vec<&str> = plan2["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids2[0], ids[1], "loaded at 270 degrees");
    assert!(!ids.contains(&ids2[1]), "45 degrees is a new scenario");
    // a shard lists its share
    let shard: serde_json::Value =
        serde_json::from_str(&ok(&["sweep", "plan", &spec, "--json", "--shard", "1/3"])).unwrap();
    let in_shard: Vec<u64> = shard["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["run"].as_u64().unwrap())
        .collect();
    assert_eq!(in_shard, [1]);
}

#[test]
fn the_shipped_sweeps_plan_and_validate() {
    let plan: serde_json::Value = serde_json::from_str(&ok(&["sweep", "plan", "--json"])).unwrap();
    let runs = plan["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2 * 2 * 3 * 24);
    assert_eq!(plan["sweep"], "flats-example");
    let ids: std::collections::BTreeSet<&str> = runs.iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert_eq!(ids.len(), runs.len(), "every run its own identity");
    // and the file in sweeps/ is the same sweep
    let file: serde_json::Value =
        serde_json::from_str(&ok(&["sweep", "plan", "sweeps/flats-example.toml", "--json"])).unwrap();
    let file_ids: std::collections::BTreeSet<&str> = file["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, file_ids);
    // the other shipped sweep: every run's documents validate
    let other: serde_json::Value =
        serde_json::from_str(&ok(&["sweep", "plan", "sweeps/track-and-sensors.toml", "--json"])).unwrap();
    let runs = other["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 16, "2 speeds x 8 draws");
    // the draws are the same at both speeds (common random numbers)
    assert_eq!(runs[0]["values"]["pad_n_per_m"], runs[8]["values"]["pad_n_per_m"]);
    assert_ne!(runs[0]["values"]["pad_n_per_m"], runs[1]["values"]["pad_n_per_m"]);
}

#[test]
fn a_local_run_gives_a_row_per_wheel_with_truth_and_readings() {
    let (out, _) = local();
    let table = csv(out);
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "run_id",
        "run",
        "load",
        "phase_deg",
        "speed_km_h",
        "static_load_n",
        "true_peak_n",
        "maximum_n",
        "alarms",
    ] {
        assert!(header.contains(&c), "column {c} in {header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 8, "4 runs of 2 wheels");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for r in &rows {
        assert_eq!(r[col("detected")], "true", "{r:?}");
        let (load, peak, max): (f64, f64, f64) = (
            r[col("static_load_n")].parse().unwrap(),
            r[col("true_peak_n")].parse().unwrap(),
            r[col("maximum_n")].parse().unwrap(),
        );
        let average: f64 = r[col("average_n")].parse().unwrap();
        // the average reads the static load within 3%
        assert!((average / load - 1.0).abs() < 0.03, "{r:?}");
        assert!(
            max <= peak * 1.02,
            "the maximum does not exceed the site's true peak: {r:?}"
        );
        if r[col("side")] == "left" {
            assert!(peak > 1.4 * load, "the flat's impact: {r:?}");
        } else {
            assert!(peak < 1.1 * load, "the perfect wheel: {r:?}");
        }
    }
}

#[test]
fn shards_merged_equal_one_local_run_row_for_row() {
    let (out, spec) = local();
    let dir = scratch("shards");
    let mut shards = Vec::new();
    // the shipped Slurm array script, as Slurm runs it for `--array=0-2`,
    // each task on one thread (the local run had two)
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/cluster/slurm-sweep.sh");
    for i in 0..3 {
        let o = Command::new("bash")
            .args([script, spec])
            .current_dir(&dir)
            .env("WILDTWIN", env!("CARGO_BIN_EXE_wildtwin"))
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o.stderr));
        shards.push(
            dir.join(format!("sweep-results/shards/shard-{i}"))
                .display()
                .to_string(),
        );
    }
    let merged = dir.join("merged");
    let mut args = vec!["sweep", "merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    ok(&args);
    assert_eq!(csv(&merged), csv(out));
    assert_eq!(
        std::fs::read(merged.join("results.parquet")).unwrap(),
        std::fs::read(out.join("results.parquet")).unwrap()
    );
    // a shard missing, or given twice, is refused
    let o = wildtwin(&[
        "sweep",
        "merge",
        &shards[0],
        &shards[1],
        "--out",
        dir.join("m2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("in none of the folders"),
        "{}",
        text(&o.stderr)
    );
    let o = wildtwin(&[
        "sweep",
        "merge",
        &shards[0],
        &shards[1],
        &shards[2],
        &shards[0],
        "--out",
        dir.join("m3").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("is in both"), "{}", text(&o.stderr));
}

#[test]
fn the_kubernetes_job_runs_one_shard_per_index() {
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/cluster/k8s-sweep-job.yaml");
    let script = r#"
import json, sys, yaml
job = yaml.safe_load(open(sys.argv[1]))
pod = job["spec"]["template"]["spec"]["containers"][0]
env = {e["name"]: e["value"] for e in pod["env"]}
print(json.dumps({"kind": job["kind"], "mode": job["spec"]["completionMode"],
  "completions": job["spec"]["completions"], "count": env["WILDTWIN_SHARD_COUNT"],
  "command": pod["command"] + pod["args"]}))
"#;
    let o = Command::new("python3")
        .args(["-c", script, manifest])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "the manifest is YAML: {} ({READERS})",
        text(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["kind"], "Job");
    assert_eq!(v["mode"], "Indexed");
    let completions = v["completions"].as_u64().unwrap();
    assert_eq!(
        v["count"].as_str().unwrap().parse::<u64>().unwrap(),
        completions,
        "the shard count is the Job's completions"
    );
    let command = v["command"][2].as_str().unwrap();
    assert!(
        command.contains("sweep run") && command.contains("shard-${JOB_COMPLETION_INDEX}"),
        "{command}"
    );
    // the last index's pod runs its share of the built-in example sweep
    let last = (completions - 1).to_string();
    let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(["sweep", "plan", "--json"])
        .env("JOB_COMPLETION_INDEX", &last)
        .env("WILDTWIN_SHARD_COUNT", completions.to_string())
        .output()
        .unwrap();
    let plan: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(plan["shard"], format!("{last}/{completions}"));
    let runs: Vec<u64> = plan["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["run"].as_u64().unwrap())
        .collect();
    assert_eq!(runs.len() as u64, 288 / completions);
    assert!(runs.iter().all(|r| r % completions == completions - 1));
}

#[test]
fn a_killed_sweep_restarted_finishes_with_the_same_table() {
    let (out, spec) = local();
    let dir = scratch("killed");
    let target = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args([
            "sweep",
            "run",
            spec,
            "--out",
            target.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // kill it once it has finished its first run, in the middle of the second
    let started = Instant::now();
    let runs = target.join("runs");
    let finished = || {
        std::fs::read_dir(&runs)
            .map(|d| {
                d.filter_map(Result::ok)
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            })
            .unwrap_or(0)
    };
    while finished() < 1 {
        assert!(started.elapsed() < Duration::from_secs(300), "the first run ends");
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    let _ = child.kill();
    child.wait().unwrap();
    let before = finished();
    assert!((1..4).contains(&before), "killed midway: {before} runs done");
    let o = wildtwin(&["sweep", "run", spec, "--out", target.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains(&format!("{before} were done before")),
        "{}",
        text(&o.stdout)
    );
    assert_eq!(csv(&target), csv(out));
    // run again: nothing to do, the same table
    let o = wildtwin(&["sweep", "run", spec, "--out", target.to_str().unwrap()]);
    assert!(
        text(&o.stdout).contains("0 runs done now, 4 were done before"),
        "{}",
        text(&o.stdout)
    );
    assert_eq!(csv(&target), csv(out));
}

#[test]
fn a_run_can_keep_its_recording_and_a_limit_stops_early() {
    let dir = scratch("recordings");
    let spec = write_spec(&dir, &tiny_spec("tiny", "90.0, 270.0"));
    let out = dir.join("out");
    let stdout = ok(&[
        "sweep",
        "run",
        &spec,
        "--out",
        out.to_str().unwrap(),
        "--recordings",
        "--limit",
        "1",
    ]);
    assert!(
        stdout.contains("1 run done now, 0 were done before, 3 left"),
        "{stdout}"
    );
    let plan: serde_json::Value = serde_json::from_str(&ok(&["sweep", "plan", &spec, "--json"])).unwrap();
    let id = plan["runs"][0]["id"].as_str().unwrap();
    let recording = out.join("recordings").join(format!("{id}.mcap"));
    // the recording is a whole one: the detector reads it as the sweep's run did
    let detect: serde_json::Value =
        serde_json::from_str(&ok(&["detect", recording.to_str().unwrap(), "--json"])).unwrap();
    let (local, _) = local();
    let table = csv(local);
    let first = table.lines().nth(1).unwrap();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let maximum: f64 = first
        .split(',')
        .nth(header.iter().position(|h| *h == "maximum_n").unwrap())
        .unwrap()
        .parse()
        .unwrap();
    let left = detect["wheels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["side"] == "left")
        .unwrap();
    assert_eq!(
        left["maximum_n"].as_f64().unwrap(),
        maximum,
        "the file and the sweep read the same"
    );
}

#[test]
fn pyarrow_reads_the_parquet_table_as_the_csv() {
    let (out, _) = local();
    let script = r#"
import csv, json, sys
import pyarrow.parquet as pq
t = pq.read_table(sys.argv[1] + "/results.parquet")
rows = list(csv.DictReader(open(sys.argv[1] + "/results.csv")))
cols = t.to_pydict()
same = all(
    (str(cols[k][i]).lower() if isinstance(cols[k][i], bool) else ("" if cols[k][i] is None else cols[k][i]))
    == (r[k] if isinstance(cols[k][i], str) or cols[k][i] is None or isinstance(cols[k][i], bool)
        else type(cols[k][i])(r[k]))
    for i, r in enumerate(rows) for k in r
)
types = {f.name: str(f.type) for f in t.schema}
print(json.dumps({"rows": t.num_rows, "csv_rows": len(rows), "same": same, "types": types}))
"#;
    let o = Command::new("python3")
        .args(["-c", script, out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "pyarrow reads the table: {} ({READERS})",
        text(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["rows"], 8);
    assert_eq!(v["csv_rows"], 8);
    assert_eq!(v["same"], true, "every value as in the CSV: {v}");
    assert_eq!(v["types"]["maximum_n"], "double");
    assert_eq!(v["types"]["cribs"], "int64");
    assert_eq!(v["types"]["load"], "string");
    assert_eq!(v["types"]["detected"], "bool");
}

#[test]
fn tune_reports_every_rule_and_a_report_chromium_renders() {
    let (out, _) = local();
    let dir = scratch("tune");
    let html = dir.join("report.html");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "tune",
        out.to_str().unwrap(),
        "--json",
        "--html",
        html.to_str().unwrap(),
    ]))
    .unwrap();
    let rules = v["rules"].as_array().unwrap();
    let names: Vec<&str> = rules.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "replace-in-service",
            "replace-at-shop",
            "window-of-opportunity",
            "dynamic-ratio"
        ]
    );
    for r in rules {
        for k in [
            "threshold_n",
            "recommended_threshold_n",
            "detection_rate",
            "false_alarm_rate",
        ] {
            assert!(r.get(k).is_some(), "{k} in {r}");
        }
        let c = &r["confusion"];
        let total: u64 = ["true_alarms", "missed", "false_alarms", "quiet"]
            .iter()
            .map(|k| c[k].as_u64().unwrap())
            .sum();
        assert_eq!(total, 8, "every wheel in the confusion matrix");
    }
    assert_eq!(
        v["rules"][0]["threshold_n"].as_f64().unwrap(),
        90.0 * detector::N_PER_KIP
    );
    // the labels and the recommended threshold, worked out again from the CSV
    let table = csv(out);
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let kips_65 = 65.0 * detector::N_PER_KIP;
    let labelled: Vec<f64> = rows
        .iter()
        .filter(|r| r[col("true_peak_n")].parse::<f64>().unwrap() >= kips_65)
        .map(|r| r[col("maximum_n")].parse::<f64>().unwrap())
        .collect();
    let shop = &rules[2];
    assert_eq!(shop["labelled"], labelled.len());
    assert!(
        !labelled.is_empty(),
        "the loaded flats at 120 km/h strike over 65 kips"
    );
    // 5% of a few wheels is under one: no miss allowed, the lowest reading
    let lowest = labelled.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(shop["recommended_threshold_n"].as_f64().unwrap(), lowest);
    assert_eq!(shop["recommended_detection_rate"], 1.0);
    let page = std::fs::read_to_string(&html).unwrap();
    let svgs = page.matches("<svg ").count();
    // the two phases make series (a dimension of few values), so there is
    // no plot against the phase here
    assert_eq!(svgs, 4, "ROC, scatter, ratio against speed, impact");
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .expect("headless Chromium renders the report (scripts/test installs Debian's chromium)");
    let profile = dir.join("chromium-profile");
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            &format!("--user-data-dir={}", profile.display()),
            "--dump-dom",
            &format!("file://{}", html.display()),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let dom = text(&o.stdout);
    // the browser parsed every plot as SVG: its elements are in the DOM
    assert_eq!(
        dom.matches("<svg ").count(),
        svgs,
        "{}",
        &dom[..dom.len().min(2000)]
    );
    assert!(dom.matches("<polyline ").count() >= 4, "the ROC and impact lines");
    assert!(dom.contains("replace-in-service"));
}

#[test]
fn bad_specs_and_shards_get_clear_errors() {
    let dir = scratch("bad");
    let fails = |spec: &str, args: &[&str], expect: &str| {
        let path = write_spec(&dir, spec);
        let mut all = vec!["sweep", "plan", path.as_str()];
        all.extend(args);
        let o = wildtwin(&all);
        assert_eq!(o.status.code(), Some(2), "{spec}\n{}", text(&o.stderr));
        let e = text(&o.stderr);
        assert!(e.contains(expect), "`{expect}` in: {e}");
        assert!(e.contains("spec.toml"), "names the file: {e}");
    };
    let good = tiny_spec("tiny", "90.0");
    fails(
        &good.replace("values = [90.0]", "values = []"),
        &[],
        "key `grid[1].values` (dimension `phase_deg`): is empty",
    );
    fails(
        &good.replace("consist.wheel.0.phase_deg", "consist.wheel.3.phase_deg"),
        &[],
        "has 1 entries: no index 3",
    );
    fails(
        &good.replace("consist.car.0.load", "train.car.0.load"),
        &[],
        "a key starts with `site.`",
    );
    fails(
        &good.replace(
            "values = [\"loaded\", \"empty\"]",
            "values = [\"loaded\", \"heavy\"]",
        ),
        &[],
        "the run with consist.car.0.load = \"heavy\"",
    );
    fails(
        &good.replace("name = \"load\"", "name = \"side\""),
        &[],
        "is a column of the results",
    );
    fails(&(good.clone() + "\n[sweep2]\n"), &[], "key `sweep2`: unknown");
    fails(
        &good.replace("[sweep]", "[sweep]\ndraws = 2"),
        &[],
        "no [[random]] dimension",
    );
    fails(
        &good.replace("[base]", "[base]\ndistance_m = -1.0"),
        &[],
        "key `distance_m` = -1: must be > 0 and at most 100000 m",
    );
    // a bad value inside a document names the dimension's key and the document's rule
    let o = wildtwin(&[
        "sweep",
        "plan",
        &write_spec(&dir, &good.replace("values = [90.0]", "values = [\"north\"]")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("phase_deg"), "{}", text(&o.stderr));
    let spec = write_spec(&dir, &good);
    for (shard, expect) in [
        ("3/3", "shard index 3 is out of range"),
        ("1/0", "at least 1"),
        ("x", "must be I/N"),
    ] {
        let o = wildtwin(&["sweep", "plan", &spec, "--shard", shard]);
        assert_eq!(o.status.code(), Some(2));
        assert!(text(&o.stderr).contains(expect), "{}", text(&o.stderr));
    }
    let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(["sweep", "plan", &spec])
        .env("SLURM_ARRAY_TASK_ID", "5")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("SLURM_ARRAY_TASK_ID"),
        "{}",
        text(&o.stderr)
    );
    let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(["sweep", "plan", &spec])
        .env("JOB_COMPLETION_INDEX", "1")
        .output()
        .unwrap();
    assert!(
        text(&o.stderr).contains("WILDTWIN_SHARD_COUNT"),
        "{}",
        text(&o.stderr)
    );
    // an output folder of another sweep, or of another shard, or a folder of other things
    let (out, _) = local();
    let other = write_spec(&dir, &tiny_spec("other", "45.0"));
    let o = wildtwin(&["sweep", "run", &other, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("holds a different sweep"),
        "{}",
        text(&o.stderr)
    );
    let (_, tiny) = local();
    let o = wildtwin(&[
        "sweep",
        "run",
        tiny,
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "0/2",
    ]);
    assert!(
        text(&o.stderr).contains("give each shard its own --out"),
        "{}",
        text(&o.stderr)
    );
    let o = wildtwin(&["sweep", "run", tiny, "--out", dir.to_str().unwrap()]);
    assert!(
        text(&o.stderr).contains("is not empty and holds no sweep"),
        "{}",
        text(&o.stderr)
    );
}
