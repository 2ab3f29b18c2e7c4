//! The GPU evaluator against the f64 CPU reference, on whatever adapter
//! `GpuContext::new` picks (lavapipe in CI). With `SPLAJN_REQUIRE_GPU=1`
//! (set by CI) a missing adapter fails every test instead of skipping it.

mod common;

use common::{every_kind, Rng};
use glam::Vec4;
use splajn::gpu::{GpuContext, GpuError, GpuOptions, SampleOrder};
use splajn::table::SegmentTable;
use splajn::{cpu, Curve, Sampling};

/// GPU tolerance, in units of 2⁻²⁴ (one f32 rounding) times the segment's
/// scale (the largest coordinate of its Bézier control points). The f32
/// path rounds G once, forms M · G (four products with entries ≤ 3) and
/// runs Horner (three steps): a simulation of 200k random segments stayed
/// below 21 units (docs/tolerance.md#measured-error); 32 leaves room for the driver's
/// choice of fused or separate multiply-adds. Relative to the segment's
/// scale, so zero crossings do not fail it as ULP or value-relative bounds would.
const GPU_K: f64 = 32.0;
const F32_UNIT: f64 = 1.0 / (1u64 << 24) as f64;

fn context(options: GpuOptions) -> Option<GpuContext> {
    match GpuContext::new(options) {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("SPLAJN_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("SPLAJN_REQUIRE_GPU=1 but no GPU context: {e}");
            }
            eprintln!("skipping GPU test: {e} (set SPLAJN_REQUIRE_GPU=1 to make this fail)");
            None
        }
    }
}

/// Worst error of `got` against the f64 reference of every curve, in
/// units of `F32_UNIT · scale`; panics naming the curve and sample past `GPU_K`.
fn compare_with_reference(curves: &[Curve], sampling: Sampling, got: &[Vec4], vel: Option<&[Vec4]>) -> f64 {
    let mut k = 0;
    let mut worst: f64 = 0.0;
    let mut sum = 0.0;
    for (ci, c) in curves.iter().enumerate() {
        let (pos, der) = c.sample(sampling).unwrap();
        for (j, (i, _)) in sampling.params(c.segment_count()).enumerate() {
            let seg = &c.segments()[i];
            let unit = F32_UNIT * seg.scale().max(f64::MIN_POSITIVE);
            let ep = (got[k].as_dvec4() - pos[j]).abs().max_element() / unit;
            assert!(ep <= GPU_K, "curve {ci} sample {j} (segment {i}): position error {ep:.1} units > {GPU_K}; got {:?}, want {:?}", got[k], pos[j]);
            let vunit = F32_UNIT * seg.velocity_scale().max(f64::MIN_POSITIVE);
            let ev = vel.map_or(0.0, |v| (v[k].as_dvec4() - der[j]).abs().max_element() / vunit);
            assert!(ev <= GPU_K, "curve {ci} sample {j} (segment {i}): velocity error {ev:.1} units > {GPU_K}; got {:?}, want {:?}", vel.unwrap()[k], der[j]);
            let e = ep.max(ev);
            worst = worst.max(e);
            sum += e;
            k += 1;
        }
    }
    assert_eq!(k, got.len());
    eprintln!("max error {worst:.2} units, mean {:.3}, over {k} samples", sum / k as f64);
    worst
}

fn run(ctx: &mut GpuContext, table: &SegmentTable, derivatives: bool) -> (Vec<Vec4>, Option<Vec<Vec4>>) {
    let mut pos = vec![Vec4::NAN; table.samples];
    let mut vel = derivatives.then(|| vec![Vec4::NAN; table.samples]);
    ctx.evaluate(table, &mut pos, vel.as_deref_mut()).unwrap();
    (pos, vel)
}

/// wgpu's OpenGL backend is searched only when `WGPU_BACKEND` asks for it:
/// with Mesa's GL driver installed it offers llvmpipe, which computes
/// wrong samples there (docs/gpu.md#adapter-choice).
#[test]
fn the_opengl_backend_is_left_out_unless_asked_for() {
    use splajn::gpu::{adapters, backends, DEFAULT_BACKENDS};
    assert!(!DEFAULT_BACKENDS.contains(wgpu::Backends::GL));
    let asked = wgpu::Backends::from_env();
    assert_eq!(backends(), asked.unwrap_or(DEFAULT_BACKENDS));
    if !backends().contains(wgpu::Backends::GL) {
        let gl: Vec<String> = adapters().into_iter().filter(|a| a.backend == wgpu::Backend::Gl).map(|a| a.name).collect();
        assert!(gl.is_empty(), "OpenGL adapters offered: {gl:?}");
    }
}

