//! An adversarial search of docs/math.md#adaptive's promises for the
//! `tolerance` plan, against a reference written here: each segment's
//! coefficients formed from its geometry relative to its start point with
//! this file's own copies of the basis matrices, its exact `max |p''|`
//! (the larger end of a linear function) and the least count that bound
//! allows, and the distance from the f64 curve to the polyline through its
//! samples on a dense grid. Curves: every kind at coordinates 10⁻³⁰ to
//! 10³⁰ with and without offsets, 2-D to 4-D, near-cusps (tangents that
//! nearly cancel), long thin loops, nearly straight segments and straight
//! ones at constant and at varying speed; tolerances from 10⁻¹² to 10³ of
//! the curve's size and caps from 1 to 4096.
//!
//! Asserted, in every segment: the count meets the bound for the exact
//! `max |p''|` (never fewer than the least), exceeds that least only by
//! what the f32 margins (2⁻²¹ of the products' magnitudes, a factor
//! 1 + 2⁻²⁰) can add, equals the cap where the least is beyond it, and
//! below the cap the measured chord error is within ε. Measured (release,
//! the commit that added it): chord error at most 0.999988 of ε; counts
//! never below the least, and above it (195 of 34 000 segments) only where
//! ε is under 10⁻⁶ of the segment's size (count/least 1.0000 elsewhere).
//! Found: a tolerance whose 1/(8ε) lies just above f32::MAX was accepted
//! and its scale rounded up to infinity, so every segment got the cap.

mod common;

use common::{every_kind, Rng};
use glam::DVec4;
use splajn::segment::Segment;
use splajn::{Basis, Curve, Plan};

/// Points per piece at which the curve is compared with its chord.
const DENSE: usize = 32;

/// This file's basis matrices (docs/math.md#hermite-segment, #cardinal-splines).
fn matrix(b: Basis) -> [[f64; 4]; 4] {
    match b {
        Basis::Hermite => [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [-3.0, 3.0, -2.0, -1.0], [2.0, -2.0, 1.0, 1.0]],
        Basis::Cardinal { s } => [[0.0, 1.0, 0.0, 0.0], [-s, 0.0, s, 0.0], [2.0 * s, s - 3.0, 3.0 - 2.0 * s, -s], [-s, 2.0 - s, s - 2.0, s]],
    }
}

/// A segment relative to its start point: coefficients of `t^r`, and the
/// per-component sums `Σ |M_rj G_j|` of rows 2 and 3 (what f32 rounds
/// relative to).
struct Rel {
    c: [DVec4; 4],
    e2: DVec4,
    e3: DVec4,
}

fn relative(seg: &Segment) -> Rel {
    let (points, start) = match seg.basis {
        Basis::Hermite => ([true, true, false, false], 0),
        Basis::Cardinal { .. } => ([true; 4], 1),
    };
    let o = seg.geometry[start];
    let g: [DVec4; 4] = std::array::from_fn(|j| if points[j] { seg.geometry[j] - o } else { seg.geometry[j] });
    let m = matrix(seg.basis);
    let c = std::array::from_fn(|r| (0..4).fold(DVec4::ZERO, |a, j| a + g[j] * m[r][j]));
    let e = |r: usize| (0..4).fold(DVec4::ZERO, |a, j| a + (g[j] * m[r][j]).abs());
    Rel { c, e2: e(2), e3: e(3) }
}

fn at(r: &Rel, t: f64) -> DVec4 {
    ((r.c[3] * t + r.c[2]) * t + r.c[1]) * t + r.c[0]
}

fn to_segment(p: DVec4, a: DVec4, b: DVec4) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + ab * t)).length()
}

/// The least `n ≥ 1` with `p / (8 n²) ≤ eps` (`u64::MAX` past 2³²).
fn least(p: f64, eps: f64) -> u64 {
    let need = p / (8.0 * eps);
    if !need.is_finite() || need > 1e18 {
        return u64::MAX;
    }
    let mut n = (need.sqrt() as u64).max(1);
    while n > 1 && p / (8.0 * ((n - 1) as f64).powi(2)) <= eps {
        n -= 1;
    }
    while p / (8.0 * (n as f64).powi(2)) > eps {
        n += 1;
    }
    n
}

#[derive(Default)]
struct Worst {
    /// Largest chord error / ε below the cap.
    chord: f64,
    /// Largest count / least (over segments whose least is above 1).
    over: f64,
    /// Segments checked.
    segments: usize,
    /// Segments whose count exceeded the least.
    above_least: usize,
    /// Curves refused as beyond f32.
    refused: usize,
}

