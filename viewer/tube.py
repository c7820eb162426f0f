"""Closed tubes swept along a curve, the volumes a generated body is made of, and the smooth
hand-over from one straight segment of a chain to the next that shapes and skins them.

A ``Tube`` is sampled densely along its axis (arc length ``s``, M samples); its half-widths
reach 0 at both ends, where it closes in a pole. ``tube_mesh`` cuts it into ``rings`` rings of
``sides`` vertices, spaced evenly along its outline, and the two poles: ``2 * sides * rings``
triangles of one closed surface (every edge shared by two triangles), wound counter-clockwise
seen from outside.
"""

from typing import NamedTuple

import numpy as np
from scipy.interpolate import PchipInterpolator

from mocap.arrays import unit

SAMPLES = 2048  # along a tube's axis


class Tube(NamedTuple):
    """s (M,) increasing; centre (M, 3); u, v (M, 3) unit cross-section axes with ``u x v``
    along increasing s; a, b (M,) half-widths along u and v (0 at both ends); power: the
    cross-section's superellipse exponent (2 an ellipse, larger boxier)."""

    s: np.ndarray
    centre: np.ndarray
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    b: np.ndarray
    power: float = 2.0

    @property
    def outline(self):
        """(M,) arc length along the outline (s against the mean half-width) from the first pole."""
        r = (self.a + self.b) / 2
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.s), np.diff(r)))])

    @property
    def area(self):
        """Its surface's area, about (the superellipse's perimeter taken as an ellipse's)."""
        r = (self.a + self.b) / 2
        return float(np.sum(np.pi * (r[1:] + r[:-1]) * np.diff(self.outline)))


def tube_mesh(tube, sides, rings):
    """``(positions (V, 3), indices (2 sides rings, 3), where (V, 3))`` of ``tube`` as ``rings``
    rings of ``sides`` vertices and two poles (the last two vertices); ``where``: each vertex's
    ``s`` and its coordinates ``x``, ``y`` along u and v from the centre, in length units."""
    outline = tube.outline
    at = np.interp(outline[-1] * np.arange(1, rings + 1) / (rings + 1), outline, tube.s)
    pick = lambda f: np.stack([np.interp(at, tube.s, c) for c in f.T], axis=1) if f.ndim == 2 else np.interp(at, tube.s, f)  # noqa: E731
    centre, u, v, a, b = (pick(f) for f in (tube.centre, tube.u, tube.v, tube.a, tube.b))
    phi = 2 * np.pi * np.arange(sides) / sides
    e = 2.0 / tube.power
    cx, cy = np.sign(np.cos(phi)) * np.abs(np.cos(phi)) ** e, np.sign(np.sin(phi)) * np.abs(np.sin(phi)) ** e
    x, y = a[:, None] * cx, b[:, None] * cy  # (rings, sides)
    ring = centre[:, None] + x[..., None] * u[:, None] + y[..., None] * v[:, None]
    positions = np.concatenate([ring.reshape(-1, 3), tube.centre[[0, -1]]])
    where = np.concatenate([np.stack([np.repeat(at, sides), x.ravel(), y.ravel()], axis=1), [[tube.s[0], 0, 0], [tube.s[-1], 0, 0]]])
    k, i = np.meshgrid(np.arange(rings - 1), np.arange(sides), indexing="ij")
    here, next_side = k * sides + i, k * sides + (i + 1) % sides
    bands = np.concatenate([np.stack([here, next_side, here + sides], -1).reshape(-1, 3),
                            np.stack([next_side, next_side + sides, here + sides], -1).reshape(-1, 3)])
    i = np.arange(sides)
    first, last = rings * sides, rings * sides + 1
    top = (rings - 1) * sides
    caps = np.concatenate([np.stack([np.full(sides, first), (i + 1) % sides, i], 1),
                           np.stack([np.full(sides, last), top + i, top + (i + 1) % sides], 1)])
    return positions, np.concatenate([bands, caps]).astype(np.uint32), where


def segment_weights(s, knots, half):
    """(N, K - 1) how much each straight segment of a chain owns the points at arc lengths ``s``
    (N,): a partition of unity, segment k alone inside ``[knots[k], knots[k + 1]]`` (K,) but for
    a smooth hand-over (smoothstep) at each inner knot k, reaching ``half[k - 1]`` (K - 2,) to
    either side but no farther than half of the segment on that side (so at most two segments
    share a point); the end segments own what lies beyond the ends."""
    lengths = np.diff(knots)
    half = np.asarray(half, float)
    below, above = np.minimum(half, 0.5 * lengths[:-1]), np.minimum(half, 0.5 * lengths[1:])
    t = np.clip((np.asarray(s)[:, None] - knots[1:-1] + below) / np.maximum(below + above, 1e-12), 0.0, 1.0)
    rise = t * t * (3 - 2 * t)  # (N, K - 2): 1 past inner knot k
    ones, zeros = np.ones((len(rise), 1)), np.zeros((len(rise), 1))
    return np.hstack([ones, rise]) - np.hstack([rise, zeros])


