//! A small hand-written SVG line plot (no plotting dependency): series of
//! labelled points, a linear x axis and a linear or log10 y axis.

use std::fmt::Write;

pub struct Series {
    pub name: String,
    pub colour: &'static str,
    /// Draw the line dashed.
    pub dashed: bool,
    /// (x, y, label drawn beside the point)
    pub points: Vec<(f64, f64, String)>,
}

pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_y: bool,
    pub series: Vec<Series>,
}

const W: f64 = 760.0;
const H: f64 = 480.0;
const L: f64 = 80.0;
const R: f64 = 180.0;
const T: f64 = 50.0;
const B: f64 = 60.0;

fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 7.0)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + step * 1e-9 {
        out.push(t);
        t += step;
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

impl Plot {
    pub fn svg(&self) -> String {
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| (p.0, p.1)))
            .filter(|p| p.0.is_finite() && p.1.is_finite() && (!self.log_y || p.1 > 0.0))
            .collect();
        let mut svg = String::new();
        let _ = writeln!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(svg, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="24" font-size="15" text-anchor="middle">{}</text>"#,
            (L + W - R) / 2.0,
            esc(&self.title)
        );
        if pts.is_empty() {
            let _ = writeln!(svg, r#"<text x="{}" y="{}">no data</text></svg>"#, W / 2.0, H / 2.0);
            return svg;
        }
        let fy = |y: f64| if self.log_y { y.log10() } else { y };
        let (mut x0, mut x1) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.0), a.1.max(p.0)));
        let (mut y0, mut y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(fy(p.1)), a.1.max(fy(p.1)))
        });
        let padx = ((x1 - x0) * 0.08).max(x1.abs() * 0.05).max(1e-9);
        x0 = (x0 - padx).max(0.0);
        x1 += padx;
        if self.log_y {
            y0 = y0.floor();
            y1 = y1.ceil().max(y0 + 1.0);
        } else {
            let pady = ((y1 - y0) * 0.08).max(y1.abs() * 0.05).max(1e-9);
            y0 = (y0 - pady).max(0.0);
            y1 += pady;
        }
        let px = |x: f64| L + (x - x0) / (x1 - x0) * (W - L - R);
        let py = |y: f64| H - B - (fy(y) - y0) / (y1 - y0) * (H - T - B);
        // Axes and grid.
        let _ = writeln!(
            svg,
            r##"<rect x="{L}" y="{T}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
            W - L - R,
            H - T - B
        );
        for t in nice_ticks(x0, x1) {
            let x = px(t);
            let _ = writeln!(
                svg,
                r##"<line x1="{x:.1}" y1="{T}" x2="{x:.1}" y2="{}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
                H - B,
                H - B + 16.0,
                fmt_tick(t)
            );
        }
        let yticks: Vec<f64> = if self.log_y {
            (y0 as i32..=y1 as i32).map(|e| 10f64.powi(e)).collect()
        } else {
            nice_ticks(y0, y1)
        };
        for t in yticks {
            let y = py(t);
            let _ = writeln!(
                svg,
                r##"<line x1="{L}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                W - R,
                L - 6.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            (L + W - R) / 2.0,
            H - 18.0,
            esc(&self.x_label)
        );
        let _ = writeln!(
            svg,
            r#"<text transform="translate(20 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
            (T + H - B) / 2.0,
            esc(&self.y_label)
        );
        // Series.
        for (k, s) in self.series.iter().enumerate() {
            let ok: Vec<&(f64, f64, String)> = s
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite() && (!self.log_y || p.1 > 0.0))
                .collect();
            let path: Vec<String> = ok.iter().map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1))).collect();
            if path.len() > 1 {
                let _ = writeln!(
                    svg,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.5"{}/>"#,
                    path.join(" "),
                    s.colour,
                    if s.dashed { r#" stroke-dasharray="6 4""# } else { "" }
                );
            }
            for p in &ok {
                let _ = writeln!(
                    svg,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="{}"/><text x="{:.1}" y="{:.1}" font-size="10" fill="{}">{}</text>"#,
                    px(p.0),
                    py(p.1),
                    s.colour,
                    px(p.0) + 5.0,
                    py(p.1) - 5.0,
                    s.colour,
                    esc(&p.2)
                );
            }
            let ly = T + 10.0 + 18.0 * k as f64;
            let _ = writeln!(
                svg,
                r#"<rect x="{}" y="{:.1}" width="14" height="3" fill="{}"/><text x="{}" y="{:.1}">{}</text>"#,
                W - R + 12.0,
                ly,
                s.colour,
                W - R + 32.0,
                ly + 5.0,
                esc(&s.name)
            );
        }
        svg.push_str("</svg>\n");
        svg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_is_well_formed_enough() {
        let p = Plot {
            title: "t <1>".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            log_y: true,
            series: vec![Series {
                name: "a".into(),
                colour: "#c00",
                dashed: false,
                points: vec![
                    (1.0, 0.5, "7".into()),
                    (2.0, 0.25, "8".into()),
                    (3.0, 0.0, "bad".into()),
                ],
            }],
        };
        let s = p.svg();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("polyline") && s.contains("t &lt;1&gt;"));
        assert_eq!(s.matches("<circle").count(), 2, "the zero is left out on a log axis");
    }
}
