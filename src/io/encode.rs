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
//! | 4 | u32 flags: bit 0 = derivatives present |
//! | 8·C | per curve: u32 width (2–4), u32 number of samples |
//! | … | per curve: samples × width f32 positions, then (if flagged) samples × width f32 derivatives |

use std::io::{self, Write};
use std::sync::Mutex;

use glam::Vec4;

use super::hair::{HairFile, COLORS_BIT, POINTS_BIT, SEGMENTS_BIT, THICKNESS_BIT, TRANSPARENCY_BIT};
use super::text::{push_f32, push_f64, push_uint};
use crate::batch::{Batch, Engine, Layout, Piece, StreamError, StreamOptions};

/// The `bin` format's magic bytes.
pub const BIN_MAGIC: &[u8; 4] = b"SPLJ";
/// The `bin` format's version.
pub const BIN_VERSION: u32 = 1;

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
    /// Encodes one piece of trailer pass `pass` (not evaluated).
    fn trailer(&self, _pass: usize, _piece: &Piece<'_>, _out: &mut Vec<u8>) {}
    /// Bytes after everything else.
    fn footer(&self, _layout: &Layout, _out: &mut Vec<u8>) {}
}

/// Streams `batch` through `encoder` into `w`: the pieces are evaluated
/// and encoded in parallel and written in order, with reused buffers.
/// `progress` is told the samples written after each piece.
pub fn write(
    batch: &Batch<'_>,
    engine: &Engine<'_>,
    encoder: &dyn Encoder,
    options: StreamOptions,
    w: &mut dyn Write,
    progress: &mut dyn FnMut(u64),
) -> Result<(), StreamError<io::Error>> {
    let layout = batch.layout();
    let mut head = Vec::new();
    encoder.header(layout, &mut head).map_err(StreamError::Sink)?;
    w.write_all(&head).map_err(StreamError::Sink)?;
    let pool: Mutex<Vec<Vec<u8>>> = Mutex::new(Vec::new());
    let take = || pool.lock().ok().and_then(|mut p| p.pop()).unwrap_or_default();
    let put = |mut b: Vec<u8>| {
        b.clear();
        if let Ok(mut p) = pool.lock() {
            p.push(b);
        }
    };
    let main = StreamOptions { evaluate: true, sections: encoder.sections(), ..options };
    batch.stream(
        engine,
        main,
        |piece| {
            check_finite(piece)?;
            let mut buf = take();
            encoder.piece(piece, &mut buf);
            Ok((buf, piece.positions.len() as u64))
        },
        |(buf, samples)| {
            w.write_all(&buf)?;
            put(buf);
            progress(samples);
            Ok(())
        },
    )?;
    for pass in 0..encoder.trailers() {
        let plan = StreamOptions { evaluate: false, derivatives: false, sections: 1, ..options };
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

/// Never write NaN: a non-finite sample is a bug upstream.
fn check_finite(piece: &Piece<'_>) -> io::Result<()> {
    for data in std::iter::once(piece.positions).chain(piece.velocities) {
        // A flat pass the compiler vectorises; the search only on failure.
        if !bytemuck::cast_slice::<Vec4, f32>(data).iter().fold(true, |ok, x| ok & x.is_finite()) {
            let i = data.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(io::Error::new(io::ErrorKind::InvalidData, format!("sample {} is not finite", piece.first_sample + i as u64)));
        }
    }
    Ok(())
}

/// The widest curve of the batch (2 for an empty one).
fn max_dim(layout: &Layout) -> usize {
    layout.curves.iter().map(|c| c.dim).max().unwrap_or(2)
}

/// The samples of curve `c` within a whole piece: `(start, len)` in its arrays.
fn curve_span(piece: &Piece<'_>, c: usize) -> (usize, usize) {
    let l = &piece.layout.curves[c];
    ((l.first_sample - piece.first_sample) as usize, l.samples as usize)
}

fn too_big(what: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, what)
}

const AXES: [&str; 4] = ["x", "y", "z", "w"];

/// CSV: `curve,segment,t,x,y[,z[,w]]` and `dx,…` with derivatives; curves
/// narrower than the widest leave their missing columns empty.
pub struct Csv {
    /// Whether the pieces carry derivatives (their columns are in the header).
    pub derivatives: bool,
    /// Added to every `curve` column: the index in the whole input of the
    /// batch's first curve, when the batch is one shard of it (0 otherwise).
    pub first_curve: usize,
    /// Coordinate columns at least (the whole input's widest curve, so that
    /// every shard of it has the same header); 0 for the batch's widest.
    pub columns: usize,
}

impl Encoder for Csv {
    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        let dim = max_dim(layout).max(self.columns);
        let mut header = vec!["curve".to_string(), "segment".into(), "t".into()];
        header.extend(AXES[..dim].iter().map(|a| a.to_string()));
        if self.derivatives {
            header.extend(AXES[..dim].iter().map(|a| format!("d{a}")));
        }
        out.extend_from_slice(header.join(",").as_bytes());
        out.push(b'\n');
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let width = max_dim(piece.layout).max(self.columns);
        out.reserve(piece.positions.len() * 48);
        // The text of `curve,segment,` once per row and of each `t = j/n`
        // once per divisor: rows repeat them.
        let (mut prefix, mut ts, mut t_at, mut divisor) = (Vec::new(), Vec::new(), Vec::new(), 0);
        piece.for_each_row(|curve, segment, js, n, k0| {
            if n != divisor {
                (divisor, ts, t_at) = (n, Vec::new(), vec![0]);
                for j in 0..=n {
                    push_f64(&mut ts, f64::from(j) / f64::from(n));
                    t_at.push(ts.len());
                }
            }
            prefix.clear();
            push_uint(&mut prefix, (self.first_curve + curve) as u64);
            prefix.push(b',');
            push_uint(&mut prefix, segment as u64);
            prefix.push(b',');
            let dim = piece.layout.curves[curve].dim;
            for (k, j) in (k0..).zip(js.start as usize..js.end as usize) {
                out.extend_from_slice(&prefix);
                out.extend_from_slice(&ts[t_at[j]..t_at[j + 1]]);
                fields(out, piece.positions[k], dim, width);
                if let Some(v) = piece.velocities {
                    fields(out, v[k], dim, width);
                }
                out.push(b'\n');
            }
        });
    }
}

