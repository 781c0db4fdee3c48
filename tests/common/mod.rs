//! Helpers shared by the tests that run the readers of our recordings.

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

/// Bytes of a child's output as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Where the reference readers come from, for the messages of a test that
/// cannot start one.
#[allow(dead_code)] // not every test crate runs a reader
pub const READERS: &str =
    "scripts/test installs the readers (tests/python/requirements.txt) and puts them on PATH";

/// The Python reader's JSON summary of a recording
/// (`tests/python/check_recording.py`: every CRC, every message decoded
/// with its protobuf schema).
#[allow(dead_code)] // not every test crate reads with Python
pub fn python_check(path: &Path) -> serde_json::Value {
    let o = Command::new("python3")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/check_recording.py"
        ))
        .arg(path)
        .output()
        .unwrap_or_else(|e| panic!("python3 runs: {e}; {READERS}"));
    assert!(
        o.status.success(),
        "the Python mcap reader refused {}: {}\n({READERS})",
        path.display(),
        text(&o.stderr)
    );
    serde_json::from_str(&text(&o.stdout)).expect("the checker prints JSON")
}

/// Run the `wildtwin` binary in `dir`.
#[allow(dead_code)] // not every test crate runs it elsewhere than the manifest folder
pub fn wildtwin_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Run the `wildtwin` binary in the package's folder.
#[allow(dead_code)] // not every test crate runs it there
pub fn wildtwin(args: &[&str]) -> Output {
    wildtwin_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// Start the `wildtwin` binary in the package's folder, its output piped,
/// for a test that signals or times it.
#[allow(dead_code)] // not every test crate starts one it does not wait for
pub fn spawn_wildtwin(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}
