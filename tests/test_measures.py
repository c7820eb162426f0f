"""Turns over a clip (``kernels.turns``) against scipy's rotations, jitted and as plain Python."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import assert_numpys
from mocap.kernels import measures as turns


def _local(motion, j):
    """(F,) scipy rotations of joint ``j`` in its parent's frame, from its channels (intrinsic order)."""
    sk = motion.skeleton
    order = "".join("XYZ"[a] for a in sk.rot_axes[j])
    return Rotation.from_euler(order, motion.channels[:, sk.rot_cols[j]], degrees=True)


@pytest.mark.parametrize("jit", [True, False])
def test_largest_local_turns_are_the_largest_joint_turn_a_frame(clip, jit):
    motion = clip[:40]
    sk = motion.skeleton
    joints = np.flatnonzero((sk.rot_cols >= 0).all(1))
    expected = np.max([(_local(motion, j)[1:] * _local(motion, j)[:-1].inv()).magnitude() for j in joints], axis=0)
    got = np.empty(motion.n_frames - 1)
    kernel = turns.largest_local_turns if jit else turns.largest_local_turns.py_func
    kernel(got, np.ascontiguousarray(motion.channels), sk.layout, joints)
    np.testing.assert_allclose(got, expected, atol=1e-7)  # (arccos near 1: ~sqrt(eps) radians)


@pytest.mark.parametrize("jit", [True, False])
def test_turn_gaps_are_the_largest_angle_between_turns(jit):
    rng = np.random.default_rng(3)
    a, b = (Rotation.random(50 * k, random_state=rng) for k in (3, 2))
    qa, qb = (np.roll(r.as_quat(), 1, axis=1).reshape(50, -1, 4) for r in (a, b))  # (w, x, y, z)
    pairs = (np.array([0, 2, 1]), np.array([1, 0, 1]))
    gap = np.empty(3)
    (turns.turn_gaps if jit else turns.turn_gaps.py_func)(gap, qa, qb, *pairs, 7)
    ra, rb = (Rotation.from_quat(np.roll(q, -1, axis=2).reshape(-1, 4)) for q in (qa, qb))
    for k, (i, j) in enumerate(zip(*pairs)):
        ta = ra[i::3] * ra[7 * 3 + i].inv()
        tb = rb[j::2] * rb[7 * 2 + j].inv()
        np.testing.assert_allclose(gap[k], (ta.inv() * tb).magnitude().max(), atol=1e-7)


@pytest.mark.parametrize("jit", [True, False])
def test_direction_and_position_gaps_of_two_clips(walk, jit):
    a = walk[:60].fk().positions
    b = walk[200:260].fk().positions * 1.7
    ix = walk.skeleton.index
    bones = np.array([[ix("LeftUpLeg"), ix("LeftLeg")], [ix("RightUpLeg"), ix("RightLeg")], [ix("LeftArm"), ix("LeftForeArm")]])
    other = bones[[1, 0, 2]]
    gap = np.empty(3)
    (turns.direction_gaps if jit else turns.direction_gaps.py_func)(gap, a, b, bones, other)
    u, v = (p[:, e[:, 1]] - p[:, e[:, 0]] for p, e in ((a, bones), (b, other)))
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    np.testing.assert_allclose(gap, np.arccos(np.clip(cos, -1, 1)).max(0), atol=1e-7)
    joints, others = np.array([3, 8, 20]), np.array([8, 3, 21])
    mean, largest = (turns.position_gaps if jit else turns.position_gaps.py_func)(a, b, joints, others, 0, 0, 2.0, 3.4)
    d = np.linalg.norm((a[:, joints] - a[:, :1]) / 2.0 - (b[:, others] - b[:, :1]) / 3.4, axis=-1)
    np.testing.assert_allclose([mean, largest], [d.mean(), d.max()], rtol=1e-12)


# The edit report's kernels: numpy's numbers, bit for bit where the report's were numpy's.

