//! The global C² spline on non-uniform knots (docs/math.md#non-uniform-global-spline):
//! the tangent system of [`super::global`] with every row weighted by the
//! knot spacings `Δ_i`, solved for the derivatives `d_i` in `u`; segment
//! `i` is the Hermite segment with tangents `Δ_i d_i` and `Δ_i d_{i+1}`.
//! SciPy's `CubicSpline(x = knots)` is the same spline (tested).

use glam::DVec4;

use super::global::{EndCondition, GlobalEnds};
use super::tridiag::Tridiagonal;
use crate::error::{Result, SplineError};
use crate::parametrization::{parabola_end_derivative, Parametrization};
use crate::points::Points;
use crate::segment::Segment;

/// Where a global spline's knots come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Knots {
    /// Spaced by the points (`Δ_i = |R_{i+1} − R_i|^α`).
    Spacing(Parametrization),
    /// Given: `u_0 < u_1 < … < u_k`, one per segment end (a closed curve's
    /// last is its return to the first point).
    Values(Vec<f64>),
}

/// The knot spacings `Δ_i` of the `chords` chords of `r` (wrapping for
/// closed curves), scaled by their mean: the spline is the same for knots
/// `λu` (only `Δ_i d_i` enters a segment), and spacings near 1 keep the
/// rows' pivots away from the solver's vanishing-pivot bound whatever the
/// units. Returns the spacings and the mean `λ`.
fn spacings(r: &[DVec4], chords: usize, knots: &Knots, points: usize) -> Result<(Vec<f64>, f64)> {
    let mut delta = Vec::with_capacity(chords);
    match knots {
        Knots::Spacing(p) => {
            for i in 0..chords {
                // (A closed curve's `r` repeats its first point last.)
                delta.push(p.spacing(r[i], r[(i + 1) % r.len()], (i, (i + 1) % points))?);
            }
        }
        Knots::Values(u) => {
            if u.len() != chords + 1 {
                return Err(SplineError::KnotCount { expected: chords + 1, given: u.len() });
            }
            for (i, w) in u.windows(2).enumerate() {
                let d = w[1] - w[0];
                if w[0].is_finite() && w[1].is_finite() && d == f64::INFINITY {
                    return Err(SplineError::KnotSpan { knot: i + 1, value: w[1], previous: w[0] });
                }
                if !(w[0].is_finite() && w[1].is_finite() && d > 0.0 && d.is_finite()) {
                    return Err(SplineError::KnotOrder { knot: i + 1, value: w[1], previous: w[0] });
                }
                delta.push(d);
            }
        }
    }
    // Summed as it is unless that overflows (spans near 10³⁰⁸ each, where
    // the mean of inf made every spacing 0, "singular"): then each over
    // the count first, which cannot.
    let sum = delta.iter().sum::<f64>();
    let mean = if sum.is_finite() { sum / chords as f64 } else { delta.iter().map(|d| d / chords as f64).sum::<f64>() };
    for d in &mut delta {
        *d /= mean;
    }
    Ok((delta, mean))
}

