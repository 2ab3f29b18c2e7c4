//! Ribbon and tube meshes (`splajn::mesh`, `splajn::io::meshes`): the
//! counts of the header, closed and consistently oriented tubes with
//! outward normals, ribbons of the curve's width facing the right way, the
//! same bytes at every chunk size, and OBJ holding what PLY holds.

use glam::Vec3;
use splajn::batch::{Batch, Engine, FlatCurves, Layout, Spec, Specs, StreamOptions};
use splajn::io::encode::{self, Encoder};
use splajn::io::meshes::{MeshFile, MeshFormat};
use splajn::io::widths::Widths;
use splajn::mesh::Mesh;
use splajn::workload::walk;
use splajn::{CardinalEnds, GlobalEnds, Parametrization, Plan, Spline};
use std::collections::HashMap;

/// Open and closed curves of several kinds, one sampled at given
/// parameters (a closed curve that does not return to its start).
fn curves() -> (Vec<f32>, Vec<u32>, Vec<Spec>) {
    let closed = Spline::Cardinal { tension: 0.0, ends: CardinalEnds::Closed, parametrization: Parametrization::CENTRIPETAL };
    let kinds = [
        (Spline::CATMULL_ROM, Plan::uniform(16).unwrap()),
        (closed.clone(), Plan::uniform(15).unwrap()),
        (Spline::Global(GlobalEnds::NATURAL), Plan::arc_length(120).unwrap()),
        (Spline::Global(GlobalEnds::Closed), Plan::uniform(17).unwrap()),
        (closed, Plan::at((0..120).map(|k| 0.25 + 0.023 * f64::from(k)).collect::<Vec<_>>()).unwrap()),
    ];
    let (mut flat, mut counts, mut specs) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..15 {
        let n = 4 + i % 5;
        for p in walk(n, 700 + i as u64) {
            flat.extend(p.to_array()[..3].iter().map(|&x| x as f32));
        }
        counts.push(n as u32);
        let (spline, plan) = kinds[i % kinds.len()].clone();
        specs.push(Spec::new(spline, plan));
    }
    (flat, counts, specs)
}

/// Unit vectors computed in f32 from unit vectors (frames, normals) are
/// perpendicular to this: a few dozen roundings of 2⁻²⁴ each.
const DIRECTION: f32 = 1e-5;

/// A width that changes along each curve and from curve to curve, thin
/// beside the curves' bends (a tube wider than twice its curve's radius of
/// curvature folds inward there, as any swept surface does).
struct Varying;

impl Widths for Varying {
    fn width(&self, curve: usize, segment: usize, t: f64) -> f32 {
        (0.002 + 0.0004 * curve as f64 + 0.0003 * (segment as f64 + t)) as f32
    }
}

/// The batch's samples: positions and derivatives, in sample order.
fn samples(batch: &Batch<'_>) -> (Vec<Vec3>, Vec<Vec3>) {
    let n = batch.layout().samples as usize;
    let (mut p, mut v) = (vec![glam::Vec4::ZERO; n], vec![glam::Vec4::ZERO; n]);
    batch.evaluate(&mut p, Some(&mut v)).unwrap();
    (p.iter().map(|q| q.truncate()).collect(), v.iter().map(|q| q.truncate()).collect())
}

fn streamed(batch: &Batch<'_>, encoder: &dyn Encoder, chunk: usize) -> Vec<u8> {
    let options = StreamOptions { frames: true, chunk_samples: chunk, ..StreamOptions::DEFAULT };
    let mut out = Vec::new();
    encode::write(batch, &Engine::Cpu, encoder, options, &mut out, &mut |_| {}).unwrap();
    out
}

