"""Batch forward kinematics straight from BVH channel rows.

One loop over a parents array per frame, ``prange`` over blocks of frames. ``forward_kinematics``
runs four frames at once in ``simd`` lanes (the channels of four rows transposed into a (C, 4)
block, each joint's pose four frames wide, the lanes written back as rows): the helpers here take
a (C,) row or a (C, 4) block alike (``simd.row``), the same arithmetic and the same bits either way.
The skeleton is given as one ``Layout``, the structure-of-arrays that ``mocap.Skeleton`` holds
(``Skeleton.layout``, built once). Rotation channels are in degrees (as BVH stores them);
everything returned is in the file's units.
"""

from typing import NamedTuple

import numpy as np

from . import simd
from .jit import kernel, prange
from .rotations import quat_mul, quat_mul_axis, quat_rotate, sincos_half_deg

BLOCK = 64  # frames a thread takes at a time, its scratch rows allocated once for them (a multiple of simd.WIDTH)
POSE = 7  # a joint's world pose: position x, y, z, then rotation w, x, y, z


class Layout(NamedTuple):
    """A skeleton's arrays as the kernels take them.

    parents: (J,) int32, -1 for roots. offsets: (J, 3) float64 OFFSETs in the parent's frame.
    pos_cols: (J, 3) int32 column of the X/Y/Z position channel in a frame row, -1 where absent (a
    position channel *replaces* that component of the OFFSET, for the root as for any joint).
    rot_cols, rot_axes: (J, 3) int32 columns and axis codes (0 = X, 1 = Y, 2 = Z) of the rotation
    channels in the order listed, composed intrinsically; -1 pads joints with fewer than three.
    """

    parents: np.ndarray
    offsets: np.ndarray
    pos_cols: np.ndarray
    rot_cols: np.ndarray
    rot_axes: np.ndarray


@kernel
def _channel(row, col, default):
    """Channel ``col`` of ``row`` (C,) or of a (C, 4) block, ``default`` where ``col`` is -1."""
    return simd.row(row, col) if col >= 0 else simd.fill(row, default)


@kernel(inline=True)
def _local_rotation(layout, j, cos_half, sin_half):
    """``(w, x, y, z)``: joint ``j``'s rotation channels composed in their order, from the half-angle
    cosines and sines of its frame row (C,), or of four frames' (C, 4)."""
    w, x, y, z = simd.fill(cos_half, 1.0), simd.fill(cos_half, 0.0), simd.fill(cos_half, 0.0), simd.fill(cos_half, 0.0)
    for r in range(3):
        c = layout.rot_cols[j, r]
        if c < 0:
            break
        w, x, y, z = quat_mul_axis(w, x, y, z, layout.rot_axes[j, r], simd.row(cos_half, c), simd.row(sin_half, c))
    return w, x, y, z


@kernel(inline=True)
def _half_angles(cos_half, sin_half, row):
    """``cos_half, sin_half`` (C,) out: the half-angle cosines and sines of the channel values ``row``
    (C,) in degrees, the whole row at once (this loop vectorizes); or (C, 4) of a (C, 4) block."""
    for c in range(row.shape[0]):
        s, co = sincos_half_deg(simd.row(row, c))
        simd.set_row(sin_half, c, s)
        simd.set_row(cos_half, c, co)


@kernel(inline=True)
def _step(world_pos, world_rot, n, k, p, tx, ty, tz, w, x, y, z):
    """The FK step: joint ``k`` of frame ``n`` at its parent ``p``'s world pose (row ``p`` of
    ``world_pos`` (N, K, 3) and ``world_rot`` (N, K, 4); -1: a root, in the world) moved by its
    local translation ``t`` and turned by its local rotation ``(w, x, y, z)``, written to row ``k``.
    Inlined (``jit.kernel``): called, it ran FK at half to two thirds of its speed, counting the
    references to the arrays it takes. Its statements' order (the parent's rotation read, then its
    position) is part of its arithmetic: fast-math reassociates the sums by where their terms come
    from, so ``_step_lanes`` keeps it to give the same bits."""
    if p >= 0:
        pw, px, py, pz = world_rot[n, p, 0], world_rot[n, p, 1], world_rot[n, p, 2], world_rot[n, p, 3]
        rx, ry, rz = quat_rotate(pw, px, py, pz, tx, ty, tz)
        tx, ty, tz = world_pos[n, p, 0] + rx, world_pos[n, p, 1] + ry, world_pos[n, p, 2] + rz
        w, x, y, z = quat_mul(pw, px, py, pz, w, x, y, z)
    world_pos[n, k, 0], world_pos[n, k, 1], world_pos[n, k, 2] = tx, ty, tz
    world_rot[n, k, 0], world_rot[n, k, 1], world_rot[n, k, 2], world_rot[n, k, 3] = w, x, y, z


