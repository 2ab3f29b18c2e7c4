//! `splajn eval`: read curves, evaluate them on the chosen backend, write
//! the samples.

use std::path::{Path, PathBuf};

use clap::Args;
use splajn::batch::{Batch, CurveFailure, CurveLayout, CurveSource, Subset, Engine, FlatCurves, Spec, Specs, StreamError, StreamOptions, CHUNK_SAMPLES};
use splajn::gpu::{adapters, GpuContext, GpuOptions};
use splajn::io::encode::{self, Encoder, Precision, UsdCurves};
use splajn::io::meshes::{MeshFile, MeshFormat};
use splajn::io::widths::{Constant, PointWidths, Widths};
use splajn::mesh::Mesh;
use splajn::io::hair::{HairError, HairFile};
use splajn::io::rows::PointRows;
use splajn::io::spec::{self, CurveSpec, EndSpec, EndsSpec, Kind, OneOrMany, ParametrizationSpec, Periodic, SamplingSpec, SpecCurves};
use splajn::table::SegmentTable;
use splajn::{cpu, Points};
use glam::Vec4;
use sha2::{Digest, Sha256};

use super::output_file::{is_stdio, write_output};
use super::progress::Progress;
use crate::{Backend, Failure, Format, KindArg, PrecisionArg, UsdArg};

/// Below this many samples the GPU's fixed costs (device, upload,
/// submit-and-wait) outweigh what it saves (docs/gpu.md#lavapipe).
pub const AUTO_GPU_MIN_SAMPLES: usize = 1 << 17;

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct EvalArgs {
    /// Input: a JSON file of the contract (see the README) or a .hair
    /// file; `-` reads stdin (HAIR by its magic, else JSON).
    pub input: PathBuf,
    /// Output file; stdout when absent or `-`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Output format; by default from the output's extension, else csv.
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Where to evaluate.
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: Backend,
    /// Also write derivatives in the curve's parameter u: first
    /// (`--derivatives`, or `--derivatives 1`), or first and second
    /// (`--derivatives 2`; csv, json and bin).
    #[arg(long, value_name = "ORDER", num_args = 0..=1, default_missing_value = "1", value_parser = clap::value_parser!(u8).range(1..=2))]
    pub derivatives: Option<u8>,
    /// Also write each sample's rotation-minimising frame: unit tangent,
    /// normal and binormal (csv, json and bin; usda gets the ribbon normals
    /// they give as its `normals`; docs/math.md#frames).
    #[arg(long)]
    pub frames: bool,
    /// Write a mesh per curve instead of its samples, to ply or obj:
    /// `ribbon` (a strip of the curve's width along its frames' normal, or
    /// facing --view) or `tube[:SIDES]` (a swept circle of the width as
    /// diameter, 8 sides by default; docs/math.md#meshes).
    #[arg(long, value_name = "ribbon|tube[:SIDES]", value_parser = parse_mesh)]
    pub mesh: Option<splajn::mesh::Mesh>,
    /// --mesh ribbon: face this direction X,Y,Z instead of lying along the
    /// frames' normal (camera-facing ribbons).
    // (`-1,0,0` is not a number, which is all allow_negative_numbers lets through.)
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_view, requires = "mesh", allow_hyphen_values = true)]
    pub view: Option<glam::Vec3>,
    /// --mesh: every curve's width W, instead of the input's widths.
    #[arg(long, value_name = "W", requires = "mesh")]
    pub width: Option<f64>,
    /// PLY: write ASCII instead of binary little-endian.
    #[arg(long)]
    pub ascii: bool,
    /// usda: tessellated linear curves, exact cubic Bézier curves, or the input points as pinned Catmull–Rom.
    #[arg(long, value_enum)]
    pub usd: Option<UsdArg>,
    /// Add the input's widths (JSON "widths", .hair thickness) as a column of csv, json, bin or ply.
    #[arg(long)]
    pub widths: bool,
    /// f64: the f64 reference evaluation on the CPU, written as f64 (csv, json, bin).
    #[arg(long, value_enum, default_value = "f32")]
    pub precision: PrecisionArg,
    /// No progress bar and no backend note on stderr.
    #[arg(short, long)]
    pub quiet: bool,
    /// HAIR input: the spline kind of every strand [default: catmull-rom].
    #[arg(long, value_enum)]
    pub kind: Option<KindArg>,
    /// HAIR input: samples per segment [default: 8].
    #[arg(long, conflicts_with_all = ["arc_length", "spacing", "tolerance"])]
    pub samples: Option<u32>,
    /// HAIR input: N samples equally spaced along each strand instead of
    /// --samples per segment.
    #[arg(long, value_name = "N", conflicts_with_all = ["spacing", "tolerance"])]
    pub arc_length: Option<u32>,
    /// HAIR input: a sample every D along each strand (and its end)
    /// instead of --samples per segment.
    #[arg(long, value_name = "D", conflicts_with = "tolerance")]
    pub spacing: Option<f64>,
    /// HAIR input: each segment's samples for a chord error of at most EPS
    /// (adaptive; docs/math.md#adaptive) instead of --samples per segment.
    #[arg(long, value_name = "EPS")]
    pub tolerance: Option<f64>,
    /// HAIR input, with --tolerance: at most M samples per segment (default 256).
    #[arg(long, value_name = "M", requires = "tolerance")]
    pub max_per_segment: Option<u32>,
    /// HAIR input: tension (cardinal, kochanek-bartels).
    #[arg(long)]
    pub tension: Option<f64>,
    /// HAIR input: bias (kochanek-bartels).
    #[arg(long)]
    pub bias: Option<f64>,
    /// HAIR input: continuity (kochanek-bartels).
    #[arg(long)]
    pub continuity: Option<f64>,
    /// HAIR input: knot spacing of hermite, cardinal and catmull-rom (uniform, centripetal, chordal, or the exponent alpha in [0, 1]).
    #[arg(long, value_parser = parametrization)]
    pub parametrization: Option<ParametrizationSpec>,
    /// HAIR input: ends of cardinal, catmull-rom, kochanek-bartels (open, duplicate, reflected, relaxed, bessel), or START,END for different ones.
    #[arg(long, value_parser = ends)]
    pub ends: Option<EndsSpec>,
    /// HAIR input: start condition of hermite (natural, quadratic, not-a-knot, bessel).
    #[arg(long, value_parser = named::<EndSpec>)]
    pub start: Option<EndSpec>,
    /// HAIR input: end condition of hermite.
    #[arg(long, value_parser = named::<EndSpec>)]
    pub end: Option<EndSpec>,
    /// HAIR input: close every strand.
    #[arg(long)]
    pub closed: bool,
    /// Evaluate only curves (strands) START … START+COUNT−1 of the input:
    /// one shard of a job split across processes or machines. CSV's `curve`
    /// column and OBJ's polyline names keep the input's curve index; the
    /// other formats write a file of the range's curves alone, which the
    /// manifest places in the whole.
    #[arg(long, value_name = "START:COUNT", value_parser = parse_curves)]
    pub curves: Option<CurveRange>,
    /// Also write a JSON manifest of the output: the range, the sample
    /// counts, the bytes and the SHA-256 of what was written.
    #[arg(long, value_name = "FILE.json")]
    pub manifest: Option<PathBuf>,
    /// Leave invalid curves out (each keeps its index, with no samples),
    /// name them on stderr (the first 20; --report lists all) and exit 3
    /// when any was; without it an invalid curve stops the run (one that
    /// does not parse is found first, then bad fields, then the rest in
    /// curve order).
    #[arg(long)]
    pub keep_going: bool,
    /// With --keep-going: write every invalid curve (index, reason) to this JSON file.
    #[arg(long, value_name = "FILE.json", requires = "keep_going")]
    pub report: Option<PathBuf>,
}

