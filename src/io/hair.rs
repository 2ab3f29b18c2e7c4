//! Cem Yuksel's HAIR file format: a 128-byte header, then the optional
//! arrays segments (u16 per strand), points (3 × f32 per point), thickness
//! (f32), transparency (f32) and colour (3 × f32), all little-endian. A
//! strand of `s` segments has `s + 1` points; without a segments array every
//! strand has the header's default count.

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
const HEADER: usize = 128;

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
    /// Header defaults: segments, thickness, transparency, colour.
    pub default_segments: u32,
    pub default_thickness: f32,
    pub default_transparency: f32,
    pub default_color: [f32; 3],
    /// The header's 88 bytes of free text.
    pub info: [u8; 88],
}

/// What is wrong with a HAIR file.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HairError {
    #[error("not a HAIR file: the first bytes are {0:?}, not \"HAIR\"")]
    BadMagic([u8; 4]),
    #[error("truncated: the {what} needs {needed} bytes at offset {offset}, the file has {len}")]
    Truncated { what: &'static str, offset: usize, needed: usize, len: usize },
    #[error("the header says {header} points, the segments array gives {counted}")]
    PointCount { header: u32, counted: u64 },
    #[error("the file has no points array")]
    NoPoints,
    #[error("strand {strand}, point {point}: coordinate {axis} is {value}")]
    NonFinite { strand: usize, point: usize, axis: usize, value: f32 },
    #[error("strand {strand} has {points} points; a tessellated strand may have at most 65536")]
    StrandTooLong { strand: usize, points: usize },
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, what: &'static str, n: usize) -> Result<&'a [u8], HairError> {
        let len = self.bytes.len();
        let end = self.at.checked_add(n).filter(|e| *e <= len).ok_or(HairError::Truncated { what, offset: self.at, needed: n, len })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn f32s(&mut self, what: &'static str, n: usize) -> Result<Vec<f32>, HairError> {
        let raw = self.take(what, n.saturating_mul(4))?;
        Ok(raw.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_bits(u32_at(b, at))
}

fn triples(v: Vec<f32>) -> Vec<[f32; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

impl HairFile {
    /// Parses a HAIR file, checking sizes and that every coordinate is finite.
    pub fn parse(bytes: &[u8]) -> Result<Self, HairError> {
        let mut r = Reader { bytes, at: 0 };
        let h = r.take("header", HEADER)?;
        let magic = [h[0], h[1], h[2], h[3]];
        if &magic != b"HAIR" {
            return Err(HairError::BadMagic(magic));
        }
        let (strands, point_count, arrays) = (u32_at(h, 4) as usize, u32_at(h, 8), u32_at(h, 12));
        let default_segments = u32_at(h, 16);
        let mut info = [0u8; 88];
        info.copy_from_slice(&h[40..128]);
        let strand_points: Vec<u32> = if arrays & SEGMENTS_BIT != 0 {
            let raw = r.take("segments array", strands.saturating_mul(2))?;
            raw.chunks_exact(2).map(|c| u32::from(u16::from_le_bytes([c[0], c[1]])) + 1).collect()
        } else {
            vec![default_segments + 1; strands]
        };
        let counted: u64 = strand_points.iter().map(|&p| u64::from(p)).sum();
        if counted != u64::from(point_count) {
            return Err(HairError::PointCount { header: point_count, counted });
        }
        if arrays & POINTS_BIT == 0 {
            return Err(HairError::NoPoints);
        }
        let n = point_count as usize;
        let points = triples(r.f32s("points array", n.saturating_mul(3))?);
        let thickness = (arrays & THICKNESS_BIT != 0).then(|| r.f32s("thickness array", n)).transpose()?;
        let transparency = (arrays & TRANSPARENCY_BIT != 0).then(|| r.f32s("transparency array", n)).transpose()?;
        let colors = (arrays & COLORS_BIT != 0).then(|| r.f32s("color array", n.saturating_mul(3)).map(triples)).transpose()?;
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
        let too_long = self.strand_points.iter().position(|&p| p == 0 || p > 65536);
        if let Some(strand) = too_long {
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

    /// A file with new strands (points per strand and points), carrying
    /// over the header defaults and, resampled by `attribute_at`, the
    /// per-point arrays. `attribute_at(strand, new_point)` gives the
    /// fractional index into the old strand's points.
    #[must_use]
    pub fn resampled(&self, strand_points: Vec<u32>, points: Vec<[f32; 3]>, attribute_at: impl Fn(usize, usize) -> f64) -> HairFile {
        let starts: Vec<usize> = self.strand_points.iter().scan(0usize, |acc, &n| {
            let s = *acc;
            *acc += n as usize;
            Some(s)
        }).collect();
        let lerp_index = |strand: usize, j: usize| -> (usize, usize, f32) {
            let n = self.strand_points[strand] as usize;
            let x = attribute_at(strand, j).clamp(0.0, (n - 1) as f64);
            let i = (x.floor() as usize).min(n - 1);
            (starts[strand] + i, starts[strand] + (i + 1).min(n - 1), (x - i as f64) as f32)
        };
        let map = |f: &dyn Fn(usize, usize, f32) -> f32| -> Vec<f32> {
            strand_points.iter().enumerate().flat_map(|(s, &n)| (0..n as usize).map(move |j| (s, j))).map(|(s, j)| {
                let (a, b, w) = lerp_index(s, j);
                f(a, b, w)
            }).collect()
        };
        let thickness = self.thickness.as_ref().map(|t| map(&|a, b, w| t[a] + (t[b] - t[a]) * w));
        let transparency = self.transparency.as_ref().map(|t| map(&|a, b, w| t[a] + (t[b] - t[a]) * w));
        let colors = self.colors.as_ref().map(|c| {
            let ch = |k: usize| map(&|a, b, w| c[a][k] + (c[b][k] - c[a][k]) * w);
            let (r, g, b) = (ch(0), ch(1), ch(2));
            (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect()
        });
        HairFile { strand_points, points, thickness, transparency, colors, ..self.clone() }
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
    }

    #[test]
    fn hair_truncated_file_names_the_array() {
        let mut bytes = Vec::new();
        sample().write(&mut bytes).unwrap();
        let e = HairFile::parse(&bytes[..bytes.len() - 7]).unwrap_err();
        assert!(matches!(e, HairError::Truncated { what: "color array", .. }), "{e}");
        assert!(matches!(HairFile::parse(&bytes[..100]), Err(HairError::Truncated { what: "header", .. })));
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
        assert!(matches!(HairFile::parse(&bytes), Err(HairError::PointCount { header: 9, counted: 5 })));
    }
}
