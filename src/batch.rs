//! The batch API: many curves given as flat arrays (all points back to back
//! plus a point count per curve, the layout of USD `curveVertexCounts` and
//! of `.hair` files), evaluated chunk by chunk, in parallel, into a sink.
//!
//! Nothing proportional to the samples is kept: the curves go through
//! points → segments → table rows → evaluation → sink in chunks of about
//! [`CHUNK_SAMPLES`] samples (a chunk's rows and samples fit in a core's
//! cache), with every buffer reused from a pool, and the chunks come out
//! in order. What is kept is proportional to the curves: the [`Layout`],
//! one entry per curve.
//!
//! A curve with more samples than a chunk is built once and its rows are
//! split into pieces; formats that write a curve in several sections
//! (JSON's lists, `.bin`'s positions then derivatives) get one pass over
//! the pieces per section ([`Piece::section`]).
//!
//! On the CPU an arc-length curve's samples are placed straight from its
//! segments (`arclength::fitted`): written into the caller's slice by
//! [`Batch::evaluate`] and [`Batch::evaluate_packed`] without rows, and
//! given to a stream's sinks as rows of one sample each at the same `t`.
//!
//! Sinks: a caller slice ([`Batch::evaluate`]), or any ordered consumer
//! ([`Batch::stream`]): an output encoder (`io::encode`), GPU buffers, a
//! channel.

use std::ops::Range;
use std::sync::{Arc, Mutex};

use glam::{DVec4, Vec4};
use rayon::prelude::*;

use crate::cpu;
use crate::error::{Result, SplineError};
#[cfg(feature = "gpu")]
use crate::gpu::{GpuContext, GpuError};
use crate::points::Points;
use crate::sampling::Plan;
use crate::segment::Segment;
use crate::spline::{Spline, Workspace};
use crate::tangents::GlobalEnds;
pub use crate::table::RowParam;
use crate::frames::Frame;
use crate::table::{Knots, SegmentTable, TableBuilder};

/// Samples per chunk of the streaming pipeline: a chunk's positions
/// (512 KiB), rows and encoded bytes stay near a core's L2 cache (1 to 2 MiB),
/// and a chunk is still long enough (hundreds of curves of hair) that
/// the per-chunk cost is small.
pub const CHUNK_SAMPLES: usize = 1 << 15;

/// Samples per chunk when evaluating straight into a caller's slice. The
/// output is not read back, but the chunk's rows are (96 bytes a segment):
/// at 2^17 samples they outgrew this machine's 1 MiB L2, and 2^15 runs the
/// hair batch 2 % faster (0.503–0.508 of the evaluation alone against
/// 0.494–0.496 in alternating runs of `examples/profile_batch.rs`).
pub const SLICE_CHUNK_SAMPLES: usize = 1 << 15;

/// How one curve is built and sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The construction and its parameters.
    pub spline: Spline,
    /// Where the curve is sampled.
    pub sampling: Plan,
    /// The first normal of the curve's frames (made perpendicular to the
    /// first tangent); `None` for the default (docs/math.md#frames). Any
    /// finite length but zero: a batch refuses a zero or non-finite one.
    pub normal: Option<glam::DVec3>,
}

impl Spec {
    /// A curve built by `spline`, sampled by `sampling`, with the default
    /// first normal for its frames.
    #[must_use]
    pub fn new(spline: Spline, sampling: Plan) -> Self {
        Spec { spline, sampling, normal: None }
    }

    /// [`Spec::normal`] of unit length, as the frames take it, or an error
    /// where it is zero or not finite (the frames replaced those with the
    /// default). Scaled in f64 before it is normalised: one of 10³⁰⁰
    /// overflowed f32.
    pub fn unit_normal(&self) -> Result<Option<glam::DVec3>> {
        let Some(n) = self.normal else { return Ok(None) };
        if let Some(&value) = n.to_array().iter().find(|v| !v.is_finite()) {
            return Err(SplineError::NonFiniteParameter { what: "the first normal", value });
        }
        let largest = n.abs().max_element();
        if largest == 0.0 {
            return Err(SplineError::ZeroNormal);
        }
        Ok(Some((n / largest).normalize()))
    }

    /// [`Spec::unit_normal`] as the f32 frames take it (the default where
    /// it is an error, which the layout has reported): what the batch's
    /// frames and the command's pictures start from.
    #[must_use]
    pub fn frame_normal(&self) -> Option<glam::Vec3> {
        self.unit_normal().ok().flatten().map(|n| n.as_vec3())
    }

    /// The table of curves given by their specs and points: the rows a
    /// [`Batch`] builds for them, each curve with its own knots (where
    /// [`SegmentTable::planned`] takes `u` uniform), for evaluating small
    /// inputs whole (`splajn plot`).
    pub fn table<'a>(curves: impl IntoIterator<Item = (&'a Spec, &'a Points)>) -> Result<SegmentTable> {
        Self::table_blaming(curves, true)
    }

    /// [`Spec::table`], its errors [`Spec::blamed`] where `blame` (not for
    /// the probe itself, which `blamed` runs).
    fn table_blaming<'a>(curves: impl IntoIterator<Item = (&'a Spec, &'a Points)>, blame: bool) -> Result<SegmentTable> {
        let mut builder = TableBuilder::default();
        let (mut workspace, mut segments, mut spans) = (Workspace::default(), Vec::new(), Vec::new());
        for (i, (spec, points)) in curves.into_iter().enumerate() {
            segments.clear();
            spans.clear();
            let mut push = || {
                spec.spline.segments_into(points, &mut workspace, &mut segments)?;
                spec.spline.spans_into(points, &mut spans)?;
                let knots = Knots { start: spec.spline.knot_start(), spans: &spans, values: spec.spline.knot_values() };
                builder.push_plan(points.dim(), &segments, &spec.sampling, knots)
            };
            push().map_err(|e| if blame { spec.blamed(points.dim(), e) } else { e }.in_curve(i))?;
        }
        Ok(builder.table)
    }

    /// What the spec's spline options alone do, tried on [`Spec::probe_points`]
    /// in `dim` coordinates (2 to 4) before any curve is built: the checks
    /// only a curve makes (a tension's scale, alpha's range), then the rows
    /// of its segments, one sample each (the plan is each curve's own).
    /// A shape option that scales every segment beyond f32 (a tension of
    /// −10³⁰⁰) is [`SplineError::Overflow`] here, whose value a front end
    /// can report as the options' fault, once, rather than as every
    /// curve's.
    pub fn probe(&self, dim: usize) -> Result<()> {
        let points = Self::probe_points_of(dim, self.probe_len())?;
        self.spline.build(&points)?;
        let rows = Spec::new(self.spline.clone(), crate::sampling::Sampling::ONE.into());
        Spec::table_blaming([(&rows, &points)], false).map(|_| ()).map_err(|e| match e {
            SplineError::Curve { source, .. } => *source,
            e => e,
        })
    }

    /// The point count that the spline's per-point fields (shape values
    /// per point, given knots) are for, else 8: on 8 points those fields
    /// failed the probe, and an overflow they made was blamed on the
    /// coordinates.
    fn probe_len(&self) -> usize {
        let n = match &self.spline {
            Spline::KochanekBartels { params: crate::kochanek::TcbParams::PerPoint(ps), .. } => ps.len(),
            Spline::GlobalKnots { knots: crate::tangents::Knots::Values(u), .. } => {
                // One knot per segment end: the points of that many segments.
                let segments = u.len().saturating_sub(1);
                if self.spline.segment_count(segments) == segments { segments } else { segments + 1 }
            }
            _ => 8,
        };
        n.max(2)
    }

    /// `e`, an error of one of the spec's curves (of `dim` coordinates),
    /// with an overflow of its segments that the spec's options give on a
    /// curve of unit size too ([`Spec::probe`]) blamed on them,
    /// [`SplineError::OptionsOverflow`], not on the coordinates. Probed on
    /// the error's path only.
    #[must_use]
    pub fn blamed(&self, dim: usize, e: SplineError) -> SplineError {
        let SplineError::Overflow { .. } = e else { return e };
        match self.probe(dim) {
            Err(SplineError::Overflow { value, .. }) => SplineError::OptionsOverflow { value },
            _ => e,
        }
    }

    /// The curve of unit size that [`Spec::probe`] tries: 8 points along a
    /// helix, the first `dim` (2 to 4) of `(cos a, sin a, 0.3 a, 0.1 a)`
    /// for `a = 0 … 7`.
    pub fn probe_points(dim: usize) -> Result<Points> {
        Self::probe_points_of(dim, 8)
    }

    /// The points [`Spec::probe`] tries: [`Spec::probe_points`], or as many
    /// as the spec's per-point fields are for (`n ≥ 2`), along the same
    /// turns of the helix.
    fn probe_points_of(dim: usize, n: usize) -> Result<Points> {
        if !(2..=4).contains(&dim) {
            return Err(SplineError::UnsupportedDimension(dim));
        }
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let a = 7.0 * i as f64 / (n - 1) as f64;
                [a.cos(), a.sin(), 0.3 * a, 0.1 * a][..dim].to_vec()
            })
            .collect();
        Points::from_rows(&rows)
    }

    /// Whether the curve's samples end where they start: a closed spline
    /// sampled to its end (every plan but given parameters, which may stop
    /// anywhere). Its frames then meet themselves, and its meshes join.
    #[must_use]
    pub fn returns_to_start(&self) -> bool {
        self.spline.is_closed() && !matches!(self.sampling, Plan::At(_))
    }
}

/// One spec for every curve, or one per curve.
#[derive(Debug, Clone, Copy)]
pub enum Specs<'a> {
    /// The same spec for all curves.
    One(&'a Spec),
    /// `specs[i]` for curve `i`.
    PerCurve(&'a [Spec]),
}

/// A number type of flat point arrays.
pub trait Coordinate: Copy + Sync {
    /// As f64 (exact for f32 and f64).
    fn to_f64(self) -> f64;
}
impl Coordinate for f32 {
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}
impl Coordinate for f64 {
    fn to_f64(self) -> f64 {
        self
    }
}

/// Where a batch's curves come from: any indexed set of curves with
/// points, a spline and a sampling plan each.
pub trait CurveSource: Sync {
    /// Number of curves.
    fn len(&self) -> usize;
    /// True without curves.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Width of curve `i`'s points.
    fn dim(&self, i: usize) -> usize;
    /// Number of points of curve `i`.
    fn point_count(&self, i: usize) -> usize;
    /// Fills `points` with curve `i`'s points (checked: width, finite):
    /// [`Self::point_count`] of them, [`Self::dim`] wide, which the layout
    /// is made from (the batch checks it: a source that filled more made
    /// a stream longer than its layout).
    fn points(&self, i: usize, points: &mut Points) -> Result<()>;
    /// Curve `i`'s spec.
    fn spec(&self, i: usize) -> &Spec;
    /// Why curve `i` cannot be built, where the source knows it already
    /// (a field it could not read; its [`Self::spec`] is then a stand-in):
    /// [`Batch::keep_going`] leaves the curve out, [`Batch::new`] fails.
    fn invalid(&self, _i: usize) -> Option<SplineError> {
        None
    }
}

/// Curves as flat arrays: `points` holds `dim` numbers per point, the
/// curves' points back to back, `counts[i]` points for curve `i`.
#[derive(Debug, Clone)]
pub struct FlatCurves<'a, T> {
    points: &'a [T],
    dim: usize,
    /// `offsets[i]..offsets[i + 1]`: curve `i`'s points.
    offsets: Vec<usize>,
    specs: Specs<'a>,
}

impl<'a, T: Coordinate> FlatCurves<'a, T> {
    /// Checks that the counts add up to the points and that there is a
    /// spec per curve.
    pub fn new(points: &'a [T], dim: usize, counts: &[u32], specs: Specs<'a>) -> Result<Self> {
        if !(2..=4).contains(&dim) {
            return Err(SplineError::UnsupportedDimension(dim));
        }
        if !points.len().is_multiple_of(dim) {
            return Err(SplineError::InvalidSpec(format!("the flat coordinates are {} numbers, not a multiple of the width {dim}", points.len())));
        }
        let mut offsets = Vec::with_capacity(counts.len() + 1);
        offsets.push(0usize);
        let mut total = 0usize;
        for &c in counts {
            total = total.saturating_add(c as usize);
            offsets.push(total);
        }
        if total != points.len() / dim {
            return Err(SplineError::PointCounts { counted: total, points: points.len() / dim });
        }
        if let Specs::PerCurve(s) = specs {
            if s.len() != counts.len() {
                return Err(SplineError::SpecCount { expected: counts.len(), given: s.len() });
            }
        }
        Ok(FlatCurves { points, dim, offsets, specs })
    }
}

impl<T: Coordinate> CurveSource for FlatCurves<'_, T> {
    fn len(&self) -> usize {
        self.offsets.len() - 1
    }
    fn dim(&self, _: usize) -> usize {
        self.dim
    }
    fn point_count(&self, i: usize) -> usize {
        self.offsets[i + 1] - self.offsets[i]
    }
    fn points(&self, i: usize, points: &mut Points) -> Result<()> {
        let d = self.dim;
        let flat = &self.points[self.offsets[i] * d..self.offsets[i + 1] * d];
        // One loop per width, so that each point is a fixed-size copy.
        fn fill<T: Coordinate, const D: usize>(flat: &[T], points: &mut Points) -> Result<()> {
            points.refill(
                D,
                flat.chunks_exact(D).map(|p| {
                    let mut v = [0.0; 4];
                    for k in 0..D {
                        v[k] = p[k].to_f64();
                    }
                    DVec4::from_array(v)
                }),
            )
        }
        match d {
            2 => fill::<T, 2>(flat, points),
            3 => fill::<T, 3>(flat, points),
            _ => fill::<T, 4>(flat, points),
        }
    }
    fn spec(&self, i: usize) -> &Spec {
        match self.specs {
            Specs::One(s) => s,
            Specs::PerCurve(s) => &s[i],
        }
    }
}

