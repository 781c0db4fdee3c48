//! Fitting a site to a hammer test: the named site parameters that make
//! the model's point receptance ([`crate::run::receptance`]) match a
//! measured one, by least squares on the log magnitude,
//!
//! ```text
//! min_p  sum_i (ln|H(f_i, x_i; p)| - ln|H_measured,i|)^2,   p_k = ln(value_k / value_k,site),  |p_k| <= ln B
//! ```
//!
//! each parameter scaled as one factor wherever the site file names it (its
//! section and every `[[tie_override]]`), searched in the log of that
//! factor (a stiffness and a damping differ by orders of magnitude; a
//! factor is positive) within a bound factor `B` of the site's value.
//! Levenberg-Marquardt (Marquardt 1963) with the Jacobian by forward
//! differences; the uncertainty of each parameter from the covariance at
//! the minimum, `s^2 (J^T J)^-1` with `s^2 = RSS / (m - n)` (the residuals
//! taken as independent with one variance: a 1-sigma relative uncertainty
//! of the value is `sigma(p_k)`).
//!
//! The model is the site file itself with the scaled values written into
//! it and read again, so the file [`Fit::fitted_text`] writes is the model
//! that was fitted, comments and all.

use crate::model::track::TieBody;
use crate::run::receptance::{self, Point, ReceptanceError};
use crate::scenario::site::{Site, SiteError};
use rayon::prelude::*;
use std::fmt::Write as _;

/// A site parameter a fit may adjust.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parameter {
    PadStiffness,
    PadDamping,
    BallastStiffness,
    BallastDamping,
    /// The tie's mass: a rigid tie's `mass_kg` (and its pitch inertia with
    /// it), a beam tie's density.
    TieMass,
}

impl Parameter {
    pub const ALL: [Parameter; 5] = [
        Parameter::PadStiffness,
        Parameter::PadDamping,
        Parameter::BallastStiffness,
        Parameter::BallastDamping,
        Parameter::TieMass,
    ];
    pub const NAMES: [&'static str; 5] = [
        "pad_stiffness",
        "pad_damping",
        "ballast_stiffness",
        "ballast_damping",
        "tie_mass",
    ];

    pub fn name(self) -> &'static str {
        Self::NAMES[Self::ALL.iter().position(|&p| p == self).expect("listed")]
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES.iter().position(|&n| n == name).map(|i| Self::ALL[i])
    }

    /// The `(table, key)` pairs of the site file it scales: the first must
    /// be in the file, the others are scaled where they are.
    fn keys(self, beam_tie: bool) -> &'static [(&'static str, &'static str)] {
        match self {
            Parameter::PadStiffness => &[
                ("pad", "stiffness_n_per_m"),
                ("tie_override", "pad_stiffness_n_per_m"),
            ],
            Parameter::PadDamping => &[
                ("pad", "damping_n_s_per_m"),
                ("tie_override", "pad_damping_n_s_per_m"),
            ],
            Parameter::BallastStiffness => &[
                ("ballast", "stiffness_n_per_m"),
                ("tie_override", "ballast_stiffness_n_per_m"),
            ],
            Parameter::BallastDamping => &[
                ("ballast", "damping_n_s_per_m"),
                ("tie_override", "ballast_damping_n_s_per_m"),
            ],
            Parameter::TieMass if beam_tie => &[("tie", "density_kg_per_m3")],
            Parameter::TieMass => &[("tie", "mass_kg"), ("tie", "pitch_inertia_kg_m2")],
        }
    }
}

/// What keeps a fit from starting or finishing.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Site(#[from] SiteError),
    #[error("{file}: key `{key}`: {rule}")]
    Key { file: String, key: String, rule: String },
    #[error("{file} line {line}: {rule}")]
    Measured { file: String, line: usize, rule: String },
    #[error("{file}: {source}")]
    Receptance { file: String, source: ReceptanceError },
    #[error("{0}")]
    Setting(String),
}

