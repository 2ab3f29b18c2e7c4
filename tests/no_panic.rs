//! Property test: no public constructor or evaluator panics, whatever the
//! input (random, duplicated, huge, tiny, NaN, 1–3 points), and a curve that
//! builds only ever yields finite samples.

use glam::{DVec4, Vec4};
use proptest::prelude::*;
use splajn::{cpu, table::SegmentTable, CardinalEnds, Curve, EndCondition, GlobalEnds, Plan, Points, Sampling, Tcb, TcbParams, Vector};

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -10.0..10.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(1e300),
        1 => Just(-1e300),
        1 => Just(3e38),
        1 => Just(1e-300),
        1 => Just(0.0),
    ]
}

fn points() -> impl Strategy<Value = (usize, Vec<DVec4>)> {
    (2usize..=4, prop::collection::vec((coord(), coord(), coord(), coord()), 0..7), any::<bool>()).prop_map(
        |(dim, v, dup)| {
            let mut pts: Vec<DVec4> = v.into_iter().map(|(a, b, c, d)| DVec4::new(a, b, c, d)).collect();
            if dup && pts.len() > 1 {
                pts[1] = pts[0];
            }
            (dim, pts)
        },
    )
}

fn vector(dim: usize, x: f64) -> Vector {
    Vector { value: DVec4::splat(x), dim }
}

fn all_curves(p: &Points, x: f64) -> Vec<Result<Curve, splajn::SplineError>> {
    let d = p.dim();
    let conds = [
        EndCondition::Clamped(vector(d, x)),
        EndCondition::Bessel,
        EndCondition::Natural,
        EndCondition::Second(vector(d, x)),
        EndCondition::Quadratic,
        EndCondition::Third(vector(d, x)),
        EndCondition::NotAKnot,
    ];
    let mut out = Vec::new();
    for s in &conds {
        for e in &conds {
            out.push(Curve::global(p, GlobalEnds::Ends { start: *s, end: *e }));
        }
    }
    for e in [GlobalEnds::Cyclic, GlobalEnds::Acyclic, GlobalEnds::Closed] {
        out.push(Curve::global(p, e));
    }
    out.push(Curve::local(p, vector(d, x), vector(d, -x)));
    out.push(Curve::hermite(p, p));
    let ends = [
        CardinalEnds::Open,
        CardinalEnds::Duplicate,
        CardinalEnds::Clamped { start: vector(d, x), end: vector(d, x) },
        CardinalEnds::Bessel,
        CardinalEnds::Relaxed,
        CardinalEnds::Closed,
    ];
    for e in ends {
        for t in [x, 0.0, 1.0, -3.0] {
            out.push(Curve::cardinal(p, t, e));
            out.push(Curve::kochanek_bartels(p, &TcbParams::Uniform(Tcb::new(t, x, -x)), e));
        }
        out.push(Curve::kochanek_bartels(p, &TcbParams::PerPoint(vec![Tcb::new(x, 0.0, 0.0); p.len()]), e));
    }
    out
}

/// Regression: a huge cardinal scale (tension −1e300) with tiny points
/// passed the f64 checks, but `s` itself overflows f32 and the f32 path
/// computed inf · 0 = NaN.
#[test]
fn huge_scale_with_tiny_points_is_an_error_not_nan() {
    let p = Points::from_dvec4(2, vec![DVec4::new(0.0, 1e-300, 0.0, 0.0); 2]).unwrap();
    let c = Curve::cardinal(&p, -1e300, CardinalEnds::Duplicate).unwrap();
    let e = SegmentTable::new(std::slice::from_ref(&c), Sampling::uniform(1).unwrap()).unwrap_err();
    assert!(matches!(e, splajn::SplineError::Curve { curve: 0, .. }), "{e}");
}

proptest! {
    // A fixed seed keeps CI reproducible; raise the cases (or set
    // PROPTEST_RNG_SEED) to search further locally.
    #![proptest_config(ProptestConfig { cases: 1000, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5911a), ..ProptestConfig::default() })]

    #[test]
    fn no_constructor_or_evaluator_panics_and_built_curves_stay_finite(
        (dim, pts) in points(), x in coord(), u in prop_oneof![any::<f64>(), -1.0..8.0f64], n in 0u32..5,
    ) {
        let p = match Points::from_dvec4(dim, pts) {
            Ok(p) => p,
            Err(_) => return Ok(()),
        };
        for c in all_curves(&p, x).into_iter().flatten() {
            let _ = c.position(u);
            let _ = c.velocity(u);
            let Ok(sampling) = Sampling::uniform(n) else { continue };
            let (pos, vel) = c.sample(sampling).unwrap();
            prop_assert!(pos.iter().chain(&vel).all(|v| v.is_finite()), "non-finite f64 sample");
            if let Ok(table) = SegmentTable::new(std::slice::from_ref(&c), sampling) {
                let mut out = vec![Vec4::ZERO; table.samples];
                let mut d = vec![Vec4::ZERO; table.samples];
                cpu::evaluate(&table, &mut out, Some(&mut d)).unwrap();
                prop_assert!(out.iter().chain(&d).all(|v| v.is_finite()), "non-finite f32 sample");
                prop_assert!(cpu::evaluate(&table, &mut out[1..], None).is_err());
            }
        }
    }

    /// The sampling plans: whatever the curve (cusps, zero-length chords,
    /// huge or tiny scales) and the plan's values, an error or finite
    /// samples, never a panic, in f64 and in f32.
    #[test]
    fn sampling_plans_never_panic_and_stay_finite(
        (dim, pts) in points(), x in coord(), n in 0u32..300, d in prop_oneof![any::<f64>(), 1e-3..10.0f64], us in prop::collection::vec(prop_oneof![any::<f64>(), -1.0..8.0f64], 0..6),
    ) {
        let p = match Points::from_dvec4(dim, pts) {
            Ok(p) => p,
            Err(_) => return Ok(()),
        };
        let plans: Vec<Plan> = [Plan::arc_length(n), Plan::spacing(d), Plan::at(us), Plan::tolerance(d, 1 + n % 64)].into_iter().flatten().collect();
        for c in all_curves(&p, x).into_iter().flatten() {
            for plan in &plans {
                // A spacing far below the curve's length is too many samples: an error.
                let Ok(params) = c.params(plan) else { continue };
                prop_assert!(params.iter().all(|&(i, t)| i < c.segment_count() && (0.0..=1.0).contains(&t)), "a sample outside its segment");
                let (pos, _) = c.sample_plan(plan).unwrap();
                prop_assert!(pos.iter().all(|v| v.is_finite()), "non-finite f64 sample");
                let Ok(table) = SegmentTable::planned([(&c, plan)]) else { continue };
                prop_assert_eq!(table.samples, params.len());
                let mut out = vec![Vec4::ZERO; table.samples];
                let mut v = vec![Vec4::ZERO; table.samples];
                cpu::evaluate(&table, &mut out, Some(&mut v)).unwrap();
                prop_assert!(out.iter().chain(&v).all(|v| v.is_finite()), "non-finite f32 sample");
            }
        }
    }
}
