//! Arc length along a segment, and its inverse (docs/math.md#arc-length):
//! what the `arc_length` and `spacing` sampling plans are made of.
//!
//! The length of a segment is `∫₀¹ |p'(t)| dt`, the integral of the square
//! root of a quartic, with no closed form. Two implementations:
//!
//! - **f64 reference** ([`segment_length`], [`Inverse`]): the segment's
//!   length is the sum of its panels' lengths, each the 8-node
//!   Gauss–Legendre rules over its halves (below);
//!   lengths between other `t`s are adaptive Gauss–Legendre (8 nodes per
//!   interval, halved until two levels agree to [`F64_TOLERANCE`] of the
//!   segment's length), inverted by Newton's method kept inside a shrinking
//!   bracket. Accurate to about 10⁻¹³ of the segment's length, cusps
//!   included, at any coordinate scale (see `normalized`).
//! - **f32 evaluator** ([`solve_f32`]): what `shaders/shared/arclength.wgsl`
//!   does per sample on the GPU and what the CPU evaluator mirrors. Each
//!   sample alone (GPU invocations share nothing), from the segment's
//!   *panels* ([`panels`], computed once per row on the CPU in f64):
//!   intervals of `t` short enough that [`F32_NODES`]-node Gauss–Legendre
//!   integrates the speed over any part of them to f32 round-off, with the
//!   length from the segment's start at each boundary. The target's panel
//!   by binary search, a start on the cubic Hermite interpolant of `t(s)`
//!   over it (its slopes are 1 / speed), then Newton steps (the residual
//!   integrated from the panel's nearer end), each kept
//!   inside the bracket the residuals leave (bisecting when it would leave
//!   it), until one is shorter than [`CONVERGED`] of the panel (at most
//!   [`F32_ITERATIONS`]). Its error bound is in docs/math.md#arc-length and
//!   is tested.

use glam::{DVec4, Vec4};

use crate::segment::Segment;

pub mod fitted;

/// Gauss–Legendre on `[−1, 1]` with 8 nodes, as `(node, weight)` pairs of
/// the positive half (the rule is symmetric), each the f64 nearest its
/// value: truncated to 15 digits the weights summed to 1 − 10⁻¹⁵, and
/// every length came out that much short.
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_27),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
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
/// Split at the segment's `kinks` inside `(a, b)`: no
/// interval that a rule integrates holds one.
fn integrate(c: &[DVec4; 4], kinks: &Kinks, a: f64, b: f64, tolerance: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    if b < a {
        return -integrate(c, kinks, b, a, tolerance);
    }
    let mut sum = 0.0;
    let mut from = a;
    for &k in kinks.inside(a, b) {
        sum += refine(c, from, k, gl8(c, from, k), tolerance, 0);
        from = k;
    }
    sum + refine(c, from, b, gl8(c, from, b), tolerance, 0)
}

/// Where a rule of Gauss nodes cannot see the speed's shape: interior
/// minima of `|p'|` narrower than [`KINK_WIDTH`] of the segment (a cusp,
/// or a straight path that turns back, where the speed is `|linear|`).
/// A kink within about 2 % of an interval's end lies outside every node
/// of both rules, which then integrate the smooth branch on its other side
/// and agree, the turn's length missing: a segment turning back at
/// `t = 1/70` had 1.7 for its length of 1.7007 (found by review). Every
/// integral is split at the kinks, so no interval a rule sees holds one;
/// beside an end, the speed's rounded bottom is what the adaptive halving
/// resolves.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Kinks {
    at: [f64; 2],
    count: usize,
    /// Whether the speed at `t = 0` and at `t = 1` is a narrow bottom of
    /// its own (a minimum just outside the segment, `|p'(0)|` tiny): the
    /// panels there are treated as beside a kink. (A speed of 2·10⁻⁴
    /// at `t = 0` left a segment 2.6·10⁻¹⁰ short, found by a review.)
    ends: [bool; 2],
}

/// A speed minimum of `|p'| = v` with `|p'|² ≈ v² + a²(t − t*)²` is a kink
/// where `v / a`, the width of its rounded bottom, is below this fraction
/// of the segment: wider, the nodes of the panels around it see it and the
/// rules disagree until their halving resolves it.
const KINK_WIDTH: f64 = 0.05;

impl Kinks {
    /// The kinks of the segment with coefficients `c` (of `1, t, t², t³`).
    fn of(c: &[DVec4; 4]) -> Kinks {
        // p' = A + B t + C t², |p'|² = q(t) = Σ qₖ tᵏ, q' and q''.
        let (a, b, cc) = (c[1], c[2] * 2.0, c[3] * 3.0);
        let mut out = Kinks::default();
        if clear_of_kinks::<1>(&[*c])[0] {
            return out;
        }
        let (q2, q3, q4) = (b.dot(b) + 2.0 * a.dot(cc), 2.0 * b.dot(cc), cc.dot(cc));
        let q = [a.dot(a), 2.0 * a.dot(b), q2, q3, q4];
        if !q.iter().all(|x| x.is_finite()) {
            return out;
        }
        let dq = |t: f64| ((4.0 * q[4] * t + 3.0 * q[3]) * t + 2.0 * q[2]) * t + q[1];
        let ddq = |t: f64| (12.0 * q[4] * t + 6.0 * q[3]) * t + 2.0 * q[2];
        let value = |t: f64| (((q[4] * t + q[3]) * t + q[2]) * t + q[1]) * t + q[0];
        // Narrow: v < KINK_WIDTH · a, with v² = q and a² = q''/2 at a
        // minimum; at the ends, the bottom's width measured alike.
        let narrow = |v2: f64, a2: f64| v2 < KINK_WIDTH * KINK_WIDTH * a2;
        out.ends = [narrow(q[0].max(0.0), 0.5 * ddq(0.0)), narrow(value(1.0).max(0.0), 0.5 * ddq(1.0))];
        // q' is monotone between the roots of q'': bracket its sign changes.
        let mut cuts = [0.0, 1.0, 1.0, 1.0];
        let mut n = 1;
        let (qa, qb, qc) = (12.0 * q[4], 6.0 * q[3], 2.0 * q[2]);
        if qa != 0.0 {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc > 0.0 {
                let r = disc.sqrt();
                let (r1, r2) = ((-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa));
                for t in if r1 < r2 { [r1, r2] } else { [r2, r1] } {
                    if t > 0.0 && t < 1.0 {
                        cuts[n] = t;
                        n += 1;
                    }
                }
            }
        } else if qb != 0.0 {
            let t = -qc / qb;
            if t > 0.0 && t < 1.0 {
                cuts[n] = t;
                n += 1;
            }
        }
        // (cuts[n] is the end, 1, as initialised.)
        for w in cuts[..=n].windows(2) {
            let (mut lo, mut hi) = (w[0], w[1]);
            // A minimum: q' from negative to positive.
            if !(dq(lo) < 0.0 && dq(hi) > 0.0) {
                continue;
            }
            for _ in 0..64 {
                let m = 0.5 * (lo + hi);
                if m <= lo || m >= hi {
                    break;
                }
                if dq(m) < 0.0 {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            let t = 0.5 * (lo + hi);
            let (v2, a2) = (value(t).max(0.0), 0.5 * ddq(t));
            if t > 0.0 && t < 1.0 && narrow(v2, a2) && out.count < out.at.len() {
                out.at[out.count] = t;
                out.count += 1;
            }
        }
        out
    }

    /// The kinks strictly inside `(a, b)`, `a ≤ b`, in order.
    fn inside(&self, a: f64, b: f64) -> &[f64] {
        let all = &self.at[..self.count];
        let start = all.partition_point(|&k| k <= a);
        let end = all.partition_point(|&k| k < b);
        &all[start..end.max(start)]
    }
}

/// Kinks' cheap refusal, for nearly every segment, in each lane (a few
/// vector operations, no branch on components): true where a component
/// of p' stays above KINK_WIDTH · (a bound on a), which keeps the speed
/// above it, so that no minimum is narrow and the segment has no kinks.
/// About t = ½, p'ₖ = Pₖ + Qₖs + Cₖs² with |s| ≤ ½; on [0, 1],
/// a² = q''/2 = q₂ + 3q₃t + 6q₄t² ≤ |q₂| + 3|q₃| + 6q₄. The operations of
/// glam's `dot` (from `+0`, which adds nothing) and `max_element`, a
/// component at a time over the lanes, so that they become vectors.
#[inline(always)]
fn clear_of_kinks<const L: usize>(cs: &[[DVec4; 4]; L]) -> [bool; L] {
    clear_of_kinks_in(&derivatives(cs))
}

/// The coefficients of `t`, `t²`, `t³` of each lane's `cs`, as
/// `[power − 1][component][lane]`: what the functions over lanes read.
/// Read from `cs` lane by lane inside them, each coefficient was a gather,
/// and each function gathered its own.
pub(crate) type Derivatives<const L: usize> = [[[f64; L]; 4]; 3];

/// [`Derivatives`] of `cs`.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn derivatives<const L: usize>(cs: &[[DVec4; 4]; L]) -> Derivatives<L> {
    let mut out = [[[0.0; L]; 4]; 3];
    for j in 0..3 {
        for d in 0..4 {
            for l in 0..L {
                out[j][d][l] = cs[l][j + 1][d];
            }
        }
    }
    out
}

/// [`clear_of_kinks`] of [`Derivatives`].
// Indices, not iterators: each loop runs over lanes of several arrays.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn clear_of_kinks_in<const L: usize>(cs: &Derivatives<L>) -> [bool; L] {
    let (mut bb, mut acc, mut bcc, mut cccc) = ([0.0f64; L], [0.0f64; L], [0.0f64; L], [0.0f64; L]);
    let mut f = [[0.0f64; L]; 4];
    for d in 0..4 {
        for l in 0..L {
            let (a, b, cc) = (cs[0][d][l], cs[1][d][l] * 2.0, cs[2][d][l] * 3.0);
            bb[l] += b * b;
            acc[l] += a * cc;
            bcc[l] += b * cc;
            cccc[l] += cc * cc;
            let (mid, slope) = (a + b * 0.5 + cc * 0.25, b + cc);
            f[d][l] = mid.abs() - slope.abs() * 0.5 - cc.abs() * 0.25;
        }
    }
    // A plain loop and `&`, not `from_fn` and `&&`: in a function compiled
    // for AVX-512 the closure stayed scalar, with a branch per lane.
    let mut clear = [false; L];
    for l in 0..L {
        let (q2, q3, q4) = (bb[l] + 2.0 * acc[l], 2.0 * bcc[l], cccc[l]);
        let floor = f[0][l].max(f[1][l].max(f[2][l].max(f[3][l])));
        let a2_bound = q2.abs() + 3.0 * q3.abs() + 6.0 * q4;
        clear[l] = (floor > 0.0) & (floor * floor >= KINK_WIDTH * KINK_WIDTH * a2_bound);
    }
    clear
}

