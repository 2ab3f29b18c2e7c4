// Shared by every splajn compute shader: the segment table's structs and the
// T · M · G evaluation (docs/math.md#conventions). Keep the structs in sync with
// `src/table.rs` (`GpuSegment`, `GpuBasis`) and `src/gpu/layout.rs`
// (`Params`); a test compares their sizes and offsets with naga's layout.

// One row of the segment table: G relative to `origin`, computed in f64 on
// the CPU so that large coordinates keep their precision.
struct Segment {
    geometry: array<vec4<f32>, 4>,
    origin: vec4<f32>,
    basis: u32,
    first_sample: u32,
    count: u32,
    divisor: u32,
}

// How a row's samples find their t when the table has plans (flag bit 1).
// Keep in sync with `GpuPlan` in `src/table.rs`. kind 0: t = j / divisor;
// 1: t = a; 2: the t where the length from the segment's start is a + j·b,
// from the row's `panels` boundaries (t, length) at `first_panel`.
struct Plan {
    kind: u32,
    a: f32,
    b: f32,
    first_panel: u32,
    panels: u32,
}

// A basis matrix M, row by row: row r of M · G is the coefficient of t^r.
struct Basis {
    rows: array<vec4<f32>, 4>,
}

// One dispatch over a chunk of samples.
struct Params {
    // Segment rows bound for this chunk.
    segment_count: u32,
    // Batch index of the chunk's first sample.
    sample_base: u32,
    // Samples in the chunk.
    sample_count: u32,
    // Consecutive samples each invocation writes (amortises its start-up).
    samples_per_invocation: u32,
    // Invocations per row of the 2-D grid (65535 workgroups per dimension).
    grid_width: u32,
    // Bit 0: write first derivatives; bit 1: binding 5 holds a plan per row.
    flags: u32,
    // Non-zero: neighbouring invocations write neighbouring samples.
    interleave: u32,
    // Output slots bound before the chunk's first sample (a caller's
    // buffer is bound from the 256-byte alignment at or below the chunk).
    store_skip: u32,
}

// The coefficients of 1, t, t², t³ relative to the origin, as four named
// vectors: no array indexed at run time, so they stay in registers (an
// indexed local array lands in scratch memory on lavapipe).
struct Coefficients {
    c0: vec4<f32>,
    c1: vec4<f32>,
    c2: vec4<f32>,
    c3: vec4<f32>,
}

// One row of M times G: ((g0·m.x + g1·m.y) + g2·m.z) + g3·m.w.
fn row(g: array<vec4<f32>, 4>, m: vec4<f32>) -> vec4<f32> {
    return g[0] * m.x + g[1] * m.y + g[2] * m.z + g[3] * m.w;
}

// M · G.
fn coefficients_of(g: array<vec4<f32>, 4>, m: Basis) -> Coefficients {
    return Coefficients(row(g, m.rows[0]), row(g, m.rows[1]), row(g, m.rows[2]), row(g, m.rows[3]));
}

// M · G of a full row.
fn coefficients(seg: Segment, m: Basis) -> Coefficients {
    return coefficients_of(seg.geometry, m);
}

// Sample j of a row lies at t = j / divisor, in integer-exact arithmetic
// up to 2^24 per segment (never f32 of a batch-wide index).
fn param(j: u32, divisor: u32) -> f32 {
    return f32(j) / f32(divisor);
}

// Horner in t, then back to absolute coordinates.
fn position(c: Coefficients, origin: vec4<f32>, t: f32) -> vec4<f32> {
    return ((c.c3 * t + c.c2) * t + c.c1) * t + c.c0 + origin;
}

// The first derivative in t.
fn velocity(c: Coefficients, t: f32) -> vec4<f32> {
    return (c.c3 * (3.0 * t) + c.c2 * 2.0) * t + c.c1;
}