/// One measured value: the point receptance's magnitude (m/N), and its
/// phase (deg) if measured, at `frequency_hz` on the rail at `x_m`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Its line in the file (1-based; 0 for a sample made in memory).
    pub line: usize,
    pub x_m: f64,
    pub frequency_hz: f64,
    pub magnitude: f64,
    pub phase_deg: Option<f64>,
}

/// A measured receptance: the CSV `x_m,frequency_hz,magnitude_m_per_n`
/// with an optional `phase_deg` column, a row a frequency, the positions in
/// any order (the rail over a tie and at midspan, say); lines starting
/// with `#` are comments.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub file: String,
    pub samples: Vec<Sample>,
}

/// The columns of a measured receptance, in order.
pub const MEASURED_COLUMNS: [&str; 4] = ["x_m", "frequency_hz", "magnitude_m_per_n", "phase_deg"];

impl Measured {
    /// Read the CSV `text` of `file`; every row whole, every number finite,
    /// every frequency and magnitude above zero.
    pub fn parse(text: &str, file: &str) -> Result<Self, FitError> {
        let error = |line: usize, rule: String| FitError::Measured {
            file: file.to_string(),
            line,
            rule,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((_, header)) = lines.next() else {
            return Err(error(
                1,
                format!("empty: the header `{}` is needed", MEASURED_COLUMNS.join(",")),
            ));
        };
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        let with_phase = columns == MEASURED_COLUMNS;
        if !with_phase && columns != MEASURED_COLUMNS[..3] {
            return Err(error(
                1,
                format!(
                    "the header must be `{}` with an optional `,phase_deg` (got `{header}`)",
                    MEASURED_COLUMNS[..3].join(",")
                ),
            ));
        }
        let mut samples = Vec::new();
        for (i, row) in lines {
            let line = i + 1;
            let fields: Vec<&str> = row.split(',').map(str::trim).collect();
            if fields.len() != columns.len() {
                return Err(error(
                    line,
                    format!(
                        "{} values where the header has {} columns",
                        fields.len(),
                        columns.len()
                    ),
                ));
            }
            let value = |k: usize| -> Result<f64, FitError> {
                match fields[k] {
                    "" => Err(error(
                        line,
                        format!("`{}` is empty (a gap): every row needs every value", columns[k]),
                    )),
                    v => v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        error(line, format!("`{}` = `{v}` is not a finite number", columns[k]))
                    }),
                }
            };
            let (x_m, frequency_hz, magnitude) = (value(0)?, value(1)?, value(2)?);
            let phase_deg = if with_phase { Some(value(3)?) } else { None };
            if frequency_hz <= 0.0 {
                return Err(error(
                    line,
                    format!("`frequency_hz` = {frequency_hz}: must be > 0"),
                ));
            }
            if magnitude <= 0.0 {
                return Err(error(
                    line,
                    format!("`magnitude_m_per_n` = {magnitude}: must be > 0"),
                ));
            }
            samples.push(Sample {
                line,
                x_m,
                frequency_hz,
                magnitude,
                phase_deg,
            });
        }
        Ok(Self {
            file: file.to_string(),
            samples,
        })
    }

    /// The positions measured, in the order they first appear.
    pub fn positions(&self) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::new();
        for s in &self.samples {
            if !out.contains(&s.x_m) {
                out.push(s.x_m);
            }
        }
        out
    }

    /// The positions measured as `x1, x2, ...` (m).
    pub fn listed_positions(&self) -> String {
        let listed: Vec<String> = self.positions().iter().map(|x| format!("{x}")).collect();
        listed.join(", ")
    }

    /// Refuse a position off the site's ties (a hammer test is on the
    /// site), naming its first row.
    fn check_on(&self, site: &Site) -> Result<(), FitError> {
        let ties = site.track.support.ties();
        let (from, to) = match (ties.first(), ties.last()) {
            (Some(a), Some(b)) => (a.x, b.x),
            _ => {
                return Err(FitError::Setting(format!(
                    "{}: a fit needs a site of discrete ties",
                    site.name
                )));
            }
        };
        for s in &self.samples {
            if !(from - 1e-9..=to + 1e-9).contains(&s.x_m) {
                return Err(FitError::Measured {
                    file: self.file.clone(),
                    line: s.line,
                    rule: format!(
                        "`x_m` = {} m is off the site, whose ties run from {from} m to {to} m",
                        s.x_m
                    ),
                });
            }
        }
        Ok(())
    }
}

