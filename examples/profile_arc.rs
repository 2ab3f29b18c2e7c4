//! Profiling harness for arc-length sampling's two costs, one thread: the
//! f64 panels of every segment of the groom (as the bench's hair rows) (what the table builder
//! computes per row), and the f32 solve of every sample from ready rows:
//! row by row (`solve_block`) and consecutive rows packed together
//! (`solve_rows`, as the CPU evaluator does), alternately, with the same
//! bits asserted.
//!
//! Run: `cargo run --release --example profile_arc [REPEATS]`. It prints a
//! checksum of the solved parameters, so that two builds can be compared
//! bit for bit. `PER=n` samples each strand as `31·n + 1` points (about
//! `n` a segment, 8 by default): the solve's cost a sample at 8 and at 16
//! tells its cost a row from its cost a block of eight samples.

use std::time::Instant;

use splajn::table::SegmentTable;
use splajn::{arclength, workload, CardinalEnds, Curve, Plan, Points};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args().nth(1).map_or(Ok(5), |s| s.parse())?;
    let groom = workload::groom(20_000, 32);
    let mut at = 0;
    let curves: Vec<Curve> = groom
        .strand_points
        .iter()
        .map(|&n| {
            let p = Points::from_rows(&groom.points[at..at + n as usize].iter().map(|q| q.map(f64::from)).collect::<Vec<_>>()).expect("finite");
            at += n as usize;
            Curve::catmull_rom(&p, CardinalEnds::Duplicate).expect("enough points")
        })
        .collect();
    let segments: Vec<&splajn::Segment> = curves.iter().flat_map(|c| c.segments()).collect();
    let mut panels = Vec::new();
    let best = best_of(repeats, || {
        panels.clear();
        for s in &segments {
            arclength::panels(s, &mut panels);
        }
    });
    println!("panels: {} segments, {:.2} boundaries each, {:.1} ns per segment", segments.len(), panels.len() as f64 / segments.len() as f64, best * 1e9 / segments.len() as f64);
    let per: u32 = std::env::var("PER").map_or(Ok(8), |s| s.parse())?;
    let plan = Plan::arc_length(31 * per + 1)?;
    let table = SegmentTable::planned(curves.iter().map(|c| (c, &plan)))?;
    let mut out = vec![0.0f32; table.samples];
    // A checksum of the solved bits, to compare builds: a change that
    // should not move a bit must not change it.
    let checksum = |out: &[f32]| out.iter().fold(0u64, |h, t| (h ^ u64::from(t.to_bits())).wrapping_mul(0x100_0000_01b3));
    // Row by row and rows packed together, alternately (a shared machine).
    let mut packed = vec![0.0f32; table.samples];
    let (mut row_best, mut packed_best) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        row_best = row_best.min(best_of(1, || solve_all(&table, &mut out)));
        packed_best = packed_best.min(best_of(1, || solve_packed(&table, &mut packed)));
    }
    println!("solve: {} samples, {:.2} ns per sample, checksum {:016x}", table.samples, row_best * 1e9 / table.samples as f64, checksum(&out));
    assert_eq!(checksum(&out), checksum(&packed), "the same bits");
    println!("solve packed: {:.2} ns per sample, checksum {:016x}", packed_best * 1e9 / table.samples as f64, checksum(&packed));
    Ok(())
}

/// [`solve_all`] with consecutive rows' targets packed together, up to 128
/// samples at a time (as the CPU evaluator does).
fn solve_packed(table: &SegmentTable, out: &mut [f32]) {
    let (mut targets, mut rows) = (Vec::new(), Vec::new());
    let mut first = 0;
    for (r, (row, plan)) in table.segments.iter().zip(&table.plans).enumerate() {
        let gpu = plan.gpu(0);
        if gpu.kind != 2 {
            continue;
        }
        if rows.is_empty() {
            first = row.first_sample as usize;
        }
        let c = splajn::cpu::coefficients(row, &table.bases[row.basis as usize]);
        targets.extend((0..row.count).map(|j| gpu.a + j as f32 * gpu.b));
        let p = plan.first_panel as usize;
        rows.push(arclength::PackedRow { c, panels: p..p + plan.panels as usize, targets: row.count as usize });
        let next = table.segments.get(r + 1).filter(|_| table.plans[r + 1].kind == 2).map_or(usize::MAX, |n| n.count as usize);
        if targets.len().saturating_add(next) > 128 {
            arclength::solve_rows(&rows, &table.panels, &targets, &mut out[first..first + targets.len()]);
            targets.clear();
            rows.clear();
        }
    }
    if !rows.is_empty() {
        arclength::solve_rows(&rows, &table.panels, &targets, &mut out[first..first + targets.len()]);
    }
}

/// Solves every arc-length row's targets into `out`.
fn solve_all(table: &SegmentTable, out: &mut [f32]) {
    let mut targets = Vec::new();
    for (row, plan) in table.segments.iter().zip(&table.plans) {
        let gpu = plan.gpu(0);
        if gpu.kind != 2 {
            continue;
        }
        let c = splajn::cpu::coefficients(row, &table.bases[row.basis as usize]);
        targets.clear();
        targets.extend((0..row.count).map(|j| gpu.a + j as f32 * gpu.b));
        let first = row.first_sample as usize;
        arclength::solve_block(&c, &targets, plan.panels_in(&table.panels), &mut out[first..first + row.count as usize]);
    }
}

fn best_of(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}
