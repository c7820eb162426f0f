"""Batch FK against a straightforward scipy reference, and its partial forms."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mocap
from bvh_samples import BASE, BASE_ROWS, with_rows
from mocap.kernels import fk, rotations


def reference_fk(motion):
    """World positions and quaternions, one joint at a time with scipy's Rotation."""
    sk = motion.skeleton
    n = motion.n_frames
    local = motion.local_translations
    pos = np.zeros((n, sk.n_joints, 3))
    rots = []
    for j in range(sk.n_joints):
        order = sk.rotation_order(j)
        r = Rotation.from_euler(order, motion.channels[:, sk.rot_cols[j, :len(order)]], degrees=True) if order \
            else Rotation.identity(n)
        p = sk.parents[j]
        if p < 0:
            rots.append(r)
            pos[:, j] = local[:, j]
        else:
            rots.append(rots[p] * r)
            pos[:, j] = pos[:, p] + rots[p].apply(local[:, j])
    return pos, np.stack([r.as_quat(scalar_first=True) for r in rots], axis=1)


def assert_same_rotations(q1, q2, atol):
    d = np.minimum(np.abs(q1 - q2).max(-1), np.abs(q1 + q2).max(-1))
    assert d.max() <= atol


def test_fk_matches_scipy_reference(clip):
    pose = clip.fk()
    pos, quat = reference_fk(clip)
    scale = np.abs(pos).max()
    np.testing.assert_allclose(pose.positions, pos, rtol=0, atol=1e-9 * scale)
    assert_same_rotations(pose.rotations, quat, 1e-9)
    np.testing.assert_allclose(np.linalg.norm(pose.rotations, axis=-1), 1.0, atol=1e-12)


def test_local_rotations_match_scipy(walk):
    sk = walk.skeleton
    q = walk.local_rotations
    for j in np.flatnonzero(~sk.end_site):
        ref = Rotation.from_euler(sk.rotation_order(j), walk.channels[:, sk.rot_cols[j]], degrees=True)
        assert_same_rotations(q[:, j], ref.as_quat(scalar_first=True), 1e-12)
    assert np.all(q[:, sk.end_site] == [1, 0, 0, 0])


def test_partial_fk_equals_the_matching_part_of_full_fk(walk):
    full = walk.fk()
    frames = np.array([0, 5, 17, 523])
    part = walk.fk(frames=frames, joints=["LeftHand", "RightToeBase{end}"])
    sk = walk.skeleton
    assert list(part.joints) == list(sk.with_ancestors([sk.index("LeftHand"), sk.index("RightToeBase{end}")]))
    assert sk.index("Hips") in part.joints and sk.index("Head") not in part.joints
    np.testing.assert_array_equal(part.positions, full.positions[frames][:, part.joints])
    np.testing.assert_array_equal(part.rotations, full.rotations[frames][:, part.joints])
    for frames in (None, np.arange(walk.n_frames)[::-3], np.array([523, 2, 2, 400])):  # (all rows, many, few; columns read: under half)
        part = walk.fk(frames=frames, joints=["LeftUpLeg"])
        rows = np.arange(walk.n_frames) if frames is None else frames
        np.testing.assert_array_equal(part.positions, full.positions[rows][:, part.joints])
        np.testing.assert_array_equal(part.rotations, full.rotations[rows][:, part.joints])
    sliced = walk.fk(frames=slice(100, 110))
    np.testing.assert_array_equal(sliced.positions, full.positions[100:110])
    np.testing.assert_array_equal(walk[100:110].fk().positions, full.positions[100:110])


def test_fk_into_given_buffers(walk):
    n = walk.skeleton.n_joints
    out = (np.empty((10, n, 3)), np.empty((10, n, 4)))
    pose = walk.fk(slice(0, 10), out=out)
    assert pose.positions is out[0] and pose.rotations is out[1]
    np.testing.assert_array_equal(pose.positions, walk.fk().positions[:10])
    with pytest.raises(ValueError, match="out arrays"):
        walk.fk(slice(0, 9), out=out)
    with pytest.raises(IndexError):
        walk.fk(joints=[999])


def test_positions_or_rotations_alone(walk):
    """``fk(only=...)``: the one asked for, the same bits as both together, the other ``None``; into a
    given array too."""
    full = walk.fk(frames=slice(3, 210), joints=["LeftHand"])
    positions = walk.fk(frames=slice(3, 210), joints=["LeftHand"], only="positions")
    rotations = walk.fk(frames=slice(3, 210), joints=["LeftHand"], only="rotations")
    assert positions.rotations is None and rotations.positions is None
    assert np.array_equal(positions.positions.view(np.uint64), full.positions.view(np.uint64))
    assert np.array_equal(rotations.rotations.view(np.uint64), full.rotations.view(np.uint64))
    assert list(positions.joints) == list(full.joints)
    out = np.empty((5, walk.skeleton.n_joints, 4))
    assert walk.fk(slice(0, 5), out=out, only="rotations").rotations is out
    np.testing.assert_array_equal(out, walk.fk().rotations[:5])
    with pytest.raises(ValueError, match="out arrays"):
        walk.fk(slice(0, 5), out=out, only="positions")
    with pytest.raises(ValueError, match="only must be"):
        walk.fk(only="position")
    with pytest.raises(ValueError, match="out must be positions and rotations arrays, 2 of them"):
        walk.fk(slice(0, 5), out=(np.empty((5, walk.skeleton.n_joints, 3)),))


