//! Pictures of what a spline does: the curves with their control points
//! and samples, and the blending functions of a basis. Drawn as SVG;
//! PNG is the same SVG rasterised with resvg.
//!
//! Both have a frame with ticks at round numbers (steps of 1, 2 or 5 ·
//! 10^k, [`Ticks`]), margins sized from the labels they hold, and a legend
//! right of the frame that wraps long labels; text widths are estimated
//! from the font's advances ([`text_width`]), so nothing is clipped. The
//! curves are drawn with equal scales in x and y.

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
    /// A ribbon along the samples ([`crate::mesh::Mesh::Ribbon`]'s
    /// vertices, two a sample), drawn filled under them; empty for none.
    pub ribbon: &'a [crate::mesh::Vertex],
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
        let curve_step = Self::curve_step(curves.len());
        let drawn = curves.iter().step_by(curve_step);
        let points: usize = drawn.clone().map(|c| c.samples.len() + c.control.len()).sum();
        Self::of_counts(curve_step, drawn.count(), points)
    }

    /// [`Decimation::of`] from counts: every `curve_step`-th curve drawn,
    /// `curves` of them with `points` samples and control points together.
    #[must_use]
    pub fn of_counts(curve_step: usize, curves: usize, points: usize) -> Self {
        Decimation { curve_step, curves, point_step: points.div_ceil(MAX_LINE_POINTS).max(1), dots: points <= MAX_DOTS }
    }

    /// About the bytes that [`curves_svg`] and [`svg_to_png`] take for the
    /// curves drawn, `points` samples and control points (as counted for
    /// the decimation), the most of them in one line `longest`; with
    /// `ribbons` each curve's samples make a second, filled path.
    #[must_use]
    pub fn picture_bytes(&self, points: usize, longest: usize, ribbons: bool) -> u64 {
        // Measured with resvg 0.45 under address-space limits: the text and
        // the tree cost little a point, but a path is stroked or filled
        // whole, one at a time (a line of 100000 points needed about 60 MiB,
        // its edge list alone 40), and a dot is an element of its own
        // (18000 took 22 MB).
        const LINE_POINT: u64 = 32;
        const PATH_POINT: u64 = 768;
        const DOT: u64 = 1536;
        let paths = if ribbons { 2 } else { 1 };
        let lines = (points.div_ceil(self.point_step) + 2 * self.curves) as u64;
        let dots = if self.dots { points as u64 } else { 0 };
        paths * lines * LINE_POINT + longest.div_ceil(self.point_step) as u64 * PATH_POINT + dots * DOT
    }

    /// Every how-manyth of `curves` curves is drawn (the first among them):
    /// known from their count alone, so that a caller may build only those.
    #[must_use]
    pub fn curve_step(curves: usize) -> usize {
        curves.div_ceil(MAX_CURVES).max(1)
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

/// A tick step `mantissa · 10^exponent` with `mantissa` 1, 2 or 5 (the
/// "nice numbers" of axis labelling).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// 1, 2 or 5.
    pub mantissa: i64,
    /// The power of ten.
    pub exponent: i32,
}

/// `n · 10^k`, correctly rounded (decimal text parsed: no float noise
/// from multiplying by an inexact power of ten).
fn decimal(n: i64, k: i32) -> f64 {
    format!("{n}e{k}").parse().unwrap_or(f64::NAN)
}

impl Step {
    /// Its value.
    #[must_use]
    pub fn value(self) -> f64 {
        decimal(self.mantissa, self.exponent)
    }

    /// The next larger nice step: 1 → 2 → 5 → 10.
    fn next(self) -> Step {
        match self.mantissa {
            1 => Step { mantissa: 2, ..self },
            2 => Step { mantissa: 5, ..self },
            _ => Step { mantissa: 1, exponent: self.exponent + 1 },
        }
    }

    /// The smallest nice step of at least `raw` (finite, positive).
    fn at_least(raw: f64) -> Step {
        let mut s = Step { mantissa: 1, exponent: raw.log10().floor() as i32 - 1 };
        while s.value() < raw {
            s = s.next();
        }
        s
    }
}

/// The ticks of one axis: round values `n · step` that cover a range, and
/// their labels with the same number of decimals.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticks {
    /// The tick values, increasing; the first is at most the range's
    /// start and the last at least its end.
    pub values: Vec<f64>,
    /// One label per value, for the axis's scale (see `power`).
    pub labels: Vec<String>,
    /// The distance between ticks.
    pub step: Step,
    /// Labels show `value / 10^power`, so that tiny or huge values do not
    /// need a dozen digits (0: labels are the values).
    pub power: i32,
}

/// A range that ticks can cover: finite, increasing, and not empty (a
/// single value `v` becomes `v ± |v|/10`, or `±1` around 0).
fn widened(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() && (hi - lo).is_finite() { (lo.min(hi), lo.max(hi)) } else { (0.0, 1.0) };
    if hi - lo > lo.abs().max(hi.abs()) * 1e-9 {
        return (lo, hi);
    }
    let mid = (lo + hi) / 2.0;
    let half = if mid == 0.0 { 1.0 } else { mid.abs() / 10.0 };
    (mid - half, mid + half)
}

