"""FABRIK on single chains, batched over problems (Aristidou & Lasenby 2011, Alg. 1).

A chain is ``n`` points ``p[0..n-1]`` joined by bones of fixed lengths; ``p[0]`` is the fixed
base, ``p[n-1]`` the end effector. Each iteration is a forward pass (end effector onto the target,
then every point onto the line to its successor at bone length) and a backward pass (base back in
place, then outward). No matrices, no angles: O(n) point-on-line steps.

Beyond the paper:

- an iteration cap, a ``tolerance`` on the end effector's distance to the target and a
  ``min_change`` below which an iteration counts as no progress; the best pose seen is kept, and
  the iterations used and the residual distance (the true distance) are returned;
- the singularity of a straight chain with the target on its own line (the passes never leave
  that line) is broken by bending the start pose slightly off the line before iterating;
- near full extension FABRIK converges linearly with a rate that tends to 1 (every peer stalls on
  a few percent of targets within 0.98 of the reach). When the observed rate predicts that the
  remaining iterations will not reach the tolerance, the chain is re-started from an *exact*
  solution: the chain bent uniformly in the plane of its current pose and the target, with the
  bend angle found by bisection so that its base-to-end distance is the target's, then turned
  onto the target. Any pose with the right bone lengths whose end is on the target is a valid IK
  solution, so the restart is sound; FABRIK then polishes it (lengths and base stay exact).

Speed: a pass is a chain of dependent square roots and divisions (each point waits on the last),
so a span of a batch's chains is dealt into ``LANES`` lanes (``_span_in_lanes``): each pass
places point ``i`` of every lane before point ``i + 1`` of any, the lanes' square roots and
divisions overlapping in the core; each lane is judged on its own after every iteration and, once
its chain is done, takes the chain's next path step or the span's next chain. Spans too short to
keep the lanes busy are solved two at a time (``solve_pair``). Both give each chain the
arithmetic ``solve_chain`` gives it alone, bit for bit (``bench/results/chain-preparation.md``).
"""

import math

import numpy as np

from . import prepare, simd
from .jit import kernel, prange

_TINY = simd.TINY  # a distance below this has no direction
LANES = 8  # chains ``_span_in_lanes`` advances together (a multiple of ``simd.place_four``'s four)
LANE_SPAN = 4 * LANES  # chains a span has at the least to be solved in lanes: fewer, and lanes left idle cost more than they save


@kernel
def toward(points, i, j, length):
    """The point at distance ``length`` from ``points[j]`` on the ray towards ``points[i]``.

    Coincident points (no direction) give the point along +x.
    """
    dx = points[i, 0] - points[j, 0]
    dy = points[i, 1] - points[j, 1]
    dz = points[i, 2] - points[j, 2]
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r < _TINY:
        dx, dy, dz, r = 1.0, 0.0, 0.0, 1.0
    s = length / r
    return points[j, 0] + dx * s, points[j, 1] + dy * s, points[j, 2] + dz * s


@kernel
def _place(points, i, j, length):
    """Move ``points[i]`` onto the ray from ``points[j]`` through it, at distance ``length``."""
    points[i, 0], points[i, 1], points[i, 2] = toward(points, i, j, length)


@kernel
def _copy(dst, src):
    """``dst[:] = src`` for (n, 3) arrays, as a plain loop (cheaper than a slice assignment)."""
    for i in range(src.shape[0]):
        dst[i, 0] = src[i, 0]
        dst[i, 1] = src[i, 1]
        dst[i, 2] = src[i, 2]


@kernel
def _distance(points, i, x, y, z):
    dx = points[i, 0] - x
    dy = points[i, 1] - y
    dz = points[i, 2] - z
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@kernel
def _perpendicular(ux, uy, uz):
    """A unit vector perpendicular to the unit vector ``u``."""
    if abs(ux) < 0.9:
        px, py, pz = 0.0, uz, -uy  # u x e_x
    else:
        px, py, pz = -uz, 0.0, ux  # u x e_y
    n = math.sqrt(px * px + py * py + pz * pz)
    return px / n, py / n, pz / n


@kernel
def _reach_through(points, lengths, first, step, x, y, z):
    """One FABRIK pass: ``points[first]`` onto ``(x, y, z)``, then each next point (``step`` +1 or
    -1) onto the line to the one just placed, at bone length. The point just placed stays in
    registers (the pass is a chain of dependent square roots and divisions; a store and reload
    per point would lengthen it)."""
    n = points.shape[0]
    points[first, 0], points[first, 1], points[first, 2] = x, y, z
    i = first + step
    while 0 <= i < n:
        length = lengths[i - 1] if step > 0 else lengths[i]  # the bone between i and the point just placed
        dx, dy, dz = points[i, 0] - x, points[i, 1] - y, points[i, 2] - z
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r < _TINY:
            dx, dy, dz, r = 1.0, 0.0, 0.0, 1.0
        s = length / r
        x, y, z = x + dx * s, y + dy * s, z + dz * s
        points[i, 0], points[i, 1], points[i, 2] = x, y, z
        i += step


