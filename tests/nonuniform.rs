//! Non-uniform parametrization (docs/math.md#non-uniform-parametrization):
//! centripetal, chordal and uniform Catmull–Rom against three.js's
//! CatmullRomCurve3, the continuity it promises, and its refusals.

use glam::DVec4;
use splajn::io::spec;
use splajn::{CardinalEnds, Curve, Parametrization, Points, Sampling, SplineError};

/// three.js evaluates the same non-uniform Hermite form in f64 (JS
/// numbers): the two sides differ only in the order of f64 operations, a
/// few ulp of the curve's scale.
const F64_TOLERANCE: f64 = 1e-12;

fn points(rows: &[Vec<f64>]) -> Points {
    Points::from_rows(rows).unwrap()
}

#[test]
fn centripetal_chordal_and_uniform_catmull_rom_match_threejs() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/threejs_catmull_rom.json")).unwrap();
    let fixture: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = fixture["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 24);
    for case in cases {
        let rows: Vec<Vec<f64>> = serde_json::from_value(case["points"].clone()).unwrap();
        let want: Vec<Vec<f64>> = serde_json::from_value(case["samples"].clone()).unwrap();
        let closed = case["closed"].as_bool().unwrap();
        // three.js's open curves extrapolate their ends: reflected.
        let ends = if closed { CardinalEnds::Closed } else { CardinalEnds::Reflected };
        // three.js's tension τ scales the chord: τ = s = (1 − T)/2.
        let (tension, parametrization) = match case["type"].as_str().unwrap() {
            "centripetal" => (0.0, Parametrization::CENTRIPETAL),
            "chordal" => (0.0, Parametrization::CHORDAL),
            _ => (1.0 - 2.0 * case["tension"].as_f64().unwrap(), Parametrization::Uniform),
        };
        let curve = Curve::cardinal_with(&points(&rows), tension, ends, parametrization).unwrap();
        let (got, _) = curve.sample(Sampling::uniform(case["samples_per_segment"].as_u64().unwrap() as u32).unwrap()).unwrap();
        assert_eq!(got.len(), want.len(), "{case:?}");
        let scale = rows.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            for d in 0..3 {
                assert!((g[d] - w[d]).abs() <= F64_TOLERANCE * scale, "{} {} closed={closed} sample {k}: {g:?} vs {w:?}", case["name"], case["type"]);
            }
        }
    }
}

/// The derivative in `u` is continuous at every joint: segment `i`'s
/// tangents are `Δ_i` times it, so `p'(1)/Δ_i` of one segment is `p'(0)/Δ_{i+1}`
/// of the next.
#[test]
fn nonuniform_segments_are_c1_in_u() {
    let rows: Vec<Vec<f64>> = vec![vec![0.0, 0.0], vec![1.0, 0.1], vec![1.05, 1.3], vec![3.0, 1.0], vec![3.1, -2.0], vec![6.0, 0.0]];
    for alpha in [0.25, 0.5, 1.0] {
        for ends in [CardinalEnds::Reflected, CardinalEnds::Closed, CardinalEnds::Relaxed, CardinalEnds::Bessel] {
            let p = points(&rows);
            let c = Curve::cardinal_with(&p, 0.2, ends, Parametrization::Alpha(alpha)).unwrap();
            let v = p.as_slice();
            let delta = |i: usize| (v[(i + 1) % v.len()] - v[i]).length().powf(alpha);
            let s = c.segments();
            for i in 0..s.len() - 1 {
                let (a, b) = (s[i].velocity(1.0) / delta(i), s[i + 1].velocity(0.0) / delta(i + 1));
                assert!(a.abs_diff_eq(b, 1e-12 * a.abs().max_element().max(1.0)), "alpha {alpha} {ends:?} joint {i}: {a} vs {b}");
            }
        }
    }
}

/// Whether a 2-D polyline crosses itself (segments that are not neighbours).
fn self_intersects(p: &[DVec4]) -> bool {
    let cross = |o: DVec4, a: DVec4, b: DVec4| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    let crosses = |a: DVec4, b: DVec4, c: DVec4, d: DVec4| cross(a, b, c) * cross(a, b, d) < 0.0 && cross(c, d, a) * cross(c, d, b) < 0.0;
    (0..p.len() - 1).any(|i| (i + 2..p.len() - 1).any(|j| crosses(p[i], p[i + 1], p[j], p[j + 1])))
}

/// The reason to use centripetal spacing: on a short chord between two
/// long ones uniform Catmull–Rom can loop over itself within the segment,
/// centripetal never does (Yuksel, Schaefer and Keyser 2011), nor does
/// chordal here.
#[test]
fn centripetal_does_not_loop_where_uniform_does() {
    let rows: Vec<Vec<f64>> = vec![vec![-3.35, 2.84], vec![0.0, 0.0], vec![0.5, 0.0], vec![2.89, 3.01]];
    let middle = |param: Parametrization| {
        let c = Curve::cardinal_with(&points(&rows), 0.0, CardinalEnds::Reflected, param).unwrap();
        let s = c.segments()[1];
        (0..=400).map(|j| s.position(f64::from(j) / 400.0)).collect::<Vec<_>>()
    };
    assert!(self_intersects(&middle(Parametrization::Uniform)), "these points must make uniform Catmull–Rom loop");
    assert!(!self_intersects(&middle(Parametrization::CENTRIPETAL)));
    assert!(!self_intersects(&middle(Parametrization::CHORDAL)));
}