/// A range of another source's curves, as a source of its own (curve `i`
/// of the subset is curve `range.start + i` of the source): how a job
/// evaluates one shard of a large input without copying it.
pub struct Subset<'a> {
    source: &'a dyn CurveSource,
    range: Range<usize>,
}

impl<'a> Subset<'a> {
    /// Curves `range` of `source`; fails when the range is not within it.
    pub fn new(source: &'a dyn CurveSource, range: Range<usize>) -> Result<Self> {
        if range.start > range.end || range.end > source.len() {
            return Err(SplineError::InvalidSpec(format!("the curves {}..{} are not a range within the input's {}", range.start, range.end, source.len())));
        }
        Ok(Subset { source, range })
    }

    /// The index in the source of the subset's first curve.
    #[must_use]
    pub fn first(&self) -> usize {
        self.range.start
    }

    /// Renames an error of the subset's curve `i` (as a batch reports it)
    /// after curve `first + i` of the source.
    #[must_use]
    pub fn source_error(&self, e: SplineError) -> SplineError {
        match e {
            SplineError::Curve { curve, source } => SplineError::Curve { curve: curve + self.range.start, source },
            e => e,
        }
    }
}

impl CurveSource for Subset<'_> {
    fn len(&self) -> usize {
        self.range.len()
    }
    fn dim(&self, i: usize) -> usize {
        self.source.dim(self.range.start + i)
    }
    fn point_count(&self, i: usize) -> usize {
        self.source.point_count(self.range.start + i)
    }
    fn points(&self, i: usize, points: &mut Points) -> Result<()> {
        self.source.points(self.range.start + i, points)
    }
    fn spec(&self, i: usize) -> &Spec {
        self.source.spec(self.range.start + i)
    }
    fn invalid(&self, i: usize) -> Option<SplineError> {
        self.source.invalid(self.range.start + i)
    }
}

/// Where one curve's samples go in the whole batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveLayout {
    /// Width of the points.
    pub dim: usize,
    /// Number of segments.
    pub segments: usize,
    /// Samples per segment (`t = j / per_segment`); the last segment has
    /// one more. 0 for the other plans, whose rows say where each sample is.
    pub per_segment: u32,
    /// Index of the curve's first sample in the batch.
    pub first_sample: u64,
    /// Number of samples.
    pub samples: u64,
}

impl CurveLayout {
    /// The width curve `i` of `source` has in a layout that leaves it out:
    /// its own where the formats allow it (where not, that may be why it
    /// failed, and where it has no points, one that did not parse, it has
    /// none), else the narrowest, 2, which widens no output's columns. So
    /// a valid curve's own width, and what a shard's csv header takes for
    /// the curves beyond it, whether they fail or not.
    #[must_use]
    pub fn left_out_dim(source: &dyn CurveSource, i: usize) -> usize {
        Some(source.dim(i)).filter(|d| (2..=4).contains(d) && source.point_count(i) > 0).unwrap_or(2)
    }

    /// The segment and `t` of the curve's sample `k`, for a uniform plan;
    /// `None` past its samples (a curve left out has none), and for the
    /// other plans (`per_segment` 0), whose rows say where each
    /// sample is ([`Piece::for_each_sample`]). (It divided by zero there.)
    #[must_use]
    pub fn param(&self, k: u64) -> Option<(usize, f64)> {
        let n = u64::from(self.per_segment);
        // Past the samples it extrapolated (k = 1000 of 13: t = 248).
        if n == 0 || k >= self.samples {
            return None;
        }
        let segment = (k / n).min(self.segments.saturating_sub(1) as u64);
        let j = k - segment * n;
        Some((segment as usize, j as f64 / n as f64))
    }

    /// Calls `f(segment, t)` for each of the curve's samples in order, with
    /// the values of [`CurveLayout::param`]: segment by segment (the last
    /// has one more), without its division per sample, where the count is
    /// the usual `segments · per_segment + 1`. A uniform plan's only: for
    /// the others (`per_segment` 0) it calls `f` for no sample.
    pub fn for_each_param(&self, mut f: impl FnMut(usize, f64)) {
        let n = u64::from(self.per_segment);
        if n > 0 && self.segments > 0 && self.samples == self.segments as u64 * n + 1 {
            for segment in 0..self.segments {
                for j in 0..n + u64::from(segment + 1 == self.segments) {
                    f(segment, j as f64 / n as f64);
                }
            }
        } else {
            for (segment, t) in (0..self.samples).map_while(|k| self.param(k)) {
                f(segment, t);
            }
        }
    }
}

/// Where every curve's samples go: known before anything is evaluated, so
/// headers that give counts can be written first.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Layout {
    /// One entry per curve.
    pub curves: Vec<CurveLayout>,
    /// Samples of the whole batch.
    pub samples: u64,
    /// Whether any curve has a plan other than [`Plan::PerSegment`]: its
    /// pieces then always come with rows.
    pub planned: bool,
}

/// One ordered part of a batch as a sink sees it: whole curves, or a run
/// of one long curve's rows.
#[derive(Debug, Clone)]
pub struct Piece<'a> {
    /// The whole batch's layout.
    pub layout: &'a Layout,
    /// The curves the piece covers (one, for a part of a long curve).
    pub curves: Range<usize>,
    /// False when the piece is part of one curve that spans several pieces.
    pub whole: bool,
    /// Which section of a long curve this pass writes (0 for whole pieces).
    pub section: usize,
    /// The first (last) piece of a long curve's section; true for whole pieces.
    pub first: bool,
    /// See `first`.
    pub last: bool,
    /// Index of the piece's first sample in the batch.
    pub first_sample: u64,
    /// The rows of the piece, their samples back to back from index 0 of
    /// `positions` (absent when the pass does not evaluate).
    pub rows: Option<Rows<'a>>,
    /// The f64 segments of the rows' table, indexed by
    /// [`CurveRange::first_segment`](crate::table::CurveRange::first_segment) plus the segment (present when
    /// [`StreamOptions::segments`] asks for them): what exact output
    /// (Bézier control points) and f64 evaluation start from.
    pub segments: Option<&'a [Segment]>,
    /// Each segment's span in its curve's parameter, `u_{i+1} − u_i` (1
    /// for uniform curves), indexed as [`Piece::segments`] (present when
    /// [`StreamOptions::spans`] asks for them): divide a derivative in `t`
    /// by it for the one in `u`.
    pub spans: Option<&'a [f64]>,
    /// Each curve's knots `u_0 … u_m` (one more than its segments), curve
    /// after curve from the piece's table's first, present with `spans`.
    pub knots: Option<&'a [f64]>,
    /// Positions of the piece's samples (empty when not evaluated).
    pub positions: &'a [Vec4],
    /// First derivatives (in `t`), when asked for.
    pub velocities: Option<&'a [Vec4]>,
    /// Second derivatives (in `t`), when asked for
    /// ([`StreamOptions::second_derivatives`]).
    pub accelerations: Option<&'a [Vec4]>,
    /// Rotation-minimising frames of the f32 samples, when asked for
    /// ([`StreamOptions::frames`]).
    pub frames: Option<&'a [Frame<glam::Vec3>]>,
}

/// Rows of a chunk's table.
#[derive(Debug, Clone)]
pub struct Rows<'a> {
    /// The chunk's table.
    pub table: &'a SegmentTable,
    /// The rows of the piece.
    pub range: Range<usize>,
    /// The batch index of the table's first curve.
    pub first_curve: usize,
    /// Samples `j` of the one row of `range`, when a single segment holds
    /// more samples than a chunk; `None`: all samples of every row.
    pub part: Option<Range<u32>>,
}

impl Rows<'_> {
    /// The samples `j` of row `r` that the piece holds.
    fn samples_of(&self, r: usize) -> Range<u32> {
        self.part.clone().unwrap_or(0..self.table.segments[r].count)
    }
}


impl<'a> Piece<'a> {
    /// Number of samples in the piece.
    #[must_use]
    pub fn samples(&self) -> usize {
        match &self.rows {
            Some(r) => r.table.rows_samples(r.range.clone(), r.part.as_ref()),
            None => {
                let c = &self.layout.curves[self.curves.clone()];
                c.iter().map(|c| c.samples as usize).sum()
            }
        }
    }

    /// The index of segment `segment` of curve `c` in the per-segment
    /// data (needs rows).
    fn row(&self, c: usize, segment: usize) -> Option<usize> {
        let rows = self.rows.as_ref()?;
        Some(rows.table.curves.get(c.checked_sub(rows.first_curve)?)?.first_segment + segment)
    }

    /// Segment `segment` of curve `c`, in f64 (needs rows and
    /// [`Piece::segments`]; `None` without them).
    #[must_use]
    pub fn segment(&self, c: usize, segment: usize) -> Option<&'a Segment> {
        self.segments?.get(self.row(c, segment)?)
    }

    /// The span in `u` of segment `segment` of curve `c` (1 without
    /// [`Piece::spans`]).
    #[must_use]
    pub fn span(&self, c: usize, segment: usize) -> f64 {
        self.spans.zip(self.row(c, segment)).and_then(|(s, r)| s.get(r).copied()).unwrap_or(1.0)
    }

    /// The curve's parameter `u` at `t` of segment `segment` of curve `c`
    /// (`segment + t` without [`Piece::knots`]).
    #[must_use]
    pub fn u(&self, c: usize, segment: usize, t: f64) -> f64 {
        // Curve c's knots follow the m + 1 of each curve before it in the table.
        let at = self.rows.as_ref().zip(self.row(c, segment)).map(|(rows, r)| r + (c - rows.first_curve));
        match self.knots.zip(at).and_then(|(k, i)| Some((*k.get(i)?, *k.get(i + 1)?))) {
            // The end is the next knot itself (given knots: start + span
            // may round off it, 0.8999999999999999 for 0.9).
            Some((_, end)) if t == 1.0 => end,
            Some((start, _)) => start + t * self.span(c, segment),
            None => segment as f64 + t,
        }
    }

    /// Whether every segment of the piece spans 1 in `u` (uniform curves,
    /// or no [`Piece::spans`]): derivatives in `t` are then those in `u`.
    #[must_use]
    pub fn unit_spans(&self) -> bool {
        match (self.spans, &self.rows) {
            (Some(s), Some(rows)) => {
                let curves = &rows.table.curves;
                let c0 = curves.partition_point(|c| c.first_row + c.rows <= rows.range.start);
                let c1 = curves.partition_point(|c| c.first_row < rows.range.end).max(c0);
                curves[c0..c1].iter().all(|c| s[c.first_segment..c.first_segment + c.segments].iter().all(|&x| x == 1.0))
            }
            _ => true,
        }
    }

    /// Whether sample `k` of the piece is the first of curve `c`.
    #[must_use]
    pub fn starts_curve(&self, c: usize, k: usize) -> bool {
        self.first_sample + k as u64 == self.layout.curves[c].first_sample
    }

    /// The part of a whole piece that is curve `c`.
    ///
    /// # Panics
    /// If the piece is part of a long curve (not [`Piece::whole`]) or does
    /// not hold curve `c`: there is no such part (it read past its slices).
    #[must_use]
    pub fn curve(&self, c: usize) -> Piece<'a> {
        assert!(self.whole && self.curves.contains(&c), "Piece::curve({c}) of a piece that is not whole or holds curves {:?} only", self.curves);
        let l = &self.layout.curves[c];
        let start = (l.first_sample - self.first_sample) as usize;
        let evaluated = !self.positions.is_empty();
        let span = |v: &'a [Vec4]| if evaluated { &v[start..start + l.samples as usize] } else { v };
        let rows = self.rows.as_ref().map(|r| {
            let range = &r.table.curves[c - r.first_curve];
            Rows { table: r.table, range: range.first_row..range.first_row + range.rows, first_curve: r.first_curve, part: None }
        });
        let frames = self.frames.map(|f| if evaluated { &f[start..start + l.samples as usize] } else { f });
        Piece { curves: c..c + 1, first_sample: l.first_sample, rows, positions: span(self.positions), velocities: self.velocities.map(span), accelerations: self.accelerations.map(span), frames, ..self.clone() }
    }

    /// Every row of the piece in order: `(curve, segment, samples j, the
    /// row's parameters, index in the piece of its first sample)`; sample
    /// `j` of a row is at `t = param.t(j)`. Needs rows (evaluated pieces
    /// have them).
    pub fn for_each_row(&self, mut f: impl FnMut(usize, usize, Range<u32>, &mut RowParam, usize)) {
        let Some(part) = &self.rows else { return };
        let Rows { table, range: rows, first_curve, .. } = part;
        let mut k = 0;
        let mut ci = table.curves.partition_point(|c| c.first_row + c.rows <= rows.start);
        for r in rows.clone() {
            while table.curves[ci].first_row + table.curves[ci].rows <= r {
                ci += 1;
            }
            let js = part.samples_of(r);
            let n = js.len();
            let segment = table.row_segment(&table.curves[ci], r);
            let mut param = RowParam::new(table, r, self.segment(first_curve + ci, segment));
            f(first_curve + ci, segment, js, &mut param, k);
            k += n;
        }
    }

    /// Every sample of the piece in order: `(curve, segment, t, index in
    /// the piece)`. Needs rows for parts of long curves.
    pub fn for_each_sample(&self, mut f: impl FnMut(usize, usize, f64, usize)) {
        let mut k = 0;
        match &self.rows {
            Some(Rows { .. }) => self.for_each_row(|curve, segment, js, param, _| {
                for j in js {
                    f(curve, segment, param.t(j), k);
                    k += 1;
                }
            }),
            None => {
                for c in self.curves.clone() {
                    self.layout.curves[c].for_each_param(|segment, t| {
                        f(c, segment, t, k);
                        k += 1;
                    });
                }
            }
        }
    }
}

