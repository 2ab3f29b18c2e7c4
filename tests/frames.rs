//! Rotation-minimising frames (`splajn::frames`): orthonormal, rotation
//! minimising against an independent double-reflection implementation in
//! f64, closed curves meeting themselves, and degenerate input defined.

mod common;

use common::Rng;
use glam::{DVec3, Vec3, Vec4};
use splajn::frames::{rotation_minimizing, rotation_minimizing_f32, Frame};
use splajn::table::SegmentTable;
use splajn::{cpu, CardinalEnds, Curve, GlobalEnds, Points, Sampling};

/// The textbook double reflection (Wang et al. 2008, Table 1), straight
/// from the paper: no degenerate cases, no re-normalisation.
fn paper(x: &[DVec3], t: &[DVec3], r0: DVec3) -> Vec<DVec3> {
    let mut r = vec![r0];
    for i in 0..x.len() - 1 {
        let v1 = x[i + 1] - x[i];
        let c1 = v1.dot(v1);
        let r_l = r[i] - (2.0 / c1) * v1.dot(r[i]) * v1;
        let t_l = t[i] - (2.0 / c1) * v1.dot(t[i]) * v1;
        let v2 = t[i + 1] - t_l;
        let c2 = v2.dot(v2);
        r.push(r_l - (2.0 / c2) * v2.dot(r_l) * v2);
    }
    r
}

fn curves(r: &mut Rng, closed: bool) -> Vec<Curve> {
    (0..12)
        .map(|i| {
            let p = r.points(5 + i % 4, 3, 1.0);
            match (closed, i % 2) {
                (true, 0) => Curve::catmull_rom(&p, CardinalEnds::Closed).unwrap(),
                (true, _) => Curve::global(&p, GlobalEnds::Closed).unwrap(),
                (false, 0) => Curve::catmull_rom(&p, CardinalEnds::Duplicate).unwrap(),
                (false, _) => Curve::global(&p, GlobalEnds::NATURAL).unwrap(),
            }
        })
        .collect()
}

fn xyz(v: glam::DVec4) -> DVec3 {
    v.truncate()
}

/// f64 samples of `c`: positions and derivatives.
fn samples(c: &Curve, n: u32) -> (Vec<DVec3>, Vec<DVec3>) {
    let (p, v) = c.sample(Sampling::uniform(n).unwrap()).unwrap();
    (p.into_iter().map(xyz).collect(), v.into_iter().map(xyz).collect())
}

#[test]
fn the_f64_frames_are_the_papers_double_reflection() {
    let mut r = Rng::new(1);
    let mut worst = 0.0f64;
    for c in curves(&mut r, false) {
        let (x, d) = samples(&c, 16);
        let mut frames = Vec::new();
        rotation_minimizing(&x, &d, None, false, &mut frames);
        let t: Vec<DVec3> = d.iter().map(|v| v.normalize()).collect();
        let want = paper(&x, &t, frames[0].normal);
        for (f, w) in frames.iter().zip(&want) {
            worst = worst.max((f.normal - *w).length());
        }
    }
    eprintln!("f64 against the paper: worst normal difference {worst:.1e}");
    assert!(worst < 1e-12, "{worst}");
}

