// Adaptive tessellation on the GPU (docs/math.md#adaptive), in three
// passes over a chunk of segment rows: count (each row's samples for the
// chord-error tolerance), a prefix sum of the counts (a block scan, a scan
// of the blocks' totals, the totals added back) giving each row's first
// sample, and then the evaluation kernel, which emits the samples. Prefixed
// with shared/segment.wgsl at load time. CPU twin: `src/adaptive.rs`.

struct AdaptParams {
    // Rows in the chunk.
    rows: u32,
    // 1 / (8ε), rounded up.
    scale: f32,
    // The most samples of a row.
    max_per_segment: u32,
    // Always 0: products pass through `keep`, which the compiler cannot see
    // through, so that none is fused into a multiply-add (the CPU twin
    // rounds every product and sum on its own, and the counts must agree).
    never: u32,
    // Blocks of SCAN_BLOCK rows.
    blocks: u32,
    // Invocations per row of the 2-D grid.
    grid_width: u32,
    // The most |p''| a count scales (`Tolerance::limit`).
    limit: f32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: AdaptParams;
@group(0) @binding(1) var<storage, read_write> rows: array<Segment>;
@group(0) @binding(2) var<storage, read> bases: array<Basis>;
@group(0) @binding(3) var<storage, read_write> firsts: array<u32>;
@group(0) @binding(4) var<storage, read_write> block_sums: array<u32>;
// [0]: the chunk's samples.
@group(0) @binding(5) var<storage, read_write> total: array<u32>;

const SCAN_BLOCK: u32 = 256u;
// See `ROUNDING` and `SQUARES` in src/adaptive.rs.
const ROUNDING: f32 = 4.76837158203125e-7;
const SQUARES: f32 = 1.00000095367431640625;

fn keep(x: f32) -> f32 {
    return select(x, 0.0, params.never != 0u);
}

// Row `m` of M · G in component d and the sum of its products' magnitudes.
fn coefficient(m: vec4<f32>, s: Segment, d: u32) -> vec2<f32> {
    let p0 = keep(m.x * s.geometry[0][d]);
    let p1 = keep(m.y * s.geometry[1][d]);
    let p2 = keep(m.z * s.geometry[2][d]);
    let p3 = keep(m.w * s.geometry[3][d]);
    return vec2(((p0 + p1) + p2) + p3, ((abs(p0) + abs(p1)) + abs(p2)) + abs(p3));
}

fn enough(n: u32, s: f32) -> bool {
    let q = f32(n * n);
    return keep(q * q) >= s;
}

// `count` in src/adaptive.rs, operation for operation.
fn adaptive_count(s: Segment, b: Basis) -> u32 {
    var s0 = 0.0;
    var s1 = 0.0;
    for (var d = 0u; d < 4u; d++) {
        let k2 = coefficient(b.rows[2], s, d);
        let k3 = coefficient(b.rows[3], s, d);
        let a = 2.0 * k2.x;
        let bb = a + keep(6.0 * k3.x);
        let ea = 2.0 * keep(ROUNDING * k2.y);
        let eb = (ea + keep(6.0 * keep(ROUNDING * k3.y))) + keep(ROUNDING * abs(bb));
        let x = keep(min(abs(a) + ea, params.limit) * params.scale);
        let y = keep(min(abs(bb) + eb, params.limit) * params.scale);
        s0 += keep(x * x);
        s1 += keep(y * y);
    }
    let sq = keep(max(s0, s1) * SQUARES);
    let top = params.max_per_segment;
    // Not below infinity: overflowed (the shader never sees NaN inputs).
    if (!(sq <= 3.40282347e38)) {
        return top;
    }
    var n = max(u32(min(sqrt(sqrt(sq)), f32(top))), 1u);
    while (n > 1u && enough(n - 1u, sq)) {
        n -= 1u;
    }
    while (n < top && !enough(n, sq)) {
        n += 1u;
    }
    return n;
}

fn row_index(wid: vec3<u32>, lid: u32) -> u32 {
    return (wid.x + wid.y * params.grid_width) * SCAN_BLOCK + lid;
}

// Pass 1: each row's count; its divisor becomes that count, and a curve's
// last row (one sample more than its divisor) keeps its end sample.
@compute @workgroup_size(256)
fn count(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let r = row_index(wid, lid);
    if (r >= params.rows) {
        return;
    }
    let s = rows[r];
    let n = adaptive_count(s, bases[s.basis]);
    let end = select(0u, 1u, s.count > s.divisor);
    rows[r].divisor = n;
    rows[r].count = n + end;
}

var<workgroup> scan: array<u32, 256>;

// An inclusive scan of `scan` across the workgroup (Hillis–Steele).
fn scan_workgroup(lid: u32) {
    for (var step = 1u; step < SCAN_BLOCK; step *= 2u) {
        workgroupBarrier();
        var add = 0u;
        if (lid >= step) {
            add = scan[lid - step];
        }
        workgroupBarrier();
        scan[lid] += add;
    }
    workgroupBarrier();
}

// Pass 2a: each block's exclusive prefix sums, and the block's total.
@compute @workgroup_size(256)
fn scan_blocks(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let r = row_index(wid, lid);
    let block = wid.x + wid.y * params.grid_width;
    var c = 0u;
    if (r < params.rows) {
        c = rows[r].count;
    }
    scan[lid] = c;
    scan_workgroup(lid);
    if (r < params.rows) {
        firsts[r] = scan[lid] - c;
    }
    if (lid == SCAN_BLOCK - 1u && block < params.blocks) {
        block_sums[block] = scan[lid];
    }
}

// Pass 2b, one workgroup: the blocks' totals into exclusive offsets, tile
// by tile with a carry, and the chunk's total.
@compute @workgroup_size(256)
fn scan_totals(@builtin(local_invocation_index) lid: u32) {
    var carry = 0u;
    for (var tile = 0u; tile < params.blocks; tile += SCAN_BLOCK) {
        let b = tile + lid;
        var c = 0u;
        if (b < params.blocks) {
            c = block_sums[b];
        }
        scan[lid] = c;
        scan_workgroup(lid);
        if (b < params.blocks) {
            block_sums[b] = carry + scan[lid] - c;
        }
        carry += scan[SCAN_BLOCK - 1u];
        workgroupBarrier();
    }
    if (lid == 0u) {
        total[0] = carry;
    }
}

// Pass 2c: each row's first sample, in the row and in `firsts` (what the
// host reads back: the counts follow from consecutive first samples).
@compute @workgroup_size(256)
fn add_offsets(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let r = row_index(wid, lid);
    if (r >= params.rows) {
        return;
    }
    let first = firsts[r] + block_sums[wid.x + wid.y * params.grid_width];
    rows[r].first_sample = first;
    firsts[r] = first;
}
