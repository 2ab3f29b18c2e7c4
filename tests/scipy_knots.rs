//! Golden comparison with SciPy's `CubicSpline(x = knots)`: the global C²
//! spline on non-uniform knots (docs/math.md#non-uniform-global-spline),
//! every end condition SciPy has, from tests/fixtures/scipy_knots.json
//! (made by tests/fixtures/make_scipy_knots.py).

use glam::DVec4;
use splajn::{Curve, EndCondition, GlobalEnds, Knots, Points, Sampling, Vector};

/// Both sides solve the same tridiagonal system in f64 and evaluate the
/// same cubics; they differ in the order of operations and in SciPy's
/// evaluation at `u` rounded once more, a few ulp of the values (and of
/// the derivatives times the knots' scale).
const F64_TOLERANCE: f64 = 1e-12;

fn vector(v: &serde_json::Value) -> Vector {
    let x: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
    Vector::from_slice(&x).unwrap()
}

#[test]
fn global_spline_on_knots_matches_scipy_cubic_spline() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/scipy_knots.json")).unwrap();
    let fixture: serde_json::Value = serde_json::from_str(&text).unwrap();
    let n = fixture["samples_per_segment"].as_u64().unwrap() as u32;
    let cases = fixture["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 28);
    let mut periodic = 0;
    for case in cases {
        let rows: Vec<Vec<f64>> = serde_json::from_value(case["points"].clone()).unwrap();
        let x: Vec<f64> = serde_json::from_value(case["knots"].clone()).unwrap();
        let bc = case["bc"].as_str().unwrap();
        let points = Points::from_rows(&rows).unwrap();
        let mut curves = Vec::new();
        let knots = Knots::Values(x.clone());
        let ends = |start, end| GlobalEnds::Ends { start, end };
        match bc {
            "natural" => curves.push(Curve::global_on(&points, GlobalEnds::NATURAL, &knots).unwrap()),
            "not-a-knot" => curves.push(Curve::global_on(&points, GlobalEnds::both(EndCondition::NotAKnot), &knots).unwrap()),
            "clamped" => curves.push(Curve::global_on(&points, ends(EndCondition::Clamped(vector(&case["q0"])), EndCondition::Clamped(vector(&case["qk"]))), &knots).unwrap()),
            "second" => curves.push(Curve::global_on(&points, ends(EndCondition::Second(vector(&case["m0"])), EndCondition::Second(vector(&case["mk"]))), &knots).unwrap()),
            "clamped-second" => curves.push(Curve::global_on(&points, ends(EndCondition::Clamped(vector(&case["q0"])), EndCondition::Second(vector(&case["mk"]))), &knots).unwrap()),
            "periodic" => {
                periodic += 1;
                // SciPy's periodic data repeat the first point: cyclic on all
                // of them, or closed on all but the last.
                curves.push(Curve::global_on(&points, GlobalEnds::Cyclic, &knots).unwrap());
                let open = Points::from_rows(&rows[..rows.len() - 1]).unwrap();
                curves.push(Curve::global_on(&open, GlobalEnds::Closed, &knots).unwrap());
            }
            other => panic!("unknown case {other}"),
        }
        let want_p: Vec<Vec<f64>> = serde_json::from_value(case["position"].clone()).unwrap();
        let want_v: Vec<Vec<f64>> = serde_json::from_value(case["velocity"].clone()).unwrap();
        let scale = want_p.iter().chain(&want_v).flatten().fold(1.0f64, |m, v| m.max(v.abs()));
        for curve in curves {
            let (pos, vel) = curve.sample(Sampling::uniform(n).unwrap()).unwrap();
            assert_eq!(pos.len(), want_p.len(), "{bc}");
            for (s, ((p, v), (wp, wv))) in pos.iter().zip(&vel).zip(want_p.iter().zip(&want_v)).enumerate() {
                // The derivative in t of segment i is Δ_i times the one in u.
                let i = (s / n as usize).min(x.len() - 2);
                let du = x[i + 1] - x[i];
                let v: DVec4 = *v / du;
                for d in 0..3 {
                    assert!((p[d] - wp[d]).abs() <= F64_TOLERANCE * scale, "{bc}, {} knots, sample {s}: position {p} vs {wp:?}", x.len());
                    assert!((v[d] - wv[d]).abs() <= F64_TOLERANCE * scale, "{bc}, {} knots, sample {s}: velocity {v} vs {wv:?}", x.len());
                }
            }
        }
    }
    assert!(periodic >= 3);
}

