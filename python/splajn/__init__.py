"""splajn: tessellate interpolating cubic splines from NumPy arrays.

Hermite (global C² spline), local Hermite, cardinal, Catmull–Rom and
Kochanek–Bartels curves, evaluated by the Rust library on the CPU (all
cores) or the GPU (wgpu), with the GIL released.

Functions:

- :func:`tessellate`: many curves as flat arrays (all points back to back,
  a point count per curve), one spec for all of them.
- :func:`frames`: the same, with every sample's rotation-minimising frame.
- :func:`evaluate`: the JSON contract of ``splajn eval`` (``{"curves": [...]}``).
- :func:`read_hair`, :func:`write_hair`: Cem Yuksel's HAIR files.
- :func:`read_bin`, :func:`write_bin`: the ``bin`` format of
  ``splajn eval --format bin``.
- :func:`gpu_adapters`: the GPU adapters wgpu finds; ``backend="auto"``
  uses one only from :data:`AUTO_GPU_MIN_SAMPLES` samples on.

Samples come in the crate's order. With ``samples_per_segment=n``: for
each curve, for each segment ``i``, ``t = j/n`` for ``j = 0 … n−1``, then
one final sample at ``t = 1`` of the last segment (``m·n + 1`` samples for
``m`` segments). A ``sampling`` plan (arc length, spacing, given
parameters, a tolerance) has its own order, in the repository's
docs/math.md#sampling-plans. Output is float32.
"""

from __future__ import annotations

import json
import math
import operator
import os
import stat
from typing import Any, NamedTuple, Optional, Sequence, Union

import numpy as np

from . import _splajn

__all__ = [
    "Tessellation",
    "tessellate",
    "Frames",
    "frames",
    "evaluate",
    "read_hair",
    "write_hair",
    "read_bin",
    "write_bin",
    "gpu_adapters",
    "KINDS",
    "SPEC_FIELDS",
    "AUTO_GPU_MIN_SAMPLES",
]

#: The spline kinds of the contract.
KINDS = ("hermite", "hermite-local", "cardinal", "catmull-rom", "kochanek-bartels")

#: The JSON contract's fields that :func:`tessellate` and :func:`frames`
#: take as keywords (one value for every curve of the call); ``normal``,
#: the first normal of the frames, only :func:`frames`.
SPEC_FIELDS = ("start", "end", "periodic", "closed", "r0", "r1", "tension", "bias", "continuity", "ends", "parametrization", "knots", "sampling", "normal")

_BACKENDS = ("auto", "cpu", "gpu")


class Tessellation(NamedTuple):
    """What :func:`tessellate` returns.

    - ``positions``: (S, D) float32, every curve's samples back to back.
    - ``derivatives``: (S, D) float32 first derivatives (in ``t``, or in
      ``u`` with ``derivatives="u"``), or None.
    - ``offsets``: (M + 1,) int64; curve ``i``'s samples are
      ``positions[offsets[i]:offsets[i + 1]]``.
    """

    positions: np.ndarray
    derivatives: Optional[np.ndarray]
    offsets: np.ndarray


def _integers(a: Any, name: str, what: str) -> np.ndarray:
    """``a`` as a 1-D array of integers (``what`` says what each is), or
    the error naming ``name``; an empty one of any dtype."""
    c = np.asarray(a)
    if c.ndim != 1:
        raise ValueError(f"{name} must be 1-D ({what}), not of shape {c.shape}")
    if c.size and not np.issubdtype(c.dtype, np.integer):
        # Python integers past int64 make an object array: too large, not
        # of the wrong type.
        if c.dtype == object and all(isinstance(x, int) and not isinstance(x, bool) for x in c):
            huge = [i for i, x in enumerate(c) if not -(2**63) <= x < 2**63]
            if huge:
                raise ValueError(f"{name}[{huge[0]}] is {c[huge[0]]}, beyond 64-bit integers ({what})")
        raise TypeError(f"{name} must be integers, not {c.dtype}")
    return c


def _counts(counts: Any) -> list:
    c = _integers(counts, "counts", "one point count per curve")
    if c.size == 0:
        return []
    if c.min() < 0:
        i = int(np.argmax(c < 0))
        raise ValueError(f"counts[{i}] is {int(c[i])}; point counts are >= 0")
    if c.max() > 0xFFFFFFFF:
        i = int(np.argmax(c > 0xFFFFFFFF))
        raise ValueError(f"counts[{i}] is {int(c[i])}; a curve has at most 2**32 - 1 points")
    return c.astype(np.uint32).tolist()


def _derivatives(derivatives: Any) -> tuple:
    """``(wanted, in_u)`` of a ``derivatives`` argument: False, True or
    ``"t"`` (in the segment's ``t``), or ``"u"`` (in the curve's ``u``)."""
    if isinstance(derivatives, str):
        if derivatives not in ("t", "u"):
            raise ValueError(f'derivatives is {derivatives!r}; it is False, True, "t" or "u"')
        return True, derivatives == "u"
    if isinstance(derivatives, (bool, np.bool_)) or (isinstance(derivatives, (int, np.integer)) and derivatives in (0, 1)):
        return bool(derivatives), False
    raise TypeError(f'derivatives is {derivatives!r}; it is False, True, "t" or "u"')


