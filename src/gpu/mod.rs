//! Step 4 on the GPU: a WGSL compute shader evaluates the segment table.
//!
//! [`GpuContext`] owns the device, the pipeline and the reused buffers; it
//! is created once ([`GpuContext::new`] picks an adapter, or
//! [`GpuContext::from_device`] takes the caller's). Every wgpu error becomes
//! a [`GpuError`]: operations run inside error scopes, an uncaptured-error
//! handler records what escapes them, and device loss is watched.

mod adaptive;
pub mod ceiling;
pub mod chunk;
pub mod compact;
pub mod layout;
pub mod shader;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use glam::Vec4;
use thiserror::Error;

use crate::error::SplineError;
use crate::table::{panel_range, GpuBasis, GpuPlan, GpuSegment, SegmentTable};
use layout::{Params, FLAG_PLANS, FLAG_VELOCITY};

/// What can go wrong on the GPU path.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum GpuError {
    /// No adapter at all (no driver, or none that wgpu can use).
    #[error("no GPU adapter found (on Linux, install Mesa's lavapipe: apt-get install mesa-vulkan-drivers)")]
    NoAdapter,
    /// `WGPU_ADAPTER_NAME` named an adapter that is not there.
    #[error("no adapter named like {wanted:?}; found: {found:?}")]
    AdapterNotFound {
        /// The name asked for.
        wanted: String,
        /// The adapters there are.
        found: Vec<String>,
    },
    /// The adapter refused the device.
    #[error("could not create a device on {adapter}: {reason}")]
    RequestDevice {
        /// The adapter.
        adapter: String,
        /// Why.
        reason: String,
    },
    /// wgpu reported a validation error (a bug, or a limit exceeded).
    #[error("GPU validation error: {0}")]
    Validation(String),
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// An internal error of the driver.
    #[error("GPU internal error: {0}")]
    Internal(String),
    /// The device was lost.
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// Mapping a buffer for readback failed.
    #[error("mapping the readback buffer failed: {0}")]
    Map(String),
    /// The GPU did not finish in time.
    #[error("the GPU did not finish within {0:?}")]
    Timeout(Duration),
    /// A caller-supplied buffer is too small, lacks a usage, or is seen to
    /// come from another wgpu instance.
    #[error("output buffer: {0}")]
    Buffer(String),
    /// The batch itself is invalid.
    #[error(transparent)]
    Spline(#[from] SplineError),
}

/// Result of the GPU path.
pub type GpuResult<T> = std::result::Result<T, GpuError>;

/// Tuning and limits of a [`GpuContext`].
#[derive(Debug, Clone, PartialEq)]
pub struct GpuOptions {
    /// Samples per invocation; `None` chooses by adapter: 128 on CPU
    /// adapters such as lavapipe, whose cost is per invocation (measured:
    /// 0.035 G/s at 4, 0.09 at 32, 0.11 at 128 on the dense workload), and
    /// 16 on GPUs, which need many workgroups in flight. Default value: `None`.
    pub samples_per_invocation: Option<u32>,
    /// Largest chunk in samples; `None` uses the device's binding limit.
    /// Tests set it small to force chunk boundaries. Default value: `None`.
    pub max_chunk_samples: Option<usize>,
    /// Largest chunk in segment rows; `None` uses the binding limit.
    /// Default value: `None`.
    pub max_chunk_segments: Option<usize>,
    /// Workgroups per grid dimension; `None` uses the device's limit (and 0
    /// is taken as 1). Default value: `None`.
    pub max_workgroups_per_dimension: Option<u32>,
    /// How invocations share out their samples. Default value: `Auto`.
    pub order: SampleOrder,
    /// How long to wait for one chunk. Default value: 60 s.
    pub timeout: Duration,
    /// Whether the host maps the outputs directly, with no staging copy
    /// ([`GpuContext::unified`]): `None` (or `Some(true)`) where the
    /// adapter's memory is the host's, `Some(false)` never (tests compare
    /// the two paths). Default value: `None`.
    pub map_outputs: Option<bool>,
    /// Whether rows go up compactly where they fit ([`compact`]): `None`
    /// (or `Some(true)`) chunk by chunk where the rows fit, `Some(false)`
    /// never (tests compare the two). Default value: `None`.
    pub compact_rows: Option<bool>,
}

/// Which samples an invocation writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleOrder {
    /// Interleaved on hardware GPUs, runs on CPU adapters such as lavapipe.
    Auto,
    /// Neighbouring invocations write neighbouring samples (coalesced stores).
    Interleaved,
    /// Each invocation writes a run of consecutive samples.
    Runs,
}

impl GpuOptions {
    /// The defaults.
    pub const DEFAULT: GpuOptions = GpuOptions {
        samples_per_invocation: None,
        max_chunk_samples: None,
        max_chunk_segments: None,
        max_workgroups_per_dimension: None,
        order: SampleOrder::Auto,
        timeout: Duration::from_secs(60),
        map_outputs: None,
        compact_rows: None,
    };
}

impl Default for GpuOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Errors that escaped every error scope, and device loss.
#[derive(Default)]
struct ErrorSink {
    uncaptured: Mutex<Option<GpuError>>,
    lost: Mutex<Option<String>>,
}

/// A buffer that is reused while it is large enough.
struct Reused {
    buffer: Option<wgpu::Buffer>,
    label: &'static str,
    usage: wgpu::BufferUsages,
}

