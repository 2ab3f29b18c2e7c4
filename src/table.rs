//! The segment table: a batch of curves flattened into the rows that both
//! evaluators consume (the GPU upload and its CPU mirror).
//!
//! Each row holds the geometry `G` relative to the segment's start point,
//! computed in f64 and rounded to f32 once, so that coordinates of 10⁶ keep
//! their precision (docs/gpu.md#precision); the row's basis index into a
//! table of matrices; and where its samples go (`first_sample`, `count`) and
//! which `t` they take (`t = j / divisor`). Other sampling plans
//! ([`Plan`]) add a [`RowPlan`] per row: the segment the row belongs to
//! and how its samples' `t` are found (given, or by arc length).

use bytemuck::{Pod, Zeroable};
use std::collections::HashMap;

use crate::basis::Basis;
use crate::curve::Curve;
use crate::error::{Result, SplineError};
use crate::sampling::{Plan, Sampling, MAX_SAMPLES};
use crate::segment::Segment;

/// One row of the segment table. Keep in sync with `Segment` in
/// `shaders/shared/segment.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuSegment {
    /// `G` relative to `origin` (point rows shifted, vector rows as they are).
    pub geometry: [[f32; 4]; 4],
    /// The segment's start point.
    pub origin: [f32; 4],
    /// Index into [`SegmentTable::bases`].
    pub basis: u32,
    /// Index of the segment's first output sample in the batch.
    pub first_sample: u32,
    /// Number of samples the segment emits.
    pub count: u32,
    /// Sample `j` is at `t = j / divisor`.
    pub divisor: u32,
}

/// How a row's samples find their `t`, when the table has plans. Keep in
/// sync with `Plan` in `shaders/shared/segment.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuPlan {
    /// [`RowPlan::UNIFORM`], [`RowPlan::AT`] or [`RowPlan::ARC`].
    pub kind: u32,
    /// `t` (`AT`), or the arc length from the segment's start of the
    /// row's first sample (`ARC`).
    pub a: f32,
    /// `ARC`: the arc length between consecutive samples.
    pub b: f32,
    /// `ARC`: the index of the segment's first panel boundary in the
    /// bound panels ([`SegmentTable::panels`], from the chunk's first).
    pub first_panel: u32,
    /// `ARC`: the number of its panel boundaries (panels + 1).
    pub panels: u32,
}

/// A row's plan as the CPU keeps it: the [`GpuPlan`] in f64, and the
/// segment of its curve the row evaluates (rows and segments differ for
/// plans other than [`Plan::PerSegment`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowPlan {
    /// Index of the segment in its curve.
    pub segment: u32,
    /// See [`GpuPlan::kind`].
    pub kind: u32,
    /// See [`GpuPlan::a`].
    pub a: f64,
    /// See [`GpuPlan::b`].
    pub b: f64,
    /// `ARC`: the segment's length.
    pub length: f64,
    /// See [`GpuPlan::first_panel`] (in the whole table).
    pub first_panel: u32,
    /// See [`GpuPlan::panels`].
    pub panels: u32,
}

impl RowPlan {
    /// Sample `j` at `t = j / divisor`.
    pub const UNIFORM: u32 = 0;
    /// One sample at `t = a`.
    pub const AT: u32 = 1;
    /// Sample `j` at the `t` where the length from the segment's start is `a + j·b`.
    pub const ARC: u32 = 2;

    /// A row of the uniform plan.
    #[must_use]
    pub fn uniform(segment: u32) -> Self {
        RowPlan { segment, kind: Self::UNIFORM, a: 0.0, b: 0.0, length: 0.0, first_panel: 0, panels: 0 }
    }

    /// As the evaluators read it, its panels counted from `panel_base`.
    #[must_use]
    pub fn gpu(&self, panel_base: u32) -> GpuPlan {
        GpuPlan { kind: self.kind, a: self.a as f32, b: self.b as f32, first_panel: self.first_panel.saturating_sub(panel_base), panels: self.panels }
    }

    /// Whether the plan is one the evaluators know and, for an arc-length
    /// row, its panels lie within a table of `panels` boundaries (what
    /// [`SegmentTable::check`] asks of each row's plan).
    #[inline(always)]
    #[must_use]
    pub fn fits(&self, panels: usize) -> bool {
        self.kind < Self::ARC || (self.kind == Self::ARC && u64::from(self.first_panel) + u64::from(self.panels) <= panels as u64)
    }

    /// The row's panel boundaries in `panels` (the table's).
    #[must_use]
    pub fn panels_in<'a>(&self, panels: &'a [[f32; 2]]) -> &'a [[f32; 2]] {
        &panels[self.first_panel as usize..(self.first_panel + self.panels) as usize]
    }

    /// The f64 arc length from the segment's start of sample `j` (`ARC` rows).
    #[must_use]
    pub fn target(&self, j: u32) -> f64 {
        self.a + f64::from(j) * self.b
    }
}

/// Where a row's samples lie in its segment: `t = param.t(j)` for sample `j`.
#[derive(Debug, Clone)]
pub enum RowParam<'a> {
    /// `t = j / divisor`.
    Uniform(u32),
    /// One sample at `t`.
    At(f64),
    /// By arc length, in f64 from the row's f64 segment: the exact `t` of
    /// each sample's target length.
    Exact(crate::arclength::Inverse, RowPlan),
    /// By arc length without the f64 segment: the `t` the f32 evaluators
    /// solve for (what the sample was evaluated at).
    Evaluated([glam::Vec4; 4], GpuPlan, &'a [[f32; 2]]),
}

impl<'a> RowParam<'a> {
    /// The parameters of row `r` of `table`, exact when `segment` (the
    /// row's f64 segment) is given.
    #[must_use]
    pub fn new(table: &'a SegmentTable, r: usize, segment: Option<&Segment>) -> Self {
        let row = &table.segments[r];
        let Some(plan) = table.plans.get(r) else { return RowParam::Uniform(row.divisor) };
        match plan.kind {
            RowPlan::AT => RowParam::At(plan.a),
            RowPlan::ARC => match segment {
                Some(s) => RowParam::Exact(crate::arclength::Inverse::new(s, plan.length), *plan),
                None => RowParam::Evaluated(crate::cpu::coefficients(row, &table.bases[row.basis as usize]), plan.gpu(0), plan.panels_in(&table.panels)),
            },
            _ => RowParam::Uniform(row.divisor),
        }
    }

