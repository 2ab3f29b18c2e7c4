//! Arc-length plans in the CPU batch, straight from a curve's f64 segments
//! to its samples' `t`, without panels (docs/math.md#arc-length, "In the
//! CPU batch"): what `Batch::evaluate` and `evaluate_packed` write, and
//! what the stream on the CPU gives its sinks as rows of one sample each.
//! Ready tables and the GPU keep the panels' solve (`solve_f32`, the
//! shader's `arc_t`); the two place a sample within their bounds of each
//! other, not at the same bits.
//!
//! A segment's arc length from its start is taken as the integral `S` of
//! the speed's interpolant at the 8-node Gauss–Legendre nodes (degree 7,
//! so `S` has degree 8 and `S(1)` is the 8-node rule), where that
//! interpolant meets the speed at the 5-node rule's nodes to [`CHECK`] of
//! the segment's length and the segment is clear of kinks: there a
//! sample's `t` is Newton's steps on `S` in f32, with no square root, the
//! samples of the whole curve side by side in vector lanes. Every other
//! segment (a kink, a speed that varies too much for one polynomial) takes
//! the ready table's panels and f32 solve ([`super::panels`],
//! [`super::solve_block`]).

use glam::{DVec4, Vec4};

use crate::error::Result;
use crate::table::{RowParam, SegmentTable, TableBuilder};
use crate::{Curve, Plan};
use super::{clear_of_kinks_in, derivatives, normalized_block, quartic_in, walk_normalized, CONVERGED, F32_ITERATIONS, GL5, GL8, WHOLE_LANES};
use crate::segment::Segment;

/// The 8-node rule's nodes on `[−1, 1]`, in increasing order.
const X8: [f64; 8] = [-GL8[3].0, -GL8[2].0, -GL8[1].0, -GL8[0].0, GL8[0].0, GL8[1].0, GL8[2].0, GL8[3].0];

/// `FIT[j][k]`: the coefficient of `x^j` in `S(x) = ½ ∫₋₁ˣ P`, `P` the
/// interpolant of degree 7 whose value at `X8[k]` is 1 and 0 at the other
/// nodes. With `x = 2t − 1`, `S(x)` is the length from `t = 0` when `P`
/// is the speed in `t`. Computed at compile time from its definition.
const FIT: [[f64; 8]; 9] = fit_matrix();

const fn abs(x: f64) -> f64 {
    if x < 0.0 {
        -x
    } else {
        x
    }
}

/// The inverse of the Vandermonde matrix of [`X8`] (Gauss–Jordan with
/// partial pivoting), its rows integrated into [`FIT`]'s.
const fn fit_matrix() -> [[f64; 8]; 9] {
    let mut a = [[0.0f64; 16]; 8];
    let mut k = 0;
    while k < 8 {
        let (mut j, mut p) = (0, 1.0);
        while j < 8 {
            a[k][j] = p;
            p *= X8[k];
            j += 1;
        }
        a[k][8 + k] = 1.0;
        k += 1;
    }
    let mut col = 0;
    while col < 8 {
        let (mut best, mut r) = (col, col + 1);
        while r < 8 {
            if abs(a[r][col]) > abs(a[best][col]) {
                best = r;
            }
            r += 1;
        }
        let row = a[col];
        a[col] = a[best];
        a[best] = row;
        let d = a[col][col];
        let mut j = 0;
        while j < 16 {
            a[col][j] /= d;
            j += 1;
        }
        let mut r = 0;
        while r < 8 {
            if r != col {
                let f = a[r][col];
                let mut j = 0;
                while j < 16 {
                    a[r][j] -= f * a[col][j];
                    j += 1;
                }
            }
            r += 1;
        }
        col += 1;
    }
    // P = Σ p_j x^j with p_j = Σ_k a[j][8 + k] v_k, and
    // ½ ∫₋₁ˣ x'^j dx' = (x^{j+1} − (−1)^{j+1}) / (2(j + 1)).
    let mut m = [[0.0f64; 8]; 9];
    let mut j = 0;
    while j < 8 {
        let mut k = 0;
        while k < 8 {
            let p = a[j][8 + k] / (2.0 * (j + 1) as f64);
            m[j + 1][k] += p;
            if j % 2 == 0 {
                m[0][k] += p;
            } else {
                m[0][k] -= p;
            }
            k += 1;
        }
        j += 1;
    }
    m
}

