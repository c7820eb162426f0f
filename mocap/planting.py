"""Feet kept on the ground: contact targets, a raised or sloped floor, the pelvis lowered
where a held foot is out of reach, and moving the pelvis through its position channels."""

import numpy as np

from mocap.contacts import UP, foot_contacts, horizontal, spans
from mocap.edit_tasks import FEET, smooth_up, smoothstep
from mocap.rotations import quat_rotate

REACH_MARGIN = 0.999  # planted feet keep the knee this much short of straight (a straight knee has no bend to keep)


def terrain(task, xz):
    """Ground height under horizontal points (..., 2), the capture's floor left where it is."""
    return task.slope[0] * xz[..., 0] + task.slope[1] * xz[..., 1]


def raise_root(motion, body, shift):
    """The motion with the pelvis moved up by ``shift`` (F,) in world units."""
    delta = np.zeros((motion.n_frames, 3))
    delta[:, UP] = shift
    return move_root(motion, body, delta)


def move_root(motion, body, delta):
    """The motion with the pelvis moved by ``delta`` (F, 3) in world units."""
    sk = motion.skeleton
    j = body.translating_joint()
    if j < 0:
        raise ValueError("cannot move the pelvis: neither it nor an ancestor has three position channels")
    p = sk.parents[j]
    if p >= 0:  # in the parent's frame
        delta = quat_rotate(motion.fk(joints=[int(p)]).rotations[:, -1] * [1.0, -1.0, -1.0, -1.0], delta)
    channels = motion.channels.copy()
    channels[:, sk.pos_cols[j]] += delta
    return motion.with_channels(channels)


def plan_plants(goals, task, body, motion, pose, source_pose, start, stop, lift, contacts):
    """Targets for planted feet: each contact span holds the ankle at its mean place (on the new
    ground where ``lift`` (the floor's rise) is given), blended in and out around the span."""
    leg = leg_length(body, source_pose)
    for foot in task.feet:
        if foot not in FEET:
            raise ValueError(f"PlantFeet: feet must be among {FEET}, found {foot!r}")
        j = body.effector(foot)
        contact = foot_contacts(source_pose[:, j], motion.frame_time, leg, task.height_fraction, task.speed_fraction)
        contact[:start] = contact[stop:] = False
        contacts[j] = contact
        where = spans(contact)
        if not len(where):
            continue
        count = (where[:, 1] - where[:, 0])[:, None]
        csum = np.concatenate([np.zeros((1, 3)), np.cumsum(pose.positions[:, j], axis=0)])
        locked = (csum[where[:, 1]] - csum[where[:, 0]]) / count
        if lift is not None:  # the captured height above its floor, on the new ground
            csum = np.concatenate([np.zeros(1), np.cumsum(source_pose[:, j, UP])])
            locked[:, UP] = (csum[where[:, 1]] - csum[where[:, 0]]) / count[:, 0] + lift + terrain(task, horizontal(locked))
        in_contact = np.flatnonzero(contact)
        goals.add(j, in_contact, locked[np.repeat(np.arange(len(where)), count[:, 0])], np.ones(in_contact.size), "plant")
        for k in range(1, task.blend + 1):
            w = np.full(len(where), smoothstep(1.0 - k / (task.blend + 1)))
            for edge in (where[:, 0] - k, where[:, 1] - 1 + k):
                ok = (edge >= start) & (edge < stop)
                goals.add(j, edge[ok], locked[ok], w[ok], "plant")


def leg_length(body, positions):
    return float(np.linalg.norm(np.diff(positions[0, body.path("left_hip", "left_ankle")], axis=0), axis=1).sum())


def floor_shift(task, body, motion, source_pose, start, stop):
    """Raise or tilt the ground: the pelvis follows it. Returns the moved motion, the floor's
    rise and the captured floor height (the 2nd percentile of the lowest foot joint)."""
    feet = [body.effector(f) for f in task.feet]
    feet += [body.joint(f"{f.split('_')[0]}_toe") for f in task.feet if f"{f.split('_')[0]}_toe" in body.joints]
    floor = float(np.percentile(source_pose[:, feet, UP].min(1), 2))
    lift = 0.0 if task.floor is None else float(task.floor) - floor
    shift = lift + terrain(task, horizontal(source_pose[:, body.joint("pelvis")]))
    shift[:start] = shift[stop:] = 0.0
    return raise_root(motion, body, shift), lift, floor


def pelvis_drop(targets, weights, body, positions, frame_time):
    """(F,) how far to lower the pelvis so that every held foot (weight 1) lies within
    ``REACH_MARGIN`` of its leg's length from the hip, smoothed over about 0.1 s (a running
    maximum, then a Gaussian) so that the pelvis does not jerk. Blend frames are transitions:
    where their target is out of reach the leg points at it, straight."""
    drop = np.zeros(len(positions))
    for foot in FEET:
        j = body.effector(foot)
        if j not in targets:
            continue
        hip = body.joint(f"{foot.split('_')[0]}_hip")
        reach = REACH_MARGIN * np.linalg.norm(np.diff(positions[0, body.path(hip, j)], axis=0), axis=1).sum()
        d = targets[j] - positions[:, hip]
        up = d[:, UP]  # lowering the hip by x: |d + x up|^2 = |d|^2 + 2 x up + x^2 <= reach^2
        disc = up * up - (d * d).sum(1) + reach * reach
        need = -up - np.sqrt(np.maximum(disc, 0.0))
        fixable = (weights[j] == 1.0) & ((d * d).sum(1) > reach * reach) & (disc >= 0)  # disc < 0: too far across
        drop = np.maximum(drop, np.where(fixable, np.maximum(need, 0.0), 0.0))
    return smooth_up(drop, frame_time) if drop.any() else drop
