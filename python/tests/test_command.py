"""The package gives the same f32 samples as `splajn eval`, byte for byte,
for every kind and its options, through `tessellate` and `evaluate`."""

import numpy as np
import pytest

import splajn
from conftest import walk

# (kind, spec fields, width): every kind, with its end conditions and shape parameters.
VARIANTS = [
    ("hermite", {}, 2),
    ("hermite", {"start": "not-a-knot", "end": "not-a-knot"}, 3),
    ("hermite", {"start": "bessel", "end": "quadratic"}, 3),
    ("hermite", {"start": {"clamped": [1.0, 0.0, 0.5]}, "end": {"second": [0.0, 0.0, 0.0]}}, 3),
    ("hermite", {"start": {"third": [0.0, 1.0, 0.0]}, "end": "natural"}, 3),
    ("hermite", {"periodic": "cyclic"}, 3),
    ("hermite", {"periodic": "acyclic"}, 2),
    ("hermite", {"closed": True}, 4),
    ("hermite-local", {"r0": [1.0, 0.0, 0.0], "r1": [0.0, 1.0, 0.0]}, 3),
    ("cardinal", {"tension": 0.5}, 3),
    ("cardinal", {"tension": -0.5, "ends": "open"}, 2),
    ("cardinal", {"tension": 0.2, "closed": True}, 3),
    ("cardinal", {"ends": "relaxed"}, 4),
    ("catmull-rom", {}, 3),
    ("catmull-rom", {"ends": "bessel"}, 3),
    ("catmull-rom", {"ends": {"clamped": {"start": [1.0, 0.0, 0.0], "end": [0.0, 1.0, 0.0]}}}, 3),
    ("catmull-rom", {"closed": True}, 2),
    ("kochanek-bartels", {"tension": 0.1, "bias": -0.2, "continuity": 0.3}, 3),
    ("kochanek-bartels", {"ends": "relaxed", "bias": 0.5}, 2),
]


def curves_for(kind, fields, dim, seed, n=4):
    counts = [4 + (seed + i) % 6 for i in range(n)]
    points = walk(sum(counts), dim, seed)
    return points, counts


def as_json(points, counts, kind, fields, samples):
    curves, at = [], 0
    for c in counts:
        curves.append({"points": points[at : at + c].tolist(), "kind": kind, "samples_per_segment": samples, **fields})
        at += c
    return {"curves": curves}


@pytest.mark.parametrize("variant", range(len(VARIANTS)), ids=[f"{k}-{i}" for i, (k, _, _) in enumerate(VARIANTS)])
@pytest.mark.parametrize("samples", [1, 7])
def test_tessellate_and_evaluate_match_the_command_bytewise(run_eval, variant, samples):
    kind, fields, dim = VARIANTS[variant]
    points, counts = curves_for(kind, fields, dim, variant)
    spec = as_json(points, counts, kind, fields, samples)
    want = run_eval(spec, ["--derivatives"])
    t = splajn.tessellate(points, counts, kind, samples, derivatives=True, backend="cpu", **fields)
    assert len(t.offsets) == len(counts) + 1
    got = splajn.evaluate(spec, derivatives=True, backend="cpu")
    for i, w in enumerate(want):
        a, b = t.offsets[i], t.offsets[i + 1]
        assert t.positions[a:b].tobytes() == w["positions"].tobytes(), f"curve {i}: tessellate positions"
        assert t.derivatives[a:b].tobytes() == w["derivatives"].tobytes(), f"curve {i}: tessellate derivatives"
        assert got[i]["positions"].tobytes() == w["positions"].tobytes(), f"curve {i}: evaluate positions"
        assert got[i]["derivatives"].tobytes() == w["derivatives"].tobytes(), f"curve {i}: evaluate derivatives"
        assert got[i]["dim"] == dim


def test_float32_input_matches_the_command(run_eval):
    points = walk(40, 3, 3).astype(np.float32)
    counts = [10, 12, 18]
    # The command reads the JSON numbers as f64: the f32 values are exact in it.
    want = run_eval(as_json(points.astype(np.float64), counts, "catmull-rom", {}, 8))
    t = splajn.tessellate(points, counts, samples_per_segment=8, backend="cpu")
    assert t.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)


