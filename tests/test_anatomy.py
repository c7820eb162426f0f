"""Anatomical limits: the kernels against a plain numpy reference, defaults, overrides."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mocap
from conftest import CLIPS, load_quiet
from mocap.kernels import anatomy as kanatomy
from mocap.anatomy import DEFAULTS, SLACK_DEG, Anatomy, check_limits
from mocap.humanoid import humanoid
from mocap.rotations import quat_rotate


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def reference_tilt(direction, frame, side, neutral):
    """(N, 2) the swing's exponential map from the neutral, written out plainly."""
    lateral, up, forward = np.einsum("nij,ni->nj", frame, direction).T
    out = side * lateral
    a, b, n = [(forward, out, -up), (forward, up, out), (up, out, forward)][neutral]
    phi = np.arctan2(np.hypot(a, b), n)
    s = np.hypot(a, b)
    return np.stack([a, b], axis=1) * (phi / s)[:, None]


def reference_outside(tilt, bounds):
    a = np.where(tilt[:, 0] >= 0, bounds[0], bounds[2])
    b = np.where(tilt[:, 1] >= 0, bounds[1], bounds[3])
    return (tilt[:, 0] / a) ** 2 + (tilt[:, 1] / b) ** 2 > 1.0


@pytest.mark.parametrize("neutral", [0, 1, 2])
@pytest.mark.parametrize("jitted", [True, False])
def test_cone_kernel_matches_the_reference(neutral, jitted):
    rng = np.random.default_rng(3)
    n = 4000
    positions = rng.normal(size=(n, 2, 3))
    q = _unit(rng.normal(size=(n, 1, 4)))
    axes = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    bounds = np.radians([120.0, 45.0, 30.0, 20.0])
    out = np.empty(n, bool)
    run = kanatomy.cone_outside if jitted else kanatomy.cone_outside.py_func
    run(out, positions, q, 0, 1, 0, axes, -1.0, neutral, bounds)
    from scipy.spatial.transform import Rotation

    frame = Rotation.from_quat(q[:, 0], scalar_first=True).as_matrix() @ axes
    tilt = reference_tilt(_unit(positions[:, 1] - positions[:, 0]), frame, -1.0, neutral)
    expected = reference_outside(tilt, bounds)
    margin = np.abs((tilt[:, 0] / np.where(tilt[:, 0] >= 0, bounds[0], bounds[2])) ** 2
                    + (tilt[:, 1] / np.where(tilt[:, 1] >= 0, bounds[1], bounds[3])) ** 2 - 1.0) > 1e-9
    assert expected.any() and (~expected).any()
    np.testing.assert_array_equal(out[margin], expected[margin])


@pytest.mark.parametrize("jitted", [True, False])
def test_hinge_kernel_matches_the_angle_between_bones(jitted):
    rng = np.random.default_rng(4)
    positions = rng.normal(size=(3000, 3, 3))
    u, v = _unit(positions[:, 1] - positions[:, 0]), _unit(positions[:, 2] - positions[:, 1])
    angle = np.arccos(np.clip(np.einsum("ni,ni->n", u, v), -1, 1))
    out = np.empty(3000, bool)
    (kanatomy.hinge_outside if jitted else kanatomy.hinge_outside.py_func)(out, positions, 0, 1, 2, 0.5, 2.0)
    keep = (np.abs(angle - 0.5) > 1e-9) & (np.abs(angle - 2.0) > 1e-9)
    np.testing.assert_array_equal(out[keep], ((angle < 0.5) | (angle > 2.0))[keep])


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_captures_mostly_keep_the_default_limits(path):
    """The defaults are roomy enough for real motion: each joint within them in 97% of frames."""
    clip = load_quiet(path)
    pose = clip.fk()
    broken = Anatomy(humanoid(clip.skeleton), pose).broken(pose.positions, pose.rotations)
    assert {role for role, v in broken.items() if v.mean() > 0.03} <= {"left_clavicle", "right_clavicle"}, \
        {role: round(float(v.mean()), 3) for role, v in broken.items() if v.any()}


def test_slack_is_tiny_and_limits_are_validated():
    assert SLACK_DEG < 1e-3
    assert check_limits({"knee": [0, 140]})["knee"] == (0.0, 140.0) and check_limits({})["hip"] == DEFAULTS["hip"]
    with pytest.raises(ValueError, match="unknown joint type 'tail'"):
        check_limits({"tail": [0, 1]})
    with pytest.raises(ValueError, match="'hip': expected four cone angles"):
        check_limits({"hip": [10, 20]})
    with pytest.raises(ValueError, match="'knee': expected \\[min, max\\]"):
        check_limits({"knee": [50, 10]})


