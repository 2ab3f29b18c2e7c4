//! Rotation-minimising frames along sampled curves (docs/math.md#frames):
//! for every sample the unit tangent `T`, a normal `N` and the binormal
//! `B = T × N`, with `N` turning as little as possible about `T` from one
//! sample to the next.
//!
//! The frames come from the double-reflection method (Wang, Jüttler,
//! Zheng and Liu, "Computation of rotation minimizing frames", ACM TOG
//! 2008): the frame at sample `i + 1` is the one at `i` reflected in the
//! plane bisecting the chord `x_{i+1} − x_i`, then in the plane that takes
//! the reflected tangent onto `T_{i+1}`. It is a running product along the
//! curve, done on the CPU per curve (each curve's samples in order; the
//! curves in parallel, by the caller).
//!
//! One body (`frames!`) gives the f64 reference ([`rotation_minimizing`])
//! and the f32 path ([`rotation_minimizing_f32`]), which works on the
//! evaluators' f32 samples.
//!
//! Defined whatever the input: a zero derivative takes the neighbouring
//! sample's tangent (the chord's when none has one), coincident samples
//! keep the frame, and the first normal, given or not, is made
//! perpendicular to the first tangent. A closed curve's frame is turned
//! back onto itself by spreading the closing twist evenly along the
//! curve's chord length.

use glam::{DVec3, Vec3};

/// One sample's frame: orthonormal, right-handed (`binormal = tangent × normal`).
/// Laid out as its three vectors in order (`Frame<Vec3>` is nine `f32`),
/// which the vector path of [`rotation_minimizing_lanes`] writes whole.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Frame<V> {
    /// The unit tangent `T`.
    pub tangent: V,
    /// The rotation-minimising normal `N`.
    pub normal: V,
    /// `B = T × N`.
    pub binormal: V,
}