@kernel
def _reach_through_pair(points, lengths, x, y, z, other, other_lengths, ox, oy, oz, first, step):
    """``_reach_through`` on two chains of the same length, ``points`` onto ``(x, y, z)`` and
    ``other`` onto ``o``, point by point in turn (the same arithmetic as one by one)."""
    n = points.shape[0]
    points[first, 0], points[first, 1], points[first, 2] = x, y, z
    other[first, 0], other[first, 1], other[first, 2] = ox, oy, oz
    i = first + step
    while 0 <= i < n:
        k = i - 1 if step > 0 else i  # the bone between i and the point just placed
        dx, dy, dz = points[i, 0] - x, points[i, 1] - y, points[i, 2] - z
        ex, ey, ez = other[i, 0] - ox, other[i, 1] - oy, other[i, 2] - oz
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        q = math.sqrt(ex * ex + ey * ey + ez * ez)
        if r < _TINY:
            dx, dy, dz, r = 1.0, 0.0, 0.0, 1.0
        if q < _TINY:
            ex, ey, ez, q = 1.0, 0.0, 0.0, 1.0
        s = lengths[k] / r
        t = other_lengths[k] / q
        x, y, z = x + dx * s, y + dy * s, z + dz * s
        ox, oy, oz = ox + ex * t, oy + ey * t, oz + ez * t
        points[i, 0], points[i, 1], points[i, 2] = x, y, z
        other[i, 0], other[i, 1], other[i, 2] = ox, oy, oz
        i += step


@kernel
def _bent_end(lengths, phi):
    """End ``(x, y)`` of a planar chain starting along +x whose every bone turns by ``phi``, and
    its derivative ``(dx, dy)`` in ``phi``; bone k points at angle ``k phi`` (rotation recurrence,
    one sine and cosine per call)."""
    c1, s1 = math.cos(phi), math.sin(phi)
    ck, sk = 1.0, 0.0
    x = y = dx = dy = 0.0
    for k in range(lengths.shape[0]):
        x += lengths[k] * ck
        y += lengths[k] * sk
        dx -= k * lengths[k] * sk
        dy += k * lengths[k] * ck
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return x, y, dx, dy


@kernel
def _restart_bent(points, lengths, tx, ty, tz, d):
    """Overwrite ``points`` with the chain bent uniformly so that its end lies on the target.

    The bend is in the plane of the base-target line and the current pose's farthest point off
    that line (or any plane if the pose is on it). ``d`` is the base-target distance (> 0).
    The bend angle solves ``|end(phi)| = d`` by safeguarded Newton on ``[0, 2 pi / links]``, where
    the end-to-end distance falls from the reach towards 0.
    """
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    ux, uy, uz = (tx - bx) / d, (ty - by) / d, (tz - bz) / d
    vx, vy, vz, best = 0.0, 0.0, 0.0, 0.0
    for i in range(1, n):
        wx, wy, wz = points[i, 0] - bx, points[i, 1] - by, points[i, 2] - bz
        a = wx * ux + wy * uy + wz * uz
        wx, wy, wz = wx - a * ux, wy - a * uy, wz - a * uz
        m = wx * wx + wy * wy + wz * wz
        if m > best:
            best, vx, vy, vz = m, wx, wy, wz
    if best < _TINY * _TINY:
        vx, vy, vz = _perpendicular(ux, uy, uz)
    else:
        m = math.sqrt(best)
        vx, vy, vz = vx / m, vy / m, vz / m
    links = n - 1
    reach = 0.0
    for k in range(links):
        reach += lengths[k]
    lo, hi = 0.0, 2.0 * math.pi / links
    # Start from the equal-links estimate |end| ~ reach (1 - (links^2 - 1) phi^2 / 24).
    phi = min(math.sqrt(24.0 * (1.0 - d / reach) / max(links * links - 1, 1)), 0.5 * hi)
    for _ in range(60):
        x, y, dx, dy = _bent_end(lengths, phi)
        r = math.sqrt(x * x + y * y)
        g = r - d
        if abs(g) <= 1e-14 * reach:
            break
        if g > 0.0:
            lo = phi
        else:
            hi = phi
        slope = (x * dx + y * dy) / r if r > 0.0 else 0.0
        step = phi - g / slope if slope < 0.0 else -1.0
        phi = step if lo < step < hi else 0.5 * (lo + hi)
    x, y, dx, dy = _bent_end(lengths, phi)
    rot = -math.atan2(y, x)  # turn the bent chain so that its end lies on the target line
    ck, sk = math.cos(rot), math.sin(rot)
    c1, s1 = math.cos(phi), math.sin(phi)
    px = py = 0.0
    for k in range(links):
        px += lengths[k] * ck
        py += lengths[k] * sk
        points[k + 1, 0] = bx + px * ux + py * vx
        points[k + 1, 1] = by + px * uy + py * vy
        points[k + 1, 2] = bz + px * uz + py * vz
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1


