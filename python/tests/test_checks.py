"""What the wrappers refuse, and how they say it: the command's checks and
messages where it has them, and the field or the row of ``points`` named
where the wrapper makes its own."""

import decimal
import fractions
import json
import subprocess
import sys

import numpy as np
import pytest

import splajn
from conftest import walk

CURVE = {"points": [[0, 0], [1, 2], [3, 1]], "kind": "catmull-rom", "samples_per_segment": 2}


def command_error(splajn_bin, tmp_path, spec, args=()):
    """What `splajn eval` says of `spec` when it refuses it (exit 1), after
    its `splajn: error: FILE: ` prefix."""
    path = tmp_path / "refused.json"
    path.write_text(json.dumps(spec))
    r = subprocess.run([str(splajn_bin), "eval", str(path), "-q", "--backend", "cpu", "--format", "bin", "-o", str(tmp_path / "refused.bin"), *args], capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    return r.stderr.strip().removeprefix("splajn: error: ").removeprefix(f"{path}: ")


def test_derivatives_in_u_beyond_float32_are_the_commands_error(splajn_bin, tmp_path):
    """Knots 1e-300 apart: derivatives in u divided by the span overflow
    float32. The command refuses to write them; tessellate and evaluate
    returned infinities."""
    points, knots = [[0, 0, 0], [1, 2, 0], [3, 1, 1.0]], [0, 1e-300, 2e-300]
    curve = {"points": points, "kind": "hermite", "samples_per_segment": 2, "knots": knots}
    said = command_error(splajn_bin, tmp_path, {"curves": [curve]}, ["--derivatives"])
    assert said == "curve 0 segment 0: its derivative in u overflows f32, divided by the segment's span of 1e-300 in u; space the knots wider"
    with pytest.raises(ValueError) as e:
        splajn.tessellate(np.array(points), [3], "hermite", 2, derivatives="u", knots=knots, backend="cpu")
    assert str(e.value) == said
    with pytest.raises(ValueError) as e:
        splajn.evaluate({"curves": [curve]}, derivatives="u", backend="cpu")
    assert str(e.value) == said
    # In t they are finite, and so are the positions.
    t = splajn.tessellate(np.array(points), [3], "hermite", 2, derivatives="t", knots=knots, backend="cpu")
    assert np.isfinite(t.derivatives).all() and np.isfinite(t.positions).all()


@pytest.mark.parametrize(
    "curves",
    [[dict(CURVE, widths=-1)], [dict(CURVE, widths=[1, 2])], [dict(CURVE, widths=1), CURVE], [dict(CURVE, widths=[1, float(np.finfo(np.float32).max) * 2, 1])]],
    ids=["negative", "not-one-per-point", "some-curves-only", "beyond-f32"],
)
def test_evaluate_refuses_the_widths_the_command_refuses(splajn_bin, tmp_path, curves):
    said = command_error(splajn_bin, tmp_path, {"curves": curves}, ["--widths"])
    with pytest.raises(ValueError) as e:
        splajn.evaluate({"curves": curves}, backend="cpu")
    assert str(e.value) == said
    # And as JSON text.
    with pytest.raises(ValueError) as e:
        splajn.evaluate(json.dumps({"curves": curves}), backend="cpu")
    assert str(e.value) == said


def test_evaluate_returns_the_widths_of_the_command(run_eval):
    """Each sample's width, interpolated along the points as `splajn eval
    --widths` writes it: per point or one per curve, open and closed, per
    segment and along the arc length."""
    p = walk(7, 3, 5).tolist()
    curves = [
        {"points": p, "kind": "catmull-rom", "samples_per_segment": 3, "widths": [1, 2, 3, 4, 5, 6, 7]},
        {"points": p, "kind": "catmull-rom", "closed": True, "sampling": {"arc_length": 17}, "widths": [0.5, 1, 0, 2, 1, 3, 1]},
        {"points": p[:4], "kind": "hermite", "samples_per_segment": 5, "widths": 0.25},
    ]
    want = run_eval({"curves": curves}, ["--widths"])
    got = splajn.evaluate({"curves": curves}, backend="cpu")
    for g, w in zip(got, want):
        assert g["widths"].dtype == np.float32 and g["widths"].shape == (len(g["positions"]),)
        assert g["widths"].tobytes() == w["widths"].tobytes()
        assert g["positions"].tobytes() == w["positions"].tobytes()
    # Curves without widths have none.
    assert "widths" not in splajn.evaluate({"curves": [CURVE]}, backend="cpu")[0]


P10 = walk(10, 3, 3)


@pytest.mark.parametrize(
    "value, says",
    [
        (decimal.Decimal("0.5"), r"^\"tension\" is a Decimal \(Decimal\('0.5'\)\); the spec takes numbers"),
        (1j, r'^"tension" is a complex \(1j\); the spec takes numbers'),
        (fractions.Fraction(1, 2), r'^"tension" is a Fraction \(Fraction\(1, 2\)\); the spec takes numbers'),
        ({1}, r'^"tension" is a set \(\{1\}\); the spec takes numbers'),
        (bytearray(b"a"), r"^tension is bytearray; per-point values are numbers"),
    ],
)
def test_values_json_cannot_hold_are_named(value, says):
    with pytest.raises(TypeError, match=says):
        splajn.tessellate(P10, [10], "cardinal", tension=value, backend="cpu")


def test_integers_beyond_64_bits_are_named_as_given():
    with pytest.raises(ValueError, match=r'^"sampling"\["at"\]\[0\] is an integer of 1329 bits, beyond 64 bits: no field takes one'):
        splajn.tessellate(P10, [10], sampling={"at": [10**400]}, backend="cpu")
    with pytest.raises(ValueError, match=r'^"sampling"\["arc_length"\] is 18446744073709551616, an integer beyond 64 bits'):
        splajn.tessellate(P10, [10], sampling={"arc_length": 2**64}, backend="cpu")
    with pytest.raises(ValueError, match=r'^curve 0: "samples_per_segment" is 18446744073709551616, an integer beyond 64 bits'):
        splajn.evaluate({"curves": [dict(CURVE, samples_per_segment=2**64)]}, backend="cpu")


def test_errors_in_a_dict_have_no_line_and_column_of_the_json_made_from_it():
    spec = {"curves": [dict(CURVE, samples_per_segment=np.float32(3))]}
    with pytest.raises(ValueError) as e:
        splajn.evaluate(spec, backend="cpu")
    assert str(e.value) == "curve 0: samples_per_segment: invalid type: floating point `3.0`, expected u32"
    # JSON text the caller wrote keeps its place.
    with pytest.raises(ValueError, match=r"expected u32 at line 1 column \d+$"):
        splajn.evaluate(json.dumps(spec, default=float), backend="cpu")


def test_masked_counts_and_per_point_values_are_refused():
    with pytest.raises(TypeError, match=r"^counts is a masked array, whose mask splajn would ignore"):
        splajn.tessellate(P10, np.ma.array([10, 3], mask=[0, 1]), backend="cpu")
    tension = np.ma.array(np.zeros(10), mask=[1] + [0] * 9)
    with pytest.raises(TypeError, match=r"^tension is a masked array, whose mask splajn would ignore"):
        splajn.tessellate(P10, [10], "kochanek-bartels", tension=tension, backend="cpu")
    with pytest.raises(TypeError, match=r"^tension is a masked array"):
        splajn.tessellate(P10, [10], "cardinal", tension=np.ma.masked, backend="cpu")
    with pytest.raises(TypeError, match=r'^"end"\["clamped"\] is a masked array'):
        splajn.tessellate(P10, [10], "hermite", end={"clamped": np.ma.array([1.0, 0, 0])}, backend="cpu")
    with pytest.raises(TypeError, match=r'^curve 0: "points" is a masked array'):
        splajn.evaluate({"curves": [dict(CURVE, points=np.ma.array(CURVE["points"], mask=False))]}, backend="cpu")


def test_per_point_values_are_one_dimensional_numbers():
    with pytest.raises(ValueError, match=r"^tension must be 1-D, one value per point \(10 values, all curves back to back\), not of shape \(5, 2\)"):
        splajn.tessellate(P10, [10], "kochanek-bartels", tension=np.zeros((5, 2)), backend="cpu")
    with pytest.raises(ValueError, match=r"^bias must be 1-D.*ragged"):
        splajn.tessellate(P10, [10], "kochanek-bartels", bias=[0, [1, 2]] + [0] * 8, backend="cpu")
    with pytest.raises(TypeError, match=r"^tension\[0\] is None; per-point values are numbers"):
        splajn.tessellate(P10, [10], "kochanek-bartels", tension=np.array([None] * 10), backend="cpu")
    with pytest.raises(TypeError, match=r"^continuity\[3\] is None; per-point values are numbers"):
        splajn.tessellate(P10, [10], "kochanek-bartels", continuity=[0.0] * 3 + [None] + [0.0] * 6, backend="cpu")
    with pytest.raises(TypeError, match=r"^tension\[0\] is True; per-point values are numbers"):
        splajn.tessellate(P10, [10], "kochanek-bartels", tension=np.ones(10, bool), backend="cpu")
    with pytest.raises(ValueError, match=r"^tension has 9 values for 10 points"):
        splajn.tessellate(P10, [10], "kochanek-bartels", tension=np.zeros(9), backend="cpu")
    # Integers are numbers.
    a = splajn.tessellate(P10, [10], "kochanek-bartels", tension=[0] * 10, backend="cpu")
    b = splajn.tessellate(P10, [10], "kochanek-bartels", tension=np.zeros(10), backend="cpu")
    assert a.positions.tobytes() == b.positions.tobytes()


def test_tessellate_refuses_the_keywords_it_would_drop():
    with pytest.raises(TypeError, match=r"^normal is the first normal of frames\(\); tessellate computes no frames"):
        splajn.tessellate(P10, [10], normal=[0, 1, 0], backend="cpu")
    for call in (splajn.tessellate, splajn.frames):
        with pytest.raises(ValueError, match=r'^"sampling" and samples_per_segment exclude each other'):
            call(P10, [10], "catmull-rom", 3, sampling={"arc_length": 5}, backend="cpu")
        with pytest.raises(ValueError, match=r'^"sampling" and samples_per_segment exclude each other'):
            call(P10, [10], samples_per_segment=8, sampling={"arc_length": 5}, backend="cpu")
        # Without the count, the plan's own.
        assert call(P10, [10], sampling={"arc_length": 5}, backend="cpu").offsets[-1] == 5
        # Without either, 8 a segment.
        assert call(P10, [10], backend="cpu").offsets[-1] == 9 * 8 + 1
        for name in ("sampling", "tension", "periodic", "ends"):
            for value in (False, True, np.bool_(False)):
                with pytest.raises(TypeError, match=rf"^{name} is {value!r}; it is not a yes-or-no field \(closed is the only one\)"):
                    call(P10, [10], "cardinal", **{name: value}, backend="cpu")
        # closed takes one, False as the default.
        assert call(P10, [10], closed=False, backend="cpu").positions.tobytes() == call(P10, [10], backend="cpu").positions.tobytes()
        assert len(call(P10, [10], closed=True, backend="cpu").positions) == 10 * 8 + 1


def test_frames_names_what_it_does_not_take():
    out = np.zeros((73, 3), np.float32)
    with pytest.raises(TypeError, match=r"^frames takes no out: it returns new arrays of positions and frames"):
        splajn.frames(P10, [10], out=out, backend="cpu")
    with pytest.raises(TypeError, match=r"^frames takes no derivatives, out_derivatives: it returns new arrays"):
        splajn.frames(P10, [10], derivatives=True, out_derivatives=out, backend="cpu")


def test_a_tension_that_overflows_is_named_not_the_coordinates():
    """As the command names its options for a .hair file's strands: the
    shape parameters given, probed on a curve of unit size."""
    for kind, fields, given in (("cardinal", {"tension": -1e300}, "tension -1e300 overflows"), ("kochanek-bartels", {"tension": -1e300, "bias": 0.5}, "tension -1e300, bias 0.5 overflow")):
        for extra in ({}, {"sampling": {"arc_length": 9}}):
            with pytest.raises(ValueError) as e:
                splajn.tessellate(P10, [10], kind, **fields, **extra, backend="cpu")
            assert str(e.value).startswith(f"the spec: {given} f32 in the segments of a curve of unit size (they hold "), str(e.value)
            assert "coordinates" not in str(e.value)
    # A large tension that fits is no error.
    assert np.isfinite(splajn.tessellate(P10, [10], "cardinal", tension=-1e3, backend="cpu").positions).all()


def test_an_overflowing_segment_names_the_limit_and_its_rows():
    """Valid float32 points near 1e37 overflow the segments' float32
    arithmetic: the message says the limit and the rows of `points`."""
    p = np.concatenate([walk(4, 3, 1), walk(10, 3, 2) * 1e37]).astype(np.float32)
    with pytest.raises(ValueError) as e:
        splajn.tessellate(p, [4, 10], backend="cpu")
    assert str(e.value).startswith("curve 1: segment 0 overflows: its geometry holds "), str(e.value)
    assert str(e.value).endswith(": a segment's geometry must stay within f32::MAX / 64 (about 5.3e36); segment 0 runs from row 4 to row 5 of points"), str(e.value)
    # Open ends skip the first point, and the contract names the curve's own points.
    with pytest.raises(ValueError, match=r"segment 0 runs from row 5 to row 6 of points$"):
        splajn.tessellate(p, [4, 10], ends="open", backend="cpu")
    curve = {"points": p[4:].tolist(), "kind": "catmull-rom", "samples_per_segment": 2}
    with pytest.raises(ValueError, match=r"^curve 0: segment 0 overflows: .*within f32::MAX / 64 \(about 5.3e36\); segment 0 runs from point 0 to point 1$"):
        splajn.evaluate({"curves": [curve]}, backend="cpu")


@pytest.mark.parametrize("kind, named", [("catmull-rom", "a closed Catmull–Rom spline"), ("kochanek-bartels", "a closed Kochanek–Bartels spline")])
def test_a_closed_curve_has_no_ends_to_blame(kind, named):
    with pytest.raises(ValueError, match=rf"^curve 0: {named} needs at least 2 points, but was given 1$"):
        splajn.tessellate(P10[:1], [1], kind, closed=True, backend="cpu")
    with pytest.raises(ValueError, match=r"^curve 0: a cardinal spline with these ends needs at least 2 points, but was given 1$"):
        splajn.tessellate(P10[:1], [1], "cardinal", tension=0.5, backend="cpu")


def test_samples_per_segment_is_at_most_2_to_the_32_minus_2():
    # 2**32 - 1 a segment can never fit: the last segment has one more.
    with pytest.raises(ValueError, match=r"^samples_per_segment is 4294967295; it must be from 1 to 2\*\*32 - 2 \(a curve of m segments has m·n \+ 1 samples, at most 2\*\*32 - 1\)$"):
        splajn.tessellate(P10[:2], [2], "catmull-rom", 2**32 - 1, backend="cpu")
    with pytest.raises(ValueError, match=r"^curve 0: 4294967297 samples are more than the 4294967295"):
        splajn.tessellate(P10[:3], [3], "catmull-rom", 2**31, backend="cpu")


def test_a_misaligned_out_is_named():
    n = splajn.tessellate(P10, [10], backend="cpu").offsets[-1]
    buf = np.zeros(n * 3 * 4 + 1, np.uint8)[1:].view(np.float32).reshape(n, 3)
    assert not buf.flags.aligned
    with pytest.raises(ValueError, match=r"^out is misaligned \(its data does not start at a multiple of 4 bytes"):
        splajn.tessellate(P10, [10], out=buf, backend="cpu")
    with pytest.raises(ValueError, match=r"^out_derivatives is misaligned"):
        splajn.tessellate(P10, [10], derivatives=True, out_derivatives=buf, backend="cpu")


MEMORY_SCRIPT = r"""
import resource, sys
import splajn

extra = int(sys.argv[1]) << 20
curve = {"points": [[0, 0], [1, 2], [3, 1], [4, 4]], "kind": "catmull-rom"}
splajn.evaluate({"curves": [dict(curve, sampling={"at": [1.0, 2.0]})]}, backend="cpu")  # the pool's threads
at = [1.5] * 2_000_000
vm = int(next(line for line in open("/proc/self/status") if line.startswith("VmSize")).split()[1]) * 1024
# Room for the input and its JSON, not for the plan's rows (272 MB).
resource.setrlimit(resource.RLIMIT_AS, (vm + extra, resource.RLIM_INFINITY))
try:
    splajn.evaluate({"curves": [dict(curve, sampling={"at": at})]}, backend="cpu")
    print("ok")
except Exception as e:
    print(type(e).__name__, e)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc/self/status")
def test_an_at_plan_too_large_to_allocate_is_a_memory_error():
    """The rows of an `at` plan are asked for up front: where they cannot
    be had, a MemoryError (as the README says), not a ValueError. Under an
    address-space limit that leaves room for all but the rows; a limit
    that another allocation meets first aborts the process instead (Rust
    cannot report that one), so a few limits are tried."""
    said = []
    for extra in (250, 200, 300, 350):
        r = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, str(extra)], capture_output=True, text=True, timeout=120)
        said.append((extra, r.returncode, r.stdout.strip()))
        assert not r.stdout.startswith("ValueError"), said
        if r.stdout.startswith("MemoryError"):
            assert r.stdout.strip() == 'MemoryError curve 0: the rows of an "at" sampling plan needs 272000000 bytes of memory, which could not be allocated', said
            return
    pytest.skip(f"no limit tried met the rows' allocation first here: {said}")


def test_a_null_or_a_string_in_a_dicts_points_is_not_called_nan(splajn_bin, tmp_path):
    """None is JSON's null and "nan" a string, not non-finite numbers: the
    wrapper's own check (NumPy's float64 made NaN of both) left them to
    the contract's parser, which names them as the command does."""
    for value, says in ((None, "invalid type: null, expected f64"), ("nan", 'invalid type: string "nan", expected f64')):
        spec = {"curves": [dict(CURVE, points=[[0, 0], [1, value], [3, 1]])]}
        with pytest.raises(ValueError) as e:
            splajn.evaluate(spec, backend="cpu")
        assert str(e.value) == f"curve 0: points[1][1]: {says}"
        assert command_error(splajn_bin, tmp_path, spec).startswith(str(e.value))
    # A NaN among other objects is still named as the command names it.
    spec = {"curves": [dict(CURVE, points=np.array([[0, 0], [1, float("nan")], [3, 1]], dtype=object))]}
    with pytest.raises(ValueError, match=r"^curve 0: point 1 has a non-finite coordinate 1: nan$"):
        splajn.evaluate(spec, backend="cpu")


