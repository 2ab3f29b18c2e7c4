//! The CPU evaluator of the segment table: multi-threaded (rayon), f32, and
//! written to read like `shaders/eval.wgsl`, of which it is the mirror:
//! `M · G` once per segment, then Horner per sample.
//!
//! It is the fallback where no GPU exists. Positions go to a caller-supplied
//! `&mut [Vec4]` (16-byte aligned, so the stores can bypass the cache on
//! x86-64: the output is written once and not read back soon). Long rows
//! are evaluated straight into the output, four samples per AVX-512 vector;
//! short rows (hair) four rows at a time into a cache-resident scratch
//! buffer that is then streamed out in whole lines. Every path does the
//! scalar arithmetic of `position` and `velocity` lane by lane, so all
//! give the same bits as each other and as the shader.

use glam::Vec4;
use rayon::prelude::*;

use crate::error::{Result, SplineError};
use crate::table::{GpuBasis, GpuPlan, GpuSegment, RowPlan, SegmentTable};

/// Samples per parallel task: large enough to hide the scheduling cost.
const TASK_SAMPLES: usize = 1 << 17;

/// `M · G` of one row: the coefficients of `1, t, t², t³`, relative to the origin.
#[inline(always)]
pub fn coefficients(seg: &GpuSegment, basis: &GpuBasis) -> [Vec4; 4] {
    // `g * M[r]` with the rows of G as columns: ((g0·m0 + g1·m1) + g2·m2) + g3·m3,
    // the shader's order, with one load per row of M.
    let g = glam::Mat4::from_cols_array_2d(&seg.geometry);
    std::array::from_fn(|r| g * Vec4::from_array(basis.rows[r]))
}

/// The positions of row `c` (coefficients, and its `origin`) at `ts` into
/// `pos`, and its derivatives in `t` into `vel`, with the arithmetic of
/// every row's evaluation (streaming stores with `NT`: then [`fence`]
/// before the output is read).
pub(crate) fn row_at<const NT: bool>(c: &[Vec4; 4], origin: Vec4, ts: &[f32], pos: &mut [Vec4], vel: Option<&mut [Vec4]>) {
    let kernel = simd::Kernel::detect();
    kernel.positions::<NT>(c, origin, ts, pos);
    if let Some(v) = vel {
        kernel.velocities::<NT>(c, ts, v);
    }
}

/// The local parameter of sample `j` of a row, as the shader computes it.
#[inline(always)]
pub fn param(j: u32, divisor: u32) -> f32 {
    j as f32 / divisor as f32
}

/// The `t` of sample `j` of an arc-length row (its panels `panels`), as
/// the shader's `sample_t` computes it: the target length `a + j·b` in
/// f32, then [`crate::arclength::solve_f32`].
#[inline]
pub fn arc_t(c: &[Vec4; 4], plan: &GpuPlan, panels: &[[f32; 2]], j: u32) -> f32 {
    crate::arclength::solve_f32(c, arc_target(plan, j), panels)
}

/// The arc length from the segment's start that sample `j` of an
/// arc-length row aims at, in f32 as the shader computes it.
#[inline(always)]
fn arc_target(plan: &GpuPlan, j: u32) -> f32 {
    plan.a + j as f32 * plan.b
}

#[inline(always)]
fn position(c: &[Vec4; 4], origin: Vec4, t: f32) -> Vec4 {
    ((c[3] * t + c[2]) * t + c[1]) * t + c[0] + origin
}

#[inline(always)]
fn velocity(c: &[Vec4; 4], t: f32) -> Vec4 {
    (c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]
}

/// The second derivative in `t` (the shader has no twin: second
/// derivatives are computed here from the rows for every engine).
#[inline(always)]
fn acceleration(c: &[Vec4; 4], t: f32) -> Vec4 {
    c[3] * (6.0 * t) + c[2] * 2.0
}

/// Second derivatives (in `t`) of the samples of `rows` of `table` (of
/// samples `part` of its one row, if given) into `out`, back to back, at
/// the evaluators' f32 `t` (the same parameters as the positions).
pub fn accelerations(table: &SegmentTable, rows: std::ops::Range<usize>, part: Option<std::ops::Range<u32>>, out: &mut [Vec4]) -> Result<()> {
    check_range(table, &rows)?;
    // A part is of one row, within its samples (past them, t beyond 1).
    if let Some(js) = &part {
        if rows.len() != 1 {
            return Err(SplineError::InvalidSpec(format!("a part of a row's samples is asked of one row, not of rows {}..{}", rows.start, rows.end)));
        }
        let count = table.segments[rows.start].count;
        if js.start > js.end || js.end > count {
            return Err(SplineError::OutOfTable { what: "samples of the row", start: js.start as usize, end: js.end as usize, len: count as usize });
        }
    }
    check_len(table.rows_samples(rows.clone(), part.as_ref()), out.len())?;
    let kernel = simd::Kernel::detect();
    PARAMS.with_borrow_mut(|params| {
        let mut k = 0;
        for r in rows {
            let row = &table.segments[r];
            let js = part.clone().unwrap_or(0..row.count);
            let c = coefficients(row, &table.bases[row.basis as usize]);
            let ts = params.row(kernel, row, table.plans.get(r), &table.panels, &c, js.start as usize, js.len());
            for (o, &t) in out[k..k + ts.len()].iter_mut().zip(ts) {
                *o = acceleration(&c, t);
            }
            k += ts.len();
        }
    });
    Ok(())
}

/// Stores `v` at `dst` bypassing the cache where the target allows.
#[inline(always)]
fn store(dst: &mut Vec4, v: Vec4) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `Vec4` is 16-byte aligned with SSE, which x86-64 always has,
    // and `dst` is a valid exclusive reference.
    unsafe {
        std::arch::x86_64::_mm_stream_ps(dst as *mut Vec4 as *mut f32, v.into());
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        *dst = v;
    }
}

/// Stores `v` at `dst`: streaming when `NT`, else through the cache.
#[inline(always)]
fn put<const NT: bool>(dst: &mut Vec4, v: Vec4) {
    if NT {
        store(dst, v);
    } else {
        *dst = v;
    }
}

pub(crate) fn fence() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a store fence has no preconditions.
    unsafe {
        std::arch::x86_64::_mm_sfence();
    }
}

