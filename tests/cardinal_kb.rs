//! The invariants of docs/math.md#cardinal-splines (cardinal, Catmull–Rom) and #kochanek-bartels-splines (Kochanek–Bartels).

mod common;

use common::{scale_of, Rng};
use glam::DVec4;
use splajn::{CardinalEnds, Curve, Points, SplineError, Tcb, TcbParams, Vector};

/// f64 round-off of a handful of operations per coordinate, relative to the
/// largest coordinate (no system is solved here).
const ROUND_OFF: f64 = 1e-12;

fn close(a: DVec4, b: DVec4, scale: f64) -> bool {
    (a - b).abs().max_element() <= ROUND_OFF * scale
}

fn all_ends(r: &mut Rng, dim: usize) -> Vec<CardinalEnds> {
    vec![
        CardinalEnds::Open,
        CardinalEnds::Duplicate,
        CardinalEnds::Clamped { start: Vector { value: r.point(dim, 1.0), dim }, end: Vector { value: r.point(dim, 1.0), dim } },
        CardinalEnds::Bessel,
        CardinalEnds::Relaxed,
        CardinalEnds::Closed,
    ]
}

/// The points a curve with these ends interpolates, in order.
fn interpolated(v: &[DVec4], ends: &CardinalEnds) -> Vec<DVec4> {
    match ends {
        CardinalEnds::Open => v[1..v.len() - 1].to_vec(),
        CardinalEnds::Closed => v.iter().chain(std::iter::once(&v[0])).copied().collect(),
        _ => v.to_vec(),
    }
}

#[test]
fn cardinal_interpolates_is_c1_and_has_the_spec_segment_count() {
    let mut rng = Rng::new(10);
    for tension in [-0.5, 0.0, 0.3, 0.9] {
        for n in 4..=8 {
            let pts = rng.points(n, 3, 4.0);
            let scale = scale_of(pts.as_slice()) * 100.0;
            for ends in all_ends(&mut rng, 3) {
                let c = Curve::cardinal(&pts, tension, ends).unwrap();
                let expect = match ends {
                    CardinalEnds::Open => n - 3,
                    CardinalEnds::Closed => n,
                    _ => n - 1,
                };
                assert_eq!(c.segment_count(), expect, "{ends:?}");
                for (i, p) in interpolated(pts.as_slice(), &ends).iter().enumerate() {
                    assert!(close(c.position(i as f64).unwrap(), *p, scale), "{ends:?} point {i}");
                }
                for w in c.segments().windows(2) {
                    assert!(close(w[0].velocity(1.0), w[1].velocity(0.0), scale), "C1 {ends:?}");
                }
            }
        }
    }
}

#[test]
fn cardinal_tangents_second_derivatives_and_midpoint_match_spec() {
    let mut rng = Rng::new(11);
    let v: Vec<DVec4> = (0..6).map(|_| rng.point(2, 3.0)).collect();
    let pts = Points::from_dvec4(2, v.clone()).unwrap();
    for tension in [0.0, 0.4, -1.0] {
        let s = (1.0 - tension) / 2.0;
        let c = Curve::cardinal(&pts, tension, CardinalEnds::Open).unwrap();
        for (k, seg) in c.segments().iter().enumerate() {
            let i = k + 1; // open ends: segment k starts at V_{k+1}
            assert!(close(seg.velocity(0.0), (v[i + 1] - v[i - 1]) * s, 10.0));
            assert!(close(seg.velocity(1.0), (v[i + 2] - v[i]) * s, 10.0));
            let (si, ti) = ((v[i] + v[i + 1]) / 2.0, (v[i - 1] + v[i + 2]) / 2.0);
            assert!(close(seg.position(0.5), si + (si - ti) * (s / 4.0), 10.0), "midpoint");
            let end2 = v[i - 1] * (-2.0 * s) + v[i] * (2.0 * (3.0 - 2.0 * s)) + v[i + 1] * (2.0 * (s - 3.0)) + v[i + 2] * (4.0 * s);
            assert!(close(seg.acceleration(1.0), end2, 10.0), "c_i''(1)");
            if i + 3 < v.len() {
                let start2 = v[i] * (4.0 * s) + v[i + 1] * (2.0 * (s - 3.0)) + v[i + 2] * (2.0 * (3.0 - 2.0 * s)) - v[i + 3] * (2.0 * s);
                assert!(close(c.segments()[k + 1].acceleration(0.0), start2, 10.0), "c_(i+1)''(0)");
            }
        }
    }
}

