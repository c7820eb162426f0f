"""Look-at as a neck does it (issue 24, item 2), judged on the written files by
``tests/motion_measures.py`` (its own FK and its own head-from-chest measure): the head turns the
shorter way towards the target, at most 90 degrees of yaw from the chest and 20 degrees in a
frame, every joint within the issue's speed bars, frames outside the window untouched; a
target beyond the neck's reach holds the head at its limit, on the side it was, and says so."""

import dataclasses

import numpy as np
import pytest

import motion_measures as mm
from conftest import DATA, SHARED, load_quiet
from mocap.cli import sample_path
from mocap.edit import LookAt, Reach, edit
from mocap.humanoid import humanoid
from mocap.kernels import look as kernels

EASE = 0.3  # seconds of ease-in and -out every test asks for
CLIPS = {"cmu": (sample_path(), 200), "pymo": (DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", 500),
         "cmu-max": (DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", 500),
         "xia": (SHARED / "xia-cmuskel_neutral_01_walk.bvh", 150), "bandai": (SHARED / "bandai1_walk_normal_001.bvh", 80),
         "z-up": (DATA / "pybvh_test3_fingers.bvh", 5)}  # clip, the window's first frame


def _clip(name):
    path, start = CLIPS[name]
    if not path.exists():
        pytest.skip(f"{path.name} is in the corpus (../shared/data/bvh), which is absent")
    return load_quiet(path), start


def _point(clip, frame, left_deg, up_deg=0.0, legs=5.0):
    """A world point ``legs`` legs from the head at ``frame``, ``left_deg`` to the left of the hips'
    heading and ``up_deg`` above the level."""
    pos, _ = mm.fk(clip)
    t = mm.humanoid_table(clip.skeleton.names)
    axis, sign = mm.up_axis(pos[1:], clip.skeleton.names)
    up = np.zeros(3)
    up[axis] = sign
    leg = mm.leg_length(pos, t["left"]["hip"], t["left"]["knee"], t["left"]["ankle"])
    left = mm.horizontal(pos[frame, t["left"]["hip"]] - pos[frame, t["right"]["hip"]], (axis, sign))
    left /= np.linalg.norm(left)
    forward = np.cross(left, up)
    a, e = np.radians(left_deg), np.radians(up_deg)
    return pos[frame, t["head"]] + legs * leg * (np.cos(e) * (np.cos(a) * forward + np.sin(a) * left) + np.sin(e) * up)


def _look(clip, target, window, tmp_path, mapping=None, chest=0.0, ease=EASE):
    """The edit, the written file read back, the report, and the head measured on both."""
    import mocap

    edited, report = edit(clip, [LookAt(tuple(np.asarray(target).tolist()), *window, ease_in=ease, ease_out=ease, chest=chest)],
                          mapping=mapping)
    outside = np.r_[0:window[0], window[1]:clip.n_frames]
    assert np.array_equal(edited.channels[outside], clip.channels[outside])
    mocap.save(edited, tmp_path / "look.bvh")
    written = load_quiet(tmp_path / "look.bvh")
    points = np.broadcast_to(target, (clip.n_frames, 3)) if np.ndim(target) == 1 else np.concatenate(
        [np.repeat(target[:1], window[0], 0), target, np.repeat(target[-1:], clip.n_frames - window[1], 0)])
    src = mm.head_yaw_from_chest(clip, points=points)
    new = mm.head_yaw_from_chest(written, reference=clip, points=points)
    return written, report, src, new


def _within_the_bars(clip, written, window, src, new, ease=EASE):
    """The issue's bars over the window: the head within 90 degrees of yaw from the chest and
    20 degrees a frame (or no further than the capture there), every joint's peak angular speed
    within max(2.5 x its source peak, 360 deg/s, its source peak + 1.25 x 1.875 x its turn / the
    ``ease``; none where it is 0)."""
    a, b = window
    steps = slice(max(a, 1), min(b + 1, clip.n_frames))  # the speeds into, through and out of the window
    assert (np.abs(new["yaw"][a:b]) <= np.maximum(90.0, np.abs(src["yaw"][a:b]) + 1e-6)).all(), np.abs(new["yaw"][a:b]).max()
    assert (new["step"][steps] <= np.maximum(20.0, src["step"][steps] + 1e-6)).all(), np.nanmax(new["step"][steps])
    _, q_src = mm.fk(clip)
    _, q_new = mm.fk(written)
    first = 2 if mm.is_tpose_frame0(clip) else 1
    for j in np.flatnonzero((np.asarray(clip.skeleton.rot_cols) >= 0).any(1)):
        before, after = (mm.angular_speed(q[:, j], clip.frame_time) for q in (q_src, q_new))
        turn = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(q_src[a:b, j] * q_new[a:b, j], -1)), 0.0, 1.0))).max()
        peak = np.nanmax(before[first:])
        bar = max(2.5 * peak, 360.0, peak + 1.25 * 1.875 * turn / ease if ease else 0.0)
        assert np.nanmax(after[steps]) <= bar + 1e-6, (clip.skeleton.names[j], np.nanmax(after[steps]), bar)


