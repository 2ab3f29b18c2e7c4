//! `splajn info`: the adapters, the one each backend would use, its limits.

use splajn::gpu::{self, GpuContext, GpuOptions};

use std::fmt::Write as _;

use crate::Failure;

pub fn run() -> Result<(), Failure> {
    // Written at once at the end, so a closed or broken stdout is an error
    // with the exit code to match, not a panic.
    let mut out = String::new();
    let all = gpu::adapters();
    let _ = writeln!(out, "adapters found: {}", all.len());
    for a in &all {
        let _ = writeln!(out, "  - {} ({:?}, {:?}, driver {} {})", a.name, a.device_type, a.backend, a.driver, a.driver_info);
    }
    if let Ok(name) = std::env::var("WGPU_ADAPTER_NAME") {
        let _ = writeln!(out, "WGPU_ADAPTER_NAME = {name:?}");
    }
    match GpuContext::new(GpuOptions::default()) {
        Ok(ctx) => {
            let i = ctx.adapter_info();
            let l = ctx.limits();
            let _ = writeln!(out, "--backend gpu uses: {} ({:?}, {:?})", i.name, i.device_type, i.backend);
            let _ = match super::eval::auto_refuses_gpu() {
                Some(why) => writeln!(out, "--backend auto uses: the CPU path; {why}"),
                None => writeln!(out, "--backend auto uses: this adapter from {} samples, the CPU path below", super::eval::AUTO_GPU_MIN_SAMPLES),
            };
            let _ = writeln!(out, "limits:");
            let _ = writeln!(out, "  max_storage_buffer_binding_size: {} MiB", l.max_storage_buffer_binding_size >> 20);
            let _ = writeln!(out, "  max_buffer_size: {} MiB", l.max_buffer_size >> 20);
            let _ = writeln!(out, "  max_compute_workgroups_per_dimension: {}", l.max_compute_workgroups_per_dimension);
            let _ = writeln!(out, "  max_compute_invocations_per_workgroup: {}", l.max_compute_invocations_per_workgroup);
            let _ = writeln!(out, "  min_storage_buffer_offset_alignment: {}", l.min_storage_buffer_offset_alignment);
            let _ = writeln!(out, "timestamp queries: {}", if ctx.device().features().contains(wgpu::Features::TIMESTAMP_QUERY) { "yes" } else { "no" });
        }
        Err(e) => {
            let _ = writeln!(out, "--backend gpu uses: none ({e}); `splajn eval` will use the CPU path");
        }
    }
    super::print(&out)
}
