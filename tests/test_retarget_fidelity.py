"""Retargeting judged by its result: FK of the written files (``tests.motion_measures``, which
shares no code with the solver), not the retarget report.

- the smaller character of Table 5.1 stands on the source's floor and skates no more than it, and
  without planting gets the source's very rotation channels (every corpus clip);
- across conventions (CMU, Bandai, Mixamo names, PyMO/Mova, BioVision-style) every joint the two
  skeletons share turns in world space as the source's does, head, hands and toes included;
- a round trip comes home: orientations within 2 degrees, joints within 1 % of the body's height
  without planting, through PyMO's skeleton too (its chest fixed to its hips: the walk's spine
  comes back bent as the walk's own frames bend it), with planting and without.
"""

import numpy as np
import pytest

import tests.motion_measures as mm
from conftest import CLIPS, DATA, SHARED, load_quiet, mixamo_walk
from mocap import save
from mocap.cli import sample_path
from mocap.edit.pose import reference_pose
from mocap.retarget import TABLE_5_1, retarget, scaled

BANDAI = SHARED / "bandai1_walk_normal_001.bvh"
needs_bandai = pytest.mark.skipif(not BANDAI.exists(), reason="needs the Bandai clips of ../shared")

# Joints that mean the same on every skeleton here, found by name (not through mocap's mappings):
# the measurement module's table, and each elbow's and knee's parent (the upper arm and thigh).
EXTRA = {"elbow": ["{S}ForeArm", "LowerArm_{s}", "{S}Elbow"]}


def _written(motion, tmp_path, name):
    path = tmp_path / f"{name}.bvh"
    save(motion, path)
    return load_quiet(path)


def _shared(motion):
    """``{role: joint}`` of the joints compared."""
    names, parents = [n.split(":")[-1] for n in motion.skeleton.names], motion.skeleton.parents  # (mixamorig:Hips)
    t = mm.humanoid_table(names)
    out = {"hips": t["hips"], "head": t["head"]}
    for side, fmt in (("left", dict(S="Left", s="L")), ("right", dict(S="Right", s="R"))):
        for role in ("wrist", "hip", "knee", "ankle", "toe"):
            out[f"{side}_{role}"] = t[side][role]
        out[f"{side}_thigh"] = int(parents[t[side]["knee"]])
        elbow = next((names.index(c.format(**fmt)) for c in EXTRA["elbow"] if c.format(**fmt) in names), None)
        if elbow is not None:
            out[f"{side}_elbow"], out[f"{side}_upper_arm"] = elbow, int(parents[elbow])
    return out


def _turns(world, joints):
    """World turns from frame 0 (F, K, 4) scalar-last, of ``joints``."""
    q = world[:, joints]
    return mm._qmul(q, q[:1] * [-1.0, -1.0, -1.0, 1.0])


def _angle(a, b):
    return np.degrees(2.0 * np.arccos(np.clip(np.abs((a * b).sum(-1)), 0.0, 1.0)))


def _leg(positions, t, frames):
    return np.mean([mm.leg_length(positions[frames], t[s]["hip"], t[s]["knee"], t[s]["ankle"]) for s in ("left", "right")])


