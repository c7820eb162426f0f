"""Retargeting real clips across skeleton conventions and proportions."""

import json

import numpy as np
import pytest

import mocap
import tests.motion_measures as mm
from conftest import DATA, SHARED, load_quiet, mixamo_walk
from mocap.cli import main, sample_path
from mocap.humanoid import SIDES, humanoid
from mocap.retarget import TABLE_5_1, retarget, scaled

TARGETS = [DATA / "assimp_boxing-toes.bvh", DATA / "cmu-max_131_01_mj-start-walk-stop.bvh",
           DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", DATA / "pybvh_test3_fingers.bvh"]
TARGETS += [p for p in [SHARED / "bandai1_walk_normal_001.bvh"] if p.exists()]


def _leg(motion):
    body = humanoid(motion.skeleton)
    p = motion.fk(slice(0, 1)).positions[0]
    return np.linalg.norm(np.diff(p[body.path("left_hip", "left_ankle")], axis=0), axis=1).sum()


def test_table_5_1_the_smaller_character_keeps_every_joint_angle(walk):
    small = scaled(walk, TABLE_5_1)
    out, report = retarget(walk, small, plant_feet=False)
    sk = walk.skeleton
    cols = sk.rot_cols[(sk.rot_cols >= 0).all(1)].ravel()
    assert np.abs(out.channels[:, cols] - walk.channels[:, cols]).max() < 0.005  # degrees, as the original work found
    assert len(report["joint_angle_difference_deg"]) == (sk.rot_cols >= 0).all(1).sum()
    assert max(report["joint_angle_difference_deg"].values()) < 0.005
    assert max(report["bone_direction_error_deg"].values()) < 1e-4
    body = humanoid(sk)
    travel = lambda m: np.ptp(m.fk(joints=[body.joint("pelvis")]).positions[:, -1, [0, 2]], axis=0)  # noqa: E731
    np.testing.assert_allclose(travel(out), travel(walk) * report["leg_ratio"], rtol=1e-5)  # the stride fits the legs (as written: 1e-5 leg)
    assert abs(report["leg_ratio"] - (32 + 38) / (48 + 51)) < 0.1


OWN_SLIDE = 1.05  # a planted foot's pivot skate against the source's own (both measured in their own contacts)


def _pivot_skates(motion):
    """``{side: units/s}`` each foot's pivot skate (``tests.motion_measures``: the slower of ankle
    and toe in the clip's own contacts, on its own floor), past frame 0."""
    pos, _, _ = mm.fk_full(motion)
    t = mm.humanoid_table(motion.skeleton.names)
    up = mm.up_axis(pos[1:], motion.skeleton.names, t)
    leg = np.mean([mm.leg_length(pos, t[s]["hip"], t[s]["knee"], t[s]["ankle"]) for s in SIDES])
    floor = mm.floor_height(pos[1:][:, [t[s][r] for s in SIDES for r in ("ankle", "toe")]], up)
    return {s: mm.foot_measures(pos[1:, t[s]["ankle"]], pos[1:, t[s]["toe"]], motion.frame_time, leg, up, floor)["pivot_skate"]
            for s in SIDES}


@pytest.mark.parametrize("path", TARGETS, ids=lambda p: p.stem.split("_")[0])
def test_the_walk_on_other_skeletons_points_its_bones_the_same_way_feet_planted(walk, path):
    """Planting moves the legs only, every goal reached within the joint limits, and each foot
    skates less than the plain retarget and as the walk does (its own slide, scaled by the legs,
    within ``OWN_SLIDE``: measured 0.76-1.01 of it)."""
    target = load_quiet(path)
    out, report = retarget(walk, target)
    assert out.skeleton is target.skeleton and out.n_frames == walk.n_frames and out.frame_time == walk.frame_time
    assert max(report["bone_direction_error_deg"].values()) < 1e-4
    body = humanoid(target.skeleton)
    legs = {target.skeleton.names[j] for s in SIDES for j in body.path("pelvis", f"{s}_ankle")}
    assert set(report["contacts"]["edited_joints"]) <= legs  # planting the feet moves the legs only
    assert all(t["reached"] == 1.0 for t in report["contacts"]["tasks"])
    assert all(v["edited"] == 0 for v in report["contacts"]["limit_violations"].values())
    planted, plain, own = (_pivot_skates(m) for m in (out, retarget(walk, target, plant_feet=False)[0], walk))
    assert all(planted[s] < plain[s] and planted[s] <= OWN_SLIDE * report["leg_ratio"] * own[s] for s in SIDES), (planted, plain, own)


@pytest.mark.parametrize("path", [p for p in TARGETS if "pymo" not in p.name], ids=lambda p: p.stem.split("_")[0])
def test_round_trip_comes_back_close(walk, path):
    """Source to target and back: the limbs' joints within 5% of the leg (a skeleton without a
    spine between pelvis and chest, as PyMO's, cannot give back the source's spine)."""
    there, _ = retarget(walk, load_quiet(path), plant_feet=False)
    back, _ = retarget(there, walk, plant_feet=False)
    body = humanoid(walk.skeleton)
    limbs = [body.joint(f"{s}_{r}") for s in SIDES for r in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")]
    a, b = walk.fk().positions[:, limbs], back.fk().positions[:, limbs]
    assert np.linalg.norm(a - b, axis=2).max() < 0.05 * _leg(walk)


@pytest.mark.skipif(not (SHARED / "bandai1_walk_normal_001.bvh").exists(), reason="needs the Bandai clips of ../shared")
def test_a_bandai_clip_on_the_cmu_skeleton(walk):
    bandai = load_quiet(SHARED / "bandai1_walk_normal_001.bvh")
    out, report = retarget(bandai, walk)
    assert report["mapping"] == {"source": "bandai", "target": "cmu"} and max(report["bone_direction_error_deg"].values()) < 1e-4
    assert all(t["reached"] == 1.0 for t in report["contacts"]["tasks"])
    assert 0.1 < report["leg_ratio"] < 0.3  # centimetres onto CMU's units


@pytest.mark.parametrize("plant", [True, False])
def test_a_pose_of_one_frame_retargets(walk, plant):
    """One frame (a pose) has no motion, no contacts, no skate: it is retargeted (it stopped on
    "axis 1 is out of bounds" finding its stances, then on a gradient of one frame)."""
    out, report = retarget(walk[100:101], load_quiet(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh"), plant_feet=plant)
    assert out.n_frames == 1 and np.isfinite(out.channels).all() and report["n_frames"] == 1


def test_a_target_measured_once_gives_what_a_fresh_one_does(walk):
    """The target's capture is measured once a process (``_capture``, by content): a second clip
    onto a target loaded again is written as onto a target measured afresh, and a target whose
    channels changed is measured again."""
    from mocap import retarget as module
    from mocap.bvh_writer import to_text

    path = DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh"
    module._CAPTURES.clear()
    fresh = to_text(retarget(walk, load_quiet(path))[0])
    kept = to_text(retarget(walk, load_quiet(path))[0])
    assert kept == fresh and len(module._CAPTURES) == 1
    moved = load_quiet(path)
    moved.channels[1:] = moved.channels[:0:-1].copy()  # (the capture played backwards: other fits, the same skeleton)
    module._CAPTURES.clear()
    backwards = to_text(retarget(walk, moved)[0])
    module._CAPTURES.clear()
    retarget(walk, load_quiet(path))
    assert to_text(retarget(walk, moved)[0]) == backwards != fresh and len(module._CAPTURES) == 2
    from concurrent.futures import ThreadPoolExecutor

    module._CAPTURES.clear()
    with ThreadPoolExecutor(4) as pool:  # (threads of one process, as a threaded Dask worker runs them, share it)
        texts = list(pool.map(lambda motion: to_text(retarget(walk, motion)[0]), [load_quiet(path), moved] * 4))
    assert texts == [fresh, backwards] * 4


def test_hands_held_from_a_frame_on(walk):
    out, report = retarget(walk, scaled(walk, 0.8), hands_from=350)
    hands = [t for t in report["contacts"]["tasks"] if t["effector"].endswith("wrist")]
    assert [t["window"] for t in hands] == [[350, 524]] * 2 and all(t["reached"] == 1.0 for t in hands)


def test_scaling_validates():
    walk = mocap.load(sample_path())
    with pytest.raises(ValueError, match="unknown segment 'tail'"):
        scaled(walk, {"tail": 2.0})
    with pytest.raises(ValueError, match="segment 'upper_arm': the ratio must lie in 0.001 to 1000, found -1"):
        scaled(walk, {"upper_arm": -1.0})
    with pytest.raises(ValueError, match="the scale must lie in 0.001 to 1000, found 1e-308"):
        scaled(walk, 1e-308)


def test_cli_retarget(tmp_path, capsys):
    out, rep = tmp_path / "small.bvh", tmp_path / "r.json"
    spec = ",".join(f"{k}={v}" for k, v in TABLE_5_1.items())
    assert main(["retarget", str(sample_path()), "--scale", spec, "-o", str(out), "--report", str(rep)]) == 0
    assert "legs x0.71" in capsys.readouterr().out
    report = json.loads(rep.read_text())
    assert report["mapping"] == {"source": "cmu", "target": "cmu"} and "contacts" in report
    assert mocap.load(out).n_frames == 524
    assert main(["retarget", str(sample_path()), "--to", str(TARGETS[0]), "-o", str(tmp_path / "b.bvh"), "--no-plant-feet"]) == 0
    assert main(["retarget", str(sample_path()), "-o", str(out)]) == 2
    with pytest.raises(SystemExit) as e:
        main(["retarget", str(sample_path()), "--scale", "upper_arm=x", "-o", str(out)])
    assert e.value.code == 2


def test_onto_a_mixamo_rig_and_back(walk):
    """The walk's skeleton under Mixamo's names (mixamorig:...), joints beyond Mixamo's roles
    renamed away: found by the mixamo mapping, bones along the source's, and back again."""
    rig = mixamo_walk()
    there, report = retarget(walk, rig, plant_feet=False)
    assert report["mapping"] == {"source": "cmu", "target": "mixamo"} and max(report["bone_direction_error_deg"].values()) < 1e-4
    back, _ = retarget(there, walk, plant_feet=False)
    body = humanoid(walk.skeleton)
    limbs = [body.joint(f"{s}_{r}") for s in SIDES for r in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")]
    assert np.linalg.norm(walk.fk().positions[:, limbs] - back.fk().positions[:, limbs], axis=2).max() < 0.05 * _leg(walk)


@pytest.mark.parametrize("jit", [True, False], ids=["jit", "py_func"])
def test_local_linear_fits_are_weighted_ridge_least_squares(jit):
    """``kernels.retarget.local_linear`` against the normal equations solved by numpy: each query's
    fit over its rows found, Gaussian weights, ridged, within their values' range; a query with none found gets 0; a query on
    a data point of a linear field gets its value."""
    from mocap.kernels.retarget import local_linear

    rng = np.random.default_rng(7)
    data, query = rng.normal(size=(40, 3)), rng.normal(size=(6, 3))
    values = np.c_[data @ [1.0, -2.0, 0.5] + 3.0, rng.normal(size=40)]
    near = np.sort(rng.uniform(0.0, 2.0, size=(6, 8)), axis=1)
    at = rng.integers(0, 40, size=(6, 8))
    near[1, 5:], near[4] = np.inf, np.inf
    width, ridge = 0.7, 1e-3
    out = np.empty((6, 2))
    (local_linear if jit else local_linear.py_func)(out, query, data, values, near, at, width, ridge)
    for n in range(6):
        rows = np.isfinite(near[n])
        basis = np.c_[np.ones(rows.sum()), (data[at[n, rows]] - query[n]) / width]
        w = np.exp(-0.5 * (near[n, rows] / width) ** 2)
        expected = np.linalg.solve(basis.T @ (w[:, None] * basis) + ridge * np.eye(4), basis.T @ (w[:, None] * values[at[n, rows]]))[0]
        if rows.any():  # (read within the range of the rows' values)
            expected = np.clip(expected, values[at[n, rows]].min(0), values[at[n, rows]].max(0))
        assert np.allclose(out[n], expected, rtol=1e-9, atol=1e-12)
    assert (out[4] == 0.0).all()
    on = np.empty((1, 2))
    local_linear(on, data[:1].copy(), data, values, np.zeros((1, 8)) + np.arange(8) * 0.1, np.arange(8)[None], 0.5, 1e-12)
    assert abs(on[0, 0] - values[0, 0]) < 1e-6
