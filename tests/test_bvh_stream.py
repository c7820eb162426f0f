"""Reading in blocks (``mocap.load``, ``mocap.bvh_stream.blocks``, ``mocap info``/``fk``) gives
what parsing the whole file's bytes at once gives: the same values bit for bit, the same
warnings, the same errors at the same ``line:col``, whatever the block size."""

import json
import random
import re
import warnings

import numpy as np
import pytest

import mocap
from conftest import CLIPS
from mocap import bvh_stream
from mocap.bvh_stream import blocks
from mocap.cli import main, sample_path
from test_fuzz import KINDS, SEEDS, mutate


def outcome(read):
    """``("ok", channels, warning texts)`` or ``("error", message)`` of ``read()``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", mocap.BVHWarning)
        try:
            channels = read()
        except mocap.BVHParseError as e:
            return ("error", str(e))
    return ("ok", channels.view(np.uint64).tobytes(), [str(w.message) for w in caught if issubclass(w.category, mocap.BVHWarning)])


def in_blocks(path, block_bytes, frames=slice(None)):
    parts = [b.channels for b in blocks(path, frames, block_bytes=block_bytes)]
    return np.concatenate(parts) if parts else np.empty((0, 0))


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_every_clip_reads_the_same_in_blocks(path, monkeypatch):
    whole = outcome(lambda: mocap.parse(path.read_bytes(), str(path)).channels)
    assert outcome(lambda: mocap.load(path).channels) == whole
    for block_bytes in (1 << 12, 1 << 16):
        assert outcome(lambda: in_blocks(path, block_bytes)) == whole
        monkeypatch.setattr(bvh_stream, "BLOCK_BYTES", block_bytes)  # each block parsed into the clip's rows
        assert outcome(lambda: mocap.load(path).channels) == whole


@pytest.mark.parametrize("block_bytes", [1 << 14, 1 << 16])
@pytest.mark.parametrize("bad_row", [None, 2900])
def test_load_grows_the_clip_where_later_rows_are_shorter(tmp_path, monkeypatch, block_bytes, bad_row):
    """The clip's rows are sized from the first block's bytes a row, and each later block's from
    the rows before it: rows that get shorter later grow them (what was parsed kept; a block's
    rows past its estimate counted and read on), the same values, and an error's line:col, as
    the whole file's (CRLF and lone CR breaks counted across the blocks)."""
    data = sample_path().read_bytes()
    head = data[:data.index(b"\n", data.index(b"Frame Time")) + 1]
    n_cols = mocap.parse(data).skeleton.n_channels
    rnd = np.random.default_rng(5)
    long_rows = [" ".join(f"{v:.6f}" for v in rnd.normal(0, 50, n_cols)) for _ in range(60)]
    short_rows = [" ".join(["0"] * n_cols)] * 3000
    if bad_row is not None:
        short_rows[bad_row] = short_rows[bad_row][:-1] + "x"
    rows = "".join(r + ("\r\n", "\n", "\r")[k % 3] for k, r in enumerate(long_rows + short_rows))
    path = tmp_path / "shrinking.bvh"
    path.write_bytes(re.sub(rb"Frames:\s*\d+", b"Frames: 3060", head) + rows.encode())
    whole = outcome(lambda: mocap.parse(path.read_bytes(), str(path)).channels)
    assert whole[0] == ("ok" if bad_row is None else "error")
    monkeypatch.setattr(bvh_stream, "BLOCK_BYTES", block_bytes)  # the first block's ~24 or ~65 rows say ~700 or ~1,100 of 3060
    assert outcome(lambda: mocap.load(path).channels) == whole


def test_frame_ranges_in_blocks_are_the_clips_rows():
    path = sample_path()
    clip = mocap.load(path)
    for frames in (slice(0, 1), slice(3, 50, 4), slice(100, None, 7), slice(10**9, None)):
        got = in_blocks(path, 1 << 12, frames)
        assert np.array_equal(got.reshape(-1, clip.skeleton.n_channels), clip.channels[frames])


def test_mutated_files_read_the_same_in_blocks(tmp_path, monkeypatch):
    """Seeded hostile mutations: same values, warnings and error messages (line:col) in blocks,
    and loaded in blocks (each block's rows estimated from those before, read on where they
    fall short; its lines counted by the row kernels)."""
    rnd = random.Random(11)
    path = tmp_path / "m.bvh"
    for _ in range(150):
        ops = [(rnd.choice(KINDS), rnd.random(), rnd.random()) for _ in range(rnd.randint(1, 4))]
        data = mutate(SEEDS[rnd.randrange(len(SEEDS))], ops)
        path.write_bytes(data)
        whole = outcome(lambda: mocap.parse(data, str(path)).channels)
        assert outcome(lambda: mocap.load(path).channels) == whole, ops
        assert outcome(lambda: in_blocks(path, rnd.choice([64, 1000, 1 << 16]))) == whole, ops
        monkeypatch.setattr(bvh_stream, "BLOCK_BYTES", rnd.choice([64, 1000, 1 << 12]))
        assert outcome(lambda: mocap.load(path).channels) == whole, ops
        monkeypatch.undo()


def test_a_frame_range_reads_only_the_blocks_it_needs(tmp_path, capsys):
    """Reading frames 2:10:3 stops after the block that holds frame 8: a bad row far beyond it is
    never read (``mocap fk --frames`` of a big file reads one block); the whole file's read finds it."""
    clip = mocap.load(sample_path())
    lines = sample_path().read_bytes().split(b"\n")
    rows_at = next(i for i, line in enumerate(lines) if line.startswith(b"Frame Time")) + 1
    lines[rows_at + 300] = b"not a row"
    bad = tmp_path / "tail.bvh"
    bad.write_bytes(b"\n".join(lines))
    assert np.array_equal(in_blocks(bad, 1 << 12, slice(2, 10, 3)), clip.channels[2:10:3])
    assert main(["fk", str(sample_path()), "--frames", "2:10:3", "-o", str(tmp_path / "p.npz")]) == 0
    with np.load(tmp_path / "p.npz") as z:
        pose = clip.fk(slice(2, 10, 3))
        assert np.array_equal(z["positions"], pose.positions) and np.array_equal(z["rotations"], pose.rotations)
        assert z["frames"].tolist() == [2, 5, 8] and z["names"].tolist() == list(clip.skeleton.names)
    assert main(["fk", str(bad), "-o", str(tmp_path / "all.npz")]) == 1
    assert f"tail.bvh:{rows_at + 301}:1: expected a number, found 'not'" in capsys.readouterr().err


def test_info_summarises_block_by_block_as_the_whole_clip(capsys):
    path = sample_path()
    clip = mocap.load(path)
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    positions = clip.fk().positions
    assert info["n_frames"] == clip.n_frames
    assert info["bounding_box"] == {"min": positions.min((0, 1)).tolist(), "max": positions.max((0, 1)).tolist()}
