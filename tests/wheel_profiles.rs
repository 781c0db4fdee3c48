//! The wheel-profile library (consists/wheels/) and its generator.

use std::path::Path;
use std::process::Command;

const LIBRARY: [(&str, &[&str]); 10] = [
    (
        "haversine-flat-25mm.csv",
        &["haversine-flat", "--length-mm", "25"],
    ),
    (
        "haversine-flat-50mm.csv",
        &["haversine-flat", "--length-mm", "50"],
    ),
    (
        "haversine-flat-75mm.csv",
        &["haversine-flat", "--length-mm", "75"],
    ),
    (
        "haversine-flat-100mm.csv",
        &["haversine-flat", "--length-mm", "100"],
    ),
    ("fresh-flat-50mm.csv", &["fresh-flat", "--length-mm", "50"]),
    (
        "shelled-4-pits.csv",
        &[
            "shelled",
            "--pits",
            "4",
            "--length-mm",
            "30",
            "--depth-mm",
            "0.5",
            "--seed",
            "7",
        ],
    ),
    (
        "spalled-60mm.csv",
        &[
            "spalled",
            "--length-mm",
            "60",
            "--depth-mm",
            "1.0",
            "--seed",
            "11",
        ],
    ),
    (
        "out-of-round-3rd-order.csv",
        &["out-of-round", "--orders", "3", "--amplitudes-mm", "0.15"],
    ),
    (
        "out-of-round-polygonal.csv",
        &[
            "out-of-round",
            "--orders",
            "1,2,3,4,5,6",
            "--amplitudes-mm",
            "0.05,0.03,0.08,0.02,0.02,0.04",
            "--seed",
            "5",
        ],
    ),
    (
        "built-up-40mm.csv",
        &["built-up", "--length-mm", "40", "--depth-mm", "0.3"],
    ),
];

fn library(file: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("consists/wheels")
        .join(file)
}

#[test]
fn every_library_profile_loads_and_says_it_is_synthetic() {
    let csvs = std::fs::read_dir(library(""))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "csv"));
    assert_eq!(csvs.count(), LIBRARY.len(), "every file is in the table");
    for (file, _) in LIBRARY {
        let p = wildtwin::scenario::profile::load(&library(file)).unwrap();
        assert_eq!(p.diameter, 0.9144, "{file}");
        assert!(p.source.starts_with("synthetic"), "{file}: {}", p.source);
    }
    // the flats are as deep as eq 4.4 says
    let flat = wildtwin::scenario::profile::load(&library("haversine-flat-100mm.csv")).unwrap();
    let deepest = flat.profile.depths.iter().cloned().fold(0.0, f64::max);
    let expected = 0.1f64.powi(2) / (16.0 * 0.4572);
    assert!(
        (deepest - expected).abs() < 1e-3 * expected,
        "{deepest} vs {expected}"
    );
}

#[test]
fn the_generator_writes_the_library_byte_for_byte() {
    for (file, args) in LIBRARY {
        let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
            .arg("wheel-profile")
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let committed = std::fs::read(library(file)).unwrap();
        assert!(
            o.stdout == committed,
            "{file} differs from `wildtwin wheel-profile {}`",
            args.join(" ")
        );
    }
    let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
        .args(["wheel-profile", "haversine-flat", "--length-mm", "600"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shorter than the wheel radius"));
}

#[test]
fn a_longer_flat_from_the_library_strikes_harder() {
    let peak = |file: &str| {
        let tread = format!("0:{}:1.0", library(file).display());
        let o = Command::new(env!("CARGO_BIN_EXE_wildtwin"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args([
                "simulate",
                "--site",
                "sites/table-6-1-steady-state.toml",
                "--vehicle",
                "br-wheel",
            ])
            .args([
                "--tread",
                &tread,
                "--speed-km-h",
                "60",
                "--distance-m",
                "4",
                "--json",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["wheels"][0]["peak_contact_n"].as_f64().unwrap()
    };
    let (short, long) = (peak("haversine-flat-25mm.csv"), peak("haversine-flat-75mm.csv"));
    assert!(long > short && short > 82e3, "25 mm: {short} N, 75 mm: {long} N");
}
