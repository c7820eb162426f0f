"""The pelvis's carry: its travel's steps (``kernels.carry``) against numpy's numbers."""

import numpy as np
import pytest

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

    from mocap.edit.reach import _gaussian

    rng = np.random.default_rng(9)
    for n in (1, 3, 40, 523):
        v = np.cumsum(rng.normal(size=(n, 3)), axis=0)
        for sigma in (1.0, 3.0, 12.5):
            got = np.empty_like(v)
            (carry.smooth_nearest if jitted else carry.smooth_nearest.py_func)(got, v, np.asarray(_gaussian(sigma)))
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
