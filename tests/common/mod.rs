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