#[test]
fn cardinal_is_not_c2_in_general() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 4.0], [6.0, 0.0]]).unwrap();
    let c = Curve::catmull_rom(&pts, CardinalEnds::Open).unwrap();
    let (a, b) = (c.segments()[0], c.segments()[1]);
    assert!((a.acceleration(1.0) - b.acceleration(0.0)).length() > 0.1);
}

#[test]
fn cardinal_with_s_zero_draws_straight_chords() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 4.0]]).unwrap();
    let c = Curve::cardinal(&pts, 1.0, CardinalEnds::Duplicate).unwrap();
    let v = pts.as_slice();
    for i in 0..3 {
        for j in 0..=10 {
            let t = j as f64 / 10.0;
            let p = c.position(i as f64 + t).unwrap();
            let (a, b) = (v[i], v[i + 1]);
            let cross = (b - a).x * (p - a).y - (b - a).y * (p - a).x;
            assert!(cross.abs() < 1e-12, "segment {i} t = {t}");
        }
    }
}

#[test]
fn phantom_ends_give_their_tangent_or_zero_curvature() {
    let mut rng = Rng::new(12);
    for tension in [0.0, 0.5, -0.5] {
        let pts = rng.points(5, 2, 3.0);
        let v = pts.as_slice();
        let (q0, qn) = (rng.point(2, 1.0), rng.point(2, 1.0));
        let ends = CardinalEnds::Clamped { start: Vector { value: q0, dim: 2 }, end: Vector { value: qn, dim: 2 } };
        let c = Curve::cardinal(&pts, tension, ends).unwrap();
        assert!(close(c.velocity(0.0).unwrap(), q0, 100.0));
        assert!(close(c.velocity(4.0).unwrap(), qn, 100.0));
        let c = Curve::cardinal(&pts, tension, CardinalEnds::Relaxed).unwrap();
        assert!(close(c.acceleration(0.0).unwrap(), DVec4::ZERO, 100.0));
        assert!(close(c.acceleration(4.0).unwrap(), DVec4::ZERO, 100.0));
        let c = Curve::cardinal(&pts, tension, CardinalEnds::Bessel).unwrap();
        assert!(close(c.velocity(0.0).unwrap(), (v[0] * -3.0 + v[1] * 4.0 - v[2]) / 2.0, 100.0));
        assert!(close(c.velocity(4.0).unwrap(), (v[2] - v[3] * 4.0 + v[4] * 3.0) / 2.0, 100.0));
    }
}

#[test]
fn phantom_ends_with_s_zero_are_an_error() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap();
    for ends in [CardinalEnds::Relaxed, CardinalEnds::Bessel, CardinalEnds::Clamped { start: [1.0, 0.0].into(), end: [1.0, 0.0].into() }] {
        let e = Curve::cardinal(&pts, 1.0, ends).unwrap_err();
        assert!(matches!(e, SplineError::ZeroScale { s, .. } if s == 0.0), "{e}");
    }
    assert!(matches!(Curve::cardinal(&pts, 1.5, CardinalEnds::Duplicate), Err(SplineError::NegativeScale { .. })));
}

#[test]
fn closed_cardinal_is_c1_across_the_seam() {
    let mut rng = Rng::new(13);
    for n in 2..=6 {
        let pts = rng.points(n, 3, 2.0);
        let c = Curve::cardinal(&pts, 0.2, CardinalEnds::Closed).unwrap();
        let (a, b) = (c.segments()[0], c.segments()[n - 1]);
        assert!(close(a.position(0.0), b.position(1.0), 100.0));
        assert!(close(a.velocity(0.0), b.velocity(1.0), 100.0));
    }
}

