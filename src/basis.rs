//! The basis matrices of docs/math.md#hermite-segment and #cardinal-splines, the one home of every `M`.
//!
//! A segment is `p(t) = T · M · G` with `T = [1 t t² t³]` and `M` written row
//! by row: row `r` of `M · G` is the coefficient of `t^r`.

/// A 4×4 matrix stored row by row.
pub type Matrix4 = [[f64; 4]; 4];

/// The Hermite basis `M_H` (docs/math.md#hermite-segment), geometry `[R_i, R_{i+1}, r'_i, r'_{i+1}]`.
pub const HERMITE: Matrix4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [-3.0, 3.0, -2.0, -1.0],
    [2.0, -2.0, 1.0, 1.0],
];

/// The cardinal basis `M_C(s) = M_H · S` (docs/math.md#cardinal-splines), geometry
/// `[V_{i−1}, V_i, V_{i+1}, V_{i+2}]`.
#[must_use]
pub fn cardinal(s: f64) -> Matrix4 {
    [
        [0.0, 1.0, 0.0, 0.0],
        [-s, 0.0, s, 0.0],
        [2.0 * s, s - 3.0, 3.0 - 2.0 * s, -s],
        [-s, 2.0 - s, s - 2.0, s],
    ]
}

/// The Kochanek–Bartels segment (docs/math.md#kochanek-bartels-splines) written on the geometry
/// `[V_{i−1}, V_i, V_{i+1}, V_{i+2}]`: `M_H · S_KB`, where `S_KB` maps the
/// four points to `[V_i, V_{i+1}, k_i'(0), k_i'(1)]`. `start` is the
/// `(T, b, c)` of `V_i`, `end` that of `V_{i+1}`. Segments are built in the
/// Hermite form; this matrix is for the blending functions and their plots.
#[must_use]
pub fn kochanek_bartels(start: [f64; 3], end: [f64; 3]) -> Matrix4 {
    let [t0, b0, c0] = start;
    let [t1, b1, c1] = end;
    let (s0, s1) = ((1.0 - t0) / 2.0, (1.0 - t1) / 2.0);
    let (a, b) = ((1.0 + b0) * (1.0 - c0), (1.0 - b0) * (1.0 + c0));
    let (c, d) = ((1.0 + b1) * (1.0 + c1), (1.0 - b1) * (1.0 - c1));
    let s_kb = [
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [-s0 * a, s0 * (a - b), s0 * b, 0.0],
        [0.0, -s1 * c, s1 * (c - d), s1 * d],
    ];
    std::array::from_fn(|r| std::array::from_fn(|col| (0..4).map(|k| HERMITE[r][k] * s_kb[k][col]).sum()))
}

/// The blending functions `T · M` of any matrix at `t`.
#[must_use]
pub fn blend(m: &Matrix4, t: f64) -> [f64; 4] {
    let tp = [1.0, t, t * t, t * t * t];
    std::array::from_fn(|c| (0..4).map(|r| tp[r] * m[r][c]).sum())
}

/// Which basis matrix a segment uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Basis {
    /// `M_H`: two end points and two tangents.
    Hermite,
    /// `M_C(s)`: four consecutive points, scale coefficient `s`.
    Cardinal {
        /// The scale coefficient `s = (1 − T)/2`.
        s: f64,
    },
}

impl Basis {
    /// The matrix `M`, row by row.
    #[must_use]
    pub fn matrix(&self) -> Matrix4 {
        match *self {
            Basis::Hermite => HERMITE,
            Basis::Cardinal { s } => cardinal(s),
        }
    }

    /// Which rows of `G` are points (translate with the curve) rather than
    /// vectors. The point weights of `T · M` sum to 1, the vector weights to 0,
    /// which is what lets the GPU evaluate the geometry relative to an origin.
    #[must_use]
    pub fn point_rows(&self) -> [bool; 4] {
        match self {
            Basis::Hermite => [true, true, false, false],
            Basis::Cardinal { .. } => [true; 4],
        }
    }

    /// The row of `G` holding the segment's start point `p(0)`.
    #[must_use]
    pub fn start_row(&self) -> usize {
        match self {
            Basis::Hermite => 0,
            Basis::Cardinal { .. } => 1,
        }
    }

    /// The blending functions `T · M` at `t`, one weight per row of `G`.
    #[must_use]
    pub fn blend(&self, t: f64) -> [f64; 4] {
        blend(&self.matrix(), t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-14
    }

    #[test]
    fn hermite_blend_matches_spec_polynomials() {
        for i in 0..=20 {
            let t = i as f64 / 20.0;
            let w = Basis::Hermite.blend(t);
            assert!(close(w[0], 1.0 - 3.0 * t * t + 2.0 * t * t * t));
            assert!(close(w[1], 3.0 * t * t - 2.0 * t * t * t));
            assert!(close(w[2], t - 2.0 * t * t + t * t * t));
            assert!(close(w[3], -t * t + t * t * t));
            assert!(close(w[0] + w[1], 1.0));
        }
    }

    #[test]
    fn cardinal_blend_matches_spec_polynomials_and_sums_to_one() {
        for s in [0.0, 0.25, 0.5, 1.3] {
            for i in 0..=20 {
                let t = i as f64 / 20.0;
                let (t2, t3) = (t * t, t * t * t);
                let w = Basis::Cardinal { s }.blend(t);
                assert!(close(w[0], -s * t + 2.0 * s * t2 - s * t3));
                assert!(close(w[1], 1.0 + (s - 3.0) * t2 + (2.0 - s) * t3));
                assert!(close(w[2], s * t + (3.0 - 2.0 * s) * t2 + (s - 2.0) * t3));
                assert!(close(w[3], -s * t2 + s * t3));
                assert!(close(w.iter().sum::<f64>(), 1.0));
            }
        }
    }

    #[test]
    fn kochanek_bartels_matrix_reduces_to_cardinal_and_sums_to_one() {
        for t in [-0.5, 0.0, 0.6] {
            let kb = kochanek_bartels([t, 0.0, 0.0], [t, 0.0, 0.0]);
            let mc = cardinal((1.0 - t) / 2.0);
            for r in 0..4 {
                for c in 0..4 {
                    assert!(close(kb[r][c], mc[r][c]));
                }
            }
        }
        let kb = kochanek_bartels([0.3, -0.4, 0.7], [-0.2, 0.5, -0.6]);
        for i in 0..=10 {
            assert!(close(blend(&kb, i as f64 / 10.0).iter().sum::<f64>(), 1.0));
        }
    }

    #[test]
    fn cardinal_matrix_is_hermite_times_scale_matrix() {
        // S maps [V_{i-1}, V_i, V_{i+1}, V_{i+2}] to [V_i, V_{i+1}, s(V_{i+1}-V_{i-1}), s(V_{i+2}-V_i)].
        let s = 0.37;
        let sm = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [-s, 0.0, s, 0.0], [0.0, -s, 0.0, s]];
        let mc = cardinal(s);
        for r in 0..4 {
            for c in 0..4 {
                let v: f64 = (0..4).map(|k| HERMITE[r][k] * sm[k][c]).sum();
                assert!(close(v, mc[r][c]), "row {r} col {c}");
            }
        }
    }
}