def _points(points: Any) -> np.ndarray:
    if isinstance(points, np.ma.MaskedArray):
        raise TypeError("points is a masked array, whose mask splajn would ignore; pass points.compressed() or points.filled(...) with the counts to match")
    if not isinstance(points, np.ndarray):
        points = np.asarray(points)
        if points.dtype.kind in "iu":
            # A Python list of integers: the numbers are exact in float64.
            points = points.astype(np.float64)
    if points.dtype.kind != "f" or points.dtype.itemsize not in (4, 8):
        raise TypeError(f"points must be a float32 or float64 array, not {points.dtype} (convert it with points.astype(np.float32))")
    if points.ndim != 2:
        raise ValueError(f"points must be 2-D, (N, D) with D = 2, 3 or 4, not of shape {points.shape}")
    if points.shape[1] not in (2, 3, 4):
        raise ValueError(f"points have {points.shape[1]} components; splajn takes 2, 3 or 4")
    # Non-contiguous (sliced, transposed), misaligned or byte-swapped arrays are copied once.
    if not points.flags.c_contiguous or not points.flags.aligned or not points.dtype.isnative:
        points = np.require(points, dtype=points.dtype.newbyteorder("="), requirements=["C_CONTIGUOUS", "ALIGNED"])
    return points


def _plain(value: Any, where: str) -> Any:
    """A spec value as JSON: NumPy scalars and arrays become numbers and
    lists; a NaN or an infinity (which JSON cannot hold) is a ValueError
    naming where it is (``where``, e.g. ``"end"`` gives ``"end"["clamped"][1]``),
    and so is an integer beyond 64 bits, which no field takes; a value
    JSON has no form for (a Decimal, a complex number, a set, bytes) or a
    masked array (whose mask would be lost) is a TypeError naming it."""
    if isinstance(value, np.ma.MaskedArray):
        raise TypeError(f"{where} is a masked array, whose mask splajn would ignore; pass .filled(...) or .compressed()")
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            if value.dtype.kind != "O":
                raise TypeError(f"{where} is an array of {value.dtype}; the spec takes numbers")
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, dict):
        for k in value:
            if not isinstance(k, str):
                raise TypeError(f"{where} has the key {k!r}; the spec's keys are strings")
        return {k: _plain(v, f'{where}["{k}"]') for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where} is not finite: {value}")
    if isinstance(value, int) and not isinstance(value, bool) and not -(2**63) <= value < 2**64:
        # (JSON parsers take such an integer as a float, or refuse it.)
        text = f"{value}, an integer" if value.bit_length() <= 128 else f"an integer of {value.bit_length()} bits,"
        raise ValueError(f"{where} is {text} beyond 64 bits: no field takes one (a count is at most 2**32 - 1; give a float for a real number)")
    if value is not None and not isinstance(value, (bool, int, float, str)):
        raise TypeError(f"{where} is a {type(value).__name__} ({value!r:.60}); the spec takes numbers (int, float, NumPy scalars), strings, booleans, lists and dicts, as JSON does")
    return value


def _contract(spec: Any) -> Any:
    """The contract ``{"curves": [...]}`` as JSON values, a non-finite
    number named as the command names it: ``curve 2: point 1 has a
    non-finite coordinate 0: nan``, or ``curve 2: "tension"[3] is not
    finite: nan``."""
    curves = spec.get("curves") if isinstance(spec, dict) else None
    if not isinstance(curves, (list, tuple)):
        return _plain(spec, "the spec")
    out = dict(spec)
    out["curves"] = []
    for i, curve in enumerate(curves):
        if not isinstance(curve, dict):
            out["curves"].append(_plain(curve, f"curve {i}"))
            continue
        points = curve.get("points")
        if points is not None:
            try:
                p = np.asarray(points)
            except (TypeError, ValueError):
                p = None  # ragged: the contract's parser says why
            if p is not None and p.dtype.kind == "O" and all(isinstance(x, (int, float, np.integer, np.floating)) for x in p.flat):
                p = p.astype(np.float64)
            elif p is not None and p.dtype.kind not in "biuf":
                # None (JSON's null) and strings are not NaN, which a float64
                # conversion made of them: the contract's parser names them.
                p = None
            if p is not None and p.ndim == 2 and not np.isfinite(p).all():
                row, axis = (int(x) for x in np.argwhere(~np.isfinite(p))[0])
                raise ValueError(f"curve {i}: point {row} has a non-finite coordinate {axis}: {p[row, axis]}")
        out["curves"].append({k: _plain(v, f'curve {i}: "{k}"') for k, v in curve.items()})
    return out


