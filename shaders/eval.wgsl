// Evaluates a chunk of the segment table: every invocation writes
// `samples_per_invocation` samples (positions, and first derivatives when
// flag bit 0 is set), at each row's t = j / divisor or, with plans (flag
// bit 1), at the t its plan gives. Prefixed with shared/segment.wgsl,
// shared/mapping.wgsl, shared/arclength.wgsl and the outputs (bindings 3
// and 4: shared/out_vec4.wgsl or shared/out_packed.wgsl) at load time.
// CPU mirror: `src/cpu.rs`.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> segments: array<Segment>;
@group(0) @binding(2) var<storage, read> bases: array<Basis>;
@group(0) @binding(5) var<storage, read> plans: array<Plan>;
@group(0) @binding(6) var<storage, read> panels: array<vec2<f32>>;

// The t of sample j of a row with plan `p` and divisor `divisor`.
fn sample_t(c: Coefficients, p: Plan, j: u32, divisor: u32) -> f32 {
    if (p.kind == 1u) {
        return p.a;
    }
    if (p.kind == 2u) {
        return arc_t(c, p.a + f32(j) * p.b, p.first_panel, p.panels);
    }
    return param(j, divisor);
}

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

// See shared/mapping.wgsl for which samples an invocation writes.
@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let run = run_of(wid, lid, params.grid_width, params.samples_per_invocation, params.interleave);
    let first = run.first;
    let stride = run.stride;
    if (first >= params.sample_count) {
        return;
    }
    let with_velocity = (params.flags & 1u) != 0u;
    let with_plans = (params.flags & 2u) != 0u;

    var s = find_segment(params.sample_base + first);
    // The current row, held in scalars and vectors rather than a struct
    // with an array, so that nothing is indexed at run time.
    var c = coefficients(segments[s], bases[segments[s].basis]);
    var origin = segments[s].origin;
    var row_first = segments[s].first_sample;
    var row_count = segments[s].count;
    var divisor = segments[s].divisor;
    var plan = Plan(0u, 0.0, 0.0, 0u, 0u);
    if (with_plans) {
        plan = plans[s];
    }
    for (var m = 0u; m < params.samples_per_invocation; m++) {
        let i = first + m * stride;
        if (i >= params.sample_count) {
            break;
        }
        let sample = params.sample_base + i;
        if (sample - row_first >= row_count) {
            // Step to the row that holds this sample (rows may emit none),
            // reading only the sample range of the rows passed over.
            s += 1u;
            while (sample - segments[s].first_sample >= segments[s].count) {
                s += 1u;
            }
            c = coefficients(segments[s], bases[segments[s].basis]);
            origin = segments[s].origin;
            row_first = segments[s].first_sample;
            row_count = segments[s].count;
            divisor = segments[s].divisor;
            if (with_plans) {
                plan = plans[s];
            }
        }
        let t = sample_t(c, plan, sample - row_first, divisor);
        store_position(i, position(c, origin, t));
        if (with_velocity) {
            store_velocity(i, velocity(c, t));
        }
    }
}
