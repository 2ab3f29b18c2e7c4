//! Meshes swept along sampled curves (docs/math.md#meshes): a ribbon or a
//! tube per curve, from each sample's position, rotation-minimising frame
//! ([`crate::frames`]) and width.
//!
//! A mesh is a ring of vertices per sample (a *cross-section*), joined
//! ring to ring by two triangles per side:
//!
//! - **Ribbon**: two vertices, `p ± (w/2)·S`, with the side `S` the frame's
//!   normal `N` (the ribbon's own normal is then `B`), or, facing a view
//!   direction `V`, perpendicular to the tangent and to `V` (its normal is
//!   `V` made perpendicular to the tangent: the strip turns to face `V`, as
//!   a renderer's camera-facing hair ribbons do).
//! - **Tube**: `sides` vertices on the circle of diameter `w` about the
//!   tangent, `p + (w/2)·(cos θ·N + sin θ·B)`, with that radial direction as
//!   their normal, and a triangle fan across each end from a centre vertex
//!   (the start's before the rings, the end's after them), so that the
//!   tube of an open curve is a closed surface (a sphere's topology).
//!
//! A curve that returns to its first sample (`closed`: a closed spline
//! sampled to its end) drops its last ring, which repeats the first, and
//! joins the last ring to the first: a tube becomes a torus, with no ends.
//! The frames of such a curve meet themselves (the closing twist is spread
//! along it), so the join has no seam.
//!
//! Triangles wind counter-clockwise seen from the side their normals point
//! to (outward for tubes). The vertex and triangle counts depend on the
//! sample count alone ([`Mesh::vertices`], [`Mesh::triangles`]), so that a
//! file's header can be written before anything is evaluated.

use glam::Vec3;

use crate::frames::Frame;

/// Sides of a tube when none is given.
pub const DEFAULT_SIDES: u32 = 8;
/// Fewest sides of a tube: a triangle.
pub const MIN_SIDES: u32 = 3;
/// Most sides of a tube: beyond this a hair's circle has more vertices
/// than a screen has pixels across it, and the counts grow without use.
pub const MAX_SIDES: u32 = 1024;

/// Most vertices one curve's mesh may have: its triangles index them in
/// `u32` ([`Mesh::for_each_triangle_of`] refuses more).
pub const MAX_VERTICES: u64 = 1 << 32;

/// A curve's mesh of more vertices than [`MAX_VERTICES`]: the count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a mesh of {0} vertices; its u32 indices reach at most {MAX_VERTICES}")]
pub struct TooManyVertices(pub usize);

/// A mesh's vertex: position and unit normal.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Vertex {
    /// Where the vertex is.
    pub position: [f32; 3],
    /// Its unit normal.
    pub normal: [f32; 3],
}

/// The surface swept along each curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mesh {
    /// A flat strip of the curve's width.
    Ribbon {
        /// Face this direction (the strip's normal is `view` made
        /// perpendicular to the tangent); `None`: lie along the frames'
        /// normal `N`.
        view: Option<Vec3>,
    },
    /// A swept circle of the curve's width as diameter.
    Tube {
        /// Vertices around the circle, [`MIN_SIDES`]..=[`MAX_SIDES`] (a
        /// value outside is taken as the nearest of them).
        sides: u32,
    },
}

/// The direction a 2-D curve's ribbon faces when no view is given: +z,
/// so that the strip lies in the curve's plane (along the frames' normal
/// it could stand perpendicular to it).
pub const PLANE_VIEW: Vec3 = Vec3::Z;

/// The normal of a ribbon's strip at a sample framed by `frame`
/// (docs/math.md#meshes): `view` made perpendicular to the tangent, or,
/// without one (or where the view is along the tangent), the binormal, so
/// that the strip lies along the rotation-minimising normal. What usda's
/// `normals` are too, for USD's ribbons to be these strips.
#[must_use]
pub fn ribbon_normal(frame: &Frame<Vec3>, view: Option<Vec3>) -> Vec3 {
    view.and_then(|v| crate::frames::WalkF32::across(frame.tangent, v)).unwrap_or(frame.binormal)
}

