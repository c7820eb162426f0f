"""FABRIK on single chains with joint limits (paper section 4.3; thesis Algs. 4.2-4.4).

Bone k runs from ``p[k]`` to ``p[k+1]``; joint k limits it relative to bone k-1 (joint 0 relative
to a fixed frame). The solver carries a *frame* per bone (three orthonormal axes, z along the
bone), not only points, because a limit is a statement about orientations:

- the *limit frame* of joint k is the frame of bone k-1 times a fixed offset (joint 0: a fixed
  world frame). Its z is the neutral direction. The bones start from their own frames, so the
  start pose need not be the limits' centre (``mocap.chains`` makes it so by default; anatomical
  limits on a capture do not);
- the *swing* limit bounds the bone's direction in that frame: ``CONE``, an irregular cone of four
  angles ``(+x, +y, -x, -y)`` from z: the tilt ``phi (cos a, sin a)`` (angle ``phi`` from z towards
  azimuth ``a``) must lie inside the ellipse of the quadrant's two angles. Tilt space is the
  swing's exponential map, so equal angles give a circle, unequal ones an ellipse, and angles past
  90 degrees (up to 180) need no special case; a bone outside moves to the nearest point of the
  quadrant's ellipse (Newton on Eberly's point-ellipse equation); zero angles pin it. ``HINGE``:
  the bone stays in the frame's y-z plane at an angle ``alpha`` about x from z in ``[min, max]``;
  ``FREE``: no swing limit;
- the *twist* limit bounds the bone frame's turn about the bone against the limit frame swung onto
  the bone (its "untwisted" frame): ``[twist_min, twist_max]``; a hinge has none.

The *limited backward pass* (the projection, in ``solve_span_limited``, base outward) enforces
all of it: at each joint, if the joint is a hinge, first turn the *parent* bone about itself,
within the parent's twist limit, so the hinge plane contains the wanted direction (an elbow
reaches sideways by a shoulder twist, as real arms do); then clamp the swing, place the point at
bone length, and carry the bone's frame onto the new direction, clamping its twist. Whatever
points it is given, its output satisfies every limit and bone length.

What proposes the points it projects: the first iteration is FABRIK's forward pass (end effector
on the target, each cone anticipated: bone i kept within the mirrored cone of joint i+1). Plain
alternating passes then stall: a joint on its limit slides along the limit's edge by a fraction
of the residual per iteration, and the two passes can hold each other in a pose off the target
(CHANGELOG.md has the measurements). So every later iteration proposes a
Levenberg-Marquardt step instead: small turns ``w_k = r_k x y`` at every joint, ``r_k`` from joint
k to the end effector, ``y = (J J^T + lambda^2 I)^-1 e`` for the end effector's error ``e`` (the
Jacobian of the end effector in the joints' turns is ``-[r_k]x``, so ``J J^T`` is a sum of 3x3
terms; a hinge turns about its axis ``a`` only: ``g = a x r_k``, ``w_k = a (g . y)``), each bone
turned by the sum of the turns above it. A step is kept only if its projection
is closer to the target; lambda shrinks after a kept step and grows after a refused one.

A joint the last projection held at a limit (on its cone, at a hinge end, or its twist at an end
when a hinge child turned it) does not turn out through that limit in the next step: the step is
solved with that turn axis taken out (``J J^T`` less ``g g^T``, ``g = a x r_k``), so the linear
model sees what the projection will do, and the limit is let go where the step would turn back in
from it (``a . (r_k x y) < 0``; solved again without it). Projected steps alone slid along a limit
by half the residual per iteration (``tests/test_fabrik_limits.py`` and the bench's
``test_arm_fabrik_mocap`` measure what it reaches now).

Sound because every pose the solver holds came out of the projection (limits and lengths exact)
and the residual never grows. The solve ends at the tolerance; at ``max_iterations``; when a kept
step gains less than ``min_change``; when lambda^2 passes ``_STALL`` reach^2, where even a short
step down the gradient no longer helps (a local minimum of the distance under the limits: where
targets the limits cannot reach end); or when two kept steps in a row each keep more than 0.8 of
the residual and, at that rate, would not reach the tolerance in the iterations left (a target out
of reach would otherwise creep towards its nearest pose for all its iterations).

The start pose is projected only if it may be the answer (within the tolerance, or the first
proposal's projection no closer than the start as given); otherwise the first pose held is that
projection. Along a path of targets each step starts from the last step's pose and proposes a
damped step first (the forward pass is for cold starts), which takes fewer iterations a step
than a cold start. Twists
are carried as (cos, sin) and ranges compared by their ends' directions, so that no iteration
needs an atan2 but a cone's.

Twist about a bone does not move points, so a solution is the points and, per bone, its twist
relative to the plain swing from its start frame; ``kernels.pose`` turns both into rotations.
"""

import math
from collections import namedtuple

import numpy as np

from . import prepare
from .fabrik import _copy, _distance, _on_line, _place, _unbend_singular, longest
from .jit import kernel, prange

FREE = 0
CONE = 1
HINGE = 2
# bounds columns: swing (4: cone angles, or hinge min, max), then twist min, max
TWIST_MIN = 4
TWIST_MAX = 5
# Levenberg-Marquardt damping, in units of reach^2: the first, the factors after a kept and a
# refused step, the largest tried; and how many too-slow kept steps in a row end a solve.
_LAMBDA2 = 1e-4
_SHRINK = 0.5
_GROW = 30.0
_STALL = 1.0
_SLOW = 2

Limits = namedtuple("Limits", "kinds bounds inner arcs")
Limits.__doc__ = """A chain's limits: kinds (n - 1,) int, bounds (n - 1, 6) radians, inner (n - 1,) the cosine
of each cone's smallest angle (directions closer to the neutral one are inside; 2 for others),
arcs (n - 1, 8) a hinge's range, then the twist's, as their ends' directions (cos min, sin min,
cos max, sin max; a range's ends are compared with directions this way, without an atan2)."""

Work = namedtuple("Work", "points lengths starts limit_frames bone untwisted twist stops saved saved_bone saved_twist "
                         "saved_stops mats")