    /// The `t` of sample `j`.
    pub fn t(&mut self, j: u32) -> f64 {
        match self {
            RowParam::Uniform(n) => f64::from(j) / f64::from(*n),
            RowParam::At(t) => *t,
            RowParam::Exact(inverse, plan) => inverse.t_at(plan.target(j)),
            RowParam::Evaluated(c, plan, panels) => f64::from(crate::cpu::arc_t(c, plan, panels, j)),
        }
    }
}

/// A basis matrix as the shader reads it, row by row. Keep in sync with
/// `Basis` in `shaders/shared/segment.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuBasis {
    /// Row `r` of `M`.
    pub rows: [[f32; 4]; 4],
}

/// Where one curve's rows, segments and samples lie in the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveRange {
    /// Width of the curve's points.
    pub dim: usize,
    /// Index of the curve's first row.
    pub first_row: usize,
    /// Number of rows (one per segment for uniform plans).
    pub rows: usize,
    /// Index of the curve's first segment among the table's segments
    /// (what per-segment data beside the table, such as f64 segments and
    /// spans, is indexed by).
    pub first_segment: usize,
    /// Number of segments.
    pub segments: usize,
    /// Index of the curve's first sample.
    pub first_sample: usize,
    /// Number of samples.
    pub samples: usize,
}

/// A batch of curves ready for evaluation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SegmentTable {
    /// The rows, in curve order; samples are contiguous and in order. One
    /// row per segment for uniform plans.
    pub segments: Vec<GpuSegment>,
    /// One plan per row, or none when every curve is sampled uniformly.
    pub plans: Vec<RowPlan>,
    /// The panel boundaries `(t, length from the segment's start)` of the
    /// arc-length rows, each row's back to back
    /// ([`crate::arclength::panels`]).
    pub panels: Vec<[f32; 2]>,
    /// The distinct basis matrices; index 0 is always `M_H`.
    pub bases: Vec<GpuBasis>,
    /// One entry per curve.
    pub curves: Vec<CurveRange>,
    /// Total number of samples.
    pub samples: usize,
    /// Total number of segments (see [`CurveRange::first_segment`]).
    pub segment_total: usize,
}

/// The largest magnitude whose f32 evaluation cannot overflow (see its use).
const F32_SAFE: f64 = f32::MAX as f64 / 64.0;

#[inline(always)]
fn to_f32(v: glam::DVec4) -> [f32; 4] {
    v.as_vec4().to_array()
}

impl SegmentTable {
    /// The table of `curves`, each sampled with the same plan.
    pub fn new(curves: &[Curve], sampling: Sampling) -> Result<Self> {
        Self::from_curves(curves.iter().map(|c| (c, sampling)))
    }

