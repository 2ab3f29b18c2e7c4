//! The command against hostile input and faults (issue 10): resource bombs
//! refused before allocating, nothing left behind on any failure or signal,
//! stdout and stderr errors handled, and the strict contract. Each test
//! failed before its fix.
#![cfg(target_os = "linux")]

use std::fs::{self, File};
use std::io::{Read, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod scratch;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_splajn"));
    c.env("XDG_RUNTIME_DIR", "/tmp").env_remove("SPLAJN_TEST_NO_O_TMPFILE");
    c
}

fn splajn(args: &[&str]) -> Output {
    bin().args(args).output().expect("runs")
}

/// A fresh directory per test, so that "no temp file left" looks only at
/// what that test did.
fn dir(test: &str) -> PathBuf {
    scratch::fresh("hostile", test)
}

/// A test's own directory ([`dir`]) with `text` written in it as `name`:
/// the directory and the file.
/// `script` run by `sh` in `dir` under a 1 GiB address-space limit, with
/// the command as `$0`.
fn sh_under_a_gib(dir: &Path, script: &str) -> Output {
    let mut c = Command::new("sh");
    c.args(["-c", script, env!("CARGO_BIN_EXE_splajn")]).current_dir(dir).env("XDG_RUNTIME_DIR", "/tmp");
    set_limit(&mut c, libc::RLIMIT_AS, GIB);
    c.output().unwrap()
}

fn dir_with(test: &str, name: &str, text: impl AsRef<[u8]>) -> (PathBuf, PathBuf) {
    let d = dir(test);
    let path = d.join(name);
    fs::write(&path, text).unwrap();
    (d, path)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The `(curve, error)` pairs of a `--keep-going` run's `--report`.
fn report_failures(report: &Path) -> Vec<(u64, String)> {
    let r: serde_json::Value = serde_json::from_str(&fs::read_to_string(report).unwrap()).unwrap();
    r["failed"].as_array().unwrap().iter().map(|f| (f["curve"].as_u64().unwrap(), f["error"].as_str().unwrap().to_string())).collect()
}

fn leftovers(d: &Path) -> Vec<String> {
    fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.contains(".splajn-") || n.ends_with(".tmp")).collect()
}

const SMALL: &str = r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0, 0], [1, 2], [3, 1]]}]}"#;