/// How a fit is run.
#[derive(Clone, Debug)]
pub struct FitSettings {
    pub parameters: Vec<Parameter>,
    /// Each parameter stays within this factor of the site's value.
    pub bound_factor: f64,
    /// Ties laid beyond each end of the site ([`receptance::hammer_track`]).
    pub extra_ties: usize,
}

/// The parameters a fit adjusts by default.
pub const DEFAULT_PARAMETERS: [Parameter; 5] = Parameter::ALL;
/// The default bound factor: a decade either way of the site's values.
pub const DEFAULT_BOUND_FACTOR: f64 = 10.0;
/// The most Levenberg-Marquardt iterations.
const MAX_ITERATIONS: usize = 60;
/// The forward-difference step in the log of a factor.
const DIFFERENCE_STEP: f64 = 1e-4;

/// One fitted parameter: its site value, fitted value and 1-sigma
/// relative uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    pub parameter: Parameter,
    /// The key it was read from (the first of [`Parameter::keys`]).
    pub key: String,
    pub start: f64,
    pub value: f64,
    /// 1-sigma uncertainty of `ln(value)`: about the relative uncertainty.
    pub sigma: f64,
    /// Whether it ended on its bound.
    pub at_bound: bool,
}

/// A finished fit.
#[derive(Clone, Debug)]
pub struct Fit {
    pub fitted: Vec<Fitted>,
    /// Root mean square of the residuals of `ln|H|`, at the start and at
    /// the end.
    pub start_rms: f64,
    pub rms: f64,
    pub iterations: usize,
    /// The model's magnitude (m/N) and phase (deg) at each sample, at the
    /// start and at the end.
    pub start_model: Vec<(f64, f64)>,
    pub model: Vec<(f64, f64)>,
    /// Correlation of the fitted parameters' logs, row by row.
    pub correlation: Vec<Vec<f64>>,
    site_text: String,
    site_file: String,
    /// Whether the site's ties are beams ([`Parameter::keys`]).
    beam_ties: bool,
}