    /// The table of curves with a uniform sampling each.
    pub fn from_curves<'a>(curves: impl IntoIterator<Item = (&'a Curve, Sampling)>) -> Result<Self> {
        let mut builder = TableBuilder::default();
        for (ci, (curve, sampling)) in curves.into_iter().enumerate() {
            builder.push_curve(curve.dim(), curve.segments(), sampling).map_err(|e| e.in_curve(ci))?;
        }
        Ok(builder.table)
    }

    /// The table of curves with any plan each; the parameter `u` of an
    /// [`Plan::At`] plan is that of [`Curve::locate`] (`[0, k]`).
    pub fn planned<'a>(curves: impl IntoIterator<Item = (&'a Curve, &'a Plan)>) -> Result<Self> {
        let mut builder = TableBuilder::default();
        for (ci, (curve, plan)) in curves.into_iter().enumerate() {
            builder.push_plan(curve.dim(), curve.segments(), plan, Knots::UNIFORM).map_err(|e| e.in_curve(ci))?;
        }
        Ok(builder.table)
    }

    /// The segment of its curve that row `r` of curve `c` evaluates.
    #[must_use]
    pub fn row_segment(&self, c: &CurveRange, r: usize) -> usize {
        self.plans.get(r).map_or(r - c.first_row, |p| p.segment as usize)
    }

    /// `f(segment, t)` for each sample of curve `curve`, in order (`t` as
    /// the f32 evaluators compute it for arc-length rows). A curve beyond
    /// the table, or a table that fails [`Self::check`], is an error.
    pub fn for_each_param(&self, curve: usize, mut f: impl FnMut(usize, f64)) -> Result<()> {
        let Some(c) = self.curves.get(curve) else { return Err(SplineError::OutOfTable { what: "curves", start: curve, end: curve + 1, len: self.curves.len() }) };
        let rows = self.curve_rows(curve, c)?;
        if c.first_sample.checked_add(c.samples).is_none_or(|e| e > self.samples) {
            return Err(invalid(format!("curve {curve} says it has samples {}..{}, beyond the table's {}", c.first_sample, c.first_sample.saturating_add(c.samples), self.samples)));
        }
        // Its own rows only: a curve at a time, not the whole table each.
        self.check_rows(rows.clone())?;
        for r in rows {
            let segment = self.row_segment(c, r);
            let mut param = RowParam::new(self, r, None);
            for j in 0..self.segments[r].count {
                f(segment, param.t(j));
            }
        }
        Ok(())
    }

    /// The plans of `rows` (empty when the table has none).
    #[must_use]
    pub fn row_plans(&self, rows: std::ops::Range<usize>) -> &[RowPlan] {
        if self.plans.is_empty() {
            &[]
        } else {
            &self.plans[rows]
        }
    }

    /// The samples of `rows`: those of `part` of the one row, or every
    /// sample of every row.
    #[must_use]
    pub fn rows_samples(&self, rows: std::ops::Range<usize>, part: Option<&std::ops::Range<u32>>) -> usize {
        match part {
            Some(js) => js.len(),
            None => self.segments[rows].iter().map(|r| r.count as usize).sum(),
        }
    }

    /// Checks what the evaluators rely on (they index by these fields
    /// without bounds checks of their own): one plan per row or none; each
    /// row's basis, plan kind and panels within the table; the rows'
    /// samples back to back from 0, adding up to [`Self::samples`]. A
    /// table from the builders always passes; one whose public fields were
    /// edited into contradiction is [`SplineError::InvalidTable`], naming
    /// the first row at fault. The rows are checked in parallel, in one
    /// pass over them (the CPU evaluator checks its rows as it goes
    /// instead: a pass of its own over hair's table cost it a third).
    pub fn check(&self) -> Result<()> {
        use rayon::prelude::*;
        self.check_plans()?;
        const ROWS: usize = 1 << 14;
        // Each block's samples, or its first fault: the blocks' own rows
        // back to back, then the blocks' starts checked in order below.
        let blocks: Vec<Result<(usize, usize)>> = self
            .segments
            .par_chunks(ROWS)
            .enumerate()
            .map(|(b, rows)| {
                let start = rows[0].first_sample as usize;
                let mut next = start;
                for (k, row) in rows.iter().enumerate() {
                    let r = b * ROWS + k;
                    if row.first_sample as usize != next {
                        return Err(misplaced(r, row.first_sample, next));
                    }
                    self.check_row(r)?;
                    next += row.count as usize;
                }
                Ok((start, next))
            })
            .collect();
        let mut end = 0;
        for (b, block) in blocks.into_iter().enumerate() {
            let (start, next) = block?;
            if start != end {
                return Err(misplaced(b * ROWS, start as u32, end));
            }
            end = next;
        }
        if end != self.samples {
            return Err(invalid(format!("its rows hold {end} samples, but it says {}", self.samples)));
        }
        self.check_curves()
    }

    /// The curves' ranges: back to back over the rows, segments and
    /// samples (which the rows' first samples must agree with), of 2 to 4
    /// components, and each row's segment within its curve's (for tables
    /// whose rows passed [`Self::check`]'s row checks).
    fn check_curves(&self) -> Result<()> {
        let (mut row, mut segment, mut sample) = (0usize, 0usize, 0usize);
        for (i, c) in self.curves.iter().enumerate() {
            let bad = |m: String| Err(invalid(format!("curve {i} {m}")));
            // (A curve left out, with no rows and no samples, keeps its
            // input's width, which may be any.)
            if !(2..=4).contains(&c.dim) && (c.rows > 0 || c.samples > 0) {
                return bad(format!("has {} components, not 2 to 4", c.dim));
            }
            if (c.first_row, c.first_segment, c.first_sample) != (row, segment, sample) {
                return bad(format!("starts at row {}, segment {} and sample {}, but the curves before it end at row {row}, segment {segment} and sample {sample}", c.first_row, c.first_segment, c.first_sample));
            }
            let rows_end = self.curve_rows(i, c)?.end;
            if let Some(p) = self.plans.get(c.first_row..rows_end).and_then(|p| p.iter().position(|p| p.segment as usize >= c.segments)) {
                return bad(format!("has {} segments, but its row {} evaluates segment {}", c.segments, c.first_row + p, self.plans[c.first_row + p].segment));
            }
            // (An "at" plan of no values has no rows, and if no plan came
            // before it the table has no plans yet.)
            if self.plans.is_empty() && c.rows != c.segments && c.rows > 0 {
                return bad(format!("has {} rows for {} segments, without plans (one row a segment)", c.rows, c.segments));
            }
            (row, segment, sample) = (rows_end, segment.saturating_add(c.segments), sample + c.samples);
        }
        if (row, segment, sample) != (self.segments.len(), self.segment_total, self.samples) {
            return Err(invalid(format!("its curves end at row {row}, segment {segment} and sample {sample}, but it has {} rows, {} segments and {} samples", self.segments.len(), self.segment_total, self.samples)));
        }
        Ok(())
    }

    /// Curve `i`'s rows (`c` its range), which must lie within the table's
    /// and hold its samples.
    fn curve_rows(&self, i: usize, c: &CurveRange) -> Result<std::ops::Range<usize>> {
        let Some(end) = c.first_row.checked_add(c.rows).filter(|&e| e <= self.segments.len()) else {
            return Err(invalid(format!("curve {i} has rows {}..{}, beyond the table's {}", c.first_row, c.first_row.saturating_add(c.rows), self.segments.len())));
        };
        let held: u64 = self.segments[c.first_row..end].iter().map(|r| u64::from(r.count)).sum();
        if held != c.samples as u64 {
            return Err(invalid(format!("curve {i} says it has {} samples, but its rows hold {held}", c.samples)));
        }
        Ok(c.first_row..end)
    }

    /// Fails unless the range `rows` lies within the table's rows.
    pub(crate) fn check_row_range(&self, rows: &std::ops::Range<usize>) -> Result<()> {
        if rows.start > rows.end || rows.end > self.segments.len() {
            return Err(SplineError::OutOfTable { what: "rows", start: rows.start, end: rows.end, len: self.segments.len() });
        }
        Ok(())
    }

    /// [`Self::check`] of `rows` alone (which must lie in the table), for
    /// the evaluators of part of a table: each row's basis, plan and
    /// panels, not where its samples lie (those write their rows' samples
    /// back to back from the output's start).
    pub(crate) fn check_rows(&self, rows: std::ops::Range<usize>) -> Result<()> {
        self.check_plans()?;
        rows.into_iter().try_for_each(|r| self.check_row(r))
    }

    /// One plan per row, or none.
    fn check_plans(&self) -> Result<()> {
        if !self.plans.is_empty() && self.plans.len() != self.segments.len() {
            return Err(invalid(format!("it has {} row plans for {} rows", self.plans.len(), self.segments.len())));
        }
        Ok(())
    }

    /// Row `r`'s basis, plan kind and panels within the table.
    pub(crate) fn check_row(&self, r: usize) -> Result<()> {
        let row = &self.segments[r];
        if row.basis as usize >= self.bases.len() {
            return Err(invalid(format!("row {r} has basis {}, beyond the table's {}", row.basis, self.bases.len())));
        }
        match self.plans.get(r) {
            Some(p) if !p.fits(self.panels.len()) && p.kind > RowPlan::ARC => Err(invalid(format!("row {r} has plan kind {}, which is none of uniform (0), at (1) and arc length (2)", p.kind))),
            Some(p) if !p.fits(self.panels.len()) => Err(invalid(format!("row {r} has panels {}..{}, beyond the table's {}", p.first_panel, u64::from(p.first_panel) + u64::from(p.panels), self.panels.len()))),
            _ => Ok(()),
        }
    }

    /// Whether row `r` is sampled uniformly (`t = j / divisor`).
    #[must_use]
    pub fn is_uniform_row(&self, r: usize) -> bool {
        self.plans.get(r).is_none_or(|p| p.kind == RowPlan::UNIFORM)
    }
}