class Chain(NamedTuple):
    """A chain of straight segments: points (K, 3), knots (K,) their arc lengths, and half (K - 2,)
    the half-widths of the hand-overs at the inner points (``segment_weights``)."""

    points: np.ndarray
    knots: np.ndarray
    half: np.ndarray

    @classmethod
    def through(cls, points, half):
        points = np.asarray(points, float)
        return cls(points, np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]),
                   np.broadcast_to(np.asarray(half, float), (len(points) - 2,)))

    def weights(self, s):
        return segment_weights(s, self.knots, self.half)

    def at(self, s, across):
        """(centre (N, 3), tangent (N, 3), u (N, 3)) at arc lengths s (N,): on the segments
        (extended past the ends), the tangent turning smoothly from one segment's direction to
        the next's, and u square to it: ``across`` (3,) on the first segment, carried along the
        chain by the least turn from each segment to the next (it never lies along the axis)."""
        d = np.diff(self.points, axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        if np.linalg.norm(np.cross(across, d[0])) < 1e-6 * np.linalg.norm(across):
            across = np.eye(3)[np.argmin(np.abs(d[0]))]
        u = [across - (across @ d[0]) * d[0]]
        for a, b in zip(d[:-1], d[1:]):
            u.append(_turned(u[-1], a, b))
        k = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, len(d) - 1)
        centre = self.points[k] + (s - self.knots[k])[:, None] * d[k]
        w = self.weights(s)
        tangent = unit(w @ d)
        u = w @ np.array(u)
        return centre, tangent, unit(u - (u * tangent).sum(1, keepdims=True) * tangent)

    def project(self, point):
        """The arc length of the point of the chain (its segments, the first and last extended)
        nearest ``point`` (3,)."""
        a, d = self.points[:-1], np.diff(self.points, axis=0)
        length = np.linalg.norm(d, axis=1)
        t = ((point - a) * d).sum(1) / length ** 2
        t[1:] = np.maximum(t[1:], 0.0)
        t[:-1] = np.minimum(t[:-1], 1.0)
        k = int(np.argmin(np.linalg.norm(a + t[:, None] * d - point, axis=1)))
        return float(self.knots[k] + t[k] * length[k])


def profile(s, at, values, low, high, rounded=2):
    """(N, C) a tube's shape along s (N,): ``values`` (L, C) at the arc lengths ``at`` (L,)
    interpolated smoothly (monotone cubic, constant past the ends), the first ``rounded``
    columns (the half-widths) rounded off over ``low`` before the first and ``high`` after the
    last (as an ellipse's quarter: 0 at ``at[0] - low`` and ``at[-1] + high``)."""
    inside = np.clip(s, at[0], at[-1])
    shape = PchipInterpolator(at, values, axis=0)(inside) if len(at) > 1 else np.tile(values, (len(s), 1))
    over = np.maximum((at[0] - s) / low, 0.0) + np.maximum((s - at[-1]) / high, 0.0)
    shape[:, :rounded] *= np.sqrt(np.clip(1 - over ** 2, 0.0, 1.0))[:, None]
    return shape


def along(chain, at, values, low, high, across, power=2.0, shift=None):
    """A ``Tube`` around ``chain`` from ``at[0] - low`` to ``at[-1] + high``: half-widths along u
    and v, ``values[:, :2]`` (L, 2 or 3), at the arc lengths ``at`` (L,) (``profile``); u from
    ``across`` (3,) (``Chain.at``); with ``shift`` (3,) the centre moved by ``values[:, 2]``
    along it (a foot's axis above its flat sole)."""
    s = np.linspace(at[0] - low, at[-1] + high, SAMPLES)
    centre, t, u = chain.at(s, np.asarray(across, float))
    shape = profile(s, np.asarray(at, float), np.asarray(values, float), low, high)
    if shift is not None:
        centre = centre + shape[:, 2:3] * np.asarray(shift, float)
    return Tube(s, centre, u, np.cross(t, u), shape[:, 0], shape[:, 1], power)


def _turned(u, a, b):
    """u (3,) turned by the least rotation taking the unit direction a to b."""
    axis, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(axis) < 1e-12:
        return u if c > 0 else -u
    k = axis / np.linalg.norm(axis)
    return u * c + np.cross(k, u) * np.linalg.norm(axis) + k * (k @ u) * (1 - c)
