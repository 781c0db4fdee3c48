//! Hostile and unlucky use (issue 16): outputs that are not regular files,
//! paths that cannot be written, a stdout that fails, a killed run's
//! leftovers, a sweep stopped by a signal, and run records that lie about
//! themselves. Each test failed before its fix.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{text, wildtwin_in};

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wildtwin-hard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    wildtwin_in(Path::new(MANIFEST), args)
}

/// A recording of the default train's first `seconds` in `dir`.
fn recording(dir: &Path, seconds: &str) -> PathBuf {
    let path = dir.join(format!("first-{seconds}-s.mcap"));
    let o = run(&[
        "simulate",
        "--duration-s",
        seconds,
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    path
}

/// A short recording: the train does not reach the site.
fn short_recording(dir: &Path) -> PathBuf {
    recording(dir, "0.02")
}

fn refused(o: &Output, message: &str) {
    assert_eq!(o.status.code(), Some(2), "{}{}", text(&o.stdout), text(&o.stderr));
    let e = text(&o.stderr);
    assert!(e.contains(message), "`{message}` not in: {e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    assert!(!e.contains(".partial"), "names the temporary file: {e}");
}

#[test]
fn an_output_that_is_not_a_regular_file_is_refused_before_any_work() {
    let dir = scratch("targets");
    let fifo = dir.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let started = Instant::now();
    let o = run(&[
        "simulate",
        "--duration-s",
        "0.01",
        "--out",
        fifo.to_str().unwrap(),
    ]);
    refused(&o, "fifo: is a FIFO, not a regular file");
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "refused before preparing the run"
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    let rec = short_recording(&dir);
    let o = run(&["detect", rec.to_str().unwrap(), "--telegram", "/dev/null"]);
    refused(&o, "/dev/null: is a character device, not a regular file");
    let o = run(&["wheel-profile", "haversine-flat", "--out", dir.to_str().unwrap()]);
    refused(&o, "is a folder, not a regular file");
    let o = run(&["modes", "--shapes", "/dev/null"]);
    refused(&o, "/dev/null: is a character device");
    // a link to a regular file is followed: the file replaced, the link kept
    let real = dir.join("real.csv");
    std::fs::write(&real, "old").unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let o = run(&["wheel-profile", "haversine-flat", "--out", link.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(&real).unwrap().contains("haversine"));
}

#[test]
fn an_output_that_cannot_be_created_is_refused_naming_the_users_path() {
    let dir = scratch("io");
    let started = Instant::now();
    let o = run(&["simulate", "--out", "/nonexistent/dir/x.mcap"]);
    refused(
        &o,
        "/nonexistent/dir/x.mcap: the folder /nonexistent/dir does not exist",
    );
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "refused before simulating"
    );
    let rec = short_recording(&dir);
    let o = run(&[
        "detect",
        rec.to_str().unwrap(),
        "--telegram",
        "/nonexistent/t.bin",
    ]);
    refused(&o, "/nonexistent/t.bin: the folder /nonexistent does not exist");
    // a folder that exists but refuses writing: the OS error, once
    let locked = dir.join("locked");
    std::fs::create_dir_all(&locked).unwrap();
    let mut mode = std::fs::metadata(&locked).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut mode, 0o500);
    std::fs::set_permissions(&locked, mode).unwrap();
    let target = locked.join("t.bin");
    if std::fs::File::create(locked.join("probe")).is_err() {
        // (root writes anywhere: the check applies to other users)
        let o = run(&[
            "detect",
            rec.to_str().unwrap(),
            "--telegram",
            target.to_str().unwrap(),
        ]);
        refused(&o, "t.bin: cannot write: Permission denied");
        assert_eq!(
            text(&o.stderr).matches("os error").count(),
            1,
            "{}",
            text(&o.stderr)
        );
    }
}

#[test]
fn a_stale_partial_from_a_killed_run_is_reported_and_replaced() {
    let dir = scratch("stale");
    let path = dir.join("x.mcap");
    std::fs::write(dir.join("x.mcap.partial"), "killed mid-run").unwrap();
    let o = run(&[
        "simulate",
        "--duration-s",
        "0.01",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("x.mcap.partial is left from a run that did not finish"));
    assert!(!dir.join("x.mcap.partial").exists());
    assert!(std::fs::metadata(&path).unwrap().len() > 1000);
}

#[test]
fn a_failed_write_to_stdout_is_an_error_not_a_panic() {
    let dir = scratch("stdout");
    let rec = short_recording(&dir);
    let rec = rec.to_str().unwrap();
    for args in [
        vec!["inspect", rec],
        vec!["detect", rec, "--json"],
        vec!["detect", "--print-config"],
        vec!["sweep", "plan"],
        vec!["calibrate"],
        vec!["simulate", "--duration-s", "0.01", "--no-recording"],
    ] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
            .args(&args)
            .current_dir(MANIFEST)
            .stdout(Stdio::from(full))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", text(&o.stderr));
        let e = text(&o.stderr);
        assert!(
            e.contains("writing to standard output") && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
}

/// Run the two-pass quick sweep into `out` (one thread), as a child.
fn quick_sweep(out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args([
            "sweep",
            "run",
            "sweeps/flats-quick.toml",
            "--threads",
            "1",
            "--progress",
            "never",
            "--out",
        ])
        .arg(out)
        .current_dir(MANIFEST)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn records(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn a_sweep_stopped_by_a_signal_finishes_its_run_in_flight_and_resumes() {
    let dir = scratch("sweep-term");
    let out = dir.join("quick");
    let child = quick_sweep(&out);
    let start = Instant::now();
    while !out.join("runs").is_dir() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the sweep never started"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(143),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    assert!(
        text(&o.stderr).contains("interrupted by SIGTERM"),
        "{}",
        text(&o.stderr)
    );
    let done = records(&out).len();
    assert!(done < 2, "the second run did not start: {done} records");
    assert!(
        records(&out)
            .iter()
            .all(|p| p.extension().is_some_and(|e| e == "json"))
    );
    let o = quick_sweep(&out).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains(&format!("{} were done before, 0 left", done)),
        "{}",
        text(&o.stdout)
    );
    assert_eq!(records(&out).len(), 2);
}

#[test]
fn a_run_record_under_another_runs_name_is_refused_on_resume_and_merge() {
    let dir = scratch("sweep-records");
    let out = dir.join("quick");
    let o = quick_sweep(&out).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let runs = records(&out);
    assert_eq!(runs.len(), 2);
    std::fs::copy(&runs[0], &runs[1]).unwrap();
    let name = |p: &Path| p.file_stem().unwrap().to_string_lossy().into_owned();
    let (kept, overwritten) = (name(&runs[0]), name(&runs[1]));
    let o = quick_sweep(&out).wait_with_output().unwrap();
    refused(
        &o,
        &format!("(identity {kept}), but its name says identity {overwritten}"),
    );
    let o = run(&[
        "sweep",
        "merge",
        out.to_str().unwrap(),
        "--out",
        dir.join("merged").to_str().unwrap(),
    ]);
    refused(
        &o,
        &format!("(identity {kept}), but its name says identity {overwritten}"),
    );
}

/// Run `wildtwin ARGS` with a deadline; its output, or a failure if it
/// hangs.
fn run_within(args: &[&str], seconds: u64) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(args)
        .current_dir(MANIFEST)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(seconds) {
            let _ = child.kill();
            panic!("{args:?} ran over {seconds} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

const READERS: [&str; 3] = ["inspect", "detect", "evaluate"];

/// A recording whose leading wheels cross part of the site.
fn recording_with_wheels(dir: &Path) -> Vec<u8> {
    std::fs::read(recording(dir, "0.3")).unwrap()
}

#[test]
fn every_reader_recovers_a_truncated_recording_and_says_so() {
    let dir = scratch("damaged");
    let whole = recording_with_wheels(&dir);
    for cut in [whole.len() * 3 / 4, whole.len() - 100, whole.len() - 1] {
        let path = dir.join(format!("cut-{cut}.mcap"));
        std::fs::write(&path, &whole[..cut]).unwrap();
        for reader in READERS {
            let o = run_within(&[reader, path.to_str().unwrap()], 20);
            let said = format!("{}{}", text(&o.stdout), text(&o.stderr));
            assert_eq!(o.status.code(), Some(0), "{reader} on a cut at {cut}: {said}");
            assert!(
                said.contains("truncated"),
                "{reader} on a cut at {cut} does not say so: {said}"
            );
        }
    }
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let text_file = dir.join("notes.mcap");
    std::fs::write(&text_file, b"these are not the bytes of a recording").unwrap();
    for reader in READERS {
        let o = run_within(&[reader, empty.to_str().unwrap()], 20);
        refused(&o, "empty.mcap: is empty (0 bytes): not an MCAP recording");
        let o = run_within(&[reader, text_file.to_str().unwrap()], 20);
        refused(&o, "notes.mcap: is not an MCAP file");
    }
}

/// xorshift64*: a seeded stream of numbers for the fuzz tests.
struct Seeded(u64);

impl Seeded {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) % n as u64) as usize
    }
}

#[test]
fn seeded_truncations_and_byte_flips_never_panic_or_hang() {
    let dir = scratch("fuzz-recordings");
    let whole = recording_with_wheels(&dir);
    let mut rng = Seeded(0x5eed_2026_1215);
    for case in 0..12 {
        let mut bytes = whole.clone();
        if case % 2 == 0 {
            bytes.truncate(rng.below(bytes.len()));
        } else {
            for _ in 0..1 + rng.below(8) {
                let at = rng.below(bytes.len());
                bytes[at] ^= 1 << rng.below(8);
            }
        }
        let path = dir.join(format!("case-{case}.mcap"));
        std::fs::write(&path, &bytes).unwrap();
        for reader in READERS {
            let o = run_within(&[reader, path.to_str().unwrap()], 20);
            let e = text(&o.stderr);
            assert!(
                matches!(o.status.code(), Some(0 | 2)) && !e.contains("panicked"),
                "case {case} ({} bytes), {reader}: {:?} {e}",
                bytes.len(),
                o.status
            );
        }
    }
}

#[test]
fn toml_errors_name_the_right_line_and_the_dotted_key() {
    let dir = scratch("toml");
    let site = std::fs::read_to_string(format!("{MANIFEST}/sites/cp-mountain-sub.toml")).unwrap();
    let line = site.lines().position(|l| l.starts_with("tie_count = ")).unwrap() + 1;
    for (edit, message) in [
        ("tie_count = \"twenty-one\"", "invalid type"),
        ("tie_count = 21.5", "invalid type"),
        ("tie_cuont = 21", "unknown field `tie_cuont`"),
    ] {
        let key = edit.split(" =").next().unwrap();
        let path = dir.join("site.toml");
        let text: Vec<String> = site
            .lines()
            .map(|l| {
                if l.starts_with("tie_count = ") {
                    edit.to_string()
                } else {
                    l.to_string()
                }
            })
            .collect();
        std::fs::write(&path, text.join("\n")).unwrap();
        let o = run(&["calibrate", path.to_str().unwrap()]);
        refused(&o, message);
        refused(&o, &format!("(line {line}, key `track.{key}`)"));
    }
}

#[test]
fn inputs_out_of_reason_are_refused_by_estimate_before_allocating() {
    let dir = scratch("limits");
    let edited = |file: &str, from: &str, to: &str, name: &str| {
        let text = std::fs::read_to_string(format!("{MANIFEST}/{file}")).unwrap();
        assert!(text.contains(from), "{file}: {from}");
        let path = dir.join(name);
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        path
    };
    let site = edited(
        "sites/cp-mountain-sub.toml",
        "tie_count = 21",
        "tie_count = 1000000",
        "big-site.toml",
    );
    let o = run_within(&["calibrate", site.to_str().unwrap()], 5);
    refused(
        &o,
        "key `track.tie_count`: 1000000 ties, more than the limit of 20000",
    );
    let consist = edited(
        "consists/cp-test-car-loaded.toml",
        "[[car]]",
        "[[car]]\ncount = 1000000",
        "big-train.toml",
    );
    let o = run_within(
        &[
            "simulate",
            "--consist",
            consist.to_str().unwrap(),
            "--no-recording",
        ],
        5,
    );
    refused(
        &o,
        "1000000 makes the train 1000000 cars, more than the limit of 1000",
    );
    // a window past --max-dof: the estimate is the freedoms the window has
    let o = run_within(
        &[
            "simulate",
            "--no-recording",
            "--max-dof",
            "5000",
            "--duration-s",
            "0.001",
        ],
        10,
    );
    refused(&o, "the train's window of 51 ties needs about");
    refused(
        &o,
        "more than the limit of 5.00e3 (simulate --max-dof raises it on purpose)",
    );
    let estimate: f64 = text(&o.stderr)
        .split("needs about ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // the default job's window has 5185-5857 freedoms a rail
    assert!((5185.0..=5857.0).contains(&estimate), "{estimate}");
    // a sweep of a trillion runs is refused by counting, never by building
    let spec = |name: &str, grid: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!(
                "[sweep]\nname = \"big\"\n[base]\nsite = \"{MANIFEST}/sites/cp-mountain-sub.toml\"\n\
                 consist = \"{MANIFEST}/consists/cp-test-wheelset.toml\"\n{grid}"
            ),
        )
        .unwrap();
        path
    };
    let huge_range = spec(
        "range.toml",
        "[[grid]]\nname = \"v\"\nkey = \"speed_km_h\"\nrange = { from = 1.0, step = 1.0, count = 1000000000000 }\n",
    );
    let o = run_within(&["sweep", "plan", huge_range.to_str().unwrap()], 5);
    refused(
        &o,
        "key `range.count` = 1000000000000: more runs than the limit of 1000000",
    );
    let grids: String = ["a", "b", "c"]
        .iter()
        .map(|n| format!("[[grid]]\nname = \"{n}\"\nkey = \"speed_km_h\"\nrange = {{ from = 1.0, step = 1.0, count = 1000 }}\n"))
        .collect();
    let product = spec("product.toml", &grids);
    let o = run_within(&["sweep", "plan", product.to_str().unwrap()], 5);
    refused(
        &o,
        "expands to more than 1000000 runs, the limit (counted, not built)",
    );
}

#[test]
fn physical_inputs_out_of_their_plausible_range_are_refused_naming_file_and_key() {
    let dir = scratch("plausible");
    let site = std::fs::read_to_string(format!("{MANIFEST}/sites/cp-mountain-sub.toml")).unwrap();
    for (from, to, key) in [
        (
            "stiffness_n_per_m = 4.0e7",
            "stiffness_n_per_m = 1e-300",
            "ballast.stiffness_n_per_m",
        ),
        (
            "stiffness_n_per_m = 2.0e8",
            "stiffness_n_per_m = 1e300",
            "pad.stiffness_n_per_m",
        ),
        ("young_pa = 2.07e11", "young_pa = 1e300", "rail.young_pa"),
    ] {
        assert!(site.contains(from), "{from}");
        let path = dir.join("site.toml");
        std::fs::write(&path, site.replacen(from, to, 1)).unwrap();
        let o = run_within(&["calibrate", path.to_str().unwrap()], 5);
        refused(&o, &format!("site.toml: key `{key}`: "));
        refused(&o, "is out of the plausible range of");
    }
    for (flag, value, rule) in [
        ("--speed-km-h", "1e300", "must be > 0 and at most 2000"),
        ("--duration-s", "1e300", "must be > 0 and at most 3600 s"),
        ("--distance-m", "1e300", "must be > 0 and at most 100000 m"),
    ] {
        let o = run_within(&["simulate", flag, value, "--no-recording"], 5);
        refused(&o, &format!("{flag} {value}: {rule}"));
    }
}
