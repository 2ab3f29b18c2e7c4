//! Pictures of what a spline does: the curves with their control points
//! and samples, and the blending functions of a basis. Drawn as SVG;
//! PNG is the same SVG rasterised with resvg.

use std::fmt::Write as _;

use glam::{DVec2, DVec4, Vec4};

use crate::basis::{blend, Matrix4};

/// Curve colours, one per curve in turn.
const PALETTE: [&str; 8] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];

/// One curve to draw.
pub struct PlotCurve<'a> {
    /// The input points.
    pub control: &'a [DVec4],
    /// The samples, in order.
    pub samples: &'a [Vec4],
    /// A label for the legend, if any.
    pub label: Option<String>,
}

/// Bounds that keep the picture of a huge input small (10⁶ curves drew a
/// 501 MB SVG, and rasterising it aborted): at most this many curves ...
pub const MAX_CURVES: usize = 2_000;
/// ... this many points of all lines together ...
pub const MAX_LINE_POINTS: usize = 200_000;
/// ... and dots for samples and control points only up to this many.
pub const MAX_DOTS: usize = 20_000;

/// What a picture of `curves` leaves out to stay within the bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decimation {
    /// Every `curve_step`-th curve is drawn.
    pub curve_step: usize,
    /// The curves drawn.
    pub curves: usize,
    /// Every `point_step`-th point of a line is drawn, and its last.
    pub point_step: usize,
    /// Samples and control points are drawn as dots.
    pub dots: bool,
}

impl Decimation {
    /// The decimation `curves_svg` applies to `curves`.
    #[must_use]
    pub fn of(curves: &[PlotCurve]) -> Self {
        let curve_step = curves.len().div_ceil(MAX_CURVES).max(1);
        let drawn = curves.iter().step_by(curve_step);
        let points: usize = drawn.clone().map(|c| c.samples.len() + c.control.len()).sum();
        Decimation { curve_step, curves: drawn.count(), point_step: points.div_ceil(MAX_LINE_POINTS).max(1), dots: points <= MAX_DOTS }
    }

    /// Whether everything is drawn.
    #[must_use]
    pub fn is_complete(&self) -> bool {
        self.curve_step == 1 && self.point_step == 1 && self.dots
    }
}

/// Every `step`-th item and the last.
fn stepped<T: Copy>(v: &[T], step: usize) -> impl Iterator<Item = T> + '_ {
    let last = v.len().checked_sub(1).filter(|l| l % step != 0).map(|l| v[l]);
    v.iter().step_by(step).copied().chain(last)
}

/// 3-D points are drawn in an oblique projection (z recedes up and left);
/// 2-D points as they are.
fn project(p: DVec4) -> DVec2 {
    DVec2::new(p.x - 0.45 * p.z, p.y - 0.3 * p.z)
}

struct Frame {
    min: DVec2,
    scale: f64,
    height: f64,
    /// Left and bottom margins, centring the drawing in the frame.
    offset: DVec2,
}

impl Frame {
    fn fit(points: impl Iterator<Item = DVec2>, width: f64, height: f64, margin: f64) -> Self {
        let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in points {
            min = min.min(p);
            max = max.max(p);
        }
        if !min.is_finite() {
            (min, max) = (DVec2::ZERO, DVec2::ONE);
        }
        let span = (max - min).max(DVec2::splat(1e-9));
        let scale = ((width - 2.0 * margin) / span.x).min((height - 2.0 * margin) / span.y);
        let offset = DVec2::new(width - span.x * scale, height - span.y * scale) / 2.0;
        Frame { min, scale, height, offset }
    }

    /// Screen coordinates, y pointing up on the page.
    fn map(&self, p: DVec2) -> DVec2 {
        let q = (p - self.min) * self.scale;
        DVec2::new(self.offset.x + q.x, self.height - self.offset.y - q.y)
    }
}

