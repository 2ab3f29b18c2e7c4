//! `splajn plot`: curves with control points and samples, or the blending
//! functions of a basis.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use splajn::basis::{self, Matrix4};
use splajn::plot::{self, PlotCurve};

use super::eval::{self, EvalArgs};
use super::output_file::write_output;
use crate::{Backend, BasisArg, Failure, Format};

#[derive(Args)]
pub struct PlotArgs {
    /// A JSON or HAIR input (not with --basis).
    #[arg(conflicts_with = "basis")]
    pub input: Option<PathBuf>,
    /// The picture: .svg or .png.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Draw the four blending functions of this basis instead of curves.
    #[arg(long, value_enum)]
    pub basis: Option<BasisArg>,
    /// Tension T of the cardinal or Kochanek–Bartels basis (--basis only:
    /// an input's curves carry their own).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "input")]
    pub tension: Option<f64>,
    /// Bias b of the Kochanek–Bartels basis.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "input")]
    pub bias: Option<f64>,
    /// Continuity c of the Kochanek–Bartels basis.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "input")]
    pub continuity: Option<f64>,
    /// A title; by default the input's name or the basis.
    #[arg(long)]
    pub title: Option<String>,
    /// Draw each curve's ribbon (a strip of its width along its
    /// rotation-minimising frames, in its plane for 2-D curves) under it,
    /// as `eval --mesh ribbon` builds it.
    #[arg(long, conflicts_with = "basis")]
    pub ribbon: bool,
    /// --ribbon: every curve's width W, instead of the input's widths.
    #[arg(long, value_name = "W", requires = "ribbon", allow_negative_numbers = true)]
    pub width: Option<f64>,
}

/// The basis's matrix, labels and title; checks that the weights sum to
/// one where docs/math.md says they do.
pub fn basis_picture(b: BasisArg, tension: f64, bias: f64, continuity: f64) -> Result<(Matrix4, [&'static str; 4], String), Failure> {
    for (name, v) in [("tension", tension), ("bias", bias), ("continuity", continuity)] {
        if !v.is_finite() {
            return Err(Failure(format!("--{name} must be finite, not {v}")));
        }
    }
    let (m, names, title, sums): (Matrix4, _, String, &[usize]) = match b {
        BasisArg::Hermite => (basis::HERMITE, ["H03 (R_i)", "H33 (R_i+1)", "H13 (r'_i)", "H23 (r'_i+1)"], "Hermite blending functions".into(), &[0, 1]),
        BasisArg::Cardinal => {
            let s = splajn::cardinal::scale_of_tension(tension)?;
            (basis::cardinal(s), ["C_-1 (V_i-1)", "C_0 (V_i)", "C_1 (V_i+1)", "C_2 (V_i+2)"], format!("Cardinal blending functions, T = {tension}, s = {s}"), &[0, 1, 2, 3])
        }
        BasisArg::KochanekBartels => {
            // The spline's own rule for its tension (s ≥ 0).
            splajn::cardinal::scale_of_tension(tension)?;
            let p = [tension, bias, continuity];
            (basis::kochanek_bartels(p, p), ["V_i-1", "V_i", "V_i+1", "V_i+2"], format!("Kochanek–Bartels blending functions, T = {tension}, b = {bias}, c = {continuity}"), &[0, 1, 2, 3])
        }
    };
    for i in 0..=100 {
        let t = f64::from(i) / 100.0;
        let w = basis::blend(&m, t);
        let sum: f64 = sums.iter().map(|&k| w[k]).sum();
        // Relative to the terms summed: at tension −30000 the matrix's
        // entries are about 10⁴, and the sum rounds off 1 by 10⁻¹², no bug.
        let size: f64 = sums.iter().map(|&k| m.iter().map(|row| row[k].abs()).sum::<f64>()).sum::<f64>().max(1.0);
        if (sum - 1.0).abs() > 1e-12 * size {
            return Err(Failure(format!("the point weights sum to {sum} at t = {t}, not 1: a bug in the basis")));
        }
    }
    Ok((m, names, title))
}

/// The picture formats, by the output's extension.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Picture {
    Svg,
    Png,
}