/// `--mesh ribbon` or `--mesh tube[:SIDES]`.
fn parse_mesh(s: &str) -> Result<splajn::mesh::Mesh, String> {
    use splajn::mesh::{Mesh, DEFAULT_SIDES, MAX_SIDES, MIN_SIDES};
    match s.split_once(':') {
        None if s == "ribbon" => Ok(Mesh::Ribbon { view: None }),
        None if s == "tube" => Ok(Mesh::Tube { sides: DEFAULT_SIDES }),
        Some(("tube", n)) => match n.trim().parse::<u32>() {
            Ok(sides) if (MIN_SIDES..=MAX_SIDES).contains(&sides) => Ok(Mesh::Tube { sides }),
            _ => Err(format!("tube sides {n:?} must be an integer from {MIN_SIDES} to {MAX_SIDES}")),
        },
        _ => Err(format!("{s:?} is not ribbon or tube[:SIDES]")),
    }
}

/// `--view X,Y,Z`: three finite numbers, not all zero; a direction,
/// normalised in f64 (scaled by its largest component first), so that any
/// length will do: as f32, 1e20,1e20,1e20 squared to infinity and the
/// ribbons lay along the frames instead, and 1e-40,… was taken as zero.
fn parse_view(s: &str) -> Result<glam::Vec3, String> {
    let v: Vec<f64> = s.split(',').map(|x| x.trim().parse::<f64>().map_err(|_| format!("{x:?} in {s:?} is not a number"))).collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if [x, y, z].iter().all(|c| c.is_finite()) && [x, y, z] != [0.0; 3] => {
            let v = glam::DVec3::new(x, y, z);
            Ok((v / v.abs().max_element()).normalize().as_vec3())
        }
        [_, _, _] => Err(format!("{s:?} must be finite and not zero")),
        _ => Err(format!("{s:?} is not X,Y,Z")),
    }
}

/// `--curves START:COUNT`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CurveRange {
    pub start: usize,
    pub count: usize,
}

fn parse_curves(s: &str) -> Result<CurveRange, String> {
    let (a, b) = s.split_once(':').ok_or_else(|| format!("{s:?} is not START:COUNT"))?;
    let num = |x: &str, what: &str| x.trim().parse::<usize>().map_err(|_| format!("{what} {x:?} in {s:?} is not a non-negative integer"));
    let (start, count) = (num(a, "START")?, num(b, "COUNT")?);
    start.checked_add(count).ok_or_else(|| format!("{s:?}: START + COUNT overflows"))?;
    Ok(CurveRange { start, count })
}

/// A `Write` that counts and hashes (SHA-256) what goes through it, for the manifest.
struct Hashing<'a> {
    inner: &'a mut dyn std::io::Write,
    /// None when no manifest is asked for (the digest costs about 1 ns a byte).
    hasher: Option<Sha256>,
    bytes: u64,
}

impl std::io::Write for Hashing<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        if let Some(h) = &mut self.hasher {
            h.update(&buf[..n]);
        }
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// What `--manifest` records about one output.
struct Manifest {
    bytes: u64,
    sha256: String,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// One curve of an input as `plot` builds it: its spec (a .hair strand's
/// as a JSON curve, its thickness as widths), its construction and plan,
/// and its points, checked.
pub struct InputCurve<'a> {
    pub spec: std::borrow::Cow<'a, CurveSpec>,
    pub built: Spec,
    pub points: Points,
}

// The HAIR options' parsers, for clap: a bad value is a usage error
// (exit 2) before the input is read, as for the options clap knows the
// values of, and clap names the option.

/// A name of the JSON contract's (`--start`, `--end`).
fn named<T: serde::de::DeserializeOwned>(value: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(value.to_string())).map_err(|_| format!("{value:?} is not one of the accepted values (see --help)"))
}

/// `--ends`: one name for both ends, or `START,END`.
fn ends(value: &str) -> Result<EndsSpec, String> {
    match value.split(',').collect::<Vec<_>>()[..] {
        [both] => named(both),
        [start, end] => Ok(EndsSpec::PerEnd { start: named(start.trim())?, end: named(end.trim())? }),
        _ => Err(format!("takes one end, or START,END; not {value:?}")),
    }
}

/// `--parametrization`: a name, or the exponent alpha.
fn parametrization(value: &str) -> Result<ParametrizationSpec, String> {
    match value.parse::<f64>() {
        Ok(alpha) => Ok(ParametrizationSpec::Alpha(alpha)),
        Err(_) => named(value),
    }
}

/// `--samples` of HAIR input when none is given.
const HAIR_SAMPLES: u32 = 8;

/// The HAIR options that say where each strand is sampled (of [`hair_options`]).
const SAMPLING_OPTIONS: [&str; 5] = ["--samples", "--arc-length", "--spacing", "--tolerance", "--max-per-segment"];

/// The options that say how to read a HAIR file's strands, by name, where
/// given: a JSON file's curves carry their own, so there they are errors.
fn hair_options(a: &EvalArgs) -> Vec<&'static str> {
    let given = [
        ("--kind", a.kind.is_some()),
        ("--samples", a.samples.is_some()),
        ("--arc-length", a.arc_length.is_some()),
        ("--spacing", a.spacing.is_some()),
        ("--tolerance", a.tolerance.is_some()),
        ("--max-per-segment", a.max_per_segment.is_some()),
        ("--tension", a.tension.is_some()),
        ("--bias", a.bias.is_some()),
        ("--continuity", a.continuity.is_some()),
        ("--parametrization", a.parametrization.is_some()),
        ("--ends", a.ends.is_some()),
        ("--start", a.start.is_some()),
        ("--end", a.end.is_some()),
        ("--closed", a.closed),
    ];
    given.into_iter().filter(|g| g.1).map(|g| g.0).collect()
}

fn hair_template(a: &EvalArgs) -> Result<CurveSpec, Failure> {
    let kind = match a.kind.unwrap_or(KindArg::CatmullRom) {
        KindArg::Hermite => Kind::Hermite,
        KindArg::HermiteLocal => return Err(Failure("--kind hermite-local needs r0 and r1 per curve; use JSON input for it".into())),
        KindArg::Cardinal => Kind::Cardinal,
        KindArg::CatmullRom => Kind::CatmullRom,
        KindArg::KochanekBartels => Kind::KochanekBartels,
    };
    Ok(CurveSpec {
        points: PointRows::default(),
        kind,
        samples_per_segment: (a.arc_length.is_none() && a.spacing.is_none() && a.tolerance.is_none()).then_some(a.samples.unwrap_or(HAIR_SAMPLES)),
        sampling: match (a.arc_length, a.spacing, a.tolerance) {
            (Some(n), _, _) => Some(SamplingSpec::ArcLength(n)),
            (None, Some(d), _) => Some(SamplingSpec::Spacing(d)),
            (None, None, Some(eps)) => Some(SamplingSpec::Tolerance { eps, max_per_segment: a.max_per_segment }),
            (None, None, None) => None,
        },
        start: a.start.clone(),
        end: a.end.clone(),
        periodic: None::<Periodic>,
        closed: a.closed,
        r0: None,
        r1: None,
        tension: a.tension.map(OneOrMany::One),
        bias: a.bias.map(OneOrMany::One),
        continuity: a.continuity.map(OneOrMany::One),
        ends: a.ends.clone(),
        parametrization: a.parametrization.clone(),
        knots: None,
        widths: None,
        normal: None,
    })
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

fn is_hair_name(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("hair"))
}

