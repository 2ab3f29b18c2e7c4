//! Widths along curves (docs/formats.md#widths): per-point values,
//! interpolated linearly at each sample's place along its curve's points,
//! for the formats that carry widths (usda, and the width columns of csv,
//! json, bin and ply). The `.hair` attributes are interpolated the same way.

use super::spec::{CurveSpec, OneOrMany, SpecError};

/// A width at every place along the batch's curves.
pub trait Widths: Sync {
    /// The width at `(segment, t)` of curve `curve`.
    fn width(&self, curve: usize, segment: usize, t: f64) -> f32;
    /// [`Widths::width`], for samples that come segment by segment:
    /// `places` keeps the last segment's place (see [`Places`]); the same
    /// value.
    fn width_in_order(&self, places: &mut Places, curve: usize, segment: usize, t: f64) -> f32 {
        let _ = places;
        self.width(curve, segment, t)
    }
    /// The one width of every curve, when there are no per-point values.
    fn constant(&self) -> Option<f32> {
        None
    }
    /// Whether every width this returns at a finite `t` is finite and at
    /// least 0 by construction: per-point values checked finite, at least 0
    /// and at most [`BOUNDED`], interpolated as `p + (q − p)·w` with `w` in
    /// `[0, 1]` (which stays within `[0, max(p, q)]` up to one rounding).
    /// [`check_finite`](super::encode::check_finite) then skips its scan of
    /// every sample's width (which cost as much as writing them). False
    /// unless an implementation knows it.
    fn bounded(&self) -> bool {
        false
    }
}

/// The largest per-point width a [`Widths::bounded`] implementation holds:
/// half f32's largest, so that no rounding of an interpolation between two
/// such widths reaches infinity.
pub const BOUNDED: f32 = f32::MAX / 2.0;

/// Whether per-point `values` make linearly interpolated widths bounded
/// (see [`Widths::bounded`]).
#[must_use]
// `&` of two compares, not `contains` (`&&`): the fold stays branch-free.
#[allow(clippy::manual_range_contains)]
pub fn all_bounded(values: &[f32]) -> bool {
    // Compares that NaN fails, folded without a branch (vectorised).
    values.iter().fold(true, |ok, &x| ok & (x >= 0.0) & (x <= BOUNDED))
}

/// Where `(segment, t)` of a curve lies among its `points` input points,
/// the first at index `first` of the flat per-point arrays: between
/// indices `a` and `b`, at weight `w` toward `b`. `offset` is the point the
/// curve passes at `u = 0` (1 for an open start), and `wraps` says that the
/// indices wrap around (closed curves).
///
/// Called for every sample of the formats that carry attributes, so its
/// integers go through `i64` (one instruction each way, where `usize`
/// takes a dozen on x86-64): an index is far below `i64::MAX`, and the
/// values are the same.
#[must_use]
#[inline(always)]
pub fn place(first: usize, points: usize, (offset, wraps): (usize, bool), segment: usize, t: f64) -> (usize, usize, f32) {
    let n = points as i64 as f64;
    // One conversion: the sum of two indices is exact in f64 either way.
    let mut x = (offset + segment) as i64 as f64 + t;
    if wraps && x >= n {
        x -= n;
    }
    // A closed curve's last segment runs from the last point back to the
    // first: there `x ∈ [n − 1, n)` weighs toward the first (clamped to
    // the last point, its samples all had the last point's width, and the
    // width jumped at the join). An open curve stays within its points.
    let x = x.clamp(0.0, if wraps { n } else { n - 1.0 });
    // `x ≥ 0` (or NaN, which gives 0 either way): truncation is its floor,
    // without the call to `floor` that baseline x86-64 makes.
    let i = (x as i64 as usize).min(points - 1);
    let next = if wraps && i + 1 == points { 0 } else { (i + 1).min(points - 1) };
    (first + i, first + next, (x - i as i64 as f64) as f32)
}

/// [`place`] for samples in order, segment by segment: a segment's start
/// is kept, so that a sample inside its span of points (no wrap, no clamp)
/// costs an addition and a subtraction, with the same result; the others
/// (a segment's end, wraps, clamps) take [`place`].
#[derive(Debug, Clone, Copy)]
pub struct Places {
    /// The curve and segment of `x0`.
    key: (usize, usize),
    /// The segment's start among the curve's points, and as f64.
    i: usize,
    x0: f64,
    /// Whether `[i, i + 1]` lies inside the points (no clamp, no wrap).
    inside: bool,
}

impl Default for Places {
    fn default() -> Self {
        Places { key: (usize::MAX, usize::MAX), i: 0, x0: 0.0, inside: false }
    }
}

