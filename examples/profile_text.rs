//! Times the text formats' f32 formatting (`splajn::io::text::push_f32`:
//! `ryu`'s shortest round-trip digits, made plain decimal) against `ryu`'s
//! digits alone, on values of the size samples have, interleaved so that
//! both see the same machine: what the plain form costs.
//!
//! Run: `cargo run --release --example profile_text [MILLIONS]`.

use std::time::Instant;

use splajn::io::text::push_f32;

fn main() {
    let millions: usize = std::env::args().nth(1).map_or(10, |s| s.parse().expect("a count in millions"));
    let mut rng = splajn::workload::Rng::new(7);
    let values: Vec<f32> = (0..millions * 1_000_000).map(|_| ((rng.unit() - 0.5) * 2.0) as f32).collect();
    let mut out: Vec<u8> = Vec::with_capacity(values.len() * 12);
    let (mut ours, mut ryu_best) = (f64::INFINITY, f64::INFINITY);
    let mut buffer = ryu::Buffer::new();
    for _ in 0..5 {
        out.clear();
        let t = Instant::now();
        for &x in &values {
            push_f32(&mut out, x);
            out.push(b',');
        }
        ours = ours.min(t.elapsed().as_secs_f64());
        let bytes = out.len();
        out.clear();
        let t = Instant::now();
        for &x in &values {
            out.extend_from_slice(buffer.format_finite(x).as_bytes());
            out.push(b',');
        }
        ryu_best = ryu_best.min(t.elapsed().as_secs_f64());
        std::hint::black_box((bytes, out.len()));
    }
    let per = |s: f64| s / values.len() as f64 * 1e9;
    println!("push_f32 {:.1} ns/value, ryu alone {:.1} ns/value ({} values)", per(ours), per(ryu_best), values.len());
}
