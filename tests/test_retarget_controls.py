"""The retargeter's controls (``mocap.retarget_settings``), each measured on the written file by
FK of our own (``tests.motion_measures``): pelvis scale, chain rotation modes, IK goal blends,
planting per foot; a settings file gives the very bytes the same options give."""

import numpy as np
import pytest

import tests.motion_measures as mm
from conftest import DATA, load_quiet
from mocap import save
from mocap.cli import main, sample_path
from mocap.retarget import retarget, scaled

PYMO = DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh"
ASSIMP = DATA / "assimp_boxing-toes.bvh"  # Hips, Ab, Chest, Neck, Head: joints between the walk's matched ones


def _written(motion, tmp_path, name="out"):
    path = tmp_path / f"{name}.bvh"
    save(motion, path)
    return load_quiet(path)


def _body(motion):
    """(positions (F, J, 3), world quats, table, (up axis, sign), leg) of a clip by our own FK."""
    pos, _, world = mm.fk_full(motion)
    t = mm.humanoid_table(motion.skeleton.names)
    up = mm.up_axis(pos[1:], motion.skeleton.names, t)
    leg = np.mean([mm.leg_length(pos, t[s]["hip"], t[s]["knee"], t[s]["ankle"]) for s in ("left", "right")])
    return pos, world, t, up, leg


@pytest.fixture(scope="module")
def walk():
    return load_quiet(sample_path())


@pytest.fixture(scope="module")
def plain(walk, tmp_path_factory):
    """The walk on PyMO's skeleton with default controls, feet not planted."""
    return _written(retarget(walk, load_quiet(PYMO), plant_feet=False)[0], tmp_path_factory.mktemp("plain"))


def test_pelvis_scale_scales_its_travel_and_its_rise_and_fall(walk, plain, tmp_path):
    target = load_quiet(PYMO)
    p0, _, t, (up, _), leg = _body(plain)
    hips0 = p0[:, t["hips"]]
    across = [a for a in range(3) if a != up]
    for scale in ({"horizontal": 0.5}, {"vertical": 0.0}, {"horizontal": 2.0, "vertical": 2.0}):
        out = _written(retarget(walk, target, plant_feet=False, pelvis_scale=scale)[0], tmp_path)
        hips = mm.fk_full(out)[0][:, t["hips"]]
        h, v = scale.get("horizontal", 1.0), scale.get("vertical", 1.0)
        travel0, travel = hips0[:, across] - hips0[:1, across], hips[:, across] - hips[:1, across]
        np.testing.assert_allclose(travel, h * travel0, atol=1e-4 * leg)
        rise0, rise = hips0[:, up] - np.median(hips0[:, up]), hips[:, up] - np.median(hips[:, up])
        np.testing.assert_allclose(rise, v * rise0, atol=1e-4 * leg)


def _local_turn(world, parents, j):
    """Degrees (F,) joint ``j`` turns from its parent's frame."""
    local = mm._qmul(world[:, parents[j]] * [-1.0, -1.0, -1.0, 1.0], world[:, j])
    return np.degrees(2.0 * np.arccos(np.clip(np.abs(local[:, 3]), 0.0, 1.0)))


def test_chain_modes_transfer_the_spine_as_documented(walk, tmp_path):
    """one_to_one: a target joint without a counterpart (assimp's Ab, Neck) keeps its rest pose
    under its parent; interpolated: it takes a share of the turn; direction (the default): the
    chest lies from the hips in the source's direction. The chest turns as the source's in all."""
    target = load_quiet(ASSIMP)
    names = list(target.skeleton.names)
    parents = np.asarray(target.skeleton.parents)
    ps, ws, ts, _, _ = _body(walk)
    out = {mode: _written(retarget(walk, target, plant_feet=False, chain_modes={"spine": mode, "neck": mode})[0],
                          tmp_path, mode) for mode in ("one_to_one", "interpolated", "direction")}
    chest_s, chest_t = mm.chest_joint(walk.skeleton.parents, ts), names.index("Chest")

    def away(a, b):
        return np.degrees(np.arccos(np.clip(np.sum(mm._unit(a) * mm._unit(b), -1), -1.0, 1.0)))

    for mode, motion in out.items():
        pos, world, t, _, _ = _body(motion)
        turns = {j: _local_turn(world, parents, names.index(j)) for j in ("Ab", "Neck")}
        if mode == "one_to_one":
            assert all(turn.max() < 1e-3 for turn in turns.values()), mode
        else:
            assert all(turn.max() > 1.0 for turn in turns.values()), mode
        spine = away(pos[:, chest_t] - pos[:, t["hips"]], ps[:, chest_s] - ps[:, ts["hips"]])
        if mode == "direction":
            assert spine.max() < 0.01, spine.max()
        else:
            assert spine.max() > 0.5, (mode, spine.max())
        turn = mm._qmul(world[:, chest_t], world[:1, chest_t] * [-1.0, -1.0, -1.0, 1.0])
        turn_s = mm._qmul(ws[:, chest_s], ws[:1, chest_s] * [-1.0, -1.0, -1.0, 1.0])
        assert np.degrees(2.0 * np.arccos(np.clip(np.abs(np.sum(turn * turn_s, -1)), 0.0, 1.0))).max() < 0.01, mode


