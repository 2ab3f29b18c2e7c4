//! The GPU's adaptive counts (`GpuContext::adapt`, shaders/adaptive.wgsl)
//! against the CPU's on hostile rows (docs/math.md#adaptive: the same
//! counts, except that below about 10⁻³¹ of size a GPU that flushes
//! subnormals may differ): segments from 10⁻³⁰ to 10²⁸ with
//! offsets, near-cusps, loops, straight segments, tolerances from 10⁻¹²
//! of the size to 10³ and down to the smallest accepted (1/(8ε) at
//! f32::MAX), caps 1 to 4096; and the adapted rows' samples on the GPU
//! against the f64 curve. Skips without an adapter (lavapipe in CI).
//! Measured (lavapipe, llvmpipe LLVM 15, the commit that added it): 9600
//! rows, every count, divisor and first sample the CPU's (none differing,
//! even below 10⁻³⁰: llvmpipe keeps subnormals); samples within 32 units.

mod common;

use common::Rng;
use glam::{DVec4, Vec4};
use splajn::gpu::{GpuContext, GpuOptions};
use splajn::segment::Segment;
use splajn::table::SegmentTable;
use splajn::{Curve, Plan, Sampling};

/// A GPU sample's error against the f64 curve, in units of 2⁻²⁴ of the
/// segment's scale: the f32 evaluation of an f32 row (its geometry relative
/// to the row's origin, Horner in f32) rounds a few dozen times, relative
/// to the segment's magnitudes; tests/gpu.rs bounds the same by 32.
const GPU_UNITS: f64 = 32.0;
const F32_UNIT: f64 = 1.0 / (1u64 << 24) as f64;

fn hostile(r: &mut Rng) -> Vec<(Curve, f64)> {
    let mut out = Vec::new();
    for k in 0..600 {
        let scale = 10f64.powf(r.range(-30.0, 28.0));
        let off = if k % 2 == 0 { 0.0 } else { scale * 10f64.powf(r.range(0.0, 6.0)) };
        let p0 = r.point(3, scale) + DVec4::splat(off);
        let d = r.point(3, scale);
        let tiny = 10f64.powf(r.range(-9.0, -1.0));
        let (p1, r0, r1) = match k % 5 {
            0 => (p0 + d, d * -3.0 + r.point(3, scale * tiny), d * -3.0),
            1 => (p0 + d * tiny, r.point(3, scale) * 8.0, r.point(3, scale) * -8.0),
            2 => (p0 + d, d + r.point(3, scale * tiny), d),
            3 => (p0 + d, d, d),
            _ => (p0 + d, r.point(3, scale * 3.0), r.point(3, scale * 3.0)),
        };
        let s = Segment::hermite(p0, p1, r0, r1);
        out.push((Curve::from_segments(3, vec![s, Segment::hermite(p1, p1 + d, r1, d)]), scale));
    }
    out
}

#[test]
fn gpu_counts_are_the_cpus_on_hostile_rows() {
    let ctx = GpuContext::new(GpuOptions::default());
    let mut ctx = match ctx {
        Ok(c) => c,
        Err(e) => {
            assert!(!std::env::var("SPLAJN_REQUIRE_GPU").is_ok_and(|v| v == "1"), "SPLAJN_REQUIRE_GPU=1 but no GPU context: {e}");
            eprintln!("skipping GPU test: {e}");
            return;
        }
    };
    let mut r = Rng::new(0x9b0);
    let curves = hostile(&mut r);
    let only: Vec<Curve> = curves.iter().map(|c| c.0.clone()).collect();
    let uniform = SegmentTable::new(&only, Sampling::uniform(2).unwrap()).unwrap();
    let smallest = 1.0 / (8.0 * f64::from(f32::MAX));
    let (mut rows, mut small_off) = (0usize, 0usize);
    // One plan for curves of every size: each tolerance is 10⁻¹² to 10³⁰
    // of some curves' sizes; and the smallest tolerances accepted.
    for (e, max) in [(1e-12, 4096u32), (1e-6, 4096), (1e-3, 256), (1e-1, 3), (1e3, 1), (1e-30, 4096), (smallest, 64), (1e-38, 17)] {
        let plan = Plan::tolerance(e, max).unwrap();
        let Plan::Tolerance(tolerance) = plan.clone() else { unreachable!() };
        let twin = SegmentTable::planned(curves.iter().map(|c| (&c.0, &plan))).unwrap();
        let adapted = ctx.adapt(&uniform, &tolerance).unwrap();
        for (i, (a, b)) in adapted.segments.iter().zip(&twin.segments).enumerate() {
            rows += 1;
            if a != b {
                let size = curves[i / 2].1;
                // Docs: below about 10⁻³¹ of size a GPU flushing subnormals
                // may differ (by more than one where the margins alone
                // make the count).
                assert!(size < 1e-30, "eps {e:e} max {max}: row {i} (size {size:e}) GPU {a:?} CPU {b:?}");
                small_off += 1;
            }
        }
        if small_off == 0 {
            assert_eq!((adapted.samples, &adapted.curves), (twin.samples, &twin.curves), "eps {e:e}");
        }
        // The adapted rows' samples on the GPU against the f64 curve.
        if small_off == 0 && twin.samples < 2_000_000 {
            let mut pos = vec![Vec4::NAN; adapted.samples];
            ctx.evaluate(&adapted, &mut pos, None).unwrap();
            for (ci, (c, _)) in curves.iter().enumerate() {
                let range = adapted.curves[ci];
                for (j, (i, t)) in c.params(&plan).unwrap().into_iter().enumerate() {
                    let seg = &c.segments()[i];
                    let unit = F32_UNIT * seg.scale().max(f64::MIN_POSITIVE);
                    let err = (pos[range.first_sample + j].as_dvec4() - seg.position(t)).abs().max_element() / unit;
                    assert!(err <= GPU_UNITS, "eps {e:e}: curve {ci} sample {j}: {err:.1} units of its scale");
                }
            }
        }
    }
    eprintln!("adapter {:?}: {rows} rows, {small_off} differing below 10⁻³⁰ of size", ctx.adapter_info().name);
}