impl Ticks {
    /// The ticks of the roundest step that covers `[lo, hi]` with at most
    /// `max_intervals` steps (at least 2: a range around 0 needs two). A
    /// degenerate range (`lo == hi`)
    /// is widened around its value; a non-finite one becomes `[0, 1]`.
    #[must_use]
    pub fn covering(lo: f64, hi: f64, max_intervals: usize) -> Ticks {
        let (lo, hi) = widened(lo, hi);
        let max = max_intervals.max(2);
        let mut step = Step::at_least((hi - lo) / max as f64);
        loop {
            let t = Ticks::with_step(lo, hi, step);
            if t.values.len() - 1 <= max {
                return t;
            }
            step = step.next();
        }
    }

    /// The multiples of `step` from the last at or below `lo` to the first
    /// at or above `hi`.
    fn with_step(lo: f64, hi: f64, step: Step) -> Ticks {
        let (lo, hi) = widened(lo, hi);
        let at = |n: i64| decimal(n * step.mantissa, step.exponent);
        let mut first = (lo / step.value()).floor() as i64;
        while at(first) > lo {
            first -= 1;
        }
        while at(first + 1) <= lo {
            first += 1;
        }
        let mut last = (hi / step.value()).ceil() as i64;
        while at(last) < hi {
            last += 1;
        }
        while at(last - 1) >= hi {
            last -= 1;
        }
        let values: Vec<f64> = (first..=last).map(at).collect();
        // Labels scaled by 10^power where the values are tiny or huge.
        let big = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut e = if big > 0.0 { big.log10().floor() as i32 } else { 0 };
        if decimal(1, e + 1) <= big {
            e += 1;
        } else if decimal(1, e) > big {
            e -= 1;
        }
        let power = if !(-3..6).contains(&e) { e } else { 0 };
        let decimals = (power - step.exponent).max(0) as usize;
        let labels = (first..=last)
            .map(|n| {
                let v = decimal(n * step.mantissa, step.exponent - power);
                format!("{v:.decimals$}").replace('-', "−")
            })
            .collect();
        Ticks { values, labels, step, power }
    }

    /// The scale to print after the axis's name (`×10⁻⁵`), if any.
    fn power_label(&self) -> Option<String> {
        (self.power != 0).then(|| {
            let sup: String = self.power.to_string().chars().map(|c| match c {
                '-' => '⁻',
                d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d.to_digit(10).unwrap_or(0) as usize],
            }).collect();
            format!("×10{sup}")
        })
    }
}

/// Advance widths of DejaVu Sans (the font the pictures ask for, and the
/// one the tests measure), in em, for printable ASCII from `' '`.
const ADVANCE: [u16; 95] = [
    651, 821, 942, 1716, 1303, 1946, 1597, 563, 799, 799, 1024, 1716, 651, 739, 651, 690, // ' ' … '/'
    1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 690, 690, 1716, 1716, 1716, 1087, // '0' … '?'
    2048, 1401, 1405, 1430, 1577, 1294, 1178, 1587, 1540, 604, 604, 1343, 1141, 1767, 1532, 1612, // '@' … 'O'
    1235, 1612, 1423, 1300, 1251, 1499, 1401, 2025, 1403, 1251, 1403, 799, 690, 799, 1716, 1024, // 'P' … '_'
    1024, 1255, 1300, 1126, 1300, 1260, 721, 1300, 1298, 569, 569, 1186, 569, 1995, 1298, 1253, // '`' … 'o'
    1300, 1300, 842, 1067, 803, 1298, 1212, 1675, 1212, 1212, 1075, 1303, 690, 1303, 1716, // 'p' … '~'
];

/// The width of `text` at `size` px, from DejaVu Sans's advances and 5 %
/// more, so that another sans-serif font still fits; characters outside
/// the table count as a full em.
#[must_use]
pub fn text_width(text: &str, size: f64) -> f64 {
    let em: u32 = text
        .chars()
        .map(|c| match c {
            ' '..='~' => u32::from(ADVANCE[c as usize - 32]),
            '–' | '′' => 1024,
            '−' | '×' | '≤' | '≥' | '±' => 1716,
            '·' => 651,
            '⁰'..='⁹' | '¹' | '²' | '³' | '⁻' => 821,
            _ => 2048,
        })
        .sum();
    f64::from(em) / 2048.0 * size * 1.05
}

/// A rectangle on the page, y down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl Rect {
    /// Whether `other` lies inside (edges included).
    #[must_use]
    pub fn contains(&self, other: &Rect) -> bool {
        other.x >= self.x && other.y >= self.y && other.x + other.w <= self.x + self.w && other.y + other.h <= self.y + self.h
    }
}

const TITLE_SIZE: f64 = 18.0;
const TICK_SIZE: f64 = 12.0;
const AXIS_SIZE: f64 = 14.0;
const LEGEND_SIZE: f64 = 13.0;
/// Space around everything, at the canvas's edges.
const PAD: f64 = 14.0;
const TICK_LEN: f64 = 5.0;
/// A legend label wraps at this width (at ", " where it can).
const LEGEND_TEXT_MAX: f64 = 380.0;
const LEGEND_LINE: f64 = 17.0;
const LEGEND_SWATCH: f64 = 24.0;
const LEGEND_INSET: f64 = 10.0;

/// One legend entry: its lines and colour.
struct Entry {
    lines: Vec<String>,
    color: &'static str,
}

