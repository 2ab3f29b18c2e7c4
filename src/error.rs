//! Typed errors. Every error carries the data a user needs to find the bad
//! input: the point index, the parameter, what was expected and what was given.

use thiserror::Error;

/// Everything that can go wrong when building or evaluating a curve.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SplineError {
    /// Not enough points for the chosen kind and ends.
    #[error("{what} needs at least {expected} points, but was given {given}")]
    TooFewPoints {
        /// What was checked, as the message names it.
        what: &'static str,
        /// What the curve requires.
        expected: usize,
        /// What was given.
        given: usize,
    },
    /// A coordinate of a point is NaN or infinite.
    #[error("point {point} has a non-finite coordinate {axis}: {value}")]
    NonFinitePoint {
        /// Index of the point in its curve.
        point: usize,
        /// The coordinate (0 = x).
        axis: usize,
        /// The offending value.
        value: f64,
    },
    /// A shape parameter, tangent or evaluation parameter is NaN or infinite.
    #[error("{what} is not finite: {value}")]
    NonFiniteParameter {
        /// What was checked, as the message names it.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// Points of 2, 3 or 4 components only.
    #[error("points must have 2, 3 or 4 components, not {0}")]
    UnsupportedDimension(usize),
    /// A point or vector whose width differs from the rest of its curve.
    #[error("{what} has {given} {}, but the curve has {expected}", if *.given == 1 { "component" } else { "components" })]
    DimensionMismatch {
        /// What was checked, as the message names it.
        what: String,
        /// What the curve requires.
        expected: usize,
        /// What was given.
        given: usize,
    },
    /// A [`crate::Vector`] with a component past its `dim` that is not
    /// zero (its public fields let one be built so).
    #[error("{what} has the component {} = {value} past its {dim}, where a vector's components are zero", ["x", "y", "z", "w"][*axis])]
    PastDimension {
        /// What was checked, as the message names it.
        what: &'static str,
        /// The component (0 = x).
        axis: usize,
        /// Its value.
        value: f64,
        /// The vector's width.
        dim: usize,
    },
    /// Phantom end points divide by `s` (docs/math.md#cardinal-ends).
    #[error("phantom ends divide by s, so s = {} (tension {}) is not allowed with {ends} ends", num(*s), num(*tension))]
    ZeroScale {
        /// The scale coefficient `s = (1 − T)/2`.
        s: f64,
        /// The tension `T`.
        tension: f64,
        /// The ends that need the phantom points.
        ends: &'static str,
    },
    /// A tension above 1 would make the scale `s = (1 − T)/2` negative.
    #[error("tension {} gives a negative scale s = {}; the tension must be at most 1", num(*tension), num(*s))]
    NegativeScale {
        /// The tension `T`.
        tension: f64,
        /// The scale coefficient `s = (1 − T)/2`.
        s: f64,
    },
    /// A parametrization exponent outside `[0, 1]`.
    #[error("the parametrization exponent alpha = {} must lie in [0, 1] (0 uniform, 0.5 centripetal, 1 chordal)", num(*alpha))]
    BadAlpha {
        /// The exponent.
        alpha: f64,
    },
    /// Consecutive points with no distance between them, which a
    /// non-uniform parametrization cannot space.
    #[error("points {point} and {next} coincide, so a non-uniform parametrization (alpha = {alpha}) gives them no parameter interval; remove the repeated point")]
    CoincidentPoints {
        /// Index of the first of the two points.
        point: usize,
        /// Index of the second: `point + 1`, or 0 for the return of a closed curve.
        next: usize,
        /// The exponent.
        alpha: f64,
    },
    /// Consecutive points so far apart that their distance overflows f64,
    /// which a non-uniform parametrization needs.
    #[error("points {point} and {next} are so far apart that their distance overflows (coordinates too large?), so a non-uniform parametrization cannot space them")]
    ChordOverflow {
        /// Index of the first point.
        point: usize,
        /// Index of the next (0 where a closed curve returns).
        next: usize,
    },
    /// Knots that are not strictly increasing (or not finite).
    #[error("knot {knot} is {}, not above knot {} = {}: knots must be finite and strictly increasing", num(*value), knot - 1, num(*previous))]
    KnotOrder {
        /// Index of the knot.
        knot: usize,
        /// Its value.
        value: f64,
        /// The knot before it.
        previous: f64,
    },
    /// Increasing knots too far apart for their difference to be an f64.
    #[error("knot {knot} = {value:e} is so far above knot {} = {previous:e} that their difference overflows", knot - 1)]
    KnotSpan {
        /// Index of the knot.
        knot: usize,
        /// Its value.
        value: f64,
        /// The knot before it.
        previous: f64,
    },
    /// A knot list whose length does not match the segments.
    #[error("{given} knots were given, but the curve has {expected} segment ends (one knot per point, and one more for the return of a closed curve)")]
    KnotCount {
        /// One per segment end.
        expected: usize,
        /// What was given.
        given: usize,
    },
    /// Ends that a non-uniform parametrization cannot space.
    #[error("{ends} ends repeat the end points, which a non-uniform parametrization cannot space; use reflected ends")]
    NonUniformEnds {
        /// The ends.
        ends: &'static str,
    },
    /// The tangent system has no unique solution (docs/math.md#solving).
    #[error("the tangent system is singular: {reason}")]
    Singular {
        /// Why.
        reason: String,
    },
    /// Flat arrays whose per-curve point counts do not add up to the points given.
    #[error("the point counts add up to {counted} points, but {points} points were given")]
    PointCounts {
        /// The sum of the counts.
        counted: usize,
        /// The points in the flat array.
        points: usize,
    },
    /// A per-point parameter list of the wrong length.
    #[error("{what} has {given} entries, but the curve has {expected} points")]
    ParameterCount {
        /// What was checked, as the message names it.
        what: &'static str,
        /// What the curve requires.
        expected: usize,
        /// What was given.
        given: usize,
    },
    /// A Kochanek–Bartels triple whose tangent weights
    /// `(1 − T)(1 ± b)(1 ± c)/2` overflow f64 (each finite, the product not).
    #[error("the tension {}, bias {} and continuity {} overflow: the tangent weights (1 − T)(1 ± b)(1 ± c)/2 are not finite", num(*tension), num(*bias), num(*continuity))]
    WeightOverflow {
        /// The tension `T`.
        tension: f64,
        /// The bias `b`.
        bias: f64,
        /// The continuity `c`.
        continuity: f64,
    },
    /// A spec's first normal for the frames that is zero.
    #[error("the first normal is zero in x, y and z, so it gives the frames no direction")]
    ZeroNormal,
    /// A per-curve spec list of the wrong length.
    #[error("the per-curve specs have {given} entries, but there are {expected} curves")]
    SpecCount {
        /// The curves.
        expected: usize,
        /// The specs given.
        given: usize,
    },
    /// The local recurrence would amplify round-off beyond the allowed bound (docs/math.md#local-hermite-spline).
    #[error(
        "the local Hermite recurrence amplifies errors by about {growth:.3e} over {segments} segments, \
         above the limit {limit:.3e}; use the global spline or fewer points"
    )]
    LocalGrowth {
        /// Segments of the curve.
        segments: usize,
        /// The amplification factor.
        growth: f64,
        /// The largest factor allowed.
        limit: f64,
    },
    /// Finite input whose tangents or phantom points overflow f64, or
    /// whose geometry is beyond the f32 evaluators' range, which the
    /// table is built for whatever the precision (docs/tolerance.md).
    #[error("segment {segment} overflows: its geometry holds {value:e} (coordinates too large? every evaluator, f64 too, takes segments whose geometry stays below about 5.3e36, f32's range with room for its arithmetic)")]
    Overflow {
        /// Index of the segment in its curve.
        segment: usize,
        /// The offending value.
        value: f64,
    },
    /// The spline's own parameters overflow its segments: on the curve of
    /// unit size that [`crate::batch::Spec::probe`] tries they hold
    /// `value`, so the coordinates are not at fault (a tension of −10³⁰⁰).
    #[error("its shape fields overflow on their own: on a curve of unit size its segments hold {value:e} (a tension, bias, continuity or tangent too large?)")]
    OptionsOverflow {
        /// What the probe's segments hold.
        value: f64,
    },
    /// An evaluation parameter outside the curve's domain `[0, k]`.
    #[error("parameter u = {} lies outside the curve's domain [0, {}]", num(*u), num(*max))]
    ParameterOutOfRange {
        /// The parameter.
        u: f64,
        /// The largest allowed.
        max: f64,
    },
    /// A sampling plan's parameter out of its range (a count, a spacing).
    #[error("{what}, not {}", num(*value))]
    InvalidSampling {
        /// What the plan requires, as the message names it.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A parameter of an `at` plan outside the curve's domain.
    #[error("sampling parameter {index}, u = {}, lies outside the curve's domain [{}, {}]", num(*u), num(*min), num(*max))]
    SampleOutOfRange {
        /// Index of the parameter in the plan.
        index: usize,
        /// The parameter.
        u: f64,
        /// The curve's first knot.
        min: f64,
        /// The curve's last knot.
        max: f64,
    },
    /// Sampling needs at least one sample per segment.
    #[error("samples per segment must be at least 1, not {0}")]
    ZeroSamples(u64),
    /// An output slice of the wrong length, in its elements: samples of a
    /// vector slice, floats of a packed one.
    #[error("the output holds {given} {what}, but the job produces {expected}")]
    OutputLength {
        /// What the output's elements are: `"samples"` or `"floats"`.
        what: &'static str,
        /// What the curve requires.
        expected: usize,
        /// What was given.
        given: usize,
    },
    /// More samples than their indices allow: one curve's and one segment
    /// table's are indexed in 32 bits, a batch's in 64 (`samples` and `max`
    /// both `u64::MAX`: its count overflows), and its outputs by `usize`.
    #[error("{}", too_many_samples(*samples, *max))]
    TooManySamples {
        /// Samples of the job.
        samples: u64,
        /// The largest allowed.
        max: u64,
    },
    /// A `spacing` plan whose spacing is so far below the curve's length
    /// that its samples would be more than one curve can have.
    #[error("a spacing of {spacing:e} along a curve of length {length:.3e} gives more than {max} samples, the most one curve can have")]
    SpacingTooFine {
        /// The plan's spacing.
        spacing: f64,
        /// The curve's arc length.
        length: f64,
        /// The largest allowed sample count.
        max: u64,
    },
    /// Memory for something sized by the input could not be had.
    #[error("{what} needs {bytes} bytes of memory, which could not be allocated")]
    OutOfMemory {
        /// What needed it.
        what: &'static str,
        /// How much.
        bytes: u64,
    },
    /// Rows or samples asked of a table beyond what it holds (the
    /// low-level evaluators of [`crate::cpu`]).
    #[error("{what} {start}..{end} lie beyond the {len} there are")]
    OutOfTable {
        /// What was asked for: rows, or samples of a row.
        what: &'static str,
        /// The first asked for.
        start: usize,
        /// One past the last asked for.
        end: usize,
        /// How many there are.
        len: usize,
    },
    /// A [`crate::table::SegmentTable`] whose fields contradict each other
    /// (its fields are public, so a caller may have edited them): rows
    /// whose samples are not back to back, an index beyond the bases or
    /// panels, plans of another count than the rows. Found before anything
    /// is evaluated.
    #[error("the segment table is inconsistent: {0} (was it edited by hand?)")]
    InvalidTable(String),
    /// A curve that gives another number of samples than it gave when its
    /// batch was laid out: its source's points changed in between (for
    /// example a NumPy array written by another thread during a call).
    #[error("its points give {now} samples now but gave {laid_out} when the batch was laid out; were they changed during the call?")]
    SourceChanged {
        /// The samples of the batch's layout.
        laid_out: u64,
        /// The samples its points give now.
        now: u64,
    },
    /// A field of the curve's description that its source could not take
    /// (a file format's own rules, beyond the math's).
    #[error("{0}")]
    InvalidSpec(String),
    /// An error in one point's parameters (a per-point list).
    #[error("point {point}: {source}")]
    AtPoint {
        /// Index of the point in its curve.
        point: usize,
        /// The error in its parameters.
        source: Box<SplineError>,
    },
    /// An error in one curve of a batch.
    #[error("curve {curve}: {source}")]
    Curve {
        /// Index of the curve in the batch.
        curve: usize,
        /// The error in that curve.
        source: Box<SplineError>,
    },
}