def tessellate(
    points: Any,
    counts: Any,
    kind: str = "catmull-rom",
    samples_per_segment: Optional[int] = None,
    derivatives: Union[bool, str] = False,
    out: Optional[np.ndarray] = None,
    backend: str = "auto",
    *,
    out_derivatives: Optional[np.ndarray] = None,
    **spec: Any,
) -> Tessellation:
    """Tessellates many curves given as flat arrays.

    Args:
        points: (N, D) float32 or float64 array, D = 2, 3 or 4: every
            curve's points back to back. Non-contiguous arrays are copied
            once; other dtypes (integers, float16) raise TypeError.
        counts: points per curve (M integers summing to N).
        kind: one of :data:`KINDS`.
        samples_per_segment: n from 1 to 2**32 - 2 (8 when not given); a
            curve of m segments gives m·n + 1 samples, at most 2**32 - 1
            (more is a ValueError naming the curve). Not with ``sampling``,
            whose plan gives the samples instead (ValueError).
        derivatives: also return first derivatives: ``True`` or ``"t"`` in
            ``t`` (the segment's own parameter), ``"u"`` in the curve's
            parameter ``u``, the command's ``--derivatives`` (each divided
            by its segment's span; the same as ``t`` where the spans are 1:
            uniform parametrization without knots). A derivative in ``u``
            beyond float32 (knots 1e-300 apart) is a ValueError, in the
            command's words, as the command refuses to write it.
        out: a preallocated C-contiguous float32 (S, D) array for the
            positions (S = ``offsets[-1]``); ValueError when it does not fit,
            or shares memory with ``points`` or ``out_derivatives``.
        backend: ``"auto"`` (the GPU only for a hardware adapter and at
            least ``AUTO_GPU_MIN_SAMPLES`` samples, else the CPU), ``"cpu"``,
            or ``"gpu"`` (any adapter, lavapipe included; RuntimeError
            without one).
        out_derivatives: like ``out``, for the derivatives (only with
            ``derivatives``; TypeError otherwise).
        **spec: the JSON contract's fields (:data:`SPEC_FIELDS`), the same
            for every curve: ``tension=0.5``, ``ends="relaxed"``,
            ``start="not-a-knot"``, ``end={"clamped": [1, 0, 0]}``,
            ``periodic="cyclic"``, ``closed=True``, ``bias``, ``continuity``,
            ``r0``/``r1`` (hermite-local), ``parametrization="centripetal"``,
            ``sampling={"arc_length": 32}`` (a sampling plan, instead of
            ``samples_per_segment``). ``tension``, ``bias`` and
            ``continuity`` may also be 1-D arrays of N numbers, one per
            point (kochanek-bartels: per-point parameters). A field given
            None is left out. ``normal`` is :func:`frames`' alone
            (TypeError here: a tessellation has no frames).

    Returns:
        :class:`Tessellation` ``(positions, derivatives, offsets)``.

    Raises:
        ValueError: an invalid curve (the message names the curve, the
            point and its row of ``points``, e.g. ``curve 3: point 1 has a
            non-finite coordinate 2: NaN (row 17 of points)``; a segment
            that overflows float32, the limit and the rows it runs
            between), counts that do not add up to N, a bad spec field
            (named; a tension that overflows named as such) or ``out``
            array.
        TypeError: points or counts of an unsupported dtype or masked, an
            unknown spec keyword (``normal`` included), a spec value JSON
            has no form for (a Decimal, a complex number, a set) or a
            masked array, a boolean for a field other than ``closed``,
            ``derivatives`` other than False, True, ``"t"`` or ``"u"``, or
            ``out_derivatives`` without ``derivatives``.
        MemoryError: an output (or an ``at`` plan's rows) too large to
            allocate.
        RuntimeError: ``backend="gpu"`` without an adapter, or a GPU
            failure, or in a signal handler that a call on the GPU runs
            (that call holds it; ``"auto"`` is the CPU there).
        KeyboardInterrupt: Ctrl-C during a large call, which stops within
            a fraction of a second (the outputs then hold part of the
            samples).
    """
    if "normal" in spec:
        raise TypeError("normal is the first normal of frames(); tessellate computes no frames (call splajn.frames for them)")
    wanted, in_u = _derivatives(derivatives)
    if out_derivatives is not None and not wanted:
        raise TypeError("out_derivatives was given without derivatives=True (or \"t\" or \"u\")")
    points, counts, n, fields, per_point = _call(points, counts, kind, samples_per_segment, backend, spec)
    # Outputs over one memory would write into each other, and `out` over
    # the points into them: views of one array are refused as borrowed,
    # arrays NumPy made over one buffer (np.frombuffer) only by this.
    # (Each is C-contiguous, so overlapping bounds are shared bytes.)
    for a, b, names in ((out, out_derivatives, "out and out_derivatives"), (out, points, "out and points"), (out_derivatives, points, "out_derivatives and points")):
        if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.flags.c_contiguous and b.flags.c_contiguous and np.may_share_memory(a, b):
            raise ValueError(f"{names} share memory; give each its own array")
    pos, vel, offsets = _splajn.tessellate(points, counts, kind, n, wanted, in_u, out, out_derivatives, backend, fields, per_point)
    return Tessellation(pos, vel, offsets)


def _per_point(name: str, value: Any, n: int) -> np.ndarray:
    """A per-point shape parameter: 1-D, one number for each of the ``n``
    points of all the curves."""
    if isinstance(value, np.ma.MaskedArray):
        raise TypeError(f"{name} is a masked array, whose mask splajn would ignore; pass {name}.filled(...) with the points to match")
    if isinstance(value, (bytes, bytearray, memoryview)):
        raise TypeError(f"{name} is {type(value).__name__}; per-point values are numbers (a list or a 1-D array of {n})")
    try:
        a = np.asarray(value)
    except ValueError:
        raise ValueError(f"{name} must be 1-D, one value per point ({n} values, all curves back to back); this one is ragged") from None
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, one value per point ({n} values, all curves back to back), not of shape {a.shape}")
    if a.dtype.kind not in "iuf":
        # The first value that is not a number, as given (None, a string, a boolean).
        bad = next((k for k, x in enumerate(a.tolist()) if isinstance(x, bool) or not isinstance(x, (int, float))), None)
        if bad is not None:
            raise TypeError(f"{name}[{bad}] is {a.tolist()[bad]!r}; per-point values are numbers")
        a = a.astype(np.float64)
    values = np.ascontiguousarray(a, dtype=np.float64)
    if values.shape[0] != n:
        raise ValueError(f"{name} has {values.shape[0]} values for {n} points (one per point, all curves back to back)")
    if not np.isfinite(values).all():
        k = int(np.argmax(~np.isfinite(values)))
        raise ValueError(f"{name}[{k}] (point {k} of all the curves' points) is not finite: {values[k]}")
    return values


