//! The Rerun export (cargo feature `rerun`): `export-rrd` writes an .rrd
//! that Rerun's own verifier (`rerun rrd verify`, pip package rerun-sdk)
//! accepts, and `simulate --rerun` writes one beside the recording.
#![cfg(feature = "rerun")]

use std::path::Path;
use std::process::Command;

mod common;
use common::{READERS, text, wildtwin};

fn verify(rrd: &Path) {
    let o = Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(rrd)
        .output()
        .unwrap_or_else(|e| panic!("`rerun` runs: {e}; {READERS}"));
    assert!(
        o.status.success(),
        "rerun rrd verify {}: {}{}",
        rrd.display(),
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// Export `mcap` to `rrd` through the library, sending the scalar series
/// whenever `flush_values` values are held.
fn export_flushing(mcap: &Path, rrd: &Path, flush_values: usize) -> wildtwin::record::rrd::Exported {
    let source = std::io::BufReader::new(std::fs::File::open(mcap).unwrap());
    wildtwin::record::rrd::export_flushing(source, "pass.mcap", rrd, flush_values).unwrap()
}

#[test]
fn exported_rrd_files_pass_rerun_verify() {
    let dir = std::env::temp_dir().join(format!("wildtwin-rrd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("pass.mcap");
    let rrd = dir.join("pass.rrd");
    let o = wildtwin(&[
        "simulate",
        "--distance-m",
        "1.0",
        "--progress",
        "never",
        "--out",
        mcap.to_str().unwrap(),
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    verify(&rrd);
    let again = dir.join("again.rrd");
    let o = wildtwin(&[
        "export-rrd",
        mcap.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    verify(&again);
    assert!(std::fs::metadata(&again).unwrap().len() > 100_000);
    // the series sent in columns of about a hundred values each are the same series
    let whole = export_flushing(&mcap, &dir.join("whole.rrd"), usize::MAX);
    let columns = export_flushing(&mcap, &dir.join("columns.rrd"), 100);
    assert!(whole.scalars > 20 * 100, "{whole:?}");
    assert_eq!(columns, whole);
    verify(&dir.join("columns.rrd"));
    let o = wildtwin(&[
        "export-rrd",
        "Cargo.toml",
        "--out",
        dir.join("x.rrd").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(!dir.join("x.rrd").exists() && !dir.join("x.rrd.partial").exists());
}
