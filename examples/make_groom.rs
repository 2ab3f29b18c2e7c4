//! Writes `examples/groom.hair`: a small generated groom (2000 strands of 12
//! points on a unit hemisphere, drooping under gravity, thinning to the tip)
//! for the quick start and the HAIR round-trip test.
//!
//! Run: `cargo run --release --example make_groom`

use splajn::io::hair::HairFile;

/// xorshift64*, so the groom is the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
}

fn main() -> std::io::Result<()> {
    const STRANDS: usize = 2000;
    const POINTS: usize = 12;
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let (mut points, mut thickness, mut colors) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..STRANDS {
        // A root on the upper hemisphere, growing along the normal.
        let (theta, z) = (rng.next() * std::f32::consts::TAU, rng.next() * 0.9 + 0.1);
        let r = (1.0 - z * z).sqrt();
        let normal = [r * theta.cos(), z, r * theta.sin()];
        let mut p = normal;
        let mut dir = normal;
        let length = 0.6 + 0.4 * rng.next();
        let step = length / (POINTS - 1) as f32;
        let shade = 0.3 + 0.2 * rng.next();
        for i in 0..POINTS {
            points.push(p);
            let f = i as f32 / (POINTS - 1) as f32;
            thickness.push(0.02 * (1.0 - 0.8 * f));
            colors.push([shade + 0.2 * f, shade * 0.7, shade * 0.4]);
            // Gravity bends the direction down; a little noise curls it.
            dir = [dir[0] + 0.05 * (rng.next() - 0.5), dir[1] - 0.25, dir[2] + 0.05 * (rng.next() - 0.5)];
            let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            dir = dir.map(|d| d / len);
            p = [p[0] + dir[0] * step, p[1] + dir[1] * step, p[2] + dir[2] * step];
        }
    }
    let mut info = [0u8; 88];
    let text = b"splajn example groom (examples/make_groom.rs)";
    info[..text.len()].copy_from_slice(text);
    let hair = HairFile {
        strand_points: vec![POINTS as u32; STRANDS],
        points,
        thickness: Some(thickness),
        transparency: None,
        colors: Some(colors),
        default_segments: (POINTS - 1) as u32,
        default_thickness: 0.02,
        default_transparency: 0.0,
        default_color: [0.4, 0.3, 0.2],
        info,
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
    hair.write(&mut out)?;
    println!("wrote {} ({STRANDS} strands, {} points)", path.display(), STRANDS * POINTS);
    Ok(())
}