def test_evaluate_mixed_widths_and_per_point_parameters(run_eval):
    spec = {
        "curves": [
            {"points": [[0, 0], [1, 2], [3, 1], [4, 4]], "kind": "kochanek-bartels", "samples_per_segment": 5, "tension": [0, 0.5, -0.5, 0], "bias": 0.2},
            {"points": [[0, 0, 0, 1], [1, 2, 3, 0], [2, 0, 1, 1]], "kind": "hermite", "samples_per_segment": 3},
        ]
    }
    want = run_eval(spec)
    got = splajn.evaluate(spec, backend="cpu")
    import json

    assert [g["positions"].tobytes() for g in splajn.evaluate(json.dumps(spec))] == [w["positions"].tobytes() for w in want]
    assert [g["positions"].shape for g in got] == [(16, 2), (7, 4)]
    assert [g["segments"] for g in got] == [3, 2]


def test_per_point_parameters_match_the_command(run_eval):
    counts = [5, 7, 4]
    points = walk(16, 3, 11)
    rng = np.random.default_rng(1)
    tension, bias = rng.uniform(-0.5, 0.5, 16), rng.uniform(-0.5, 0.5, 16)
    spec, at = {"curves": []}, 0
    for c in counts:
        spec["curves"].append({"points": points[at : at + c].tolist(), "kind": "kochanek-bartels", "samples_per_segment": 6, "tension": tension[at : at + c].tolist(), "bias": bias[at : at + c].tolist(), "continuity": 0.25, "ends": "relaxed"})
        at += c
    want = run_eval(spec)
    t = splajn.tessellate(points, counts, "kochanek-bartels", 6, tension=tension, bias=bias, continuity=0.25, ends="relaxed", backend="cpu")
    assert t.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)


def test_the_groom_matches_the_command(run_eval, groom_path):
    want = run_eval(input_path=groom_path, args=["--kind", "catmull-rom", "--samples", "8"])
    h = splajn.read_hair(groom_path)
    t = splajn.tessellate(h["points"], h["strand_points"], "catmull-rom", 8, backend="cpu")
    assert t.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)


def test_read_bin_reads_f64_output_as_float64(run_eval):
    """`--precision f64` bin files (flag bit 1) read back as float64 arrays
    near the f32 samples of the same curves (f32's rounding apart)."""
    spec = {"curves": [{"kind": "hermite", "samples_per_segment": 7, "points": walk(9, 3, 5).tolist()}]}
    f32 = run_eval(spec, ["--derivatives"])
    f64 = run_eval(spec, ["--derivatives", "--precision", "f64"])
    for a, b in zip(f32, f64):
        for key in ("positions", "derivatives"):
            assert b[key].dtype == np.float64 and a[key].dtype == np.float32
            scale = np.abs(b[key]).max()
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=32 * 2.0**-24 * scale)
            assert not np.array_equal(a[key].astype(np.float64), b[key]), "f64 output is not merely widened f32"


def test_read_bin_reads_widths(run_eval):
    """`--widths` bin files (flag bit 2) carry each curve's widths after its
    positions and derivatives: the given widths at the points, linear between."""
    spec = {"curves": [{"kind": "catmull-rom", "samples_per_segment": 4, "widths": [1.0, 3.0, 2.0], "points": walk(3, 2, 7).tolist()}]}
    (curve,) = run_eval(spec, ["--widths", "--derivatives"])
    assert curve["positions"].shape == (9, 2) and curve["derivatives"].shape == (9, 2)
    np.testing.assert_allclose(curve["widths"], [1, 1.5, 2, 2.5, 3, 2.75, 2.5, 2.25, 2])


def test_read_bin_reads_second_derivatives(run_eval):
    """`--derivatives 2` bin files (flag bit 3) carry second derivatives
    after the derivatives: for a natural spline, zero at both ends."""
    spec = {"curves": [{"kind": "hermite", "samples_per_segment": 5, "points": walk(6, 3, 9).tolist()}]}
    (curve,) = run_eval(spec, ["--derivatives", "2"])
    assert curve["second_derivatives"].shape == curve["positions"].shape == (26, 3)
    scale = np.abs(curve["second_derivatives"]).max()
    assert scale > 0
    np.testing.assert_allclose(curve["second_derivatives"][[0, -1]], 0, atol=32 * 2.0**-24 * scale)


def test_sampling_plans_through_the_spec_fields(run_eval):
    """A `sampling` plan in the spec fields, instead of
    samples_per_segment, with the command's samples."""
    points = walk(12, 3, 11)
    counts = [5, 7]
    fields = {"sampling": {"arc_length": 9}}
    t = splajn.tessellate(points, counts, "catmull-rom", backend="cpu", **fields)
    assert list(t.offsets) == [0, 9, 18]
    spec = {"curves": [{"points": points[0:5].tolist(), "kind": "catmull-rom", **fields}, {"points": points[5:].tolist(), "kind": "catmull-rom", **fields}]}
    want = run_eval(spec)
    assert t.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)


