//! Times the GPU evaluator on the dense and hair workloads for each sample
//! order and samples-per-invocation, with timestamp queries where the
//! device has them: `cargo run --release --example profile_gpu`.

use splajn::gpu::{GpuContext, GpuOptions, SampleOrder};
use splajn::table::SegmentTable;
use splajn::{workload, Sampling};

fn main() {
    let dense = [workload::dense(1000)];
    let hair = workload::hair(10_000, 24);
    let jobs = [("dense 10M", SegmentTable::new(&dense, Sampling::uniform(10_000).unwrap()).unwrap()), ("hair", SegmentTable::new(&hair, Sampling::uniform(16).unwrap()).unwrap())];
    for order in [SampleOrder::Runs, SampleOrder::Interleaved] {
        for spi in [16, 64, 128, 256] {
            let mut ctx = GpuContext::new(GpuOptions { order, samples_per_invocation: Some(spi), ..GpuOptions::default() }).expect("adapter");
            for (name, table) in &jobs {
                let buffer = ctx.device().create_buffer(&wgpu::BufferDescriptor { label: None, size: (table.samples * 16) as u64, usage: wgpu::BufferUsages::STORAGE, mapped_at_creation: false });
                let mut best = f64::INFINITY;
                for _ in 0..3 {
                    ctx.evaluate_to_buffers(table, &buffer, None).unwrap();
                    best = best.min(ctx.last_kernel_seconds().unwrap_or(f64::NAN));
                }
                println!("{order:?} spi {spi:>3} {name:>9}: {:.4} G samples/s", table.samples as f64 / best / 1e9);
            }
        }
    }
}
