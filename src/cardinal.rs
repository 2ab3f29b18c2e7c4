//! Cardinal splines and Catmull–Rom (docs/math.md#cardinal-splines), with the ends of docs/math.md#cardinal-ends.

use glam::DVec4;

use crate::curve::Curve;
use crate::error::{finite, Result, SplineError};
use crate::points::{Points, Vector};
use crate::segment::Segment;
use crate::tangents::global::bessel_tangent;

/// The ends of a cardinal or Kochanek–Bartels spline (docs/math.md#cardinal-ends).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum CardinalEnds {
    /// Free ends: `n − 2` segments, interpolating `V_1 … V_{n−1}`.
    Open,
    /// The end points are repeated: `V_{−1} = V_0`, `V_{n+1} = V_n`.
    #[default]
    Duplicate,
    /// Phantom points that give the end tangents `start` and `end`.
    Clamped {
        /// The tangent at the first point.
        start: Vector,
        /// The tangent at the last point.
        end: Vector,
    },
    /// Clamped with the Bessel tangents (the parabola through the three end
    /// points; the chord for two points).
    Bessel,
    /// Phantom points that make the second derivative vanish at the ends.
    Relaxed,
    /// The curve closes: indices wrap around, `n + 1` segments.
    Closed,
}

impl CardinalEnds {
    /// The name used in messages and in the JSON contract.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            CardinalEnds::Open => "open",
            CardinalEnds::Duplicate => "duplicate",
            CardinalEnds::Clamped { .. } => "clamped",
            CardinalEnds::Bessel => "bessel",
            CardinalEnds::Relaxed => "relaxed",
            CardinalEnds::Closed => "closed",
        }
    }

    /// The fewest points these ends need.
    #[must_use]
    pub fn min_points(&self) -> usize {
        match self {
            CardinalEnds::Open => 4,
            CardinalEnds::Relaxed => 3,
            _ => 2,
        }
    }

    /// The end tangents of clamped and Bessel ends, checked.
    pub(crate) fn end_tangents(&self, v: &[DVec4], dim: usize) -> Result<Option<(DVec4, DVec4)>> {
        Ok(match self {
            CardinalEnds::Clamped { start, end } => {
                Some((start.checked("clamped start tangent", dim)?, end.checked("clamped end tangent", dim)?))
            }
            CardinalEnds::Bessel => Some((bessel_tangent(v, true), bessel_tangent(v, false))),
            _ => None,
        })
    }
}

/// The scale coefficient of a tension: `s = (1 − T)/2` (docs/math.md#cardinal-splines).
pub fn scale_of_tension(tension: f64) -> Result<f64> {
    let tension = finite("the tension", tension)?;
    let s = (1.0 - tension) / 2.0;
    if s < 0.0 {
        return Err(SplineError::NegativeScale { tension, s });
    }
    Ok(s)
}

/// The phantom points `V_{−1}` and `V_{n+1}` of the non-wrapping ends
/// (docs/math.md#cardinal-ends); `None` for open and closed ends, which have none.
fn phantom_points(v: &[DVec4], s: f64, tension: f64, ends: &CardinalEnds, dim: usize) -> Result<Option<(DVec4, DVec4)>> {
    let n = v.len() - 1;
    let phantom = |ends: &'static str| -> Result<()> {
        if s == 0.0 {
            Err(SplineError::ZeroScale { s, tension, ends })
        } else {
            Ok(())
        }
    };
    Ok(Some(match ends {
        CardinalEnds::Open | CardinalEnds::Closed => return Ok(None),
        CardinalEnds::Duplicate => (v[0], v[n]),
        CardinalEnds::Clamped { .. } | CardinalEnds::Bessel => {
            phantom(ends.name())?;
            let (q0, qn) = ends.end_tangents(v, dim)?.expect("clamped ends have tangents");
            (v[1] - q0 / s, v[n - 1] + qn / s)
        }
        CardinalEnds::Relaxed => {
            phantom("relaxed")?;
            let k = 3.0 / (2.0 * s);
            (
                v[1] - (v[1] - v[0]) * k + (v[2] - v[0]) * 0.5,
                v[n - 1] + (v[n] - v[n - 1]) * k - (v[n] - v[n - 2]) * 0.5,
            )
        }
    }))
}

/// Appends the segments of the cardinal spline of tension `T` through
/// `points` to `out`: the windows of four of `V_{−1} … V_{n+1}` (or of the
/// wrapped list for closed ends), without building that list.
pub(crate) fn cardinal_segments(points: &Points, tension: f64, ends: &CardinalEnds, out: &mut Vec<Segment>) -> Result<()> {
    let s = scale_of_tension(tension)?;
    points.require("a cardinal spline with these ends", ends.min_points())?;
    let v = points.as_slice();
    let len = v.len();
    match phantom_points(v, s, tension, ends, points.dim())? {
        None if *ends == CardinalEnds::Closed => {
            out.extend((0..len).map(|i| Segment::cardinal(s, [v[(i + len - 1) % len], v[i], v[(i + 1) % len], v[(i + 2) % len]])));
        }
        None => out.extend(v.windows(4).map(|w| Segment::cardinal(s, [w[0], w[1], w[2], w[3]]))),
        Some((first, last)) => {
            // V_{i−1} … V_{i+2} with the phantoms at both ends.
            let at = |i: usize| if i == 0 { first } else if i > len { last } else { v[i - 1] };
            out.extend((0..len - 1).map(|i| Segment::cardinal(s, [at(i), at(i + 1), at(i + 2), at(i + 3)])));
        }
    }
    Ok(())
}

impl Curve {
    /// The cardinal spline of tension `T` through `points` (docs/math.md#cardinal-splines), scale
    /// coefficient `s = (1 − T)/2`, basis `M_C(s)`.
    ///
    /// - **Interpolation**: passes through every point (open ends: through
    ///   `V_1 … V_{n−1}` only).
    /// - **Tangency**: `r'_i = s(V_{i+1} − V_{i−1})`; `s → 0` gives straight
    ///   chords, large `s` slack curves that may loop.
    /// - **Continuity**: C¹ at every joint; C² does not hold in general.
    /// - **Ends**: see [`CardinalEnds`]; phantom ends (clamped, Bessel,
    ///   relaxed) divide by `s` and fail for `s = 0`.
    /// - **Parametrization**: uniform, segment `i` is `u ∈ [i, i+1]`, `t ∈ [0, 1]`.
    /// - **Changes are local**: a point moves the four segments around it.
    ///
    /// ```
    /// use splajn::{CardinalEnds, Curve, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])?;
    /// let c = Curve::cardinal(&p, 0.5, CardinalEnds::Duplicate)?;
    /// assert_eq!(c.segment_count(), 3);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn cardinal(points: &Points, tension: f64, ends: CardinalEnds) -> Result<Curve> {
        let mut segments = Vec::new();
        cardinal_segments(points, tension, &ends, &mut segments)?;
        Curve::checked(points.dim(), segments)
    }

    /// The Catmull–Rom spline: the cardinal spline of tension 0 (`s = 1/2`).
    ///
    /// ```
    /// use splajn::{CardinalEnds, Curve, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])?;
    /// let c = Curve::catmull_rom(&p, CardinalEnds::Closed)?;
    /// assert_eq!(c.segment_count(), 3);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn catmull_rom(points: &Points, ends: CardinalEnds) -> Result<Curve> {
        Self::cardinal(points, 0.0, ends)
    }
}
