//! Criterion benches of the benchmark issue. Each is named for exactly
//! what it measures; throughput is in elements (points for solves, samples
//! for evaluation). `splajn bench` runs the same workloads with the ratios.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec4;
use splajn::gpu::{GpuContext, GpuOptions};
use splajn::table::SegmentTable;
use splajn::tangents::global::global_tangents;
use splajn::{cpu, workload, Curve, GlobalEnds, Points, Sampling};

fn tangent_solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("tangent_solve_natural");
    for k in [1_000usize, 10_000, 100_000, 1_000_000] {
        let p = Points::from_dvec4(3, workload::walk(k, 7)).unwrap();
        g.throughput(Throughput::Elements(k as u64));
        g.bench_with_input(BenchmarkId::from_parameter(k), &p, |b, p| b.iter(|| global_tangents(p, &GlobalEnds::NATURAL).unwrap()));
    }
    g.finish();
}

/// The workloads: dense (1000 segments), hair, latency.
fn workloads() -> Vec<(String, Vec<Curve>, Sampling)> {
    let mut w = Vec::new();
    let dense = vec![workload::dense(1000)];
    for total in [10_000usize, 1_000_000, 10_000_000, 100_000_000] {
        w.push((format!("dense_{total}"), dense.clone(), Sampling::uniform((total / 1000) as u32).unwrap()));
    }
    w.push(("hair_100000x24x16".into(), workload::hair(100_000, 24), Sampling::uniform(16).unwrap()));
    for total in [100usize, 1_000, 10_000] {
        w.push((format!("latency_{total}"), vec![workload::dense(10)], Sampling::uniform((total / 10) as u32).unwrap()));
    }
    w
}

fn evaluation(c: &mut Criterion) {
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut gpu = GpuContext::new(GpuOptions::default()).ok();
    for (name, curves, sampling) in workloads() {
        let table = SegmentTable::new(&curves, sampling).unwrap();
        let mut out = vec![Vec4::ZERO; table.samples];
        let mut g = c.benchmark_group(format!("eval_{name}"));
        g.throughput(Throughput::Elements(table.samples as u64));
        if table.samples >= 10_000_000 {
            g.sample_size(10);
        }
        g.bench_function("cpu_all_threads", |b| b.iter(|| cpu::evaluate(&table, &mut out, None).unwrap()));
        g.bench_function("cpu_one_thread", |b| b.iter(|| one.install(|| cpu::evaluate(&table, &mut out, None).unwrap())));
        g.bench_function("stream_write_ceiling_all_threads", |b| b.iter(|| cpu::stream_fill(&mut out, Vec4::ONE)));
        if let Some(gpu) = gpu.as_mut() {
            g.bench_function("gpu_end_to_end_readback", |b| b.iter(|| gpu.evaluate(&table, &mut out, None).unwrap()));
            let buffer = gpu.device().create_buffer(&wgpu::BufferDescriptor {
                label: Some("bench output"),
                size: (table.samples * 16) as u64,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
            g.bench_function("gpu_kernel_output_on_gpu", |b| b.iter(|| gpu.evaluate_to_buffers(&table, &buffer, None).unwrap()));
        }
        g.finish();
    }
}

fn bevy_math_peer(c: &mut Criterion) {
    use bevy_math::cubic_splines::{CubicCardinalSpline, CubicGenerator};
    use bevy_math::Vec3;
    let curve = workload::dense(1000);
    let bevy = CubicCardinalSpline::new_catmull_rom(workload::interpolated_points(&curve)).to_curve().unwrap();
    let n = 10_000usize;
    let mut out = vec![Vec3::ZERO; bevy.segments().len() * n];
    let mut g = c.benchmark_group("peer_dense_10000000");
    g.throughput(Throughput::Elements(out.len() as u64));
    g.sample_size(10);
    g.bench_function("bevy_math_segment_loop_one_thread", |b| {
        b.iter(|| {
            let mut k = 0;
            for seg in bevy.segments() {
                for j in 0..n {
                    out[k] = seg.position(j as f32 / n as f32);
                    k += 1;
                }
            }
        })
    });
    g.finish();
}

criterion_group!(benches, tangent_solve, evaluation, bevy_math_peer);
criterion_main!(benches);