/// A read input: the curves as a batch source, in flat arrays where the
/// format has them (`.hair`), and what output formats need from it.
// One value a run: the size of its largest variant costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum Input {
    /// A `.hair` file: one spec for every strand.
    Hair { file: HairFile, spec: Spec, template: CurveSpec },
    /// The JSON contract, and with `--keep-going` the error of each curve
    /// that did not parse, in its place (a stand-in curve there).
    Json(Vec<CurveSpec>, Vec<Option<String>>),
}

impl Input {
    /// How many curves (strands) the input has.
    pub fn curve_count(&self) -> usize {
        match self {
            Input::Hair { file, .. } => file.strand_points.len(),
            Input::Json(specs, _) => specs.len(),
        }
    }

    /// How many points curve (strand) `i` has.
    pub fn point_count(&self, i: usize) -> usize {
        match self {
            Input::Hair { file, .. } => file.strand_points[i] as usize,
            Input::Json(specs, _) => specs[i].points.len(),
        }
    }

    /// Each curve built in turn (for `plot`), the errors naming the file
    /// `path`: one at a time, so that a caller keeps only what it draws
    /// (every strand of a .hair file made an f64 spec at once took 20 times
    /// the file's size).
    pub fn curves<'a>(&'a self, path: &'a Path) -> impl Iterator<Item = Result<InputCurve<'a>, Failure>> + 'a {
        use std::borrow::Cow;
        let specs: Box<dyn Iterator<Item = Cow<'a, CurveSpec>> + 'a> = match self {
            Input::Json(specs, _) => Box::new(specs.iter().map(Cow::Borrowed)),
            Input::Hair { file: hair, template, .. } => {
                let mut first = 0;
                Box::new(hair.strands().map(move |s| {
                    let widths = match &hair.thickness {
                        Some(t) => OneOrMany::Many(t[first..first + s.len()].iter().map(|&w| f64::from(w)).collect()),
                        None => OneOrMany::One(f64::from(hair.default_thickness)),
                    };
                    first += s.len();
                    Cow::Owned(CurveSpec { points: PointRows::from_flat(3, s.iter().flatten().map(|&x| f64::from(x)).collect()), widths: Some(widths), ..template.clone() })
                }))
            }
        };
        specs.enumerate().map(move |(i, spec)| {
            let file = path.display();
            let built = spec.spec(i).map_err(|e| Failure(format!("{file}: {e}")))?;
            let points = spec.points.points().map_err(|e| Failure(format!("{file}: {}", e.in_curve(i))))?;
            Ok(InputCurve { spec, built, points })
        })
    }
}

/// The input's name in messages: its path, or `stdin` for `-`.
fn input_name(path: &Path) -> String {
    if is_stdio(path) {
        "stdin".into()
    } else {
        path.display().to_string()
    }
}

/// Reads `path`, naming the file in every error.
pub fn read(path: &Path, a: &EvalArgs) -> Result<Input, Failure> {
    let file = input_name(path);
    let cannot = |e: std::io::Error| Failure(format!("{file}: cannot read: {e}"));
    // A .hair file (by name, or by its magic) is read straight into its
    // arrays; anything else whole, as JSON.
    let mut hair = None;
    let mut bytes = Vec::new();
    // Read by `read_sniffed`, which stops a sniff's worth past where a HAIR
    // file's sizes end.
    let mut streamed = false;
    if is_stdio(path) {
        // Redirected from a regular file (`- < curves.json`), read whole as
        // the file by its name is (the stream's syntax check as it arrives
        // took a 64 MB file's read from 0.5 s to 0.9 s).
        (bytes, streamed) = match stdin_file() {
            Some(f) => read_whole_or_sniffed(&f),
            None => read_sniffed(std::io::stdin().lock()).map(|b| (b, true)),
        }
        .map_err(cannot)?;
        // Closed or empty: said so, not taken for JSON (whose errors then
        // spoke of the options or of an early end).
        if bytes.is_empty() {
            return Err(Failure(format!("{file}: nothing to read (stdin is closed or empty)")));
        }
        if bytes.starts_with(b"HAIR") {
            hair = Some(HairFile::parse(&bytes));
        }
    } else if is_hair_name(path) && {
        // (A size of 0 may be a file the kernel makes as it is read, /proc's.)
        let meta = std::fs::metadata(path).map_err(cannot)?;
        meta.is_file() && meta.len() > 0
    } {
        let mut f = std::fs::File::open(path).map_err(cannot)?;
        let len = f.metadata().map_err(cannot)?.len();
        hair = Some(HairFile::read(&mut f, len));
    } else {
        (bytes, streamed) = read_whole_or_sniffed(&std::fs::File::open(path).map_err(cannot)?).map_err(cannot)?;
        if bytes.starts_with(b"HAIR") || is_hair_name(path) {
            hair = Some(HairFile::parse(&bytes));
        }
    }
    if let Some(hair) = hair {
        let hair = hair.map_err(|e| match e {
            // A stream is read no further than the header's sizes and a
            // sniff's worth (`read_sniffed`): how many more follow is not known.
            HairError::TrailingBytes { extra, strands, points } if streamed && extra > SNIFF_BYTES as u64 => {
                Failure(format!("{file}: more than {SNIFF_BYTES} bytes after the last array (the header says {strands} strands, {points} points; a stream is read no further); the file may be damaged or its counts wrong"))
            }
            e => Failure(format!("{file}: {e}")),
        })?;
        let template = hair_template(a)?;
        // The options, not a strand, are at fault: the reason alone.
        let spec = template.spec(0).map_err(|e| Failure(format!("{file}: the options for its strands: {}", as_flags(&e.reason().to_string()))))?;
        // The checks only a curve makes (a tension's scale, alpha's range)
        // and the table builder's (the shape options scale the segments,
        // which must fit f32) on a strand of unit size: a bad option is one
        // error, not every strand's (with --keep-going, every strand left out).
        spec.probe(3).map_err(|e| match e {
            splajn::SplineError::Overflow { value, .. } => {
                // (Short: the values that overflow are huge.)
                let given: Vec<String> = [("--tension", a.tension), ("--bias", a.bias), ("--continuity", a.continuity)].iter().filter_map(|(name, v)| Some(format!("{name} {}", splajn::error::num((*v)?)))).collect();
                Failure(format!("{file}: the options for its strands: {} f32 in the segments of a strand of unit size (they hold {value:e})", splajn::error::agreeing(&given, "they", "overflow")))
            }
            e => Failure(format!("{file}: the options for its strands: {e}")),
        })?;
        Ok(Input::Hair { file: hair, spec, template })
    } else {
        let given = hair_options(a);
        if !given.is_empty() {
            return Err(Failure(format!(
                "{file}: {} {} to .hair input; a JSON file's curves carry their own (\"kind\", \"samples_per_segment\", \"sampling\", … per curve)",
                given.join(", "),
                if given.len() == 1 { "applies" } else { "apply" }
            )));
        }
        let text = std::str::from_utf8(&bytes).map_err(|e| Failure(format!("{file}: not UTF-8 JSON: {e}")))?;
        // A byte-order mark, which some editors write, is not JSON's.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        if a.keep_going {
            let each = spec::parse_each(text).map_err(|e| Failure(format!("{file}: {e}")))?;
            let unparsed = each.iter().map(|c| c.as_ref().err().cloned()).collect();
            return Ok(Input::Json(each.into_iter().map(|c| c.unwrap_or_else(|_| CurveSpec::stand_in())).collect(), unparsed));
        }
        Ok(Input::Json(spec::parse(text).map_err(|e| Failure(format!("{file}: {e}")))?.curves, Vec::new()))
    }
}

/// Bytes read before [`read_sniffed`] judges its input by them.
const SNIFF_BYTES: usize = 64 * 1024;

