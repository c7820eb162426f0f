"""Edits on real clips of several skeleton conventions: what the report promises, checked."""

import json
from dataclasses import replace

import numpy as np
import pytest

import mocap
import motion_measures as mm
from conftest import CLIPS as ALL_CLIPS, DATA, SHARED, load_quiet
from mocap.cli import main, sample_path
from mocap.edit import LookAt, PlantFeet, Reach, edit, script as edit_script, window_weights
from mocap.humanoid import humanoid
from mocap.scene import Box
from mocap.up_axis import Up

CLIPS = [sample_path(), DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh"]
CLIPS += [p for p in [SHARED / "bandai1_walk_normal_001.bvh"] if p.exists()]


@pytest.fixture(params=CLIPS, ids=lambda p: p.stem.split("_")[0], scope="module")
def clip(request):
    return load_quiet(request.param)


def _joints_changed(before, after):
    sk = before.skeleton
    diff = (before.channels != after.channels).any(0)
    return {sk.names[j] for j in range(sk.n_joints) if sk.channel_count[j] and
            diff[sk.channel_start[j]:sk.channel_start[j] + sk.channel_count[j]].any()}


def _legs_and_pelvis(body):
    sk = body.skeleton
    out = set()
    for side in ("left", "right"):
        out |= {sk.names[j] for j in body.path(body.joint("pelvis"), body.joint(f"{side}_ankle"))}
    return out | {sk.names[j] for j in sk.with_ancestors([body.joint("pelvis")])}


def test_easing_is_in_seconds():
    from mocap.edit import ease_frames

    assert ease_frames(Reach("left_hand", (0, 0, 0), 0, 240), 1 / 120) == (36, 36)  # 0.3 s
    assert ease_frames(Reach("left_hand", (0, 0, 0), 0, 60), 1 / 30) == (9, 9)
    assert ease_frames(Reach("left_hand", (0, 0, 0), 0, 30), 1 / 120) == (10, 10)  # a third of a short window
    assert ease_frames(Reach("left_hand", (0, 0, 0), 0, 30, ease_in=0.05, ease_out_frames=4), 1 / 120) == (6, 4)
    with pytest.raises(ValueError, match="seconds or in frames"):
        ease_frames(Reach("left_hand", (0, 0, 0), 0, 30, ease_in=0.05, ease_in_frames=4), 1 / 120)


def _long_window(src, seconds=3.0):
    """``[start, stop)``: up to ``seconds`` of frames in the middle of a ``motion_measures.Clip``'s motion."""
    first, end = src.first + 1, len(src.positions) - 1
    n = min(int(round(seconds / src.frame_time)), end - first)
    start = (first + end - n) // 2
    return start, start + n


TIMED = CLIPS + [DATA / "pybvh_test3_fingers.bvh"]  # (Z-up)


@pytest.mark.parametrize("path", TIMED, ids=lambda p: p.stem.split("_")[0])
def test_default_eases_grow_with_the_way_to_travel(path):
    """A reach given no ease eases as a minimum-jerk move at the hand's own peak speed about its
    shoulder (measured here on the source): 1.875 x the way / that speed, from 0.2 s to a third
    of the window; a farther goal eases longer; eases given stay as given. (The goal goes with
    the captured wrist, ``share`` of the arm up, within reach, so the way is the same all along.)"""
    clip = load_quiet(path)
    src = mm.Clip(clip)
    start, stop = _long_window(src)
    third, ft = (stop - start) // 3, src.frame_time
    wrist = src.table["left"]["wrist"]
    elbow = src.parents[wrist]
    shoulder = src.parents[elbow]
    P = src.positions
    speed = np.linalg.norm(np.diff(P[:, wrist] - P[:, shoulder], axis=0), axis=-1)[src.first:].max() / ft
    arm = np.linalg.norm(P[0, wrist] - P[0, elbow]) + np.linalg.norm(P[0, elbow] - P[0, shoulder])
    up = np.zeros(3)
    up[src.up[0]] = src.up[1]
    eases, wants = {}, {}
    for share in (0.05, 0.7):
        goal = P[start:stop, wrist] + share * arm * up
        _, report = edit(clip, [Reach("left_hand", goal, start, stop)])
        eases[share] = report["tasks"][0]["eases"]
        assert report["tasks"][0]["governed"] is None
        wants[share] = min(max(1.875 * share * arm / speed, 0.2), third * ft) / ft
        assert all(abs(e - wants[share]) <= 1.5 for e in eases[share]), (share, eases[share], wants[share])
    assert all(far > near or far == third for far, near in zip(eases[0.7], eases[0.05])), eases  # (a short clip: both a third)
    _, report = edit(clip, [Reach("left_hand", goal, start, stop, ease_in=0.25)])
    assert report["tasks"][0]["eases"] == [round(0.25 / ft), eases[0.7][1]]


@pytest.mark.parametrize("path", TIMED, ids=lambda p: p.stem.split("_")[0])
def test_a_look_further_round_eases_longer(path):
    """A look-at given no ease eases by the head's angle to travel against its own peak turn from
    the chest: further round, longer, never past a third of the window. (The target turns with
    the hips, at head height.)"""
    clip = load_quiet(path)
    src = mm.Clip(clip)
    start, stop = _long_window(src)
    P, t = src.positions[start:stop], src.table
    up = np.zeros(3)
    up[src.up[0]] = src.up[1]
    left = mm._unit(mm.horizontal(P[:, t["left"]["hip"]] - P[:, t["right"]["hip"]], src.up))
    forward = np.cross(left, up)
    eases = []
    for deg in (10.0, 60.0):
        a = np.radians(deg)
        target = P[:, t["head"]] + 2.0 * src.leg * (np.cos(a) * forward + np.sin(a) * left)
        _, report = edit(clip, [LookAt(target, start, stop)])
        eases.append(report["tasks"][0]["eases"])
    third = (stop - start) // 3
    assert all(round(0.2 / src.frame_time) <= e <= third for pair in eases for e in pair), eases
    assert all(far > near or far == third for far, near in zip(*eases[::-1])), eases


def test_window_weights_ease_hold_and_return():
    w = window_weights(20, 5, 15, 3, 3)
    assert (w[:5] == 0).all() and (w[15:] == 0).all() and (w[8:12] == 1).all()
    assert (np.diff(w[5:9]) > 0).all() and (np.diff(w[11:15]) < 0).all() and 0 < w[5] < 0.2 and 0 < w[14] < 0.2


def test_planted_feet_stop_skating(clip):
    edited, report = edit(clip, [PlantFeet()])
    body = humanoid(clip.skeleton)
    feet = report["tasks"][0]["feet"]
    for foot, f in feet.items():
        assert f["n_contact_frames"] > 0.15 * clip.n_frames, foot
        assert f["reached"] == 1.0 and f["skate_after"]["pivot_skate"] < 0.75 * f["skate_before"]["pivot_skate"], (foot, f)
        assert f["skate_after"]["n_skating_frames"] <= f["skate_before"]["n_skating_frames"]
    assert report["max_bone_length_change"] < 1e-9 and report["hinge_reversals"] == 0
    leg = np.linalg.norm(np.diff(clip.fk(slice(0, 1)).positions[0, body.path("left_hip", "left_ankle")], axis=0), axis=1).sum()
    assert report["max_pelvis_drop"] < 0.05 * leg
    assert _joints_changed(clip, edited) <= _legs_and_pelvis(body)  # arms, spine and head untouched, bit for bit
    # frames no contact reaches (nor its blend, nor the pelvis smoothing) are bit-identical
    held = np.zeros(clip.n_frames, bool)
    margin = int(0.25 / clip.frame_time) + 10  # the blend and the pelvis's smoothing (about 0.2 s)
    for f in feet.values():
        for a, b in f["contacts"]:
            held[max(a - margin, 0):b + margin] = True
    assert np.array_equal(edited.channels[~held], clip.channels[~held])


def test_a_raised_floor_lifts_the_planted_feet(clip):
    """The soles (``tests/test_floors.py`` measures them independently) on a floor 10 units over
    the captured one: in every contact within 2 % of the leg of it, never further under it."""
    edited, report = edit(clip, [PlantFeet(floor=report_floor(clip) + 10.0)])
    assert abs(report["floor"]["new"] - report["floor"]["captured"] - 10.0) < 1e-9
    for f in report["tasks"][0]["feet"].values():
        assert f["reached"] == 1.0 and f["floor"]["max_sink"] <= 0.02 * report["leg_length"] and not f["floor"]["hovering_contacts"]
    assert not report["unmet"]


def report_floor(clip):
    _, report = edit(clip, [PlantFeet(floor=0.0)])
    return report["floor"]["captured"]


def test_reach_moves_only_the_arm_inside_its_window(clip):
    body = humanoid(clip.skeleton)
    pose = clip.fk().positions
    wrist, shoulder = body.joint("left_wrist"), body.joint("left_shoulder")
    start, stop, ease = clip.n_frames // 3, clip.n_frames // 3 + 90, 30
    mid = (start + stop) // 2
    upper, fore = np.linalg.norm(np.diff(pose[mid, body.path("left_shoulder", "left_wrist")], axis=0), axis=1)
    # a point moving with the shoulder, raised from where the wrist hangs, in the middle of the arm's reach
    hang = pose[mid, wrist] - pose[mid, shoulder]
    aim = hang / np.linalg.norm(hang) + [0.0, 0.8, 0.0]
    target = pose[start:stop, shoulder] + aim / np.linalg.norm(aim) * (upper + fore + abs(upper - fore)) / 2
    edited, report = edit(clip, [Reach("left_hand", target, start, stop, strategy="limb", ease_in_frames=ease, ease_out_frames=ease)])
    task = report["tasks"][0]
    after = edited.fk().positions
    assert task["reached"] == 1.0 and report["max_bone_length_change"] < 1e-9 and report["hinge_reversals"] == 0
    hold = slice(start + ease, stop - ease)
    assert np.linalg.norm(after[hold, wrist] - target[ease:-ease], axis=1).max() <= task["tolerance"]
    outside = np.r_[0:start, stop:clip.n_frames]
    assert np.array_equal(edited.channels[outside], clip.channels[outside])
    arm = {clip.skeleton.names[j] for j in body.path("left_shoulder", "left_wrist")}
    assert _joints_changed(clip, edited) <= arm
    # continuity at the window's edges: no wrist step much larger than the capture's own fastest
    steps = np.linalg.norm(np.diff(after[start - 2:stop + 2, wrist], axis=0), axis=1)
    assert steps.max() <= 2.0 * np.linalg.norm(np.diff(pose[:, wrist], axis=0), axis=1).max()


def test_far_targets_bend_the_trunk(walk):
    body = humanoid(walk.skeleton)
    pose = walk.fk().positions
    start, stop = 200, 260
    shoulder, wrist = body.joint("left_shoulder"), body.joint("left_wrist")
    arm = np.linalg.norm(np.diff(pose[230, body.path("left_shoulder", "left_wrist")], axis=0), axis=1).sum()
    down = pose[start:stop, shoulder] + [0, -1.05 * arm, 0.3 * arm]  # further than the arm alone reaches
    edited, report = edit(walk, [Reach("left_hand", down, start, stop, strategy="trunk", ease_in_frames=10, ease_out_frames=10)])
    task = report["tasks"][0]  # (straightening in a 10-frame ease, the arm lags its path by up to 1 % a few frames)
    assert task["max_trunk_lean_deg"] > 0 and task["reached"] > 0.9 and task["max_residual"] < 0.01 * arm, task
    assert task["held_at_goal"] >= 0.9 and not report.get("snaps")
    assert {"LowerBack", "Spine", "Spine1"} & _joints_changed(walk, edited)
    assert _joints_changed(walk, edited).isdisjoint(_legs_and_pelvis(body) - {"Hips"}) and "Hips" not in _joints_changed(walk, edited)
    assert all(v["edited"] == 0 for v in report["limit_violations"].values()), report["limit_violations"]
    assert np.linalg.norm(edited.fk().positions[215:245, wrist] - down[15:45], axis=1).max() < 0.01 * arm
    assert report["max_bone_length_change"] < 1e-9


def test_both_hands_and_feet_at_once_write_a_bvh_that_reads_back(walk, tmp_path):
    pose = walk.fk().positions
    body = humanoid(walk.skeleton)
    tasks = [PlantFeet()]
    for side in ("left", "right"):
        s, w = body.joint(f"{side}_shoulder"), body.joint(f"{side}_wrist")
        tasks.append(Reach(f"{side}_hand", pose[300:360, s] + 0.7 * (pose[300:360, w] - pose[300:360, s]) + [0, 1.0, 1.0],
                           300, 360))
    edited, report = edit(walk, tasks)
    assert all(t["reached"] == 1.0 for t in report["tasks"][1:])
    mocap.save(edited, tmp_path / "e.bvh")
    again = mocap.load(tmp_path / "e.bvh")
    np.testing.assert_array_equal(again.channels, edited.channels)
    np.testing.assert_allclose(again.fk().positions, edited.fk().positions, atol=1e-9)
    from mocap.edit.report import to_json

    again = json.loads(to_json(report))
    assert again["n_frames"] == walk.n_frames and len(again["tasks"][1]["residual"]) == 60


@pytest.mark.parametrize("script,match", [
    ("[[task]]\ntype = 'jump'\n", "task 1: 'type': expected one of"),
    ("[[task]]\ntype = 'reach'\neffector = 'left_hand'\ntarget = [1, 2, 3]\n", "task 1 \\(reach\\): 'window'"),
    ("[[task]]\ntype = 'reach'\neffector = 'left_hand'\nframes = [10, 9999]\ntarget = [1, 2, 3]\n", "0 <= start < stop <= 524"),
    ("[[task]]\ntype = 'reach'\neffector = 'left_hand'\nframes = [10, 20]\ntarget = [1, 2]\n", "'target': expected a list of 3"),
    ("[[task]]\ntype = 'reach'\neffector = 'left_hand'\nframes = [10, 20]\n", "either 'target'"),
    ("[[task]]\ntype = 'plant_feet'\nfeet = ['left_hand']\n", "'feet': expected a list among"),
    ("[[task]]\ntype = 'plant_feet'\nflor = 2\n", "unknown keys \\['flor'\\]"),
    ("task = 3\n", "expected a list of tasks"),
])
def test_bad_scripts_say_where_and_what(tmp_path, script, match):
    path = tmp_path / "s.toml"
    path.write_text(script)
    with pytest.raises(ValueError, match=match):
        edit_script.load(path, 524)


def test_example_script_and_json_scripts_parse(tmp_path):
    tasks, obstacles = edit_script.load(edit_script.examples()["reach_and_plant"], 524)
    assert [type(t).__name__ for t in tasks] == ["PlantFeet", "Reach", "LookAt"] and obstacles == []
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"task": [{"type": "reach", "effector": "head", "frames": [0, 10],
                                          "path": [[0, 0, 1, 2], [9, 9, 1, 2]]}]}))
    (reach,), _ = edit_script.load(path, 524)
    np.testing.assert_allclose(reach.target[:, 0], np.arange(10))


