"""Feet on the ground: heel and toe contacts held, a raised or sloped floor, and the pelvis
lowered where a held foot is out of the leg's reach.

A foot is down from heel-strike to toe-off. One of its heel (the ankle) and toe holds it at a
time, the slower of those down, so it lands on the heel and rolls off about the toe as the
capture did. The foot keeps its captured orientation and heights throughout and is only moved
across the ground (and onto a new floor): eased from the capture's path onto the hold, arriving
at rest, and off it again at the capture's pace (the hold's offset fading), no faster than
``CATCH_UP``; carried from one hold to the next across a short lift.

Floors are measured at the soles: a foot's lowest point is the lowest of the joints below its
ankle (toes, their End Sites) and of the sole under the ankle, ``sole_rests`` below it. On a
floor asked for (a height, a slope) each contact is set down so that the lowest its sole gets
during the contact touches that floor (``contact_levels``): the capture's ground (often tilted
or uneven by a few centimetres) is flattened onto the new one, the pelvis following, and the
foot keeps the captured rise and fall about it, held or not.
"""

from typing import NamedTuple

import numpy as np
from scipy.ndimage import gaussian_filter1d

from mocap.arrays import norms
from mocap.edit.contacts import points_down, spans
from mocap.up_axis import ACROSS
from mocap.edit.tasks import FEET, blend_frames, gaussian_weights, smooth_up, window_weights
from mocap.edit.limb import SOFT_BEND
from mocap.kernels.feet import (ankle_rest as kernel_ankle_rest, floor_raise as kernel_floor_raise, held_drop, hold_offsets,
                                knee_shape as kernel_knee_shape, lowest_sole as kernel_lowest_sole, pivots, sole_floor)
from mocap.kernels.measures import sharp_dips as kernel_sharp_dips
from mocap.kernels.smoothing import uniform_nearest

REACH_MARGIN = 0.999  # planted feet keep the knee this much short of straight (a straight knee has no bend to keep)
MAX_HEEL_RISE = np.radians(30.0)  # the most a held foot's heel is rolled up about its toe
MAX_DROP = 0.15  # of the leg: the most the pelvis is lowered to keep a held foot within reach
PIVOT_S = 0.04  # seconds over which heel and toe speeds are smoothed to choose the pivot
SWITCH = 1.5  # the pivot passes to the other point when that one is this many times slower
CATCH_UP = 0.5  # leg lengths per second: the fastest a released foot catches up with the capture
ANKLE_REST = 0.08  # of the leg: the ankle's height over its sole where no joint lies below it (stature: 0.039 against 0.530 at the hip; Winter)
FLAT = 5.0  # percent: the frames an ankle is lowest in, its heel down
LEVEL_BAND = 0.01  # of the leg: a contact resting this little over or under the captured floor rests as much over or under the new one
LEVEL_S = 0.05  # seconds: a contact's level passes on to the next no more abruptly than over about this
GROUND_S = 0.1  # seconds: the pelvis follows the contacts' levels smoothed over about this
KNEE_SLACK = 0.003  # of the leg: how far a held foot's target may sink to keep the knee's captured shape
DIP_DEG, DIP_S = 5.0, 0.05  # a knee's sharp dip: this many degrees under its highest within this long on each side
KNEE_S = 0.06  # seconds: a held knee's change from the capture is smoothed over about this (a sharp dip lasts 0.1 s)
KNEE_PASSES = 2  # smoothings, each brought back within the slack and reaching 2 KNEE_S (a change reaches 0.24 s, no further)


class Ground(NamedTuple):
    """Where a foot of a ``PlantFeet`` task with a floor or slope is set down: ``height`` the
    floor asked for; ``level`` (F,) the heights its contacts rest at in the capture
    (``contact_levels``); ``joints`` (K,) its ``foot_joints`` and ``rest`` (K,) how far above
    the sole each rests (``sole_rests``)."""

    height: float
    level: np.ndarray
    joints: np.ndarray
    rest: np.ndarray


