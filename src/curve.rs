//! A curve: the list of segments that every spline kind turns into (step 2
//! of docs/math.md#pipeline). The CPU evaluators and the GPU upload all consume this list.

use glam::DVec4;

use crate::error::{finite, Result, SplineError};
use crate::points::Points;
use crate::sampling::{Plan, Sampling};
use crate::segment::Segment;

/// A piecewise cubic curve of `k` segments, parameter `u ∈ [0, k]`,
/// `u = i + t` on segment `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    dim: usize,
    segments: Vec<Segment>,
}

impl Curve {
    /// A curve from segments already built. `dim` is the width of its points.
    #[must_use]
    pub fn from_segments(dim: usize, segments: Vec<Segment>) -> Self {
        Curve { dim, segments }
    }

    /// Hermite segments (docs/math.md#hermite-segment) through `points` with the given `tangents`,
    /// one per point.
    ///
    /// - **Interpolation**: passes through every point.
    /// - **Tangency**: `h'(0)`, `h'(1)` of each segment are the given tangents.
    /// - **Continuity**: C¹; C² only if the tangents are chosen for it.
    /// - **Ends**: the first and last points, with their given tangents.
    /// - **Parametrization**: uniform, segment `i` is `u ∈ [i, i+1]`, `t ∈ [0, 1]`.
    /// - **Changes are local**: a point or tangent moves the two segments beside it.
    ///
    /// ```
    /// use splajn::{Curve, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 0.0]])?;
    /// let t = Points::new(&[[1.0, 1.0], [1.0, -1.0]])?;
    /// let c = Curve::hermite(&p, &t)?;
    /// assert!((c.velocity(0.0)?.y - 1.0).abs() < 1e-15);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn hermite(points: &Points, tangents: &Points) -> Result<Curve> {
        points.require("a Hermite spline", 2)?;
        if tangents.len() != points.len() {
            return Err(SplineError::ParameterCount { what: "tangents", expected: points.len(), given: tangents.len() });
        }
        if tangents.dim() != points.dim() {
            return Err(SplineError::DimensionMismatch {
                what: "the tangents".into(),
                expected: points.dim(),
                given: tangents.dim(),
            });
        }
        Self::hermite_from_slices(points.dim(), points.as_slice(), tangents.as_slice())
    }

    /// Hermite segments from points and tangents of equal length; checks
    /// that the solved tangents are finite (huge inputs can overflow).
    pub(crate) fn hermite_from_slices(dim: usize, r: &[DVec4], t: &[DVec4]) -> Result<Curve> {
        let mut segments = Vec::with_capacity(r.len().saturating_sub(1));
        hermite_segments(r, t, &mut segments);
        Curve::checked(dim, segments)
    }

    /// A curve whose geometry is checked to be finite: finite input can
    /// still overflow (huge coordinates, a phantom point divided by a tiny `s`).
    pub(crate) fn checked(dim: usize, segments: Vec<Segment>) -> Result<Curve> {
        check_segments(&segments)?;
        Ok(Curve { dim, segments })
    }

    /// Width of the points: 2, 3 or 4.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The segments, in order.
    #[must_use]
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Number of segments `k`; the parameter runs over `[0, k]`.
    #[must_use]
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }

    /// The segment and local `t` of a global parameter `u ∈ [0, k]`.
    pub fn locate(&self, u: f64) -> Result<(usize, f64)> {
        let u = finite("the parameter u", u)?;
        let k = self.segments.len();
        // A curve of no segments (from_segments) has no parameter at all.
        if k == 0 || !(0.0..=k as f64).contains(&u) {
            return Err(SplineError::ParameterOutOfRange { u, max: k as f64 });
        }
        let i = (u.floor() as usize).min(k - 1);
        Ok((i, u - i as f64))
    }

    /// Position at the global parameter `u`.
    pub fn position(&self, u: f64) -> Result<DVec4> {
        let (i, t) = self.locate(u)?;
        Ok(self.segments[i].position(t))
    }

    /// First derivative at `u`, in the segment's `t` (the curve's `u` here
    /// is `segment + t`: a curve built with knots or a non-uniform
    /// parametrization has lost them, and its derivative in the knots' `u`
    /// is this over the segment's span).
    pub fn velocity(&self, u: f64) -> Result<DVec4> {
        let (i, t) = self.locate(u)?;
        Ok(self.segments[i].velocity(t))
    }

    /// Second derivative at `u`.
    pub fn acceleration(&self, u: f64) -> Result<DVec4> {
        let (i, t) = self.locate(u)?;
        Ok(self.segments[i].acceleration(t))
    }

    /// The segment and `t` of every sample of `plan`, in f64 (the
    /// reference the evaluators are tested against); the parameter `u` of
    /// [`Plan::At`] is that of [`Curve::locate`]. Memory for the samples
    /// that cannot be had is a [`SplineError::OutOfMemory`], here and in
    /// the samplers below.
    pub fn params(&self, plan: &Plan) -> Result<Vec<(usize, f64)>> {
        // The rows the evaluators get, each sample's t solved exactly.
        let mut b = crate::table::TableBuilder::default();
        b.push_plan(self.dim, &self.segments, plan, crate::table::Knots::UNIFORM)?;
        let table = &b.table;
        let range = table.curves[0];
        let mut out = Vec::new();
        crate::error::reserve(&mut out, table.samples, "the reference samples' parameters")?;
        for r in 0..table.segments.len() {
            let segment = table.row_segment(&range, r);
            let mut param = crate::table::RowParam::new(table, r, Some(&self.segments[segment]));
            out.extend((0..table.segments[r].count).map(|j| (segment, param.t(j))));
        }
        Ok(out)
    }

    /// The f64 reference samples of `plan`: positions and first derivatives in `t`.
    pub fn sample_plan(&self, plan: &Plan) -> Result<(Vec<DVec4>, Vec<DVec4>)> {
        let params = self.params(plan)?;
        let (mut pos, mut vel) = reference_room(params.len())?;
        for &(i, t) in &params {
            pos.push(self.segments[i].position(t));
            vel.push(self.segments[i].velocity(t));
        }
        Ok((pos, vel))
    }

    /// The f64 reference samples in the crate's sample order (see
    /// [`Sampling`]): positions and first derivatives.
    pub fn sample(&self, sampling: Sampling) -> Result<(Vec<DVec4>, Vec<DVec4>)> {
        let n = sampling.count(self.segment_count())?;
        let (mut pos, mut vel) = reference_room(n)?;
        for (i, t) in sampling.params(self.segment_count()) {
            pos.push(self.segments[i].position(t));
            vel.push(self.segments[i].velocity(t));
        }
        Ok((pos, vel))
    }
}

