//! Compact rows: the segment table uploaded in half the bytes, where it
//! repeats itself (docs/gpu.md#compact-upload).
//!
//! Neighbouring rows of a curve share a vector. A cardinal row holds
//! `[P₋₁, P₀, P₁, P₂]` relative to `P₀`, and the next row's first vector is
//! `P₀ − P₁`, the negated `P₁ − P₀` of this one (negation is exact). A
//! Hermite row holds `[P₀, P₁, m₀, m₁]` relative to `P₀`,
//! and the next row's `m₀` is this row's `m₁`. The point at the origin is
//! zero in both. So a row goes up as its origin and two vectors, `a` and
//! `b`, and takes its third vector from the row before it: 48 bytes
//! instead of 96. Where that vector is not the one before it (a curve's
//! first row, a chunk's first row, Kochanek–Bartels' unequal tangents), a
//! *carrier* row of no samples comes first and holds it.
//!
//! The shader rebuilds the rows' `G` (`shaders/shared/rows_compact.wgsl`)
//! with the same numbers, so the samples are those of the full rows. Only
//! a zero's sign may differ: a coordinate difference of exactly zero is
//! rebuilt as `−0` or `+0`, and so is the padding below four dimensions,
//! which changes nothing but the sign of a result that is exactly zero.
//! Each chunk is encoded as it goes up; a chunk with a row that does not
//! fit the form (4-D points, a divisor other than the count or the count
//! less one) goes up as full rows, and so does a table with plans.

use bytemuck::{Pod, Zeroable};

use crate::table::GpuSegment;

/// One compact row as the shader reads it. Keep in sync with `CompactRow`
/// in `shaders/shared/rows_compact.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CompactRow {
    /// The segment's start point.
    pub origin: [f32; 3],
    /// Index of the segment's first output sample in the batch.
    pub first_sample: u32,
    /// Cardinal: `P₁ − P₀`; Hermite: `P₁ − P₀` too (the chord); a
    /// carrier: the negated first vector of the row after it.
    pub a: [f32; 3],
    /// Samples the row emits, with [`LAST_ROW`] set where the divisor is
    /// one less (a curve's last row, which ends on its end point).
    pub count: u32,
    /// Cardinal: `P₂ − P₀`; Hermite: `m₁`; a carrier: the third vector of
    /// the row after it.
    pub b: [f32; 3],
    /// Index into the table's bases (0: `M_H`).
    pub basis: u32,
}

/// Flag bit of [`CompactRow::count`]: the divisor is the count less one.
pub const LAST_ROW: u32 = 1 << 31;

/// The most compact rows `n` table rows take: a carrier before each.
#[must_use]
pub fn max_rows(n: usize) -> usize {
    2 * n
}

fn xyz(v: [f32; 4]) -> [f32; 3] {
    [v[0], v[1], v[2]]
}

fn neg(v: [f32; 3]) -> [f32; 3] {
    v.map(|x| -x)
}

