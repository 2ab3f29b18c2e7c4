//! Cem Yuksel's HAIR file format: a 128-byte header, then the optional
//! arrays segments (u16 per strand), points (3 × f32 per point), thickness
//! (f32), transparency (f32) and colour (3 × f32), all little-endian. A
//! strand of `s` segments has `s + 1` points; without a segments array every
//! strand has the header's default count.
//!
//! Cem Yuksel's format defines the array bits 1, 2, 4, 8 and 16.
//! LuxCoreRender's `cyHairFile.h` (and the Blender exporters built on it)
//! adds bit 32, a UV array of 2 × f32 per point after the colour array:
//! such files are read, the UV array checked to be within the file and
//! skipped (a [`HairFile`] has no UVs). Any other bit is refused
//! ([`HairError::UnknownArrays`]): it flags an array of unknown size, so
//! nothing after it can be found. So are bytes after the last array
//! ([`HairError::TrailingBytes`]): no writer leaves any, and counts that
//! are too small read as a valid file of fewer strands.

use std::io::{self, Write};

use thiserror::Error;

/// Header bit: the segments array is present.
pub const SEGMENTS_BIT: u32 = 1;
/// Header bit: the points array is present.
pub const POINTS_BIT: u32 = 2;
/// Header bit: the thickness array is present.
pub const THICKNESS_BIT: u32 = 4;
/// Header bit: the transparency array is present.
pub const TRANSPARENCY_BIT: u32 = 8;
/// Header bit: the colour array is present.
pub const COLORS_BIT: u32 = 16;
/// Header bit: a UV array (2 × f32 per point, after the colour array) is
/// present; LuxCoreRender's addition to the format. Read past, not kept.
pub const UVS_BIT: u32 = 32;
/// The header bits that a reader knows the array of, with what each flags
/// (for [`HairError::UnknownArrays`]'s words).
const DEFINED: [(u32, &str); 6] = [(SEGMENTS_BIT, "segments"), (POINTS_BIT, "points"), (THICKNESS_BIT, "thickness"), (TRANSPARENCY_BIT, "transparency"), (COLORS_BIT, "colour"), (UVS_BIT, "LuxCoreRender's UVs")];

/// The per-point arrays in the order they follow the segments array: the
/// bit that flags each, its bytes a point, and its name in errors.
const ARRAYS: [(u32, u64, &str); 5] = [(POINTS_BIT, 12, "points array"), (THICKNESS_BIT, 4, "thickness array"), (TRANSPARENCY_BIT, 4, "transparency array"), (COLORS_BIT, 12, "color array"), (UVS_BIT, 8, "UV array")];
/// Every header bit that a reader knows the array of.
pub const KNOWN_BITS: u32 = {
    let mut bits = 0;
    let mut i = 0;
    while i < DEFINED.len() {
        bits |= DEFINED[i].0;
        i += 1;
    }
    bits
};

/// The defined bits as the error lists them: "1 segments, 2 points, …".
fn defined_bits() -> String {
    DEFINED.iter().map(|(bit, what)| format!("{bit} {what}")).collect::<Vec<_>>().join(", ")
}
/// The header's bytes, before the arrays.
pub const HEADER: usize = 128;

/// A parsed HAIR file.
#[derive(Debug, Clone, PartialEq)]
pub struct HairFile {
    /// Points per strand (segments + 1).
    pub strand_points: Vec<u32>,
    /// Every point, strand after strand, root to tip.
    pub points: Vec<[f32; 3]>,
    /// Per-point thickness, if the file has it.
    pub thickness: Option<Vec<f32>>,
    /// Per-point transparency, if the file has it.
    pub transparency: Option<Vec<f32>>,
    /// Per-point colour, if the file has it.
    pub colors: Option<Vec<[f32; 3]>>,
    /// The header's default segments per strand (used without a segments array).
    pub default_segments: u32,
    /// The header's default thickness (used without a thickness array).
    pub default_thickness: f32,
    /// The header's default transparency.
    pub default_transparency: f32,
    /// The header's default colour.
    pub default_color: [f32; 3],
    /// The header's 88 bytes of free text.
    pub info: [u8; 88],
}