def _both(kernel, jit):
    return kernel if jit else kernel.py_func


@pytest.mark.parametrize("jit", [True, False])
def test_pairwise_sum_adds_as_numpy_does(jit):
    rng = np.random.default_rng(5)
    for n in [0, 1, 7, 8, 9, 127, 128, 129, 300, 1000, 5000]:
        a = rng.normal(size=n + 3) * 10.0 ** rng.uniform(-6, 6, size=n + 3)
        assert _both(turns.pairwise_sum, jit)(a, 2, n) == a[2:2 + n].sum()


@pytest.mark.parametrize("jit", [True, False])
def test_top_percentiles_are_the_order_statistics_interpolated(jit):
    rng = np.random.default_rng(6)
    for n in [1, 2, 5, 200, 523, 994]:
        a = np.round(rng.normal(size=(n + 1, 4)) ** 2, 2)  # (ties)
        out = np.empty(4)
        _both(turns.top_percentiles, jit)(out, a, 1, 99.5)
        np.testing.assert_allclose(out, np.percentile(a[1:], 99.5, axis=0), rtol=1e-15)
        x = 0.995 * (n - 1)  # (exactly: the order statistics and mocap.arrays.percentile's interpolation)
        ranked = np.sort(a[1:], axis=0)
        lo, hi = ranked[int(x)], ranked[min(int(x) + 1, n - 1)]
        np.testing.assert_array_equal(out, lo + (x - int(x)) * (hi - lo))


@pytest.mark.parametrize("jit", [True, False])
def test_changed_cells(jit):
    a = np.zeros((5, 4))
    b = a.copy()
    b[1, 2], b[3, 2], b[3, 0] = 1.0, np.nan, -0.5
    rows, columns = np.empty(5, bool), np.empty(4, bool)
    _both(turns.changed_cells, jit)(rows, columns, a, b)
    np.testing.assert_array_equal(rows, [False, True, False, True, False])
    np.testing.assert_array_equal(columns, [True, False, True, False])


@pytest.mark.parametrize("jit", [True, False])
def test_bend_angles_and_sharp_dips_of_a_knee(walk, jit):
    pose = walk[:120].fk()
    p, r = pose.positions, pose.rotations
    ix = walk.skeleton.index
    legs = np.array([[ix("LeftUpLeg"), ix("LeftLeg"), ix("LeftFoot")], [ix("RightUpLeg"), ix("RightLeg"), ix("RightFoot")]])
    upper, lower = (p[:, legs[:, 1]] - p[:, legs[:, 0]]), (p[:, legs[:, 2]] - p[:, legs[:, 1]])
    scale = np.empty(2)
    _both(turns.limb_scales, jit)(scale, p[0], legs)
    np.testing.assert_array_equal(scale, np.linalg.norm(upper[0], axis=-1) * np.linalg.norm(lower[0], axis=-1))
    hinge = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])  # (the sines' sign: any axis in the thigh's frame)
    world = Rotation.from_quat(np.roll(r[:, legs[:, 0]], -1, axis=-1).reshape(-1, 4)).apply(np.tile(hinge, (120, 1))).reshape(120, 2, 3)
    sines = np.einsum("nli,nli->nl", np.cross(upper, lower), world) / scale
    bends = np.empty((120, 2))
    _both(turns.bend_angles, jit)(bends, p, np.arange(120), legs, sines, scale)
    assert_numpys(bends, np.degrees(np.arctan2(sines, np.einsum("nli,nli->nl", upper, lower) / scale)))
    bends[60, 0] = bends[55:66, 0].min() - 10.0  # a sharp dip
    dips = np.empty(bends.shape, bool)
    _both(turns.sharp_dips, jit)(dips, bends, 4, 5.0)
    for k in range(2):
        expected = [i for i in range(4, 116) if bends[i, k] < bends[i - 4:i, k].min() and bends[i, k] <= bends[i + 1:i + 5, k].min()
                    and min(bends[i - 4:i, k].max(), bends[i + 1:i + 5, k].max()) - bends[i, k] >= 5.0]
        np.testing.assert_array_equal(np.flatnonzero(dips[:, k]), expected)
    assert dips[60, 0]


