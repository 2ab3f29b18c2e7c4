//! `splajn bench`: the benchmark issue's workloads, measured side by side
//! in one run, with every figure also given as a ratio to a reference
//! measured in the same run (the machine's streaming-write ceiling, the
//! peers). Times are the best of several repetitions.

use std::fmt::Write as _;
use std::time::Instant;

use clap::Args;
use glam::Vec4;
use serde::Serialize;
use splajn::gpu::{GpuContext, GpuOptions};
use splajn::table::SegmentTable;
use splajn::tangents::global::{global_tangents, global_tangents_into};
use splajn::{cpu, workload, Curve, GlobalEnds, Points, Sampling};

use crate::Failure;

#[derive(Args)]
pub struct BenchArgs {
    /// A short run (smaller workloads, fewer repetitions).
    #[arg(long)]
    pub quick: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Skip the SciPy comparison even when python3 with SciPy is present.
    #[arg(long)]
    pub no_scipy: bool,
}

/// One measurement.
#[derive(Serialize, Clone)]
struct Row {
    workload: String,
    path: String,
    /// Samples (or points, for solves) processed per run.
    items: u64,
    /// Best time of the repetitions, seconds.
    seconds: f64,
    /// Items per second.
    rate: f64,
}

/// A target of the benchmark issue, as measured.
#[derive(Serialize)]
struct Ratio {
    what: String,
    ratio: f64,
    /// `None` for a ratio measured for information, with no target (it
    /// read as a target of 0, always met).
    target: Option<f64>,
    met: Option<bool>,
}

#[derive(Serialize)]
struct Report {
    machine: String,
    threads: usize,
    gpu: Option<String>,
    rows: Vec<Row>,
    ratios: Vec<Ratio>,
    /// Peak resident memory of each command run, MiB.
    peak_mib: Vec<(String, f64)>,
    /// Bytes the GPU path moves per sample: (workload, uploaded, read back).
    gpu_bytes_per_sample: Vec<(String, f64, f64)>,
}

