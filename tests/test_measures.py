"""Turns over a clip (``kernels.turns``) against scipy's rotations, jitted and as plain Python."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap.kernels import measures as turns


def _local(motion, j):
    """(F,) scipy rotations of joint ``j`` in its parent's frame, from its channels (intrinsic order)."""
    sk = motion.skeleton
    order = "".join("XYZ"[a] for a in sk.rot_axes[j])
    return Rotation.from_euler(order, motion.channels[:, sk.rot_cols[j]], degrees=True)


@pytest.mark.parametrize("jit", [True, False])
def test_largest_local_turns_are_the_largest_joint_turn_a_frame(clip, jit):
    motion = clip[:40]
    sk = motion.skeleton
    joints = np.flatnonzero((sk.rot_cols >= 0).all(1))
    expected = np.max([(_local(motion, j)[1:] * _local(motion, j)[:-1].inv()).magnitude() for j in joints], axis=0)
    got = np.empty(motion.n_frames - 1)
    kernel = turns.largest_local_turns if jit else turns.largest_local_turns.py_func
    kernel(got, np.ascontiguousarray(motion.channels), sk.layout, joints)
    np.testing.assert_allclose(got, expected, atol=1e-7)  # (arccos near 1: ~sqrt(eps) radians)


@pytest.mark.parametrize("jit", [True, False])
def test_turn_gaps_are_the_largest_angle_between_turns(jit):
    rng = np.random.default_rng(3)
    a, b = (Rotation.random(50 * k, random_state=rng) for k in (3, 2))
    qa, qb = (np.roll(r.as_quat(), 1, axis=1).reshape(50, -1, 4) for r in (a, b))  # (w, x, y, z)
    pairs = (np.array([0, 2, 1]), np.array([1, 0, 1]))
    gap = np.empty(3)
    (turns.turn_gaps if jit else turns.turn_gaps.py_func)(gap, qa, qb, *pairs, 7)
    ra, rb = (Rotation.from_quat(np.roll(q, -1, axis=2).reshape(-1, 4)) for q in (qa, qb))
    for k, (i, j) in enumerate(zip(*pairs)):
        ta = ra[i::3] * ra[7 * 3 + i].inv()
        tb = rb[j::2] * rb[7 * 2 + j].inv()
        np.testing.assert_allclose(gap[k], (ta.inv() * tb).magnitude().max(), atol=1e-7)


@pytest.mark.parametrize("jit", [True, False])
def test_direction_and_position_gaps_of_two_clips(walk, jit):
    a = walk[:60].fk().positions
    b = walk[200:260].fk().positions * 1.7
    ix = walk.skeleton.index
    bones = np.array([[ix("LeftUpLeg"), ix("LeftLeg")], [ix("RightUpLeg"), ix("RightLeg")], [ix("LeftArm"), ix("LeftForeArm")]])
    other = bones[[1, 0, 2]]
    gap = np.empty(3)
    (turns.direction_gaps if jit else turns.direction_gaps.py_func)(gap, a, b, bones, other)
    u, v = (p[:, e[:, 1]] - p[:, e[:, 0]] for p, e in ((a, bones), (b, other)))
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    np.testing.assert_allclose(gap, np.arccos(np.clip(cos, -1, 1)).max(0), atol=1e-7)
    joints, others = np.array([3, 8, 20]), np.array([8, 3, 21])
    mean, largest = (turns.position_gaps if jit else turns.position_gaps.py_func)(a, b, joints, others, 0, 0, 2.0, 3.4)
    d = np.linalg.norm((a[:, joints] - a[:, :1]) / 2.0 - (b[:, others] - b[:, :1]) / 3.4, axis=-1)
    np.testing.assert_allclose([mean, largest], [d.mean(), d.max()], rtol=1e-12)