@kernel(parallel=True)
def forward_kinematics(world_pos, world_rot, channels, frames, joints, sub_parents, layout):
    """World positions and rotations of a subset of joints over a subset of frames.

    world_pos: (N, K, 3) out. world_rot: (N, K, 4) out, quaternions ``(w, x, y, z)``; either may
    have no rows (0, K, .): not wanted, not written (the rotations are computed all the same).
    channels: (F, C) frame rows in file order. frames: (N,) int rows of ``channels`` to evaluate.
    joints: (K,) int joint indices, ascending and closed under parents.
    sub_parents: (K,) int position of each joint's parent *within ``joints``*, -1 for roots.
    layout: the skeleton's ``Layout``.
    """
    n_frames, n_channels, n_joints, lanes = frames.shape[0], channels.shape[1], joints.shape[0], simd.WIDTH
    for b in prange((n_frames + BLOCK - 1) // BLOCK):
        angles, cos_half, sin_half = np.empty((n_channels, lanes)), np.empty((n_channels, lanes)), np.empty((n_channels, lanes))
        pose = np.empty((n_joints * POSE, lanes))  # row POSE * k + a: component a of joint k
        for n in range(b * BLOCK, min(n_frames, (b + 1) * BLOCK), lanes):
            m = min(lanes, n_frames - n)  # frames in these lanes; the others repeat the last one
            _gather(angles, channels, (frames[n], frames[n + min(1, m - 1)], frames[n + min(2, m - 1)], frames[n + m - 1]))
            _half_angles(cos_half, sin_half, angles)
            for k in range(n_joints):
                j = joints[k]
                tx, ty, tz = _channel(angles, layout.pos_cols[j, 0], layout.offsets[j, 0]), _channel(
                    angles, layout.pos_cols[j, 1], layout.offsets[j, 1]), _channel(angles, layout.pos_cols[j, 2], layout.offsets[j, 2])
                w, x, y, z = _local_rotation(layout, j, cos_half, sin_half)
                _step_lanes(world_pos, world_rot, pose, n, m, k, sub_parents[k], tx, ty, tz, w, x, y, z)


@kernel(inline=True)
def _step_lanes(world_pos, world_rot, pose, n, m, k, p, tx, ty, tz, w, x, y, z):
    """``_step`` on four frames: joint ``k``'s world pose from its parent ``p``'s, rows ``POSE * p ..``
    of ``pose`` (K * POSE, 4), into rows ``POSE * k ..`` and into frames ``n .. n + m - 1`` of
    ``world_pos`` (N, K, 3) and ``world_rot`` (N, K, 4) where they have rows. Its statements in
    ``_step``'s order."""
    if p >= 0:
        q = POSE * p
        pw, px, py, pz = simd.row(pose, q + 3), simd.row(pose, q + 4), simd.row(pose, q + 5), simd.row(pose, q + 6)
        rx, ry, rz = quat_rotate(pw, px, py, pz, tx, ty, tz)
        tx, ty, tz = simd.row(pose, q) + rx, simd.row(pose, q + 1) + ry, simd.row(pose, q + 2) + rz
        w, x, y, z = quat_mul(pw, px, py, pz, w, x, y, z)
    q = POSE * k
    simd.set_row(pose, q, tx)
    simd.set_row(pose, q + 1, ty)
    simd.set_row(pose, q + 2, tz)
    simd.set_row(pose, q + 3, w)
    simd.set_row(pose, q + 4, x)
    simd.set_row(pose, q + 5, y)
    simd.set_row(pose, q + 6, z)
    if world_pos.shape[0]:
        simd.store_rows(world_pos, n, m, k, (tx, ty, tz))
    if world_rot.shape[0]:
        simd.store_rows(world_rot, n, m, k, (w, x, y, z))


@kernel(inline=True)
def _gather(angles, channels, rows):
    """``angles`` (C, 4) out: row ``rows[l]`` of ``channels`` (F, C) as lane ``l``, four columns at a time."""
    n_channels = channels.shape[1]
    for c in range(0, n_channels - simd.WIDTH + 1, simd.WIDTH):
        a0, a1, a2, a3 = simd.columns(channels, rows, c)
        simd.set_row(angles, c, a0)
        simd.set_row(angles, c + 1, a1)
        simd.set_row(angles, c + 2, a2)
        simd.set_row(angles, c + 3, a3)
    for c in range(n_channels - n_channels % simd.WIDTH, n_channels):
        for lane in range(simd.WIDTH):
            angles[c, lane] = channels[rows[lane], c]


@kernel(inline=True)
def translation(layout, translations, moving, n, j):
    """Joint ``j``'s translation at frame ``n``: its column ``moving[j]`` of ``translations`` (F, M, 3)
    where it has one (>= 0), else its OFFSET."""
    m = moving[j]
    if m >= 0:
        return translations[n, m, 0], translations[n, m, 1], translations[n, m, 2]
    return layout.offsets[j, 0], layout.offsets[j, 1], layout.offsets[j, 2]


@kernel(inline=True)
def _refresh_frame(world_pos, world_rot, layout, translations, moving, local_rot, n, joints):
    """``forward_kinematics_local`` at frame ``n``: ``joints`` (K,) ascending, recomputed in place."""
    for k in range(joints.shape[0]):
        j = joints[k]
        tx, ty, tz = translation(layout, translations, moving, n, j)
        _step(world_pos, world_rot, n, j, layout.parents[j], tx, ty, tz,
              local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3])


