//! The command's streaming path, as `splajn eval --keep-going` runs it:
//! JSON read curve by curve (`spec::parse_each`), the invalid curves left
//! out in place (`SpecCurves::keep_going_after`, `Batch::keep_going`),
//! then streamed through every encoder in chunks. The command promises
//! the same bytes whatever the chunking: each encoder runs with the
//! default chunk and with one of 1 to 97 samples that the input picks (more
//! where that would be more than about 64 chunks), in
//! f32 and f64, and both runs must agree, bytes or error. A left-out
//! curve never stops the run.
#![no_main]

use libfuzzer_sys::fuzz_target;
use splajn::batch::{Batch, CurveSource, Engine, StreamOptions, CHUNK_SAMPLES};
use splajn::io::encode::{self, Encoder, Precision, UsdCurves};
use splajn::io::spec::{self, CurveSpec, SpecCurves};
use splajn::io::widths::{PointWidths, Widths};

/// Jobs beyond this are refused by the command's memory check on a small
/// machine, and chunks of one sample make each run slow: skipped.
const MAX_SAMPLES: u64 = 1 << 12;

/// The encoded bytes of `batch`, or the error's text.
fn encoded(batch: &Batch<'_>, encoder: &dyn Encoder, chunk_samples: usize) -> Result<Vec<u8>, String> {
    let needs = encoder.needs();
    let options = StreamOptions { evaluate: needs.evaluate, derivatives: true, second_derivatives: needs.evaluate, chunk_samples, ..StreamOptions::DEFAULT };
    let mut out = Vec::new();
    encode::write(batch, &Engine::Cpu, encoder, options, &mut out, &mut |_| {}).map_err(|e| e.to_string())?;
    Ok(out)
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(each) = spec::parse_each(text) else { return };
    let unparsed: Vec<Option<String>> = each.iter().map(|c| c.as_ref().err().cloned()).collect();
    let curves: Vec<CurveSpec> = each.into_iter().map(|c| c.unwrap_or_else(|_| CurveSpec::stand_in())).collect();
    // (Fails only where the specs' list cannot be allocated.)
    let Ok(source) = SpecCurves::keep_going_after(&curves, &unparsed) else { return };
    let (batch, failures) = Batch::keep_going(&source).expect("a layout of left-out curves");
    assert!(failures.iter().all(|f| source.invalid(f.curve).is_some() || f.curve < curves.len()));
    if batch.layout().samples > MAX_SAMPLES {
        return;
    }
    let widths = PointWidths::skipping(&curves, |i| source.invalid(i).is_some()).ok().flatten();
    let widths = widths.as_ref().map(|w| w as &dyn Widths);
    // At most about 64 chunks a run: 500 chunks of an input of 14 000
    // samples, in the 36 runs under instrumentation, passed the fuzzer's
    // 10 s on a loaded machine (the command itself takes chunks of 32 768).
    let small = (1 + data.len() % 97).max(batch.layout().samples as usize / 64);
    for precision in [Precision::F32, Precision::F64] {
        let f32_only = precision == Precision::F32;
        let mut encoders: Vec<Box<dyn Encoder + '_>> = vec![
            Box::new(encode::Csv { derivatives: true, second_derivatives: true, frames: f32_only, widths, first_curve: 0, columns: 0, precision }),
            Box::new(encode::Json { derivatives: true, second_derivatives: true, frames: f32_only, widths, precision }),
            Box::new(encode::Bin { derivatives: true, second_derivatives: true, frames: f32_only, widths, precision }),
        ];
        if f32_only {
            encoders.push(Box::new(encode::Ply { ascii: data.len() % 2 == 0, widths }));
            encoders.push(Box::new(encode::Obj { first_curve: 0 }));
            for usd in [UsdCurves::Linear, UsdCurves::Bezier] {
                encoders.push(Box::new(encode::Usda::new(usd, widths)));
            }
        }
        for encoder in &encoders {
            let whole = encoded(&batch, encoder.as_ref(), CHUNK_SAMPLES);
            let chunked = encoded(&batch, encoder.as_ref(), small);
            assert_eq!(whole, chunked, "chunks of {small} samples");
        }
    }
});
