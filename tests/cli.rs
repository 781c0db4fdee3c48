//! End-to-end tests of the `wildtwin` command line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `wildtwin` with `args`, run from the project's folder.
fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_wildtwin"));
    command.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    command
}

fn wildtwin(args: &[&str]) -> Output {
    command(args).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A scratch directory unique to one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wildtwin-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn modes_runs_on_its_default_the_cn_type_a_tie() {
    let o = wildtwin(&["modes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("CN Type-A"), "{out}");
    assert!(out.contains("82.57") && out.contains("1447.44"), "{out}");
}

#[test]
fn modes_json_has_the_stable_keys() {
    let o = wildtwin(&["modes", "--json", "--count", "9"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let f: Vec<f64> = v["frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(f.len(), 9);
    assert!(
        f[0].abs() < 0.5 && f[1].abs() < 0.5,
        "rigid-body modes first: {f:?}"
    );
    assert!((f[2] - 82.6).abs() < 0.826, "{f:?}");
    assert_eq!(v["dof"].as_u64(), Some(160));
    assert!(v["model"].as_str().unwrap().contains("Timoshenko"));
}

#[test]
fn track_preset_reports_the_pinned_pinned_mode() {
    let o = wildtwin(&["modes", "--preset", "br-track", "--json", "--count", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let pp = v["pinned_pinned_hz"].as_f64().expect("a pinned-pinned frequency");
    assert!(pp > 500.0 && pp < 742.0, "{pp}");
}

#[test]
fn euler_flag_switches_the_beam_theory() {
    let o = wildtwin(&["modes", "--euler", "--json", "--count", "3"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let f1 = v["frequencies_hz"][2].as_f64().unwrap();
    assert!((f1 - 83.92).abs() < 0.015 * 83.92, "{f1}");
    assert!(v["model"].as_str().unwrap().contains("Euler"));
}

#[test]
fn site_tie_is_analysed_alone() {
    let o = wildtwin(&[
        "modes",
        "--site",
        "sites/cp-mountain-sub.toml",
        "--tie",
        "--json",
        "--count",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let f = v["frequencies_hz"][2].as_f64().unwrap();
    assert!((f - 109.0).abs() < 0.05 * 109.0, "{f}");
}

#[test]
fn shapes_are_written_as_csv() {
    let dir = scratch("shapes");
    let path = dir.join("shapes.csv");
    let o = wildtwin(&["modes", "--count", "4", "--shapes", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("x_m,mode_1_") && header.contains("mode_3_82.57_hz"),
        "{header}"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 41, "one row per node");
    // mode 3 is the first bending mode: symmetric, ends at full amplitude
    let first: Vec<f64> = rows[0].split(',').map(|v| v.parse().unwrap()).collect();
    assert!((first[3].abs() - 1.0).abs() < 1e-6, "{:?}", first);
}

fn bad_site(name: &str, from: &str, to: &str) -> (PathBuf, Output) {
    bad_site_from("table-6-1-steady-state.toml", name, from, to)
}

/// Shipped site `site` with `from` replaced by `to`, analysed by `modes`.
fn bad_site_from(site: &str, name: &str, from: &str, to: &str) -> (PathBuf, Output) {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("sites").join(site);
    let text = std::fs::read_to_string(fixture).unwrap();
    assert!(text.contains(from), "fixture edit `{from}` applies");
    let path = scratch(name).join("site.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    let o = wildtwin(&["modes", "--site", path.to_str().unwrap()]);
    (path, o)
}

fn assert_refused(o: &Output, path: &Path, key: &str, rule: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(path.to_str().unwrap()), "names the file: {err}");
    assert!(err.contains(key), "names the key `{key}`: {err}");
    assert!(err.contains(rule), "names the rule `{rule}`: {err}");
    assert_eq!(err.lines().count(), 1, "one message: {err}");
    assert!(stdout(o).is_empty());
}

#[test]
fn negative_stiffness_is_refused() {
    let (path, o) = bad_site(
        "negative",
        "stiffness_n_per_m = 4.66e7",
        "stiffness_n_per_m = -4.66e7",
    );
    assert_refused(
        &o,
        &path,
        "ballast.stiffness_n_per_m",
        "must be a finite number > 0 (got -46600000)",
    );
}

#[test]
fn pad_wider_than_the_tie_spacing_is_refused() {
    let (path, o) = bad_site("wide-pad", "length_m = 0.16", "length_m = 0.75");
    assert_refused(
        &o,
        &path,
        "pad.length_m",
        "must be less than the smallest tie spacing (0.6 m)",
    );
}

#[test]
fn missing_key_is_refused() {
    let (path, o) = bad_site("missing", "mass_kg = 143.0", "");
    assert_refused(&o, &path, "tie.mass_kg", "missing (required)");
}

#[test]
fn misspelt_key_is_refused() {
    let (path, o) = bad_site("misspelt", "mass_kg = 143.0", "mass_kilograms = 143.0");
    assert_refused(&o, &path, "mass_kilograms", "unknown field");
}

#[test]
fn unknown_preset_and_missing_file_exit_2() {
    let o = wildtwin(&["modes", "--preset", "no-such-track"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown preset `no-such-track`"),
        "{}",
        stderr(&o)
    );
    let o = wildtwin(&["modes", "--site", "sites/does-not-exist.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("sites/does-not-exist.toml: cannot read the file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn every_shipped_site_loads() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/sites")).unwrap() {
        let path = entry.unwrap().path();
        let o = wildtwin(&[
            "modes",
            "--site",
            path.to_str().unwrap(),
            "--count",
            "3",
            "--json",
        ]);
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
    }
}

#[test]
fn a_wheel_attached_to_a_site_track_adds_the_coupled_wheel_track_mode() {
    // Section 3.3.1: a wheel on the track brings the first coupled
    // wheel/track frequency below the track's own lowest frequency.
    let args = |extra: &[&str]| {
        let mut a = vec![
            "modes",
            "--site",
            "sites/table-6-1-steady-state.toml",
            "--json",
            "--count",
            "2",
        ];
        a.extend_from_slice(extra);
        let o = wildtwin(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        (
            v["frequencies_hz"][0].as_f64().unwrap(),
            v["dof"].as_u64().unwrap(),
        )
    };
    let (bare, dof) = args(&[]);
    let (wheel, dof_wheel) = args(&["--wheel", "6.3:500"]);
    let (sprung, dof_sprung) = args(&["--wheel", "6.3:500:1500:1.5e6"]);
    assert!(wheel < 0.8 * bare, "{wheel} vs track {bare}");
    assert_eq!((dof_wheel, dof_sprung), (dof, dof + 1));
    assert!(sprung < 10.0, "the sprung mode comes first: {sprung}");
    let o = wildtwin(&[
        "modes",
        "--site",
        "sites/table-6-1-steady-state.toml",
        "--wheel",
        "6.3:-5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--wheel 6.3:-5: MASS_KG must be > 0"),
        "{}",
        stderr(&o)
    );
    let o = wildtwin(&[
        "modes",
        "--site",
        "sites/table-6-1-steady-state.toml",
        "--wheel",
        "99:500",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not on the rail"), "{}", stderr(&o));
}

#[test]
fn simulate_reports_the_ground_truth_as_json() {
    let dir = scratch("simulate");
    let csv = dir.join("truth.csv");
    let o = wildtwin(&[
        "simulate",
        "--preset",
        "br-haversine",
        "--json",
        "--record-tie",
        "10",
        "--record-shear-at-m",
        "8.2",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let w = &v["wheels"][0];
    for key in [
        "id",
        "static_load_n",
        "peak_contact_n",
        "min_contact_n",
        "peak_time_s",
        "peak_x_m",
    ] {
        assert!(!w[key].is_null(), "wheels[0].{key}");
    }
    for key in ["dof", "steps", "dt_s", "wall_s"] {
        assert!(!v["run"][key].is_null(), "run.{key}");
    }
    assert_eq!(w["static_load_n"].as_f64(), Some(82e3));
    assert!(w["peak_contact_n"].as_f64().unwrap() > 2.5 * 82e3);
    assert!(v["ties"][0]["peak_pad_n"].as_f64().unwrap() > 82e3 / 2.0);
    let shear = v["gauges"][0]["peak_shear"].as_f64().unwrap();
    assert!(shear > 300e-6 && shear < 1500e-6, "{shear}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with("t_s,wheel0_x_m,wheel0_contact_n"), "{header}");
    assert_eq!(
        text.lines().count() as u64,
        v["run"]["steps"].as_u64().unwrap() + 2
    );
}

#[test]
fn simulate_refuses_bad_input_with_status_2() {
    for (args, message) in [
        (
            vec!["simulate", "--preset", "br-haversine", "--dt-s", "1e-3"],
            "too coarse for the contact resonance",
        ),
        (vec!["simulate", "--preset", "nope"], "unknown preset `nope`"),
        (
            vec!["simulate", "--preset", "br-haversine", "--contact", "magic"],
            "--contact magic: must be one of",
        ),
        (
            vec!["simulate", "--preset", "br-haversine", "--record-tie", "99"],
            "--record-tie 99: the track has ties 0 to 20",
        ),
        (
            vec!["simulate", "--preset", "br-haversine", "--speed-km-h=-5"],
            "--speed-km-h must be >= 0 and at most 2000",
        ),
    ] {
        let o = wildtwin(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn a_run_past_half_the_critical_speed_is_warned_unless_its_supports_are_bonded() {
    let fast = [
        "simulate",
        "--preset",
        "steady-table-6.1",
        "--speed-km-h",
        "800",
        "--distance-m",
        "0.5",
    ];
    let o = wildtwin(&fast);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("of the track's critical speed"),
        "{}",
        stderr(&o)
    );
    let o = wildtwin(&[&fast[..], &["--supports", "bonded"]].concat());
    assert!(
        o.status.success() && !stderr(&o).contains("warning"),
        "{}",
        stderr(&o)
    );
    let o = wildtwin(&["simulate", "--supports", "bonded", "--duration-s", "0.01"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--supports applies to a single-vehicle run"),
        "{}",
        stderr(&o)
    );
}

/// Complete wheelsets run on coupled rails, and say so in `--json`'s
/// settings; elsewhere they are refused with exit 2, naming the rule.
#[test]
fn complete_wheelsets_run_on_coupled_rails_only() {
    let short = ["--no-recording", "--distance-m", "0.3", "--json"];
    let o = wildtwin(
        &[
            &["simulate", "--rails", "coupled", "--wheelsets", "complete"],
            &short[..],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["settings"]["wheelsets"], "complete");
    assert_eq!(v["wheels"].as_array().unwrap().len(), 8);
    for (args, message) in [
        (
            vec!["simulate", "--wheelsets", "complete", "--no-recording"],
            "--wheelsets complete: joins the two rails' wheels: needs rails = \"coupled\"",
        ),
        (
            vec![
                "simulate",
                "--preset",
                "cp-empty-flats",
                "--wheelsets",
                "complete",
            ],
            "--wheelsets applies to train runs",
        ),
    ] {
        let o = wildtwin(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
}

/// `--segments N` cuts a consist into groups and says so; a single
/// vehicle, a count of 0 and a fixed window are refused with exit 2.
#[test]
fn segments_cut_a_consist_and_are_refused_where_they_cannot_apply() {
    let o = wildtwin(&[
        "simulate",
        "--consist",
        "consists/cp-1988-test-loaded.toml",
        "--segments",
        "5",
        "--guard-trucks",
        "1",
        "--run-in-m",
        "5",
        "--approach-ties",
        "rigid",
        "--dt-s",
        "5e-5",
        "--no-recording",
        "--distance-m",
        "0.5",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["settings"]["segments"], "5");
    assert_eq!(v["settings"]["groups"], 5);
    assert_eq!(v["settings"]["guard_trucks"], 1);
    assert_eq!(v["settings"]["run_in_m"], 5.0);
    let warnings = v["warnings"].to_string();
    assert!(
        warnings.contains("guard_trucks = 1 is fewer than the default 2 a side")
            && warnings.contains("run_in_m = 5 is shorter than the default 10 m"),
        "{warnings}"
    );
    assert_eq!(v["wheels"].as_array().unwrap().len(), 40);
    for (args, message) in [
        (
            vec!["simulate", "--preset", "cp-empty-flats", "--segments", "2"],
            "--segments, --guard-trucks and --run-in-m apply to train runs",
        ),
        (
            vec!["simulate", "--guard-trucks", "3"],
            "--guard-trucks 3: shapes the groups of a segmented pass, and this pass runs the whole train in one window",
        ),
        (
            vec![
                "simulate",
                "--consist",
                "consists/cp-1988-test-loaded.toml",
                "--segments",
                "2",
                "--run-in-m=-2",
            ],
            "--run-in-m -2: must be from 0 to 1000 m",
        ),
        (vec!["simulate", "--segments", "0"], "a number of groups >= 1"),
        (
            vec![
                "simulate",
                "--consist",
                "consists/cp-1988-test-loaded.toml",
                "--segments",
                "2",
                "--window-ties",
                "200",
            ],
            "sizes one window for the whole train",
        ),
    ] {
        let o = wildtwin(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn every_simulate_preset_runs() {
    for preset in ["cp-empty-flats", "steady-table-6.1", "corrugation-table-7.1"] {
        let o = wildtwin(&["simulate", "--preset", preset, "--json", "--distance-m", "1.5"]);
        assert!(o.status.success(), "{preset}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v["wheels"].as_array().unwrap().len(), 2, "{preset}: a bogie side");
    }
}

#[test]
fn simulate_runs_named_vehicles_over_a_site_on_a_moving_window() {
    let dir = scratch("tread");
    let profile = dir.join("flat.csv");
    let text = wildtwin::scenario::profile::write(1.0, "synthetic 40 mm haversine flat", 0.5, |a| {
        let s = a * 0.5; // arc on a 0.5 m radius
        if s < 0.04 {
            wildtwin::model::irregularity::WheelDefect::haversine_depth(0.04, 0.5)
                * 0.5
                * (1.0 - (2.0 * std::f64::consts::PI * s / 0.04).cos())
        } else {
            0.0
        }
    });
    std::fs::write(&profile, text).unwrap();
    let tread = format!("0:{}:1.0", profile.display());
    let o = wildtwin(&[
        "simulate",
        "--site",
        "sites/br-newton-clark.toml",
        "--vehicle",
        "br-wheel",
        "--tread",
        &tread,
        "--window-ties",
        "15",
        "--distance-m",
        "25",
        "--speed-km-h",
        "60",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["run"]["window_shifts"].as_u64().unwrap() >= 25, "{}", v["run"]);
    let w = &v["wheels"][0];
    assert!(
        w["peak_contact_n"].as_f64().unwrap() > 1.3 * 82e3,
        "the profile's flat strikes: {w}"
    );
    assert!(
        w["peak_x_m"].as_f64().unwrap() > 16.0,
        "beyond the 21-tie site: {w}"
    );
    // bad treads and vehicles are named
    for (args, message) in [
        (
            vec!["--tread", "5:haversine:50"],
            "--tread 5:haversine:50: there are wheels 0 to 0",
        ),
        (
            vec!["--tread", "0:haversine:x"],
            "LENGTH_MM `x` is not a finite number",
        ),
        (vec!["--vehicle", "tram"], "--vehicle tram: the vehicles are"),
    ] {
        let mut a = vec![
            "simulate",
            "--site",
            "sites/br-newton-clark.toml",
            "--distance-m",
            "1",
        ];
        if args[0] != "--vehicle" {
            a.extend(["--vehicle", "br-wheel"]);
        }
        a.extend(args.iter().copied());
        let o = wildtwin(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{a:?}: {}", stderr(&o));
    }
}

#[test]
fn simulate_takes_rail_defects_and_a_duration() {
    let run = |rail: &[&str]| {
        let mut a = vec![
            "simulate",
            "--site",
            "sites/table-6-1-steady-state.toml",
            "--vehicle",
            "table-7.1",
        ];
        a.extend(["--speed-km-h", "100", "--duration-s", "0.16", "--json"]);
        a.extend(rail.iter().copied());
        let o = wildtwin(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        (
            v["wheels"][0]["peak_contact_n"].as_f64().unwrap(),
            v["run"]["steps"].as_u64().unwrap(),
        )
    };
    let (smooth, steps) = run(&[]);
    let (joint, _) = run(&["--rail-defect", "joint:7.5:5:3.4:1:0.04:8"]);
    assert_eq!(steps, 8000);
    assert!(
        joint > 1.5 * smooth,
        "a dipped joint strikes: {joint} vs {smooth}"
    );
    let o = wildtwin(&[
        "simulate",
        "--preset",
        "br-haversine",
        "--rail-defect",
        "dip:1:-150:2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--rail-defect dip:1:-150:2: wrong number of fields, or a length"),
        "{}",
        stderr(&o)
    );
}

/// A consist file in a scratch directory (profile files resolve there).
fn consist_file(name: &str, text: &str) -> PathBuf {
    let path = scratch(name).join("consist.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `simulate --json` of `consist` over the first 0.2 m of its pass on the
/// CP site at dt = 5e-5 s, without a recording, with `extra` arguments.
fn simulate_briefly(consist: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "simulate",
        "--site",
        "sites/cp-mountain-sub.toml",
        "--consist",
        consist,
        "--distance-m",
        "0.2",
        "--dt-s",
        "5e-5",
        "--no-recording",
        "--json",
    ];
    args.extend_from_slice(extra);
    wildtwin(&args)
}

#[test]
fn simulate_runs_a_consist_on_both_rails_with_wheel_identities() {
    let o = simulate_briefly("consists/cp-1988-test-empty.toml", &["--progress", "always"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let wheels = v["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 40, "5 cars, 4 axles, 2 sides");
    assert_eq!(v["axles"], 20);
    let w = &wheels[1];
    for key in [
        "car",
        "truck",
        "axle",
        "side",
        "static_load_n",
        "peak_contact_n",
        "min_contact_n",
        "peak_x_m",
    ] {
        assert!(!w[key].is_null(), "missing {key}: {w}");
    }
    assert_eq!((w["car"].as_u64(), w["side"].as_str()), (Some(1), Some("right")));
    assert!((w["static_load_n"].as_f64().unwrap() - 31.1e3).abs() < 1e-3);
    // the progress bar reports the simulated distance on stderr
    assert!(stderr(&o).contains("m simulated"), "{}", stderr(&o));
}

#[test]
fn simulate_runs_a_consist_on_coupled_rails() {
    let o = simulate_briefly("consists/cp-test-car-loaded.toml", &["--rails", "coupled"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["run"]["rails"], "coupled");
    let wheels = v["wheels"].as_array().unwrap();
    assert_eq!(wheels.len(), 8, "1 car, 4 axles, 2 sides");
    for w in wheels {
        let (p, s) = (
            w["peak_contact_n"].as_f64().unwrap(),
            w["static_load_n"].as_f64().unwrap(),
        );
        assert!(p.is_finite() && p > 0.5 * s, "{w}");
    }
}

#[test]
fn an_unknown_rail_model_is_refused() {
    let (path, o) = bad_site("rails", "[track]\n", "[track]\nrails = \"both\"\n");
    assert_refused(
        &o,
        &path,
        "track.rails",
        "must be one of [\"independent\", \"coupled\"] (got \"both\")",
    );
}

#[test]
fn coupled_rails_on_a_continuous_foundation_are_refused() {
    let (path, o) = bad_site_from(
        "fig-3-9-car-wheel-track.toml",
        "coupled-continuous",
        "[track]\n",
        "[track]\nrails = \"coupled\"\n",
    );
    assert_refused(
        &o,
        &path,
        "track.rails",
        "needs discrete ties to couple the rails",
    );
}

#[test]
fn bad_consists_are_refused_naming_file_and_entry() {
    let head = "[consist]\nname = \"x\"\n";
    let cases = [
        (
            "unknown-type",
            format!("{head}[[car]]\ntype = \"hoper\"\n"),
            "key `car[0].type`: unknown car type \"hoper\"",
        ),
        (
            "twice",
            format!(
                "{head}[[car]]\ntype = \"cp-1988-test-car\"\n[[wheel]]\ncar = 1\ntruck = 2\naxle = 1\nside = \"left\"\ntread = \"perfect\"\n[[wheel]]\ncar = 1\ntruck = 2\naxle = 1\nside = \"left\"\ntread = \"perfect\"\n"
            ),
            "key `wheel[1]`: car 1 truck 2 axle 1 left is already named by wheel[0]",
        ),
        (
            "missing-profile",
            format!(
                "{head}[[car]]\ntype = \"cp-1988-test-car\"\n[[wheel]]\ncar = 1\ntruck = 1\naxle = 1\nside = \"right\"\ntread = \"profile\"\nfile = \"wheels/lost.csv\"\n"
            ),
            "key `wheel[0].file`: profile \"wheels/lost.csv\"",
        ),
    ];
    for (name, text, expected) in cases {
        let path = consist_file(name, &text);
        let o = wildtwin(&[
            "simulate",
            "--site",
            "sites/cp-mountain-sub.toml",
            "--consist",
            path.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains(&path.display().to_string()) && err.contains(expected),
            "{name}: {err}"
        );
    }
    // a malformed profile: the row's line and rule
    let dir = scratch("malformed-profile");
    std::fs::create_dir_all(dir.join("wheels")).unwrap();
    std::fs::write(
        dir.join("wheels/bad.csv"),
        "# diameter_m: 0.9144\nangle_deg,radius_deviation_mm\n0,x\n",
    )
    .unwrap();
    let path = dir.join("consist.toml");
    std::fs::write(
        &path,
        format!("{head}[[car]]\ntype = \"cp-1988-test-car\"\n[[wheel]]\ncar = 1\ntruck = 1\naxle = 1\nside = \"right\"\ntread = \"profile\"\nfile = \"wheels/bad.csv\"\n"),
    )
    .unwrap();
    let o = wildtwin(&[
        "simulate",
        "--site",
        "sites/cp-mountain-sub.toml",
        "--consist",
        path.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("key `wheel[0].file`: profile \"wheels/bad.csv\""),
        "{}",
        stderr(&o)
    );
    // a train longer than the window
    let o = wildtwin(&[
        "simulate",
        "--site",
        "sites/cp-mountain-sub.toml",
        "--consist",
        "consists/cp-1988-test-loaded.toml",
        "--window-ties",
        "60",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("consists/cp-1988-test-loaded.toml")
            && err.contains("a window of 60 ties")
            && err.contains("use at least 141 ties"),
        "{err}"
    );
}

#[test]
fn a_short_run_reads_as_a_user_expects() {
    let dir = scratch("short-run");
    let path = dir.join("short.mcap");
    let p = path.to_str().unwrap();
    let o = wildtwin(&["simulate", "--duration-s", "0.05", "--out", p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains(": 1 car, 4 axles, 88.5 km/h"), "{out}");
    assert!(
        out.contains("(0.050 s, 1.2 m)") && out.contains("s wall per simulated s"),
        "{out}"
    );
    // a command that works as printed: the binary is not on the test's PATH
    let summary = out.lines().find(|l| l.contains("summary:")).unwrap();
    let program = summary.split_whitespace().nth(1).unwrap();
    assert!(Path::new(program).is_file() || program == "wildtwin", "{summary}");
    // nobody reached the site: the site peaks say so, and the detector says why
    assert!(out.contains("NaN"), "{out}");
    let o = wildtwin(&["detect", p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("no wheel detected") && out.contains("0 axles, 0 cars"),
        "{out}"
    );
    // inspect shows numbers as they were meant, not their float noise
    let o = wildtwin(&["inspect", p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("  speed_m_s: 24.5833333\n"), "{out}");
    let noisy = out.lines().find(|l| {
        l.split(|c: char| !(c.is_ascii_digit() || c == '.'))
            .any(|w| w.split_once('.').is_some_and(|(_, f)| f.len() > 12))
    });
    assert!(noisy.is_none(), "float noise: {noisy:?}");
    // --json keeps the earlier keys and adds the new ones beside them
    let o = wildtwin(&["simulate", "--duration-s", "0.05", "--no-recording", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let run = &v["run"];
    for key in [
        "dof_per_rail",
        "window_ties",
        "steps",
        "dt_s",
        "distance_m",
        "simulated_s",
        "wall_s",
        "wall_per_simulated",
    ] {
        assert!(run[key].is_number(), "{key}: {run}");
    }
    let (lo, hi) = (
        run["dof_per_rail_min"].as_u64().unwrap(),
        run["dof_per_rail_max"].as_u64().unwrap(),
    );
    assert!(
        lo <= run["dof_per_rail"].as_u64().unwrap() && run["dof_per_rail"].as_u64().unwrap() <= hi,
        "{run}"
    );
    assert_eq!(run["steps"], run["planned_steps"]);
    assert_eq!(run["interrupted"], false);
    let wheel = &v["wheels"][0];
    for key in [
        "static_load_n",
        "peak_contact_n",
        "min_contact_n",
        "peak_time_s",
        "peak_x_m",
    ] {
        assert!(wheel[key].is_number(), "{key}: {wheel}");
    }
    assert!(
        wheel["site_peak_contact_n"].is_null(),
        "not on the site yet: {wheel}"
    );
}

#[test]
fn receptance_reports_a_hammer_test_of_the_default_site() {
    let o = wildtwin(&[
        "receptance",
        "--midspan",
        "--from-hz",
        "500",
        "--to-hz",
        "1500",
        "--points",
        "101",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["frequencies_hz"].as_array().unwrap().len(), 101);
    let magnitude = v["magnitude_m_per_n"].as_array().unwrap();
    assert!(magnitude.iter().all(|m| m.as_f64().unwrap() > 0.0));
    // the pinned-pinned peak of the CP site with 40 ties either side: the
    // band edge of the long track, 2.2% above the 21-tie site's own mode
    let peaks: Vec<f64> = v["peaks_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_f64().unwrap())
        .collect();
    assert!(peaks.iter().any(|p| (1040.0..1060.0).contains(p)), "{peaks:?}");
    let dir = scratch("receptance");
    let csv = dir.join("h.csv");
    let o = wildtwin(&[
        "receptance",
        "--on-tie",
        "--points",
        "30",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("response on the tie 10 (rail seat)"),
        "{}",
        stdout(&o)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 31);
    let html = dir.join("h.html");
    let o = wildtwin(&[
        "receptance",
        "--midspan",
        "--points",
        "40",
        "--plot",
        html.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert_eq!(page.matches("<svg ").count(), 2, "magnitude and phase");
    assert!(
        page.contains("<p>Peaks: ") && page.contains("1.00e-9"),
        "peaks, decade ticks: {page}"
    );
    // the CP test car's 650 kg unsprung mass on a linearised Hertz contact:
    // one coupled wheel/track resonance, in the thesis's 30-60 Hz (section 3.3.1)
    let o = wildtwin(&[
        "receptance",
        "--wheel-mass-kg",
        "650",
        "--contact-stiffness-n-per-m",
        "1.4e9",
        "--from-hz",
        "20",
        "--to-hz",
        "500",
        "--points",
        "60",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let coupled = v["wheel"]["coupled_resonances_hz"].as_array().unwrap();
    assert_eq!(coupled.len(), 1, "{coupled:?}");
    assert!(
        (30.0..60.0).contains(&coupled[0].as_f64().unwrap()),
        "{coupled:?}"
    );
    assert!(text.starts_with("frequency_hz,magnitude_m_per_n,phase_deg,real_m_per_n,imag_m_per_n\n"));
}

/// On a site with coupled rails, `--other-rail` gives the cross-rail
/// receptance: the hammer on the left rail over the middle tie, the
/// response on the right rail there, smaller than the point receptance at
/// every frequency (it passes through two pads and the tie).
#[test]
fn receptance_on_coupled_rails_reads_the_other_rail() {
    let dir = scratch("receptance-coupled");
    let site = dir.join("coupled.toml");
    let text = std::fs::read_to_string("sites/cp-mountain-sub.toml").unwrap();
    assert!(text.contains("# rails = \"coupled\""));
    std::fs::write(
        &site,
        text.replace("# rails = \"coupled\"", "rails = \"coupled\""),
    )
    .unwrap();
    let magnitudes = |extra: &[&str]| {
        let mut args = vec!["receptance", site.to_str().unwrap(), "--points", "30", "--json"];
        args.extend(extra);
        let o = wildtwin(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        let m: Vec<f64> = v["magnitude_m_per_n"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m.as_f64().unwrap())
            .collect();
        (m, v["response"].as_str().unwrap().to_string())
    };
    let (point, _) = magnitudes(&[]);
    let (cross, response) = magnitudes(&["--other-rail"]);
    assert!(response.starts_with("other rail at"), "{response}");
    let o = wildtwin(&[
        "receptance",
        "--rails",
        "coupled",
        "--other-rail",
        "--points",
        "30",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["magnitude_m_per_n"].as_array().unwrap().len(), 30);
    let flagged: Vec<f64> = v["magnitude_m_per_n"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_f64().unwrap())
        .collect();
    assert_eq!(
        flagged, cross,
        "--rails coupled is the site file's rails = \"coupled\""
    );
    assert!(
        point.iter().zip(&cross).all(|(p, c)| *c > 0.0 && c < p),
        "{point:?} {cross:?}"
    );
}

#[test]
fn receptance_refuses_a_bad_band_or_point_with_status_2() {
    for (args, message) in [
        (
            vec!["receptance", "--from-hz=-5"],
            "need 0 < --from-hz < --to-hz <= 100000",
        ),
        (
            vec!["receptance", "--from-hz", "3000", "--to-hz", "20"],
            "need 0 < --from-hz < --to-hz",
        ),
        (
            vec!["receptance", "--points", "1"],
            "--points 1: must be from 2 to 100000",
        ),
        (
            vec!["receptance", "--at-m", "500"],
            "x = 500 m is not on the rail, which runs from",
        ),
        (vec!["receptance", "nowhere.toml"], "nowhere.toml"),
        (
            vec!["receptance", "--wheel-mass-kg", "1e300"],
            "--wheel-mass-kg: 1e300 is out of the plausible range of a mass",
        ),
        (
            vec!["receptance", "--extra-ties", "1000000"],
            "--extra-ties 1000000: must be at most 1000",
        ),
        (
            vec!["receptance", "sites/fig-3-9-car-wheel-track.toml", "--on-tie"],
            "--on-tie: sites/fig-3-9-car-wheel-track.toml has no ties",
        ),
        (
            vec!["receptance", "--other-rail"],
            "models one rail (rails = \"independent\"); add --rails coupled",
        ),
        (
            vec![
                "receptance",
                "sites/fig-3-9-car-wheel-track.toml",
                "--rails",
                "coupled",
            ],
            "--rails coupled: sites/fig-3-9-car-wheel-track.toml is a continuous foundation",
        ),
    ] {
        let o = wildtwin(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
}

/// `simulate --json` of the default train over 1 m of its pass with the
/// kernels on `vectors` (`WILDTWIN_VECTORS`).
fn simulate_on_vectors(vectors: &str) -> Output {
    command(&["simulate", "--distance-m", "1", "--no-recording", "--json"])
        .env("WILDTWIN_VECTORS", vectors)
        .output()
        .expect("the binary runs")
}

/// The kernels built for AVX2 give what the baseline build gives, bit for
/// bit: every contact force and every setting of the JSON, all but the
/// timings and the vectors' name (`numerics::vectors`). A processor without
/// AVX2 refuses it, naming the variable.
#[test]
fn the_kernels_give_the_same_bits_on_every_vector_width() {
    let baseline = simulate_on_vectors("baseline");
    assert!(baseline.status.success(), "{}", stderr(&baseline));
    let wide = simulate_on_vectors("avx2");
    if !wide.status.success() {
        assert_eq!(wide.status.code(), Some(2));
        assert!(
            stderr(&wide).contains("WILDTWIN_VECTORS=avx2: this processor lacks AVX2"),
            "{}",
            stderr(&wide)
        );
        return;
    }
    let mut values =
        [&baseline, &wide].map(|o| serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap());
    let names = values.each_mut().map(|v| {
        let run = v["run"].as_object_mut().unwrap();
        for timing in ["wall_s", "wall_per_simulated"] {
            assert!(run.remove(timing).is_some(), "run.{timing}");
        }
        run.remove("vectors")
    });
    assert_eq!(names, [Some("baseline".into()), Some("avx2".into())]);
    assert!(
        values[0]["wheels"].as_array().unwrap().len() == 8,
        "the default car's wheels"
    );
    assert_eq!(values[0], values[1]);
}

#[test]
fn an_unknown_vector_width_is_refused_with_status_2() {
    let o = simulate_on_vectors("avx9");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("WILDTWIN_VECTORS=avx9: expected one of baseline, avx2"),
        "{}",
        stderr(&o)
    );
}