/// A segment keeps its polynomial `S` where the speed's interpolant meets
/// the speed at each of the 5-node rule's nodes to this fraction of the
/// segment's length. `benches/arc_inverse_study.py` measured, on hair,
/// `S` within `5.5·10⁻⁹` of the length wherever this holds (3.2 % of
/// hair's segments miss it and take panels), two orders below the f32
/// solve's own bound (`8·2⁻²⁴` of the segment's speed bound).
pub const CHECK: f64 = 1e-7;

/// The pieces of a segment that misses [`CHECK`] whole, as `[t0, t1]`:
/// its halves, then each half's halves. A half that misses it too takes
/// its quarters; where a quarter misses it, the segment takes panels.
/// Fitted whole only, 3.2 % of hair's segments took the panels' walk and
/// solve (9 % of the batch's profile); with halves, the walk left the
/// profile (segments the kink test does not clear, 328 of hair's 3.1 M,
/// still take it). All six are fitted at once, in one call's lanes: one
/// piece at a time, the fits of hair's halved segments were 7 % of the
/// batch. (The last two lanes repeat the whole segment, and are not read.)
const PIECES: [(f64, f64); WHOLE_LANES] = [(0.0, 0.5), (0.5, 1.0), (0.0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1.0), (0.0, 1.0), (0.0, 1.0)];

/// A piece `[t0, t0 + dt]` of a segment and its polynomial: `S / length`
/// of the piece in its own `x` (then `S(1) = 1` to rounding), the length
/// from the segment's start to `t0`, and the reciprocal of its own.
#[derive(Debug, Clone, Copy, Default)]
struct Poly {
    t0: f32,
    dt: f32,
    s0: f64,
    unit: f64,
    b: [f32; 9],
    /// The start of Newton's steps, `x(u) ≈ −1 + a₁u + a₂u² + a₃u³`: the
    /// cubic that meets the inverse of `S` at both ends with its slopes
    /// `1 / S'` there (Hermite's). From `x = 2u − 1`, a window of 256 of
    /// hair's samples took three steps; from this, a chunk of 16 takes 1.45
    /// on average. A slope that is not positive and finite (a speed near 0
    /// at an end) leaves the straight start.
    start: [f32; 3],
}

/// A curve's segments as [`curve_params`] takes them: each one's length,
/// and its polynomials or its panels.
#[derive(Debug, Default)]
pub(crate) struct Fits {
    /// Each segment's length.
    lengths: Vec<f64>,
    /// The polynomials (none for a segment that takes panels), and after
    /// each segment's their end.
    polys: Vec<Poly>,
    poly_ends: Vec<usize>,
    /// The panels of the others, f32 `(t, s)`, and after each segment's
    /// their end.
    panels: Vec<[f32; 2]>,
    ends: Vec<usize>,
    walk: Vec<[f64; 2]>,
}

impl Fits {
    /// The segments of `segments`, replacing any before. Eight at a time
    /// in vector lanes, as the ready table's whole-segment rules.
    pub(crate) fn fit(&mut self, segments: &[Segment]) {
        self.lengths.clear();
        self.polys.clear();
        self.poly_ends.clear();
        self.panels.clear();
        self.ends.clear();
        for block in segments.chunks(WHOLE_LANES) {
            let (cs, units) = normalized_block(block);
            let whole = fit_lanes(&cs, &[0.5; WHOLE_LANES], &[0.5; WHOLE_LANES], &[f64::NAN; WHOLE_LANES], &units);
            for k in 0..block.len() {
                if whole.kept[k] {
                    self.polys.push(whole.polys[k]);
                    self.lengths.push(whole.lengths[k] * units[k]);
                } else if let Some(length) = whole.clear[k].then(|| self.pieces(&cs[k], whole.lengths[k], units[k])).flatten() {
                    self.lengths.push(length);
                } else {
                    // The ready table's panels (`panels`, the same bits).
                    self.walk.clear();
                    self.walk.push([0.0, 0.0]);
                    let walk = &mut self.walk;
                    walk_normalized(&cs[k], units[k], None, &mut |t, s| walk.push([t, s]));
                    self.panels.extend(self.walk.iter().map(|p| p.map(|x| x as f32)));
                    self.lengths.push(self.walk.last().map_or(0.0, |p| p[1]));
                }
                self.poly_ends.push(self.polys.len());
                self.ends.push(self.panels.len());
            }
        }
    }

