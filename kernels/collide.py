"""Distances between limb segments, and how deep a limb goes into an axis-aligned box, frame by
frame (``mocap.edit.collide`` says what they are used for). Serial: a few pairs per frame cost
less than a parallel launch on the clips edits see most."""

import math

import numpy as np

from .jit import exact_kernel, kernel


@kernel
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@kernel
def _clamp01(x):
    return min(max(x, 0.0), 1.0)


@kernel
def _gap(a, b, c, d):
    """The closest distance between the segments ``a``-``b`` and ``c``-``d`` (3,) (a segment may be
    a point): the closest points of the two lines, clamped to the segments."""
    ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    vx, vy, vz = d[0] - c[0], d[1] - c[1], d[2] - c[2]
    wx, wy, wz = a[0] - c[0], a[1] - c[1], a[2] - c[2]
    uu, vv, uv = _dot(ux, uy, uz, ux, uy, uz), _dot(vx, vy, vz, vx, vy, vz), _dot(ux, uy, uz, vx, vy, vz)
    uw, vw = _dot(ux, uy, uz, wx, wy, wz), _dot(vx, vy, vz, wx, wy, wz)
    s, t = 0.0, 0.0
    if uu <= 1e-300:  # the first is a point
        t = _clamp01(vw / vv) if vv > 1e-300 else 0.0
    elif vv <= 1e-300:  # the second is a point
        s = _clamp01(-uw / uu)
    else:
        den = uu * vv - uv * uv  # 0 for parallel lines: any s, 0 taken
        s = _clamp01((uv * vw - vv * uw) / den) if den > 1e-12 * uu * vv else 0.0
        t = (uv * s + vw) / vv
        if t < 0.0:  # the closest point of c-d is an end: the closest of a-b to it
            t = 0.0
            s = _clamp01(-uw / uu)
        elif t > 1.0:
            t = 1.0
            s = _clamp01((uv - uw) / uu)
    ex, ey, ez = wx + s * ux - t * vx, wy + s * uy - t * vy, wz + s * uz - t * vz
    return _dot(ex, ey, ez, ex, ey, ez) ** 0.5


@kernel
def segment_gaps(out, first, second, pairs):
    """out: (N, P) the closest distances between pairs of segments, each between two joints of
    ``first`` (N, A, 3) and two of ``second`` (N, B, 3): pairs (P, 4) columns, segment
    ``first[pairs[k, 0]]``-``first[pairs[k, 1]]`` against ``second[pairs[k, 2]]``-``second[pairs[k, 3]]``
    (a column twice: a point)."""
    for n in range(out.shape[0]):
        for k in range(pairs.shape[0]):
            out[n, k] = _gap(first[n, pairs[k, 0]], first[n, pairs[k, 1]], second[n, pairs[k, 2]], second[n, pairs[k, 3]])


@kernel
def _inside(p, d, t, lo, hi):
    """How deep the point ``p + t d`` (3,) is in the box: the distance to its nearest face (< 0 outside)."""
    best = 1e300
    for k in range(3):
        x = p[k] + t * d[k]
        best = min(best, x - lo[k], hi[k] - x)
    return best