fn svg_open(out: &mut String, width: f64, height: f64) {
    let _ = writeln!(out, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="DejaVu Sans, sans-serif">"#);
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
}

fn polyline(out: &mut String, pts: impl Iterator<Item = DVec2>, color: &str, width: f64, dash: Option<&str>) {
    let mut d = String::new();
    for p in pts {
        let _ = write!(d, "{:.2},{:.2} ", p.x, p.y);
    }
    let dash = dash.map(|d| format!(r#" stroke-dasharray="{d}""#)).unwrap_or_default();
    let _ = writeln!(out, r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="{width}"{dash}/>"#, d.trim_end());
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The curves, their control polygons and points, and their samples.
#[must_use]
pub fn curves_svg(curves: &[PlotCurve], title: &str) -> String {
    let labelled = curves.iter().any(|c| c.label.is_some());
    let (legend_width, h) = (if labelled { 340.0 } else { 0.0 }, 600.0);
    let w = 800.0 + legend_width;
    let all = curves.iter().flat_map(|c| c.control.iter().map(|p| project(*p)).chain(c.samples.iter().map(|p| project(p.as_dvec4()))));
    let f = Frame::fit(all, w - legend_width, h, 50.0);
    let mut out = String::new();
    svg_open(&mut out, w, h);
    let _ = writeln!(out, r#"<text x="{}" y="28" font-size="18" text-anchor="middle">{}</text>"#, w / 2.0, escape(title));
    // Huge inputs: every k-th curve, every m-th point, no dots (the frame
    // above still fits all of them).
    let d = Decimation::of(curves);
    for (i, c) in curves.iter().enumerate().step_by(d.curve_step) {
        let color = PALETTE[i % PALETTE.len()];
        polyline(&mut out, stepped(c.control, d.point_step).map(|p| f.map(project(p))), "#999999", 1.0, Some("4 3"));
        polyline(&mut out, stepped(c.samples, d.point_step).map(|p| f.map(project(p.as_dvec4()))), color, 2.0, None);
        if !d.dots {
            continue;
        }
        for p in c.samples {
            let q = f.map(project(p.as_dvec4()));
            let _ = writeln!(out, r#"<circle cx="{:.2}" cy="{:.2}" r="1.8" fill="{color}"/>"#, q.x, q.y);
        }
        for p in c.control {
            let q = f.map(project(*p));
            let _ = writeln!(out, r#"<circle cx="{:.2}" cy="{:.2}" r="4.5" fill="white" stroke="black" stroke-width="1.5"/>"#, q.x, q.y);
        }
    }
    legend(&mut out, curves.iter().enumerate().filter_map(|(i, c)| c.label.clone().map(|l| (l, PALETTE[i % PALETTE.len()]))), w);
    out.push_str("</svg>\n");
    out
}

fn legend(out: &mut String, entries: impl Iterator<Item = (String, &'static str)>, width: f64) {
    for (k, (label, color)) in entries.enumerate() {
        let y = 50.0 + 20.0 * k as f64;
        let x = width - 330.0;
        let _ = writeln!(out, r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{color}" stroke-width="3"/>"#, x + 24.0);
        let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="13">{}</text>"#, x + 30.0, y + 4.0, escape(&label));
    }
}

/// The four blending functions `T · M` over `t ∈ [0, 1]`, with axes,
/// labels and a legend. `names` label the four geometry rows.
#[must_use]
pub fn basis_svg(m: &Matrix4, names: [&str; 4], title: &str) -> String {
    let (w, h) = (800.0, 500.0);
    let steps = 200;
    let curves: Vec<Vec<DVec2>> = (0..4)
        .map(|k| (0..=steps).map(|i| {
            let t = i as f64 / steps as f64;
            DVec2::new(t, blend(m, t)[k])
        }).collect())
        .collect();
    let lo = curves.iter().flatten().map(|p| p.y).fold(0.0, f64::min);
    let hi = curves.iter().flatten().map(|p| p.y).fold(1.0, f64::max);
    let (left, right, top, bottom) = (70.0, 340.0, 50.0, 50.0);
    let sx = |t: f64| left + t * (w - left - right);
    let sy = |v: f64| top + (hi - v) / (hi - lo) * (h - top - bottom);
    let mut out = String::new();
    svg_open(&mut out, w, h);
    let _ = writeln!(out, r#"<text x="{}" y="28" font-size="18" text-anchor="middle">{}</text>"#, (w - right + left) / 2.0, escape(title));
    // Axes with ticks.
    let _ = writeln!(out, r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="black"/>"#, sx(0.0), sy(0.0), sx(1.0), sy(0.0));
    let _ = writeln!(out, r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="black"/>"#, sx(0.0), sy(lo), sx(0.0), sy(hi));
    for i in 0..=4 {
        let t = i as f64 / 4.0;
        let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{t}</text>"#, sx(t), h - bottom + 18.0);
    }
    let ticks = 5;
    for i in 0..=ticks {
        let v = lo + (hi - lo) * i as f64 / ticks as f64;
        let _ = writeln!(out, r##"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="#dddddd"/>"##, sx(0.0), sx(1.0), y = sy(v));
        let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="12" text-anchor="end">{v:.2}</text>"#, sx(0.0) - 6.0, sy(v) + 4.0);
    }
    let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="14" text-anchor="middle">t</text>"#, sx(0.5), h - 10.0);
    let _ = writeln!(out, r#"<text x="18" y="{}" font-size="14" transform="rotate(-90 18 {})" text-anchor="middle">weight</text>"#, sy((lo + hi) / 2.0), sy((lo + hi) / 2.0));
    for (k, c) in curves.iter().enumerate() {
        polyline(&mut out, c.iter().map(|p| DVec2::new(sx(p.x), sy(p.y))), PALETTE[k], 2.5, None);
    }
    legend(&mut out, names.iter().enumerate().map(|(k, n)| (n.to_string(), PALETTE[k])), w + 10.0);
    out.push_str("</svg>\n");
    out
}

/// Rasterises an SVG to PNG bytes (text uses the system's fonts).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, String> {
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| e.to_string())?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("empty picture")?;
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stepped_keeps_the_last_point() {
        let v = [0, 1, 2, 3, 4, 5, 6];
        assert_eq!(stepped(&v, 1).collect::<Vec<_>>(), v);
        assert_eq!(stepped(&v, 3).collect::<Vec<_>>(), [0, 3, 6]);
        assert_eq!(stepped(&v, 4).collect::<Vec<_>>(), [0, 4, 6]);
        assert_eq!(stepped::<i32>(&[], 4).count(), 0);
    }

    /// Regression (issue 10): 10⁶ curves drew a 501 MB SVG.
    #[test]
    fn huge_inputs_are_decimated_to_a_bounded_picture() {
        let control = [DVec4::ZERO, DVec4::ONE];
        let samples: Vec<Vec4> = (0..9).map(|i| Vec4::splat(i as f32 / 8.0)).collect();
        let many: Vec<PlotCurve> = (0..100_000).map(|_| PlotCurve { control: &control, samples: &samples, label: None }).collect();
        let d = Decimation::of(&many);
        assert_eq!(d, Decimation { curve_step: 50, curves: 2000, point_step: 1, dots: false });
        let svg = curves_svg(&many, "many");
        assert!(svg.len() < 8 << 20, "{} bytes", svg.len());
        assert_eq!(svg.matches("<polyline").count(), 4000);
        assert!(!svg.contains("<circle"));
        let long: Vec<Vec4> = (0..1_000_001).map(|i| Vec4::splat(i as f32)).collect();
        let one = [PlotCurve { control: &control, samples: &long, label: None }];
        assert_eq!(Decimation::of(&one).point_step, 6);
        assert!(curves_svg(&one, "long").len() < 8 << 20);
        let few = [PlotCurve { control: &control, samples: &samples, label: None }];
        assert!(Decimation::of(&few).is_complete());
    }
}