/// A binary PLY mesh's vertices (position, normal) and triangles, checked
/// against the counts its header gives.
fn read_ply(bytes: &[u8]) -> (Vec<(Vec3, Vec3)>, Vec<[u32; 3]>) {
    let end = b"end_header\n";
    let at = bytes.windows(end.len()).position(|w| w == end).expect("a header") + end.len();
    let header = std::str::from_utf8(&bytes[..at]).unwrap();
    assert!(header.contains("format binary_little_endian 1.0"), "{header}");
    let count = |element: &str| -> usize { header.lines().find_map(|l| l.strip_prefix(&format!("element {element} "))).expect(element).parse().unwrap() };
    let (nv, nf) = (count("vertex"), count("face"));
    let f = |b: &[u8]| f32::from_le_bytes(b.try_into().unwrap());
    let body = &bytes[at..];
    assert_eq!(body.len(), nv * 24 + nf * 13, "the body holds what the header counts");
    let vertices = body[..nv * 24].chunks(24).map(|v| (Vec3::new(f(&v[0..4]), f(&v[4..8]), f(&v[8..12])), Vec3::new(f(&v[12..16]), f(&v[16..20]), f(&v[20..24])))).collect();
    let faces = body[nv * 24..]
        .chunks(13)
        .map(|t| {
            assert_eq!(t[0], 3, "triangles");
            std::array::from_fn(|k| u32::try_from(i32::from_le_bytes(t[1 + 4 * k..5 + 4 * k].try_into().unwrap())).unwrap())
        })
        .collect();
    (vertices, faces)
}

/// One curve's vertices (position, normal), its triangles, and whether
/// its last cross-section joins its first (`Mesh::joins`).
type CurveMesh = (Vec<(Vec3, Vec3)>, Vec<[u32; 3]>, bool);

/// Each curve's vertices and triangles (the latter by index among the
/// former), split by the counts of its samples.
fn per_curve(mesh: Mesh, layout: &Layout, specs: &[Spec], vertices: &[(Vec3, Vec3)], faces: &[[u32; 3]]) -> Vec<CurveMesh> {
    let (mut v0, mut f0) = (0, 0);
    let mut out = Vec::new();
    for (c, spec) in layout.curves.iter().zip(specs) {
        let closed = spec.returns_to_start();
        let (nv, nf) = (mesh.vertices(c.samples as usize, closed), mesh.triangles(c.samples as usize, closed));
        let local = faces[f0..f0 + nf].iter().map(|t| t.map(|i| i - v0 as u32)).collect();
        out.push((vertices[v0..v0 + nv].to_vec(), local, Mesh::joins(c.samples as usize, closed)));
        (v0, f0) = (v0 + nv, f0 + nf);
    }
    assert_eq!((v0, f0), (vertices.len(), faces.len()), "the file holds every curve's mesh and nothing more");
    out
}

/// The unnormalised normal of a triangle (counter-clockwise).
fn face_normal(v: &[(Vec3, Vec3)], t: [u32; 3]) -> Vec3 {
    let [a, b, c] = t.map(|i| v[i as usize].0);
    (b - a).cross(c - a)
}

/// Every tube is a closed surface, oriented consistently (each edge is
/// crossed once each way), of a sphere's topology for an open curve and a
/// torus's for a closed one; its ring vertices lie at half the width from
/// their sample with unit radial normals, and every triangle faces where
/// its vertices' normals point.
#[test]
fn tubes_are_closed_oriented_surfaces_with_outward_normals() {
    let (flat, counts, specs) = curves();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let (positions, velocities) = samples(&batch);
    let sides = 7;
    let mesh = Mesh::Tube { sides };
    let file = MeshFile::new(mesh, MeshFormat::Ply { ascii: false }, &Varying, batch.layout(), |i| specs[i].returns_to_start());
    let (vertices, faces) = read_ply(&streamed(&batch, &file, usize::MAX));
    assert_eq!((vertices.len() as u64, faces.len() as u64), (file.vertex_count(), file.triangle_count()));
    let (mut joined, mut open) = (0, 0);
    for (c, (v, f, joins)) in per_curve(mesh, batch.layout(), &specs, &vertices, &faces).into_iter().enumerate() {
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &f {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "curve {c}: edge {a}->{b} crossed {n} times the same way");
            assert_eq!(edges.get(&(b, a)), Some(&1), "curve {c}: edge {a}-{b} has one side only (a hole)");
        }
        // Euler: V − E + F = 2 for a sphere, 0 for a torus.
        let euler = v.len() as i64 - (edges.len() / 2) as i64 + f.len() as i64;
        assert_eq!(euler, if joins { 0 } else { 2 }, "curve {c}");
        if joins {
            joined += 1;
        } else {
            open += 1;
        }
        // The rings (after the start cap's centre on an open tube):
        // vertices at the width's half from one centre.
        let first = usize::from(!joins);
        let rings = v.len() / sides as usize;
        let l = &batch.layout().curves[c];
        if !joins {
            let (a, z) = (positions[l.first_sample as usize], positions[(l.first_sample + l.samples - 1) as usize]);
            assert!(v[0].0 == a && v[v.len() - 1].0 == z, "curve {c}: the caps' centres are the ends");
        }
        for k in 0..rings {
            let (segment, t) = l.param(k as u64).unwrap_or((0, f64::NAN));
            let ring = &v[first + k * sides as usize..first + (k + 1) * sides as usize];
            let centre = ring.iter().map(|(p, _)| *p).sum::<Vec3>() / sides as f32;
            let sample = positions[(l.first_sample + k as u64) as usize];
            assert!((centre - sample).length() <= 1e-5 * (1.0 + sample.length()), "curve {c} ring {k}: centred at {centre}, not the sample {sample}");
            let tangent = velocities[(l.first_sample + k as u64) as usize].normalize();
            for &(p, n) in ring {
                assert!(n.dot(tangent).abs() < DIRECTION, "curve {c} ring {k}: the ring is not across the curve");
                assert!((n.length() - 1.0).abs() < 1e-6, "curve {c}: a normal of length {}", n.length());
                let r = (p - centre).length();
                if t.is_finite() {
                    let half = 0.5 * Varying.width(c, segment, t);
                    assert!((r - half).abs() <= 1e-5 * (1.0 + half), "curve {c} ring {k}: radius {r}, half the width {half}");
                }
                assert!(n.dot(p - centre) > 0.99 * r, "curve {c} ring {k}: the normal is not radial outward");
            }
        }
        for &t in &f {
            let n = face_normal(&v, t);
            let normals: Vec3 = t.iter().map(|&i| v[i as usize].1).sum();
            assert!(n.dot(normals) > 0.0, "curve {c}: triangle {t:?} faces inward");
        }
    }
    assert!(joined >= 2 && open >= 2, "both kinds tested: {joined} joined, {open} open");
}

