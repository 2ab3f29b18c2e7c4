//! Arc length along a segment, and its inverse (docs/math.md#arc-length):
//! what the `arc_length` and `spacing` sampling plans are made of.
//!
//! The length of a segment is `∫₀¹ |p'(t)| dt`, the integral of the square
//! root of a quartic, with no closed form. Two implementations:
//!
//! - **f64 reference** ([`segment_length`], [`Inverse`]): adaptive
//!   Gauss–Legendre (8 nodes per interval, halved until two levels agree to
//!   [`F64_TOLERANCE`] of the segment's length), inverted by Newton's method
//!   kept inside a shrinking bracket. Accurate to about 10⁻¹³ of the
//!   segment's length, cusps included.
//! - **f32 evaluator** ([`solve_f32`]): what `shaders/shared/arclength.wgsl`
//!   does per sample on the GPU and what the CPU evaluator mirrors. Each
//!   sample alone (GPU invocations share nothing), from the segment's
//!   *panels* ([`panels`], computed once per row on the CPU in f64):
//!   intervals of `t` short enough that [`F32_NODES`]-node Gauss–Legendre
//!   integrates the speed over any part of them to f32 round-off, with the
//!   length from the segment's start at each boundary. The target's panel
//!   by binary search, a start interpolated linearly within it, then
//!   [`F32_ITERATIONS`] Newton steps, each kept inside the bracket the
//!   residuals leave (bisecting when it would leave it). Its error bound is
//!   in docs/math.md#arc-length and is tested.

use glam::{DVec4, Vec4};

use crate::segment::Segment;

/// Gauss–Legendre on `[−1, 1]` with 8 nodes, as `(node, weight)` pairs of
/// the positive half (the rule is symmetric).
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// The f64 reference stops halving an interval when the 8-node rule and
/// the sum over its halves agree to this fraction of the segment's length.
pub const F64_TOLERANCE: f64 = 1e-14;

/// Deepest halving of the f64 quadrature: an interval of 2⁻⁴⁰ holds no
/// further information in f64.
const MAX_DEPTH: u32 = 40;

/// `|p'(t)|` from the coefficients of `1, t, t², t³`.
#[inline]
fn speed(c: &[DVec4; 4], t: f64) -> f64 {
    ((c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]).length()
}

/// The 8-node rule over `[a, b]`.
fn gl8(c: &[DVec4; 4], a: f64, b: f64) -> f64 {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    half * GL8.iter().map(|&(x, w)| w * (speed(c, mid - half * x) + speed(c, mid + half * x))).sum::<f64>()
}

/// `∫ₐᵇ |p'|`, adaptively to `tolerance` (absolute); negative for `b < a`.
fn integrate(c: &[DVec4; 4], a: f64, b: f64, tolerance: f64) -> f64 {
    fn go(c: &[DVec4; 4], a: f64, b: f64, whole: f64, tolerance: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (left, right) = (gl8(c, a, m), gl8(c, m, b));
        if depth >= MAX_DEPTH || (left + right - whole).abs() <= tolerance {
            return left + right;
        }
        go(c, a, m, left, 0.5 * tolerance, depth + 1) + go(c, m, b, right, 0.5 * tolerance, depth + 1)
    }
    if a == b {
        return 0.0;
    }
    go(c, a, b, gl8(c, a, b), tolerance, 0)
}

/// The length of `segment`, `∫₀¹ |p'(t)| dt`, in f64: the sum of its
/// quarters' (so that every user of a curve's length gets the same bits).
#[must_use]
pub fn segment_length(segment: &Segment) -> f64 {
    quarter_lengths(segment)[3]
}

/// The lengths from `t = 0` to `t = ¼, ½, ¾, 1`, in f64.
#[must_use]
pub fn quarter_lengths(segment: &Segment) -> [f64; 4] {
    let c = segment.coefficients();
    let tolerance = F64_TOLERANCE * hull(segment);
    let mut at = 0.0;
    std::array::from_fn(|k| {
        at += integrate(&c, 0.25 * k as f64, 0.25 * (k + 1) as f64, 0.25 * tolerance);
        at
    })
}

/// A panel's 5-node rule must agree with the adaptive integral to this
/// fraction of the panel's length (below f32 round-off), or it is halved.
const PANEL_TOLERANCE: f64 = 2e-8;

/// Halvings of a quarter at most: 32 panels, each 1/128 of the segment.
const PANEL_DEPTH: u32 = 5;

/// The most boundaries [`panels`] gives a segment.
pub const MAX_PANEL_BOUNDARIES: usize = 4 * (1 << PANEL_DEPTH) + 1;