/// Fit `settings.parameters` of the site `text` (of `file`) to `measured`.
pub fn fit(text: &str, file: &str, measured: &Measured, settings: &FitSettings) -> Result<Fit, FitError> {
    let site = Site::parse(text, file)?;
    measured.check_on(&site)?;
    let n = settings.parameters.len();
    if n == 0 {
        return Err(FitError::Setting("no parameter to fit".into()));
    }
    if measured.samples.len() <= n {
        return Err(FitError::Setting(format!(
            "{}: {} samples cannot fit {n} parameters (more samples than parameters are needed)",
            measured.file,
            measured.samples.len()
        )));
    }
    if !(settings.bound_factor.is_finite() && settings.bound_factor > 1.0) {
        return Err(FitError::Setting(format!(
            "the bound factor {} must be a finite number > 1",
            settings.bound_factor
        )));
    }
    let beam = beam_ties(&site);
    let starts = settings
        .parameters
        .iter()
        .map(|&p| base_value(text, file, p, beam))
        .collect::<Result<Vec<_>, _>>()?;
    let model = Model {
        text,
        file,
        measured,
        parameters: &settings.parameters,
        beam,
        extra_ties: settings.extra_ties,
    };
    let bound = settings.bound_factor.ln();
    let mut p = vec![0.0; n];
    let start_model = model.receptance(&p)?;
    let mut end_model = start_model.clone();
    let mut r = model.residuals(&start_model);
    let start_rms = rms(&r);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut jacobian = model.jacobian(&p, &r)?;
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let (jtj, jtr) = normal_equations(&jacobian, &r, n);
        let cost = sum_of_squares(&r);
        let mut improved = false;
        for _ in 0..12 {
            let mut damped = jtj.clone();
            for k in 0..n {
                damped[k * n + k] += lambda * jtj[k * n + k].max(1e-12);
            }
            let step = solve_symmetric(&damped, &jtr.iter().map(|g| -g).collect::<Vec<_>>(), n);
            let trial: Vec<f64> = p
                .iter()
                .zip(&step)
                .map(|(a, d)| (a + d).clamp(-bound, bound))
                .collect();
            let trial_model = model.receptance(&trial)?;
            let trial_r = model.residuals(&trial_model);
            if sum_of_squares(&trial_r) < cost {
                let moved = trial
                    .iter()
                    .zip(&p)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let relative = (cost - sum_of_squares(&trial_r)) / cost.max(f64::MIN_POSITIVE);
                p = trial;
                r = trial_r;
                end_model = trial_model;
                lambda = (lambda / 3.0).max(1e-9);
                improved = moved > 1e-6 && relative > 1e-7;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
        jacobian = model.jacobian(&p, &r)?;
    }
    let (jtj, _) = normal_equations(&jacobian, &r, n);
    let m = r.len();
    let variance = sum_of_squares(&r) / (m - n) as f64;
    let covariance = invert_symmetric(&jtj, n);
    let sigma: Vec<f64> = (0..n)
        .map(|k| (variance * covariance[k * n + k]).max(0.0).sqrt())
        .collect();
    let correlation = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| covariance[i * n + j] / (covariance[i * n + i] * covariance[j * n + j]).sqrt())
                .collect()
        })
        .collect();
    let fitted = settings
        .parameters
        .iter()
        .zip(&starts)
        .zip(p.iter().zip(&sigma))
        .map(|((&parameter, &start), (&pk, &s))| Fitted {
            parameter,
            key: key_name(parameter.keys(beam)[0]),
            start,
            value: start * pk.exp(),
            sigma: s,
            at_bound: pk.abs() >= bound - 1e-9,
        })
        .collect();
    Ok(Fit {
        fitted,
        start_rms,
        rms: rms(&r),
        iterations,
        start_model,
        model: end_model,
        correlation,
        site_text: text.to_string(),
        site_file: file.to_string(),
        beam_ties: beam,
    })
}

impl Fit {
    /// The site file with the fitted values, each with a comment giving its
    /// former value and uncertainty, under a header on the fit.
    pub fn fitted_text(&self, measured: &Measured) -> Result<String, FitError> {
        let edits: Vec<Edit> = self
            .fitted
            .iter()
            .map(|f| Edit {
                parameter: f.parameter,
                factor: f.value / f.start,
                note: Some(format!(
                    "fitted: was {:e}, +-{:.1}% (1 sigma){}",
                    f.start,
                    f.sigma * 100.0,
                    if f.at_bound { ", at its bound" } else { "" }
                )),
            })
            .collect();
        let body = edit_site(&self.site_text, &self.site_file, &edits, self.beam_ties)?;
        let mut head = format!(
            "# Fitted by wildtwin fit-site to the receptance in {} ({} samples at x = {} m):\n\
             # rms residual of ln|H| {:.4} (start {:.4}) after {} iterations.\n",
            measured.file,
            measured.samples.len(),
            measured.listed_positions(),
            self.rms,
            self.start_rms,
            self.iterations
        );
        for f in &self.fitted {
            let _ = writeln!(
                head,
                "#   {} ({}): {:e} -> {:e}, +-{:.1}% (1 sigma)",
                f.parameter.name(),
                f.key,
                f.start,
                f.value,
                f.sigma * 100.0
            );
        }
        Ok(head + &body)
    }
}

/// `rms` of a residual vector.
fn rms(r: &[f64]) -> f64 {
    (sum_of_squares(r) / r.len().max(1) as f64).sqrt()
}

