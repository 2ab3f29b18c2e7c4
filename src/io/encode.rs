//! Output formats as encoders over a streamed batch: each encodes one
//! [`Piece`] at a time into bytes, in parallel, and [`write()`] writes the
//! pieces in order, so the output never has to be held in memory.
//!
//! A format is a header (from the [`Layout`] alone: counts are known
//! before anything is evaluated), the evaluated pieces, optional trailer
//! passes that need only the layout (PLY edges, OBJ polylines, `.hair`
//! attribute arrays), and a footer. Every format gives the same bytes
//! whatever the chunk size (tested).
//!
//! The `bin` layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 4 | magic `SPLJ` |
//! | 4 | u32 version = 1 |
//! | 4 | u32 number of curves `C` |
//! | 4 | u32 flags: bit 0 = derivatives present, bit 1 = f64 numbers, bit 2 = widths present, bit 3 = second derivatives present, bit 4 = frames present |
//! | 8·C | per curve: u32 width (2–4), u32 number of samples |
//! | … | per curve: samples × width positions, then (if flagged) samples × width derivatives, samples × width second derivatives, samples × 9 frame numbers (tangent, normal, binormal), samples widths, each an f32 (an f64 with bit 1; frames always f32) |

use std::io::{self, Write};
use std::sync::Mutex;

use glam::{DVec4, Vec4};

use super::hair::{HairFile, COLORS_BIT, POINTS_BIT, SEGMENTS_BIT, THICKNESS_BIT, TRANSPARENCY_BIT};
use super::text::{push_f32, push_f64, push_uint, Short};
use super::widths::{place, Places, Widths};
use crate::batch::{Batch, Engine, Layout, Piece, RowParam, StreamError, StreamOptions};
use crate::segment::Segment;

/// The `bin` format's magic bytes.
pub const BIN_MAGIC: &[u8; 4] = b"SPLJ";
/// The `bin` format's version.
pub const BIN_VERSION: u32 = 1;
/// `bin` flag: derivatives follow each curve's positions.
pub const BIN_DERIVATIVES: u32 = 1;
/// `bin` flag: numbers are f64.
pub const BIN_F64: u32 = 2;
/// `bin` flag: widths follow each curve's positions (and derivatives).
pub const BIN_WIDTHS: u32 = 4;
/// `bin` flag: second derivatives follow each curve's derivatives.
pub const BIN_SECOND_DERIVATIVES: u32 = 8;
/// `bin` flag: frames (T, N, B: 9 f32 per sample) follow them.
pub const BIN_FRAMES: u32 = 16;

/// The numbers an encoder writes: the f32 samples of the evaluators, or
/// the f64 reference evaluation of the same segments (`Segment::position`
/// and `Segment::velocity` at the same `t`, what [`crate::Curve::sample`]
/// gives), on the CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// The evaluators' f32 samples (CPU or GPU).
    #[default]
    F32,
    /// The f64 reference, from the pieces' f64 segments.
    F64,
}

/// A format, as a streamed encoder.
pub trait Encoder: Sync {
    /// Bytes before the samples; fails when the batch does not fit the
    /// format (counts beyond its integer fields).
    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()>;
    /// Passes over a long curve's pieces (see [`Piece::section`]).
    fn sections(&self) -> usize {
        1
    }
    /// Encodes one evaluated piece.
    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>);
    /// Number of passes after the samples that need only the layout.
    fn trailers(&self) -> usize {
        0
    }
    /// Encodes one piece of trailer pass `pass` (not evaluated, unless
    /// [`Encoder::trailer_evaluates`] says so).
    fn trailer(&self, _pass: usize, _piece: &Piece<'_>, _out: &mut Vec<u8>) {}
    /// Whether trailer pass `pass` needs the samples (and the frames, when
    /// the stream computes them) evaluated again.
    fn trailer_evaluates(&self, _pass: usize) -> bool {
        false
    }
    /// Bytes after everything else.
    fn footer(&self, _layout: &Layout, _out: &mut Vec<u8>) {}
    /// What the pieces must carry (by default the f32 samples alone).
    fn needs(&self) -> Needs {
        Needs::SAMPLES
    }
    /// A lower bound of the bytes the batch `layout` encodes to (the
    /// exact size where the format fixes it): what a destination must
    /// have room for, checked before the work. 0 where not known.
    fn least_bytes(&self, _layout: &Layout) -> u64 {
        0
    }
    /// Whether it writes first and second derivatives (in `u`), which the
    /// stream checks are finite once divided by the segments' spans.
    fn derivatives(&self) -> (bool, bool) {
        (false, false)
    }
    /// Why the format cannot hold curve `curve` of `layout` (what follows
    /// `curve N` in its [`FormatLimit`]), from that curve's entry alone;
    /// `None` where it can, and for a curve of no samples, which is not
    /// written. [`Encoder::header`] refuses such a curve; a caller may
    /// leave it out first instead ([`unheld`], [`Batch::leave_out`]).
    fn cannot_hold(&self, _layout: &Layout, _curve: usize) -> Option<String> {
        None
    }
    /// The widths it writes, which [`write()`] checks are finite and at
    /// least 0 at every sample.
    fn widths(&self) -> Option<&dyn Widths> {
        None
    }
}

/// The curves of `layout` that `encoder` cannot hold
/// ([`Encoder::cannot_hold`]), in order, each as the error its header gives.
pub fn unheld<'a>(encoder: &'a (impl Encoder + ?Sized), layout: &'a Layout) -> impl Iterator<Item = FormatLimit> + 'a {
    (0..layout.curves.len()).filter_map(|c| encoder.cannot_hold(layout, c).map(|what| FormatLimit { curve: Some(c), what }))
}

/// A lower bound of text output: `numbers` fields a sample, each at least
/// one character and its separator (a comma, a space, a newline).
fn least_text(layout: &Layout, numbers: impl Fn(usize) -> u64) -> u64 {
    layout.curves.iter().map(|c| c.samples.saturating_mul(2 * numbers(c.dim))).fold(0u64, u64::saturating_add)
}

/// The numbers a sample of width `dim` has beside its position in the
/// number formats: derivatives, second derivatives (`dim` each), a frame
/// (9) and a width.
fn extra_numbers(dim: usize, derivatives: bool, second: bool, frames: bool, widths: bool) -> u64 {
    (dim * (usize::from(derivatives) + usize::from(second)) + 9 * usize::from(frames) + usize::from(widths)) as u64
}

/// What an encoder's pieces must carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// The f32 samples (false: the encoder works from the f64 segments alone).
    pub evaluate: bool,
    /// The f64 segments ([`Piece::segments`]).
    pub segments: bool,
    /// The rows' spans in `u` ([`Piece::spans`]): for derivatives in `u`.
    pub spans: bool,
    /// Each sample's frame ([`Piece::frames`]): [`write()`] turns
    /// [`StreamOptions::frames`] on.
    pub frames: bool,
}

impl Needs {
    /// The f32 samples alone.
    pub const SAMPLES: Needs = Needs { evaluate: true, segments: false, spans: false, frames: false };

    /// The numbers of csv, json and bin: the f32 samples or the f64
    /// segments, and the spans for derivatives in `u`.
    #[must_use]
    pub fn numbers(precision: Precision, derivatives: bool) -> Needs {
        let f64 = precision == Precision::F64;
        Needs { evaluate: !f64, segments: f64, spans: derivatives, frames: false }
    }
}

/// Streams `batch` through `encoder` into `w`: the pieces are evaluated
/// and encoded in parallel and written in order, with reused buffers.
/// `progress` is told the samples written after each piece: each sample
/// once in all (`progress_share`). Of `options`, the chunk size counts:
/// the stream evaluates what `encoder` writes and needs (its derivatives,
/// frames, f64 segments), whatever the rest asks. An encoder wanting
/// frames of f64 output (which has no f32 samples to frame) fails with
/// [`io::ErrorKind::InvalidInput`], before anything is written.
pub fn write(
    batch: &Batch<'_>,
    engine: &Engine<'_>,
    encoder: &dyn Encoder,
    options: StreamOptions,
    w: &mut dyn Write,
    progress: &mut dyn FnMut(u64),
) -> Result<(), StreamError<io::Error>> {
    let layout = batch.layout();
    let options = stream_options(encoder, options).map_err(StreamError::Sink)?;
    let mut head = Vec::new();
    encoder.header(layout, &mut head).map_err(StreamError::Sink)?;
    // Written with the first piece: a stream that fails before it (a
    // curve found invalid as the first chunk is built) leaves stdout empty,
    // not with a header alone.
    let mut head = Some(head);
    let pool: Mutex<Vec<Vec<u8>>> = Mutex::new(Vec::new());
    let take = || pool.lock().ok().and_then(|mut p| p.pop()).unwrap_or_default();
    let put = |mut b: Vec<u8>| {
        b.clear();
        if let Ok(mut p) = pool.lock() {
            p.push(b);
        }
    };
    let main = StreamOptions { evaluate: encoder.needs().evaluate, sections: encoder.sections(), ..options };
    batch.stream(
        engine,
        main,
        |piece| {
            check_finite(piece, encoder.derivatives(), encoder.widths())?;
            let mut buf = take();
            encoder.piece(piece, &mut buf);
            Ok((buf, progress_share(piece, main.sections)))
        },
        |(buf, samples)| {
            if let Some(head) = head.take() {
                w.write_all(&head)?;
            }
            w.write_all(&buf)?;
            put(buf);
            progress(samples);
            Ok(())
        },
    )?;
    if let Some(head) = head.take() {
        w.write_all(&head).map_err(StreamError::Sink)?;
    }
    for pass in 0..encoder.trailers() {
        let evaluate = encoder.trailer_evaluates(pass);
        let plan = StreamOptions { evaluate, derivatives: false, second_derivatives: false, frames: evaluate && options.frames, sections: 1, ..options };
        batch.stream(
            engine,
            plan,
            |piece| {
                let mut buf = take();
                encoder.trailer(pass, piece, &mut buf);
                Ok(buf)
            },
            |buf| {
                w.write_all(&buf)?;
                put(buf);
                Ok(())
            },
        )?;
    }
    let mut tail = Vec::new();
    encoder.footer(layout, &mut tail);
    w.write_all(&tail).map_err(StreamError::Sink)
}