/// `label` broken into lines of at most `max` px: after a ", " outside
/// brackets where it can, inside them where it must, and a part that is
/// still too long cut with "…".
fn wrap(label: &str, max: f64, size: f64) -> Vec<String> {
    // The pieces after each top-level ", ".
    let mut pieces: Vec<String> = vec![String::new()];
    let mut depth = 0i32;
    let mut chars = label.chars().peekable();
    while let Some(c) = chars.next() {
        let piece = pieces.last_mut().expect("one piece at least");
        piece.push(c);
        match c {
            '[' | '{' | '(' => depth += 1,
            ']' | '}' | ')' => depth -= 1,
            ',' if depth <= 0 && chars.peek() == Some(&' ') => {
                piece.push(chars.next().unwrap_or(' '));
                pieces.push(String::new());
            }
            _ => {}
        }
    }
    // A piece too wide alone splits at its inner ", ".
    let pieces: Vec<String> = pieces
        .into_iter()
        .flat_map(|p| if text_width(p.trim_end(), size) <= max { vec![p] } else { p.split_inclusive(", ").map(str::to_string).collect() })
        .collect();
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for piece in pieces {
        let candidate = format!("{line}{piece}");
        if line.is_empty() || text_width(candidate.trim_end(), size) <= max {
            line = candidate;
        } else {
            lines.push(std::mem::take(&mut line).trim_end().to_string());
            line = piece;
        }
    }
    lines.push(line.trim_end().to_string());
    lines
        .into_iter()
        .map(|l| {
            if text_width(&l, size) <= max {
                return l;
            }
            let mut cut = l;
            while !cut.is_empty() && text_width(&format!("{cut}…"), size) > max {
                cut.pop();
            }
            format!("{cut}…")
        })
        .collect()
}

/// The legend's entries and the size of its box.
struct Legend {
    entries: Vec<Entry>,
    w: f64,
    h: f64,
}

