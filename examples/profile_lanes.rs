//! Profiling harness for the frames' vector lanes alone: 64 strands of the
//! hair workload (32 points, 8 samples per segment), evaluated once, then
//! framed eight strands at a time, then sixteen (the batch's lanes with
//! AVX-512), 3000 times each in cache, on one thread. The
//! best repetition is the steadiest measure of the lanes on a shared
//! machine (the batch's figures move by a tenth from run to run); it
//! prints a checksum of the frames, so that two builds that should give
//! the same bits can be compared.
//!
//! Run: `cargo run --release --example profile_lanes`, pinned to a core
//! (`taskset -c 1`) and alternating with the build compared against.

use std::time::Instant;

use glam::{Vec3, Vec4};
use splajn::frames::{rotation_minimizing_lanes, split_lanes, Frame, LANES, WIDE_LANES};
use splajn::table::SegmentTable;
use splajn::{cpu, workload, Sampling};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let curves = workload::hair(64, 32);
    let table = SegmentTable::new(&curves, Sampling::uniform(8)?)?;
    let n = table.samples;
    let (mut pos, mut vel) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
    cpu::evaluate(&table, &mut pos, Some(&mut vel))?;
    let len = table.curves[0].samples;
    framed::<LANES>(&pos, &vel, len);
    framed::<WIDE_LANES>(&pos, &vel, len);
    Ok(())
}

/// The 64 strands framed `L` at a time, best of 3000.
fn framed<const L: usize>(pos: &[Vec4], vel: &[Vec4], len: usize) {
    let n = pos.len();
    let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
    let mut frames = vec![zero; n];
    let group = L * len;
    let mut best = f64::INFINITY;
    for _ in 0..3000 {
        let t = Instant::now();
        for ((f, p), d) in frames.chunks_mut(group).zip(pos.chunks(group)).zip(vel.chunks(group)) {
            rotation_minimizing_lanes::<L>(std::array::from_fn(|k| &p[k * len..(k + 1) * len]), std::array::from_fn(|k| &d[k * len..(k + 1) * len]), [None; L], split_lanes(f, len));
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let bits = frames.iter().flat_map(|f| [f.tangent, f.normal, f.binormal]).flat_map(|v| v.to_array()).fold(0u64, |h, x| (h ^ u64::from(x.to_bits())).wrapping_mul(0x100_0000_01b3));
    println!("{L} lanes: {n} frames, best {:.3} ns a frame, checksum {bits:016x}", best * 1e9 / n as f64);
}
