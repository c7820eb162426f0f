"""From solved joint positions back to joint rotations and BVH Euler channels.

A solver moves points; a BVH file stores rotations. For each joint that aims at a child (the next
joint of a solved chain), the new world rotation is the *swing* that turns the captured world
direction of that bone onto the solved one, applied to the captured world rotation: the bone's
twist about its own axis stays what the capture had. A joint that aims at nothing keeps its
captured local rotation (it is carried by its parent). Quaternions are then kept on one
hemisphere frame to frame, and Euler angles are chosen, among the equivalent triples and their
360-degree turns, as the one closest to the previous frame's, so curves neither flip nor jump.

Shapes: N frames, J joints; quaternions ``(w, x, y, z)``; angles in radians.
"""

import math

import numpy as np

from .fk import _refresh_frame, translation
from .jit import kernel, prange
from .measures import _angle
from .rotations import matrix_to_euler_one, quat_mul, quat_rotate, quat_to_matrix_one, swing

_TINY = 1e-12
KEEP_LOCAL = -1  # aim codes below 0: keep the captured local rotation (carried by the parent) ...
KEEP_WORLD = -2  # ... or the captured world rotation (a planted foot stays as it was on the ground)


@kernel(parallel=True)
def positions_to_rotations(world_pos, world_rot, local_rot, src_world_rot, src_pos, new_pos, twist, parents, aim):
    """New rotations that carry each aiming joint's bone onto the solved position of its target.

    world_pos, world_rot, local_rot: (N, J, 3), (N, J, 4), (N, J, 4) out: the new pose as FK
    gives it. src_world_rot: (N, J, 4) captured world rotations. src_pos: (N, J, 3)
    captured world positions. new_pos: (N, J, 3) solved positions (read only at aimed joints).
    twist: (N, J) radians an aiming joint turns about its new bone direction after the swing
    (0 for the plain swing). parents: (J,). aim: (J,) the joint each joint aims at (a descendant
    whose intermediate joints do not aim, usually its child), or -1 to keep the captured local
    rotation.

    The bone is aimed from the joint's *new* position (as FK places it) to the solved position of
    its target, so the result stays consistent with FK even where solved positions are not
    (a sub-base's children placed independently).
    """
    for n in prange(src_pos.shape[0]):
        for j in range(parents.shape[0]):
            p = parents[j]
            if p >= 0:  # place j by FK: its captured offset in the parent's frame, re-rotated
                pw, px, py, pz = (src_world_rot[n, p, 0], src_world_rot[n, p, 1], src_world_rot[n, p, 2],
                                  src_world_rot[n, p, 3])
                ox, oy, oz = quat_rotate(pw, -px, -py, -pz, src_pos[n, j, 0] - src_pos[n, p, 0],
                                         src_pos[n, j, 1] - src_pos[n, p, 1], src_pos[n, j, 2] - src_pos[n, p, 2])
                rx, ry, rz = quat_rotate(world_rot[n, p, 0], world_rot[n, p, 1], world_rot[n, p, 2], world_rot[n, p, 3],
                                         ox, oy, oz)
                world_pos[n, j, 0] = world_pos[n, p, 0] + rx
                world_pos[n, j, 1] = world_pos[n, p, 1] + ry
                world_pos[n, j, 2] = world_pos[n, p, 2] + rz
            else:
                for a in range(3):
                    world_pos[n, j, a] = src_pos[n, j, a]
            c = aim[j]
            w, x, y, z = 1.0, 0.0, 0.0, 0.0
            if c >= 0:
                dx, dy, dz = (new_pos[n, c, 0] - world_pos[n, j, 0], new_pos[n, c, 1] - world_pos[n, j, 1],
                              new_pos[n, c, 2] - world_pos[n, j, 2])
                sw = swing(src_pos[n, c, 0] - src_pos[n, j, 0], src_pos[n, c, 1] - src_pos[n, j, 1],
                           src_pos[n, c, 2] - src_pos[n, j, 2], dx, dy, dz)
                w, x, y, z = quat_mul(sw[0], sw[1], sw[2], sw[3], src_world_rot[n, j, 0], src_world_rot[n, j, 1],
                                      src_world_rot[n, j, 2], src_world_rot[n, j, 3])
                if twist[n, j] != 0.0:  # then about the new bone itself
                    d = math.sqrt(dx * dx + dy * dy + dz * dz)
                    h = 0.5 * twist[n, j]
                    s = math.sin(h) / d if d > _TINY else 0.0
                    w, x, y, z = quat_mul(math.cos(h), dx * s, dy * s, dz * s, w, x, y, z)
            elif c == KEEP_WORLD:
                w, x, y, z = src_world_rot[n, j, 0], src_world_rot[n, j, 1], src_world_rot[n, j, 2], src_world_rot[n, j, 3]
            if c != KEEP_LOCAL:  # local = parent^-1 * world
                lw, lx, ly, lz = w, x, y, z
                if p >= 0:
                    lw, lx, ly, lz = quat_mul(world_rot[n, p, 0], -world_rot[n, p, 1], -world_rot[n, p, 2],
                                              -world_rot[n, p, 3], w, x, y, z)
            else:  # the captured local rotation (captured parent^-1 * world) under the new parent
                lw, lx, ly, lz = src_world_rot[n, j, 0], src_world_rot[n, j, 1], src_world_rot[n, j, 2], src_world_rot[n, j, 3]
                w, x, y, z = lw, lx, ly, lz
                if p >= 0:
                    lw, lx, ly, lz = quat_mul(src_world_rot[n, p, 0], -src_world_rot[n, p, 1], -src_world_rot[n, p, 2],
                                              -src_world_rot[n, p, 3], lw, lx, ly, lz)
                    w, x, y, z = quat_mul(world_rot[n, p, 0], world_rot[n, p, 1], world_rot[n, p, 2],
                                          world_rot[n, p, 3], lw, lx, ly, lz)
            world_rot[n, j, 0], world_rot[n, j, 1], world_rot[n, j, 2], world_rot[n, j, 3] = w, x, y, z
            local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3] = lw, lx, ly, lz


