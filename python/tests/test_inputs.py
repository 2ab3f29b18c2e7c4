"""Bad inputs raise clear Python exceptions; dtypes, layouts, `out=` and
0 curves behave as documented."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import splajn
from conftest import walk


def grid(n=10, dim=3, dtype=np.float64):
    return walk(n, dim, 0).astype(dtype)


def test_nan_names_the_curve_the_point_and_the_row():
    p = grid()
    p[6, 2] = np.nan
    with pytest.raises(ValueError, match=r"curve 1: point 2 has a non-finite coordinate 2: NaN \(row 6 of points\)"):
        splajn.tessellate(p, [4, 6])
    p[6, 2] = np.inf
    with pytest.raises(ValueError, match=r"curve 1: point 2 .*\(row 6 of points\)"):
        splajn.tessellate(p, [4, 6])
    # A pair: both rows, the return of a closed curve to its first included.
    p = grid()
    p[6] = p[5]
    with pytest.raises(ValueError, match=r"curve 1: points 1 and 2 coincide.*\(rows 5 and 6 of points\)"):
        splajn.tessellate(p, [4, 6], "catmull-rom", parametrization="centripetal")
    p = grid()
    p[9] = p[4]
    with pytest.raises(ValueError, match=r"curve 1: points 5 and 0 coincide.*\(rows 9 and 4 of points\)"):
        splajn.tessellate(p, [4, 6], "catmull-rom", parametrization="centripetal", closed=True)


def test_too_few_points():
    with pytest.raises(ValueError, match=r"curve 1: "):
        splajn.tessellate(grid(5), [4, 1])
    # The global spline takes 2 points (not-a-knot at both ends: a line), not 1.
    splajn.tessellate(grid(2), [2], "hermite", start="not-a-knot", end="not-a-knot", periodic=None)
    with pytest.raises(ValueError, match=r"curve 1: a global C² Hermite spline needs at least 2 points, but was given 1"):
        splajn.tessellate(grid(3), [2, 1], "hermite", start="not-a-knot", end="not-a-knot", periodic=None)
    with pytest.raises(ValueError, match=r"curve 0: "):
        splajn.tessellate(grid(3), [0, 3], "kochanek-bartels")


@pytest.mark.parametrize("dim", [1, 5])
def test_wrong_widths(dim):
    with pytest.raises(ValueError, match="2, 3 or 4"):
        splajn.tessellate(np.zeros((8, dim)), [8])
    with pytest.raises(ValueError, match="2-D"):
        splajn.tessellate(np.zeros(8), [8])


@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.float16, np.complex64, object])
def test_unsupported_dtypes_raise_type_error(dtype):
    with pytest.raises(TypeError, match="float32 or float64"):
        splajn.tessellate(np.zeros((8, 3), dtype=dtype), [8])


def test_python_lists_are_converted():
    want = splajn.tessellate(np.array([[0.0, 0], [1, 2], [3, 1]]), [3]).positions
    assert splajn.tessellate([[0, 0], [1, 2], [3, 1]], [3]).positions.tobytes() == want.tobytes()
    assert splajn.tessellate([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]], (3,)).positions.tobytes() == want.tobytes()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_non_contiguous_arrays_are_copied_and_give_the_same_samples(dtype):
    p = grid(20, 3, dtype)
    want = splajn.tessellate(p, [8, 12]).positions
    wide = np.zeros((20, 6), dtype)
    wide[:, ::2] = p
    assert not wide[:, ::2].flags.c_contiguous
    assert splajn.tessellate(wide[:, ::2], [8, 12]).positions.tobytes() == want.tobytes()
    fortran = np.asfortranarray(p)
    assert splajn.tessellate(fortran, [8, 12]).positions.tobytes() == want.tobytes()
    swapped = p.astype(p.dtype.newbyteorder(">"))
    assert splajn.tessellate(swapped, [8, 12]).positions.tobytes() == want.tobytes()
    backwards = p[::-1][::-1]
    assert splajn.tessellate(backwards, [8, 12]).positions.tobytes() == want.tobytes()


def test_counts_must_add_up():
    with pytest.raises(ValueError, match="point counts"):
        splajn.tessellate(grid(10), [4, 5])
    with pytest.raises(ValueError, match="point counts"):
        splajn.tessellate(grid(10), [4, 7])
    with pytest.raises(ValueError, match=r"counts\[1\] is -1"):
        splajn.tessellate(grid(10), [11, -1])
    with pytest.raises(TypeError, match="integers"):
        splajn.tessellate(grid(10), [4.0, 6.0])
    with pytest.raises(ValueError, match="1-D"):
        splajn.tessellate(grid(10), [[4, 6]])
    # A Python integer past int64 makes NumPy an object array: too large,
    # not of the wrong type (it said "must be integers, not object").
    with pytest.raises(ValueError, match=r"counts\[1\] is 1180591620717411303424, beyond 64-bit integers"):
        splajn.tessellate(grid(10), [4, 2**70])
    with pytest.raises(TypeError, match="integers, not object"):
        splajn.tessellate(grid(10), np.array([4, 6], dtype=object))


def test_zero_curves():
    for dim in (2, 3, 4):
        t = splajn.tessellate(np.zeros((0, dim)), [], derivatives=True)
        assert t.positions.shape == (0, dim) and t.positions.dtype == np.float32
        assert t.derivatives.shape == (0, dim)
        assert t.offsets.tolist() == [0] and t.offsets.dtype == np.int64
    assert splajn.evaluate({"curves": []}) == []


def test_offsets_and_sample_counts():
    counts = [2, 5, 3]
    t = splajn.tessellate(grid(10), counts, "catmull-rom", 4)
    # Catmull–Rom with duplicated ends: c points, c - 1 segments, 4(c - 1) + 1 samples.
    assert t.offsets.tolist() == [0, 5, 5 + 17, 5 + 17 + 9]
    assert t.derivatives is None
    pos, der, off = t
    assert pos is t.positions


def test_out_is_filled_in_place():
    p = grid(10)
    want = splajn.tessellate(p, [4, 6], derivatives=True)
    out = np.full(want.positions.shape, np.nan, np.float32)
    dout = np.full(want.positions.shape, np.nan, np.float32)
    got = splajn.tessellate(p, [4, 6], derivatives=True, out=out, out_derivatives=dout)
    assert got.positions is out and got.derivatives is dout
    assert out.tobytes() == want.positions.tobytes() and dout.tobytes() == want.derivatives.tobytes()


def test_bad_out_arrays():
    p = grid(10)
    s = splajn.tessellate(p, [4, 6]).positions.shape
    for bad in [np.zeros((s[0] + 1, 3), np.float32), np.zeros((s[0], 4), np.float32), np.zeros(s, np.float64), np.zeros(s[0] * 3, np.float32)]:
        with pytest.raises(ValueError, match="out"):
            splajn.tessellate(p, [4, 6], out=bad)
    with pytest.raises(ValueError, match="C-contiguous"):
        splajn.tessellate(p, [4, 6], out=np.zeros((s[0], 6), np.float32)[:, ::2])
    ro = np.zeros(s, np.float32)
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="writeable"):
        splajn.tessellate(p, [4, 6], out=ro)


def test_spec_errors():
    p = grid(10)
    with pytest.raises(ValueError, match=r'"tension" does not apply to kind "catmull-rom"'):
        splajn.tessellate(p, [10], "catmull-rom", tension=0.5)
    with pytest.raises(ValueError, match="kind"):
        splajn.tessellate(p, [10], "bezier")
    with pytest.raises(ValueError, match="samples_per_segment"):
        splajn.tessellate(p, [10], samples_per_segment=0)
    with pytest.raises(TypeError, match="unknown spec keyword"):
        splajn.tessellate(p, [10], tensoin=0.5)
    with pytest.raises(ValueError, match="ends"):
        splajn.tessellate(p, [10], ends="sideways")
    with pytest.raises(ValueError, match="tension has 9 values for 10 points"):
        splajn.tessellate(p, [10], "kochanek-bartels", tension=[0.1] * 9)
    with pytest.raises(ValueError, match="curve 0: a cardinal spline takes one"):
        splajn.tessellate(p, [4, 6], "cardinal", tension=[0.1] * 10)
    with pytest.raises(ValueError, match="backend"):
        splajn.tessellate(p, [10], backend="tpu")
    with pytest.raises(ValueError, match="curve 0"):
        splajn.evaluate({"curves": [{"points": [[0, 0], [1, 1]], "kind": "catmull-rom", "samples_per_segment": 2, "bias": 1}]})
    # None in a dict is JSON's null, which the contract refuses (a keyword
    # of tessellate given None is left out).
    with pytest.raises(ValueError, match=r"^curve 0: tension: null is not a number or an array of numbers; leave the field out for its default"):
        splajn.evaluate({"curves": [{"points": [[0, 0], [1, 1]], "kind": "cardinal", "samples_per_segment": 2, "tension": None}]})
    assert splajn.tessellate(p, [10], "cardinal", tension=None, backend="cpu").positions.shape[0] > 0
    with pytest.raises(ValueError):
        splajn.evaluate("{not json")


def test_the_gpu_backend_agrees_with_the_cpu_or_fails_clearly():
    p = walk(4000, 3, 5)
    counts = [40] * 100
    cpu = splajn.tessellate(p, counts, backend="cpu")
    if not splajn.gpu_adapters():
        with pytest.raises(RuntimeError, match="gpu"):
            splajn.tessellate(p, counts, backend="gpu")
        return
    gpu = splajn.tessellate(p, counts, backend="gpu", derivatives=True)
    cpu = splajn.tessellate(p, counts, backend="cpu", derivatives=True)
    assert gpu.offsets.tolist() == cpu.offsets.tolist()
    # The GPU and the CPU path agree within 32 · 2⁻²⁴ of the control points' scale (README).
    scale = np.abs(p).max() * 4
    np.testing.assert_allclose(gpu.positions, cpu.positions, rtol=0, atol=32 * 2.0**-24 * scale)
    # Derivatives: the same bound, on the scale of the derivatives' (3× the control polygon's).
    np.testing.assert_allclose(gpu.derivatives, cpu.derivatives, rtol=0, atol=32 * 2.0**-24 * 3 * scale)


@contextlib.contextmanager
def ticking(period):
    """A thread that notes the time every `period` seconds while the block
    runs; yields the list of its ticks (it needs the GIL for each)."""
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(period)

    th = threading.Thread(target=tick)
    th.start()
    try:
        yield ticks
    finally:
        stop.set()
        th.join()


def test_the_gil_is_released():
    p = walk(200_000, 3, 2).astype(np.float32)
    counts = [100] * 2000
    calls = []
    with ticking(0.0005) as ticks:
        for _ in range(3):
            start = time.perf_counter()
            splajn.tessellate(p, counts, samples_per_segment=64, backend="cpu")
            calls.append((start, time.perf_counter()))
    # The other thread ran throughout each evaluation: a call that held the
    # GIL would leave a gap as long as itself between two ticks (a count of
    # ticks alone passed for one, a tick at each call's boundaries; found by
    # review). Half a call is far above the scheduler's slices.
    for start, end in calls:
        during = [t for t in ticks if start < t < end]
        gaps = np.diff(np.concatenate([[start], during, [end]]))
        assert gaps.max() < 0.5 * (end - start), (gaps.max(), end - start)


def test_counts_that_do_not_add_up_name_both_sums():
    with pytest.raises(ValueError, match="the point counts add up to 9 points, but 10 points were given"):
        splajn.tessellate(grid(10), [4, 5])


def test_non_finite_spec_values_name_the_field():
    p = grid(10)
    with pytest.raises(ValueError, match=r'"tension" is not finite: nan'):
        splajn.tessellate(p, [10], "cardinal", tension=float("nan"))
    with pytest.raises(ValueError, match=r'"end"\["clamped"\]\[1\] is not finite: inf'):
        splajn.tessellate(p, [10], "hermite", end={"clamped": [0.0, np.inf, 0.0]})
    with pytest.raises(ValueError, match=r"tension\[3\] \(point 3 of all the curves' points\) is not finite"):
        splajn.tessellate(p, [10], "kochanek-bartels", tension=[0.0, 0.0, 0.0, np.nan] + [0.0] * 6)
    curve = {"points": [[0, 0], [1, float("nan")], [2, 0]], "kind": "hermite", "samples_per_segment": 2}
    with pytest.raises(ValueError, match=r"curve 1: point 1 has a non-finite coordinate 1: nan"):
        splajn.evaluate({"curves": [dict(curve, points=[[0, 0], [1, 1]]), curve]})
    with pytest.raises(ValueError, match=r'curve 0: "sampling"\["at"\]\[1\] is not finite: nan'):
        splajn.evaluate({"curves": [dict(curve, points=[[0, 0], [1, 1], [2, 0]], sampling={"at": [0.5, float("nan")]})]})


def test_a_bad_sampling_plan_is_named_as_the_sampling():
    p = grid(6)
    with pytest.raises(ValueError, match=r'the spec field "sampling"'):
        splajn.tessellate(p, [6], sampling={"arc_lenght": 9})
    with pytest.raises(ValueError, match=r'the spec field "sampling"'):
        splajn.tessellate(p, [6], ends="open", sampling={"at": "x"})


def test_zero_dimensional_arrays_are_scalars():
    p = grid(10)
    a = splajn.tessellate(p, [10], "cardinal", tension=np.array(0.5))
    b = splajn.tessellate(p, [10], "cardinal", tension=0.5)
    assert a.positions.tobytes() == b.positions.tobytes()


def test_samples_per_segment_beyond_u32_says_the_range():
    with pytest.raises(ValueError, match=r"from 1 to 2\*\*32 - 2"):
        splajn.tessellate(grid(10), [10], samples_per_segment=2**32)


@pytest.mark.parametrize("dim", [2, 3, 4])
def test_the_normal_has_the_points_width(dim):
    p = walk(6, dim, 7)
    normal = [0.0] * dim
    normal[1] = 1.0
    # One spec for every curve, or one per curve (per-point parameters).
    for extra in ({}, {"tension": np.zeros(6)}):
        kind = "kochanek-bartels" if extra else "catmull-rom"
        f = splajn.frames(p, [6], kind, 4, backend="cpu", normal=normal, **extra)
        assert np.isfinite(f.frames).all()
        wrong = normal + [0.0] if dim < 4 else normal[:3]
        with pytest.raises(ValueError, match=rf'"normal" has {len(wrong)} components, but the curve has {dim}'):
            splajn.frames(p, [6], kind, 4, backend="cpu", normal=wrong, **extra)


def test_an_output_too_large_to_allocate_is_a_memory_error():
    # 8 curves of 2**32 - 2 samples a segment: far beyond any memory here,
    # and far below the sample count's own limit (the batch's u64).
    p = np.tile([[0, 0, 0], [1, 1, 1.0]], (8, 1))
    with pytest.raises(MemoryError):
        splajn.tessellate(p, [2] * 8, "catmull-rom", 2**32 - 2, backend="cpu")
    with pytest.raises(MemoryError):
        splajn.frames(p, [2] * 8, "catmull-rom", 2**32 - 2, backend="cpu")
    curve = {"points": [[0, 0], [1, 1]], "kind": "catmull-rom", "samples_per_segment": 2**32 - 2}
    with pytest.raises(MemoryError):
        splajn.evaluate({"curves": [curve] * 8}, backend="cpu")


def test_waiting_for_the_gpu_releases_the_gil():
    """A call that waits for another thread's GPU evaluation (one context
    per process) lets other Python threads run meanwhile."""
    import os

    if not splajn.gpu_adapters():
        assert not os.environ.get("SPLAJN_REQUIRE_GPU"), "SPLAJN_REQUIRE_GPU is set, but wgpu finds no adapter"
        pytest.skip("no GPU adapter")
    p = walk(200_000, 3, 2).astype(np.float32)
    counts = [100] * 2000
    small = walk(10, 3, 1)
    splajn.tessellate(small, [10], backend="gpu")  # the context, made once

    def big():
        splajn.tessellate(p, counts, samples_per_segment=96, backend="gpu")

    with ticking(0.001) as ticks:
        a = threading.Thread(target=big)
        a.start()
        time.sleep(0.3)
        t1 = time.perf_counter()
        splajn.tessellate(small, [10], backend="gpu")
        t2 = time.perf_counter()
        a.join()
    if t2 - t1 < 0.2:
        pytest.skip(f"the big call ended before the small one waited long ({t2 - t1:.3f} s): this GPU is too fast to show the wait")
    during = np.array([t for t in ticks if t1 <= t <= t2])
    gaps = np.diff(np.concatenate([[t1], during, [t2]]))
    # The GIL held over the wait would stop the ticks for all of it.
    assert gaps.max() < 0.1, (gaps.max(), t2 - t1)


def test_arguments_that_would_be_ignored_or_misread_are_refused():
    p = grid()
    # A masked array's mask was ignored.
    with pytest.raises(TypeError, match="masked array"):
        splajn.tessellate(np.ma.masked_array(p, mask=np.zeros_like(p, bool)), [10])
    # True was taken as 1 sample per segment.
    with pytest.raises(TypeError, match="samples_per_segment is True"):
        splajn.tessellate(p, [10], samples_per_segment=True)
    # out_derivatives without derivatives was ignored.
    with pytest.raises(TypeError, match="out_derivatives was given without derivatives"):
        splajn.tessellate(p, [10], out_derivatives=np.zeros((73, 3), np.float32))
    with pytest.raises(ValueError, match='derivatives is \'x\'; it is False, True, "t" or "u"'):
        splajn.tessellate(p, [10], derivatives="x")


def test_misaligned_points_are_copied_not_refused():
    p = grid()
    raw = bytearray(p.nbytes + 1)
    m = np.frombuffer(raw, np.float64, p.size, 1).reshape(p.shape)
    m[...] = p
    assert not m.flags.aligned and m.flags.c_contiguous
    assert splajn.tessellate(m, [10]).positions.tobytes() == splajn.tessellate(p, [10]).positions.tobytes()


def test_evaluate_returns_views_of_one_array_for_one_width():
    spec = {"curves": [{"kind": "catmull-rom", "samples_per_segment": 3, "points": grid(5 + i).tolist()} for i in range(3)]}
    curves = splajn.evaluate(spec, derivatives=True, backend="cpu")
    assert all(c["positions"].base is curves[0]["positions"].base is not None for c in curves)
    t = splajn.tessellate(np.vstack([grid(5 + i) for i in range(3)]), [5, 6, 7], samples_per_segment=3, derivatives=True, backend="cpu")
    assert b"".join(c["positions"].tobytes() for c in curves) == t.positions.tobytes()
    assert b"".join(c["derivatives"].tobytes() for c in curves) == t.derivatives.tobytes()


def test_two_threads_writing_one_hair_file_do_not_share_a_temp_file(tmp_path):
    # Both wrote one `.NAME.splajn-PID.tmp`, and one failed with "No such file".
    path = tmp_path / "race.hair"
    p = grid(30).astype(np.float32)
    errors = []

    def write(k):
        try:
            for _ in range(20):
                splajn.write_hair(path, [10, 20], p + k)
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=write, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    h = splajn.read_hair(path)
    assert any(np.array_equal(h["points"], p + k) for k in range(2))
    assert [f.name for f in tmp_path.iterdir()] == ["race.hair"]


def test_a_bare_end_that_takes_a_value_says_so():
    # serde's "invalid type: unit variant, expected newtype variant" before.
    with pytest.raises(ValueError, match=r'the spec field "start": this option takes a value, as \{"clamped": \[x, y, …\]\}'):
        splajn.tessellate(grid(), [10], "hermite", start="clamped")
    assert splajn.tessellate(grid(), [10], derivatives=1).derivatives is not None


FORK_SCRIPT = r"""
import multiprocessing, sys
import numpy as np
import splajn

