"""Look-at for the head chain: the neck and head turned so that the face points at a target."""

import numpy as np

from mocap.arrays import norms, unit
from mocap.edit.reach import window_target
from mocap.edit.tasks import ease_frames, window_weights
from mocap.rotations import cross, quat_mul, quat_rotate


def face_axis(body, pose, up):
    """(3,) the face's direction in the head's frame: the body's forward over the clip (the
    hips' left-to-right axis across the up axis), carried into the head's axes. pose: a
    ``WorldPose`` of all joints."""
    p = pose.positions
    left = p[:, body.joint("left_hip")] - p[:, body.joint("right_hip")]
    forward = cross(left, up.vector)
    forward = unit(forward)
    axis = quat_rotate(pose.rotations[:, body.joint("head")] * [1.0, -1.0, -1.0, -1.0], forward).sum(0)
    return axis / np.linalg.norm(axis)


def _turn(v, d, fraction, max_angle):
    """Unit quaternions (N, 4) turning unit directions ``v`` towards ``d`` (N, 3) by ``fraction``
    (N,) of the angle between them, at most ``max_angle`` radians."""
    axis = cross(v, d)
    s = norms(axis)
    angle = np.minimum(np.arctan2(s, np.einsum("ni,ni->n", v, d)), max_angle) * fraction
    axis = axis / np.maximum(s, 1e-300)[:, None]
    return np.concatenate([np.cos(angle / 2)[:, None], axis * np.sin(angle / 2)[:, None]], axis=1)


def _angle_deg(a, b):
    b = unit(b)
    return np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", a, b), -1.0, 1.0)))


def look_at(pose, task, body, face):
    """Turn the neck and head of the working ``pose`` (a few passes: turning the neck moves the
    head); returns the per-frame record: frames, weights, the angle left to the target and the
    capture's angle to it (degrees), and which frames the ``max_angle_deg`` clamps."""
    sk = body.skeleton
    chain = body.path("chest", "head")[1:]
    chain = chain[(sk.rot_cols[chain] >= 0).all(1)]
    if not chain.size:
        raise ValueError("LookAt: no joint from the chest to the head has three rotation channels")
    goal = window_target(task, "LookAt")
    if not 0 < task.max_angle_deg <= 180:
        raise ValueError(f"LookAt: max_angle_deg must lie in (0, 180], found {task.max_angle_deg}")
    w = window_weights(pose.n_frames, task.start, task.stop, *ease_frames(task, pose.frame_time))
    frames = np.flatnonzero(w > 0)
    w, goal = w[frames], goal[frames - task.start]
    limit = np.radians(task.max_angle_deg)
    head = body.joint("head")
    top = sk.parents[chain[0]]
    captured = quat_rotate(pose.rotations[frames, head], face)
    for _ in range(4):
        rot = pose.rotations[frames[:, None], np.concatenate([[top], chain])]
        gaze = quat_rotate(rot[:, -1], face)
        to = goal - pose.positions[frames, head]
        to = unit(to)
        wanted = quat_rotate(_turn(captured, to, w, limit), captured)  # the capture's gaze turned by the weight
        q = _turn(gaze, wanted, np.ones(frames.size), np.pi)
        half, axis = np.arccos(np.clip(q[:, :1], -1.0, 1.0)), unit(q[:, 1:])
        world = [rot[:, 0]]
        for i in range(chain.size):  # joint i turns by (i + 1) / m of the whole, in world axes
            t = (i + 1) / chain.size
            part = np.concatenate([np.cos(t * half), axis * np.sin(t * half)], axis=1)
            world.append(quat_mul(part, rot[:, i + 1]))
        local = np.stack([quat_mul(world[i] * [1.0, -1.0, -1.0, -1.0], world[i + 1]) for i in range(chain.size)], axis=1)
        pose.set_rotations(frames, chain, local)
    gaze = quat_rotate(pose.rotations[frames, head], face)
    to = goal - pose.positions[frames, head]
    captured_angle = _angle_deg(captured, to)
    return {"frames": frames, "weights": w, "angle_error_deg": _angle_deg(gaze, to), "captured_angle_deg": captured_angle,
            "clamped": captured_angle > task.max_angle_deg}
