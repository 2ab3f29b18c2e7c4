// Arc length along a segment and its inverse, per sample: the f32 evaluator
// of the arc-length sampling plans (docs/math.md#arc-length). Mirrors
// `solve_f32` in `src/arclength.rs` step for step; needs shared/segment.wgsl.

// Newton steps (`F32_ITERATIONS`).
const ARC_ITERATIONS: u32 = 6u;

// |p'(t)|.
fn speed(c: Coefficients, t: f32) -> f32 {
    return length(velocity(c, t));
}

// The length from 0 to t: Gauss–Legendre with 5 nodes over [0, t] (`F32_NODES`).
fn length_to(c: Coefficients, t: f32) -> f32 {
    let h = 0.5 * t;
    var sum = 0.5688889 * speed(c, h);
    sum += 0.47862867 * (speed(c, h - h * 0.5384693) + speed(c, h + h * 0.5384693));
    sum += 0.23692688 * (speed(c, h - h * 0.90617985) + speed(c, h + h * 0.90617985));
    return h * sum;
}

// The t at which the length from 0 is s, on a segment of length `len`:
// Newton from s / len, each step kept inside the bracket the residuals
// leave (bisecting when it would leave it, or where the speed vanishes).
fn arc_t(c: Coefficients, s: f32, len: f32) -> f32 {
    if (!(len > 0.0)) {
        return 0.0;
    }
    var t = clamp(s / len, 0.0, 1.0);
    var lo = 0.0;
    var hi = 1.0;
    for (var i = 0u; i < ARC_ITERATIONS; i++) {
        let f = length_to(c, t) - s;
        if (f < 0.0) {
            lo = t;
        } else {
            hi = t;
        }
        let v = speed(c, t);
        let newton = t - f / v;
        if (v > 0.0 && newton >= lo && newton <= hi) {
            t = newton;
        } else {
            t = 0.5 * (lo + hi);
        }
    }
    return t;
}