/// Whether [`overflowing_in_u`] has a pass to run for `batch` and
/// `encoder`: whether `encoder` writes derivatives and some curve's spans
/// can differ from 1 ([`Batch::unit_spans`]); where not, none of its
/// derivatives in `u` can overflow.
#[must_use]
pub fn may_overflow_in_u(batch: &Batch<'_>, encoder: &dyn Encoder) -> bool {
    let derivatives = encoder.derivatives();
    (derivatives.0 || derivatives.1) && !batch.unit_spans()
}

/// The curves of `batch` whose derivatives in `u` overflow as [`write()`]
/// would write them for `encoder` with `engine` and `options`, in order,
/// each as the error [`write()`] gives it (a [`FormatLimit`] naming the
/// curve and segment): for leaving them out ([`Batch::leave_out`]) before
/// writing, as `splajn eval --keep-going` does. One pass over the samples
/// as [`write()`] evaluates them, with their derivatives alone (no frames,
/// no widths, one section); no pass at all where `encoder` writes no
/// derivatives or every curve's spans are 1 ([`Batch::unit_spans`]),
/// where none can overflow. Other samples that are not finite are left to
/// [`write()`] to refuse. `progress` is told the samples checked.
///
/// # Errors
/// What the stream gives (a curve that is invalid, the GPU's errors), and
/// [`write()`]'s refusal of `encoder`'s options.
pub fn overflowing_in_u(batch: &Batch<'_>, engine: &Engine<'_>, encoder: &dyn Encoder, options: StreamOptions, progress: &mut dyn FnMut(u64)) -> Result<Vec<FormatLimit>, StreamError<io::Error>> {
    if !may_overflow_in_u(batch, encoder) {
        return Ok(Vec::new());
    }
    let derivatives = encoder.derivatives();
    let options = stream_options(encoder, options).map_err(StreamError::Sink)?;
    let plan = StreamOptions { evaluate: encoder.needs().evaluate, frames: false, sections: 1, ..options };
    // A curve's error as `write()` gives it, where its derivatives overflow.
    let limit = |e: io::Error| e.into_inner().and_then(|r| r.downcast::<FormatLimit>().ok()).map(|l| *l);
    let mut found: Vec<FormatLimit> = Vec::new();
    batch.stream(
        engine,
        plan,
        |piece| {
            let mut bad = Vec::new();
            // The piece at once; its curves one by one only where it fails
            // (a part of one curve is that curve).
            if !piece.unit_spans() {
                match check_finite(piece, derivatives, None) {
                    Ok(()) => {}
                    Err(e) if !piece.whole => bad.extend(limit(e)),
                    Err(_) => bad.extend(piece.curves.clone().filter_map(|c| check_finite(&piece.curve(c), derivatives, None).err().and_then(limit))),
                }
            }
            Ok::<_, io::Error>((bad, progress_share(piece, 1)))
        },
        |(bad, samples)| {
            // (A long curve comes in several pieces: once.)
            for limit in bad {
                if found.last().is_none_or(|f| f.curve != limit.curve) {
                    found.push(limit);
                }
            }
            progress(samples);
            Ok(())
        },
    )?;
    Ok(found)
}

/// What [`write()`] streams for `encoder`: what it writes and needs
/// ([`Encoder::derivatives`], [`Encoder::needs`]), whatever `options` ask
/// (a format had to be streamed with its derivatives asked for again, or
/// panicked; CSV writes what its pieces carry, columns its header lacked).
fn stream_options(encoder: &dyn Encoder, options: StreamOptions) -> io::Result<StreamOptions> {
    let (needs, (derivatives, second)) = (encoder.needs(), encoder.derivatives());
    if needs.frames && !needs.evaluate {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "frames are the f32 samples', which an encoder of the f64 segments alone does not evaluate"));
    }
    Ok(StreamOptions { derivatives, second_derivatives: second, frames: needs.frames, segments: needs.segments, spans: needs.spans, ..options })
}

/// The samples a piece counts for in [`write()`]'s progress: a long
/// curve's pieces come once a section (`sections`), so each section's
/// piece counts its share of the samples, and the curve its samples once
/// (with --frames, bin's two sections counted them twice; found by review).
fn progress_share(piece: &Piece<'_>, sections: usize) -> u64 {
    let n = piece.samples() as u64;
    if piece.whole {
        return n;
    }
    let (s, of) = (piece.section as u64, sections.max(1) as u64);
    n * (s + 1) / of - n * s / of
}

/// Never write NaN or infinity: a non-finite sample, a derivative in
/// `u` that overflows (`derivatives`: whether first and second
/// derivatives are written), or a width that is not finite or is
/// negative. Public for the Python package, whose derivatives in `u` are
/// refused with the command's message.
///
/// # Errors
/// The first such sample, or the first segment whose derivative in `u`
/// overflows (a [`FormatLimit`] naming the curve and the segment).
pub fn check_finite(piece: &Piece<'_>, derivatives: (bool, bool), widths: Option<&dyn Widths>) -> io::Result<()> {
    // A flat pass the compiler vectorises; the search only on failure.
    let all_finite = |x: &[f32]| x.iter().fold(true, |ok, x| ok & x.is_finite());
    let not_finite = |i: usize, what: &str| Err(io::Error::new(io::ErrorKind::InvalidData, format!("sample {}{what} is not finite", piece.first_sample + i as u64)));
    for (data, what) in std::iter::once((piece.positions, "")).chain(piece.velocities.map(|v| (v, "'s derivative"))).chain(piece.accelerations.map(|a| (a, "'s second derivative"))) {
        if !all_finite(bytemuck::cast_slice::<Vec4, f32>(data)) {
            return not_finite(data.iter().position(|v| !v.is_finite()).unwrap_or(0), what);
        }
    }
    // The derivatives are written in u: over each segment's span, once per
    // order, which overflows where a span is tiny (knots 10⁻²⁰ apart gave
    // inf second derivatives in f32, found by review). The f32 ones as the
    // encoders convert them, the f64 reference's from its segments.
    if (derivatives.0 || derivatives.1) && piece.spans.is_some() && !piece.unit_spans() {
        let mut bad = None;
        piece.for_each_sample(|c, segment, t, k| {
            if bad.is_some() {
                return;
            }
            let span = piece.span(c, segment);
            // (The pieces may carry derivatives for the frames alone.)
            let f32_bad = [(piece.velocities, derivatives.0, 1), (piece.accelerations, derivatives.1, 2)].into_iter().find(|&(d, written, order)| written && d.is_some_and(|d| !in_u32(d[k], span, order).is_finite()));
            let f64_bad = match (piece.velocities, piece.segment(c, segment)) {
                (None, Some(s)) => [(derivatives.0, 1), (derivatives.1, 2)].into_iter().find(|&(written, order)| written && !in_u(if order == 1 { s.velocity(t) } else { s.acceleration(t) }, span, order).is_finite()).map(|(_, order)| (order, "f64")),
                _ => None,
            };
            if let Some((order, kind)) = f32_bad.map(|(_, _, order)| (order, "f32")).or(f64_bad) {
                bad = Some((c, segment, order, kind, span));
            }
        });
        if let Some((c, segment, order, kind, span)) = bad {
            let which = if order == 1 { "derivative" } else { "second derivative" };
            return Err(too_big_in(c, format!("segment {segment}: its {which} in u overflows {kind}, divided by the segment's span of {span:e} in u; space the knots wider")));
        }
    }
    // A public `Constant(NaN)` or a caller's `Widths` are not checked as
    // parsed widths are (NaN widths and extents were written, found by
    // review).
    // Bounded widths (checked per point, interpolated linearly) are
    // finite and at least 0 wherever `t` is finite, which the finite
    // positions just checked show (a NaN `t` gives a NaN position).
    let scan = widths.filter(|w| !(w.bounded() && piece.positions.len() == piece.samples()));
    if let Some(w) = scan {
        let bad = |x: f32| !(x.is_finite() && x >= 0.0);
        let mut first_bad = None;
        match w.constant() {
            Some(x) => first_bad = (bad(x) && piece.samples() > 0).then_some((0, x)),
            None => {
                let mut places = Places::default();
                piece.for_each_sample(|c, segment, t, k| {
                    if first_bad.is_none() {
                        let x = w.width_in_order(&mut places, c, segment, t);
                        first_bad = bad(x).then_some((k, x));
                    }
                });
            }
        }
        if let Some((k, x)) = first_bad {
            return Err(io::Error::new(io::ErrorKind::InvalidData, format!("sample {}'s width is {x}: a width must be finite and at least 0", piece.first_sample + k as u64)));
        }
    }
    if let Some(frames) = piece.frames {
        let numbers = |f: &crate::frames::Frame<glam::Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array());
        if !frames.iter().all(|f| all_finite(numbers(f).as_flattened())) {
            return not_finite(frames.iter().position(|f| !all_finite(numbers(f).as_flattened())).unwrap_or(0), "'s frame");
        }
    }
    Ok(())
}

