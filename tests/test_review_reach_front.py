"""A reachable reach in front of or above the shoulder (review 14 of issue 24): the left hand
0.8 arm from its shoulder (taken at the window's middle frame), 1 s window, default eases. An
arm does this with the elbow part-bent; the edit instead folds the elbow past its 160-degree
limit and left the hand far off the target through the hold (the joint-limit pass did it, issue 24's
elbow fix: an elbow folding past its limit now opens the hand out from the shoulder, and the
swivel about the shoulder-wrist line may swing the elbow out and up). Overhead, the walk carries
the shoulder on under and past the goal until no swivel keeps the shoulder's cone: the trunk
leans back to it (``mocap.edit.reach.cone_lean``); on cmu-max and Xia the elbow's own bend
spun about the arm's line as the goal passed overhead and the swivel keeping the limits flipped
with it (the limit pass now smooths that spin first: ``mocap.edit.limits._Limb.despun``).
Measured on the written file by ``tests/motion_measures.py``'s own FK."""

import numpy as np
import pytest

import mocap
import motion_measures as mm
import natural_scenarios as ns
from conftest import DATA, SHARED, load_quiet
from mocap.cli import sample_path
from mocap.edit import Reach, edit

CASES = {"cmu-forward-30": (sample_path(), 30.0, 0.0), "cmu-overhead": (sample_path(), 90.0, 0.0),
         "pymo-out-60": (DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", 60.0, 90.0),
         "cmu-max-overhead": (DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", 90.0, 0.0),
         "xia-overhead-out": (SHARED / "xia-cmuskel_neutral_01_walk.bvh", 90.0, 90.0)}  # clip, elevation, azimuth from forward


@pytest.mark.parametrize("case", CASES)
def test_a_reachable_target_in_front_or_above_is_reached_with_the_elbow_within_its_limit(case, tmp_path):
    path, elevation, azimuth = CASES[case]
    if not path.exists():
        pytest.skip(f"{path.name} is in the shared corpus, absent here")
    src = mm.Clip(load_quiet(path))
    w = ns.window(src, 1.0)
    start, stop, _ = w
    mid = (start + stop) // 2
    forward, left = (v[mid] for v in ns.body_axes(src))
    wrist = src.table["left"]["wrist"]
    elbow = src.parents[wrist]
    shoulder = src.parents[elbow]
    e, a = np.radians(elevation), np.radians(azimuth)
    arm = ns.arm_length(src)
    goal = src.positions[mid, shoulder] + 0.8 * arm * (np.cos(e) * (np.cos(a) * forward + np.sin(a) * left) + np.sin(e) * ns._up(src))
    edited, _ = edit(src.motion, [Reach("left_hand", tuple(goal), start, stop)])
    mocap.save(edited, tmp_path / "out.bvh")
    out = mm.Clip(load_quiet(tmp_path / "out.bvh"), ref=src)
    P = out.positions
    third = (stop - start) // 3
    held = slice(start + third, stop - third)
    miss = np.linalg.norm(P[held, wrist] - goal, axis=1).max() / arm
    upper, lower = P[start:stop, elbow] - P[start:stop, shoulder], P[start:stop, wrist] - P[start:stop, elbow]
    cos = np.einsum("fi,fi->f", upper, lower) / np.linalg.norm(upper, axis=1) / np.linalg.norm(lower, axis=1)
    bend = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max()
    assert miss <= 0.02 and bend <= 160.0, (miss, bend)
    failed = {k: b["text"] for k, b in mm.acceptance(src, out, reach=ns._default_reach(src, w)).items() if not b["ok"]}
    assert not failed, failed  # (and the other bars: joint speeds, hinges, knee dips, the trunk ...)


EASE_CLIPS = {"cmu": sample_path(), **{k: SHARED / f"{v}.bvh" for k, v in (
    ("xia", "xia-cmuskel_neutral_01_walk"), ("bandai", "bandai1_walk_normal_001"), ("pymo", "pymo_av-8walk-meredith-hvha-rep1"),
    ("cmu-max", "cmu-max_131_01_mj-start-walk-stop"), ("z-up-fingers", "pybvh_test3_fingers"))}}


@pytest.mark.parametrize("ease", [0.0, 0.05])
@pytest.mark.parametrize("name", EASE_CLIPS)
def test_a_reach_asked_without_eases_leans_the_trunk_in_no_faster_than_its_bar(name, ease, tmp_path):
    """The left hand 0.3 arm up and out from its captured place (the harness's near reach), 1 s,
    ``ease_in = ease_out`` = 0 or 0.05 s: where the goal needs the trunk, the speed governor eases
    the hand in and out over longer (the report's ``governed``) and the trunk's lean follows those
    eases (it came in whole at the window's first frame: Spine1 1,121 deg/s on the bundled walk,
    xia's walk leaning 30 degrees in a frame; pymo's one spine joint 829 deg/s with 0.05 s). No
    spine joint may turn faster than the larger of 2.5x its source peak and 360 deg/s: the user
    cut the hand's move, not the trunk's."""
    path = EASE_CLIPS[name]
    if not path.exists():
        pytest.skip(f"{path} is absent (the shared corpus)")
    src = mm.Clip(load_quiet(path))
    start, stop, _ = ns.window(src, 1.0)
    goal = ns.reach_goal(src, (start, stop), 0.3)
    edited, _ = edit(src.motion, [Reach("left_hand", tuple(goal), start, stop, ease_in=ease, ease_out=ease)])
    mocap.save(edited, tmp_path / "out.bvh")
    out = mm.Clip(load_quiet(tmp_path / "out.bvh"), ref=src)
    spine = [int(np.flatnonzero(src.rotating == j)[0]) for j in mm.spine_joints(src.parents, src.table)]
    peak, source_peak = np.nanmax(out.speeds[:, spine], axis=0), np.nanmax(src.speeds[:, spine], axis=0)
    assert np.all(peak <= np.maximum(2.5 * source_peak, 360.0)), (peak, source_peak)