/// Room for `n` reference samples, positions and derivatives.
fn reference_room(n: usize) -> Result<(Vec<DVec4>, Vec<DVec4>)> {
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    crate::error::reserve(&mut pos, n, "the reference samples' positions")?;
    crate::error::reserve(&mut vel, n, "the reference samples' derivatives")?;
    Ok((pos, vel))
}

/// Appends the Hermite segments through `r` with tangents `t` (equal lengths) to `out`.
pub(crate) fn hermite_segments(r: &[DVec4], t: &[DVec4], out: &mut Vec<Segment>) {
    use rayon::prelude::*;
    debug_assert_eq!(r.len(), t.len());
    let n = r.len().saturating_sub(1);
    let segment = |i: usize| Segment::hermite(r[i], r[i + 1], t[i], t[i + 1]);
    // A long curve (a global spline through 10⁶ points) on all threads.
    if n >= 1 << 14 {
        out.par_extend((0..n).into_par_iter().map(segment));
    } else {
        out.extend((0..n).map(segment));
    }
}

/// Checks that the geometry of `segments` is finite and that no sample can
/// overflow: finite input can still overflow (huge coordinates, a phantom
/// point divided by a tiny `s`).
pub(crate) fn check_segments(segments: &[Segment]) -> Result<()> {
    // Every sample is a sum of at most 16 products of a geometry
    // coordinate with a matrix entry (times t^r ≤ 1, or up to 3 for the
    // derivative), so a finite bound on those products bounds them all.
    let mut worst = 0.0f64;
    let mut entries = 0.0f64;
    for (i, s) in segments.iter().enumerate() {
        for g in &s.geometry {
            if !g.is_finite() {
                let value = g.to_array().into_iter().find(|v| !v.is_finite()).unwrap_or(f64::NAN);
                return Err(SplineError::Overflow { segment: i, value });
            }
            worst = worst.max(g.abs().max_element());
        }
        if let crate::basis::Basis::Cardinal { s } = s.basis {
            // A NaN s is kept (`f64::max` would drop it), failing the bound.
            entries = if s.abs() > entries || s.is_nan() { s.abs() } else { entries };
        }
    }
    let bound = worst * (3.0 + 2.0 * entries) * 144.0;
    if !bound.is_finite() {
        let segment = segments.iter().position(|s| s.geometry.iter().any(|g| !(g.abs().max_element() * (3.0 + 2.0 * entries) * 144.0).is_finite())).unwrap_or(0);
        // The larger of the two factors is the one at fault: the
        // coordinates, or the scale of a tension (worst was reported for
        // both, so a tension of −10³⁰⁸ on a curve of unit size read "holds 2.1").
        let value = if entries.is_nan() || entries > worst { entries } else { worst };
        return Err(SplineError::Overflow { segment, value });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_cardinal_scale_fails_the_overflow_bound() {
        // f64::max dropped the NaN, also when a later segment's s was finite.
        let g = [DVec4::ZERO, DVec4::X, DVec4::Y, DVec4::ONE];
        let segments = [Segment::cardinal(0.5, g), Segment::cardinal(f64::NAN, g), Segment::cardinal(0.5, g)];
        assert!(matches!(check_segments(&segments), Err(SplineError::Overflow { .. })));
        assert_eq!(check_segments(&[segments[0], segments[2]]), Ok(()));
    }
}