/// The first normal when none is given: perpendicular to `T`, toward the
/// coordinate axis least aligned with it (x for a tangent along z, and
/// the earlier axis on a tie).
macro_rules! frames {
    ($name:ident, $default_normal:ident, $near_unit:ident, $near_factor:ident, $near:ident, $walk:ident, $twist:ident, $v:ty, $s:ty, $tolerance:expr) => {
        /// The default first normal for the unit tangent `t`.
        #[must_use]
        pub fn $default_normal(t: $v) -> $v {
            let a = t.abs();
            let axis = if a.x <= a.y && a.x <= a.z {
                <$v>::X
            } else if a.y <= a.z {
                <$v>::Y
            } else {
                <$v>::Z
            };
            (axis - t * axis.dot(t)).normalize()
        }

        /// `w` of unit length, where its squared length `1 + δ` is within
        /// `|δ| <` this of 1 already, by one Newton step of `1/√x` from 1:
        /// `w·(3 − |w|²)/2`, off the exact quotient by `(3/8)·δ²`, below
        /// the type's round-off. The frames' normal is nearly unit at
        /// every step (reflections drift from unit length by round-off
        /// alone), so the step spares each sample a square root and a
        /// division; further off, `try_normalize`.
        const $near: $s = $tolerance;

        /// For a squared length `ww`, the Newton step's factor and whether
        /// it applies (`ww` within the tolerance above of 1): the one home
        /// of the step, for one curve at a time and the lanes alike.
        #[inline(always)]
        fn $near_factor(ww: $s) -> ($s, bool) {
            (1.5 - 0.5 * ww, (ww - 1.0).abs() < $near)
        }

        /// `w` made unit (see the tolerance above); `None` where it has no direction.
        #[inline(always)]
        fn $near_unit(w: $v) -> Option<$v> {
            match $near_factor(w.dot(w)) {
                (factor, true) => Some(w * factor),
                _ => w.try_normalize(),
            }
        }

        /// The running product along one curve, a sample at a time: what
        /// the frames of a curve evaluated in pieces carry from one piece
        /// to the next.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $walk {
            /// The last tangent (the first, before any sample).
            pub tangent: $v,
            /// The running normal, as the reflections leave it: not made
            /// unit or perpendicular to the tangent again at each step, since
            /// reflections are linear and keep both up to round-off, and
            /// doing so in the running product would put a square root and
            /// a division into every step's wait on the one before.
            pub normal: $v,
            /// The last sample; `None` before the first.
            pub last: Option<$v>,
        }

        impl $walk {
            /// The walk of a curve whose first tangent is `first_tangent`
            /// (its first derivative that has a direction, else its
            /// chord's, else x), from `first_normal` (see
            /// [`rotation_minimizing`]).
            #[must_use]
            pub fn start(first_tangent: $v, first_normal: Option<$v>) -> Self {
                let t = first_tangent;
                $walk { tangent: t, normal: Self::first_normal(t, first_normal), last: None }
            }

            /// The first normal for the unit tangent `t`: `given` made
            /// perpendicular to `t` and unit ([`Self::across`]), or the
            /// default where it has no direction across `t`.
            #[must_use]
            pub fn first_normal(t: $v, given: Option<$v>) -> $v {
                given.and_then(|v| Self::across(t, v)).unwrap_or_else(|| $default_normal(t))
            }

            /// `v` made perpendicular to the unit tangent `t` and unit;
            /// `None` where it has no direction across `t`: zero, not
            /// finite, or parallel to `t`, where what the projection
            /// leaves is below `256 ε` of `v`'s length (round-off, whose
            /// direction is noise and may lie along `t` itself).
            #[must_use]
            pub fn across(t: $v, v: $v) -> Option<$v> {
                let across = v - t * v.dot(t);
                let floor = <$s>::EPSILON * 256.0;
                if across.length_squared() > floor * floor * v.length_squared() {
                    // Projected again: the first leaves a part along `t` of
                    // the rounding of `v·t` (about ε|v|, up to 1/256 of
                    // `across` near the floor: a first frame 10⁻⁴ from
                    // orthonormal in f32); the second leaves ε|across|.
                    (across - t * across.dot(t)).try_normalize()
                } else {
                    None
                }
            }

            /// The walk of the curve through `points` with `derivatives`
            /// (the first tangent from them, see [`Self::start`]).
            #[must_use]
            pub fn of(points: &[$v], derivatives: &[$v], first_normal: Option<$v>) -> Self {
                let n = points.len().min(derivatives.len());
                let first_good = derivatives[..n].iter().find_map(|&d| d.try_normalize());
                let chord = if n > 0 { (points[n - 1] - points[0]).try_normalize() } else { None };
                Self::start(first_good.or(chord).unwrap_or(<$v>::X), first_normal)
            }

            /// The frame of the next sample, at `point` with derivative
            /// `derivative`.
            pub fn step(&mut self, point: $v, derivative: $v) -> Frame<$v> {
                // A zero (or non-finite) derivative keeps the previous tangent.
                let (t, r) = (self.tangent, self.normal);
                let next = derivative.try_normalize().unwrap_or(t);
                // The first sample's normal is the start's, unit and
                // perpendicular already.
                let mut normal = r;
                if let Some(previous) = self.last {
                    // Double reflection: in the plane bisecting the chord,
                    // then in the one taking the reflected tangent to the next.
                    let v1 = point - previous;
                    let c1 = v1.dot(v1);
                    let (r_l, t_l) = if c1 > 0.0 && c1.is_finite() {
                        (r - v1 * ((2.0 as $s) / c1 * v1.dot(r)), t - v1 * ((2.0 as $s) / c1 * v1.dot(t)))
                    } else {
                        (r, t)
                    };
                    let v2 = next - t_l;
                    let c2 = v2.dot(v2);
                    let r = if c2 > 0.0 && c2.is_finite() { r_l - v2 * ((2.0 as $s) / c2 * v2.dot(r_l)) } else { r_l };
                    (self.normal, normal) = Self::frame_normal(r, next);
                }
                self.tangent = next;
                self.last = Some(point);
                Frame { tangent: next, normal, binormal: next.cross(normal) }
            }

            /// The frame's normal at tangent `t` from the running normal
            /// `r`: perpendicular to `t` and of unit length again, against
            /// round-off's drift; and the running normal to go on from,
            /// `r` as it is (see the field), or the default where `r` has
            /// no direction across `t` (then the frame's normal too).
            #[inline(always)]
            fn frame_normal(r: $v, t: $v) -> ($v, $v) {
                match $near_unit(r - t * r.dot(t)) {
                    Some(n) => (r, n),
                    None => {
                        let d = $default_normal(t);
                        (d, d)
                    }
                }
            }
        }

        /// The rotation-minimising frames of the samples `points` with
        /// derivatives `derivatives` (any length; only their directions
        /// matter), starting from `first_normal` (made perpendicular to
        /// the first tangent; the default of the axis least aligned with
        /// it when `None` or parallel to it). `closed`: the curve returns
        /// to its first sample, and the frames are turned so that the last
        /// meets the first. Appended to `out`.
        pub fn $name(points: &[$v], derivatives: &[$v], first_normal: Option<$v>, closed: bool, out: &mut Vec<Frame<$v>>) {
            let n = points.len().min(derivatives.len());
            if n == 0 {
                return;
            }
            let start = out.len();
            let mut walk = $walk::of(points, derivatives, first_normal);
            out.extend((0..n).map(|i| walk.step(points[i], derivatives[i])));
            if closed && n > 1 {
                let frames = &mut out[start..];
                let twist = $twist::of(points, frames[0], frames[frames.len() - 1]);
                twist.turn(points, 0.0, frames);
            }
        }

        /// The turn that makes a closed curve's last frame meet its first:
        /// the angle from the last normal to the first, about the first
        /// tangent, spread along the chord length.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $twist {
            /// The closing angle.
            pub angle: $s,
            /// The curve's chord length, the sum over its samples in order.
            pub total: $s,
        }

        impl $twist {
            /// The twist of a closed curve through `points`, whose frames
            /// (before the twist) start with `first` and end with `last`.
            #[must_use]
            pub fn of(points: &[$v], first: Frame<$v>, last: Frame<$v>) -> Self {
                let total: $s = points.windows(2).map(|w| Self::chord(w[1] - w[0])).sum();
                Self::new(first, last, total)
            }

            /// `|d|`, also where its square overflows (coordinates beyond
            /// about 10¹⁹ in f32): there scaled by its largest component.
            #[must_use]
            pub fn chord(d: $v) -> $s {
                let l = d.length();
                if l.is_finite() {
                    return l;
                }
                // (An infinite length has a largest component above 0.)
                let m = d.abs().max_element();
                if m.is_finite() {
                    m * (d / m).length()
                } else {
                    l
                }
            }

            /// The twist from the first and last frames and the chord length.
            #[must_use]
            pub fn new(first: Frame<$v>, last: Frame<$v>, total: $s) -> Self {
                let angle = last.normal.cross(first.normal).dot(first.tangent).atan2(last.normal.dot(first.normal));
                $twist { angle, total }
            }

            /// Turns `frames`, those of `points`, the first of them
            /// `along` from the curve's start; returns the chord length
            /// at the last.
            pub fn turn(&self, points: &[$v], mut along: $s, frames: &mut [Frame<$v>]) -> $s {
                // A length beyond the number type (chords of infinite
                // length) has no fraction to spread the twist by.
                if !(self.total > 0.0) || !self.total.is_finite() || !self.angle.is_finite() {
                    return along;
                }
                for (i, f) in frames.iter_mut().enumerate() {
                    if i > 0 {
                        along += Self::chord(points[i] - points[i - 1]);
                    }
                    let (sin, cos) = (self.angle * along / self.total).sin_cos();
                    // Rotate N about T (Rodrigues; N ⟂ T).
                    f.normal = f.normal * cos + f.tangent.cross(f.normal) * sin;
                    f.binormal = f.tangent.cross(f.normal);
                }
                along
            }
        }
    };
}

