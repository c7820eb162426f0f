"""Solved positions back to rotations and Euler channels; the Motion-level chain edit."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap.kernels import pose as kpose
from mocap.ik import chain_joints, solve_chain


@pytest.fixture(scope="module")
def reach_edit(walk):
    sk = walk.skeleton
    p = walk.fk().positions
    targets = p[100:200, sk.index("LeftHand")] + [0.0, 2.0, 1.5]
    edited, report = solve_chain(walk, "LeftHand", targets, "LeftShoulder", frames=slice(100, 200), tolerance=1e-6)
    return edited, report, targets


def test_effector_lands_on_the_targets_through_fk(walk, reach_edit):
    edited, report, targets = reach_edit
    assert report.reached.all() and (report.residual <= 1e-6).all()
    q = edited.fk().positions
    np.testing.assert_allclose(np.linalg.norm(q[100:200, walk.skeleton.index("LeftHand")] - targets, axis=1),
                               report.residual, atol=1e-9)


def test_everything_outside_the_edit_is_bit_identical(walk, reach_edit):
    edited, _, _ = reach_edit
    sk = walk.skeleton
    assert np.array_equal(edited.channels[:100], walk.channels[:100])
    assert np.array_equal(edited.channels[200:], walk.channels[200:])
    moved = {sk.index(n) for n in ("LeftShoulder", "LeftArm", "LeftForeArm")}
    untouched = np.concatenate([sk.rot_cols[j] for j in range(sk.n_joints) if j not in moved and not sk.end_site[j]]
                               + [sk.pos_cols[0]])
    assert np.array_equal(edited.channels[:, untouched], walk.channels[:, untouched])


def test_bone_lengths_kept_and_curves_continuous(walk, reach_edit):
    edited, _, _ = reach_edit
    sk = walk.skeleton
    p, q = walk.fk().positions, edited.fk().positions
    j = np.arange(1, sk.n_joints)
    np.testing.assert_allclose(np.linalg.norm(q[:, j] - q[:, sk.parents[j]], axis=-1),
                               np.linalg.norm(p[:, j] - p[:, sk.parents[j]], axis=-1), atol=1e-9)
    steps = np.abs(np.diff(edited.channels[100:200], axis=0)).max()
    assert steps <= 2 * np.abs(np.diff(walk.channels[100:200], axis=0)).max()


def test_bones_keep_their_captured_twist(walk, reach_edit):
    """The change of each moved joint's world rotation is a pure swing: its axis is
    perpendicular to the captured bone direction."""
    edited, _, _ = reach_edit
    sk = walk.skeleton
    a, b = walk[100:200].fk(), edited[100:200].fk()
    for name, child in (("LeftArm", "LeftForeArm"), ("LeftForeArm", "LeftHand")):
        j, c = sk.index(name), sk.index(child)
        delta = Rotation.from_quat(b.rotations[:, j], scalar_first=True) * Rotation.from_quat(
            a.rotations[:, j], scalar_first=True).inv()
        bone = a.positions[:, c] - a.positions[:, j]
        bone /= np.linalg.norm(bone, axis=1, keepdims=True)
        rotvec = delta.as_rotvec()
        assert np.abs(np.einsum("ij,ij->i", rotvec, bone)).max() < 1e-9


def test_zero_length_bones_move_rigidly():
    """CMU legs start at Hips -> LHipJoint, a zero-length bone."""
    import mocap
    from mocap.cli import sample_path

    walk = mocap.load(sample_path())
    sk = walk.skeleton
    foot = sk.index("LeftFoot")
    p = walk.fk().positions
    targets = p[10:20, foot] + [0.0, 1.0, 0.0]
    edited, report = solve_chain(walk, "LeftFoot", targets, "Hips", frames=slice(10, 20), tolerance=1e-6)
    assert report.reached.all()
    q = edited.fk().positions
    np.testing.assert_allclose(q[10:20, foot], targets, atol=1e-6)
    np.testing.assert_allclose(q[:, sk.index("LHipJoint")], p[:, sk.index("LHipJoint")], atol=1e-9)


@pytest.mark.parametrize("order", ["ZYX", "XYZ", "ZXY", "YXZ", "ZXZ"])
def test_euler_curves_are_continuous_through_wraps_and_sign_flips(order):
    t = np.linspace(0, 4 * np.pi, 400)
    mid = 0.4 * np.sin(t) + (1.2 if order[0] == order[2] else 0.0)
    angles = np.stack([1.5 * t, mid, -t], axis=1)  # outer angles wind through several turns
    quats = Rotation.from_euler(order, angles).as_quat(scalar_first=True)
    quats[::3] *= -1
    axes = np.array([["XYZ".index(a) for a in order]], np.int32)
    out = np.empty((400, 1, 3))
    restart = np.zeros(400, bool)
    restart[0] = True
    kpose.quats_to_euler_continuous(out, quats[:, None], axes, angles[:, None], restart)
    np.testing.assert_allclose(out[:, 0], angles, atol=1e-9)
    plain = np.empty((400, 1, 3))
    kpose.quats_to_euler_continuous.py_func(plain, quats[:, None], axes, angles[:, None], restart)
    np.testing.assert_allclose(plain, out, atol=1e-12)


def test_chain_errors(walk):
    with pytest.raises(ValueError, match="not an ancestor"):
        chain_joints(walk.skeleton, "RightArm", "LeftHand")
    with pytest.raises(ValueError, match=r"targets must have shape \(3,\) or \(10, 3\)"):
        solve_chain(walk, "LeftHand", np.zeros((5, 3)), "LeftShoulder", frames=slice(0, 10))
    with pytest.raises(KeyError, match="no joint named"):
        solve_chain(walk, "LeftHnd", np.zeros(3), "LeftShoulder")


def test_pole_points_the_knee(walk):
    sk = walk.skeleton
    p = walk.fk().positions
    hip, knee, foot = (sk.index(n) for n in ("LeftUpLeg", "LeftLeg", "LeftFoot"))
    frames = slice(30, 40)
    targets = p[frames, foot] + [0.0, 3.0, 0.0]
    pole = p[frames, knee] + [20.0, 0.0, 0.0]  # far to the side
    edited, report = solve_chain(walk, "LeftFoot", targets, "LeftUpLeg", frames=frames, pole=pole, tolerance=1e-6)
    assert report.reached.all()
    q = edited.fk().positions[frames]
    u = q[:, foot] - q[:, hip]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    e, w = q[:, knee] - q[:, hip], pole - q[:, hip]
    e -= np.einsum("ij,ij->i", e, u)[:, None] * u
    w -= np.einsum("ij,ij->i", w, u)[:, None] * u
    cos = np.einsum("ij,ij->i", e, w) / np.linalg.norm(e, axis=1) / np.linalg.norm(w, axis=1)
    np.testing.assert_allclose(cos, 1.0, atol=1e-6)


def test_limits_on_a_clip_bound_the_change_from_the_capture(walk):
    import mocap

    sk = walk.skeleton
    p = walk.fk().positions
    frames = slice(0, 40)
    targets = p[frames, sk.index("LeftHand")] + [0.0, 6.0, 0.0]
    limits = {"LeftArm": mocap.Limit.cone_deg(20, 20, 20, 20), "LeftForeArm": mocap.Limit.hinge_deg(-10, 10)}
    edited, report = solve_chain(walk, "LeftHand", targets, "LeftShoulder", frames=frames, limits=limits)
    assert report.reached.mean() < 1  # the limits hold the hand back
    a, b = walk[frames].fk(), edited[frames].fk()
    shoulder, arm, fore, hand = (sk.index(n) for n in ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"))
    for parent, j, c, bound in ((shoulder, arm, fore, 20.0), (arm, fore, hand, 10.0)):
        # The bone seen from its parent joint's rotation (which may twist to aim a hinge).
        u = Rotation.from_quat(a.rotations[:, parent], scalar_first=True).inv().apply(a.positions[:, c] - a.positions[:, j])
        v = Rotation.from_quat(b.rotations[:, parent], scalar_first=True).inv().apply(b.positions[:, c] - b.positions[:, j])
        cos = np.einsum("ij,ij->i", u, v) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() <= bound + 1e-4  # degrees, after Euler and FK
    with pytest.raises(ValueError, match="starts no bone"):
        solve_chain(walk, "LeftHand", targets, "LeftShoulder", frames=frames, limits={"Head": limits["LeftArm"]})


def test_angular_rates_match_scipy(walk):
    """Largest local angular speed and acceleration over joints, kernel against scipy."""
    from mocap.kernels.pose import angular_rates

    clip = walk[:60]
    sk = clip.skeleton
    joints = np.flatnonzero((sk.rot_cols >= 0).all(1))
    speed, accel = np.empty((59, joints.size)), np.empty((58, joints.size))
    angular_rates(speed, accel, np.ascontiguousarray(clip.local_rotations[:, joints]), np.arange(joints.size), clip.frame_time)
    speed, accel = speed.max(1), accel.max(1)
    omega = np.empty((59, joints.size, 3))
    for i, j in enumerate(joints):
        r = Rotation.from_euler(sk.rotation_order(j), clip.channels[:, sk.rot_cols[j]], degrees=True)
        omega[:, i] = (r[:-1].inv() * r[1:]).as_rotvec() / clip.frame_time
    np.testing.assert_allclose(speed, np.linalg.norm(omega, axis=2).max(1), rtol=1e-9)
    np.testing.assert_allclose(accel, np.linalg.norm(np.diff(omega, axis=0), axis=2).max(1) / clip.frame_time, rtol=1e-7)


@pytest.mark.parametrize("jitted", [True, False])
def test_the_largest_bone_length_change_between_two_poses(jitted):
    rng = np.random.default_rng(13)
    parents = np.array([-1, 0, 1, 1, 3])
    first = rng.normal(size=(40, 5, 3))
    second = first.copy()
    second[7, 4] += [0.0, 0.3, 0.0]  # a bone of joint 4 stretched in frame 7 only
    frames, bones = np.array([3, 7, 9]), np.array([2, 4])
    lengths = [np.linalg.norm(p[frames][:, bones] - p[frames][:, parents[bones]], axis=-1) for p in (first, second)]
    run = kpose.largest_length_change if jitted else kpose.largest_length_change.py_func
    want = np.abs(lengths[0] - lengths[1]).max()
    assert want > 0.01 and run(first, second, frames, bones, parents) == pytest.approx(want, abs=1e-12)
    assert run(first, second, np.array([3, 9]), bones, parents) == 0.0


def test_gather_takes_the_rows_and_columns_asked():
    from mocap.edit.pose import gather

    a = np.arange(7 * 5 * 3, dtype=np.float64).reshape(7, 5, 3)
    cols = np.array([4, 1])
    for rows in (slice(2, 6), np.array([0, 3, 4, 6]), np.array([], np.int64)):
        got = gather(a, rows, cols)
        assert np.array_equal(got, a[rows][:, cols]) and got.flags.c_contiguous
        got[...] = -1.0  # (a copy: the source keeps its values)
    assert (a >= 0).all()


def test_set_rotations_marks_every_cell_it_writes_and_those_it_changes(walk):
    from mocap.edit.pose import WorkingPose

    pose = WorkingPose(walk)
    frames, joints = np.array([3, 4, 9]), np.array([2, 5])
    local = pose.local_rot[frames][:, joints].copy()
    local[0, 1] = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_quat(scalar_first=True)  # (one cell turned, the rest as they were)
    pose.set_rotations(frames, joints, local)
    assert np.array_equal(pose.local_rot[frames][:, joints], local)
    turned = np.zeros_like(pose.turned)
    turned[frames[:, None], joints] = True
    assert np.array_equal(pose.turned, turned)
    assert np.flatnonzero(pose.rot_changed.ravel()).tolist() == [3 * walk.skeleton.n_joints + 5]


def test_the_working_pose_is_the_clips_fk_from_one_pass(walk):
    """One Euler conversion and one FK (``kernels.fk.working_pose``): the local rotations, the
    translations and the world pose bit for bit as ``Motion.local_rotations`` and ``Motion.fk`` give them,
    the source a copy of its own."""
    from mocap.edit.pose import WorkingPose

    pose, fk = WorkingPose(walk), walk.fk()
    assert np.array_equal(pose.local_rot, walk.local_rotations)
    assert np.array_equal(pose.positions, fk.positions) and np.array_equal(pose.rotations, fk.rotations)
    assert np.array_equal(pose.source.positions, fk.positions) and pose.source.positions is not pose.positions
    root = pose.movers[0]
    assert np.array_equal(pose.translations[:, 0], walk.channels[:, walk.skeleton.pos_cols[root]])


def test_set_rotations_and_translate_leave_the_world_pose_as_fk_gives_it(walk):
    from mocap.edit.pose import WorkingPose

    pose = WorkingPose(walk)
    rng = np.random.default_rng(5)
    frames, joints = np.array([10, 11, 40]), np.array([3, 7])
    local = Rotation.random(6, random_state=6).as_quat(scalar_first=True).reshape(3, 2, 4)
    pose.set_rotations(frames, joints, local)
    delta = rng.normal(size=(3, 3))
    pose.translate(pose.movers[0], frames, delta)
    assert pose.pos_changed[frames, 0].all() and pose.pos_changed.sum() == 3
    fresh = WorkingPose(walk)
    fresh.local_rot[:], fresh.translations[:] = pose.local_rot, pose.translations
    fresh.refresh(np.arange(walk.n_frames), [0])
    assert np.array_equal(pose.positions, fresh.positions) and np.array_equal(pose.rotations, fresh.rotations)
    moved = pose.positions[frames, 0] - pose.source.positions[frames, 0]
    np.testing.assert_allclose(moved, delta, atol=1e-9)  # (the root's translation is in world axes)


@pytest.mark.parametrize("jitted", [True, False])
def test_the_pose_kernels_match_numpy(jitted, walk):
    from mocap.kernels.measures import largest_local_turns

    pick = (lambda k: k) if jitted else (lambda k: k.py_func)
    clip, sk = walk[:30], walk.skeleton
    local = clip.local_rotations
    joints = np.flatnonzero((sk.rot_cols >= 0).any(1))
    turn, want = np.empty(29), np.empty(29)
    pick(kpose.largest_turns)(turn, local, joints)
    largest_local_turns(want, np.ascontiguousarray(clip.channels), sk.layout, joints)
    np.testing.assert_allclose(turn, want, rtol=0, atol=1e-12)
    a = np.arange(7 * 5 * 4, dtype=np.float64).reshape(7, 5, 4)
    out = np.empty((3, 2, 4))
    pick(kpose.take)(out, a, np.array([6, 0, 3]), np.array([4, 1]))
    assert np.array_equal(out, a[[6, 0, 3]][:, [4, 1]])


def test_reference_pose_from_the_converted_rotations_agrees(walk):
    from mocap.edit.pose import reference_pose

    channels = walk.channels[1:].copy()
    cols = walk.skeleton.rot_cols[walk.skeleton.rot_cols >= 0]
    channels[0, cols] = walk.channels[0, cols] + 0.5  # (a T-pose off the integers: the clip leaves it at once)
    retargeted = walk[1:].with_channels(channels)
    for clip in (walk, walk[1:], retargeted):  # (a T-pose in frame 0, none, one left at once)
        assert reference_pose(clip, clip.local_rotations) == reference_pose(clip)
    assert reference_pose(walk) and not reference_pose(walk[1:]) and reference_pose(retargeted)