/// Appends `rows` to `out` as compact rows, the first preceded by a
/// carrier, so that they need nothing before them. Returns false (with
/// `out` cleared) where a row does not fit the form.
pub fn encode(rows: &[GpuSegment], out: &mut Vec<CompactRow>) -> bool {
    out.clear();
    let mut previous: Option<([f32; 3], [f32; 3])> = None;
    for row in rows {
        let g = row.geometry;
        // No fourth coordinate, and the point at the origin zero. (Numbers
        // compare as numbers here: -0 is 0.)
        let at_origin = if row.basis == 0 { g[0] } else { g[1] };
        let zero = row.origin[3] == 0.0 && g.iter().all(|v| v[3] == 0.0) && xyz(at_origin) == [0.0; 3];
        // The divisor is the count, or one less (bit 31 says which).
        let flag = if row.divisor == row.count || row.count == 0 {
            Some(0)
        } else {
            (row.divisor.checked_add(1) == Some(row.count)).then_some(LAST_ROW)
        };
        let Some(flag) = flag.filter(|_| zero && row.count & LAST_ROW == 0) else {
            out.clear();
            return false;
        };
        // What the row takes from the one before: -a (cardinal) or b (Hermite).
        let (from_a, from_b) = (neg(xyz(g[0])), xyz(g[2]));
        let linked = previous.is_some_and(|(a, b)| if row.basis == 0 { b == from_b } else { a == from_a });
        if !linked {
            out.push(CompactRow { origin: [0.0; 3], first_sample: row.first_sample, a: from_a, count: 0, b: from_b, basis: row.basis });
        }
        let a = if row.basis == 0 { xyz(g[1]) } else { xyz(g[2]) };
        let b = xyz(g[3]);
        out.push(CompactRow { origin: xyz(row.origin), first_sample: row.first_sample, a, count: row.count | flag, b, basis: row.basis });
        previous = Some((a, b));
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::SegmentTable;
    use crate::{workload, Sampling};

    /// The shader's rule (rows_compact.wgsl), for the round trip: the row
    /// at `s` with the vector it takes from the one before.
    fn decode(rows: &[CompactRow], s: usize) -> GpuSegment {
        let (r, p) = (rows[s], rows[s - 1]);
        let v = |x: [f32; 3]| [x[0], x[1], x[2], 0.0];
        let geometry = if r.basis == 0 { [[0.0; 4], v(r.a), v(p.b), v(r.b)] } else { [v(neg(p.a)), [0.0; 4], v(r.a), v(r.b)] };
        let count = r.count & !LAST_ROW;
        let divisor = if r.count & LAST_ROW != 0 { count - 1 } else { count };
        GpuSegment { geometry, origin: v(r.origin), basis: r.basis, first_sample: r.first_sample, count, divisor }
    }

    /// Encodes and rebuilds every row of `table`, whose rows all emit
    /// samples (so that the rows of no samples are the carriers).
    fn round_trip(table: &SegmentTable) -> usize {
        assert!(table.segments.iter().all(|r| r.count > 0));
        let mut out = Vec::new();
        assert!(encode(&table.segments, &mut out));
        let real: Vec<usize> = (0..out.len()).filter(|&s| out[s].count != 0).collect();
        assert_eq!(real.len(), table.segments.len());
        for (row, &s) in table.segments.iter().zip(&real) {
            let got = decode(&out, s);
            // The same numbers (PartialEq on f32: a zero's sign aside).
            assert_eq!(got, *row, "row at compact index {s}");
        }
        out.len()
    }

    #[test]
    fn compact_rows_rebuild_every_row() {
        // Catmull-Rom hair: one carrier per curve, so about half the bytes.
        let hair = workload::hair(50, 12);
        let table = SegmentTable::new(&hair, Sampling::uniform(5).unwrap()).unwrap();
        let n = round_trip(&table);
        assert_eq!(n, table.segments.len() + hair.len());
        // Hermite-form rows (the global spline, open and closed; Kochanek-
        // Bartels, whose tangents differ on each side of a point, so that
        // rows carry them), cardinal rows with tension, closed; 2-D and 3-D.
        use crate::kochanek::{Tcb, TcbParams};
        use crate::tangents::GlobalEnds;
        use crate::{CardinalEnds, Curve, Points};
        for dim in [2, 3] {
            let p = Points::from_dvec4(dim, workload::walk(9, 7).into_iter().map(|v| if dim == 2 { v.truncate().truncate().extend(0.0).extend(0.0) } else { v }).collect()).unwrap();
            let curves = [
                Curve::global(&p, GlobalEnds::NATURAL).unwrap(),
                Curve::global(&p, GlobalEnds::Closed).unwrap(),
                Curve::cardinal(&p, 0.4, CardinalEnds::Closed).unwrap(),
                Curve::cardinal(&p, -0.3, CardinalEnds::Reflected).unwrap(),
                Curve::kochanek_bartels(&p, &TcbParams::Uniform(Tcb::new(0.3, -0.2, 0.4)), CardinalEnds::Open).unwrap(),
            ];
            let table = SegmentTable::new(&curves, Sampling::uniform(3).unwrap()).unwrap();
            let n = round_trip(&table);
            assert!(n > table.segments.len() + curves.len(), "Kochanek-Bartels rows need carriers");
        }
    }

    #[test]
    fn rows_that_do_not_fit_are_refused() {
        let hair = workload::hair(3, 6);
        let table = SegmentTable::new(&hair, Sampling::uniform(4).unwrap()).unwrap();
        let mut out = Vec::new();
        let mut rows = table.segments.clone();
        rows[4].geometry[2][3] = 1.0;
        assert!(!encode(&rows, &mut out) && out.is_empty());
        let mut rows = table.segments.clone();
        rows[2].divisor = 7;
        assert!(!encode(&rows, &mut out));
        let mut rows = table.segments.clone();
        rows[0].geometry[1][0] = 1e-3;
        assert!(!encode(&rows, &mut out));
        let mut rows = table.segments.clone();
        rows[3].origin[3] = 2.0;
        assert!(!encode(&rows, &mut out));
        // A count that needs bit 31, which marks the divisor.
        let mut rows = table.segments.clone();
        (rows[1].count, rows[1].divisor) = (LAST_ROW | 4, LAST_ROW | 4);
        assert!(!encode(&rows, &mut out));
        // A divisor one less than the count in the middle of a curve is
        // kept as such.
        let mut rows = table.segments.clone();
        rows[1].divisor -= 1;
        assert!(encode(&rows, &mut out));
        let t = SegmentTable { segments: rows, ..table.clone() };
        round_trip(&t);
    }
}
