"""Inputs for the benchmark suites: real clips, tiled or repeated to size, made once per session."""

import re
from functools import lru_cache
from pathlib import Path

import numba
import numpy as np
import pytest

import kernels
import mocap
from mocap.cli import sample_path

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"
BOXING = DATA / "assimp_boxing-toes.bvh"
CHARACTERS = [1, 10, 100, 1000]  # simultaneous characters, the crowd the original work names


@pytest.fixture(scope="session", autouse=True)
def compiled():
    kernels.warmup()


@pytest.fixture
def threads():
    """Set numba's thread count for one benchmark, restoring it after."""
    before = numba.get_num_threads()
    yield numba.set_num_threads
    numba.set_num_threads(before)


@pytest.fixture(scope="session")
def parse_inputs(tmp_path_factory):
    """The boxing clip with its header fixed to its 3070 rows (pybvh refuses the original), and
    a ~100 MB file of its motion rows repeated."""
    folder = tmp_path_factory.mktemp("parse")
    data = BOXING.read_bytes()
    data = re.sub(rb"Frames:\s*3069", b"Frames: 3070", data)
    boxing = folder / "boxing.bvh"
    boxing.write_bytes(data)
    start = data.index(b"\n", data.index(b"Frame Time")) + 1
    rows = data[start:].rstrip() + b"\n"
    times = -(-100_000_000 // len(rows))
    n_frames = rows.count(b"\n") * times
    big = folder / "boxing_x100MB.bvh"
    with open(big, "wb") as f:
        f.write(re.sub(rb"Frames: \d+", b"Frames: %d" % n_frames, data[:start]))
        for _ in range(times):
            f.write(rows)
    return {"boxing": boxing, "100MB": big}


@lru_cache(maxsize=1)
def _walk():
    return mocap.load(sample_path())


def tiled_walk(n_frames):
    """The bundled CMU walk (31 joints, 7 End Sites), its rows tiled to ``n_frames``, each copy
    moved on by the walk's own horizontal travel so the walker goes on instead of jumping back
    (the walk cycle still restarts at each seam)."""
    walk = _walk()
    reps = -(-n_frames // walk.n_frames)
    channels = np.tile(walk.channels, (reps, 1))
    cols = walk.skeleton.pos_cols[0]
    travel = walk.channels[-1, cols] - walk.channels[0, cols]
    travel[1] = 0.0  # horizontal only (Y up)
    channels[:, cols] += np.repeat(np.arange(reps), walk.n_frames)[:, None] * travel
    return walk.with_channels(channels[:n_frames])