/// The widest curve of the batch (2 for an empty one).
fn max_dim(layout: &Layout) -> usize {
    layout.curves.iter().map(|c| c.dim).max().unwrap_or(2)
}

/// What the input asks that the output format cannot hold (a 4-D curve
/// in USD, a strand too long for `.hair`, counts beyond a format's
/// integers): the input's fault, not the output's. Carried inside the
/// `io::Error` of the sink (kind `InvalidInput`), where the command finds
/// it to name the input file.
#[derive(Debug)]
pub struct FormatLimit {
    /// The curve at fault, where one is, as the batch counts them: a
    /// shard's first curve is 0 (see [`FormatLimit::message`]).
    pub curve: Option<usize>,
    /// What the format cannot hold, after `curve N` where there is one.
    pub what: String,
}

impl FormatLimit {
    /// The message, its curve numbered from `first_curve` (a shard's first
    /// curve in its input; 0 for a whole input).
    #[must_use]
    pub fn message(&self, first_curve: usize) -> String {
        match self.curve {
            Some(c) => format!("curve {} {}", first_curve + c, self.what),
            None => self.what.clone(),
        }
    }
}

impl std::fmt::Display for FormatLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message(0))
    }
}

impl std::error::Error for FormatLimit {}

/// A [`FormatLimit`] of the whole output.
fn too_big(what: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, FormatLimit { curve: None, what })
}

/// A [`FormatLimit`] of the batch's curve `curve`.
fn too_big_in(curve: usize, what: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, FormatLimit { curve: Some(curve), what })
}

const AXES: [&str; 4] = ["x", "y", "z", "w"];

/// Rows of at most this many samples per segment have their `t,u` text
/// cached per segment index: a groom's strands repeat them. The cache
/// holds every `j` of the divisor, so a longer row (few of them, each
/// of many samples) would rebuild it piece by piece: a segment of 4·10⁶
/// samples took over a minute and 650 MB, and 10⁹ aborted on 80 GB
/// (found by review).
const CSV_CACHED_DIVISOR: u32 = 1024;

/// Segment indices below this have their uniform `t,u` text cached by the
/// CSV encoder (hair strands have tens of segments; a long curve's
/// segments would each be written once).
const CSV_CACHED_SEGMENTS: usize = 256;

/// Room for a CSV row's `curve,segment,` and for a cached `t,u`: 42 and
/// about 45 bytes at most (the longer `t,u` of huge divisors go uncached).
const CSV_SHORT: usize = 64;

/// CSV: `curve,segment,t,u,x,y[,z[,w]]` and `dx,…` with derivatives; curves
/// narrower than the widest leave their missing columns empty.
pub struct Csv<'a> {
    /// Whether the pieces carry derivatives (their columns are in the header).
    pub derivatives: bool,
    /// Also second derivatives (`dd…` columns after the `d…` ones).
    pub second_derivatives: bool,
    /// Also each sample's frame (`tx,ty,tz,nx,ny,nz,bx,by,bz`, after them).
    pub frames: bool,
    /// A `width` column, last.
    pub widths: Option<&'a dyn Widths>,
    /// Added to every `curve` column: the index in the whole input of the
    /// batch's first curve, when the batch is one shard of it (0 otherwise).
    pub first_curve: usize,
    /// Coordinate columns at least (the whole input's widest curve, so that
    /// every shard of it has the same header); 0 for the batch's widest.
    /// At most 4, as a curve's width: more fails the header
    /// ([`io::ErrorKind::InvalidInput`]).
    pub columns: usize,
    /// f32 samples or the f64 reference.
    pub precision: Precision,
}

impl Encoder for Csv<'_> {
    fn widths(&self) -> Option<&dyn Widths> {
        self.widths
    }

    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        if self.columns > AXES.len() {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("{} coordinate columns asked for; a curve has at most {}", self.columns, AXES.len())));
        }
        let dim = max_dim(layout).max(self.columns);
        let mut header = vec!["curve".to_string(), "segment".into(), "t".into(), "u".into()];
        header.extend(AXES[..dim].iter().map(|a| a.to_string()));
        if self.derivatives {
            header.extend(AXES[..dim].iter().map(|a| format!("d{a}")));
        }
        if self.second_derivatives {
            header.extend(AXES[..dim].iter().map(|a| format!("dd{a}")));
        }
        if self.frames {
            header.extend(["t", "n", "b"].iter().flat_map(|v| AXES[..3].iter().map(move |a| format!("{v}{a}"))));
        }
        if self.widths.is_some() {
            header.push("width".into());
        }
        out.extend_from_slice(header.join(",").as_bytes());
        out.push(b'\n');
        Ok(())
    }

    fn needs(&self) -> Needs {
        // The spans give the `u` column.
        Needs { spans: true, frames: self.frames, ..Needs::numbers(self.precision, self.derivatives || self.second_derivatives) }
    }

    fn least_bytes(&self, layout: &Layout) -> u64 {
        // curve, segment, t, u, the position and the rest.
        least_text(layout, |dim| 4 + dim as u64 + extra_numbers(dim, self.derivatives, self.second_derivatives, self.frames, self.widths.is_some()))
    }

    fn derivatives(&self) -> (bool, bool) {
        (self.derivatives, self.second_derivatives)
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let width = max_dim(piece.layout).max(self.columns);
        out.reserve(piece.positions.len() * 48);
        // The text of `curve,segment,` once per row, and of each uniform
        // `t = j/n, u = segment + t` once per segment index and divisor:
        // the strands of a groom repeat them.
        let (mut prefix, mut divisor) = (Vec::new(), 0);
        // Per segment index, once built: the text of each j (None where too long).
        let mut tu: Vec<Option<Vec<Option<Short<CSV_SHORT>>>>> = Vec::new();
        let mut places = Places::default();
        piece.for_each_row(|curve, segment, js, param, k0| {
            let uniform = match param {
                RowParam::Uniform(n) => Some(*n),
                _ => None,
            };
            if let Some(n) = uniform.filter(|&n| n != divisor) {
                (divisor, tu) = (n, Vec::new());
            }
            // Cached where u is segment + t (unit spans from the segment index).
            let cached = uniform.is_some_and(|n| n <= CSV_CACHED_DIVISOR) && segment < CSV_CACHED_SEGMENTS && piece.span(curve, segment) == 1.0 && piece.u(curve, segment, 0.0) == segment as f64;
            if cached {
                if tu.len() <= segment {
                    tu.resize(segment + 1, None);
                }
                tu[segment].get_or_insert_with(|| {
                    let mut text = Vec::new();
                    (0..=divisor)
                        .map(|j| {
                            let t = f64::from(j) / f64::from(divisor);
                            text.clear();
                            push_f64(&mut text, t);
                            text.push(b',');
                            push_f64(&mut text, piece.u(curve, segment, t));
                            Short::new(&text)
                        })
                        .collect()
                });
            }
            prefix.clear();
            push_uint(&mut prefix, (self.first_curve + curve) as u64);
            prefix.push(b',');
            push_uint(&mut prefix, segment as u64);
            prefix.push(b',');
            // At most 42 bytes: two u64 and two commas.
            let short_prefix = Short::<CSV_SHORT>::new(&prefix);
            let dim = piece.layout.curves[curve].dim;
            let exact = (self.precision == Precision::F64).then(|| reference(piece, curve, segment));
            // Derivatives in the curve's u: those in t over the segment's span.
            let span = piece.span(curve, segment);
            for (k, j) in (k0..).zip(js.start..js.end) {
                let t = param.t(j);
                match &short_prefix {
                    Some(p) => p.push_to(out),
                    None => out.extend_from_slice(&prefix),
                }
                match tu.get(segment).and_then(Option::as_ref).filter(|_| cached).and_then(|texts| texts.get(j as usize)?.as_ref()) {
                    Some(text) => text.push_to(out),
                    None => {
                        push_f64(out, t);
                        out.push(b',');
                        push_f64(out, piece.u(curve, segment, t));
                    }
                }
                match exact {
                    None => {
                        fields(out, piece.positions[k].to_array(), dim, width);
                        if let Some(v) = piece.velocities {
                            fields(out, in_u32(v[k], span, 1).to_array(), dim, width);
                        }
                        if let Some(a) = piece.accelerations {
                            fields(out, in_u32(a[k], span, 2).to_array(), dim, width);
                        }
                        if let Some(f) = piece.frames {
                            for v in [f[k].tangent, f[k].normal, f[k].binormal] {
                                for x in v.to_array() {
                                    out.push(b',');
                                    push_f32(out, x);
                                }
                            }
                        }
                    }
                    Some(s) => {
                        fields(out, s.position(t).to_array(), dim, width);
                        if self.derivatives {
                            fields(out, in_u(s.velocity(t), span, 1).to_array(), dim, width);
                        }
                        if self.second_derivatives {
                            fields(out, in_u(s.acceleration(t), span, 2).to_array(), dim, width);
                        }
                    }
                }
                if let Some(w) = self.widths {
                    out.push(b',');
                    push_f32(out, w.width_in_order(&mut places, curve, segment, t));
                }
                out.push(b'\n');
            }
        });
    }
}

