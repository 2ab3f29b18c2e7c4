//! The local Hermite spline (docs/math.md#local-hermite-spline): the first two tangents are given,
//! and the C² condition (A) is marched forward.
//!
//! The recurrence `r'_{i+2} = 3(R_{i+2} − R_i) − r'_i − 4 r'_{i+1}` has the
//! characteristic roots `−2 ± √3`; the one of modulus `2 + √3 ≈ 3.73`
//! amplifies every error in `r'_0`, `r'_1` (and every rounding on the way)
//! by that factor per step. After 14 steps it is above 10⁸: f64 round-off
//! then reaches the precision of an f32 sample. So the constructor reports
//! the growth and refuses past a bound.

use glam::DVec4;

use crate::curve::{hermite_segments, Curve};
use crate::segment::Segment;
use crate::error::{Result, SplineError};
use crate::points::{Points, Vector};

/// The default bound on the error amplification of the recurrence: f64
/// round-off (about 1e−16) times this stays below the 6e−8 of an f32 sample.
pub const LOCAL_GROWTH_LIMIT: f64 = 1e8;

/// The factor by which the recurrence amplifies an error in the starting
/// tangents over `segments` segments: `(2 + √3)^(segments − 1)`.
#[must_use]
pub fn local_growth(segments: usize) -> f64 {
    (2.0 + 3f64.sqrt()).powi(segments.saturating_sub(1) as i32)
}

/// The tangents `r'_0 … r'_k` of the recurrence.
pub fn local_tangents(points: &Points, r0: Vector, r1: Vector, max_growth: f64) -> Result<Vec<DVec4>> {
    points.require("a local Hermite spline", 2)?;
    let dim = points.dim();
    let r = points.as_slice();
    let k = r.len() - 1;
    let growth = local_growth(k);
    // `!(growth <= max)`: a NaN limit bounds nothing, and was no bound at all.
    if !(growth <= max_growth) {
        return Err(SplineError::LocalGrowth { segments: k, growth, limit: max_growth });
    }
    let mut t = Vec::with_capacity(k + 1);
    t.push(r0.checked("local start tangent r0", dim)?);
    t.push(r1.checked("local second tangent r1", dim)?);
    for i in 0..k.saturating_sub(1) {
        let next = (r[i + 2] - r[i]) * 3.0 - t[i] - t[i + 1] * 4.0;
        t.push(next);
    }
    Ok(t)
}

impl Curve {
    /// The local Hermite spline (docs/math.md#local-hermite-spline): `r'_0` and `r'_1` given, every
    /// further tangent from the recurrence (A).
    ///
    /// - **Interpolation**: passes through every point.
    /// - **Tangency**: `r'_0` and `r'_1` as given, the rest marched.
    /// - **Continuity**: C² at the joints by construction.
    /// - **Ends**: the start is fixed by `r'_0`, `r'_1`; the end is whatever the march gives.
    /// - **Parametrization**: uniform, segment `i` is `u ∈ [i, i+1]`, `t ∈ [0, 1]`.
    /// - **Changes are local**: editing a point or tangent touches the
    ///   segments beside it, but the marched tangents after it change too.
    /// - **Drift**: errors grow by about 3.73 per segment; past
    ///   [`LOCAL_GROWTH_LIMIT`] the constructor fails with
    ///   [`SplineError::LocalGrowth`]. Use [`Curve::local_with_limit`] to choose
    ///   another bound and [`local_growth`] to see the factor.
    ///
    /// ```
    /// use splajn::{Curve, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])?;
    /// let c = Curve::local(&p, [1.0, 1.0].into(), [1.0, 0.0].into())?;
    /// assert_eq!(c.segment_count(), 2);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn local(points: &Points, r0: Vector, r1: Vector) -> Result<Curve> {
        Self::local_with_limit(points, r0, r1, LOCAL_GROWTH_LIMIT)
    }

    /// [`Curve::local`] with a chosen bound on the error growth.
    pub fn local_with_limit(points: &Points, r0: Vector, r1: Vector, max_growth: f64) -> Result<Curve> {
        let mut segments = Vec::new();
        local_segments(points, r0, r1, max_growth, &mut segments)?;
        Curve::checked(points.dim(), segments)
    }
}

/// Appends the segments of the local spline through `points` to `out`.
pub(crate) fn local_segments(points: &Points, r0: Vector, r1: Vector, max_growth: f64, out: &mut Vec<Segment>) -> Result<()> {
    let t = local_tangents(points, r0, r1, max_growth)?;
    hermite_segments(points.as_slice(), &t, out);
    Ok(())
}