def _call(points: Any, counts: Any, kind: str, samples_per_segment: Optional[int], backend: str, spec: dict) -> tuple:
    """The checked arguments of :func:`tessellate` and :func:`frames`:
    points, counts, samples per segment, the spec fields as JSON, and the
    per-point shape parameters."""
    unknown = sorted(set(spec) - set(SPEC_FIELDS))
    if unknown:
        raise TypeError(f"unknown spec keyword(s) {', '.join(unknown)}; the spec fields are {', '.join(SPEC_FIELDS)}")
    if kind not in KINDS:
        raise ValueError(f"kind {kind!r} is not one of {', '.join(KINDS)}")
    if backend not in _BACKENDS:
        raise ValueError(f"backend {backend!r} is not one of {', '.join(_BACKENDS)}")
    for k, v in spec.items():
        # (None leaves a field out; False did too, whatever the field.)
        if isinstance(v, (bool, np.bool_)) and k != "closed":
            raise TypeError(f"{k} is {v!r}; it is not a yes-or-no field (closed is the only one)")
    if samples_per_segment is None:
        n = 8
    else:
        if spec.get("sampling") is not None:
            raise ValueError('"sampling" and samples_per_segment exclude each other: a sampling plan gives the samples; give one of them')
        if isinstance(samples_per_segment, (bool, np.bool_)):
            raise TypeError(f"samples_per_segment is {samples_per_segment!r}; it is an integer")
        n = operator.index(samples_per_segment)
        if not 1 <= n <= 0xFFFFFFFE:
            # (The last segment has n + 1 samples, and a curve at most 2**32 - 1.)
            raise ValueError(f"samples_per_segment is {n}; it must be from 1 to 2**32 - 2 (a curve of m segments has m·n + 1 samples, at most 2**32 - 1)")
    if isinstance(counts, np.ma.MaskedArray):
        raise TypeError("counts is a masked array, whose mask splajn would ignore; pass counts.compressed() with the points to match")
    points = _points(points)
    per_point = []
    for name in ("tension", "bias", "continuity"):
        value = spec.get(name)
        if value is not None and (isinstance(value, (list, tuple, bytes, bytearray, memoryview, np.ma.MaskedArray)) or np.ndim(value) > 0):
            # One value per point, every curve's back to back (N values).
            per_point.append((name, _per_point(name, value, points.shape[0])))
    counts = _counts(counts)
    if per_point and sum(counts) != points.shape[0]:
        # The values are one per point of `points`: the counts are what
        # miss them (the batch's words, which the slicing by counts hid).
        raise ValueError(f"the point counts add up to {sum(counts)} points, but {points.shape[0]} points were given")
    per = {name for name, _ in per_point}
    fields = {k: _plain(v, f'"{k}"') for k, v in spec.items() if v is not None and k not in per}
    return points, counts, n, json.dumps(fields, allow_nan=False) if fields else None, per_point


class Frames(NamedTuple):
    """What :func:`frames` returns.

    - ``positions``: (S, D) float32, every curve's samples back to back.
    - ``frames``: (S, 3, 3) float32: for each sample the unit tangent, the
      rotation-minimising normal and the binormal (tangent × normal), as
      rows; 2-D curves are framed in the plane z = 0, and 4-D curves in
      their first three coordinates (x, y, z: w is left out, as
      ``splajn eval --frames`` leaves it).
    - ``offsets``: (M + 1,) int64, as in :class:`Tessellation`.
    """

    positions: np.ndarray
    frames: np.ndarray
    offsets: np.ndarray


def frames(
    points: Any,
    counts: Any,
    kind: str = "catmull-rom",
    samples_per_segment: Optional[int] = None,
    backend: str = "auto",
    **spec: Any,
) -> Frames:
    """Tessellates like :func:`tessellate`, with each sample's
    rotation-minimising frame (double reflection, docs/math.md#frames) for
    ribbons, tubes and hair shading: the frames of ``splajn eval
    --frames``, computed on the CPU from the samples, whatever the backend.

    Args:
        points, counts, kind, samples_per_segment, backend: as for :func:`tessellate`.
        **spec: as for :func:`tessellate`, and ``normal``: the first
            normal of every curve, with as many components as the points
            (made perpendicular to its first tangent; by default the axis
            least aligned with it).

    Returns:
        :class:`Frames` ``(positions, frames, offsets)``.

    Raises:
        As :func:`tessellate`; TypeError for its ``out``,
        ``out_derivatives`` and ``derivatives``, which frames does not take.
    """
    taken = sorted(set(spec) & {"out", "out_derivatives", "derivatives"})
    if taken:
        raise TypeError(f"frames takes no {', '.join(taken)}: it returns new arrays of positions and frames (tessellate takes out and derivatives)")
    points, counts, n, fields, per_point = _call(points, counts, kind, samples_per_segment, backend, spec)
    pos, fr, offsets = _splajn.frames(points, counts, kind, n, backend, fields, per_point)
    return Frames(pos, fr.reshape(-1, 3, 3), offsets)


def evaluate(spec: Union[str, bytes, dict], derivatives: Union[bool, str] = False, backend: str = "auto") -> list:
    """Evaluates the JSON contract of ``splajn eval``.

    Args:
        spec: ``{"curves": [CURVE, ...]}`` as a dict or a JSON string (the
            README's contract: points, kind, samples_per_segment and the
            kind's fields, per-point shape parameters included). A field
            given None is JSON's null, an error as in the contract: leave
            the field out for its default.
        derivatives: also return first derivatives, as in :func:`tessellate`:
            ``True`` or ``"t"`` in ``t``, ``"u"`` in ``u`` (those of
            ``splajn eval --derivatives``).
        backend: ``"auto"``, ``"cpu"`` or ``"gpu"``, as in :func:`tessellate`.

    Returns:
        One dict per curve, in input order: ``{"dim": D, "segments": m,
        "positions": (S, D) float32 array}`` (S = m·n + 1 for
        ``samples_per_segment`` n; a sampling plan's own count), plus
        ``"derivatives"`` (the same shape) when asked for: the positions of
        ``splajn eval``, and with ``"u"`` its derivatives; and ``"widths"``,
        (S,) float32, where the curves have ``"widths"``: each sample's,
        interpolated along the points as ``splajn eval --widths`` writes
        them. Curves of one width are views of one array.

    Raises:
        ValueError: a contract violation (the message names the curve, and
            the point or the field; for a dict, without the line and column
            of the JSON made from it), ``"widths"`` the command refuses
            (negative, not one per point, or on some curves only), or a
            derivative in ``u`` beyond float32.
        TypeError: a value JSON has no form for (a Decimal, a set) or a
            masked array, named.
        MemoryError: an output too large to allocate.
        KeyboardInterrupt: Ctrl-C during a large call, as in
            :func:`tessellate`.
    """
    if backend not in _BACKENDS:
        raise ValueError(f"backend {backend!r} is not one of {', '.join(_BACKENDS)}")
    if isinstance(spec, (bytes, bytearray)):
        spec = bytes(spec).decode("utf-8")
    from_dict = not isinstance(spec, str)
    if from_dict:
        spec = json.dumps(_contract(spec), allow_nan=False)
    wanted, in_u = _derivatives(derivatives)
    curves = []
    for dim, segments, pos, vel, widths in _splajn.evaluate(spec, wanted, in_u, backend, from_dict):
        c = {"dim": dim, "segments": segments, "positions": pos}
        if wanted:
            c["derivatives"] = vel
        if widths is not None:
            c["widths"] = widths
        curves.append(c)
    return curves


