//! `splajn._splajn`: the extension module under the `splajn` Python package
//! (`python/splajn/__init__.py` checks and converts the arguments, then
//! calls these functions).
//!
//! Every evaluation runs with the GIL released, and each chunk of the batch
//! is evaluated into the pipeline's pooled, cache-resident buffers and
//! packed from there straight into its part of the NumPy output array
//! (`Batch::evaluate_packed` on the CPU, `Batch::stream` on the GPU and
//! with frames, widths or derivatives in `u`), so the samples cross memory
//! once; a running call looks for Ctrl-C every few milliseconds.

use std::io::Write as _;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use splajn::batch::{pack, Batch, CurveSource, Engine, FlatCurves, Piece, Spec, Specs, StreamError, StreamOptions, CHUNK_SAMPLES};
use splajn::SplineError;
use splajn::gpu::{adapters, GpuContext, GpuOptions};
use splajn::io::encode;
use splajn::io::hair::HairFile;
use splajn::io::output_file::write_path;
use splajn::io::rows::PointRows;
use splajn::io::spec::{self, CurveSpec, OneOrMany, SpecCurves};
use splajn::io::widths::{Places, PointWidths, Widths};

/// Below this many samples the GPU's fixed costs outweigh what it saves
/// (the command's `AUTO_GPU_MIN_SAMPLES`).
const AUTO_GPU_MIN_SAMPLES: u64 = 1 << 17;
/// Samples per chunk on the GPU (the command's `GPU_CHUNK_SAMPLES`).
const GPU_CHUNK_SAMPLES: usize = 1 << 18;
/// From this many samples a packed call looks for a signal (Ctrl-C) while
/// it runs ([`interruptible`]); a smaller one ends within milliseconds
/// anyway, and spares the thread.
const INTERRUPTIBLE_SAMPLES: usize = 1 << 20;
/// How often a running call looks for a signal.
const SIGNAL_POLL: Duration = Duration::from_millis(20);
/// The largest geometry a segment may hold (`F32_SAFE` of
/// src/table.rs, docs/tolerance.md#overflow-bounds), for the message.
const F32_SAFE: &str = "f32::MAX / 64 (about 5.3e36)";

/// A process's GPU context, created on first use: a device and its
/// pipelines cost far more than a small call.
type Gpu = Mutex<Option<GpuContext>>;
/// The process's GPU context.
static GPU: Gpu = Mutex::new(None);
/// A forked child's GPU context ([`PARENT`]), and the child it is for:
/// the parent's device, without the threads that serve it, and its lock,
/// which a parent's thread may have held at the fork, are not the
/// child's (its calls waited on them forever).
static CHILD_GPU: Mutex<Option<(u32, &'static Gpu)>> = Mutex::new(None);

/// This process's GPU context: [`GPU`], or a forked child's own.
fn gpu_context() -> &'static Gpu {
    let Some(me) = forked_child() else { return &GPU };
    let Ok(gpu) = childs_own(&CHILD_GPU, me, || Ok::<_, std::convert::Infallible>(&*Box::leak(Box::new(Mutex::new(None)))));
    gpu
}

thread_local! {
    /// The process in which this thread's call holds its GPU context (0:
    /// none): a signal handler that the call runs between its chunks, and
    /// that calls again, would wait for it on this thread forever. (A
    /// child that the handler forks holds none.)
    static HOLDS_GPU: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
}

/// Holds [`HOLDS_GPU`] for as long as it lives.
struct HoldingGpu;

impl HoldingGpu {
    fn new() -> Self {
        HOLDS_GPU.set(std::process::id());
        HoldingGpu
    }
}

impl Drop for HoldingGpu {
    fn drop(&mut self) {
        HOLDS_GPU.set(0);
    }
}

/// The process whose calls use rayon's global pool and [`GPU`]: the first
/// to call. A child that `fork` makes after that (multiprocessing's
/// "fork", Linux's default before Python 3.14) inherits the started pool
/// without its threads (a fork keeps only the forking one), where its
/// calls waited forever; it gets a pool of its own ([`CHILD_POOL`]), and
/// a GPU context ([`CHILD_GPU`]).
static PARENT: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
/// A forked child's pool, and the child it was made in (a grandchild
/// inherits it without its threads, too).
static CHILD_POOL: Mutex<Option<(u32, std::sync::Arc<rayon::ThreadPool>)>> = Mutex::new(None);

/// This process's own pool where it is a forked child ([`PARENT`]); None
/// where rayon's global one serves.
fn forked_pool() -> PyResult<Option<std::sync::Arc<rayon::ThreadPool>>> {
    let Some(me) = forked_child() else { return Ok(None) };
    let build = || rayon::ThreadPoolBuilder::new().build().map(std::sync::Arc::new).map_err(|e| PyRuntimeError::new_err(format!("a thread pool for this forked process: {e}")));
    childs_own(&CHILD_POOL, me, build).map(Some)
}

/// This process's id where it is a child forked after the first call
/// ([`PARENT`]); None in that first process.
fn forked_child() -> Option<u32> {
    let me = std::process::id();
    (*PARENT.get_or_init(|| me) != me).then_some(me)
}

/// The forked child `me`'s value in `slot`, made by `make` where the slot
/// holds none or one inherited from the process that forked this one,
/// which is never dropped (its threads or its device are not here).
fn childs_own<T: Clone, E>(slot: &Mutex<Option<(u32, T)>>, me: u32, make: impl FnOnce() -> Result<T, E>) -> Result<T, E> {
    let mut slot = slot.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, v)) = slot.as_ref().filter(|(pid, _)| *pid == me) {
        return Ok(v.clone());
    }
    let v = make()?;
    std::mem::forget(slot.replace((me, v.clone())));
    Ok(v)
}

