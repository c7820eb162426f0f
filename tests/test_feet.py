"""Foot kernels, jitted and plain: contacts grown and their short gaps closed (hold_contacts), and
the offsets that keep a held foot's pivot still and ease it on and off (hold_offsets), a held
foot stretched towards a straight knee rolled onto its toe or lifted, softly (heel_rise), and a
landing foot's knee changed from its free path only as the hold grows (landing_bends), and a held
knee's change from the capture smoothed within a few millimetres of sinking (knee_shape: numpy's
and scipy's numbers, bit for bit)."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d, minimum_filter1d

from conftest import assert_numpys
from mocap.kernels import feet, measures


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
    offset, weight, landing = np.empty((n, 3)), np.empty(n), np.empty(n, np.int64)
    run(offset, weight, landing, points, pivot, holds[:, 0].copy(), holds[:, 1].copy(), 6, 0.5, 0, 2)
    if jitted:
        other_offset, other_weight, other_landing = np.empty((n, 3)), np.empty(n), np.empty(n, np.int64)
        feet.hold_offsets.py_func(other_offset, other_weight, other_landing, points, pivot, holds[:, 0].copy(),
                                  holds[:, 1].copy(), 6, 0.5, 0, 2)
        np.testing.assert_allclose(offset, other_offset, atol=1e-12)
        np.testing.assert_allclose(weight, other_weight, atol=1e-12)
        np.testing.assert_array_equal(landing, other_landing)
    placed = points[np.maximum(pivot, 0), np.arange(n)] + offset
    for a, b in holds[1:2].tolist() + [[180, 240]]:  # away from the short lift's hand-over, each pivot's turn stands still
        for lo, hi in ((a + 4, (a + b) // 2), ((a + b) // 2, b - 4)):
            assert np.ptp(placed[lo:hi], axis=0).max() < 1e-9
    first = holds[0]
    heel = slice(first[0], (first[0] + first[1]) // 2)
    np.testing.assert_allclose(placed[heel], np.broadcast_to(points[0, heel].mean(0), placed[heel].shape), atol=1e-9)  # its mean place
    assert np.all((weight >= 0) & (weight <= 1)) and np.all(weight[pivot >= 0] == 1.0)
    assert np.all(weight[70:74] == 1.0)  # carried across the short lift
    assert weight[120] < 1.0 and weight[150] == 0.0 and weight[179] > 0.0  # off the hold, onto the next
    leaving = np.flatnonzero((np.arange(n) >= 120) & (weight > 0.0) & (np.arange(n) < 150))
    np.testing.assert_allclose(offset[leaving], np.broadcast_to(offset[119], (leaving.size, 3)))  # its last offset fading: the
    # foot lifts off at the capture's pace, not held on at rest
    assert weight[0] == 0.0 and 0.0 < weight[19] < 1.0  # eased onto the first hold
    assert np.abs(np.diff(weight)).max() <= 1.5 / 7 + 1e-9  # eased over at least blend + 1 frames (smoothstep's peak slope 1.5)
    easing = np.flatnonzero(landing >= 0)  # the frames easing onto a hold name its first frame: onto the first and the third
    assert set(landing[easing]) == {20, 180} and np.all((easing < landing[easing]) & (landing[easing] - easing <= 7))
    assert np.all((weight[easing] > 0) & (weight[easing] < 1)) and np.all(weight[landing[easing] - 1] > weight[easing[0]])
    assert weight[121] < 1.0 and landing[121] == -1  # (leaving a hold is not landing)


def _soft(d, onset, reach):  # soft IK's exponential, plainly
    return d if d <= onset else onset + (reach - onset) * (1.0 - np.exp(-(d - onset) / (reach - onset)))


@pytest.mark.parametrize("jitted", [True, False])
def test_a_stretched_held_foot_rolls_onto_its_toe_or_lifts_its_heel_to_the_soft_reach(jitted):
    run = feet.heel_rise if jitted else feet.heel_rise.py_func
    rng = np.random.default_rng(7)
    n, up = 400, np.array([0.0, 1.0, 0.0])
    hips = rng.normal(scale=0.2, size=(n, 3)) + [0.0, 1.0, 0.0]
    ankles = hips + rng.normal(scale=0.05, size=(n, 3)) + [0.0, -0.85, 0.0]  # about the leg's length below
    tips = ankles + np.stack([0.03 * rng.normal(size=n), -0.08 + 0.01 * rng.normal(size=n), 0.15 + 0.02 * rng.normal(size=n)], 1)
    targets = ankles + rng.normal(scale=0.08, size=(n, 3))
    weights = np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0.2, 1.0, n))
    rolls = rng.random(n) < 0.6
    onset, reach = np.full(n, 0.8), 0.9
    out, turns = targets.copy(), np.empty((n, 4))
    rolled = run(out, turns, ankles, tips, hips, weights, rolls, onset, reach, up, np.radians(30.0))
    far = np.linalg.norm(targets - hips, axis=1)
    stretched = (weights > 0) & (far > onset)
    assert rolled == (stretched & rolls).sum() > 50 and (stretched & ~rolls).sum() > 50
    kept = ~stretched
    np.testing.assert_array_equal(out[kept], targets[kept])  # not held, or within the onset: as it was
    np.testing.assert_array_equal(turns[kept | ~rolls], np.tile([1.0, 0.0, 0.0, 0.0], ((kept | ~rolls).sum(), 1)))
    want = np.array([f - w * (f - _soft(f, 0.8, reach)) for f, w in zip(far, weights)])
    now = np.linalg.norm(out - hips, axis=1)
    heel = stretched & ~rolls  # lifted straight up to the soft distance, or as far as lifting brings it
    np.testing.assert_allclose(out[heel][:, [0, 2]], targets[heel][:, [0, 2]], atol=1e-12)
    assert np.all(out[heel, 1] >= targets[heel, 1])
    lifted = heel & (out[:, 1] > targets[:, 1])
    np.testing.assert_allclose(now[lifted], want[lifted], atol=1e-9)
    toe = stretched & rolls  # turned about the toes' tip (where the target puts it), heel up, at most 30 degrees
    tip = targets + tips - ankles
    np.testing.assert_allclose(np.linalg.norm(out - tip, axis=1)[toe], np.linalg.norm(ankles - tips, axis=1)[toe], atol=1e-9)
    angle = 2.0 * np.arccos(np.clip(turns[:, 0], -1.0, 1.0))
    assert np.all(angle[toe] <= np.radians(30.0) + 1e-9) and np.all(out[toe, 1] >= targets[toe, 1] - 1e-12)
    np.testing.assert_allclose(np.linalg.norm(turns, axis=1), 1.0, atol=1e-12)
    free = toe & (angle < np.radians(30.0) - 1e-6) & (angle > 0)  # not at the bound: brought to the soft distance
    assert free.sum() > 20
    np.testing.assert_allclose(now[free], want[free], atol=1e-9)


def _bend(d, upper, lower):  # radians a hinge is bent with its ends d apart, plainly
    return np.pi - np.arccos(np.clip((upper ** 2 + lower ** 2 - d ** 2) / (2 * upper * lower), -1.0, 1.0))


@pytest.mark.parametrize("jitted", [True, False])
def test_a_landing_knee_changes_from_its_free_path_only_as_the_hold_grows(jitted):
    run = feet.landing_bends if jitted else feet.landing_bends.py_func
    rng = np.random.default_rng(8)
    n, upper, lower = 400, 0.45, 0.42
    hips = rng.normal(scale=0.2, size=(n, 3)) + [0.0, 1.0, 0.0]
    free = hips + [0.0, -0.84, 0.0] + rng.normal(scale=0.06, size=(n, 3))  # near straight, about the leg's length below
    pull = np.stack([rng.normal(scale=0.05, size=n), np.zeros(n), rng.normal(scale=0.05, size=n)], 1)
    weights = rng.uniform(0.0, 1.0, n)
    across = weights[:, None] * pull
    targets = free + across
    landing = np.where(rng.random(n) < 0.7, rng.integers(0, n, n), -1)
    held = landing < 0
    weights[held] = 1.0
    landing[landing >= 0] = np.flatnonzero(held)[rng.integers(0, held.sum(), (landing >= 0).sum())]  # onto held frames
    out = targets.copy()
    run(out, across, landing, weights, hips, free, upper, lower)
    np.testing.assert_array_equal(out[held], targets[held])  # held frames as they were
    f = np.flatnonzero(~held)
    e = landing[f]
    share = np.einsum("ni,ni->n", targets[f] - out[f], across[f]) / np.einsum("ni,ni->n", across[f], across[f])
    np.testing.assert_allclose(out[f], targets[f] - share[:, None] * across[f], atol=1e-12)  # taken back along the pull ...
    assert np.all((share >= -1e-12) & (share <= 1.0 + 1e-12))  # ... by a share of it

    def dist(p, q):
        return np.linalg.norm(p - q, axis=1)

    change = _bend(dist(targets[e], hips[e]), upper, lower) - _bend(dist(free[e], hips[e]), upper, lower)
    want = np.clip(_bend(dist(free[f], hips[f]), upper, lower) + weights[f] * change, 0.0, np.pi)
    reach = np.sqrt(upper ** 2 + lower ** 2 + 2 * upper * lower * np.cos(want))
    got = dist(out[f], hips[f])
    met = np.abs(got - reach) < 1e-9
    assert met.sum() > 50  # the knee bent as wanted where a share of the pull gets it there, ...
    line = [dist(targets[f] - s * across[f], hips[f]) for s in np.linspace(0.0, 1.0, 201)]
    assert np.all(np.abs(got - reach)[~met] <= np.min(np.abs(np.array(line) - reach), axis=0)[~met] + 1e-9)  # ... else nearest
    took = f[met & (share > 1e-6)]  # the least share that does: no smaller one crosses that distance
    assert took.size > 20
    for k, s, r in zip(took, share[met & (share > 1e-6)], reach[met & (share > 1e-6)]):
        gap = np.linalg.norm(targets[k] - np.linspace(0.0, s - 1e-6, 50)[:, None] * across[k] - hips[k], axis=1) - r
        assert np.all(gap > 0) or np.all(gap < 0)


def _knee_shape_plainly(targets, ankles, hips, source, joints, knee, hip, weights, rest, floor, slope, up, across, near, slack,
                        soft_bend, margin, tolerance, sigma, passes):
    """knee_shape in numpy and scipy, as mocap.edit.feet had it before the kernel (norms: numpy's einsum)."""
    def norms(v):
        return np.sqrt(np.einsum("...i,...i->...", v, v))

    def bends(d):
        return np.pi - np.arccos(np.clip((thigh * thigh + shin * shin - d * d) / (2.0 * thigh * shin), -1.0, 1.0))

    axis = int(np.argmax(np.abs(up)))
    j = joints[0]
    frames = (weights > 0.0) & (np.abs(targets - ankles).max(1) > tolerance)
    points = source[:, joints] + (targets - source[:, j])[:, None]
    heights = up[axis] * points[..., axis]
    clearance = (heights - rest - floor - (slope[0] * points[..., across[0]] + slope[1] * points[..., across[1]])).min(1)
    above = heights - minimum_filter1d(np.where(frames[:, None], heights, np.inf), near, axis=0, mode="nearest")
    room = np.clip(np.minimum(clearance, above.min(1)), 0.0, slack)
    thigh, shin = norms(source[0, [knee, j]] - source[0, [hip, knee]])
    captured = np.maximum(bends(norms(source[:, j] - source[:, hip])), soft_bend)
    line = targets - hips
    d = norms(line)
    rise = line @ up
    change = bends(d) - captured
    lowered = np.sqrt(np.maximum(d * d - 2.0 * room * rise + room * room, 0.0))
    lo = np.where(frames, bends(np.minimum(lowered, np.maximum(d, margin * (thigh + shin)))) - captured, change)
    smooth = change
    for _ in range(passes):
        smooth = np.clip(gaussian_filter1d(smooth, sigma, mode="nearest", truncate=2.0), lo, change)
    moved = np.flatnonzero(smooth != change)
    want = np.sqrt(thigh * thigh + shin * shin + 2.0 * thigh * shin * np.cos(captured[moved] + smooth[moved]))
    b = rise[moved]
    v = b + np.sqrt(np.maximum(b * b - d[moved] ** 2 + want * want, 0.0))
    out = targets.copy()
    out[moved] -= np.clip(v, 0.0, room[moved])[:, None] * up
    return out, moved.size


@pytest.mark.parametrize("jitted", [True, False])
@pytest.mark.parametrize("up", [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)])
def test_a_held_knee_keeps_its_captured_shape_as_numpy_and_scipy_smooth_it(jitted, up):
    run = feet.knee_shape if jitted else feet.knee_shape.py_func
    rng = np.random.default_rng(9)
    up = np.array(up)
    axis = int(np.argmax(np.abs(up)))
    across = np.array([i for i in range(3) if i != axis])
    n, thigh, shin, sigma = 300, 0.45, 0.42, 7.2
    t = np.arange(n) / 120.0
    source = np.zeros((n, 5, 3))  # hip, knee, ankle, toe, toe tip
    source[:, 0, across[0]] = 0.8 * t
    source[:, 0] += up * (0.85 + 0.02 * np.sin(9.0 * t))[:, None]
    bend = np.radians(12.0 + 10.0 * np.sin(7.0 * t) ** 2)  # the capture's knee, near straight
    reach = np.sqrt(thigh ** 2 + shin ** 2 + 2 * thigh * shin * np.cos(bend))
    source[:, 2] = source[:, 0] - up * reach[:, None]
    source[:, 1] = source[:, 0] - up * thigh
    source[0, 1] = source[0, 0] - up * thigh
    source[0, 2] = source[0, 1] - up * shin  # (frame 0 gives the bones' lengths)
    source[:, 3] = source[:, 2] - 0.07 * up
    source[:, 3, across[0]] += 0.12
    source[:, 4] = source[:, 3]
    source[:, 4, across[0]] += 0.05
    hips = source[:, 0] - 0.01 * up  # the pelvis lowered a little
    targets = source[:, 2] + rng.normal(scale=0.002, size=(n, 3))  # a held foot's targets, off the capture's path
    weights = np.where((t % 1.0) < 0.6, 1.0, 0.0)
    joints, rest, floor = np.array([2, 3, 4]), np.array([0.08, 0.0, 0.0]), -0.1
    args = (source[:, 2], hips, source, joints, 1, 0, weights, rest, floor, np.array([0.01, -0.02]), up, across, 15, 0.003,
            np.radians(15.0), 0.999, 1e-9)
    x = np.arange(-int(2.0 * sigma + 0.5), int(2.0 * sigma + 0.5) + 1)
    smoothing = np.exp(-0.5 / (sigma * sigma) * x ** 2)
    want, moved = _knee_shape_plainly(targets, *args, sigma, 2)
    out = targets.copy()
    assert run(out, *args, smoothing / smoothing.sum(), 2) == moved > 20
    assert_numpys(out, want)
    sink = (targets - out) @ up
    assert np.all((sink >= 0.0) & (sink <= 0.003 + 1e-12)) and np.all(sink[weights == 0.0] == 0.0)  # down, by the slack at most
    np.testing.assert_array_equal(out[:, across], targets[:, across])  # (along up alone)


