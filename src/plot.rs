//! Plots as inline SVG for self-contained HTML pages (no script, no
//! external file), for a browser or a printer: the tuning report of a
//! sweep and the receptance of a track. Axes are linear or logarithmic
//! (decades, as a receptance is drawn).

use std::fmt::Write as _;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 400.0;
const MARGIN: (f64, f64, f64, f64) = (70.0, 20.0, 30.0, 50.0); // left, right, top, bottom
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// How a series is drawn.
#[derive(Clone, Copy, PartialEq)]
pub enum Style {
    Markers,
    Line,
    Dashed,
    /// A line without a marker at each point (a curve of many points).
    Curve,
}

/// How an axis maps values.
#[derive(Clone, Copy, PartialEq)]
pub enum Scale {
    Linear,
    /// Decades; values <= 0 are not drawn.
    Log,
}

impl Scale {
    fn to_axis(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::Log if v > 0.0 => v.log10(),
            Scale::Log => f64::NAN,
        }
    }
}

pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    pub colour: usize,
}

pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Draw y = x.
    pub diagonal: bool,
    /// Fixed axis ranges, in the values' own units (else from the data).
    pub range: Option<([f64; 2], [f64; 2])>,
    /// The x and y axes' scales.
    pub scale: [Scale; 2],
}

/// Round axis ticks spanning `lo..hi`.
pub(crate) fn ticks(lo: f64, hi: f64) -> Vec<f64> {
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

/// Ticks of a log axis spanning `lo..hi` (in decades): every decade, and
/// 2 and 5 times each when the axis spans under three decades.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let multiples: &[f64] = if hi - lo < 3.0 { &[1.0, 2.0, 5.0] } else { &[1.0] };
    (lo.floor() as i64..=hi.ceil() as i64)
        .flat_map(|d| multiples.iter().map(move |m| (m * 10f64.powi(d as i32)).log10()))
        .filter(|t| (lo..=hi).contains(t))
        .collect()
}

fn label(x: f64) -> String {
    if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-2) {
        format!("{x:.2e}")
    } else {
        let s = format!("{x:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The head of an HTML page of plots and tables, titled `title`, in the
/// reports' one style.
pub fn page_head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
         <style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}\
         th{{background:#eee}}figure{{margin:1.5em 0}}figcaption{{font-weight:bold;margin-bottom:.3em}}</style></head><body>\n",
        escape(title)
    )
}

impl Plot {
    /// A plot against frequency (Hz) on a log axis, as a receptance is
    /// drawn, its values on `y_scale`.
    pub fn against_frequency(title: &str, y_label: &str, series: Vec<Series>, y_scale: Scale) -> Self {
        Self {
            title: title.into(),
            x_label: "frequency (Hz)".into(),
            y_label: y_label.into(),
            series,
            diagonal: false,
            range: None,
            scale: [Scale::Log, y_scale],
        }
    }

    /// The points of every series on the axes' scales, finite ones only.
    fn on_axes(&self, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
        let [sx, sy] = self.scale;
        points
            .iter()
            .map(|&(x, y)| (sx.to_axis(x), sy.to_axis(y)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    }

    /// The axis ranges, on the axes' scales.
    fn ranges(&self) -> ([f64; 2], [f64; 2]) {
        let [sx, sy] = self.scale;
        if let Some(([x0, x1], [y0, y1])) = self.range {
            return ([sx.to_axis(x0), sx.to_axis(x1)], [sy.to_axis(y0), sy.to_axis(y1)]);
        }
        let all: Vec<(f64, f64)> = self.series.iter().flat_map(|s| self.on_axes(&s.points)).collect();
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
    }

    /// The plot as an HTML figure, its title the caption, on a line of its
    /// own.
    pub fn figure(&self) -> String {
        format!(
            "<figure><figcaption>{}</figcaption>{}</figure>\n",
            escape(&self.title),
            self.svg()
        )
    }

    pub fn svg(&self) -> String {
        let ([x0, x1], [y0, y1]) = self.ranges();
        let (l, r, t, b) = MARGIN;
        let (w, h) = (WIDTH - l - r, HEIGHT - t - b);
        let px = |x: f64| l + (x - x0) / (x1 - x0) * w;
        let py = |y: f64| t + h - (y - y0) / (y1 - y0) * h;
        let axis_ticks = |scale: Scale, lo: f64, hi: f64| -> Vec<(f64, String)> {
            match scale {
                Scale::Linear => ticks(lo, hi).into_iter().map(|v| (v, label(v))).collect(),
                Scale::Log => log_ticks(lo, hi)
                    .into_iter()
                    .map(|v| (v, label(10f64.powf(v))))
                    .collect(),
            }
        };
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
        for (x, text) in axis_ticks(self.scale[0], x0, x1) {
            let _ = write!(
                s,
                r##"<line x1="{0:.1}" y1="{t}" x2="{0:.1}" y2="{1:.1}" stroke="#ddd"/><text x="{0:.1}" y="{2:.1}" font-size="11" text-anchor="middle">{3}</text>"##,
                px(x),
                t + h,
                t + h + 15.0,
                text
            );
        }
        for (y, text) in axis_ticks(self.scale[1], y0, y1) {
            let _ = write!(
                s,
                r##"<line x1="{l}" y1="{0:.1}" x2="{1:.1}" y2="{0:.1}" stroke="#ddd"/><text x="{2:.1}" y="{3:.1}" font-size="11" text-anchor="end">{4}</text>"##,
                py(y),
                l + w,
                l - 5.0,
                py(y) + 4.0,
                text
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
            let inside = self.on_axes(&series.points);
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
                Style::Line | Style::Dashed | Style::Curve => {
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
                    if series.style != Style::Curve {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(ticks(0.0, 1.0), vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        let t = ticks(37.0, 123.0);
        assert_eq!(t, vec![40.0, 60.0, 80.0, 100.0, 120.0]);
    }

    #[test]
    fn log_ticks_are_decades_and_their_multiples_inside() {
        let shown = |lo: f64, hi: f64| -> Vec<String> {
            log_ticks(lo.log10(), hi.log10())
                .into_iter()
                .map(|t| label(10f64.powf(t)))
                .collect()
        };
        assert_eq!(
            shown(15.0, 3500.0),
            ["20", "50", "100", "200", "500", "1000", "2000"]
        );
        assert_eq!(
            shown(1e-11, 1e-7),
            ["1.00e-11", "1.00e-10", "1.00e-9", "1.00e-8", "1.00e-7"]
        );
    }
}