/// `f` in `pool` (a forked child's, [`forked_pool`]), or where it is
/// None in rayon's global pool.
fn installed<R: Send>(pool: Option<&rayon::ThreadPool>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// `rayon::in_place_scope` in `pool` (see [`installed`]): `op` on this
/// thread, its spawns in the pool.
fn in_place_scope<'scope, R>(pool: Option<&rayon::ThreadPool>, op: impl FnOnce(&rayon::Scope<'scope>) -> R) -> R {
    match pool {
        Some(p) => p.in_place_scope(op),
        None => rayon::in_place_scope(op),
    }
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Where a batch's curves have their points, for its errors.
#[derive(Clone, Copy)]
enum PointsOf<'a> {
    /// A flat `points` array: the curves' point counts, and the ends'
    /// `(offset, wraps)` (`CurveSpec::point_offset`) of the call's spec.
    Flat { counts: &'a [u32], offset: (usize, bool) },
    /// The curves of the contract.
    Contract(&'a [CurveSpec]),
}

/// A batch's error: with the row of the flat `points` array where it names
/// a point of a curve ("curve 1: point 3 …" alone left the caller to add
/// up the counts before it); for a segment that overflows, the limit and
/// the points it runs between; a `MemoryError` for memory that could not
/// be had (an `at` plan's rows).
fn batch_error(e: SplineError, at: PointsOf<'_>) -> PyErr {
    let SplineError::Curve { curve, source } = &e else {
        return match e {
            SplineError::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
            e => value_error(e),
        };
    };
    let curve = *curve;
    if let PointsOf::Flat { counts, .. } = at {
        // The point, and the next of a pair.
        let points = match **source {
            SplineError::NonFinitePoint { point, .. } | SplineError::AtPoint { point, .. } => Some((point, None)),
            SplineError::CoincidentPoints { point, next, .. } | SplineError::ChordOverflow { point, next } => Some((point, Some(next))),
            _ => None,
        };
        if let (Some((point, next)), Some(before)) = (points, counts.get(..curve)) {
            let first = before.iter().map(|&c| c as usize).sum::<usize>();
            return PyValueError::new_err(match next {
                None => format!("{e} (row {} of points)", first + point),
                Some(next) => format!("{e} (rows {} and {} of points)", first + point, first + next),
            });
        }
    }
    match **source {
        SplineError::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
        SplineError::Overflow { segment, .. } => {
            // Segment `segment` runs from point `offset + segment` to the next.
            let (first, n, (offset, wraps)) = match at {
                PointsOf::Flat { counts, offset } => (counts.get(..curve).unwrap_or_default().iter().map(|&c| c as usize).sum::<usize>(), counts.get(curve).map_or(0, |&c| c as usize), offset),
                PointsOf::Contract(curves) => (0, curves.get(curve).map_or(0, |c| c.points.len()), curves.get(curve).map_or((0, false), CurveSpec::point_offset)),
            };
            let limit = format!("{e}: a segment's geometry must stay within {F32_SAFE}");
            if n == 0 {
                return PyValueError::new_err(limit);
            }
            let a = if wraps { (offset + segment) % n } else { (offset + segment).min(n - 1) };
            let b = if wraps { (a + 1) % n } else { (a + 1).min(n - 1) };
            PyValueError::new_err(match at {
                PointsOf::Flat { .. } => format!("{limit}; segment {segment} runs from row {} to row {} of points", first + a, first + b),
                PointsOf::Contract(_) => format!("{limit}; segment {segment} runs from point {a} to point {b}"),
            })
        }
        _ => value_error(e),
    }
}

/// Whether this machine may have a hardware GPU, judged without loading a
/// driver, as the command judges it: a render node or `/dev/nvidia*` on
/// Linux; elsewhere assume it may.
fn may_have_hardware_gpu() -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    let has = |dir: &str, prefix: &str| std::fs::read_dir(dir).is_ok_and(|d| d.flatten().any(|e| e.file_name().to_string_lossy().starts_with(prefix)));
    has("/dev/dri", "renderD") || has("/dev", "nvidia")
}

/// Whether `backend` evaluates `samples` samples on the GPU, creating the
/// shared context when it does. `auto` picks the GPU only for a hardware
/// adapter (or the one `WGPU_ADAPTER_NAME` names) and a large enough job,
/// as `splajn eval --backend auto` does.
/// The adapters' enumeration, the context's creation and the wait for
/// another thread's evaluation (which holds the context) all run without
/// the GIL, so other Python threads go on meanwhile.
fn use_gpu(py: Python<'_>, backend: &str, samples: u64) -> PyResult<bool> {
    let named = std::env::var("WGPU_ADAPTER_NAME").is_ok_and(|n| !n.is_empty());
    let want = match backend {
        "cpu" => return Ok(false),
        "gpu" => true,
        "auto" => {
            if samples < AUTO_GPU_MIN_SAMPLES || (!named && !may_have_hardware_gpu()) {
                return Ok(false);
            }
            named || py.detach(|| adapters().iter().any(|a| a.device_type != wgpu::DeviceType::Cpu))
        }
        other => return Err(PyValueError::new_err(format!("backend {other:?} is not one of \"auto\", \"cpu\", \"gpu\""))),
    };
    if !want {
        return Ok(false);
    }
    if HOLDS_GPU.get() == std::process::id() {
        // A signal handler's call, inside this thread's call on the GPU.
        return if backend == "gpu" { Err(PyRuntimeError::new_err("backend \"gpu\": the GPU is busy with the call that this one interrupts (from a signal handler)")) } else { Ok(false) };
    }
    py.detach(|| {
        let mut gpu = gpu_context().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if gpu.is_none() {
            match GpuContext::new(GpuOptions::default()) {
                Ok(ctx) => *gpu = Some(ctx),
                Err(e) if backend == "gpu" => return Err(format!("backend \"gpu\": {e}")),
                Err(_) => return Ok(false),
            }
        }
        Ok(true)
    })
    .map_err(PyRuntimeError::new_err)
}

/// A new float32 `(rows, cols)` array of zeros, made by NumPy: an
/// allocation it cannot make is its `MemoryError`, not a panic.
fn zeros<'py>(py: Python<'py>, rows: usize, cols: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let a = py.import("numpy")?.call_method1("zeros", ((rows, cols), "float32"))?;
    a.cast_into::<PyArray2<f32>>().map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// A zeroed `Vec` of `n` floats, or a `MemoryError` where it cannot be had.
fn zeroed_vec(n: usize) -> PyResult<Vec<f32>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| PyMemoryError::new_err(format!("{n} floats ({} bytes) could not be allocated", n.saturating_mul(4))))?;
    v.resize(n, 0.0);
    Ok(v)
}

/// A raw output pointer shared by the chunks, which write disjoint sample ranges.
#[derive(Clone, Copy)]
struct Out(*mut f32);
// SAFETY: every piece of a stream covers its own range of samples, so no
// two threads write the same element, and the array outlives the stream.
unsafe impl Send for Out {}
unsafe impl Sync for Out {}

