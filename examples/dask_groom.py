#!/usr/bin/env python3
"""Tessellate a large .hair groom on a Dask cluster: one output shard per
range of strands, plus a manifest.

Each task evaluates strands START … START+COUNT−1 with ``splajn.tessellate``
and writes them as one ``bin`` shard, the same bytes that ``splajn eval
GROOM --curves START:COUNT --format bin --backend B`` writes, with a
per-shard manifest of the command's schema (range, sample counts, bytes,
SHA-256). The driver writes ``manifest.json``: every shard in order.
Concatenating the shards' samples (each file's bytes after its header and
per-curve table) gives exactly the single-process output of the same
backend. The default backend is ``cpu``, whose samples are the same
whatever the shards; ``auto`` uses a hardware GPU only from
``splajn.AUTO_GPU_MIN_SAMPLES`` samples, so a shard may be evaluated on the
CPU where the whole groom would go to the GPU, and a GPU's samples may
differ from the CPU's in the last bits (fused multiply-adds).

The same code runs on a ``LocalCluster`` or on any Dask cluster:

    python examples/dask_groom.py groom.hair out/ --workers 4          # LocalCluster
    python examples/dask_groom.py groom.hair out/ --scheduler tcp://head:8786

On a cluster, the groom and ``out/`` must be on storage that every worker
sees (a shared file system or a mounted bucket), and every worker needs
the ``splajn`` package installed. Each worker reads the groom once and
keeps it for the next range it gets.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import pathlib
import sys
import threading
import weakref
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

import splajn


def ranges(total: int, shards: int) -> List[Tuple[int, int]]:
    """`shards` (start, count) ranges covering strands 0 … total−1, as even as possible."""
    shards = max(1, min(shards, total)) if total else 1
    bounds = np.linspace(0, total, shards + 1).round().astype(int)
    return [(int(a), int(b - a)) for a, b in zip(bounds[:-1], bounds[1:])]


@functools.lru_cache(maxsize=1)
def _groom(path: str, mtime_ns: int, size: int) -> Dict[str, Any]:
    """The groom's strands, read once per worker (per file version)."""
    h = splajn.read_hair(path)
    starts = np.zeros(len(h["strand_points"]) + 1, np.int64)
    np.cumsum(h["strand_points"], out=starts[1:])
    return {"points": h["points"], "strand_points": h["strand_points"], "starts": starts}


def evaluate_range(groom: str, start: int, count: int, out: str, kind: str, samples: int, backend: str, spec: Dict[str, Any]) -> Dict[str, Any]:
    """One task: tessellates strands start … start+count−1 into the bin
    shard `out`; returns its manifest (without `samples.first`, which the
    driver knows once every shard's count is in)."""
    st = os.stat(groom)
    g = _groom(groom, st.st_mtime_ns, st.st_size)
    total = len(g["strand_points"])
    a, b = g["starts"][start], g["starts"][start + count]
    # A sampling plan in `spec` replaces the samples per segment, which
    # tessellate refuses beside it.
    per_segment = None if "sampling" in spec else samples
    t = splajn.tessellate(g["points"][a:b], g["strand_points"][start : start + count], kind, per_segment, backend=backend, **spec)
    written = splajn.write_bin(out, t)
    return {
        "splajn_manifest": 1,
        "input": groom,
        "output": out,
        "format": "bin",
        "precision": "f32",
        "derivatives": 0,
        "curves": {"start": start, "count": count, "total": total},
        "samples": {"first": None, "count": int(t.offsets[-1])},
        **written,
    }


_UPLOADED: "weakref.WeakSet[Any]" = weakref.WeakSet()
_UPLOADING = threading.Lock()


def _task(client: Any) -> Any:
    """`evaluate_range` as the workers import it: this file is sent to them
    (`Client.upload_file`, once per client: two uploads at once race in
    the workers) and the task refers to it by module name, so it pickles
    the same whether this file runs as a script or is imported."""
    here = os.path.dirname(os.path.abspath(__file__))
    if here not in sys.path:
        sys.path.insert(0, here)
    import dask_groom

    with _UPLOADING:
        if client not in _UPLOADED:
            client.upload_file(os.path.join(here, "dask_groom.py"))
            _UPLOADED.add(client)
    return dask_groom.evaluate_range


def run(client: Any, groom: str, out_dir: str, shards: int, kind: str = "catmull-rom", samples: int = 8, backend: str = "cpu", **spec: Any) -> Dict[str, Any]:
    """Submits one task per range to `client` (a `dask.distributed.Client`),
    waits for them, and writes each shard's manifest and `manifest.json`
    into `out_dir`. Returns the top-level manifest. Calls may share a
    client: each task has a key of its own (`pure=False`)."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    groom = os.path.abspath(groom)
    total = len(splajn.read_hair(groom)["strand_points"])
    plan = ranges(total, shards)
    task = _task(client)
    futures = [
        client.submit(task, groom, s, c, str(out / f"shard-{i:05d}.bin"), kind, samples, backend, spec, pure=False)
        for i, (s, c) in enumerate(plan)
    ]
    results = client.gather(futures)
    first = 0
    for i, m in enumerate(results):
        m["samples"]["first"] = first
        first += m["samples"]["count"]
        (out / f"shard-{i:05d}.json").write_text(json.dumps(m, indent=2) + "\n")
    manifest = {
        "splajn_manifest": 1,
        "input": groom,
        "kind": kind,
        "samples_per_segment": samples,
        "spec": spec,
        "curves": total,
        "samples": first,
        "shards": [{"output": os.path.basename(m["output"]), "curves": m["curves"], "samples": m["samples"], "bytes": m["bytes"], "sha256": m["sha256"]} for m in results],
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _positive(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} is not a positive number")
    return n


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("groom", help="the .hair input")
    p.add_argument("out_dir", help="where the shards and manifest.json go")
    p.add_argument("--scheduler", help="a Dask scheduler's address (tcp://host:8786); a LocalCluster when absent")
    p.add_argument("--workers", type=_positive, default=2, help="LocalCluster workers (default 2)")
    p.add_argument("--shards", type=_positive, default=None, help="number of ranges (default 4 per worker)")
    p.add_argument("--kind", default="catmull-rom", choices=splajn.KINDS)
    p.add_argument("--samples", type=_positive, default=8, help="samples per segment")
    p.add_argument("--backend", default="cpu", choices=["auto", "cpu", "gpu"], help="default cpu: the same samples whatever the shards")
    a = p.parse_args(argv)
    from dask.distributed import Client, LocalCluster

    if a.scheduler:
        client = Client(a.scheduler)
        cluster = None
    else:
        # One thread per worker: each task already uses every core it is given.
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, dashboard_address=None)
        client = Client(cluster)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        m = run(client, a.groom, a.out_dir, a.shards or 4 * workers, a.kind, a.samples, a.backend)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    print(f"{m['curves']} strands, {m['samples']} samples in {len(m['shards'])} shards: {a.out_dir}/manifest.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
