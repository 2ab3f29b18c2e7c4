//! The encoders through the public API, given options that disagree with
//! what they write, give errors or what they need, not panics or files
//! whose rows lack their header's columns (found by review):
//! `encode::write` streams what its encoder writes, `Tessellation::write`
//! refuses an encoder needing what it does not hold, a CSV of more than 4
//! coordinate columns is refused, and widths are checked as samples are.

use glam::Vec4;
use splajn::batch::{Batch, Engine, FlatCurves, Spec, Specs, StreamError, StreamOptions};
use splajn::io::encode::{self, Bin, Csv, Encoder, Json, Ply, Precision, UsdCurves, Usda};
use splajn::io::output::Tessellation;
use splajn::io::widths::{Constant, Widths};
use splajn::table::SegmentTable;
use splajn::{cpu, CardinalEnds, Curve, Plan, Points, Sampling, Spline};
use std::io::ErrorKind;

const FLAT: [f32; 12] = [0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 3.0, 1.0, 0.0, 4.0, 3.0, 1.0];

fn csv(f: impl FnOnce(&mut Csv<'static>)) -> Csv<'static> {
    let mut c = Csv { derivatives: false, second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 };
    f(&mut c);
    c
}

fn json(derivatives: bool, second_derivatives: bool, frames: bool, precision: Precision) -> Json<'static> {
    Json { derivatives, second_derivatives, frames, widths: None, precision }
}

fn bin(derivatives: bool, second_derivatives: bool, frames: bool, precision: Precision) -> Bin<'static> {
    Bin { derivatives, second_derivatives, frames, widths: None, precision }
}

fn write(encoder: &dyn Encoder, options: StreamOptions) -> std::io::Result<Vec<u8>> {
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(3).unwrap());
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let mut out = Vec::new();
    match encode::write(&batch, &Engine::Cpu, encoder, options, &mut out, &mut |_| {}) {
        Ok(()) => Ok(out),
        Err(StreamError::Sink(e)) => Err(e),
        Err(e) => panic!("{e}"),
    }
}

/// Every CSV row has its header's fields.
fn rows_match_header(out: &[u8]) -> usize {
    let text = std::str::from_utf8(out).unwrap();
    let mut lines = text.lines();
    let columns = lines.next().unwrap().split(',').count();
    for line in lines {
        assert_eq!(line.split(',').count(), columns, "{line}");
    }
    columns
}

/// `write` streams the derivatives and frames the encoder writes, and no
/// others: they panicked, or CSV wrote `dx,dy,dz` in its header alone,
/// or columns its header lacked.
#[test]
fn write_streams_what_the_encoder_writes() {
    let options = [StreamOptions::DEFAULT, StreamOptions { evaluate: false, ..StreamOptions::DEFAULT }];
    for options in options {
        let d = write(&csv(|c| c.derivatives = true), options).unwrap();
        assert_eq!(rows_match_header(&d), 4 + 3 + 3);
        assert_eq!(rows_match_header(&write(&csv(|c| (c.derivatives, c.second_derivatives) = (true, true)), options).unwrap()), 4 + 9);
        assert_eq!(rows_match_header(&write(&csv(|c| c.frames = true), options).unwrap()), 4 + 3 + 9);
        for precision in [Precision::F32, Precision::F64] {
            let frames = precision == Precision::F32;
            let text = String::from_utf8(write(&json(true, true, frames, precision), options).unwrap()).unwrap();
            assert!(text.contains("\"derivatives\"") && text.contains("\"second_derivatives\"") && text.contains("\"frames\"") == frames, "{text}");
            let b = write(&bin(true, true, frames, precision), options).unwrap();
            assert_eq!(&b[..4], encode::BIN_MAGIC);
        }
        // Frames are the f32 samples': f64 output has none to give.
        for encoder in [&json(false, false, true, Precision::F64) as &dyn Encoder, &bin(false, false, true, Precision::F64)] {
            let e = write(encoder, options).unwrap_err();
            assert_eq!((e.kind(), e.to_string().as_str()), (ErrorKind::InvalidInput, "frames are the f32 samples', which an encoder of the f64 segments alone does not evaluate"));
        }
    }
    // The same numbers as when the caller asks for them too.
    let asked = StreamOptions { derivatives: true, ..StreamOptions::DEFAULT };
    assert_eq!(write(&csv(|c| c.derivatives = true), asked).unwrap(), write(&csv(|c| c.derivatives = true), StreamOptions::DEFAULT).unwrap());
    // What the encoder does not write is not streamed (CSV wrote those
    // columns without a header).
    let all = StreamOptions { derivatives: true, second_derivatives: true, frames: true, ..StreamOptions::DEFAULT };
    assert_eq!(write(&csv(|_| {}), all).unwrap(), write(&csv(|_| {}), StreamOptions::DEFAULT).unwrap());
    assert_eq!(rows_match_header(&write(&csv(|c| c.derivatives = true), all).unwrap()), 4 + 3 + 3);
}

fn with_tessellation<R>(velocities: bool, f: impl FnOnce(&Tessellation<'_>) -> R) -> R {
    let points = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0]]).unwrap();
    let curve = Curve::catmull_rom(&points, CardinalEnds::Duplicate).unwrap();
    let table = SegmentTable::new(&[curve], Sampling::uniform(2).unwrap()).unwrap();
    let (mut p, mut v) = (vec![Vec4::ZERO; table.samples], vec![Vec4::ZERO; table.samples]);
    cpu::evaluate(&table, &mut p, Some(&mut v)).unwrap();
    f(&Tessellation { table: &table, positions: &p, velocities: velocities.then_some(&v[..]) })
}