// Nearly unit within 2⁻²⁷ in f64 and 2⁻¹² in f32, where (3/8)·δ² is 3/16
// and 3/8 of half an ulp of 1.
frames!(rotation_minimizing, default_normal, near_unit, near_factor, NEAR_UNIT, Walk, Twist, DVec3, f64, 1.0 / (1u64 << 27) as f64);
frames!(rotation_minimizing_f32, default_normal_f32, near_unit_f32, near_factor_f32, NEAR_UNIT_F32, WalkF32, TwistF32, Vec3, f32, 1.0 / (1u32 << 12) as f32);

/// Curves framed together by [`rotation_minimizing_lanes`] in 256-bit
/// vectors (sixteen, two vectors' worth, ran slower on a machine without
/// AVX-512).
pub const LANES: usize = 8;

/// Curves framed together where the processor has AVX-512 ([`lanes`]):
/// one 512-bit vector's worth, the same instructions a step as eight in
/// 256 bits for twice the curves (the lanes are bound by their arithmetic).
pub const WIDE_LANES: usize = 16;

/// The curves this processor frames together best from samples in cache
/// (as the batch frames each chunk it evaluates): [`WIDE_LANES`] with
/// AVX-512, else [`LANES`].
#[must_use]
pub fn lanes() -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        return WIDE_LANES;
    }
    LANES
}

/// `s` as `L` consecutive slices of `len` items (the output of
/// [`rotation_minimizing_lanes`] for curves stored back to back).
///
/// # Panics
/// When `s` is shorter than `L · len`.
pub fn split_lanes<T, const L: usize>(s: &mut [T], len: usize) -> [&mut [T]; L] {
    let mut rest = &mut s[..L * len];
    std::array::from_fn(|_| {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
        rest = tail;
        head
    })
}

/// The frames of open curves of `len` samples each, stored back to back
/// (`positions`, `derivatives` and `out` alike, a whole number of curves),
/// with the default first normal: [`LANES`] curves at a time, the rest
/// one at a time. The same bits as [`rotation_minimizing_f32`] of each.
/// Eight lanes even with AVX-512: framing the hair workload's 24.9 M
/// samples from memory, sixteen took 140–150 ms against 117–122 (one
/// thread), though in cache they are faster (what [`lanes`] is for):
/// probably the 48 streams of sixteen curves' samples and frames, against
/// 24, outrun the processor's prefetchers.
pub fn rotation_minimizing_runs(positions: &[glam::Vec4], derivatives: &[glam::Vec4], len: usize, out: &mut [Frame<Vec3>]) {
    if len == 0 {
        return;
    }
    let group = LANES * len;
    let mut chunks = out.chunks_mut(group).zip(positions.chunks(group)).zip(derivatives.chunks(group));
    for ((f, p), d) in &mut chunks {
        if f.len() == group && p.len() == group && d.len() == group {
            rotation_minimizing_lanes::<LANES>(std::array::from_fn(|k| &p[k * len..(k + 1) * len]), std::array::from_fn(|k| &d[k * len..(k + 1) * len]), [None; LANES], split_lanes(f, len));
            continue;
        }
        let (mut x, mut v, mut one) = (Vec::new(), Vec::new(), Vec::new());
        for ((f, p), d) in f.chunks_mut(len).zip(p.chunks(len)).zip(d.chunks(len)) {
            x.clear();
            v.clear();
            one.clear();
            x.extend(p.iter().map(|q| q.truncate()));
            v.extend(d.iter().map(|q| q.truncate()));
            rotation_minimizing_f32(&x, &v, None, false, &mut one);
            f.copy_from_slice(&one);
        }
    }
}