#[test]
fn gpu_matches_the_f64_reference_for_every_kind_and_end() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    eprintln!("adapter: {:?}", ctx.adapter_info());
    let mut rng = Rng::new(100);
    for (dim, n, scale, center, spp) in [(2, 5, 1.0, 0.0, 7), (3, 9, 100.0, 0.0, 16), (4, 6, 1.0, 1e6, 3), (3, 12, 1e-3, 0.0, 33)] {
        let curves = every_kind(&mut rng, dim, n, scale, center);
        let sampling = Sampling::uniform(spp).unwrap();
        let table = SegmentTable::new(&curves, sampling).unwrap();
        let (pos, vel) = run(&mut ctx, &table, true);
        compare_with_reference(&curves, sampling, &pos, vel.as_deref());
    }
}

/// Where the host maps the outputs themselves (lavapipe), chunks are read
/// straight out of two alternating output pairs; elsewhere through staging
/// copies. Both give the same bits, whole or in chunks, as vec4 or packed
/// (by the shader or while copying out), with plans' rows too.
#[test]
fn mapped_and_staged_readback_give_the_same_bits() {
    let mut rng = Rng::new(103);
    let curves = every_kind(&mut rng, 3, 7, 2.0, 0.0);
    let uniform = SegmentTable::new(&curves, Sampling::uniform(9).unwrap()).unwrap();
    let plan = splajn::Plan::arc_length(40).unwrap();
    let planned = SegmentTable::planned(curves.iter().map(|c| (c, &plan))).unwrap();
    let mut outputs = Vec::new();
    for map_outputs in [None, Some(false)] {
        for max_chunk_samples in [None, Some(1000)] {
            let Some(mut ctx) = context(GpuOptions { map_outputs, max_chunk_samples, max_chunk_segments: max_chunk_samples.map(|_| 37), ..GpuOptions::default() }) else { return };
            if map_outputs == Some(false) {
                assert!(!ctx.unified());
            } else if ctx.adapter_info().device_type == wgpu::DeviceType::Cpu {
                // Lavapipe has MAPPABLE_PRIMARY_BUFFERS: the mapped path runs.
                assert!(ctx.unified(), "a CPU adapter should map its outputs");
            }
            let mut got = Vec::new();
            for table in [&uniform, &planned] {
                let (p, v) = run(&mut ctx, table, true);
                let v = v.unwrap();
                let bits = |v: &[Vec4]| v.iter().flat_map(|x| x.to_array().map(f32::to_bits)).collect::<Vec<_>>();
                // Packed by the shader (2 and 3), or vec4 copied as they are
                // (4): the vec4 samples' first components, bit for bit.
                for stride in [2, 3, 4] {
                    let mut packed = vec![f32::NAN; table.samples * stride];
                    let mut packed_v = vec![f32::NAN; table.samples * stride];
                    ctx.evaluate_packed(table, stride, &mut packed, Some(&mut packed_v)).unwrap();
                    let first = |v: &[Vec4]| v.iter().flat_map(|x| x.to_array()[..stride].iter().map(|c| c.to_bits()).collect::<Vec<_>>()).collect::<Vec<_>>();
                    assert_eq!(packed.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), first(&p), "positions, stride {stride}");
                    assert_eq!(packed_v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), first(&v), "velocities, stride {stride}");
                }
                got.push((bits(&p), bits(&v)));
            }
            eprintln!("map_outputs {map_outputs:?}, chunks of {max_chunk_samples:?}: mapped directly: {}", ctx.unified());
            outputs.push(got);
        }
    }
    for o in &outputs[1..] {
        assert!(o == &outputs[0], "a readback path changed the output");
    }
}

/// Rows uploaded compactly (half the bytes where neighbouring rows share
/// a vector) give the samples of full rows: the same numbers (a result of
/// exactly zero may change sign, see src/gpu/compact.rs), on every kind
/// and end, 2-D and 3-D (4-D tables fall back to full rows), far from the
/// origin too, whole and in small chunks (each chunk's rows start afresh).
#[test]
fn compact_and_full_rows_give_the_same_bits() {
    let mut rng = Rng::new(104);
    for (dim, scale, center) in [(2, 1.0, 0.0), (3, 100.0, 0.0), (3, 1.0, 1e6), (4, 1.0, 0.0)] {
        let curves = every_kind(&mut rng, dim, 7, scale, center);
        let table = SegmentTable::new(&curves, Sampling::uniform(5).unwrap()).unwrap();
        let full_bytes = std::mem::size_of_val(table.segments.as_slice()) + std::mem::size_of_val(table.bases.as_slice());
        let mut outputs = Vec::new();
        for compact_rows in [None, Some(false)] {
            for small in [false, true] {
                let options = GpuOptions {
                    compact_rows,
                    max_chunk_samples: small.then_some(1000),
                    max_chunk_segments: small.then_some(37),
                    ..GpuOptions::default()
                };
                let Some(mut ctx) = context(options) else { return };
                let (p, v) = run(&mut ctx, &table, true);
                let up = ctx.last_upload_bytes() as usize;
                let mut packed = vec![f32::NAN; table.samples * 3];
                ctx.evaluate_packed(&table, 3, &mut packed, None).unwrap();
                // Numbers, as f32 compares them (-0 == 0); never NaN here.
                let bits = |v: &[Vec4]| v.iter().flat_map(|x| x.to_array()).inspect(|x| assert!(!x.is_nan())).collect::<Vec<_>>();
                eprintln!("dim {dim}, compact {compact_rows:?}, small chunks {small}: {up} bytes up, full rows {full_bytes}");
                if compact_rows == Some(false) || dim == 4 {
                    // (A row that two chunks share goes up with each.)
                    assert!(up == full_bytes || small && up > full_bytes, "{up} bytes up against {full_bytes}");
                } else {
                    // Kochanek-Bartels' and non-uniform rows need carriers;
                    // Catmull-Rom hair takes half (src/gpu/compact.rs).
                    assert!(up < full_bytes, "{up} bytes up against {full_bytes}");
                }
                outputs.push((bits(&p), bits(&v.unwrap()), packed));
            }
        }
        for o in &outputs[1..] {
            assert!(o == &outputs[0], "dim {dim}: compact rows changed the output");
        }
    }
}