@pytest.mark.parametrize("jitted", [True, False])
@pytest.mark.parametrize("axis, sign", [(1, 1.0), (2, 1.0), (1, -1.0)])
def test_the_held_drop_and_the_floor_raise_give_numpys_numbers(jitted, axis, sign):
    """``held_drop`` (the pelvis lowered for a held foot out of reach) and ``floor_raise`` (an ankle
    raised to keep its sole over the ground) as the numpy they replace computes them, bit for bit."""
    drop_run = feet.held_drop if jitted else feet.held_drop.py_func
    raise_run = feet.floor_raise if jitted else feet.floor_raise.py_func
    rng = np.random.default_rng(4)
    n, reach, most = 400, 0.9, 0.12
    up = np.zeros(3)
    up[axis] = sign
    hips = rng.normal(scale=0.3, size=(n, 3)) + 0.95 * up
    shift = rng.normal(scale=0.05, size=(n, 3))
    targets = rng.normal(scale=0.4, size=(n, 3))
    held = rng.random(n) < 0.7
    for s in (None, shift):
        at = hips if s is None else hips - s
        d = targets - at
        rise = sign * d[:, axis]
        far = np.einsum("ni,ni->n", d, d)
        disc = rise * rise - far + reach * reach
        need = -rise - np.sqrt(np.maximum(disc, 0.0))
        start = rng.random(n) * 0.05
        want = np.maximum(start, np.where(held & (far > reach * reach) & (disc >= 0), np.clip(need, 0.0, most), 0.0))
        out = start.copy()
        drop_run(out, targets, hips[:, :], np.zeros((0, 3)) if s is None else s, held, reach, axis, sign, most)
        np.testing.assert_array_equal(out, want)
        assert 0.0 < (out > start).mean() < 1.0
    across = [i for i in range(3) if i != axis]
    source = rng.normal(scale=0.1, size=(n, 6, 3))
    joints, rest, floor = np.array([2, 4, 5]), np.array([0.06, 0.0, 0.0]), -0.02
    for slope in (None, np.array([0.1, -0.05])):
        def clearance(points):
            terrain = 0.0 if slope is None else slope[0] * points[..., across[0]] + slope[1] * points[..., across[1]]
            return (sign * points[..., axis] - rest - floor - terrain).min(1)
        points = source[:, joints]
        moved = points + (targets - points[:, 0])[:, None]
        want = np.maximum(np.minimum(clearance(points), 0.0) - clearance(moved), 0.0)
        out = np.empty(n)
        raise_run(out, targets, source, joints, rest, floor, np.zeros(2) if slope is None else slope, slope is not None, axis, sign,
                  *across)
        np.testing.assert_array_equal(out, want)
        assert 0.0 < (out > 0).mean() < 1.0


