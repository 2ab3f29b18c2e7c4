// The evaluation shader's rows uploaded compactly (binding 1, 48 bytes
// each; src/gpu/compact.rs and docs/gpu.md#compact-upload): the origin
// and two vectors of each row, its third vector taken from the row before
// it. Rows of no samples (carriers) only hold that vector for the next
// row, and the first row of a chunk is always one.

// Keep in sync with `CompactRow` in src/gpu/compact.rs.
struct CompactRow {
    origin: vec3<f32>,
    first_sample: u32,
    a: vec3<f32>,
    // Bit 31: the divisor is the count less one.
    count: u32,
    b: vec3<f32>,
    basis: u32,
}

const LAST_ROW: u32 = 0x80000000u;

@group(0) @binding(1) var<storage, read> segments: array<CompactRow>;

fn row_first(s: u32) -> u32 {
    return segments[s].first_sample;
}

fn row_count(s: u32) -> u32 {
    return segments[s].count & ~LAST_ROW;
}

// G relative to the origin, as the full row holds it: Hermite (basis 0)
// [P0, P1, m0, m1] = [0, a, b of the row before, b]; cardinal
// [P-1, P0, P1, P2] = [-(a of the row before), 0, a, b].
fn load_row(s: u32) -> Row {
    let r = segments[s];
    let p = segments[max(s, 1u) - 1u];
    var g: array<vec4<f32>, 4>;
    if (r.basis == 0u) {
        g = array<vec4<f32>, 4>(vec4<f32>(0.0), vec4<f32>(r.a, 0.0), vec4<f32>(p.b, 0.0), vec4<f32>(r.b, 0.0));
    } else {
        g = array<vec4<f32>, 4>(vec4<f32>(-p.a, 0.0), vec4<f32>(0.0), vec4<f32>(r.a, 0.0), vec4<f32>(r.b, 0.0));
    }
    let count = r.count & ~LAST_ROW;
    let divisor = select(count, count - 1u, (r.count & LAST_ROW) != 0u);
    return Row(coefficients_of(g, bases[r.basis]), vec4<f32>(r.origin, 0.0), r.first_sample, count, divisor);
}
