//! Adaptive tessellation (docs/math.md#adaptive): each segment's sample
//! count from a chord-error tolerance, so that samples go where a curve
//! bends and a straight segment costs one.
//!
//! The polyline through `n` samples at `t = j/n` of a cubic segment `p(t)`
//! stays within `max |p''| / (8 n²)` of it (the interpolation error of a
//! chord, `|p(t) − chord(t)| ≤ (h²/8) max |p''|` with `h = 1/n`), and
//! `p''` is linear in `t`, so `max |p''| = max(|p''(0)|, |p''(1)|)` exactly.
//! A segment gets the least `n` with `max |p''| / (8 n²) ≤ ε`, at most
//! the plan's `max_per_segment`.
//!
//! [`count`] computes it in f32 from a row of the segment table, the
//! numbers the GPU's count pass (`shaders/adaptive.wgsl`) reads, in the
//! same operations in the same order: every product kept apart from the
//! sums (the shader passes each through an opaque select, so that no
//! compiler fuses it into a multiply-add), no square root in the result (the
//! search compares `n⁴` with `(|p''|/(8ε))²`), so that the CPU and the GPU
//! give identical counts (tested).

use crate::error::{Result, SplineError};
use crate::table::{GpuBasis, GpuSegment};

/// The largest `max_per_segment`: `n²` stays exact in f32 (below 2²⁴).
pub const MAX_PER_SEGMENT: u32 = 4096;

/// `max_per_segment` when none is given.
pub const DEFAULT_MAX_PER_SEGMENT: u32 = 256;

/// A chord-error tolerance and the cap on each segment's samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    eps: f64,
    max_per_segment: u32,
}

impl Tolerance {
    /// Chord error at most `eps` (finite, positive), with at most
    /// `max_per_segment` (1..=[`MAX_PER_SEGMENT`]) samples per segment.
    pub fn new(eps: f64, max_per_segment: u32) -> Result<Self> {
        if !(eps > 0.0 && eps.is_finite()) {
            return Err(SplineError::InvalidSampling { what: "the chord-error tolerance must be finite and positive", value: eps });
        }
        // The evaluators count each segment's samples from 1/(8ε) in f32,
        // rounded up (`scale`): a quotient just above f32::MAX rounds down
        // to it but up to infinity, which gave every segment the cap.
        if !(Tolerance { eps, max_per_segment }).scale().is_finite() {
            return Err(SplineError::InvalidSampling { what: "the chord-error tolerance must be at least 3.6735e-40 (1/(8ε) must fit in an f32)", value: eps });
        }
        if !(1..=MAX_PER_SEGMENT).contains(&max_per_segment) {
            return Err(SplineError::InvalidSampling { what: "max_per_segment must be from 1 to 4096", value: f64::from(max_per_segment) });
        }
        Ok(Tolerance { eps, max_per_segment })
    }

    /// The tolerance ε.
    #[must_use]
    pub fn eps(&self) -> f64 {
        self.eps
    }

    /// The cap on each segment's samples.
    #[must_use]
    pub fn max_per_segment(&self) -> u32 {
        self.max_per_segment
    }

    /// The most `|p''|` a count scales: above it, `|p''| / (8ε)` is
    /// `2⁶⁰` or more, which would need `2³⁰` samples, far past the cap;
    /// capping there keeps every square finite on every GPU.
    #[must_use]
    pub fn limit(&self) -> f32 {
        let l = CAP / self.scale();
        if l.is_finite() { l } else { f32::MAX }
    }

    /// `1 / (8ε)` in f32, rounded up: what [`count`] scales `p''` by.
    #[must_use]
    pub fn scale(&self) -> f32 {
        let k = 1.0 / (8.0 * self.eps);
        let f = k as f32;
        if f64::from(f) < k {
            f.next_up()
        } else {
            f
        }
    }
}

/// Whether `n` samples meet the bound: `n⁴ ≥ s`, with `s` the squared
/// scaled second derivative (`n²` exact in f32 for `n ≤ 4096`).
#[inline]
fn enough(n: u32, s: f32) -> bool {
    let q = (n * n) as f32;
    q * q >= s
}

/// Relative rounding of a row's coefficients: `G` is the f64 geometry
/// rounded to f32 (2⁻²⁴ of each entry), and each of `M · G`'s rows sums
/// four rounded products in three rounded additions (at most 4·2⁻²⁴ of
/// `Σ |M·G|`); 2⁻²¹ bounds both with room.
const ROUNDING: f32 = 1.0 / (1u32 << 21) as f32;

/// Scaled second derivatives are capped here (see [`Tolerance::limit`]).
const CAP: f32 = (1u64 << 60) as f32;

/// The roundings after the coefficients (the scale, the squares and
/// their sums, a dozen of 2⁻²⁴ at most), as a factor on the result.
const SQUARES: f32 = 1.0 + 1.0 / (1u32 << 20) as f32;

