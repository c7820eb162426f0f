"""Rotation conversions: Euler angles <-> quaternions <-> rotation matrices.

Conventions (the same everywhere in this project):

- quaternions are ``(w, x, y, z)``, scalar first, unit length;
- angles are radians;
- an Euler order is three axis codes ``(a0, a1, a2)`` with 0 = X, 1 = Y, 2 = Z, composed
  *intrinsically* in the order listed, as BVH channels are: ``R = R_a0(t0) @ R_a1(t1) @ R_a2(t2)``
  (scipy's upper-case orders, e.g. ``"ZYX"``). An axis code of -1 ends the list early, so a joint
  with only one or two rotation channels is described by the same arrays;
- matrices act on column vectors: ``v_parent = R @ v_local``.

Scalar helpers return tuples; the batch kernels take outputs first, then inputs.
"""

import math

import numpy as np

from . import simd
from .jit import kernel, prange


_HALF_DEG = math.pi / 360.0
_ZERO = 1e-12  # a vector shorter than this has no direction


@kernel
def sincos_half_deg(angle_deg):
    """``(sin(a / 2), cos(a / 2))`` of an angle ``a`` in degrees, to an ulp or two: of a float, or
    of ``simd`` lanes (four angles, the same bits as one at a time).

    The reduction is by whole half-turns *in degrees* (``a - 360 k`` is exact for any
    ``|a| < 2**52``, so fast-math cannot spoil it), then a Taylor series to degree 19/18 on
    ``|r| <= pi/4`` (truncation below 1e-19), the quadrant ``k mod 4`` chosen in floats too.
    Branch-free, so a loop over it vectorizes, which a loop over libm's sin and cos does not (the
    FK kernel's throughput rests on it).
    """
    k = simd.floor(angle_deg * (1.0 / 180.0) + 0.5)  # quarter turns of the half angle
    r = (angle_deg - k * 180.0) * _HALF_DEG
    # Horner in z = r^2: sin r / r = sum (-z)^n / (2n+1)!, cos r = sum (-z)^n / (2n)!, n <= 9
    z = r * r
    s = -8.22063524662433e-18
    c = -1.5619206968586225e-16
    s = s * z + 2.8114572543455206e-15
    c = c * z + 4.779477332387385e-14
    s = s * z + -7.647163731819816e-13
    c = c * z + -1.1470745597729725e-11
    s = s * z + 1.6059043836821613e-10
    c = c * z + 2.08767569878681e-09
    s = s * z + -2.505210838544172e-08
    c = c * z + -2.755731922398589e-07
    s = s * z + 2.7557319223985893e-06
    c = c * z + 2.48015873015873e-05
    s = s * z + -0.0001984126984126984
    c = c * z + -0.001388888888888889
    s = s * z + 0.008333333333333333
    c = c * z + 0.041666666666666664
    s = s * z + -0.16666666666666666
    c = c * z + -0.5
    s = s * z + 1.0
    c = c * z + 1.0
    s = s * r
    q = k - 4.0 * simd.floor(k * 0.25)  # 0, 1, 2 or 3
    swap = (q == 1.0) | (q == 3.0)
    sq, cq = simd.where(swap, c, s), simd.where(swap, s, c)
    return simd.where(q >= 2.0, -sq, sq), simd.where((q == 1.0) | (q == 2.0), -cq, cq)


@kernel
def sincos(x):
    """``(sin x, cos x)`` of ``x`` in radians: error below ``2.3e-16 * max(1, |x|)``."""
    return sincos_half_deg(x * (360.0 / math.pi))


