//! The .hair reader: never panics or allocates beyond the file's length,
//! reads the same from a slice and from a stream, and whatever it reads
//! writes back to bytes that read back the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use splajn::io::hair::HairFile;

fuzz_target!(|data: &[u8]| {
    // The stream reader gives what the slice parser gives: the same error,
    // or a file that writes the same bytes (NaN attributes are not equal
    // to themselves, so bytes, not values).
    let parsed = HairFile::parse(data);
    match (&parsed, HairFile::read(&mut &data[..], data.len() as u64)) {
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (Ok(a), Ok(b)) => {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            assert_eq!(a.write(&mut x).is_ok(), b.write(&mut y).is_ok());
            assert!(x == y, "parse and read gave different files");
        }
        (a, b) => panic!("parse gave {:?}, read {:?}", a.as_ref().err(), b.err()),
    }
    let Ok(hair) = parsed else { return };
    assert_eq!(hair.strands().map(<[_]>::len).sum::<usize>(), hair.points.len());
    let mut first = Vec::new();
    // Strands longer than 65536 points cannot be written: an error, fine.
    if hair.write(&mut first).is_err() {
        return;
    }
    let again = HairFile::parse(&first).expect("a written file reads back");
    let mut second = Vec::new();
    again.write(&mut second).expect("writes again");
    // Bytes, not values: thickness and colour may hold NaN.
    assert!(first == second, "write → parse → write changed the bytes");
});
