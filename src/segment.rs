//! One cubic segment `p(t) = T · M · G`, `t ∈ [0, 1]` (docs/math.md#conventions, #hermite-segment).

use glam::DVec4;

use crate::basis::Basis;

/// A segment: a basis matrix and its geometry column `G`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The basis `M`.
    pub basis: Basis,
    /// The geometry column `G`, one vector per row of `M`.
    pub geometry: [DVec4; 4],
}

impl Segment {
    /// A Hermite segment from its end points and end tangents (docs/math.md#hermite-segment).
    #[must_use]
    pub fn hermite(p0: DVec4, p1: DVec4, r0: DVec4, r1: DVec4) -> Self {
        Segment { basis: Basis::Hermite, geometry: [p0, p1, r0, r1] }
    }

    /// A cardinal segment from four consecutive points (docs/math.md#cardinal-splines).
    #[must_use]
    pub fn cardinal(s: f64, v: [DVec4; 4]) -> Self {
        Segment { basis: Basis::Cardinal { s }, geometry: v }
    }

    /// `M · G`: row `r` is the coefficient of `t^r`. Formed from the
    /// [`relative_geometry`](Self::relative_geometry), the start point
    /// added back to the constant term alone (the point rows' basis
    /// functions sum to 1, so this is `M · G` exactly in real arithmetic):
    /// from the absolute points, the higher coefficients of a curve far
    /// from the origin (points near 10⁹, say) would cancel to `ε` of the
    /// coordinates instead of the curve's size, and so would every
    /// derivative, the end tangents of a clamped spline included.
    #[must_use]
    pub fn coefficients(&self) -> [DVec4; 4] {
        let m = self.basis.matrix();
        let (origin, g) = self.relative_geometry();
        let mut c: [DVec4; 4] = std::array::from_fn(|r| g[0] * m[r][0] + g[1] * m[r][1] + g[2] * m[r][2] + g[3] * m[r][3]);
        c[0] += origin;
        c
    }

    /// The geometry relative to the start point: `(origin, G − origin on the point rows)`.
    /// This is what the GPU receives, so that large coordinates keep their precision.
    #[must_use]
    #[inline]
    pub fn relative_geometry(&self) -> (DVec4, [DVec4; 4]) {
        let origin = self.geometry[self.basis.start_row()];
        let rows = self.basis.point_rows();
        (origin, std::array::from_fn(|j| if rows[j] { self.geometry[j] - origin } else { self.geometry[j] }))
    }

    /// Position `p(t)`.
    #[must_use]
    pub fn position(&self, t: f64) -> DVec4 {
        let c = self.coefficients();
        ((c[3] * t + c[2]) * t + c[1]) * t + c[0]
    }

    /// First derivative `p'(t)` (in `t`).
    #[must_use]
    pub fn velocity(&self, t: f64) -> DVec4 {
        let c = self.coefficients();
        (c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]
    }

    /// Second derivative `p''(t)`.
    #[must_use]
    pub fn acceleration(&self, t: f64) -> DVec4 {
        let c = self.coefficients();
        c[3] * (6.0 * t) + c[2] * 2.0
    }

    /// Third derivative, constant on the segment.
    #[must_use]
    pub fn jerk(&self) -> DVec4 {
        self.coefficients()[3] * 6.0
    }

    /// The Bézier control points of the segment (`b1 = p0 + p'(0)/3`,
    /// `b2 = p1 − p'(1)/3`), used for the segment's scale.
    #[must_use]
    pub fn bezier(&self) -> [DVec4; 4] {
        let p0 = self.position(0.0);
        let p1 = self.position(1.0);
        [p0, p0 + self.velocity(0.0) / 3.0, p1 - self.velocity(1.0) / 3.0, p1]
    }

    /// The segment's scale: the largest absolute coordinate of its Bézier
    /// control points. The curve lies in their convex hull, so this bounds
    /// every coordinate the segment produces.
    #[must_use]
    pub fn scale(&self) -> f64 {
        self.bezier().iter().map(|b| b.abs().max_element()).fold(0.0, f64::max)
    }
}

