//! The sampling plans (`at`, `arc_length`, `spacing`): their f64
//! reference against independent arc-length integrals, the f32 evaluator's
//! spacing against its documented bound, and the plans through the batch.

mod common;

use common::Rng;
use glam::{DVec4, Vec4};
use splajn::arclength::length_between;
use splajn::table::{RowParam, SegmentTable};
use splajn::{cpu, CardinalEnds, Curve, GlobalEnds, Parametrization, Plan, Points};

/// Random curves of the kinds hair and paths use, with awkward ones.
fn curves(r: &mut Rng) -> Vec<Curve> {
    let mut out = Vec::new();
    for n in [3, 5, 12] {
        for _ in 0..8 {
            let p = r.points(n, 3, 1.0);
            out.push(Curve::catmull_rom(&p, CardinalEnds::Duplicate).unwrap());
            out.push(Curve::cardinal_with(&p, 0.0, CardinalEnds::Reflected, Parametrization::CENTRIPETAL).unwrap());
            out.push(Curve::global(&p, GlobalEnds::NATURAL).unwrap());
        }
    }
    out
}

/// The arc length from `(i, t)` to `(j, u)` along `c`, in f64.
fn between(c: &Curve, (i, t): (usize, f64), (j, u): (usize, f64)) -> f64 {
    let s = c.segments();
    if i == j {
        return length_between(&s[i], t, u);
    }
    length_between(&s[i], t, 1.0) + (i + 1..j).map(|k| length_between(&s[k], 0.0, 1.0)).sum::<f64>() + length_between(&s[j], 0.0, u)
}

fn total(c: &Curve) -> f64 {
    c.segments().iter().map(|s| length_between(s, 0.0, 1.0)).sum()
}

/// The `(segment, t)` at which the f32 evaluators sample `plan`.
fn f32_params(c: &Curve, plan: &Plan) -> Vec<(usize, f64)> {
    let table = SegmentTable::planned([(c, plan)]).unwrap();
    let range = table.curves[0];
    let mut out = Vec::new();
    for r in 0..table.segments.len() {
        let segment = table.row_segment(&range, r);
        let mut p = RowParam::new(&table, r, None);
        out.extend((0..table.segments[r].count).map(|j| (segment, p.t(j))));
    }
    out
}

/// Worst relative error of the spacing of `params` against `step`, but
/// the last interval (to the end of the curve, at most `step`).
fn spacing_error(c: &Curve, params: &[(usize, f64)], step: f64) -> f64 {
    params[..params.len() - 1].windows(2).map(|w| (between(c, w[0], w[1]) - step).abs() / step).fold(0.0, f64::max)
}

#[test]
fn a_straight_line_is_sampled_at_constant_speed() {
    let p = Points::new(&[[0.0, 0.0, 0.0], [1.0, 2.0, 2.0], [2.0, 4.0, 4.0], [5.0, 10.0, 10.0]]).unwrap();
    let c = Curve::catmull_rom(&p, CardinalEnds::Reflected).unwrap();
    for plan in [Plan::arc_length(31).unwrap(), Plan::spacing(0.5).unwrap()] {
        let (pos, _) = c.sample_plan(&plan).unwrap();
        let step = if let Plan::ArcLength(n) = plan { 15.0 / f64::from(n - 1) } else { 0.5 };
        assert_eq!(pos.len(), if let Plan::ArcLength(n) = plan { n as usize } else { 31 });
        for (k, q) in pos.iter().enumerate() {
            // Along the line, at k·step (the end at 15).
            let want = (DVec4::new(1.0, 2.0, 2.0, 0.0) / 3.0) * (k as f64 * step).min(15.0);
            assert!((*q - want).length() < 1e-12, "{plan:?} sample {k}: {q} vs {want}");
        }
    }
}

