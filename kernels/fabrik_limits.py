"""FABRIK on single chains with joint limits (paper section 4.3; thesis Algs. 4.2-4.4).

Bone k runs from ``p[k]`` to ``p[k+1]``; joint k limits it relative to bone k-1 (joint 0 relative
to a fixed frame). The solver carries a *frame* per bone (three orthonormal axes, z along the
bone), not only points, because a limit is a statement about orientations:

- the *limit frame* of joint k is the frame of bone k-1 times the fixed offset between the two
  bones' frames in the start pose (joint 0: its start frame, fixed). Its z is the neutral direction;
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

Backward pass (base outward), at each joint: if the joint is a hinge, first turn the *parent*
bone about itself, within the parent joint's twist limit, so the hinge plane contains the wanted
direction (an elbow reaches sideways by a shoulder twist, as real arms do); then clamp the swing,
place the point, and carry the bone's frame from the previous iteration onto the new direction,
clamping its twist. Every returned pose satisfies every limit.

Forward pass: odd iterations anticipate the cones (bone i kept within the mirrored cone of joint
i+1 around bone i+1), even ones are plain FABRIK. Either alone stalls on some problems (the
anticipating pass can lock chains whose every joint sits on its cone's edge; the plain one lets
the two passes undo each other); alternating measured best on admissible targets (bench
test_arm_*, tests/test_fabrik_limits.py): 45-degree cones 100 %, a hinged elbow with a free
shoulder 99 %, a full arm (cone, hinge, two-axis wrist) about 60 % in 50 iterations, 86 % in 500.

Twist about a bone does not move points, so a solution is the points and, per bone, its twist
relative to the plain swing from its start direction; ``kernels.pose`` turns both into rotations.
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
# bounds columns: swing (4: cone angles, or hinge min, max), then twist min, max
TWIST_MIN = 4
TWIST_MAX = 5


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
def _clamp_in_frame(frame, vx, vy, vz, kind, bounds):
    """World direction ``v`` limited in ``frame`` (3, 3), axes as columns: ``frame @ limit(frame.T @ v)``."""
    lx = vx * frame[0, 0] + vy * frame[1, 0] + vz * frame[2, 0]
    ly = vx * frame[0, 1] + vy * frame[1, 1] + vz * frame[2, 1]
    lz = vx * frame[0, 2] + vy * frame[1, 2] + vz * frame[2, 2]
    lx, ly, lz = limit_direction(lx, ly, lz, kind, bounds)
    return (lx * frame[0, 0] + ly * frame[0, 1] + lz * frame[0, 2],
            lx * frame[1, 0] + ly * frame[1, 1] + lz * frame[1, 2],
            lx * frame[2, 0] + ly * frame[2, 1] + lz * frame[2, 2])


@kernel
def _matmul(out, a, b):
    """out = a @ b for 3x3 arrays (out must not alias a or b)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@kernel