def test_cli_edit_writes_bvh_and_report(tmp_path, capsys):
    out, rep = tmp_path / "o.bvh", tmp_path / "r.json"
    status = main(["edit", str(sample_path()), "--reach", "left_hand@220:300=5.5,19,13", "--plant-feet", "-o", str(out),
                   "--report", str(rep)])
    text = capsys.readouterr().out
    assert status == 0 and "reach left_wrist (LeftHand) [220, 300)" in text and "plant left_ankle (LeftFoot)" in text
    report = json.loads(rep.read_text())
    assert report["mapping"] == "cmu" and len(report["tasks"]) == 2
    assert mocap.load(out).n_frames == 524
    assert main(["edit", str(sample_path()), "-o", str(out)]) == 2  # nothing to do
    assert main(["edit", "--example"]) == 0 and "[[task]]" in capsys.readouterr().out
    assert main(["edit", "--example", "foot_on_table"]) == 0 and "[[obstacle]]" in capsys.readouterr().out
    assert main(["edit", "--example", "nope"]) == 2


@pytest.mark.parametrize("name", ["left_hand_touch", "both_hands", "foot_on_table", "reach_and_plant"])
def test_the_original_scenarios_on_the_bundled_walk(walk, name):
    tasks, obstacles = edit_script.load(edit_script.examples()[name], walk.n_frames)
    edited, report = edit(walk, tasks, obstacles=obstacles)
    for task in report["tasks"]:
        if task["type"] == "PlantFeet":
            assert all(f["reached"] == 1.0 for f in task["feet"].values())
        else:
            assert task["reached"] == 1.0, task["type"]
        if task["type"] == "Reach":  # (at the target asked, not only at the goal the edit moved it to)
            assert task["held_at_goal"] >= 0.9, task
    assert report["hinge_reversals"] == 0 and report["max_bone_length_change"] < 1e-9
    assert all(p["edited"] == 0.0 for p in report["penetration"].values())
    assert all(v["edited"] == 0 for v in report["limit_violations"].values())


