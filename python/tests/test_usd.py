"""`splajn eval --format usda` read back by the real USD library (the PyPI
package usd-core): the prim's topology, counts, points, widths and extent,
for tessellated (linear), exact Bézier and pinned Catmull–Rom curves.

USD's own checks do not compare counts with points, so these tests do,
against USD's topology functions (`ComputeSegmentCounts`,
`ComputeVaryingDataSize`) and against splajn's other outputs of the same
input. The cubic curves are evaluated here, by the textbook Bézier and
Catmull–Rom formulas, and must pass through splajn's samples.
"""

import subprocess

import numpy as np
import pytest

import splajn

# usd-core: a test dependency (pyproject's `test` extra; scripts/test.sh installs it).
from pxr import Usd, UsdGeom

# The f32 tessellation against cubics evaluated in f64 from f32 control
# points: each side carries a few f32 roundings of values bounded by the
# segment's scale (the CPU path's bound in docs/tolerance.md is 32 ulp of
# the scale), so 64 · 2⁻²⁴ of the scale covers both with room and still
# fails for any wrong control point or basis by orders of magnitude.
CUBIC_TOLERANCE = 64 * 2.0**-24

SAMPLES = 8  # `eval`'s default for .hair input


def evaluate(splajn_bin, tmp_path, input_path, name, *args):
    out = tmp_path / name
    subprocess.run([str(splajn_bin), "eval", str(input_path), "-q", "--backend", "cpu", "-o", str(out), *args], check=True)
    return out


_open_stages = []  # a prim is valid only while its stage lives


def open_curves(path):
    stage = Usd.Stage.Open(str(path))
    assert stage, f"USD cannot open {path}"
    _open_stages.append(stage)
    prim = stage.GetDefaultPrim()
    assert str(prim.GetPath()) == "/curves"
    curves = UsdGeom.BasisCurves(prim)
    assert curves, "the default prim is not a BasisCurves"
    return curves


def topology(curves):
    t = Usd.TimeCode.Default()
    counts = np.array(curves.GetCurveVertexCountsAttr().Get())
    points = np.array(curves.GetPointsAttr().Get(), dtype=np.float32).reshape(-1, 3)
    # USD's own view of the topology must match the arrays.
    assert curves.ComputeVertexDataSize(t) == len(points) == counts.sum()
    return counts, points


def widths_of(curves):
    w = curves.GetWidthsAttr().Get()
    return None if w is None else np.array(w, dtype=np.float32)


def check_extent(curves, points, widths, contains=None):
    """The authored extent is USD's ComputeExtent of points and widths, or
    contains it and the box `contains` (for curves that leave the hull of
    their points)."""
    got = np.array(curves.GetExtentAttr().Get(), dtype=np.float64)
    want = np.array(UsdGeom.Curves.ComputeExtent(points.tolist(), [] if widths is None else widths.tolist()), dtype=np.float64)
    scale = np.abs(want).max()
    if contains is None:
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 * scale)
    else:
        assert np.all(got[0] <= want[0] + 1e-6 * scale) and np.all(got[1] >= want[1] - 1e-6 * scale)
        assert np.all(got[0] <= contains[0] + 1e-6 * scale) and np.all(got[1] >= contains[1] - 1e-6 * scale)


@pytest.fixture(scope="module")
def groom(splajn_bin, groom_path, tmp_path_factory):
    """The example groom: its strands, and splajn's tessellation of it as
    .bin (the samples) and .hair (the thickness at each sample)."""
    tmp = tmp_path_factory.mktemp("usd")
    hair = splajn.read_hair(groom_path)
    assert hair["thickness"] is not None, "the example groom has per-point thickness"
    samples = splajn.read_bin(evaluate(splajn_bin, tmp, groom_path, "groom.bin"))
    resampled = splajn.read_hair(evaluate(splajn_bin, tmp, groom_path, "groom.hair"))
    return {"tmp": tmp, "hair": hair, "samples": samples, "thickness": resampled["thickness"]}