/// `positions` (and `velocities`, alike) cut into consecutive parts of
/// `lengths` elements, which must fit.
fn split_pair<'o, T, U>(lengths: impl Iterator<Item = usize>, positions: &'o mut [T], velocities: Option<&'o mut [U]>) -> Vec<(&'o mut [T], Option<&'o mut [U]>)> {
    let (mut pos_rest, mut vel_rest) = (positions, velocities);
    lengths
        .map(|n| {
            let (p, rest) = std::mem::take(&mut pos_rest).split_at_mut(n);
            pos_rest = rest;
            let v = vel_rest.take().map(|v| {
                let (a, b) = v.split_at_mut(n);
                vel_rest = Some(b);
                a
            });
            (p, v)
        })
        .collect()
}

/// Evaluates `rows` of `table` (or `part` of the one row) on `engine`
/// into `positions` (and `velocities`).
fn evaluate_piece<E>(engine: &Engine<'_>, table: &SegmentTable, rows: Range<usize>, part: Option<&Range<u32>>, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> std::result::Result<(), StreamError<E>> {
    match part {
        // Part of one row: on the CPU whatever the engine (the GPU's
        // rows start at j = 0; the CPU path gives the same bits).
        Some(js) => Ok(cpu::evaluate_row_part(table, rows.start, js.clone(), positions, velocities)?),
        None => evaluate_rows::<E>(engine, table, rows, positions, velocities),
    }
}

/// Which engine, not the GPU context's state.
impl std::fmt::Debug for Engine<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Engine::Cpu => f.write_str("Engine::Cpu"),
            #[allow(unreachable_patterns)]
            _ => f.write_str("Engine::Gpu"),
        }
    }
}

/// Where a stream's chunks are evaluated.
pub enum Engine<'g> {
    /// The CPU path, chunks on all threads of the current rayon pool.
    Cpu,
    /// A GPU context, one chunk at a time (the rows are still built in parallel).
    #[cfg(feature = "gpu")]
    Gpu(Mutex<&'g mut GpuContext>),
    /// Keeps the lifetime without the `gpu` feature.
    #[cfg(not(feature = "gpu"))]
    #[doc(hidden)]
    Never(std::convert::Infallible, std::marker::PhantomData<&'g ()>),
}

/// Why a stream stopped: a curve, the GPU, or the caller's map or sink.
#[derive(Debug, thiserror::Error)]
pub enum StreamError<E> {
    /// A curve of the batch is invalid (the error names it).
    #[error(transparent)]
    Spline(#[from] SplineError),
    /// The GPU failed.
    #[cfg(feature = "gpu")]
    #[error(transparent)]
    Gpu(GpuError),
    /// The map or the sink failed.
    #[error(transparent)]
    Sink(E),
}

#[cfg(feature = "gpu")]
impl<E> From<GpuError> for StreamError<E> {
    fn from(e: GpuError) -> Self {
        match e {
            GpuError::Spline(e) => StreamError::Spline(e),
            e => StreamError::Gpu(e),
        }
    }
}

/// What a stream computes for each piece.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamOptions {
    /// Evaluate the samples (false for passes that need only the layout).
    pub evaluate: bool,
    /// Also first derivatives.
    pub derivatives: bool,
    /// Also second derivatives: computed on the CPU from the chunk's rows
    /// at the evaluators' f32 `t`, whatever the engine.
    pub second_derivatives: bool,
    /// Also each sample's rotation-minimising frame, from the f32 samples
    /// and derivatives (which it evaluates), per curve on the CPU. A curve
    /// longer than a chunk is evaluated once more, in order, for its
    /// frames' state at each piece's start.
    pub frames: bool,
    /// Passes over each long curve's pieces (see [`Piece::section`]).
    pub sections: usize,
    /// Target samples per chunk.
    pub chunk_samples: usize,
    /// Keep each piece's f64 segments ([`Piece::segments`]); pieces then
    /// have rows even when they are not evaluated.
    pub segments: bool,
    /// Give each piece its rows' spans in `u` ([`Piece::spans`]).
    pub spans: bool,
}

impl StreamOptions {
    /// Evaluated positions, one section, [`CHUNK_SAMPLES`] per chunk.
    pub const DEFAULT: StreamOptions = StreamOptions { evaluate: true, derivatives: false, second_derivatives: false, frames: false, sections: 1, chunk_samples: CHUNK_SAMPLES, segments: false, spans: false };
}

impl Default for StreamOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A part of the work: whole curves, or rows of one long curve built once.
#[derive(Clone)]
enum Task {
    Curves(Range<usize>),
    Rows { curve: usize, table: Arc<Built>, rows: Range<usize>, part: Option<Range<u32>>, section: usize, first: bool, last: bool, first_sample: u64, piece: usize, frames: Option<Arc<LongFrames>> },
}

/// The frames of a long curve across its pieces: the running product's
/// state before each piece, and the closing twist of a closed curve, from
/// one pass over the curve in order before its pieces run in parallel.
struct LongFrames {
    /// Before piece `p`: the walk, and the chord length from the curve's
    /// start to the piece's first sample.
    starts: Vec<(crate::frames::WalkF32, f32)>,
    twist: Option<crate::frames::TwistF32>,
}

/// A stream's tasks, made a wave at a time, and their results.
struct Waves<'b, 'e> {
    batch: &'b Batch<'b>,
    groups: std::vec::IntoIter<Group>,
    /// The long curve whose tasks are being made.
    long: Option<LongTasks>,
    options: StreamOptions,
    engine: &'b Engine<'e>,
    /// False once the groups are done or a result failed.
    more: bool,
}

/// Where [`Waves`] is in a long curve: its pieces, one pass a section.
struct LongTasks {
    curve: usize,
    built: Arc<Built>,
    pieces: Vec<(Range<usize>, Option<Range<u32>>)>,
    frames: Option<Arc<LongFrames>>,
    section: usize,
    piece: usize,
    at: u64,
}

impl Waves<'_, '_> {
    /// The results of the next `wave` tasks, in order, run in parallel:
    /// empty when none is left. After a failure, the last result is the
    /// first error and no wave follows.
    fn next<T: Send, E: Send>(&mut self, wave: usize, map: &(impl Fn(&Piece<'_>) -> std::result::Result<T, E> + Sync)) -> Vec<std::result::Result<T, StreamError<E>>> {
        let mut tasks = Vec::with_capacity(wave);
        let failed = self.tasks(wave, &mut tasks).err();
        let (batch, engine, options) = (self.batch, self.engine, self.options);
        let mut results: Vec<_> = tasks.par_iter().map(|t| batch.run(t, engine, options, map)).collect();
        if let Some(at) = results.iter().position(std::result::Result::is_err) {
            results.truncate(at + 1);
        } else if let Some(e) = failed {
            results.push(Err(e));
        }
        self.more = !results.is_empty() && results.last().is_some_and(std::result::Result::is_ok);
        results
    }

    /// Fills `tasks` up to `wave`; a long curve that cannot be built (or
    /// framed) ends them with its error.
    fn tasks<E>(&mut self, wave: usize, tasks: &mut Vec<Task>) -> std::result::Result<(), StreamError<E>> {
        let batch = self.batch;
        let sections = self.options.sections.max(1);
        while tasks.len() < wave {
            if let Some(l) = &mut self.long {
                if l.piece == l.pieces.len() {
                    (l.piece, l.at, l.section) = (0, batch.layout.curves[l.curve].first_sample, l.section + 1);
                }
                if l.section >= sections || l.pieces.is_empty() {
                    self.long = None;
                    continue;
                }
                let (rows, part) = l.pieces[l.piece].clone();
                let n = l.built.table.rows_samples(rows.clone(), part.as_ref()) as u64;
                let (first, last) = (l.piece == 0, l.piece + 1 == l.pieces.len());
                tasks.push(Task::Rows { curve: l.curve, table: l.built.clone(), rows, part, section: l.section, first, last, first_sample: l.at, piece: l.piece, frames: l.frames.clone() });
                (l.at, l.piece) = (l.at + n, l.piece + 1);
                continue;
            }
            match self.groups.next() {
                None => return Ok(()),
                Some(Group::Curves(r)) => tasks.push(Task::Curves(r)),
                Some(Group::Long(curve)) => {
                    let built = batch.long_table(curve, &self.options, matches!(self.engine, Engine::Cpu)).map_err(StreamError::Spline)?;
                    let pieces = Batch::row_pieces(&built.table, self.options.chunk_samples.max(1));
                    // Frames run along the curve: their state at each
                    // piece's start, from a pass in order.
                    let frames = if self.options.frames && self.options.evaluate { Some(Arc::new(batch.long_frames(curve, &built, &pieces, self.engine)?)) } else { None };
                    let at = batch.layout.curves[curve].first_sample;
                    self.long = Some(LongTasks { curve, built, pieces, frames, section: 0, piece: 0, at });
                }
            }
        }
        Ok(())
    }
}

/// A group of the chunk plan: consecutive whole curves, or one long curve.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Group {
    Curves(Range<usize>),
    Long(usize),
}

/// A long curve's rows, built once for all its pieces, with its f64
/// segments when the stream keeps them.
struct Built {
    table: SegmentTable,
    segments: Vec<Segment>,
    spans: Vec<f64>,
    knots: Vec<f64>,
}

/// Buffers of one chunk in flight, reused through [`Pool`].
struct Scratch {
    points: Points,
    workspace: Workspace,
    /// The segments of the curve built last or, with `keep_segments`, of
    /// every curve built since [`Scratch::clear`], row for row.
    segments: Vec<Segment>,
    /// Keep every curve's segments (for [`Piece::segments`]); otherwise
    /// each curve reuses the same few, cache-resident, entries.
    keep_segments: bool,
    /// With `keep_spans`, every built curve's segment spans, segment for
    /// segment, and its knots `u_0 … u_m`, curve after curve (for
    /// [`Piece::spans`], [`Piece::knots`]).
    spans: Vec<f64>,
    knots: Vec<f64>,
    keep_spans: bool,
    builder: TableBuilder,
    positions: Vec<Vec4>,
    velocities: Vec<Vec4>,
    accelerations: Vec<Vec4>,
    /// The piece's frames, and one curve's samples for computing them.
    frames: Vec<Frame<glam::Vec3>>,
    frame_input: (Vec<glam::Vec3>, Vec<glam::Vec3>, Vec<Frame<glam::Vec3>>),
    /// An arc-length curve placed straight from its segments.
    direct: crate::arclength::fitted::Direct,
    /// Whether the rows built are evaluated on the CPU: then arc-length
    /// curves take the `t`s `arclength::fitted` places (as `at` rows,
    /// unless the f64 segments are kept for the f64 reference), so that
    /// every CPU path and sink sees the samples `Batch::evaluate` writes;
    /// the GPU's take panels and solve their `t`s themselves.
    cpu: bool,
}

impl Scratch {
    /// Empties the table and its segments for the next chunk.
    fn clear(&mut self) {
        self.builder.clear();
        self.segments.clear();
        self.spans.clear();
        self.knots.clear();
    }
}

/// Scratch buffers handed out to chunks and returned after.
struct Pool(Mutex<Vec<Scratch>>);

impl Pool {
    fn take(&self) -> Scratch {
        self.0.lock().ok().and_then(|mut v| v.pop()).unwrap_or_else(|| Scratch {
            points: Points::empty(),
            workspace: Workspace::default(),
            segments: Vec::new(),
            keep_segments: false,
            spans: Vec::new(),
            knots: Vec::new(),
            keep_spans: false,
            builder: TableBuilder::default(),
            positions: Vec::new(),
            velocities: Vec::new(),
            accelerations: Vec::new(),
            frames: Vec::new(),
            frame_input: (Vec::new(), Vec::new(), Vec::new()),
            direct: Default::default(),
            cpu: true,
        })
    }
    fn put(&self, mut s: Scratch) {
        s.keep_segments = false;
        s.keep_spans = false;
        s.cpu = true;
        if let Ok(mut v) = self.0.lock() {
            v.push(s);
        }
    }
}

/// Chunks a stream maps in parallel at once: four a thread, so that
/// threads that finish early find more.
fn wave() -> usize {
    4 * rayon::current_num_threads().max(1)
}

/// Where curve `i` of `source` goes, its first sample at `first_sample`,
/// from its spec and point count alone (nothing is built).
/// from its spec, its point count and, for plans whose count depends on
/// it, its `length` (nothing is built).
fn curve_layout(source: &dyn CurveSource, i: usize, first_sample: u64, length: f64) -> Result<CurveLayout> {
    // Checked here, before anything is written: the encoders size their
    // columns from the layout's widths.
    let dim = source.dim(i);
    if !(2..=4).contains(&dim) {
        return Err(SplineError::UnsupportedDimension(dim).in_curve(i));
    }
    let spec = source.spec(i);
    spec.unit_normal().map_err(|e| e.in_curve(i))?;
    let segments = spec.spline.segment_count(source.point_count(i));
    // One curve's samples are indexed in 32 bits (by a chunk's table).
    let samples = spec.sampling.count(segments, length).map_err(|e| e.in_curve(i))? as u64;
    Ok(CurveLayout { dim, segments, per_segment: per_segment(&spec.sampling), first_sample, samples })
}

/// [`CurveLayout::per_segment`] of a plan.
fn per_segment(plan: &Plan) -> u32 {
    plan.uniform_sampling().map_or(0, |s| s.per_segment())
}

/// What curve `i`'s sample count depends on besides its plan, with
/// buffers to reuse: its arc length in f64 as the table builder sums it
/// (0 for an empty curve) for spacing plans, its rows' sample count for
/// tolerance plans (built as the stream builds them), else 0.
fn curve_measure(source: &dyn CurveSource, i: usize, s: &mut Scratch) -> Result<f64> {
    let plan = &source.spec(i).sampling;
    if !(plan.needs_length() || plan.needs_rows()) {
        return Ok(0.0);
    }
    source.points(i, &mut s.points).map_err(|e| e.in_curve(i))?;
    check_source(source, i, &s.points)?;
    s.segments.clear();
    source.spec(i).spline.segments_into(&s.points, &mut s.workspace, &mut s.segments).map_err(|e| e.in_curve(i))?;
    if plan.needs_rows() {
        s.builder.clear();
        s.builder.push_plan(source.dim(i), &s.segments, plan, Knots::UNIFORM).map_err(|e| source.spec(i).blamed(source.dim(i), e).in_curve(i))?;
        return Ok(s.builder.table.samples as f64);
    }
    Ok(s.segments.iter().map(crate::arclength::segment_length).sum())
}

/// Curve `i`'s points as `source` filled them agree with the counts the
/// layout took from it ([`CurveSource::points`]).
fn check_source(source: &dyn CurveSource, i: usize, points: &Points) -> Result<()> {
    if points.len() != source.point_count(i) {
        return Err(SplineError::PointCounts { counted: source.point_count(i), points: points.len() }.in_curve(i));
    }
    if points.dim() != source.dim(i) {
        return Err(SplineError::DimensionMismatch { what: "the points the source filled".into(), expected: source.dim(i), given: points.dim() }.in_curve(i));
    }
    Ok(())
}

/// [`curve_measure`] of every curve of `source` not `failed`, in
/// parallel; empty when no plan needs one.
fn curve_measures(source: &dyn CurveSource, failed: &[bool], pool: &Pool) -> Result<Vec<f64>> {
    let needs = |i: usize| {
        let plan = &source.spec(i).sampling;
        (plan.needs_length() || plan.needs_rows()) && !failed.get(i).copied().unwrap_or(false)
    };
    if !(0..source.len()).any(needs) {
        return Ok(Vec::new());
    }
    (0..source.len())
        .into_par_iter()
        .map_init(|| pool.take(), |s, i| if needs(i) { curve_measure(source, i, s) } else { Ok(0.0) })
        .collect()
}

/// A group of rows with its part of the outputs ([`Batch`]'s `split`).
type GroupWork<'o, T, U> = (Group, &'o mut [T], Option<&'o mut [U]>);

/// What a task evaluates: the table, its segments, spans and knots, the
/// rows, and the part of a row.
type TaskView<'a> = (&'a SegmentTable, &'a [Segment], &'a [f64], &'a [f64], Range<usize>, Option<Range<u32>>);

/// Its layout's size and the curves left out (its source is a trait object).
impl std::fmt::Debug for Batch<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Batch")
            .field("curves", &self.layout.curves.len())
            .field("samples", &self.layout.samples)
            .field("planned", &self.layout.planned)
            .field("left_out", &self.failed.iter().filter(|&&f| f).count())
            .finish_non_exhaustive()
    }
}

