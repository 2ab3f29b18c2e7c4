//! Kochanek–Bartels (TCB) splines (docs/math.md#kochanek-bartels-splines): Hermite segments whose tangents
//! are shaped by tension, bias and continuity.

use glam::DVec4;

use crate::cardinal::{CardinalEnds, End};
use crate::curve::Curve;
use crate::error::{finite, Result, SplineError};
use crate::points::Points;
use crate::segment::Segment;

/// The shape parameters of one point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tcb {
    /// `T`: 0 is Catmull–Rom, 1 gives zero tangents.
    pub tension: f64,
    /// `b`: positive leans the tangent towards the incoming chord.
    pub bias: f64,
    /// `c`: non-zero breaks the tangent at the point (a corner).
    pub continuity: f64,
}

impl Tcb {
    /// `T = b = c = 0`: Catmull–Rom.
    pub const CATMULL_ROM: Tcb = Tcb { tension: 0.0, bias: 0.0, continuity: 0.0 };

    /// A triple.
    #[must_use]
    pub fn new(tension: f64, bias: f64, continuity: f64) -> Self {
        Tcb { tension, bias, continuity }
    }

    fn check(&self) -> Result<()> {
        // One tension rule for cardinal and Kochanek–Bartels: the scale
        // (1 − T)/2 of both tangent formulas must not be negative.
        let s = crate::cardinal::scale_of_tension(self.tension)?;
        let (b, c) = (finite("the bias", self.bias)?, finite("the continuity", self.continuity)?);
        // Finite parameters can still overflow in the weights, whose NaN
        // tangents read as a segment's overflow (coordinates too large?).
        let weights = [(1.0 + b) * (1.0 - c), (1.0 - b) * (1.0 + c), (1.0 + b) * (1.0 + c), (1.0 - b) * (1.0 - c)];
        if weights.iter().any(|w| !(w * s).is_finite()) {
            return Err(SplineError::WeightOverflow { tension: self.tension, bias: b, continuity: c });
        }
        Ok(())
    }

    /// The outgoing tangent at `v` (start of the segment `v → next`).
    fn outgoing(&self, prev: DVec4, v: DVec4, next: DVec4) -> DVec4 {
        let Tcb { tension: t, bias: b, continuity: c } = *self;
        ((v - prev) * ((1.0 + b) * (1.0 - c)) + (next - v) * ((1.0 - b) * (1.0 + c))) * ((1.0 - t) / 2.0)
    }

    /// The incoming tangent at `v` (end of the segment `prev → v`).
    fn incoming(&self, prev: DVec4, v: DVec4, next: DVec4) -> DVec4 {
        let Tcb { tension: t, bias: b, continuity: c } = *self;
        ((v - prev) * ((1.0 + b) * (1.0 + c)) + (next - v) * ((1.0 - b) * (1.0 - c))) * ((1.0 - t) / 2.0)
    }
}

/// One triple for the whole curve, or one per point.
#[derive(Debug, Clone, PartialEq)]
pub enum TcbParams {
    /// The same triple at every point.
    Uniform(Tcb),
    /// The triple of point `i` shapes the tangents at `V_i`.
    PerPoint(Vec<Tcb>),
}

impl TcbParams {
    fn at(&self, i: usize) -> Tcb {
        match self {
            TcbParams::Uniform(p) => *p,
            TcbParams::PerPoint(v) => v[i],
        }
    }

    fn check(&self, points: usize) -> Result<()> {
        match self {
            TcbParams::Uniform(p) => p.check(),
            TcbParams::PerPoint(v) => {
                if v.len() != points {
                    return Err(SplineError::ParameterCount { what: "the per-point TCB parameters", expected: points, given: v.len() });
                }
                v.iter().enumerate().try_for_each(|(point, p)| p.check().map_err(|e| SplineError::AtPoint { point, source: Box::new(e) }))
            }
        }
    }
}

impl Curve {
    /// The Kochanek–Bartels spline through `points` (docs/math.md#kochanek-bartels-splines).
    ///
    /// - **Interpolation**: passes through every point (open ends: through
    ///   `V_1 … V_{n−1}`).
    /// - **Tangency**: outgoing and incoming tangents at `V_i` from the TCB
    ///   formulas of docs/math.md#kochanek-bartels-splines with the triple of `V_i`.
    /// - **Continuity**: C¹ when `c = 0` (and equal triples at a joint);
    ///   `c ≠ 0` gives a corner; not C² in general.
    /// - **Ends**: open, duplicated, reflected (mirrored neighbours), closed,
    ///   and clamped, Bessel or relaxed end tangents; with [`Tcb::CATMULL_ROM`] it is Catmull–Rom exactly.
    /// - **Parametrization**: uniform, segment `i` is `u ∈ [i, i+1]`, `t ∈ [0, 1]`.
    /// - **Changes are local**: a point or its triple moves the segments around it.
    ///
    /// ```
    /// use splajn::{CardinalEnds, Curve, Points, Tcb, TcbParams};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])?;
    /// let c = Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(0.0, 0.0, 0.5)), CardinalEnds::Duplicate)?;
    /// assert_eq!(c.segment_count(), 3);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn kochanek_bartels(points: &Points, params: &TcbParams, ends: CardinalEnds) -> Result<Curve> {
        let mut segments = Vec::new();
        kochanek_segments(points, params, &ends, &mut segments)?;
        Curve::checked(points.dim(), segments)
    }
}