#[test]
fn too_few_points_name_the_count_needed() {
    let three = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap();
    assert_eq!(
        Curve::catmull_rom(&three, CardinalEnds::Open).unwrap_err(),
        SplineError::TooFewPoints { what: "a Catmull–Rom spline with these ends", expected: 4, given: 3 }
    );
    assert_eq!(
        Curve::cardinal(&three, 0.5, CardinalEnds::Open).unwrap_err(),
        SplineError::TooFewPoints { what: "a cardinal spline with these ends", expected: 4, given: 3 }
    );
    // A closed curve has no ends to blame.
    let one = Points::new(&[[0.0, 0.0]]).unwrap();
    assert_eq!(Curve::catmull_rom(&one, CardinalEnds::Closed).unwrap_err(), SplineError::TooFewPoints { what: "a closed Catmull–Rom spline", expected: 2, given: 1 });
    assert_eq!(Curve::cardinal(&one, 0.5, CardinalEnds::Closed).unwrap_err(), SplineError::TooFewPoints { what: "a closed cardinal spline", expected: 2, given: 1 });
    let tcb = TcbParams::Uniform(Tcb::new(0.0, 0.0, 0.0));
    assert_eq!(Curve::kochanek_bartels(&one, &tcb, CardinalEnds::Closed).unwrap_err(), SplineError::TooFewPoints { what: "a closed Kochanek–Bartels spline", expected: 2, given: 1 });
    assert_eq!(Curve::kochanek_bartels(&one, &tcb, CardinalEnds::Duplicate).unwrap_err(), SplineError::TooFewPoints { what: "a Kochanek–Bartels spline with these ends", expected: 2, given: 1 });
}

fn same_curve(a: &Curve, b: &Curve, scale: f64) {
    assert_eq!(a.segment_count(), b.segment_count());
    for j in 0..=a.segment_count() * 8 {
        let u = j as f64 / 8.0;
        assert!(close(a.position(u).unwrap(), b.position(u).unwrap(), scale), "u = {u}");
        assert!(close(a.velocity(u).unwrap(), b.velocity(u).unwrap(), scale), "u = {u}");
    }
}

#[test]
fn kochanek_bartels_with_zero_tcb_is_catmull_rom_for_every_end() {
    let mut rng = Rng::new(14);
    let pts = rng.points(6, 3, 3.0);
    for ends in all_ends(&mut rng, 3) {
        let kb = Curve::kochanek_bartels(&pts, &TcbParams::Uniform(Tcb::CATMULL_ROM), ends).unwrap();
        let cr = Curve::catmull_rom(&pts, ends).unwrap();
        same_curve(&kb, &cr, 100.0);
    }
}

#[test]
fn kochanek_bartels_with_zero_bias_and_continuity_is_the_cardinal_spline() {
    let mut rng = Rng::new(15);
    let pts = rng.points(6, 2, 3.0);
    for tension in [-0.7, 0.3, 0.8] {
        let kb = Curve::kochanek_bartels(&pts, &TcbParams::Uniform(Tcb::new(tension, 0.0, 0.0)), CardinalEnds::Duplicate).unwrap();
        same_curve(&kb, &Curve::cardinal(&pts, tension, CardinalEnds::Duplicate).unwrap(), 100.0);
    }
}

#[test]
fn kochanek_bartels_tangents_match_spec_with_per_point_triples() {
    let mut rng = Rng::new(16);
    let v: Vec<DVec4> = (0..5).map(|_| rng.point(3, 2.0)).collect();
    let pts = Points::from_dvec4(3, v.clone()).unwrap();
    let tcb: Vec<Tcb> = (0..5).map(|_| Tcb::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0))).collect();
    let c = Curve::kochanek_bartels(&pts, &TcbParams::PerPoint(tcb.clone()), CardinalEnds::Open).unwrap();
    for (k, seg) in c.segments().iter().enumerate() {
        let i = k + 1;
        let (t, b, cc) = (tcb[i].tension, tcb[i].bias, tcb[i].continuity);
        let out = ((v[i] - v[i - 1]) * ((1.0 + b) * (1.0 - cc)) + (v[i + 1] - v[i]) * ((1.0 - b) * (1.0 + cc))) * ((1.0 - t) / 2.0);
        let (t, b, cc) = (tcb[i + 1].tension, tcb[i + 1].bias, tcb[i + 1].continuity);
        let inc = ((v[i + 1] - v[i]) * ((1.0 + b) * (1.0 + cc)) + (v[i + 2] - v[i + 1]) * ((1.0 - b) * (1.0 - cc))) * ((1.0 - t) / 2.0);
        assert!(close(seg.velocity(0.0), out, 10.0), "outgoing at V_{i}");
        assert!(close(seg.velocity(1.0), inc, 10.0), "incoming at V_{}", i + 1);
    }
}