#[test]
fn nonuniform_refuses_coincident_points_duplicate_ends_and_bad_exponents() {
    let p = points(&[vec![0.0, 0.0], vec![1.0, 1.0], vec![1.0, 1.0], vec![2.0, 0.0]]);
    let e = Curve::cardinal_with(&p, 0.0, CardinalEnds::Reflected, Parametrization::CENTRIPETAL).unwrap_err();
    assert_eq!(e, SplineError::CoincidentPoints { point: 1, next: 2, alpha: 0.5 });
    assert!(e.to_string().contains("points 1 and 2 coincide"), "{e}");
    // Uniform spacing takes the same points.
    Curve::cardinal_with(&p, 0.0, CardinalEnds::Reflected, Parametrization::Uniform).unwrap();
    let q = points(&[vec![0.0, 0.0], vec![1.0, 1.0], vec![2.0, 0.0]]);
    let e = Curve::cardinal_with(&q, 0.0, CardinalEnds::Duplicate, Parametrization::CHORDAL).unwrap_err();
    assert!(matches!(e, SplineError::NonUniformEnds { ends: "duplicate" }), "{e}");
    let e = Curve::cardinal_with(&q, 0.0, CardinalEnds::Reflected, Parametrization::Alpha(1.5)).unwrap_err();
    assert!(e.to_string().contains("alpha = 1.5 must lie in [0, 1]"), "{e}");
    // A closed curve's closing chord counts too, and is named as points 3
    // and 0 (not a point 4 that is not there), for cardinal curves and on
    // the global spline's spaced knots.
    let r = points(&[vec![0.0, 0.0], vec![1.0, 1.0], vec![2.0, 0.0], vec![0.0, 0.0]]);
    let e = Curve::cardinal_with(&r, 0.0, CardinalEnds::Closed, Parametrization::CENTRIPETAL).unwrap_err();
    assert_eq!(e, SplineError::CoincidentPoints { point: 3, next: 0, alpha: 0.5 });
    assert!(e.to_string().contains("points 3 and 0 coincide"), "{e}");
    let e = Curve::global_on(&r, splajn::GlobalEnds::Closed, &splajn::Knots::Spacing(Parametrization::CHORDAL)).unwrap_err();
    assert_eq!(e, SplineError::CoincidentPoints { point: 3, next: 0, alpha: 1.0 });
}