/// The f32 frames from the evaluators' f32 samples: orthonormal to 1e-6,
/// and close to the f64 reference's. The f32 samples' tangents are off by
/// their rounding (largest where the curve is slow); each step's
/// reflections carry the frame's error on, and add the step's tangent
/// error at most twice (once through the chord, once through the tangent).
/// So the normal's drift stays within twice the sum of the tangent errors
/// so far, plus the rounding of the step itself (`F32_STEP`).
#[test]
fn the_f32_frames_are_orthonormal_and_follow_the_reference() {
    const F32_STEP: f64 = 8.0 / (1u64 << 24) as f64;
    let mut r = Rng::new(2);
    let (mut worst_ortho, mut worst) = (0.0f32, 0.0f64);
    for c in curves(&mut r, false) {
        let table = SegmentTable::new(std::slice::from_ref(&c), Sampling::uniform(16).unwrap()).unwrap();
        let (mut p, mut v) = (vec![Vec4::ZERO; table.samples], vec![Vec4::ZERO; table.samples]);
        cpu::evaluate(&table, &mut p, Some(&mut v)).unwrap();
        let (p, v): (Vec<Vec3>, Vec<Vec3>) = (p.iter().map(|q| q.truncate()).collect(), v.iter().map(|q| q.truncate()).collect());
        let mut f32s = Vec::new();
        rotation_minimizing_f32(&p, &v, None, false, &mut f32s);
        let (x, d) = samples(&c, 16);
        let mut f64s = Vec::new();
        rotation_minimizing(&x, &d, None, false, &mut f64s);
        let mut tangent_errors = 0.0;
        for (k, (a, b)) in f32s.iter().zip(&f64s).enumerate() {
            let Frame { tangent: t, normal: n, binormal: s } = *a;
            let e = [t.length() - 1.0, n.length() - 1.0, s.length() - 1.0, t.dot(n), t.dot(s), n.dot(s)].map(f32::abs);
            worst_ortho = e.iter().fold(worst_ortho, |m, &x| m.max(x));
            tangent_errors += (t.as_dvec3() - b.tangent).length();
            let drift = (n.as_dvec3() - b.normal).length();
            let bound = 2.0 * tangent_errors + F32_STEP * (k + 1) as f64;
            assert!(drift <= bound, "sample {k}: normal drift {drift:e} > {bound:e}");
            worst = worst.max(drift / bound);
        }
    }
    eprintln!("f32: orthonormal to {worst_ortho:.1e}, normal drift at most {worst:.2} of its bound");
    assert!(worst_ortho <= 1e-6, "{worst_ortho}");
}

/// The twist between consecutive frames: the angle between `N_{i+1}` and
/// `N_i` carried to `T_{i+1}` by the smallest rotation.
/// Returns the total twist along the curve and the worst turn of the
/// tangent in a step.
fn worst_twist(frames: &[(DVec3, DVec3)]) -> (f64, f64) {
    frames
        .windows(2)
        .map(|w| {
            let ((t0, n0), (t1, n1)) = (w[0], w[1]);
            let axis = t0.cross(t1);
            let turn = axis.length().atan2(t0.dot(t1));
            let carried = if axis.length() > 1e-15 {
                let k = axis.normalize();
                n0 * turn.cos() + k.cross(n0) * turn.sin() + k * k.dot(n0) * (1.0 - turn.cos())
            } else {
                n0
            };
            let twist = if n0 == DVec3::ZERO || n1 == DVec3::ZERO { 0.0 } else { carried.cross(n1).dot(t1).atan2(carried.dot(n1)).abs() };
            (twist, turn)
        })
        .fold((0.0, 0.0), |(a, b), (twist, turn)| (a + twist, b.max(turn)))
}