/// [`integrate`] from the 8-node rule's `whole` over `[a, b]`: halves
/// until the halves agree with the whole to `tolerance`.
fn refine(c: &[DVec4; 4], a: f64, b: f64, whole: f64, tolerance: f64, depth: u32) -> f64 {
    let m = 0.5 * (a + b);
    let (left, right) = (gl8(c, a, m), gl8(c, m, b));
    let sum = left + right;
    // Done at the tolerance, at f64's own resolution of the sum (a smaller
    // tolerance could never be met), or on non-finite values (an
    // overflowing curve: never a search through every half).
    let gap = (sum - whole).abs();
    if depth >= MAX_DEPTH || !(gap > tolerance.max(8.0 * f64::EPSILON * sum.abs())) {
        return sum;
    }
    refine(c, a, m, left, 0.5 * tolerance, depth + 1) + refine(c, m, b, right, 0.5 * tolerance, depth + 1)
}

/// The length of `segment`, `∫₀¹ |p'(t)| dt`, in f64: the last boundary
/// of its [`panels`] (so that every user of a curve's length, the layout
/// and the rows, gets the same bits).
#[must_use]
pub fn segment_length(segment: &Segment) -> f64 {
    let mut length = 0.0;
    walk_panels(segment, &mut |_, s| length = s);
    length
}

/// A panel is halved until its 5-node rule (the f32 evaluator's, with the
/// exact nodes and weights, `GL5`) agrees
/// with its 8-node rule to this fraction of its length: the 5-node rule is
/// then exact far below f32 round-off on any part of it (no panel holds a
/// kink, where agreement would prove nothing: see `Kinks`), and the
/// panel's f64 length is its halves' 8-node rules, checked against its own
/// (`verified`: the two rules can agree by chance), orders of magnitude
/// closer still (the f64 reference's spacing stays at 6·10⁻¹² on the random
/// curves of tests/sampling_plans.rs; at 10⁻¹⁰ it reaches 4·10⁻¹⁰, at
/// 10⁻⁹ 1.3·10⁻⁹). Hair: 1.19 panels per segment (1.53 when the rule
/// had the f32 nodes, see `GL5`).
pub const KEEP_8_NODES: f64 = 1e-11;

/// Halvings of a segment at most: panels of 1/128 of it, at the finest
/// (of a piece between kinks, two of the halvings are spent on the cut).
const PANEL_DEPTH: u32 = 7;

/// The most boundaries [`panels`] gives a segment.
pub const MAX_PANEL_BOUNDARIES: usize = (1 << PANEL_DEPTH) + 1;

/// The boundaries `(t, length from t = 0)` of `segment`'s panels, from
/// `(0, 0)` to `(1, segment_length)`, appended to `out`: the segment, cut
/// at its kinks (narrow minima of the speed, docs/math.md#arc-length) and
/// halved until the f32 evaluator's 5-node rule agrees with the 8-node one
/// to [`KEEP_8_NODES`] of the panel's length, and its halves' 8-node
/// rules with its own to [`KEEP_LENGTH`]; a panel that ends at a kink is
/// halved to the last depth. A panel's length is its halves' 8-node
/// rules; past the last halving, or beside a kink, the adaptive integral's.
pub fn panels(segment: &Segment, out: &mut Vec<[f64; 2]>) {
    out.push([0.0, 0.0]);
    walk_panels(segment, &mut |t, s| out.push([t, s]));
}

/// The 8-node and the 5-node rule over `[a, b]` together, from the
/// panel's quartic `|p'(mid + half·x)|² = Q₀ + Q₁x + Q₂x² + Q₃x³ + Q₄x⁴`:
/// the nodes come in pairs `±x`, whose squared speeds are `E ± O` with
/// `E = Q₀ + x²(Q₂ + x²Q₄)` and `O = x(Q₁ + x²Q₃)`, a few products per
/// pair instead of the derivative's three components at each node (the
/// rules were a quarter of the arc-length batch's time, and half as much
/// after). The expansion rounds to a few `ε·V²` in the squared speed
/// (`V` the panel's speed scale), so the speed `v` has a relative error
/// of about `ε·V²/v²`, large only where `v` is small: next to a cusp,
/// where `v` grows linearly from 0, `∫ ε·V²/v` over the panel is `ε·V`
/// times a logarithm, a few tens of `ε·V`, far below the panel
/// criterion's floor of `10⁻¹³` of the segment's control polygon.
/// A 3-D curve's (`w` coefficients zero) skips `w`.
#[inline]
fn rules(c: &[DVec4; 4], a: f64, b: f64) -> (f64, f64) {
    let planar_w = c[1..].iter().all(|v| v.w == 0.0);
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the feature was detected at run time.
            return unsafe { if planar_w { rules_avx512::<3>(c, a, b) } else { rules_avx512::<4>(c, a, b) } };
        }
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: the feature was detected at run time.
            return unsafe { if planar_w { rules_avx::<3>(c, a, b) } else { rules_avx::<4>(c, a, b) } };
        }
    }
    if planar_w {
        rules_any::<3>(c, a, b)
    } else {
        rules_any::<4>(c, a, b)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn rules_avx<const D: usize>(c: &[DVec4; 4], a: f64, b: f64) -> (f64, f64) {
    rules_any::<D>(c, a, b)
}

/// [`rules_any`] with the 16 squared speeds in two 8-lane vectors and
/// their square roots as two instructions. Left to the compiler, they were
/// computed two at a time, each pair waiting on the square roots before
/// it (the rules were a fifth of the arc-length batch). The same
/// operations in the same order, so the same bits (a test compares).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn rules_avx512<const D: usize>(c: &[DVec4; 4], a: f64, b: f64) -> (f64, f64) {
    use std::arch::x86_64::*;
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let q = quartic::<D, 1>(&[*c], &[mid], &[half]).map(|[q]| q);
    let s = _mm512_set1_pd;
    let x = _mm512_loadu_pd(PAIR_NODES.as_ptr());
    let xx = _mm512_mul_pd(x, x);
    let even = _mm512_add_pd(s(q[0]), _mm512_mul_pd(xx, _mm512_add_pd(s(q[2]), _mm512_mul_pd(xx, s(q[4])))));
    let odd = _mm512_mul_pd(x, _mm512_add_pd(s(q[1]), _mm512_mul_pd(xx, s(q[3]))));
    // max(0, v) is `v < 0 ? 0 : v`, NaN kept (vmaxpd returns its second
    // operand when either is NaN, and −0 as it is).
    let zero = _mm512_setzero_pd();
    let (mut plus, mut minus) = ([0.0f64; 8], [0.0f64; 8]);
    _mm512_storeu_pd(plus.as_mut_ptr(), _mm512_sqrt_pd(_mm512_max_pd(zero, _mm512_add_pd(even, odd))));
    _mm512_storeu_pd(minus.as_mut_ptr(), _mm512_sqrt_pd(_mm512_max_pd(zero, _mm512_sub_pd(even, odd))));
    sums(&plus.map(|x| [x]), &minus.map(|x| [x]), &[half])[0]
}

/// The positive nodes of both rules on `[−1, 1]`: the 8-node rule's four,
/// then the 5-node rule's two, then its middle node 0, then padding.
const PAIR_NODES: [f64; 8] = [GL8[0].0, GL8[1].0, GL8[2].0, GL8[3].0, GL5[1].0, GL5[2].0, 0.0, 0.0];

/// Gauss–Legendre on `[−1, 1]` with 5 nodes, the f32 evaluator's rule
/// ([`F32_NODES`]) in f64: the panels' criterion measures that rule's
/// error of truncation with it. With the f32 nodes and weights instead,
/// the criterion measured their rounding (about `10⁻⁸` of the rule), not
/// the rule: a segment whose speed varies smoothly by a factor of 2, at
/// every duplicated end of the hair workload, was halved to 8 panels,
/// half the rules of the whole batch, while the exact rule agreed with
/// the 8-node one on it to `10⁻¹³`. The f32 solve's own rounding of the
/// rule is of f32's size and in its error bound (docs/math.md#arc-length).
const GL5: [(f64, f64); 3] = [(0.0, 0.568_888_888_888_888_9), (0.538_469_310_105_683_1, 0.478_628_670_499_366_47), (0.906_179_845_938_664, 0.236_926_885_056_189_08)];

/// The coefficients `Q₀ … Q₄` of `|p'(mid + half·x)|²` (see [`rules`]) in
/// each lane, over the first `D` components.
#[inline(always)]
fn quartic<const D: usize, const L: usize>(cs: &[[DVec4; 4]; L], mid: &[f64; L], half: &[f64; L]) -> [[f64; L]; 5] {
    quartic_in::<D, L>(&derivatives(cs), mid, half)
}

/// [`quartic`] of [`Derivatives`].
// Indices, not iterators: each loop runs over lanes of several arrays.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn quartic_in<const D: usize, const L: usize>(cs: &Derivatives<L>, mid: &[f64; L], half: &[f64; L]) -> [[f64; L]; 5] {
    // p'(mid + half·x) = d0 + d1·x + d2·x² per component, and its square's
    // coefficients summed over the components.
    let mut q = [[0.0f64; L]; 5];
    for d in 0..D {
        for l in 0..L {
            let (c1, c2, c3, mid, half) = (cs[0][d][l], cs[1][d][l], cs[2][d][l], mid[l], half[l]);
            let d0 = (c3 * (3.0 * mid) + c2 * 2.0) * mid + c1;
            let d1 = (c3 * (6.0 * mid) + c2 * 2.0) * half;
            let d2 = c3 * 3.0 * half * half;
            q[0][l] += d0 * d0;
            q[1][l] += 2.0 * d0 * d1;
            q[2][l] += d1 * d1 + 2.0 * d0 * d2;
            q[3][l] += 2.0 * d1 * d2;
            q[4][l] += d2 * d2;
        }
    }
    q
}

/// Both rules' sums from the speeds at `+x` and `−x` of each of
/// [`PAIR_NODES`], times `half`, in each lane: `(8-node, 5-node)`.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn sums<const L: usize>(plus: &[[f64; L]; 8], minus: &[[f64; L]; 8], half: &[f64; L]) -> [(f64, f64); L] {
    let mut g8 = [0.0f64; L];
    for k in 0..4 {
        for l in 0..L {
            g8[l] += GL8[k].1 * (plus[k][l] + minus[k][l]);
        }
    }
    let mut g5: [f64; L] = std::array::from_fn(|l| GL5[0].1 * plus[6][l]);
    for k in 1..3 {
        for l in 0..L {
            g5[l] += GL5[k].1 * (plus[3 + k][l] + minus[3 + k][l]);
        }
    }
    std::array::from_fn(|l| (half[l] * g8[l], half[l] * g5[l]))
}

#[inline(always)]
fn rules_any<const D: usize>(c: &[DVec4; 4], a: f64, b: f64) -> (f64, f64) {
    rules_lanes::<D, 1>(&[*c], &[a], &[b])[0]
}

/// [`rules`] over `[a[l], b[l]]` of each lane's coefficients `cs[l]`.
// Indices, not iterators: each loop runs over lanes of several arrays.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn rules_lanes<const D: usize, const L: usize>(cs: &[[DVec4; 4]; L], a: &[f64; L], b: &[f64; L]) -> [(f64, f64); L] {
    let mid: [f64; L] = std::array::from_fn(|l| 0.5 * (a[l] + b[l]));
    let half: [f64; L] = std::array::from_fn(|l| 0.5 * (b[l] - a[l]));
    let q = quartic::<D, L>(cs, &mid, &half);
    // The 13 square roots the sums take, not 16: the padding node (7)
    // has none, and the middle node (6) one, not a pair.
    let mut plus = [[0.0f64; L]; 8];
    let mut minus = [[0.0f64; L]; 8];
    for i in 0..7 {
        let x = PAIR_NODES[i];
        let xx = x * x;
        for l in 0..L {
            let even = q[0][l] + xx * (q[2][l] + xx * q[4][l]);
            let odd = x * (q[1][l] + xx * q[3][l]);
            // Rounding can leave a square just below zero at a cusp; NaN
            // (an overflowing curve) stays NaN.
            let (p, m) = (even + odd, even - odd);
            plus[i][l] = (if p < 0.0 { 0.0 } else { p }).sqrt();
            if i < 6 {
                minus[i][l] = (if m < 0.0 { 0.0 } else { m }).sqrt();
            }
        }
    }
    sums(&plus, &minus, &half)
}

