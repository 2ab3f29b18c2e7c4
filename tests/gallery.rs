//! The gallery (examples/gallery/): every construction of the lecture on a
//! small input. This test re-evaluates each input with the f64 reference
//! and compares with the committed sample data, so that an unintended
//! change in any construction fails. `scripts/gallery.sh` renders the
//! pictures and, with `SPLAJN_UPDATE_GALLERY=1`, rewrites the data.

use std::path::{Path, PathBuf};

use splajn::io::spec;

/// The committed data is printed with 17 significant digits; a change
/// below this (relative to the curve's largest coordinate) is round-off
/// from a reordering of operations, anything above is a change of the math.
const GALLERY_TOLERANCE: f64 = 1e-10;

fn inputs() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/gallery");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json") && !p.to_string_lossy().ends_with(".samples.json"))
        .collect();
    v.sort();
    v
}

/// Positions of every curve of a gallery input, in the sample order.
fn evaluate(path: &Path) -> Vec<Vec<[f64; 4]>> {
    let input = spec::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
    input
        .curves
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let c = s.build(i).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let (pos, _) = c.sample_plan(&s.sampling(0).unwrap()).unwrap();
            pos.iter().map(|p| p.to_array()).collect()
        })
        .collect()
}

#[test]
fn gallery_samples_match_the_committed_data() {
    let inputs = inputs();
    assert!(inputs.len() >= 9, "gallery inputs missing: {inputs:?}");
    let update = std::env::var("SPLAJN_UPDATE_GALLERY").is_ok_and(|v| v == "1");
    for path in inputs {
        let fresh = evaluate(&path);
        let data = path.with_extension("samples.json");
        if update {
            std::fs::write(&data, serde_json::to_string(&fresh).unwrap()).unwrap();
            continue;
        }
        let text = std::fs::read_to_string(&data).unwrap_or_else(|_| panic!("{} missing: run scripts/gallery.sh", data.display()));
        let committed: Vec<Vec<[f64; 4]>> = serde_json::from_str(&text).unwrap();
        assert_eq!(committed.len(), fresh.len(), "{}: curve count", path.display());
        for (ci, (a, b)) in committed.iter().zip(&fresh).enumerate() {
            assert_eq!(a.len(), b.len(), "{} curve {ci}: sample count", path.display());
            let scale = a.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
            for (j, (p, q)) in a.iter().zip(b).enumerate() {
                for k in 0..4 {
                    assert!((p[k] - q[k]).abs() <= GALLERY_TOLERANCE * scale, "{} curve {ci} sample {j}: committed {p:?}, now {q:?}", path.display());
                }
            }
        }
    }
}
