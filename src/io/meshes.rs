//! Ribbon and tube meshes ([`crate::mesh`]) as files (docs/formats.md#meshes):
//! PLY (binary little-endian by default, or ASCII) with a vertex normal per
//! vertex and triangle faces, and Wavefront OBJ with `v`, `vn` and `f`.
//!
//! Streamed like the other formats: every count comes from the layout, so
//! PLY's header is written first, its vertices piece by piece and its
//! faces in a trailer pass; OBJ writes sample by sample each sample's
//! vertices and then the faces it completes, so that a face follows its
//! vertices and the bytes do not depend on the chunks. A curve longer than a chunk is meshed
//! piece by piece, its frames carried across ([`crate::batch`]).

use std::io;

use super::encode::{unheld, Encoder, Needs};
use super::text::{push_f32, push_uint};
use super::widths::Widths;
use crate::batch::{Layout, Piece};
use crate::mesh::{Mesh, Vertex, MAX_VERTICES};

/// A mesh file's format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// PLY, binary little-endian or ASCII.
    Ply {
        /// ASCII instead of binary.
        ascii: bool,
    },
    /// Wavefront OBJ.
    Obj,
}

/// A mesh per curve of a batch, as a file.
pub struct MeshFile<'a> {
    mesh: Mesh,
    format: MeshFormat,
    widths: &'a dyn Widths,
    /// Whether each curve returns to its first sample.
    closed: Vec<bool>,
    /// Index of each curve's first vertex, and the total at the end.
    bases: Vec<u64>,
    /// Each curve's first triangle, and the total.
    triangles: u64,
}

impl<'a> MeshFile<'a> {
    /// The `mesh` of every curve of `layout` in `format`, with `widths`;
    /// `closed(i)`: curve `i` returns to its first sample.
    #[must_use]
    pub fn new(mesh: Mesh, format: MeshFormat, widths: &'a dyn Widths, layout: &Layout, closed: impl Fn(usize) -> bool) -> Self {
        let closed: Vec<bool> = (0..layout.curves.len()).map(closed).collect();
        let mut bases = Vec::with_capacity(layout.curves.len() + 1);
        let (mut vertices, mut triangles) = (0u64, 0u64);
        for (c, &closed) in layout.curves.iter().zip(&closed) {
            bases.push(vertices);
            let n = usize::try_from(c.samples).unwrap_or(usize::MAX);
            vertices = vertices.saturating_add(mesh.vertices(n, closed) as u64);
            triangles = triangles.saturating_add(mesh.triangles(n, closed) as u64);
        }
        bases.push(vertices);
        MeshFile { mesh, format, widths, closed, bases, triangles }
    }

    /// Vertices of the whole mesh.
    #[must_use]
    pub fn vertex_count(&self) -> u64 {
        self.bases.last().copied().unwrap_or(0)
    }

    /// Triangles of the whole mesh.
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        self.triangles
    }

    /// Each curve of the piece in order, or the piece's part of one long
    /// curve: `vertex(curve, sample, vertex)` for each vertex its samples
    /// contribute, then `done(curve, samples)` with the range of the
    /// curve's samples.
    fn for_each_curve(&self, piece: &Piece<'_>, mut vertex: impl FnMut(usize, usize, Vertex), mut done: impl FnMut(usize, std::ops::Range<usize>)) {
        let frames = piece.frames.expect("meshes are built from frames");
        let mut widths = Vec::with_capacity(piece.samples());
        let mut places = crate::io::widths::Places::default();
        piece.for_each_sample(|c, segment, t, _| widths.push(self.widths.width_in_order(&mut places, c, segment, t)));
        let mut points = Vec::new();
        for c in piece.curves.clone() {
            let l = &piece.layout.curves[c];
            // Where the piece's samples of this curve lie, in the piece and in the curve.
            let (at, first, len) = if piece.whole { ((l.first_sample - piece.first_sample) as usize, 0, l.samples as usize) } else { (0, (piece.first_sample - l.first_sample) as usize, piece.samples()) };
            let range = at..at + len;
            points.clear();
            points.extend(piece.positions[range.clone()].iter().map(|p| p.truncate()));
            let w = &widths[range.clone()];
            self.mesh.for_dim(l.dim).for_each_vertex_of(l.samples as usize, first, &points, &frames[range], |k| w[k], self.closed[c], |k, v| vertex(c, k, v));
            done(c, first..first + len);
        }
    }

    /// The triangles that samples `range` of curve `c` own, by index in the whole mesh.
    fn for_each_triangle(&self, piece: &Piece<'_>, c: usize, range: std::ops::Range<usize>, mut f: impl FnMut([u64; 3])) {
        let base = self.bases[c];
        self.mesh
            .for_each_triangle_of(piece.layout.curves[c].samples as usize, self.closed[c], range, |t| f(t.map(|i| base + u64::from(i))))
            .expect("the header refuses a curve's mesh past u32 indices");
    }

    /// The samples of each curve that `piece` covers.
    fn ranges(piece: &Piece<'_>) -> Vec<(usize, std::ops::Range<usize>)> {
        piece
            .curves
            .clone()
            .map(|c| {
                let l = &piece.layout.curves[c];
                let r = if piece.whole { 0..l.samples as usize } else { let first = (piece.first_sample - l.first_sample) as usize; first..first + piece.samples() };
                (c, r)
            })
            .collect()
    }
}

/// `x y z` (then a newline or a space) as text.
fn push_xyz(out: &mut Vec<u8>, v: [f32; 3], end: u8) {
    push_f32(out, v[0]);
    out.push(b' ');
    push_f32(out, v[1]);
    out.push(b' ');
    push_f32(out, v[2]);
    out.push(end);
}