@pytest.mark.parametrize("jit", [True, False])
def test_continuity_peaks_means_and_snaps(jit):
    rng = np.random.default_rng(7)
    n, skip = 60, 1
    speed, accel, source = rng.random((n - 1, 3)), rng.random((n - 2, 3)), rng.random((n - 2, 3))
    snap = np.full((n - 1, 3), 0.9)
    touched = np.zeros(n, bool)
    touched[[0, 20, 21, 22, 40]] = True
    out, fast = np.empty((4, 3)), np.empty((n - 1, 3), bool)
    _both(turns.continuity, jit)(out, fast, speed, accel, source, snap, touched, skip)
    steps = touched[1:] | touched[:-1]
    steps2 = steps[1:] | steps[:-1]
    steps[:skip], steps2[:skip + 1] = False, False
    np.testing.assert_array_equal(out, [speed[steps].max(0), accel[steps2].max(0), accel[steps2].mean(0), source[steps2].mean(0)])
    np.testing.assert_array_equal(fast, (speed > 0.9) & steps[:, None])


@pytest.mark.parametrize("jit", [True, False])
def test_ground_speed_skate_and_travel(walk, jit):
    p = walk[:100].fk().positions
    heel, toe, ft = walk.skeleton.index("LeftFoot"), walk.skeleton.index("LeftToeBase"), walk.frame_time
    speed = np.empty(100)
    _both(turns.ground_speed, jit)(speed, p, heel, toe, np.array([0, 2]), ft)
    expected = np.minimum(*(np.linalg.norm(np.gradient(p[:, j][:, [0, 2]], axis=0), axis=-1) / ft for j in (heel, toe)))
    np.testing.assert_allclose(speed, expected, rtol=1e-12)
    contact = speed < np.median(speed)
    mean, share, count = _both(turns.skate, jit)(speed, contact, 0.5 * speed.max())
    assert (mean, share, count) == (speed[contact].mean(), np.mean(speed[contact] > 0.5 * speed.max()),
                                    int((speed[contact] > 0.5 * speed.max()).sum()))
    assert _both(turns.skate, jit)(speed, np.zeros(100, bool), 1.0) == (0.0, 0.0, 0)
    path, k, fast = p[:, 0], 4, np.empty(100, bool)
    h = k * ft
    top = _both(turns.travel_over, jit)(fast, path, k, h, h**2, 6, 50.0, 2000.0)
    v = np.r_[np.zeros(k), np.linalg.norm(path[k:] - path[:-k], axis=-1) / h]
    a = np.r_[np.zeros(k), np.linalg.norm(path[2 * k:] - 2 * path[k:-k] + path[:-2 * k], axis=-1) / h**2, np.zeros(k)]
    v[:6], a[:6] = 0.0, 0.0
    np.testing.assert_allclose(top, (v.max(), a.max()), rtol=1e-12)
    np.testing.assert_array_equal(fast, (v > 50.0) | (a > 2000.0))


