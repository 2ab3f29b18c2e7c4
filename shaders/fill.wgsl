// Writes a constant vec4 per sample, with the evaluator's mapping of
// samples to invocations: the device's write ceiling for the evaluator's
// output, which the benchmarks compare it with (CPU twin:
// `cpu::stream_fill`). Prefixed with shared/mapping.wgsl at load time.

struct FillParams {
    sample_count: u32,
    samples_per_invocation: u32,
    grid_width: u32,
    interleave: u32,
}

@group(0) @binding(0) var<uniform> params: FillParams;
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let run = run_of(wid, lid, params.grid_width, params.samples_per_invocation, params.interleave);
    let first = run.first;
    let stride = run.stride;
    for (var m = 0u; m < params.samples_per_invocation; m++) {
        let i = first + m * stride;
        if (i >= params.sample_count) {
            break;
        }
        positions[i] = vec4<f32>(1.0, 1.0, 1.0, 1.0);
    }
}
