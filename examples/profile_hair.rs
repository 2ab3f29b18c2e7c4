//! Evaluates the hair workload (10k strands × 24 points, 16 samples per
//! segment) repeatedly on one thread, for profilers:
//! `perf record target/release/examples/profile_hair`. `STRANDS=n` and
//! `THREADS=n` change the strands and the threads (the bench's kernels'
//! hair: `STRANDS=100000 THREADS=2`).

use glam::Vec4;
use splajn::table::SegmentTable;
use splajn::{cpu, workload, Sampling};

fn main() {
    let strands: usize = std::env::var("STRANDS").map_or(10_000, |s| s.parse().unwrap());
    let curves = workload::hair(strands, 24);
    let table = SegmentTable::new(&curves, Sampling::uniform(16).unwrap()).unwrap();
    let mut out = vec![Vec4::ZERO; table.samples];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(std::env::var("THREADS").map_or(1, |s| s.parse().unwrap())).build().unwrap();
    let t = std::time::Instant::now();
    for _ in 0..20 {
        pool.install(|| cpu::evaluate(&table, &mut out, None).unwrap());
    }
    let s = t.elapsed().as_secs_f64() / 20.0;
    println!("{} samples in {:.3} ms: {:.3} G/s", table.samples, s * 1e3, table.samples as f64 / s / 1e9);
}