def _path(path: Any) -> str:
    """``path`` as the str the file functions pass on (bytes decoded as
    :func:`os.fsdecode` decodes them). A NUL byte, which no path holds (a
    file's contents given as its path), is a ValueError that shows only
    the path's start."""
    p = os.fsdecode(path)
    if "\0" in p:
        shown = repr(p[:24]) + (f" … ({len(p)} characters)" if len(p) > 24 else "")
        raise ValueError(f"the path contains a NUL byte, so it names no file: {shown}")
    return p


def read_hair(path: Any) -> dict:
    """Reads a HAIR file (Cem Yuksel's format).

    Returns a dict: ``strand_points`` (M,) uint32 points per strand,
    ``points`` (N, 3) float32, ``thickness`` and ``transparency`` (N,)
    float32 or None, ``colors`` (N, 3) float32 or None, the header's
    ``default_segments``, ``default_thickness``, ``default_transparency``,
    ``default_color`` (3 floats) and ``info`` (88 bytes). ``points`` and
    ``strand_points`` go straight into :func:`tessellate`.

    A device or a pipe is read as a stream, as the command reads one: one
    whose first bytes are not ``HAIR`` (``/dev/zero``) is refused by them.

    Raises:
        OSError: the file cannot be read: the subclass of its errno
            (``FileNotFoundError``, ``PermissionError``, ``IsADirectoryError``
            …), with ``errno`` and ``filename`` set.
        ValueError: the file is not a valid HAIR file (the message names
            the file and says why: ``truncated: the color array needs
            288000 bytes at offset 388128, the file has 676127``), or the
            path holds a NUL byte.
    """
    return _splajn.read_hair(_path(path))


def _numbers(name: str, a: Any) -> np.ndarray:
    """``a`` as an array of numbers: floats or integers, else a TypeError
    naming ``name`` (complex values would lose their imaginary part,
    strings would be parsed), as :func:`tessellate` refuses them."""
    original = np.asarray(a)
    if original.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be a float array, not {original.dtype}")
    return original


def _float32(a: np.ndarray, why: Any) -> np.ndarray:
    """The float32 C-contiguous copy of the numbers ``a``; a value that is
    not a finite float32 (NaN, an infinity, or beyond float32's range) is
    a ValueError that ``why(index, value)`` words."""
    with np.errstate(over="ignore", invalid="ignore"):
        f = np.ascontiguousarray(a, dtype=np.float32)
    if not np.isfinite(f).all():
        at = tuple(int(x) for x in np.argwhere(~np.isfinite(f))[0])
        raise ValueError(why(at, a[at]))
    return f


def _integer(name: str, v: Any) -> int:
    """A u32 header field, an integer (not a bool, a float or a str)."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{name} is {v!r}; it is an integer")
    if not 0 <= int(v) <= 0xFFFFFFFF:
        raise ValueError(f"{name} is {int(v)}; it is from 0 to 2**32 - 1")
    return int(v)


def _number(name: str, v: Any) -> float:
    """An f32 header field: a real number that is a finite float32."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} is {v!r}; it is a number")
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            f = np.float32(v)
    except OverflowError:  # (an int beyond float64)
        f = np.float32(np.inf)
    if not np.isfinite(f):
        # An integer far past float32 by its length (10**400 was its 401 digits).
        shown = f"an integer of {len(str(abs(int(v))))} digits" if isinstance(v, (int, np.integer)) and abs(int(v)) >= 10**20 else v
        raise ValueError(f"{name} is not a finite float32: {shown}")
    return float(f)


def _strand_points(a: Any) -> list:
    """Points per strand as u32s; a HAIR strand holds 1 to 65536 (the
    writer names a strand of 0 or more)."""
    c = _integers(a, "strand_points", "one point count per strand")
    if c.size == 0:
        return []
    bad = (c < 0) | (c > 0xFFFFFFFF)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"strand_points[{i}] is {int(c[i])}; a strand has 1 to 65536 points")
    return c.astype(np.uint32).tolist()


