//! Cardinal splines and Catmull–Rom (docs/math.md#cardinal-splines), with the ends of docs/math.md#cardinal-ends.

use glam::DVec4;

use crate::curve::Curve;
use crate::error::{finite, Result, SplineError};
use crate::parametrization::{parabola_end_derivative, Parametrization};
use crate::points::{Points, Vector};
use crate::segment::Segment;
use crate::tangents::global::bessel_tangent;

/// One end of an open cardinal or Kochanek–Bartels spline (docs/math.md#cardinal-ends).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// Free: the end segment is dropped, the curve starts (ends) at the
    /// second (last but one) point.
    Open,
    /// The end point repeated as its own neighbour.
    Duplicate,
    /// The neighbour mirrored through the end point: `V_{−1} = 2V_0 − V_1`.
    Reflected,
    /// The end tangent (a derivative in `u`).
    Clamped(Vector),
    /// The tangent of the parabola through the three end points (the chord for two).
    Bessel,
    /// The second derivative vanishes at the end point.
    Relaxed,
}

impl End {
    /// The name used in messages and in the JSON contract.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            End::Open => "open",
            End::Duplicate => "duplicate",
            End::Reflected => "reflected",
            End::Clamped(_) => "clamped",
            End::Bessel => "bessel",
            End::Relaxed => "relaxed",
        }
    }

    /// The given (clamped) or Bessel tangent at this end, checked.
    pub(crate) fn tangent(&self, v: &[DVec4], start: bool, dim: usize) -> Result<Option<DVec4>> {
        Ok(match self {
            End::Clamped(q) => Some(q.checked(if start { "clamped start tangent" } else { "clamped end tangent" }, dim)?),
            End::Bessel => Some(bessel_tangent(v, start)),
            _ => None,
        })
    }
}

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
    /// A different end at each end.
    PerEnd {
        /// The first point's end.
        start: End,
        /// The last point's end.
        end: End,
    },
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
            CardinalEnds::PerEnd { .. } => "per-end",
        }
    }

    /// The first and last point's ends of an open curve; `None` for closed.
    #[must_use]
    pub fn sides(&self) -> Option<(End, End)> {
        Some(match *self {
            CardinalEnds::Open => (End::Open, End::Open),
            CardinalEnds::Duplicate => (End::Duplicate, End::Duplicate),
            CardinalEnds::Reflected => (End::Reflected, End::Reflected),
            CardinalEnds::Clamped { start, end } => (End::Clamped(start), End::Clamped(end)),
            CardinalEnds::Bessel => (End::Bessel, End::Bessel),
            CardinalEnds::Relaxed => (End::Relaxed, End::Relaxed),
            CardinalEnds::Closed => return None,
            CardinalEnds::PerEnd { start, end } => (start, end),
        })
    }

    /// How many of the two ends are open (0 for closed curves).
    fn open_ends(&self) -> usize {
        self.sides().map_or(0, |(a, b)| usize::from(a == End::Open) + usize::from(b == End::Open))
    }

    /// The fewest points these ends need.
    #[must_use]
    pub fn min_points(&self) -> usize {
        let relaxed = self.sides().is_some_and(|(a, b)| a == End::Relaxed || b == End::Relaxed);
        (2 + self.open_ends()).max(if relaxed { 3 } else { 2 })
    }

    /// The segments of a curve of `points` points with these ends: one
    /// per pair of neighbours, less one per open end; closed curves wrap.
    #[must_use]
    pub fn segment_count(&self, points: usize) -> usize {
        self.segment_range(points).len()
    }

    /// Which chords of a curve of `points` points are segments: segment
    /// `k` runs from `V_i` to `V_{i+1}` (wrapping for closed curves) for the
    /// `k`-th `i` of the range. An open end drops its end chord.
    pub(crate) fn segment_range(&self, points: usize) -> std::ops::Range<usize> {
        match self.sides() {
            None => 0..points,
            Some((start, end)) => {
                let first = usize::from(start == End::Open);
                first..points.saturating_sub(1 + usize::from(end == End::Open)).max(first)
            }
        }
    }
}

/// Enough points for `ends` (their [`CardinalEnds::min_points`]), the
/// check of every builder of the cardinal spline of tension `T` (named as
/// the Catmull–Rom spline at `T = 0`, as the user most likely asked; a
/// closed one as closed, since it has no ends).
fn require_points(points: &Points, tension: f64, ends: &CardinalEnds) -> Result<()> {
    let what = match (tension == 0.0, ends.sides().is_none()) {
        (true, false) => "a Catmull–Rom spline with these ends",
        (false, false) => "a cardinal spline with these ends",
        (true, true) => "a closed Catmull–Rom spline",
        (false, true) => "a closed cardinal spline",
    };
    points.require(what, ends.min_points())
}