def test_linear_usda_holds_the_samples_and_the_thickness_as_widths(splajn_bin, groom_path, groom):
    curves = open_curves(evaluate(splajn_bin, groom["tmp"], groom_path, "linear.usda"))
    assert curves.GetTypeAttr().Get() == "linear"
    assert curves.GetWrapAttr().Get() == "nonperiodic"
    counts, points = topology(curves)
    samples = groom["samples"]
    assert counts.tolist() == [len(c["positions"]) for c in samples]
    # Shortest round-trip text: USD reads back the very f32 samples.
    assert np.array_equal(points, np.concatenate([c["positions"] for c in samples]))
    widths = widths_of(curves)
    assert curves.GetWidthsInterpolation() == "vertex"
    assert np.array_equal(widths, groom["thickness"])
    check_extent(curves, points, widths)


def test_exact_usda_is_bezier_curves_through_the_samples(splajn_bin, groom_path, groom):
    curves = open_curves(evaluate(splajn_bin, groom["tmp"], groom_path, "exact.usda", "--usd", "exact"))
    assert (curves.GetTypeAttr().Get(), curves.GetBasisAttr().Get(), curves.GetWrapAttr().Get()) == ("cubic", "bezier", "nonperiodic")
    counts, points = topology(curves)
    samples = groom["samples"]
    segments = np.array([(len(c["positions"]) - 1) // SAMPLES for c in samples])
    assert counts.tolist() == (3 * segments + 1).tolist()
    t = Usd.TimeCode.Default()
    assert list(curves.ComputeSegmentCounts(t)) == segments.tolist()
    # Widths at the segment ends: USD's varying size, and the thickness
    # at those samples of the tessellation.
    widths = widths_of(curves)
    assert curves.GetWidthsInterpolation() == "varying"
    assert len(widths) == curves.ComputeVaryingDataSize(t) == (segments + 1).sum()
    ends = np.concatenate([np.arange(0, len(c["positions"]), SAMPLES) + start for c, start in zip(samples, np.cumsum([0] + [len(c["positions"]) for c in samples])[:-1])])
    np.testing.assert_allclose(widths, groom["thickness"][ends], rtol=1e-6)
    check_extent(curves, points, widths)

    # Each Bézier segment, evaluated here, passes through splajn's samples.
    u = np.arange(SAMPLES + 1) / SAMPLES
    basis = np.stack([(1 - u) ** 3, 3 * u * (1 - u) ** 2, 3 * u**2 * (1 - u), u**3], axis=1)
    at = 0
    worst = 0.0
    for c, n in zip(samples, segments):
        control = points[at : at + 3 * n + 1].astype(np.float64)
        at += 3 * n + 1
        for s in range(n):
            b = control[3 * s : 3 * s + 4]
            got = basis @ b
            want = c["positions"][s * SAMPLES : s * SAMPLES + SAMPLES + 1]
            worst = max(worst, np.abs(got - want).max() / max(np.abs(b).max(), 1e-30))
    assert worst <= CUBIC_TOLERANCE, worst


def test_pinned_catmull_rom_usda_is_the_input_points(splajn_bin, groom_path, groom):
    curves = open_curves(evaluate(splajn_bin, groom["tmp"], groom_path, "pinned.usda", "--usd", "catmull-rom"))
    assert (curves.GetTypeAttr().Get(), curves.GetBasisAttr().Get(), curves.GetWrapAttr().Get()) == ("cubic", "catmullRom", "pinned")
    counts, points = topology(curves)
    hair = groom["hair"]
    assert counts.tolist() == hair["strand_points"].tolist()
    assert np.array_equal(points, hair["points"])
    t = Usd.TimeCode.Default()
    # Pinned: one segment between each pair of points.
    assert list(curves.ComputeSegmentCounts(t)) == (counts - 1).tolist()
    widths = widths_of(curves)
    assert curves.GetWidthsInterpolation() == "vertex"
    assert np.array_equal(widths, hair["thickness"])

    # USD's pinned Catmull–Rom repeats each end point once as its phantom;
    # evaluated so, the curve passes through splajn's samples.
    u = np.arange(SAMPLES + 1) / SAMPLES
    basis = 0.5 * np.stack([-u + 2 * u**2 - u**3, 2 - 5 * u**2 + 3 * u**3, u + 4 * u**2 - 3 * u**3, -(u**2) + u**3], axis=1)
    at = 0
    worst = 0.0
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for c, n in zip(groom["samples"], counts):
        p = points[at : at + n].astype(np.float64)
        at += n
        padded = np.concatenate([p[:1], p, p[-1:]])
        for s in range(n - 1):
            g = padded[s : s + 4]
            got = basis @ g
            want = c["positions"][s * SAMPLES : s * SAMPLES + SAMPLES + 1]
            worst = max(worst, np.abs(got - want).max() / np.abs(g).max())
        lo, hi = np.minimum(lo, c["positions"].min(axis=0)), np.maximum(hi, c["positions"].max(axis=0))
    assert worst <= CUBIC_TOLERANCE, worst
    # The extent holds the curve, which may leave the hull of its points.
    r = widths.max() / 2
    check_extent(curves, points, widths, contains=np.array([lo - r, hi + r]))


def test_usda_of_json_curves_has_flat_2d_points_and_no_widths(splajn_bin, tmp_path):
    from conftest import ROOT

    source = ROOT / "examples" / "curves.json"
    curves = open_curves(evaluate(splajn_bin, tmp_path, source, "curves.usda"))
    counts, points = topology(curves)
    samples = splajn.read_bin(evaluate(splajn_bin, tmp_path, source, "curves.bin"))
    assert counts.tolist() == [len(c["positions"]) for c in samples]
    for c, start in zip(samples, np.cumsum([0] + counts.tolist())[:-1]):
        dim = c["positions"].shape[1]
        mine = points[start : start + len(c["positions"])]
        assert np.array_equal(mine[:, :dim], c["positions"])
        assert np.all(mine[:, dim:] == 0)
    assert not curves.GetWidthsAttr().HasAuthoredValue()
    check_extent(curves, points, None)


def test_usda_of_json_curves_with_widths(splajn_bin, tmp_path):
    """JSON "widths" become the prim's per-vertex widths, and the extent
    grows by half the widest, as USD computes it."""
    import json

    spec = {"curves": [
        {"kind": "catmull-rom", "samples_per_segment": 4, "widths": [0.1, 0.4, 0.2], "points": [[0, 0, 0], [1, 2, 0], [3, 1, 1]]},
        {"kind": "hermite", "samples_per_segment": 4, "widths": 0.3, "points": [[0, 0], [2, 1], [4, 0]]},
    ]}
    source = tmp_path / "wide.json"
    source.write_text(json.dumps(spec))
    curves = open_curves(evaluate(splajn_bin, tmp_path, source, "wide.usda"))
    counts, points = topology(curves)
    assert counts.tolist() == [9, 9]
    widths = widths_of(curves)
    assert curves.GetWidthsInterpolation() == "vertex" and len(widths) == 18
    np.testing.assert_allclose(widths[[0, 4, 8]], [0.1, 0.4, 0.2], rtol=1e-6)
    assert np.all(widths[9:] == np.float32(0.3))
    check_extent(curves, points, widths)


def test_linear_usda_with_frames_has_the_frames_binormals(splajn_bin, groom_path, tmp_path):
    """`--frames` to usda authors each sample's frame binormal as
    `normals`, one per point (vertex interpolation), after the widths: the
    third row of the frames `--frames` writes to bin, unit vectors across
    the strands, so that the ribbon USD draws facing them lies along the
    rotation-minimising normal (the strip of `--mesh ribbon`)."""
    usda = evaluate(splajn_bin, tmp_path, groom_path, "normals.usda", "--frames")
    curves = open_curves(usda)
    counts, points = topology(curves)
    normals = np.array(curves.GetNormalsAttr().Get(), dtype=np.float32).reshape(-1, 3)
    assert curves.GetNormalsInterpolation() == UsdGeom.Tokens.vertex
    assert normals.shape == points.shape
    assert len(curves.GetWidthsAttr().Get()) == len(points)
    # The frames of the same run written as bin, bit for bit.
    binary = evaluate(splajn_bin, tmp_path, groom_path, "normals.bin", "--frames")
    want = np.concatenate([c["frames"][:, 2] for c in splajn.read_bin(binary)])
    np.testing.assert_array_equal(normals, want)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-6)
    # Across each strand: perpendicular to its chords, within what a chord's
    # direction differs from the tangent at 8 samples per segment.
    chords = np.diff(points, axis=0)
    inside = np.ones(len(points) - 1, bool)
    inside[np.cumsum(counts)[:-1] - 1] = False  # the chords between strands
    cos = np.abs(np.einsum("ij,ij->i", chords, normals[:-1]))[inside] / np.linalg.norm(chords, axis=1)[inside]
    assert np.median(cos) < 0.1


@pytest.mark.parametrize("args", [[], ["--usd", "exact"], ["--frames"], ["--keep-going"]])
def test_usda_without_samples_opens(splajn_bin, tmp_path, args):
    """No curve with samples (no curves, every curve left out, or no "at"
    values) gives empty arrays that USD opens: they were written as `[`,
    a line break and `]`, which USD's parser refuses (found by review)."""
    inputs = {
        "none.json": '{"curves": []}',
        "no-at.json": '{"curves": [{"kind": "catmull-rom", "points": [[0, 0, 0], [1, 1, 1]], "sampling": {"at": []}, "widths": [1, 2]}]}',
    }
    if "--keep-going" in args:
        inputs = {"left-out.json": '{"curves": [{"kind": "catmull-rom", "points": [[0, 0, 0]], "samples_per_segment": 2, "widths": [1]}]}'}
    if "--usd" in args:
        inputs.pop("no-at.json")  # exact output of a sampling plan is refused
    for name, text in inputs.items():
        path = tmp_path / name
        path.write_text(text)
        out = tmp_path / (name + ".usda")
        run = subprocess.run([str(splajn_bin), "eval", str(path), "-q", "--backend", "cpu", "-o", str(out), *args])
        assert run.returncode == (3 if "--keep-going" in args else 0), name
        curves = open_curves(out)
        counts, points = topology(curves)
        assert len(counts) == 0 and len(points) == 0, name
        widths = widths_of(curves)
        assert widths is None or len(widths) == 0, name


def test_a_curve_of_one_sample_is_refused_in_usda_and_a_point_in_obj(splajn_bin, tmp_path):
    """USD's linear curves need 2 vertices or more and OBJ's lines 2: a
    curve of one sample made an invalid file of each (found by review)."""
    path = tmp_path / "one.json"
    path.write_text('{"curves": [{"kind": "catmull-rom", "points": [[0, 0], [1, 1]], "sampling": {"at": [0.5]}}, {"kind": "catmull-rom", "points": [[0, 0], [1, 1]], "samples_per_segment": 2}]}')
    run = subprocess.run([str(splajn_bin), "eval", str(path), "-q", "-o", str(tmp_path / "one.usda")], capture_output=True, text=True)
    assert run.returncode == 1 and "curve 0 has 1 sample; a USD curve needs at least 2 vertices" in run.stderr, run.stderr
    assert not (tmp_path / "one.usda").exists()
    obj = evaluate(splajn_bin, tmp_path, path, "one.obj").read_text().splitlines()
    assert obj[-4:] == ["o curve0", "p 1", "o curve1", "l 2 3 4"], obj


def test_large_coordinates_read_without_warnings(splajn_bin, tmp_path):
    """Whole numbers beyond a 64-bit integer are written with a `.0`: as
    plain integers, USD warned about each one before reading it as a
    double (found by review)."""
    import sys

    path = tmp_path / "huge.json"
    path.write_text('{"curves": [{"kind": "hermite", "points": [[1e20, 0, 0], [3e20, 1e-30, -1e25]], "samples_per_segment": 1, "widths": 1e19}]}')
    out = evaluate(splajn_bin, tmp_path, path, "huge.usda")
    read = "from pxr import Usd, UsdGeom; import sys; s = Usd.Stage.Open(sys.argv[1]); c = UsdGeom.BasisCurves(s.GetDefaultPrim()); print([list(p) for p in c.GetPointsAttr().Get()])"
    run = subprocess.run([sys.executable, "-c", read, str(out)], capture_output=True, text=True, check=True)
    assert "out of range" not in run.stderr, run.stderr
    got = np.array(eval(run.stdout), dtype=np.float32)
    # The samples themselves, bit for bit.
    samples = splajn.read_bin(evaluate(splajn_bin, tmp_path, path, "huge.bin"))
    np.testing.assert_array_equal(got, samples[0]["positions"])