def write_hair(
    path: Any,
    strand_points: Any,
    points: Any,
    thickness: Any = None,
    transparency: Any = None,
    colors: Any = None,
    default_segments: int = 0,
    default_thickness: float = 1.0,
    default_transparency: float = 0.0,
    default_color: Sequence[float] = (1.0, 1.0, 1.0),
    info: bytes = b"",
) -> None:
    """Writes a HAIR file: ``strand_points`` (M,) integer points per strand
    (1 to 65536 each), ``points`` (N, 3), optional per-point ``thickness``,
    ``transparency`` (N,) and ``colors`` (N, 3); the header's defaults
    (``default_segments`` an integer from 0 to 2**32 − 1, the others
    numbers) and up to 88 bytes of ``info``. ``write_hair(path,
    **read_hair(other))`` writes the file back. The arrays are numbers
    (float or integer), converted to float32; every value, the defaults'
    too, must be a finite float32.

    Raises:
        ValueError: lengths that do not match, a strand of 0 or more than
            65536 points, a value that is not a finite float32 (named:
            ``thickness[7] is not a finite float32: nan``, ``point 1 has a
            coordinate 2 that is not a finite float32: 1e+39``,
            ``default_color[1] …``), ``default_segments`` out of range,
            more than 88 bytes of ``info``, or a path holding a NUL byte.
        TypeError: arrays of other dtypes (complex, strings), a
            ``default_segments`` that is not an integer, defaults that are
            not numbers, ``info`` that is not bytes.
        OSError: the file cannot be written, as for :func:`write_bin`.

    The file is written as the command writes ``-o`` (see
    :func:`write_bin`): whole or not at all, a link's target, an existing
    file's mode and owner kept, a read-only one refused, a device or a
    pipe written into.
    """
    sp = _strand_points(strand_points)
    given = _numbers("points", points)
    if given.ndim != 2 or given.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), not of shape {given.shape}")
    n = given.shape[0]
    if sum(sp) != n:
        raise ValueError(f"strand_points add up to {sum(sp)} points; points has {n}")
    pts = _float32(given, lambda at, v: f"point {at[0]} has a coordinate {at[1]} that is not a finite float32: {v}")

    def per_point(name: str, a: Any, width: int) -> Any:
        if a is None:
            return None
        a = _numbers(name, a)
        want = (n,) if width == 1 else (n, width)
        if a.shape != want:
            raise ValueError(f"{name} has shape {a.shape}; this file needs {want}")
        return _float32(a, lambda at, v: f"{name}[{', '.join(map(str, at))}] is not a finite float32: {v}")

    arrays = [per_point("thickness", thickness, 1), per_point("transparency", transparency, 1), per_point("colors", colors, 3)]
    segments = _integer("default_segments", default_segments)
    defaults = [_number("default_thickness", default_thickness), _number("default_transparency", default_transparency)]
    try:
        color = list(default_color)
    except TypeError:
        raise TypeError(f"default_color is {default_color!r}; it takes 3 numbers") from None
    if len(color) != 3:
        raise ValueError(f"default_color takes 3 numbers, not {len(color)}")
    color = [_number(f"default_color[{i}]", c) for i, c in enumerate(color)]
    if not isinstance(info, (bytes, bytearray, memoryview)):
        hint = f": {info!r}.encode()" if isinstance(info, str) else ""
        raise TypeError(f"info is {info!r} ({type(info).__name__}); it is bytes, up to 88 of them{hint}")
    _splajn.write_hair(_path(path), sp, pts, *arrays, segments, *defaults, color, bytes(info))


#: The blocks of a bin file's curve, in the file's order: (flag bit, name); the positions are always there.
_BIN_BLOCKS = ((0, "positions"), (1, "derivatives"), (8, "second derivatives"), (16, "frames"), (4, "widths"))


def _bin_layout(curves: int, table: np.ndarray, flags: int) -> tuple:
    """The bin file's blocks, ``[(name, bytes of each curve's), ...]`` in
    the order of a curve's, and where each curve ends (the file's size at
    the last)."""
    number = 8 if flags & 2 else 4
    dims = table[:, 0].astype(np.uint64)
    samples = table[:, 1].astype(np.uint64)
    blocks = []
    for bit, name in _BIN_BLOCKS:
        if bit == 0 or flags & bit:
            per_sample = 36 if bit == 16 else number if bit == 4 else number * dims
            blocks.append((name, samples * per_sample))
    per_curve = sum(b for _, b in blocks) if curves else np.zeros(0, np.uint64)
    ends = 16 + 8 * curves + np.cumsum(per_curve, dtype=np.uint64)
    return blocks, ends


def _bin_truncated(length: int, curves: int, layout: tuple) -> Optional[str]:
    """Why a bin file of ``length`` bytes is truncated: the first block
    that runs past its end, or None where it holds them all."""
    blocks, ends = layout
    if not curves or int(ends[-1]) <= length:
        return None
    c = int(np.searchsorted(ends, length, side="right"))
    at = int(ends[c - 1]) if c else 16 + 8 * curves
    for name, sizes in blocks:
        need = int(sizes[c])
        if at + need > length:
            return f"truncated: curve {c}'s {name} need {need} bytes at offset {at}, the file has {length}"
        at += need
    raise AssertionError("curve {c} ends past the file, so one of its blocks does")


def _read_up_to(f: Any, n: int, out: Optional[bytearray] = None) -> bytearray:
    """``out`` (or a new bytearray) with up to ``n`` more bytes of the file
    ``f``, fewer only where it ends first: read in parts, so that a size
    said too large costs only what arrives."""
    out = bytearray() if out is None else out
    end = len(out) + n
    while len(out) < end:
        part = f.read(min(end - len(out), 64 << 20))
        if not part:
            break
        out += part
    return out


def read_bin(data: Union[bytes, "os.PathLike[str]", str]) -> list:
    """Parses the ``bin`` output of ``splajn eval --format bin`` (layout in
    the repository's docs/formats.md#bin): a path, or the file's contents
    as bytes (bytes are never a path here). Returns one dict per curve,
    ``{"positions": (s, D) float32}`` plus ``"derivatives"`` when the file
    has them, ``"second_derivatives"`` with ``--derivatives 2`` (flag
    bit 3), ``"frames"`` (s, 3, 3) with ``--frames`` (flag bit 4: tangent,
    normal and binormal of each sample), ``"widths"`` (s,) when it has
    widths (``--widths``, flag bit 2); float64 arrays when the file is f64
    (``--precision f64``, flag bit 1). The arrays of bytes given are
    read-only views of them.

    A device or a pipe is read as a stream, only as far as its header
    says: one whose first bytes are not ``SPLJ`` (``/dev/zero``) is
    refused by them.

    Raises:
        ValueError: not a bin file, or one the format does not allow: a
            truncation (``truncated: curve 3's derivatives need 1200 bytes
            at offset 5000, the file has 5600``), a width other than 2, 3
            or 4, unknown flag bits, f64 with frames (bits 1 and 4, never
            set together), bytes after the samples; a path holding a NUL
            byte. A file's errors start with its path.
        OSError: the file cannot be read.
    """
    if isinstance(data, (bytes, bytearray, memoryview)):
        return _parse_bin(bytes(data), None)
    path = _path(data)
    with open(path, "rb") as f:
        try:
            return _parse_bin(f, os.fstat(f.fileno()))
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None