/// [`SplineError::InvalidTable`] with `message`.
fn invalid(message: String) -> SplineError {
    SplineError::InvalidTable(message)
}

/// Row `r`, which starts at sample `first`, where the rows before it end
/// at sample `expected`.
pub(crate) fn misplaced(r: usize, first: u32, expected: usize) -> SplineError {
    invalid(format!("row {r} starts at sample {first}, but the rows before it end at sample {expected}"))
}

/// The range of a table's panels that the arc-length rows among `plans`
/// use (empty without any).
pub(crate) fn panel_range(plans: &[RowPlan]) -> std::ops::Range<usize> {
    let arc = plans.iter().filter(|p| p.kind == RowPlan::ARC && p.panels > 0);
    let start = arc.clone().map(|p| p.first_panel as usize).min().unwrap_or(0);
    let end = arc.map(|p| (p.first_panel + p.panels) as usize).max().unwrap_or(0);
    start..end.max(start)
}

/// A curve's parameter: `u_0` and each segment's span `u_{i+1} − u_i`
/// (spans absent: all 1), and the knots themselves where they were given.
#[derive(Debug, Clone, Copy)]
pub struct Knots<'a> {
    /// The first knot.
    pub start: f64,
    /// One span per segment, or empty for spans of 1.
    pub spans: &'a [f64],
    /// The given knots `u_0 … u_m` (the spans' sums may round off them).
    pub values: Option<&'a [f64]>,
}

impl Knots<'_> {
    /// `u_i = i`.
    pub const UNIFORM: Knots<'static> = Knots { start: 0.0, spans: &[], values: None };

    fn span(&self, i: usize) -> f64 {
        self.spans.get(i).copied().unwrap_or(1.0)
    }

    /// Appends `u_0 … u_m` of `m` segments: the given knots, or the
    /// spans summed from the first.
    pub fn push_knots(&self, m: usize, out: &mut Vec<f64>) {
        match self.values {
            Some(v) if v.len() == m + 1 => out.extend_from_slice(v),
            _ => {
                let mut u = self.start;
                out.push(u);
                for i in 0..m {
                    u += self.span(i);
                    out.push(u);
                }
            }
        }
    }
}

impl SegmentTable {
    /// A table of the consecutive `rows` alone, their samples renumbered
    /// from 0, as one curve (for evaluating part of a long curve): its
    /// segments are the rows' (those the plans name, or one a row). Rows
    /// beyond the table, or rows that fail [`Self::check`]'s row checks or
    /// do not follow each other, are an error.
    pub fn rows(&self, rows: std::ops::Range<usize>) -> Result<SegmentTable> {
        self.check_row_range(&rows)?;
        self.check_rows(rows.clone())?;
        let mut plans = self.row_plans(rows.clone()).to_vec();
        // The rows' panels, renumbered from 0.
        let used = panel_range(&plans);
        let panels = self.panels[used.clone()].to_vec();
        for p in plans.iter_mut().filter(|p| p.kind == RowPlan::ARC && p.panels > 0) {
            p.first_panel -= used.start as u32;
        }
        let mut segments = self.segments[rows.clone()].to_vec();
        let base = segments.first().map_or(0, |s| s.first_sample as usize);
        let mut samples = 0usize;
        for (r, s) in segments.iter_mut().enumerate() {
            if s.first_sample as usize != base + samples {
                return Err(misplaced(rows.start + r, s.first_sample, base + samples));
            }
            s.first_sample = samples as u32;
            samples += s.count as usize;
        }
        let dim = self.curves.first().map_or(4, |c| c.dim);
        let n = segments.len();
        let segment_total = if plans.is_empty() { n } else { plans.iter().map(|p| p.segment as usize + 1).max().unwrap_or(0) };
        let curves = vec![CurveRange { dim, first_row: 0, rows: n, first_segment: 0, segments: segment_total, first_sample: 0, samples }];
        Ok(SegmentTable { segments, plans, panels, bases: self.bases.clone(), curves, samples, segment_total })
    }
}

/// Builds a [`SegmentTable`] curve by curve, keeping its allocations when
/// cleared (the batch builds one per chunk into the same buffers).
#[derive(Debug, Default)]
pub struct TableBuilder {
    /// The table so far.
    pub table: SegmentTable,
    /// The index in `table.bases` of each cardinal scale seen, by its bits.
    basis_index: HashMap<u64, u32>,
    /// The last basis looked up: consecutive segments nearly always share one.
    last: Option<(Basis, BasisInfo)>,
    /// Per-segment scratch of planned curves: panels (segment i's end at
    /// `panel_ends[i]`), lengths and row templates.
    panels: Vec<[f64; 2]>,
    panel_ends: Vec<usize>,
    lengths: Vec<f64>,
    templates: Vec<GpuSegment>,
}

/// What the row checks need of a basis, computed once per basis.
#[derive(Debug, Clone, Copy)]
struct BasisInfo {
    index: u32,
    matrix: crate::basis::Matrix4,
    /// The largest absolute entry.
    entries: f64,
}