impl Reused {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Reused { buffer: None, label, usage }
    }

    fn get(&mut self, device: &wgpu::Device, size: u64) -> &wgpu::Buffer {
        let size = size.max(16).next_multiple_of(16);
        if self.buffer.as_ref().is_none_or(|b| b.size() < size) {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        self.buffer.as_ref().expect("just created")
    }
}

/// The GPU state: device, queue, pipeline, and buffers reused across calls.
pub struct GpuContext {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    options: GpuOptions,
    /// The evaluation pipelines by rows (full, compact) and floats per
    /// sample (2, 3, 4); the vec4 ones built with the context, the packed
    /// ones on first use.
    pipelines: [[Option<wgpu::ComputePipeline>; 3]; 2],
    /// The chunk's rows in compact form, before they go up.
    compact_rows: Vec<compact::CompactRow>,
    /// Bytes uploaded by the last evaluation (rows, plans, panels, bases).
    last_upload: u64,
    bind_layout: wgpu::BindGroupLayout,
    errors: Arc<ErrorSink>,
    params: wgpu::Buffer,
    timer: Option<Timer>,
    last_kernel: Option<f64>,
    bases: Reused,
    /// Two of each, so that chunk k + 1 goes up while chunk k runs: the
    /// mapped buffers its rows, plans and panels are written into, and the
    /// bindings they are copied to.
    uploads: [Reused; 2],
    segments: [Reused; 2],
    plans: [Reused; 2],
    panels: [Reused; 2],
    /// The chunk's rows' plans, as the shader reads them.
    plan_rows: Vec<GpuPlan>,
    /// The outputs of chunks evaluated into the context's own buffers: two
    /// of each where the device maps them itself ([`GpuContext::unified`]),
    /// one chunk read back while the next runs; else the first of each.
    positions: [Reused; 2],
    velocities: [Reused; 2],
    /// Whether the host maps storage buffers directly.
    unified: bool,
    /// Two of each, so that one chunk is read back while the next runs.
    staging_positions: [Reused; 2],
    staging_velocities: [Reused; 2],
    /// The adaptive passes' pipelines, built on first use.
    adaptive: Option<adaptive::Pipelines>,
}

/// Every adapter wgpu finds on the [`backends`], for `splajn info`.
#[must_use]
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    pollster::block_on(instance.enumerate_adapters(backends())).iter().map(|a| a.get_info()).collect()
}

/// The backends searched for adapters: those that `WGPU_BACKEND` names
/// (`vulkan`, `metal`, `dx12`, `gl`, comma-separated) if it is set, else
/// [`DEFAULT_BACKENDS`].
#[must_use]
pub fn backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(DEFAULT_BACKENDS)
}

/// Vulkan, Metal, DX12 and WebGPU: not wgpu's OpenGL backend, on which
/// Mesa's llvmpipe (the GL twin of lavapipe) runs the compact-row shader
/// wrong (tests/gpu.rs fails there, positions off by as much as the
/// curve's size); it is used only when `WGPU_BACKEND` asks for it.
pub const DEFAULT_BACKENDS: wgpu::Backends = wgpu::Backends::PRIMARY;

/// Whether an adapter's buffers are host memory that the host may map
/// while they are bound as storage (see [`GpuContext::unified`]).
fn unified_memory(info: &wgpu::AdapterInfo, features: wgpu::Features) -> bool {
    matches!(info.device_type, wgpu::DeviceType::Cpu | wgpu::DeviceType::IntegratedGpu) && features.contains(wgpu::Features::MAPPABLE_PRIMARY_BUFFERS)
}