    /// Segment `c` (normalized by `scale`, of about `length` in those
    /// units) in [`PIECES`]: their polynomials pushed, and the segment's
    /// length (the pieces' times `scale`); `None` (nothing pushed) where a
    /// quarter misses [`CHECK`] of `length`.
    fn pieces(&mut self, c: &[DVec4; 4], length: f64, scale: f64) -> Option<f64> {
        let fitted = fit_lanes(&[*c; WHOLE_LANES], &PIECES.map(|(a, b)| 0.5 * (a + b)), &PIECES.map(|(a, b)| 0.5 * (b - a)), &[length; WHOLE_LANES], &[scale; WHOLE_LANES]);
        let first = self.polys.len();
        let mut s0 = 0.0;
        for half in 0..2 {
            let quarters = [2 + 2 * half, 3 + 2 * half];
            let pieces: &[usize] = if fitted.kept[half] { std::slice::from_ref(&half) } else { &quarters };
            for &k in pieces {
                if !fitted.kept[k] {
                    self.polys.truncate(first);
                    return None;
                }
                let (a, b) = PIECES[k];
                self.polys.push(Poly { t0: a as f32, dt: (b - a) as f32, s0, ..fitted.polys[k] });
                s0 += fitted.lengths[k] * scale;
            }
        }
        Some(s0)
    }

    /// The panels of segment `i` (empty where it keeps polynomials).
    fn panels_of(&self, i: usize) -> &[[f32; 2]] {
        &self.panels[if i == 0 { 0 } else { self.ends[i - 1] }..self.ends[i]]
    }

    /// The polynomials of segment `i` (empty where it takes panels).
    fn polys_of(&self, i: usize) -> &[Poly] {
        &self.polys[if i == 0 { 0 } else { self.poly_ends[i - 1] }..self.poly_ends[i]]
    }
}

/// What [`fit_lanes`] gives each lane: its piece's polynomial (as a
/// whole segment's, `t0 = 0`, `dt = 1`, `s0 = 0`), `S(1)`, whether the
/// piece keeps it, and whether the segment is clear of kinks.
struct Fitted<const L: usize> {
    polys: [Poly; L],
    lengths: [f64; L],
    kept: [bool; L],
    clear: [bool; L],
}