def test_obstacles_get_waypoints_over_their_edges(walk):
    """The example's table and a goal 2.2 inside its near edge, as the original work had it: the
    reach straight through the table without it, kept out of it with it, and held short of its
    goal, unmet (the shin would cut the edge on the way in and out)."""
    tasks, obstacles = edit_script.load(edit_script.examples()["foot_on_table"], walk.n_frames)
    tasks = [tasks[0], replace(tasks[1], target=(-7.0, 6.7, 25.0))]
    (table,) = obstacles
    sk = walk.skeleton
    bones = np.flatnonzero(sk.parents >= 0)
    depth = lambda p: mm.box_depth(p[:, sk.parents[bones]], p[:, bones], table.lo, table.hi)  # noqa: E731
    through = edit(walk, tasks)[0].fk().positions  # the same reach without knowing the table
    assert depth(through).max() > 0.1
    over, report = edit(walk, tasks, obstacles=obstacles)
    assert depth(over.fk().positions).max() == 0.0
    reach = report["tasks"][1]
    assert reach["reached"] == 1.0 and reach["held_at_goal"] < 0.9 and reach["max_goal_distance"] > 1.0
    assert any(line.startswith("task 2 (reach right_ankle) held at its target in 0%") for line in report["unmet"]), report["unmet"]


