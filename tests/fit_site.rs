//! Fitting a site to a hammer test ([`wildtwin::run::fit`]): a receptance
//! computed from the CP site, with 5% seeded noise on its magnitude, fitted
//! from a site file 2x off in each of the five default parameters.

use std::time::Instant;
use wildtwin::run::fit::{self, FitSettings, Measured, Parameter, Sample};
use wildtwin::run::receptance::{self, Point};
use wildtwin::scenario::presets;
use wildtwin::scenario::site::Site;

/// Ties laid beyond each end, as the fit's and the truth's alike.
const EXTRA_TIES: usize = 20;

/// A standard normal deviate stream (xorshift64* and Box-Muller), seeded.
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The CP site's point receptance over tie 10 and at the midspan after it,
/// 30 frequencies each from 30 Hz to 3 kHz, its magnitude times
/// `1 + 0.05 n` with `n` standard normal.
fn measured(text: &str) -> Measured {
    let site = Site::parse(text, "cp-mountain-sub.toml").unwrap();
    let track = receptance::hammer_track(&site, EXTRA_TIES);
    let frequencies = receptance::log_spaced(30.0, 3000.0, 30);
    let mut noise = Normal(0x5eed_1994);
    let mut samples = Vec::new();
    for x in [6.096, 6.4008] {
        let point = Point::Rail { rail: 0, x };
        let h = receptance::receptance(&track, &point, &point, &frequencies).unwrap();
        for (&f, v) in frequencies.iter().zip(h) {
            samples.push(Sample {
                line: 0,
                x_m: x,
                frequency_hz: f,
                magnitude: v.norm() * (1.0 + 0.05 * noise.next()),
                phase_deg: Some(v.arg().to_degrees()),
            });
        }
    }
    Measured {
        file: "measured.csv".into(),
        samples,
    }
}

/// Each parameter is recovered within 5% of the truth, and the truth lies
/// within the fit's stated 95% interval (1.96 sigma) of each.
#[test]
fn a_noisy_receptance_is_fitted_back_to_its_site_from_a_start_2x_off() {
    let truth = presets::builtin_site_text("cp-mountain-sub.toml").unwrap();
    let data = measured(truth);
    let off: Vec<(Parameter, f64)> = Parameter::ALL
        .iter()
        .enumerate()
        .map(|(k, &p)| (p, if k % 2 == 0 { 2.0 } else { 0.5 }))
        .collect();
    let start = fit::scaled_site(truth, "start.toml", &off).unwrap();
    let settings = FitSettings {
        parameters: Parameter::ALL.to_vec(),
        bound_factor: fit::DEFAULT_BOUND_FACTOR,
        extra_ties: EXTRA_TIES,
    };
    let clock = Instant::now();
    let result = fit::fit(&start, "start.toml", &data, &settings).unwrap();
    eprintln!(
        "{} iterations in {:.1} s, rms ln|H| {:.4} -> {:.4}",
        result.iterations,
        clock.elapsed().as_secs_f64(),
        result.start_rms,
        result.rms
    );
    for (f, &(_, factor)) in result.fitted.iter().zip(&off) {
        let true_value = f.start / factor;
        let error = f.value / true_value - 1.0;
        let sigmas = (f.value / true_value).ln().abs() / f.sigma;
        eprintln!(
            "{}: {:e} -> {:e} (truth {:e}): {:+.2}%, {:.2} sigma (sigma {:.2}%)",
            f.parameter.name(),
            f.start,
            f.value,
            true_value,
            error * 100.0,
            sigmas,
            f.sigma * 100.0
        );
        assert!(error.abs() < 0.05, "{}: {error}", f.parameter.name());
        assert!(sigmas < 1.96, "{}: {sigmas} sigma", f.parameter.name());
    }
    assert!(
        result.rms < 0.06 && result.rms < result.start_rms / 5.0,
        "{}",
        result.rms
    );
    let written = result.fitted_text(&data).unwrap();
    let reread = Site::parse(&written, "fitted.toml").unwrap();
    assert_eq!(
        reread.track.support.ties().len(),
        21,
        "the fitted file is a whole site"
    );
    assert!(
        written.starts_with("# Fitted by wildtwin fit-site"),
        "{}",
        &written[..200]
    );
}

/// Bad input to `fit-site` exits 2 with an error that names the file, the
/// line and the rule, and writes no site file.
#[test]
fn bad_measurements_are_refused_with_their_line() {
    let dir = std::env::temp_dir().join(format!("wildtwin-fit-site-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let site = concat!(env!("CARGO_MANIFEST_DIR"), "/sites/cp-mountain-sub.toml");
    let head = "x_m,frequency_hz,magnitude_m_per_n\n";
    for (name, body, says) in [
        (
            "gap.csv",
            "6.096,100,2e-9\n6.096,,3e-9\n",
            "gap.csv line 3: `frequency_hz` is empty (a gap)",
        ),
        (
            "negative.csv",
            "6.096,-50,2e-9\n",
            "negative.csv line 2: `frequency_hz` = -50: must be > 0",
        ),
        (
            "off.csv",
            "6.096,100,2e-9\n6.096,200,2e-9\n6.096,300,2e-9\n6.096,400,2e-9\n6.096,500,2e-9\n30.0,100,2e-9\n",
            "off.csv line 7: `x_m` = 30 m is off the site, whose ties run from 0 m to 12.192 m",
        ),
    ] {
        let csv = dir.join(name);
        std::fs::write(&csv, format!("{head}{body}")).unwrap();
        let out = dir.join(format!("{name}.toml"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_wildtwin"))
            .args([
                "fit-site",
                site,
                csv.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(says), "{name}: {stderr}");
        assert!(!out.exists(), "{name}: no fitted site is written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