class FootPlan(NamedTuple):
    """One planted foot: ``contact`` (F,) bool frames its heel or toe is down, ``heel`` and
    ``toe`` (F,) bool each point's own, ``weight`` (F,) how much of ``offset`` (F, 3) (world
    units, added to the captured ankle) applies, the rest following the body; ``speed`` (F,)
    the captured speed across the ground of the slower of heel and toe, units per second;
    ``ground`` its ``Ground`` on a floor asked for (None: the capture's, its heights kept), and
    there ``lifted`` (F,) how much of the offset's height applies: in every frame of the window,
    held or not, so that a lifting or swinging foot keeps its height over the new floor under it
    (None: as much as of the rest, ``weight``); ``landing`` (F,) int the first frame of the hold
    each frame eases onto (-1 where none)."""

    joint: int
    toe: int
    contact: np.ndarray
    heel: np.ndarray
    toes: np.ndarray
    weight: np.ndarray
    offset: np.ndarray
    speed: np.ndarray
    ground: Ground | None
    lifted: np.ndarray | None
    landing: np.ndarray


def leg_length(body, positions):
    """The left leg's length, hip to ankle, in frame 0 of ``positions`` (F, J, 3)."""
    return float(norms(np.diff(positions[0, body.path("left_hip", "left_ankle")], axis=0)).sum())


def toe_joint(body, foot):
    """The toe joint of ``foot`` (-1 if the skeleton has none)."""
    return body.joints.get(f"{foot.split('_')[0]}_toe", -1)


def terrain(task, up, points):
    """Ground rise (...,) under points (..., 3) from the task's slope (None: level), the capture's floor left where it is."""
    if task is None:
        return np.zeros(points.shape[:-1])
    xz = up.horizontal(points)
    return task.slope[0] * xz[..., 0] + task.slope[1] * xz[..., 1]


def foot_joints(body, foot):
    """(K,) the ankle of ``foot`` and every joint below it (toes, End Sites), the ankle first."""
    return body.skeleton.subtrees[body.effector(foot)].nonzero()[0]


def sole_rests(body, feet, positions, up, leg):
    """``{foot: (K,)}``: how far above the sole each of the ``foot_joints`` of ``feet`` rests,
    from the captured ``positions`` (F, J, 3): the ankle, its height over the lowest of the
    joints below it in the frames it is lowest in (its lowest ``FLAT`` %, the heel down: the
    median), the lesser of the two feet's (they are built alike, and a foot whose lowest frames
    are not flat gives too much, which would lift its sole off the floor), or ``ANKLE_REST`` of
    the leg ``leg`` where no joint lies below it; the joints below it 0 (toes and their tips are
    the sole)."""
    ankle = min(_ankle_rest(body, f, positions, up) for f in FEET)
    out = {}
    for foot in feet:
        out[foot] = np.zeros(foot_joints(body, foot).size)
        out[foot][0] = ankle if out[foot].size > 1 else ANKLE_REST * leg
    return out


def _ankle_rest(body, foot, positions, up):
    """The ankle's height over the joints below it in the frames it is lowest in (inf: none)."""
    joints = foot_joints(body, foot)
    if joints.size == 1:
        return np.inf
    return kernel_ankle_rest(positions, joints, up.axis, float(up.sign), FLAT)  # (the median of those, at least 0)


def lowest_sole(positions, joints, rest, up):
    """(F,) the height of a foot's lowest sole point: the least over its ``joints`` (K,) of
    their heights in ``positions`` (F, J, 3) less ``rest`` (K,) (``sole_rests``)."""
    out = np.empty(len(positions))
    kernel_lowest_sole(out, positions, np.asarray(joints, np.int64), np.asarray(rest, np.float64), up.axis, float(up.sign))
    return out


def clearance(task, up, points, rest, floor):
    """(F,) how far a foot's sole is above the ground ``floor`` plus the task's slope: the least,
    over the foot's joints (points (F, K, 3), ``rest`` (K,) from ``sole_rests``), of the height
    of the sole under each over the ground there."""
    return (up.height(points) - rest - floor - terrain(task, up, points)).min(1)