fn best(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The best times of `f` and of `g`, `reps` runs each after one warm-up,
/// alternating: the two sides of a ratio see the same moments of a shared,
/// noisy machine.
fn best_pair(reps: usize, mut f: impl FnMut(), mut g: impl FnMut()) -> (f64, f64) {
    let [a, b] = best_each(reps, [&mut f, &mut g]);
    (a, b)
}

/// [`best_pair`] of any number of sides, each run in turn.
fn best_each<const N: usize>(reps: usize, mut fs: [&mut dyn FnMut(); N]) -> [f64; N] {
    for f in &mut fs {
        f();
    }
    let mut best = [f64::INFINITY; N];
    for _ in 0..reps {
        for (f, b) in fs.iter_mut().zip(&mut best) {
            let t = Instant::now();
            f();
            *b = b.min(t.elapsed().as_secs_f64());
        }
    }
    best
}

struct Bench {
    reps: usize,
    rows: Vec<Row>,
    peaks: Vec<(String, f64)>,
    gpu_bytes: Vec<(String, f64, f64)>,
    one: rayon::ThreadPool,
    gpu: Option<GpuContext>,
}

impl Bench {
    fn add(&mut self, workload: &str, path: &str, items: u64, seconds: f64) {
        self.rows.push(Row { workload: workload.into(), path: path.into(), items, seconds, rate: items as f64 / seconds });
    }

    fn rate(&self, workload: &str, path: &str) -> Option<f64> {
        self.rows.iter().find(|r| r.workload == workload && r.path == path).map(|r| r.rate)
    }

    /// Every evaluation path on one batch; `peers` adds bevy_math and splines.
    fn evaluation(&mut self, name: &str, curves: &[Curve], sampling: Sampling, peers: bool) -> Result<(), Failure> {
        let table = SegmentTable::new(curves, sampling)?;
        let n = table.samples;
        let mut out = vec![Vec4::ZERO; n];
        let reps = self.reps;
        // Each ceiling alternates with the evaluation it is compared with,
        // into the same buffer.
        let shared = std::sync::Mutex::new(std::mem::take(&mut out));
        let buffer = || shared.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let fill = || cpu::stream_fill(&mut buffer(), Vec4::ONE);
        let eval = || cpu::evaluate(&table, &mut buffer(), None).expect("sized");
        let (t_fill, t_eval) = best_pair(reps, fill, eval);
        let (t_fill_1, t_eval_1) = self.one.install(|| best_pair(reps, fill, eval));
        let mut out = shared.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        self.add(name, "ceiling (stream write, all threads)", n as u64, t_fill);
        self.add(name, "ceiling (stream write, 1 thread)", n as u64, t_fill_1);
        self.add(name, "cpu (all threads)", n as u64, t_eval);
        self.add(name, "cpu (1 thread)", n as u64, t_eval_1);
        if let Some(mut gpu) = self.gpu.take() {
            let mut err = None;
            let buffer = gpu.device().create_buffer(&wgpu::BufferDescriptor {
                label: Some("splajn bench output"),
                size: (n * 16) as u64,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
            // End to end and the kernel alone (the output left on the GPU)
            // alternate: the target is their ratio.
            let (mut t_e2e, mut t_kernel, mut kernel) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
            for rep in 0..=reps {
                let t = Instant::now();
                if let Err(e) = gpu.evaluate(&table, &mut out, None) {
                    err = Some(e);
                }
                let e2e = t.elapsed().as_secs_f64();
                let t = Instant::now();
                if let Err(e) = gpu.evaluate_to_buffers(&table, &buffer, None) {
                    err = Some(e);
                }
                let alone = t.elapsed().as_secs_f64();
                // The first round warms up, as `best` does.
                if rep > 0 {
                    (t_e2e, t_kernel) = (t_e2e.min(e2e), t_kernel.min(alone));
                    kernel = kernel.min(gpu.last_kernel_seconds().unwrap_or(f64::INFINITY));
                }
            }
            if let Some(e) = err {
                self.gpu = Some(gpu);
                return Err(Failure(format!("gpu: {e}")));
            }
            self.add(name, "gpu end to end (readback)", n as u64, t_e2e);
            // The rows (compact where they can be) and bases go up, the vec4
            // positions come back.
            let up = gpu.last_upload_bytes();
            self.gpu_bytes.push((format!("{name}, vec4"), up as f64 / n as f64, 16.0));
            // Packed by the shader, as host formats want them: xyz.
            let mut packed = vec![0.0f32; n * 3];
            let t = best(reps, || {
                if let Err(e) = gpu.evaluate_packed(&table, 3, &mut packed, None) {
                    err = Some(e);
                }
            });
            if let Some(e) = err {
                self.gpu = Some(gpu);
                return Err(Failure(format!("gpu: {e}")));
            }
            self.add(name, "gpu end to end (packed xyz readback)", n as u64, t);
            self.gpu_bytes.push((format!("{name}, packed xyz"), gpu.last_upload_bytes() as f64 / n as f64, 12.0));
            let fill = splajn::gpu::ceiling::FillKernel::new(&gpu);
            let mut fill_err = None;
            let t = best(reps, || {
                if let Err(e) = fill.run(&gpu, &buffer, n) {
                    fill_err = Some(e);
                }
            });
            if fill_err.is_none() {
                self.add(name, "gpu ceiling (fill kernel, same mapping)", n as u64, t);
            }
            self.add(name, "gpu kernel (output stays on GPU)", n as u64, t_kernel);
            if kernel.is_finite() {
                self.add(name, "gpu dispatches alone (timestamp queries)", n as u64, kernel);
            }
            self.gpu = Some(gpu);
        }
        if peers {
            peers::run(self, name, curves, sampling, &mut out);
        }
        Ok(())
    }
}

#[cfg(feature = "peers")]
mod peers {
    use bevy_math::cubic_splines::{CubicCardinalSpline, CubicGenerator};
    use bevy_math::Vec3;
    use glam::Vec4;
    use splajn::{Curve, Sampling};

    use super::{best, Bench};

    /// The same curves in bevy_math (its fastest sampling: a loop over the
    /// segments calling `position`) and in `splines` (`sample`), one thread.
    pub fn run(b: &mut Bench, name: &str, curves: &[Curve], sampling: Sampling, out: &mut [Vec4]) {
        let n = sampling.per_segment() as usize;
        let bevy: Vec<_> = curves
            .iter()
            .map(|c| CubicCardinalSpline::new_catmull_rom(splajn::workload::interpolated_points(c)).to_curve().expect("enough points"))
            .collect();
        let bevy_samples: usize = bevy.iter().map(|c| c.segments().len() * n).sum();
        let mut out3 = vec![Vec3::ZERO; bevy_samples.max(out.len())];
        let mut count = 0;
        let t = b.one.install(|| {
            best(b.reps, || {
                let mut k = 0;
                for curve in &bevy {
                    for seg in curve.segments() {
                        for j in 0..n {
                            out3[k] = seg.position(j as f32 / n as f32);
                            k += 1;
                        }
                    }
                }
                count = k;
            })
        });
        b.add(name, "bevy_math 0.16 (1 thread, segment loop)", count as u64, t);
        // `splines` is about 50× slower: sample at most a million points.
        let keys: Vec<_> = splajn::workload::interpolated_points(&curves[0])
            .into_iter()
            .enumerate()
            .map(|(i, p)| splines::Key::new(i as f32, p, splines::Interpolation::CatmullRom))
            .collect();
        let spline = splines::Spline::from_vec(keys);
        let segs = curves[0].segment_count().saturating_sub(3).max(1);
        let total = (segs * n).min(1 << 20);
        let t = b.one.install(|| {
            best(b.reps.min(3), || {
                for (k, o) in out3[..total].iter_mut().enumerate() {
                    let u = 1.0 + (k as f32 / total as f32) * segs as f32;
                    *o = spline.sample(u).unwrap_or(Vec3::ZERO);
                }
            })
        });
        b.add(name, "splines 5 (1 thread, sample)", total as u64, t);
        std::hint::black_box(&out3);
    }
}

#[cfg(not(feature = "peers"))]
mod peers {
    use glam::Vec4;
    use splajn::{Curve, Sampling};

    use super::Bench;

    pub fn run(_: &mut Bench, _: &str, _: &[Curve], _: Sampling, _: &mut [Vec4]) {}
}

/// Runs `benches/scipy_peer.py` (built into the binary, so that it runs
/// from anywhere) if python3 with SciPy is there; says on stderr why not.
fn scipy(sizes: &[usize], samples: usize) -> Option<serde_json::Value> {
    use std::io::Write;
    const SCRIPT: &str = include_str!("../../benches/scipy_peer.py");
    let sizes: Vec<String> = sizes.iter().map(|s| s.to_string()).collect();
    let missing = |why: String| -> Option<serde_json::Value> {
        super::note(format_args!("bench: no SciPy rows: {why}"));
        None
    };
    let child = std::process::Command::new("python3").arg("-").arg("--samples").arg(samples.to_string()).args(&sizes).stdin(std::process::Stdio::piped()).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => return missing(format!("python3: {e}")),
    };
    if let Some(mut stdin) = child.stdin.take() {
        let _ = stdin.write_all(SCRIPT.as_bytes());
    }
    let out = match child.wait_with_output() {
        Ok(o) => o,
        Err(e) => return missing(format!("python3: {e}")),
    };
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return missing(err.lines().last().unwrap_or("python3 failed").to_string());
    }
    serde_json::from_slice(&out.stdout).or_else(|e| missing(format!("its output: {e}")).ok_or(())).ok()
}

pub fn run(a: BenchArgs) -> Result<(), Failure> {
    let reps = if a.quick { 2 } else { 5 };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let gpu = GpuContext::new(GpuOptions::default()).ok();
    let gpu_name = gpu.as_ref().map(|g| format!("{} ({:?})", g.adapter_info().name, g.adapter_info().device_type));
    let mut b = Bench { reps, rows: Vec::new(), peaks: Vec::new(), gpu_bytes: Vec::new(), one, gpu };
    let peers = cfg!(feature = "peers");
    if !peers && !a.json {
        super::note(format_args!("bench: built without the `peers` feature: no bevy_math/splines rows (cargo run --release --features peers -- bench)"));
    }

    // Tangent solve: the global C² spline, natural ends.
    let sizes: &[usize] = if a.quick { &[1_000, 100_000] } else { &[1_000, 10_000, 100_000, 1_000_000] };
    for &k in sizes {
        let p = Points::from_dvec4(3, workload::walk(k, 7))?;
        let t = best(reps, || {
            std::hint::black_box(global_tangents(&p, &GlobalEnds::NATURAL).expect("solvable"));
        });
        b.add(&format!("solve k={k}"), "splajn tangent solve (natural)", k as u64, t);
        let mut reused = Vec::new();
        let t = best(reps, || global_tangents_into(&p, &GlobalEnds::NATURAL, &mut reused).expect("solvable"));
        b.add(&format!("solve k={k}"), "splajn tangent solve into a reused buffer", k as u64, t);
        let t = best(reps, || {
            std::hint::black_box(Curve::global(&p, GlobalEnds::NATURAL).expect("solvable"));
        });
        b.add(&format!("solve k={k}"), "splajn tangents + segments (natural)", k as u64, t);
    }
    // Dense: 1000 segments.
    let dense = [workload::dense(1000)];
    let totals: &[usize] = if a.quick { &[1_000_000, 10_000_000] } else { &[10_000, 1_000_000, 10_000_000, 100_000_000] };
    for &total in totals {
        let s = Sampling::uniform((total / 1000).max(1) as u32)?;
        b.evaluation(&format!("dense {total}"), &dense, s, peers)?;
    }
    // Hair: strands × 24 points × 16 samples per segment.
    let strands = if a.quick { 10_000 } else { 100_000 };
    let hair = workload::hair(strands, 24);
    b.evaluation(&format!("hair {strands}x24x16"), &hair, Sampling::uniform(16)?, peers)?;
    // Latency: small jobs.
    for total in [100usize, 1_000, 10_000] {
        let s = Sampling::uniform((total / 10) as u32)?;
        let c = [workload::dense(10)];
        b.evaluation(&format!("latency {total}"), &c, s, false)?;
    }
    let e2e = end_to_end::run(&mut b, a.quick)?;
    let arc = plans::run(&mut b, a.quick)?;
    let frames = frames::run(&mut b, a.quick)?;
    let adaptive = adaptive::run(&mut b, a.quick)?;
    let scipy_json = if a.no_scipy { None } else { scipy(sizes, 1_000_000) };
    if let Some(v) = &scipy_json {
        for c in v["construction"].as_array().into_iter().flatten() {
            let k = c["points"].as_u64().unwrap_or(0);
            b.add(&format!("solve k={k}"), "scipy CubicSpline construction", k, c["seconds"].as_f64().unwrap_or(f64::NAN));
        }
        if let Some(e) = v.get("evaluation") {
            b.add("scipy eval", "scipy CubicSpline evaluation (3-D, f64)", e["samples"].as_u64().unwrap_or(0), e["seconds"].as_f64().unwrap_or(f64::NAN));
        }
    }

    // The targets, as ratios within this run.
    let mut ratios = Vec::new();
    let mut ratio = |what: String, num: Option<f64>, den: Option<f64>, target: f64| {
        if let (Some(n), Some(d)) = (num, den) {
            let r = n / d;
            let target = (target > 0.0).then_some(target);
            ratios.push(Ratio { what, ratio: r, target, met: target.map(|t| r >= t) });
        }
    };
    let big = format!("dense {}", totals.last().expect("sizes"));
    let hair_name = format!("hair {strands}x24x16");
    for w in [&big, &hair_name] {
        ratio(format!("{w}: cpu all threads / stream-write ceiling"), b.rate(w, "cpu (all threads)"), b.rate(w, "ceiling (stream write, all threads)"), 0.8);
        ratio(format!("{w}: cpu 1 thread / bevy_math 1 thread"), b.rate(w, "cpu (1 thread)"), b.rate(w, "bevy_math 0.16 (1 thread, segment loop)"), 3.0);
        let kernel = b.rate(w, "gpu dispatches alone (timestamp queries)").or(b.rate(w, "gpu kernel (output stays on GPU)"));
        ratio(format!("{w}: gpu kernel / cpu all threads"), kernel, b.rate(w, "cpu (all threads)"), 0.25);
        ratio(format!("{w}: gpu fill ceiling / cpu all threads"), b.rate(w, "gpu ceiling (fill kernel, same mapping)"), b.rate(w, "cpu (all threads)"), 0.0);
        ratio(format!("{w}: gpu kernel / gpu fill ceiling"), b.rate(w, "gpu kernel (output stays on GPU)"), b.rate(w, "gpu ceiling (fill kernel, same mapping)"), 0.0);
        ratio(format!("{w}: gpu end to end / cpu all threads"), b.rate(w, "gpu end to end (readback)"), b.rate(w, "cpu (all threads)"), 0.0);
    }
    for (what, num, den, target) in e2e.ratios(&b).into_iter().chain(plans::ratios(&b, &arc)).chain(frames::ratios(&b, &frames)).chain(adaptive.ratios(&b)) {
        ratio(what, num, den, target);
    }
    for w in [&big, &hair_name] {
        ratio(format!("{w}: gpu end to end / gpu dispatches alone"), b.rate(w, "gpu end to end (readback)"), b.rate(w, "gpu dispatches alone (timestamp queries)"), 0.85);
        ratio(format!("{w}: gpu end to end, packed xyz / gpu dispatches alone"), b.rate(w, "gpu end to end (packed xyz readback)"), b.rate(w, "gpu dispatches alone (timestamp queries)"), 0.0);
    }
    for &k in sizes {
        let w = format!("solve k={k}");
        ratio(format!("{w}: splajn tangent solve / scipy construction"), b.rate(&w, "splajn tangent solve (natural)"), b.rate(&w, "scipy CubicSpline construction"), 20.0);
        ratio(format!("{w}: splajn tangent solve into a reused buffer / scipy construction"), b.rate(&w, "splajn tangent solve into a reused buffer"), b.rate(&w, "scipy CubicSpline construction"), 0.0);
        ratio(format!("{w}: splajn tangents + segments / scipy construction"), b.rate(&w, "splajn tangents + segments (natural)"), b.rate(&w, "scipy CubicSpline construction"), 0.0);
    }
    let report = Report {
        machine: format!("{} cores, {}", std::thread::available_parallelism().map_or(1, |n| n.get()), std::env::consts::ARCH),
        threads: rayon::current_num_threads(),
        gpu: gpu_name,
        rows: b.rows,
        ratios,
        peak_mib: b.peaks,
        gpu_bytes_per_sample: b.gpu_bytes,
    };
    if a.json {
        return super::print(&format!("{}\n", serde_json::to_string_pretty(&report)?));
    }
    // Written at once, so a closed or broken stdout is an error, not a panic.
    let mut out = String::new();
    let _ = writeln!(out, "machine: {}, rayon threads: {}, gpu: {}", report.machine, report.threads, report.gpu.as_deref().unwrap_or("none"));
    let _ = writeln!(out, "{:<22} {:<42} {:>12} {:>11} {:>12}", "workload", "path", "items", "best s", "G items/s");
    for r in &report.rows {
        let _ = writeln!(out, "{:<22} {:<42} {:>12} {:>11.6} {:>12.4}", r.workload, r.path, r.items, r.seconds, r.rate / 1e9);
    }
    let _ = writeln!(out, "\npeak memory of the command runs:");
    for (what, mib) in &report.peak_mib {
        let _ = writeln!(out, "  {what:<64} {mib:>8.1} MiB");
    }
    let _ = writeln!(out, "\nbytes the GPU path moves per sample (uploaded, read back):");
    for (what, up, down) in &report.gpu_bytes_per_sample {
        let _ = writeln!(out, "  {what:<64} {up:>8.2} {down:>8.2}");
    }
    let _ = writeln!(out, "\nratios measured in this run (target):");
    for r in &report.ratios {
        let _ = match (r.target, r.met) {
            (Some(target), Some(met)) => writeln!(out, "  {:<64} {:>8.3} (≥ {target}){}", r.what, r.ratio, if met { "  met" } else { "  MISSED" }),
            _ => writeln!(out, "  {:<64} {:>8.3}", r.what, r.ratio),
        };
    }
    super::print(&out)
}

/// The whole job as a user runs it, beside the kernel alone: the library
/// from flat points to samples, and the command from a file to a file,
/// against the I/O ceiling measured in the same run.
mod end_to_end {
    use std::path::{Path, PathBuf};
    use std::time::Instant;

    use glam::Vec4;
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::table::SegmentTable;
    use splajn::tangents::global::global_tangents;
    use splajn::{cpu, workload, CardinalEnds, Curve, GlobalEnds, Points, Sampling, Spline};

    use super::{best, best_pair, Bench};
    use crate::Failure;

    /// The names of the rows the ratios compare.
    pub struct Names {
        hair: String,
        global: String,
        groom: String,
    }

    /// Points per strand and samples per segment of the hair workload.
    const POINTS: usize = 32;
    const PER_SEGMENT: u32 = 8;

    pub fn run(b: &mut Bench, quick: bool) -> Result<Names, Failure> {
        let strands = if quick { 10_000 } else { 100_000 };
        let groom = workload::groom(strands, POINTS);
        let hair = format!("e2e hair {strands}x{POINTS}x{PER_SEGMENT}");
        library_hair(b, &hair, &groom)?;
        let global = format!("e2e global natural {}", if quick { 100_000 } else { 1_000_000 });
        library_global(b, &global, if quick { 100_000 } else { 1_000_000 })?;
        let groom_name = format!("e2e command groom {strands}x{POINTS}x{PER_SEGMENT}");
        command(b, &groom_name, &groom)?;
        Ok(Names { hair, global, groom: groom_name })
    }

    /// Flat strand points to samples in a reused buffer, against the
    /// per-curve API and the evaluation of a ready table alone.
    fn library_hair(b: &mut Bench, name: &str, groom: &splajn::io::hair::HairFile) -> Result<(), Failure> {
        let sampling = Sampling::uniform(PER_SEGMENT)?;
        let spec = Spec { spline: Spline::CATMULL_ROM, sampling: sampling.into(), normal: None };
        let flat: &[f32] = bytemuck::cast_slice(&groom.points);
        let source = FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(&spec))?;
        let batch = Batch::new(&source)?;
        let n = batch.layout().samples as usize;
        let mut out = vec![Vec4::ZERO; n];
        let build = || -> Vec<Curve> {
            groom.strands().map(|s| Curve::catmull_rom(&Points::new(s).expect("finite"), CardinalEnds::Duplicate).expect("enough points")).collect()
        };
        let t = best(b.reps, || {
            let curves = build();
            let table = SegmentTable::new(&curves, sampling).expect("valid");
            cpu::evaluate(&table, &mut out, None).expect("sized");
        });
        b.add(name, "library points -> samples (per-curve API)", n as u64, t);
        // The target's two sides, alternating.
        let table = SegmentTable::new(&build(), sampling)?;
        let mut other = vec![Vec4::ZERO; n];
        let (t_batch, t_eval) = best_pair(b.reps, || batch.evaluate(&mut out, None).expect("valid"), || cpu::evaluate(&table, &mut other, None).expect("sized"));
        b.add(name, "library points -> samples (batch, reused buffer)", n as u64, t_batch);
        b.add(name, "evaluation alone (ready table)", n as u64, t_eval);
        Ok(())
    }

    /// One global natural spline from its points to samples, against the
    /// tangent solve alone plus the evaluation alone.
    fn library_global(b: &mut Bench, name: &str, k: usize) -> Result<(), Failure> {
        let walk = workload::walk(k, 9);
        let flat: Vec<f64> = walk.iter().flat_map(|p| p.to_array()[..3].to_vec()).collect();
        let sampling = Sampling::uniform(PER_SEGMENT)?;
        let spec = Spec { spline: Spline::Global(GlobalEnds::NATURAL), sampling: sampling.into(), normal: None };
        let counts = [k as u32];
        let source = FlatCurves::new(&flat, 3, &counts, Specs::One(&spec))?;
        let batch = Batch::new(&source)?;
        let n = batch.layout().samples as usize;
        let out = std::cell::RefCell::new(vec![Vec4::ZERO; n]);
        let points = Points::from_dvec4(3, walk)?;
        let table = SegmentTable::new(&[Curve::global(&points, GlobalEnds::NATURAL)?], sampling)?;
        // The three alternate: the batch against the sum of the other two.
        let sides: [&mut dyn FnMut(); 3] = [
            &mut || batch.evaluate(&mut out.borrow_mut(), None).expect("valid"),
            &mut || {
                std::hint::black_box(global_tangents(&points, &GlobalEnds::NATURAL).expect("solvable"));
            },
            &mut || cpu::evaluate(&table, &mut out.borrow_mut(), None).expect("sized"),
        ];
        let [t_all, t_solve, t_eval] = super::best_each(b.reps, sides);
        b.add(name, "library points -> samples (batch, reused buffer)", n as u64, t_all);
        b.add(name, "tangent solve alone + evaluation alone", n as u64, t_solve + t_eval);
        Ok(())
    }

    /// Runs this binary as a user would and returns (seconds, peak RSS in
    /// MiB). The peak is the child's `VmHWM`, read every millisecond until
    /// it exits: `getrusage` would count the bench's own pages, which the
    /// child shares between fork and exec.
    pub(super) fn timed(args: &[&str]) -> Result<(f64, f64), Failure> {
        let exe = std::env::current_exe()?;
        let start = Instant::now();
        let mut child = std::process::Command::new(exe).args(args).stdin(std::process::Stdio::null()).stdout(std::process::Stdio::null()).spawn()?;
        let status_file = format!("/proc/{}/status", child.id());
        let mut peak_kib = 0u64;
        let status = loop {
            if let Some(line) = std::fs::read_to_string(&status_file).ok().and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(str::to_owned)) {
                peak_kib = peak_kib.max(line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).unwrap_or(0));
            }
            if let Some(status) = child.try_wait()? {
                break status;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        };
        let seconds = start.elapsed().as_secs_f64();
        if !status.success() {
            return Err(Failure(format!("bench: splajn {} failed: {status}", args.join(" "))));
        }
        Ok((seconds, peak_kib as f64 / 1024.0))
    }

    /// Reading the input and writing `bytes` from a ready buffer (8 MiB
    /// writes with the command's early write-back, fsync and rename, as
    /// the command does): the I/O ceiling.
    fn io_ceiling(input: &Path, out: &Path, bytes: usize) -> Result<f64, Failure> {
        use std::io::Write;
        let buffer = vec![0x5au8; 8 << 20];
        let start = Instant::now();
        std::hint::black_box(std::fs::read(input)?);
        let tmp = out.with_extension("ceiling.tmp");
        let mut f = crate::cli::output_file::Writeback::new(std::fs::File::create(&tmp)?);
        let mut left = bytes;
        while left > 0 {
            let n = left.min(buffer.len());
            f.write_all(&buffer[..n])?;
            left -= n;
        }
        f.into_inner().sync_all()?;
        std::fs::rename(&tmp, out)?;
        Ok(start.elapsed().as_secs_f64())
    }

    fn command(b: &mut Bench, name: &str, groom: &splajn::io::hair::HairFile) -> Result<(), Failure> {
        let dir: PathBuf = std::env::temp_dir().join(format!("splajn-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let input = dir.join("groom.hair");
        groom.write(&mut std::io::BufWriter::new(std::fs::File::create(&input)?))?;
        let samples = groom.strand_points.iter().map(|&p| u64::from(p - 1) * u64::from(PER_SEGMENT) + 1).sum::<u64>();
        let i = input.to_str().unwrap_or_default();
        let per = PER_SEGMENT.to_string();
        let result = (|| -> Result<(), Failure> {
            // Runs that are compared alternate, and the ceilings come after
            // all of them: a ceiling's writes would still be going to disk
            // (write-back) during the run right after it.
            let cases = [("bin", "cpu"), ("bin", "auto"), ("hair", "cpu"), ("csv", "cpu")];
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new(); cases.len()];
            // A warm-up round first, not counted, as for the library's timings.
            for round in 0..=b.reps {
                for (c, (ext, backend)) in cases.iter().enumerate() {
                    let out = dir.join(format!("out-{backend}.{ext}"));
                    let o = out.to_str().unwrap_or_default();
                    let run = timed(&["eval", i, "--kind", "catmull-rom", "--samples", &per, "--backend", backend, "-q", "-o", o])?;
                    if round > 0 {
                        runs[c].push(run);
                    }
                }
            }
            for (c, (ext, backend)) in cases.iter().enumerate() {
                let (t, peak) = runs[c].iter().fold((f64::INFINITY, 0.0f64), |(t, m), &(s, p)| (t.min(s), m.max(p)));
                b.add(name, &format!("command -> .{ext} (--backend {backend})"), samples, t);
                b.peaks.push((format!("{name} -> .{ext} (--backend {backend})"), peak));
            }
            // The .csv ceiling says how many rows per second this disk can
            // take at all (the 8 M rows/s target is absolute).
            for ext in ["bin", "hair", "csv"] {
                let bytes = std::fs::metadata(dir.join(format!("out-cpu.{ext}")))?.len() as usize;
                io_ceiling(&input, &dir.join("ceiling.out"), bytes)?; // warm-up
                let t = (0..b.reps).map(|_| io_ceiling(&input, &dir.join("ceiling.out"), bytes)).collect::<Result<Vec<_>, _>>()?;
                b.add(name, &format!("I/O ceiling for .{ext} (read input, write {bytes} bytes)"), samples, t.into_iter().fold(f64::INFINITY, f64::min));
            }
            Ok(())
        })();
        let _ = std::fs::remove_dir_all(&dir);
        result
    }

    impl Names {
        /// The end-to-end targets: (what, numerator rate, denominator rate, target).
        pub fn ratios(&self, b: &Bench) -> Vec<(String, Option<f64>, Option<f64>, f64)> {
            let (h, g, c) = (&self.hair, &self.global, &self.groom);
            vec![
                (format!("{h}: batch points -> samples / evaluation alone"), b.rate(h, "library points -> samples (batch, reused buffer)"), b.rate(h, "evaluation alone (ready table)"), 0.5),
                (format!("{h}: per-curve API points -> samples / evaluation alone"), b.rate(h, "library points -> samples (per-curve API)"), b.rate(h, "evaluation alone (ready table)"), 0.0),
                // "At most 3× the solve plus the evaluation", as a rate: at least 1/3.
                (format!("{g}: batch points -> samples / (solve alone + evaluation alone)"), b.rate(g, "library points -> samples (batch, reused buffer)"), b.rate(g, "tangent solve alone + evaluation alone"), 1.0 / 3.0),
                (format!("{c}: command -> .bin / I/O ceiling"), b.rate(c, "command -> .bin (--backend cpu)"), b.rate(c, &self.ceiling(b, "bin")), 0.5),
                (format!("{c}: command -> .hair / I/O ceiling"), b.rate(c, "command -> .hair (--backend cpu)"), b.rate(c, &self.ceiling(b, "hair")), 0.4),
                // "auto at most 1.15× the time of cpu", as a rate: at least 1/1.15.
                (format!("{c}: --backend auto / --backend cpu (.bin)"), b.rate(c, "command -> .bin (--backend auto)"), b.rate(c, "command -> .bin (--backend cpu)"), 1.0 / 1.15),
                (format!("{c}: command -> .csv rows per second / 8 M"), b.rate(c, "command -> .csv (--backend cpu)"), Some(8e6), 1.0),
                (format!("{c}: command -> .csv / I/O ceiling"), b.rate(c, "command -> .csv (--backend cpu)"), b.rate(c, &self.ceiling(b, "csv")), 0.0),
                (format!("{c}: I/O ceiling for .csv, rows per second / 8 M"), b.rate(c, &self.ceiling(b, "csv")), Some(8e6), 0.0),
            ]
        }

        fn ceiling(&self, b: &Bench, ext: &str) -> String {
            let prefix = format!("I/O ceiling for .{ext} ");
            b.rows.iter().find(|r| r.workload == self.groom && r.path.starts_with(&prefix)).map(|r| r.path.clone()).unwrap_or_default()
        }
    }
}