impl SplineError {
    /// Wraps the error with the index of the curve it belongs to.
    #[must_use]
    pub fn in_curve(self, curve: usize) -> Self {
        match self {
            already @ SplineError::Curve { .. } => already,
            other => SplineError::Curve { curve, source: Box::new(other) },
        }
    }
}

/// Shorthand for results of this crate's math.
pub type Result<T, E = SplineError> = std::result::Result<T, E>;

/// Checks that a scalar parameter is finite.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SplineError::NonFiniteParameter { what, value })
    }
}

/// [`SplineError::TooManySamples`]'s message.
fn too_many_samples(samples: u64, max: u64) -> String {
    if samples == u64::MAX && max == u64::MAX {
        return "the batch's sample count overflows 64 bits".into();
    }
    let why = if max == crate::sampling::MAX_SAMPLES { "a curve's or a segment table's samples are indexed in 32 bits" } else { "the outputs are indexed by usize" };
    format!("{samples} samples are more than the {max} that can be indexed ({why})")
}

/// Room for `n` more items in `v`, or [`SplineError::OutOfMemory`] naming
/// `what`: memory sized by the input is asked for, not taken (a failed
/// `Vec::with_capacity` aborts the process).
pub(crate) fn reserve<T>(v: &mut Vec<T>, n: usize, what: &'static str) -> Result<()> {
    v.try_reserve_exact(n).map_err(|_| SplineError::OutOfMemory { what, bytes: (n as u64).saturating_mul(std::mem::size_of::<T>() as u64) })
}

