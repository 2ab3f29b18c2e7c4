//! The JSON contract: parsing never panics, every parsed curve builds or
//! fails with an error that names it, what parses serializes back to the
//! same input, and reading curve by curve (`--keep-going`'s
//! `spec::parse_each`) agrees with reading the whole: the same curves
//! where the whole parses, and where it fails in curve k, curves before
//! k parsed and k not.
#![no_main]

use libfuzzer_sys::fuzz_target;
use splajn::io::spec;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let each = spec::parse_each(text);
    let input = match spec::parse(text) {
        Ok(input) => input,
        Err(e) => {
            if let (Some(k), Ok(each)) = (e.curve, &each) {
                assert!(each[..k].iter().all(Result::is_ok) && each[k].is_err(), "{e}: curve by curve {each:?}");
            }
            return;
        }
    };
    let each = each.unwrap_or_else(|e| panic!("the whole parses, curve by curve not: {e}"));
    assert_eq!(each.len(), input.curves.len());
    for (i, c) in input.curves.iter().enumerate() {
        assert_eq!(each[i].as_ref().ok(), Some(c), "curve {i} read alone");
        for e in [c.build(i).err(), c.sampling(i).err()].into_iter().flatten() {
            assert!(e.to_string().starts_with(&format!("curve {i}: ")), "{e}");
        }
    }
    // Serialize writes every f64 in shortest round-trip form and parse reads
    // it correctly rounded, so the round trip is exact.
    let again = serde_json::to_string(&input).expect("a parsed input serializes");
    let back = spec::parse(&again).unwrap_or_else(|e| panic!("{again} does not parse back: {e}"));
    assert_eq!(back, input, "round trip through {again}");
});