def _parse_bin(src: Any, st: Any) -> list:
    """:func:`read_bin` of the bytes ``src``, or of the open file ``src``
    (``st`` its status): a regular file is checked against its size before
    its samples are read, a stream is read as far as its header says."""
    given = isinstance(src, bytes)
    at = 0

    def take(n: int) -> bytes:
        nonlocal at
        b = src[at : at + n] if given else _read_up_to(src, n)
        at += len(b)
        return b

    magic = take(4)
    if magic != b"SPLJ"[: len(magic)]:
        hint = "; read_bin reads bytes as a file's contents, not as a path (give a path as a str or a pathlib.Path)" if given else ""
        raise ValueError(f"not a splajn bin file (the magic is not SPLJ){hint}")
    header = magic + take(12)
    if len(header) < 16:
        raise ValueError(f"truncated: the header needs 16 bytes at offset 0, the file has {at}")
    version, curves, flags = (int(x) for x in np.frombuffer(header, "<u4", 3, 4))
    if version != 1:
        raise ValueError(f"bin version {version}; this reader knows version 1")
    if flags & ~31:
        raise ValueError(f"bin flags {flags:#x} have bits this reader does not know")
    if flags & 2 and flags & 16:
        raise ValueError(f"bin flags {flags:#x} set both f64 (bit 1) and frames (bit 4), which the format never sets together")
    rows = take(8 * curves)
    if len(rows) < 8 * curves:
        raise ValueError(f"truncated: the table of {curves} curve{'' if curves == 1 else 's'} needs {8 * curves} bytes at offset 16, the file has {at}")
    table = np.frombuffer(rows, "<u4").reshape(-1, 2)
    bad = (table[:, 0] < 2) | (table[:, 0] > 4)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"curve {i} has width {int(table[i, 0])}; the bin format's widths are 2, 3 or 4")
    layout = _bin_layout(curves, table, flags)
    size = int(layout[1][-1]) if curves else at
    regular = not given and stat.S_ISREG(st.st_mode)
    # Bytes, and a regular file by its size, are checked before any is read.
    why = _bin_truncated(len(src) if given else st.st_size if regular else size, curves, layout)
    if why:
        raise ValueError(why)
    if given:
        data = src
    elif regular:
        # Read into the array's memory: one copy of the samples.
        data = bytearray(size)
        data[:at] = header + rows
        view = memoryview(data)
        while at < size:
            n = src.readinto(view[at:])
            if not n:
                break
            at += n
        view.release()
        del data[at:]
    else:
        data = _read_up_to(src, size - at, header + rows)
    if not given:
        why = _bin_truncated(len(data), curves, layout)  # a stream's end, or a file that shrank
        if why:
            raise ValueError(why)
    if given or regular:
        extra = (len(src) if given else st.st_size) - size
        if extra > 0:
            raise ValueError(f"bin file has {extra} bytes after its samples")
    elif src.read(1):
        raise ValueError("bin stream has bytes after its samples")
    number, width = ("<f8", 8) if flags & 2 else ("<f4", 4)
    at = 16 + 8 * curves
    out = []
    keys = ["positions"] + (["derivatives"] if flags & 1 else []) + (["second_derivatives"] if flags & 8 else [])
    for dim, samples in table.tolist():
        c = {}
        for key in keys:
            c[key] = np.frombuffer(data, number, samples * dim, at).reshape(samples, dim)
            at += width * samples * dim
        if flags & 16:
            c["frames"] = np.frombuffer(data, "<f4", samples * 9, at).reshape(samples, 3, 3)
            at += 4 * samples * 9
        if flags & 4:
            c["widths"] = np.frombuffer(data, number, samples, at)
            at += width * samples
        out.append(c)
    return out


def _bin_offsets(offsets: Any, samples: int) -> np.ndarray:
    """The offsets of a :class:`Tessellation` checked against its
    ``samples``: M + 1 integers from 0 to the samples, never decreasing,
    each curve's count a u32."""
    o = np.asarray(offsets)
    if o.ndim != 1:
        raise ValueError(f"offsets must be 1-D, not of shape {o.shape}")
    if o.size == 0:
        raise ValueError("offsets is empty; it holds M + 1 entries, each curve's first sample and the total ([0] for no curves)")
    if not np.issubdtype(o.dtype, np.integer):
        raise TypeError(f"offsets must be integers, not {o.dtype}")
    if o.dtype == np.uint64 and o.max() > np.iinfo(np.int64).max:
        raise ValueError(f"offsets end at {int(o[-1])}; positions has {samples} samples")
    o = o.astype(np.int64)
    if o[0] != 0:
        raise ValueError(f"offsets[0] is {int(o[0])}; the offsets start at 0")
    counts = np.diff(o)
    if (counts < 0).any():
        i = int(np.argmax(counts < 0)) + 1
        raise ValueError(f"offsets[{i}] is {int(o[i])}, below offsets[{i - 1}] ({int(o[i - 1])}); the offsets do not decrease")
    if o[-1] != samples:
        raise ValueError(f"offsets end at {int(o[-1])}; positions has {samples} samples")
    if len(counts) > 0xFFFFFFFF:
        raise ValueError(f"{len(counts)} curves do not fit the bin format's u32 count")
    if (counts > 0xFFFFFFFF).any():
        i = int(np.argmax(counts > 0xFFFFFFFF))
        raise ValueError(f"curve {i} has {int(counts[i])} samples; the bin format counts them in a u32")
    return o