Work.__doc__ = """One thread's scratch for chains of n points: the chain being solved (points (n, 3), lengths
(n - 1,), starts, limit_frames (n - 1, 3, 3): see ``solve_span_limited``); bone, untwisted,
saved_bone (n - 1, 3, 3); twist, saved_twist (n - 1, 2) the bones' twists as (cos, sin); stops,
saved_stops (n - 1, 2, 3) each joint's turn axes that the last projection held at a limit,
outward (zero: none): its swing's, and its twist's where a hinge child turned it to an end;
saved (n, 3); mats (2, 3, 3).

The helpers below take a frame as an array of frames and an index (``bone, k``), never as a view:
a view handed to a call costs reference counting, which in this inner loop cost more than the
arithmetic."""


def limits_of(kinds, bounds):
    """``Limits`` from kinds (n - 1,) and bounds (n - 1, 6)."""
    inner = np.where(kinds == CONE, np.cos(bounds[:, :4].min(axis=1)), 2.0)
    ends = bounds[:, [0, 1, TWIST_MIN, TWIST_MAX]]
    arcs = np.stack([np.cos(ends), np.sin(ends)], axis=2).reshape(-1, 8)
    arcs[kinds != HINGE, :4] = 0.0
    return Limits(np.ascontiguousarray(kinds, np.int64), np.ascontiguousarray(bounds, np.float64), inner, arcs)


@kernel
def _work(n):
    return Work(np.empty((n, 3)), np.empty(n - 1), np.empty((n - 1, 3, 3)), np.empty((n - 1, 3, 3)),
                np.empty((n - 1, 3, 3)), np.empty((n - 1, 3, 3)), np.empty((n - 1, 2)), np.zeros((n - 1, 2, 3)),
                np.empty((n, 3)), np.empty((n - 1, 3, 3)), np.empty((n - 1, 2)), np.zeros((n - 1, 2, 3)), np.empty((2, 3, 3)))


@kernel
def _ellipse_nearest(u, v, a, b):
    """Nearest point of the ellipse ``(x/a)^2 + (y/b)^2 = 1`` to ``(u, v)``, both >= 0, outside.

    Halley's method on the Lagrange parameter (Eberly's formulation); degenerate axes (0) clamp
    to the segment.
    """
    if a <= 1e-12:
        return 0.0, min(v, b)
    if b <= 1e-12:
        return min(u, a), 0.0
    # The nearest point is (a^2 u / (t + a^2), b^2 v / (t + b^2)) for the root t >= 0 of
    # F(t) = (a u / (t + a^2))^2 + (b v / (t + b^2))^2 - 1, convex and decreasing there with
    # F(0) > 0 outside the ellipse. Each term is at most 1 at the root, so t >= a u - a^2 and
    # t >= b v - b^2: start there. Halley's step (F'' > 0, so from the left it is Newton's
    # lengthened, here at most twice; from the right, shortened) halves Newton's iterations
    # (measured when it replaced Newton, on random points outside cones of 20 to 170 degrees: 2.6
    # against 4.4); the bound keeps an overshoot off the poles.
    t = low = max(a * u - a * a, b * v - b * b, 0.0)
    p = q = 0.0
    for _ in range(40):
        ta, tb = t + a * a, t + b * b
        d = 1.0 / (ta * tb)
        p, q = tb * d, ta * d  # 1 / (t + a^2), 1 / (t + b^2)
        xx, yy = (a * u * p) ** 2, (b * v * q) ** 2
        f = xx + yy - 1.0
        if abs(f) <= 1e-15:
            break
        f1 = -2.0 * (xx * p + yy * q)
        f2 = 6.0 * (xx * p * p + yy * q * q)
        t = max(t - 2.0 * f * f1 / max(2.0 * f1 * f1 - f * f2, f1 * f1), low)
    return a * a * u * p, b * b * v * q


@kernel
def _cone_direction(lx, ly, lz, b0, b1, b2, b3, inner):
    """The direction within the cone of angles ``b0..b3`` nearest to unit ``l`` (in the limit
    frame); inner: see ``Limits``."""
    s2 = lx * lx + ly * ly
    # Inside the smallest angle m: for m <= 90 degrees tested on the sideways part (sin^2 m), which
    # rounding cannot hide: near z, l's z differs from 1 by less than l's own rounding.
    if lz >= inner and (inner < 0.0 or s2 <= (1.0 - inner * inner) * (s2 + lz * lz)):
        return lx, ly, lz
    s = math.sqrt(s2)
    phi = math.atan2(s, lz)
    tx, ty = (phi * lx / s, phi * ly / s) if s > 1e-15 else (math.pi, 0.0)  # straight back: towards +x
    a = b0 if tx >= 0.0 else b2
    b = b1 if ty >= 0.0 else b3
    inside = (tx * tx / (a * a) if a > 0.0 else (0.0 if tx == 0.0 else 2.0)) + \
             (ty * ty / (b * b) if b > 0.0 else (0.0 if ty == 0.0 else 2.0))
    if inside <= 1.0:
        return lx, ly, lz
    nx, ny = _ellipse_nearest(abs(tx), abs(ty), a, b)
    nx, ny = math.copysign(nx, tx), math.copysign(ny, ty)
    phi = math.sqrt(nx * nx + ny * ny)
    if phi < 1e-15:
        return 0.0, 0.0, 1.0
    s = math.sin(phi) / phi
    return nx * s, ny * s, math.cos(phi)


@kernel
def _in_arc(c, s, lo, hi, clo, slo, chi, shi):
    """Whether the angle of the direction ``(c, s)`` (any length) lies in ``[lo, hi]``, from the
    ends' directions: on the inner side of both ends (of either, for a range wider than pi)."""
    after_lo = clo * s - slo * c >= 0.0
    before_hi = c * shi - s * chi >= 0.0
    return (after_lo or before_hi) if hi - lo > math.pi else (after_lo and before_hi)


