"""Shared fixtures: the repository, and the `splajn` command built from it."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import splajn

ROOT = pathlib.Path(__file__).resolve().parents[2]


def command_path():
    """The `splajn` binary: $SPLAJN_BIN, else the release build of this
    repository (scripts/test.sh builds it before running pytest)."""
    env = os.environ.get("SPLAJN_BIN")
    if env:
        return pathlib.Path(env)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "splajn"


@pytest.fixture(scope="session")
def splajn_bin():
    path = command_path()
    if not path.exists():
        if os.environ.get("SPLAJN_BIN"):
            pytest.fail(f"SPLAJN_BIN={path} does not exist")
        pytest.skip(f"{path} is not built (cargo build --release)")
    return path


@pytest.fixture
def run_eval(splajn_bin, tmp_path):
    """Runs `splajn eval INPUT --format bin --backend cpu [ARGS]` and returns
    the parsed curves (`splajn.read_bin`)."""

    def run(spec=None, args=(), input_path=None):
        if input_path is None:
            input_path = tmp_path / "input.json"
            input_path.write_text(json.dumps(spec))
        out = tmp_path / "out.bin"
        subprocess.run([str(splajn_bin), "eval", str(input_path), "-q", "--backend", "cpu", "--format", "bin", "-o", str(out), *args], check=True)
        return splajn.read_bin(out)

    return run


@pytest.fixture(scope="session")
def groom_path():
    return ROOT / "examples" / "groom.hair"


def walk(n, dim, seed):
    """A smooth-ish random walk of `n` points in `dim` dimensions."""
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=(n, dim)), axis=0)