/// The boundaries `(t, length from t = 0)` of `segment`'s panels, from
/// `(0, 0)` to `(1, segment_length)`, appended to `out`: its quarters,
/// each halved until the f32 evaluator's rule is exact on every panel to
/// [`PANEL_TOLERANCE`] (near a cusp, where the speed has a kink, that takes
/// the most halvings). Agrees with [`quarter_lengths`] at the quarters.
pub fn panels(segment: &Segment, out: &mut Vec<[f64; 2]>) {
    let c = segment.coefficients();
    let floor = 1e-12 * hull(segment);
    let tolerance = F64_TOLERANCE * hull(segment);
    fn gl5(c: &[DVec4; 4], a: f64, b: f64) -> f64 {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        half * F32_NODES.iter().map(|&(x, w)| {
            let (x, w) = (f64::from(x), f64::from(w));
            if x == 0.0 { w * speed(c, mid) } else { w * (speed(c, mid - half * x) + speed(c, mid + half * x)) }
        }).sum::<f64>()
    }
    #[allow(clippy::too_many_arguments)]
    fn split(c: &[DVec4; 4], a: f64, b: f64, from: f64, to: f64, depth: u32, floor: f64, tolerance: f64, out: &mut Vec<[f64; 2]>) {
        let exact = to - from;
        if depth < PANEL_DEPTH && (gl5(c, a, b) - exact).abs() > PANEL_TOLERANCE * exact + floor {
            let m = 0.5 * (a + b);
            let mid = from + integrate(c, a, m, 0.5 * tolerance);
            split(c, a, m, from, mid, depth + 1, floor, tolerance, out);
            split(c, m, b, mid, to, depth + 1, floor, tolerance, out);
        } else {
            out.push([b, to]);
        }
    }
    out.push([0.0, 0.0]);
    let q = quarter_lengths(segment);
    let mut from = 0.0;
    for (k, &to) in q.iter().enumerate() {
        split(&c, 0.25 * k as f64, 0.25 * (k + 1) as f64, from, to, 0, floor, tolerance, out);
        from = to;
    }
}

/// The chord polygon of the Bézier hull, which bounds the length from above.
fn hull(segment: &Segment) -> f64 {
    let b = segment.bezier();
    (b[1] - b[0]).length() + (b[2] - b[1]).length() + (b[3] - b[2]).length()
}

/// The length of `segment` between `t0` and `t1` (negative for `t1 < t0`),
/// in f64, to about 10⁻¹⁴ of the segment's length.
#[must_use]
pub fn length_between(segment: &Segment, t0: f64, t1: f64) -> f64 {
    integrate(&segment.coefficients(), t0, t1, F64_TOLERANCE * hull(segment))
}

/// The f64 inverse of a segment's arc length: the `t` at which the length
/// from `t = 0` reaches a target, for targets asked in increasing order
/// (each search starts from the previous answer, so a row of samples
/// costs one pass over the segment).
#[derive(Debug, Clone)]
pub struct Inverse {
    c: [DVec4; 4],
    length: f64,
    tolerance: f64,
    /// The last answer and the length up to it.
    t: f64,
    s: f64,
}

impl Inverse {
    /// The inverse over `segment`, whose length is `length` (from
    /// [`segment_length`]).
    #[must_use]
    pub fn new(segment: &Segment, length: f64) -> Self {
        Inverse { c: segment.coefficients(), length, tolerance: F64_TOLERANCE * length, t: 0.0, s: 0.0 }
    }