@kernel
def _hinge_direction(ly, lz, lo, hi, clo, slo, chi, shi):
    """The direction in the hinge's plane (the limit frame's y-z), at an angle about x from z
    within ``[lo, hi]`` (ends' directions ``clo..shi``), nearest to ``l``; and the end it was held
    at (1 max, -1 min, 0 none)."""
    r = math.sqrt(ly * ly + lz * lz)
    if r < 1e-12:  # along the axis: take the nearer end
        alpha = lo if abs(lo) < abs(hi) else hi
        return 0.0, -math.sin(alpha), math.cos(alpha), 0.0
    if _in_arc(lz, -ly, lo, hi, clo, slo, chi, shi):
        return 0.0, ly / r, lz / r, 0.0
    if lz * chi - ly * shi > lz * clo - ly * slo:  # the nearer end
        return 0.0, -shi, chi, 1.0
    return 0.0, -slo, clo, -1.0


@kernel
def _to_frame(frames, f, vx, vy, vz):
    """World direction ``v`` in frame ``frames[f]`` (axes as columns): ``F.T @ v``."""
    return (vx * frames[f, 0, 0] + vy * frames[f, 1, 0] + vz * frames[f, 2, 0],
            vx * frames[f, 0, 1] + vy * frames[f, 1, 1] + vz * frames[f, 2, 1],
            vx * frames[f, 0, 2] + vy * frames[f, 1, 2] + vz * frames[f, 2, 2])


@kernel
def _from_frame(frames, f, lx, ly, lz):
    """``F @ l``: a direction in frame ``frames[f]`` back in the world."""
    return (lx * frames[f, 0, 0] + ly * frames[f, 0, 1] + lz * frames[f, 0, 2],
            lx * frames[f, 1, 0] + ly * frames[f, 1, 1] + lz * frames[f, 1, 2],
            lx * frames[f, 2, 0] + ly * frames[f, 2, 1] + lz * frames[f, 2, 2])


@kernel
def _matmul(out, o, a, i, b, j):
    """out[o] = a[i] @ b[j] (out[o] must not be a[i] or b[j])."""
    for r in range(3):
        for c in range(3):
            out[o, r, c] = a[i, r, 0] * b[j, 0, c] + a[i, r, 1] * b[j, 1, c] + a[i, r, 2] * b[j, 2, c]


@kernel
def _frame_about(frames, k, points, hx, hy, hz):
    """frames[k] = the orthonormal frame whose z is bone k of ``points`` (n, 3) and whose x is the
    helper ``h`` less its part along z (h not along the bone); y = z x x."""
    zx, zy, zz = points[k + 1, 0] - points[k, 0], points[k + 1, 1] - points[k, 1], points[k + 1, 2] - points[k, 2]
    r = math.sqrt(zx * zx + zy * zy + zz * zz)
    zx, zy, zz = zx / r, zy / r, zz / r
    d = hx * zx + hy * zy + hz * zz
    xx, xy, xz = hx - d * zx, hy - d * zy, hz - d * zz
    r = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / r, xy / r, xz / r
    frames[k, 0, 0], frames[k, 1, 0], frames[k, 2, 0] = xx, xy, xz
    frames[k, 0, 1], frames[k, 1, 1], frames[k, 2, 1] = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    frames[k, 0, 2], frames[k, 1, 2], frames[k, 2, 2] = zx, zy, zz


@kernel
def _copy_frame(out, o, src, s):
    for r in range(3):
        out[o, r, 0], out[o, r, 1], out[o, r, 2] = src[s, r, 0], src[s, r, 1], src[s, r, 2]


@kernel
def _swung(out, o, src, s, vx, vy, vz):
    """out[o] = frame src[s] turned by the shortest arc from its z axis onto unit direction ``v``
    (out[o] may be src[s]): ``x + c x x + c x (c x x) / (1 + d)`` with ``c = z x v``, ``d = z . v``;
    opposite directions turn half about the frame's x."""
    ax, ay, az = src[s, 0, 2], src[s, 1, 2], src[s, 2, 2]
    d = ax * vx + ay * vy + az * vz
    if d < -1.0 + 1e-12:
        for r in range(3):
            out[o, r, 0], out[o, r, 1], out[o, r, 2] = src[s, r, 0], -src[s, r, 1], -src[s, r, 2]
        return
    cx, cy, cz = ay * vz - az * vy, az * vx - ax * vz, ax * vy - ay * vx
    k = 1.0 / (1.0 + d)
    for col in range(3):
        x, y, z = src[s, 0, col], src[s, 1, col], src[s, 2, col]
        px, py, pz = cy * z - cz * y, cz * x - cx * z, cx * y - cy * x
        out[o, 0, col] = x + px + k * (cy * pz - cz * py)
        out[o, 1, col] = y + py + k * (cz * px - cx * pz)
        out[o, 2, col] = z + pz + k * (cx * py - cy * px)


@kernel
def _twisted(out, o, src, s, c, sn):
    """out[o] = src[s] @ Rz: the frame turned about its own z axis by the angle of cosine ``c`` and
    sine ``sn`` (out[o] may be src[s])."""
    for r in range(3):
        x, y = src[s, r, 0], src[s, r, 1]
        out[o, r, 0] = x * c + y * sn
        out[o, r, 1] = -x * sn + y * c
        out[o, r, 2] = src[s, r, 2]


@kernel
def _twist_between(a, i, b, j):
    """The turn about their shared z axis from frame a[i] to frame b[j], as (cos, sin)."""
    return (a[i, 0, 0] * b[j, 0, 0] + a[i, 1, 0] * b[j, 1, 0] + a[i, 2, 0] * b[j, 2, 0],
            a[i, 0, 1] * b[j, 0, 0] + a[i, 1, 1] * b[j, 1, 0] + a[i, 2, 1] * b[j, 2, 0])


@kernel
def _stop(stops, k, slot, ax, ay, az):
    """stops[k, slot] = unit ``a`` (zero if ``a`` is)."""
    r = math.sqrt(ax * ax + ay * ay + az * az)
    r = 1.0 / r if r > 1e-12 else 0.0
    stops[k, slot, 0], stops[k, slot, 1], stops[k, slot, 2] = ax * r, ay * r, az * r


@kernel
def _held(stops, k, slot):
    return stops[k, slot, 0] != 0.0 or stops[k, slot, 1] != 0.0 or stops[k, slot, 2] != 0.0


