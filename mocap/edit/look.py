"""Look-at for the head chain: the neck and head turned, as a neck turns, so that the face points at a target.

The head's orientation relative to the chest is read as yaw (about the chest's up axis), pitch
(up positive, about the yawed left axis) and roll (about the face), from the capture's mean head
(``head_axes``). The target's direction from the head, in the chest's frame, gives the yaw and
pitch wanted: its yaw followed over frames (the shorter way; a target passing behind the body
keeps the side it was on, and the head swings across, at ``SWING_DEG_S`` at most, only once it
comes back within the neck's reach on the other side; near straight above or below the chest,
within ``POLE_DEG``, where its bearing swings round as the body passes under it, the yaw gives
way to the capture's), each angle softly clamped to the neck's
limits (``mocap.anatomy.DEFAULTS["neck"]``; a mapping's ``[limits]`` may set them), the capture's
roll kept within its limit. The yaw limit counts both from the capture's mean head and from the
skeleton's rest pose, whichever is the nearer (on the corpus they disagree by 3 to 26 degrees:
a rest pose's head set a little aside, a boxer's stance that keeps the head turned). The head
turns from the capture's angles to those by the window's weight, and the turn is shared over
the neck's joints, paced (``_paced``: an ease too short for the turn, eases 0 included, eases
over longer; a target too quick is followed late). Asked to (``LookAt.chest``), the trunk takes
a share of the turn first (``turn_trunk``, paced likewise), and the neck the rest.
"""

import numpy as np

from mocap.arrays import norms, unit
from mocap.edit.reach import lean_rotations, spine_of, window_target
from mocap.edit.speed import ALLOWANCE, MIN_JERK_PEAK
from mocap.edit.tasks import ease_frames, smoothstep, window_weights
from mocap.kernels import look as kernels
from mocap.rotations import cross, matrix_to_quat, quat_conj, quat_mul, quat_rotate, quat_to_matrix

SOFT_DEG = 10.0  # degrees short of a neck limit where the head begins to slow into it
SWING_DEG_S = 240.0  # the peak speed of the head's swing across to a target back on the other side
PACE_DEG_S = 320.0  # the fastest a look turns the head (and the trunk) from the capture's where its eases leave no time
# (0.9 of the 360 deg/s past which any joint snaps, ``mocap.edit.speed.SNAP_MIN``) ...
STEP_DEG = 18.0  # ... and the most in one frame, however fast its eases (0.9 of the report's snap, 20 degrees a frame)
POLE_DEG = 30.0  # degrees from straight above (or below) the chest where a target's yaw begins to give way to the capture's
TRUNK_YAW_DEG = 45.0  # the most a look-at turns the trunk from the capture, each way: the thoracic and lumbar spine's
# rotation together, pelvis held (the American Medical Association's normal range, as E. M. Kosmahl's goniometry notes,
# University of Scranton, give it)


def head_axes(body, pose, up):
    """(3, 3) columns (left, up, forward) in the head's axes: left the shoulders' right-to-left
    axis, and the face (its straight-ahead) that axis turned across the up axis (level, as the
    chest faces), both means over the capture carried into the head's axes. pose: a
    ``WorldPose`` of all joints."""
    p = pose.positions
    to_head = quat_conj(pose.rotations[:, body.joint("head")])
    shoulders = unit(p[:, body.joint("left_shoulder")] - p[:, body.joint("right_shoulder")])
    forward = unit(quat_rotate(to_head, unit(cross(shoulders, up.vector))).sum(0))
    left = quat_rotate(to_head, shoulders).sum(0)
    left = unit(left - left.dot(forward) * forward)
    return np.stack([left, cross(forward, left), forward], axis=-1)


def chest_frames(anatomy, rotations):
    """(N, 3, 3) the chest's world frames (columns left, up, forward) under its rotations (N, 4)."""
    return quat_to_matrix(np.ascontiguousarray(rotations)) @ anatomy.axes["chest"]