/// `evaluate(stop)` in the thread pool, without the GIL, while this
/// thread runs Python's signal handlers every `SIGNAL_POLL` (taking the GIL
/// briefly): where one raises (Ctrl-C's `KeyboardInterrupt`), `stop`
/// turns true, `evaluate` stops at its next chunk, and that error is the
/// result. (A pool thread, not a new one: the pool's end of the job wakes
/// this thread directly, as a call on this thread would be woken. And which
/// thread is Python's main one, the only one where the handlers run, is
/// not asked: asking runs Python code, where a pending `KeyboardInterrupt`
/// could be raised and lost.)
fn interruptible(py: Python<'_>, pool: Option<&rayon::ThreadPool>, evaluate: impl FnOnce(&(dyn Fn() -> bool + Sync)) -> Result<bool, SplineError> + Send) -> PyResult<Result<(), SplineError>> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let (stop, done) = (AtomicBool::new(false), AtomicBool::new(false));
    let mut result = None;
    let signal = py.detach(|| {
        let me = std::thread::current();
        let mut signal = None;
        in_place_scope(pool, |scope| {
            let (stop, done, result) = (&stop, &done, &mut result);
            scope.spawn(move |_| {
                // Done however the job ends: a panic in it ends the wait
                // below, and the scope then raises it (a flag set after
                // the call alone left the caller polling forever).
                struct Done<'a>(&'a AtomicBool, std::thread::Thread);
                impl Drop for Done<'_> {
                    fn drop(&mut self) {
                        self.0.store(true, Ordering::Release);
                        self.1.unpark();
                    }
                }
                let _done = Done(done, me);
                *result = Some(evaluate(&|| stop.load(Ordering::Relaxed)));
            });
            while !done.load(Ordering::Acquire) {
                std::thread::park_timeout(SIGNAL_POLL);
                if signal.is_none() && !done.load(Ordering::Acquire) {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.store(true, Ordering::Relaxed);
                        signal = Some(e);
                    }
                }
            }
        });
        signal
    });
    match (signal, result) {
        (Some(e), _) => Err(e),
        (None, Some(r)) => Ok(r.map(|_| ())),
        (None, None) => unreachable!("the scope ran the job"),
    }
}

/// Evaluates `batch` into `positions` (and `velocities`, and `frames`: the
/// tangent, normal and binormal of every sample, 9 floats, and `widths`:
/// each sample's width, one float, interpolated as the command's
/// `--widths`), `dim` floats per sample and `layout.samples` samples,
/// with the GIL released: on the CPU by `Batch::evaluate_packed`, on the
/// GPU, with frames, widths or derivatives in `u` by streaming the chunks
/// and packing each into its part of the output. As its sink takes each
/// chunk (a wave of them at a time), a streaming call takes the GIL briefly to run Python's signal handlers
/// (`PyErr_CheckSignals`: on the main thread, the one they run on; nothing
/// elsewhere), and a large packed one has them run beside it
/// ([`interruptible`]), so that Ctrl-C stops it (`KeyboardInterrupt`, the
/// output part written).
/// `at`, where the curves' points are, lets an error name the row.
#[allow(clippy::too_many_arguments)]
fn run(py: Python<'_>, batch: &Batch<'_>, gpu: bool, dim: usize, positions: &mut [f32], velocities: Option<&mut [f32]>, in_u: bool, frames: Option<&mut [f32]>, widths: Option<(&dyn Widths, &mut [f32])>, at: PointsOf<'_>) -> PyResult<()> {
    let total = batch.layout().samples as usize;
    assert!(positions.len() == total * dim && velocities.as_ref().is_none_or(|v| v.len() == total * dim) && frames.as_ref().is_none_or(|f| f.len() == total * 9) && widths.as_ref().is_none_or(|(_, w)| w.len() == total));
    // Derivatives in u need each sample's span: the stream's pieces carry them.
    let in_u = in_u && velocities.is_some();
    let pool = forked_pool()?;
    let pool = pool.as_deref();
    if !gpu && frames.is_none() && !in_u && widths.is_none() {
        // The CPU path packs each chunk from cache into the output.
        if total < INTERRUPTIBLE_SAMPLES {
            return py.detach(|| installed(pool, || batch.evaluate_packed(dim, positions, velocities))).map_err(|e| batch_error(e, at));
        }
        return interruptible(py, pool, |stop| batch.evaluate_packed_unless(dim, positions, velocities, stop))?.map_err(|e| batch_error(e, at));
    }
    let (pos, vel, fr) = (Out(positions.as_mut_ptr()), velocities.map(|v| Out(v.as_mut_ptr())), frames.map(|f| Out(f.as_mut_ptr())));
    let wid = widths.map(|(w, out)| (w, Out(out.as_mut_ptr())));
    let result = py.detach(|| {
        let (mut guard, _holding);
        let engine = if gpu {
            guard = gpu_context().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            _holding = HoldingGpu::new();
            Engine::Gpu(Mutex::new(guard.as_mut().expect("the GPU context was created")))
        } else {
            Engine::Cpu
        };
        let options = StreamOptions { evaluate: true, derivatives: vel.is_some(), second_derivatives: false, frames: fr.is_some(), sections: 1, chunk_samples: if gpu { GPU_CHUNK_SAMPLES } else { CHUNK_SAMPLES }, segments: false, spans: in_u };
        let map = |piece: &Piece<'_>| -> PyResult<()> {
            let first = piece.first_sample as usize;
            let n = piece.positions.len();
            // SAFETY: `at..at + len` is this piece's own range of the output (see `Out`).
            let to = |o: Out, at: usize, len: usize| unsafe { std::slice::from_raw_parts_mut(o.0.add(at), len) };
            pack(piece.positions, to(pos, first * dim, n * dim), dim);
            if let (Some(v), Some(o)) = (piece.velocities, vel) {
                let out = to(o, first * dim, n * dim);
                if in_u && !piece.unit_spans() {
                    // The command's derivatives: each over its segment's span.
                    let mut finite = true;
                    piece.for_each_sample(|c, segment, _, k| {
                        let d = encode::in_u32(v[k], piece.span(c, segment), 1);
                        finite &= d.is_finite();
                        out[k * dim..(k + 1) * dim].copy_from_slice(&d.to_array()[..dim]);
                    });
                    if !finite {
                        // Refused as the command refuses to write it, in its words.
                        encode::check_finite(piece, (true, false), None).map_err(value_error)?;
                        return Err(PyValueError::new_err("a derivative in u is not finite"));
                    }
                } else {
                    pack(v, out, dim);
                }
            }
            if let (Some(f), Some(o)) = (piece.frames, fr) {
                let out = to(o, first * 9, n * 9);
                for (o, f) in out.chunks_exact_mut(9).zip(f) {
                    for (k, v) in [f.tangent, f.normal, f.binormal].into_iter().enumerate() {
                        o[3 * k..3 * k + 3].copy_from_slice(&v.to_array());
                    }
                }
            }
            if let Some((w, o)) = wid {
                let out = to(o, first, n);
                let mut places = Places::default();
                piece.for_each_sample(|c, segment, t, k| out[k] = w.width_in_order(&mut places, c, segment, t));
            }
            Ok(())
        };
        let mut polled = Instant::now();
        let sink = |()| -> PyResult<()> {
            if polled.elapsed() >= SIGNAL_POLL {
                polled = Instant::now();
                Python::attach(|py| py.check_signals())?;
            }
            Ok(())
        };
        installed(pool, || batch.stream(&engine, options, map, sink))
    });
    result.map_err(|e| match e {
        StreamError::Spline(e) => batch_error(e, at),
        StreamError::Gpu(e) => PyRuntimeError::new_err(e.to_string()),
        StreamError::Sink(e) => e,
    })
}

