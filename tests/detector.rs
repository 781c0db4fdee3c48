//! The detector (the `detector` crate, through `wildtwin detect`,
//! `evaluate` and `simulate --detect`) on a simulated pass of two loaded
//! CP test cars with perfect wheels at 88.5 km/h over the CP site: every
//! axle found and numbered, speed and loads, the same readings from the
//! file and from memory, the evaluation against the truth, readings
//! appended to the recording (read back by the Python MCAP reader), the
//! host telegram, a truncated recording and bad input.
//!
//! The approaches are laid as rigid half ties (`--approach-ties rigid`) to
//! keep the run short; the site itself is the CP site's beam ties.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

mod common;
use common::{python_check, text, wildtwin};

/// Two loaded CP test cars, every wheel perfect.
const PERFECT_CARS: &str = r#"
[consist]
name = "two loaded CP test cars, perfect wheels"
source = "Dong 1994, Table 4.2"
contact = "hertz"
hertz_constant_n_per_m1_5 = 1.15e11

[[car]]
type = "cp-1988-test-car"
load = "loaded"

[[car]]
type = "cp-1988-test-car"
load = "loaded"
"#;

const SPEED_M_S: f64 = 88.5 / 3.6;
const STATIC_N: f64 = 146.8e3;

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", text(&o.stderr));
    serde_json::from_str(&text(&o.stdout)).expect("JSON on stdout")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wildtwin-det-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The pass, simulated once: its recording and `simulate --detect --json`.