def _bin_block(name: str, a: Any, shape: tuple, offsets: np.ndarray, what: str) -> np.ndarray:
    """A block of :func:`write_bin`'s samples as little-endian float32
    rows, one per sample; ``shape`` is what it must have (checked by the
    caller where it says so itself), and a value that is not a finite
    float32 is a ValueError naming the curve, the sample and the row
    (``what``: "coordinate" or "number")."""
    given = np.asarray(a)
    if given.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be a float array, not {given.dtype}")
    with np.errstate(over="ignore", invalid="ignore"):
        f = np.ascontiguousarray(given, dtype="<f4")
    bad = ~np.isfinite(f)
    if bad.any():
        at = tuple(int(x) for x in np.argwhere(bad)[0])
        row = at[0]
        curve = int(np.searchsorted(offsets, row, side="right")) - 1
        value = given[at]
        where = f"[{', '.join(map(str, at[1:]))}]" if len(at) > 2 else str(at[1])
        beyond = " (beyond float32)" if np.isfinite(value) else ""
        raise ValueError(f"curve {curve}: sample {row - int(offsets[curve])} (row {row} of {name}) has a non-finite {what} {where}: {value}{beyond}")
    return f.reshape(len(f), -1) if len(f) else f.reshape(0, int(np.prod(f.shape[1:])))


def write_bin(path: Any, t: Union[Tessellation, Frames]) -> dict:
    """Writes a :class:`Tessellation` (positions, and derivatives if it
    has them) or a :class:`Frames` (positions and frames) in the ``bin``
    format of ``splajn eval --format bin``, and returns ``{"bytes": n,
    "sha256": hex}`` of what was written (the checksum of ``--manifest``,
    as ``sha256sum`` prints it).

    The positions are the command's bytes for the same curves, and a
    :class:`Frames`'s file is that of ``--frames`` (flag bit 4). Derivatives
    are written as the tessellation holds them: those of
    ``derivatives="u"`` are the command's bytes; those in ``t``
    (``derivatives=True``) are too for uniform curves, but not under knots
    or a non-uniform parametrization, where the command's are in ``u``.

    The file is written as the command writes ``-o`` (one implementation,
    the crate's ``splajn::io::output_file``): whole or not at all, into an
    unnamed file (or a hidden ``.NAME.splajn-PID-N.tmp``) beside it,
    renamed over it when complete, so a reader never sees part of it and a
    failure leaves an existing file as it was. A symbolic link's target is
    written and the link kept; an existing file keeps its mode (and, where
    the process may, its owner); one the process may not write
    (read-only) is refused, as the shell's ``>`` refuses it; a device, a
    pipe or a socket (``/dev/null``, a FIFO) is written into, never
    replaced.

    Raises:
        TypeError: ``t`` is neither a Tessellation nor a Frames, or holds
            arrays that are not numbers.
        ValueError: ``t`` is inconsistent (offsets that do not start at 0,
            decrease or do not end at the samples; positions that are not
            (S, D) with D = 2, 3 or 4; derivatives or frames of another
            shape), holds a value that is not a finite float32 (named by
            curve, sample and row), or the path holds a NUL byte. Nothing
            is written then.
        OSError: the file cannot be written: the subclass of its errno
            (``PermissionError`` for a read-only file, ``IsADirectoryError``,
            ``FileNotFoundError`` …), its ``filename`` the path given.
    """
    if not isinstance(t, (Tessellation, Frames)):
        raise TypeError(f"write_bin takes a Tessellation or a Frames, not {type(t).__name__}")
    given = _numbers("positions", t.positions)
    if given.ndim != 2:
        raise ValueError(f"positions must be 2-D, (S, D) with D = 2, 3 or 4, not of shape {given.shape}")
    samples, dim = given.shape
    if dim not in (2, 3, 4):
        raise ValueError(f"positions have {dim} component{'' if dim == 1 else 's'}; the bin format holds 2, 3 or 4")
    offsets = _bin_offsets(t.offsets, samples)
    flags = 0
    extra = []
    if isinstance(t, Frames):
        fr = _numbers("frames", t.frames)
        if fr.shape != (samples, 3, 3):
            raise ValueError(f"frames have shape {fr.shape}; positions have {samples} samples, which need {(samples, 3, 3)}")
        flags |= 16
        extra.append(("frames", fr, "number"))
    elif t.derivatives is not None:
        der = _numbers("derivatives", t.derivatives)
        if der.shape != given.shape:
            raise ValueError(f"derivatives have shape {der.shape}; positions have {given.shape}")
        flags |= 1
        extra.append(("derivatives", der, "coordinate"))
    blocks = [_bin_block("positions", given, given.shape, offsets, "coordinate")]
    blocks += [_bin_block(name, a, a.shape, offsets, what) for name, a, what in extra]
    curves = len(offsets) - 1
    table = np.empty((curves, 2), "<u4")
    table[:, 0] = dim
    table[:, 1] = np.diff(offsets)
    header = b"SPLJ" + np.array([1, curves, flags], "<u4").tobytes() + table.tobytes()
    n, sha256 = _splajn.write_bin(_path(path), header, [b.view(np.uint8) for b in blocks], offsets.tolist())
    return {"bytes": n, "sha256": sha256}


def gpu_adapters() -> list:
    """The adapters wgpu finds: ``(name, device type, backend)`` each."""
    return _splajn.gpu_adapters()


#: ``backend="auto"`` uses the GPU only from this many samples on.
AUTO_GPU_MIN_SAMPLES: int = _splajn.AUTO_GPU_MIN_SAMPLES