impl Places {
    /// [`place`] of `(segment, t)` of curve `curve`, whose points are
    /// `first..first + points` with `offset_wraps`.
    #[inline(always)]
    pub fn place(&mut self, curve: usize, first: usize, points: usize, offset_wraps: (usize, bool), segment: usize, t: f64) -> (usize, usize, f32) {
        if self.key != (curve, segment) {
            let i = offset_wraps.0 + segment;
            *self = Places { key: (curve, segment), i, x0: i as i64 as f64, inside: i + 2 <= points };
        }
        // `place`'s x, within [i, i + 1): its floor is i, and i + 1 ≤ the
        // last point, so there is nothing to wrap or clamp.
        let x = self.x0 + t;
        if self.inside && x >= self.x0 && x < self.x0 + 1.0 {
            return (first + self.i, first + self.i + 1, (x - self.x0) as f32);
        }
        place(first, points, offset_wraps, segment, t)
    }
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
    /// [`all_bounded`] of `values` (see [`Widths::bounded`]).
    bounded: bool,
}

impl PointWidths {
    /// The widths of `curves`, or `None` when none has any; every curve
    /// must have them if one does, one per point or one number.
    pub fn new(curves: &[CurveSpec]) -> Result<Option<Self>, SpecError> {
        Self::skipping(curves, |_| false)
    }

    /// [`Self::new`] of the curves but those `left_out` (by `--keep-going`,
    /// for [`check`]'s reasons among others): theirs are zero, one per
    /// point, and never read, since such a curve has no samples.
    pub fn skipping(curves: &[CurveSpec], left_out: impl Fn(usize) -> bool) -> Result<Option<Self>, SpecError> {
        if curves.iter().all(|c| c.widths.is_none()) {
            return Ok(None);
        }
        let mut w = PointWidths { values: Vec::new(), starts: vec![0], places: Vec::with_capacity(curves.len()), bounded: false };
        for (i, c) in curves.iter().enumerate() {
            let n = c.points.len();
            if left_out(i) {
                w.values.extend(std::iter::repeat_n(0.0, n));
            } else {
                let start = w.values.len();
                each(c, &mut |x| w.values.push(x)).map_err(|message| SpecError::Field { curve: i, message })?;
                debug_assert_eq!(w.values.len() - start, n);
            }
            w.starts.push(w.values.len());
            w.places.push(c.point_offset());
        }
        w.bounded = all_bounded(&w.values);
        Ok(Some(w))
    }

    /// The widths of curves `range` alone (a shard of the batch).
    #[must_use]
    pub fn shard(&self, range: std::ops::Range<usize>) -> Self {
        let base = self.starts[range.start];
        let values = self.values[base..self.starts[range.end]].to_vec();
        PointWidths {
            bounded: all_bounded(&values),
            values,
            starts: self.starts[range.start..=range.end].iter().map(|s| s - base).collect(),
            places: self.places[range].to_vec(),
        }
    }
}

/// Whether curve `c`'s widths are valid, where `any` curve of its input
/// has widths (then every one must): what [`PointWidths::new`] refuses.
///
/// # Errors
/// What is wrong, without the curve's index.
pub fn check(c: &CurveSpec, any: bool) -> Result<(), String> {
    if any {
        each(c, &mut |_| ())?;
    }
    Ok(())
}

/// Calls `f` with each of curve `c`'s widths, one per point, checked, in
/// an input where some curve has widths (so this one must).
fn each(c: &CurveSpec, f: &mut dyn FnMut(f32)) -> Result<(), String> {
    let n = c.points.len();
    match &c.widths {
        None => return Err("has no \"widths\"; give them for every curve or for none".into()),
        Some(OneOrMany::One(x)) => {
            let x = checked(*x)?;
            (0..n).for_each(|_| f(x));
        }
        Some(OneOrMany::Many(v)) if v.len() != n => return Err(format!("\"widths\" has {} values for {n} points", v.len())),
        Some(OneOrMany::Many(v)) => {
            for (k, x) in v.iter().enumerate() {
                f(checked(*x).map_err(|m| format!("point {k}: {m}"))?);
            }
        }
    }
    Ok(())
}

/// A width must be a finite number of f32 range, not negative.
fn checked(x: f64) -> Result<f32, String> {
    let w = x as f32;
    if x >= 0.0 && w.is_finite() {
        Ok(w)
    } else {
        Err(format!("width {} must be finite, at least 0 and within f32 range", crate::error::num(x)))
    }
}

impl Widths for PointWidths {
    fn width(&self, curve: usize, segment: usize, t: f64) -> f32 {
        let (first, points, offset_wraps) = self.points_of(curve);
        self.lerp(place(first, points, offset_wraps, segment, t))
    }

    fn width_in_order(&self, places: &mut Places, curve: usize, segment: usize, t: f64) -> f32 {
        let (first, points, offset_wraps) = self.points_of(curve);
        self.lerp(places.place(curve, first, points, offset_wraps, segment, t))
    }

    fn bounded(&self) -> bool {
        self.bounded
    }
}

impl PointWidths {
    /// Curve `curve`'s first index in `values`, its point count, and its
    /// `(offset, wraps)`: what [`place`] takes.
    fn points_of(&self, curve: usize) -> (usize, usize, (usize, bool)) {
        let first = self.starts[curve];
        (first, self.starts[curve + 1] - first, self.places[curve])
    }