/// The f64 segment behind a piece's row, for [`Precision::F64`].
fn reference<'a>(piece: &Piece<'a>, curve: usize, segment: usize) -> &'a Segment {
    piece.segment(curve, segment).expect("f64 output streams the segments")
}

/// A number of the text formats, in its shortest round-trip form.
trait Number: Copy {
    fn push(self, out: &mut Vec<u8>);
}
impl Number for f32 {
    fn push(self, out: &mut Vec<u8>) {
        push_f32(out, self);
    }
}
impl Number for f64 {
    fn push(self, out: &mut Vec<u8>) {
        push_f64(out, self);
    }
}

/// `,v0,v1,…` for `width` columns, the ones past `dim` empty.
fn fields<T: Number>(out: &mut Vec<u8>, v: [T; 4], dim: usize, width: usize) {
    for (i, x) in v.into_iter().take(width).enumerate() {
        out.push(b',');
        if i < dim {
            x.push(out);
        }
    }
}

/// JSON: `{"curves": [{"dim", "segments", "segment": [...], "t": [...],
/// "positions": [[...]], "derivatives": [[...]]}]}`, one curve a line.
pub struct Json<'a> {
    /// Whether the pieces carry derivatives.
    pub derivatives: bool,
    /// Also a `"second_derivatives"` list per curve.
    pub second_derivatives: bool,
    /// Also a `"frames"` list per curve: `[[tx,ty,tz],[nx,ny,nz],[bx,by,bz]]` per sample.
    pub frames: bool,
    /// A `"widths"` list per curve, last.
    pub widths: Option<&'a dyn Widths>,
    /// f32 samples or the f64 reference.
    pub precision: Precision,
}

fn json_vec<T: Number>(out: &mut Vec<u8>, v: [T; 4], dim: usize) {
    out.push(b'[');
    for (i, x) in v.into_iter().take(dim).enumerate() {
        if i > 0 {
            out.push(b',');
        }
        x.push(out);
    }
    out.push(b']');
}

/// The lists of a JSON curve object, in order; derivatives and widths only
/// when asked for.
const JSON_LISTS: [&str; 8] = ["segment", "t", "u", "positions", "derivatives", "second_derivatives", "frames", "widths"];

impl Json<'_> {
    /// Which of [`JSON_LISTS`] section `section` writes: the lists asked
    /// for, in order.
    fn list_of(&self, section: usize) -> usize {
        let asked = self.asked();
        (0..JSON_LISTS.len()).filter(|&l| asked[l]).nth(section).unwrap_or(JSON_LISTS.len() - 1)
    }

    /// Which of [`JSON_LISTS`] the curves hold.
    fn asked(&self) -> [bool; JSON_LISTS.len()] {
        [true, true, true, true, self.derivatives, self.second_derivatives, self.frames, self.widths.is_some()]
    }

    /// The opening of curve `c`'s object up to its first list.
    fn open(piece: &Piece<'_>, c: usize, out: &mut Vec<u8>) {
        let l = &piece.layout.curves[c];
        out.extend_from_slice(b"  {\"dim\": ");
        push_uint(out, l.dim as u64);
        out.extend_from_slice(b", \"segments\": ");
        push_uint(out, l.segments as u64);
        out.extend_from_slice(b", \"segment\": [");
    }

    /// The closing of curve `c`'s object.
    fn close(piece: &Piece<'_>, c: usize, out: &mut Vec<u8>) {
        out.push(b'}');
        if c + 1 < piece.layout.curves.len() {
            out.push(b',');
        }
        out.push(b'\n');
    }

    /// Writes list `section` (segment, t, positions, derivatives) of the
    /// piece's samples; `more` tells whether items precede them in the list.
    fn list(&self, piece: &Piece<'_>, section: usize, mut more: bool, out: &mut Vec<u8>) {
        let (list, exact) = (self.list_of(section), self.precision == Precision::F64);
        let mut places = Places::default();
        piece.for_each_sample(|c, segment, t, k| {
            if more {
                out.push(b',');
            }
            more = true;
            let dim = piece.layout.curves[c].dim;
            let span = piece.span(c, segment);
            match (list, exact) {
                (7, _) => push_f32(out, self.widths.map_or(0.0, |w| w.width_in_order(&mut places, c, segment, t))),
                (6, _) => {
                    let f = piece.frames.expect("frames were computed")[k];
                    out.push(b'[');
                    for (i, v) in [f.tangent, f.normal, f.binormal].into_iter().enumerate() {
                        if i > 0 {
                            out.push(b',');
                        }
                        json_vec(out, v.extend(0.0).to_array(), 3);
                    }
                    out.push(b']');
                }
                (0, _) => push_uint(out, segment as u64),
                (1, _) => push_f64(out, t),
                (2, _) => push_f64(out, piece.u(c, segment, t)),
                (3, false) => json_vec(out, piece.positions[k].to_array(), dim),
                (5, false) => json_vec(out, in_u32(piece.accelerations.expect("second derivatives were computed")[k], span, 2).to_array(), dim),
                (5, true) => json_vec(out, in_u(reference(piece, c, segment).acceleration(t), span, 2).to_array(), dim),
                (_, false) => json_vec(out, in_u32(piece.velocities.expect("derivatives were evaluated")[k], span, 1).to_array(), dim),
                (3, true) => json_vec(out, reference(piece, c, segment).position(t).to_array(), dim),
                (_, true) => json_vec(out, in_u(reference(piece, c, segment).velocity(t), piece.span(c, segment), 1).to_array(), dim),
            }
        });
    }

    /// What follows list `section` of a curve: the next list's opening or the end.
    fn after(&self, section: usize, out: &mut Vec<u8>) {
        if section + 1 < self.sections() {
            out.extend_from_slice(b"], \"");
            out.extend_from_slice(JSON_LISTS[self.list_of(section + 1)].as_bytes());
            out.extend_from_slice(b"\": [");
        } else {
            out.push(b']');
        }
    }
}

impl Encoder for Json<'_> {
    fn widths(&self) -> Option<&dyn Widths> {
        self.widths
    }

    fn header(&self, _: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        out.extend_from_slice(b"{\"curves\": [\n");
        Ok(())
    }

    fn sections(&self) -> usize {
        self.asked().iter().filter(|&&on| on).count()
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        if piece.whole {
            for c in piece.curves.clone() {
                let one = piece.curve(c);
                Self::open(piece, c, out);
                for section in 0..self.sections() {
                    self.list(&one, section, false, out);
                    self.after(section, out);
                }
                Self::close(piece, c, out);
            }
            return;
        }
        let c = piece.curves.start;
        if piece.section == 0 && piece.first {
            Self::open(piece, c, out);
        }
        self.list(piece, piece.section, !piece.first, out);
        if piece.last {
            self.after(piece.section, out);
            if piece.section + 1 == self.sections() {
                Self::close(piece, c, out);
            }
        }
    }

    fn footer(&self, _: &Layout, out: &mut Vec<u8>) {
        out.extend_from_slice(b"]}\n");
    }

    fn needs(&self) -> Needs {
        // The spans give the `u` column.
        Needs { spans: true, frames: self.frames, ..Needs::numbers(self.precision, self.derivatives || self.second_derivatives) }
    }

    fn least_bytes(&self, layout: &Layout) -> u64 {
        // segment, t, u, the position and the rest.
        least_text(layout, |dim| 3 + dim as u64 + extra_numbers(dim, self.derivatives, self.second_derivatives, self.frames, self.widths.is_some()))
    }

    fn derivatives(&self) -> (bool, bool) {
        (self.derivatives, self.second_derivatives)
    }
}

