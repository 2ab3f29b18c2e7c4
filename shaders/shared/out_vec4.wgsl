// The evaluation shader's outputs as vec4<f32> per sample: what the
// context's own buffers hold by default and what caller buffers get
// (`evaluate_to_buffers`, for renderers). The alternative is
// out_packed.wgsl; eval.wgsl writes through these two functions only.

@group(0) @binding(3) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> velocities: array<vec4<f32>>;

fn store_position(i: u32, p: vec4<f32>) {
    positions[i] = p;
}

fn store_velocity(i: u32, v: vec4<f32>) {
    velocities[i] = v;
}
