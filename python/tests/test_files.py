"""The file functions: where write_bin and write_hair write (the command's
rules for -o), what they refuse to write, and how read_bin and read_hair
fail on what is not their format."""

import errno
import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import threading

import numpy as np
import pytest

import splajn

from conftest import walk

WRITERS = ("bin", "hair")


def small():
    return splajn.tessellate(np.eye(3), [3], samples_per_segment=3, backend="cpu")


def write(kind, path, t=None):
    """Writes a small file of `kind` ("bin" or "hair") to `path`."""
    t = small() if t is None else t
    if kind == "bin":
        return splajn.write_bin(path, t)
    return splajn.write_hair(path, np.diff(t.offsets), t.positions)


def expected(kind, tmp_path):
    """The bytes `write(kind, ...)` gives a new regular file."""
    d = tmp_path / "expected"
    d.mkdir(exist_ok=True)
    write(kind, d / kind)
    return (d / kind).read_bytes()


@pytest.mark.parametrize("kind", WRITERS)
def test_a_symlink_is_followed_and_kept(kind, tmp_path):
    # The link was replaced by a regular file; the command writes the file
    # it names (a dangling link's target is created) and keeps the link.
    want = expected(kind, tmp_path)
    d = tmp_path / "d"
    d.mkdir()
    (d / "real").write_bytes(b"old")
    (d / "link").symlink_to("real")
    (d / "dangling").symlink_to("new")
    write(kind, d / "link")
    write(kind, d / "dangling")
    assert os.readlink(d / "link") == "real" and os.readlink(d / "dangling") == "new"
    assert (d / "real").read_bytes() == want and (d / "new").read_bytes() == want
    assert sorted(os.listdir(d)) == ["dangling", "link", "new", "real"]


@pytest.mark.parametrize("kind", WRITERS)
def test_a_replaced_file_keeps_its_mode_and_owner(kind, tmp_path):
    # A 0600 file became 0644 (and root's write made it root's).
    want = expected(kind, tmp_path)
    p = tmp_path / "f"
    p.write_bytes(b"old")
    os.chmod(p, 0o600)
    owner = (os.getuid(), os.getgid())
    if os.geteuid() == 0:
        owner = (65534, 65534)
        os.chown(p, *owner)
    write(kind, p)
    st = os.stat(p)
    assert (stat.S_IMODE(st.st_mode), st.st_uid, st.st_gid) == (0o600, *owner)
    assert p.read_bytes() == want


@pytest.mark.parametrize("kind", WRITERS)
def test_a_fifo_is_written_into_not_replaced(kind, tmp_path):
    want = expected(kind, tmp_path)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    # A reader that never blocks: the file is smaller than a pipe's buffer.
    r = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        info = write(kind, fifo)
        got = os.read(r, 1 << 20)
    finally:
        os.close(r)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert got == want
    if kind == "bin":
        assert info == {"bytes": len(want), "sha256": hashlib.sha256(want).hexdigest()}
    assert sorted(os.listdir(tmp_path)) == ["expected", "fifo"]


@pytest.mark.parametrize("kind", WRITERS)
def test_a_device_is_written_into_not_replaced(kind, tmp_path):
    # As root, a character device (mknod mynull c 1 3) became a regular file.
    link = tmp_path / "null"
    link.symlink_to("/dev/null")
    info = write(kind, link)
    assert os.readlink(link) == "/dev/null" and stat.S_ISCHR(os.stat("/dev/null").st_mode)
    if kind == "bin":
        assert info["bytes"] == len(expected(kind, tmp_path))
    dev = tmp_path / "mynull"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        return  # (not root, or no CAP_MKNOD: the link above stands for it)
    write(kind, dev)
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


def _as_nobody(f):
    """Runs `f()` in a child process as the user nobody (where this one is
    root, whom no permission stops; else in this process) and returns what
    it returns, which must be JSON."""
    if os.geteuid() != 0:
        return f()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: no threads, no rayon pool; only the writers run
        code = 1
        try:
            os.close(r)
            os.setgid(65534)
            os.setuid(65534)
            os.write(w, json.dumps(f()).encode())
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    with os.fdopen(r, "rb") as pipe:
        out = pipe.read()
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, status
    return json.loads(out)


