//! `splajn info`: the adapters, the one chosen, its limits.

use splajn::gpu::{self, GpuContext, GpuOptions};

use crate::Failure;

pub fn run() -> Result<(), Failure> {
    let all = gpu::adapters();
    println!("adapters found: {}", all.len());
    for a in &all {
        println!("  - {} ({:?}, {:?}, driver {} {})", a.name, a.device_type, a.backend, a.driver, a.driver_info);
    }
    if let Ok(name) = std::env::var("WGPU_ADAPTER_NAME") {
        println!("WGPU_ADAPTER_NAME = {name:?}");
    }
    match GpuContext::new(GpuOptions::default()) {
        Ok(ctx) => {
            let i = ctx.adapter_info();
            let l = ctx.limits();
            println!("chosen: {} ({:?}, {:?})", i.name, i.device_type, i.backend);
            println!("limits:");
            println!("  max_storage_buffer_binding_size: {} MiB", l.max_storage_buffer_binding_size >> 20);
            println!("  max_buffer_size: {} MiB", l.max_buffer_size >> 20);
            println!("  max_compute_workgroups_per_dimension: {}", l.max_compute_workgroups_per_dimension);
            println!("  max_compute_invocations_per_workgroup: {}", l.max_compute_invocations_per_workgroup);
            println!("  min_storage_buffer_offset_alignment: {}", l.min_storage_buffer_offset_alignment);
            println!("timestamp queries: {}", if ctx.device().features().contains(wgpu::Features::TIMESTAMP_QUERY) { "yes" } else { "no" });
            Ok(())
        }
        Err(e) => {
            println!("chosen: none ({e}); `splajn eval` will use the CPU path");
            Ok(())
        }
    }
}
