//! The `splajn` command: tessellate curves from JSON or HAIR files, plot
//! them, report the GPU, and benchmark.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(name = "splajn", version, about = "Tessellate interpolating cubic splines on the GPU", long_about = None)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

/// Output formats of `eval`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Csv,
    Json,
    Bin,
    Ply,
    Obj,
    Hair,
    /// USD ASCII `BasisCurves` (see `--usd`).
    Usda,
}

/// What `--format usda` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum UsdArg {
    /// `type = "linear"`: the tessellated samples.
    Linear,
    /// `type = "cubic"`, `basis = "bezier"`: each segment's exact Bézier control points.
    Exact,
    /// `basis = "catmullRom"`, `wrap = "pinned"`: the input points (Catmull–Rom with duplicated ends only).
    CatmullRom,
}

/// Number type of `eval`'s samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// The evaluators' f32 samples.
    F32,
    /// The f64 reference evaluation, on the CPU (csv, json, bin).
    F64,
}

/// Where `eval` evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The GPU on a hardware adapter (or the one WGPU_ADAPTER_NAME names) when the job is large enough, else the CPU.
    Auto,
    /// The GPU (lavapipe counts); fails when there is no adapter.
    Gpu,
    /// The multi-threaded CPU path.
    Cpu,
}

/// Spline kinds for the curves of a HAIR file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KindArg {
    Hermite,
    HermiteLocal,
    Cardinal,
    CatmullRom,
    KochanekBartels,
}

/// Bases of `plot --basis`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BasisArg {
    Hermite,
    Cardinal,
    KochanekBartels,
}

// One value a run: the size of its largest variant costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Tessellate the curves of a JSON (or HAIR) file into samples.
    #[command(after_help = "Examples:\n  splajn eval examples/curves.json -o samples.csv\n  splajn eval examples/groom.hair --kind catmull-rom --samples 8 -o groom-tessellated.hair\n  splajn eval examples/curves.json --format bin --derivatives > samples.bin")]
    Eval(cli::eval::EvalArgs),
    /// Draw curves (control points, curve, samples) or a basis's blending functions.
    #[command(after_help = "Examples:\n  splajn plot examples/curves.json -o curves.svg\n  splajn plot --basis cardinal --tension 0.5 -o cardinal-basis.png")]
    Plot(cli::plot::PlotArgs),
    /// List the GPU adapters, the one chosen and its limits.
    #[command(after_help = "Example:\n  WGPU_ADAPTER_NAME=llvmpipe splajn info")]
    Info,
    /// Measure the evaluation paths against the machine's ceiling and the peers.
    #[command(after_help = "Examples:\n  splajn bench --quick\n  splajn bench --json > bench.json")]
    Bench(cli::bench::BenchArgs),
}

/// The error of a command: printed on stderr, exit code 1. An empty
/// message is [`Failure::broken_pipe`].
#[derive(Debug)]
pub struct Failure(pub String);

/// The exit code of `eval --keep-going` when it left invalid curves out
/// (the output holds every valid one).
const SOME_CURVES_FAILED_EXIT: u8 = 3;

/// The exit code of a broken pipe, as for a process that SIGPIPE ended.
const BROKEN_PIPE_EXIT: u8 = 128 + 13;

impl Failure {
    /// Whoever read stdout has gone (`| head`): exit non-zero, quietly, as
    /// the Unix convention is.
    pub fn broken_pipe() -> Self {
        Failure(String::new())
    }
}

impl<E: std::fmt::Display> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure(e.to_string())
    }
}