/// What is wrong with a HAIR file.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum HairError {
    /// The file does not start with `HAIR`.
    #[error("not a HAIR file: it starts with \"{}\", not \"HAIR\"", .0.escape_ascii())]
    BadMagic([u8; 4]),
    /// An array runs past the end of the file.
    #[error("truncated: the {what} needs {needed} bytes at offset {offset}, the file has {len}")]
    Truncated {
        /// The array.
        what: &'static str,
        /// Where it starts in the file.
        offset: usize,
        /// Bytes it needs.
        needed: usize,
        /// Bytes the file has.
        len: usize,
    },
    /// The header's point count is not the sum of the strands' counts.
    #[error("the header says {header} points, {}", counted_from(.counted, .default_segments))]
    PointCount {
        /// The header's count.
        header: u32,
        /// The sum of the strands' counts.
        counted: u64,
        /// Where there is no segments array, the header's default
        /// segments per strand, which gave the counts.
        default_segments: Option<u32>,
    },
    /// The file has no points.
    #[error("the file has no points array")]
    NoPoints,
    /// The header's array bits include some that no writer defines: each
    /// would flag an array of unknown size.
    #[error("the header's array bits {bits:#x} include {:#x}, which the format does not define ({}); the file may be damaged, or hold arrays that cannot be read", .bits & !KNOWN_BITS, defined_bits())]
    UnknownArrays {
        /// The header's array bits, all of them.
        bits: u32,
    },
    /// The file goes on after its last array.
    #[error("{extra} bytes after the last array (the header says {strands} strands, {points} points); the file may be damaged or its counts wrong")]
    TrailingBytes {
        /// Bytes after the last array.
        extra: u64,
        /// The header's strand count.
        strands: u32,
        /// The header's point count.
        points: u32,
    },
    /// A coordinate is NaN or infinite.
    #[error("strand {strand}, point {point}: coordinate {axis} is {value}")]
    NonFinite {
        /// Index of the strand.
        strand: usize,
        /// Index of the point in its strand.
        point: usize,
        /// The coordinate (0 = x).
        axis: usize,
        /// The value.
        value: f32,
    },
    /// A strand with no points, which the segments array cannot count
    /// (it holds each strand's segments, its points less one).
    #[error("strand {strand} has no points; a strand of a HAIR file has 1 to 65536")]
    EmptyStrand {
        /// Index of the strand.
        strand: usize,
    },
    /// A strand too long for the segments array's u16 counts.
    #[error("strand {strand} has {points} points; a tessellated strand may have at most 65536")]
    StrandTooLong {
        /// Index of the strand.
        strand: usize,
        /// Its points.
        points: usize,
    },
    /// `default segments + 1` must count the points of a strand in a u32.
    #[error("the header's default of {segments} segments per strand gives more points per strand than a u32 counts")]
    DefaultSegments {
        /// The header's default.
        segments: u32,
    },
    /// Memory for an array the file's sizes ask for could not be had.
    #[error("the {what} needs {bytes} bytes of memory, which could not be allocated")]
    OutOfMemory {
        /// The array.
        what: &'static str,
        /// Bytes it needs.
        bytes: u64,
    },
    /// Reading the file failed (or it ended before the length it was
    /// said to have: it changed while it was read).
    #[error("reading the {what}: {reason}")]
    Read {
        /// The part being read.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// What gave a HAIR file's point count, for [`HairError::PointCount`].
fn counted_from(counted: &u64, default_segments: &Option<u32>) -> String {
    match default_segments {
        Some(d) => format!("but without a segments array the header's default of {d} segments per strand gives {counted}"),
        None => format!("but the segments array gives {counted}"),
    }
}

/// Where a HAIR file's bytes come from, `len` of them in all, in order:
/// a slice, or a reader that fills the arrays in place.
trait Source {
    /// The file's length.
    fn len(&self) -> usize;
    /// Bytes read so far.
    fn at(&self) -> usize;
    /// The next `dst.len()` bytes, into `dst`; the caller has checked
    /// that they are within `len`.
    fn fill(&mut self, what: &'static str, dst: &mut [u8]) -> Result<(), HairError>;

    /// A `Truncated` error naming `what` unless the next `n` bytes are
    /// within the file.
    fn within(&self, what: &'static str, n: usize) -> Result<(), HairError> {
        let (at, len) = (self.at(), self.len());
        match at.checked_add(n) {
            Some(end) if end <= len => Ok(()),
            _ => Err(HairError::Truncated { what, offset: at, needed: n, len }),
        }
    }

    /// The next `n` bytes (the header, the segments array), or a
    /// `Truncated` error naming `what` if the file ends first.
    fn take(&mut self, what: &'static str, n: usize) -> Result<Vec<u8>, HairError> {
        self.within(what, n)?;
        let mut v = reserved(what, n)?;
        v.resize(n, 0);
        self.fill(what, &mut v)?;
        Ok(v)
    }
}

struct Slice<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Source for Slice<'_> {
    fn len(&self) -> usize {
        self.bytes.len()
    }
    fn at(&self) -> usize {
        self.at
    }
    fn fill(&mut self, _: &'static str, dst: &mut [u8]) -> Result<(), HairError> {
        dst.copy_from_slice(&self.bytes[self.at..self.at + dst.len()]);
        self.at += dst.len();
        Ok(())
    }
}

struct Stream<'r, R> {
    reader: &'r mut R,
    len: usize,
    at: usize,
}

