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
#[derive(Debug, Clone, Copy, PartialEq)]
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
    ($name:ident, $default_normal:ident, $twist:ident, $v:ty, $s:ty) => {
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
            // Unit tangents: a zero (or non-finite) derivative takes the
            // previous tangent, and leading ones the first good one.
            let unit = |d: $v| d.try_normalize();
            let first_good = derivatives[..n].iter().find_map(|&d| unit(d));
            let chord = (points[n - 1] - points[0]).try_normalize();
            let mut t = first_good.or(chord).unwrap_or(<$v>::X);
            let mut r = first_normal
                .and_then(|v| (v - t * v.dot(t)).try_normalize())
                .unwrap_or_else(|| $default_normal(t));
            for i in 0..n {
                let next = unit(derivatives[i]).unwrap_or(t);
                if i > 0 {
                    // Double reflection: in the plane bisecting the chord,
                    // then in the one taking the reflected tangent to the next.
                    let v1 = points[i] - points[i - 1];
                    let c1 = v1.dot(v1);
                    let (r_l, t_l) = if c1 > 0.0 && c1.is_finite() {
                        (r - v1 * ((2.0 as $s) / c1 * v1.dot(r)), t - v1 * ((2.0 as $s) / c1 * v1.dot(t)))
                    } else {
                        (r, t)
                    };
                    let v2 = next - t_l;
                    let c2 = v2.dot(v2);
                    r = if c2 > 0.0 && c2.is_finite() { r_l - v2 * ((2.0 as $s) / c2 * v2.dot(r_l)) } else { r_l };
                    // Against the drift of round-off: perpendicular to the
                    // tangent and of unit length again.
                    r = (r - next * r.dot(next)).try_normalize().unwrap_or_else(|| $default_normal(next));
                }
                t = next;
                out.push(Frame { tangent: t, normal: r, binormal: t.cross(r) });
            }
            if closed && n > 1 {
                $twist(points, &mut out[start..]);
            }
        }

        /// Turns the frames of a closed curve so that the last meets the
        /// first: the angle from the last normal to the first, about the
        /// first tangent, spread along the chord length.
        fn $twist(points: &[$v], frames: &mut [Frame<$v>]) {
            let (first, last) = (frames[0], frames[frames.len() - 1]);
            let angle = last.normal.cross(first.normal).dot(first.tangent).atan2(last.normal.dot(first.normal));
            let mut along: $s = 0.0;
            let total: $s = points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
            if !(total > 0.0) || !angle.is_finite() {
                return;
            }
            for (i, f) in frames.iter_mut().enumerate() {
                if i > 0 {
                    along += (points[i] - points[i - 1]).length();
                }
                let (sin, cos) = (angle * along / total).sin_cos();
                // Rotate N about T (Rodrigues; N ⟂ T).
                f.normal = f.normal * cos + f.tangent.cross(f.normal) * sin;
                f.binormal = f.tangent.cross(f.normal);
            }
        }
    };
}

frames!(rotation_minimizing, default_normal, close_twist, DVec3, f64);
frames!(rotation_minimizing_f32, default_normal_f32, close_twist_f32, Vec3, f32);
