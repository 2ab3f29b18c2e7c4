//! An adversarial search of docs/math.md#meshes's promises through the
//! library's `Mesh` directly, against checks written here: the counts of
//! the docs' table (written out again, not the crate's functions) for
//! every sample count 0 to 12, open and closed, tubes of 0 to 5000
//! sides (taken as 3 to 1024) and ribbons; every index below the vertex
//! count, no triangle repeating a vertex, every vertex used; tubes closed
//! surfaces (each directed edge once, its reverse once) with the Euler
//! characteristic of a sphere or a torus, ribbons a strip (interior edges
//! once each way); no NaN vertex or normal, unit normals; triangles
//! counter-clockwise seen from their normals (the geometric normal of
//! every triangle of non-negligible area within 90° of its vertices'),
//! on smooth curves, coincident samples, zero derivatives, zero width,
//! and ribbons facing a view along the tangent. Measured (release, the
//! commit that added it): 2520 meshes, 8.8 M triangles, nothing off the
//! docs; the worst facing cosine 0.447 (a 3-sided tube's triangle against
//! its vertices' normals, 120° apart), over the 68 000 triangles of
//! steps that turn the tangent by less than 30°.

mod common;

use common::Rng;
use glam::Vec3;
use splajn::frames::{rotation_minimizing_f32, Frame};
use splajn::mesh::{Mesh, Vertex};
use splajn::segment::Segment;
use std::collections::HashMap;

/// The docs' table: (vertices, triangles).
fn table(mesh: &Mesh, n: usize, closed: bool) -> (usize, usize) {
    if n < 2 {
        return (0, 0);
    }
    let joined = closed && n >= 4;
    let r = if joined { n - 1 } else { n };
    match mesh {
        Mesh::Ribbon { .. } => (2 * r, if joined { 2 * r } else { 2 * (r - 1) }),
        Mesh::Tube { sides } => {
            let s = (*sides).clamp(3, 1024) as usize;
            if joined {
                (s * r, 2 * s * r)
            } else {
                (s * n + 2, 2 * s * (n - 1) + 2 * s)
            }
        }
    }
}

/// The samples of a curve `kind` with `n` samples; closed ones return to
/// their start.
fn curve(r: &mut Rng, kind: usize, n: usize, closed: bool) -> (Vec<Vec3>, Vec<Vec3>) {
    let (a, b) = (r.point(3, 1.0), r.point(3, 1.0));
    let (ta, tb) = (r.point(3, 3.0), r.point(3, 3.0));
    let segs = [Segment::hermite(a, b, ta, tb), Segment::hermite(b, a, tb, ta)];
    let m = if closed { n.saturating_sub(1).max(1) } else { n };
    let (mut p, mut d) = (Vec::new(), Vec::new());
    for k in 0..n {
        let u = if closed { 2.0 * (k % m) as f64 / m as f64 } else { k as f64 / n.max(2).saturating_sub(1) as f64 };
        let (i, t) = if u >= 1.0 { (1, u - 1.0) } else { (0, u) };
        let t = t.min(1.0);
        p.push(segs[i].position(t).truncate().as_vec3());
        d.push(segs[i].velocity(t).truncate().as_vec3());
    }
    match kind {
        // Coincident samples with zero derivatives in the middle.
        1 if n > 4 => {
            for k in 2..4 {
                (p[k], d[k]) = (p[1], Vec3::ZERO);
            }
        }
        // Every sample the same point.
        2 => {
            for k in 0..n {
                (p[k], d[k]) = (p[0], Vec3::ZERO);
            }
        }
        // A straight line (as closed, a caller's error: not back at its start).
        3 => {
            for k in 0..n {
                (p[k], d[k]) = (Vec3::new(k as f32, 0.0, 0.0), Vec3::X);
            }
        }
        _ => {}
    }
    (p, d)
}

#[derive(Default)]
struct Worst {
    meshes: usize,
    triangles: usize,
    /// Most negative cosine between a triangle's geometric normal and its
    /// vertices' (1 is best).
    facing: f32,
    /// Triangles whose facing was checked.
    faced: usize,
}