@pytest.mark.parametrize("kind", WRITERS)
def test_a_read_only_file_is_refused_and_kept(kind):
    # It was silently replaced; the command refuses it as the shell's `>` does.
    t = small()  # (tessellated here: the child has no worker threads)
    d = tempfile.mkdtemp(prefix="splajn-read-only-")
    try:
        os.chmod(d, 0o777)  # the child may be nobody
        path = os.path.join(d, "ro2." + kind)

        def attempt():
            with open(path, "wb") as f:
                f.write(b"old")
            os.chmod(path, 0o444)
            try:
                write(kind, path, t)
            except OSError as e:
                return [type(e).__name__, e.errno, e.filename, str(e)]
            return None

        got = _as_nobody(attempt)
        assert got == [
            "PermissionError",
            errno.EACCES,
            path,
            f"[Errno 13] Permission denied: the file may not be written (read-only?), so it is not replaced (nothing was written): {path!r}",
        ]
        with open(path, "rb") as f:
            assert f.read() == b"old"
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o444
        assert os.listdir(d) == ["ro2." + kind]
    finally:
        shutil.rmtree(d)


@pytest.mark.parametrize("kind", WRITERS)
def test_errors_name_the_path_given_not_a_temp_file(kind, tmp_path):
    # They named the hidden temp file: "'.bin.j_zl3xz6.tmp' -> 'bin'".
    d = tmp_path / "dir"
    d.mkdir()
    with pytest.raises(IsADirectoryError) as e:
        write(kind, d)
    assert (e.value.errno, e.value.filename) == (errno.EISDIR, str(d))
    assert str(e.value) == f"[Errno 21] is a directory; give the name of a file in it (nothing was written): {str(d)!r}"
    with pytest.raises(FileNotFoundError) as e:
        write(kind, "")
    assert str(e.value) == "[Errno 2] the path is empty; give a file's name (nothing was written): ''"
    missing = tmp_path / "no" / "x"
    with pytest.raises(FileNotFoundError) as e:
        write(kind, missing)
    assert (e.value.errno, e.value.filename) == (errno.ENOENT, str(missing))
    assert ".tmp" not in str(e.value) and "(nothing was written)" in str(e.value)
    assert sorted(os.listdir(tmp_path)) == ["dir"] and os.listdir(d) == []


def test_hair_io_errors_are_the_oserror_subclasses(tmp_path):
    # A plain OSError with errno None: `except FileNotFoundError` missed it.
    missing = tmp_path / "missing.hair"
    with pytest.raises(FileNotFoundError) as e:
        splajn.read_hair(missing)
    assert (e.value.errno, e.value.filename) == (errno.ENOENT, str(missing))
    assert str(e.value) == f"[Errno 2] No such file or directory: {str(missing)!r}"
    with pytest.raises(IsADirectoryError) as e:
        splajn.read_hair(tmp_path)
    assert (e.value.errno, e.value.filename) == (errno.EISDIR, str(tmp_path))
    with pytest.raises(FileNotFoundError) as e:
        splajn.write_hair(tmp_path / "no" / "x.hair", [2], np.zeros((2, 3)))
    assert e.value.errno == errno.ENOENT and e.value.filename == str(tmp_path / "no" / "x.hair")


def test_a_path_with_a_nul_byte_is_named_briefly():
    # read_hair(b"HAIR...contents") printed the whole contents as the path.
    data = b"HAIR" + bytes(range(256)) * 40
    t = small()
    calls = [
        splajn.read_hair,
        lambda p: splajn.write_hair(p, np.diff(t.offsets), t.positions),
        lambda p: splajn.write_bin(p, t),
        lambda p: splajn.read_bin(os.fsdecode(p)),
    ]
    for f in calls:
        with pytest.raises(ValueError) as e:
            f(data)
        assert str(e.value) == "the path contains a NUL byte, so it names no file: 'HAIR\\x00\\x01\\x02\\x03\\x04\\x05\\x06\\x07\\x08\\t\\n\\x0b\\x0c\\r\\x0e\\x0f\\x10\\x11\\x12\\x13' … (10244 characters)"