/// The spec shared by every curve of a `tessellate` call, from the JSON
/// contract's fields (`fields`: a JSON object without points), checked
/// against points of `dim` coordinates (a `normal` must have as many).
fn template(base: &CurveSpec, dim: usize) -> PyResult<Spec> {
    let curve = CurveSpec { points: PointRows::from_flat(dim, vec![0.0; dim]), ..base.clone() };
    curve.spec(0).map_err(|e| PyValueError::new_err(format!("the spec: {}", e.to_string().trim_start_matches("curve 0: "))))
}

/// Refuses a spec whose shape options overflow on their own (a tension of
/// -1e300 scales every segment beyond f32) naming them, not the points
/// ("coordinates too large?"): probed on a curve of unit size of `dim`
/// coordinates, as the command probes the options for a .hair file's
/// strands, in its words. A probe that fails otherwise (knots for another
/// number of points) leaves the checks to the curves.
fn probe_options(base: &CurveSpec, dim: usize) -> PyResult<()> {
    let Ok(points) = Spec::probe_points(dim) else { return Ok(()) };
    let curve = CurveSpec { points: PointRows::from_flat(dim, points.as_slice().iter().flat_map(|p| p.to_array()[..dim].to_vec()).collect()), samples_per_segment: Some(1), sampling: None, ..base.clone() };
    let Ok(spec) = curve.spec(0) else { return Ok(()) };
    let Err(SplineError::Overflow { value, .. }) = spec.probe(dim) else { return Ok(()) };
    // The shape parameters with their values, else the other fields that
    // scale the segments.
    let shape = [("tension", &base.tension), ("bias", &base.bias), ("continuity", &base.continuity)];
    let mut given: Vec<String> = shape.iter().filter_map(|(name, v)| match v {
        Some(OneOrMany::One(x)) => Some(format!("{name} {}", splajn::error::num(*x))),
        _ => None,
    }).collect();
    if given.is_empty() {
        let others = [("r0", base.r0.is_some()), ("r1", base.r1.is_some()), ("start", base.start.is_some()), ("end", base.end.is_some()), ("ends", base.ends.is_some())];
        given = others.iter().filter(|(_, on)| *on).map(|(name, _)| format!("{name:?}")).collect();
    }
    Err(PyValueError::new_err(format!("the spec: {} f32 in the segments of a curve of unit size (they hold {value:e})", splajn::error::agreeing(&given, "its fields", "overflow"))))
}

/// The contract's curve of a `tessellate` call, without points.
fn parse_template(kind: &str, samples_per_segment: u32, fields: Option<&str>) -> PyResult<CurveSpec> {
    let mut curve = match fields {
        Some(f) => serde_json::from_str::<serde_json::Value>(f).map_err(|e| PyValueError::new_err(format!("the spec fields: {}", without_place(&e.to_string(), &e))))?,
        None => serde_json::Value::Object(Default::default()),
    };
    let obj = curve.as_object_mut().ok_or_else(|| PyValueError::new_err("the spec fields must be a JSON object"))?;
    obj.insert("points".into(), serde_json::Value::Array(Vec::new()));
    obj.insert("kind".into(), kind.into());
    // A plan in the fields replaces the samples per segment.
    if !obj.contains_key("sampling") {
        obj.insert("samples_per_segment".into(), samples_per_segment.into());
    }
    let curve: CurveSpec = match serde_json::from_value(curve.clone()) {
        Ok(c) => c,
        Err(e) => {
            // Name the field: the first that fails on its own (a plan
            // on its own replaces the base's samples per segment).
            let base: serde_json::Map<String, serde_json::Value> = obj_base(&curve);
            let bad = curve.as_object().into_iter().flatten().find(|(k, v)| {
                let mut one = base.clone();
                if *k == "sampling" {
                    one.remove("samples_per_segment");
                }
                one.insert((*k).clone(), (*v).clone());
                serde_json::from_value::<CurveSpec>(serde_json::Value::Object(one)).is_err()
            });
            return Err(PyValueError::new_err(match bad {
                // The command's wording (a bare "clamped" says it takes a value).
                Some((k, _)) => format!("the spec field {k:?}: {}", spec::explained(&e.to_string(), Some(k))),
                None => format!("the spec: {}", spec::explained(&e.to_string(), None)),
            }));
        }
    };
    Ok(curve)
}

