//! Input points. Every curve keeps its points as `DVec4` (unused components
//! zero) together with its width of 2, 3 or 4 components; the math acts on
//! each coordinate independently (docs/math.md#conventions), so the padding costs nothing.

use glam::{DVec2, DVec3, DVec4, Vec2, Vec3, Vec4};

use crate::error::{Result, SplineError};

/// A value that can be used as a point or vector of 2, 3 or 4 components.
pub trait IntoPoint: Copy {
    /// Number of components.
    const DIM: usize;
    /// The components, padded with zeros.
    fn to_dvec4(self) -> DVec4;
}

macro_rules! into_point {
    ($t:ty, $dim:expr, |$v:ident| $body:expr) => {
        impl IntoPoint for $t {
            const DIM: usize = $dim;
            fn to_dvec4(self) -> DVec4 {
                let $v = self;
                $body
            }
        }
    };
}
into_point!(Vec2, 2, |v| DVec4::new(v.x as f64, v.y as f64, 0.0, 0.0));
into_point!(Vec3, 3, |v| DVec4::new(v.x as f64, v.y as f64, v.z as f64, 0.0));
into_point!(Vec4, 4, |v| v.as_dvec4());
into_point!(DVec2, 2, |v| DVec4::new(v.x, v.y, 0.0, 0.0));
into_point!(DVec3, 3, |v| v.extend(0.0));
into_point!(DVec4, 4, |v| v);
into_point!([f64; 2], 2, |v| DVec4::new(v[0], v[1], 0.0, 0.0));
into_point!([f64; 3], 3, |v| DVec4::new(v[0], v[1], v[2], 0.0));
into_point!([f64; 4], 4, |v| DVec4::from_array(v));
into_point!([f32; 2], 2, |v| DVec4::new(v[0] as f64, v[1] as f64, 0.0, 0.0));
into_point!([f32; 3], 3, |v| DVec4::new(v[0] as f64, v[1] as f64, v[2] as f64, 0.0));
into_point!([f32; 4], 4, |v| Vec4::from_array(v).as_dvec4());

/// One point or vector with its width (a tangent, a second derivative, …).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vector {
    /// The components, zero past `dim` (where one is not, the curve it is
    /// given to is refused: [`SplineError::PastDimension`]).
    pub value: DVec4,
    /// 2, 3 or 4.
    pub dim: usize,
}

impl Vector {
    /// A vector from any supported point type.
    pub fn new(v: impl IntoPoint) -> Self {
        Vector { value: v.to_dvec4(), dim: v_dim(&v) }
    }

    /// A vector from a slice of 2, 3 or 4 numbers.
    pub fn from_slice(c: &[f64]) -> Result<Self> {
        check_dim(c.len())?;
        let mut value = DVec4::ZERO;
        for (i, x) in c.iter().enumerate() {
            value[i] = *x;
        }
        Ok(Vector { value, dim: c.len() })
    }

    /// Checks the width against the curve's, every component for
    /// finiteness, and those past it for zero (else they enter the curve's
    /// geometry: a z of a 2-D curve).
    pub(crate) fn checked(&self, what: &'static str, dim: usize) -> Result<DVec4> {
        if self.dim != dim {
            return Err(SplineError::DimensionMismatch { what: what.to_string(), expected: dim, given: self.dim });
        }
        for i in 0..dim {
            crate::error::finite(what, self.value[i])?;
        }
        if let Some(axis) = (dim..4).find(|&i| self.value[i] != 0.0) {
            return Err(SplineError::PastDimension { what, axis, value: self.value[axis], dim });
        }
        Ok(self.value)
    }
}

fn v_dim<P: IntoPoint>(_: &P) -> usize {
    P::DIM
}

impl<P: IntoPoint> From<P> for Vector {
    fn from(v: P) -> Self {
        Vector::new(v)
    }
}

pub(crate) fn check_dim(dim: usize) -> Result<()> {
    if (2..=4).contains(&dim) {
        Ok(())
    } else {
        Err(SplineError::UnsupportedDimension(dim))
    }
}

/// Checks that the first `dim` components are finite (naming the first
/// bad point and axis) and zeroes the rest.
fn check_finite_padded(dim: usize, data: &mut [DVec4]) -> Result<()> {
    // A flat pass first (vectorised, no early exit), the search only on failure.
    let mut ok = true;
    for p in data.iter_mut() {
        for axis in dim..4 {
            p[axis] = 0.0;
        }
        for x in p.to_array() {
            ok &= x.is_finite();
        }
    }
    if ok {
        return Ok(());
    }
    for (point, p) in data.iter_mut().enumerate() {
        for axis in 0..4 {
            if axis >= dim {
                p[axis] = 0.0;
            } else if !p[axis].is_finite() {
                return Err(SplineError::NonFinitePoint { point, axis, value: p[axis] });
            }
        }
    }
    Ok(())
}

