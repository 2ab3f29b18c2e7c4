// Arc length along a segment and its inverse, per sample: the f32 evaluator
// of the arc-length sampling plans (docs/math.md#arc-length). Mirrors
// `solve_f32` in `src/arclength.rs` step for step; needs shared/segment.wgsl and the
// `panels` binding of eval.wgsl.

// Newton steps (`F32_ITERATIONS`).
const ARC_ITERATIONS: u32 = 3u;

// |p'(t)|.
fn speed(c: Coefficients, t: f32) -> f32 {
    return length(velocity(c, t));
}

// The length from t0 to t: Gauss–Legendre with 5 nodes (`F32_NODES`).
fn length_from(c: Coefficients, t0: f32, t: f32) -> f32 {
    let h = 0.5 * (t - t0);
    let m = t0 + h;
    var sum = 0.5688889 * speed(c, m);
    sum += 0.47862867 * (speed(c, m - h * 0.5384693) + speed(c, m + h * 0.5384693));
    sum += 0.23692688 * (speed(c, m - h * 0.90617985) + speed(c, m + h * 0.90617985));
    return h * sum;
}

// The t at which the length from 0 is s, on a segment whose `count`
// panel boundaries (t, length from its start) begin at `panels[first]`
// (the eval shader's binding): the target's panel by binary search, a
// start interpolated linearly within it, then Newton steps kept inside the
// bracket the residuals leave (bisecting when a step would leave it, or
// where the speed vanishes).
fn arc_t(c: Coefficients, s: f32, first: u32, count: u32) -> f32 {
    let last = first + count - 1u;
    if (!(panels[last].y > 0.0)) {
        return 0.0;
    }
    var a = first;
    var b = last - 1u;
    while (a < b) {
        let m = (a + b + 1u) / 2u;
        if (panels[m].y <= s) {
            a = m;
        } else {
            b = m - 1u;
        }
    }
    let p0 = panels[a];
    let p1 = panels[a + 1u];
    let t0 = p0.x;
    let s0 = p0.y;
    var lo = t0;
    var hi = p1.x;
    var t = t0;
    if (p1.y > s0) {
        t = t0 + (p1.x - t0) * clamp((s - s0) / (p1.y - s0), 0.0, 1.0);
    }
    for (var i = 0u; i < ARC_ITERATIONS; i++) {
        let f = s0 + length_from(c, t0, t) - s;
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