/// Rotation minimising: measured against the smallest rotation between
/// consecutive tangents, the twist per step vanishes as the cube of the
/// step, so the total along the curve as its square (at 4× the samples,
/// 16× less; at least 8× asserted), while a frame that twists at a rate of
/// its own, Frenet's, keeps its total (at most 2× less asserted), so the
/// check can fail.
#[test]
fn the_frames_are_rotation_minimising_and_frenet_is_not() {
    let mut r = Rng::new(3);
    let worst = |c: &Curve, per: u32, frenet: bool| -> f64 {
        let (x, d) = samples(c, per);
        let frames: Vec<(DVec3, DVec3)> = if frenet {
            let seg = c.segments();
            (0..x.len())
                .map(|k| {
                    let k32 = k as u32;
                    let (i, t) = if k + 1 == x.len() { (seg.len() - 1, 1.0) } else { ((k32 / per) as usize, f64::from(k32 % per) / f64::from(per)) };
                    let tan = xyz(seg[i].velocity(t)).normalize();
                    let a = xyz(seg[i].acceleration(t));
                    // No curvature, no Frenet normal: such steps count no twist.
                    (tan, (a - tan * a.dot(tan)).try_normalize().unwrap_or(DVec3::ZERO))
                })
                .collect()
        } else {
            let mut f = Vec::new();
            rotation_minimizing(&x, &d, None, false, &mut f);
            f.iter().map(|f| (f.tangent, f.normal)).collect()
        };
        worst_twist(&frames).0
    };
    for c in curves(&mut r, false) {
        let (coarse, fine) = (worst(&c, 64, false), worst(&c, 256, false));
        assert!(fine < 1e-3 && coarse / fine > 8.0, "rotation-minimising: total twist {coarse:.2e} at 64 per segment, {fine:.2e} at 256");
        let (coarse, fine) = (worst(&c, 64, true), worst(&c, 256, true));
        assert!(coarse / fine < 2.0 && fine > 1e-2, "Frenet: total twist {coarse:.2e} at 64 per segment, {fine:.2e} at 256");
    }
}

#[test]
fn closed_curves_meet_themselves() {
    let mut r = Rng::new(4);
    let mut widest_gap = 0.0f64;
    for c in curves(&mut r, true) {
        let (x, d) = samples(&c, 24);
        assert!((x[0] - x[x.len() - 1]).length() < 1e-12);
        let mut f = Vec::new();
        rotation_minimizing(&x, &d, None, true, &mut f);
        let (a, b) = (f[0], f[f.len() - 1]);
        assert!((a.normal - b.normal).length() < 1e-9 && (a.binormal - b.binormal).length() < 1e-9, "{a:?} vs {b:?}");
        // Without spreading the twist, the frame does not meet itself.
        let mut open = Vec::new();
        rotation_minimizing(&x, &d, None, false, &mut open);
        widest_gap = widest_gap.max((open[0].normal - open[open.len() - 1].normal).length());
        // f32 too.
        let (p, v): (Vec<Vec3>, Vec<Vec3>) = (x.iter().map(|q| q.as_vec3()).collect(), d.iter().map(|q| q.as_vec3()).collect());
        let mut g = Vec::new();
        rotation_minimizing_f32(&p, &v, None, true, &mut g);
        assert!((g[0].normal - g[g.len() - 1].normal).length() < 1e-5);
    }
    assert!(widest_gap > 0.1, "the closing twist is not exercised: {widest_gap}");
}