@kernel
def _on_line(points, i, tx, ty, tz, d):
    """Whether ``points[i]`` lies on the line from ``points[0]`` to ``(tx, ty, tz)``, ``d`` away.

    Callers test the end effector first (one point, no call into the loop below) before
    ``_unbend_singular``: the check is made for every solve and almost always fails there."""
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    ux, uy, uz = (tx - bx) / d, (ty - by) / d, (tz - bz) / d
    wx, wy, wz = points[i, 0] - bx, points[i, 1] - by, points[i, 2] - bz
    a = wx * ux + wy * uy + wz * uz
    return (wx - a * ux) ** 2 + (wy - a * uy) ** 2 + (wz - a * uz) ** 2 <= 1e-18 * (a * a + 1e-300)


@kernel
def _unbend_singular(points, lengths, tx, ty, tz, d):
    """If the chain is straight and the target on its line, bend it slightly off the line."""
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    ux, uy, uz = (tx - bx) / d, (ty - by) / d, (tz - bz) / d
    for i in range(1, n):
        if not _on_line(points, i, tx, ty, tz, d):
            return  # some point is off the line: no singularity
    vx, vy, vz = _perpendicular(ux, uy, uz)
    m = n // 2  # push the middle joint sideways by a hundredth of the reach, then re-place bones
    reach = 0.0
    for k in range(n - 1):
        reach += lengths[k]
    points[m, 0] += 0.01 * reach * vx
    points[m, 1] += 0.01 * reach * vy
    points[m, 2] += 0.01 * reach * vz
    for i in range(m, n - 1):
        _place(points, i + 1, i, lengths[i])
    for i in range(m - 1, -1, -1):
        _place(points, i, i + 1, lengths[i])
    # Put the base back by translating the whole chain.
    sx, sy, sz = bx - points[0, 0], by - points[0, 1], bz - points[0, 2]
    for i in range(n):
        points[i, 0] += sx
        points[i, 1] += sy
        points[i, 2] += sz


@kernel(inline=True)
def _start(points, lengths, reach, tx, ty, tz, tolerance):
    """The start of ``solve_chain``: ``(going, d, residual)``, ``d`` the base-target distance,
    ``reach`` the bones' lengths summed (``prepare.bones``). Not going: solved already (out of
    reach: straight towards the target; or within ``tolerance``), ``residual`` its. Going: the
    iterations are to come from ``points`` (the caller keeps it as the best pose so far)."""
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    d = math.sqrt((tx - bx) ** 2 + (ty - by) ** 2 + (tz - bz) ** 2)
    if d >= reach:  # unreachable: straight toward the target
        if d > _TINY:
            for i in range(n - 1):
                s = lengths[i] / d
                points[i + 1, 0] = points[i, 0] + (tx - bx) * s
                points[i + 1, 1] = points[i, 1] + (ty - by) * s
                points[i + 1, 2] = points[i, 2] + (tz - bz) * s
        return False, d, _distance(points, n - 1, tx, ty, tz)
    residual = _distance(points, n - 1, tx, ty, tz)
    if residual <= tolerance:
        return False, d, residual
    if d > _TINY and _on_line(points, n - 1, tx, ty, tz, d):
        _unbend_singular(points, lengths, tx, ty, tz, d)
    return True, d, residual


@kernel(inline=True)
def _judge(points, best, lengths, tx, ty, tz, d, tolerance, max_iterations, min_change, iterations, residual, best_residual,
           restarted):
    """``solve_chain`` after iteration ``iterations``' passes: ``(going, residual, best_residual,
    restarted)`` updated. Not going: solved, ``points`` the pose returned and ``best_residual`` its
    residual."""
    new = _distance(points, points.shape[0] - 1, tx, ty, tz)
    if new <= tolerance:
        return False, new, new, restarted
    if new < best_residual:
        _copy(best, points)
        best_residual = new
    return _verdict(points, best, lengths, tx, ty, tz, d, tolerance, max_iterations, min_change, iterations, new, residual,
                    best_residual, restarted)