/// Calls `boundary(t, length from 0)` at the end of each panel, in order.
fn walk_panels(segment: &Segment, boundary: &mut impl FnMut(f64, f64)) {
    let (c, unit) = normalized(&segment.coefficients());
    walk_normalized(&c, unit, None, boundary);
}

/// [`panels`] of each of `segments` in turn, appended to `out`, and after
/// each segment's the length of `out` appended to `ends`: the same bits.
/// The rules over each whole segment, the first that every segment needs,
/// are computed for eight segments at once in vector lanes with AVX-512
/// (elsewhere one at a time; the same bits: one segment's chain of square roots, sums and compares left the
/// processor waiting: the rules were a fifth of the arc-length batch).
pub fn panels_each(segments: &[Segment], out: &mut Vec<[f64; 2]>, ends: &mut Vec<usize>) {
    for block in segments.chunks(WHOLE_LANES) {
        let (cs, units) = normalized_block(block);
        let (whole, one_panel) = whole_rules(&cs);
        for k in 0..block.len() {
            out.push([0.0, 0.0]);
            if let Some(length) = one_panel[k] {
                // What the walk gives such a segment (its `at` from 0).
                out.push([1.0, (0.0 + length) * units[k]]);
            } else {
                walk_normalized(&cs[k], units[k], Some(whole[k]), &mut |t, s| out.push([t, s]));
            }
            ends.push(out.len());
        }
    }
}

/// Segments whose whole-segment rules [`panels_each`] computes together.
const WHOLE_LANES: usize = 8;

/// The coefficients of up to [`WHOLE_LANES`] segments `block`, a lane
/// each, [`normalized`], and their units (the lanes past the block zero).
#[inline(always)]
fn normalized_block(block: &[Segment]) -> ([[DVec4; 4]; WHOLE_LANES], [f64; WHOLE_LANES]) {
    let mut cs = [[DVec4::ZERO; 4]; WHOLE_LANES];
    let mut units = [1.0; WHOLE_LANES];
    for (k, seg) in block.iter().enumerate() {
        cs[k] = seg.coefficients();
    }
    normalized_lanes(&mut cs, &mut units);
    (cs, units)
}

/// [`rules`] over `[0, 1]` of each of `cs` (normalized coefficients), the
/// same bits: the same operations lane by lane. All four components are
/// summed: a component whose coefficients are zero adds `+0` to each sum
/// of squares, which starts at `+0` and so is never `−0`, and adding `+0`
/// leaves any other value's bits as they are (the 3-component rules skip it).
///
/// With them, whether the segment is one panel, as [`walk_normalized`]
/// would find: clear of kinks by [`clear_of_kinks`] and its rules agreeing
/// to the criterion, whose floor is `10⁻¹³` of its [`hull`] (NaN fails).
/// Such a segment, 85 % of hair's, needs no walk: its refusal, hull and
/// criterion one segment at a time were a tenth of the arc-length batch.
fn whole_rules(cs: &[[DVec4; 4]; WHOLE_LANES]) -> ([(f64, f64); WHOLE_LANES], [Option<f64>; WHOLE_LANES]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature was detected at run time.
        return unsafe { whole_rules_avx512(cs) };
    }
    let rules = cs.map(|c| rules(&c, 0.0, 1.0));
    (rules, one_panel(cs, &rules))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn whole_rules_avx512(cs: &[[DVec4; 4]; WHOLE_LANES]) -> ([(f64, f64); WHOLE_LANES], [Option<f64>; WHOLE_LANES]) {
    let rules = rules_lanes::<4, WHOLE_LANES>(cs, &[0.0; WHOLE_LANES], &[1.0; WHOLE_LANES]);
    (rules, one_panel(cs, &rules))
}

/// See [`whole_rules`]: the walk's test for its first split, without it,
/// and the panel's length where the segment is one ([`halves`]).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn one_panel<const L: usize>(cs: &[[DVec4; 4]; L], rules: &[(f64, f64); L]) -> [Option<f64>; L] {
    let clear = clear_of_kinks(cs);
    let scale = hull_lanes(cs);
    let halves = halves(cs, &[0.0; L], &[1.0; L]);
    std::array::from_fn(|l| {
        let floor = PANEL_FLOOR * scale[l];
        let (gap, allowed) = criterion(rules[l], floor);
        (clear[l] && gap <= allowed && verified(rules[l].0, halves[l], floor)).then_some(halves[l])
    })
}

/// The 8-node rule over each half of `[a, b]`, summed, in each lane (all
/// four components: a zero `w` adds `+0`): the panel's length once
/// [`verified`]. The two rules' agreement alone did not bound the 8-node
/// rule's own error: where the speed has a branch point near the panel (a
/// rounded minimum just outside it, or a wide one inside), both rules can
/// be off by about as much, and agree by chance (a segment whose 8-node
/// rule was 7.4·10⁻¹² of it short kept as one panel, its 5-node rule
/// within 5.3·10⁻¹² of it; found by an adversarial search against an
/// independent Gauss–Kronrod reference, tests/bounds_search.rs).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn halves<const L: usize>(cs: &[[DVec4; 4]; L], a: &[f64; L], b: &[f64; L]) -> [f64; L] {
    let m: [f64; L] = std::array::from_fn(|l| 0.5 * (a[l] + b[l]));
    let (left, right) = (gl8_lanes(cs, a, &m), gl8_lanes(cs, &m, b));
    std::array::from_fn(|l| left[l] + right[l])
}

/// The 8-node rule over `[a[l], b[l]]` in each lane, from the panel's
/// quartic as in [`rules_lanes`] (its nodes' part of [`PAIR_NODES`]).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn gl8_lanes<const L: usize>(cs: &[[DVec4; 4]; L], a: &[f64; L], b: &[f64; L]) -> [f64; L] {
    let mid: [f64; L] = std::array::from_fn(|l| 0.5 * (a[l] + b[l]));
    let half: [f64; L] = std::array::from_fn(|l| 0.5 * (b[l] - a[l]));
    let q = quartic::<4, L>(cs, &mid, &half);
    let mut sum = [0.0f64; L];
    for &(x, w) in &GL8 {
        let xx = x * x;
        for l in 0..L {
            let even = q[0][l] + xx * (q[2][l] + xx * q[4][l]);
            let odd = x * (q[1][l] + xx * q[3][l]);
            let (p, m) = (even + odd, even - odd);
            sum[l] += w * ((if p < 0.0 { 0.0 } else { p }).sqrt() + (if m < 0.0 { 0.0 } else { m }).sqrt());
        }
    }
    std::array::from_fn(|l| half[l] * sum[l])
}

/// Whether the 8-node rule over a panel, `g8`, and over its halves,
/// `halves`, agree to [`KEEP_LENGTH`] of it above `floor`: then the
/// halves' sum, whose error is far below that gap, is the panel's length.
/// NaN fails.
#[inline(always)]
fn verified(g8: f64, halves: f64, floor: f64) -> bool {
    (halves - g8).abs() <= KEEP_LENGTH * g8.abs() + floor
}

/// See `verified`: the f64 reference's samples keep to about `10⁻¹³` of
/// their segment's length where its panels' lengths do.
pub const KEEP_LENGTH: f64 = 1e-12;

/// The floor of the panels' criterion, as a fraction of the segment's
/// control polygon ([`hull`]).
const PANEL_FLOOR: f64 = 1e-13;

/// A panel's criterion from its `(8-node, 5-node)` rules: the gap between
/// them and the gap it allows, [`KEEP_8_NODES`] of the length above
/// `floor`. A NaN gap neither exceeds what is allowed nor keeps within it.
#[inline(always)]
fn criterion((g8, g5): (f64, f64), floor: f64) -> (f64, f64) {
    ((g5 - g8).abs(), KEEP_8_NODES * g8.abs() + floor)
}

/// [`walk_panels`] from the normalized coefficients `c` and their unit,
/// with the rules over `[0, 1]` if already computed (`whole`).
fn walk_normalized(c: &[DVec4; 4], unit: f64, whole: Option<(f64, f64)>, boundary: &mut impl FnMut(f64, f64)) {
    struct Walk<'a, F> {
        c: [DVec4; 4],
        kinks: Kinks,
        floor: f64,
        tolerance: f64,
        at: f64,
        /// The rules over `[0, 1]`, for the first split when it is that.
        whole: Option<(f64, f64)>,
        boundary: &'a mut F,
    }
    impl<F: FnMut(f64, f64)> Walk<'_, F> {
        fn split(&mut self, a: f64, b: f64, depth: u32) {
            let (g8, g5) = match self.whole.take() {
                Some(r) if (a, b) == (0.0, 1.0) => r,
                _ => rules(&self.c, a, b),
            };
            let (gap, allowed) = criterion((g8, g5), self.floor);
            // A panel that ends at a kink is halved to the last depth and
            // its length is the adaptive integral's. Beside a kink the
            // speed is about linear from (nearly) 0: the rules agree on it
            // while missing a rounded bottom narrower than their nodes
            // (7.6·10⁻¹¹ of a segment's length), and the f32 solve, whose
            // Newton steps start there from a speed near 0, can take its 8
            // steps before it meets the target unless the panel is short
            // (170 units of 2⁻²⁴·V; both found by a review).
            let at_kink = self.kinks.at[..self.kinks.count].iter().any(|&k| k == a || k == b) || (self.kinks.ends[0] && a == 0.0) || (self.kinks.ends[1] && b == 1.0);
            // The length, where the rules keep the panel: its halves' 8-node
            // rules, where they agree with its own (see `halves`).
            // (A NaN gap neither splits nor keeps, as before.)
            let kept = (gap <= allowed && !at_kink).then(|| halves(&[self.c], &[a], &[b])[0]).filter(|&h| verified(g8, h, self.floor));
            let unverified = gap <= allowed && !at_kink && kept.is_none();
            if (at_kink || gap > allowed || unverified) && depth < PANEL_DEPTH {
                let m = 0.5 * (a + b);
                self.split(a, m, depth + 1);
                self.split(m, b, depth + 1);
                return;
            }
            let length = kept.unwrap_or_else(|| refine(&self.c, a, b, g8, self.tolerance, 0));
            self.at += length;
            (self.boundary)(b, self.at);
        }
    }
    let scale = hull(c);
    let kinks = Kinks::of(c);
    let mut scaled = |t: f64, s: f64| boundary(t, s * unit);
    let mut w = Walk { c: *c, kinks, floor: PANEL_FLOOR * scale, tolerance: F64_TOLERANCE * scale / 128.0, at: 0.0, whole, boundary: &mut scaled };
    // Split at the kinks first, each piece starting deeper, so that the
    // segment keeps to MAX_PANEL_BOUNDARIES (two kinks: three pieces of
    // at most 32 panels).
    let cuts = kinks.inside(0.0, 1.0);
    let depth = if cuts.is_empty() { 0 } else { 2 };
    let mut from = 0.0;
    for &k in cuts {
        w.split(from, k, depth);
        from = k;
    }
    w.split(from, 1.0, depth);
}