/// `,v0,v1,…` for `width` columns, the ones past `dim` empty.
fn fields(out: &mut Vec<u8>, v: Vec4, dim: usize, width: usize) {
    for i in 0..width {
        out.push(b',');
        if i < dim {
            push_f32(out, v[i]);
        }
    }
}

/// JSON: `{"curves": [{"dim", "segments", "segment": [...], "t": [...],
/// "positions": [[...]], "derivatives": [[...]]}]}`, one curve a line.
pub struct Json {
    /// Whether the pieces carry derivatives.
    pub derivatives: bool,
}

fn json_vec(out: &mut Vec<u8>, v: Vec4, dim: usize) {
    out.push(b'[');
    for i in 0..dim {
        if i > 0 {
            out.push(b',');
        }
        push_f32(out, v[i]);
    }
    out.push(b']');
}

impl Json {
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
    fn list(piece: &Piece<'_>, section: usize, mut more: bool, out: &mut Vec<u8>) {
        piece.for_each_sample(|c, segment, t, k| {
            if more {
                out.push(b',');
            }
            more = true;
            let dim = piece.layout.curves[c].dim;
            match section {
                0 => push_uint(out, segment as u64),
                1 => push_f64(out, t),
                2 => json_vec(out, piece.positions[k], dim),
                _ => json_vec(out, piece.velocities.expect("derivatives were evaluated")[k], dim),
            }
        });
    }

    /// What follows list `section` of a curve: the next list's opening or the end.
    fn after(&self, section: usize, out: &mut Vec<u8>) {
        out.extend_from_slice(match (section, self.derivatives) {
            (0, _) => b"], \"t\": [".as_slice(),
            (1, _) => b"], \"positions\": [",
            (2, true) => b"], \"derivatives\": [",
            _ => b"]",
        });
    }
}

impl Encoder for Json {
    fn header(&self, _: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        out.extend_from_slice(b"{\"curves\": [\n");
        Ok(())
    }