impl Segment {
    /// The scale of the first derivative: the largest absolute coordinate
    /// of its quadratic Bézier control points `3(b_{j+1} − b_j)`.
    #[must_use]
    pub fn velocity_scale(&self) -> f64 {
        let b = self.bezier();
        (0..3).map(|j| ((b[j + 1] - b[j]) * 3.0).abs().max_element()).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec4 {
        DVec4::new(x, y, 0.0, 0.0)
    }

    /// Moving a segment far from the origin moves its constant term alone:
    /// the other coefficients (so every derivative) keep their bits where
    /// the moved points are exact (offsets of 2⁻² at 10⁹ are), for every
    /// basis. From the absolute points, the tangents of a clamped spline
    /// near 10⁹ came back as 1.0000007 (found by review).
    #[test]
    fn coefficients_do_not_depend_on_where_the_segment_is() {
        let o = v(1e9, -2e9);
        let local = [v(0.5, 0.25), v(1.25, 0.75), v(2.0, -0.5), v(-1.0, 3.0)];
        for basis in [Basis::Hermite, Basis::Cardinal { s: 0.5 }, Basis::Cardinal { s: 0.3 }] {
            let rows = basis.point_rows();
            let here = Segment { basis, geometry: local };
            let there = Segment { basis, geometry: std::array::from_fn(|j| if rows[j] { local[j] + o } else { local[j] }) };
            let (a, b) = (here.coefficients(), there.coefficients());
            assert_eq!(a[1..], b[1..], "{basis:?}");
            assert_eq!(b[0], a[0] + o, "{basis:?}");
            assert_eq!(there.velocity(1.0), here.velocity(1.0), "{basis:?}");
        }
    }

    #[test]
    fn hermite_segment_meets_its_end_data() {
        let s = Segment::hermite(v(1.0, 2.0), v(4.0, -1.0), v(0.5, 3.0), v(-2.0, 1.0));
        assert!(s.position(0.0).abs_diff_eq(v(1.0, 2.0), 1e-14));
        assert!(s.position(1.0).abs_diff_eq(v(4.0, -1.0), 1e-14));
        assert!(s.velocity(0.0).abs_diff_eq(v(0.5, 3.0), 1e-14));
        assert!(s.velocity(1.0).abs_diff_eq(v(-2.0, 1.0), 1e-14));
    }

    #[test]
    fn hermite_second_and_third_derivatives_match_spec_formulas() {
        let (r0, r1, t0, t1) = (v(1.0, 2.0), v(4.0, -1.0), v(0.5, 3.0), v(-2.0, 1.0));
        let s = Segment::hermite(r0, r1, t0, t1);
        let d = r1 - r0;
        assert!(s.acceleration(0.0).abs_diff_eq(d * 6.0 - t0 * 4.0 - t1 * 2.0, 1e-13));
        assert!(s.acceleration(1.0).abs_diff_eq(-d * 6.0 + t0 * 2.0 + t1 * 4.0, 1e-13));
        assert!(s.jerk().abs_diff_eq((r0 - r1) * 12.0 + (t0 + t1) * 6.0, 1e-13));
    }

    #[test]
    fn segment_derivatives_match_finite_differences() {
        let s = Segment::cardinal(0.3, [v(0.0, 0.0), v(1.0, 2.0), v(3.0, 1.0), v(4.0, 4.0)]);
        let h = 1e-6;
        for t in [0.1, 0.5, 0.9] {
            let fd = (s.position(t + h) - s.position(t - h)) / (2.0 * h);
            assert!(fd.abs_diff_eq(s.velocity(t), 1e-8));
            let fd2 = (s.velocity(t + h) - s.velocity(t - h)) / (2.0 * h);
            assert!(fd2.abs_diff_eq(s.acceleration(t), 1e-7));
        }
    }

    #[test]
    fn relative_geometry_evaluates_to_the_same_curve() {
        let s = Segment::hermite(v(1e6, -1e6), v(1e6 + 1.0, -1e6 + 2.0), v(0.5, 3.0), v(-2.0, 1.0));
        let (o, g) = s.relative_geometry();
        let rel = Segment { basis: s.basis, geometry: g };
        for t in [0.0, 0.3, 1.0] {
            assert!((rel.position(t) + o).abs_diff_eq(s.position(t), 1e-9));
        }
        assert_eq!(g[0], DVec4::ZERO);
    }
}
