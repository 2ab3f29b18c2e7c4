//! The library's public pieces used the wrong way give errors, not panics
//! or garbage (found by review): plans built from their variants, a curve
//! of no segments or of any width, a source whose points disagree with its
//! counts or that change after the layout, rows and samples beyond a table, a NaN growth limit, a
//! vector with components past its width, and a panic in a stream's `map`, which reaches the caller
//! as itself.

use glam::Vec4;
use splajn::batch::{Batch, CurveSource, Engine, FlatCurves, Spec, Specs, StreamOptions};
use splajn::table::SegmentTable;
use splajn::{cpu, CardinalEnds, Curve, Plan, Points, Sampling, Spline, SplineError};

const FLAT: [f64; 12] = [0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 3.0, 1.0, 0.0, 4.0, 3.0, 1.0];

fn batch_error(plan: Plan) -> SplineError {
    let spec = Spec::new(Spline::CATMULL_ROM, plan);
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    match Batch::new(&source) {
        Err(e) => e,
        Ok(batch) => batch.evaluate(&mut vec![Vec4::ZERO; batch.layout().samples as usize], None).unwrap_err(),
    }
}

#[test]
fn plans_built_from_their_variants_are_checked() {
    // Spacing(NaN) gave NaN samples and Ok; ArcLength(0) "too many samples".
    for (plan, says) in [
        (Plan::Spacing(f64::NAN), "the sample spacing must be finite and positive"),
        (Plan::Spacing(f64::INFINITY), "the sample spacing must be finite and positive"),
        (Plan::ArcLength(1), "arc-length sampling needs at least 2 samples"),
        (Plan::ArcLength(0), "arc-length sampling needs at least 2 samples"),
        (Plan::At(vec![0.5, f64::NAN].into()), "a sampling parameter u"),
    ] {
        let e = batch_error(plan.clone());
        assert!(e.to_string().contains(says), "{plan:?}: {e}");
        let curve = Curve::catmull_rom(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap(), CardinalEnds::Duplicate).unwrap();
        let e = SegmentTable::planned([(&curve, &plan)]).unwrap_err();
        assert!(e.to_string().contains(says), "{plan:?}: {e}");
    }
    // A uniform plan's layout knows each sample's place; the others' do not.
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::arc_length(5).unwrap());
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    let batch = Batch::new(&source).unwrap();
    assert_eq!(batch.layout().curves[0].param(2), None, "it divided by zero");
    let mut n = 0;
    batch.layout().curves[0].for_each_param(|_, _| n += 1);
    assert_eq!(n, 0);
}

#[test]
fn curves_from_segments_of_no_segments_or_any_width_are_errors() {
    let empty = Curve::from_segments(3, vec![]);
    assert!(matches!(empty.position(0.0), Err(SplineError::ParameterOutOfRange { .. })), "it indexed segment 0");
    let mut out = [Vec4::ZERO];
    assert!(cpu::evaluate_at(&empty, &[0.0], &mut out, None).is_err());
    let cr = Curve::catmull_rom(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap(), CardinalEnds::Duplicate).unwrap();
    for dim in [0, 1, 5, 7] {
        let wide = Curve::from_segments(dim, cr.segments().to_vec());
        // The writers indexed the width's columns and panicked.
        assert_eq!(SegmentTable::new(&[wide], Sampling::ONE).unwrap_err(), SplineError::UnsupportedDimension(dim).in_curve(0));
    }
}

#[test]
fn rows_and_samples_beyond_a_table_are_errors() {
    let cr = Curve::catmull_rom(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap(), CardinalEnds::Duplicate).unwrap();
    let table = SegmentTable::new(&[cr], Sampling::uniform(4).unwrap()).unwrap();
    let mut out = vec![Vec4::ZERO; 100];
    // Samples past the row's 4 were extrapolated (t up to 25) with Ok.
    let e = cpu::evaluate_row_part(&table, 0, 0..100, &mut out, None).unwrap_err();
    assert_eq!(e.to_string(), "samples of the row 0..100 lie beyond the 4 there are");
    assert!(cpu::evaluate_row_part(&table, 9, 0..1, &mut out[..1], None).is_err());
    assert!(cpu::evaluate_rows(&table, 1..5, &mut out, None, false).is_err(), "it panicked");
    cpu::evaluate_row_part(&table, 0, 1..3, &mut out[..2], None).unwrap();
}

#[test]
fn a_nan_growth_limit_bounds_the_local_spline() {
    let points: Vec<[f64; 2]> = (0..40).map(|i| [f64::from(i), f64::from(i % 3)]).collect();
    let p = Points::new(&points).unwrap();
    let r = splajn::Vector::from([1.0, 0.0]);
    assert!(matches!(Curve::local_with_limit(&p, r, r, f64::NAN), Err(SplineError::LocalGrowth { .. })), "NaN turned the bound off");
}

/// Says it has two points of width 2, fills four of width 3.
struct Liar(Spec);