#[test]
fn gpu_and_its_cpu_mirror_agree() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(101);
    let curves = every_kind(&mut rng, 3, 8, 10.0, 5.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(13).unwrap()).unwrap();
    let (pos, vel) = run(&mut ctx, &table, true);
    let mut cpos = vec![Vec4::ZERO; table.samples];
    let mut cvel = vec![Vec4::ZERO; table.samples];
    cpu::evaluate(&table, &mut cpos, Some(&mut cvel)).unwrap();
    let vel = vel.unwrap();
    let (mut worst, mut differ) = (0.0f32, 0);
    for i in 0..table.samples {
        let d = (pos[i] - cpos[i]).abs().max_element().max((vel[i] - cvel[i]).abs().max_element());
        let scale = cpos[i].abs().max_element().max(cvel[i].abs().max_element()).max(1.0);
        worst = worst.max(d / scale);
        differ += usize::from(d != 0.0);
    }
    eprintln!("GPU vs CPU mirror: {differ} of {} samples differ, worst {worst:e} relative", table.samples);
    // The same f32 operations in the same order: at most a few roundings
    // apart (fused multiply-adds are the driver's choice).
    assert!(worst < 1e-5, "worst relative difference {worst:e}");
}

#[test]
fn chunk_boundaries_and_grid_limits_do_not_change_the_output() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(102);
    let curves = every_kind(&mut rng, 3, 7, 2.0, 0.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(9).unwrap()).unwrap();
    let (want_p, want_v) = run(&mut ctx, &table, true);
    let Some(mut small) = context(GpuOptions {
        max_chunk_samples: Some(1000),
        max_chunk_segments: Some(37),
        max_workgroups_per_dimension: Some(3),
        samples_per_invocation: Some(5),
        ..GpuOptions::default()
    }) else {
        return;
    };
    let (p, v) = run(&mut small, &table, true);
    assert_eq!(p, want_p);
    assert_eq!(v, want_v);
    // One workgroup a dimension: chunks of at most 1 × 1 workgroups of
    // one sample per invocation (a chunk's grid had no bound on y).
    // (0 is taken as 1: it divided the grid by zero.)
    for dim in [1, 0] {
        let Some(mut one) = context(GpuOptions { max_workgroups_per_dimension: Some(dim), samples_per_invocation: Some(1), ..GpuOptions::default() }) else { return };
        let (p1, v1) = run(&mut one, &table, true);
        assert_eq!(p1, want_p, "{dim}");
        assert_eq!(v1, want_v, "{dim}");
    }
    for order in [SampleOrder::Interleaved, SampleOrder::Runs] {
        let Some(mut other) = context(GpuOptions { order, max_chunk_samples: Some(4000), samples_per_invocation: Some(7), ..GpuOptions::default() }) else { return };
        let (p, v) = run(&mut other, &table, true);
        assert_eq!(p, want_p, "{order:?}");
        assert_eq!(v, want_v, "{order:?}");
    }
    compare_with_reference(&curves, Sampling::uniform(9).unwrap(), &p, v.as_deref());
}

#[test]
fn sample_counts_off_the_workgroup_size_and_single_samples() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(103);
    let curves = every_kind(&mut rng, 2, 4, 3.0, 0.0);
    for spp in [1, 2, 63, 65, 127] {
        let sampling = Sampling::uniform(spp).unwrap();
        let table = SegmentTable::new(&curves, sampling).unwrap();
        let (pos, _) = run(&mut ctx, &table, false);
        compare_with_reference(&curves, sampling, &pos, None);
    }
}

