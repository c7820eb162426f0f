"""The pelvis's carry: its travel's steps (``kernels.carry``) against numpy's numbers."""

import numpy as np
import pytest

from conftest import assert_numpys
from mocap.edit.speed import travel
from mocap.kernels import carry


@pytest.mark.parametrize("jitted", [True, False])
def test_travel_steps_are_numpys_numbers_to_the_bit(jitted):
    rng = np.random.default_rng(4)
    path = np.cumsum(rng.normal(size=(300, 3)) * [1.0, 0.1, 10.0], axis=0)
    for k in (1, 2, 4):
        h = k / 120.0
        speed, accel = np.empty(300 - k), np.empty(300 - 2 * k)
        (carry.travel_steps if jitted else carry.travel_steps.py_func)(speed, accel, path, k, h, h**2)
        np.testing.assert_array_equal(speed, np.sqrt(((path[k:] - path[:-k]) ** 2).sum(-1)) / h)
        np.testing.assert_array_equal(accel, np.sqrt(((path[2 * k:] - 2.0 * path[k:-k] + path[:-2 * k]) ** 2).sum(-1)) / h**2)


def test_travel_fills_the_steps_out_of_the_clip_with_nan():
    path = np.zeros((5, 3))
    path[:, 0] = np.arange(5.0) ** 2
    speed, accel = travel(path, 1.0 / 30.0)  # (one frame a step)
    np.testing.assert_array_equal(speed, [np.nan, 30.0, 90.0, 150.0, 210.0])
    np.testing.assert_allclose(accel, [np.nan, 1800.0, 1800.0, 1800.0, np.nan])
    assert [len(t) for t in travel(path[:1], 1.0 / 30.0)] == [1, 1]


@pytest.mark.parametrize("jitted", [True, False])
def test_shortfall_is_numpys_numbers_to_the_bit(jitted):
    rng = np.random.default_rng(8)
    ahead = rng.normal(size=(400, 3)) * 2.0
    ahead[::7] = 0.0
    ahead[::11, 1] = -0.0
    for axis, sign in ((1, 1.0), (2, 1.0), (2, -1.0), (0, -1.0)):
        up = np.zeros(3)
        up[axis] = sign
        for reach in (0.0, 1.5, float(np.linalg.norm(ahead[1])), 1e9):
            dist = np.sqrt(np.einsum("ni,ni->n", ahead, ahead))  # (as mocap.arrays.norms: the old numpy code's)
            out = ahead * (np.maximum(dist - reach, 0.0) / np.maximum(dist, 1e-300))[:, None]
            want = out - np.maximum(out @ up, 0.0)[:, None] * up
            got = np.empty_like(ahead)
            (carry.shortfall if jitted else carry.shortfall.py_func)(got, ahead, reach, axis, sign)
            assert got.tobytes() == want.tobytes()  # (signed zeros included)


@pytest.mark.parametrize("jitted", [True, False])
def test_smooth_nearest_is_scipys_gaussian_filter_to_the_bit(jitted):
    from scipy.ndimage import gaussian_filter1d

    from mocap.edit.tasks import gaussian_weights

    rng = np.random.default_rng(9)
    for n in (1, 3, 40, 523):
        v = np.cumsum(rng.normal(size=(n, 3)), axis=0)
        for sigma in (1.0, 3.0, 12.5):
            got = np.empty_like(v)
            (carry.smooth_nearest if jitted else carry.smooth_nearest.py_func)(got, v, np.asarray(gaussian_weights(sigma)))
            want = gaussian_filter1d(v, sigma, axis=0, mode="nearest", truncate=2.0)
            assert got.tobytes() == want.tobytes(), (n, sigma)


@pytest.mark.parametrize("jitted", [True, False])
def test_peak_relative_step_is_the_largest_step_of_the_joint_about_its_base(jitted):
    rng = np.random.default_rng(10)
    p = np.cumsum(rng.normal(size=(90, 4, 3)), axis=0)
    peak = carry.peak_relative_step if jitted else carry.peak_relative_step.py_func
    steps = np.sqrt(np.einsum("ni,ni->n", *[np.diff(p[:, 2] - p[:, 0], axis=0)] * 2))
    for first in (0, 1, 30, 89, 95):
        assert peak(p, 2, 0, first) == steps[first:].max(initial=0.0)
    p[40, 2, 1] = np.nan
    assert np.isnan(peak(p, 2, 0, 0)) and peak(p, 2, 0, 41) == steps[41:].max()


@pytest.mark.parametrize("jitted", [True, False])
def test_leaned_shoulder_is_numpys_lean_and_turn(jitted):
    from mocap.rotations import cross

    rng = np.random.default_rng(12)
    n, max_lean = 500, np.radians(30.0)
    positions = rng.normal(size=(n, 4, 3))
    goal = positions[:, 2] + rng.normal(size=(n, 3)) * 3.0
    goal[::9] = positions[::9, 1]  # (at the shoulder: no lean)
    for reach in (0.0, 0.5, 2.0, 1e9):
        pivot, shoulder = positions[:, 0], positions[:, 2]
        a, d = shoulder - pivot, goal - pivot  # (numpy's: reach.lean_towards, then rotate_about)
        r, dist = (np.sqrt(np.einsum("ni,ni->n", v, v)) for v in (a, d))
        axis = cross(a, d)
        size = np.sqrt(np.einsum("ni,ni->n", axis, axis))
        phi = np.arctan2(size, np.einsum("ni,ni->n", a, d))
        kappa = (r * r + dist * dist - reach * reach) / np.maximum(2.0 * r * dist, 1e-300)
        theta = np.where(kappa <= np.cos(phi), 0.0, np.where(kappa >= 1.0, phi, phi - np.arccos(np.clip(kappa, -1.0, 1.0))))
        lean = axis / np.maximum(size, 1e-300)[:, None] * np.minimum(theta, max_lean)[:, None]
        angle = np.sqrt(np.einsum("ni,ni->n", lean, lean))
        u, c = lean / np.maximum(angle, 1e-300)[:, None], np.cos(angle)[:, None]
        want = pivot + (a * c + cross(u, a) * np.sin(angle)[:, None] + u * np.einsum("ni,ni->n", u, a)[:, None] * (1.0 - c))
        got = np.empty((n, 3))
        (carry.leaned_shoulder if jitted else carry.leaned_shoulder.py_func)(got, positions, 0, 2, goal, reach, max_lean)
        if jitted:
            assert_numpys(got, want)
        else:  # (plain Python's crosses are not fused as the compiled ones are)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.linalg.norm(got - positions[:, 2], axis=1).max() < 1e-12  # (in reach: no lean)
