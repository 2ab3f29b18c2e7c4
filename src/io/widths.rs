//! Widths along curves (docs/formats.md#widths): per-point values,
//! interpolated linearly at each sample's place along its curve's points,
//! for the formats that carry widths (usda, and the width columns of csv,
//! json, bin and ply). The `.hair` attributes are interpolated the same way.

use super::spec::{CurveSpec, OneOrMany, SpecError};

/// A width at every place along the batch's curves.
pub trait Widths: Sync {
    /// The width at `(segment, t)` of curve `curve`.
    fn width(&self, curve: usize, segment: usize, t: f64) -> f32;
    /// The one width of every curve, when there are no per-point values.
    fn constant(&self) -> Option<f32> {
        None
    }
}

/// Where `(segment, t)` of a curve lies among its `points` input points,
/// the first at index `first` of the flat per-point arrays: between
/// indices `a` and `b`, at weight `w` toward `b`. `offset` is the point the
/// curve passes at `u = 0` (1 for an open start), and `wraps` says that the
/// indices wrap around (closed curves).
#[must_use]
pub fn place(first: usize, points: usize, (offset, wraps): (usize, bool), segment: usize, t: f64) -> (usize, usize, f32) {
    let n = points as f64;
    let mut x = offset as f64 + segment as f64 + t;
    if wraps && x >= n {
        x -= n;
    }
    let x = x.clamp(0.0, n - 1.0);
    let i = (x.floor() as usize).min(points - 1);
    let next = if wraps && i + 1 == points { 0 } else { (i + 1).min(points - 1) };
    (first + i, first + next, (x - i as f64) as f32)
}

/// The `"widths"` of JSON curves: one per point, or one for the curve.
#[derive(Debug, Clone, PartialEq)]
pub struct PointWidths {
    /// Every curve's widths, one per point, back to back.
    values: Vec<f32>,
    /// Index in `values` of each curve's first point, and the total.
    starts: Vec<usize>,
    /// Each curve's `(offset, wraps)` (see [`place`]).
    places: Vec<(usize, bool)>,
}

impl PointWidths {
    /// The widths of `curves`, or `None` when none has any; every curve
    /// must have them if one does, one per point or one number.
    pub fn new(curves: &[CurveSpec]) -> Result<Option<Self>, SpecError> {
        if curves.iter().all(|c| c.widths.is_none()) {
            return Ok(None);
        }
        let mut w = PointWidths { values: Vec::new(), starts: vec![0], places: Vec::with_capacity(curves.len()) };
        for (i, c) in curves.iter().enumerate() {
            let field = |message: String| SpecError::Field { curve: i, message };
            let n = c.points.len();
            match &c.widths {
                None => return Err(field("has no \"widths\"; give them for every curve or for none".into())),
                Some(OneOrMany::One(x)) => w.values.extend(std::iter::repeat_n(checked(*x).map_err(field)?, n)),
                Some(OneOrMany::Many(v)) if v.len() != n => return Err(field(format!("\"widths\" has {} values for {n} points", v.len()))),
                Some(OneOrMany::Many(v)) => {
                    for (k, x) in v.iter().enumerate() {
                        w.values.push(checked(*x).map_err(|m| field(format!("point {k}: {m}")))?);
                    }
                }
            }
            w.starts.push(w.values.len());
            w.places.push(c.point_offset());
        }
        Ok(Some(w))
    }

    /// The widths of curves `range` alone (a shard of the batch).
    #[must_use]
    pub fn shard(&self, range: std::ops::Range<usize>) -> Self {
        let base = self.starts[range.start];
        PointWidths {
            values: self.values[base..self.starts[range.end]].to_vec(),
            starts: self.starts[range.start..=range.end].iter().map(|s| s - base).collect(),
            places: self.places[range].to_vec(),
        }
    }
}

/// A width must be a finite number of f32 range, not negative.
fn checked(x: f64) -> Result<f32, String> {
    let w = x as f32;
    if x >= 0.0 && w.is_finite() {
        Ok(w)
    } else {
        Err(format!("width {x} must be finite, at least 0 and within f32 range"))
    }
}

impl Widths for PointWidths {
    fn width(&self, curve: usize, segment: usize, t: f64) -> f32 {
        let first = self.starts[curve];
        let (a, b, w) = place(first, self.starts[curve + 1] - first, self.places[curve], segment, t);
        let (p, q) = (self.values[a], self.values[b]);
        p + (q - p) * w
    }
}

/// One width everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constant(pub f32);

impl Constant {
    /// The width `w`, checked as every width is: finite, at least 0, within
    /// f32 range.
    pub fn new(w: f64) -> Result<Self, String> {
        checked(w).map(Constant)
    }
}

impl Widths for Constant {
    fn width(&self, _: usize, _: usize, _: f64) -> f32 {
        self.0
    }

    fn constant(&self) -> Option<f32> {
        Some(self.0)
    }
}
