"""``mocap.kernels.smoothing`` against scipy's and numpy's own numbers, bit for bit."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, uniform_filter1d

from mocap.edit.tasks import linear, smooth_up, smoothstep, smootherstep, window_weights
from mocap.kernels.smoothing import uniform_nearest

RNG = np.random.default_rng(24)


@pytest.mark.parametrize("n", [1, 2, 5, 37, 524])
def test_smooth_up_is_scipys(n):
    for frame_time, seconds in [(1 / 30, 0.05), (1 / 120, 0.1), (1 / 60, 0.3), (0.1, 0.05)]:
        x = np.abs(RNG.standard_normal(n)) * 10.0 ** RNG.uniform(-3, 3)
        x[: n // 3] = 0.0
        sigma = max(1.0, seconds / frame_time)
        expected = np.maximum(gaussian_filter1d(maximum_filter1d(x, int(4 * sigma) + 1), sigma, truncate=2.0), x)
        assert smooth_up(x, frame_time, seconds).tobytes() == expected.tobytes()


@pytest.mark.parametrize("n, size", [(1, 1), (3, 5), (40, 4), (524, 5)])
def test_uniform_nearest_is_scipys(n, size):
    v = RNG.standard_normal((2, n)) * 100.0
    v[1, n // 2] = np.inf
    out = np.empty((n, 2))
    uniform_nearest(out, v, size)
    with np.errstate(invalid="ignore"):
        expected = np.stack([uniform_filter1d(row, size, mode="nearest") for row in v], axis=1)
    np.testing.assert_array_equal(out, expected)


def test_window_weights_are_numpys():
    for _ in range(200):
        n = int(RNG.integers(1, 300))
        start, stop = sorted(int(v) for v in RNG.integers(-5, n + 5, 2))
        ease_in, ease_out = (int(v) for v in RNG.integers(0, 40, 2))
        t = np.arange(n, dtype=np.float64)
        for curve in (linear, smoothstep, smootherstep):
            expected = curve(np.minimum((t - start + 1) / (ease_in + 1), (stop - t) / (ease_out + 1)))
            expected[(t < start) | (t >= stop)] = 0.0
            assert window_weights(n, start, stop, ease_in, ease_out, curve).tobytes() == expected.tobytes()