/// [`fit_lanes_any`] with AVX-512 where the machine has it.
fn fit_lanes(cs: &[[DVec4; 4]; WHOLE_LANES], mid: &[f64; WHOLE_LANES], half: &[f64; WHOLE_LANES], length: &[f64; WHOLE_LANES], scale: &[f64; WHOLE_LANES]) -> Fitted<WHOLE_LANES> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature was detected at run time.
        return unsafe { fit_lanes_avx512(cs, mid, half, length, scale) };
    }
    fit_lanes_any(cs, mid, half, length, scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn fit_lanes_avx512(cs: &[[DVec4; 4]; WHOLE_LANES], mid: &[f64; WHOLE_LANES], half: &[f64; WHOLE_LANES], length: &[f64; WHOLE_LANES], scale: &[f64; WHOLE_LANES]) -> Fitted<WHOLE_LANES> {
    fit_lanes_any(cs, mid, half, length, scale)
}

/// The polynomials `S` of each lane's normalized coefficients over `[mid
/// − half, mid + half]`, their reciprocal lengths divided by the lane's
/// `scale` (the normalization's unit), and whether each piece keeps its
/// polynomial ([`CHECK`] of the segment's `length`, where NaN means the
/// piece's own; a positive finite length; clear of kinks).
// Indices, not iterators: each loop runs over lanes of several arrays.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn fit_lanes_any<const L: usize>(cs: &[[DVec4; 4]; L], mid: &[f64; L], half: &[f64; L], length: &[f64; L], scale: &[f64; L]) -> Fitted<L> {
    // |p'(mid + half·x)|², whose nodes come in pairs ±x (see `rules`);
    // the speeds times the piece's width, the derivative of its t in x.
    let ds = derivatives(cs);
    let q = quartic_in::<4, L>(&ds, mid, half);
    let mut b = [[0.0f64; L]; 9];
    let mut slowest = [f64::INFINITY; L];
    for k in 0..8 {
        for l in 0..L {
            let v = 2.0 * half[l] * speed(&q, X8[k], l);
            slowest[l] = if v < slowest[l] { v } else { slowest[l] };
            for j in 0..9 {
                b[j][l] += FIT[j][k] * v;
            }
        }
    }
    let clear = clear_of_kinks_in(&ds);
    let (mut own, mut within) = ([0.0f64; L], [0.0f64; L]);
    let mut kept = [false; L];
    for l in 0..L {
        for j in 0..9 {
            own[l] += b[j][l];
        }
        // `<= MAX`, not `< INFINITY`: LLVM turned `0 < x < ∞` into a
        // test of x's class, which it lowered a lane at a time in integer
        // registers (160 of this function's 865 instructions).
        kept[l] = clear[l] & (slowest[l] > 0.0) & (own[l] > 0.0) & (own[l] <= f64::MAX);
        within[l] = CHECK * if length[l].is_nan() { own[l] } else { length[l] };
    }
    // The coefficients of S', once.
    let mut db = [[0.0f64; L]; 8];
    for j in 0..8 {
        for l in 0..L {
            db[j][l] = (j + 1) as f64 * b[j + 1][l];
        }
    }
    for x in [-GL5[2].0, -GL5[1].0, GL5[0].0, GL5[1].0, GL5[2].0] {
        for l in 0..L {
            // S'(x) by Horner; P = 2 S'.
            let mut d = db[7][l];
            for j in (0..7).rev() {
                d = d * x + db[j][l];
            }
            kept[l] &= (2.0 * d - 2.0 * half[l] * speed(&q, x, l)).abs() <= within[l];
        }
    }
    // `S / length` in f32, its slopes at both ends and the start.
    let mut polys = [Poly::default(); L];
    for l in 0..L {
        let inverse = 1.0 / own[l];
        // S'(1) and S'(−1) from the coefficients of S' above.
        let (mut right, mut left) = (0.0f64, 0.0f64);
        for j in (0..8).rev() {
            right += db[j][l];
            left = -left + db[j][l];
        }
        let (m0, m1) = ((own[l] / left) as f32, (own[l] / right) as f32);
        let fine = (m0 > 0.0) & (m0 <= f32::MAX) & (m1 > 0.0) & (m1 <= f32::MAX);
        polys[l].start = if fine { [m0, 6.0 - 2.0 * m0 - m1, m0 + m1 - 4.0] } else { [2.0, 0.0, 0.0] };
        polys[l].unit = inverse / scale[l];
        polys[l].dt = 1.0;
        for j in 0..9 {
            polys[l].b[j] = (b[j][l] * inverse) as f32;
        }
    }
    Fitted { polys, lengths: own, kept, clear }
}

/// `|p'|` at `x` of lane `l` from its quartic `q` (NaN stays NaN;
/// rounding can leave a square just below zero).
#[inline(always)]
fn speed<const L: usize>(q: &[[f64; L]; 5], x: f64, l: usize) -> f64 {
    let v = q[0][l] + x * (q[1][l] + x * (q[2][l] + x * (q[3][l] + x * q[4][l])));
    (if v < 0.0 { 0.0 } else { v }).sqrt()
}

/// Samples whose `t`s [`solve`] finds together (a curve's come in
/// windows of this many).
const WINDOW: usize = 256;

/// Lanes that [`fill`] writes at a time: a vector of f32 with AVX-512.
const CHUNK: usize = 16;

