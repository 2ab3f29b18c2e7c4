//! Profiling harness for the batch path: the hair workload (a generated
//! groom of 100k strands × 32 points, Catmull–Rom, 8 samples per segment)
//! from flat points to samples in a reused buffer, repeated; then one
//! global natural spline through 10⁶ points.
//!
//! Run: `cargo run --release --example profile_batch [REPEATS [hair|frames|global|arc|adaptive]]`, or under
//! `perf record` to see where the time goes.

use std::time::Instant;

use splajn::batch::{Batch, FlatCurves, Spec, Specs};
use splajn::table::SegmentTable;
use splajn::{cpu, workload, CardinalEnds, Curve, Plan, Points, Sampling, Spline};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args().nth(1).map_or(Ok(20), |s| s.parse())?;
    let only = std::env::args().nth(2);
    let run = |name: &str| only.as_deref().is_none_or(|o| o == name);
    if run("hair") {
        hair(repeats)?;
    }
    if run("frames") {
        frames(repeats)?;
    }
    if run("global") {
        global(repeats)?;
    }
    if run("arc") {
        arc(repeats)?;
    }
    if run("adaptive") {
        adaptive(repeats)?;
    }
    Ok(())
}

fn hair(repeats: usize) -> Result<(), Box<dyn std::error::Error>> {
    let groom = workload::groom(100_000, 32);
    let spec = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::uniform(8)?, normal: None };
    let source = FlatCurves::new(bytemuck::cast_slice::<_, f32>(&groom.points), 3, &groom.strand_points, Specs::One(&spec))?;
    let batch = Batch::new(&source)?;
    let (samples, best) = best_of(&batch, repeats)?;
    println!("hair: {} samples, best {:.1} ms, {:.3} G samples/s", samples, best * 1e3, samples as f64 / best / 1e9);
    // The evaluation of a ready table alone, as `splajn bench` measures it,
    // interleaved with the batch so that both see the same machine.
    let curves: Vec<Curve> = groom.strands().map(|s| Curve::catmull_rom(&Points::new(s).expect("finite"), CardinalEnds::Duplicate)).collect::<Result<_, _>>()?;
    let table = SegmentTable::new(&curves, Sampling::uniform(8)?)?;
    let mut out = vec![glam::Vec4::ZERO; samples];
    let (mut eval, mut batch_best) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        let t = Instant::now();
        cpu::evaluate(&table, &mut out, None)?;
        eval = eval.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        batch.evaluate(&mut out, None)?;
        batch_best = batch_best.min(t.elapsed().as_secs_f64());
    }
    println!("hair: evaluation alone best {:.1} ms; batch / evaluation alone (rates) {:.3}", eval * 1e3, eval / batch_best);
    Ok(())
}

/// The hair workload with every sample's rotation-minimising frame
/// (`Batch::evaluate_frames`), against positions alone, alternating.
fn frames(repeats: usize) -> Result<(), Box<dyn std::error::Error>> {
    let groom = workload::groom(100_000, 32);
    let spec = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::uniform(8)?, normal: None };
    let source = FlatCurves::new(bytemuck::cast_slice::<_, f32>(&groom.points), 3, &groom.strand_points, Specs::One(&spec))?;
    let batch = Batch::new(&source)?;
    let samples = batch.layout().samples as usize;
    let mut out = vec![glam::Vec4::ZERO; samples];
    let zero = splajn::frames::Frame { tangent: glam::Vec3::ZERO, normal: glam::Vec3::ZERO, binormal: glam::Vec3::ZERO };
    let mut frames = vec![zero; samples];
    let (mut positions, mut with_frames) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        let t = Instant::now();
        batch.evaluate(&mut out, None)?;
        positions = positions.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        batch.evaluate_frames(&mut out, &mut frames)?;
        with_frames = with_frames.min(t.elapsed().as_secs_f64());
    }
    println!("frames: positions best {:.1} ms, with frames {:.1} ms; with frames / positions (rates) {:.3}", positions * 1e3, with_frames * 1e3, positions / with_frames);
    Ok(())
}

/// The hair workload by arc length: 249 samples per strand (as many as
/// 8 per segment).
fn arc(repeats: usize) -> Result<(), Box<dyn std::error::Error>> {
    let groom = workload::groom(100_000, 32);
    let spec = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::arc_length(31 * 8 + 1)?, normal: None };
    let source = FlatCurves::new(bytemuck::cast_slice::<_, f32>(&groom.points), 3, &groom.strand_points, Specs::One(&spec))?;
    let batch = Batch::new(&source)?;
    let (samples, best) = best_of(&batch, repeats)?;
    println!("arc: {} samples, best {:.1} ms, {:.3} G samples/s", samples, best * 1e3, samples as f64 / best / 1e9);
    // `splajn bench`'s ratio: against the uniform batch of the same
    // strands and samples, the two alternating.
    let uniform = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::uniform(8)?, normal: None };
    let source = FlatCurves::new(bytemuck::cast_slice::<_, f32>(&groom.points), 3, &groom.strand_points, Specs::One(&uniform))?;
    let uniform = Batch::new(&source)?;
    let mut out = vec![glam::Vec4::ZERO; samples];
    let (mut u, mut a) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        let t = Instant::now();
        uniform.evaluate(&mut out, None)?;
        u = u.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        batch.evaluate(&mut out, None)?;
        a = a.min(t.elapsed().as_secs_f64());
    }
    println!("arc: uniform batch best {:.1} ms, arc length {:.1} ms; arc length / uniform (rates) {:.3}", u * 1e3, a * 1e3, u / a);
    Ok(())
}

/// The hair workload with adaptive counts (a chord error of 1.3·10⁻⁴, what
/// 8 samples per segment guarantee on its worst segment).
fn adaptive(repeats: usize) -> Result<(), Box<dyn std::error::Error>> {
    let groom = workload::groom(100_000, 32);
    let spec = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::tolerance(1.3e-4, 256)?, normal: None };
    let source = FlatCurves::new(bytemuck::cast_slice::<_, f32>(&groom.points), 3, &groom.strand_points, Specs::One(&spec))?;
    let batch = Batch::new(&source)?;
    let (samples, best) = best_of(&batch, repeats)?;
    println!("adaptive: {} samples, best {:.1} ms, {:.3} G samples/s", samples, best * 1e3, samples as f64 / best / 1e9);
    Ok(())
}

/// One global natural spline through 10⁶ points.
fn global(repeats: usize) -> Result<(), Box<dyn std::error::Error>> {
    let walk: Vec<f64> = workload::walk(1_000_000, 9).iter().flat_map(|p| p.to_array()[..3].to_vec()).collect();
    let spec = Spec { spline: Spline::Global(splajn::GlobalEnds::NATURAL), sampling: Plan::uniform(8)?, normal: None };
    let source = FlatCurves::new(&walk, 3, &[1_000_000], Specs::One(&spec))?;
    let batch = Batch::new(&source)?;
    let (samples, best) = best_of(&batch, repeats)?;
    println!("global: {} samples, best {:.1} ms, {:.3} G samples/s", samples, best * 1e3, samples as f64 / best / 1e9);
    Ok(())
}

/// The best time of `repeats` evaluations of `batch` into one reused buffer.
fn best_of(batch: &Batch<'_>, repeats: usize) -> Result<(usize, f64), splajn::SplineError> {
    let mut out = vec![glam::Vec4::ZERO; batch.layout().samples as usize];
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        batch.evaluate(&mut out, None)?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok((out.len(), best))
}