/// One spec per curve, for per-point shape parameters: `per_point` gives
/// each parameter's values for all N points, sliced by `counts`.
fn per_curve_specs(base: &CurveSpec, counts: &[u32], dim: usize, per_point: &[(String, PyReadonlyArray1<'_, f64>)]) -> PyResult<Vec<Spec>> {
    let total: usize = counts.iter().map(|&c| c as usize).sum();
    let mut values = Vec::with_capacity(per_point.len());
    for (name, a) in per_point {
        let v = a.as_slice().map_err(value_error)?;
        if v.len() != total {
            return Err(PyValueError::new_err(format!("{name} has {} values for {total} points (one per point, all curves back to back)", v.len())));
        }
        values.push((name.as_str(), v));
    }
    let mut at = 0;
    let mut specs = Vec::with_capacity(counts.len());
    for (i, &c) in counts.iter().enumerate() {
        let c = c as usize;
        // Only the points' count and width matter to the checks of `spec`.
        let mut curve = CurveSpec { points: PointRows::from_flat(dim, vec![0.0; dim * c]), ..base.clone() };
        for (name, v) in &values {
            let m = Some(OneOrMany::Many(v[at..at + c].to_vec()));
            match *name {
                "tension" => curve.tension = m,
                "bias" => curve.bias = m,
                "continuity" => curve.continuity = m,
                other => return Err(PyValueError::new_err(format!("{other} is not a per-point parameter (tension, bias, continuity)"))),
            }
        }
        specs.push(curve.spec(i).map_err(value_error)?);
        at += c;
    }
    Ok(specs)
}

/// serde_json's `message` of `e` without its " at line L column C": the
/// place in JSON that the wrapper wrote, not the caller.
fn without_place(message: &str, e: &serde_json::Error) -> String {
    let place = format!(" at line {} column {}", e.line(), e.column());
    message.strip_suffix(&place).unwrap_or(message).to_string()
}

/// The points and kind of a template with one sample per segment, without
/// its other fields (each is tried on this base alone).
fn obj_base(curve: &serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
    let mut m = serde_json::Map::new();
    for k in ["points", "kind"] {
        if let Some(v) = curve.get(k) {
            m.insert(k.into(), v.clone());
        }
    }
    m.insert("samples_per_segment".into(), 1.into());
    m
}

/// Sample offsets per curve, then the total (M + 1 entries).
fn offsets<'py>(py: Python<'py>, batch: &Batch<'_>) -> Bound<'py, PyArray1<i64>> {
    let l = batch.layout();
    let v: Vec<i64> = l.curves.iter().map(|c| c.first_sample as i64).chain([l.samples as i64]).collect();
    PyArray1::from_vec(py, v)
}

/// A float32 (S, D) array to write into: `out` after checking it, or a new one.
fn output<'py>(py: Python<'py>, out: Option<Bound<'py, PyAny>>, what: &str, samples: usize, dim: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let Some(out) = out else { return zeros(py, samples, dim) };
    let a = out.cast::<PyArray2<f32>>().map_err(|_| PyValueError::new_err(format!("{what} must be a 2-D float32 NumPy array of shape ({samples}, {dim})")))?;
    if a.shape() != [samples, dim] {
        return Err(PyValueError::new_err(format!("{what} has shape {:?}; this call needs ({samples}, {dim})", a.shape())));
    }
    if !a.is_c_contiguous() {
        return Err(PyValueError::new_err(format!("{what} must be C-contiguous")));
    }
    if !(a.data() as usize).is_multiple_of(std::mem::align_of::<f32>()) {
        return Err(PyValueError::new_err(format!("{what} is misaligned (its data does not start at a multiple of 4 bytes: a view into a byte buffer?); it must be an aligned float32 array, as np.empty makes")));
    }
    Ok(a.clone())
}

/// `body` with `p` the points as a float32 or a float64 array (the two
/// dtypes a call takes), or a ValueError.
macro_rules! by_dtype {
    ($points:expr, $p:ident => $body:expr) => {
        if let Ok($p) = $points.cast::<PyArray2<f32>>() {
            $body
        } else if let Ok($p) = $points.cast::<PyArray2<f64>>() {
            $body
        } else {
            Err(PyValueError::new_err("points must be a 2-D float32 or float64 NumPy array"))
        }
    };
}

/// What `tessellate` returns: the positions, the derivatives or None, the offsets.
type Tessellated<'py> = (Bound<'py, PyArray2<f32>>, Option<Bound<'py, PyArray2<f32>>>, Bound<'py, PyArray1<i64>>);
/// What `frames` returns: the positions, the frames (9 floats a sample), the offsets.
type Framed<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<i64>>);

#[allow(clippy::too_many_arguments)]
fn tessellate_flat<'py, T: splajn::batch::Coordinate + numpy::Element>(
    py: Python<'py>,
    points: &Bound<'py, PyArray2<T>>,
    counts: &[u32],
    specs: Specs<'_>,
    offset: (usize, bool),
    derivatives: bool,
    in_u: bool,
    out: Option<Bound<'py, PyAny>>,
    out_derivatives: Option<Bound<'py, PyAny>>,
    backend: &str,
) -> PyResult<Tessellated<'py>> {
    let at = PointsOf::Flat { counts, offset };
    with_batch(py, points, at, specs, backend, |batch, dim, samples, gpu| {
        let pos = output(py, out, "out", samples, dim)?;
        let vel = if derivatives { Some(output(py, out_derivatives, "out_derivatives", samples, dim)?) } else { None };
        {
            let mut p = pos.try_readwrite().map_err(|_| PyValueError::new_err("out is not writeable (or is borrowed elsewhere)"))?;
            let mut v = vel.as_ref().map(|v| v.try_readwrite().map_err(|_| PyValueError::new_err("out_derivatives is not writeable (or is borrowed elsewhere)"))).transpose()?;
            let ps = p.as_slice_mut().map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
            let vs = v.as_mut().map(|v| v.as_slice_mut().map_err(|e| PyValueError::new_err(format!("out_derivatives: {e}")))).transpose()?;
            run(py, batch, gpu, dim, ps, vs, in_u, None, None, at)?;
        }
        Ok((pos, vel, offsets(py, batch)))
    })
}

/// Calls `f(batch, dim, samples, gpu)` with the batch of `points` (C-contiguous
/// (N, D)), the counts of `at` and `specs`, and whether `backend` puts it on the GPU.
/// The batch is built without the GIL (its lengths, for `spacing` and
/// `tolerance` plans, are most of a call's work).
fn with_batch<'py, T: splajn::batch::Coordinate + numpy::Element, R>(py: Python<'py>, points: &Bound<'py, PyArray2<T>>, at: PointsOf<'_>, specs: Specs<'_>, backend: &str, f: impl FnOnce(&Batch<'_>, usize, usize, bool) -> PyResult<R>) -> PyResult<R> {
    let PointsOf::Flat { counts, .. } = at else { unreachable!("flat points have their counts") };
    let ro: PyReadonlyArray2<'py, T> = points.try_readonly().map_err(value_error)?;
    let flat = ro.as_slice().map_err(|_| PyValueError::new_err("points must be C-contiguous"))?;
    let dim = points.shape()[1];
    let source = FlatCurves::new(flat, dim, counts, specs).map_err(value_error)?;
    let pool = forked_pool()?;
    let batch = py.detach(|| installed(pool.as_deref(), || Batch::new(&source))).map_err(|e| batch_error(e, at))?;
    let samples = batch.layout().samples as usize;
    let gpu = use_gpu(py, backend, samples as u64)?;
    f(&batch, dim, samples, gpu)
}