@pytest.mark.parametrize("jit", [True, False])
def test_written_pose_is_fk_where_edited_else_the_source(walk, jit):
    motion = walk[:30]
    sk = motion.skeleton
    source = motion.fk()
    edited = motion.channels.copy()
    edited[10:20, sk.rot_cols[3]] += 5.0
    edited_motion = motion.with_channels(edited)
    rows = np.zeros(30, bool)
    rows[10:20] = True
    joints = np.array([3, 5], np.int64)
    pos, rot, local, turned = np.empty_like(source.positions), np.empty_like(source.rotations), np.empty((30, 2, 4)), np.empty((30, 2), bool)
    _both(turns.written_pose, jit)(pos, rot, local, turned, edited, motion.channels, rows, source.positions, source.rotations,
                                   motion.local_rotations, sk.layout, joints)
    np.testing.assert_array_equal(turned, np.c_[rows, np.zeros(30, bool)])
    fk = edited_motion.fk()  # (the same numbers: the report reads them where it ran FK itself)
    np.testing.assert_array_equal(pos, fk.positions)
    np.testing.assert_array_equal(rot, fk.rotations)
    np.testing.assert_array_equal(pos[~rows], source.positions[~rows])
    np.testing.assert_array_equal(local, edited_motion.local_rotations[:, joints])
    expected = Rotation.from_euler("".join("XYZ"[a] for a in sk.rot_axes[3]), edited[:, sk.rot_cols[3]], degrees=True).as_quat()
    np.testing.assert_allclose(np.abs(np.einsum("ni,ni->n", local[:, 0], np.roll(expected, 1, axis=1))), 1.0, atol=1e-12)


@pytest.mark.parametrize("jit", [True, False])
def test_hinge_dots_and_flags_are_the_bends_sines_reversals_and_dips(walk, jit):
    from mocap.kernels.limb import bend_sines

    motion = walk[:120]
    ix = motion.skeleton.index
    limbs = np.array([[ix(f"{side}{a}"), ix(f"{side}{b}"), ix(f"{side}{c}")] for side in ("Left", "Right")
                      for a, b, c in (("Arm", "ForeArm", "Hand"), ("UpLeg", "Leg", "Foot"))])
    source = motion.fk()
    channels = motion.channels.copy()
    channels[40:60, motion.skeleton.rot_cols[ix("LeftLeg")]] *= -1.0  # (the left knee bent the other way)
    channels[70, motion.skeleton.rot_cols[ix("RightLeg")]] *= 0.2  # (a one-frame dip of the right knee)
    edited = motion.with_channels(channels).fk()
    hinges = np.tile([1.0, 0.0, 0.0], (4, 1))
    dots = np.empty((2, 120, 4))
    for k, pose in enumerate((edited, source)):
        _both(turns.hinge_dots, jit)(dots[k], pose.positions, pose.rotations, limbs, hinges)
        p, r = pose.positions, pose.rotations
        upper, lower = p[:, limbs[:, 1]] - p[:, limbs[:, 0]], p[:, limbs[:, 2]] - p[:, limbs[:, 1]]
        world = Rotation.from_quat(np.roll(r[:, limbs[:, 0]], -1, axis=-1).reshape(-1, 4)).apply(np.tile(hinges, (120, 1)))
        np.testing.assert_allclose(dots[k], np.einsum("nli,nli->nl", np.cross(upper, lower), world.reshape(120, 4, 3)), atol=1e-9)
        sines = np.empty((120, 4))
        _both(bend_sines, jit)(sines, p, r, np.arange(120), limbs, hinges, np.ones(4))
        np.testing.assert_array_equal(dots[k], sines)  # (the limb solver's numbers)
    frames, legs, skip, width, bent = np.arange(10, 120), np.array([1, 3]), 1, 4, 0.05
    back, dips = np.empty((110, 4), bool), np.empty((2, 119, 2), bool)
    _both(turns.hinge_flags, jit)(back, dips, dots[0], dots[1], edited.positions, source.positions, frames, limbs, legs, skip, width,
                                  5.0, bent)

    def scales(p, rows):
        return np.linalg.norm(p[0, rows[:, 1]] - p[0, rows[:, 0]], axis=-1) * np.linalg.norm(p[0, rows[:, 2]] - p[0, rows[:, 1]], axis=-1)

    sine, captured = dots[0][frames] / scales(source.positions, limbs), dots[1][frames] / scales(source.positions, limbs)
    np.testing.assert_array_equal(back, (sine < -bent) & (sine < captured - bent))
    assert back[30:50, 1].all() and not back[:, [0, 2]].any()
    for k, pose in enumerate((edited, source)):
        p, rows = pose.positions, limbs[legs]
        upper, lower = p[skip:, rows[:, 1]] - p[skip:, rows[:, 0]], p[skip:, rows[:, 2]] - p[skip:, rows[:, 1]]
        scale = scales(p, rows)
        bends = np.degrees(np.arctan2(dots[k][skip:, legs] / scale, np.einsum("nli,nli->nl", upper, lower) / scale))
        for g in range(2):
            b = bends[:, g]
            expected = [i for i in range(width, len(b) - width) if b[i] < b[i - width:i].min() and b[i] <= b[i + 1:i + width + 1].min()
                        and min(b[i - width:i].max(), b[i + 1:i + width + 1].max()) - b[i] >= 5.0]
            np.testing.assert_array_equal(np.flatnonzero(dips[k, :, g]), expected)
    assert dips[0, 69, 1] and not dips[1, :, 1].any()