/// [`rotation_minimizing_f32`] of `L` open curves of the same sample
/// count at once ([`LANES`] or [`WIDE_LANES`]), with the same bits as one at a time: the same
/// operations in the same order in each lane, the degenerate cases chosen
/// per lane, so the compiler turns the lanes into vectors and the curves'
/// running products overlap instead of waiting on each other. The samples
/// are the evaluators' (`w` ignored); `out[l]` must hold curve `l`'s frames.
pub fn rotation_minimizing_lanes<const L: usize>(points: [&[glam::Vec4]; L], derivatives: [&[glam::Vec4]; L], first_normals: [Option<Vec3>; L], out: [&mut [Frame<Vec3>]; L]) {
    const { assert!(L == LANES || L == WIDE_LANES, "LANES or WIDE_LANES curves") };
    #[cfg(target_arch = "x86_64")]
    {
        if L == WIDE_LANES && std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the feature was detected at run time.
            unsafe { lanes_avx512(points, derivatives, first_normals, out) };
            return;
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the feature was detected at run time.
            unsafe { lanes_avx(points, derivatives, first_normals, out) };
            return;
        }
    }
    lanes_any(points, derivatives, first_normals, out);
}

/// The lanes compiled for AVX2: its 256-bit integer compares test the
/// lanes' floats for finiteness in one instruction (AVX's take four).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lanes_avx<const L: usize>(points: [&[glam::Vec4]; L], derivatives: [&[glam::Vec4]; L], first_normals: [Option<Vec3>; L], out: [&mut [Frame<Vec3>]; L]) {
    lanes_with::<true, L>(points, derivatives, first_normals, out);
}

/// The lanes compiled for AVX-512: sixteen lanes are one vector.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn lanes_avx512<const L: usize>(points: [&[glam::Vec4]; L], derivatives: [&[glam::Vec4]; L], first_normals: [Option<Vec3>; L], out: [&mut [Frame<Vec3>]; L]) {
    lanes_with::<true, L>(points, derivatives, first_normals, out);
}

fn lanes_any<const L: usize>(points: [&[glam::Vec4]; L], derivatives: [&[glam::Vec4]; L], first_normals: [Option<Vec3>; L], out: [&mut [Frame<Vec3>]; L]) {
    lanes_with::<false, L>(points, derivatives, first_normals, out);
}

