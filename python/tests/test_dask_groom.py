"""examples/dask_groom.py on a 2-worker LocalCluster: the shards
concatenate to exactly the single-process output, each manifest checks
its shard, and a shard is the same file the command writes for its range."""

import hashlib
import sys
import json
import os
import subprocess

import numpy as np
import pytest

import splajn
from conftest import ROOT, command_path

# Installed by scripts/test.sh: a broken install is a failure, not a skip.
import dask.distributed as distributed


def load_example():
    # In-process workers import the uploaded copy in their scratch
    # directory under the same name, which a later test would find.
    sys.modules.pop("dask_groom", None)
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import dask_groom
    finally:
        sys.path.pop(0)
    return dask_groom


@pytest.fixture(scope="module")
def groom():
    # scripts/test.sh makes a larger one with `cargo run --example make_groom`.
    return os.environ.get("SPLAJN_TEST_GROOM", str(ROOT / "examples" / "groom.hair"))


def payload(path):
    """A bin file's samples: its bytes after the header and per-curve table."""
    data = open(path, "rb").read()
    curves = int(np.frombuffer(data, "<u4", 1, 8)[0])
    return data[16 + 8 * curves :]


def test_shards_concatenate_to_the_single_process_output(groom, tmp_path):
    ex = load_example()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        m = ex.run(client, groom, str(tmp_path), shards=7, kind="catmull-rom", samples=8, backend="cpu")
    h = splajn.read_hair(groom)
    whole = splajn.tessellate(h["points"], h["strand_points"], "catmull-rom", 8, backend="cpu")
    assert m["curves"] == len(h["strand_points"]) and m["samples"] == whole.offsets[-1]
    assert len(m["shards"]) == 7
    joined = b""
    next_curve = next_sample = 0
    for i, s in enumerate(m["shards"]):
        path = tmp_path / s["output"]
        data = path.read_bytes()
        assert hashlib.sha256(data).hexdigest() == s["sha256"] and len(data) == s["bytes"]
        assert s["curves"]["start"] == next_curve and s["samples"]["first"] == next_sample
        assert json.loads((tmp_path / f"shard-{i:05d}.json").read_text())["sha256"] == s["sha256"]
        next_curve += s["curves"]["count"]
        next_sample += s["samples"]["count"]
        joined += payload(path)
    assert next_curve == len(h["strand_points"])
    assert joined == whole.positions.tobytes(), "the shards differ from the single-process output"


def test_the_shards_are_the_commands(groom, tmp_path, splajn_bin):
    ex = load_example()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        m = ex.run(client, groom, str(tmp_path), shards=7)
    joined = b"".join(payload(tmp_path / s["output"]) for s in m["shards"])
    # The whole command run, and one shard of it with its manifest.
    out = tmp_path / "whole.bin"
    subprocess.run([str(splajn_bin), "eval", groom, "-q", "--backend", "cpu", "--kind", "catmull-rom", "--samples", "8", "-o", str(out)], check=True)
    assert payload(out) == joined
    s = m["shards"][3]
    r = f'{s["curves"]["start"]}:{s["curves"]["count"]}'
    shard, man = tmp_path / "cmd-shard.bin", tmp_path / "cmd-shard.json"
    subprocess.run([str(splajn_bin), "eval", groom, "-q", "--backend", "cpu", "--curves", r, "-o", str(shard), "--manifest", str(man)], check=True)
    cm = json.loads(man.read_text())
    assert cm["sha256"] == s["sha256"] and cm["samples"] == s["samples"] and cm["curves"] == s["curves"]
    # The example's shard manifest has the command's fields, with its values
    # wherever they do not name a file.
    em = json.loads((tmp_path / "shard-00003.json").read_text())
    assert sorted(em) == sorted(cm), (sorted(em), sorted(cm))
    assert {k: v for k, v in em.items() if k not in ("input", "output")} == {k: v for k, v in cm.items() if k not in ("input", "output")}


def test_two_runs_on_one_client_keep_their_own_tasks(groom, tmp_path):
    # The tasks' keys named only the shard and its range, so a second run's
    # futures were the first run's: its manifest had the first run's counts
    # and pointed at its files (found by review). Worker processes, as the
    # example runs by default: the file is uploaded to them and pickled by
    # module name (in-process workers, as above, skip that path).
    import threading

    ex = load_example()
    results = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        def job(name, samples):
            results[name] = ex.run(client, groom, str(tmp_path / name), 4, samples=samples)

        threads = [threading.Thread(target=job, args=(name, n)) for name, n in (("eight", 8), ("two", 2))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    h = splajn.read_hair(groom)
    for name, n in (("eight", 8), ("two", 2)):
        m = results[name]
        assert m["samples"] == splajn.tessellate(h["points"], h["strand_points"], "catmull-rom", n, backend="cpu").offsets[-1], name
        assert all((tmp_path / name / s["output"]).exists() for s in m["shards"]), name
        assert all(json.loads((tmp_path / name / f"shard-{i:05d}.json").read_text())["output"].startswith(str(tmp_path / name)) for i in range(4)), name


def test_ranges_cover_every_strand():
    ex = load_example()
    for total, k in [(0, 3), (1, 4), (10, 3), (1000, 7), (5, 5)]:
        r = ex.ranges(total, k)
        assert sum(c for _, c in r) == total
        assert all(r[i][0] + r[i][1] == r[i + 1][0] for i in range(len(r) - 1))


def test_a_task_with_a_sampling_plan_tessellates_by_it(groom, tmp_path):
    # The spec's plan replaces the samples per segment, which tessellate
    # refuses beside a plan: the task passes none then.
    ex = load_example()
    plan = {"sampling": {"arc_length": 16}}
    m = ex.evaluate_range(groom, 3, 5, str(tmp_path / "s.bin"), "catmull-rom", 8, "cpu", plan)
    h = splajn.read_hair(groom)
    a = int(np.sum(h["strand_points"][:3]))
    b = a + int(np.sum(h["strand_points"][3:8]))
    want = splajn.tessellate(h["points"][a:b], h["strand_points"][3:8], "catmull-rom", backend="cpu", **plan)
    assert want.offsets[-1] == 5 * 16
    assert payload(tmp_path / "s.bin") == want.positions.tobytes()
    assert m["output"] == str(tmp_path / "s.bin")