/// The documented little-endian binary layout (module docs).
pub struct Bin<'a> {
    /// Whether the pieces carry derivatives.
    pub derivatives: bool,
    /// Each curve's second derivatives after its derivatives (flag bit 3).
    pub second_derivatives: bool,
    /// Each curve's frames after those (flag bit 4): `T, N, B` per sample, 9 f32.
    pub frames: bool,
    /// Each curve's widths after its positions (and derivatives).
    pub widths: Option<&'a dyn Widths>,
    /// f32 samples or the f64 reference.
    pub precision: Precision,
}

/// A derivative of `order` (1 or 2) in the segment's `t` as one in the
/// curve's `u`: divided by the segment's `span` once per order, one
/// division at a time (a span of 10⁻²³ or 10²⁰ has a square beyond f32,
/// and one of 10⁻¹⁶² beyond f64, where the quotients are not).
pub fn in_u(d: DVec4, span: f64, order: i32) -> DVec4 {
    if order == 1 {
        d / span
    } else {
        d / span / span
    }
}

/// [`in_u`] of an f32 sample, in f64 (a span below f32's range is not 0).
pub fn in_u32(d: glam::Vec4, span: f64, order: i32) -> glam::Vec4 {
    if span == 1.0 {
        return d;
    }
    in_u(d.as_dvec4(), span, order).as_vec4()
}

/// Appends the first `dim` components of the f64 reference positions
/// (`block` 0), derivatives (1) or second derivatives (3) of the piece's
/// samples as little-endian f64, derivatives in `u`.
fn push_reference(out: &mut Vec<u8>, piece: &Piece<'_>, block: usize) {
    piece.for_each_sample(|c, segment, t, _| {
        let s = reference(piece, c, segment);
        let span = piece.span(c, segment);
        let v: DVec4 = match block {
            0 => s.position(t),
            1 => in_u(s.velocity(t), span, 1),
            _ => in_u(s.acceleration(t), span, 2),
        };
        for x in v.to_array().into_iter().take(piece.layout.curves[c].dim) {
            out.extend_from_slice(&x.to_le_bytes());
        }
    });
}

/// Appends the first `dim` components of every sample as little-endian f32.
fn push_packed(out: &mut Vec<u8>, samples: &[Vec4], dim: usize) {
    let start = out.len();
    out.resize(start + samples.len() * dim * 4, 0);
    let dst = &mut out[start..];
    if cfg!(target_endian = "little") {
        // Fixed-size copies the compiler turns into a few moves each.
        match dim {
            2 => pack::<8>(dst, samples),
            3 => pack::<12>(dst, samples),
            _ => pack::<16>(dst, samples),
        }
    } else {
        for (d, v) in dst.chunks_exact_mut(4).zip(samples.iter().flat_map(|v| v.to_array().into_iter().take(dim))) {
            d.copy_from_slice(&v.to_le_bytes());
        }
    }
}

/// The first `B` bytes of every sample's in-memory (little-endian) form.
#[inline]
fn pack<const B: usize>(dst: &mut [u8], samples: &[Vec4]) {
    for (d, v) in dst.chunks_exact_mut(B).zip(samples) {
        d.copy_from_slice(&bytemuck::bytes_of(v)[..B]);
    }
}

impl Bin<'_> {
    /// What section `section` of a curve holds: 0 positions, 1
    /// derivatives, 3 second derivatives, 4 frames, 2 widths, in that
    /// order, those asked for.
    fn block_of(&self, section: usize) -> usize {
        self.asked().iter().filter(|(_, on)| *on).nth(section).map_or(2, |(b, _)| *b)
    }

    /// The blocks of a curve in order, each with whether it is written.
    fn asked(&self) -> [(usize, bool); 5] {
        [(0, true), (1, self.derivatives), (3, self.second_derivatives), (4, self.frames), (2, self.widths.is_some())]
    }

    /// Writes block `block` of the piece's samples (one curve's, or a part of one).
    fn block(&self, piece: &Piece<'_>, block: usize, out: &mut Vec<u8>) {
        let f64 = self.precision == Precision::F64;
        match (block, f64) {
            (2, _) => {
                let w = self.widths.expect("widths were asked for");
                let mut places = Places::default();
                piece.for_each_sample(|c, segment, t, _| {
                    let x = w.width_in_order(&mut places, c, segment, t);
                    if f64 {
                        out.extend_from_slice(&f64::from(x).to_le_bytes());
                    } else {
                        out.extend_from_slice(&x.to_le_bytes());
                    }
                });
            }
            (4, _) => {
                for f in piece.frames.expect("frames were computed") {
                    for v in [f.tangent, f.normal, f.binormal] {
                        for x in v.to_array() {
                            out.extend_from_slice(&x.to_le_bytes());
                        }
                    }
                }
            }
            (_, true) => push_reference(out, piece, block),
            (3, false) => {
                // In u: each over its segment's span squared.
                let a = piece.accelerations.expect("second derivatives were computed");
                piece.for_each_sample(|c, segment, _, k| {
                    let span = piece.span(c, segment);
                    let d = in_u32(a[k], span, 2);
                    for x in d.to_array().into_iter().take(piece.layout.curves[c].dim) {
                        out.extend_from_slice(&x.to_le_bytes());
                    }
                });
            }
            (1, false) if !piece.unit_spans() => {
                // Derivatives in u: each over its segment's span.
                let v = piece.velocities.expect("derivatives were evaluated");
                piece.for_each_sample(|c, segment, _, k| {
                    let d = in_u32(v[k], piece.span(c, segment), 1);
                    for x in d.to_array().into_iter().take(piece.layout.curves[c].dim) {
                        out.extend_from_slice(&x.to_le_bytes());
                    }
                });
            }
            (_, false) => {
                let dim = piece.layout.curves[piece.curves.start].dim;
                let data = if block == 0 { piece.positions } else { piece.velocities.expect("derivatives were evaluated") };
                push_packed(out, data, dim);
            }
        }
    }
}

impl Encoder for Bin<'_> {
    fn widths(&self) -> Option<&dyn Widths> {
        self.widths
    }

    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        let count = u32::try_from(layout.curves.len()).map_err(|_| too_big(format!("{} curves do not fit the bin format's u32 count", layout.curves.len())))?;
        out.extend_from_slice(BIN_MAGIC);
        out.extend_from_slice(&BIN_VERSION.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        let flags = if self.derivatives { BIN_DERIVATIVES } else { 0 }
            | if self.precision == Precision::F64 { BIN_F64 } else { 0 }
            | if self.widths.is_some() { BIN_WIDTHS } else { 0 }
            | if self.second_derivatives { BIN_SECOND_DERIVATIVES } else { 0 }
            | if self.frames { BIN_FRAMES } else { 0 };
        out.extend_from_slice(&flags.to_le_bytes());
        for (i, c) in layout.curves.iter().enumerate() {
            let samples = u32::try_from(c.samples).map_err(|_| too_big_in(i, format!("has {} samples; the bin format counts them in a u32", c.samples)))?;
            out.extend_from_slice(&(c.dim as u32).to_le_bytes());
            out.extend_from_slice(&samples.to_le_bytes());
        }
        Ok(())
    }

    fn sections(&self) -> usize {
        self.asked().iter().filter(|(_, on)| *on).count()
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        if !piece.whole {
            self.block(piece, self.block_of(piece.section), out);
            return;
        }
        for c in piece.curves.clone() {
            let one = piece.curve(c);
            for section in 0..self.sections() {
                self.block(&one, self.block_of(section), out);
            }
        }
    }

    fn needs(&self) -> Needs {
        Needs { frames: self.frames, ..Needs::numbers(self.precision, self.derivatives || self.second_derivatives) }
    }

    fn least_bytes(&self, layout: &Layout) -> u64 {
        // Exactly: the header, and per sample its numbers (frames in f32
        // whatever the precision).
        let number = if self.precision == Precision::F64 { 8 } else { 4 };
        let per_sample = |dim: usize| ((dim * (1 + usize::from(self.derivatives) + usize::from(self.second_derivatives)) + usize::from(self.widths.is_some())) * number + 36 * usize::from(self.frames)) as u64;
        let data = layout.curves.iter().map(|c| c.samples.saturating_mul(per_sample(c.dim))).fold(0u64, u64::saturating_add);
        (16 + 8 * layout.curves.len() as u64).saturating_add(data)
    }

    fn derivatives(&self) -> (bool, bool) {
        (self.derivatives, self.second_derivatives)
    }
}

/// `PREFIXx y z` lines, one per sample (the text vertices of PLY and OBJ).
fn push_xyz_lines(out: &mut Vec<u8>, prefix: &[u8], samples: &[Vec4]) {
    for p in samples {
        out.extend_from_slice(prefix);
        push_f32(out, p.x);
        out.push(b' ');
        push_f32(out, p.y);
        out.push(b' ');
        push_f32(out, p.z);
        out.push(b'\n');
    }
}

/// The number of edges of a batch drawn as one line strip per curve.
fn edge_count(layout: &Layout) -> u64 {
    layout.curves.iter().map(|c| c.samples.saturating_sub(1)).sum()
}