def gimbal(yaw, pitch, roll=None):
    """(N, 3, 3) rotations in a (left, up, forward) frame: ``yaw`` (N,) radians about up, then
    ``pitch`` (N,) up about the turned left axis, then ``roll`` (N,) about the face."""
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    zero, one = np.zeros_like(yaw), np.ones_like(yaw)
    m = np.stack([np.stack([cy, -sy * sp, sy * cp], -1), np.stack([zero, cp, sp], -1),
                  np.stack([-sy, -cy * sp, cy * cp], -1)], -2)
    if roll is None:
        return m
    cr, sr = np.cos(roll), np.sin(roll)
    return m @ np.stack([np.stack([cr, -sr, zero], -1), np.stack([sr, cr, zero], -1), np.stack([zero, zero, one], -1)], -2)


def head_angles(chest, head, axes):
    """The head's turn from the chest: ``(yaw, pitch, roll)`` (N,) radians and the (N, 3, 3)
    rotation they make (``gimbal``), from the ``chest`` frames (N, 3, 3), the head's world
    rotations (N, 4) and its ``axes`` (``head_axes``)."""
    m = np.swapaxes(chest, -1, -2) @ quat_to_matrix(np.ascontiguousarray(head)) @ axes
    yaw, pitch = np.arctan2(m[:, 0, 2], m[:, 2, 2]), np.arcsin(np.clip(m[:, 1, 2], -1.0, 1.0))
    rest = np.swapaxes(gimbal(yaw, pitch), -1, -2) @ m
    return yaw, pitch, np.arctan2(rest[:, 1, 0], rest[:, 0, 0]), m


def rest_yaw(anatomy, axes):
    """Radians: the head's yaw from the chest (``head_angles``) in the skeleton's rest pose (every
    channel 0, the head unturned in the chest's axes); the capture's mean head is 0."""
    return float(head_angles(anatomy.axes["chest"][None], np.array([[1.0, 0.0, 0.0, 0.0]]), axes)[0][0])


def soft_clamp(x, low, high, soft=np.radians(SOFT_DEG)):
    """``x`` (N,) radians eased into [-low, high]: unchanged up to ``soft`` short of a limit, then
    approaching it as tanh does (the slope never above 1, so no speed grows)."""
    out = np.array(x, np.float64)
    for sign, limit in ((1.0, high), (-1.0, low)):
        s = max(min(soft, limit), 1e-12)
        knee = limit - s
        over = sign * out > knee
        out[over] = sign * (knee + s * np.tanh((sign * out[over] - knee) / s))
    return out


def turn_trunk(pose, task, body, anatomy, axes):
    """Turn the trunk of the working ``pose`` for a look-at that asks it to: the spine's joints
    from the pelvis to the chest (``mocap.edit.reach.spine_of``, sharing it evenly) about the
    chest's up axis by ``task.chest`` of the turn the head would make from the capture to face
    the target (followed as ``look_at`` follows it, within the neck's and the trunk's reach
    together), softly clamped to ``TRUNK_YAW_DEG``, by the window's weight. Runs before the
    reaches (the arms turn with the trunk, hands still meet their targets) and ``look_at`` (the
    neck turns the rest). Returns the largest turn, degrees."""
    spine = spine_of(body)
    if not task.chest or not spine.size:
        return 0.0
    w, frames, goal = _window(pose, task)
    head, trunk = body.joint("head"), np.radians(TRUNK_YAW_DEG)
    (right, left, up, down), _, _ = _neck_limits(anatomy, axes)
    chest = chest_frames(anatomy, pose.rotations[frames, body.joint("chest")])
    yaw0, pitch0, _, captured = head_angles(chest, pose.rotations[frames, head], axes)
    to = np.einsum("nji,nj->ni", chest, unit(goal - pose.positions[frames, head]))
    yaw, _ = _wanted(to, yaw0, pitch0, captured[:, :, 2], (right + trunk, left + trunk, up, down), None, pose.frame_time)
    turn = _paced(w[:, None] * soft_clamp(task.chest * (yaw - yaw0), trunk, trunk)[:, None], np.zeros((w.size + 1, 1)), task,
                  pose.frame_time)[0][:, 0]
    parent = body.skeleton.parents[spine[0]]
    pose.set_rotations(frames, spine, lean_rotations(turn[:, None] * chest[:, :, 1], spine,
                                                     pose.rotations[frames[:, None], spine], pose.rotations[frames, parent]))
    return float(np.degrees(np.abs(turn).max()))


