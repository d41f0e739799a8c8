//! Small, dependency-free SVG charts: axes with names and units, readable
//! ticks, lines, shaded bands and heat maps. No fonts, scripts or links are
//! referenced (generic `sans-serif` only).

use std::fmt::Write;

/// One line.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub color: &'static str,
    pub dashed: bool,
}

/// A shaded band between two curves over the same x.
#[derive(Clone, Debug)]
pub struct Band {
    pub label: String,
    pub x: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub color: &'static str,
}

/// A chart.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
}

const W: f64 = 720.0;
const H: f64 = 440.0;
const ML: f64 = 78.0;
const MR: f64 = 170.0;
const MT: f64 = 40.0;
const MB: f64 = 58.0;
/// Most tick marks per axis.
const MAX_TICKS: usize = 40;

/// "Nice" tick step for a span (1, 2, 2.5 or 5 × 10ᵏ).
pub fn nice_step(span: f64, target: usize) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let f = if norm <= 1.0 {
        1.0
    } else if norm <= 2.0 {
        2.0
    } else if norm <= 2.5 {
        2.5
    } else if norm <= 5.0 {
        5.0
    } else {
        10.0
    };
    f * mag
}

fn fmt_tick(v: f64, step: f64) -> String {
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    let mut decimals = 0usize;
    while decimals < 6 {
        let scaled = step * 10f64.powi(decimals as i32);
        if (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0) {
            break;
        }
        decimals += 1;
    }
    if v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3) {
        format!("{v:.2e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// XML-escapes text.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * lo.abs().max(1.0) {
        let pad = lo.abs().max(1.0) * 0.05;
        return (lo - pad, hi + pad);
    }
    (lo, hi)
}

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        ML + (x - self.x0) / (self.x1 - self.x0) * (W - ML - MR)
    }
    fn py(&self, y: f64) -> f64 {
        H - MB - (y - self.y0) / (self.y1 - self.y0) * (H - MT - MB)
    }
}

fn axes(out: &mut String, title: &str, xl: &str, yl: &str, f: &Frame) {
    let _ = write!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="13"><rect width="{W}" height="{H}" fill="white"/><text x="{}" y="24" text-anchor="middle" font-size="15">{}</text>"#,
        (ML + W - MR) / 2.0,
        esc(title)
    );
    let xs = nice_step(f.x1 - f.x0, 6);
    let ys = nice_step(f.y1 - f.y0, 6);
    // At most MAX_TICKS per axis: a span that overflows (values near ±1.8e308) gives
    // a step that no longer moves `t`, and the loop must still end.
    let mut t = (f.x0 / xs).ceil() * xs;
    for _ in 0..MAX_TICKS {
        if t.is_nan() || t > f.x1 + xs * 1e-9 {
            break;
        }
        let x = f.px(t);
        let _ = write!(
            out,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#e4e4e4"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            MT,
            H - MB,
            H - MB + 18.0,
            fmt_tick(t, xs)
        );
        t += xs;
    }
    let mut t = (f.y0 / ys).ceil() * ys;
    for _ in 0..MAX_TICKS {
        if t.is_nan() || t > f.y1 + ys * 1e-9 {
            break;
        }
        let y = f.py(t);
        let _ = write!(
            out,
            r##"<line x1="{ML}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            W - MR,
            ML - 6.0,
            y + 4.0,
            fmt_tick(t, ys)
        );
        t += ys;
    }
    let _ = write!(
        out,
        r##"<rect x="{ML}" y="{MT}" width="{:.1}" height="{:.1}" fill="none" stroke="#333"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text transform="translate(18 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"##,
        W - ML - MR,
        H - MT - MB,
        (ML + W - MR) / 2.0,
        H - 14.0,
        esc(xl),
        (MT + H - MB) / 2.0,
        esc(yl)
    );
}

