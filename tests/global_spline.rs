//! The invariants of docs/math.md#global-c2-spline for the global and local Hermite splines.

mod common;

use common::{scale_of, Rng};
use glam::DVec4;
use splajn::{Curve, EndCondition, GlobalEnds, Points, SplineError, Vector};

/// f64 round-off of an O(k) solve of a diagonally dominant system, relative
/// to the largest coordinate: each operation loses ~1e−16, the solve needs a
/// few dozen per unknown, and the dominance keeps errors from growing.
const ROUND_OFF: f64 = 1e-11;

fn v4(dim: usize, r: &mut Rng) -> Vector {
    Vector { value: r.point(dim, 2.0), dim }
}

/// Every non-periodic end condition, with given vectors drawn from `r`.
fn conditions(dim: usize, r: &mut Rng) -> Vec<EndCondition> {
    vec![
        EndCondition::Clamped(v4(dim, r)),
        EndCondition::Bessel,
        EndCondition::Natural,
        EndCondition::Second(v4(dim, r)),
        EndCondition::Quadratic,
        EndCondition::Third(v4(dim, r)),
        EndCondition::NotAKnot,
    ]
}

fn close(a: DVec4, b: DVec4, scale: f64) -> bool {
    (a - b).abs().max_element() <= ROUND_OFF * scale
}

/// Checks the end condition's equation at one end of a curve through `r`.
fn check_end(c: &Curve, cond: &EndCondition, start: bool, r: &[DVec4], scale: f64) {
    let k = c.segment_count();
    let seg = if start { c.segments()[0] } else { c.segments()[k - 1] };
    let t = if start { 0.0 } else { 1.0 };
    let what = format!("{cond:?} at the {} (k = {k})", if start { "start" } else { "end" });
    match cond {
        EndCondition::Clamped(q) => assert!(close(seg.velocity(t), q.value, scale), "{what}"),
        EndCondition::Bessel => {
            let q = if k == 1 {
                r[1] - r[0]
            } else if start {
                (r[0] * -3.0 + r[1] * 4.0 - r[2]) / 2.0
            } else {
                (r[k - 2] - r[k - 1] * 4.0 + r[k] * 3.0) / 2.0
            };
            assert!(close(seg.velocity(t), q, scale), "{what}");
        }
        EndCondition::Natural => assert!(close(seg.acceleration(t), DVec4::ZERO, scale), "{what}"),
        EndCondition::Second(m) => assert!(close(seg.acceleration(t), m.value, scale), "{what}"),
        EndCondition::Quadratic => assert!(close(seg.jerk(), DVec4::ZERO, scale), "{what}"),
        EndCondition::Third(d) => assert!(close(seg.jerk(), d.value, scale), "{what}"),
        EndCondition::NotAKnot if k >= 2 => {
            let other = if start { c.segments()[1] } else { c.segments()[k - 2] };
            assert!(close(seg.jerk(), other.jerk(), scale), "{what}");
        }
        EndCondition::NotAKnot => {}
    }
}

fn check_interpolates_and_c2(c: &Curve, r: &[DVec4], scale: f64) {
    for (i, p) in r.iter().enumerate() {
        assert!(close(c.position(i as f64).unwrap(), *p, scale), "interpolates point {i}");
    }
    for w in c.segments().windows(2) {
        assert!(close(w[0].position(1.0), w[1].position(0.0), scale), "C0");
        assert!(close(w[0].velocity(1.0), w[1].velocity(0.0), scale), "C1");
        assert!(close(w[0].acceleration(1.0), w[1].acceleration(0.0), scale), "C2");
    }
}