@pytest.mark.parametrize("up", [Up(2, 1.0), Up(1, -1.0)], ids=["+Z", "-Y"])
def test_the_way_over_a_box_goes_over_its_top_along_the_clips_up_axis(up):
    """From beside a box to the middle of its top: one waypoint, ``clearance`` over the top along
    ``up`` (not the box's Y) and out from the face the path comes in through."""
    from mocap.edit.reach import waypoints

    box = Box("box", (-1.0, -1.0, -1.0), (1.0, 3.0, 1.0))  # its top 1 high along either axis (its Y reaches 3)
    start, end = np.array([3.0, 0.0, 0.0]), 1.1 * up.vector  # out past its +X face, below the top; over the top
    (lift,) = waypoints(start, np.zeros((0, 3)), end, [box], 0.25, up)
    assert up.height(lift) == pytest.approx(1.25)
    assert lift[0] == pytest.approx(1.25)


def test_targets_beyond_arm_and_lean_carry_the_pelvis_feet_kept(clip):
    """Alg. 4.9's third case: a target out to the side, 1.35 arm's lengths from the shoulder,
    moving with the walker; the pelvis goes towards it and the legs keep the feet planted."""
    from mocap.edit.reach import arm_length

    body = humanoid(clip.skeleton)
    pose = clip.fk().positions
    start, stop = clip.n_frames // 3, clip.n_frames // 3 + 90
    mid = (start + stop) // 2
    shoulder = body.joint("right_shoulder")
    arm = arm_length(body, "right_hand", pose[mid:mid + 1])
    side = pose[mid, shoulder] - pose[mid, body.joint("left_shoulder")]
    side[1] = 0.0
    target = pose[start:stop, shoulder] + side / np.linalg.norm(side) * 1.35 * arm
    edited, report = edit(clip, [PlantFeet(), Reach("right_hand", target, start, stop)])
    reach = report["tasks"][1]
    # the carry moves the pelvis no faster than the capture's own and the legs allow: the hand is left a little short while
    # held (and the report says so); where the arm would turn faster than its bound, it eases longer and goes a share of the way
    governed = reach["governed"] or {"share_of_the_way": 1.0}
    ease_in, ease_out = reach["eases"]  # (as timed by the way to travel, or as the governor lengthened them)
    held = slice(start + ease_in, stop - ease_out)
    after = edited.fk().positions
    wrist = body.joint("right_wrist")
    short, captured = (np.linalg.norm(p[held, wrist] - target[held.start - start:held.stop - start], axis=1).max() for p in (after, pose))
    assert short < (0.3 * arm if governed["share_of_the_way"] == 1.0 else 0.8 * captured)
    assert reach["max_pelvis_carry"] > 0 and report["max_root_shift"] > 0 and (reach["reached"] == 1.0 or report["unmet"])
    # (cmu-max's dancer stands on an ankle at its limit's edge: some held frames give way to keep it, and are reported; the
    # knee's swivel that would keep it turns no faster than the hip's speed bound)
    assert all(f["reached"] >= 0.85 for f in report["tasks"][0]["feet"].values())
    assert report["hinge_reversals"] == 0 and report["max_bone_length_change"] < 1e-9
    assert sum(v["edited"] for v in report["limit_violations"].values()) <= 2
    # the pelvis moves only inside the window; a held foot's limit swivel eases in over up to 0.3 s before it (no faster
    # than the hip's speed bound), a little
    plant_only = edit(clip, [PlantFeet()])[0]  # (the same pose; Euler branches may differ where the capture flips)
    near = int(round(0.3 / clip.frame_time))
    outside = np.r_[0:start - near, stop + near:clip.n_frames]
    np.testing.assert_allclose(edited.fk(outside).positions, plant_only.fk(outside).positions, rtol=0, atol=1e-9)
    margin = np.r_[max(start - near, 0):start, stop:min(stop + near, clip.n_frames)]
    assert np.abs(edited.fk(margin).positions - plant_only.fk(margin).positions).max() < 0.01 * report["leg_length"]


