//! Golden comparison with SciPy's `CubicSpline(x = knots)`: the global C²
//! spline on non-uniform knots (docs/math.md#non-uniform-global-spline),
//! every end condition SciPy has, from tests/fixtures/scipy_knots.json
//! (made by tests/fixtures/make_scipy_knots.py).

use glam::DVec4;
use splajn::{Curve, EndCondition, GlobalEnds, Knots, Points, Sampling, Vector};

mod scratch;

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

/// The command's `--derivatives` are in the curve's own parameter: on
/// knots, `splajn eval --precision f64` gives SciPy's positions and
/// derivatives themselves, for every case of the fixture that JSON can say.
#[test]
fn command_derivatives_on_knots_are_scipys() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/scipy_knots.json")).unwrap();
    let fixture: serde_json::Value = serde_json::from_str(&text).unwrap();
    let n = fixture["samples_per_segment"].as_u64().unwrap();
    let dir = scratch::dir("knots");
    let mut checked = 0;
    for (k, case) in fixture["cases"].as_array().unwrap().iter().enumerate() {
        let ends = match case["bc"].as_str().unwrap() {
            "natural" => serde_json::json!({}),
            "not-a-knot" => serde_json::json!({"start": "not-a-knot", "end": "not-a-knot"}),
            "clamped" => serde_json::json!({"start": {"clamped": case["q0"]}, "end": {"clamped": case["qk"]}}),
            "second" => serde_json::json!({"start": {"second": case["m0"]}, "end": {"second": case["mk"]}}),
            "clamped-second" => serde_json::json!({"start": {"clamped": case["q0"]}, "end": {"second": case["mk"]}}),
            _ => serde_json::json!({"periodic": "cyclic"}),
        };
        let mut curve = serde_json::json!({"kind": "hermite", "samples_per_segment": n, "knots": case["knots"], "points": case["points"]});
        curve.as_object_mut().unwrap().extend(ends.as_object().unwrap().clone());
        let input = dir.join(format!("case{k}.json"));
        std::fs::write(&input, serde_json::json!({"curves": [curve]}).to_string()).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_splajn"))
            .args(["eval", input.to_str().unwrap(), "-q", "--precision", "f64", "--derivatives", "--format", "json"])
            .env("XDG_RUNTIME_DIR", "/tmp")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let scale = ["position", "velocity"].iter().flat_map(|key| case[*key].as_array().unwrap().iter().flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap().abs()))).fold(1.0, f64::max);
        for (key, want) in [("positions", "position"), ("derivatives", "velocity")] {
            let g = got["curves"][0][key].as_array().unwrap();
            let w = case[want].as_array().unwrap();
            assert_eq!(g.len(), w.len());
            for (s, (a, b)) in g.iter().zip(w).enumerate() {
                for d in 0..3 {
                    let (a, b) = (a[d].as_f64().unwrap(), b[d].as_f64().unwrap());
                    assert!((a - b).abs() <= F64_TOLERANCE * scale, "case {k} ({}) {key} sample {s}: {a} vs {b}", case["bc"]);
                }
            }
        }
        checked += 1;
    }
    assert_eq!(checked, 28);
}

/// Knots whose difference overflows say so (they are increasing).
#[test]
fn knots_too_far_apart_say_so() {
    let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]).unwrap();
    let e = Curve::global_on(&p, GlobalEnds::NATURAL, &Knots::Values(vec![-1e308, 1e308, 1.5e308])).unwrap_err();
    assert!(e.to_string().contains("knot 1 = 1e308 is so far above knot 0 = -1e308 that their difference overflows"), "{e}");
}