fn sum_of_squares(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// The model the fit evaluates: the site with its parameters scaled.
struct Model<'a> {
    text: &'a str,
    file: &'a str,
    measured: &'a Measured,
    parameters: &'a [Parameter],
    beam: bool,
    extra_ties: usize,
}

impl Model<'_> {
    /// The model's magnitude and phase (deg) at every sample, with the
    /// parameters' factors `exp(p)`.
    fn receptance(&self, p: &[f64]) -> Result<Vec<(f64, f64)>, FitError> {
        let edits: Vec<Edit> = self
            .parameters
            .iter()
            .zip(p)
            .map(|(&parameter, pk)| Edit {
                parameter,
                factor: pk.exp(),
                note: None,
            })
            .collect();
        let text = edit_site(self.text, self.file, &edits, self.beam)?;
        let site = Site::parse(&text, self.file)?;
        let track = receptance::hammer_track(&site, self.extra_ties);
        let mut out = vec![(0.0, 0.0); self.measured.samples.len()];
        for x in self.measured.positions() {
            let rows: Vec<usize> = (0..out.len())
                .filter(|&i| self.measured.samples[i].x_m == x)
                .collect();
            let frequencies: Vec<f64> = rows
                .iter()
                .map(|&i| self.measured.samples[i].frequency_hz)
                .collect();
            let point = Point::Rail { rail: 0, x };
            let h = receptance::receptance(&track, &point, &point, &frequencies).map_err(|source| {
                FitError::Receptance {
                    file: self.file.to_string(),
                    source,
                }
            })?;
            for (&i, v) in rows.iter().zip(h) {
                out[i] = (v.norm(), v.arg().to_degrees());
            }
        }
        Ok(out)
    }

    /// `ln|H_model| - ln|H_measured|` at every sample.
    fn residuals(&self, model: &[(f64, f64)]) -> Vec<f64> {
        model
            .iter()
            .zip(&self.measured.samples)
            .map(|((m, _), s)| m.ln() - s.magnitude.ln())
            .collect()
    }

    /// `d r / d p` by forward differences, the columns side by side on
    /// every core, row-major `m x n`.
    fn jacobian(&self, p: &[f64], r: &[f64]) -> Result<Vec<f64>, FitError> {
        let n = p.len();
        let columns = (0..n)
            .into_par_iter()
            .map(|k| {
                let mut q = p.to_vec();
                q[k] += DIFFERENCE_STEP;
                let rk = self.residuals(&self.receptance(&q)?);
                Ok(rk
                    .iter()
                    .zip(r)
                    .map(|(a, b)| (a - b) / DIFFERENCE_STEP)
                    .collect::<Vec<f64>>())
            })
            .collect::<Result<Vec<_>, FitError>>()?;
        let m = r.len();
        let mut j = vec![0.0; m * n];
        for (k, column) in columns.iter().enumerate() {
            for i in 0..m {
                j[i * n + k] = column[i];
            }
        }
        Ok(j)
    }
}

/// `J^T J` (row-major `n x n`) and `J^T r`.
fn normal_equations(j: &[f64], r: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut jtj = vec![0.0; n * n];
    let mut jtr = vec![0.0; n];
    for (row, ri) in j.chunks_exact(n).zip(r) {
        for a in 0..n {
            jtr[a] += row[a] * ri;
            for b in 0..n {
                jtj[a * n + b] += row[a] * row[b];
            }
        }
    }
    (jtj, jtr)
}

/// `A x = b` for a small symmetric positive-definite `A` (Gaussian
/// elimination with partial pivoting: the damped normal equations).
fn solve_symmetric(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut m: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row = a[i * n..(i + 1) * n].to_vec();
            row.push(b[i]);
            row
        })
        .collect();
    for c in 0..n {
        let pivot = (c..n)
            .max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))
            .unwrap_or(c);
        m.swap(c, pivot);
        let d = m[c][c];
        if d == 0.0 {
            continue;
        }
        let (above, below) = m.split_at_mut(c + 1);
        let pivot_row = &above[c];
        for row in below {
            let f = row[c] / d;
            for (v, p) in row[c..].iter_mut().zip(&pivot_row[c..]) {
                *v -= f * p;
            }
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| m[i][k] * x[k]).sum();
        x[i] = if m[i][i] == 0.0 {
            0.0
        } else {
            (m[i][n] - s) / m[i][i]
        };
    }
    x
}

