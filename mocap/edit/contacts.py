"""The ground under a clip: its up axis, and when a heel or a toe is down on it.

Heights are along the clip's up axis (``Up``: detected from the body, the head above the feet,
so Y-up and Z-up files both work); thresholds scale with the leg, so the same defaults work for
clips in centimetres, inches or CMU's scaled units. Frame spans are half-open ``[start, stop)``.
"""

from typing import NamedTuple

import numpy as np

from mocap.kernels.feet import hold_contacts
from mocap.arrays import norms, percentile
from mocap.edit.tasks import HEIGHT_FRACTION, SPEED_FRACTION

MAX_GAP_S = 0.05  # seconds: shorter lifts inside a contact are noise
RELEASE = 2.0  # a contact lasts while its point moves slower than this times the speed that starts one ...
RELEASE_S = 0.05  # ... for at most this many seconds past the frames where it is slower than that speed
AXES = "XYZ"
ACROSS = ([1, 2], [0, 2], [0, 1])  # the axes across each up axis


class Up(NamedTuple):
    """The up axis: ``axis`` 0, 1 or 2 (X, Y, Z) and ``sign`` +1 or -1."""

    axis: int
    sign: float

    @property
    def vector(self):
        v = np.zeros(3)
        v[self.axis] = self.sign
        return v

    def height(self, p):
        """(...,) heights of points (..., 3)."""
        return self.sign * p[..., self.axis]

    def horizontal(self, v):
        """(..., 2) the components of (..., 3) vectors across the up axis."""
        return np.asarray(v)[..., ACROSS[self.axis]]

    def turn_to_y(self):
        """(4,) the quarter (or half) turn ``(w, x, y, z)`` that points this axis along +Y, as a
        viewer draws every clip upright."""
        if self.axis == 1:
            return np.array([1.0, 0.0, 0.0, 0.0]) if self.sign > 0 else np.array([0.0, 0.0, 0.0, 1.0])
        axis = np.cross(self.vector, [0.0, 1.0, 0.0])  # the shortest arc: a quarter turn about the third axis
        return np.concatenate([[np.sqrt(0.5)], np.sqrt(0.5) * axis])

    def __str__(self):
        return ("+" if self.sign > 0 else "-") + AXES[self.axis]

    @staticmethod
    def parse(text):
        """``Up`` from ``"y"``, ``"+Z"``, ``"-y"`` ...; ``ValueError`` otherwise."""
        t = str(text).strip().upper()
        sign = -1.0 if t.startswith("-") else 1.0
        t = t.lstrip("+-")
        if t not in AXES or not t:
            raise ValueError(f"up axis must be x, y or z (optionally signed: -y), found {text!r}")
        return Up(AXES.index(t), sign)


def detect_up(body, positions):
    """The ``Up`` of a humanoid clip: the axis along which its head stands highest above its
    ankles, by the median over frames (positions (F, J, 3))."""
    return up_of(head_rise(body, positions))


def head_rise(body, positions):
    """(F, 3) the head's position from the ankles' midpoint at each frame (positions (F, J, 3))."""
    return positions[:, body.joint("head")] - positions[:, [body.joint("left_ankle"), body.joint("right_ankle")]].mean(1)


def up_of(rise):
    """The ``Up`` along which the median of ``rise`` (F, 3, from ``head_rise``) is largest."""
    rise = np.median(rise, axis=0)
    axis = int(np.argmax(np.abs(rise)))
    return Up(axis, 1.0 if rise[axis] >= 0 else -1.0)


def spans(mask):
    """(K, 2) ``[start, stop)`` of the runs of True in a (F,) bool array."""
    padded = np.zeros(len(mask) + 2, bool)
    padded[1:-1] = mask
    return np.flatnonzero(padded[1:] != padded[:-1]).reshape(-1, 2)


def floor_height(point, up):
    """The height a foot point (F, 3) rests at: the 2nd percentile of its heights (one bad frame
    does not set it)."""
    return float(percentile(up.height(point), 2))


def horizontal_speed(point, up, frame_time):
    """(F,) speed of a point (F, 3) across the ground, length units per second."""
    if len(point) < 2:
        return np.zeros(len(point))
    h = up.horizontal(point)
    step = np.empty(h.shape)  # np.gradient's central differences, one-sided at the ends (without its fixed cost)
    step[1:-1] = (h[2:] - h[:-2]) / 2.0
    step[0], step[-1] = h[1] - h[0], h[-1] - h[-2]
    return norms(step) / frame_time


def point_contacts(point, up, frame_time, leg_length, height_fraction=HEIGHT_FRACTION, speed_fraction=SPEED_FRACTION, speed=None):
    """(F,) bool: frames where a foot point (F, 3) (a heel or a toe) is down: within
    ``height_fraction * leg_length`` of its own ``floor_height`` and moving
    slower than ``speed_fraction * leg_length`` per second across the ground; each contact then
    grows by up to ``RELEASE_S`` while the point stays that low and slower than ``RELEASE`` times
    that speed (so a foot landing or lifting is held from a little before it slows down to a
    little after), and lifts shorter than ``MAX_GAP_S`` are closed (however short, a contact is
    kept: its hold is eased in and out). speed: the point's ``horizontal_speed``, where the caller
    has it."""
    n = len(point)
    if n < 2:
        return np.zeros(n, bool)
    low = up.height(point) <= floor_height(point, up) + height_fraction * leg_length
    speed = horizontal_speed(point, up, frame_time) if speed is None else speed
    out = np.empty(n, bool)
    hold_contacts(out, low & (speed <= speed_fraction * leg_length), low & (speed <= RELEASE * speed_fraction * leg_length),
                  max(1, round(RELEASE_S / frame_time)), max(1, round(MAX_GAP_S / frame_time)))
    return out