/// Standard input as a file of its own (the same open file), where the
/// platform says what it is.
fn stdin_file() -> Option<std::fs::File> {
    #[cfg(unix)]
    {
        use std::os::fd::AsFd as _;
        std::io::stdin().as_fd().try_clone_to_owned().ok().map(std::fs::File::from)
    }
    #[cfg(not(unix))]
    None
}

/// All of `file` where it is a regular file; a device or a pipe (no size
/// to read to) by [`read_sniffed`], which the `true` says.
fn read_whole_or_sniffed(mut file: &std::fs::File) -> std::io::Result<(Vec<u8>, bool)> {
    use std::io::Read as _;
    if file.metadata()?.is_file() {
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)?;
        return Ok((bytes, false));
    }
    Ok((read_sniffed(file)?, true))
}

/// All of `r`, unless its first byte past white space (and a byte-order
/// mark) can start neither a JSON object nor a HAIR file's magic: then
/// only what the first reads gave, which the parser rejects by its start.
/// (`/dev/zero` or `/dev/urandom` as input were read until memory ran out.)
fn read_sniffed(mut r: impl std::io::Read) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let mut bytes = Vec::new();
    loop {
        let before = bytes.len();
        r.by_ref().take(SNIFF_BYTES as u64).read_to_end(&mut bytes)?;
        if bytes.len() == before {
            return Ok(bytes);
        }
        const BOM: &[u8] = b"\xef\xbb\xbf";
        let text = bytes.strip_prefix(BOM).unwrap_or(&bytes);
        let start = text.iter().position(|b| !b.is_ascii_whitespace()).map(|i| &text[i..]);
        // What may still become a magic or a mark: read on.
        let partly = |whole: &[u8]| bytes.len() < whole.len() && whole.starts_with(&bytes);
        match start {
            Some(s) if s.starts_with(b"{") => break,
            _ if bytes.starts_with(b"HAIR") => break,
            // Only white space so far, or the start of a magic or a mark.
            None => continue,
            _ if partly(b"HAIR") || partly(BOM) => continue,
            Some(_) => return Ok(bytes),
        }
    }
    if bytes.starts_with(b"HAIR") {
        // No further than the header's sizes and a sniff's worth more: the
        // parser counts bytes after the last array, up to that many.
        if bytes.len() < splajn::io::hair::HEADER {
            r.by_ref().take((splajn::io::hair::HEADER - bytes.len()) as u64).read_to_end(&mut bytes)?;
        }
        if let Some(len) = HairFile::length_from_header(&bytes) {
            r.take((len + SNIFF_BYTES as u64 + 1).saturating_sub(bytes.len() as u64)).read_to_end(&mut bytes)?;
        }
        return Ok(bytes);
    }
    // JSON, parsed as it arrives: a stream that stops being JSON (`{` and
    // then `/dev/zero`) is not read on to an end that never comes. The
    // syntax alone; the bytes read are parsed again in full.
    let head = std::mem::take(&mut bytes);
    const BOM: &[u8] = b"\xef\xbb\xbf";
    let json = head.strip_prefix(BOM).unwrap_or(&head);
    let mut tee = Tee { r, seen: Vec::new() };
    let syntax = {
        let mut de = serde_json::Deserializer::from_reader(std::io::BufReader::with_capacity(SNIFF_BYTES, json.chain(&mut tee)));
        <serde::de::IgnoredAny as serde::Deserialize>::deserialize(&mut de).and_then(|_| de.end())
    };
    let mut bytes = head;
    bytes.append(&mut tee.seen);
    if let Err(e) = syntax {
        if e.is_io() {
            return Err(e.into());
        }
        // The bytes up to the error and a buffer's worth after it, which
        // may end inside a character: cut back to whole ones, so the
        // parser gives the same error as on the whole stream.
        if let Err(cut) = std::str::from_utf8(&bytes) {
            if cut.error_len().is_none() {
                bytes.truncate(cut.valid_up_to());
            }
        }
    }
    Ok(bytes)
}

/// A reader that keeps a copy of what it reads.
struct Tee<R> {
    r: R,
    seen: Vec<u8>,
}

impl<R: std::io::Read> std::io::Read for Tee<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.r.read(buf)?;
        self.seen.extend_from_slice(&buf[..n]);
        Ok(n)
    }
}

/// A JSON curve's reason in the command's words, for a `.hair` file's
/// options: `"tension" does not apply to kind "hermite"` is what
/// `--tension` and `--kind hermite` did (the fields' names are the JSON
/// contract's; found by a hostile sweep).
fn as_flags(reason: &str) -> String {
    let mut out = reason.to_string();
    for name in ["tension", "bias", "continuity", "parametrization", "ends", "start", "end", "closed"] {
        out = out.replace(&format!("\"{name}\""), &format!("--{name}"));
    }
    // The sampling plan's field, named bare by the library.
    out = out.replace("max_per_segment", "--max-per-segment");
    // `kind "hermite"`: the kind's name in quotes after the word.
    while let Some(at) = out.find("kind \"") {
        let rest = &out[at + 6..];
        let Some(close) = rest.find('"') else { break };
        out = format!("{}--kind {}{}", &out[..at], &rest[..close], &rest[close + 1..]);
    }
    out
}

