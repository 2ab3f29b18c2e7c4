#!/usr/bin/env python3
"""SciPy's CubicSpline on the workloads of `splajn bench`, for its peer rows.

Usage: scipy_peer.py [--samples N] K [K ...]
Prints JSON: construction time for K points (3-D random walk, natural ends,
best of 5) and evaluation time for N sorted parameters (3-D, f64).
"""
import json
import sys
import time

import numpy as np
from scipy.interpolate import CubicSpline


def best(f, reps=5):
    f()
    out = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t)
    return out


def main(argv):
    samples = 1_000_000
    if argv[:1] == ["--samples"]:
        samples = int(argv[1])
        argv = argv[2:]
    rng = np.random.default_rng(7)
    construction = []
    for k in map(int, argv):
        y = np.cumsum(rng.uniform(-1, 1, size=(k, 3)), axis=0)
        x = np.arange(k, dtype=float)
        construction.append({"points": k, "seconds": best(lambda: CubicSpline(x, y, bc_type="natural"))})
    k = 1001
    y = np.cumsum(rng.uniform(-1, 1, size=(k, 3)), axis=0)
    cs = CubicSpline(np.arange(k, dtype=float), y, bc_type="natural")
    u = np.linspace(0, k - 1, samples)
    evaluation = {"samples": samples, "seconds": best(lambda: cs(u))}
    print(json.dumps({"construction": construction, "evaluation": evaluation}))


if __name__ == "__main__":
    main(sys.argv[1:])
