"""When a heel or a toe is down on the ground.

Heights are along the clip's up axis (``mocap.up_axis.Up``); thresholds scale with the leg, so
the same defaults work for clips in centimetres, inches or CMU's scaled units. Frame spans are half-open ``[start, stop)``.
"""

import numpy as np

from mocap.kernels.feet import points_down as kernel_points_down
from mocap.arrays import norms
from mocap.up_axis import ACROSS
from mocap.edit.tasks import HEIGHT_FRACTION, SPEED_FRACTION

MAX_GAP_S = 0.05  # seconds: shorter lifts inside a contact are noise
RELEASE = 2.0  # a contact lasts while its point moves slower than this times the speed that starts one ...
RELEASE_S = 0.05  # ... for at most this many seconds past the frames where it is slower than that speed
def spans(mask):
    """(K, 2) ``[start, stop)`` of the runs of True in a (F,) bool array."""
    padded = np.zeros(len(mask) + 2, bool)
    padded[1:-1] = mask
    return (padded[1:] != padded[:-1]).nonzero()[0].reshape(-1, 2)


def horizontal_speed(point, up, frame_time):
    """(F, ...) speeds of points (F, ..., 3) across the ground, length units per second."""
    if len(point) < 2:
        return np.zeros(np.shape(point)[:-1])
    h = up.horizontal(point)
    step = np.empty(h.shape)  # np.gradient's central differences, one-sided at the ends (without its fixed cost)
    step[1:-1] = (h[2:] - h[:-2]) / 2.0
    step[0], step[-1] = h[1] - h[0], h[-1] - h[-2]
    return norms(step) / frame_time


def point_contacts(point, up, frame_time, leg_length, height_fraction=HEIGHT_FRACTION, speed_fraction=SPEED_FRACTION):
    """(F,) bool: frames where a foot point (F, 3) (a heel or a toe) is down (``points_down``)."""
    return points_down(np.ascontiguousarray(point, np.float64)[:, None], [0], up, frame_time, leg_length, height_fraction,
                       speed_fraction)[0][0]


def points_down(positions, joints, up, frame_time, leg_length, height_fraction=HEIGHT_FRACTION, speed_fraction=SPEED_FRACTION):
    """``(down (P, F) bool, speed (P, F))`` of ``joints`` (P,) in ``positions`` (F, J, 3), each a
    foot point (a heel or a toe): where it is down, within ``height_fraction * leg_length`` of its
    floor (the 2nd percentile of its heights: one bad frame does not set it) and moving slower
    than ``speed_fraction * leg_length`` per second across the ground (its ``horizontal_speed``,
    units per second, the second array); each contact then grows by up to ``RELEASE_S`` while
    the point stays that low and slower than ``RELEASE`` times that speed (so a foot landing or
    lifting is held from a little before it slows down to a little after), and lifts shorter than
    ``MAX_GAP_S`` are closed (however short, a contact is kept: its hold is eased in and out)
    (``mocap.kernels.feet.points_down``)."""
    joints = np.asarray(joints, np.int64)
    down, speed = np.empty((joints.size, len(positions)), bool), np.empty((joints.size, len(positions)))
    kernel_points_down(down, speed, positions, joints, up.axis, float(up.sign), *ACROSS[up.axis], float(frame_time),
                       float(height_fraction * leg_length), float(speed_fraction * leg_length),
                       float(RELEASE * speed_fraction * leg_length), max(1, round(RELEASE_S / frame_time)),
                       max(1, round(MAX_GAP_S / frame_time)))
    return down, speed
