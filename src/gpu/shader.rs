//! The WGSL sources and their validation. WGSL has no imports: each entry
//! file is prefixed with the shared module when it is loaded.

/// The shared structs and `T · M · G` functions.
pub const SHARED: &str = include_str!("../../shaders/shared/segment.wgsl");
/// The evaluation entry point.
pub const EVAL: &str = include_str!("../../shaders/eval.wgsl");

/// The evaluation's rows as the segment table holds them.
pub const ROWS_FULL: &str = include_str!("../../shaders/shared/rows_full.wgsl");
/// The evaluation's rows uploaded compactly (`crate::gpu::compact`).
pub const ROWS_COMPACT: &str = include_str!("../../shaders/shared/rows_compact.wgsl");

/// The evaluation's outputs as vec4 per sample.
pub const OUT_VEC4: &str = include_str!("../../shaders/shared/out_vec4.wgsl");
/// The evaluation's outputs packed, `STRIDE` floats per sample.
pub const OUT_PACKED: &str = include_str!("../../shaders/shared/out_packed.wgsl");

/// Arc length and its inverse per sample (the arc-length plans).
pub const ARCLENGTH: &str = include_str!("../../shaders/shared/arclength.wgsl");

/// Which samples an invocation writes (evaluation and fill alike).
pub const MAPPING: &str = include_str!("../../shaders/shared/mapping.wgsl");
/// Adaptive tessellation's count and prefix-sum passes.
pub const ADAPTIVE: &str = include_str!("../../shaders/adaptive.wgsl");
/// The fill kernel of the benchmarks' write ceiling.
pub const FILL: &str = include_str!("../../shaders/fill.wgsl");

/// The full source of the evaluation shader, reading full rows and
/// writing vec4 per sample.
#[must_use]
pub fn eval_source() -> String {
    eval_variant(false, 4)
}

/// The full source of the evaluation shader reading full or `compact`
/// rows and writing `stride` floats per sample (4: vec4; 2 or 3: packed).
#[must_use]
pub fn eval_variant(compact: bool, stride: u32) -> String {
    let rows = if compact { ROWS_COMPACT } else { ROWS_FULL };
    let out = if stride == 4 { OUT_VEC4.to_string() } else { format!("const STRIDE: u32 = {stride}u;\n{OUT_PACKED}") };
    format!("{SHARED}\n{MAPPING}\n{ARCLENGTH}\n{rows}\n{out}\n{EVAL}")
}

/// The full source of the adaptive passes.
#[must_use]
pub fn adaptive_source() -> String {
    format!("{SHARED}\n{ADAPTIVE}")
}

/// The full source of the fill shader.
#[must_use]
pub fn fill_source() -> String {
    format!("{MAPPING}\n{FILL}")
}

