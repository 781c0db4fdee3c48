//! The tuning report: one self-contained HTML page with inline SVG plots
//! (no script, no external file), for a browser or a printer.
//!
//! - the ROC of every rule that has wheels with and without its label;
//! - the detector's maximum against the true peak over the site;
//! - the maximum's ratio to the true peak against the speed, and against
//!   every other numeric dimension with more than a few values (the
//!   defect's phase: the ratio falls where the impact lands between
//!   windows);
//! - the true peak against speed per series, the largest over the other
//!   dimensions (the worst phase), beside the detector's largest maximum,
//!   as in Dong 1994, Figs 4.17 and 4.26.
//!
//! A series is one combination of the dimensions that are text, or that
//! have at most [`SERIES_MAX`] values (the defect size, the load state).
//! The plots of readings use the defective wheels (tread not `perfect`),
//! or every wheel if none is.

use super::tune::{Results, Tuning};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A numeric dimension with at most this many values makes series.
pub const SERIES_MAX: usize = 6;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 400.0;
const MARGIN: (f64, f64, f64, f64) = (70.0, 20.0, 30.0, 50.0); // left, right, top, bottom
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// How a series is drawn.
#[derive(Clone, Copy, PartialEq)]
enum Style {
    Markers,
    Line,
    Dashed,
}

struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    style: Style,
    colour: usize,
}

struct Plot {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    /// Draw y = x.
    diagonal: bool,
    /// Fixed axis ranges (else from the data).
    range: Option<([f64; 2], [f64; 2])>,
}

/// Round axis ticks spanning `lo..hi`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn label(x: f64) -> String {
    if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-2) {
        format!("{x:.2e}")
    } else {
        let s = format!("{x:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl Plot {
    fn svg(&self) -> String {
        let all: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let ([x0, x1], [y0, y1]) = self.range.unwrap_or_else(|| {
            let fold = |f: fn(&(f64, f64)) -> f64| {
                all.iter()
                    .map(f)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    })
            };
            let pad = |(a, b): (f64, f64)| {
                if !a.is_finite() {
                    return [0.0, 1.0];
                }
                let d = ((b - a) * 0.05).max(a.abs() * 0.05).max(1e-9);
                [a - d, b + d]
            };
            let (mut x, mut y) = (pad(fold(|p| p.0)), pad(fold(|p| p.1)));
            if self.diagonal {
                let (lo, hi) = (x[0].min(y[0]), x[1].max(y[1]));
                x = [lo, hi];
                y = [lo, hi];
            }
            (x, y)
        });
        let (l, r, t, b) = MARGIN;
        let (w, h) = (WIDTH - l - r, HEIGHT - t - b);
        let px = |x: f64| l + (x - x0) / (x1 - x0) * w;
        let py = |y: f64| t + h - (y - y0) / (y1 - y0) * h;
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" role="img"><title>{}</title>"#,
            escape(&self.title)
        );
        let _ = write!(
            s,
            r##"<rect x="{l}" y="{t}" width="{w}" height="{h}" fill="#fff" stroke="#444"/>"##
        );
        for x in ticks(x0, x1) {
            let _ = write!(
                s,
                r##"<line x1="{0:.1}" y1="{t}" x2="{0:.1}" y2="{1:.1}" stroke="#ddd"/><text x="{0:.1}" y="{2:.1}" font-size="11" text-anchor="middle">{3}</text>"##,
                px(x),
                t + h,
                t + h + 15.0,
                label(x)
            );
        }
        for y in ticks(y0, y1) {
            let _ = write!(
                s,
                r##"<line x1="{l}" y1="{0:.1}" x2="{1:.1}" y2="{0:.1}" stroke="#ddd"/><text x="{2:.1}" y="{3:.1}" font-size="11" text-anchor="end">{4}</text>"##,
                py(y),
                l + w,
                l - 5.0,
                py(y) + 4.0,
                label(y)
            );
        }
        if self.diagonal {
            let (a, z) = (x0.max(y0), x1.min(y1));
            let _ = write!(
                s,
                r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#888" stroke-dasharray="4 3"/>"##,
                px(a),
                py(a),
                px(z),
                py(z)
            );
        }
        for series in &self.series {
            let colour = COLOURS[series.colour % COLOURS.len()];
            let inside: Vec<(f64, f64)> = series
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            match series.style {
                Style::Markers => {
                    for (x, y) in inside {
                        let _ = write!(
                            s,
                            r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{colour}" fill-opacity="0.6"/>"#,
                            px(x),
                            py(y)
                        );
                    }
                }
                Style::Line | Style::Dashed => {
                    let path: Vec<String> = inside
                        .iter()
                        .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
                        .collect();
                    let dash = if series.style == Style::Dashed {
                        r#" stroke-dasharray="6 4""#
                    } else {
                        ""
                    };
                    let _ = write!(
                        s,
                        r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"{dash}/>"#,
                        path.join(" ")
                    );
                    for (x, y) in inside {
                        let _ = write!(
                            s,
                            r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{colour}"/>"#,
                            px(x),
                            py(y)
                        );
                    }
                }
            }
        }
        for (k, series) in self.series.iter().enumerate() {
            let colour = COLOURS[series.colour % COLOURS.len()];
            let y = t + 14.0 + 15.0 * k as f64;
            let dash = if series.style == Style::Dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            };
            let _ = write!(
                s,
                r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{colour}" stroke-width="3"{dash}/><text x="{:.1}" y="{:.1}" font-size="11">{}</text>"#,
                l + 10.0,
                l + 28.0,
                l + 33.0,
                y + 4.0,
                escape(&series.name)
            );
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text>"#,
            l + w / 2.0,
            HEIGHT - 12.0,
            escape(&self.x_label)
        );
        let _ = write!(
            s,
            r#"<text transform="translate(16 {:.1}) rotate(-90)" font-size="12" text-anchor="middle">{}</text>"#,
            t + h / 2.0,
            escape(&self.y_label)
        );
        s.push_str("</svg>");
        s
    }
}