#[allow(clippy::too_many_arguments)]
fn check(mesh: Mesh, p: &[Vec3], d: &[Vec3], width: f32, closed: bool, smooth: bool, w: &mut Worst, what: &str) {
    let n = p.len();
    let mut frames: Vec<Frame<Vec3>> = Vec::new();
    rotation_minimizing_f32(p, d, None, closed, &mut frames);
    // Resolved: no step turns the tangent by more than 30° (past that a
    // sweep may fold, docs/math.md#meshes).
    let smooth = smooth && frames.windows(2).all(|f| f[0].tangent.dot(f[1].tangent) > 0.866);
    let mut verts: Vec<Vertex> = Vec::new();
    mesh.for_each_vertex(p, &frames, |_| width, closed, |v| verts.push(v));
    let mut tris: Vec<[u32; 3]> = Vec::new();
    mesh.for_each_triangle(n, closed, |t| tris.push(t)).unwrap();
    let (nv, nt) = table(&mesh, n, closed);
    assert_eq!((verts.len(), tris.len()), (nv, nt), "{what}: counts for {n} samples");
    assert_eq!((mesh.vertices(n, closed), mesh.triangles(n, closed)), (nv, nt), "{what}: the header's counts");
    w.meshes += 1;
    w.triangles += nt;
    for (k, v) in verts.iter().enumerate() {
        let (q, m) = (Vec3::from(v.position), Vec3::from(v.normal));
        assert!(q.is_finite() && m.is_finite(), "{what}: vertex {k} {v:?}");
        assert!((m.length() - 1.0).abs() < 1e-5, "{what}: vertex {k}'s normal {m} is not unit");
    }
    let mut used = vec![false; nv];
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &tris {
        assert!(t.iter().all(|&i| (i as usize) < nv), "{what}: triangle {t:?} past {nv} vertices");
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "{what}: triangle {t:?} repeats a vertex");
        for k in 0..3 {
            used[t[k] as usize] = true;
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
        // Counter-clockwise seen from the normals.
        let [a, b, c] = t.map(|i| Vec3::from(verts[i as usize].position));
        let g = (b - a).cross(c - a);
        let scale = (b - a).length().max((c - a).length());
        if smooth && g.length() > 1e-3 * scale * scale {
            let m = t.iter().map(|&i| Vec3::from(verts[i as usize].normal)).sum::<Vec3>();
            let cos = g.normalize().dot(m.normalize_or_zero());
            assert!(cos > 0.0, "{what}: triangle {t:?} faces away from its normals ({cos})");
            w.facing = w.facing.min(cos);
            w.faced += 1;
        }
    }
    assert!(used.iter().all(|&u| u), "{what}: a vertex no triangle uses");
    let joined = closed && n >= 4;
    for (&(i, j), &c) in &edges {
        assert_eq!(c, 1, "{what}: edge {i}-{j} {c} times the same way");
        let back = edges.get(&(j, i)).copied().unwrap_or(0);
        if let Mesh::Tube { .. } = mesh {
            assert_eq!(back, 1, "{what}: edge {i}-{j} not crossed back: not a closed surface");
        }
    }
    if let Mesh::Tube { .. } = mesh {
        if nt > 0 {
            let euler = nv as i64 - (edges.len() / 2) as i64 + nt as i64;
            assert_eq!(euler, if joined { 0 } else { 2 }, "{what}: Euler characteristic");
        }
    }
}