/// The coefficients `c` divided by a power of two `u` near their largest
/// derivative coefficient, and `u`: the speeds are then within a few
/// orders of 1, so their squares neither overflow nor sink into f64's
/// subnormals. (With coordinates near 10⁻¹⁵⁷ the squares were subnormal,
/// their rounding noise above every tolerance, and the adaptive search
/// halved each interval 40 times: it never ended.) A power of two scales
/// every product, sum and square root exactly, so the lengths (times `u`)
/// and the `t`s found are the bits of the unscaled arithmetic wherever that
/// did not under- or overflow. Non-finite coefficients are left as they
/// are (the searches stop on non-finite values), and so are coefficients
/// between 2⁻⁴⁰⁰ and 2⁴⁰⁰, whose squares are safe as they are (the same
/// bits either way, and no cost for every ordinary curve).
#[inline]
fn normalized(c: &[DVec4; 4]) -> ([DVec4; 4], f64) {
    let largest = largest_derivative_coefficient::<1>(&[*c])[0];
    if (SAFE.0..=SAFE.1).contains(&largest) || !(largest > 0.0 && largest.is_finite() && c.iter().all(|v| v.is_finite())) {
        return (*c, 1.0);
    }
    let (inverse, unit) = binary_scale(largest);
    (c.map(|v| v * inverse), unit)
}

/// The magnitudes [`normalized`] leaves as they are (their squares are safe).
const SAFE: (f64, f64) = (power_of_two(-400), power_of_two(400));

/// [`normalized`] of each of `cs` (a coefficient's largest first, in
/// lanes: the coefficients of nearly every segment are left as they are).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn normalized_lanes<const L: usize>(cs: &mut [[DVec4; 4]; L], units: &mut [f64; L]) {
    let largest = largest_derivative_coefficient(cs);
    for l in 0..L {
        units[l] = 1.0;
        if !(SAFE.0..=SAFE.1).contains(&largest[l]) {
            (cs[l], units[l]) = normalized(&cs[l]);
        }
    }
}

/// The largest magnitude of the coefficients of `t`, `t²`, `t³`, NaN
/// passed over as `f64::max` does, by plain compares, per component and
/// then across (`f64::max`'s NaN handling took a sequence per value, and
/// twelve in a chain made `normalized` 4 % of the arc-length batch), in
/// each lane.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn largest_derivative_coefficient<const L: usize>(cs: &[[DVec4; 4]; L]) -> [f64; L] {
    let mut m = [[0.0f64; L]; 4];
    for k in 1..4 {
        for d in 0..4 {
            for l in 0..L {
                let x = cs[l][k][d].abs();
                if x > m[d][l] {
                    m[d][l] = x;
                }
            }
        }
    }
    let pair = |a: f64, b: f64| if a > b { a } else { b };
    std::array::from_fn(|l| pair(pair(m[0][l], m[1][l]), pair(m[2][l], m[3][l])))
}

/// `(2^−e, 2^e)`, `e` the binary exponent of `largest` (a subnormal's
/// reads as −1023), kept within f64's normal exponents: exact scalings
/// that bring `largest` near 1 and back.
pub(crate) fn binary_scale(largest: f64) -> (f64, f64) {
    let e = (((largest.to_bits() >> 52) & 0x7ff) as i32 - 1023).clamp(-1000, 1000);
    (power_of_two(-e), power_of_two(e))
}

/// `2^k` for a normal exponent `k` (−1022 ≤ k ≤ 1023), exactly.
pub(crate) const fn power_of_two(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// The length of the Bézier control polygon, which bounds the segment's
/// from above, from the coefficients `c` of `1, t, t², t³` (one matrix
/// product, not four evaluations): the points `p(0)`, `p(0) + p'(0)/3`,
/// `p(1) − p'(1)/3`, `p(1)`, whose legs are `p'(0)/3 = c₁/3`,
/// `(c₁ + c₂)/3` and `p'(1)/3 = (c₁ + 2c₂ + 3c₃)/3`.
fn hull(c: &[DVec4; 4]) -> f64 {
    hull_lanes::<1>(&[*c])[0]
}

/// [`hull`] in each lane: glam's `length` (the dot from `+0`, which adds
/// nothing), a component at a time over the lanes, as vectors.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn hull_lanes<const L: usize>(cs: &[[DVec4; 4]; L]) -> [f64; L] {
    let mut squares = [[0.0f64; L]; 3];
    for d in 0..4 {
        for l in 0..L {
            let (c1, c2, c3) = (cs[l][1][d], cs[l][2][d], cs[l][3][d]);
            let legs = [c1, c1 + c2, c1 + c2 * 2.0 + c3 * 3.0];
            for (s, x) in squares.iter_mut().zip(legs) {
                s[l] += x * x;
            }
        }
    }
    std::array::from_fn(|l| (squares[0][l].sqrt() + squares[1][l].sqrt() + squares[2][l].sqrt()) * (1.0 / 3.0))
}

/// The length of `segment` between `t0` and `t1` (negative for `t1 < t0`),
/// in f64, to about 10⁻¹⁴ of the segment's length.
#[must_use]
pub fn length_between(segment: &Segment, t0: f64, t1: f64) -> f64 {
    let (c, unit) = normalized(&segment.coefficients());
    integrate(&c, &Kinks::of(&c), t0, t1, F64_TOLERANCE * hull(&c)) * unit
}

/// Anchors of the f64 inverse: the lengths at `t = k/8`.
const ANCHORS: usize = 8;

/// The f64 inverse of a segment's arc length: the `t` at which the length
/// from `t = 0` reaches a target. Each search starts from the anchor
/// (`t = k/8`, its length computed once) at or before the target, so the
/// answer depends on the target alone, not on the searches before it: a
/// row split across chunks gives the same bits as whole.
/// Lengths inside are in units of `unit`, a power of two near the
/// coefficients (see `normalized`).
#[derive(Debug, Clone)]
pub struct Inverse {
    c: [DVec4; 4],
    kinks: Kinks,
    unit: f64,
    length: f64,
    tolerance: f64,
    /// The lengths from 0 to `t = k/8`, `k = 0 … 8`.
    anchors: [f64; ANCHORS + 1],
}

impl Inverse {
    /// The inverse over `segment`, whose length is `length` (from
    /// [`segment_length`]).
    #[must_use]
    pub fn new(segment: &Segment, length: f64) -> Self {
        let (c, unit) = normalized(&segment.coefficients());
        let length = length / unit;
        let tolerance = F64_TOLERANCE * length;
        let kinks = Kinks::of(&c);
        let mut anchors = [0.0; ANCHORS + 1];
        for k in 0..ANCHORS {
            let step = 1.0 / ANCHORS as f64;
            anchors[k + 1] = anchors[k] + integrate(&c, &kinks, k as f64 * step, (k + 1) as f64 * step, tolerance / ANCHORS as f64);
        }
        Inverse { c, kinks, unit, length, tolerance, anchors }
    }

    /// The `t ∈ [0, 1]` at which the length from 0 is `s` (clamped to the
    /// segment): Newton's method inside a bracket, to about 10⁻¹³ of the
    /// segment's length.
    #[must_use]
    pub fn t_at(&self, s: f64) -> f64 {
        let s = s / self.unit;
        if !(self.length > 0.0) || s <= 0.0 {
            return 0.0;
        }
        if s >= self.length {
            return 1.0;
        }
        let k = self.anchors[1..ANCHORS].partition_point(|&a| a <= s);
        let step = 1.0 / ANCHORS as f64;
        let (mut lo, mut hi) = (k as f64 * step, (k + 1) as f64 * step);
        let (mut t, mut at) = (lo, self.anchors[k]);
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
            at += integrate(&self.c, &self.kinks, t, next, self.tolerance);
            t = next;
            if hi - lo <= f64::EPSILON {
                break;
            }
        }
        t
    }
}

/// Gauss–Legendre nodes of the f32 evaluator: 5 on `[−1, 1]`, as
/// `(node, weight)`; the middle node is 0.
pub const F32_NODES: [(f32, f32); 3] = [(0.0, 0.568_888_9), (0.538_469_3, 0.478_628_67), (0.906_179_85, 0.236_926_88)];

/// Newton steps of the f32 evaluator at most: from the Hermite start
/// within the target's panel one or two reach f32 round-off wherever the
/// speed varies smoothly (the solver stops there, [`CONVERGED`]); next to
/// a cusp, where Newton's steps leave the bracket, bisections take over,
/// and 8 bound the error there (tests/sampling_plans.rs).
pub const F32_ITERATIONS: u32 = 8;

/// A Newton step shorter than this fraction of its panel ends the search:
/// the error after it is about its square (times the speed's relative
/// change), below f32 round-off.
pub const CONVERGED: f32 = 1e-4;

/// Lanes of the CPU's f32 solve: one row's targets at a time in
/// [`solve_block`], and packed rows' in [`solve_rows`] without AVX-512
/// ([`WIDE_LANES`] with it). Every step is the same arithmetic on each
/// lane, which the compiler turns into vectors.
pub const LANES: usize = 8;

/// The coefficients of `p'(t) = d1 + t·(2·c2 + t·3·c3)` per component, as
/// the lockstep solver reads them: `[c1, c2, c3]` for x, y, z, w.
#[derive(Debug, Clone, Copy)]
struct Derivative([[f32; 3]; 4]);

/// One component of `p'(t)` from its `[c1, c2, c3]`, as the shader's
/// `velocity` computes it.
#[inline(always)]
fn velocity(&[c1, c2, c3]: &[f32; 3], t: f32) -> f32 {
    (c3 * (3.0 * t) + c2 * 2.0) * t + c1
}

impl Derivative {
    /// `p'` times `scale`.
    fn new(c: &[Vec4; 4], scale: f32) -> Self {
        Derivative(std::array::from_fn(|d| [c[1][d] * scale, c[2][d] * scale, c[3][d] * scale]))
    }

    /// [`Speed::speed`] at one `t`, with the same arithmetic (so the same bits).
    #[inline(always)]
    fn speed_at<const D: usize>(&self, t: f32) -> f32 {
        let mut sum = 0.0f32;
        for c in &self.0[..D] {
            let v = velocity(c, t);
            sum += v * v;
        }
        sum.sqrt()
    }
}

/// The speeds and lengths the lockstep solver takes in `L` lanes: of one
/// row's [`Derivative`] in every lane, or of each lane's own row
/// ([`LaneDerivatives`]), with the same arithmetic per lane.
trait Speed<const L: usize> {
    /// `|p'(t)|` in each lane, with the shader's `velocity` arithmetic per
    /// component (`(c3·(3t) + c2·2)·t + c1`) and the squares summed x, y,
    /// z, w in order.
    /// Only the first `D` components: a component whose coefficients are
    /// all zero adds `+0` to the sum of squares, which leaves its bits as
    /// they are, so a 3-D curve's (`w = 0`) may skip it.
    fn speed<const D: usize>(&self, t: &[f32; L]) -> [f32; L];

