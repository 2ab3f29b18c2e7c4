"""Ctrl-C stops a running call: between the chunks of a large call on the
main thread, the binding takes the GIL briefly to run Python's signal
handlers, so SIGINT raises KeyboardInterrupt within a fraction of a
second instead of when the call ends."""

import json
import subprocess
import sys

import pytest

SCRIPT = r"""
import json, os, signal, sys, threading, time
import numpy as np
import splajn

call = getattr(splajn, sys.argv[1])
curves = 400_000


def job():
    # Many small curves: the work is building them (chordal knots, a
    # global spline each), with little memory for its time.
    return call(points, [4] * curves, "hermite", 1, backend="cpu", parametrization="chordal")


def timed():
    start = time.perf_counter()
    job()
    return time.perf_counter() - start


points = np.cumsum(np.random.default_rng(1).normal(size=(4 * curves, 3)), axis=0)
job()  # warm: the thread pool, the allocator
whole = timed()
# Half a second at least (within a few hundred MB), so that the time left
# after the signal stays well above the binding's interval between checks
# and a wave of chunks on a busy machine.
while whole < 0.5 and curves < 1_600_000:
    curves *= 2
    points = np.cumsum(np.random.default_rng(1).normal(size=(4 * curves, 3)), axis=0)
    job()
    whole = timed()
threading.Timer(whole / 5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
start = time.perf_counter()
try:
    job()
    raised = False
except KeyboardInterrupt:
    raised = True
print(json.dumps({"whole": whole, "interrupted": time.perf_counter() - start, "raised": raised}))
"""


@pytest.mark.parametrize("function", ["tessellate", "frames"])
def test_ctrl_c_stops_a_running_call(function):
    r = subprocess.run([sys.executable, "-c", SCRIPT, function], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got["raised"], got
    # Signalled at a fifth of the call, it returns well before its end
    # (without the checks it raised at the end, after the whole call).
    assert got["interrupted"] < got["whole"] / 2, got
