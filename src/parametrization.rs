//! How a curve's parameter `u` is spaced along its points
//! (docs/math.md#non-uniform-parametrization): uniform, `u_{i+1} − u_i = 1`,
//! or `Δ_i = |V_{i+1} − V_i|^α`, chordal for `α = 1` and centripetal for
//! `α = ½` (centripetal Catmull–Rom has no cusps or self-intersections
//! within a segment; Yuksel, Schaefer and Keyser 2011).
//!
//! A segment still runs on `t ∈ [0, 1]`: segment `i` is the Hermite
//! segment whose tangents are `Δ_i` times the derivatives in `u` at its
//! ends, so the GPU and CPU evaluators need nothing new.

use glam::DVec4;

use crate::error::{Result, SplineError};

/// The spacing of a curve's knots.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Parametrization {
    /// `Δ_i = 1`.
    #[default]
    Uniform,
    /// `Δ_i = |V_{i+1} − V_i|^α` with `0 ≤ α ≤ 1` (0 is uniform).
    Alpha(f64),
}

impl Parametrization {
    /// `α = ½`.
    pub const CENTRIPETAL: Parametrization = Parametrization::Alpha(0.5);
    /// `α = 1`: the knots are the chord lengths.
    pub const CHORDAL: Parametrization = Parametrization::Alpha(1.0);

    /// The exponent `α` (0 for uniform).
    #[must_use]
    pub fn alpha(&self) -> f64 {
        match self {
            Parametrization::Uniform => 0.0,
            Parametrization::Alpha(a) => *a,
        }
    }

    /// Whether every `Δ_i` is 1.
    #[must_use]
    pub fn is_uniform(&self) -> bool {
        self.alpha() == 0.0
    }

    /// Checks `0 ≤ α ≤ 1`.
    pub(crate) fn check(&self) -> Result<f64> {
        let alpha = self.alpha();
        if (0.0..=1.0).contains(&alpha) {
            Ok(alpha)
        } else {
            Err(SplineError::BadAlpha { alpha })
        }
    }

    /// The knot spacing `Δ` between point `i` at `a` and point `next` at
    /// `b` (`i + 1`, or 0 closing a curve); coincident points have none
    /// under a non-uniform parametrization.
    pub(crate) fn spacing(&self, a: DVec4, b: DVec4, (i, next): (usize, usize)) -> Result<f64> {
        let alpha = self.check()?;
        if alpha == 0.0 {
            return Ok(1.0);
        }
        let chord = chord_length(b - a);
        let delta = chord.powf(alpha);
        if delta > 0.0 && delta.is_finite() {
            Ok(delta)
        } else if chord == f64::INFINITY {
            Err(SplineError::ChordOverflow { point: i, next })
        } else {
            Err(SplineError::CoincidentPoints { point: i, next, alpha })
        }
    }
}

/// `|d|` at any scale: where the squares of its components would overflow
/// or sink below f64's normal numbers (chords beyond about 10^±150), the
/// length of `d` divided by a power of two near its largest component,
/// times that power (exact scalings, so the same bits where nothing under-
/// or overflows); elsewhere `d.length()` itself.
fn chord_length(d: DVec4) -> f64 {
    let plain = d.length();
    if plain > 1e-140 && plain < 1e140 {
        return plain;
    }
    let largest = d.abs().max_element();
    if !(largest > 0.0 && largest.is_finite()) {
        return plain;
    }
    let (inverse, unit) = crate::arclength::binary_scale(largest);
    (d * inverse).length() * unit
}

/// The Bessel end derivative under non-uniform knots: the derivative in
/// `u` at the end of the parabola through the three end points at their
/// knots (the chord for two points). In divided differences,
/// `s₀ − h₀ (s₁ − s₀)/(h₀ + h₁)` with `s₀`, `s₁` the chords' slopes: from
/// the points' differences, so it neither depends on where the curve lies
/// (weights on the points themselves cancelled to `ε` of the coordinates)
/// nor forms products of spacings (which underflowed for chords near 10⁻¹⁶⁵).
pub(crate) fn parabola_end_derivative(v: &[DVec4], delta: &[f64], start: bool) -> DVec4 {
    let n = v.len() - 1;
    if n == 1 {
        return (v[1] - v[0]) / delta[0];
    }
    // Points a (the end), b, c moving inwards, spacings h0 = |ab|, h1 = |bc|;
    // at the far end u runs the other way, which flips the sign.
    let (a, b, c, h0, h1, sign) = if start { (v[0], v[1], v[2], delta[0], delta[1], 1.0) } else { (v[n], v[n - 1], v[n - 2], delta[n - 1], delta[n - 2], -1.0) };
    let (s0, s1) = ((b - a) / h0, (c - b) / h1);
    (s0 - (s1 - s0) * (h0 / (h0 + h1))) * sign
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arclength::power_of_two;

    /// Chords of 10^±170 are lengths, not coincident points: a chord scaled
    /// by a power of two has the same bits, scaled. (Their squares, 10^±340,
    /// overflowed or vanished, and the points were called coincident; found
    /// by review.)
    #[test]
    fn chords_at_any_scale_are_their_lengths() {
        let (a, b) = (DVec4::new(0.5, -1.25, 2.0, 0.0), DVec4::new(3.0, 0.75, -1.0, 0.0));
        let unit = Parametrization::CHORDAL.spacing(a, b, (0, 1)).unwrap();
        for k in [-1000, -600, -565, -300, 0, 300, 565, 600, 1000] {
            let s = power_of_two(k);
            assert_eq!(Parametrization::CHORDAL.spacing(a * s, b * s, (0, 1)).unwrap(), unit * s, "2^{k}");
            let centripetal = Parametrization::CENTRIPETAL.spacing(a * s, b * s, (0, 1)).unwrap();
            assert!(centripetal > 0.0 && centripetal.is_finite(), "2^{k}: {centripetal}");
        }
    }
}