@kernel
def _free_twist(lo, hi):
    """Whether the twist range ``[lo, hi]`` (within ``[-pi, pi]``) is the whole turn."""
    return hi - lo >= 2.0 * math.pi


@kernel
def _turn_terms(bone, p, limit_frames, k, col, vx, vy, vz):
    """``(A, B, C)`` with ``v . R h = A cos + B sin + C``: h is column ``col`` of ``bone[p] @
    limit_frames[k]`` and R a turn of bone p about itself (its z)."""
    hx = bone[p, 0, 0] * limit_frames[k, 0, col] + bone[p, 0, 1] * limit_frames[k, 1, col] + bone[p, 0, 2] * limit_frames[k, 2, col]
    hy = bone[p, 1, 0] * limit_frames[k, 0, col] + bone[p, 1, 1] * limit_frames[k, 1, col] + bone[p, 1, 2] * limit_frames[k, 2, col]
    hz = bone[p, 2, 0] * limit_frames[k, 0, col] + bone[p, 2, 1] * limit_frames[k, 1, col] + bone[p, 2, 2] * limit_frames[k, 2, col]
    ux, uy, uz = bone[p, 0, 2], bone[p, 1, 2], bone[p, 2, 2]
    along = (hx * ux + hy * uy + hz * uz) * (vx * ux + vy * uy + vz * uz)
    cross_v = (uy * hz - uz * hy) * vx + (uz * hx - ux * hz) * vy + (ux * hy - uy * hx) * vz
    return hx * vx + hy * vy + hz * vz - along, cross_v, along


@kernel
def _hinge_turn(xa, xb, xc, ya, yb, yc, za, zb, zc, tc, ts, tlo, thi, ctlo, stlo, cthi, sthi, lo, hi, clo, slo, chi, shi):
    """The turn of a hinge's parent bone about itself that puts the wanted direction in the hinge
    plane, as ``(cos, sin)``; and the parent's twist end it stopped at (1 max, -1 min, 0 none).
    ``(A, B, C)`` of the hinge normal, hinge y and z (``_turn_terms``); the parent's twist
    ``(tc, ts)`` (cos, sin), within its limit ``[tlo, thi]`` (ends' directions ``ctlo..sthi``);
    the hinge's range ``[lo, hi]`` and its ends' directions ``clo..shi``. A turn that would take
    the twist out of its limit stops at the end it meets. Of the two turns, one whose hinge angle
    falls in the range (the elbow bends the way it can), the shorter; else the one nearest the
    range. Scalars only: arrays handed to a call cost their reference counting."""
    r = math.sqrt(xa * xa + xb * xb)
    if r < 1e-12:
        return 1.0, 0.0, 0.0
    cb, sb = xa / r, xb / r
    cg = min(1.0, max(-1.0, -xc / r))  # A cos + B sin + C = 0: the turn is beta +- gamma
    sg = math.sqrt(1.0 - cg * cg)
    bounded = not _free_twist(tlo, thi)
    best_c, best_s, best_end, best_cost = 1.0, 0.0, 0.0, 1e300
    for sign in (1.0, -1.0):
        c, s = cb * cg - sign * sb * sg, sb * cg + sign * cb * sg
        end = 0.0
        if bounded and not _in_arc(tc * c - ts * s, ts * c + tc * s, tlo, thi, ctlo, stlo, cthi, sthi):
            # the end met turning that way, and the turn up to it
            end, ce, se = (1.0, cthi, sthi) if s >= 0.0 else (-1.0, ctlo, stlo)
            c, s = ce * tc + se * ts, se * tc - ce * ts
        ly, lz = ya * c + yb * s + yc, za * c + zb * s + zc
        if _in_arc(lz, -ly, lo, hi, clo, slo, chi, shi):
            cost = 1.0 - c
        else:  # 2 + (1 - the cosine to the nearer end)
            r = math.sqrt(ly * ly + lz * lz)
            cost = 3.0 - max(lz * clo - ly * slo, lz * chi - ly * shi) / r if r > 1e-12 else 3.0
        if cost < best_cost:
            best_c, best_s, best_end, best_cost = c, s, end, cost
    return best_c, best_s, best_end


@kernel
def _hinge_axis(bone, limit_frames, k):
    """The world axis of joint k's hinge: its limit frame's x."""
    if k == 0:
        return limit_frames[0, 0, 0], limit_frames[0, 1, 0], limit_frames[0, 2, 0]
    return (bone[k - 1, 0, 0] * limit_frames[k, 0, 0] + bone[k - 1, 0, 1] * limit_frames[k, 1, 0] + bone[k - 1, 0, 2] * limit_frames[k, 2, 0],
            bone[k - 1, 1, 0] * limit_frames[k, 0, 0] + bone[k - 1, 1, 1] * limit_frames[k, 1, 0] + bone[k - 1, 1, 2] * limit_frames[k, 2, 0],
            bone[k - 1, 2, 0] * limit_frames[k, 0, 0] + bone[k - 1, 2, 1] * limit_frames[k, 1, 0] + bone[k - 1, 2, 2] * limit_frames[k, 2, 0])


@kernel
def _plus_outer(m, gx, gy, gz, sign):
    """The symmetric 3x3 ``m`` (xx, yy, zz, xy, xz, yz) plus ``sign g g^T``."""
    return (m[0] + sign * gx * gx, m[1] + sign * gy * gy, m[2] + sign * gz * gz,
            m[3] + sign * gx * gy, m[4] + sign * gx * gz, m[5] + sign * gy * gz)