fn pass() -> &'static (PathBuf, serde_json::Value) {
    static PASS: OnceLock<(PathBuf, serde_json::Value)> = OnceLock::new();
    PASS.get_or_init(|| {
        let dir = scratch("pass");
        let consist = dir.join("two-perfect.toml");
        std::fs::write(&consist, PERFECT_CARS).unwrap();
        let out = dir.join("two-perfect.mcap");
        let v = json(&wildtwin(&[
            "simulate",
            "--consist",
            consist.to_str().unwrap(),
            "--approach-ties",
            "rigid",
            "--detect",
            "--json",
            "--progress",
            "never",
            "--out",
            out.to_str().unwrap(),
        ]));
        (out, v)
    })
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn perfect_wheels_are_all_found_in_order_with_speed_and_load() {
    let (_, v) = pass();
    let d = &v["detector"];
    assert_eq!(d["train"]["axles"], 8);
    assert_eq!(d["train"]["cars"], 2);
    let speed = d["train"]["speed_m_s"].as_f64().unwrap();
    assert!(
        (speed / SPEED_M_S - 1.0).abs() < 0.01,
        "speed {speed} m/s (tolerance 1%)"
    );
    let wheels = d["wheels"].as_array().unwrap();
    let mut expected = Vec::new();
    for car in 1..=2 {
        for truck in 1..=2 {
            for axle in 1..=2 {
                for side in ["left", "right"] {
                    expected.push((car, truck, axle, side.to_string()));
                }
            }
        }
    }
    let got: Vec<(u64, u64, u64, String)> = wheels
        .iter()
        .map(|w| {
            (
                w["car"].as_u64().unwrap(),
                w["truck"].as_u64().unwrap(),
                w["axle"].as_u64().unwrap(),
                w["side"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(got, expected, "every wheel, in train order");
    for w in wheels {
        let s = w["speed_m_s"].as_f64().unwrap();
        assert!((s / SPEED_M_S - 1.0).abs() < 0.01, "{w}");
        let avg = w["average_n"].as_f64().unwrap();
        assert!(
            (avg / STATIC_N - 1.0).abs() < 0.02,
            "average within 2% of 146.8 kN: {w}"
        );
        assert_eq!(w["cribs"], 8, "{w}");
        assert!(w["alarms"].as_array().unwrap().is_empty(), "{w}");
        let ratio = w["dynamic_ratio"].as_f64().unwrap();
        assert!(ratio > 1.0 && ratio < 1.1, "{w}");
        let coverage = w["coverage"].as_f64().unwrap();
        assert!(coverage > 0.5 && coverage < 1.0, "{w}");
    }
}

#[test]
fn the_file_and_memory_give_identical_readings() {
    let (path, v) = pass();
    let from_file = json(&wildtwin(&["detect", path_str(path), "--json"]));
    assert_eq!(from_file, v["detector"]);
}

#[test]
fn evaluate_matches_every_wheel_to_its_truth() {
    let (path, _) = pass();
    let e = json(&wildtwin(&["evaluate", path_str(path), "--json"]));
    let a = &e["aggregate"];
    assert_eq!(a["true_wheels"], 16, "{a}");
    assert_eq!(a["matched_wheels"], 16, "{a}");
    assert_eq!(a["ids_correct"], 16, "{a}");
    assert_eq!(a["true_axles"], 8);
    assert!(a["missed_wheels"].as_array().unwrap().is_empty());
    assert!(a["average_error_worst"].as_f64().unwrap().abs() < 0.02, "{a}");
    assert!(a["maximum_error_worst"].as_f64().unwrap().abs() < 0.05, "{a}");
    for level in e["alarms"].as_array().unwrap() {
        assert_eq!(
            (level["labelled"].as_u64(), level["raised"].as_u64()),
            (Some(0), Some(0)),
            "{level}"
        );
    }
    for w in e["wheels"].as_array().unwrap() {
        let static_load = w["static_load_n"].as_f64().unwrap();
        assert!((static_load / STATIC_N - 1.0).abs() < 1e-9, "{w}");
        let site = w["true_peak_site_n"].as_f64().unwrap();
        let windows = w["true_peak_windows_n"].as_f64().unwrap();
        assert!(site >= windows && windows > static_load, "{w}");
    }
    let table = text(&wildtwin(&["evaluate", path_str(path)]).stdout);
    assert!(
        table.contains("16 matched, 16 numbered right; axles 8 of 8"),
        "{table}"
    );
}

#[test]
fn appended_readings_and_the_telegram_read_back() {
    let (path, _) = pass();
    let dir = scratch("append");
    let copy = dir.join("pass.mcap");
    std::fs::copy(path, &copy).unwrap();
    let telegram = dir.join("pass.wild");
    let first = json(&wildtwin(&[
        "detect",
        path_str(&copy),
        "--append",
        "--telegram",
        path_str(&telegram),
        "--json",
    ]));
    // twice: the second run replaces the first's topics
    json(&wildtwin(&["detect", path_str(&copy), "--append", "--json"]));
    let v = python_check(&copy);
    let topics = &v["topics"];
    assert_eq!(topics["/detector/wheels"], 16, "{topics}");
    assert_eq!(topics["/detector/train"], 1, "{topics}");
    assert_eq!(
        topics["/detector/log"], 1,
        "the summary line, no alarms: {topics}"
    );
    let original = python_check(path);
    for (topic, n) in original["topics"].as_object().unwrap() {
        assert_eq!(&topics[topic], n, "{topic} copied whole");
    }
    let fields = v["fields"]["/detector/wheels"].as_array().unwrap();
    for f in ["car", "truck", "axle", "side", "maximum_n", "coverage"] {
        assert!(fields.iter().any(|x| x == f), "{fields:?}");
    }
    assert!(
        v["metadata"]["detector"]["levels"]
            .as_str()
            .unwrap()
            .contains("replace-in-service")
    );
    assert_eq!(v["attachments"], original["attachments"]);
    // the detector reads the appended file as before
    assert_eq!(json(&wildtwin(&["detect", path_str(&copy), "--json"])), first);

    // the telegram: what the library makes of the same report, and a corrupted frame refused
    let frame = std::fs::read(&telegram).unwrap();
    let bytes = std::fs::read(path).unwrap();
    let rec = detector::read_mcap(&bytes, "pass").unwrap();
    let report = detector::detect(&rec, &detector::Config::default()).unwrap();
    let expected = detector::telegram::Telegram::from_report(&report).unwrap();
    assert_eq!(frame, expected.encode());
    let read = detector::telegram::decode(&frame).unwrap();
    assert_eq!((read.axles, read.cars, read.wheels.len()), (8, 2, 16));
    let mut bad = frame.clone();
    bad[40] ^= 0x04;
    assert!(matches!(
        detector::telegram::decode(&bad),
        Err(detector::telegram::TelegramError::Crc { .. })
    ));
}

/// The recording `bytes` without its DAQ block topics.
fn without_blocks(bytes: &[u8]) -> Vec<u8> {
    use mcap::records::Record;
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = mcap::WriteOptions::new().create(&mut out).unwrap();
    let mut blocks = std::collections::HashSet::new();
    for record in detector::reader::records(bytes) {
        match record.unwrap() {
            Record::Schema { header, data } => {
                writer
                    .add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                    .unwrap();
            }
            Record::Channel(c) if c.topic.ends_with("/block") => {
                blocks.insert(c.id);
            }
            Record::Channel(c) => {
                writer
                    .add_channel_with_id(c.id, c.schema_id, &c.topic, &c.message_encoding, &c.metadata)
                    .unwrap();
            }
            Record::Message { header, data } if !blocks.contains(&header.channel_id) => {
                writer.write_to_known_channel(&header, &data).unwrap();
            }
            Record::Metadata(m) => writer.write_metadata(&m).unwrap(),
            Record::DataEnd(_) => break,
            _ => {}
        }
    }
    writer.finish().unwrap();
    drop(writer);
    out.into_inner()
}

#[test]
fn the_per_sample_messages_read_as_the_blocks_do() {
    let (path, _) = pass();
    let bytes = std::fs::read(path).unwrap();
    let blocks = detector::read_mcap(&bytes, "blocks").unwrap();
    let samples = detector::read_mcap(&without_blocks(&bytes), "samples").unwrap();
    assert_eq!(samples.cribs.len(), 16);
    assert_eq!(samples, blocks);
}

#[test]
fn a_truncated_recording_reads_up_to_the_cut() {
    let (path, _) = pass();
    let bytes = std::fs::read(path).unwrap();
    let dir = scratch("truncated");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let v = json(&wildtwin(&["detect", path_str(&cut), "--json"]));
    let issues = v["issues"].to_string();
    assert!(issues.contains("truncated"), "{issues}");
    let axles = v["train"]["axles"].as_u64().unwrap();
    assert!((1..8).contains(&axles), "{axles} axles before the cut");
    for w in v["wheels"].as_array().unwrap() {
        let avg = w["average_n"].as_f64().unwrap();
        assert!((avg / STATIC_N - 1.0).abs() < 0.02, "{w}");
    }
    // cut inside the header records: a clear error naming the file
    std::fs::write(&cut, &bytes[..200]).unwrap();
    let o = wildtwin(&["detect", path_str(&cut)]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("cut.mcap: not a readable MCAP file"), "{e}");
}

#[test]
fn corrupted_bytes_give_readings_or_an_error_never_a_panic() {
    let (path, _) = pass();
    let bytes = std::fs::read(path).unwrap();
    let config = detector::Config::default();
    for k in 1..=16 {
        let mut bad = bytes.clone();
        let at = bad.len() * k / 17;
        bad[at] ^= 0x5a;
        // a damaged chunk fails its CRC: what precedes it is read, with an issue
        if let Ok(rec) = detector::read_mcap(&bad, "bad") {
            let report = detector::detect(&rec, &config).unwrap();
            assert!(report.train.axles <= 8);
        }
    }
    // the commands that read the whole file: an exit status, never a signal
    let dir = scratch("corrupted");
    let file = dir.join("bad.mcap");
    for k in [3, 9, 14] {
        let mut bad = bytes.clone();
        let at = bad.len() * k / 17;
        bad[at] ^= 0x5a;
        for command in [&["evaluate"][..], &["inspect"], &["detect", "--append"]] {
            std::fs::write(&file, &bad).unwrap();
            let mut args = command.to_vec();
            args.insert(1, path_str(&file));
            let o = wildtwin(&args);
            assert!(
                o.status.code().is_some(),
                "{command:?} at {k}/17: {}",
                text(&o.stderr)
            );
        }
    }
}

#[test]
fn bad_detector_input_gets_clear_errors() {
    let dir = scratch("bad");
    let o = wildtwin(&["detect", path_str(&dir.join("none.mcap"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("none.mcap: cannot read the file"),
        "{}",
        text(&o.stderr)
    );
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, "not an mcap file at all").unwrap();
    let o = wildtwin(&["detect", path_str(&junk)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("junk.mcap: is not an MCAP file: it does not start with the MCAP magic"),
        "{}",
        text(&o.stderr)
    );
    let config = dir.join("rules.toml");
    std::fs::write(
        &config,
        "[[rule]]\nlevel = \"hot\"\nmeasure = \"peak\"\nthreshold_kn = 300\n",
    )
    .unwrap();
    let o = wildtwin(&["detect", path_str(&junk), "--config", path_str(&config)]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(
        e.contains("rules.toml: key `rule[0].measure`: \"peak\" is not one of"),
        "{e}"
    );
    let o = wildtwin(&["detect", "--print-config"]);
    assert!(o.status.success());
    assert!(text(&o.stdout).contains("threshold_kips = 90.0"));
}

/// The default car empty: its 63.5 mm flat strikes inside crib A3's window
/// (5.23 m, the window 5.05-5.32 m) and the empty wheel (31.1 kN) flies off
/// the rail for about a millisecond before it lands with the impact.
const EMPTY_CAR: &str = r#"
[consist]
name = "CP 1988 test car, empty, flat striking in crib A3"
source = "Dong 1994, Table 4.2 (defect synthetic)"
contact = "hertz"
hertz_constant_n_per_m1_5 = 1.15e11

[[car]]
type = "cp-1988-test-car"
load = "empty"

[[wheel]]
car = 1
truck = 1
axle = 1
side = "left"
tread = "haversine-flat"
length_mm = 63.5
strikes_at_m = 5.18
"#;

#[test]
fn an_empty_wheel_that_flies_off_the_rail_inside_a_crib_is_read_there_and_compensated_for_the_rail_s_inertia()
{
    // The wheel's load drops below the passage's lower level during its
    // flight. Read as the end of the passage (max_flight_ms = 0.01), the
    // landing's impact is thrown away as a run too short for a wheel and A3
    // reads 31 kN; bridged by the default 5 ms, A3 reads the impact:
    // measured 123 kN of the true 149 kN inside the windows (0.83). The
    // rest is the inertia of the rail between the gauges: compensated with
    // an accelerometer in each crib, the wheel's maximum is 153 kN (1.03).
    let dir = scratch("empty");
    let consist = dir.join("empty.toml");
    std::fs::write(&consist, EMPTY_CAR).unwrap();
    let site_text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sites/cp-mountain-sub.toml")).unwrap();
    let site = dir.join("cp-with-crib-accelerometers.toml");
    let with_accelerometers = site_text.replace(
        "gauge_from_tie_m = 0.165\n",
        "gauge_from_tie_m = 0.165\ncrib_accelerometers = true\n",
    );
    assert_eq!(with_accelerometers.matches("crib_accelerometers").count(), 2);
    std::fs::write(&site, with_accelerometers).unwrap();
    let rec = dir.join("empty.mcap");
    json(&wildtwin(&[
        "simulate",
        "--site",
        path_str(&site),
        "--consist",
        path_str(&consist),
        "--approach-ties",
        "rigid",
        "--out",
        path_str(&rec),
        "--json",
    ]));
    let config = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let no_flight = config("no-flight.toml", "[detector]\nmax_flight_ms = 0.01\n");
    let compensated = config(
        "compensated.toml",
        "[detector]\ninertia_compensation_kg_per_m = 67.57\n",
    );
    let flat_wheel = |v: &serde_json::Value| {
        let w = v["wheels"][0].clone();
        assert_eq!(
            (w["side"].as_str(), w["axle"].as_u64(), w["truck"].as_u64()),
            (Some("left"), Some(1), Some(1))
        );
        w
    };
    let detect = |cfg: Option<&Path>| {
        let mut args = vec!["detect", path_str(&rec), "--json"];
        if let Some(c) = cfg {
            args.extend(["--config", path_str(c)]);
        }
        flat_wheel(&json(&wildtwin(&args)))
    };
    let a3 = |w: &serde_json::Value| {
        let r = w["readings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["crib"] == "A3")
            .unwrap()
            .clone();
        r["maximum_n"].as_f64().unwrap()
    };
    let (bridged, cut, comp) = (detect(None), detect(Some(&no_flight)), detect(Some(&compensated)));
    paged_and_in_memory_read_the_same(&rec, &[None, Some(&no_flight), Some(&compensated)]);
    let eval = json(&wildtwin(&["evaluate", path_str(&rec), "--json"]));
    let truth = eval["wheels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["side"] == "left" && w["truth_wheel"] == "c1_t1_a1")
        .unwrap()["true_peak_windows_n"]
        .as_f64()
        .unwrap();
    assert!(a3(&cut) < 40e3, "A3 without bridging: {}", a3(&cut));
    let read = bridged["maximum_n"].as_f64().unwrap();
    assert!(
        a3(&bridged) > 0.78 * truth && read < 0.9 * truth,
        "bridged: A3 {} N, {read} N of {truth} N",
        a3(&bridged)
    );
    let read = comp["maximum_n"].as_f64().unwrap();
    assert!(
        (read / truth - 1.0).abs() < 0.1,
        "compensated: {read} N of {truth} N"
    );
}

/// The detector's report of `rec` with each configuration, its channels
/// read into memory and paged out to a scratch file (what `wildtwin detect`
/// reads): the same bit for bit (JSON numbers print every bit), and the
/// same samples in every channel.
fn paged_and_in_memory_read_the_same(rec: &Path, configs: &[Option<&Path>]) {
    let name = path_str(rec);
    let memory = detector::read_mcap_file(rec, name).unwrap();
    let paged = detector::read_mcap_file_paged(rec, name).unwrap();
    assert!(!memory.accelerometers.is_empty());
    let series = memory
        .cribs
        .iter()
        .map(|c| &c.series)
        .chain(memory.accelerometers.iter().map(|a| &a.series));
    let pages = paged
        .cribs
        .iter()
        .map(|c| &c.series)
        .chain(paged.accelerometers.iter().map(|a| &a.series));
    for (m, p) in series.zip(pages) {
        use detector::samples::Samples;
        assert_eq!(
            (m.start_s, m.rate_hz, m.values.len()),
            (p.start_s, p.rate_hz, p.values.len())
        );
        assert!((0..m.values.len()).all(|k| m.values[k].to_bits() == p.values.get(k).to_bits()));
    }
    assert_eq!(memory.issues, paged.issues);
    for config in configs {
        let config = match config {
            Some(path) => {
                detector::Config::from_toml(path_str(path), &std::fs::read_to_string(path).unwrap()).unwrap()
            }
            None => detector::Config::default(),
        };
        let from_memory = serde_json::to_string(&detector::detect(&memory, &config).unwrap()).unwrap();
        let from_pages = serde_json::to_string(&detector::detect(&paged, &config).unwrap()).unwrap();
        assert_eq!(from_memory, from_pages);
    }
    detector::reader::scratch_error(&paged, name).unwrap();
}

#[test]
fn the_rail_s_ringing_after_an_impact_is_not_a_wheel() {
    // A lone loaded wheelset with a 50 mm flat at 120 km/h (a pass of the
    // example sweep): the rail rings after each impact, crossing the
    // passage levels in runs far shorter than a wheel's. Bridging a flight
    // between any two runs joined them into passages that linked from crib
    // to crib into 11 "wheels" of near-zero average; a flight is now bridged
    // only between two wheel-long runs, and a linked wheel reading below
    // the passage level would be left out. The axle's two wheels are all
    // that is reported, each at its static load.
    let dir = scratch("ringing");
    let consist = dir.join("wheelset.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/consists/cp-test-wheelset.toml"
    ))
    .unwrap();
    std::fs::write(&consist, text.replace("phase_deg = 0.0", "phase_deg = 90.0")).unwrap();
    let v = json(&wildtwin(&[
        "simulate",
        "--consist",
        path_str(&consist),
        "--approach-ties",
        "rigid",
        "--dt-s",
        "5e-5",
        "--speed-km-h",
        "120",
        "--no-recording",
        "--detect",
        "--json",
    ]));
    let d = &v["detector"];
    let wheels = d["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 2, "{d}");
    assert!(
        wheels
            .iter()
            .all(|w| w["average_n"].as_f64().unwrap() > 0.95 * STATIC_N),
        "{d}"
    );
}