def test_a_mapping_file_overrides_limits(tmp_path, walk):
    from mocap.humanoid import shipped_mappings

    text = open(shipped_mappings()["cmu"].source).read() + "\n[limits]\nknee = [0, 20]\n"
    path = tmp_path / "stiff.toml"
    path.write_text(text)
    body = humanoid(walk.skeleton, path)
    pose = walk.fk()
    broken = Anatomy(body, pose).broken(pose.positions, pose.rotations)
    assert body.limits["knee"] == (0.0, 20.0) and broken["left_knee"].mean() > 0.3  # a walk bends the knee past 20


@pytest.fixture(scope="module")
def walk_anatomy(walk):
    body = humanoid(walk.skeleton)
    fk = walk.fk()
    return body, fk, Anatomy(body, fk)


def _new_breaks(anatomy, motion, before, roles):
    pose = motion.fk()
    broken = anatomy.broken(pose.positions, pose.rotations, roles=roles)
    return {r: int((broken[r] & ~before[r]).sum()) for r in roles}


@pytest.mark.parametrize("limb,roles", [
    (("left_shoulder", "left_wrist"), ["left_shoulder", "left_elbow"]),
    (("right_hip", "right_toe"), ["right_hip", "right_knee", "right_ankle"]),  # the ankle cone on the foot's bone
])
def test_anatomical_limits_hold_in_ik_where_free_ik_breaks_them(walk, walk_anatomy, limb, roles):
    body, fk, anatomy = walk_anatomy
    base, end = (body.joint(r) for r in limb)
    before = anatomy.broken(fk.positions, fk.rotations, roles=roles)
    targets = fk.positions[:, end] + np.random.default_rng(3).normal(size=(walk.n_frames, 3)) * 8
    names = walk.skeleton.names
    limited, _ = mocap.solve_chain(walk, names[end], targets, names[base], anatomy=True)
    assert _new_breaks(anatomy, limited, before, roles) == dict.fromkeys(roles, 0)
    free, _ = mocap.solve_chain(walk, names[end], targets, names[base])
    assert sum(_new_breaks(anatomy, free, before, roles).values()) > 20  # the targets do ask for it


def test_anatomical_ik_reaches_the_captures_own_arm_poses_bending_the_elbow_about_its_axis(walk, walk_anatomy):
    """Targets: the wrist of a frame 50 later, relative to the shoulder in the chest's frame."""
    body, fk, anatomy = walk_anatomy
    sh, el, wr = (body.joint(f"left_{r}") for r in ("shoulder", "elbow", "wrist"))
    chest = anatomy.frames(fk.rotations)["chest"]
    other = np.roll(np.arange(walk.n_frames), 50)
    arm = np.einsum("nji,nj->ni", chest[other], fk.positions[other, wr] - fk.positions[other, sh])
    targets = fk.positions[:, sh] + np.einsum("nij,nj->ni", chest, arm)
    names = walk.skeleton.names
    out, report = mocap.solve_chain(walk, names[wr], targets, names[sh], anatomy=True)
    assert report.reached.mean() > 0.95
    pose = out.fk()

    def bend_axis(p):  # the elbow's bend axis in the upper arm's frame, and how bent it is
        upper, fore = p.positions[:, el] - p.positions[:, sh], p.positions[:, wr] - p.positions[:, el]
        n = np.cross(upper, fore)
        size = np.linalg.norm(n, axis=1)
        sine = size / np.linalg.norm(upper, axis=1) / np.linalg.norm(fore, axis=1)
        return quat_rotate(p.rotations[:, sh] * [1, -1, -1, -1], n / size[:, None]), sine

    (a0, s0), (a1, s1) = bend_axis(fk), bend_axis(pose)
    bent = (s0 > 0.2) & (s1 > 0.2)
    assert bent.sum() > 100
    assert np.degrees(np.arccos(np.clip(np.sum(a0 * a1, 1)[bent], -1, 1))).max() < 1e-3