fn picture_format(path: &std::path::Path) -> Result<Picture, Failure> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase());
    match ext.as_deref() {
        Some("svg") => Ok(Picture::Svg),
        Some("png") => Ok(Picture::Png),
        // Refused before any work: writing SVG into p.jpg made a file no
        // viewer opens, with exit 0.
        Some(other) => Err(Failure(format!("{}: plot writes .svg or .png, not .{other}", path.display()))),
        None => Err(Failure(format!("{}: the output needs the extension .svg or .png", path.display()))),
    }
}

pub fn run(a: PlotArgs) -> Result<(), Failure> {
    picture_format(&a.output)?;
    let svg = match (a.basis, &a.input) {
        (Some(b), _) => {
            // Options the basis has no use for are refused, as with an input.
            let unused: Vec<&str> = match b {
                BasisArg::Hermite => vec![("--tension", a.tension), ("--bias", a.bias), ("--continuity", a.continuity)],
                BasisArg::Cardinal => vec![("--bias", a.bias), ("--continuity", a.continuity)],
                BasisArg::KochanekBartels => Vec::new(),
            }
            .into_iter()
            .filter_map(|(flag, v)| v.map(|_| flag))
            .collect();
            if !unused.is_empty() {
                let name = b.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default();
                let verb = if unused.len() == 1 { "does" } else { "do" };
                return Err(Failure(format!("{} {verb} not apply to --basis {name}", unused.join(" and "))));
            }
            let (m, names, title) = basis_picture(b, a.tension.unwrap_or(0.0), a.bias.unwrap_or(0.0), a.continuity.unwrap_or(0.0))?;
            plot::basis_svg(&m, names, a.title.as_deref().unwrap_or(&title))
        }
        (None, Some(input)) => curves_picture(input, a.title.as_deref(), a.ribbon.then_some(a.width))?,
        (None, None) => return Err(Failure("plot needs an INPUT file or --basis".into())),
    };
    write_picture(&a.output, &svg)
}

