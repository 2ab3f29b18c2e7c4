//! An adversarial search of the error bounds docs/math.md promises for the
//! arc-length plans, measured against an independent reference: adaptive
//! Gauss–Kronrod (7–15) on `|p'|`, each segment first cut at every root of
//! `p'·p''` in it (found on a grid of 4096 and bisected), so that neither
//! the crate's kink search nor its quadrature is in the measurement.
//! Curves: near-cusps at every position of a segment and of every bottom
//! width about the kink threshold, paths that turn back along a line of
//! any direction (some nearly straight), long thin loops, very uneven
//! spacing under centripetal and chordal parametrizations, global splines
//! on uneven knots, open and closed, 2-D to 4-D, coordinates from 10⁻³⁵
//! to 10³⁴ with offsets, and segments of sizes 10² to 10¹¹ apart in one
//! curve; plans from `arc_length` 2 to 1000 a segment and spacings about
//! the curve's length. Measured (release, the commit that added it):
//! f32 3.50 units of 2⁻²⁴·V (bound 8), spacing 1.08·10⁻⁵ (10⁻⁴); f64
//! spacing 6.5·10⁻¹⁰ (10⁻⁹), samples 3.0·10⁻¹³ of their segment's length
//! (about 10⁻¹³). A target from the curve's start carries the f64 rounding
//! of the lengths before its segment: where a segment is far shorter than
//! the curve (10⁻¹⁰ after 25), its samples are measured only to that
//! (1686 units of its f32 bound, 1.2·10⁻⁴ of its length), and not asserted.

mod common;

use common::Rng;
use glam::{DVec4, Vec4};
use splajn::table::SegmentTable;
use splajn::{cpu, CardinalEnds, Curve, EndCondition, GlobalEnds, Knots, Parametrization, Plan, Points, Segment};

const XGK: [f64; 8] = [
    0.9914553711208126,
    0.9491079123427585,
    0.8648644233597691,
    0.7415311855993945,
    0.5860872354676911,
    0.4058451513773972,
    0.20778495500789848,
    0.0,
];
const WGK: [f64; 8] = [
    0.022935322010529224,
    0.06309209262997856,
    0.10479001032225019,
    0.14065325971552592,
    0.1690047266392679,
    0.19035057806478542,
    0.20443294007529889,
    0.20948214108472782,
];
/// The 7-node Gauss weights, at XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.1294849661688697,
    0.27970539148927664,
    0.3818300505051189,
    0.4179591836734694,
];

/// A segment's derivative `A + B t + C t²`, divided by `scale` (so that no
/// square over- or underflows f64), and its reference lengths.
struct Reference {
    a: DVec4,
    b: DVec4,
    c: DVec4,
    scale: f64,
    /// The roots of `p'·p''` in (0, 1), sorted.
    cuts: Vec<f64>,
    /// The segment's speed bound `V`, unscaled.
    v: f64,
}

