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
    let o = wildtwin(&[
        "export-rrd",
        "Cargo.toml",
        "--out",
        dir.join("x.rrd").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(!dir.join("x.rrd").exists() && !dir.join("x.rrd.partial").exists());
}