#[test]
fn degenerate_input_gives_defined_frames() {
    // A straight line: a constant frame, the default normal.
    let p = Points::new(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]).unwrap();
    let c = Curve::catmull_rom(&p, CardinalEnds::Reflected).unwrap();
    let (x, d) = samples(&c, 8);
    let mut f = Vec::new();
    rotation_minimizing(&x, &d, None, false, &mut f);
    for g in &f {
        assert!((g.tangent - DVec3::X).length() < 1e-12 && (g.normal - DVec3::Y).length() < 1e-12 && (g.binormal - DVec3::Z).length() < 1e-12, "{g:?}");
    }
    // A given normal, made perpendicular to the tangent.
    f.clear();
    rotation_minimizing(&x, &d, Some(DVec3::new(1.0, 0.0, 1.0)), false, &mut f);
    assert!(f.iter().all(|g| (g.normal - DVec3::Z).length() < 1e-12));
    // Zero derivatives and coincident samples: no NaN anywhere.
    let x = vec![DVec3::ZERO, DVec3::ZERO, DVec3::X, DVec3::X, DVec3::new(1.0, 1.0, 0.0)];
    let d = vec![DVec3::ZERO, DVec3::X, DVec3::ZERO, DVec3::Y, DVec3::ZERO];
    for closed in [false, true] {
        f.clear();
        rotation_minimizing(&x, &d, Some(DVec3::X), closed, &mut f);
        assert_eq!(f.len(), 5);
        assert!(f.iter().all(|g| g.tangent.is_finite() && g.normal.is_finite() && g.binormal.is_finite()), "{f:?}");
        assert!(f.iter().all(|g| (g.normal.length() - 1.0).abs() < 1e-12 && g.normal.dot(g.tangent).abs() < 1e-12));
    }
    // All samples at one point with zero derivatives: the x axis.
    f.clear();
    rotation_minimizing(&[DVec3::ONE; 3], &[DVec3::ZERO; 3], None, false, &mut f);
    assert!(f.iter().all(|g| g.tangent == DVec3::X && g.normal.is_finite()));
    // A closed curve whose chords' squares overflow f32 (coordinates of
    // 10²⁰): its closing twist made every normal NaN; its chord length is
    // finite and so are the frames, and they still meet themselves.
    let ring: Vec<Vec3> = (0..=16).map(|k| 1e20 * Vec3::new((k as f32 * std::f32::consts::TAU / 16.0).cos(), (k as f32 * std::f32::consts::TAU / 16.0).sin(), 0.1 * (k % 2) as f32)).collect();
    let tangents: Vec<Vec3> = ring.iter().map(|p| Vec3::new(-p.y, p.x, 0.5e20)).collect();
    let mut g = Vec::new();
    rotation_minimizing_f32(&ring, &tangents, None, true, &mut g);
    assert!(g.iter().all(|h| h.tangent.is_finite() && h.normal.is_finite() && h.binormal.is_finite()), "{g:?}");
    assert!(g.iter().all(|h| (h.normal.length() - 1.0).abs() < 1e-5 && h.normal.dot(h.tangent).abs() < 1e-5));
    assert!((g[0].normal - g[16].normal).length() < 1e-4, "{:?} {:?}", g[0].normal, g[16].normal);
}

/// The running normal is carried from step to step as the reflections
/// leave it, without being made unit and perpendicular to the tangent
/// again (only each frame's normal is): reflections keep both up to
/// round-off, so over a million steps of a helix (a turn every 1000) it
/// stays unit and perpendicular to far better than 10⁻³, and the frames
/// stay orthonormal to 10⁻⁶. Each step's rounding is about 2⁻²⁴ and
/// random in sign, so a million add up to about 10⁻⁴ at worst; 10⁻³
/// leaves room for a systematic bias of a tenth of that.
#[test]
fn the_running_normal_does_not_drift_on_a_long_curve() {
    const STEPS: usize = 1_000_000;
    let helix = |i: usize| {
        let a = i as f32 * (std::f32::consts::TAU / 1000.0);
        let (s, c) = a.sin_cos();
        (Vec3::new(c, s, 0.3 * a), Vec3::new(-s, c, 0.3))
    };
    let mut walk = splajn::frames::WalkF32::start(helix(0).1.normalize(), None);
    let (mut worst_frame, mut worst_walk) = (0.0f32, 0.0f32);
    for i in 0..STEPS {
        let (x, d) = helix(i);
        let f = walk.step(x, d);
        let e = [f.normal.length() - 1.0, f.normal.dot(f.tangent), f.binormal.length() - 1.0].map(f32::abs);
        worst_frame = e.iter().fold(worst_frame, |m, &v| m.max(v));
        let w = [walk.normal.length() - 1.0, walk.normal.dot(f.tangent)].map(f32::abs);
        worst_walk = w.iter().fold(worst_walk, |m, &v| m.max(v));
    }
    eprintln!("{STEPS} steps: frames orthonormal to {worst_frame:.1e}, running normal within {worst_walk:.1e}");
    assert!(worst_frame <= 1e-6, "{worst_frame}");
    assert!(worst_walk <= 1e-3, "{worst_walk}");
}

/// Eight curves framed together (`rotation_minimizing_lanes`, what the
/// stream uses for runs of open curves of one length), and sixteen (as it
/// frames them with AVX-512), give the bits of each framed alone,
/// degenerate samples and given normals included.
#[test]
fn curves_framed_in_lanes_have_the_bits_of_one_at_a_time() {
    framed_in_lanes::<{ splajn::frames::LANES }>();
    framed_in_lanes::<{ splajn::frames::WIDE_LANES }>();
}

