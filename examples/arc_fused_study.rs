//! A study, not the library's path: how fast arc-length sampling of the
//! hair workload could be if the batch went straight from a strand's
//! segments to its samples, with no table of rows, and the f32 inverse ran
//! Newton's steps on each segment's polynomial arc length (the integral of
//! the speed's interpolant at the 8-node Gauss–Legendre nodes, checked
//! against the speed at the 5-node rule's nodes; docs/benchmarks.md,
//! "A fused arc-length study").
//!
//! It times, alternating, on the same machine: the library's uniform
//! batch, its arc-length batch, and the fused sketch (all threads); then
//! measures the sketch's accuracy on the first strands against the f64
//! reference (`Curve::params` and `arclength::length_between`).
//!
//! Run: `cargo run --release --example arc_fused_study [REPEATS [CHECK]]`.

use std::time::Instant;

use glam::Vec4;
use rayon::prelude::*;
use splajn::batch::{Batch, FlatCurves, Spec, Specs};
use splajn::{workload, CardinalEnds, Curve, Plan, Points, Spline};

const STRANDS: usize = 100_000;
const POINTS: usize = 32;
const PER_SEGMENT: u32 = 8;

/// Gauss–Legendre nodes on [−1, 1]: 8 (the fit) and 5 (the check).
const X8: [f64; 8] = [-0.960_289_856_497_536_3, -0.796_666_477_413_626_7, -0.525_532_409_916_329, -0.183_434_642_495_649_8, 0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
const X5: [f64; 5] = [-0.906_179_845_938_664, -0.538_469_310_105_683_1, 0.0, 0.538_469_310_105_683_1, 0.906_179_845_938_664];

/// `S(x) = Σ b_j x^j` (x = 2t − 1, the length from t = 0) from the speeds
/// at the 8 nodes: `b = FIT · v`, 9 × 8, in f64, then rounded.
fn fit_matrix() -> [[f64; 8]; 9] {
    // The inverse of the Vandermonde matrix V[k][j] = x_k^j, by Gauss–Jordan.
    let mut a = [[0.0f64; 16]; 8];
    for k in 0..8 {
        for j in 0..8 {
            a[k][j] = X8[k].powi(j as i32);
        }
        a[k][8 + k] = 1.0;
    }
    for col in 0..8 {
        let p = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap();
        a.swap(col, p);
        let d = a[col][col];
        for v in a[col].iter_mut() {
            *v /= d;
        }
        for r in 0..8 {
            if r != col {
                let f = a[r][col];
                let row = a[col];
                for (v, w) in a[r].iter_mut().zip(row) {
                    *v -= f * w;
                }
            }
        }
    }
    // P's coefficients a_j = Σ_k inv[j][k] v_k; S(x) = ½ ∫_{−1}^{x} P.
    let inv: [[f64; 8]; 8] = std::array::from_fn(|j| std::array::from_fn(|k| a[j][8 + k]));
    let mut m = [[0.0f64; 8]; 9];
    for j in 0..8 {
        for k in 0..8 {
            let aj = inv[j][k];
            m[j + 1][k] += aj / (2.0 * (j + 1) as f64);
            // −½ a_j (−1)^{j+1} / (j + 1)
            let sign = if (j + 1) % 2 == 0 { 1.0 } else { -1.0 };
            m[0][k] -= 0.5 * aj * sign / (j + 1) as f64;
        }
    }
    m
}

struct Fused {
    fit: [[f64; 8]; 9],
    fit32: [[f32; 8]; 9],
    t8: [f32; 8],
    t5: [f32; 5],
    x5_32: [f32; 5],
    f32_fit: bool,
    broadcast: bool,
    steps: usize,
    x8: [f64; 8],
    x5: [f64; 5],
    check: f64,
}

/// What one strand's sketch leaves besides its positions, for the checks.
#[derive(Default)]
struct Trace {
    /// (segment, t) per sample.
    ts: Vec<(usize, f32)>,
    halved: usize,
    failed: usize,
}

/// A panel of a segment that needed more than one: `[t0, t0 + dt]`, the
/// length from the segment's start to `t0`, and its S's coefficients.
#[derive(Clone, Copy, Default)]
struct Panel {
    t0: f32,
    dt: f32,
    s0: f32,
    len: f32,
    b: [f32; 9],
}

const S: usize = 32;

/// The speed at `t` of each lane's segment.
#[inline(always)]
fn speeds(c: &[[[f64; S]; 3]; 4], t: f64, v: &mut [f64; S]) {
    for i in 0..S {
        let mut sum = 0.0f64;
        for d in 0..3 {
            let w = (c[3][d][i] * (3.0 * t) + c[2][d][i] * 2.0) * t + c[1][d][i];
            sum += w * w;
        }
        v[i] = sum.sqrt();
    }
}

/// [`speeds`] in f32.
#[inline(always)]
fn speeds32(c: &[[[f32; S]; 3]; 4], t: f32, v: &mut [f32; S]) {
    for i in 0..S {
        let mut sum = 0.0f32;
        for d in 0..3 {
            let w = (c[3][d][i] * (3.0 * t) + c[2][d][i] * 2.0) * t + c[1][d][i];
            sum += w * w;
        }
        v[i] = sum.sqrt();
    }
}

/// [`horner_lanes`] in f32.
#[inline(always)]
fn horner_lanes32(b: &[[f32; S]; 9], x: f32, s: &mut [f32; S], ds: &mut [f32; S]) {
    for i in 0..S {
        let (mut v, mut dv) = (b[8][i], 0.0f32);
        for j in (0..8).rev() {
            dv = dv * x + v;
            v = v * x + b[j][i];
        }
        s[i] = v;
        ds[i] = dv;
    }
}

/// S and S' at `x` in each lane.
#[inline(always)]
fn horner_lanes(b: &[[f64; S]; 9], x: f64, s: &mut [f64; S], ds: &mut [f64; S]) {
    for i in 0..S {
        let (mut v, mut dv) = (b[8][i], 0.0f64);
        for j in (0..8).rev() {
            dv = dv * x + v;
            v = v * x + b[j][i];
        }
        s[i] = v;
        ds[i] = dv;
    }
}

/// A strand's samples, lane by lane: the target (from its panel's
/// start), its panel's S coefficients, length and `[t0, t0 + dt]`, and `x`
/// (then `t`).
struct Lanes {
    s: [f32; N],
    b: [[f32; N]; 9],
    len: [f32; N],
    t0: [f32; N],
    dt: [f32; N],
    x: [f32; N],
}

/// Samples a strand at most in the sketch.
const N: usize = 256;

impl Lanes {
    fn new(n: usize) -> Box<Self> {
        assert!(n <= N);
        Box::new(Lanes { s: [0.0; N], b: [[0.0; N]; 9], len: [0.0; N], t0: [0.0; N], dt: [0.0; N], x: [0.0; N] })
    }
}

#[inline(always)]
fn horner32(b: &[f32; 9], x: f32) -> (f32, f32) {
    let (mut s, mut ds) = (b[8], 0.0f32);
    for j in (0..8).rev() {
        ds = ds * x + s;
        s = s * x + b[j];
    }
    (s, ds)
}

#[inline(always)]
fn horner64(b: &[f64; 9], x: f64) -> (f64, f64) {
    let (mut s, mut ds) = (b[8], 0.0f64);
    for j in (0..8).rev() {
        ds = ds * x + s;
        s = s * x + b[j];
    }
    (s, ds)
}

/// Newton's steps on `S(x) = s` from the linear guess, in `[−1, 1]`.
#[inline(always)]
fn newton32(b: &[f32; 9], len: f32, s: f32) -> f32 {
    let mut x = (2.0 * s / len - 1.0).clamp(-1.0, 1.0);
    for _ in 0..3 {
        let (v, dv) = horner32(b, x);
        x = (x - (v - s) / dv).clamp(-1.0, 1.0);
    }
    x
}

impl Fused {
    fn new(check: f64, f32_fit: bool) -> Self {
        let fit = fit_matrix();
        Fused { fit, fit32: fit.map(|r| r.map(|v| v as f32)), t8: X8.map(|x| (0.5 * (x + 1.0)) as f32), t5: X5.map(|x| (0.5 * (x + 1.0)) as f32), x5_32: X5.map(|x| x as f32), f32_fit, broadcast: std::env::var_os("BROADCAST").is_some(), steps: std::env::var("STEPS").map_or(3, |s| s.parse().expect("a count")), x8: X8, x5: X5, check }
    }

    /// A panel's S coefficients over `[ta, tb]` of `c` (f64), and whether
    /// P meets the speed at the 5-node nodes within `check · scale`.
    fn panel(&self, c: &[[f64; 3]; 4], ta: f64, tb: f64, scale: f64) -> ([f64; 9], bool) {
        let h = tb - ta;
        let speed = |x: f64| {
            let t = ta + 0.5 * h * (x + 1.0);
            (0..3).map(|d| ((c[3][d] * (3.0 * t) + c[2][d] * 2.0) * t + c[1][d]).powi(2)).sum::<f64>().sqrt() * h
        };
        let mut b = [0.0f64; 9];
        for k in 0..8 {
            let v = speed(self.x8[k]);
            for j in 0..9 {
                b[j] += self.fit[j][k] * v;
            }
        }
        let ok = self.x5.iter().all(|&x| (2.0 * horner64(&b, x).1 - speed(x)).abs() <= self.check * scale);
        (b, ok)
    }

    /// One strand's `n` samples into `out`: the segments' fits and checks
    /// in f64 lanes across segments, each one-panel segment's samples in
    /// f32 lanes of 8, halved segments' one at a time.
    #[inline(always)]
    fn strand(&self, pts: &[[f32; 3]], n: usize, out: &mut [Vec4], panels: &mut Vec<(usize, Panel)>, lanes: &mut Lanes, mut trace: Option<&mut Trace>) {
        let m = pts.len() - 1;
        assert!(m <= S);
        // Catmull–Rom with duplicated ends, in power form, in f64.
        let mut c = [[[0.0f64; S]; 3]; 4];
        let p = |i: isize| pts[i.clamp(0, m as isize) as usize];
        for i in 0..m {
            let (p0, p1, p2, p3) = (p(i as isize - 1), p(i as isize), p(i as isize + 1), p(i as isize + 2));
            for d in 0..3 {
                let (a, b, cc, e) = (p0[d] as f64, p1[d] as f64, p2[d] as f64, p3[d] as f64);
                let (m1, m2) = ((cc - a) * 0.5, (e - b) * 0.5);
                c[0][d][i] = b;
                c[1][d][i] = m1;
                c[2][d][i] = -3.0 * b + 3.0 * cc - 2.0 * m1 - m2;
                c[3][d][i] = 2.0 * b - 2.0 * cc + m1 + m2;
            }
        }
        // Speeds at the 8 nodes and S's coefficients, lanes across segments
        // (plain loops: closures and `from_fn` are not inlined into a
        // function of another target feature, and stayed scalar calls).
        let mut b = [[0.0f64; S]; 9];
        let mut lengths = [0.0f64; S];
        let mut bad = [false; S];
        if self.f32_fit {
            // In f32, from the speeds less their mean (the fit's entries
            // are large, so its rounding is of their size times the speeds'
            // variation, not their scale).
            let mut c32 = [[[0.0f32; S]; 3]; 4];
            for k in 0..4 {
                for d in 0..3 {
                    for i in 0..S {
                        c32[k][d][i] = c[k][d][i] as f32;
                    }
                }
            }
            let mut v8 = [[0.0f32; S]; 8];
            for k in 0..8 {
                speeds32(&c32, self.t8[k], &mut v8[k]);
            }
            let mut mean = [0.0f32; S];
            for k in 0..8 {
                for i in 0..S {
                    mean[i] += 0.125 * v8[k][i];
                }
            }
            let mut b32 = [[0.0f32; S]; 9];
            for k in 0..8 {
                for j in 0..9 {
                    let f = self.fit32[j][k];
                    for i in 0..S {
                        b32[j][i] += f * (v8[k][i] - mean[i]);
                    }
                }
            }
            for i in 0..S {
                b32[0][i] += 0.5 * mean[i];
                b32[1][i] += 0.5 * mean[i];
            }
            let (mut l32, mut ds, mut sv, mut v) = ([0.0f32; S], [0.0f32; S], [0.0f32; S], [0.0f32; S]);
            horner_lanes32(&b32, 1.0, &mut l32, &mut ds);
            for k in 0..5 {
                speeds32(&c32, self.t5[k], &mut v);
                horner_lanes32(&b32, self.x5_32[k], &mut sv, &mut ds);
                for i in 0..S {
                    bad[i] |= !((2.0 * ds[i] - v[i]).abs() <= self.check as f32 * l32[i]);
                }
            }
            for i in 0..S {
                lengths[i] = l32[i] as f64;
                for j in 0..9 {
                    b[j][i] = b32[j][i] as f64;
                }
            }
        } else {
            let mut v = [0.0f64; S];
            for k in 0..8 {
                let t = 0.5 * (self.x8[k] + 1.0);
                speeds(&c, t, &mut v);
                for j in 0..9 {
                    let f = self.fit[j][k];
                    for i in 0..S {
                        b[j][i] += f * v[i];
                    }
                }
            }
            let mut ds = [0.0f64; S];
            horner_lanes(&b, 1.0, &mut lengths, &mut ds);
            // The check: P = 2·S' against the speed at the 5-node nodes.
            let mut sv = [0.0f64; S];
            for &x in &self.x5 {
                speeds(&c, 0.5 * (x + 1.0), &mut v);
                horner_lanes(&b, x, &mut sv, &mut ds);
                for i in 0..S {
                    bad[i] |= !((2.0 * ds[i] - v[i]).abs() <= self.check * lengths[i]);
                }
            }
        }
        // Segments that fail: halved until each panel passes (depth 4).
        panels.clear();
        let (mut halved, mut failed) = (0, 0);
        for i in (0..m).filter(|&i| bad[i]) {
            halved += 1;
            let ci: [[f64; 3]; 4] = std::array::from_fn(|k| std::array::from_fn(|d| c[k][d][i]));
            let scale = lengths[i];
            let mut stack = vec![(0.0f64, 1.0f64, 0u32)];
            let mut done: Vec<(f64, f64, [f64; 9])> = Vec::new();
            while let Some((ta, tb, depth)) = stack.pop() {
                let (pb, ok) = self.panel(&ci, ta, tb, scale);
                if ok || depth == 4 {
                    failed += usize::from(!ok);
                    done.push((ta, tb, pb));
                } else {
                    let mid = 0.5 * (ta + tb);
                    stack.push((mid, tb, depth + 1));
                    stack.push((ta, mid, depth + 1));
                }
            }
            let mut s0 = 0.0f64;
            for (ta, tb, pb) in done {
                let len = horner64(&pb, 1.0).0;
                panels.push((i, Panel { t0: ta as f32, dt: (tb - ta) as f32, s0: s0 as f32, len: len as f32, b: pb.map(|v| v as f32) }));
                s0 += len;
            }
            lengths[i] = s0;
        }
        // The progression along the strand: each sample's target, local
        // to its panel, and its panel's numbers, in arrays a lane a sample
        // (a segment's broadcast into its samples' lanes), so that the
        // Newton steps run over the whole strand at once: blocks of
        // different segments are independent, and each step's chain of
        // dependent products no longer waits alone.
        let total: f64 = lengths[..m].iter().sum();
        let step = total / (n - 1) as f64;
        let a = lanes;
        let mut start = 0.0f64;
        let mut k0 = 0usize;
        let mut next_panel = 0;
        let mut spans = [(0usize, 0usize); S];
        for i in 0..m {
            let end = start + lengths[i];
            let k1 = if i + 1 == m { n - 1 } else { ((end / step).ceil() as usize).clamp(k0, n - 1) };
            spans[i] = (k0, k1);
            for k in k0..k1 {
                a.s[k] = (k as f64 * step - start) as f32;
            }
            if bad[i] {
                let first = next_panel;
                while next_panel < panels.len() && panels[next_panel].0 == i {
                    next_panel += 1;
                }
                let ps = &panels[first..next_panel];
                for k in k0..k1 {
                    let q = ps.iter().rposition(|(_, p)| p.s0 <= a.s[k]).unwrap_or(0);
                    let p = &ps[q].1;
                    a.s[k] -= p.s0;
                    for j in 0..9 {
                        a.b[j][k] = p.b[j];
                    }
                    (a.len[k], a.t0[k], a.dt[k]) = (p.len, p.t0, p.dt);
                }
            } else {
                let len = lengths[i] as f32;
                for k in k0..k1 {
                    for j in 0..9 {
                        a.b[j][k] = b[j][i] as f32;
                    }
                    (a.len[k], a.t0[k], a.dt[k]) = (len, 0.0, 1.0);
                }
            }
            (start, k0) = (end, k1);
        }
        let q = (n - 1).min(N);
        for k in 0..q {
            a.x[k] = (2.0 * a.s[k] / a.len[k] - 1.0).clamp(-1.0, 1.0);
        }
        for _ in 0..self.steps {
            for k in 0..q {
                let x = a.x[k];
                let (mut v, mut dv) = (a.b[8][k], 0.0f32);
                for j in (0..8).rev() {
                    dv = dv * x + v;
                    v = v * x + a.b[j][k];
                }
                a.x[k] = (x - (v - a.s[k]) / dv).clamp(-1.0, 1.0);
            }
        }
        for k in 0..q {
            a.x[k] = a.t0[k] + a.dt[k] * (0.5 * a.x[k] + 0.5);
        }
        // Positions a segment at a time, its coefficients broadcast.
        for i in 0..m {
            let (k0, k1) = spans[i];
            let mut ci = [[0.0f32; 3]; 4];
            for k in 0..4 {
                for d in 0..3 {
                    ci[k][d] = c[k][d][i] as f32;
                }
            }
            for (o, &t) in out[k0..k1].iter_mut().zip(&a.x[k0..k1]) {
                let p = |d: usize| ((ci[3][d] * t + ci[2][d]) * t + ci[1][d]) * t + ci[0][d];
                *o = Vec4::new(p(0), p(1), p(2), 0.0);
            }
            if let Some(tr) = trace.as_deref_mut() {
                tr.ts.extend(a.x[k0..k1].iter().map(|&t| (i, t)));
            }
        }
        out[n - 1] = Vec4::new(pts[m][0], pts[m][1], pts[m][2], 0.0);
        if let Some(tr) = trace {
            tr.ts.push((m - 1, 1.0));
            tr.halved += halved;
            tr.failed += failed;
        }
    }
}

#[target_feature(enable = "avx512f,avx512vl")]
unsafe fn strands_avx512(f: &Fused, groom: &[[f32; 3]], first: usize, count: usize, n: usize, out: &mut [Vec4]) {
    let mut panels = Vec::new();
    let mut lanes = Lanes::new(n);
    for (s, o) in (first..first + count).zip(out.chunks_exact_mut(n)) {
        f.strand(&groom[s * POINTS..(s + 1) * POINTS], n, o, &mut panels, &mut lanes, None);
    }
}

fn fused(f: &Fused, groom: &[[f32; 3]], n: usize, out: &mut [Vec4]) {
    const CHUNK: usize = 256;
    out.par_chunks_mut(CHUNK * n).enumerate().for_each(|(c, o)| unsafe { strands_avx512(f, groom, c * CHUNK, o.len() / n, n, o) });
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args().nth(1).map_or(Ok(10), |s| s.parse())?;
    let check: f64 = std::env::args().nth(2).map_or(Ok(1e-7), |s| s.parse())?;
    assert!(std::is_x86_feature_detected!("avx512f"), "the sketch is written for AVX-512");
    let groom = workload::groom(STRANDS, POINTS);
    assert!(groom.strand_points.iter().all(|&p| p as usize == POINTS));
    let n = (POINTS - 1) * PER_SEGMENT as usize + 1;
    let flat: &[f32] = bytemuck::cast_slice(&groom.points);
    let spec = |plan| Spec { spline: Spline::CATMULL_ROM, sampling: plan, normal: None };
    let specs = [spec(Plan::uniform(PER_SEGMENT)?), spec(Plan::arc_length(n as u32)?)];
    let sources = [FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(&specs[0]))?, FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(&specs[1]))?];
    let batches = [Batch::new(&sources[0])?, Batch::new(&sources[1])?];
    let mut outs = [vec![Vec4::ZERO; STRANDS * n], vec![Vec4::ZERO; STRANDS * n], vec![Vec4::ZERO; STRANDS * n]];
    let f = Fused::new(check, std::env::args().nth(4).is_some_and(|a| a == "f32"));
    println!("fit in {}", if f.f32_fit { "f32" } else { "f64" });
    let mut best = [f64::INFINITY; 3];
    for _ in 0..repeats {
        for k in 0..3 {
            let t = Instant::now();
            match k {
                0 | 1 => batches[k].evaluate(&mut outs[k], None)?,
                _ => fused(&f, &groom.points, n, &mut outs[2]),
            }
            best[k] = best[k].min(t.elapsed().as_secs_f64());
        }
    }
    println!("threads {}, {} samples each", rayon::current_num_threads(), STRANDS * n);
    println!("uniform batch {:.1} ms, arc-length batch {:.1} ms, fused sketch {:.1} ms", best[0] * 1e3, best[1] * 1e3, best[2] * 1e3);
    println!("rates / uniform: arc-length batch {:.3}, fused sketch {:.3}", best[0] / best[1], best[0] / best[2]);

    if std::env::args().nth(3).is_some_and(|a| a != "accuracy") {
        return Ok(());
    }
    // Accuracy on the first strands: the sketch's t against the f64
    // reference's arc length between consecutive samples.
    let (mut worst_spacing, mut worst_pos, mut halved, mut failed) = (0.0f64, 0.0f64, 0, 0);
    let mut panels = Vec::new();
    let mut lanes = Lanes::new(n);
    let mut out = vec![Vec4::ZERO; n];
    for s in 0..2000 {
        let pts = &groom.points[s * POINTS..(s + 1) * POINTS];
        let mut trace = Trace::default();
        f.strand(pts, n, &mut out, &mut panels, &mut lanes, Some(&mut trace));
        (halved, failed) = (halved + trace.halved, failed + trace.failed);
        let curve = Curve::catmull_rom(&Points::new(pts)?, CardinalEnds::Duplicate)?;
        let segs = curve.segments();
        let total: f64 = segs.iter().map(splajn::arclength::segment_length).sum();
        let step = total / (n - 1) as f64;
        let along = |&(i, t): &(usize, f32)| -> f64 { segs[..i].iter().map(splajn::arclength::segment_length).sum::<f64>() + splajn::arclength::length_between(&segs[i], 0.0, t as f64) };
        let s_all: Vec<f64> = trace.ts.iter().map(along).collect();
        for w in s_all.windows(2) {
            worst_spacing = worst_spacing.max(((w[1] - w[0]) / step - 1.0).abs());
        }
        let (reference, _) = curve.sample_plan(&Plan::arc_length(n as u32)?)?;
        for (r, o) in reference.iter().zip(&out) {
            worst_pos = worst_pos.max(((r.x - o.x as f64).powi(2) + (r.y - o.y as f64).powi(2) + (r.z - o.z as f64).powi(2)).sqrt() / step);
        }
    }
    println!("first 2000 strands: worst relative spacing error {worst_spacing:.3e}, worst distance from the f64 samples {worst_pos:.3e} of the spacing; {halved} of {} segments halved at {check:e} of their length, {failed} panels failing at the last halving", 2000 * (POINTS - 1));
    Ok(())
}
