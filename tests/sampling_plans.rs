//! The sampling plans (`at`, `arc_length`, `spacing`): their f64
//! reference against independent arc-length integrals, the f32 evaluator's
//! spacing against its documented bound, and the plans through the batch.

mod common;

use common::Rng;
use glam::{DVec4, Vec4};
use splajn::arclength::length_between;
use splajn::table::SegmentTable;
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

/// The `(segment, t)` at which the f32 evaluators sample a plan: a ready
/// table's rows (the GPU's solve, step for step) and the CPU batch's
/// (`arclength::fitted`, straight from the segments). Every f32 bound
/// below holds for both.
type Params = fn(&Curve, &Plan) -> Vec<(usize, f64)>;
const F32_EVALUATORS: [(&str, Params); 2] = [("ready table", common::planned_params), ("CPU batch", common::batch_params)];

/// The ready table's, where a test needs one evaluator.
fn f32_params(c: &Curve, plan: &Plan) -> Vec<(usize, f64)> {
    common::planned_params(c, plan)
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
/// same size, which grow with the interval integrated. 3.18 units at most on
/// the random curves and the cusps here (docs/math.md#arc-length); 8
/// leaves room for other drivers' `length`.
const F32_ARC_K: f64 = 8.0;

/// The relative spacing error at up to 64 samples per segment: the bound
/// gives 2 · F32_ARC_K · 2⁻²⁴ · 64 · (speed bound / length) = 6.1·10⁻⁵ ·
/// (speed bound / length), below this wherever the speed bound is within
/// 1.6 times the segment's length (an even speed; measured: 2.3·10⁻⁵).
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
    for (evaluator, f32_params) in F32_EVALUATORS {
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
        eprintln!("{evaluator}: worst arc-length error {units:.2} units, worst relative spacing error {spacing:.2e}");
        assert!(units <= F32_ARC_K, "{evaluator}: {units}");
        assert!(spacing < F32_SPACING, "{evaluator}: {spacing}");
    }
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

/// The CPU batch's arc-length curves (straight from their segments,
/// `arclength::fitted`) are their segments at the batch's own `t`s,
/// positions and derivatives, beside uniform and `at` curves (through
/// rows) in the same chunks, by `evaluate`, `evaluate_packed`,
/// `evaluate_frames` and the stream alike.
#[test]
fn the_batch_evaluates_arc_length_curves_at_their_own_params() {
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::Spline;
    let mut r = Rng::new(31);
    let kinds = [Spline::CATMULL_ROM, Spline::Global(GlobalEnds::NATURAL), Spline::Cardinal { tension: 0.0, ends: CardinalEnds::Reflected, parametrization: Parametrization::CENTRIPETAL }];
    let plans = [Plan::arc_length(17).unwrap(), Plan::spacing(0.2).unwrap(), Plan::uniform(5).unwrap(), Plan::arc_length(2).unwrap(), Plan::at(vec![0.5, 1.0, 0.25]).unwrap(), Plan::arc_length(700).unwrap()];
    let (mut flat, mut counts, mut specs) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..60 {
        let n = 3 + i % 9;
        for p in r.points(n, 3, 1.0).as_slice() {
            flat.extend(p.to_array()[..3].iter().copied());
        }
        counts.push(n as u32);
        specs.push(Spec::new(kinds[i % kinds.len()].clone(), plans[i % plans.len()].clone()));
    }
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let n = batch.layout().samples as usize;
    let (mut pos, mut vel) = (vec![Vec4::NAN; n], vec![Vec4::NAN; n]);
    batch.evaluate(&mut pos, Some(&mut vel)).unwrap();
    let (mut packed, mut packed_vel) = (vec![f32::NAN; 3 * n], vec![f32::NAN; 3 * n]);
    batch.evaluate_packed(3, &mut packed, Some(&mut packed_vel)).unwrap();
    let bits = |v: &[Vec4]| v.iter().flat_map(|p| p.to_array()[..3].to_vec()).map(f32::to_bits).collect::<Vec<_>>();
    assert_eq!(bits(&pos), packed.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), "packed positions");
    assert_eq!(bits(&vel), packed_vel.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), "packed derivatives");
    // The stream on the CPU (what the command writes), in any chunks (a
    // curve of 700 samples is split into pieces at the smaller ones), and
    // evaluate_frames' positions: the same samples.
    for chunk in [splajn::batch::CHUNK_SAMPLES, 256, 37] {
        let options = splajn::batch::StreamOptions { evaluate: true, derivatives: true, chunk_samples: chunk, ..splajn::batch::StreamOptions::DEFAULT };
        let (mut sp, mut sv) = (Vec::new(), Vec::new());
        batch
            .stream(&splajn::batch::Engine::Cpu, options, |p| Ok::<_, std::convert::Infallible>((p.positions.to_vec(), p.velocities.unwrap().to_vec())), |(p, v)| {
                sp.extend(p);
                sv.extend(v);
                Ok(())
            })
            .unwrap();
        assert_eq!(bits(&sp), bits(&pos), "streamed positions, chunks of {chunk}");
        assert_eq!(bits(&sv), bits(&vel), "streamed derivatives, chunks of {chunk}");
    }
    let mut frames = vec![splajn::frames::Frame { tangent: glam::Vec3::ZERO, normal: glam::Vec3::ZERO, binormal: glam::Vec3::ZERO }; n];
    let mut framed = vec![Vec4::NAN; n];
    batch.evaluate_frames(&mut framed, &mut frames).unwrap();
    assert_eq!(bits(&framed), bits(&pos), "evaluate_frames' positions");
    let (mut k, mut first) = (0, 0);
    for (i, spec) in specs.iter().enumerate() {
        let m = counts[i] as usize;
        let points = Points::new(&flat[3 * first..3 * (first + m)].chunks(3).map(|p| [p[0], p[1], p[2]]).collect::<Vec<_>>()).unwrap();
        first += m;
        let curve = spec.spline.build(&points).unwrap();
        let params = common::batch_params(&curve, &spec.sampling);
        if i % kinds.len() != 2 {
            // Uniform knots: `at` u = segment + t is the batch's t exactly,
            // and a ready table's row there gives the same bits.
            let at = Plan::at(params.iter().map(|&(s, t)| s as f64 + t).collect::<Vec<_>>()).unwrap();
            let table = SegmentTable::planned([(&curve, &at)]).unwrap();
            let (mut p, mut v) = (vec![Vec4::NAN; params.len()], vec![Vec4::NAN; params.len()]);
            cpu::evaluate(&table, &mut p, Some(&mut v)).unwrap();
            assert_eq!(bits(&p), bits(&pos[k..k + params.len()]), "curve {i}: positions");
            assert_eq!(bits(&v), bits(&vel[k..k + params.len()]), "curve {i}: derivatives");
        }
        for (j, (s, t)) in params.into_iter().enumerate() {
            let seg = &curve.segments()[s];
            // f32 Horner rounds a few units of the coefficients' scale (the
            // derivative's are up to three times the segment's).
            let unit = seg.scale() / (1u64 << 24) as f64;
            let e = (pos[k].as_dvec4() - seg.position(t)).abs().max_element() / unit;
            let d = (vel[k].as_dvec4() - seg.velocity(t)).abs().max_element() / unit;
            assert!(e <= 32.0 && d <= 96.0, "curve {i} sample {j} at ({s}, {t}): position {e} units off, derivative {d}");
            k += 1;
        }
    }
    assert_eq!(k, n);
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
    for (evaluator, f32_params) in F32_EVALUATORS {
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
            assert!(e < F32_SPACING, "{evaluator}, scale {scale}: spacing error {e}");
            for ((i, t), (j, u)) in got.iter().zip(&want) {
                assert_eq!(i, j);
                assert!((t - u).abs() < 1e-6, "{evaluator}, scale {scale}: t {t} against {u} at scale 1");
            }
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

/// The exact arc length of segment `s` of a curve on the x axis between
/// `t0 ≤ t1`: the sum of |Δx| between the zeros of x' (a quadratic).
fn exact_on_a_line(s: &splajn::Segment, t0: f64, t1: f64) -> f64 {
    let c = s.coefficients();
    let x = |t: f64| ((c[3].x * t + c[2].x) * t + c[1].x) * t + c[0].x;
    // x' = c1 + 2 c2 t + 3 c3 t².
    let (a, b, cc) = (3.0 * c[3].x, 2.0 * c[2].x, c[1].x);
    let mut cuts = vec![t0];
    // The roots without cancellation (a is often a rounding's 10⁻¹⁵).
    let d = b * b - 4.0 * a * cc;
    if d >= 0.0 && (a != 0.0 || b != 0.0) {
        let q = -0.5 * (b + b.signum() * d.sqrt());
        let mut roots = [if a != 0.0 { q / a } else { f64::NAN }, if q != 0.0 { cc / q } else { f64::NAN }];
        roots.sort_by(f64::total_cmp);
        cuts.extend(roots.into_iter().filter(|&t| t > t0 && t < t1));
    }
    cuts.push(t1);
    cuts.windows(2).map(|w| (x(w[1]) - x(w[0])).abs()).sum()
}

fn exact_between(c: &Curve, (i, t): (usize, f64), (j, u): (usize, f64)) -> f64 {
    let s = c.segments();
    if i == j {
        return exact_on_a_line(&s[i], t, u);
    }
    exact_on_a_line(&s[i], t, 1.0) + (i + 1..j).map(|k| exact_on_a_line(&s[k], 0.0, 1.0)).sum::<f64>() + exact_on_a_line(&s[j], 0.0, u)
}

/// Paths on a line that turn back (1-D animation channels, axis-aligned
/// paths) have exact zeros of the speed: a kink, which a Gauss rule does
/// not see when it lies within about 2 % of an interval's end. Their
/// segments had lengths short by up to 4·10⁻⁴ and spacings off by 8·10⁻³,
/// in the f64 reference too (found by review). Against the exact length.
#[test]
fn paths_that_turn_back_on_a_line_keep_the_bounds() {
    for (evaluator, f32_params) in F32_EVALUATORS {
        let mut r = Rng::new(21);
        let (mut length, mut f64_spacing, mut f32_spacing) = (0.0f64, 0.0f64, 0.0f64);
        let mut cases: Vec<Vec<[f64; 3]>> = vec![vec![[6.9, 0.0, 0.0], [8.7, 0.0, 0.0], [7.0, 0.0, 0.0], [1.8, 0.0, 0.0]]];
        for _ in 0..300 {
            // On a grid of 0.1, as hand-made key values are.
            cases.push((0..4).map(|_| [(r.range(0.0, 100.0).round()) / 10.0, 0.0, 0.0]).collect());
        }
        for p in &cases {
            let c = Curve::catmull_rom(&Points::new(p).unwrap(), CardinalEnds::Duplicate).unwrap();
            let exact: f64 = c.segments().iter().map(|s| exact_on_a_line(s, 0.0, 1.0)).sum();
            if exact == 0.0 {
                continue;
            }
            let e = (total(&c) - exact).abs() / exact;
            length = length.max(e);
            let n = 100;
            let step = exact / f64::from(n - 1);
            let plan = Plan::arc_length(n).unwrap();
            let spacing = |params: &[(usize, f64)]| params.windows(2).map(|w| (exact_between(&c, w[0], w[1]) - step).abs() / step).fold(0.0, f64::max);
            f64_spacing = f64_spacing.max(spacing(&c.params(&plan).unwrap()));
            f32_spacing = f32_spacing.max(spacing(&f32_params(&c, &plan)));
        }
        eprintln!("{evaluator}, turning back on a line: lengths within {length:.2e}, f64 spacing {f64_spacing:.2e}, f32 spacing {f32_spacing:.2e}");
        assert!(length < 1e-12, "{length}");
        assert!(f64_spacing < 1e-9, "{f64_spacing}");
        assert!(f32_spacing < F32_SPACING, "{evaluator}: {f32_spacing}");
    }
}

/// `∫ₐᵇ |p'|` of `s` by composite Simpson, split at the known zero `cusp`
/// of the speed (smooth on each side of it): a reference that does not
/// depend on the crate's own search for kinks.
fn reference_length(s: &splajn::Segment, cusp: f64, a: f64, b: f64) -> f64 {
    let c = s.coefficients();
    let v = |t: f64| ((c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]).length();
    let simpson = |a: f64, b: f64| {
        let n = 2000;
        let h = (b - a) / n as f64;
        (0..=n).map(|k| v(a + k as f64 * h) * if k == 0 || k == n { 1.0 } else if k % 2 == 1 { 4.0 } else { 2.0 }).sum::<f64>() * h / 3.0
    };
    if cusp > a && cusp < b {
        simpson(a, cusp) + simpson(cusp, b)
    } else {
        simpson(a, b)
    }
}

/// Segments with an exact cusp, `p'(t) = (t − t*)(u + v t)`, at any `t*`,
/// the ends' neighbourhoods included: the f32 evaluator within its bound
/// (a cusp inside a finest panel gave 14.9 units against 8) and the f64
/// reference to 10⁻⁹, against a reference that knows where the cusp is.
#[test]
fn exact_cusps_anywhere_keep_the_bounds() {
    for (evaluator, f32_params) in F32_EVALUATORS {
        let mut r = Rng::new(22);
        let (mut units, mut f64_spacing) = (0.0f64, 0.0f64);
        for k in 0..150 {
            let star = if k % 3 == 0 { r.range(0.0, 0.03) } else if k % 3 == 1 { r.range(0.97, 1.0) } else { r.range(0.0, 1.0) };
            let (u, v, p0) = (r.point(3, 1.0), r.point(3, 1.0), r.point(3, 1.0));
            // p' = −t* u + (u − t* v) t + v t²: c₁, 2c₂ and 3c₃.
            let (c1, c2, c3) = (-star * u, (u - star * v) * 0.5, v / 3.0);
            let p1 = p0 + c1 + c2 + c3;
            let (m0, m1) = (c1, c1 + c2 * 2.0 + c3 * 3.0);
            let c = Curve::hermite(&Points::from_dvec4(3, vec![p0, p1]).unwrap(), &Points::from_dvec4(3, vec![m0, m1]).unwrap()).unwrap();
            let s = &c.segments()[0];
            let length = reference_length(s, star, 0.0, 1.0);
            let n = 65;
            let step = length / f64::from(n - 1);
            let plan = Plan::arc_length(n).unwrap();
            let params = c.params(&plan).unwrap();
            f64_spacing = f64_spacing.max(params.windows(2).map(|w| (reference_length(s, star, w[0].1, w[1].1) - step).abs() / step).fold(0.0, f64::max));
            let unit = speed_bound(s) / (1u64 << 24) as f64;
            for (j, (_, t)) in f32_params(&c, &plan).into_iter().enumerate() {
                units = units.max((reference_length(s, star, 0.0, t) - j as f64 * step).abs() / unit);
            }
        }
        eprintln!("{evaluator}, exact cusps: f32 within {units:.2} units, f64 spacing {f64_spacing:.2e}");
        assert!(units <= F32_ARC_K, "{evaluator}: {units}");
        assert!(f64_spacing < 1e-9, "{f64_spacing}");
    }
}

/// Samples that land just past a kink, at the end of a panel where the
/// speed falls to 0: the f32 solve's Newton steps started from a speed
/// near 0 and took their 8 steps before they met the target (170 units
/// of 2⁻²⁴·V on one spacing, 82 on this curve at N = 891), and the f64
/// rules agreed on a panel that missed a rounded bottom of width 1.5·10⁻⁶
/// (found by a numerical review). Against exact lengths.
#[test]
fn samples_next_to_a_kink_keep_the_bounds() {
    for (evaluator, f32_params) in F32_EVALUATORS {
        let p = Points::new(&[[1.0, 0.0, 0.0], [-5.0, 0.0, 0.0], [-4.0, 0.0, 0.0], [4.0, 0.0, 0.0]]).unwrap();
        let c = Curve::catmull_rom(&p, CardinalEnds::Duplicate).unwrap();
        let exact: f64 = c.segments().iter().map(|s| exact_on_a_line(s, 0.0, 1.0)).sum();
        let (mut f32_units, mut f64_units) = (0.0f64, 0.0f64);
        for n in (2..1500).step_by(7) {
            let plan = Plan::arc_length(n).unwrap();
            let step = exact / f64::from(n - 1);
            let units = |params: &[(usize, f64)]| {
                params
                    .iter()
                    .enumerate()
                    .map(|(k, &q)| {
                        let want = if k + 1 == params.len() { exact } else { k as f64 * step };
                        (exact_between(&c, (0, 0.0), q) - want).abs() / (speed_bound(&c.segments()[q.0]) / (1u64 << 24) as f64)
                    })
                    .fold(0.0, f64::max)
            };
            f32_units = f32_units.max(units(&f32_params(&c, &plan)));
            f64_units = f64_units.max(units(&c.params(&plan).unwrap()));
        }
        eprintln!("{evaluator}, next to a kink: f32 within {f32_units:.2} units, f64 within {f64_units:.2e}");
        assert!(f32_units <= F32_ARC_K, "{evaluator}: {f32_units}");
        assert!(f64_units < 1e-4, "{f64_units}");
        // p' = (2t − 1, e): a rounded bottom of width e/2, whose length is
        // ½ (√(1 + e²) + e² asinh(1/e)).
        let e: f64 = 3e-6;
        let near = Curve::hermite(&Points::new(&[[0.0, 0.0], [0.0, e]]).unwrap(), &Points::new(&[[-1.0, e], [1.0, e]]).unwrap()).unwrap();
        let want = 0.5 * ((1.0 + e * e).sqrt() + e * e * (1.0 / e).asinh());
        let got = splajn::arclength::segment_length(&near.segments()[0]);
        assert!((got - want).abs() < 1e-13 * want, "{got} vs {want}");
    }
}

/// A speed of 2·10⁻⁴ at `t = 0` (its minimum just before the segment):
/// the first panel, half the segment, missed that narrow bottom and the
/// segment came out 2.6·10⁻¹⁰ short (found by a numerical review). Against
/// composite Simpson on 2·10⁵ intervals, fine enough for a bottom 7·10⁻⁴
/// wide.
#[test]
fn a_narrow_bottom_at_a_segment_end_is_measured() {
    let d = |x: f64, y: f64| DVec4::new(x, y, 0.0, 0.0);
    let s = splajn::Segment::hermite(d(0.0, 0.0), d(0.005257, 0.1667), d(0.0, 0.0002329), d(0.02922, -0.008976));
    let c = s.coefficients();
    let v = |t: f64| ((c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]).length();
    let n = 200_000;
    let h = 1.0 / n as f64;
    let want = (0..=n).map(|k| v(k as f64 * h) * if k == 0 || k == n { 1.0 } else if k % 2 == 1 { 4.0 } else { 2.0 }).sum::<f64>() * h / 3.0;
    let got = splajn::arclength::segment_length(&s);
    assert!((got - want).abs() < 1e-13 * want, "{got} vs {want}: {:.2e}", (got - want) / want);
}

/// A line at constant speed is as long as its chord, to round-off: the
/// 8-node rule's weights, truncated to 15 digits, once summed to
/// 1 − 10⁻¹⁵, and every f64 length came out that much short (6 ulps of a
/// curve's length before a segment 10¹¹ times shorter, found by an
/// adversarial review of the bounds).
#[test]
fn a_line_at_constant_speed_is_as_long_as_its_chord() {
    let mut r = Rng::new(23);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let (a, d) = (r.point(3, 10.0), r.point(3, 10.0));
        let s = splajn::Segment::hermite(a, a + d, d, d);
        let want = d.length();
        for got in [splajn::arclength::segment_length(&s), length_between(&s, 0.0, 1.0)] {
            worst = worst.max((got - want).abs() / want);
        }
    }
    assert!(worst < 8e-16, "{worst:.3e}");
}