#[test]
fn the_f64_reference_spaces_samples_to_1e_9() {
    let mut r = Rng::new(7);
    let mut worst = 0.0f64;
    for c in curves(&mut r) {
        let l = total(&c);
        for n in [2, 9, 100] {
            let plan = Plan::arc_length(n).unwrap();
            let params = c.params(&plan).unwrap();
            assert_eq!(params.len(), n as usize);
            assert_eq!(params[0], (0, 0.0));
            assert_eq!(*params.last().unwrap(), (c.segment_count() - 1, 1.0));
            let step = l / f64::from(n - 1);
            let e = params.windows(2).map(|w| (between(&c, w[0], w[1]) - step).abs() / step).fold(0.0, f64::max);
            worst = worst.max(e);
        }
        let d = l / 7.3;
        let params = c.params(&Plan::spacing(d).unwrap()).unwrap();
        assert_eq!(params.len(), 9, "7 steps of d, the start and the end");
        worst = worst.max(spacing_error(&c, &params, d));
        let last = between(&c, params[params.len() - 2], params[params.len() - 1]);
        assert!(last > 0.0 && last < d, "the last interval {last} is the remainder");
    }
    eprintln!("f64 reference: worst relative spacing error {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}

/// The f32 evaluator's bound on each sample's arc length, in units of
/// 2⁻²⁴ times its segment's speed bound ([`speed_bound`]): t itself is an
/// f32, so a sample can only be placed to about half an ulp of t times the
/// speed, and the target and the quadrature add a few roundings of the
/// same size. 2.8 units at most on the random curves and the cusps here
/// (docs/math.md#arc-length); 8 leaves room for other drivers' `length`.
const F32_ARC_K: f64 = 8.0;

/// The relative spacing error at up to 64 samples per segment: the bound
/// gives 2 · F32_ARC_K · 2⁻²⁴ · 64 · (speed bound / length) = 6.1·10⁻⁵ ·
/// (speed bound / length), below this wherever the speed bound is within
/// 1.6 times the segment's length (an even speed; measured: 2.2·10⁻⁵).
const F32_SPACING: f64 = 1e-4;

/// The largest length of the Bézier control points of `p'`, which bound
/// the speed (the derivative lies in their convex hull).
fn speed_bound(s: &splajn::Segment) -> f64 {
    let b = s.bezier();
    (0..3).map(|j| ((b[j + 1] - b[j]) * 3.0).length()).fold(f64::MIN_POSITIVE, f64::max)
}

/// Worst error of the arc length from the curve's start to each sample of
/// `params` against `k · step` (the last at the end), in units of
/// 2⁻²⁴ · the sample's segment's speed bound.
fn arc_units(c: &Curve, params: &[(usize, f64)], step: f64) -> f64 {
    let mut worst = 0.0f64;
    for (k, &p) in params.iter().enumerate() {
        let want = if k + 1 == params.len() { total(c) } else { k as f64 * step };
        let got = between(c, (0, 0.0), p);
        worst = worst.max((got - want).abs() / (speed_bound(&c.segments()[p.0]) / (1u64 << 24) as f64));
    }
    worst
}

#[test]
fn the_f32_evaluator_places_samples_within_its_bound() {
    let mut r = Rng::new(8);
    let mut cs = curves(&mut r);
    // Cusps: a Catmull–Rom curve that turns back on itself has zero speed
    // inside a segment, and a point repeated makes a zero-length chord.
    let back = Points::new(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.2, 0.0, 0.0], [2.0, 0.1, 0.0], [2.0, 0.1, 0.0], [3.0, 1.0, 0.0]]).unwrap();
    cs.push(Curve::catmull_rom(&back, CardinalEnds::Duplicate).unwrap());
    let (mut units, mut spacing) = (0.0f64, 0.0f64);
    for c in &cs {
        let l = total(c);
        let m = c.segment_count() as u32;
        for n in [2, 9, 64, 64 * m, 1024 * m] {
            let plan = Plan::arc_length(n).unwrap();
            let params = f32_params(c, &plan);
            assert_eq!(params.len(), n as usize);
            let step = l / f64::from(n - 1);
            units = units.max(arc_units(c, &params, step));
            if n <= 64 * m {
                spacing = spacing.max(params.windows(2).map(|w| (between(c, w[0], w[1]) - step).abs() / step).fold(0.0, f64::max));
            }
        }
        let d = l / 10.5;
        let params = f32_params(c, &Plan::spacing(d).unwrap());
        units = units.max(arc_units(c, &params, d));
        spacing = spacing.max(spacing_error(c, &params, d));
    }
    eprintln!("f32 evaluator: worst arc-length error {units:.2} units, worst relative spacing error {spacing:.2e}");
    assert!(units <= F32_ARC_K, "{units}");
    assert!(spacing < F32_SPACING, "{spacing}");
}

#[test]
fn f32_samples_are_the_segments_at_their_own_t() {
    // The f32 positions are the f64 curve at the t the f32 evaluator
    // solved for, within the evaluation's own tolerance (tests/gpu.rs).
    let mut r = Rng::new(9);
    let cs = curves(&mut r);
    let plans: Vec<Plan> = (0..cs.len()).map(|i| match i % 3 {
        0 => Plan::arc_length(17).unwrap(),
        1 => Plan::spacing(0.2).unwrap(),
        _ => Plan::at(vec![1.5, 0.0, 0.25, 1.0]).unwrap(),
    }).collect();
    let table = SegmentTable::planned(cs.iter().zip(&plans)).unwrap();
    let mut pos = vec![Vec4::NAN; table.samples];
    cpu::evaluate(&table, &mut pos, None).unwrap();
    let mut k = 0;
    for (c, plan) in cs.iter().zip(&plans) {
        for (i, t) in f32_params(c, plan) {
            let seg = &c.segments()[i];
            let e = (pos[k].as_dvec4() - seg.position(t)).abs().max_element() / (seg.scale() / (1u64 << 24) as f64);
            assert!(e <= 32.0, "sample {k}: {e} units");
            k += 1;
        }
    }
    assert_eq!(k, table.samples);
}

