//! The segment table: a batch of curves flattened into the rows that both
//! evaluators consume (the GPU upload and its CPU mirror).
//!
//! Each row holds the geometry `G` relative to the segment's start point,
//! computed in f64 and rounded to f32 once, so that coordinates of 10⁶ keep
//! their precision (docs/gpu.md#precision); the row's basis index into a
//! table of matrices; and where its samples go (`first_sample`, `count`) and
//! which `t` they take (`t = j / divisor`). Non-uniform or adaptive plans only
//! change how these last fields are filled in.

use bytemuck::{Pod, Zeroable};
use std::collections::HashMap;

use crate::basis::Basis;
use crate::curve::Curve;
use crate::error::{Result, SplineError};
use crate::sampling::{Sampling, MAX_SAMPLES};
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

/// A basis matrix as the shader reads it, row by row. Keep in sync with
/// `Basis` in `shaders/shared/segment.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuBasis {
    /// Row `r` of `M`.
    pub rows: [[f32; 4]; 4],
}

/// Where one curve's segments and samples lie in the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveRange {
    /// Width of the curve's points.
    pub dim: usize,
    /// Index of the curve's first segment row.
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
    /// One row per segment, in curve order; samples are contiguous and in order.
    pub segments: Vec<GpuSegment>,
    /// The distinct basis matrices; index 0 is always `M_H`.
    pub bases: Vec<GpuBasis>,
    /// One entry per curve.
    pub curves: Vec<CurveRange>,
    /// Total number of samples.
    pub samples: usize,
}

/// The largest magnitude whose f32 evaluation cannot overflow (see its use).
const F32_SAFE: f64 = f32::MAX as f64 / 64.0;

fn to_f32(v: glam::DVec4) -> [f32; 4] {
    v.as_vec4().to_array()
}

impl SegmentTable {
    /// The table of `curves`, each sampled with the same plan.
    pub fn new(curves: &[Curve], sampling: Sampling) -> Result<Self> {
        Self::from_curves(curves.iter().map(|c| (c, sampling)))
    }

    /// The table of curves with a sampling plan each.
    pub fn from_curves<'a>(curves: impl IntoIterator<Item = (&'a Curve, Sampling)>) -> Result<Self> {
        let mut builder = TableBuilder::default();
        for (ci, (curve, sampling)) in curves.into_iter().enumerate() {
            builder.push_curve(curve.dim(), curve.segments(), sampling).map_err(|e| e.in_curve(ci))?;
        }
        Ok(builder.table)
    }
}

impl SegmentTable {
    /// A table of the consecutive `rows` alone, their samples renumbered
    /// from 0, as one curve (for evaluating part of a long curve).
    #[must_use]
    pub fn rows(&self, rows: std::ops::Range<usize>) -> SegmentTable {
        let mut segments = self.segments[rows].to_vec();
        let base = segments.first().map_or(0, |s| s.first_sample);
        let mut samples = 0usize;
        for s in &mut segments {
            s.first_sample -= base;
            samples += s.count as usize;
        }
        let dim = self.curves.first().map_or(4, |c| c.dim);
        let curves = vec![CurveRange { dim, first_segment: 0, segments: segments.len(), first_sample: 0, samples }];
        SegmentTable { segments, bases: self.bases.clone(), curves, samples }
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
        self.table.curves.clear();
        self.table.samples = 0;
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
        let info = BasisInfo { index, matrix, entries: matrix.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs())) };
        self.last = Some((basis, info));
        info
    }

    /// Appends a curve with no rows and no samples: one left out of a
    /// batch that keeps going past invalid curves.
    pub fn push_empty(&mut self, dim: usize) {
        let (first_segment, first_sample) = (self.table.segments.len(), self.table.samples);
        self.table.curves.push(CurveRange { dim, first_segment, segments: 0, first_sample, samples: 0 });
    }

    /// Appends the rows of one curve, sampled with `sampling`. Errors name
    /// the segment, not the curve (the caller knows which curve it is).
    /// Checks every segment: finite geometry whose f32 evaluation cannot
    /// overflow.
    pub fn push_curve(&mut self, dim: usize, segments: &[Segment], sampling: Sampling) -> Result<()> {
        if self.table.bases.is_empty() {
            self.basis(Basis::Hermite);
        }
        let m = segments.len();
        let next = self.table.samples as u64;
        let samples = sampling.count(m)? as u64;
        if next + samples > MAX_SAMPLES {
            return Err(SplineError::TooManySamples { samples: next + samples, max: MAX_SAMPLES });
        }
        let first_segment = self.table.segments.len();
        self.table.curves.push(CurveRange { dim, first_segment, segments: m, first_sample: next as usize, samples: samples as usize });
        self.table.segments.reserve(m);
        let mut next = next as u32;
        for (i, seg) in segments.iter().enumerate() {
            let info = self.basis(seg.basis);
            let (origin, g) = seg.relative_geometry();
            if let Err(value) = check_f32_range(seg, &info, origin, &g) {
                self.table.curves.pop();
                self.table.segments.truncate(first_segment);
                return Err(SplineError::Overflow { segment: i, value });
            }
            let count = sampling.segment_count(i, m);
            self.table.segments.push(GpuSegment {
                geometry: g.map(to_f32),
                origin: to_f32(origin),
                basis: info.index,
                first_sample: next,
                count,
                divisor: sampling.per_segment(),
            });
            next += count;
        }
        self.table.samples = next as usize;
        Ok(())
    }
}