@kernel(inline=True)
def _too_slow(new, residual, tolerance, min_change, iterations, max_iterations):
    """Whether iteration ``iterations``, from ``residual`` to ``new``, shows the chain too slow to
    reach ``tolerance`` in the iterations left (``_verdict``)."""
    rate = new / residual
    # Predicted iterations to the tolerance at this rate (only worth computing when slow).
    return residual - new < min_change or rate >= 1.0 or (
        iterations >= 2 and rate > 0.7 and math.log(tolerance / new) / math.log(rate) > max_iterations - iterations)


@kernel(inline=True)
def _verdict(points, best, lengths, tx, ty, tz, d, tolerance, max_iterations, min_change, iterations, new, residual,
             best_residual, restarted):
    """``_judge`` once the end effector's distance ``new`` is measured (over ``tolerance``) and
    ``best`` holds the best pose so far (``best_residual``, ``new`` counted): whether the chain
    is too slow to arrive (then restarted, or ended on ``best``) or done."""
    n = points.shape[0]
    slow = _too_slow(new, residual, tolerance, min_change, iterations, max_iterations)
    residual = new
    if slow:
        if restarted or d <= _TINY:
            _copy(points, best)
            return False, residual, best_residual, restarted
        # Too slow to arrive: restart from the exact bent pose (see the module docstring).
        _restart_bent(points, lengths, tx, ty, tz, d)
        restarted = True
        residual = _distance(points, n - 1, tx, ty, tz)
        if residual < best_residual:
            _copy(best, points)
            best_residual = residual
    if not (iterations < max_iterations and best_residual > tolerance):
        _copy(points, best)
        return False, residual, best_residual, restarted
    return True, residual, best_residual, restarted


@kernel
def _iterate(points, best, lengths, tx, ty, tz, bx, by, bz, d, tolerance, max_iterations, min_change, iterations, residual,
             best_residual, restarted):
    """``solve_chain``'s iterations from iteration ``iterations + 1`` on, with its state (``_start``,
    ``_judge``; ``b`` the base): ``(iterations, residual)`` at the end."""
    n = points.shape[0]
    going = True
    while going:
        iterations += 1
        _reach_through(points, lengths, n - 1, -1, tx, ty, tz)  # forward: from the target inwards
        _reach_through(points, lengths, 0, 1, bx, by, bz)  # backward: from the base outwards
        going, residual, best_residual, restarted = _judge(points, best, lengths, tx, ty, tz, d, tolerance, max_iterations,
                                                           min_change, iterations, residual, best_residual, restarted)
    return iterations, best_residual


@kernel
def solve_chain(points, best, lengths, reach, tx, ty, tz, tolerance, max_iterations, min_change):
    """Solve one chain in place.

    points: (n, 3) start pose in, solution out. best: (n, 3) scratch. lengths: (n - 1,) bone
    lengths, ``reach`` their sum (``prepare.bones``). ``(tx, ty, tz)``: target. Returns
    ``(iterations, residual)``, the residual being the end effector's distance to the target (for
    an unreachable target: distance minus reach).
    """
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    going, d, residual = _start(points, lengths, reach, tx, ty, tz, tolerance)
    if not going:
        return 0, residual
    _copy(best, points)
    return _iterate(points, best, lengths, tx, ty, tz, bx, by, bz, d, tolerance, max_iterations, min_change, 0, residual,
                    residual, False)


@kernel
def solve_pair(points, best, lengths, reach, tx, ty, tz, tolerance, min_change, other, other_best, other_lengths, other_reach,
               ox, oy, oz, other_tolerance, other_min_change, max_iterations):
    """``solve_chain`` on two chains of the same length at once, ``points`` towards ``t`` and
    ``other`` towards ``o`` (each with its scratch, lengths, tolerance and min_change), with the
    same results: their passes interleaved point by point while both iterate, so that one's square
    roots and divisions run while the other's wait (a pass is a chain of dependent ones). Returns
    ``(iterations, residual, other_iterations, other_residual)``."""
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    ux, uy, uz = other[0, 0], other[0, 1], other[0, 2]
    going, d, residual = _start(points, lengths, reach, tx, ty, tz, tolerance)
    other_going, other_d, other_residual = _start(other, other_lengths, other_reach, ox, oy, oz, other_tolerance)
    if going:
        _copy(best, points)
    if other_going:
        _copy(other_best, other)
    iterations, best_residual, restarted = 0, residual, False
    other_iterations, other_best_residual, other_restarted = 0, other_residual, False
    while going and other_going:
        iterations += 1
        other_iterations += 1
        _reach_through_pair(points, lengths, tx, ty, tz, other, other_lengths, ox, oy, oz, n - 1, -1)
        _reach_through_pair(points, lengths, bx, by, bz, other, other_lengths, ux, uy, uz, 0, 1)
        going, residual, best_residual, restarted = _judge(points, best, lengths, tx, ty, tz, d, tolerance, max_iterations,
                                                           min_change, iterations, residual, best_residual, restarted)
        other_going, other_residual, other_best_residual, other_restarted = _judge(
            other, other_best, other_lengths, ox, oy, oz, other_d, other_tolerance, max_iterations, other_min_change,
            other_iterations, other_residual, other_best_residual, other_restarted)
    if going:  # the one left: alone
        iterations, best_residual = _iterate(points, best, lengths, tx, ty, tz, bx, by, bz, d, tolerance, max_iterations,
                                             min_change, iterations, residual, best_residual, restarted)
    if other_going:
        other_iterations, other_best_residual = _iterate(other, other_best, other_lengths, ox, oy, oz, ux, uy, uz, other_d,
                                                         other_tolerance, max_iterations, other_min_change, other_iterations,
                                                         other_residual, other_best_residual, other_restarted)
    return iterations, best_residual, other_iterations, other_best_residual