def _signed_bends_plainly(p, r, legs, hinges, lo, hi):
    a, b, c = legs.T
    scale = np.maximum(np.linalg.norm(p[0, b] - p[0, a], axis=1) * np.linalg.norm(p[0, c] - p[0, b], axis=1), 1e-300)
    at = p[lo:hi]
    normal = np.cross(at[:, b] - at[:, a], at[:, c] - at[:, b])
    q = r[lo:hi][:, a]  # the hinge axis into the world: v + 2 w (u x v) + 2 u x (u x v)
    u, w = q[..., 1:], q[..., :1]
    t = 2.0 * np.cross(u, hinges[None])
    axes = hinges[None] + w * t + np.cross(u, t)
    sines = np.einsum("nli,nli->nl", normal, axes) / scale
    cosines = np.einsum("nli,nli->nl", at[:, b] - at[:, a], at[:, c] - at[:, b]) / scale
    return np.degrees(np.arctan2(sines, cosines))


def _dips_plainly(bend, w, deg):
    out = []
    for i in range(w, bend.size - w):
        before, after = bend[i - w:i], bend[i + 1:i + w + 1]
        if bend[i] < before.min() and bend[i] <= after.min() and min(before.max(), after.max()) - bend[i] >= deg:
            out.append(i)
    return np.array(out, np.int64)