def _twisted(path, out):
    """The clip at ``path`` written again (to ``out``) with a joint ``LeftForeArmTwist`` half way
    down the left forearm (its rotations zero, the hand's OFFSET halved): a joint without a
    counterpart inside a limb, as rigs with forearm twist joints have."""
    lines = path.read_text().splitlines()
    hand = next(i for i, line in enumerate(lines) if line.split() == ["JOINT", "LeftHand"])
    depth, end = 0, hand + 1
    while True:
        depth += lines[end].count("{") - lines[end].count("}")
        if depth == 0:
            break
        end += 1
    offset = lines[hand + 2].split()
    assert offset[0] == "OFFSET"
    half = "OFFSET " + " ".join(repr(float(v) / 2) for v in offset[1:])
    column = sum(int(line.split()[1]) for line in lines[:hand] if line.split()[:1] == ["CHANNELS"])
    block = lines[hand:hand + 2] + [half] + lines[hand + 3:end + 1]
    twist = ["JOINT LeftForeArmTwist", "{", half, "CHANNELS 3 Zrotation Yrotation Xrotation", *block, "}"]
    motion = lines.index("MOTION")
    rows = [" ".join(v[:column] + ["0", "0", "0"] + v[column:]) for v in (line.split() for line in lines[motion + 3:] if line.strip())]
    out.write_text("\n".join(lines[:hand] + twist + lines[end + 1:motion + 3] + rows) + "\n")
    return out


def _turn_deg(a, b):
    """Degrees (F,) between world rotations (F, 4) ``a`` and ``b`` (scalar-last)."""
    return np.degrees(2.0 * np.arccos(np.clip(np.abs(np.sum(a * b, -1)), 0.0, 1.0)))


@pytest.mark.parametrize("mode", ["one_to_one", "interpolated"])
def test_chain_modes_transfer_a_limb_as_documented(walk, mode, tmp_path):
    """A forearm with a twist joint half way down it (``_twisted``): one_to_one, the twist joint
    keeps its rest pose under the elbow; interpolated (the default), it takes half the turn from
    the elbow to the wrist (its share of the forearm's length). Elbow and wrist turn in world
    space as the source's do in both."""
    target = load_quiet(_twisted(sample_path(), tmp_path / "twisted.bvh"))
    out = _written(retarget(walk, target, plant_feet=False, chain_modes={"left_arm": mode})[0], tmp_path, mode)
    names = list(out.skeleton.names)
    elbow, twist, wrist = (names.index(n) for n in ("LeftForeArm", "LeftForeArmTwist", "LeftHand"))
    _, _, world = mm.fk_full(out)
    _, _, ws = mm.fk_full(walk)
    source = list(walk.skeleton.names)
    for j in (elbow, wrist):
        assert _turn_deg(world[:, j], ws[:, source.index(names[j])]).max() < 0.01, names[j]
    whole, upper, lower = (_turn_deg(world[:, a], world[:, b]) for a, b in ((elbow, wrist), (elbow, twist), (twist, wrist)))
    assert whole.max() > 10.0  # (the wrist turns against the elbow)
    if mode == "one_to_one":
        assert upper.max() < 0.01 and np.abs(lower - whole).max() < 0.01
    else:
        np.testing.assert_allclose(upper, whole / 2, atol=0.01)
        np.testing.assert_allclose(lower, whole / 2, atol=0.01)