def kept_over_floor(task, targets, source, joints, rest, floor, up):
    """(F,) how far to raise a foot's ankle ``targets`` (F, 3) so that its sole, moved with the
    ankle from the capture ``source`` (F, J, 3) (``joints`` (K,) its ``foot_joints``, ``rest``
    (K,) their ``sole_rests``), goes no lower than the ground (``floor`` and the slope of the
    foot's ``PlantFeet`` task; None: level) nor than the capture's own sole where that is lower
    (as continuous as the carry: smoothing it ahead would lift a foot still on the ground). A foot
    that goes with the body while a reach carries the pelvis down went under the floor with it as
    it lifted off (PyMO's walk, a reach 1.5 arms down: 0.06 leg)."""
    out = np.empty(len(targets))
    slope = np.zeros(2) if task is None else np.asarray(task.slope, np.float64)
    kernel_floor_raise(out, np.ascontiguousarray(targets, np.float64), source, np.asarray(joints, np.int64),
                       np.asarray(rest, np.float64), float(floor), slope, task is not None, up.axis, float(up.sign), *ACROSS[up.axis])
    return out


def captured_floor(body, rests, positions, up):
    """The capture's floor height: the 2nd percentile over frames of the lowest sole point of the
    feet of ``rests`` (``sole_rests``) in ``positions`` (F, J, 3)."""
    joints = np.concatenate([foot_joints(body, f) for f in rests])
    return sole_floor(positions, joints, np.concatenate(list(rests.values())), up.axis, float(up.sign), 2.0)


def foot_contacts(task, body, foot, source, up, leg, frame_time, start, stop):
    """``(points, down, raw)`` of one foot of a ``PlantFeet`` task over ``source`` (F, J, 3): the
    captured paths (F, 3) of its heel (the ankle) and toe (where it has one), when each is down
    ((2, F) bool, within ``[start, stop)``, on the task's ``reference`` where it has one; a
    missing toe never) and the speeds across the ground of those points ((2, F), inf for a
    missing toe), units per second (``contacts.points_down``)."""
    n = len(source)
    j, t = body.effector(foot), toe_joint(body, foot)
    joints = [j] + ([t] if t >= 0 else [])
    points = [source[:, k] for k in joints]
    detect = dict(up=up, frame_time=frame_time, leg_length=leg, height_fraction=task.height_fraction,
                  speed_fraction=task.speed_fraction)
    down, raw = np.zeros((2, n), bool), np.full((2, n), np.inf)
    down[:len(joints)], raw[:len(joints)] = points_down(np.ascontiguousarray(source, np.float64), joints, **detect)
    if task.reference is not None:
        down[:len(joints)] = points_down(np.ascontiguousarray(task.reference, np.float64), joints, **detect)[0]
    down[:, :start] = down[:, stop:] = False
    return points, down, raw


def contact_levels(sole, contact, frame_time, floor, band):
    """(F,) the heights a foot's contacts rest at in the capture, as they are set down on a floor
    asked for: over each run of ``contact`` (F,) bool the least of ``sole`` (F,) (its lowest
    sole point's heights), less as much as ``band`` of its height over the captured ``floor`` or
    more as much of its depth under it (a contact that rests a little over the floor stays that
    little over the new one: a standing foot is not pulled down by a straight knee; one that
    dips a little under it stays as little under: lifted by its lowest frame, a foot that sank
    at heel-strike hovered as it rolled off); from one run's to the next's linearly between
    them (the first's before, the last's after), kept under its lower envelope over ``LEVEL_S``
    so that it never jumps, and never above ``sole`` (a foot dipping lower as it lands or lifts
    off stays on the floor); ``floor`` everywhere without contacts."""
    where = spans(contact)
    if not len(where):
        return np.full(len(sole), floor)
    lows = np.array([sole[a:b].min() for a, b in where])
    lows = np.repeat(lows - np.clip(lows - floor, -band, band), 2)
    level = np.interp(np.arange(len(sole)), (where - [0, 1]).ravel(), lows)
    top = lows.max()
    return np.minimum(top - smooth_up(top - level, frame_time, LEVEL_S), sole)