def _matmul_at_b(out, a, b):
    """out = a.T @ b for 3x3 arrays."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[0, i] * b[0, j] + a[1, i] * b[1, j] + a[2, i] * b[2, j]


@kernel
def _swung(out, frame, vx, vy, vz):
    """out = the frame turned by the shortest arc from its z axis onto direction ``v``."""
    q = swing(frame[0, 2], frame[1, 2], frame[2, 2], vx, vy, vz)
    for c in range(3):
        out[0, c], out[1, c], out[2, c] = quat_rotate(q[0], q[1], q[2], q[3], frame[0, c], frame[1, c], frame[2, c])


@kernel
def _twisted(out, frame, tau):
    """out = frame @ Rz(tau): the frame turned by ``tau`` about its own z axis."""
    c, s = math.cos(tau), math.sin(tau)
    for r in range(3):
        x, y = frame[r, 0], frame[r, 1]
        out[r, 0] = x * c + y * s
        out[r, 1] = -x * s + y * c
        out[r, 2] = frame[r, 2]


@kernel
def _twist_between(a, b):
    """Angle about their shared z axis from frame ``a`` to frame ``b``."""
    return math.atan2(a[0, 1] * b[0, 0] + a[1, 1] * b[1, 0] + a[2, 1] * b[2, 0],
                      a[0, 0] * b[0, 0] + a[1, 0] * b[1, 0] + a[2, 0] * b[2, 0])


@kernel
def _hinge_twist(untwisted, offset, vx, vy, vz, current, lo, hi, alpha_lo, alpha_hi):
    """Twist of the parent bone (from its untwisted frame) that puts direction ``v`` in the hinge
    plane. The hinge frame is ``parent frame @ offset`` (normal: its x). Of the two solutions,
    clamped to the parent's twist range ``[lo, hi]``, the one whose hinge angle falls in
    ``[alpha_lo, alpha_hi]`` (the elbow bends the way it can), then the one nearest ``current``."""
    wx = untwisted[0, 0] * vx + untwisted[1, 0] * vy + untwisted[2, 0] * vz
    wy = untwisted[0, 1] * vx + untwisted[1, 1] * vy + untwisted[2, 1] * vz
    wz = untwisted[0, 2] * vx + untwisted[1, 2] * vy + untwisted[2, 2] * vz
    # In the parent frame twisted by tau, w becomes Rz(-tau) w; the hinge normal is offset[:, 0].
    # normal . Rz(-tau) w = A cos tau + B sin tau + C.
    a = offset[0, 0] * wx + offset[1, 0] * wy
    b = offset[0, 0] * wy - offset[1, 0] * wx
    c = offset[2, 0] * wz
    r = math.hypot(a, b)
    if r < 1e-12:
        return current
    base = math.atan2(b, a)
    spread = math.acos(min(1.0, max(-1.0, -c / r)))
    best, best_cost = current, 1e300
    for tau in (base + spread, base - spread):
        tau = tau - 2.0 * math.pi * math.floor((tau - current) / (2.0 * math.pi) + 0.5)
        tau = min(max(tau, lo), hi)
        ct, st = math.cos(tau), math.sin(tau)
        px, py = wx * ct + wy * st, -wx * st + wy * ct  # w in the twisted parent frame
        ly = offset[0, 1] * px + offset[1, 1] * py + offset[2, 1] * wz
        lz = offset[0, 2] * px + offset[1, 2] * py + offset[2, 2] * wz
        alpha = math.atan2(-ly, lz)
        cost = abs(tau - current) + 100.0 * max(alpha_lo - alpha, alpha - alpha_hi, 0.0)
        if cost < best_cost:
            best, best_cost = tau, cost
    return best


@kernel
def _backward_limited(points, twists, bone, untwisted, scratch, lengths, frames, offsets, kinds, bounds, bx, by, bz):
    """Backward pass from the base: swing and twist limits per joint, bone frames carried.

    bone: (n - 1, 3, 3) each bone's frame, in: from the previous iteration, out: this one's.
    untwisted: (n - 1, 3, 3) scratch out: each bone's limit frame swung onto it. twists: (n - 1,)
    out: each bone's twist against its untwisted frame. scratch: (3, 3, 3). offsets:
    (n - 1, 3, 3) fixed ``frames[k-1].T @ frames[k]``.
    """
    n = points.shape[0]
    points[0, 0], points[0, 1], points[0, 2] = bx, by, bz
    limit = scratch[0]
    moved = scratch[1]
    for k in range(n - 1):
        vx, vy, vz = points[k + 1, 0] - points[k, 0], points[k + 1, 1] - points[k, 1], points[k + 1, 2] - points[k, 2]
        r = math.sqrt(vx * vx + vy * vy + vz * vz)
        if r < 1e-12:
            vx, vy, vz, r = bone[k, 0, 2], bone[k, 1, 2], bone[k, 2, 2], 1.0
        vx, vy, vz = vx / r, vy / r, vz / r
        if k == 0:
            limit[:] = frames[0]
        else:
            if kinds[k] == HINGE:  # turn the parent bone so the hinge plane holds v
                tau = _hinge_twist(untwisted[k - 1], offsets[k], vx, vy, vz, twists[k - 1],
                                   bounds[k - 1, TWIST_MIN], bounds[k - 1, TWIST_MAX], bounds[k, 0], bounds[k, 1])
                twists[k - 1] = tau
                _twisted(bone[k - 1], untwisted[k - 1], tau)
            _matmul(limit, bone[k - 1], offsets[k])
        vx, vy, vz = _clamp_in_frame(limit, vx, vy, vz, kinds[k], bounds[k])
        points[k + 1, 0] = points[k, 0] + lengths[k] * vx
        points[k + 1, 1] = points[k, 1] + lengths[k] * vy
        points[k + 1, 2] = points[k, 2] + lengths[k] * vz
        _swung(untwisted[k], limit, vx, vy, vz)
        _swung(moved, bone[k], vx, vy, vz)
        tau = _twist_between(untwisted[k], moved)
        tau = min(max(tau, bounds[k, TWIST_MIN]), bounds[k, TWIST_MAX])
        twists[k] = tau
        _twisted(bone[k], untwisted[k], tau)


@kernel
def _forward_limited(points, bone, scratch, offsets, lengths, kinds, bounds, tx, ty, tz):
    """Forward pass from the target, each cone anticipated: joint i+1's cone bounds bone i+1 around
    bone i, so bone i is kept within the mirrored cone around bone i+1 (in bone i's last frame
    swung onto bone i+1). An approximation: the backward pass is the one that enforces.
    scratch: (3, 3, 3)."""
    n = points.shape[0]
    points[n - 1, 0], points[n - 1, 1], points[n - 1, 2] = tx, ty, tz
    limit = scratch[0]
    frame = scratch[1]
    mirrored = scratch[2].reshape(9)  # the first four: the cone's angles, mirrored
    for i in range(n - 2, -1, -1):
        _place(points, i, i + 1, lengths[i])
        j = i + 1
        if j > n - 2 or kinds[j] != CONE:  # hinges are served by the backward pass's parent twist
            continue
        ux, uy, uz = points[j + 1, 0] - points[j, 0], points[j + 1, 1] - points[j, 1], points[j + 1, 2] - points[j, 2]
        r = math.sqrt(ux * ux + uy * uy + uz * uz)
        if r < 1e-12:
            continue
        _matmul(limit, bone[i], offsets[j])
        _swung(frame, limit, ux / r, uy / r, uz / r)
        dx, dy, dz = points[j, 0] - points[i, 0], points[j, 1] - points[i, 1], points[j, 2] - points[i, 2]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        mirrored[0], mirrored[1], mirrored[2], mirrored[3] = bounds[j, 2], bounds[j, 3], bounds[j, 0], bounds[j, 1]
        dx, dy, dz = _clamp_in_frame(frame, dx / r, dy / r, dz / r, CONE, mirrored)
        points[i, 0] = points[j, 0] - lengths[i] * dx
        points[i, 1] = points[j, 1] - lengths[i] * dy
        points[i, 2] = points[j, 2] - lengths[i] * dz


@kernel
def solve_chain_limited(points, twists, best, best_bone, bone, untwisted, offsets, state, scratch, lengths, frames, kinds,
                        bounds, tx, ty, tz, tolerance, max_iterations, min_change):
    """Solve one limited chain in place.

    points: (n, 3) start pose in, solution out. twists: (n - 1,) out, each bone's turn about
    itself beyond the shortest swing from its start direction. Scratch: best (n, 3); best_bone,
    bone, untwisted, offsets (n - 1, 3, 3); state (n - 1,); scratch (3, 3, 3). lengths: (n - 1,). frames: (n - 1,
    3, 3) each joint's limit frame in the start pose (axes as columns, z along its bone: it is
    also the bone's start frame). kinds: (n - 1,). bounds: (n - 1, 6) radians.
    Returns ``(iterations, residual)``. The first backward pass makes the start pose admissible.
    """
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    for k in range(n - 1):
        bone[k] = frames[k]
        state[k] = 0.0
        if k > 0:
            _matmul_at_b(offsets[k], frames[k - 1], frames[k])
    _backward_limited(points, state, bone, untwisted, scratch, lengths, frames, offsets, kinds, bounds, bx, by, bz)
    residual = _distance(points, n - 1, tx, ty, tz)
    _copy(best, points)
    best_bone[:] = bone
    best_residual = residual
    iterations = 0
    while iterations < max_iterations and best_residual > tolerance:
        iterations += 1
        if iterations % 2 == 1:
            _forward_limited(points, bone, scratch, offsets, lengths, kinds, bounds, tx, ty, tz)
        else:
            points[n - 1, 0], points[n - 1, 1], points[n - 1, 2] = tx, ty, tz
            for i in range(n - 2, -1, -1):
                _place(points, i, i + 1, lengths[i])
        _backward_limited(points, state, bone, untwisted, scratch, lengths, frames, offsets, kinds, bounds, bx, by, bz)
        new = _distance(points, n - 1, tx, ty, tz)
        if new < best_residual:
            _copy(best, points)
            best_bone[:] = bone
            best_residual = new
        if abs(residual - new) < min_change:
            break
        residual = new
    _copy(points, best)
    for k in range(n - 1):  # twist against the shortest swing from the start frame
        _swung(untwisted[k], frames[k], best_bone[k, 0, 2], best_bone[k, 1, 2], best_bone[k, 2, 2])
        twists[k] = _twist_between(untwisted[k], best_bone[k])
    return iterations, best_residual


@kernel(parallel=True)
def solve_chains_limited(points, twists, iterations, residuals, start, lengths, frames, kinds, bounds, targets,
                         tolerance, max_iterations, min_change):
    """Solve B limited chains. points: (B, n, 3) out. twists: (B, n - 1) out (see
    solve_chain_limited). iterations, residuals: (B,) out. start: (B, n, 3). lengths: (B, n - 1).
    frames: (B, n - 1, 3, 3). kinds: (n - 1,) int. bounds: (n - 1, 6) radians. targets: (B, 3)."""
    n_chains, n = start.shape[0], start.shape[1]
    n_blocks = min(n_chains, 64)
    for block in prange(n_blocks):
        best = np.empty((n, 3))
        mats = np.empty((4, n - 1, 3, 3))
        state = np.empty(n - 1)
        scratch = np.empty((3, 3, 3))
        for b in range(block * n_chains // n_blocks, (block + 1) * n_chains // n_blocks):
            _copy(points[b], start[b])
            it, res = solve_chain_limited(points[b], twists[b], best, mats[0], mats[1], mats[2], mats[3], state, scratch,
                                          lengths[b], frames[b], kinds, bounds, targets[b, 0], targets[b, 1],
                                          targets[b, 2], tolerance, max_iterations, min_change)
            iterations[b] = it
            residuals[b] = res
