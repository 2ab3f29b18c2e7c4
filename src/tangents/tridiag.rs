//! O(n) solvers for the tangent systems of docs/math.md#solving: Thomas' algorithm for
//! tridiagonal systems and Sherman–Morrison for the cyclic ones. One
//! factorisation serves every coordinate: the right-hand sides are `DVec4`.

use glam::DVec4;

/// A pivot this small, relative to the terms it was formed from (its row's
/// size), means the system has no unique solution. Relative, not absolute:
/// the rows of a spline on knots scale with the knot spacings, and knots
/// 10⁻¹⁴ apart make a well-conditioned system of tiny rows.
const PIVOT_EPS: f64 = 1e-12;

/// Whether `pivot`, formed from terms of total size `scale`, vanished.
pub(crate) fn vanishes(pivot: f64, scale: f64) -> bool {
    pivot.abs() <= PIVOT_EPS * scale
}

/// Rows `a[i]·x[i−1] + b[i]·x[i] + c[i]·x[i+1] = d[i]` (`a[0]` and `c[n−1]` unused).
#[derive(Debug, Clone, Default)]
pub struct Tridiagonal {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: Vec<DVec4>,
}

/// The system has no unique solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Singular {
    /// The row whose pivot vanished.
    pub row: usize,
}

impl Tridiagonal {
    pub fn with_capacity(n: usize) -> Self {
        Tridiagonal {
            a: Vec::with_capacity(n),
            b: Vec::with_capacity(n),
            c: Vec::with_capacity(n),
            d: Vec::with_capacity(n),
        }
    }

    pub fn push(&mut self, a: f64, b: f64, c: f64, d: DVec4) {
        self.a.push(a);
        self.b.push(b);
        self.c.push(c);
        self.d.push(d);
    }

    pub fn len(&self) -> usize {
        self.b.len()
    }

    /// Thomas' algorithm, no pivoting: valid for the diagonally dominant
    /// systems of docs/math.md#solving and checked for a vanishing pivot otherwise.
    pub fn solve(&self) -> Result<Vec<DVec4>, Singular> {
        thomas(&self.a, &self.b, &self.c, &self.d)
    }

    /// Solves the cyclic system with the extra corner entries
    /// `top_right` (row 0, column n−1) and `bottom_left` (row n−1, column 0).
    pub fn solve_cyclic(mut self, top_right: f64, bottom_left: f64) -> Result<Vec<DVec4>, Singular> {
        let n = self.len();
        match n {
            0 => Ok(Vec::new()),
            1 => {
                let p = self.b[0] + top_right + bottom_left;
                if vanishes(p, self.b[0].abs() + top_right.abs() + bottom_left.abs()) {
                    return Err(Singular { row: 0 });
                }
                Ok(vec![self.d[0] / p])
            }
            2 => {
                // The corners fall on the off-diagonals.
                self.c[0] += top_right;
                self.a[1] += bottom_left;
                self.solve()
            }
            _ => sherman_morrison(&self, top_right, bottom_left),
        }
    }
}

fn thomas<V>(a: &[f64], b: &[f64], c: &[f64], d: &[V]) -> Result<Vec<V>, Singular>
where
    V: Copy + std::ops::Sub<Output = V> + std::ops::Mul<f64, Output = V>,
{
    let n = b.len();
    let mut cp = vec![0.0; n];
    let mut x: Vec<V> = Vec::with_capacity(n);
    for i in 0..n {
        let (pivot, scale) = if i == 0 { (b[0], b[0].abs() + c.first().map_or(0.0, |c| c.abs())) } else { (b[i] - a[i] * cp[i - 1], b[i].abs() + (a[i] * cp[i - 1]).abs()) };
        if vanishes(pivot, scale) {
            return Err(Singular { row: i });
        }
        let inv = 1.0 / pivot;
        cp[i] = if i + 1 < n { c[i] * inv } else { 0.0 };
        let di = if i == 0 { d[0] } else { d[i] - x[i - 1] * a[i] };
        x.push(di * inv);
    }
    for i in (0..n.saturating_sub(1)).rev() {
        let next = x[i + 1];
        x[i] = x[i] - next * cp[i];
    }
    Ok(x)
}