impl Chart {
    /// Renders the chart as a standalone SVG document.
    pub fn svg(&self) -> String {
        let xs = self
            .series
            .iter()
            .flat_map(|s| s.x.iter().copied())
            .chain(self.bands.iter().flat_map(|b| b.x.iter().copied()));
        let (x0, x1) = range(xs);
        let ys = self.series.iter().flat_map(|s| s.y.iter().copied()).chain(
            self.bands
                .iter()
                .flat_map(|b| b.lo.iter().chain(b.hi.iter()).copied()),
        );
        let (y0, y1) = range(ys);
        let pad = (y1 - y0) * 0.05;
        let f = Frame {
            x0,
            x1,
            y0: y0 - pad,
            y1: y1 + pad,
        };
        let mut out = String::new();
        axes(&mut out, &self.title, &self.x_label, &self.y_label, &f);
        let mut legend_y = MT + 10.0;
        for b in &self.bands {
            let mut pts = String::new();
            for (x, y) in b.x.iter().zip(&b.hi) {
                if x.is_finite() && y.is_finite() {
                    let _ = write!(pts, "{:.1},{:.1} ", f.px(*x), f.py(*y));
                }
            }
            for (x, y) in b.x.iter().zip(&b.lo).rev() {
                if x.is_finite() && y.is_finite() {
                    let _ = write!(pts, "{:.1},{:.1} ", f.px(*x), f.py(*y));
                }
            }
            let _ = write!(
                out,
                r#"<polygon points="{pts}" fill="{}" fill-opacity="0.45" stroke="none"/>"#,
                b.color
            );
            let _ = write!(
                out,
                r#"<rect x="{:.1}" y="{:.1}" width="14" height="10" fill="{}" fill-opacity="0.45"/><text x="{:.1}" y="{:.1}">{}</text>"#,
                W - MR + 10.0,
                legend_y,
                b.color,
                W - MR + 30.0,
                legend_y + 9.0,
                esc(&b.label)
            );
            legend_y += 20.0;
        }
        for s in &self.series {
            let mut pts = String::new();
            let mut paths = Vec::new();
            // A long series is thinned to what the picture can show: per pixel
            // column, its lowest and highest points (in order), so peaks survive
            // and a 200000-sample trajectory stays a few thousand points.
            let mut col = Column::default();
            for (x, y) in s.x.iter().zip(&s.y) {
                if x.is_finite() && y.is_finite() {
                    col.add(f.px(*x), f.py(*y), &mut pts);
                } else {
                    col.flush(&mut pts);
                    if !pts.is_empty() {
                        paths.push(std::mem::take(&mut pts));
                    }
                }
            }
            col.flush(&mut pts);
            if !pts.is_empty() {
                paths.push(pts);
            }
            let dash = if s.dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            };
            for p in paths {
                let _ = write!(
                    out,
                    r#"<polyline points="{p}" fill="none" stroke="{}" stroke-width="2"{dash}/>"#,
                    s.color
                );
            }
            let _ = write!(
                out,
                r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="2"{dash}/><text x="{:.1}" y="{:.1}">{}</text>"#,
                W - MR + 10.0,
                legend_y + 5.0,
                W - MR + 24.0,
                legend_y + 5.0,
                s.color,
                W - MR + 30.0,
                legend_y + 9.0,
                esc(&s.label)
            );
            legend_y += 20.0;
        }
        out.push_str("</svg>\n");
        out
    }
}

/// One value of a categorical map: its colour and its legend entry.
#[derive(Clone, Debug)]
pub struct Category {
    pub value: i32,
    pub label: String,
    /// A second, smaller legend line (empty: none).
    pub detail: String,
    pub color: &'static str,
}