#[test]
fn global_spline_interpolates_is_c2_and_meets_every_end_condition() {
    let mut rng = Rng::new(1);
    let mut checked = 0;
    for dim in 2..=4 {
        for k in 1..=7 {
            let pts = rng.points(k + 1, dim, 10.0);
            let r = pts.as_slice();
            let scale = scale_of(r) * 10.0;
            let conds = conditions(dim, &mut rng);
            for start in &conds {
                for end in &conds {
                    let quad_like = |c: &EndCondition| {
                        matches!(c, EndCondition::Quadratic | EndCondition::Third(_) | EndCondition::NotAKnot)
                    };
                    let c = match Curve::global(&pts, GlobalEnds::Ends { start: *start, end: *end }) {
                        Ok(c) => c,
                        // docs/math.md#end-conditions: k = 1 with third-derivative rows at both ends is singular unless D_0 = D_k.
                        Err(SplineError::Singular { .. }) if k == 1 && quad_like(start) && quad_like(end) => continue,
                        Err(e) => panic!("{start:?}/{end:?} k = {k}: {e}"),
                    };
                    assert_eq!(c.segment_count(), k);
                    check_interpolates_and_c2(&c, r, scale);
                    let lowered = k == 1 || (k == 2 && *start == EndCondition::NotAKnot && *end == EndCondition::NotAKnot);
                    if !lowered {
                        check_end(&c, start, true, r, scale);
                        check_end(&c, end, false, r, scale);
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 900, "only {checked} combinations ran");
}

#[test]
fn periodic_splines_are_c2_across_the_seam_with_sign_flip_for_acyclic() {
    let mut rng = Rng::new(2);
    for k in 1..=8 {
        let pts = rng.points(k + 1, 3, 5.0);
        let scale = scale_of(pts.as_slice()) * 10.0;
        for (ends, sign) in [(GlobalEnds::Cyclic, 1.0), (GlobalEnds::Acyclic, -1.0)] {
            let c = Curve::global(&pts, ends).unwrap();
            check_interpolates_and_c2(&c, pts.as_slice(), scale);
            let (a, b) = (c.segments()[0], c.segments()[k - 1]);
            assert!(close(a.velocity(0.0), b.velocity(1.0) * sign, scale), "{ends:?} C1 seam, k = {k}");
            assert!(close(a.acceleration(0.0), b.acceleration(1.0) * sign, scale), "{ends:?} C2 seam, k = {k}");
        }
    }
}

#[test]
fn closed_spline_returns_to_its_first_point_smoothly() {
    let mut rng = Rng::new(3);
    for n in 2..=8 {
        let pts = rng.points(n, 2, 5.0);
        let scale = scale_of(pts.as_slice()) * 10.0;
        let c = Curve::global(&pts, GlobalEnds::Closed).unwrap();
        assert_eq!(c.segment_count(), n);
        let mut r = pts.as_slice().to_vec();
        r.push(r[0]);
        check_interpolates_and_c2(&c, &r, scale);
        let (a, b) = (c.segments()[0], c.segments()[n - 1]);
        assert!(close(a.velocity(0.0), b.velocity(1.0), scale));
        assert!(close(a.acceleration(0.0), b.acceleration(1.0), scale));
    }
}

#[test]
fn natural_and_quadratic_reproduce_a_straight_line() {
    let (a, b) = (DVec4::new(1.0, -2.0, 3.0, 0.0), DVec4::new(0.5, 0.25, -1.0, 0.0));
    for k in 1..=6 {
        let pts = Points::from_dvec4(3, (0..=k).map(|i| a + b * i as f64).collect()).unwrap();
        for cond in [EndCondition::Natural, EndCondition::Quadratic] {
            let c = Curve::global(&pts, GlobalEnds::both(cond)).unwrap();
            for j in 0..=10 * k {
                let u = j as f64 / 10.0;
                assert!(close(c.position(u).unwrap(), a + b * u, 10.0), "{cond:?} k = {k} u = {u}");
            }
        }
    }
}

#[test]
fn not_a_knot_and_exact_clamped_reproduce_a_cubic() {
    let p = |u: f64| DVec4::new(1.0 - 2.0 * u + 0.5 * u * u * u, 3.0 * u * u - 0.25 * u * u * u, 2.0, 0.0);
    let dp = |u: f64| DVec4::new(-2.0 + 1.5 * u * u, 6.0 * u - 0.75 * u * u, 0.0, 0.0);
    for k in 3..=7 {
        let pts = Points::from_dvec4(3, (0..=k).map(|i| p(i as f64)).collect()).unwrap();
        let scale = scale_of(pts.as_slice()) * 10.0;
        let ends = [
            GlobalEnds::both(EndCondition::NotAKnot),
            GlobalEnds::Ends {
                start: EndCondition::Clamped(Vector { value: dp(0.0), dim: 3 }),
                end: EndCondition::Clamped(Vector { value: dp(k as f64), dim: 3 }),
            },
        ];
        for e in ends {
            let c = Curve::global(&pts, e).unwrap();
            for j in 0..=8 * k {
                let u = j as f64 / 8.0;
                assert!(close(c.position(u).unwrap(), p(u), scale), "{e:?} k = {k} u = {u}");
            }
        }
    }
}

#[test]
fn not_a_knot_with_two_segments_is_the_parabola_through_the_points() {
    let pts = Points::new(&[[0.0, 1.0], [1.0, 0.0], [2.0, 3.0]]).unwrap();
    let c = Curve::global(&pts, GlobalEnds::both(EndCondition::NotAKnot)).unwrap();
    // y = 1 − 3u + 2u², x = u.
    for j in 0..=20 {
        let u = j as f64 / 10.0;
        assert!(close(c.position(u).unwrap(), DVec4::new(u, 1.0 - 3.0 * u + 2.0 * u * u, 0.0, 0.0), 10.0));
    }
}

#[test]
fn third_derivative_at_both_ends_of_one_segment_is_singular_unless_equal() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 1.0]]).unwrap();
    let d = |x: f64| EndCondition::Third(Vector::new([x, 0.0]));
    let e = Curve::global(&pts, GlobalEnds::Ends { start: d(1.0), end: d(2.0) }).unwrap_err();
    assert!(matches!(e, SplineError::Singular { .. }), "{e}");
    let c = Curve::global(&pts, GlobalEnds::Ends { start: d(3.0), end: d(3.0) }).unwrap();
    assert!(close(c.segments()[0].jerk(), DVec4::new(3.0, 0.0, 0.0, 0.0), 10.0));
}

