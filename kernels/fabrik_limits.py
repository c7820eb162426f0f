"""FABRIK on single chains with joint limits (paper section 4.3; thesis Algs. 4.2-4.4).

Each joint k of a chain (the start of bone k, from ``p[k]`` to ``p[k+1]``) may limit the
direction of its bone in a *limit frame*: three orthonormal axes whose z is the neutral bone
direction. The frame is given for the start pose and travels with the parent bone: it is turned
by the same swing that turns bone k-1 from its start direction to its current one (so it keeps
the capture's twist); joint 0's frame is fixed. Limits, in radians:

- ``FREE``: a ball joint without limit;
- ``CONE``: an irregular cone of four angles ``(+x, +y, -x, -y)`` from z: the bone's tilt
  ``phi (cos a, sin a)`` (angle ``phi`` from z towards azimuth ``a``) must lie inside the
  ellipse of the quadrant's two angles. Tilt space is the swing's exponential map, so equal
  angles give a circle, unequal ones an ellipse, and angles past 90 degrees (even up to 180)
  need no special case; a bone outside moves to the nearest point of the quadrant's ellipse
  (Eberly's robust bisection for the point-ellipse distance); zero-width angles pin it;
- ``HINGE``: one axis, the frame's x: the bone stays in the frame's y-z plane at an angle
  ``alpha`` about x from z within ``[min, max]`` (knee, elbow). A two-axis joint (wrist, ankle)
  is a cone, its twist kept by the frame transport.

The limits are enforced in the backward pass, base outward, each bone against its parent's
final position: every returned pose satisfies every limit. The forward pass anticipates them
(each bone turned so the next joint's limit roughly holds), which is what lets the two passes
agree instead of undoing each other.

Known gap: convergence under tight limits is linear and slow (a two-bone chain in 45-degree
cones gains about 30% per iteration; an arm with a hinged elbow reaches only a minority of its
admissible targets within 50 iterations). Limits are never violated, and the best pose is kept.
"""

import math

import numpy as np

from kernels.fabrik import _copy, _distance, _place
from kernels.jit import kernel, prange
from kernels.pose import swing
from kernels.rotations import quat_rotate

FREE = 0
CONE = 1
HINGE = 2


@kernel
def _ellipse_nearest(u, v, a, b):
    """Nearest point of the ellipse ``(x/a)^2 + (y/b)^2 = 1`` to ``(u, v)``, both >= 0, outside.

    Newton on the Lagrange parameter (Eberly's formulation); degenerate axes (0) clamp to the
    segment.
    """
    if a <= 1e-12:
        return 0.0, min(v, b)
    if b <= 1e-12:
        return min(u, a), 0.0
    # The nearest point is (a^2 u / (t + a^2), b^2 v / (t + b^2)) for the root t >= 0 of
    # F(t) = (a u / (t + a^2))^2 + (b v / (t + b^2))^2 - 1, convex and decreasing there with
    # F(0) > 0 outside the ellipse: Newton from 0 climbs to the root without overshooting.
    t = 0.0
    for _ in range(40):
        x = a * u / (t + a * a)
        y = b * v / (t + b * b)
        f = x * x + y * y - 1.0
        if f <= 1e-15:
            break
        slope = -2.0 * (x * x / (t + a * a) + y * y / (t + b * b))
        t -= f / slope
    return a * a * u / (t + a * a), b * b * v / (t + b * b)


@kernel
def limit_direction(lx, ly, lz, kind, bounds):
    """The allowed unit direction nearest to ``l`` (unit, in the limit frame)."""
    if kind == CONE:
        phi = math.atan2(math.sqrt(lx * lx + ly * ly), lz)
        az = math.atan2(ly, lx)
        tx, ty = phi * math.cos(az), phi * math.sin(az)
        a = bounds[0] if tx >= 0.0 else bounds[2]
        b = bounds[1] if ty >= 0.0 else bounds[3]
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
    if kind == HINGE:
        alpha = math.atan2(-ly, lz)
        if math.sqrt(ly * ly + lz * lz) < 1e-12:  # along the axis: take the nearer end
            alpha = bounds[0] if abs(bounds[0]) < abs(bounds[1]) else bounds[1]
        alpha = min(max(alpha, bounds[0]), bounds[1])
        return 0.0, -math.sin(alpha), math.cos(alpha)
    return lx, ly, lz


