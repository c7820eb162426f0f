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

from kernels.limb import continuous_bends
from mocap.rotations import cross, quat_mul, quat_rotate, swing_between

INVERSE = np.array([1.0, -1.0, -1.0, -1.0])
NEAR = np.radians(2.0)  # bends this close to the frame before's are both continuous: the capture's side wins


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def _dot(a, b):
    return np.einsum("ni,ni->n", a, b)


def _about(axis, angle):
    """(N, 4) quaternions turning by ``angle`` (N,) radians about unit ``axis`` (N, 3)."""
    return np.concatenate([np.cos(0.5 * angle)[:, None], axis * np.sin(0.5 * angle)[:, None]], axis=1)


def hinge_axis(positions, rotations, joints):
    """(3,) the axis a limb's middle joint bends about, in the upper joint's frame: the mean over
    frames of the bend plane's normal (weighted by how bent), from positions (F, J, 3) and world
    rotations (F, J, 4). joints: (upper, middle, end)."""
    a, b, c = joints
    normal = cross(positions[:, b] - positions[:, a], positions[:, c] - positions[:, b])
    return _unit(quat_rotate(rotations[:, a] * INVERSE, normal).sum(0))


def two_bone(positions, rotations, parents, joints, axis, targets, frames, pole=None, hold_end=False, sides=None):
    """Local rotations that put a limb's end on ``targets`` (N, 3), or as near as it reaches.

    positions, rotations: (N, J, 3), (N, J, 4) the pose solved from (world). parents: (J,).
    joints: (upper, middle, end) indices; axis: (3,) the middle joint's hinge axis in the upper
    joint's frame (``hinge_axis``). frames: (N,) the rows' frames, ascending. pole: (N, 3)
    points the middle joint is turned towards about the limb's line. hold_end: the end keeps its
    world rotation (a planted foot), else its local one; or (N,) how much it keeps its world
    rotation (0 its local one, between: blended). sides: (N,) +1 or -1, which way each frame's
    middle joint bends (about ``axis``; default: continuing from frame to frame). Returns
    ``(joints (K,), local (N, K, 4), sides (N,))``: the joints whose local rotations change, and
    the sides.
    """
    a, b, c = joints
    hip, knee, end = positions[:, a], positions[:, b], positions[:, c]
    u, v = knee - hip, end - knee
    n = quat_rotate(rotations[:, a], np.broadcast_to(axis, u.shape))
    along = _dot(v, n)[:, None] * n
    across = v - along
    # |u + turn(v)|^2 = |u|^2 + |v|^2 + 2 (p + q cos t + r sin t): the bend t that makes it |target - hip|^2
    p, q, r = _dot(u, along), _dot(u, across), _dot(u, cross(n, across))
    want = 0.5 * (np.einsum("ni,ni->n", targets - hip, targets - hip) - _dot(u, u) - _dot(v, v)) - p
    size = np.hypot(q, r)
    phi = np.arctan2(r, q)
    spread = np.arccos(np.clip(want / np.maximum(size, 1e-300), -1.0, 1.0))
    t1, t2 = (np.angle(np.exp(1j * (phi + s * spread))) for s in (1.0, -1.0))  # wrapped to (-pi, pi]
    flexed = np.arctan2(_dot(cross(u, across), n), _dot(u, across))
    if sides is None:  # of the two, the one continuing the frame before's bend (``kernels.limb.continuous_bends``)
        bend = np.empty(flexed.size)
        continuous_bends(bend, t1, t2, flexed, np.diff(frames, prepend=frames[0] - 2) != 1, NEAR)
    else:
        on1 = sides * (flexed + t1) >= 0.0
        bend = np.where(on1 == (sides * (flexed + t2) >= 0.0), np.where(np.abs(t1) <= np.abs(t2), t1, t2), np.where(on1, t1, t2))
    fold = _about(n, bend)
    reach = u + quat_rotate(fold, v)
    swing = swing_between(reach, targets - hip)
    if pole is not None:  # then about the limb's own line, the middle joint towards the pole
        line = _unit(targets - hip)
        now = quat_rotate(swing, u)
        now, want_side = now - _dot(now, line)[:, None] * line, pole - hip - _dot(pole - hip, line)[:, None] * line
        angle = np.arctan2(_dot(line, cross(now, want_side)), _dot(now, want_side))
        swing = quat_mul(_about(line, angle), swing)
    upper = quat_mul(swing, rotations[:, a])
    middle = quat_mul(swing, quat_mul(fold, rotations[:, b]))
    up = parents[a]
    local = [upper if up < 0 else quat_mul(rotations[:, up] * INVERSE, upper), quat_mul(upper * INVERSE, middle)]
    out = [a, b]
    hold = np.broadcast_to(np.asarray(hold_end, np.float64), (len(targets),))
    if hold.any():
        held = quat_mul(middle * INVERSE, rotations[:, c])
        if not (hold == 1.0).all():  # towards the end's own local rotation, normalised linear blend
            own = quat_mul(rotations[:, b] * INVERSE, rotations[:, c])
            own *= np.where(_dot(own, held) < 0, -1.0, 1.0)[:, None]
            held = _unit(hold[:, None] * held + (1.0 - hold[:, None]) * own)
        local.append(held)
        out.append(c)
    return np.array(out), np.stack(local, axis=1), np.where(flexed + bend >= -NEAR, 1.0, -1.0)  # straight counts as forwards
