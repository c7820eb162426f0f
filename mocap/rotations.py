"""Rotation conversions over arrays of any leading shape (wrappers of ``kernels.rotations``).

Quaternions ``(w, x, y, z)``; radians. Euler orders are strings of three axes, as scipy's
``Rotation.from_euler`` reads them: upper case ``"ZYX"`` (Tait-Bryan, the six BVH uses) or
``"ZXZ"`` (proper Euler) is intrinsic, ``R = R_Z(a) @ R_Y(b) @ R_X(c)`` for ``"ZYX"`` (each turn
about the axes the previous ones moved: how BVH channels compose); lower case ``"xyz"`` is
extrinsic, each turn about the fixed world axes, ``R = R_z(c) @ R_y(b) @ R_x(a)``, the same as
``"ZYX"`` with the angles reversed.
"""

import numpy as np

from mocap.kernels import rotations as k

_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])  # (w, x, y, z) times this: the conjugate


def order_axes(order):
    """Axis codes of an Euler order as composed intrinsically: ``"ZYX" -> (2, 1, 0)``, ``"ZXZ" ->
    (2, 0, 2)``; an extrinsic (lower-case) order reversed: ``"xyz" -> (2, 1, 0)``."""
    up = order.upper() if isinstance(order, str) else ""
    if len(up) != 3 or set(up) - set("XYZ") or up[0] == up[1] or up[1] == up[2] or order not in (up, up.lower()):
        raise ValueError(f"expected an Euler order such as 'ZYX' or 'ZXZ' (intrinsic) or 'xyz' (extrinsic, as scipy's "
                         f"lower case), found {order!r}")
    return np.array(["XYZ".index(a) for a in (up if order == up else up[::-1])], np.int32)


def _extrinsic(order):
    return order.islower()


def euler_to_quat(angles, order):
    """angles: (..., 3) radians about the axes of ``order``, in its order. Returns (..., 4) quaternions."""
    axes = order_axes(order)
    angles = np.asarray(angles, np.float64)
    flat = np.ascontiguousarray(angles.reshape(-1, 1, 3)[..., ::-1] if _extrinsic(order) else angles.reshape(-1, 1, 3))
    out = np.empty((flat.shape[0], 1, 4))
    k.euler_to_quat(out, flat, axes[None])
    return out.reshape(angles.shape[:-1] + (4,))


def quat_to_euler(quats, order):
    """quats: (..., 4). Returns (..., 3) radians about the axes of ``order``, in its order; the
    middle angle is in [-pi/2, pi/2] for Tait-Bryan orders and in [0, pi] for proper Euler orders."""
    axes = order_axes(order)
    quats = np.asarray(quats, np.float64)
    flat = np.ascontiguousarray(quats.reshape(-1, 1, 4))
    out = np.empty((flat.shape[0], 1, 3))
    k.quat_to_euler(out, flat, axes[None])
    out = out[..., ::-1] if _extrinsic(order) else out
    return np.ascontiguousarray(out).reshape(quats.shape[:-1] + (3,))


def quat_to_matrix(quats):
    """quats: (..., 4). Returns (..., 3, 3) rotation matrices."""
    quats = np.asarray(quats, np.float64)
    out = np.empty((quats.size // 4, 3, 3))
    k.quat_to_matrix(out, np.ascontiguousarray(quats.reshape(-1, 4)))
    return out.reshape(quats.shape[:-1] + (3, 3))


def matrix_to_quat(mats):
    """mats: (..., 3, 3) rotation matrices. Returns (..., 4) unit quaternions with ``w >= 0``."""
    mats = np.asarray(mats, np.float64)
    out = np.empty((mats.size // 9, 4))
    k.matrix_to_quat(out, np.ascontiguousarray(mats.reshape(-1, 3, 3)))
    return out.reshape(mats.shape[:-2] + (4,))


def _rows(kernel, a, b, width):
    """``kernel(out, a, b)`` over arrays (..., m) and (..., n) broadcast against each other:
    (..., width) out."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    lead = a.shape[:-1] if a.shape[:-1] == b.shape[:-1] else np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    a, b = (np.ascontiguousarray(x if x.shape[:-1] == lead else np.broadcast_to(x, lead + x.shape[-1:])).reshape(-1, x.shape[-1])
            for x in (a, b))
    out = np.empty((a.shape[0], width))
    kernel(out, a, b)
    return out.reshape(lead + (width,))


def bounds(points):
    """``(lo (3,), hi (3,))``: the corners of the box around ``points`` (..., 3), in one pass
    (``kernels.rotations.box``; numpy reduces (N, 3) over its first axis some 15x slower, each
    axis on its own 6x)."""
    lo, hi = np.empty(3), np.empty(3)
    k.box(lo, hi, np.ascontiguousarray(points, np.float64).reshape(-1, 3))
    return lo, hi


def cross(a, b):
    """Cross products of vector arrays (..., 3), broadcast."""
    return _rows(k.cross_rows, a, b, 3)


def quat_mul(a, b):
    """Hamilton products of quaternion arrays (..., 4), broadcast."""
    return _rows(k.quat_mul_rows, a, b, 4)


def quat_rotate(q, v):
    """Vectors (..., 3) rotated by unit quaternions (..., 4), broadcast: ``q v q^-1``."""
    return _rows(k.quat_rotate_rows, q, v, 3)


def rotate_about(v, axis, angle):
    """(N, 3) vectors ``v`` turned by ``angle`` (N,) radians about unit ``axis`` (N, 3)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + cross(axis, v) * s + axis * np.einsum("ni,ni->n", axis, v)[:, None] * (1.0 - c)


def swing_between(a, b):
    """(..., 4) shortest-arc unit quaternions turning directions ``a`` onto ``b`` (..., 3),
    broadcast: opposite ones by a half-turn about an axis across them, a zero vector none."""
    return _rows(k.swing_rows, a, b, 4)


def quat_conj(q):
    """(..., 4) the conjugates of quaternions ``q`` (..., 4): a unit one's inverse."""
    return q * _CONJUGATE


def slerp(q0, q1, t):
    """(..., 4) unit quaternions a share ``t`` (...,) of the way from ``q0`` to ``q1`` (..., 4) on
    the sphere, the short way round (``q1`` or ``-q1``, whichever is nearer): ``q0`` at 0,
    ``q1`` at 1, the angle between them split in proportion to ``t``; broadcast."""
    q0, q1, t = np.asarray(q0, np.float64), np.asarray(q1, np.float64), np.asarray(t, np.float64)[..., None]
    dot = np.einsum("...i,...i->...", q0, q1)[..., None]
    q1 = np.where(dot < 0.0, -q1, q1)
    angle = np.arccos(np.minimum(np.abs(dot), 1.0))
    s = np.sin(angle)
    near = s < 1e-9  # (a turn this small: linear, then normalised)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(near, 1.0 - t, np.sin((1.0 - t) * angle) / s)
        b = np.where(near, t, np.sin(t * angle) / s)
    out = a * q0 + b * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def hemisphere(q):
    """(F, ...) quaternions ``q`` (F, ..., 4) each flipped where needed to lie on the previous
    frame's side (the same rotation), so that they run continuously over frames."""
    sides = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0, -1.0, 1.0)
    out = np.array(q, np.float64)
    out[1:] *= np.cumprod(sides, axis=0)[..., None]
    return out