/// Row `m` of `M · G`, and the sum of the magnitudes of its products
/// (what its rounding is relative to), every component at once (each
/// component's operations as one at a time would do them).
#[inline]
fn coefficient(m: &[f32; 4], g: &[glam::Vec4; 4]) -> (glam::Vec4, glam::Vec4) {
    let p = [g[0] * m[0], g[1] * m[1], g[2] * m[2], g[3] * m[3]];
    (((p[0] + p[1]) + p[2]) + p[3], ((p[0].abs() + p[1].abs()) + p[2].abs()) + p[3].abs())
}

/// `x·x` summed over the components in order, x to w.
#[inline]
fn squares(x: glam::Vec4) -> f32 {
    let q = x * x;
    ((q.x + q.y) + q.z) + q.w
}

/// The samples of the row `row` (basis `basis`) for `tolerance`, from 1
/// to its cap: the least `n` with `(max |p''| + its rounding) / (8ε) ≤ n²`
/// ([`Tolerance::scale`]), so that the f64 segment the row was made from
/// meets the tolerance too. Mirrors
/// `adaptive_count` in `shaders/adaptive.wgsl` operation for operation.
#[must_use]
pub fn count(row: &GpuSegment, basis: &GpuBasis, tolerance: &Tolerance) -> u32 {
    let (scale, limit, max) = (tolerance.scale(), tolerance.limit(), tolerance.max_per_segment());
    let g = row.geometry.map(glam::Vec4::from_array);
    // The coefficients of t² and t³; p''(0) = 2·c2, p''(1) = 2·c2 + 6·c3.
    let (c2, e2) = coefficient(&basis.rows[2], &g);
    let (c3, e3) = coefficient(&basis.rows[3], &g);
    let a = 2.0 * c2;
    let b = a + 6.0 * c3;
    // Each bounded from above by its rounding, then scaled by 1 / (8ε).
    let ea = 2.0 * (ROUNDING * e2);
    let eb = (ea + 6.0 * (ROUNDING * e3)) + ROUNDING * b.abs();
    let (s0, s1) = (squares((a.abs() + ea).min(glam::Vec4::splat(limit)) * scale), squares((b.abs() + eb).min(glam::Vec4::splat(limit)) * scale));
    let s = s0.max(s1) * SQUARES;
    if !(s < f32::INFINITY) {
        return max;
    }
    // A start at or below n = s^(1/4) (truncated: no call to ceil), then
    // the least n that is enough.
    let mut n = (s.sqrt().sqrt().min(max as f32) as u32).max(1);
    while n > 1 && enough(n - 1, s) {
        n -= 1;
    }
    while n < max && !enough(n, s) {
        n += 1;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tolerance_is_checked() {
        assert!(Tolerance::new(0.0, 8).is_err());
        assert!(Tolerance::new(f64::NAN, 8).is_err());
        assert!(Tolerance::new(1e-3, 0).is_err());
        assert!(Tolerance::new(1e-3, MAX_PER_SEGMENT + 1).is_err());
        let t = Tolerance::new(1e-3, 16).unwrap();
        assert!(f64::from(t.scale()) >= 125.0);
    }

    #[test]
    fn the_count_is_the_least_that_meets_the_bound() {
        // A Hermite row with p'' (0) = (6, 0) and p''(1) = (−6, 0): the
        // parabola-like arc 3t² − 2t³ along y = 0 (|p''| ≤ 6).
        let hermite = GpuBasis { rows: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-3.0, -2.0, 3.0, -1.0], [2.0, 1.0, -2.0, 1.0]] };
        let row = GpuSegment { geometry: [[0.0; 4], [0.0; 4], [1.0, 0.0, 0.0, 0.0], [0.0; 4]], origin: [0.0; 4], basis: 0, first_sample: 0, count: 1, divisor: 1 };
        for eps in [1.0, 0.1, 0.01, 1e-4] {
            let t = Tolerance::new(eps, MAX_PER_SEGMENT).unwrap();
            let n = count(&row, &hermite, &t);
            let bound = |n: u32| 6.0 / (8.0 * f64::from(n) * f64::from(n));
            assert!(bound(n) <= eps, "eps {eps}: {n} samples leave {}", bound(n));
            // The rounding margins (about 10⁻⁶) may add a sample, never more.
            assert!(n == 1 || bound(n - 1) > eps * (1.0 - 1e-5), "eps {eps}: {} would do", n - 1);
        }
        // Capped, and a straight row at constant speed costs one sample
        // (at tolerances above its f32 resolution, about 10⁻⁶ of its size).
        assert_eq!(count(&row, &hermite, &Tolerance::new(1e-9, 64).unwrap()), 64);
        // Past f32 (a tolerance of 10⁻³⁸): the cap, not an overflow.
        assert_eq!(count(&row, &hermite, &Tolerance::new(1e-38, 64).unwrap()), 64);
        assert!(Tolerance::new(1e-41, 64).is_err(), "1 / (8ε) beyond f32");
        let line = GpuSegment { geometry: [[0.0; 4], [1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]], ..row };
        assert_eq!(count(&line, &hermite, &Tolerance::new(1e-5, 64).unwrap()), 1);
    }
}
