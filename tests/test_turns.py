"""Turns over a clip (``kernels.turns``) against scipy's rotations, jitted and as plain Python."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap.kernels import turns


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