/// Starts the worker threads up front: one that cannot start (under an
/// address-space limit, `ulimit -v`, with many threads) is an error here,
/// not a panic in the first parallel loop. Under such a limit glibc's
/// malloc keeps to a few arenas: each reserves 64 MiB of address space
/// per thread that allocates, which the memory check cannot see coming
/// (many threads then aborted on an allocation instead of being refused).
fn start_threads() -> Result<(), Failure> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        if let Some(left) = cli::memory::address_space_left() {
            // SAFETY: a malloc tunable, set before any thread is started.
            unsafe {
                libc::mallopt(libc::M_ARENA_MAX, 4);
            }
            // Refused before any thread starts: one whose signal stack
            // could not be mapped panicked inside std (found in CI).
            let threads = worker_threads() as u64;
            // std's default thread stack, which rayon keeps, unless RUST_MIN_STACK sets another.
            let stack = std::env::var("RUST_MIN_STACK").ok().and_then(|s| s.parse().ok()).unwrap_or(2 << 20);
            let need = cli::memory::thread_reservation(threads, stack);
            if need > left {
                return Err(Failure(format!(
                    "cannot start the worker threads ({threads}): their stacks need {} of address space, {} is left under the address-space limit (ulimit -v); set RAYON_NUM_THREADS lower",
                    cli::memory::size(need),
                    cli::memory::size(left)
                )));
            }
        }
    }
    rayon::ThreadPoolBuilder::new().build_global().map_err(|e| {
        let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "one per core".into());
        // A stack the system cannot map fails here too, with no limit set:
        // RUST_MIN_STACK=99999999999999 was told of ulimit -v alone.
        let stack = std::env::var("RUST_MIN_STACK").map(|s| format!(" or RUST_MIN_STACK (each thread's stack, {s} bytes)")).unwrap_or_default();
        Failure(format!("cannot start the worker threads ({threads}): {e}; set RAYON_NUM_THREADS{stack} lower (under an address-space limit, ulimit -v, the stacks must fit in it)"))
    })
}

/// The number of threads rayon's global pool starts: RAYON_NUM_THREADS
/// when it is a positive number, else one per core.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn worker_threads() -> usize {
    match std::env::var("RAYON_NUM_THREADS").ok().and_then(|s| s.parse::<usize>().ok()) {
        Some(n) if n > 0 => n,
        _ => std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
}

/// `args` with a bare `--derivatives` written as `--derivatives=1` where
/// the next argument is not a number: `splajn eval --derivatives in.json`
/// had clap take the input's name for the flag's optional order ("invalid
/// value 'in.json' for '--derivatives [<ORDER>]'", found by an audit). An
/// order that is a number, valid or not, is left to clap.
fn derivatives_before_a_file(args: impl IntoIterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut args: Vec<std::ffi::OsString> = args.into_iter().collect();
    for i in 0..args.len().saturating_sub(1) {
        if args[i] != "--derivatives" {
            continue;
        }
        let next = args[i + 1].to_string_lossy();
        if !next.starts_with('-') && next.parse::<f64>().is_err() {
            args[i] = "--derivatives=1".into();
        }
    }
    args
}

fn main() -> ExitCode {
    // A file-size limit (`ulimit -f`) makes a write fail with EFBIG, which
    // the output's error path reports and cleans up after, instead of
    // SIGXFSZ ending the process silently with a temp file left.
    #[cfg(unix)]
    // SAFETY: setting a signal to ignored, before any thread starts.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let args = Args::parse_from(derivatives_before_a_file(std::env::args_os()));
    if let Err(Failure(message)) = start_threads() {
        cli::note(format_args!("error: {message}"));
        return ExitCode::FAILURE;
    }
    let result = match args.command {
        Command::Eval(a) => match cli::eval::run(a) {
            // Written, with some curves left out: say so in the exit code.
            Ok(failed) if failed > 0 => return ExitCode::from(SOME_CURVES_FAILED_EXIT),
            other => other.map(|_| ()),
        },
        Command::Plot(a) => cli::plot::run(a),
        Command::Info => cli::info::run(),
        Command::Bench(a) => cli::bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(message)) if message.is_empty() => ExitCode::from(BROKEN_PIPE_EXIT),
        Err(Failure(message)) => {
            cli::note(format_args!("error: {message}"));
            ExitCode::FAILURE
        }
    }
}