@kernel
def _damped_step(points, start, bone, limit_frames, kinds, stops, tx, ty, tz, lam2):
    """points = ``start`` (n, 3) after the damped least-squares turns that move its end towards the
    target (see the module docstring): about any axis at a joint, about its axis at a hinge
    (``bone``, ``limit_frames``: the pose's frames), none out through a limit the pose is held at
    (``stops``; one is let go, set to zero, where the step would turn back in from it); lengths
    kept, limits not (the projection's job)."""
    n = start.shape[0]
    e = n - 1
    ex, ey, ez = tx - start[e, 0], ty - start[e, 1], tz - start[e, 2]
    for attempt in range(2):
        # J J^T + lambda^2 I: a joint adds |r|^2 I - r r^T, less g g^T (g = a x r) for each axis a
        # it is held at; a hinge g g^T with g = axis x r, unless it is held at an end
        m = (lam2, lam2, lam2, 0.0, 0.0, 0.0)
        for k in range(n - 1):
            rx, ry, rz = start[e, 0] - start[k, 0], start[e, 1] - start[k, 1], start[e, 2] - start[k, 2]
            if kinds[k] == HINGE:
                if not _held(stops, k, 0):
                    ux, uy, uz = _hinge_axis(bone, limit_frames, k)
                    m = _plus_outer(m, uy * rz - uz * ry, uz * rx - ux * rz, ux * ry - uy * rx, 1.0)
                continue
            r2 = rx * rx + ry * ry + rz * rz
            m = (m[0] + r2 - rx * rx, m[1] + r2 - ry * ry, m[2] + r2 - rz * rz, m[3] - rx * ry, m[4] - rx * rz, m[5] - ry * rz)
            for slot in range(2):
                if _held(stops, k, slot):
                    ux, uy, uz = stops[k, slot, 0], stops[k, slot, 1], stops[k, slot, 2]
                    m = _plus_outer(m, uy * rz - uz * ry, uz * rx - ux * rz, ux * ry - uy * rx, -1.0)
        a00, a11, a22, a01, a02, a12 = m
        c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
        c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
        det = a00 * c00 + a01 * c01 + a02 * c02
        yx = (c00 * ex + c01 * ey + c02 * ez) / det
        yy = (c01 * ex + c11 * ey + c12 * ez) / det
        yz = (c02 * ex + c12 * ey + c22 * ez) / det
        if attempt == 1:
            break
        let_go = False  # a held axis the step would turn back in about (a . (r x y) < 0) is let go
        for k in range(n - 1):
            rx, ry, rz = start[e, 0] - start[k, 0], start[e, 1] - start[k, 1], start[e, 2] - start[k, 2]
            wx, wy, wz = ry * yz - rz * yy, rz * yx - rx * yz, rx * yy - ry * yx
            for slot in range(1 if kinds[k] == HINGE else 2):
                if _held(stops, k, slot) and stops[k, slot, 0] * wx + stops[k, slot, 1] * wy + stops[k, slot, 2] * wz < 0.0:
                    _stop(stops, k, slot, 0.0, 0.0, 0.0)
                    let_go = True
        if not let_go:
            break
    wx = wy = wz = 0.0
    points[0, 0], points[0, 1], points[0, 2] = start[0, 0], start[0, 1], start[0, 2]
    for k in range(n - 1):
        rx, ry, rz = start[e, 0] - start[k, 0], start[e, 1] - start[k, 1], start[e, 2] - start[k, 2]
        if kinds[k] == HINGE:
            if not _held(stops, k, 0):
                ux, uy, uz = _hinge_axis(bone, limit_frames, k)
                turn = (uy * rz - uz * ry) * yx + (uz * rx - ux * rz) * yy + (ux * ry - uy * rx) * yz
                wx, wy, wz = wx + ux * turn, wy + uy * turn, wz + uz * turn
        else:
            qx, qy, qz = ry * yz - rz * yy, rz * yx - rx * yz, rx * yy - ry * yx
            for slot in range(2):
                if _held(stops, k, slot):
                    ux, uy, uz = stops[k, slot, 0], stops[k, slot, 1], stops[k, slot, 2]
                    along = ux * qx + uy * qy + uz * qz
                    qx, qy, qz = qx - along * ux, qy - along * uy, qz - along * uz
            wx, wy, wz = wx + qx, wy + qy, wz + qz
        dx, dy, dz = start[k + 1, 0] - start[k, 0], start[k + 1, 1] - start[k, 1], start[k + 1, 2] - start[k, 2]
        # d turned by the Cayley rotation of c = w / 2: about w by 2 atan(|w| / 2) (|w| when small),
        # exact lengths without trigonometry: d + 2 (c x d + c x (c x d)) / (1 + |c|^2).
        cx, cy, cz = 0.5 * wx, 0.5 * wy, 0.5 * wz
        px, py, pz = cy * dz - cz * dy, cz * dx - cx * dz, cx * dy - cy * dx
        qx, qy, qz = cy * pz - cz * py, cz * px - cx * pz, cx * py - cy * px
        f = 2.0 / (1.0 + cx * cx + cy * cy + cz * cz)
        points[k + 1, 0] = points[k, 0] + dx + f * (px + qx)
        points[k + 1, 1] = points[k, 1] + dy + f * (py + qy)
        points[k + 1, 2] = points[k, 2] + dz + f * (pz + qz)


@kernel
def _keep(saved, saved_bone, saved_twist, saved_stops, points, bone, twist, stops):
    """saved, saved_bone, saved_twist, saved_stops = points, bone, twist, stops."""
    _copy(saved, points)
    for k in range(bone.shape[0]):
        _copy_frame(saved_bone, k, bone, k)
        saved_twist[k, 0], saved_twist[k, 1] = twist[k, 0], twist[k, 1]
        for slot in range(2):
            saved_stops[k, slot, 0], saved_stops[k, slot, 1], saved_stops[k, slot, 2] = stops[k, slot, 0], stops[k, slot, 1], stops[k, slot, 2]


@kernel
def _neutral(frames, points):
    """frames: (n - 1, 3, 3) out, for each bone of ``points`` (n, 3) (no zero lengths) a frame
    whose z is the bone's direction and whose x is a fixed perpendicular of it (from +x, or +y for
    bones near the x axis): the pose is then every limit's centre."""
    for k in range(points.shape[0] - 1):
        dx = points[k + 1, 0] - points[k, 0]
        r = math.sqrt(dx * dx + (points[k + 1, 1] - points[k, 1]) ** 2 + (points[k + 1, 2] - points[k, 2]) ** 2)
        if abs(dx) < 0.9 * r:
            _frame_about(frames, k, points, 1.0, 0.0, 0.0)
        else:
            _frame_about(frames, k, points, 0.0, 1.0, 0.0)


