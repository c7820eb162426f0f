"""A clip's up axis, detected from the body (the head above the feet), so that Y-up and Z-up
files both work wherever heights matter: the edit, retargeting, the viewer and glTF; and the
body's height along it (``stature``), with the units it suggests."""

from typing import NamedTuple

import numpy as np

from mocap.arrays import median
from mocap.kernels import anatomy as kernels

AXES = "XYZ"
ACROSS = ([1, 2], [0, 2], [0, 1])  # the axes across each up axis
HEAD_RISE = 0.78  # of a body's height, roughly: its head joint's median rise over its ankles while it moves (the head joint
# sits below the crown, the ankles above the floor, knees bend); a guess at units, not a measurement of the body
STATURES = (("metres", 1.0), ("centimetres", 100.0), ("millimetres", 1000.0), ("inches", 1.0 / 0.0254))  # units of 1 m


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

    def turn_to(self, other):
        """(4,) the shortest turn ``(w, x, y, z)`` that points this axis along the ``Up``
        ``other``: none, a quarter turn about the third axis, or (opposite) a half turn about the
        last axis across both."""
        a, b = self.vector, other.vector
        if a @ b < 0.0:
            half = np.zeros(4)
            half[1 + ACROSS[self.axis][-1]] = 1.0
            return half
        q = np.concatenate([[1.0 + a @ b], np.cross(a, b)])
        return q / np.linalg.norm(q)

    def turn_to_y(self):
        """(4,) the quarter (or half) turn ``(w, x, y, z)`` that points this axis along +Y, as a
        viewer draws every clip upright."""
        return self.turn_to(Up(1, 1.0))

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
    ankles, by the median over frames (positions (F, J, 3)); in one pass (``kernels.anatomy.median_rise``)."""
    rise = np.empty(3)
    kernels.median_rise(rise, np.ascontiguousarray(positions, np.float64), body.joint("head"), body.joint("left_ankle"),
                        body.joint("right_ankle"))
    return _highest(rise)


def head_rise(body, positions):
    """(F, 3) the head's position from the ankles' midpoint at each frame (positions (F, J, 3))."""
    return positions[:, body.joint("head")] - (positions[:, body.joint("left_ankle")] + positions[:, body.joint("right_ankle")]) / 2


def up_of(rise):
    """The ``Up`` along which the median of ``rise`` (F, 3, from ``head_rise``) is largest."""
    return _highest(median(rise))


def _highest(rise):
    """The ``Up`` along which ``rise`` (3,) is largest."""
    axis = int(np.argmax(np.abs(rise)))
    return Up(axis, 1.0 if rise[axis] >= 0 else -1.0)


def stature(rises):
    """``{"height", "units"}`` of a humanoid clip from its head's rises over the ankles (F, 3,
    ``head_rise``): the body's height in the file's units (the median rise along the up axis over
    ``HEAD_RISE``), and the units it suggests for a body 1.2 to 2.2 m tall (None if none of
    ``STATURES``)."""
    height = float(np.abs(np.median(rises, axis=0)).max()) / HEAD_RISE
    units = next((name for name, per_metre in STATURES if 1.2 * per_metre <= height <= 2.2 * per_metre), None)
    return {"height": height, "units": units}