def test_read_bin_reads_frames(run_eval):
    """`--frames` bin files (flag bit 4) carry each sample's tangent, normal
    and binormal: orthonormal, the tangent along the derivative."""
    spec = {"curves": [{"kind": "catmull-rom", "samples_per_segment": 6, "points": walk(5, 3, 13).tolist()}]}
    (curve,) = run_eval(spec, ["--derivatives", "--frames"])
    f = curve["frames"]
    assert f.shape == (25, 3, 3)
    gram = np.einsum("sij,skj->sik", f, f)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), gram.shape), atol=1e-6)
    d = curve["derivatives"] / np.linalg.norm(curve["derivatives"], axis=1, keepdims=True)
    np.testing.assert_allclose(f[:, 0], d, atol=1e-6)


def test_tolerance_sampling_through_the_spec_fields(run_eval):
    """An adaptive plan: each segment's own count, the command's samples,
    fewer than uniform 8 where the strands are gentle."""
    points = walk(12, 3, 11)
    counts = [5, 7]
    fields = {"sampling": {"tolerance": 0.05, "max_per_segment": 32}}
    t = splajn.tessellate(points, counts, "catmull-rom", backend="cpu", **fields)
    spec = {"curves": [{"points": points[0:5].tolist(), "kind": "catmull-rom", **fields}, {"points": points[5:].tolist(), "kind": "catmull-rom", **fields}]}
    want = run_eval(spec)
    assert list(t.offsets) == [0, len(want[0]["positions"]), len(want[0]["positions"]) + len(want[1]["positions"])]
    assert t.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)


def test_frames_are_the_commands(run_eval):
    """`splajn.frames`: every sample's tangent, normal and binormal, the
    bits of `splajn eval --frames`, with a given first normal too."""
    points = walk(12, 3, 17)
    counts = [5, 7]
    for fields in ({}, {"normal": [0.0, 0.0, 1.0]}):
        f = splajn.frames(points, counts, "catmull-rom", 6, backend="cpu", **fields)
        assert f.frames.shape == (len(f.positions), 3, 3)
        spec = {"curves": [{"points": points[0:5].tolist(), "kind": "catmull-rom", "samples_per_segment": 6, **fields}, {"points": points[5:].tolist(), "kind": "catmull-rom", "samples_per_segment": 6, **fields}]}
        want = run_eval(spec, ["--frames"])
        assert f.frames.tobytes() == b"".join(w["frames"].tobytes() for w in want)
        assert f.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)
    with pytest.raises(TypeError, match="unknown spec keyword"):
        splajn.frames(points, counts, widths=1.0)


@pytest.mark.parametrize("fields", [{"parametrization": "centripetal"}, {"parametrization": "chordal", "sampling": {"spacing": 0.3}}, {"knots": [0, 0.5, 2, 2.25, 5]}])
def test_derivatives_in_u_are_the_commands(run_eval, fields):
    """derivatives="u": the command's --derivatives (each over its segment's
    span), for uniform t, plans and knots alike; True keeps them in t."""
    kind = "hermite" if "knots" in fields else "catmull-rom"
    points = walk(10, 3, 12)
    counts = [5, 5]
    n = None if "sampling" in fields else 4
    t = splajn.tessellate(points, counts, kind, n, derivatives="u", backend="cpu", **fields)
    spec = {"curves": [{"points": points[a:a + 5].tolist(), "kind": kind, **({"samples_per_segment": 4} if "sampling" not in fields else {}), **fields} for a in (0, 5)]}
    want = run_eval(spec, ["--derivatives"])
    assert t.positions.tobytes() == b"".join(w["positions"].tobytes() for w in want)
    assert t.derivatives.tobytes() == b"".join(w["derivatives"].tobytes() for w in want)
    in_t = splajn.tessellate(points, counts, kind, n, derivatives=True, backend="cpu", **fields)
    assert not np.array_equal(in_t.derivatives, t.derivatives), "the spans are not 1 here: t and u differ"
    e = splajn.evaluate(spec, derivatives="u", backend="cpu")
    assert b"".join(c["derivatives"].tobytes() for c in e) == t.derivatives.tobytes()