def _held(clip, window):
    ease = int(round(EASE / clip.frame_time))
    return slice(window[0] + ease, window[1] - ease)


@pytest.mark.parametrize("name", list(CLIPS))
def test_a_look_70_degrees_left_turns_left_within_the_neck(name, tmp_path):
    clip, start = _clip(name)
    window = (start, min(start + int(round(1.0 / clip.frame_time)), clip.n_frames))
    target = _point(clip, start, 70.0)
    written, report, src, new = _look(clip, target, window, tmp_path)
    _within_the_bars(clip, written, window, src, new)
    held = _held(clip, window)
    aim, yaw = src["target_yaw"][held], new["yaw"][held]
    assert (aim > 0).all()  # (the target is on the left throughout)
    # facing it where the neck reaches that far (the neck slows into its limit 10 degrees short of 80) ...
    near = aim < 65
    assert (np.abs(yaw - aim)[near] < 3.0).all(), np.abs(yaw - aim)[near].max()
    # ... and at the limit, on its side, where it does not
    assert (yaw[~near] > 60.0).all() and (yaw > src["yaw"][held]).all()
    look = report["tasks"][0]
    assert look["n_wide_frames"] == look["n_snap_frames"] == 0 and look["reached"] == 1.0
    assert bool(look["n_clamped_frames"]) == any("clamped at the neck's limit" in m for m in report["unmet"])


def test_a_target_behind_the_body_holds_the_head_at_the_limit_and_says_so(tmp_path):
    """Straight behind, a little to the left: the head turns left as far as the neck does and
    stays there; the report says it is clamped at the neck's limit (unmet: the face never points
    at the target)."""
    clip, start = _clip("cmu")
    window = (start, start + 120)
    written, report, src, new = _look(clip, _point(clip, start, 170.0), window, tmp_path)
    _within_the_bars(clip, written, window, src, new)
    held = _held(clip, window)
    assert (new["yaw"][held] > 70.0).all() and (new["yaw"][held] < 90.0).all()
    look = report["tasks"][0]
    assert look["n_clamped_frames"] == look["n_held_frames"] > 0
    assert [m for m in report["unmet"] if "clamped at the neck's limit" in m] == [
        f"task 1 (look_at): clamped at the neck's limit in {look['n_held_frames']} held frames [[{held.start}, {held.stop}]]: "
        "the neck cannot turn the face that far from the chest"]


def test_a_target_the_walker_turns_past_keeps_its_side_then_swings_across(tmp_path):
    """PyMO's figure-eight walker turns right past a fixed point: it goes behind her left shoulder,
    round behind her and back into view on her right. The head holds at its left limit while
    the target is behind, never flips, and swings across to the right only once the target is
    within the neck's reach there."""
    clip, _ = _clip("pymo")
    window = (300, 1000)
    written, report, src, new = _look(clip, _point(clip, 300, 70.0), window, tmp_path)
    _within_the_bars(clip, written, window, src, new)
    aim, yaw = src["target_yaw"][slice(*window)], new["yaw"][slice(*window)]
    behind = np.flatnonzero(np.abs(aim) > 150)
    back = np.flatnonzero((aim > -80) & (aim < 0))
    assert behind.size and back.size and back[0] > behind[-1]  # (the target passes behind, then comes round on the right)
    assert (aim[behind] > 0).any() and (aim[behind] < 0).any()  # (from her left to her right, behind her)
    assert (yaw[60:back[0]] > 70.0).all()  # held on the left, through the crossing, until it is back within reach
    assert (yaw[back[0] + 120:-36] < 0).all()  # then on the right, with the target
    assert report["tasks"][0]["n_snap_frames"] == report["tasks"][0]["n_wide_frames"] == 0


