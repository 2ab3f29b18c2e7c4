//! The library's whole-table path: JSON or HAIR input → curves → segment
//! table → CPU evaluation → every `io::output` writer, into memory. A
//! curve that builds must give finite samples (the no-panic property
//! test's promise). The command's own streaming path (curve by curve,
//! invalid curves left out, chunked encoders) is `command_stream`'s.
#![no_main]

use glam::Vec4;
use libfuzzer_sys::fuzz_target;
use splajn::io::hair::HairFile;
use splajn::io::rows::PointRows;
use splajn::io::output::{self, Tessellation};
use splajn::io::spec::{self, CurveSpec, Kind, ParametrizationSpec, SamplingSpec};
use splajn::table::SegmentTable;
use splajn::cpu;

/// Jobs beyond this are refused by the command's memory check on a small
/// machine; the fuzzer skips them to stay within its RSS limit.
const MAX_SAMPLES: usize = 1 << 18;

fn specs(data: &[u8]) -> Option<Vec<CurveSpec>> {
    if data.starts_with(b"HAIR") {
        let hair = HairFile::parse(data).ok()?;
        // The command's --kind for HAIR input, chosen by the file's length.
        let kinds = [Kind::CatmullRom, Kind::Hermite, Kind::Cardinal, Kind::KochanekBartels];
        let kind = kinds[data.len() % kinds.len()];
        let specs = hair
            .strands()
            .map(|s| CurveSpec {
                points: PointRows::from_flat(3, s.iter().flatten().map(|&x| f64::from(x)).collect()),
                kind,
                // Every fourth file samples by arc length instead.
                samples_per_segment: (data.len() % 4 != 0).then_some(3),
                sampling: (data.len() % 4 == 0).then_some(SamplingSpec::ArcLength(17)),
                start: None,
                end: None,
                periodic: None,
                closed: false,
                r0: None,
                r1: None,
                tension: None,
                bias: None,
                continuity: None,
                ends: None,
                // Every third file also takes the non-uniform (centripetal) path.
                parametrization: (data.len() % 3 == 0).then_some(ParametrizationSpec::Centripetal),
                knots: None,
                widths: None,
                normal: None,
            })
            .collect();
        Some(specs)
    } else {
        Some(spec::parse(std::str::from_utf8(data).ok()?).ok()?.curves)
    }
}

fuzz_target!(|data: &[u8]| {
    let Some(specs) = specs(data) else { return };
    let mut curves = Vec::new();
    let mut samplings = Vec::new();
    for (i, s) in specs.iter().enumerate() {
        let (Ok(c), Ok(sampling)) = (s.build(i), s.sampling(i)) else { return };
        curves.push(c);
        samplings.push(sampling);
    }
    let Ok(table) = SegmentTable::planned(curves.iter().zip(samplings.iter())) else { return };
    if table.samples > MAX_SAMPLES {
        return;
    }
    let mut pos = vec![Vec4::ZERO; table.samples];
    let mut vel = vec![Vec4::ZERO; table.samples];
    cpu::evaluate(&table, &mut pos, Some(&mut vel)).expect("a table of the right length evaluates");
    let tess = Tessellation { table: &table, positions: &pos, velocities: Some(&vel) };
    tess.check_finite().expect("curves that build give finite samples");
    // Curves of one sample count (a groom's) are framed eight at a time in
    // vector lanes: every frame defined, whatever the samples.
    if let Some(len) = table.curves.first().map(|c| c.samples) {
        if len > 0 && table.curves.iter().all(|c| c.samples == len) {
            let zero = splajn::frames::Frame { tangent: glam::Vec3::ZERO, normal: glam::Vec3::ZERO, binormal: glam::Vec3::ZERO };
            let mut frames = vec![zero; table.samples];
            splajn::frames::rotation_minimizing_runs(&pos, &vel, len, &mut frames);
            assert!(frames.iter().all(|f| f.tangent.is_finite() && f.normal.is_finite() && f.binormal.is_finite()), "frames are finite");
        }
    }
    let mut out = Vec::new();
    output::write_csv(&mut out, &tess).expect("csv");
    output::write_json(&mut out, &tess).expect("json");
    output::write_bin(&mut out, &tess).expect("bin");
    output::write_ply(&mut out, &tess).expect("ply");
    output::write_obj(&mut out, &tess).expect("obj");
});
