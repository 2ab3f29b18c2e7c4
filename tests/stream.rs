//! The streamed output of every format is byte-identical to the output of
//! the batch evaluated whole through the per-curve API, whatever the chunk
//! size: chunks of one sample split every curve into pieces and sections.

use glam::Vec4;
use splajn::batch::{Batch, Engine, FlatCurves, Spec, Specs, StreamOptions, CHUNK_SAMPLES};
use splajn::io::encode::{self, Encoder, Precision, UsdCurves};
use splajn::io::hair::HairFile;
use splajn::io::widths::Widths;
use splajn::io::output::Tessellation;
use splajn::table::SegmentTable;
use splajn::workload::walk;
use splajn::{cpu, CardinalEnds, Curve, EndCondition, GlobalEnds, Parametrization, Plan, Points, Spline, Tcb, TcbParams};

/// Strands of every kind, a few long, 3-D, with per-point attributes.
fn strands() -> (Vec<f32>, Vec<u32>, Vec<Spec>) {
    let kinds = [
        Spline::CATMULL_ROM,
        Spline::Global(GlobalEnds::both(EndCondition::NotAKnot)),
        Spline::Cardinal { tension: 0.4, ends: CardinalEnds::Closed, parametrization: Parametrization::Uniform },
        Spline::KochanekBartels { params: TcbParams::Uniform(Tcb::new(0.1, -0.2, 0.3)), ends: CardinalEnds::Relaxed },
        Spline::Cardinal { tension: -0.5, ends: CardinalEnds::Open, parametrization: Parametrization::Uniform },
    ];
    let (mut flat, mut counts, mut specs) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..40 {
        let n = if i % 13 == 4 { 300 } else { 4 + i % 7 };
        for p in walk(n, 100 + i as u64) {
            flat.extend(p.to_array()[..3].iter().map(|&x| x as f32));
        }
        counts.push(n as u32);
        specs.push(Spec { spline: kinds[i % kinds.len()].clone(), sampling: Plan::uniform(1 + (i % 4) as u32 * 5).unwrap(), normal: None });
    }
    (flat, counts, specs)
}

/// Every format the command writes, with and without derivatives.
fn encoders<'a>(hair: &'a HairFile) -> Vec<(String, Box<dyn Encoder + 'a>, bool)> {
    let mut v: Vec<(String, Box<dyn Encoder>, bool)> = Vec::new();
    for d in [false, true] {
        v.push((format!("csv {d}"), Box::new(encode::Csv { derivatives: d, second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 }), d));
        v.push((format!("json {d}"), Box::new(encode::Json { derivatives: d, second_derivatives: false, frames: false, widths: None, precision: Precision::F32 }), d));
        v.push((format!("bin {d}"), Box::new(encode::Bin { derivatives: d, second_derivatives: false, frames: false, widths: None, precision: Precision::F32 }), d));
    }
    v.push(("ply".into(), Box::new(encode::Ply { ascii: false, widths: None }), false));
    v.push(("ply ascii".into(), Box::new(encode::Ply { ascii: true, widths: None }), false));
    v.push(("obj".into(), Box::new(encode::Obj::default()), false));
    v.push(("hair".into(), Box::new(encode::Hair::new(Some(hair), (0, false))), false));
    // The strands' thickness as widths, from an encoder that lives as long.
    let widths: &'a dyn Widths = Box::leak(Box::new(encode::Hair::new(Some(hair), (0, false))));
    v.push(("usda".into(), Box::new(encode::Usda::new(UsdCurves::Linear, Some(widths))), false));
    for d in [false, true] {
        v.push((format!("csv widths {d}"), Box::new(encode::Csv { derivatives: d, second_derivatives: false, frames: false, widths: Some(widths), first_curve: 0, columns: 0, precision: Precision::F32 }), d));
        v.push((format!("json widths {d}"), Box::new(encode::Json { derivatives: d, second_derivatives: false, frames: false, widths: Some(widths), precision: Precision::F32 }), d));
        v.push((format!("bin widths {d}"), Box::new(encode::Bin { derivatives: d, second_derivatives: false, frames: false, widths: Some(widths), precision: Precision::F32 }), d));
    }
    v.push(("ply widths".into(), Box::new(encode::Ply { ascii: false, widths: Some(widths) }), false));
    v.push(("ply ascii widths".into(), Box::new(encode::Ply { ascii: true, widths: Some(widths) }), false));
    v
}

