//! The output formats of `splajn eval`. Every writer takes the evaluated
//! batch ([`Tessellation`]) and emits the samples in the crate's sample
//! order: per curve, per segment, `t = j/n`, then the final `t = 1`.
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

use glam::Vec4;

use crate::table::SegmentTable;

/// The `bin` format's magic bytes.
pub const BIN_MAGIC: &[u8; 4] = b"SPLJ";
/// The `bin` format's version.
pub const BIN_VERSION: u32 = 1;

/// An evaluated batch: the table and its samples.
#[derive(Debug, Clone, Copy)]
pub struct Tessellation<'a> {
    /// The batch.
    pub table: &'a SegmentTable,
    /// One position per sample.
    pub positions: &'a [Vec4],
    /// One first derivative (in `t`) per sample, when asked for.
    pub velocities: Option<&'a [Vec4]>,
}

/// One sample of a curve, as the text formats print it.
pub struct SampleRef {
    /// Segment index within the curve.
    pub segment: usize,
    /// Local parameter, exactly `j / n`.
    pub t: f64,
    /// Position.
    pub position: Vec4,
    /// First derivative, if present.
    pub velocity: Option<Vec4>,
}

impl Tessellation<'_> {
    /// The samples of curve `c`, in order.
    pub fn curve_samples(&self, c: usize) -> impl Iterator<Item = SampleRef> + '_ {
        let range = self.table.curves[c];
        let rows = &self.table.segments[range.first_segment..range.first_segment + range.segments];
        rows.iter().enumerate().flat_map(move |(si, row)| {
            (0..row.count).map(move |j| {
                let k = (row.first_sample + j) as usize;
                SampleRef {
                    segment: si,
                    t: f64::from(j) / f64::from(row.divisor),
                    position: self.positions[k],
                    velocity: self.velocities.map(|v| v[k]),
                }
            })
        })
    }

    /// The widest curve of the batch.
    #[must_use]
    pub fn max_dim(&self) -> usize {
        self.table.curves.iter().map(|c| c.dim).max().unwrap_or(2)
    }

    /// Fails if any sample is not finite (a bug upstream; never write NaN).
    pub fn check_finite(&self) -> io::Result<()> {
        let bad = self.positions.iter().chain(self.velocities.unwrap_or(&[])).position(|v| !v.is_finite());
        match bad {
            None => Ok(()),
            Some(i) => Err(io::Error::new(io::ErrorKind::InvalidData, format!("sample {i} is not finite"))),
        }
    }
}

const AXES: [&str; 4] = ["x", "y", "z", "w"];

/// CSV: `curve,segment,t,x,y[,z[,w]]` and `dx,…` with derivatives; curves
/// narrower than the widest leave their missing columns empty.
pub fn write_csv(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    let dim = tess.max_dim();
    let mut header = vec!["curve".to_string(), "segment".into(), "t".into()];
    header.extend(AXES[..dim].iter().map(|a| a.to_string()));
    if tess.velocities.is_some() {
        header.extend(AXES[..dim].iter().map(|a| format!("d{a}")));
    }
    writeln!(w, "{}", header.join(","))?;
    for (c, range) in tess.table.curves.iter().enumerate() {
        for s in tess.curve_samples(c) {
            write!(w, "{c},{},{}", s.segment, s.t)?;
            write_fields(w, s.position, range.dim, dim)?;
            if let Some(v) = s.velocity {
                write_fields(w, v, range.dim, dim)?;
            }
            writeln!(w)?;
        }
    }
    Ok(())
}

fn write_fields(w: &mut (impl Write + ?Sized), v: Vec4, dim: usize, width: usize) -> io::Result<()> {
    for i in 0..width {
        if i < dim {
            write!(w, ",{}", v[i])?;
        } else {
            write!(w, ",")?;
        }
    }
    Ok(())
}

fn write_json_vec(w: &mut (impl Write + ?Sized), v: Vec4, dim: usize) -> io::Result<()> {
    write!(w, "[")?;
    for i in 0..dim {
        if i > 0 {
            write!(w, ",")?;
        }
        write!(w, "{}", v[i])?;
    }
    write!(w, "]")
}

