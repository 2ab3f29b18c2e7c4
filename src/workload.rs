//! The benchmark workloads, shared by the criterion benches and
//! `splajn bench` so that both measure the same curves.

use glam::DVec4;

use crate::cardinal::CardinalEnds;
use crate::curve::Curve;
use crate::points::Points;

/// A small deterministic generator (xorshift64*).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` points of a random walk in 3-D (steps in `[−1, 1]³`).
#[must_use]
pub fn walk(n: usize, seed: u64) -> Vec<DVec4> {
    let mut r = Rng::new(seed);
    let mut p = DVec4::ZERO;
    (0..n)
        .map(|_| {
            p += DVec4::new(r.unit() * 2.0 - 1.0, r.unit() * 2.0 - 1.0, r.unit() * 2.0 - 1.0, 0.0);
            p
        })
        .collect()
}

/// The dense workload: one Catmull–Rom curve of `segments` segments
/// (duplicated ends) through a 3-D random walk.
#[must_use]
pub fn dense(segments: usize) -> Curve {
    let p = Points::from_dvec4(3, walk(segments + 1, 1)).expect("finite");
    Curve::catmull_rom(&p, CardinalEnds::Duplicate).expect("enough points")
}

/// The hair workload: `strands` Catmull–Rom strands of `points` points.
#[must_use]
pub fn hair(strands: usize, points: usize) -> Vec<Curve> {
    (0..strands)
        .map(|s| {
            let p = Points::from_dvec4(3, walk(points, 1000 + s as u64)).expect("finite");
            Curve::catmull_rom(&p, CardinalEnds::Duplicate).expect("enough points")
        })
        .collect()
}

/// The points a Catmull–Rom curve of these workloads passes through (each
/// segment's start, then the last end), as f32: the same curve handed to
/// the peers (bevy_math, splines) in the benchmarks.
#[must_use]
pub fn interpolated_points(curve: &Curve) -> Vec<glam::Vec3> {
    let segs = curve.segments();
    let mut pts: Vec<glam::Vec3> = segs.iter().map(|s| s.position(0.0).truncate().as_vec3()).collect();
    if let Some(last) = segs.last() {
        pts.push(last.position(1.0).truncate().as_vec3());
    }
    pts
}