/// A ribbon is as wide as its curve, lies along the frames' normal (its
/// own normal is then the binormal, across the strip and the tangent), or
/// faces the view direction; its triangles face where its normals point.
#[test]
fn ribbons_have_the_width_and_face_the_view() {
    let (flat, counts, specs) = curves();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let (positions, velocities) = samples(&batch);
    let view = Vec3::new(0.3, -1.0, 0.5).normalize();
    for mesh in [Mesh::Ribbon { view: None }, Mesh::Ribbon { view: Some(view) }] {
        let file = MeshFile::new(mesh, MeshFormat::Ply { ascii: false }, &Varying, batch.layout(), |i| specs[i].returns_to_start());
        let (vertices, faces) = read_ply(&streamed(&batch, &file, usize::MAX));
        for (c, (v, f, _)) in per_curve(mesh, batch.layout(), &specs, &vertices, &faces).into_iter().enumerate() {
            let l = &batch.layout().curves[c];
            let rings = v.len() / 2;
            for k in 0..rings {
                let ((a, n), (b, m)) = (v[2 * k], v[2 * k + 1]);
                assert_eq!(n, m, "one normal across the strip");
                let side = a - b;
                if let Some((segment, t)) = l.param(k as u64) {
                    let w = Varying.width(c, segment, t);
                    assert!((side.length() - w).abs() <= 1e-5 * (1.0 + w), "curve {c} ring {k}: {} wide, not {w}", side.length());
                }
                // The strip's direction is the difference of two rounded
                // vertices: its error is their round-off over its length.
                let across = DIRECTION + 4.0 * f32::EPSILON * (1.0 + a.length()) / side.length();
                assert!(side.normalize().dot(n).abs() < across, "curve {c}: the normal is not across the strip");
                let at = (l.first_sample + k as u64) as usize;
                let (sample, tangent) = (positions[at], velocities[at].normalize());
                assert!((0.5 * (a + b) - sample).length() <= 1e-5 * (1.0 + sample.length()), "curve {c} ring {k}: not centred on its sample");
                assert!(tangent.dot(n).abs() < DIRECTION && tangent.dot(side.normalize()).abs() < across, "curve {c} ring {k}: the strip is not across the curve");
                if mesh == (Mesh::Ribbon { view: Some(view) }) {
                    assert!(n.dot(view) > 0.0, "curve {c}: the ribbon turns away from the view");
                    assert!(side.normalize().dot(view).abs() < across, "curve {c}: the strip is not across the view");
                }
            }
            // Where the samples resolve the bend (tangent and normal turn
            // less than 45° from ring to ring), every triangle faces the
            // way of its normals; a bend sharper than the sampling folds
            // the strip, as any polyline sweep does.
            let (mut checked, mut all) = (0, 0);
            for &t in &f {
                let (k, next) = (t[0] as usize / 2, (t[0] as usize / 2 + 1) % rings);
                let (at, at_next) = ((l.first_sample + k as u64) as usize, (l.first_sample + next as u64) as usize);
                let turn = velocities[at].normalize().dot(velocities[at_next].normalize()).min(v[2 * k].1.dot(v[2 * next].1));
                all += 1;
                if turn < std::f32::consts::FRAC_1_SQRT_2 {
                    continue;
                }
                checked += 1;
                assert!(face_normal(&v, t).dot(v[t[0] as usize].1) > 0.0, "curve {c}: triangle {t:?} faces against its normal");
            }
            assert!(checked * 10 >= all * 8, "curve {c}: only {checked} of {all} triangles resolved");
        }
    }
}

