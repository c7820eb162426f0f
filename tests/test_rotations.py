"""Rotation kernels against scipy's Rotation, over every Euler order, jitted and not."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap.kernels import rotations as k
from mocap import rotations as r

TAIT_BRYAN = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
PROPER = ["XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]
ORDERS = TAIT_BRYAN + PROPER + [o.lower() for o in TAIT_BRYAN + PROPER]  # lower case: extrinsic, as scipy's
rng = np.random.default_rng(7)


def same_rotation(q1, q2, atol=1e-12):
    """Quaternions equal up to sign."""
    d = np.minimum(np.abs(q1 - q2).max(-1), np.abs(q1 + q2).max(-1))
    return d.max() <= atol


def special_angles(order):
    """Gimbal-lock middle angles and half and whole turns, with random outer angles."""
    middles = [math.pi / 2, -math.pi / 2] if order.upper() in TAIT_BRYAN else [0.0, math.pi]
    rows = []
    for mid in middles + [math.pi, -math.pi, 0.0]:
        for _ in range(5):
            rows.append([rng.uniform(-math.pi, math.pi), mid, rng.uniform(-math.pi, math.pi)])
    rows += [[math.pi, 0, 0], [0, 0, math.pi], [math.pi, math.pi, math.pi], [0, 0, 0]]
    return np.array(rows)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_quat_matches_scipy(order):
    angles = np.concatenate([rng.uniform(-4, 4, (500, 3)), special_angles(order)])
    ours = r.euler_to_quat(angles, order)
    ref = Rotation.from_euler(order, angles).as_quat(scalar_first=True)
    assert same_rotation(ours, ref)


@pytest.mark.parametrize("order", ORDERS)
def test_quat_to_euler_matches_scipy_and_round_trips(order):
    angles = rng.uniform(-3, 3, (500, 3))
    angles[:, 1] = rng.uniform(-1.5, 1.5, 500) if order.upper() in TAIT_BRYAN else rng.uniform(0.05, 3.09, 500)
    quats = Rotation.from_euler(order, angles).as_quat(scalar_first=True)
    back = r.quat_to_euler(quats, order)
    np.testing.assert_allclose(back, angles, atol=1e-10)
    np.testing.assert_allclose(back, Rotation.from_quat(quats, scalar_first=True).as_euler(order), atol=1e-10)


@pytest.mark.parametrize("order", ORDERS)
def test_quat_to_euler_at_gimbal_lock_and_half_turns(order):
    angles = special_angles(order)
    quats = Rotation.from_euler(order, angles).as_quat(scalar_first=True)
    back = r.quat_to_euler(quats, order)
    assert same_rotation(r.euler_to_quat(back, order), quats, atol=1e-9)
    lo, hi = (-math.pi / 2, math.pi / 2) if order.upper() in TAIT_BRYAN else (0.0, math.pi)
    assert np.all((back[:, 1] >= lo - 1e-12) & (back[:, 1] <= hi + 1e-12))


def test_matrix_quat_round_trip_including_half_turns():
    axes = rng.normal(size=(300, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rotvecs = np.concatenate([axes * rng.uniform(0, math.pi, (300, 1)), axes * math.pi, np.eye(3) * math.pi])
    ref = Rotation.from_rotvec(rotvecs)
    mats = r.quat_to_matrix(ref.as_quat(scalar_first=True))
    np.testing.assert_allclose(mats, ref.as_matrix(), atol=1e-12)
    quats = r.matrix_to_quat(ref.as_matrix())
    assert same_rotation(quats, ref.as_quat(scalar_first=True))
    assert np.all(quats[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-15)


def test_sincos_accuracy():
    x = np.concatenate([rng.uniform(-20, 20, 20000), np.arange(-8, 9) * math.pi / 4, [0.0, -0.0, 1e-300]])
    tol = 2.3e-16 * np.maximum(1.0, np.abs(x))
    got = np.array([k.sincos(v) for v in x[:2000]] + [k.sincos.py_func(v) for v in x[2000:]])
    assert np.all(np.abs(got[:, 0] - np.sin(x)) <= tol)
    assert np.all(np.abs(got[:, 1] - np.cos(x)) <= tol)
    whole = np.array([k.sincos_half_deg(a) for a in [0.0, 180.0, 360.0, 540.0, -180.0, 720.0]])
    np.testing.assert_array_equal(whole, [[0, 1], [1, 0], [0, -1], [-1, 0], [-1, 0], [0, 1]])


@pytest.mark.parametrize("name", ["euler_to_quat", "quat_to_euler"])
def test_kernels_jitted_and_plain_python_agree(name):
    fn = getattr(k, name)
    axes = np.array([[2, 1, 0], [0, 1, 2], [1, 0, 1]], np.int32)
    width_in, width_out = (3, 4) if name == "euler_to_quat" else (4, 3)
    x = rng.normal(size=(6, 3, width_in))
    a, b = np.empty((6, 3, width_out)), np.empty((6, 3, width_out))
    fn(a, x, axes)
    fn.py_func(b, x, axes)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)


def test_bad_order_is_a_clear_error():
    for bad in ["ZZX", "XY", "ABC", "XYZX", "xYz", "zzx", 3]:
        with pytest.raises(ValueError, match="Euler order"):
            r.order_axes(bad)


def test_lower_case_orders_are_extrinsic_as_scipy():
    """The trap of issue 18: "xyz" once meant intrinsic XYZ ([0.887, ...] where scipy gives [0.913, ...])."""
    angles = np.array([0.3, -0.5, 0.9])
    np.testing.assert_allclose(r.euler_to_quat(angles, "xyz"), Rotation.from_euler("xyz", angles).as_quat(scalar_first=True),
                               atol=1e-15)
    assert not same_rotation(r.euler_to_quat(angles, "xyz"), r.euler_to_quat(angles, "XYZ"), atol=1e-3)
    assert same_rotation(r.euler_to_quat(angles, "xyz"), r.euler_to_quat(angles[::-1], "ZYX"))


def test_row_products_match_scipy_and_numpy_broadcast():
    """Hamilton products, rotated vectors and cross products over broadcast shapes, against scipy
    and numpy (scipy's quaternions are scalar-last)."""
    a, b = rng.normal(size=(5, 1, 4)), rng.normal(size=(1, 3, 4))
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    v = rng.normal(size=(5, 3, 3))
    xyzw = lambda q: np.roll(q.reshape(-1, 4), -1, axis=1)  # noqa: E731
    ab = np.broadcast_arrays(a, b)
    want = (Rotation.from_quat(xyzw(ab[0])) * Rotation.from_quat(xyzw(ab[1]))).as_matrix()
    assert np.allclose(Rotation.from_quat(xyzw(r.quat_mul(a, b))).as_matrix(), want, atol=1e-12)
    assert np.allclose(r.quat_rotate(a, v).reshape(-1, 3), Rotation.from_quat(xyzw(np.broadcast_to(a, (5, 3, 4)))).apply(v.reshape(-1, 3)),
                       atol=1e-12)
    assert np.allclose(r.cross(v, v[0, 0]), np.cross(v, v[0, 0]), atol=1e-12)
    assert r.cross(v[0, 0], v[0, 1]).shape == (3,)
    for fn, x, y, w in ((k.quat_mul_rows, a[:, 0], b[0, :1].repeat(5, 0), 4), (k.quat_rotate_rows, a[:, 0], v[:, 0], 3),
                        (k.cross_rows, v[:, 0], v[:, 1], 3)):
        jit, plain = np.empty((5, w)), np.empty((5, w))
        fn(jit, x, y)
        fn.py_func(plain, x, y)
        np.testing.assert_allclose(jit, plain, rtol=0, atol=1e-14)


def test_swing_and_its_degenerate_cases():
    """The shortest arc turning one direction onto another, the kernel's and ``swing_between``'s
    (one code): opposite directions give a valid half-turn, not a zero quaternion."""
    pairs = [((1, 0, 0), (0, 1, 0)), ((1, 2, 3), (-3, 1, 0.5)), ((1, 0, 0), (-1, 0, 0)), ((0, 1, 0), (0, -2, 0)),
             ((0.3, -0.2, 0.9), (-0.3, 0.2, -0.9))]
    a, b = (np.array([p[i] for p in pairs], float) for i in (0, 1))
    for q in (np.array([k.swing(*x, *y) for x, y in zip(a, b)]), r.swing_between(a, b)):
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
        out = Rotation.from_quat(q, scalar_first=True).apply(a / np.linalg.norm(a, axis=1, keepdims=True))
        np.testing.assert_allclose(out, b / np.linalg.norm(b, axis=1, keepdims=True), atol=1e-12)
    assert k.swing(0, 0, 0, 1, 0, 0) == (1.0, 0.0, 0.0, 0.0)
    assert r.swing_between(np.array([0.0, 0.0, 1.0]), np.zeros((2, 3))).shape == (2, 4)  # broadcast


def test_conjugates_invert_unit_quaternions():
    q = Rotation.random(5, random_state=1).as_quat(scalar_first=True)
    np.testing.assert_allclose(r.quat_mul(q, r.quat_conj(q)), np.tile([1.0, 0, 0, 0], (5, 1)), atol=1e-15)


@pytest.mark.parametrize("jitted", [True, False])
def test_box_is_numpys_least_and_greatest_per_axis(jitted):
    rng = np.random.default_rng(21)
    points = rng.normal(size=(40, 7, 3)) * [1.0, 1e3, 1e-3]
    box = k.box if jitted else k.box.py_func
    lo, hi = np.empty(3), np.empty(3)
    box(lo, hi, points.reshape(-1, 3))
    np.testing.assert_array_equal(lo, points.min((0, 1)))
    np.testing.assert_array_equal(hi, points.max((0, 1)))
    np.testing.assert_array_equal(r.bounds(points[:, 2]), (points[:, 2].min(0), points[:, 2].max(0)))  # (a strided view)
    points[5, 3, 1] = np.nan
    box(lo, hi, points.reshape(-1, 3))
    np.testing.assert_array_equal(np.isnan(lo) | np.isnan(hi), [False, True, False])