def floor_lift(task, body, positions, up, leg, start, stop, frame_time, first=0):
    """``(shift, floor, new, grounds)`` for a task's ``floor`` and ``slope``: how far the body
    rises (F,) (onto the new floor, with its slope under the pelvis, and with the contacts'
    levels flattened onto it, smoothed), eased in and out at the edges of its window; the
    captured floor's height and the new one's; per foot of the task its ``Ground``, from
    ``positions`` (F, J, 3), the captured ones. ``first``: the clip's first frame of motion (1
    after a reference pose, which is not moved and whose feet set no level: the walk's T-pose,
    its feet low, dropped the next frame's swinging foot 1.9 units, 0.65 under the frame after)."""
    rests = sole_rests(body, task.feet, positions, up, leg)
    floor = captured_floor(body, rests, positions, up)
    new = floor if task.floor is None else float(task.floor)
    grounds = {}
    for foot, rest in rests.items():
        _, down, _ = foot_contacts(task, body, foot, positions, up, leg, frame_time, start, stop)
        joints = foot_joints(body, foot)
        level = contact_levels(lowest_sole(positions, joints, rest, up), down[0] | down[1], frame_time, floor, LEVEL_BAND * leg)
        if 0 < first < len(level):
            level[:first] = level[first]
        grounds[foot] = Ground(new, level, joints, rest)
    ground = floor - np.mean([g.level for g in grounds.values()], axis=0)
    ground = gaussian_filter1d(ground, max(1.0, GROUND_S / frame_time), mode="nearest")
    shift = new - floor + ground + terrain(task, up, positions[:, body.joint("pelvis")])
    b = blend_frames(task, frame_time)
    n = len(positions)
    start = max(start, first)
    edges = window_weights(n, start, stop, b if start > first else 0, b if stop < n else 0)
    return shift * edges, floor, new, grounds


def plan_foot(task, body, foot, source, up, leg, frame_time, start, stop, ground=None, first=0, eased=True):
    """The ``FootPlan`` of one foot of a ``PlantFeet`` task over ``source`` (F, J, 3), the
    captured positions, in frames ``[start, stop)``; ``ground`` its ``Ground`` on a floor asked
    for (None: the capture's, where the foot keeps its heights); ``first`` the clip's first
    frame of motion (1 after a reference pose), where a window starting there does not ease in;
    ``eased``: the window's edges ease in and out at all."""
    n = len(source)
    j, t = body.effector(foot), toe_joint(body, foot)
    points, down, raw = foot_contacts(task, body, foot, source, up, leg, frame_time, start, stop)
    contact = down[0] | down[1]
    speed = np.empty((n, 2))  # (heel and toe speeds smoothed: ``uniform_filter1d``'s, mode "nearest")
    uniform_nearest(speed, raw, max(1, round(PIVOT_S / frame_time)))
    pivot = np.empty(n, np.int64)
    pivots(pivot, np.ascontiguousarray(down.T), np.ascontiguousarray((down & (raw <= task.speed_fraction * leg)).T), speed, SWITCH)
    where = spans(contact)
    offset, weight, landing = np.empty((n, 3)), np.empty(n), np.empty(n, np.int64)
    blend = blend_frames(task, frame_time)
    hold_offsets(offset, weight, landing, np.stack([points[0], points[-1]]), pivot, where[:, 0].copy(),
                 where[:, 1].copy(), blend, CATCH_UP * leg * frame_time, *ACROSS[up.axis])
    offset[:, up.axis] = 0.0  # across the ground only: the foot keeps its captured heights ...
    if ground is not None:  # ... about each contact's level, set down on the new floor (slope and all) where it is moved to
        moved = source[:, ground.joints] + offset[:, None]
        sole = (up.height(moved) - ground.rest).min(1)
        offset += (sole - ground.level - clearance(task, up, moved, ground.rest, ground.height))[:, None] * up.vector
    edges = window_weights(n, start, stop, blend if eased and start > first else 0, blend if eased and stop < n else 0)
    return FootPlan(j, t, contact, down[0], down[1], weight * edges, offset, np.minimum(raw[0], raw[1]), ground,
                    None if ground is None else edges, landing)


