//! Evaluates the hair workload repeatedly on one thread, for profilers:
//! `perf record target/release/examples/profile_hair`.

use glam::Vec4;
use splajn::table::SegmentTable;
use splajn::{cpu, workload, Sampling};

fn main() {
    let curves = workload::hair(10_000, 24);
    let table = SegmentTable::new(&curves, Sampling::uniform(16).unwrap()).unwrap();
    let mut out = vec![Vec4::ZERO; table.samples];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let t = std::time::Instant::now();
    for _ in 0..50 {
        pool.install(|| cpu::evaluate(&table, &mut out, None).unwrap());
    }
    let s = t.elapsed().as_secs_f64() / 50.0;
    println!("{} samples in {:.3} ms: {:.3} G/s", table.samples, s * 1e3, table.samples as f64 / s / 1e9);
}
