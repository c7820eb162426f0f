"""The pelvis's carry and the edit's timing: how fast points travel, how far a shoulder falls short of a goal,
where the trunk's lean takes it, the carry smoothed over frames; each numpy's or scipy's numbers to the bit,
in one pass."""

import math

from .jit import exact_kernel, kernel


@exact_kernel
def travel_steps(speed, accel, path, k, h, h2):
    """speed (F - k,): the length of each step of ``path`` (F, 3) from frame f to f + k over
    ``h`` (seconds); accel (F - 2k,): of each second difference (f + 2k) - 2 (f + k) + f over ``h2``.
    IEEE-exact: numpy's arithmetic (each square summed x, y, z in order)."""
    for f in range(speed.shape[0]):
        x = path[f + k, 0] - path[f, 0]
        y = path[f + k, 1] - path[f, 1]
        z = path[f + k, 2] - path[f, 2]
        speed[f] = math.sqrt((x * x + y * y) + z * z) / h
    for f in range(accel.shape[0]):
        x = (path[f + 2 * k, 0] - 2.0 * path[f + k, 0]) + path[f, 0]
        y = (path[f + 2 * k, 1] - 2.0 * path[f + k, 1]) + path[f, 1]
        z = (path[f + 2 * k, 2] - 2.0 * path[f + k, 2]) + path[f, 2]
        accel[f] = math.sqrt((x * x + y * y) + z * z) / h2


@exact_kernel
def shortfall(out, ahead, reach, axis, sign):
    """out (N, 3): how far towards each point ``ahead`` (N, 3) a shoulder must go to bring it
    within ``reach``, never along up (``sign`` times unit vector ``axis``): ``mocap.edit.reach._shortfall``'s
    numbers to the bit (numpy's: lengths summed (x^2 + z^2) + y^2, as einsum does, and scaled where
    the squares overflow; ``out @ up`` from 0.0; ``np.maximum`` giving its second argument on a tie)."""
    ux, uy, uz = (sign if axis == 0 else 0.0), (sign if axis == 1 else 0.0), (sign if axis == 2 else 0.0)
    for n in range(ahead.shape[0]):
        x, y, z = ahead[n, 0], ahead[n, 1], ahead[n, 2]
        dist = math.sqrt((x * x + z * z) + y * y)
        if math.isinf(dist) and math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            top = max(abs(x), abs(y), abs(z))
            a, b, c = x / top, y / top, z / top
            dist = top * math.sqrt((a * a + c * c) + b * b)
        d = dist - reach
        s = (d if d > 0.0 or d != d else 0.0) / (dist if dist > 1e-300 or dist != dist else 1e-300)
        ox, oy, oz = x * s, y * s, z * s
        along = ((0.0 + ox * ux) + oy * uy) + oz * uz
        lift = along if along > 0.0 or along != along else 0.0
        out[n, 0], out[n, 1], out[n, 2] = ox - lift * ux, oy - lift * uy, oz - lift * uz


@exact_kernel
def smooth_nearest(out, v, weights):
    """out (N, C): each column of ``v`` (N, C) correlated with symmetric ``weights`` (2r + 1,), the
    edges extended by their end values: ``scipy.ndimage.correlate1d``'s ``mode="nearest"`` to the
    bit (the centre's product, then each pair of mirrored samples summed and weighted, outermost first)."""
    n, r = v.shape[0], weights.shape[0] // 2
    for c in range(v.shape[1]):
        for i in range(n):
            acc = v[i, c] * weights[r]
            for j in range(-r, 0):
                acc += (v[min(max(i + j, 0), n - 1), c] + v[min(max(i - j, 0), n - 1), c]) * weights[r + j]
            out[i, c] = acc