@pytest.mark.parametrize("jitted", [True, False])
def test_strained_dips_marks_a_knee_dipping_more_often_than_the_captures(jitted):
    """``strained_dips``: a knee's sharp dips over a span (signed bends, a dip ``w`` frames either
    side ``deg`` under the highest) marked where the working pose has more than the capture's plus
    ``extra``: the edited leg's three dips inside the frames, none on the unchanged leg."""
    run = feet.strained_dips if jitted else feet.strained_dips.py_func
    n, w, deg = 240, 6, 5.0
    t = np.arange(n) / 120.0
    legs = np.array([[0, 1, 2], [3, 4, 5]])
    hinges = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])

    def pose(extra_bend):
        p = np.zeros((n, 6, 3))
        r = np.zeros((n, 6, 4))
        r[..., 0] = 1.0
        for k, (hip, knee, ankle) in enumerate(legs):
            bend = np.radians(20.0 + 8.0 * np.sin(3.0 * t)) - (extra_bend if k == 0 else 0.0)
            p[:, hip] = (0.2 * k, 1.0, 0.0)
            p[:, knee] = p[:, hip] + (0.0, -0.45, 0.0)
            p[:, ankle] = p[:, knee] + 0.42 * np.stack([np.zeros(n), -np.cos(bend), -np.sin(bend)], axis=1)
        return p, r

    dips = np.zeros(n)
    for f in (50, 110, 170, 220):
        dips += np.radians(12.0) * np.exp(-0.5 * ((np.arange(n) - f) / 1.5) ** 2)
    (p, r), (sp, sr) = pose(dips), pose(0.0)
    bends = _signed_bends_plainly(p, r, legs, hinges, 10, n)
    want = _dips_plainly(bends[:, 0], w, deg) + 10
    assert want.tolist() == [50, 110, 170, 220] and not _dips_plainly(bends[:, 1], w, deg).size
    inside = np.zeros(n, bool)
    inside[30:200] = True
    scale = np.linalg.norm(p[0, legs[:, 1]] - p[0, legs[:, 0]], axis=1) * np.linalg.norm(p[0, legs[:, 2]] - p[0, legs[:, 1]], axis=1)
    for extra, marked in ((1, [50, 110, 170]), (3, [])):
        out = np.zeros(n, bool)
        run(out, p, r, sp, sr, legs, hinges, scale, scale, 10, n, inside, w, deg, extra)
        assert np.flatnonzero(out).tolist() == marked