@kernel
def _centred(limit_frames, frames):
    """limit_frames: (n - 1, 3, 3) out, the limit frames that centre every limit on the pose whose
    bone frames are ``frames`` (n - 1, 3, 3): joint 0's is bone 0's frame, joint k's is bone k's
    frame seen from bone k-1's (``frames[k-1].T @ frames[k]``)."""
    _copy_frame(limit_frames, 0, frames, 0)
    for k in range(1, frames.shape[0]):
        for r in range(3):
            for c in range(3):
                limit_frames[k, r, c] = frames[k - 1, 0, r] * frames[k, 0, c] + frames[k - 1, 1, r] * frames[k, 1, c] + \
                    frames[k - 1, 2, r] * frames[k, 2, c]


@kernel
def _copy_frames(frames, batch, b):
    """frames (n - 1, 3, 3) = batch[b] (batch (B, n - 1, 3, 3))."""
    for k in range(frames.shape[0]):
        for r in range(3):
            for c in range(3):
                frames[k, r, c] = batch[b, k, r, c]


@kernel
def _along(starts, points, lengths):
    """Whether each frame's z in ``starts`` (n - 1, 3, 3) lies along its bone of ``points`` (n, 3)
    (``lengths`` (n - 1,)), to 1e-9 in the cosine."""
    for k in range(lengths.shape[0]):
        dot = starts[k, 0, 2] * (points[k + 1, 0] - points[k, 0]) + starts[k, 1, 2] * (points[k + 1, 1] - points[k, 1]) + \
            starts[k, 2, 2] * (points[k + 1, 2] - points[k, 2])
        if not dot / lengths[k] > 1.0 - 1e-9:
            return False
    return True


@kernel(inline=True)
def _prepared(points, lengths, starts, limit_frames, bone, positions, targets, in_starts, in_limit_frames, b):
    """``(status, scale, reach)``: chain ``b`` prepared (``kernels.prepare.chain``) into ``points``
    and ``lengths``, with its start frames (``in_starts``'s, checked along the bones, or
    ``_neutral``) into ``starts`` and ``bone``, and its limit frames (``in_limit_frames``'s, or
    ``_centred``) into ``limit_frames``; the frames only where READY."""
    code, scale, reach = prepare.chain(points, lengths, positions, targets, targets[:0], b)
    if code != prepare.READY:
        return code, scale, reach
    if in_starts.shape[0]:
        _copy_frames(starts, in_starts, b)
        if not _along(starts, points, lengths):
            return prepare.FRAME_OFF_BONE, scale, reach
    else:
        _neutral(starts, points)
    if in_limit_frames.shape[0]:
        _copy_frames(limit_frames, in_limit_frames, b)
    else:
        _centred(limit_frames, starts)
    for k in range(points.shape[0] - 1):
        _copy_frame(bone, k, starts, k)
    return code, scale, reach


@kernel(inline=True)
def _project(points, bone, twist, stops, untwisted, mats, limit_frames, lengths, kinds, bounds, inner, arcs, bx, by, bz):
    """The limited backward pass (the projection: the pose made admissible), from the base ``b``
    out, each bone towards its proposed end point, limited, at its length, its frame in ``bone``
    carried and its twist in ``twist``, where a limit holds it in ``stops`` (inlined into
    ``solve_span_limited``: a call with this many arrays costs their reference counting)."""
    n = points.shape[0]
    points[0, 0], points[0, 1], points[0, 2] = bx, by, bz
    for k in range(n - 1):
        vx, vy, vz = points[k + 1, 0] - points[k, 0], points[k + 1, 1] - points[k, 1], points[k + 1, 2] - points[k, 2]
        r = math.sqrt(vx * vx + vy * vy + vz * vz)
        if r < 1e-12:
            vx, vy, vz, r = bone[k, 0, 2], bone[k, 1, 2], bone[k, 2, 2], 1.0
        vx, vy, vz = vx / r, vy / r, vz / r
        kind = kinds[k]
        _stop(stops, k, 0, 0.0, 0.0, 0.0)
        _stop(stops, k, 1, 0.0, 0.0, 0.0)
        if k == 0:
            _copy_frame(mats, 0, limit_frames, 0)
        else:
            if kind == HINGE:  # turn the parent bone so that the hinge plane holds v
                p = k - 1
                xa, xb, xc = _turn_terms(bone, p, limit_frames, k, 0, vx, vy, vz)
                ya, yb, yc = _turn_terms(bone, p, limit_frames, k, 1, vx, vy, vz)
                za, zb, zc = _turn_terms(bone, p, limit_frames, k, 2, vx, vy, vz)
                tc, ts = twist[p, 0], twist[p, 1]
                c, sn, end = _hinge_turn(xa, xb, xc, ya, yb, yc, za, zb, zc, tc, ts, bounds[p, TWIST_MIN], bounds[p, TWIST_MAX],
                                         arcs[p, 4], arcs[p, 5], arcs[p, 6], arcs[p, 7], bounds[k, 0], bounds[k, 1],
                                         arcs[k, 0], arcs[k, 1], arcs[k, 2], arcs[k, 3])
                _twisted(bone, p, bone, p, c, sn)
                if end != 0.0:
                    _stop(stops, p, 1, end * bone[p, 0, 2], end * bone[p, 1, 2], end * bone[p, 2, 2])
                twist[p, 0], twist[p, 1] = tc * c - ts * sn, ts * c + tc * sn
            _matmul(mats, 0, bone, k - 1, limit_frames, k)
        if kind != FREE:
            lx, ly, lz = _to_frame(mats, 0, vx, vy, vz)
            if kind == CONE:
                mx, my, mz = _cone_direction(lx, ly, lz, bounds[k, 0], bounds[k, 1], bounds[k, 2], bounds[k, 3], inner[k])
                if mx != lx or my != ly or mz != lz:  # held on the cone: stop turns out through it
                    vx, vy, vz = _from_frame(mats, 0, mx, my, mz)
                    ux, uy, uz = _from_frame(mats, 0, lx - mx, ly - my, lz - mz)
                    _stop(stops, k, 0, vy * uz - vz * uy, vz * ux - vx * uz, vx * uy - vy * ux)
            else:
                mx, my, mz, end = _hinge_direction(ly, lz, bounds[k, 0], bounds[k, 1], arcs[k, 0], arcs[k, 1], arcs[k, 2], arcs[k, 3])
                if mx != lx or my != ly or mz != lz:
                    vx, vy, vz = _from_frame(mats, 0, mx, my, mz)
                if end != 0.0:  # held at an end: stop turns on past it
                    _stop(stops, k, 0, end * mats[0, 0, 0], end * mats[0, 1, 0], end * mats[0, 2, 0])
        points[k + 1, 0] = points[k, 0] + lengths[k] * vx
        points[k + 1, 1] = points[k, 1] + lengths[k] * vy
        points[k + 1, 2] = points[k, 2] + lengths[k] * vz
        lo, hi = bounds[k, TWIST_MIN], bounds[k, TWIST_MAX]
        if _free_twist(lo, hi):  # the frame carried
            _swung(bone, k, bone, k, vx, vy, vz)
            continue
        _swung(untwisted, k, mats, 0, vx, vy, vz)  # else its twist against the limit frame, clamped
        c, sn = arcs[k, 4], arcs[k, 5]
        if hi > lo:
            _swung(mats, 1, bone, k, vx, vy, vz)
            tc, ts = _twist_between(untwisted, k, mats, 1)
            if _in_arc(tc, ts, lo, hi, c, sn, arcs[k, 6], arcs[k, 7]):  # within the limit: the frame carried
                r = math.sqrt(tc * tc + ts * ts)  # unit, so that frames turned by it stay orthonormal
                twist[k, 0], twist[k, 1] = tc / r, ts / r
                _copy_frame(bone, k, mats, 1)
                continue
            if tc * arcs[k, 6] + ts * arcs[k, 7] > tc * c + ts * sn:  # the nearer end
                c, sn = arcs[k, 6], arcs[k, 7]
        twist[k, 0], twist[k, 1] = c, sn
        _twisted(bone, k, untwisted, k, c, sn)