/// Hardware first, then virtual, then CPU adapters such as lavapipe.
fn preference(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

impl GpuContext {
    /// A context on the best adapter: the one whose name contains
    /// `WGPU_ADAPTER_NAME` (case-insensitive) if that is set, else hardware
    /// before lavapipe.
    pub fn new(options: GpuOptions) -> GpuResult<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
        let mut found = pollster::block_on(instance.enumerate_adapters(backends()));
        if found.is_empty() {
            return Err(GpuError::NoAdapter);
        }
        found.sort_by_key(|a| preference(a.get_info().device_type));
        let adapter = match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(wanted) if !wanted.is_empty() => {
                let w = wanted.to_lowercase();
                let names: Vec<String> = found.iter().map(|a| a.get_info().name).collect();
                found
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&w))
                    .ok_or(GpuError::AdapterNotFound { wanted, found: names })?
            }
            _ => found.into_iter().next().expect("not empty"),
        };
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("splajn device"),
            // Timestamps, where the adapter has them, time the kernel alone;
            // where host and device share memory, outputs the host maps.
            required_features: adapter.features() & (wgpu::Features::TIMESTAMP_QUERY | if unified_memory(&adapter.get_info(), adapter.features()) { wgpu::Features::MAPPABLE_PRIMARY_BUFFERS } else { wgpu::Features::empty() }),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::RequestDevice { adapter: info.name.clone(), reason: e.to_string() })?;
        Self::build(device, queue, info, options)
    }

    /// A context on the caller's device, so that outputs can stay on it.
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, options: GpuOptions) -> GpuResult<Self> {
        let info = device.adapter_info();
        Self::build(device, queue, info, options)
    }

    fn build(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo, options: GpuOptions) -> GpuResult<Self> {
        let errors = Arc::new(ErrorSink::default());
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut slot = sink.uncaptured.lock().unwrap_or_else(|p| p.into_inner());
            slot.get_or_insert(convert(e));
        }));
        let sink = errors.clone();
        device.set_device_lost_callback(move |reason, message| {
            let mut slot = sink.lost.lock().unwrap_or_else(|p| p.into_inner());
            *slot = Some(format!("{reason:?}: {message}"));
        });
        let scopes = Scopes::push(&device);
        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splajn eval bind group layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, false),
                storage(4, false),
                storage(5, true),
                storage(6, true),
            ],
        });
        let pipelines = [false, true].map(|compact| [None, None, Some(eval_pipeline(&device, &bind_layout, compact, 4))]);
        let params = uniform_buffer(&device, "splajn params", std::mem::size_of::<Params>());
        use wgpu::BufferUsages as U;
        let unified = options.map_outputs != Some(false) && unified_memory(&info, device.features());
        // Where the host maps the outputs themselves, no staging copy.
        let output_usage = if unified { U::STORAGE | U::COPY_SRC | U::MAP_READ } else { U::STORAGE | U::COPY_SRC };
        let timer = device.features().contains(wgpu::Features::TIMESTAMP_QUERY).then(|| Timer::new(&device));
        let ctx = GpuContext {
            timer,
            last_kernel: None,
            bases: Reused::new("splajn bases", U::STORAGE | U::COPY_DST),
            uploads: [0, 1].map(|_| Reused::new("splajn upload", U::MAP_WRITE | U::COPY_SRC)),
            segments: [0, 1].map(|_| Reused::new("splajn segment table", U::STORAGE | U::COPY_DST)),
            plans: [0, 1].map(|_| Reused::new("splajn row plans", U::STORAGE | U::COPY_DST)),
            panels: [0, 1].map(|_| Reused::new("splajn arc-length panels", U::STORAGE | U::COPY_DST)),
            plan_rows: Vec::new(),
            positions: [0, 1].map(|_| Reused::new("splajn positions", output_usage)),
            velocities: [0, 1].map(|_| Reused::new("splajn velocities", output_usage)),
            unified,
            staging_positions: [0, 1].map(|_| Reused::new("splajn positions readback", U::MAP_READ | U::COPY_DST)),
            staging_velocities: [0, 1].map(|_| Reused::new("splajn velocities readback", U::MAP_READ | U::COPY_DST)),
            adaptive: None,
            device,
            queue,
            info,
            options,
            pipelines,
            compact_rows: Vec::new(),
            last_upload: 0,
            bind_layout,
            errors,
            params,
        };
        scopes.pop()?;
        Ok(ctx)
    }

    /// Whether the host reads the outputs by mapping them, with no staging
    /// copy: on CPU adapters (lavapipe) and integrated GPUs, whose buffers
    /// are host memory, when the device has `MAPPABLE_PRIMARY_BUFFERS`
    /// ([`GpuContext::new`] asks for it there). On a discrete GPU a copy
    /// to mappable memory is the faster way.
    #[must_use]
    pub fn unified(&self) -> bool {
        self.unified
    }

    /// The adapter in use.
    #[must_use]
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The device, for callers that keep outputs on the GPU.
    #[must_use]
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    #[must_use]
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// GPU time of the last evaluation's dispatches alone, in seconds, from
    /// timestamp queries; `None` where the device has none (or the job had
    /// more than [`TIMED_CHUNKS`] chunks).
    #[must_use]
    pub fn last_kernel_seconds(&self) -> Option<f64> {
        self.last_kernel
    }

    /// Bytes the last evaluation uploaded (rows, plans, panels and bases):
    /// 96 per segment as full rows, about half that as compact rows.
    #[must_use]
    pub fn last_upload_bytes(&self) -> u64 {
        self.last_upload
    }

    /// The device's limits.
    #[must_use]
    pub fn limits(&self) -> wgpu::Limits {
        self.device.limits()
    }

    /// The largest chunk, in samples and in rows, given options and limits
    /// (fewer rows when each may bring its arc-length panels).
    fn chunk_limits(&self, planned: bool) -> (usize, usize) {
        let l = self.device.limits();
        let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize;
        // The grid of a chunk is at most max_dim × max_dim workgroups (a
        // smaller `max_workgroups_per_dimension` made its y too large: a
        // validation error, found by review).
        let max_dim = self.max_dim() as usize;
        let (spi, _) = self.sample_mapping();
        let grid = max_dim.saturating_mul(max_dim).saturating_mul(chunk::WORKGROUP_SIZE as usize).saturating_mul(spi as usize);
        let samples = (binding / std::mem::size_of::<Vec4>()).min(u32::MAX as usize).min(grid);
        // A planned row brings its plan and its panels into the upload too.
        let per_plan = if planned { std::mem::size_of::<GpuPlan>() + crate::arclength::MAX_PANEL_BOUNDARIES * 8 } else { 0 };
        let rows = binding / (std::mem::size_of::<GpuSegment>() + per_plan);
        (
            self.options.max_chunk_samples.map_or(samples, |m| m.min(samples)),
            self.options.max_chunk_segments.map_or(rows, |m| m.min(rows)),
        )
    }

    fn check_health(&self) -> GpuResult<()> {
        if let Some(lost) = self.errors.lost.lock().unwrap_or_else(|p| p.into_inner()).clone() {
            return Err(GpuError::DeviceLost(lost));
        }
        if let Some(e) = self.errors.uncaptured.lock().unwrap_or_else(|p| p.into_inner()).take() {
            return Err(e);
        }
        Ok(())
    }

    /// Evaluates `table` and reads the samples back into `positions` (and
    /// `velocities`, the first derivatives in `t`, if given). Staging buffers
    /// are reused across calls; nothing is allocated per sample.
    pub fn evaluate(&mut self, table: &SegmentTable, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> GpuResult<()> {
        check_len(table.samples, positions.len())?;
        if let Some(v) = &velocities {
            check_len(table.samples, v.len())?;
        }
        self.evaluate_into(table, Out::Vec4(positions), velocities.map(Out::Vec4))
    }

    /// [`GpuContext::evaluate`] into packed output: `stride` floats per
    /// sample (2, 3 or 4), converted while copying out of the mapping.
    pub fn evaluate_packed(&mut self, table: &SegmentTable, stride: usize, positions: &mut [f32], velocities: Option<&mut [f32]>) -> GpuResult<()> {
        if !(2..=4).contains(&stride) {
            return Err(SplineError::UnsupportedDimension(stride).into());
        }
        crate::cpu::check_floats(table.samples * stride, positions.len())?;
        if let Some(v) = &velocities {
            crate::cpu::check_floats(table.samples * stride, v.len())?;
        }
        self.evaluate_into(table, Out::Packed(positions, stride), velocities.map(|v| Out::Packed(v, stride)))
    }

    /// Dispatches every chunk and reads it back, double-buffered: while
    /// chunk `k` runs, chunk `k − 1` is mapped and copied out of the other
    /// staging buffer, or of the other pair of outputs where the host maps
    /// them ([`GpuContext::unified`]).
    fn evaluate_into(&mut self, table: &SegmentTable, mut positions: Out, mut velocities: Option<Out>) -> GpuResult<()> {
        let with_velocity = velocities.is_some();
        // Packed outputs come packed from the shader.
        let stride = match positions {
            Out::Packed(_, s @ (2 | 3)) => s,
            _ => 4,
        };
        let mut pending: Option<Readback> = None;
        let mut k = 0usize;
        let mut finish = |ctx: &GpuContext, r: Readback| -> GpuResult<()> {
            ctx.read_back(&r.positions, r.bytes, &mut positions, r.range.clone(), Some(r.index.clone()))?;
            if let (Some(s), Some(out)) = (&r.velocities, velocities.as_mut()) {
                ctx.read_back(s, r.bytes, out, r.range, Some(r.index))?;
            }
            Ok(())
        };
        self.dispatch(table, None, with_velocity, stride, &mut |ctx, chunk, pos, vel, dispatched| {
            let range = chunk.samples.clone();
            let bytes = (range.len() * stride * 4) as u64;
            let slot = k % 2;
            k += 1;
            if ctx.unified {
                // The chunk's own outputs are mapped once it has run; the
                // next chunk runs into the other pair meanwhile.
                if let Some(previous) = pending.take() {
                    finish(ctx, previous)?;
                }
                pending = Some(Readback { positions: pos.clone(), velocities: vel.cloned(), bytes, range, index: dispatched });
                return Ok(());
            }
            let staging_p = ctx.staging_positions[slot].get(&ctx.device, bytes).clone();
            let staging_v = vel.map(|_| ctx.staging_velocities[slot].get(&ctx.device, bytes).clone());
            let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("splajn readback") });
            encoder.copy_buffer_to_buffer(pos, 0, &staging_p, 0, bytes);
            if let (Some(v), Some(s)) = (vel, &staging_v) {
                encoder.copy_buffer_to_buffer(v, 0, s, 0, bytes);
            }
            let index = ctx.queue.submit([encoder.finish()]);
            if let Some(previous) = pending.take() {
                finish(ctx, previous)?;
            }
            pending = Some(Readback { positions: staging_p, velocities: staging_v, bytes, range, index });
            Ok(())
        })?;
        match pending {
            Some(last) => finish(self, last),
            None => Ok(()),
        }
    }

    /// Evaluates `table` into the caller's buffers, which stay on the GPU
    /// (for a renderer: vertex or storage buffers). Each must hold
    /// `16 · samples` bytes from offset 0 and have `STORAGE` usage.
    ///
    /// # The buffers must come from this context's device
    ///
    /// Create them with [`GpuContext::device`], or hand the renderer's
    /// device to [`GpuContext::from_device`]. wgpu names a buffer by an id
    /// that only its own instance can resolve, and cannot tell which
    /// instance a buffer came from: a buffer of another instance (of a
    /// second [`GpuContext::new`], say) names whatever buffer of this one
    /// has the same id. Where that is one of the context's own buffers this
    /// is refused with a [`GpuError::Buffer`]; otherwise the samples go into
    /// another of the device's buffers, or wgpu panics on a buffer this
    /// device does not have.
    pub fn evaluate_to_buffers(&mut self, table: &SegmentTable, positions: &wgpu::Buffer, velocities: Option<&wgpu::Buffer>) -> GpuResult<()> {
        let need = (table.samples * 16) as u64;
        for b in std::iter::once(positions).chain(velocities) {
            if b.size() < need {
                return Err(GpuError::Buffer(format!("holds {} bytes, the batch needs {need}", b.size())));
            }
            if !b.usage().contains(wgpu::BufferUsages::STORAGE) {
                return Err(GpuError::Buffer("needs STORAGE usage".into()));
            }
        }
        self.dispatch(table, Some((positions, velocities)), velocities.is_some(), 4, &mut |_, _, _, _, _| Ok(()))
    }

    /// Refuses a caller's buffer that is one of the context's own: wgpu
    /// compares buffers by id, so this is a buffer of another wgpu instance
    /// (see [`GpuContext::evaluate_to_buffers`]), which would be bound as
    /// the context's own buffer.
    pub(crate) fn check_foreign(&self, buffer: &wgpu::Buffer) -> GpuResult<()> {
        let reused = [&self.bases]
            .into_iter()
            .chain(&self.uploads)
            .chain(&self.segments)
            .chain(&self.plans)
            .chain(&self.panels)
            .chain(&self.positions)
            .chain(&self.velocities)
            .chain(&self.staging_positions)
            .chain(&self.staging_velocities)
            .filter_map(|r| r.buffer.as_ref());
        let timer = self.timer.iter().flat_map(|t| [&t.resolve, &t.readback]);
        let adaptive = self.adaptive.as_ref().map(adaptive::Pipelines::params);
        if std::iter::once(&self.params).chain(reused).chain(timer).chain(adaptive).any(|own| own == buffer) {
            return Err(GpuError::Buffer(FOREIGN_BUFFER.into()));
        }
        Ok(())
    }

    /// Dispatches every chunk, into `targets` or, when `None`, into the
    /// context's own output buffers followed by `after` (the readback).
    /// The outputs hold `stride` floats per sample: 4 (vec4, the only
    /// choice for `targets`), or 2 or 3 (packed).
    fn dispatch(
        &mut self,
        table: &SegmentTable,
        targets: Option<(&wgpu::Buffer, Option<&wgpu::Buffer>)>,
        with_velocity: bool,
        stride: usize,
        after: &mut AfterChunk,
    ) -> GpuResult<()> {
        debug_assert!(matches!(stride, 2..=4) && (stride == 4 || targets.is_none()));
        self.check_health()?;
        table.check()?;
        if table.samples == 0 {
            return Ok(());
        }
        let planned = !table.plans.is_empty();
        let (max_samples, max_rows) = self.chunk_limits(planned);
        // A caller's buffer is bound from up to 15 samples before a chunk
        // (see `skip` below), and the binding must still fit the limit.
        let max_samples = if targets.is_some() { max_samples.saturating_sub(chunk::SAMPLE_ALIGN).max(chunk::SAMPLE_ALIGN) } else { max_samples };
        let chunks = chunk::plan(&table.segments, table.samples, max_samples, max_rows);
        let largest_rows = chunks.iter().map(|c| c.segments.len()).max().unwrap_or(0);
        let largest_samples = chunks.iter().map(|c| c.samples.len()).max().unwrap_or(0);
        let scopes = Scopes::push(&self.device);
        // Compact rows where the table can have them (plans are per row).
        let compact = !planned && self.options.compact_rows != Some(false);
        // The context's scratch for the chunks' compact rows and plans, out
        // of `self` while the loop borrows it.
        let (mut compact_rows, mut plan_rows) = (std::mem::take(&mut self.compact_rows), std::mem::take(&mut self.plan_rows));
        self.last_upload = std::mem::size_of_val(table.bases.as_slice()) as u64;
        let bases = self.bases.get(&self.device, std::mem::size_of_val(table.bases.as_slice()) as u64).clone();
        self.queue.write_buffer(&bases, 0, bytemuck::cast_slice::<GpuBasis, u8>(&table.bases));
        // Room for the full rows, or as much as their compact form can take.
        let row_room = (largest_rows * std::mem::size_of::<GpuSegment>()).max(compact::max_rows(largest_rows) * std::mem::size_of::<compact::CompactRow>());
        let segs = self.segments.each_mut().map(|b| b.get(&self.device, row_room as u64).clone());
        // The rows' plans and panels, when the table has any (placeholders otherwise).
        let plan_size = std::mem::size_of::<GpuPlan>();
        let plans = self.plans.each_mut().map(|b| b.get(&self.device, (if planned { largest_rows } else { 1 } * plan_size) as u64).clone());
        let panel_ranges: Vec<std::ops::Range<usize>> = chunks.iter().map(|c| if planned { panel_range(&table.plans[c.segments.clone()]) } else { 0..0 }).collect();
        let largest_panels = panel_ranges.iter().map(|r| r.len()).max().unwrap_or(0).max(1);
        let panels = self.panels.each_mut().map(|b| b.get(&self.device, (largest_panels * 8) as u64).clone());
        // The submission that last read each upload buffer.
        let mut uploaded: [Option<wgpu::SubmissionIndex>; 2] = [None, None];
        let mut last = None;
        let own = targets.is_none();
        // The context's own outputs: one pair, or two where they are mapped
        // directly (chunk k + 1 runs into one while chunk k is read out of
        // the other).
        let pairs = if self.unified && chunks.len() > 1 { 2 } else { 1 };
        let bytes = (largest_samples * stride * 4) as u64;
        let pos_own: Vec<wgpu::Buffer> = if own { self.positions[..pairs].iter_mut().map(|b| b.get(&self.device, bytes).clone()).collect() } else { Vec::new() };
        let vel_own: Vec<wgpu::Buffer> = if own && with_velocity { self.velocities[..pairs].iter_mut().map(|b| b.get(&self.device, bytes).clone()).collect() } else { Vec::new() };
        // A placeholder for binding 4 when no derivatives are written.
        let dummy = (!with_velocity).then(|| self.velocities[0].get(&self.device, 16).clone());
        let max_dim = self.max_dim();
        let (spi, interleave) = self.sample_mapping();
        self.last_kernel = None;
        let timed = self.timer.is_some() && chunks.len() <= TIMED_CHUNKS;
        let result = (|| {
            for (ci, c) in chunks.iter().enumerate() {
                let rows = &table.segments[c.segments.clone()];
                let compacted = compact && compact::encode(rows, &mut compact_rows);
                let (row_bytes, bound_rows): (&[u8], usize) = if compacted { (bytemuck::cast_slice(&compact_rows), compact_rows.len()) } else { (bytemuck::cast_slice(rows), rows.len()) };
                let pipeline = self.pipeline(compacted, stride)?;
                let n = c.samples.len();
                // A caller's buffers are bound from the alignment at or
                // below the chunk's first sample (a chunk ends off it where
                // its rows hold fewer than 16 samples); the shader skips
                // the slots before it.
                let skip = if own { 0 } else { c.samples.start % chunk::SAMPLE_ALIGN };
                let invocations = n.div_ceil(spi as usize) as u32;
                let (gx, gy) = chunk::grid(invocations, max_dim);
                let params = Params {
                    segment_count: bound_rows as u32,
                    sample_base: c.samples.start as u32,
                    sample_count: n as u32,
                    samples_per_invocation: spi,
                    grid_width: gx * chunk::WORKGROUP_SIZE,
                    flags: if with_velocity { FLAG_VELOCITY } else { 0 } | if planned { FLAG_PLANS } else { 0 },
                    interleave: u32::from(interleave),
                    store_skip: skip as u32,
                };
                self.queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
                let slot = ci % 2;
                let (segs, plans, panels) = (&segs[slot], &plans[slot], &panels[slot]);
                let panel_range = panel_ranges[ci].clone();
                plan_rows.clear();
                if planned {
                    plan_rows.extend(table.plans[c.segments.clone()].iter().map(|p| p.gpu(panel_range.start as u32)));
                }
                let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("splajn eval") });
                let parts: [(&[u8], &wgpu::Buffer); 3] = [
                    (row_bytes, segs),
                    (bytemuck::cast_slice(&plan_rows), plans),
                    (bytemuck::cast_slice(&table.panels[panel_range.clone()]), panels),
                ];
                self.last_upload += parts.iter().map(|p| p.0.len() as u64).sum::<u64>();
                self.upload(slot, &parts, uploaded[slot].take(), &mut encoder)?;
                let plan_bytes = (if planned { c.segments.len() } else { 1 } * plan_size) as u64;
                let panel_bytes = (panel_range.len().max(1) * 8) as u64;
                let bytes = ((skip + n) * stride * 4) as u64;
                let (offset, pos, vel) = match targets {
                    Some((p, v)) => (((c.samples.start - skip) * 16) as u64, p, v.or(dummy.as_ref())),
                    None => (0, &pos_own[ci % pairs], vel_own.get(ci % pairs).or(dummy.as_ref())),
                };
                let vel = vel.expect("a velocity binding");
                // After the uploads: the chunk's own buffers may be new.
                if let Some((p, v)) = targets {
                    for b in std::iter::once(p).chain(v) {
                        self.check_foreign(b)?;
                    }
                }
                let vel_size = if with_velocity { bytes } else { 16 };
                let vel_offset = if with_velocity { offset } else { 0 };
                let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("splajn eval bind group"),
                    layout: &self.bind_layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 0, resource: self.params.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 1, resource: binding(segs, 0, row_bytes.len() as u64) },
                        wgpu::BindGroupEntry { binding: 2, resource: bases.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 3, resource: binding(pos, offset, bytes) },
                        wgpu::BindGroupEntry { binding: 4, resource: binding(vel, vel_offset, vel_size) },
                        wgpu::BindGroupEntry { binding: 5, resource: binding(plans, 0, plan_bytes) },
                        wgpu::BindGroupEntry { binding: 6, resource: binding(panels, 0, panel_bytes) },
                    ],
                });
                {
                    let timestamp_writes = self.timer.as_ref().filter(|_| timed).map(|t| wgpu::ComputePassTimestampWrites {
                        query_set: &t.queries,
                        beginning_of_pass_write_index: Some(2 * ci as u32),
                        end_of_pass_write_index: Some(2 * ci as u32 + 1),
                    });
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("splajn eval pass"), timestamp_writes });
                    pass.set_pipeline(&pipeline);
                    pass.set_bind_group(0, &bind, &[]);
                    pass.dispatch_workgroups(gx, gy, 1);
                }
                let index = self.queue.submit([encoder.finish()]);
                uploaded[slot] = Some(index.clone());
                last = Some(index.clone());
                if own {
                    after(self, c, pos, with_velocity.then_some(vel), index)?;
                }
                self.check_health()?;
            }
            // The caller's buffers are complete when this returns.
            if !own {
                self.wait(last)?;
            }
            if timed {
                self.last_kernel = Some(self.read_timestamps(chunks.len())?);
            }
            Ok(())
        })();
        (self.compact_rows, self.plan_rows) = (compact_rows, plan_rows);
        // A validation error caught by the scopes is the cause of any
        // failure after it (a submission that never ran reads as a lost
        // device to the wait), so it is the one reported.
        let popped = scopes.pop();
        popped.and(result)
    }

    /// The evaluation pipeline for full or `compact` rows and `stride`
    /// floats per sample, built on first use (and kept only if it built).
    fn pipeline(&mut self, compact: bool, stride: usize) -> GpuResult<wgpu::ComputePipeline> {
        let slot = &mut self.pipelines[usize::from(compact)][stride - 2];
        if let Some(p) = slot {
            return Ok(p.clone());
        }
        let scopes = Scopes::push(&self.device);
        let built = eval_pipeline(&self.device, &self.bind_layout, compact, stride as u32);
        scopes.pop()?;
        Ok(slot.insert(built).clone())
    }

    /// Sums the end-minus-start timestamps of `chunks` passes, in seconds.
    fn read_timestamps(&self, chunks: usize) -> GpuResult<f64> {
        let t = self.timer.as_ref().expect("timed");
        let bytes = (chunks * 16) as u64;
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("splajn timestamps") });
        encoder.resolve_query_set(&t.queries, 0..2 * chunks as u32, &t.resolve, 0);
        encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.readback, 0, bytes);
        self.queue.submit([encoder.finish()]);
        let mut ticks = vec![Vec4::ZERO; chunks];
        self.read_back(&t.readback, bytes, &mut Out::Vec4(&mut ticks), 0..chunks, None)?;
        let raw: &[u64] = bytemuck::cast_slice(&ticks);
        let period = f64::from(self.queue.get_timestamp_period());
        Ok(raw.chunks_exact(2).map(|p| p[1].saturating_sub(p[0]) as f64).sum::<f64>() * period * 1e-9)
    }

    /// Workgroups per grid dimension: the option's, within the device's
    /// limit, and at least 1 (0 divided a grid by zero).
    pub(crate) fn max_dim(&self) -> u32 {
        self.options.max_workgroups_per_dimension.unwrap_or(u32::MAX).min(self.device.limits().max_compute_workgroups_per_dimension).max(1)
    }

    /// Samples per invocation and whether they interleave, for this adapter.
    pub(crate) fn sample_mapping(&self) -> (u32, bool) {
        let cpu_adapter = self.info.device_type == wgpu::DeviceType::Cpu;
        let spi = self.options.samples_per_invocation.unwrap_or(if cpu_adapter { 128 } else { 16 }).max(1);
        let interleave = match self.options.order {
            SampleOrder::Auto => !cpu_adapter,
            SampleOrder::Interleaved => true,
            SampleOrder::Runs => false,
        };
        (spi, interleave)
    }

    pub(crate) fn wait(&self, index: Option<wgpu::SubmissionIndex>) -> GpuResult<()> {
        self.device
            .poll(wgpu::PollType::Wait { submission_index: index, timeout: Some(self.options.timeout) })
            .map(|_| ())
            .map_err(|e| match e {
                wgpu::PollError::Timeout => GpuError::Timeout(self.options.timeout),
                other => GpuError::DeviceLost(other.to_string()),
            })
    }

    /// Maps `slice` for reading, waiting for submission `after` only
    /// (`None`: for all); an error if the mapping failed or never ran.
    pub(crate) fn map_read(&self, slice: &wgpu::BufferSlice<'_>, after: Option<wgpu::SubmissionIndex>) -> GpuResult<()> {
        self.map(slice, wgpu::MapMode::Read, after)
    }

    /// Writes `parts` back to back (each at a multiple of 16 bytes) into
    /// upload buffer `slot`, mapped and reused across chunks, and records the
    /// copy of each into its binding in `encoder`: one copy of the bytes on
    /// the host, into pages touched before (`queue.write_buffer` takes a
    /// fresh staging allocation per call). `after` is the submission that
    /// last read that buffer: mapping waits for it alone.
    fn upload(&mut self, slot: usize, parts: &[(&[u8], &wgpu::Buffer)], after: Option<wgpu::SubmissionIndex>, encoder: &mut wgpu::CommandEncoder) -> GpuResult<()> {
        let mut total = 0u64;
        let offsets: Vec<u64> = parts
            .iter()
            .map(|(bytes, _)| {
                let here = total;
                total += (bytes.len() as u64).next_multiple_of(16);
                here
            })
            .collect();
        if total == 0 {
            return Ok(());
        }
        let buffer = self.uploads[slot].get(&self.device, total).clone();
        let slice = buffer.slice(..total);
        self.map(&slice, wgpu::MapMode::Write, after)?;
        {
            let _unmap = Unmap(&buffer);
            let mut view = slice.get_mapped_range_mut().map_err(|e| GpuError::Map(e.to_string()))?;
            for ((bytes, _), &at) in parts.iter().zip(&offsets) {
                view.slice(at as usize..at as usize + bytes.len()).copy_from_slice(bytes);
            }
        }
        for ((bytes, target), &at) in parts.iter().zip(&offsets) {
            if !bytes.is_empty() {
                encoder.copy_buffer_to_buffer(&buffer, at, target, 0, bytes.len() as u64);
            }
        }
        Ok(())
    }

    /// Maps `slice` for `mode`, waiting for submission `after` only
    /// (`None`: for all); an error if the mapping failed or never ran.
    /// A buffer no submission uses maps at the first poll, so `None`
    /// polls once before it waits for all. On an error the buffer is
    /// unmapped, so that the next call can map it again.
    fn map(&self, slice: &wgpu::BufferSlice<'_>, mode: wgpu::MapMode, after: Option<wgpu::SubmissionIndex>) -> GpuResult<()> {
        let status: Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>> = Arc::default();
        let s = status.clone();
        slice.map_async(mode, move |r| {
            *s.lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
        });
        let take = || status.lock().unwrap_or_else(|p| p.into_inner()).take();
        let mapped = (|| {
            let mut result = None;
            if after.is_none() {
                self.device.poll(wgpu::PollType::Poll).map_err(|e| GpuError::DeviceLost(e.to_string()))?;
                result = take();
            }
            if result.is_none() {
                self.wait(after)?;
                result = take();
            }
            match result {
                Some(Ok(())) => Ok(()),
                Some(Err(e)) => Err(GpuError::Map(e.to_string())),
                None => Err(GpuError::Map("the map callback never ran".into())),
            }
        })();
        if mapped.is_err() {
            slice.buffer().unmap();
        }
        mapped
    }

    /// Maps `staging`, copies `bytes` of it into samples `range` of `out`,
    /// unmaps. Waits for submission `after` (the copy into `staging`) only,
    /// so later submissions keep running; `None` waits for all.
    fn read_back(&self, staging: &wgpu::Buffer, bytes: u64, out: &mut Out, range: std::ops::Range<usize>, after: Option<wgpu::SubmissionIndex>) -> GpuResult<()> {
        let slice = staging.slice(..bytes);
        self.map_read(&slice, after)?;
        let _unmap = Unmap(staging);
        let view = slice.get_mapped_range().map_err(|e| GpuError::Map(e.to_string()))?;
        // Vec4, or packed by the shader as `out` wants it (stride 4: vec4).
        match out {
            Out::Vec4(o) => bytemuck::cast_slice_mut::<Vec4, u8>(&mut o[range]).copy_from_slice(&view),
            Out::Packed(o, stride) => bytemuck::cast_slice_mut::<f32, u8>(&mut o[range.start * *stride..range.end * *stride]).copy_from_slice(&view),
        }
        Ok(())
    }
}