@pytest.mark.parametrize("jit", [True, False])
def test_written_rates_are_the_angular_rates_measured_where_turned(walk, jit):
    from mocap.kernels.pose import angular_rates

    motion = walk[:60]
    source = motion.local_rotations[:, [3, 5, 8]]
    local = source.copy()
    local[20:25, 1] = np.roll(local[20:25, 1], 1, axis=-1)  # (another rotation there)
    turned = np.zeros((60, 3), bool)
    turned[20:25, 1] = True
    rates = [(np.empty((59, 3)), np.empty((58, 3))) for _ in range(2)]
    for (speed, accel), q in zip(rates, (source, local)):
        _both(angular_rates, jit)(speed, accel, np.ascontiguousarray(q), np.arange(3), motion.frame_time)
    speed, accel = np.full((59, 3), np.nan), np.full((58, 3), np.nan)
    (src_speed, src_accel), (expected_speed, expected_accel) = rates
    _both(turns.written_rates, jit)(speed, accel, local, turned, src_speed, src_accel, motion.frame_time)
    np.testing.assert_array_equal(speed, expected_speed)
    np.testing.assert_array_equal(accel, expected_accel)
    assert not np.array_equal(expected_speed[18:26, 1], src_speed[18:26, 1])


def test_write_translations_writes_the_changed_cells():
    from mocap.kernels.pose import write_translations

    channels, translations = np.zeros((4, 7)), np.arange(24.0).reshape(4, 2, 3)
    changed = np.array([[True, False], [False, True], [False, False], [True, True]])
    columns = np.array([[0, 1, 2], [4, -1, 6]], np.int32)
    write_translations(channels, translations, changed, columns)
    expected = np.zeros((4, 7))
    for n, m in zip(*np.nonzero(changed)):
        for a, c in enumerate(columns[m]):
            if c >= 0:
                expected[n, c] = translations[n, m, a]
    np.testing.assert_array_equal(channels, expected)


