// Writes a constant vec4 per sample, with the evaluator's mapping of
// samples to invocations: the device's write ceiling for the evaluator's
// output, which the benchmarks compare it with (CPU twin:
// `cpu::stream_fill`). Standalone: it uses nothing of shared/.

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
    let group = wid.x + wid.y * (params.grid_width / 64u);
    let block = group * 64u * params.samples_per_invocation;
    var first = block + lid * params.samples_per_invocation;
    var stride = 1u;
    if (params.interleave != 0u) {
        first = block + lid;
        stride = 64u;
    }
    for (var m = 0u; m < params.samples_per_invocation; m++) {
        let i = first + m * stride;
        if (i >= params.sample_count) {
            break;
        }
        positions[i] = vec4<f32>(1.0, 1.0, 1.0, 1.0);
    }
}