/// [`tessellate_flat`] with frames instead of derivatives.
fn frames_flat<'py, T: splajn::batch::Coordinate + numpy::Element>(
    py: Python<'py>,
    points: &Bound<'py, PyArray2<T>>,
    counts: &[u32],
    specs: Specs<'_>,
    offset: (usize, bool),
    backend: &str,
) -> PyResult<Framed<'py>> {
    let at = PointsOf::Flat { counts, offset };
    with_batch(py, points, at, specs, backend, |batch, dim, samples, gpu| {
        let (pos, fr) = (zeros(py, samples, dim)?, zeros(py, samples, 9)?);
        {
            let (mut p, mut f) = (pos.readwrite(), fr.readwrite());
            run(py, batch, gpu, dim, p.as_slice_mut().map_err(value_error)?, None, false, Some(f.as_slice_mut().map_err(value_error)?), None, at)?;
        }
        Ok((pos, fr, offsets(py, batch)))
    })
}

/// Low-level `tessellate`: `points` a C-contiguous (N, D) float32 or
/// float64 array, `counts` the points per curve, `fields` the JSON
/// contract's other fields as a JSON object, `per_point` shape parameters
/// with one value per point (N each), `in_u` the derivatives in the
/// curve's `u` instead of `t`. See `splajn.tessellate`.
#[pyfunction]
#[pyo3(signature = (points, counts, kind, samples_per_segment, derivatives, in_u, out, out_derivatives, backend, fields, per_point))]
#[allow(clippy::too_many_arguments)]
fn tessellate<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    counts: Vec<u32>,
    kind: &str,
    samples_per_segment: u32,
    derivatives: bool,
    in_u: bool,
    out: Option<Bound<'py, PyAny>>,
    out_derivatives: Option<Bound<'py, PyAny>>,
    backend: &str,
    fields: Option<&str>,
    per_point: Vec<(String, PyReadonlyArray1<'py, f64>)>,
) -> PyResult<Tessellated<'py>> {
    let (specs, offset) = call_specs(kind, samples_per_segment, fields, &counts, points, &per_point)?;
    let specs = match &specs {
        Ok(one) => Specs::One(one),
        Err(many) => Specs::PerCurve(many),
    };
    by_dtype!(points, p => tessellate_flat(py, p, &counts, specs, offset, derivatives, in_u, out, out_derivatives, backend))
}

/// The specs of a `tessellate` or `frames` call, and the ends' `(offset,
/// wraps)` of its curves (`CurveSpec::point_offset`, for the errors).
#[allow(clippy::type_complexity)]
fn call_specs(kind: &str, samples_per_segment: u32, fields: Option<&str>, counts: &[u32], points: &Bound<'_, PyAny>, per_point: &[(String, PyReadonlyArray1<'_, f64>)]) -> PyResult<(Result<Spec, Vec<Spec>>, (usize, bool))> {
    // The points' width (the wrapper gives a 2-D array; a wrong one is
    // refused by `by_dtype!` after this).
    let dim = points.cast::<numpy::PyUntypedArray>().ok().and_then(|a| a.shape().get(1).copied()).unwrap_or(3);
    let base = parse_template(kind, samples_per_segment, fields)?;
    let specs = if per_point.is_empty() { Ok(template(&base, dim)?) } else { Err(per_curve_specs(&base, counts, dim, per_point)?) };
    probe_options(&base, dim)?;
    Ok((specs, base.point_offset()))
}

/// Low-level `frames`: as `tessellate`, with each sample's
/// rotation-minimising frame (tangent, normal, binormal: 9 floats a
/// sample) instead of derivatives. See `splajn.frames`.
#[pyfunction]
#[pyo3(signature = (points, counts, kind, samples_per_segment, backend, fields, per_point))]
#[allow(clippy::too_many_arguments)]
fn frames<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    counts: Vec<u32>,
    kind: &str,
    samples_per_segment: u32,
    backend: &str,
    fields: Option<&str>,
    per_point: Vec<(String, PyReadonlyArray1<'py, f64>)>,
) -> PyResult<Framed<'py>> {
    let (specs, offset) = call_specs(kind, samples_per_segment, fields, &counts, points, &per_point)?;
    let specs = match &specs {
        Ok(one) => Specs::One(one),
        Err(many) => Specs::PerCurve(many),
    };
    by_dtype!(points, p => frames_flat(py, p, &counts, specs, offset, backend))
}

