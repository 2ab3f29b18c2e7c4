//! Where a curve is sampled (step 4 of docs/math.md#pipeline).
//!
//! The sample order is fixed: for each segment `i` in order, `t = j/n` for
//! `j = 0 … n−1`; then one final sample at `t = 1` of the last segment. A
//! curve of `m` segments gives `m·n + 1` samples. The segment table carries
//! each segment's first sample and count, so other plans (arc length,
//! adaptive counts) only change how those are filled in.

use crate::error::{Result, SplineError};

/// Largest sample count of one curve, and of one
/// [`SegmentTable`](crate::table::SegmentTable): sample indices are `u32`
/// on the GPU. A batch, evaluated in tables of its curves, may hold more.
pub const MAX_SAMPLES: u64 = u32::MAX as u64;

/// Uniform sampling in `t`, `n` samples per segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    per_segment: u32,
}

impl Sampling {
    /// One sample per segment (and the end): the sparsest sampling.
    pub const ONE: Sampling = Sampling { per_segment: 1 };

    /// `n ≥ 1` samples per segment.
    pub fn uniform(per_segment: u32) -> Result<Self> {
        if per_segment == 0 {
            return Err(SplineError::ZeroSamples(0));
        }
        Ok(Sampling { per_segment })
    }

    /// Samples per segment.
    #[must_use]
    pub fn per_segment(&self) -> u32 {
        self.per_segment
    }

    /// Number of samples of a curve of `segments` segments: `m·n + 1`.
    pub fn count(&self, segments: usize) -> Result<usize> {
        let n = segments as u64 * self.per_segment as u64 + 1;
        if n > MAX_SAMPLES {
            return Err(SplineError::TooManySamples { samples: n, max: MAX_SAMPLES });
        }
        Ok(n as usize)
    }

    /// How many samples segment `i` of `segments` emits: `n`, and `n + 1`
    /// for the last one (its `t = 1`).
    #[must_use]
    pub fn segment_count(&self, i: usize, segments: usize) -> u32 {
        self.per_segment + u32::from(i + 1 == segments)
    }

    /// The `(segment, t)` of every sample, in order.
    pub fn params(&self, segments: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let n = self.per_segment;
        (0..segments).flat_map(move |i| {
            (0..self.segment_count(i, segments)).map(move |j| (i, f64::from(j) / f64::from(n)))
        })
    }
}

/// Where a curve is sampled: uniformly in each segment's `t`, at given
/// values of the curve's parameter, or evenly along its length
/// (docs/math.md#sampling-plans). The sample order of each plan:
///
/// - [`Plan::PerSegment`]: the order of [`Sampling`];
/// - [`Plan::At`]: the order given;
/// - [`Plan::ArcLength`] and [`Plan::Spacing`]: along the curve from its
///   start, the last sample at its end;
/// - [`Plan::Tolerance`]: the order of [`Sampling`], with each segment's own count.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// `n` samples per segment, uniform in `t`.
    PerSegment(Sampling),
    /// At these values of the curve's parameter `u`, each within its
    /// domain. Where the curve's knots are known (a [`crate::batch::Batch`],
    /// [`crate::batch::Spec::table`], the command) `u` is the knots' (given
    /// knots, or a non-uniform parametrization's): from the first to the
    /// last. A [`crate::Curve`] keeps no knots, so [`crate::Curve::params`],
    /// [`crate::Curve::sample_plan`] and [`crate::table::SegmentTable::planned`]
    /// read `u` as `segment + t`, in `[0, k]`: the same for uniform curves.
    At(std::sync::Arc<[f64]>),
    /// `N ≥ 2` samples equally spaced along the curve, both ends included.
    ArcLength(u32),
    /// A sample every `d > 0` along the curve from its start, and its end.
    Spacing(f64),
    /// Uniform in each segment's `t`, as many as keep the chord error
    /// within a tolerance ([`crate::adaptive`]): segment `i` gets `n_i`
    /// samples, the last one more.
    Tolerance(crate::adaptive::Tolerance),
}

impl From<Sampling> for Plan {
    fn from(s: Sampling) -> Self {
        Plan::PerSegment(s)
    }
}

impl Plan {
    /// `n ≥ 1` samples per segment.
    pub fn uniform(per_segment: u32) -> Result<Self> {
        Sampling::uniform(per_segment).map(Plan::PerSegment)
    }

    /// At the parameters `us`, checked finite (the range is checked
    /// against each curve).
    pub fn at(us: impl Into<std::sync::Arc<[f64]>>) -> Result<Self> {
        let us = us.into();
        if let Some(&u) = us.iter().find(|u| !u.is_finite()) {
            return Err(SplineError::NonFiniteParameter { what: "a sampling parameter u", value: u });
        }
        Ok(Plan::At(us))
    }