#[test]
fn bessel_ends_use_the_parabola_tangent_and_the_chord_for_one_segment() {
    let one = Points::new(&[[0.0, 0.0], [2.0, 1.0]]).unwrap();
    let c = Curve::global(&one, GlobalEnds::both(EndCondition::Bessel)).unwrap();
    let chord = DVec4::new(2.0, 1.0, 0.0, 0.0);
    assert!(close(c.velocity(0.0).unwrap(), chord, 10.0) && close(c.velocity(1.0).unwrap(), chord, 10.0));
    let three = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 4.0]]).unwrap();
    // The parabola y = x² through the points has slopes 0 and 4 at the ends.
    let c = Curve::global(&three, GlobalEnds::Ends { start: EndCondition::Bessel, end: EndCondition::Natural }).unwrap();
    assert!(close(c.velocity(0.0).unwrap(), DVec4::new(1.0, 0.0, 0.0, 0.0), 10.0));
    let c = Curve::global(&three, GlobalEnds::Ends { start: EndCondition::Natural, end: EndCondition::Bessel }).unwrap();
    assert!(close(c.velocity(2.0).unwrap(), DVec4::new(1.0, 4.0, 0.0, 0.0), 10.0));
    let cr = Curve::catmull_rom(&one, splajn::CardinalEnds::Bessel).unwrap();
    assert!(close(cr.velocity(0.0).unwrap(), chord, 10.0) && close(cr.velocity(1.0).unwrap(), chord, 10.0));
}

#[test]
fn reversing_the_points_reverses_the_curve_for_symmetric_conditions() {
    let mut rng = Rng::new(4);
    for k in 1..=6 {
        let pts = rng.points(k + 1, 2, 3.0);
        let scale = scale_of(pts.as_slice()) * 10.0;
        let rev = pts.reversed();
        for ends in [
            GlobalEnds::NATURAL,
            GlobalEnds::both(EndCondition::NotAKnot),
            GlobalEnds::both(EndCondition::Quadratic),
            GlobalEnds::both(EndCondition::Bessel),
            GlobalEnds::Cyclic,
        ] {
            let (a, b) = (Curve::global(&pts, ends).unwrap(), Curve::global(&rev, ends).unwrap());
            for j in 0..=4 * k {
                let u = j as f64 / 4.0;
                let (pa, pb) = (a.position(u).unwrap(), b.position(k as f64 - u).unwrap());
                assert!(close(pa, pb, scale), "{ends:?} k = {k} u = {u}");
            }
        }
    }
}

