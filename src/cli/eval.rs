//! `splajn eval`: read curves, evaluate them on the chosen backend, write
//! the samples.

use std::path::{Path, PathBuf};

use clap::Args;
use glam::Vec4;
use splajn::gpu::{GpuContext, GpuOptions};
use splajn::io::hair::HairFile;
use splajn::io::output::{self, Tessellation};
use splajn::io::spec::{self, CurveSpec, EndSpec, EndsSpec, Kind, OneOrMany, Periodic};
use splajn::table::SegmentTable;
use splajn::{cpu, Curve, Sampling};

use super::output_file::write_output;
use super::progress::Progress;
use crate::{Backend, Failure, Format, KindArg};

/// Below this many samples the GPU's fixed costs (device, upload,
/// submit-and-wait) outweigh what it saves (PERF-NOTES, wgpu on lavapipe).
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

/// The curves of an input, with their sampling plans and the specs they
/// came from (for attribute resampling of HAIR output).
pub struct Loaded {
    pub curves: Vec<Curve>,
    pub samplings: Vec<Sampling>,
    pub specs: Vec<CurveSpec>,
    pub hair: Option<HairFile>,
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
        points: Vec::new(),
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

fn is_hair(path: &Path, bytes: &[u8]) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("hair")) || bytes.starts_with(b"HAIR")
}

