//! Cardinal splines and Catmull–Rom (docs/math.md#cardinal-splines), with the ends of docs/math.md#cardinal-ends.

use glam::DVec4;

use crate::curve::Curve;
use crate::error::{finite, Result, SplineError};
use crate::parametrization::{parabola_end_derivative, Parametrization};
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
    /// The end points' neighbours are mirrored through them:
    /// `V_{−1} = 2V_0 − V_1`, `V_{n+1} = 2V_n − V_{n−1}` (three.js's open
    /// curves); the default end of a non-uniform parametrization.
    Reflected,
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
            CardinalEnds::Reflected => "reflected",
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
        CardinalEnds::Reflected => (v[0] * 2.0 - v[1], v[n] * 2.0 - v[n - 1]),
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
pub(crate) fn cardinal_segments(points: &Points, tension: f64, ends: &CardinalEnds, parametrization: Parametrization, out: &mut Vec<Segment>) -> Result<()> {
    if !parametrization.is_uniform() {
        return nonuniform_segments(points, tension, ends, parametrization, out);
    }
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

/// The derivative in `u` at `V_i` of the non-uniform Catmull–Rom spline,
/// from its neighbours and the knot spacings `Δ_{i−1}` (before) and `Δ_i`
/// (after) (docs/math.md#non-uniform-parametrization); `(V_{i+1} − V_{i−1})/2`
/// when both are 1.
fn catmull_rom_derivative(prev: DVec4, v: DVec4, next: DVec4, before: f64, after: f64) -> DVec4 {
    (v - prev) / before - (next - prev) / (before + after) + (next - v) / after
}

/// The cardinal spline of tension `T` under a non-uniform parametrization
/// (docs/math.md#non-uniform-parametrization): segment `i` is the Hermite
/// segment from `V_i` to `V_{i+1}` with tangents `Δ_i m_i` and
/// `Δ_i m_{i+1}`, `m_i = (1 − T) d_i` in `u` at the interior points and the
/// ends' derivative at the end points. With every `Δ = 1` it is the
/// uniform spline of the same ends.
fn nonuniform_segments(points: &Points, tension: f64, ends: &CardinalEnds, parametrization: Parametrization, out: &mut Vec<Segment>) -> Result<()> {
    let k = 2.0 * scale_of_tension(tension)?;
    if *ends == CardinalEnds::Duplicate {
        return Err(SplineError::NonUniformEnds { ends: ends.name() });
    }
    points.require("a cardinal spline with these ends", ends.min_points())?;
    let v = points.as_slice();
    let len = v.len();
    let closed = *ends == CardinalEnds::Closed;
    // Δ_i of chord i (V_i → V_{i+1}, wrapping on closed curves).
    let chords = if closed { len } else { len - 1 };
    let mut delta = Vec::with_capacity(chords);
    for i in 0..chords {
        delta.push(parametrization.spacing(v[i], v[(i + 1) % len], i)?);
    }
    let interior = |i: usize| -> DVec4 {
        let (p, b) = if i == 0 { (v[len - 1], delta[chords - 1]) } else { (v[i - 1], delta[i - 1]) };
        let (q, a) = if i + 1 == len { (v[0], delta[len - 1]) } else { (v[i + 1], delta[i]) };
        catmull_rom_derivative(p, v[i], q, b, a) * k
    };
    // The derivative in u at every point.
    let mut d: Vec<DVec4> = (0..len).map(|i| if closed || (1..len - 1).contains(&i) { interior(i) } else { DVec4::ZERO }).collect();
    let n = len - 1;
    match ends {
        CardinalEnds::Open | CardinalEnds::Closed => {}
        CardinalEnds::Reflected => {
            // The mirrored neighbour is as far from the end as the real one.
            d[0] = catmull_rom_derivative(v[0] * 2.0 - v[1], v[0], v[1], delta[0], delta[0]) * k;
            d[n] = catmull_rom_derivative(v[n - 1], v[n], v[n] * 2.0 - v[n - 1], delta[n - 1], delta[n - 1]) * k;
        }
        CardinalEnds::Clamped { .. } => {
            let (q0, qn) = ends.end_tangents(v, points.dim())?.expect("clamped ends have tangents");
            (d[0], d[n]) = (q0, qn);
        }
        CardinalEnds::Bessel => {
            (d[0], d[n]) = (parabola_end_derivative(v, &delta, true), parabola_end_derivative(v, &delta, false));
        }
        CardinalEnds::Relaxed => {
            // p'' = 0 at the ends: in t, m_0 = (3(V_1 − V_0) − m_1)/2.
            d[0] = ((v[1] - v[0]) * 3.0 - d[1] * delta[0]) / (2.0 * delta[0]);
            d[n] = ((v[n] - v[n - 1]) * 3.0 - d[n - 1] * delta[n - 1]) / (2.0 * delta[n - 1]);
        }
        CardinalEnds::Duplicate => unreachable!("refused above"),
    }
    let segment = |i: usize| {
        let j = (i + 1) % len;
        Segment::hermite(v[i], v[j], d[i] * delta[i], d[j] * delta[i])
    };
    match ends {
        CardinalEnds::Open => out.extend((1..n - 1).map(segment)),
        CardinalEnds::Closed => out.extend((0..len).map(segment)),
        _ => out.extend((0..n).map(segment)),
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
        Self::cardinal_with(points, tension, ends, Parametrization::Uniform)
    }

    /// The cardinal spline of tension `T` under `parametrization`
    /// (docs/math.md#non-uniform-parametrization): centripetal or chordal
    /// Catmull–Rom for `T = 0`. Non-uniform spacing refuses duplicated
    /// ends (use [`CardinalEnds::Reflected`]) and coincident consecutive
    /// points.
    ///
    /// ```
    /// use splajn::{CardinalEnds, Curve, Parametrization, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [1.1, 1.0], [3.0, 0.0]])?;
    /// let c = Curve::cardinal_with(&p, 0.0, CardinalEnds::Reflected, Parametrization::CENTRIPETAL)?;
    /// assert_eq!(c.segment_count(), 3);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn cardinal_with(points: &Points, tension: f64, ends: CardinalEnds, parametrization: Parametrization) -> Result<Curve> {
        let mut segments = Vec::new();
        cardinal_segments(points, tension, &ends, parametrization, &mut segments)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The non-uniform construction with every `Δ = 1` (α = 0 forced
    /// through it) is the uniform spline of the same ends and tension: one
    /// formula for both, checked where the uniform path's phantom points
    /// and the non-uniform path's end derivatives meet.
    #[test]
    fn nonuniform_construction_with_unit_spacing_is_the_uniform_spline() {
        let p = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 2.5], [4.0, 0.5], [6.0, 1.0], [7.0, 3.0]]).unwrap();
        let clamped = CardinalEnds::Clamped { start: [1.0, -2.0].into(), end: [0.5, 3.0].into() };
        for ends in [CardinalEnds::Open, CardinalEnds::Reflected, clamped, CardinalEnds::Bessel, CardinalEnds::Relaxed, CardinalEnds::Closed] {
            for tension in [0.0, 0.4, -0.7] {
                let mut uniform = Vec::new();
                cardinal_segments(&p, tension, &ends, Parametrization::Uniform, &mut uniform).unwrap();
                let mut unit = Vec::new();
                nonuniform_segments(&p, tension, &ends, Parametrization::Alpha(0.0), &mut unit).unwrap();
                assert_eq!(uniform.len(), unit.len(), "{ends:?}");
                for (i, (a, b)) in uniform.iter().zip(&unit).enumerate() {
                    for t in [0.0, 0.3, 0.5, 1.0] {
                        assert!(a.position(t).abs_diff_eq(b.position(t), 1e-12), "{ends:?} T = {tension} segment {i} t = {t}");
                        assert!(a.velocity(t).abs_diff_eq(b.velocity(t), 1e-12), "{ends:?} T = {tension} segment {i} t = {t}");
                    }
                }
            }
        }
    }
}