def test_anatomical_ik_validates(walk):
    with pytest.raises(ValueError, match="anatomy=True"):
        mocap.solve_chain(walk, "LeftHand", np.zeros(3), "LeftArm", limits="anatomic")
    with pytest.raises(ValueError, match="either limits or a pole"):
        mocap.solve_chain(walk, "LeftHand", np.zeros(3), "LeftArm", anatomy=True, pole=np.ones(3))


def test_anatomical_ik_keeps_the_limits_on_every_clip(clip):
    """The left arm and the left leg to its toe, on targets near the capture's, on every real
    humanoid clip: no joint breaks a limit the capture kept."""
    try:
        body = humanoid(clip.skeleton)
    except ValueError:
        pytest.skip("not a humanoid")
    clip = clip[:200]
    fk = clip.fk()
    anatomy, names = Anatomy(body, fk), clip.skeleton.names
    rng = np.random.default_rng(4)
    for base, end, roles in (("left_shoulder", "left_wrist", ["left_shoulder", "left_elbow"]),
                             ("left_hip", "left_toe", ["left_hip", "left_knee", "left_ankle"])):
        if end not in body.joints:
            continue
        b, e = body.joint(base), body.joint(end)
        targets = fk.positions[:, e] + rng.normal(size=(clip.n_frames, 3)) * 0.1 * np.ptp(fk.positions[:, :, 1])
        before = anatomy.broken(fk.positions, fk.rotations, roles=roles)
        limited, _ = mocap.solve_chain(clip, names[e], targets, names[b], anatomy=True)
        assert _new_breaks(anatomy, limited, before, roles) == dict.fromkeys(roles, 0), (base, end)


@pytest.mark.parametrize("jitted", [True, False])
def test_direction_sums_bring_unit_directions_into_each_frames_axes(jitted):
    rng = np.random.default_rng(15)
    q = rng.normal(size=(60, 3, 4))
    q /= np.linalg.norm(q, axis=2, keepdims=True)
    positions = rng.normal(size=(60, 3, 3)) * rng.uniform(0.1, 10.0, (60, 3, 1))
    positions[7, 2] = positions[7, 0]  # (a zero direction: none)
    spans = np.array([[1, 0, 2, 0], [2, 2, 1, 1], [0, 0, 1, 0]])
    for step in (1, 7):
        out = np.empty((3, 3))
        (kanatomy.direction_sums if jitted else kanatomy.direction_sums.py_func)(out, positions, q, spans, step)
        for d, (carrier, to, frm, made_unit) in enumerate(spans):
            v = (positions[:, to] - positions[:, frm])[::step]
            v = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300) if made_unit else v
            unit = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
            want = Rotation.from_quat(q[::step, carrier][:, [1, 2, 3, 0]]).inv().apply(unit).sum(0)
            np.testing.assert_allclose(out[d], want, atol=1e-12)


@pytest.mark.parametrize("jitted", [True, False])
def test_every_limit_at_once_matches_each_check(jitted):
    """``limits_outside`` gives, check by check, ``cone_outside``'s and ``hinge_outside``'s frames."""
    rng = np.random.default_rng(9)
    positions, q = rng.normal(size=(500, 4, 3)), _unit(rng.normal(size=(500, 4, 4)))
    axes = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(4)])
    hinge = np.array([False, True, False, False])
    joints = np.array([[0, 1, 2], [1, 2, 3], [2, 3, 0], [3, 0, 1]])
    side, neutral = np.array([1.0, 0.0, -1.0, 1.0]), np.array([0, 0, 1, 2])
    bounds = np.radians([[120.0, 45.0, 30.0, 20.0], [10.0, 150.0, 0.0, 0.0], [60.0, 60.0, 30.0, 90.0], [40, 30, 50, 35]])
    out = np.empty((4, 500), bool)
    (kanatomy.limits_outside if jitted else kanatomy.limits_outside.py_func)(out, positions, q, hinge, joints, axes, side, neutral,
                                                                              bounds)
    for r in range(4):
        want = np.empty(500, bool)
        if hinge[r]:
            kanatomy.hinge_outside(want, positions, *joints[r], *bounds[r, :2])
        else:
            kanatomy.cone_outside(want, positions, q, *joints[r], axes[r], side[r], neutral[r], bounds[r])
        assert want.any() and (~want).any() and np.array_equal(out[r], want), r