/// Unmaps a mapped buffer when dropped (after its mapped views): on every
/// way out, so that an error leaves nothing mapped.
struct Unmap<'a>(&'a wgpu::Buffer);

impl Drop for Unmap<'_> {
    fn drop(&mut self) {
        self.0.unmap();
    }
}

/// A chunk waiting to be read back: in staging buffers, or in the
/// outputs themselves where the host maps them.
struct Readback {
    positions: wgpu::Buffer,
    velocities: Option<wgpu::Buffer>,
    bytes: u64,
    range: std::ops::Range<usize>,
    /// The submission that wrote them (the copy, or the dispatch).
    index: wgpu::SubmissionIndex,
}

/// What runs after each chunk's dispatch into the context's own buffers
/// (the readback): the chunk, its positions and its velocities, and the
/// submission of its dispatch.
type AfterChunk<'a> = dyn FnMut(&mut GpuContext, &chunk::Chunk, &wgpu::Buffer, Option<&wgpu::Buffer>, wgpu::SubmissionIndex) -> GpuResult<()> + 'a;

/// Why a buffer of another wgpu instance is refused, where it is seen.
pub(crate) const FOREIGN_BUFFER: &str = "is not a buffer of this context's device: it comes from another wgpu instance (create it with GpuContext::device, or hand its device to GpuContext::from_device)";