/// Its range (its source is a trait object).
impl std::fmt::Debug for Subset<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subset").field("range", &self.range).finish_non_exhaustive()
    }
}

/// A batch of curves, ready to stream.
pub struct Batch<'s> {
    source: &'s dyn CurveSource,
    layout: Layout,
    pool: Pool,
    /// Curves left out ([`Batch::keep_going`]): they keep their place in
    /// the layout with no segments and no samples.
    failed: Vec<bool>,
}

/// A curve that [`Batch::keep_going`] left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveFailure {
    /// Index of the curve in the source.
    pub curve: usize,
    /// What is wrong with it (the error names the curve).
    pub error: SplineError,
}

impl<'s> Batch<'s> {
    /// The batch of `source`'s curves; computes the layout (fails on a
    /// curve of more than `u32::MAX` samples, or a batch beyond `u64`).
    /// Only curves whose sample count depends on them are built here
    /// (`spacing` plans need the length, `tolerance` plans the rows), and
    /// fail here if invalid; the others fail when they are evaluated, and
    /// [`Batch::keep_going`] builds every curve up front.
    pub fn new(source: &'s dyn CurveSource) -> Result<Self> {
        Self::with_failed(source, Vec::new())
    }

    /// The batch of `source`'s valid curves, and the invalid ones: every
    /// curve is built once up front, in parallel, and one that fails keeps
    /// its place in the layout with no segments and no samples, so that the
    /// output keeps the source's curve indices. Costs one more build of
    /// every curve than [`Batch::new`].
    pub fn keep_going(source: &'s dyn CurveSource) -> Result<(Self, Vec<CurveFailure>)> {
        const CURVES_PER_TASK: usize = 1024;
        let probe = Self::new_unchecked(source);
        let n = source.len();
        let failures: Vec<CurveFailure> = (0..n.div_ceil(CURVES_PER_TASK))
            .into_par_iter()
            .flat_map_iter(|task| {
                let mut s = probe.pool.take();
                let bad: Vec<CurveFailure> = (task * CURVES_PER_TASK..n.min((task + 1) * CURVES_PER_TASK))
                    .filter_map(|i| {
                        if let Some(e) = source.invalid(i) {
                            return Some(CurveFailure { curve: i, error: e.in_curve(i) });
                        }
                        s.clear();
                        let length = curve_measure(source, i, &mut s);
                        s.clear();
                        length.and_then(|l| curve_layout(source, i, 0, l)).and_then(|_| probe.build_curve(i, &mut s)).err().map(|error| CurveFailure { curve: i, error })
                    })
                    .collect();
                probe.pool.put(s);
                bad
            })
            .collect();
        let mut failed = vec![false; source.len()];
        for f in &failures {
            failed[f.curve] = true;
        }
        Ok((Self::with_failed(source, failed)?, failures))
    }

    /// Leaves `curves` out too, as [`Batch::keep_going`] leaves out invalid
    /// ones: each keeps its place in the layout with no segments and no
    /// samples, and the samples after it move up. For curves that are valid
    /// but that an output format cannot hold, found from the layout (the
    /// encoders' `Encoder::cannot_hold`); nothing is built. An index past
    /// the batch's curves is an error, and then none is left out (one was
    /// ignored: an index of another batch's curves, say).
    pub fn leave_out(&mut self, curves: impl IntoIterator<Item = usize>) -> Result<()> {
        let n = self.layout.curves.len();
        let curves: Vec<usize> = curves.into_iter().collect();
        if let Some(&c) = curves.iter().find(|&&c| c >= n) {
            return Err(SplineError::OutOfTable { what: "curves", start: c, end: c.saturating_add(1), len: n });
        }
        self.failed.resize(n, false);
        for c in curves {
            self.failed[c] = true;
            let l = &mut self.layout.curves[c];
            (l.segments, l.samples) = (0, 0);
        }
        let mut next = 0;
        for l in &mut self.layout.curves {
            l.first_sample = next;
            next += l.samples;
        }
        self.layout.samples = next;
        Ok(())
    }

    /// Whether every curve the batch evaluates (those with samples) has
    /// segments of span 1 in `u` by its construction
    /// ([`Spline::has_unit_spans`]): its derivatives in `t` are then those
    /// in `u`, and none overflows as they are written. A check of the
    /// specs alone; nothing is built.
    #[must_use]
    pub fn unit_spans(&self) -> bool {
        self.layout.curves.iter().enumerate().all(|(i, c)| c.samples == 0 || self.source.spec(i).spline.has_unit_spans())
    }

    /// Chunks that [`Batch::stream`] holds at most at once, whatever the
    /// batch: a wave of them being mapped and the wave before it, going
    /// through the sink, and one more, kept as headroom for the memory
    /// checks that count on this bound.
    #[must_use]
    pub fn chunks_in_flight() -> usize {
        2 * wave() + 1
    }

    /// Samples that [`Batch::stream`] with `options` holds at most at once
    /// in its chunks: [`Batch::chunks_in_flight`] of
    /// [`StreamOptions::chunk_samples`] each, or fewer where this batch's
    /// pieces hold fewer in all (each long curve's once a section, and one
    /// piece more for its frames' pass in order).
    #[must_use]
    pub fn samples_in_flight(&self, options: &StreamOptions) -> u64 {
        let chunk = options.chunk_samples.max(1) as u64;
        let sections = options.sections.max(1) as u64;
        let curves = &self.layout.curves;
        let pieces = curves.iter().map(|c| if c.samples > chunk { c.samples.saturating_mul(sections) } else { c.samples }).fold(0, u64::saturating_add);
        let frames_pass = if options.frames && curves.iter().any(|c| c.samples > chunk) { chunk } else { 0 };
        pieces.saturating_add(frames_pass).min((Self::chunks_in_flight() as u64).saturating_mul(chunk))
    }

    /// A batch for building curves only (no layout).
    fn new_unchecked(source: &'s dyn CurveSource) -> Self {
        Batch { source, layout: Layout::default(), pool: Pool(Mutex::new(Vec::new())), failed: Vec::new() }
    }

    fn with_failed(source: &'s dyn CurveSource, failed: Vec<bool>) -> Result<Self> {
        let mut curves = Vec::new();
        crate::error::reserve(&mut curves, source.len(), "the batch's layout")?;
        let pool = Pool(Mutex::new(Vec::new()));
        let lengths = curve_measures(source, &failed, &pool)?;
        let mut next = 0u64;
        let mut planned = false;
        for i in 0..source.len() {
            let spec = source.spec(i);
            planned |= spec.sampling.uniform_sampling().is_none();
            if failed.get(i).copied().unwrap_or(false) {
                let dim = CurveLayout::left_out_dim(source, i);
                curves.push(CurveLayout { dim, segments: 0, per_segment: per_segment(&spec.sampling), first_sample: next, samples: 0 });
                continue;
            }
            if let Some(e) = source.invalid(i) {
                return Err(e.in_curve(i));
            }
            let c = curve_layout(source, i, next, lengths.get(i).copied().unwrap_or(0.0))?;
            curves.push(c);
            next = next.checked_add(c.samples).ok_or(SplineError::TooManySamples { samples: u64::MAX, max: u64::MAX })?;
        }
        Ok(Batch { source, layout: Layout { curves, samples: next, planned }, pool: Pool(Mutex::new(Vec::new())), failed })
    }

    /// Where every sample goes.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Consecutive curves of about `chunk` samples, and every curve longer
    /// than that on its own.
    fn groups(&self, chunk: usize) -> Vec<Group> {
        let mut groups = Vec::new();
        let mut start = 0;
        let mut samples = 0u64;
        for (i, c) in self.layout.curves.iter().enumerate() {
            if c.samples > chunk as u64 {
                if start < i {
                    groups.push(Group::Curves(start..i));
                }
                groups.push(Group::Long(i));
                start = i + 1;
                samples = 0;
                continue;
            }
            if samples + c.samples > chunk as u64 && start < i {
                groups.push(Group::Curves(start..i));
                start = i;
                samples = 0;
            }
            samples += c.samples;
        }
        if start < self.layout.curves.len() {
            groups.push(Group::Curves(start..self.layout.curves.len()));
        }
        groups
    }

    /// Builds the rows of curves `range` into `s.builder` (cleared first).
    fn build(&self, range: Range<usize>, s: &mut Scratch) -> Result<()> {
        s.clear();
        for i in range {
            self.build_curve(i, s)?;
        }
        Ok(())
    }

    fn build_curve(&self, i: usize, s: &mut Scratch) -> Result<()> {
        self.build_curve_with(i, s, false)
    }

    /// [`Batch::build_curve`] for a curve longer than a chunk: the rows of
    /// a uniform plan are built on all threads.
    fn build_long_curve(&self, i: usize, s: &mut Scratch) -> Result<()> {
        self.build_curve_with(i, s, true)
    }

    fn build_curve_with(&self, i: usize, s: &mut Scratch, long: bool) -> Result<()> {
        let spec = self.source.spec(i);
        let dim = self.source.dim(i);
        if self.failed.get(i).copied().unwrap_or(false) {
            s.builder.push_empty(dim);
            if s.keep_spans {
                // A curve of no segments has one knot.
                s.knots.push(0.0);
            }
            return Ok(());
        }
        self.source.points(i, &mut s.points).map_err(|e| e.in_curve(i))?;
        check_source(self.source, i, &s.points)?;
        // The curve's knots: kept for the pieces, or needed to place `at` samples.
        let knots_at = s.spans.len();
        let at = matches!(spec.sampling, Plan::At(_));
        if s.keep_spans || at {
            spec.spline.spans_into(&s.points, &mut s.spans).map_err(|e| e.in_curve(i))?;
            if s.keep_spans {
                // Every knot, the last too: a given last knot is the u of
                // the curve's end, which start + span may round off.
                let spans = &s.spans[knots_at..];
                Knots { start: spec.spline.knot_start(), spans, values: spec.spline.knot_values() }.push_knots(spans.len(), &mut s.knots);
            }
        }
        let r = self.push_rows(spec, dim, s, long, knots_at, self.layout.curves.get(i).map(|c| c.samples));
        if !s.keep_spans {
            s.spans.truncate(knots_at);
        }
        r.map_err(|e| spec.blamed(dim, e).in_curve(i))?;
        // The layout sized the outputs: rows that disagree with it (points
        // changed since, in a source that reads live memory) would write
        // past a piece's part of the output.
        if let Some(c) = self.layout.curves.get(i) {
            let now = s.builder.table.curves.last().map_or(0, |built| built.samples as u64);
            if now != c.samples {
                return Err(SplineError::SourceChanged { laid_out: c.samples, now }.in_curve(i));
            }
        }
        Ok(())
    }