def test_look_at_turns_neck_and_head_only(clip):
    """A point 45 degrees to the left of the walker's heading, followed while held."""
    body = humanoid(clip.skeleton)
    pose = clip.fk().positions
    start, stop = clip.n_frames // 3, clip.n_frames // 3 + 90
    head, lh, rh = body.joint("head"), body.joint("left_hip"), body.joint("right_hip")
    left = pose[start:stop, lh] - pose[start:stop, rh]
    left[:, 1] = 0.0
    width = np.linalg.norm(left, axis=1, keepdims=True)
    forward = np.cross(left / width, [0.0, 1.0, 0.0])
    target = pose[start:stop, head] + (0.71 * forward + 0.71 * left / width) * 30 * width
    edited, report = edit(clip, [LookAt(target, start, stop, ease_in_frames=30, ease_out_frames=30)])
    task = report["tasks"][0]
    assert task["n_held_frames"] > 0 and task["reached"] == 1.0 and task["max_held_angle_error_deg"] < 0.5
    neck = {clip.skeleton.names[j] for j in body.path("chest", "head")[1:]}
    assert set(report["edited_joints"]) <= neck and report["n_edited_frames"] <= stop - start
    outside = np.r_[0:start, stop:clip.n_frames]
    assert np.array_equal(edited.channels[outside], clip.channels[outside])