@kernel
def _nearest_turn(angle, reference):
    """``angle + 2 pi k`` closest to ``reference``."""
    return angle - 2.0 * math.pi * math.floor((angle - reference) / (2.0 * math.pi) + 0.5)


@kernel(parallel=True)
def quats_to_euler_continuous(angles, quats, axes, reference, restart):
    """Euler angles of each joint's quaternions over frames, continuous in time.

    angles: (N, J, 3) out, radians. quats: (N, J, 4). axes: (J, 3) each joint's order (three
    axes, Tait-Bryan or proper Euler). reference: (N, J, 3) angles to stay near at the frames
    where ``restart`` (N,) bool is set (the first one must be): the captured angles of the frame
    before, when the solved frames resume after a gap. Each frame takes, of the two equivalent
    triples and their turns by 2 pi, the one nearest (sum of squares) to the previous frame's
    angles, or to its reference at a restart.
    """
    for j in prange(quats.shape[1]):
        mat = np.empty((3, 3))
        r0, r1, r2 = reference[0, j, 0], reference[0, j, 1], reference[0, j, 2]
        proper = axes[j, 0] == axes[j, 2]
        for n in range(quats.shape[0]):
            if restart[n]:
                r0, r1, r2 = reference[n, j, 0], reference[n, j, 1], reference[n, j, 2]
            quat_to_matrix_one(mat, quats[n, j, 0], quats[n, j, 1], quats[n, j, 2], quats[n, j, 3])
            a, b, c = matrix_to_euler_one(mat, axes[j, 0], axes[j, 1], axes[j, 2])
            # The other triple of the same rotation.
            a2, b2, c2 = a + math.pi, (-b if proper else math.pi - b), c + math.pi
            a, b, c = _nearest_turn(a, r0), _nearest_turn(b, r1), _nearest_turn(c, r2)
            a2, b2, c2 = _nearest_turn(a2, r0), _nearest_turn(b2, r1), _nearest_turn(c2, r2)
            if (a2 - r0) ** 2 + (b2 - r1) ** 2 + (c2 - r2) ** 2 < (a - r0) ** 2 + (b - r1) ** 2 + (c - r2) ** 2:
                a, b, c = a2, b2, c2
            angles[n, j, 0], angles[n, j, 1], angles[n, j, 2] = a, b, c
            r0, r1, r2 = a, b, c