/// The output's format: `--format`, else `-o`'s extension, else csv. An
/// output named for a format that splajn does not write (binary USD,
/// Alembic), which csv would have gone to under that name, is refused: a
/// groom meant for a renderer came out as text under a `.usd` name.
fn format_of(a: &EvalArgs) -> Result<Format, Failure> {
    if let Some(f) = a.format {
        return Ok(f);
    }
    let ext = a.output.as_ref().and_then(|p| p.extension()).map(|e| e.to_string_lossy().to_lowercase());
    let unwritten = match ext.as_deref() {
        Some("json") => return Ok(Format::Json),
        Some("bin") => return Ok(Format::Bin),
        Some("ply") => return Ok(Format::Ply),
        Some("obj") => return Ok(Format::Obj),
        Some("hair") => return Ok(Format::Hair),
        Some("usda") => return Ok(Format::Usda),
        Some("usd" | "usdc" | "usdz") => "binary USD; splajn writes USD as text, .usda",
        Some("abc") => "Alembic, which splajn does not write (.usda, .hair and .ply are read by the same tools)",
        _ => return Ok(Format::Csv),
    };
    let path = a.output.as_ref().expect("an extension is an output's");
    Err(Failure(format!("{}: .{} is {unwritten}; name the file for a format splajn writes, or give --format (nothing was written)", path.display(), ext.unwrap_or_default())))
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
    match backend {
        Backend::Cpu => {
            let threads = rayon::current_num_threads();
            note(format!("backend cpu ({threads} thread{}) for {samples} samples", if threads == 1 { "" } else { "s" }));
            Ok(None)
        }
        Backend::Gpu => {
            let ctx = GpuContext::new(GpuOptions::default()).map_err(|e| Failure(format!("--backend gpu: {e}")))?;
            gpu_note(&ctx);
            Ok(Some(ctx))
        }
        Backend::Auto if samples < AUTO_GPU_MIN_SAMPLES as u64 => {
            note(format!("backend cpu: {samples} {} too few to gain from the GPU (below {AUTO_GPU_MIN_SAMPLES})", if samples == 1 { "sample is" } else { "samples are" }));
            Ok(None)
        }
        Backend::Auto => {
            if let Some(why) = auto_refuses_gpu() {
                note(format!("backend cpu: {why}"));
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

/// Why `--backend auto` would use the CPU path for a job of any size, or
/// `None` if it tries the GPU from [`AUTO_GPU_MIN_SAMPLES`] samples (for
/// `eval` and for `info`, which says what `eval` would do).
pub fn auto_refuses_gpu() -> Option<String> {
    let named = std::env::var("WGPU_ADAPTER_NAME").is_ok_and(|n| !n.is_empty());
    if !named && !may_have_hardware_gpu() {
        return Some("no hardware GPU here (lavapipe, if installed, is slower than the CPU path; --backend gpu uses it)".into());
    }
    let hardware = named || adapters().iter().any(|a| a.device_type != wgpu::DeviceType::Cpu);
    (!hardware).then(|| "only CPU rasterizers found, which are slower than the CPU path (--backend gpu uses them)".into())
}

/// Samples per chunk on the GPU: large enough that each submit-and-wait
/// (about 0.1 ms on lavapipe) is small beside the chunk's work.
const GPU_CHUNK_SAMPLES: usize = 1 << 18;

/// Refuses a job whose chunks in flight would not fit in the memory this
/// process may still allocate (MemAvailable, RLIMIT_AS, the cgroup's
/// limit), instead of letting an allocation abort the process. Streaming
/// keeps a few chunks per thread in flight, whatever the job's size, and
/// never more than the job has.
fn check_memory(batch: &Batch<'_>, options: &StreamOptions, encoded_per_sample: u64) -> Result<(), Failure> {
    // Positions (and derivatives) as vec4, frames, and the encoded bytes,
    // for each sample in flight.
    let in_flight = batch.samples_in_flight(options);
    let (chunks, chunk) = (Batch::chunks_in_flight() as u64, options.chunk_samples as u64);
    let need = in_flight.saturating_mul(16 * (1 + u64::from(options.derivatives || options.frames) + u64::from(options.second_derivatives)) + 48 * u64::from(options.frames) + encoded_per_sample);
    let what = if in_flight < chunks.saturating_mul(chunk) { format!("the job's {in_flight} samples in flight") } else { format!("{chunks} chunks of {chunk} samples in flight") };
    super::memory::check(need, &what).map_err(Failure)
}

/// The curves of an input of `total` that a run reads: the shard's
/// (`--curves`, clamped: a shard past the end is refused later), from the
/// first with `--manifest`, which counts the samples before the shard.
fn read_curves(a: &EvalArgs, total: usize) -> std::ops::Range<usize> {
    match a.curves {
        Some(CurveRange { start, count }) => {
            let end = start.saturating_add(count).min(total);
            (if a.manifest.is_some() { 0 } else { start.min(end) })..end
        }
        None => 0..total,
    }
}

/// Runs `eval`; returns the number of curves left out (by `--keep-going`).
pub fn run(a: EvalArgs) -> Result<usize, Failure> {
    check_paths(&a)?;
    // (Before the input is read: a name refused wastes no work.)
    let format = format_of(&a)?;
    let mut progress = Progress::new(a.quiet);
    let input = read(&a.input, &a)?;
    let file = input_name(&a.input);
    let json_specs;
    let hair_flat;
    // What the input calls its curves: a HAIR file's are strands.
    let (whole, unit, hair): (Box<dyn CurveSource + '_>, &str, Option<&HairFile>) = match &input {
        Input::Hair { file: h, spec, .. } => {
            hair_flat = bytemuck::cast_slice::<[f32; 3], f32>(&h.points);
            let curves = FlatCurves::new(hair_flat, 3, &h.strand_points, Specs::One(spec)).map_err(|e| Failure(format!("{file}: {e}")))?;
            (Box::new(curves), "strand", Some(h))
        }
        Input::Json(curves, unparsed) => {
            // With --keep-going a curve whose fields are invalid is left
            // out like one whose math fails.
            // Without it, the curves this run reads must be valid: a
            // shard's, and with --manifest those before it too (their
            // samples come first); an error elsewhere fails the shards that
            // hold it, not every shard.
            let checked = read_curves(&a, curves.len());
            let specs = if a.keep_going { SpecCurves::keep_going_after(curves, unparsed) } else { SpecCurves::checking(curves, checked) };
            json_specs = specs.map_err(|e| Failure(format!("{file}: {e}")))?;
            (Box::new(json_specs), "curve", None)
        }
    };
    // The shard: a range of the input's curves, evaluated as a batch of its own.
    let total = whole.len();
    let range = match a.curves {
        Some(CurveRange { start, count }) if start + count > total => {
            return Err(Failure(format!("{file}: --curves {start}:{count} ends at {}, past the input's {total} {unit}{}", start + count, if total == 1 { "" } else { "s" })));
        }
        Some(CurveRange { start, count }) => start..start + count,
        None => 0..total,
    };
    let source = Subset::new(whole.as_ref(), range.clone()).map_err(|e| Failure(format!("{file}: {e}")))?;
    let global = |e: splajn::SplineError| source.source_error(e);
    // With --keep-going an invalid curve stays in the output's indices
    // with no samples, and is reported; without it, it stops the run.
    let keep_going = a.keep_going;
    fn open<'s>(s: &'s dyn CurveSource, keep_going: bool) -> splajn::Result<(Batch<'s>, Vec<CurveFailure>)> {
        if keep_going {
            Batch::keep_going(s)
        } else {
            Batch::new(s).map(|b| (b, Vec::new()))
        }
    }
    let (mut batch, failures) = open(&source, keep_going).map_err(|e| Failure(format!("{file}: {}", in_unit(unit, &global(e).to_string()))))?;
    let precision = match a.precision {
        PrecisionArg::F32 => Precision::F32,
        PrecisionArg::F64 => Precision::F64,
    };
    // The formats that hold numbers: f64, second derivatives and frames.
    let numbers = matches!(format, Format::Csv | Format::Json | Format::Bin);
    if precision == Precision::F64 && !numbers {
        return Err(Failure(format!("--precision f64 writes csv, json or bin; {} holds f32", format_name(format))));
    }
    if a.ascii && format != Format::Ply {
        return Err(Failure(format!("--ascii applies to ply output, not {}", format_name(format))));
    }
    // The HAIR options given that say where to sample.
    let sampling_given: Vec<&str> = if hair.is_some() { hair_options(&a).into_iter().filter(|o| SAMPLING_OPTIONS.contains(o)).collect() } else { Vec::new() };
    let usd = match (a.usd, format) {
        (Some(_), f) if f != Format::Usda => return Err(Failure(format!("--usd applies to usda output, not {}", format_name(f)))),
        // The options that say where to sample would do nothing.
        (Some(UsdArg::Exact | UsdArg::CatmullRom), _) if !sampling_given.is_empty() => {
            let given = &sampling_given;
            let (does, it) = if given.len() == 1 { ("does", "it") } else { ("do", "them") };
            return Err(Failure(format!("{file}: --usd exact and catmull-rom write the strands' curves themselves, which {} {does} not change; leave {it} out, or use --usd linear", given.join(", "))));
        }
        (Some(UsdArg::Exact | UsdArg::CatmullRom), _) if batch.layout().planned => {
            let i = (0..source.len()).find(|&i| source.spec(i).sampling.uniform_sampling().is_none()).unwrap_or(0);
            return Err(Failure(format!("{file}: --usd exact and catmull-rom write the curves themselves, which a sampling plan does not change; {unit} {} has one (give it samples_per_segment, or use --usd linear)", range.start + i)));
        }
        (Some(UsdArg::Exact), _) => UsdCurves::Bezier,
        (Some(UsdArg::CatmullRom), _) => {
            // USD's pinned Catmull–Rom is Catmull–Rom with duplicated ends.
            if let Some(i) = (0..source.len()).find(|&i| !source.spec(i).spline.is_catmull_rom()) {
                return Err(Failure(format!("{file}: --usd catmull-rom writes Catmull–Rom curves with duplicated ends (USD's pinned Catmull–Rom); {unit} {} is not one (--usd exact writes any curve)", range.start + i)));
            }
            UsdCurves::CatmullRom
        }
        _ => UsdCurves::Linear,
    };
    let d = a.derivatives.is_some();
    let d2 = a.derivatives == Some(2);
    // Frames go to the numbers' formats, and to usda as the linear curves' normals.
    let usda_normals = a.frames && format == Format::Usda && usd == UsdCurves::Linear;
    if a.frames && a.mesh.is_none() && !usda_normals && (!numbers || precision == Precision::F64) {
        let why = if format == Format::Usda { "--usd exact or catmull-rom (usda gets the tessellated curves' frames as normals)".to_string() } else if precision == Precision::F64 { format!("{} with --precision f64", format_name(format)) } else { format_name(format).to_string() };
        return Err(Failure(format!("--frames writes the f32 samples' frames to csv, json or bin, or their normals to usda; not {why}")));
    }
    // (A mesh refuses them below, with its other options.) Ignored, they
    // were recorded in the manifest all the same.
    if d && !numbers && a.mesh.is_none() {
        let which = if d2 { "second derivatives" } else { "derivatives" };
        return Err(Failure(format!("--derivatives writes csv, json or bin; {} has no {which}", format_name(format))));
    }
    let offset = match &input {
        Input::Hair { template, .. } => template.point_offset(),
        Input::Json(..) => (0, false),
    };
    // The shard's strands read their attributes from the input's.
    let strands = || {
        let mut h = encode::Hair::new(hair, offset);
        if hair.is_some() {
            h.starts = h.starts[range.start..=range.end].to_vec();
        }
        h
    };
    // The input's widths: JSON "widths", or a .hair file's thickness.
    let point_widths = match &input {
        Input::Json(curves, _) => {
            let read = read_curves(&a, curves.len());
            PointWidths::skipping(curves, |i| whole.invalid(i).is_some() || !read.contains(&i)).map_err(|e| Failure(format!("{file}: {e}")))?.map(|w| w.shard(range.clone()))
        }
        Input::Hair { .. } => None,
    };
    // A .hair file's thickness, where it becomes widths: checked, never NaN in the output.
    let uses_widths = a.widths || a.mesh.is_some() && a.width.is_none() || format == Format::Usda;
    if let (Some(h), true) = (hair, uses_widths) {
        h.check_thickness().map_err(|e| Failure(format!("{file}: {e}")))?;
    }
    // .hair output resamples all of a .hair input's attributes: checked too.
    if let (Some(h), Format::Hair) = (hair, format) {
        h.check_attributes().map_err(|e| Failure(format!("{file}: {e}")))?;
    }
    let strand_widths = hair.map(|_| strands());
    let widths: Option<&dyn Widths> = match (&point_widths, &strand_widths) {
        (Some(w), _) => Some(w),
        (None, Some(h)) => Some(h),
        (None, None) => None,
    };
    if a.widths && widths.is_none() {
        return Err(Failure(format!("{file}: --widths needs widths in the input (\"widths\" on every JSON curve, or a .hair file)")));
    }
    if a.widths && !matches!(format, Format::Csv | Format::Json | Format::Bin | Format::Ply) {
        return Err(Failure(format!("--widths adds a column to csv, json, bin or ply; {} {}", format_name(format), match format {
            Format::Usda => "has its widths anyway",
            Format::Hair => "writes them anyway, as its thickness",
            _ => "has none",
        })));
    }
    let columns_w = if a.widths { widths } else { None };
    // A mesh sweeps each curve's frames with its width: --width, or the input's.
    let constant = a.width.map(Constant::new).transpose().map_err(|e| Failure(format!("--{e}")))?;
    // With --keep-going the curves that the format cannot hold (a strand
    // too long for .hair, a point or a 4-D curve in USD), which its header
    // refuses, are left out like invalid ones, before the work; the
    // encoder is made again for the batch without them.
    let mut unheld: Vec<(usize, String)> = Vec::new();
    let encoder = loop {
        let mesh = match a.mesh {
            None => None,
            Some(_) if !matches!(format, Format::Ply | Format::Obj) => return Err(Failure(format!("--mesh writes ply or obj, not {}", format_name(format)))),
            Some(_) if a.frames || d || a.widths || precision == Precision::F64 => return Err(Failure("--mesh writes vertices with normals and triangles; --frames, --derivatives, --widths and --precision f64 do not apply to it".into())),
            Some(Mesh::Tube { .. }) if a.view.is_some() => return Err(Failure("--view turns ribbons; a tube is round".into())),
            Some(m) => {
                let widths: &dyn Widths = match (&constant, widths) {
                    (Some(c), _) => c,
                    (None, Some(w)) => w,
                    (None, None) => return Err(Failure(format!("{file}: --mesh needs widths: --width W, \"widths\" on every JSON curve, or a .hair file"))),
                };
                let m = match m {
                    Mesh::Ribbon { .. } => Mesh::Ribbon { view: a.view },
                    tube => tube,
                };
                let format = if format == Format::Obj { MeshFormat::Obj } else { MeshFormat::Ply { ascii: a.ascii } };
                Some(MeshFile::new(m, format, widths, batch.layout(), |i| source.spec(i).returns_to_start()))
            }
        };
        let encoder: Box<dyn Encoder + '_> = match format {
            Format::Ply | Format::Obj if mesh.is_some() => Box::new(mesh.expect("a mesh")),
            Format::Csv => {
                // A shard's header has the whole input's columns, those of
                // the whole run's layout, where a curve left out (one that
                // did not parse has no points, so a stand-in's width of 3)
                // widens nothing.
                let columns = if a.curves.is_some() { (0..total).map(|i| CurveLayout::left_out_dim(whole.as_ref(), i)).max().unwrap_or(0) } else { 0 };
                Box::new(encode::Csv { derivatives: d, second_derivatives: d2, frames: a.frames, widths: columns_w, first_curve: range.start, columns, precision })
            }
            Format::Json => Box::new(encode::Json { derivatives: d, second_derivatives: d2, frames: a.frames, widths: columns_w, precision }),
            Format::Bin => Box::new(encode::Bin { derivatives: d, second_derivatives: d2, frames: a.frames, widths: columns_w, precision }),
            Format::Ply => Box::new(encode::Ply { ascii: a.ascii, widths: columns_w }),
            Format::Obj => Box::new(encode::Obj { first_curve: range.start }),
            // A JSON input's widths are the strands' thickness.
            Format::Hair => match &point_widths {
                Some(w) => Box::new(encode::Hair::with_widths(offset, w)),
                None => Box::new(strands()),
            },
            Format::Usda if usda_normals => Box::new(encode::Usda::new(usd, widths).with_normals()),
            Format::Usda => Box::new(encode::Usda::new(usd, widths)),
        };
        let cannot: Vec<encode::FormatLimit> = if keep_going { encode::unheld(encoder.as_ref(), batch.layout()).collect() } else { Vec::new() };
        if cannot.is_empty() {
            break encoder;
        }
        drop(encoder);
        batch.leave_out(cannot.iter().filter_map(|limit| limit.curve)).expect("the layout's curves");
        unheld.extend(cannot.iter().filter_map(|limit| Some((limit.curve?, limit.message(range.start)))));
    };
    // The curves before a shard, whose samples come first in the whole
    // input's (with --manifest): less the curves a shard of their own
    // would leave out for the format.
    let mut before = None;
    let before_source;
    if a.manifest.is_some() && range.start > 0 {
        before_source = Subset::new(whole.as_ref(), 0..range.start).map_err(|e| Failure(format!("{file}: {e}")))?;
        let (mut b, _) = open(&before_source, keep_going).map_err(|e| Failure(format!("{file}: {}", in_unit(unit, &e.to_string()))))?;
        if keep_going {
            let cannot: Vec<usize> = encode::unheld(encoder.as_ref(), b.layout()).filter_map(|limit| limit.curve).collect();
            b.leave_out(cannot).expect("the layout's curves");
        }
        before = Some(b);
    }
    // The GPU evaluates f32 samples; f64 and exact curves come from the
    // segments, on the CPU.
    let needs = encoder.needs();
    if !needs.evaluate && a.backend == Backend::Gpu {
        return Err(Failure("--backend gpu evaluates f32 samples; --precision f64 and exact USD curves are computed on the CPU".into()));
    }
    let mut gpu = if needs.evaluate { choose(a.backend, batch.layout().samples, a.quiet)? } else { None };
    // A mesh writes a ring of vertices (and their triangles) a sample: its
    // chunks hold as many vertices as other formats' hold samples.
    let ring = a.mesh.map_or(1, |m| m.ring());
    let chunk_samples = (if gpu.is_some() { GPU_CHUNK_SAMPLES } else { CHUNK_SAMPLES } / ring).max(1);
    // Encoded bytes a sample: text up to 64; a mesh's vertex as OBJ text
    // (v and vn, about 90 bytes) and its two triangles (about 90).
    let encoded_per_sample = if a.mesh.is_some() { 180 * ring as u64 } else { 64 };
    let engine = match gpu.as_mut() {
        Some(ctx) => Engine::Gpu(std::sync::Mutex::new(ctx)),
        None => Engine::Cpu,
    };
    let options = StreamOptions { evaluate: needs.evaluate, derivatives: d, second_derivatives: d2 && needs.evaluate, frames: needs.frames, sections: 1, chunk_samples, segments: needs.segments, spans: needs.spans };
    // A long curve streams once a section of the encoder's.
    check_memory(&batch, &StreamOptions { sections: encoder.sections(), ..options }, encoded_per_sample).map_err(|Failure(m)| Failure(format!("{file}: {m}")))?;
    // With --keep-going the curves whose derivatives in u overflow as
    // written (d/dt over a tiny span), which stopped the stream, are found
    // in a pass of their own and left out too, before the work; and those
    // before a shard, where its samples start. No pass where no curve's
    // spans can differ from 1, or without derivatives (`may_overflow_in_u`,
    // asked here too so that the stage shows only where a pass runs).
    // (The encoders that write derivatives, csv, json and bin, take the
    // layout only as they write: the same encoder writes the batch
    // without them.)
    let mut overflowing: Vec<(usize, String)> = Vec::new();
    let may_overflow = |b: &Batch<'_>| encode::may_overflow_in_u(b, encoder.as_ref());
    if keep_going && (may_overflow(&batch) || before.as_ref().is_some_and(may_overflow)) {
        let checked = batch.layout().samples + before.as_ref().map_or(0, |b| b.layout().samples);
        progress.stage("checking", checked);
        // (`in_input`: a batch's error named in the input; the curves
        // before a shard are the input's from its first.)
        let pass = |b: &Batch<'_>, in_input: &dyn Fn(splajn::SplineError) -> splajn::SplineError, progress: &mut Progress| {
            encode::overflowing_in_u(b, &engine, encoder.as_ref(), options, &mut |n| progress.inc(n)).map_err(|e| match e {
                StreamError::Spline(e) => Failure(format!("{file}: {}", in_unit(unit, &in_input(e).to_string()))),
                StreamError::Sink(e) => Failure(format!("{file}: {e}")),
                StreamError::Gpu(e) => Failure(format!("{file}: {e}")),
            })
        };
        if let Some(b) = before.as_mut() {
            let found = pass(b, &|e| e, &mut progress)?;
            b.leave_out(found.iter().filter_map(|limit| limit.curve)).expect("the layout's curves");
        }
        let found = pass(&batch, &global, &mut progress)?;
        batch.leave_out(found.iter().filter_map(|limit| limit.curve)).expect("the layout's curves");
        overflowing.extend(found.iter().filter_map(|limit| Some((limit.curve?, limit.message(range.start)))));
    }
    // Named on stderr now; the report is written once the output is.
    let mut left_out: Vec<(usize, String)> = failures.iter().map(|f| (f.curve, global(f.error.clone()).to_string())).chain(unheld).chain(overflowing).collect();
    left_out.sort_by_key(|l| l.0);
    let report = report_failures(&a, &file, unit, range.clone(), &left_out);
    let samples = batch.layout().samples;
    // Where the shard's samples start in the whole input's (its curves' layout alone).
    let first_sample = before.as_ref().map_or(0, |b| b.layout().samples);
    // Room for the output, found now rather than when the disk fills.
    if let Some(path) = a.output.as_deref().filter(|p| !is_stdio(p) && super::output_file::descriptor(p).is_none()) {
        let need = encoder.least_bytes(batch.layout());
        if let Some((room, what)) = super::output_file::room(path).filter(|(room, _)| need > *room) {
            return Err(Failure(format!("-o {}: the output needs at least {need} bytes ({:.1} MiB), but {what} leaves room for {room} ({:.1} MiB) (nothing was written)", path.display(), need as f64 / 1048576.0, room as f64 / 1048576.0)));
        }
    }
    progress.stage("evaluating", samples);
    // An invalid curve stops the stream; it is reported against the input.
    let mut bad_curve = None;
    let mut manifest = None;
    let result = write_output(a.output.as_deref(), |w| {
        let mut hw = Hashing { inner: w, hasher: a.manifest.is_some().then(Sha256::new), bytes: 0 };
        encode::write(&batch, &engine, encoder.as_ref(), options, &mut hw, &mut |n| progress.inc(n)).map_err(|e| match e {
            // The input's curves that the format cannot hold: named
            // against the input, as an invalid curve is, numbered in the
            // input, not the shard.
            StreamError::Sink(e) if e.get_ref().is_some_and(|r| r.is::<encode::FormatLimit>()) => {
                bad_curve = e.get_ref().and_then(|r| r.downcast_ref::<encode::FormatLimit>()).map(|limit| limit.message(range.start));
                std::io::Error::other("a curve the format cannot hold")
            }
            StreamError::Sink(e) => e,
            StreamError::Spline(e) => {
                bad_curve = Some(global(e).to_string());
                std::io::Error::other("invalid curve")
            }
            StreamError::Gpu(e) => std::io::Error::other(e.to_string()),
        })?;
        manifest = hw.hasher.map(|h| Manifest { bytes: hw.bytes, sha256: hex(&h.finalize()) });
        Ok(())
    });
    progress.finish();
    if let Some(e) = bad_curve {
        return Err(Failure(format!("{file}: {}", in_unit(unit, &e))));
    }
    result?;
    let written = a.output.as_ref().map_or("stdout".to_string(), |p| p.display().to_string());
    // The output is in place: the report and the manifest are each tried,
    // and one that cannot be written takes away the earlier run's at its
    // path, which describes another output (found by review: it stayed).
    let mut missing = Vec::new();
    let mut write_beside = |path: &Path, json: &serde_json::Value, what: &str| {
        if let Err(Failure(m)) = write_json(path, json) {
            missing.push(format!("{}; the output {written} was written, without its {what}{}", m.replace(" (nothing was written)", ""), drop_stale(path)));
        }
    };
    if let (Some(path), Some(json)) = (&a.report, report) {
        write_beside(path, &json, "report");
    }
    if let (Some(path), Some(m)) = (&a.manifest, manifest) {
        let json = serde_json::json!({
            "splajn_manifest": 1,
            "input": file,
            "output": a.output.as_ref().map(|p| p.display().to_string()),
            "format": format_name(format),
            "precision": if precision == Precision::F64 { "f64" } else { "f32" },
            "derivatives": a.derivatives.unwrap_or(0),
            "curves": {"start": range.start, "count": range.len(), "total": total},
            "samples": {"first": first_sample, "count": samples},
            "bytes": m.bytes,
            "sha256": m.sha256,
        });
        write_beside(path, &json, "manifest");
    }
    if !missing.is_empty() {
        return Err(Failure(missing.join("\nsplajn: error: ")));
    }
    Ok(left_out.len())
}

/// Removes the file at `path`, a manifest or report of an earlier run that
/// this one could not replace; says what became of it.
fn drop_stale(path: &Path) -> String {
    use super::output_file::descriptor;
    if is_stdio(path) || descriptor(path).is_some() || !std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
        return String::new();
    }
    match std::fs::remove_file(path) {
        Ok(()) => format!(" (the earlier one at {} was removed: it described another output)", path.display()),
        Err(e) => format!(" (the earlier one at {} describes another output, and could not be removed: {e})", path.display()),
    }
}