@kernel
def turn_to_pole(points, px, py, pz):
    """Turn the interior joints of the chain ``points`` (n, 3) about its base-to-end axis so that its
    middle joint (``n // 2``: the elbow or knee of a three-joint limb) lies in the half-plane of
    the axis and the pole ``p``. Base, end, bone lengths and the shape of the chain are unchanged;
    a pole on the axis, or a middle joint on it, leaves the chain as it is."""
    n = points.shape[0]
    m = n // 2
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    ux, uy, uz = points[n - 1, 0] - bx, points[n - 1, 1] - by, points[n - 1, 2] - bz
    length = math.sqrt(ux * ux + uy * uy + uz * uz)
    if length < _TINY:
        return
    ux, uy, uz = ux / length, uy / length, uz / length
    vx, vy, vz = points[m, 0] - bx, points[m, 1] - by, points[m, 2] - bz
    a = vx * ux + vy * uy + vz * uz
    vx, vy, vz = vx - a * ux, vy - a * uy, vz - a * uz
    wx, wy, wz = px - bx, py - by, pz - bz
    a = wx * ux + wy * uy + wz * uz
    wx, wy, wz = wx - a * ux, wy - a * uy, wz - a * uz
    nv = math.sqrt(vx * vx + vy * vy + vz * vz)
    nw = math.sqrt(wx * wx + wy * wy + wz * wz)
    if nv < _TINY or nw < _TINY:
        return
    cos_t = (vx * wx + vy * wy + vz * wz) / (nv * nw)
    sin_t = (ux * (vy * wz - vz * wy) + uy * (vz * wx - vx * wz) + uz * (vx * wy - vy * wx)) / (nv * nw)
    for i in range(1, n - 1):  # Rodrigues rotation about the axis through the base
        px, py, pz = points[i, 0] - bx, points[i, 1] - by, points[i, 2] - bz
        d = px * ux + py * uy + pz * uz
        cx, cy, cz = uy * pz - uz * py, uz * px - ux * pz, ux * py - uy * px
        points[i, 0] = bx + px * cos_t + cx * sin_t + ux * d * (1.0 - cos_t)
        points[i, 1] = by + py * cos_t + cy * sin_t + uy * d * (1.0 - cos_t)
        points[i, 2] = bz + pz * cos_t + cz * sin_t + uz * d * (1.0 - cos_t)


@kernel(inline=True)
def _settle(points, iterations, residuals, positions, poles, f, b, local, turned, scale, reach, tx, ty, tz, far, it, res):
    """Step ``f`` of chain ``b`` of ``solve_chains`` (its arguments), solved in ``local`` (in its
    units, ``kernels.prepare``) towards ``t`` (``far``: pulled in) in ``it`` iterations to ``res``:
    turned to its pole if there are poles (in ``turned``, scratch), placed in the world into
    ``points[f, b]``, with its iterations and residual to ``t``."""
    n = local.shape[0]
    bx, by, bz = positions[b, 0, 0], positions[b, 0, 1], positions[b, 0, 2]
    if poles.shape[0]:
        _copy(turned, local)
        px, py, pz, _, _ = prepare.goal(poles[f, b, 0], poles[f, b, 1], poles[f, b, 2], bx, by, bz, scale, reach)
        turn_to_pole(turned, px, py, pz)
        prepare.placed(points, f, b, turned, scale, bx, by, bz)
    else:
        prepare.placed(points, f, b, local, scale, bx, by, bz)
    iterations[f, b] = it
    if far:  # the residual to the target as given
        res = prepare.norm(points[f, b, n - 1, 0] - tx, points[f, b, n - 1, 1] - ty, points[f, b, n - 1, 2] - tz)
    else:
        res *= scale
    residuals[f, b] = res