/// One end row in `u` as `(diagonal, off-diagonal, right-hand side)`: the
/// diagonal multiplies the end derivative, the off-diagonal its neighbour's.
/// Given derivatives arrive in the caller's units of `u` and are scaled by
/// `λ^order` to the normalised knots.
fn end_row(cond: &EndCondition, start: bool, r: &[DVec4], h: &[f64], lambda: f64, dim: usize) -> Result<(f64, f64, DVec4)> {
    let k = r.len() - 1;
    // The end chord and spacing, and the next ones inwards, along the curve.
    let (c0, h0, c1, h1) = if start {
        (r[1] - r[0], h[0], if k > 1 { r[2] - r[1] } else { DVec4::ZERO }, if k > 1 { h[1] } else { 1.0 })
    } else {
        (r[k] - r[k - 1], h[k - 1], if k > 1 { r[k - 1] - r[k - 2] } else { DVec4::ZERO }, if k > 1 { h[k - 2] } else { 1.0 })
    };
    let label = |what| crate::tangents::global::end_label(start, what);
    // A given second derivative enters with − at the start, + at the end.
    let m_sign = if start { -0.5 } else { 0.5 };
    Ok(match cond {
        EndCondition::Clamped(q) => (1.0, 0.0, q.checked(label("clamped"), dim)? * lambda),
        EndCondition::Bessel => (1.0, 0.0, parabola_end_derivative(r, h, start)),
        EndCondition::Natural => (2.0, 1.0, c0 * (3.0 / h0)),
        EndCondition::Second(m) => (2.0, 1.0, c0 * (3.0 / h0) + m.checked(label("second"), dim)? * (lambda * lambda * h0 * m_sign)),
        EndCondition::Quadratic => (1.0, 1.0, c0 * (2.0 / h0)),
        EndCondition::Third(d) => (1.0, 1.0, c0 * (2.0 / h0) + d.checked(label("third"), dim)? * (lambda.powi(3) * h0 * h0 / 6.0)),
        // h''' continuous at the inner point, with the inner row eliminated.
        EndCondition::NotAKnot => (h1, h0 + h1, (c1 * (h0 * h0 / h1) + c0 * (3.0 * h1 + 2.0 * h1 * h1 / h0)) / (h0 + h1)),
    })
}

/// The interior row at point `i`: `Δ_i d_{i−1} + 2(Δ_{i−1} + Δ_i) d_i + Δ_{i−1} d_{i+1} = 3[Δ_{i−1} c_i/Δ_i + Δ_i c_{i−1}/Δ_{i−1}]`.
fn interior(before: DVec4, hb: f64, after: DVec4, ha: f64) -> (f64, f64, f64, DVec4) {
    (ha, 2.0 * (hb + ha), hb, (after * (hb / ha) + before * (ha / hb)) * 3.0)
}

fn singular(row: usize) -> SplineError {
    SplineError::Singular { reason: format!("the pivot of row {row} vanished") }
}

/// The derivatives in the normalised `u` at every point of the open curve `r`.
fn solve_ends(r: &[DVec4], h: &[f64], lambda: f64, start: &EndCondition, end: &EndCondition, dim: usize) -> Result<Vec<DVec4>> {
    let k = r.len() - 1;
    let nak = |c: &EndCondition| *c == EndCondition::NotAKnot;
    if k == 2 && nak(start) && nak(end) {
        // Both conditions ask for the parabola through the three points.
        let middle = ((r[1] - r[0]) * (h[1] / h[0]) + (r[2] - r[1]) * (h[0] / h[1])) / (h[0] + h[1]);
        return Ok(vec![parabola_end_derivative(r, h, true), middle, parabola_end_derivative(r, h, false)]);
    }
    // With one segment there is no inner knot: not-a-knot is the parabolic run-out.
    let lower = |c: &EndCondition| if k == 1 && nak(c) { EndCondition::Quadratic } else { *c };
    let (start, end) = (lower(start), lower(end));
    let (b0, c0, d0) = end_row(&start, true, r, h, lambda, dim)?;
    let (bk, ak, dk) = end_row(&end, false, r, h, lambda, dim)?;
    let third = |c: &EndCondition| matches!(c, EndCondition::Quadratic | EndCondition::Third(_));
    if k == 1 && third(&start) && third(&end) {
        // Both rows read d_0 + d_1 = …: consistent only for one third
        // derivative, and then every such cubic has it; take the symmetric one.
        let tol = 1e-12 * (1.0 + d0.abs().max_element().max(dk.abs().max_element()));
        if !d0.abs_diff_eq(dk, tol) {
            return Err(SplineError::Singular { reason: "with one segment, third-derivative conditions at both ends must ask for the same third derivative".into() });
        }
        return Ok(vec![d0 * 0.5, d0 * 0.5]);
    }
    let mut sys = Tridiagonal::with_capacity(k + 1);
    sys.push(0.0, b0, c0, d0);
    for i in 1..k {
        let (a, b, c, d) = interior(r[i] - r[i - 1], h[i - 1], r[i + 1] - r[i], h[i]);
        sys.push(a, b, c, d);
    }
    sys.push(ak, bk, 0.0, dk);
    sys.solve().map_err(|s| singular(s.row))
}