def knee_shape(targets, positions, source, joints, leg, weights, rest, floor, slope, up, length, frame_time):
    """A held leg's ankle ``targets`` (F, 3), changed in place where ``weights`` (F,) hold the foot
    and move its ankle, so that its knee's change from the bend the ``source`` (F, J, 3) gives it
    (its hip-to-ankle distance; no straighter than ``SOFT_BEND``, where the soft limit begins) is
    smooth in time: each lowered along ``up`` by at most its room (``KNEE_SLACK`` of the leg
    ``length``; the foot's ``joints`` (K,), the ankle first, moved with it, its sole never under
    the ``floor`` (``slope`` (2,) rising it) nor any of its points, each ``rest`` (K,) above the
    sole, under the lowest that point comes to within about ``KNEE_S``; never further than
    ``REACH_MARGIN`` of the leg from the hip where it was nearer), the change in the bend its
    distance from the hip gives smoothed over about ``KNEE_S`` within that, ``KNEE_PASSES``
    times (frames further than that from a change stay as they were), with the legs as they
    are in ``positions`` (F, J, 3) (``leg``: its hip and knee joints;
    ``mocap.kernels.feet.knee_shape``). A foot held while the capture's still slides (landing,
    rolling off) asks the knee for a change of a degree or two over a few frames, a dip or
    notch the capture does not have; a knee near straight turns much for a millimetre. (Down
    only: raised, a sole that barely touches the floor would hover over it; across the ground,
    a foot would skate.)"""
    hip, knee = (int(j) for j in leg)
    near = 2 * max(1, int(round(KNEE_S / frame_time))) + 1
    kernel_knee_shape(targets, positions[:, joints[0]], positions[:, hip], source, joints, knee, hip, weights, rest, float(floor),
                      np.asarray(slope, np.float64), up.vector, np.array(ACROSS[up.axis]), near, KNEE_SLACK * length, SOFT_BEND,
                      REACH_MARGIN, 1e-9 * length, gaussian_weights(KNEE_S / frame_time), KNEE_PASSES)


def pelvis_drop(targets, held, body, positions, up, frame_time, leg, shift=None):
    """(F,) how far to lower the pelvis so that every held foot (``held[foot]`` (F,) bool, its
    target ``targets[foot]`` (F, 3)) lies within ``REACH_MARGIN`` of its leg's length from the
    hip, at most ``MAX_DROP`` of the leg, smoothed over about 0.1 s so that the pelvis does not
    jerk; the body posed as ``positions`` (F, J, 3) less ``shift`` (F, 3) (where given)."""
    drop = np.zeros(len(positions))
    for foot in targets:  # lowering the hip by x: |d + x up|^2 = |d|^2 + 2 x rise + x^2 <= reach^2 (d: hip to target)
        j = body.effector(foot)
        hip = body.joint(f"{foot.split('_')[0]}_hip")
        rest = positions[0, body.path(hip, j)]
        rest = rest if shift is None else rest - shift[0]
        reach = float(REACH_MARGIN * norms(np.diff(rest, axis=0)).sum())
        held_drop(drop, np.ascontiguousarray(targets[foot], np.float64), positions[:, hip], np.zeros((0, 3)) if shift is None else shift,
                  held[foot], reach, up.axis, float(up.sign), float(MAX_DROP * leg))
    return smooth_up(drop, frame_time, 0.1) if drop.any() else drop


def knee_bends(legs):
    """(N,) degrees a knee is bent in ``legs`` (N, 3, 3): hip, knee and ankle positions."""
    thigh, shin = legs[:, 0] - legs[:, 1], legs[:, 2] - legs[:, 1]
    cos = np.einsum("ni,ni->n", thigh, shin) / np.maximum(norms(thigh) * norms(shin), 1e-300)
    return 180.0 - np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def dip_width(frame_time):
    """Frames: how far either side of a frame ``sharp_dips`` looks (``DIP_S``, at least one)."""
    return max(1, int(round(DIP_S / frame_time)))


def sharp_dips(bend, frame_time):
    """(D,) the frames (indices into ``bend`` (N,) degrees) where it dips sharply: lower than the
    ``DIP_S`` seconds before it, no higher than those after, and ``DIP_DEG`` under the highest on
    each side (``mocap.kernels.measures.sharp_dips``; none where those frames hold a NaN)."""
    dips = np.empty((len(bend), 1), bool)
    kernel_sharp_dips(dips, np.ascontiguousarray(bend, np.float64).reshape(-1, 1), dip_width(frame_time), DIP_DEG)
    return np.flatnonzero(dips[:, 0])