LONGER = {"left_hand": {"upper_arm": 1.25, "forearm": 1.25}, "right_foot": {"thigh": 1.3}}  # where the source's reach lies within the target's


@pytest.mark.parametrize("effector, side, role", [("left_hand", "left", "wrist"), ("right_foot", "right", "ankle")])
def test_a_goal_blend_moves_an_effector_between_the_target_proportions_and_the_source(walk, effector, side, role, tmp_path):
    """0: where the target's proportions put it (no goal); 1: the source's place relative to its
    pelvis, scaled by the legs' ratio (the pelvis's path mapped alike); 0.5 halfway. On the
    walk's skeleton with longer arms or thighs, so that the source's places are in reach."""
    target = scaled(walk, LONGER[effector])
    ps, _, ts, _, leg_s = _body(walk)
    (p0, _, t, _, leg), (half, *_), (whole, *_) = (
        _body(_written(retarget(walk, target, plant_feet=False, goal_blend={effector: w})[0], tmp_path)) for w in (0.0, 0.5, 1.0))
    j, hips = t[side][role], t["hips"]
    source = (ps[:, ts[side][role]] - ps[:, ts["hips"]]) * leg / leg_s + p0[:, hips]
    start = 1  # (the walk's frame 0 is its reference T-pose)
    assert np.linalg.norm(p0[start:, j] - source[start:], axis=1).max() > 0.02 * leg  # (the blend has something to do)
    for got, want in ((whole, source), (half, (p0[:, j] + source) / 2)):  # (within reach but near a straight leg)
        miss = np.linalg.norm(got[start:, j] - want[start:], axis=1)
        assert np.median(miss) < 1e-4 * leg and miss.max() < 0.01 * leg, (np.median(miss) / leg, miss.max() / leg)


def test_planting_one_foot_leaves_the_other_where_the_retarget_put_it(walk, plain, tmp_path):
    """The planted foot holds still in its contacts; the other stays where retargeting put it in
    the world (its leg follows the pelvis where planting lowers it)."""
    out = _written(retarget(walk, load_quiet(PYMO), plant_feet={"right_foot": False})[0], tmp_path)
    p0, _, t, up, leg = _body(plain)
    p = mm.fk_full(out)[0]
    assert np.linalg.norm(p[:, t["right"]["ankle"]] - p0[:, t["right"]["ankle"]], axis=1).max() < 1e-3 * leg
    assert np.linalg.norm(p[:, t["left"]["ankle"]] - p0[:, t["left"]["ankle"]], axis=1).max() > 0.01 * leg
    floor = mm.floor_height(p0[1:, [t[s][r] for s in ("left", "right") for r in ("ankle", "toe")]], up)
    skate = {name: mm.foot_measures(q[1:, t["left"]["ankle"]], q[1:, t["left"]["toe"]], walk.frame_time, leg, up, floor)
             for name, q in (("plain", p0), ("planted", p))}
    ps, _, ts, up_s, leg_s = _body(walk)
    floor_s = mm.floor_height(ps[1:, [ts[s][r] for s in ("left", "right") for r in ("ankle", "toe")]], up_s)
    own = mm.foot_measures(ps[1:, ts["left"]["ankle"]], ps[1:, ts["left"]["toe"]], walk.frame_time, leg_s, up_s, floor_s)
    assert skate["planted"]["pivot_skate"] < 0.7 * skate["plain"]["pivot_skate"], skate  # (0.61; the walk's own: 0.71)
    assert skate["planted"]["pivot_skate_leg"] <= 1.05 * own["pivot_skate_leg"], (skate, own)  # as the walk slides (0.86 of it)


