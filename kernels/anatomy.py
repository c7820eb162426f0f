"""Anatomical limit checks over frames (the conventions are ``mocap.anatomy``'s).

Positions and rotations are a pose's columns (N, K, 3) and (N, K, 4); joints are given as
columns. Angles in radians.
"""

import math

import numpy as np

from .jit import exact_kernel, kernel, prange
from .rotations import quat_rotate

DOWN, SIDEWAYS, FORWARD = 0, 1, 2  # a cone's neutral direction (``cone_outside``; mocap.anatomy.Neutral names them)
INSIDE = 1.0 - 1e-6  # a cone's test below this by a bound on the tilt is inside whatever the rounding (the test is 1)


@kernel(inline=True)
def _cone_out(positions, rotations, n, upper, lower, frame_joint, axes, side, neutral, bounds):
    """``cone_outside``'s test at frame ``n`` (its arguments; ``axes`` (3, 3), ``bounds`` (4,))."""
    dx = positions[n, lower, 0] - positions[n, upper, 0]
    dy = positions[n, lower, 1] - positions[n, upper, 1]
    dz = positions[n, lower, 2] - positions[n, upper, 2]
    q = rotations[n, frame_joint]
    lx, ly, lz = quat_rotate(q[0], -q[1], -q[2], -q[3], dx, dy, dz)  # into the joint's axes
    lateral = axes[0, 0] * lx + axes[1, 0] * ly + axes[2, 0] * lz
    up = axes[0, 1] * lx + axes[1, 1] * ly + axes[2, 1] * lz
    forward = axes[0, 2] * lx + axes[1, 2] * ly + axes[2, 2] * lz
    if neutral == DOWN:
        a, b, along = forward, side * lateral, -up
    elif neutral == SIDEWAYS:
        a, b, along = forward, up, side * lateral
    else:
        a, b, along = up, side * lateral, forward
    s = math.sqrt(a * a + b * b)
    if s < 1e-15 * math.sqrt(dx * dx + dy * dy + dz * dz):
        return along < 0.0 and min(bounds[0], bounds[1], bounds[2], bounds[3]) < math.pi  # on the axis: 0 or pi
    if along > 0.0:  # the tilt is at most s / along (atan x <= x): well inside the cone by that, no atan2 needed
        ra = a / (s * (bounds[0] if a >= 0.0 else bounds[2]))
        rb = b / (s * (bounds[1] if b >= 0.0 else bounds[3]))
        if (s / along) ** 2 * (ra * ra + rb * rb) <= INSIDE:
            return False
    phi = math.atan2(s, along)
    ta, tb = a / s * phi, b / s * phi
    la = bounds[0] if ta >= 0.0 else bounds[2]
    lb = bounds[1] if tb >= 0.0 else bounds[3]
    return (ta / la) ** 2 + (tb / lb) ** 2 > 1.0


@kernel(inline=True)
def _hinge_out(positions, n, a, b, c, lo, hi):
    """``hinge_outside``'s test at frame ``n``."""
    ux, uy, uz = positions[n, b, 0] - positions[n, a, 0], positions[n, b, 1] - positions[n, a, 1], positions[n, b, 2] - positions[n, a, 2]
    vx, vy, vz = positions[n, c, 0] - positions[n, b, 0], positions[n, c, 1] - positions[n, b, 1], positions[n, c, 2] - positions[n, b, 2]
    dot = ux * vx + uy * vy + uz * vz
    if dot > 0.0 and lo <= 0.0 and hi >= 0.5 * math.pi:  # bent under a right angle: inside, no atan2 needed
        return False
    cross = math.sqrt((uy * vz - uz * vy) ** 2 + (uz * vx - ux * vz) ** 2 + (ux * vy - uy * vx) ** 2)
    angle = math.atan2(cross, dot)
    return angle < lo or angle > hi


@kernel(parallel=True)
def cone_outside(out, positions, rotations, upper, lower, frame_joint, axes, side, neutral, bounds):
    """Frames where a bone tilts outside an irregular cone about its neutral direction.

    out: (N,) bool. The bone runs from column ``upper`` to ``lower``; the body frame is
    ``rotations[:, frame_joint]`` times ``axes`` (3, 3), columns (lateral to the left, up,
    forward). side: +1 left, -1 right. neutral: ``DOWN`` straight down, tilting forward and
    outward (hip, shoulder); ``SIDEWAYS`` straight out to the side, tilting forward and up
    (clavicle); ``FORWARD`` straight forward, tilting up and outward (ankle, wrist). bounds: (4,) the largest
    tilts towards (+first, +second, -first, -second) of those axes. The tilt is the swing's
    exponential map: (tilt_1 / bound_1)^2 + (tilt_2 / bound_2)^2 <= 1 inside.
    """
    for n in prange(out.shape[0]):
        out[n] = _cone_out(positions, rotations, n, upper, lower, frame_joint, axes, side, neutral, bounds)