/// The formats that work from the f64 segments: f64 numbers, exact USD curves.
fn segment_encoders<'a>(hair: &'a HairFile) -> Vec<(String, Box<dyn Encoder + 'a>, bool)> {
    let mut v: Vec<(String, Box<dyn Encoder>, bool)> = Vec::new();
    for d in [false, true] {
        v.push((format!("csv f64 {d}"), Box::new(encode::Csv { derivatives: d, second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F64 }), d));
        v.push((format!("json f64 {d}"), Box::new(encode::Json { derivatives: d, second_derivatives: false, frames: false, widths: None, precision: Precision::F64 }), d));
        v.push((format!("bin f64 {d}"), Box::new(encode::Bin { derivatives: d, second_derivatives: false, frames: false, widths: None, precision: Precision::F64 }), d));
    }
    let widths: &'a dyn Widths = Box::leak(Box::new(encode::Hair::new(Some(hair), (0, false))));
    for curves in [UsdCurves::Bezier, UsdCurves::CatmullRom] {
        v.push((format!("usda {curves:?}"), Box::new(encode::Usda::new(curves, Some(widths))), false));
    }
    v.push(("bin f64 widths".into(), Box::new(encode::Bin { derivatives: true, second_derivatives: false, frames: false, widths: Some(widths), precision: Precision::F64 }), true));
    v.push(("csv f64 widths".into(), Box::new(encode::Csv { derivatives: false, second_derivatives: false, frames: false, widths: Some(widths), first_curve: 0, columns: 0, precision: Precision::F64 }), false));
    v
}

fn hair_of(flat: &[f32], counts: &[u32]) -> HairFile {
    let n: usize = counts.iter().map(|&c| c as usize).sum();
    HairFile {
        strand_points: counts.to_vec(),
        points: flat.chunks(3).map(|p| [p[0], p[1], p[2]]).collect(),
        thickness: Some((0..n).map(|i| 0.01 + (i % 17) as f32 * 0.001).collect()),
        transparency: Some((0..n).map(|i| (i % 5) as f32 * 0.2).collect()),
        colors: Some((0..n).map(|i| [(i % 3) as f32 * 0.5, 0.25, (i % 7) as f32 / 7.0]).collect()),
        default_segments: 0,
        default_thickness: 0.02,
        default_transparency: 0.0,
        default_color: [0.5, 0.4, 0.3],
        info: [7; 88],
    }
}

#[test]
fn every_format_streams_the_same_bytes_as_the_whole_batch() {
    let (flat, counts, specs) = strands();
    let hair = hair_of(&flat, &counts);

    // The whole batch through the per-curve API.
    let mut at = 0;
    let curves: Vec<Curve> = counts
        .iter()
        .zip(&specs)
        .map(|(&c, s)| {
            let rows: Vec<Vec<f64>> = flat[at * 3..(at + c as usize) * 3].chunks(3).map(|p| p.iter().map(|&x| f64::from(x)).collect()).collect();
            at += c as usize;
            s.spline.build(&Points::from_rows(&rows).unwrap()).unwrap()
        })
        .collect();
    let table = SegmentTable::from_curves(curves.iter().zip(specs.iter().map(|s| s.sampling.uniform_sampling().unwrap()))).unwrap();
    let mut pos = vec![Vec4::ZERO; table.samples];
    let mut vel = vec![Vec4::ZERO; table.samples];
    cpu::evaluate(&table, &mut pos, Some(&mut vel)).unwrap();

    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    for (name, encoder, d) in encoders(&hair) {
        let tess = Tessellation { table: &table, positions: &pos, velocities: d.then_some(&vel[..]) };
        let mut whole = Vec::new();
        tess.write(encoder.as_ref(), &mut whole).unwrap();
        for chunk in [1, 7, 100, CHUNK_SAMPLES, usize::MAX] {
            let options = StreamOptions { evaluate: true, derivatives: d, second_derivatives: false, frames: false, sections: 1, chunk_samples: chunk, segments: false, spans: false };
            let mut streamed = Vec::new();
            encode::write(&batch, &Engine::Cpu, encoder.as_ref(), options, &mut streamed, &mut |_| {}).unwrap();
            assert!(streamed == whole, "{name}, chunks of {chunk}: {} bytes streamed, {} whole", streamed.len(), whole.len());
        }
        // The bytes hold the samples: the bin body is the positions (and derivatives) packed.
        if name.starts_with("bin") {
            let body = &whole[16 + 8 * counts.len()..];
            let c0 = &table.curves[0];
            let want: Vec<u8> = pos[..c0.samples].iter().flat_map(|p| p.to_array()[..3].iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>()).collect();
            assert_eq!(&body[..want.len()], &want[..]);
        }
    }
}

/// The bytes of `batch` through `encoder` in chunks of `chunk` samples.
fn streamed(batch: &Batch<'_>, encoder: &dyn Encoder, derivatives: bool, chunk: usize) -> Vec<u8> {
    let options = StreamOptions { evaluate: true, derivatives, second_derivatives: false, frames: false, sections: 1, chunk_samples: chunk, segments: false, spans: false };
    let mut out = Vec::new();
    encode::write(batch, &Engine::Cpu, encoder, options, &mut out, &mut |_| {}).unwrap();
    out
}