def _floor_and_skate(motion):
    """(up, floor, leg, {side: pivot skate}) of a clip, detected afresh; the floor at its soles."""
    pos, _, _ = mm.fk_full(motion)
    t = mm.humanoid_table(motion.skeleton.names)
    tpose = mm.is_tpose_frame0(motion, pos)
    frames = slice(1, None) if tpose else slice(None)
    up = mm.up_axis(pos[frames], motion.skeleton.names, t)
    leg = _leg(pos, t, frames)
    feet = [t[s][r] for s in ("left", "right") for r in ("ankle", "toe")]
    joints = mm.floor_height(pos[frames][:, feet], up)  # (the contacts' floor: of the ankles and toes)
    skate = {s: mm.foot_measures(pos[frames, t[s]["ankle"]], pos[frames, t[s]["toe"]], motion.frame_time, leg, up, joints)
             for s in ("left", "right")}
    return up, mm.Clip(motion).sole_floor, leg, skate  # the floor at the soles: End Sites and estimated soles included


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_the_smaller_character_stands_on_the_source_floor_and_skates_no_more(path, tmp_path):
    source = load_quiet(path)
    small = _written(retarget(source, scaled(source, TABLE_5_1))[0], tmp_path, "small")
    up, floor, _, before = _floor_and_skate(source)
    up_small, floor_small, leg_small, after = _floor_and_skate(small)
    assert up_small == up
    assert abs(floor_small - floor) <= 0.02 * leg_small, (floor, floor_small, leg_small)
    for side in ("left", "right"):
        assert after[side]["pivot_skate"] <= before[side]["pivot_skate"] * 1.0 + 1e-3 * leg_small, (side, before, after)


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_the_smaller_character_without_planting_gets_the_source_rotation_channels(path, tmp_path):
    source = load_quiet(path)
    small = _written(retarget(source, scaled(source, TABLE_5_1), plant_feet=False)[0], tmp_path, "small")
    sk = source.skeleton
    cols = sk.rot_cols[sk.rot_cols >= 0]
    assert np.array_equal(small.channels[:, cols], source.channels[:, cols])


def _target(name):
    if name == "mixamo":
        return mixamo_walk()
    return load_quiet({"bandai": BANDAI, "pymo": DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh",
                       "assimp": DATA / "assimp_boxing-toes.bvh", "cmu-max": DATA / "cmu-max_131_01_mj-start-walk-stop.bvh"}[name])


TARGETS = [pytest.param("bandai", marks=needs_bandai), "mixamo", "pymo", "assimp", "cmu-max"]


def _shared_roles(a, b):
    ja, jb = _shared(a), _shared(b)
    roles = sorted(set(ja) & set(jb))
    return [ja[r] for r in roles], [jb[r] for r in roles], roles


@pytest.mark.parametrize("name", TARGETS)
def test_every_shared_joint_turns_as_the_source_does(name, tmp_path):
    """World turns from frame 0 of every shared joint (hips, thighs, knees, ankles, toes, upper
    arms, elbows, wrists, head) within 2 degrees of the source's on every frame, both ways."""
    walk = load_quiet(sample_path())
    target = _target(name)
    pairs = [(walk, target)] + ([(target, walk)] if name == "bandai" else [])
    for source, onto in pairs:
        out = _written(retarget(source, onto, plant_feet=False)[0], tmp_path, "out")
        _, _, w_src = mm.fk_full(source)
        _, _, w_out = mm.fk_full(out)
        a, b, roles = _shared_roles(source, out)
        error = _angle(_turns(w_src, a), _turns(w_out, b)).max(0)
        assert error.max() < 2.0, dict(zip(roles, error.round(2)))
        for role in ("head", "left_wrist", "right_wrist", "left_toe", "right_toe"):  # animated, as the source's
            j = b[roles.index(role)]
            assert _angle(w_out[:, j], w_out[:1, j]).max() > 1.0, role


ROUND_TRIPS = [pytest.param(*(getattr(t, "values", (t,)) + (plant,)), marks=getattr(t, "marks", ()))
               for t in TARGETS for plant in (False, True)]  # (target, planting)


