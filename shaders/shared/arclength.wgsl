// Arc length along a segment and its inverse, per sample: the f32 evaluator
// of the arc-length sampling plans (docs/math.md#arc-length). Mirrors
// `solve_f32` in `src/arclength.rs` step for step; needs shared/segment.wgsl and the
// `panels` binding of eval.wgsl.

// Newton steps at most (`F32_ITERATIONS`), and the step, as a fraction
// of the panel, that ends the search (`CONVERGED`).
const ARC_ITERATIONS: u32 = 8u;
const ARC_CONVERGED: f32 = 1e-4;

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
// start on the cubic Hermite interpolant of t(s) over the panel (slopes
// 1 / speed; the chord where a speed is too small), then Newton steps kept
// inside the bracket the residuals leave (bisecting when a step would
// leave it, or where the speed vanishes), until a step is shorter than
// ARC_CONVERGED of the panel. The residual integrates from whichever end of
// the panel is nearer.
fn arc_t(c_in: Coefficients, s_in: f32, first: u32, count: u32) -> f32 {
    if (count < 2u) {
        return 0.0;
    }
    let last = first + count - 1u;
    let length = panels[last].y;
    let unit = 1.0 / length;
    if (!(length > 0.0) || !(unit < 3.0e38)) {
        return 0.0;
    }
    // Lengths in units of the segment's (speeds too): every square stays
    // within f32 whatever the coordinates' scale.
    var c = c_in;
    c.c1 = c.c1 * unit;
    c.c2 = c.c2 * unit;
    c.c3 = c.c3 * unit;
    let s = s_in * unit;
    var a = first;
    var b = last - 1u;
    while (a < b) {
        let m = (a + b + 1u) / 2u;
        if (panels[m].y * unit <= s) {
            a = m;
        } else {
            b = m - 1u;
        }
    }
    let t0 = panels[a].x;
    let s0 = panels[a].y * unit;
    let t1 = panels[a + 1u].x;
    let s1 = panels[a + 1u].y * unit;
    var lo = t0;
    var hi = t1;
    let v0 = speed(c, t0);
    let v1 = speed(c, t1);
    let h = s1 - s0;
    let dt = t1 - t0;
    var x = 0.0;
    if (h > 0.0) {
        x = clamp((s - s0) / h, 0.0, 1.0);
    }
    var t = t0 + dt * x;
    let m0 = h / v0;
    let m1 = h / v1;
    let hermite = t0 * ((1.0 + 2.0 * x) * (1.0 - x) * (1.0 - x)) + m0 * (x * (1.0 - x) * (1.0 - x)) + t1 * (x * x * (3.0 - 2.0 * x)) - m1 * (x * x * (1.0 - x));
    if (v0 > 0.0 && v1 > 0.0 && m0 <= 3.0 * dt && m1 <= 3.0 * dt && hermite >= t0 && hermite <= t1) {
        t = hermite;
    }
    for (var i = 0u; i < ARC_ITERATIONS; i++) {
        // The length from the nearer end of the panel: its roundings grow
        // with the interval integrated.
        var f: f32;
        if (t - t0 <= t1 - t) {
            f = s0 + length_from(c, t0, t) - s;
        } else {
            f = s1 - length_from(c, t, t1) - s;
        }
        if (f < 0.0) {
            lo = t;
        } else {
            hi = t;
        }
        let v = speed(c, t);
        let newton = t - f / v;
        if (v > 0.0 && newton >= lo && newton <= hi) {
            let step = abs(newton - t);
            t = newton;
            if (step <= ARC_CONVERGED * dt) {
                break;
            }
        } else {
            t = 0.5 * (lo + hi);
        }
    }
    return t;
}