#[test]
fn timestamp_queries_time_the_dispatches_where_the_device_has_them() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let curves = every_kind(&mut Rng::new(109), 3, 6, 1.0, 0.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(50).unwrap()).unwrap();
    let t0 = std::time::Instant::now();
    run(&mut ctx, &table, false);
    let wall = t0.elapsed().as_secs_f64();
    let has = ctx.device().features().contains(wgpu::Features::TIMESTAMP_QUERY);
    match ctx.last_kernel_seconds() {
        Some(k) => assert!(has && k > 0.0 && k <= wall, "kernel {k} s, wall {wall} s"),
        None => assert!(!has, "the device has timestamps but none were read"),
    }
}

#[test]
fn an_empty_batch_writes_nothing_and_succeeds() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let table = SegmentTable::new(&[], Sampling::uniform(4).unwrap()).unwrap();
    assert_eq!(table.samples, 0);
    ctx.evaluate(&table, &mut [], None).unwrap();
}

#[test]
fn two_runs_are_bitwise_identical() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(104);
    let curves = every_kind(&mut rng, 3, 10, 50.0, -20.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(21).unwrap()).unwrap();
    let a = run(&mut ctx, &table, true);
    let b = run(&mut ctx, &table, true);
    assert_eq!(a.0.iter().map(|v| v.to_array().map(f32::to_bits)).collect::<Vec<_>>(), b.0.iter().map(|v| v.to_array().map(f32::to_bits)).collect::<Vec<_>>());
    assert_eq!(a.1, b.1);
}

#[test]
fn a_batch_beyond_two_to_the_24_samples_is_exact_in_t_and_chunked() {
    // Lavapipe's binding limit (128 MiB = 8 M vec4) on every device, so the
    // batch spans chunks on hardware with larger bindings too.
    let limit = 8 << 20;
    let Some(mut ctx) = context(GpuOptions { max_chunk_samples: Some(limit), ..GpuOptions::default() }) else { return };
    let mut rng = Rng::new(105);
    // 64 segments × 300 000 samples = 19.2 M samples > 2^24: more than one
    // 8 M-sample chunk on lavapipe, and t = j/n must stay exact per segment.
    let pts = rng.points(65, 3, 10.0);
    let curve = Curve::catmull_rom(&pts, splajn::CardinalEnds::Duplicate).unwrap();
    let sampling = Sampling::uniform(300_000).unwrap();
    let curves = [curve];
    let table = SegmentTable::new(&curves, sampling).unwrap();
    assert!(table.samples > 1 << 24);
    assert!(table.samples > 2 * limit, "the batch must span at least three chunks");
    let (pos, _) = run(&mut ctx, &table, false);
    // Check every 97th sample (and the last) against f64, the rest against the CPU mirror.
    let c = &curves[0];
    let mut checked = 0;
    for (k, (i, t)) in sampling.params(c.segment_count()).enumerate() {
        if k % 97 == 0 || k + 1 == table.samples {
            let unit = F32_UNIT * c.segments()[i].scale();
            let e = (pos[k].as_dvec4() - c.segments()[i].position(t)).abs().max_element() / unit;
            assert!(e <= GPU_K, "sample {k}: {e} units");
            checked += 1;
        }
    }
    assert!(checked > 190_000);
    let mut mirror = vec![Vec4::ZERO; table.samples];
    cpu::evaluate(&table, &mut mirror, None).unwrap();
    let worst = pos.iter().zip(&mirror).map(|(a, b)| (*a - *b).abs().max_element()).fold(0.0, f32::max);
    assert!(worst < 1e-3, "GPU vs mirror {worst}");
}

/// A caller's storage buffer for `samples` vec4 samples (`extra` usages besides).
fn storage_buffer(ctx: &GpuContext, label: &str, samples: usize, extra: wgpu::BufferUsages) -> wgpu::Buffer {
    let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | extra;
    ctx.device().create_buffer(&wgpu::BufferDescriptor { label: Some(label), size: (samples * 16) as u64, usage, mapped_at_creation: false })
}

