#!/usr/bin/env python3
"""Benchmarks of the Python package, ratios in one run:

1. `splajn.tessellate` on the hair workload (100k strands × 32 points,
   Catmull–Rom, 8 samples per segment, read with `splajn.read_hair` from
   the groom `make_groom` writes) against the Rust library's rate for the
   same job (`cargo run --release --example profile_batch`);
2. against a vectorised NumPy Catmull–Rom tessellation of the same strands;
3. the global spline (kind="hermite", natural ends) against SciPy's
   CubicSpline built and evaluated per strand.

Rates are samples per second, the best of --repeats runs. Run from the
repository root, with the package installed:

    python python/bench.py [--strands 100000] [--points 32] [--repeats 10]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

import splajn

ROOT = pathlib.Path(__file__).resolve().parents[1]


def best(f, repeats):
    t = float("inf")
    r = None
    for _ in range(repeats):
        s = time.perf_counter()
        r = f()
        t = min(t, time.perf_counter() - s)
    return t, r


def cargo_example(name, *args):
    """Runs a release example: the built binary if $CARGO_TARGET_DIR has it and
    SPLAJN_BENCH_NO_BUILD is set, else through cargo (which builds it)."""
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release" / "examples" / name
    if os.environ.get("SPLAJN_BENCH_NO_BUILD") and exe.exists():
        cmd = [str(exe), *args]
    else:
        cmd = ["cargo", "run", "--release", "-q", "--example", name, "--", *args]
    return subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout


def numpy_catmull_rom(points, strands, per_strand, n):
    """Catmull–Rom with duplicated ends for strands of equal length, vectorised:
    every segment's four control points times the basis at t = j/n."""
    p = points.reshape(strands, per_strand, 3).astype(np.float32)
    g = np.concatenate([p[:, :1], p, p[:, -1:]], axis=1)  # phantom ends: the end points again
    t = np.arange(n, dtype=np.float32) / n
    # Catmull–Rom basis (tension 0) at each t: weights of V[i-1], V[i], V[i+1], V[i+2].
    w = 0.5 * np.stack([-t**3 + 2 * t**2 - t, 3 * t**3 - 5 * t**2 + 2, -3 * t**3 + 4 * t**2 + t, t**3 - t**2], axis=1).astype(np.float32)
    segs = per_strand - 1
    out = np.empty((strands, segs * n + 1, 3), np.float32)
    body = out[:, : segs * n].reshape(strands, segs, n, 3)
    body[...] = np.einsum("tk,mskd->mstd", w, np.stack([g[:, k : k + segs] for k in range(4)], axis=2), optimize=True)
    out[:, -1] = p[:, -1]
    return out.reshape(-1, 3)