@pytest.mark.parametrize("jit", [True, False])
def test_foot_and_reach_measures_are_the_entries_numpy_numbers(walk, jit):
    from mocap.arrays import norms
    from mocap.edit.tasks import window_weights

    p = walk[:120].fk().positions
    rng = np.random.default_rng(8)
    heel, toe, ft, n = walk.skeleton.index("LeftFoot"), walk.skeleton.index("LeftToeBase"), walk.frame_time, 120
    targets = p[:, heel] + rng.normal(0.0, 0.3, (n, 3))
    weight = np.clip(rng.normal(0.9, 0.3, n), 0.0, 1.0)
    contact, heel_down, toe_down = (rng.random(n) < 0.6 for _ in range(3))
    captured, limited, tol = rng.random(n) * 20.0, np.array([3, 10, 50, 51, 90]), 0.4
    out, counts = np.empty(6), np.empty(6, np.int64)
    _both(turns.foot_measures, jit)(out, counts, p, targets, weight, contact, heel_down, toe_down, captured, limited, heel, toe,
                                    np.array([0, 2]), ft, 5.0, tol)
    held = (weight >= 1.0).nonzero()[0]
    residual = norms(p[held, heel] - targets[held])
    speed = np.empty(n)
    turns.ground_speed(speed, p, heel, toe, np.array([0, 2]), ft)
    before, after = (turns.skate(v, contact, 5.0) for v in (captured, speed))
    assert out.tolist() == [residual.max(), np.mean(residual <= tol), *before[:2], *after[:2]]
    assert counts.tolist() == [contact.sum(), heel_down.sum(), toe_down.sum(), before[2], after[2], np.isin(held, limited).sum()]
    start, stop, ease_in, ease_out, j = 20, 100, 15, 10, heel
    goal, carry, lean, iterations = rng.normal(0.0, 5.0, (1, 3)), rng.normal(0.0, 2.0, (n, 3)), rng.normal(0.0, 0.2, (n, 3)), \
        rng.integers(0, 50, n)
    residual, out, counts = np.empty(stop - start), np.empty(7), np.empty(2, np.int64)
    _both(turns.reach_measures, jit)(residual, out, counts, p, targets, goal, carry, lean, iterations, limited, j, start, stop,
                                     ease_in, ease_out, 10.0)
    frames = slice(start, stop)
    expected = norms(p[frames, j] - targets[frames])
    hold = window_weights(stop, start, stop, ease_in, ease_out)[frames] >= 1.0
    off = norms(p[frames, j][hold] - goal)
    np.testing.assert_array_equal(residual, expected)
    assert out.tolist() == [expected.max(), np.mean(expected <= 10.0), off.max(initial=0.0), np.mean(off <= 10.0),
                            iterations[frames].mean(), norms(lean[frames]).max(), norms(carry[frames]).max()]
    assert counts.tolist() == [hold.sum(), np.isin(np.arange(start, stop), limited).sum()]


@pytest.mark.parametrize("jit", [True, False])
def test_torso_line_edited_bones_and_new_breaks(walk, jit):
    from mocap.edit.collide import torso_line
    from mocap.humanoid import humanoid

    p = walk[:30].fk().positions
    body, sk = humanoid(walk.skeleton), walk.skeleton
    out = np.empty((30, 2, 3))
    _both(turns.torso_line, jit)(out, p, body.joint("pelvis"), body.joint("left_shoulder"), body.joint("right_shoulder"))
    np.testing.assert_array_equal(out, torso_line(body, p))
    columns = np.zeros(sk.n_channels, bool)
    columns[sk.rot_cols[[sk.index("LeftLeg"), sk.index("RightArm")]].ravel()] = True
    moved, bones, turned = (np.empty(sk.n_joints, bool) for _ in range(3))
    _both(turns.edited_bones, jit)(moved, bones, turned, columns, sk.layout.rot_cols, sk.layout.parents, body.translating_joint())
    expected = columns[np.maximum(sk.rot_cols, 0)].any(1) & (sk.rot_cols >= 0).any(1)
    np.testing.assert_array_equal(moved, expected)
    below = sk.subtrees[expected].any(0) & (sk.parents >= 0)
    below[body.translating_joint()] = False
    np.testing.assert_array_equal(bones, below)
    np.testing.assert_array_equal(turned, below & expected[np.maximum(sk.parents, 0)])
    rng = np.random.default_rng(2)
    breaks, source, frames = rng.random((5, 8)) < 0.5, rng.random((5, 20)) < 0.3, np.arange(4, 12)
    counts = np.empty((5, 2), np.int64)
    _both(turns.new_breaks, jit)(counts, breaks, source, frames)
    np.testing.assert_array_equal(counts, np.c_[(breaks & ~source[:, frames]).sum(1), source.sum(1)])