fn framed_in_lanes<const L: usize>() {
    let mut r = Rng::new(5);
    let n = 41;
    for round in 0..4 {
        let mut pos: Vec<Vec<Vec4>> = Vec::new();
        let mut der: Vec<Vec<Vec4>> = Vec::new();
        for l in 0..L {
            let c = Curve::catmull_rom(&r.points(6, 3, 1.0), CardinalEnds::Duplicate).unwrap();
            let table = SegmentTable::new(std::slice::from_ref(&c), Sampling::uniform(8).unwrap()).unwrap();
            let (mut p, mut d) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
            cpu::evaluate(&table, &mut p, Some(&mut d)).unwrap();
            match (round + l) % 4 {
                // Coincident samples and zero derivatives.
                1 => {
                    for k in 10..14 {
                        (p[k], d[k]) = (p[10], Vec4::ZERO);
                    }
                }
                // A straight line: no turn to reflect.
                2 => {
                    for k in 0..n {
                        (p[k], d[k]) = (Vec4::new(k as f32, 0.5 * k as f32, 0.0, 0.0), Vec4::new(1.0, 0.5, 0.0, 0.0));
                    }
                }
                _ => {}
            }
            pos.push(p);
            der.push(d);
        }
        let normals: [Option<Vec3>; L] = std::array::from_fn(|l| match (round + l) % 3 {
            0 => None,
            1 => Some(Vec3::new(0.3, -1.0, 0.2)),
            // Parallel to the first tangent: the default instead.
            _ => Some(der[l][0].truncate() * 2.0),
        });
        common::framed_in_lanes_as_alone(&pos, &der, normals, round);
    }
}

/// Curves back to back (`rotation_minimizing_runs`): whole groups in lanes
/// and the rest one at a time, each with the bits of one at a time.
#[test]
fn runs_of_curves_have_the_bits_of_one_at_a_time() {
    let curves = splajn::workload::hair(2 * splajn::frames::WIDE_LANES + 3, 7);
    let table = SegmentTable::new(&curves, Sampling::uniform(5).unwrap()).unwrap();
    let (mut p, mut d) = (vec![Vec4::ZERO; table.samples], vec![Vec4::ZERO; table.samples]);
    cpu::evaluate(&table, &mut p, Some(&mut d)).unwrap();
    let len = table.curves[0].samples;
    let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
    let mut runs = vec![zero; table.samples];
    splajn::frames::rotation_minimizing_runs(&p, &d, len, &mut runs);
    for (c, got) in runs.chunks(len).enumerate() {
        let x: Vec<Vec3> = p[c * len..(c + 1) * len].iter().map(|v| v.truncate()).collect();
        let v: Vec<Vec3> = d[c * len..(c + 1) * len].iter().map(|v| v.truncate()).collect();
        let mut one = Vec::new();
        rotation_minimizing_f32(&x, &v, None, false, &mut one);
        let bits = |f: &Frame<Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array().map(f32::to_bits));
        assert!(got.iter().zip(&one).all(|(a, b)| bits(a) == bits(b)), "curve {c}");
    }
}