/// A window of samples, a lane each: the target as a fraction of its
/// segment's length, its segment's `S / length`, and `x = 2t − 1`.
#[derive(Debug)]
pub(crate) struct Lanes {
    u: [f32; WINDOW],
    b: [[f32; WINDOW]; 9],
    x: [f32; WINDOW],
    /// Each lane's sample in the curve.
    k: [u32; WINDOW],
    /// Each lane's piece of its segment, `[t0, t0 + dt]`.
    t0: [f32; WINDOW],
    dt: [f32; WINDOW],
    n: usize,
    /// The targets of a segment with panels.
    targets: Vec<f32>,
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes { u: [0.0; WINDOW], b: [[0.0; WINDOW]; 9], x: [0.0; WINDOW], k: [0; WINDOW], t0: [0.0; WINDOW], dt: [1.0; WINDOW], n: 0, targets: Vec::new() }
    }
}

impl Lanes {
    /// Solves the window's lanes and writes each one's `t` to `ts`, by
    /// its sample; then the window is empty.
    fn flush(&mut self, ts: &mut [f32]) {
        solve(self);
        let n = self.n;
        let t = |l: usize| (self.t0[l] + self.dt[l] * (0.5 * self.x[l] + 0.5)).clamp(0.0, 1.0);
        let first = self.k[0] as usize;
        if n > 0 && self.k[n - 1] as usize == first + n - 1 {
            // A run of consecutive samples (no panels among them), the
            // common case: one vector store per chunk, not a scatter.
            for (l, out) in ts[first..first + n].iter_mut().enumerate() {
                *out = t(l);
            }
        } else {
            for l in 0..n {
                ts[self.k[l] as usize] = t(l);
            }
        }
        self.n = 0;
    }
}

/// Newton's steps on each lane's `S(x) = u` from its start
/// ([`Poly::start`]), each lane stopping after a step shorter than
/// [`CONVERGED`] of the segment (`2·` that in `x`), so that its `t` is its
/// own whatever the other lanes;
/// a lane that has not stopped after [`F32_ITERATIONS`] steps is bisected
/// (no segment that keeps its polynomial has needed it in the tests).
fn solve(lanes: &mut Lanes) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature was detected at run time.
        unsafe { solve_avx512(lanes) };
        return;
    }
    solve_any(lanes);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn solve_avx512(lanes: &mut Lanes) {
    solve_any(lanes);
}

/// `S` and `S'` at `x` from `b`'s lane `l`.
#[inline(always)]
fn horner(b: &[[f32; WINDOW]; 9], x: f32, l: usize) -> (f32, f32) {
    let (mut s, mut d) = (b[8][l], 0.0f32);
    for j in (0..8).rev() {
        d = d * x + s;
        s = s * x + b[j][l];
    }
    (s, d)
}

// Plain loops over lanes (no closures: they were not inlined into the
// function of another target feature, and stayed scalar calls).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn solve_any(lanes: &mut Lanes) {
    let Lanes { u, b, x, n, .. } = lanes;
    // Whole chunks, the lanes past `n` done from the start.
    let (live, n) = (*n, n.next_multiple_of(CHUNK).min(WINDOW));
    let mut done = [false; WINDOW];
    for l in live..n {
        done[l] = true;
    }
    // Each chunk steps until all its lanes are done (a chunk's lanes are
    // a segment or two; on hair a chunk takes 1.45 steps on average).
    let mut chunks_done = [false; WINDOW / CHUNK];
    let tolerance = 2.0 * CONVERGED;
    for _ in 0..F32_ITERATIONS {
        let mut all = true;
        for c in 0..n / CHUNK {
            if chunks_done[c] {
                continue;
            }
            let mut chunk = true;
            for l in c * CHUNK..(c + 1) * CHUNK {
                let (s, d) = horner(b, x[l], l);
                let next = (x[l] - (s - u[l]) / d).clamp(-1.0, 1.0);
                // NaN (a zero S') is not a step shorter than the tolerance.
                let stop = (next - x[l]).abs() <= tolerance;
                x[l] = if done[l] { x[l] } else { next };
                done[l] |= stop;
                chunk &= done[l];
            }
            chunks_done[c] = chunk;
            all &= chunk;
        }
        if all {
            return;
        }
    }
    for l in 0..n {
        if !done[l] {
            // S(−1) − u = −u ≤ 0 ≤ S(1) − u (to rounding): a root between.
            let (mut lo, mut hi) = (-1.0f32, 1.0f32);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if horner(b, mid, l).0 < u[l] {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            x[l] = 0.5 * (lo + hi);
        }
    }
}