/// JSON: `{"curves": [{"dim", "segments", "segment": [...], "t": [...],
/// "positions": [[...]], "derivatives": [[...]]}]}`.
pub fn write_json(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    writeln!(w, "{{\"curves\": [")?;
    for (c, range) in tess.table.curves.iter().enumerate() {
        let samples: Vec<SampleRef> = tess.curve_samples(c).collect();
        let list = |w: &mut dyn FnMut(&SampleRef, bool) -> io::Result<()>| -> io::Result<()> {
            for (i, s) in samples.iter().enumerate() {
                w(s, i + 1 < samples.len())?;
            }
            Ok(())
        };
        write!(w, "  {{\"dim\": {}, \"segments\": {}, \"segment\": [", range.dim, range.segments)?;
        list(&mut |s, more| write!(w, "{}{}", s.segment, if more { "," } else { "" }))?;
        write!(w, "], \"t\": [")?;
        list(&mut |s, more| write!(w, "{}{}", s.t, if more { "," } else { "" }))?;
        write!(w, "], \"positions\": [")?;
        list(&mut |s, more| {
            write_json_vec(w, s.position, range.dim)?;
            write!(w, "{}", if more { "," } else { "" })
        })?;
        write!(w, "]")?;
        if tess.velocities.is_some() {
            write!(w, ", \"derivatives\": [")?;
            list(&mut |s, more| {
                write_json_vec(w, s.velocity.expect("present"), range.dim)?;
                write!(w, "{}", if more { "," } else { "" })
            })?;
            write!(w, "]")?;
        }
        writeln!(w, "}}{}", if c + 1 < tess.table.curves.len() { "," } else { "" })?;
    }
    writeln!(w, "]}}")
}

/// The documented little-endian binary layout (module docs).
pub fn write_bin(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    let curves = &tess.table.curves;
    w.write_all(BIN_MAGIC)?;
    w.write_all(&BIN_VERSION.to_le_bytes())?;
    w.write_all(&(curves.len() as u32).to_le_bytes())?;
    w.write_all(&u32::from(tess.velocities.is_some()).to_le_bytes())?;
    for c in curves {
        w.write_all(&(c.dim as u32).to_le_bytes())?;
        w.write_all(&(c.samples as u32).to_le_bytes())?;
    }
    let mut buf = Vec::new();
    for c in curves {
        let range = c.first_sample..c.first_sample + c.samples;
        for data in std::iter::once(tess.positions).chain(tess.velocities) {
            buf.clear();
            for v in &data[range.clone()] {
                for x in &v.to_array()[..c.dim] {
                    buf.extend_from_slice(&x.to_le_bytes());
                }
            }
            w.write_all(&buf)?;
        }
    }
    Ok(())
}

/// ASCII PLY: one vertex per sample (z = 0 for 2-D curves) and one edge per
/// pair of consecutive samples of a curve (a line strip per curve).
pub fn write_ply(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    let n = tess.positions.len();
    let edges: usize = tess.table.curves.iter().map(|c| c.samples.saturating_sub(1)).sum();
    writeln!(w, "ply\nformat ascii 1.0\ncomment splajn tessellation, one line strip per curve")?;
    writeln!(w, "element vertex {n}\nproperty float x\nproperty float y\nproperty float z")?;
    writeln!(w, "element edge {edges}\nproperty int vertex1\nproperty int vertex2\nend_header")?;
    for p in tess.positions {
        writeln!(w, "{} {} {}", p.x, p.y, p.z)?;
    }
    for c in &tess.table.curves {
        for k in c.first_sample..(c.first_sample + c.samples).saturating_sub(1) {
            writeln!(w, "{} {}", k, k + 1)?;
        }
    }
    Ok(())
}

/// Wavefront OBJ: `v` per sample and one `l` polyline per curve.
pub fn write_obj(w: &mut (impl Write + ?Sized), tess: &Tessellation) -> io::Result<()> {
    writeln!(w, "# splajn tessellation: one polyline per curve")?;
    for p in tess.positions {
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for (c, range) in tess.table.curves.iter().enumerate() {
        writeln!(w, "o curve{c}")?;
        write!(w, "l")?;
        for k in range.first_sample..range.first_sample + range.samples {
            write!(w, " {}", k + 1)?;
        }
        writeln!(w)?;
    }
    Ok(())
}