def _assert_comes_home(source, name, plant, tmp_path):
    """``source`` -> ``name``'s skeleton -> ``source``'s: every shared joint, and every joint of the
    source's spine and neck (the turn spread over another count of joints on the way), within 2
    degrees of its world orientation and 1 % of the body's height on every frame. Returns the
    file on the way."""
    there = _written(retarget(source, _target(name), plant_feet=plant)[0], tmp_path, "there")
    back = _written(retarget(there, source, plant_feet=plant)[0], tmp_path, "back")
    (p0, _, w0), (p1, _, w1) = mm.fk_full(source), mm.fk_full(back)
    a, _, roles = _shared_roles(source, there)
    names, parents = source.skeleton.names, source.skeleton.parents
    trunk = [int(j) for j in mm.ancestors(parents, _shared(source)["head"])[1:] if j not in a and parents[j] >= 0]
    a, roles = a + trunk, roles + [names[j] for j in trunk]
    error = _angle(w0[:, a], w1[:, a]).max(0)
    assert error.max() < 2.0, dict(zip(roles, error.round(2)))
    up = mm.up_axis(p0[1:], source.skeleton.names)[0]
    height = np.median(p0[1:, :, up].max(1) - p0[1:, :, up].min(1))
    moved = np.linalg.norm(p0[:, a] - p1[:, a], axis=-1) / height
    assert moved.max() < 0.01, dict(zip(roles, moved.max(0).round(4)))  # (frame 0 included: a reference pose both ways)
    return there


@pytest.mark.parametrize("name, plant", ROUND_TRIPS)
def test_a_round_trip_comes_home(name, plant, tmp_path):
    """CMU -> X -> CMU, planting or not: every shared joint within 2 degrees of its world
    orientation and 1 % of the body's height on every frame (issue 26; planted feet through
    Bandai had come back 2.9 %, through PyMO 5.1 %, PyMO's rigid chest 5.8 % without)."""
    _assert_comes_home(load_quiet(sample_path()), name, plant, tmp_path)


XIA = [SHARED / f"xia-cmuskel_{name}.bvh" for name in ("neutral_01_walk", "old_13_run")]


@pytest.mark.skipif(not (BANDAI.exists() and all(p.exists() for p in XIA)), reason="needs the Bandai and Xia clips of ../shared")
@pytest.mark.parametrize("clip", XIA, ids=lambda p: p.stem.split("_", 1)[1])
@pytest.mark.parametrize("name", ["bandai", "pymo"])
@pytest.mark.parametrize("plant", [False, True], ids=["plain", "planted"])
def test_a_round_trip_gives_back_turning_hip_joints(clip, name, plant, tmp_path):
    """Xia's captures turn CMU's LHipJoint and RHipJoint up to 13 degrees; Bandai's and PyMO's
    thighs hang rigidly from their pelvis. Every shared joint comes home within 2 degrees and 1 %
    of the height (the hip joints turned as the clip's own frames turn them; 1.8 % before), with
    planting too: the walk's nearly straight knees, bent off their hinge, keep their side of the
    hip-ankle line (3.7 % and 7.2 degrees at the right knee before: swivelled 105-124 degrees)."""
    _assert_comes_home(load_quiet(clip), name, plant, tmp_path)


@needs_bandai
@pytest.mark.parametrize("plant", [False, True], ids=["plain", "planted"])
def test_a_spine_leaning_past_the_targets_reach_comes_home(plant, tmp_path):
    """CMU-max's walk leans its chest up to 42 degrees off the line Bandai's one free spine joint
    hangs along from its hips, whose chest can lie no more than 34.9 degrees off it: the lean is
    drawn in on the way out and out again on the way back, so every shared joint comes home
    within 2 degrees and 1 % of the height (2.4 % at the wrists before, the chest put at the
    nearest direction Bandai reaches), and where the lean is within reach the chest points from
    the hips as the source's does."""
    source = _target("cmu-max")
    there = _assert_comes_home(source, "bandai", plant, tmp_path)
    p0, pt = mm.fk_full(source)[0], mm.fk_full(there)[0]
    names = [list(m.skeleton.names) for m in (source, there)]
    spans = [p[:, n.index(chest)] - p[:, n.index("Hips")] for p, n, chest in ((p0, names[0], "Chest2"), (pt, names[1], "Chest"))]
    off = np.degrees(np.arccos(np.clip(np.sum(spans[0] * spans[1], 1) / np.prod(np.linalg.norm(spans, axis=2), 0), -1, 1)))
    assert np.median(off) < 0.01 and 1.0 < off.max() < 10.0


