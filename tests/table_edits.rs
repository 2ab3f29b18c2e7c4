//! A `SegmentTable` has public fields, so a caller can edit one into an
//! inconsistent state (rows whose samples overlap or run past the end,
//! indices into bases or panels that do not exist, plans of another count
//! than the rows, curve ranges that do not add up). Evaluating or writing
//! such a table is an error, never a panic.
//! (The GPU's twin of this test is in tests/gpu.rs.)

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use common::{edit_table, table_of_every_plan, Rng};
use glam::Vec4;
use splajn::{cpu, SplineError};

#[test]
fn the_builders_tables_pass_the_check() {
    let t = table_of_every_plan();
    assert!(t.bases.len() > 1 && !t.panels.is_empty() && !t.plans.is_empty());
    t.check().unwrap();
    // And so does every part of one.
    for r in 0..t.segments.len() {
        t.rows(r..t.segments.len()).unwrap().check().unwrap();
    }
}

#[test]
fn edited_tables_are_errors_not_panics() {
    let mut r = Rng::new(11);
    let (mut refused, mut named) = (0, 0);
    for case in 0..4000 {
        let mut t = table_of_every_plan();
        let what: Vec<String> = (0..1 + case % 3).map(|_| edit_table(&mut t, &mut r)).collect();
        // A huge sample count is refused by the output's length check
        // before anything else; keep the output small.
        let n = t.samples.min(1 << 16);
        let (mut pos, mut vel) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
        let rows = t.segments.len();
        let got = catch_unwind(AssertUnwindSafe(|| {
            let whole = cpu::evaluate(&t, &mut pos, Some(&mut vel));
            // The evaluators of part of a table, on every row.
            let mut out = vec![Vec4::ZERO; 64];
            for row in 0..rows {
                let count = t.segments[row].count.min(64);
                let _ = cpu::evaluate_row_part(&t, row, 0..count, &mut out[..count as usize], None);
                let _ = cpu::accelerations(&t, row..row + 1, Some(0..count), &mut out[..count as usize]);
                let samples = t.segments[row].count as usize;
                if samples <= 64 {
                    let _ = cpu::evaluate_rows(&t, row..row + 1, &mut out[..samples], None, false);
                }
            }
            // What reads the curves' ranges: the writers (after a good
            // evaluation), each curve's parameters, and parts of the rows.
            if whole.is_ok() && n == t.samples {
                let tess = splajn::io::output::Tessellation { table: &t, positions: &pos, velocities: Some(&vel) };
                let csv = splajn::io::encode::Csv { derivatives: true, second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: splajn::io::encode::Precision::F32 };
                let bin = splajn::io::encode::Bin { derivatives: true, second_derivatives: false, frames: false, widths: None, precision: splajn::io::encode::Precision::F32 };
                for encoder in [&csv as &dyn splajn::io::encode::Encoder, &bin] {
                    let _ = tess.write(encoder, &mut Vec::new());
                }
            }
            for c in 0..t.curves.len() + 1 {
                let _ = t.for_each_param(c, |_, _| {});
            }
            let _ = t.rows(case % (rows + 2)..(case * 7) % (rows + 3));
            let _ = cpu::accelerations(&t, 0..rows, Some(0..2), &mut out[..2]);
            whole
        }));
        match got {
            Err(_) => panic!("case {case}: evaluating after {what:?} panicked"),
            Ok(Err(SplineError::InvalidTable(m))) => {
                refused += 1;
                named += usize::from(m.contains("row "));
            }
            Ok(Err(SplineError::OutputLength { .. })) => refused += 1,
            Ok(Err(e)) => panic!("case {case}: after {what:?}, an error that is not about the table: {e}"),
            // The evaluators read the rows, not the curves' ranges.
            Ok(Ok(())) => match t.check() {
                Ok(()) => {}
                Err(SplineError::InvalidTable(m)) if m.contains("curve") => {}
                Err(e) => panic!("case {case}: {what:?} evaluated though the check refuses it: {e}"),
            },
        }
    }
    // Most edits break the table; most refusals name a row.
    assert!(refused > 2000 && named > 1000, "refused {refused}, naming a row {named}");
}