/// Evaluates an input on the CPU and draws it; `ribbon`: with each curve's
/// ribbon, of this width or else the input's.
pub fn curves_picture(input: &std::path::Path, title: Option<&str>, ribbon: Option<Option<f64>>) -> Result<String, Failure> {
    let args = EvalArgs {
        input: input.to_path_buf(),
        output: None,
        format: Some(Format::Csv),
        backend: Backend::Cpu,
        derivatives: None,
        frames: false,
        mesh: None,
        view: None,
        width: None,
        ascii: false,
        usd: None,
        widths: false,
        precision: crate::PrecisionArg::F32,
        quiet: true,
        // A HAIR file's strands as eval reads them by default.
        kind: None,
        samples: None,
        arc_length: None,
        spacing: None,
        tolerance: None,
        max_per_segment: None,
        tension: None,
        bias: None,
        continuity: None,
        ends: None,
        parametrization: None,
        start: None,
        end: None,
        closed: false,
        curves: None,
        manifest: None,
        keep_going: false,
        report: None,
    };
    let read = eval::read(input, &args)?;
    let file = input.display();
    // The curves drawn are chosen before any is built: every curve of a
    // huge input built and sampled at once took 20 times its size (1.5 GB
    // for a .hair file of 58 MB) to draw 2000 of them.
    let of = read.curve_count();
    let step = plot::Decimation::curve_step(of);
    // Refused before they are built where the input left too little (the
    // first row of their table aborted).
    let drawn_points: usize = (0..of).step_by(step).map(|i| read.point_count(i)).sum();
    super::memory::check(drawn_points as u64 * DRAWN_POINT_BYTES, &format!("the picture's {} curves of {drawn_points} points", of.div_ceil(step)))
        .map_err(|m| Failure(format!("{file}: {m}")))?;
    let mut drawn = Drawn::default();
    let mut undrawn_samples = 0;
    for (i, c) in read.curves(input).enumerate() {
        let mut c = c?;
        if i % step != 0 {
            // Built and dropped: a curve not drawn is refused as eval
            // refuses it, and counted in the note.
            let one = splajn::batch::Spec::table([(&c.built, &c.points)]).map_err(|e| Failure(format!("{file}: {}", in_input(e, |_| i))))?;
            undrawn_samples += one.samples;
            continue;
        }
        // A line through "at" samples in the order given zig-zags: the
        // picture takes them in the order of u, the same samples.
        if let splajn::Plan::At(us) = &c.built.sampling {
            let mut sorted = us.to_vec();
            sorted.sort_by(f64::total_cmp);
            c.built.sampling = splajn::Plan::At(sorted.into());
        }
        drawn.specs.push(c.spec.into_owned());
        drawn.built.push(c.built);
        drawn.points.push(c.points);
    }
    // Each curve with its own knots, as eval builds it (plot built them
    // with u uniform: "at" samples under knots were drawn elsewhere).
    let table = splajn::batch::Spec::table(drawn.built.iter().zip(&drawn.points)).map_err(|e| Failure(format!("{file}: {}", in_input(e, |k| k * step))))?;
    let controls = &drawn.points;
    // The samples and the drawing are the rest: refuse what the process
    // may not allocate instead of aborting.
    // With ribbons: derivatives, frames, widths, two vertices and the
    // picture's f64 copies of them, a sample.
    let per_sample = if ribbon.is_some() { 16 + 16 + 36 + 4 + 48 + 64 } else { 16 };
    // The decimation of the whole input, as the picture of all its curves
    // would have it: of the points of the curves drawn.
    let points = table.samples + controls.iter().map(splajn::Points::len).sum::<usize>();
    let d = plot::Decimation::of_counts(step, table.curves.len(), points);
    let longest = table.curves.iter().zip(controls).map(|(c, p)| c.samples.max(p.len())).max().unwrap_or(0);
    let need = table.samples as u64 * per_sample + d.picture_bytes(points, longest, ribbon.is_some());
    super::memory::check(need, &format!("the picture's {} samples and their drawing", table.samples))
        .map_err(|m| Failure(format!("{file}: {m}; fewer samples: a lower samples_per_segment, or a sampling plan of fewer (a larger spacing or tolerance, a smaller arc_length)")))?;
    let (pos, vel) = eval::evaluate(&table, Backend::Cpu, ribbon.is_some(), true)?;
    let ribbons = match (ribbon, vel) {
        (Some(width), Some(vel)) => ribbons(input, &drawn, &table, &pos, &vel, width)?,
        _ => vec![Vec::new(); table.curves.len()],
    };
    let curves: Vec<PlotCurve> = table
        .curves
        .iter()
        .enumerate()
        .map(|(i, c)| PlotCurve {
            control: controls[i].as_slice(),
            samples: &pos[c.first_sample..c.first_sample + c.samples],
            label: (of <= 12).then(|| format!("{i}: {}", spec_label(&drawn.specs[i]))),
            ribbon: &ribbons[i],
        })
        .collect();
    if !d.is_complete() {
        let mut what = format!("every {} curve ({} of {of})", ordinal(d.curve_step), d.curves);
        if d.curve_step == 1 {
            what = format!("all {of} curves");
        }
        if d.point_step > 1 {
            what += &format!(", every {} point of each line", ordinal(d.point_step));
        }
        if !d.dots {
            what += ", without dots";
        }
        super::note(format_args!("plot: {of} curves with {} samples are too many to draw in full; drawing {what}", table.samples + undrawn_samples));
    }
    let name = input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(plot::curves_svg(&curves, title.unwrap_or(&name)))
}

/// Bytes a drawn curve's point costs as it is built: its spec's copy (4
/// coordinates and a width in f64), its `DVec4`, and the f64 segment and
/// the table's row (`GpuSegment`, `RowPlan`) it makes, about 330, with
/// room for a plan's panels.
const DRAWN_POINT_BYTES: u64 = 512;

/// The curves a picture draws (every `step`-th of the input's, the first
/// among them), built.
#[derive(Default)]
struct Drawn {
    specs: Vec<splajn::io::spec::CurveSpec>,
    built: Vec<splajn::batch::Spec>,
    points: Vec<splajn::Points>,
}

/// An error of a table of some of the input's curves, its `k`-th curve
/// renamed after curve `index(k)` of the input.
fn in_input(e: splajn::SplineError, index: impl Fn(usize) -> usize) -> splajn::SplineError {
    match e {
        splajn::SplineError::Curve { curve, source } => splajn::SplineError::Curve { curve: index(curve), source },
        e => e,
    }
}