/// The edges `(k, k + 1)` of the piece's curves, by global sample index.
fn for_each_edge(piece: &Piece<'_>, mut f: impl FnMut(u64)) {
    if !piece.whole {
        // Only whole curves reach trailer passes in pieces of rows too: the
        // rows tell where this part of the curve lies.
        let l = &piece.layout.curves[piece.curves.start];
        let n = piece.samples() as u64;
        let end = (piece.first_sample + n).min(l.first_sample + l.samples - 1);
        for k in piece.first_sample..end {
            f(k);
        }
        return;
    }
    for c in &piece.layout.curves[piece.curves.clone()] {
        for k in c.first_sample..(c.first_sample + c.samples).saturating_sub(1) {
            f(k);
        }
    }
}

/// PLY: one vertex per sample (z = 0 for 2-D curves) and one edge per pair
/// of consecutive samples of a curve (a line strip per curve), binary
/// little-endian by default or ASCII.
pub struct Ply<'a> {
    /// ASCII instead of binary.
    pub ascii: bool,
    /// A `width` property per vertex.
    pub widths: Option<&'a dyn Widths>,
}

impl Encoder for Ply<'_> {
    fn widths(&self) -> Option<&dyn Widths> {
        self.widths
    }

    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        // Edge indices are PLY `int`s.
        if layout.samples > i32::MAX as u64 {
            return Err(too_big(format!("{} samples do not fit PLY's int vertex indices", layout.samples)));
        }
        let format = if self.ascii { "ascii" } else { "binary_little_endian" };
        let width = if self.widths.is_some() { "property float width\n" } else { "" };
        let text = format!(
            "ply\nformat {format} 1.0\ncomment splajn tessellation, one line strip per curve\n\
             element vertex {}\nproperty float x\nproperty float y\nproperty float z\n{width}\
             element edge {}\nproperty int vertex1\nproperty int vertex2\nend_header\n",
            layout.samples,
            edge_count(layout)
        );
        out.extend_from_slice(text.as_bytes());
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        match (self.widths, self.ascii) {
            (None, true) => push_xyz_lines(out, b"", piece.positions),
            (None, false) => push_packed(out, piece.positions, 3),
            (Some(w), ascii) => {
                let mut places = Places::default();
                piece.for_each_sample(|c, segment, t, k| {
                    let (p, width) = (piece.positions[k], w.width_in_order(&mut places, c, segment, t));
                    if ascii {
                        for (i, x) in [p.x, p.y, p.z, width].into_iter().enumerate() {
                            if i > 0 {
                                out.push(b' ');
                            }
                            push_f32(out, x);
                        }
                        out.push(b'\n');
                    } else {
                        for x in [p.x, p.y, p.z, width] {
                            out.extend_from_slice(&x.to_le_bytes());
                        }
                    }
                });
            }
        }
    }

    fn trailers(&self) -> usize {
        1
    }

    fn trailer(&self, _: usize, piece: &Piece<'_>, out: &mut Vec<u8>) {
        for_each_edge(piece, |k| {
            if self.ascii {
                push_uint(out, k);
                out.push(b' ');
                push_uint(out, k + 1);
                out.push(b'\n');
            } else {
                out.extend_from_slice(&(k as i32).to_le_bytes());
                out.extend_from_slice(&(k as i32 + 1).to_le_bytes());
            }
        });
    }
}

/// Wavefront OBJ: `v` per sample and one `l` polyline per curve, named
/// `curveN` by its index.
#[derive(Debug, Clone, Copy, Default)]
pub struct Obj {
    /// Added to every polyline's curve index: the index in the whole input
    /// of the batch's first curve, when the batch is one shard of it (0
    /// otherwise), so that a curve keeps its name in every shard.
    pub first_curve: usize,
}

impl Encoder for Obj {
    fn header(&self, _: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        out.extend_from_slice(b"# splajn tessellation: one polyline per curve\n");
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        push_xyz_lines(out, b"v ", piece.positions);
    }

    fn trailers(&self) -> usize {
        1
    }

    fn trailer(&self, _: usize, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let mut line = |c: usize, from: u64, to: u64, open: bool, close: bool| {
            if open {
                out.extend_from_slice(b"o curve");
                push_uint(out, (self.first_curve + c) as u64);
                // A line needs two vertices: a curve of one sample is a point.
                out.extend_from_slice(if piece.layout.curves[c].samples == 1 { b"\np" } else { b"\nl" });
            }
            for k in from..to {
                out.push(b' ');
                push_uint(out, k + 1);
            }
            if close {
                out.push(b'\n');
            }
        };
        if piece.whole {
            // A curve left out of the batch (no samples) gets no polyline.
            for c in piece.curves.clone().filter(|&c| piece.layout.curves[c].samples > 0) {
                let l = &piece.layout.curves[c];
                line(c, l.first_sample, l.first_sample + l.samples, true, true);
            }
        } else {
            let from = piece.first_sample;
            line(piece.curves.start, from, from + piece.samples() as u64, piece.first, piece.last);
        }
    }
}

/// Cem Yuksel's HAIR format: the samples as strands, with the per-point
/// thickness, transparency and colour of a HAIR input interpolated
/// linearly at each sample's place along its strand; from a JSON input,
/// its widths as the thickness ([`Hair::with_widths`]).
pub struct Hair<'a> {
    /// The input file, whose header defaults and attributes carry over.
    pub input: Option<&'a HairFile>,
    /// A JSON input's widths, written as the thickness array (they were
    /// dropped: the strands came out at the default thickness of 1).
    json_widths: Option<&'a dyn Widths>,
    /// Index of each input strand's first point (with the total at the end).
    pub starts: Vec<usize>,
    /// The input point each curve passes at `u = 0` (1 for open ends), and
    /// whether indices wrap around (closed curves).
    pub offset: (usize, bool),
    /// Whether the input's thickness makes bounded widths
    /// ([`Widths::bounded`]), once asked.
    bounded: std::sync::OnceLock<bool>,
}

impl<'a> Hair<'a> {
    /// The encoder for strands read from `input` (or from JSON when `None`).
    #[must_use]
    pub fn new(input: Option<&'a HairFile>, offset: (usize, bool)) -> Self {
        let mut starts = vec![0];
        if let Some(h) = input {
            starts.reserve(h.strand_points.len());
            let mut at = 0usize;
            for &n in &h.strand_points {
                at += n as usize;
                starts.push(at);
            }
        }
        Hair { input, json_widths: None, starts, offset, bounded: std::sync::OnceLock::new() }
    }

    /// The encoder for strands from a JSON input whose curves have
    /// `widths`: each sample's width is its point's thickness.
    #[must_use]
    pub fn with_widths(offset: (usize, bool), widths: &'a dyn Widths) -> Self {
        Hair { json_widths: Some(widths), ..Hair::new(None, offset) }
    }

    /// Where the point at `(segment, t)` of curve `c` lies along its input
    /// strand ([`place`]): attributes are interpolated linearly there.
    #[inline(always)]
    fn place(&self, c: usize, segment: usize, t: f64) -> (usize, usize, f32) {
        place(self.starts[c], self.starts[c + 1] - self.starts[c], self.offset, segment, t)
    }

    /// [`Hair::place`] for samples in order, through `places`.
    #[inline(always)]
    fn place_in_order(&self, places: &mut Places, c: usize, segment: usize, t: f64) -> (usize, usize, f32) {
        places.place(c, self.starts[c], self.starts[c + 1] - self.starts[c], self.offset, segment, t)
    }

    /// The attributes present, in file order: (flag, components).
    fn attributes(&self) -> Vec<u32> {
        let Some(h) = self.input else { return self.json_widths.map(|_| vec![THICKNESS_BIT]).unwrap_or_default() };
        let mut a = Vec::new();
        if h.thickness.is_some() {
            a.push(THICKNESS_BIT);
        }
        if h.transparency.is_some() {
            a.push(TRANSPARENCY_BIT);
        }
        if h.colors.is_some() {
            a.push(COLORS_BIT);
        }
        a
    }
}

/// A `.hair` input's thickness as widths: per point, or the file's default.
impl Widths for Hair<'_> {
    fn width(&self, c: usize, segment: usize, t: f64) -> f32 {
        match self.input {
            Some(HairFile { thickness: Some(v), .. }) => {
                let (a, b, w) = self.place(c, segment, t);
                v[a] + (v[b] - v[a]) * w
            }
            Some(h) => h.default_thickness,
            None => 1.0,
        }
    }

    fn width_in_order(&self, places: &mut Places, c: usize, segment: usize, t: f64) -> f32 {
        match self.input {
            Some(HairFile { thickness: Some(v), .. }) => {
                let (a, b, w) = self.place_in_order(places, c, segment, t);
                v[a] + (v[b] - v[a]) * w
            }
            _ => self.width(c, segment, t),
        }
    }

    fn constant(&self) -> Option<f32> {
        match self.input {
            Some(HairFile { thickness: Some(_), .. }) => None,
            Some(h) => Some(h.default_thickness),
            None => Some(1.0),
        }
    }

    fn bounded(&self) -> bool {
        *self.bounded.get_or_init(|| match self.input {
            Some(HairFile { thickness: Some(v), .. }) => crate::io::widths::all_bounded(v),
            _ => false,
        })
    }
}