/// Low-level `evaluate`: the JSON contract as a string (`from_dict`: JSON
/// the wrapper wrote from a dict, whose errors then leave out its line and
/// column); returns, per curve, `(dim, segments, positions, derivatives
/// or None, widths or None)`, derivatives in `u` when `in_u`, and each
/// sample's width (the command's `--widths`) where the curves have
/// `"widths"`.
#[pyfunction]
#[pyo3(signature = (text, derivatives, in_u, backend, from_dict))]
#[allow(clippy::type_complexity)]
fn evaluate<'py>(py: Python<'py>, text: &str, derivatives: bool, in_u: bool, backend: &str, from_dict: bool) -> PyResult<Vec<(usize, usize, Bound<'py, PyArray2<f32>>, Option<Bound<'py, PyArray2<f32>>>, Option<Bound<'py, PyArray1<f32>>>)>> {
    let input = py.detach(|| spec::parse(text)).map_err(|e| {
        let message = e.to_string();
        PyValueError::new_err(if from_dict { without_place(&message, &e.source) } else { message })
    })?;
    let spec_error = |e: spec::SpecError| match e {
        spec::SpecError::Spline(e) => batch_error(e, PointsOf::Contract(&input.curves)),
        e => value_error(e),
    };
    let source = SpecCurves::new(&input.curves).map_err(spec_error)?;
    // Checked as the command checks them: every curve's or none.
    let point_widths = PointWidths::new(&input.curves).map_err(spec_error)?;
    let pool = forked_pool()?;
    let batch = py.detach(|| installed(pool.as_deref(), || Batch::new(&source))).map_err(|e| batch_error(e, PointsOf::Contract(&input.curves)))?;
    let layout = batch.layout();
    let samples = layout.samples as usize;
    let gpu = use_gpu(py, backend, samples as u64)?;
    // Curves of one width (the usual case) are evaluated packed into one
    // array and returned as views of it; mixed widths into vec4s, each
    // curve narrower than 4 a copy of its columns (NumPy's, under the GIL).
    let dims: Vec<usize> = (0..source.len()).map(|i| source.dim(i)).collect();
    let one_dim = dims.first().copied().filter(|&d| dims.iter().all(|&x| x == d));
    let stride = one_dim.unwrap_or(4);
    let mut pos = zeroed_vec(samples * stride)?;
    let mut vel = if derivatives { Some(zeroed_vec(samples * stride)?) } else { None };
    let mut wid = match &point_widths {
        Some(_) => Some(zeroed_vec(samples)?),
        None => None,
    };
    let widths = point_widths.as_ref().map(|w| w as &dyn Widths).zip(wid.as_deref_mut());
    run(py, &batch, gpu, stride, &mut pos, vel.as_deref_mut(), in_u, None, widths, PointsOf::Contract(&input.curves))?;
    let whole = |buf: Vec<f32>| PyArray1::from_vec(py, buf).reshape([samples, stride]).map_err(value_error);
    let (pos, vel) = (whole(pos)?, vel.map(whole).transpose()?);
    let wid = wid.map(|w| PyArray1::from_vec(py, w));
    let cut = |a: &Bound<'py, PyArray2<f32>>, c: &splajn::batch::CurveLayout, dim: usize| -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (first, n) = (c.first_sample as usize, c.samples as usize);
        let rows = pyo3::types::PySlice::new(py, first as isize, (first + n) as isize, 1);
        let columns = pyo3::types::PySlice::new(py, 0, dim as isize, 1);
        let view = a.get_item((rows, columns))?;
        // A view of the whole: sharing its memory, no copy (mixed widths: a copy of its columns).
        let view = if dim == stride { view } else { view.call_method0("copy")? };
        Ok(view.cast_into::<PyArray2<f32>>()?)
    };
    // Each curve's widths: a view of the whole.
    let cut_widths = |a: &Bound<'py, PyArray1<f32>>, c: &splajn::batch::CurveLayout| -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (first, n) = (c.first_sample as usize, c.samples as usize);
        Ok(a.get_item(pyo3::types::PySlice::new(py, first as isize, (first + n) as isize, 1))?.cast_into::<PyArray1<f32>>()?)
    };
    layout
        .curves
        .iter()
        .zip(&dims)
        .map(|(c, &dim)| Ok((dim, c.segments, cut(&pos, c, dim)?, vel.as_ref().map(|v| cut(v, c, dim)).transpose()?, wid.as_ref().map(|w| cut_widths(w, c)).transpose()?)))
        .collect()
}

/// The errno of an I/O error: the system's, or else the one its kind
/// stands for (an error the crate words itself, as the output rules'
/// refusals, has none of its own), looked up by name in Python's `errno`.
fn errno_of(py: Python<'_>, e: &std::io::Error) -> Option<i32> {
    use std::io::ErrorKind as K;
    if let Some(n) = e.raw_os_error() {
        return Some(n);
    }
    let name = match e.kind() {
        K::NotFound => "ENOENT",
        K::PermissionDenied => "EACCES",
        K::AlreadyExists => "EEXIST",
        K::IsADirectory => "EISDIR",
        K::NotADirectory => "ENOTDIR",
        K::ReadOnlyFilesystem => "EROFS",
        K::StorageFull => "ENOSPC",
        K::FileTooLarge => "EFBIG",
        K::BrokenPipe => "EPIPE",
        K::InvalidFilename => "ENAMETOOLONG",
        K::DirectoryNotEmpty => "ENOTEMPTY",
        K::ResourceBusy => "EBUSY",
        K::CrossesDevices => "EXDEV",
        K::Interrupted => "EINTR",
        K::WouldBlock => "EAGAIN",
        K::TimedOut => "ETIMEDOUT",
        K::OutOfMemory => "ENOMEM",
        _ => return None,
    };
    py.import("errno").ok()?.getattr(name).ok()?.extract().ok()
}

/// The Python exception of the I/O error `e` about `path` (the path as
/// the caller gave it, never a temp file's): `OSError(errno, message,
/// path)`, which Python makes the errno's subclass (`FileNotFoundError`,
/// `PermissionError`, `IsADirectoryError` …), `message` without Rust's
/// " (os error N)", which the errno tells.
fn os_error(py: Python<'_>, e: &std::io::Error, message: String, path: &Bound<'_, PyAny>) -> PyErr {
    match errno_of(py, e) {
        Some(n) => PyOSError::new_err((n, message.replace(&format!(" (os error {n})"), ""), path.clone().unbind())),
        None => PyOSError::new_err(format!("{path}: {message}")),
    }
}

/// Bytes read of a stream before a HAIR file is judged by its magic.
const MAGIC_BYTES: u64 = 4;

/// Reads a HAIR file into a dict of NumPy arrays (see `splajn.read_hair`):
/// a regular file straight into its arrays; a device or a pipe (no size to
/// read to) is refused by its first bytes unless they are `HAIR`, as the
/// command's input is (`/dev/zero` was read until memory ran out).
#[pyfunction]
fn read_hair<'py>(py: Python<'py>, path: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    use std::io::Read;
    let p: std::path::PathBuf = path.extract()?;
    let read = py.detach(|| -> std::io::Result<Result<HairFile, splajn::io::hair::HairError>> {
        let mut file = std::fs::File::open(&p)?;
        let meta = file.metadata()?;
        // (A size of 0 may be a file the kernel makes as it is read, /proc's.)
        if meta.is_file() && meta.len() > 0 {
            return Ok(HairFile::read(&mut file, meta.len()));
        }
        let mut bytes = Vec::new();
        (&mut file).take(MAGIC_BYTES).read_to_end(&mut bytes)?;
        if bytes.starts_with(b"HAIR") {
            file.read_to_end(&mut bytes)?;
        }
        Ok(HairFile::parse(&bytes))
    });
    let h = read.map_err(|e| os_error(py, &e, e.to_string(), path))?.map_err(|e| PyValueError::new_err(format!("{}: {e}", p.display())))?;
    let d = PyDict::new(py);
    let vec3 = |v: Vec<[f32; 3]>| -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = v.len();
        PyArray1::from_vec(py, bytemuck::cast_vec::<[f32; 3], f32>(v)).reshape([n, 3]).map_err(value_error)
    };
    d.set_item("strand_points", PyArray1::from_vec(py, h.strand_points))?;
    d.set_item("points", vec3(h.points)?)?;
    d.set_item("thickness", h.thickness.map(|v| PyArray1::from_vec(py, v)))?;
    d.set_item("transparency", h.transparency.map(|v| PyArray1::from_vec(py, v)))?;
    d.set_item("colors", h.colors.map(vec3).transpose()?)?;
    d.set_item("default_segments", h.default_segments)?;
    d.set_item("default_thickness", h.default_thickness)?;
    d.set_item("default_transparency", h.default_transparency)?;
    d.set_item("default_color", h.default_color.to_vec())?;
    d.set_item("info", PyBytes::new(py, &h.info))?;
    Ok(d)
}