/// The vec4 samples a caller's buffer holds, read back.
fn read_back(ctx: &GpuContext, buffer: &wgpu::Buffer) -> Vec<Vec4> {
    let (device, bytes) = (ctx.device(), buffer.size());
    let staging = device.create_buffer(&wgpu::BufferDescriptor { label: Some("test readback"), size: bytes, usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
    ctx.queue().submit([enc.finish()]);
    staging.slice(..).map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let samples = bytemuck::cast_slice(&staging.slice(..).get_mapped_range().unwrap()).to_vec();
    samples
}

#[test]
fn outputs_can_stay_on_the_gpu_in_caller_buffers() {
    let Some(mut ctx) = context(GpuOptions { max_chunk_samples: Some(512), ..GpuOptions::default() }) else { return };
    let mut rng = Rng::new(106);
    let curves = every_kind(&mut rng, 3, 5, 1.0, 0.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(11).unwrap()).unwrap();
    let (want, _) = run(&mut ctx, &table, false);
    let target = storage_buffer(&ctx, "test vertex buffer", table.samples, wgpu::BufferUsages::VERTEX);
    ctx.evaluate_to_buffers(&table, &target, None).unwrap();
    assert_eq!(read_back(&ctx, &target), want);
}

/// Caller buffers with a chunk whose rows end off the 256-byte alignment:
/// an arc-length plan leaves most rows empty, so 16 rows can hold fewer
/// than 16 samples and the row limit cuts a chunk after 3 samples. The
/// next chunk's binding starts on the alignment below it and the shader
/// writes past the samples before it.
#[test]
fn caller_buffers_take_chunks_that_end_off_the_alignment() {
    use splajn::{CardinalEnds, Plan};
    let Some(mut ctx) = context(GpuOptions { max_chunk_segments: Some(16), ..GpuOptions::default() }) else { return };
    let mut rng = Rng::new(109);
    let curves: Vec<Curve> = (0..9).map(|_| Curve::catmull_rom(&rng.points(41, 3, 1.0), CardinalEnds::Duplicate).unwrap()).collect();
    let plan = Plan::arc_length(5).unwrap();
    let table = SegmentTable::planned(curves.iter().map(|c| (c, &plan))).unwrap();
    // The chunks the context makes of it (its sample limit is far above).
    let chunks = splajn::gpu::chunk::plan(&table.segments, table.samples, 1 << 20, 16);
    assert!(chunks.iter().any(|c| c.samples.start % 16 != 0), "some chunk must start off the alignment: {chunks:?}");
    let (want, want_v) = run(&mut ctx, &table, true);
    let empty = wgpu::BufferUsages::empty();
    let (target, target_v) = (storage_buffer(&ctx, "test positions", table.samples, empty), storage_buffer(&ctx, "test velocities", table.samples, empty));
    ctx.evaluate_to_buffers(&table, &target, Some(&target_v)).unwrap();
    assert_eq!(read_back(&ctx, &target), want);
    assert_eq!(read_back(&ctx, &target_v), want_v.unwrap());
}

/// The same, where the chunk after one that the row limit cut off the
/// alignment is as long as a binding may be (8 M samples on lavapipe):
/// bound from the alignment below its start, it must still fit. An
/// arc-length curve of 130 002 segments (more rows than a chunk binds)
/// and one of 90 000 samples a segment (found by review).
#[test]
fn caller_buffers_take_a_full_chunk_after_an_unaligned_one() {
    use splajn::{CardinalEnds, Plan};
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(110);
    let curves = [Curve::catmull_rom(&rng.points(130_003, 3, 1.0), CardinalEnds::Duplicate).unwrap(), Curve::catmull_rom(&rng.points(103, 3, 1.0), CardinalEnds::Duplicate).unwrap()];
    let plans = [Plan::arc_length(5).unwrap(), Plan::uniform(90_000).unwrap()];
    let table = SegmentTable::planned(curves.iter().zip(&plans)).unwrap();
    let binding = ctx.limits().max_storage_buffer_binding_size as usize / 16;
    assert!(table.samples > binding && table.segments.len() > 130_000);
    let (want, _) = run(&mut ctx, &table, false);
    let target = storage_buffer(&ctx, "test positions", table.samples, wgpu::BufferUsages::empty());
    ctx.evaluate_to_buffers(&table, &target, None).unwrap();
    // (Not assert_eq: a failure would print millions of samples.)
    assert!(read_back(&ctx, &target) == want, "the caller's buffer differs from the readback");
}

#[test]
fn packed_readback_holds_the_vec4_components() {
    let Some(mut ctx) = context(GpuOptions { max_chunk_samples: Some(1000), ..GpuOptions::default() }) else { return };
    let curves = every_kind(&mut Rng::new(108), 3, 5, 1.0, 0.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(9).unwrap()).unwrap();
    let (want, want_v) = run(&mut ctx, &table, true);
    let (mut p, mut v) = (vec![0.0f32; table.samples * 3], vec![0.0f32; table.samples * 3]);
    ctx.evaluate_packed(&table, 3, &mut p, Some(&mut v)).unwrap();
    let want_v = want_v.unwrap();
    for k in 0..table.samples {
        assert_eq!(&p[3 * k..3 * k + 3], &want[k].to_array()[..3]);
        assert_eq!(&v[3 * k..3 * k + 3], &want_v[k].to_array()[..3]);
    }
}

#[test]
fn wrong_sizes_and_usages_are_errors_not_panics() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let curves = every_kind(&mut Rng::new(107), 2, 4, 1.0, 0.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(4).unwrap()).unwrap();
    let mut short = vec![Vec4::ZERO; table.samples - 1];
    assert!(matches!(ctx.evaluate(&table, &mut short, None), Err(GpuError::Spline(_))));
    let small = ctx.device().create_buffer(&wgpu::BufferDescriptor {
        label: Some("too small"),
        size: 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    assert!(matches!(ctx.evaluate_to_buffers(&table, &small, None), Err(GpuError::Buffer(_))));
    let no_storage = ctx.device().create_buffer(&wgpu::BufferDescriptor {
        label: Some("no storage usage"),
        size: (table.samples * 16) as u64,
        usage: wgpu::BufferUsages::VERTEX,
        mapped_at_creation: false,
    });
    assert!(matches!(ctx.evaluate_to_buffers(&table, &no_storage, None), Err(GpuError::Buffer(_))));
    // The context still works afterwards.
    let mut ok = vec![Vec4::ZERO; table.samples];
    ctx.evaluate(&table, &mut ok, None).unwrap();
}

#[test]
fn a_buffer_of_another_instance_that_names_one_of_the_contexts_own_is_refused() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let Some(other) = context(GpuOptions::default()) else { return };
    let curves = every_kind(&mut Rng::new(108), 2, 4, 1.0, 0.0);
    let table = SegmentTable::new(&curves, Sampling::uniform(4).unwrap()).unwrap();
    // The context's own buffers exist once it has evaluated; the other
    // instance's first buffers have their ids (bound as the bases, the
    // rows: wrong errors about them, or samples written into them).
    let (want, _) = run(&mut ctx, &table, false);
    let mine = storage_buffer(&ctx, "mine", table.samples, wgpu::BufferUsages::empty());
    let refused = GpuError::Buffer("is not a buffer of this context's device: it comes from another wgpu instance (create it with GpuContext::device, or hand its device to GpuContext::from_device)".into());
    // Kept, so that each next one takes a new id.
    let foreign: Vec<wgpu::Buffer> = (0..3).map(|_| storage_buffer(&other, "foreign", table.samples, wgpu::BufferUsages::empty())).collect();
    for f in &foreign {
        assert_eq!(ctx.evaluate_to_buffers(&table, f, None), Err(refused.clone()));
        assert_eq!(ctx.evaluate_to_buffers(&table, &mine, Some(f)), Err(refused.clone()));
    }
    // The context still works afterwards.
    ctx.evaluate_to_buffers(&table, &mine, None).unwrap();
    assert_eq!(read_back(&ctx, &mine), want);
}

/// The f32 arc-length placement bound, in units of 2⁻²⁴ times the
/// segment's speed bound: the one `tests/sampling_plans.rs` measures on
/// the CPU mirror of the same algorithm (the sample lies that far along
/// the curve from its target, so its position is off by at most that).
const F32_ARC_K: f64 = 8.0;

/// The largest length of the Bézier control points of `p'` (a bound on
/// the speed).
fn speed_bound(s: &splajn::Segment) -> f64 {
    let b = s.bezier();
    (0..3).map(|j| ((b[j + 1] - b[j]) * 3.0).length()).fold(f64::MIN_POSITIVE, f64::max)
}

/// A planned sample's position tolerance on `seg`: the evaluation's, plus
/// the placement error along the curve for the plans that solve for t.
fn plan_tolerance(seg: &splajn::Segment, by_length: bool) -> f64 {
    GPU_K * F32_UNIT * seg.scale() + if by_length { F32_ARC_K * F32_UNIT * speed_bound(seg) } else { 0.0 }
}

#[test]
fn gpu_matches_the_f64_reference_for_every_sampling_plan() {
    use splajn::Plan;
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(300);
    let mut worst = 0.0f64;
    // Long rows too (one segment with more samples than a chunk binds).
    let small_chunks = GpuOptions { max_chunk_samples: Some(1000), ..GpuOptions::default() };
    let Some(mut chunked) = context(small_chunks) else { return };
    for (dim, n, scale, center) in [(2, 5, 1.0, 0.0), (3, 9, 100.0, 0.0), (4, 6, 1.0, 1e6), (3, 12, 1e-3, 0.0), (3, 6, 1e20, 0.0)] {
        let mut curves = every_kind(&mut rng, dim, n, scale, center);
        // At 10²⁰ (speeds whose squares overflow f32) some kinds' phantom
        // points overflow f32 themselves: an error, tested elsewhere.
        curves.retain(|c| SegmentTable::new(std::slice::from_ref(c), Sampling::uniform(1).unwrap()).is_ok());
        let plans: Vec<Plan> = curves
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let length: f64 = c.segments().iter().map(splajn::arclength::segment_length).sum();
                let k = c.segment_count() as f64;
                match i % 5 {
                    0 => Plan::arc_length(7 + 40 * (i as u32 % 3)).unwrap(),
                    1 => Plan::spacing(length / 13.7).unwrap(),
                    2 => Plan::at(vec![k, 0.0, 0.37 * k, 0.5, k - 1e-3]).unwrap(),
                    3 => Plan::tolerance(1e-3 * length, 64).unwrap(),
                    _ => Plan::uniform(5).unwrap(),
                }
            })
            .collect();
        let table = SegmentTable::planned(curves.iter().zip(&plans)).unwrap();
        let mut cpu_pos = vec![Vec4::NAN; table.samples];
        cpu::evaluate(&table, &mut cpu_pos, None).unwrap();
        for ctx in [&mut ctx, &mut chunked] {
            let (pos, vel) = run(ctx, &table, true);
            let (pos, vel) = (pos, vel.unwrap());
            let mut k = 0;
            for (ci, (c, plan)) in curves.iter().zip(&plans).enumerate() {
                for (j, (i, t)) in c.params(plan).unwrap().into_iter().enumerate() {
                    let seg = &c.segments()[i];
                    let by_length = plan.by_length();
                    let tol = plan_tolerance(seg, by_length);
                    // The GPU, and its CPU mirror on the same rows.
                    for (what, got) in [("gpu", pos[k]), ("cpu", cpu_pos[k])] {
                        let e = (got.as_dvec4() - seg.position(t)).abs().max_element();
                        assert!(e <= tol, "{what}: curve {ci} sample {j} ({plan:?}, segment {i}, t {t}): error {e:e} > {tol:e}");
                        worst = worst.max(e / tol);
                    }
                    if !by_length {
                        // Exact t: the derivatives too.
                        let ev = (vel[k].as_dvec4() - seg.velocity(t)).abs().max_element();
                        assert!(ev <= GPU_K * F32_UNIT * seg.velocity_scale(), "curve {ci} sample {j}: velocity error {ev:e}");
                    }
                    k += 1;
                }
            }
            assert_eq!(k, table.samples);
        }
    }
    eprintln!("worst error {worst:.3} of the tolerance");
}