/// The points of one curve: all of the same width, all finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    dim: usize,
    data: Vec<DVec4>,
}

impl Points {
    /// Points from any supported point type. Fails on a non-finite coordinate.
    pub fn new<P: IntoPoint>(points: &[P]) -> Result<Self> {
        Self::from_dvec4(P::DIM, points.iter().map(|p| p.to_dvec4()).collect())
    }

    /// Points from rows of 2, 3 or 4 numbers; every row must have the same width.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self> {
        let mut points = Points::empty();
        points.refill_rows(rows)?;
        Ok(points)
    }

    /// [`Points::from_rows`] into these points, keeping the allocation.
    pub(crate) fn refill_rows<R: AsRef<[f64]>>(&mut self, rows: &[R]) -> Result<()> {
        let dim = rows.first().map_or(3, |r| r.as_ref().len());
        check_dim(dim)?;
        if let Some(i) = rows.iter().position(|r| r.as_ref().len() != dim) {
            return Err(SplineError::DimensionMismatch { what: format!("point {i}"), expected: dim, given: rows[i].as_ref().len() });
        }
        self.refill(
            dim,
            rows.iter().map(|row| {
                let mut p = DVec4::ZERO;
                p.as_mut()[..dim].copy_from_slice(row.as_ref());
                p
            }),
        )
    }

    /// Points already padded to `DVec4`; components past `dim` are ignored (set to zero).
    pub fn from_dvec4(dim: usize, mut data: Vec<DVec4>) -> Result<Self> {
        check_dim(dim)?;
        check_finite_padded(dim, &mut data)?;
        Ok(Points { dim, data })
    }

    /// No points yet, for [`Points::refill`].
    pub(crate) fn empty() -> Self {
        Points { dim: 3, data: Vec::new() }
    }

    /// Replaces the points with `data`, keeping the allocation (the batch
    /// reuses one `Points` for every curve of a chunk). Checks as
    /// [`Points::from_dvec4`] does.
    pub(crate) fn refill(&mut self, dim: usize, data: impl IntoIterator<Item = DVec4>) -> Result<()> {
        check_dim(dim)?;
        self.dim = dim;
        self.data.clear();
        self.data.extend(data);
        check_finite_padded(dim, &mut self.data)
    }

    /// Replaces the points with the rows of `dim` numbers in `flat`,
    /// keeping the allocation; checked as [`Points::from_dvec4`] checks.
    #[cfg(feature = "io")]
    pub(crate) fn refill_flat(&mut self, dim: usize, flat: &[f64]) -> Result<()> {
        check_dim(dim)?;
        self.refill(
            dim,
            flat.chunks_exact(dim).map(|row| {
                let mut p = DVec4::ZERO;
                p.as_mut()[..dim].copy_from_slice(row);
                p
            }),
        )
    }

    /// Width of every point: 2, 3 or 4.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The points, padded to `DVec4`.
    pub fn as_slice(&self) -> &[DVec4] {
        &self.data
    }

    /// Fails with [`SplineError::TooFewPoints`] when there are fewer than `expected`.
    pub(crate) fn require(&self, what: &'static str, expected: usize) -> Result<()> {
        if self.data.len() < expected {
            Err(SplineError::TooFewPoints { what, expected, given: self.data.len() })
        } else {
            Ok(())
        }
    }

    /// The same points in reverse order.
    #[must_use]
    pub fn reversed(&self) -> Self {
        Points { dim: self.dim, data: self.data.iter().rev().copied().collect() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_reject_nan_naming_the_point_and_axis() {
        let e = Points::from_rows(&[[0.0, 1.0], [2.0, f64::NAN]]).unwrap_err();
        assert!(matches!(e, SplineError::NonFinitePoint { point: 1, axis: 1, value } if value.is_nan()));
    }

    #[test]
    fn points_reject_mixed_widths() {
        let rows: Vec<Vec<f64>> = vec![vec![0.0, 1.0], vec![2.0, 3.0, 4.0]];
        assert!(matches!(
            Points::from_rows(&rows),
            Err(SplineError::DimensionMismatch { expected: 2, given: 3, .. })
        ));
    }

    #[test]
    fn points_reject_unsupported_width() {
        let rows: Vec<Vec<f64>> = vec![vec![1.0]];
        assert_eq!(Points::from_rows(&rows), Err(SplineError::UnsupportedDimension(1)));
    }

    #[test]
    fn points_from_glam_keep_width_and_pad_with_zero() {
        let p = Points::new(&[Vec2::new(1.0, 2.0)]).unwrap();
        assert_eq!(p.dim(), 2);
        assert_eq!(p.as_slice()[0], DVec4::new(1.0, 2.0, 0.0, 0.0));
    }
}
