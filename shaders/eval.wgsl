// Evaluates a chunk of the segment table: every invocation writes
// `samples_per_invocation` samples (positions, and first derivatives when
// flag bit 0 is set), at each row's t = j / divisor or, with plans (flag
// bit 1), at the t its plan gives. Prefixed with shared/segment.wgsl,
// shared/mapping.wgsl, shared/arclength.wgsl, the rows (binding 1:
// shared/rows_full.wgsl or shared/rows_compact.wgsl) and the outputs
// (bindings 3 and 4: shared/out_vec4.wgsl or shared/out_packed.wgsl) at
// load time. CPU mirror: `src/cpu.rs`.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(2) var<storage, read> bases: array<Basis>;
@group(0) @binding(5) var<storage, read> plans: array<Plan>;
@group(0) @binding(6) var<storage, read> panels: array<vec2<f32>>;

// A row ready to evaluate, held in scalars and vectors rather than a
// struct with an array, so that nothing is indexed at run time.
struct Row {
    c: Coefficients,
    origin: vec4<f32>,
    first: u32,
    count: u32,
    divisor: u32,
}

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

// Rows an invocation steps over one by one before it bisects.
const ROW_STEPS: u32 = 16u;

// The last bound row whose first sample is at or before `sample`.
fn find_segment(sample: u32) -> u32 {
    var lo = 0u;
    var hi = params.segment_count - 1u;
    while (lo < hi) {
        let mid = (lo + hi + 1u) / 2u;
        if (row_first(mid) <= sample) {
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
    var row = load_row(s);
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
        if (sample - row.first >= row.count) {
            // Step to the row that holds this sample (rows may emit none),
            // reading only the sample range of the rows passed over: a few
            // rows one by one, then by bisection. (An arc-length plan
            // leaves thousands of empty rows between samples; an
            // invocation that stepped through about 65536 of them in all
            // lost its later samples on lavapipe.)
            s += 1u;
            var stepped = 0u;
            while (sample - row_first(s) >= row_count(s)) {
                stepped += 1u;
                if (stepped == ROW_STEPS) {
                    s = find_segment(sample);
                    break;
                }
                s += 1u;
            }
            row = load_row(s);
            if (with_plans) {
                plan = plans[s];
            }
        }
        let t = sample_t(row.c, plan, sample - row.first, row.divisor);
        store_position(params.store_skip + i, position(row.c, row.origin, t));
        if (with_velocity) {
            store_velocity(params.store_skip + i, velocity(row.c, t));
        }
    }
}
