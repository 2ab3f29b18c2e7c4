//! The GPU's write ceiling for the evaluator's output: a kernel that only
//! stores a constant per sample, with the evaluator's mapping of samples to
//! invocations. Benchmarks compare the evaluator with it in the same run.

use bytemuck::{Pod, Zeroable};
use std::time::Instant;

use super::{chunk, shader, GpuContext, GpuError, GpuResult};

/// Keep in sync with `FillParams` in `shaders/fill.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct FillParams {
    /// Samples to write.
    pub sample_count: u32,
    /// Samples per invocation, as the evaluator's.
    pub samples_per_invocation: u32,
    /// Invocations per row of the 2-D dispatch grid.
    pub grid_width: u32,
    /// Non-zero: neighbouring invocations write neighbouring samples.
    pub interleave: u32,
}

/// The fill pipeline on a context's device.
pub struct FillKernel {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
}

impl FillKernel {
    /// Compiles the fill shader on `ctx`'s device.
    pub fn new(ctx: &GpuContext) -> Self {
        let device = ctx.device();
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("splajn fill.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shader::fill_source().into()),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry { binding, visibility: wgpu::ShaderStages::COMPUTE, ty, count: None };
        let buffer = |ty| wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splajn fill bind group layout"),
            entries: &[entry(0, buffer(wgpu::BufferBindingType::Uniform)), entry(1, buffer(wgpu::BufferBindingType::Storage { read_only: false }))],
        });
        let pipeline = super::compute_pipeline(device, "splajn fill", &module, &layout);
        let params = super::uniform_buffer(device, "splajn fill params", std::mem::size_of::<FillParams>());
        FillKernel { pipeline, layout, params }
    }

    /// Fills the first `samples` vec4 of `target` (STORAGE usage) in
    /// binding-sized chunks, waiting for each; returns the wall time.
    /// `target` must come from `ctx`'s device, as for
    /// [`GpuContext::evaluate_to_buffers`].
    pub fn run(&self, ctx: &GpuContext, target: &wgpu::Buffer, samples: usize) -> GpuResult<f64> {
        let (device, queue) = (ctx.device(), ctx.queue());
        if target.size() < (samples * 16) as u64 {
            return Err(GpuError::Buffer(format!("holds {} bytes, the fill needs {}", target.size(), samples * 16)));
        }
        ctx.check_foreign(target)?;
        if *target == self.params {
            return Err(GpuError::Buffer(super::FOREIGN_BUFFER.into()));
        }
        let l = device.limits();
        let max = ((l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize / 16) / chunk::SAMPLE_ALIGN * chunk::SAMPLE_ALIGN).max(chunk::SAMPLE_ALIGN);
        let (spi, interleave) = ctx.sample_mapping();
        let start = Instant::now();
        let mut at = 0;
        while at < samples {
            let n = (samples - at).min(max);
            let (gx, gy) = chunk::grid((n as u32).div_ceil(spi), l.max_compute_workgroups_per_dimension);
            let p = FillParams { sample_count: n as u32, samples_per_invocation: spi, grid_width: gx * chunk::WORKGROUP_SIZE, interleave: u32::from(interleave) };
            queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&p));
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("splajn fill bind group"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: self.params.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: super::binding(target, (at * 16) as u64, (n * 16) as u64) },
                ],
            });
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("splajn fill") });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("splajn fill pass"), timestamp_writes: None });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            let index = queue.submit([encoder.finish()]);
            ctx.wait(Some(index))?;
            at += n;
        }
        Ok(start.elapsed().as_secs_f64())
    }
}