/// A tessellation holds positions and derivatives alone: an encoder that
/// needs more is refused before anything is written (they panicked, or
/// CSV wrote columns in its header alone).
#[test]
fn a_tessellation_refuses_encoders_needing_what_it_lacks() {
    let segments = "the encoder needs the f64 segments (f64 precision, exact USD curves), which a tessellation does not hold";
    let frames = "the encoder needs frames, which a tessellation does not hold";
    let second = "the encoder needs second derivatives, which a tessellation does not hold";
    let derivatives = "the encoder needs derivatives (no velocities were given), which a tessellation does not hold";
    let cases: Vec<(Box<dyn Encoder>, bool, &str)> = vec![
        (Box::new(Usda::new(UsdCurves::Bezier, None)), true, segments),
        (Box::new(Usda::new(UsdCurves::CatmullRom, None)), true, segments),
        (Box::new(Usda::new(UsdCurves::Linear, None).with_normals()), true, frames),
        (Box::new(csv(|c| c.precision = Precision::F64)), true, segments),
        (Box::new(json(false, false, false, Precision::F64)), true, segments),
        (Box::new(bin(false, false, false, Precision::F64)), true, segments),
        (Box::new(csv(|c| c.frames = true)), true, frames),
        (Box::new(json(false, false, true, Precision::F32)), true, frames),
        (Box::new(bin(true, true, false, Precision::F32)), true, second),
        (Box::new(csv(|c| c.derivatives = true)), false, derivatives),
        (Box::new(json(true, false, false, Precision::F32)), false, derivatives),
    ];
    for (encoder, velocities, says) in cases {
        with_tessellation(velocities, |tess| {
            let mut out = Vec::new();
            let e = tess.write(encoder.as_ref(), &mut out).unwrap_err();
            assert_eq!((e.kind(), e.to_string().as_str(), out.len()), (ErrorKind::InvalidInput, says, 0));
        });
    }
    // Velocities an encoder does not write are left out of its piece.
    with_tessellation(true, |tess| {
        let mut out = Vec::new();
        tess.write(&csv(|_| {}), &mut out).unwrap();
        assert_eq!(rows_match_header(&out), 4 + 2);
        out.clear();
        tess.write(&csv(|c| c.derivatives = true), &mut out).unwrap();
        assert_eq!(rows_match_header(&out), 4 + 2 + 2);
    });
}

/// `columns` past a curve's 4 coordinates fails the header (it panicked
/// slicing the axis names).
#[test]
fn csv_columns_past_four_are_refused() {
    let says = "9 coordinate columns asked for; a curve has at most 4";
    let e = write(&csv(|c| c.columns = 9), StreamOptions::DEFAULT).unwrap_err();
    assert_eq!((e.kind(), e.to_string().as_str()), (ErrorKind::InvalidInput, says));
    with_tessellation(false, |tess| {
        let e = tess.write(&csv(|c| c.columns = 9), &mut Vec::new()).unwrap_err();
        assert_eq!((e.kind(), e.to_string().as_str()), (ErrorKind::InvalidInput, says));
    });
    let four = write(&csv(|c| c.columns = 4), StreamOptions::DEFAULT).unwrap();
    assert!(four.starts_with(b"curve,segment,t,u,x,y,z,w\n"));
}

/// Zero at sample 5 and after, else `w`.
struct From5(f32);

impl Widths for From5 {
    fn width(&self, _: usize, segment: usize, t: f64) -> f32 {
        // Samples 0..3 are segment 0, 3..6 segment 1.
        if segment >= 1 && t >= 0.6 {
            self.0
        } else {
            1.0
        }
    }
}

/// Widths are checked as the samples are (`Constant(NaN)`, a public
/// field, was written as NaN widths and extents; negative ones as they were).
#[test]
fn widths_are_finite_and_not_negative() {
    for (w, shown) in [(f32::NAN, "NaN"), (f32::INFINITY, "inf"), (-5.0, "-5")] {
        let constant = Constant(w);
        let from5 = From5(w);
        for (widths, sample) in [(&constant as &dyn Widths, 0), (&from5, 5)] {
            let encoders: Vec<Box<dyn Encoder + '_>> = vec![
                Box::new(Csv { widths: Some(widths), ..csv(|_| {}) }),
                Box::new(Json { widths: Some(widths), ..json(false, false, false, Precision::F32) }),
                Box::new(Bin { widths: Some(widths), ..bin(false, false, false, Precision::F64) }),
                Box::new(Ply { ascii: true, widths: Some(widths) }),
                Box::new(Usda::new(UsdCurves::Linear, Some(widths))),
            ];
            for encoder in encoders {
                let e = write(encoder.as_ref(), StreamOptions::DEFAULT).unwrap_err();
                assert_eq!((e.kind(), e.to_string()), (ErrorKind::InvalidData, format!("sample {sample}'s width is {shown}: a width must be finite and at least 0")));
            }
        }
    }
    let zero = Constant(0.0);
    write(&Usda::new(UsdCurves::Linear, Some(&zero)), StreamOptions::DEFAULT).unwrap();
}