/// Integer knots are the uniform spline, for every end condition.
#[test]
fn integer_knots_give_the_uniform_spline() {
    let p = Points::new(&[[0.0, 0.0, 1.0], [1.0, 2.0, 0.0], [3.0, 1.0, -1.0], [4.0, 3.0, 2.0], [6.0, 0.0, 0.0], [7.0, 1.0, 1.0]]).unwrap();
    let v = |x: f64, y: f64, z: f64| Vector::from_slice(&[x, y, z]).unwrap();
    let conds = [
        EndCondition::Natural,
        EndCondition::NotAKnot,
        EndCondition::Quadratic,
        EndCondition::Bessel,
        EndCondition::Clamped(v(1.0, -1.0, 0.5)),
        EndCondition::Second(v(0.5, 2.0, -1.0)),
        EndCondition::Third(v(-1.0, 0.0, 3.0)),
    ];
    let mut all: Vec<GlobalEnds> = conds.iter().flat_map(|&a| conds.iter().map(move |&b| GlobalEnds::Ends { start: a, end: b })).collect();
    all.extend([GlobalEnds::Cyclic, GlobalEnds::Acyclic, GlobalEnds::Closed]);
    for ends in all {
        let uniform = Curve::global(&p, ends).unwrap();
        let count = uniform.segment_count() + 1;
        // Integer knots shifted and scaled: the same curve, with derivatives in u scaled.
        for (offset, step) in [(0.0, 1.0), (-7.0, 1.0)] {
            let knots = Knots::Values((0..count).map(|i| offset + step * i as f64).collect());
            let on = Curve::global_on(&p, ends, &knots).unwrap();
            for (a, b) in uniform.segments().iter().zip(on.segments()) {
                for t in [0.0, 0.25, 0.7, 1.0] {
                    assert!(a.position(t).abs_diff_eq(b.position(t), 1e-12), "{ends:?}");
                    assert!(a.velocity(t).abs_diff_eq(b.velocity(t), 1e-11), "{ends:?}");
                }
            }
        }
    }
}

#[test]
fn bad_knots_are_clear_errors() {
    let p = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap();
    let e = Curve::global_on(&p, GlobalEnds::NATURAL, &Knots::Values(vec![0.0, 1.0])).unwrap_err();
    assert!(e.to_string().contains("2 knots were given, but the curve has 3 segment ends"), "{e}");
    let e = Curve::global_on(&p, GlobalEnds::NATURAL, &Knots::Values(vec![0.0, 1.0, 1.0])).unwrap_err();
    assert!(e.to_string().contains("knot 2 is 1, not above knot 1 = 1"), "{e}");
    let e = Curve::global_on(&p, GlobalEnds::Closed, &Knots::Values(vec![0.0, 1.0, 2.0])).unwrap_err();
    assert!(e.to_string().contains("3 knots were given, but the curve has 4 segment ends"), "{e}");
    let e = Curve::global_on(&p, GlobalEnds::NATURAL, &Knots::Values(vec![0.0, f64::NAN, 2.0])).unwrap_err();
    assert!(e.to_string().contains("knots must be finite and strictly increasing"), "{e}");
}

/// The JSON contract: `"knots"` or `"parametrization"` for hermite, not both,
/// and `"knots"` for nothing else.
#[test]
fn json_hermite_takes_knots_or_a_parametrization() {
    use splajn::io::spec;
    use splajn::Parametrization;
    let curve = |extra: &str| {
        let text = format!(r#"{{"curves": [{{"kind": "hermite", "samples_per_segment": 4, "points": [[0, 0], [1, 2], [3, 2.5], [4, 0]]{extra}}}]}}"#);
        spec::parse(&text).unwrap().curves.remove(0)
    };
    let p = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 2.5], [4.0, 0.0]]).unwrap();
    let clamped = GlobalEnds::Ends { start: EndCondition::Clamped(Vector::from_slice(&[1.0, 0.0]).unwrap()), end: EndCondition::NotAKnot };
    let knots = Knots::Values(vec![0.0, 0.3, 2.0, 2.2]);
    assert_eq!(curve(r#", "knots": [0, 0.3, 2, 2.2], "start": {"clamped": [1, 0]}, "end": "not-a-knot""#).build(0).unwrap(), Curve::global_on(&p, clamped, &knots).unwrap());
    let chordal = Curve::global_on(&p, GlobalEnds::NATURAL, &Knots::Spacing(Parametrization::CHORDAL)).unwrap();
    assert_eq!(curve(r#", "parametrization": "chordal""#).build(0).unwrap(), chordal);
    assert_eq!(curve(r#", "parametrization": "uniform""#).build(0).unwrap(), Curve::global(&p, GlobalEnds::NATURAL).unwrap());
    let e = curve(r#", "parametrization": "chordal", "knots": [0, 1, 2, 3]"#).spec(0).unwrap_err();
    assert!(e.to_string().contains("\"knots\" and \"parametrization\" exclude each other"), "{e}");
    let e = curve(r#", "knots": [0, 1, 2]"#).build(0).unwrap_err();
    assert!(e.to_string().contains("curve 0: 3 knots were given, but the curve has 4 segment ends"), "{e}");
    let cr = r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "knots": [0, 1, 2], "points": [[0, 0], [1, 2], [3, 2.5]]}]}"#;
    let e = spec::parse(cr).unwrap().curves[0].spec(0).unwrap_err();
    assert!(e.to_string().contains("\"knots\" does not apply to kind \"catmull-rom\""), "{e}");
}