/// Arc-length sampling of the hair workload beside uniform sampling of the
/// same strands with the same number of samples per strand: the batch from
/// flat points, a ready table on the CPU, and on the GPU.
mod plans {
    use glam::Vec4;
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::table::SegmentTable;
    use splajn::{cpu, workload, Plan, Spline};

    use super::{best_pair, Bench};
    use crate::Failure;

    /// Points per strand and uniform samples per segment.
    const POINTS: usize = 32;
    const PER_SEGMENT: u32 = 8;

    pub fn run(b: &mut Bench, quick: bool) -> Result<String, Failure> {
        let strands = if quick { 10_000 } else { 100_000 };
        let groom = workload::groom(strands, POINTS);
        let name = format!("plans hair {strands}x{POINTS}");
        let samples = (POINTS as u32 - 1) * PER_SEGMENT + 1;
        let flat: &[f32] = bytemuck::cast_slice(&groom.points);
        let curves: Vec<splajn::Curve> = groom
            .strands()
            .map(|s| splajn::Curve::catmull_rom(&splajn::Points::new(s).expect("finite"), splajn::CardinalEnds::Duplicate).expect("enough points"))
            .collect();
        let plans = [("uniform", Plan::uniform(PER_SEGMENT)?), ("arc length", Plan::arc_length(samples)?)];
        // The target's two sides, the batches, alternating.
        let specs = plans.clone().map(|(_, plan)| Spec { spline: Spline::CATMULL_ROM, sampling: plan, normal: None });
        let source = |spec| FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(spec));
        let sources = [source(&specs[0])?, source(&specs[1])?];
        let batches = [Batch::new(&sources[0])?, Batch::new(&sources[1])?];
        // Each side's output, reused by its ready-table and GPU runs below.
        let mut outs = batches.each_ref().map(|batch| vec![Vec4::ZERO; batch.layout().samples as usize]);
        let [first, second] = &mut outs;
        let (tu, ta) = best_pair(b.reps, || batches[0].evaluate(first, None).expect("valid"), || batches[1].evaluate(second, None).expect("valid"));
        let labels = plans.each_ref().map(|(label, _)| *label);
        let tables = plans.each_ref().map(|(_, plan)| SegmentTable::planned(curves.iter().map(|c| (c, plan))));
        let [uniform, arc] = tables;
        let tables = [uniform?, arc?];
        // Every pair below alternates its two sides too.
        let outs = outs.map(std::cell::RefCell::new);
        let ready = |k: usize| {
            let (tables, outs) = (&tables, &outs);
            move || cpu::evaluate(&tables[k], &mut outs[k].borrow_mut()[..], None).expect("sized")
        };
        let ready_t = best_pair(b.reps, ready(0), ready(1));
        let n = outs.each_ref().map(|o| o.borrow().len() as u64);
        for (k, label) in labels.iter().enumerate() {
            b.add(&name, &format!("{label}: batch points -> samples (cpu)"), n[k], [tu, ta][k]);
            b.add(&name, &format!("{label}: evaluation alone (ready table, cpu)"), n[k], [ready_t.0, ready_t.1][k]);
        }
        if let Some(gpu) = b.gpu.take() {
            let gpu = std::cell::RefCell::new(gpu);
            let err = std::cell::RefCell::new(None);
            let end_to_end = |k: usize| {
                let (gpu, err, tables, outs) = (&gpu, &err, &tables, &outs);
                move || {
                    if let Err(e) = gpu.borrow_mut().evaluate(&tables[k], &mut outs[k].borrow_mut()[..], None) {
                        *err.borrow_mut() = Some(e);
                    }
                }
            };
            let t = best_pair(b.reps, end_to_end(0), end_to_end(1));
            let buffers = n.map(|n| gpu.borrow().device().create_buffer(&wgpu::BufferDescriptor { label: Some("splajn bench plans"), size: n * 16, usage: wgpu::BufferUsages::STORAGE, mapped_at_creation: false }));
            let kernels = [std::cell::Cell::new(f64::INFINITY), std::cell::Cell::new(f64::INFINITY)];
            let kernel = |k: usize| {
                let (gpu, tables, buffers, kernels) = (&gpu, &tables, &buffers, &kernels);
                move || {
                    let mut gpu = gpu.borrow_mut();
                    if gpu.evaluate_to_buffers(&tables[k], &buffers[k], None).is_ok() {
                        kernels[k].set(kernels[k].get().min(gpu.last_kernel_seconds().unwrap_or(f64::INFINITY)));
                    }
                }
            };
            let tk = best_pair(b.reps, kernel(0), kernel(1));
            b.gpu = Some(gpu.into_inner());
            if let Some(e) = err.into_inner() {
                return Err(Failure(format!("gpu: {e}")));
            }
            for (k, label) in labels.iter().enumerate() {
                b.add(&name, &format!("{label}: gpu end to end (ready table, readback)"), n[k], [t.0, t.1][k]);
                // The kernel's own time where the adapter has timestamps.
                let kernel = kernels[k].get();
                b.add(&name, &format!("{label}: gpu kernel (output stays on GPU)"), n[k], if kernel.is_finite() { kernel } else { [tk.0, tk.1][k] });
            }
        }
        command(b, &name, &groom, samples)?;
        Ok(name)
    }

    /// The command from a .hair file to .bin, uniform against arc length
    /// (runs alternating), on the CPU and, with an adapter, the GPU.
    fn command(b: &mut Bench, name: &str, groom: &splajn::io::hair::HairFile, per_strand: u32) -> Result<(), Failure> {
        let dir = std::env::temp_dir().join(format!("splajn-bench-plans-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let input = dir.join("groom.hair");
        groom.write(&mut std::io::BufWriter::new(std::fs::File::create(&input)?))?;
        let (i, o) = (input.to_string_lossy().into_owned(), dir.join("out.bin").to_string_lossy().into_owned());
        let total = u64::from(per_strand) * groom.strand_points.len() as u64;
        let (per, arc) = (PER_SEGMENT.to_string(), per_strand.to_string());
        let backends: &[&str] = if b.gpu.is_some() { &["cpu", "gpu"] } else { &["cpu"] };
        let result = (|| -> Result<(), Failure> {
            for &backend in backends {
                let cases = [("uniform", ["--samples", per.as_str()]), ("arc length", ["--arc-length", arc.as_str()])];
                let mut best = [f64::INFINITY; 2];
                // A warm-up round first, not counted.
                for round in 0..=b.reps.min(3) {
                    for (c, (_, plan)) in cases.iter().enumerate() {
                        let (t, _) = super::end_to_end::timed(&["eval", &i, "--kind", "catmull-rom", plan[0], plan[1], "--backend", backend, "-q", "-o", &o])?;
                        if round > 0 {
                            best[c] = best[c].min(t);
                        }
                    }
                }
                for (c, (label, _)) in cases.iter().enumerate() {
                    b.add(name, &format!("{label}: command -> .bin (--backend {backend})"), total, best[c]);
                }
            }
            Ok(())
        })();
        let _ = std::fs::remove_dir_all(&dir);
        result
    }

    /// The targets: arc length at least 0.3 of uniform's rate.
    pub fn ratios(b: &Bench, name: &str) -> Vec<(String, Option<f64>, Option<f64>, f64)> {
        let r = |path: &str| (b.rate(name, &format!("arc length: {path}")), b.rate(name, &format!("uniform: {path}")));
        let mut out = Vec::new();
        for (path, target) in [
            ("batch points -> samples (cpu)", 0.3),
            ("evaluation alone (ready table, cpu)", 0.0),
            ("command -> .bin (--backend cpu)", 0.3),
            ("gpu end to end (ready table, readback)", 0.3),
            ("gpu kernel (output stays on GPU)", 0.0),
            ("command -> .bin (--backend gpu)", 0.0),
        ] {
            let (arc, uniform) = r(path);
            out.push((format!("{name}: arc length / uniform, {path}"), arc, uniform, target));
        }
        out
    }
}

/// Rotation-minimising frames of the hair workload on the CPU: the samples
/// with derivatives and every sample's frame (eight strands at a time in
/// vector lanes, the groups in parallel, written to a reused buffer),
/// against the positions alone, from a ready table.
mod frames {
    use glam::{Vec3, Vec4};
    use rayon::prelude::*;
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::frames::{rotation_minimizing_runs, Frame, LANES};
    use splajn::table::SegmentTable;
    use splajn::{cpu, workload, Plan, Sampling, Spline};

    use super::{best_pair, Bench};
    use crate::Failure;

    pub fn run(b: &mut Bench, quick: bool) -> Result<String, Failure> {
        let strands = if quick { 10_000 } else { 100_000 };
        let groom = workload::groom(strands, 32);
        let name = format!("frames hair {strands}x32x8");
        let curves: Vec<splajn::Curve> = groom
            .strands()
            .map(|s| splajn::Curve::catmull_rom(&splajn::Points::new(s).expect("finite"), splajn::CardinalEnds::Duplicate).expect("enough points"))
            .collect();
        let table = SegmentTable::new(&curves, Sampling::uniform(8)?)?;
        let n = table.samples;
        let (mut pos, mut vel) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
        let zero = Frame { tangent: Vec3::ZERO, normal: Vec3::ZERO, binormal: Vec3::ZERO };
        let mut frames = vec![zero; n];
        // Each ratio's two sides alternate.
        let mut alone = vec![Vec4::ZERO; n];
        let (t_pos, t_frames) = best_pair(
            b.reps,
            || cpu::evaluate(&table, &mut alone, None).expect("sized"),
            || {
                cpu::evaluate(&table, &mut pos, Some(&mut vel)).expect("sized");
                // The strands' frames, LANES strands of one length at a time
                // (as the stream frames them), the groups in parallel.
                let group = LANES * table.curves[0].samples;
                frames.par_chunks_mut(group).zip(pos.par_chunks(group)).zip(vel.par_chunks(group)).for_each(|((f, p), v)| rotation_minimizing_runs(p, v, table.curves[0].samples, f));
            },
        );
        b.add(&name, "positions alone (ready table, cpu)", n as u64, t_pos);
        b.add(&name, "positions, derivatives and frames (ready table, cpu)", n as u64, t_frames);
        // From the points, as the library's batch runs: positions alone
        // (Batch::evaluate) against positions and frames, evaluated and
        // framed in cache chunk by chunk (Batch::evaluate_frames).
        let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(8)?);
        let source = FlatCurves::new(bytemuck::cast_slice::<[f32; 3], f32>(&groom.points), 3, &groom.strand_points, Specs::One(&spec))?;
        let batch = Batch::new(&source)?;
        let (t_pos, t_frames) = best_pair(b.reps, || batch.evaluate(&mut alone, None).expect("valid"), || batch.evaluate_frames(&mut pos, &mut frames).expect("valid"));
        b.add(&name, "batch points -> positions (cpu)", n as u64, t_pos);
        b.add(&name, "batch points -> positions and frames (cpu, in cache)", n as u64, t_frames);
        std::hint::black_box(&frames);
        Ok(name)
    }

    /// The target, frames at least half the positions-only rate,
    /// on the workload as the library runs it: from the points, each
    /// chunk evaluated and framed in cache (`Batch::evaluate_frames`; the
    /// stream behind `--frames` and the Python package frames its chunks
    /// the same way) against `Batch::evaluate`.
    /// Beside it, for reference, the kernel alone against the derivatives
    /// written to memory and framed from there, which no path of the
    /// library takes (docs/benchmarks.md, sampling plans: frames).
    pub fn ratios(b: &Bench, name: &str) -> Vec<(String, Option<f64>, Option<f64>, f64)> {
        vec![
            (format!("{name}: with frames through memory / positions alone (ready table, cpu)"), b.rate(name, "positions, derivatives and frames (ready table, cpu)"), b.rate(name, "positions alone (ready table, cpu)"), 0.0),
            (format!("{name}: batch with frames in cache / batch positions alone (cpu)"), b.rate(name, "batch points -> positions and frames (cpu, in cache)"), b.rate(name, "batch points -> positions (cpu)"), 0.5),
        ]
    }
}

