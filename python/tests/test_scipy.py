"""The global C² spline (kind="hermite") against SciPy's CubicSpline at
x = 0, 1, …, k (the crate's uniform parametrization).

Tolerance: splajn evaluates in f64 relative to each segment's start and
rounds each sample once to f32, within 32 · 2⁻²⁴ of the segment's largest
Bézier control-point coordinate (README, Conventions). The test takes that
bound as it is, TOL = 32 · 2⁻²⁴, times the largest coordinate of the
curve's Bézier control points, made from SciPy's spline (derivatives: of
its derivative's control points, which the derivatives are made from; the
positions' offset of 1000 does not enter them)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import splajn
from conftest import walk

TOL = 32 * 2.0**-24


def control_scales(cs, c):
    """The largest |coordinate| of the Bézier control points of SciPy's
    spline `cs` over its `c` − 1 unit segments, and of its derivative's."""
    k = np.arange(c)
    p, d, dd = cs(k), cs(k, 1), cs(k, 2)
    b = np.concatenate([p, p[:-1] + d[:-1] / 3, p[1:] - d[1:] / 3])
    # The derivative is a quadratic a segment: its control points are the
    # end derivatives and d(k) + d'(k)/2.
    h = np.concatenate([d, d[:-1] + dd[:-1] / 2])
    return np.abs(b).max(), np.abs(h).max()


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
        scale, dscale = control_scales(cs, c)
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=0, atol=TOL * scale, err_msg=f"curve {i}")
        np.testing.assert_allclose(dgot, dwant, rtol=0, atol=TOL * dscale, err_msg=f"curve {i} derivatives")


def test_periodic_spline_matches_scipy():
    # SciPy's periodic spline passes the first point again: splajn's closed curve.
    p = walk(12, 3, 1)
    t = splajn.tessellate(p, [12], "hermite", 4, closed=True)
    closed = np.vstack([p, p[:1]])
    cs = CubicSpline(np.arange(13), closed, bc_type="periodic")
    u = np.append((np.arange(12)[:, None] + np.arange(4)[None, :] / 4).ravel(), 12)
    np.testing.assert_allclose(t.positions, cs(u), rtol=0, atol=TOL * control_scales(cs, 13)[0])