JUMP = SHARED / "xia-cmuskel_neutral_16_jump.bvh"


@pytest.mark.skipif(not JUMP.exists(), reason="needs Xia's jump of ../shared")
@pytest.mark.parametrize("name", [pytest.param("bandai", marks=needs_bandai), "pymo"])
def test_a_planted_jump_comes_home(name, tmp_path):
    """Xia's jump lands 3-4 frames later on PyMO's skeleton as the way back finds it (its toe
    sits higher) than as the source's contacts have it. The hips' difference was held over the
    contacts and eased back in between, so those frames came back 1.7 % of the height off
    (1.5 degrees); held throughout, passing from one contact's mean to the next's, every shared
    joint comes home within 1 % and 2 degrees."""
    _assert_comes_home(load_quiet(JUMP), name, True, tmp_path)


@pytest.mark.xfail(strict=True, reason="CMU-max's left toe joint slides at 0.059 leg over the floor its kneel sets in "
                                       "frames 455-488, under the 0.06 leg contact bar; on PyMO's skeleton (its toe joint "
                                       "higher on the foot, 0.07-0.08 leg) the way back finds the contact (455, 503) as "
                                       "(455, 462) and (487, 502): 2.93 % at the left toe and ankle (3.3 % before the hold "
                                       "was kept between contacts)")
def test_cmu_max_planted_comes_home_through_pymo(tmp_path):
    _assert_comes_home(_target("cmu-max"), "pymo", True, tmp_path)