impl Mesh {
    /// The ribbon's view for a curve of `dim` components ([`Self::for_dim`]
    /// of a ribbon without one): [`PLANE_VIEW`] for a 2-D curve, none else.
    #[must_use]
    pub fn ribbon_view(dim: usize) -> Option<Vec3> {
        match (Mesh::Ribbon { view: None }).for_dim(dim) {
            Mesh::Ribbon { view } => view,
            Mesh::Tube { .. } => None,
        }
    }

    /// The mesh for a curve of `dim` components: a 2-D curve's ribbon
    /// without a view faces [`PLANE_VIEW`]; anything else is as it is.
    #[must_use]
    pub fn for_dim(self, dim: usize) -> Mesh {
        match self {
            Mesh::Ribbon { view: None } if dim == 2 => Mesh::Ribbon { view: Some(PLANE_VIEW) },
            m => m,
        }
    }

    /// Vertices per cross-section.
    #[must_use]
    pub fn ring(&self) -> usize {
        match *self {
            Mesh::Ribbon { .. } => 2,
            Mesh::Tube { sides } => sides.clamp(MIN_SIDES, MAX_SIDES) as usize,
        }
    }

    /// Cross-sections of a curve of `samples` samples: one per sample, less
    /// the repeated last one when the curve joins itself ([`Self::joins`]);
    /// none below two samples (a point sweeps no surface).
    #[must_use]
    pub fn rings(samples: usize, closed: bool) -> usize {
        match samples {
            0 | 1 => 0,
            n if Self::joins(n, closed) => n - 1,
            n => n,
        }
    }

    /// Whether the last cross-section joins the first: a closed curve with
    /// at least three distinct samples (fewer would fold onto itself).
    #[must_use]
    pub fn joins(samples: usize, closed: bool) -> bool {
        closed && samples >= 4
    }

    /// Whether the mesh of such a curve has end caps (an open tube).
    fn caps(&self, samples: usize, closed: bool) -> bool {
        matches!(self, Mesh::Tube { .. }) && samples >= 2 && !Self::joins(samples, closed)
    }

    /// The number of vertices of a curve of `samples` samples.
    #[must_use]
    pub fn vertices(&self, samples: usize, closed: bool) -> usize {
        // Saturating: a count past usize is past MAX_VERTICES either way.
        Self::rings(samples, closed).saturating_mul(self.ring()).saturating_add(2 * usize::from(self.caps(samples, closed)))
    }

    /// The number of triangles of a curve of `samples` samples.
    #[must_use]
    pub fn triangles(&self, samples: usize, closed: bool) -> usize {
        let rings = Self::rings(samples, closed);
        let joins = rings - usize::from(!Self::joins(samples, closed) && rings > 0);
        let sides = match self {
            // A strip has one quad per pair of rings.
            Mesh::Ribbon { .. } => 1,
            Mesh::Tube { .. } => self.ring(),
        };
        (2 * sides).saturating_mul(joins).saturating_add(2 * sides * usize::from(self.caps(samples, closed)))
    }

    /// Index of the first ring's first vertex: after a tube's start cap centre.
    fn first_ring(&self, samples: usize, closed: bool) -> usize {
        usize::from(self.caps(samples, closed))
    }

    /// The vertices of one curve, in order, to `out`: its samples'
    /// `positions`, `frames` and `width(k)` of sample `k` (a ribbon's
    /// width, a tube's diameter). `closed`: the curve returns to its first
    /// sample (see the module's docs).
    pub fn for_each_vertex(&self, positions: &[Vec3], frames: &[Frame<Vec3>], width: impl FnMut(usize) -> f32, closed: bool, out: impl FnMut(Vertex)) {
        let n = positions.len().min(frames.len());
        let mut out = out;
        self.for_each_vertex_of(n, 0, &positions[..n], &frames[..n], width, closed, |_, v| out(v));
    }