    /// The width at weight `w` from point `a` toward point `b`.
    fn lerp(&self, (a, b, w): (usize, usize, f32)) -> f32 {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A Catmull–Rom curve through as many points as `widths`, with them.
    fn curve_with(widths: &[f64]) -> CurveSpec {
        let points: Vec<[f64; 2]> = (0..widths.len()).map(|i| [i as f64, 0.0]).collect();
        serde_json::from_value(serde_json::json!({"kind": "catmull-rom", "points": points, "widths": widths})).expect("a curve")
    }

    /// What [`Widths::bounded`] promises: between two per-point widths
    /// within `[0, BOUNDED]`, every weight in `[0, 1]` gives a finite width
    /// of at least 0 (extremes, subnormals and weights next to 1 included);
    /// and `all_bounded` refuses a value past `BOUNDED`, a negative or NaN.
    #[test]
    fn bounded_widths_interpolate_to_finite_widths() {
        let values = [0.0, f32::from_bits(1), f32::MIN_POSITIVE, 1e-30, 0.5, 1.0, 3.0, 1e30, BOUNDED / 3.0, BOUNDED * 0.999_999, BOUNDED];
        let weights = [0.0, f32::from_bits(1), 1e-7, 0.25, 0.5, 0.7, 1.0 - f32::EPSILON, 1.0 - f32::EPSILON / 2.0, 1.0];
        let mut tried = 0;
        for &p in &values {
            for &q in &values {
                for &w in &weights {
                    let x = p + (q - p) * w;
                    assert!(x.is_finite() && x >= 0.0, "{p} to {q} at {w}: {x}");
                    tried += 1;
                }
            }
        }
        assert_eq!(tried, values.len() * values.len() * weights.len());
        assert!(all_bounded(&values));
        for bad in [f32::MAX, BOUNDED * 1.000_001, -1.0, -0.0 - f32::MIN_POSITIVE, f32::NAN, f32::INFINITY] {
            assert!(!all_bounded(&[1.0, bad]), "{bad}");
        }
        let w = PointWidths::new(&[curve_with(&[1.0, 2.0]), curve_with(&[0.0, 0.5])]).unwrap().unwrap();
        assert!(w.bounded());
        let w = PointWidths::new(&[curve_with(&[1.0, 3.0e38])]).unwrap().unwrap();
        assert!(!w.bounded(), "3e38 lies past BOUNDED");
        assert!(w.shard(0..1).bounded() == w.bounded());
    }

    /// A width beyond f32 is named as `error::num` writes numbers (a width
    /// of 1e308 was written out in all of its 309 digits).
    #[test]
    fn a_width_out_of_range_is_named_shortly() {
        assert_eq!(checked(1e308), Err("width 1e308 must be finite, at least 0 and within f32 range".to_string()));
        assert_eq!(checked(-2.0), Err("width -2 must be finite, at least 0 and within f32 range".to_string()));
        assert_eq!(checked(0.5), Ok(0.5));
    }

    /// `Places` gives `place`'s answer for every sample of open and closed
    /// curves, in order and out of it: inside a segment, at its ends, past
    /// the points (clamped) and around a closed curve's wrap.
    #[test]
    fn places_in_order_give_what_place_gives() {
        for points in [1usize, 2, 3, 7] {
            for offset_wraps in [(0, false), (1, false), (0, true), (1, true)] {
                let mut places = Places::default();
                let mut check = |curve: usize, segment: usize, t: f64| {
                    let got = places.place(curve, 5, points, offset_wraps, segment, t);
                    let want = place(5, points, offset_wraps, segment, t);
                    assert_eq!((got.0, got.1, got.2.to_bits()), (want.0, want.1, want.2.to_bits()), "{points} points, {offset_wraps:?}, curve {curve}, ({segment}, {t})");
                };
                for curve in 0..2 {
                    for segment in 0..points + 1 {
                        for j in 0..=8 {
                            check(curve, segment, f64::from(j) / 8.0);
                        }
                        check(curve, segment, 1.0 - f64::EPSILON / 2.0);
                    }
                }
                // Out of order: back to an earlier segment, and another curve.
                check(0, 1, 0.3);
                check(1, 0, 0.9);
                check(0, 1, 0.0);
            }
        }
    }

    /// A closed curve's last segment goes from the last point back to the
    /// first, and its widths with it (they stayed at the last point's and
    /// jumped at the join).
    #[test]
    fn a_closed_curve_interpolates_its_closing_segment() {
        let width = |(a, b, w): (usize, usize, f32)| {
            let v = [0.1f32, 0.1, 0.1, 0.9];
            v[a] + w * (v[b] - v[a])
        };
        let mut places = Places::default();
        for (t, want) in [(0.0, 0.9f32), (0.25, 0.7), (0.5, 0.5), (0.75, 0.3), (1.0, 0.1)] {
            for got in [width(place(0, 4, (0, true), 3, t)), width(places.place(0, 0, 4, (0, true), 3, t))] {
                assert!((got - want).abs() < 1e-6, "t {t}: {got} against {want}");
            }
        }
        // An open curve's last point still ends it.
        assert_eq!(place(0, 4, (0, false), 3, 0.5), (3, 3, 0.0));
    }
}
