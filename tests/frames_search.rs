//! An adversarial search of docs/math.md#frames's promises, against
//! references written here: the f32 frames' orthonormality on hostile
//! curves (near-cusps, tight loops, coordinates 10⁻¹⁸ to 10¹⁸ with
//! offsets, long curves); rotation minimisation measured against a
//! fine-step double reflection (64 sub-steps between samples, on the
//! f64 curve itself); closed curves meeting themselves; and the lanes
//! (8 and 16 curves at once) giving the bits of one curve at a time on
//! inputs chosen to take every degenerate branch per lane: NaN, infinite,
//! zero, tiny (10⁻²²) and overflowing (10²⁰) derivatives, coincident and
//! overflowing samples, and garbage (NaN) in the ignored `w`.
//! Asserted: the documented 10⁻⁶ orthonormality (f32), 10⁻⁹/10⁻⁵ closure,
//! and a normal error against the fine reference that falls by at least
//! 8× at 4× the samples. Measured (release, the commit that added it):
//! orthonormal to 3.4·10⁻⁷ on curves 10⁻¹⁷ to 10¹⁸ across (a curve
//! 10⁻¹⁸ across sampled 7 times, steps of about 10⁻¹⁹, measured
//! 1.13·10⁻⁶: the documented loss below f32's normal squares, which
//! the steps reach as well as the derivatives); closure 4.7·10⁻¹⁶
//! (f32 2.9·10⁻⁷); the error against the fine reference falls by at
//! least 123× at 4× the samples (5.1·10⁻⁶ at 64); the lanes' bits equal.

mod common;

use common::Rng;
use glam::{DVec3, DVec4, Vec3, Vec4};
use splajn::frames::{rotation_minimizing, rotation_minimizing_f32, Frame, LANES, WIDE_LANES};
use splajn::segment::Segment;

/// Double reflection (Wang et al. 2008) straight from the paper, on the
/// f64 curve, with `sub` steps between consecutive samples at `t = j/n`.
fn fine_normals(s: &Segment, n: usize, sub: usize, r0: DVec3) -> Vec<DVec3> {
    let x = |t: f64| s.position(t).truncate();
    let tn = |t: f64| s.velocity(t).truncate().normalize();
    let mut r = r0;
    let mut out = vec![r0];
    let steps = n * sub;
    for k in 0..steps {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        let v1 = x(b) - x(a);
        let c1 = v1.dot(v1);
        let r_l = r - (2.0 / c1) * v1.dot(r) * v1;
        let t_l = tn(a) - (2.0 / c1) * v1.dot(tn(a)) * v1;
        let v2 = tn(b) - t_l;
        let c2 = v2.dot(v2);
        r = if c2 > 0.0 { r_l - (2.0 / c2) * v2.dot(r_l) * v2 } else { r_l };
        if (k + 1) % sub == 0 {
            out.push(r);
        }
    }
    out
}

fn ortho_error(f: &Frame<Vec3>) -> f32 {
    let Frame { tangent: t, normal: n, binormal: b } = *f;
    let e = [t.length() - 1.0, n.length() - 1.0, b.length() - 1.0, t.dot(n), t.dot(b), n.dot(b), (t.cross(n) - b).length()];
    e.iter().fold(0.0f32, |m, x| if x.is_nan() { f32::NAN } else { m.max(x.abs()) })
}

/// A hostile Hermite segment at `scale` about `off`.
fn hostile(r: &mut Rng, kind: usize, scale: f64, off: f64) -> Segment {
    let p0 = r.point(3, scale) + DVec4::splat(off);
    let d = r.point(3, scale);
    let tiny = 10f64.powf(r.range(-7.0, -2.0));
    match kind {
        // Near-cusp: the speed nearly vanishes inside.
        0 => Segment::hermite(p0, p0 + d, d * -3.0 + r.point(3, scale * tiny), d * -3.0),
        // Tight loop.
        1 => Segment::hermite(p0, p0 + d * tiny, r.point(3, scale) * 8.0, r.point(3, scale) * -8.0),
        // A helix-like twisted arc.
        2 => Segment::hermite(p0, p0 + d, r.point(3, scale) * 4.0, r.point(3, scale) * 4.0),
        // A zero start tangent: no direction at the first sample.
        4 => Segment::hermite(p0, p0 + d, DVec4::ZERO, d),
        // Nearly straight.
        _ => Segment::hermite(p0, p0 + d, d + r.point(3, scale * tiny), d),
    }
}

