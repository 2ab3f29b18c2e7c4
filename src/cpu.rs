//! The CPU evaluator of the segment table: multi-threaded (rayon), f32, and
//! written to read like `shaders/eval.wgsl`, of which it is the mirror:
//! `M · G` once per segment, then Horner per sample.
//!
//! It is the fallback where no GPU exists. Positions go to a caller-supplied
//! `&mut [Vec4]` (16-byte aligned, so the stores can bypass the cache on
//! x86-64: the output is written once and not read back soon).

use glam::Vec4;
use rayon::prelude::*;

use crate::error::{Result, SplineError};
use crate::table::{GpuBasis, GpuSegment, SegmentTable};

/// Samples per parallel task: large enough to hide the scheduling cost.
const TASK_SAMPLES: usize = 1 << 15;

/// `M · G` of one row: the coefficients of `1, t, t², t³`, relative to the origin.
#[inline(always)]
pub fn coefficients(seg: &GpuSegment, basis: &GpuBasis) -> [Vec4; 4] {
    let g = seg.geometry.map(Vec4::from_array);
    let m = &basis.rows;
    std::array::from_fn(|r| g[0] * m[r][0] + g[1] * m[r][1] + g[2] * m[r][2] + g[3] * m[r][3])
}

/// The local parameter of sample `j` of a row, as the shader computes it.
#[inline(always)]
pub fn param(j: u32, divisor: u32) -> f32 {
    j as f32 / divisor as f32
}

#[inline(always)]
fn position(c: &[Vec4; 4], origin: Vec4, t: f32) -> Vec4 {
    ((c[3] * t + c[2]) * t + c[1]) * t + c[0] + origin
}

#[inline(always)]
fn velocity(c: &[Vec4; 4], t: f32) -> Vec4 {
    (c[3] * (3.0 * t) + c[2] * 2.0) * t + c[1]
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

fn fence() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a store fence has no preconditions.
    unsafe {
        std::arch::x86_64::_mm_sfence();
    }
}

/// Evaluates every sample of `table` into `positions` and, if given,
/// first derivatives into `velocities` (in `t`). Uses the current rayon
/// pool: run it inside `ThreadPool::install` to choose the thread count.
pub fn evaluate(table: &SegmentTable, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> Result<()> {
    check_len(table.samples, positions.len())?;
    if let Some(v) = &velocities {
        check_len(table.samples, v.len())?;
    }
    let tasks = split_tasks(&table.segments);
    let mut vel_rest = velocities;
    let mut pos_rest = positions;
    let mut jobs = Vec::with_capacity(tasks.len());
    for range in tasks {
        let segs = &table.segments[range];
        let n = segs.iter().map(|s| s.count as usize).sum::<usize>();
        let (p, rest) = std::mem::take(&mut pos_rest).split_at_mut(n);
        pos_rest = rest;
        let v = vel_rest.take().map(|v| {
            let (a, b) = v.split_at_mut(n);
            vel_rest = Some(b);
            a
        });
        jobs.push((segs, p, v));
    }
    jobs.into_par_iter().for_each(|(segs, p, v)| {
        eval_segments(segs, &table.bases, p, v);
        fence();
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

fn check_len(expected: usize, given: usize) -> Result<()> {
    if expected != given {
        return Err(SplineError::OutputLength { expected, given });
    }
    Ok(())
}

/// Groups consecutive rows into tasks of about [`TASK_SAMPLES`] samples.
fn split_tasks(segs: &[GpuSegment]) -> Vec<std::ops::Range<usize>> {
    let mut tasks = Vec::new();
    let (mut start, mut acc) = (0, 0usize);
    for (i, s) in segs.iter().enumerate() {
        acc += s.count as usize;
        if acc >= TASK_SAMPLES {
            tasks.push(start..i + 1);
            start = i + 1;
            acc = 0;
        }
    }
    if start < segs.len() {
        tasks.push(start..segs.len());
    }
    tasks
}

fn eval_segments(segs: &[GpuSegment], bases: &[GpuBasis], pos: &mut [Vec4], mut vel: Option<&mut [Vec4]>) {
    let mut k = 0;
    for seg in segs {
        let c = coefficients(seg, &bases[seg.basis as usize]);
        let origin = Vec4::from_array(seg.origin);
        let n = seg.count as usize;
        for (j, out) in pos[k..k + n].iter_mut().enumerate() {
            store(out, position(&c, origin, param(j as u32, seg.divisor)));
        }
        if let Some(v) = vel.as_deref_mut() {
            for (j, out) in v[k..k + n].iter_mut().enumerate() {
                store(out, velocity(&c, param(j as u32, seg.divisor)));
            }
        }
        k += n;
    }
}
