"""Foot contacts in a capture: when a foot is down (low and slow), and how much it skates.

Heights are along the up axis (BVH's +Y); thresholds scale with the leg, so the same defaults
work for clips in centimetres, inches or CMU's scaled units. Frame spans are half-open
``[start, stop)``.
"""

import numpy as np

UP = 1  # BVH is Y-up
HEIGHT_FRACTION = 0.05  # of the leg's length, above the foot's lowest height in the clip
SPEED_FRACTION = 0.2  # leg lengths per second, horizontally
MIN_CONTACT = 3  # frames: shorter contacts are noise
MAX_GAP = 2  # frames: shorter lifts inside a contact are noise


def horizontal(v):
    """(..., 2) the components of (..., 3) vectors across the up axis."""
    return np.delete(v, UP, axis=-1)


def spans(mask):
    """(K, 2) ``[start, stop)`` of the runs of True in a (F,) bool array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return edges.reshape(-1, 2)


def foot_contacts(foot, frame_time, leg_length, height_fraction=HEIGHT_FRACTION, speed_fraction=SPEED_FRACTION):
    """(F,) bool: frames where the foot joint is in contact with the ground.

    foot: (F, 3) world positions of the ankle. A frame is in contact when the ankle is within
    ``height_fraction * leg_length`` of its lowest height in the clip (2nd percentile, so one bad
    frame does not set the floor) and moves slower than ``speed_fraction * leg_length`` per second
    horizontally; lifts of at most ``MAX_GAP`` frames are closed and contacts shorter than
    ``MIN_CONTACT`` frames dropped.
    """
    n = len(foot)
    if n < 2:
        return np.zeros(n, bool)
    speed = np.linalg.norm(horizontal(np.gradient(foot, axis=0)), axis=1) / frame_time
    height = foot[:, UP]
    low = height <= np.percentile(height, 2) + height_fraction * leg_length
    down = low & (speed <= speed_fraction * leg_length)
    for a, b in spans(~down):  # close short lifts between two contacts
        if 0 < a and b < n and b - a <= MAX_GAP:
            down[a:b] = True
    for a, b in spans(down):
        if b - a < MIN_CONTACT:
            down[a:b] = False
    return down


def foot_skate(foot, contact):
    """Mean horizontal distance (length units per frame) the foot slides between consecutive
    frames that are both in contact; 0 when there are none. foot: (F, 3); contact: (F,) bool."""
    both = contact[1:] & contact[:-1]
    if not both.any():
        return 0.0
    step = np.linalg.norm(horizontal(np.diff(foot, axis=0)), axis=1)
    return float(step[both].mean())
