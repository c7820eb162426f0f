"""Small-array statistics without numpy's fixed cost per call.

An edit makes hundreds of reductions over one clip's (F,) and (F, 3) arrays, where numpy's
general routines (``np.percentile``, ``np.linalg.norm(v, axis=1)``) spend most of their time
before touching the data (CHANGELOG, issue 16). These give the same numbers.
"""

import math

import numpy as np

from mocap.kernels.measures import lengths


def percentile(a, q):
    """The ``q``th percentile (0 to 100) of ``a`` (F, ...) along its first axis, interpolated
    linearly between order statistics as ``np.percentile``'s default, to the bit (from the
    upper one past the midpoint, as numpy's ``_lerp``); (...) or a float."""
    a = np.asarray(a, np.float64)
    x = (a.shape[0] - 1) * (q / 100.0)
    lo = int(x)
    hi = min(lo + 1, a.shape[0] - 1)
    part = np.partition(a, (lo, hi) if hi > lo else lo, axis=0)
    t, step = x - lo, part[hi] - part[lo]
    return part[hi] - step * (1.0 - t) if t >= 0.5 else part[lo] + step * t


def median(a):
    """The median of ``a`` (F, ...) along its first axis, as ``np.median``'s (NaN where one is
    NaN; the mean of the middle two of an even count); (...) or a float."""
    a = np.asarray(a, np.float64)
    n = a.shape[0]
    if n == 0:
        return np.median(a, axis=0)  # (NaN, with numpy's warning)
    k = n // 2
    part = np.partition(a, (k - 1, k, n - 1) if n % 2 == 0 else (k, n - 1), axis=0)
    mid = (part[k - 1] + part[k]) / 2.0 if n % 2 == 0 else part[k]
    return np.where(np.isnan(part[-1]), np.nan, mid) if np.ndim(mid) else (np.nan if np.isnan(part[-1]) else mid)


def norms(v):
    """(...,) lengths of vectors (..., 3) (or any last axis); finite wherever the length is,
    however large the components (those whose squares overflow are measured by scaling)."""
    if isinstance(v, np.ndarray) and v.ndim == 2 and v.shape[1] == 3 and v.dtype == np.float64 and v.strides[1] == 8:
        # (N, 3), each vector's components adjacent (einsum's order then): one kernel call
        out = np.empty(len(v))
        if not lengths(out, v):
            return out
    else:
        out = np.sqrt(np.einsum("...i,...i->...", v, v))  # (einsum overflows without a warning)
    big = np.isinf(out)
    if big.any():
        big &= np.isfinite(v).all(-1)
        w = v[big]
        top = np.abs(w).max(-1)
        with np.errstate(over="ignore", invalid="ignore"):
            out[big] = top * np.sqrt(np.einsum("...i,...i->...", w / top[..., None], w / top[..., None]))
    return out


def unit(v):
    """Vectors (..., 3) scaled to length 1 (zero ones stay zero)."""
    return v / np.maximum(norms(v), 1e-300)[..., None]


def unit_vector(v):
    """``unit`` of one vector (3,), the same numbers without numpy's cost per call (its length
    summed as numpy's einsum sums three squares: (x^2 + z^2) + y^2)."""
    x, y, z = v.tolist()
    size = math.sqrt((x * x + z * z) + y * y)
    return v / max(size, 1e-300) if math.isfinite(size) else unit(v)
