"""Feet on the ground: heel and toe contacts held, a raised or sloped floor, and the pelvis
lowered where a held foot is out of the leg's reach.

A foot is down from heel-strike to toe-off. One of its heel (the ankle) and toe holds it at a
time, the slower of those down, so it lands on the heel and rolls off about the toe as the
capture did. The foot keeps its captured orientation and heights throughout and is only moved
across the ground (and onto a new floor): eased from the capture's path onto the hold, arriving
at rest, and off it again from rest, no faster than ``CATCH_UP``; carried from one hold to the
next across a short lift.
"""

import math
from typing import NamedTuple

import numpy as np
from scipy.ndimage import uniform_filter1d

from mocap.kernels.feet import pivots
from mocap.arrays import norms, percentile
from mocap.edit.contacts import horizontal_speed, point_contacts, spans
from mocap.edit.tasks import blend_frames, smooth_up, smoothstep, window_weights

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
    offset, weight = np.zeros((n, 3)), contact.astype(np.float64)
    for a, b in where:
        offset[a:b] = _pivot_offsets(points, pivot, a, b)
    blend = blend_frames(task, frame_time)

    def fade(size):  # frames a hold's offset fades over: ``blend``, or longer so the foot catches up no faster than CATCH_UP
        return max(blend, int(np.ceil(1.5 * math.hypot(*up.horizontal(size)) / (CATCH_UP * leg * frame_time))))

    for k, (a, b) in enumerate(where):  # the foot eased onto each hold and off it, from and to rest
        before = fade(offset[a]) if k == 0 else 0
        if k == 0:
            frames = np.arange(max(a - before, 0), a)
            weight[frames], offset[frames] = _landing(points, pivot, offset, a, frames, before)
        nxt = where[k + 1][0] if k + 1 < len(where) else None
        if nxt is not None and nxt - b <= 2 * blend:  # a short lift: carried from this hold to the next, no faster
            # than CATCH_UP (the change starting inside the one hold and ending inside the other where the lift is too short)
            x = max(0, fade(offset[nxt] - offset[b - 1]) - (nxt - b)) // 2
            x = min(x, (b - a) // 2, (where[k + 1][1] - nxt) // 2)
            lo, hi = b - 1 - x, nxt + x
            frames = np.arange(lo + 1, hi)
            s = smoothstep((frames - lo) / (hi - lo))[:, None]
            offset[frames], weight[frames] = (1 - s) * offset[lo] + s * offset[hi], 1.0
            continue
        out, into = fade(offset[b - 1]), fade(offset[nxt]) if nxt is not None else 0
        if nxt is not None and out + into > nxt - b:  # a lift too short for both: shared in proportion
            out, into = (nxt - b) * out // (out + into), (nxt - b) - (nxt - b) * out // (out + into)
        frames = np.arange(b, min(b + out, n))  # the pivot let go as a foot lifts off: from rest, to the capture's path
        last = points[pivot[b - 1]]
        weight[frames], offset[frames] = 1.0 - smoothstep((frames - b + 1) / (out + 1)), last[b - 1] + offset[b - 1] - last[frames]
        if nxt is not None:
            frames = np.arange(nxt - into, nxt)
            weight[frames], offset[frames] = _landing(points, pivot, offset, nxt, frames, into)
    offset[:, up.axis] = 0.0  # across the ground only: the foot keeps its captured heights ...
    offset += (lift + terrain(task, up, source[:, j] + offset))[:, None] * up.vector  # ... over the new floor
    edges = window_weights(n, start, stop, blend if eased and start > first else 0, blend if eased and stop < n else 0)
    return FootPlan(j, t, contact, down[0], down[1], weight * edges, offset, np.minimum(raw[0], raw[1]))


def _landing(points, pivot, offset, a, frames, size):
    """``(weights (N,), offsets (N, 3))`` at ``frames`` (N,), the ``size`` frames before a hold
    starting at ``a``: the foot eased (by the weights) from its path onto its first pivot's place
    (the offsets), arriving at rest."""
    first = points[pivot[a]]
    return smoothstep((frames - a + size + 1) / (size + 1)), first[a] + offset[a] - first[frames]


def _pivot_offsets(points, pivot, a, b):
    """(b - a, 3) how far to move the foot over the contact ``[a, b)`` so that its pivot
    (``pivot`` (F,): 0 the heel, 1 the toe of ``points``, each (F, 3)) stays put. The first pivot
    is held at its mean place over its turn; each next one where the foot has put it, so the
    foot never jumps."""
    turns = np.concatenate([[0], np.flatnonzero(np.diff(pivot[a:b])) + 1, [b - a]])
    out = np.zeros((b - a, 3))
    for k, (u, v) in enumerate(zip(turns, turns[1:])):
        p = points[pivot[a + u]][a:b]
        lock = np.full(v - u, 1.0 / (v - u)) @ p[u:v] if k == 0 else p[u] + out[u - 1]  # (the mean: numpy's (N, 3) mean(0) is slow)
        out[u:v] = lock - p[u:v]
    return out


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