/// The frame of a grid of cells centred on `x × y`, and the cell size.
fn grid_frame(x: &[f64], y: &[f64]) -> (Frame, f64, f64) {
    let (x0, x1) = range(x.iter().copied());
    let (y0, y1) = range(y.iter().copied());
    let dx = if x.len() > 1 {
        (x1 - x0) / (x.len() - 1) as f64
    } else {
        1.0
    };
    let dy = if y.len() > 1 {
        (y1 - y0) / (y.len() - 1) as f64
    } else {
        1.0
    };
    let f = Frame {
        x0: x0 - dx / 2.0,
        x1: x1 + dx / 2.0,
        y0: y0 - dy / 2.0,
        y1: y1 + dy / 2.0,
    };
    (f, dx, dy)
}

/// Draws one rectangle per cell of `z[iy][ix]`, filled by `color`.
#[allow(clippy::too_many_arguments)]
fn grid_cells<T>(
    out: &mut String,
    f: &Frame,
    x: &[f64],
    y: &[f64],
    dx: f64,
    dy: f64,
    z: &[Vec<T>],
    color: impl Fn(&T) -> String,
) {
    for (iy, row) in z.iter().enumerate().take(y.len()) {
        for (ix, v) in row.iter().enumerate().take(x.len()) {
            let (cx, cy) = (x[ix], y[iy]);
            let xa = f.px(cx - dx / 2.0);
            let xb = f.px(cx + dx / 2.0);
            let ya = f.py(cy + dy / 2.0);
            let yb = f.py(cy - dy / 2.0);
            let _ = write!(
                out,
                r#"<rect x="{xa:.1}" y="{ya:.1}" width="{:.2}" height="{:.2}" fill="{}"/>"#,
                (xb - xa).max(0.5),
                (yb - ya).max(0.5),
                color(v)
            );
        }
    }
}

/// A map of the categories `z[iy][ix]` over the grid `x × y`, with a legend of
/// the categories that occur (values without a category are white).
pub fn category_map(
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    y: &[f64],
    z: &[Vec<i32>],
    categories: &[Category],
) -> String {
    let (f, dx, dy) = grid_frame(x, y);
    let mut out = String::new();
    axes(&mut out, title, x_label, y_label, &f);
    let color = |v: &i32| {
        categories
            .iter()
            .find(|c| c.value == *v)
            .map_or("#ffffff", |c| c.color)
            .to_string()
    };
    grid_cells(&mut out, &f, x, y, dx, dy, z, color);
    let mut legend_y = MT + 10.0;
    for c in categories {
        if !z.iter().flatten().any(|v| *v == c.value) {
            continue;
        }
        let _ = write!(
            out,
            r##"<rect x="{:.1}" y="{:.1}" width="14" height="14" fill="{}" stroke="#666666"/><text x="{:.1}" y="{:.1}">{}</text>"##,
            W - MR + 10.0,
            legend_y - 6.0,
            c.color,
            W - MR + 30.0,
            legend_y + 5.0,
            esc(&c.label)
        );
        if !c.detail.is_empty() {
            let _ = write!(
                out,
                r#"<text x="{:.1}" y="{:.1}" font-size="11">{}</text>"#,
                W - MR + 30.0,
                legend_y + 19.0,
                esc(&c.detail)
            );
            legend_y += 14.0;
        }
        legend_y += 20.0;
    }
    out.push_str("</svg>\n");
    out
}