/// Evaluates every sample of `table` into `positions` and, if given,
/// first derivatives into `velocities` (in `t`). Uses the current rayon
/// pool: run it inside `ThreadPool::install` to choose the thread count.
/// A table edited into contradiction ([`SegmentTable::check`]) is
/// [`SplineError::InvalidTable`]; its rows are checked as they are
/// evaluated (a pass of its own over hair's table cost a quarter of the
/// evaluation), so the output is then partly written.
pub fn evaluate(table: &SegmentTable, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> Result<()> {
    check_len(table.samples, positions.len())?;
    if let Some(v) = &velocities {
        check_len(table.samples, v.len())?;
    }
    table.check_rows(0..0)?;
    let tasks = split_tasks(table)?;
    let mut vel_rest = velocities;
    let mut pos_rest = positions;
    let mut jobs = Vec::with_capacity(tasks.len());
    let mut first = 0;
    for (range, n) in tasks {
        let (p, rest) = std::mem::take(&mut pos_rest).split_at_mut(n);
        pos_rest = rest;
        let v = vel_rest.take().map(|v| {
            let (a, b) = v.split_at_mut(n);
            vel_rest = Some(b);
            a
        });
        jobs.push((range, first, p, v));
        first += n;
    }
    let done: Vec<Result<()>> = jobs
        .into_par_iter()
        .map(|(rows, first, p, v)| {
            let r = eval_segments::<true>(table, rows, first, p, v);
            fence();
            r
        })
        .collect();
    done.into_iter().collect()
}

/// Evaluates the consecutive `rows` of `table` into `positions` (and
/// `velocities`) on the calling thread, the samples of the rows back to
/// back from index 0. `streaming` bypasses the cache (output not read
/// again soon); without it the samples stay in cache for an encoder that
/// reads them next.
pub fn evaluate_rows(table: &SegmentTable, rows: std::ops::Range<usize>, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>, streaming: bool) -> Result<()> {
    table.check_row_range(&rows)?;
    table.check_rows(0..0)?;
    let samples: usize = table.segments[rows.clone()].iter().map(|r| r.count as usize).sum();
    check_len(samples, positions.len())?;
    if let Some(v) = &velocities {
        check_len(samples, v.len())?;
    }
    // The rows' samples back to back from the first's (each row is
    // checked as it is evaluated).
    let first = table.segments.get(rows.start).map_or(0, |r| r.first_sample as usize);
    if streaming {
        let r = eval_segments::<true>(table, rows, first, positions, velocities);
        fence();
        r
    } else {
        eval_segments::<false>(table, rows, first, positions, velocities)
    }
}

/// Evaluates samples `j ∈ js` of one `row` into `positions` (and
/// `velocities`), through cache: the same bits as the whole row gives
/// (part of a segment that holds more samples than a chunk).
pub fn evaluate_row_part(table: &SegmentTable, r: usize, js: std::ops::Range<u32>, positions: &mut [Vec4], mut velocities: Option<&mut [Vec4]>) -> Result<()> {
    check_range(table, &(r..r + 1))?;
    let row = &table.segments[r];
    // Past the row's count the samples would be extrapolated (t beyond 1).
    if js.start > js.end || js.end > row.count {
        return Err(SplineError::OutOfTable { what: "samples of the row", start: js.start as usize, end: js.end as usize, len: row.count as usize });
    }
    let (plan, bases) = (table.plans.get(r), &table.bases[..]);
    check_len(js.len(), positions.len())?;
    if let Some(v) = &velocities {
        check_len(js.len(), v.len())?;
    }
    let kernel = simd::Kernel::detect();
    let c = coefficients(row, &bases[row.basis as usize]);
    let origin = Vec4::from_array(row.origin);
    PARAMS.with_borrow_mut(|params| {
        let mut at = 0;
        while at < positions.len() {
            let len = (positions.len() - at).min(BLOCK);
            let ts = params.row(kernel, row, plan, &table.panels, &c, js.start as usize + at, len);
            kernel.positions::<false>(&c, origin, ts, &mut positions[at..at + len]);
            if let Some(v) = velocities.as_deref_mut() {
                kernel.velocities::<false>(&c, ts, &mut v[at..at + len]);
            }
            at += len;
        }
    });
    Ok(())
}

/// Fills `out` with a constant using the same streaming stores and task
/// split as [`evaluate`]: the machine's write ceiling for the same bytes,
/// which the benchmarks compare the evaluator with.
pub fn stream_fill(out: &mut [Vec4], value: Vec4) {
    out.par_chunks_mut(TASK_SAMPLES).for_each(|chunk| {
        for o in chunk {
            store(o, value);
        }
        fence();
    });
}

/// Evaluates `curve` at arbitrary global parameters `us` (each in
/// `[0, k]`, checked), in parallel, with the same f32 arithmetic as the
/// segment table path.
pub fn evaluate_at(curve: &crate::curve::Curve, us: &[f64], positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> Result<()> {
    check_len(us.len(), positions.len())?;
    if let Some(v) = &velocities {
        check_len(us.len(), v.len())?;
    }
    let mut located = Vec::with_capacity(us.len());
    for &u in us {
        let (i, t) = curve.locate(u)?;
        located.push((i as u32, t as f32));
    }
    let table = SegmentTable::new(std::slice::from_ref(curve), crate::sampling::Sampling::uniform(1)?)?;
    let rows: Vec<([Vec4; 4], Vec4)> = table.segments.iter().map(|s| (coefficients(s, &table.bases[s.basis as usize]), Vec4::from_array(s.origin))).collect();
    let work = |(loc, pos): (&[(u32, f32)], &mut [Vec4]), vel: Option<&mut [Vec4]>| {
        for (k, &(i, t)) in loc.iter().enumerate() {
            let (c, origin) = &rows[i as usize];
            pos[k] = position(c, *origin, t);
        }
        if let Some(vel) = vel {
            for (k, &(i, t)) in loc.iter().enumerate() {
                vel[k] = velocity(&rows[i as usize].0, t);
            }
        }
    };
    match velocities {
        Some(v) => located
            .par_chunks(TASK_SAMPLES)
            .zip(positions.par_chunks_mut(TASK_SAMPLES))
            .zip(v.par_chunks_mut(TASK_SAMPLES))
            .for_each(|(lp, v)| work(lp, Some(v))),
        None => located.par_chunks(TASK_SAMPLES).zip(positions.par_chunks_mut(TASK_SAMPLES)).for_each(|lp| work(lp, None)),
    }
    Ok(())
}

/// Evaluates `table` into packed output: `stride` floats per sample (the
/// first `stride` components of each vec4; 2, 3 or 4).
pub fn evaluate_packed(table: &SegmentTable, stride: usize, positions: &mut [f32], velocities: Option<&mut [f32]>) -> Result<()> {
    if !(2..=4).contains(&stride) {
        return Err(SplineError::UnsupportedDimension(stride));
    }
    check_floats(table.samples * stride, positions.len())?;
    // Both lengths before anything is written (a short velocities buffer
    // was found only after the positions were).
    if let Some(v) = &velocities {
        check_floats(table.samples * stride, v.len())?;
    }
    let mut pos = vec![Vec4::ZERO; table.samples];
    let mut vel = velocities.as_ref().map(|_| vec![Vec4::ZERO; table.samples]);
    evaluate(table, &mut pos, vel.as_deref_mut())?;
    pack(&pos, stride, positions);
    if let (Some(v), Some(out)) = (vel, velocities) {
        pack(&v, stride, out);
    }
    Ok(())
}

/// Copies the first `stride` components of every vec4 into `out`.
pub fn pack(from: &[Vec4], stride: usize, out: &mut [f32]) {
    for (o, v) in out.chunks_exact_mut(stride).zip(from) {
        o.copy_from_slice(&v.to_array()[..stride]);
    }
}

/// Fails unless `rows` lie in `table` and are consistent there
/// ([`SegmentTable::check`], of those rows).
fn check_range(table: &SegmentTable, rows: &std::ops::Range<usize>) -> Result<()> {
    table.check_row_range(rows)?;
    table.check_rows(rows.clone())
}

/// Fails with [`SplineError::OutputLength`] unless the output has the job's length.
pub(crate) fn check_len(expected: usize, given: usize) -> Result<()> {
    check_output("samples", expected, given)
}

/// [`check_len`] of a packed output, in floats.
pub(crate) fn check_floats(expected: usize, given: usize) -> Result<()> {
    check_output("floats", expected, given)
}

fn check_output(what: &'static str, expected: usize, given: usize) -> Result<()> {
    if expected != given {
        return Err(SplineError::OutputLength { what, expected, given });
    }
    Ok(())
}

/// Groups consecutive rows into tasks of about [`TASK_SAMPLES`] samples,
/// with their sample counts. The rows' first samples are sorted, so the
/// boundaries come from binary searches, without a pass over the table;
/// first samples out of order (an edited table) that would give a task
/// fewer than none are an error here, and the tasks check the rest.
fn split_tasks(table: &SegmentTable) -> Result<Vec<(std::ops::Range<usize>, usize)>> {
    let segs = &table.segments;
    let first = |row: usize| segs.get(row).map_or(table.samples, |s| s.first_sample as usize);
    if first(0) != 0 && !segs.is_empty() {
        return Err(SplineError::InvalidTable(format!("row 0 starts at sample {}, not 0", first(0))));
    }
    if segs.is_empty() && table.samples != 0 {
        return Err(SplineError::InvalidTable(format!("it has no rows, but says it holds {} samples", table.samples)));
    }
    let mut tasks = Vec::new();
    let mut start = 0;
    while start < segs.len() {
        let target = first(start) + TASK_SAMPLES;
        // The first row that starts at or after the target ends this task.
        let end = segs.partition_point(|s| (s.first_sample as usize) < target).max(start + 1);
        let Some(n) = first(end).checked_sub(first(start)) else {
            return Err(SplineError::InvalidTable(format!("row {end} starts at sample {}, before row {start} at {}", first(end), first(start))));
        };
        tasks.push((start..end, n));
        start = end;
    }
    Ok(tasks)
}

/// Samples per block of parameters handed to a kernel.
const BLOCK: usize = 1024;

/// With streaming stores and AVX-512's row groups, rows of at most this
/// many samples are evaluated into a cache-resident scratch buffer with
/// ordinary stores and copied out in whole 64-byte lines: the row groups
/// interleave four rows' samples, and the copy avoids partial-line
/// streaming stores at each short row's ends (hair: 8–32 samples per row;
/// measured on the AVX-512 machine of runs 1–16). Without row groups (AVX
/// or less) short rows stream straight out: consecutive rows fill each
/// line in order, and on the first-generation Zen of runs 17–31, where
/// the copy was a fifth of the kernels' hair, that ran 1.2–1.8× faster
/// in alternating pairs (docs/benchmarks.md, the kernels). Output through the
/// cache takes no scratch: the copy would be all it adds (a fifth of the
/// frames' batch, which reads its positions back at once).
const SCRATCH: usize = 2048;

/// The plans of some rows: one per row (or none when every row is
/// uniform), and the table's panels they index.
type Plans<'a> = (&'a [RowPlan], &'a [[f32; 2]]);

/// Evaluates `rows` of `table` into `pos` (and `vel`), which must hold
/// their samples, the first of which is sample `first`: each row checked
/// as it is read (its first sample where the rows before it end, its
/// basis and plan within the table, its samples within the output), an
/// edited table's fault reported as [`SplineError::InvalidTable`].
fn eval_segments<const NT: bool>(table: &SegmentTable, rows: std::ops::Range<usize>, first: usize, pos: &mut [Vec4], vel: Option<&mut [Vec4]>) -> Result<()> {
    let (segs, plans) = (&table.segments[rows.clone()], table.row_plans(rows.clone()));
    let checks = Checks { first, bases: table.bases.len() as u32, panels: table.panels.len() };
    match PARAMS.with_borrow_mut(|params| eval_rows::<NT>(segs, (plans, &table.panels), &table.bases, pos, vel, params, checks)) {
        Ok(()) => Ok(()),
        Err((r, expected)) => Err(row_fault(table, rows.start + r, expected)),
    }
}

/// What [`eval_rows`] checks each row against: the first sample of its
/// output, and the table's basis and panel counts.
#[derive(Clone, Copy)]
struct Checks {
    first: usize,
    bases: u32,
    panels: usize,
}

impl Checks {
    /// Whether a row whose samples start at output index `k` is
    /// consistent: it starts where the rows before it end, its basis and
    /// plan lie within the table, and its samples within the output
    /// (`room` left there).
    #[inline(always)]
    fn row(&self, seg: &GpuSegment, plan: Option<&RowPlan>, k: usize, room: usize) -> bool {
        seg.first_sample as usize == self.first + k && seg.basis < self.bases && seg.count as usize <= room && plan.is_none_or(|p| p.fits(self.panels))
    }
}

/// The fault of row `r` of `table`, whose samples should have started at
/// `expected` (what [`eval_rows`] found wrong, said in words).
#[cold]
fn row_fault(table: &SegmentTable, r: usize, expected: usize) -> SplineError {
    let Some(row) = table.segments.get(r) else {
        return SplineError::InvalidTable(format!("its rows end at sample {expected}, before the samples it says it holds"));
    };
    if row.first_sample as usize != expected {
        return crate::table::misplaced(r, row.first_sample, expected);
    }
    if let Err(e) = table.check_row(r) {
        return e;
    }
    SplineError::InvalidTable(format!("row {r}'s {} samples from sample {expected} run past the next row's start", row.count))
}

/// The rows' samples into `pos` (and `vel`); `Err((row, sample))` names
/// the first row that [`Checks::row`] refuses, and the sample it should
/// have started at, before anything of it is written.
#[allow(clippy::too_many_arguments)]
fn eval_rows<const NT: bool>(segs: &[GpuSegment], (plans, panels): Plans<'_>, bases: &[GpuBasis], pos: &mut [Vec4], mut vel: Option<&mut [Vec4]>, params: &mut Params, checks: Checks) -> std::result::Result<(), (usize, usize)> {
    let kernel = simd::Kernel::detect();
    params.forget_ahead();
    // With streaming stores and row groups only (see SCRATCH).
    let mut scratch = (NT && kernel.has_row_groups()).then(|| Scratch::new(vel.is_some()));
    let mut k = 0;
    let mut r = 0;
    while r < segs.len() {
        // Four short rows of one basis and divisor, evaluated together into
        // the scratch buffer: lane group q of a vector is row q at one t.
        let uniform = |r: usize| plans.get(r..r + 4).is_none_or(|p| p.iter().all(|p| p.kind == RowPlan::UNIFORM));
        if let Some(group) = segs.get(r..r + 4).filter(|g| kernel.has_row_groups() && same_short_rows(g) && uniform(r)) {
            let mut n = 0;
            for (q, s) in group.iter().enumerate() {
                if !checks.row(s, None, k + n, pos.len() - k - n) {
                    return Err((r + q, checks.first + k + n));
                }
                n += s.count as usize;
            }
            let longest = group.iter().map(|s| s.count as usize).max().unwrap_or(0);
            let ts = params.get(kernel, group[0].divisor, 0, longest);
            let basis = &bases[group[0].basis as usize];
            if let Some(scratch) = scratch.as_mut() {
                let l = scratch.reserve(n, k, pos, vel.as_deref_mut());
                kernel.row_group(group, basis, ts, &mut scratch.pos.0[l..l + n], scratch.vel.as_mut().map(|v| &mut v.0[l..l + n]));
                scratch.len += n;
            } else {
                kernel.row_group(group, basis, ts, &mut pos[k..k + n], vel.as_deref_mut().map(|v| &mut v[k..k + n]));
            }
            k += n;
            r += 4;
            continue;
        }
        let seg = &segs[r];
        let plan = plans.get(r);
        if !checks.row(seg, plan, k, pos.len() - k) {
            return Err((r, checks.first + k));
        }
        // A run of `at` rows of one segment (an arc-length curve's samples
        // placed by `arclength::fitted`, a row each): their `t`s together
        // (a row at a time, the command's arc-length run took 0.82–1.03 s
        // against 0.70–0.74).
        let run = at_run(segs, plans, r);
        if run > 1 {
            for (q, row) in segs.iter().enumerate().take(r + run).skip(r + 1) {
                if !checks.row(row, plans.get(q), k + q - r, pos.len() - k - (q - r)) {
                    return Err((q, checks.first + k + q - r));
                }
            }
            params.planned.clear();
            params.planned.extend(plans[r..r + run].iter().map(|p| p.gpu(0).a));
            let (c, origin, ts) = (coefficients(seg, &bases[seg.basis as usize]), Vec4::from_array(seg.origin), &params.planned[..]);
            if let Some(scratch) = scratch.as_mut() {
                let l = scratch.reserve(run, k, pos, vel.as_deref_mut());
                kernel.positions::<false>(&c, origin, ts, &mut scratch.pos.0[l..l + run]);
                if let Some(v) = scratch.vel.as_mut() {
                    kernel.velocities::<false>(&c, ts, &mut v.0[l..l + run]);
                }
                scratch.len += run;
            } else {
                kernel.positions::<NT>(&c, origin, ts, &mut pos[k..k + run]);
                if let Some(v) = vel.as_deref_mut() {
                    kernel.velocities::<NT>(&c, ts, &mut v[k..k + run]);
                }
            }
            k += run;
            r += run;
            continue;
        }
        // This row and the ones after it, for `Params::arc_rows`.
        let ahead = (&segs[r..], plans.get(r..).unwrap_or(&[]));
        r += 1;
        let c = params.ahead_coefficients(seg).unwrap_or_else(|| coefficients(seg, &bases[seg.basis as usize]));
        let origin = Vec4::from_array(seg.origin);
        let n = seg.count as usize;
        if let Some(scratch) = scratch.as_mut().filter(|_| n <= SCRATCH / 4) {
            let l = scratch.reserve(n, k, pos, vel.as_deref_mut());
            let ts = params.arc_rows(kernel, ahead.0, ahead.1, bases, panels, &c, 0, n);
            kernel.positions::<false>(&c, origin, ts, &mut scratch.pos.0[l..l + n]);
            if let Some(v) = scratch.vel.as_mut() {
                kernel.velocities::<false>(&c, ts, &mut v.0[l..l + n]);
            }
            scratch.len += n;
            k += n;
            continue;
        }
        if let Some(scratch) = scratch.as_mut() {
            scratch.flush(pos, vel.as_deref_mut());
        }
        let mut j0 = 0;
        while j0 < n {
            let len = (n - j0).min(BLOCK);
            let ts = params.arc_rows(kernel, ahead.0, ahead.1, bases, panels, &c, j0, len);
            let out = &mut pos[k + j0..k + j0 + len];
            kernel.positions::<NT>(&c, origin, ts, out);
            if let Some(v) = vel.as_deref_mut() {
                kernel.velocities::<NT>(&c, ts, &mut v[k + j0..k + j0 + len]);
            }
            j0 += len;
        }
        k += n;
    }
    if let Some(scratch) = scratch.as_mut() {
        scratch.flush(pos, vel);
    }
    // Rows that end before the output does.
    if k < pos.len() {
        return Err((segs.len(), checks.first + k));
    }
    Ok(())
}

/// How many rows from `r` are `at` rows of one sample of the same segment
/// (the same row geometry and basis), at most [`SCRATCH`]` / 4`; 0 where
/// row `r` is not one.
#[inline(always)]
fn at_run(segs: &[GpuSegment], plans: &[RowPlan], r: usize) -> usize {
    let Some(first) = plans.get(r).filter(|p| p.kind == RowPlan::AT && segs[r].count == 1) else { return 0 };
    let seg = &segs[r];
    let same = |q: usize| plans.get(q).is_some_and(|p| p.kind == RowPlan::AT && p.segment == first.segment) && segs.get(q).is_some_and(|s| s.count == 1 && s.basis == seg.basis && s.geometry == seg.geometry && s.origin == seg.origin);
    let mut e = r + 1;
    while e - r < SCRATCH / 4 && same(e) {
        e += 1;
    }
    e - r
}

/// Four rows the row-group kernel can take together.
fn same_short_rows(g: &[GpuSegment]) -> bool {
    g.iter().all(|s| s.basis == g[0].basis && s.divisor == g[0].divisor && (s.count as usize) <= SCRATCH / 16)
}

/// 64-byte aligned storage for the scratch buffer.
#[repr(C, align(64))]
struct Lines([Vec4; SCRATCH]);

/// Samples of short rows waiting to be copied to `out[at..at + len]` with
/// streaming stores.
struct Scratch {
    pos: Box<Lines>,
    vel: Option<Box<Lines>>,
    at: usize,
    len: usize,
}

impl Scratch {
    fn new(with_velocity: bool) -> Self {
        let lines = || Box::new(Lines([Vec4::ZERO; SCRATCH]));
        Scratch { pos: lines(), vel: with_velocity.then(lines), at: 0, len: 0 }
    }

    /// Room for `n` more samples, destined for `out[k..]`: flushes first
    /// when full. Returns where in the scratch buffer they go.
    fn reserve(&mut self, n: usize, k: usize, pos: &mut [Vec4], vel: Option<&mut [Vec4]>) -> usize {
        if self.len + n > SCRATCH {
            self.flush(pos, vel);
        }
        if self.len == 0 {
            self.at = k;
        }
        self.len
    }

    /// Copies the waiting samples out with streaming stores.
    fn flush(&mut self, pos: &mut [Vec4], vel: Option<&mut [Vec4]>) {
        if self.len == 0 {
            return;
        }
        let range = self.at..self.at + self.len;
        simd::stream_copy(&self.pos.0[..self.len], &mut pos[range.clone()]);
        if let (Some(s), Some(v)) = (&self.vel, vel) {
            simd::stream_copy(&s.0[..self.len], &mut v[range]);
        }
        self.len = 0;
    }
}

/// The shader's parameters `t = j / divisor` for a divisor, from `j = 0`,
/// kept per thread across rows, tasks and calls (uniform sampling asks for
/// the same ones over and over); past [`PARAM_TABLE`] entries a block is
/// computed for each request.
pub(crate) struct Params {
    ts: Vec<f32>,
    divisor: u32,
    /// First `j` of `ts` (0 for the table, the block's start otherwise).
    j0: usize,
    /// The parameters of the last planned row asked for, and its targets.
    planned: Vec<f32>,
    targets: Vec<f32>,
    /// Arc-length rows solved together ([`Params::arc_rows`]): each one's
    /// address, its samples' range, and where its `t`s start in `ahead_ts`;
    /// `ahead_next` is the next expected.
    ahead: Vec<(*const GpuSegment, usize, usize, usize)>,
    ahead_ts: Vec<f32>,
    ahead_next: usize,
    packed: Vec<crate::arclength::PackedRow>,
}

/// Samples of consecutive arc-length rows solved together at most
/// ([`Params::arc_rows`]): enough that the last block's idle lanes are few.
const AHEAD_SAMPLES: usize = 128;

/// Rows solved together at most (rows of no samples count too).
const AHEAD_ROWS: usize = 32;

/// The largest parameter table kept per thread (512 KiB).
const PARAM_TABLE: usize = 1 << 17;

impl Default for Params {
    fn default() -> Self {
        Params { ts: Vec::new(), divisor: 0, j0: usize::MAX, planned: Vec::new(), targets: Vec::new(), ahead: Vec::new(), ahead_ts: Vec::new(), ahead_next: 0, packed: Vec::new() }
    }
}

thread_local! {
    static PARAMS: std::cell::RefCell<Params> = std::cell::RefCell::new(Params::default());
}

impl Params {
    /// `t` for `j = j0 .. j0 + len`. Inlined into the rows' loop, which
    /// it serves once a row (left to itself the compiler stopped inlining
    /// it when that loop grew its checks: 15 % of hair's evaluation).
    #[inline(always)]
    pub(crate) fn get(&mut self, kernel: simd::Kernel, divisor: u32, j0: usize, len: usize) -> &[f32] {
        let covered = divisor == self.divisor && j0 >= self.j0 && j0 + len <= self.j0.saturating_add(self.ts.len());
        if !covered {
            let (start, n) = if j0 + len <= PARAM_TABLE { (0, (j0 + len).next_power_of_two().min(PARAM_TABLE)) } else { (j0, len) };
            self.ts.resize(n, 0.0);
            kernel.params(&mut self.ts, start as u32, divisor);
            (self.divisor, self.j0) = (divisor, start);
        }
        &self.ts[j0 - self.j0..j0 - self.j0 + len]
    }

    /// `t` for samples `j = j0 .. j0 + len` of `row` (coefficients `c`),
    /// whatever its plan.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn row(&mut self, kernel: simd::Kernel, row: &GpuSegment, plan: Option<&RowPlan>, panels: &[[f32; 2]], c: &[Vec4; 4], j0: usize, len: usize) -> &[f32] {
        let Some(plan) = plan.filter(|p| p.kind != RowPlan::UNIFORM) else {
            return self.get(kernel, row.divisor, j0, len);
        };
        let gpu = plan.gpu(0);
        self.planned.clear();
        self.planned.resize(len, gpu.a);
        if plan.kind == RowPlan::ARC {
            // The targets of `arc_t`, then every t in lockstep (the same bits).
            self.targets.clear();
            self.targets.extend((j0..j0 + len).map(|j| arc_target(&gpu, j as u32)));
            crate::arclength::solve_block(c, &self.targets, plan.panels_in(panels), &mut self.planned);
        }
        &self.planned
    }
}

impl Params {
    /// Forgets the rows solved ahead: their addresses are those of one
    /// call's table, which [`eval_rows`] borrows throughout.
    fn forget_ahead(&mut self) {
        self.ahead.clear();
        self.ahead_next = 0;
    }

    /// The coefficients of `row` where it is the next of the rows solved
    /// ahead, which computed them (twice, they were a tenth of the rows'
    /// loop).
    #[inline(always)]
    fn ahead_coefficients(&self, row: &GpuSegment) -> Option<[Vec4; 4]> {
        let &(at, ..) = self.ahead.get(self.ahead_next)?;
        std::ptr::eq(at, row).then(|| self.packed[self.ahead_next].c)
    }

    /// [`Params::row`] for `rows[0]` (coefficients `c`) of consecutive
    /// `rows` with their `plans` (empty: all uniform), samples `j0 .. j0 +
    /// len`. An arc-length row asked for whole is solved together with the
    /// arc-length rows after it ([`crate::arclength::solve_rows`], their
    /// targets packed densely into the lanes), and their `t`s kept for the
    /// calls that ask for exactly those rows and samples next: hair's rows
    /// hold 7–9 samples, too few to fill the lanes alone.
    /// A row ahead is taken only where its plan and basis lie within the
    /// table (it is checked when its turn comes), and with its samples
    /// within [`AHEAD_SAMPLES`].
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn arc_rows(&mut self, kernel: simd::Kernel, rows: &[GpuSegment], plans: &[RowPlan], bases: &[GpuBasis], panels: &[[f32; 2]], c: &[Vec4; 4], j0: usize, len: usize) -> &[f32] {
        let (row, plan) = (&rows[0], plans.first());
        if plan.is_none_or(|p| p.kind != RowPlan::ARC) {
            return self.row(kernel, row, plan, panels, c, j0, len);
        }
        // Rows are asked for in order, one or none of each (a row of no
        // samples may be skipped).
        if let Some(i) = self.ahead[self.ahead_next..].iter().position(|e| std::ptr::eq(e.0, row) && e.1 == j0 && e.2 == len) {
            self.ahead_next += i + 1;
            let start = self.ahead[self.ahead_next - 1].3;
            return &self.ahead_ts[start..start + len];
        }
        if j0 != 0 || len != row.count as usize || len > AHEAD_SAMPLES {
            return self.row(kernel, row, plan, panels, c, j0, len);
        }
        self.forget_ahead();
        self.packed.clear();
        self.targets.clear();
        for (i, (r, p)) in rows.iter().zip(plans).take(AHEAD_ROWS).enumerate() {
            let n = r.count as usize;
            let fits = p.kind == RowPlan::ARC && p.fits(panels.len()) && r.basis < bases.len() as u32 && self.targets.len() + n <= AHEAD_SAMPLES;
            if i > 0 && !fits {
                break;
            }
            let gpu = p.gpu(0);
            self.ahead.push((r, 0, n, self.targets.len()));
            self.targets.extend((0..n).map(|j| arc_target(&gpu, j as u32)));
            let c = if i == 0 { *c } else { coefficients(r, &bases[r.basis as usize]) };
            let first = p.first_panel as usize;
            self.packed.push(crate::arclength::PackedRow { c, panels: first..first + p.panels as usize, targets: n });
        }
        self.ahead_ts.clear();
        self.ahead_ts.resize(self.targets.len(), 0.0);
        crate::arclength::solve_rows(&self.packed, panels, &self.targets, &mut self.ahead_ts);
        self.ahead_next = 1;
        &self.ahead_ts[..len]
    }
}

/// The Horner loops in the widest vectors the processor has. Each lane
/// does exactly the scalar [`position`] / [`velocity`] arithmetic (separate
/// multiplies and adds, no fusing), so every path gives the same bits.
mod simd {
    use super::{position, put, store, velocity};
    use crate::table::{GpuBasis, GpuSegment};
    use glam::Vec4;

    #[derive(Clone, Copy)]
    pub enum Kernel {
        #[cfg(target_arch = "x86_64")]
        Avx512,
        #[cfg(target_arch = "x86_64")]
        Avx,
        Scalar,
    }

    impl Kernel {
        pub fn detect() -> Self {
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx512f") {
                    return Kernel::Avx512;
                }
                if std::is_x86_feature_detected!("avx") {
                    return Kernel::Avx;
                }
            }
            Kernel::Scalar
        }

        /// `ts[i] = param(j0 + i, divisor)`: the same correctly rounded
        /// division, in vectors.
        pub fn params(self, ts: &mut [f32], j0: u32, divisor: u32) {
            match self {
                // SAFETY: the features were detected at run time.
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx512 => unsafe { x86::params_avx512(ts, j0, divisor) },
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx => unsafe { x86::params_avx(ts, j0, divisor) },
                Kernel::Scalar => scalar_params(ts, j0, divisor),
            }
        }

        /// Whether [`Kernel::row_group`] has a vector path.
        pub fn has_row_groups(self) -> bool {
            #[cfg(target_arch = "x86_64")]
            if matches!(self, Kernel::Avx512) {
                return true;
            }
            false
        }

        /// Four consecutive rows sharing a basis and divisor, into `pos`
        /// (and `vel`), which cover exactly their samples, through the cache.
        pub fn row_group(self, rows: &[GpuSegment], basis: &GpuBasis, ts: &[f32], pos: &mut [Vec4], vel: Option<&mut [Vec4]>) {
            match self {
                // SAFETY: the features were detected at run time.
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx512 => unsafe { x86::row_group_avx512(rows, basis, ts, pos, vel) },
                _ => scalar_row_group_from(rows, basis, ts, pos, vel, 0),
            }
        }

        /// Positions at `ts` into `out`, streaming past the cache when `NT`.
        pub fn positions<const NT: bool>(self, c: &[Vec4; 4], origin: Vec4, ts: &[f32], out: &mut [Vec4]) {
            match self {
                // SAFETY: the features were detected at run time.
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx512 => unsafe { x86::positions_avx512::<NT>(c, origin, ts, out) },
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx => unsafe { x86::positions_avx::<NT>(c, origin, ts, out) },
                Kernel::Scalar => scalar_positions::<NT>(c, origin, ts, out),
            }
        }

        /// First derivatives at `ts` into `out`, streaming when `NT`.
        pub fn velocities<const NT: bool>(self, c: &[Vec4; 4], ts: &[f32], out: &mut [Vec4]) {
            match self {
                // SAFETY: the features were detected at run time.
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx512 => unsafe { x86::velocities_avx512::<NT>(c, ts, out) },
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx => unsafe { x86::velocities_avx::<NT>(c, ts, out) },
                Kernel::Scalar => scalar_velocities::<NT>(c, ts, out),
            }
        }
    }

    #[inline(always)]
    pub fn scalar_params(ts: &mut [f32], j0: u32, divisor: u32) {
        for (i, t) in ts.iter_mut().enumerate() {
            *t = super::param(j0 + i as u32, divisor);
        }
    }

    pub fn scalar_positions<const NT: bool>(c: &[Vec4; 4], origin: Vec4, ts: &[f32], out: &mut [Vec4]) {
        for (o, &t) in out.iter_mut().zip(ts) {
            put::<NT>(o, position(c, origin, t));
        }
    }

    pub fn scalar_velocities<const NT: bool>(c: &[Vec4; 4], ts: &[f32], out: &mut [Vec4]) {
        for (o, &t) in out.iter_mut().zip(ts) {
            put::<NT>(o, velocity(c, t));
        }
    }

    /// Samples `from..` of every row of a group, one row at a time.
    pub fn scalar_row_group_from(rows: &[GpuSegment], basis: &GpuBasis, ts: &[f32], pos: &mut [Vec4], mut vel: Option<&mut [Vec4]>, from: usize) {
        let mut k = 0;
        for row in rows {
            let n = row.count as usize;
            if n > from {
                let c = super::coefficients(row, basis);
                let origin = Vec4::from_array(row.origin);
                scalar_positions::<false>(&c, origin, &ts[from..n], &mut pos[k + from..k + n]);
                if let Some(v) = vel.as_deref_mut() {
                    scalar_velocities::<false>(&c, &ts[from..n], &mut v[k + from..k + n]);
                }
            }
            k += n;
        }
    }

    /// Copies `src` to `dst` with streaming stores (whole 64-byte lines
    /// where the alignment allows).
    pub fn stream_copy(src: &[Vec4], dst: &mut [Vec4]) {
        #[cfg(target_arch = "x86_64")]
        if matches!(Kernel::detect(), Kernel::Avx512) {
            // SAFETY: the feature was detected at run time.
            unsafe { x86::stream_copy_avx512(src, dst) };
            return;
        }
        for (d, s) in dst.iter_mut().zip(src) {
            store(d, *s);
        }
    }

    #[cfg(target_arch = "x86_64")]
    mod x86 {
        use super::{scalar_params, scalar_positions, scalar_row_group_from, scalar_velocities};
        use crate::table::{GpuBasis, GpuSegment};
        use glam::Vec4;
        use std::arch::x86_64::*;

        /// Row `q`'s `geometry[j]` (the origin for `j = 4`) in lane group `q`.
        #[target_feature(enable = "avx512f")]
        unsafe fn gather(rows: &[GpuSegment], j: usize) -> __m512 {
            let at = |q: usize| {
                let r = &rows[q];
                _mm_loadu_ps(if j < 4 { r.geometry[j].as_ptr() } else { r.origin.as_ptr() })
            };
            let v = _mm512_castps128_ps512(at(0));
            let v = _mm512_insertf32x4::<1>(v, at(1));
            let v = _mm512_insertf32x4::<2>(v, at(2));
            _mm512_insertf32x4::<3>(v, at(3))
        }

        /// Lane group `q` of `v` to `out[offsets[q]]` (cached stores).
        #[target_feature(enable = "avx512f")]
        unsafe fn scatter4(v: __m512, out: *mut Vec4, offsets: [usize; 4]) {
            _mm_storeu_ps(out.add(offsets[0]) as *mut f32, _mm512_castps512_ps128(v));
            _mm_storeu_ps(out.add(offsets[1]) as *mut f32, _mm512_extractf32x4_ps::<1>(v));
            _mm_storeu_ps(out.add(offsets[2]) as *mut f32, _mm512_extractf32x4_ps::<2>(v));
            _mm_storeu_ps(out.add(offsets[3]) as *mut f32, _mm512_extractf32x4_ps::<3>(v));
        }

        /// Four rows at once, lane group `q` = row `q`, all at the same t;
        /// `M · G` and Horner in the scalar order, lane by lane.
        #[target_feature(enable = "avx512f")]
        pub unsafe fn row_group_avx512(rows: &[GpuSegment], basis: &GpuBasis, ts: &[f32], pos: &mut [Vec4], mut vel: Option<&mut [Vec4]>) {
            assert_eq!(rows.len(), 4);
            let n = |q: usize| rows[q].count as usize;
            let total = n(0) + n(1) + n(2) + n(3);
            assert!(pos.len() == total && vel.as_ref().is_none_or(|v| v.len() == total));
            let common = n(0).min(n(1)).min(n(2)).min(n(3));
            assert!(ts.len() >= n(0).max(n(1)).max(n(2)).max(n(3)));
            let (g0, g1, g2, g3, o) = (gather(rows, 0), gather(rows, 1), gather(rows, 2), gather(rows, 3), gather(rows, 4));
            let m = &basis.rows;
            let s = _mm512_set1_ps;
            let c: [__m512; 4] = std::array::from_fn(|r| {
                let a = _mm512_add_ps(_mm512_mul_ps(g0, s(m[r][0])), _mm512_mul_ps(g1, s(m[r][1])));
                let a = _mm512_add_ps(a, _mm512_mul_ps(g2, s(m[r][2])));
                _mm512_add_ps(a, _mm512_mul_ps(g3, s(m[r][3])))
            });
            let offsets = [0, n(0), n(0) + n(1), n(0) + n(1) + n(2)];
            let out = pos.as_mut_ptr();
            for (j, &tj) in ts[..common].iter().enumerate() {
                let t = s(tj);
                let p = _mm512_add_ps(_mm512_mul_ps(c[3], t), c[2]);
                let p = _mm512_add_ps(_mm512_mul_ps(p, t), c[1]);
                let p = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(p, t), c[0]), o);
                scatter4(p, out.add(j), offsets);
            }
            if let Some(v) = vel.as_deref_mut() {
                let (c1, c2, c3) = (c[1], _mm512_mul_ps(c[2], s(2.0)), c[3]);
                let out = v.as_mut_ptr();
                for (j, &tj) in ts[..common].iter().enumerate() {
                    let d = _mm512_add_ps(_mm512_mul_ps(c3, s(3.0 * tj)), c2);
                    let d = _mm512_add_ps(_mm512_mul_ps(d, s(tj)), c1);
                    scatter4(d, out.add(j), offsets);
                }
            }
            // The samples past the shortest row (a strand's last row has t = 1 too).
            scalar_row_group_from(rows, basis, ts, pos, vel, common);
        }

        /// Samples written one at a time before the vectors: with streaming
        /// stores (`NT`), those before `out`'s first `align`-byte boundary;
        /// none through the cache, whose stores take any address.
        fn head<const NT: bool>(out: &[Vec4], align: usize) -> usize {
            if !NT {
                return 0;
            }
            let misalign = (out.as_ptr() as usize) % align;
            if misalign == 0 { 0 } else { ((align - misalign) / 16).min(out.len()) }
        }

        #[target_feature(enable = "avx512f")]
        pub unsafe fn params_avx512(ts: &mut [f32], j0: u32, divisor: u32) {
            scalar_params(ts, j0, divisor)
        }

        #[target_feature(enable = "avx")]
        pub unsafe fn params_avx(ts: &mut [f32], j0: u32, divisor: u32) {
            scalar_params(ts, j0, divisor)
        }

        #[target_feature(enable = "avx512f")]
        pub unsafe fn stream_copy_avx512(src: &[Vec4], dst: &mut [Vec4]) {
            let n = dst.len().min(src.len());
            let h = head::<true>(dst, 64).min(n);
            for i in 0..h {
                crate::cpu::store(&mut dst[i], src[i]);
            }
            let body = h + (n - h) / 4 * 4;
            for i in (h..body).step_by(4) {
                _mm512_stream_ps(dst.as_mut_ptr().add(i) as *mut f32, _mm512_loadu_ps(src.as_ptr().add(i) as *const f32));
            }
            for i in body..n {
                crate::cpu::store(&mut dst[i], src[i]);
            }
        }

        /// Four samples per 512-bit vector: lane group `k` holds sample `k`.
        #[target_feature(enable = "avx512f")]
        pub unsafe fn positions_avx512<const NT: bool>(c: &[Vec4; 4], origin: Vec4, ts: &[f32], out: &mut [Vec4]) {
            let h = head::<NT>(out, 64);
            scalar_positions::<NT>(c, origin, &ts[..h], &mut out[..h]);
            let (ts, out) = (&ts[h..], &mut out[h..]);
            let b = |v: Vec4| _mm512_broadcast_f32x4(v.into());
            let (c0, c1, c2, c3, o) = (b(c[0]), b(c[1]), b(c[2]), b(c[3]), b(origin));
            let spread = _mm512_set_epi32(3, 3, 3, 3, 2, 2, 2, 2, 1, 1, 1, 1, 0, 0, 0, 0);
            let body = out.len() / 4 * 4;
            for i in (0..body).step_by(4) {
                let t = _mm512_permutexvar_ps(spread, _mm512_castps128_ps512(_mm_loadu_ps(ts.as_ptr().add(i))));
                let p = _mm512_add_ps(_mm512_mul_ps(c3, t), c2);
                let p = _mm512_add_ps(_mm512_mul_ps(p, t), c1);
                let p = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(p, t), c0), o);
                if NT {
                    _mm512_stream_ps(out.as_mut_ptr().add(i) as *mut f32, p);
                } else {
                    _mm512_storeu_ps(out.as_mut_ptr().add(i) as *mut f32, p);
                }
            }
            scalar_positions::<NT>(c, origin, &ts[body..], &mut out[body..]);
        }

        #[target_feature(enable = "avx512f")]
        pub unsafe fn velocities_avx512<const NT: bool>(c: &[Vec4; 4], ts: &[f32], out: &mut [Vec4]) {
            let h = head::<NT>(out, 64);
            scalar_velocities::<NT>(c, &ts[..h], &mut out[..h]);
            let (ts, out) = (&ts[h..], &mut out[h..]);
            let b = |v: Vec4| _mm512_broadcast_f32x4(v.into());
            let (c1, c2, c3) = (b(c[1]), b(c[2] * 2.0), b(c[3]));
            let three = _mm512_set1_ps(3.0);
            let spread = _mm512_set_epi32(3, 3, 3, 3, 2, 2, 2, 2, 1, 1, 1, 1, 0, 0, 0, 0);
            let body = out.len() / 4 * 4;
            for i in (0..body).step_by(4) {
                let t = _mm512_permutexvar_ps(spread, _mm512_castps128_ps512(_mm_loadu_ps(ts.as_ptr().add(i))));
                let v = _mm512_add_ps(_mm512_mul_ps(c3, _mm512_mul_ps(three, t)), c2);
                let v = _mm512_add_ps(_mm512_mul_ps(v, t), c1);
                if NT {
                    _mm512_stream_ps(out.as_mut_ptr().add(i) as *mut f32, v);
                } else {
                    _mm512_storeu_ps(out.as_mut_ptr().add(i) as *mut f32, v);
                }
            }
            scalar_velocities::<NT>(c, &ts[body..], &mut out[body..]);
        }

        /// Two samples per 256-bit vector.
        #[target_feature(enable = "avx")]
        pub unsafe fn positions_avx<const NT: bool>(c: &[Vec4; 4], origin: Vec4, ts: &[f32], out: &mut [Vec4]) {
            let h = head::<NT>(out, 32);
            scalar_positions::<NT>(c, origin, &ts[..h], &mut out[..h]);
            let (ts, out) = (&ts[h..], &mut out[h..]);
            let b = |v: Vec4| {
                let x: __m128 = v.into();
                _mm256_set_m128(x, x)
            };
            let (c0, c1, c2, c3, o) = (b(c[0]), b(c[1]), b(c[2]), b(c[3]), b(origin));
            let body = out.len() / 2 * 2;
            for i in (0..body).step_by(2) {
                let t = _mm256_set_m128(_mm_set1_ps(ts[i + 1]), _mm_set1_ps(ts[i]));
                let p = _mm256_add_ps(_mm256_mul_ps(c3, t), c2);
                let p = _mm256_add_ps(_mm256_mul_ps(p, t), c1);
                let p = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(p, t), c0), o);
                if NT {
                    _mm256_stream_ps(out.as_mut_ptr().add(i) as *mut f32, p);
                } else {
                    _mm256_storeu_ps(out.as_mut_ptr().add(i) as *mut f32, p);
                }
            }
            scalar_positions::<NT>(c, origin, &ts[body..], &mut out[body..]);
        }

        #[target_feature(enable = "avx")]
        pub unsafe fn velocities_avx<const NT: bool>(c: &[Vec4; 4], ts: &[f32], out: &mut [Vec4]) {
            let h = head::<NT>(out, 32);
            scalar_velocities::<NT>(c, &ts[..h], &mut out[..h]);
            let (ts, out) = (&ts[h..], &mut out[h..]);
            let b = |v: Vec4| {
                let x: __m128 = v.into();
                _mm256_set_m128(x, x)
            };
            let (c1, c2, c3) = (b(c[1]), b(c[2] * 2.0), b(c[3]));
            let three = _mm256_set1_ps(3.0);
            let body = out.len() / 2 * 2;
            for i in (0..body).step_by(2) {
                let t = _mm256_set_m128(_mm_set1_ps(ts[i + 1]), _mm_set1_ps(ts[i]));
                let v = _mm256_add_ps(_mm256_mul_ps(c3, _mm256_mul_ps(three, t)), c2);
                let v = _mm256_add_ps(_mm256_mul_ps(v, t), c1);
                if NT {
                    _mm256_stream_ps(out.as_mut_ptr().add(i) as *mut f32, v);
                } else {
                    _mm256_storeu_ps(out.as_mut_ptr().add(i) as *mut f32, v);
                }
            }
            scalar_velocities::<NT>(c, &ts[body..], &mut out[body..]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Sampling;
    use crate::{workload, CardinalEnds, Curve, Points};

    /// Every vector width must give the scalar path's bits, at any alignment.
    #[test]
    fn simd_kernels_match_the_scalar_mirror_bit_for_bit() {
        let c = [Vec4::new(1.0, -2.0, 3.0, 0.5), Vec4::new(0.3, 0.7, -1.1, 2.0), Vec4::new(-4.0, 1.5, 0.25, 1.0), Vec4::new(2.5, -0.5, 0.125, -3.0)];
        let origin = Vec4::new(1e6, -3.0, 7.5, 0.0);
        let ts: Vec<f32> = (0..37).map(|j| param(j, 29)).collect();
        for skip in 0..4 {
            let mut want = vec![Vec4::ZERO; 40];
            let mut got = vec![Vec4::ZERO; 40];
            simd::scalar_positions::<true>(&c, origin, &ts[skip..], &mut want[skip..skip + 37 - skip]);
            simd::Kernel::detect().positions::<true>(&c, origin, &ts[skip..], &mut got[skip..skip + 37 - skip]);
            fence();
            assert_eq!(want.iter().map(|v| v.to_array().map(f32::to_bits)).collect::<Vec<_>>(), got.iter().map(|v| v.to_array().map(f32::to_bits)).collect::<Vec<_>>());
            // Through the cache, where the vectors start at any address.
            simd::scalar_positions::<false>(&c, origin, &ts[skip..], &mut want[skip..skip + 37 - skip]);
            simd::Kernel::detect().positions::<false>(&c, origin, &ts[skip..], &mut got[skip..skip + 37 - skip]);
            assert_eq!(want, got);
            simd::scalar_velocities::<false>(&c, &ts[skip..], &mut want[skip..skip + 37 - skip]);
            simd::Kernel::detect().velocities::<false>(&c, &ts[skip..], &mut got[skip..skip + 37 - skip]);
            fence();
            assert_eq!(want, got);
        }
    }

    #[test]
    fn row_groups_match_the_scalar_mirror_bit_for_bit() {
        let curves = workload::hair(9, 6);
        let table = SegmentTable::new(&curves, Sampling::uniform(5).unwrap()).unwrap();
        let basis = &table.bases[table.segments[0].basis as usize];
        let ts: Vec<f32> = (0..6).map(|j| param(j, 5)).collect();
        for start in 0..table.segments.len() - 4 {
            let rows = &table.segments[start..start + 4];
            let n: usize = rows.iter().map(|r| r.count as usize).sum();
            let (mut a, mut b) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
            let (mut va, mut vb) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
            simd::scalar_row_group_from(rows, basis, &ts, &mut a, Some(&mut va), 0);
            simd::Kernel::detect().row_group(rows, basis, &ts, &mut b, Some(&mut vb));
            let bits = |v: &[Vec4]| v.iter().map(|x| x.to_array().map(f32::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "rows {start}..");
            assert_eq!(bits(&va), bits(&vb), "rows {start}..");
        }
    }

    #[test]
    fn evaluate_at_matches_the_f64_curve_and_checks_parameters() {
        let c = workload::dense(50);
        let us: Vec<f64> = (0..=5000).map(|i| i as f64 / 100.0).collect();
        let mut pos = vec![Vec4::ZERO; us.len()];
        let mut vel = vec![Vec4::ZERO; us.len()];
        evaluate_at(&c, &us, &mut pos, Some(&mut vel)).unwrap();
        for (k, &u) in us.iter().enumerate() {
            let (i, _) = c.locate(u).unwrap();
            let tol = 32.0 / (1u64 << 24) as f64 * c.segments()[i].scale();
            assert!((pos[k].as_dvec4() - c.position(u).unwrap()).abs().max_element() <= tol, "u = {u}");
        }
        assert!(evaluate_at(&c, &[f64::NAN], &mut pos[..1], None).is_err());
        assert!(evaluate_at(&c, &[51.0], &mut pos[..1], None).is_err());
    }

    #[test]
    fn packed_output_holds_the_vec4_components() {
        let curves = workload::hair(3, 5);
        let table = SegmentTable::new(&curves, Sampling::uniform(7).unwrap()).unwrap();
        let mut v4 = vec![Vec4::ZERO; table.samples];
        evaluate(&table, &mut v4, None).unwrap();
        let mut packed = vec![0.0; table.samples * 3];
        evaluate_packed(&table, 3, &mut packed, None).unwrap();
        for (k, v) in v4.iter().enumerate() {
            assert_eq!(&packed[3 * k..3 * k + 3], &v.to_array()[..3]);
        }
        assert!(evaluate_packed(&table, 5, &mut packed, None).is_err());
    }

    #[test]
    fn cpu_evaluator_matches_the_f64_segments() {
        let curves = workload::hair(20, 7);
        let mut all = curves.clone();
        all.push(Curve::cardinal(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap(), 0.3, CardinalEnds::Closed).unwrap());
        // Long rows (streamed directly) and short rows (through the scratch buffer).
        for spp in [2000, 5, 600] {
            let sampling = Sampling::uniform(spp).unwrap();
            let table = SegmentTable::new(&all, sampling).unwrap();
            let mut pos = vec![Vec4::ZERO; table.samples];
            let mut vel = vec![Vec4::ZERO; table.samples];
            evaluate(&table, &mut pos, Some(&mut vel)).unwrap();
            let mut k = 0;
            for c in &all {
                for (i, t) in sampling.params(c.segment_count()) {
                    let seg = &c.segments()[i];
                    let tol = 32.0 / (1u64 << 24) as f64;
                    assert!((pos[k].as_dvec4() - seg.position(t)).abs().max_element() <= tol * seg.scale());
                    assert!((vel[k].as_dvec4() - seg.velocity(t)).abs().max_element() <= tol * seg.velocity_scale());
                    k += 1;
                }
            }
            assert_eq!(k, table.samples);
        }
    }

    /// Every row of `table` evaluated alone (`evaluate_row_part`, which
    /// solves row by row), positions and derivatives: what the rows solved
    /// ahead must give.
    pub(super) fn rows_alone(table: &SegmentTable) -> Result<(Vec<Vec4>, Vec<Vec4>)> {
        let (mut pos, mut vel) = (vec![Vec4::ZERO; table.samples], vec![Vec4::ZERO; table.samples]);
        for (r, row) in table.segments.iter().enumerate() {
            let at = row.first_sample as usize..(row.first_sample + row.count) as usize;
            evaluate_row_part(table, r, 0..row.count, &mut pos[at.clone()], Some(&mut vel[at]))?;
        }
        Ok((pos, vel))
    }

    /// Arc-length rows solved together and served from `Params`'s cache
    /// give the bits of each row solved alone (`evaluate_row_part`, which
    /// solves row by row): the whole table, any range of rows (the cache
    /// starts anew, a range may begin within a group), through the cache
    /// or streamed, with rows short and long (past `AHEAD_SAMPLES`, and
    /// past `BLOCK`, solved in parts), and beside uniform and `At` rows.
    #[test]
    fn rows_solved_together_have_the_bits_of_rows_alone() {
        use crate::sampling::Plan;
        let curves = workload::hair(12, 9);
        let plans = [Plan::arc_length(8 * 8 + 1), Plan::arc_length(3 * 8), Plan::uniform(5), Plan::arc_length(8 * 1500), Plan::arc_length(8 * 20 + 1), Plan::at(vec![0.5, 1.25, 3.0]), Plan::spacing(0.05)].map(Result::unwrap);
        let table = SegmentTable::planned(curves.iter().zip(plans.iter().cycle())).unwrap();
        let bits = |v: &[Vec4]| v.iter().map(|x| x.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        let (alone, alone_vel) = rows_alone(&table).unwrap();
        let (mut pos, mut vel) = (vec![Vec4::ZERO; table.samples], vec![Vec4::ZERO; table.samples]);
        evaluate(&table, &mut pos, Some(&mut vel)).unwrap();
        assert_eq!(bits(&pos), bits(&alone));
        assert_eq!(bits(&vel), bits(&alone_vel));
        let n = table.segments.len();
        for (a, b) in [(0, n), (1, n), (3, 17), (5, 6), (9, n - 2), (n - 1, n)] {
            let at = table.segments[a].first_sample as usize..table.segments.get(b).map_or(table.samples, |s| s.first_sample as usize);
            for streaming in [false, true] {
                let mut pos = vec![Vec4::ZERO; at.len()];
                evaluate_rows(&table, a..b, &mut pos, None, streaming).unwrap();
                assert_eq!(bits(&pos), bits(&alone[at.clone()]), "rows {a}..{b}, streaming {streaming}");
            }
        }
    }
}

/// Edited tables (from a review): the rows solved ahead of their turn
/// (`Params::arc_rows`) give the samples of each row evaluated alone, on
/// tables whose plans, panels, bases, counts and geometry were changed.
#[cfg(test)]
mod edited_tables {
    use super::*;
    use crate::table::RowPlan;
    fn rng(seed: u64) -> impl FnMut() -> u64 {
        let mut x = seed;
        move || { x ^= x << 13; x ^= x >> 7; x ^= x << 17; x }
    }
    #[test]
    fn rows_solved_ahead_match_rows_alone_on_edited_tables() {
        use crate::sampling::Plan;
        let curves = crate::workload::hair(10, 9);
        let plans = [Plan::arc_length(8 * 8 + 1), Plan::arc_length(3 * 8), Plan::uniform(5), Plan::arc_length(8 * 20 + 1), Plan::at(vec![0.5, 1.25, 3.0]), Plan::spacing(0.05)].map(Result::unwrap);
        let base = SegmentTable::planned(curves.iter().zip(plans.iter().cycle())).unwrap();
        let mut r = rng(0x5eed_1234_abcd);
        let canon = |v: &[Vec4]| v.iter().map(|x| x.to_array().map(|f| if f.is_nan() { u32::MAX } else { f.to_bits() })).collect::<Vec<_>>();
        let mut compared = 0;
        for case in 0..300 {
            let mut t = base.clone();
            let n = t.segments.len();
            for _ in 0..(1 + case % 8) {
                let i = (r() as usize) % n;
                match r() % 9 {
                    0 => t.plans[i].a = [f64::NAN, -1.0, 1e30, 0.3][(r() % 4) as usize],
                    1 => t.plans[i].b = [f64::NAN, 0.0, -0.01, 1e30][(r() % 4) as usize],
                    2 => { let j = (r() as usize) % n; t.plans[i].first_panel = t.plans[j].first_panel; t.plans[i].panels = t.plans[j].panels; t.plans[i].kind = RowPlan::ARC; }
                    3 => { let p = t.panels.len() as u32; let f = (r() as u32) % (p + 1); t.plans[i].first_panel = f; t.plans[i].panels = (r() as u32) % (p - f + 1); }
                    4 => t.segments[i].basis = (r() as u32) % t.bases.len() as u32,
                    5 => { let k = (r() as usize) % t.panels.len(); t.panels[k] = [[f32::NAN, f32::INFINITY, -1.0, 0.5][(r() % 4) as usize], [f32::NAN, f32::INFINITY, -1.0, 0.5][(r() % 4) as usize]]; }
                    6 => t.segments[i].count = [0, 1, 9, 127, 128, 129, 300][(r() % 7) as usize],
                    7 => { t.segments[i].geometry[(r() % 4) as usize][(r() % 4) as usize] = [f32::NAN, 1e30, -0.0, 3.0][(r() % 4) as usize]; }
                    _ => t.plans[i].kind = [RowPlan::UNIFORM, RowPlan::AT, RowPlan::ARC][(r() % 3) as usize],
                }
            }
            // Make the samples consistent again.
            let mut k = 0u32;
            for s in t.segments.iter_mut() { s.first_sample = k; k += s.count; }
            t.samples = k as usize;
            let Ok((alone, alone_vel)) = super::tests::rows_alone(&t) else { continue };
            let (mut pos, mut vel) = (vec![Vec4::ZERO; t.samples], vec![Vec4::ZERO; t.samples]);
            if evaluate(&t, &mut pos, Some(&mut vel)).is_err() { continue; }
            assert_eq!(canon(&pos), canon(&alone), "case {case}");
            assert_eq!(canon(&vel), canon(&alone_vel), "case {case}");
            for (a, b) in [(0, n), (1, n), (3, 17), (n / 2, n), (n - 1, n)] {
                let at = t.segments[a].first_sample as usize..t.segments.get(b).map_or(t.samples, |s| s.first_sample as usize);
                for streaming in [false, true] {
                    let mut p = vec![Vec4::ZERO; at.len()];
                    let mut v = vec![Vec4::ZERO; at.len()];
                    evaluate_rows(&t, a..b, &mut p, Some(&mut v), streaming).unwrap();
                    assert_eq!(canon(&p), canon(&alone[at.clone()]), "case {case} rows {a}..{b} {streaming}");
                    assert_eq!(canon(&v), canon(&alone_vel[at.clone()]), "case {case} rows {a}..{b} {streaming}");
                }
            }
            compared += 1;
        }
        assert!(compared > 50, "{compared}");
    }
}
