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
import tempfile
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
]

#: The spline kinds of the contract.
KINDS = ("hermite", "hermite-local", "cardinal", "catmull-rom", "kochanek-bartels")

#: The JSON contract's fields that :func:`tessellate` takes as keywords
#: (one value for every curve of the call).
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


def _counts(counts: Any) -> list:
    c = np.asarray(counts)
    if c.ndim != 1:
        raise ValueError(f"counts must be 1-D (one point count per curve), not of shape {c.shape}")
    if c.size == 0:
        return []
    if not np.issubdtype(c.dtype, np.integer):
        raise TypeError(f"counts must be integers, not {c.dtype}")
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
    naming where it is (``where``, e.g. ``"end"`` gives ``"end"["clamped"][1]``)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, dict):
        return {k: _plain(v, f'{where}["{k}"]') for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where} is not finite: {value}")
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
                p = np.asarray(points, dtype=np.float64)
            except (TypeError, ValueError):
                p = None  # ragged or not numbers: the contract's parser says why
            if p is not None and p.ndim == 2 and not np.isfinite(p).all():
                row, axis = (int(x) for x in np.argwhere(~np.isfinite(p))[0])
                raise ValueError(f"curve {i}: point {row} has a non-finite coordinate {axis}: {p[row, axis]}")
        out["curves"].append({k: _plain(v, f'curve {i}: "{k}"') for k, v in curve.items()})
    return out