/// The JSON contract: `"parametrization"` for catmull-rom and cardinal,
/// reflected ends by default under it, and clear refusals elsewhere.
#[test]
fn json_parametrization_defaults_to_reflected_ends_and_is_refused_where_it_does_not_apply() {
    let curve = |extra: &str| {
        let text = format!(r#"{{"curves": [{{"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0], [1, 2], [3, 2.5], [4, 0]]{extra}}}]}}"#);
        spec::parse(&text).unwrap().curves.remove(0)
    };
    let implicit = curve(r#", "parametrization": "centripetal""#).build(0).unwrap();
    let explicit = curve(r#", "parametrization": {"alpha": 0.5}, "ends": "reflected""#).build(0).unwrap();
    assert_eq!(implicit, explicit);
    let chordal = curve(r#", "parametrization": "chordal""#).build(0).unwrap();
    assert_ne!(chordal, implicit);
    assert_eq!(curve(r#", "parametrization": "uniform""#).build(0).unwrap(), curve("").build(0).unwrap());
    let e = curve(r#", "parametrization": "centripetal", "ends": "duplicate""#).build(0).unwrap_err();
    assert!(e.to_string().contains("curve 0: duplicate ends repeat the end points"), "{e}");

    let kb = r#"{"curves": [{"kind": "kochanek-bartels", "samples_per_segment": 4, "parametrization": "centripetal", "points": [[0, 0], [1, 2], [3, 2.5]]}]}"#;
    let e = spec::parse(kb).unwrap().curves[0].spec(0).unwrap_err();
    assert!(e.to_string().contains("kochanek-bartels has no standard non-uniform form"), "{e}");
    let local = r#"{"curves": [{"kind": "hermite-local", "samples_per_segment": 4, "r0": [1, 0], "r1": [0, 1], "parametrization": "chordal", "points": [[0, 0], [1, 2], [3, 2.5]]}]}"#;
    let e = spec::parse(local).unwrap().curves[0].spec(0).unwrap_err();
    assert!(e.to_string().contains("\"parametrization\" does not apply to kind \"hermite-local\""), "{e}");
    let bad = r#"{"curves": [{"kind": "cardinal", "samples_per_segment": 4, "parametrization": "zigzag", "points": [[0, 0], [1, 2], [3, 2.5]]}]}"#;
    assert!(spec::parse(bad).unwrap_err().to_string().contains("zigzag"));
}

/// Reflected ends are the uniform spline's too: the tangent at an end is
/// `s(V_1 − (2V_0 − V_1)) = 2s(V_1 − V_0)`, and the same under Δ = 1.
#[test]
fn reflected_ends_give_the_doubled_end_chord_tangent() {
    let p = points(&[vec![0.0, 0.0], vec![1.0, 2.0], vec![3.0, 2.5], vec![4.0, 0.0]]);
    let c = Curve::cardinal(&p, 0.4, CardinalEnds::Reflected).unwrap();
    let s = (1.0 - 0.4) / 2.0;
    let v = p.as_slice();
    assert!(c.segments()[0].velocity(0.0).abs_diff_eq((v[1] - v[0]) * 2.0 * s, 1e-14));
    assert!(c.segments()[2].velocity(1.0).abs_diff_eq((v[3] - v[2]) * 2.0 * s, 1e-14));
}

/// The Barry–Goldman pyramid (three levels of linear interpolation over
/// the knots), an independent construction of non-uniform Catmull–Rom:
/// every segment of `T = 0` with reflected ends (the phantom at the end
/// chord's spacing) passes through its points at the same `u`.
#[test]
fn nonuniform_catmull_rom_is_the_barry_goldman_pyramid() {
    let rows: Vec<Vec<f64>> = vec![vec![0.0, 0.0, 1.0], vec![1.0, 0.2, 0.0], vec![1.1, 1.5, 0.3], vec![4.0, 1.7, -0.5], vec![4.2, -0.3, 0.1], vec![7.0, 0.0, 1.0]];
    let lerp = |a: DVec4, b: DVec4, ta: f64, tb: f64, t: f64| a * ((tb - t) / (tb - ta)) + b * ((t - ta) / (tb - ta));
    for alpha in [0.25, 0.5, 1.0] {
        let p = points(&rows);
        let c = Curve::cardinal_with(&p, 0.0, CardinalEnds::Reflected, Parametrization::Alpha(alpha)).unwrap();
        let v = p.as_slice();
        let n = v.len() - 1;
        // The points with their phantoms, and the knots.
        let ext: Vec<DVec4> = std::iter::once(v[0] * 2.0 - v[1]).chain(v.iter().copied()).chain(std::iter::once(v[n] * 2.0 - v[n - 1])).collect();
        let mut knots = vec![0.0];
        for w in ext.windows(2) {
            knots.push(knots.last().unwrap() + (w[1] - w[0]).length().powf(alpha));
        }
        for (i, seg) in c.segments().iter().enumerate() {
            let (p, k) = (&ext[i..i + 4], &knots[i..i + 4]);
            for j in 0..=10 {
                let s = f64::from(j) / 10.0;
                let t = k[1] + s * (k[2] - k[1]);
                let a = [lerp(p[0], p[1], k[0], k[1], t), lerp(p[1], p[2], k[1], k[2], t), lerp(p[2], p[3], k[2], k[3], t)];
                let b = [lerp(a[0], a[1], k[0], k[2], t), lerp(a[1], a[2], k[1], k[3], t)];
                let want = lerp(b[0], b[1], k[1], k[2], t);
                assert!(seg.position(s).abs_diff_eq(want, F64_TOLERANCE * 10.0), "alpha {alpha} segment {i} s {s}: {} vs {want}", seg.position(s));
            }
        }
    }
}

/// The Bessel end under a non-uniform parametrization depends on the
/// points' differences alone: the same curve scaled to 10⁻¹⁶⁵ (its spacings'
/// products underflowed to NaN) or moved by 2³⁰ (weights on the points
/// themselves cancelled to 10⁻⁵ of the tangent) has the same end tangents,
/// scaled (found by review).
#[test]
fn bessel_ends_do_not_depend_on_scale_or_place() {
    let base = [[0.0, 0.0], [0.0009765625, 0.0009765625], [2.0, 1.0], [3.0, 0.0], [4.0, 1.0]];
    let tangents = |scale: f64, offset: f64, parametrization: Parametrization| {
        let p: Vec<Vec<f64>> = base.iter().map(|q| vec![q[0] * scale + offset, q[1] * scale + offset]).collect();
        let c = Curve::cardinal_with(&points(&p), 0.0, CardinalEnds::Bessel, parametrization).unwrap();
        let s = c.segments();
        [s[0].velocity(0.0) / scale, s[s.len() - 1].velocity(1.0) / scale]
    };
    for parametrization in [Parametrization::CHORDAL, Parametrization::CENTRIPETAL] {
        let unit = tangents(1.0, 0.0, parametrization);
        // (A segment's tangent in its own t scales with the points, whatever
        // the spacings do.)
        for (what, got) in [("1e-165", tangents(1e-165, 0.0, parametrization)), ("moved by 2^30", tangents(1.0, 1073741824.0, parametrization))] {
            for (g, want) in got.iter().zip(&unit) {
                assert!(g.is_finite() && (*g - want).abs().max_element() <= 1e-12 * want.abs().max_element(), "{parametrization:?} {what}: {g} vs {want}");
            }
        }
    }
}