impl Encoder for Hair<'_> {
    fn cannot_hold(&self, layout: &Layout, strand: usize) -> Option<String> {
        let points = layout.curves[strand].samples;
        (points > 65536).then(|| format!("has {points} points; a tessellated strand may have at most 65536"))
    }

    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        // Strands left out of the batch (no samples) are not written.
        let kept = layout.curves.iter().filter(|c| c.samples > 0).count();
        let strands = u32::try_from(kept).map_err(|_| too_big(format!("{kept} strands do not fit a HAIR header")))?;
        let points = u32::try_from(layout.samples).map_err(|_| too_big(format!("{} points do not fit a HAIR header", layout.samples)))?;
        if let Some(limit) = unheld(self, layout).next() {
            // (The command names a .hair input's strand as a strand.)
            return Err(io::Error::new(io::ErrorKind::InvalidInput, limit));
        }
        let flags = self.attributes().iter().fold(SEGMENTS_BIT | POINTS_BIT, |a, b| a | b);
        let (segments, thickness, transparency, color, info) = match self.input {
            Some(h) => (h.default_segments, h.default_thickness, h.default_transparency, h.default_color, h.info),
            None => (0, 1.0, 0.0, [1.0; 3], [0; 88]),
        };
        out.extend_from_slice(b"HAIR");
        for v in [strands, points, flags, segments] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in [thickness, transparency, color[0], color[1], color[2]] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&info);
        for c in layout.curves.iter().filter(|c| c.samples > 0) {
            out.extend_from_slice(&((c.samples - 1) as u16).to_le_bytes());
        }
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        push_packed(out, piece.positions, 3);
    }

    fn trailers(&self) -> usize {
        self.attributes().len()
    }

    fn widths(&self) -> Option<&dyn Widths> {
        self.json_widths
    }

    fn trailer(&self, pass: usize, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let mut places = Places::default();
        let Some(h) = self.input else {
            if let Some(w) = self.json_widths {
                piece.for_each_sample(|c, segment, t, _| out.extend_from_slice(&w.width_in_order(&mut places, c, segment, t).to_le_bytes()));
            }
            return;
        };
        let attribute = self.attributes()[pass];
        piece.for_each_sample(|c, segment, t, _| {
            let (a, b, w) = self.place_in_order(&mut places, c, segment, t);
            // In f64: `q − p` of finite f32s may pass f32's range
            // (transparency 3.4·10³⁸ beside −3.4·10³⁸ gave NaN and
            // infinities, found by review); the result lies between them.
            let lerp = |p: f32, q: f32| (f64::from(p) + (f64::from(q) - f64::from(p)) * f64::from(w)) as f32;
            match attribute {
                THICKNESS_BIT => out.extend_from_slice(&h.thickness.as_ref().map_or(0.0, |v| lerp(v[a], v[b])).to_le_bytes()),
                TRANSPARENCY_BIT => out.extend_from_slice(&h.transparency.as_ref().map_or(0.0, |v| lerp(v[a], v[b])).to_le_bytes()),
                _ => {
                    if let Some(col) = &h.colors {
                        for (&x, &y) in col[a].iter().zip(&col[b]) {
                            out.extend_from_slice(&lerp(x, y).to_le_bytes());
                        }
                    }
                }
            }
        });
    }
}

/// What `usda` output holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UsdCurves {
    /// `type = "linear"`: the tessellated samples.
    Linear,
    /// `type = "cubic"`, `basis = "bezier"`: each segment's exact Bézier
    /// control points, consecutive segments sharing their end point
    /// (`3·segments + 1` per curve). Every kind of splajn is piecewise
    /// cubic, so this is the curve itself, with no tessellation.
    Bezier,
    /// `basis = "catmullRom"`, `wrap = "pinned"`: the input points. Only for
    /// Catmull–Rom with duplicated ends, which is what USD's pinned
    /// Catmull–Rom means (each end point repeated once as its phantom).
    CatmullRom,
}

/// USD ASCII: one `BasisCurves` prim `/curves` holding every curve, with
/// `curveVertexCounts`, `points`, the widths of a `.hair` input (its
/// thickness: per point, or the file's default) and the extent.
///
/// The extent bounds the curve itself: the points, and for Catmull–Rom
/// also the segments' Bézier control points (the curve may leave the hull
/// of its points), grown by half the largest width as USD does.
pub struct Usda<'a> {
    /// What the points are.
    pub curves: UsdCurves,
    /// The widths (none: no widths authored).
    pub widths: Option<&'a dyn Widths>,
    /// Author each sample's frame binormal `B = T × N` as `normals` (linear
    /// curves; the stream must compute frames): renderers draw such curves
    /// as ribbons facing them, which then lie along the rotation-minimising
    /// normal `N`, as [`crate::mesh::Mesh::Ribbon`]'s strips do.
    pub normals: bool,
    /// The bound of what the pieces wrote so far, and their largest width.
    seen: Mutex<Bound>,
    /// The first curve with samples (whose first item has no comma).
    first_written: std::sync::atomic::AtomicUsize,
}

/// The arrays a `Usda` encoder writes after the points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UsdArray {
    Widths,
    Normals,
}

/// An axis-aligned box and the largest width seen.
#[derive(Debug, Clone, Copy)]
struct Bound {
    min: [f32; 3],
    max: [f32; 3],
    width: f32,
}

impl Bound {
    const EMPTY: Bound = Bound { min: [f32::INFINITY; 3], max: [f32::NEG_INFINITY; 3], width: 0.0 };

    fn add(&mut self, p: [f32; 3]) {
        self.merge(&Bound { min: p, max: p, width: 0.0 });
    }

    fn merge(&mut self, o: &Bound) {
        self.min = std::array::from_fn(|i| self.min[i].min(o.min[i]));
        self.max = std::array::from_fn(|i| self.max[i].max(o.max[i]));
        self.width = self.width.max(o.width);
    }
}

/// The first three coordinates (z = 0 for 2-D curves) as f32.
fn xyz(v: DVec4) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Appends one array item: a new line for a curve's first, and no comma
/// before the array's first.
fn usd_item(out: &mut Vec<u8>, curve: usize, opens_curve: bool, first_curve: usize) {
    match (opens_curve, curve == first_curve) {
        (true, true) => out.extend_from_slice(b"\n        "),
        (true, false) => out.extend_from_slice(b",\n        "),
        _ => out.extend_from_slice(b", "),
    }
}

fn usd_point(out: &mut Vec<u8>, p: [f32; 3]) {
    out.push(b'(');
    usd_f32(out, p[0]);
    out.extend_from_slice(b", ");
    usd_f32(out, p[1]);
    out.extend_from_slice(b", ");
    usd_f32(out, p[2]);
    out.push(b')');
}

/// A number as USD reads it without complaint: plain decimals, as the
/// other formats write them, but a whole number beyond a 64-bit integer
/// with a `.0` (USD warns, once per number, about integer literals out of
/// range before it reads them as doubles).
fn usd_f32(out: &mut Vec<u8>, x: f32) {
    let start = out.len();
    push_f32(out, x);
    if x.abs() >= 9.2e18 && !out[start..].contains(&b'.') {
        out.extend_from_slice(b".0");
    }
}

impl<'a> Usda<'a> {
    /// The encoder, with `widths` if any.
    #[must_use]
    pub fn new(curves: UsdCurves, widths: Option<&'a dyn Widths>) -> Self {
        Usda { curves, widths, normals: false, seen: Mutex::new(Bound::EMPTY), first_written: 0.into() }
    }

    /// The encoder with each sample's frame normal authored as `normals`
    /// (linear curves; stream with [`StreamOptions::frames`]).
    #[must_use]
    pub fn with_normals(self) -> Self {
        Usda { normals: true, ..self }
    }

    /// The trailer passes: per-point widths, then normals, as they apply.
    fn passes(&self) -> Vec<UsdArray> {
        let mut v = Vec::new();
        if self.per_point_widths() {
            v.push(UsdArray::Widths);
        }
        if self.normals && self.curves == UsdCurves::Linear {
            v.push(UsdArray::Normals);
        }
        v
    }

    /// Whether the widths vary (a trailer pass) rather than one for all.
    fn per_point_widths(&self) -> bool {
        self.widths.is_some_and(|w| w.constant().is_none())
    }

    /// The points of curve `c`.
    fn count(&self, layout: &Layout, c: usize) -> u64 {
        let l = &layout.curves[c];
        match self.curves {
            UsdCurves::Linear => l.samples,
            UsdCurves::Bezier => 3 * l.segments as u64 + 1,
            UsdCurves::CatmullRom => l.segments as u64 + 1,
        }
    }

    fn merge(&self, b: &Bound) {
        if let Ok(mut seen) = self.seen.lock() {
            seen.merge(b);
        }
    }
}

/// The end of an array of items, each written on a line of its own; an
/// empty one closes on its opening line (USD's parser refuses `[` and `]`
/// with only a line break between them).
fn usd_close(layout: &Layout) -> &'static [u8] {
    if layout.curves.iter().all(|c| c.samples == 0) {
        b"]"
    } else {
        b"\n    ]"
    }
}

