"""The hand's reach and the trunk's lean (``mocap.edit.solve``): the eased hand's carry tries
(each try's joint-space layer over the arm at the eases, measured against the arm's speed bounds
and its elbow's side, and the try kept, in one pass over the tries; no pose written) and the
spine's peak speeds under each timing of the trunk's lean."""

import math

import numpy as np

from .jit import exact_kernel
from .rotations import quat_mul, quat_rotate


@exact_kernel
def _quat(local_rot, layers, c, e, f, limb, k):
    """Joint ``limb[k]``'s local rotation at frame ``f`` (the ``e``-th eased row) in try ``c``
    (its layer; -1: the working pose's)."""
    if c >= 0:
        return layers[c, e, k, 0], layers[c, e, k, 1], layers[c, e, k, 2], layers[c, e, k, 3]
    j = limb[k]
    return local_rot[f, j, 0], local_rot[f, j, 1], local_rot[f, j, 2], local_rot[f, j, 3]


@exact_kernel
def _turn(aw, ax, ay, az, bw, bx, by, bz):
    """Radians between unit quaternions a and b, the short way round (``mocap.edit.speed.turns``:
    numpy's einsum adds a 4-vector's products as (0 + 2) + (1 + 3))."""
    return 2.0 * math.acos(min(abs((aw * bw + ay * by) + (ax * bx + az * bz)), 1.0))


@exact_kernel
def _over(local_rot, layers, c, slot, limb, lo, hi, bounds, frame_time):
    """The most any joint of ``limb`` (K,) turns a frame over rows ``lo`` to ``hi`` of
    ``local_rot`` (F, J, 4), try ``c``'s layer at the rows ``slot`` (hi - lo,) names (-1: the
    working pose's), against its bound ``bounds`` (K,) rad/s (``mocap.edit.speed.over_bounds``)."""
    if hi - lo < 2:
        return 0.0
    worst = 0.0
    for k in range(limb.shape[0]):
        peak = -math.inf
        bw, bx, by, bz = _quat(local_rot, layers, c if slot[0] >= 0 else -1, max(slot[0], 0), lo, limb, k)
        for r in range(lo + 1, hi):
            s = slot[r - lo]
            aw, ax, ay, az = _quat(local_rot, layers, c if s >= 0 else -1, max(s, 0), r, limb, k)
            peak = max(peak, _turn(aw, ax, ay, az, bw, bx, by, bz))
            bw, bx, by, bz = aw, ax, ay, az
        ratio = peak / frame_time / bounds[k]
        worst = ratio if k == 0 else max(worst, ratio)
    return worst


@exact_kernel
def _bent_back(local_rot, layers, c, at, positions, rotations, translations, moving, offsets, base, limb, elbow, hinge, scale,
               captured, bent):
    """Whether try ``c``'s arm (``_quat``) bends its elbow backwards at any of the eased frames
    ``at`` (E,) (``mocap.edit.limb.bent_back``: its bend's sine against the ``hinge`` axis (3,) in
    the shoulder's frame, over ``scale``, below -``bent`` and ``bent`` below the ``captured`` (E,)
    one): the arm's forward kinematics from the world pose of ``base`` (the shoulder's parent),
    each joint moved by its translation (``moving``'s column of ``translations`` (F, M, 3), else
    its ``offsets`` (J, 3) row)."""
    last = limb.shape[0] - 1
    for e in range(at.shape[0]):
        f = at[e]
        pw, px, py, pz = rotations[f, base, 0], rotations[f, base, 1], rotations[f, base, 2], rotations[f, base, 3]
        ox, oy, oz = positions[f, base, 0], positions[f, base, 1], positions[f, base, 2]
        sw, sx, sy, sz = 1.0, 0.0, 0.0, 0.0
        p0, p1, p2 = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        for k in range(last + 1):
            j = limb[k]
            m = moving[j]
            if m >= 0:
                tx, ty, tz = translations[f, m, 0], translations[f, m, 1], translations[f, m, 2]
            else:
                tx, ty, tz = offsets[j, 0], offsets[j, 1], offsets[j, 2]
            rx, ry, rz = quat_rotate(pw, px, py, pz, tx, ty, tz)
            ox, oy, oz = ox + rx, oy + ry, oz + rz
            pw, px, py, pz = quat_mul(pw, px, py, pz, *_quat(local_rot, layers, c, e, f, limb, k))
            if k == 0:
                p0, sw, sx, sy, sz = (ox, oy, oz), pw, px, py, pz
            if k == elbow:
                p1 = (ox, oy, oz)
            if k == last:
                p2 = (ox, oy, oz)
        ux, uy, uz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
        vx, vy, vz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
        hx, hy, hz = quat_rotate(sw, sx, sy, sz, hinge[0], hinge[1], hinge[2])
        sine = ((uy * vz - uz * vy) * hx + (uz * vx - ux * vz) * hy + (ux * vy - uy * vx) * hz) / scale
        if sine < -bent and sine < captured[e] - bent:
            return True
    return False


