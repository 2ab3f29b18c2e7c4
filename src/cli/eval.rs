//! `splajn eval`: read curves, evaluate them on the chosen backend, write
//! the samples.

use std::path::{Path, PathBuf};

use clap::Args;
use splajn::batch::{Batch, CurveSource, Engine, FlatCurves, Spec, Specs, StreamError, StreamOptions, CHUNK_SAMPLES};
use splajn::gpu::{adapters, GpuContext, GpuOptions};
use splajn::io::encode::{self, Encoder};
use splajn::io::hair::HairFile;
use splajn::io::rows::PointRows;
use splajn::io::spec::{self, CurveSpec, EndSpec, EndsSpec, Kind, OneOrMany, Periodic, SpecCurves};
use splajn::table::SegmentTable;
use splajn::{cpu, Curve, Sampling};
use glam::Vec4;

use super::output_file::write_output;
use super::progress::Progress;
use crate::{Backend, Failure, Format, KindArg};

/// Below this many samples the GPU's fixed costs (device, upload,
/// submit-and-wait) outweigh what it saves (docs/gpu.md#lavapipe).
pub const AUTO_GPU_MIN_SAMPLES: usize = 1 << 17;

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct EvalArgs {
    /// Input: a JSON file of the contract (see the README) or a .hair file.
    pub input: PathBuf,
    /// Output file; stdout when absent.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Output format; by default from the output's extension, else csv.
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Where to evaluate.
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: Backend,
    /// Also write first derivatives (in t).
    #[arg(long)]
    pub derivatives: bool,
    /// PLY: write ASCII instead of binary little-endian.
    #[arg(long)]
    pub ascii: bool,
    /// No progress bar and no backend note on stderr.
    #[arg(short, long)]
    pub quiet: bool,
    /// HAIR input: the spline kind of every strand.
    #[arg(long, value_enum, default_value = "catmull-rom")]
    pub kind: KindArg,
    /// HAIR input: samples per segment.
    #[arg(long, default_value_t = 8)]
    pub samples: u32,
    /// HAIR input: tension (cardinal, kochanek-bartels).
    #[arg(long)]
    pub tension: Option<f64>,
    /// HAIR input: bias (kochanek-bartels).
    #[arg(long)]
    pub bias: Option<f64>,
    /// HAIR input: continuity (kochanek-bartels).
    #[arg(long)]
    pub continuity: Option<f64>,
    /// HAIR input: ends of cardinal, catmull-rom, kochanek-bartels (open, duplicate, relaxed, bessel).
    #[arg(long)]
    pub ends: Option<String>,
    /// HAIR input: start condition of hermite (natural, quadratic, not-a-knot, bessel).
    #[arg(long)]
    pub start: Option<String>,
    /// HAIR input: end condition of hermite.
    #[arg(long)]
    pub end: Option<String>,
    /// HAIR input: close every strand.
    #[arg(long)]
    pub closed: bool,
}

/// The curves of a small input, built whole (for `plot`), with their
/// sampling plans and the specs they came from.
pub struct Loaded {
    pub curves: Vec<Curve>,
    pub samplings: Vec<Sampling>,
    pub specs: Vec<CurveSpec>,
}

fn named<T: serde::de::DeserializeOwned>(flag: &str, value: &str) -> Result<T, Failure> {
    serde_json::from_value(serde_json::Value::String(value.to_string())).map_err(|_| Failure(format!("--{flag} {value:?} is not one of the accepted values")))
}

fn hair_template(a: &EvalArgs) -> Result<CurveSpec, Failure> {
    let kind = match a.kind {
        KindArg::Hermite => Kind::Hermite,
        KindArg::HermiteLocal => return Err(Failure("--kind hermite-local needs r0 and r1 per curve; use JSON input for it".into())),
        KindArg::Cardinal => Kind::Cardinal,
        KindArg::CatmullRom => Kind::CatmullRom,
        KindArg::KochanekBartels => Kind::KochanekBartels,
    };
    Ok(CurveSpec {
        points: PointRows::default(),
        kind,
        samples_per_segment: a.samples,
        start: a.start.as_deref().map(|s| named::<EndSpec>("start", s)).transpose()?,
        end: a.end.as_deref().map(|s| named::<EndSpec>("end", s)).transpose()?,
        periodic: None::<Periodic>,
        closed: a.closed,
        r0: None,
        r1: None,
        tension: a.tension.map(OneOrMany::One),
        bias: a.bias.map(OneOrMany::One),
        continuity: a.continuity.map(OneOrMany::One),
        ends: a.ends.as_deref().map(|s| named::<EndsSpec>("ends", s)).transpose()?,
    })
}

/// Reads and builds every curve of `path` whole, naming the file in every error.
pub fn load(path: &Path, a: &EvalArgs) -> Result<Loaded, Failure> {
    let file = path.display();
    let specs = match read(path, a)? {
        Input::Json(specs) => specs,
        Input::Hair { file: hair, template, .. } => hair
            .strands()
            .map(|s| CurveSpec { points: PointRows::from_flat(3, s.iter().flatten().map(|&x| f64::from(x)).collect()), ..template.clone() })
            .collect(),
    };
    let mut curves = Vec::with_capacity(specs.len());
    let mut samplings = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        curves.push(s.build(i).map_err(|e| Failure(format!("{file}: {e}")))?);
        samplings.push(s.sampling().map_err(|e| Failure(format!("{file}: curve {i}: {e}")))?);
    }
    Ok(Loaded { curves, samplings, specs })
}