/// `items` as the subject of `verb` in a message: `"a overflows"`, `"a, b
/// overflow"`, or `none` with the plural verb where there are none
/// (`"they overflow"`).
#[must_use]
pub fn agreeing(items: &[String], none: &str, verb: &str) -> String {
    match items {
        [] => format!("{none} {verb}"),
        [one] => format!("{one} {verb}s"),
        _ => format!("{} {verb}", items.join(", ")),
    }
}

/// `x` as a message shows it: as Rust prints it where that is short
/// (`2`, `0.5`, `NaN`), in scientific notation far from 1 (`1e308`, not
/// 309 digits; `1e-30`, not 31 zeros).
pub fn num(x: f64) -> impl std::fmt::Display {
    struct Num(f64);
    impl std::fmt::Display for Num {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            let a = self.0.abs();
            if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
                write!(f, "{}", self.0)
            } else {
                write!(f, "{:e}", self.0)
            }
        }
    }
    Num(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Huge and tiny values are shown in scientific notation: `--tension
    /// 1e308` was echoed as 309 digits (found by review).
    #[test]
    fn messages_show_extreme_numbers_short() {
        let shown: Vec<String> = [2.0, 0.5, -1.25, 0.0, 1e308, -5e307, 1e-30, 123456.0, f64::NAN, f64::INFINITY].map(|x| num(x).to_string()).into();
        assert_eq!(shown, ["2", "0.5", "-1.25", "0", "1e308", "-5e307", "1e-30", "123456", "NaN", "inf"]);
        let e = SplineError::NegativeScale { tension: 1e308, s: -5e307 };
        assert_eq!(e.to_string(), "tension 1e308 gives a negative scale s = -5e307; the tension must be at most 1");
    }
}