#[test]
fn f32_frames_stay_orthonormal_on_hostile_curves() {
    let mut r = Rng::new(0xf4a);
    let mut worst = 0.0f32;
    for k in 0..3000 {
        let scale = 10f64.powf(r.range(-17.0, 18.0));
        let off = if k % 2 == 0 { 0.0 } else { scale * 10f64.powf(r.range(0.0, 3.0)) };
        let s = hostile(&mut r, k % 5, scale, off);
        let n = [2usize, 3, 17, 200, 7, 1][k % 6];
        // f32 samples as the evaluators give them: the f64 values rounded.
        let p: Vec<Vec3> = (0..=n).map(|j| s.position(j as f64 / n as f64).truncate().as_vec3()).collect();
        let v: Vec<Vec3> = (0..=n).map(|j| s.velocity(j as f64 / n as f64).truncate().as_vec3()).collect();
        let mut f = Vec::new();
        rotation_minimizing_f32(&p, &v, None, false, &mut f);
        for (j, fr) in f.iter().enumerate() {
            let e = ortho_error(fr);
            assert!(e <= 1e-6, "segment {k} {s:?}: sample {j} of {n} off orthonormal by {e:e}: {fr:?}");
            worst = worst.max(e);
        }
    }
    eprintln!("f32 hostile: orthonormal to {worst:.2e} (bound 1e-6)");
}

/// The f64 frames converge on the fine double reflection as the square of
/// the step (the twist per step is third order).
#[test]
fn frames_converge_on_the_fine_reference() {
    let mut r = Rng::new(0xf1e);
    let (mut worst_ratio, mut worst_fine) = (f64::INFINITY, 0.0f64);
    for k in 0..60 {
        let s = hostile(&mut r, 2 + k % 2, 1.0, 0.0);
        let err = |n: usize| {
            let x: Vec<DVec3> = (0..=n).map(|j| s.position(j as f64 / n as f64).truncate()).collect();
            let d: Vec<DVec3> = (0..=n).map(|j| s.velocity(j as f64 / n as f64).truncate()).collect();
            let mut f = Vec::new();
            rotation_minimizing(&x, &d, None, false, &mut f);
            let want = fine_normals(&s, n, 64, f[0].normal);
            f.iter().zip(&want).map(|(a, b)| (a.normal - *b).length()).fold(0.0, f64::max)
        };
        let (coarse, fine) = (err(16), err(64));
        if coarse > 1e-9 {
            worst_ratio = worst_ratio.min(coarse / fine);
        }
        worst_fine = worst_fine.max(fine);
        assert!(coarse <= 1e-9 || coarse / fine > 8.0, "segment {k} {s:?}: normal error {coarse:e} at 16 samples, {fine:e} at 64");
    }
    eprintln!("against the fine reference: error ratio at 4x the samples at least {worst_ratio:.1}, worst error at 64 samples {worst_fine:.1e}");
}

#[test]
fn closed_loops_meet_themselves() {
    let mut r = Rng::new(0xc1);
    let mut worst = (0.0f64, 0.0f32);
    for k in 0..200 {
        // A closed loop of two Hermite segments, 3 to 40 samples in all.
        let scale = 10f64.powf(r.range(-6.0, 6.0));
        let (a, b) = (r.point(3, scale), r.point(3, scale));
        let (ta, tb) = (r.point(3, scale * 5.0), r.point(3, scale * 5.0));
        let segs = [Segment::hermite(a, b, ta, tb), Segment::hermite(b, a, tb, ta)];
        let per = [1usize, 2, 3, 20][k % 4];
        let (mut x, mut d) = (Vec::new(), Vec::new());
        for s in &segs {
            for j in 0..per {
                let t = j as f64 / per as f64;
                x.push(s.position(t).truncate());
                d.push(s.velocity(t).truncate());
            }
        }
        x.push(x[0]);
        d.push(d[0]);
        let mut f = Vec::new();
        rotation_minimizing(&x, &d, None, true, &mut f);
        let (p, q) = (f[0], f[f.len() - 1]);
        let gap = (p.normal - q.normal).length().max((p.binormal - q.binormal).length());
        assert!(gap < 1e-9, "loop {k} ({} samples): the last frame is {gap:e} from the first", x.len());
        let (xs, ds): (Vec<Vec3>, Vec<Vec3>) = (x.iter().map(|v| v.as_vec3()).collect(), d.iter().map(|v| v.as_vec3()).collect());
        let mut g = Vec::new();
        rotation_minimizing_f32(&xs, &ds, None, true, &mut g);
        let gap32 = (g[0].normal - g[g.len() - 1].normal).length();
        assert!(gap32 < 1e-5, "loop {k} ({} samples): f32 gap {gap32:e}", x.len());
        assert!(g.iter().all(|f| ortho_error(f) <= 1e-6), "loop {k}: f32 frames not orthonormal");
        worst = (worst.0.max(gap), worst.1.max(gap32));
    }
    eprintln!("closed loops: f64 gap {:.1e}, f32 {:.1e}", worst.0, worst.1);
}

