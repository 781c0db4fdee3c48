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
use crate::plot::{Plot, Scale, Series, Style, escape, page_head};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A numeric dimension with at most this many values makes series.
pub const SERIES_MAX: usize = 6;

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
        scale: [Scale::Linear; 2],
    });
    plots.push(Plot {
        title: "Detector maximum against the true peak over the site".into(),
        x_label: "true peak contact force over the instrumented stretch (kN)".into(),
        y_label: "detector maximum (kN)".into(),
        series: scatter(&|i| kn(i, "true_peak_n"), &|i| kn(i, "maximum_n")),
        diagonal: true,
        range: None,
        scale: [Scale::Linear; 2],
    });
    plots.push(Plot {
        title: "Reading to truth against speed".into(),
        x_label: "speed (km/h)".into(),
        y_label: "detector maximum / true peak".into(),
        series: scatter(&|i| results.number(i, "speed_km_h"), &ratio),
        diagonal: false,
        range: None,
        scale: [Scale::Linear; 2],
    });
    for d in &against {
        plots.push(Plot {
            title: format!("Reading to truth against {d}"),
            x_label: d.clone(),
            y_label: "detector maximum / true peak".into(),
            series: scatter(&|i| results.number(i, d), &ratio),
            diagonal: false,
            range: None,
            scale: [Scale::Linear; 2],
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
        scale: [Scale::Linear; 2],
    });
    page(results, tuning, source, &plots, wheels.len())
}

fn page(results: &Results, tuning: &Tuning, source: &str, plots: &[Plot], plotted: usize) -> String {
    let runs: std::collections::BTreeSet<&str> = (0..results.rows.len())
        .map(|i| results.text(i, "run_id"))
        .collect();
    let mut s = String::new();
    s.push_str(&page_head(&format!("wildtwin tuning: {source}")));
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
        s += &p.figure();
    }
    s.push_str("</body></html>\n");
    s
}