/// The most chunks whose passes are timed with timestamp queries.
pub const TIMED_CHUNKS: usize = 256;

/// Timestamp queries around every chunk's pass.
struct Timer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
}

impl Timer {
    fn new(device: &wgpu::Device) -> Self {
        let bytes = (TIMED_CHUNKS * 16) as u64;
        let buffer = |label, usage| device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size: bytes, usage, mapped_at_creation: false });
        Timer {
            queries: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("splajn pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * TIMED_CHUNKS as u32,
            }),
            resolve: buffer("splajn timestamp resolve", wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            readback: buffer("splajn timestamp readback", wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST),
        }
    }
}

/// Where readback goes.
enum Out<'a> {
    Vec4(&'a mut [Vec4]),
    Packed(&'a mut [f32], usize),
}

fn binding(buffer: &wgpu::Buffer, offset: u64, size: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding { buffer, offset, size: std::num::NonZeroU64::new(size.max(16)) })
}

fn check_len(expected: usize, given: usize) -> GpuResult<()> {
    Ok(crate::cpu::check_len(expected, given)?)
}

/// The evaluation pipeline reading full or `compact` rows and writing
/// `stride` floats per sample (4: vec4).
fn eval_pipeline(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, compact: bool, stride: u32) -> wgpu::ComputePipeline {
    let label = format!("splajn eval ({} rows, {stride} floats per sample)", if compact { "compact" } else { "full" });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(&label), source: wgpu::ShaderSource::Wgsl(shader::eval_variant(compact, stride).into()) });
    compute_pipeline(device, &label, &module, layout)
}