def test_per_point_values_with_counts_that_do_not_add_up_blame_the_counts():
    """One tension per point of `points` is right whatever the counts: the
    counts are what do not add up (it was "tension has 10 values for 11
    points")."""
    with pytest.raises(ValueError, match=r"^the point counts add up to 11 points, but 10 points were given$"):
        splajn.tessellate(P10, [5, 6], "kochanek-bartels", tension=np.zeros(10), backend="cpu")
    with pytest.raises(ValueError, match=r"^the point counts add up to 9 points, but 10 points were given$"):
        splajn.frames(P10, [9], "kochanek-bartels", bias=[0.0] * 10, backend="cpu")


def test_the_stubs_public_names_are_exported():
    """Every function, class and constant that splajn/__init__.pyi declares
    exists and is in ``__all__`` (``from splajn import *`` left out
    AUTO_GPU_MIN_SAMPLES); the functions take the stubs' parameters."""
    import ast
    import inspect
    import pathlib

    stub = ast.parse((pathlib.Path(splajn.__file__).parent / "__init__.pyi").read_text())
    names = [n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))]
    names += [n.target.id for n in stub.body if isinstance(n, ast.AnnAssign)]
    assert sorted(set(names) - set(splajn.__all__)) == []
    for name in names:
        assert hasattr(splajn, name), name
    for f in (n for n in stub.body if isinstance(n, ast.FunctionDef)):
        given = [p.name for p in inspect.signature(getattr(splajn, f.name)).parameters.values() if p.kind != p.VAR_KEYWORD]
        declared = [a.arg for a in f.args.args + f.args.kwonlyargs]
        # (The spec's fields are **spec at run time.)
        assert declared[: len(given)] == given and set(declared[len(given) :]) <= set(splajn.SPEC_FIELDS), f.name