/// The body of [`rotation_minimizing_lanes`]; `AVX`: the samples are read
/// and the frames written by [`x86`]'s transposes (the same values), which
/// only a caller compiled for AVX may ask for.
#[inline(always)]
fn lanes_with<const AVX: bool, const L: usize>(points: [&[glam::Vec4]; L], derivatives: [&[glam::Vec4]; L], first_normals: [Option<Vec3>; L], out: [&mut [Frame<Vec3>]; L]) {
    let n = (0..L).map(|l| points[l].len().min(derivatives[l].len()).min(out[l].len())).min().unwrap_or(0);
    if n == 0 {
        return;
    }
    // Every lane exactly `n` long, which lets the compiler drop the bounds
    // checks of the loop over the samples (a fifth of its instructions).
    let (points, derivatives) = (points.map(|p| &p[..n]), derivatives.map(|d| &d[..n]));
    let mut out = out.map(|o| &mut o[..n]);
    // The start, per lane, as the one-curve path takes it.
    let start: [(Vec3, Vec3); L] = std::array::from_fn(|l| {
        let (p, d) = (points[l], derivatives[l]);
        let first_good = d[..n].iter().find_map(|&d| d.truncate().try_normalize());
        let chord = (p[n - 1].truncate() - p[0].truncate()).try_normalize();
        let t = first_good.or(chord).unwrap_or(Vec3::X);
        let r = WalkF32::first_normal(t, first_normals[l]);
        (t, r)
    });
    // The state of each lane, component by component; every step is one
    // loop over the lanes with the degenerate cases as selects, which the
    // compiler turns into vector instructions.
    let (mut tx, mut ty, mut tz) = (start.map(|s| s.0.x), start.map(|s| s.0.y), start.map(|s| s.0.z));
    let (mut rx, mut ry, mut rz) = (start.map(|s| s.1.x), start.map(|s| s.1.y), start.map(|s| s.1.z));
    // Each step's frame normal (the running one made unit and perpendicular).
    let (mut ox, mut oy, mut oz) = (rx, ry, rz);
    let [mut qx, mut qy, mut qz] = load::<AVX, L>(&points, 0);
    // Each step's frames are scattered to the curves one step late, from a
    // copy of the lanes made at the end of the step: read back at once,
    // the lanes' vector stores stall the scalar loads that scatter them
    // (a store does not forward to loads of its parts), which cost more
    // than all the frames' arithmetic. For the same reason the first
    // sample is taken apart, so that no step's stores are masked by it.
    let mut staged = [[0.0f32; L]; 9];
    let [dx, dy, dz] = load::<AVX, L>(&derivatives, 0);
    for l in 0..L {
        (tx[l], ty[l], tz[l]) = unit_or(dx[l], dy[l], dz[l], (tx[l], ty[l], tz[l]));
    }
    stage(&mut staged, [&tx, &ty, &tz, &ox, &oy, &oz]);
    for i in 1..n {
        let ([dx, dy, dz], [px, py, pz]) = (load::<AVX, L>(&derivatives, i), load::<AVX, L>(&points, i));
        let mut far = [0u32; L];
        for l in 0..L {
            let (nx, ny, nz) = unit_or(dx[l], dy[l], dz[l], (tx[l], ty[l], tz[l]));
            // Reflect in the plane bisecting the chord ...
            let (v1x, v1y, v1z) = (px[l] - qx[l], py[l] - qy[l], pz[l] - qz[l]);
            let c1 = (v1x * v1x) + (v1y * v1y) + (v1z * v1z);
            let k1 = 2.0 / c1;
            let a = k1 * ((v1x * rx[l]) + (v1y * ry[l]) + (v1z * rz[l]));
            let b = k1 * ((v1x * tx[l]) + (v1y * ty[l]) + (v1z * tz[l]));
            let reflect = positive_finite(c1);
            let (lx, ly, lz) = if reflect { (rx[l] - v1x * a, ry[l] - v1y * a, rz[l] - v1z * a) } else { (rx[l], ry[l], rz[l]) };
            let (ux, uy, uz) = if reflect { (tx[l] - v1x * b, ty[l] - v1y * b, tz[l] - v1z * b) } else { (tx[l], ty[l], tz[l]) };
            // ... then in the one taking the reflected tangent to the next.
            let (v2x, v2y, v2z) = (nx - ux, ny - uy, nz - uz);
            let c2 = (v2x * v2x) + (v2y * v2y) + (v2z * v2z);
            let k = (2.0 / c2) * ((v2x * lx) + (v2y * ly) + (v2z * lz));
            let (sx, sy, sz) = if positive_finite(c2) { (lx - v2x * k, ly - v2y * k, lz - v2z * k) } else { (lx, ly, lz) };
            // The frame's normal: perpendicular to the tangent and of unit
            // length again. The running normal goes on as it is (see
            // `WalkF32::normal`), so this is off the chain of steps.
            let m = (sx * nx) + (sy * ny) + (sz * nz);
            let (wx, wy, wz) = (sx - nx * m, sy - ny * m, sz - nz * m);
            // Nearly unit already (`near_unit_f32`); the rest, rare, below.
            let (newton, near) = near_factor_f32((wx * wx) + (wy * wy) + (wz * wz));
            far[l] = if near { 0 } else { u32::MAX };
            (rx[l], ry[l], rz[l]) = (sx, sy, sz);
            (ox[l], oy[l], oz[l]) = (wx * newton, wy * newton, wz * newton);
            (tx[l], ty[l], tz[l]) = (nx, ny, nz);
        }
        (qx, qy, qz) = (px, py, pz);
        if far.iter().fold(0, |a, &f| a | f) != 0 {
            // On copies: the lanes' own arrays, indexed by constants only,
            // stay in registers.
            let (mut r, mut o) = ([rx, ry, rz], [ox, oy, oz]);
            far_lanes(&far, &[tx, ty, tz], &mut r, &mut o);
            ([rx, ry, rz], [ox, oy, oz]) = (r, o);
        }
        scatter::<AVX, L>(&staged, &mut out, i - 1);
        stage(&mut staged, [&tx, &ty, &tz, &ox, &oy, &oz]);
    }
    scatter::<AVX, L>(&staged, &mut out, n - 1);
}

/// The lanes of [`lanes_with`] whose frame normal is not nearly unit
/// (`far`, degenerate cases only): that normal, and the running one, by
/// the rule that one curve at a time follows (`WalkF32::frame_normal`),
/// from the running normal `r` and tangent `t` (component by component)
/// of this step.
#[cold]
#[inline(never)]
fn far_lanes<const L: usize>(far: &[u32; L], t: &[[f32; L]; 3], r: &mut [[f32; L]; 3], o: &mut [[f32; L]; 3]) {
    for l in (0..L).filter(|&l| far[l] != 0) {
        let (rl, tl) = (Vec3::new(r[0][l], r[1][l], r[2][l]), Vec3::new(t[0][l], t[1][l], t[2][l]));
        let (rn, ol) = WalkF32::frame_normal(rl, tl);
        (r[0][l], r[1][l], r[2][l]) = (rn.x, rn.y, rn.z);
        (o[0][l], o[1][l], o[2][l]) = (ol.x, ol.y, ol.z);
    }
}

/// `x > 0 && x.is_finite()`, as one test of the bits: those of the
/// positive finite floats, less one, are exactly the integers below
/// `0x7F7F_FFFF` (0, infinity, NaN and the negative floats fall outside).
/// Written as the two tests, each of the lanes' three uses compiled to
/// seven to nine integer instructions; this is three (an add and an
/// unsigned compare), and a step of the lanes 274 instructions instead of
/// 298.
#[inline(always)]
fn positive_finite(x: f32) -> bool {
    x.to_bits().wrapping_sub(1) < 0x7F7F_FFFF
}