    /// The length from `t0` to `t` in each lane, by the 5-node rule.
    #[inline(always)]
    fn length<const D: usize>(&self, t0: &[f32; L], t: &[f32; L]) -> [f32; L] {
        let half: [f32; L] = std::array::from_fn(|l| 0.5 * (t[l] - t0[l]));
        let mid: [f32; L] = std::array::from_fn(|l| t0[l] + half[l]);
        let centre = self.speed::<D>(&mid);
        let mut sum: [f32; L] = std::array::from_fn(|l| F32_NODES[0].1 * centre[l]);
        for &(x, w) in &F32_NODES[1..] {
            let left = self.speed::<D>(&std::array::from_fn(|l| mid[l] - half[l] * x));
            let right = self.speed::<D>(&std::array::from_fn(|l| mid[l] + half[l] * x));
            for l in 0..L {
                sum[l] += w * (left[l] + right[l]);
            }
        }
        std::array::from_fn(|l| half[l] * sum[l])
    }
}

impl<const L: usize> Speed<L> for Derivative {
    #[inline(always)]
    fn speed<const D: usize>(&self, t: &[f32; L]) -> [f32; L] {
        let mut sum = [0.0f32; L];
        for c in &self.0[..D] {
            for l in 0..L {
                let v = velocity(c, t[l]);
                sum[l] += v * v;
            }
        }
        sum.map(f32::sqrt)
    }
}

/// A [`Derivative`] per lane, `[3·component + (c1, c2, c3)][lane]`: lanes
/// of several rows solved together ([`solve_rows`]); `w` is all ones in
/// the lanes of rows with a `w`.
#[derive(Debug, Clone, Copy)]
struct LaneDerivatives<const L: usize> {
    c: [[f32; L]; 12],
    w: [u32; L],
}

impl<const L: usize> Speed<L> for LaneDerivatives<L> {
    #[inline(always)]
    fn speed<const D: usize>(&self, t: &[f32; L]) -> [f32; L] {
        let mut sum = [0.0f32; L];
        for (i, c) in self.c[..3 * D].chunks_exact(3).enumerate() {
            for l in 0..L {
                let v = velocity(&[c[0][l], c[1][l], c[2][l]], t[l]);
                // A 3-D row's lane beside a 4-D one adds +0 for its w, as
                // skipping it would, whatever its t (a zero w times an
                // infinite t would be NaN).
                sum[l] += if i < 3 { v * v } else { select(self.w[l], v * v, 0.0) };
            }
        }
        sum.map(f32::sqrt)
    }
}

/// The f32 evaluator's `t` at which the length from 0 is `s`, on a segment
/// of coefficients `c` with panel boundaries `panels` (from [`panels`],
/// rounded; at least two). Mirrors `arc_t` in
/// `shaders/shared/arclength.wgsl` step for step.
#[must_use]
pub fn solve_f32(c: &[Vec4; 4], s: f32, panels: &[[f32; 2]]) -> f32 {
    let mut t = [0.0];
    solve_block(c, &[s], panels, &mut t);
    t[0]
}

/// [`solve_f32`] for each of `targets` into `out`, [`LANES`] at a time:
/// the same bits as one at a time (separate multiplies and adds, correctly
/// rounded square roots and divisions, in vectors or not).
pub fn solve_block(c: &[Vec4; 4], targets: &[f32], panels: &[[f32; 2]], out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: the feature was detected at run time.
        unsafe { solve_block_avx(c, targets, panels, out) };
        return;
    }
    solve_block_any(c, targets, panels, out);
}

/// [`solve_block`] compiled for AVX: the lanes become 8-wide vectors.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn solve_block_avx(c: &[Vec4; 4], targets: &[f32], panels: &[[f32; 2]], out: &mut [f32]) {
    solve_block_any(c, targets, panels, out);
}

#[inline(always)]
fn solve_block_any(c: &[Vec4; 4], targets: &[f32], panels: &[[f32; 2]], out: &mut [f32]) {
    // A row without samples has no panels; a segment of no length has t = 0,
    // and so has one whose reciprocal length reaches 3·10³⁸, as the shader
    // tests it (WGSL has no test for infinity; a length of about 3·10⁻³⁹,
    // below f32's normal range, gave t = 0 there and a solve here).
    let length = panels.last().map_or(0.0, |b| b[1]);
    let unit = 1.0 / length;
    if panels.len() < 2 || !(length > 0.0) || !(unit < 3.0e38) {
        out.fill(0.0);
        return;
    }
    // Lengths in units of the segment's (speeds too): every square stays
    // within f32 whatever the coordinates' scale.
    let d = Derivative::new(c, unit);
    // A 3-D curve's derivative has no w (see `Derivative::speed`).
    let planar_w = c[1..].iter().all(|v| v.w == 0.0);
    // Where the panels are few enough to be counted, the speed at each
    // boundary, once for all the row's lanes (the starts' slopes).
    let mut speeds = [0.0f32; COUNTED_PANELS + 1];
    let few = panels.len() - 1 <= COUNTED_PANELS;
    if few {
        for (v, b) in speeds.iter_mut().zip(panels) {
            *v = if planar_w { d.speed_at::<3>(b[0]) } else { d.speed_at::<4>(b[0]) };
        }
    }
    let speeds = few.then_some(&speeds);
    for (s, out) in targets.chunks(LANES).zip(out.chunks_mut(LANES)) {
        let mut lanes = [0.0f32; LANES];
        for (l, &x) in lanes.iter_mut().zip(s) {
            *l = x * unit;
        }
        let t = if planar_w { solve_lanes::<3>(&d, &lanes, panels, unit, speeds) } else { solve_lanes::<4>(&d, &lanes, panels, unit, speeds) };
        out.copy_from_slice(&t[..out.len()]);
    }
}

/// Lanes of [`solve_rows`] with AVX-512: 16-wide vectors.
pub const WIDE_LANES: usize = 16;

/// One row of [`solve_rows`]: what [`solve_block`] takes, its panel
/// boundaries as a range of the boundaries passed, and the number of the
/// targets (the next ones) that are its.
#[derive(Debug, Clone)]
pub struct PackedRow {
    /// The coefficients of `1, t, t², t³`.
    pub c: [Vec4; 4],
    /// Its panel boundaries, in those passed.
    pub panels: std::ops::Range<usize>,
    /// Its targets, after the rows' before it.
    pub targets: usize,
}

/// [`solve_block`] for each of `rows`, their targets back to back in
/// `targets` and their `t`s into `out`: the same bits, the targets of
/// consecutive rows packed densely into the lanes ([`WIDE_LANES`] with
/// AVX-512, else [`LANES`]), each lane with its own row's derivative,
/// panel and boundary speeds. Hair's rows hold 7–9 samples, a row of 9
/// took two blocks of 8 alone, the second with one busy lane, and each
/// block's Newton steps wait on their square roots and division: more
/// busy lanes per block fill that latency.
pub fn solve_rows(rows: &[PackedRow], panels: &[[f32; 2]], targets: &[f32], out: &mut [f32]) {
    assert_eq!(targets.len(), out.len());
    assert_eq!(rows.iter().map(|r| r.targets).sum::<usize>(), targets.len());
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the feature was detected at run time.
            unsafe { solve_rows_avx512(rows, panels, targets, out) };
            return;
        }
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: the feature was detected at run time.
            unsafe { solve_rows_avx(rows, panels, targets, out) };
            return;
        }
    }
    solve_rows_any::<LANES>(rows, panels, targets, out);
}

/// [`solve_rows`] compiled for AVX-512, in 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn solve_rows_avx512(rows: &[PackedRow], panels: &[[f32; 2]], targets: &[f32], out: &mut [f32]) {
    solve_rows_any::<WIDE_LANES>(rows, panels, targets, out);
}

/// [`solve_rows`] compiled for AVX, in 8 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn solve_rows_avx(rows: &[PackedRow], panels: &[[f32; 2]], targets: &[f32], out: &mut [f32]) {
    solve_rows_any::<LANES>(rows, panels, targets, out);
}

/// What [`solve_block_any`] prepares for a row once, for [`solve_rows`].
struct Prepared {
    /// No panels, no length, or too small a one: its `t`s are 0.
    zero: bool,
    unit: f32,
    d: Derivative,
    planar_w: bool,
    /// Whether its panels are few enough to be counted; then the speeds
    /// at their boundaries.
    few: bool,
    /// (Whole vectors of [`LANES`].)
    speeds: [f32; COUNTED_PANELS.next_multiple_of(LANES) + LANES],
}

impl Prepared {
    const NONE: Prepared = Prepared { zero: true, unit: 0.0, d: Derivative([[0.0; 3]; 4]), planar_w: true, few: false, speeds: [0.0; COUNTED_PANELS.next_multiple_of(LANES) + LANES] };

    /// Prepares `row` in place (built and moved, it was stored piecewise
    /// and copied whole, a stall).
    #[inline(always)]
    fn prepare(&mut self, row: &PackedRow, panels: &[[f32; 2]]) {
        let length = panels.last().map_or(0.0, |b| b[1]);
        let unit = 1.0 / length;
        let zero = panels.len() < 2 || !(length > 0.0) || !(unit < 3.0e38);
        let d = Derivative::new(&row.c, unit);
        let planar_w = row.c[1..].iter().all(|v| v.w == 0.0);
        let few = !zero && panels.len() - 1 <= COUNTED_PANELS;
        // Eight boundaries at a time in lanes (`speed_at`'s bits: the
        // square roots one by one were a tenth of the solve).
        if few {
            for (v, b) in self.speeds.chunks_exact_mut(LANES).zip(panels.chunks(LANES)) {
                let t = std::array::from_fn(|l| b.get(l).map_or(0.0, |b| b[0]));
                let lanes: [f32; LANES] = if planar_w { d.speed::<3>(&t) } else { d.speed::<4>(&t) };
                v.copy_from_slice(&lanes);
            }
        }
        (self.zero, self.unit, self.d, self.planar_w, self.few) = (zero, unit, d, planar_w, few);
    }
}

/// `v[q]` into the lanes of `into[q]` where `m` is all ones. The lanes
/// outermost: with the arrays outermost the compiler unrolled the lanes
/// and made vectors of the arrays instead, with gathers and scatters.
#[inline(always)]
fn blend<const L: usize, const Q: usize>(m: &[u32; L], v: &[f32; Q], into: &mut [[f32; L]; Q]) {
    for l in 0..L {
        for q in 0..Q {
            into[q][l] = select(m[l], v[q], into[q][l]);
        }
    }
}