@kernel(parallel=True)
def write_nearest_euler(channels, quats, changed, rot_cols, rot_axes):
    """Write the changed rotations into BVH rows, each as the Euler triple nearest the row's own.

    channels: (F, C) rows (degrees), in and out: only the changed cells are written. quats: (F, J,
    4) local rotations. changed: (F, J) bool. rot_cols, rot_axes: (J, 3) each joint's rotation
    columns and axis codes (three, for every changed joint). Of the two triples of a rotation and
    their turns by 2 pi, the one nearest (sum of squares) to the triple already in the row.
    """
    d = math.pi / 180.0
    for n in prange(channels.shape[0]):
        mat = np.empty((3, 3))
        for j in range(quats.shape[1]):
            if not changed[n, j]:
                continue
            c0, c1, c2 = rot_cols[j, 0], rot_cols[j, 1], rot_cols[j, 2]
            r0, r1, r2 = channels[n, c0] * d, channels[n, c1] * d, channels[n, c2] * d
            quat_to_matrix_one(mat, quats[n, j, 0], quats[n, j, 1], quats[n, j, 2], quats[n, j, 3])
            t0, t1, t2 = matrix_to_euler_one(mat, rot_axes[j, 0], rot_axes[j, 1], rot_axes[j, 2])
            u0, u1, u2 = t0 + math.pi, (-t1 if rot_axes[j, 0] == rot_axes[j, 2] else math.pi - t1), t2 + math.pi
            t0, t1, t2 = _nearest_turn(t0, r0), _nearest_turn(t1, r1), _nearest_turn(t2, r2)
            u0, u1, u2 = _nearest_turn(u0, r0), _nearest_turn(u1, r1), _nearest_turn(u2, r2)
            if (u0 - r0) ** 2 + (u1 - r1) ** 2 + (u2 - r2) ** 2 < (t0 - r0) ** 2 + (t1 - r1) ** 2 + (t2 - r2) ** 2:
                t0, t1, t2 = u0, u1, u2
            channels[n, c0], channels[n, c1], channels[n, c2] = t0 / d, t1 / d, t2 / d


@kernel(parallel=True)
def angular_rates(speed, accel, local_rot, columns, frame_time):
    """Angular speeds and accelerations of joints' local rotations between consecutive frames.

    speed: (F - 1, J) out, rad/s: the angular velocity's size, the short way round. accel:
    (F - 2, J) out, rad/s^2: the size of the change of the angular velocity (in each earlier
    frame's axes) a frame. Only ``columns`` (K,) are written, from those of ``local_rot`` (F, J,
    4), unit quaternions ``(w, x, y, z)`` (``mocap.kernels.fk.local_rotations``).
    """
    for i in prange(columns.shape[0]):
        k = columns[i]
        px, py, pz = 0.0, 0.0, 0.0
        for n in range(local_rot.shape[0] - 1):
            w, x, y, z = quat_mul(local_rot[n, k, 0], -local_rot[n, k, 1], -local_rot[n, k, 2], -local_rot[n, k, 3],
                                  local_rot[n + 1, k, 0], local_rot[n + 1, k, 1], local_rot[n + 1, k, 2], local_rot[n + 1, k, 3])
            if w < 0.0:
                w, x, y, z = -w, -x, -y, -z
            v = math.sqrt(x * x + y * y + z * z)
            f = 2.0 * math.atan2(v, w) / v / frame_time if v >= 1e-15 else 0.0
            x, y, z = x * f, y * f, z * f
            speed[n, k] = math.sqrt(x * x + y * y + z * z)
            if n > 0:
                accel[n - 1, k] = math.sqrt((x - px) ** 2 + (y - py) ** 2 + (z - pz) ** 2) / frame_time
            px, py, pz = x, y, z


@kernel
def largest_length_change(first, second, frames, bones, parents):
    """The largest change in length of ``bones`` (K,) (each from its parent, ``parents`` (J,))
    between the poses ``first`` and ``second`` (F, J, 3) over ``frames`` (N,)."""
    worst = 0.0
    for f in frames:
        for j in bones:
            p = parents[j]
            d0 = math.sqrt((first[f, j, 0] - first[f, p, 0]) ** 2 + (first[f, j, 1] - first[f, p, 1]) ** 2
                           + (first[f, j, 2] - first[f, p, 2]) ** 2)
            d1 = math.sqrt((second[f, j, 0] - second[f, p, 0]) ** 2 + (second[f, j, 1] - second[f, p, 1]) ** 2
                           + (second[f, j, 2] - second[f, p, 2]) ** 2)
            worst = max(worst, abs(d0 - d1))
    return worst