fn lanes_against_one<const L: usize>(seed: u64) {
    let mut r = Rng::new(seed);
    let n = 29;
    for round in 0..24 {
        let mut pos: Vec<Vec<Vec4>> = Vec::new();
        let mut der: Vec<Vec<Vec4>> = Vec::new();
        for l in 0..L {
            let scale = 10f64.powf(r.range(-3.0, 3.0));
            let s = hostile(&mut r, (round + l) % 6, scale, 0.0);
            let mut p: Vec<Vec4> = (0..n).map(|j| s.position(j as f64 / (n - 1) as f64).as_vec4()).collect();
            let mut d: Vec<Vec4> = (0..n).map(|j| s.velocity(j as f64 / (n - 1) as f64).as_vec4()).collect();
            // One hostile value per lane at a random sample (some lanes none).
            let k = r.below(n);
            match (round * 7 + l) % 12 {
                0 => d[k] = Vec4::splat(f32::NAN),
                1 => d[k].x = f32::INFINITY,
                2 => d[k] = Vec4::ZERO,
                3 => d[k] *= 1e-22,
                4 => d[k] = Vec4::new(1e20, -3e19, 2e19, 0.0),
                5 => p[k] = p[k.saturating_sub(1)],
                6 => p[k] = Vec4::new(1e20, 1e20, -1e20, 0.0),
                7 => {
                    for q in p.iter_mut().chain(d.iter_mut()) {
                        q.w = f32::NAN;
                    }
                }
                8 => {
                    for q in d.iter_mut() {
                        *q = Vec4::ZERO;
                    }
                }
                9 => d[k] = -Vec4::ZERO,
                10 => p[k].y = f32::NAN,
                _ => {}
            }
            pos.push(p);
            der.push(d);
        }
        let normals: [Option<Vec3>; L] = std::array::from_fn(|l| match (round + l) % 5 {
            0 => None,
            1 => Some(Vec3::new(0.3, -1.0, 0.2)),
            2 => Some(der[l][0].truncate() * 2.0),
            3 => Some(Vec3::ZERO),
            _ => Some(Vec3::new(1e-30, 0.0, 1e-30)),
        });
        let alone = common::framed_in_lanes_as_alone(&pos, &der, normals, round);
        for (l, one) in alone.iter().enumerate() {
            // Defined everywhere: a zero or non-finite derivative, coincident
            // samples, a zero or tiny first normal, w ignored: orthonormal
            // (a derivative of 10⁻²² of the curve's scale may fall below
            // f32's normal squares, docs: finite only).
            let case = (round * 7 + l) % 12;
            if ![4, 6, 10].contains(&case) {
                for (k, f) in one.iter().enumerate() {
                    let e = ortho_error(f);
                    assert!(if case == 3 { !e.is_nan() } else { e <= 1e-6 }, "case {case}, round {round}, lane {l}, sample {k}: {f:?} off by {e:e}");
                }
            }
        }
    }
}

#[test]
fn hostile_lanes_have_the_bits_of_one_at_a_time() {
    lanes_against_one::<LANES>(1);
    lanes_against_one::<WIDE_LANES>(2);
}

