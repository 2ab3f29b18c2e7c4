// Evaluates a chunk of the segment table: every invocation writes
// `samples_per_invocation` consecutive samples (positions, and first
// derivatives when flag bit 0 is set) as vec4<f32>. Prefixed with
// shared/segment.wgsl at load time. CPU mirror: `src/cpu.rs`.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> segments: array<Segment>;
@group(0) @binding(2) var<storage, read> bases: array<Basis>;
@group(0) @binding(3) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> velocities: array<vec4<f32>>;

// The last bound row whose first sample is at or before `sample`.
fn find_segment(sample: u32) -> u32 {
    var lo = 0u;
    var hi = params.segment_count - 1u;
    while (lo < hi) {
        let mid = (lo + hi + 1u) / 2u;
        if (segments[mid].first_sample <= sample) {
            lo = mid;
        } else {
            hi = mid - 1u;
        }
    }
    return lo;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let invocation = gid.x + gid.y * params.grid_width;
    let first = invocation * params.samples_per_invocation;
    if (first >= params.sample_count) {
        return;
    }
    let last = min(first + params.samples_per_invocation, params.sample_count);
    let with_velocity = (params.flags & 1u) != 0u;

    var s = find_segment(params.sample_base + first);
    var seg = segments[s];
    var c = coefficients(seg, bases[seg.basis]);
    for (var i = first; i < last; i++) {
        let sample = params.sample_base + i;
        // Step to the row that holds this sample (rows may emit none).
        while (sample - seg.first_sample >= seg.count) {
            s += 1u;
            seg = segments[s];
            c = coefficients(seg, bases[seg.basis]);
        }
        let t = param(sample - seg.first_sample, seg.divisor);
        positions[i] = position(c, seg.origin, t);
        if (with_velocity) {
            velocities[i] = velocity(c, t);
        }
    }
}
