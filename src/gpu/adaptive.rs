//! Adaptive tessellation's count and prefix-sum passes on the GPU
//! (`shaders/adaptive.wgsl`, docs/gpu.md#adaptive): each row's sample
//! count for a chord-error tolerance, then each row's first sample by a
//! GPU scan of the counts. The evaluation kernel emits the samples of the
//! rows that come out ([`GpuContext::evaluate`] and the others).

use bytemuck::{Pod, Zeroable};

use super::{binding, shader, uniform_buffer, GpuContext, GpuResult, Scopes};
use crate::adaptive::Tolerance;
use crate::error::SplineError;
use crate::sampling::MAX_SAMPLES;
use crate::table::{GpuBasis, GpuSegment, SegmentTable};

/// Rows per workgroup of every pass, and per block of the scan.
const SCAN_BLOCK: usize = 256;

/// The uniform of the passes. Keep in sync with `AdaptParams` in
/// `shaders/adaptive.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct AdaptParams {
    /// Rows in the chunk.
    pub rows: u32,
    /// `1 / (8ε)`, [`Tolerance::scale`].
    pub scale: f32,
    /// The most samples of a row.
    pub max_per_segment: u32,
    /// Always 0 (see the shader).
    pub never: u32,
    /// Blocks of [`SCAN_BLOCK`] rows.
    pub blocks: u32,
    /// Workgroups per row of the 2-D grid.
    pub grid_width: u32,
    /// [`Tolerance::limit`].
    pub limit: f32,
    /// Padding to 16-byte uniform alignment.
    pub _pad: u32,
}

/// The passes' pipelines, built on first use.
pub(super) struct Pipelines {
    layout: wgpu::BindGroupLayout,
    count: wgpu::ComputePipeline,
    scan_blocks: wgpu::ComputePipeline,
    scan_totals: wgpu::ComputePipeline,
    add_offsets: wgpu::ComputePipeline,
    params: wgpu::Buffer,
}

impl Pipelines {
    /// The uniform buffer of the passes' parameters.
    pub(super) fn params(&self) -> &wgpu::Buffer {
        &self.params
    }

    fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("splajn adaptive.wgsl"), source: wgpu::ShaderSource::Wgsl(shader::adaptive_source().into()) });
        let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let storage = |read_only| wgpu::BufferBindingType::Storage { read_only };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splajn adaptive bind group layout"),
            entries: &[entry(0, wgpu::BufferBindingType::Uniform), entry(1, storage(false)), entry(2, storage(true)), entry(3, storage(false)), entry(4, storage(false)), entry(5, storage(false))],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("splajn adaptive pipeline layout"), bind_group_layouts: &[Some(&layout)], immediate_size: 0 });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("splajn adaptive {entry}")),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Pipelines {
            count: pipeline("count"),
            scan_blocks: pipeline("scan_blocks"),
            scan_totals: pipeline("scan_totals"),
            add_offsets: pipeline("add_offsets"),
            params: uniform_buffer(device, "splajn adaptive params", std::mem::size_of::<AdaptParams>()),
            layout,
        }
    }
}