/// `A^-1` of a small symmetric matrix, column by column.
fn invert_symmetric(a: &[f64], n: usize) -> Vec<f64> {
    let mut inverse = vec![0.0; n * n];
    for c in 0..n {
        let e: Vec<f64> = (0..n).map(|i| if i == c { 1.0 } else { 0.0 }).collect();
        for (i, v) in solve_symmetric(a, &e, n).into_iter().enumerate() {
            inverse[i * n + c] = v;
        }
    }
    inverse
}

/// Whether `site`'s ties are beams (whose mass a fit scales by their
/// density) rather than rigid ties (by their mass).
fn beam_ties(site: &Site) -> bool {
    matches!(
        site.track.support.ties().first().map(|t| &t.tie),
        Some(TieBody::Beam(_))
    )
}

/// The site `text` (of `file`) with each parameter scaled by its factor
/// wherever the file names it, as a fit writes it.
pub fn scaled_site(text: &str, file: &str, factors: &[(Parameter, f64)]) -> Result<String, FitError> {
    let site = Site::parse(text, file)?;
    let beam = beam_ties(&site);
    let edits: Vec<Edit> = factors
        .iter()
        .map(|&(parameter, factor)| Edit {
            parameter,
            factor,
            note: None,
        })
        .collect();
    for e in &edits {
        base_value(text, file, e.parameter, beam)?;
    }
    edit_site(text, file, &edits, beam)
}

/// A parameter's factor to write into the site file, with an optional
/// comment for each line it changes.
struct Edit {
    parameter: Parameter,
    factor: f64,
    note: Option<String>,
}

fn key_name((table, key): (&str, &str)) -> String {
    format!("{table}.{key}")
}

/// The site's value of `parameter`: its first key's, which must be in the
/// file.
fn base_value(text: &str, file: &str, parameter: Parameter, beam: bool) -> Result<f64, FitError> {
    let (table, key) = parameter.keys(beam)[0];
    let mut table_now = String::new();
    for line in text.lines() {
        if let Some(t) = table_header(line) {
            table_now = t;
        } else if table_now == table
            && let Some((k, value, _)) = key_value(line)
            && k == key
        {
            return number(value, file, table, key);
        }
    }
    Err(FitError::Key {
        file: file.to_string(),
        key: key_name((table, key)),
        rule: format!(
            "fitting {} needs it written in the site file as `{key} = VALUE` under [{table}]",
            parameter.name()
        ),
    })
}