impl Encoder for MeshFile<'_> {
    fn widths(&self) -> Option<&dyn Widths> {
        Some(self.widths)
    }

    /// A curve's mesh past its u32 indices ([`MAX_VERTICES`]), or past
    /// PLY's int ones. From the layout's entry alone (a shard's encoder
    /// judges the curves before it): as an open curve, whose mesh is the
    /// larger by a ring and two caps.
    fn cannot_hold(&self, layout: &Layout, curve: usize) -> Option<String> {
        let samples = usize::try_from(layout.curves[curve].samples).unwrap_or(usize::MAX);
        let vertices = self.mesh.vertices(samples, false) as u64;
        let (most, whose) = match self.format {
            MeshFormat::Ply { .. } => (i32::MAX as u64, "PLY's int vertex indices"),
            MeshFormat::Obj => (MAX_VERTICES, "a curve's u32 vertex indices"),
        };
        (vertices > most).then(|| format!("has a mesh of {vertices} vertices; {whose} reach at most {most}"))
    }

    fn header(&self, layout: &Layout, out: &mut Vec<u8>) -> io::Result<()> {
        let (vertices, triangles) = (self.vertex_count(), self.triangle_count());
        let what = match self.mesh {
            Mesh::Ribbon { .. } => "a ribbon".to_string(),
            Mesh::Tube { .. } => format!("a tube of {} sides", self.mesh.ring()),
        };
        if let Some(limit) = unheld(self, layout).next() {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, limit));
        }
        match self.format {
            MeshFormat::Ply { ascii } => {
                // Face indices are PLY `int`s.
                if vertices > i32::MAX as u64 {
                    return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("{vertices} mesh vertices do not fit PLY's int vertex indices")));
                }
                let format = if ascii { "ascii" } else { "binary_little_endian" };
                let text = format!(
                    "ply\nformat {format} 1.0\ncomment splajn mesh, {what} per curve\n\
                     element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n\
                     property float nx\nproperty float ny\nproperty float nz\n\
                     element face {triangles}\nproperty list uchar int vertex_indices\nend_header\n"
                );
                out.extend_from_slice(text.as_bytes());
            }
            MeshFormat::Obj => {
                out.extend_from_slice(format!("# splajn mesh, {what} per curve: {vertices} vertices, {triangles} triangles\no splajn\n").as_bytes());
            }
        }
        Ok(())
    }

    fn piece(&self, piece: &Piece<'_>, out: &mut Vec<u8>) {
        match self.format {
            MeshFormat::Ply { ascii: false } => self.for_each_curve(piece, |_, _, v| out.extend_from_slice(bytemuck::bytes_of(&v)), |_, _| {}),
            MeshFormat::Ply { ascii: true } => self.for_each_curve(
                piece,
                |_, _, v| {
                    push_xyz(out, v.position, b' ');
                    push_xyz(out, v.normal, b'\n');
                },
                |_, _| {},
            ),
            MeshFormat::Obj => {
                // Sample by sample: its vertices, then the faces it
                // completes (a face after its vertices; the same bytes
                // whatever the pieces).
                let out = std::cell::RefCell::new(out);
                let face = |c: usize, k: usize| {
                    let mut out = out.borrow_mut();
                    self.for_each_triangle(piece, c, k..k + 1, |t| {
                        out.push(b'f');
                        for i in t {
                            out.push(b' ');
                            // OBJ counts from 1, vertices and normals alike.
                            push_uint(&mut out, i + 1);
                            out.extend_from_slice(b"//");
                            push_uint(&mut out, i + 1);
                        }
                        out.push(b'\n');
                    });
                };
                // The next sample whose faces are due, per curve in turn.
                let next = std::cell::Cell::new(None::<(usize, usize)>);
                self.for_each_curve(
                    piece,
                    |c, k, v| {
                        let mut due = match next.get() {
                            Some((cc, d)) if cc == c => d,
                            _ => k,
                        };
                        while due < k {
                            face(c, due);
                            due += 1;
                        }
                        next.set(Some((c, due)));
                        let mut out = out.borrow_mut();
                        out.extend_from_slice(b"v ");
                        push_xyz(&mut out, v.position, b'\n');
                        out.extend_from_slice(b"vn ");
                        push_xyz(&mut out, v.normal, b'\n');
                    },
                    |c, range| {
                        let mut due = match next.get() {
                            Some((cc, d)) if cc == c => d,
                            _ => range.start,
                        };
                        while due < range.end {
                            face(c, due);
                            due += 1;
                        }
                        next.set(None);
                    },
                );
            }
        }
    }

    fn trailers(&self) -> usize {
        usize::from(matches!(self.format, MeshFormat::Ply { .. }))
    }

    fn trailer(&self, _: usize, piece: &Piece<'_>, out: &mut Vec<u8>) {
        let ascii = self.format == MeshFormat::Ply { ascii: true };
        for (c, range) in Self::ranges(piece) {
            self.for_each_triangle(piece, c, range, |t| {
                if ascii {
                    out.push(b'3');
                    for i in t {
                        out.push(b' ');
                        push_uint(out, i);
                    }
                    out.push(b'\n');
                } else {
                    out.push(3);
                    for i in t {
                        out.extend_from_slice(&(i as i32).to_le_bytes());
                    }
                }
            });
        }
    }

    fn needs(&self) -> Needs {
        Needs { frames: true, ..Needs::SAMPLES }
    }
}
