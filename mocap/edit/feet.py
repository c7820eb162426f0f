"""Feet on the ground: heel and toe contacts held, a raised or sloped floor, and the pelvis
lowered where a held foot is out of the leg's reach.

A foot is down from heel-strike to toe-off. One of its heel (the ankle) and toe holds it at a
time, the slower of those down, so it lands on the heel and rolls off about the toe as the
capture did. The foot keeps its captured orientation and heights throughout and is only moved
across the ground (and onto a new floor): eased from the capture's path onto the hold, arriving
at rest, and off it again from rest, no faster than ``CATCH_UP``; carried from one hold to the
next across a short lift.
"""

from typing import NamedTuple

import numpy as np
from scipy.ndimage import uniform_filter1d

from mocap.arrays import norms, percentile
from mocap.edit.contacts import ACROSS, horizontal_speed, point_contacts, spans
from mocap.edit.tasks import blend_frames, smooth_up, window_weights
from mocap.kernels.feet import hold_offsets, pivots

REACH_MARGIN = 0.999  # planted feet keep the knee this much short of straight (a straight knee has no bend to keep)
MAX_DROP = 0.15  # of the leg: the most the pelvis is lowered to keep a held foot within reach
PIVOT_S = 0.04  # seconds over which heel and toe speeds are smoothed to choose the pivot
SWITCH = 1.5  # the pivot passes to the other point when that one is this many times slower
CATCH_UP = 0.5  # leg lengths per second: the fastest a released foot catches up with the capture


class FootPlan(NamedTuple):
    """One planted foot: ``contact`` (F,) bool frames its heel or toe is down, ``heel`` and
    ``toe`` (F,) bool each point's own, ``weight`` (F,) how much of ``offset`` (F, 3) (world
    units, added to the captured ankle) applies, the rest following the body; ``speed`` (F,)
    the captured speed across the ground of the slower of heel and toe, units per second."""

    joint: int
    toe: int
    contact: np.ndarray
    heel: np.ndarray
    toes: np.ndarray
    weight: np.ndarray
    offset: np.ndarray
    speed: np.ndarray


def leg_length(body, positions):
    """The left leg's length, hip to ankle, in frame 0 of ``positions`` (F, J, 3)."""
    return float(norms(np.diff(positions[0, body.path("left_hip", "left_ankle")], axis=0)).sum())


def toe_joint(body, foot):
    """The toe joint of ``foot`` (-1 if the skeleton has none)."""
    return body.joints.get(f"{foot.split('_')[0]}_toe", -1)


def terrain(task, up, points):
    """Ground rise (...,) under points (..., 3) from the task's slope, the capture's floor left where it is."""
    xz = up.horizontal(points)
    return task.slope[0] * xz[..., 0] + task.slope[1] * xz[..., 1]


def captured_floor(body, task, positions, up):
    """The capture's floor height: the 2nd percentile of the lowest point of the feet."""
    feet = [body.effector(f) for f in task.feet] + [t for t in (toe_joint(body, f) for f in task.feet) if t >= 0]
    return float(percentile(up.height(positions[:, feet]).min(1), 2))


def floor_lift(task, body, positions, up, start, stop, frame_time):
    """(F,) how far the body rises for a task's ``floor`` and ``slope`` (under the pelvis), eased
    in and out at the edges of its window, and the new floor's height above the captured one."""
    lift = 0.0 if task.floor is None else float(task.floor) - captured_floor(body, task, positions, up)
    shift = lift + terrain(task, up, positions[:, body.joint("pelvis")])
    b = blend_frames(task, frame_time)
    n = len(positions)
    edges = window_weights(n, start, stop, b if start > 0 else 0, b if stop < n else 0)
    return shift * edges, lift


def plan_foot(task, body, foot, source, up, leg, frame_time, start, stop, lift, first=0, eased=True):
    """The ``FootPlan`` of one foot of a ``PlantFeet`` task over ``source`` (F, J, 3), the
    captured positions, in frames ``[start, stop)``; ``lift`` the new floor's rise (0 for the
    capture's); ``first`` the clip's first frame of motion (1 after a reference pose), where a
    window starting there does not ease in; ``eased``: the window's edges ease in and out at all."""
    n = len(source)
    j, t = body.effector(foot), toe_joint(body, foot)
    points = [source[:, j]] + ([source[:, t]] if t >= 0 else [])
    detect = dict(up=up, frame_time=frame_time, leg_length=leg, height_fraction=task.height_fraction,
                  speed_fraction=task.speed_fraction)
    raw = [horizontal_speed(p, up, frame_time) for p in points] + [np.full(n, np.inf)]
    down = [point_contacts(p, **detect, speed=v) for p, v in zip(points, raw)]
    if len(down) == 1:
        down.append(np.zeros(n, bool))
    for m in down:
        m[:start] = m[stop:] = False
    contact = down[0] | down[1]
    speed = [uniform_filter1d(v, max(1, round(PIVOT_S / frame_time)), mode="nearest") for v in raw]
    firm = [m & (v <= task.speed_fraction * leg) for m, v in zip(down, raw)]
    pivot = np.empty(n, np.int64)
    pivots(pivot, np.stack(down, axis=1), np.stack(firm, axis=1), np.stack(speed[:2], axis=1), SWITCH)
    where = spans(contact)
    offset, weight = np.empty((n, 3)), np.empty(n)
    blend = blend_frames(task, frame_time)
    hold_offsets(offset, weight, np.stack([points[0], points[-1]]), pivot, where[:, 0].copy(), where[:, 1].copy(), blend,
                 CATCH_UP * leg * frame_time, *ACROSS[up.axis])
    offset[:, up.axis] = 0.0  # across the ground only: the foot keeps its captured heights ...
    offset += (lift + terrain(task, up, source[:, j] + offset))[:, None] * up.vector  # ... over the new floor
    edges = window_weights(n, start, stop, blend if eased and start > first else 0, blend if eased and stop < n else 0)
    return FootPlan(j, t, contact, down[0], down[1], weight * edges, offset, np.minimum(raw[0], raw[1]))


def pelvis_drop(targets, held, body, positions, up, frame_time, leg):
    """(F,) how far to lower the pelvis so that every held foot (``held[foot]`` (F,) bool, its
    target ``targets[foot]`` (F, 3)) lies within ``REACH_MARGIN`` of its leg's length from the
    hip, at most ``MAX_DROP`` of the leg, smoothed over about 0.1 s so that the pelvis does not
    jerk."""
    drop = np.zeros(len(positions))
    for foot in targets:
        j = body.effector(foot)
        hip = body.joint(f"{foot.split('_')[0]}_hip")
        reach = REACH_MARGIN * norms(np.diff(positions[0, body.path(hip, j)], axis=0)).sum()
        d = targets[foot] - positions[:, hip]
        rise = up.height(d)  # lowering the hip by x: |d + x up|^2 = |d|^2 + 2 x rise + x^2 <= reach^2
        far = np.einsum("ni,ni->n", d, d)
        disc = rise * rise - far + reach * reach
        need = -rise - np.sqrt(np.maximum(disc, 0.0))
        fixable = held[foot] & (far > reach * reach) & (disc >= 0)  # disc < 0: too far across
        drop = np.maximum(drop, np.where(fixable, np.clip(need, 0.0, MAX_DROP * leg), 0.0))
    return smooth_up(drop, frame_time, 0.1) if drop.any() else drop