def tessellate(
    points: Any,
    counts: Any,
    kind: str = "catmull-rom",
    samples_per_segment: int = 8,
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
        samples_per_segment: n >= 1; a curve of m segments gives m·n + 1 samples.
        derivatives: also return first derivatives: ``True`` or ``"t"`` in
            ``t`` (the segment's own parameter), ``"u"`` in the curve's
            parameter ``u``, the command's ``--derivatives`` (each divided
            by its segment's span; the same as ``t`` where the spans are 1:
            uniform parametrization without knots).
        out: a preallocated C-contiguous float32 (S, D) array for the
            positions (S = ``offsets[-1]``); ValueError when it does not fit.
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
            ``sampling={"arc_length": 32}`` (a sampling plan, which then
            replaces ``samples_per_segment``). ``tension``, ``bias`` and
            ``continuity`` may also be arrays of N values, one per point
            (kochanek-bartels: per-point parameters).

    Returns:
        :class:`Tessellation` ``(positions, derivatives, offsets)``.

    Raises:
        ValueError: an invalid curve (the message names the curve, the
            point and its row of ``points``, e.g. ``curve 3: point 1 has a
            non-finite coordinate 2: NaN (row 17 of points)``), counts that
            do not add up to N, a bad spec field or ``out`` array.
        TypeError: points or counts of an unsupported dtype, an unknown
            spec keyword, ``derivatives`` other than False, True, ``"t"``
            or ``"u"``, or ``out_derivatives`` without ``derivatives``.
        RuntimeError: ``backend="gpu"`` without an adapter, or a GPU failure.
    """
    wanted, in_u = _derivatives(derivatives)
    if out_derivatives is not None and not wanted:
        raise TypeError("out_derivatives was given without derivatives=True (or \"t\" or \"u\")")
    points, counts, n, fields, per_point = _call(points, counts, kind, samples_per_segment, backend, spec)
    pos, vel, offsets = _splajn.tessellate(points, counts, kind, n, wanted, in_u, out, out_derivatives, backend, fields, per_point)
    return Tessellation(pos, vel, offsets)


def _call(points: Any, counts: Any, kind: str, samples_per_segment: int, backend: str, spec: dict) -> tuple:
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
    if isinstance(samples_per_segment, (bool, np.bool_)):
        raise TypeError(f"samples_per_segment is {samples_per_segment!r}; it is an integer")
    n = operator.index(samples_per_segment)
    if not 1 <= n <= 0xFFFFFFFF:
        raise ValueError(f"samples_per_segment is {n}; it must be from 1 to 2**32 - 1")
    per_point = []
    for name in ("tension", "bias", "continuity"):
        value = spec.get(name)
        if value is not None and np.ndim(value) > 0:
            # One value per point, every curve's back to back (N values).
            per_point.append((name, np.ascontiguousarray(value, dtype=np.float64).ravel()))
    per = {name for name, _ in per_point}
    for name, values in per_point:
        if not np.isfinite(values).all():
            k = int(np.argmax(~np.isfinite(values)))
            raise ValueError(f"{name}[{k}] (point {k} of all the curves' points) is not finite: {values[k]}")
    fields = {k: _plain(v, f'"{k}"') for k, v in spec.items() if v is not None and v is not False and k not in per}
    return _points(points), _counts(counts), n, json.dumps(fields, allow_nan=False) if fields else None, per_point


class Frames(NamedTuple):
    """What :func:`frames` returns.

    - ``positions``: (S, D) float32, every curve's samples back to back.
    - ``frames``: (S, 3, 3) float32: for each sample the unit tangent, the
      rotation-minimising normal and the binormal (tangent × normal), as
      rows; 2-D curves are framed in the plane z = 0.
    - ``offsets``: (M + 1,) int64, as in :class:`Tessellation`.
    """

    positions: np.ndarray
    frames: np.ndarray
    offsets: np.ndarray


def frames(
    points: Any,
    counts: Any,
    kind: str = "catmull-rom",
    samples_per_segment: int = 8,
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
    """
    points, counts, n, fields, per_point = _call(points, counts, kind, samples_per_segment, backend, spec)
    pos, fr, offsets = _splajn.frames(points, counts, kind, n, backend, fields, per_point)
    return Frames(pos, fr.reshape(-1, 3, 3), offsets)


def evaluate(spec: Union[str, bytes, dict], derivatives: Union[bool, str] = False, backend: str = "auto") -> list:
    """Evaluates the JSON contract of ``splajn eval``.

    Args:
        spec: ``{"curves": [CURVE, ...]}`` as a dict or a JSON string (the
            README's contract: points, kind, samples_per_segment and the
            kind's fields, per-point shape parameters included).
        derivatives: also return first derivatives, as in :func:`tessellate`:
            ``True`` or ``"t"`` in ``t``, ``"u"`` in ``u`` (those of
            ``splajn eval --derivatives``).
        backend: ``"auto"``, ``"cpu"`` or ``"gpu"``, as in :func:`tessellate`.

    Returns:
        One dict per curve, in input order: ``{"dim": D, "segments": m,
        "positions": (S, D) float32 array}`` (S = m·n + 1 for
        ``samples_per_segment`` n; a sampling plan's own count), plus
        ``"derivatives"`` (the same shape) when asked for: the positions of
        ``splajn eval``, and with ``"u"`` its derivatives. Curves of one
        width are views of one array.

    Raises:
        ValueError: a contract violation (the message names the curve, and
            the point or the field).
    """
    if backend not in _BACKENDS:
        raise ValueError(f"backend {backend!r} is not one of {', '.join(_BACKENDS)}")
    if isinstance(spec, bytes):
        spec = spec.decode("utf-8")
    if not isinstance(spec, str):
        spec = json.dumps(_contract(spec), allow_nan=False)
    wanted, in_u = _derivatives(derivatives)
    curves = []
    for dim, segments, pos, vel in _splajn.evaluate(spec, wanted, in_u, backend):
        c = {"dim": dim, "segments": segments, "positions": pos}
        if wanted:
            c["derivatives"] = vel
        curves.append(c)
    return curves


def read_hair(path: Any) -> dict:
    """Reads a HAIR file (Cem Yuksel's format).

    Returns a dict: ``strand_points`` (M,) uint32 points per strand,
    ``points`` (N, 3) float32, ``thickness`` and ``transparency`` (N,)
    float32 or None, ``colors`` (N, 3) float32 or None, the header's
    ``default_segments``, ``default_thickness``, ``default_transparency``,
    ``default_color`` (3 floats) and ``info`` (88 bytes). ``points`` and
    ``strand_points`` go straight into :func:`tessellate`.

    Raises:
        OSError: the file cannot be read.
        ValueError: the file is not a valid HAIR file (the message says why).
    """
    return _splajn.read_hair(os.fsdecode(path))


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
    """Writes a HAIR file: ``strand_points`` (M,) points per strand (1 to
    65536 each), ``points`` (N, 3), optional per-point ``thickness``,
    ``transparency`` (N,) and ``colors`` (N, 3); the header's defaults and
    up to 88 bytes of ``info``. ``write_hair(path, **read_hair(other))``
    writes the file back. Arrays are converted to float32.

    Raises:
        ValueError: lengths that do not match, a strand of 0 or more
            than 65536 points, or a point that is not a finite float32.
        OSError: the file cannot be written.

    The file is written whole or not at all (a hidden file beside it,
    renamed over it when complete): a failure leaves an existing file as
    it was.
    """
    sp = _counts(strand_points)
    with np.errstate(over="ignore"):  # (values beyond float32 are refused below)
        pts = np.ascontiguousarray(points, dtype=np.float32)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), not of shape {pts.shape}")
    n = pts.shape[0]
    if sum(sp) != n:
        raise ValueError(f"strand_points add up to {sum(sp)} points; points has {n}")
    if not np.isfinite(pts).all():
        # (float64 values beyond float32's range become infinities here.)
        row, axis = (int(x) for x in np.argwhere(~np.isfinite(pts))[0])
        raise ValueError(f"point {row} has a coordinate {axis} that is not a finite float32: {np.asarray(points)[row, axis]}")

    def per_point(name: str, a: Any, width: int) -> Any:
        if a is None:
            return None
        a = np.ascontiguousarray(a, dtype=np.float32)
        want = (n,) if width == 1 else (n, width)
        if a.shape != want:
            raise ValueError(f"{name} has shape {a.shape}; this file needs {want}")
        return a

    color = [float(c) for c in default_color]
    if len(color) != 3:
        raise ValueError("default_color takes 3 numbers")
    _splajn.write_hair(
        os.fsdecode(path),
        sp,
        pts,
        per_point("thickness", thickness, 1),
        per_point("transparency", transparency, 1),
        per_point("colors", colors, 3),
        int(default_segments),
        float(default_thickness),
        float(default_transparency),
        color,
        bytes(info),
    )