    /// The rows of the curve whose points `s` holds (its spans from
    /// `knots_at`, for `at` plans).
    fn push_rows(&self, spec: &Spec, dim: usize, s: &mut Scratch, long: bool, knots_at: usize, samples: Option<u64>) -> Result<()> {
        let Scratch { points, workspace, segments, keep_segments, spans, builder, direct, cpu, .. } = s;
        // A long global spline's rows straight from its points and
        // tangents, without its f64 segments in memory (unless kept).
        if let (true, false, Spline::Global(ends @ GlobalEnds::Ends { .. }), Some(u)) = (long, *keep_segments, &spec.spline, spec.sampling.uniform_sampling()) {
            let m = spec.spline.segment_count(points.len());
            if m >= crate::table::PARALLEL_ROWS {
                crate::tangents::global::global_tangents_into(points, ends, &mut workspace.tangents)?;
                let (r, t) = (points.as_slice(), &workspace.tangents[..]);
                return builder.push_long_with(dim, m, crate::basis::Basis::Hermite, |k| Segment::hermite(r[k], r[k + 1], t[k], t[k + 1]), u);
            }
        }
        // A uniform cardinal spline's rows straight from its windows of
        // points: making its f64 segments was 15 % of the hair batch's
        // profile, and writing and reading them back more.
        if let (false, Spline::Cardinal { tension, ends, parametrization }, Some(u)) = (*keep_segments, &spec.spline, spec.sampling.uniform_sampling()) {
            if parametrization.is_uniform() {
                let w = crate::cardinal::Windows::new(points, *tension, ends)?;
                return if long {
                    builder.push_long_with(dim, w.count, crate::basis::Basis::Cardinal { s: w.s }, |i| w.segment(i), u)
                } else {
                    builder.push_with(dim, w.count, |i| w.segment(i), u)
                };
            }
        }
        if !*keep_segments {
            segments.clear();
        }
        let start = segments.len();
        spec.spline.segments_into(points, workspace, segments)?;
        let segments = &segments[start..];
        // An arc-length curve evaluated on the CPU in f32: the `t`s that
        // `Batch::evaluate` places, as rows of one sample each. (With its
        // f64 segments kept, a sink may evaluate the f64 reference, whose
        // rows find their own `t`s.)
        if let (true, true, false, Some(n)) = (spec.sampling.by_length(), *cpu, *keep_segments, samples.filter(|&n| n <= CHUNK_SAMPLES as u64)) {
            if direct.place(builder, segments, &spec.sampling, n as usize)? {
                return builder.push_given(dim, segments, &direct.rows, &direct.ts, &direct.ends);
            }
        }
        match spec.sampling.uniform_sampling() {
            Some(u) if long => builder.push_long_curve(dim, segments, u),
            Some(u) => builder.push_curve(dim, segments, u),
            None => builder.push_plan(dim, segments, &spec.sampling, Knots { start: spec.spline.knot_start(), spans: &spans[knots_at..], values: spec.spline.knot_values() }),
        }
    }

    /// The rows of one long curve, built once for all its pieces, with
    /// its segments and spans if `options` asks for them.
    fn long_table(&self, curve: usize, options: &StreamOptions, cpu: bool) -> Result<Arc<Built>> {
        let mut s = self.pool.take();
        s.clear();
        (s.keep_segments, s.keep_spans, s.cpu) = (options.segments, options.spans, cpu);
        let r = self.build_long_curve(curve, &mut s);
        let table = std::mem::take(&mut s.builder.table);
        let segments = if options.segments { std::mem::take(&mut s.segments) } else { Vec::new() };
        let spans = std::mem::take(&mut s.spans);
        let knots = std::mem::take(&mut s.knots);
        self.pool.put(s);
        r.map(|()| Arc::new(Built { table, segments, spans, knots }))
    }

    /// The state of a long curve's frames before each of its `pieces`, and
    /// its closing twist: the pieces evaluated in order (on `engine`, as
    /// the stream evaluates them, so that the samples are the same), the
    /// walk run through them. Frames cost a long curve two evaluations.
    fn long_frames<E>(&self, curve: usize, built: &Built, pieces: &[(Range<usize>, Option<Range<u32>>)], engine: &Engine<'_>) -> std::result::Result<LongFrames, StreamError<E>> {
        use crate::frames::{TwistF32, WalkF32};
        let spec = self.source.spec(curve);
        let table = &built.table;
        let mut s = self.pool.take();
        let result = (|| {
            let each = |s: &mut Scratch, p: usize| -> std::result::Result<usize, StreamError<E>> {
                let (rows, part) = &pieces[p];
                let n = table.rows_samples(rows.clone(), part.as_ref());
                if s.positions.len() < n {
                    s.positions.resize(n, Vec4::ZERO);
                }
                if s.velocities.len() < n {
                    s.velocities.resize(n, Vec4::ZERO);
                }
                evaluate_piece::<E>(engine, table, rows.clone(), part.as_ref(), &mut s.positions[..n], Some(&mut s.velocities[..n]))?;
                Ok(n)
            };
            // The first tangent: the first derivative with a direction, else the chord's.
            let (mut first_good, mut ends) = (None, (None, None));
            for p in 0..pieces.len() {
                let n = each(&mut s, p)?;
                if n == 0 {
                    continue;
                }
                ends = (ends.0.or(Some(s.positions[0].truncate())), Some(s.positions[n - 1].truncate()));
                first_good = s.velocities[..n].iter().find_map(|d| d.truncate().try_normalize());
                if first_good.is_some() {
                    break;
                }
            }
            let chord = match ends {
                (Some(a), Some(b)) => (b - a).try_normalize(),
                _ => None,
            };
            let mut walk = WalkF32::start(first_good.or(chord).unwrap_or(glam::Vec3::X), spec.frame_normal());
            let (mut along, mut first, mut last) = (0.0f32, None, None);
            let mut starts = Vec::with_capacity(pieces.len());
            for p in 0..pieces.len() {
                let n = each(&mut s, p)?;
                for k in 0..n {
                    // The chord length to this sample from the last (the
                    // walk's), recorded with the state at the piece's first.
                    let x = s.positions[k].truncate();
                    if let Some(a) = walk.last {
                        along += TwistF32::chord(x - a);
                    }
                    if k == 0 {
                        starts.push((walk, along));
                    }
                    let f = walk.step(x, s.velocities[k].truncate());
                    first.get_or_insert(f);
                    last = Some(f);
                }
                if n == 0 {
                    starts.push((walk, along));
                }
            }
            let twist = match (spec.returns_to_start(), first, last) {
                (true, Some(a), Some(b)) => Some(TwistF32::new(a, b, along)),
                _ => None,
            };
            Ok(LongFrames { starts, twist })
        })();
        self.pool.put(s);
        result
    }

    /// The pieces of a long curve's rows, each of at most `chunk` samples:
    /// runs of whole rows, and a row of more samples than that in parts.
    fn row_pieces(table: &SegmentTable, chunk: usize) -> Vec<(Range<usize>, Option<Range<u32>>)> {
        let mut pieces = Vec::new();
        let (mut start, mut samples) = (0, 0usize);
        for (r, row) in table.segments.iter().enumerate() {
            let count = row.count as usize;
            if (samples + count > chunk || count > chunk) && start < r {
                pieces.push((start..r, None));
                (start, samples) = (r, 0);
            }
            if count > chunk {
                let step = chunk.max(1) as u32;
                let mut j = 0;
                while j < row.count {
                    let end = row.count.min(j.saturating_add(step));
                    pieces.push((r..r + 1, Some(j..end)));
                    j = end;
                }
                (start, samples) = (r + 1, 0);
                continue;
            }
            samples += count;
        }
        if start < table.segments.len() {
            pieces.push((start..table.segments.len(), None));
        }
        pieces
    }

    fn evaluate_group(&self, group: &Group, pos: &mut [Vec4], vel: Option<&mut [Vec4]>) -> Result<()> {
        match group {
            Group::Curves(range) => {
                let mut s = self.pool.take();
                let r = self.evaluate_curves::<true>(range.clone(), &mut s, pos, vel);
                self.pool.put(s);
                r
            }
            Group::Long(curve) => {
                // Built into pooled buffers, so repeated calls reuse them.
                let mut s = self.pool.take();
                s.clear();
                let r = self.build_long_curve(*curve, &mut s).and_then(|()| cpu::evaluate(&s.builder.table, pos, vel));
                self.pool.put(s);
                r
            }
        }
    }
}

impl Batch<'_> {
    /// Whether curve `i` is evaluated straight from its segments where
    /// the caller asks for samples only ([`Batch::evaluate`],
    /// [`Batch::evaluate_packed`]): an arc-length plan, whose rows the
    /// CPU does not need (docs/math.md#arc-length).
    fn direct(&self, i: usize) -> bool {
        self.source.spec(i).sampling.by_length() && !self.failed.get(i).copied().unwrap_or(false)
    }

    /// Curves `range` into `pos` (and `vel`), which hold exactly their
    /// samples: each arc-length curve straight from its segments, the runs
    /// of other curves between them through their rows. Errors in curve
    /// order.
    fn evaluate_curves<const NT: bool>(&self, range: Range<usize>, s: &mut Scratch, pos: &mut [Vec4], mut vel: Option<&mut [Vec4]>) -> Result<()> {
        // The run of curves through rows pending, and its first sample.
        let (mut run, mut at, mut k) = (range.start, 0, 0);
        for i in range.clone() {
            let n = self.layout.curves[i].samples as usize;
            if self.direct(i) {
                self.rows_into::<NT>(run..i, s, &mut pos[at..k], vel.as_deref_mut().map(|v| &mut v[at..k]))?;
                if !self.evaluate_direct::<NT>(i, s, &mut pos[k..k + n], vel.as_deref_mut().map(|v| &mut v[k..k + n]))? {
                    self.rows_into::<NT>(i..i + 1, s, &mut pos[k..k + n], vel.as_deref_mut().map(|v| &mut v[k..k + n]))?;
                }
                (run, at) = (i + 1, k + n);
            }
            k += n;
        }
        self.rows_into::<NT>(run..range.end, s, &mut pos[at..k], vel.map(|v| &mut v[at..k]))?;
        if NT {
            cpu::fence();
        }
        Ok(())
    }

    /// Curves `range` through their rows into `pos` (and `vel`).
    fn rows_into<const NT: bool>(&self, range: Range<usize>, s: &mut Scratch, pos: &mut [Vec4], vel: Option<&mut [Vec4]>) -> Result<()> {
        if range.is_empty() {
            return Ok(());
        }
        self.build(range, s)?;
        let t = &s.builder.table;
        cpu::evaluate_rows(t, 0..t.segments.len(), pos, vel, NT)
    }

    /// Arc-length curve `i`'s samples straight from its f64 segments into
    /// `pos` (and `vel`), which hold exactly its samples: each sample's
    /// `t` by `arclength::fitted`, then the rows' evaluation at it.
    /// `Ok(false)` where the plan counts otherwise along the lengths found
    /// there: the caller takes its rows.
    fn evaluate_direct<const NT: bool>(&self, i: usize, s: &mut Scratch, pos: &mut [Vec4], mut vel: Option<&mut [Vec4]>) -> Result<bool> {
        let spec = self.source.spec(i);
        let dim = self.source.dim(i);
        self.source.points(i, &mut s.points).map_err(|e| e.in_curve(i))?;
        check_source(self.source, i, &s.points)?;
        let Scratch { points, workspace, segments, builder, direct: d, .. } = s;
        segments.clear();
        let placed = spec.spline.segments_into(points, workspace, segments).and_then(|()| d.place(builder, segments, &spec.sampling, pos.len()));
        if !placed.map_err(|e| spec.blamed(dim, e).in_curve(i))? {
            return Ok(false);
        }
        let mut k0 = 0;
        for (r, &k1) in d.ends.iter().enumerate() {
            if k1 > k0 {
                let origin = Vec4::from_array(d.rows[r].origin);
                cpu::row_at::<NT>(&d.coefficients[r], origin, &d.ts[k0..k1], &mut pos[k0..k1], vel.as_deref_mut().map(|v| &mut v[k0..k1]));
            }
            k0 = k1;
        }
        Ok(true)
    }
}