/// The knot spacing `Δ_i` of every chord `V_i → V_{i+1}` of `v`, the
/// closing chord `V_n → V_0` included for closed curves.
fn chord_spacings(v: &[DVec4], closed: bool, parametrization: Parametrization) -> Result<Vec<f64>> {
    let len = v.len();
    let chords = if closed { len } else { len.saturating_sub(1) };
    (0..chords).map(|i| parametrization.spacing(v[i], v[(i + 1) % len], (i, (i + 1) % len))).collect()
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

/// The phantom point beyond one end of the uniform cardinal spline
/// (docs/math.md#cardinal-ends): `V_{−1}` at the start, `V_{n+1}` at the
/// end, chosen so that the end tangent `s(V_1 − V_{−1})` comes out as the
/// end asks; `None` for an open end, which has none.
fn phantom_point(end: &End, v: &[DVec4], start: bool, s: f64, tension: f64, dim: usize) -> Result<Option<DVec4>> {
    let n = v.len() - 1;
    let divides = |ends: &'static str| if s == 0.0 { Err(SplineError::ZeroScale { s, tension, ends }) } else { Ok(()) };
    Ok(Some(match end {
        End::Open => return Ok(None),
        End::Duplicate => if start { v[0] } else { v[n] },
        End::Reflected => if start { v[0] * 2.0 - v[1] } else { v[n] * 2.0 - v[n - 1] },
        End::Clamped(_) | End::Bessel => {
            divides(end.name())?;
            let q = end.tangent(v, start, dim)?.expect("clamped and Bessel ends have tangents");
            if start { v[1] - q / s } else { v[n - 1] + q / s }
        }
        End::Relaxed => {
            divides("relaxed")?;
            let k = 3.0 / (2.0 * s);
            if start {
                v[1] - (v[1] - v[0]) * k + (v[2] - v[0]) * 0.5
            } else {
                v[n - 1] + (v[n] - v[n - 1]) * k - (v[n] - v[n - 2]) * 0.5
            }
        }
    }))
}

/// Appends the segments of the cardinal spline of tension `T` through
/// `points` to `out`: the windows of four of `V_{−1} … V_{n+1}` (the
/// phantoms of the ends that have one; the wrapped list for closed ends),
/// without building that list.
pub(crate) fn cardinal_segments(points: &Points, tension: f64, ends: &CardinalEnds, parametrization: Parametrization, out: &mut Vec<Segment>) -> Result<()> {
    if !parametrization.is_uniform() {
        return nonuniform_segments(points, tension, ends, parametrization, out);
    }
    let w = Windows::new(points, tension, ends)?;
    out.extend((0..w.count).map(|i| w.segment(i)));
    Ok(())
}

/// The segments of a uniform cardinal spline as the windows of four of
/// `V_{−1} … V_{n+1}` (the phantoms of the ends that have one; the wrapped
/// list for closed ends), without building that list: segment `i` made on
/// demand, so that the batch builds rows without the segments in memory.
pub(crate) struct Windows<'a> {
    v: &'a [DVec4],
    /// The scale `s` of the tension.
    pub s: f64,
    first: Option<DVec4>,
    last: Option<DVec4>,
    closed: bool,
    /// How many segments.
    pub count: usize,
}

impl<'a> Windows<'a> {
    /// The windows of the uniform cardinal spline of tension `T` through `points`.
    pub fn new(points: &'a Points, tension: f64, ends: &CardinalEnds) -> Result<Self> {
        let s = scale_of_tension(tension)?;
        require_points(points, tension, ends)?;
        let v = points.as_slice();
        let len = v.len();
        let Some((start, end)) = ends.sides() else {
            return Ok(Windows { v, s, first: None, last: None, closed: true, count: len });
        };
        let first = phantom_point(&start, v, true, s, tension, points.dim())?;
        let last = phantom_point(&end, v, false, s, tension, points.dim())?;
        let count = len + usize::from(first.is_some()) + usize::from(last.is_some()) - 3;
        Ok(Windows { v, s, first, last, closed: false, count })
    }

    /// Segment `i`: the window from `V_{i−1}` (counting from the first phantom).
    #[inline]
    pub fn segment(&self, i: usize) -> Segment {
        let v = self.v;
        let len = v.len();
        if self.closed {
            return Segment::cardinal(self.s, [v[(i + len - 1) % len], v[i], v[(i + 1) % len], v[(i + 2) % len]]);
        }
        let lead = usize::from(self.first.is_some());
        // Most windows lie within the points; at most two reach a phantom.
        if let Some(w) = i.checked_sub(lead).and_then(|j| v.get(j..j + 4)) {
            return Segment::cardinal(self.s, [w[0], w[1], w[2], w[3]]);
        }
        let at = |k: usize| match (k.checked_sub(lead), self.first, self.last) {
            (None, Some(p), _) => p,
            (Some(j), _, _) if j < len => v[j],
            (_, _, Some(p)) => p,
            _ => unreachable!("indices stay within the phantoms"),
        };
        Segment::cardinal(self.s, [at(i), at(i + 1), at(i + 2), at(i + 3)])
    }
}