#[test]
fn an_affine_map_of_the_points_maps_the_curve() {
    let mut rng = Rng::new(5);
    let m = glam::DMat3::from_cols_array(&[0.5, 1.0, -0.3, 0.2, 2.0, 0.1, -1.0, 0.4, 1.5]);
    let shift = glam::DVec3::new(10.0, -3.0, 7.0);
    let map = |p: DVec4| (m * p.truncate() + shift).extend(0.0);
    let lin = |p: DVec4| (m * p.truncate()).extend(0.0);
    for k in 1..=6 {
        let pts = rng.points(k + 1, 3, 3.0);
        let mapped = Points::from_dvec4(3, pts.as_slice().iter().map(|p| map(*p)).collect()).unwrap();
        let q0 = rng.point(3, 1.0);
        let q1 = rng.point(3, 1.0);
        let e = |q0: DVec4, q1: DVec4| GlobalEnds::Ends {
            start: EndCondition::Clamped(Vector { value: q0, dim: 3 }),
            end: EndCondition::Second(Vector { value: q1, dim: 3 }),
        };
        for (ends, mapped_ends) in [
            (GlobalEnds::NATURAL, GlobalEnds::NATURAL),
            (GlobalEnds::Acyclic, GlobalEnds::Acyclic),
            (e(q0, q1), e(lin(q0), lin(q1))),
        ] {
            let a = Curve::global(&pts, ends).unwrap();
            let b = Curve::global(&mapped, mapped_ends).unwrap();
            for j in 0..=4 * k {
                let u = j as f64 / 4.0;
                assert!(close(map(a.position(u).unwrap()), b.position(u).unwrap(), 100.0), "k = {k} u = {u}");
            }
        }
    }
}

#[test]
fn changing_one_point_changes_the_whole_global_curve() {
    let pts = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0], [4.0, 0.0], [5.0, 1.0]]).unwrap();
    let mut moved = pts.as_slice().to_vec();
    moved[5].y = 2.0;
    let moved = Points::from_dvec4(2, moved).unwrap();
    let (a, b) = (Curve::global(&pts, GlobalEnds::NATURAL).unwrap(), Curve::global(&moved, GlobalEnds::NATURAL).unwrap());
    assert!((a.position(0.5).unwrap() - b.position(0.5).unwrap()).length() > 1e-4);
}

#[test]
fn global_spline_rejects_too_few_points_and_bad_vectors() {
    let one = Points::new(&[[0.0, 0.0]]).unwrap();
    assert_eq!(
        Curve::global(&one, GlobalEnds::NATURAL).unwrap_err(),
        SplineError::TooFewPoints { what: "a global C² Hermite spline", expected: 2, given: 1 }
    );
    let two = Points::new(&[[0.0, 0.0], [1.0, 0.0]]).unwrap();
    let bad = GlobalEnds::Ends { start: EndCondition::Clamped(Vector::new([1.0, 2.0, 3.0])), end: EndCondition::Natural };
    assert!(matches!(Curve::global(&two, bad), Err(SplineError::DimensionMismatch { expected: 2, given: 3, .. })));
    let nan = GlobalEnds::Ends { start: EndCondition::Second(Vector::new([f64::NAN, 0.0])), end: EndCondition::Natural };
    assert!(matches!(Curve::global(&two, nan), Err(SplineError::NonFiniteParameter { .. })));
}

#[test]
fn local_spline_keeps_given_tangents_is_c2_and_interpolates() {
    let mut rng = Rng::new(6);
    for k in 1..=8 {
        let pts = rng.points(k + 1, 3, 2.0);
        let (r0, r1) = (rng.point(3, 1.0), rng.point(3, 1.0));
        let c = Curve::local(&pts, Vector { value: r0, dim: 3 }, Vector { value: r1, dim: 3 }).unwrap();
        let scale = scale_of(pts.as_slice()) * splajn::tangents::local_growth(k) * 100.0;
        check_interpolates_and_c2(&c, pts.as_slice(), scale);
        assert!(close(c.velocity(0.0).unwrap(), r0, 1.0));
        assert!(close(c.velocity(1.0).unwrap(), r1, 1.0));
    }
}

#[test]
fn local_spline_with_the_global_tangents_is_the_global_spline() {
    let mut rng = Rng::new(7);
    let pts = rng.points(8, 2, 2.0);
    let g = Curve::global(&pts, GlobalEnds::NATURAL).unwrap();
    let (t0, t1) = (g.velocity(0.0).unwrap(), g.velocity(1.0).unwrap());
    let l = Curve::local(&pts, Vector { value: t0, dim: 2 }, Vector { value: t1, dim: 2 }).unwrap();
    // The rounding of t0, t1 grows by (2 + √3) per step (docs/math.md#local-hermite-spline).
    let scale = scale_of(pts.as_slice()) * splajn::tangents::local_growth(7) * 10.0;
    for j in 0..=70 {
        let u = j as f64 / 10.0;
        assert!(close(g.position(u).unwrap(), l.position(u).unwrap(), scale), "u = {u}");
    }
}

