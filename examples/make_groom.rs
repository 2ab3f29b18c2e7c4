//! Writes `examples/groom.hair`: a small generated groom (2000 strands of 12
//! points on a unit hemisphere, drooping under gravity, thinning to the tip)
//! for the quick start and the HAIR round-trip test. With arguments it
//! writes a groom of another size: `STRANDS POINTS OUT`.
//!
//! Run: `cargo run --release --example make_groom [-- 100000 32 big.hair]`

const USAGE: &str = "usage: make_groom [STRANDS POINTS OUT.hair] (default: 2000 strands of 12 points into examples/groom.hair)";

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = |why: &str| -> std::io::Result<()> {
        eprintln!("make_groom: {why}\n{USAGE}");
        std::process::exit(2)
    };
    let (strands, points, path): (usize, usize, std::path::PathBuf) = match args.as_slice() {
        [] => (2000, 12, std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair")),
        [h] if h == "-h" || h == "--help" => {
            println!("{USAGE}");
            return Ok(());
        }
        [s, p, out] => match (s.parse(), p.parse()) {
            (Ok(s), Ok(p)) if s > 0 && p >= 2 => (s, p, out.into()),
            _ => return usage(&format!("STRANDS must be a whole number above 0 and POINTS one of at least 2, not {s:?} and {p:?}")),
        },
        _ => return usage("expected no arguments or three"),
    };
    let hair = splajn::workload::groom(strands, points);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
    hair.write(&mut out)?;
    println!("wrote {} ({strands} strands, {} points)", path.display(), strands * points);
    Ok(())
}