    /// The `t ∈ [0, 1]` at which the length from 0 is `s` (clamped to the
    /// segment): Newton's method inside a bracket, to about 10⁻¹³ of the
    /// segment's length.
    pub fn t_at(&mut self, s: f64) -> f64 {
        if !(self.length > 0.0) || s <= 0.0 {
            return 0.0;
        }
        if s >= self.length {
            return 1.0;
        }
        // Start from the last answer when the target is beyond it.
        let (mut lo, mut hi) = if s >= self.s { (self.t, 1.0) } else { (0.0, self.t) };
        let (mut t, mut at) = if s >= self.s { (self.t, self.s) } else { (0.0, 0.0) };
        let stop = 1e-13 * self.length;
        for _ in 0..100 {
            let f = at - s;
            if f.abs() <= stop {
                break;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let v = speed(&self.c, t);
            let newton = t - f / v;
            let next = if v > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
            at += integrate(&self.c, t, next, self.tolerance);
            t = next;
            if hi - lo <= f64::EPSILON {
                break;
            }
        }
        (self.t, self.s) = (t, at);
        t
    }
}

/// Gauss–Legendre nodes of the f32 evaluator: 5 on `[−1, 1]`, as
/// `(node, weight)`; the middle node is 0.
pub const F32_NODES: [(f32, f32); 3] = [(0.0, 0.568_888_9), (0.538_469_3, 0.478_628_67), (0.906_179_85, 0.236_926_88)];

/// Newton steps of the f32 evaluator: from the start interpolated within
/// the target's quarter, the error of each step is about the square of the
/// last, so 3 reach f32 round-off wherever the speed varies smoothly
/// within a quarter; bisection bounds the rest.
pub const F32_ITERATIONS: u32 = 3;

/// `|p'(t)|` in f32, the shader's arithmetic.
#[inline(always)]
pub fn speed_f32(c: &[Vec4; 4], t: f32) -> f32 {
    ((c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]).length()
}

/// The length from `t0` to `t` in f32, by the 5-node rule over `[t0, t]`.
#[inline(always)]
pub fn length_f32(c: &[Vec4; 4], t0: f32, t: f32) -> f32 {
    let half = 0.5 * (t - t0);
    let mid = t0 + half;
    let mut sum = F32_NODES[0].1 * speed_f32(c, mid);
    for &(x, w) in &F32_NODES[1..] {
        sum += w * (speed_f32(c, mid - half * x) + speed_f32(c, mid + half * x));
    }
    half * sum
}

/// The f32 evaluator's `t` at which the length from 0 is `s`, on a segment
/// of coefficients `c` with panel boundaries `panels` (from [`panels`],
/// rounded; at least two). Mirrors `arc_t` in
/// `shaders/shared/arclength.wgsl` step for step.
#[inline]
pub fn solve_f32(c: &[Vec4; 4], s: f32, panels: &[[f32; 2]]) -> f32 {
    let last = panels.len() - 1;
    if !(panels[last][1] > 0.0) {
        return 0.0;
    }
    // The last panel whose start is at or before s: [lo, hi] in t.
    let (mut a, mut b) = (0usize, last - 1);
    while a < b {
        let m = (a + b).div_ceil(2);
        if panels[m][1] <= s {
            a = m;
        } else {
            b = m - 1;
        }
    }
    let ([t0, from], [t1, to]) = (panels[a], panels[a + 1]);
    let (mut lo, mut hi) = (t0, t1);
    let mut t = if to > from { t0 + (t1 - t0) * ((s - from) / (to - from)).clamp(0.0, 1.0) } else { t0 };
    for _ in 0..F32_ITERATIONS {
        let f = from + length_f32(c, t0, t) - s;
        if f < 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let v = speed_f32(c, t);
        let newton = t - f / v;
        t = if v > 0.0 && newton >= lo && newton <= hi { newton } else { 0.5 * (lo + hi) };
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec4 as V;

    fn line(a: V, b: V) -> Segment {
        Segment::hermite(a, b, b - a, b - a)
    }

    #[test]
    fn a_straight_segment_has_the_length_of_its_chord() {
        let s = line(V::new(1.0, 2.0, 3.0, 0.0), V::new(4.0, 6.0, 3.0, 0.0));
        assert!((segment_length(&s) - 5.0).abs() < 1e-14);
        let mut inv = Inverse::new(&s, 5.0);
        for k in 0..=10 {
            let t = inv.t_at(0.5 * k as f64);
            assert!((t - 0.1 * k as f64).abs() < 1e-13, "{k}: {t}");
        }
    }

    #[test]
    fn the_length_of_a_quarter_circle_approximation_matches_a_dense_polyline() {
        // A Hermite quarter arc with the usual 4/3·tan(π/8)-free tangents:
        // whatever its exact length, a fine polyline converges to it.
        let s = Segment::hermite(V::new(1.0, 0.0, 0.0, 0.0), V::new(0.0, 1.0, 0.0, 0.0), V::new(0.0, 1.6, 0.0, 0.0), V::new(-1.6, 0.0, 0.0, 0.0));
        let n = 200_000;
        let poly: f64 = (0..n).map(|k| (s.position((k + 1) as f64 / n as f64) - s.position(k as f64 / n as f64)).length()).sum();
        // The polyline is short of the curve by O(1/n²).
        assert!((segment_length(&s) - poly).abs() < 1e-9, "{} vs {poly}", segment_length(&s));
    }

    #[test]
    fn the_inverse_of_a_cusp_is_exact_in_f64() {
        // p'(½) = 0: a cusp, where Newton alone would divide by zero.
        let s = Segment::hermite(V::ZERO, V::X, V::new(1.0, 1.0, 0.0, 0.0), V::new(1.0, -1.0, 0.0, 0.0));
        let c = s.coefficients();
        let l = segment_length(&s);
        let mut inv = Inverse::new(&s, l);
        for k in 1..20 {
            let target = l * k as f64 / 20.0;
            let t = inv.t_at(target);
            let got = integrate(&c, 0.0, t, 1e-15);
            assert!((got - target).abs() < 1e-12 * l, "{k}: {got} vs {target}");
        }
    }

    #[test]
    fn the_f32_inverse_meets_the_f64_one_on_a_smooth_segment() {
        let s = Segment::hermite(V::ZERO, V::new(1.0, 0.3, 0.2, 0.0), V::new(0.5, 1.0, 0.0, 0.0), V::new(1.0, -0.5, 0.3, 0.0));
        let l = segment_length(&s);
        let c32 = s.coefficients().map(|v| v.as_vec4());
        let mut p = Vec::new();
        panels(&s, &mut p);
        let p32: Vec<[f32; 2]> = p.iter().map(|b| b.map(|x| x as f32)).collect();
        assert_eq!(p.last().unwrap()[1], l, "the panels end at the segment's length");
        let mut inv = Inverse::new(&s, l);
        for k in 0..=16 {
            let target = l * k as f64 / 16.0;
            let t32 = solve_f32(&c32, target as f32, &p32);
            let t64 = inv.t_at(target);
            assert!((f64::from(t32) - t64).abs() < 1e-5, "{k}: {t32} vs {t64}");
        }
    }
}