/// PLY (binary and ASCII) and OBJ give the same bytes at every chunk size
/// that holds each curve, and OBJ's vertices, normals and triangles are
/// PLY's.
#[test]
fn mesh_files_stream_the_same_bytes_and_agree() {
    let (flat, counts, specs) = curves();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let longest = batch.layout().curves.iter().map(|c| c.samples as usize).max().unwrap();
    for mesh in [Mesh::Tube { sides: 5 }, Mesh::Ribbon { view: None }] {
        let file = |format| MeshFile::new(mesh, format, &Varying, batch.layout(), |i| specs[i].returns_to_start());
        let mut whole = Vec::new();
        for format in [MeshFormat::Ply { ascii: false }, MeshFormat::Ply { ascii: true }, MeshFormat::Obj] {
            let encoder = file(format);
            let bytes = streamed(&batch, &encoder, usize::MAX);
            for chunk in [longest, 2 * longest + 3] {
                assert!(streamed(&batch, &encoder, chunk) == bytes, "{mesh:?} {format:?}: chunks of {chunk}");
            }
            // The encoder asks for the frames it needs: default options give the same bytes.
            let mut default = Vec::new();
            encode::write(&batch, &Engine::Cpu, &encoder, StreamOptions::DEFAULT, &mut default, &mut |_| {}).unwrap();
            assert!(default == bytes, "{mesh:?} {format:?}: without frames asked for");
            whole.push(bytes);
        }
        let (vertices, faces) = read_ply(&whole[0]);
        let obj = std::str::from_utf8(&whole[2]).unwrap();
        let numbers = |prefix: &str| -> Vec<Vec3> {
            obj.lines()
                .filter_map(|l| l.strip_prefix(prefix))
                .map(|l| {
                    let x: Vec<f32> = l.split(' ').map(|x| x.parse().unwrap()).collect();
                    Vec3::new(x[0], x[1], x[2])
                })
                .collect()
        };
        assert_eq!(numbers("v "), vertices.iter().map(|v| v.0).collect::<Vec<_>>(), "{mesh:?}: OBJ's vertices");
        assert_eq!(numbers("vn "), vertices.iter().map(|v| v.1).collect::<Vec<_>>(), "{mesh:?}: OBJ's normals");
        let obj_faces: Vec<[u32; 3]> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("f "))
            .map(|l| {
                let i: Vec<u32> = l.split(' ').map(|x| x.split_once("//").map(|(a, b)| (a.parse::<u32>().unwrap(), b.parse::<u32>().unwrap())).map(|(a, b)| if a == b { a - 1 } else { u32::MAX }).unwrap()).collect();
                [i[0], i[1], i[2]]
            })
            .collect();
        assert_eq!(obj_faces, faces, "{mesh:?}: OBJ's triangles");
    }
}