impl Encoder for Usda<'_> {
    fn widths(&self) -> Option<&dyn Widths> {
        self.widths
    }

    fn cannot_hold(&self, layout: &Layout, c: usize) -> Option<String> {
        let (l, n) = (&layout.curves[c], self.count(layout, c));
        if l.samples == 0 {
            // Left out: not written.
            None
        } else if l.dim > 3 {
            Some(format!("is {}-D; USD points are 3-D", l.dim))
        } else if n < 2 {
            Some("has 1 sample; a USD curve needs at least 2 vertices (csv, json, bin, ply and obj hold a point)".into())
        } else if n > i32::MAX as u64 {
            Some(format!("has {n} points; USD counts them in an int"))
        } else {
            None
        }
    }

    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        if let Some(limit) = unheld(self, layout).next() {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, limit));
        }
        let (kind, basis, wrap) = match self.curves {
            UsdCurves::Linear => ("linear", None, "nonperiodic"),
            UsdCurves::Bezier => ("cubic", Some("bezier"), "nonperiodic"),
            UsdCurves::CatmullRom => ("cubic", Some("catmullRom"), "pinned"),
        };
        if let Ok(mut seen) = self.seen.lock() {
            *seen = Bound::EMPTY;
        }
        let first = layout.curves.iter().position(|c| c.samples > 0).unwrap_or(0);
        self.first_written.store(first, std::sync::atomic::Ordering::Relaxed);
        out.extend_from_slice(b"#usda 1.0\n(\n    defaultPrim = \"curves\"\n    doc = \"splajn tessellation\"\n)\n\ndef BasisCurves \"curves\"\n{\n");
        out.extend_from_slice(format!("    uniform token type = \"{kind}\"\n").as_bytes());
        if let Some(b) = basis {
            out.extend_from_slice(format!("    uniform token basis = \"{b}\"\n").as_bytes());
        }
        out.extend_from_slice(format!("    uniform token wrap = \"{wrap}\"\n    int[] curveVertexCounts = [").as_bytes());
        // Curves left out of the batch (no samples) are not written.
        for (k, c) in (0..layout.curves.len()).filter(|&c| layout.curves[c].samples > 0).enumerate() {
            let n = self.count(layout, c);
            if k > 0 {
                out.extend_from_slice(b", ");
            }
            push_uint(out, n);
        }
        out.extend_from_slice(b"]\n    point3f[] points = [");
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let mut bound = Bound::EMPTY;
        let first = self.first_written.load(std::sync::atomic::Ordering::Relaxed);
        let put = |out: &mut Vec<u8>, bound: &mut Bound, curve: usize, opens: bool, p: [f32; 3]| {
            usd_item(out, curve, opens, first);
            usd_point(out, p);
            bound.add(p);
        };
        match self.curves {
            UsdCurves::Linear => piece.for_each_sample(|c, _, _, k| {
                let p = piece.positions[k];
                put(out, &mut bound, c, piece.starts_curve(c, k), [p.x, p.y, p.z]);
            }),
            UsdCurves::Bezier | UsdCurves::CatmullRom => piece.for_each_row(|c, segment, js, _, _| {
                // A segment split into parts is written with its first part.
                if js.start != 0 {
                    return;
                }
                let s = reference(piece, c, segment);
                let last = segment + 1 == piece.layout.curves[c].segments;
                let b = s.bezier();
                if self.curves == UsdCurves::Bezier {
                    for (i, p) in b.iter().enumerate().take(if last { 4 } else { 3 }) {
                        put(out, &mut bound, c, segment == 0 && i == 0, xyz(*p));
                    }
                } else {
                    // Segment i of Catmull–Rom is V_{i−1} … V_{i+2}.
                    put(out, &mut bound, c, segment == 0, xyz(s.geometry[1]));
                    if last {
                        put(out, &mut bound, c, false, xyz(s.geometry[2]));
                    }
                    for p in b {
                        bound.add(xyz(p));
                    }
                }
            }),
        }
        self.merge(&bound);
    }

    fn trailers(&self) -> usize {
        self.passes().len()
    }

    fn trailer_evaluates(&self, pass: usize) -> bool {
        self.passes().get(pass) == Some(&UsdArray::Normals)
    }

    fn trailer(&self, pass: usize, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let passes = self.passes();
        let first = self.first_written.load(std::sync::atomic::Ordering::Relaxed);
        if piece.curves.start == 0 && piece.first {
            // Close the array before (the points, or the widths), open this one.
            out.extend_from_slice(usd_close(piece.layout));
            out.extend_from_slice(if pass == 0 { b"\n".as_slice() } else { b" (\n        interpolation = \"vertex\"\n    )\n".as_slice() });
            out.extend_from_slice(if passes[pass] == UsdArray::Normals { b"    normal3f[] normals = [".as_slice() } else { b"    float[] widths = [".as_slice() });
        }
        if passes[pass] == UsdArray::Normals {
            let frames = piece.frames.expect("normals are the frames'");
            piece.for_each_sample(|c, _, _, k| {
                usd_item(out, c, piece.starts_curve(c, k), first);
                // USD draws a curve with normals as a ribbon facing them:
                // the normal of `--mesh ribbon`'s strip (the binormal, so
                // that it lies along the rotation-minimising normal; +z
                // for a 2-D curve) makes it that strip. Authoring `N`
                // turned USD's strip 90° from the mesh's.
                let view = crate::mesh::Mesh::ribbon_view(piece.layout.curves[c].dim);
                usd_point(out, crate::mesh::ribbon_normal(&frames[k], view).to_array());
            });
            return;
        }
        let Some(widths) = self.widths else { return };
        let mut widest = 0.0f32;
        let mut places = Places::default();
        let mut put = |out: &mut Vec<u8>, c: usize, opens: bool, segment: usize, t: f64| {
            let w = widths.width_in_order(&mut places, c, segment, t);
            usd_item(out, c, opens, first);
            usd_f32(out, w);
            widest = widest.max(w);
        };
        match self.curves {
            // One per sample ("vertex").
            UsdCurves::Linear => piece.for_each_sample(|c, segment, t, k| put(out, c, piece.starts_curve(c, k), segment, t)),
            // One per segment end: at the input points (Catmull–Rom's
            // vertices, the Bézier curves' varying values).
            // (Uniform plans only: the command refuses exact output of others.)
            UsdCurves::Bezier | UsdCurves::CatmullRom => piece.for_each_row(|c, segment, js, param, _| {
                if js.start == 0 {
                    put(out, c, segment == 0, segment, 0.0);
                }
                let ends = matches!(param, RowParam::Uniform(n) if js.end > *n);
                if segment + 1 == piece.layout.curves[c].segments && ends {
                    put(out, c, false, segment, 1.0);
                }
            }),
        }
        self.merge(&Bound { width: widest, ..Bound::EMPTY });
    }

    fn footer(&self, layout: &Layout, out: &mut Vec<u8>) {
        let seen = self.seen.lock().map(|b| *b).unwrap_or(Bound::EMPTY);
        // Widths at the samples or the input points are per vertex; the
        // Bézier curves' at their segment ends, which USD calls varying.
        let interpolation = if self.curves == UsdCurves::Bezier { "varying" } else { "vertex" };
        let mut widest = seen.width;
        let passes = self.passes();
        if !passes.is_empty() && !layout.curves.is_empty() {
            // The first trailer piece of each pass closed the array before and opened its own.
            let interpolation = if passes.last() == Some(&UsdArray::Normals) { "vertex" } else { interpolation };
            out.extend_from_slice(usd_close(layout));
            out.extend_from_slice(format!(" (\n        interpolation = \"{interpolation}\"\n    )\n").as_bytes());
        } else {
            out.extend_from_slice(usd_close(layout));
            out.push(b'\n');
            for array in &passes {
                out.extend_from_slice(if *array == UsdArray::Normals { b"    normal3f[] normals = []\n".as_slice() } else { b"    float[] widths = []\n".as_slice() });
            }
        }
        if !self.per_point_widths() {
            if let Some(w) = self.widths.and_then(|w| w.constant()) {
                out.extend_from_slice(b"    float[] widths = [");
                usd_f32(out, w);
                out.extend_from_slice(b"] (\n        interpolation = \"constant\"\n    )\n");
                widest = w;
            }
        }
        if seen.min[0] <= seen.max[0] {
            let r = widest / 2.0;
            out.extend_from_slice(b"    float3[] extent = [");
            usd_point(out, seen.min.map(|x| x - r));
            out.extend_from_slice(b", ");
            usd_point(out, seen.max.map(|x| x + r));
            out.extend_from_slice(b"]\n");
        }
        out.extend_from_slice(b"}\n");
    }

    fn needs(&self) -> Needs {
        // Exact curves come from the segments, with nothing evaluated.
        let linear = self.curves == UsdCurves::Linear;
        Needs { evaluate: linear, segments: !linear, spans: false, frames: self.normals && linear }
    }
}
