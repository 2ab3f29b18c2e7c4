"""read_hair / write_hair round trips."""

import numpy as np
import pytest

import splajn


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