# write_hair: values it wrote mangled or accepted.
@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(thickness=[1, 1e39, 1]), ValueError, "thickness[1] is not a finite float32: 1e+39"),
        (dict(thickness=[1, np.nan, 1]), ValueError, "thickness[1] is not a finite float32: nan"),
        (dict(transparency=[0, 0, np.inf]), ValueError, "transparency[2] is not a finite float32: inf"),
        (dict(colors=[[1, 1, 1], [1, np.nan, 1], [1, 1, 1]]), ValueError, "colors[1, 1] is not a finite float32: nan"),
        (dict(default_thickness=np.nan), ValueError, "default_thickness is not a finite float32: nan"),
        (dict(default_thickness=-1e39), ValueError, "default_thickness is not a finite float32: -1e+39"),
        (dict(default_thickness=10**400), ValueError, "default_thickness is not a finite float32: an integer of 401 digits"),
        (dict(default_thickness=10**39), ValueError, "default_thickness is not a finite float32: an integer of 40 digits"),
        (dict(default_transparency=np.inf), ValueError, "default_transparency is not a finite float32: inf"),
        (dict(default_color=(1, np.nan, 1)), ValueError, "default_color[1] is not a finite float32: nan"),
        (dict(default_color=(1, 1)), ValueError, "default_color takes 3 numbers, not 2"),
        (dict(default_color=(1, "1", 1)), TypeError, "default_color[1] is '1'; it is a number"),
        (dict(default_color=5), TypeError, "default_color is 5; it takes 3 numbers"),
        (dict(default_thickness="1"), TypeError, "default_thickness is '1'; it is a number"),
        (dict(points=np.zeros((3, 3)) + 1j), TypeError, "points must be a float array, not complex128"),
        (dict(points=np.zeros((3, 3)).astype("<U3")), TypeError, "points must be a float array, not <U3"),
        (dict(points=[["0", "0", "0"]] * 3), TypeError, "points must be a float array, not <U1"),
        (dict(thickness=np.array(["1", "2", "3"])), TypeError, "thickness must be a float array, not <U1"),
        (dict(colors=np.ones((3, 3), complex)), TypeError, "colors must be a float array, not complex128"),
        (dict(default_segments=3.7), TypeError, "default_segments is 3.7; it is an integer"),
        (dict(default_segments="3"), TypeError, "default_segments is '3'; it is an integer"),
        (dict(default_segments=True), TypeError, "default_segments is True; it is an integer"),
        (dict(default_segments=-1), ValueError, "default_segments is -1; it is from 0 to 2**32 - 1"),
        (dict(default_segments=2**32), ValueError, "default_segments is 4294967296; it is from 0 to 2**32 - 1"),
        (dict(info=5), TypeError, "info is 5 (int); it is bytes, up to 88 of them"),
        (dict(info="hello"), TypeError, "info is 'hello' (str); it is bytes, up to 88 of them: 'hello'.encode()"),
        (dict(info=bytes(89)), ValueError, "info has 89 bytes; a HAIR header holds 88"),
        (dict(strand_points=[1.0, 2.0]), TypeError, "strand_points must be integers, not float64"),
        (dict(strand_points=[[3]]), ValueError, "strand_points must be 1-D (one point count per strand), not of shape (1, 1)"),
        (dict(strand_points=[-1, 4]), ValueError, "strand_points[0] is -1; a strand has 1 to 65536 points"),
        (dict(strand_points=[2**32 + 3]), ValueError, "strand_points[0] is 4294967299; a strand has 1 to 65536 points"),
        (dict(strand_points=[3, 1]), ValueError, "strand_points add up to 4 points; points has 3"),
    ],
)
def test_write_hair_refuses_what_it_would_mangle(tmp_path, kwargs, error, message):
    out = tmp_path / "x.hair"
    out.write_bytes(b"old")
    args = dict(strand_points=[3], points=np.arange(9.0).reshape(3, 3))
    args.update(kwargs)
    with pytest.raises(error) as e:
        splajn.write_hair(out, **args)
    assert str(e.value) == message
    assert out.read_bytes() == b"old" and os.listdir(tmp_path) == ["x.hair"]