/// The dimensions that make series, and those plotted against.
fn roles(results: &Results) -> (Vec<String>, Vec<String>) {
    let mut series = Vec::new();
    let mut against = Vec::new();
    for d in results.dimensions() {
        let values: std::collections::BTreeSet<&str> =
            (0..results.rows.len()).map(|i| results.text(i, &d)).collect();
        let numeric = (0..results.rows.len()).all(|i| results.number(i, &d).is_some());
        if !numeric || values.len() <= SERIES_MAX {
            series.push(d);
        } else {
            against.push(d);
        }
    }
    (series, against)
}

/// The page for `tuning` of `results` (from `source`).
pub fn html(results: &Results, tuning: &Tuning, source: &str) -> String {
    let (series_dims, against) = roles(results);
    let defective: Vec<usize> = (0..results.rows.len())
        .filter(|&i| results.text(i, "matched") != "false" && results.text(i, "tread") != "perfect")
        .collect();
    let wheels: Vec<usize> = if defective.is_empty() {
        (0..results.rows.len()).collect()
    } else {
        defective
    };
    let key = |i: usize| -> String {
        let parts: Vec<String> = series_dims
            .iter()
            .map(|d| format!("{d} {}", results.text(i, d)))
            .collect();
        if parts.is_empty() {
            "all".into()
        } else {
            parts.join(", ")
        }
    };
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for &i in &wheels {
        groups.entry(key(i)).or_default().push(i);
    }
    let kn = |i: usize, c: &str| results.number(i, c).map(|v| v / 1e3);
    let scatter = |x: &dyn Fn(usize) -> Option<f64>, y: &dyn Fn(usize) -> Option<f64>| -> Vec<Series> {
        groups
            .iter()
            .enumerate()
            .map(|(k, (name, rows))| Series {
                name: name.clone(),
                points: rows.iter().filter_map(|&i| Some((x(i)?, y(i)?))).collect(),
                style: Style::Markers,
                colour: k,
            })
            .collect()
    };
    let ratio = |i: usize| Some(results.number(i, "maximum_n")? / results.number(i, "true_peak_n")?);
    let mut plots = Vec::new();
    // a rule with no labelled wheel, or none unlabelled, has no curve
    let roc_series: Vec<Series> = tuning
        .rules
        .iter()
        .enumerate()
        .filter(|(_, r)| r.roc_area.is_some())
        .map(|(k, r)| Series {
            name: format!(
                "{} (area {})",
                r.name,
                r.roc_area.map_or("-".into(), |a| format!("{a:.3}"))
            ),
            points: r
                .roc
                .iter()
                .map(|p| (p.false_alarm_rate, p.detection_rate))
                .collect(),
            style: Style::Line,
            colour: k,
        })
        .collect();
    plots.push(Plot {
        title: "ROC: detection rate against false-alarm rate as the threshold falls".into(),
        x_label: "false-alarm rate".into(),
        y_label: "detection rate".into(),
        series: roc_series,
        diagonal: true,
        range: Some(([0.0, 1.0], [0.0, 1.0])),
    });
    plots.push(Plot {
        title: "Detector maximum against the true peak over the site".into(),
        x_label: "true peak contact force over the instrumented stretch (kN)".into(),
        y_label: "detector maximum (kN)".into(),
        series: scatter(&|i| kn(i, "true_peak_n"), &|i| kn(i, "maximum_n")),
        diagonal: true,
        range: None,
    });
    plots.push(Plot {
        title: "Reading to truth against speed".into(),
        x_label: "speed (km/h)".into(),
        y_label: "detector maximum / true peak".into(),
        series: scatter(&|i| results.number(i, "speed_km_h"), &ratio),
        diagonal: false,
        range: None,
    });
    for d in &against {
        plots.push(Plot {
            title: format!("Reading to truth against {d}"),
            x_label: d.clone(),
            y_label: "detector maximum / true peak".into(),
            series: scatter(&|i| results.number(i, d), &ratio),
            diagonal: false,
            range: None,
        });
    }
    let mut impact = Vec::new();
    for (k, (name, rows)) in groups.iter().enumerate() {
        let mut by_speed: BTreeMap<i64, (f64, f64, f64)> = BTreeMap::new();
        for &i in rows {
            let (Some(v), Some(peak)) = (results.number(i, "speed_km_h"), kn(i, "true_peak_n")) else {
                continue;
            };
            let e =
                by_speed
                    .entry((v * 1e6).round() as i64)
                    .or_insert((v, f64::NEG_INFINITY, f64::NEG_INFINITY));
            e.1 = e.1.max(peak);
            e.2 = e.2.max(kn(i, "maximum_n").unwrap_or(f64::NEG_INFINITY));
        }
        impact.push(Series {
            name: format!("{name}: true peak"),
            points: by_speed.values().map(|(v, p, _)| (*v, *p)).collect(),
            style: Style::Line,
            colour: k,
        });
        impact.push(Series {
            name: format!("{name}: detector"),
            points: by_speed.values().map(|(v, _, m)| (*v, *m)).collect(),
            style: Style::Dashed,
            colour: k,
        });
    }
    plots.push(Plot {
        title: "Impact against speed (the largest over the other dimensions), as Dong 1994 Figs 4.17, 4.26"
            .into(),
        x_label: "speed (km/h)".into(),
        y_label: "peak contact force (kN)".into(),
        series: impact,
        diagonal: false,
        range: None,
    });
    page(results, tuning, source, &plots, wheels.len())
}

