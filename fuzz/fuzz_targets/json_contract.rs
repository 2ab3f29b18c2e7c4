//! The JSON contract: parsing never panics, every parsed curve builds or
//! fails with an error, and what parses serializes back to the same input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use splajn::io::spec;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(input) = spec::parse(text) else { return };
    for (i, c) in input.curves.iter().enumerate() {
        let _ = c.build(i);
        let _ = c.sampling(0);
    }
    // Serialize writes every f64 in shortest round-trip form and parse reads
    // it correctly rounded, so the round trip is exact.
    let again = serde_json::to_string(&input).expect("a parsed input serializes");
    let back = spec::parse(&again).unwrap_or_else(|e| panic!("{again} does not parse back: {e}"));
    assert_eq!(back, input, "round trip through {again}");
});