impl GpuContext {
    /// The rows of `table` with each row's sample count for `tolerance`
    /// and its first sample, counted and prefix-summed on the GPU: the
    /// table that [`crate::Plan::Tolerance`] gives on the CPU, with the
    /// same counts (tested), ready for the evaluators to emit its samples
    /// ([`GpuContext::evaluate`], [`GpuContext::evaluate_to_buffers`]).
    ///
    /// `table` must be sampled uniformly in `t` (as [`SegmentTable::new`]
    /// builds it, any samples per segment): a curve's last row is the one
    /// with a sample more than its divisor. The rows go to the GPU in
    /// chunks that fit a storage binding; their first samples come back (4
    /// bytes a row), and the samples do not exist until they are evaluated.
    pub fn adapt(&mut self, table: &SegmentTable, tolerance: &Tolerance) -> GpuResult<SegmentTable> {
        self.check_health()?;
        table.check()?;
        if !table.plans.is_empty() {
            return Err(SplineError::InvalidSampling { what: "adaptive counts start from rows sampled uniformly in t (a table without plans)", value: table.plans.len() as f64 }.into());
        }
        let mut out = table.clone();
        if table.segments.is_empty() {
            return Ok(out);
        }
        let device = self.device.clone();
        if self.adaptive.is_none() {
            self.adaptive = Some(Pipelines::new(&device));
        }
        let pipelines = self.adaptive.as_ref().expect("just built");
        let limits = device.limits();
        let row_size = std::mem::size_of::<GpuSegment>();
        let binding_rows = (limits.max_storage_buffer_binding_size.min(limits.max_buffer_size) as usize / row_size).max(1);
        // Each chunk's counts sum in u32.
        let sum_rows = (u32::MAX / (tolerance.max_per_segment() + 1)) as usize;
        let max_dim = self.max_dim() as usize;
        let per_chunk = binding_rows.min(sum_rows).min(self.options.max_chunk_segments.unwrap_or(usize::MAX)).min(max_dim * max_dim * SCAN_BLOCK).max(1);
        let scopes = Scopes::push(&device);
        let result = (|| -> GpuResult<()> {
            let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
            let buffer = |label: &str, size: usize, usage: wgpu::BufferUsages| device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size: size.max(16) as u64, usage, mapped_at_creation: false });
            let largest = per_chunk.min(table.segments.len());
            let rows = buffer("splajn adaptive rows", largest * row_size, usage);
            let bases = buffer("splajn adaptive bases", std::mem::size_of_val(table.bases.as_slice()), usage);
            let firsts = buffer("splajn adaptive firsts", largest * 4, usage);
            let blocks_most = largest.div_ceil(SCAN_BLOCK);
            let block_sums = buffer("splajn adaptive block sums", blocks_most * 4, usage);
            let total = buffer("splajn adaptive total", 16, usage);
            let staging = buffer("splajn adaptive readback", largest * 4 + 16, wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST);
            self.queue.write_buffer(&bases, 0, bytemuck::cast_slice::<GpuBasis, u8>(&table.bases));
            let mut carry: u64 = 0;
            for start in (0..table.segments.len()).step_by(per_chunk) {
                let chunk = &table.segments[start..(start + per_chunk).min(table.segments.len())];
                let n = chunk.len();
                let blocks = n.div_ceil(SCAN_BLOCK);
                let gx = blocks.min(max_dim);
                let gy = blocks.div_ceil(gx);
                let params = AdaptParams { rows: n as u32, scale: tolerance.scale(), max_per_segment: tolerance.max_per_segment(), never: 0, blocks: blocks as u32, grid_width: gx as u32, limit: tolerance.limit(), _pad: 0 };
                self.queue.write_buffer(&pipelines.params, 0, bytemuck::bytes_of(&params));
                self.queue.write_buffer(&rows, 0, bytemuck::cast_slice(chunk));
                let bytes = std::mem::size_of_val(chunk) as u64;
                let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("splajn adaptive bind group"),
                    layout: &pipelines.layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 0, resource: pipelines.params.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 1, resource: binding(&rows, 0, bytes) },
                        wgpu::BindGroupEntry { binding: 2, resource: bases.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 3, resource: binding(&firsts, 0, (n * 4) as u64) },
                        wgpu::BindGroupEntry { binding: 4, resource: binding(&block_sums, 0, (blocks * 4) as u64) },
                        wgpu::BindGroupEntry { binding: 5, resource: total.as_entire_binding() },
                    ],
                });
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("splajn adaptive") });
                {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("splajn adaptive passes"), timestamp_writes: None });
                    pass.set_bind_group(0, &bind, &[]);
                    // Count, scan each block, scan the blocks' totals, add them back.
                    for (pipeline, grid) in [(&pipelines.count, (gx, gy)), (&pipelines.scan_blocks, (gx, gy)), (&pipelines.scan_totals, (1, 1)), (&pipelines.add_offsets, (gx, gy))] {
                        pass.set_pipeline(pipeline);
                        pass.dispatch_workgroups(grid.0 as u32, grid.1 as u32, 1);
                    }
                }
                // Only the first samples come back (4 bytes a row, not the
                // row's 96): each row's count is the gap to the next.
                let firsts_bytes = (n * 4) as u64;
                encoder.copy_buffer_to_buffer(&firsts, 0, &staging, 0, firsts_bytes);
                encoder.copy_buffer_to_buffer(&total, 0, &staging, firsts_bytes, 4);
                let index = self.queue.submit([encoder.finish()]);
                let slice = staging.slice(..firsts_bytes + 4);
                self.map_read(&slice, Some(index))?;
                let chunk_total = {
                    let view = slice.get_mapped_range().map_err(|e| super::GpuError::Map(e.to_string()))?;
                    let firsts: &[u32] = bytemuck::cast_slice(&view[..firsts_bytes as usize]);
                    let total = u32::from_le_bytes(view[firsts_bytes as usize..firsts_bytes as usize + 4].try_into().expect("4 bytes"));
                    // Each row's count up to the next row's first sample (the
                    // chunk's total after its last); a curve's last row keeps
                    // its end sample beyond its divisor. The chunk's first
                    // samples follow the chunks before.
                    for (k, (o, i)) in out.segments[start..start + n].iter_mut().zip(chunk).enumerate() {
                        let end = u32::from(i.count > i.divisor);
                        // A count below 1 (or the end sample) would be a broken scan.
                        let count = firsts.get(k + 1).copied().unwrap_or(total).checked_sub(firsts[k]).filter(|&c| c > end);
                        let Some(count) = count else { return Err(super::GpuError::Internal(format!("the adaptive scan gave row {} no samples", start + k))) };
                        *o = GpuSegment { first_sample: (carry + u64::from(firsts[k])) as u32, count, divisor: count - end, ..*i };
                    }
                    u64::from(total)
                };
                staging.unmap();
                carry += chunk_total;
                if carry > MAX_SAMPLES {
                    return Err(SplineError::TooManySamples { samples: carry, max: MAX_SAMPLES }.into());
                }
                self.check_health()?;
            }
            out.samples = carry as usize;
            Ok(())
        })();
        // The scopes' error first: it causes any failure after it.
        let popped = scopes.pop();
        popped.and(result)?;
        // Each curve's samples: its rows' (a curve without rows has none).
        let mut next = 0;
        for c in &mut out.curves {
            let rows = &out.segments[c.first_row..c.first_row + c.rows];
            c.first_sample = rows.first().map_or(next, |r| r.first_sample as usize);
            c.samples = rows.iter().map(|r| r.count as usize).sum();
            next = c.first_sample + c.samples;
        }
        Ok(out)
    }
}