def read_bin(data: Union[bytes, "os.PathLike[str]", str]) -> list:
    """Parses the ``bin`` output of ``splajn eval --format bin`` (layout in
    ``src/io/encode.rs``): a path or the bytes. Returns one dict per curve,
    ``{"positions": (s, D) float32}`` plus ``"derivatives"`` when the file
    has them, ``"second_derivatives"`` with ``--derivatives 2`` (flag
    bit 3), ``"frames"`` (s, 3, 3) with ``--frames`` (flag bit 4: tangent,
    normal and binormal of each sample), ``"widths"`` (s,) when it has widths (``--widths``, flag
    bit 2); float64 arrays when the file is f64 (``--precision f64``,
    flag bit 1)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        with open(data, "rb") as f:
            data = f.read()
    data = bytes(data)
    if data[:4] != b"SPLJ":
        raise ValueError("not a splajn bin file (the magic is not SPLJ)")
    version, curves, flags = (int(x) for x in np.frombuffer(data, "<u4", 3, 4))
    if version != 1:
        raise ValueError(f"bin version {version}; this reader knows version 1")
    table = np.frombuffer(data, "<u4", 2 * int(curves), 16).reshape(-1, 2)
    at = 16 + 8 * int(curves)
    if flags & ~31:
        raise ValueError(f"bin flags {flags:#x} have bits this reader does not know")
    number, size = ("<f8", 8) if flags & 2 else ("<f4", 4)
    out = []
    for dim, samples in table.tolist():
        c = {}
        keys = ["positions"] + (["derivatives"] if flags & 1 else []) + (["second_derivatives"] if flags & 8 else [])
        for key in keys:
            c[key] = np.frombuffer(data, number, samples * dim, at).reshape(samples, dim)
            at += size * samples * dim
        if flags & 16:
            c["frames"] = np.frombuffer(data, "<f4", samples * 9, at).reshape(samples, 3, 3)
            at += 4 * samples * 9
        if flags & 4:
            c["widths"] = np.frombuffer(data, number, samples, at)
            at += size * samples
        out.append(c)
    if at != len(data):
        raise ValueError(f"bin file has {len(data) - at} bytes after its samples")
    return out


def write_bin(path: Any, t: Tessellation) -> dict:
    """Writes a :class:`Tessellation` in the ``bin`` format of ``splajn eval
    --format bin``, and returns ``{"bytes": n, "sha256": hex}`` of what was
    written (the checksum of ``--manifest``, as ``sha256sum`` prints it).

    The positions are the command's bytes for the same curves. Derivatives
    are written as the tessellation holds them: those of
    ``derivatives="u"`` are the command's bytes; those in ``t``
    (``derivatives=True``) are too for uniform curves, but not under knots
    or a non-uniform parametrization, where the command's are in ``u``.

    The file is written whole or not at all: into a hidden file beside
    ``path``, renamed over it when complete (as the command writes its
    output), so a reader never sees part of it and a failure leaves an
    existing file as it was.
    """
    import hashlib

    pos = np.ascontiguousarray(t.positions, dtype="<f4")
    der = None if t.derivatives is None else np.ascontiguousarray(t.derivatives, dtype="<f4")
    off = np.asarray(t.offsets, dtype=np.int64)
    curves = len(off) - 1
    dim = pos.shape[1] if pos.ndim == 2 else 0
    table = np.empty((curves, 2), "<u4")
    table[:, 0] = dim
    table[:, 1] = np.diff(off)
    h = hashlib.sha256()
    n = 0
    path = os.fsdecode(path)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=os.path.dirname(path) or ".")
    try:
        with os.fdopen(fd, "wb") as f:

            def put(b: Any) -> None:
                nonlocal n
                if b.size == 0 if isinstance(b, np.ndarray) else len(b) == 0:
                    return  # (an empty array has no byte view)
                mv = memoryview(b).cast("B")
                f.write(mv)
                h.update(mv)
                n += len(mv)

            put(b"SPLJ" + np.array([1, curves, 0 if der is None else 1], "<u4").tobytes())
            put(table.tobytes())
            if der is None:
                # Positions of every curve back to back: one write.
                put(pos)
            else:
                for i in range(curves):
                    put(pos[off[i] : off[i + 1]])
                    put(der[off[i] : off[i + 1]])
            f.flush()
            os.fsync(f.fileno())
        # mkstemp's file is private (0600); the output gets the usual mode.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return {"bytes": n, "sha256": h.hexdigest()}


def _umask() -> int:
    """The process's umask, read without changing it (``os.umask`` sets it,
    which would race with other threads creating files)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    return 0o022


def gpu_adapters() -> list:
    """The adapters wgpu finds: ``(name, device type, backend)`` each."""
    return _splajn.gpu_adapters()


#: ``backend="auto"`` uses the GPU only from this many samples on.
AUTO_GPU_MIN_SAMPLES: int = _splajn.AUTO_GPU_MIN_SAMPLES