fn page(results: &Results, tuning: &Tuning, source: &str, plots: &[Plot], plotted: usize) -> String {
    let runs: std::collections::BTreeSet<&str> = (0..results.rows.len())
        .map(|i| results.text(i, "run_id"))
        .collect();
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>wildtwin tuning: {}</title>\
         <style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}\
         th{{background:#eee}}figure{{margin:1.5em 0}}figcaption{{font-weight:bold;margin-bottom:.3em}}</style></head><body>\n",
        escape(source)
    );
    let _ = write!(
        s,
        "<h1>Alarm thresholds tuned on a sweep</h1>\n<p>{} wheels of {} runs from <code>{}</code>; target: miss under {:.1}% of \
         the wheels each rule's truth label marks. {} wheels in the reading plots.</p>\n",
        tuning.wheels,
        runs.len(),
        escape(source),
        tuning.target_miss_rate * 100.0,
        plotted
    );
    s.push_str(
        "<table><tr><th>rule</th><th>measure</th><th>threshold</th><th>labelled</th><th>detected</th>\
         <th>missed</th><th>false alarms</th><th>detection rate</th><th>false-alarm rate</th>\
         <th>recommended threshold</th><th>its detection rate</th><th>its false-alarm rate</th></tr>\n",
    );
    let value = |x: f64, unit: &str| {
        if unit == "N" {
            format!("{:.1} kN ({:.1} kips)", x / 1e3, x / detector::N_PER_KIP)
        } else {
            format!("{x:.3}")
        }
    };
    let rate = |r: Option<f64>| r.map_or("-".into(), |r| format!("{:.1}%", r * 100.0));
    for r in &tuning.rules {
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&r.name),
            r.measure,
            value(r.threshold_n, &r.unit),
            r.labelled,
            r.confusion.true_alarms,
            r.confusion.missed,
            r.confusion.false_alarms,
            rate(r.detection_rate),
            rate(r.false_alarm_rate),
            r.recommended_threshold_n
                .map_or("none meets the target".into(), |t| value(t, &r.unit)),
            rate(r.recommended_detection_rate),
            rate(r.recommended_false_alarm_rate),
        );
    }
    s.push_str("</table>\n");
    if !tuning.not_tuned.is_empty() {
        let _ = writeln!(
            s,
            "<p>Not tuned (no truth label): {}.</p>",
            escape(&tuning.not_tuned.join(", "))
        );
    }
    for p in plots {
        let _ = writeln!(
            s,
            "<figure><figcaption>{}</figcaption>{}</figure>",
            escape(&p.title),
            p.svg()
        );
    }
    s.push_str("</body></html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(ticks(0.0, 1.0), vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        let t = ticks(37.0, 123.0);
        assert_eq!(t, vec![40.0, 60.0, 80.0, 100.0, 120.0]);
    }
}