/// Appends the segments of the Kochanek–Bartels spline through `points` to `out`.
pub(crate) fn kochanek_segments(points: &Points, params: &TcbParams, ends: &CardinalEnds, out: &mut Vec<Segment>) -> Result<()> {
    // A closed curve has no ends.
    points.require(if ends.sides().is_none() { "a closed Kochanek–Bartels spline" } else { "a Kochanek–Bartels spline with these ends" }, ends.min_points())?;
    params.check(points.len())?;
    let v = points.as_slice();
    let n = v.len() - 1;
    let len = v.len();
    // Neighbours of V_i: wrapped for closed ends, mirrored for reflected
    // ends, duplicated otherwise (an end's duplicated neighbour only enters
    // tangents that clamped and relaxed ends replace, and none for open ends).
    let sides = ends.sides();
    let prev = |i: usize| match (i, sides) {
        (0, None) => v[n],
        (0, Some((End::Reflected, _))) => v[0] * 2.0 - v[1],
        (0, _) => v[0],
        _ => v[i - 1],
    };
    let next = |i: usize| match (i < n, sides) {
        (true, _) => v[i + 1],
        (false, None) => v[0],
        (false, Some((_, End::Reflected))) => v[n] * 2.0 - v[n - 1],
        (false, _) => v[n],
    };
    let outgoing = |i: usize| params.at(i).outgoing(prev(i), v[i], next(i));
    let incoming = |i: usize| params.at(i).incoming(prev(i), v[i], next(i));
    let seg = |i: usize, j: usize| Segment::hermite(v[i], v[j], outgoing(i), incoming(j));
    let Some((start, end)) = sides else {
        out.extend((0..=n).map(|i| seg(i, (i + 1) % len)));
        return Ok(());
    };
    let at = out.len();
    out.extend(ends.segment_range(len).map(|i| seg(i, i + 1)));
    let s = &mut out[at..];
    let m = s.len();
    if start != End::Open {
        if let Some(q0) = start.tangent(v, true, points.dim())? {
            s[0].geometry[2] = q0;
        } else if start == End::Relaxed {
            // h'' = 0 at the end point: the natural row of docs/math.md#end-conditions.
            let g = s[0].geometry;
            s[0].geometry[2] = ((g[1] - g[0]) * 3.0 - g[3]) * 0.5;
        }
    }
    if end != End::Open {
        if let Some(qn) = end.tangent(v, false, points.dim())? {
            s[m - 1].geometry[3] = qn;
        } else if end == End::Relaxed {
            let g = s[m - 1].geometry;
            s[m - 1].geometry[3] = ((g[1] - g[0]) * 3.0 - g[2]) * 0.5;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (issue 10): cardinal refused T > 1 but Kochanek–Bartels
    /// with b = c = 0, the same curve, accepted it.
    #[test]
    fn kochanek_bartels_refuses_tension_above_one_like_cardinal() {
        let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]]).unwrap();
        let cardinal = Curve::cardinal(&p, 1.5, CardinalEnds::Duplicate).unwrap_err();
        let kb = Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(1.5, 0.0, 0.0)), CardinalEnds::Duplicate).unwrap_err();
        assert_eq!(kb, cardinal);
        assert_eq!(kb, SplineError::NegativeScale { tension: 1.5, s: -0.25 });
        let per_point = TcbParams::PerPoint(vec![Tcb::CATMULL_ROM, Tcb::new(1.0 + 1e-12, 0.0, 0.0), Tcb::CATMULL_ROM, Tcb::CATMULL_ROM]);
        let e = Curve::kochanek_bartels(&p, &per_point, CardinalEnds::Open).unwrap_err();
        assert!(matches!(e, SplineError::AtPoint { point: 1, ref source } if matches!(**source, SplineError::NegativeScale { .. })), "{e:?}");
        // T = 1 (zero tangents) and T < 0 stay allowed, as for cardinal.
        for t in [1.0, -3.0] {
            Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(t, 0.2, -0.1)), CardinalEnds::Relaxed).unwrap();
        }
        let e = Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(f64::NAN, 0.0, 0.0)), CardinalEnds::Open).unwrap_err();
        assert!(matches!(e, SplineError::NonFiniteParameter { what: "the tension", .. }), "{e}");
    }

    /// Finite bias and continuity whose weights overflow gave NaN tangents,
    /// reported as "segment 0 overflows: its geometry holds NaN
    /// (coordinates too large?)" of the unit-sized points.
    #[test]
    fn weights_that_overflow_name_the_parameters() {
        let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]]).unwrap();
        let e = Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(0.0, 1e300, 1e300)), CardinalEnds::Duplicate).unwrap_err();
        assert_eq!(e.to_string(), "the tension 0, bias 1e300 and continuity 1e300 overflow: the tangent weights (1 − T)(1 ± b)(1 ± c)/2 are not finite");
        // The scale's half: weights of 10²⁰⁰ each, times (1 − T)/2 = 10³⁰⁰.
        let e = Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(-2e300, 1e100, 1e100)), CardinalEnds::Duplicate).unwrap_err();
        assert!(matches!(e, SplineError::WeightOverflow { .. }), "{e}");
        // Large but finite weights stay allowed.
        Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(0.0, 1e100, -1e100)), CardinalEnds::Duplicate).unwrap();
    }
}