/// Arc-length plans with few samples on long curves leave thousands of
/// empty rows between samples. An invocation stepped over them one by
/// one, and on lavapipe one that stepped over about 65536 in all wrote
/// nothing for its later samples (zeros, or another row's positions,
/// silently): 10 curves of 7000 segments with 5 samples each lost them.
#[test]
fn sparse_arc_length_samples_across_many_empty_rows() {
    use splajn::{CardinalEnds, Plan};
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut rng = Rng::new(77);
    let curves: Vec<Curve> = (0..10).map(|_| Curve::catmull_rom(&rng.points(7001, 3, 1.0), CardinalEnds::Duplicate).unwrap()).collect();
    let plan = Plan::arc_length(5).unwrap();
    let table = SegmentTable::planned(curves.iter().map(|c| (c, &plan))).unwrap();
    assert!(table.segments.len() > 65536 && table.samples == 50);
    let (pos, _) = run(&mut ctx, &table, false);
    let mut k = 0;
    for (ci, c) in curves.iter().enumerate() {
        for (j, (i, t)) in c.params(&plan).unwrap().into_iter().enumerate() {
            let seg = &c.segments()[i];
            let tol = plan_tolerance(seg, true);
            let e = (pos[k].as_dvec4() - seg.position(t)).abs().max_element();
            assert!(e <= tol, "curve {ci} sample {j} (segment {i}, t {t}): error {e:e} > {tol:e}; got {}", pos[k]);
            k += 1;
        }
    }
}