/// Writes `path` with `write` by the command's rules for `-o`
/// (`splajn::io::output_file::write_path`, the one implementation: whole
/// or not at all, a link's target, an existing file's mode and owner
/// kept, a read-only file refused, a device or a pipe written into), with
/// the GIL released. An error the writer raised itself as `InvalidInput`
/// (what the format cannot hold) is a `ValueError`; any other an `OSError` of
/// its errno naming `path` as the caller gave it.
fn write_file(py: Python<'_>, path: &Bound<'_, PyAny>, write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()> + Send) -> PyResult<()> {
    let p: std::path::PathBuf = path.extract()?;
    // (An EINVAL of the system's is an OSError like any other.)
    py.detach(|| write_path(&p, write)).map_err(|e| match (e.error.kind(), e.error.raw_os_error()) {
        (std::io::ErrorKind::InvalidInput, None) => PyValueError::new_err(e.error.to_string()),
        _ => os_error(py, &e.error, e.to_string(), path),
    })
}

/// Writes a HAIR file (see `splajn.write_hair`); the arrays are checked by
/// the Python wrapper (contiguous float32, matching lengths, finite).
#[pyfunction]
#[pyo3(signature = (path, strand_points, points, thickness, transparency, colors, default_segments, default_thickness, default_transparency, default_color, info))]
#[allow(clippy::too_many_arguments)]
fn write_hair(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    strand_points: Vec<u32>,
    points: PyReadonlyArray2<'_, f32>,
    thickness: Option<PyReadonlyArray1<'_, f32>>,
    transparency: Option<PyReadonlyArray1<'_, f32>>,
    colors: Option<PyReadonlyArray2<'_, f32>>,
    default_segments: u32,
    default_thickness: f32,
    default_transparency: f32,
    default_color: [f32; 3],
    info: Vec<u8>,
) -> PyResult<()> {
    let vec3 = |a: &PyReadonlyArray2<'_, f32>| -> PyResult<Vec<[f32; 3]>> {
        let s = a.as_slice().map_err(value_error)?;
        Ok(bytemuck::cast_slice::<f32, [f32; 3]>(s).to_vec())
    };
    let mut text = [0u8; 88];
    if info.len() > 88 {
        return Err(PyValueError::new_err(format!("info has {} bytes; a HAIR header holds 88", info.len())));
    }
    text[..info.len()].copy_from_slice(&info);
    let vec1 = |a: &PyReadonlyArray1<'_, f32>| -> PyResult<Vec<f32>> { Ok(a.as_slice().map_err(value_error)?.to_vec()) };
    let h = HairFile {
        strand_points,
        points: vec3(&points)?,
        thickness: thickness.as_ref().map(vec1).transpose()?,
        transparency: transparency.as_ref().map(vec1).transpose()?,
        colors: colors.as_ref().map(vec3).transpose()?,
        default_segments,
        default_thickness,
        default_transparency,
        default_color,
        info: text,
    };
    write_file(py, path, |w| h.write(w))
}

/// Writes a bin file (see `splajn.write_bin`, which checks the arrays and
/// lays out `header`, the magic to the table): then, per curve, its rows
/// `offsets[i]..offsets[i + 1]` of each block in turn (positions, then
/// derivatives or frames), each block a C-contiguous array of one row of
/// bytes per sample. Returns the bytes written and their SHA-256 (hex),
/// computed as they are written.
#[pyfunction]
fn write_bin(py: Python<'_>, path: &Bound<'_, PyAny>, header: &[u8], blocks: Vec<PyReadonlyArray2<'_, u8>>, offsets: Vec<u64>) -> PyResult<(u64, String)> {
    use sha2::Digest;
    let rows: Vec<(&[u8], usize)> = blocks.iter().map(|b| Ok((b.as_slice().map_err(value_error)?, b.shape()[1]))).collect::<PyResult<_>>()?;
    let samples = offsets.last().copied().unwrap_or(0) as usize;
    if rows.iter().any(|(b, width)| b.len() != samples * width) || offsets.windows(2).any(|w| w[0] > w[1]) {
        return Err(PyValueError::new_err("the blocks do not hold the offsets' samples"));
    }
    let mut digest = None;
    write_file(py, path, |w| {
        let mut h = Hashing { inner: w, hasher: sha2::Sha256::new(), bytes: 0 };
        h.write_all(header)?;
        if let [(all, _)] = rows[..] {
            // Positions alone: every curve's back to back, one write.
            h.write_all(all)?;
        } else {
            for c in offsets.windows(2) {
                for (b, width) in &rows {
                    h.write_all(&b[c[0] as usize * width..c[1] as usize * width])?;
                }
            }
        }
        digest = Some((h.bytes, h.hasher.finalize()));
        Ok(())
    })?;
    let (bytes, sum) = digest.expect("written");
    Ok((bytes, sum.iter().map(|b| format!("{b:02x}")).collect()))
}

/// A writer that hashes what it passes on and counts its bytes.
struct Hashing<'a> {
    inner: &'a mut dyn std::io::Write,
    hasher: sha2::Sha256,
    bytes: u64,
}

impl std::io::Write for Hashing<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        use sha2::Digest;
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The adapters wgpu finds, as `(name, device type, backend)`.
#[pyfunction]
fn gpu_adapters() -> Vec<(String, String, String)> {
    adapters().into_iter().map(|a| (a.name, format!("{:?}", a.device_type), format!("{:?}", a.backend))).collect()
}

#[pymodule]
fn _splajn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tessellate, m)?)?;
    m.add_function(wrap_pyfunction!(frames, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(read_hair, m)?)?;
    m.add_function(wrap_pyfunction!(write_hair, m)?)?;
    m.add_function(wrap_pyfunction!(write_bin, m)?)?;
    m.add_function(wrap_pyfunction!(gpu_adapters, m)?)?;
    m.add("AUTO_GPU_MIN_SAMPLES", AUTO_GPU_MIN_SAMPLES)?;
    Ok(())
}