impl<R: io::Read> Source for Stream<'_, R> {
    fn len(&self) -> usize {
        self.len
    }
    fn at(&self) -> usize {
        self.at
    }
    fn fill(&mut self, what: &'static str, dst: &mut [u8]) -> Result<(), HairError> {
        self.reader.read_exact(dst).map_err(|e| self.failed(what, e))?;
        self.at += dst.len();
        Ok(())
    }

    /// Grows with the bytes that arrive, so that a length said too large
    /// cannot make a header's claimed sizes allocate before they fail.
    fn take(&mut self, what: &'static str, n: usize) -> Result<Vec<u8>, HairError> {
        self.within(what, n)?;
        let mut v = Vec::new();
        let read = io::Read::read_to_end(&mut io::Read::take(&mut *self.reader, n as u64), &mut v);
        read.map_err(|e| self.failed(what, e))?;
        if v.len() < n {
            return Err(self.failed(what, io::ErrorKind::UnexpectedEof.into()));
        }
        self.at += n;
        Ok(v)
    }
}

impl<R> Stream<'_, R> {
    fn failed(&self, what: &'static str, e: io::Error) -> HairError {
        let reason = if e.kind() == io::ErrorKind::UnexpectedEof {
            format!("the file ended before its {} bytes (it changed while it was read)", self.len)
        } else {
            e.to_string()
        };
        HairError::Read { what, reason }
    }
}

/// An empty vector with room for `n` items, or a clear error instead of the
/// allocator's abort. Every caller has first bounded `n` by the file's length.
fn reserved<T>(what: &'static str, n: usize) -> Result<Vec<T>, HairError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| HairError::OutOfMemory { what, bytes: (n as u64).saturating_mul(std::mem::size_of::<T>() as u64) })?;
    Ok(v)
}

/// Bytes of `count` items of `size` bytes each, saturated at `usize::MAX`
/// (which no file has, so the truncation check refuses it).
fn bytes_of(count: u64, size: u64) -> usize {
    usize::try_from(count.saturating_mul(size)).unwrap_or(usize::MAX)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_bits(u32_at(b, at))
}

/// `n` items of little-endian f32s (`f32` or `[f32; 3]`) from `src`,
/// copied straight into the array's memory: zeroed pages from the
/// allocator (no pass to clear them), one copy of the bytes.
fn array<T: bytemuck::Pod>(src: &mut impl Source, what: &'static str, n: usize) -> Result<Vec<T>, HairError> {
    let mut v: Vec<T> = bytemuck::allocation::try_zeroed_vec(n).map_err(|()| HairError::OutOfMemory { what, bytes: (n as u64).saturating_mul(std::mem::size_of::<T>() as u64) })?;
    src.fill(what, bytemuck::cast_slice_mut(&mut v))?;
    #[cfg(target_endian = "big")]
    for x in bytemuck::cast_slice_mut::<T, u32>(&mut v) {
        *x = u32::from_le(*x);
    }
    Ok(v)
}

impl HairFile {
    /// Parses a HAIR file, checking sizes and that every coordinate is finite.
    pub fn parse(bytes: &[u8]) -> Result<Self, HairError> {
        Self::decode(&mut Slice { bytes, at: 0 })
    }

    /// [`HairFile::parse`] of the `len` bytes that `reader` gives, read
    /// straight into the arrays: no copy of the whole file is held, so a
    /// large file costs its arrays' memory alone. `len` is the file's true
    /// length (its metadata's): the header's sizes are checked against it
    /// before the arrays are allocated. A reader that ends before `len`
    /// bytes is a [`HairError::Read`].
    pub fn read(reader: &mut impl io::Read, len: u64) -> Result<Self, HairError> {
        let len = usize::try_from(len).map_err(|_| HairError::Read { what: "file", reason: format!("its {len} bytes do not fit this machine's address space") })?;
        Self::decode(&mut Stream { reader, len, at: 0 })
    }