def look_at(pose, task, body, anatomy, axes):
    """Turn the neck and head of the working ``pose`` (a few passes: turning the neck moves the
    head) within the neck's limits (``anatomy.limits["neck"]``); ``axes``: ``head_axes``. Returns
    the per-frame record: frames, weights, the angle left to the target and the capture's angle
    to it, how far the limits hold the face short of it (degrees), the head's ``axes``."""
    sk = body.skeleton
    chain = body.path("chest", "head")[1:]
    chain = chain[(sk.rot_cols[chain] >= 0).all(1)]
    if not chain.size:
        raise ValueError("LookAt: no joint from the chest to the head has three rotation channels")
    w, frames, goal = _window(pose, task)
    limits, roll_limit, rest = _neck_limits(anatomy, axes)
    head = body.joint("head")
    top = sk.parents[chain[0]]
    around = np.r_[max(frames[0] - 1, 0), frames, min(frames[-1] + 1, pose.n_frames - 1)]  # (and a frame each side)
    chest = chest_frames(anatomy, pose.rotations[around, body.joint("chest")])
    yaw0, pitch0, roll0, captured = head_angles(chest, pose.rotations[around, head], axes)
    moves = np.diff(np.stack([yaw0, pitch0, roll0], axis=1), axis=0)
    moves -= 2.0 * np.pi * np.round(moves / (2.0 * np.pi))  # (N + 1, 3) the capture's steps into, through and out of the window
    chest, yaw0, pitch0, roll0, captured = (a[1:-1] for a in (chest, yaw0, pitch0, roll0, captured))
    roll = soft_clamp(roll0, roll_limit, roll_limit) - roll0  # (the turn from the capture's, at full weight)
    for _ in range(3):
        to = np.einsum("nji,nj->ni", chest, unit(goal - pose.positions[frames, head]))  # in the chest's frame
        yaw, pitch = _wanted(to, yaw0, pitch0, captured[:, :, 2], limits, task.max_angle_deg, pose.frame_time)
        turn, held_back = _paced(w[:, None] * np.stack([yaw - yaw0, pitch - pitch0, roll], axis=1), moves, task, pose.frame_time)
        turned = chest @ gimbal(yaw0 + turn[:, 0], pitch0 + turn[:, 1], roll0 + turn[:, 2]) @ axes.T
        rot = pose.rotations[frames[:, None], np.concatenate([[top], chain])]
        q = quat_mul(matrix_to_quat(turned), quat_conj(rot[:, -1]))
        q *= np.where(q[:, :1] < 0, -1.0, 1.0)
        half, axis = np.arccos(np.clip(q[:, :1], -1.0, 1.0)), unit(q[:, 1:])
        world = [rot[:, 0]]
        for i in range(chain.size):  # joint i turns by (i + 1) / m of the whole, in world axes
            t = (i + 1) / chain.size
            part = np.concatenate([np.cos(t * half), axis * np.sin(t * half)], axis=1)
            world.append(quat_mul(part, rot[:, i + 1]))
        local = np.stack([quat_mul(quat_conj(world[i]), world[i + 1]) for i in range(chain.size)], axis=1)
        pose.set_rotations(frames, chain, local)
    gaze, to = quat_rotate(pose.rotations[frames, head], axes[:, 2]), unit(goal - pose.positions[frames, head])
    wanted = np.einsum("nij,nj->ni", chest, gimbal(yaw, pitch)[:, :, 2])
    return {"frames": frames, "weights": w, "angle_error_deg": _angle_deg(gaze, to), "short_deg": _angle_deg(wanted, to),
            "axes": axes, "rest_yaw": rest, "paced_deg": held_back}