/// A spec's first normal that is NaN or zero was replaced by the default
/// without a word, and so was one of 10³⁰⁰ along z, a valid direction
/// whose f32 conversion overflowed (the frames came out with N = +y).
#[test]
fn a_specs_first_normal_is_normalised_in_f64_and_refused_when_it_gives_no_direction() {
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::{Plan, Spline};
    // In the xy plane, heading along x: the default first normal is +y.
    let flat = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.5, 0.0, 3.0, 0.0, 0.0];
    let frames_of = |normal: Option<DVec3>| {
        let spec = Spec { normal, ..Spec::new(Spline::CATMULL_ROM, Plan::uniform(4).unwrap()) };
        let source = FlatCurves::new(&flat, 3, &[4], Specs::One(&spec)).unwrap();
        let batch = Batch::new(&source)?;
        let n = batch.layout().samples as usize;
        let (mut p, mut f) = (vec![Vec4::ZERO; n], vec![Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO }; n]);
        batch.evaluate_frames(&mut p, &mut f)?;
        Ok::<_, splajn::SplineError>(f[0].normal)
    };
    assert_eq!(frames_of(None).unwrap(), Vec3::Y);
    assert_eq!(frames_of(Some(DVec3::new(0.0, 0.0, 1e300))).unwrap(), Vec3::Z);
    assert_eq!(frames_of(Some(DVec3::new(0.0, 0.0, 1e-300))).unwrap(), Vec3::Z);
    assert_eq!(frames_of(Some(DVec3::new(f64::NAN, 0.0, 0.0))).unwrap_err().to_string(), "curve 0: the first normal is not finite: NaN");
    assert_eq!(frames_of(Some(DVec3::ZERO)).unwrap_err().to_string(), "curve 0: the first normal is zero in x, y and z, so it gives the frames no direction");
}

/// A first normal along the first tangent has no direction across it:
/// the default is taken, as docs/math.md#frames says. The projection left
/// round-off, made unit, so the first normal lay along the tangent itself
/// (binormal zero) and the frames after it were neither unit nor
/// perpendicular: `"normal": [1, 1, 0]` on a curve heading along x + y.
#[test]
fn a_first_normal_along_the_tangent_gives_the_default() {
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::{Plan, Spline};
    // Heading along x + y: the first derivative is (0.5, 0.5, 0).
    let flat = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 2.0, 0.0, 0.0];
    let frames_of = |normal: Option<DVec3>| {
        let spec = Spec { normal, ..Spec::new(Spline::CATMULL_ROM, Plan::uniform(2).unwrap()) };
        let source = FlatCurves::new(&flat, 3, &[3], Specs::One(&spec)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let n = batch.layout().samples as usize;
        let (mut p, mut f) = (vec![Vec4::ZERO; n], vec![Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO }; n]);
        batch.evaluate_frames(&mut p, &mut f).unwrap();
        f
    };
    let default = frames_of(None);
    for along in [DVec3::new(1.0, 1.0, 0.0), DVec3::new(-3.0, -3.0, 0.0)] {
        let f = frames_of(Some(along));
        assert_eq!(f, default, "normal {along}");
        for frame in &f {
            assert!((frame.binormal.length() - 1.0).abs() < 1e-5 && frame.normal.dot(frame.tangent).abs() < 1e-5, "{frame:?}");
        }
    }
    // The functions themselves, f32 and f64, one curve at a time.
    let t = Vec3::new(1.0, 1.0, 0.0).normalize();
    let (points, derivatives) = ([Vec3::ZERO, t], [t, t]);
    let mut out = Vec::new();
    rotation_minimizing_f32(&points, &derivatives, Some(Vec3::new(1.0, 1.0, 0.0)), false, &mut out);
    assert_eq!(out[0].normal, splajn::frames::default_normal_f32(t));
    let t = DVec3::new(1.0, 1.0, 0.0).normalize();
    let (points, derivatives) = ([DVec3::ZERO, t], [t, t]);
    let mut out = Vec::new();
    rotation_minimizing(&points, &derivatives, Some(DVec3::new(1.0, 1.0, 0.0)), false, &mut out);
    assert_eq!(out[0].normal, splajn::frames::default_normal(t));
    // A normal a little off the tangent is still taken, across it.
    let mut out = Vec::new();
    rotation_minimizing(&points, &derivatives, Some(DVec3::new(1.0 + 1e-3, 1.0 - 1e-3, 0.0)), false, &mut out);
    assert!((out[0].normal - DVec3::new(1.0, -1.0, 0.0).normalize()).length() < 1e-9, "{:?}", out[0].normal);
}