/// Reads and builds every curve of `path`, naming the file in every error.
pub fn load(path: &Path, a: &EvalArgs, progress: &mut Progress) -> Result<Loaded, Failure> {
    let file = path.display();
    let bytes = std::fs::read(path).map_err(|e| Failure(format!("{file}: cannot read: {e}")))?;
    let (specs, hair) = if is_hair(path, &bytes) {
        let hair = HairFile::parse(&bytes).map_err(|e| Failure(format!("{file}: {e}")))?;
        let template = hair_template(a)?;
        let specs = hair
            .strands()
            .map(|s| CurveSpec { points: s.iter().map(|p| p.iter().map(|&x| f64::from(x)).collect()).collect(), ..template.clone() })
            .collect();
        (specs, Some(hair))
    } else {
        let text = std::str::from_utf8(&bytes).map_err(|e| Failure(format!("{file}: not UTF-8 JSON: {e}")))?;
        (spec::parse(text).map_err(|e| Failure(format!("{file}: {e}")))?.curves, None)
    };
    progress.stage("building", specs.len() as u64);
    let mut curves = Vec::with_capacity(specs.len());
    let mut samplings = Vec::with_capacity(specs.len());
    let what = if hair.is_some() { "strand " } else { "" };
    for (i, s) in specs.iter().enumerate() {
        let c = s.build(i).map_err(|e| Failure(format!("{file}: {what}{e}")))?;
        samplings.push(s.sampling().map_err(|e| Failure(format!("{file}: {what}curve {i}: {e}")))?);
        curves.push(c);
        progress.inc(1);
    }
    Ok(Loaded { curves, samplings, specs, hair })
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

/// Evaluates `table` on the chosen backend; says which on stderr unless quiet.
pub fn evaluate(table: &SegmentTable, backend: Backend, derivatives: bool, quiet: bool) -> Result<(Vec<Vec4>, Option<Vec<Vec4>>), Failure> {
    let mut pos = vec![Vec4::ZERO; table.samples];
    let mut vel = derivatives.then(|| vec![Vec4::ZERO; table.samples]);
    let note = |s: String| {
        if !quiet {
            super::note(s);
        }
    };
    let gpu = match backend {
        Backend::Cpu => None,
        Backend::Gpu => Some(GpuContext::new(GpuOptions::default()).map_err(|e| Failure(format!("--backend gpu: {e}")))?),
        Backend::Auto if table.samples < AUTO_GPU_MIN_SAMPLES => {
            note(format!("backend cpu: {} samples are too few to gain from the GPU (below {AUTO_GPU_MIN_SAMPLES})", table.samples));
            None
        }
        Backend::Auto => match GpuContext::new(GpuOptions::default()) {
            Ok(c) => Some(c),
            Err(e) => {
                note(format!("backend cpu: {e}"));
                None
            }
        },
    };
    match gpu {
        Some(mut ctx) => {
            let i = ctx.adapter_info();
            let hint = if i.device_type == wgpu::DeviceType::Cpu { "; it is a CPU rasterizer, so --backend cpu is faster here" } else { "" };
            note(format!("backend gpu: {} ({:?}, {:?}) for {} samples{hint}", i.name, i.device_type, i.backend, table.samples));
            ctx.evaluate(table, &mut pos, vel.as_deref_mut())?;
        }
        None => {
            if backend == Backend::Cpu {
                note(format!("backend cpu ({} threads) for {} samples", rayon::current_num_threads(), table.samples));
            }
            cpu::evaluate(table, &mut pos, vel.as_deref_mut())?;
        }
    }
    Ok((pos, vel))
}

/// Refuses a job whose samples alone would not fit in the memory this
/// process may still allocate (MemAvailable, RLIMIT_AS, the cgroup's
/// limit), instead of letting the allocation abort the process.
fn check_memory(table: &SegmentTable, derivatives: bool) -> Result<(), Failure> {
    let need = table.samples as u64 * 16 * if derivatives { 2 } else { 1 };
    super::memory::check(need, &format!("the job's {} samples", table.samples)).map_err(|m| Failure(format!("{m}; lower samples_per_segment")))
}

pub fn run(a: EvalArgs) -> Result<(), Failure> {
    let mut progress = Progress::new(a.quiet);
    let loaded = load(&a.input, &a, &mut progress)?;
    let format = format_of(&a);
    let table = SegmentTable::from_curves(loaded.curves.iter().zip(loaded.samplings.iter().copied()))
        .map_err(|e| Failure(format!("{}: {e}", a.input.display())))?;
    check_memory(&table, a.derivatives).map_err(|Failure(m)| Failure(format!("{}: {m}", a.input.display())))?;
    progress.stage("evaluating", 1);
    let (pos, vel) = evaluate(&table, a.backend, a.derivatives, a.quiet)?;
    progress.inc(1);
    let tess = Tessellation { table: &table, positions: &pos, velocities: vel.as_deref() };
    tess.check_finite()?;
    progress.stage("writing", 1);
    let out = a.output.as_deref();
    let result = match format {
        Format::Csv => write_output(out, |w| output::write_csv(w, &tess)),
        Format::Json => write_output(out, |w| output::write_json(w, &tess)),
        Format::Bin => write_output(out, |w| output::write_bin(w, &tess)),
        Format::Ply => write_output(out, |w| output::write_ply(w, &tess)),
        Format::Obj => write_output(out, |w| output::write_obj(w, &tess)),
        Format::Hair => {
            let hair = to_hair(&loaded, &tess);
            write_output(out, |w| hair.write(w))
        }
    };
    progress.finish();
    result
}

/// The tessellated strands as a HAIR file; per-point arrays of a HAIR input
/// are interpolated linearly at each sample's position along its strand.
fn to_hair(loaded: &Loaded, tess: &Tessellation) -> HairFile {
    let counts: Vec<u32> = tess.table.curves.iter().map(|c| c.samples as u32).collect();
    let points: Vec<[f32; 3]> = tess.positions.iter().map(|p| [p.x, p.y, p.z]).collect();
    // The input point each sample corresponds to: u = segment + t, shifted
    // by one for open ends and wrapped for closed curves.
    let params: Vec<Vec<f64>> = (0..tess.table.curves.len())
        .map(|c| {
            let (offset, wraps) = loaded.specs[c].point_offset();
            let n = loaded.specs[c].points.len() as f64;
            tess.curve_samples(c)
                .map(|s| {
                    let x = offset as f64 + s.segment as f64 + s.t;
                    if wraps && x >= n { x - n } else { x }
                })
                .collect()
        })
        .collect();
    match &loaded.hair {
        Some(h) => h.resampled(counts, points, |s, j| params[s][j]),
        None => HairFile {
            strand_points: counts,
            points,
            thickness: None,
            transparency: None,
            colors: None,
            default_segments: 0,
            default_thickness: 1.0,
            default_transparency: 0.0,
            default_color: [1.0, 1.0, 1.0],
            info: [0; 88],
        },
    }
}
