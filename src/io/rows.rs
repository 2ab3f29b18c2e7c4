//! The `points` of a JSON curve as parsed: every number of the curve back
//! to back in one `Vec`, not a `Vec` per point, so a file of millions of
//! points costs one allocation per curve.

use std::fmt;

use serde::de::{DeserializeSeed, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{Result, SplineError};
use crate::points::Points;

/// Rows of numbers, meant to be of one width (2, 3 or 4); a row of another
/// width is kept as given and reported when the points are taken.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointRows {
    values: Vec<f64>,
    /// The width of the first row (of every row, unless `widths` is set).
    width: usize,
    rows: usize,
    /// Every row's width, kept only when they differ (an invalid curve).
    widths: Vec<usize>,
}

impl PointRows {
    /// Rows of `width` numbers from a flat array (its length a multiple of `width`).
    #[must_use]
    pub fn from_flat(width: usize, values: Vec<f64>) -> Self {
        let rows = values.len().checked_div(width).unwrap_or(0);
        PointRows { values, width, rows, widths: Vec::new() }
    }

    /// Number of rows (points).
    #[must_use]
    pub fn len(&self) -> usize {
        self.rows
    }

    /// True without rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The width of the first row (3 when there is none, as for `Points::from_rows`).
    #[must_use]
    pub fn width(&self) -> usize {
        if self.rows == 0 {
            3
        } else {
            self.width
        }
    }

    /// The rows, each as its numbers.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        let mut at = 0;
        (0..self.rows).map(move |i| {
            let w = self.widths.get(i).copied().unwrap_or(self.width);
            let row = &self.values[at..at + w];
            at += w;
            row
        })
    }

    /// Fills `points`, checked as [`Points::from_rows`] checks: a width of
    /// 2, 3 or 4, the same for every row (naming the first other one), finite.
    pub fn to_points(&self, points: &mut Points) -> Result<()> {
        if let Some(i) = self.widths.iter().position(|&w| w != self.width) {
            crate::points::check_dim(self.width)?;
            return Err(SplineError::DimensionMismatch { what: format!("point {i}"), expected: self.width, given: self.widths[i] });
        }
        points.refill_flat(self.width(), &self.values)
    }

    /// The points, checked (see [`PointRows::to_points`]).
    pub fn points(&self) -> Result<Points> {
        let mut p = Points::empty();
        self.to_points(&mut p)?;
        Ok(p)
    }

    fn push_row(&mut self, width: usize) {
        if self.rows == 0 {
            self.width = width;
        } else if width != self.width && self.widths.is_empty() {
            self.widths = vec![self.width; self.rows];
        }
        if !self.widths.is_empty() {
            self.widths.push(width);
        }
        self.rows += 1;
    }
}

impl Serialize for PointRows {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.rows))?;
        for row in self.rows() {
            seq.serialize_element(row)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for PointRows {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_seq(RowsVisitor)
    }
}

struct RowsVisitor;

impl<'de> Visitor<'de> for RowsVisitor {
    type Value = PointRows;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array of points, each an array of numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<PointRows, A::Error> {
        let mut rows = PointRows::default();
        while let Some(width) = seq.next_element_seed(RowSeed(&mut rows.values))? {
            rows.push_row(width);
        }
        Ok(rows)
    }
}

/// One row, appended to the curve's numbers; yields its width.
struct RowSeed<'a>(&'a mut Vec<f64>);

impl<'de> DeserializeSeed<'de> for RowSeed<'_> {
    type Value = usize;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<usize, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for RowSeed<'_> {
    type Value = usize;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a point: an array of 2, 3 or 4 numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<usize, A::Error> {
        let mut n = 0;
        while let Some(x) = seq.next_element::<f64>()? {
            self.0.push(x);
            n += 1;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_parse_flat_and_serialize_back() {
        let r: PointRows = serde_json::from_str("[[0, 1], [2.5, -3], [4, 5]]").unwrap();
        assert_eq!((r.len(), r.width()), (3, 2));
        assert_eq!(r.rows().collect::<Vec<_>>(), vec![&[0.0, 1.0][..], &[2.5, -3.0], &[4.0, 5.0]]);
        assert_eq!(serde_json::to_string(&r).unwrap(), "[[0.0,1.0],[2.5,-3.0],[4.0,5.0]]");
        assert_eq!(r.points().unwrap().len(), 3);
    }

    #[test]
    fn rows_of_mixed_widths_round_trip_and_name_the_point() {
        let r: PointRows = serde_json::from_str("[[0, 0], [1, 1], [2, 2, 2], [3, 3]]").unwrap();
        assert_eq!(serde_json::from_str::<PointRows>(&serde_json::to_string(&r).unwrap()).unwrap(), r);
        let e = r.points().unwrap_err();
        assert_eq!(e.to_string(), "point 2 has 3 components, but the curve has 2");
        let one: PointRows = serde_json::from_str("[[1]]").unwrap();
        assert_eq!(one.points().unwrap_err(), SplineError::UnsupportedDimension(1));
        let none: PointRows = serde_json::from_str("[]").unwrap();
        assert!(none.points().unwrap().is_empty());
    }

    #[test]
    fn rows_must_be_arrays_of_numbers() {
        assert!(serde_json::from_str::<PointRows>("[{\"x\": 1}]").is_err());
        assert!(serde_json::from_str::<PointRows>("[[1, \"a\"]]").is_err());
        assert!(serde_json::from_str::<PointRows>("{\"a\": [1, 2]}").is_err());
    }
}