/// Refuses, before any work, files that the run could not write or that
/// would destroy each other: the output, manifest and report are each
/// replaced whole, so one over another, or over the input, would lose it;
/// and a missing directory would otherwise be found only when the job is
/// done. Devices and pipes (`/dev/null` twice) are streams, not files to
/// lose.
fn check_paths(a: &EvalArgs) -> Result<(), Failure> {
    use super::output_file::{descriptor, directory_of, refuse_unreplaceable, resolve_links, same_file};
    let named = [("-o", a.output.as_deref()), ("--manifest", a.manifest.as_deref()), ("--report", a.report.as_deref())];
    // Stdout takes the samples without -o, and whatever is given `-`.
    let to_stdout: Vec<&str> = named.iter().filter(|(flag, p)| p.map_or(*flag == "-o", |p| is_stdio(p) || descriptor(p) == Some(1))).map(|n| n.0).collect();
    // What goes to a closed stdout would be lost: the samples' own check
    // comes as they are written (before the job); the manifest's and the
    // report's came after it.
    if let Some(flag) = to_stdout.iter().find(|f| **f != "-o").filter(|_| super::stdout_was_closed()) {
        return Err(Failure(format!("stdout is closed, so {} would be lost; give {flag} a FILE or an open stdout (nothing was written)", if *flag == "--manifest" { "the manifest" } else { "the report" })));
    }
    if to_stdout.len() > 1 {
        return Err(Failure(format!("{} would share stdout; give all but one of them a file (nothing was written)", to_stdout.join(" and "))));
    }
    let stream = |p: &Path| std::fs::metadata(p).is_ok_and(|m| !m.is_file() && !m.is_dir());
    for (i, &(flag, path)) in named.iter().enumerate() {
        // What is written into: the file, or a descriptor (stdout among
        // them) as it is, so appended to; one open on the input file
        // (`-o /dev/fd/5 5>>in.hair`, `>> in.json`) grew the input by the output.
        let into = match path {
            Some(p) if is_stdio(p) => Some(Path::new("/dev/stdout")),
            None if flag == "-o" => Some(Path::new("/dev/stdout")),
            p => p,
        };
        if into.is_some_and(|p| !stream(p) && !is_stdio(&a.input) && same_file(p, &a.input)) {
            let shown = path.filter(|p| !is_stdio(p)).map_or("stdout".into(), |p| p.display().to_string());
            return Err(Failure(format!("{flag} {shown} is the input file; write to another file (nothing was written)")));
        }
        // A descriptor is written into as it is (see output_file::descriptor).
        let Some(path) = path.filter(|p| !is_stdio(p) && descriptor(p).is_none()) else { continue };
        let shown = path.display();
        for &(other, earlier) in &named[..i] {
            if earlier.is_some_and(|q| !stream(path) && same_file(path, q)) {
                return Err(Failure(format!("{other} and {flag} both name {shown}; give each its own file (nothing was written)")));
            }
        }
        // A name ending in `/`, or a directory, cannot be the file: found
        // only at the final rename, after the whole job, before this.
        if path.is_dir() {
            return Err(Failure(format!("{flag} {shown} is a directory; give a file's name (nothing was written)")));
        }
        if path.as_os_str().as_encoded_bytes().ends_with(b"/") {
            return Err(Failure(format!("{flag} {shown} ends in /, so it names a directory; give a file's name (nothing was written)")));
        }
        // The file is written where its links lead: a dangling link into
        // a directory that does not exist was found only at the end too.
        let target = resolve_links(path).map_err(|e| Failure(format!("{flag} {shown}: {e} (nothing was written)")))?;
        let dir = directory_of(&target);
        if !dir.is_dir() {
            let via = if target.as_path() == path { String::new() } else { format!(" (it links to {})", target.display()) };
            return Err(Failure(format!("{flag} {shown}: there is no directory {} to write it in{via} (nothing was written)", dir.display())));
        }
        // A device or a pipe is written in place; a file is put in place.
        if !stream(&target) {
            refuse_unreplaceable(&target).map_err(|e| Failure(format!("{flag} {shown}: {e} (nothing was written)")))?;
        }
    }
    Ok(())
}