/// The formats built from the f64 segments give the same bytes whatever
/// the chunks (long curves split into rows and parts of rows included),
/// and their numbers are the f64 segments' (the f64 reference).
#[test]
fn segment_formats_stream_the_same_bytes_at_every_chunk_size() {
    let (flat, counts, mut specs) = strands();
    // Non-uniform curves too: their derivatives are divided by the spans.
    for (i, s) in specs.iter_mut().enumerate() {
        match i % 6 {
            1 => s.spline = Spline::CENTRIPETAL_CATMULL_ROM,
            3 => s.spline = Spline::GlobalKnots { ends: GlobalEnds::NATURAL, knots: splajn::Knots::Spacing(Parametrization::CHORDAL) },
            _ => {}
        }
    }
    let hair = hair_of(&flat, &counts);
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    for (name, encoder, d) in segment_encoders(&hair) {
        let run = |chunk: usize| streamed(&batch, encoder.as_ref(), d, chunk);
        let whole = run(usize::MAX);
        for chunk in [1, 7, 100, CHUNK_SAMPLES] {
            assert!(run(chunk) == whole, "{name}, chunks of {chunk}");
        }
        if name == "bin f64 false" {
            // The first curve's first and last samples: its end points, in f64.
            let c0: Vec<f64> = flat[..3 * counts[0] as usize].iter().map(|&x| f64::from(x)).collect();
            let first = specs[0].spline.build(&Points::from_rows(&c0.chunks(3).map(|p| p.to_vec()).collect::<Vec<_>>()).unwrap()).unwrap();
            let (want, _) = first.sample_plan(&specs[0].sampling).unwrap();
            let body = &whole[16 + 8 * counts.len()..];
            let got: Vec<f64> = body[..24 * want.len()].chunks(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect();
            let want: Vec<f64> = want.iter().flat_map(|p| p.to_array()[..3].to_vec()).collect();
            assert_eq!(got, want);
        }
        if name == "bin f64 true" {
            // Curve 1 is centripetal: its derivatives are in u, each segment's
            // derivative in t over the segment's chord length to the ½.
            let at = |c: usize| 3 * counts[..c].iter().map(|&n| n as usize).sum::<usize>();
            let rows: Vec<Vec<f64>> = flat[at(1)..at(2)].chunks(3).map(|p| p.iter().map(|&x| f64::from(x)).collect()).collect();
            let points = Points::from_rows(&rows).unwrap();
            let curve = specs[1].spline.build(&points).unwrap();
            let (_, vel) = curve.sample_plan(&specs[1].sampling).unwrap();
            let n0 = batch.layout().curves[0].samples as usize;
            let n1 = vel.len();
            let start = 16 + 8 * counts.len() + 8 * 2 * 3 * n0 + 8 * 3 * n1;
            let got: Vec<f64> = whole[start..start + 24 * n1].chunks(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect();
            let v = points.as_slice();
            let per = specs[1].sampling.uniform_sampling().unwrap().per_segment() as usize;
            for (k, d) in vel.iter().enumerate() {
                let i = (k / per).min(curve.segment_count() - 1);
                let span = (v[i + 1] - v[i]).length().sqrt();
                for c in 0..3 {
                    assert!((got[3 * k + c] - d[c] / span).abs() <= 1e-12 * d.abs().max_element().max(1.0), "sample {k}");
                }
            }
        }
    }
}

/// The JSON output parses, and its numbers read back as the f32 samples.
#[test]
fn streamed_json_parses_and_holds_the_samples() {
    let (flat, counts, specs) = strands();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let mut pos = vec![Vec4::ZERO; batch.layout().samples as usize];
    batch.evaluate(&mut pos, None).unwrap();
    let mut out = Vec::new();
    let options = StreamOptions { chunk_samples: 50, ..StreamOptions::DEFAULT };
    encode::write(&batch, &Engine::Cpu, &encode::Json { derivatives: false, second_derivatives: false, frames: false, widths: None, precision: Precision::F32 }, options, &mut out, &mut |_| {}).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let got: Vec<f32> = v["curves"].as_array().unwrap().iter().flat_map(|c| c["positions"].as_array().unwrap().iter().flat_map(|p| p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<_>>())).collect();
    let want: Vec<f32> = pos.iter().flat_map(|p| p.to_array()[..3].to_vec()).collect();
    assert_eq!(got, want);
}

/// `Batch::keep_going` leaves invalid curves out in place: they keep their
/// index with no samples, every valid curve's samples are those of a
/// batch of the valid curves alone, and every format still streams.
#[test]
fn keep_going_leaves_invalid_curves_out_in_place() {
    let (mut flat, counts, specs) = strands();
    // Curve 3: a NaN point; curve 17: one far too large for f32 samples.
    let at = |c: usize| 3 * counts[..c].iter().map(|&n| n as usize).sum::<usize>();
    flat[at(3) + 4] = f32::NAN;
    flat[at(17)] = 3e38;
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    assert!(Batch::new(&source).is_ok(), "the layout alone does not see bad points");
    let (batch, failures) = Batch::keep_going(&source).unwrap();
    assert_eq!(failures.iter().map(|f| f.curve).collect::<Vec<_>>(), vec![3, 17]);
    assert!(failures[0].error.to_string().starts_with("curve 3: point 1 has a non-finite coordinate"), "{}", failures[0].error);
    assert!(failures[1].error.to_string().starts_with("curve 17: segment"), "{}", failures[1].error);
    let layout = batch.layout();
    assert_eq!(layout.curves.len(), counts.len());
    assert!(layout.curves[3].samples == 0 && layout.curves[17].samples == 0);

    // The valid curves alone, as their own batch.
    let keep: Vec<usize> = (0..counts.len()).filter(|c| ![3, 17].contains(c)).collect();
    let (mut flat_ok, mut counts_ok, mut specs_ok) = (Vec::new(), Vec::new(), Vec::new());
    for &c in &keep {
        flat_ok.extend_from_slice(&flat[at(c)..at(c + 1)]);
        counts_ok.push(counts[c]);
        specs_ok.push(specs[c].clone());
    }
    let alone = FlatCurves::new(&flat_ok, 3, &counts_ok, Specs::PerCurve(&specs_ok)).unwrap();
    let alone = Batch::new(&alone).unwrap();
    let mut want = vec![Vec4::ZERO; alone.layout().samples as usize];
    alone.evaluate(&mut want, None).unwrap();
    let mut got = vec![Vec4::ZERO; layout.samples as usize];
    batch.evaluate(&mut got, None).unwrap();
    assert!(got == want);

    let hair = hair_of(&flat, &counts);
    for (name, encoder, d) in encoders(&hair).into_iter().chain(segment_encoders(&hair)) {
        let run = |chunk: usize| streamed(&batch, encoder.as_ref(), d, chunk);
        let whole = run(usize::MAX);
        assert!(run(7) == whole, "{name}");
        if name == "usda" {
            let text = String::from_utf8(whole).unwrap();
            assert!(text.contains("points = [\n        ("), "no comma before the first point");
            assert_eq!(text.matches("\n        (").count(), keep.len(), "one line per written curve");
        }
    }
}

/// Every sampling plan, with first and second derivatives, streams the
/// same bytes at every chunk size: rows of `at` samples, arc-length rows
/// split into parts, and zero-sample rows crossing chunk boundaries.
#[test]
fn sampling_plans_stream_the_same_bytes_at_every_chunk_size() {
    let (flat, counts, _) = strands();
    let plans = [Plan::arc_length(40).unwrap(), Plan::spacing(0.3).unwrap(), Plan::at(vec![2.5, 0.0, 1.0, 1.75]).unwrap(), Plan::uniform(3).unwrap(), Plan::arc_length(2).unwrap(), Plan::tolerance(0.003, 64).unwrap()];
    let specs: Vec<Spec> = (0..counts.len()).map(|i| Spec { spline: Spline::CATMULL_ROM, sampling: plans[i % plans.len()].clone(), normal: None }).collect();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let encoders: Vec<(&str, Box<dyn Encoder>)> = vec![
        ("csv", Box::new(encode::Csv { derivatives: true, second_derivatives: true, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 })),
        ("json", Box::new(encode::Json { derivatives: true, second_derivatives: true, frames: false, widths: None, precision: Precision::F32 })),
        ("bin", Box::new(encode::Bin { derivatives: true, second_derivatives: true, frames: false, widths: None, precision: Precision::F32 })),
        ("csv f64", Box::new(encode::Csv { derivatives: true, second_derivatives: true, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F64 })),
        ("usda", Box::new(encode::Usda::new(UsdCurves::Linear, None))),
    ];
    for (name, encoder) in &encoders {
        let mut first: Option<Vec<u8>> = None;
        for chunk in [1, 7, 100, CHUNK_SAMPLES, usize::MAX] {
            let needs = encoder.needs();
            let options = StreamOptions { evaluate: needs.evaluate, derivatives: true, second_derivatives: needs.evaluate, frames: false, sections: 1, chunk_samples: chunk, segments: needs.segments, spans: needs.spans };
            let mut out = Vec::new();
            encode::write(&batch, &Engine::Cpu, encoder.as_ref(), options, &mut out, &mut |_| {}).unwrap();
            match &first {
                None => first = Some(out),
                Some(f) => assert!(f == &out, "{name}, chunks of {chunk}: {} bytes, {} at chunks of 1", out.len(), f.len()),
            }
        }
    }
}

/// The progress `write` reports adds up to the batch's samples, each
/// counted once, whatever the chunks and sections: a long curve's pieces
/// come once a section (bin with derivatives and frames has three, json
/// six), and
/// were counted each time (a progress bar ended at 87596647/44000020).
#[test]
fn progress_counts_every_sample_once() {
    let (flat, counts, specs) = strands();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let hair = hair_of(&flat, &counts);
    let bin = encode::Bin { derivatives: true, second_derivatives: false, frames: true, widths: None, precision: Precision::F32 };
    let json = encode::Json { derivatives: true, second_derivatives: false, frames: true, widths: None, precision: Precision::F32 };
    assert_eq!((bin.sections(), json.sections()), (3, 6));
    let mut all: Vec<(String, Box<dyn Encoder>, bool)> = encoders(&hair);
    all.push(("bin frames".into(), Box::new(bin), true));
    all.push(("json frames".into(), Box::new(json), true));
    for (name, encoder, d) in &all {
        for chunk in [1, 7, 100, CHUNK_SAMPLES] {
            let options = StreamOptions { derivatives: *d, frames: name.contains("frames"), chunk_samples: chunk, ..StreamOptions::DEFAULT };
            let mut counted = 0u64;
            encode::write(&batch, &Engine::Cpu, encoder.as_ref(), options, &mut std::io::sink(), &mut |n| counted += n).unwrap();
            assert_eq!(counted, batch.layout().samples, "{name}, chunks of {chunk}");
        }
    }
}

/// Frames stream the same bytes at every chunk size: curves longer than
/// a chunk (in pieces, down to one sample) carry their frames' state from
/// piece to piece, closed ones their closing twist, in csv and in bin's
/// sections; and meshes, which are built from them.
#[test]
fn frames_stream_the_same_bytes_at_every_chunk_size() {
    let (flat, counts, specs) = strands();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let longest = batch.layout().curves.iter().map(|c| c.samples as usize).max().unwrap();
    assert!(specs.iter().zip(batch.layout().curves.iter()).any(|(s, c)| s.returns_to_start() && c.samples as usize > 100), "a long closed curve");
    let options = |chunk, derivatives| StreamOptions { frames: true, derivatives, chunk_samples: chunk, ..StreamOptions::DEFAULT };
    let csv = encode::Csv { derivatives: false, second_derivatives: false, frames: true, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 };
    let bin = encode::Bin { derivatives: true, second_derivatives: false, frames: true, widths: None, precision: Precision::F32 };
    let hair = hair_of(&flat, &counts);
    let thickness = encode::Hair::new(Some(&hair), (0, false));
    let usda = encode::Usda::new(UsdCurves::Linear, Some(&thickness)).with_normals();
    for (encoder, derivatives) in [(&csv as &dyn Encoder, false), (&bin, true), (&usda, false)] {
        let run = |chunk| {
            let mut out = Vec::new();
            encode::write(&batch, &Engine::Cpu, encoder, options(chunk, derivatives), &mut out, &mut |_| {}).map(|()| out)
        };
        let whole = run(usize::MAX).unwrap();
        for chunk in [1, 7, 100, longest - 1, longest, 2 * longest + 1, CHUNK_SAMPLES] {
            assert!(run(chunk).unwrap() == whole, "chunks of {chunk}");
        }
    }
    // Meshes too, a long curve's piece by piece.
    let widths = splajn::io::widths::Constant(0.01);
    for mesh in [splajn::mesh::Mesh::Tube { sides: 4 }, splajn::mesh::Mesh::Ribbon { view: None }] {
        for format in [splajn::io::meshes::MeshFormat::Obj, splajn::io::meshes::MeshFormat::Ply { ascii: false }] {
            let file = splajn::io::meshes::MeshFile::new(mesh, format, &widths, batch.layout(), |i| specs[i].returns_to_start());
            let run = |chunk| {
                let mut out = Vec::new();
                encode::write(&batch, &Engine::Cpu, &file, options(chunk, false), &mut out, &mut |_| {}).unwrap();
                out
            };
            let whole = run(usize::MAX);
            for chunk in [1, 7, longest - 1, CHUNK_SAMPLES] {
                let got = run(chunk);
                assert!(got == whole, "{mesh:?} {format:?}: chunks of {chunk}");
            }
        }
    }
}

/// The batch's sample count, positions and frames by `Batch::evaluate_frames`.
fn evaluate_frames(batch: &Batch<'_>) -> (usize, Vec<Vec4>, Vec<splajn::frames::Frame<glam::Vec3>>) {
    let n = batch.layout().samples as usize;
    let zero = splajn::frames::Frame { tangent: glam::Vec3::ZERO, normal: glam::Vec3::ZERO, binormal: glam::Vec3::ZERO };
    let (mut pos, mut frames) = (vec![Vec4::ZERO; n], vec![zero; n]);
    batch.evaluate_frames(&mut pos, &mut frames).unwrap();
    (n, pos, frames)
}

/// `Batch::evaluate_frames` writes the positions `Batch::evaluate` writes
/// and the frames the stream gives, bit for bit: whole curves in chunks,
/// long ones whole, closed ones turned.
#[test]
fn evaluate_frames_has_the_streams_frames() {
    let (flat, counts, specs) = strands();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let (n, mut pos, frames) = evaluate_frames(&batch);
    let mut want_pos = vec![Vec4::ZERO; n];
    batch.evaluate(&mut want_pos, None).unwrap();
    assert!(pos == want_pos, "positions");
    let mut want = Vec::new();
    let options = StreamOptions { frames: true, ..StreamOptions::DEFAULT };
    batch.stream(&Engine::Cpu, options, |p| Ok::<_, std::convert::Infallible>(p.frames.unwrap().to_vec()), |f| {
        want.extend(f);
        Ok(())
    }).unwrap();
    let bits = |f: &splajn::frames::Frame<glam::Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array().map(f32::to_bits));
    assert_eq!(want.len(), n);
    for (k, (a, b)) in frames.iter().zip(&want).enumerate() {
        assert_eq!(bits(a), bits(b), "sample {k}");
    }
    let mut short = frames[..n - 1].to_vec();
    assert!(batch.evaluate_frames(&mut pos, &mut short).is_err(), "a frames slice of the wrong size");
}

/// Open curves of one length are framed in vector lanes, eight at a time
/// (sixteen with AVX-512: the run of 11 below takes sixteen lanes there);
/// a shorter run (the end of a chunk or of the batch) fills the other
/// lanes with its first curve. Each curve's frames are the bits of it
/// framed alone, given normals included.
#[test]
fn frames_of_runs_of_curves_have_the_bits_of_one_curve_at_a_time() {
    // 11 curves of one length (8 + 3 in eight lanes), then one of another, then 2 more, then
    // one longer than a chunk (evaluated and framed whole).
    let counts: Vec<u32> = [6u32; 11].into_iter().chain([9]).chain([6, 6]).chain([(CHUNK_SAMPLES / 4 + 100) as u32]).collect();
    let mut flat = Vec::new();
    for (i, &n) in counts.iter().enumerate() {
        flat.extend(walk(n as usize, 7 + i as u64).iter().flat_map(|p| p.to_array()[..3].to_vec()).map(|x| x as f32));
    }
    let specs: Vec<Spec> = (0..counts.len()).map(|i| Spec { spline: Spline::CATMULL_ROM, sampling: Plan::uniform(4).unwrap(), normal: (i % 5 == 4).then_some(glam::DVec3::new(0.2, -1.0, 0.4)) }).collect();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let (n, pos, frames) = evaluate_frames(&batch);
    let (mut p, mut v) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
    batch.evaluate(&mut p, Some(&mut v)).unwrap();
    assert!(pos == p, "positions");
    let bits = |f: &splajn::frames::Frame<glam::Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array().map(f32::to_bits));
    for (c, l) in batch.layout().curves.iter().enumerate() {
        let r = l.first_sample as usize..(l.first_sample + l.samples) as usize;
        let x: Vec<glam::Vec3> = p[r.clone()].iter().map(|q| q.truncate()).collect();
        let d: Vec<glam::Vec3> = v[r.clone()].iter().map(|q| q.truncate()).collect();
        let mut one = Vec::new();
        splajn::frames::rotation_minimizing_f32(&x, &d, specs[c].unit_normal().unwrap().map(|n| n.as_vec3()), false, &mut one);
        for (k, (a, b)) in frames[r].iter().zip(&one).enumerate() {
            assert_eq!(bits(a), bits(b), "curve {c}, sample {k}");
        }
    }
}

