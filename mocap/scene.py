"""Scene objects the edits know about: axis-aligned boxes (a table, a wall) as obstacles.

Units are the clip's; the up axis is +Y (as in BVH). A box is given by its two opposite corners.
"""

from dataclasses import dataclass

import numpy as np

SAMPLES = 9  # points per bone when measuring how deep it goes into a box


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[lo, hi]`` (each (3,)), named so scripts can refer to it."""

    name: str
    lo: tuple
    hi: tuple

    def __post_init__(self):
        lo, hi = np.asarray(self.lo, np.float64), np.asarray(self.hi, np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ValueError(f"box {self.name!r}: corners must be three finite numbers each")
        if not (lo < hi).all():
            raise ValueError(f"box {self.name!r}: expected min < max on every axis, found min {lo.tolist()} max {hi.tolist()}")

    @property
    def top(self):
        return float(self.hi[1])

    def point(self, where="top"):
        """(3,) a named point of the box: ``top`` (the middle of its top face) or ``center``."""
        lo, hi = np.asarray(self.lo, np.float64), np.asarray(self.hi, np.float64)
        if where not in ("top", "center"):
            raise ValueError(f"box {self.name!r}: expected a point 'top' or 'center', found {where!r}")
        middle = 0.5 * (lo + hi)
        if where == "top":
            middle[1] = hi[1]
        return middle

    def depth(self, points):
        """(...,) how deep points (..., 3) are inside the box: the distance to its nearest face, 0 outside."""
        p = np.asarray(points, np.float64)
        inside = np.minimum(p - np.asarray(self.lo), np.asarray(self.hi) - p).min(-1)
        return np.maximum(inside, 0.0)

    def segment_depth(self, a, b):
        """(...,) the deepest a segment from ``a`` to ``b`` (..., 3) goes into the box (sampled)."""
        t = np.linspace(0.0, 1.0, SAMPLES)[:, None]
        points = a[..., None, :] + t * (b - a)[..., None, :]
        return self.depth(points).max(-1)

    def entry(self, a, b):
        """(...,) where along segments ``a`` to ``b`` (..., 3) they enter the box, in [0, 1]; NaN
        where they miss it (slab test)."""
        a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
        d = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (np.asarray(self.lo) - a) / d, (np.asarray(self.hi) - a) / d
        flat = d == 0  # parallel to a slab: inside it or never
        inside = (a >= np.asarray(self.lo)) & (a <= np.asarray(self.hi))
        t1 = np.where(flat, np.where(inside, -np.inf, np.inf), t1)
        t2 = np.where(flat, np.where(inside, np.inf, -np.inf), t2)
        near, far = np.minimum(t1, t2).max(-1), np.maximum(t1, t2).min(-1)
        hit = (near <= far) & (far >= 0.0) & (near <= 1.0)
        return np.where(hit, np.clip(near, 0.0, 1.0), np.nan)