/// A heat map of `z[iy][ix]` over the grid `x × y`, with a colour bar.
pub fn heat_map(
    title: &str,
    x_label: &str,
    y_label: &str,
    z_label: &str,
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
) -> String {
    let (f, dx, dy) = grid_frame(x, y);
    let (z0, z1) = range(z.iter().flatten().copied());
    let mut out = String::new();
    axes(&mut out, title, x_label, y_label, &f);
    let color = |v: f64| -> String {
        if !v.is_finite() {
            return "#bbbbbb".into();
        }
        let t = ((v - z0) / (z1 - z0)).clamp(0.0, 1.0);
        // a blue → yellow → red ramp
        let (r, g, b) = if t < 0.5 {
            let u = t * 2.0;
            (40.0 + u * 215.0, 80.0 + u * 150.0, 200.0 - u * 150.0)
        } else {
            let u = (t - 0.5) * 2.0;
            (255.0, 230.0 - u * 180.0, 50.0 - u * 20.0)
        };
        format!("rgb({:.0},{:.0},{:.0})", r, g, b)
    };
    grid_cells(&mut out, &f, x, y, dx, dy, z, |v| color(*v));
    // colour bar
    for k in 0..50 {
        let t = k as f64 / 49.0;
        let yk = MT + (1.0 - t) * (H - MT - MB - 10.0);
        let _ = write!(
            out,
            r#"<rect x="{:.1}" y="{yk:.1}" width="16" height="{:.2}" fill="{}"/>"#,
            W - MR + 20.0,
            (H - MT - MB) / 49.0,
            color(z0 + t * (z1 - z0))
        );
    }
    let step = nice_step(z1 - z0, 5);
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}">{}</text><text x="{:.1}" y="{:.1}">{}</text><text x="{:.1}" y="{:.1}">{}</text></svg>"#,
        W - MR + 42.0,
        MT + 10.0,
        fmt_tick(z1, step),
        W - MR + 42.0,
        H - MB - 4.0,
        fmt_tick(z0, step),
        W - MR + 10.0,
        H - 14.0,
        esc(z_label)
    );
    out
}

/// The points of one pixel column of a polyline: the first, the lowest and the
/// highest, written in the order they came.
#[derive(Default)]
struct Column {
    x: Option<i64>,
    /// (index, px, py) of the first, the lowest-py and the highest-py point
    keep: Option<[(usize, f64, f64); 3]>,
    n: usize,
}

impl Column {
    fn add(&mut self, px: f64, py: f64, out: &mut String) {
        let c = px.floor() as i64;
        if self.x != Some(c) {
            self.flush(out);
            self.x = Some(c);
        }
        self.n += 1;
        let p = (self.n, px, py);
        match &mut self.keep {
            None => self.keep = Some([p, p, p]),
            Some(k) => {
                if py < k[1].2 {
                    k[1] = p;
                }
                if py > k[2].2 {
                    k[2] = p;
                }
            }
        }
    }

    fn flush(&mut self, out: &mut String) {
        if let Some(mut k) = self.keep.take() {
            k.sort_by_key(|p| p.0);
            let mut last = 0;
            for (i, px, py) in k {
                if i != last {
                    let _ = write!(out, "{px:.1},{py:.1} ");
                    last = i;
                }
            }
        }
        self.x = None;
    }
}

#[cfg(test)]
mod thinning_tests {
    use super::*;

    #[test]
    fn a_long_series_is_thinned_to_the_pixels_but_keeps_its_peak() {
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (t / 5000.0).sin()).collect();
        y[123_457] = 5.0; // a one-sample spike
        let svg = Chart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                label: "s".into(),
                x,
                y,
                color: "#000",
                dashed: false,
            }],
            bands: vec![],
        }
        .svg();
        let pys: Vec<f64> = svg
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .split_whitespace()
            .map(|p| p.split(',').nth(1).unwrap().parse().unwrap())
            .collect();
        assert!(pys.len() < 4000, "{} points", pys.len());
        // the spike is the top of the plot area: some point sits at the smallest py
        let top = pys.iter().copied().fold(f64::INFINITY, f64::min);
        let spikes = pys.iter().filter(|p| (**p - top).abs() < 0.05).count();
        assert_eq!(spikes, 1, "the one-sample spike survives, once");
    }
}

#[cfg(test)]
mod extreme_tests {
    use super::*;

    #[test]
    fn values_near_the_largest_double_still_give_a_bounded_chart() {
        let svg = Chart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                label: "s".into(),
                x: vec![-1.7e308, 1.7e308],
                y: vec![-1.7e308, 1.7e308],
                color: "#000",
                dashed: false,
            }],
            bands: vec![],
        }
        .svg();
        assert!(svg.len() < 100_000, "{} bytes", svg.len());
    }
}