@kernel(inline=True)
def _pass(points, lengths, first, step):
    """``_reach_through`` on every lane of ``points`` (n, 3, LANES), with its ``lengths``
    (n - 1, LANES), point ``first`` already placed: each next point (``step`` +1 or -1) onto the
    line to the one just placed, at bone length, point by point over all the lanes, four at a
    time (``simd.place_four``: the lanes' square roots and divisions in vector instructions)."""
    n = points.shape[0]
    i = first + step
    while 0 <= i < n:
        j, k = i - step, i - 1 if step > 0 else i  # the point just placed, the bone between it and i
        for lane in range(0, LANES, 4):
            simd.place_four(points, lengths, i, j, k, lane)
        i += step


# rows of ``_span_in_lanes``' state, (rows, LANES) each: ``real``, the goal in the chain's units, the target as given,
# the base-target distance, the residuals (last, best), the chain's scale, reach, tolerance and min_change in its units,
# and the end's distance after this iteration;
GX, GY, GZ, TX, TY, TZ, D, RESIDUAL, BEST, SCALE, REACH, TOL, CHANGE, NEW = range(14)
# ``count``: the chain, its path step, the iterations done and (0 / 1) far, restarted, going, and whether this
# iteration's pose is the best so far
CHAIN, STEP, DONE, FAR, RESTARTED, GOING, BETTER = range(7)


@kernel
def _span_in_lanes(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change,
                   lo, hi):
    """``solve_span`` with the chains dealt into ``LANES`` lanes (``_deal``)."""
    n = positions.shape[1]
    lanes = np.empty((2, n, 3, LANES))
    local, best = lanes[0], lanes[1]
    lengths = np.empty((n - 1, LANES))
    turned = np.empty((n, 3))
    dealt = np.empty((2, n, 3))  # the chain being dealt (``_deal``), contiguous, and its best
    one, one_best, one_lengths = dealt[0], dealt[1], np.empty(n - 1)
    real, count = np.empty((14, LANES)), np.zeros((7, LANES), np.int64)
    b = lo  # the next chain to deal
    for lane in range(LANES):
        b = _deal(points, iterations, residuals, status, positions, targets, poles, tolerance, min_change, hi, b, lane, local,
                  best, lengths, turned, one, one_lengths, real, count, True)
    while count[GOING].any():
        for lane in range(LANES):
            local[n - 1, 0, lane], local[n - 1, 1, lane], local[n - 1, 2, lane] = real[GX, lane], real[GY, lane], real[GZ, lane]
        _pass(local, lengths, n - 1, -1)  # forward: from the targets inwards
        local[0] = 0.0
        _pass(local, lengths, 0, 1)  # backward: from the bases (0 in a chain's own units) outwards
        for lane in range(LANES):  # the ends' distances to the goals, and the best poses kept (``_judge``, lane by lane)
            dx, dy, dz = (local[n - 1, 0, lane] - real[GX, lane], local[n - 1, 1, lane] - real[GY, lane],
                          local[n - 1, 2, lane] - real[GZ, lane])
            real[NEW, lane] = math.sqrt(dx * dx + dy * dy + dz * dz)
            count[BETTER, lane] = real[NEW, lane] < real[BEST, lane]
        for i in range(n):
            for a in range(3):
                for lane in range(LANES):
                    best[i, a, lane] = local[i, a, lane] if count[BETTER, lane] else best[i, a, lane]
        for lane in range(LANES):
            if not count[GOING, lane]:
                continue
            count[DONE, lane] += 1
            new, residual, best_residual = real[NEW, lane], real[RESIDUAL, lane], real[BEST, lane]
            if count[BETTER, lane]:
                best_residual = new
            going = new > real[TOL, lane]
            if not going:
                real[RESIDUAL, lane], real[BEST, lane] = new, new
            elif not _too_slow(new, residual, real[TOL, lane], real[CHANGE, lane], count[DONE, lane], max_iterations) and (
                    count[DONE, lane] < max_iterations and best_residual > real[TOL, lane]):  # (``_verdict``'s going on)
                real[RESIDUAL, lane], real[BEST, lane] = new, best_residual
            else:  # a restart or the end: ``_verdict`` on the lane's chain made contiguous (the arithmetic of one alone)
                for i in range(n):
                    for a in range(3):
                        one[i, a], one_best[i, a] = local[i, a, lane], best[i, a, lane]
                for k in range(n - 1):
                    one_lengths[k] = lengths[k, lane]
                going, real[RESIDUAL, lane], real[BEST, lane], restarted = _verdict(
                    one, one_best, one_lengths, real[GX, lane], real[GY, lane], real[GZ, lane], real[D, lane], real[TOL, lane],
                    max_iterations, real[CHANGE, lane], count[DONE, lane], new, residual, best_residual,
                    count[RESTARTED, lane] != 0)
                for i in range(n):
                    for a in range(3):
                        local[i, a, lane], best[i, a, lane] = one[i, a], one_best[i, a]
                count[RESTARTED, lane] = restarted
            count[GOING, lane] = going
            if not going:  # (settled from the chain made contiguous, as one alone)
                for i in range(n):
                    one[i, 0], one[i, 1], one[i, 2] = local[i, 0, lane], local[i, 1, lane], local[i, 2, lane]
                _settle(points, iterations, residuals, positions, poles, count[STEP, lane], count[CHAIN, lane], one, turned,
                        real[SCALE, lane], real[REACH, lane], real[TX, lane], real[TY, lane], real[TZ, lane], count[FAR, lane] != 0,
                        count[DONE, lane], real[BEST, lane])
                b = _deal(points, iterations, residuals, status, positions, targets, poles, tolerance, min_change, hi, b, lane,
                          local, best, lengths, turned, one, one_lengths, real, count, False)