/// USD draws a curve with `normals` as a ribbon facing them: usda's
/// `--frames` normals are the normals of `--mesh ribbon`'s strips (the
/// frames' binormals in 3-D, +z in 2-D), so both give the same ribbon.
/// They were the frames' normals, which turned USD's strip 90° from the
/// mesh's (and a first fix, the binormals everywhere, stood 2-D curves'
/// strips up out of their plane; found by review).
#[test]
fn usda_normals_face_the_way_the_ribbon_mesh_does() {
    let (flat3, counts, specs) = curves();
    for dim in [2, 3] {
        let flat: Vec<f32> = flat3.chunks(3).flat_map(|p| p[..dim].to_vec()).collect();
        let source = FlatCurves::new(&flat, dim, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        let usda = encode::Usda::new(splajn::io::encode::UsdCurves::Linear, None).with_normals();
        let text = String::from_utf8(streamed(&batch, &usda, usize::MAX)).unwrap();
        let array = text.split("normal3f[] normals = [").nth(1).expect("normals authored").split(']').next().unwrap();
        let normals: Vec<Vec3> = array
            .split('(')
            .skip(1)
            .map(|item| {
                let v: Vec<f32> = item.split(')').next().unwrap().split(',').map(|x| x.trim().parse().unwrap()).collect();
                Vec3::new(v[0], v[1], v[2])
            })
            .collect();
        assert_eq!(normals.len() as u64, batch.layout().samples);
        let mesh = Mesh::Ribbon { view: None };
        let file = MeshFile::new(mesh, MeshFormat::Ply { ascii: false }, &Varying, batch.layout(), |i| specs[i].returns_to_start());
        let (vertices, faces) = read_ply(&streamed(&batch, &file, usize::MAX));
        for (c, (v, _, _)) in per_curve(mesh, batch.layout(), &specs, &vertices, &faces).into_iter().enumerate() {
            let first = batch.layout().curves[c].first_sample as usize;
            for k in 0..v.len() / 2 {
                let (n, usd) = (v[2 * k].1, normals[first + k]);
                assert!((n - usd).length() < DIRECTION, "{dim}-D curve {c} sample {k}: usda normal {usd}, the ribbon's {n}");
                if dim == 2 {
                    assert_eq!(usd, Vec3::Z, "a 2-D curve's ribbon lies in its plane");
                }
            }
        }
    }
}

/// A curve's mesh past its indices is one the encoder cannot hold, from
/// the layout alone, so that `--keep-going` leaves it out (found by
/// review: the header refused it, stopping the run): OBJ's u32 indices per
/// curve, PLY's int ones; the header gives the same error.
#[test]
fn a_mesh_past_its_indices_is_a_curve_the_format_cannot_hold() {
    use splajn::batch::CurveLayout;
    use splajn::io::widths::Constant;
    let curve = |first_sample, samples| CurveLayout { dim: 3, segments: 1, per_segment: samples as u32 - 1, first_sample, samples };
    let layout = Layout { curves: vec![curve(0, 9), curve(9, 5_000_001), curve(5_000_010, 2_100_000), curve(7_100_010, 4)], samples: 7_100_014, planned: false };
    let width = Constant(0.1);
    let tube = Mesh::Tube { sides: 1024 };
    let unheld = |format| {
        let file = MeshFile::new(tube, format, &width, &layout, |_| false);
        let mut header = Vec::new();
        let e = file.header(&layout, &mut header).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
        let limits: Vec<_> = encode::unheld(&file, &layout).map(|l| l.to_string()).collect();
        assert_eq!(e.to_string(), limits[0]);
        limits
    };
    // 1024 vertices a sample and the two caps.
    assert_eq!(unheld(MeshFormat::Obj), ["curve 1 has a mesh of 5120001026 vertices; a curve's u32 vertex indices reach at most 4294967296"]);
    assert_eq!(
        unheld(MeshFormat::Ply { ascii: false }),
        ["curve 1 has a mesh of 5120001026 vertices; PLY's int vertex indices reach at most 2147483647", "curve 2 has a mesh of 2150400002 vertices; PLY's int vertex indices reach at most 2147483647"]
    );
}

/// A view along the tangent gives the strip no direction across it: the
/// ribbon lies along the frames' normal then (its normal the binormal), as
/// docs/math.md#meshes says. The projection's round-off, made unit, lay
/// along the tangent, and the ribbon's two edges coincided (`--view 1,1,0`
/// on a curve heading along x + y).
#[test]
fn a_view_along_the_tangent_gives_the_binormal() {
    let t = Vec3::new(1.0, 1.0, 0.0).normalize();
    let frame = splajn::frames::Frame { tangent: t, normal: Vec3::Z, binormal: t.cross(Vec3::Z) };
    for view in [Vec3::new(1.0, 1.0, 0.0), Vec3::new(-2.0, -2.0, 0.0), t] {
        assert_eq!(splajn::mesh::ribbon_normal(&frame, Some(view)), frame.binormal, "view {view}");
    }
    // A view a little off the tangent is still faced.
    let n = splajn::mesh::ribbon_normal(&frame, Some(Vec3::new(1.0, 1.0, 1e-3)));
    assert!((n - Vec3::Z).length() < 1e-3, "{n}");
}
