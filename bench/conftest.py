"""Inputs for the benchmark suites: real clips, tiled or repeated to size, made once per session."""

import re
import time
from functools import lru_cache
from pathlib import Path

import numba
import numpy as np
import pytest

from mocap import kernels
import mocap
from mocap import Motion, Skeleton
from mocap.cli import sample_path

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"
BOXING = DATA / "assimp_boxing-toes.bvh"
CHARACTERS = [1, 10, 100, 1000]  # simultaneous characters, the crowd the original work names


_started = {}


def pytest_collection_finish(session):
    _started.update(t0=time.monotonic(), n=len(session.items), done=0, suite=None)


def pytest_runtest_logstart(nodeid, location):
    """A line as each suite starts: which, how far through the run, the time so far."""
    suite = nodeid.split("::")[0]
    if suite != _started.get("suite") and "t0" in _started:
        elapsed = time.monotonic() - _started["t0"]
        reporter = _config.pluginmanager.get_plugin("terminalreporter")
        reporter.write_line(f"bench: {suite} (case {_started['done'] + 1} of {_started['n']}, {elapsed / 60:.1f} min so far)")
        _started["suite"] = suite
    _started["done"] = _started.get("done", 0) + 1


def pytest_configure(config):
    global _config
    _config = config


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
    """``boxing_files`` in a session folder."""
    return boxing_files(tmp_path_factory.mktemp("parse"))


def boxing_files(folder):
    """The boxing clip with its header fixed to its 3070 rows (pybvh refuses the original), and
    a ~100 MB file of its motion rows repeated, written in ``folder``: ``{"boxing": path, "100MB": path}``."""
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
    """The bundled CMU walk (31 joints, 7 End Sites), its rows tiled to ``n_frames`` (``tiled``)."""
    return tiled(_walk(), n_frames)


def tiled(motion, n_frames):
    """A Y-up clip's rows tiled to ``n_frames``, each copy moved on by the clip's own horizontal
    travel (of the first joint whose position channels move) so the walker goes on instead of
    jumping back (the cycle still restarts at each seam)."""
    reps = -(-n_frames // motion.n_frames)
    channels = np.tile(motion.channels, (reps, 1))
    pos_cols = motion.skeleton.pos_cols
    cols = next(c for c in pos_cols if (c >= 0).all() and np.ptp(motion.channels[:, c], axis=0).any())
    travel = motion.channels[-1, cols] - motion.channels[0, cols]
    travel[1] = 0.0  # horizontal only (Y up)
    channels[:, cols] += np.repeat(np.arange(reps), motion.n_frames)[:, None] * travel
    return motion.with_channels(channels[:n_frames])


def replicated_walk(copies, n_frames):
    """``copies`` CMU walkers in one skeleton (a ROOT each, names suffixed ``#k``; 38 joints per
    copy, End Sites included), each playing the tiled walk from its own frame: FK's cost against
    the joint count on a real hierarchy."""
    walk = tiled_walk(n_frames + 7 * copies)
    sk = walk.skeleton
    n, c = sk.n_joints, sk.n_channels

    def shifted(a, by):
        return np.concatenate([np.where(a >= 0, a + k * by, a) for k in range(copies)])

    skeleton = Skeleton(names=tuple(f"{name}#{k}" for k in range(copies) for name in sk.names),
                        parents=shifted(sk.parents, n).astype(np.int32), offsets=np.tile(sk.offsets, (copies, 1)),
                        end_site=np.tile(sk.end_site, copies), channel_start=shifted(sk.channel_start, c).astype(np.int32),
                        channel_count=np.tile(sk.channel_count, copies), pos_cols=shifted(sk.pos_cols, c).astype(np.int32),
                        rot_cols=shifted(sk.rot_cols, c).astype(np.int32), rot_axes=np.tile(sk.rot_axes, (copies, 1)))
    channels = np.concatenate([walk.channels[7 * k:7 * k + n_frames] for k in range(copies)], axis=1)
    return Motion(skeleton, channels, walk.frame_time)