/// Adaptive tessellation on the hair workload, at the tolerance that the
/// fixed 8 samples per segment guarantee (the worst segment's chord-error
/// bound at n = 8): how many samples it saves, and its rates on the CPU
/// (the batch, the evaluation alone) and the GPU (the count and scan
/// passes, then the evaluation), against uniform 8.
mod adaptive {
    use glam::Vec4;
    use splajn::batch::{Batch, FlatCurves, Spec, Specs};
    use splajn::table::SegmentTable;
    use splajn::{cpu, workload, Plan, Sampling, Spline};

    use super::{best, Bench};
    use crate::Failure;

    const POINTS: usize = 32;
    const PER_SEGMENT: u32 = 8;

    /// The workloads' names and the sample counts.
    pub struct Names {
        samples: String,
        strands: String,
        uniform: usize,
        adaptive: usize,
        /// The tolerance, and the worst chord error measured on the first strands: uniform, adaptive.
        errors: Option<(f64, f64, f64)>,
    }

    pub fn run(b: &mut Bench, quick: bool) -> Result<Names, Failure> {
        let strands = if quick { 10_000 } else { 100_000 };
        let groom = workload::groom(strands, POINTS);
        let curves: Vec<splajn::Curve> = groom
            .strands()
            .map(|s| splajn::Curve::catmull_rom(&splajn::Points::new(s).expect("finite"), splajn::CardinalEnds::Duplicate).expect("enough points"))
            .collect();
        // The chord-error bound of 8 samples, max |p''| / (8·8²), at its worst segment.
        let bound8 = curves
            .iter()
            .flat_map(|c| c.segments())
            .map(|s| {
                let [_, _, c2, c3] = s.coefficients();
                (2.0 * c2).length().max((2.0 * c2 + 6.0 * c3).length()) / (8.0 * f64::from(PER_SEGMENT * PER_SEGMENT))
            })
            .fold(0.0, f64::max);
        let tolerance = Plan::tolerance(bound8, splajn::adaptive::DEFAULT_MAX_PER_SEGMENT)?;
        let uniform = Plan::uniform(PER_SEGMENT)?;
        let samples = format!("adaptive hair {strands}x{POINTS}");
        let per_strand = format!("adaptive hair {strands}x{POINTS}, strands");
        let flat: &[f32] = bytemuck::cast_slice(&groom.points);
        let cases = [("uniform 8", &uniform), ("adaptive", &tolerance)];
        let specs = cases.map(|(_, plan)| Spec::new(Spline::CATMULL_ROM, plan.clone()));
        let sources = [FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(&specs[0]))?, FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(&specs[1]))?];
        let batches = [Batch::new(&sources[0])?, Batch::new(&sources[1])?];
        let counts = batches.each_ref().map(|batch| batch.layout().samples as usize);
        let [mut first, mut second] = counts.map(|n| vec![Vec4::ZERO; n]);
        // The two sides of each ratio alternate.
        let (tu, ta) = super::best_pair(b.reps, || batches[0].evaluate(&mut first, None).expect("valid"), || batches[1].evaluate(&mut second, None).expect("valid"));
        let [uniform_table, adaptive_table] = cases.map(|(_, plan)| SegmentTable::planned(curves.iter().map(|c| (c, plan))));
        let (uniform_table, adaptive_table) = (uniform_table?, adaptive_table?);
        let (eu, ea) = super::best_pair(b.reps, || cpu::evaluate(&uniform_table, &mut first, None).expect("sized"), || cpu::evaluate(&adaptive_table, &mut second, None).expect("sized"));
        for (k, (label, _)) in cases.iter().enumerate() {
            let n = counts[k];
            b.add(&samples, &format!("{label}: batch points -> samples (cpu)"), n as u64, [tu, ta][k]);
            b.add(&per_strand, &format!("{label}: batch points -> samples (cpu)"), strands as u64, [tu, ta][k]);
            b.add(&samples, &format!("{label}: evaluation alone (ready table, cpu)"), n as u64, [eu, ea][k]);
        }
        if let Some(mut gpu) = b.gpu.take() {
            let result = (|| -> Result<(), Failure> {
                let rows = SegmentTable::new(&curves, Sampling::uniform(PER_SEGMENT)?)?;
                let mut out = vec![Vec4::ZERO; rows.samples];
                let t = best(b.reps, || gpu.evaluate(&rows, &mut out, None).expect("evaluates"));
                b.add(&samples, "uniform 8: gpu evaluate (ready table, readback)", rows.samples as u64, t);
                b.add(&per_strand, "uniform 8: gpu evaluate (ready table, readback)", strands as u64, t);
                let Plan::Tolerance(tol) = tolerance else { unreachable!("a tolerance plan") };
                let t = best(b.reps, || {
                    std::hint::black_box(gpu.adapt(&rows, &tol).expect("counts"));
                });
                b.add(&per_strand, "adaptive: gpu count and scan (GpuContext::adapt)", strands as u64, t);
                let adapted = gpu.adapt(&rows, &tol).map_err(|e| Failure(format!("gpu: {e}")))?;
                let mut out = vec![Vec4::ZERO; adapted.samples];
                let t = best(b.reps, || {
                    let a = gpu.adapt(&rows, &tol).expect("counts");
                    gpu.evaluate(&a, &mut out, None).expect("evaluates");
                });
                b.add(&samples, "adaptive: gpu count, scan and evaluate (readback)", adapted.samples as u64, t);
                b.add(&per_strand, "adaptive: gpu count, scan and evaluate (readback)", strands as u64, t);
                Ok(())
            })();
            b.gpu = Some(gpu);
            result?;
        }
        // The worst chord error, measured against the f64 curve on the first strands.
        let errors = {
            let first = &curves[..curves.len().min(500)];
            let worst = |plan: &Plan| -> Result<f64, Failure> {
                let mut w = 0.0f64;
                for c in first {
                    let params = c.params(plan)?;
                    for p in params.windows(2) {
                        let ((i, t0), (k, t1)) = (p[0], p[1]);
                        let end = if k == i { t1 } else { 1.0 };
                        let s = &c.segments()[i];
                        let (a, z) = (s.position(t0), s.position(end));
                        for q in 1..16 {
                            let t = t0 + (end - t0) * f64::from(q) / 16.0;
                            let x = s.position(t);
                            let ab = z - a;
                            let u = if ab.length_squared() > 0.0 { ((x - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
                            w = w.max((x - (a + ab * u)).length());
                        }
                    }
                }
                Ok(w)
            };
            Some((bound8, worst(&uniform)?, worst(&tolerance)?))
        };
        Ok(Names { samples, strands: per_strand, uniform: counts[0], adaptive: counts[1], errors })
    }

    impl Names {
        /// The samples saved, and the rates against uniform 8's.
        pub fn ratios(&self, b: &Bench) -> Vec<(String, Option<f64>, Option<f64>, f64)> {
            let mut v = vec![(format!("{}: samples, uniform 8 / adaptive at its worst bound", self.samples), Some(self.uniform as f64), Some(self.adaptive as f64), 1.0)];
            if let Some((eps, u, a)) = self.errors {
                v.push((format!("{}: tolerance {eps:.3e} / adaptive's measured worst chord error (first 500 strands)", self.samples), Some(eps), Some(a), 1.0));
                v.push((format!("{}: uniform 8's measured worst chord error / adaptive's (first 500 strands)", self.samples), Some(u), Some(a), 0.0));
            }
            let path = "batch points -> samples (cpu)";
            v.push((format!("{}: adaptive / uniform 8, {path}", self.strands), b.rate(&self.strands, &format!("adaptive: {path}")), b.rate(&self.strands, &format!("uniform 8: {path}")), 0.0));
            v.push((format!("{}: adaptive / uniform 8, {path}", self.samples), b.rate(&self.samples, &format!("adaptive: {path}")), b.rate(&self.samples, &format!("uniform 8: {path}")), 0.0));
            v.push((format!("{}: adaptive / uniform 8, evaluation alone (cpu)", self.samples), b.rate(&self.samples, "adaptive: evaluation alone (ready table, cpu)"), b.rate(&self.samples, "uniform 8: evaluation alone (ready table, cpu)"), 0.0));
            v.push((format!("{}: adaptive (count, scan, evaluate) / uniform 8 (evaluate), gpu", self.strands), b.rate(&self.strands, "adaptive: gpu count, scan and evaluate (readback)"), b.rate(&self.strands, "uniform 8: gpu evaluate (ready table, readback)"), 0.0));
            v
        }
    }
}
