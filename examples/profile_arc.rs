use splajn::batch::{Batch, FlatCurves, Spec, Specs};
use splajn::{workload, Plan, Spline};
fn main() {
    let groom = workload::groom(20_000, 32);
    let flat: &[f32] = bytemuck::cast_slice(&groom.points);
    let spec = Spec { spline: Spline::CATMULL_ROM, sampling: Plan::arc_length(249).unwrap() };
    let source = FlatCurves::new(flat, 3, &groom.strand_points, Specs::One(&spec)).unwrap();
    let batch = Batch::new(&source).unwrap();
    let mut out = vec![glam::Vec4::ZERO; batch.layout().samples as usize];
    for _ in 0..10 { batch.evaluate(&mut out, None).unwrap(); }
}
