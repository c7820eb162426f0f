"""The 1-D filters the edit smooths its curves with, ``scipy.ndimage``'s numbers to the bit, and its
windows' blend weights, numpy's, in one pass each (exact kernels: the same order of operations, no
fast-math)."""

import numpy as np

from .jit import exact_kernel


@exact_kernel
def _reflect(k, n):
    """Index ``k`` of a line of ``n`` samples extended by ``mode="reflect"`` (``d c b a | a b c d | d c b a``)."""
    k %= 2 * n
    return 2 * n - 1 - k if k >= n else k


@exact_kernel
def uniform_nearest(out, v, size):
    """out: (N, C): each row of ``v`` (C, N) averaged over ``size`` samples into a column,
    the ends extended by their end values: ``scipy.ndimage.uniform_filter1d(v[c], size,
    mode="nearest")`` to the bit (its running sum: the first window summed in order, then each
    step adds the sample entering less the one leaving; every mean the sum over ``size``)."""
    n, left = v.shape[1], size // 2
    for c in range(v.shape[0]):
        acc = 0.0
        for k in range(size):
            acc += v[c, min(max(k - left, 0), n - 1)]
        out[0, c] = acc / size
        for i in range(1, n):
            acc += v[c, min(max(i - 1 + size - left, 0), n - 1)] - v[c, min(max(i - 1 - left, 0), n - 1)]
            out[i, c] = acc / size


@exact_kernel
def _extended(x, left, right):
    """(left + N + right,) ``x`` (N,) extended by ``left`` samples before it and ``right`` after, ``mode="reflect"``."""
    n = x.shape[0]
    out = np.empty(left + n + right)
    for k in range(out.shape[0]):
        i = k - left
        out[k] = x[i] if 0 <= i < n else x[_reflect(i, n)]
    return out


@exact_kernel
def smooth_up(out, x, size, weights):
    """out: (N,) ``x`` (N,), finite, smoothed without going below it anywhere: its running maximum
    over ``size`` samples (``scipy.ndimage.maximum_filter1d(x, size)``), then correlated with the
    symmetric ``weights`` (2r + 1,) (``correlate1d``'s order: the centre's product, then each
    mirrored pair summed and weighted, outermost first), both with ``mode="reflect"``, then
    ``np.maximum`` with ``x`` (``mocap.edit.tasks.smooth_up``). The running maximum keeps a
    queue of the samples that may still be the largest (each in and out once)."""
    n, left, r = x.shape[0], size // 2, weights.shape[0] // 2
    line = _extended(x, left, size - left - 1)
    queue = np.empty(line.shape[0], np.int64)
    head, tail = 0, 0
    peaks = np.empty(n)
    for k in range(line.shape[0]):
        while tail > head and line[queue[tail - 1]] <= line[k]:
            tail -= 1
        queue[tail] = k
        tail += 1
        if queue[head] <= k - size:
            head += 1
        if k >= size - 1:
            peaks[k - size + 1] = line[queue[head]]
    smooth = _extended(peaks, r, r)
    for i in range(n):
        acc = smooth[i + r] * weights[r]
        for j in range(-r, 0):
            acc += (smooth[i + r + j] + smooth[i + r - j]) * weights[r + j]
        out[i] = acc if acc >= x[i] else x[i]


@exact_kernel
def window_weights(out, start, stop, ease_in, ease_out, curve):
    """out (F,): ``mocap.edit.tasks.window_weights``' blend weights, numpy's numbers: 0 outside
    ``[start, stop)``, inside the least of ``(f - start + 1) / ease_in`` and ``(stop - f) /
    ease_out`` (``ease_in``, ``ease_out`` the ease frames plus one) clipped to [0, 1] along
    ``curve``: 0 ``linear``, 1 ``smoothstep``, 2 ``smootherstep``."""
    for f in range(out.shape[0]):
        t = float(f)
        if t < start or t >= stop:
            out[f] = 0.0
            continue
        a, b = (t - start + 1.0) / ease_in, (stop - t) / ease_out
        x = a if a <= b else b
        x = x if x > 0.0 else 0.0
        x = x if x < 1.0 else 1.0
        if curve == 1:
            x = x * x * (3.0 - 2.0 * x)
        elif curve == 2:
            x = x * x * x * (x * (6.0 * x - 15.0) + 10.0)
        out[f] = x
