"""The reach path's kernels (``mocap.kernels.reach``) give the long way's answers: the eased hand's
carry tries the one the tries in turn kept, written with the pose's marks as each try set them
(measured here with numpy and scipy's rotations), each timing of the trunk's lean numpy's lean,
spine rotations and ``turns`` of each timing's rows, and the carried frames, the eased checks,
the lean's timing and the held hand's miss numpy's numbers, bit for bit."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import CLIPS, assert_numpys, load_quiet
from mocap.edit import edit, solve
from mocap.kernels import reach as kernels

SKELETONS = ("cmu_12_01_walk", "cmu-max_131_01_mj-start-walk-stop", "pybvh_test3_fingers", "bandai1_walk_normal_001",
             "xia-cmuskel_neutral_01_walk")  # (Z-up fingers; the last three where the corpus is)


def _turns(a, b):
    return 2.0 * np.arccos(np.minimum(np.abs(np.einsum("...i,...i->...", a, b)), 1.0))


def _rot(q):
    return Rotation.from_quat(np.asarray(q)[..., [1, 2, 3, 0]])


def _long_way(args):
    """``(kept, local rotations, marks)``: the carries tried in turn on a copy of the pose's local
    rotations, the one kept laid last."""
    (layers, local_rot, _, _, positions, rotations, translations, moving, offsets, base, limb, elbow, at, lo, hi, bounds, ft, hinge,
     scale, captured, bent, same) = args
    local, marks = local_rot.copy(), np.zeros((at.size, limb.size), bool)

    def lay(layer):
        marks[:] |= 1.0 - np.abs(np.einsum("nki,nki->nk", local[np.ix_(at, limb)], layer)) > same
        local[np.ix_(at, limb)] = layer

    def over():
        q = local[lo:hi][:, limb]
        return 0.0 if len(q) < 2 else max((_turns(q[1:], q[:-1]).max(0) / ft / bounds).tolist())

    def back():  # forward kinematics of the arm from its parent's world pose, then the elbow's bend against the capture's
        world, at_ = _rot(rotations[at, base]), positions[at, base]
        points, turns = [], []
        for j in limb:
            at_ = at_ + world.apply(translations[at, moving[j]] if moving[j] >= 0 else np.tile(offsets[j], (at.size, 1)))
            world = world * _rot(local[at, j])
            points.append(at_)
            turns.append(world)
        shoulder = turns[0]
        sine = np.einsum("ni,ni->n", np.cross(points[elbow] - points[0], points[-1] - points[elbow]), shoulder.apply(hinge)) / scale
        return bool(((sine < -bent) & (sine < captured - bent)).any())

    blend = local[np.ix_(at, limb)].copy()
    best, tried = (back(), np.inf, -1), -1
    for c in range(len(layers)):
        lay(layers[c])
        o, b = over(), back()
        best, tried = min(best, (b, o, c), key=lambda t: (t[0], t[1], -t[2] if t[2] >= 0 else -np.inf)), c
        if o <= 1.0 and not b:
            break
    if best[2] != tried:
        lay(layers[best[2]] if best[2] >= 0 else blend)
    return best[2], local, marks


@pytest.mark.parametrize("path", [p for p in CLIPS if p.stem in SKELETONS], ids=lambda p: p.stem)
def test_the_carry_tries_keep_the_carry_the_tries_in_turn_keep(path, monkeypatch):
    """The near reach of ``bench/edit_side_by_side.py`` (the walks try all six carries or one):
    the carry kept, written into the pose with the marks each try set."""
    from mocap.edit import PlantFeet, Reach
    from mocap.edit.pose import WorkingPose
    from mocap.humanoid import humanoid

    motion = load_quiet(path)
    body = humanoid(motion.skeleton)
    p = WorkingPose(motion).positions
    mid, w = motion.n_frames // 2, max(2, int(round(0.25 / motion.frame_time)))
    s, wr = p[mid, body.joint("left_shoulder")], p[mid, body.joint("left_wrist")]
    tasks = [PlantFeet(), Reach("left_hand", wr + 0.2 * (wr - s), mid - w, mid + w)]
    seen = []
    carry_tries = kernels.carry_tries

    def check(*args):
        before = [a.copy() for a in args[1:4]]
        kept = carry_tries(*args)
        want, local, marks = _long_way((args[0], *before, *args[4:]))
        at, limb = args[12], args[10]
        changed, turned = before[1].copy(), before[2].copy()
        changed[np.ix_(at, limb)] |= marks
        turned[np.ix_(at, limb)] = True
        assert kept == want
        assert np.array_equal(args[1], local) and np.array_equal(args[2], changed) and np.array_equal(args[3], turned)
        seen.append(kept)
        return kept

    monkeypatch.setattr(solve.kernels_reach, "carry_tries", check)
    edit(motion, tasks)
    assert seen


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _leans_long_way(coned, starts, sizes, priorities, late, held, edges, ramps, values, latenesses):
    """(L, F, 3) each timing's lean as numpy laid it: each plan's share of its smoothed lean (the
    arm's shortfall timing), blended by priority, on the cones' lean."""
    total, weight = np.zeros((latenesses.size,) + coned.shape), np.zeros((latenesses.size, len(coned)))
    ends = np.cumsum(sizes)
    for k in range(starts.size):
        ramp, v = ramps[ends[k] - sizes[k]:ends[k]], values[ends[k] - sizes[k]:ends[k]]
        lateness = latenesses if late[k] else 0.0 * latenesses
        share = np.ones((latenesses.size, sizes[k]))
        for ease, edge in ((np.arange(held[k, 0]), edges[k, 0]), (np.arange(sizes[k] - 1, held[k, 1], -1), edges[k, 1])):
            onset = lateness[:, None] * edge
            share[:, ease] = _smoothstep((ramp[ease] - onset) / (1.0 - onset))
        frames = np.arange(starts[k], starts[k] + sizes[k])
        total[:, frames] += priorities[k] * share[..., None] * v
        weight[:, frames] += priorities[k] * share
    return coned + total / np.maximum(weight, 1.0)[..., None]


@pytest.mark.parametrize("jitted", [True, False])
def test_the_timed_leans_are_numpys_leans_spine_rotations_and_peaks_bit_for_bit(jitted):
    """Two hands' windows (one timed over the whole ease whatever the lateness), five timings: the
    lean, the spine's local rotations where it turns (``lean_rotations``' numpy) and their peaks
    (numpy's ``turns``), every bit; and the rotations lay the lean (scipy: the spine's top turned
    by it in the world)."""
    from mocap.edit.reach import lean_rotations

    run = kernels.timed_leans if jitted else kernels.timed_leans.py_func
    rng = np.random.default_rng(24)
    n_frames, n_joints, spine, parent, ft = 90, 6, np.array([2, 3, 4]), 1, 1 / 120

    def quats(*shape):
        q = rng.normal(size=shape + (4,))
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    starts, sizes = np.array([10, 40]), np.array([36, 30])
    priorities, late = np.array([1.0, 2.0]), np.array([True, False])
    held, edges = np.array([[9, 25], [8, 20]]), np.array([[0.3, 0.6], [0.0, 0.25]])
    ramps = rng.random(sizes.sum())
    values = rng.normal(size=(sizes.sum(), 3)) * 0.2
    values[:3] = 0.0  # (no lean in a window's first frames)
    coned = np.zeros((n_frames, 3))
    coned[45:50] = rng.normal(size=(5, 3)) * 0.05
    latenesses = np.array([1.0, 0.0, 0.75, 0.5, 0.25])
    rotations = quats(n_frames, n_joints)
    rows = np.arange(9, 71)
    steps = np.arange(1, rows.size)
    before = quats(rows.size, spine.size)
    n = latenesses.size
    lean, local, turned, peaks = (np.empty((n, n_frames, 3)), np.empty((n, rows.size, spine.size, 4)), np.empty((n, rows.size), bool),
                                  np.empty((n, spine.size)))
    scratch = np.empty((3, rows.size, spine.size, 4)), np.empty((n_frames, 3)), np.empty(n_frames)
    run(lean, local, turned, peaks, *scratch, coned, starts, sizes, priorities, late, held, edges, ramps, values, latenesses, rows, before,
        steps, rotations, spine, parent, ft)
    want = _leans_long_way(coned, starts, sizes, priorities, late, held, edges, ramps, values, latenesses)
    assert np.array_equal(lean, want)
    for i in range(n):
        moved = np.sqrt(np.einsum("ni,ni->n", want[i, rows], want[i, rows])) > 0
        assert np.array_equal(turned[i], moved) and not moved[:2].any() and moved[10:20].all()
        frames = rows[moved]
        laid = lean_rotations(want[i, frames], spine, rotations[frames[:, None], spine], rotations[frames, parent])
        assert np.array_equal(local[i][moved], laid)
        trial = before.copy()
        trial[moved] = laid
        assert np.array_equal(peaks[i], _turns(trial[steps], trial[steps - 1]).max(0) / ft)
        top = _rot(rotations[frames, parent])  # (the world rotation the spine's top ends at: turned by the lean)
        for k in range(spine.size):
            top = top * _rot(laid[:, k])
        turn = Rotation.from_rotvec(want[i, frames]) * _rot(rotations[frames, spine[-1]])
        assert np.allclose(np.abs(np.einsum("ni,ni->n", top.as_quat(), turn.as_quat())), 1.0, atol=1e-12)


def _carried_long_way(w, held, carries):
    """``mocap.edit.solve._carried`` as numpy laid it."""
    carries = np.asarray(carries, np.float64)[:, None]
    rows = np.arange(w.size, dtype=np.float64)
    side = np.where(rows < held[0], rows - held[0], np.maximum(rows - held[-1], 0.0))
    span = carries * np.where(rows < held[0], held[0] + 1.0, w.size - held[-1])
    u = 1.0 - np.minimum(np.abs(side) / span, 1.0)
    return np.where(carries >= 1.0, side * (w * w * w), np.sign(side) * span * (0.5 - u ** 4 * (u * (u - 3.0) + 2.5)))


def _unit_quats(rng, *shape):
    q = rng.normal(size=shape + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@pytest.mark.parametrize("jitted", [True, False])
def test_the_carried_frames_are_numpys(jitted):
    """``carried_rows`` gives numpy's carried frames for windows held over one row, a few, and
    none eased on one side."""
    from mocap.edit.solve import CARRIES
    from mocap.edit.tasks import window_weights

    carries = np.asarray(CARRIES, np.float64)
    for n, start, stop, ease_in, ease_out in ((60, 0, 60, 20, 20), (31, 0, 31, 15, 15), (40, 0, 40, 0, 12), (200, 5, 180, 40, 60)):
        w = window_weights(n, start, stop, ease_in, ease_out)
        held = (w >= 1.0).nonzero()[0]
        held = held if held.size else np.array([np.argmax(w)])
        out = np.empty((carries.size, n))
        (kernels.carried_rows if jitted else kernels.carried_rows.py_func)(out, w, int(held[0]), int(held[-1]), carries)
        assert_numpys(out, _carried_long_way(w, held, carries))


def _share_long_way(ramp, short):
    """(first held, last held, edge in, edge out) as numpy found them: where the arm first falls
    ``short`` (N,) in each ease from the window's edge."""
    held = np.flatnonzero(ramp >= ramp.max())
    edges = [0.0, 0.0]
    for side, ease in enumerate((np.arange(held[0]), np.arange(ramp.size - 1, held[-1], -1))):
        if ease.size:
            k = int(np.argmax(short[ease])) if short[ease].any() else ease.size - 1
            edges[side] = ramp[ease[k - 1]] if k else 0.0
    return int(held[0]), int(held[-1]), *edges