impl TableBuilder {
    /// Empties the table, keeping its allocations.
    pub fn clear(&mut self) {
        self.table.segments.clear();
        self.table.plans.clear();
        self.table.panels.clear();
        self.table.curves.clear();
        self.table.samples = 0;
        self.table.segment_total = 0;
        self.table.bases.clear();
        self.basis_index.clear();
        self.last = None;
    }

    /// The index of `basis` in the table (added if new), with its matrix.
    fn basis(&mut self, basis: Basis) -> BasisInfo {
        if let Some((b, info)) = self.last {
            if b == basis {
                return info;
            }
        }
        let table = &mut self.table;
        if table.bases.is_empty() {
            table.bases.push(GpuBasis { rows: to_rows(&Basis::Hermite) });
        }
        let index = match basis {
            Basis::Hermite => 0,
            Basis::Cardinal { s } => *self.basis_index.entry(s.to_bits()).or_insert_with(|| {
                table.bases.push(GpuBasis { rows: to_rows(&basis) });
                (table.bases.len() - 1) as u32
            }),
        };
        let matrix = basis.matrix();
        // A NaN entry (a NaN scale s) is kept: `f64::max` would drop it.
        let entries = matrix.iter().flatten().fold(0.0f64, |a, b| if b.abs() > a || b.is_nan() { b.abs() } else { a });
        let info = BasisInfo { index, matrix, entries };
        self.last = Some((basis, info));
        info
    }

    /// Appends a curve with no rows and no samples: one left out of a
    /// batch that keeps going past invalid curves.
    pub fn push_empty(&mut self, dim: usize) {
        let t = &mut self.table;
        t.curves.push(CurveRange { dim, first_row: t.segments.len(), rows: 0, first_segment: t.segment_total, segments: 0, first_sample: t.samples, samples: 0 });
    }

    /// The batch index of the next curve's first sample, once its
    /// `samples` are known to fit the table (whose bases start with `M_H`).
    fn start_curve(&mut self, samples: u64) -> Result<u64> {
        if self.table.bases.is_empty() {
            self.basis(Basis::Hermite);
        }
        let next = self.table.samples as u64;
        if next + samples > MAX_SAMPLES {
            return Err(SplineError::TooManySamples { samples: next + samples, max: MAX_SAMPLES });
        }
        Ok(next)
    }

    /// The range entry of a curve of `rows` rows and `segments` segments
    /// whose samples start at `first_sample`.
    fn range(&self, dim: usize, rows: usize, segments: usize, first_sample: u64, samples: u64) -> CurveRange {
        let t = &self.table;
        CurveRange { dim, first_row: t.segments.len(), rows, first_segment: t.segment_total, segments, first_sample: first_sample as usize, samples: samples as usize }
    }

    /// Gives every row without a plan the uniform one: the rows of uniform
    /// curves pushed before the table's first planned curve, or after it.
    fn fill_plans(&mut self) {
        let t = &mut self.table;
        while t.plans.len() < t.segments.len() {
            let r = t.plans.len();
            let c = t.curves[t.curves.partition_point(|c| c.first_row + c.rows <= r)];
            t.plans.push(RowPlan::uniform((r - c.first_row) as u32));
        }
    }

    /// Appends the rows of one curve, sampled with `sampling`. Errors name
    /// the segment, not the curve (the caller knows which curve it is).
    /// Checks every segment: finite geometry whose f32 evaluation cannot
    /// overflow.
    pub fn push_curve(&mut self, dim: usize, segments: &[Segment], sampling: Sampling) -> Result<()> {
        self.push_with(dim, segments.len(), |i| segments[i], sampling)
    }

    /// [`TableBuilder::push_curve`] for `m` segments made on the fly by
    /// `segment(i)`: a curve's rows without its f64 segments in memory.
    #[inline]
    pub(crate) fn push_with(&mut self, dim: usize, m: usize, segment: impl Fn(usize) -> Segment, sampling: Sampling) -> Result<()> {
        check_dim(dim)?;
        let samples = sampling.count(m)? as u64;
        let next = self.start_curve(samples)?;
        let first_segment = self.table.segments.len();
        let range = self.range(dim, m, m, next, samples);
        self.table.curves.push(range);
        self.table.segments.reserve(m);
        let mut next = next as u32;
        // Looked up again only where the basis changes, and held by
        // reference: a lookup per segment cost a twentieth of the batch,
        // and a copy of it per segment was a call to memcpy.
        let mut basis: Option<(Basis, BasisInfo)> = None;
        for i in 0..m {
            let seg = segment(i);
            let info = match &basis {
                Some((b, info)) if *b == seg.basis => info,
                _ => &basis.insert((seg.basis, self.basis(seg.basis))).1,
            };
            let count = sampling.segment_count(i, m);
            match checked_row(&seg, info, next, count, sampling.per_segment()) {
                Ok(row) => self.table.segments.push(row),
                Err(value) => {
                    self.table.curves.pop();
                    self.table.segments.truncate(first_segment);
                    return Err(SplineError::Overflow { segment: i, value });
                }
            }
            next += count;
        }
        self.table.samples = next as usize;
        self.table.segment_total += m;
        if !self.table.plans.is_empty() {
            self.fill_plans();
        }
        Ok(())
    }
}

