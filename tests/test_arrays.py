"""mocap.arrays gives numpy's own numbers, bit for bit (it only skips numpy's per-call cost)."""

import numpy as np
import pytest

from mocap.arrays import median, norms, percentile


@pytest.mark.parametrize("shape", [(1,), (2,), (7,), (10,), (524,), (101, 3), (100, 3)])
def test_median_is_numpys_bit_for_bit(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(50):
        a = rng.standard_normal(shape) * 10.0 ** rng.integers(-3, 4)
        assert np.array_equal(median(a), np.median(a, axis=0))
    a[len(a) // 2] = np.nan
    assert np.array_equal(median(a), np.median(a, axis=0), equal_nan=True)


def test_percentile_and_norms_match_numpy():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((333, 3))
    assert np.array_equal(percentile(a, 2), np.percentile(a, 2, axis=0))
    assert np.allclose(norms(a), np.linalg.norm(a, axis=1), rtol=1e-15, atol=0.0)
    huge = np.array([[1e200, 1e200, 0.0], [np.inf, 0.0, 0.0], [3.0, 4.0, 0.0]])
    assert np.allclose(norms(huge), [np.sqrt(2.0) * 1e200, np.inf, 5.0], rtol=1e-15)


@pytest.mark.parametrize("jitted", [True, False])
def test_norms_of_3_vectors_are_einsums_bit_for_bit(jitted, monkeypatch):
    """(N, 3) lengths (one kernel call where each vector's components are adjacent) equal numpy's
    einsum-and-sqrt to the bit, rows contiguous or strided, components reversed or apart (einsum
    sums those in another order), with NaN and overflow as numpy has them."""
    import mocap.arrays
    from mocap.kernels.measures import lengths

    if not jitted:
        monkeypatch.setattr(mocap.arrays, "lengths", lengths.py_func)
    rng = np.random.default_rng(5)
    a = rng.standard_normal((4000, 3)) * 10.0 ** rng.integers(-6, 7, (4000, 1))
    for v in (a, a[::3], a[:, ::-1], np.asfortranarray(a)):
        assert np.array_equal(norms(v), np.sqrt(np.einsum("...i,...i->...", v, v)))
    odd = np.array([[np.nan, 1.0, 1.0], [1e200, 1e200, 0.0], [-np.inf, 0.0, 0.0]])
    assert np.array_equal(norms(odd), [np.nan, np.sqrt(2.0) * 1e200, np.inf], equal_nan=True)