/// Adaptive tessellation's count and prefix-sum passes on the GPU give
/// the CPU twin's rows exactly (counts, divisors, first samples) on every
/// kind at several scales and on a groom's 310 000 rows (over a thousand
/// scan blocks, several tiles of block totals), in one chunk of rows or
/// in many; the evaluation kernel then emits the f64 reference's samples
/// at those rows' parameters.
#[test]
fn adaptive_counts_on_the_gpu_are_the_cpus() {
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let Some(mut chunked) = context(GpuOptions { max_chunk_segments: Some(1000), ..GpuOptions::default() }) else { return };
    let mut rng = Rng::new(77);
    let mut curves: Vec<Curve> = Vec::new();
    for (dim, scale, center) in [(2, 1.0, 0.0), (3, 100.0, 0.0), (4, 1.0, 1e6), (3, 1e-3, 0.0)] {
        curves.extend(every_kind(&mut rng, dim, 9, scale, center));
    }
    curves.extend(splajn::workload::hair(10_000, 32));
    let uniform = SegmentTable::new(&curves, Sampling::uniform(3).unwrap()).unwrap();
    for eps in [1e-2, 1e-3, 3e-5] {
        let plan = splajn::Plan::tolerance(eps, 64).unwrap();
        let splajn::Plan::Tolerance(tolerance) = plan.clone() else { unreachable!() };
        let twin = SegmentTable::planned(curves.iter().map(|c| (c, &plan))).unwrap();
        for ctx in [&mut ctx, &mut chunked] {
            let adapted = ctx.adapt(&uniform, &tolerance).unwrap();
            let differ = adapted.segments.iter().zip(&twin.segments).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "eps {eps}: {differ} of {} rows differ from the CPU twin's", twin.segments.len());
            assert_eq!((adapted.samples, &adapted.curves), (twin.samples, &twin.curves));
        }
        // Emitted: the evaluation of the adapted rows, against the f64
        // reference at the same parameters (the first 80 curves, every kind).
        let adapted = ctx.adapt(&uniform, &tolerance).unwrap();
        let (pos, _) = run(&mut ctx, &adapted, false);
        for (ci, c) in curves.iter().enumerate().take(80) {
            let r = adapted.curves[ci];
            let (want, _) = c.sample_plan(&plan).unwrap();
            for (j, (i, _)) in c.params(&plan).unwrap().into_iter().enumerate() {
                let unit = F32_UNIT * c.segments()[i].scale().max(f64::MIN_POSITIVE);
                let e = (pos[r.first_sample + j].as_dvec4() - want[j]).abs().max_element() / unit;
                assert!(e <= GPU_K, "eps {eps}, curve {ci} sample {j}: {e:.1} units");
            }
        }
    }
}