/// Checks every segment of `c` under `tolerance(eps, max)`.
fn check(c: &Curve, eps: f64, max: u32, w: &mut Worst, what: &str) {
    let params = match c.params(&Plan::tolerance(eps, max).unwrap()) {
        Ok(p) => p,
        // Rows beyond f32 are refused (docs/math.md), not counted.
        Err(splajn::SplineError::Overflow { .. }) => {
            w.refused += 1;
            return;
        }
        Err(e) => panic!("{what}: {e}"),
    };
    let m = c.segment_count();
    let mut counts = vec![0u32; m];
    for &(i, _) in &params[..params.len() - 1] {
        counts[i] += 1;
    }
    assert_eq!(params.last().map(|p| p.0), Some(m - 1), "{what}: the curve's end");
    let mut k = 0;
    for (i, seg) in c.segments().iter().enumerate() {
        let n = counts[i];
        let r = relative(seg);
        // The samples at t = j/n.
        for j in 0..n as usize {
            let expect = j as f64 / f64::from(n);
            assert!((params[k + j].1 - expect).abs() <= 1e-15, "{what}: segment {i} sample {j} at {} not {expect}", params[k + j].1);
        }
        k += n as usize;
        let (a, b) = (r.c[2] * 2.0, r.c[2] * 2.0 + r.c[3] * 6.0);
        let p = a.length().max(b.length());
        // The least count the exact bound allows (f64's own rounding of p
        // aside), and the most the f32 margins may add.
        let lo = least(p * (1.0 - 1e-12), eps);
        let margin = ((r.e2 * 2.0 + r.e3 * 6.0) * 2.0 + b.abs()).length() * (1.0 / f64::from(1u32 << 21));
        let hi = least((p + margin) * (1.0 + 1.0 / f64::from(1u32 << 18)), eps * (1.0 - 1e-7));
        let capped = u64::from(max);
        assert!(u64::from(n) >= lo.min(capped), "{what} eps {eps:e} max {max}: segment {i} has {n} samples, the bound needs {lo} (max |p''| {p:e})");
        assert!(u64::from(n) <= hi.min(capped).max(1), "{what} eps {eps:e} max {max}: segment {i} has {n} samples, the margins allow {hi} (least {lo}, max |p''| {p:e})");
        w.segments += 1;
        if u64::from(n) > lo {
            w.above_least += 1;
        }
        let size = r.c.iter().map(|v| v.length()).sum::<f64>();
        // Below 10⁻⁶ of the segment's size the margins may add samples (docs).
        if lo > 1 && lo < u64::MAX && u64::from(n) < capped && eps >= 1e-6 * size {
            w.over = w.over.max(f64::from(n) / lo as f64);
        }
        if n < max {
            let mut e = 0.0f64;
            for j in 0..n {
                let (t0, t1) = (f64::from(j) / f64::from(n), f64::from(j + 1) / f64::from(n));
                let (pa, pb) = (at(&r, t0), at(&r, t1));
                for q in 1..DENSE {
                    let t = t0 + (t1 - t0) * q as f64 / DENSE as f64;
                    e = e.max(to_segment(at(&r, t), pa, pb));
                }
            }
            // f64 evaluation's round-off (relative to the segment) aside.
            assert!(e <= eps + 1e-13 * size, "{what} eps {eps:e}: segment {i} with {n} samples is {e:e} from its polyline");
            w.chord = w.chord.max(e / eps);
        }
    }
}

fn v(x: f64, y: f64, z: f64, w: f64) -> DVec4 {
    DVec4::new(x, y, z, w)
}

#[test]
fn every_kind_at_every_scale_and_tolerance() {
    let mut rng = Rng::new(0xada);
    let mut w = Worst::default();
    for (dim, scale, center) in [(2, 1.0, 0.0), (3, 1e-30, 0.0), (3, 1e28, 0.0), (4, 1e-3, 1e3), (2, 1e6, 1e12), (3, 1.0, 1e7), (4, 1e-20, 3e-17), (3, 1e20, -1e25)] {
        for (ci, c) in every_kind(&mut rng, dim, 6, scale, center).into_iter().enumerate() {
            for (e, max) in [(1e-12, 4096), (1e-6, 4096), (1e-3, 256), (1e-2, 7), (1.0, 64), (1e3, 2), (1e-4, 1)] {
                let eps = (e * scale).max(1e-39);
                check(&c, eps, max, &mut w, &format!("dim {dim} scale {scale:e} center {center:e} curve {ci}"));
            }
        }
    }
    println!("every kind: {} segments, worst chord {:.6} of eps, count/least {:.4}, {} above the least, {} refused", w.segments, w.chord, w.over, w.above_least, w.refused);
    // Refused: the clamped ends of centripetal and chordal curves at 10²⁰
    // and more, whose given tangents (per unit of u) scale by the knots'
    // spacing, √d or d: rows of 10⁴² to 10⁵⁶, beyond f32.
    assert!(w.refused <= 42 && w.segments > 5000 && w.chord > 0.3 && w.chord <= 1.0);
}