#[inline(always)]
fn solve_rows_any<const L: usize>(rows: &[PackedRow], panels: &[[f32; 2]], targets: &[f32], out: &mut [f32]) {
    // Block after block of L consecutive targets; each row's values are
    // blended into the lanes of its targets (vectors of selects, a row at
    // a time: a row's lanes are consecutive), and its lanes' panels found
    // as `solve_lanes` finds them. Lane by lane, gathering cost more than
    // the Newton steps it fed.
    let mut rows = rows.iter().map(|r| (r, &panels[r.panels.clone()]));
    // The row the block starts in (it may have begun in the block before),
    // prepared, and the index of its first target.
    let mut current: Option<(&PackedRow, &[[f32; 2]])> = None;
    let mut prep = Prepared::NONE;
    let mut row_start = 0;
    let mut d = LaneDerivatives { c: [[0.0f32; L]; 12], w: [0; L] };
    let mut panel = [[0.0f32; L]; 6];
    let mut s = [0.0f32; L];
    for start in (0..targets.len()).step_by(L) {
        let n = (targets.len() - start).min(L);
        // (Copied into a zeroed array, the targets were stored piece by
        // piece and loaded whole, a stall that cost a tenth of the solve.)
        let x: [f32; L] = match targets[start..].first_chunk() {
            Some(x) => *x,
            None => std::array::from_fn(|l| targets.get(start + l).copied().unwrap_or(0.0)),
        };
        // Lanes past the targets, and those of rows whose t is 0, start done.
        let mut done: [u32; L] = std::array::from_fn(|l| mask(l >= n));
        let mut zero = [0u32; L];
        // Whether a lane's row has a w: then every lane takes 4 components.
        let mut w = false;
        while row_start < start + n {
            if current.is_none() {
                let (row, p) = rows.next().expect("the rows hold the targets");
                if row.targets == 0 {
                    continue;
                }
                prep.prepare(row, p);
                current = Some((row, p));
            }
            let (row, p) = current.expect("a row");
            // The row's lanes in this block.
            let end = row_start + row.targets;
            let (a, b) = (row_start.max(start) - start, end.min(start + n) - start);
            let m: [u32; L] = std::array::from_fn(|l| mask((l as u32).wrapping_sub(a as u32) < (b - a) as u32));
            if prep.zero {
                for l in 0..L {
                    zero[l] |= m[l];
                    done[l] |= m[l];
                }
            } else {
                w |= !prep.planar_w;
                blend(&m, prep.d.0.as_flattened().try_into().expect("12"), &mut d.c);
                let has_w = mask(!prep.planar_w);
                for (w, &m) in d.w.iter_mut().zip(&m) {
                    *w = (*w & !m) | (has_w & m);
                }
                let unit = prep.unit;
                for l in 0..L {
                    s[l] = select(m[l], x[l] * unit, s[l]);
                }
                if prep.few {
                    // `panel_by_count` (in 32-bit lanes), then each lane's
                    // panel by selects, a panel at a time.
                    let mut index = [0u32; L];
                    for q in &p[1..p.len() - 1] {
                        let start = q[1] * unit;
                        for l in 0..L {
                            index[l] += u32::from(start <= s[l]);
                        }
                    }
                    for k in 0..p.len() - 1 {
                        let at: [u32; L] = std::array::from_fn(|l| m[l] & mask(index[l] == k as u32));
                        let values = [p[k][0], p[k][1] * unit, p[k + 1][0], p[k + 1][1] * unit, prep.speeds[k], prep.speeds[k + 1]];
                        blend(&at, &values, &mut panel);
                    }
                } else {
                    // Many panels (near a cusp): bisection and the ends'
                    // speeds lane by lane, as `solve_lanes` takes them.
                    for l in a..b {
                        let index = panel_by_bisection(p, unit, &[s[l]])[0];
                        let (t0, t1) = (p[index][0], p[index + 1][0]);
                        let speed = |t: f32| if prep.planar_w { prep.d.speed_at::<3>(t) } else { prep.d.speed_at::<4>(t) };
                        for (lanes, v) in panel.iter_mut().zip([t0, p[index][1] * unit, t1, p[index + 1][1] * unit, speed(t0), speed(t1)]) {
                            lanes[l] = v;
                        }
                    }
                }
            }
            if end > start + n {
                // It goes on in the next block.
                break;
            }
            row_start = end;
            current = None;
        }
        let t = if w { newton::<4, L, _>(&d, &s, panel, done) } else { newton::<3, L, _>(&d, &s, panel, done) };
        for l in 0..n {
            out[start + l] = select(zero[l], 0.0, t[l]);
        }
    }
}

/// Panels up to this many are searched by counting, every lane at once;
/// more (near a cusp) by bisection, lane by lane.
const COUNTED_PANELS: usize = 16;

/// In each lane, the last panel whose start (in units of the segment's
/// length) is at or before `s`: the boundaries are in order, so it is the
/// number of later starts at or before `s`, counted in every lane at once.
#[inline(always)]
fn panel_by_count<const L: usize>(panels: &[[f32; 2]], unit: f32, s: &[f32; L]) -> [usize; L] {
    let mut index = [0usize; L];
    for p in &panels[1..panels.len() - 1] {
        let start = p[1] * unit;
        for l in 0..L {
            index[l] += usize::from(start <= s[l]);
        }
    }
    index
}

/// [`panel_by_count`] by bisection, lane by lane (for many panels).
#[inline(always)]
fn panel_by_bisection<const L: usize>(panels: &[[f32; 2]], unit: f32, s: &[f32; L]) -> [usize; L] {
    std::array::from_fn(|l| {
        let (mut a, mut b) = (0usize, panels.len() - 2);
        while a < b {
            let m = (a + b).div_ceil(2);
            if panels[m][1] * unit <= s[l] {
                a = m;
            } else {
                b = m - 1;
            }
        }
        a
    })
}

/// All ones where `c` holds, else zero: a lane mask for [`select`].
#[inline(always)]
fn mask(c: bool) -> u32 {
    0u32.wrapping_sub(u32::from(c))
}