    /// The length that a HAIR file's header (its first 128 bytes) gives
    /// the whole file: the header, the segments array and the arrays its
    /// bits flag. `None` for fewer bytes, or for bits of unknown size
    /// (refused anyway). A stream, which has no length of its own, is read
    /// no further than this (`splajn eval -`: a file followed by
    /// `/dev/zero` was read until memory ran out).
    pub fn length_from_header(header: &[u8]) -> Option<u64> {
        if header.len() < HEADER || u32_at(header, 12) & !KNOWN_BITS != 0 {
            return None;
        }
        let (strands, points, arrays) = (u64::from(u32_at(header, 4)), u64::from(u32_at(header, 8)), u32_at(header, 12));
        let per_point: u64 = ARRAYS.iter().filter(|(bit, ..)| arrays & bit != 0).map(|(_, size, _)| size).sum();
        let segments = if arrays & SEGMENTS_BIT != 0 { 2 * strands } else { 0 };
        Some(HEADER as u64 + segments + points * per_point)
    }

    fn decode(r: &mut impl Source) -> Result<Self, HairError> {
        // The magic first: a short file of something else (JSON named
        // .hair) is "not a HAIR file", not a truncated one.
        let mut h = r.take("header", 4)?;
        let magic = [h[0], h[1], h[2], h[3]];
        if &magic != b"HAIR" {
            return Err(HairError::BadMagic(magic));
        }
        h.extend_from_slice(&r.take("header", HEADER - 4)?);
        let h = &h[..];
        let (strands, point_count, arrays) = (u32_at(h, 4), u32_at(h, 8), u32_at(h, 12));
        let default_segments = u32_at(h, 16);
        let mut info = [0u8; 88];
        info.copy_from_slice(&h[40..128]);
        if arrays & !KNOWN_BITS != 0 {
            return Err(HairError::UnknownArrays { bits: arrays });
        }
        // Every size comes from the header, so each is checked against the
        // file's length before anything is allocated: a 128-byte file may
        // claim 2^31 strands.
        let segments_raw = if arrays & SEGMENTS_BIT != 0 { Some(r.take("segments array", bytes_of(u64::from(strands), 2))?) } else { None };
        let counted: u64 = match &segments_raw {
            Some(raw) => raw.chunks_exact(2).map(|c| u64::from(u16::from_le_bytes([c[0], c[1]])) + 1).sum(),
            None => {
                // In u64: 0xFFFFFFFF + 1 must not wrap to 0 points per strand.
                let per_strand = u64::from(default_segments) + 1;
                if per_strand > u64::from(u32::MAX) {
                    return Err(HairError::DefaultSegments { segments: default_segments });
                }
                u64::from(strands) * per_strand
            }
        };
        if counted != u64::from(point_count) {
            return Err(HairError::PointCount { header: point_count, counted, default_segments: segments_raw.is_none().then_some(default_segments) });
        }
        if arrays & POINTS_BIT == 0 {
            return Err(HairError::NoPoints);
        }
        // All flagged arrays must fit in the rest of the file before any is
        // read, and fill it: bytes after them are a damaged file or wrong counts.
        let n = u64::from(point_count);
        let arrays_len = ARRAYS.iter().filter(|(bit, ..)| arrays & bit != 0).fold(0u64, |acc, (_, size, _)| acc.saturating_add(n.saturating_mul(*size)));
        let rest = (r.len() - r.at()) as u64;
        if arrays_len > rest {
            // Name the first array that does not fit, as a sequential read would.
            let mut at = r.at() as u64;
            for (bit, size, what) in ARRAYS {
                if arrays & bit == 0 {
                    continue;
                }
                let needed = n.saturating_mul(size);
                if at.saturating_add(needed) > r.len() as u64 {
                    return Err(HairError::Truncated { what, offset: at as usize, needed: bytes_of(n, size), len: r.len() });
                }
                at += needed;
            }
        }
        if arrays_len < rest {
            return Err(HairError::TrailingBytes { extra: rest - arrays_len, strands, points: point_count });
        }
        // Bounded now: every strand has at least one point, 12 bytes each.
        let mut strand_points: Vec<u32> = reserved("strand list", strands as usize)?;
        match &segments_raw {
            Some(raw) => strand_points.extend(raw.chunks_exact(2).map(|c| u32::from(u16::from_le_bytes([c[0], c[1]])) + 1)),
            None => strand_points.resize(strands as usize, default_segments + 1),
        }
        // Checked above: every flagged array fits in the rest of the file.
        let n = point_count as usize;
        let points = array::<[f32; 3]>(r, "points array", n)?;
        let thickness = (arrays & THICKNESS_BIT != 0).then(|| array::<f32>(r, "thickness array", n)).transpose()?;
        let transparency = (arrays & TRANSPARENCY_BIT != 0).then(|| array::<f32>(r, "transparency array", n)).transpose()?;
        let colors = (arrays & COLORS_BIT != 0).then(|| array::<[f32; 3]>(r, "color array", n)).transpose()?;
        // A UV array, last, is checked above to fill the rest of the file and
        // is not read: a HairFile holds no UVs.
        let file = HairFile {
            strand_points,
            points,
            thickness,
            transparency,
            colors,
            default_segments,
            default_thickness: f32_at(h, 20),
            default_transparency: f32_at(h, 24),
            default_color: [f32_at(h, 28), f32_at(h, 32), f32_at(h, 36)],
            info,
        };
        file.check_finite()?;
        Ok(file)
    }

