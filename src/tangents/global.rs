//! The global C² Hermite spline (docs/math.md#global-c2-spline): tangents so that the second
//! derivative is continuous at every inner joint, with the end conditions of
//! docs/math.md#end-conditions, solved in O(k) (docs/math.md#solving).

use glam::DVec4;

use super::tridiag::{Singular, Tridiagonal};
use crate::curve::{hermite_segments, Curve};
use crate::segment::Segment;
use crate::error::{Result, SplineError};
use crate::points::{Points, Vector};

/// The condition at one end of a non-periodic global spline (docs/math.md#end-conditions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndCondition {
    /// The end tangent is given: `r'_0 = q_0`.
    Clamped(Vector),
    /// Clamped with the tangent of the parabola through the three end points;
    /// with one segment, the chord.
    Bessel,
    /// `h'' = 0` at the end point (also called relaxed).
    Natural,
    /// The second derivative at the end point is given (`Natural` is zero).
    Second(Vector),
    /// The end segment is a parabola: `h''' = 0`.
    Quadratic,
    /// The third derivative of the end segment is given (`Quadratic` is zero).
    Third(Vector),
    /// `h'''` is continuous at the first (last) inner point.
    NotAKnot,
}

/// How the ends of a global spline are tied down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GlobalEnds {
    /// One condition for each end.
    Ends {
        /// The condition at the first point.
        start: EndCondition,
        /// The condition at the last point.
        end: EndCondition,
    },
    /// `r'_k = r'_0` and `h''` continuous across the seam.
    Cyclic,
    /// `r'_k = −r'_0` and `h''` flips sign across the seam.
    Acyclic,
    /// The curve returns to its first point and is cyclic there.
    Closed,
}

impl GlobalEnds {
    /// The same condition at both ends.
    #[must_use]
    pub fn both(c: EndCondition) -> Self {
        GlobalEnds::Ends { start: c, end: c }
    }

    /// Natural at both ends, the default.
    pub const NATURAL: GlobalEnds = GlobalEnds::Ends { start: EndCondition::Natural, end: EndCondition::Natural };
}

impl Default for GlobalEnds {
    fn default() -> Self {
        Self::NATURAL
    }
}

/// Which end a row belongs to.
#[derive(Clone, Copy, PartialEq)]
enum Side {
    Start,
    End,
}