impl CurveSource for Liar {
    fn len(&self) -> usize {
        1
    }
    fn dim(&self, _: usize) -> usize {
        2
    }
    fn point_count(&self, _: usize) -> usize {
        2
    }
    fn points(&self, _: usize, points: &mut Points) -> splajn::Result<()> {
        *points = Points::new(&[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0], [3.0, 1.0, 0.0]])?;
        Ok(())
    }
    fn spec(&self, _: usize) -> &Spec {
        &self.0
    }
}

#[test]
fn a_source_whose_points_disagree_with_its_counts_is_an_error() {
    let liar = Liar(Spec::new(Spline::CATMULL_ROM, Plan::uniform(4).unwrap()));
    let batch = Batch::new(&liar).unwrap();
    let n = batch.layout().samples as usize;
    // The layout's length was refused as the wrong length, and a stream
    // ran longer than the layout with Ok.
    let e = batch.evaluate(&mut vec![Vec4::ZERO; n], None).unwrap_err();
    assert!(e.to_string().starts_with("curve 0: the point counts add up to 2 points, but 4 points were given"), "{e}");
    let streamed = batch.stream(&Engine::Cpu, StreamOptions::DEFAULT, |p| Ok::<_, ()>(p.positions.len()), |_| Ok(()));
    assert!(streamed.is_err());
}

/// A source that reads live memory, its points scaled by 4 once `grown`
/// is set: under a `spacing` plan they give other sample counts than the
/// layout's. (A NumPy array written by another thread during a call made
/// the Python binding write past its output, found by review.)
struct Growing {
    spec: Spec,
    grown: std::sync::atomic::AtomicBool,
}

impl CurveSource for Growing {
    fn len(&self) -> usize {
        3
    }
    fn dim(&self, _: usize) -> usize {
        3
    }
    fn point_count(&self, _: usize) -> usize {
        4
    }
    fn points(&self, _: usize, points: &mut Points) -> splajn::Result<()> {
        let scale = if self.grown.load(std::sync::atomic::Ordering::Relaxed) { 4.0 } else { 1.0 };
        let rows: Vec<[f64; 3]> = FLAT.chunks_exact(3).map(|p| [p[0] * scale, p[1] * scale, p[2] * scale]).collect();
        *points = Points::new(&rows)?;
        Ok(())
    }
    fn spec(&self, _: usize) -> &Spec {
        &self.spec
    }
}

#[test]
fn points_that_change_after_the_layout_are_an_error() {
    let source = Growing { spec: Spec::new(Spline::CATMULL_ROM, Plan::Spacing(0.05)), grown: false.into() };
    let batch = Batch::new(&source).unwrap();
    let n = batch.layout().samples as usize;
    let mut same = vec![Vec4::ZERO; n];
    batch.evaluate(&mut same, None).unwrap();
    source.grown.store(true, std::sync::atomic::Ordering::Relaxed);
    let says = "curve 0: its points give";
    let e = batch.evaluate(&mut vec![Vec4::ZERO; n], None).unwrap_err();
    assert!(e.to_string().starts_with(says) && e.to_string().contains("were they changed during the call?"), "{e}");
    let e = batch.evaluate_packed(3, &mut vec![0.0; 3 * n], None).unwrap_err();
    assert!(e.to_string().starts_with(says), "{e}");
    // A stream's pieces are sized by the rows: they would have run past the layout.
    let streamed = batch.stream(&Engine::Cpu, StreamOptions::DEFAULT, |p| Ok::<_, ()>(p.positions.len()), |_| Ok(()));
    assert!(matches!(streamed, Err(splajn::batch::StreamError::Spline(SplineError::Curve { curve: 0, ref source })) if matches!(**source, SplineError::SourceChanged { .. })), "{streamed:?}");
}

#[test]
fn a_panic_in_a_streams_map_reaches_the_caller_as_itself() {
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(4).unwrap());
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| batch.stream(&Engine::Cpu, StreamOptions::DEFAULT, |_| -> Result<(), ()> { panic!("the user's own panic") }, |_| Ok(()))));
    let payload = caught.unwrap_err();
    let message = payload.downcast_ref::<&str>().copied().or_else(|| payload.downcast_ref::<String>().map(String::as_str));
    assert_eq!(message, Some("the user's own panic"), "the scope's 'a scoped thread panicked' replaced it");
}

#[test]
fn batches_print_and_packed_lengths_are_checked_before_writing() {
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(4).unwrap());
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    let batch = Batch::new(&source).unwrap();
    assert_eq!(format!("{batch:?}"), "Batch { curves: 1, samples: 13, planned: false, left_out: 0, .. }");
    assert_eq!(format!("{:?}", Engine::Cpu), "Engine::Cpu");
    let curve = Curve::catmull_rom(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap(), CardinalEnds::Duplicate).unwrap();
    let table = SegmentTable::new(&[curve], Sampling::uniform(4).unwrap()).unwrap();
    let (mut pos, mut vel) = (vec![f32::NAN; table.samples * 2], vec![0.0f32; 3]);
    assert!(cpu::evaluate_packed(&table, 2, &mut pos, Some(&mut vel)).is_err());
    assert!(pos.iter().all(|x| x.is_nan()), "the positions were written before the velocities' length was checked");
}