@kernel(inline=True)
def _forward_anticipating(points, lengths, bone, limit_frames, mats, kinds, bounds, inner, tx, ty, tz):
    """FABRIK's forward pass from the target ``t``, each cone anticipated: joint i+1's cone bounds
    bone i+1 around bone i, so bone i is kept within the mirrored cone around bone i+1 (in bone
    i's last frame swung onto bone i+1). Hinges are left to the projection's parent twist."""
    n = points.shape[0]
    points[n - 1, 0], points[n - 1, 1], points[n - 1, 2] = tx, ty, tz
    _place(points, n - 2, n - 1, lengths[n - 2])
    for i in range(n - 3, -1, -1):
        _place(points, i, i + 1, lengths[i])
        j = i + 1
        ux, uy, uz = points[j + 1, 0] - points[j, 0], points[j + 1, 1] - points[j, 1], points[j + 1, 2] - points[j, 2]
        r = math.sqrt(ux * ux + uy * uy + uz * uz)
        if kinds[j] == CONE and r > 1e-12:
            _matmul(mats, 0, bone, i, limit_frames, j)
            _swung(mats, 1, mats, 0, ux / r, uy / r, uz / r)
            dx, dy, dz = points[j, 0] - points[i, 0], points[j, 1] - points[i, 1], points[j, 2] - points[i, 2]
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            lx, ly, lz = _to_frame(mats, 1, dx / r, dy / r, dz / r)
            lx, ly, lz = _cone_direction(lx, ly, lz, bounds[j, 2], bounds[j, 3], bounds[j, 0], bounds[j, 1], inner[j])
            dx, dy, dz = _from_frame(mats, 1, lx, ly, lz)
            points[i, 0] = points[j, 0] - lengths[i] * dx
            points[i, 1] = points[j, 1] - lengths[i] * dy
            points[i, 2] = points[j, 2] - lengths[i] * dz


@kernel(inline=True)
def _settled_twists(out_twists, f, b, bone, points, starts, mats):
    """``out_twists[f, b]``: each bone's twist against the shortest swing from its start frame,
    the bones' frames first settled exactly orthonormal (carried frames drift by rounding, most on
    swings near half a turn, and a path carries them from step to step)."""
    n = points.shape[0]
    for k in range(n - 1):
        _frame_about(bone, k, points, bone[k, 0, 0], bone[k, 1, 0], bone[k, 2, 0])
        _swung(mats, 0, starts, k, bone[k, 0, 2], bone[k, 1, 2], bone[k, 2, 2])
        c, sn = _twist_between(mats, 0, bone, k)
        out_twists[f, b, k] = math.atan2(sn, c)