@pytest.mark.parametrize("jitted", [True, False])
@pytest.mark.parametrize("axis, sign", [(1, 1.0), (2, 1.0)])
def test_points_down_gives_numpys_contacts_and_speeds(jitted, axis, sign):
    """``points_down``: each foot point's speed across the ground (np.gradient's differences) and
    its contacts (low within a band over its 2nd-percentile height and slow, grown and closed by
    ``hold_contacts``) as numpy computes them, bit for bit."""
    run = feet.points_down if jitted else feet.points_down.py_func
    rng = np.random.default_rng(5)
    n, ft = 360, 1.0 / 120.0
    t = np.arange(n) * ft
    across = [i for i in range(3) if i != axis]
    positions = rng.normal(scale=0.002, size=(n, 4, 3))
    for k, phase in ((1, 0.0), (3, 0.4)):  # a heel and a toe stepping: down (low, still) over part of each second
        swing = np.clip(np.sin(2 * np.pi * (t + phase)), 0.0, None)
        positions[:, k, axis] += sign * 0.1 * swing
        positions[:, k, across[0]] += 0.5 * np.cumsum(swing) * ft
    joints, low, firm, loose = np.array([1, 3]), 0.02, 0.1, 0.2
    down, speeds = np.empty((2, n), bool), np.empty((2, n))
    run(down, speeds, positions, joints, axis, sign, *across, ft, low, firm, loose, 6, 6)
    for p, j in enumerate(joints):
        h = positions[:, j][:, across]
        want = np.linalg.norm(np.gradient(h, axis=0), axis=1) / ft
        np.testing.assert_array_equal(speeds[p], want)
        height = sign * positions[:, j, axis]
        lowish = height <= np.percentile(height, 2) + low
        held = np.empty(n, bool)
        feet.hold_contacts(held, lowish & (want <= firm), lowish & (want <= loose), 6, 6)
        np.testing.assert_array_equal(down[p], held)
        assert 0.1 < down[p].mean() < 0.9


