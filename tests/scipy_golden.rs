//! Golden comparison with SciPy's `CubicSpline` (integer knots), from the
//! fixture that `tests/fixtures/make_scipy_golden.py` writes.

use glam::DVec4;
use serde::Deserialize;
use splajn::{Curve, EndCondition, GlobalEnds, Points, Vector};

/// Two independent f64 implementations of the same O(k) solve agree to a
/// few hundred ulps of the data's scale (the fixture's values are ≤ 10).
const AGREEMENT: f64 = 1e-12;

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    bc: String,
    points: Vec<Vec<f64>>,
    u: Vec<f64>,
    q0: Vec<f64>,
    qk: Vec<f64>,
    position: Vec<Vec<f64>>,
    velocity: Vec<Vec<f64>>,
}

fn row(v: &[f64]) -> DVec4 {
    DVec4::new(v[0], v[1], v[2], 0.0)
}

#[test]
fn global_spline_matches_scipy_cubic_spline() {
    let text = include_str!("fixtures/scipy_cubic_spline.json");
    let fx: Fixture = serde_json::from_str(text).unwrap();
    assert_eq!(fx.cases.len(), 12);
    for case in &fx.cases {
        let pts = Points::from_rows(&case.points).unwrap();
        let ends = match case.bc.as_str() {
            "natural" => GlobalEnds::NATURAL,
            "not-a-knot" => GlobalEnds::both(EndCondition::NotAKnot),
            "clamped" => GlobalEnds::Ends {
                start: EndCondition::Clamped(Vector::from_slice(&case.q0).unwrap()),
                end: EndCondition::Clamped(Vector::from_slice(&case.qk).unwrap()),
            },
            "periodic" => GlobalEnds::Cyclic,
            other => panic!("unknown bc {other}"),
        };
        let c = Curve::global(&pts, ends).unwrap();
        let mut worst: f64 = 0.0;
        for (i, &u) in case.u.iter().enumerate() {
            let dp = (c.position(u).unwrap() - row(&case.position[i])).abs().max_element();
            let dv = (c.velocity(u).unwrap() - row(&case.velocity[i])).abs().max_element();
            worst = worst.max(dp).max(dv);
        }
        assert!(worst <= AGREEMENT, "{} with {} points: worst difference {worst:e}", case.bc, case.points.len());
    }
}