#[test]
fn a_vector_with_components_past_its_width_is_refused() {
    use glam::DVec4;
    use splajn::{EndCondition, GlobalEnds, Vector};
    // Its public fields let one be built so; the z of a 2-D clamped end
    // went into the curve (a 2-D curve with z ≠ 0), and a NaN there was
    // reported as a segment's overflow.
    let pts = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap();
    for (value, says) in [
        (DVec4::new(1.0, 0.0, 7.0, 0.0), "clamped end tangent has the component z = 7 past its 2, where a vector's components are zero"),
        (DVec4::new(1.0, 0.0, 0.0, f64::NAN), "clamped end tangent has the component w = NaN past its 2, where a vector's components are zero"),
    ] {
        let end = EndCondition::Clamped(Vector { value, dim: 2 });
        let e = Curve::global(&pts, GlobalEnds::Ends { start: EndCondition::Natural, end }).unwrap_err();
        assert_eq!(e.to_string(), says);
        let ends = CardinalEnds::Clamped { start: Vector::new([1.0, 0.0]), end: Vector { value, dim: 2 } };
        assert_eq!(Curve::cardinal(&pts, 0.0, ends).unwrap_err().to_string(), says);
    }
}

#[test]
fn a_segment_of_a_nan_cardinal_scale_is_refused() {
    use glam::DVec4;
    use splajn::segment::Segment;
    // The table's bound on the basis' entries took them with f64::max,
    // which drops a NaN: the table built and every sample was NaN.
    let g = [DVec4::ZERO, DVec4::X, DVec4::Y, DVec4::ONE];
    let curve = Curve::from_segments(2, vec![Segment::cardinal(0.5, g), Segment::cardinal(f64::NAN, g), Segment::cardinal(0.5, g)]);
    let e = SegmentTable::new(&[curve], Sampling::uniform(4).unwrap()).unwrap_err();
    assert!(matches!(&e, SplineError::Curve { curve: 0, source } if matches!(**source, SplineError::Overflow { segment: 1, value } if value.is_nan())), "{e:?}");
}

#[test]
fn counts_in_messages_name_what_they_count() {
    // "the per-curve specs has 1 entries, but the curve has 2 points".
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::PerSegment(Sampling::ONE));
    let e = FlatCurves::new(&FLAT, 3, &[2, 2], Specs::PerCurve(std::slice::from_ref(&spec))).unwrap_err();
    assert_eq!(e.to_string(), "the per-curve specs have 1 entries, but there are 2 curves");
    // "the output holds 38 samples, but the job produces 39" of 13 samples
    // of 3 floats; the vec4 output counts samples.
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::PerSegment(Sampling::uniform(4).unwrap()));
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    let batch = Batch::new(&source).unwrap();
    assert_eq!(batch.evaluate_packed(3, &mut [0.0; 38], None).unwrap_err().to_string(), "the output holds 38 floats, but the job produces 39");
    assert_eq!(batch.evaluate(&mut [Vec4::ZERO; 12], None).unwrap_err().to_string(), "the output holds 12 samples, but the job produces 13");
    let table = SegmentTable::new(&[Curve::catmull_rom(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]).unwrap(), CardinalEnds::Duplicate).unwrap()], Sampling::ONE).unwrap();
    assert_eq!(cpu::evaluate_packed(&table, 2, &mut [0.0; 5], None).unwrap_err().to_string(), "the output holds 5 floats, but the job produces 6");
    // A batch's count that overflows u64 printed u64::MAX as both.
    assert_eq!(SplineError::TooManySamples { samples: u64::MAX, max: u64::MAX }.to_string(), "the batch's sample count overflows 64 bits");
    assert_eq!(
        SplineError::TooManySamples { samples: 1 << 32, max: splajn::sampling::MAX_SAMPLES }.to_string(),
        "4294967296 samples are more than the 4294967295 that can be indexed (a curve's or a segment table's samples are indexed in 32 bits)"
    );
    // The limit is a curve's: "the most that fit in one batch".
    let e = Plan::spacing(1e-12).unwrap().count(1, 1.0).unwrap_err();
    assert_eq!(e.to_string(), "a spacing of 1e-12 along a curve of length 1.000e0 gives more than 4294967295 samples, the most one curve can have");
}

#[test]
fn a_curves_sample_past_its_samples_has_no_parameter() {
    // 13 samples: k = 13 gave (2, 1.25), k = 1000 (2, 248), and a curve
    // left out (no samples) (0, 0).
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(4).unwrap());
    let source = FlatCurves::new(&FLAT, 3, &[4], Specs::One(&spec)).unwrap();
    let mut batch = Batch::new(&source).unwrap();
    let curve = batch.layout().curves[0];
    assert_eq!(curve.samples, 13);
    assert_eq!([curve.param(0), curve.param(5), curve.param(12)], [Some((0, 0.0)), Some((1, 0.25)), Some((2, 1.0))]);
    assert_eq!([curve.param(13), curve.param(1000), curve.param(u64::MAX)], [None; 3]);
    batch.leave_out([0]).unwrap();
    assert_eq!(batch.layout().curves[0].param(0), None);
}
