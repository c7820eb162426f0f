"""Feet on the ground: heel and toe contacts held, a raised or sloped floor, and the pelvis
lowered where a held foot is out of the leg's reach.

A foot is down from heel-strike to toe-off. While its heel (the ankle) is down the heel stays
put; while its toe is down the toe does, so the foot rolls off about the toe as the capture
rolled it; flat on the ground, both. The foot keeps its captured orientation throughout and is
only moved across the ground (and onto a new floor), by an offset that is blended in and out
around each contact and carried from one contact to the next across a short lift.
"""

from typing import NamedTuple

import numpy as np
from scipy.ndimage import uniform_filter1d

from mocap.edit.contacts import point_contacts, spans
from mocap.edit.tasks import blend_frames, smooth_up, smoothstep, window_weights

REACH_MARGIN = 0.999  # planted feet keep the knee this much short of straight (a straight knee has no bend to keep)
MAX_DROP = 0.15  # of the leg: the most the pelvis is lowered to keep a held foot within reach
PIVOT_S = 0.04  # seconds over which the pivot passes from heel to toe


class FootPlan(NamedTuple):
    """One planted foot: ``contact`` (F,) bool frames its heel or toe is down, ``heel`` and
    ``toe`` (F,) bool each point's own, ``weight`` (F,) how much of ``offset`` (F, 3) (world
    units, added to the captured ankle) applies, the rest following the body."""

    joint: int
    toe: int
    contact: np.ndarray
    heel: np.ndarray
    toes: np.ndarray
    weight: np.ndarray
    offset: np.ndarray


def leg_length(body, positions):
    """The left leg's length, hip to ankle, in frame 0 of ``positions`` (F, J, 3)."""
    return float(np.linalg.norm(np.diff(positions[0, body.path("left_hip", "left_ankle")], axis=0), axis=1).sum())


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
    return float(np.percentile(up.height(positions[:, feet]).min(1), 2))


def floor_lift(task, body, positions, up, start, stop, frame_time):
    """(F,) how far the body rises for a task's ``floor`` and ``slope`` (under the pelvis), eased
    in and out at the edges of its window, and the new floor's height above the captured one."""
    lift = 0.0 if task.floor is None else float(task.floor) - captured_floor(body, task, positions, up)
    shift = lift + terrain(task, up, positions[:, body.joint("pelvis")])
    b = blend_frames(task, frame_time)
    n = len(positions)
    edges = window_weights(n, start, stop, b if start > 0 else 0, b if stop < n else 0)
    return shift * edges, lift


def _soft(mask, size):
    return uniform_filter1d(mask.astype(np.float64), max(1, size), mode="nearest") * mask


def plan_foot(task, body, foot, source, up, leg, frame_time, start, stop, lift):
    """The ``FootPlan`` of one foot of a ``PlantFeet`` task over ``source`` (F, J, 3), the
    captured positions; ``lift`` the new floor's rise (0 for the capture's)."""
    n = len(source)
    j, t = body.effector(foot), toe_joint(body, foot)
    heel_p = source[:, j]
    toe_p = source[:, t] if t >= 0 else None
    detect = dict(up=up, frame_time=frame_time, leg_length=leg, height_fraction=task.height_fraction,
                  speed_fraction=task.speed_fraction)
    heel = point_contacts(heel_p, **detect)
    toes = point_contacts(toe_p, **detect) if toe_p is not None else np.zeros(n, bool)
    for m in (heel, toes):
        m[:start] = m[stop:] = False
    contact = heel | toes
    pivot = round(PIVOT_S / frame_time)
    wh, wt = _soft(heel, pivot), _soft(toes, pivot)
    offset = np.zeros((n, 3))
    vertical = np.zeros(n)
    where = spans(contact)
    for a, b in where:
        span = slice(a, b)
        flat = heel[span] & toes[span]
        ref_h = flat if flat.any() else heel[span]
        ref_t = flat if flat.any() else toes[span]
        hh, ht = wh[span], wt[span]
        lock = np.zeros((b - a, 3))
        if ref_h.any():
            lock += hh[:, None] * (heel_p[span][ref_h].mean(0) - heel_p[span])
        if ref_t.any():
            lock += ht[:, None] * (toe_p[span][ref_t].mean(0) - toe_p[span])
        total = hh + ht
        lock /= np.where(total > 0, total, 1.0)[:, None]
        lock[:, up.axis] = 0.0  # across the ground only: the foot keeps its captured heights
        offset[span] = lock
        ground = heel_p[span][ref_h].mean(0) if ref_h.any() else toe_p[span][ref_t].mean(0)
        vertical[span] = lift + terrain(task, up, ground)
    weight = contact.astype(np.float64)
    blend = blend_frames(task, frame_time)
    _extend(offset, vertical, weight, where, blend, n)
    edges = window_weights(n, start, stop, blend if start > 0 else 0, blend if stop < n else 0)
    weight *= edges
    offset += vertical[:, None] * up.vector
    return FootPlan(j, t, contact, heel, toes, weight, offset)


