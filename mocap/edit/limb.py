"""Three-joint limbs (hip, knee, ankle; shoulder, elbow, wrist) onto their targets in closed
form, as a change of the pose they start from.

The middle joint turns about its hinge axis (fixed in the upper bone's frame: the axis the
capture bends it about, over the clip) by the smallest angle that makes the limb as long as the
distance to the target, of the two such turns the one continuing the frame before's bend (the
capture's side where both do), then the upper joint swings the whole limb onto the target's direction.
So the knee or elbow stays on its hinge, passes through straight as smoothly as it bends, nothing
twists, and a target at the end's own place gives back the pose exactly: the edit is a
continuous change of the capture, never a re-solve that may pick another bend plane where the
limb is nearly straight. A pole point turns the limb about its own line afterwards (an elbow or
knee swivelled to keep a joint limit).
"""

import numpy as np

from mocap.kernels import limb as kernels
from mocap.arrays import norms, unit
from mocap.rotations import quat_conj, quat_rotate

NEAR = np.radians(2.0)  # bends this close to the frame before's are both continuous: the capture's side wins
STRAIGHTISH = np.radians(30.0)  # bends this close to straight change no faster than a solve's max_step
SOFT_BEND = np.radians(15.0)  # a limb stretched straighter than this towards a target nears straight ever more slowly
BENT = np.sin(np.radians(5.0))  # an elbow or knee bent less than this has no side to reverse
_LIMB, _ONE, _BACK = np.array([[1, 2, 3]]), np.ones(1), -np.sin(NEAR)  # (``homed_sides``: a limb's rows, its bend's sine past which it is bent back)


def hinge_axis(positions, rotations, joints):
    """(3,) the axis a limb's middle joint bends about, in the upper joint's frame: the mean over
    frames of the bend plane's normal (weighted by how bent), from positions (F, J, 3) and world
    rotations (F, J, 4). joints: (upper, middle, end)."""
    out = np.empty(3)
    kernels.bend_normal(out, positions, rotations, *(int(j) for j in joints))
    return unit(out)


def bone_scale(rest, limbs):
    """(L,) the product of each limb's two bones' lengths in the positions ``rest`` (J, 3) (the
    bones are rigid)."""
    a, b, c = limbs.T
    return np.maximum(norms(rest[b] - rest[a]) * norms(rest[c] - rest[b]), 1e-300)


def bends(pose, limbs, hinges, frames, scale):
    """(N, L) the sines of L limbs' bends at ``frames`` (N,) of ``pose`` ``(positions (F, J, 3),
    world rotations (F, J, 4))``, signed against their hinge axes ``hinges`` (L, 3), ``scale``
    (L,) their ``bone_scale`` (``kernels.limb.bend_sines``)."""
    out = np.empty((frames.size, len(limbs)))
    kernels.bend_sines(out, pose[0], pose[1], frames, limbs, hinges, scale)
    return out


def restarts(frames):
    """(N,) int8 of ascending ``frames`` (N,): 1 where a frame does not follow the one before, 2 at
    the clip's first frame (nothing before it), else 0 (as the limb kernels take them)."""
    frames = np.asarray(frames)
    out = np.ones(frames.size, np.int8)
    np.not_equal(frames[1:] - frames[:-1], 1, out=out[1:], casting="unsafe")
    out[frames == 0] = 2
    return out


