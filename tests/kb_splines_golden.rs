//! Golden comparison with the Python `splines` package's
//! `KochanekBartels` (uniform grid), from the fixture that
//! `tests/fixtures/make_kb_splines.py` writes.
//!
//! The package uses the paper's sign of continuity, the opposite of
//! splajn's (docs/math.md#continuity-sign-convention): its triple
//! `(T, C, B)` is splajn's `Tcb::new(T, B, −C)`. Its end conditions
//! `natural`, a pair of tangents, and `closed` are splajn's
//! `CardinalEnds::Relaxed`, `Clamped` and `Closed`; its grid `0, 1, 2, …`
//! is splajn's global parameter `u`, segment `⌊u⌋` at `t = u − ⌊u⌋` (the
//! last segment at `t = 1` for the last knot, on both sides).

use glam::DVec4;
use serde::Deserialize;
use splajn::{CardinalEnds, Curve, Points, Tcb, TcbParams, Vector};

/// Both sides are f64 evaluations of the same cubics, built from the same
/// handful of operations in different orders (the package through monomial
/// coefficients, splajn through `T · M · G`): they agree to a few ulps of
/// the points' scale (the fixture's coordinates are at most 5, its
/// velocities at most a few tens), so 1e-12 of the scale leaves room for
/// round-off and none for a change of formula.
const AGREEMENT: f64 = 1e-12;

/// With the continuity's sign not flipped, every case with `C ≠ 0` is
/// off by far more than this (checked below, so that the comparison can fail).
const SIGN_MATTERS: f64 = 1e-3;

#[derive(Deserialize)]
struct Fixture {
    splines: String,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    ends: String,
    points: Vec<Vec<f64>>,
    /// `(T, C, B)` triples, in the package's order and sign: one for all
    /// points, or one per interior point (per point for closed ends).
    tcb: Vec<[f64; 3]>,
    per_point: bool,
    start: Option<Vec<f64>>,
    end: Option<Vec<f64>>,
    segments: usize,
    u: Vec<f64>,
    position: Vec<Vec<f64>>,
    velocity: Vec<Vec<f64>>,
}

fn load() -> (String, Vec<Case>) {
    let fx: Fixture = serde_json::from_str(include_str!("fixtures/kb_splines.json")).unwrap();
    (fx.splines, fx.cases)
}

fn row(v: &[f64]) -> DVec4 {
    let mut p = DVec4::ZERO;
    for (i, x) in v.iter().enumerate() {
        p[i] = *x;
    }
    p
}

/// splajn's triple for the package's `(T, C, B)`; `flip` is the sign
/// convention (`true`: `c = −C`, the right mapping).
fn tcb(t: &[f64; 3], flip: bool) -> Tcb {
    let (tension, continuity, bias) = (t[0], t[1], t[2]);
    Tcb::new(tension, bias, if flip { -continuity } else { continuity })
}

/// The case's curve built by splajn.
fn build(case: &Case, flip: bool) -> Curve {
    let pts = Points::from_rows(&case.points).unwrap();
    let dim = pts.dim();
    let ends = match case.ends.as_str() {
        "natural" => CardinalEnds::Relaxed,
        "closed" => CardinalEnds::Closed,
        "clamped" => CardinalEnds::Clamped {
            start: Vector::from_slice(case.start.as_ref().unwrap()).unwrap(),
            end: Vector::from_slice(case.end.as_ref().unwrap()).unwrap(),
        },
        other => panic!("unknown ends {other}"),
    };
    assert_eq!(Vector::from_slice(&case.points[0]).unwrap().dim, dim);
    let given: Vec<Tcb> = case.tcb.iter().map(|t| tcb(t, flip)).collect();
    let params = if !case.per_point {
        assert_eq!(given.len(), 1);
        TcbParams::Uniform(given[0])
    } else if ends == CardinalEnds::Closed {
        assert_eq!(given.len(), case.points.len());
        TcbParams::PerPoint(given)
    } else {
        // The package takes triples for the interior points only; with
        // relaxed and clamped ends splajn never reads the end points'
        // triples (both end tangents are replaced), so any will do.
        assert_eq!(given.len(), case.points.len() - 2);
        let unused = Tcb::new(0.9, -0.9, 0.9);
        TcbParams::PerPoint(std::iter::once(unused).chain(given).chain(std::iter::once(unused)).collect())
    };
    Curve::kochanek_bartels(&pts, &params, ends).unwrap()
}

/// The largest difference from the package's positions and velocities,
/// relative to the case's scale.
fn worst(case: &Case, c: &Curve) -> f64 {
    assert_eq!(c.segment_count(), case.segments, "{} with {} points", case.ends, case.points.len());
    let scale = case.points.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
    let mut worst: f64 = 0.0;
    for (j, &u) in case.u.iter().enumerate() {
        // The package's grid value u is segment ⌊u⌋ at local t = u − ⌊u⌋,
        // the last knot the end of the last segment.
        let i = (u.floor() as usize).min(case.segments - 1);
        let t = u - i as f64;
        assert_eq!(c.locate(u).unwrap(), (i, t));
        let seg = &c.segments()[i];
        let dp = (seg.position(t) - row(&case.position[j])).abs().max_element();
        let dv = (seg.velocity(t) - row(&case.velocity[j])).abs().max_element();
        worst = worst.max(dp / scale).max(dv / scale);
    }
    worst
}

fn describe(case: &Case) -> String {
    format!("{} ends, {} points of {} components, (T, C, B) = {:?}", case.ends, case.points.len(), case.points[0].len(), case.tcb)
}

#[test]
fn kochanek_bartels_matches_the_splines_package_with_continuity_negated() {
    let (version, cases) = load();
    assert_eq!(version, "0.3.3");
    assert_eq!(cases.len(), 72);
    for ends in ["natural", "clamped", "closed"] {
        assert!(cases.iter().any(|c| c.ends == ends && c.tcb.iter().any(|t| t[1] != 0.0)), "{ends}: no case with C ≠ 0");
    }
    for dim in [2, 3] {
        assert!(cases.iter().any(|c| c.points[0].len() == dim), "no {dim}-D case");
    }
    for case in &cases {
        let w = worst(case, &build(case, true));
        assert!(w <= AGREEMENT, "{}: worst difference {w:e} of the scale", describe(case));
    }
}

/// The comparison can fail: with splajn's `c` taken as the package's `C`
/// (the sign not flipped), every case with a non-zero continuity differs.
#[test]
fn the_fixture_tells_the_continuity_signs_apart() {
    let (_, cases) = load();
    let mut signed = 0;
    for case in &cases {
        let w = worst(case, &build(case, false));
        if case.tcb.iter().any(|t| t[1] != 0.0) {
            signed += 1;
            assert!(w > SIGN_MATTERS, "{}: the unflipped sign agrees to {w:e}", describe(case));
        } else {
            assert!(w <= AGREEMENT, "{}: {w:e}", describe(case));
        }
    }
    assert!(signed >= 50, "{signed} cases with C ≠ 0");
}