/// Runs of nine to sixteen open curves of one length are framed in
/// sixteen lanes where the processor has AVX-512 (`frames::lanes()`), a
/// run of more than sixteen sixteen and the rest, and every run cut short
/// by a chunk's end pads its lanes with its first curve: through
/// `Batch::evaluate_frames` and the stream's frames at chunk sizes that
/// cut the runs anywhere, each curve's frames are the bits of it framed
/// alone, with given normals, a closed curve of the same sample count
/// and a curve left out (`Batch::keep_going`) inside runs.
#[test]
fn runs_of_nine_to_sixteen_curves_have_the_bits_of_one_curve_at_a_time() {
    // (points, closed): six points open and five closed are 21 samples.
    let mut curves: Vec<(usize, bool)> = Vec::new();
    for run in 9..=17 {
        curves.extend(std::iter::repeat_n((6, false), run));
        curves.push((9, false));
    }
    let closed_at = curves.len() + 6;
    curves.extend(std::iter::repeat_n((6, false), 6).chain([(5, true)]).chain(std::iter::repeat_n((6, false), 12)));
    curves.push((9, false));
    let left_out = curves.len() + 5;
    curves.extend(std::iter::repeat_n((6, false), 13));
    curves.push((9, false));
    curves.extend(std::iter::repeat_n((6, false), 33));
    let counts: Vec<u32> = curves.iter().map(|&(n, _)| n as u32).collect();
    let mut flat = Vec::new();
    for (i, &n) in counts.iter().enumerate() {
        flat.extend(walk(n as usize, 900 + i as u64).iter().flat_map(|p| p.to_array()[..3].to_vec()).map(|x| x as f32));
    }
    let at = 3 * counts[..left_out].iter().map(|&n| n as usize).sum::<usize>();
    flat[at + 4] = f32::NAN;
    let closed = Spline::Cardinal { tension: 0.0, ends: CardinalEnds::Closed, parametrization: Parametrization::Uniform };
    let specs: Vec<Spec> = curves
        .iter()
        .enumerate()
        .map(|(i, &(_, c))| Spec {
            spline: if c { closed.clone() } else { Spline::CATMULL_ROM },
            sampling: Plan::uniform(4).unwrap(),
            normal: match i % 5 {
                1 => Some(glam::DVec3::new(0.2, -1.0, 0.4)),
                3 => Some(glam::DVec3::new(0.0, 0.0, 1e300)),
                _ => None,
            },
        })
        .collect();
    let source = FlatCurves::new(&flat, 3, &counts, Specs::PerCurve(&specs)).unwrap();
    let (batch, failures) = Batch::keep_going(&source).unwrap();
    assert_eq!(failures.iter().map(|f| f.curve).collect::<Vec<_>>(), vec![left_out]);
    let layout = batch.layout();
    assert!(specs[closed_at].returns_to_start() && layout.curves[closed_at].samples == layout.curves[0].samples, "a closed curve inside a run");
    assert_eq!(layout.curves[left_out].samples, 0);
    let n = layout.samples as usize;
    let (mut p, mut v) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
    batch.evaluate(&mut p, Some(&mut v)).unwrap();
    let bits = |f: &splajn::frames::Frame<glam::Vec3>| [f.tangent, f.normal, f.binormal].map(|v| v.to_array().map(f32::to_bits));
    let mut want = Vec::with_capacity(n);
    for (c, l) in layout.curves.iter().enumerate() {
        let r = l.first_sample as usize..(l.first_sample + l.samples) as usize;
        let x: Vec<glam::Vec3> = p[r.clone()].iter().map(|q| q.truncate()).collect();
        let d: Vec<glam::Vec3> = v[r].iter().map(|q| q.truncate()).collect();
        let mut one = Vec::new();
        splajn::frames::rotation_minimizing_f32(&x, &d, specs[c].unit_normal().unwrap().map(|n| n.as_vec3()), specs[c].returns_to_start(), &mut one);
        want.extend(one);
    }
    assert_eq!(want.len(), n);
    let check = |got: &[splajn::frames::Frame<glam::Vec3>], what: &str| {
        assert_eq!(got.len(), n, "{what}");
        for (c, l) in layout.curves.iter().enumerate() {
            for k in l.first_sample as usize..(l.first_sample + l.samples) as usize {
                assert_eq!(bits(&got[k]), bits(&want[k]), "{what}: curve {c}, sample {}", k - l.first_sample as usize);
            }
        }
    };
    let (_, pos, frames) = evaluate_frames(&batch);
    assert!(pos == p, "positions");
    check(&frames, "evaluate_frames");
    let len = layout.curves[0].samples as usize;
    let mut chunks = vec![7, 100, CHUNK_SAMPLES, usize::MAX];
    chunks.extend((1..=17).map(|k| k * len));
    chunks.extend([9 * len + 5, 12 * len + len / 2, 16 * len - 1]);
    for chunk in chunks {
        let mut got = Vec::new();
        let options = StreamOptions { frames: true, chunk_samples: chunk, ..StreamOptions::DEFAULT };
        batch.stream(&Engine::Cpu, options, |p| Ok::<_, std::convert::Infallible>(p.frames.unwrap().to_vec()), |f| {
            got.extend(f);
            Ok(())
        }).unwrap();
        check(&got, &format!("chunks of {chunk}"));
    }
}