#[test]
fn at_samples_come_in_the_order_given() {
    let p = Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]]).unwrap();
    let c = Curve::catmull_rom(&p, CardinalEnds::Duplicate).unwrap();
    let us = [2.5, 0.0, 3.0, 1.0, 0.75];
    let (pos, vel) = c.sample_plan(&Plan::at(us.to_vec()).unwrap()).unwrap();
    for (k, &u) in us.iter().enumerate() {
        assert_eq!(pos[k], c.position(u).unwrap(), "u = {u}");
        assert_eq!(vel[k], c.velocity(u).unwrap(), "u = {u}");
    }
    let e = c.params(&Plan::at(vec![0.5, 3.5]).unwrap()).unwrap_err();
    assert_eq!(e.to_string(), "sampling parameter 1, u = 3.5, lies outside the curve's domain [0, 3]");
    assert!(Plan::at(vec![f64::NAN]).is_err());
    assert!(Plan::arc_length(1).is_err());
    assert!(Plan::spacing(0.0).is_err() && Plan::spacing(f64::INFINITY).is_err());
}

#[test]
fn arc_length_works_at_any_coordinate_scale() {
    // Speeds are squared in f32: coordinates of 10³⁰ would overflow them,
    // and of 10⁻³⁰ underflow, but for the solver's unit lengths.
    let base = [[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [3.0, 1.0, 1.0], [4.0, 3.0, 0.0]];
    let unit = Curve::catmull_rom(&Points::new(&base).unwrap(), CardinalEnds::Duplicate).unwrap();
    let want = f32_params(&unit, &Plan::arc_length(33).unwrap());
    for scale in [1e30, 1e-30, 1e20] {
        let p: Vec<[f64; 3]> = base.iter().map(|v| v.map(|x| x * scale)).collect();
        let c = Curve::catmull_rom(&Points::new(&p).unwrap(), CardinalEnds::Duplicate).unwrap();
        let got = f32_params(&c, &Plan::arc_length(33).unwrap());
        let l = total(&c);
        let step = l / 32.0;
        let e = spacing_error(&c, &got, step);
        assert!(e < F32_SPACING, "scale {scale}: spacing error {e}");
        for ((i, t), (j, u)) in got.iter().zip(&want) {
            assert_eq!(i, j);
            assert!((t - u).abs() < 1e-6, "scale {scale}: t {t} against {u} at scale 1");
        }
    }
}

#[test]
fn uniform_curves_keep_their_bits_beside_planned_ones() {
    // A table with plans gives its uniform curves' rows a uniform plan:
    // the same samples, bit for bit, as a table without plans.
    let mut r = Rng::new(12);
    let cs = curves(&mut r);
    let uniform = Plan::uniform(6).unwrap();
    let plans: Vec<Plan> = (0..cs.len()).map(|i| if i % 3 == 1 { Plan::arc_length(20).unwrap() } else { uniform.clone() }).collect();
    let mixed = SegmentTable::planned(cs.iter().zip(&plans)).unwrap();
    let alone = SegmentTable::new(&cs, uniform.uniform_sampling().unwrap()).unwrap();
    let (mut a, mut b) = (vec![Vec4::NAN; mixed.samples], vec![Vec4::NAN; alone.samples]);
    let (mut va, mut vb) = (a.clone(), b.clone());
    cpu::evaluate(&mixed, &mut a, Some(&mut va)).unwrap();
    cpu::evaluate(&alone, &mut b, Some(&mut vb)).unwrap();
    let mut checked = 0;
    for (i, plan) in plans.iter().enumerate() {
        if plan.uniform_sampling().is_none() {
            continue;
        }
        let (m, u) = (mixed.curves[i], alone.curves[i]);
        assert_eq!(m.samples, u.samples);
        assert_eq!(&a[m.first_sample..m.first_sample + m.samples], &b[u.first_sample..u.first_sample + u.samples], "curve {i}");
        assert_eq!(&va[m.first_sample..m.first_sample + m.samples], &vb[u.first_sample..u.first_sample + u.samples], "curve {i}");
        checked += 1;
    }
    assert!(checked > 10);
    // And through the contract: {"per_segment": n} is samples_per_segment.
    assert_eq!(Plan::uniform(6).unwrap(), splajn::io::spec::SamplingSpec::PerSegment(6).to_plan().unwrap());
}
