"""Foot kernels, jitted and plain: contacts grown and their short gaps closed (hold_contacts), and
the offsets that keep a held foot's pivot still and ease it on and off (hold_offsets)."""

import numpy as np
import pytest

from mocap.kernels import feet


def _runs(mask):
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return edges.reshape(-1, 2)


@pytest.mark.parametrize("jitted", [True, False])
def test_contacts_grow_into_loose_frames_and_close_short_gaps(jitted):
    run = feet.hold_contacts if jitted else feet.hold_contacts.py_func
    rng = np.random.default_rng(5)
    for _ in range(200):
        down = rng.random(60) < 0.3
        loose = down | (rng.random(60) < 0.5)
        out = np.empty(60, bool)
        run(out, down, loose, 3, 2)
        grown = down.copy()  # plainly: each run of down grows into loose frames, at most 3 each way
        for a, b in _runs(down):
            lo = a
            while lo > max(a - 3, 0) and loose[lo - 1]:
                lo -= 1
            hi = b
            while hi < min(b + 3, 60) and loose[hi]:
                hi += 1
            grown[lo:hi] = True
        for a, b in _runs(~grown):  # then gaps of at most 2 frames between contacts close
            if a > 0 and b < 60 and b - a <= 2:
                grown[a:b] = True
        np.testing.assert_array_equal(out, grown)


@pytest.mark.parametrize("jitted", [True, False])
def test_held_pivots_stay_still_and_the_foot_eases_on_and_off(jitted):
    run = feet.hold_offsets if jitted else feet.hold_offsets.py_func
    rng = np.random.default_rng(6)
    n = 300
    points = np.cumsum(rng.normal(scale=0.3, size=(2, n, 3)), axis=1)  # a heel and a toe drifting about
    holds = np.array([[20, 70], [74, 120], [180, 240]])  # a short lift (4 frames), then a long one
    pivot = np.full(n, -1)
    for a, b in holds:
        pivot[a:b] = 0
        pivot[(a + b) // 2:b] = 1  # heel first, then the toe
    offset, weight = np.empty((n, 3)), np.empty(n)
    run(offset, weight, points, pivot, holds[:, 0].copy(), holds[:, 1].copy(), 6, 0.5, 0, 2)
    if jitted:
        other_offset, other_weight = np.empty((n, 3)), np.empty(n)
        feet.hold_offsets.py_func(other_offset, other_weight, points, pivot, holds[:, 0].copy(), holds[:, 1].copy(), 6, 0.5, 0, 2)
        np.testing.assert_allclose(offset, other_offset, atol=1e-12)
        np.testing.assert_allclose(weight, other_weight, atol=1e-12)
    placed = points[np.maximum(pivot, 0), np.arange(n)] + offset
    for a, b in holds[1:2].tolist() + [[180, 240]]:  # away from the short lift's hand-over, each pivot's turn stands still
        for lo, hi in ((a + 4, (a + b) // 2), ((a + b) // 2, b - 4)):
            assert np.ptp(placed[lo:hi], axis=0).max() < 1e-9
    first = holds[0]
    heel = slice(first[0], (first[0] + first[1]) // 2)
    np.testing.assert_allclose(placed[heel], np.broadcast_to(points[0, heel].mean(0), placed[heel].shape), atol=1e-9)  # its mean place
    assert np.all((weight >= 0) & (weight <= 1)) and np.all(weight[pivot >= 0] == 1.0)
    assert np.all(weight[70:74] == 1.0)  # carried across the short lift
    assert weight[120] < 1.0 and weight[150] == 0.0 and weight[179] > 0.0  # off the hold from rest, onto the next
    assert weight[0] == 0.0 and 0.0 < weight[19] < 1.0  # eased onto the first hold
    assert np.abs(np.diff(weight)).max() <= 1.5 / 7 + 1e-9  # eased over at least blend + 1 frames (smoothstep's peak slope 1.5)