/// A parameter on the given last knot lies on the curve: its knots are the
/// given ones, not their spans summed again (0.2 + (0.9 − 0.2) is
/// 0.8999999999999999, and `{"at": [0.9]}` was refused; found by review).
#[test]
fn sampling_at_the_given_knots_is_on_the_curve() {
    let dir = scratch::dir("knots-at");
    // (Spans of 1e-6 beside one of 1e6 make tangents of 1e12 on the last
    // segment, whose end is then within f32's, or f64's, round-off of
    // that size only: its count is checked, not its point.)
    for (knots, exact) in [("[0, 0.2, 0.9]", true), ("[0, 1e-6, 2e-6, 1e6]", false), ("[0.1, 0.7, 1.3, 2.9]", true)] {
        let values: Vec<f64> = serde_json::from_str(knots).unwrap();
        let points: Vec<[f64; 2]> = (0..values.len()).map(|i| [i as f64, (i % 2) as f64]).collect();
        let curve = serde_json::json!({"kind": "hermite", "knots": values, "points": points, "sampling": {"at": values}});
        let input = dir.join("at.json");
        std::fs::write(&input, serde_json::json!({"curves": [curve]}).to_string()).unwrap();
        for precision in ["f32", "f64"] {
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_splajn"))
                .args(["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "--precision", precision, "--format", "json"])
                .env("XDG_RUNTIME_DIR", "/tmp")
                .output()
                .unwrap();
            assert!(out.status.success(), "{knots} {precision}: {}", String::from_utf8_lossy(&out.stderr));
            let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let positions = got["curves"][0]["positions"].as_array().unwrap();
            assert_eq!(positions.len(), values.len(), "{knots} {precision}");
            // Each knot's sample is its point.
            for (p, want) in positions.iter().zip(&points).filter(|_| exact) {
                let p: Vec<f64> = serde_json::from_value(p.clone()).unwrap();
                assert!((p[0] - want[0]).abs() < 1e-6 && (p[1] - want[1]).abs() < 1e-6, "{knots} {precision}: {p:?} vs {want:?}");
            }
        }
        // The u column at the segments' ends is the given knots exactly:
        // the last one was the first knot plus the spans, 0.8999999999999999
        // for 0.9 (found by review).
        let curve = serde_json::json!({"kind": "hermite", "knots": values, "points": points, "samples_per_segment": 2});
        std::fs::write(&input, serde_json::json!({"curves": [curve]}).to_string()).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_splajn")).args(["eval", input.to_str().unwrap(), "-q"]).env("XDG_RUNTIME_DIR", "/tmp").output().unwrap();
        assert!(out.status.success());
        let csv = String::from_utf8(out.stdout).unwrap();
        let ends: Vec<f64> = csv.lines().skip(1).filter(|l| matches!(l.split(',').nth(2), Some("0" | "1"))).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
        assert_eq!(ends, values, "{knots}: {csv}");
    }
}

/// Clustered but distinct knots make tiny, well-conditioned rows: the
/// solve judges a pivot against its row's size, not against an absolute
/// 10⁻¹². Points on a line at their knots have every derivative 1; knots
/// 10⁻¹⁴ apart were refused as "singular" (found by review). (Not-a-knot
/// beside a span 10⁻¹² of the others stays refused: its first row's
/// pivot is then that small against the row, and Thomas' algorithm does
/// not pivot.)
#[test]
fn clustered_knots_are_solved() {
    for (knots, ends) in [
        (vec![0.0, 1e-14, 2e-14, 1.0], GlobalEnds::NATURAL),
        (vec![0.0, 1e-13, 2e-13, 3e-13, 1.0], GlobalEnds::Ends { start: EndCondition::NotAKnot, end: EndCondition::Natural }),
    ] {
        let points: Vec<[f64; 2]> = knots.iter().map(|&u| [u, 2.0 * u]).collect();
        let c = Curve::global_on(&Points::new(&points).unwrap(), ends, &Knots::Values(knots.clone())).unwrap();
        for (i, s) in c.segments().iter().enumerate() {
            let span = knots[i + 1] - knots[i];
            for t in [0.0, 0.5, 1.0] {
                let d = s.velocity(t) / span;
                assert!((d.x - 1.0).abs() < 1e-9 && (d.y - 2.0).abs() < 1e-9, "{knots:?} {ends:?}: segment {i} t {t}: d/du {d}");
            }
        }
    }
}

/// Derivatives in `u` on spans of 10⁻²³ (second derivatives near 10³⁴,
/// which f32 holds) are finite: each is divided by the span once per
/// order, not by the span's square, which f32 cannot hold (they were NaN
/// and infinite; found by review). The first derivatives are the same
/// curve's on knots 0, 1, 2, 3, times 10²³ / 10¹² (its points' scale).
#[test]
fn derivatives_on_tiny_spans_are_finite() {
    let dir = scratch::dir("knots-tiny");
    let points = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]];
    let run = |scale: f64, span: f64, precision: &str| -> Vec<Vec<f64>> {
        let p: Vec<[f64; 2]> = points.iter().map(|q| [q[0] * scale, q[1] * scale]).collect();
        let curve = serde_json::json!({"kind": "hermite", "knots": [0.0, span, 2.0 * span, 3.0 * span], "points": p, "samples_per_segment": 3});
        let input = dir.join("tiny.json");
        std::fs::write(&input, serde_json::json!({"curves": [curve]}).to_string()).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_splajn"))
            .args(["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "--precision", precision, "--derivatives", "2", "-o", "-"])
            .env("XDG_RUNTIME_DIR", "/tmp")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap().lines().skip(1).map(|l| l.split(',').skip(4).map(|x| x.parse().unwrap()).collect()).collect()
    };
    for precision in ["f32", "f64"] {
        let reference = run(1.0, 1.0, precision);
        let tiny = run(1e-12, 1e-23, precision);
        for (row, (a, b)) in tiny.iter().zip(&reference).enumerate() {
            assert!(a.iter().all(|x| x.is_finite()), "{precision} sample {row}: {a:?}");
            for axis in [2, 3] {
                let want = b[axis] * 1e11;
                assert!((a[axis] - want).abs() <= 1e-5 * 1e11 * 3.0, "{precision} sample {row}: d/du {} vs {want}", a[axis]);
            }
        }
    }
}