#[test]
fn kochanek_bartels_continuity_breaks_the_tangent_at_joints() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 4.0]]).unwrap();
    let c = Curve::kochanek_bartels(&pts, &TcbParams::Uniform(Tcb::new(0.0, 0.0, 0.8)), CardinalEnds::Duplicate).unwrap();
    let (a, b) = (c.segments()[0], c.segments()[1]);
    assert!((a.velocity(1.0) - b.velocity(0.0)).length() > 0.1);
    assert!(close(a.position(1.0), b.position(0.0), 10.0));
}

#[test]
fn kochanek_bartels_clamped_and_relaxed_ends() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 4.0]]).unwrap();
    let p = TcbParams::Uniform(Tcb::new(0.2, 0.3, -0.4));
    let c = Curve::kochanek_bartels(&pts, &p, CardinalEnds::Clamped { start: [1.0, -1.0].into(), end: [0.0, 2.0].into() }).unwrap();
    assert!(close(c.velocity(0.0).unwrap(), DVec4::new(1.0, -1.0, 0.0, 0.0), 10.0));
    assert!(close(c.velocity(3.0).unwrap(), DVec4::new(0.0, 2.0, 0.0, 0.0), 10.0));
    let c = Curve::kochanek_bartels(&pts, &p, CardinalEnds::Relaxed).unwrap();
    assert!(close(c.acceleration(0.0).unwrap(), DVec4::ZERO, 10.0));
    assert!(close(c.acceleration(3.0).unwrap(), DVec4::ZERO, 10.0));
}

#[test]
fn kochanek_bartels_rejects_a_wrong_number_of_triples() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap();
    let e = Curve::kochanek_bartels(&pts, &TcbParams::PerPoint(vec![Tcb::CATMULL_ROM; 2]), CardinalEnds::Duplicate).unwrap_err();
    assert_eq!(e, SplineError::ParameterCount { what: "the per-point TCB parameters", expected: 3, given: 2 });
}