    /// The vertices that samples `first ..` of a curve of `samples`
    /// samples contribute (`positions` and `frames` of those samples,
    /// `width(k)` of the `k`-th of them), in the order of the whole curve's:
    /// a tube's start cap centre with the first sample, each sample's ring
    /// (but a joined curve's last), the end cap centre with the last; each
    /// as `out(sample, vertex)`, the sample's index in the curve. Pieces of
    /// a curve, each with its samples, give the whole curve's vertices.
    #[allow(clippy::too_many_arguments)]
    pub fn for_each_vertex_of(&self, samples: usize, first: usize, positions: &[Vec3], frames: &[Frame<Vec3>], mut width: impl FnMut(usize) -> f32, closed: bool, mut out: impl FnMut(usize, Vertex)) {
        let rings = Self::rings(samples, closed);
        let caps = self.caps(samples, closed);
        let len = positions.len().min(frames.len());
        let vertex = |p: Vec3, normal: Vec3| Vertex { position: p.to_array(), normal: normal.to_array() };
        if caps && first == 0 && len > 0 {
            out(0, vertex(positions[0], -frames[0].tangent));
        }
        // The circle's directions once per call, not per sample.
        let circle: Vec<(f32, f32)> = match *self {
            Mesh::Tube { .. } => {
                let sides = self.ring();
                (0..sides).map(|j| (std::f32::consts::TAU * j as f32 / sides as f32).sin_cos()).collect()
            }
            Mesh::Ribbon { .. } => Vec::new(),
        };
        for i in 0..len.min(rings.saturating_sub(first)) {
            let (p, f) = (positions[i], frames[i]);
            match *self {
                Mesh::Ribbon { view } => {
                    let h = 0.5 * width(i);
                    // The strip's normal, and its side S with T × S = normal.
                    let normal = ribbon_normal(&f, view);
                    let side = normal.cross(f.tangent);
                    out(first + i, vertex(p + side * h, normal));
                    out(first + i, vertex(p - side * h, normal));
                }
                Mesh::Tube { .. } => {
                    let r = 0.5 * width(i);
                    for &(sin, cos) in &circle {
                        let d = f.normal * cos + f.binormal * sin;
                        out(first + i, vertex(p + d * r, d));
                    }
                }
            }
        }
        if caps && len > 0 && first + len == samples {
            out(samples - 1, vertex(positions[len - 1], frames[len - 1].tangent));
        }
    }

    /// The triangles of a curve of `samples` samples, as indices among its
    /// own vertices (those of [`Self::for_each_vertex`]), counter-clockwise
    /// seen from where the normals point; fails, yielding none, where the
    /// mesh has more than [`MAX_VERTICES`].
    pub fn for_each_triangle(&self, samples: usize, closed: bool, out: impl FnMut([u32; 3])) -> Result<(), TooManyVertices> {
        self.for_each_triangle_of(samples, closed, 0..samples, out)
    }