// The parallel drivers.
impl Batch<'_> {
    /// Evaluates every sample into `positions` (and `velocities`), which
    /// must hold exactly [`Layout::samples`]: the chunks run in parallel,
    /// each straight into its part of the slice.
    pub fn evaluate(&self, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> Result<()> {
        let total = usize::try_from(self.layout.samples).map_err(|_| SplineError::TooManySamples { samples: self.layout.samples, max: usize::MAX as u64 })?;
        cpu::check_len(total, positions.len())?;
        if let Some(v) = &velocities {
            cpu::check_len(total, v.len())?;
        }
        let work = self.split(self.groups(SLICE_CHUNK_SAMPLES), 1, positions, velocities);
        // The first error in curve order wins, as a serial run would report.
        let results: Vec<Result<()>> = work.into_par_iter().map(|(g, p, v)| self.evaluate_group(&g, p, v)).collect();
        results.into_iter().collect()
    }

    /// Each group with its part of the outputs (`per_sample` values per
    /// sample of each): the positions, and the derivatives or frames.
    fn split<'o, T, U>(&self, groups: Vec<Group>, per_sample: usize, positions: &'o mut [T], velocities: Option<&'o mut [U]>) -> Vec<GroupWork<'o, T, U>> {
        let lengths = groups.iter().map(|group| {
            per_sample
                * match group {
                    Group::Curves(r) => self.layout.curves[r.clone()].iter().map(|c| c.samples as usize).sum(),
                    Group::Long(c) => self.layout.curves[*c].samples as usize,
                }
        });
        let parts = split_pair(lengths, positions, velocities);
        groups.into_iter().zip(parts).map(|(group, (p, v))| (group, p, v)).collect()
    }

    /// Evaluates every sample into packed arrays of `dim` floats per sample
    /// (the first `dim` components: 2, 3 or 4; a NumPy `(S, dim)` array),
    /// which must hold exactly `dim ·` [`Layout::samples`] floats. Chunks of
    /// about [`CHUNK_SAMPLES`] run in parallel, each evaluated into pooled,
    /// cache-resident buffers and packed from there into its part of the
    /// output, so the samples cross memory once. Same samples as
    /// [`Batch::evaluate`].
    pub fn evaluate_packed(&self, dim: usize, positions: &mut [f32], velocities: Option<&mut [f32]>) -> Result<()> {
        self.evaluate_packed_unless(dim, positions, velocities, &|| false).map(|_| ())
    }

    /// [`Batch::evaluate_packed`], which stops early once `stop()` is true:
    /// each chunk asks it before it starts, so that another thread can
    /// cancel the call (the Python package's Ctrl-C). Returns whether every
    /// chunk was evaluated; after a stop, the outputs hold the chunks done.
    pub fn evaluate_packed_unless(&self, dim: usize, positions: &mut [f32], velocities: Option<&mut [f32]>, stop: &(dyn Fn() -> bool + Sync)) -> Result<bool> {
        if !(2..=4).contains(&dim) {
            return Err(SplineError::UnsupportedDimension(dim));
        }
        let total = usize::try_from(self.layout.samples).map_err(|_| SplineError::TooManySamples { samples: self.layout.samples, max: usize::MAX as u64 })?;
        let need = total.checked_mul(dim).ok_or(SplineError::TooManySamples { samples: self.layout.samples, max: (usize::MAX / dim) as u64 })?;
        cpu::check_floats(need, positions.len())?;
        if let Some(v) = &velocities {
            cpu::check_floats(need, v.len())?;
        }
        let work = self.split(self.groups(CHUNK_SAMPLES), dim, positions, velocities);
        let stopped = std::sync::atomic::AtomicBool::new(false);
        let stop = || stop() && { stopped.store(true, std::sync::atomic::Ordering::Relaxed); true };
        let results: Vec<Result<()>> = work.into_par_iter().map(|(g, p, v)| self.evaluate_group_packed(&g, dim, p, v, &stop)).collect();
        results.into_iter().collect::<Result<()>>()?;
        Ok(!stopped.into_inner())
    }

    fn evaluate_group_packed(&self, group: &Group, dim: usize, pos: &mut [f32], vel: Option<&mut [f32]>, stop: &(dyn Fn() -> bool + Sync)) -> Result<()> {
        if let Group::Long(curve) = group {
            return self.evaluate_long_packed(*curve, dim, pos, vel, stop);
        }
        if stop() {
            return Ok(());
        }
        let mut s = self.pool.take();
        let r = self.evaluate_in_scratch(group, pos.len() / dim, vel.is_some(), None, &mut s, true).map(|n| {
            pack(&s.positions[..n], pos, dim);
            if let Some(out) = vel {
                pack(&s.velocities[..n], out, dim);
            }
        });
        self.pool.put(s);
        r
    }

    /// A long curve's samples packed: its rows built once, then evaluated
    /// in pieces of at most [`CHUNK_SAMPLES`] in parallel, each through
    /// pooled scratch, so that the scratch stays the size of a chunk
    /// whatever the curve's (evaluated whole, a curve of 4·10⁷ samples
    /// took 640 MB of scratch beside its output, and aborted when that
    /// could not be had). The same bits as the whole curve's evaluation.
    fn evaluate_long_packed(&self, curve: usize, dim: usize, pos: &mut [f32], vel: Option<&mut [f32]>, stop: &(dyn Fn() -> bool + Sync)) -> Result<()> {
        if stop() {
            return Ok(());
        }
        let built = self.long_table(curve, &StreamOptions { evaluate: true, ..StreamOptions::DEFAULT }, true)?;
        let table = &built.table;
        let pieces = Self::row_pieces(table, CHUNK_SAMPLES);
        let parts = split_pair(pieces.iter().map(|(rows, part)| dim * table.rows_samples(rows.clone(), part.as_ref())), pos, vel);
        let results: Vec<Result<()>> = pieces
            .into_par_iter()
            .zip(parts)
            .map(|((rows, part), (p, v))| {
                if stop() {
                    return Ok(());
                }
                let n = p.len() / dim;
                let mut s = self.pool.take();
                if s.positions.len() < n {
                    s.positions.resize(n, Vec4::ZERO);
                }
                if v.is_some() && s.velocities.len() < n {
                    s.velocities.resize(n, Vec4::ZERO);
                }
                let derivatives = v.is_some().then(|| &mut s.velocities[..n]);
                let r = match &part {
                    Some(js) => cpu::evaluate_row_part(table, rows.start, js.clone(), &mut s.positions[..n], derivatives),
                    None => cpu::evaluate_rows(table, rows, &mut s.positions[..n], derivatives, false),
                }
                .map(|()| {
                    pack(&s.positions[..n], p, dim);
                    if let Some(out) = v {
                        pack(&s.velocities[..n], out, dim);
                    }
                });
                self.pool.put(s);
                r
            })
            .collect();
        results.into_iter().collect()
    }

    /// Builds `group` and evaluates its `n` samples: the positions into
    /// `into` when given, else into the scratch buffer `s.positions`, and
    /// the derivatives (when asked for) into `s.velocities`, through the
    /// cache for what follows; returns `n`. With `direct`, whole curves'
    /// arc-length samples straight from their segments
    /// ([`Batch::evaluate_curves`]; the bits their rows give).
    fn evaluate_in_scratch(&self, group: &Group, n: usize, derivatives: bool, into: Option<&mut [Vec4]>, s: &mut Scratch, direct: bool) -> Result<usize> {
        if into.is_none() && s.positions.len() < n {
            s.positions.resize(n, Vec4::ZERO);
        }
        if derivatives && s.velocities.len() < n {
            s.velocities.resize(n, Vec4::ZERO);
        }
        // The outputs out of the scratch while the curves are built in it.
        let (mut positions, mut velocities) = (std::mem::take(&mut s.positions), std::mem::take(&mut s.velocities));
        let p = match into {
            Some(p) => &mut p[..n],
            None => &mut positions[..n],
        };
        let v = derivatives.then(|| &mut velocities[..n]);
        let r = match group {
            Group::Curves(range) if direct => self.evaluate_curves::<false>(range.clone(), s, p, v),
            Group::Curves(range) => self.rows_into::<false>(range.clone(), s, p, v),
            Group::Long(curve) => {
                s.clear();
                self.build_curve(*curve, s).and_then(|()| cpu::evaluate(&s.builder.table, p, v))
            }
        };
        (s.positions, s.velocities) = (positions, velocities);
        r?;
        Ok(n)
    }

    /// Streams the batch through `map` (in parallel, one call per piece,
    /// on pooled buffers, in the current rayon pool) into `sink` (on the
    /// calling thread, in order). `map` must not itself run rayon work
    /// that could steal another piece. A caller that is a thread of the
    /// pool runs the pool's other jobs while it waits for a wave, so it
    /// must not hold a lock that they take. Stops at the first error, in
    /// batch order.
    pub fn stream<T, E>(
        &self,
        engine: &Engine<'_>,
        options: StreamOptions,
        map: impl Fn(&Piece<'_>) -> std::result::Result<T, E> + Sync,
        mut sink: impl FnMut(T) -> std::result::Result<(), E>,
    ) -> std::result::Result<(), StreamError<E>>
    where
        T: Send,
        E: Send,
    {
        let wave = wave();
        let mut waves = Waves { batch: self, groups: self.groups(options.chunk_samples.max(1)).into_iter(), long: None, options, engine, more: true };
        let map = &map;
        let mut ready: Vec<std::result::Result<T, StreamError<E>>> = Vec::new();
        let mut result = Ok(());
        // Wave k + 1 is computed in the current pool while the caller
        // sinks wave k; the scope's end waits by running the pool's work,
        // so a caller that is itself a worker blocks no one (a producer
        // thread and a channel deadlocked callers on every worker, and
        // ran `map` in the global pool, whatever the caller's).
        loop {
            let mut next = Vec::new();
            rayon::in_place_scope(|scope| {
                if waves.more {
                    let (waves, next) = (&mut waves, &mut next);
                    scope.spawn(move |_| *next = waves.next(wave, map));
                }
                for r in ready.drain(..) {
                    if let Err(e) = r.and_then(|t| sink(t).map_err(StreamError::Sink)) {
                        result = Err(e);
                        break;
                    }
                }
            });
            if result.is_err() || next.is_empty() {
                return result;
            }
            ready = next;
        }
    }

    /// The frames of whole curves `curves`, whose samples (from batch
    /// sample `first_sample`) are `positions` with derivatives `v`, into
    /// `out`: runs of [`crate::frames::lanes`] open curves of one length
    /// in vector lanes, the others one at a time (the same bits), with
    /// `scratch` for those.
    fn frame_curves(&self, curves: Range<usize>, first_sample: u64, positions: &[Vec4], v: &[Vec4], out: &mut [Frame<glam::Vec3>], scratch: &mut (Vec<glam::Vec3>, Vec<glam::Vec3>, Vec<Frame<glam::Vec3>>)) {
        let layout = &self.layout;
        let lanes = crate::frames::lanes();
        let mut c = curves.start;
        while c < curves.end {
            let l = &layout.curves[c];
            let at = (l.first_sample - first_sample) as usize;
            let len = l.samples as usize;
            if len == 0 {
                // A curve left out (Batch::keep_going): no frames to make.
                c += 1;
                continue;
            }
            let spec = self.source.spec(c);
            // Open curves of one length, `lanes` at a time (the same bits);
            // a run shorter than that (the end of a chunk) fills the other
            // lanes with its first curve again, framed into scratch, and
            // one of eight or fewer takes eight lanes.
            let run = (c..curves.end.min(c + lanes)).take_while(|&k| layout.curves[k].samples == l.samples && !self.source.spec(k).returns_to_start()).count();
            if run >= 2 {
                if run > crate::frames::LANES {
                    self.frame_run::<{ crate::frames::WIDE_LANES }>(c, run, at, len, positions, v, out, &mut scratch.2);
                } else {
                    self.frame_run::<{ crate::frames::LANES }>(c, run, at, len, positions, v, out, &mut scratch.2);
                }
                c += run;
                continue;
            }
            let (p, d, one) = scratch;
            p.clear();
            d.clear();
            one.clear();
            p.extend(positions[at..at + len].iter().map(|q| q.truncate()));
            d.extend(v[at..at + len].iter().map(|q| q.truncate()));
            crate::frames::rotation_minimizing_f32(p, d, spec.frame_normal(), spec.returns_to_start(), one);
            out[at..at + len].copy_from_slice(one);
            c += 1;
        }
    }

    /// The frames of the `run` (at most `L`) open curves of `len` samples
    /// from curve `c`, whose samples start at `at`, in `L` lanes: those
    /// past the run frame the first curve again, into `pad`.
    #[allow(clippy::too_many_arguments)]
    fn frame_run<const L: usize>(&self, c: usize, run: usize, at: usize, len: usize, positions: &[Vec4], v: &[Vec4], out: &mut [Frame<glam::Vec3>], pad: &mut Vec<Frame<glam::Vec3>>) {
        let normals = std::array::from_fn(|k| if k < run { self.source.spec(c + k).frame_normal() } else { None });
        let curve = |k: usize| {
            let start = at + if k < run { k * len } else { 0 };
            start..start + len
        };
        let p: [&[Vec4]; L] = std::array::from_fn(|k| &positions[curve(k)]);
        let d: [&[Vec4]; L] = std::array::from_fn(|k| &v[curve(k)]);
        pad.resize((L - run) * len, Frame { tangent: glam::Vec3::ZERO, normal: glam::Vec3::ZERO, binormal: glam::Vec3::ZERO });
        let (mut real, mut extra) = (out[at..at + run * len].chunks_mut(len), pad.chunks_mut(len));
        let outs: [&mut [Frame<glam::Vec3>]; L] = std::array::from_fn(|k| if k < run { real.next() } else { extra.next() }.expect("one per lane"));
        crate::frames::rotation_minimizing_lanes(p, d, normals, outs);
    }

    /// Evaluates every sample's position and rotation-minimising frame
    /// (docs/math.md#frames) into `positions` and `frames`, which must each
    /// hold [`Layout::samples`]: chunks of about [`CHUNK_SAMPLES`] in
    /// parallel, each evaluated into its part of the positions (through
    /// the cache) and a pooled buffer of derivatives, and framed from
    /// there while both are in cache. The frames of
    /// [`StreamOptions::frames`], bit for bit.
    pub fn evaluate_frames(&self, positions: &mut [Vec4], frames: &mut [Frame<glam::Vec3>]) -> Result<()> {
        let total = usize::try_from(self.layout.samples).map_err(|_| SplineError::TooManySamples { samples: self.layout.samples, max: usize::MAX as u64 })?;
        cpu::check_len(total, positions.len())?;
        cpu::check_len(total, frames.len())?;
        let work = self.split(self.groups(CHUNK_SAMPLES), 1, positions, Some(frames));
        let results: Vec<Result<()>> = work
            .into_par_iter()
            .map(|(g, p, f)| {
                let mut s = self.pool.take();
                let f = f.expect("frames");
                // The positions straight into the output, through the cache,
                // where the frames read them back at once.
                let r = self.evaluate_in_scratch(&g, p.len(), true, Some(&mut *p), &mut s, false).map(|n| {
                    let curves = match g {
                        Group::Curves(r) => r,
                        Group::Long(c) => c..c + 1,
                    };
                    let first = self.layout.curves.get(curves.start).map_or(0, |c| c.first_sample);
                    let Scratch { velocities, frame_input, .. } = &mut s;
                    self.frame_curves(curves, first, p, &velocities[..n], f, frame_input);
                });
                self.pool.put(s);
                r
            })
            .collect();
        results.into_iter().collect()
    }

    /// Builds, evaluates and maps one task on pooled buffers.
    fn run<T, E>(&self, task: &Task, engine: &Engine<'_>, options: StreamOptions, map: &(impl Fn(&Piece<'_>) -> std::result::Result<T, E> + Sync)) -> std::result::Result<T, StreamError<E>> {
        let mut s = self.pool.take();
        let result = self.run_with(task, engine, options, map, &mut s);
        self.pool.put(s);
        result
    }

    fn run_with<T, E>(
        &self,
        task: &Task,
        engine: &Engine<'_>,
        options: StreamOptions,
        map: &(impl Fn(&Piece<'_>) -> std::result::Result<T, E> + Sync),
        s: &mut Scratch,
    ) -> std::result::Result<T, StreamError<E>> {
        let layout = &self.layout;
        let (curves, whole, section, first, last, first_sample) = match task {
            Task::Curves(r) => (r.clone(), true, 0, true, true, layout.curves.get(r.start).map_or(layout.samples, |c| c.first_sample)),
            Task::Rows { curve, section, first, last, first_sample, .. } => (*curve..*curve + 1, false, *section, *first, *last, *first_sample),
        };
        if !options.evaluate && !options.segments && !options.spans && whole && !layout.planned {
            return map(&Piece { layout, curves, whole, section, first, last, first_sample, rows: None, segments: None, spans: None, knots: None, positions: &[], velocities: None, accelerations: None, frames: None }).map_err(StreamError::Sink);
        }
        if let Task::Curves(r) = task {
            (s.keep_segments, s.keep_spans, s.cpu) = (options.segments, options.spans, matches!(engine, Engine::Cpu));
            self.build(r.clone(), s)?;
        }
        let Scratch { builder, segments, spans, knots, positions, velocities, accelerations, frames, frame_input, .. } = s;
        let (table, segments, spans, knots, rows, part): TaskView<'_> = match task {
            Task::Curves(_) => (&builder.table, segments, spans, knots, 0..builder.table.segments.len(), None),
            Task::Rows { table, rows, part, .. } => (&table.table, &table.segments, &table.spans, &table.knots, rows.clone(), part.clone()),
        };
        let segments = options.segments.then_some(segments);
        let (spans, knots) = if options.spans { (Some(spans), Some(knots)) } else { (None, None) };
        let n = table.rows_samples(rows.clone(), part.as_ref());
        let mut vel = None;
        if options.evaluate {
            if positions.len() < n {
                positions.resize(n, Vec4::ZERO);
            }
            // Frames are made from the derivatives: evaluated for them too.
            let derivatives = options.derivatives || options.frames;
            if derivatives && velocities.len() < n {
                velocities.resize(n, Vec4::ZERO);
            }
            vel = derivatives.then(|| &mut velocities[..n]);
            evaluate_piece::<E>(engine, table, rows.clone(), part.as_ref(), &mut positions[..n], vel.as_deref_mut())?;
        }
        let mut acc = None;
        if options.evaluate && options.second_derivatives {
            if accelerations.len() < n {
                accelerations.resize(n, Vec4::ZERO);
            }
            cpu::accelerations(table, rows.clone(), part.clone(), &mut accelerations[..n])?;
            acc = Some(&accelerations[..n]);
        }
        let mut piece_frames = None;
        if options.evaluate && options.frames {
            let v = vel.as_deref().expect("frames evaluate derivatives");
            if let Task::Rows { piece, frames: Some(long), .. } = task {
                // A piece of a long curve: from the walk's state at its start.
                let (p, _, _) = &mut *frame_input;
                p.clear();
                p.extend(positions[..n].iter().map(|q| q.truncate()));
                let (mut walk, along) = long.starts[*piece];
                frames.clear();
                frames.extend(p.iter().zip(&v[..n]).map(|(&x, d)| walk.step(x, d.truncate())));
                if let Some(twist) = long.twist {
                    twist.turn(p, along, frames);
                }
            } else {
                let zero = Frame { tangent: glam::Vec3::ZERO, normal: glam::Vec3::ZERO, binormal: glam::Vec3::ZERO };
                frames.clear();
                frames.resize(n, zero);
                self.frame_curves(curves.clone(), first_sample, &positions[..n], &v[..n], frames, frame_input);
            }
            piece_frames = Some(&frames[..]);
        }
        let positions = if options.evaluate { &positions[..n] } else { &[][..] };
        let first_curve = match task {
            Task::Curves(r) => r.start,
            Task::Rows { curve, .. } => *curve,
        };
        let rows = Some(Rows { table, range: rows, first_curve, part });
        let vel = if options.derivatives { vel.map(|v| &*v) } else { None };
        map(&Piece { layout, curves, whole, section, first, last, first_sample, rows, segments, spans, knots, positions, velocities: vel, accelerations: acc, frames: piece_frames }).map_err(StreamError::Sink)
    }
}

