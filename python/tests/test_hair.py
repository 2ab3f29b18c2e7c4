"""read_hair / write_hair round trips."""

import numpy as np
import pytest

import splajn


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


def test_round_trip_is_byte_identical(groom_path, tmp_path):
    h = splajn.read_hair(groom_path)
    assert h["points"].shape == (int(h["strand_points"].sum()), 3)
    assert h["points"].dtype == np.float32 and h["strand_points"].dtype == np.uint32
    out = tmp_path / "copy.hair"
    splajn.write_hair(out, **h)
    assert out.read_bytes() == groom_path.read_bytes()


def test_tessellated_groom_written_as_hair(groom_path, tmp_path):
    h = splajn.read_hair(groom_path)
    t = splajn.tessellate(h["points"], h["strand_points"], samples_per_segment=4)
    out = tmp_path / "t.hair"
    splajn.write_hair(out, np.diff(t.offsets), t.positions, info=b"tessellated")
    back = splajn.read_hair(out)
    assert back["points"].tobytes() == t.positions.tobytes()
    assert back["info"].rstrip(b"\0") == b"tessellated"
    assert back["thickness"] is None


def test_bad_hair(tmp_path):
    bad = tmp_path / "bad.hair"
    bad.write_bytes(b"HAIR" + b"\0" * 10)
    with pytest.raises(ValueError, match="truncated"):
        splajn.read_hair(bad)
    with pytest.raises(OSError):
        splajn.read_hair(tmp_path / "missing.hair")
    with pytest.raises(ValueError, match="add up"):
        splajn.write_hair(tmp_path / "x.hair", [2, 2], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="thickness"):
        splajn.write_hair(tmp_path / "x.hair", [3], np.zeros((3, 3)), thickness=np.zeros(2))
    with pytest.raises(ValueError, match="65536"):
        splajn.write_hair(tmp_path / "x.hair", [70000], np.zeros((70000, 3)))


def test_a_failed_write_leaves_the_existing_file_as_it_was(groom_path, tmp_path):
    out = tmp_path / "g.hair"
    out.write_bytes(groom_path.read_bytes())
    for counts, points, why in [([70000], np.zeros((70000, 3)), "65536"), ([1, 0, 1], np.zeros((2, 3)), "strand 1 has no points")]:
        with pytest.raises(ValueError, match=why):
            splajn.write_hair(out, counts, points)
        assert out.read_bytes() == groom_path.read_bytes()
    with pytest.raises(ValueError, match="point 1 has a coordinate 2 that is not a finite float32"):
        splajn.write_hair(out, [2], np.array([[0, 0, 0], [0, 0, 1e39]]))
    assert out.read_bytes() == groom_path.read_bytes()
    # Nothing is left beside it.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.hair"]


def test_paths_may_be_bytes(groom_path, tmp_path):
    h = splajn.read_hair(bytes(groom_path))
    out = tmp_path / "b.hair"
    splajn.write_hair(bytes(out), **h)
    assert out.read_bytes() == groom_path.read_bytes()


def test_write_bin_of_no_samples_is_the_commands_empty_file(tmp_path):
    out = tmp_path / "z.bin"
    for t in (splajn.tessellate(np.zeros((0, 3)), []), splajn.tessellate(np.eye(3), [3], sampling={"at": []})):
        info = splajn.write_bin(out, t)
        data = out.read_bytes()
        assert info["bytes"] == len(data)
        assert data[:4] == b"SPLJ" and [c["positions"].shape[0] for c in splajn.read_bin(data)] == [0] * (len(t.offsets) - 1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["z.bin"]
    assert (out.stat().st_mode & 0o777) == 0o666 & ~_umask()