@kernel
def chain_box(depth, need, points, lo, hi):
    """How far a polyline (a limb's joints, ``points`` (N, K, 3)) is inside the box ``[lo, hi]``.

    depth: (N,) out: the deepest any of its points goes (the distance to the box's nearest face,
    0 outside). need: (N, 6) out: how far the segments in the box must move along -x, +x, -y, +y,
    -z, +z to leave it (each segment's part within the other two axes' slabs taken past the face;
    0 where no segment is in it; segments outside may be moved into it). Each segment is clipped
    to the box (slabs); the depth along it is the largest of the smallest of six linear
    distances, found exactly among the clipped ends and the lines' crossings.
    """
    for n in range(points.shape[0]):
        depth[n] = 0.0
        for k in range(6):
            need[n, k] = 0.0
        for i in range(points.shape[1] - 1):
            p, q = points[n, i], points[n, i + 1]
            d = (q[0] - p[0], q[1] - p[1], q[2] - p[2])
            t0, t1 = 0.0, 1.0
            for k in range(3):
                if abs(d[k]) < 1e-300:
                    if p[k] <= lo[k] or p[k] >= hi[k]:
                        t0, t1 = 1.0, 0.0
                    continue
                ta, tb = (lo[k] - p[k]) / d[k], (hi[k] - p[k]) / d[k]
                t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
            if t0 >= t1:
                continue
            for k in range(3):  # moved along axis k, the part within the other two slabs must clear it
                s0, s1 = 0.0, 1.0
                for m in range(3):
                    if m != k and abs(d[m]) >= 1e-300:
                        ta, tb = (lo[m] - p[m]) / d[m], (hi[m] - p[m]) / d[m]
                        s0, s1 = max(s0, min(ta, tb)), min(s1, max(ta, tb))
                x0, x1 = p[k] + s0 * d[k], p[k] + s1 * d[k]
                need[n, 2 * k] = max(need[n, 2 * k], max(x0, x1) - lo[k])
                need[n, 2 * k + 1] = max(need[n, 2 * k + 1], hi[k] - min(x0, x1))
            best = max(_inside(p, d, t0, lo, hi), _inside(p, d, t1, lo, hi))
            for a in range(6):  # the distances to the faces: offset + slope * t
                sa = d[a // 2] if a % 2 == 0 else -d[a // 2]
                oa = p[a // 2] - lo[a // 2] if a % 2 == 0 else hi[a // 2] - p[a // 2]
                for b in range(a + 1, 6):
                    sb = d[b // 2] if b % 2 == 0 else -d[b // 2]
                    ob = p[b // 2] - lo[b // 2] if b % 2 == 0 else hi[b // 2] - p[b // 2]
                    if abs(sa - sb) > 1e-300:
                        t = (ob - oa) / (sa - sb)
                        if t0 < t < t1:
                            best = max(best, _inside(p, d, t, lo, hi))
            depth[n] = max(depth[n], best)


@exact_kernel
def _hand_gap(p, points, pelvis, left, right):
    """How near the nearest of a hand's ``points`` (P,) rows of ``p`` (J, 3) comes to the torso's
    line (``pelvis`` to the middle of the ``left`` and ``right`` shoulders). IEEE-exact: numpy's
    sums (``einsum`` adds a 3-vector's first and last products, then the middle one; ``norm`` in
    order)."""
    a0, a1, a2 = p[pelvis, 0], p[pelvis, 1], p[pelvis, 2]
    x0 = 0.5 * (p[left, 0] + p[right, 0]) - a0
    x1 = 0.5 * (p[left, 1] + p[right, 1]) - a1
    x2 = 0.5 * (p[left, 2] + p[right, 2]) - a2
    den = max((x0 * x0 + x2 * x2) + x1 * x1, 1e-300)
    best = math.inf
    for k in range(points.shape[0]):
        q = p[points[k]]
        t = min(max((((q[0] - a0) * x0 + (q[2] - a2) * x2) + (q[1] - a1) * x1) / den, 0.0), 1.0)
        o0, o1, o2 = q[0] - (a0 + t * x0), q[1] - (a1 + t * x1), q[2] - (a2 + t * x2)
        best = min(best, math.sqrt((o0 * o0 + o1 * o1) + o2 * o2))
    return best


@exact_kernel
def arms_inside(inside, positions, source, frames, points, ends, arms, own, pelvis, left, right, radius, same):
    """inside (H, N) bool out: where each of H hands' arms is inside the torso at ``frames`` (N,) of
    ``positions`` (F, J, 3) (``mocap.edit.collide.clear_arms``): its forearm (``arms`` (H, 3):
    shoulder, elbow, wrist) nearer the torso's line than ``radius`` or its capture's clearance
    ``own`` (H, F) less ``same``, whichever is less (``segment_gaps``' numbers), or the nearest of
    its hand's points (``points[ends[h]:ends[h + 1]]``) nearer than ``radius`` or than in the
    ``source`` (F, J, 3) less ``same`` (``_hand_gap``)."""
    mid = np.empty(3)
    for h in range(arms.shape[0]):
        hand = points[ends[h]:ends[h + 1]]
        for n in range(frames.shape[0]):
            f = frames[n]
            p = positions[f]
            near = _hand_gap(p, hand, pelvis, left, right) < min(radius, _hand_gap(source[f], hand, pelvis, left, right) - same)
            for c in range(3):
                mid[c] = 0.5 * (p[left, c] + p[right, c])
            gap = _gap(p[arms[h, 1]], p[arms[h, 2]], p[pelvis], mid)
            inside[h, n] = gap < min(radius, own[h, f] - same) or near