@kernel
def solve_span_limited(out_points, out_twists, out_iterations, out_residuals, status, positions, targets, in_starts,
                       in_limit_frames, lim, tolerance, max_iterations, min_change, lo, hi):
    """Solve limited chains lo..hi - 1 of a batch along their paths of F targets, each step
    warm-started from the last one's pose (one thread's share; see the module docstring for the
    method), each chain prepared (``kernels.prepare``) and solved in the thread's scratch (so that
    no array is handed to a call per chain: numba increfs and decrefs each array a call takes;
    measured when this was written, a call per chain cost 36 of those, 0.2 us of the arm's 2.4 us
    solve).

    out_points: (F, B, n, 3) out. out_twists: (F, B, n - 1) out, each bone's turn about itself
    beyond the shortest swing from its start frame. out_iterations, out_residuals: (F, B) out.
    status: (B,) out, each chain's ``kernels.prepare`` status. positions: (B, n, 3) start poses.
    targets: (F, B, 3) (F = 1: independent problems). in_starts: (B, n - 1, 3, 3) each bone's
    frame in the start pose (axes as columns, z along the bone), or (0, n - 1, 3, 3): the neutral
    frames (``neutral_frames``). in_limit_frames: (B, n - 1, 3, 3) joint 0's limit frame in the
    world, then each joint's limit frame in its parent bone's frame (both with z the neutral
    direction), or (0, n - 1, 3, 3): centred on the start frames (``_centred``). lim:
    ``Limits`` shared by all. tolerance, min_change: in the positions' units.
    """
    n = positions.shape[1]
    points, lengths, starts, limit_frames, bone, untwisted, twist, stops, saved, saved_bone, saved_twist, saved_stops, mats = \
        _work(n)
    kinds, bounds, inner, arcs = lim
    for b in range(lo, hi):
        code, scale, reach = _prepared(points, lengths, starts, limit_frames, bone, positions, targets, in_starts, in_limit_frames, b)
        status[b] = code
        if code != prepare.READY:
            continue
        ox, oy, oz = positions[b, 0, 0], positions[b, 0, 1], positions[b, 0, 2]
        bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
        tol, change = tolerance / scale, min_change / scale  # in the chain's units
        for f in range(targets.shape[0]):  # a path: each step from the last one's pose
            tx, ty, tz, far, _ = prepare.goal(targets[f, b, 0], targets[f, b, 1], targets[f, b, 2], ox, oy, oz, scale, reach)
            # The paper's singularity: a straight chain with the target on its line (or at the base: any
            # line) never leaves it, under either proposal; bend it slightly first (``kernels.fabrik``).
            d = math.sqrt((tx - bx) ** 2 + (ty - by) ** 2 + (tz - bz) ** 2)
            if d > 1e-12 * reach:
                if _on_line(points, n - 1, tx, ty, tz, d):
                    _unbend_singular(points, lengths, tx, ty, tz, d)
            else:
                ex, ey, ez = points[n - 1, 0], points[n - 1, 1], points[n - 1, 2]
                d = math.sqrt((ex - bx) ** 2 + (ey - by) ** 2 + (ez - bz) ** 2)
                if d > 1e-12 * reach and _on_line(points, n - 2, ex, ey, ez, d):
                    _unbend_singular(points, lengths, ex, ey, ez, d)
            lam2 = _LAMBDA2 * reach * reach
            iterations = 0
            slow = 0
            forward = 1 if f == 0 else 0  # FABRIK's forward pass proposes first from a cold start only
            # The start is projected (made admissible) only if it may be the answer: when it is already
            # within the tolerance, or when the first proposal's projection comes out no closer than the
            # start as given. Otherwise that projection is the first pose held (one projection fewer).
            residual = _distance(points, n - 1, tx, ty, tz)
            project = residual <= tol
            unprojected = not project
            if project:
                residual = np.inf
            while True:
                if project:
                    _project(points, bone, twist, stops, untwisted, mats, limit_frames, lengths, kinds, bounds, inner, arcs, bx, by, bz)
                    # Judge: keep the pose if closer, else go back to the kept one.
                    new = _distance(points, n - 1, tx, ty, tz)
                    if new < residual:
                        rate = new / residual
                        gain = residual - new
                        residual = new
                        if iterations > forward:
                            lam2 *= _SHRINK
                        if gain < change:
                            break
                        slow = slow + 1 if iterations > forward and new > tol and rate > 0.8 and \
                            math.log(tol / new) / math.log(rate) > max_iterations - iterations else 0
                        if slow == _SLOW:
                            break
                    else:
                        _keep(points, bone, twist, stops, saved, saved_bone, saved_twist, saved_stops)
                        if iterations == 1 and unprojected:  # back to the start, to be projected, then stepped from
                            unprojected = False
                            residual = np.inf
                            continue
                        if iterations > forward:
                            lam2 *= _GROW
                            if lam2 > _STALL * reach * reach:
                                break
                    if residual <= tol or iterations == max_iterations:
                        break
                # Propose: FABRIK's forward pass first (cold), damped least-squares steps after.
                iterations += 1
                project = True
                _keep(saved, saved_bone, saved_twist, saved_stops, points, bone, twist, stops)
                if iterations <= forward:
                    _forward_anticipating(points, lengths, bone, limit_frames, mats, kinds, bounds, inner, tx, ty, tz)
                else:
                    _damped_step(points, saved, bone, limit_frames, kinds, stops, tx, ty, tz, lam2)
            _settled_twists(out_twists, f, b, bone, points, starts, mats)
            prepare.placed(out_points, f, b, points, scale, ox, oy, oz)
            out_iterations[f, b] = iterations
            if far:  # the residual to the target as given
                residual = prepare.norm(out_points[f, b, n - 1, 0] - targets[f, b, 0], out_points[f, b, n - 1, 1] - targets[f, b, 1],
                                        out_points[f, b, n - 1, 2] - targets[f, b, 2])
            else:
                residual *= scale
            out_residuals[f, b] = residual


@kernel(parallel=True)
def neutral_frames(frames, positions):
    """frames: (B, n - 1, 3, 3) out, ``_neutral`` of each chain of positions (B, n, 3)."""
    for b in prange(positions.shape[0]):
        _neutral(frames[b], positions[b])


@kernel(parallel=True)
def solve_chains_limited(points, twists, iterations, residuals, status, positions, targets, starts, limit_frames, lim,
                         tolerance, of_reach, max_iterations, min_change):
    """Solve B limited chains along paths of F targets (F = 1: independent problems), in up to 64
    spans over the threads (``solve_span_limited``: the arguments are its, in order, but the
    tolerance: ``tolerance`` plus ``of_reach`` times the longest chain's length); returns the
    tolerance used."""
    n_chains = positions.shape[0]
    n_blocks = prepare.spans(n_chains)
    if of_reach > 0.0:
        most = np.zeros(n_blocks)
        for block in prange(n_blocks):
            most[block] = longest(positions, targets, targets[:0], block * n_chains // n_blocks, (block + 1) * n_chains // n_blocks)
        tolerance += of_reach * (most.max() if n_blocks else 0.0)
    for block in prange(n_blocks):
        solve_span_limited(points, twists, iterations, residuals, status, positions, targets, starts, limit_frames, lim,
                           tolerance, max_iterations, min_change, block * n_chains // n_blocks, (block + 1) * n_chains // n_blocks)
    return tolerance
