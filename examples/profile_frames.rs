//! Profiling harness for frames: the hair workload's samples and
//! derivatives once, then their rotation-minimising frames eight strands
//! at a time, repeated, beside the evaluation alone.
//!
//! Run: `cargo run --release --example profile_frames [REPEATS]`, or under `perf record`.

use std::time::Instant;

use glam::{Vec3, Vec4};
use rayon::prelude::*;
use splajn::frames::{rotation_minimizing_runs, Frame, LANES};
use splajn::table::SegmentTable;
use splajn::{cpu, workload, Sampling};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args().nth(1).map_or(Ok(10), |s| s.parse())?;
    let curves = workload::hair(100_000, 32);
    let table = SegmentTable::new(&curves, Sampling::uniform(8)?)?;
    let n = table.samples;
    let (mut pos, mut vel) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
    let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
    let mut frames = vec![zero; n];
    let len = table.curves[0].samples;
    let group = LANES * len;
    let best = |f: &mut dyn FnMut()| (0..repeats).map(|_| { let t = Instant::now(); f(); t.elapsed().as_secs_f64() }).fold(f64::INFINITY, f64::min);
    let e = best(&mut || cpu::evaluate(&table, &mut pos, Some(&mut vel)).unwrap());
    let f = best(&mut || frames.par_chunks_mut(group).zip(pos.par_chunks(group)).zip(vel.par_chunks(group)).for_each(|((f, p), v)| rotation_minimizing_runs(p, v, len, f)));
    println!("{n} samples: evaluation with derivatives {:.1} ms, frames {:.1} ms ({:.0} M frames/s)", e * 1e3, f * 1e3, n as f64 / f / 1e6);
    Ok(())
}
