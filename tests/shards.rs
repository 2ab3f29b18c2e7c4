//! `splajn eval --curves START:COUNT --manifest FILE`: the shards of an
//! input concatenate to exactly the whole run's samples, CSV keeps the
//! input's curve indices, and each manifest places its shard and checks
//! its bytes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn splajn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_splajn")).args(args).env("XDG_RUNTIME_DIR", "/tmp").output().expect("runs")
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

mod scratch;

fn tmp(name: &str) -> PathBuf {
    scratch::dir("shards").join(name)
}

fn groom() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair")
}

/// A `bin` file's header, per-curve table and samples.
fn bin_parts(bytes: &[u8]) -> (u32, Vec<(u32, u32)>, &[u8]) {
    assert_eq!(&bytes[..4], b"SPLJ");
    let u = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
    let curves = u(8) as usize;
    let table = (0..curves).map(|c| (u(16 + 8 * c), u(20 + 8 * c))).collect();
    (u(12), table, &bytes[16 + 8 * curves..])
}

fn manifest(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Lower-case hex SHA-256, by the `sha2` crate the command also uses;
/// `sha256sum` of the file gives the same.
fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Ranges that cover the input's 2000 strands, uneven, one of them empty.
const RANGES: [(usize, usize); 5] = [(0, 1), (1, 700), (701, 0), (701, 1000), (1701, 299)];

#[test]
fn bin_shards_concatenate_to_the_whole_run() {
    let g = groom();
    let g = g.to_str().unwrap();
    let whole = tmp("whole.bin");
    ok(splajn(&["eval", g, "-q", "--backend", "cpu", "--derivatives", "-o", whole.to_str().unwrap()]));
    let whole = std::fs::read(&whole).unwrap();
    let (flags, table, _) = bin_parts(&whole);
    assert_eq!((flags, table.len()), (1, 2000));
    // Per curve: positions then derivatives, so the shards' payloads are the whole's in order.
    let mut payload = Vec::new();
    let mut curves = Vec::new();
    let mut next_sample = 0u64;
    for (start, count) in RANGES {
        let out = tmp(&format!("shard-{start}.bin"));
        let man = tmp(&format!("shard-{start}.json"));
        let range = format!("{start}:{count}");
        ok(splajn(&["eval", g, "-q", "--backend", "cpu", "--derivatives", "--curves", &range, "-o", out.to_str().unwrap(), "--manifest", man.to_str().unwrap()]));
        let bytes = std::fs::read(&out).unwrap();
        let (f, t, data) = bin_parts(&bytes);
        assert_eq!((f, t.len()), (1, count));
        payload.extend_from_slice(data);
        curves.extend(t.iter().copied());
        let m = manifest(&man);
        let samples: u64 = t.iter().map(|&(_, s)| u64::from(s)).sum();
        assert_eq!(m["curves"], serde_json::json!({"start": start, "count": count, "total": 2000}));
        assert_eq!(m["samples"], serde_json::json!({"first": next_sample, "count": samples}));
        assert_eq!(m["format"], "bin");
        assert_eq!(m["bytes"], bytes.len() as u64);
        assert_eq!(m["sha256"], sha256(&bytes));
        next_sample += samples;
    }
    assert_eq!(curves, table);
    assert!(payload == bin_parts(&whole).2, "the shards' samples differ from the whole run's");
}

#[test]
fn csv_shards_keep_the_inputs_curve_indices() {
    let g = groom();
    let g = g.to_str().unwrap();
    let whole = String::from_utf8(ok(splajn(&["eval", g, "-q", "--backend", "cpu", "--format", "csv"])).stdout).unwrap();
    let (header, body) = whole.split_once('\n').unwrap();
    let mut joined = String::new();
    for (start, count) in RANGES {
        let out = String::from_utf8(ok(splajn(&["eval", g, "-q", "--backend", "cpu", "--format", "csv", "--curves", &format!("{start}:{count}")])).stdout).unwrap();
        let (h, b) = out.split_once('\n').unwrap();
        assert_eq!(h, header);
        if let Some(first) = b.lines().next() {
            assert!(first.starts_with(&format!("{start},0,0,")), "{first}");
        }
        joined.push_str(b);
    }
    assert!(joined == body, "the CSV shards differ from the whole run");
}

#[test]
fn hair_shards_carry_their_strands_attributes() {
    let g = groom();
    let g = g.to_str().unwrap();
    let whole = tmp("whole.hair");
    ok(splajn(&["eval", g, "-q", "--backend", "cpu", "-o", whole.to_str().unwrap()]));
    let whole = splajn::io::hair::HairFile::parse(&std::fs::read(&whole).unwrap()).unwrap();
    let (mut points, mut thickness, mut counts) = (Vec::new(), Vec::new(), Vec::new());
    for (start, count) in RANGES {
        let out = tmp(&format!("shard-{start}.hair"));
        ok(splajn(&["eval", g, "-q", "--backend", "cpu", "--curves", &format!("{start}:{count}"), "-o", out.to_str().unwrap()]));
        let h = splajn::io::hair::HairFile::parse(&std::fs::read(&out).unwrap()).unwrap();
        points.extend(h.points);
        thickness.extend(h.thickness.unwrap_or_default());
        counts.extend(h.strand_points);
    }
    assert_eq!(counts, whole.strand_points);
    assert!(points == whole.points);
    assert!(Some(thickness) == whole.thickness);
}

#[test]
fn bad_ranges_are_refused_and_errors_name_the_inputs_curve() {
    let g = groom();
    let out = splajn(&["eval", g.to_str().unwrap(), "-q", "--curves", "1990:11", "-o", tmp("past.csv").to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--curves 1990:11 ends at 2001, past the input's 2000 strands"), "{err}");
    for bad in ["12", "a:3", "3:-1", ":"] {
        let out = splajn(&["eval", g.to_str().unwrap(), "-q", "--curves", bad]);
        assert!(!out.status.success(), "{bad}");
    }
    // Curve 3 has one point; the shard 2:2 reports it under its index in the input.
    let json = tmp("bad.json");
    let curve = |points: &str| format!(r#"{{"points": {points}, "kind": "catmull-rom", "samples_per_segment": 2}}"#);
    let ok3 = curve("[[0, 0], [1, 1], [2, 0]]");
    std::fs::write(&json, format!(r#"{{"curves": [{ok3}, {ok3}, {ok3}, {}]}}"#, curve("[[0, 0]]"))).unwrap();
    let out = splajn(&["eval", json.to_str().unwrap(), "-q", "--curves", "2:2"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("curve 3:"), "{err}");
}

/// A curve whose fields are invalid fails the shards that read it, not
/// the others: every shard checked every curve's fields, so one bad curve
/// stopped all the shards of a job. With `--manifest` the curves before
/// the shard are read too (their samples place the shard's).
#[test]
fn a_curve_with_invalid_fields_fails_only_the_shards_that_read_it() {
    let json = tmp("field.json");
    let good = r#"{"points": [[0, 0], [1, 1], [2, 0]], "kind": "catmull-rom", "samples_per_segment": 2}"#;
    let bad = r#"{"points": [[0, 0], [1, 1], [2, 0]], "kind": "catmull-rom", "tension": 0.5, "samples_per_segment": 2}"#;
    std::fs::write(&json, format!(r#"{{"curves": [{good}, {bad}, {good}]}}"#)).unwrap();
    let run = |range: &str, manifest: bool| {
        let (out, m) = (tmp(&format!("field-{range}.csv")), tmp(&format!("field-{range}.json")));
        let mut args = vec!["eval", json.to_str().unwrap(), "-q", "--curves", range, "-o", out.to_str().unwrap()];
        if manifest {
            args.extend(["--manifest", m.to_str().unwrap()]);
        }
        splajn(&args)
    };
    for (range, manifest) in [("0:1", false), ("0:1", true), ("2:1", false)] {
        ok(run(range, manifest));
    }
    for (range, manifest) in [("1:1", false), ("0:3", false), ("2:1", true)] {
        let out = run(range, manifest);
        assert!(!out.status.success(), "{range}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(r#"curve 1: "tension" does not apply to kind "catmull-rom""#), "{range}: {err}");
    }
    let csv = std::fs::read_to_string(tmp("field-2:1.csv")).unwrap();
    assert!(csv.lines().nth(1).is_some_and(|l| l.starts_with("2,")), "the shard keeps the input's curve index: {csv}");
}

/// The format's own checks and OBJ's polyline names use the curve's index
/// in the whole input, as the other errors and csv do; they used its index
/// in the shard.
#[test]
fn obj_names_and_format_errors_use_the_inputs_curve_index() {
    let json = tmp("formats.json");
    let curve = |points: &str, n: u32| format!(r#"{{"points": {points}, "kind": "catmull-rom", "samples_per_segment": {n}}}"#);
    let flat = curve("[[0, 0, 0], [1, 1, 0], [2, 0, 0]]", 2);
    std::fs::write(&json, format!(r#"{{"curves": [{flat}, {flat}, {flat}, {}, {}]}}"#, curve("[[0, 0, 0, 0], [1, 1, 0, 1], [2, 0, 0, 2]]", 2), curve("[[0, 0, 0], [1, 1, 0], [2, 0, 0]]", 40000))).unwrap();
    let j = json.to_str().unwrap();
    let obj = String::from_utf8(ok(splajn(&["eval", j, "-q", "--backend", "cpu", "--format", "obj", "--curves", "1:2"])).stdout).unwrap();
    let names: Vec<&str> = obj.lines().filter(|l| l.starts_with("o ")).collect();
    assert_eq!(names, ["o curve1", "o curve2"]);
    let out = splajn(&["eval", j, "-q", "--backend", "cpu", "--format", "usda", "--curves", "2:2", "-o", tmp("four.usda").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("curve 3 is 4-D"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = splajn(&["eval", j, "-q", "--backend", "cpu", "--format", "hair", "--curves", "4:1", "-o", tmp("long.hair").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("curve 4 has 80001 points"), "{}", String::from_utf8_lossy(&out.stderr));
    // A derivative in u that overflows f32 (knots 10⁻³⁰ apart) is found as
    // the samples are written: it named the curve's index in the shard.
    let tiny = tmp("tiny.json");
    let knots = r#"{"points": [[0, 0], [1, 1], [2, 0]], "kind": "hermite", "knots": [0, 1e-30, 2e-30], "samples_per_segment": 4}"#;
    std::fs::write(&tiny, format!(r#"{{"curves": [{flat}, {flat}, {flat}, {knots}]}}"#)).unwrap();
    for (range, format) in [("2:2", "csv"), ("3:1", "json"), ("1:3", "bin")] {
        let out = splajn(&["eval", tiny.to_str().unwrap(), "-q", "--backend", "cpu", "--derivatives", "2", "--format", format, "--curves", range, "-o", tmp(&format!("tiny-{range}.{format}")).to_str().unwrap()]);
        assert!(!out.status.success(), "{range}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("tiny.json: curve 3 segment 0: its second derivative in u overflows f32"), "{range} {format}: {err}");
    }
}

/// `-o` naming a directory (or ending in `/`) was refused only at the
/// final rename, after the whole job.
#[test]
fn an_output_naming_a_directory_is_refused_before_the_job() {
    let g = groom();
    let dir = scratch::dir("shards");
    for bad in [dir.to_str().unwrap().to_string(), format!("{}/new/", dir.display()), format!("{}/", tmp("file.csv").display())] {
        let out = splajn(&["eval", g.to_str().unwrap(), "-q", "--backend", "cpu", "-o", &bad]);
        assert_eq!(out.status.code(), Some(1), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("directory; give a file's name (nothing was written)"), "{bad}: {err}");
    }
}

/// With `--keep-going`, a curve that does not parse (an unknown kind) or
/// has no points widens no shard's csv header, as it widens none of the
/// whole run's: the shards took it for 3-D (the width of no points), so
/// their rows had an empty `z` column that the whole run's lack, and did
/// not concatenate to it.
#[test]
fn csv_shards_with_curves_left_out_have_the_whole_runs_columns() {
    let json = tmp("unparsed.json");
    let good = r#"{"points": [[0, 0], [1, 1], [2, 0]], "kind": "catmull-rom", "samples_per_segment": 2}"#;
    let unknown = r#"{"points": [[0, 0], [1, 1], [2, 0]], "kind": "catmull", "samples_per_segment": 2}"#;
    let empty = r#"{"points": [], "kind": "catmull-rom", "samples_per_segment": 2}"#;
    std::fs::write(&json, format!(r#"{{"curves": [{good}, {unknown}, {good}, {empty}, {good}]}}"#)).unwrap();
    let j = json.to_str().unwrap();
    let run = |extra: &[&str]| {
        let out = splajn(&[&["eval", j, "-q", "--keep-going"], extra].concat());
        assert!(matches!(out.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    let whole = run(&[]);
    let (header, body) = whole.split_once('\n').unwrap();
    assert_eq!(header, "curve,segment,t,u,x,y");
    let mut joined = String::new();
    for range in ["0:2", "2:1", "3:2"] {
        let out = run(&["--curves", range]);
        let (h, b) = out.split_once('\n').unwrap();
        assert_eq!(h, header, "{range}");
        joined.push_str(b);
    }
    assert_eq!(joined, body, "the CSV shards differ from the whole run");
}