/// The unit vector along `(x, y, z)` (glam's `try_normalize`), else `keep`.
#[inline(always)]
fn unit_or(x: f32, y: f32, z: f32, keep: (f32, f32, f32)) -> (f32, f32, f32) {
    let rcp = 1.0 / ((x * x) + (y * y) + (z * z)).sqrt();
    if positive_finite(rcp) {
        (x * rcp, y * rcp, z * rcp)
    } else {
        keep
    }
}

/// The lanes' frames, `T` and `N` component by component with `B = T × N`
/// (as `Vec3::cross` computes it), as the rows [`scatter`] writes.
#[inline(always)]
fn stage<const L: usize>(staged: &mut [[f32; L]; 9], [tx, ty, tz, rx, ry, rz]: [&[f32; L]; 6]) {
    for l in 0..L {
        let (bx, by, bz) = ((ty[l] * rz[l]) - (ry[l] * tz[l]), (tz[l] * rx[l]) - (rz[l] * tx[l]), (tx[l] * ry[l]) - (rx[l] * ty[l]));
        for (k, x) in [tx[l], ty[l], tz[l], rx[l], ry[l], rz[l], bx, by, bz].into_iter().enumerate() {
            staged[k][l] = x;
        }
    }
}

/// Sample `i` of each lane's curve, component by component.
#[inline(always)]
fn load<const AVX: bool, const L: usize>(v: &[&[glam::Vec4]; L], i: usize) -> [[f32; L]; 3] {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: AVX is asked for only by a caller compiled for it.
        return unsafe { x86::load(v, i) };
    }
    [std::array::from_fn(|l| v[l][i].x), std::array::from_fn(|l| v[l][i].y), std::array::from_fn(|l| v[l][i].z)]
}

/// Writes the staged frames of [`lanes_with`] (`T`, `N`, `B` component by
/// component, each a row of lanes) as frame `i` of each lane's curve.
#[inline(always)]
fn scatter<const AVX: bool, const L: usize>(staged: &[[f32; L]; 9], out: &mut [&mut [Frame<Vec3>]; L], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: AVX is asked for only by a caller compiled for it.
        unsafe { x86::scatter(staged, out, i) };
        return;
    }
    for (l, out) in out.iter_mut().enumerate() {
        let v = |k: usize| Vec3::new(staged[k][l], staged[k + 1][l], staged[k + 2][l]);
        out[i] = Frame { tangent: v(0), normal: v(3), binormal: v(6) };
    }
}

