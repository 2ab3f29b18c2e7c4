"""Type stubs of splajn (docstrings in splajn/__init__.py)."""

import os
from typing import Any, Dict, List, Literal, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Kind = Literal["hermite", "hermite-local", "cardinal", "catmull-rom", "kochanek-bartels"]
Backend = Literal["auto", "cpu", "gpu"]
End = Union[Literal["natural", "quadratic", "not-a-knot", "bessel"], Dict[Literal["clamped", "second", "third"], Sequence[float]]]
End1 = Union[Literal["open", "duplicate", "reflected", "relaxed", "bessel"], Dict[Literal["clamped"], Sequence[float]]]
# The ends of cardinal, Catmull–Rom and Kochanek–Bartels curves: one for
# both, the clamped tangents of both, or each end its own.
Ends = Union[Literal["open", "duplicate", "reflected", "relaxed", "bessel"], Dict[Literal["clamped"], Dict[Literal["start", "end"], Sequence[float]]], Dict[Literal["start", "end"], End1]]
Derivatives = Union[bool, Literal["t", "u"]]
PathLike = Union[str, bytes, "os.PathLike[str]", "os.PathLike[bytes]"]

KINDS: Tuple[str, ...]
SPEC_FIELDS: Tuple[str, ...]
AUTO_GPU_MIN_SAMPLES: int

class Tessellation(NamedTuple):
    positions: npt.NDArray[np.float32]
    derivatives: Optional[npt.NDArray[np.float32]]
    offsets: npt.NDArray[np.int64]

def tessellate(
    points: npt.ArrayLike,
    counts: npt.ArrayLike,
    kind: Kind = "catmull-rom",
    # 8 when None; not with sampling.
    samples_per_segment: Optional[int] = None,
    derivatives: Derivatives = False,
    out: Optional[npt.NDArray[np.float32]] = None,
    backend: Backend = "auto",
    *,
    out_derivatives: Optional[npt.NDArray[np.float32]] = None,
    start: Optional[End] = None,
    end: Optional[End] = None,
    periodic: Optional[Literal["cyclic", "acyclic"]] = None,
    closed: bool = False,
    r0: Optional[Sequence[float]] = None,
    r1: Optional[Sequence[float]] = None,
    tension: Optional[Union[float, npt.ArrayLike]] = None,
    bias: Optional[Union[float, npt.ArrayLike]] = None,
    continuity: Optional[Union[float, npt.ArrayLike]] = None,
    ends: Optional[Ends] = None,
    parametrization: Optional[Union[Literal["uniform", "centripetal", "chordal"], Dict[Literal["alpha"], float]]] = None,
    knots: Optional[Sequence[float]] = None,
    sampling: Optional[Dict[str, Any]] = None,
) -> Tessellation: ...

class Frames(NamedTuple):
    positions: npt.NDArray[np.float32]
    frames: npt.NDArray[np.float32]
    offsets: npt.NDArray[np.int64]

def frames(
    points: npt.ArrayLike,
    counts: npt.ArrayLike,
    kind: Kind = "catmull-rom",
    samples_per_segment: Optional[int] = None,
    backend: Backend = "auto",
    *,
    start: Optional[End] = None,
    end: Optional[End] = None,
    periodic: Optional[Literal["cyclic", "acyclic"]] = None,
    closed: bool = False,
    r0: Optional[Sequence[float]] = None,
    r1: Optional[Sequence[float]] = None,
    tension: Optional[Union[float, npt.ArrayLike]] = None,
    bias: Optional[Union[float, npt.ArrayLike]] = None,
    continuity: Optional[Union[float, npt.ArrayLike]] = None,
    ends: Optional[Ends] = None,
    parametrization: Optional[Union[Literal["uniform", "centripetal", "chordal"], Dict[Literal["alpha"], float]]] = None,
    knots: Optional[Sequence[float]] = None,
    sampling: Optional[Dict[str, Any]] = None,
    normal: Optional[Sequence[float]] = None,
) -> Frames: ...
def evaluate(spec: Union[str, bytes, Dict[str, Any]], derivatives: Derivatives = False, backend: Backend = "auto") -> List[Dict[str, Any]]: ...
def read_hair(path: PathLike) -> Dict[str, Any]: ...
# Raises OSError subclasses (FileNotFoundError, PermissionError …) with errno and filename.
def write_hair(
    path: PathLike,
    strand_points: npt.ArrayLike,
    points: npt.ArrayLike,
    thickness: Optional[npt.ArrayLike] = None,
    transparency: Optional[npt.ArrayLike] = None,
    colors: Optional[npt.ArrayLike] = None,
    default_segments: int = 0,
    default_thickness: float = 1.0,
    default_transparency: float = 0.0,
    default_color: Sequence[float] = (1.0, 1.0, 1.0),
    info: Union[bytes, bytearray, memoryview] = b"",
) -> None: ...
# bytes are the file's contents here, not a path. f64 files give float64 arrays.
def read_bin(data: Union[bytes, bytearray, memoryview, str, "os.PathLike[str]"]) -> List[Dict[str, Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]]]: ...
# A Tessellation (positions, derivatives if any) or a Frames (positions and frames, as --frames).
def write_bin(path: PathLike, t: Union[Tessellation, Frames]) -> Dict[str, Any]: ...
def gpu_adapters() -> List[Tuple[str, str, str]]: ...
