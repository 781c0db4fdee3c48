//! Recordings: the default job, real readers (the Python `mcap` package
//! with CRC validation and protobuf decoding; `rerun mcap check`),
//! deterministic bytes, `inspect`, an interrupted run, and bad input.
//!
//! The reader checks need `python3` with the packages `mcap` and
//! `mcap-protobuf-support`, and `rerun` (pip package `rerun-sdk`);
//! `scripts/test` installs them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::{READERS, python_check, spawn_wildtwin, text, wildtwin, wildtwin_in};

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wildtwin-rec-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn site(file: &str) -> String {
    format!("{MANIFEST}/sites/{file}")
}

fn no_partials(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".partial"), "a partial file was left: {name}");
    }
}

#[test]
fn the_default_job_writes_a_recording_that_real_readers_accept() {
    let dir = scratch("default");
    let o = wildtwin_in(&dir, &["simulate"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let rel = "recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap";
    assert!(out.contains(&format!("recording: {rel}")), "{out}");
    assert!(out.contains("Foxglove") && out.contains("rerun "), "{out}");
    let path = dir.join(rel);
    no_partials(&dir.join("recordings"));

    let v = python_check(&path);
    let topics = &v["topics"];
    for topic in [
        "/daq/left",
        "/daq/right",
        "/daq/left/block",
        "/truth/left/contact_force",
        "/truth/right/wheel_x",
        "/truth/left/rail_displacement",
        "/scene/transforms",
        "/scene/entities",
        "/scene/left/rail",
        "/log",
    ] {
        assert!(topics[topic].as_u64().unwrap_or(0) > 0, "{topic}: {topics}");
    }
    // one DAQ message per 10 kHz sample; a truth message per 2e-5 s step
    // while a wheel is near the site (the_truth_keeps_the_wheels_near_...)
    let daq = topics["/daq/left"].as_u64().unwrap();
    let truth = topics["/truth/left/contact_force"].as_u64().unwrap();
    assert!(
        truth > daq && truth < 5 * daq,
        "{daq} DAQ and {truth} truth messages"
    );
    // the DAQ fields are the site's sensors (time_s is 0 in the first message)
    let fields: Vec<&str> = v["fields"]["/daq/left"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    for name in ["A1", "A4", "B1", "B4", "acc1", "foot1", "foot2"] {
        assert!(fields.contains(&name), "{fields:?}");
    }
    let meta = &v["metadata"];
    assert_eq!(meta["calibration"].as_object().unwrap().len(), 16);
    assert_eq!(meta["run"]["interrupted"], "false");
    assert!(
        meta["scenario"]["software"]
            .as_str()
            .unwrap()
            .starts_with("wildtwin ")
    );
    assert_eq!(meta["wheels"].as_object().unwrap().len(), 8);
    assert!(v["attachments"]["site/cp-mountain-sub.toml"].as_u64().unwrap() > 0);
    assert!(
        v["attachments"]["consist/cp-test-car-loaded.toml"]
            .as_u64()
            .unwrap()
            > 0
    );

    let check = Command::new("rerun")
        .args(["mcap", "check"])
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("`rerun` runs: {e}; {READERS}"));
    assert!(
        check.status.success(),
        "rerun mcap check: {}{}",
        text(&check.stdout),
        text(&check.stderr)
    );
    assert!(!text(&check.stdout).contains("error"), "{}", text(&check.stdout));

    let o = wildtwin(&["inspect", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let i: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(i["wheels"].as_array().unwrap().len(), 8);
    let daq_topic = i["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == "/daq/left")
        .unwrap();
    assert!(
        (daq_topic["rate_hz"].as_f64().unwrap() - 10_000.0).abs() < 1.0,
        "{daq_topic}"
    );
    let flat = i["wheels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["wheel"] == "left/c1_t1_a1")
        .unwrap();
    assert!(
        flat["peak_contact_n"].as_f64().unwrap() > 1.3 * flat["static_load_n"].as_f64().unwrap(),
        "the 63.5 mm flat's impact: {flat}"
    );

    // the detector on the channels alone, scored against the truth: the
    // flat strikes in crib A3's window, so the detector's maximum is the
    // true peak there (measured -1.1%; tolerance 5%); the perfect right
    // wheels read within 3% of their windows' true peaks (measured 1.1%)
    let o = wildtwin(&["evaluate", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let e: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(e["aggregate"]["ids_correct"], 8, "{}", e["aggregate"]);
    for w in e["wheels"].as_array().unwrap() {
        let err = w["maximum_error"].as_f64().unwrap();
        if w["truth_wheel"] == "c1_t1_a1" && w["side"] == "left" {
            assert!(
                err.abs() < 0.05,
                "the flat's maximum against its windows' true peak: {w}"
            );
            assert!(
                w["maximum_n"].as_f64().unwrap() > 1.4 * w["static_load_n"].as_f64().unwrap(),
                "{w}"
            );
        }
        if w["side"] == "right" {
            assert!(err.abs() < 0.03, "{w}");
        }
        // the left rail's perfect wheels share it with the flat and the
        // shell, whose impacts load them through the rail (measured: their
        // site peaks 1.28 and 2.02 of static): they are not "perfect" to
        // the detector, and are not held to the right rail's 3%
        let perfect_left =
            w["side"] == "left" && ["c1_t1_a2", "c1_t2_a1"].contains(&w["truth_wheel"].as_str().unwrap());
        if perfect_left {
            assert!(
                w["true_peak_site_n"].as_f64().unwrap() > 1.2 * w["static_load_n"].as_f64().unwrap(),
                "{w}"
            );
        }
        // the recording's site peak is the one evaluate labels alarms by
        let key = format!(
            "{}/{}",
            w["side"].as_str().unwrap(),
            w["truth_wheel"].as_str().unwrap()
        );
        let recorded: serde_json::Value =
            serde_json::from_str(meta["wheels"][&key].as_str().unwrap()).unwrap();
        let (site, evaluated) = (
            recorded["site_peak_contact_n"].as_f64().unwrap(),
            w["true_peak_site_n"].as_f64().unwrap(),
        );
        assert!(
            (site - evaluated).abs() <= 1e-9 * site,
            "{key}: recorded {site}, evaluated {evaluated}"
        );
    }

    foxglove_layout_names_only_what_the_recording_has(&path, &v);
}

/// The shipped Foxglove layout parses, places every panel it configures,
/// and names only topics and fields of the default recording (`/detector/*`
/// after `detect --append`, as the README says).
fn foxglove_layout_names_only_what_the_recording_has(path: &Path, recording: &serde_json::Value) {
    let o = wildtwin(&["detect", path.to_str().unwrap(), "--append"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let appended = python_check(path);
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{MANIFEST}/foxglove/wildtwin-layout.json")).unwrap(),
    )
    .expect("the layout is JSON");
    let panels = layout["configById"].as_object().expect("configById");
    let mut placed = Vec::new();
    collect_panels(&layout["layout"], &mut placed);
    let mut configured: Vec<&String> = panels.keys().collect();
    configured.sort();
    placed.sort();
    assert_eq!(
        configured.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        placed,
        "every panel placed once"
    );
    let has = |topic: &str, field: Option<&str>| {
        let source = if topic.starts_with("/detector/") {
            &appended
        } else {
            recording
        };
        let fields = source["fields"][topic].as_array();
        source["topics"][topic].as_u64().unwrap_or(0) > 0
            && field.is_none_or(|f| fields.is_some_and(|fs| fs.iter().any(|x| x == f)))
    };
    let mut named = 0;
    for (id, config) in panels {
        let kind = id.split('!').next().unwrap();
        match kind {
            "Plot" => {
                for p in config["paths"].as_array().unwrap() {
                    let path = p["value"].as_str().unwrap();
                    let (topic, field) = path.split_once('.').unwrap();
                    assert!(has(topic, Some(field)), "{id}: {path} is not in the recording");
                    named += 1;
                }
            }
            "3D" => {
                for topic in config["topics"].as_object().unwrap().keys() {
                    assert!(has(topic, None), "{id}: {topic} is not in the recording");
                    named += 1;
                }
            }
            "RosOut" => {
                let topic = config["topicToRender"].as_str().unwrap();
                assert!(has(topic, None), "{id}: {topic} is not in the recording");
                named += 1;
            }
            other => panic!("{id}: a panel of kind {other} the test does not check"),
        }
    }
    assert!(named >= 20, "{named} topics and fields named");
}

/// The panel ids of a Foxglove layout tree (a panel id, or a split with
/// `first` and `second`).
fn collect_panels<'a>(node: &'a serde_json::Value, out: &mut Vec<&'a str>) {
    match node {
        serde_json::Value::String(id) => out.push(id),
        split => {
            collect_panels(&split["first"], out);
            collect_panels(&split["second"], out);
        }
    }
}

/// `RAIL/WHEEL` and its `(time, contact force, position)` samples.
type KeptWheel = (String, Vec<[f64; 3]>);

/// Each wheel's truth as the recording keeps it, and the `truth` metadata.
fn kept_truth(path: &Path) -> (Vec<KeptWheel>, serde_json::Value) {
    let mut wheels: BTreeMap<String, Vec<[f64; 3]>> = BTreeMap::new();
    let facts = wildtwin::evaluate::read_truth(path, "kept", |rail, name, s| {
        let key = format!("{}/{name}", rail.name());
        wheels.entry(key).or_default().push([s.t, s.force, s.x]);
    })
    .unwrap();
    assert!(facts.damage.is_none(), "{:?}", facts.damage);
    let wheels = wheels.into_iter().collect();
    let meta = python_check(path)["metadata"]["truth"].clone();
    (wheels, meta)
}

/// By default a recording keeps a wheel's truth while its contact is within
/// 3 m of the site's sensors, every step, exactly as `--truth all` has it
/// there; `--truth-rate` keeps every n-th step of it.
#[test]
fn the_truth_keeps_the_wheels_near_the_site_unless_asked_for_all() {
    let dir = scratch("truth");
    let run = |name: &str, extra: &[&str]| {
        let path = dir.join(name);
        let mut args = vec![
            "simulate",
            "--distance-m",
            "9",
            "--out",
            path.to_str().unwrap(),
            "--progress",
            "never",
        ];
        args.extend_from_slice(extra);
        let o = wildtwin(&args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        path
    };
    let near = run("near.mcap", &[]);
    let all = run("all.mcap", &["--truth", "all"]);
    // dt 2e-5 s: 50 kHz, kept every 10 steps
    let decimated = run("decimated.mcap", &["--truth", "all", "--truth-rate", "5000"]);
    let (near_wheels, near_meta) = kept_truth(&near);
    let (all_wheels, all_meta) = kept_truth(&all);
    let (decimated_wheels, decimated_meta) = kept_truth(&decimated);
    assert_eq!(near_meta["wheels"], "near");
    assert_eq!(
        (all_meta["wheels"].as_str(), all_meta["every_steps"].as_str()),
        (Some("all"), Some("1"))
    );
    assert_eq!(decimated_meta["every_steps"], "10");
    let zone: [f64; 2] = ["from_m", "to_m"].map(|k| near_meta[k].as_str().unwrap().parse().unwrap());
    // the site's sensors' span (their positions in the `channels`
    // metadata) and 3 m on either side
    let channels = &python_check(&near)["metadata"]["channels"];
    let positions: Vec<f64> = ["left", "right"]
        .iter()
        .flat_map(|rail| {
            serde_json::from_str::<Vec<serde_json::Value>>(channels[rail].as_str().unwrap()).unwrap()
        })
        .flat_map(|c| {
            c["positions_m"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    let span = positions
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], &x| {
            [a.min(x), b.max(x)]
        });
    assert!(
        (zone[0] - (span[0] - 3.0)).abs() < 1e-9 && (zone[1] - (span[1] + 3.0)).abs() < 1e-9,
        "{zone:?} {span:?}"
    );
    assert_eq!(all_wheels.len(), 8);
    let steps = all_wheels[0].1.len();
    assert!(steps > 10_000, "{steps} steps");
    let near_of = |name: &str| {
        near_wheels
            .iter()
            .find(|(n, _)| n == name)
            .map_or(&[][..], |(_, s)| &s[..])
    };
    let mut kept = 0;
    for (name, every) in &all_wheels {
        assert_eq!(every.len(), steps, "{name}: all keeps every step");
        let inside: Vec<[f64; 3]> = every
            .iter()
            .copied()
            .filter(|s| (zone[0]..=zone[1]).contains(&s[2]))
            .collect();
        assert_eq!(
            near_of(name),
            &inside[..],
            "{name}: near keeps exactly the steps near the site"
        );
        kept += inside.len();
    }
    assert!(
        near_wheels.len() >= 4,
        "{} wheels reach the site in 9 m",
        near_wheels.len()
    );
    assert!(
        near_wheels
            .iter()
            .all(|(n, _)| all_wheels.iter().any(|(a, _)| a == n))
    );
    assert!(
        kept < 8 * steps / 2,
        "near kept {kept} of {} wheel steps",
        8 * steps
    );
    for ((name, every), (_, decimated)) in all_wheels.iter().zip(&decimated_wheels) {
        let tenth: Vec<[f64; 3]> = every.iter().step_by(10).copied().collect();
        assert_eq!(decimated, &tenth, "{name}: every 10th step");
    }
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert!(
        size(&near) < size(&all),
        "{} against {} bytes",
        size(&near),
        size(&all)
    );
    // a rate faster than the simulation's is refused, naming the flag
    let o = wildtwin(&["simulate", "--no-recording", "--truth-rate", "1e6"]);
    assert_eq!(o.status.code(), Some(2));
    let o = wildtwin(&[
        "simulate",
        "--truth-rate",
        "1e6",
        "--out",
        dir.join("x.mcap").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("--truth-rate 1000000: must be"),
        "{}",
        text(&o.stderr)
    );
    assert!(!dir.join("x.mcap").exists() && !dir.join("x.mcap.partial").exists());
}

#[test]
fn the_same_inputs_give_the_same_bytes() {
    let dir = scratch("determinism");
    let run = |name: &str| {
        let path = dir.join(name);
        let o = wildtwin(&[
            "simulate",
            "--distance-m",
            "0.5",
            "--truth",
            "all",
            "--out",
            path.to_str().unwrap(),
            "--progress",
            "never",
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        std::fs::read(path).unwrap()
    };
    let (a, b) = (run("a.mcap"), run("b.mcap"));
    assert!(a.len() > 100_000, "{} bytes", a.len());
    assert!(a == b, "two runs of the same inputs differ");
}

/// The flags of a small segmented pass: the 5-car CP consist in 5 groups,
/// run 24 m, which takes the first two cars' groups over the site.
const SEGMENTED: [&str; 11] = [
    "simulate",
    "--consist",
    "consists/cp-1988-test-loaded.toml",
    "--segments",
    "5",
    "--approach-ties",
    "rigid",
    "--dt-s",
    "5e-5",
    "--distance-m",
    "24",
];

/// A segmented pass's groups are stitched in the train's order whatever
/// order they finish in and wherever they ran: its recording is the same
/// bytes on one thread (each group in turn), on two (groups side by side),
/// and merged from the pieces of two shards run by the shipped Slurm script.
/// A shard run again keeps its pieces; a merge missing one names it.
#[test]
fn a_segmented_recording_is_the_same_bytes_on_one_thread_two_or_from_shards() {
    let dir = scratch("threads");
    let run = |threads: &str| {
        let path = dir.join(format!("threads-{threads}.mcap"));
        let mut args = SEGMENTED.to_vec();
        args.extend([
            "--threads",
            threads,
            "--out",
            path.to_str().unwrap(),
            "--progress",
            "never",
            "--json",
        ]);
        let o = wildtwin(&args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
        assert_eq!(v["settings"]["groups"], 5);
        std::fs::read(path).unwrap()
    };
    let (one, two) = (run("1"), run("2"));
    assert!(one.len() > 100_000, "{} bytes", one.len());
    assert!(one == two, "one thread and two give different recordings");
    // the truth kept near the site is every wheel's own group's: finite,
    // the first two cars' (their groups reach the site in 24 m)
    let (wheels, _) = kept_truth(&dir.join("threads-1.mcap"));
    assert_eq!(
        wheels.len(),
        12,
        "{:?}",
        wheels.iter().map(|w| &w.0).collect::<Vec<_>>()
    );
    for (name, samples) in &wheels {
        assert!(samples.iter().all(|s| s.iter().all(|v| v.is_finite())), "{name}");
    }

    // the shipped Slurm script, as Slurm runs it for `--array=0-1`, one
    // thread a task, then its merge
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/cluster/slurm-long-train.sh");
    let (pieces, merged) = (dir.join("pieces"), dir.join("merged.mcap"));
    let slurm = |task: Option<usize>| {
        let mut c = Command::new("bash");
        c.arg(script)
            .args(&SEGMENTED[1..])
            .current_dir(MANIFEST)
            .env("WILDTWIN", env!("CARGO_BIN_EXE_wildtwin"))
            .env("WILDTWIN_PIECES", &pieces)
            .env("WILDTWIN_RECORDING", &merged)
            .env("SLURM_CPUS_PER_TASK", "1");
        match task {
            Some(i) => c
                .env("SLURM_ARRAY_TASK_ID", i.to_string())
                .env("SLURM_ARRAY_TASK_MIN", "0")
                .env("SLURM_ARRAY_TASK_COUNT", "2"),
            None => c.env("WILDTWIN_MERGE", "1"),
        };
        let o = c.output().unwrap();
        assert!(o.status.success(), "{task:?}: {}", text(&o.stderr));
        text(&o.stdout)
    };
    for task in 0..2 {
        let said = slurm(Some(task));
        assert!(said.contains(&format!("shard {task}/2:")), "{said}");
    }
    let stored: Vec<String> = std::fs::read_dir(&pieces)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(stored.len() >= 2, "{stored:?}");
    slurm(None);
    assert!(
        std::fs::read(&merged).unwrap() == one,
        "the merged shards differ from one process's recording"
    );

    // shard 1 again, one piece lost: it runs that one and keeps the rest
    let lost = pieces.join("group-0001.piece");
    std::fs::remove_file(&lost).unwrap();
    let mut args = SEGMENTED.to_vec();
    args.extend(["--pieces", pieces.to_str().unwrap(), "--shard", "1/2", "--json"]);
    let o = wildtwin(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(
        (v["ran"].as_u64(), v["interrupted"].as_bool()),
        (Some(1), Some(false)),
        "{v}"
    );
    assert_eq!(
        v["kept"].as_u64().unwrap() + 1,
        v["groups"].as_u64().unwrap(),
        "{v}"
    );
    // a merge with a piece missing names it and its shard, and pieces of
    // another scenario (run 23 m) are refused, leaving no recording
    std::fs::remove_file(&lost).unwrap();
    let out = dir.join("incomplete.mcap");
    let refused_merge = |distance: &str, message: &str| {
        let mut args = SEGMENTED.to_vec();
        args[10] = distance;
        args.extend([
            "--from-pieces",
            pieces.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let o = wildtwin(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
        assert!(text(&o.stderr).contains(message), "{}", text(&o.stderr));
        assert!(!out.exists() && !dir.join("incomplete.mcap.partial").exists());
    };
    refused_merge(
        "24",
        "group-0001.piece: is missing: group 1 (cars 2 to 2), place 1 among the groups that run, is run by shard 1 mod N",
    );
    refused_merge("23", "is a piece of another scenario");
    let o = wildtwin(&["simulate", "--threads", "0", "--no-recording"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--threads 0"), "{}", text(&o.stderr));
}

#[test]
fn an_interrupted_run_leaves_a_finished_readable_recording() {
    interrupted_by("INT", 130);
}

/// What timeout, systemd, Slurm and Kubernetes send: handled as Ctrl-C is,
/// with the status a shell reports for the signal.
#[test]
fn terminate_and_hang_up_finish_the_recording_as_ctrl_c_does() {
    interrupted_by("TERM", 143);
    interrupted_by("HUP", 129);
}

/// A run stopped by `signal` mid-recording: exit status `status`, the
/// recording finished with what was simulated and marked interrupted, and
/// the report giving what was simulated beside what was planned.
fn interrupted_by(signal: &str, status: i32) {
    let dir = scratch(&format!("interrupt-{signal}"));
    let path = dir.join("cut.mcap");
    let args = [
        "simulate",
        "--distance-m",
        "40",
        "--progress",
        "never",
        "--out",
        path.to_str().unwrap(),
    ];
    // stopped once the run is recording
    let partial = dir.join("cut.mcap.partial");
    let o = stopped_once(&args, signal, Duration::from_secs(120), || {
        std::fs::metadata(&partial).map_or(0, |m| m.len()) >= 1_000_000
    });
    assert_eq!(o.status.code(), Some(status), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains(&format!("interrupted by SIG{signal}")),
        "{}",
        text(&o.stderr)
    );
    no_partials(&dir);
    let v = python_check(&path);
    assert_eq!(v["metadata"]["run"]["interrupted"], "true");
    let simulated: f64 = v["metadata"]["run"]["simulated_s"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(simulated > 0.0 && simulated < 40.0 / 24.58, "{simulated}");
    // the report gives what was simulated, and what was planned beside it
    let out = text(&o.stdout);
    let line = out.lines().find(|l| l.contains(" steps of ")).unwrap_or("");
    let speed = 88.5 / 3.6;
    let run = format!("({simulated:.3} s, {:.1} m)", simulated * speed);
    assert!(line.contains(&run), "{run} in: {line}");
    let planned = format!(
        "interrupted, of {} steps (40.0 m) planned",
        (40.0 / speed / 2e-5_f64).ceil()
    );
    assert!(line.contains(&planned), "{planned} in: {line}");
}

/// `wildtwin ARGS` started, and stopped by `signal` once `ready` holds
/// (within `deadline`); its output.
fn stopped_once(
    args: &[&str],
    signal: &str,
    deadline: Duration,
    ready: impl Fn() -> bool,
) -> std::process::Output {
    let child = spawn_wildtwin(args);
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < deadline, "{args:?} never got ready to stop");
        std::thread::sleep(Duration::from_millis(100));
    }
    let kill = Command::new("kill")
        .args([format!("-{signal}"), child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    child.wait_with_output().unwrap()
}

/// SIGTERM (what Slurm and Kubernetes send) to a segmented pass finishes
/// its recording with what was stitched; to a shard, it stops after the
/// groups it is running, and the shard run again keeps their pieces and
/// runs the rest.
#[test]
fn a_segmented_pass_or_shard_stopped_by_sigterm_leaves_a_recording_or_resumes() {
    let dir = scratch("segmented-term");
    let path = dir.join("cut.mcap");
    // 120 m: all five groups reach the site, run on two threads in two
    // batches (four groups, then one)
    let mut args = SEGMENTED.to_vec();
    args[10] = "120";
    let pass = [
        &args[..],
        &["--progress", "never", "--out", path.to_str().unwrap()],
    ]
    .concat();
    let partial = dir.join("cut.mcap.partial");
    let o = stopped_once(&pass, "TERM", Duration::from_secs(300), || {
        std::fs::metadata(&partial).map_or(0, |m| m.len()) > 1_000_000
    });
    assert_eq!(o.status.code(), Some(143), "{}", text(&o.stderr));
    no_partials(&dir);
    let v = python_check(&path);
    assert_eq!(v["metadata"]["run"]["interrupted"], "true");

    let pieces = dir.join("pieces");
    let shard = [&args[..], &["--pieces", pieces.to_str().unwrap(), "--json"]].concat();
    let o = stopped_once(&shard, "TERM", Duration::from_secs(300), || {
        std::fs::read_dir(&pieces).is_ok_and(|d| {
            d.flatten()
                .any(|e| e.path().extension().is_some_and(|x| x == "piece"))
        })
    });
    assert_eq!(o.status.code(), Some(143), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("run the shard again"),
        "{}",
        text(&o.stderr)
    );
    let first: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(first["interrupted"], true);
    let ran = first["ran"].as_u64().unwrap();
    assert!(ran >= 1 && ran < first["groups"].as_u64().unwrap(), "{first}");
    let o = wildtwin(&shard);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let again: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(again["kept"].as_u64(), Some(ran), "{again}");
    assert_eq!(
        again["kept"].as_u64().unwrap() + again["ran"].as_u64().unwrap(),
        again["groups"].as_u64().unwrap()
    );
    assert!(
        std::fs::read_dir(&pieces)
            .unwrap()
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().ends_with(".partial"))
    );
}

/// A copy of the CP site with `edit` applied, in a scratch folder.
fn edited_site(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(site("cp-mountain-sub.toml")).unwrap();
    let path = scratch(name).join("site.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

#[test]
fn bad_instrumentation_and_outputs_are_refused_leaving_no_file() {
    type Edit = Box<dyn Fn(String) -> String>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "gauge-outside",
            Box::new(|t| t + "\n[[circuit]]\nname = \"X1\"\ngauges_m = [11.0, 12.5]\n"),
            "key `circuit[0].gauges_m`: 12.5 m lies outside the site's track",
        ),
        (
            "same-name",
            Box::new(|t| t + "\n[[circuit]]\nname = \"A2\"\ngauges_m = [1.0, 1.3]\n"),
            "key `circuit[0].name`: two sensors on the left rail are named \"A2\"",
        ),
        (
            "crib-outside",
            Box::new(|t| t.replace("first_crib = 10", "first_crib = 18")),
            "key `bar[1].cribs`: cribs 18 to 21 run past the site's last crib (19)",
        ),
        (
            "rate",
            Box::new(|t| t.replace("sample_rate_hz = 10000", "sample_rate_hz = 100000")),
            "key `chain.sample_rate_hz`: the DAQ rate 100000 Hz is above the simulation rate 50000 Hz",
        ),
    ];
    for (name, edit, expected) in cases {
        let path = edited_site(name, edit);
        let out = path.parent().unwrap().join("x.mcap");
        let o = wildtwin(&[
            "simulate",
            "--site",
            path.to_str().unwrap(),
            "--distance-m",
            "0.1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(
            err.contains(&path.display().to_string()) && err.contains(expected),
            "{name}: {err}"
        );
        assert!(!out.exists(), "{name}: a recording was written");
        no_partials(path.parent().unwrap());
    }
    let o = wildtwin(&[
        "simulate",
        "--distance-m",
        "0.1",
        "--out",
        "/nonexistent-folder/x.mcap",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr)
            .contains("--out /nonexistent-folder/x.mcap: the folder /nonexistent-folder does not exist"),
        "{}",
        text(&o.stderr)
    );
    let o = wildtwin(&["inspect", "Cargo.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("Cargo.toml: is not an MCAP file: it does not start with the MCAP magic"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn calibrate_reports_every_circuit_in_json() {
    let o = wildtwin(&["calibrate", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    let circuits = v["circuits"].as_array().unwrap();
    assert_eq!(circuits.len(), 16);
    for c in circuits {
        for key in [
            "rail",
            "crib",
            "constant_n_per_strain",
            "linearity_error",
            "window_m",
        ] {
            assert!(!c[key].is_null(), "{key}: {c}");
        }
    }
    for file in ["sbb-checkpoint.toml", "cp-12-crib.toml"] {
        let o = wildtwin(&["calibrate", &site(file), "--json"]);
        assert!(o.status.success(), "{file}: {}", text(&o.stderr));
        let v: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
        let n = v["circuits"].as_array().unwrap().len();
        assert_eq!(n, if file == "cp-12-crib.toml" { 24 } else { 12 }, "{file}");
    }
}