/// Copies the first `dim` components (2, 3 or 4) of each sample of `from`
/// into `to`, `dim` floats per sample.
///
/// On x86-64 the output goes out with non-temporal stores (it is written
/// once and not read back soon, as [`cpu::evaluate_rows`]' streaming mode):
/// without them each output line is also read before it is written, which
/// costs about a fifth of the hair workload's time.
pub fn pack(from: &[Vec4], to: &mut [f32], dim: usize) {
    match dim {
        2 => pack_dim::<2>(from, to),
        3 => pack_dim::<3>(from, to),
        _ => pack_dim::<4>(from, to),
    }
}

fn pack_dim<const D: usize>(from: &[Vec4], to: &mut [f32]) {
    let n = from.len().min(to.len() / D);
    let scalar = |to: &mut [f32], k: usize| to[k * D..k * D + D].copy_from_slice(&from[k].to_array()[..D]);
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_loadu_ps, _mm_sfence, _mm_stream_ps};
        // Scalar samples until the output is 16-byte aligned (at most 3).
        let mut k = 0;
        while k < n.min(4) && !(to[k * D..].as_ptr() as usize).is_multiple_of(16) {
            scalar(to, k);
            k += 1;
        }
        if (to[(k * D).min(to.len())..].as_ptr() as usize).is_multiple_of(16) {
            // Four samples are D whole 16-byte lines.
            while k + 4 <= n {
                let mut line = [0f32; 16];
                for j in 0..4 {
                    line[j * D..j * D + D].copy_from_slice(&from[k + j].to_array()[..D]);
                }
                let out = &mut to[k * D..k * D + 4 * D];
                for q in 0..D {
                    // SAFETY: `out` holds 4·D floats from a 16-byte aligned
                    // start, so line q (4 floats at 4q) is in bounds and aligned.
                    unsafe { _mm_stream_ps(out.as_mut_ptr().add(4 * q), _mm_loadu_ps(line.as_ptr().add(4 * q))) };
                }
                k += 4;
            }
            // SAFETY: orders the streaming stores before what follows.
            unsafe { _mm_sfence() };
        }
        for k in k..n {
            scalar(to, k);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for k in 0..n {
        scalar(to, k);
    }
}