#[test]
fn hostile_segments() {
    let mut rng = Rng::new(0xc05);
    let mut w = Worst::default();
    let mut segs = Vec::new();
    for _ in 0..400 {
        let scale = 10f64.powf(rng.range(-30.0, 30.0));
        let off = if rng.below(2) == 0 { 0.0 } else { scale * 10f64.powf(rng.range(0.0, 6.0)) };
        let p0 = rng.point(3, scale) + DVec4::splat(off);
        let d = rng.point(3, scale);
        let kind = rng.below(6);
        let tiny = 10f64.powf(rng.range(-9.0, -1.0));
        let (p1, r0, r1) = match kind {
            // Near-cusp: tangents that nearly cancel the chord.
            0 => (p0 + d, d * -3.0 + rng.point(3, scale * tiny), d * -3.0),
            // Long thin loop.
            1 => (p0 + d * tiny, rng.point(3, scale) * 8.0, rng.point(3, scale) * -8.0),
            // Nearly straight, constant speed.
            2 => (p0 + d, d + rng.point(3, scale * tiny), d),
            // Straight at varying speed (zero end tangents).
            3 => (p0 + d, DVec4::ZERO, DVec4::ZERO),
            // Exactly straight at constant speed.
            4 => (p0 + d, d, d),
            _ => (p0 + d, rng.point(3, scale * 3.0), rng.point(3, scale * 3.0)),
        };
        segs.push((Segment::hermite(p0, p1, r0, r1), scale, kind));
    }
    for (s, scale, kind) in &segs {
        let c = Curve::from_segments(3, vec![*s]);
        for (e, max) in [(1e-12, 4096), (1e-7, 4096), (1e-5, 4096), (1e-3, 256), (1e-1, 3), (10.0, 1)] {
            let eps = (e * scale).max(1e-39);
            check(&c, eps, max, &mut w, &format!("kind {kind} {s:?}"));
        }
    }
    // Cardinal segments at any scale s, with four nearly coincident points.
    for s in [-2.0, -0.4, 0.0, 0.15, 0.5, 0.9, 3.0] {
        let q = [v(0.0, 0.0, 0.0, 0.0), v(1e-9, 0.0, 0.0, 0.0), v(1.0, 1e-9, 0.0, 0.0), v(1.0 + 1e-9, 1e-9, 1e-9, 0.0)];
        let c = Curve::from_segments(4, vec![Segment::cardinal(s, q.map(|p| p + v(1e5, -1e5, 3.0, 1.0)))]);
        for e in [1e-12, 1e-9, 1e-6, 1e-3] {
            check(&c, e, 4096, &mut w, &format!("cardinal s {s}"));
        }
    }
    println!("hostile: {} segments, worst chord {:.6} of eps, count/least {:.4}, {} above the least", w.segments, w.chord, w.over, w.above_least);
    assert!(w.chord <= 1.0);
}

/// A straight segment at constant speed costs one sample at every
/// tolerance above 10⁻⁶ of its size, at any offset.
#[test]
fn straight_segments_cost_one_sample() {
    for scale in [1e-30, 1e-6, 1.0, 1e6, 1e30] {
        for off in [0.0, 1e3, 1e6] {
            let d = v(1.0, -0.5, 0.25, 0.125) * scale;
            let o = DVec4::splat(off * scale);
            let segs = vec![Segment::hermite(o, o + d, d, d), Segment::cardinal(0.5, [o - d, o, o + d, o + d * 2.0])];
            let c = Curve::from_segments(4, segs);
            for e in [1e-5, 1e-3, 1.0, 1e10] {
                let params = c.params(&Plan::tolerance(e * scale, 4096).unwrap()).unwrap();
                assert_eq!(params.len(), 3, "scale {scale:e} offset {off:e} eps {e:e}: {params:?}");
            }
        }
    }
}

/// The cap: every count from 1 to `max`, `max` where the bound needs more.
#[test]
fn the_cap() {
    let s = Segment::hermite(DVec4::ZERO, v(1.0, 0.0, 0.0, 0.0), v(0.0, 4.0, 0.0, 0.0), v(0.0, -4.0, 0.0, 0.0));
    let c = Curve::from_segments(2, vec![s]);
    let mut w = Worst::default();
    for max in [1, 2, 3, 17, 255, 256, 4095, 4096] {
        for e in [1e-12, 1e-8, 1e-4, 1e-2, 1.0] {
            check(&c, e, max, &mut w, "cap");
        }
    }
    // The smallest tolerances accepted: 1/(8ε) just above f32::MAX rounds
    // to it (accepted), and a small straight segment still costs one sample.
    let d = v(1e-35, 0.0, 0.0, 0.0);
    let line = Curve::from_segments(2, vec![Segment::hermite(DVec4::ZERO, d, d, d)]);
    for k in [f64::from(f32::MAX) * (1.0 + 1e-8), f64::from(f32::MAX), f64::from(f32::MAX) * (1.0 - 1e-7)] {
        let eps = 1.0 / (8.0 * k);
        let Ok(plan) = Plan::tolerance(eps, 64) else { continue };
        assert_eq!(line.params(&plan).unwrap().len(), 2, "eps {eps:e}");
    }
}