@pytest.mark.parametrize("jitted", [True, False])
def test_the_lean_timing_is_numpys_ramp_hold_and_edges(jitted):
    """``lean_timing``: ``window_weights``' linear ramp over the window, its held rows and where the
    arm first falls short in each ease, as numpy found them, whatever falls short where."""
    from mocap.arrays import norms
    from mocap.edit.reach import LEAN_ONSET
    from mocap.edit.tasks import linear, window_weights

    rng = np.random.default_rng(5)
    timing = kernels.lean_timing if jitted else kernels.lean_timing.py_func
    for start, stop, ease_in, ease_out in ((10, 70, 20, 20), (0, 31, 15, 15), (5, 45, 0, 12), (3, 9, 6, 6), (50, 250, 40, 70)):
        n = stop - start
        want = window_weights(stop + 5, start, stop, ease_in, ease_out, linear)[start:stop]
        for p in (0.0, 0.1, 0.5, 1.0):
            towards = rng.normal(size=(n, 3)) * np.where(rng.random(n) < p, 1.0, 1e-5)[:, None]
            ramp = np.empty(n)
            got = timing(ramp, start, stop, ease_in, ease_out, towards, LEAN_ONSET)
            assert np.array_equal(ramp, want)
            assert tuple(got) == _share_long_way(want, norms(towards) > LEAN_ONSET)