    fn sections(&self) -> usize {
        if self.derivatives {
            4
        } else {
            3
        }
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        if piece.whole {
            for c in piece.curves.clone() {
                let one = piece.curve(c);
                Self::open(piece, c, out);
                for section in 0..self.sections() {
                    Self::list(&one, section, false, out);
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
        Self::list(piece, piece.section, !piece.first, out);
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
}

/// The documented little-endian binary layout (module docs).
pub struct Bin {
    /// Whether the pieces carry derivatives.
    pub derivatives: bool,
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

impl Encoder for Bin {
    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        let count = u32::try_from(layout.curves.len()).map_err(|_| too_big(format!("{} curves do not fit the bin format's u32 count", layout.curves.len())))?;
        out.extend_from_slice(BIN_MAGIC);
        out.extend_from_slice(&BIN_VERSION.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        out.extend_from_slice(&u32::from(self.derivatives).to_le_bytes());
        for (i, c) in layout.curves.iter().enumerate() {
            let samples = u32::try_from(c.samples).map_err(|_| too_big(format!("curve {i} has {} samples; the bin format counts them in a u32", c.samples)))?;
            out.extend_from_slice(&(c.dim as u32).to_le_bytes());
            out.extend_from_slice(&samples.to_le_bytes());
        }
        Ok(())
    }

    fn sections(&self) -> usize {
        1 + usize::from(self.derivatives)
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        if !piece.whole {
            let dim = piece.layout.curves[piece.curves.start].dim;
            let data = if piece.section == 0 { piece.positions } else { piece.velocities.expect("derivatives were evaluated") };
            push_packed(out, data, dim);
            return;
        }
        for c in piece.curves.clone() {
            let (start, n) = curve_span(piece, c);
            let dim = piece.layout.curves[c].dim;
            push_packed(out, &piece.positions[start..start + n], dim);
            if let Some(v) = piece.velocities {
                push_packed(out, &v[start..start + n], dim);
            }
        }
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
pub struct Ply {
    /// ASCII instead of binary.
    pub ascii: bool,
}

impl Encoder for Ply {
    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        // Edge indices are PLY `int`s.
        if layout.samples > i32::MAX as u64 {
            return Err(too_big(format!("{} samples do not fit PLY's int vertex indices", layout.samples)));
        }
        let format = if self.ascii { "ascii" } else { "binary_little_endian" };
        let text = format!(
            "ply\nformat {format} 1.0\ncomment splajn tessellation, one line strip per curve\n\
             element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
             element edge {}\nproperty int vertex1\nproperty int vertex2\nend_header\n",
            layout.samples,
            edge_count(layout)
        );
        out.extend_from_slice(text.as_bytes());
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        if self.ascii {
            push_xyz_lines(out, b"", piece.positions);
        } else {
            push_packed(out, piece.positions, 3);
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

/// Wavefront OBJ: `v` per sample and one `l` polyline per curve.
pub struct Obj;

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
                push_uint(out, c as u64);
                out.extend_from_slice(b"\nl");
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
            for c in piece.curves.clone() {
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
/// linearly at each sample's place along its strand.
pub struct Hair<'a> {
    /// The input file, whose header defaults and attributes carry over.
    pub input: Option<&'a HairFile>,
    /// Index of each input strand's first point (with the total at the end).
    pub starts: Vec<usize>,
    /// The input point each curve passes at `u = 0` (1 for open ends), and
    /// whether indices wrap around (closed curves).
    pub offset: (usize, bool),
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
        Hair { input, starts, offset }
    }

    /// The attributes present, in file order: (flag, components).
    fn attributes(&self) -> Vec<u32> {
        let Some(h) = self.input else { return Vec::new() };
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

impl Encoder for Hair<'_> {
    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        let strands = u32::try_from(layout.curves.len()).map_err(|_| too_big(format!("{} strands do not fit a HAIR header", layout.curves.len())))?;
        let points = u32::try_from(layout.samples).map_err(|_| too_big(format!("{} points do not fit a HAIR header", layout.samples)))?;
        if let Some(strand) = layout.curves.iter().position(|c| c.samples == 0 || c.samples > 65536) {
            return Err(too_big(format!("strand {strand} has {} points; a tessellated strand may have at most 65536", layout.curves[strand].samples)));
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
        for c in &layout.curves {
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

    fn trailer(&self, pass: usize, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let Some(h) = self.input else { return };
        let (offset, wraps) = self.offset;
        let attribute = self.attributes()[pass];
        piece.for_each_sample(|c, segment, t, _| {
            // The fractional index of the sample along the input strand.
            let n = (self.starts[c + 1] - self.starts[c]) as f64;
            let mut x = offset as f64 + segment as f64 + t;
            if wraps && x >= n {
                x -= n;
            }
            let x = x.clamp(0.0, n - 1.0);
            let i = (x.floor() as usize).min(n as usize - 1);
            let (a, b) = (self.starts[c] + i, self.starts[c] + (i + 1).min(n as usize - 1));
            let w = (x - i as f64) as f32;
            let lerp = |p: f32, q: f32| p + (q - p) * w;
            match attribute {
                THICKNESS_BIT => out.extend_from_slice(&h.thickness.as_ref().map_or(0.0, |v| lerp(v[a], v[b])).to_le_bytes()),
                TRANSPARENCY_BIT => out.extend_from_slice(&h.transparency.as_ref().map_or(0.0, |v| lerp(v[a], v[b])).to_le_bytes()),
                _ => {
                    if let Some(col) = &h.colors {
                        for k in 0..3 {
                            out.extend_from_slice(&lerp(col[a][k], col[b][k]).to_le_bytes());
                        }
                    }
                }
            }
        });
    }
}
