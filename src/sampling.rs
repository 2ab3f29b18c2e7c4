//! Where a curve is sampled (step 4 of docs/math.md#pipeline).
//!
//! The sample order is fixed: for each segment `i` in order, `t = j/n` for
//! `j = 0 … n−1`; then one final sample at `t = 1` of the last segment. A
//! curve of `m` segments gives `m·n + 1` samples. The segment table carries
//! each segment's first sample and count, so other plans (arc length,
//! adaptive counts) only change how those are filled in.

use crate::error::{Result, SplineError};

/// Largest sample count of one batch: sample indices are `u32` on the GPU.
pub const MAX_SAMPLES: u64 = u32::MAX as u64;

/// Uniform sampling in `t`, `n` samples per segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    per_segment: u32,
}

impl Sampling {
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