/// The `t` of every sample of a by-length `plan` along a curve of
/// segments `fits` (their f32 coefficients `c` for those with panels)
/// into `ts`, and after each segment's samples their end into `ends`: `t
/// = 1` of the last segment for the end of the curve. `None` where the
/// plan's count along these lengths is not `samples` (a spacing that the
/// ready table's lengths count otherwise, within 10⁻⁹ of an end), or the
/// curve has no length: the caller takes the ready table's rows then.
pub(crate) fn curve_params(plan: &Plan, samples: usize, fits: &Fits, c: &[[Vec4; 4]], lanes: &mut Lanes, ts: &mut Vec<f32>, ends: &mut Vec<usize>) -> Option<()> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature was detected at run time.
        return unsafe { curve_params_avx512(plan, samples, fits, c, lanes, ts, ends) };
    }
    curve_params_any(plan, samples, fits, c, lanes, ts, ends)
}

/// [`curve_params`] with AVX-512: a [`fill`]'s stores are a vector each
/// (with SSE2, four).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn curve_params_avx512(plan: &Plan, samples: usize, fits: &Fits, c: &[[Vec4; 4]], lanes: &mut Lanes, ts: &mut Vec<f32>, ends: &mut Vec<usize>) -> Option<()> {
    curve_params_any(plan, samples, fits, c, lanes, ts, ends)
}

// Segment by segment over several per-segment arrays.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn curve_params_any(plan: &Plan, samples: usize, fits: &Fits, c: &[[Vec4; 4]], lanes: &mut Lanes, ts: &mut Vec<f32>, ends: &mut Vec<usize>) -> Option<()> {
    let m = fits.lengths.len();
    let length: f64 = fits.lengths.iter().sum();
    let (step, count) = plan.progression(length);
    if m == 0 || !(length > 0.0 && step > 0.0) || count.checked_add(1) != Some(samples as u64) {
        return None;
    }
    ts.clear();
    ts.resize(samples, 0.0);
    // Each segment's samples' end first, in a pass of its own: each count
    // waits on a product, two conversions and compares, which overlap
    // across segments here instead of stalling each segment's fill.
    ends.clear();
    let per_step = 1.0 / step;
    let mut end = 0.0f64;
    for i in 0..m {
        end += fits.lengths[i];
        ends.push(if i + 1 == m { count } else { crate::table::samples_before(end, step, per_step, count) } as usize);
    }
    lanes.n = 0;
    let (mut start, mut k0) = (0.0f64, 0usize);
    for i in 0..m {
        let k1 = ends[i];
        match fits.polys_of(i) {
            [p] => fill_run(lanes, ts, p, k0..k1, step, start),
            [] => {
                // Panels.
                lanes.targets.clear();
                lanes.targets.extend((k0..k1).map(|k| (k as f64 * step - start) as f32));
                super::solve_block(&c[i], &lanes.targets, fits.panels_of(i), &mut ts[k0..k1]);
            }
            ps => {
                // Pieces: each sample's, the last that starts at or before
                // it; the run of samples in each piece.
                let (mut k, mut j) = (k0, 0);
                let starts_after = |j: usize, k: usize| ps.get(j + 1).is_some_and(|p| p.s0 <= k as f64 * step - start);
                while k < k1 {
                    while starts_after(j, k) {
                        j += 1;
                    }
                    let mut end = k + 1;
                    while end < k1 && !starts_after(j, end) {
                        end += 1;
                    }
                    fill_run(lanes, ts, &ps[j], k..end, step, start + ps[j].s0);
                    k = end;
                }
            }
        }
        (start, k0) = (start + fits.lengths[i], k1);
    }
    lanes.flush(ts);
    // The end of the curve, exactly.
    ts[samples - 1] = 1.0;
    if let Some(e) = ends.last_mut() {
        *e = samples;
    }
    Some(())
}

/// What the CPU batch keeps between arc-length curves placed straight
/// from their segments.
#[derive(Debug, Default)]
pub(crate) struct Direct {
    fits: Fits,
    lanes: Box<Lanes>,
    /// The curve's checked rows, and their coefficients.
    pub rows: Vec<crate::table::GpuSegment>,
    pub coefficients: Vec<[Vec4; 4]>,
    /// Each sample's `t`, and after each segment's samples their end.
    pub ts: Vec<f32>,
    pub ends: Vec<usize>,
}

