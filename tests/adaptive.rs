//! Adaptive tessellation (`Plan::Tolerance`, `splajn::adaptive`): the
//! polyline through the samples stays within the tolerance of the f64
//! curve, a straight segment costs one sample, and the counts are the
//! least the bound allows.

mod common;

use common::{every_kind, Rng};
use glam::DVec4;
use splajn::table::SegmentTable;
use splajn::{Curve, GlobalEnds, Plan, Points};

/// Points between consecutive samples at which the f64 curve is compared
/// with the polyline.
const DENSE: usize = 24;

/// The distance from `p` to the segment `[a, b]`.
fn to_segment(p: DVec4, a: DVec4, b: DVec4) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + ab * t)).length()
}

/// The largest distance of the f64 curve from the polyline through its
/// samples at `params`, between consecutive samples of the same segment,
/// and each segment's count (the curve's end sample aside).
fn chord_errors(c: &Curve, params: &[(usize, f64)]) -> (Vec<f64>, Vec<u32>) {
    let m = c.segment_count();
    let (mut worst, mut counts) = (vec![0.0f64; m], vec![0u32; m]);
    for w in params.windows(2) {
        let ((i, t0), (k, t1)) = (w[0], w[1]);
        counts[i] += 1;
        // The piece from t0 to the next sample: t1 in the same segment, or
        // the segment's end (which is the next segment's start).
        let end = if k == i { t1 } else { 1.0 };
        let seg = &c.segments()[i];
        let (a, b) = (seg.position(t0), seg.position(end));
        for q in 1..DENSE {
            let t = t0 + (end - t0) * q as f64 / DENSE as f64;
            worst[i] = worst[i].max(to_segment(seg.position(t), a, b));
        }
    }
    (worst, counts)
}

/// On random curves of every kind the distance from the curve to its
/// polyline stays within the tolerance in every segment that is not at
/// the cap (the unit tests check that one sample fewer would not meet the
/// bound).
#[test]
fn the_chord_error_stays_within_the_tolerance() {
    let mut rng = Rng::new(11);
    let (mut segments, mut saved) = (0usize, 0u64);
    for (dim, scale) in [(2, 1.0), (3, 10.0), (3, 1e-3), (4, 1.0)] {
        for c in every_kind(&mut rng, dim, 7, scale, 0.0) {
            for eps in [1e-2, 1e-3, 1e-4].map(|e| e * scale) {
                let max = 512;
                let plan = Plan::tolerance(eps, max).unwrap();
                let params = c.params(&plan).unwrap();
                let (worst, counts) = chord_errors(&c, &params);
                for (i, (&e, &n)) in worst.iter().zip(&counts).enumerate() {
                    segments += 1;
                    if n < max {
                        // f64 evaluation's own round-off aside.
                        assert!(e <= eps + 1e-12 * scale, "dim {dim} scale {scale} eps {eps}: segment {i} with {n} samples is {e} from its polyline");
                    }
                    saved += u64::from(max - n);
                }
                // The table's rows are the same counts.
                let table = SegmentTable::planned([(&c, &plan)]).unwrap();
                assert_eq!(table.samples, params.len());
            }
        }
    }
    assert!(segments > 500 && saved > 0, "{segments} segments tested");
}

/// A straight segment at constant speed costs one sample, whatever the
/// tolerance above the rows' f32 resolution; a bend costs more.
#[test]
fn a_straight_segment_costs_one_sample() {
    let line: Vec<DVec4> = (0..6).map(|i| DVec4::new(1.0, 0.5, 0.25, 0.0) * f64::from(i)).collect();
    let c = Curve::global(&Points::from_dvec4(3, line).unwrap(), GlobalEnds::NATURAL).unwrap();
    for eps in [1e-1, 1e-3, 1e-5] {
        let params = c.params(&Plan::tolerance(eps, 64).unwrap()).unwrap();
        assert_eq!(params.len(), c.segment_count() + 1, "eps {eps}: one sample per segment and the end");
    }
    let bent: Vec<DVec4> = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 1.0]].iter().map(|p| DVec4::new(p[0], p[1], 0.0, 0.0)).collect();
    let c = Curve::global(&Points::from_dvec4(2, bent).unwrap(), GlobalEnds::NATURAL).unwrap();
    let coarse = c.params(&Plan::tolerance(1e-2, 64).unwrap()).unwrap().len();
    let fine = c.params(&Plan::tolerance(1e-4, 64).unwrap()).unwrap().len();
    // The bound falls as 1/n²: a hundredth of the tolerance, about ten times the samples.
    assert!(coarse > 4 && fine > 8 * coarse && fine < 12 * coarse, "{coarse} and {fine} samples");
}