def test_write_hair_takes_numbers_of_any_numeric_kind(tmp_path):
    out = tmp_path / "x.hair"
    splajn.write_hair(
        out,
        np.array([3], np.uint16),
        [[0, 0, 0], [1, 2, 3], [4, 5, 6]],
        thickness=np.ones(3, np.float16),
        colors=np.ones((3, 3), np.int8),
        default_segments=np.uint32(4),
        default_thickness=np.float32(2),
        default_transparency=0,
        default_color=np.array([0.5, 0.25, 1.0]),
        info=bytearray(b"made"),
    )
    h = splajn.read_hair(out)
    assert h["points"].tolist() == [[0, 0, 0], [1, 2, 3], [4, 5, 6]] and h["thickness"].tolist() == [1, 1, 1]
    assert (h["default_segments"], h["default_thickness"], h["default_color"]) == (4, 2.0, [0.5, 0.25, 1.0])
    assert h["info"].rstrip(b"\0") == b"made"


# write_bin: tessellations it wrote as corrupt files.
_POS = np.arange(18, dtype=np.float32).reshape(6, 3)
_T = splajn.Tessellation
_F = splajn.Frames


def _with(a, at, value):
    a = a.copy()
    a[at] = value
    return a


@pytest.mark.parametrize(
    "t, error, message",
    [
        (_T(_POS, None, np.array([0, 4, 2, 6])), ValueError, "offsets[2] is 2, below offsets[1] (4); the offsets do not decrease"),
        (_T(_POS, None, np.array([0, 3, 9])), ValueError, "offsets end at 9; positions has 6 samples"),
        (_T(_POS, None, np.array([0, 3])), ValueError, "offsets end at 3; positions has 6 samples"),
        (_T(_POS, None, np.array([1, 6])), ValueError, "offsets[0] is 1; the offsets start at 0"),
        (_T(_POS, None, np.array([], np.int64)), ValueError, "offsets is empty; it holds M + 1 entries, each curve's first sample and the total ([0] for no curves)"),
        (_T(_POS, None, np.array([[0, 6]])), ValueError, "offsets must be 1-D, not of shape (1, 2)"),
        (_T(_POS, None, np.array([0.0, 6.0])), TypeError, "offsets must be integers, not float64"),
        (_T(_POS.ravel(), None, np.array([0, 18])), ValueError, "positions must be 2-D, (S, D) with D = 2, 3 or 4, not of shape (18,)"),
        (_T(_POS[:, :1], None, np.array([0, 6])), ValueError, "positions have 1 component; the bin format holds 2, 3 or 4"),
        (_T(np.zeros((6, 5), np.float32), None, np.array([0, 6])), ValueError, "positions have 5 components; the bin format holds 2, 3 or 4"),
        (_T(_POS.astype(complex), None, np.array([0, 6])), TypeError, "positions must be a float array, not complex128"),
        (_T(_with(_POS, (4, 2), np.nan), None, np.array([0, 3, 6])), ValueError, "curve 1: sample 1 (row 4 of positions) has a non-finite coordinate 2: nan"),
        (_T(_with(_POS, (0, 1), -np.inf), None, np.array([0, 3, 6])), ValueError, "curve 0: sample 0 (row 0 of positions) has a non-finite coordinate 1: -inf"),
        (_T(_with(_POS.astype(np.float64), (5, 0), 1e39), None, np.array([0, 3, 6])), ValueError, "curve 1: sample 2 (row 5 of positions) has a non-finite coordinate 0: 1e+39 (beyond float32)"),
        (_T(_POS, np.zeros((6, 2), np.float32), np.array([0, 6])), ValueError, "derivatives have shape (6, 2); positions have (6, 3)"),
        (_T(_POS, _with(_POS, (2, 0), np.nan), np.array([0, 6])), ValueError, "curve 0: sample 2 (row 2 of derivatives) has a non-finite coordinate 0: nan"),
        (_F(_POS, np.zeros((6, 3), np.float32), np.array([0, 6])), ValueError, "frames have shape (6, 3); positions have 6 samples, which need (6, 3, 3)"),
        (_F(_POS, _with(np.zeros((6, 3, 3), np.float32), (3, 1, 2), np.nan), np.array([0, 2, 6])), ValueError, "curve 1: sample 1 (row 3 of frames) has a non-finite number [1, 2]: nan"),
        ("positions", TypeError, "write_bin takes a Tessellation or a Frames, not str"),
        ((_POS, None, np.array([0, 6])), TypeError, "write_bin takes a Tessellation or a Frames, not tuple"),
    ],
)
def test_write_bin_refuses_an_inconsistent_tessellation(tmp_path, t, error, message):
    out = tmp_path / "x.bin"
    out.write_bytes(b"old")
    with pytest.raises(error) as e:
        splajn.write_bin(out, t)
    assert str(e.value) == message
    assert out.read_bytes() == b"old" and os.listdir(tmp_path) == ["x.bin"]


