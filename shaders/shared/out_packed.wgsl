// The evaluation shader's outputs packed, STRIDE (2 or 3) floats per
// sample: what host formats read back (`evaluate_packed`), a half or a
// quarter fewer bytes than vec4. STRIDE is a constant prepended at load
// time (src/gpu/shader.rs).

@group(0) @binding(3) var<storage, read_write> positions: array<f32>;
@group(0) @binding(4) var<storage, read_write> velocities: array<f32>;

fn store_position(i: u32, p: vec4<f32>) {
    let k = i * STRIDE;
    positions[k] = p.x;
    positions[k + 1u] = p.y;
    if (STRIDE == 3u) {
        positions[k + 2u] = p.z;
    }
}

fn store_velocity(i: u32, v: vec4<f32>) {
    let k = i * STRIDE;
    velocities[k] = v.x;
    velocities[k + 1u] = v.y;
    if (STRIDE == 3u) {
        velocities[k + 2u] = v.z;
    }
}