impl TableBuilder {
    /// Appends the rows of one curve with adaptive counts for `tolerance`
    /// ([`Plan::Tolerance`]): each row uniform in `t` with its own count
    /// ([`crate::adaptive::count`] of the checked row), the last one more,
    /// and no plans (the rows' divisors say where the samples are).
    pub fn push_tolerance(&mut self, dim: usize, segments: &[Segment], tolerance: &crate::adaptive::Tolerance) -> Result<()> {
        check_dim(dim)?;
        let m = segments.len();
        let first = self.start_curve(0)?;
        let first_segment = self.table.segments.len();
        let mut range = self.range(dim, m, m, first, 0);
        self.table.segments.reserve(m);
        let mut next = first;
        for (i, seg) in segments.iter().enumerate() {
            let info = self.basis(seg.basis);
            let row = match checked_row(seg, &info, 0, 0, 1) {
                Ok(row) => row,
                Err(value) => {
                    self.table.segments.truncate(first_segment);
                    return Err(SplineError::Overflow { segment: i, value });
                }
            };
            let n = crate::adaptive::count(&row, &self.table.bases[info.index as usize], tolerance);
            let count = n + u32::from(i + 1 == m);
            if next + u64::from(count) > MAX_SAMPLES {
                self.table.segments.truncate(first_segment);
                return Err(SplineError::TooManySamples { samples: next + u64::from(count), max: MAX_SAMPLES });
            }
            self.table.segments.push(GpuSegment { first_sample: next as u32, count, divisor: n, ..row });
            next += u64::from(count);
        }
        range.samples = (next - first) as usize;
        self.table.curves.push(range);
        self.table.samples = next as usize;
        self.table.segment_total += m;
        if !self.table.plans.is_empty() {
            self.fill_plans();
        }
        Ok(())
    }
}

/// Curves of at least this many segments have their rows built in
/// parallel (a long global spline, a dense path).
pub(crate) const PARALLEL_ROWS: usize = 1 << 14;

impl TableBuilder {
    /// [`TableBuilder::push_curve`] for one long curve: the rows are built
    /// on all threads when the curve has one basis and at least
    /// `PARALLEL_ROWS` segments; the same rows and the same first error.
    pub fn push_long_curve(&mut self, dim: usize, segments: &[Segment], sampling: Sampling) -> Result<()> {
        let m = segments.len();
        if m == 0 || !segments.iter().all(|s| s.basis == segments[0].basis) {
            return self.push_curve(dim, segments, sampling);
        }
        self.push_long_with(dim, m, segments[0].basis, |i| segments[i], sampling)
    }

    /// [`TableBuilder::push_long_curve`] for `m` segments of one `basis`
    /// made on the fly by `segment(i)`, on all threads from `PARALLEL_ROWS`
    /// segments on: a long curve's rows without its f64 segments in memory
    /// (a global spline through 10⁶ points would otherwise write and read
    /// 136 MB of them).
    pub fn push_long_with(&mut self, dim: usize, m: usize, basis: Basis, segment: impl Fn(usize) -> Segment + Sync, sampling: Sampling) -> Result<()> {
        check_dim(dim)?;
        use rayon::prelude::*;
        use std::sync::Mutex;
        if m < PARALLEL_ROWS {
            return self.push_with(dim, m, segment, sampling);
        }
        let samples = sampling.count(m)? as u64;
        let next = self.start_curve(samples)?;
        let info = self.basis(basis);
        let first_segment = self.table.segments.len();
        let divisor = sampling.per_segment();
        // Written in place (no zeroed rows first); the first bad segment, in
        // curve order, is the error.
        let first_error: Mutex<Option<(usize, f64)>> = Mutex::new(None);
        self.table.segments.par_extend((0..m).into_par_iter().map(|i| {
            let first = (next + i as u64 * u64::from(divisor)) as u32;
            checked_row(&segment(i), &info, first, sampling.segment_count(i, m), divisor).unwrap_or_else(|value| {
                if let Ok(mut e) = first_error.lock() {
                    if e.is_none_or(|(j, _)| i < j) {
                        *e = Some((i, value));
                    }
                }
                GpuSegment::zeroed()
            })
        }));
        if let Some((segment, value)) = first_error.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner) {
            self.table.segments.truncate(first_segment);
            return Err(SplineError::Overflow { segment, value });
        }
        let range = CurveRange { first_row: first_segment, ..self.range(dim, m, m, next, samples) };
        self.table.curves.push(range);
        self.table.samples = (next + samples) as usize;
        self.table.segment_total += m;
        if !self.table.plans.is_empty() {
            self.fill_plans();
        }
        Ok(())
    }
}

/// The number of samples `k < count` of the progression `k · step` with
/// `k · step < s`: sample `k` lies in the segment whose span of arc length
/// `[start, start + length)` holds `k · step`. `per_step` is `1 / step`,
/// `step` positive. The guess multiplies by the reciprocal (a division per
/// segment, and the compare waiting on it, were a tenth of the row
/// builder's profile); the loop after it makes the count exact whatever
/// the guess's rounding.
#[inline(always)]
pub(crate) fn samples_before(s: f64, step: f64, per_step: f64, count: u64) -> u64 {
    // In i64, whose conversions to and from f64 are one instruction each
    // (u64's are a sequence, and `ceil` a call into libm on x86-64's
    // baseline): the guess rounds the quotient `s · (1/step)` up by hand,
    // then steps to the exact count (k·step and the quotient round, so the
    // guess may be off by one).
    let count = count as i64;
    let q = s * per_step;
    let mut k = if q >= count as f64 {
        count
    } else if q > 0.0 {
        let k = q as i64;
        k + i64::from((k as f64) < q)
    } else {
        0
    };
    // One loop stepping either way (the guess is seldom off, and then by
    // one): written as two loops, the second was vectorised, sixteen
    // products at a time, which cost each segment a tenth of the
    // arc-length batch to find that the guess was right.
    loop {
        if k > 0 && (k - 1) as f64 * step >= s {
            k -= 1;
        } else if k < count && (k as f64) * step < s {
            k += 1;
        } else {
            break;
        }
    }
    k as u64
}

/// The row of `seg` (basis `info`): its samples `count` from
/// `first_sample`, at `t = j / divisor`, once the segment is checked
/// ([`check_f32_range`]); the offending value otherwise. One home for every
/// row builder.
#[inline(always)]
fn checked_row(seg: &Segment, info: &BasisInfo, first_sample: u32, count: u32, divisor: u32) -> std::result::Result<GpuSegment, f64> {
    let (origin, g) = seg.relative_geometry();
    check_f32_range(seg, info, origin, &g)?;
    // Written out, not `g.map(to_f32)`: that call went through memory and
    // stalled on the reload (the hair batch ran 13 % faster without it).
    let geometry = [to_f32(g[0]), to_f32(g[1]), to_f32(g[2]), to_f32(g[3])];
    Ok(GpuSegment { geometry, origin: to_f32(origin), basis: info.index, first_sample, count, divisor })
}