@pytest.mark.parametrize("up_deg", [50.0, -40.0])
def test_a_look_up_or_down_pitches_the_head_that_way(up_deg, tmp_path):
    clip, start = _clip("cmu")
    window = (start, start + 120)
    written, report, src, new = _look(clip, _point(clip, start, 20.0, up_deg), window, tmp_path)
    _within_the_bars(clip, written, window, src, new)
    held = _held(clip, window)
    turn = new["pitch"][held] - src["pitch"][held]
    assert (np.sign(turn) == np.sign(up_deg)).all() and np.abs(turn).min() > 0.5 * abs(up_deg)
    assert (new["yaw"][held] > src["yaw"][held]).all()  # (and a little to the left)
    assert report["tasks"][0]["reached"] == 1.0


def test_the_report_lists_a_head_beyond_90_degrees_and_a_one_frame_snap(tmp_path, monkeypatch):
    """A neck allowed 170 degrees of yaw (a mapping's [limits]) turns past 90 to face a point
    behind; a target path that jumps from the left to the right makes the head snap where the
    look's pace is lifted (it is paced to 18 degrees a frame otherwise: the next test). Both are
    listed as unmet, with their frames."""
    import mocap.edit.look as look

    clip, start = _clip("cmu")
    window = (start, start + 120)
    wide = dataclasses.replace(humanoid(clip.skeleton).mapping, limits={"neck": [170, 80, 50, 45]})
    _, report, _, new = _look(clip, _point(clip, start, 150.0), window, tmp_path, mapping=wide)
    assert np.abs(new["yaw"][_held(clip, window)]).min() > 100.0
    assert any("head beyond 90 degrees of yaw from the chest" in m for m in report["unmet"])
    path = np.array([_point(clip, f, 60.0 if f < start + 60 else -60.0) for f in range(*window)])
    monkeypatch.setattr(look, "STEP_DEG", 180.0)
    monkeypatch.setattr(look, "PACE_DEG_S", 1e9)
    _, report, _, new = _look(clip, path, window, tmp_path)
    assert new["step"][start + 60] > 20.0
    assert f"task 1 (look_at): head turning more than 20 degrees in one frame at 1 frames [[{start + 60}, {start + 61}]]" \
        in report["unmet"]


@pytest.mark.parametrize("name", ["cmu", "xia", "z-up"])
def test_a_target_that_jumps_across_is_followed_at_the_looks_pace(name, tmp_path):
    """A target path that jumps from 60 degrees left to 60 right mid-window: the head swings
    across paced (320 deg/s, 18 degrees a frame at most), within the bars, no snap reported,
    and the report says how far the pace held it back."""
    clip, start = _clip(name)
    window = (start, min(start + int(round(1.0 / clip.frame_time)), clip.n_frames))
    mid = (window[0] + window[1]) // 2
    path = np.array([_point(clip, f, 60.0 if f < mid else -60.0) for f in range(*window)])
    written, report, src, new = _look(clip, path, window, tmp_path)
    _within_the_bars(clip, written, window, src, new)
    assert report["tasks"][0]["n_snap_frames"] == 0 and report["tasks"][0]["max_paced_deg"] > 60.0
    assert (new["yaw"][mid + int(round(0.4 / clip.frame_time)):window[1] - int(round(EASE / clip.frame_time))] < 0).all()


