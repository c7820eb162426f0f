"""Three-joint limb kernels (poles, bend-axis twists) against plain numpy, jitted and not."""

import numpy as np
import pytest

from kernels import limb

SURE = np.radians(5.0)


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def _bentness(limbs):
    u, v = limbs[:, 1] - limbs[:, 0], limbs[:, 2] - limbs[:, 1]
    x = np.clip(np.linalg.norm(np.cross(u, v), axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1)) / np.sin(SURE), 0, 1)
    return x * x * (3 - 2 * x)


def _arc(a, b, v):
    t, c = np.cross(a, b), np.einsum("ni,ni->n", a, b)[:, None]
    return v * c + np.cross(t, v) + t * np.einsum("ni,ni->n", t, v)[:, None] / (1 + c)


def reference_poles(limbs, targets, hints):
    b, m, e = limbs[:, 0], limbs[:, 1], limbs[:, 2]
    axis = _unit(e - b)
    across = lambda v: v - np.einsum("ni,ni->n", v, axis)[:, None] * axis  # noqa: E731
    w = _bentness(limbs)[:, None]
    off = _unit(w * _unit(across(m - b)) + (1 - w) * _unit(across(hints)))
    return b + _arc(axis, _unit(targets - b), off) * np.linalg.norm(m - b, axis=1, keepdims=True)


def reference_twists(s, t):
    u0, u1 = s[:, 1] - s[:, 0], t[:, 1] - t[:, 0]
    n0, n1 = np.cross(u0, s[:, 2] - s[:, 1]), np.cross(u1, t[:, 2] - t[:, 1])
    a, b = _unit(u0), _unit(u1)
    m = _arc(a, b, n0)
    tau = np.arctan2(np.einsum("ni,ni->n", b, np.cross(m, n1)), np.einsum("ni,ni->n", m, n1))
    return tau * np.minimum(_bentness(s), _bentness(t))


@pytest.mark.parametrize("jitted", [True, False])
def test_limb_kernels_match_numpy(jitted):
    rng = np.random.default_rng(8)
    limbs, solved = rng.normal(size=(2000, 3, 3)), rng.normal(size=(2000, 3, 3))
    targets, hints = rng.normal(size=(2000, 3)), rng.normal(size=(2000, 3))
    poles, twists = np.empty((2000, 3)), np.empty(2000)
    (limb.capture_poles if jitted else limb.capture_poles.py_func)(poles, limbs, targets, hints, True, SURE)
    (limb.bend_twists if jitted else limb.bend_twists.py_func)(twists, limbs, solved, SURE)
    np.testing.assert_allclose(poles, reference_poles(limbs, targets, hints), atol=1e-9)
    np.testing.assert_allclose(twists, reference_twists(limbs, solved), atol=1e-9)