/// Checks that the segment is finite and that every f32 intermediate of
/// its evaluation fits: the products and partial sums of `M · G`, Horner,
/// the derivative's factor 3 all stay below 64 times the magnitudes
/// checked here, so they must fit f32 with that margin. A matrix entry
/// alone can overflow f32 too (a huge scale s), and inf · 0 would be NaN.
/// Returns the offending value.
// Inlined into both row builders' loops: a call per segment costs more
// than the check.
#[inline(always)]
fn check_f32_range(seg: &Segment, basis: &BasisInfo, origin: glam::DVec4, g: &[glam::DVec4; 4]) -> std::result::Result<(), f64> {
    let entries = basis.entries;
    // A cheap bound first: every checked magnitude is at most
    // 16 · |G| · max(|M|, 1) (four products per row, four rows), |origin|,
    // or an entry. Written as comparisons that NaN fails, without the
    // NaN-aware `max`, so that it compiles to a few vector compares.
    let limit = glam::DVec4::splat(F32_SAFE / (16.0 * entries.max(1.0)));
    let within = g.iter().fold(origin.abs().cmple(glam::DVec4::splat(F32_SAFE)), |ok, v| ok & v.abs().cmple(limit));
    if entries <= F32_SAFE && within.all() {
        return Ok(());
    }
    if let Some(v) = seg.geometry.iter().find(|v| !v.is_finite()) {
        return Err(v.to_array().into_iter().find(|x| !x.is_finite()).unwrap_or(f64::NAN));
    }
    let gmax = g.iter().map(|v| v.abs().max_element()).fold(0.0, f64::max);
    let mat = &basis.matrix;
    let c = seg.coefficients().map(|c| c.abs());
    let products = (0..4)
        .map(|r| (0..4).map(|j| g[j].abs() * mat[r][j].abs()).fold(glam::DVec4::ZERO, |a, b| a + b).max_element())
        .fold(0.0, f64::max);
    let largest = if entries.is_nan() { entries } else { (c[0] + c[1] + c[2] + c[3]).max(origin.abs()).max_element().max(gmax).max(products).max(entries) };
    if largest > F32_SAFE || !largest.is_finite() {
        return Err(largest);
    }
    Ok(())
}

/// A curve's width as every evaluator and writer takes it: 2, 3 or 4 (a
/// curve from `Curve::from_segments` may say anything; a width of 7 made
/// the writers panic).
fn check_dim(dim: usize) -> Result<()> {
    if (2..=4).contains(&dim) {
        Ok(())
    } else {
        Err(SplineError::UnsupportedDimension(dim))
    }
}

fn to_rows(b: &Basis) -> [[f32; 4]; 4] {
    b.matrix().map(|r| r.map(|x| x as f32))
}

impl TableBuilder {
    /// Appends one curve sampled with any `plan`; its parameter is given by
    /// `knots` (for [`Plan::At`]). Uniform plans take [`TableBuilder::push_curve`].
    pub fn push_plan(&mut self, dim: usize, segments: &[Segment], plan: &Plan, knots: Knots<'_>) -> Result<()> {
        check_dim(dim)?;
        plan.check()?;
        if let Some(sampling) = plan.uniform_sampling() {
            return self.push_curve(dim, segments, sampling);
        }
        if let Plan::Tolerance(tolerance) = plan {
            return self.push_tolerance(dim, segments, tolerance);
        }
        if self.table.bases.is_empty() {
            self.basis(Basis::Hermite);
        }
        self.fill_plans();
        let m = segments.len();
        // One checked row per segment, the template of that segment's rows.
        let mut templates = std::mem::take(&mut self.templates);
        if let Err(e) = self.checked_rows(segments, &mut templates) {
            self.templates = templates;
            return Err(e);
        }
        let first_row = self.table.segments.len();
        let first_sample = self.table.samples as u64;
        let first_panels = self.table.panels.len();
        let r = self.plan_rows(segments, &templates, plan, knots);
        self.templates = templates;
        let samples = match r {
            Ok(n) => n,
            Err(e) => {
                self.table.segments.truncate(first_row);
                self.table.plans.truncate(first_row);
                self.table.panels.truncate(first_panels);
                self.table.samples = first_sample as usize;
                return Err(e);
            }
        };
        let rows = self.table.segments.len() - first_row;
        let range = CurveRange { first_row, ..self.range(dim, rows, m, first_sample, samples) };
        self.table.curves.push(range);
        self.table.segment_total += m;
        Ok(())
    }

    /// One checked row of each of `segments` into `rows` (emptied first),
    /// of no samples, its basis among the table's: what a planned curve's
    /// rows, and the CPU batch's arc-length samples, are evaluated from.
    pub(crate) fn checked_rows(&mut self, segments: &[Segment], rows: &mut Vec<GpuSegment>) -> Result<()> {
        rows.clear();
        // Looked up once a run of one basis (a copy of its matrix a
        // segment was 6 % of the arc-length batch).
        let mut current: Option<(Basis, BasisInfo)> = None;
        for (i, seg) in segments.iter().enumerate() {
            if current.as_ref().is_none_or(|(b, _)| *b != seg.basis) {
                current = Some((seg.basis, self.basis(seg.basis)));
            }
            let (_, info) = current.as_ref().expect("looked up");
            rows.push(checked_row(seg, info, 0, 0, 1).map_err(|value| SplineError::Overflow { segment: i, value })?);
        }
        Ok(())
    }

