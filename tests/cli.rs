//! The `splajn` command end to end: the JSON contract, every output format,
//! HAIR round trips, and every kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use splajn::io::hair::HairFile;

fn splajn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_splajn")).args(args).env("XDG_RUNTIME_DIR", "/tmp").output().expect("runs")
}

mod scratch;

fn tmp(name: &str) -> PathBuf {
    scratch::dir("cli").join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Runs a bad input and returns stderr; checks the exit code and that no
/// output file appeared.
fn fails(input: &Path, extra: &[&str]) -> String {
    let out_file = tmp(&format!("{}.out.csv", input.file_name().unwrap().to_string_lossy()));
    let mut args = vec!["eval", input.to_str().unwrap(), "-o", out_file.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = splajn(&args);
    assert!(!out.status.success(), "should fail: {}", String::from_utf8_lossy(&out.stdout));
    assert!(!out_file.exists(), "a failed run left {}", out_file.display());
    // This run's temp file only: other tests write beside it at the same time.
    let dir = out_file.parent().unwrap();
    let own = format!(".{}.splajn-", out_file.file_name().unwrap().to_string_lossy());
    assert!(std::fs::read_dir(dir).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(&own)), "temp file left behind");
    String::from_utf8(out.stderr).unwrap()
}

/// f32 samples of coordinates ≤ 4 (the GPU tolerance of tests/gpu.rs:
/// 32 · 2⁻²⁴ · scale); NaN in `want` marks an empty field.
fn near(got: &[&str], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        if w.is_nan() {
            assert!(g.is_empty(), "{got:?}");
        } else {
            let g: f64 = g.parse().unwrap();
            assert!((g - w).abs() <= 32.0 * 4.0 / (1u64 << 24) as f64, "{got:?} vs {want:?}");
        }
    }
}

const TWO: &str = r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0], [1, 2], [3, 1]]},
  {"kind": "hermite", "samples_per_segment": 3, "start": "not-a-knot", "end": {"second": [0, 0, 1]},
   "points": [[0, 0, 0], [1, 1, 1], [2, 0, 1], [3, 1, 0]]}
]}"#;

#[test]
fn csv_has_the_contract_header_and_m_n_plus_one_samples_per_curve() {
    let input = write("two.json", TWO);
    let csv = ok(&splajn(&["eval", input.to_str().unwrap(), "--derivatives", "--quiet"]));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "curve,segment,t,u,x,y,z,dx,dy,dz");
    // Curve 0: 2 segments × 4 + 1; curve 1: 3 segments × 3 + 1.
    assert_eq!(lines.iter().filter(|l| l.starts_with("0,")).count(), 9);
    assert_eq!(lines.iter().filter(|l| l.starts_with("1,")).count(), 10);
    assert_eq!(lines[1], "0,0,0,0,0,0,,0.5,1,");
    // u = segment + t on uniform curves.
    assert!(lines[3].starts_with("0,0,0.5,0.5,"), "{}", lines[3]);
    // The last sample of a curve is t = 1 of its last segment: the last point.
    assert!(lines[9].starts_with("0,1,1,2,"), "{}", lines[9]);
    near(&lines[9].split(',').skip(4).collect::<Vec<_>>(), &[3.0, 1.0, f64::NAN, 1.0, -0.5, f64::NAN]);
    assert!(lines[19].starts_with("1,2,1,3,"));
    near(&lines[19].split(',').skip(4).take(3).collect::<Vec<_>>(), &[3.0, 1.0, 0.0]);
}

#[test]
fn every_output_format_holds_the_same_samples() {
    let input = write("formats.json", TWO);
    let i = input.to_str().unwrap();
    let json: serde_json::Value = serde_json::from_str(&ok(&splajn(&["eval", i, "--format", "json", "-q", "--derivatives"]))).unwrap();
    assert_eq!(json["curves"][0]["positions"].as_array().unwrap().len(), 9);
    let last: Vec<String> = json["curves"][1]["positions"][9].as_array().unwrap().iter().map(|v| v.to_string()).collect();
    near(&last.iter().map(String::as_str).collect::<Vec<_>>(), &[3.0, 1.0, 0.0]);
    assert_eq!(json["curves"][1]["derivatives"].as_array().unwrap().len(), 10);

    let bin_path = tmp("out.bin");
    ok(&splajn(&["eval", i, "-o", bin_path.to_str().unwrap(), "-q"]));
    let bin = std::fs::read(&bin_path).unwrap();
    assert_eq!(&bin[..4], b"SPLJ");
    let u = |k: usize| u32::from_le_bytes(bin[4 * k..4 * k + 4].try_into().unwrap());
    assert_eq!((u(1), u(2), u(3)), (1, 2, 0));
    assert_eq!((u(4), u(5), u(6), u(7)), (2, 9, 3, 10));
    assert_eq!(bin.len(), 32 + 4 * (9 * 2 + 10 * 3));
    let f = |k: usize| f32::from_le_bytes(bin[32 + 4 * k..36 + 4 * k].try_into().unwrap());
    near(&[&f(16).to_string(), &f(17).to_string()], &[3.0, 1.0]);

    let ply = ok(&splajn(&["eval", i, "--format", "ply", "--ascii", "-q"]));
    assert!(ply.contains("format ascii 1.0\n") && ply.contains("element vertex 19\n") && ply.contains("element edge 17\n"), "{ply}");
    assert_eq!(ply.lines().count(), 11 + 19 + 17);
    // Binary by default: the header, then 19 vertices of 3 f32 and 17 edges of 2 i32.
    let out = splajn(&["eval", i, "--format", "ply", "-q"]);
    assert!(out.status.success());
    let end = out.stdout.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    assert!(String::from_utf8_lossy(&out.stdout[..end]).contains("format binary_little_endian 1.0\n"));
    assert_eq!(out.stdout.len() - end, 19 * 12 + 17 * 8);
    let edge = |k: usize| i32::from_le_bytes(out.stdout[end + 19 * 12 + 4 * k..end + 19 * 12 + 4 * k + 4].try_into().unwrap());
    // Curve 1's strip starts at vertex 9: its first edge is (9, 10), the ninth edge.
    assert_eq!((edge(0), edge(1), edge(16), edge(17)), (0, 1, 9, 10));
    let obj = ok(&splajn(&["eval", i, "--format", "obj", "-q"]));
    assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 19);
    assert_eq!(obj.lines().filter(|l| l.starts_with("l ")).count(), 2);
    assert!(obj.contains("\nl 1 2 3 4 5 6 7 8 9\n"));
}

#[test]
fn gpu_and_cpu_backends_agree() {
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    let i = input.to_str().unwrap();
    let cpu = ok(&splajn(&["eval", i, "--backend", "cpu", "-q", "--derivatives"]));
    let gpu = splajn(&["eval", i, "--backend", "gpu", "--derivatives"]);
    if !gpu.status.success() {
        assert!(std::env::var("SPLAJN_REQUIRE_GPU").map_or(true, |v| v != "1"), "GPU required: {}", String::from_utf8_lossy(&gpu.stderr));
        eprintln!("skipping the GPU half: no adapter");
        return;
    }
    assert!(String::from_utf8_lossy(&gpu.stderr).contains("backend gpu"));
    let gpu = String::from_utf8(gpu.stdout).unwrap();
    for (a, b) in cpu.lines().zip(gpu.lines()).skip(1) {
        for (x, y) in a.split(',').zip(b.split(',')).skip(3) {
            let (x, y): (f64, f64) = (x.parse().unwrap_or(0.0), y.parse().unwrap_or(0.0));
            // The GPU's test tolerance (tests/gpu.rs) for coordinates below 20.
            assert!((x - y).abs() <= 32.0 * 20.0 / (1u64 << 24) as f64, "{a} vs {b}");
        }
    }
}