@pytest.mark.parametrize("path", ALL_CLIPS, ids=lambda p: p.stem)
def test_every_corpus_clip_edits_cleanly(path):
    """Feet planted, a hand reaching and the head turning on every real clip there is."""
    clip = load_quiet(path)
    body = humanoid(clip.skeleton)
    pose = clip.fk().positions
    start, stop = clip.n_frames // 4, min(clip.n_frames // 4 + 60, clip.n_frames)
    shoulder, wrist = body.joint("left_shoulder"), body.joint("left_wrist")
    target = pose[start:stop, shoulder] + 0.7 * (pose[start:stop, wrist] - pose[start:stop, shoulder])
    away = pose[start, body.joint("head")] + 50 * (pose[start, body.joint("left_hip")] - pose[start, body.joint("right_hip")])
    edited, report = edit(clip, [PlantFeet(), Reach("left_hand", target, start, stop), LookAt(tuple(away), start, stop)])
    # (a straight knee bent by a hair of pelvis drop bends no faster than its bound: the foot a hair off for a frame or two)
    assert all(f["reached"] >= 0.98 and f["max_residual"] < 1e-3 * report["leg_length"] for f in report["tasks"][0]["feet"].values())
    assert report["tasks"][1]["reached"] == 1.0 and report["hinge_reversals"] == 0
    assert report["max_bone_length_change"] < 1e-9
    assert all(v["edited"] == 0 for v in report["limit_violations"].values())
    for f in report["tasks"][0]["feet"].values():
        assert f["skate_after"]["pivot_skate"] <= f["skate_before"]["pivot_skate"] + 1e-9