impl Reference {
    fn new(s: &Segment) -> Self {
        let k = s.coefficients();
        let (a, b, c) = (k[1], k[2] * 2.0, k[3] * 3.0);
        let scale = [a, b, c].iter().map(|v| v.abs().max_element()).fold(0.0, f64::max);
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let (a, b, c) = (a / scale, b / scale, c / scale);
        // The derivative's quadratic Bézier control points bound the speed.
        let v = [a, a + b * 0.5, a + b + c].iter().map(|q| q.length()).fold(0.0, f64::max) * scale;
        // g = p'·p'' = A·B + (B·B + 2A·C) t + 3 B·C t² + 2 C·C t³.
        let g = |t: f64| {
            let p = a + b * t + c * (t * t);
            let pp = b + c * (2.0 * t);
            p.dot(pp)
        };
        let n = 4096;
        let mut cuts = Vec::new();
        let mut prev = g(0.0);
        for i in 1..=n {
            let t = i as f64 / n as f64;
            let here = g(t);
            if here == 0.0 && i < n {
                cuts.push(t);
            } else if (prev < 0.0 && here > 0.0) || (prev > 0.0 && here < 0.0) {
                let (mut lo, mut hi) = ((i - 1) as f64 / n as f64, t);
                let lo_sign = prev < 0.0;
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if (g(mid) < 0.0) == lo_sign {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                cuts.push(0.5 * (lo + hi));
            }
            prev = here;
        }
        cuts.retain(|&t| t > 0.0 && t < 1.0);
        Reference { a, b, c, scale, cuts, v }
    }

    fn speed(&self, t: f64) -> f64 {
        (self.a + self.b * t + self.c * (t * t)).length()
    }

    /// Adaptive Gauss–Kronrod over `[lo, hi]`, to `tol` per unit of `t`.
    fn gk(&self, lo: f64, hi: f64, tol: f64, depth: u32) -> f64 {
        let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let mut k = WGK[7] * self.speed(mid);
        let mut g = WG[3] * self.speed(mid);
        for i in 0..7 {
            let f = self.speed(mid - half * XGK[i]) + self.speed(mid + half * XGK[i]);
            k += WGK[i] * f;
            if i % 2 == 1 {
                g += WG[i / 2] * f;
            }
        }
        let (k, g) = (k * half, g * half);
        if depth >= 60 || (k - g).abs() <= (tol * (hi - lo)).max(1e-15 * k.abs()) || mid <= lo || mid >= hi {
            return k;
        }
        self.gk(lo, mid, tol, depth + 1) + self.gk(mid, hi, tol, depth + 1)
    }

    /// `∫_{t0}^{t1} |p'|` for `t0 ≤ t1`, unscaled.
    fn between(&self, t0: f64, t1: f64) -> f64 {
        if t1 <= t0 {
            return 0.0;
        }
        let tol = 1e-16 * self.v / self.scale;
        let mut pts = vec![t0];
        pts.extend(self.cuts.iter().copied().filter(|&t| t > t0 && t < t1));
        pts.push(t1);
        pts.windows(2).map(|w| self.gk(w[0], w[1], tol, 0)).sum::<f64>() * self.scale
    }
}

/// A curve's reference: per segment, and the lengths of the segments.
struct CurveRef {
    segs: Vec<Reference>,
    lengths: Vec<f64>,
    /// Length from the curve's start to each segment's start.
    starts: Vec<f64>,
    total: f64,
}

impl CurveRef {
    fn new(c: &Curve) -> Self {
        let segs: Vec<Reference> = c.segments().iter().map(Reference::new).collect();
        let lengths: Vec<f64> = segs.iter().map(|r| r.between(0.0, 1.0)).collect();
        let mut starts = Vec::with_capacity(lengths.len());
        let mut acc = 0.0;
        for &l in &lengths {
            starts.push(acc);
            acc += l;
        }
        CurveRef { segs, lengths, starts, total: acc }
    }
    fn between(&self, p: (usize, f64), q: (usize, f64)) -> f64 {
        if p.0 == q.0 {
            let (a, b) = if p.1 <= q.1 { (p.1, q.1) } else { (q.1, p.1) };
            return self.segs[p.0].between(a, b);
        }
        self.segs[p.0].between(p.1, 1.0) + self.lengths[p.0 + 1..q.0].iter().sum::<f64>() + self.segs[q.0].between(0.0, q.1)
    }
}

/// The `(segment, t)` at which the f32 evaluators sample `plan`, and the
/// f32 positions `cpu::evaluate` gives there (checked against the f64
/// segment at that `t`).
fn f32_params(c: &Curve, plan: &Plan) -> Vec<(usize, f64)> {
    let out = common::planned_params(c, plan);
    let table = SegmentTable::planned([(c, plan)]).unwrap();
    let mut pos = vec![Vec4::NAN; table.samples];
    cpu::evaluate(&table, &mut pos, None).unwrap();
    for (k, &(i, t)) in out.iter().enumerate() {
        let seg = &c.segments()[i];
        let e = (pos[k].as_dvec4() - seg.position(t)).abs().max_element() / (seg.scale() / (1u64 << 24) as f64);
        assert!(e <= 32.0, "sample {k} at t = {t}: its f32 position is {e} units from the segment there");
    }
    out
}

/// Worst measurements of one kind of curve.
#[derive(Default, Debug)]
struct Worst {
    /// f32: |s(sample) − target| / (2⁻²⁴ V), target from the segment's
    /// start (the row's own target).
    f32_units: (f64, String),
    /// f32: the same from the curve's start.
    f32_units_curve: (f64, String),
    /// f32 relative spacing error where ≤ 64 per segment and V ≤ 1.6 L.
    f32_spacing: (f64, String),
    /// f64: |s(sample) − target| / segment length, target from the segment's start.
    f64_abs: (f64, String),
    /// f64 relative spacing error where spacing ≥ 2·10⁻⁴ of the segment's
    /// length and ≤ 5000 samples per segment.
    f64_spacing: (f64, String),
    /// Relative error of the crate's total length.
    length: (f64, String),
}

fn up(w: &mut (f64, String), e: f64, what: impl FnOnce() -> String) {
    if e > w.0 || e.is_nan() {
        *w = (e, what());
    }
}

impl Worst {
    fn merge(&mut self, o: Worst) {
        for (a, b) in [
            (&mut self.f32_units, o.f32_units),
            (&mut self.f32_units_curve, o.f32_units_curve),
            (&mut self.f32_spacing, o.f32_spacing),
            (&mut self.f64_abs, o.f64_abs),
            (&mut self.f64_spacing, o.f64_spacing),
            (&mut self.length, o.length),
        ] {
            if b.0 > a.0 || b.0.is_nan() {
                *a = b;
            }
        }
    }
}

/// The targets of `plan` along a curve of reference length `l`.
fn targets(plan: &Plan, l: f64, count: usize) -> Vec<f64> {
    match plan {
        Plan::ArcLength(n) => (0..*n).map(|k| if k + 1 == *n { l } else { f64::from(k) * l / f64::from(n - 1) }).collect(),
        Plan::Spacing(d) => (0..count).map(|k| if k + 1 == count { l } else { k as f64 * d }).collect(),
        _ => unreachable!(),
    }
}

/// Measures `plan` on `c` in both evaluators.
fn measure(c: &Curve, plan: &Plan, name: &str) -> Worst {
    let r = CurveRef::new(c);
    let mut w = Worst::default();
    let lib_total: f64 = c.segments().iter().map(splajn::arclength::segment_length).sum();
    up(&mut w.length, (lib_total - r.total).abs() / r.total, || format!("{name}: length {lib_total} vs {}", r.total));
    let per_segment = |params: &[(usize, f64)]| {
        let mut n = vec![0usize; c.segment_count()];
        for p in params {
            n[p.0] += 1;
        }
        n
    };
    // The f32 sides: a ready table's rows, and the CPU batch's own.
    for (f32_side, params) in [(false, c.params(plan).unwrap()), (true, f32_params(c, plan)), (true, common::batch_params(c, plan))] {
        let want = targets(plan, r.total, params.len());
        assert_eq!(want.len(), params.len(), "{name} {plan:?}");
        let step = match plan {
            Plan::ArcLength(n) => r.total / f64::from(n - 1),
            Plan::Spacing(d) => *d,
            _ => unreachable!(),
        };
        let counts = per_segment(&params);
        for (k, &p) in params.iter().enumerate() {
            let seg = &r.segs[p.0];
            let got = seg.between(0.0, p.1);
            // The target from the segment's start, as the row has it: the
            // curve's target less the reference length before it.
            let local = want[k] - r.starts[p.0];
            let err = (got - local).abs();
            let what = || format!("{name} {plan:?} sample {k} of {} at segment {} t = {:.17} (local target {local:e}, got {got:e}, L_seg {:e}, V {:e})", params.len(), p.0, p.1, r.lengths[p.0], seg.v);
            // A target from the curve's start carries the f64 rounding of
            // the lengths before the segment (a few ulps of the curve's
            // length): bounds finer than that are not measured.
            let resolvable = |bound: f64| bound >= 1e-13 * r.total;
            if f32_side {
                let unit = seg.v / (1u64 << 24) as f64;
                if resolvable(unit) {
                    up(&mut w.f32_units, err / unit, what);
                }
                let e2 = (r.starts[p.0] + got - want[k]).abs() / unit;
                up(&mut w.f32_units_curve, e2, || format!("{name} {plan:?} sample {k}"));
            } else if resolvable(1e-11 * r.lengths[p.0]) {
                up(&mut w.f64_abs, err / r.lengths[p.0], what);
            }
        }
        // Spacing between consecutive samples, but a spacing plan's last
        // interval (the remainder).
        let intervals = if matches!(plan, Plan::Spacing(_)) { params.len().saturating_sub(2) } else { params.len() - 1 };
        for k in 0..intervals {
            let (p, q) = (params[k], params[k + 1]);
            let d = r.between(p, q);
            let e = (d - step).abs() / step;
            let what = || format!("{name} {plan:?} interval {k}..{} of {}: {p:?} {q:?} spacing {d:e} vs {step:e}", k + 1, params.len());
            if f32_side {
                let even = [p.0, q.0].iter().all(|&i| r.segs[i].v <= 1.6 * r.lengths[i] && counts[i] <= 64);
                if even {
                    up(&mut w.f32_spacing, e, what);
                }
            } else {
                let ok = [p.0, q.0].iter().all(|&i| step >= 2e-4 * r.lengths[i] && counts[i] <= 5000);
                if ok {
                    up(&mut w.f64_spacing, e, what);
                }
            }
        }
    }
    w
}

fn pts(dim: usize, v: &[DVec4]) -> Points {
    Points::from_dvec4(dim, v.to_vec()).unwrap()
}

/// A single Hermite segment with derivative `(t − t*)(u + v t) + e w`.
fn near_cusp(r: &mut Rng, dim: usize, star: f64, e: f64) -> Curve {
    let (u, v, wv, p0) = (r.point(dim, 1.0), r.point(dim, 1.0), r.point(dim, 1.0), r.point(dim, 1.0));
    let c1 = -star * u + wv * e;
    let c2 = (u - star * v) * 0.5;
    let c3 = v / 3.0;
    let p1 = p0 + c1 + c2 + c3;
    let (m0, m1) = (c1, c1 + c2 * 2.0 + c3 * 3.0);
    Curve::hermite(&pts(dim, &[p0, p1]), &pts(dim, &[m0, m1])).unwrap()
}

fn scaled(dim: usize, p: &[DVec4], scale: f64, offset: f64) -> Points {
    pts(dim, &p.iter().map(|q| {
        let mut o = *q * scale;
        for i in 0..dim {
            o[i] += offset;
        }
        o
    }).collect::<Vec<_>>())
}

/// The awkward curves, by family.
fn families(r: &mut Rng) -> Vec<(String, Curve)> {
    let mut out: Vec<(String, Curve)> = Vec::new();
    // Near-cusps at every position of a segment, of every bottom width
    // around the kink threshold (v < 0.05 a), the minimum just outside too.
    for k in 0..120 {
        let star = match k % 5 {
            0 => r.range(0.0, 0.03),
            1 => r.range(0.97, 1.0),
            2 => r.range(-0.02, 0.0),
            3 => r.range(1.0, 1.02),
            _ => r.range(0.0, 1.0),
        };
        let e = [0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 1e-2, 0.03, 0.05, 0.07, 0.1][k % 12];
        let dim = [2, 3, 4][k % 3];
        out.push((format!("near_cusp t*={star:.5} e={e:e} dim {dim}"), near_cusp(r, dim, star, e)));
    }
    // Paths that turn back on a line of random direction, unevenly spaced,
    // some nearly straight (a tiny sideways offset).
    for k in 0..60 {
        let dir = r.point(3, 1.0).normalize();
        let side = r.point(3, 1.0);
        let n = 4 + k % 4;
        let noise = [0.0, 1e-9, 1e-6, 1e-3][k % 4];
        let p: Vec<DVec4> = (0..n).map(|_| dir * r.range(-1.0, 1.0) * 10f64.powf(r.range(-3.0, 0.0)) + side * r.range(-noise, noise)).collect();
        let param = [Parametrization::Uniform, Parametrization::CENTRIPETAL, Parametrization::CHORDAL][k % 3];
        let ends = if param == Parametrization::Uniform { CardinalEnds::Duplicate } else { CardinalEnds::Reflected };
        if let Ok(c) = Curve::cardinal_with(&pts(3, &p), 0.0, ends, param) {
            out.push((format!("turn-back line {k} noise {noise:e} {param:?}"), c));
        }
        if let Ok(c) = Curve::global(&pts(3, &p), GlobalEnds::NATURAL) {
            out.push((format!("turn-back line {k} global"), c));
        }
    }
    // Long thin loops (hairpins), open and closed.
    for k in 0..20 {
        let w = [1e-2, 1e-4, 1e-6, 1e-8, 1e-10][k % 5];
        let l = r.range(1.0, 100.0);
        let p: Vec<DVec4> = vec![DVec4::new(0.0, 0.0, 0.0, 0.0), DVec4::new(l, 0.0, 0.0, 0.0), DVec4::new(l, w, 0.0, 0.0), DVec4::new(0.0, w, w, 0.0)];
        out.push((format!("hairpin w={w:e} CR closed"), Curve::catmull_rom(&pts(3, &p), CardinalEnds::Closed).unwrap()));
        out.push((format!("hairpin w={w:e} global closed"), Curve::global(&pts(3, &p), GlobalEnds::Closed).unwrap()));
        out.push((format!("hairpin w={w:e} centripetal"), Curve::cardinal_with(&pts(3, &p), 0.0, CardinalEnds::Reflected, Parametrization::CENTRIPETAL).unwrap()));
    }
    // Very uneven spacing under centripetal and chordal parametrizations,
    // and global splines on uneven knots, open and closed, 2-D to 4-D.
    for k in 0..40 {
        let dim = [2, 3, 4][k % 3];
        let n = 4 + k % 5;
        let p: Vec<DVec4> = (0..n).map(|_| r.point(dim, 1.0) * 10f64.powf(r.range(-6.0, 0.0))).collect();
        for param in [Parametrization::CENTRIPETAL, Parametrization::CHORDAL] {
            if let Ok(c) = Curve::cardinal_with(&pts(dim, &p), 0.0, CardinalEnds::Reflected, param) {
                out.push((format!("uneven {k} {param:?} dim {dim}"), c));
            }
            if let Ok(c) = Curve::cardinal_with(&pts(dim, &p), 0.0, CardinalEnds::Closed, param) {
                out.push((format!("uneven {k} {param:?} closed dim {dim}"), c));
            }
        }
        let mut u = vec![0.0];
        for _ in 1..n {
            let last = *u.last().unwrap();
            u.push(last + 10f64.powf(r.range(-3.0, 3.0)));
        }
        if let Ok(c) = Curve::global_on(&pts(dim, &p), GlobalEnds::both(EndCondition::NotAKnot), &Knots::Values(u.clone())) {
            out.push((format!("knots {k} not-a-knot dim {dim}"), c));
        }
        u.push(u.last().unwrap() + 1.0);
        if let Ok(c) = Curve::global_on(&pts(dim, &p), GlobalEnds::Closed, &Knots::Values(u)) {
            out.push((format!("knots {k} closed dim {dim}"), c));
        }
    }
    // Coordinate scales and offsets.
    for k in 0..24 {
        let dim = [2, 3, 4][k % 3];
        let scale = [1e-30, 1e30, 1e-20, 1e20, 1e-35, 1e34, 1.0, 1e-3][k % 8];
        let offset = if k % 2 == 0 { 0.0 } else { 10.0 * scale };
        let p: Vec<DVec4> = (0..6).map(|_| r.point(dim, 1.0)).collect();
        out.push((format!("scale {scale:e} offset {offset:e} CR dim {dim}"), Curve::catmull_rom(&scaled(dim, &p, scale, offset), CardinalEnds::Duplicate).unwrap()));
        out.push((format!("scale {scale:e} offset {offset:e} global dim {dim}"), Curve::global(&scaled(dim, &p, scale, offset), GlobalEnds::NATURAL).unwrap()));
    }
    // Segments of very different sizes in one curve.
    for k in 0..10 {
        let ratio = 10f64.powi(2 + k);
        let p = vec![DVec4::new(0.0, 0.0, 0.0, 0.0), DVec4::new(ratio, 0.0, 0.0, 0.0), DVec4::new(ratio, 1.0, 0.0, 0.0), DVec4::new(ratio + 0.5, 1.5, 0.0, 0.0)];
        out.push((format!("sizes 1:{ratio:e} CR"), Curve::catmull_rom(&pts(2, &p), CardinalEnds::Reflected).unwrap()));
    }
    out
}

/// Plans for a curve of length `l` and `m` segments.
fn plans(l: f64, m: u32) -> Vec<Plan> {
    let mut v: Vec<Plan> = [2, 3, 9, 65, 64 * m, 1000 * m].into_iter().map(|n| Plan::arc_length(n).unwrap()).collect();
    for d in [l * (1.0 - 1e-12), l * (1.0 - 2e-9), l * (1.0 - 1e-6), l * 0.5, l / 3.0, l * (1.0 + 1e-12), l / 7.3, l * 1.5] {
        if let Ok(p) = Plan::spacing(d) {
            v.push(p);
        }
    }
    v
}

fn report(w: &Worst) {
    eprintln!("f32 units (segment start): {:.3}  at {}", w.f32_units.0, w.f32_units.1);
    eprintln!("f32 units (curve start):   {:.3}  at {}", w.f32_units_curve.0, w.f32_units_curve.1);
    eprintln!("f32 spacing (even, ≤64):   {:.3e}  at {}", w.f32_spacing.0, w.f32_spacing.1);
    eprintln!("f64 abs / L_seg:           {:.3e}  at {}", w.f64_abs.0, w.f64_abs.1);
    eprintln!("f64 spacing:               {:.3e}  at {}", w.f64_spacing.0, w.f64_spacing.1);
    eprintln!("length rel:                {:.3e}  at {}", w.length.0, w.length.1);
}

#[test]
fn search_arc_length_bounds() {
    let mut r = Rng::new(2026);
    let mut all = Worst::default();
    let mut by_family: Vec<(String, Worst)> = Vec::new();
    for (name, c) in families(&mut r) {
        let l: f64 = c.segments().iter().map(splajn::arclength::segment_length).sum();
        if l.is_nan() || l <= 0.0 {
            continue;
        }
        let mut w = Worst::default();
        for plan in plans(l, c.segment_count() as u32) {
            w.merge(measure(&c, &plan, &name));
        }
        let fam = name.split_whitespace().next().unwrap().to_string();
        match by_family.iter_mut().find(|(f, _)| *f == fam) {
            Some((_, fw)) => fw.merge(w),
            None => by_family.push((fam, w)),
        }
    }
    for (f, w) in by_family {
        eprintln!("== {f}");
        report(&w);
        all.merge(w);
    }
    eprintln!("== all");
    report(&all);
    // docs/math.md#arc-length. The f32 evaluators: 8 units of 2⁻²⁴·V (from
    // the segment's start, where f64 resolves it), and 10⁻⁴ relative
    // spacing at up to 64 samples per segment of even speed.
    assert!(all.f32_units.0 <= 8.0, "{:?}", all.f32_units);
    assert!(all.f32_spacing.0 < 1e-4, "{:?}", all.f32_spacing);
    // The f64 reference: 10⁻⁹ relative spacing in its documented range;
    // each sample within "about 10⁻¹³" of its segment's length (measured
    // here: 1.7·10⁻¹³; but see coincidental_agreement_of_the_rules, 7.4·10⁻¹²).
    assert!(all.f64_spacing.0 < 1e-9, "{:?}", all.f64_spacing);
    assert!(all.f64_abs.0 < 1e-12, "{:?}", all.f64_abs);
}

/// Single segments whose speed has a complex branch point near the
/// interval (a rounded minimum just outside, or inside and wider than the
/// kink threshold): the panels keep the 8-node rule where it agrees with
/// the 5-node one to 10⁻¹¹, and the 8-node rule's own error is what is left.
#[test]
fn search_panel_lengths() {
    let mut r = Rng::new(77);
    let (mut worst, mut at) = (0.0f64, String::new());
    let (mut worst_lb, mut at_lb) = (0.0f64, String::new());
    for k in 0..20000 {
        let star = match k % 3 {
            0 => r.range(-0.3, 0.0),
            1 => r.range(1.0, 1.3),
            _ => r.range(0.0, 1.0),
        };
        let e = 10f64.powf(r.range(-3.0, 0.0));
        let dim = [2, 3, 4][k % 3];
        let c = near_cusp(&mut r, dim, star, e);
        let s = &c.segments()[0];
        let want = Reference::new(s).between(0.0, 1.0);
        let got = splajn::arclength::segment_length(s);
        let rel = (got - want).abs() / want;
        if rel > worst {
            worst = rel;
            at = format!("k {k} t* {star} e {e} dim {dim}: {got:e} vs {want:e}, coefficients {:?}", s.coefficients().map(|v| v.to_array()));
        }
        let lb = splajn::arclength::length_between(s, 0.0, 1.0);
        let rel = (lb - want).abs() / want;
        if rel > worst_lb {
            worst_lb = rel;
            at_lb = format!("k {k} t* {star} e {e} dim {dim}: {lb:e} vs {want:e}");
        }
    }
    eprintln!("segment_length: worst relative error {worst:.3e} at {at}");
    eprintln!("length_between: worst relative error {worst_lb:.3e} at {at_lb}");
    // The adaptive integral keeps to its 10⁻¹⁴, and the panels' lengths
    // to the documented 10⁻¹³ (measured: 9.1·10⁻¹⁶; 7.4·10⁻¹² before the
    // panels' lengths were verified, see
    // coincidental_agreement_of_the_rules).
    assert!(worst_lb < 1e-13, "{worst_lb}: {at_lb}");
    assert!(worst < 1e-13, "{worst}: {at}");
}

/// A violation of the f64 reference's bounds, fixed: the segment
/// `search_panel_lengths` found. Its 5- and 8-node rules over [0, 1] agree to 5.3·10⁻¹² of its
/// length (inside the panels' criterion, 10⁻¹¹) while the 8-node rule is
/// itself 7.4·10⁻¹² short (checked with mpmath at 40 digits: length
/// 0.83768409004747709, the rule 0.83768409004127268): both rules' errors
/// are large and of the same sign (the speed's branch points at
/// t ≈ −0.148 ± 0.001i), so the segment is kept as one panel. Every f64
/// reference sample is then up to 7.4·10⁻¹² of the segment's length from
/// its target (documented: about 10⁻¹³), and the interval that ends each
/// segment takes the whole shortfall: 3.7·10⁻⁹ relative at N = 1001 on two
/// such segments (500 a segment, documented: 10⁻⁹ up to 5000). A panel's
/// length is now its halves' 8-node rules where they agree with its own
/// (`arclength::KEEP_LENGTH`); here they do not, and the panel is halved:
/// 9.8·10⁻¹⁴ of the segment's length and 4.9·10⁻¹¹ relative at N = 1001.
#[test]
fn coincidental_agreement_of_the_rules() {
    let s = Segment::hermite(
        DVec4::new(-0.1646917629143927, -0.35913147139428947, 0.0, 0.0),
        DVec4::new(-0.1646917629143927 + 0.10915502382366138 + 0.3454752803778305 - 0.11163615040826891, -0.35913147139428947 - 0.10625333338442904 - 0.4099442525854915 - 0.24090956310586753, 0.0, 0.0),
        DVec4::new(0.10915502382366138, -0.10625333338442904, 0.0, 0.0),
        DVec4::new(0.10915502382366138 + 2.0 * 0.3454752803778305 + 3.0 * -0.11163615040826891, -0.10625333338442904 + 2.0 * -0.4099442525854915 + 3.0 * -0.24090956310586753, 0.0, 0.0),
    );
    let c = Curve::from_segments(2, vec![s, s]);
    let r = CurveRef::new(&c);
    eprintln!("segment_length {:e}, reference {:e}, relative {:.3e}", splajn::arclength::segment_length(&c.segments()[0]), r.lengths[0], (splajn::arclength::segment_length(&c.segments()[0]) - r.lengths[0]) / r.lengths[0]);
    for n in [9u32, 65, 201, 401, 1001, 2001] {
        let params = c.params(&Plan::arc_length(n).unwrap()).unwrap();
        let step = r.total / f64::from(n - 1);
        let (mut worst, mut at) = (0.0f64, 0);
        let mut abs = 0.0f64;
        for k in 0..params.len() - 1 {
            let e = (r.between(params[k], params[k + 1]) - step).abs() / step;
            if e > worst {
                (worst, at) = (e, k);
            }
            let want = k as f64 * step;
            abs = abs.max((r.starts[params[k].0] + r.segs[params[k].0].between(0.0, params[k].1) - want).abs() / r.lengths[0]);
        }
        eprintln!("N = {n}: worst relative spacing error {worst:.3e} at interval {at} ({:?} to {:?}), worst sample {abs:.3e} of the segment's length", params[at], params[at + 1]);
        assert!(worst < 1e-9 && abs < 1e-12, "N = {n}: spacing {worst:.3e}, sample {abs:.3e}");
    }
}

/// The same on an ordinary curve: the natural global spline through six
/// random points (one segment in 15 000 of such curves is off by more than
/// 10⁻¹²). Its segment 1's first half is kept as a panel with a gap of
/// 1.008·10⁻¹¹ (inside 10⁻¹¹ plus the criterion's floor) while its 8-node
/// rule is 3.9·10⁻¹² of it off (mpmath): the segment is 2.3·10⁻¹² short,
/// and at 1000 samples a segment the f64 reference's relative spacing was
/// 2.4·10⁻⁹ (fixed as above: 1.3·10⁻¹⁶ of the segment, 1.2·10⁻¹⁰ relative).
#[test]
fn an_ordinary_curve_where_the_rules_agree_too_early() {
    let p = [
        [-0.5191633120874608, -0.9684052825611213, 0.7437673893764056],
        [-0.8698662495428917, 0.4631225302365596, 0.7174569464290486],
        [0.43844101077274833, 0.7703006087542439, -0.06656467928510623],
        [-0.9969196293458666, -0.2638382597061568, 0.36518057741800947],
        [-0.25770713144544355, 0.6702442444724694, 0.9438216783050317],
        [-0.04333069675962076, 0.9460244757659371, -0.3331519172808983],
    ];
    let c = Curve::global(&Points::new(&p).unwrap(), GlobalEnds::NATURAL).unwrap();
    let r = CurveRef::new(&c);
    let s = &c.segments()[1];
    let rel = (splajn::arclength::segment_length(s) - r.lengths[1]) / r.lengths[1];
    eprintln!("segment 1: panels' length off by {rel:.3e}");
    let n = 1000 * c.segment_count() as u32;
    let params = c.params(&Plan::arc_length(n).unwrap()).unwrap();
    let step = r.total / f64::from(n - 1);
    let worst = params.windows(2).map(|w| (r.between(w[0], w[1]) - step).abs() / step).fold(0.0, f64::max);
    eprintln!("N = {n}: worst relative spacing error {worst:.3e}");
    assert!(rel.abs() < 1e-12 && worst < 1e-9, "{rel:.3e}, {worst:.3e}");
}