@kernel(inline=True)
def _deal(points, iterations, residuals, status, positions, targets, poles, tolerance, min_change, hi, b, lane, local, best,
          lengths, turned, one, one_lengths, real, count, first):
    """Give lane ``lane`` its next solve that needs iterating: the next step of its chain's path
    (unless ``first``), else the first of chain ``b``'s, else of the chains after it; the solves
    found done at their start (``_start``) are settled on the way. ``one`` (n, 3) and
    ``one_lengths`` (n - 1,) are the chain being dealt, contiguous (unless ``first``, ``one`` comes
    in as the lane's last solution); what is dealt is copied into the lane, as its pose and its
    best. Returns the next chain to deal; ``count[GOING, lane]`` 0 where none is left."""
    going = False
    while not going:
        if not first and count[STEP, lane] + 1 < targets.shape[0]:
            count[STEP, lane] += 1  # (from the last step's solution, in ``one``)
            for k in range(one_lengths.shape[0]):
                one_lengths[k] = lengths[k, lane]
        else:
            first = False
            code, scale, reach = prepare.SPAN_OVERFLOW, 1.0, 0.0  # (any code but READY)
            while b < hi and code != prepare.READY:  # the next chain that is ready
                code, scale, reach = prepare.chain(one, one_lengths, positions, targets, poles, b)
                status[b] = code
                b += 1
            if code != prepare.READY:
                count[GOING, lane] = 0
                return b
            count[CHAIN, lane], count[STEP, lane], real[SCALE, lane], real[REACH, lane] = b - 1, 0, scale, reach
            real[TOL, lane], real[CHANGE, lane] = tolerance / scale, min_change / scale
            for k in range(one_lengths.shape[0]):
                lengths[k, lane] = one_lengths[k]
        c, f, scale, reach = count[CHAIN, lane], count[STEP, lane], real[SCALE, lane], real[REACH, lane]
        tx, ty, tz = targets[f, c, 0], targets[f, c, 1], targets[f, c, 2]
        gx, gy, gz, far, _ = prepare.goal(tx, ty, tz, positions[c, 0, 0], positions[c, 0, 1], positions[c, 0, 2], scale, reach)
        going, d, residual = _start(one, one_lengths, reach, gx, gy, gz, real[TOL, lane])
        if not going:
            _settle(points, iterations, residuals, positions, poles, f, c, one, turned, scale, reach, tx, ty, tz, far, 0, residual)
        real[GX, lane], real[GY, lane], real[GZ, lane], real[TX, lane], real[TY, lane], real[TZ, lane] = gx, gy, gz, tx, ty, tz
        real[D, lane], real[RESIDUAL, lane], real[BEST, lane] = d, residual, residual
        count[DONE, lane], count[FAR, lane], count[RESTARTED, lane], count[GOING, lane] = 0, far, 0, 1
    for i in range(one.shape[0]):  # (the start pose is the best so far)
        for a in range(3):
            local[i, a, lane] = best[i, a, lane] = one[i, a]
    return b


@kernel
def solve_span(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change, lo,
               hi):
    """Chains lo..hi - 1 of ``solve_chains`` (one thread's share; the arguments are its, with
    ``tolerance`` the final one), each prepared in the thread's scratch: in ``LANES`` lanes where
    there are at least ``LANE_SPAN`` of them, else two at a time (``_span_in_pairs``). Either
    way each chain's solve is ``solve_chain``'s, bit for bit."""
    if hi - lo >= LANE_SPAN:
        _span_in_lanes(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change,
                       lo, hi)
    else:
        _span_in_pairs(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change,
                       lo, hi)