@kernel
def _frame_axes(frame, q):
    """The three axes (columns) of ``frame (3, 3)`` turned by quaternion ``q``."""
    xx, xy, xz = quat_rotate(q[0], q[1], q[2], q[3], frame[0, 0], frame[1, 0], frame[2, 0])
    yx, yy, yz = quat_rotate(q[0], q[1], q[2], q[3], frame[0, 1], frame[1, 1], frame[2, 1])
    zx, zy, zz = quat_rotate(q[0], q[1], q[2], q[3], frame[0, 2], frame[1, 2], frame[2, 2])
    return xx, xy, xz, yx, yy, yz, zx, zy, zz


@kernel
def _backward_limited(points, start, lengths, frames, kinds, bounds, bx, by, bz):
    """Backward pass from the base with every bone limited in its transported frame."""
    n = points.shape[0]
    points[0, 0], points[0, 1], points[0, 2] = bx, by, bz
    for k in range(n - 1):
        if kinds[k] == FREE:
            _place(points, k + 1, k, lengths[k])
            continue
        q = (1.0, 0.0, 0.0, 0.0)
        if k > 0:
            q = swing(start[k, 0] - start[k - 1, 0], start[k, 1] - start[k - 1, 1], start[k, 2] - start[k - 1, 2],
                      points[k, 0] - points[k - 1, 0], points[k, 1] - points[k - 1, 1], points[k, 2] - points[k - 1, 2])
        xx, xy, xz, yx, yy, yz, zx, zy, zz = _frame_axes(frames[k], q)
        vx, vy, vz = points[k + 1, 0] - points[k, 0], points[k + 1, 1] - points[k, 1], points[k + 1, 2] - points[k, 2]
        r = math.sqrt(vx * vx + vy * vy + vz * vz)
        if r < 1e-12:
            vx, vy, vz, r = zx, zy, zz, 1.0
        vx, vy, vz = vx / r, vy / r, vz / r
        lx, ly, lz = limit_direction(vx * xx + vy * xy + vz * xz, vx * yx + vy * yy + vz * yz,
                                     vx * zx + vy * zy + vz * zz, kinds[k], bounds[k])
        points[k + 1, 0] = points[k, 0] + lengths[k] * (lx * xx + ly * yx + lz * zx)
        points[k + 1, 1] = points[k, 1] + lengths[k] * (lx * xy + ly * yy + lz * zy)
        points[k + 1, 2] = points[k, 2] + lengths[k] * (lx * xz + ly * yz + lz * zz)


