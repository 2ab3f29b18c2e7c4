//! Writes `examples/groom.hair`: a small generated groom (2000 strands of 12
//! points on a unit hemisphere, drooping under gravity, thinning to the tip)
//! for the quick start and the HAIR round-trip test. With arguments it
//! writes a groom of another size: `STRANDS POINTS OUT`.
//!
//! Run: `cargo run --release --example make_groom [-- 100000 32 big.hair]`

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (strands, points, path) = match args.as_slice() {
        [] => (2000, 12, std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair")),
        [s, p, out] => (s.parse().expect("STRANDS"), p.parse().expect("POINTS"), out.into()),
        _ => panic!("usage: make_groom [STRANDS POINTS OUT]"),
    };
    let hair = splajn::workload::groom(strands, points);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
    hair.write(&mut out)?;
    println!("wrote {} ({strands} strands, {} points)", path.display(), strands * points);
    Ok(())
}