@kernel
def _span_in_pairs(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change,
                   lo, hi):
    """``solve_span``, two chains at a time (``solve_pair``: along a path, each pair step by step);
    an odd one out alone."""
    n = positions.shape[1]
    scratch = np.empty((5, n, 3))
    local, best, other, other_best, turned = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    bones = np.empty((2, n - 1))
    lengths, other_lengths = bones[0], bones[1]
    b = lo
    while b < hi:
        code, scale, reach = prepare.chain(local, lengths, positions, targets, poles, b)
        status[b] = code
        c = b + 1
        if code != prepare.READY:
            b = c
            continue
        other_scale, other_reach = 1.0, 0.0
        while c < hi:  # its partner: the next chain that is ready
            code, other_scale, other_reach = prepare.chain(other, other_lengths, positions, targets, poles, c)
            status[c] = code
            if code == prepare.READY:
                break
            c += 1
        bx, by, bz = positions[b, 0, 0], positions[b, 0, 1], positions[b, 0, 2]
        tol, change = tolerance / scale, min_change / scale
        for f in range(targets.shape[0]):  # a path: each step from the last one's solution
            tx, ty, tz = targets[f, b, 0], targets[f, b, 1], targets[f, b, 2]
            gx, gy, gz, far, _ = prepare.goal(tx, ty, tz, bx, by, bz, scale, reach)
            if c < hi:
                ux, uy, uz = positions[c, 0, 0], positions[c, 0, 1], positions[c, 0, 2]
                ox, oy, oz = targets[f, c, 0], targets[f, c, 1], targets[f, c, 2]
                hx, hy, hz, other_far, _ = prepare.goal(ox, oy, oz, ux, uy, uz, other_scale, other_reach)
                it, res, other_it, other_res = solve_pair(local, best, lengths, reach, gx, gy, gz, tol, change, other,
                                                          other_best, other_lengths, other_reach, hx, hy, hz,
                                                          tolerance / other_scale, min_change / other_scale, max_iterations)
                _settle(points, iterations, residuals, positions, poles, f, c, other, turned, other_scale, other_reach, ox, oy,
                        oz, other_far, other_it, other_res)
            else:
                it, res = solve_chain(local, best, lengths, reach, gx, gy, gz, tol, max_iterations, change)
            _settle(points, iterations, residuals, positions, poles, f, b, local, turned, scale, reach, tx, ty, tz, far, it, res)
        b = c + 1


@kernel
def longest(positions, targets, poles, lo, hi):
    """The length of the longest of chains lo..hi - 1 of ``positions`` that ``prepare.chain``
    finds READY (the arguments are ``solve_chains``'s), in the positions' units; 0 for none."""
    local = np.empty(positions.shape[1:])
    lengths = np.empty(positions.shape[1] - 1)
    most = 0.0
    for b in range(lo, hi):
        code, scale, reach = prepare.chain(local, lengths, positions, targets, poles, b)
        if code == prepare.READY:
            most = max(most, reach * scale)
    return most


@kernel
def solve_few(points, iterations, residuals, status, positions, targets, poles, tolerance, of_reach, max_iterations, min_change):
    """``solve_chains`` on the calling thread (for a few solves, where starting the thread pool
    costs more than the solves)."""
    if of_reach > 0.0:
        tolerance += of_reach * longest(positions, targets, poles, 0, positions.shape[0])
    solve_span(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change, 0,
               positions.shape[0])
    return tolerance


@kernel(parallel=True)
def solve_chains(points, iterations, residuals, status, positions, targets, poles, tolerance, of_reach, max_iterations,
                 min_change):
    """Solve B chains, each along a path of F targets (F = 1: independent problems), every step
    warm-started from the last one's solution, prepared as ``kernels.prepare`` says, in up to 64
    spans over the threads (``solve_span``: two chains at a time); returns the tolerance used.

    points: (F, B, n, 3) out. iterations: (F, B) int out. residuals: (F, B) out, the end
    effector's distance to its target (for an unreachable target: distance minus reach).
    status: (B,) int out, each chain's ``prepare`` status (a chain not READY is not solved).
    positions: (B, n, 3) start poses, joint 0 the fixed base. targets: (F, B, 3). poles: (F, B,
    3), points each solution's middle joint turns towards (``turn_to_pole``), or (0, B, 3) for
    none. The tolerance is ``tolerance`` plus ``of_reach`` times the longest chain's length;
    tolerance and min_change in the positions' units.
    """
    n_chains = positions.shape[0]
    n_blocks = prepare.spans(n_chains)
    if of_reach > 0.0:
        most = np.zeros(n_blocks)
        for block in prange(n_blocks):
            most[block] = longest(positions, targets, poles, block * n_chains // n_blocks, (block + 1) * n_chains // n_blocks)
        tolerance += of_reach * (most.max() if n_blocks else 0.0)
    for block in prange(n_blocks):
        solve_span(points, iterations, residuals, status, positions, targets, poles, tolerance, max_iterations, min_change,
                   block * n_chains // n_blocks, (block + 1) * n_chains // n_blocks)
    return tolerance