@kernel(parallel=True)
def forward_kinematics_local(world_pos, world_rot, layout, translations, moving, local_rot, frames, joints):
    """World positions and rotations of ``joints`` at ``frames``, in place, from local ones.

    world_pos, world_rot: (F, J, 3), (F, J, 4) in and out: rows ``frames`` (N,) of ``joints`` (K,)
    (ascending) are recomputed; every other joint keeps its values, so a joint's parent must be
    in ``joints`` or already up to date. layout: the skeleton's ``Layout``; each joint's
    translation in its parent's frame is its offset, unless ``moving`` (J,) gives its column in
    ``translations`` (F, M, 3) (the joints with position channels; -1 for the others).
    local_rot: (F, J, 4) each joint's rotation in its parent's frame.
    """
    for i in prange(frames.shape[0]):
        _refresh_frame(world_pos, world_rot, layout, translations, moving, local_rot, frames[i], joints)


@kernel(parallel=True)
def working_pose(world_pos, world_rot, local_rot, translations, src_pos, src_rot, channels, layout, movers, moving):
    """A clip's working pose from its BVH rows, in one pass: one Euler conversion, one FK.

    local_rot: (F, J, 4) out, each joint's rotation in its parent's frame (``local_rotations``').
    translations: (F, M, 3) out, the translations of ``movers`` (M,), the joints with position
    channels (their OFFSETs, the channels in); ``moving`` (J,) each joint's column there, -1 for
    the others. world_pos, world_rot: (F, J, 3), (F, J, 4) out, FK of them
    (``forward_kinematics_local``'s arithmetic), and src_pos, src_rot their copies. channels: (F,
    C) rows (degrees); layout: the skeleton's ``Layout``.
    """
    n_frames, n_joints = channels.shape[0], local_rot.shape[1]
    for b in prange((n_frames + BLOCK - 1) // BLOCK):
        cos_half, sin_half = np.empty(channels.shape[1]), np.empty(channels.shape[1])
        every = np.arange(n_joints)
        for n in range(b * BLOCK, min(n_frames, (b + 1) * BLOCK)):
            row = channels[n]
            _half_angles(cos_half, sin_half, row)
            for m in range(movers.shape[0]):
                j = movers[m]
                for a in range(3):
                    translations[n, m, a] = _channel(row, layout.pos_cols[j, a], layout.offsets[j, a])
            for j in range(n_joints):
                w, x, y, z = _local_rotation(layout, j, cos_half, sin_half)
                local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3] = w, x, y, z
            _refresh_frame(world_pos, world_rot, layout, translations, moving, local_rot, n, every)
            for j in range(n_joints):
                for a in range(3):
                    src_pos[n, j, a] = world_pos[n, j, a]
                for a in range(4):
                    src_rot[n, j, a] = world_rot[n, j, a]


@kernel(parallel=True)
def local_rotations(local_rot, channels, layout, joints):
    """Rotations of ``joints`` (K,) in their parents' frames, straight from BVH channel rows.

    local_rot: (F, K, 4) out, quaternions ``(w, x, y, z)``; the identity for joints without
    rotation channels. channels: (F, C) rows (degrees). layout: the skeleton's ``Layout``. Four
    frames at a time in ``simd`` lanes.
    """
    n_frames, n_channels, lanes = channels.shape[0], channels.shape[1], simd.WIDTH
    for b in prange((n_frames + BLOCK - 1) // BLOCK):
        angles, cos_half, sin_half = np.empty((n_channels, lanes)), np.empty((n_channels, lanes)), np.empty((n_channels, lanes))
        for n in range(b * BLOCK, min(n_frames, (b + 1) * BLOCK), lanes):
            m = min(lanes, n_frames - n)  # frames in these lanes; the others repeat the last one
            _gather(angles, channels, (n, n + min(1, m - 1), n + min(2, m - 1), n + m - 1))
            _half_angles(cos_half, sin_half, angles)
            for k in range(joints.shape[0]):
                simd.store_rows(local_rot, n, m, k, _local_rotation(layout, joints[k], cos_half, sin_half))