def test_targets_may_name_a_scene_object(tmp_path, walk):
    path = tmp_path / "s.toml"
    path.write_text("[[obstacle]]\nname = 'shelf'\nmin = [7.0, 16.0, 18.0]\nmax = [9.0, 17.0, 21.0]\n"
                    "[[task]]\ntype = 'reach'\neffector = 'left_hand'\ntarget = 'shelf'\nframes = [300, 350]\n"
                    "[[task]]\ntype = 'look_at'\ntarget = 'shelf:center'\nframes = [300, 350]\n")
    (reach, look), (shelf,) = edit_script.load(path, walk.n_frames)
    np.testing.assert_allclose(reach.target, [8.0, 17.0, 19.5])
    np.testing.assert_allclose(look.target, [8.0, 16.5, 19.5])
    path.write_text("[[task]]\ntype = 'reach'\neffector = 'left_hand'\ntarget = 'table'\nframes = [300, 350]\n")
    with pytest.raises(ValueError, match="the name of an object \\(none defined\\)"):
        edit_script.load(path, walk.n_frames)


def test_a_sloped_ground_moves_the_contacts_onto_it(walk):
    """Each contact comes down onto the slope where it is: the lowest point of the foot (its
    ankle, toe and toe's tip) over the contact within 2 % of the leg of the sloped floor."""
    body = humanoid(walk.skeleton)
    slope = (0.0, 0.1)  # rises 0.1 per unit of z: the walker goes uphill
    edited, report = edit(walk, [PlantFeet(slope=slope)])
    after = edited.fk().positions
    for foot in ("left_foot", "right_foot"):
        joints = np.flatnonzero(walk.skeleton.subtrees[body.effector(foot)])
        over = after[:, joints, 1] - 0.1 * after[:, joints, 2] - report["floor"]["new"]  # (F, K) over the slope
        for a, b in report["tasks"][0]["feet"][foot.replace("foot", "ankle")]["contacts"]:
            assert -0.02 * report["leg_length"] <= over[a:b].min() <= 0.02 * report["leg_length"], (foot, a, b, over[a:b].min())
    assert all(f["reached"] == 1.0 for f in report["tasks"][0]["feet"].values())


def test_live_chain_matches_the_clip_edit(walk):
    """The viewer's per-frame solve gives the pose the clip edit writes, the effector on target."""
    from mocap.ik import solve_chain
    from mocap.live import LiveChain

    body = humanoid(walk.skeleton)
    wrist, shoulder = body.joint("left_wrist"), body.joint("left_shoulder")
    pose = walk.fk(np.array([250])).positions[0]
    target = pose[shoulder] + 0.8 * (pose[wrist] - pose[shoulder]) + [0.0, 1.5, 1.5]
    positions, rotations = LiveChain(walk, wrist, shoulder).pose(250, target)
    edited, _ = solve_chain(walk, wrist, target, shoulder, frames=np.array([250]), pole="capture", keep_bend_axis=True,
                            tolerance=1e-5 * 7.58)
    again = edited.fk(np.array([250]))
    assert np.linalg.norm(positions[wrist] - target) < 1e-3
    np.testing.assert_allclose(positions, again.positions[0], atol=1e-6)


def test_tasks_take_a_body_point_by_its_role_or_its_other_name():
    """``Reach("left_wrist")`` is ``Reach("left_hand")``, as the README and scripts name them."""
    assert Reach("left_wrist", (0, 0, 0), 0, 1) == Reach("left_hand", (0, 0, 0), 0, 1)
    assert Reach("LeftHand", (0, 0, 0), 0, 1).effector == "LeftHand"
    assert PlantFeet(feet=("left_ankle", "right_foot")).feet == ("left_foot", "right_foot")
    walk = mocap.load(sample_path())
    by_role, = edit(walk, [Reach("left_wrist", (5.5, 19.0, 13.0), 220, 300)])[:1]
    assert not np.array_equal(by_role.channels, walk.channels)