@kernel(parallel=True)
def hinge_outside(out, positions, a, b, c, lo, hi):
    """out: (N,) bool, frames where the angle between bones a->b and b->c (0: straight) is
    outside [lo, hi] radians."""
    for n in prange(out.shape[0]):
        out[n] = _hinge_out(positions, n, a, b, c, lo, hi)


@kernel(parallel=True)
def limits_outside(out, positions, rotations, hinge, joints, axes, side, neutral, bounds):
    """Every limit at once: out (R, N) bool, frames where each of R checks fails. hinge: (R,)
    bool, a hinge (``hinge_outside`` of ``joints[r]`` (a, b, c), ``bounds[r, :2]`` its lo and hi)
    or a cone (``cone_outside`` of ``joints[r]`` (upper, lower, frame joint), ``axes[r]`` (3, 3),
    ``side[r]``, ``neutral[r]``, ``bounds[r]`` (4,)). joints: (R, 3) columns of ``positions``
    (N, K, 3) and ``rotations`` (N, K, 4)."""
    for r in range(out.shape[0]):  # (a check at a time over the frames, as the kernels of one check run)
        a, b, c, frame_axes, bound = joints[r, 0], joints[r, 1], joints[r, 2], axes[r], bounds[r]
        if hinge[r]:
            for n in prange(out.shape[1]):
                out[r, n] = _hinge_out(positions, n, a, b, c, bound[0], bound[1])
        else:
            for n in prange(out.shape[1]):
                out[r, n] = _cone_out(positions, rotations, n, a, b, c, frame_axes, side[r], neutral[r], bound)


@exact_kernel
def direction_sums(out, positions, rotations, spans, step):
    """out (D, 3): for each of D ``spans`` (D, 4) rows (carrier, to, from, unit), the sum over
    frames 0, step, 2 step, ... of the direction ``positions[:, to] - positions[:, from]``
    ((N, K, 3); where ``unit`` is 1, first made unit as ``mocap.arrays.unit`` makes it: numpy's
    einsum sums the squares as (x^2 + z^2) + y^2), then made unit and brought into the frames of
    world ``rotations[:, carrier]`` ((N, K, 4), turned by their inverses). IEEE-exact: summed in
    frame order, as numpy sums them (reassociated, the sum moves at rounding level, which the
    neck's limits in look-at magnify to 1e-5 degrees)."""
    for d in range(spans.shape[0]):
        carrier, to, frm, made_unit = spans[d, 0], spans[d, 1], spans[d, 2], spans[d, 3]
        sx, sy, sz = 0.0, 0.0, 0.0
        for n in range(0, positions.shape[0], step):
            x = positions[n, to, 0] - positions[n, frm, 0]
            y = positions[n, to, 1] - positions[n, frm, 1]
            z = positions[n, to, 2] - positions[n, frm, 2]
            if made_unit:
                length = math.sqrt((x * x + z * z) + y * y)
                if math.isinf(length) and math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
                    top = max(abs(x), abs(y), abs(z))  # (mocap.arrays.norms: squares that overflow, scaled)
                    a, b, c = x / top, y / top, z / top
                    length = top * math.sqrt((a * a + c * c) + b * b)
                length = max(length, 1e-300)
                x, y, z = x / length, y / length, z / length
            size = max(math.sqrt(x * x + y * y + z * z), 1e-300)
            r = rotations[n, carrier]
            x, y, z = quat_rotate(r[0], -r[1], -r[2], -r[3], x / size, y / size, z / size)
            sx, sy, sz = sx + x, sy + y, sz + z
        out[d, 0], out[d, 1], out[d, 2] = sx, sy, sz


@exact_kernel
def median_rise(out, positions, head, left, right):
    """out (3,): the median over frames of the head's position from the ankles' midpoint,
    ``positions[:, head] - (positions[:, left] + positions[:, right]) / 2`` ((F, K, 3)), as
    ``mocap.arrays.median`` gives it (the middle order statistic, or the mean of the middle two; NaN
    where a frame has NaN)."""
    n = positions.shape[0]
    rise = np.empty(n)
    for i in range(3):
        nan = n == 0
        for f in range(n):
            rise[f] = positions[f, head, i] - (positions[f, left, i] + positions[f, right, i]) / 2.0
            nan |= rise[f] != rise[f]
        if nan:
            out[i] = np.nan
            continue
        k = n // 2
        mid = _select(rise, k)
        if n % 2 == 0:
            below = rise[0]
            for f in range(1, k):
                below = max(below, rise[f])
            mid = (below + mid) / 2.0
        out[i] = mid


@exact_kernel
def _select(a, k):
    """The ``k``th smallest of ``a`` (n,) (no NaN), which it reorders so that every one before
    index k is at most that (Hoare's quickselect)."""
    lo, hi = 0, a.shape[0] - 1
    while lo < hi:
        pivot = a[(lo + hi) // 2]
        i, j = lo, hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return a[k]
