//! Hostile and unlucky use (issue 16): outputs that are not regular files,
//! paths that cannot be written, a stdout that fails, a killed run's
//! leftovers, a sweep stopped by a signal, and run records that lie about
//! themselves. Each test failed before its fix.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{spawn_wildtwin, text, wildtwin_in};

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
    spawn_wildtwin(&[
        "sweep",
        "run",
        "sweeps/flats-quick.toml",
        "--threads",
        "1",
        "--progress",
        "never",
        "--out",
        out.to_str().unwrap(),
    ])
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
    let mut child = spawn_wildtwin(args);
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
            "1500",
            "--duration-s",
            "0.001",
        ],
        10,
    );
    refused(&o, "the train's window of 51 ties needs about");
    refused(
        &o,
        "more than the limit of 1.50e3 (simulate --max-dof raises it on purpose)",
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
    // the default job's window has 1666-2338 freedoms a rail
    assert!((1666.0..=2338.0).contains(&estimate), "{estimate}");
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
        "key `grid[0].range.count` (dimension `v`): 1000000000000 is more runs than the limit of 1000000",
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
        ("--speed-km-h", "1e300", "must be from 1 to 2000"),
        ("--speed-km-h", "1e-300", "must be from 1 to 2000"),
        ("--dt-s", "1e-300", "must be from 1e-7 s to below 0.01 s"),
        ("--duration-s", "1e300", "must be > 0 and at most 3600 s"),
        ("--distance-m", "1e300", "must be > 0 and at most 100000 m"),
    ] {
        let o = run_within(&["simulate", flag, value, "--no-recording"], 5);
        refused(&o, &format!("{flag} {value}: {rule}"));
    }
}

/// One random edit of a TOML document: a `key = value` line dropped, its
/// value given another type, or set to an extreme number (issue 16's
/// list). The edited text and the line's key, for the message.
fn edit_toml(text: &str, rng: &mut Seeded) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    let settable: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].trim_start();
            // a key's line: not a comment, a table header, or a line of a
            // multi-line array of inline tables (`{ label = ... }`)
            !l.starts_with('#') && !l.starts_with('[') && !l.starts_with('{') && l.contains('=')
        })
        .collect();
    let at = settable[rng.below(settable.len())];
    let (key, value) = lines[at].split_once('=').unwrap();
    let value = value.trim();
    let new = match rng.below(9) {
        0 => None,
        1 if value.starts_with('"') => Some("1.5".to_string()),
        1 => Some("\"text\"".to_string()),
        n => Some(["0", "-1", "nan", "1e300", "1e-300", "-1e300", "1000000000"][n - 2].to_string()),
    };
    let line = match &new {
        Some(v) => format!("{key}= {v}"),
        None => String::new(),
    };
    let edited: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| if i == at { line.clone() } else { l.to_string() })
        .collect();
    let what = format!("`{}` = {}", key.trim(), new.as_deref().unwrap_or("(dropped)"));
    (edited.join("\n") + "\n", what)
}

/// One random edit of a wheel profile: a sample's angle or deviation set
/// to an extreme number or text, a sample dropped, or the diameter changed.
fn edit_profile(text: &str, rng: &mut Seeded) -> (String, String) {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let extreme = ["0", "-1", "nan", "1e300", "1e-300", "-500", "x"][rng.below(7)];
    let what = if rng.below(6) == 0 {
        let at = lines.iter().position(|l| l.starts_with("# diameter_m:")).unwrap();
        lines[at] = format!("# diameter_m: {extreme}");
        format!("diameter_m = {extreme}")
    } else {
        let first = lines.iter().position(|l| l.starts_with("angle_deg")).unwrap() + 1;
        let at = first + rng.below(lines.len() - first);
        let (angle, deviation) = lines[at].split_once(',').unwrap();
        let (angle, deviation) = (angle.to_string(), deviation.to_string());
        match rng.below(3) {
            0 => lines[at] = format!("{extreme},{deviation}"),
            1 => lines[at] = format!("{angle},{extreme}"),
            _ => lines[at].clear(),
        }
        format!("line {}: `{}`", at + 1, lines[at])
    };
    (lines.join("\n") + "\n", what)
}

/// `sweep plan` of a one-run sweep over these documents: every one read
/// and validated, nothing simulated.
fn plan_one_run(dir: &Path, site: &Path, consist: &Path, detector: Option<&Path>) -> Output {
    let detector = detector.map_or(String::new(), |d| format!("detector = {:?}\n", d));
    let sweep =
        format!("[sweep]\nname = \"fuzz\"\n[base]\nsite = {site:?}\nconsist = {consist:?}\n{detector}");
    let path = dir.join("one-run.toml");
    std::fs::write(&path, sweep).unwrap();
    run_within(&["sweep", "plan", path.to_str().unwrap()], 10)
}