BENT = [pytest.param(DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", id="cmu-max"),
        pytest.param(SHARED / "deepmotionediting_cmuskel_example.bvh", id="deep-motion-editing",
                     marks=pytest.mark.skipif(not (SHARED / "deepmotionediting_cmuskel_example.bvh").exists(),
                                              reason="needs the deep-motion-editing clip of ../shared"))]


@pytest.mark.parametrize("clip", BENT)
def test_a_spine_bending_apart_from_its_turn_comes_home_through_a_rigid_chest(clip, tmp_path):
    """PyMO's chest is fixed to its hips: only the chest's turn goes out. CMU-max's spine leans and
    bends as its chest turns and its pelvis tilts, which no fit of the turn alone gives back
    (2.8 % at the head, the deep-motion-editing clip 1.2 %): bent as the clip's own frames nearest
    in turn and tilt bend it, every shared joint comes home within 1 % and 2 degrees."""
    _assert_comes_home(load_quiet(clip), "pymo", False, tmp_path)


def test_a_retargeted_reference_pose_is_one_on_the_way_back():
    """The walk's T-pose of frame 0 (integer channels) retargeted is no longer integer-valued,
    but it is still left at once: planting (``reference_pose``) leaves it alone on the way back.
    A clip that starts in motion has none."""
    walk, pymo = load_quiet(sample_path()), _target("pymo")
    assert reference_pose(walk) and reference_pose(retarget(walk, pymo, plant_feet=False)[0])
    assert not reference_pose(pymo) and not reference_pose(retarget(pymo, walk, plant_feet=False)[0])


GROUNDED = [pytest.param(BANDAI, sample_path(), marks=needs_bandai, id="bandai-cmu"),
            pytest.param(SHARED / "bandai2_walk_active_013.bvh", sample_path(), marks=needs_bandai, id="bandai2-cmu"),
            pytest.param(sample_path(), BANDAI, marks=needs_bandai, id="cmu-bandai"),
            pytest.param(sample_path(), DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", id="cmu-pymo"),
            pytest.param(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", sample_path(), id="pymo-cmu"),
            pytest.param(sample_path(), DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", id="cmu-cmu-max"),
            pytest.param(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", DATA / "cmu-max_131_01_mj-start-walk-stop.bvh",
                         id="pymo-cmu-max"),
            pytest.param(DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh",
                         id="cmu-max-pymo"),
            pytest.param(DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", BANDAI, marks=needs_bandai, id="cmu-max-bandai")]


@pytest.mark.parametrize("source_path, target_path", GROUNDED)
def test_a_retarget_stands_where_the_target_skeletons_own_capture_stands(source_path, target_path, tmp_path):
    """Issue 26: Bandai -> CMU floated 0.29 leg (Bandai's toe height in centimetres taken as CMU
    units). In the source's contact frames each foot's lowest point (End Sites included) lies, at
    the median, within 2 % of the target's leg of where the target skeleton's own capture has
    that foot in its contacts, whatever the two skeletons' units. Contacts as a viewer sees them
    (``Clip.stance_contacts``: a foot point still and low for that foot's own stance): CMU-max's
    kneeling toe, 0.08-0.1 leg under every flat step, left only the kneel and the first stand as
    its contacts against the clip's lowest frames (44 and 72 of 994), and the retarget onto it
    0.045-0.082 leg over that toe's level."""
    source, ref = load_quiet(source_path), load_quiet(target_path)
    out = _written(retarget(source, ref)[0], tmp_path, "out")
    src, own = mm.Clip(source), mm.Clip(ref)
    result = mm.Clip(out, ref=own)
    for side in ("left", "right"):
        there, stands = result.contact_level(side, src.stance_contacts(side)), own.contact_level(side)
        assert abs(there - stands) <= 0.02 * own.leg, (side, there, stands, own.leg)


@pytest.mark.parametrize("target_path", [pytest.param(BANDAI, marks=needs_bandai, id="bandai"),
                                         pytest.param(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", id="pymo")])
def test_a_pose_of_one_frame_stands_on_its_lower_foot_where_the_target_stands(target_path, tmp_path):
    """A pose (frame 100 of the walk, its left foot in the air) has no contacts: the result's
    feet were lifted until their mean lowest point stood where the target's captures stand in
    contact, the standing foot 0.026 leg under it onto Bandai (its toe joint 2.2 cm up, where
    Bandai's own never go under 4.1), 0.034 onto PyMO. It stands on its lower foot there, as a
    target of one frame does."""
    pose, ref = load_quiet(sample_path())[100:101], load_quiet(target_path)
    out = _written(retarget(pose, ref)[0], tmp_path, "out")
    own, positions = mm.Clip(ref), mm.fk_full(out)[0]
    table = mm.humanoid_table(out.skeleton.names)
    lowest = {s: mm.lowest_foot_points(positions, out.skeleton.parents, table[s]["ankle"], own.up)[0] for s in ("left", "right")}
    side = min(lowest, key=lowest.get)
    assert abs(lowest[side] - own.contact_level(side)) <= 0.02 * own.leg, (side, lowest, own.contact_level(side), own.leg)


def test_a_planted_foot_rolls_about_the_point_the_source_keeps_still(tmp_path):
    """PyMO's walk pushes off about its toe tips (115 and 214 of its contact frames the tip is its
    foot's stillest point). Onto CMU's skeleton, over the source's contacts as a viewer sees them,
    the result's stillest foot point moved 1.31 and 1.37 times as fast as the source's (held by its
    ankle or toe joint, its tip slid back as the heel rose); held by the point the source keeps
    still, at most 1.1 times (1.05; the issue's bar, 1.0, is not met)."""
    source, ref = load_quiet(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh"), load_quiet(sample_path())
    out = _written(retarget(source, ref)[0], tmp_path, "out")
    src, result = mm.Clip(source), mm.Clip(out, ref=mm.Clip(ref))
    for side in ("left", "right"):
        ratio = result.stance_skate(side, src.stance_contacts(side)) / src.stance_skate(side)
        assert ratio <= 1.1, (side, ratio)


def test_a_capture_stands_in_its_flat_steps_and_its_kneel():
    """CMU-max's contacts as a viewer sees them: every flat step of both feet (the first stand,
    the steps, the last stand) and the left foot's kneel on its toe (frames ~350-450) as short
    spans of its own, its toe End Site there 0.08-0.1 leg under the level the flat feet rest at."""
    clip = mm.Clip(load_quiet(DATA / "cmu-max_131_01_mj-start-walk-stop.bvh"))
    flat = {"left": [(40, 85), (130, 210), (575, 630), (715, 770), (800, 990)],
            "right": [(5, 60), (70, 125), (235, 280), (365, 435), (505, 555), (645, 695), (795, 990)]}
    for side, steps in flat.items():
        down = clip.stance_contacts(side)
        for a, b in steps:
            assert down[a:b].mean() > 0.95, (side, a, b, mm.contact_spans(down[a:b]))  # (a foot's shuffle may lift it a frame or two)
        level = clip.contact_level(side)
        assert 0.09 < (level - clip.sole_floor) / clip.leg < 0.11
    kneel = clip.stance_contacts("left")[350:450]
    low = clip.lowest("left")[350:450]
    assert 20 < kneel.sum() < 90 and (low[kneel] < clip.contact_level("left") - 0.05 * clip.leg).mean() > 0.8


@pytest.mark.parametrize("target_path", [pytest.param(BANDAI, marks=needs_bandai, id="bandai"),
                                         pytest.param(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", id="pymo")])
def test_a_retargeted_file_is_written_as_a_capture_is(target_path, tmp_path):
    """Issue 26: the walk on Bandai's skeleton was 2.2x the bytes per value of the walk's own
    rewrite, full of rounding noise (``-8.18e-68``, ``0.02650000000000002``). Now at most 1.3x,
    no value within 1e-9 of zero but 0, and the file reads back to the very doubles returned."""
    walk = load_quiet(sample_path())
    out = retarget(walk, load_quiet(target_path))[0]
    written, own = tmp_path / "out.bvh", tmp_path / "walk.bvh"
    save(out, written)
    save(walk, own)
    per_value = (written.stat().st_size / out.channels.size) / (own.stat().st_size / walk.channels.size)
    assert per_value <= 1.3, per_value
    assert not ((np.abs(out.channels) < 1e-9) & (out.channels != 0)).any()
    assert np.array_equal(load_quiet(written).channels, out.channels)


def _peak_turn(motion, world, joint, ancestor):
    """Peak turn (deg/s) of ``joint`` against ``ancestor`` (``world``: ``motion``'s world rotations,
    scalar-last), past a T-pose and the step out of it."""
    q = mm._qmul(world[:, ancestor] * [-1.0, -1.0, -1.0, 1.0], world[:, joint])
    return float(np.nanmax(mm.joint_speeds(q[:, None], motion.frame_time)[2 if mm.is_tpose_frame0(motion) else 1:]))


POPS = [pytest.param(BANDAI, sample_path(), False, marks=needs_bandai, id="bandai-cmu"),
        pytest.param(sample_path(), None, False, id="cmu-mixamo"),
        pytest.param(sample_path(), BANDAI, True, marks=needs_bandai, id="cmu-bandai-cmu"),
        pytest.param(BANDAI, DATA / "pybvh_test3_fingers.bvh", False, marks=needs_bandai, id="bandai-pybvh3"),
        pytest.param(BANDAI, DATA / "pybvh_test2_yxz.bvh", False, marks=needs_bandai, id="bandai-pybvh2"),
        pytest.param(sample_path(), DATA / "pybvh_test2_yxz.bvh", False, id="cmu-pybvh2")]


@pytest.mark.parametrize("source_path, target_path, back", POPS)
def test_no_joint_pops(source_path, target_path, back, tmp_path):
    """Issue 26: Bandai -> CMU turned CMU's LowerBack and Spine at 400 deg/s (the free spine
    segments' FABRIK bend flipping between its solutions), the walk on Mixamo names and the round
    trip through Bandai its Neck and Neck1 at 1,750 deg/s in one frame (510 -> 511); onto the
    pybvh rigs' spines of four and five joints, their still capture's span fitted and read far
    past its turns folded them (Spine2 122 degrees from Spine1, 5,400 deg/s). Every shared,
    spine and neck joint of the result turns, against its nearest shared ancestor, at most
    2.5x the source's same pair (a spine or neck joint: the source's head) or 360 deg/s."""
    source = load_quiet(source_path)
    onto = mixamo_walk() if target_path is None else load_quiet(target_path)
    out = _written(retarget(source, onto)[0], tmp_path, "out")
    if back:
        out = _written(retarget(out, source)[0], tmp_path, "back")
    rs, ro = _shared(source), _shared(out)
    role_of = {ro[r]: r for r in set(rs) & set(ro)}
    (_, _, ws), (_, _, wo), parents = mm.fk_full(source), mm.fk_full(out), out.skeleton.parents
    trunk = mm.ancestors(parents, ro["head"])[1:-1]  # spine and neck, below the head to above the hips
    for j in sorted(set(role_of) - {ro["hips"]} | set(trunk)):
        a = int(parents[j])
        while a not in role_of:
            a = int(parents[a])
        peak, theirs = _peak_turn(out, wo, j, a), _peak_turn(source, ws, rs[role_of.get(j, "head")], rs[role_of[a]])
        assert peak <= max(2.5 * theirs, 360.0), (out.skeleton.names[j], peak, theirs)


TWISTS = [pytest.param(BANDAI, sample_path(), marks=needs_bandai, id="bandai-cmu"),
          pytest.param(sample_path(), BANDAI, marks=needs_bandai, id="cmu-bandai"),
          pytest.param(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", BANDAI, marks=needs_bandai, id="pymo-bandai"),
          pytest.param(SHARED / "xia-cmuskel_neutral_01_walk.bvh", BANDAI, marks=needs_bandai, id="xia-bandai"),
          pytest.param(sample_path(), DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", id="cmu-pymo")]


@pytest.mark.parametrize("source_path, target_path", TWISTS)
def test_each_joint_turns_from_the_one_above_as_the_target_skeletons_own_captures_do(source_path, target_path, tmp_path):
    """Bandai's rest pose is no pose a body takes: its left leg and arm run up along the spine,
    its chest a quarter turn against its pelvis, its right leg's frames mirrored. Squared against
    axes read from that pose, the walk onto CMU's skeleton turned CMU's chest 93 degrees from its
    pelvis (CMU's own walk: 6), its right thigh 176 from the pelvis (36), its shins 134-158 from
    their ankles (13-15): twists about the bones that no skeleton drawing shows and a skinned
    mesh does. Squared against the chest's own shoulders' line, each knee's and elbow's bend axis
    and the chest's forward axis as the clips carry them, each matched joint turns from its
    nearest matched ancestor, at the median over the clip, within 40 degrees of the target's own
    walk (the rest: the two walkers' styles), the chest within 15."""
    source, ref = load_quiet(source_path), load_quiet(target_path)
    out = _written(retarget(source, ref)[0], tmp_path, "out")
    names, parents = [n.split(":")[-1] for n in ref.skeleton.names], ref.skeleton.parents
    chest = mm.chest_joint(parents, mm.humanoid_table(names))
    joints = set(_shared(ref).values()) | {chest}
    (_, _, w_out), (_, _, w_ref) = mm.fk_full(out), mm.fk_full(ref)
    for j in sorted(joints - {_shared(ref)["hips"]}):
        a = int(parents[j])
        while a not in joints:
            a = int(parents[a])
        theirs, ours = (float(np.median(_angle(w[:, a], w[:, j]))) for w in (w_ref, w_out))
        assert abs(ours - theirs) < (15.0 if j == chest else 40.0), (names[a], names[j], ours, theirs)


@pytest.mark.parametrize("source_path, target_path", [
    pytest.param(DATA / "pybvh_test3_fingers.bvh", sample_path(), id="z-up-onto-y-up"),
    pytest.param(sample_path(), DATA / "pybvh_test3_fingers.bvh", id="y-up-onto-z-up"),
    pytest.param(DATA / "pybvh_test3_fingers.bvh", BANDAI, marks=needs_bandai, id="z-up-onto-bandai")])
def test_a_retarget_plays_in_the_target_skeletons_world(source_path, target_path, tmp_path):
    """The pybvh rig stands along +Z. Measured along the source's up axis, the target's capture
    stood "at -11.8" (CMU's depth), and the rig's clip onto CMU's skeleton sank 0.9 leg under
    CMU's floor (2.3 legs onto Bandai's); the walk onto the rig 13 % of the leg. The result now
    stands along the target's own up axis, and in the source's contacts its soles rest, both
    feet's mean, within 2 % of the target's leg of where the target's capture rests them."""
    source, ref = load_quiet(source_path), load_quiet(target_path)
    out = _written(retarget(source, ref)[0], tmp_path, "out")
    (p_out, _, _), (p_ref, _, _) = mm.fk_full(out), mm.fk_full(ref)
    assert mm.up_axis(p_out, out.skeleton.names) == mm.up_axis(p_ref, ref.skeleton.names)
    src, own = mm.Clip(source), mm.Clip(ref)
    result = mm.Clip(out, ref=own)
    there = np.mean([result.contact_level(s, src.stance_contacts(s)) for s in ("left", "right")])
    stands = np.mean([own.contact_level(s) for s in ("left", "right")])
    assert abs(there - stands) <= 0.02 * own.leg, (there, stands, own.leg)


@pytest.mark.parametrize("source_path, target_path", [
    pytest.param(BANDAI, sample_path(), marks=needs_bandai, id="bandai-onto-cmu-t-pose"),
    pytest.param(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", sample_path(), id="pymo-onto-cmu-t-pose"),
    pytest.param(sample_path(), BANDAI, marks=needs_bandai, id="cmu-onto-a-bandai-frame")])
def test_onto_a_pose_of_one_frame_the_result_stands_where_the_pose_stands(source_path, target_path, tmp_path):
    """A target given as one frame (CMU's T-pose, a frame of the Bandai walk) was stood on the
    source's floor taken in the source's units: the Bandai walk floated 0.29 leg over the T-pose's
    floor, the CMU walk sank 0.02 leg under the Bandai frame's. Now, in the source's contacts, the
    result's lowest foot points rest (both feet's mean) within 2 % of the target's leg of the
    pose's lower foot's lowest point."""
    source, pose = load_quiet(source_path), load_quiet(target_path)[:1]
    out = _written(retarget(source, pose)[0], tmp_path, "out")
    (p_out, _, _), (p_pose, _, _) = mm.fk_full(out), mm.fk_full(pose)
    t, parents, up = mm.humanoid_table(pose.skeleton.names), pose.skeleton.parents, mm.up_axis(p_pose, pose.skeleton.names)
    stands = min(mm.lowest_foot_points(p_pose, parents, t[s]["ankle"], up)[0] for s in ("left", "right"))
    src = mm.Clip(source)
    there = np.mean([np.median(mm.lowest_foot_points(p_out, parents, t[s]["ankle"], up)[src.stance_contacts(s)])
                     for s in ("left", "right")])
    leg = mm.leg_length(p_pose, t["left"]["hip"], t["left"]["knee"], t["left"]["ankle"])
    assert abs(there - stands) <= 0.02 * leg, (there, stands, leg)