def test_max_angle_caps_the_turn_from_where_the_capture_looks(tmp_path):
    clip, start = _clip("cmu")
    window = (start, start + 120)
    target = _point(clip, start, 60.0)
    edited, report = edit(clip, [LookAt(tuple(target), *window, ease_in=EASE, ease_out=EASE, max_angle_deg=30.0)])
    src, new = mm.head_yaw_from_chest(clip), mm.head_yaw_from_chest(edited, reference=clip)
    turn = (new["yaw"] - src["yaw"])[_held(clip, window)]
    assert (turn > 25.0).all() and (turn < 32.0).all()
    look = report["tasks"][0]
    assert look["n_clamped_frames"] == look["n_held_frames"] and any("max_angle_deg (30) holds it" in m for m in report["unmet"])


@pytest.mark.parametrize("jitted", [True, False], ids=["jit", "python"])
def test_follow_yaw_keeps_a_target_passing_behind_on_its_side(jitted):
    """A target's yaw going left round behind the body (past +180, wrapped to -180) and on to the
    right side: followed continuously beyond 180 until it is within reach (85 degrees) on the
    right, where it comes back, once."""
    follow = kernels.follow_yaw if jitted else kernels.follow_yaw.py_func
    aim = np.radians(np.r_[np.linspace(60, 180, 13), np.linspace(-170, -60, 12)])
    out, crossed = np.empty_like(aim), np.empty(aim.size, bool)
    follow(out, crossed, aim, np.radians(85.0), np.radians(85.0))
    degrees = np.degrees(out)
    assert np.allclose(degrees[:13], np.linspace(60, 180, 13)) and np.allclose(degrees[13:22], np.linspace(190, 270, 9))
    assert np.flatnonzero(crossed).tolist() == [22] and np.allclose(degrees[22:], [-80, -70, -60])


@pytest.mark.parametrize("jitted", [True, False], ids=["jit", "python"])
def test_ease_jumps_spreads_a_jump_into_a_bounded_blend(jitted):
    ease = kernels.ease_jumps if jitted else kernels.ease_jumps.py_func
    track = np.r_[np.full(10, 1.0), np.linspace(-1.0, -0.8, 290)]
    jumps = np.zeros(track.size, bool)
    jumps[10] = True
    out = np.empty_like(track)
    ease(out, track, jumps, 0.01)
    steps = np.abs(np.diff(out))
    assert np.array_equal(out[:11], np.full(11, 1.0)) and steps.max() <= 0.0105  # (the blend's own speed is 0.01 a frame)
    assert (out[10:] <= 1.0).all() and (out[10:] >= track[10:]).all()  # between the value it left and the track
    settled = 10 + int(np.ceil(1.875 * 2.0 / 0.01))
    assert np.array_equal(out[settled + 1:], track[settled + 1:])


def _scenario_look(name, tmp_path):
    """The issue's look-at scenario (``tests/natural_scenarios``: 70 degrees left of the body's
    forward at head height, 2 legs away, a 1 s window mid-motion, default eases) on a clip: the
    window, the report, and the head from the chest on the source and on the written file."""
    import mocap
    import natural_scenarios as ns

    clip, _ = _clip(name)
    task = ns.scenarios(mm.Clip(clip))["look_at"].tasks[0]
    edited, report = edit(clip, [task])
    mocap.save(edited, tmp_path / "look.bvh")
    points = np.broadcast_to(task.target, (clip.n_frames, 3))
    return clip, (task.start, task.stop), report, mm.head_yaw_from_chest(clip, points=points), \
        mm.head_yaw_from_chest(load_quiet(tmp_path / "look.bvh"), reference=clip, points=points)


@pytest.mark.parametrize("name", ["cmu", "xia", "z-up"])
def test_a_look_aside_turns_about_the_chest_and_keeps_the_captures_roll(name, tmp_path):
    """On Y-up clips and the Z-up one (Z up, -Y forward), the head turns by yaw (and a little
    pitch) about the chest's own axes: its roll from the chest stays the capture's to a degree
    through the window, its yaw meets the target's where the neck reaches (and holds near the
    limit where not), its pitch the target's as it rises and falls."""
    clip, (a, b), report, src, new = _scenario_look(name, tmp_path)
    window = slice(a, b)
    assert np.abs(new["roll"] - src["roll"])[window].max() < 1.0, np.abs(new["roll"] - src["roll"])[window].max()
    ease_in, ease_out = report["tasks"][0]["eases"]
    held = slice(a + ease_in, b - ease_out)
    aim, yaw = new["target_yaw"][held], new["yaw"][held]
    near = aim < 65.0
    assert (np.abs(yaw - aim)[near] < 3.0).all() and (yaw[~near] > 60.0).all() and (yaw < 90.0).all()
    assert np.ptp((new["pitch"] - new["target_pitch"])[held]) < 3.0  # (the face this measures is the chest's forward carried
    # into the head, the library's the level forward: they differ by the chest's lean, a constant)