@pytest.mark.parametrize("dim", [2, 3])
def test_write_bin_of_frames_is_the_commands_frames_output(splajn_bin, tmp_path, dim):
    # Frames gave "AttributeError: 'Frames' object has no attribute 'derivatives'".
    counts = [5, 4, 7]
    points = np.vstack([walk(c, dim, seed) for seed, c in enumerate(counts)])
    spec = {"curves": [{"points": points[a:b].tolist(), "kind": "catmull-rom", "samples_per_segment": 5} for a, b in zip(np.cumsum([0] + counts[:-1]), np.cumsum(counts))]}
    source = tmp_path / "in.json"
    source.write_text(json.dumps(spec))
    theirs = tmp_path / "theirs.bin"
    subprocess.run([str(splajn_bin), "eval", str(source), "-q", "--backend", "cpu", "--format", "bin", "--frames", "-o", str(theirs)], check=True)
    f = splajn.frames(points, counts, "catmull-rom", 5, backend="cpu")
    mine = tmp_path / "mine.bin"
    info = splajn.write_bin(mine, f)
    data = mine.read_bytes()
    assert data == theirs.read_bytes()
    assert info == {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    back = splajn.read_bin(mine)
    assert np.array_equal(np.concatenate([c["frames"] for c in back]), f.frames)
    assert np.array_equal(np.concatenate([c["positions"] for c in back]), f.positions)


# read_bin on what is not a whole bin file.
def _two_curves():
    """A bin file of two 3-D curves of 7 and 5 samples, with derivatives:
    header 16 bytes, table 16, then curve 0's positions and derivatives
    (84 bytes each, from offset 32), curve 1's (60 each, from 200)."""
    t = splajn.tessellate(np.vstack([walk(4, 3, 1), walk(3, 3, 2)]), [4, 3], samples_per_segment=2, derivatives="u", backend="cpu")
    with tempfile.TemporaryDirectory() as d:
        splajn.write_bin(os.path.join(d, "t.bin"), t)
        with open(os.path.join(d, "t.bin"), "rb") as f:
            return f.read()


def test_every_truncation_of_a_bin_file_says_what_is_missing(tmp_path):
    # NumPy's "buffer is smaller than requested size" said nothing of where.
    data = _two_curves()
    assert len(data) == 320
    for k in range(len(data)):
        with pytest.raises(ValueError, match="^truncated: "):
            splajn.read_bin(data[:k])
    cut = {
        0: "the header needs 16 bytes at offset 0, the file has 0",
        7: "the header needs 16 bytes at offset 0, the file has 7",
        20: "the table of 2 curves needs 16 bytes at offset 16, the file has 20",
        100: "curve 0's positions need 84 bytes at offset 32, the file has 100",
        199: "curve 0's derivatives need 84 bytes at offset 116, the file has 199",
        250: "curve 1's positions need 60 bytes at offset 200, the file has 250",
        319: "curve 1's derivatives need 60 bytes at offset 260, the file has 319",
    }
    for k, why in cut.items():
        with pytest.raises(ValueError) as e:
            splajn.read_bin(data[:k])
        assert str(e.value) == "truncated: " + why
        # A file's errors name it.
        path = tmp_path / f"cut{k}.bin"
        path.write_bytes(data[:k])
        with pytest.raises(ValueError) as e:
            splajn.read_bin(path)
        assert str(e.value) == f"{path}: truncated: " + why
    with pytest.raises(ValueError) as e:
        splajn.read_bin(data + b"xy")
    assert str(e.value) == "bin file has 2 bytes after its samples"


def _header(curves, flags, table):
    return b"SPLJ" + np.array([1, curves, flags], "<u4").tobytes() + np.array(table, "<u4").tobytes()


@pytest.mark.parametrize(
    "data, message",
    [
        (_header(1, 0, [2**32 - 1, 1]), "curve 0 has width 4294967295; the bin format's widths are 2, 3 or 4"),
        (_header(1, 0, [0, 2**32 - 1]), "curve 0 has width 0; the bin format's widths are 2, 3 or 4"),
        (_header(2, 0, [3, 0, 7, 1]), "curve 1 has width 7; the bin format's widths are 2, 3 or 4"),
        (_header(2, 0, [3, 0, 1, 0]), "curve 1 has width 1; the bin format's widths are 2, 3 or 4"),
        (_header(0, 2 | 16, []), "bin flags 0x12 set both f64 (bit 1) and frames (bit 4), which the format never sets together"),
        (_header(0, 32, []), "bin flags 0x20 have bits this reader does not know"),
        (b"SPLJ" + np.array([2, 0, 0], "<u4").tobytes(), "bin version 2; this reader knows version 1"),
        (b"path.bin", "not a splajn bin file (the magic is not SPLJ); read_bin reads bytes as a file's contents, not as a path (give a path as a str or a pathlib.Path)"),
    ],
)
def test_read_bin_refuses_what_the_format_does_not_allow(data, message):
    # Width 2**32-1 was an OverflowError, widths 0 and 7 were read, and
    # width 0 with 2**32-1 samples gave a (4294967295, 0) array.
    with pytest.raises(ValueError) as e:
        splajn.read_bin(data)
    assert str(e.value) == message


@pytest.mark.parametrize("reader, why", [(splajn.read_bin, "not a splajn bin file"), (splajn.read_hair, "not a HAIR file")])
def test_an_endless_stream_is_refused_by_its_first_bytes(tmp_path, reader, why):
    # /dev/zero was read until memory ran out: a FIFO that gives up to
    # 256 MiB of zeros, unless its reader closes it first, is refused by
    # its first bytes, having written no more than a pipe's buffer and a read.
    fifo = tmp_path / "endless"
    os.mkfifo(fifo)
    written = [0]

    def feed():
        block = bytes(1 << 16)
        with open(fifo, "wb", buffering=0) as f:
            try:
                while written[0] < 256 << 20:
                    written[0] += f.write(block)
            except BrokenPipeError:
                pass

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    with pytest.raises(ValueError, match=f"{fifo}: {why}"):
        reader(fifo)
    feeder.join(60)
    assert not feeder.is_alive() and written[0] < 1 << 20


@pytest.mark.parametrize("reader", ["read_bin", "read_hair"])
def test_dev_zero_is_refused_at_once(reader):
    # Under a 4 GiB address-space limit, so that a reader that reads it
    # all fails with MemoryError rather than taking the machine's memory.
    code = (
        "import resource, splajn\n"
        "resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))\n"
        "try:\n"
        f"    splajn.{reader}('/dev/zero')\n"
        "except Exception as e:\n"
        "    print(type(e).__name__, e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    why = "not a splajn bin file (the magic is not SPLJ)" if reader == "read_bin" else 'not a HAIR file: it starts with "\\x00\\x00\\x00\\x00", not "HAIR"'
    assert out.stdout == f"ValueError /dev/zero: {why}\n", out.stderr


@pytest.mark.parametrize("kind", WRITERS)
def test_a_stream_of_a_whole_file_is_read(tmp_path, kind):
    want = expected(kind, tmp_path)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)

    def feed():
        with open(fifo, "wb") as f:
            f.write(want)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    got = splajn.read_bin(fifo) if kind == "bin" else splajn.read_hair(fifo)
    feeder.join(10)
    ref = splajn.read_bin(want) if kind == "bin" else splajn.read_hair(tmp_path / "expected" / kind)
    if kind == "bin":
        assert [c["positions"].tolist() for c in got] == [c["positions"].tolist() for c in ref]
    else:
        assert got["points"].tolist() == ref["points"].tolist()