/// `Encoder::least_bytes`, which the command checks the destination's
/// room against before the work: bin's is its exact size, csv's and
/// json's a lower bound, for every combination of what they carry.
#[test]
fn least_bytes_is_bin_s_size_and_bounds_the_text_formats() {
    let widths = splajn::io::widths::Constant::new(0.25).unwrap();
    for dim in [2, 3, 4] {
        let flat: Vec<f32> = walk(40, 5).iter().flat_map(|p| p.to_array()[..dim].to_vec()).map(|x| x as f32).collect();
        let counts = [7u32, 2, 31];
        let specs = [Spec::new(Spline::CATMULL_ROM, Plan::uniform(5).unwrap()), Spec::new(Spline::CATMULL_ROM, Plan::arc_length(9).unwrap()), Spec::new(Spline::Global(GlobalEnds::NATURAL), Plan::uniform(3).unwrap())];
        let source = FlatCurves::new(&flat, dim, &counts, Specs::PerCurve(&specs)).unwrap();
        let batch = Batch::new(&source).unwrap();
        for bits in 0..32u32 {
            let (d, d2, frames, w, f64) = (bits & 1 != 0, bits & 2 != 0, bits & 4 != 0, bits & 8 != 0, bits & 16 != 0);
            let precision = if f64 { Precision::F64 } else { Precision::F32 };
            if frames && (f64 || dim == 4) {
                continue; // frames are the f32 samples' (and of 2-D or 3-D curves)
            }
            let w = w.then_some(&widths as &dyn Widths);
            let csv = encode::Csv { derivatives: d, second_derivatives: d2, frames, widths: w, first_curve: 0, columns: 0, precision };
            let json = encode::Json { derivatives: d, second_derivatives: d2, frames, widths: w, precision };
            let bin = encode::Bin { derivatives: d, second_derivatives: d2, frames, widths: w, precision };
            for (name, encoder, exact) in [("csv", &csv as &dyn Encoder, false), ("json", &json, false), ("bin", &bin, true)] {
                let mut out = Vec::new();
                let options = StreamOptions { derivatives: d, second_derivatives: d2, frames, ..StreamOptions::DEFAULT };
                encode::write(&batch, &Engine::Cpu, encoder, options, &mut out, &mut |_| {}).unwrap();
                let least = encoder.least_bytes(batch.layout());
                let what = format!("{name}, dim {dim}, flags {bits:05b}: {least} bytes for {}", out.len());
                assert!(least > 0 && least <= out.len() as u64, "{what}");
                if exact {
                    assert_eq!(least, out.len() as u64, "{what}");
                }
            }
        }
    }
}

