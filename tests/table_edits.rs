//! A `SegmentTable` has public fields, so a caller can edit one into an
//! inconsistent state (rows whose samples overlap or run past the end,
//! indices into bases or panels that do not exist, plans of another count
//! than the rows). Evaluating such a table is an error, never a panic.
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
        t.rows(r..t.segments.len()).check().unwrap();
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
            Ok(Ok(())) => assert!(t.check().is_ok(), "case {case}: {what:?} evaluated though the check refuses it"),
        }
    }
    // Most edits break the table; most refusals name a row.
    assert!(refused > 2000 && named > 1000, "refused {refused}, naming a row {named}");
}