    /// Appends one curve of `segments` (their checked `rows`) sampled at
    /// the given `ts`, segment `i`'s from the end of the one before it to
    /// `ends[i]`: a row of one sample each, at its `t` (an `at` row), so
    /// that every evaluation and every sink sees those `t`s. What the CPU
    /// batch's arc-length curves are streamed as (`arclength::fitted`).
    pub(crate) fn push_given(&mut self, dim: usize, segments: &[Segment], rows: &[GpuSegment], ts: &[f32], ends: &[usize]) -> Result<()> {
        check_dim(dim)?;
        if self.table.bases.is_empty() {
            self.basis(Basis::Hermite);
        }
        self.fill_plans();
        let (first_row, first_sample) = (self.table.segments.len(), self.table.samples as u64);
        let mut k0 = 0;
        for (i, (template, &k1)) in rows.iter().zip(ends).enumerate() {
            for &t in &ts[k0..k1] {
                if let Err(e) = self.push_row(template, i, 1, RowPlan { kind: RowPlan::AT, a: f64::from(t), ..RowPlan::uniform(0) }) {
                    self.table.segments.truncate(first_row);
                    self.table.plans.truncate(first_row);
                    self.table.samples = first_sample as usize;
                    return Err(e);
                }
            }
            k0 = k1;
        }
        let (m, samples) = (segments.len(), ts.len() as u64);
        let range = CurveRange { first_row, ..self.range(dim, self.table.segments.len() - first_row, m, first_sample, samples) };
        self.table.curves.push(range);
        self.table.segment_total += m;
        Ok(())
    }

    /// Pushes one row of `template` for segment `segment`; returns its count.
    fn push_row(&mut self, template: &GpuSegment, segment: usize, count: u64, plan: RowPlan) -> Result<u64> {
        let next = self.table.samples as u64;
        if next + count > MAX_SAMPLES {
            return Err(SplineError::TooManySamples { samples: next + count, max: MAX_SAMPLES });
        }
        self.table.segments.push(GpuSegment { first_sample: next as u32, count: count as u32, ..*template });
        self.table.plans.push(RowPlan { segment: segment as u32, ..plan });
        self.table.samples += count as usize;
        Ok(count)
    }

    /// The rows of a planned curve; returns its sample count.
    fn plan_rows(&mut self, segments: &[Segment], templates: &[GpuSegment], plan: &Plan, knots: Knots<'_>) -> Result<u64> {
        let m = segments.len();
        if m == 0 {
            return Ok(0);
        }
        let mut total = 0;
        match plan {
            Plan::PerSegment(_) | Plan::Tolerance(_) => unreachable!("uniform and tolerance plans take push_curve and push_tolerance"),
            Plan::At(us) => {
                // A row per parameter: ask for them up front, so that a huge
                // list is an error, not an abort.
                let n = us.len();
                let bytes = (n as u64).saturating_mul((std::mem::size_of::<GpuSegment>() + std::mem::size_of::<RowPlan>()) as u64);
                let oom = |_| SplineError::OutOfMemory { what: "the rows of an \"at\" sampling plan", bytes };
                self.table.segments.try_reserve(n).map_err(oom)?;
                self.table.plans.try_reserve(n).map_err(oom)?;
                // The knots u_i, to find each parameter's segment.
                let mut u = Vec::with_capacity(m + 1);
                knots.push_knots(m, &mut u);
                for (index, &x) in us.iter().enumerate() {
                    if !(u[0]..=u[m]).contains(&x) {
                        return Err(SplineError::SampleOutOfRange { index, u: x, min: u[0], max: u[m] });
                    }
                    let i = (u.partition_point(|&k| k <= x).max(1) - 1).min(m - 1);
                    let t = ((x - u[i]) / (u[i + 1] - u[i])).clamp(0.0, 1.0);
                    total += self.push_row(&templates[i], i, 1, RowPlan { kind: RowPlan::AT, a: t, ..RowPlan::uniform(0) })?;
                }
            }
            Plan::ArcLength(_) | Plan::Spacing(_) => {
                // Every segment's panels, and its length (its last boundary).
                let (mut panels, mut ends, mut lengths) = (std::mem::take(&mut self.panels), std::mem::take(&mut self.panel_ends), std::mem::take(&mut self.lengths));
                panels.clear();
                ends.clear();
                lengths.clear();
                crate::arclength::panels_each(segments, &mut panels, &mut ends);
                lengths.extend(ends.iter().map(|&e| panels[e - 1][1]));
                let panels_of = |i: usize| &panels[if i == 0 { 0 } else { ends[i - 1] }..ends[i]];
                // Summed as `Batch` sums `segment_length` for the layout (the same count).
                let length: f64 = lengths.iter().sum();
                let (step, count) = plan.progression(length);
                // The reciprocal for `samples_before`'s guess.
                let per_step = 1.0 / step;
                let mut start = 0.0;
                let mut k0 = 0;
                for i in 0..m {
                    let end = start + lengths[i];
                    // A curve of zero length (an arc-length plan's step is then
                    // zero too): every sample at its start, in its first
                    // segment, whatever the plan.
                    let k1 = if i + 1 == m || !(step > 0.0 && length > 0.0) { count } else { samples_before(end, step, per_step, count) };
                    // The panels of rows with samples (empty rows need none).
                    let (first_panel, count) = if k1 > k0 {
                        let first = self.table.panels.len() as u32;
                        self.table.panels.extend(panels_of(i).iter().map(|b| b.map(|x| x as f32)));
                        (first, panels_of(i).len() as u32)
                    } else {
                        (0, 0)
                    };
                    // The step only between samples of the row: a lone sample's
                    // may exceed f32 (a spacing far beyond the curve's length).
                    let b = if k1 - k0 > 1 { step } else { 0.0 };
                    let row = RowPlan { kind: RowPlan::ARC, a: k0 as f64 * step - start, b, length: lengths[i], first_panel, panels: count, ..RowPlan::uniform(0) };
                    total += self.push_row(&templates[i], i, k1 - k0, row)?;
                    (start, k0) = (end, k1);
                }
                // The end of the curve, exactly.
                total += self.push_row(&templates[m - 1], m - 1, 1, RowPlan { kind: RowPlan::AT, a: 1.0, ..RowPlan::uniform(0) })?;
                (self.panels, self.panel_ends, self.lengths) = (panels, ends, lengths);
            }
        }
        Ok(total)
    }
}