/// Evaluates `rows` of `table` on the engine into `pos` (and `vel`).
fn evaluate_rows<E>(engine: &Engine<'_>, table: &SegmentTable, rows: Range<usize>, pos: &mut [Vec4], vel: Option<&mut [Vec4]>) -> std::result::Result<(), StreamError<E>> {
    match engine {
        Engine::Cpu => Ok(cpu::evaluate_rows(table, rows, pos, vel, false)?),
        #[cfg(feature = "gpu")]
        Engine::Gpu(ctx) => {
            let sub;
            let t = if rows.start == 0 && rows.end == table.segments.len() {
                table
            } else {
                sub = table.rows(rows)?;
                &sub
            };
            // A poisoned lock means another chunk panicked; the context is still usable.
            let mut ctx = ctx.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            Ok(ctx.evaluate(t, pos, vel)?)
        }
        #[cfg(not(feature = "gpu"))]
        Engine::Never(never, _) => match *never {},
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cardinal::{CardinalEnds, End};
    use crate::parametrization::Parametrization;
    use crate::kochanek::{Tcb, TcbParams};
    use crate::tangents::{EndCondition, GlobalEnds};
    use crate::workload::walk;
    use crate::Curve;

    /// Curves of every kind, some long, with their flat points and counts.
    fn mixed() -> (Vec<f64>, Vec<u32>, Vec<Spec>) {
        let kinds = [
            Spline::CATMULL_ROM,
            Spline::Global(GlobalEnds::both(EndCondition::NotAKnot)),
            Spline::Cardinal { tension: 0.4, ends: CardinalEnds::Closed, parametrization: Parametrization::Uniform },
            Spline::KochanekBartels { params: TcbParams::Uniform(Tcb::new(0.1, -0.2, 0.3)), ends: CardinalEnds::Relaxed },
            Spline::Global(GlobalEnds::Closed),
            Spline::Cardinal { tension: -0.5, ends: CardinalEnds::Open, parametrization: Parametrization::Uniform },
            Spline::Cardinal { tension: 0.2, ends: CardinalEnds::PerEnd { start: End::Reflected, end: End::Relaxed }, parametrization: Parametrization::Uniform },
        ];
        let (mut flat, mut counts, mut specs) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..60 {
            let n = if i % 17 == 5 { 700 } else { 4 + i % 9 };
            for p in walk(n, i as u64) {
                flat.extend_from_slice(&p.to_array()[..3]);
            }
            counts.push(n as u32);
            specs.push(Spec { spline: kinds[i % kinds.len()].clone(), sampling: Plan::uniform(1 + (i % 5) as u32 * 3).unwrap(), normal: None });
        }
        (flat, counts, specs)
    }

    /// The samples of the per-curve API: curves, one table, `cpu::evaluate`.
    fn reference(flat: &[f64], counts: &[u32], specs: &[Spec]) -> (Vec<Vec4>, Vec<Vec4>) {
        let mut at = 0;
        let curves: Vec<Curve> = counts
            .iter()
            .zip(specs)
            .map(|(&n, s)| {
                let rows: Vec<&[f64]> = flat[at * 3..(at + n as usize) * 3].chunks(3).collect();
                at += n as usize;
                s.spline.build(&Points::from_rows(&rows).unwrap()).unwrap()
            })
            .collect();
        let table = SegmentTable::from_curves(curves.iter().zip(specs.iter().map(|s| s.sampling.uniform_sampling().unwrap()))).unwrap();
        let mut pos = vec![Vec4::ZERO; table.samples];
        let mut vel = vec![Vec4::ZERO; table.samples];
        cpu::evaluate(&table, &mut pos, Some(&mut vel)).unwrap();
        (pos, vel)
    }

    /// The probe finds a shape option that overflows f32 on its own, as
    /// the overflow with its value, in every width; it passes an ordinary
    /// spec, and refuses a width the batch has none of.
    #[test]
    fn the_probe_blames_the_options_that_overflow_on_their_own() {
        let spec = |tension: f64| Spec::new(Spline::Cardinal { tension, ends: CardinalEnds::Duplicate, parametrization: Parametrization::Uniform }, Plan::uniform(4).unwrap());
        for dim in 2..=4 {
            assert!(spec(0.5).probe(dim).is_ok(), "{dim}");
            match spec(-1e300).probe(dim) {
                Err(SplineError::Overflow { value, .. }) => assert!(value > 1e290, "{dim}: {value}"),
                other => panic!("{dim}: {other:?}"),
            }
            assert_eq!(Spec::probe_points(dim).unwrap().dim(), dim);
        }
        assert!(matches!(spec(0.5).probe(5), Err(SplineError::UnsupportedDimension(5))));
    }

    #[test]
    fn batch_evaluate_equals_the_per_curve_path_bitwise() {
        let (flat, counts, specs) = mixed();
        let (want_p, want_v) = reference(&flat, &counts, &specs);
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        assert_eq!(batch.layout().samples as usize, want_p.len());
        let mut pos = vec![Vec4::ZERO; want_p.len()];
        let mut vel = vec![Vec4::ZERO; want_p.len()];
        batch.evaluate(&mut pos, Some(&mut vel)).unwrap();
        assert!(pos == want_p && vel == want_v);
    }

    /// Streamed in chunks of every size, with long curves split into pieces
    /// and sections, the samples come out in order and bit-identical.
    #[test]
    fn batch_stream_in_any_chunk_size_gives_the_same_samples_in_order() {
        let (flat, counts, specs) = mixed();
        let (want_p, want_v) = reference(&flat, &counts, &specs);
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        for chunk in [1, 7, 100, 1000, CHUNK_SAMPLES] {
            for sections in [1, 2] {
                let options = StreamOptions { evaluate: true, derivatives: true, second_derivatives: false, frames: false, sections, chunk_samples: chunk, segments: false, spans: false };
                let mut got: Vec<Vec<(u64, Vec4, Vec4)>> = vec![Vec::new(); sections];
                let mut whole = 0;
                batch
                    .stream(&Engine::Cpu, options, |p| Ok::<_, ()>((p.section, p.whole, p.first_sample, p.positions.to_vec(), p.velocities.unwrap().to_vec())), |(section, w, first, pos, vel)| {
                        whole += usize::from(w);
                        // Whole pieces carry every section at once.
                        let sections: Vec<usize> = if w { (0..got.len()).collect() } else { vec![section] };
                        for s in sections {
                            for (k, (p, v)) in pos.iter().zip(&vel).enumerate() {
                                got[s].push((first + k as u64, *p, *v));
                            }
                        }
                        Ok(())
                    })
                    .unwrap();
                // Chunks of one sample split every curve; larger ones keep short curves whole.
                assert_eq!(whole > 0, chunk > 1, "chunk {chunk}");
                for g in &got {
                    assert_eq!(g.len(), want_p.len(), "chunk {chunk}");
                    for (k, (i, p, v)) in g.iter().enumerate() {
                        assert_eq!(*i as usize, k, "chunk {chunk}: out of order");
                        assert!(*p == want_p[k] && *v == want_v[k], "chunk {chunk}, sample {k}");
                    }
                }
            }
        }
    }

    /// What a stream holds at once (its mapped pieces not yet through the
    /// sink) is within `samples_in_flight`, which is the batch's own
    /// samples when it has fewer than the chunks in flight hold.
    #[test]
    fn samples_in_flight_bound_what_a_stream_holds() {
        use std::sync::atomic::{AtomicU64, Ordering::SeqCst};
        let (flat, counts, specs) = mixed();
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        for (chunk, sections) in [(1, 1), (64, 1), (64, 2), (1000, 2), (CHUNK_SAMPLES, 1)] {
            let options = StreamOptions { chunk_samples: chunk, sections, ..StreamOptions::DEFAULT };
            let (live, most) = (AtomicU64::new(0), AtomicU64::new(0));
            let held = |p: &Piece<'_>| {
                let n = p.samples() as u64;
                most.fetch_max(live.fetch_add(n, SeqCst) + n, SeqCst);
                Ok::<_, ()>(n)
            };
            batch.stream(&Engine::Cpu, options, held, |n| {
                live.fetch_sub(n, SeqCst);
                Ok(())
            }).unwrap();
            let bound = batch.samples_in_flight(&options);
            assert!(most.load(SeqCst) <= bound, "chunk {chunk}, sections {sections}: {} held, bound {bound}", most.load(SeqCst));
            assert!(bound <= Batch::chunks_in_flight() as u64 * chunk as u64, "chunk {chunk}");
        }
        let whole = StreamOptions { chunk_samples: 1 << 30, ..StreamOptions::DEFAULT };
        assert_eq!(batch.samples_in_flight(&whole), batch.layout().samples);
    }

    /// A curve left out after the layout gives the samples of the others,
    /// in their places moved up, as if it had failed.
    #[test]
    fn leave_out_keeps_the_other_curves_samples() {
        let (flat, counts, specs) = mixed();
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let all = Batch::new(&source).unwrap();
        let mut some = Batch::new(&source).unwrap();
        some.leave_out([5, 9]).unwrap();
        // An index past the curves is an error, and leaves none out.
        let mut none = Batch::new(&source).unwrap();
        assert_eq!(none.leave_out([3, all.layout().curves.len()]), Err(SplineError::OutOfTable { what: "curves", start: all.layout().curves.len(), end: all.layout().curves.len() + 1, len: all.layout().curves.len() }));
        assert_eq!(none.layout().samples, all.layout().samples);
        assert_eq!(none.leave_out([usize::MAX]).unwrap_err().to_string(), format!("curves {}..{} lie beyond the {} there are", usize::MAX, usize::MAX, all.layout().curves.len()));
        let gone = |c: usize| all.layout().curves[c].first_sample..all.layout().curves[c].first_sample + all.layout().curves[c].samples;
        let (a, b) = (all.layout(), some.layout());
        assert_eq!(b.samples, a.samples - gone(5).count() as u64 - gone(9).count() as u64);
        assert!(b.curves[5].samples == 0 && b.curves[9].samples == 0 && b.curves[5].segments == 0 && b.curves[5].dim == a.curves[5].dim);
        let mut want = vec![Vec4::ZERO; a.samples as usize];
        all.evaluate(&mut want, None).unwrap();
        let want: Vec<Vec4> = want.iter().enumerate().filter(|(k, _)| !gone(5).contains(&(*k as u64)) && !gone(9).contains(&(*k as u64))).map(|(_, p)| *p).collect();
        let mut got = vec![Vec4::ZERO; b.samples as usize];
        some.evaluate(&mut got, None).unwrap();
        assert!(got == want);
        for chunk in [7, 1000] {
            let mut streamed = Vec::new();
            some.stream(&Engine::Cpu, StreamOptions { chunk_samples: chunk, ..StreamOptions::DEFAULT }, |p| Ok::<_, ()>(p.positions.to_vec()), |p| {
                streamed.extend(p);
                Ok(())
            })
            .unwrap();
            assert!(streamed == want, "chunk {chunk}");
        }
    }

    #[test]
    fn batch_stream_reports_the_first_bad_curve() {
        let (mut flat, counts, specs) = mixed();
        // A NaN in curve 9 and too few points nowhere else: curve 9 is named.
        let start: usize = counts[..9].iter().map(|&c| c as usize).sum();
        flat[(start + 1) * 3 + 2] = f64::NAN;
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let e = batch.stream(&Engine::Cpu, StreamOptions { chunk_samples: 50, ..StreamOptions::DEFAULT }, |_| Ok::<_, std::io::Error>(()), |()| Ok(())).unwrap_err();
        assert_eq!(e.to_string(), "curve 9: point 1 has a non-finite coordinate 2: NaN");
        let mut pos = vec![Vec4::ZERO; batch.layout().samples as usize];
        assert!(matches!(batch.evaluate(&mut pos, None), Err(SplineError::Curve { curve: 9, .. })));
    }

    /// Curves long enough for the parallel row builder give the rows and
    /// samples of the per-curve path, and its first error.
    #[test]
    fn batch_long_curves_build_rows_in_parallel_with_the_same_result() {
        let n = 40_000;
        let mut flat: Vec<f64> = walk(n, 5).iter().flat_map(|p| p.to_array()[..3].to_vec()).collect();
        let specs = vec![
            Spec { spline: Spline::Global(GlobalEnds::NATURAL), sampling: Plan::uniform(2).unwrap(), normal: None },
            Spec { spline: Spline::CATMULL_ROM, sampling: Plan::uniform(3).unwrap(), normal: None },
        ];
        flat.extend_from_within(..);
        let counts = [n as u32, n as u32];
        let (want_p, want_v) = reference(&flat, &counts, &specs);
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let mut pos = vec![Vec4::ZERO; want_p.len()];
        let mut vel = vec![Vec4::ZERO; want_p.len()];
        batch.evaluate(&mut pos, Some(&mut vel)).unwrap();
        assert!(pos == want_p && vel == want_v);
        // Two points far beyond f32 in the second curve: the first is named.
        let at = (n + 30_000) * 3;
        flat[at] = 1e300;
        flat[at + 3 * 5000] = 1e300;
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let e = batch.evaluate(&mut pos, None).unwrap_err();
        let SplineError::Curve { curve: 1, source } = e else { panic!("{e}") };
        assert!(matches!(*source, SplineError::Overflow { segment: 29_998, .. }), "{source}");
        // In the global spline, whose long rows are built from its points
        // and tangents without its f64 segments: the error of the path
        // that keeps them (a stream with `segments`).
        flat[20_000 * 3 + 1] = 1e300;
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let fused = batch.evaluate(&mut pos, None).unwrap_err();
        let kept = StreamOptions { segments: true, ..StreamOptions::DEFAULT };
        let Err(StreamError::Spline(with_segments)) = batch.stream(&Engine::Cpu, kept, |_| Ok::<_, ()>(()), |_| Ok(())) else { panic!("no error") };
        assert_eq!(fused, with_segments);
        assert!(matches!(fused, SplineError::Curve { curve: 0, .. }), "{fused}");
    }

    /// A subset's samples are the whole batch's samples of its curves,
    /// and its errors name the source's curve.
    #[test]
    fn subset_gives_the_whole_batchs_samples_of_its_range() {
        let (mut flat, counts, specs) = mixed();
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let whole = Batch::new(&source).unwrap();
        let mut all = vec![Vec4::ZERO; whole.layout().samples as usize];
        whole.evaluate(&mut all, None).unwrap();
        for (a, b) in [(0, 60), (0, 0), (7, 13), (20, 40), (59, 60)] {
            let sub = Subset::new(&source, a..b).unwrap();
            let batch = Batch::new(&sub).unwrap();
            let mut got = vec![Vec4::ZERO; batch.layout().samples as usize];
            batch.evaluate(&mut got, None).unwrap();
            let from = whole.layout().curves.get(a).map_or(all.len(), |c| c.first_sample as usize);
            assert!(got[..] == all[from..from + got.len()], "{a}..{b}");
        }
        assert!(Subset::new(&source, 50..61).is_err());
        let start: usize = counts[..12].iter().map(|&c| c as usize).sum();
        flat[start * 3] = f64::NAN;
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let sub = Subset::new(&source, 10..20).unwrap();
        let batch = Batch::new(&sub).unwrap();
        let mut got = vec![Vec4::ZERO; batch.layout().samples as usize];
        let e = sub.source_error(batch.evaluate(&mut got, None).unwrap_err());
        assert!(e.to_string().starts_with("curve 12: point 0"), "{e}");
    }

    #[test]
    fn evaluate_packed_equals_evaluate() {
        let (flat, counts, specs) = mixed();
        let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let n = batch.layout().samples as usize;
        let (mut pos, mut vel) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
        batch.evaluate(&mut pos, Some(&mut vel)).unwrap();
        for dim in [2, 3, 4] {
            let (mut p, mut v) = (vec![0f32; n * dim], vec![0f32; n * dim]);
            batch.evaluate_packed(dim, &mut p, Some(&mut v)).unwrap();
            for k in 0..n {
                assert!(p[k * dim..(k + 1) * dim] == pos[k].to_array()[..dim] && v[k * dim..(k + 1) * dim] == vel[k].to_array()[..dim], "dim {dim}, sample {k}");
            }
        }
        assert!(batch.evaluate_packed(3, &mut vec![0f32; n * 3 - 1], None).is_err());
    }

    /// `evaluate_packed_unless`: never stopped, the bits of
    /// `evaluate_packed` and true; stopped from the start, no chunk
    /// evaluated and false; stopped after some chunks, those written.
    #[test]
    fn evaluate_packed_unless_stops_between_chunks() {
        // About five chunks, and one curve longer than a chunk (its pieces ask too).
        let mut flat = Vec::new();
        for p in walk(200 * 100 + 5000, 3) {
            flat.extend_from_slice(&p.to_array()[..3]);
        }
        let counts: Vec<u32> = std::iter::repeat_n(100, 200).chain([5000]).collect();
        let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(8).unwrap());
        let source = FlatCurves::new(&flat, 3, &counts, Specs::One(&spec)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let n = batch.layout().samples as usize;
        let mut want = vec![0f32; n * 3];
        batch.evaluate_packed(3, &mut want, None).unwrap();
        let mut got = vec![0f32; n * 3];
        assert!(batch.evaluate_packed_unless(3, &mut got, None, &|| false).unwrap());
        assert!(got == want);
        let mut got = vec![f32::NAN; n * 3];
        assert!(!batch.evaluate_packed_unless(3, &mut got, None, &|| true).unwrap());
        assert!(got.iter().all(|x| x.is_nan()));
        // Stopped after the first question: at most the chunks already asked are written.
        let asked = std::sync::atomic::AtomicUsize::new(0);
        let mut got = vec![f32::NAN; n * 3];
        let all = batch.evaluate_packed_unless(3, &mut got, None, &|| asked.fetch_add(1, std::sync::atomic::Ordering::Relaxed) > 0).unwrap();
        let written = got.iter().zip(&want).filter(|(g, w)| g == w).count();
        assert!(!all && written > 0 && written < n * 3, "{written} of {}", n * 3);
        assert!(got.iter().zip(&want).all(|(g, w)| g.is_nan() || g == w));
    }

    /// Curves longer than a chunk are packed piece by piece: many rows,
    /// one row of more samples than a chunk, and an arc-length plan, each
    /// with the bits of `evaluate`.
    #[test]
    fn long_curves_are_packed_in_pieces_with_the_same_bits() {
        let mut flat = Vec::new();
        for p in walk(3000, 7).into_iter().chain(walk(2, 8)).chain(walk(40, 9)) {
            flat.extend_from_slice(&p.to_array()[..3]);
        }
        let specs = [
            Spec::new(Spline::CATMULL_ROM, Plan::uniform(16).unwrap()),
            Spec::new(Spline::CATMULL_ROM, Plan::uniform(100_000).unwrap()),
            Spec::new(Spline::CATMULL_ROM, Plan::ArcLength(70_001)),
        ];
        let source = FlatCurves::new(&flat, 3, &[3000, 2, 40], Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        assert!(batch.layout().curves.iter().all(|c| c.samples as usize > CHUNK_SAMPLES));
        let n = batch.layout().samples as usize;
        let (mut pos, mut vel) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
        batch.evaluate(&mut pos, Some(&mut vel)).unwrap();
        let (mut p, mut v) = (vec![0f32; n * 3], vec![0f32; n * 3]);
        batch.evaluate_packed(3, &mut p, Some(&mut v)).unwrap();
        for k in 0..n {
            assert!(p[k * 3..k * 3 + 3] == pos[k].to_array()[..3] && v[k * 3..k * 3 + 3] == vel[k].to_array()[..3], "sample {k}");
        }
    }

    /// Every width and every alignment of the output, short and long runs.
    #[test]
    fn pack_copies_the_first_components_at_any_alignment() {
        let from: Vec<Vec4> = (0..37).map(|i| Vec4::new(i as f32, i as f32 + 0.25, i as f32 + 0.5, i as f32 + 0.75)).collect();
        for dim in [2, 3, 4] {
            for skip in 0..4 {
                for n in [0, 1, 3, 4, 5, 8, 37] {
                    let mut buf = vec![-1f32; skip + n * dim + 2];
                    pack(&from[..n], &mut buf[skip..skip + n * dim], dim);
                    let want: Vec<f32> = from[..n].iter().flat_map(|v| v.to_array()[..dim].to_vec()).collect();
                    assert_eq!(&buf[skip..skip + n * dim], &want[..], "dim {dim}, skip {skip}, n {n}");
                    assert!(buf[..skip].iter().chain(&buf[skip + n * dim..]).all(|&x| x == -1.0));
                }
            }
        }
    }

    #[test]
    fn flat_curves_check_counts_widths_and_specs() {
        let spec = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::uniform(2).unwrap(), normal: None };
        let flat = [0.0f32; 12];
        assert!(FlatCurves::new(&flat, 3, &[2, 2], Specs::One(&spec)).is_ok());
        assert!(FlatCurves::new(&flat, 3, &[2, 3], Specs::One(&spec)).is_err());
        assert!(FlatCurves::new(&flat, 5, &[2], Specs::One(&spec)).is_err());
        assert!(FlatCurves::new(&flat[..11], 3, &[2, 2], Specs::One(&spec)).is_err());
        assert!(FlatCurves::new(&flat, 3, &[2, 2], Specs::PerCurve(std::slice::from_ref(&spec))).is_err());
    }
}