/// docs/math.md#frames: the f32 frames' normals stay within twice the
/// accumulated error of the tangents and of the chords' directions (plus
/// each step's own rounding), here on near-cusps, loops and zero tangents
/// at every scale and offset, wherever no step turns the tangent by more
/// than 150°. Measured: the tangents' errors alone do not bound it on
/// curves far from the origin or sampled finer than their f32 positions
/// resolve (16 000 times over, the chords' directions lost to rounding);
/// with the chords', 0.82 of the bound up to 150°, 3.9 up to 170°, 289
/// up to 179.9° and any beyond (a tangent turned around between two
/// samples leaves the rotation between them ill-conditioned).
#[test]
fn f32_normals_follow_the_f64_ones_on_hostile_curves() {
    const F32_STEP: f64 = 8.0 / (1u64 << 24) as f64;
    let mut r = Rng::new(0xd21);
    const BINS: [f64; 6] = [30.0, 90.0, 150.0, 170.0, 178.0, 179.9];
    let mut worst = [0.0f64; 7];
    for k in 0..2000 {
        let scale = 10f64.powf(r.range(-15.0, 15.0));
        let off = if k % 2 == 0 { 0.0 } else { scale * 10f64.powf(r.range(0.0, 3.0)) };
        let s = hostile(&mut r, k % 5, scale, off);
        let n = [2usize, 5, 17, 64, 300][k % 5];
        let x: Vec<DVec3> = (0..=n).map(|j| s.position(j as f64 / n as f64).truncate()).collect();
        let d: Vec<DVec3> = (0..=n).map(|j| s.velocity(j as f64 / n as f64).truncate()).collect();
        let mut f64s = Vec::new();
        rotation_minimizing(&x, &d, None, false, &mut f64s);
        let (p, v): (Vec<Vec3>, Vec<Vec3>) = (x.iter().map(|q| q.as_vec3()).collect(), d.iter().map(|q| q.as_vec3()).collect());
        let mut f32s = Vec::new();
        // The same first normal (the default may pick another axis on a tie).
        rotation_minimizing_f32(&p, &v, Some(f64s[0].normal.as_vec3()), false, &mut f32s);
        let (mut tangent_errors, mut chord_errors) = (0.0, 0.0);
        let mut turn = 0.0f64;
        for (j, (a, b)) in f32s.iter().zip(&f64s).enumerate() {
            if j > 0 {
                turn = turn.max(f64s[j - 1].tangent.dot(b.tangent).clamp(-1.0, 1.0).acos().to_degrees());
            }
            tangent_errors += (a.tangent.as_dvec3() - b.tangent).length();
            if j > 0 {
                // The step's chord direction, as rounded to f32 positions.
                let (c32, c64) = ((p[j] - p[j - 1]).as_dvec3(), x[j] - x[j - 1]);
                if c32 != DVec3::ZERO && c64 != DVec3::ZERO {
                    chord_errors += (c32.normalize() - c64.normalize()).length();
                } else if c32 != c64 {
                    // A step below the positions' rounding: no direction left.
                    chord_errors += 1.0;
                }
            }
            let drift = (a.normal.as_dvec3() - b.normal).length();
            let bound = 2.0 * (tangent_errors + chord_errors) + F32_STEP * (j + 1) as f64;
            assert!(turn > 150.0 || drift <= bound, "segment {k} {s:?}, sample {j} of {n} (turns of {turn:.1}°): normal drift {drift:e} > {bound:e}");
            let bin = BINS.iter().position(|&b| turn <= b).unwrap_or(BINS.len());
            worst[bin] = worst[bin].max(drift / bound);
        }
    }
    eprintln!("f32 against f64 on hostile curves: normal drift / bound by the largest turn of a step up to {BINS:?} and beyond: {worst:.3?}");
}

/// A given first normal nearly along the first tangent, just past the
/// `256 ε` floor below which the default is taken: the first frame is
/// orthonormal too, in f32 and f64.
#[test]
fn a_first_normal_nearly_along_the_tangent_gives_an_orthonormal_first_frame() {
    let mut r = Rng::new(0x1a);
    let (mut worst32, mut worst64) = (0.0f32, 0.0f64);
    for k in 0..2000 {
        let d = r.point(3, 1.0).truncate().normalize();
        let perp = d.any_orthonormal_vector();
        let x: Vec<DVec3> = (0..4).map(|j| d * j as f64).collect();
        let v = vec![d; 4];
        // From below the f32 floor (2⁻²³·256 ≈ 3·10⁻⁵) to well above.
        let delta = 10f64.powf(r.range(-6.0, -2.0)) * if k % 2 == 0 { 1.0 } else { -1.0 };
        let scale = 10f64.powf(r.range(-3.0, 3.0));
        let given = (d + perp * delta) * scale;
        let mut f = Vec::new();
        rotation_minimizing_f32(&x.iter().map(|q| q.as_vec3()).collect::<Vec<_>>(), &v.iter().map(|q| q.as_vec3()).collect::<Vec<_>>(), Some(given.as_vec3()), false, &mut f);
        let e = f.iter().map(ortho_error).fold(0.0f32, f32::max);
        assert!(e <= 1e-6, "f32: given {given:?} (off the tangent by {delta:e}): frames off orthonormal by {e:e}: {:?}", f[0]);
        worst32 = worst32.max(e);
        let mut g = Vec::new();
        rotation_minimizing(&x, &v, Some(given), false, &mut g);
        for fr in &g {
            let e = [fr.tangent.length() - 1.0, fr.normal.length() - 1.0, fr.tangent.dot(fr.normal), (fr.tangent.cross(fr.normal) - fr.binormal).length()].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(e <= 1e-12, "f64: given {given:?}: frame off orthonormal by {e:e}");
            worst64 = worst64.max(e);
        }
    }
    eprintln!("first normals near the tangent: orthonormal to {worst32:.1e} (f32), {worst64:.1e} (f64)");
}

