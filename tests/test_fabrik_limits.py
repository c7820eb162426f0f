"""Joint limits: no returned pose violates them, whatever the targets."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mocap
from kernels import fabrik_limits
from mocap import Limit
from mocap.chains import neutral_frames

rng = np.random.default_rng(21)


def swing_matrix(a, b):
    """(N, 3, 3) shortest-arc rotations from directions a to b."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=-1)
    angle = np.arctan2(s, np.einsum("ij,ij->i", a, b))
    rotvec = np.where(s[:, None] > 1e-15, axis / np.maximum(s, 1e-300)[:, None] * angle[:, None], 0.0)
    return Rotation.from_rotvec(rotvec).as_matrix()


def local_directions(start, final, frames, twists):
    """(B, n - 1, 3) each final bone direction in its limit frame: the start frame carried by the
    parent bone's swing from its start direction, then by the parent's twist about itself."""
    out = np.empty(final.shape[:1] + (final.shape[1] - 1, 3))
    for k in range(final.shape[1] - 1):
        frame = frames[:, k]
        if k > 0:
            parent = final[:, k] - final[:, k - 1]
            twist = Rotation.from_rotvec(parent / np.linalg.norm(parent, axis=1, keepdims=True) * twists[:, k - 1, None])
            frame = twist.as_matrix() @ swing_matrix(start[:, k] - start[:, k - 1], parent) @ frame
        v = final[:, k + 1] - final[:, k]
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        out[:, k] = np.einsum("bji,bj->bi", frame, v)
    return out


def violation(limit, local):
    """How far (>= 0 is inside) directions (B, 3) are from violating ``limit``."""
    a0, a1, a2, a3 = limit.bounds[:4]
    if limit.kind == fabrik_limits.CONE:
        phi = np.arctan2(np.hypot(local[:, 0], local[:, 1]), local[:, 2])
        az = np.arctan2(local[:, 1], local[:, 0])
        tx, ty = phi * np.cos(az), phi * np.sin(az)
        a = np.where(tx >= 0, a0, a2)
        b = np.where(ty >= 0, a1, a3)
        with np.errstate(divide="ignore", invalid="ignore"):
            ex = np.where(a > 0, (tx / a) ** 2, np.where(np.abs(tx) < 1e-9, 0.0, np.inf))
            ey = np.where(b > 0, (ty / b) ** 2, np.where(np.abs(ty) < 1e-9, 0.0, np.inf))
        return ex + ey - 1.0
    if limit.kind == fabrik_limits.HINGE:
        alpha = np.arctan2(-local[:, 1], local[:, 2])
        return np.maximum(np.abs(local[:, 0]) - 1e-12, np.maximum(a0 - alpha, alpha - a1))  # in the plane, in range
    return np.full(len(local), -1.0)


def random_limits(n_bones):
    out = []
    for _ in range(n_bones):
        kind = rng.integers(3)
        if kind == 0:
            out.append(Limit.free())
        elif kind == 1:
            out.append(Limit.cone_deg(*rng.choice([0, 10, 45, 89, 91, 120, 175], 4)))
        else:
            lo = rng.uniform(-150, 0)
            out.append(Limit.hinge_deg(lo, rng.uniform(lo, 150)))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_no_returned_pose_violates_its_limits(seed):
    n = 6
    steps = rng.normal(size=(500, n - 1, 3)) * 0.5 + [1.0, 0, 0]
    start = np.concatenate([np.zeros((500, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
    limits = random_limits(n - 1)
    targets = rng.normal(size=(500, 3)) * 3
    sol = mocap.solve_chains(start, targets, tolerance=1e-6, limits=limits)
    frames = neutral_frames(start)
    local = local_directions(start, sol.positions, frames, sol.twists)
    for k, limit in enumerate(limits):
        assert violation(limit, local[:, k]).max() <= 1e-9, (k, limit)
    np.testing.assert_allclose(np.linalg.norm(np.diff(sol.positions, axis=1), axis=2),
                               np.linalg.norm(steps, axis=2), rtol=1e-9)
    np.testing.assert_allclose(sol.residual, np.linalg.norm(sol.positions[:, -1] - targets, axis=1), atol=1e-12)


def test_zero_width_limits_lock_the_joints():
    start = np.zeros((50, 4, 3))
    start[:, :, 0] = np.arange(4)
    sol = mocap.solve_chains(start, rng.normal(size=(50, 3)) * 2, tolerance=1e-6,
                             limits=[Limit.cone_deg(0, 0, 0, 0)] * 3)
    np.testing.assert_allclose(sol.positions, start, atol=1e-12)


def _ball(n, radius):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True) * radius * rng.uniform(0, 1, (n, 1)) ** (1 / 3)


ARM = [Limit.cone_deg(80, 60, 30, 90), Limit.hinge_deg(0, 140), Limit.cone_deg(60, 20, 60, 20)]


def _arm_problems(limits, n=1000):
    """Straight arm along z (3, 2.5, 1) and end points of admissible poses (solver outputs)."""
    start = np.zeros((n, 4, 3))
    start[:, 1:, 2] = np.cumsum([3.0, 2.5, 1.0])
    goal = mocap.solve_chains(start, _ball(n, 5.0), tolerance=1e-9, limits=limits, max_iterations=30)
    return start, goal.positions[:, -1]


def test_free_limits_converge_like_plain_fabrik():
    start, targets = _arm_problems([Limit.free()] * 3)
    sol = mocap.solve_chains(start, targets, tolerance=1e-3, limits=[Limit.free()] * 3)
    assert np.mean(sol.residual <= 1e-3) > 0.99


def test_limited_solves_never_end_worse_than_their_admissible_start():
    start, targets = _arm_problems(ARM)
    one = mocap.solve_chains(start, targets, tolerance=1e-3, limits=ARM, max_iterations=1)
    many = mocap.solve_chains(start, targets, tolerance=1e-3, limits=ARM, max_iterations=50)
    assert (many.residual <= one.residual + 1e-12).all()


@pytest.mark.parametrize("limits,share", [
    ([Limit.cone_deg(45, 45, 45, 45)] * 3, 0.99),
    ([Limit.free(), Limit.hinge_deg(0, 140), Limit.free()], 0.97),  # the shoulder twists to aim the hinge
    (ARM, 0.5),
])
def test_admissible_targets_are_reached(limits, share):
    """Tolerance 1e-3 of the reach, 50 iterations."""
    start, targets = _arm_problems(limits)
    sol = mocap.solve_chains(start, targets, tolerance=6.5e-3, limits=limits, max_iterations=50)
    assert np.mean(sol.residual <= 6.5e-3) >= share


@pytest.mark.xfail(strict=True, reason="known gap: a full arm (cone, hinge, two-axis wrist) reaches about 60% of "
                                       "its admissible targets in 50 iterations; see kernels.fabrik_limits")
def test_admissible_arm_targets_are_all_reached():
    start, targets = _arm_problems(ARM)
    sol = mocap.solve_chains(start, targets, tolerance=6.5e-3, limits=ARM, max_iterations=50)
    assert np.mean(sol.residual <= 6.5e-3) > 0.95


def test_limit_constructors_validate():
    with pytest.raises(ValueError, match="cone angles"):
        Limit.cone_deg(10, 10, 200, 10)
    with pytest.raises(ValueError, match="hinge range"):
        Limit.hinge_deg(30, 10)
    with pytest.raises(ValueError, match="one Limit per bone"):
        mocap.solve_chains(np.array([[[0, 0, 0], [1.0, 0, 0]]]), np.ones((1, 3)), tolerance=1e-3,
                           limits=[Limit.free()] * 2)