def test_a_settings_file_gives_the_bytes_the_same_options_give_and_batch_reuses_it(tmp_path, capsys):
    walk = str(sample_path())
    options = ["--pelvis-scale", "horizontal=0.8,vertical=0.5", "--chain-modes", "spine=one_to_one,neck=interpolated",
               "--goal-blend", "left_hand=0.5", "--plant-feet", "left_foot=off"]
    settings = tmp_path / "settings.toml"
    settings.write_text('pelvis_scale = {horizontal = 0.8, vertical = 0.5}\n[chain_modes]\nspine = "one_to_one"\n'
                        'neck = "interpolated"\n[goal_blend]\nleft_hand = 0.5\n[plant_feet]\nleft_foot = false\n')
    by_options, by_file = tmp_path / "a.bvh", tmp_path / "b.bvh"
    assert main(["retarget", walk, "--to", str(PYMO), "-o", str(by_options), *options]) == 0
    assert main(["retarget", walk, "--to", str(PYMO), "-o", str(by_file), "--settings", str(settings)]) == 0
    assert by_options.read_bytes() == by_file.read_bytes()
    default = tmp_path / "c.bvh"
    assert main(["retarget", walk, "--to", str(PYMO), "-o", str(default)]) == 0
    assert default.read_bytes() != by_file.read_bytes()
    assert main(["batch", "retarget", walk, "-o", str(tmp_path / "batch"), "--to", str(PYMO), "--settings", str(settings),
                 "--jobs", "1"]) == 0
    assert (tmp_path / "batch" / "cmu_12_01_walk.bvh").read_bytes() == by_file.read_bytes()
    capsys.readouterr()


@pytest.mark.parametrize("text, message", [
    ("speed = 2\n", "unknown setting 'speed'; settings are pelvis_scale, chain_modes, goal_blend, plant_feet"),
    ("[pelvis_scale]\nvertical = -1\n", "pelvis_scale.vertical: expected a number from 0 to 10, found -1"),
    ("[goal_blend]\nleft_hand = 1.5\n", "goal_blend.left_hand: expected a number from 0 to 1, found 1.5"),
    ("[goal_blend]\nhead = 1\n", "goal_blend: unknown entry 'head'; entries are left_hand, right_hand, left_foot, right_foot"),
    ('[chain_modes]\nleft_leg = "direction"\n', "chain_modes.left_leg: expected one of one_to_one, interpolated"),
    ('[chain_modes]\nspine = "match"\n', "chain_modes.spine: expected one of one_to_one, interpolated, direction"),
    ("[plant_feet]\nleft_foot = 1\n", "plant_feet.left_foot: expected true or false, found 1"),
    ("plant_feet = [1]\n", "plant_feet: expected a table of left_foot, right_foot"),
])
def test_settings_are_refused_in_one_line(tmp_path, capsys, text, message):
    settings = tmp_path / "s.toml"
    settings.write_text(text)
    assert main(["retarget", str(sample_path()), "--to", str(PYMO), "-o", str(tmp_path / "o.bvh"), "--settings",
                 str(settings)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"mocap: error: {settings}: {message}" in err, err
    assert not (tmp_path / "o.bvh").exists()


def test_options_are_refused_as_usage(tmp_path, capsys):
    for option in (["--pelvis-scale", "horizontal=11"], ["--goal-blend", "left_hand"], ["--plant-feet", "left_foot=maybe"]):
        with pytest.raises(SystemExit) as e:
            main(["retarget", str(sample_path()), "--to", str(PYMO), "-o", str(tmp_path / "o.bvh"), *option])
        assert e.value.code == 2
    assert "expected a number from 0 to 10, found 11" in capsys.readouterr().err


def test_the_report_gives_kimodo_foot_skating_and_the_height_normalised_error(walk):
    """The source's foot skating as Kimodo's FootSkateFromHeight defines it (mean toe speed over
    the frames the toe is under 5 cm over the floor), recomputed here from our own FK; a skeleton
    that differs only in its names has (nearly) no joint position error."""
    from conftest import mixamo_walk

    report = retarget(walk, mixamo_walk())[1]
    lit = report["literature"]
    pos, _, _, up, _ = _body(walk)
    t = mm.humanoid_table(walk.skeleton.names)
    metres = lit["source"]["metres_per_unit"]
    toes = pos[1:, [t["left"]["toe"], t["right"]["toe"]]]  # (frame 0: the reference T-pose)
    low = (mm.heights(toes, up) - report["floor"]["source"]) * metres < 0.05
    speed = np.linalg.norm(np.diff(toes, axis=0), axis=-1) * metres / walk.frame_time
    assert lit["source"]["foot_skate_cm_s"] == pytest.approx(100 * speed[low[:-1]].mean(), rel=1e-9)
    assert 0.02 < metres < 0.1  # (CMU's units, about 5.6 cm, by a body of 1.7 m)
    assert lit["joint_position_error"]["mean"] < 0.01 and lit["contact_error"] < 0.05
    assert 0.0 <= lit["result"]["penetration_share"] <= 1.0 and 0.0 <= lit["result"]["foot_skate_ratio"] <= 1.0