def _window(pose, task):
    """``(weights, frames, goal)``: a look-at's window weights (N,) over the ``frames`` (N,) they
    are above 0 and its target there (N, 3)."""
    goal = window_target(task, "LookAt")
    if task.max_angle_deg is not None and not 0 < task.max_angle_deg <= 180:
        raise ValueError(f"LookAt: max_angle_deg must lie in (0, 180], found {task.max_angle_deg}")
    w = window_weights(pose.n_frames, task.start, task.stop, *ease_frames(task, pose.frame_time))
    frames = np.flatnonzero(w > 0)
    return w[frames], frames, goal[frames - task.start]


def _paced(turn, moves, task, frame_time):
    """``(paced, degrees)``: the turn ``turn`` (N, K) radians from the capture's angles (gimbal
    angles from the chest, over the look's frames), which change by ``moves`` (N + 1, K) into
    each frame and out of the last, kept so that the head (the two together) turns no faster
    than ``PACE_DEG_S``, or than 1.2 x (``mocap.edit.speed.ALLOWANCE``) a minimum-jerk move of
    the largest turn over the shorter ease where that is faster, never more than ``STEP_DEG`` a
    frame, and never held slower than the capture (``mocap.kernels.look.pace``: a target too
    quick for that is followed late, an ease too short eases over longer); and the most it holds
    the turn back, degrees."""
    ease = min(ease_frames(task, frame_time))
    timed = ALLOWANCE * MIN_JERK_PEAK * float(norms(turn).max(initial=0.0)) / ease if ease else 0.0
    steps = np.maximum(min(np.radians(STEP_DEG), max(np.radians(PACE_DEG_S) * frame_time, timed)), norms(moves))
    out = np.empty_like(turn)
    kernels.pace(out, np.ascontiguousarray(turn), np.ascontiguousarray(moves), steps)
    return out, float(np.degrees(norms(out - turn).max(initial=0.0)))


def _neck_limits(anatomy, axes):
    """``((right, left, up, down), roll, rest)`` radians: the neck's yaw limits each way (counted
    from the capture's mean head and from the rest pose, the nearer), its pitch and roll limits,
    and the rest pose's yaw (``rest_yaw``)."""
    yaw, up, down, roll = np.radians(anatomy.limits["neck"])
    rest = rest_yaw(anatomy, axes)
    return (max(0.0, min(yaw, yaw - rest)), max(0.0, min(yaw, yaw + rest)), up, down), roll, rest


def _wanted(to, yaw0, pitch0, face0, limits, max_angle_deg, frame_time):
    """The head's yaw and pitch (N,) radians from the chest at full weight, facing the target's
    directions ``to`` (N, 3) in the chest's frame as far as the neck's ``limits`` (radians:
    right, left, up, down) let it (and at most ``max_angle_deg`` from the capture's face
    ``face0`` (N, 3), at yaw0, pitch0); the yaw eased to ``yaw0`` near straight above or below,
    from ``POLE_DEG`` off it."""
    right, left, up, down = limits
    yaw, crossed = np.empty(len(to)), np.empty(len(to), bool)
    kernels.follow_yaw(yaw, crossed, np.arctan2(to[:, 0], to[:, 2]), right, left)
    clamped = soft_clamp(yaw, right, left)
    kernels.ease_jumps(yaw, clamped, crossed, np.radians(SWING_DEG_S) * frame_time)
    yaw = yaw0 + smoothstep(np.hypot(to[:, 0], to[:, 2]) / np.sin(np.radians(POLE_DEG))) * (yaw - yaw0)
    pitch = soft_clamp(np.arcsin(np.clip(to[:, 1], -1.0, 1.0)), down, up)
    if max_angle_deg is not None:
        turn = np.arccos(np.clip(np.einsum("ni,ni->n", gimbal(yaw, pitch)[:, :, 2], face0), -1.0, 1.0))
        k = np.minimum(1.0, np.radians(max_angle_deg) / np.maximum(turn, 1e-12))
        yaw, pitch = yaw0 + k * (yaw - yaw0), pitch0 + k * (pitch - pitch0)
    return yaw, pitch


def _angle_deg(a, b):
    """(N,) degrees between unit directions ``a`` and ``b`` (N, 3)."""
    return np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", a, b), -1.0, 1.0)))
