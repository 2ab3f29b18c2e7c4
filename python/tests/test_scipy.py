"""The global C² spline (kind="hermite") against SciPy's CubicSpline at
x = 0, 1, …, k (the crate's uniform parametrization).

Tolerance: splajn evaluates in f64 relative to each segment's start and
rounds each sample once to f32, within 32 · 2⁻²⁴ of the segment's largest
Bézier control-point coordinate (README, Conventions). Those control points
lie within a few times the curve's extent of its points, so the test allows
TOL = 4 · 32 · 2⁻²⁴ ≈ 7.6e-6 times the curve's scale: the largest
|coordinate| of its points (derivatives: of its points and of SciPy's
derivatives)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import splajn
from conftest import walk

TOL = 4 * 32 * 2.0**-24


@pytest.mark.parametrize("bc", ["natural", "not-a-knot"])
@pytest.mark.parametrize("dim", [2, 3, 4])
@pytest.mark.parametrize("samples", [1, 5, 16])
def test_global_spline_matches_scipy(bc, dim, samples):
    counts = [5, 9, 30, 200]
    points = walk(sum(counts), dim, 7 + dim) * 10.0 + 1000.0
    t = splajn.tessellate(points, counts, "hermite", samples, derivatives=True, start=bc, end=bc)
    at = 0
    for i, c in enumerate(counts):
        p = points[at : at + c]
        at += c
        cs = CubicSpline(np.arange(c), p, bc_type=bc)
        u = np.concatenate([np.arange(c - 1)[:, None] + np.arange(samples)[None, :] / samples]).ravel()
        u = np.append(u, c - 1)
        want, dwant = cs(u), cs(u, 1)
        got = t.positions[t.offsets[i] : t.offsets[i + 1]].astype(np.float64)
        dgot = t.derivatives[t.offsets[i] : t.offsets[i + 1]].astype(np.float64)
        scale = np.abs(p).max()
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=0, atol=TOL * scale, err_msg=f"curve {i}")
        np.testing.assert_allclose(dgot, dwant, rtol=0, atol=TOL * max(scale, np.abs(dwant).max()), err_msg=f"curve {i} derivatives")


def test_periodic_spline_matches_scipy():
    # SciPy's periodic spline passes the first point again: splajn's closed curve.
    p = walk(12, 3, 1)
    t = splajn.tessellate(p, [12], "hermite", 4, closed=True)
    closed = np.vstack([p, p[:1]])
    cs = CubicSpline(np.arange(13), closed, bc_type="periodic")
    u = np.append((np.arange(12)[:, None] + np.arange(4)[None, :] / 4).ravel(), 12)
    np.testing.assert_allclose(t.positions, cs(u), rtol=0, atol=TOL * np.abs(p).max())