/// The cyclic (`sign = 1`) or acyclic (`sign = −1`) system on `r` (with
/// `k` chords): unknowns `d_0 … d_{k−1}`, and `d_k = sign · d_0`.
fn solve_periodic(r: &[DVec4], h: &[f64], sign: f64) -> Result<Vec<DVec4>> {
    let k = r.len() - 1;
    let chord = |i: usize| r[i + 1] - r[i];
    let mut sys = Tridiagonal::with_capacity(k);
    // Across the seam the chord before point 0 is the last one, signed.
    let (a0, b0, c0, d0) = interior(chord(k - 1) * sign, h[k - 1], chord(0), h[0]);
    sys.push(0.0, b0, c0, d0);
    for i in 1..k {
        let (a, b, c, d) = interior(chord(i - 1), h[i - 1], chord(i), h[i]);
        sys.push(a, b, if i + 1 < k { c } else { 0.0 }, d);
    }
    // The corners: d_{−1} = sign · d_{k−1} in row 0, d_k = sign · d_0 in row k − 1.
    let last_c = if k >= 2 { h[k - 2] } else { h[0] };
    let mut d = sys.solve_cyclic(a0 * sign, last_c * sign).map_err(|s| singular(s.row))?;
    d.push(d[0] * sign);
    Ok(d)
}

/// The points the segments run through: a closed curve's first one again at the end.
fn knot_points<'a>(points: &'a Points, ends: &GlobalEnds) -> std::borrow::Cow<'a, [DVec4]> {
    let given = points.as_slice();
    if *ends == GlobalEnds::Closed {
        given.iter().copied().chain(std::iter::once(given[0])).collect::<Vec<_>>().into()
    } else {
        given.into()
    }
}

/// Appends the knot spans `u_{i+1} − u_i` of the segments of the global
/// spline through `points` on `knots`, in the knots' own units (given
/// knots' differences as they are, not rescaled by the mean and back).
pub(crate) fn knot_spans(points: &Points, ends: &GlobalEnds, knots: &Knots, out: &mut Vec<f64>) -> Result<()> {
    points.require("a global C² Hermite spline", 2)?;
    let r = &knot_points(points, ends)[..];
    let (h, lambda) = spacings(r, r.len() - 1, knots, points.len())?;
    match knots {
        Knots::Values(u) => out.extend(u.windows(2).map(|w| w[1] - w[0])),
        Knots::Spacing(_) => out.extend(h.iter().map(|d| d * lambda)),
    }
    Ok(())
}

/// Appends the segments of the global spline through `points` on `knots`.
pub(crate) fn global_knot_segments(points: &Points, ends: &GlobalEnds, knots: &Knots, out: &mut Vec<Segment>) -> Result<()> {
    let dim = points.dim();
    points.require("a global C² Hermite spline", 2)?;
    let r = &knot_points(points, ends)[..];
    let k = r.len() - 1;
    let (h, lambda) = spacings(r, k, knots, points.len())?;
    let d = match ends {
        GlobalEnds::Ends { start, end } => solve_ends(r, &h, lambda, start, end, dim)?,
        GlobalEnds::Cyclic => solve_periodic(r, &h, 1.0)?,
        GlobalEnds::Acyclic => solve_periodic(r, &h, -1.0)?,
        GlobalEnds::Closed => solve_periodic(r, &h, 1.0)?,
    };
    super::global::check_solved(r, &d, Some(&h))?;
    out.extend((0..k).map(|i| Segment::hermite(r[i], r[i + 1], d[i] * h[i], d[i + 1] * h[i])));
    Ok(())
}