/// The derivative in `u` at `V_i` of the non-uniform Catmull–Rom spline,
/// from its neighbours and the knot spacings `Δ_{i−1}` (before) and `Δ_i`
/// (after) (docs/math.md#non-uniform-parametrization); `(V_{i+1} − V_{i−1})/2`
/// when both are 1.
fn catmull_rom_derivative(prev: DVec4, v: DVec4, next: DVec4, before: f64, after: f64) -> DVec4 {
    (v - prev) / before - (next - prev) / (before + after) + (next - v) / after
}

/// Appends the knot spans `Δ_i` of the segments of the non-uniform
/// cardinal spline through `points` (the chords the segments run over).
pub(crate) fn spans(points: &Points, tension: f64, ends: &CardinalEnds, parametrization: Parametrization, out: &mut Vec<f64>) -> Result<()> {
    // The curve's own check, first: fewer points have no segment range.
    require_points(points, tension, ends)?;
    let delta = chord_spacings(points.as_slice(), ends.sides().is_none(), parametrization)?;
    out.extend_from_slice(&delta[ends.segment_range(points.len())]);
    Ok(())
}

/// The cardinal spline of tension `T` under a non-uniform parametrization
/// (docs/math.md#non-uniform-parametrization): segment `i` is the Hermite
/// segment from `V_i` to `V_{i+1}` with tangents `Δ_i m_i` and
/// `Δ_i m_{i+1}`, `m_i = (1 − T) d_i` in `u` at the interior points and the
/// ends' derivative at the end points. With every `Δ = 1` it is the
/// uniform spline of the same ends.
fn nonuniform_segments(points: &Points, tension: f64, ends: &CardinalEnds, parametrization: Parametrization, out: &mut Vec<Segment>) -> Result<()> {
    let k = 2.0 * scale_of_tension(tension)?;
    let sides = ends.sides();
    if let Some((a, b)) = sides {
        if a == End::Duplicate || b == End::Duplicate {
            return Err(SplineError::NonUniformEnds { ends: End::Duplicate.name() });
        }
    }
    require_points(points, tension, ends)?;
    let v = points.as_slice();
    let len = v.len();
    let n = len - 1;
    let closed = sides.is_none();
    // Δ_i of chord i (V_i → V_{i+1}, wrapping on closed curves).
    let delta = chord_spacings(v, closed, parametrization)?;
    let chords = delta.len();
    let interior = |i: usize| -> DVec4 {
        let (p, b) = if i == 0 { (v[n], delta[chords - 1]) } else { (v[i - 1], delta[i - 1]) };
        let (q, a) = if i == n { (v[0], delta[n]) } else { (v[i + 1], delta[i]) };
        catmull_rom_derivative(p, v[i], q, b, a) * k
    };
    // The derivative in u at every point.
    let mut d: Vec<DVec4> = (0..len).map(|i| if closed || (1..n).contains(&i) { interior(i) } else { DVec4::ZERO }).collect();
    let Some((start, end)) = sides else {
        out.extend((0..len).map(|i| Segment::hermite(v[i], v[(i + 1) % len], d[i] * delta[i], d[(i + 1) % len] * delta[i])));
        return Ok(());
    };
    for (side, at_start) in [(start, true), (end, false)] {
        // The end point, its neighbour and the chord's spacing, along the curve.
        let (e, i, h) = if at_start { (0, 1, delta[0]) } else { (n, n - 1, delta[n - 1]) };
        d[e] = match side {
            End::Open => continue,
            End::Duplicate => unreachable!("refused above"),
            // The mirrored neighbour is as far from the end as the real one.
            End::Reflected if at_start => catmull_rom_derivative(v[0] * 2.0 - v[1], v[0], v[1], h, h) * k,
            End::Reflected => catmull_rom_derivative(v[n - 1], v[n], v[n] * 2.0 - v[n - 1], h, h) * k,
            End::Clamped(_) => side.tangent(v, at_start, points.dim())?.expect("clamped"),
            End::Bessel => parabola_end_derivative(v, &delta, at_start),
            // p'' = 0 at the end: in t, m_e = (3(V_e − V_i)·(±1) − m_i)/2.
            End::Relaxed => ((v[e] - v[i]) * (if at_start { -3.0 } else { 3.0 }) - d[i] * h) / (2.0 * h),
        };
    }
    out.extend(ends.segment_range(len).map(|i| Segment::hermite(v[i], v[i + 1], d[i] * delta[i], d[i + 1] * delta[i])));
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