    fn check_finite(&self) -> Result<(), HairError> {
        // One pass without an early exit, which vectorises; the point is
        // looked for only if one is not finite.
        if self.points.iter().fold(true, |ok, p| ok & p[0].is_finite() & p[1].is_finite() & p[2].is_finite()) {
            return Ok(());
        }
        let mut k = 0;
        for (strand, &n) in self.strand_points.iter().enumerate() {
            for point in 0..n as usize {
                for (axis, &value) in self.points[k].iter().enumerate() {
                    if !value.is_finite() {
                        return Err(HairError::NonFinite { strand, point, axis, value });
                    }
                }
                k += 1;
            }
        }
        Ok(())
    }

    /// Checks the thickness used as widths: finite and not negative, the
    /// header's default (where it is used: the file has no per-point
    /// thickness) or every point's. Names the strand and point.
    pub fn check_thickness(&self) -> Result<(), String> {
        let default: &[f32] = if self.thickness.is_none() { &[self.default_thickness] } else { &[] };
        self.check("thickness", default, self.thickness.as_deref(), 1, "finite and at least 0", |w| w.is_finite() && w >= 0.0)
    }

    /// Checks every attribute that `.hair` output resamples: the
    /// thickness (see [`Self::check_thickness`]), and the transparency and
    /// colour finite, the header's defaults and every point's. Names the
    /// strand and point.
    pub fn check_attributes(&self) -> Result<(), String> {
        self.check_thickness()?;
        self.check("transparency", &[self.default_transparency], self.transparency.as_deref(), 1, "finite", f32::is_finite)?;
        self.check("colour", &self.default_color, self.colors.as_deref().map(<[[f32; 3]]>::as_flattened), 3, "finite", f32::is_finite)
    }

    /// Checks that `ok` holds for an attribute's header `default` and its
    /// `values`, `width` numbers per point where the file has them; the
    /// error says it `must be` so, naming the strand and point.
    fn check(&self, what: &str, default: &[f32], values: Option<&[f32]>, width: usize, must_be: &str, ok: impl Fn(f32) -> bool) -> Result<(), String> {
        if let Some(x) = default.iter().find(|&&x| !ok(x)) {
            return Err(format!("the header's default {what} {x} must be {must_be}"));
        }
        match values.and_then(|v| v.iter().position(|&x| !ok(x)).map(|i| (i, v[i]))) {
            Some((i, x)) => {
                let (strand, point) = self.strand_and_point(i / width);
                Err(format!("strand {strand}, point {point}: {what} {x} must be {must_be}"))
            }
            None => Ok(()),
        }
    }

    /// The strand of the file's `k`-th point, and the point's index in it.
    fn strand_and_point(&self, k: usize) -> (usize, usize) {
        let mut first = 0;
        for (strand, &n) in self.strand_points.iter().enumerate() {
            if k < first + n as usize {
                return (strand, k - first);
            }
            first += n as usize;
        }
        (self.strand_points.len(), k - first)
    }

    /// The points of each strand.
    pub fn strands(&self) -> impl Iterator<Item = &[[f32; 3]]> {
        let mut at = 0;
        self.strand_points.iter().map(move |&n| {
            let s = &self.points[at..at + n as usize];
            at += n as usize;
            s
        })
    }