/// Parses and validates a WGSL source with naga (`ValidationFlags::all()`),
/// so that a broken shader fails on a machine without a GPU.
pub fn validate(source: &str) -> Result<(naga::Module, naga::valid::ModuleInfo), String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
        .validate(&module)
        .map_err(|e| e.emit_to_string(source))?;
    Ok((module, info))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::Params;
    use crate::table::{GpuBasis, GpuSegment};
    use std::mem::{offset_of, size_of};

    #[test]
    fn every_shader_parses_and_validates_with_naga() {
        validate(&eval_source()).unwrap_or_else(|e| panic!("eval.wgsl:\n{e}"));
        for compact in [false, true] {
            for stride in [2, 3, 4] {
                let (module, _) = validate(&eval_variant(compact, stride)).unwrap_or_else(|e| panic!("eval.wgsl, compact {compact}, stride {stride}:\n{e}"));
                if compact {
                    let (size, members) = wgsl_layout(&module, "CompactRow");
                    use crate::gpu::compact::CompactRow;
                    assert_eq!(size as usize, size_of::<CompactRow>());
                    let rust = [
                        ("origin", offset_of!(CompactRow, origin)),
                        ("first_sample", offset_of!(CompactRow, first_sample)),
                        ("a", offset_of!(CompactRow, a)),
                        ("count", offset_of!(CompactRow, count)),
                        ("b", offset_of!(CompactRow, b)),
                        ("basis", offset_of!(CompactRow, basis)),
                    ];
                    assert_eq!(members, rust.map(|(n, o)| (n.to_string(), o as u32)).to_vec());
                }
            }
        }
        let (module, _) = validate(&adaptive_source()).unwrap_or_else(|e| panic!("adaptive.wgsl:\n{e}"));
        let (size, _) = wgsl_layout(&module, "AdaptParams");
        assert_eq!(size as usize, size_of::<crate::gpu::adaptive::AdaptParams>());
        let (module, _) = validate(&fill_source()).unwrap_or_else(|e| panic!("fill.wgsl:\n{e}"));
        let (size, members) = wgsl_layout(&module, "FillParams");
        assert_eq!(size as usize, size_of::<crate::gpu::ceiling::FillParams>());
        assert_eq!(members.iter().map(|(_, o)| *o).collect::<Vec<_>>(), vec![0, 4, 8, 12]);
    }

    /// The size and member offsets naga computes for a WGSL struct.
    fn wgsl_layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
        for (_, ty) in module.types.iter() {
            if ty.name.as_deref() == Some(name) {
                if let naga::TypeInner::Struct { members, span } = &ty.inner {
                    return (*span, members.iter().map(|m| (m.name.clone().unwrap(), m.offset)).collect());
                }
            }
        }
        panic!("struct {name} not found");
    }

    #[test]
    fn rust_structs_match_the_wgsl_layout() {
        let (module, _) = validate(&eval_source()).unwrap();
        let (size, members) = wgsl_layout(&module, "Segment");
        assert_eq!(size as usize, size_of::<GpuSegment>());
        let rust = [
            ("geometry", offset_of!(GpuSegment, geometry)),
            ("origin", offset_of!(GpuSegment, origin)),
            ("basis", offset_of!(GpuSegment, basis)),
            ("first_sample", offset_of!(GpuSegment, first_sample)),
            ("count", offset_of!(GpuSegment, count)),
            ("divisor", offset_of!(GpuSegment, divisor)),
        ];
        assert_eq!(members, rust.map(|(n, o)| (n.to_string(), o as u32)).to_vec());

        let (size, members) = wgsl_layout(&module, "Plan");
        assert_eq!(size as usize, size_of::<crate::table::GpuPlan>());
        use crate::table::GpuPlan;
        let rust = [("kind", offset_of!(GpuPlan, kind)), ("a", offset_of!(GpuPlan, a)), ("b", offset_of!(GpuPlan, b)), ("first_panel", offset_of!(GpuPlan, first_panel)), ("panels", offset_of!(GpuPlan, panels))];
        assert_eq!(members, rust.map(|(n, o)| (n.to_string(), o as u32)).to_vec());

        let (size, members) = wgsl_layout(&module, "Basis");
        assert_eq!(size as usize, size_of::<GpuBasis>());
        assert_eq!(members, vec![("rows".to_string(), offset_of!(GpuBasis, rows) as u32)]);

        let (size, members) = wgsl_layout(&module, "Params");
        assert_eq!(size as usize, size_of::<Params>());
        let rust = [
            ("segment_count", offset_of!(Params, segment_count)),
            ("sample_base", offset_of!(Params, sample_base)),
            ("sample_count", offset_of!(Params, sample_count)),
            ("samples_per_invocation", offset_of!(Params, samples_per_invocation)),
            ("grid_width", offset_of!(Params, grid_width)),
            ("flags", offset_of!(Params, flags)),
            ("interleave", offset_of!(Params, interleave)),
            ("store_skip", offset_of!(Params, store_skip)),
        ];
        assert_eq!(members, rust.map(|(n, o)| (n.to_string(), o as u32)).to_vec());
    }
}
