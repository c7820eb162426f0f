"""Batch FK throughput over clip length and threads, beside pybvh's FK and a numpy FK."""

import numpy as np
import pytest

from bench import peers
from bench.conftest import CHARACTERS, replicated_walk, tiled_walk

JOINTS = 31  # real joints of the CMU skeleton (its 7 End Sites are computed too, not counted)
FRAMES = [1_000, 10_000, 100_000, 1_000_000]


def _record(benchmark, n_frames):
    benchmark.extra_info.update(frames=n_frames, joints=JOINTS,
                                joint_frames_per_s=JOINTS * n_frames / benchmark.stats["min"])


@pytest.mark.parametrize("buffers", ["fresh", "reused"])
@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("n_frames", FRAMES)
def test_fk_fabrik_mocap(benchmark, threads, n_frames, n_threads, buffers):
    """``fresh``: ``motion.fk()`` allocating its output (the OS zeroes new pages, which at 1M
    frames is a third of the time); ``reused``: ``motion.fk(out=...)``, the kernel alone."""
    motion = tiled_walk(n_frames)
    threads(n_threads)
    n = motion.skeleton.n_joints
    out = (np.empty((n_frames, n, 3)), np.empty((n_frames, n, 4))) if buffers == "reused" else None
    pose = benchmark.pedantic(motion.fk, kwargs={"out": out}, rounds=5 if n_frames >= 100_000 else 20, iterations=1,
                              warmup_rounds=1)
    ref = peers.numpy_fk(motion[:1000])
    np.testing.assert_allclose(pose.positions[:1000], ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    _record(benchmark, n_frames)
    benchmark.extra_info["threads"] = n_threads


@pytest.mark.parametrize("n_frames", FRAMES)
def test_fk_numpy(benchmark, n_frames):
    motion = tiled_walk(n_frames)
    pos = benchmark.pedantic(peers.numpy_fk, args=(motion,), rounds=3 if n_frames >= 100_000 else 10, iterations=1)
    np.testing.assert_allclose(pos[:500], motion[:500].fk().positions, rtol=0, atol=1e-9 * np.abs(pos).max())
    _record(benchmark, n_frames)


@pytest.mark.parametrize("n_frames", FRAMES)
def test_fk_pybvh(benchmark, n_frames):
    import pybvh

    from mocap.cli import sample_path

    clip = pybvh.read_bvh_file(sample_path())
    reps = -(-n_frames // clip.frame_count)
    root = np.tile(clip.root_pos, (reps, 1))[:n_frames]
    angles = np.tile(clip.joint_angles, (reps, 1, 1))[:n_frames]
    pos = benchmark.pedantic(pybvh.frames_to_node_positions, args=(clip, root, angles),
                             rounds=3 if n_frames >= 100_000 else 10, iterations=1)
    np.testing.assert_allclose(pos[:500], tiled_walk(500).fk().positions, rtol=0, atol=1e-9 * np.abs(pos).max())
    _record(benchmark, n_frames)


@pytest.mark.parametrize("n_characters", CHARACTERS)
@pytest.mark.parametrize("n_threads", [1, 2])
def test_fk_characters(benchmark, threads, n_characters, n_threads):
    """Characters' clips (1,000 frames each) through FK one after another: the per-call cost."""
    clips = [tiled_walk(1_000 + k % 100) for k in range(n_characters)]
    threads(n_threads)
    clips[0].fk()
    poses = benchmark.pedantic(lambda: [c.fk() for c in clips], rounds=3 if n_characters < 1000 else 1, iterations=1)
    for c, pose in zip(clips[:: max(1, n_characters // 10)], poses[:: max(1, n_characters // 10)]):
        ref = peers.numpy_fk(c[:100])
        np.testing.assert_allclose(pose.positions[:100], ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    frames = sum(c.n_frames for c in clips)
    benchmark.extra_info.update(characters=n_characters, frames=frames, threads=n_threads, frames_per_s=frames / benchmark.stats["min"])


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("copies", [1, 4, 16, 64])
def test_fk_joints(benchmark, threads, copies, n_threads):
    """FK against the joint count: 1 to 64 walkers in one skeleton (38 to 2,432 joints, End Sites
    included), 1,000 frames, into reused buffers."""
    motion = replicated_walk(copies, 1_000)
    threads(n_threads)
    n = motion.skeleton.n_joints
    out = (np.empty((1_000, n, 3)), np.empty((1_000, n, 4)))
    pose = benchmark.pedantic(motion.fk, kwargs={"out": out}, rounds=10, iterations=1, warmup_rounds=1)
    walk, k = tiled_walk(1_000 + 7 * copies), copies - 1  # the last walker against the walk alone
    ref = walk.with_channels(walk.channels[7 * k:7 * k + 1_000]).fk().positions
    np.testing.assert_allclose(pose.positions[:, k * walk.skeleton.n_joints:], ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    benchmark.extra_info.update(frames=1_000, joints=n, threads=n_threads, joint_frames_per_s=n * 1_000 / benchmark.stats["min"])