/// Evaluates a whole table on the chosen backend (for `plot`).
pub fn evaluate(table: &SegmentTable, backend: Backend, derivatives: bool, quiet: bool) -> Result<(Vec<Vec4>, Option<Vec<Vec4>>), Failure> {
    let mut pos = vec![Vec4::ZERO; table.samples];
    let mut vel = derivatives.then(|| vec![Vec4::ZERO; table.samples]);
    match choose(backend, table.samples as u64, quiet)? {
        Some(mut ctx) => ctx.evaluate(table, &mut pos, vel.as_deref_mut())?,
        None => cpu::evaluate(table, &mut pos, vel.as_deref_mut())?,
    }
    Ok((pos, vel))
}

fn is_hair(path: &Path, bytes: &[u8]) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("hair")) || bytes.starts_with(b"HAIR")
}

/// A read input: the curves as a batch source, in flat arrays where the
/// format has them (`.hair`), and what output formats need from it.
pub enum Input {
    /// A `.hair` file: one spec for every strand.
    Hair { file: HairFile, spec: Spec, template: CurveSpec },
    /// The JSON contract.
    Json(Vec<CurveSpec>),
}

/// Reads `path`, naming the file in every error.
pub fn read(path: &Path, a: &EvalArgs) -> Result<Input, Failure> {
    let file = path.display();
    let bytes = std::fs::read(path).map_err(|e| Failure(format!("{file}: cannot read: {e}")))?;
    if is_hair(path, &bytes) {
        let hair = HairFile::parse(&bytes).map_err(|e| Failure(format!("{file}: {e}")))?;
        let template = hair_template(a)?;
        let spec = template.spec(0).map_err(|e| Failure(format!("{file}: strand {e}")))?;
        Ok(Input::Hair { file: hair, spec, template })
    } else {
        let text = std::str::from_utf8(&bytes).map_err(|e| Failure(format!("{file}: not UTF-8 JSON: {e}")))?;
        Ok(Input::Json(spec::parse(text).map_err(|e| Failure(format!("{file}: {e}")))?.curves))
    }
}

fn format_of(a: &EvalArgs) -> Format {
    a.format.unwrap_or_else(|| {
        let ext = a.output.as_ref().and_then(|p| p.extension()).map(|e| e.to_string_lossy().to_lowercase());
        match ext.as_deref() {
            Some("json") => Format::Json,
            Some("bin") => Format::Bin,
            Some("ply") => Format::Ply,
            Some("obj") => Format::Obj,
            Some("hair") => Format::Hair,
            _ => Format::Csv,
        }
    })
}

/// Whether this machine may have a hardware GPU, judged without loading a
/// driver: on Linux every GPU driver exposes a render node or, for NVIDIA's,
/// `/dev/nvidia*`; elsewhere assume it may.
fn may_have_hardware_gpu() -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    let has = |dir: &str, prefix: &str| std::fs::read_dir(dir).is_ok_and(|d| d.flatten().any(|e| e.file_name().to_string_lossy().starts_with(prefix)));
    has("/dev/dri", "renderD") || has("/dev", "nvidia")
}

/// The backend for a job of `samples` samples; says which on stderr unless quiet.
///
/// `auto` uses the GPU only on a hardware adapter (or the one
/// `WGPU_ADAPTER_NAME` names) and only from [`AUTO_GPU_MIN_SAMPLES`]
/// samples; it never picks a CPU rasterizer such as lavapipe on its own,
/// since the CPU path is faster than one.
pub fn choose(backend: Backend, samples: u64, quiet: bool) -> Result<Option<GpuContext>, Failure> {
    let note = |s: String| {
        if !quiet {
            super::note(s);
        }
    };
    let gpu_note = |ctx: &GpuContext| {
        let i = ctx.adapter_info();
        let hint = if i.device_type == wgpu::DeviceType::Cpu { "; it is a CPU rasterizer, so --backend cpu is faster here" } else { "" };
        note(format!("backend gpu: {} ({:?}, {:?}) for {samples} samples{hint}", i.name, i.device_type, i.backend));
    };
    let named = std::env::var("WGPU_ADAPTER_NAME").is_ok_and(|n| !n.is_empty());
    match backend {
        Backend::Cpu => {
            note(format!("backend cpu ({} threads) for {samples} samples", rayon::current_num_threads()));
            Ok(None)
        }
        Backend::Gpu => {
            let ctx = GpuContext::new(GpuOptions::default()).map_err(|e| Failure(format!("--backend gpu: {e}")))?;
            gpu_note(&ctx);
            Ok(Some(ctx))
        }
        Backend::Auto if samples < AUTO_GPU_MIN_SAMPLES as u64 => {
            note(format!("backend cpu: {samples} samples are too few to gain from the GPU (below {AUTO_GPU_MIN_SAMPLES})"));
            Ok(None)
        }
        Backend::Auto if !named && !may_have_hardware_gpu() => {
            note("backend cpu: no hardware GPU here (lavapipe, if installed, is slower than the CPU path; --backend gpu uses it)".into());
            Ok(None)
        }
        Backend::Auto => {
            let hardware = named || adapters().iter().any(|a| a.device_type != wgpu::DeviceType::Cpu);
            if !hardware {
                note("backend cpu: only CPU rasterizers found, which are slower than the CPU path (--backend gpu uses them)".into());
                return Ok(None);
            }
            match GpuContext::new(GpuOptions::default()) {
                Ok(ctx) => {
                    gpu_note(&ctx);
                    Ok(Some(ctx))
                }
                Err(e) => {
                    note(format!("backend cpu: {e}"));
                    Ok(None)
                }
            }
        }
    }
}