/// The compute pipeline of `module`'s `main` with one bind group of `layout`.
pub(crate) fn compute_pipeline(device: &wgpu::Device, name: &str, module: &wgpu::ShaderModule, layout: &wgpu::BindGroupLayout) -> wgpu::ComputePipeline {
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&format!("{name} pipeline layout")),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&format!("{name} pipeline")),
        layout: Some(&pipeline_layout),
        module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// A uniform buffer of `size` bytes that the queue writes into.
pub(crate) fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn convert(e: wgpu::Error) -> GpuError {
    match e {
        wgpu::Error::OutOfMemory { .. } => GpuError::OutOfMemory(e.to_string()),
        wgpu::Error::Validation { description, .. } => GpuError::Validation(description),
        other => GpuError::Internal(other.to_string()),
    }
}

/// Validation, out-of-memory and internal error scopes around one operation.
struct Scopes {
    guards: Vec<wgpu::ErrorScopeGuard>,
}

impl Scopes {
    fn push(device: &wgpu::Device) -> Self {
        Scopes {
            guards: vec![
                device.push_error_scope(wgpu::ErrorFilter::Internal),
                device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
                device.push_error_scope(wgpu::ErrorFilter::Validation),
            ],
        }
    }

    /// Pops in reverse order; the first error found wins.
    fn pop(mut self) -> GpuResult<()> {
        let mut first = None;
        while let Some(g) = self.guards.pop() {
            if let Some(e) = pollster::block_on(g.pop()) {
                first.get_or_insert(convert(e));
            }
        }
        first.map_or(Ok(()), Err)
    }
}