/// A batch error in the input's words: `unit` is "strand" for a HAIR
/// file, whose curves are strands ("strand 7: …", not "curve 7: …").
fn in_unit(unit: &str, message: &str) -> String {
    match message.strip_prefix("curve ") {
        Some(rest) => format!("{unit} {rest}"),
        None => message.to_string(),
    }
}

/// The most invalid curves `--keep-going` names on stderr (all are in `--report`).
const NAMED_FAILURES: usize = 20;

/// Says which curves `--keep-going` left out, `(curve in the shard,
/// message naming it in the input)` in order: on stderr (the first
/// [`NAMED_FAILURES`]), and as the JSON of `--report FILE.json` (every
/// one, with the input's curve indices and the shard's curve range),
/// which is written only after the output (no report of an output that
/// failed).
fn report_failures(a: &EvalArgs, file: &str, unit: &str, range: std::ops::Range<usize>, left_out: &[(usize, String)]) -> Option<serde_json::Value> {
    for (_, m) in left_out.iter().take(NAMED_FAILURES) {
        super::note(format_args!("{file}: {} (left out)", in_unit(unit, m)));
    }
    if left_out.len() > NAMED_FAILURES {
        super::note(format_args!("{file}: … and {} more {unit}s left out (--report FILE.json lists them all)", left_out.len() - NAMED_FAILURES));
    }
    a.report.as_ref()?;
    let failed: Vec<serde_json::Value> = left_out.iter().map(|(c, m)| serde_json::json!({"curve": range.start + c, "error": m})).collect();
    Some(serde_json::json!({
        "splajn_report": 1,
        "input": file,
        "curves": {"start": range.start, "count": range.len()},
        "failed": failed,
    }))
}

/// Writes `json`, pretty, to `path` (as every output file is written).
fn write_json(path: &Path, json: &serde_json::Value) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(json).map_err(|e| Failure(e.to_string()))? + "\n";
    write_output(Some(path), |w| w.write_all(text.as_bytes()))
}

/// The format's name, as `--format` spells it.
fn format_name(format: Format) -> &'static str {
    match format {
        Format::Csv => "csv",
        Format::Json => "json",
        Format::Bin => "bin",
        Format::Ply => "ply",
        Format::Obj => "obj",
        Format::Hair => "hair",
        Format::Usda => "usda",
    }
}