points = np.cumsum(np.random.default_rng(1).normal(size=(40_000, 3)), axis=0)
counts = [40] * 1000


def job(call):
    if call == "gpu":
        return splajn.tessellate(points, counts, samples_per_segment=64, backend="gpu").positions.tobytes()
    if call == "evaluate":
        spec = {"curves": [{"points": points[:400].tolist(), "kind": "hermite", "samples_per_segment": 64}] * 200}
        return [c["positions"].tobytes() for c in splajn.evaluate(spec, backend="cpu")]
    if call == "frames":
        return splajn.frames(points, counts, samples_per_segment=64, backend="cpu").frames.tobytes()
    if call == "u":
        return splajn.tessellate(points, counts, "hermite", 64, derivatives="u", parametrization="chordal", backend="cpu").derivatives.tobytes()
    # Large enough for the interruptible path (2**20 samples and more).
    return splajn.tessellate(points, counts, samples_per_segment=64, backend="cpu").positions.tobytes()


calls = ["tessellate", "frames", "u", "evaluate"] + sys.argv[1:]
here = [job(c) for c in calls]  # the parent's thread pool runs
with multiprocessing.get_context("fork").Pool(2) as pool:
    there = pool.map_async(job, calls).get(timeout=60)
assert here == there
print("ok")
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork")
def test_a_forked_child_evaluates_after_the_parent_did():
    """multiprocessing's fork (Linux's default before Python 3.14) after a
    call: the child inherits the parent's thread pool without its threads,
    where its calls waited forever; it evaluates in a pool of its own, the
    same samples. So with the GPU: the parent's device, which the child
    waited on too, is replaced by one of its own."""
    gpu = ["gpu"] if splajn.gpu_adapters() else []
    r = subprocess.run([sys.executable, "-W", "ignore::DeprecationWarning", "-c", FORK_SCRIPT, *gpu], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


HANDLER_SCRIPT = r"""
import json, signal, sys
import numpy as np
import splajn

points = np.cumsum(np.random.default_rng(1).normal(size=(400_000, 3)), axis=0)
small = points[:400]
said = []


def handler(*_):
    # A call inside the running one, on its thread, between its chunks
    # (not inside itself: its own Python code runs the handlers too).
    if busy:
        return
    busy.append(True)
    try:
        splajn.tessellate(small, [4] * 100, backend="gpu")
        said.append("ran")
    except RuntimeError as e:
        said.append(str(e))
    busy.clear()


busy = []
splajn.tessellate(small, [4] * 100, backend="gpu")  # NumPy's API and the GPU, set up
signal.signal(signal.SIGALRM, handler)
signal.setitimer(signal.ITIMER_REAL, 0.02, 0.02)
# Derivatives in u: the GPU's streamed path, whose sink runs the handlers.
t = splajn.tessellate(points, [4] * 100_000, "hermite", 4, derivatives="u", parametrization="chordal", backend="gpu")
signal.setitimer(signal.ITIMER_REAL, 0)
print(json.dumps(sorted(set(said))))
"""


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="setitimer")
def test_a_signal_handlers_gpu_call_inside_a_gpu_call_is_refused_not_a_hang():
    """A handler that the running GPU call runs between its chunks waited
    for the GPU context that call holds, on the same thread, forever."""
    if not splajn.gpu_adapters():
        pytest.skip("no GPU adapter")
    r = subprocess.run([sys.executable, "-c", HANDLER_SCRIPT], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    # (One that runs before or after the GPU's part runs.)
    busy = 'backend "gpu": the GPU is busy with the call that this one interrupts (from a signal handler)'
    said = json.loads(r.stdout)
    assert busy in said and set(said) <= {busy, "ran"}, said


def test_outputs_that_share_memory_are_refused():
    """`out` and `out_derivatives` over one memory (or `out` over the
    points) wrote positions and derivatives into each other: views of one
    NumPy array were refused as borrowed, but arrays NumPy made over one
    buffer (np.frombuffer) were taken, and both held the same values."""
    p = grid(10, dtype=np.float32)
    s = splajn.tessellate(p, [4, 6]).positions.shape
    out = np.zeros(s, np.float32)
    alias = np.frombuffer(out.data, np.float32).reshape(s)
    with pytest.raises(ValueError, match=r"^out and out_derivatives share memory"):
        splajn.tessellate(p, [4, 6], derivatives=True, out=out, out_derivatives=alias)
    with pytest.raises(ValueError, match=r"^out and out_derivatives share memory"):
        splajn.tessellate(p, [4, 6], derivatives=True, out=out, out_derivatives=out)
    buf = np.zeros(s[0] * 3 + p.size, np.float32)
    points = buf[: p.size].reshape(p.shape)
    points[:] = p
    over = np.frombuffer(buf.data, np.float32)[p.size - 3 : p.size - 3 + s[0] * 3].reshape(s)
    with pytest.raises(ValueError, match=r"^out and points share memory"):
        splajn.tessellate(points, [4, 6], out=over)
    with pytest.raises(ValueError, match=r"^out_derivatives and points share memory"):
        splajn.tessellate(points, [4, 6], derivatives=True, out_derivatives=over)
    # Beside each other in one buffer, they are not in each other's way.
    beside = np.frombuffer(buf.data, np.float32)[p.size :].reshape(s)
    got = splajn.tessellate(points, [4, 6], out=beside)
    assert got.positions.tobytes() == splajn.tessellate(p, [4, 6]).positions.tobytes()


FORK_IN_GPU_CALL_SCRIPT = r"""
import os, signal, sys
import numpy as np
import splajn

points = np.cumsum(np.random.default_rng(1).normal(size=(400_000, 3)), axis=0)
small = points[:400]
want = splajn.tessellate(small, [4] * 100, backend="gpu").positions.tobytes()
forked = []


def handler(*_):
    # Run by the GPU call between its chunks: it holds the GPU's lock.
    if forked:
        return
    forked.append(None)  # (before the fork, whose own Python code runs the handlers)
    forked[0] = os.fork()
    if forked[0] == 0:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(60)  # a wait for the parent's lock ends the child
        got = splajn.tessellate(small, [4] * 100, backend="gpu").positions.tobytes()
        os._exit(0 if got == want else 3)


signal.signal(signal.SIGALRM, handler)
signal.setitimer(signal.ITIMER_REAL, 0.02, 0.02)
splajn.tessellate(points, [4] * 100_000, "hermite", 4, derivatives="u", parametrization="chordal", backend="gpu")
signal.setitimer(signal.ITIMER_REAL, 0)
assert forked, "no handler ran"
print(os.waitstatus_to_exitcode(os.waitpid(forked[0], 0)[1]))
"""


@pytest.mark.skipif(not hasattr(os, "fork") or not hasattr(signal, "setitimer"), reason="fork, setitimer")
def test_a_child_forked_during_a_gpu_call_makes_its_own_context():
    """A fork while a call holds the GPU (another thread's, or here the
    call's own signal handler): the child's lock was held for good."""
    if not splajn.gpu_adapters():
        pytest.skip("no GPU adapter")
    r = subprocess.run([sys.executable, "-W", "ignore::DeprecationWarning", "-c", FORK_IN_GPU_CALL_SCRIPT], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and r.stdout.strip() == "0", (r.stdout, r.stderr[-2000:])