/// The lanes' samples in and frames out by vector transposes: a lane's
/// sample is one 16-byte load, its frame two 16-byte stores and one 4-byte
/// store, where one float at a time had cost more than the arithmetic.
/// Without a target feature of their own, so that they inline into the
/// AVX caller (whose feature the intrinsics then inline under); callers
/// must be compiled for AVX.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Frame, LANES};
    use glam::{Vec3, Vec4};
    use std::arch::x86_64::*;

    const _: () = assert!(std::mem::size_of::<Frame<Vec3>>() == 9 * 4 && LANES == 8);

    /// Sample `i` of each lane as rows of x, y and z, eight lanes at a time
    /// (`L` a multiple of eight): lanes `l` and `l + 4` of each eight share
    /// a register, then a 4 × 4 transpose in each half.
    #[inline(always)]
    pub unsafe fn load<const L: usize>(v: &[&[Vec4]; L], i: usize) -> [[f32; L]; 3] {
        let mut rows = [[0.0f32; L]; 3];
        for e in (0..L).step_by(LANES) {
            let mut a = [_mm256_setzero_ps(); 4];
            for (l, a) in a.iter_mut().enumerate() {
                let (lo, hi): (*const Vec4, *const Vec4) = (&v[e + l][i], &v[e + l + 4][i]);
                *a = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(_mm_loadu_ps(lo.cast())), _mm_loadu_ps(hi.cast()));
            }
            // [x0 x1 y0 y1 | x4 x5 y4 y5], [z0 z1 w0 w1 | …], and lanes 2, 3 (6, 7).
            let (t0, t1) = (_mm256_unpacklo_ps(a[0], a[1]), _mm256_unpackhi_ps(a[0], a[1]));
            let (t2, t3) = (_mm256_unpacklo_ps(a[2], a[3]), _mm256_unpackhi_ps(a[2], a[3]));
            for (row, r) in rows.iter_mut().zip([_mm256_shuffle_ps::<0x44>(t0, t2), _mm256_shuffle_ps::<0xEE>(t0, t2), _mm256_shuffle_ps::<0x44>(t1, t3)]) {
                _mm256_storeu_ps(row[e..e + LANES].as_mut_ptr(), r);
            }
        }
        rows
    }

    /// Frame `i` of each lane from the staged rows (`T.x … B.z`), eight
    /// lanes at a time ([`load`]'s `L`): an 8 × 8 transpose of the first
    /// eight rows, stored per lane, then each lane's `B.z`.
    #[inline(always)]
    pub unsafe fn scatter<const L: usize>(staged: &[[f32; L]; 9], out: &mut [&mut [Frame<Vec3>]; L], i: usize) {
        for e in (0..L).step_by(LANES) {
            scatter_eight(std::array::from_fn(|k| staged[k][e..e + LANES].as_ptr()), &mut out[e..e + LANES], i);
        }
    }

    /// [`scatter`] of the eight lanes whose staged rows start at `rows`
    /// into `out` (eight curves).
    #[inline(always)]
    unsafe fn scatter_eight(rows: [*const f32; 9], out: &mut [&mut [Frame<Vec3>]], i: usize) {
        let r: [__m256; 9] = std::array::from_fn(|k| _mm256_loadu_ps(rows[k]));
        let t: [__m256; 8] = std::array::from_fn(|k| if k % 2 == 0 { _mm256_unpacklo_ps(r[k], r[k + 1]) } else { _mm256_unpackhi_ps(r[k - 1], r[k]) });
        // s[0]: rows 0–3 of lanes 0 | 4; s[1]: lanes 1 | 5; s[2]: 2 | 6;
        // s[3]: 3 | 7; s[4..8]: the same of rows 4–7.
        let s = [
            _mm256_shuffle_ps::<0x44>(t[0], t[2]),
            _mm256_shuffle_ps::<0xEE>(t[0], t[2]),
            _mm256_shuffle_ps::<0x44>(t[1], t[3]),
            _mm256_shuffle_ps::<0xEE>(t[1], t[3]),
            _mm256_shuffle_ps::<0x44>(t[4], t[6]),
            _mm256_shuffle_ps::<0xEE>(t[4], t[6]),
            _mm256_shuffle_ps::<0x44>(t[5], t[7]),
            _mm256_shuffle_ps::<0xEE>(t[5], t[7]),
        ];
        let (lo, hi) = (_mm256_castps256_ps128(r[8]), _mm256_extractf128_ps::<1>(r[8]));
        for q in 0..4 {
            let (a, b): (*mut Frame<Vec3>, *mut Frame<Vec3>) = (&mut out[q][i], &mut out[q + 4][i]);
            let (a, b) = (a.cast::<f32>(), b.cast::<f32>());
            // Each frame's first eight floats as two 16-byte halves, not
            // one 32-byte store of a cross-half permute: `vperm2f128` is
            // 8 micro-ops on the first Zen, an extract to memory 2. The
            // fence only keeps the compiler from merging the halves back
            // into the permute.
            _mm_storeu_ps(a, _mm256_castps256_ps128(s[q]));
            _mm_storeu_ps(a.add(4), _mm256_castps256_ps128(s[q + 4]));
            _mm_storeu_ps(b, _mm256_extractf128_ps::<1>(s[q]));
            std::sync::atomic::compiler_fence(std::sync::atomic::Ordering::Release);
            _mm_storeu_ps(b.add(4), _mm256_extractf128_ps::<1>(s[q + 4]));
            let (za, zb) = match q {
                0 => (_mm_extract_ps::<0>(lo), _mm_extract_ps::<0>(hi)),
                1 => (_mm_extract_ps::<1>(lo), _mm_extract_ps::<1>(hi)),
                2 => (_mm_extract_ps::<2>(lo), _mm_extract_ps::<2>(hi)),
                _ => (_mm_extract_ps::<3>(lo), _mm_extract_ps::<3>(hi)),
            };
            a.add(8).cast::<i32>().write_unaligned(za);
            b.add(8).cast::<i32>().write_unaligned(zb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    #[test]
    fn the_bit_test_of_positive_finite_floats_is_the_two_tests() {
        let specials = [0.0, -0.0, f32::MIN_POSITIVE, -f32::MIN_POSITIVE, f32::from_bits(1), -f32::from_bits(1), 1.0, -1.0, f32::MAX, f32::MIN, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -f32::NAN];
        // Every special value, and a sweep of every bit pattern in steps
        // of a prime (both ends of each sign's range included).
        let sweep = (0..=u32::MAX / 65_521).map(|k| f32::from_bits(k * 65_521));
        for x in specials.into_iter().chain(sweep).chain([f32::from_bits(0x7F7F_FFFF), f32::from_bits(0x7F80_0001), f32::from_bits(u32::MAX)]) {
            assert_eq!(positive_finite(x), x > 0.0 && x.is_finite(), "{x:e} ({:#010x})", x.to_bits());
        }
    }

    /// A chord so short that its square is subnormal overflows the
    /// reflection's factor `2/c1`: the normal has no direction there, and
    /// the lanes (`far_lanes`) restart it from the default as one curve at
    /// a time does, bit for bit, with finite unit frames.
    #[test]
    fn a_degenerate_step_restarts_the_normal_in_the_lanes_as_in_one_curve() {
        let n = 29;
        let curve = |l: usize| -> (Vec<Vec4>, Vec<Vec4>) {
            let a = 0.2 + l as f32 * 0.11;
            let mut p: Vec<Vec4> = (0..n).map(|k| Vec4::new((a * k as f32).cos(), (a * k as f32).sin(), 0.2 * k as f32, 0.0)).collect();
            let d = (0..n).map(|k| Vec4::new(-(a * k as f32).sin(), (a * k as f32).cos(), 0.2 / a, 0.0)).collect();
            if l % 3 == 1 {
                (p[6], p[7]) = (Vec4::ZERO, Vec4::new(1e-20, 0.0, 0.0, 0.0));
            }
            (p, d)
        };
        let (p, d): (Vec<_>, Vec<_>) = (0..LANES).map(curve).unzip();
        let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
        let mut f = vec![vec![zero; n]; LANES];
        let mut it = f.iter_mut();
        rotation_minimizing_lanes(std::array::from_fn(|l| p[l].as_slice()), std::array::from_fn(|l| d[l].as_slice()), [None; LANES], std::array::from_fn(|_| it.next().unwrap().as_mut_slice()));
        let bits = |f: &[Frame<Vec3>]| f.iter().flat_map(|g| [g.tangent, g.normal, g.binormal]).flat_map(|v| v.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        for l in 0..LANES {
            let (x, v): (Vec<Vec3>, Vec<Vec3>) = (p[l].iter().map(|q| q.truncate()).collect(), d[l].iter().map(|q| q.truncate()).collect());
            let mut one = Vec::new();
            rotation_minimizing_f32(&x, &v, None, false, &mut one);
            assert_eq!(bits(&f[l]), bits(&one), "lane {l}");
            assert!(one.iter().all(|g| (g.normal.length() - 1.0).abs() < 1e-6 && g.normal.dot(g.tangent).abs() < 1e-6), "lane {l}");
        }
        // The restart happened: the step after the short chord has the default normal.
        assert_eq!(f[1][7].normal, default_normal_f32(f[1][7].tangent));
    }

    /// The Newton step makes a nearly unit vector unit as closely as the
    /// quotient by its length does (two ulps of 1, in each type), and
    /// leaves the rest to `try_normalize`, bit for bit.
    #[test]
    fn a_nearly_unit_normal_is_made_unit_to_round_off() {
        let mut x = 0x9e37_79b9u32;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            f64::from(x) / f64::from(u32::MAX) * 2.0 - 1.0
        };
        for _ in 0..100_000 {
            let dir = DVec3::new(next(), next(), next()).normalize();
            // Squared lengths across each type's nearly-unit range.
            let w = (dir * (1.0 + f64::from(NEAR_UNIT_F32) * next() * 0.999).sqrt()).as_vec3();
            let got = near_unit_f32(w).expect("nearly unit").as_dvec3();
            assert!((got - w.as_dvec3().normalize()).abs().max_element() <= 2.0 * f64::from(f32::EPSILON), "{w}: {got}");
            let v = dir * (1.0 + NEAR_UNIT * next() * 0.999).sqrt();
            let got = near_unit(v).expect("nearly unit");
            assert!((got - v.normalize()).abs().max_element() <= 2.0 * f64::EPSILON, "{v}: {got}");
        }
        for w in [Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.3, -0.1, 0.2), Vec3::splat(1e-30), Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 1.0), Vec3::new(f32::INFINITY, 0.0, 0.0)] {
            assert_eq!(near_unit_f32(w).map(|v| v.to_array().map(f32::to_bits)), w.try_normalize().map(|v| v.to_array().map(f32::to_bits)), "{w}");
        }
    }

    /// The portable body of the lanes gives the bits of the vector ones
    /// (AVX2, and AVX-512 in sixteen lanes; the tests of tests/frames.rs
    /// check them against one curve at a time), in eight lanes and sixteen.
    #[test]
    fn the_portable_lanes_give_the_bits_of_the_vector_ones() {
        lanes_agree::<LANES>();
        lanes_agree::<WIDE_LANES>();
    }

    fn lanes_agree<const L: usize>() {
        let n = 37;
        let curve = |l: usize| -> (Vec<Vec4>, Vec<Vec4>) {
            let a = 0.3 + l as f32 * 0.17;
            let p = (0..n).map(|k| Vec4::new((a * k as f32).cos(), (a * k as f32).sin(), 0.1 * k as f32, 0.0)).collect();
            let mut d: Vec<Vec4> = (0..n).map(|k| Vec4::new(-(a * k as f32).sin(), (a * k as f32).cos(), 0.1 / a, 0.0)).collect();
            if l % 8 == 3 {
                d[5 + l / 8] = Vec4::ZERO;
            }
            (p, d)
        };
        let (p, d): (Vec<_>, Vec<_>) = (0..L).map(curve).unzip();
        let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
        let run = |vector: bool| {
            let mut f = vec![vec![zero; n]; L];
            let mut it = f.iter_mut();
            let out: [&mut [Frame<Vec3>]; L] = std::array::from_fn(|_| it.next().unwrap().as_mut_slice());
            let (p, d) = (std::array::from_fn(|l| p[l].as_slice()), std::array::from_fn(|l| d[l].as_slice()));
            if vector {
                rotation_minimizing_lanes(p, d, [None; L], out);
            } else {
                lanes_any(p, d, [None; L], out);
            }
            f
        };
        let bits = |f: &Vec<Vec<Frame<Vec3>>>| f.iter().flatten().flat_map(|g| [g.tangent, g.normal, g.binormal]).flat_map(|v| v.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        let (portable, vector) = (run(false), run(true));
        assert!(portable.iter().flatten().all(|g| (g.normal.length() - 1.0).abs() < 1e-5));
        assert_eq!(bits(&portable), bits(&vector), "{L} lanes");
    }
}
