"""Kernel suites on the CMU walk (tiled) over clip length and threads: tree FABRIK with
sub-bases (both hands and the head from the chest), limited FABRIK (the arm within cones and a
hinge, from the captured pose), and positions back to rotations (the whole write-back of a limb
edit: rotations, continuous Euler channels)."""

import numpy as np
import pytest

import mocap
from bench.conftest import tiled_walk
from mocap.humanoid import humanoid

FRAMES = [1_000, 10_000, 100_000]


def _hands(motion, body):
    pose = motion.fk().positions
    out = {}
    for side in ("left", "right"):
        s, w = body.joint(f"{side}_shoulder"), body.joint(f"{side}_wrist")
        out[motion.skeleton.names[w]] = pose[:, s] + 0.8 * (pose[:, w] - pose[:, s]) + [0.0, 0.5, 0.5]
    return out


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("n_frames", FRAMES)
def test_tree_both_hands(benchmark, threads, n_frames, n_threads):
    walk = tiled_walk(n_frames)
    body = humanoid(walk.skeleton)
    targets = _hands(walk, body)
    threads(n_threads)
    mocap.solve_tree(walk[:100], {k: v[:100] for k, v in targets.items()}, body.joint("chest"))
    _, report = benchmark.pedantic(mocap.solve_tree, args=(walk, targets, body.joint("chest")), rounds=3, iterations=1)
    assert report.reached.mean() > 0.99
    benchmark.extra_info.update(frames=n_frames, threads=n_threads, frames_per_s=n_frames / benchmark.stats["min"])


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("n_frames", FRAMES)
def test_limited_arm(benchmark, threads, n_frames, n_threads):
    walk = tiled_walk(n_frames)
    body = humanoid(walk.skeleton)
    target = _hands(walk, body)["LeftHand"]
    limits = {"LeftArm": mocap.Limit.cone_deg(60, 60, 60, 60), "LeftForeArm": mocap.Limit.hinge_deg(-30, 120)}
    threads(n_threads)
    mocap.solve_chain(walk[:100], "LeftHand", target[:100], "LeftArm", limits=limits)
    _, report = benchmark.pedantic(mocap.solve_chain, args=(walk, "LeftHand", target, "LeftArm"), kwargs={"limits": limits},
                                   rounds=3, iterations=1)
    assert np.isfinite(report.residual).all()
    benchmark.extra_info.update(frames=n_frames, threads=n_threads, frames_per_s=n_frames / benchmark.stats["min"],
                                reached=float(report.reached.mean()))


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("n_frames", FRAMES)
def test_positions_to_rotations(benchmark, threads, n_frames, n_threads):
    """The write-back alone: a limb's solved positions to rotations and Euler channels (the
    chain solved with 1 iteration, its targets where the capture has them)."""
    walk = tiled_walk(n_frames)
    body = humanoid(walk.skeleton)
    wrist = body.joint("left_wrist")
    target = walk.fk(joints=[wrist]).positions[:, -1]
    threads(n_threads)
    args = (walk, wrist, target, body.joint("left_shoulder"))
    mocap.solve_chain(walk[:100], wrist, target[:100], args[3], max_iterations=1)
    edited, _ = benchmark.pedantic(mocap.solve_chain, args=args, kwargs={"max_iterations": 1}, rounds=3, iterations=1)
    np.testing.assert_allclose(edited.fk(joints=[wrist]).positions[:, -1], target, atol=1e-6)
    benchmark.extra_info.update(frames=n_frames, threads=n_threads, frames_per_s=n_frames / benchmark.stats["min"])