@exact_kernel
def peak_relative_step(positions, joint, base, first):
    """The longest step from one frame to the next, frames ``first`` on, of joint ``joint``'s
    position from joint ``base``'s (columns of ``positions`` (F, K, 3)), 0.0 where there is none, NaN
    where one is: ``mocap.arrays.norms(np.diff(p[:, joint] - p[:, base], axis=0))[first:].max(initial=0.0)``."""
    peak = 0.0
    for f in range(first, positions.shape[0] - 1):
        x = (positions[f + 1, joint, 0] - positions[f + 1, base, 0]) - (positions[f, joint, 0] - positions[f, base, 0])
        y = (positions[f + 1, joint, 1] - positions[f + 1, base, 1]) - (positions[f, joint, 1] - positions[f, base, 1])
        z = (positions[f + 1, joint, 2] - positions[f + 1, base, 2]) - (positions[f, joint, 2] - positions[f, base, 2])
        step = math.sqrt((x * x + z * z) + y * y)
        if math.isinf(step) and math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            top = max(abs(x), abs(y), abs(z))
            a, b, c = x / top, y / top, z / top
            step = top * math.sqrt((a * a + c * c) + b * b)
        if step != step:
            return step
        peak = max(peak, step)
    return peak


@kernel
def _cross(ax, ay, az, bx, by, bz):
    """``a x b`` as ``kernels.rotations.cross_rows`` rounds it (fast-math: its products may fuse), called
    from the exact kernels (not inlined: nothing around it fuses with it)."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@exact_kernel(inline=True)
def _length(x, y, z):
    """``mocap.arrays.norms`` of one vector: ``sqrt((x x + z z) + y y)``, scaled where the squares overflow."""
    size = math.sqrt((x * x + z * z) + y * y)
    if math.isinf(size) and math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
        top = max(abs(x), abs(y), abs(z))
        a, b, c = x / top, y / top, z / top
        size = top * math.sqrt((a * a + c * c) + b * b)
    return size


@exact_kernel(inline=True)
def _at_least(x, low):
    """``np.maximum(x, low)`` (NaN stays NaN)."""
    return x if x > low or x != x else low


@exact_kernel
def leaned_shoulder(out, positions, pivot, shoulder, goal, reach, max_lean):
    """out (N, 3): joint ``shoulder``'s position once the trunk leans about joint ``pivot`` (columns
    of ``positions`` (N, K, 3)) just enough to bring it within ``reach`` of ``goal`` (N, 3), at most
    ``max_lean`` radians: ``mocap.edit.reach.lean_towards``, then ``_leaned_shoulder``'s
    ``rotate_about``, numpy's numbers to the bit (lengths as ``norms``, einsum's dot products
    summed (x + z) + y, the crosses as ``mocap.rotations.cross``, libm's transcendentals)."""
    for n in range(out.shape[0]):
        px, py, pz = positions[n, pivot, 0], positions[n, pivot, 1], positions[n, pivot, 2]
        ax, ay, az = positions[n, shoulder, 0] - px, positions[n, shoulder, 1] - py, positions[n, shoulder, 2] - pz
        dx, dy, dz = goal[n, 0] - px, goal[n, 1] - py, goal[n, 2] - pz
        r, dist = _length(ax, ay, az), _length(dx, dy, dz)
        cx, cy, cz = _cross(ax, ay, az, dx, dy, dz)
        size = _length(cx, cy, cz)
        phi = math.atan2(size, (ax * dx + az * dz) + ay * dy)
        kappa = ((r * r + dist * dist) - reach * reach) / _at_least(2.0 * r * dist, 1e-300)
        if kappa != kappa:
            theta = kappa
        elif kappa <= math.cos(phi):
            theta = 0.0
        elif kappa >= 1.0:
            theta = phi
        else:
            theta = phi - math.acos(min(max(kappa, -1.0), 1.0))
        theta = theta if theta < max_lean or theta != theta else max_lean
        s = _at_least(size, 1e-300)
        lx, ly, lz = cx / s * theta, cy / s * theta, cz / s * theta  # the lean, a rotation vector
        angle = _length(lx, ly, lz)
        g = _at_least(angle, 1e-300)
        ux, uy, uz = lx / g, ly / g, lz / g
        c, sine = math.cos(angle), math.sin(angle)
        kx, ky, kz = _cross(ux, uy, uz, ax, ay, az)
        dot = (ux * ax + uz * az) + uy * ay
        w = 1.0 - c
        out[n, 0] = px + ((ax * c + kx * sine) + (ux * dot) * w)
        out[n, 1] = py + ((ay * c + ky * sine) + (uy * dot) * w)
        out[n, 2] = pz + ((az * c + kz * sine) + (uz * dot) * w)