impl Direct {
    /// The `t` of each of the `samples` samples of a by-length `plan`
    /// along `segments`, with their rows checked in `builder` (its bases
    /// theirs): `Ok(false)` where the plan counts otherwise along the
    /// lengths found here (see [`curve_params`]).
    pub(crate) fn place(&mut self, builder: &mut TableBuilder, segments: &[Segment], plan: &Plan, samples: usize) -> Result<bool> {
        builder.checked_rows(segments, &mut self.rows)?;
        let bases = &builder.table.bases;
        self.coefficients.clear();
        self.coefficients.extend(self.rows.iter().map(|r| crate::cpu::coefficients(r, &bases[r.basis as usize])));
        self.fits.fit(segments);
        Ok(curve_params(plan, samples, &self.fits, &self.coefficients, &mut self.lanes, &mut self.ts, &mut self.ends).is_some())
    }
}

/// The `(segment, t)` of each sample of `plan` along `curve` as the CPU
/// batch places them ([`Batch::evaluate`](crate::Batch::evaluate),
/// [`Batch::evaluate_packed`](crate::Batch::evaluate_packed)): for a
/// by-length plan of at most [`CHUNK_SAMPLES`](crate::batch::CHUNK_SAMPLES)
/// samples, straight from the segments as above; otherwise (a longer
/// curve is split into pieces of rows), or where the plan counts
/// otherwise along the lengths found here, as a ready table's rows place
/// them (and the batch takes the rows then).
///
/// # Errors
/// As [`SegmentTable::planned`] for this curve: a segment whose f32
/// evaluation would overflow, or a plan that gives too many samples.
pub fn params(curve: &Curve, plan: &Plan) -> Result<Vec<(usize, f64)>> {
    if plan.by_length() {
        let segments = curve.segments();
        // The batch's layout counts from these lengths.
        let length: f64 = segments.iter().map(super::segment_length).sum();
        let samples = plan.count(segments.len(), length)?;
        let mut d = Direct::default();
        if samples <= crate::batch::CHUNK_SAMPLES && d.place(&mut TableBuilder::default(), segments, plan, samples)? {
            let mut out = Vec::with_capacity(samples);
            let mut k0 = 0;
            for (i, &k1) in d.ends.iter().enumerate() {
                out.extend(d.ts[k0..k1].iter().map(|&t| (i, f64::from(t))));
                k0 = k1;
            }
            return Ok(out);
        }
    }
    let table = SegmentTable::planned([(curve, plan)])?;
    let range = table.curves[0];
    let mut out = Vec::with_capacity(table.samples);
    for r in 0..table.segments.len() {
        let segment = table.row_segment(&range, r);
        let mut p = RowParam::new(&table, r, None);
        out.extend((0..table.segments[r].count).map(|j| (segment, p.t(j))));
    }
    Ok(out)
}

/// Samples `run` in piece `p`, which starts at arc length `start` along
/// the curve, into the window's next lanes a chunk at a time, the window
/// solved into `ts` whenever a chunk would not fit.
#[inline(always)]
fn fill_run(lanes: &mut Lanes, ts: &mut [f32], p: &Poly, run: std::ops::Range<usize>, step: f64, start: f64) {
    let mut k = run.start;
    while k < run.end {
        if lanes.n + CHUNK > WINDOW {
            lanes.flush(ts);
        }
        let take = (run.end - k).min(CHUNK);
        fill(lanes, take, k, step, start, p);
        k += take;
    }
}