/// The GPU's twin of tests/table_edits.rs: a table edited by hand into
/// contradiction is an error before anything is dispatched, never a
/// panic, and the context goes on working.
#[test]
fn edited_tables_are_errors_on_the_gpu_too() {
    use common::{edit_table, table_of_every_plan};
    use std::panic::{catch_unwind, AssertUnwindSafe};
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let mut r = Rng::new(12);
    let mut refused = 0;
    for case in 0..300 {
        let mut t = table_of_every_plan();
        let what: Vec<String> = (0..1 + case % 3).map(|_| edit_table(&mut t, &mut r)).collect();
        let n = t.samples.min(1 << 16);
        let mut pos = vec![Vec4::ZERO; n];
        match catch_unwind(AssertUnwindSafe(|| ctx.evaluate(&t, &mut pos, None))) {
            Err(_) => panic!("case {case}: evaluating after {what:?} panicked"),
            Ok(Err(GpuError::Spline(splajn::SplineError::InvalidTable(_) | splajn::SplineError::OutputLength { .. }))) => refused += 1,
            Ok(Err(e)) => panic!("case {case}: after {what:?}, an error that is not about the table: {e}"),
            Ok(Ok(())) => assert!(t.check().is_ok(), "case {case}: {what:?} evaluated though the check refuses it"),
        }
    }
    assert!(refused > 150, "refused {refused}");
    let t = table_of_every_plan();
    let mut ok = vec![Vec4::ZERO; t.samples];
    ctx.evaluate(&t, &mut ok, None).unwrap();
}

/// Tables the library builds pass the GPU path's table check, with the
/// CPU's bytes: a curve of an empty "at" plan first (no rows, and no
/// plans yet before it) and, under keep_going, a left-out curve of width 1
/// (no rows, its input's width). Both were refused as inconsistent on the
/// GPU while the CPU ran them (found by review).
#[test]
fn tables_with_empty_and_left_out_curves_pass_the_gpu_check() {
    use splajn::batch::{Batch, Engine, StreamOptions};
    use splajn::io::encode::{self, Precision};
    use splajn::io::spec::{self, SpecCurves};
    let Some(mut ctx) = context(GpuOptions::default()) else { return };
    let text = r#"{"curves": [
        {"kind": "catmull-rom", "sampling": {"at": []}, "points": [[0, 0], [1, 1], [2, 0], [3, 1]]},
        {"kind": "catmull-rom", "samples_per_segment": 3, "points": [[0], [1], [2]]},
        {"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0], [1, 1], [2, 0]]}]}"#;
    let curves = spec::parse(text).unwrap().curves;
    let source = SpecCurves::keep_going(&curves).unwrap();
    let (batch, failures) = Batch::keep_going(&source).unwrap();
    assert_eq!(failures.iter().map(|f| f.curve).collect::<Vec<_>>(), [1], "the curve of width 1 is left out");
    let csv = encode::Csv { derivatives: true, second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 };
    let options = StreamOptions { derivatives: true, ..StreamOptions::DEFAULT };
    let mut on_cpu = Vec::new();
    encode::write(&batch, &Engine::Cpu, &csv, options, &mut on_cpu, &mut |_| {}).unwrap();
    let mut on_gpu = Vec::new();
    encode::write(&batch, &Engine::Gpu(std::sync::Mutex::new(&mut ctx)), &csv, options, &mut on_gpu, &mut |_| {}).unwrap();
    assert_eq!(String::from_utf8(on_gpu).unwrap(), String::from_utf8(on_cpu.clone()).unwrap());
    assert_eq!(String::from_utf8(on_cpu).unwrap().lines().count(), 1 + 2 * 4 + 1, "a header and the last curve's samples");
    // And the planned table of the same empty plan, first.
    let pts = splajn::Points::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]]).unwrap();
    let c = Curve::catmull_rom(&pts, splajn::CardinalEnds::Duplicate).unwrap();
    let (empty, three) = (splajn::Plan::at(vec![]).unwrap(), splajn::Plan::uniform(3).unwrap());
    let table = SegmentTable::planned([(&c, &empty), (&c, &three)]).unwrap();
    table.check().unwrap();
    let mut pos = vec![Vec4::ZERO; table.samples];
    ctx.evaluate(&table, &mut pos, None).unwrap();
}