    /// `n ≥ 2` samples evenly along the curve.
    pub fn arc_length(n: u32) -> Result<Self> {
        if n < 2 {
            return Err(SplineError::InvalidSampling { what: "arc-length sampling needs at least 2 samples", value: f64::from(n) });
        }
        Ok(Plan::ArcLength(n))
    }

    /// A sample every `d` along the curve (`d` finite and positive).
    pub fn spacing(d: f64) -> Result<Self> {
        if !(d > 0.0 && d.is_finite()) {
            return Err(SplineError::InvalidSampling { what: "the sample spacing must be finite and positive", value: d });
        }
        Ok(Plan::Spacing(d))
    }

    /// Samples per segment for a chord error of at most `eps`, at most
    /// `max_per_segment` ([`crate::adaptive::Tolerance::new`]).
    pub fn tolerance(eps: f64, max_per_segment: u32) -> Result<Self> {
        crate::adaptive::Tolerance::new(eps, max_per_segment).map(Plan::Tolerance)
    }

    /// The constructors' checks again, for a plan built from its variants
    /// (`Plan::Spacing(f64::NAN)` gave NaN samples and `Ok`; found by
    /// review): every user of a plan's count calls it.
    pub fn check(&self) -> Result<()> {
        match self {
            Plan::At(us) => Plan::at(us.clone()).map(|_| ()),
            Plan::ArcLength(n) => Plan::arc_length(*n).map(|_| ()),
            Plan::Spacing(d) => Plan::spacing(*d).map(|_| ()),
            // Their fields are private: made by their checked constructors.
            Plan::PerSegment(_) | Plan::Tolerance(_) => Ok(()),
        }
    }

    /// The uniform plan, if this is one.
    #[must_use]
    pub fn uniform_sampling(&self) -> Option<Sampling> {
        match self {
            Plan::PerSegment(s) => Some(*s),
            _ => None,
        }
    }

    /// Whether the sample count depends on the curve's length.
    #[must_use]
    pub fn needs_length(&self) -> bool {
        matches!(self, Plan::Spacing(_))
    }

    /// Whether the sample count depends on the curve's segments (their
    /// rows' adaptive counts).
    #[must_use]
    pub fn needs_rows(&self) -> bool {
        matches!(self, Plan::Tolerance(_))
    }

    /// Whether samples are placed by arc length.
    #[must_use]
    pub fn by_length(&self) -> bool {
        matches!(self, Plan::ArcLength(_) | Plan::Spacing(_))
    }

    /// The number of samples of a curve of `segments` segments and `measure`:
    /// for [`Plan::Spacing`] the curve's length, for [`Plan::Tolerance`]
    /// its rows' sample count (what the table builder gives it).
    pub fn count(&self, segments: usize, measure: f64) -> Result<usize> {
        self.check()?;
        let n = match self {
            Plan::PerSegment(s) => return s.count(segments),
            Plan::At(us) => us.len() as u64,
            Plan::ArcLength(n) => u64::from(*n),
            Plan::Spacing(d) => {
                let steps = spacing_steps(measure, *d);
                // The steps are clamped (an infinite quotient among them):
                // the true count is not a number worth printing.
                if steps >= MAX_SAMPLES {
                    return Err(SplineError::SpacingTooFine { spacing: *d, length: measure, max: MAX_SAMPLES });
                }
                steps + 1
            }
            Plan::Tolerance(_) => measure as u64,
        };
        if n > MAX_SAMPLES {
            return Err(SplineError::TooManySamples { samples: n, max: MAX_SAMPLES });
        }
        Ok(n as usize)
    }

    /// The arc length of every sample of a by-length plan along a curve of
    /// length `length`: `(step, count)` of the progression `k · step`,
    /// `k < count`, which the end of the curve follows as one more sample.
    pub(crate) fn progression(&self, length: f64) -> (f64, u64) {
        match self {
            Plan::ArcLength(n) => (length / f64::from(n - 1), u64::from(n - 1)),
            Plan::Spacing(d) => (*d, spacing_steps(length, *d)),
            _ => (0.0, 0),
        }
    }
}

/// Samples `k · d` strictly before the end of a curve of length `length`
/// (at least the start), at most [`MAX_SAMPLES`]: a sample within 10⁻⁹
/// of the length of the end is the end, not one more. A quotient that
/// overflows (a spacing far below the length) is more than that limit,
/// not the start alone; a zero or NaN length gives the start alone.
fn spacing_steps(length: f64, d: f64) -> u64 {
    let inner = (length * (1.0 - 1e-9) / d).ceil();
    // `as` saturates: infinity becomes u64::MAX, then the limit.
    if inner >= 1.0 {
        (inner as u64).min(MAX_SAMPLES)
    } else {
        1
    }
}