#[test]
fn hair_round_trip_keeps_strands_and_resamples_attributes() {
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let out = tmp("groom-out.hair");
    ok(&splajn(&["eval", groom.to_str().unwrap(), "--kind", "catmull-rom", "--samples", "4", "-o", out.to_str().unwrap(), "-q"]));
    let before = HairFile::parse(&std::fs::read(&groom).unwrap()).unwrap();
    let after = HairFile::parse(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(after.strand_points.len(), before.strand_points.len());
    // 11 segments × 4 + 1 samples per strand.
    assert!(after.strand_points.iter().all(|&n| n == 45));
    // Samples at t = 0 are the input points; their attributes carry over.
    let (b, a) = (before.strands().nth(7).unwrap(), after.strands().nth(7).unwrap());
    for j in 0..12 {
        for k in 0..3 {
            assert!((a[4 * j][k] - b[j][k]).abs() < 1e-6);
        }
    }
    let (tb, ta) = (before.thickness.as_ref().unwrap(), after.thickness.as_ref().unwrap());
    assert!((ta[7 * 45 + 8] - tb[7 * 12 + 2]).abs() < 1e-7);
    assert!((ta[7 * 45 + 2] - (tb[7 * 12] + tb[7 * 12 + 1]) / 2.0).abs() < 1e-7, "halfway between points");
    assert!(after.colors.is_some());
    // And the tessellated file reads back in as input.
    let again = tmp("again.csv");
    ok(&splajn(&["eval", out.to_str().unwrap(), "--kind", "hermite", "--samples", "1", "-o", again.to_str().unwrap(), "-q"]));
    // Read from the file by its name, from its bytes by its magic under
    // another name, and through a pipe: the same samples.
    let renamed = tmp("groom-by-magic.dat");
    std::fs::copy(&groom, &renamed).unwrap();
    let eval = |input: &str| ok(&splajn(&["eval", input, "--kind", "catmull-rom", "--samples", "3", "--format", "csv", "-q"]));
    let by_name = eval(groom.to_str().unwrap());
    assert_eq!(eval(renamed.to_str().unwrap()), by_name);
    #[cfg(unix)]
    {
        let fifo = tmp("groom-fifo.hair");
        let _ = std::fs::remove_file(&fifo);
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let (from, to) = (groom.clone(), fifo.clone());
        let writer = std::thread::spawn(move || std::fs::write(&to, std::fs::read(&from).unwrap()).unwrap());
        assert_eq!(eval(fifo.to_str().unwrap()), by_name);
        writer.join().unwrap();
    }
}

#[test]
fn bad_input_names_the_file_curve_and_point() {
    let cases: &[(&str, &str, &str)] = &[
        ("malformed.json", r#"{"curves": [ {"kind": "hermite", "#, "line 1 column"),
        ("unknown-kind.json", r#"{"curves": [{"kind": "bezier", "samples_per_segment": 2, "points": [[0,0],[1,1]]}]}"#, "unknown variant `bezier`"),
        ("too-few.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0,0],[1,1]]}, {"kind": "catmull-rom", "ends": "open", "samples_per_segment": 2, "points": [[0,0],[1,1],[2,2]]}]}"#, "curve 1: a Catmull–Rom spline with these ends needs at least 4 points, but was given 3"),
        ("mixed.json", r#"{"curves": [{"kind": "hermite", "samples_per_segment": 2, "points": [[0,0],[1,1],[2,2,2]]}]}"#, "curve 0: point 2 has 3 components, but the curve has 2"),
        ("zero.json", r#"{"curves": [{"kind": "hermite", "samples_per_segment": 0, "points": [[0,0],[1,1]]}]}"#, "curve 0: samples per segment must be at least 1"),
        ("phantom.json", r#"{"curves": [{"kind": "cardinal", "tension": 1, "ends": "relaxed", "samples_per_segment": 2, "points": [[0,0],[1,1],[2,0]]}]}"#, "curve 0: phantom ends divide by s"),
        ("huge.json", r#"{"curves": [{"kind": "hermite", "samples_per_segment": 2, "points": [[0,0],[1e400,1]]}]}"#, "number out of range"),
        ("too-many.json", r#"{"curves": [{"kind": "hermite", "samples_per_segment": 4000000000, "points": [[0,0],[1,1],[2,0]]}]}"#, "samples are more than the 4294967295 that can be indexed"),
    ];
    for (name, text, expect) in cases {
        let input = write(name, text);
        let err = fails(&input, &[]);
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(expect), "{name}: expected {expect:?} in {err}");
    }
    let err = fails(Path::new("/nonexistent/curves.json"), &[]);
    assert!(err.contains("/nonexistent/curves.json: cannot read"), "{err}");
}

#[test]
fn bad_hair_files_are_clear_errors() {
    let groom = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair")).unwrap();
    let truncated = tmp("truncated.hair");
    std::fs::write(&truncated, &groom[..groom.len() / 2]).unwrap();
    let err = fails(&truncated, &[]);
    assert!(err.contains("truncated.hair: truncated"), "{err}");
    let mut nan = groom.clone();
    // Strand 0, point 3, coordinate y: header, 2000 u16 counts, then 3 × f32 per point.
    let at = 128 + 2 * 2000 + (3 * 3 + 1) * 4;
    nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let nan_path = tmp("nan.hair");
    std::fs::write(&nan_path, &nan).unwrap();
    let err = fails(&nan_path, &[]);
    assert!(err.contains("strand 0, point 3: coordinate 1 is NaN"), "{err}");
    let groom_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let err = fails(&groom_path, &["--kind", "cardinal", "--tension", "1", "--ends", "relaxed"]);
    assert!(err.contains("groom.hair: the options for its strands: phantom ends divide by s"), "{err}");
    let err = fails(&groom_path, &["--ends", "sideways"]);
    assert!(err.contains("invalid value 'sideways' for '--ends <ENDS>'"), "{err}");
}

#[test]
fn gpu_backend_fails_clearly_without_an_adapter() {
    let input = write("nogpu.json", TWO);
    let out = Command::new(env!("CARGO_BIN_EXE_splajn"))
        .args(["eval", input.to_str().unwrap(), "--backend", "gpu"])
        .env("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--backend gpu: no adapter named like \"no-such-adapter-anywhere\"") || err.contains("no GPU adapter found"), "{err}");
    // auto falls back to the CPU and says so.
    let out = Command::new(env!("CARGO_BIN_EXE_splajn"))
        .args(["eval", input.to_str().unwrap()])
        .env("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("backend cpu"));
}

/// `info` says what `--backend auto` does here, and `eval` of a job large
/// enough for the GPU does just that (`info` once named the adapter that
/// `--backend gpu` takes as "chosen", lavapipe, which auto never picks).
#[test]
fn info_says_which_path_auto_takes() {
    let info = ok(&splajn(&["info"]));
    let auto = info.lines().find_map(|l| l.strip_prefix("--backend auto uses: ")).unwrap_or_else(|| panic!("{info}"));
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let out = tmp("auto.bin");
    let run = splajn(&["eval", input.to_str().unwrap(), "--samples", "40", "-o", out.to_str().unwrap()]);
    assert!(run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    let eval_cpu = err.contains("backend cpu");
    assert_eq!(auto.starts_with("the CPU path"), eval_cpu, "info: {auto}; eval: {err}");
    if eval_cpu {
        assert!(err.contains(auto.trim_start_matches("the CPU path; ")), "info: {auto}; eval: {err}");
    }
}

#[test]
fn every_command_has_help_with_an_example() {
    for cmd in ["eval", "plot", "info", "bench"] {
        let help = ok(&splajn(&[cmd, "--help"]));
        assert!(help.contains("Example"), "{cmd} --help: {help}");
    }
    assert!(ok(&splajn(&["--help"])).contains("eval"));
}

#[test]
fn plot_writes_svg_and_png_of_curves_and_bases() {
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    let svg = tmp("curves.svg");
    ok(&splajn(&["plot", input.to_str().unwrap(), "-o", svg.to_str().unwrap()]));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.matches("<polyline").count() == 12, "6 curves and 6 control polygons");
    for basis in ["hermite", "cardinal", "kochanek-bartels"] {
        let png = tmp(&format!("{basis}.png"));
        let tension: &[&str] = if basis == "hermite" { &[] } else { &["--tension", "0.3"] };
        ok(&splajn(&[&["plot", "--basis", basis][..], tension, &["-o", png.to_str().unwrap()]].concat()));
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    }
    assert!(!splajn(&["plot", "-o", tmp("x.svg").to_str().unwrap()]).status.success());
    // Options that do not apply are refused, not ignored: the basis's
    // parameters with an input (its curves carry their own), an input or
    // a ribbon with a basis (found by review).
    let x = tmp("x.svg");
    let (i, x) = (input.to_str().unwrap(), x.to_str().unwrap());
    for args in [vec!["plot", i, "--tension", "0.5", "-o", x], vec!["plot", i, "--basis", "hermite", "-o", x], vec!["plot", "--basis", "hermite", "--ribbon", "-o", x]] {
        let out = splajn(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"), "{args:?}");
    }
}

/// The vertices of an SVG polyline, in pixels.
fn polyline_points(svg: &str, k: usize) -> Vec<[f64; 2]> {
    let line = svg.split("<polyline points=\"").nth(k + 1).unwrap_or_else(|| panic!("no polyline {k}: {svg}"));
    line.split('"').next().unwrap().split_whitespace().map(|p| {
        let (x, y) = p.split_once(',').unwrap();
        [x.parse().unwrap(), y.parse().unwrap()]
    }).collect()
}

/// `plot` draws the samples `eval` gives, under knots and a non-uniform
/// parametrization too (found by review: it built its rows with u
/// uniform, so "at" samples were drawn at other places, or refused), and
/// takes "at" samples in the order of u (given in any order, their line
/// zig-zagged).
#[test]
fn plot_draws_the_samples_eval_gives() {
    let curves = [
        (r#"{"kind": "hermite", "knots": [0, 0.5, 2], "sampling": {"at": [0, 0.25, 0.5, 1, 1.5, 2]}, "points": [[0, 0], [1, 1], [2, 0]]}"#, false),
        (r#"{"kind": "hermite", "knots": [0, 1, 3], "sampling": {"at": [2.5, 0, 1.25, 3]}, "points": [[0, 0], [1, 1], [2, 0]]}"#, true),
        (r#"{"kind": "catmull-rom", "parametrization": "chordal", "sampling": {"at": [0, 0.5, 1, 1.5, 2]}, "points": [[0, 0], [1, 0], [1, 3], [1.5, 3]]}"#, false),
    ];
    for (k, (curve, unordered)) in curves.into_iter().enumerate() {
        let input = write(&format!("plot-at-{k}.json"), &format!(r#"{{"curves": [{curve}]}}"#));
        let svg = tmp(&format!("plot-at-{k}.svg"));
        ok(&splajn(&["plot", input.to_str().unwrap(), "-o", svg.to_str().unwrap()]));
        let svg = std::fs::read_to_string(&svg).unwrap();
        let csv = ok(&splajn(&["eval", input.to_str().unwrap(), "-q"]));
        // (u, x, y) of each sample, in the order of u.
        let mut samples: Vec<[f64; 3]> = csv.lines().skip(1).map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [f[3], f[4], f[5]]
        }).collect();
        let given: Vec<f64> = samples.iter().map(|s| s[0]).collect();
        samples.sort_by(|a, b| a[0].total_cmp(&b[0]));
        assert_eq!(unordered, given != samples.iter().map(|s| s[0]).collect::<Vec<_>>());
        // The pixels of a point, from the control polygon's first two
        // vertices (equal scales along x and y, y downwards).
        let control = polyline_points(&svg, 0);
        let points: Vec<[f64; 2]> = serde_json::from_str::<serde_json::Value>(curve).unwrap()["points"].as_array().unwrap().iter().map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()]).collect();
        let scale = (control[1][0] - control[0][0]) / (points[1][0] - points[0][0]);
        let pixel = |x: f64, y: f64| [control[0][0] + scale * (x - points[0][0]), control[0][1] - scale * (y - points[0][1])];
        let drawn = polyline_points(&svg, 1);
        assert_eq!(drawn.len(), samples.len(), "{curve}");
        for (d, s) in drawn.iter().zip(&samples) {
            let want = pixel(s[1], s[2]);
            // The SVG writes two decimals: the sample's pixel and the
            // control vertices that place it round by 0.005 each, and the
            // scale from them by 0.01 over a few hundred pixels.
            assert!((d[0] - want[0]).abs() < 0.03 && (d[1] - want[1]).abs() < 0.03, "{curve}: u = {} drawn at {d:?}, eval's at {want:?}", s[0]);
        }
    }
}

/// A narrow picture whose x labels are long looped for ever looking for
/// fewer ticks (found by review); `--basis` options that do not apply are
/// refused, a Kochanek–Bartels tension above 1 too (as the spline refuses
/// it), and a large tension is no "bug in the basis" (its weights' sum
/// rounds off 1 in proportion to its entries); a title's control
/// characters do not make the SVG invalid XML.
#[test]
fn plot_refuses_what_does_not_apply_and_ends() {
    let input = write("narrow.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[-1234567.875, 0], [-1234567.875, 0.046]]}]}"#);
    let svg = tmp("narrow.svg");
    let out = Command::new("timeout").args(["20", env!("CARGO_BIN_EXE_splajn"), "plot", input.to_str().unwrap(), "--title", "a\u{1}b", "-o", svg.to_str().unwrap()]).env("XDG_RUNTIME_DIR", "/tmp").output().unwrap();
    ok(&out);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains(">a\u{fffd}b<") && !text.contains('\u{1}'), "{text}");
    let x = tmp("basis.svg");
    let x = x.to_str().unwrap();
    for (args, says) in [
        (vec!["--basis", "hermite", "--tension", "0.5"], "--tension does not apply to --basis hermite"),
        (vec!["--basis", "cardinal", "--bias", "0.5", "--continuity", "1"], "--bias and --continuity do not apply to --basis cardinal"),
        (vec!["--basis", "kochanek-bartels", "--tension", "5"], "tension 5 gives a negative scale s = -2"),
    ] {
        let out = splajn(&[&["plot"][..], &args, &["-o", x]].concat());
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(says), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    for basis in ["cardinal", "kochanek-bartels"] {
        ok(&splajn(&["plot", "--basis", basis, "--tension=-30000", "-o", x]));
    }
}

/// Runs `splajn eval INPUT ARGS --backend cpu -q` to stdout under an
/// address-space cap of `cap_kib` KiB; returns the bytes it wrote.
fn bytes_under_cap(cap_kib: u64, input: &Path, args: &str) -> u64 {
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {cap_kib} && exec \"$0\" eval \"$1\" {args} --backend cpu -q | wc -c"))
        .arg(env!("CARGO_BIN_EXE_splajn"))
        .arg(input)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}

/// A job of 10⁸ samples runs under a 1 GiB address-space cap: its
/// positions alone would take 1.6 GB unstreamed, so memory must not grow
/// with the samples.
#[test]
fn a_job_larger_than_memory_streams_under_an_address_space_cap() {
    const CAP_KIB: u64 = 1 << 20;
    let (curves, per_segment) = (10_000u64, 5_000u64);
    let samples = curves * (2 * per_segment + 1);
    assert!(samples * 16 > CAP_KIB * 1024, "the job must not fit unstreamed");
    let curve = format!(r#"{{"kind": "catmull-rom", "samples_per_segment": {per_segment}, "points": [[0,0,0],[1,2,0],[3,1,1]]}}"#);
    let text = format!("{{\"curves\": [{}]}}", vec![curve; curves as usize].join(",\n"));
    let input = write("huge-job.json", &text);
    let bytes = bytes_under_cap(CAP_KIB, &input, "--format bin");
    assert_eq!(bytes, 16 + 8 * curves + samples * 3 * 4);
}

/// `--precision f64` writes the f64 reference (`Curve::sample`) of every
/// curve of examples/curves.json (every kind), in csv, json and bin.
///
/// Both sides evaluate the same f64 segments at the same `t`, and the
/// text formats print f64 in shortest round-trip form, so they agree to
/// the last bit; 1e-12 of the curve's scale allows for nothing but a
/// different order of the same f64 operations.
#[test]
fn precision_f64_writes_the_f64_reference_in_csv_json_and_bin() {
    const F64_REFERENCE_TOLERANCE: f64 = 1e-12;
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    let i = input.to_str().unwrap();
    let spec = splajn::io::spec::parse(&std::fs::read_to_string(&input).unwrap()).unwrap();
    let reference: Vec<(usize, Vec<glam::DVec4>, Vec<glam::DVec4>)> = spec
        .curves
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let curve = c.build(k).unwrap();
            let (p, v) = curve.sample_plan(&c.sampling(0).unwrap()).unwrap();
            (curve.dim(), p, v)
        })
        .collect();
    let check = |what: &str, c: usize, k: usize, got: &[f64], derivative: bool| {
        let (dim, p, v) = &reference[c];
        let want = if derivative { v[k] } else { p[k] };
        let scale = if derivative { v.iter() } else { p.iter() }.map(|w| w.abs().max_element()).fold(1.0, f64::max);
        assert_eq!(got.len(), *dim, "{what} curve {c} sample {k}");
        for (d, g) in got.iter().enumerate() {
            assert!((g - want[d]).abs() <= F64_REFERENCE_TOLERANCE * scale, "{what} curve {c} sample {k}: {g} vs {}", want[d]);
        }
    };

    let bin_path = tmp("f64.bin");
    ok(&splajn(&["eval", i, "--precision", "f64", "--derivatives", "-q", "-o", bin_path.to_str().unwrap()]));
    let bin = std::fs::read(&bin_path).unwrap();
    let u = |k: usize| u32::from_le_bytes(bin[4 * k..4 * k + 4].try_into().unwrap()) as usize;
    assert_eq!(u(3), 3, "flags: derivatives and f64");
    let mut at = 16 + 8 * u(2);
    assert_eq!(u(2), reference.len(), "the curve count");
    for (c, r) in reference.iter().enumerate() {
        let (dim, samples) = (u(4 + 2 * c), u(5 + 2 * c));
        assert_eq!(samples, r.1.len());
        for derivative in [false, true] {
            for k in 0..samples {
                let v: Vec<f64> = (0..dim).map(|d| f64::from_le_bytes(bin[at + 8 * d..at + 8 * d + 8].try_into().unwrap())).collect();
                check("bin", c, k, &v, derivative);
                at += 8 * dim;
            }
        }
    }
    assert_eq!(at, bin.len());

    let csv = ok(&splajn(&["eval", i, "--precision", "f64", "--derivatives", "-q"]));
    let mut seen = vec![0usize; reference.len()];
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let c: usize = f[0].parse().unwrap();
        let dim = reference[c].0;
        let width = (f.len() - 4) / 2;
        let num = |s: &[&str]| s[..dim].iter().map(|x| x.parse::<f64>().unwrap()).collect::<Vec<_>>();
        check("csv", c, seen[c], &num(&f[4..4 + width]), false);
        check("csv", c, seen[c], &num(&f[4 + width..]), true);
        seen[c] += 1;
    }
    assert_eq!(seen, reference.iter().map(|r| r.1.len()).collect::<Vec<_>>());

    let json: serde_json::Value = serde_json::from_str(&ok(&splajn(&["eval", i, "--precision", "f64", "--format", "json", "--derivatives", "-q"]))).unwrap();
    for (c, curve) in json["curves"].as_array().unwrap().iter().enumerate() {
        for (key, derivative) in [("positions", false), ("derivatives", true)] {
            let rows = curve[key].as_array().unwrap();
            assert_eq!(rows.len(), reference[c].1.len());
            for (k, row) in rows.iter().enumerate() {
                let v: Vec<f64> = row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                check("json", c, k, &v, derivative);
            }
        }
    }
}

/// f64 is only for the formats that can hold it, on the CPU; `--usd` only
/// for usda; pinned Catmull–Rom only for Catmull–Rom with duplicated ends.
#[test]
fn precision_and_usd_options_refuse_what_they_cannot_write() {
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    let e = fails(&input, &["--precision", "f64", "--format", "ply"]);
    assert!(e.contains("--precision f64 writes csv, json or bin; ply holds f32"), "{e}");
    let e = fails(&input, &["--precision", "f64", "--backend", "gpu"]);
    assert!(e.contains("computed on the CPU"), "{e}");
    let e = fails(&input, &["--usd", "exact"]);
    assert!(e.contains("--usd applies to usda output, not csv"), "{e}");
    let e = fails(&input, &["--format", "usda", "--usd", "catmull-rom"]);
    assert!(e.contains("curve 1 is not one"), "{e}");
    // Catmull–Rom with duplicated ends however it is asked for is one (each
    // of these was refused, found by a hostile sweep); Catmull–Rom's open
    // ends and a Kochanek–Bartels bias are not.
    let same = write(
        "pinned.json",
        r#"{"curves": [
            {"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0, 0], [1, 2, 0], [2, 0, 1]]},
            {"kind": "catmull-rom", "samples_per_segment": 2, "ends": {"start": "duplicate", "end": "duplicate"}, "points": [[0, 0, 0], [1, 2, 0], [2, 0, 1]]},
            {"kind": "catmull-rom", "samples_per_segment": 2, "parametrization": {"alpha": 0}, "points": [[0, 0, 0], [1, 2, 0], [2, 0, 1]]},
            {"kind": "kochanek-bartels", "samples_per_segment": 2, "tension": 0, "bias": 0, "continuity": 0, "points": [[0, 0, 0], [1, 2, 0], [2, 0, 1]]}
        ]}"#,
    );
    let out = ok(&splajn(&["eval", same.to_str().unwrap(), "-q", "--format", "usda", "--usd", "catmull-rom"]));
    assert_eq!(out.matches("int[] curveVertexCounts = [3, 3, 3, 3]").count(), 1, "{out}");
    for (other, curve) in [(r#""ends": "open""#, "catmull-rom"), (r#""bias": 0.5"#, "kochanek-bartels")] {
        let bad = write("not-pinned.json", &format!(r#"{{"curves": [{{"kind": "{curve}", "samples_per_segment": 2, {other}, "points": [[0, 0, 0], [1, 2, 0], [2, 0, 1], [3, 1, 0]]}}]}}"#));
        let e = fails(&bad, &["--format", "usda", "--usd", "catmull-rom"]);
        assert!(e.contains("curve 0 is not one"), "{other}: {e}");
    }
    let four = write("four.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0, 0, 0], [1, 2, 3, 4], [2, 0, 1, 0]]}]}"#);
    // The input's fault, named against the input (it was named against
    // the output, "writing to stdout: …"; found by review).
    let e = fails(&four, &["--format", "usda"]);
    assert!(e.contains(&format!("{}: curve 0 is 4-D; USD points are 3-D", four.display())) && !e.contains("stdout"), "{e}");
}

/// `--parametrization` for `.hair` input: centripetal strands differ from
/// uniform ones and end where the strand does; bad values are clear errors.
#[test]
fn hair_input_takes_a_parametrization() {
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let g = groom.to_str().unwrap();
    let run = |extra: &[&str]| {
        let out = tmp(&format!("param-{}.bin", extra.join("_")));
        let mut args = vec!["eval", g, "-q", "--backend", "cpu", "-o", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        ok(&splajn(&args));
        std::fs::read(out).unwrap()
    };
    let uniform = run(&[]);
    let centripetal = run(&["--parametrization", "centripetal"]);
    assert_eq!(uniform.len(), centripetal.len());
    assert_ne!(uniform, centripetal);
    assert_eq!(run(&["--parametrization", "0.5"]), centripetal);
    // Both interpolate the strand: the first sample is the root point.
    let hair = HairFile::parse(&std::fs::read(&groom).unwrap()).unwrap();
    let root = hair.points[0];
    let at = 16 + 8 * hair.strand_points.len();
    let first: Vec<f32> = (0..3).map(|d| f32::from_le_bytes(centripetal[at + 4 * d..at + 4 * d + 4].try_into().unwrap())).collect();
    assert_eq!(first, root.to_vec());
    let e = fails(&groom, &["--parametrization", "1.5"]);
    assert!(e.contains("alpha = 1.5 must lie in [0, 1]"), "{e}");
    let e = fails(&groom, &["--parametrization", "centripetal", "--ends", "duplicate"]);
    assert!(e.contains("duplicate ends repeat the end points"), "{e}");
    let e = fails(&groom, &["--parametrization", "sideways"]);
    assert!(e.contains("invalid value 'sideways' for '--parametrization <PARAMETRIZATION>': \"sideways\" is not one of the accepted values"), "{e}");
    // Refused by the argument parser (exit 2) before the input is read, as
    // --kind's values are: a missing input is not what is reported.
    for (flag, value) in [("--ends", "sideways"), ("--ends", "open,clamped"), ("--start", "sideways"), ("--end", "x"), ("--parametrization", "sideways")] {
        let out = splajn(&["eval", "no-such-input.hair", flag, value]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("invalid value '{value}' for '{flag}")) && !err.contains("no-such-input"), "{flag} {value}: {err}");
    }
}

/// `--keep-going`: invalid curves are left out in place (named on stderr,
/// listed in `--report`, exit 3), the valid ones written with their input
/// indices; without it the first invalid curve stops the run.
#[test]
fn keep_going_writes_the_valid_curves_and_reports_the_rest() {
    let input = write(
        "keep-going.json",
        r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 2], [3, 1]]},
  {"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0]]},
  {"kind": "hermite", "samples_per_segment": 3, "points": [[0, 0, 0], [1, 1, 1], [2, 0, 1]]},
  {"kind": "catmull-rom", "samples_per_segment": 2, "parametrization": "centripetal", "points": [[0, 0], [1, 1], [1, 1], [2, 0]]}
]}"#,
    );
    let i = input.to_str().unwrap();
    let e = fails(&input, &[]);
    assert!(e.contains("curve 1: a Catmull–Rom spline with these ends needs at least 2 points"), "{e}");

    let (csv, report) = (tmp("keep-going.csv"), tmp("keep-going-report.json"));
    let out = splajn(&["eval", i, "-q", "--keep-going", "--report", report.to_str().unwrap(), "-o", csv.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.contains("curve 1: a Catmull–Rom spline") && stderr.contains("(left out)"), "{stderr}");
    assert!(stderr.contains("curve 3: points 1 and 2 coincide"), "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let curves: Vec<&str> = text.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(curves.iter().filter(|&&c| c == "0").count(), 5);
    assert_eq!(curves.iter().filter(|&&c| c == "2").count(), 7);
    assert_eq!(curves.len(), 12, "only curves 0 and 2: {text}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let failed: Vec<u64> = report["failed"].as_array().unwrap().iter().map(|f| f["curve"].as_u64().unwrap()).collect();
    assert_eq!(failed, vec![1, 3]);
    assert!(report["failed"][1]["error"].as_str().unwrap().contains("coincide"));

    // .bin keeps every curve's place: the left-out ones with no samples.
    let bin = tmp("keep-going.bin");
    let out = splajn(&["eval", i, "-q", "--keep-going", "-o", bin.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    let b = std::fs::read(&bin).unwrap();
    let u = |k: usize| u32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
    assert_eq!(u(2), 4);
    assert_eq!((u(5), u(7), u(9), u(11)), (5, 0, 7, 0));
    // A shard reports its curves by their index in the whole input.
    let out = splajn(&["eval", i, "-q", "--keep-going", "--curves", "2:2", "-o", tmp("keep-going-shard.csv").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("curve 3: points 1 and 2 coincide"));
    // All valid: exit 0.
    let out = splajn(&["eval", i, "-q", "--keep-going", "--curves", "0:1", "-o", tmp("keep-going-ok.csv").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let e = String::from_utf8(splajn(&["eval", i, "--report", "r.json"]).stderr).unwrap();
    assert!(e.contains("--keep-going"), "{e}");
    // No report of an output that was never written: refused options, or
    // an output that fails as it is written (a full device).
    let lost = tmp("keep-going-lost-report.json");
    let _ = std::fs::remove_file(&lost);
    let out = splajn(&["eval", i, "-q", "--keep-going", "--report", lost.to_str().unwrap(), "--precision", "f64", "-o", tmp("keep-going.ply").to_str().unwrap()]);
    assert_ne!(out.status.code(), Some(0));
    assert!(!lost.exists(), "a report beside a refused output: {}", String::from_utf8_lossy(&out.stderr));
    let out = splajn(&["eval", i, "-q", "--keep-going", "--report", lost.to_str().unwrap(), "-o", "/dev/full"]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!lost.exists(), "a report beside a failed output: {}", String::from_utf8_lossy(&out.stderr));
}

/// The same f32 points given as `.hair` and as JSON (each f32 written as the
/// shortest decimal of its f64 value) give byte-identical output: JSON
/// numbers are read correctly rounded.
#[test]
fn the_same_points_as_hair_and_as_json_give_the_same_bytes() {
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let hair = HairFile::parse(&std::fs::read(&groom).unwrap()).unwrap();
    let strands: Vec<String> = hair
        .strands()
        .map(|s| {
            let points: Vec<String> = s.iter().map(|p| format!("[{}, {}, {}]", f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect();
            format!(r#"{{"kind": "catmull-rom", "samples_per_segment": 8, "points": [{}]}}"#, points.join(", "))
        })
        .collect();
    let json = write("groom-as.json", &format!("{{\"curves\": [\n{}\n]}}", strands.join(",\n")));
    let (a, b) = (tmp("groom-from-hair.bin"), tmp("groom-from-json.bin"));
    ok(&splajn(&["eval", groom.to_str().unwrap(), "-q", "--backend", "cpu", "-o", a.to_str().unwrap()]));
    ok(&splajn(&["eval", json.to_str().unwrap(), "-q", "--backend", "cpu", "-o", b.to_str().unwrap()]));
    let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert_eq!(a.len(), b.len());
    assert!(a == b, "the .hair and JSON outputs differ");
}

/// JSON `"widths"` (one number, or one per point) come out as the width
/// column of csv with `--widths`, interpolated linearly between the points,
/// and as the widths of usda; bad widths are clear errors.
#[test]
fn json_widths_become_columns_and_usd_widths() {
    let text = r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 2, "widths": [1, 3, 2], "points": [[0, 0], [1, 2], [3, 1]]},
  {"kind": "hermite", "samples_per_segment": 2, "widths": 0.5, "points": [[0, 0, 0], [1, 1, 1]]}
]}"#;
    let input = write("widths.json", text);
    let i = input.to_str().unwrap();
    let csv = ok(&splajn(&["eval", i, "-q", "--widths"]));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "curve,segment,t,u,x,y,z,width");
    let widths: Vec<&str> = lines[1..].iter().map(|l| l.rsplit(',').next().unwrap()).collect();
    // Curve 0 at t = 0, ½ of two segments and the end; curve 1 constant.
    assert_eq!(widths, ["1", "2", "3", "2.5", "2", "0.5", "0.5", "0.5"]);
    let usda = ok(&splajn(&["eval", i, "-q", "--format", "usda"]));
    assert!(usda.contains("float[] widths = [\n        1, 2, 3, 2.5, 2,\n        0.5, 0.5, 0.5\n    ] (\n        interpolation = \"vertex\""), "{usda}");
    // .hair output: the widths are each point's thickness (they were
    // dropped, the strands written at the default thickness of 1); a
    // shard's are its curves'.
    let hair = tmp("widths.hair");
    ok(&splajn(&["eval", i, "-q", "-o", hair.to_str().unwrap()]));
    let strands = HairFile::parse(&std::fs::read(&hair).unwrap()).unwrap();
    assert_eq!(strands.thickness.as_deref(), Some(&[1.0f32, 2.0, 3.0, 2.5, 2.0, 0.5, 0.5, 0.5][..]));
    ok(&splajn(&["eval", i, "-q", "--curves", "1:1", "-o", hair.to_str().unwrap()]));
    assert_eq!(HairFile::parse(&std::fs::read(&hair).unwrap()).unwrap().thickness.as_deref(), Some(&[0.5f32, 0.5, 0.5][..]));
    let plain = write("no-widths-hair.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 2]]}]}"#);
    ok(&splajn(&["eval", plain.to_str().unwrap(), "-q", "-o", hair.to_str().unwrap()]));
    let strands = HairFile::parse(&std::fs::read(&hair).unwrap()).unwrap();
    assert_eq!((strands.thickness, strands.default_thickness), (None, 1.0));

    let bad = |widths: &str| {
        let text = format!(r#"{{"curves": [{{"kind": "catmull-rom", "samples_per_segment": 2, {widths} "points": [[0, 0], [1, 2], [3, 1]]}}, {{"kind": "catmull-rom", "samples_per_segment": 2, "widths": 1, "points": [[0, 0], [1, 2]]}}]}}"#);
        fails(&write("bad-widths.json", &text), &["--widths"])
    };
    assert!(bad("").contains("curve 0: has no \"widths\"; give them for every curve or for none"));
    assert!(bad(r#""widths": [1, 2],"#).contains("curve 0: \"widths\" has 2 values for 3 points"));
    assert!(bad(r#""widths": [1, -2, 1],"#).contains("curve 0: point 1: width -2 must be finite, at least 0"));
    let none = write("no-widths.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 2]]}]}"#);
    assert!(fails(&none, &["--widths"]).contains("--widths needs widths in the input"));
    assert!(fails(&input, &["--widths", "--format", "obj"]).contains("--widths adds a column to csv, json, bin or ply; obj has none"));
    assert!(fails(&input, &["--widths", "--format", "hair"]).contains("--widths adds a column to csv, json, bin or ply; hair writes them anyway, as its thickness"));
}

const PLANS: &str = r#"{"curves": [
  {"kind": "catmull-rom", "sampling": {"arc_length": 9}, "points": [[0, 0], [1, 2], [3, 1], [4, 3]]},
  {"kind": "hermite", "sampling": {"spacing": 0.5}, "knots": [0, 1, 3], "points": [[0, 0, 0], [1, 1, 1], [2, 0, 1]]},
  {"kind": "catmull-rom", "sampling": {"at": [1.5, 0, 2, 0.25]}, "points": [[0, 0], [1, 2], [3, 1]]},
  {"kind": "catmull-rom", "parametrization": "centripetal", "sampling": {"arc_length": 6}, "points": [[0, 0], [1, 2], [1.2, 2.1], [4, 3]]},
  {"kind": "cardinal", "tension": 0.5, "sampling": {"per_segment": 3}, "points": [[0, 0], [1, 2], [3, 1]]}
]}"#;

/// Every plan through the command: the f64 reference in csv matches the
/// library's (`Curve::params`), `u` is the curve's own parameter and the
/// derivatives are in `u`; the f32 samples in bin are within the f32
/// evaluator's bound of it.
#[test]
fn sampling_plans_write_the_reference_samples_and_u() {
    let input = write("plans.json", PLANS);
    let i = input.to_str().unwrap();
    let spec = splajn::io::spec::parse(PLANS).unwrap();
    let curves: Vec<splajn::Curve> = spec.curves.iter().enumerate().map(|(k, c)| c.build(k).unwrap()).collect();
    let params: Vec<Vec<(usize, f64)>> = spec.curves.iter().zip(&curves).map(|(c, curve)| curve.params(&c.sampling(0).unwrap()).unwrap()).collect();
    // Each segment's span in u: curve 1's knots, curve 3's centripetal
    // chords |V_{i+1} − V_i|^½ (its Reflected ends add no segments), else 1.
    let spans: Vec<Vec<f64>> = spec
        .curves
        .iter()
        .enumerate()
        .map(|(c, s)| match c {
            1 => vec![1.0, 2.0],
            3 => s.points.rows().collect::<Vec<_>>().windows(2).map(|w| ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sqrt()).collect(),
            _ => vec![1.0; curves[c].segment_count()],
        })
        .collect();
    let u_of = |c: usize, segment: usize, t: f64| spans[c][..segment].iter().sum::<f64>() + t * spans[c][segment];
    let csv = ok(&splajn(&["eval", i, "--precision", "f64", "--derivatives", "-q"]));
    let mut seen = vec![0usize; curves.len()];
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|x| if x.is_empty() { 0.0 } else { x.parse().unwrap() }).collect();
        let (c, segment, t, u) = (f[0] as usize, f[1] as usize, f[2], f[3]);
        let (want_segment, want_t) = params[c][seen[c]];
        assert_eq!(segment, want_segment, "curve {c} sample {}", seen[c]);
        assert!((t - want_t).abs() < 1e-15, "curve {c} sample {}: t {t} vs {want_t}", seen[c]);
        assert!((u - u_of(c, segment, t)).abs() < 1e-14, "curve {c}: u {u} vs {}", u_of(c, segment, t));
        let seg = &curves[c].segments()[segment];
        let span = spans[c][segment];
        let dim = curves[c].dim();
        for d in 0..dim {
            assert!((f[4 + d] - seg.position(t)[d]).abs() < 1e-12, "curve {c}: position");
            assert!((f[7 + d] - seg.velocity(t)[d] / span).abs() < 1e-12, "curve {c}: derivative in u");
        }
        seen[c] += 1;
    }
    // Spacing 0.5: the samples k · 0.5 before the end, and the end.
    let length: f64 = curves[1].segments().iter().map(splajn::arclength::segment_length).sum();
    assert_eq!(seen, [9, (length / 0.5).ceil() as usize + 1, 4, 6, 7]);
    // The at plan keeps its order: u = 1.5, 0, 2, 0.25.
    assert_eq!(params[2].iter().map(|&(s, t)| s as f64 + t).collect::<Vec<_>>(), [1.5, 0.0, 2.0, 0.25]);

    // f32: every sample within the evaluation and placement bounds.
    let bin = tmp("plans.bin");
    ok(&splajn(&["eval", i, "-q", "-o", bin.to_str().unwrap()]));
    let bytes = std::fs::read(&bin).unwrap();
    let word = |k: usize| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap()) as usize;
    let mut at = 16 + 8 * word(2);
    for (c, curve) in curves.iter().enumerate() {
        let dim = word(4 + 2 * c);
        assert_eq!(word(5 + 2 * c), params[c].len());
        for &(segment, t) in &params[c] {
            let seg = &curve.segments()[segment];
            let b = seg.bezier();
            let speed = (0..3).map(|j| ((b[j + 1] - b[j]) * 3.0).length()).fold(0.0, f64::max);
            // 32 units of evaluation (tests/gpu.rs) and 16 of placement (tests/sampling_plans.rs).
            let tol = (32.0 * seg.scale() + 16.0 * speed) / (1u64 << 24) as f64;
            for d in 0..dim {
                let got = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
                assert!((f64::from(got) - seg.position(t)[d]).abs() <= tol, "curve {c}: {got} vs {}", seg.position(t)[d]);
                at += 4;
            }
        }
    }
    assert_eq!(at, bytes.len());
}

/// A plan of more samples than a chunk streams in parts, with the same
/// samples as the library evaluating the curve's whole table.
#[test]
fn a_long_arc_length_curve_streams_in_parts() {
    let text = r#"{"curves": [{"kind": "catmull-rom", "sampling": {"arc_length": 100000}, "points": [[0, 0, 0], [1, 2, 0], [3, 1, 1], [4, 3, 2]]}]}"#;
    let input = write("long-arc.json", text);
    let bin = tmp("long-arc.bin");
    ok(&splajn(&["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "-o", bin.to_str().unwrap()]));
    let spec = splajn::io::spec::parse(text).unwrap();
    let curve = spec.curves[0].build(0).unwrap();
    let plan = spec.curves[0].sampling(0).unwrap();
    let table = splajn::table::SegmentTable::planned([(&curve, &plan)]).unwrap();
    let mut pos = vec![glam::Vec4::ZERO; table.samples];
    splajn::cpu::evaluate(&table, &mut pos, None).unwrap();
    let bytes = std::fs::read(&bin).unwrap();
    let samples: Vec<f32> = bytes[24..].chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
    assert_eq!(samples.len(), 3 * 100_000);
    for (k, p) in pos.iter().enumerate() {
        assert_eq!(&samples[3 * k..3 * k + 3], &p.to_array()[..3], "sample {k}");
    }
}

#[test]
fn sampling_plans_refuse_bad_values_naming_the_curve() {
    let e = fails(&write("plan-both.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "sampling": {"arc_length": 4}, "points": [[0, 0], [1, 1]]}]}"#), &[]);
    assert!(e.contains("curve 0: \"sampling\" and \"samples_per_segment\" exclude each other"), "{e}");
    let e = fails(&write("plan-range.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}, {"kind": "catmull-rom", "sampling": {"at": [0.5, 1.5]}, "points": [[0, 0], [1, 1]]}]}"#), &[]);
    assert!(e.contains("curve 1: sampling parameter 1, u = 1.5, lies outside the curve's domain [0, 1]"), "{e}");
    let e = fails(&write("plan-one.json", r#"{"curves": [{"kind": "catmull-rom", "sampling": {"arc_length": 1}, "points": [[0, 0], [1, 1]]}]}"#), &[]);
    assert!(e.contains("curve 0: arc-length sampling needs at least 2 samples, not 1"), "{e}");
    let e = fails(&write("plan-spacing.json", r#"{"curves": [{"kind": "catmull-rom", "sampling": {"spacing": -1}, "points": [[0, 0], [1, 1]]}]}"#), &[]);
    assert!(e.contains("curve 0: the sample spacing must be finite and positive, not -1"), "{e}");
}

#[test]
fn hair_input_takes_arc_length_and_spacing() {
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let g = groom.to_str().unwrap();
    let hair = HairFile::parse(&std::fs::read(&groom).unwrap()).unwrap();
    let out = tmp("groom-arc.bin");
    ok(&splajn(&["eval", g, "-q", "--arc-length", "10", "-o", out.to_str().unwrap()]));
    let bytes = std::fs::read(&out).unwrap();
    let word = |k: usize| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap()) as usize;
    assert_eq!(word(2), hair.strand_points.len());
    assert!((0..word(2)).all(|c| word(5 + 2 * c) == 10));
    // A sample every 0.5 along each strand and its end.
    let csv = ok(&splajn(&["eval", g, "-q", "--spacing", "0.5", "--curves", "0:3"]));
    assert!(csv.lines().count() > 4);
    let e = fails(&groom, &["--arc-length", "4", "--spacing", "1"]);
    assert!(e.contains("cannot be used with"), "{e}");
}

/// `--derivatives 2`: second derivatives in u (over the span squared) in
/// csv, json and bin, the f64 reference's to 1e-12 and the f32 samples'
/// within 32 units of 2⁻²⁴ times the size of their terms (`6|c₃| + 2|c₂|`,
/// the coefficients rounded once to f32, as for positions in tests/gpu.rs).
#[test]
fn second_derivatives_are_in_u_in_csv_json_and_bin() {
    let text = r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0], [1, 2], [3, 1], [4, 3]]},
  {"kind": "hermite", "samples_per_segment": 3, "knots": [0, 1, 3], "points": [[0, 0, 0], [1, 1, 1], [2, 0, 1]]},
  {"kind": "catmull-rom", "sampling": {"arc_length": 7}, "points": [[0, 0], [1, 2], [3, 1]]}
]}"#;
    let input = write("second.json", text);
    let i = input.to_str().unwrap();
    let spec = splajn::io::spec::parse(text).unwrap();
    let curves: Vec<splajn::Curve> = spec.curves.iter().enumerate().map(|(k, c)| c.build(k).unwrap()).collect();
    let spans = [vec![1.0; 3], vec![1.0, 2.0], vec![1.0; 2]];
    // f64: every format against Segment::acceleration / span².
    let csv = ok(&splajn(&["eval", i, "--precision", "f64", "--derivatives", "2", "-q"]));
    assert!(csv.starts_with("curve,segment,t,u,x,y,z,dx,dy,dz,ddx,ddy,ddz\n"), "{}", csv.lines().next().unwrap());
    let mut rows = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|x| if x.is_empty() { 0.0 } else { x.parse().unwrap() }).collect();
        let (c, segment, t) = (f[0] as usize, f[1] as usize, f[2]);
        let want = curves[c].segments()[segment].acceleration(t) / (spans[c][segment] * spans[c][segment]);
        for d in 0..curves[c].dim() {
            assert!((f[10 + d] - want[d]).abs() < 1e-12, "curve {c}: {} vs {}", f[10 + d], want[d]);
        }
        rows += 1;
    }
    assert_eq!(rows, 13 + 7 + 7);
    let json: serde_json::Value = serde_json::from_str(&ok(&splajn(&["eval", i, "--precision", "f64", "--derivatives", "2", "--format", "json", "-q"]))).unwrap();
    for (c, curve) in json["curves"].as_array().unwrap().iter().enumerate() {
        let second = curve["second_derivatives"].as_array().unwrap();
        assert_eq!(second.len(), curve["positions"].as_array().unwrap().len());
        for (k, v) in second.iter().enumerate() {
            let (segment, t) = (curve["segment"][k].as_u64().unwrap() as usize, curve["t"][k].as_f64().unwrap());
            let want = curves[c].segments()[segment].acceleration(t) / (spans[c][segment] * spans[c][segment]);
            for d in 0..curves[c].dim() {
                assert!((v[d].as_f64().unwrap() - want[d]).abs() < 1e-12);
            }
        }
    }
    // f32 bin: flag bit 3, the block after the derivatives.
    let bin = tmp("second.bin");
    ok(&splajn(&["eval", i, "--derivatives", "2", "-q", "-o", bin.to_str().unwrap()]));
    let bytes = std::fs::read(&bin).unwrap();
    let word = |k: usize| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap()) as usize;
    assert_eq!(word(3), 1 | 8, "flags: derivatives and second derivatives");
    let json: serde_json::Value = serde_json::from_str(&ok(&splajn(&["eval", i, "--derivatives", "2", "--format", "json", "-q"]))).unwrap();
    let mut at = 16 + 8 * word(2);
    for (c, curve) in curves.iter().enumerate() {
        let (dim, n) = (word(4 + 2 * c), word(5 + 2 * c));
        at += 2 * 4 * dim * n;
        let j = &json["curves"][c];
        for k in 0..n {
            let (segment, t) = (j["segment"][k].as_u64().unwrap() as usize, j["t"][k].as_f64().unwrap());
            let seg = &curve.segments()[segment];
            let co = seg.coefficients();
            let span2 = spans[c][segment] * spans[c][segment];
            let want = seg.acceleration(t) / span2;
            let tol = 32.0 / (1u64 << 24) as f64 * (6.0 * co[3].abs().max_element() + 2.0 * co[2].abs().max_element()) / span2;
            for d in 0..dim {
                let got = f64::from(f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()));
                assert!((got - want[d]).abs() <= tol, "curve {c} sample {k}: {got} vs {}", want[d]);
                assert_eq!(got as f32, j["second_derivatives"][k][d].as_f64().unwrap() as f32, "bin and json agree");
                at += 4;
            }
        }
    }
    assert_eq!(at, bytes.len());
    let e = fails(&input, &["--derivatives", "2", "--format", "ply"]);
    assert!(e.contains("--derivatives writes csv, json or bin; ply has no second derivatives"), "{e}");
    // First derivatives too: ply, obj, hair and usda have none, and they
    // were ignored (found by review), while the manifest said 1.
    for format in ["ply", "obj", "usda"] {
        let e = fails(&input, &["--derivatives", "--format", format]);
        assert!(e.contains(&format!("--derivatives writes csv, json or bin; {format} has no derivatives")), "{e}");
    }
    let e = fails(&input, &["--derivatives", "3"]);
    assert!(e.contains("3 is not in 1..=2"), "{e}");
}

/// `--keep-going` with plans: a spacing plan's length is computed for the
/// layout, and a curve that overflows, repeats a point under a non-uniform
/// parametrization or asks for a parameter outside its domain is left out
/// and reported, promptly (an overflowing curve's length once made the
/// adaptive quadrature halve without end).
#[test]
fn keep_going_reports_plan_failures_and_writes_the_rest() {
    let text = r#"{"curves": [
 {"kind": "catmull-rom", "sampling": {"spacing": 0.5}, "points": [[0, 0], [1, 2], [3, 1]]},
 {"kind": "catmull-rom", "sampling": {"spacing": 0.5}, "points": [[0, 0], [1, 1e300]]},
 {"kind": "catmull-rom", "sampling": {"spacing": 0.5}, "points": [[0, 0], [0, 0], [1, 1]], "parametrization": "centripetal"},
 {"kind": "catmull-rom", "sampling": {"at": [0.5, 9]}, "points": [[0, 0], [1, 2], [3, 1]]},
 {"kind": "catmull-rom", "sampling": {"arc_length": 3}, "points": [[0, 0], [1, 2], [3, 1]]}
]}"#;
    let input = write("keep-going-plans.json", text);
    let report = tmp("keep-going-plans.report.json");
    let out = splajn(&["eval", input.to_str().unwrap(), "-q", "--keep-going", "--report", report.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = String::from_utf8(out.stdout).unwrap();
    let count = |c: &str| csv.lines().skip(1).filter(|l| l.split(',').next() == Some(c)).count();
    let first = splajn::io::spec::parse(text).unwrap().curves[0].build(0).unwrap();
    let length: f64 = first.segments().iter().map(splajn::arclength::segment_length).sum();
    assert_eq!((count("0"), count("1"), count("2"), count("3"), count("4")), ((length / 0.5).ceil() as usize + 1, 0, 0, 0, 3));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let failed: Vec<u64> = r["failed"].as_array().unwrap().iter().map(|f| f["curve"].as_u64().unwrap()).collect();
    assert_eq!(failed, [1, 2, 3]);
    assert!(r["failed"][2]["error"].as_str().unwrap().contains("u = 9, lies outside the curve's domain [0, 2]"));
}

/// `--frames`: each sample's rotation-minimising frame, the library's
/// `rotation_minimizing_f32` of the curve's f32 samples and derivatives,
/// bit for bit, in csv, json and bin; closed curves meet themselves; a
/// curve longer than a chunk and other formats are refused.
#[test]
fn frames_are_the_librarys_of_the_f32_samples() {
    let text = r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 8, "points": [[0, 0, 0], [1, 2, 0.5], [3, 1, 1], [4, 3, 0]]},
  {"kind": "hermite", "samples_per_segment": 6, "points": [[0, 0, 0], [1, 1, 1], [2, 0, 1], [3, 1, 0]]},
  {"kind": "catmull-rom", "closed": true, "samples_per_segment": 10, "points": [[0, 0, 0], [1, 0, 1], [1, 1, 0], [0, 1, 1]]},
  {"kind": "cardinal", "tension": 0.2, "samples_per_segment": 5, "points": [[0, 0], [1, 2], [3, 1]]}
]}"#;
    let input = write("frames.json", text);
    let i = input.to_str().unwrap();
    let bin = tmp("frames.bin");
    ok(&splajn(&["eval", i, "-q", "--derivatives", "--frames", "-o", bin.to_str().unwrap()]));
    let bytes = std::fs::read(&bin).unwrap();
    let word = |k: usize| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap()) as usize;
    assert_eq!(word(3), 1 | 16, "flags: derivatives and frames");
    let float = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let csv = ok(&splajn(&["eval", i, "-q", "--frames"]));
    let csv_frames: Vec<Vec<f32>> = csv.lines().skip(1).map(|l| l.split(',').skip(7).map(|x| x.parse().unwrap()).collect()).collect();
    let json: serde_json::Value = serde_json::from_str(&ok(&splajn(&["eval", i, "-q", "--frames", "--format", "json"]))).unwrap();
    let mut at = 16 + 8 * word(2);
    let mut row = 0;
    for c in 0..word(2) {
        let (dim, n) = (word(4 + 2 * c), word(5 + 2 * c));
        let vec3 = |at: usize| glam::Vec3::new(float(at), float(at + 4), if dim > 2 { float(at + 8) } else { 0.0 });
        let p: Vec<glam::Vec3> = (0..n).map(|k| vec3(at + 4 * dim * k)).collect();
        let d: Vec<glam::Vec3> = (0..n).map(|k| vec3(at + 4 * dim * (n + k))).collect();
        at += 8 * dim * n;
        let mut want = Vec::new();
        splajn::frames::rotation_minimizing_f32(&p, &d, None, c == 2, &mut want);
        for (k, w) in want.iter().enumerate() {
            let w9: Vec<f32> = [w.tangent, w.normal, w.binormal].iter().flat_map(|v| v.to_array()).collect();
            let b9: Vec<f32> = (0..9).map(|j| float(at + 4 * j)).collect();
            assert_eq!(b9, w9, "bin curve {c} sample {k}");
            assert_eq!(csv_frames[row], w9, "csv curve {c} sample {k}");
            let j9: Vec<f32> = json["curves"][c]["frames"][k].as_array().unwrap().iter().flat_map(|v| v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32)).collect();
            assert_eq!(j9, w9, "json curve {c} sample {k}");
            at += 36;
            row += 1;
        }
        if c == 2 {
            assert!((want[0].normal - want[n - 1].normal).length() < 1e-5, "the closed curve's frame meets itself");
        }
    }
    assert_eq!(at, bytes.len());
    let e = fails(&input, &["--frames", "--format", "usda", "--usd", "exact"]);
    assert!(e.contains("--frames writes the f32 samples' frames to csv, json or bin, or their normals to usda; not --usd exact"), "{e}");
    let e = fails(&input, &["--frames", "--format", "ply"]);
    assert!(e.contains("not ply"), "{e}");
    // A curve longer than a chunk is framed across its pieces, as the
    // library frames it whole.
    let long = write("frames-long.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 40000, "points": [[0, 0, 0], [1, 1, 0.5], [2, 0, 1]]}]}"#);
    let bin = tmp("frames-long.bin");
    ok(&splajn(&["eval", long.to_str().unwrap(), "-q", "--backend", "cpu", "--derivatives", "--frames", "-o", bin.to_str().unwrap()]));
    let bytes = std::fs::read(&bin).unwrap();
    let n = 80001;
    let floats: Vec<f32> = bytes[24..].chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
    let (p, d) = (&floats[..3 * n], &floats[3 * n..6 * n]);
    let v3 = |s: &[f32], k: usize| glam::Vec3::new(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
    let (p, d): (Vec<_>, Vec<_>) = (0..n).map(|k| (v3(p, k), v3(d, k))).unzip();
    let mut want = Vec::new();
    splajn::frames::rotation_minimizing_f32(&p, &d, None, false, &mut want);
    let got = &floats[6 * n..];
    for (k, w) in want.iter().enumerate() {
        let w9: Vec<f32> = [w.tangent, w.normal, w.binormal].iter().flat_map(|v| v.to_array()).collect();
        assert_eq!(&got[9 * k..9 * k + 9], &w9[..], "sample {k}");
    }
    // Its mesh too: 80001 rings of 3 and two caps.
    let ply = tmp("frames-long.ply");
    ok(&splajn(&["eval", long.to_str().unwrap(), "-q", "--mesh", "tube:3", "--width", "0.1", "-o", ply.to_str().unwrap()]));
    let text = String::from_utf8_lossy(&std::fs::read(&ply).unwrap()[..400]).into_owned();
    assert!(text.contains(&format!("element vertex {}\n", 3 * n + 2)) && text.contains(&format!("element face {}\n", 2 * 3 * (n - 1) + 2 * 3)), "{text}");
}

/// A curve's `"normal"` starts its frames: made perpendicular to the first
/// tangent and of unit length; of the curve's width, and not zero.
#[test]
fn a_given_normal_starts_the_frames() {
    let text = r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "normal": [1, 2, 3], "points": [[0, 0, 0], [1, 0, 0], [2, 0, 0]]}]}"#;
    let input = write("normal.json", text);
    let csv = ok(&splajn(&["eval", input.to_str().unwrap(), "-q", "--frames"]));
    // Along x: the normal is (0, 2, 3) / |(0, 2, 3)|, all the way.
    let want = glam::Vec3::new(0.0, 2.0, 3.0).normalize();
    for line in csv.lines().skip(1) {
        let f: Vec<f32> = line.split(',').skip(10).take(3).map(|x| x.parse().unwrap()).collect();
        assert!((glam::Vec3::from_slice(&f) - want).length() < 1e-6, "{line}");
    }
    let e = fails(&write("normal-width.json", &text.replace("[1, 2, 3]", "[1, 2]")), &["--frames"]);
    assert!(e.contains("curve 0: \"normal\" has 2 components, but the curve has 3"), "{e}");
    let e = fails(&write("normal-zero.json", &text.replace("[1, 2, 3]", "[0, 0, 0]")), &["--frames"]);
    assert!(e.contains("curve 0: \"normal\": the first normal is zero in x, y and z, so it gives the frames no direction"), "{e}");
    // Only x, y and z of a 4-D curve's normal start its frames.
    let four = text.replace("[1, 2, 3]", "[0, 0, 0, 1]").replace("[0, 0, 0], [1, 0, 0], [2, 0, 0]", "[0, 0, 0, 0], [1, 0, 0, 0], [2, 0, 0, 0]");
    let e = fails(&write("normal-zero-4d.json", &four), &["--frames"]);
    assert!(e.contains("the first normal is zero in x, y and z"), "{e}");
}

/// `--mesh`: tubes and ribbons in PLY and OBJ, with the counts of
/// docs/math.md#meshes, the input's widths or `--width`, and clear errors.
#[test]
fn meshes_are_written_as_ply_and_obj() {
    let text = r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 8, "widths": [0.1, 0.2, 0.1, 0.05], "points": [[0, 0, 0], [1, 2, 0.5], [3, 1, 1], [4, 3, 0]]},
  {"kind": "catmull-rom", "closed": true, "samples_per_segment": 10, "widths": 0.1, "points": [[0, 0, 0], [1, 0, 1], [1, 1, 0], [0, 1, 1]]}
]}"#;
    let input = write("mesh.json", text);
    let i = input.to_str().unwrap();
    // Tubes of 6 sides: the open curve's 25 rings and two end caps, the
    // closed curve's 40 rings (its 41st sample repeats the first) joined.
    let ply = tmp("mesh.ply");
    ok(&splajn(&["eval", i, "-q", "--mesh", "tube:6", "-o", ply.to_str().unwrap()]));
    let bytes = std::fs::read(&ply).unwrap();
    let end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let (vertices, faces) = (25 * 6 + 2 + 40 * 6, 2 * 6 * 24 + 2 * 6 + 2 * 6 * 40);
    assert!(header.contains(&format!("element vertex {vertices}\n")) && header.contains(&format!("element face {faces}\n")), "{header}");
    assert_eq!(bytes.len(), end + 24 * vertices + 13 * faces);
    // The first ring (after the start cap's centre, at the first point)
    // has the first point's width, 0.1, as its diameter.
    let f = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!([f(end), f(end + 4), f(end + 8)], [0.0; 3]);
    let ring: Vec<glam::Vec3> = (1..7).map(|j| glam::Vec3::new(f(end + 24 * j), f(end + 24 * j + 4), f(end + 24 * j + 8))).collect();
    for p in &ring {
        assert!((p.length() - 0.05).abs() < 1e-6, "radius {} at the origin's ring", p.length());
    }
    // Ribbons as OBJ: two vertices a sample, two triangles a quad.
    let obj = tmp("mesh.obj");
    ok(&splajn(&["eval", i, "-q", "--mesh", "ribbon", "--view", "0,0,1", "-o", obj.to_str().unwrap()]));
    let text = std::fs::read_to_string(&obj).unwrap();
    let count = |prefix: &str| text.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!((count("v "), count("vn "), count("f ")), (2 * 25 + 2 * 40, 2 * 25 + 2 * 40, 2 * 24 + 2 * 40));
    // --width replaces the input's widths.
    ok(&splajn(&["eval", i, "-q", "--mesh", "tube:6", "--width", "0.5", "-o", ply.to_str().unwrap()]));
    let bytes = std::fs::read(&ply).unwrap();
    let at = end + 24;
    assert!((glam::Vec3::new(f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()), f32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()), f32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap())).length() - 0.25).abs() < 1e-6);
    // Errors name what is wrong.
    let bare = write("mesh-bare.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0, 0], [1, 2, 0.5], [3, 1, 1]]}]}"#);
    let out_ply = tmp("mesh-bad.ply");
    let o = out_ply.to_str().unwrap();
    for (args, message) in [
        (vec![bare.to_str().unwrap(), "--mesh", "tube", "-o", o], "--mesh needs widths"),
        (vec![i, "--mesh", "tube", "-o", tmp("mesh-bad.csv").to_str().unwrap()], "--mesh writes ply or obj, not csv"),
        (vec![i, "--mesh", "tube", "--view", "0,0,1", "-o", o], "--view turns ribbons"),
        (vec![i, "--mesh", "tube:2", "-o", o], "tube sides \"2\" must be an integer from 3"),
        (vec![i, "--mesh", "ribbon", "--frames", "-o", o], "--frames, --derivatives, --widths and --precision f64 do not apply"),
        (vec![i, "--mesh", "ribbon", "--view", "0,0,0", "-o", o], "must be finite and not zero"),
        (vec![i, "--mesh", "ribbon", "--width", "-1", "-o", o], "--width -1 must be finite, at least 0"),
    ] {
        let mut all = vec!["eval"];
        all.extend(args);
        let out = splajn(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.contains(message), "{all:?}: {stderr}");
        assert!(!out_ply.exists(), "a failed run left its output");
    }
}

/// `plot --ribbon` draws each curve's ribbon, a quad per pair of samples
/// (and the joining one of a closed curve), from the input's widths or
/// `--width`, and says when there are none.
#[test]
fn plot_draws_ribbons() {
    let text = r#"{"curves": [
  {"kind": "catmull-rom", "samples_per_segment": 4, "widths": [0.1, 0.4, 0.2], "points": [[0, 0], [1, 2], [3, 1.5]]},
  {"kind": "catmull-rom", "closed": true, "samples_per_segment": 3, "widths": 0.2, "points": [[0, -3], [2, -2], [3, -4], [1, -5]]}
]}"#;
    let input = write("ribbon.json", text);
    let svg = tmp("ribbon.svg");
    ok(&splajn(&["plot", input.to_str().unwrap(), "--ribbon", "-o", svg.to_str().unwrap()]));
    let picture = std::fs::read_to_string(&svg).unwrap();
    let quads: Vec<usize> = picture.lines().filter(|l| l.contains(r#"fill-opacity="0.3""#)).map(|l| l.matches('M').count()).collect();
    // 9 samples: 8 quads; the closed curve's 13 samples: 12 cross-sections, joined.
    assert_eq!(quads, [8, 12]);
    ok(&splajn(&["plot", input.to_str().unwrap(), "--ribbon", "--width", "0.5", "-o", svg.to_str().unwrap()]));
    let bare = write("ribbon-bare.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0], [1, 2], [3, 1.5]]}]}"#);
    let out = splajn(&["plot", bare.to_str().unwrap(), "--ribbon", "-o", tmp("ribbon-bare.svg").to_str().unwrap()]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--ribbon needs widths"), "{}", String::from_utf8_lossy(&out.stderr));
    // Without --ribbon, no ribbon.
    ok(&splajn(&["plot", input.to_str().unwrap(), "-o", svg.to_str().unwrap()]));
    assert!(!std::fs::read_to_string(&svg).unwrap().contains(r#"fill-opacity="0.3""#));
}

/// Adaptive sampling from JSON and `.hair`: fewer samples where the curve
/// is straight, the counts the library gives, and errors for a bad plan.
#[test]
fn tolerance_sampling_from_json_and_hair() {
    let text = r#"{"curves": [
  {"kind": "hermite", "sampling": {"tolerance": 0.001, "max_per_segment": 64}, "points": [[0, 0], [1, 0], [2, 0], [3, 1], [3, 3]]},
  {"kind": "hermite", "sampling": {"tolerance": 0.001}, "points": [[0, 0], [1, 0], [2, 0], [3, 0]]}
]}"#;
    let input = write("tolerance.json", text);
    let csv = ok(&splajn(&["eval", input.to_str().unwrap(), "-q"]));
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let per = |curve: f64, segment: f64| rows.iter().filter(|r| r[0] == curve && r[1] == segment).count();
    // The straight line (natural ends: constant speed) has one sample a segment and its end.
    assert_eq!((per(1.0, 0.0), per(1.0, 1.0), per(1.0, 2.0)), (1, 1, 2));
    // The bend has more than its straight start, and the library's counts.
    let c = splajn::Curve::global(&splajn::Points::from_dvec4(2, [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 1.0], [3.0, 3.0]].iter().map(|p| glam::DVec4::new(p[0], p[1], 0.0, 0.0)).collect()).unwrap(), splajn::GlobalEnds::NATURAL).unwrap();
    let want = c.params(&splajn::Plan::tolerance(0.001, 64).unwrap()).unwrap();
    assert_eq!(rows.iter().filter(|r| r[0] == 0.0).count(), want.len());
    assert!(per(0.0, 2.0) > per(0.0, 0.0));
    // A .hair groom: --tolerance writes fewer samples than --samples 8.
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let (a, u) = (tmp("tolerance.bin"), tmp("uniform.bin"));
    ok(&splajn(&["eval", groom.to_str().unwrap(), "-q", "--tolerance", "0.001", "-o", a.to_str().unwrap()]));
    ok(&splajn(&["eval", groom.to_str().unwrap(), "-q", "-o", u.to_str().unwrap()]));
    assert!(std::fs::metadata(&a).unwrap().len() < std::fs::metadata(&u).unwrap().len());
    for (sampling, message) in [
        (r#"{"tolerance": 0}"#, "the chord-error tolerance must be finite and positive"),
        // Positive, but 1/(8ε) overflows f32 (it said "finite and positive").
        (r#"{"tolerance": 1e-40}"#, "the chord-error tolerance must be at least 3.6735e-40"),
        // The floor is the first tolerance whose 1/(8ε) fits f32, as the message says.
        (r#"{"tolerance": 3.6734e-40}"#, "the chord-error tolerance must be at least 3.6735e-40"),
        (r#"{"tolerance": 0.1, "max_per_segment": 5000}"#, "max_per_segment must be from 1 to 4096"),
        (r#"{"max_per_segment": 5}"#, "\"max_per_segment\" caps a \"tolerance\" plan"),
        (r#"{"tolerance": 0.1, "spacing": 0.2}"#, "exactly one of"),
    ] {
        let bad = write("tolerance-bad.json", &format!(r#"{{"curves": [{{"kind": "hermite", "sampling": {sampling}, "points": [[0, 0], [1, 1], [2, 0]]}}]}}"#));
        let e = fails(&bad, &[]);
        assert!(e.contains(message), "{sampling}: {e}");
    }
    // At the floor the message gives, it is a plan.
    let floor = write("tolerance-floor.json", r#"{"curves": [{"kind": "hermite", "sampling": {"tolerance": 3.6735e-40}, "points": [[0, 0], [1, 1], [2, 0]]}]}"#);
    ok(&splajn(&["eval", floor.to_str().unwrap(), "-q", "-o", tmp("tolerance-floor.csv").to_str().unwrap()]));
}

/// A mesh of a groom with a thousand-sided tube streams under a 1 GiB
/// address-space cap (its chunks hold as many vertices as other formats'
/// hold samples), and a `.hair` thickness that is not a width (NaN,
/// negative) is an error that names the strand and point, not NaN output.
#[test]
fn meshes_stay_within_memory_and_refuse_bad_thickness() {
    const CAP_KIB: u64 = 1 << 20;
    // 25 curves of 1001 samples in tubes of 256 sides: one chunk of such
    // samples would encode to about 1 GB of OBJ.
    let curve = r#"{"kind": "catmull-rom", "samples_per_segment": 500, "widths": 0.1, "points": [[0,0,0],[1,2,0],[3,1,1]]}"#;
    let input = write("big-mesh.json", &format!("{{\"curves\": [{}]}}", vec![curve; 25].join(",\n")));
    let bytes = bytes_under_cap(CAP_KIB, &input, "--mesh tube:256 --format obj");
    // 25 025 rings of 256 vertices, each a v and a vn line of 20 bytes or more.
    assert!(bytes > 25_025 * 256 * 2 * 20, "{bytes} bytes");
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let mut h = HairFile::parse(&std::fs::read(&groom).unwrap()).unwrap();
    for (bad, message) in [(f32::NAN, "strand 1, point 2: thickness NaN must be finite and at least 0"), (-0.5, "strand 1, point 2: thickness -0.5")] {
        h.thickness.as_mut().unwrap()[12 + 2] = bad;
        let path = tmp("bad-thickness.hair");
        h.write(&mut std::fs::File::create(&path).unwrap()).unwrap();
        for args in [vec!["--mesh", "tube"], vec!["--format", "usda"], vec!["--widths"]] {
            let e = fails(&path, &args);
            assert!(e.contains(message), "{args:?}: {e}");
        }
        // --width replaces it.
        ok(&splajn(&["eval", path.to_str().unwrap(), "-q", "--mesh", "ribbon", "--width", "0.01", "-o", tmp("bad-thickness.ply").to_str().unwrap()]));
    }
    // .hair output resamples every attribute: a non-finite one was copied
    // into it with exit 0.
    let good = HairFile::parse(&std::fs::read(&groom).unwrap()).unwrap();
    let mut thick = good.clone();
    thick.thickness.as_mut().unwrap()[12 + 2] = f32::NAN;
    let mut clear = good.clone();
    clear.transparency = Some(vec![0.5; good.points.len()]);
    clear.transparency.as_mut().unwrap()[12 + 2] = f32::INFINITY;
    let mut colour = good.clone();
    colour.colors = Some(vec![[0.5; 3]; good.points.len()]);
    colour.colors.as_mut().unwrap()[12 + 2][1] = f32::NAN;
    let mut default = good.clone();
    default.default_transparency = f32::NAN;
    for (h, message) in [
        (thick, "strand 1, point 2: thickness NaN must be finite and at least 0"),
        (clear, "strand 1, point 2: transparency inf must be finite"),
        (colour, "strand 1, point 2: colour NaN must be finite"),
        (default, "the header's default transparency NaN must be finite"),
    ] {
        let path = tmp("bad-attribute.hair");
        h.write(&mut std::fs::File::create(&path).unwrap()).unwrap();
        let e = fails(&path, &["--format", "hair"]);
        assert!(e.contains(message), "{message}: {e}");
    }
    // Finite attributes of opposite signs near f32's largest: their
    // difference overflowed f32, and .hair output had NaN and infinities.
    let mut huge = good.clone();
    let big = |k: usize| if k.is_multiple_of(2) { f32::MAX } else { -f32::MAX };
    huge.transparency = Some((0..good.points.len()).map(big).collect());
    huge.colors = Some((0..good.points.len()).map(|k| [big(k), -big(k), 0.5]).collect());
    let (input, output) = (tmp("huge-attributes.hair"), tmp("huge-attributes-out.hair"));
    huge.write(&mut std::fs::File::create(&input).unwrap()).unwrap();
    ok(&splajn(&["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "--samples", "4", "-o", output.to_str().unwrap()]));
    let out = HairFile::parse(&std::fs::read(&output).unwrap()).unwrap();
    let numbers: Vec<f32> = out.transparency.unwrap().into_iter().chain(out.colors.unwrap().into_iter().flatten()).collect();
    assert!(numbers.iter().all(|x| x.is_finite()), "{:?}", numbers.iter().find(|x| !x.is_finite()));
    // A sample on an input point has that point's value.
    assert_eq!(HairFile::parse(&std::fs::read(&output).unwrap()).unwrap().transparency.unwrap()[0], f32::MAX);
}

/// `--usd linear` (the default, given) writes planned curves as the
/// default does; a bad HAIR option is one error naming the options, not
/// every strand's (with --keep-going, every strand left out, exit 3; found
/// by review).
#[test]
fn usd_linear_takes_plans_and_bad_hair_options_are_the_options() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ribbons = root.join("examples/ribbons.json");
    let (given, default) = (tmp("linear-given.usda"), tmp("linear-default.usda"));
    let out = splajn(&["eval", ribbons.to_str().unwrap(), "-q", "--usd", "linear", "-o", given.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(splajn(&["eval", ribbons.to_str().unwrap(), "-q", "-o", default.to_str().unwrap()]).status.success());
    assert_eq!(std::fs::read(&given).unwrap(), std::fs::read(&default).unwrap());
    let groom = root.join("examples/groom.hair");
    for (option, value, why) in [("--tension", "2", "tension 2 gives a negative scale"), ("--parametrization", "2", "alpha = 2 must lie in [0, 1]")] {
        let mut args = vec!["eval", groom.to_str().unwrap(), "-q", "--keep-going", option, value, "-o", "/dev/null"];
        if option == "--tension" {
            args.extend(["--kind", "cardinal"]);
        }
        let out = splajn(&args);
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{option} {value}: {e}");
        assert!(e.contains("the options for its strands:") && e.contains(why) && !e.contains("strand 0"), "{option} {value}: {e}");
    }
}

/// `-o groom.usd` (or `.usdc`, `.usdz`, `.abc`) wrote csv under that name,
/// the default for an unknown extension (found by review): a name for a
/// format splajn does not write is refused before the job, nothing
/// written; `--format` still writes what it says under any name.
#[test]
fn an_output_named_for_a_format_splajn_does_not_write_is_refused() {
    let input = write("usd-name.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0, 0], [1, 1, 0], [2, 0, 1]]}]}"#);
    for ext in ["usd", "USDC", "usdz", "abc"] {
        let out = tmp(&format!("groom.{ext}"));
        let o = splajn(&["eval", input.to_str().unwrap(), "-q", "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{ext}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(&format!("groom.{ext}: .{} is ", ext.to_lowercase())) && e.contains("nothing was written"), "{ext}: {e}");
        assert!(!out.exists(), "{ext}");
    }
    let out = tmp("groom-as-usda.usd");
    ok(&splajn(&["eval", input.to_str().unwrap(), "-q", "--format", "usda", "-o", out.to_str().unwrap()]));
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("#usda 1.0"));
}

/// The usage blocks of `splajn eval` in the README (under "Meshes") and at
/// the top of docs/formats.md name every option that `splajn eval --help`
/// lists, and none it does not: the README's left out `--curves`,
/// `--manifest` and the HAIR options.
#[test]
fn eval_usage_blocks_in_the_docs_match_the_help() {
    let help = ok(&splajn(&["eval", "--help"]));
    let options = |text: &str| -> std::collections::BTreeSet<String> {
        let mut set = std::collections::BTreeSet::new();
        for word in text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-')) {
            if word.len() > 2 && word.starts_with("--") && word.as_bytes()[2].is_ascii_alphabetic() {
                set.insert(word.to_string());
            }
        }
        set
    };
    // The options themselves: the lines that start with a flag.
    let listed: String = help.lines().filter(|l| l.trim_start().starts_with('-')).map(|l| format!("{}\n", l.split("  ").find(|s| !s.trim().is_empty()).unwrap_or(""))).collect();
    let mut want = options(&listed);
    // `-o OUT` and `-h` stand for these.
    want.remove("--output");
    want.remove("--help");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let block_after = |file: &str, heading: &str| -> String {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        let from = text.find(heading).unwrap_or_else(|| panic!("{file}: no {heading:?}"));
        let rest = &text[from..];
        let start = rest.find("splajn eval INPUT").unwrap_or_else(|| panic!("{file}: no usage block after {heading:?}"));
        let end = rest[start..].find("```").unwrap();
        rest[start..start + end].to_string()
    };
    for (file, heading) in [("README.md", "### Meshes"), ("docs/formats.md", "# Input and output formats")] {
        let got = options(&block_after(file, heading));
        assert_eq!(got, want, "{file}: missing {:?}, not in --help {:?}", want.difference(&got).collect::<Vec<_>>(), got.difference(&want).collect::<Vec<_>>());
    }
}

/// `--derivatives` before the input (`splajn eval --derivatives in.json`)
/// took the input's name for its optional order, a clap error (found by
/// an audit); it is the first order, as after the input. A number is
/// still the order: `--derivatives 2`, and 3 is refused.
#[test]
fn derivatives_before_the_input_take_the_first_order() {
    let input = write("derivatives-first.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 1, "points": [[0, 0], [1, 1], [2, 0]]}]}"#);
    let i = input.to_str().unwrap();
    let before = ok(&splajn(&["eval", "--derivatives", i, "-q"]));
    assert_eq!(before, ok(&splajn(&["eval", i, "--derivatives", "-q"])));
    assert!(before.starts_with("curve,segment,t,u,x,y,dx,dy\n"), "{before}");
    assert!(ok(&splajn(&["eval", "--derivatives", "2", i, "-q"])).starts_with("curve,segment,t,u,x,y,dx,dy,ddx,ddy\n"));
    let out = splajn(&["eval", "--derivatives", "3", i, "-q"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("3 is not in 1..=2"));
}