@exact_kernel
def carry_tries(moved, layers, local_rot, positions, rotations, translations, moving, offsets, base, limb, elbow, at, slot, lo, hi,
                bounds, frame_time, hinge, scale, captured, bent, same):
    """The carry ``_eased_limb`` keeps: its index in ``layers`` (C, E, K, 4) (each try's local
    rotations of the arm's joints ``limb`` (K,) at the eased frames ``at`` (E,)), or -1 for the
    working pose's own (the blend of targets). The tries run in turn as the pose would take
    them: each one's turn of every joint a frame over rows ``lo`` to ``hi`` (``_over``;
    ``slot`` (hi - lo,) the row of ``at`` of each, or -1) against ``bounds`` (K,) rad/s, and
    whether it bends the elbow (``limb[elbow]``) backwards (``_bent_back``), stopping at the
    first within its bounds that does not; kept: the least of (bent back, over its bounds,
    carry) as Python orders them (the blend's: (its own bent back, inf, 0)), the carries falling
    from try to try.
    moved: (E, K) bool out, the cells any try (and the one kept, last) turns by more than
    ``same`` (1 - |q . q'|) from the one before (``WorkingPose.set_rotations``' marks)."""
    n_tries = layers.shape[0]
    for e in range(at.shape[0]):
        for k in range(limb.shape[0]):
            moved[e, k] = False
    best_bent = _bent_back(local_rot, layers, -1, at, positions, rotations, translations, moving, offsets, base, limb, elbow,
                           hinge, scale, captured, bent)
    best_over, best, last = math.inf, -1, -1
    for c in range(n_tries):
        _mark(moved, local_rot, layers, last, c, at, limb, same)
        over = _over(local_rot, layers, c, slot, limb, lo, hi, bounds, frame_time)
        back = _bent_back(local_rot, layers, c, at, positions, rotations, translations, moving, offsets, base, limb, elbow, hinge,
                          scale, captured, bent)
        if (best_bent and not back) or (back == best_bent and (over < best_over or (over == best_over and best >= 0))):
            best_bent, best_over, best = back, over, c  # (on a tie a later try's smaller carry, not the blend's 0)
        last = c
        if over <= 1.0 and not back:
            break
    if best != last:
        _mark(moved, local_rot, layers, last, best, at, limb, same)
    return best


@exact_kernel
def _mark(moved, local_rot, layers, was, now, at, limb, same):
    """``moved`` (E, K) |= where try ``now``'s rotations turn from try ``was``'s (-1: the working pose's)."""
    for e in range(at.shape[0]):
        for k in range(limb.shape[0]):
            aw, ax, ay, az = _quat(local_rot, layers, was, e, at[e], limb, k)
            bw, bx, by, bz = _quat(local_rot, layers, now, e, at[e], limb, k)
            if 1.0 - abs((aw * bw + ay * by) + (ax * bx + az * bz)) > same:
                moved[e, k] = True


@exact_kernel
def lean_peaks(out, before, local, tries, slots, steps, frame_time):
    """out (L, S): rad/s, each spine joint's fastest turn a frame in each of L timings of the
    trunk's lean (``mocap.edit.solve._timed_lean``; 0 where it turns none): over the ``steps``
    (T,) (rows stepped into from the row before) of rows whose local rotations are ``before``
    (R, S, 4), but ``local`` (M, S, 4) at the rows ``slots`` (M,) of the timings ``tries`` (M,)
    (``mocap.edit.speed.turns``' numbers)."""
    n_rows, n_joints = before.shape[0], before.shape[1]
    row = np.full((out.shape[0], n_rows), -1, np.int64)  # (the row of ``local`` of each timing's row, or -1)
    for m in range(tries.shape[0]):
        row[tries[m], slots[m]] = m
    for i in range(out.shape[0]):
        for k in range(n_joints):
            peak = 0.0
            for t in range(steps.shape[0]):
                a, b = row[i, steps[t]], row[i, steps[t] - 1]
                qa = local[a, k] if a >= 0 else before[steps[t], k]
                qb = local[b, k] if b >= 0 else before[steps[t] - 1, k]
                peak = max(peak, _turn(qa[0], qa[1], qa[2], qa[3], qb[0], qb[1], qb[2], qb[3]))
            out[i, k] = peak / frame_time
