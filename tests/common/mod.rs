//! Helpers shared by the integration tests.
#![allow(dead_code)]

use glam::DVec4;
use splajn::Points;

/// A small deterministic generator (xorshift64*), so failures reproduce.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn point(&mut self, dim: usize, scale: f64) -> DVec4 {
        let mut p = DVec4::ZERO;
        for i in 0..dim {
            p[i] = self.range(-scale, scale);
        }
        p
    }
    pub fn points(&mut self, n: usize, dim: usize, scale: f64) -> Points {
        Points::from_dvec4(dim, (0..n).map(|_| self.point(dim, scale)).collect()).unwrap()
    }
}

/// Largest coordinate magnitude of the points (at least 1).
pub fn scale_of(p: &[DVec4]) -> f64 {
    p.iter().map(|v| v.abs().max_element()).fold(1.0, f64::max)
}

use splajn::cardinal::End;
use splajn::{CardinalEnds, Curve, EndCondition, GlobalEnds, Knots, Parametrization, Tcb, TcbParams, Vector};

/// One curve of every kind and end condition of docs/math.md, with random
/// points of the given width and coordinate scale, offset by `center`.
pub fn every_kind(r: &mut Rng, dim: usize, n: usize, scale: f64, center: f64) -> Vec<Curve> {
    let shifted = |r: &mut Rng| {
        let p = r.points(n, dim, scale);
        Points::from_dvec4(dim, p.as_slice().iter().map(|v| *v + DVec4::splat(center)).collect()).unwrap()
    };
    let vector = |r: &mut Rng| Vector { value: r.point(dim, scale), dim };
    let mut out = Vec::new();
    let conds = |r: &mut Rng| {
        [
            EndCondition::Clamped(vector(r)),
            EndCondition::Bessel,
            EndCondition::Natural,
            EndCondition::Second(vector(r)),
            EndCondition::Quadratic,
            EndCondition::Third(vector(r)),
            EndCondition::NotAKnot,
        ]
    };
    for start in conds(r) {
        for end in conds(r) {
            let p = shifted(r);
            out.push(Curve::global(&p, GlobalEnds::Ends { start, end }).unwrap());
        }
    }
    for e in [GlobalEnds::Cyclic, GlobalEnds::Acyclic, GlobalEnds::Closed] {
        let p = shifted(r);
        out.push(Curve::global(&p, e).unwrap());
    }
    // On knots spaced by the points.
    for e in [GlobalEnds::NATURAL, GlobalEnds::both(EndCondition::NotAKnot), GlobalEnds::Closed] {
        let p = shifted(r);
        out.push(Curve::global_on(&p, e, &Knots::Spacing(Parametrization::CENTRIPETAL)).unwrap());
    }
    let p = shifted(r);
    let few = Points::from_dvec4(dim, p.as_slice()[..n.min(6)].to_vec()).unwrap();
    out.push(Curve::local(&few, vector(r), vector(r)).unwrap());
    let ends = |r: &mut Rng| {
        [
            CardinalEnds::Open,
            CardinalEnds::Duplicate,
            CardinalEnds::Clamped { start: vector(r), end: vector(r) },
            CardinalEnds::Bessel,
            CardinalEnds::Relaxed,
            CardinalEnds::Closed,
            CardinalEnds::Reflected,
            CardinalEnds::PerEnd { start: End::Open, end: End::Relaxed },
            CardinalEnds::PerEnd { start: End::Clamped(vector(r)), end: End::Reflected },
        ]
    };
    for e in ends(r) {
        for tension in [0.0, 0.5, -0.8] {
            let p = shifted(r);
            out.push(Curve::cardinal(&p, tension, e).unwrap());
        }
        // Centripetal and chordal (every end but duplicate, which they refuse).
        if e != CardinalEnds::Duplicate {
            for (tension, alpha) in [(0.0, 0.5), (0.3, 1.0)] {
                let p = shifted(r);
                out.push(Curve::cardinal_with(&p, tension, e, Parametrization::Alpha(alpha)).unwrap());
            }
        }
        let p = shifted(r);
        let tcb = TcbParams::PerPoint((0..n).map(|_| Tcb::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 1.0))).collect());
        out.push(Curve::kochanek_bartels(&p, &tcb, e).unwrap());
        let p = shifted(r);
        out.push(Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(0.3, -0.2, 0.4)), e).unwrap());
    }
    out
}

/// A small table of three curves (arc-length, `at` and uniform plans):
/// rows of every kind, panels and more than one basis, for [`edit_table`].
pub fn table_of_every_plan() -> splajn::table::SegmentTable {
    use splajn::{CardinalEnds, Curve, Plan};
    let pts: Vec<[f64; 3]> = (0..6).map(|i| [i as f64, (i * i) as f64 * 0.1, (i as f64).sin()]).collect();
    let cr = Curve::catmull_rom(&Points::new(&pts).unwrap(), CardinalEnds::Duplicate).unwrap();
    let global = Curve::global(&Points::new(&pts).unwrap(), splajn::GlobalEnds::NATURAL).unwrap();
    let plans = [Plan::arc_length(9).unwrap(), Plan::at(vec![0.5, 2.0]).unwrap(), Plan::uniform(3).unwrap()];
    splajn::table::SegmentTable::planned([(&cr, &plans[0]), (&global, &plans[1]), (&cr, &plans[2])]).unwrap()
}