/// `encode::overflowing_in_u` finds the curves whose derivatives in u
/// `write` refuses as overflowing (knots 10⁻²⁰ apart: second derivatives
/// beyond f32), each once and with `write`'s error, whatever the chunks
/// (pieces of one sample split each curve into parts); with them left
/// out, `write` writes the rest. None with first derivatives alone (which
/// fit), without derivatives, or where every span is 1 (no pass).
#[test]
fn overflowing_in_u_finds_the_curves_that_write_refuses() {
    let knots = |u: Vec<f64>| Spline::GlobalKnots { ends: GlobalEnds::NATURAL, knots: splajn::Knots::Values(u) };
    let splines = [knots(vec![0.0, 0.5, 2.0, 2.5]), knots(vec![0.0, 1e-20, 2e-20, 3e-20]), Spline::CATMULL_ROM, knots(vec![0.0, 1e-20, 2e-20, 3e-20])];
    let specs: Vec<Spec> = splines.iter().map(|s| Spec { spline: s.clone(), sampling: Plan::uniform(3).unwrap(), normal: None }).collect();
    let flat: Vec<f32> = [[0.0f32, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0]].repeat(4).into_iter().flatten().collect();
    let source = FlatCurves::new(&flat, 2, &[4; 4], Specs::PerCurve(&specs)).unwrap();
    let csv = |d: bool, d2: bool| encode::Csv { derivatives: d, second_derivatives: d2, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 };
    for chunk in [1, 5, CHUNK_SAMPLES] {
        let options = StreamOptions { chunk_samples: chunk, ..StreamOptions::DEFAULT };
        let batch = Batch::new(&source).unwrap();
        for (encoder, expected) in [(csv(false, false), vec![]), (csv(true, false), vec![]), (csv(true, true), vec![1, 3])] {
            let mut checked = 0;
            let found = encode::overflowing_in_u(&batch, &Engine::Cpu, &encoder, options, &mut |n| checked += n).unwrap();
            assert_eq!(found.iter().map(|l| l.curve).collect::<Vec<_>>(), expected.iter().map(|&c| Some(c)).collect::<Vec<_>>(), "chunk {chunk}");
            assert_eq!(checked, if !encoder.derivatives { 0 } else { batch.layout().samples }, "chunk {chunk}");
        }
        let encoder = csv(true, true);
        let found = encode::overflowing_in_u(&batch, &Engine::Cpu, &encoder, options, &mut |_| {}).unwrap();
        // `write` refuses the first with the same error.
        let err = encode::write(&batch, &Engine::Cpu, &encoder, options, &mut Vec::new(), &mut |_| {}).unwrap_err();
        let splajn::batch::StreamError::Sink(e) = err else { panic!("chunk {chunk}: {err:?}") };
        let limit = e.get_ref().and_then(|r| r.downcast_ref::<encode::FormatLimit>()).expect("a FormatLimit");
        assert_eq!((limit.curve, limit.message(0)), (found[0].curve, found[0].message(0)), "chunk {chunk}");
        assert!(found[0].message(0).starts_with("curve 1 segment 0: its second derivative in u overflows f32"), "{}", found[0].message(0));
        // Left out, the rest is written.
        let mut rest = Batch::new(&source).unwrap();
        rest.leave_out(found.iter().filter_map(|l| l.curve)).unwrap();
        let mut out = Vec::new();
        encode::write(&rest, &Engine::Cpu, &encoder, options, &mut out, &mut |_| {}).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text.lines().count(), 1 + 2 * 10, "chunk {chunk}");
        assert!(text.lines().skip(1).all(|l| l.starts_with("0,") || l.starts_with("2,")), "chunk {chunk}");
    }
    // Spans of 1 by construction: no pass.
    let uniform: Vec<Spec> = specs.iter().map(|s| Spec { spline: Spline::CATMULL_ROM, ..s.clone() }).collect();
    let source = FlatCurves::new(&flat, 2, &[4; 4], Specs::PerCurve(&uniform)).unwrap();
    let batch = Batch::new(&source).unwrap();
    assert!(batch.unit_spans());
    let mut checked = 0;
    assert!(encode::overflowing_in_u(&batch, &Engine::Cpu, &csv(true, true), StreamOptions::DEFAULT, &mut |n| checked += n).unwrap().is_empty());
    assert_eq!(checked, 0);
}