/// The window's next `take` lanes (at most [`CHUNK`]): samples `k ..` in
/// piece `p`, which starts at arc length `start` along the curve. Writes a
/// whole chunk, fixed-length stores instead of loops over `take`: lanes
/// past `take` are the next fill's or past the window's end.
#[inline(always)]
fn fill(lanes: &mut Lanes, take: usize, k: usize, step: f64, start: f64, p: &Poly) {
    let l = lanes.n;
    let chunk = l..l + CHUNK;
    // k + q exactly in f64 (k < 2³²), without u64's conversion sequence.
    let k0 = k as u32;
    let [a1, a2, a3] = p.start;
    for (q, ((u, x), n)) in lanes.u[chunk.clone()].iter_mut().zip(&mut lanes.x[chunk.clone()]).zip(&mut lanes.k[chunk.clone()]).enumerate() {
        *u = (((f64::from(k0) + q as f64) * step - start) * p.unit) as f32;
        *x = (-1.0 + *u * (a1 + *u * (a2 + *u * a3))).clamp(-1.0, 1.0);
        *n = k0 + q as u32;
    }
    for (lane, &c) in lanes.b.iter_mut().zip(&p.b) {
        lane[chunk.clone()].fill(c);
    }
    lanes.t0[chunk.clone()].fill(p.t0);
    lanes.dt[chunk].fill(p.dt);
    lanes.n += take;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_integrates_every_polynomial_of_degree_7_exactly() {
        // S(x) = ½ ∫₋₁ˣ x'^p dx' for P = x^p, from its values at the nodes.
        for p in 0..8 {
            let v: Vec<f64> = X8.iter().map(|x| x.powi(p)).collect();
            for x in [-1.0, -0.3, 0.0, 0.7, 1.0] {
                let s: f64 = (0..9).map(|j| (0..8).map(|k| FIT[j][k] * v[k]).sum::<f64>() * f64::powi(x, j as i32)).sum();
                let exact = (f64::powi(x, p + 1) - f64::powi(-1.0, p + 1)) / (2.0 * f64::from(p + 1));
                assert!((s - exact).abs() < 1e-13, "x^{p} at {x}: {s} against {exact}");
            }
        }
    }

    /// Segments whose speed one polynomial misses are fitted in halves,
    /// and their samples keep the f32 bound (8 units of `2⁻²⁴ · V`, the
    /// speed bound) against the f64 lengths.
    #[test]
    fn halved_segments_keep_the_f32_bound() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut halved, mut worst) = (0, 0.0f64);
        for _ in 0..400 {
            let p: Vec<[f64; 3]> = (0..5).map(|_| [next() * 2.0, next(), next() * 0.5]).collect();
            let curve = Curve::catmull_rom(&crate::Points::new(&p).unwrap(), crate::CardinalEnds::Duplicate).unwrap();
            let segs = curve.segments();
            let mut fits = Fits::default();
            fits.fit(segs);
            let pieces: Vec<usize> = (0..segs.len()).map(|i| fits.polys_of(i).len()).collect();
            halved += pieces.iter().filter(|&&n| n > 1).count();
            let total: f64 = segs.iter().map(super::super::segment_length).sum();
            let step = total / 63.0;
            let before: Vec<f64> = segs.iter().scan(0.0, |a, s| Some(std::mem::replace(a, *a + super::super::segment_length(s)))).collect();
            for (k, (i, t)) in params(&curve, &Plan::arc_length(64).unwrap()).unwrap().into_iter().enumerate().take(63) {
                if pieces[i] > 1 {
                    let b = segs[i].bezier();
                    let v = (0..3).map(|j| ((b[j + 1] - b[j]) * 3.0).length()).fold(0.0, f64::max);
                    let got = before[i] + super::super::length_between(&segs[i], 0.0, t);
                    worst = worst.max((got - k as f64 * step).abs() / (v / (1u64 << 24) as f64));
                }
            }
        }
        eprintln!("halved segments: {halved}, their samples within {worst:.2} units");
        assert!(halved > 20, "{halved} segments halved");
        assert!(worst <= 8.0, "{worst} units");
    }

    #[test]
    fn the_fits_length_is_the_8_node_rule() {
        // S(1) = ½ Σ w_k v_k: the weights are S(1)'s coefficients.
        for (k, &x) in X8.iter().enumerate() {
            let w = GL8.iter().find(|g| (g.0 - x.abs()).abs() < 1e-15).expect("a node").1;
            let s1: f64 = (0..9).map(|j| FIT[j][k]).sum();
            // The inversion rounds to some units of 10⁻¹⁵ times the
            // Vandermonde matrix's condition (about 10²).
            assert!((s1 - 0.5 * w).abs() < 1e-13 * w, "node {k}: {s1} against {}", 0.5 * w);
        }
    }
}