/// The rule of the input fuzz: exit 0 or 2, never a panic, and an exit-2
/// message naming the edited file and a key (a profile: its line).
fn holds(o: &Output, file: &str, key_word: &str, case: &str) {
    let e = text(&o.stderr);
    let said = format!("{case}: {:?}\n{e}", o.status);
    assert!(matches!(o.status.code(), Some(0 | 2)), "{said}");
    assert!(!e.contains("panicked"), "{said}");
    if o.status.code() == Some(2) {
        assert!(
            e.contains(file) && e.contains(key_word),
            "does not name {file} and a {key_word}: {said}"
        );
    }
}

fn shipped(folder: &str, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(Path::new(MANIFEST).join(folder))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext) && !p.ends_with("car-types.toml"))
        .collect();
    files.sort();
    files
}

/// How one kind of input file is fuzzed: the files, the edit, the name
/// the edited copy is written under, how it is read and validated, and
/// what its messages name besides the file (a key, or a profile's line).
struct Fuzzed<'a> {
    files: Vec<PathBuf>,
    edits: usize,
    edit: fn(&str, &mut Seeded) -> (String, String),
    written_as: &'a str,
    plan: &'a dyn Fn(&Path) -> Output,
    names: &'a str,
}

/// `fuzzed.edits` seeded edits of each of its files through its plan,
/// each held to [`holds`]: (cases, exit-2 refusals).
fn fuzz(dir: &Path, fuzzed: &Fuzzed, rng: &mut Seeded) -> (usize, usize) {
    let (mut cases, mut refused) = (0, 0);
    for original in &fuzzed.files {
        let text = std::fs::read_to_string(original)
            .unwrap()
            .replace("\"../", &format!("\"{MANIFEST}/"));
        for i in 0..fuzzed.edits {
            let (edited, what) = (fuzzed.edit)(&text, rng);
            let path = dir.join(fuzzed.written_as);
            std::fs::write(&path, edited).unwrap();
            let o = (fuzzed.plan)(&path);
            let case = format!("{} edit {i}, {what}", original.display());
            holds(&o, fuzzed.written_as, fuzzed.names, &case);
            cases += 1;
            refused += usize::from(o.status.code() == Some(2));
        }
    }
    (cases, refused)
}

#[test]
fn seeded_edits_of_every_shipped_input_file_exit_0_or_2_naming_file_and_key() {
    let dir = scratch("fuzz-inputs");
    std::os::unix::fs::symlink(Path::new(MANIFEST).join("consists/wheels"), dir.join("wheels")).unwrap();
    let site = Path::new(MANIFEST).join("sites/cp-mountain-sub.toml");
    let consist = Path::new(MANIFEST).join("consists/cp-test-wheelset.toml");
    let uses_profile = std::fs::read_to_string(&consist)
        .unwrap()
        .replace(
            "tread = \"haversine-flat\"",
            "tread = \"profile\"\nfile = \"profile-edited.csv\"",
        )
        .replace("length_mm = 50.0\n", "");
    let profile_consist = dir.join("profile-consist.toml");
    std::fs::write(&profile_consist, uses_profile).unwrap();
    let detector = vec![Path::new(MANIFEST).join("detector/config/default.toml")];
    let (on_site, with_consist, with_profile, with_detector, sweep) = (
        |path: &Path| plan_one_run(&dir, path, &consist, None),
        |path: &Path| plan_one_run(&dir, &site, path, None),
        |_: &Path| plan_one_run(&dir, &site, &profile_consist, None),
        |path: &Path| plan_one_run(&dir, &site, &consist, Some(path)),
        |path: &Path| run_within(&["sweep", "plan", path.to_str().unwrap()], 10),
    );
    let kinds = [
        Fuzzed {
            files: shipped("sites", "toml"),
            edits: 12,
            edit: edit_toml,
            written_as: "site-edited.toml",
            plan: &on_site,
            names: "key `",
        },
        Fuzzed {
            files: shipped("consists", "toml"),
            edits: 12,
            edit: edit_toml,
            written_as: "consist-edited.toml",
            plan: &with_consist,
            names: "key `",
        },
        Fuzzed {
            files: shipped("consists/wheels", "csv"),
            edits: 4,
            edit: edit_profile,
            written_as: "profile-edited.csv",
            plan: &with_profile,
            names: "line ",
        },
        Fuzzed {
            files: detector,
            edits: 24,
            edit: edit_toml,
            written_as: "detector-edited.toml",
            plan: &with_detector,
            names: "key `",
        },
        Fuzzed {
            files: shipped("sweeps", "toml"),
            edits: 8,
            edit: edit_toml,
            written_as: "sweep-edited.toml",
            plan: &sweep,
            names: "key `",
        },
    ];
    let mut rng = Seeded(0x5eed_2026_1217);
    let (cases, refused) = kinds
        .iter()
        .map(|kind| fuzz(&dir, kind, &mut rng))
        .fold((0, 0), |(a, b), (c, d)| (a + c, b + d));
    eprintln!("{refused} of {cases} edits refused, the rest accepted");
    assert!(
        refused * 3 > cases,
        "most edits break a rule: {refused} of {cases} refused"
    );
}