impl Legend {
    fn new(entries: impl Iterator<Item = (String, &'static str)>) -> Option<Legend> {
        let entries: Vec<Entry> = entries.map(|(label, color)| Entry { lines: wrap(&label, LEGEND_TEXT_MAX, LEGEND_SIZE), color }).collect();
        if entries.is_empty() {
            return None;
        }
        let text = entries.iter().flat_map(|e| &e.lines).map(|l| text_width(l, LEGEND_SIZE)).fold(0.0, f64::max);
        let lines = entries.iter().map(|e| e.lines.len()).sum::<usize>() as f64;
        let gaps = (entries.len() - 1) as f64 * 4.0;
        Some(Legend { entries, w: 2.0 * LEGEND_INSET + LEGEND_SWATCH + 8.0 + text, h: 2.0 * LEGEND_INSET - 4.0 + lines * LEGEND_LINE + gaps })
    }

    fn draw(&self, out: &mut String, at: Rect) {
        let _ = writeln!(out, r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="white" fill-opacity="0.9" stroke="#bbbbbb"/>"##, at.x, at.y, at.w, at.h);
        let mut y = at.y + LEGEND_INSET;
        let x = at.x + LEGEND_INSET;
        for e in &self.entries {
            let mid = y + LEGEND_LINE / 2.0 - 2.0;
            let _ = writeln!(out, r#"<line x1="{x:.1}" y1="{mid:.1}" x2="{:.1}" y2="{mid:.1}" stroke="{}" stroke-width="3"/>"#, x + LEGEND_SWATCH, e.color);
            for line in &e.lines {
                let _ = writeln!(out, r#"<text x="{:.1}" y="{:.1}" font-size="{LEGEND_SIZE}">{}</text>"#, x + LEGEND_SWATCH + 8.0, y + LEGEND_LINE - 5.0, escape(line));
                y += LEGEND_LINE;
            }
            y += 4.0;
        }
    }
}

/// Where everything goes: the canvas, the frame the data fills, the
/// legend's box and the title's centre.
#[derive(Debug, Clone, PartialEq)]
struct Layout {
    /// The whole picture, at (0, 0).
    pub canvas: Rect,
    /// The data's frame (the axes run along its left and bottom edges).
    pub frame: Rect,
    /// The legend's box, right of the frame, if there is a legend.
    pub legend: Option<Rect>,
    /// The x and y ranges the frame shows.
    pub range: (DVec2, DVec2),
    /// The ticks along x and y.
    pub ticks: (Ticks, Ticks),
    title: (f64, f64),
}

impl Layout {
    /// Margins from the labels' sizes around a `frame_w` × `frame_h`
    /// frame, the legend right of it, the canvas widened for the title.
    fn around(frame_w: f64, frame_h: f64, range: (DVec2, DVec2), ticks: (Ticks, Ticks), legend: Option<&Legend>, title: &str) -> Layout {
        let shown = |t: &Ticks, lo: f64, hi: f64| t.values.iter().zip(&t.labels).filter(|(v, _)| **v >= lo && **v <= hi).map(|(_, l)| text_width(l, TICK_SIZE)).fold(0.0, f64::max);
        let y_labels = shown(&ticks.1, range.0.y, range.1.y);
        let x_labels = shown(&ticks.0, range.0.x, range.1.x);
        let top = if title.is_empty() { PAD + TICK_SIZE / 2.0 } else { PAD + TITLE_SIZE + 14.0 };
        let left = PAD + AXIS_SIZE + 8.0 + y_labels + 4.0 + TICK_LEN;
        let bottom = TICK_LEN + 4.0 + TICK_SIZE + 8.0 + AXIS_SIZE + PAD;
        // The last x label is centred on the frame's right edge.
        let mut right = PAD.max(x_labels / 2.0 + 4.0);
        let legend_rect = legend.map(|l| Rect { x: left + frame_w + 18.0, y: top, w: l.w, h: l.h });
        if let Some(l) = &legend_rect {
            right = right.max(18.0 + l.w + PAD);
        }
        let mut w = left + frame_w + right;
        let h = (top + frame_h + bottom).max(legend_rect.map_or(0.0, |l| l.y + l.h + PAD));
        // A title wider than the picture widens it, on the right.
        let title_w = text_width(title, TITLE_SIZE) + 2.0 * PAD;
        w = w.max(title_w);
        let frame = Rect { x: left, y: top, w: frame_w, h: frame_h };
        // Centred over the frame where it fits there, else on the canvas.
        let centre = (left + frame_w / 2.0).clamp(title_w / 2.0, w - title_w / 2.0);
        Layout { canvas: Rect { x: 0.0, y: 0.0, w, h }, frame, legend: legend_rect, range, ticks, title: (centre, PAD + TITLE_SIZE) }
    }

    /// Page coordinates of a data point.
    fn map(&self, p: DVec2) -> DVec2 {
        let (lo, hi) = self.range;
        let f = &self.frame;
        DVec2::new(f.x + (p.x - lo.x) / (hi.x - lo.x) * f.w, f.y + f.h - (p.y - lo.y) / (hi.y - lo.y) * f.h)
    }

    /// The canvas, title, grid, frame, ticks and axis names.
    fn draw_axes(&self, out: &mut String, title: &str, names: (&str, &str)) {
        svg_open(out, self.canvas.w, self.canvas.h);
        if !title.is_empty() {
            let _ = writeln!(out, r#"<text x="{:.1}" y="{:.1}" font-size="{TITLE_SIZE}" text-anchor="middle">{}</text>"#, self.title.0, self.title.1, escape(title));
        }
        let (lo, hi) = self.range;
        let f = self.frame;
        let inside = |t: &Ticks, a: f64, b: f64| t.values.iter().copied().zip(t.labels.clone()).filter(move |(v, _)| *v >= a && *v <= b).collect::<Vec<_>>();
        let (xs, ys) = (inside(&self.ticks.0, lo.x, hi.x), inside(&self.ticks.1, lo.y, hi.y));
        let mut grid = String::new();
        let mut marks = String::new();
        for (v, _) in &xs {
            let x = self.map(DVec2::new(*v, lo.y)).x;
            let _ = write!(grid, "M{x:.2} {:.2}V{:.2}", f.y, f.y + f.h);
            let _ = write!(marks, "M{x:.2} {:.2}v{TICK_LEN}", f.y + f.h);
        }
        for (v, _) in &ys {
            let y = self.map(DVec2::new(lo.x, *v)).y;
            let _ = write!(grid, "M{:.2} {y:.2}H{:.2}", f.x, f.x + f.w);
            let _ = write!(marks, "M{:.2} {y:.2}h{}", f.x, -TICK_LEN);
        }
        let _ = writeln!(out, r##"<path d="{grid}" stroke="#e4e4e4" fill="none"/>"##);
        // The zero lines, where they are inside, a little darker.
        if lo.x < 0.0 && hi.x > 0.0 {
            let x = self.map(DVec2::ZERO).x;
            let _ = writeln!(out, r##"<line x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{:.2}" stroke="#b0b0b0"/>"##, f.y, f.y + f.h);
        }
        if lo.y < 0.0 && hi.y > 0.0 {
            let y = self.map(DVec2::ZERO).y;
            let _ = writeln!(out, r##"<line x1="{:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#b0b0b0"/>"##, f.x, f.x + f.w);
        }
        let _ = writeln!(out, r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="none" stroke="#555555"/>"##, f.x, f.y, f.w, f.h);
        let _ = writeln!(out, r##"<path d="{marks}" stroke="#555555" fill="none"/>"##);
        for (v, l) in &xs {
            let x = self.map(DVec2::new(*v, lo.y)).x;
            let _ = writeln!(out, r##"<text x="{x:.2}" y="{:.2}" font-size="{TICK_SIZE}" text-anchor="middle" fill="#333333">{l}</text>"##, f.y + f.h + TICK_LEN + 4.0 + TICK_SIZE);
        }
        for (v, l) in &ys {
            let y = self.map(DVec2::new(lo.x, *v)).y;
            let _ = writeln!(out, r##"<text x="{:.2}" y="{:.2}" font-size="{TICK_SIZE}" text-anchor="end" fill="#333333">{l}</text>"##, f.x - TICK_LEN - 4.0, y + TICK_SIZE * 0.35);
        }
        let name = |n: &str, t: &Ticks| escape(&t.power_label().map_or(n.to_string(), |p| format!("{n}  {p}")));
        let _ = writeln!(out, r#"<text x="{:.2}" y="{:.2}" font-size="{AXIS_SIZE}" text-anchor="middle">{}</text>"#, f.x + f.w / 2.0, self.canvas.h - PAD - 3.0, name(names.0, &self.ticks.0));
        let (ax, ay) = (PAD + AXIS_SIZE - 2.0, f.y + f.h / 2.0);
        let _ = writeln!(out, r#"<text x="{ax:.2}" y="{ay:.2}" font-size="{AXIS_SIZE}" transform="rotate(-90 {ax:.2} {ay:.2})" text-anchor="middle">{}</text>"#, name(names.1, &self.ticks.1));
    }
}

/// The largest frame of the curves' pictures, and the smallest (a flat
/// or thin input still gets a frame that its ticks fit in).
const CURVES_FRAME: DVec2 = DVec2::new(720.0, 480.0);
const CURVES_FRAME_MIN: DVec2 = DVec2::new(280.0, 200.0);

/// The largest coordinate a curves' picture frames: an eighth of f64's
/// largest, so that the range with its room and its width stay finite.
const MAX_SHOWN: f64 = f64::MAX / 8.0;

/// The least room around the data of a curves' picture: a range of
/// 2·10⁻³⁰⁰ still has a finite scale (720 px over it) and round ticks.
const MIN_PAD: f64 = 1e-300;

/// The layout of a picture of points: equal scales in x and y (circles
/// stay round), the data's bounds and 4 % more in the frame, ticks on
/// round numbers along both axes.
fn curves_layout(points: impl Iterator<Item = DVec2>, legend: Option<&Legend>, title: &str) -> Layout {
    let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    // Within ±MAX_SHOWN, so that the padded range and its width stay
    // finite (points beyond lie outside the frame).
    for p in points.filter(|p| p.is_finite()) {
        let p = p.clamp(DVec2::splat(-MAX_SHOWN), DVec2::splat(MAX_SHOWN));
        min = min.min(p);
        max = max.max(p);
    }
    if !min.is_finite() {
        (min, max) = (DVec2::ZERO, DVec2::ONE);
    }
    // Widened to a range with room around the data (a single point too).
    let span = (max - min).max_element();
    let far = min.abs().max(max.abs()).max_element();
    // At least MIN_PAD: coordinates near 10⁻³⁰⁸ gave a range whose
    // reciprocal, the scale, overflowed, and the ticks' search never ended.
    let pad = (if span > 0.0 { 0.04 * span } else if far > 0.0 { far / 10.0 } else { 1.0 }).max(MIN_PAD);
    let (mut lo, mut hi) = (min - pad, max + pad);
    let scale = (CURVES_FRAME / (hi - lo)).min_element();
    let size = ((hi - lo) * scale).max(CURVES_FRAME_MIN);
    let grow = (size / scale - (hi - lo)) / 2.0;
    (lo, hi) = (lo - grow, hi + grow);
    // As many ticks as the labels leave room for (a tick per 60 px or
    // more along x, where the labels are wider, 40 px along y).
    let ticks_along = |lo: f64, hi: f64, px: f64, per: f64| Ticks::covering(lo, hi, ((px / per) as usize).max(3));
    let mut per_x = 60.0;
    let mut tx = ticks_along(lo.x, hi.x, size.x, per_x);
    let too_wide = |t: &Ticks| t.labels.iter().map(|l| text_width(l, TICK_SIZE) + 16.0).fold(0.0, f64::max) > size.x * t.step.value() / (hi.x - lo.x);
    while too_wide(&tx) {
        if size.x / per_x >= 4.0 {
            per_x *= 1.5;
            tx = ticks_along(lo.x, hi.x, size.x, per_x);
        } else if tx.values.len() > 3 {
            // Past the 3 intervals `ticks_along` keeps: fewer, down to 2
            // (long labels on a narrow frame looped here for ever).
            tx = Ticks::covering(lo.x, hi.x, tx.values.len() - 2);
        } else {
            break;
        }
    }
    let ticks = (tx, ticks_along(lo.y, hi.y, size.y, 40.0));
    Layout::around(size.x, size.y, (lo, hi), ticks, legend, title)
}

fn svg_open(out: &mut String, width: f64, height: f64) {
    let (width, height) = (width.ceil(), height.ceil());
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

/// A ribbon's vertices (pairs across the strip) as one filled path of a
/// quad per pair of cross-sections (every `step`-th, and the last), so that
/// a strip that twists in the projection still covers what it covers.
fn ribbon_path(out: &mut String, v: &[DVec4], step: usize, f: &impl Fn(DVec4) -> DVec2, color: &str) {
    let pairs: Vec<(DVec2, DVec2)> = stepped(&v.chunks_exact(2).map(|p| (p[0], p[1])).collect::<Vec<_>>(), step).map(|(a, b)| (f(a), f(b))).collect();
    if pairs.len() < 2 {
        return;
    }
    let mut d = String::new();
    for w in pairs.windows(2) {
        let ((a, b), (c, e)) = (w[0], w[1]);
        let _ = write!(d, "M{:.2},{:.2}L{:.2},{:.2}L{:.2},{:.2}L{:.2},{:.2}Z", a.x, a.y, b.x, b.y, e.x, e.y, c.x, c.y);
    }
    let _ = writeln!(out, r#"<path d="{d}" fill="{color}" fill-opacity="0.3" stroke="none"/>"#);
}

/// Text as SVG's XML holds it: markup characters escaped, and control
/// characters, which XML 1.0 does not allow at all (a title with one made
/// a file no viewer opens), as U+FFFD.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 => out.push('\u{fffd}'),
            c => out.push(c),
        }
    }
    out
}

/// The curves, their control polygons and points, and their samples, on
/// axes of equal scale with ticks at round numbers. 3-D points are drawn
/// in an oblique projection, and the axes say so.
#[must_use]
pub fn curves_svg(curves: &[PlotCurve], title: &str) -> String {
    let legend = Legend::new(curves.iter().enumerate().filter_map(|(i, c)| c.label.clone().map(|l| (l, PALETTE[i % PALETTE.len()]))));
    let ribbon = |c: &PlotCurve| c.ribbon.iter().map(|v| glam::Vec3::from(v.position).as_dvec3().extend(0.0)).collect::<Vec<_>>();
    let all = || curves.iter().flat_map(|c| c.control.iter().copied().chain(c.samples.iter().map(|p| p.as_dvec4())).chain(ribbon(c)));
    let layout = curves_layout(all().map(project), legend.as_ref(), title);
    let names = if all().any(|p| p.z != 0.0) { ("x − 0.45 z", "y − 0.3 z") } else { ("x", "y") };
    let mut out = String::new();
    layout.draw_axes(&mut out, title, names);
    let f = |p: DVec4| layout.map(project(p));
    // Huge inputs: every k-th curve, every m-th point, no dots (the frame
    // above still fits all of them).
    let d = Decimation::of(curves);
    for (i, c) in curves.iter().enumerate().step_by(d.curve_step) {
        let color = PALETTE[i % PALETTE.len()];
        ribbon_path(&mut out, &ribbon(c), d.point_step, &f, color);
        polyline(&mut out, stepped(c.control, d.point_step).map(f), "#999999", 1.0, Some("4 3"));
        polyline(&mut out, stepped(c.samples, d.point_step).map(|p| f(p.as_dvec4())), color, 2.0, None);
        if !d.dots {
            continue;
        }
        for p in c.samples {
            let q = f(p.as_dvec4());
            let _ = writeln!(out, r#"<circle cx="{:.2}" cy="{:.2}" r="1.8" fill="{color}"/>"#, q.x, q.y);
        }
        for p in c.control {
            let q = f(*p);
            let _ = writeln!(out, r#"<circle cx="{:.2}" cy="{:.2}" r="4.5" fill="white" stroke="black" stroke-width="1.5"/>"#, q.x, q.y);
        }
    }
    if let (Some(l), Some(at)) = (&legend, layout.legend) {
        l.draw(&mut out, at);
    }
    out.push_str("</svg>\n");
    out
}

/// The frame of the blending functions' pictures.
const BASIS_FRAME: DVec2 = DVec2::new(520.0, 380.0);

/// The layout of a blending-function picture: `t ∈ [0, 1]` along x, the
/// weights' range widened to round ticks along y.
fn basis_layout(lo: f64, hi: f64, legend: Option<&Legend>, title: &str) -> Layout {
    let tx = Ticks::covering(0.0, 1.0, 5);
    let ty = Ticks::covering(lo, hi, 8);
    let range = (DVec2::new(0.0, ty.values[0]), DVec2::new(1.0, ty.values[ty.values.len() - 1]));
    Layout::around(BASIS_FRAME.x, BASIS_FRAME.y, range, (tx, ty), legend, title)
}

/// The four blending functions `T · M` over `t ∈ [0, 1]`, with axes,
/// labels and a legend. `names` label the four geometry rows.
#[must_use]
pub fn basis_svg(m: &Matrix4, names: [&str; 4], title: &str) -> String {
    let steps = 200;
    let curves: Vec<Vec<DVec2>> = (0..4)
        .map(|k| (0..=steps).map(|i| {
            let t = i as f64 / steps as f64;
            DVec2::new(t, blend(m, t)[k])
        }).collect())
        .collect();
    let lo = curves.iter().flatten().map(|p| p.y).fold(0.0, f64::min);
    let hi = curves.iter().flatten().map(|p| p.y).fold(1.0, f64::max);
    let legend = Legend::new(names.iter().enumerate().map(|(k, n)| (n.to_string(), PALETTE[k])));
    let layout = basis_layout(lo, hi, legend.as_ref(), title);
    let mut out = String::new();
    layout.draw_axes(&mut out, title, ("t", "weight"));
    for (k, c) in curves.iter().enumerate() {
        polyline(&mut out, c.iter().map(|p| layout.map(*p)), PALETTE[k], 2.5, None);
    }
    if let (Some(l), Some(at)) = (&legend, layout.legend) {
        l.draw(&mut out, at);
    }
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

    /// Checks what every tick set must be: a 1, 2 or 5 step, values that
    /// are the step's multiples (as decimals, no float noise), the range
    /// covered, at most `max` intervals, one number of decimals.
    fn check(lo: f64, hi: f64, max: usize) -> Ticks {
        let t = Ticks::covering(lo, hi, max);
        assert!([1, 2, 5].contains(&t.step.mantissa), "[{lo}, {hi}]: step {:?}", t.step);
        assert!(t.values.len() >= 2 && t.values.len() - 1 <= max.max(2), "[{lo}, {hi}]: {:?}", t.values);
        let (a, b) = widened(lo, hi);
        assert!(t.values[0] <= a.min(lo) && *t.values.last().unwrap() >= b.max(hi), "[{lo}, {hi}] not covered by {:?}", t.values);
        for (i, v) in t.values.iter().enumerate() {
            let n = (v / t.step.value()).round() as i64;
            assert_eq!(*v, decimal(n * t.step.mantissa, t.step.exponent), "[{lo}, {hi}]: tick {i}");
            if i > 0 {
                assert!((v - t.values[i - 1] - t.step.value()).abs() <= 1e-9 * t.step.value(), "[{lo}, {hi}]: uneven {:?}", t.values);
            }
        }
        let decimals = |l: &str| l.split('.').nth(1).map_or(0, str::len);
        assert!(t.labels.iter().all(|l| decimals(l) == decimals(&t.labels[0]) && l.len() <= 8), "[{lo}, {hi}]: {:?}", t.labels);
        t
    }

    #[test]
    fn ticks_are_round_numbers_that_cover_the_range() {
        let t = check(0.0, 1.0, 5);
        assert_eq!(t.labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(t.values, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        // The basis picture's old axis had 0.79, 0.57, 0.36 here.
        let t = check(-0.37, 0.79, 6);
        assert_eq!(t.labels, ["−0.4", "−0.2", "0.0", "0.2", "0.4", "0.6", "0.8"]);
        let t = check(0.0, 1234.0, 8);
        assert_eq!(t.step, Step { mantissa: 2, exponent: 2 });
        assert_eq!(t.labels, ["0", "200", "400", "600", "800", "1000", "1200", "1400"]);
        assert_eq!(check(0.0, 1234.0, 4).labels, ["0", "500", "1000", "1500"]);
        // Tiny values: labels in units of 10⁻⁵, said after the axis's name.
        let t = check(1e-5, 3e-5, 4);
        assert_eq!((t.step, t.power), (Step { mantissa: 5, exponent: -6 }, -5));
        assert_eq!(t.labels, ["1.0", "1.5", "2.0", "2.5", "3.0"]);
        assert_eq!(t.power_label().as_deref(), Some("×10⁻⁵"));
        let t = check(0.0, 2.5e7, 5);
        assert_eq!(t.labels, ["0.0", "0.5", "1.0", "1.5", "2.0", "2.5"]);
        assert_eq!(t.power, 7);
        // 0.1 · 3 is 0.30000000000000004; the tick is 0.3.
        let t = check(0.1, 0.7, 6);
        assert_eq!(t.values, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]);
        assert_eq!(t.labels, ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"]);
        for (lo, hi) in [(-1.0, 1.0), (0.3, 0.30001), (-1e6, 3e6), (99.5, 100.25), (-7.3, -7.1), (0.0, 1e-300), (1e300, 1.5e300)] {
            for max in [1, 2, 3, 5, 7, 10, 20] {
                check(lo, hi, max);
            }
        }
    }

    #[test]
    fn degenerate_ranges_are_widened_around_their_value() {
        let t = check(5.0, 5.0, 5);
        assert_eq!(t.labels, ["4.5", "5.0", "5.5"]);
        assert_eq!(check(0.0, 0.0, 4).labels, ["−1.0", "−0.5", "0.0", "0.5", "1.0"]);
        let t = check(-2e-7, -2e-7, 4);
        assert!(t.values[0] < -2e-7 && *t.values.last().unwrap() > -2e-7);
        assert_eq!(check(3.0, 1.0, 4).labels, check(1.0, 3.0, 4).labels, "reversed");
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(Ticks::covering(bad, 1.0, 5).labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        }
    }

    /// Coordinates near f64's smallest made the scale overflow and the
    /// ticks' search loop for ever (found by review): the room around
    /// the data is at least MIN_PAD, whatever the data's scale.
    #[test]
    fn tiny_and_huge_coordinates_get_a_finite_layout() {
        for v in [1e-308, 5e-324, 1e-300, 1e300, 1.7e308] {
            let points = [DVec2::new(v, 0.0), DVec2::new(0.0, v), DVec2::ZERO];
            let l = curves_layout(points.into_iter(), None, "tiny");
            let (lo, hi) = l.range;
            assert!(lo.is_finite() && hi.is_finite() && (hi - lo).min_element() > 0.0, "{v:e}: range {lo} to {hi}");
            assert!(l.ticks.0.values.len() >= 2 && l.ticks.1.values.len() >= 2, "{v:e}");
        }
    }

    fn long_label() -> String {
        let word = "x".repeat(150);
        format!("0: kochanek-bartels, tension: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2], {word}, ends: {{clamped: {{start: [1.0, 2.0], end: [3.0, 4.0]}}}}")
    }

    #[test]
    fn a_long_legend_label_wraps_and_its_box_lies_inside_the_canvas() {
        let control = [DVec4::ZERO, DVec4::new(1.0, 0.5, 0.0, 0.0)];
        let samples: Vec<Vec4> = (0..9).map(|i| Vec4::new(i as f32 / 8.0, i as f32 / 16.0, 0.0, 0.0)).collect();
        let curves = [
            PlotCurve { control: &control, samples: &samples, label: Some(long_label()), ribbon: &[] },
            PlotCurve { control: &control, samples: &samples, label: Some("1: short".into()), ribbon: &[] },
        ];
        let legend = Legend::new(curves.iter().enumerate().map(|(i, c)| (c.label.clone().unwrap(), PALETTE[i]))).unwrap();
        assert!(legend.entries[0].lines.len() >= 3, "{:?}", legend.entries[0].lines);
        let text = legend.w - 2.0 * LEGEND_INSET - LEGEND_SWATCH - 8.0;
        for line in legend.entries.iter().flat_map(|e| &e.lines) {
            assert!(text_width(line, LEGEND_SIZE) <= text.min(LEGEND_TEXT_MAX) + 1e-9, "{line}");
        }
        assert!(legend.entries[0].lines.iter().any(|l| l.ends_with('…')), "the 150-letter word is cut");
        let all = curves.iter().flat_map(|c| c.control.iter().copied().chain(c.samples.iter().map(|p| p.as_dvec4()))).map(project);
        let title = "A title that is long enough to be wider than the frame and the legend together, surely";
        let l = curves_layout(all, Some(&legend), title);
        let box_ = l.legend.unwrap();
        assert!(l.canvas.contains(&box_), "{box_:?} outside {:?}", l.canvas);
        assert!(l.canvas.contains(&l.frame) && box_.x >= l.frame.x + l.frame.w, "legend over the frame");
        assert!(l.canvas.w >= text_width(title, TITLE_SIZE) + 2.0 * PAD);
        let svg = curves_svg(&curves, title);
        assert!(svg.contains(&format!(r#"width="{}" height="{}""#, l.canvas.w.ceil(), l.canvas.h.ceil())), "{}", &svg[..200]);
    }

    /// A text node's box: left, top, right, bottom.
    type TextBox = (f32, f32, f32, f32);

    /// Every text node's box in `svg`, as the PNG renderer lays it out with
    /// the system's fonts, and the canvas; `None` without DejaVu Sans.
    fn text_boxes(svg: &str) -> Option<(Vec<TextBox>, (f32, f32))> {
        let mut opt = resvg::usvg::Options::default();
        opt.fontdb_mut().load_system_fonts();
        if !opt.fontdb.faces().any(|f| f.families.iter().any(|(n, _)| n == "DejaVu Sans")) {
            return None;
        }
        let tree = resvg::usvg::Tree::from_str(svg, &opt).unwrap();
        fn walk(g: &resvg::usvg::Group, out: &mut Vec<(f32, f32, f32, f32)>) {
            for n in g.children() {
                match n {
                    resvg::usvg::Node::Group(g) => walk(g, out),
                    resvg::usvg::Node::Text(t) => {
                        let b = t.abs_bounding_box();
                        out.push((b.left(), b.top(), b.right(), b.bottom()));
                    }
                    _ => {}
                }
            }
        }
        let mut boxes = Vec::new();
        walk(tree.root(), &mut boxes);
        Some((boxes, (tree.size().width(), tree.size().height())))
    }

    /// The width estimate is checked against the font itself: every label,
    /// title and axis name, laid out in DejaVu Sans, stays on the canvas,
    /// and the legend's lines inside the legend's box.
    #[test]
    fn every_text_lies_on_the_canvas_in_the_real_font() {
        let control = [DVec4::new(-3.7, 1e3, 0.0, 0.0), DVec4::new(12345.6, -2e3, 0.0, 0.0)];
        let samples: Vec<Vec4> = control.iter().map(|p| p.as_vec4()).collect();
        let curves = [PlotCurve { control: &control, samples: &samples, label: Some(long_label()), ribbon: &[] }];
        let title = "Kochanek–Bartels blending functions, T = 0.3, b = 0.5, c = −0.5, and more";
        let basis = basis_svg(&crate::basis::kochanek_bartels([0.3, 0.5, -0.5], [0.3, 0.5, -0.5]), ["V_i-1", "V_i", "V_i+1", "V_i+2 with a long name"], title);
        for svg in [curves_svg(&curves, "wide numbers"), basis] {
            let Some((boxes, (w, h))) = text_boxes(&svg) else {
                eprintln!("DejaVu Sans is not installed: the font check is skipped");
                return;
            };
            assert!(boxes.len() >= 6, "{} texts", boxes.len());
            for (l, t, r, b) in boxes {
                assert!(l >= 0.0 && t >= 0.0 && r <= w && b <= h, "text at ({l}, {t})–({r}, {b}) off the {w} × {h} canvas");
            }
        }
        let legend = Legend::new(std::iter::once((long_label(), PALETTE[0]))).unwrap();
        for line in &legend.entries[0].lines {
            let svg = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="900" height="40" font-family="DejaVu Sans, sans-serif"><text x="0" y="20" font-size="{LEGEND_SIZE}">{}</text></svg>"#, escape(line));
            let (boxes, _) = text_boxes(&svg).unwrap();
            let real = f64::from(boxes[0].2 - boxes[0].0);
            let estimate = text_width(line, LEGEND_SIZE);
            assert!(real <= estimate && estimate <= real * 1.12 + 2.0, "{line}: {real} px, estimated {estimate}");
        }
    }

    /// Regression (issue 10): 10⁶ curves drew a 501 MB SVG.
    #[test]
    fn huge_inputs_are_decimated_to_a_bounded_picture() {
        let control = [DVec4::ZERO, DVec4::ONE];
        let samples: Vec<Vec4> = (0..9).map(|i| Vec4::splat(i as f32 / 8.0)).collect();
        let many: Vec<PlotCurve> = (0..100_000).map(|_| PlotCurve { control: &control, samples: &samples, label: None, ribbon: &[] }).collect();
        let d = Decimation::of(&many);
        assert_eq!(d, Decimation { curve_step: 50, curves: 2000, point_step: 1, dots: false });
        // The same from the counts alone, as `splajn plot` decides it
        // before it builds the curves drawn.
        assert_eq!(Decimation::curve_step(many.len()), 50);
        assert_eq!(Decimation::of_counts(50, 2000, 2000 * (9 + 2)), d);
        let svg = curves_svg(&many, "many");
        assert!(svg.len() < 8 << 20, "{} bytes", svg.len());
        assert_eq!(svg.matches("<polyline").count(), 4000);
        assert!(!svg.contains("<circle"));
        let long: Vec<Vec4> = (0..1_000_001).map(|i| Vec4::splat(i as f32)).collect();
        let one = [PlotCurve { control: &control, samples: &long, label: None, ribbon: &[] }];
        assert_eq!(Decimation::of(&one).point_step, 6);
        assert!(curves_svg(&one, "long").len() < 8 << 20);
        let few = [PlotCurve { control: &control, samples: &samples, label: None, ribbon: &[] }];
        assert!(Decimation::of(&few).is_complete());
    }
}