@kernel(parallel=True)
def largest_turns(turn, local_rot, joints):
    """turn: (F - 1,) out: the largest turn, among ``joints`` (K,), of a joint's rotation in its
    parent's frame from each frame to the next, from the local rotations ``local_rot`` (F, J, 4)
    (``measures.largest_local_turns``' measure, once the channels are converted)."""
    for n in prange(turn.shape[0]):
        largest = 0.0
        for k in range(joints.shape[0]):
            j = joints[k]
            largest = max(largest, _angle(local_rot[n + 1, j, 0] * local_rot[n, j, 0] + local_rot[n + 1, j, 1] * local_rot[n, j, 1]
                                          + local_rot[n + 1, j, 2] * local_rot[n, j, 2]
                                          + local_rot[n + 1, j, 3] * local_rot[n, j, 3]))
        turn[n] = largest


@kernel
def _set_frame(local_rot, changed, turned, n, joints, local, same):
    """``set_local``'s writes at one frame ``n``: ``joints`` (K,) given the local rotations ``local``
    (K, 4), ``changed`` and ``turned`` marked there."""
    for k in range(joints.shape[0]):
        j = joints[k]
        dot = (local_rot[n, j, 0] * local[k, 0] + local_rot[n, j, 1] * local[k, 1] + local_rot[n, j, 2] * local[k, 2]
               + local_rot[n, j, 3] * local[k, 3])
        if 1.0 - abs(dot) > same:
            changed[n, j] = True
        turned[n, j] = True
        for a in range(4):
            local_rot[n, j, a] = local[k, a]


@kernel(parallel=True)
def set_local(world_pos, world_rot, local_rot, changed, turned, layout, translations, moving, frames, joints, local, same,
              subtree):
    """Give ``joints`` (K,) the local rotations ``local`` (N, K, 4) at ``frames`` (N,), then refresh.

    local_rot: (F, J, 4) in and out; changed, turned: (F, J) bool, set at each cell written
    (``changed`` where 1 - |q . q'| > ``same``, the old rotation q and the new q'). Then FK of
    ``subtree`` (S,) (``forward_kinematics_local``'s arguments) at those frames; none if S is 0.
    """
    for i in prange(frames.shape[0]):
        _set_frame(local_rot, changed, turned, frames[i], joints, local[i], same)
        _refresh_frame(world_pos, world_rot, layout, translations, moving, local_rot, frames[i], subtree)


@kernel(parallel=True)
def translate(world_pos, world_rot, translations, changed, layout, moving, frames, mover, delta, subtree):
    """Add ``delta`` (N, 3) to column ``mover`` of ``translations`` (F, M, 3) at ``frames`` (N,),
    marking ``changed`` (F, M) bool where it is not zero, then the world positions of ``subtree``
    (S,) (ascending) there, as ``forward_kinematics_local`` gives them: a translation turns
    nothing, so the world rotations ``world_rot`` (F, J, 4) (up to date with the local ones) stay
    and only the positions are recomputed (``fk._step``'s arithmetic)."""
    for i in prange(frames.shape[0]):
        n = frames[i]
        moved = False
        for a in range(3):
            translations[n, mover, a] += delta[i, a]
            moved = moved or delta[i, a] != 0.0
        if moved:
            changed[n, mover] = True
        for k in range(subtree.shape[0]):
            j = subtree[k]
            tx, ty, tz = translation(layout, translations, moving, n, j)
            p = layout.parents[j]
            if p >= 0:
                rx, ry, rz = quat_rotate(world_rot[n, p, 0], world_rot[n, p, 1], world_rot[n, p, 2], world_rot[n, p, 3], tx, ty, tz)
                tx, ty, tz = world_pos[n, p, 0] + rx, world_pos[n, p, 1] + ry, world_pos[n, p, 2] + rz
            world_pos[n, j, 0], world_pos[n, j, 1], world_pos[n, j, 2] = tx, ty, tz


@kernel
def take(out, a, frames, columns):
    """out: (N, K, D) the cells of ``a`` (F, J, D) at ``frames`` (N,) and ``columns`` (K,)."""
    for i in range(frames.shape[0]):
        for k in range(columns.shape[0]):
            for d in range(a.shape[2]):
                out[i, k, d] = a[frames[i], columns[k], d]


@kernel
def write_translations(channels, translations, changed, columns):
    """channels: (F, C) rows, in and out: at each ``changed`` (F, M) bool cell, the translation
    ``translations`` (F, M, 3) of mover m written into its position columns ``columns`` (M, 3)
    (-1: none)."""
    for n in range(changed.shape[0]):
        for m in range(changed.shape[1]):
            if changed[n, m]:
                for a in range(3):
                    if columns[m, a] >= 0:
                        channels[n, columns[m, a]] = translations[n, m, a]