/// The site text with each edit's keys scaled by its factor (and its note
/// as the line's comment, before the comment it had).
fn edit_site(text: &str, file: &str, edits: &[Edit], beam: bool) -> Result<String, FitError> {
    let mut out = String::with_capacity(text.len() + 256);
    let mut table_now = String::new();
    for line in text.lines() {
        if let Some(t) = table_header(line) {
            table_now = t;
        }
        let edited = key_value(line).and_then(|(k, value, rest)| {
            edits
                .iter()
                .find(|e| {
                    e.parameter
                        .keys(beam)
                        .iter()
                        .any(|&(t, key)| t == table_now && key == k)
                })
                .map(|e| (k, value, rest, e))
        });
        match edited {
            Some((k, value, rest, e)) => {
                let v = number(value, file, &table_now, k)? * e.factor;
                let indent = &line[..line.len() - line.trim_start().len()];
                let comment = rest.trim_start().strip_prefix('#').map(str::trim);
                let _ = match (&e.note, comment) {
                    (Some(n), Some(c)) if !c.is_empty() => writeln!(out, "{indent}{k} = {v:e}  # {n}; {c}"),
                    (Some(n), _) => writeln!(out, "{indent}{k} = {v:e}  # {n}"),
                    (None, _) => writeln!(out, "{indent}{k} = {v:e}{rest}"),
                };
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    Ok(out)
}

/// The table a `[table]` or `[[table]]` line opens.
fn table_header(line: &str) -> Option<String> {
    let t = line.trim_start();
    let t = t.strip_prefix("[[").or_else(|| t.strip_prefix('['))?;
    let end = t.find(']')?;
    Some(t[..end].trim().to_string())
}

/// A `key = value # comment` line: the key, the value's text and what
/// follows it.
fn key_value(line: &str) -> Option<(&str, &str, &str)> {
    let (key, after) = line.trim_start().split_once('=')?;
    let key = key.trim();
    if key.is_empty()
        || !key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return None;
    }
    let value_and_rest = after.trim_start();
    let end = value_and_rest
        .find(|c: char| c.is_whitespace() || c == '#')
        .unwrap_or(value_and_rest.len());
    Some((key, &value_and_rest[..end], &value_and_rest[end..]))
}

fn number(value: &str, file: &str, table: &str, key: &str) -> Result<f64, FitError> {
    value
        .replace('_', "")
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0)
        .ok_or_else(|| FitError::Key {
            file: file.to_string(),
            key: key_name((table, key)),
            rule: format!("a fitted value must be a number > 0 written on its line (got `{value}`)"),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CSV_HEAD: &str = "x_m,frequency_hz,magnitude_m_per_n\n";

    #[test]
    fn a_gap_a_negative_frequency_and_a_bad_header_are_refused_by_line() {
        let gap = Measured::parse(&format!("{CSV_HEAD}1.0,100,2e-9\n1.0,,3e-9\n"), "m.csv").unwrap_err();
        assert_eq!(
            gap.to_string(),
            "m.csv line 3: `frequency_hz` is empty (a gap): every row needs every value"
        );
        let negative = Measured::parse(&format!("{CSV_HEAD}1.0,-5,2e-9\n"), "m.csv").unwrap_err();
        assert_eq!(
            negative.to_string(),
            "m.csv line 2: `frequency_hz` = -5: must be > 0"
        );
        let short = Measured::parse(&format!("{CSV_HEAD}1.0,100\n"), "m.csv").unwrap_err();
        assert!(
            short
                .to_string()
                .contains("line 2: 2 values where the header has 3"),
            "{short}"
        );
        let header = Measured::parse("f,h\n1,2\n", "m.csv").unwrap_err();
        assert!(
            header.to_string().contains("line 1: the header must be"),
            "{header}"
        );
        let phase = Measured::parse(
            "x_m,frequency_hz,magnitude_m_per_n,phase_deg\n1,100,2e-9,-30\n",
            "m.csv",
        )
        .unwrap();
        assert_eq!(phase.samples[0].phase_deg, Some(-30.0));
    }

    #[test]
    fn edits_scale_every_occurrence_and_keep_the_comments() {
        let text = "[pad]\nstiffness_n_per_m = 2.0e8   # Table 4.2\n[ballast]\nstiffness_n_per_m = 4e7\n\
                    [[tie_override]]\ntie = 1\npad_stiffness_n_per_m = 1e8\n";
        let edits = [Edit {
            parameter: Parameter::PadStiffness,
            factor: 2.0,
            note: None,
        }];
        let out = edit_site(text, "s.toml", &edits, true).unwrap();
        assert_eq!(
            out,
            "[pad]\nstiffness_n_per_m = 4e8   # Table 4.2\n[ballast]\nstiffness_n_per_m = 4e7\n\
             [[tie_override]]\ntie = 1\npad_stiffness_n_per_m = 2e8\n"
        );
        assert_eq!(
            base_value(text, "s.toml", Parameter::BallastStiffness, true).unwrap(),
            4e7
        );
        let missing = base_value(text, "s.toml", Parameter::PadDamping, true).unwrap_err();
        assert!(
            missing
                .to_string()
                .starts_with("s.toml: key `pad.damping_n_s_per_m`"),
            "{missing}"
        );
    }
}
