"""Default eases timed by the distance to travel.

A reach or look-at given no ease eases in, and out, over the time a minimum-jerk move of the
way it must travel takes when its peak speed (``MIN_JERK_PEAK`` times its mean) is the body's
own: for a reach, the effector's peak speed about its limb's base in the source (a hand about
its shoulder, a foot about its hip, the head about the chest); for a look-at, a person's
deliberate head turn, ``HEAD_PACE_DEG_S`` (not the capture's own peak: a punch or a kick made
a whip of a look, a still head a crawl). The way is the farthest the effector must go from
the capture to its goal over the window's first third (ease-in) and last third (ease-out):
to the goal through the task's waypoints, the goal brought within the limb's length of its
base (a goal out of reach is met, as far as it is, at that distance); a look-at's: the angle
from the capture's face to the target. A farther goal eases over longer, from ``MIN_EASE_S``
to a third of the window (so a goal within reach is still held in its middle third): a 70
degree look takes 0.66 s at that pace, a 1 s window's third 0.33 s. Eases given are kept as
given.
"""

from dataclasses import replace

import numpy as np

from mocap.arrays import norms, unit
from mocap.edit.look import head_axes
from mocap.edit.reach import arm_length, window_target
from mocap.edit.speed import MIN_JERK_PEAK
from mocap.edit.tasks import LookAt, Reach
from mocap.kernels import carry as carry_kernels
from mocap.rotations import quat_rotate

MIN_EASE_S = 0.2  # seconds: the shortest default ease
HEAD_PACE_DEG_S = 200.0  # a look's peak head speed, deg/s: a deliberate turn. Heads peak at 185 deg/s walking, running
# and hopping (T. Pozzo, A. Berthoz, L. Lefort, Exp. Brain Res. 82:97-106, 1990), under 90 walking or running in place
# and at 780 turning as fast as they can (G. E. Grossman et al., Exp. Brain Res. 70:470-476, 1988)


def timed(tasks, body, source, up, frame_time, skip):
    """``tasks`` with each ``Reach``'s and ``LookAt``'s default eases (neither seconds nor frames
    given) in frames (``ease_in_frames``, ``ease_out_frames``), timed by the way to travel over
    ``source`` (a ``WorldPose`` of ``body``), ``frame_time`` seconds a frame; ``skip``: frames of a
    reference pose before the motion (1 or 0), left out of its speeds."""
    out = []
    for task in tasks:
        sides = [side for side in ("ease_in", "ease_out") if isinstance(task, (Reach, LookAt))
                 and (getattr(task, side), getattr(task, f"{side}_frames")) == (None, None)]
        if sides:
            way, speed = ((_look_way(task, body, source, up), np.radians(HEAD_PACE_DEG_S) * frame_time)
                          if isinstance(task, LookAt) else _reach_way(task, body, source.positions, skip))
            eases = ease_frames_for(way, speed, task.stop - task.start, frame_time)
            task = replace(task, **{f"{side}_frames": eases[side == "ease_out"] for side in sides})
        out.append(task)
    return out


def ease_frames_for(way, speed, n, frame_time):
    """``(ease_in, ease_out)`` frames of a window of ``n`` frames whose effector travels ``way``
    ``(in, out)`` (units, or radians) at a peak ``speed`` (units, or radians, a frame): a
    minimum-jerk move's, at least ``MIN_EASE_S`` and at most a third of the window."""
    third, shortest = n // 3, int(round(MIN_EASE_S / frame_time))
    frames = MIN_JERK_PEAK * np.asarray(way, np.float64) / max(speed, 1e-300)
    return tuple(int(min(max(np.ceil(f - 1e-9), shortest), third)) for f in frames)


def _thirds(values, n):
    """``(in, out)``: the largest of ``values`` (n,) over a window's first and last third."""
    third = max(n // 3, 1)
    return float(values[:third].max()), float(values[-third:].max())


def _reach_way(task, body, p, skip):
    """A reach's way ``(in, out)`` in units and its effector's peak speed about its limb's base,
    units a frame, over the world positions ``p`` (F, J, 3)."""
    j = body.effector(task.effector)
    base, _ = body.limb(task.effector)
    a, b = task.start, task.stop
    length = arm_length(body, task.effector, p)
    goal, at, start = window_target(task, f"Reach {task.effector}"), p[a:b, base], p[a:b, j]
    off = goal - at
    goal = at + off * np.minimum(1.0, length / np.maximum(norms(off), 1e-300))[:, None]  # (within the limb's reach)
    via = np.asarray(task.via, np.float64).reshape(-1, 3)
    if len(via):
        points = np.concatenate([start[:, None], np.broadcast_to(via, (b - a, *via.shape)), goal[:, None]], axis=1)
        way = norms(np.diff(points, axis=1)).sum(1)
    else:  # (straight there: the same numbers)
        way = norms(goal - start)
    return _thirds(way, b - a), carry_kernels.peak_relative_step(np.ascontiguousarray(p), j, base, skip)


def _look_way(task, body, source, up):
    """A look-at's way ``(in, out)`` in radians: the capture's face to the target."""
    p, rot = source.positions, source.rotations
    frames = np.arange(task.start, task.stop)
    face = quat_rotate(rot[frames, body.joint("head")], head_axes(body, source, up)[:, 2])
    to = unit(window_target(task, "LookAt") - p[frames, body.joint("head")])
    return _thirds(np.arccos(np.clip(np.einsum("ni,ni->n", face, to), -1.0, 1.0)), frames.size)