def test_motion_slicing_shares_the_skeleton_and_the_buffer(walk):
    part = walk[10:20]
    assert part.skeleton is walk.skeleton and part.n_frames == 10
    assert np.shares_memory(part.channels, walk.channels)
    assert walk[520:600].n_frames == 4
    with pytest.raises(TypeError, match="slice"):
        walk[3]


def test_kernel_jitted_and_plain_python_agree(walk, monkeypatch):
    """The kernels' plain Python bodies, their helpers un-jitted too (``simd`` lanes as numpy (4,)
    arrays), over 7 frames: a block of four lanes and one of three."""
    sk = walk.skeleton
    frames = np.arange(7, dtype=np.int64)
    joints = np.arange(sk.n_joints, dtype=np.int32)
    out = [(np.empty((7, sk.n_joints, 3)), np.empty((7, sk.n_joints, 4)), np.empty((7, sk.n_joints, 4))) for _ in range(2)]
    args = (walk.channels, frames, joints, sk.parents, sk.layout)
    for plain in (False, True):
        if plain:
            for module in (fk, rotations):
                for name, f in list(vars(module).items()):
                    if hasattr(f, "py_func"):
                        monkeypatch.setattr(module, name, f.py_func)
        pos, rot, local = out[plain]
        fk.forward_kinematics(pos, rot, *args)
        fk.local_rotations(local, walk.channels[:7], sk.layout, joints)
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(out[0][2], out[1][2], rtol=0, atol=1e-15)


def test_four_frames_at_a_time_give_the_bits_of_one_at_a_time(clip):
    """``forward_kinematics`` and ``local_rotations`` run four frames in ``simd`` lanes; the edit's
    ``working_pose`` runs the same arithmetic a frame at a time: the same bits, on every clip (and
    frame counts that leave 1 to 3 frames in the last lanes)."""
    sk = clip.skeleton
    n = clip.n_frames - clip.n_frames % 4 - 1 - clip.n_frames % 3  # 3, 2 or 1 frames in the last lanes
    channels = np.ascontiguousarray(clip.channels[:n])
    n_joints = sk.n_joints
    movers = np.flatnonzero((sk.pos_cols >= 0).any(1))
    moving = np.full(n_joints, -1)
    moving[movers] = np.arange(movers.size)
    one = [np.empty((n, n_joints, 3)), np.empty((n, n_joints, 4)), np.empty((n, n_joints, 4)), np.empty((n, movers.size, 3)),
           np.empty((n, n_joints, 3)), np.empty((n, n_joints, 4))]
    fk.working_pose(*one, channels, sk.layout, movers, moving)
    four = np.empty((n, n_joints, 3)), np.empty((n, n_joints, 4)), np.empty((n, n_joints, 4))
    fk.forward_kinematics(four[0], four[1], channels, np.arange(n), np.arange(n_joints, dtype=np.int32), sk.parents, sk.layout)
    fk.local_rotations(four[2], channels, sk.layout, np.arange(n_joints))
    for a, b in zip(one[:3], four):
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_known_pose_by_hand():
    """Root at (1, 2, 3) turned 90 degrees about Z: Spine (0, 5, 0) lands at (1 - 5, 2, 3)."""
    rows = [r[:] for r in BASE_ROWS[:1]]
    rows[0][3:6] = [90, 0, 0]
    rows[0][6:] = [0] * 6
    m = mocap.parse(with_rows(BASE, rows).encode())
    p = m.fk().positions[0]
    np.testing.assert_allclose(p[0], [1, 2, 3])
    np.testing.assert_allclose(p[1], [-4, 2, 3], atol=1e-12)
    np.testing.assert_allclose(p[2], [-7, 2, 3], atol=1e-12)


def test_six_channels_everywhere_equal_offsets_change_nothing(walk):
    """Rewrite the CMU walk with position channels on every joint equal to its OFFSET."""
    sk = walk.skeleton
    lines = ["HIERARCHY"]
    open_joints = []
    for j in range(sk.n_joints):
        while open_joints and open_joints[-1] != sk.parents[j]:
            open_joints.pop()
            lines.append("}")
        if sk.end_site[j]:
            lines += ["End Site", "{", "OFFSET " + " ".join(map(repr, sk.offsets[j].tolist()))]
        else:
            lines += [("ROOT " if sk.parents[j] < 0 else "JOINT ") + sk.names[j], "{",
                      "OFFSET " + " ".join(map(repr, sk.offsets[j].tolist())),
                      "CHANNELS 6 Xposition Yposition Zposition " + " ".join(a + "rotation" for a in sk.rotation_order(j))]
        open_joints.append(j)
    lines += ["}"] * len(open_joints)
    cols = []
    values = walk.local_translations
    for j in np.flatnonzero(~sk.end_site):
        cols.append(values[:, j])
        cols.append(walk.channels[:, sk.rot_cols[j]])
    rows = np.concatenate(cols, axis=1)
    text = "\n".join(lines) + f"\nMOTION\nFrames: {len(rows)}\nFrame Time: 0.0083333\n"
    text += "\n".join(" ".join(map(repr, r)) for r in rows.tolist()) + "\n"
    six = mocap.parse(text.encode())
    assert (six.skeleton.channel_count[~six.skeleton.end_site] == 6).all()
    np.testing.assert_allclose(six.fk().positions, walk.fk().positions, rtol=0, atol=1e-12)