@pytest.mark.parametrize("jitted", [True, False])
def test_the_held_miss_is_numpys(jitted):
    """``held_miss``: the farthest a hand ends beyond its tolerance of goals within its arm's reach,
    as numpy measured it (``arm_length``'s bones in the first frame), 0 where none is within it."""
    from mocap.arrays import norms

    rng = np.random.default_rng(11)
    miss = kernels.held_miss if jitted else kernels.held_miss.py_func
    positions = rng.normal(size=(40, 6, 3))
    for chain in (np.array([1, 2, 3]), np.array([0, 2, 4, 5])):
        at = np.arange(10, 30)
        for spread in (0.5, 2.0, 50.0):
            goals = positions[at, chain[-1]] + rng.normal(size=(at.size, 3)) * spread
            arm = float(norms(positions[at[0], chain][1:] - positions[at[0], chain][:-1]).sum())
            within = norms(goals - positions[at, chain[0]]) <= arm
            want = ((norms(positions[at[within], chain[-1]] - goals[within]) - 0.01) / arm).max(initial=0.0)
            assert miss(positions, at, goals, chain, 0.01) == want


@pytest.mark.parametrize("jitted", [True, False])
def test_the_eased_checks_are_numpys_turns_fold_and_over_bounds(jitted):
    """``eased_turns``: each joint's largest turn from the capture at the held rows and the elbow's
    fold test, ``blend_over``: ``mocap.edit.speed.over_bounds``, as numpy's ``turns`` give them."""
    from mocap.edit.solve import FOLD
    from mocap.edit.speed import over_bounds

    rng = np.random.default_rng(3)
    n_frames, n_joints, limb = 90, 6, np.array([2, 3, 4])
    turns_of = kernels.eased_turns if jitted else kernels.eased_turns.py_func
    over_of = kernels.blend_over if jitted else kernels.blend_over.py_func
    for start, n, fold in ((10, 40, FOLD), (0, 30, FOLD), (50, 40, 10.0), (20, 30, -10.0)):
        local, source = _unit_quats(rng, n_frames, n_joints), _unit_quats(rng, n_frames, n_joints)
        before = source[start:start + n][:, limb].copy()
        held, eased = np.arange(12, 18), np.concatenate([np.arange(12), np.arange(18, n)])
        angles = np.empty(limb.size)
        folds = turns_of(angles, local, source, before, limb, start, held, eased, fold)
        cells = start + held[:, None], limb
        assert np.array_equal(angles, _turns(local[cells], source[cells]).max(0))
        bend = _turns(local[start:start + n, limb[1]], before[:, 1])
        assert folds == (bend[eased] > np.where(eased > held[0], bend[held[-1]], bend[held[0]]) + fold).any()
        frames, bounds = np.arange(start, start + n), rng.uniform(1.0, 50.0, limb.size)
        for skip in (0, 1):
            lo, hi = max(start - 1, skip), min(start + n + 1, n_frames)
            assert over_of(local, limb, lo, hi, bounds, 1 / 30) == over_bounds(local, frames, limb, bounds, skip, 1 / 30)