/// Cyclic tridiagonal solve in O(n) (Numerical Recipes §2.7): solve the
/// tridiagonal system with a modified diagonal, then correct by one rank-one
/// update.
fn sherman_morrison(sys: &Tridiagonal, beta: f64, alpha: f64) -> Result<Vec<DVec4>, Singular> {
    let n = sys.len();
    let gamma = -sys.b[0];
    let mut bb = sys.b.clone();
    bb[0] -= gamma;
    bb[n - 1] -= alpha * beta / gamma;
    let x = thomas(&sys.a, &bb, &sys.c, &sys.d)?;
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = alpha;
    let z = thomas(&sys.a, &bb, &sys.c, &u)?;
    let denom = 1.0 + z[0] + beta * z[n - 1] / gamma;
    if vanishes(denom, 1.0 + z[0].abs() + (beta * z[n - 1] / gamma).abs()) {
        return Err(Singular { row: n - 1 });
    }
    let fact = (x[0] + x[n - 1] * (beta / gamma)) / denom;
    Ok(x.iter().zip(&z).map(|(xi, zi)| *xi - fact * *zi).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn splat(x: f64) -> DVec4 {
        DVec4::splat(x)
    }

    /// Multiplies the (cyclic) tridiagonal matrix by `x`.
    fn apply(s: &Tridiagonal, x: &[DVec4], tr: f64, bl: f64) -> Vec<DVec4> {
        let n = x.len();
        (0..n)
            .map(|i| {
                let mut r = x[i] * s.b[i];
                if i > 0 {
                    r += x[i - 1] * s.a[i];
                }
                if i + 1 < n {
                    r += x[i + 1] * s.c[i];
                }
                if i == 0 && n > 1 {
                    r += x[n - 1] * tr;
                }
                if i == n - 1 && n > 1 {
                    r += x[0] * bl;
                }
                r
            })
            .collect()
    }

    fn system(n: usize) -> Tridiagonal {
        let mut s = Tridiagonal::with_capacity(n);
        for i in 0..n {
            s.push(1.0, 4.0, 1.0, DVec4::new(i as f64, (i * i) as f64 - 3.0, 1.0, -2.0));
        }
        s
    }

    #[test]
    fn thomas_solution_satisfies_every_row() {
        for n in 1..12 {
            let s = system(n);
            let x = s.solve().unwrap();
            for (r, d) in apply(&s, &x, 0.0, 0.0).iter().zip(&s.d) {
                assert!(r.abs_diff_eq(*d, 1e-12));
            }
        }
    }

    #[test]
    fn cyclic_solution_satisfies_every_row_including_corners() {
        for sign in [1.0, -1.0] {
            for n in 1..12 {
                let s = system(n);
                let x = s.clone().solve_cyclic(sign, sign).unwrap();
                let (tr, bl) = if n == 2 { (0.0, 0.0) } else { (sign, sign) };
                let mut check = s.clone();
                if n == 2 {
                    check.c[0] += sign;
                    check.a[1] += sign;
                }
                if n == 1 {
                    assert!(x[0].abs_diff_eq(s.d[0] / (4.0 + 2.0 * sign), 1e-14));
                    continue;
                }
                for (r, d) in apply(&check, &x, tr, bl).iter().zip(&s.d) {
                    assert!(r.abs_diff_eq(*d, 1e-12), "n = {n}, sign = {sign}");
                }
            }
        }
    }

    #[test]
    fn singular_system_is_reported_not_divided_by_zero() {
        let mut s = Tridiagonal::default();
        s.push(0.0, 1.0, 1.0, splat(1.0));
        s.push(1.0, 1.0, 0.0, splat(2.0));
        assert_eq!(s.solve(), Err(Singular { row: 1 }));
    }
}