def _extend(offset, vertical, weight, where, blend, n):
    """Carry the held offsets (F, 3) and floor rises (F,) past each contact ``where`` (K, 2):
    across a lift of at most twice ``blend`` frames from one contact's last value to the next's
    first (held throughout), else fading out over ``blend`` frames (``weight`` (F,) falling)."""
    def fade(frames, edge, distance):
        offset[frames], vertical[frames] = offset[edge], vertical[edge]
        weight[frames] = smoothstep(1.0 - distance / (blend + 1))

    for k, (a, b) in enumerate(where):
        if k == 0:
            frames = np.arange(max(a - blend, 0), a)
            fade(frames, a, a - frames)
        nxt = where[k + 1][0] if k + 1 < len(where) else None
        if nxt is not None and nxt - b <= 2 * blend:
            frames = np.arange(b, nxt)
            s = smoothstep((frames - b + 1) / (nxt - b + 1))[:, None]
            offset[frames] = (1 - s) * offset[b - 1] + s * offset[nxt]
            vertical[frames] = (1 - s[:, 0]) * vertical[b - 1] + s[:, 0] * vertical[nxt]
            weight[frames] = 1.0
            continue
        frames = np.arange(b, min(b + blend, n))
        fade(frames, b - 1, frames - b + 1)
        if nxt is not None:
            frames = np.arange(max(nxt - blend, b + blend), nxt)
            fade(frames, nxt, nxt - frames)


def pelvis_drop(targets, held, body, positions, up, frame_time, leg):
    """(F,) how far to lower the pelvis so that every held foot (``held[foot]`` (F,) bool, its
    target ``targets[foot]`` (F, 3)) lies within ``REACH_MARGIN`` of its leg's length from the
    hip, at most ``MAX_DROP`` of the leg, smoothed over about 0.1 s so that the pelvis does not
    jerk."""
    drop = np.zeros(len(positions))
    for foot in targets:
        j = body.effector(foot)
        hip = body.joint(f"{foot.split('_')[0]}_hip")
        reach = REACH_MARGIN * np.linalg.norm(np.diff(positions[0, body.path(hip, j)], axis=0), axis=1).sum()
        d = targets[foot] - positions[:, hip]
        rise = up.height(d)  # lowering the hip by x: |d + x up|^2 = |d|^2 + 2 x rise + x^2 <= reach^2
        disc = rise * rise - (d * d).sum(1) + reach * reach
        need = -rise - np.sqrt(np.maximum(disc, 0.0))
        fixable = held[foot] & ((d * d).sum(1) > reach * reach) & (disc >= 0)  # disc < 0: too far across
        drop = np.maximum(drop, np.where(fixable, np.clip(need, 0.0, MAX_DROP * leg), 0.0))
    return smooth_up(drop, frame_time, 0.1) if drop.any() else drop