#[test]
fn meshes_of_every_count_and_degenerate_input() {
    let mut r = Rng::new(0x3e5);
    let mut w = Worst { facing: 1.0, ..Worst::default() };
    let meshes = [Mesh::Ribbon { view: None }, Mesh::Ribbon { view: Some(Vec3::new(0.0, 0.0, 1.0)) }, Mesh::Ribbon { view: Some(Vec3::X) }, Mesh::Tube { sides: 0 }, Mesh::Tube { sides: 3 }, Mesh::Tube { sides: 7 }, Mesh::Tube { sides: 5000 }];
    for n in (0..=12usize).chain([40, 64]) {
        for closed in [false, true] {
            for kind in 0..4 {
                let (p, d) = curve(&mut r, kind, n, closed);
                for mesh in meshes {
                    for width in [0.0f32, 1e-3, 0.05] {
                        // Orientation is asserted where the sweep is smooth: a
                        // well-resolved curve (kind 0 and the line) of a thin
                        // width, not where the samples coincide.
                        let smooth = (kind == 0 && n >= 8 && width <= 1e-3 ) || (kind == 3 && !closed);
                        check(mesh, &p, &d, width, closed, smooth, &mut w, &format!("{mesh:?} kind {kind} n {n} closed {closed} width {width}"));
                    }
                }
            }
        }
    }
    eprintln!("meshes: {} meshes, {} triangles, worst facing cosine {:.3} of {} checked", w.meshes, w.triangles, w.facing, w.faced);
    assert!(w.meshes > 2000 && w.faced > 60_000 && w.facing > 0.0);
}

/// A ribbon whose view lies along the tangent falls back to the binormal:
/// no NaN, and it lies along the frames' normal as a ribbon without a view.
#[test]
fn a_view_along_the_tangent_gives_the_frames_ribbon() {
    let p: Vec<Vec3> = (0..6).map(|k| Vec3::new(k as f32, 0.0, 0.0)).collect();
    let d = vec![Vec3::X; 6];
    let mut frames = Vec::new();
    rotation_minimizing_f32(&p, &d, None, false, &mut frames);
    let collect = |mesh: Mesh| {
        let mut v = Vec::new();
        mesh.for_each_vertex(&p, &frames, |_| 0.5, false, |x| v.push(x));
        v
    };
    let (along, none) = (collect(Mesh::Ribbon { view: Some(Vec3::X * 3.0) }), collect(Mesh::Ribbon { view: None }));
    assert_eq!(along, none);
    // The strip is as wide as asked, across the tangent.
    for pair in none.chunks(2) {
        let (a, b) = (Vec3::from(pair[0].position), Vec3::from(pair[1].position));
        assert!(((a - b).length() - 0.5).abs() < 1e-6 && (a - b).dot(Vec3::X).abs() < 1e-6, "{pair:?}");
    }
}

/// A ribbon facing a view nearly along the tangent (just past the floor
/// where the binormal is taken): its normal is across the tangent to 10⁻⁶.
#[test]
fn a_view_nearly_along_the_tangent_gives_a_normal_across_it() {
    let mut r = Rng::new(0x71e);
    let mut worst = 0.0f32;
    for k in 0..2000 {
        let t = r.point(3, 1.0).truncate().normalize().as_vec3();
        let p: Vec<Vec3> = (0..3).map(|j| t * j as f32).collect();
        let d = vec![t; 3];
        let mut frames = Vec::new();
        rotation_minimizing_f32(&p, &d, None, false, &mut frames);
        let delta = 10f32.powf(r.range(-6.0, -2.0) as f32) * if k % 2 == 0 { 1.0 } else { -1.0 };
        let view = t + t.any_orthonormal_vector() * delta;
        let mut verts = Vec::new();
        Mesh::Ribbon { view: Some(view) }.for_each_vertex(&p, &frames, |_| 1.0, false, |v| verts.push(v));
        for (v, f) in verts.iter().zip(frames.iter().flat_map(|f| [f, f])) {
            let n = Vec3::from(v.normal);
            let e = n.dot(f.tangent).abs().max((n.length() - 1.0).abs());
            assert!(e <= 1e-6, "view {view:?} (off the tangent by {delta:e}): the ribbon's normal {n:?} is {e:e} off unit and across {:?}", f.tangent);
            worst = worst.max(e);
        }
    }
    eprintln!("ribbon normals for views near the tangent: across it to {worst:.1e}");
}
