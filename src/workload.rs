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

/// xorshift64*, so the groom is the same on every machine.
#[cfg(feature = "io")]
struct GroomRng(u64);

#[cfg(feature = "io")]
impl GroomRng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// The example groom: `strands` strands of `per_strand` points on a unit
/// hemisphere, drooping under gravity, thinning to the tip, with
/// thickness and colour per point (`examples/make_groom.rs` writes it).
#[cfg(feature = "io")]
#[must_use]
pub fn groom(strands: usize, per_strand: usize) -> crate::io::hair::HairFile {
    let mut rng = GroomRng(0x5eed_1234_abcd_0001);
    let (mut points, mut thickness, mut colors) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..strands {
        // A root on the upper hemisphere, growing along the normal.
        let (theta, z) = (rng.next() * std::f32::consts::TAU, rng.next() * 0.9 + 0.1);
        let r = (1.0 - z * z).sqrt();
        let normal = [r * theta.cos(), z, r * theta.sin()];
        let mut p = normal;
        let mut dir = normal;
        let length = 0.6 + 0.4 * rng.next();
        let step = length / (per_strand - 1) as f32;
        let shade = 0.3 + 0.2 * rng.next();
        for i in 0..per_strand {
            points.push(p);
            let f = i as f32 / (per_strand - 1) as f32;
            thickness.push(0.02 * (1.0 - 0.8 * f));
            colors.push([shade + 0.2 * f, shade * 0.7, shade * 0.4]);
            // Gravity bends the direction down; a little noise curls it.
            dir = [dir[0] + 0.05 * (rng.next() - 0.5), dir[1] - 0.25, dir[2] + 0.05 * (rng.next() - 0.5)];
            let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            dir = dir.map(|d| d / len);
            p = [p[0] + dir[0] * step, p[1] + dir[1] * step, p[2] + dir[2] * step];
        }
    }
    let mut info = [0u8; 88];
    let text = b"splajn example groom (examples/make_groom.rs)";
    info[..text.len()].copy_from_slice(text);
    crate::io::hair::HairFile {
        strand_points: vec![per_strand as u32; strands],
        points,
        thickness: Some(thickness),
        transparency: None,
        colors: Some(colors),
        default_segments: (per_strand - 1) as u32,
        default_thickness: 0.02,
        default_transparency: 0.0,
        default_color: [0.4, 0.3, 0.2],
        info,
    }
}