/// `n` as an English ordinal: 2nd, 3rd, 11th, 21st.
fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// Each curve's ribbon: its frames from the f32 samples and derivatives,
/// and `splajn::mesh`'s ribbon of `width` or the input's widths.
fn ribbons(input: &std::path::Path, drawn: &Drawn, table: &splajn::table::SegmentTable, pos: &[glam::Vec4], vel: &[glam::Vec4], width: Option<f64>) -> Result<Vec<Vec<splajn::mesh::Vertex>>, Failure> {
    use splajn::io::widths::{Constant, PointWidths, Widths};
    let file = input.display();
    let given = width.map(Constant::new).transpose().map_err(|e| Failure(format!("--{e}")))?;
    let from_input = PointWidths::new(&drawn.specs).map_err(|e| Failure(format!("{file}: {e}")))?;
    let widths: &dyn Widths = match (&given, &from_input) {
        (Some(c), _) => c,
        (None, Some(w)) => w,
        (None, None) => return Err(Failure(format!("{file}: --ribbon needs widths: --width W, \"widths\" on every JSON curve, or a .hair file's thickness"))),
    };
    let (mut p, mut d, mut frames) = (Vec::new(), Vec::new(), Vec::new());
    let mut out = Vec::with_capacity(table.curves.len());
    for (i, c) in table.curves.iter().enumerate() {
        let range = c.first_sample..c.first_sample + c.samples;
        p.clear();
        d.clear();
        frames.clear();
        p.extend(pos[range.clone()].iter().map(|v| v.truncate()));
        d.extend(vel[range].iter().map(|v| v.truncate()));
        let spec = &drawn.built[i];
        let closed = spec.returns_to_start();
        splajn::frames::rotation_minimizing_f32(&p, &d, spec.frame_normal(), closed, &mut frames);
        // Each sample's width at its place along the curve.
        let mut w = Vec::with_capacity(c.samples);
        table.for_each_param(i, |segment, t| w.push(widths.width(i, segment, t))).map_err(|e| Failure(format!("{file}: {e}")))?;
        let mut v = Vec::with_capacity(2 * c.samples);
        splajn::mesh::Mesh::Ribbon { view: None }.for_dim(c.dim).for_each_vertex(&p, &frames, |k| w[k], closed, |x| v.push(x));
        // A joined ribbon's last quad ends where it started.
        if splajn::mesh::Mesh::joins(c.samples, closed) {
            v.extend_from_within(..2);
        }
        out.push(v);
    }
    Ok(out)
}

/// A legend label: the kind, then the curve's other fields in the order of
/// the JSON contract (`start: natural, end: {clamped: [1.0, 0.0]}`). The
/// legend wraps long labels; nothing is cut here.
fn spec_label(s: &splajn::io::spec::CurveSpec) -> String {
    const ORDER: [&str; 11] = ["kind", "start", "end", "periodic", "closed", "r0", "r1", "tension", "bias", "continuity", "ends"];
    let v = serde_json::to_value(s).unwrap_or_default();
    let Some(o) = v.as_object() else { return String::new() };
    let text = |v: &serde_json::Value| v.to_string().replace('"', "").replace(',', ", ").replace(':', ": ");
    let rank = |k: &str| ORDER.iter().position(|o| *o == k).unwrap_or(ORDER.len());
    let mut keys: Vec<&String> = o.keys().filter(|k| !matches!(k.as_str(), "points" | "samples_per_segment" | "widths")).collect();
    keys.sort_by_key(|k| (rank(k), k.as_str()));
    keys.iter()
        .map(|k| match (k.as_str(), &o[k.as_str()]) {
            ("kind", v) => text(v),
            ("closed", serde_json::Value::Bool(true)) => "closed".to_string(),
            (k, v) => format!("{k}: {}", text(v)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Writes SVG as it is, or PNG rasterised, by the output's extension.
pub fn write_picture(path: &std::path::Path, svg: &str) -> Result<(), Failure> {
    let png = picture_format(path)? == Picture::Png;
    let bytes = if png { plot::svg_to_png(svg).map_err(|e| Failure(format!("rendering PNG: {e}")))? } else { svg.as_bytes().to_vec() };
    write_output(Some(path), |w| w.write_all(&bytes))
}

#[cfg(test)]
mod tests {
    #[test]
    fn ordinals_read_as_english() {
        let got: Vec<String> = [1, 2, 3, 4, 11, 12, 13, 21, 22, 102, 111, 1000].into_iter().map(super::ordinal).collect();
        assert_eq!(got, ["1st", "2nd", "3rd", "4th", "11th", "12th", "13th", "21st", "22nd", "102nd", "111th", "1000th"]);
    }
}