/// Per-end ends: each end of `PerEnd { start, end }` is that end of the
/// both-ends form. The first segment is the first of the form of `start`,
/// the last the last of the form of `end`, the ones between are the same
/// for every form; for cardinal (uniform and centripetal) and
/// Kochanek–Bartels.
#[test]
fn per_end_ends_take_each_end_from_its_both_ends_form() {
    use splajn::cardinal::End;
    use splajn::Parametrization;
    let mut rng = Rng::new(31);
    let pts = rng.points(7, 3, 4.0);
    let scale = scale_of(pts.as_slice()) * 100.0;
    let (q0, q1) = (Vector { value: rng.point(3, 1.0), dim: 3 }, Vector { value: rng.point(3, 1.0), dim: 3 });
    // Each end with the both-ends form it comes from.
    let forms = [
        (End::Open, CardinalEnds::Open),
        (End::Duplicate, CardinalEnds::Duplicate),
        (End::Reflected, CardinalEnds::Reflected),
        (End::Relaxed, CardinalEnds::Relaxed),
        (End::Bessel, CardinalEnds::Bessel),
        (End::Clamped(q0), CardinalEnds::Clamped { start: q0, end: q0 }),
    ];
    let tcb = TcbParams::Uniform(Tcb::new(0.2, -0.3, 0.4));
    type Build<'a> = Box<dyn Fn(CardinalEnds) -> Result<Curve, SplineError> + 'a>;
    let builders: [(&str, Build<'_>); 3] = [
        ("cardinal", Box::new(|e| Curve::cardinal(&pts, 0.3, e))),
        ("centripetal", Box::new(|e| Curve::cardinal_with(&pts, 0.3, e, Parametrization::CENTRIPETAL))),
        ("kochanek-bartels", Box::new(|e| Curve::kochanek_bartels(&pts, &tcb, e))),
    ];
    for (name, build) in &builders {
        for (a, form_a) in forms {
            for (b, form_b) in forms {
                let form_b = match form_b {
                    CardinalEnds::Clamped { .. } => CardinalEnds::Clamped { start: q1, end: q1 },
                    f => f,
                };
                let b = if b == End::Clamped(q0) { End::Clamped(q1) } else { b };
                let per_end = CardinalEnds::PerEnd { start: a, end: b };
                let got = match build(per_end) {
                    Ok(c) => c,
                    // Centripetal refuses duplicated ends, in either place.
                    Err(SplineError::NonUniformEnds { .. }) if *name == "centripetal" && (a == End::Duplicate || b == End::Duplicate) => continue,
                    Err(e) => panic!("{name} {per_end:?}: {e}"),
                };
                let (sa, sb) = (build(form_a).unwrap(), build(form_b).unwrap());
                assert_eq!(got.segment_count(), per_end.segment_count(7), "{name} {per_end:?}");
                let same = |x: &splajn::Segment, y: &splajn::Segment| [0.0, 0.4, 1.0].iter().all(|&t| close(x.position(t), y.position(t), scale) && close(x.velocity(t), y.velocity(t), scale));
                let g = got.segments();
                assert!(same(&g[0], &sa.segments()[0]), "{name} {per_end:?}: first segment");
                assert!(same(g.last().unwrap(), sb.segments().last().unwrap()), "{name} {per_end:?}: last segment");
                // The inner segments: those of the uniform middle, shifted by an open start.
                let shift = usize::from(a != End::Open);
                let reference = build(CardinalEnds::Open).unwrap();
                for (i, gi) in g.iter().enumerate().take(g.len() - 1).skip(1) {
                    assert!(same(gi, &reference.segments()[i - shift]), "{name} {per_end:?}: segment {i}");
                }
            }
        }
    }
}

/// The JSON form `"ends": {"start": END, "end": END}`, and clear errors for
/// its mistakes.
#[test]
fn json_per_end_ends() {
    use splajn::cardinal::End;
    use splajn::io::spec;
    let curve = |ends: &str| {
        let text = format!(r#"{{"curves": [{{"kind": "kochanek-bartels", "samples_per_segment": 3, "ends": {ends}, "points": [[0, 0], [1, 2], [3, 2.5], [4, 0], [5, 1]]}}]}}"#);
        spec::parse(&text)
    };
    let c = curve(r#"{"start": "open", "end": {"clamped": [1, -1]}}"#).unwrap().curves.remove(0);
    let spline = c.spec(0).unwrap().spline;
    let want = CardinalEnds::PerEnd { start: End::Open, end: End::Clamped(Vector::from_slice(&[1.0, -1.0]).unwrap()) };
    assert!(matches!(spline, splajn::Spline::KochanekBartels { ends, .. } if ends == want), "{spline:?}");
    // The open start skips the first point: .hair attributes start at point 1.
    assert_eq!(c.point_offset(), (1, false));
    assert_eq!(c.build(0).unwrap().segment_count(), 3);
    let e = curve(r#"{"start": "open"}"#).unwrap_err().to_string();
    assert!(e.contains("per-end \"ends\": missing field `end`"), "{e}");
    let e = curve(r#"{"start": "open", "end": "loose"}"#).unwrap_err().to_string();
    assert!(e.contains("unknown variant `loose`"), "{e}");
    let e = curve(r#"{"start": "open", "end": "relaxed", "middle": "open"}"#).unwrap_err().to_string();
    assert!(e.contains("unknown field `middle`"), "{e}");
    let e = curve(r#""loose""#).unwrap_err().to_string();
    assert!(e.contains("unknown variant `loose`, expected one of `open`"), "{e}");
}
