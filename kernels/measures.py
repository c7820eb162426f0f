"""Measures over a clip's frames: the largest turn a frame among joints; between two clips (a
retarget's source and result), per pair of joints the largest gap of their turns, bone directions
or positions.

Angles in radians, the short way round; quaternions ``(w, x, y, z)``.
"""

import math

import numpy as np

from .fk import BLOCK, _half_angles, _local_rotation
from .jit import kernel, prange
from .rotations import quat_mul


@kernel(inline=True)
def _angle(dot):
    """The turn between two unit quaternions whose dot product is ``dot``."""
    return 2.0 * math.acos(min(abs(dot), 1.0))


@kernel(parallel=True)
def largest_local_turns(turn, channels, layout, joints):
    """turn: (F - 1,) out: the largest turn, among ``joints`` (K,), of a joint's rotation in its
    parent's frame from each frame to the next. channels: (F, C) BVH rows (degrees); layout: the
    skeleton's ``Layout`` (``mocap.kernels.fk``)."""
    n_steps = turn.shape[0]
    for b in prange((n_steps + BLOCK - 1) // BLOCK):
        cos_half, sin_half = np.empty(channels.shape[1]), np.empty(channels.shape[1])
        before = np.empty((joints.shape[0], 4))
        start = b * BLOCK
        _half_angles(cos_half, sin_half, channels[start])
        for k in range(joints.shape[0]):
            before[k, 0], before[k, 1], before[k, 2], before[k, 3] = _local_rotation(layout, joints[k], cos_half, sin_half)
        for n in range(start, min(n_steps, start + BLOCK)):
            _half_angles(cos_half, sin_half, channels[n + 1])
            largest = 0.0
            for k in range(joints.shape[0]):
                w, x, y, z = _local_rotation(layout, joints[k], cos_half, sin_half)
                largest = max(largest, _angle(w * before[k, 0] + x * before[k, 1] + y * before[k, 2] + z * before[k, 3]))
                before[k, 0], before[k, 1], before[k, 2], before[k, 3] = w, x, y, z
            turn[n] = largest


@kernel(parallel=True)
def turn_gaps(gap, a, b, a_joints, b_joints, reference):
    """gap: (K,) out: per pair ``(a_joints[k], b_joints[k])`` the largest angle over frames
    between the two joints' world turns from frame ``reference``, ``a[n] a[reference]^-1`` and
    ``b[n] b[reference]^-1``; a, b: (F, Ja, 4), (F, Jb, 4) world rotations."""
    for k in prange(gap.shape[0]):
        i, j = a_joints[k], b_joints[k]
        # (a r_a^-1) . (b r_b^-1) = (a^-1 b) . (r_a^-1 r_b): the turns' dot product from the relative rotations
        ra, rb = a[reference, i], b[reference, j]
        w1, x1, y1, z1 = quat_mul(ra[0], -ra[1], -ra[2], -ra[3], rb[0], rb[1], rb[2], rb[3])
        largest = 0.0
        for n in range(a.shape[0]):
            qa, qb = a[n, i], b[n, j]
            w0, x0, y0, z0 = quat_mul(qa[0], -qa[1], -qa[2], -qa[3], qb[0], qb[1], qb[2], qb[3])
            largest = max(largest, _angle(w0 * w1 + x0 * x1 + y0 * y1 + z0 * z1))
        gap[k] = largest


@kernel(parallel=True)
def direction_gaps(gap, a, b, a_bones, b_bones):
    """gap: (K,) out: per pair of bones the largest angle over frames between their directions,
    bone ``k`` from joint ``a_bones[k, 0]`` to ``a_bones[k, 1]`` in ``a`` (F, Ja, 3) and likewise
    in ``b`` (F, Jb, 3) (positions)."""
    for k in prange(gap.shape[0]):
        i0, i1, j0, j1 = a_bones[k, 0], a_bones[k, 1], b_bones[k, 0], b_bones[k, 1]
        largest = 0.0
        for n in range(a.shape[0]):
            ux, uy, uz = a[n, i1, 0] - a[n, i0, 0], a[n, i1, 1] - a[n, i0, 1], a[n, i1, 2] - a[n, i0, 2]
            vx, vy, vz = b[n, j1, 0] - b[n, j0, 0], b[n, j1, 1] - b[n, j0, 1], b[n, j1, 2] - b[n, j0, 2]
            size = math.sqrt((ux * ux + uy * uy + uz * uz) * (vx * vx + vy * vy + vz * vz))
            cos = (ux * vx + uy * vy + uz * vz) / size if size > 0.0 else 1.0
            largest = max(largest, math.acos(max(-1.0, min(cos, 1.0))))
        gap[k] = largest


@kernel
def position_gaps(a, b, a_joints, b_joints, a_origin, b_origin, a_scale, b_scale):
    """``(mean, largest)`` over frames and pairs of the distance between joint ``a_joints[k]``
    of ``a`` (F, Ja, 3) and ``b_joints[k]`` of ``b`` (F, Jb, 3) (positions), each taken from its
    clip's joint ``a_origin`` (``b_origin``) and divided by ``a_scale`` (``b_scale``)."""
    total, largest = 0.0, 0.0
    for n in range(a.shape[0]):
        for k in range(a_joints.shape[0]):
            i, j = a_joints[k], b_joints[k]
            d2 = 0.0
            for c in range(3):
                d = (a[n, i, c] - a[n, a_origin, c]) / a_scale - (b[n, j, c] - b[n, b_origin, c]) / b_scale
                d2 += d * d
            d = math.sqrt(d2)
            total += d
            largest = max(largest, d)
    return total / max(a.shape[0] * a_joints.shape[0], 1), largest