    /// Writes the file; arrays present in `self` are written and flagged.
    pub fn write(&self, w: &mut (impl Write + ?Sized)) -> io::Result<()> {
        if let Some(strand) = self.strand_points.iter().position(|&p| p == 0) {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, HairError::EmptyStrand { strand }));
        }
        if let Some(strand) = self.strand_points.iter().position(|&p| p > 65536) {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, HairError::StrandTooLong { strand, points: self.strand_points[strand] as usize }));
        }
        let mut arrays = SEGMENTS_BIT | POINTS_BIT;
        arrays |= if self.thickness.is_some() { THICKNESS_BIT } else { 0 };
        arrays |= if self.transparency.is_some() { TRANSPARENCY_BIT } else { 0 };
        arrays |= if self.colors.is_some() { COLORS_BIT } else { 0 };
        let mut h = Vec::with_capacity(HEADER);
        h.extend_from_slice(b"HAIR");
        h.extend_from_slice(&(self.strand_points.len() as u32).to_le_bytes());
        h.extend_from_slice(&(self.points.len() as u32).to_le_bytes());
        h.extend_from_slice(&arrays.to_le_bytes());
        h.extend_from_slice(&self.default_segments.to_le_bytes());
        h.extend_from_slice(&self.default_thickness.to_le_bytes());
        h.extend_from_slice(&self.default_transparency.to_le_bytes());
        for c in self.default_color {
            h.extend_from_slice(&c.to_le_bytes());
        }
        h.extend_from_slice(&self.info);
        w.write_all(&h)?;
        let mut buf: Vec<u8> = self.strand_points.iter().flat_map(|&p| ((p - 1) as u16).to_le_bytes()).collect();
        buf.extend(self.points.iter().flatten().flat_map(|x| x.to_le_bytes()));
        for a in [&self.thickness, &self.transparency].into_iter().flatten() {
            buf.extend(a.iter().flat_map(|x| x.to_le_bytes()));
        }
        if let Some(c) = &self.colors {
            buf.extend(c.iter().flatten().flat_map(|x| x.to_le_bytes()));
        }
        w.write_all(&buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> HairFile {
        HairFile {
            strand_points: vec![3, 2],
            points: vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 2.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.2]],
            thickness: Some(vec![1.0, 0.5, 0.1, 1.0, 0.2]),
            transparency: None,
            colors: Some(vec![[1.0, 0.0, 0.0]; 5]),
            default_segments: 0,
            default_thickness: 1.0,
            default_transparency: 0.0,
            default_color: [0.5, 0.4, 0.3],
            info: [0; 88],
        }
    }

    #[test]
    fn hair_round_trips_through_bytes() {
        let f = sample();
        let mut bytes = Vec::new();
        f.write(&mut bytes).unwrap();
        assert_eq!(bytes.len(), 128 + 2 * 2 + 5 * 12 + 5 * 4 + 5 * 12);
        assert_eq!(HairFile::parse(&bytes).unwrap(), f);
        // Read from a stream of the file's length: the same file.
        assert_eq!(HairFile::read(&mut &bytes[..], bytes.len() as u64).unwrap(), f);
        // The header alone gives the file's length (a stream's, read to it).
        assert_eq!(HairFile::length_from_header(&bytes[..128]), Some(bytes.len() as u64));
        assert_eq!(HairFile::length_from_header(&bytes[..127]), None);
    }

    #[test]
    fn hair_truncated_file_names_the_array() {
        let mut bytes = Vec::new();
        sample().write(&mut bytes).unwrap();
        let e = HairFile::parse(&bytes[..bytes.len() - 7]).unwrap_err();
        assert!(matches!(e, HairError::Truncated { what: "color array", .. }), "{e}");
        assert!(matches!(HairFile::parse(&bytes[..100]), Err(HairError::Truncated { what: "header", .. })));
        // A stream said to be shorter is refused as the shorter file is;
        // one that ends before its said length is a read error.
        let short = bytes.len() - 7;
        assert_eq!(HairFile::read(&mut &bytes[..], short as u64).unwrap_err(), HairFile::parse(&bytes[..short]).unwrap_err());
        let e = HairFile::read(&mut &bytes[..short], bytes.len() as u64).unwrap_err();
        assert!(matches!(e, HairError::Read { what: "color array", .. }), "{e}");
        assert!(e.to_string().contains("changed while it was read"), "{e}");
        // Ending inside the header or the segments array.
        let e = HairFile::read(&mut &bytes[..100], bytes.len() as u64).unwrap_err();
        assert!(matches!(e, HairError::Read { what: "header", .. }), "{e}");
        let e = HairFile::read(&mut &bytes[..129], bytes.len() as u64).unwrap_err();
        assert!(matches!(e, HairError::Read { what: "segments array", .. }), "{e}");
    }

    /// The stream reader gives every error the slice parser gives, on the
    /// same files; and a header bomb with a length said far too large
    /// allocates nothing before it fails.
    #[test]
    fn hair_read_and_parse_agree_on_bad_files() {
        let mut nan = sample();
        nan.points[4][2] = f32::NAN;
        let mut nan_bytes = Vec::new();
        nan.write(&mut nan_bytes).unwrap();
        let mut good = Vec::new();
        sample().write(&mut good).unwrap();
        let mut count = good.clone();
        count[8..12].copy_from_slice(&9u32.to_le_bytes());
        let files = [nan_bytes, count, header(1, 0, POINTS_BIT, u32::MAX), header(2, 4, 0, 1), header(1 << 31, 1 << 31, POINTS_BIT, 0)];
        // (As text: a NaN in an error is not equal to itself.)
        for f in &files {
            assert_eq!(HairFile::read(&mut &f[..], f.len() as u64).unwrap_err().to_string(), HairFile::parse(f).unwrap_err().to_string());
        }
        // Segments claimed for 2^31 strands, the length said to be 2^40:
        // refused when the stream ends, with nothing allocated for them.
        let bomb = header(u32::MAX, u32::MAX, 0x1f, 0);
        let e = HairFile::read(&mut &bomb[..], 1 << 40).unwrap_err();
        assert!(matches!(e, HairError::Read { what: "segments array", .. }), "{e}");
    }

    #[test]
    fn hair_nan_names_strand_and_point() {
        let mut f = sample();
        f.points[4][2] = f32::NAN;
        let mut bytes = Vec::new();
        f.write(&mut bytes).unwrap();
        assert!(matches!(HairFile::parse(&bytes), Err(HairError::NonFinite { strand: 1, point: 1, axis: 2, .. })));
    }

    #[test]
    fn hair_rejects_bad_magic_and_count_mismatch() {
        let mut bytes = Vec::new();
        sample().write(&mut bytes).unwrap();
        let mut bad = bytes.clone();
        bad[0] = b'X';
        assert!(matches!(HairFile::parse(&bad), Err(HairError::BadMagic(_))));
        bytes[8] = 9;
        assert!(matches!(HairFile::parse(&bytes), Err(HairError::PointCount { header: 9, counted: 5, .. })));
    }

    fn header(strands: u32, points: u32, arrays: u32, default_segments: u32) -> Vec<u8> {
        let mut h = vec![0u8; 128];
        h[..4].copy_from_slice(b"HAIR");
        for (at, v) in [(4, strands), (8, points), (12, arrays), (16, default_segments)] {
            h[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
        h
    }

    /// Regression (issue 10): this 128-byte header allocated 8 GB of
    /// strand counts before it said "truncated".
    #[test]
    fn hair_header_bomb_is_refused_before_allocating() {
        let bomb = header(1 << 31, 1 << 31, POINTS_BIT, 0);
        let start = std::time::Instant::now();
        let e = HairFile::parse(&bomb).unwrap_err();
        assert!(matches!(e, HairError::Truncated { what: "points array", offset: 128, len: 128, .. }), "{e}");
        assert!(e.to_string().contains("25769803776 bytes"), "{e}");
        assert!(start.elapsed() < std::time::Duration::from_millis(100));
        // The same with every array flagged, and with a segments array.
        let e = HairFile::parse(&header(u32::MAX, u32::MAX, 0x1e, 0)).unwrap_err();
        assert!(matches!(e, HairError::Truncated { what: "points array", .. }), "{e}");
        let e = HairFile::parse(&header(u32::MAX, u32::MAX, 0x1f, 0)).unwrap_err();
        assert!(matches!(e, HairError::Truncated { what: "segments array", .. }), "{e}");
    }

    /// Regression (issue 10): 0xFFFFFFFF default segments wrapped to 0
    /// points per strand.
    #[test]
    fn a_short_file_of_something_else_is_not_a_hair_file() {
        let e = HairFile::parse(br#"{"curves": []}"#).unwrap_err();
        assert_eq!(e.to_string(), r#"not a HAIR file: it starts with "{\"cu", not "HAIR""#);
        assert!(matches!(HairFile::parse(b"HAIR\0\0"), Err(HairError::Truncated { .. })));
        assert!(matches!(HairFile::parse(b"HA"), Err(HairError::Truncated { .. })));
    }

    #[test]
    fn hair_default_segments_do_not_wrap() {
        let e = HairFile::parse(&header(1, 0, POINTS_BIT, u32::MAX)).unwrap_err();
        assert_eq!(e, HairError::DefaultSegments { segments: u32::MAX });
        // Two strands of 2^31 points each are 2^32 points: more than the header's u32.
        let e = HairFile::parse(&header(2, 0, POINTS_BIT, (1 << 31) - 1)).unwrap_err();
        assert!(matches!(e, HairError::PointCount { header: 0, counted: 4294967296, .. }), "{e:?}");
        assert_eq!(e.to_string(), "the header says 0 points, but without a segments array the header's default of 2147483647 segments per strand gives 4294967296");
    }

    /// A hostile sweep found these accepted: array bits no writer defines
    /// (each flags an array of unknown size), and bytes after the last array.
    #[test]
    fn hair_refuses_unknown_array_bits_and_trailing_bytes() {
        let mut good = Vec::new();
        sample().write(&mut good).unwrap();
        for bit in [64u32, 1 << 8, 1 << 31] {
            let mut bad = good.clone();
            let bits = u32_at(&bad, 12) | bit;
            bad[12..16].copy_from_slice(&bits.to_le_bytes());
            let e = HairFile::parse(&bad).unwrap_err();
            assert_eq!(e, HairError::UnknownArrays { bits }, "{e}");
            assert_eq!(HairFile::read(&mut &bad[..], bad.len() as u64).unwrap_err(), e);
        }
        let e = HairFile::parse(&header(1, 2, 0x80 | POINTS_BIT, 1)).unwrap_err();
        assert_eq!(e.to_string(), "the header's array bits 0x82 include 0x80, which the format does not define (1 segments, 2 points, 4 thickness, 8 transparency, 16 colour, 32 LuxCoreRender's UVs); the file may be damaged, or hold arrays that cannot be read");
        let mut long = good.clone();
        long.extend_from_slice(&[0; 12]);
        let e = HairFile::parse(&long).unwrap_err();
        assert_eq!(e, HairError::TrailingBytes { extra: 12, strands: 2, points: 5 });
        assert_eq!(e.to_string(), "12 bytes after the last array (the header says 2 strands, 5 points); the file may be damaged or its counts wrong");
        assert_eq!(HairFile::read(&mut &long[..], long.len() as u64).unwrap_err(), e);
        // One byte is enough; and counts too small (one strand of the two)
        // leave the rest of the file after the arrays they count.
        assert!(matches!(HairFile::parse(&[&good[..], &[0]].concat()), Err(HairError::TrailingBytes { extra: 1, .. })));
        let mut fewer = header(1, 3, POINTS_BIT, 2);
        fewer.extend_from_slice(&[0; 5 * 12]);
        assert_eq!(HairFile::parse(&fewer).unwrap_err(), HairError::TrailingBytes { extra: 24, strands: 1, points: 3 });
    }

    /// LuxCoreRender's writers set bit 32 for a UV array (2 × f32 per point,
    /// after the colour array): read, the UVs skipped; short of them, truncated.
    #[test]
    fn hair_with_luxcore_uvs_reads_without_them() {
        let mut bytes = Vec::new();
        sample().write(&mut bytes).unwrap();
        let bits = u32_at(&bytes, 12) | UVS_BIT;
        bytes[12..16].copy_from_slice(&bits.to_le_bytes());
        let at = bytes.len();
        bytes.extend((0..10).flat_map(|i| (i as f32 / 10.0).to_le_bytes()));
        assert_eq!(HairFile::parse(&bytes).unwrap(), sample());
        assert_eq!(HairFile::read(&mut &bytes[..], bytes.len() as u64).unwrap(), sample());
        let e = HairFile::parse(&bytes[..bytes.len() - 4]).unwrap_err();
        assert_eq!(e, HairError::Truncated { what: "UV array", offset: at, needed: 40, len: bytes.len() - 4 });
        let e = HairFile::parse(&[&bytes[..], &[0; 8]].concat()).unwrap_err();
        assert!(matches!(e, HairError::TrailingBytes { extra: 8, .. }), "{e}");
    }

    #[test]
    fn hair_with_default_segments_parses() {
        let mut bytes = header(2, 4, POINTS_BIT | THICKNESS_BIT, 1);
        for i in 0..12 {
            bytes.extend_from_slice(&(i as f32).to_le_bytes());
        }
        let short = bytes.clone();
        assert!(matches!(HairFile::parse(&short), Err(HairError::Truncated { what: "thickness array", offset: 176, needed: 16, .. })));
        bytes.extend_from_slice(&[0u8; 16]);
        let f = HairFile::parse(&bytes).unwrap();
        assert_eq!(f.strand_points, vec![2, 2]);
        assert_eq!(f.points[3], [9.0, 10.0, 11.0]);
    }
}
