"""The reach path's kernels (``mocap.kernels.reach``) give the long way's answers: the eased hand's
carry tries the one the tries in turn kept, with the pose's marks as each try set them (measured
here with numpy and scipy's rotations), and the spine's peak speeds under each timing of the
lean numpy's ``turns`` of each timing's rows, bit for bit."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import CLIPS, load_quiet
from mocap.edit import edit, solve
from mocap.kernels import reach as kernels

SKELETONS = ("cmu_12_01_walk", "cmu-max_131_01_mj-start-walk-stop", "pybvh_test3_fingers", "bandai1_walk_normal_001",
             "xia-cmuskel_neutral_01_walk")  # (Z-up fingers; the last three where the corpus is)


def _turns(a, b):
    return 2.0 * np.arccos(np.minimum(np.abs(np.einsum("...i,...i->...", a, b)), 1.0))


def _rot(q):
    return Rotation.from_quat(np.asarray(q)[..., [1, 2, 3, 0]])


def _long_way(args):
    """``(kept, marks)``: the carries tried in turn on a copy of the pose's local rotations."""
    (_, layers, local_rot, positions, rotations, translations, moving, offsets, base, limb, elbow, at, _, lo, hi, bounds, ft, hinge,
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
    return best[2], marks


@pytest.mark.parametrize("path", [p for p in CLIPS if p.stem in SKELETONS], ids=lambda p: p.stem)
def test_the_carry_tries_keep_the_carry_the_tries_in_turn_keep(path, monkeypatch):
    """The near reach of ``bench/edit_side_by_side.py`` (the walks try all six carries or one)."""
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
        kept = carry_tries(*args)
        want, marks = _long_way(args)
        assert kept == want
        assert np.array_equal(args[0], marks)
        seen.append(kept)
        return kept

    monkeypatch.setattr(solve.kernels_reach, "carry_tries", check)
    edit(motion, tasks)
    assert seen


@pytest.mark.parametrize("jitted", [True, False])
def test_the_leans_peaks_are_numpys_turns_of_each_timing_bit_for_bit(jitted):
    run = kernels.lean_peaks if jitted else kernels.lean_peaks.py_func
    rng = np.random.default_rng(24)
    rows, n_joints, timings = 120, 3, 4

    def quats(*shape):
        q = rng.normal(size=shape + (4,))
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    before = quats(rows, n_joints)
    turned = rng.random((timings, rows)) < 0.4
    tries, slots = np.nonzero(turned)
    local = quats(tries.size, n_joints)
    steps = np.flatnonzero(rng.random(rows) < 0.9)
    steps = steps[steps > 0]
    out = np.empty((timings, n_joints))
    run(out, before, local, tries, slots, steps, 1 / 120)
    trial = np.repeat(before[None], timings, axis=0)
    trial[tries, slots] = local
    assert np.array_equal(out, _turns(trial[:, steps], trial[:, steps - 1]).max(1, initial=0.0) / (1 / 120))