def test_broken_by_roles_and_columns_as_over_the_whole_pose(walk):
    pose = walk.fk()
    anatomy = Anatomy(humanoid(walk.skeleton), pose)
    every = anatomy.broken(pose.positions, pose.rotations)
    roles = ("left_knee", "right_hip", "left_ankle")
    needed = np.array(sorted({int(j) for role in roles for j in anatomy._checks[1][anatomy._roles.index(role)]}))
    columns = np.full(walk.skeleton.n_joints, -1)
    columns[needed] = np.arange(needed.size)
    some = anatomy.broken(pose.positions[:, needed], pose.rotations[:, needed], roles, columns)
    assert list(some) == [r for r in every if r in roles]
    assert all(np.array_equal(some[r], every[r]) for r in roles)


@pytest.mark.parametrize("jitted", [True, False])
def test_median_rise_is_the_median_of_the_heads_rise_over_the_ankles(jitted):
    from mocap.arrays import median

    rng = np.random.default_rng(16)
    for n in (1, 2, 7, 300):
        positions = rng.normal(size=(n, 4, 3))
        positions[n // 2, 3, 0] = positions[0, 3, 0]  # (ties)
        out = np.empty(3)
        (kanatomy.median_rise if jitted else kanatomy.median_rise.py_func)(out, positions, 3, 0, 2)
        np.testing.assert_array_equal(out, median(positions[:, 3] - (positions[:, 0] + positions[:, 2]) / 2))
        positions[n - 1, 0, 2] = np.nan
        (kanatomy.median_rise if jitted else kanatomy.median_rise.py_func)(out, positions, 3, 0, 2)
        assert np.isnan(out[2]) and not np.isnan(out[:2]).any()


@pytest.mark.parametrize("jitted", [True, False])
def test_checks_well_inside_skip_no_flag_near_the_edge(jitted):
    """The cone's and hinge's shortcuts for frames well inside (no atan2) keep every flag: bones
    just inside and just outside a default hip cone and knee range."""
    rng = np.random.default_rng(11)
    n = 6000
    bounds = np.radians([130.0, 60.0, 40.0, 35.0])
    tilt = rng.uniform(0.0, 2.0 * np.pi, n)
    edge = np.where(np.cos(tilt) >= 0, bounds[0], bounds[2]) * np.where(np.sin(tilt) >= 0, bounds[1], bounds[3]) / np.hypot(
        np.where(np.sin(tilt) >= 0, bounds[1], bounds[3]) * np.cos(tilt), np.where(np.cos(tilt) >= 0, bounds[0], bounds[2]) * np.sin(tilt))
    phi = edge * rng.choice([0.2, 0.9, 0.999, 1.001, 1.1], n)  # (the swing's angle: inside, near, outside)
    forward, out = np.sin(phi) * np.cos(tilt), np.sin(phi) * np.sin(tilt)
    positions = np.zeros((n, 2, 3))
    positions[:, 1] = np.stack([out, -np.cos(phi), forward], axis=1)  # (lateral x, up y, forward z; left side)
    got = np.empty(n, bool)
    (kanatomy.cone_outside if jitted else kanatomy.cone_outside.py_func)(got, positions, np.tile([[[1.0, 0, 0, 0]]], (n, 1, 1)), 0, 1,
                                                                          0, np.eye(3), 1.0, 0, bounds)
    expected = reference_outside(reference_tilt(positions[:, 1], np.tile(np.eye(3), (n, 1, 1)), 1.0, 0), bounds)
    keep = np.abs(phi / edge - 1.0) > 1e-6
    assert expected[keep].any() and (~expected[keep]).any()
    np.testing.assert_array_equal(got[keep], expected[keep])
    bend = rng.choice([0.1, 1.0, 1.5, np.radians(159.9), np.radians(160.1), 3.0], n) * rng.uniform(0.999, 1.001, n)
    legs = np.zeros((n, 3, 3))
    legs[:, 1] = [0.0, -1.0, 0.0]
    legs[:, 2] = legs[:, 1] + np.stack([np.zeros(n), -np.cos(bend), np.sin(bend)], axis=1)
    lo, hi = -1e-8, np.radians(160.0)
    got = np.empty(n, bool)
    (kanatomy.hinge_outside if jitted else kanatomy.hinge_outside.py_func)(got, legs, 0, 1, 2, lo, hi)
    keep = np.abs(bend - hi) > 1e-9
    np.testing.assert_array_equal(got[keep], (bend > hi)[keep])
    assert got[keep].any() and (~got[keep]).any()