/// Curves of at least this many segments have their rows built in
/// parallel (a long global spline, a dense path).
const PARALLEL_ROWS: usize = 1 << 14;

impl TableBuilder {
    /// [`TableBuilder::push_curve`] for one long curve: the rows are built
    /// on all threads when the curve has one basis and at least
    /// `PARALLEL_ROWS` segments; the same rows and the same first error.
    pub fn push_long_curve(&mut self, dim: usize, segments: &[Segment], sampling: Sampling) -> Result<()> {
        use rayon::prelude::*;
        let m = segments.len();
        if m < PARALLEL_ROWS || !segments.iter().all(|s| s.basis == segments[0].basis) {
            return self.push_curve(dim, segments, sampling);
        }
        if self.table.bases.is_empty() {
            self.basis(Basis::Hermite);
        }
        let info = self.basis(segments[0].basis);
        let next = self.table.samples as u64;
        let samples = sampling.count(m)? as u64;
        if next + samples > MAX_SAMPLES {
            return Err(SplineError::TooManySamples { samples: next + samples, max: MAX_SAMPLES });
        }
        let first_segment = self.table.segments.len();
        let divisor = sampling.per_segment();
        self.table.segments.resize(first_segment + m, GpuSegment::zeroed());
        const RUN: usize = 4096;
        let first_error = self.table.segments[first_segment..]
            .par_chunks_mut(RUN)
            .enumerate()
            .filter_map(|(c, rows)| {
                for (k, row) in rows.iter_mut().enumerate() {
                    let i = c * RUN + k;
                    let seg = &segments[i];
                    let (origin, g) = seg.relative_geometry();
                    if let Err(value) = check_f32_range(seg, &info, origin, &g) {
                        return Some((i, value));
                    }
                    *row = GpuSegment {
                        geometry: g.map(to_f32),
                        origin: to_f32(origin),
                        basis: info.index,
                        first_sample: (next + i as u64 * u64::from(divisor)) as u32,
                        count: sampling.segment_count(i, m),
                        divisor,
                    };
                }
                None
            })
            .min_by_key(|(i, _)| *i);
        if let Some((segment, value)) = first_error {
            self.table.segments.truncate(first_segment);
            return Err(SplineError::Overflow { segment, value });
        }
        self.table.curves.push(CurveRange { dim, first_segment, segments: m, first_sample: next as usize, samples: samples as usize });
        self.table.samples = (next + samples) as usize;
        Ok(())
    }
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
    let limit = F32_SAFE / (16.0 * entries.max(1.0));
    let mut ok = entries <= F32_SAFE;
    for v in g {
        for x in v.to_array() {
            ok &= x.abs() <= limit;
        }
    }
    for x in origin.to_array() {
        ok &= x.abs() <= F32_SAFE;
    }
    if ok {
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
    let largest = (c[0] + c[1] + c[2] + c[3]).max(origin.abs()).max_element().max(gmax).max(products).max(entries);
    if largest > F32_SAFE || !largest.is_finite() {
        return Err(largest);
    }
    Ok(())
}

fn to_rows(b: &Basis) -> [[f32; 4]; 4] {
    b.matrix().map(|r| r.map(|x| x as f32))
}