/// One random edit of a public field of `t` (a caller's hand edit: an
/// index or count near its valid range, at an extreme, or anywhere);
/// returns what it changed, for the failure message.
pub fn edit_table(t: &mut splajn::table::SegmentTable, r: &mut Rng) -> String {
    let value = |r: &mut Rng, near: u64| -> u32 {
        match r.below(6) {
            0 => 0,
            1 => u32::MAX,
            2 => (near + r.next_u64() % 4) as u32,
            3 => near.saturating_sub(1 + r.next_u64() % 3) as u32,
            4 => r.below(64) as u32,
            _ => (r.next_u64() as u32) >> r.below(32),
        }
    };
    let rows = t.segments.len();
    let i = r.below(rows.max(1));
    let planned = i < t.plans.len();
    let curves = t.curves.len();
    let ci = r.below(curves.max(1));
    if curves > 0 && r.below(4) == 0 {
        // The curves' ranges, which the writers and the adaptive pass index by.
        let c = &mut t.curves[ci];
        let (field, v): (&str, &mut usize) = match r.below(7) {
            0 => ("dim", &mut c.dim),
            1 => ("first_row", &mut c.first_row),
            2 => ("rows", &mut c.rows),
            3 => ("first_segment", &mut c.first_segment),
            4 => ("segments", &mut c.segments),
            5 => ("first_sample", &mut c.first_sample),
            _ => ("samples", &mut c.samples),
        };
        *v = value(r, *v as u64) as usize;
        return format!("curve {ci} {field} {v}");
    }
    match r.below(13) {
        0 if i < rows => {
            t.segments[i].first_sample = value(r, t.samples as u64);
            format!("row {i} first_sample {}", t.segments[i].first_sample)
        }
        1 if i < rows => {
            t.segments[i].count = value(r, t.segments[i].count as u64);
            format!("row {i} count {}", t.segments[i].count)
        }
        2 if i < rows => {
            t.segments[i].basis = value(r, t.bases.len() as u64);
            format!("row {i} basis {}", t.segments[i].basis)
        }
        3 if i < rows => {
            t.segments[i].divisor = value(r, t.segments[i].divisor as u64);
            format!("row {i} divisor {}", t.segments[i].divisor)
        }
        4 if planned => {
            t.plans[i].kind = value(r, 3);
            format!("row {i} kind {}", t.plans[i].kind)
        }
        5 if planned => {
            t.plans[i].first_panel = value(r, t.panels.len() as u64);
            format!("row {i} first_panel {}", t.plans[i].first_panel)
        }
        6 if planned => {
            t.plans[i].panels = value(r, t.plans[i].panels as u64);
            format!("row {i} panels {}", t.plans[i].panels)
        }
        7 if planned => {
            t.plans[i].segment = value(r, t.plans[i].segment as u64);
            format!("row {i} segment {}", t.plans[i].segment)
        }
        8 => {
            let n = r.below(rows + 2);
            t.plans.truncate(n);
            format!("plans truncated to {n}")
        }
        9 => {
            t.samples = value(r, t.samples as u64) as usize;
            format!("samples {}", t.samples)
        }
        10 => {
            let n = r.below(t.panels.len() + 1);
            t.panels.truncate(n);
            format!("panels truncated to {n}")
        }
        11 => {
            let n = r.below(t.bases.len() + 1);
            t.bases.truncate(n);
            format!("bases truncated to {n}")
        }
        12 => {
            t.segment_total = value(r, t.segment_total as u64) as usize;
            format!("segment_total {}", t.segment_total)
        }
        _ => {
            let n = r.below(rows + 1);
            t.segments.truncate(n);
            format!("rows truncated to {n}")
        }
    }
}

/// The `(segment, t)` of every sample of `c` under `plan`, as the f32
/// evaluators place them (the rows of its planned table).
pub fn planned_params(c: &splajn::Curve, plan: &splajn::Plan) -> Vec<(usize, f64)> {
    use splajn::table::{RowParam, SegmentTable};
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

/// The `(segment, t)` of each sample of `plan` along `c` as the CPU
/// batch places them (`splajn::arclength::fitted::params`).
pub fn batch_params(c: &splajn::Curve, plan: &splajn::Plan) -> Vec<(usize, f64)> {
    splajn::arclength::fitted::params(c, plan).unwrap()
}

/// Frames the `L` curves `pos`, `der` (with their first `normals`) in
/// lanes, asserts that each lane has the bits of its curve framed alone
/// (`round` names the case), and returns those frames, curve by curve.
pub fn framed_in_lanes_as_alone<const L: usize>(pos: &[Vec<glam::Vec4>], der: &[Vec<glam::Vec4>], normals: [Option<glam::Vec3>; L], round: usize) -> Vec<Vec<splajn::frames::Frame<glam::Vec3>>> {
    use glam::Vec3;
    use splajn::frames::Frame;
    let n = pos[0].len();
    let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
    let mut lanes = vec![vec![zero; n]; L];
    {
        let mut it = lanes.iter_mut();
        let out: [&mut [Frame<Vec3>]; L] = std::array::from_fn(|_| it.next().unwrap().as_mut_slice());
        splajn::frames::rotation_minimizing_lanes(std::array::from_fn(|l| pos[l].as_slice()), std::array::from_fn(|l| der[l].as_slice()), normals, out);
    }
    let bits = |f: &Frame<Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array().map(f32::to_bits));
    (0..L)
        .map(|l| {
            let p: Vec<Vec3> = pos[l].iter().map(|v| v.truncate()).collect();
            let d: Vec<Vec3> = der[l].iter().map(|v| v.truncate()).collect();
            let mut one = Vec::new();
            splajn::frames::rotation_minimizing_f32(&p, &d, normals[l], false, &mut one);
            for k in 0..n {
                assert_eq!(bits(&lanes[l][k]), bits(&one[k]), "{L} lanes: round {round}, lane {l}, sample {k}: {:?} vs {:?}", lanes[l][k], one[k]);
            }
            one
        })
        .collect()
}
