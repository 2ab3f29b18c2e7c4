//! The .hair reader: never panics or allocates beyond the file's length,
//! reads the same from a slice and from a stream, and whatever it reads
//! writes back to bytes that read back the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use splajn::io::hair::HairFile;

fuzz_target!(|data: &[u8]| {
    // The stream reader gives what the slice parser gives, error or file.
    let parsed = HairFile::parse(data);
    assert_eq!(HairFile::read(&mut &data[..], data.len() as u64).map_err(|e| e.to_string()), parsed.clone().map_err(|e| e.to_string()));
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
