"""The reach path's shortcuts give the long way's answers: the held carry ruled out without SLSQP,
the spine's lean rotations in one pass, the lean and reaches saved at the frames they change, the
reaches and their carries kept across the pelvis's carry tries."""

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

import motion_measures as mm
from conftest import CLIPS, load_quiet
from mocap.edit import edit, reach, solve

UP = {"y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def _least_carry(points, up):
    """The shortest shift x, x . up <= 0, within 1 of every point (H, 3) by SLSQP; None where none is found."""
    cons = [{"type": "ineq", "fun": lambda x: 1.0 - ((points - x) ** 2).sum(1)}, {"type": "ineq", "fun": lambda x: -x @ up}]
    x = minimize(lambda x: x @ x, np.zeros(3), constraints=cons, method="SLSQP").x
    return x if (((points - x) ** 2).sum(1) <= 1.0 + 1e-6).all() and x @ up <= 1e-6 else None


def _held_goals(rng, up, kind):
    """(H, 3) goals ahead of a walking shoulder, in arm's reaches: near, too high for any carry
    (never up), or held frames too far apart for one."""
    h = 30
    across = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    walk = np.outer(np.linspace(-0.3, 0.3, h), across)
    base = {"near": 1.2 * across + 0.3 * up, "high": 0.5 * across + 1.8 * up, "apart": -0.2 * up}[kind]
    spread = {"near": 1.0, "high": 1.0, "apart": 8.0}[kind]
    return base + spread * walk + 0.02 * rng.standard_normal((h, 3))


@pytest.mark.parametrize("up", UP, ids=lambda k: f"{k}-up")
@pytest.mark.parametrize("kind", ["near", "high", "apart"])
def test_a_held_carry_is_ruled_out_only_where_none_exists(up, kind):
    rng = np.random.default_rng(24)
    for _ in range(5):
        goals = _held_goals(rng, UP[up], kind)
        want, got = _least_carry(goals, UP[up]), reach.held_carry(goals, 1.0, UP[up])
        assert (got is None) == (want is None)
        assert reach._beyond(goals, UP[up]) == (kind != "near")  # (the shortcut is what rules the far ones out)
        if want is not None:  # (both SLSQP's, to its tolerance: within reach of every goal, as short)
            assert (((goals - got) ** 2).sum(1) <= 1.0 + 1e-6).all() and got @ UP[up] <= 1e-6
            assert np.linalg.norm(got) <= np.linalg.norm(want) + 1e-4


def test_the_spines_lean_rotations_turn_each_joint_by_its_share_of_the_lean():
    rng = np.random.default_rng(7)
    n, spine = 50, np.arange(3)
    lean = rng.normal(scale=0.3, size=(n, 3))
    world = Rotation.random(n * 3, random_state=1).as_quat()[:, [3, 0, 1, 2]].reshape(n, 3, 4)
    parent = Rotation.random(n, random_state=2).as_quat()[:, [3, 0, 1, 2]]
    local = reach.lean_rotations(lean, spine, world, parent)
    turned = Rotation.from_quat(parent[:, [1, 2, 3, 0]])
    for i in range(3):
        turned = turned * Rotation.from_quat(local[:, i][:, [1, 2, 3, 0]])
        want = Rotation.from_rotvec(lean * (i + 1) / 3) * Rotation.from_quat(world[:, i][:, [1, 2, 3, 0]])
        np.testing.assert_allclose((turned * want.inv()).magnitude(), 0.0, atol=1e-9)


SKELETONS = ("cmu_12_01_walk", "cmu-max_131_01_mj-start-walk-stop", "pybvh_test3_fingers", "pymo_av-8walk-meredith-hvha-rep1",
             "bandai1_walk_normal_001", "xia-cmuskel_neutral_01_walk")  # (Z-up fingers; the last two where the corpus is)


@pytest.mark.parametrize("path", [p for p in CLIPS if p.stem in SKELETONS], ids=lambda p: p.stem)
def test_what_the_lean_and_reaches_change_is_saved_and_restored(path, monkeypatch):
    """A far reach with the head looking elsewhere (the trunk turned outside the reach's window):
    restoring a ``_Saved`` after the lean and the reaches gives back the whole working pose and
    every record as they were."""
    from natural_scenarios import scenarios

    motion = load_quiet(path)
    try:
        clip = mm.Clip(motion, name=str(path))
    except KeyError:
        pytest.skip("no humanoid body")
    first = clip.first + (motion.n_frames - clip.first) // 3
    tasks = list(scenarios(clip, first)["look_at"].tasks) + list(scenarios(clip)["far_reach_1s"].tasks)
    checked = []

    def check(s):
        state = {k: getattr(s.pose, k).copy() for k in solve.POSE_STATE}
        records = {k: {j: np.copy(v) for j, v in getattr(s, k).items()} for k in ("targets", "iterations")}
        saved = solve._Saved(s)
        solve._lean_trunk(s)
        solve._reach(s, saved)
        assert not np.array_equal(s.pose.local_rot, state["local_rot"])
        saved.restore()
        for k, v in state.items():
            assert np.array_equal(getattr(s.pose, k), v), k
        for k, v in records.items():
            assert getattr(s, k).keys() == v.keys() and all(np.array_equal(getattr(s, k)[j], a) for j, a in v.items()), k
        checked.append(True)
        lean_and_reach(s)

    lean_and_reach = solve._lean_and_reach
    monkeypatch.setattr(solve, "_lean_and_reach", check)
    edit(motion, tasks)
    assert checked


RETRIED = (("cmu_12_01_walk", "far_reach_1s", 0.33), ("xia-cmuskel_neutral_01_walk", "far_reach_1s", 0.33),
           ("bandai1_kick_normal_001", "far_reach_1s", None))  # (edits whose carry is taken back: the legs strain)


@pytest.mark.parametrize("stem, scenario, at", RETRIED, ids=lambda v: str(v))
def test_the_carry_tries_keep_the_first_tries_reaches_and_carries(stem, scenario, at, monkeypatch):
    """An edit that carries the pelvis less in a later try (``CARRY_TRIES``) plans its reaches and
    their whole carries once, and writes the same motion and report as one planning them afresh
    in every try."""
    from natural_scenarios import scenarios

    path = next((p for p in CLIPS if p.stem == stem), None)
    if path is None:
        pytest.skip(f"{stem} is in the corpus (/work/shared), absent here")
    motion = load_quiet(path)
    clip = mm.Clip(motion, name=str(path))
    centre = None if at is None else clip.first + int(round(at * (motion.n_frames - clip.first)))
    sc = scenarios(clip, centre)[scenario]
    calls = {"tries": 0, "carries": 0}
    move, profiles = solve._move_pelvis, solve.carry_profiles

    def counted(*a, **k):
        calls["carries"] += 1
        return profiles(*a, **k)

    def tried(s, shares):
        calls["tries"] += 1
        move(s, shares)

    monkeypatch.setattr(solve, "carry_profiles", counted)
    monkeypatch.setattr(solve, "_move_pelvis", tried)
    kept, kept_report = edit(motion, list(sc.tasks), obstacles=list(sc.obstacles))
    assert calls == {"tries": calls["tries"], "carries": 1} and calls["tries"] > 1

    def afresh(s, shares):
        s.reaches, s.carries = [], None
        move(s, shares)

    monkeypatch.setattr(solve, "_move_pelvis", afresh)
    fresh, fresh_report = edit(motion, list(sc.tasks), obstacles=list(sc.obstacles))
    assert calls["carries"] == 1 + calls["tries"]
    assert np.array_equal(kept.channels, fresh.channels)
    for report in (kept_report, fresh_report):
        del report["time_s"], report["frames_per_s"]
    assert repr(kept_report) == repr(fresh_report)