/// One curve of one segment and `n + 1` samples.
fn big_job(d: &Path, n: u64) -> PathBuf {
    let p = d.join("big.json");
    fs::write(&p, format!(r#"{{"curves": [{{"kind": "catmull-rom", "samples_per_segment": {n}, "points": [[0, 0], [1, 1]]}}]}}"#)).unwrap();
    p
}

/// Sets the child's soft and hard `resource` limit to `value` before it
/// runs; a limit that cannot be set fails the spawn.
fn set_limit(c: &mut Command, resource: libc::__rlimit_resource_t, value: u64) {
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        c.pre_exec(move || {
            let r = libc::rlimit { rlim_cur: value, rlim_max: value };
            if libc::setrlimit(resource, &r) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// Starts the child with its stdout closed (not redirected: descriptor 1
/// is not open at all).
fn close_stdout(c: &mut Command) {
    // SAFETY: close is async-signal-safe.
    unsafe {
        c.pre_exec(|| {
            libc::close(1);
            Ok(())
        });
    }
}

/// Runs with an address-space limit; returns the status, stderr and the
/// child's peak RSS in KiB (from wait4, so only this child counts).
// wait4 reaps the child, which clippy cannot see.
#[allow(clippy::zombie_processes)]
fn run_limited(args: &[&str], limit: u64) -> (std::process::ExitStatus, String, i64) {
    let mut c = bin();
    c.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    set_limit(&mut c, libc::RLIMIT_AS, limit);
    let mut child = c.spawn().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let mut status = 0;
    // SAFETY: rusage is plain data, filled by the kernel.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    assert_eq!(unsafe { libc::wait4(pid, &mut status, 0, &mut usage) }, pid);
    (std::process::ExitStatus::from_raw(status), err, usage.ru_maxrss)
}

/// [`run_limited`], forked by a fresh run of this test binary: wait4's
/// peak counts the pages the forking process held, and this one's, with
/// the other tests' data, reached 380 MB; a fresh one holds a few.
fn run_limited_alone(args: &[&str], limit: u64) -> (std::process::ExitStatus, String, i64) {
    let o = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "run_limited_probe", "--nocapture", "--test-threads", "1"])
        .env(PROBE_ARGS, args.join("\n"))
        .env(PROBE_LIMIT, limit.to_string())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let result = out.lines().find_map(|l| l.strip_prefix("probe result: ")).unwrap_or_else(|| panic!("no probe result: {out}{}", stderr(&o)));
    let (status, rss_kib) = result.split_once(' ').unwrap();
    (std::process::ExitStatus::from_raw(status.parse().unwrap()), stderr(&o), rss_kib.parse().unwrap())
}

const PROBE_ARGS: &str = "SPLAJN_TEST_PROBE_ARGS";
const PROBE_LIMIT: &str = "SPLAJN_TEST_PROBE_LIMIT";

/// The other half of [`run_limited_alone`]; does nothing in a plain run.
#[test]
fn run_limited_probe() {
    let (Ok(args), Ok(limit)) = (std::env::var(PROBE_ARGS), std::env::var(PROBE_LIMIT)) else { return };
    let args: Vec<&str> = args.split('\n').collect();
    let (status, err, rss_kib) = run_limited(&args, limit.parse().unwrap());
    eprint!("{err}");
    // On a line of its own: the harness has begun the test's.
    println!("\nprobe result: {} {rss_kib}", status.into_raw());
}

const GIB: u64 = 1 << 30;

/// The 128-byte header that claimed 2³¹ strands and points allocated 8 GB
/// before it said "truncated", and aborted (exit 134) under a 4 GiB cap.
#[test]
fn hair_header_bomb_fails_fast_in_small_memory() {
    let d = dir("bomb");
    let mut h = vec![0u8; 128];
    h[..4].copy_from_slice(b"HAIR");
    h[4..8].copy_from_slice(&(1u32 << 31).to_le_bytes());
    h[8..12].copy_from_slice(&(1u32 << 31).to_le_bytes());
    h[12..16].copy_from_slice(&2u32.to_le_bytes());
    let bomb = d.join("bomb.hair");
    fs::write(&bomb, &h).unwrap();
    let out = d.join("out.csv");
    let start = Instant::now();
    let (status, err, rss_kib) = run_limited(&["eval", bomb.to_str().unwrap(), "-o", out.to_str().unwrap()], 4 * GIB);
    assert_eq!(status.code(), Some(1), "{status:?}: {err}");
    assert!(err.contains("bomb.hair: truncated: the points array needs 25769803776 bytes at offset 128, the file has 128"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(10), "took {:?}", start.elapsed());
    assert!(rss_kib < 200 * 1024, "peak RSS {rss_kib} KiB");
    assert!(!out.exists());
    // Default segments 0xFFFFFFFF wrapped to 0 points per strand.
    h[4..8].copy_from_slice(&1u32.to_le_bytes());
    h[8..12].copy_from_slice(&0u32.to_le_bytes());
    h[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
    fs::write(&bomb, &h).unwrap();
    let o = splajn(&["eval", bomb.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("default of 4294967295 segments per strand"), "{}", stderr(&o));
}

/// CSV's cache of each segment's `t,u` text held every `j` of the
/// divisor and was rebuilt for each piece of a long row: a segment of
/// 4·10⁶ samples took over a minute and 650 MB, and 10⁹ samples aborted on
/// an 80 GB allocation. Long rows are not cached now; the job streams in
/// what the other formats take.
#[test]
fn a_long_segment_streams_as_csv_in_little_memory() {
    let (d, input) = dir_with("csv-long-row", "long.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4000000, "points": [[0, 0], [1, 2]]}]}"#);
    let out = d.join("long.csv");
    let (status, err, rss_kib) = run_limited(&["eval", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--backend", "cpu", "-q"], 4 * GIB);
    assert!(status.success(), "{status:?}: {err}");
    assert_eq!(fs::read_to_string(&out).unwrap().lines().count(), 4_000_002);
    assert!(rss_kib < 200 * 1024, "peak RSS {rss_kib} KiB");
}

/// The memory check read MemAvailable only, so under RLIMIT_AS a job of
/// 3·10⁸ samples (4.8 GB of positions) tried to allocate them and aborted
/// (exit 134). The command streams now, a segment of 10⁸ samples in
/// chunks too, so the same job runs to its end under a 4 GiB cap, in a
/// few hundred MiB.
#[test]
fn a_job_beyond_the_address_space_limit_streams_within_it() {
    let (d, input) = dir_with("rlimit", "three-segments.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 100000000, "points": [[0, 0], [1, 1], [2, 0], [3, 1]]}]}"#);
    // To stdout, which run_limited sends to /dev/null: 2.4 GB of bin.
    let (status, err, rss_kib) = run_limited(&["eval", input.to_str().unwrap(), "--format", "bin", "--backend", "cpu", "-q"], 4 * GIB);
    assert!(status.success(), "{status:?}: {err}");
    assert!(rss_kib < 400 * 1024, "peak RSS {rss_kib} KiB");
    assert!(leftovers(&d).is_empty());
}

/// Many worker threads under an address-space cap panicked in the thread
/// pool (exit 101) or aborted on an allocation (glibc's per-thread arenas
/// reserve address space the memory check did not see; found by review):
/// threads whose stacks do not fit are refused before any starts (one
/// whose signal stack could not be mapped panicked inside std, seen in
/// CI), few arenas are used under the cap, and a job that does not fit is
/// refused. Exit 1 each time.
#[test]
fn many_threads_under_an_address_space_cap_are_refused_or_run() {
    let d = dir("threads");
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    // 1.4·10⁶ samples, and 4.4·10⁷: more than 96 threads' chunks in flight.
    let (small, large) = (["eval", groom.to_str().unwrap(), "--samples", "64", "-q", "-o", "/dev/null"], ["eval", groom.to_str().unwrap(), "--samples", "2000", "-q", "-o", "/dev/null"]);
    for (threads, cap, args, says) in [("96", GIB / 8, small, "cannot start the worker threads (96): their stacks need"), ("96", GIB, large, "chunks of 32768 samples in flight need"), ("24", GIB, small, "")] {
        let mut c = bin();
        c.args(args).env("RAYON_NUM_THREADS", threads).stderr(Stdio::piped()).current_dir(&d);
        set_limit(&mut c, libc::RLIMIT_AS, cap);
        let o = c.output().unwrap();
        assert!(!stderr(&o).contains("panicked") && o.status.code().is_some(), "{threads} threads: {:?} {}", o.status, stderr(&o));
        if says.is_empty() {
            assert!(o.status.success(), "{threads} threads: {}", stderr(&o));
        } else {
            assert_eq!(o.status.code(), Some(1), "{threads} threads: {}", stderr(&o));
            assert!(stderr(&o).contains(says), "{threads} threads: {}", stderr(&o));
        }
    }
}

/// Worker threads whose stacks (RUST_MIN_STACK) the system cannot map
/// failed with no address-space limit set, and the error spoke of that
/// limit and RAYON_NUM_THREADS alone. It names RUST_MIN_STACK.
#[test]
fn a_thread_stack_that_cannot_be_mapped_is_named() {
    let d = dir("huge-stacks");
    let curves = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    // 1 PB a stack: beyond any 64-bit machine's user address space.
    let o = bin().args(["eval", curves.to_str().unwrap(), "-q", "-o", "/dev/null"]).env("RUST_MIN_STACK", "1000000000000000").current_dir(&d).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("; set RAYON_NUM_THREADS or RUST_MIN_STACK (each thread's stack, 1000000000000000 bytes) lower"), "{}", stderr(&o));
}

/// One of a thing was counted in the plural: "point 1 has 1 components",
/// "past the input's 1 curves".
#[test]
fn one_of_a_thing_is_counted_in_the_singular() {
    let (_, input) = dir_with("singular", "one.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1], [2, 0]]}]}"#);
    let o = splajn(&["eval", input.to_str().unwrap(), "-q"]);
    assert!(stderr(&o).contains("one.json: curve 0: point 1 has 1 component, but the curve has 2"), "{}", stderr(&o));
    let o = splajn(&["eval", input.to_str().unwrap(), "-q", "--curves", "1:1"]);
    assert!(stderr(&o).contains("--curves 1:1 ends at 2, past the input's 1 curve"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("1 curves"), "{}", stderr(&o));
    // The backend note of a job of one sample.
    let (_, one) = dir_with("singular-note", "one.json", r#"{"curves": [{"kind": "catmull-rom", "sampling": {"at": [0.5]}, "points": [[0, 0], [1, 1], [2, 0]]}]}"#);
    let o = splajn(&["eval", one.to_str().unwrap(), "--backend", "auto"]);
    assert!(o.status.success() && stderr(&o).contains("backend cpu: 1 sample is too few to gain from the GPU"), "{}", stderr(&o));
}

/// A `.hair` file with array bits the format does not define, or bytes
/// after its last array, was read as if neither were there. Both are
/// refused, naming the file, whether it is read by name or from stdin;
/// the example groom and splajn's own `.hair` output still read.
#[test]
fn hair_with_unknown_bits_or_trailing_bytes_is_refused() {
    let d = dir("hair-damaged");
    let groom = fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair")).unwrap();
    let long = d.join("in.hair");
    fs::write(&long, [&groom[..], &[0; 12]].concat()).unwrap();
    let mut bits = groom.clone();
    bits[12] |= 0x40;
    let flagged = d.join("flags.hair");
    fs::write(&flagged, &bits).unwrap();
    let says_long = "12 bytes after the last array (the header says 2000 strands, 24000 points); the file may be damaged or its counts wrong";
    let says_bits = "the header's array bits 0x57 include 0x40, which the format does not define";
    for (path, says) in [(&long, says_long), (&flagged, says_bits)] {
        let o = splajn(&["eval", path.to_str().unwrap(), "-q", "-o", "/dev/null"]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(stderr(&o).contains(&format!("{name}: {says}")), "{}", stderr(&o));
        // From stdin, parsed whole: the same error.
        let o = bin().args(["eval", "-", "-q", "-o", "/dev/null"]).stdin(File::open(path).unwrap()).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains(&format!("stdin: {says}")), "{}", stderr(&o));
    }
    // The groom reads, and what splajn writes from it reads back.
    let out = d.join("out.hair");
    let g = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let o = splajn(&["eval", g.to_str().unwrap(), "-q", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = splajn(&["eval", out.to_str().unwrap(), "-q", "-o", "/dev/null"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The memory check counted every thread's chunks in flight, whatever the
/// job: 438 samples with frames on 96 threads were refused as needing
/// 3.38 GiB under a 2.8 GiB cap (and as needing 72 MiB on 2 threads under
/// 58 MiB). Only what the job has can be in flight.
#[test]
fn a_small_job_on_many_threads_is_not_refused_for_memory() {
    let d = dir("small-many-threads");
    let curves = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    for (threads, cap) in [("96", 3_000_000 * 1024), ("2", 60_000 * 1024)] {
        let mut c = bin();
        c.args(["eval", curves.to_str().unwrap(), "--frames", "-q", "-o", "/dev/null"]).env("RAYON_NUM_THREADS", threads).stderr(Stdio::piped()).current_dir(&d);
        set_limit(&mut c, libc::RLIMIT_AS, cap);
        let o = c.output().unwrap();
        assert!(o.status.success(), "{threads} threads under {cap} bytes: {:?} {}", o.status, stderr(&o));
    }
}

/// A manifest that cannot be written once the output is: the earlier
/// run's at its path described another output and stayed (found by
/// review); it is removed and the message says so. A manifest to a
/// closed stdout is refused before the job (it was found after it).
#[test]
fn a_manifest_that_cannot_be_written_takes_the_stale_one_away() {
    let (d, small) = dir_with("stale-manifest", "small.json", SMALL);
    let manifest = d.join("m.json");
    fs::write(&manifest, "an earlier run's\n").unwrap();
    let mut c = bin();
    // Samples to stdout (a pipe: no file-size limit), the manifest to a file of at most 64 bytes.
    c.args(["eval", small.to_str().unwrap(), "-q", "--manifest", manifest.to_str().unwrap()]).stdout(Stdio::piped()).stderr(Stdio::piped());
    set_limit(&mut c, libc::RLIMIT_FSIZE, 64);
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(o.stdout.starts_with(b"curve,segment,t,u,x,y\n"), "the samples were written");
    assert!(stderr(&o).contains("the output stdout was written, without its manifest (the earlier one at"), "{}", stderr(&o));
    assert!(!manifest.exists(), "the stale manifest stayed");
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));

    let out = d.join("out.csv");
    let mut c = bin();
    c.args(["eval", small.to_str().unwrap(), "-q", "-o", out.to_str().unwrap(), "--manifest", "-"]).stderr(Stdio::piped());
    close_stdout(&mut c);
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("stdout is closed, so the manifest would be lost; give --manifest a FILE"), "{}", stderr(&o));
    assert!(!out.exists(), "the job ran");
}

/// `2>/dev/full` panicked (exit 101) on a valid job.
#[test]
fn unwritable_stderr_does_not_fail_a_valid_job() {
    let (d, input) = dir_with("devfull", "small.json", SMALL);
    let out = d.join("out.csv");
    let full = || File::options().write(true).open("/dev/full").unwrap();
    // Without --quiet the backend note goes to stderr.
    let o = bin().args(["eval", input.to_str().unwrap(), "-o", out.to_str().unwrap()]).stderr(full()).output().unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(fs::read_to_string(&out).unwrap().lines().count(), 1 + 9);
    // A failing job still says so in its exit code.
    let o = bin().args(["eval", "/nonexistent.json"]).stderr(full()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let o = bin().args(["plot", input.to_str().unwrap(), "-o", d.join("p.svg").to_str().unwrap()]).stderr(full()).output().unwrap();
    assert_eq!(o.status.code(), Some(0));
}

/// `>&-` lost the samples with exit 0.
#[test]
fn closed_stdout_is_an_error() {
    let (_, input) = dir_with("closed", "small.json", SMALL);
    for args in [&["eval", input.to_str().unwrap()][..], &["info"]] {
        let mut c = bin();
        c.args(args).stderr(Stdio::piped());
        close_stdout(&mut c);
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("stdout is closed"), "{}", stderr(&o));
        // Only eval has samples and -o to speak of.
        assert_eq!(stderr(&o).contains("-o FILE"), args[0] == "eval", "{}", stderr(&o));
    }
    // An open stdout on /dev/null is not closed.
    let o = bin().args(["eval", input.to_str().unwrap(), "-q"]).stdout(Stdio::null()).output().unwrap();
    assert!(o.status.success());
}

/// `| head -c 100` printed an error; the convention is a quiet non-zero exit.
#[test]
fn broken_pipe_is_a_quiet_non_zero_exit() {
    let d = dir("epipe");
    let input = big_job(&d, 1_000_000);
    let mut child = bin().args(["eval", input.to_str().unwrap(), "--backend", "cpu", "-q"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut head = [0u8; 100];
    stdout.read_exact(&mut head).unwrap();
    assert!(head.starts_with(b"curve,segment,t,u,x,y\n"));
    drop(stdout);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(141));
    assert_eq!(stderr(&o), "");
    // Into another descriptor, and into a named pipe, whose reader left:
    // they said "Broken pipe (os error 32)" and exited 1.
    let fifo = d.join("fifo");
    let path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(path.as_ptr(), 0o644) }, 0);
    let (i, f) = (input.to_str().unwrap(), fifo.to_str().unwrap());
    let sh = |script: &str| Command::new("sh").args(["-c", script, env!("CARGO_BIN_EXE_splajn"), i, f]).env("XDG_RUNTIME_DIR", "/tmp").output().unwrap();
    let o = sh(r#"(head -c 100 "$2" > /dev/null &); "$0" eval "$1" --backend cpu -q -o "$2""#);
    assert_eq!((o.status.code(), stderr(&o).as_str()), (Some(141), ""));
    let mut fds = [0; 2];
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    let (read_end, write_end) = (fds[0], fds[1]);
    let mut c = bin();
    c.args(["eval", i, "--backend", "cpu", "-q", "-o", "/dev/fd/3"]).stdout(Stdio::null()).stderr(Stdio::piped());
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(move || {
            // (The read end may be descriptor 3 itself: closed first.)
            libc::close(read_end);
            if libc::dup2(write_end, 3) < 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let child = c.spawn().unwrap();
    unsafe { libc::close(write_end) };
    // SAFETY: the read end is this process's, owned by the File from here.
    let mut reader = unsafe { <File as std::os::fd::FromRawFd>::from_raw_fd(read_end) };
    let read = reader.read_exact(&mut head);
    drop(reader);
    let o = child.wait_with_output().unwrap();
    assert!(read.is_ok() && head.starts_with(b"curve,segment,t,u,x,y\n"), "{read:?}: {}", stderr(&o));
    assert_eq!((o.status.code(), stderr(&o).as_str()), (Some(141), ""));
}

/// Waits until `pid` has its output open in `d` (an unnamed `#N (deleted)`
/// or the named temp file; not the input, not `d` itself) and the first
/// bytes have reached it: the write is under way, however loaded the
/// machine is.
fn wait_until_writing(pid: u32, d: &Path) {
    let start = Instant::now();
    let d = fs::canonicalize(d).unwrap();
    let output = |t: &Path| t.parent() == Some(d.as_path()) && t.file_name().is_some_and(|n| n != "big.json");
    loop {
        // The fd's own metadata: it follows the link even to an unnamed file.
        let writing = fs::read_dir(format!("/proc/{pid}/fd"))
            .into_iter()
            .flatten()
            .flatten()
            .any(|e| fs::read_link(e.path()).is_ok_and(|t| output(&t)) && fs::metadata(e.path()).is_ok_and(|m| m.len() > 0));
        if writing {
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "the job never started writing");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A job of `segments` × 1000 samples over many segments, so that the
/// output streams out chunk by chunk (one segment's samples are one row,
/// and a row is never split, so a one-segment job writes only at its end).
fn streaming_job(d: &Path, segments: usize) -> PathBuf {
    let p = d.join("big.json");
    let points: Vec<String> = (0..=segments).map(|i| format!("[{i}, {}]", i % 7)).collect();
    fs::write(&p, format!(r#"{{"curves": [{{"kind": "catmull-rom", "samples_per_segment": 1000, "points": [{}]}}]}}"#, points.join(", "))).unwrap();
    p
}

/// Signals `eval` in the middle of a 10⁷-sample CSV; returns how it ended.
fn interrupt(d: &Path, sig: i32, named: bool) -> std::process::ExitStatus {
    let input = streaming_job(d, 10_000);
    let out = d.join("out.csv");
    fs::write(&out, "old output\n").unwrap();
    let mut c = bin();
    c.args(["eval", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--backend", "cpu", "-q"]);
    if named {
        c.env("SPLAJN_TEST_NO_O_TMPFILE", "1");
    }
    let mut child = c.spawn().unwrap();
    wait_until_writing(child.id(), d);
    // SAFETY: signals our own child.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, sig) }, 0);
    let status = child.wait().unwrap();
    assert_eq!(fs::read_to_string(&out).unwrap(), "old output\n", "signal {sig}: the old output was damaged");
    status
}

/// SIGINT, SIGTERM, SIGHUP and SIGKILL in the middle of the write each left
/// `.NAME.splajn-PID.tmp` behind (up to 109 MB).
#[test]
fn signals_leave_nothing_behind_and_the_old_output_intact() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT, libc::SIGKILL] {
        let d = dir(&format!("signal-{sig}"));
        let status = interrupt(&d, sig, false);
        assert_eq!(status.signal(), Some(sig), "{status:?}");
        assert!(leftovers(&d).is_empty(), "signal {sig} left {:?}", leftovers(&d));
    }
}

/// The same where O_TMPFILE is not used: the named temp file is removed
/// on SIGINT, SIGTERM, SIGHUP and SIGQUIT (which left it; found by
/// review), and the next run removes what SIGKILL left.
#[test]
fn named_temp_files_are_removed_on_signals_and_after_sigkill() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT] {
        let d = dir(&format!("named-{sig}"));
        let status = interrupt(&d, sig, true);
        assert_eq!(status.signal(), Some(sig), "{status:?}");
        assert!(leftovers(&d).is_empty(), "signal {sig} left {:?}", leftovers(&d));
    }
    let d = dir("named-kill");
    interrupt(&d, libc::SIGKILL, true);
    let left = leftovers(&d);
    assert_eq!(left.len(), 1, "SIGKILL cannot be caught: {left:?}");
    // The signal came in the middle of the write.
    let stale = d.join(&left[0]);
    assert!(fs::metadata(&stale).unwrap().len() > 0, "killed before writing");
    // Stale only once nobody has written it for a while.
    File::options().write(true).open(&stale).unwrap().set_modified(std::time::SystemTime::now() - Duration::from_secs(60)).unwrap();
    let small = d.join("small.json");
    fs::write(&small, SMALL).unwrap();
    // Another output's run leaves it (its PID may be a live process of
    // another PID namespace); the next run of the same output removes it.
    let o = splajn(&["eval", small.to_str().unwrap(), "-o", d.join("other.csv").to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(leftovers(&d), left, "another output's run removed it");
    let o = splajn(&["eval", small.to_str().unwrap(), "-o", d.join("out.csv").to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(leftovers(&d).is_empty(), "the dead process's temp file stayed: {:?}", leftovers(&d));
}

/// A signal ignored from the start (`nohup`, `trap '' INT`) stays
/// ignored: the handlers that remove the temp file made it end the run
/// (found by review). And a file-size limit (`ulimit -f`) is an error
/// that cleans up, not SIGXFSZ ending the process with the named temp
/// file left behind.
#[test]
fn ignored_signals_stay_ignored_and_a_file_size_limit_is_an_error() {
    for named in [false, true] {
        let d = dir(&format!("nohup-{named}"));
        let input = streaming_job(&d, 10_000);
        let out = d.join("out.csv");
        let mut c = bin();
        c.args(["eval", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--backend", "cpu", "-q"]);
        if named {
            c.env("SPLAJN_TEST_NO_O_TMPFILE", "1");
        }
        // SAFETY: signal is async-signal-safe.
        unsafe {
            c.pre_exec(|| {
                libc::signal(libc::SIGHUP, libc::SIG_IGN);
                Ok(())
            });
        }
        let mut child = c.spawn().unwrap();
        wait_until_writing(child.id(), &d);
        // SAFETY: signals our own child.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGHUP) }, 0);
        let status = child.wait().unwrap();
        assert!(status.success(), "named {named}: {status:?}");
        assert_eq!(fs::read_to_string(&out).unwrap().lines().count(), 10_000 * 1000 + 2, "named {named}");
        assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));

        // 10⁵ samples: at least 1.2 MB of csv (12 bytes a row), about 4 MB
        // written. Under a limit of 2 MB the write fails as the file grows;
        // under 1 MB the room is found short before the work.
        let input = streaming_job(&d, 100);
        let limited = d.join("limited.csv");
        fs::write(&limited, "old output\n").unwrap();
        for (limit, said) in [(2 << 20, "limited.csv: File too large"), (1 << 20, "limited.csv: the output needs at least 1200012 bytes (1.1 MiB), but the file-size limit (ulimit -f) leaves room for 1048576 (1.0 MiB) (nothing was written)")] {
            let mut c = bin();
            c.args(["eval", input.to_str().unwrap(), "-o", limited.to_str().unwrap(), "--backend", "cpu", "-q"]).stderr(Stdio::piped());
            if named {
                c.env("SPLAJN_TEST_NO_O_TMPFILE", "1");
            }
            set_limit(&mut c, libc::RLIMIT_FSIZE, limit);
            let o = c.output().unwrap();
            assert_eq!(o.status.code(), Some(1), "named {named}: {:?} {}", o.status, stderr(&o));
            assert!(stderr(&o).contains(said), "{}", stderr(&o));
            assert_eq!(fs::read_to_string(&limited).unwrap(), "old output\n");
            assert!(leftovers(&d).is_empty(), "named {named}: {:?}", leftovers(&d));
        }
    }
}

/// A temp file of a live process, or a fresh one, is not touched.
#[test]
fn temp_files_of_live_processes_stay() {
    let d = dir("live");
    let live = d.join(format!(".out.csv.splajn-{}.tmp", std::process::id()));
    fs::write(&live, "being written").unwrap();
    File::options().write(true).open(&live).unwrap().set_modified(std::time::SystemTime::now() - Duration::from_secs(60)).unwrap();
    let small = d.join("small.json");
    fs::write(&small, SMALL).unwrap();
    assert!(splajn(&["eval", small.to_str().unwrap(), "-o", d.join("out.csv").to_str().unwrap(), "-q"]).status.success());
    assert!(live.exists());
}

/// An output that exists is replaced whole, and a failed run keeps it.
#[test]
fn outputs_are_replaced_atomically() {
    for named in [false, true] {
        let (d, small) = dir_with(&format!("replace-{named}"), "small.json", SMALL);
        let out = d.join("out.csv");
        fs::write(&out, "old output\n").unwrap();
        let run = |input: &Path| {
            let mut c = bin();
            c.args(["eval", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
            if named {
                c.env("SPLAJN_TEST_NO_O_TMPFILE", "1");
            }
            c.output().unwrap()
        };
        let bad = d.join("bad.json");
        fs::write(&bad, r#"{"curves": [{"kind": "hermite", "samples_per_segment": 0, "points": [[0,0],[1,1]]}]}"#).unwrap();
        assert_eq!(run(&bad).status.code(), Some(1));
        assert_eq!(fs::read_to_string(&out).unwrap(), "old output\n");
        assert!(run(&small).status.success());
        assert_eq!(fs::read_to_string(&out).unwrap().lines().count(), 10);
        assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    }
}

/// A read-only output is refused before any work, as the shell's `>`
/// refuses it, and stays as it was: the rename would have replaced it
/// (the directory is writable). Run as `nobody` where the tests run as
/// root, whom no permission stops.
#[test]
fn a_read_only_output_is_refused_and_kept() {
    use std::os::unix::fs::PermissionsExt;
    let d = dir("read-only");
    let root = unsafe { libc::geteuid() } == 0;
    // Everyone may create files here (the child may be `nobody`).
    fs::set_permissions(&d, fs::Permissions::from_mode(0o777)).unwrap();
    let small = d.join("small.json");
    fs::write(&small, SMALL).unwrap();
    fs::set_permissions(&small, fs::Permissions::from_mode(0o644)).unwrap();
    let out = d.join("out.csv");
    fs::write(&out, "kept\n").unwrap();
    fs::set_permissions(&out, fs::Permissions::from_mode(0o444)).unwrap();
    for named in [false, true] {
        let mut c = bin();
        c.args(["eval", small.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
        if named {
            c.env("SPLAJN_TEST_NO_O_TMPFILE", "1");
        }
        if root {
            // SAFETY: only async-signal-safe calls between fork and exec.
            unsafe {
                c.pre_exec(|| {
                    if libc::setgid(65534) != 0 || libc::setuid(65534) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
        }
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("may not be written") && stderr(&o).contains("nothing was written"), "{}", stderr(&o));
        assert_eq!(fs::read_to_string(&out).unwrap(), "kept\n");
        assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    }
}

/// `eval --tension -3` was rejected by the argument parser.
#[test]
fn eval_accepts_negative_flag_values() {
    let d = dir("negative");
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let out = d.join("out.csv");
    let o = splajn(&["eval", groom.to_str().unwrap(), "--kind", "kochanek-bartels", "--tension", "-3", "--bias", "-0.5", "--continuity", "-1", "-o", out.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.exists());
}

/// `--view -1,0,0` was "unexpected argument '-1' found" (exit 2), since a
/// list is not a number; only `--view=-1,0,0` worked.
#[test]
fn eval_accepts_a_view_that_starts_negative() {
    let d = dir("negative-view");
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let (joined, spaced) = (d.join("joined.ply"), d.join("spaced.ply"));
    let eval = |view: &[&str], out: &Path| splajn(&[&["eval", groom.to_str().unwrap(), "--mesh", "ribbon", "--curves", "0:3", "-q", "-o", out.to_str().unwrap()], view].concat());
    let o = eval(&["--view", "-1,0,-0.5"], &spaced);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = eval(&["--view=-1,0,-0.5"], &joined);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(fs::read(&spaced).unwrap(), fs::read(&joined).unwrap());
    // A bad list is still the parser's error, naming the value.
    let o = eval(&["--view", "-1,x,0"], &spaced);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("\"x\" in \"-1,x,0\" is not a number"), "{}", stderr(&o));
}

/// `--view` was taken as f32 and normalised there: `1e20,1e20,1e20`
/// squared to infinity and `1e-40,1e-40,1e-40` to zero, and the ribbons
/// silently lay along the frames' normal instead of facing the view
/// (`1e-20,…` lost the normals' unit length); `1e-300,0,0` and `1e39,0,0`
/// were refused as "not finite and not zero". A direction of any finite
/// length faces the same way now.
#[test]
fn a_view_of_any_length_is_its_direction() {
    let d = dir("view-length");
    let input = d.join("c.json");
    fs::write(&input, r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "widths": 0.1, "points": [[0, 0, 0], [1, 2, 0], [3, 1, 0]]}]}"#).unwrap();
    let ribbon = |view: Option<&str>| {
        let out = d.join("r.ply");
        let mut args = vec!["eval", input.to_str().unwrap(), "--mesh", "ribbon", "-q", "-o", out.to_str().unwrap()];
        args.extend(view.map(|v| ["--view", v]).iter().flatten());
        let o = splajn(&args);
        assert!(o.status.success(), "{view:?}: {}", stderr(&o));
        fs::read(&out).unwrap()
    };
    let unit = ribbon(Some("1,1,1"));
    assert_ne!(unit, ribbon(None));
    for view in ["1e20,1e20,1e20", "1e-20,1e-20,1e-20", "1e-40,1e-40,1e-40", "1e300,1e300,1e300", "5e-324,5e-324,5e-324"] {
        assert!(ribbon(Some(view)) == unit, "--view {view} does not face 1,1,1");
    }
    assert_eq!(ribbon(Some("1e-300,0,0")), ribbon(Some("1,0,0")));
    assert_eq!(ribbon(Some("1e39,0,0")), ribbon(Some("1,0,0")));
}

/// `plot -o p.jpg` (or .txt, or no extension) wrote SVG with exit 0.
#[test]
fn plot_refuses_unknown_picture_formats() {
    let d = dir("plot-ext");
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/curves.json");
    for name in ["p.jpg", "p.txt", "p"] {
        let out = d.join(name);
        let o = splajn(&["plot", input.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        assert!(stderr(&o).contains(".svg or .png"), "{name}: {}", stderr(&o));
        assert!(!out.exists(), "{name}");
        let o = splajn(&["plot", "--basis", "hermite", "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
    }
    assert!(leftovers(&d).is_empty());
    assert!(splajn(&["plot", input.to_str().unwrap(), "-o", d.join("p.SVG").to_str().unwrap()]).status.success());
}

/// 10⁶ curves gave a 501 MB SVG and a PNG abort: huge inputs are drawn
/// decimated, with a note.
#[test]
fn plot_of_a_huge_input_is_bounded_and_says_so() {
    let d = dir("plot-huge");
    let curve = r#"{"kind": "catmull-rom", "samples_per_segment": 8, "points": [[0, 0], [1, 2], [3, 1]]}"#;
    let input = d.join("many.json");
    fs::write(&input, format!(r#"{{"curves": [{}]}}"#, vec![curve; 100_000].join(","))).unwrap();
    let svg = d.join("many.svg");
    let o = splajn(&["plot", input.to_str().unwrap(), "-o", svg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("100000 curves with 1700000 samples are too many to draw in full; drawing every 50th curve (2000 of 100000)"), "{}", stderr(&o));
    let len = fs::metadata(&svg).unwrap().len();
    assert!(len < 8 << 20, "{len} bytes");
    let png = d.join("many.png");
    let o = splajn(&["plot", input.to_str().unwrap(), "-o", png.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(&fs::read(&png).unwrap()[1..4], b"PNG");
}

/// A picture of too many samples was refused with "lower
/// samples_per_segment" whatever gave the samples: a spacing plan has no
/// such field. The refusal names both ways to fewer samples.
#[test]
fn plot_of_too_many_samples_says_how_to_have_fewer() {
    let (d, input) = dir_with("plot-too-many", "spaced.json", r#"{"curves": [{"kind": "catmull-rom", "sampling": {"spacing": 1e-9}, "points": [[0, 0], [1, 1], [2, 0]]}]}"#);
    let (status, err, _) = run_limited(&["plot", input.to_str().unwrap(), "-o", d.join("spaced.svg").to_str().unwrap()], GIB);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("the picture's 2886395994 samples and their drawing need"), "{err}");
    assert!(err.contains("; fewer samples: a lower samples_per_segment, or a sampling plan of fewer (a larger spacing or tolerance, a smaller arc_length)"), "{err}");
}

/// `plot` built and sampled every strand before choosing the 2000 it
/// draws: 300000 strands of 16 points (58 MB) took 1.5 GB, and aborted
/// under `ulimit -v 1000000`. Only the strands drawn are built now.
#[test]
fn plot_of_a_big_hair_file_takes_the_memory_of_what_it_draws() {
    let d = dir("plot-big-hair");
    let (strands, per_strand) = (200_000u32, 16u32);
    let mut h = vec![0u8; 128];
    h[..4].copy_from_slice(b"HAIR");
    h[4..8].copy_from_slice(&strands.to_le_bytes());
    h[8..12].copy_from_slice(&(strands * per_strand).to_le_bytes());
    h[12..16].copy_from_slice(&2u32.to_le_bytes());
    h[16..20].copy_from_slice(&(per_strand - 1).to_le_bytes());
    h[20..24].copy_from_slice(&1f32.to_le_bytes());
    let input = d.join("big.hair");
    // Written as it is made: held whole here, the file's 38 MB would count
    // in the peak RSS of the other tests' children forked meanwhile.
    let mut w = std::io::BufWriter::new(File::create(&input).unwrap());
    w.write_all(&h).unwrap();
    // Points scattered in the unit cube (a multiplicative hash of the index).
    for k in 0..strands * per_strand * 3 {
        let x = k.wrapping_mul(2_654_435_761) >> 8;
        w.write_all(&(x as f32 / (1u32 << 24) as f32).to_le_bytes()).unwrap();
    }
    w.flush().unwrap();
    drop(w);
    let png = d.join("big.png");
    let (status, err, rss_kib) = run_limited_alone(&["plot", input.to_str().unwrap(), "-o", png.to_str().unwrap()], GIB);
    assert!(status.success(), "{status:?}: {err}");
    // The strands not drawn are still counted (and checked).
    assert!(err.contains("200000 curves with 24200000 samples are too many to draw in full; drawing every 100th curve (2000 of 200000), every 2nd point of each line, without dots"), "{err}");
    // The file's 38 MB of points and the picture's few (about 60 MB in
    // all; it was 1 GB).
    assert!(rss_kib < 128 * 1024, "peak RSS {rss_kib} KiB");
    assert_eq!(&fs::read(&png).unwrap()[1..4], b"PNG");
}

/// Structs written as arrays of their fields (which serde derive accepts)
/// gave exit 0 and samples.
#[test]
fn json_objects_given_as_arrays_are_refused() {
    let d = dir("arrays");
    for (name, text, want) in [
        ("top.json", r#"[[[[[0,0],[1,1]],"hermite",2]]]"#, "invalid type: sequence, expected the input as a JSON object at line 1 column 0"),
        ("curve.json", r#"{"curves": [[[[0,0],[1,1]],"hermite",2]]}"#, "curve 0: invalid type: sequence, expected a curve as a JSON object at line 1 column 12"),
        ("ends.json", r#"{"curves": [{"kind": "cardinal", "samples_per_segment": 2, "points": [[0,0],[1,1]], "ends": {"clamped": [[1,0],[0,1]]}}]}"#, "curve 0: ends.clamped: invalid type: sequence, expected clamped ends as a JSON object"),
    ] {
        let input = d.join(name);
        fs::write(&input, text).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        assert!(o.stdout.is_empty(), "{name}");
        assert!(stderr(&o).contains(&format!("{name}: {want}")), "{name}: {}", stderr(&o));
    }
}

/// An error inside per-end ends, `"ends": {"start": E, "end": E}`, was
/// named `ends` alone and placed at the end of `"ends"` (the form was read
/// from a buffered value), so that `"end": 3` did not say which end; a
/// clamped tangent of the wrong length said "a clamped end's tangent". Each
/// names the file, the curve and `ends.start` or `ends.end`, with and
/// without `--keep-going`.
#[test]
fn per_end_ends_errors_name_the_curve_and_the_end() {
    let d = dir("per-end-errors");
    let input = d.join("in.json");
    for (ends, want) in [
        (r#"{"start": "bogus", "end": "open"}"#, "curve 1: ends.start: unknown variant `bogus`, expected one of `open`, `duplicate`, `reflected`, `relaxed`, `bessel`, `clamped` at line 2 column 26"),
        (r#"{"start": "open", "end": 3}"#, r#"curve 1: ends.end: 3 is not an end: one of "open", "duplicate", "reflected", "relaxed", "bessel", or {"clamped": [x, y, …]} at line 2 column 36"#),
        (r#"{"start": null, "end": "open"}"#, "curve 1: ends.start: null is not an end"),
        (r#"{"start": [1, 0], "end": "open"}"#, "curve 1: ends.start: an array is not an end"),
        (r#"{"start": "open", "end": {"clamped": "x"}}"#, r#"curve 1: ends.end: invalid type: string "x", expected a sequence"#),
        (r#"{"start": {"clamped": [1, "a"]}, "end": "open"}"#, r#"curve 1: ends.start: invalid type: string "a", expected f64"#),
        (r#"{"start": "clamped", "end": "open"}"#, r#"curve 1: ends.start: this option takes a value, as {"clamped": [x, y, …]}, not a bare name"#),
        (r#"{"start": "open", "end": {"clamped": []}}"#, "curve 1: ends.end: the clamped tangent has 0 numbers; it takes one per coordinate of the points (2, 3 or 4)"),
        (r#"{"start": {"clamped": [1]}, "end": "open"}"#, "curve 1: ends.start: the clamped tangent has 1 number; it takes one per coordinate of the points (2, 3 or 4)"),
        (r#"{"start": "open", "end": {"bogus": [1]}}"#, "curve 1: ends.end: unknown variant `bogus`"),
        (r#"{"start": "open"}"#, r#"curve 1: ends: per-end "ends": missing field `end`"#),
        (r#"{"start": "open", "end": "open", "middle": 1}"#, r#"curve 1: ends: per-end "ends": unknown field `middle`, expected `start` or `end`"#),
        (r#"{"end": "open", "end": "open", "start": "open"}"#, r#"curve 1: ends: per-end "ends": duplicate field `end`"#),
        ("3", "curve 1: ends: invalid type: integer `3`, expected a name"),
        (r#""loose""#, "curve 1: ends: unknown variant `loose`, expected one of `open`"),
        (r#"{"clamped": {"start": [1, 0], "end": [0, 1]}, "start": "open"}"#, r#"curve 1: ends: "start" beside "clamped""#),
        (r#"{"bogus": 1}"#, r#"curve 1: ends: unknown variant `bogus`, expected one of `open`, `duplicate`, `reflected`, `relaxed`, `bessel`, `clamped`, or per end "start" and "end""#),
        (r#"{"open": 1}"#, r#"curve 1: ends: "open" is a name for both ends, given as a string ("ends": "open"), not as a key"#),
    ] {
        fs::write(&input, format!("{{\"curves\": [{{\"kind\": \"catmull-rom\", \"samples_per_segment\": 2, \"points\": [[0, 0], [1, 1], [2, 0]]}},\n{{\"ends\": {ends}, \"kind\": \"catmull-rom\", \"samples_per_segment\": 2, \"points\": [[0, 0], [1, 1], [2, 0]]}}]}}")).unwrap();
        for keep_going in [false, true] {
            let mut args = vec!["eval", input.to_str().unwrap(), "-q", "-o", "/dev/null"];
            if keep_going {
                args.push("--keep-going");
            }
            let o = splajn(&args);
            assert_eq!(o.status.code(), Some(if keep_going { 3 } else { 1 }), "{ends}: {}", stderr(&o));
            assert!(stderr(&o).contains(&format!("in.json: {want}")), "{ends} (--keep-going {keep_going}): {}", stderr(&o));
        }
    }
}

/// `"tension": null` (any optional field given null) was read as the field
/// left out: the default, and on a kind without the field no error. The
/// contract refuses it, as it refuses `"closed": null`, naming the field.
#[test]
fn null_for_an_optional_field_is_refused() {
    let d = dir("null-fields");
    let input = d.join("in.json");
    for (field, kind, want) in [
        ("tension", "cardinal", "tension: null is not a number or an array of numbers; leave the field out for its default"),
        ("tension", "catmull-rom", "tension: null is not a number or an array of numbers"),
        ("ends", "catmull-rom", "ends: null is not a name of ends or an object of them"),
        ("parametrization", "catmull-rom", "parametrization: null is not a parametrization"),
        ("widths", "catmull-rom", "widths: null is not a number or an array of numbers"),
        ("start", "hermite", "start: null is not an end condition"),
        ("periodic", "hermite", r#"periodic: null is not "cyclic" or "acyclic""#),
        ("knots", "hermite", "knots: null is not an array of numbers"),
        ("r0", "hermite-local", "r0: null is not an array of numbers"),
        ("sampling", "catmull-rom", "sampling: null is not a sampling plan"),
    ] {
        let samples = if field == "sampling" { "" } else { r#""samples_per_segment": 2, "# };
        fs::write(&input, format!(r#"{{"curves": [{{"kind": "{kind}", {samples}"points": [[0, 0], [1, 1], [2, 0]], "{field}": null}}]}}"#)).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap(), "-q", "-o", "/dev/null"]);
        assert_eq!(o.status.code(), Some(1), "{field}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("in.json: curve 0: {want}")), "{field}: {}", stderr(&o));
    }
    // Inside a sampling plan too.
    fs::write(&input, r#"{"curves": [{"kind": "catmull-rom", "sampling": {"tolerance": 0.01, "max_per_segment": null}, "points": [[0, 0], [1, 1], [2, 0]]}]}"#).unwrap();
    let o = splajn(&["eval", input.to_str().unwrap(), "-q", "-o", "/dev/null"]);
    assert!(stderr(&o).contains("in.json: curve 0: sampling.max_per_segment: null is not an integer; leave the field out for its default"), "{}", stderr(&o));
}

/// A key given twice inside `"ends"` or `"parametrization"` was read
/// without a word, the last one winning (those two are buffered as a
/// `serde_json::Value`, which keeps the last), where a key given twice
/// anywhere else is "duplicate field".
#[test]
fn duplicate_keys_in_ends_and_parametrization_are_refused() {
    let d = dir("duplicates");
    let curve = |field: &str| format!(r#"{{"curves": [{{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0,0],[1,1],[2,0],[3,1]], {field}}}]}}"#);
    for (name, field, want) in [
        ("per-end.json", r#""ends": {"start": "open", "start": "bessel", "end": "open"}"#, "duplicate field `start`"),
        ("clamped.json", r#""ends": {"clamped": {"start": [1, 0], "end": [1, 0], "end": [0, 1]}}"#, "duplicate field `end`"),
        ("one-end.json", r#""ends": {"start": {"clamped": [1, 0]}, "end": "open", "end": "reflected"}"#, "duplicate field `end`"),
        ("alpha.json", r#""parametrization": {"alpha": 0.5, "alpha": 1}"#, "duplicate field `alpha`"),
    ] {
        let input = d.join(name);
        fs::write(&input, curve(field)).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{name}");
        assert!(stderr(&o).contains(&format!("{name}: curve 0: ")) && stderr(&o).contains(want), "{name}: {}", stderr(&o));
    }
    // The same values once each are read as before.
    let input = d.join("once.json");
    fs::write(&input, curve(r#""ends": {"start": {"clamped": [1, 0]}, "end": "reflected"}, "parametrization": {"alpha": 0.5}"#)).unwrap();
    let o = splajn(&["eval", input.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A global spline's `"start"` or `"end"` that was neither a name nor an
/// object of one key (`{}`, `{"clamped": …, "second": …}`, a number) was
/// "end: expected value", which says nothing of what one is.
#[test]
fn a_malformed_end_condition_says_what_one_is() {
    let d = dir("end-condition");
    for (name, end) in [("two.json", r#"{"clamped": [1, 0], "second": [0, 0]}"#), ("empty.json", "{}"), ("number.json", "5")] {
        let input = d.join(name);
        fs::write(&input, format!(r#"{{"curves": [{{"kind": "hermite", "samples_per_segment": 2, "points": [[0,0],[1,1],[2,0]], "end": {end}}}]}}"#)).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let e = stderr(&o);
        assert!(e.contains(&format!("{name}: curve 0: end: an end condition is one of \"natural\"")) && e.contains(r#"{"clamped": [x, y, …]}"#) && e.contains(" at line 1 column "), "{name}: {e}");
        assert!(!e.contains("expected value"), "{name}: {e}");
    }
}

/// Kochanek–Bartels with b = c = 0 accepted T > 1, which cardinal refuses.
#[test]
fn kochanek_bartels_refuses_tension_above_one() {
    let d = dir("kb");
    for kind in ["cardinal", "kochanek-bartels"] {
        let input = d.join(format!("{kind}.json"));
        fs::write(&input, format!(r#"{{"curves": [{{"kind": "{kind}", "tension": 1.5, "samples_per_segment": 2, "points": [[0,0],[1,1],[2,0]]}}]}}"#)).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{kind}");
        assert!(stderr(&o).contains("curve 0: tension 1.5 gives a negative scale s = -0.25; the tension must be at most 1"), "{kind}: {}", stderr(&o));
    }
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let o = splajn(&["eval", groom.to_str().unwrap(), "--kind", "kochanek-bartels", "--tension", "1.5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("negative scale"), "{}", stderr(&o));
}

/// `--tension -1e300` (or `--bias 1e200`) on a `.hair` file blamed every
/// strand ("strand 0: segment 0 overflows … (coordinates too large?)",
/// and with --keep-going 1981 strands left out and an empty output): the
/// option's probe strand only built its segments, and the f32 check is
/// the table builder's. It is one error naming the option now.
#[test]
fn hair_options_that_overflow_every_strand_are_one_error() {
    let d = dir("overflowing-options");
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let out = d.join("t.bin");
    // (-1e307 overflows the segments' f64 bound as they are built, -1e300
    // only the rows' f32 check: either is the option's fault.)
    for (kind, option, value) in [("cardinal", "--tension", "-1e300"), ("cardinal", "--tension", "-1e307"), ("kochanek-bartels", "--bias", "1e200"), ("kochanek-bartels", "--continuity", "-1e100")] {
        let o = splajn(&["eval", groom.to_str().unwrap(), "--kind", kind, option, value, "--keep-going", "-o", out.to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(1), "{option} {value}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(&format!("groom.hair: the options for its strands: {option} {value} overflows f32")) && !e.contains("strand 0") && e.lines().count() == 1, "{option} {value}: {e}");
        assert!(!out.exists());
    }
    // Large values that fit still run.
    let o = splajn(&["eval", groom.to_str().unwrap(), "--kind", "cardinal", "--tension", "-1e20", "--curves", "0:3", "-q", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A JSON curve whose own fields overflow its segments (`"tension":
/// -1e300`, an end tangent of 1e308) was blamed on its coordinates,
/// "segment 0 overflows … (coordinates too large?)", though the curve was
/// of unit size (found by a hostile sweep): its spec is probed on the
/// error's path (`Spec::blamed`), which names its fields. Huge
/// coordinates are still the coordinates' fault, and with `--keep-going`
/// such a curve is left out with that reason.
#[test]
fn a_json_curve_whose_fields_overflow_is_blamed_on_them() {
    let curve = |fields: &str, points: &str| format!(r#"{{"samples_per_segment": 2, {fields}, "points": {points}}}"#);
    let unit = "[[0,0],[1,1],[2,0]]";
    let (_, input) = dir_with(
        "overflowing-fields",
        "fields.json",
        format!(
            r#"{{"curves": [{}, {}, {}, {}]}}"#,
            curve(r#""kind": "cardinal", "tension": -1e300"#, unit),
            curve(r#""kind": "hermite-local", "r0": [1e308, 0], "r1": [0, 0]"#, unit),
            curve(r#""kind": "catmull-rom""#, "[[0,0],[1e38,1],[2,0]]"),
            curve(r#""kind": "catmull-rom""#, unit),
        ),
    );
    let report = input.with_extension("report.json");
    let o = splajn(&["eval", input.to_str().unwrap(), "--keep-going", "--report", report.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let failed = report_failures(&report);
    let fields = "its shape fields overflow on their own: on a curve of unit size its segments hold";
    assert_eq!(failed.len(), 3, "{failed:?}");
    assert!(failed[0].0 == 0 && failed[0].1.starts_with(&format!("curve 0: {fields} 2.5922393964414747e300")), "{failed:?}");
    assert!(failed[1].0 == 1 && failed[1].1.starts_with(&format!("curve 1: {fields} inf")), "{failed:?}");
    assert!(failed[2].0 == 2 && failed[2].1.contains("(coordinates too large? every evaluator"), "{failed:?}");
    // Without --keep-going, the first stops the run with that message.
    let o = splajn(&["eval", input.to_str().unwrap(), "-q", "-o", input.with_extension("csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(&format!("curve 0: {fields}")), "{}", stderr(&o));
}

/// The probe behind [`a_json_curve_whose_fields_overflow_is_blamed_on_them`]
/// ran on 8 points, which per-point shape values or given knots (one per
/// point) do not fit: it failed for that, and the overflow of a curve of
/// unit size was blamed on its coordinates. It probes as many points as
/// those fields are for now.
#[test]
fn overflowing_per_point_fields_and_fields_beside_knots_are_blamed_on_them() {
    let curve = |fields: &str| format!(r#"{{"samples_per_segment": 2, {fields}, "points": [[0,0],[1,1],[2,0]]}}"#);
    let (_, input) = dir_with(
        "overflowing-per-point",
        "fields.json",
        format!(
            r#"{{"curves": [{}, {}, {}]}}"#,
            curve(r#""kind": "kochanek-bartels", "tension": [0, -1e300, 0]"#),
            curve(r#""kind": "hermite", "knots": [0, 1, 2], "start": {"clamped": [1e308, 0]}"#),
            curve(r#""kind": "kochanek-bartels", "closed": true, "bias": [0, 1e308, 0]"#),
        ),
    );
    let report = input.with_extension("report.json");
    let o = splajn(&["eval", input.to_str().unwrap(), "--keep-going", "--report", report.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let failed = report_failures(&report);
    assert_eq!(failed.len(), 3, "{failed:?}");
    for (k, (curve, error)) in failed.iter().enumerate() {
        assert!(*curve == k as u64 && error.starts_with(&format!("curve {k}: its shape fields overflow on their own")), "{failed:?}");
    }
}

/// `-o` renamed a new file over whatever was there: `-o /dev/null` (as
/// root) replaced the device, a FIFO's reader waited forever, a link was
/// replaced instead of its file, and a private file became world-readable.
#[test]
fn outputs_into_pipes_links_and_private_files_keep_what_is_there() {
    use std::os::unix::fs::{FileTypeExt, PermissionsExt};
    let (d, small) = dir_with("special", "small.json", SMALL);
    let eval_to = |out: &Path| splajn(&["eval", small.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    let want = {
        let o = splajn(&["eval", small.to_str().unwrap(), "-q"]);
        assert!(o.status.success());
        o.stdout
    };
    // A named pipe is written into, and stays a pipe.
    let fifo = d.join("pipe");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path that lives across the call.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read(fifo).unwrap())
    };
    let o = eval_to(&fifo);
    if !o.status.success() {
        // Releases the reader, which would otherwise wait for a writer.
        drop(fs::OpenOptions::new().write(true).open(&fifo));
        panic!("{}", stderr(&o));
    }
    assert_eq!(reader.join().unwrap(), want);
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    // /dev/null is written, not replaced.
    assert!(eval_to(Path::new("/dev/null")).status.success());
    assert!(fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    // A link stays a link, and its file gets the samples.
    let target = d.join("target.csv");
    fs::write(&target, "old\n").unwrap();
    let link = d.join("link.csv");
    std::os::unix::fs::symlink("target.csv", &link).unwrap();
    assert!(eval_to(&link).status.success());
    assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(fs::read(&target).unwrap(), want);
    // A replaced file keeps its permissions.
    let private = d.join("private.csv");
    fs::write(&private, "old\n").unwrap();
    fs::set_permissions(&private, fs::Permissions::from_mode(0o600)).unwrap();
    assert!(eval_to(&private).status.success());
    assert_eq!(fs::metadata(&private).unwrap().permissions().mode() & 0o777, 0o600);
    assert_eq!(fs::read(&private).unwrap(), want);
    // A directory is an error that says so.
    let o = eval_to(&d);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is a directory"), "{}", stderr(&o));
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
}

/// `-o` over the input, or the output and the manifest (or report) at
/// one path, lost one of them with exit 0; a manifest in a missing
/// directory, or a link into one, failed only after the job, saying
/// "nothing was written".
#[test]
fn outputs_that_would_destroy_the_input_or_each_other_are_refused_up_front() {
    let (d, small) = dir_with("collide", "small.json", SMALL);
    let (s, out, m) = (small.to_str().unwrap(), d.join("out.csv"), d.join("m.json"));
    let (out, m) = (out.to_str().unwrap(), m.to_str().unwrap());
    // A link into a directory that does not exist (found only at the end
    // too), and a loop of links.
    let (dangling, looped) = (d.join("dangling.csv"), d.join("loop.csv"));
    std::os::unix::fs::symlink("/nonexistent-dir/x.csv", &dangling).unwrap();
    std::os::unix::fs::symlink("loop.csv", &looped).unwrap();
    let (dangling, looped) = (dangling.to_str().unwrap(), looped.to_str().unwrap());
    for (args, says) in [
        (vec!["-o", dangling], "there is no directory /nonexistent-dir to write it in (it links to /nonexistent-dir/x.csv)"),
        (vec!["-o", out, "--manifest", looped], "too many levels of symbolic links"),
        (vec!["-o", s], "is the input file"),
        (vec!["-o", out, "--manifest", out], "both name"),
        (vec!["-o", m, "--manifest", m], "both name"),
        (vec!["-o", out, "--keep-going", "--report", out], "both name"),
        (vec!["-o", out, "--manifest", "/nonexistent-dir/m.json"], "there is no directory /nonexistent-dir"),
    ] {
        let o = splajn(&[&["eval", s, "-q"][..], &args].concat());
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert_eq!(fs::read_to_string(&small).unwrap(), SMALL);
        assert!(!Path::new(out).exists() && !Path::new(m).exists(), "{args:?} wrote");
    }
}

/// A descriptor open on the input file, as stdout (`>> in.json`, `-o -`,
/// `-o /dev/stdout`) or as `-o /dev/fd/N`, was written into as any
/// descriptor is, so the samples were appended to the input, which `-o`
/// naming the input refuses ("is the input file").
#[test]
fn a_descriptor_open_on_the_input_is_refused_as_the_input() {
    let d = dir("descriptor-input");
    let small = d.join("small.json");
    fs::write(&small, SMALL).unwrap();
    let s = small.to_str().unwrap();
    for args in [vec![], vec!["-o", "-"], vec!["-o", "/dev/stdout"], vec!["-o", "/dev/fd/1"], vec!["-o", "/proc/self/fd/1"], vec!["-o", "/dev/null", "--keep-going", "--report", "/dev/fd/1"]] {
        let appending = fs::OpenOptions::new().append(true).open(&small).unwrap();
        let o = bin().args([&["eval", s, "-q"][..], &args].concat()).stdout(appending).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("is the input file"), "{args:?}: {}", stderr(&o));
        assert_eq!(fs::read_to_string(&small).unwrap(), SMALL, "{args:?} wrote into the input");
    }
    // Stdout into another file, and stdin's input into its own file, still run.
    let out = d.join("out.csv");
    let o = bin().args(["eval", s, "-q"]).stdout(File::create(&out).unwrap()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let appending = fs::OpenOptions::new().append(true).open(&out).unwrap();
    let o = bin().args(["eval", "-", "-q"]).stdin(File::open(&small).unwrap()).stdout(appending).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Points of five components panicked in the CSV header (the default
/// format), with and without --keep-going.
#[test]
fn points_of_five_components_are_an_error_in_every_format() {
    let (_, input) = dir_with("five", "five.json", r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0,0],[1,1]]}, {"kind": "hermite", "samples_per_segment": 2, "points": [[0,1,2,3,4],[1,1,1,1,1]]}]}"#);
    let i = input.to_str().unwrap();
    for format in ["csv", "json", "bin", "ply", "obj", "hair"] {
        let o = splajn(&["eval", i, "--format", format, "-q"]);
        assert_eq!(o.status.code(), Some(1), "{format}: {}", stderr(&o));
        assert!(stderr(&o).contains("curve 1: points must have 2, 3 or 4 components, not 5"), "{format}: {}", stderr(&o));
    }
    for args in [vec![], vec!["--curves", "0:1"]] {
        let o = splajn(&[&["eval", i, "-q", "--keep-going"][..], &args].concat());
        assert_eq!(o.status.code(), Some(if args.is_empty() { 3 } else { 0 }), "{args:?}: {}", stderr(&o));
        let csv = String::from_utf8(o.stdout).unwrap();
        assert!(csv.starts_with("curve,segment,t,u,x,y\n") && csv.lines().count() == 4, "{args:?}: {csv}");
    }
}

/// `--kind`, `--samples` and the other HAIR options were ignored on JSON
/// input with exit 0, `--samples` beside `--arc-length` too, and
/// `--ascii` with a format it does not apply to.
#[test]
fn options_that_would_do_nothing_are_refused() {
    let (d, small) = dir_with("ignored", "small.json", SMALL);
    let s = small.to_str().unwrap();
    let o = splajn(&["eval", s, "--kind", "hermite", "--samples", "3", "--closed"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--kind, --samples, --closed apply to .hair input"), "{}", stderr(&o));
    let o = splajn(&["eval", s, "--ascii", "-o", d.join("x.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--ascii applies to ply output, not csv"), "{}", stderr(&o));
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    for plan in [["--arc-length", "5"], ["--spacing", "0.1"], ["--tolerance", "0.01"]] {
        let o = splajn(&["eval", groom.to_str().unwrap(), plan[0], plan[1], "--samples", "3"]);
        assert_eq!(o.status.code(), Some(2), "{plan:?}");
        assert!(stderr(&o).contains("cannot be used with"), "{plan:?}: {}", stderr(&o));
    }
    // Exact and Catmull–Rom USD curves are the curves themselves: --samples
    // (or a plan) changed nothing, with exit 0.
    for usd in ["exact", "catmull-rom"] {
        for plan in [&["--samples", "3"][..], &["--arc-length", "5"], &["--tolerance", "0.01", "--max-per-segment", "9"]] {
            let o = splajn(&[&["eval", groom.to_str().unwrap(), "--usd", usd, "-o", d.join("u.usda").to_str().unwrap()], plan].concat());
            assert_eq!(o.status.code(), Some(1), "{usd} {plan:?}");
            let given = plan.iter().filter(|p| p.starts_with("--")).copied().collect::<Vec<_>>().join(", ");
            assert!(stderr(&o).contains(&format!("--usd exact and catmull-rom write the strands' curves themselves, which {given} do")), "{usd} {plan:?}: {}", stderr(&o));
        }
        let o = splajn(&["eval", groom.to_str().unwrap(), "--usd", usd, "--curves", "0:2", "-q", "-o", d.join("u.usda").to_str().unwrap()]);
        assert!(o.status.success(), "{usd}: {}", stderr(&o));
    }
    // The same options on the .hair file they apply to still work.
    let o = splajn(&["eval", groom.to_str().unwrap(), "--kind", "hermite", "--samples", "3", "--curves", "0:2", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `--keep-going` stopped the whole run at a curve whose fields were
/// invalid (`samples_per_segment` 0, a negative width) instead of leaving
/// it out.
#[test]
fn keep_going_leaves_out_curves_with_invalid_fields() {
    let d = dir("fields");
    let input = d.join("fields.json");
    fs::write(
        &input,
        r#"{"curves": [
            {"kind": "catmull-rom", "samples_per_segment": 2, "widths": 1, "points": [[0,0],[1,1],[2,0]]},
            {"kind": "catmull-rom", "samples_per_segment": 0, "widths": 1, "points": [[0,0],[1,1]]},
            {"kind": "catmull-rom", "samples_per_segment": 2, "widths": [1, -2], "points": [[0,0],[1,1]]},
            {"kind": "catmull-rom", "samples_per_segment": 1, "widths": [3, 4], "points": [[0,0],[1,1]]}
        ]}"#,
    )
    .unwrap();
    let (i, report) = (input.to_str().unwrap(), d.join("report.json"));
    let o = splajn(&["eval", i, "--widths", "--keep-going", "--report", report.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let csv = String::from_utf8(o.stdout).unwrap();
    let curves: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(curves, ["0", "0", "0", "0", "0", "3", "3"], "{csv}");
    assert!(csv.ends_with("3,0,1,1,1,1,4\n"), "{csv}");
    let failed = report_failures(&report);
    assert_eq!(failed, [(1, "curve 1: samples per segment must be at least 1, not 0".to_string()), (2, "curve 2: point 1: width -2 must be finite, at least 0 and within f32 range".to_string())]);
    // Two left-out curves side by side made the frames' lanes panic.
    let o = splajn(&["eval", i, "--keep-going", "--frames", "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 8);
    // Without it, the first stops the run, as before.
    let o = splajn(&["eval", i, "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("curve 1: samples per segment must be at least 1, not 0"), "{}", stderr(&o));
}

/// `--keep-going` stopped the whole run, writing nothing, at a curve the
/// output format cannot hold though the layout shows it: a tessellated
/// strand of more than 65536 points in `.hair`, a curve of one sample or
/// of 4-D points in usda. Each is left out and reported now, as an
/// invalid curve is, also in a shard's manifest; without it the first
/// still stops the run.
#[test]
fn keep_going_leaves_out_curves_the_format_cannot_hold() {
    let d = dir("unheld");
    let input = d.join("unheld.json");
    fs::write(
        &input,
        r#"{"curves": [
            {"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0,0,0],[1,1,0],[2,0,1]]},
            {"kind": "catmull-rom", "samples_per_segment": 70000, "points": [[0,0,0],[1,1,1]]},
            {"kind": "catmull-rom", "sampling": {"at": [0.5]}, "points": [[0,0,0],[1,1,1]]},
            {"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0,0,0,0],[1,2,3,4],[2,0,1,0]]},
            {"kind": "catmull-rom", "samples_per_segment": 3, "points": [[5,0,0],[6,1,0]]}
        ]}"#,
    )
    .unwrap();
    let (i, report) = (input.to_str().unwrap(), d.join("report.json"));
    let failed = || report_failures(&report);
    let too_long = "curve 1 has 70001 points; a tessellated strand may have at most 65536";
    let hair = d.join("out.hair");
    let o = splajn(&["eval", i, "-o", hair.to_str().unwrap(), "--keep-going", "--report", report.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{too_long} (left out)")), "{}", stderr(&o));
    assert_eq!(failed(), [(1, too_long.to_string())]);
    // Four strands of 9, 1, 5 and 4 points.
    let h = fs::read(&hair).unwrap();
    assert_eq!((u32::from_le_bytes(h[4..8].try_into().unwrap()), u32::from_le_bytes(h[8..12].try_into().unwrap())), (4, 19));
    let usda = d.join("out.usda");
    let o = splajn(&["eval", i, "-o", usda.to_str().unwrap(), "--keep-going", "--report", report.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let (one, four) = ("curve 2 has 1 sample; a USD curve needs at least 2 vertices", "curve 3 is 4-D; USD points are 3-D");
    assert!(stderr(&o).contains(one) && stderr(&o).contains(four), "{}", stderr(&o));
    assert_eq!(failed().iter().map(|f| f.0).collect::<Vec<_>>(), [2, 3]);
    assert!(fs::read_to_string(&usda).unwrap().contains("int[] curveVertexCounts = [9, 70001, 4]"));
    // A shard after them starts where the whole run's output has it.
    let manifest = d.join("manifest.json");
    let o = splajn(&["eval", i, "-o", usda.to_str().unwrap(), "--keep-going", "--curves", "4:1", "--manifest", manifest.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_str(&fs::read_to_string(&manifest).unwrap()).unwrap();
    assert_eq!((m["samples"]["first"].as_u64(), m["samples"]["count"].as_u64()), (Some(9 + 70001), Some(4)));
    // Without it, the first stops the run, as before.
    let o = splajn(&["eval", i, "-o", hair.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(too_long), "{}", stderr(&o));
    let o = splajn(&["eval", i, "-o", usda.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(one), "{}", stderr(&o));
}

/// Curves for the derivatives-in-u tests: `mid` between two good curves
/// with spans other than 1 (given knots, chordal), and a uniform one.
fn overflow_job(mid: &str) -> String {
    format!(
        r#"{{"curves": [
            {{"kind": "hermite", "knots": [0, 0.5, 2, 2.5], "samples_per_segment": 3, "points": [[0, 0], [1, 2], [3, 1], [4, 3]]}},
            {mid},
            {{"kind": "catmull-rom", "parametrization": "chordal", "ends": "reflected", "samples_per_segment": 4, "points": [[5, 0], [6, 1], [8, 0], [9, 2]]}},
            {{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 1], [2, 0]]}}
        ]}}"#
    )
}

/// Knots 10⁻²⁰ apart: second derivatives in u that overflow f32.
const TINY_KNOTS: &str = r#"{"kind": "hermite", "knots": [0, 1e-20, 2e-20, 3e-20], "samples_per_segment": 2, "points": [[0, 0], [1, 2], [3, 1], [4, 3]]}"#;
const TINY_ERROR: &str = "curve 1 segment 0: its second derivative in u overflows f32, divided by the segment's span of 1e-20 in u; space the knots wider";

/// The pass that finds the curves whose derivatives in u overflow runs on
/// the run's own engine: on the GPU (lavapipe in CI) it leaves out the
/// same curve, reported alike, and writes the other curves' rows, as the
/// CPU does.
#[test]
fn keep_going_leaves_out_the_same_overflowing_curves_on_the_gpu() {
    let d = dir("overflow-in-u-gpu");
    let input = d.join("overflow.json");
    fs::write(&input, overflow_job(TINY_KNOTS)).unwrap();
    let run = |backend: &str| {
        let (out, report) = (d.join(format!("{backend}.csv")), d.join(format!("{backend}-report.json")));
        let o = splajn(&["eval", input.to_str().unwrap(), "--backend", backend, "-q", "--derivatives", "2", "--keep-going", "--report", report.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        (o, out, report)
    };
    let (cpu, cpu_out, cpu_report) = run("cpu");
    assert_eq!(cpu.status.code(), Some(3), "{}", stderr(&cpu));
    let (gpu, gpu_out, gpu_report) = run("gpu");
    if gpu.status.code() != Some(3) && stderr(&gpu).contains("adapter") {
        assert!(std::env::var("SPLAJN_REQUIRE_GPU").map_or(true, |v| v != "1"), "GPU required: {}", stderr(&gpu));
        eprintln!("skipping: no GPU adapter");
        return;
    }
    assert_eq!(gpu.status.code(), Some(3), "{}", stderr(&gpu));
    assert!(stderr(&gpu).contains(&format!("overflow.json: {TINY_ERROR} (left out)")), "{}", stderr(&gpu));
    assert_eq!(report_failures(&gpu_report), report_failures(&cpu_report));
    assert_eq!(report_failures(&gpu_report), [(1, TINY_ERROR.to_string())]);
    // The same rows: curve, segment and t alike (the values are the GPU's).
    let keys = |p: &Path| fs::read_to_string(p).unwrap().lines().map(|l| l.splitn(4, ',').take(3).collect::<Vec<_>>().join(",")).collect::<Vec<_>>();
    let (c, g) = (keys(&cpu_out), keys(&gpu_out));
    assert!(c.len() > 10 && !c.iter().any(|k| k.starts_with("1,")), "{c:?}");
    assert_eq!(g, c);
}

/// `--keep-going` stopped the whole run, writing nothing, at a curve whose
/// derivative in u overflows as written (`d/dt` over a span of 10⁻²⁰),
/// though it left out every other kind of bad curve. It is found in a
/// pass of its own and left out now, named on stderr and in the report;
/// the output is byte for byte the run's where that curve is one
/// `--keep-going` already left out (knots that do not increase), and the
/// good curves' CSV rows are a run's without it.
#[test]
fn keep_going_leaves_out_curves_whose_derivatives_in_u_overflow() {
    let d = dir("overflow-in-u");
    let input = d.join("overflow.json");
    fs::write(&input, overflow_job(TINY_KNOTS)).unwrap();
    // The same curve where it is invalid: left out as it always was.
    let invalid = d.join("invalid.json");
    fs::write(&invalid, overflow_job(&TINY_KNOTS.replace("[0, 1e-20, 2e-20, 3e-20]", "[0, 1, 1, 2]"))).unwrap();
    let (i, report) = (input.to_str().unwrap(), d.join("report.json"));
    for (format, precision) in [("csv", "f32"), ("json", "f32"), ("bin", "f32"), ("bin", "f64")] {
        let (out, expected) = (d.join(format!("out-{precision}.{format}")), d.join(format!("expected-{precision}.{format}")));
        let run = |input: &str, out: &Path, report: &Path| splajn(&["eval", input, "--backend", "cpu", "-q", "--derivatives", "2", "--precision", precision, "--keep-going", "--report", report.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let o = run(i, &out, &report);
        if precision == "f64" {
            // f64's second derivative over 10⁻²⁰ squared fits: nothing left out.
            assert_eq!(o.status.code(), Some(0), "{format} {precision}: {}", stderr(&o));
            assert_eq!(report_failures(&report), []);
            continue;
        }
        assert_eq!(o.status.code(), Some(3), "{format}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("overflow.json: {TINY_ERROR} (left out)")), "{format}: {}", stderr(&o));
        assert_eq!(report_failures(&report), [(1, TINY_ERROR.to_string())], "{format}");
        let o = run(invalid.to_str().unwrap(), &expected, &d.join("invalid-report.json"));
        assert_eq!(o.status.code(), Some(3), "{format}: {}", stderr(&o));
        assert_eq!(fs::read(&out).unwrap(), fs::read(&expected).unwrap(), "{format}");
    }
    // The good curves' rows are those of a run without the bad curve (its
    // curve indices one less after it).
    let without = d.join("without.json");
    let job = overflow_job("");
    let job = job.replacen("]},\n            ,", "]},", 1);
    fs::write(&without, &job).unwrap();
    let csv = |input: &Path, extra: &[&str]| {
        let o = splajn(&[&["eval", input.to_str().unwrap(), "--backend", "cpu", "-q", "--derivatives", "2"][..], extra].concat());
        (o.status.code(), String::from_utf8(o.stdout).unwrap())
    };
    let (code, left) = csv(&input, &["--keep-going"]);
    assert_eq!(code, Some(3));
    let (code, alone) = csv(&without, &[]);
    assert_eq!(code, Some(0));
    let renumbered: Vec<String> = alone.lines().map(|l| match l.split_once(',') {
        Some((c, rest)) if c.parse::<usize>().is_ok_and(|c| c >= 1) => format!("{},{rest}", c.parse::<usize>().unwrap() + 1),
        _ => l.to_string(),
    }).collect();
    assert_eq!(left.lines().collect::<Vec<_>>(), renumbered);
    assert!(left.lines().any(|l| l.starts_with("0,")) && left.lines().any(|l| l.starts_with("2,")) && !left.lines().any(|l| l.starts_with("1,")), "{left}");
    // f64's first derivatives over 5·10⁻³²⁴ overflow f64: left out too.
    let f64_knots = TINY_KNOTS.replace("[0, 1e-20, 2e-20, 3e-20]", "[0, 5e-324, 1e-323, 1.5e-323]");
    fs::write(&input, overflow_job(&f64_knots)).unwrap();
    let o = splajn(&["eval", i, "-q", "--derivatives", "--precision", "f64", "--keep-going", "--report", report.to_str().unwrap(), "-o", d.join("f64.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let failed = report_failures(&report);
    assert_eq!(failed.iter().map(|f| f.0).collect::<Vec<_>>(), [1]);
    assert!(failed[0].1.starts_with("curve 1 segment 0: its derivative in u overflows f64"), "{failed:?}");
    // A long curve (600 001 samples, in pieces) is named once.
    fs::write(&input, overflow_job(&TINY_KNOTS.replace("\"samples_per_segment\": 2", "\"samples_per_segment\": 200000"))).unwrap();
    let o = splajn(&["eval", i, "--backend", "cpu", "-q", "--derivatives", "2", "--keep-going", "--report", report.to_str().unwrap(), "-o", d.join("long.bin").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(report_failures(&report), [(1, TINY_ERROR.to_string())]);
    assert_eq!(fs::read(d.join("long.bin")).unwrap(), fs::read(d.join("expected-f32.bin")).unwrap());
    assert_eq!(stderr(&o).matches("(left out)").count(), 1, "{}", stderr(&o));
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
}

/// Without `--keep-going` a derivative in u that overflows still stops
/// the run with the error naming the file, curve and segment, and nothing
/// is written; with derivatives not written, the curve is fine.
#[test]
fn without_keep_going_a_derivative_in_u_that_overflows_stops_the_run() {
    let (d, input) = dir_with("overflow-in-u-stops", "overflow.json", overflow_job(TINY_KNOTS));
    let i = input.to_str().unwrap();
    for format in ["csv", "json", "bin"] {
        let out = d.join(format!("out.{format}"));
        let o = splajn(&["eval", i, "--backend", "cpu", "-q", "--derivatives", "2", "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{format}: {}", stderr(&o));
        assert!(stderr(&o).starts_with("splajn: error: ") && stderr(&o).contains(&format!("overflow.json: {TINY_ERROR}\n")), "{format}: {}", stderr(&o));
        assert!(!stderr(&o).contains("left out"), "{format}: {}", stderr(&o));
        assert!(!out.exists(), "{format}");
    }
    let o = splajn(&["eval", i, "--backend", "cpu", "-q", "-o", d.join("positions.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
}

/// On stdout, which cannot be made atomic, a run whose first chunk fails
/// (a curve found invalid as it is built: an `"at"` value outside its
/// domain) writes nothing, where it wrote the header alone; an input of
/// no curves still gets the header.
#[test]
fn a_stream_that_fails_at_once_leaves_stdout_empty() {
    let (d, input) = dir_with("stdout-at-once", "at.json", r#"{"curves": [{"kind": "catmull-rom", "points": [[0, 0], [1, 0], [2, 0]], "sampling": {"at": [0, 5]}}]}"#);
    for format in ["csv", "json", "bin", "ply"] {
        let o = splajn(&["eval", input.to_str().unwrap(), "--backend", "cpu", "-q", "--format", format]);
        assert_eq!(o.status.code(), Some(1), "{format}: {}", stderr(&o));
        assert!(stderr(&o).contains("at.json: curve 0: sampling parameter 1, u = 5, lies outside the curve's domain [0, 2]"), "{format}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{format}: {:?}", String::from_utf8_lossy(&o.stdout));
    }
    let empty = d.join("empty.json");
    fs::write(&empty, r#"{"curves": []}"#).unwrap();
    let o = splajn(&["eval", empty.to_str().unwrap(), "--backend", "cpu", "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap(), "curve,segment,t,u,x,y\n");
}

/// With `--keep-going`, a shard's manifest places its samples in the
/// whole run's output, whose curves that overflow in u before the shard
/// were left out: each shard starts where the ones before it end, and its
/// samples are the whole run's there.
#[test]
fn shard_manifests_count_the_curves_left_out_for_derivatives_in_u() {
    let (d, input) = dir_with("overflow-in-u-shards", "overflow.json", overflow_job(TINY_KNOTS));
    let i = input.to_str().unwrap();
    let whole = d.join("whole.bin");
    let o = splajn(&["eval", i, "--backend", "cpu", "-q", "--derivatives", "2", "--keep-going", "-o", whole.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let all = splajn(&["eval", i, "--backend", "cpu", "-q", "--derivatives", "2", "--keep-going"]);
    let rows: Vec<String> = String::from_utf8(all.stdout).unwrap().lines().skip(1).map(String::from).collect();
    let mut next = 0;
    for (range, left_out) in [("0:1", 0), ("1:1", 1), ("2:1", 0), ("3:1", 0), ("1:2", 1), ("2:2", 0)] {
        let (out, manifest, report) = (d.join(format!("shard-{range}.csv")), d.join(format!("shard-{range}.json")), d.join(format!("report-{range}.json")));
        let o = splajn(&["eval", i, "--backend", "cpu", "-q", "--derivatives", "2", "--keep-going", "--curves", range, "--manifest", manifest.to_str().unwrap(), "--report", report.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(if left_out > 0 { 3 } else { 0 }), "{range}: {}", stderr(&o));
        // Named in the input's indices, as the whole run names it.
        assert_eq!(report_failures(&report), vec![(1, TINY_ERROR.to_string()); left_out], "{range}");
        let m: serde_json::Value = serde_json::from_str(&fs::read_to_string(&manifest).unwrap()).unwrap();
        let (first, count) = (m["samples"]["first"].as_u64().unwrap() as usize, m["samples"]["count"].as_u64().unwrap() as usize);
        // The shard's rows are the whole run's from its first sample.
        let shard: Vec<String> = fs::read_to_string(&out).unwrap().lines().skip(1).map(String::from).collect();
        assert_eq!(shard.len(), count, "{range}");
        assert_eq!(shard[..], rows[first..first + count], "{range}");
        // The single-curve shards tile the whole output.
        if range.ends_with(":1") {
            assert_eq!(first, next, "{range}");
            next += count;
        }
    }
    assert_eq!(next, rows.len());
}

/// A curve whose `--mesh` has more vertices than its indices reach (5 120
/// 001 026 for a tube of 1024 sides over 5 000 001 samples) stopped a
/// `--keep-going` run: the mesh encoders refused it in their header alone.
/// It is left out now, before the work, in OBJ (a curve's u32 indices) and
/// PLY (int indices).
#[test]
fn keep_going_leaves_out_a_curve_whose_mesh_passes_its_indices() {
    let d = dir("mesh_indices");
    let input = d.join("big.json");
    fs::write(
        &input,
        r#"{"curves": [
            {"kind": "catmull-rom", "samples_per_segment": 4, "points": [[0,0,0],[1,1,0],[2,0,1]]},
            {"kind": "catmull-rom", "samples_per_segment": 5000000, "points": [[0,0,0],[1,1,1]]},
            {"kind": "catmull-rom", "samples_per_segment": 3, "points": [[5,0,0],[6,1,0]]}
        ]}"#,
    )
    .unwrap();
    let i = input.to_str().unwrap();
    for (ext, says) in [("obj", "a curve's u32 vertex indices reach at most 4294967296"), ("ply", "PLY's int vertex indices reach at most 2147483647")] {
        let out = d.join(format!("out.{ext}"));
        let too_big = format!("curve 1 has a mesh of 5120001026 vertices; {says}");
        let o = splajn(&["eval", i, "--mesh", "tube:1024", "--width", "0.1", "-o", out.to_str().unwrap(), "--keep-going", "-q"]);
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
        assert!(stderr(&o).contains(&format!("{too_big} (left out)")), "{}", stderr(&o));
        // The other two tubes: 9 and 4 rings of 1024 and their caps.
        let text = String::from_utf8_lossy(&fs::read(&out).unwrap()).into_owned();
        assert!(text.contains(&format!("{} vertices", 13 * 1024 + 4)) || text.contains(&format!("element vertex {}", 13 * 1024 + 4)), "{}", &text[..200]);
        let o = splajn(&["eval", i, "--mesh", "tube:1024", "--width", "0.1", "-o", out.to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(1));
        assert!(stderr(&o).contains(&too_big), "{}", stderr(&o));
    }
}

/// `-o /dev/stdout` (or `/dev/fd/N`) is the open descriptor, written into
/// as it is: it was taken for the file its link shows and replaced by
/// rename, so three runs appended by a shell's `>>` left the last one
/// alone, and into a pipe it failed ("No such file"; found by review).
#[test]
fn descriptor_paths_are_written_into_as_they_are() {
    let (d, small) = dir_with("descriptors", "small.json", SMALL);
    let want = splajn(&["eval", small.to_str().unwrap(), "-q"]).stdout;
    let sh = |script: &str| {
        let o = Command::new("sh").arg("-c").arg(script).arg(env!("CARGO_BIN_EXE_splajn")).arg(&small).current_dir(&d).env("XDG_RUNTIME_DIR", "/tmp").output().unwrap();
        assert!(o.status.success(), "{script}: {}", stderr(&o));
        o.stdout
    };
    sh(r#"for i in 1 2 3; do "$0" eval "$1" -q -o /dev/stdout >> all.csv; done"#);
    assert_eq!(fs::read(d.join("all.csv")).unwrap(), [&want[..], &want[..], &want[..]].concat());
    assert_eq!(sh(r#""$0" eval "$1" -q -o /dev/stdout | cat"#), want);
    sh(r#"exec 3> three.csv; "$0" eval "$1" -q -o /dev/fd/3; echo end >&3"#);
    assert_eq!(fs::read(d.join("three.csv")).unwrap(), [&want[..], b"end\n"].concat());
    // Shared with another output, or not open: refused, nothing written.
    let o = splajn(&["eval", small.to_str().unwrap(), "-q", "-o", "/dev/stdout", "--manifest", "-"]);
    assert!(stderr(&o).contains("-o and --manifest would share stdout"), "{}", stderr(&o));
    let o = splajn(&["eval", small.to_str().unwrap(), "-q", "-o", "/dev/fd/9"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("/dev/fd/9: descriptor 9 is not open"), "{}", stderr(&o));
}

/// `--keep-going` stopped the whole run at a curve that did not parse (an
/// unknown kind or field, a value of the wrong type; found by review):
/// each is left out in its place, its error placed in the file; what is
/// wrong outside the curves still stops the run.
#[test]
fn keep_going_leaves_out_curves_that_do_not_parse() {
    let d = dir("unparsed");
    let input = d.join("unparsed.json");
    let good = r#"{"kind": "catmull-rom", "samples_per_segment": 1, "points": [[0,0],[1,1]]}"#;
    fs::write(
        &input,
        format!(
            r#"{{"curves": [
  {good},
  {{"kind": "foo", "points": [[0,0],[1,1]], "samples_per_segment": 1}},
  {{"kind": "catmull-rom", "points": [[0,0],[1,1]], "samples_per_segment": 1, "foo": 1}},
  {{"kind": "catmull-rom", "points": [[0,0],[1,1]], "samples_per_segment": -1}},
  {{"kind": "cardinal", "points": [[0,0],[1,1]], "samples_per_segment": 1, "tension": "x"}},
  {good}
]}}"#
        ),
    )
    .unwrap();
    let (i, report) = (input.to_str().unwrap(), d.join("report.json"));
    let o = splajn(&["eval", i, "--keep-going", "--report", report.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let csv = String::from_utf8(o.stdout).unwrap();
    let curves: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(curves, ["0", "0", "5", "5"], "{csv}");
    // The curves left out widen no column: every valid one is 2-D.
    assert!(csv.starts_with("curve,segment,t,u,x,y\n"), "{csv}");
    let failed = report_failures(&report);
    let says = [(1, "kind: unknown variant `foo`", 3, 16), (2, "unknown field `foo`", 4, 0), (3, "samples_per_segment: invalid value: integer `-1`, expected u32", 5, 0), (4, "tension: invalid type: string \"x\", expected a number, or an array of numbers (one per point)", 6, 0)];
    assert_eq!(failed.len(), says.len(), "{failed:?}");
    for ((curve, error), (want, what, line, column)) in failed.iter().zip(says) {
        assert_eq!(*curve, want);
        assert!(error.starts_with(&format!("curve {want}: {what}")), "{error}");
        // The place is the file's, not the curve's text's.
        let at = error.rsplit_once(" at line ").unwrap().1;
        let (l, c): (usize, usize) = at.split_once(" column ").map(|(l, c)| (l.parse().unwrap(), c.parse().unwrap())).unwrap();
        assert_eq!(l, line, "{error}");
        assert!(column == 0 || c == column, "{error}");
    }
    // Without it, the first stops the run, as before; so does an error
    // outside the curves, with it.
    let o = splajn(&["eval", i, "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("curve 1: kind: unknown variant `foo`"), "{}", stderr(&o));
    let beside = d.join("beside.json");
    fs::write(&beside, r#"{"curves": [{"kind": "foo", "points": [[0,0]]}], "x": 1}"#).unwrap();
    let o = splajn(&["eval", beside.to_str().unwrap(), "--keep-going", "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("unknown field `x`, expected `curves`"), "{}", stderr(&o));
}

/// `-o -` wrote a file named `-`, `-` was no input, a byte-order mark
/// made JSON unreadable, and messages said "strand curve 0", printed an
/// overflow in 300 digits, took `--ends a,b,c` as two ends, and left the
/// point of a per-point tension out.
#[test]
fn dashes_boms_and_messages_are_what_users_expect() {
    let (d, small) = dir_with("dash", "small.json", SMALL);
    let want = splajn(&["eval", small.to_str().unwrap(), "-q"]).stdout;
    let o = bin().current_dir(&d).args(["eval", "small.json", "-o", "-", "-q"]).output().unwrap();
    assert_eq!(o.stdout, want);
    assert!(!d.join("-").exists());
    // An empty stdin is said to be one (it was taken for JSON, and the
    // HAIR options' error came instead).
    let o = bin().args(["eval", "-", "--samples", "8", "-q"]).stdin(Stdio::null()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("stdin: nothing to read (stdin is closed or empty)"), "{}", stderr(&o));
    let mut child = bin().args(["eval", "-", "-q"]).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), SMALL.as_bytes()).unwrap();
    assert_eq!(child.wait_with_output().unwrap().stdout, want);
    let o = splajn(&["eval", small.to_str().unwrap(), "--manifest", "-"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("-o and --manifest would share stdout"), "{}", stderr(&o));
    let bom = d.join("bom.json");
    fs::write(&bom, [&b"\xef\xbb\xbf"[..], SMALL.as_bytes()].concat()).unwrap();
    assert_eq!(splajn(&["eval", bom.to_str().unwrap(), "-q"]).stdout, want);

    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let g = groom.to_str().unwrap();
    for (args, says) in [
        (vec![g, "--kind", "kochanek-bartels", "--tension", "1.5"], "groom.hair: the options for its strands: tension 1.5 gives a negative scale"),
        // In the command's words: the flags the options came from.
        (vec![g, "--kind", "hermite", "--tension", "1"], "groom.hair: the options for its strands: --tension does not apply to --kind hermite"),
        (vec![g, "--tolerance", "0.01", "--max-per-segment", "5000"], "groom.hair: the options for its strands: --max-per-segment must be from 1 to 4096, not 5000"),
        (vec![g, "--kind", "kochanek-bartels", "--parametrization", "centripetal"], "groom.hair: the options for its strands: kochanek-bartels has no standard non-uniform form, so --parametrization must be uniform"),
        (vec![g, "--ends", "open,relaxed,bessel"], "invalid value 'open,relaxed,bessel' for '--ends <ENDS>': takes one end, or START,END"),
    ] {
        let o = splajn(&[&["eval"][..], &args].concat());
        // A value no end has is a usage error, before the input is read.
        assert_eq!(o.status.code(), Some(if args[1] == "--ends" { 2 } else { 1 }), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("strand curve"), "{}", stderr(&o));
    }
    for (json, says) in [
        (r#"{"curves": [{"kind": "hermite", "samples_per_segment": 2, "points": [[0, 0], [1e300, 1e300], [2e300, 0]]}]}"#, "curve 0: segment 0 overflows: its geometry holds 6e300"),
        (r#"{"curves": [{"kind": "kochanek-bartels", "samples_per_segment": 2, "tension": [0, 0, 2], "points": [[0, 0], [1, 1], [2, 0]]}]}"#, "curve 0: point 2: tension 2 gives a negative scale"),
    ] {
        let input = d.join("bad.json");
        fs::write(&input, json).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        assert!(stderr(&o).contains(says), "{}", stderr(&o));
    }
}

/// A curve of zero length put its first arc-length samples at the start
/// of its last segment (segment 1, u = 1), not of its first; so did a
/// `spacing` plan after that was mended for `arc_length`.
#[test]
fn a_zero_length_curve_samples_its_start_in_its_first_segment() {
    let d = dir("zero-length");
    let input = d.join("z.json");
    for (plan, rows) in [(r#"{"arc_length": 3}"#, "0,0,0,0,0,0\n0,0,0,0,0,0\n0,1,1,2,0,0\n"), (r#"{"spacing": 0.5}"#, "0,0,0,0,0,0\n0,1,1,2,0,0\n")] {
        fs::write(&input, format!(r#"{{"curves": [{{"kind": "catmull-rom", "sampling": {plan}, "points": [[0, 0], [0, 0], [0, 0]]}}]}}"#)).unwrap();
        for precision in ["f32", "f64"] {
            let o = splajn(&["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "--precision", precision]);
            assert!(o.status.success(), "{}", stderr(&o));
            assert_eq!(String::from_utf8(o.stdout).unwrap(), format!("curve,segment,t,u,x,y\n{rows}"), "{plan} {precision}");
        }
    }
}

/// Coordinates near 10⁻¹⁵⁷ square into f64's subnormals, whose rounding
/// noise no tolerance met: the arc-length search halved every interval
/// 40 times and the command never ended. A spacing far below a curve's
/// length overflowed its sample count to infinity, read as the start
/// alone: two samples and exit 0.
#[test]
fn arc_length_at_extreme_scales_ends_with_samples_or_an_error() {
    let (d, input) = dir_with("arc-scales", "tiny.json", r#"{"curves": [{"kind": "catmull-rom", "sampling": {"arc_length": 5}, "points": [[0, 0], [1e-157, 0], [2e-157, 1e-157]]}]}"#);
    for precision in ["f32", "f64"] {
        let o = splajn(&["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "--precision", precision]);
        assert!(o.status.success(), "{precision}: {}", stderr(&o));
        assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 6, "{precision}: a header and 5 samples");
    }
    let input = d.join("fine.json");
    fs::write(&input, r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 0]]}, {"kind": "catmull-rom", "sampling": {"spacing": 1e-310}, "points": [[0, 0], [1, 0]]}]}"#).unwrap();
    let o = splajn(&["eval", input.to_str().unwrap(), "-q", "--backend", "cpu"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curve 1: a spacing of 1e-310 along a curve of length 1.000e0 gives more than 4294967295 samples"), "{}", stderr(&o));
}

/// A cardinal curve under a non-uniform parametrization with too few
/// points for its ends panicked (its knot spans were taken before the
/// count was checked); it is the count's error, as for a uniform one.
#[test]
fn too_few_points_under_a_parametrization_is_an_error() {
    let d = dir("few");
    for (kind, ends, points, named) in [
        (r#""cardinal", "tension": 0.5"#, "open", "[[0, 0]]", "a cardinal spline"),
        (r#""catmull-rom""#, "open", "[[0, 0], [1, 1], [2, 0]]", "a Catmull–Rom spline"),
        (r#""catmull-rom""#, "reflected", "[[0, 0]]", "a Catmull–Rom spline"),
    ] {
        let input = d.join("few.json");
        fs::write(&input, format!(r#"{{"curves": [{{"kind": {kind}, "ends": "{ends}", "parametrization": "chordal", "samples_per_segment": 2, "points": {points}}}]}}"#)).unwrap();
        let o = splajn(&["eval", input.to_str().unwrap(), "--backend", "cpu"]);
        assert_eq!(o.status.code(), Some(1), "{kind} {ends}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("curve 0: {named} with these ends needs at least")), "{kind} {ends}: {}", stderr(&o));
    }
}

/// Derivatives are written in u, over each segment's span: knots 10⁻²⁰
/// apart made the second derivatives inf in f32 (and 5·10⁻³²⁴ the first
/// in f64), written with exit 0 in csv, json (as invalid JSON) and bin.
/// The stream checks them as converted and names the curve and segment.
#[test]
fn derivatives_in_u_that_overflow_are_an_error_naming_the_segment() {
    let d = dir("derivatives-in-u");
    let input = d.join("knots.json");
    let job = |knots: &str| format!(r#"{{"curves": [{{"kind": "hermite", "knots": {knots}, "samples_per_segment": 2, "points": [[0, 0], [1, 2], [3, 1], [4, 3]]}}]}}"#);
    fs::write(&input, job("[0, 1e-20, 2e-20, 3e-20]")).unwrap();
    for format in ["csv", "json", "bin"] {
        let out = d.join(format!("out.{format}"));
        let o = splajn(&["eval", input.to_str().unwrap(), "--backend", "cpu", "-q", "--derivatives", "2", "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{format}: {}", stderr(&o));
        assert!(stderr(&o).contains("knots.json: curve 0 segment 0: its second derivative in u overflows f32, divided by the segment's span of 1e-20 in u"), "{format}: {}", stderr(&o));
        assert!(!out.exists());
        // First derivatives alone fit f32 there.
        let o = splajn(&["eval", input.to_str().unwrap(), "--backend", "cpu", "-q", "--derivatives", "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{format}: {}", stderr(&o));
    }
    fs::write(&input, job("[0, 5e-324, 1e-323, 1.5e-323]")).unwrap();
    let o = splajn(&["eval", input.to_str().unwrap(), "-q", "--derivatives", "--precision", "f64", "-o", d.join("f64.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curve 0 segment 0: its derivative in u overflows f64"), "{}", stderr(&o));
}

/// A device or a pipe that never ends (`/dev/zero`, `yes`), as the input
/// file or on stdin, was read until memory ran out ("cannot read: out of
/// memory" under a 1 GiB address-space cap, after reading all of it). Its
/// first bytes, which start neither JSON's object nor HAIR's magic, are
/// the error now. A pipe that starts with white space, or with HAIR's
/// magic in pieces, is still read whole.
#[test]
fn endless_input_that_is_not_json_or_hair_is_refused_by_its_start() {
    let (status, err, _) = run_limited(&["eval", "/dev/zero", "-q", "-o", "/dev/null"], GIB);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.starts_with("splajn: error: /dev/zero: expected value at line 1 column 1"), "{err}");
    let mut c = bin();
    c.args(["eval", "-", "-q", "-o", "/dev/null"]).stdin(File::open("/dev/zero").unwrap()).stdout(Stdio::null()).stderr(Stdio::piped());
    set_limit(&mut c, libc::RLIMIT_AS, GIB);
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("splajn: error: stdin: expected value at line 1 column 1"), "{}", stderr(&o));
    let d = dir("endless-input");
    let sh = |script: &str| sh_under_a_gib(&d, script);
    let o = sh(r#"yes | "$0" eval - -q -o /dev/null"#);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("splajn: error: stdin: expected value at line 1 column 1"), "{}", stderr(&o));
    let json = r#"{"curves": [{"points": [[0, 0], [1, 1]], "kind": "catmull-rom", "samples_per_segment": 1}]}"#;
    let o = sh(&format!(r#"(printf '  \n'; sleep 0.2; printf '%s' '{json}') | "$0" eval - -q"#));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 3);
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let whole = splajn(&["eval", groom.to_str().unwrap(), "-q", "--backend", "cpu"]);
    let o = sh(&format!(r#"(printf 'HA'; sleep 0.2; tail -c +3 '{}') | "$0" eval - -q --backend cpu"#, groom.display()));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(o.stdout, whole.stdout);
}

/// A stream that starts as JSON or HAIR and then goes on with something
/// else (`/dev/zero` after a `{` or after a whole `.hair` file) was read
/// to its end, which never came, until memory ran out. JSON is parsed as
/// it arrives and refused where it stops being JSON; HAIR is read no
/// further than its header's sizes and 64 KiB (bytes after the last array
/// are counted up to that many).
#[test]
fn endless_input_after_a_json_or_hair_start_is_refused_where_it_goes_wrong() {
    let d = dir("endless-after-start");
    let sh = |script: &str| sh_under_a_gib(&d, script);
    let o = sh(r#"(printf '{'; cat /dev/zero) | "$0" eval - -q -o /dev/null"#);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("splajn: error: stdin: key must be a string at line 1 column 2"), "{}", stderr(&o));
    let json = r#"{"curves": [{"points": [[0, 0], [1, 1]], "kind": "catmull-rom", "samples_per_segment": 1}]}"#;
    let o = sh(&format!(r#"(printf '%s' '{json}'; cat /dev/zero) | "$0" eval - -q -o /dev/null"#));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("splajn: error: stdin: trailing characters at line 1 column 92"), "{}", stderr(&o));
    // An error inside a character of several bytes: the same message as
    // the whole stream's, not a complaint about a cut character.
    std::fs::write(d.join("e.json"), "{ \u{e9} }").unwrap();
    let o = sh(r#"cat e.json | "$0" eval - -q"#);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("splajn: error: stdin: key must be a string at line 1 column 3"), "{}", stderr(&o));
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let o = sh(&format!(r#"(cat '{}'; cat /dev/zero) | "$0" eval - -q -o /dev/null"#, groom.display()));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("splajn: error: stdin: more than 65536 bytes after the last array (the header says 2000 strands"), "{}", stderr(&o));
}

/// Runs `c` as `nobody` (uid and gid 65534) when the tests run as root.
fn as_nobody(c: &mut Command) {
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(|| {
            if libc::setgid(65534) != 0 || libc::setuid(65534) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// Outputs that could be written but not put in place were found only at
/// the final rename or link, after the whole job: a name of 240 bytes,
/// whose temp file's name passed the 255 a name may have; a directory
/// this user may not write (the new file is made beside the old); another
/// user's file in a sticky directory; a manifest in an unwritable
/// directory. The name works now; the others are refused before the work.
#[test]
fn outputs_that_could_not_be_put_in_place_are_refused_before_the_work() {
    use std::os::unix::fs::PermissionsExt;
    let (d, small) = dir_with("put-in-place", "small.json", SMALL);
    let long = d.join("a".repeat(245) + ".csv");
    for named in [false, true] {
        let mut c = bin();
        c.args(["eval", small.to_str().unwrap(), "-q", "-o", long.to_str().unwrap()]);
        if named {
            c.env("SPLAJN_TEST_NO_O_TMPFILE", "1");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(fs::read_to_string(&long).unwrap().starts_with("curve,segment,t,u"));
        fs::remove_file(&long).unwrap();
    }
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("not root: the other users' cases need a second user");
        return;
    }
    fs::set_permissions(&d, fs::Permissions::from_mode(0o755)).unwrap();
    fs::set_permissions(&small, fs::Permissions::from_mode(0o644)).unwrap();
    let (sticky, closed) = (d.join("sticky"), d.join("closed"));
    for (dir, mode) in [(&sticky, 0o1777), (&closed, 0o755)] {
        fs::create_dir_all(dir).unwrap();
        fs::set_permissions(dir, fs::Permissions::from_mode(mode)).unwrap();
        let old = dir.join("old.csv");
        fs::write(&old, "kept\n").unwrap();
        fs::set_permissions(&old, fs::Permissions::from_mode(0o666)).unwrap();
    }
    let open = d.join("open");
    fs::create_dir_all(&open).unwrap();
    fs::set_permissions(&open, fs::Permissions::from_mode(0o777)).unwrap();
    let cases = [
        (vec!["-o", "sticky/old.csv"], "-o sticky/old.csv: the directory sticky is sticky (as /tmp is) and the file is another user's, so it may not be replaced (nothing was written)"),
        (vec!["-o", "closed/old.csv"], "-o closed/old.csv: Permission denied (os error 13): the directory closed may not be written, and the file is written beside its name and renamed into place; write it elsewhere (nothing was written)"),
        (vec!["-o", "closed/new.csv"], "-o closed/new.csv: Permission denied (os error 13): the directory closed may not be written"),
        (vec!["-o", "open/out.csv", "--manifest", "closed/m.json"], "--manifest closed/m.json: Permission denied (os error 13): the directory closed may not be written"),
    ];
    for (args, message) in cases {
        let mut c = bin();
        c.current_dir(&d).args(["eval", small.to_str().unwrap(), "-q"]).args(&args);
        as_nobody(&mut c);
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!open.join("out.csv").exists());
    }
    for dir in [&sticky, &closed] {
        assert_eq!(fs::read_to_string(dir.join("old.csv")).unwrap(), "kept\n");
        assert!(leftovers(dir).is_empty(), "{:?}", leftovers(dir));
    }
    // Their own file in the sticky directory, nobody may replace.
    let mut c = bin();
    c.current_dir(&d).args(["eval", small.to_str().unwrap(), "-q", "-o", "sticky/mine.csv"]);
    as_nobody(&mut c);
    assert!(c.output().unwrap().status.success());
    let mut c = bin();
    c.current_dir(&d).args(["eval", small.to_str().unwrap(), "-q", "-o", "sticky/mine.csv"]);
    as_nobody(&mut c);
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The room for an output was the free space with the filesystem's
/// reserved blocks (`f_bfree`) whenever the process was root, but a
/// container's root may not fill them (no `CAP_SYS_RESOURCE`; or the mount
/// reserves them for another user): an output bigger than the room to be
/// had ran the whole job, filled the disk and failed (found by review).
/// Needs root and a loop mount; elsewhere it says so and checks nothing.
#[test]
fn the_room_for_an_output_leaves_out_blocks_this_process_may_not_fill() {
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("not root: no loop mount");
        return;
    }
    let d = dir("reserved-blocks");
    let (image, mnt) = (d.join("ext4.img"), d.join("mnt"));
    fs::create_dir_all(&mnt).unwrap();
    File::create(&image).unwrap().set_len(40 << 20).unwrap();
    let run = |cmd: &str, args: &[&str]| Command::new(cmd).args(args).output().is_ok_and(|o| o.status.success());
    // Half the blocks reserved, for nobody alone.
    if !run("mkfs.ext4", &["-q", "-F", "-m", "50", image.to_str().unwrap()]) || !run("mount", &["-o", "loop,resuid=65534,resgid=65534", image.to_str().unwrap(), mnt.to_str().unwrap()]) {
        eprintln!("no mkfs.ext4 or loop mount here: nothing checked");
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(self.0).status();
        }
    }
    let _unmount = Unmount(&mnt);
    // SAFETY: a NUL-terminated path and a buffer of the right type.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    let name = std::ffi::CString::new(mnt.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::statvfs(name.as_ptr(), &mut st) }, 0);
    let (available, free) = (st.f_bavail * st.f_frsize, st.f_bfree * st.f_frsize);
    // A 2-D bin output between the two: 8 bytes a sample.
    let samples = (available + free) / 2 / 8;
    let input = d.join("long.json");
    fs::write(&input, format!(r#"{{"curves": [{{"kind": "hermite", "samples_per_segment": {samples}, "points": [[0, 0], [1, 1]]}}]}}"#)).unwrap();
    let caps = fs::read_to_string("/proc/self/status").unwrap();
    let effective = caps.lines().find_map(|l| l.strip_prefix("CapEff:")).map(|h| u64::from_str_radix(h.trim(), 16).unwrap()).unwrap();
    let o = splajn(&["eval", input.to_str().unwrap(), "-q", "--backend", "cpu", "-o", mnt.join("out.bin").to_str().unwrap()]);
    if effective & (1 << 24) != 0 {
        // With CAP_SYS_RESOURCE the reserve is this process's to fill.
        assert!(o.status.success(), "{}", stderr(&o));
    } else {
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("out.bin: the output needs at least") && stderr(&o).contains("its filesystem's free space leaves room for") && stderr(&o).contains("(nothing was written)"), "{}", stderr(&o));
    }
    assert!(!mnt.join("out.bin").exists() || o.status.success());
}

const REFERENCE_PROBE: &str = "SPLAJN_TEST_REFERENCE_PROBE";

/// The f64 reference samplers checked only the per-curve sample limit and
/// then took their vectors with `Vec::with_capacity`: under a 4 GiB cap
/// 3·10⁹ samples along the length (48 GB of parameters) and 2³⁰ uniform
/// samples per segment (103 GB of positions) aborted the process.
#[test]
fn the_reference_samplers_report_memory_they_cannot_have() {
    let o = {
        let mut c = Command::new(std::env::current_exe().unwrap());
        c.args(["--exact", "reference_samplers_probe", "--nocapture", "--test-threads", "1"]).env(REFERENCE_PROBE, "1");
        set_limit(&mut c, libc::RLIMIT_AS, 4 * GIB);
        c.output().unwrap()
    };
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{:?}: {out}{}", o.status, stderr(&o));
    let results: Vec<&str> = out.lines().filter_map(|l| l.strip_prefix("probe: ")).collect();
    assert_eq!(
        results,
        [
            "the reference samples' parameters needs 48000000000 bytes of memory, which could not be allocated",
            "the reference samples' parameters needs 48000000000 bytes of memory, which could not be allocated",
            "the reference samples' positions needs 103079215136 bytes of memory, which could not be allocated",
        ]
    );
}

/// The other half of the test above; does nothing in a plain run.
#[test]
fn reference_samplers_probe() {
    use splajn::{CardinalEnds, Curve, Plan, Points, Sampling};
    if std::env::var(REFERENCE_PROBE).is_err() {
        return;
    }
    let c = Curve::catmull_rom(&Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0]]).unwrap(), CardinalEnds::Duplicate).unwrap();
    let fine = Plan::arc_length(3_000_000_000).unwrap();
    // On lines of their own: the harness has begun the test's.
    println!("\nprobe: {}", c.params(&fine).unwrap_err());
    println!("probe: {}", c.sample_plan(&fine).unwrap_err());
    println!("probe: {}", c.sample(Sampling::uniform(1 << 30).unwrap()).unwrap_err());
}
