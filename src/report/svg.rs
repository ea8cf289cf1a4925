//! A small SVG line-plot writer: linear or log axes, several series, ticks and labels.
//! Hand-written (a few hundred lines) rather than a plotting crate: the plots vib draws are
//! simple curves, and the output must be byte-stable for snapshots.

use std::fmt::Write;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    Linear,
    Log,
}

pub struct Series {
    /// The palette entry (None: by the series' position), and the line's stroke.
    pub color: Option<usize>,
    pub stroke: Stroke,
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// How a series' line is drawn: an unstable branch dashed beside its stable ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stroke {
    #[default]
    Solid,
    Dashed,
}

pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_scale: Scale,
    pub y_scale: Scale,
    pub series: Vec<Series>,
    /// Vertical marker lines (e.g. natural frequencies), with labels.
    pub markers: Vec<(f64, String)>,
    /// Labelled points (a phase portrait's equilibria), drawn over the series.
    pub dots: Vec<(f64, f64, String)>,
}

const W: f64 = 720.0;
const H: f64 = 420.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;
const COLORS: &[&str] = &[
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf",
];

fn fmt(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-3..1e4).contains(&a) {
        let s = format!("{:.4}", x);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let e = a.log10().floor() as i32;
        let m = x / 10f64.powi(e);
        if (m.abs() - 1.0).abs() < 1e-9 {
            format!("{}1e{e}", if x < 0.0 { "-" } else { "" })
        } else {
            format!("{:.2}e{e}", m)
        }
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

struct Axis {
    lo: f64,
    hi: f64,
    scale: Scale,
}

impl Axis {
    fn new(values: impl Iterator<Item = f64>, scale: Scale) -> Axis {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for v in values {
            if !v.is_finite() || (scale == Scale::Log && v <= 0.0) {
                continue;
            }
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            lo = if scale == Scale::Log { 1.0 } else { 0.0 };
            hi = lo + 1.0;
        }
        if scale == Scale::Log {
            lo = 10f64.powf(lo.log10().floor());
            hi = 10f64.powf(hi.log10().ceil());
            if hi <= lo {
                hi = lo * 10.0;
            }
        } else {
            if hi == lo {
                let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
                lo -= d;
                hi += d;
            }
            let step = nice_step((hi - lo) / 6.0);
            lo = (lo / step).floor() * step;
            hi = (hi / step).ceil() * step;
        }
        Axis { lo, hi, scale }
    }

    fn frac(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
            Scale::Log => {
                (v.max(1e-300).log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
            }
        }
    }

    fn ticks(&self) -> Vec<f64> {
        match self.scale {
            Scale::Linear => {
                let step = nice_step((self.hi - self.lo) / 6.0);
                let mut t = Vec::new();
                let mut v = self.lo;
                while v <= self.hi + step * 1e-9 {
                    t.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
                    v += step;
                }
                t
            }
            Scale::Log => {
                let mut t = Vec::new();
                let mut e = self.lo.log10().round() as i32;
                let last = self.hi.log10().round() as i32;
                let stride = ((last - e) / 8).max(1);
                while e <= last {
                    t.push(10f64.powi(e));
                    e += stride;
                }
                t
            }
        }
    }
}

fn nice_step(raw: f64) -> f64 {
    if raw <= 0.0 || !raw.is_finite() {
        return 1.0;
    }
    let e = raw.log10().floor();
    let f = raw / 10f64.powf(e);
    let n = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    n * 10f64.powf(e)
}

pub fn render(p: &Plot) -> String {
    let xa = Axis::new(
        p.series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.0))
            .chain(p.dots.iter().map(|d| d.0)),
        p.x_scale,
    );
    let ya = Axis::new(
        p.series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.1))
            .chain(p.dots.iter().map(|d| d.1)),
        p.y_scale,
    );
    let pw = W - LEFT - RIGHT;
    let ph = H - TOP - BOTTOM;
    let px = |x: f64| LEFT + xa.frac(x).clamp(-0.05, 1.05) * pw;
    let py = |y: f64| TOP + (1.0 - ya.frac(y).clamp(-0.05, 1.05)) * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        W / 2.0,
        esc(&p.title)
    );
    for t in xa.ticks() {
        let x = px(t);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="#e5e5e5"/>"##,
            TOP + ph
        );
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            TOP + ph + 18.0,
            fmt(t)
        );
    }
    for t in ya.ticks() {
        let y = py(t);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e5e5e5"/>"##,
            LEFT + pw
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 6.0,
            y + 4.0,
            fmt(t)
        );
    }
    let _ = writeln!(
        s,
        r##"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="#333"/>"##
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        LEFT + pw / 2.0,
        H - 16.0,
        esc(&p.x_label)
    );
    let _ = writeln!(
        s,
        r#"<text x="18" y="{:.1}" text-anchor="middle" transform="rotate(-90 18 {:.1})">{}</text>"#,
        TOP + ph / 2.0,
        TOP + ph / 2.0,
        esc(&p.y_label)
    );
    for (x, label) in &p.markers {
        if xa.frac(*x) < 0.0 || xa.frac(*x) > 1.0 {
            continue;
        }
        let xx = px(*x);
        let _ = writeln!(
            s,
            r##"<line x1="{xx:.1}" y1="{TOP}" x2="{xx:.1}" y2="{:.1}" stroke="#999" stroke-dasharray="4 3"/>"##,
            TOP + ph
        );
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" fill="#666">{}</text>"##,
            xx + 3.0,
            TOP + 12.0,
            esc(label)
        );
    }
    let mut legends = 0;
    for (i, ser) in p.series.iter().enumerate() {
        let color = COLORS[ser.color.unwrap_or(i) % COLORS.len()];
        let dash = match ser.stroke {
            Stroke::Solid => "",
            Stroke::Dashed => r#" stroke-dasharray="6 4""#,
        };
        let pts: Vec<String> = ser
            .points
            .iter()
            .filter(|(x, y)| {
                x.is_finite()
                    && y.is_finite()
                    && (p.y_scale == Scale::Linear || *y > 0.0)
                    && (p.x_scale == Scale::Linear || *x > 0.0)
            })
            .map(|(x, y)| format!("{:.2},{:.2}", px(*x), py(*y)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline fill="none" stroke="{color}" stroke-width="1.6"{dash} points="{}"/>"#,
            pts.join(" ")
        );
        // A series without a name (one trajectory of a portrait) has no legend line.
        if p.series.len() > 1 && !ser.name.is_empty() {
            let ly = TOP + 16.0 + 16.0 * legends as f64;
            legends += 1;
            let lx = LEFT + pw - 150.0;
            let _ = writeln!(
                s,
                r#"<line x1="{lx:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{color}" stroke-width="2"{dash}/>"#,
                lx + 20.0
            );
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
                lx + 26.0,
                ly + 4.0,
                esc(&ser.name)
            );
        }
    }
    for (x, y, label) in &p.dots {
        let (cx, cy) = (px(*x), py(*y));
        let _ = writeln!(
            s,
            r##"<circle cx="{cx:.1}" cy="{cy:.1}" r="4" fill="#333"/>"##
        );
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" fill="#333">{}</text>"##,
            cx + 6.0,
            cy - 6.0,
            esc(label)
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_log_plot() {
        let p = Plot {
            title: "H".into(),
            x_label: "w (rad/s)".into(),
            y_label: "|H|".into(),
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            series: vec![Series {
                color: None,
                stroke: Default::default(),
                name: "a".into(),
                points: (1..100).map(|i| (i as f64, 1.0 / (i as f64))).collect(),
            }],
            markers: vec![(10.0, "w1".into())],
            dots: Vec::new(),
        };
        let s = render(&p);
        assert!(s.starts_with("<svg"));
        assert!(s.contains("polyline"));
        assert!(s.trim_end().ends_with("</svg>"));
    }
}