@kernel
def _forward_limited(points, start, lengths, frames, kinds, bounds, tx, ty, tz):
    """Forward pass from the target; each bone is turned so that the next joint's limit holds
    (approximately: the exact check is the backward pass's).

    Placing bone i (p[i] from p[i+1]) fixes the frame of joint i+1, hence where bone i+1 (already
    placed, direction u) sits in it. If outside the limit, bone i turns by the rotation that takes
    the nearest allowed direction (in the start pose's frame) onto u.
    """
    n = points.shape[0]
    points[n - 1, 0], points[n - 1, 1], points[n - 1, 2] = tx, ty, tz
    for i in range(n - 2, -1, -1):
        _place(points, i, i + 1, lengths[i])
        j = i + 1
        if j > n - 2 or kinds[j] == FREE:
            continue
        ux, uy, uz = points[j + 1, 0] - points[j, 0], points[j + 1, 1] - points[j, 1], points[j + 1, 2] - points[j, 2]
        d0x, d0y, d0z = start[j, 0] - start[i, 0], start[j, 1] - start[i, 1], start[j, 2] - start[i, 2]
        q = swing(d0x, d0y, d0z, points[j, 0] - points[i, 0], points[j, 1] - points[i, 1], points[j, 2] - points[i, 2])
        xx, xy, xz, yx, yy, yz, zx, zy, zz = _frame_axes(frames[j], q)
        r = math.sqrt(ux * ux + uy * uy + uz * uz)
        if r < 1e-12:
            continue
        ux, uy, uz = ux / r, uy / r, uz / r
        lx, ly, lz = ux * xx + uy * xy + uz * xz, ux * yx + uy * yy + uz * yz, ux * zx + uy * zy + uz * zz
        mx, my, mz = limit_direction(lx, ly, lz, kinds[j], bounds[j])
        if mx == lx and my == ly and mz == lz:
            continue
        f = frames[j]
        wx = f[0, 0] * mx + f[0, 1] * my + f[0, 2] * mz
        wy = f[1, 0] * mx + f[1, 1] * my + f[1, 2] * mz
        wz = f[2, 0] * mx + f[2, 1] * my + f[2, 2] * mz
        sw = swing(wx, wy, wz, ux, uy, uz)
        dx, dy, dz = quat_rotate(sw[0], sw[1], sw[2], sw[3], d0x, d0y, d0z)
        dn = math.sqrt(dx * dx + dy * dy + dz * dz)
        points[i, 0] = points[j, 0] - lengths[i] * dx / dn
        points[i, 1] = points[j, 1] - lengths[i] * dy / dn
        points[i, 2] = points[j, 2] - lengths[i] * dz / dn


@kernel
def solve_chain_limited(points, best, start, lengths, frames, kinds, bounds, tx, ty, tz, tolerance, max_iterations,
                        min_change):
    """Solve one limited chain in place; see ``kernels.fabrik.solve_chain`` for the arguments.

    start: (n, 3) the start pose (the frames' pose). frames: (n - 1, 3, 3) limit frames of the
    start pose, axes as columns. kinds: (n - 1,). bounds: (n - 1, 4). The first backward pass
    makes the start pose itself admissible. Returns ``(iterations, residual)``.
    """
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    _backward_limited(points, start, lengths, frames, kinds, bounds, bx, by, bz)
    residual = _distance(points, n - 1, tx, ty, tz)
    _copy(best, points)
    best_residual = residual
    iterations = 0
    while iterations < max_iterations and best_residual > tolerance:
        iterations += 1
        _forward_limited(points, start, lengths, frames, kinds, bounds, tx, ty, tz)
        _backward_limited(points, start, lengths, frames, kinds, bounds, bx, by, bz)
        new = _distance(points, n - 1, tx, ty, tz)
        if new < best_residual:
            _copy(best, points)
            best_residual = new
        if abs(residual - new) < min_change:
            break
        residual = new
    _copy(points, best)
    return iterations, best_residual


@kernel(parallel=True)
def solve_chains_limited(points, iterations, residuals, start, lengths, frames, kinds, bounds, targets, tolerance,
                         max_iterations, min_change):
    """Solve B limited chains. points: (B, n, 3) out. iterations, residuals: (B,) out.
    start: (B, n, 3). lengths: (B, n - 1). frames: (B, n - 1, 3, 3). kinds: (n - 1,) int.
    bounds: (n - 1, 4) radians. targets: (B, 3)."""
    n_chains = start.shape[0]
    n_blocks = min(n_chains, 64)
    for block in prange(n_blocks):
        best = np.empty(start.shape[1:])
        for b in range(block * n_chains // n_blocks, (block + 1) * n_chains // n_blocks):
            _copy(points[b], start[b])
            it, res = solve_chain_limited(points[b], best, start[b], lengths[b], frames[b], kinds, bounds,
                                          targets[b, 0], targets[b, 1], targets[b, 2], tolerance, max_iterations,
                                          min_change)
            iterations[b] = it
            residuals[b] = res
