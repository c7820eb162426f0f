"""The tasks an edit is made of (``mocap.edits.edit``) and their timing over frame windows.

Each task works on a half-open frame window ``[start, stop)`` with ease-in, hold and ease-out:
an effector's target is its captured position blended towards the task's target by a smoothstep
weight, so the edit starts and ends on the capture (on the way out, the capture's own effector
positions are the targets, as in the original work's Alg. 4.10).
"""

from dataclasses import dataclass

import numpy as np

from mocap.contacts import HEIGHT_FRACTION, SPEED_FRACTION

STRATEGIES = ("auto", "limb", "trunk")  # auto: limb, trunk, or the pelvis moved as well, by distance
FEET = ("left_foot", "right_foot")
HANDS = ("left_hand", "right_hand")


@dataclass(frozen=True)
class Reach:
    """Move ``effector`` (``left_hand``, ..., ``head`` or a joint name) to ``target``: a world
    point (3,), or one per frame of the window (stop - start, 3), over frames ``[start, stop)``.
    priority: weight of this effector where the trunk is shared (higher gets closer). via:
    waypoints (K, 3) the effector passes through on its way to the target and back (a foot
    above a table's edge before it steps on it); obstacles in its way add their own."""

    effector: str
    target: tuple
    start: int
    stop: int
    ease_in: int = 10
    ease_out: int = 10
    priority: float = 1.0
    strategy: str = "auto"
    via: tuple = ()


@dataclass(frozen=True)
class PlantFeet:
    """Keep feet fixed while the capture has them on the ground, over ``[start, stop)`` (default
    the whole clip). floor: a height to put the ground at (None: where the capture has it);
    slope: (dh/dx, dh/dz) of the ground. Each contact holds the foot at its mean captured place,
    blended over ``blend`` frames before and after it."""

    feet: tuple = FEET
    floor: float = None
    slope: tuple = (0.0, 0.0)
    start: int = 0
    stop: int = None
    blend: int = 5
    height_fraction: float = HEIGHT_FRACTION
    speed_fraction: float = SPEED_FRACTION


@dataclass(frozen=True)
class LookAt:
    """Turn the neck and head so that the face points at ``target``: a world point (3,), or one
    per frame of the window (stop - start, 3), over ``[start, stop)``; never more than
    ``max_angle_deg`` from where the capture looks. The face's direction is the body's forward
    (hips' left-to-right axis across the up axis) carried in the head's frame."""

    target: tuple
    start: int
    stop: int
    ease_in: int = 10
    ease_out: int = 10
    max_angle_deg: float = 80.0


def default_ease(start, stop):
    """Frames of ease-in and of ease-out a window gets unless told: 10, or a third of a short one."""
    return min(10, (stop - start) // 3)


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def window_weights(n_frames, start, stop, ease_in, ease_out):
    """(F,) blend weights: 0 outside ``[start, stop)``, rising over the first ``ease_in`` frames
    of the window, 1 while held, falling over its last ``ease_out`` frames (smoothstep)."""
    t = np.arange(n_frames, dtype=np.float64)
    w = smoothstep(np.minimum((t - start + 1) / (ease_in + 1), (stop - t) / (ease_out + 1)))
    w[(t < start) | (t >= stop)] = 0.0
    return w


def smooth_up(x, frame_time, seconds=0.05):
    """(N,) ``x`` >= 0 smoothed over about ``seconds`` without going below it anywhere (a running
    maximum, then a Gaussian)."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d

    sigma = max(1.0, seconds / frame_time)
    return np.maximum(gaussian_filter1d(maximum_filter1d(x, int(4 * sigma) + 1), sigma, truncate=2.0), x)