def test_a_look_eases_at_a_persons_head_pace(tmp_path):
    """A 40-degree look over 2.5 s eases in over about the time a minimum-jerk head turn of 40
    degrees peaking at 200 deg/s takes (1.875 x 40 / 200 = 0.375 s), not a third of the window,
    and the yaw it adds to the capture's turns no faster than that pace."""
    clip, start = _clip("cmu")
    window = (start - 100, start + int(round(2.5 / clip.frame_time)) - 100)
    target = _point(clip, start - 100, 40.0)
    edited, report = edit(clip, [LookAt(tuple(target), *window)])
    ease_in = report["tasks"][0]["eases"][0] * clip.frame_time  # (the walker goes on: the way out is longer)
    assert 0.3 < ease_in < 0.5, ease_in
    src, new = mm.head_yaw_from_chest(clip), mm.head_yaw_from_chest(edited, reference=clip)
    added = np.abs(np.diff(new["yaw"] - src["yaw"])) / clip.frame_time
    assert added[window[0]:window[1]].max() < 1.2 * 200.0, added[window[0]:window[1]].max()


def test_a_fast_headed_capture_still_looks_at_a_persons_pace(tmp_path):
    """A kick's head turns at 700 deg/s from the chest; timed by that, the look-at's default eases
    were 0.2 s and its head whipped. At a person's pace a 70-degree look takes all of a third
    of its 1 s window."""
    path = SHARED / "bandai1_kick_normal_001.bvh"
    if not path.exists():
        pytest.skip("the corpus (../shared/data/bvh) is absent: no kick to look over")
    import natural_scenarios as ns

    clip = load_quiet(path)
    task = ns.scenarios(mm.Clip(clip))["look_at"].tasks[0]
    _, report = edit(clip, [task])
    assert report["tasks"][0]["eases"] == [(task.stop - task.start) // 3] * 2


def _shoulders_turn(clip, edited):
    """(F,) degrees the written shoulders' line turned about the up axis from the capture's (left positive)."""
    t = mm.humanoid_table(clip.skeleton.names)
    parents = np.asarray(clip.skeleton.parents)
    shoulders = [int(parents[parents[t[s]["wrist"]]]) for s in ("left", "right")]
    pos = [mm.fk(m)[0] for m in (clip, edited)]
    axis, sign = mm.up_axis(pos[0][1:], clip.skeleton.names)
    up = np.zeros(3)
    up[axis] = sign
    a, b = (mm._unit(mm.horizontal(p[:, shoulders[0]] - p[:, shoulders[1]], (axis, sign))) for p in pos)
    return np.degrees(np.arctan2(np.cross(a, b) @ up, np.sum(a * b, -1)))


@pytest.mark.parametrize("name", ["cmu", "z-up"])
def test_a_large_look_shares_the_turn_with_the_chest_when_asked(name, tmp_path):
    """A point 110 degrees to the left is beyond the neck: alone it holds at its limit. Asked to
    (``chest=0.5``), the trunk turns too, within 45 degrees, the shoulders with it, the pelvis
    and legs as they were: the face comes round further (the neck's yaw and the shoulders'
    turn together), the neck turns less than alone."""
    clip, start = _clip(name)
    window = (start, min(start + int(round(1.0 / clip.frame_time)), clip.n_frames))
    target = _point(clip, start, 110.0)
    t = mm.humanoid_table(clip.skeleton.names)
    legs = [t[s][j] for s in ("left", "right") for j in ("hip", "knee", "ankle")]
    heads, turns = [], []
    for share in (0.0, 0.5):
        written, report, src, new = _look(clip, target, window, tmp_path, chest=share)
        _within_the_bars(clip, written, window, src, new)
        heads.append(new)
        turns.append(_shoulders_turn(clip, written))
        assert np.abs(mm.fk(written)[0][:, legs] - mm.fk(clip)[0][:, legs]).max() < 1e-6
        assert report["tasks"][0]["n_snap_frames"] == report["tasks"][0]["n_wide_frames"] == 0
    held = _held(clip, window)
    alone, shared = heads
    assert np.abs(turns[0]).max() < 1e-6 and (turns[1][held] > 20.0).all() and turns[1].max() < 45.0 + 1e-6
    assert (shared["yaw"][held] < alone["yaw"][held] - 5.0).all()  # the neck turns less ...
    assert (shared["yaw"][held] + turns[1][held] > alone["yaw"][held] + 20.0).all()  # ... and the face comes round further
    assert (np.nan_to_num(shared["step"]) <= 20.0).all()


def test_a_shared_look_at_a_target_passing_behind_never_flips(tmp_path):
    """The walker turning past a fixed point (as ``test_a_target_the_walker_turns_past_keeps_its_side_then_swings_across``),
    the trunk asked to share: the trunk holds on the side the target was while it is behind,
    swings across with the head once it is back within reach, and neither flips in a frame."""
    clip, _ = _clip("pymo")
    window = (300, 1000)
    edited, report = edit(clip, [LookAt(tuple(_point(clip, 300, 70.0)), *window, ease_in=EASE, ease_out=EASE, chest=0.4)])
    turn = _shoulders_turn(clip, edited)
    head = mm.head_yaw_from_chest(edited, reference=clip)
    assert np.abs(np.diff(turn)).max() < 3.0 and np.abs(turn).max() < 46.0  # (the shoulders' line: the trunk's 45, near enough)
    assert (turn[window[0] + 60:window[0] + 200] > 20.0).all() and (turn[window[1] - 150:window[1] - 40] < -10.0).all()
    assert np.nanmax(head["step"]) <= 20.0 and report["tasks"][0]["n_snap_frames"] == 0


def test_a_hand_reaching_while_the_trunk_turns_to_look_still_meets_its_target(tmp_path):
    """The trunk turns for the look before the reaches are solved: a left hand held at a point
    before the chest meets it all the same (measured on the written file)."""
    import mocap

    clip, start = _clip("cmu")
    window = (start, start + 120)
    pos, _ = mm.fk(clip)
    t = mm.humanoid_table(clip.skeleton.names)
    wrist = t["left"]["wrist"]
    goal = pos[start + 60, wrist] + 0.3 * (pos[start + 60, t["head"]] - pos[start + 60, wrist])
    tasks = [LookAt(tuple(_point(clip, start, 110.0)), *window, ease_in=EASE, ease_out=EASE, chest=0.5),
             Reach("left_hand", tuple(goal), *window, ease_in=EASE, ease_out=EASE)]
    edited, report = edit(clip, tasks)
    mocap.save(edited, tmp_path / "both.bvh")
    hand = mm.fk(load_quiet(tmp_path / "both.bvh"))[0][_held(clip, window), wrist]
    leg = mm.leg_length(pos, t["left"]["hip"], t["left"]["knee"], t["left"]["ankle"])
    assert report["tasks"][0]["max_trunk_turn_deg"] > 20.0 and report["tasks"][1]["reached"] == 1.0
    assert np.linalg.norm(hand - goal, axis=1).max() < 1e-3 * leg


@pytest.mark.parametrize("name, start", [("xia", 103), ("bandai", 82), ("cmu-max", None)])  # (review 14's windows)
def test_a_look_up_at_a_point_the_walker_passes_under_neither_snaps_nor_spins(name, start, tmp_path):
    """Review 14's look up: a point 60 degrees above the body's forward, 2 legs from the head,
    that the walk carries the head under within the 1 s window (default eases). Seen from the
    chest it passes near straight above, where its bearing swings round (on xia the head snapped
    at 801 deg/s as it left the neck's clamp, on bandai 33 degrees in a frame): the head pitches
    up and keeps the capture's heading there, within the issue's bars (``acceptance``)."""
    import mocap
    import natural_scenarios as ns

    clip, own = _clip(name)
    src = mm.Clip(clip)
    start = own if start is None else start
    window = (start, min(start + int(round(1.0 / clip.frame_time)), clip.n_frames))
    forward = ns.body_axes(src)[0][start]
    target = src.positions[start, src.table["head"]] + 2.0 * src.leg * (0.5 * forward + np.sqrt(0.75) * ns._up(src))
    edited, report = edit(clip, [LookAt(tuple(target), *window)])
    mocap.save(edited, tmp_path / "look.bvh")
    bars = mm.acceptance(src, mm.Clip(load_quiet(tmp_path / "look.bvh"), ref=src), reach=ns._default_reach(src, window))
    assert all(bars[b]["ok"] for b in ("speed", "head_yaw", "head_turn")), {b: bars[b]["text"] for b in ("speed", "head_turn")}
    new = mm.head_yaw_from_chest(load_quiet(tmp_path / "look.bvh"), reference=clip)
    held = _held(clip, window)
    assert (new["pitch"][held] - mm.head_yaw_from_chest(clip)["pitch"][held] > 30.0).all()
    assert report["tasks"][0]["n_snap_frames"] == 0


@pytest.mark.parametrize("name", ["cmu", "bandai", "z-up"])
def test_a_look_asked_without_eases_is_paced_within_the_bars(name, tmp_path):
    """Eases 0 (the head asked to face a point 70 degrees left from the window's first frame):
    it turns there as fast as a joint may, 320 deg/s (18 degrees a frame at most), and back by
    the window's end, within the bars that give no allowance for a timed move; the report says
    how far it held the head back."""
    clip, start = _clip(name)
    window = (start, min(start + int(round(1.0 / clip.frame_time)), clip.n_frames))
    written, report, src, new = _look(clip, _point(clip, start, 70.0), window, tmp_path, ease=0.0)
    _within_the_bars(clip, written, window, src, new, ease=0.0)
    assert report["tasks"][0]["max_paced_deg"] > 30.0 and report["tasks"][0]["n_snap_frames"] == 0
    held = slice(window[0] + int(round(0.4 / clip.frame_time)), window[1] - int(round(0.4 / clip.frame_time)))
    assert (new["yaw"][held] - src["yaw"][held] > 40.0).all()  # (and it gets there)


@pytest.mark.parametrize("jitted", [True, False], ids=["jit", "python"])
def test_pace_keeps_a_turn_within_its_steps_and_back_by_its_end(jitted):
    """A random turn from a base that moves: base and turn together change by at most the step
    each frame (or the base's own change, where that is more), out from 0 and back to it."""
    pace = kernels.pace if jitted else kernels.pace.py_func
    rng = np.random.default_rng(7)
    track = np.concatenate([np.full((20, 2), 1.0), np.cumsum(rng.normal(0.0, 0.2, (60, 2)), 0), np.full((5, 2), 2.0)])
    moves = np.zeros((86, 2))
    moves[1:-1] = rng.normal(0.0, 0.02, (84, 2))
    moves[40:45] = 0.1  # (the base outrunning the step)
    steps = np.maximum(0.05, np.linalg.norm(moves, axis=1))
    out = np.empty_like(track)
    pace(out, track, moves, steps)
    base = np.cumsum(np.concatenate([np.zeros((1, 2)), moves]), 0)  # (87, 2): the frame before, the 85, the frame after
    whole = base + np.concatenate([np.zeros((1, 2)), out, np.zeros((1, 2))])  # the base and the turn together
    assert (np.linalg.norm(np.diff(whole, axis=0), axis=1) <= steps + 1e-12).all()
    slow = np.full((50, 1), 0.3) * np.sin(np.linspace(0.0, np.pi, 50))[:, None]
    pace(out := np.empty_like(slow), slow, np.zeros((51, 1)), np.full(51, 0.05))
    assert np.array_equal(out, slow)  # a turn within the steps is kept as it is