@kernel
def quat_mul(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product ``a * b`` of two quaternions given by components."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@kernel
def quat_mul_axis(w, x, y, z, axis, c, s):
    """``q * (c, s * e_axis)``: right-multiply by a rotation about a coordinate axis.

    ``c, s`` are the cosine and sine of half the angle.
    """
    if axis == 0:
        return w * c - x * s, x * c + w * s, y * c + z * s, z * c - y * s
    if axis == 1:
        return w * c - y * s, x * c - z * s, y * c + w * s, z * c + x * s
    return w * c - z * s, x * c + y * s, y * c - x * s, z * c + w * s


@kernel
def quat_rotate(w, x, y, z, vx, vy, vz):
    """Rotate vector ``v`` by unit quaternion ``q``: ``q v q*``."""
    # t = 2 (q_vec x v); v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


@kernel
def euler_to_quat_one(t0, t1, t2, a0, a1, a2):
    """Quaternion of intrinsic rotations ``t0, t1, t2`` (radians) about axes ``a0, a1, a2``."""
    w, x, y, z = 1.0, 0.0, 0.0, 0.0
    if a0 >= 0:
        s, c = sincos(0.5 * t0)
        w, x, y, z = quat_mul_axis(w, x, y, z, a0, c, s)
    if a1 >= 0:
        s, c = sincos(0.5 * t1)
        w, x, y, z = quat_mul_axis(w, x, y, z, a1, c, s)
    if a2 >= 0:
        s, c = sincos(0.5 * t2)
        w, x, y, z = quat_mul_axis(w, x, y, z, a2, c, s)
    return w, x, y, z


@kernel(inline=True)
def quat_to_matrix_one(out, w, x, y, z):
    """Write the rotation matrix of ``q`` into ``out (3, 3)``; ``q`` need not be unit."""
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n if n > 0.0 else 0.0
    out[0, 0] = 1.0 - s * (y * y + z * z)
    out[0, 1] = s * (x * y - z * w)
    out[0, 2] = s * (x * z + y * w)
    out[1, 0] = s * (x * y + z * w)
    out[1, 1] = 1.0 - s * (x * x + z * z)
    out[1, 2] = s * (y * z - x * w)
    out[2, 0] = s * (x * z - y * w)
    out[2, 1] = s * (y * z + x * w)
    out[2, 2] = 1.0 - s * (x * x + y * y)


@kernel
def matrix_to_quat_one(m):
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` of rotation matrix ``m (3, 3)``.

    Shepperd's method: branch on the largest of the trace and the diagonal, so the square root
    is always of a number >= 1 and the result is accurate for every rotation, pi included.
    """
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr >= m[0, 0] and tr >= m[1, 1] and tr >= m[2, 2]:
        r = math.sqrt(1.0 + tr)
        f = 0.5 / r
        w, x, y, z = 0.5 * r, (m[2, 1] - m[1, 2]) * f, (m[0, 2] - m[2, 0]) * f, (m[1, 0] - m[0, 1]) * f
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        r = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        f = 0.5 / r
        w, x, y, z = (m[2, 1] - m[1, 2]) * f, 0.5 * r, (m[0, 1] + m[1, 0]) * f, (m[0, 2] + m[2, 0]) * f
    elif m[1, 1] >= m[2, 2]:
        r = math.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
        f = 0.5 / r
        w, x, y, z = (m[0, 2] - m[2, 0]) * f, (m[0, 1] + m[1, 0]) * f, 0.5 * r, (m[1, 2] + m[2, 1]) * f
    else:
        r = math.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
        f = 0.5 / r
        w, x, y, z = (m[1, 0] - m[0, 1]) * f, (m[0, 2] + m[2, 0]) * f, (m[1, 2] + m[2, 1]) * f, 0.5 * r
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return w / n, x / n, y / n, z / n


@kernel(inline=True)
def matrix_to_euler_one(m, a0, a1, a2):
    """Intrinsic Euler angles about axes ``a0, a1, a2`` of matrix ``m (3, 3)``.

    Tait-Bryan orders (three distinct axes, e.g. ZYX) give ``t1`` in ``[-pi/2, pi/2]``; proper
    Euler orders (``a2 == a0``, e.g. ZXZ) give ``t1`` in ``[0, pi]``; ``t0, t2`` are in
    ``[-pi, pi]``. At gimbal lock (``|sin|`` or ``|cos t1| < 1e-9``) the third angle is set to 0.
    """
    i, j = a0, a1
    k = 3 - i - j  # the axis not among the first two
    # +1 for the cyclic orders (X then Y, Y then Z, Z then X), -1 otherwise.
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    if a2 == a0:
        off = math.hypot(m[i, j], m[i, k])
        t1 = math.atan2(off, m[i, i])
        if off > 1e-9:
            t0 = math.atan2(m[j, i], -sign * m[k, i])
            t2 = math.atan2(m[i, j], sign * m[i, k])
            return t0, t1, t2
    else:
        off = math.hypot(m[i, i], m[i, j])
        t1 = math.atan2(sign * m[i, k], off)
        if off > 1e-9:
            t0 = math.atan2(-sign * m[j, k], m[k, k])
            t2 = math.atan2(-sign * m[i, j], m[i, i])
            return t0, t1, t2
    return math.atan2(sign * m[k, j], m[j, j]), t1, 0.0


@kernel(parallel=True)
def euler_to_quat(quats, angles, axes):
    """Quaternions from intrinsic Euler angles, one order per joint.

    quats: (N, J, 4) out. angles: (N, J, 3) radians. axes: (J, 3) int axis codes (-1 = none).
    """
    for n in prange(angles.shape[0]):
        for j in range(angles.shape[1]):
            w, x, y, z = euler_to_quat_one(
                angles[n, j, 0], angles[n, j, 1], angles[n, j, 2], axes[j, 0], axes[j, 1], axes[j, 2]
            )
            quats[n, j, 0] = w
            quats[n, j, 1] = x
            quats[n, j, 2] = y
            quats[n, j, 3] = z


@kernel(parallel=True)
def quat_to_euler(angles, quats, axes):
    """Intrinsic Euler angles from quaternions, one order per joint (see matrix_to_euler_one).

    angles: (N, J, 3) out, radians. quats: (N, J, 4). axes: (J, 3) axis codes.
    """
    for n in prange(quats.shape[0]):
        m = np.empty((3, 3))
        for j in range(quats.shape[1]):
            quat_to_matrix_one(m, quats[n, j, 0], quats[n, j, 1], quats[n, j, 2], quats[n, j, 3])
            t0, t1, t2 = matrix_to_euler_one(m, axes[j, 0], axes[j, 1], axes[j, 2])
            angles[n, j, 0] = t0
            angles[n, j, 1] = t1
            angles[n, j, 2] = t2


@kernel(parallel=True)
def quat_to_matrix(mats, quats):
    """Rotation matrices of quaternions. mats: (N, 3, 3) out. quats: (N, 4)."""
    for n in prange(quats.shape[0]):
        quat_to_matrix_one(mats[n], quats[n, 0], quats[n, 1], quats[n, 2], quats[n, 3])


@kernel(parallel=True)
def matrix_to_quat(quats, mats):
    """Unit quaternions (``w >= 0``) of rotation matrices. quats: (N, 4) out. mats: (N, 3, 3)."""
    for n in prange(mats.shape[0]):
        w, x, y, z = matrix_to_quat_one(mats[n])
        quats[n, 0] = w
        quats[n, 1] = x
        quats[n, 2] = y
        quats[n, 3] = z


@kernel
def quat_mul_rows(out, a, b):
    """Hamilton products row by row. out, a, b: (N, 4)."""
    for n in range(out.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = quat_mul(a[n, 0], a[n, 1], a[n, 2], a[n, 3], b[n, 0], b[n, 1], b[n, 2], b[n, 3])


@kernel
def quat_rotate_rows(out, q, v):
    """Vectors rotated row by row. out, v: (N, 3); q: (N, 4) unit quaternions."""
    for n in range(out.shape[0]):
        out[n, 0], out[n, 1], out[n, 2] = quat_rotate(q[n, 0], q[n, 1], q[n, 2], q[n, 3], v[n, 0], v[n, 1], v[n, 2])


@kernel
def cross_rows(out, a, b):
    """Cross products row by row. out, a, b: (N, 3)."""
    for n in range(out.shape[0]):
        ax, ay, az, bx, by, bz = a[n, 0], a[n, 1], a[n, 2], b[n, 0], b[n, 1], b[n, 2]
        out[n, 0], out[n, 1], out[n, 2] = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@kernel
def swing(ax, ay, az, bx, by, bz):
    """Shortest-arc unit quaternion turning direction ``a`` onto direction ``b`` (any lengths).

    Opposite directions turn by pi about an axis perpendicular to ``a``; a zero vector gives
    the identity.
    """
    na = math.sqrt(ax * ax + ay * ay + az * az)
    nb = math.sqrt(bx * bx + by * by + bz * bz)
    if na < _ZERO or nb < _ZERO:
        return 1.0, 0.0, 0.0, 0.0
    ax, ay, az = ax / na, ay / na, az / na
    bx, by, bz = bx / nb, by / nb, bz / nb
    w = 1.0 + ax * bx + ay * by + az * bz
    x, y, z = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    if w < 1e-15:  # opposite: any axis perpendicular to a
        if abs(ax) < 0.9:
            w, x, y, z = 0.0, 0.0, az, -ay
        else:
            w, x, y, z = 0.0, -az, 0.0, ax
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


@kernel
def swing_rows(out, a, b):
    """Shortest-arc turns (``swing``) row by row. out: (N, 4); a, b: (N, 3) directions."""
    for n in range(out.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = swing(a[n, 0], a[n, 1], a[n, 2], b[n, 0], b[n, 1], b[n, 2])


@kernel
def box(lo, hi, points):
    """lo, hi (3,): the corners of the box around ``points`` (N, 3), each axis's least and
    greatest (NaN where a point has NaN there, as numpy's ``min`` and ``max``)."""
    a0 = a1 = a2 = math.inf
    b0 = b1 = b2 = -math.inf
    n0 = n1 = n2 = False
    for n in range(points.shape[0]):
        x, y, z = points[n, 0], points[n, 1], points[n, 2]
        a0, b0, a1, b1, a2, b2 = min(a0, x), max(b0, x), min(a1, y), max(b1, y), min(a2, z), max(b2, z)
        n0, n1, n2 = n0 | (x != x), n1 | (y != y), n2 | (z != z)
    lo[0], lo[1], lo[2] = math.nan if n0 else a0, math.nan if n1 else a1, math.nan if n2 else a2
    hi[0], hi[1], hi[2] = math.nan if n0 else b0, math.nan if n1 else b1, math.nan if n2 else b2