#[test]
fn extreme_values_of_vehicles_profiles_detector_and_modes_are_refused_by_key() {
    let dir = scratch("extremes");
    let site = format!("{MANIFEST}/sites/cp-mountain-sub.toml");
    let wheelset = std::fs::read_to_string(format!("{MANIFEST}/consists/cp-test-wheelset.toml")).unwrap();
    let profile =
        std::fs::read_to_string(format!("{MANIFEST}/consists/wheels/haversine-flat-50mm.csv")).unwrap();
    for (deviation, got) in [("-500", "-5e2"), ("1e300", "1e300")] {
        let bad = profile.replacen("10.0000,0.000000", &format!("10.0000,{deviation}"), 1);
        std::fs::write(dir.join("deep.csv"), bad).unwrap();
        let consist = dir.join("deep.toml");
        let uses = wheelset
            .replace(
                "tread = \"haversine-flat\"",
                "tread = \"profile\"\nfile = \"deep.csv\"",
            )
            .replace("length_mm = 50.0\n", "");
        std::fs::write(&consist, uses).unwrap();
        let o = run_within(
            &[
                "simulate",
                "--consist",
                consist.to_str().unwrap(),
                "--no-recording",
            ],
            5,
        );
        refused(&o, "deep.toml: key `wheel[0].file`: profile \"deep.csv\": ");
        refused(
            &o,
            &format!(
                "deep.csv: line 105: radius_deviation_mm must be within +-25 mm, about a worn wheel's rim (got {got})"
            ),
        );
    }
    let config = dir.join("detector.toml");
    std::fs::write(&config, "[detector]\nmin_passage_ms = 1e300\n").unwrap();
    let o = run_within(
        &[
            "simulate",
            "--detect",
            "--detector-config",
            config.to_str().unwrap(),
            "--no-recording",
        ],
        5,
    );
    refused(
        &o,
        "detector.toml: key `detector.min_passage_ms`: 1e300 is out of the plausible range",
    );
    for (args, message) in [
        (
            &["simulate", "--preset", "br-haversine", "--window-ties", "1000000"][..],
            "the track of 1000000 ties needs about 1.70e7 freedoms, more than the limit of 2.00e6",
        ),
        (
            &["simulate", "--preset", "br-haversine", "--dt-s", "1e-300"],
            "--dt-s 1e-300: must be from 1e-7 s to below 0.01 s",
        ),
        (
            &["modes", "--site", &site, "--wheel", "3:1e300"],
            "--wheel 3:1e300: MASS_KG: 1e300 is out of the plausible range of a mass",
        ),
        (
            &["modes", "--site", &site, "--elements-per-span", "1000000"],
            "--elements-per-span must be from 1 to 1000",
        ),
    ] {
        refused(&run_within(args, 5), message);
    }
}

#[test]
fn a_run_that_diverges_names_the_inputs_most_likely_at_fault() {
    let dir = scratch("diverges");
    let site = std::fs::read_to_string(format!("{MANIFEST}/sites/cp-mountain-sub.toml")).unwrap();
    let stiff = dir.join("stiff-pads.toml");
    std::fs::write(
        &stiff,
        site.replacen("stiffness_n_per_m = 2.0e8", "stiffness_n_per_m = 1e12", 1),
    )
    .unwrap();
    let args = [
        "simulate",
        "--site",
        stiff.to_str().unwrap(),
        "--consist",
        "consists/cp-test-wheelset.toml",
        "--duration-s",
        "0.02",
        "--no-recording",
    ];
    let o = run_within(&args, 20);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("the solution diverged"), "{e}");
    assert!(e.contains("; the inputs most likely at fault: "), "{e}");
    assert!(
        e.contains(
            "stiff-pads.toml: `pad.stiffness_n_per_m` = 1e12, beyond railway practice; \
             the time step --dt-s 2e-5 s"
        ),
        "{e}"
    );
}
