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
"""

import math

import numpy as np

from kernels.jit import kernel, prange

_TINY = 1e-12


@kernel
def _place(points, i, j, length):
    """Move ``points[i]`` onto the segment towards ``points[j]`` at distance ``length`` from it.

    Coincident points (no direction) keep their offset direction from the previous bone, or +x.
    """
    dx = points[i, 0] - points[j, 0]
    dy = points[i, 1] - points[j, 1]
    dz = points[i, 2] - points[j, 2]
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r < _TINY:
        dx, dy, dz, r = 1.0, 0.0, 0.0, 1.0
    s = length / r
    points[i, 0] = points[j, 0] + dx * s
    points[i, 1] = points[j, 1] + dy * s
    points[i, 2] = points[j, 2] + dz * s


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
def _bent_end(lengths, phi):
    """End of a planar chain starting along +x whose every bone turns by ``phi``: ``(x, y)``."""
    x = 0.0
    y = 0.0
    for k in range(lengths.shape[0]):
        x += lengths[k] * math.cos(k * phi)
        y += lengths[k] * math.sin(k * phi)
    return x, y


@kernel
def _restart_bent(points, lengths, tx, ty, tz, d):
    """Overwrite ``points`` with the chain bent uniformly so that its end lies on the target.

    The bend is in the plane of the base-target line and the current pose's farthest point off
    that line (or any plane if the pose is on it). ``d`` is the base-target distance (> 0).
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
    # Bisection on phi in [0, 2 pi / n]: the end-to-end distance falls from the reach to ~0.
    lo, hi = 0.0, 2.0 * math.pi / (n - 1)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        ex, ey = _bent_end(lengths, mid)
        if math.sqrt(ex * ex + ey * ey) > d:
            lo = mid
        else:
            hi = mid
    phi = 0.5 * (lo + hi)
    ex, ey = _bent_end(lengths, phi)
    rot = -math.atan2(ey, ex)  # turn the bent chain so its end lies on +x (the target line)
    x, y = 0.0, 0.0
    for k in range(n - 1):
        x += lengths[k] * math.cos(k * phi + rot)
        y += lengths[k] * math.sin(k * phi + rot)
        points[k + 1, 0] = bx + x * ux + y * vx
        points[k + 1, 1] = by + x * uy + y * vy
        points[k + 1, 2] = bz + x * uz + y * vz


@kernel
def _unbend_singular(points, lengths, tx, ty, tz, d):
    """If the chain is straight and the target on its line, bend it slightly off the line."""
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    ux, uy, uz = (tx - bx) / d, (ty - by) / d, (tz - bz) / d
    for i in range(1, n):
        wx, wy, wz = points[i, 0] - bx, points[i, 1] - by, points[i, 2] - bz
        a = wx * ux + wy * uy + wz * uz
        off = (wx - a * ux) ** 2 + (wy - a * uy) ** 2 + (wz - a * uz) ** 2
        if off > 1e-18 * (a * a + 1e-300):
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


@kernel
def solve_chain(points, best, lengths, tx, ty, tz, tolerance, max_iterations, min_change):
    """Solve one chain in place.

    points: (n, 3) start pose in, solution out. best: (n, 3) scratch. lengths: (n - 1,) bone
    lengths. ``(tx, ty, tz)``: target. Returns ``(iterations, residual)``, the residual being the
    end effector's distance to the target (for an unreachable target: distance minus reach).
    """
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    reach = 0.0
    for k in range(n - 1):
        reach += lengths[k]
    d = math.sqrt((tx - bx) ** 2 + (ty - by) ** 2 + (tz - bz) ** 2)
    if d >= reach:  # unreachable: straight toward the target
        if d > _TINY:
            for i in range(n - 1):
                s = lengths[i] / d
                points[i + 1, 0] = points[i, 0] + (tx - bx) * s
                points[i + 1, 1] = points[i, 1] + (ty - by) * s
                points[i + 1, 2] = points[i, 2] + (tz - bz) * s
        return 0, _distance(points, n - 1, tx, ty, tz)
    residual = _distance(points, n - 1, tx, ty, tz)
    if residual <= tolerance:
        return 0, residual
    if d > _TINY:
        _unbend_singular(points, lengths, tx, ty, tz, d)
    best[:] = points
    best_residual = residual
    iterations = 0
    restarted = False
    while iterations < max_iterations and best_residual > tolerance:
        iterations += 1
        points[n - 1, 0], points[n - 1, 1], points[n - 1, 2] = tx, ty, tz
        for i in range(n - 2, -1, -1):
            _place(points, i, i + 1, lengths[i])
        points[0, 0], points[0, 1], points[0, 2] = bx, by, bz
        for i in range(n - 1):
            _place(points, i + 1, i, lengths[i])
        new = _distance(points, n - 1, tx, ty, tz)
        if new < best_residual:
            best[:] = points
            best_residual = new
        if new <= tolerance:
            break
        rate = new / residual
        slow = residual - new < min_change or rate >= 1.0 or (
            iterations >= 2 and math.log(tolerance / new) / math.log(rate) > max_iterations - iterations)
        residual = new
        if slow:
            if restarted or d <= _TINY:
                break
            # Too slow to arrive: restart from the exact bent pose (see the module docstring).
            _restart_bent(points, lengths, tx, ty, tz, d)
            restarted = True
            residual = _distance(points, n - 1, tx, ty, tz)
            if residual < best_residual:
                best[:] = points
                best_residual = residual
    points[:] = best
    return iterations, best_residual


@kernel(parallel=True)
def solve_chains(points, iterations, residuals, start, lengths, targets, tolerance, max_iterations, min_change):
    """Solve B independent chains.

    points: (B, n, 3) out. iterations: (B,) int out. residuals: (B,) out. start: (B, n, 3) start
    poses. lengths: (B, n - 1). targets: (B, 3). Scalars in the chains' units.
    """
    for b in prange(start.shape[0]):
        best = np.empty_like(start[b])
        points[b] = start[b]
        it, res = solve_chain(points[b], best, lengths[b], targets[b, 0], targets[b, 1], targets[b, 2],
                              tolerance, max_iterations, min_change)
        iterations[b] = it
        residuals[b] = res


@kernel(parallel=True)
def follow_paths(points, iterations, residuals, start, lengths, targets, tolerance, max_iterations, min_change):
    """B chains each following a path of F targets, every step warm-started from the previous one.

    points: (F, B, n, 3) out. iterations, residuals: (F, B) out. start: (B, n, 3). lengths:
    (B, n - 1). targets: (F, B, 3).
    """
    for b in prange(start.shape[0]):
        best = np.empty_like(start[b])
        current = start[b].copy()
        for f in range(targets.shape[0]):
            it, res = solve_chain(current, best, lengths[b], targets[f, b, 0], targets[f, b, 1], targets[f, b, 2],
                                  tolerance, max_iterations, min_change)
            points[f, b] = current
            iterations[f, b] = it
            residuals[f, b] = res