def numpy_catmull_rom_broadcast(points, strands, per_strand, n):
    """The same as `numpy_catmull_rom` as four broadcast multiply-adds (no
    einsum): the other usual way to write it; the benchmark keeps the faster."""
    p = points.reshape(strands, per_strand, 3).astype(np.float32)
    g = np.concatenate([p[:, :1], p, p[:, -1:]], axis=1)
    t = (np.arange(n, dtype=np.float32) / n)[:, None]
    w = [0.5 * (-t**3 + 2 * t**2 - t), 0.5 * (3 * t**3 - 5 * t**2 + 2), 0.5 * (-3 * t**3 + 4 * t**2 + t), 0.5 * (t**3 - t**2)]
    segs = per_strand - 1
    out = np.empty((strands, segs * n + 1, 3), np.float32)
    body = out[:, : segs * n].reshape(strands, segs, n, 3)
    np.multiply(g[:, 0:segs, None, :], w[0], out=body)
    for k in range(1, 4):
        body += g[:, k : k + segs, None, :] * w[k]
    out[:, -1] = p[:, -1]
    return out.reshape(-1, 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--strands", type=int, default=100_000)
    ap.add_argument("--points", type=int, default=32)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--scipy-strands", type=int, default=2000, help="strands for the SciPy loop (its rate is per sample)")
    a = ap.parse_args()
    n = a.samples
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "groom.hair")
        cargo_example("make_groom", str(a.strands), str(a.points), path)
        h = splajn.read_hair(path)
    pts, counts = h["points"], h["strand_points"]

    # 1. The Rust library on the same job (its own generated groom: the same
    # strands), run before and after the Python timings, best of both: on a
    # shared machine the load changes between runs.
    def rust_rate_now():
        m = re.search(r"hair: (\d+) samples, best ([\d.]+) ms", cargo_example("profile_batch", str(a.repeats)))
        return int(m.group(1)) / (float(m.group(2)) / 1e3)

    rust_rate = rust_rate_now()
    t = splajn.tessellate(pts, counts, "catmull-rom", n, backend="cpu")
    S = int(t.offsets[-1])
    out = np.empty((S, 3), np.float32)
    t_out, _ = best(lambda: splajn.tessellate(pts, counts, "catmull-rom", n, out=out, backend="cpu"), a.repeats)
    t_new, _ = best(lambda: splajn.tessellate(pts, counts, "catmull-rom", n, backend="cpu"), a.repeats)
    rust_rate = max(rust_rate, rust_rate_now())
    t_out = min(t_out, best(lambda: splajn.tessellate(pts, counts, "catmull-rom", n, out=out, backend="cpu"), a.repeats)[0])
    py_rate, py_new_rate = S / t_out, S / t_new

    # 2. NumPy, vectorised (checked against splajn first).
    ref = numpy_catmull_rom(pts, len(counts), a.points, n)
    err = np.abs(ref - t.positions).max()
    assert err < 1e-4 * max(1.0, np.abs(pts).max()), f"the NumPy reference differs by {err}"
    ref2 = numpy_catmull_rom_broadcast(pts, len(counts), a.points, n)
    assert np.abs(ref2 - t.positions).max() < 1e-4 * max(1.0, np.abs(pts).max())
    t_np = min(
        best(lambda: numpy_catmull_rom(pts, len(counts), a.points, n), max(2, a.repeats // 3))[0],
        best(lambda: numpy_catmull_rom_broadcast(pts, len(counts), a.points, n), max(2, a.repeats // 3))[0],
    )
    np_rate = S / t_np

    # 3. The global spline: splajn on every strand, SciPy per strand on a subset.
    from scipy.interpolate import CubicSpline

    t_g, g = best(lambda: splajn.tessellate(pts, counts, "hermite", n, backend="cpu"), a.repeats)
    g_rate = int(g.offsets[-1]) / t_g
    k = min(a.scipy_strands, len(counts))
    u = np.append((np.arange(a.points - 1)[:, None] + np.arange(n)[None, :] / n).ravel(), a.points - 1)
    x = np.arange(a.points)
    sub = pts[: k * a.points].reshape(k, a.points, 3).astype(np.float64)

    def scipy_loop():
        return [CubicSpline(x, s, bc_type="natural")(u) for s in sub]

    t_sp, sp = best(scipy_loop, 2)
    sp_rate = k * len(u) / t_sp
    np.testing.assert_allclose(np.concatenate(sp), g.positions[: k * len(u)], atol=1e-4 * max(1.0, np.abs(pts).max()))

    threads = os.cpu_count()
    print(f"machine: {threads} CPUs; hair workload {len(counts)} strands × {a.points} points, {n} samples/segment: {S} samples")
    print(f"Rust library (profile_batch, Batch::evaluate into a reused buffer): {rust_rate / 1e9:.3f} G samples/s")
    print(f"splajn.tessellate(out=preallocated):                               {py_rate / 1e9:.3f} G samples/s  ratio to Rust {py_rate / rust_rate:.2f} (target >= 0.8)")
    print(f"splajn.tessellate (new output array):                              {py_new_rate / 1e9:.3f} G samples/s  ratio to Rust {py_new_rate / rust_rate:.2f}")
    print(f"NumPy vectorised Catmull-Rom (faster of einsum, broadcast):       {np_rate / 1e9:.3f} G samples/s  splajn is {py_new_rate / np_rate:.1f}x (target >= 30x)")
    print(f"splajn.tessellate, kind hermite (global, natural):                 {g_rate / 1e9:.3f} G samples/s")
    print(f"SciPy CubicSpline per strand ({k} strands):                        {sp_rate / 1e9:.4f} G samples/s  splajn is {g_rate / sp_rate:.0f}x (target >= 100x)")


if __name__ == "__main__":
    sys.exit(main())