#[test]
fn local_spline_refuses_runaway_error_growth() {
    let pts = Points::from_dvec4(2, (0..40).map(|i| DVec4::new(i as f64, 0.0, 0.0, 0.0)).collect()).unwrap();
    let e = Curve::local(&pts, Vector::new([1.0, 0.0]), Vector::new([1.0, 0.0])).unwrap_err();
    assert!(matches!(e, SplineError::LocalGrowth { segments: 39, .. }), "{e}");
    assert!(Curve::local_with_limit(&pts, Vector::new([1.0, 0.0]), Vector::new([1.0, 0.0]), f64::INFINITY).is_ok());
    assert!((splajn::tangents::local_growth(2) - (2.0 + 3f64.sqrt())).abs() < 1e-12);
}

/// Finite points whose difference overflows: the solve spreads the
/// overflow to every tangent, and the error used to name segment 0 (the
/// first non-finite one) with NaN. It names the segment whose chord
/// overflows, on every end condition and on knots.
#[test]
fn an_overflowing_chord_is_named_not_segment_zero() {
    let pts = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0], [4.0, 0.0], [1e308, 0.0], [-1e308, 0.0], [5.0, 5.0]];
    let points = Points::new(&pts).unwrap();
    for ends in [GlobalEnds::NATURAL, GlobalEnds::Closed, GlobalEnds::Cyclic] {
        match Curve::global(&points, ends) {
            Err(SplineError::Overflow { segment: 5, value }) => assert_eq!(value, f64::INFINITY),
            other => panic!("{ends:?}: {other:?}"),
        }
    }
    let knots = splajn::Knots::Values((0..8).map(f64::from).collect());
    assert!(matches!(Curve::global_on(&points, GlobalEnds::NATURAL, &knots), Err(SplineError::Overflow { segment: 5, .. })));
    // Under a non-uniform parametrization the chord's length itself
    // overflows: said so, not taken for coincident points.
    let chordal = splajn::Knots::Spacing(splajn::Parametrization::CHORDAL);
    let e = Curve::global_on(&points, GlobalEnds::NATURAL, &chordal).unwrap_err();
    assert!(matches!(e, SplineError::ChordOverflow { point: 5, next: 6 }), "{e:?}");
    assert!(e.to_string().contains("overflows"), "{e}");
}

/// On knots the slopes are the chords over their spans: a chord of 10²⁹³
/// over a span of 2·10⁻¹⁶ overflows while longer chords over unit spans
/// do not, and that segment is the one named (found by review: the
/// longest chord, segment 3, was).
#[test]
fn on_knots_the_steepest_chord_is_named() {
    let pts = [[0.0, 0.0], [1.0, 0.0], [1e293, 0.0], [1e293, 0.0], [1e300, 0.0]];
    let points = Points::new(&pts).unwrap();
    let knots = splajn::Knots::Values(vec![0.0, 1.0, 1.0 + f64::EPSILON, 2.0, 3.0]);
    match Curve::global_on(&points, GlobalEnds::NATURAL, &knots) {
        Err(SplineError::Overflow { segment: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
}

/// Knots near ±10³⁰⁸: their spans are finite, but their sum overflowed,
/// the mean spacing was inf and every spacing 0 ("the tangent system is
/// singular", found by review). The spline on knots is the same curve
/// whatever their scale, so the positions are those on the knots scaled
/// down.
#[test]
fn knots_whose_spans_sum_past_f64_give_the_curve_of_smaller_ones() {
    let points = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0]]).unwrap();
    let huge = [-1e308, 0.0, 1e308, 1.7e308];
    let curve = |knots: Vec<f64>| Curve::global_on(&points, GlobalEnds::NATURAL, &splajn::Knots::Values(knots)).unwrap();
    let (big, small) = (curve(huge.to_vec()), curve(huge.iter().map(|u| u * 1e-300).collect()));
    for (a, b) in big.segments().iter().zip(small.segments()) {
        for t in [0.0, 0.3, 0.5, 1.0] {
            let (p, q) = (a.position(t), b.position(t));
            assert!((p - q).abs().max_element() <= 1e-12 * scale_of(&[p, q]).max(1.0), "t {t}: {p} against {q}");
        }
    }
}