def two_bone(positions, rotations, parents, joints, axis, targets, frames, pole=None, hold_end=False, sides=None, max_step=0.0):
    """Local rotations that put a limb's end on ``targets`` (N, 3), or as near as it reaches.

    positions, rotations: (N, J, 3), (N, J, 4) the pose solved from (world). parents: (J,).
    joints: (upper, middle, end) indices; axis: (3,) the middle joint's hinge axis in the upper
    joint's frame (``hinge_axis``), or (N, 3) one a row. frames: (N,) the rows' frames,
    ascending. pole: (N, 3) points the middle joint is turned towards about the limb's line (NaN
    rows: none). hold_end: the end keeps its
    world rotation (a planted foot), else its local one; or (N,) how much it keeps its world
    rotation (0 its local one, between: blended). sides: (N,) +1 or -1, which way each frame's
    middle joint bends (about ``axis``; default: continuing from frame to frame); never further
    back than the pose solved from. max_step: radians a frame, the fastest a bend forced over to
    the other side crosses, and the fastest one within ``STRAIGHTISH`` of straight changes (0: no
    bound). Returns
    ``(joints (K,), local (N, K, 4), sides (N,))``: the joints whose local rotations change, and
    the sides.
    """
    a, b, c = joints
    n = len(targets)
    cols = np.maximum([parents[a], a, b, c], 0)
    if parents[a] >= 0 and positions.shape[1] == 4 and (cols == np.arange(4)).all():  # the limb's own columns: no copies
        at, rot = positions, rotations
    else:
        at, rot = np.take(positions, cols, axis=1), np.take(rotations, cols, axis=1)
        if parents[a] < 0:
            rot[:, 0] = (1.0, 0.0, 0.0, 0.0)
    hold = np.ascontiguousarray(np.broadcast_to(np.asarray(hold_end, np.float64), (n,)))
    local, side = np.empty((n, 3, 4)), np.empty(n)
    frames = np.asarray(frames)
    kernels.two_bone(local, side, at, rot, np.ascontiguousarray(np.reshape(axis, (-1, 3)), np.float64),
                     np.ascontiguousarray(targets, np.float64), restarts(frames),
                     np.zeros((0, 3)) if pole is None else np.ascontiguousarray(pole, np.float64), hold, not (hold == 1.0).all(),
                     np.zeros(0) if sides is None else np.ascontiguousarray(sides, np.float64), NEAR, float(max_step), STRAIGHTISH)
    held = hold.any()
    return np.array([a, b, c] if held else [a, b]), local if held else local[:, :2], side


def homed_sides(sides, positions, rotations, axis, frames, n_frames):
    """(N,) ``sides`` (a ``two_bone`` solve's at ``frames`` (N,), ascending) with the last frames of
    each run of consecutive frames that the unedited capture follows (it ends before the clip does)
    bent to the capture's side where the capture bends past straight and the solve did not follow
    it (``positions``, ``rotations``: (N, 4, 3), (N, 4, 4), the limb's pose solved from, as
    ``two_bone`` takes it; ``axis``: its hinge axis (3,)): a knee kept forwards while the
    capture's straightens on past straight would cross back in the one frame after the run, a snap.
    None where every run ends on the capture's side."""
    n = len(frames)
    if not n:
        return None
    if frames[-1] - frames[0] == n - 1:  # (one run: most solves)
        if frames[-1] + 1 >= n_frames:
            return None
        ends = np.arange(n - 1, n)
    else:
        ends = np.flatnonzero(np.append(frames[1:] != frames[:-1] + 1, True) & (frames + 1 < n_frames))
    hinge = np.reshape(np.asarray(axis, np.float64), (1, 3))

    def captured_at(rows):  # (the capture's sides at those rows)
        out = np.empty((rows.size, 1))
        kernels.bend_sines(out, positions, rotations, rows, _LIMB, hinge, _ONE)
        return np.where(out[:, 0] > _BACK, 1.0, -1.0)

    ends = ends[sides[ends] != captured_at(ends)]
    if not ends.size:
        return None
    captured, out = captured_at(np.arange(len(frames))), sides.copy()
    for e in ends:
        k = e
        while k > 0 and frames[k - 1] + 1 == frames[k] and sides[k - 1] != captured[k - 1]:
            k -= 1
        out[k:e + 1] = captured[k:e + 1]
    return out


def pole_axes(upper, rotation, targets, poles, axis):
    """(N, 3) axes in the upper joint's frame (its world ``upper`` (N, 3), ``rotation`` (N, 4))
    about which a limb's middle joint bends towards ``poles`` (N, 3): the normal of the plane
    through the upper joint, the target ``targets`` (N, 3) and the pole, so that the limb bends in
    that plane, as a pole vector's does; the hinge ``axis`` (3,) in rows without a pole (NaN) or
    with one on the line to the target."""
    normal = np.cross(poles - upper, targets - upper)
    size = np.linalg.norm(normal, axis=1)
    out = np.tile(np.asarray(axis, np.float64), (len(targets), 1))
    ok = size > 1e-12 * np.linalg.norm(poles - upper, axis=1) * np.linalg.norm(targets - upper, axis=1)  # (False at NaN)
    out[ok] = quat_rotate(quat_conj(rotation[ok]), normal[ok] / size[ok, None])
    return out


def soft_onset(upper, lower):
    """The base-to-end distance of a limb whose bones are ``upper`` and ``lower`` long at which
    ``mocap.kernels.limb.soft_reach`` begins: the middle joint bent ``SOFT_BEND``."""
    return float(np.sqrt(upper * upper + lower * lower + 2.0 * upper * lower * np.cos(SOFT_BEND)))