@pytest.mark.parametrize("jitted", [True, False])
def test_sharp_dips_are_the_sliding_windows_ones(jitted):
    """``sharp_dips`` (the edit's, ``mocap.edit.feet.sharp_dips``, through the report's kernel): the
    frames lower than the ``w`` before, no higher than the ``w`` after and ``deg`` under the highest
    on each side, as a plain sliding window finds them (none near a NaN)."""
    kernel = measures.sharp_dips if jitted else measures.sharp_dips.py_func

    def run(dips, bend, w, deg):
        mask = np.empty((bend.size, 1), bool)
        kernel(mask, bend.reshape(-1, 1), w, deg)
        found = np.flatnonzero(mask[:, 0])
        dips[:found.size] = found
        return found.size
    rng = np.random.default_rng(6)
    i = np.arange(600)
    bend = 20.0 + 10.0 * np.sin(0.01 * i) + rng.normal(scale=0.2, size=i.size)
    for f in (50, 150, 250, 302, 450):  # (302: beside the NaN)
        bend -= 8.0 * np.exp(-2.0 * (i - f) ** 2)
    bend[300] = np.nan
    for w in (1, 3, 6):
        dips = np.empty(bend.size, np.int64)
        found = dips[:run(dips, bend, w, 5.0)]
        want = [i for i in _dips_plainly(np.nan_to_num(bend, nan=np.inf), w, 5.0) if abs(i - 300) > w]
        assert found.tolist() == want and len(want) > 3
    assert run(np.empty(5, np.int64), bend[:5], 3, 5.0) == 0