/// `a` where `m` is all ones, `b` where it is zero, bit for bit.
#[inline(always)]
fn select(m: u32, a: f32, b: f32) -> f32 {
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// One block of [`LANES`] targets (see [`solve_f32`]). Every step is the
/// same arithmetic in each lane, the branches chosen per lane by selects,
/// so the compiler turns the lanes into vectors; each lane's numbers are
/// those of a block of one.
#[inline(always)]
fn solve_lanes<const D: usize>(d: &Derivative, s: &[f32; LANES], panels: &[[f32; 2]], unit: f32, speeds: Option<&[f32; COUNTED_PANELS + 1]>) -> [f32; LANES] {
    // `speeds`, the boundaries' speeds, come with few panels, which are counted.
    let index = if speeds.is_some() { panel_by_count(panels, unit, s) } else { panel_by_bisection(panels, unit, s) };
    let t0: [f32; LANES] = std::array::from_fn(|l| panels[index[l]][0]);
    let from: [f32; LANES] = std::array::from_fn(|l| panels[index[l]][1] * unit);
    let t1: [f32; LANES] = std::array::from_fn(|l| panels[index[l] + 1][0]);
    let to: [f32; LANES] = std::array::from_fn(|l| panels[index[l] + 1][1] * unit);
    // The start: the cubic Hermite interpolant of t(s) over the panel,
    // whose slopes dt/ds are 1 / speed at its ends; where a speed is too
    // small for that (a cusp), the chord.
    let (v0, v1) = match speeds {
        Some(v) => (std::array::from_fn(|l| v[index[l]]), std::array::from_fn(|l| v[index[l] + 1])),
        None => (d.speed::<D>(&t0), d.speed::<D>(&t1)),
    };
    newton::<D, LANES, _>(d, s, [t0, from, t1, to, v0, v1], [0; LANES])
}

/// The start and the Newton steps of [`solve_lanes`], from each lane's
/// target `s`, its panel `[t0, t1]` and the lengths `from`, `to` and
/// speeds `v0`, `v1` at its ends; lanes already `done` (all ones) are
/// left as they are from the start.
#[inline(always)]
fn newton<const D: usize, const L: usize, S: Speed<L>>(d: &S, s: &[f32; L], [t0, from, t1, to, v0, v1]: [[f32; L]; 6], mut done: [u32; L]) -> [f32; L] {
    let (mut lo, mut hi) = (t0, t1);
    let mut t = [0.0f32; L];
    for l in 0..L {
        let h = to[l] - from[l];
        let dt = t1[l] - t0[l];
        let x = if h > 0.0 { ((s[l] - from[l]) / h).clamp(0.0, 1.0) } else { 0.0 };
        let linear = t0[l] + dt * x;
        let (m0, m1) = (h / v0[l], h / v1[l]);
        let hermite = t0[l] * ((1.0 + 2.0 * x) * (1.0 - x) * (1.0 - x)) + m0 * (x * (1.0 - x) * (1.0 - x)) + t1[l] * (x * x * (3.0 - 2.0 * x)) - m1 * (x * x * (1.0 - x));
        let usable = v0[l] > 0.0 && v1[l] > 0.0 && m0 <= 3.0 * dt && m1 <= 3.0 * dt;
        t[l] = if usable && hermite >= t0[l] && hermite <= t1[l] { hermite } else { linear };
    }
    // A lane stops after a Newton step shorter than CONVERGED of its panel
    // (the next would be below f32 round-off); the others go on, and a
    // stopped lane is left as it is, so each lane's t is its own.
    // Lane masks as 32-bit integers (all ones: done), the width of the
    // lanes' floats, so that the selects stay in vectors.
    for _ in 0..F32_ITERATIONS {
        if done.iter().all(|&d| d != 0) {
            break;
        }
        // The length from the nearer end of the panel: its roundings grow
        // with the interval integrated.
        let near_start: [u32; L] = std::array::from_fn(|l| mask(t[l] - t0[l] <= t1[l] - t[l]));
        let from_t: [f32; L] = std::array::from_fn(|l| select(near_start[l], t0[l], t[l]));
        let to_t: [f32; L] = std::array::from_fn(|l| select(near_start[l], t[l], t1[l]));
        let part = d.length::<D>(&from_t, &to_t);
        let v = d.speed::<D>(&t);
        // Conditions as masks and `select`s, not `if`s and `&&`: written
        // with branches, the compiler kept this loop scalar (a division
        // and four branches per lane, a third of the solve).
        for l in 0..L {
            let f = select(near_start[l], from[l] + part[l], to[l] - part[l]) - s[l];
            let below = mask(f < 0.0);
            let nlo = select(below, t[l], lo[l]);
            let nhi = select(below, hi[l], t[l]);
            let newton = t[l] - f / v[l];
            let inside = mask(v[l] > 0.0) & mask(newton >= nlo) & mask(newton <= nhi);
            let converged = inside & mask((newton - t[l]).abs() <= CONVERGED * (t1[l] - t0[l]));
            let next = select(inside, newton, 0.5 * (nlo + nhi));
            let keep = done[l];
            lo[l] = select(keep, lo[l], nlo);
            hi[l] = select(keep, hi[l], nhi);
            t[l] = select(keep, t[l], next);
            done[l] = keep | converged;
        }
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
    fn an_overflowing_segment_ends_the_search_at_once() {
        // A chord of 2e308 is infinite in f64: every rule is inf or NaN, and
        // the adaptive search must stop instead of halving 2⁴⁰ times.
        let s = line(V::new(-1e308, 0.0, 0.0, 0.0), V::new(1e308, 1.0, 0.0, 0.0));
        assert!(!segment_length(&s).is_finite());
        let mut p = Vec::new();
        panels(&s, &mut p);
        // Its criterion is NaN, which neither splits nor keeps a panel.
        assert_eq!(p.len(), 2, "{p:?}");
        let inv = Inverse::new(&s, f64::INFINITY);
        let _ = inv.t_at(1.0);
        // Speeds of 1e300, whose squares overflow, are measured scaled.
        let s = line(V::ZERO, V::new(1.0, 1e300, 0.0, 0.0));
        assert!((segment_length(&s) / 1e300 - 1.0).abs() < 1e-15, "{}", segment_length(&s));
    }

    /// Lengths and inverses are computed on coefficients scaled by a power
    /// of two (`normalized`): scaling a curve by one gives the same bits,
    /// scaled, where the squares of its speeds would overflow or sink into
    /// subnormals (about 10⁻¹⁵⁷, where the adaptive search never ended).
    #[test]
    fn lengths_scale_by_powers_of_two_exactly() {
        let smooth = [V::ZERO, V::new(1.0, 0.3, 0.2, 0.0), V::new(0.5, 1.0, 0.0, 0.0), V::new(1.0, -0.5, 0.3, 0.0)];
        let cusp = [V::ZERO, V::X, V::new(1.0, 1.0, 0.0, 0.0), V::new(1.0, -1.0, 0.0, 0.0)];
        for g in [smooth, cusp] {
            let at = |k: i32| {
                let s = power_of_two(k);
                Segment::hermite(g[0] * s, g[1] * s, g[2] * s, g[3] * s)
            };
            let unit = at(0);
            let (length, inverse) = (segment_length(&unit), Inverse::new(&unit, segment_length(&unit)));
            let ts: Vec<u64> = (1..10).map(|j| inverse.t_at(length * f64::from(j) / 10.0).to_bits()).collect();
            for k in [-1000, -600, -520, -300, 300, 520, 600, 1000] {
                let (scaled, s) = (at(k), power_of_two(k));
                assert_eq!(segment_length(&scaled).to_bits(), (length * s).to_bits(), "2^{k}");
                assert_eq!(length_between(&scaled, 0.2, 0.7).to_bits(), (length_between(&unit, 0.2, 0.7) * s).to_bits(), "2^{k}");
                let inv = Inverse::new(&scaled, length * s);
                let got: Vec<u64> = (1..10).map(|j| inv.t_at(length * s * f64::from(j) / 10.0).to_bits()).collect();
                assert_eq!(got, ts, "2^{k}");
            }
        }
    }

    #[test]
    fn a_straight_segment_has_the_length_of_its_chord() {
        let s = line(V::new(1.0, 2.0, 3.0, 0.0), V::new(4.0, 6.0, 3.0, 0.0));
        assert!((segment_length(&s) - 5.0).abs() < 1e-14);
        let inv = Inverse::new(&s, 5.0);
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
        let inv = Inverse::new(&s, l);
        for k in 1..20 {
            let target = l * k as f64 / 20.0;
            let t = inv.t_at(target);
            let got = integrate(&c, &Kinks::of(&c), 0.0, t, 1e-15);
            assert!((got - target).abs() < 1e-12 * l, "{k}: {got} vs {target}");
        }
    }

    #[test]
    fn the_quartic_rules_match_the_speed_at_each_node() {
        // `rules` evaluates |p'|² as a quartic of the panel's variable; here
        // |p'| is taken component by component at the same nodes. They must
        // agree to round-off of the speed's scale, next to a cusp too (where
        // the quartic's rounding is largest relative to the speed) and far
        // from the origin.
        let smooth = Segment::hermite(V::ZERO, V::new(1.0, 0.3, 0.2, 0.0), V::new(0.5, 1.0, 0.0, 0.0), V::new(1.0, -0.5, 0.3, 0.0));
        let cusp = Segment::hermite(V::ZERO, V::X, V::new(1.0, 1.0, 0.0, 0.0), V::new(1.0, -1.0, 0.0, 0.0));
        let far = Segment::hermite(V::new(1e6, -2e6, 3e6, 1.0), V::new(1e6 + 3.0, -2e6, 3e6 + 1.0, 2.0), V::new(2.0, 1.0, 0.0, 0.5), V::new(1.0, -1.0, 2.0, 0.0));
        for s in [smooth, cusp, far] {
            let c = s.coefficients();
            let scale = hull(&c);
            for (a, b) in [(0.0, 1.0), (0.0, 0.5), (0.25, 0.5), (0.49, 0.51), (0.5, 1.0), (0.123, 0.987)] {
                let (g8, g5) = rules(&c, a, b);
                let direct8 = gl8(&c, a, b);
                assert!((g8 - direct8).abs() <= 1e-14 * scale, "[{a}, {b}]: 8 nodes {g8} vs {direct8}");
                let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
                let pair = |x: f64| speed(&c, mid - half * x) + speed(&c, mid + half * x);
                let direct5 = half * (GL5[0].1 * speed(&c, mid) + GL5[1..].iter().map(|&(x, w)| w * pair(x)).sum::<f64>());
                assert!((g5 - direct5).abs() <= 1e-14 * scale, "[{a}, {b}]: 5 nodes {g5} vs {direct5}");
            }
        }
    }

    /// Marsaglia's 32-bit xorshift from `seed` (not 0): the tests' inputs.
    fn xorshift(seed: u32) -> impl FnMut() -> u32 {
        let mut x = seed;
        move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x
        }
    }

    /// The vector rules give the portable rules' bits: random segments,
    /// cusps (squares rounding below zero), zero and non-finite ones.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_vector_rules_have_the_bits_of_the_portable_ones() {
        if !std::is_x86_feature_detected!("avx512f") {
            return;
        }
        let mut bits = xorshift(0x1234_5678);
        let mut next = || (bits() >> 8) as f64 / f64::from(1u32 << 24) * 2.0 - 1.0;
        let cusp = Segment::hermite(V::ZERO, V::X, V::new(1.0, 1.0, 0.0, 0.0), V::new(1.0, -1.0, 0.0, 0.0)).coefficients();
        let mut cases = vec![cusp, [V::ZERO; 4], [V::splat(f64::NAN); 4], [V::ZERO, V::splat(1e300), V::splat(-1e300), V::splat(1e300)]];
        for _ in 0..20_000 {
            let scale = 10f64.powf(6.0 * next());
            cases.push(std::array::from_fn(|_| V::new(next(), next(), next(), if next() > 0.0 { next() } else { 0.0 }) * scale));
        }
        for c in &cases {
            for (a, b) in [(0.0, 1.0), (0.25, 0.5), (0.49, 0.51), (0.123, 0.987)] {
                let pairs = [(unsafe { rules_avx512::<3>(c, a, b) }, rules_any::<3>(c, a, b)), (unsafe { rules_avx512::<4>(c, a, b) }, rules_any::<4>(c, a, b))];
                for ((v8, v5), (p8, p5)) in pairs {
                    assert_eq!((v8.to_bits(), v5.to_bits()), (p8.to_bits(), p5.to_bits()), "{c:?} on [{a}, {b}]");
                }
            }
        }
    }

    /// `panels_each`, with the whole segments' rules in lanes, gives each
    /// segment the boundaries of `panels`, bit for bit: planar and 4-D
    /// segments mixed, cusps, kinks, zero and non-finite ones, any count.
    #[test]
    fn panels_of_many_segments_have_the_bits_of_one_at_a_time() {
        let mut bits = xorshift(0x9e37_79b9);
        let mut next = || (bits() >> 8) as f64 / f64::from(1u32 << 24) * 2.0 - 1.0;
        let mut segments = vec![
            Segment::hermite(V::ZERO, V::X, V::new(1.0, 1.0, 0.0, 0.0), V::new(1.0, -1.0, 0.0, 0.0)),
            line(V::ZERO, V::ZERO),
            line(V::new(-1e308, 0.0, 0.0, 0.0), V::new(1e308, 1.0, 0.0, 0.0)),
            line(V::ZERO, V::new(1.0, 1e300, 0.0, 0.0)),
            Segment::hermite(V::ZERO, V::X, V::X * 3.0, V::X * -3.0),
        ];
        for _ in 0..3000 {
            let scale = 10f64.powf(4.0 * next());
            let mut p = || V::new(next(), next(), next(), if next() > 0.5 { next() } else { 0.0 }) * scale;
            segments.push(Segment::hermite(p(), p(), p(), p()));
        }
        // Nearly straight ones, as hair's are, at scales that `normalized`
        // leaves alone and at scales it divides: mostly one panel.
        for k in 0..1500 {
            let scale = [1.0, 1e-3, 1e5, power_of_two(-700), power_of_two(600)][k % 5];
            let (a, chord) = (V::new(next(), next(), next(), 0.0), V::new(1.0 + next(), next(), next(), 0.0));
            let mut tangent = || chord + V::new(next(), next(), next(), 0.0) * 0.01;
            let (m0, m1) = (tangent(), tangent());
            segments.push(Segment::hermite(a * scale, (a + chord) * scale, m0 * scale, m1 * scale));
        }
        for n in [0, 1, 7, 8, 9, 23, segments.len()] {
            let (mut out, mut ends) = (Vec::new(), Vec::new());
            panels_each(&segments[..n], &mut out, &mut ends);
            assert_eq!(ends.len(), n);
            let mut one = Vec::new();
            for seg in &segments[..n] {
                panels(seg, &mut one);
            }
            let bits = |v: &[[f64; 2]]| v.iter().map(|b| b.map(f64::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(&out), bits(&one), "{n} segments");
            assert_eq!(ends.last().copied().unwrap_or(0), one.len());
        }
        // Both of panels_each's ways are taken: segments of one panel,
        // found in lanes without the walk, and the others.
        let (mut out, mut ends) = (Vec::new(), Vec::new());
        panels_each(&segments, &mut out, &mut ends);
        let single = std::iter::once(0).chain(ends.iter().copied()).collect::<Vec<_>>().windows(2).filter(|w| w[1] - w[0] == 2).count();
        assert!(single > 1000 && single < segments.len() - 1000, "{single} of {} segments are one panel", segments.len());
    }

    /// The solve takes the speeds at a row's panel boundaries once
    /// (`Derivative::speed_at`) instead of in each lane: the same bits.
    #[test]
    fn the_speed_at_one_t_has_the_bits_of_the_lanes() {
        let mut bits = xorshift(0x4f6c_dd1d);
        let mut next = || (bits() >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0;
        for _ in 0..10_000 {
            let c: [Vec4; 4] = std::array::from_fn(|_| Vec4::new(next(), next(), next(), next()) * 10.0 * next());
            let d = Derivative::new(&c, next().abs() + 0.01);
            let t = next().abs();
            let lanes = [t; LANES];
            for l in 0..LANES {
                assert_eq!(d.speed_at::<3>(t).to_bits(), d.speed::<3>(&lanes)[l].to_bits());
                assert_eq!(d.speed_at::<4>(t).to_bits(), d.speed::<4>(&lanes)[l].to_bits());
            }
        }
    }

    #[test]
    fn a_block_of_targets_has_the_bits_of_one_at_a_time() {
        let smooth = Segment::hermite(V::ZERO, V::new(1.0, 0.3, 0.2, 0.0), V::new(0.5, 1.0, 0.0, 0.0), V::new(1.0, -0.5, 0.3, 0.0));
        let cusp = Segment::hermite(V::ZERO, V::X, V::new(1.0, 1.0, 0.0, 0.0), V::new(1.0, -1.0, 0.0, 0.0));
        for s in [smooth, cusp] {
            let l = segment_length(&s);
            let c32 = s.coefficients().map(|v| v.as_vec4());
            let mut p = Vec::new();
            panels(&s, &mut p);
            let p32: Vec<[f32; 2]> = p.iter().map(|b| b.map(|x| x as f32)).collect();
            let targets: Vec<f32> = (0..37).map(|k| (l * f64::from(k) / 36.0) as f32).collect();
            let mut block = vec![0.0f32; targets.len()];
            solve_block(&c32, &targets, &p32, &mut block);
            for (k, (&target, &t)) in targets.iter().zip(&block).enumerate() {
                assert_eq!(t.to_bits(), solve_f32(&c32, target, &p32).to_bits(), "target {k}");
            }
        }
    }

    /// A solve's `t` as bits, any NaN as one (which NaN an operation on
    /// two passes on depends on the order of its operands, which vectors
    /// may swap).
    pub(super) fn t_bits(t: f32) -> u32 {
        if t.is_nan() { f32::NAN.to_bits() } else { t.to_bits() }
    }

    /// Every way of [`solve_rows`] (as detected, in 8 lanes and in 16)
    /// gives `alone`, the bits ([`t_bits`]) of the rows' targets solved one
    /// row at a time.
    pub(super) fn assert_every_packed_solve(rows: &[PackedRow], boundaries: &[[f32; 2]], targets: &[f32], alone: &[u32]) {
        let mut out = vec![f32::NAN; targets.len()];
        type Solve = fn(&[PackedRow], &[[f32; 2]], &[f32], &mut [f32]);
        let ways: [(&str, Solve); 3] = [("detected", solve_rows), ("8 lanes", solve_rows_any::<LANES>), ("16 lanes", solve_rows_any::<WIDE_LANES>)];
        for (name, solve) in ways {
            out.fill(f32::NAN);
            solve(rows, boundaries, targets, &mut out);
            if let Some(i) = out.iter().zip(alone).position(|(&t, &want)| t_bits(t) != want) {
                panic!("{name}: target {i}: {} against {} alone; rows {rows:?}, targets {targets:?}", out[i], f32::from_bits(alone[i]));
            }
        }
    }

    /// Consecutive rows packed into the lanes ([`solve_rows`], in 8 and 16
    /// lanes) give each target the bits of [`solve_f32`] alone: smooth
    /// segments and cusps, 3-D and 4-D, few and many panels, degenerate
    /// rows, 0..20 targets a row (some beyond the segment's ends), so
    /// that the blocks are filled by any mix of rows.
    #[test]
    fn packed_rows_have_the_bits_of_one_target_at_a_time() {
        let mut bits = xorshift(0x2545_f491);
        let mut next = || (bits() >> 8) as f64 / f64::from(1u32 << 24);
        let (mut few, mut many, mut solved) = (0, 0, 0);
        for _ in 0..60 {
            let mut boundaries: Vec<[f32; 2]> = Vec::new();
            let mut rows = Vec::new();
            let mut targets = Vec::new();
            for _ in 0..(next() * 24.0) as usize {
                let mut v = || V::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 2.0 - 1.0, 0.0);
                let (a, b, c, d) = (v(), v(), v(), v());
                let w = if next() < 0.3 { V::new(0.0, 0.0, 0.0, next() - 0.5) } else { V::ZERO };
                let kind = next();
                let s = if kind < 0.4 {
                    // A cusp at t*: p = a + b (t − t*)² + c (t − t*)³.
                    let at = next();
                    let p = |t: f64| a + b * (t - at).powi(2) + c * (t - at).powi(3) + w * t;
                    let dp = |t: f64| b * (2.0 * (t - at)) + c * (3.0 * (t - at).powi(2)) + w;
                    Segment::hermite(p(0.0), p(1.0), dp(0.0), dp(1.0))
                } else if kind < 0.45 {
                    // A point: no length.
                    Segment::hermite(a, a, V::ZERO, V::ZERO)
                } else {
                    Segment::hermite(a, b + w, c * 4.0, d * 4.0)
                };
                let l = segment_length(&s);
                let first = boundaries.len();
                let mut p = Vec::new();
                // A row without panels (no samples in the table) now and then.
                if next() > 0.05 {
                    panels(&s, &mut p);
                }
                boundaries.extend(p.iter().map(|b| b.map(|x| x as f32)));
                // An edited table's infinite t now and then: the lanes
                // agree whatever the panels hold.
                if p.len() > 2 && next() < 0.05 {
                    let k = first + 1 + (next() * (p.len() - 2) as f64) as usize;
                    boundaries[k][0] = f32::INFINITY;
                }
                if p.len() > COUNTED_PANELS + 1 {
                    many += 1;
                } else if p.len() > 2 {
                    few += 1;
                }
                let n = (next() * 21.0) as usize;
                let (from, step) = ((next() - 0.1) * l, l / (n.max(1) as f64) * (0.8 + next() * 0.4));
                targets.extend((0..n).map(|j| (from + step * j as f64) as f32));
                rows.push((s.coefficients().map(|v| v.as_vec4()), first..boundaries.len(), n));
            }
            let packed: Vec<PackedRow> = rows.iter().map(|(c, p, n)| PackedRow { c: *c, panels: p.clone(), targets: *n }).collect();
            let mut alone = Vec::new();
            for (c, p, n) in &rows {
                let at = alone.len();
                alone.extend(targets[at..at + n].iter().map(|&s| t_bits(solve_f32(c, s, &boundaries[p.clone()]))));
            }
            solved += alone.len();
            assert_every_packed_solve(&packed, &boundaries, &targets, &alone);
        }
        assert!(few > 20 && many > 20 && solved > 5000, "{few} rows of few panels, {many} of many, {solved} targets");
    }

    #[test]
    fn counting_finds_the_panel_that_bisection_finds() {
        // Boundaries in order, some equal (empty panels), few and many.
        let mut next = xorshift(7);
        for n in [2usize, 3, 5, 17, 40, 129] {
            let mut s = 0.0f32;
            let panels: Vec<[f32; 2]> = (0..n)
                .map(|k| {
                    if k > 0 && !next().is_multiple_of(4) {
                        s += (next() % 1000) as f32 / 997.0;
                    }
                    [k as f32 / (n - 1) as f32, s]
                })
                .collect();
            let unit = 1.0 / s.max(1.0);
            for _ in 0..50 {
                let targets: [f32; LANES] = std::array::from_fn(|_| (next() % 1200) as f32 / 1000.0 * s * unit);
                assert_eq!(panel_by_count(&panels, unit, &targets), panel_by_bisection(&panels, unit, &targets), "{n} boundaries");
            }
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
        let inv = Inverse::new(&s, l);
        for k in 0..=16 {
            let target = l * k as f64 / 16.0;
            let t32 = solve_f32(&c32, target as f32, &p32);
            let t64 = inv.t_at(target);
            assert!((f64::from(t32) - t64).abs() < 1e-5, "{k}: {t32} vs {t64}");
        }
    }
}

/// Hostile inputs (from a review): NaN, infinities, ±0, subnormals, random
/// bits, unsorted panels, targets out of range. The vector and lane paths
/// must give the bits of the paths they stand for whatever they are fed.
#[cfg(test)]
mod garbage {
    use super::*;
    fn rng(seed: u64) -> impl FnMut() -> u64 {
        let mut x = seed;
        move || { x ^= x << 13; x ^= x >> 7; x ^= x << 17; x }
    }
    fn garbage32(r: &mut impl FnMut() -> u64) -> f32 {
        match r() % 12 {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => f32::NEG_INFINITY,
            3 => -0.0,
            4 => 0.0,
            5 => f32::from_bits(r() as u32),
            6 => 1e30,
            7 => 1e-40,
            _ => ((r() >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0,
        }
    }
    fn garbage64(r: &mut impl FnMut() -> u64) -> f64 {
        match r() % 14 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -0.0,
            3 => 0.0,
            4 => f64::from_bits(r()),
            5 => 1e300,
            6 => 1e-310,
            _ => ((r() >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0,
        }
    }
    #[test]
    fn whole_rules_in_lanes_have_the_bits_of_rules_on_any_input() {
        let mut r = rng(0x1234_5678_9abc);
        for _ in 0..200_000 {
            let mut cs = [[DVec4::ZERO; 4]; WHOLE_LANES];
            for c in cs.iter_mut() {
                let planar = r().is_multiple_of(2);
                for v in c.iter_mut() {
                    *v = DVec4::new(garbage64(&mut r), garbage64(&mut r), garbage64(&mut r), if planar { if r().is_multiple_of(2) { -0.0 } else { 0.0 } } else { garbage64(&mut r) });
                }
            }
            let (got, one) = whole_rules(&cs);
            for (k, c) in cs.iter().enumerate() {
                let want = rules(c, 0.0, 1.0);
                let b = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
                assert_eq!((b(got[k].0), b(got[k].1)), (b(want.0), b(want.1)), "{c:?}");
                // A segment said to be one panel is what the walk makes it.
                if let Some(length) = one[k] {
                    let mut walked = Vec::new();
                    walk_normalized(c, 1.0, None, &mut |t, s| walked.push([t, s]));
                    assert_eq!(walked.len(), 1, "{c:?}");
                    assert_eq!((walked[0][0].to_bits(), b(walked[0][1])), (1.0f64.to_bits(), b(0.0 + length)), "{c:?}");
                }
            }
        }
    }
    #[test]
    fn packed_rows_have_the_bits_of_rows_alone_on_any_input() {
        let mut r = rng(0xdead_beef_1234);
        for _ in 0..3000 {
            let mut boundaries: Vec<[f32; 2]> = Vec::new();
            let mut rows = Vec::new();
            let mut targets = Vec::new();
            for _ in 0..(r() % 12) {
                let c: [Vec4; 4] = std::array::from_fn(|_| {
                    let w = if r().is_multiple_of(3) { garbage32(&mut r) } else if r().is_multiple_of(2) { -0.0 } else { 0.0 };
                    Vec4::new(garbage32(&mut r), garbage32(&mut r), garbage32(&mut r), w)
                });
                let first = boundaries.len();
                let np = match r() % 4 { 0 => (r() % 3) as usize, 1 => 2 + (r() % 15) as usize, 2 => 17 + (r() % 40) as usize, _ => 2 + (r() % 5) as usize };
                let sorted = r().is_multiple_of(2);
                let mut acc = 0.0f32;
                for k in 0..np {
                    if sorted {
                        acc += ((r() >> 40) as f32) / (1u64 << 24) as f32;
                        boundaries.push([k as f32 / (np.max(2) - 1) as f32, acc]);
                    } else {
                        boundaries.push([garbage32(&mut r), garbage32(&mut r)]);
                    }
                }
                let n = (r() % 20) as usize;
                let l = boundaries.last().map_or(1.0, |b| b[1]);
                for j in 0..n {
                    targets.push(if r().is_multiple_of(10) { garbage32(&mut r) } else { l * (j as f32 / n as f32) * 1.1 - 0.05 });
                }
                rows.push(PackedRow { c, panels: first..boundaries.len(), targets: n });
            }
            let mut alone = vec![0.0f32; targets.len()];
            let mut at = 0;
            for row in &rows {
                solve_block(&row.c, &targets[at..at + row.targets], &boundaries[row.panels.clone()], &mut alone[at..at + row.targets]);
                at += row.targets;
            }
            let alone: Vec<u32> = alone.iter().map(|&t| super::tests::t_bits(t)).collect();
            super::tests::assert_every_packed_solve(&rows, &boundaries, &targets, &alone);
        }
    }
}