/// docs/math.md#frames: f32 frames of curves beyond about 1.8·10¹⁹ (whose
/// squares overflow) stay defined and orthonormal, and a closed one meets
/// itself where no square overflows (10¹⁸ and more).
#[test]
fn huge_closed_curves_stay_defined_in_f32() {
    let mut r = Rng::new(0xb16);
    let mut worst = (0.0f32, 0.0f32, 0.0f32);
    for k in 0..300 {
        let scale = 10f64.powf(r.range(18.0, 36.0));
        let (a, b) = (r.point(3, scale), r.point(3, scale));
        let (ta, tb) = (r.point(3, scale * 2.0), r.point(3, scale * 2.0));
        let segs = [Segment::hermite(a, b, ta, tb), Segment::hermite(b, a, tb, ta)];
        let per = [1usize, 3, 16][k % 3];
        let (mut x, mut d) = (Vec::new(), Vec::new());
        for s in &segs {
            for j in 0..per {
                let t = j as f64 / per as f64;
                x.push(s.position(t).truncate().as_vec3());
                d.push(s.velocity(t).truncate().as_vec3());
            }
        }
        x.push(x[0]);
        d.push(d[0]);
        for closed in [false, true] {
            let mut g = Vec::new();
            rotation_minimizing_f32(&x, &d, None, closed, &mut g);
            let e = g.iter().map(ortho_error).fold(0.0f32, |m, e| if e.is_nan() { f32::NAN } else { m.max(e) });
            assert!(e <= 1e-6, "scale {scale:e}, {} samples, closed {closed}: off orthonormal by {e:e}", x.len());
            worst.0 = worst.0.max(e);
            // Where a derivative's or a chord's square overflows, the
            // frames no longer turn with the curve (docs): its last tangent
            // need not be its first, and the twist about it cannot close.
            let squares = d.iter().all(|v| v.length_squared().is_finite()) && x.windows(2).all(|w| (w[1] - w[0]).length_squared().is_finite());
            if closed {
                let gap = (g[0].normal - g[g.len() - 1].normal).length();
                assert!(!squares || gap < 1e-5, "scale {scale:e}, {} samples: gap {gap:e}", x.len());
                if squares {
                    worst.1 = worst.1.max(gap);
                } else {
                    worst.2 = worst.2.max(gap);
                }
            }
        }
    }
    eprintln!("huge curves in f32: orthonormal to {:.1e}, closed gap {:.1e} (where squares overflow: {:.2})", worst.0, worst.1, worst.2);
}

/// `rotation_minimizing_runs` (groups of LANES curves and the rest one at
/// a time) on curves of 1 to 29 samples with hostile values: the bits of
/// one curve at a time.
#[test]
fn hostile_runs_have_the_bits_of_one_at_a_time() {
    let mut r = Rng::new(0x7a);
    for len in [1usize, 2, 3, 5, 29] {
        for curves in [1usize, LANES - 1, LANES, LANES + 1, 2 * LANES + 3] {
            let (mut p, mut d) = (Vec::new(), Vec::new());
            for c in 0..curves {
                let scale = 10f64.powf(r.range(-3.0, 3.0));
                let s = hostile(&mut r, c % 5, scale, 0.0);
                for j in 0..len {
                    let t = j as f64 / (len.max(2) - 1) as f64;
                    let (mut q, mut v) = (s.position(t).as_vec4(), s.velocity(t).as_vec4());
                    match r.below(8) {
                        0 => v = Vec4::splat(f32::NAN),
                        1 => v = Vec4::ZERO,
                        2 => q.w = f32::NAN,
                        3 => v.y = f32::INFINITY,
                        _ => {}
                    }
                    p.push(q);
                    d.push(v);
                }
            }
            let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
            let mut runs = vec![zero; p.len()];
            splajn::frames::rotation_minimizing_runs(&p, &d, len, &mut runs);
            for c in 0..curves {
                let x: Vec<Vec3> = p[c * len..(c + 1) * len].iter().map(|v| v.truncate()).collect();
                let v: Vec<Vec3> = d[c * len..(c + 1) * len].iter().map(|v| v.truncate()).collect();
                let mut one = Vec::new();
                rotation_minimizing_f32(&x, &v, None, false, &mut one);
                let bits = |f: &Frame<Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array().map(f32::to_bits));
                for k in 0..len {
                    assert_eq!(bits(&runs[c * len + k]), bits(&one[k]), "len {len}, {curves} curves: curve {c} sample {k}");
                }
            }
        }
    }
}
