//! The output formats over a batch evaluated whole (a [`SegmentTable`] and
//! its samples), for small jobs and for callers that already hold the
//! samples. They run the streaming encoders of [`super::encode`] on one
//! piece covering the batch, so both give the same bytes.

use std::io::{self, Write};

use glam::Vec4;

use super::encode::{Bin, Csv, Encoder, Json, Obj, Ply, Precision};
use crate::batch::{CurveLayout, Layout, Piece, Rows};
use crate::table::SegmentTable;

pub use super::encode::{BIN_MAGIC, BIN_VERSION};

/// An evaluated batch: the table and its samples.
#[derive(Debug, Clone, Copy)]
pub struct Tessellation<'a> {
    /// The batch.
    pub table: &'a SegmentTable,
    /// One position per sample.
    pub positions: &'a [Vec4],
    /// One first derivative (in `t`) per sample, when asked for.
    pub velocities: Option<&'a [Vec4]>,
}

impl Tessellation<'_> {
    /// The layout of the table's curves.
    #[must_use]
    pub fn layout(&self) -> Layout {
        let curves = self
            .table
            .curves
            .iter()
            .map(|c| CurveLayout {
                dim: c.dim,
                segments: c.segments,
                per_segment: if self.table.plans.is_empty() { self.table.segments.get(c.first_row).map_or(1, |s| s.divisor) } else { 0 },
                first_sample: c.first_sample as u64,
                samples: c.samples as u64,
            })
            .collect();
        Layout { curves, samples: self.table.samples as u64, planned: !self.table.plans.is_empty() }
    }

    /// Fails if any sample is not finite (a bug upstream). The writers
    /// write what they are given; call this first to never write NaN.
    pub fn check_finite(&self) -> io::Result<()> {
        let bad = self.positions.iter().chain(self.velocities.unwrap_or(&[])).position(|v| !v.is_finite());
        match bad {
            None => Ok(()),
            Some(i) => Err(io::Error::new(io::ErrorKind::InvalidData, format!("sample {i} is not finite"))),
        }
    }

    /// Writes the batch in `encoder`'s format. A tessellation holds the
    /// f32 positions and derivatives alone: an encoder that needs f64
    /// segments ([`Precision::F64`], exact USD curves), frames or second
    /// derivatives, or derivatives without [`Tessellation::velocities`],
    /// fails with [`io::ErrorKind::InvalidInput`] before anything is written.
    pub fn write(&self, encoder: &dyn Encoder, w: &mut (impl Write + ?Sized)) -> io::Result<()> {
        if self.positions.len() != self.table.samples || self.velocities.is_some_and(|v| v.len() != self.table.samples) {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, "the samples do not match the table"));
        }
        // The piece carries only what the encoder writes (CSV writes the
        // derivatives its piece has), and the encoders expect what they
        // need (they panicked, or wrote CSV rows short of their header).
        let (needs, (derivatives, second)) = (encoder.needs(), encoder.derivatives());
        let missing = [
            (needs.segments, "the f64 segments (f64 precision, exact USD curves)"),
            (needs.frames, "frames"),
            (second, "second derivatives"),
            (derivatives && self.velocities.is_none(), "derivatives (no velocities were given)"),
        ];
        if let Some((_, what)) = missing.iter().find(|(lacks, _)| *lacks) {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("the encoder needs {what}, which a tessellation does not hold")));
        }
        // The encoders index the samples and rows by the curves' ranges.
        self.table.check().map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e.to_string()))?;
        let layout = self.layout();
        let rows = Rows { table: self.table, range: 0..self.table.segments.len(), first_curve: 0, part: None };
        let piece = Piece {
            layout: &layout,
            curves: 0..layout.curves.len(),
            whole: true,
            section: 0,
            first: true,
            last: true,
            first_sample: 0,
            rows: Some(rows),
            segments: None,
            spans: None,
            knots: None,
            positions: self.positions,
            velocities: self.velocities.filter(|_| derivatives),
            accelerations: None,
            frames: None,
        };
        let mut out = Vec::new();
        encoder.header(&layout, &mut out)?;
        encoder.piece(&piece, &mut out);
        let plan = Piece { positions: &[], velocities: None, accelerations: None, frames: None, ..piece };
        for pass in 0..encoder.trailers() {
            encoder.trailer(pass, &plan, &mut out);
        }
        encoder.footer(&layout, &mut out);
        w.write_all(&out)
    }
}

/// CSV: `curve,segment,t,u,x,y[,z[,w]]` and `dx,…` with derivatives (in `t`).
pub fn write_csv(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    tess.write(&Csv { derivatives: tess.velocities.is_some(), second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 }, w)
}

/// JSON, one object per curve.
pub fn write_json(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    tess.write(&Json { derivatives: tess.velocities.is_some(), second_derivatives: false, frames: false, widths: None, precision: Precision::F32 }, w)
}

/// The documented little-endian binary layout (see [`super::encode`]).
pub fn write_bin(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    tess.write(&Bin { derivatives: tess.velocities.is_some(), second_derivatives: false, frames: false, widths: None, precision: Precision::F32 }, w)
}

/// Binary little-endian PLY, a line strip per curve.
pub fn write_ply(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    tess.write(&Ply { ascii: false, widths: None }, w)
}

/// Wavefront OBJ: `v` per sample and one `l` polyline per curve.
pub fn write_obj(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    tess.write(&Obj::default(), w)
}