/// Samples per chunk on the GPU: large enough that each submit-and-wait
/// (about 0.1 ms on lavapipe) is small beside the chunk's work.
const GPU_CHUNK_SAMPLES: usize = 1 << 18;

/// Refuses a job whose chunks in flight would not fit in the memory this
/// process may still allocate (MemAvailable, RLIMIT_AS, the cgroup's
/// limit), instead of letting an allocation abort the process. Streaming
/// keeps a few chunks per thread in flight, whatever the job's size.
fn check_memory(options: &StreamOptions) -> Result<(), Failure> {
    // Positions (and derivatives) as vec4, plus the encoded bytes, for each
    // chunk in flight: a wave of four per thread and as many queued.
    let in_flight = 8 * rayon::current_num_threads() as u64;
    let chunk = options.chunk_samples as u64;
    let need = chunk.saturating_mul(16 * (1 + u64::from(options.derivatives)) + 64).saturating_mul(in_flight);
    super::memory::check(need, &format!("{in_flight} chunks of {chunk} samples in flight")).map_err(Failure)
}

pub fn run(a: EvalArgs) -> Result<(), Failure> {
    let mut progress = Progress::new(a.quiet);
    let input = read(&a.input, &a)?;
    let file = a.input.display().to_string();
    let json_specs;
    let hair_flat;
    let (source, what, hair): (Box<dyn CurveSource + '_>, &str, Option<&HairFile>) = match &input {
        Input::Hair { file: h, spec, .. } => {
            hair_flat = bytemuck::cast_slice::<[f32; 3], f32>(&h.points);
            let curves = FlatCurves::new(hair_flat, 3, &h.strand_points, Specs::One(spec)).map_err(|e| Failure(format!("{file}: {e}")))?;
            (Box::new(curves), "strand ", Some(h))
        }
        Input::Json(curves) => {
            json_specs = SpecCurves::new(curves).map_err(|e| Failure(format!("{file}: {e}")))?;
            (Box::new(json_specs), "", None)
        }
    };
    let batch = Batch::new(source.as_ref()).map_err(|e| Failure(format!("{file}: {e}")))?;
    let samples = batch.layout().samples;
    let mut gpu = choose(a.backend, samples, a.quiet)?;
    let chunk_samples = if gpu.is_some() { GPU_CHUNK_SAMPLES } else { CHUNK_SAMPLES };
    let engine = match gpu.as_mut() {
        Some(ctx) => Engine::Gpu(std::sync::Mutex::new(ctx)),
        None => Engine::Cpu,
    };
    let d = a.derivatives;
    let offset = match &input {
        Input::Hair { template, .. } => template.point_offset(),
        Input::Json(_) => (0, false),
    };
    let encoder: Box<dyn Encoder> = match format_of(&a) {
        Format::Csv => Box::new(encode::Csv { derivatives: d }),
        Format::Json => Box::new(encode::Json { derivatives: d }),
        Format::Bin => Box::new(encode::Bin { derivatives: d }),
        Format::Ply => Box::new(encode::Ply { ascii: a.ascii }),
        Format::Obj => Box::new(encode::Obj),
        Format::Hair => Box::new(encode::Hair::new(hair, offset)),
    };
    let options = StreamOptions { evaluate: true, derivatives: d, sections: 1, chunk_samples };
    check_memory(&options).map_err(|Failure(m)| Failure(format!("{file}: {m}")))?;
    progress.stage("evaluating", samples);
    // An invalid curve stops the stream; it is reported against the input.
    let mut bad_curve = None;
    let result = write_output(a.output.as_deref(), |w| {
        encode::write(&batch, &engine, encoder.as_ref(), options, w, &mut |n| progress.inc(n)).map_err(|e| match e {
            StreamError::Sink(e) => e,
            StreamError::Spline(e) => {
                bad_curve = Some(e.to_string());
                std::io::Error::other("invalid curve")
            }
            StreamError::Gpu(e) => std::io::Error::other(e.to_string()),
        })
    });
    progress.finish();
    match bad_curve {
        Some(e) => Err(Failure(format!("{file}: {what}{e}"))),
        None => result,
    }
}