    /// The triangles that samples `range` of a curve of `samples` samples
    /// own: sample `k` the quads between ring `k − 1` and ring `k`, the
    /// first sample the start cap, the last the end cap or, on a joined
    /// curve, the quads back to the first ring; so every triangle comes
    /// after its vertices, piece by piece. Fails, yielding none, where the
    /// mesh has more than [`MAX_VERTICES`] (its `u32` indices would wrap).
    pub fn for_each_triangle_of(&self, samples: usize, closed: bool, range: std::ops::Range<usize>, mut out: impl FnMut([u32; 3])) -> Result<(), TooManyVertices> {
        let vertices = self.vertices(samples, closed);
        if vertices as u64 > MAX_VERTICES {
            return Err(TooManyVertices(vertices));
        }
        let rings = Self::rings(samples, closed);
        if rings == 0 {
            return Ok(());
        }
        let joined = Self::joins(samples, closed);
        let ring = self.ring();
        let base = self.first_ring(samples, closed);
        let at = |k: usize, j: usize| (base + (k % rings) * ring + j) as u32;
        let caps = self.caps(samples, closed);
        let (start, end) = (0u32, (base + rings * ring) as u32);
        for k in range {
            if caps && k == 0 {
                for j in 0..ring {
                    out([start, at(0, (j + 1) % ring), at(0, j)]);
                }
            }
            // The quads from the ring before: sample k's ring, or on a
            // joined curve's last sample, the first ring again.
            let quad = k >= 1 && (k < rings || (joined && k == rings));
            if quad {
                let (p, q) = (k - 1, k);
                match self {
                    Mesh::Ribbon { .. } => {
                        let (a, b, c, d) = (at(p, 0), at(p, 1), at(q, 1), at(q, 0));
                        out([a, b, d]);
                        out([b, c, d]);
                    }
                    Mesh::Tube { .. } => {
                        for j in 0..ring {
                            let next = (j + 1) % ring;
                            let (a, b, c, d) = (at(p, j), at(q, j), at(q, next), at(p, next));
                            out([a, d, c]);
                            out([a, c, b]);
                        }
                    }
                }
            }
            if caps && k + 1 == samples {
                for j in 0..ring {
                    out([end, at(rings - 1, j), at(rings - 1, (j + 1) % ring)]);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_follow_the_rings() {
        let tube = Mesh::Tube { sides: 6 };
        let ribbon = Mesh::Ribbon { view: None };
        for (samples, closed) in [(0, false), (1, false), (2, false), (9, false), (3, true), (9, true)] {
            for mesh in [tube, ribbon] {
                let mut v = 0;
                let zero = Frame { tangent: Vec3::X, normal: Vec3::Y, binormal: Vec3::Z };
                mesh.for_each_vertex(&vec![Vec3::ZERO; samples], &vec![zero; samples], |_| 1.0, closed, |_| v += 1);
                let mut t = 0;
                let mut top = 0;
                mesh.for_each_triangle(samples, closed, |tri| {
                    t += 1;
                    top = top.max(tri.into_iter().max().unwrap_or(0) as usize + 1);
                })
                .unwrap();
                assert_eq!((v, t), (mesh.vertices(samples, closed), mesh.triangles(samples, closed)), "{mesh:?} {samples} {closed}");
                assert!(top <= v, "{mesh:?}: an index past the vertices");
            }
        }
        assert_eq!(tube.vertices(9, false), 9 * 6 + 2);
        assert_eq!(tube.triangles(9, false), 2 * 6 * 8 + 2 * 6);
        assert_eq!(tube.vertices(9, true), 8 * 6);
        assert_eq!(tube.triangles(9, true), 2 * 6 * 8);
        assert_eq!(ribbon.triangles(9, false), 16);
        // Sides outside 3..=1024 are the nearest of them.
        assert_eq!(Mesh::Tube { sides: 0 }.vertices(9, false), Mesh::Tube { sides: 3 }.vertices(9, false));
        let mut t = 0;
        Mesh::Tube { sides: 0 }.for_each_triangle(9, false, |_| t += 1).unwrap();
        assert_eq!(t, Mesh::Tube { sides: 3 }.triangles(9, false));
    }

    /// A mesh past u32 indices is refused, with no triangle given: its
    /// indices wrapped (5 120 000 002 vertices; found by review).
    #[test]
    fn meshes_past_u32_indices_are_refused() {
        let tube = Mesh::Tube { sides: 1024 };
        assert_eq!(tube.vertices(5_000_000, false), 5_120_000_002);
        let mut given = 0;
        assert_eq!(tube.for_each_triangle_of(5_000_000, false, 4_999_990..5_000_000, |_| given += 1), Err(TooManyVertices(5_120_000_002)));
        assert_eq!(given, 0);
        // The last that fits: 2^32 vertices exactly, its last index u32::MAX.
        let ribbon = Mesh::Ribbon { view: None };
        assert_eq!(ribbon.vertices(1 << 31, false) as u64, MAX_VERTICES);
        let mut top = 0;
        ribbon.for_each_triangle_of(1 << 31, false, (1 << 31) - 1..1 << 31, |t| top = top.max(t[2].max(t[1]))).unwrap();
        assert_eq!(top, u32::MAX);
        assert!(ribbon.for_each_triangle_of((1 << 31) + 1, false, 0..1, |_| {}).is_err());
        assert_eq!(tube.vertices(usize::MAX, false), usize::MAX);
    }
}