def test_the_way_over_a_box_turns_its_corner_smoothly():
    """Through a waypoint over a box's edge the path bends over many steps, never in one: the
    polyline's 64-degree corner becomes turns of under 10 degrees a step, and it still passes the
    waypoint and ends at the goal (measured on the points along it)."""
    from mocap.edit.reach import along

    start, lift, goal = np.array([-0.3, 0.0, 0.0]), np.array([-0.05, 0.3, 0.0]), np.array([0.15, 0.25, 0.0])
    w = np.linspace(0.0, 1.0, 401)
    n = len(w)
    path = along(np.tile(start, (n, 1)), lift[None], np.tile(goal, (n, 1)), w)
    steps = np.diff(path, axis=0)
    unit = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    turn = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", unit[1:], unit[:-1]), -1.0, 1.0)))
    corner = np.degrees(np.arccos(np.dot(lift - start, goal - lift) / np.linalg.norm(lift - start) / np.linalg.norm(goal - lift)))
    assert corner > 45.0 and turn.max() < 10.0, (corner, turn.max())
    assert np.linalg.norm(path - lift, axis=1).min() < 1e-3
    np.testing.assert_allclose(path[[0, -1]], [start, goal], atol=1e-12)


def test_a_sharp_knee_dip_is_told_from_a_slow_one():
    """``sharp_dips``: a bend falling 8 degrees and rising back within 0.05 s either side is one
    dip, at its lowest frame; the same 8 degrees over half a second, or 3 degrees within 0.05 s, none."""
    from mocap.edit.feet import sharp_dips

    ft = 1.0 / 30.0
    base = np.full(60, 40.0)
    sharp, slow, small = base.copy(), base.copy(), base.copy()
    sharp[28:33] -= [0.0, 4.0, 8.0, 4.0, 0.0]
    slow -= 8.0 * np.exp(-0.5 * ((np.arange(60) - 30) / 6.0) ** 2)
    small[29:32] -= [1.5, 3.0, 1.5]
    assert [sharp_dips(b, ft).tolist() for b in (sharp, slow, small, base)] == [[30], [], [], []]


@pytest.mark.parametrize("name, frames", [("cmu_12_01_walk.bvh", (257, 267)), ("pybvh_test3_fingers.bvh", (45, 55))])
def test_a_reach_in_a_window_too_short_to_move_in_is_reported(name, frames):
    """A hand sent 9 units (about 55 cm) in a 10-frame window: its default eases, a third of the
    window, were 3 frames at 120 fps, and the report excused what a minimum-jerk move over 3
    frames needs (the elbow 6,300 deg/s against the walk's 175 at its peak, the shoulder 4,400):
    no snaps, nothing unmet. A timed move over less than 0.1 s is excused no faster than one over
    0.1 s: where the written file (the tests' own FK) turns the arm past that, the report says so."""
    clip = load_quiet(sample_path() if name.startswith("cmu") else DATA / name)
    body = humanoid(clip.skeleton)
    start, stop = frames
    wrist, shoulder = body.joint("left_wrist"), body.joint("left_shoulder")
    p = mm.fk(clip)[0]
    arm = np.linalg.norm(np.diff(p[start, body.path("left_shoulder", "left_wrist")], axis=0), axis=1).sum()
    goal = p[start, shoulder] + 0.9 * arm * np.array([0.0, 0.0, 1.0]) if name.startswith("cmu") else p[start, wrist] + [0.0, 0.0, 0.6 * arm]
    edited, report = edit(clip, [Reach("left_hand", tuple(goal), start, stop)])
    assert report["tasks"][0]["reached"] == 1.0
    speeds = mm.joint_speeds(mm.fk_full(edited)[1], clip.frame_time)
    source = mm.joint_speeds(mm.fk_full(clip)[1], clip.frame_time)
    elbow = body.joint("left_elbow")
    assert np.nanmax(speeds[:, elbow]) > 5.0 * np.nanmax(source[2:, elbow])  # (the move the window leaves: fast; the
    # step out of a reference pose in frame 0 left out)
    assert report["snaps"] and any(u.startswith("joints turning faster than") for u in report["unmet"]), report["unmet"]