impl Side {
    fn label(self, what: &'static str) -> &'static str {
        match (self, what) {
            (Side::Start, "clamped") => "clamped start tangent",
            (Side::End, "clamped") => "clamped end tangent",
            (Side::Start, "second") => "second derivative at the start",
            (Side::End, "second") => "second derivative at the end",
            (Side::Start, _) => "third derivative at the start",
            (Side::End, _) => "third derivative at the end",
        }
    }
}

/// The name of a given end vector in messages.
pub(crate) fn end_label(start: bool, what: &'static str) -> &'static str {
    (if start { Side::Start } else { Side::End }).label(what)
}

/// One end row of docs/math.md#end-conditions as `(diagonal, off-diagonal, right-hand side)`:
/// the diagonal multiplies the end tangent (`r'_0` or `r'_k`), the
/// off-diagonal its neighbour (`r'_1` or `r'_{k−1}`).
fn end_row(cond: &EndCondition, side: Side, r: &[DVec4], dim: usize) -> Result<(f64, f64, DVec4)> {
    let k = r.len() - 1;
    // The chord at this end, oriented along the curve.
    let chord = match side {
        Side::Start => r[1] - r[0],
        Side::End => r[k] - r[k - 1],
    };
    // A given second derivative enters as `− m_0/2` at the start, `+ m_k/2` at the end.
    let m_sign = if side == Side::Start { -0.5 } else { 0.5 };
    Ok(match cond {
        EndCondition::Clamped(q) => (1.0, 0.0, q.checked(side.label("clamped"), dim)?),
        EndCondition::Bessel => (1.0, 0.0, bessel_tangent(r, side == Side::Start)),
        EndCondition::Natural => (2.0, 1.0, chord * 3.0),
        EndCondition::Second(m) => (2.0, 1.0, chord * 3.0 + m.checked(side.label("second"), dim)? * m_sign),
        EndCondition::Quadratic => (1.0, 1.0, chord * 2.0),
        EndCondition::Third(d) => (1.0, 1.0, chord * 2.0 + d.checked(side.label("third"), dim)? / 6.0),
        EndCondition::NotAKnot => match side {
            Side::Start => (1.0, 2.0, (r[0] * -5.0 + r[1] * 4.0 + r[2]) * 0.5),
            Side::End => (1.0, 2.0, (r[k] * 5.0 - r[k - 1] * 4.0 - r[k - 2]) * 0.5),
        },
    })
}

/// The Bessel end tangent (docs/math.md#end-conditions): the derivative of the parabola
/// through the three end points at the end point; the chord for one segment.
#[must_use]
pub(crate) fn bessel_tangent(r: &[DVec4], start: bool) -> DVec4 {
    let k = r.len() - 1;
    match (k, start) {
        (1, _) => r[1] - r[0],
        (_, true) => (r[0] * -3.0 + r[1] * 4.0 - r[2]) * 0.5,
        (_, false) => (r[k - 2] - r[k - 1] * 4.0 + r[k] * 3.0) * 0.5,
    }
}

/// The third derivative that a row `r'_0 + r'_1 = …` prescribes (quadratic
/// is zero), or `None` for the other conditions.
fn third_of(cond: &EndCondition, what: &'static str, dim: usize) -> Result<Option<DVec4>> {
    match cond {
        EndCondition::Quadratic => Ok(Some(DVec4::ZERO)),
        EndCondition::Third(d) => d.checked(what, dim).map(Some),
        _ => Ok(None),
    }
}

/// Solves the tangents of the global C² spline through `points`: one per
/// point, plus for [`GlobalEnds::Closed`] the tangent back at the first
/// point (equal to the first), so that there is always one per segment end.
pub fn global_tangents(points: &Points, ends: &GlobalEnds) -> Result<Vec<DVec4>> {
    let mut out = Vec::new();
    global_tangents_into(points, ends, &mut out)?;
    Ok(out)
}

/// [`global_tangents`] into `out`, which is cleared first and keeps its
/// allocation: solving many curves (or many frames) reuses one buffer
/// instead of faulting in fresh pages each time.
pub fn global_tangents_into(points: &Points, ends: &GlobalEnds, out: &mut Vec<DVec4>) -> Result<()> {
    let dim = points.dim();
    let r = points.as_slice();
    out.clear();
    match ends {
        GlobalEnds::Ends { start, end } => {
            points.require("a global C² Hermite spline", 2)?;
            solve_ends(r, start, end, dim, out)
        }
        GlobalEnds::Cyclic | GlobalEnds::Acyclic => {
            points.require("a periodic global C² Hermite spline", 2)?;
            out.extend(solve_periodic(r, if *ends == GlobalEnds::Cyclic { 1.0 } else { -1.0 })?);
            Ok(())
        }
        GlobalEnds::Closed => {
            points.require("a closed global C² Hermite spline", 2)?;
            out.extend(solve_periodic(&closed_points(r), 1.0)?);
            Ok(())
        }
    }
}

/// The points of a closed curve: the first one again at the end.
fn closed_points(r: &[DVec4]) -> Vec<DVec4> {
    let mut v = Vec::with_capacity(r.len() + 1);
    v.extend_from_slice(r);
    v.push(r[0]);
    v
}

fn singular(s: Singular) -> SplineError {
    SplineError::Singular { reason: format!("the pivot of row {} vanished", s.row) }
}

fn solve_ends(r: &[DVec4], start: &EndCondition, end: &EndCondition, dim: usize, out: &mut Vec<DVec4>) -> Result<()> {
    let k = r.len() - 1;
    let nak_start = *start == EndCondition::NotAKnot;
    let nak_end = *end == EndCondition::NotAKnot;
    if k == 2 && nak_start && nak_end {
        // The two conditions coincide: the parabola through the three points (docs/math.md#end-conditions).
        out.extend([bessel_tangent(r, true), (r[2] - r[0]) * 0.5, bessel_tangent(r, false)]);
        return Ok(());
    }
    // With one segment there is no inner knot: not-a-knot reads as the
    // lowest-degree curve, the parabolic run-out.
    let lower = |c: &EndCondition| if k == 1 && *c == EndCondition::NotAKnot { EndCondition::Quadratic } else { *c };
    let (start, end) = (lower(start), lower(end));
    if k == 1 {
        let d0 = third_of(&start, "third derivative at the start", dim)?;
        let d1 = third_of(&end, "third derivative at the end", dim)?;
        if let (Some(d0), Some(d1)) = (d0, d1) {
            // Both rows read r'_0 + r'_1 = 2(R_1 − R_0) + D/6: singular unless D_0 = D_1.
            let tol = 1e-12 * (1.0 + d0.abs().max_element().max(d1.abs().max_element()));
            if !d0.abs_diff_eq(d1, tol) {
                return Err(SplineError::Singular {
                    reason: format!(
                        "with one segment, third-derivative conditions at both ends need D_0 = D_k, \
                         but D_0 = {:?} and D_k = {:?}",
                        &d0.to_array()[..dim],
                        &d1.to_array()[..dim]
                    ),
                });
            }
            // Every cubic with r'_0 + r'_1 = c has h''' = D; take the symmetric one.
            let t = (r[1] - r[0]) + d0 / 12.0;
            out.extend([t, t]);
            return Ok(());
        }
    }
    let first = end_row(&start, Side::Start, r, dim)?;
    let (bk, ak, dk) = end_row(&end, Side::End, r, dim)?;
    thomas_interior(r, first, (ak, bk, dk), out).map_err(singular)
}

/// Thomas' algorithm for the rows of docs/math.md#global-c2-spline: the start row
/// `(b_0, c_0, d_0)`, the interior rows (A) `r'_{i−1} + 4r'_i + r'_{i+1} =
/// 3(R_{i+1} − R_{i−1})` formed on the fly, and the end row
/// `(a_k, b_k, d_k)`. The elimination factors `c'_i = 1/(4 − c'_{i−1})`
/// depend on the start row only and reach their fixed point `2 − √3` in
/// about 15 rows; from then on they are reused without dividing (the same
/// numbers Thomas' algorithm computes, without its serial division).
fn thomas_interior(r: &[DVec4], (b0, c0, d0): (f64, f64, DVec4), (ak, bk, dk): (f64, f64, DVec4), x: &mut Vec<DVec4>) -> Result<(), Singular> {
    let k = r.len() - 1;
    if super::tridiag::vanishes(b0, b0.abs() + c0.abs()) {
        return Err(Singular { row: 0 });
    }
    // The factors until they reach their fixed point; `fixed` after that.
    let mut cp: Vec<f64> = Vec::with_capacity(32);
    cp.push(c0 / b0);
    let mut fixed = None;
    let mut i = 1;
    while i < k && fixed.is_none() {
        let prev = cp[i - 1];
        let c = 1.0 / (4.0 - prev);
        if c == prev {
            fixed = Some(c);
        } else {
            cp.push(c);
        }
        i += 1;
    }
    let factor = |i: usize| if i < cp.len() { cp[i] } else { fixed.expect("converged past the stored factors") };
    let pivot = bk - ak * factor(k - 1);
    if super::tridiag::vanishes(pivot, bk.abs() + (ak * factor(k - 1)).abs()) {
        return Err(Singular { row: k });
    }
    x.clear();
    x.reserve(k + 1);
    // The forward sweep up to row `upto` (exclusive); row k has the end row.
    let forward = |x: &mut Vec<DVec4>, upto: usize| {
        while x.len() < upto {
            let i = x.len();
            let v = match i {
                0 => d0 / b0,
                _ if i == k => (dk - x[k - 1] * ak) / pivot,
                _ => ((r[i + 1] - r[i - 1]) * 3.0 - x[i - 1]) * factor(i),
            };
            x.push(v);
        }
    };
    // The backward sweep in cache-sized blocks, one block behind the
    // forward sweep, so that the points and tangents stream through memory
    // once. A block ends `TAIL` rows before the rows it needs are final:
    // `x_i = x'_i − c_i x_{i+1}` forgets its start by `c ≈ 0.27` per row, so
    // starting `TAIL` rows further on from `x'` alone is exact to far below
    // f64 round-off (0.27⁶⁴ ≈ 10⁻³⁷); the last block is swept exactly.
    const ROWS: usize = 4096;
    const TAIL: usize = 64;
    let n = k + 1;
    forward(x, ROWS.min(n));
    let mut start = 0;
    while start < n {
        let end = (start + ROWS).min(n);
        forward(x, (end + ROWS).min(n));
        if x.len() == n && end + TAIL >= n {
            for i in (start..k).rev() {
                let next = x[i + 1];
                x[i] -= next * factor(i);
            }
            break;
        }
        let mut y = x[end + TAIL - 1];
        for i in (end..end + TAIL - 1).rev() {
            y = x[i] - y * factor(i);
        }
        for i in (start..end).rev() {
            y = x[i] - y * factor(i);
            x[i] = y;
        }
        start = end;
    }
    Ok(())
}

/// The cyclic (`sign = 1`) or acyclic (`sign = −1`) system of docs/math.md#periodic-and-closed for
/// the unknowns `r'_0 … r'_{k−1}`; returns all `k + 1` tangents with
/// `r'_k = sign · r'_0`.
fn solve_periodic(r: &[DVec4], sign: f64) -> Result<Vec<DVec4>> {
    let k = r.len() - 1;
    let mut sys = Tridiagonal::with_capacity(k);
    sys.push(0.0, 4.0, 1.0, ((r[1] - r[0]) + (r[k] - r[k - 1]) * sign) * 3.0);
    for i in 0..k.saturating_sub(2) {
        sys.push(1.0, 4.0, 1.0, (r[i + 2] - r[i]) * 3.0); // (A)
    }
    if k >= 2 {
        sys.push(1.0, 4.0, 0.0, (r[k] - r[k - 2]) * 3.0);
    }
    let mut t = sys.solve_cyclic(sign, sign).map_err(singular)?;
    t.push(t[0] * sign);
    Ok(t)
}

impl Curve {
    /// The global C² Hermite spline through `points` (docs/math.md#global-c2-spline).
    ///
    /// - **Interpolation**: passes through every point, in order.
    /// - **Tangency**: the tangents are solved so that `h''` is continuous at
    ///   every inner point; the ends follow `ends`.
    /// - **Continuity**: C² (across the seam too for cyclic and closed; with
    ///   the signs of `r'` and `h''` flipped for acyclic).
    /// - **Ends**: see [`EndCondition`] and [`GlobalEnds`], each end on its own.
    /// - **Parametrization**: uniform, segment `i` is `u ∈ [i, i+1]`, `t ∈ [0, 1]`.
    /// - **Changes are global**: moving one point moves the whole curve.
    ///
    /// With `k` segments (`k + 1` points; `k` points for closed) the tangents
    /// cost O(k) time and memory, solved in f64.
    ///
    /// ```
    /// use splajn::{Curve, EndCondition, GlobalEnds, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0]])?;
    /// let c = Curve::global(&p, GlobalEnds::both(EndCondition::NotAKnot))?;
    /// assert_eq!(c.segment_count(), 3);
    /// assert!((c.position(1.0)? - glam::DVec4::new(1.0, 2.0, 0.0, 0.0)).length() < 1e-12);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn global(points: &Points, ends: GlobalEnds) -> Result<Curve> {
        let mut segments = Vec::new();
        global_segments(points, &ends, &mut Vec::new(), &mut segments)?;
        Curve::checked(points.dim(), segments)
    }

    /// The global C² Hermite spline through `points` on non-uniform
    /// `knots` (docs/math.md#non-uniform-global-spline): given knot values,
    /// as SciPy's `CubicSpline(x = knots)`, or knots spaced by the points
    /// (chordal, centripetal). Segment `i` still runs over `t ∈ [0, 1]`;
    /// clamped, second- and third-derivative end values are derivatives in
    /// the knots' `u`.
    ///
    /// ```
    /// use splajn::{Curve, GlobalEnds, Knots, Points};
    /// let p = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0]])?;
    /// let c = Curve::global_on(&p, GlobalEnds::NATURAL, &Knots::Values(vec![0.0, 0.5, 2.0, 2.5]))?;
    /// assert_eq!(c.segment_count(), 3);
    /// # Ok::<(), splajn::SplineError>(())
    /// ```
    pub fn global_on(points: &Points, ends: GlobalEnds, knots: &super::knots::Knots) -> Result<Curve> {
        let mut segments = Vec::new();
        crate::tangents::knots::global_knot_segments(points, &ends, knots, &mut segments)?;
        Curve::checked(points.dim(), segments)
    }
}

/// Appends the segments of the global spline through `points` to `out`;
/// `tangents` is scratch space, kept between calls.
pub(crate) fn global_segments(points: &Points, ends: &GlobalEnds, tangents: &mut Vec<DVec4>, out: &mut Vec<Segment>) -> Result<()> {
    global_tangents_into(points, ends, tangents)?;
    match ends {
        GlobalEnds::Closed => {
            let r = closed_points(points.as_slice());
            check_solved(&r, tangents, None)?;
            hermite_segments(&r, tangents, out);
        }
        _ => {
            check_solved(points.as_slice(), tangents, None)?;
            hermite_segments(points.as_slice(), tangents, out);
        }
    }
    Ok(())
}

/// Fails naming the segment whose chord is the largest when the tangents
/// solved through the points `r` are not all finite: finite points whose
/// differences overflow. The solve spreads an overflow to every tangent
/// (the sweeps carry it both ways), so the first non-finite segment, which
/// the segment check would name, was always segment 0. On knots (`spans`,
/// the segments' `Δu`, given) the slopes are the chords over their spans,
/// so a short span overflows a short chord: the steepest is named.
pub(crate) fn check_solved(r: &[DVec4], tangents: &[DVec4], spans: Option<&[f64]>) -> Result<()> {
    if tangents.iter().all(|t| t.is_finite()) {
        return Ok(());
    }
    let chord = |i: usize| {
        let d = (r[i + 1] - r[i]).abs().max_element() / spans.and_then(|h| h.get(i)).copied().unwrap_or(1.0);
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    };
    let segment = (0..r.len().saturating_sub(1)).fold(0, |best, i| if chord(i) > chord(best) { i } else { best });
    let value = if r.len() > 1 { chord(segment) } else { f64::NAN };
    Err(SplineError::Overflow { segment, value })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocked sweep against the textbook Thomas solve of the same rows
    /// (`Tridiagonal::solve`), on systems long enough for many blocks.
    #[test]
    fn blocked_sweep_matches_the_plain_thomas_solve() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in [4095, 4096, 4097, 4160, 4161, 10_000, 50_001] {
            let r: Vec<DVec4> = (0..=k).map(|_| DVec4::new(next(), next(), next(), 0.0) * 100.0).collect();
            for (start, end) in [(EndCondition::Natural, EndCondition::NotAKnot), (EndCondition::Bessel, EndCondition::Quadratic)] {
                let first = end_row(&start, Side::Start, &r, 3).unwrap();
                let (bk, ak, dk) = end_row(&end, Side::End, &r, 3).unwrap();
                let mut sys = Tridiagonal::with_capacity(k + 1);
                sys.push(0.0, first.0, first.1, first.2);
                for i in 0..k - 1 {
                    sys.push(1.0, 4.0, 1.0, (r[i + 2] - r[i]) * 3.0);
                }
                sys.push(ak, bk, 0.0, dk);
                let want = sys.solve().unwrap();
                let mut got = Vec::new();
                thomas_interior(&r, first, (ak, bk, dk), &mut got).unwrap();
                let worst = want.iter().zip(&got).map(|(a, b)| (*a - *b).abs().max_element()).fold(0.0, f64::max);
                assert!(worst <= 1e-12 * 100.0, "k = {k}: worst difference {worst:e}");
            }
        }
    }
}
