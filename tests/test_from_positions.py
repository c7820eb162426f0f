"""``mocap from-positions``: joint positions back to a BVH with rotations (issue 27).

The positions are made here: every real clip's own world rotations (FK by
``tests/motion_measures``) carried onto a rigid skeleton of HumanML3D's 22 joints (the clip's
humanoid roles give each joint its rotation and where it sits), with and without 1 % noise on
every bone's length every frame; the written BVH is read back and FK'd by
``tests/motion_measures`` (numpy and scipy only) and measured against them here.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mocap
from mocap.cli import sample_path
from mocap.humanoid import humanoid
from motion_measures import fk_full, leg_length, up_axis
from conftest import DATA, SHARED, cli

NAMES = ("pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle", "right_ankle",
         "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",
         "left_elbow", "right_elbow", "left_wrist", "right_wrist")  # the list
PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)  # SMPL's
ROLES = {"pelvis": "pelvis", "head": "head", "left_foot": "left_toe", "right_foot": "right_toe",
         **{f"{s}_{r}": f"{s}_{r}" for s in ("left", "right") for r in ("hip", "knee", "ankle", "wrist", "shoulder", "elbow")},
         "left_collar": "left_clavicle", "right_collar": "right_clavicle"}
WALK_NPY = DATA / "walk_humanml3d.npy"
CMU_METRES = 0.0254 / 0.45  # a CMU unit (the bundled walk's)
NOISE = 0.01  # of each bone's length, every frame
FLOOR = 1e-9  # radians a frame: turns this small are rounding


def sources(motion):
    """Each of the 22 joints' ``(rotation joint, position (F, 3))`` in ``motion``: the joint
    playing its role (``mocap.humanoid``), the spine's three at a third, two thirds and the whole
    of the clip's own spine from the pelvis to the chest (each turned as the bone it lies on), the
    neck the first joint above the chest (midway to the head, with the chest's rotation, where
    there is none)."""
    positions, _, world = fk_full(motion)
    body = humanoid(motion.skeleton)
    out = {name: (body.joints[role], positions[:, body.joints[role]]) for name, role in ROLES.items()}
    spine = body.path("pelvis", "chest")
    reach = np.concatenate([[0.0], np.cumsum(np.median(np.linalg.norm(np.diff(positions[:, spine], axis=1), axis=-1), axis=0))])
    for i in (1, 2, 3):  # a third, two thirds and all the way up the spine's length
        k = min(int(np.searchsorted(reach, i / 3 * reach[-1], side="right")) - 1, len(spine) - 2)
        share = (i / 3 * reach[-1] - reach[k]) / (reach[k + 1] - reach[k])
        point = positions[:, spine[k]] + share * (positions[:, spine[k + 1]] - positions[:, spine[k]])
        out[f"spine{i}"] = (spine[k] if i < 3 else spine[-1], point)
    neck = body.path("chest", "head")
    out["neck"] = (neck[1], positions[:, neck[1]]) if len(neck) > 2 else \
        (neck[0], 0.5 * (positions[:, neck[0]] + positions[:, neck[-1]]))
    return out, world


def rigid_positions(motion, noise=0.0, seed=27):
    """(F, 22, 3): the 22 joints FK'd on a rigid skeleton by ``motion``'s world rotations: each
    bone turned by its parent's rotation joint, its offset there the median of the clip's; with
    ``noise``, each bone's length scaled by ``1 + noise * N(0, 1)`` every frame."""
    found, world = sources(motion)
    rng = np.random.default_rng(seed)
    out = np.empty((motion.n_frames, len(NAMES), 3))
    out[:, 0] = found["pelvis"][1]
    for c, name in enumerate(NAMES[1:], 1):
        p = PARENTS[c]
        turn = Rotation.from_quat(world[:, found[NAMES[p]][0]])
        offset = np.median(turn.inv().apply(found[name][1] - found[NAMES[p]][1]), axis=0)
        scale = 1.0 + noise * rng.standard_normal(motion.n_frames)
        out[:, c] = out[:, p] + turn.apply(offset * scale[:, None])
    return out


def height(positions):
    """The standing body's height: 2.1 leg lengths (hip to ankle), of the 22 joints."""
    return 2.1 * leg_length(positions, 1, 4, 7)


def turn_rates(world, positions):
    """``(written, implied)`` (F - 1, 22) radians a frame: how fast each joint of the written clip
    turns in the world (``world`` (F, 22, 4) scalar-last), and what the input's bone directions
    imply: the fastest turning of the joint's bones (to each child) and of the lines between
    each two children and between each two grandchildren (the hips, the shoulders), or its
    parent's figure where that is more (a joint is carried by its parent)."""
    q = Rotation.from_quat(world.reshape(-1, 4)).as_quat().reshape(world.shape)
    written = np.empty((len(world) - 1, len(NAMES)))
    for j in range(len(NAMES)):
        written[:, j] = (Rotation.from_quat(q[1:, j]) * Rotation.from_quat(q[:-1, j]).inv()).magnitude()
    implied = np.zeros_like(written)
    for j in range(len(NAMES)):
        children = [c for c in range(len(NAMES)) if PARENTS[c] == j]
        below = [g for g in range(len(NAMES)) if PARENTS[g] in children]
        bones = [positions[:, c] - positions[:, j] for c in children]
        bones += [positions[:, a] - positions[:, b] for ends in (children, below) for a in ends for b in ends if a < b]
        for v in bones:
            cross = np.linalg.norm(np.cross(v[1:], v[:-1]), axis=-1)
            implied[:, j] = np.maximum(implied[:, j], np.arctan2(cross, np.einsum("fi,fi->f", v[1:], v[:-1])))
        if PARENTS[j] >= 0:
            implied[:, j] = np.maximum(implied[:, j], implied[:, PARENTS[j]])
    return written, implied


def measure(positions, written):
    """``(mean of the farthest joint's error, its worst, worst turn-rate excess)`` of the clip at
    ``written`` against ``positions`` (F, 22, 3): errors as shares of the height; the excess the
    largest ``written / implied`` turn rate over frames and joints (``turn_rates``)."""
    motion = mocap.load(written)
    fk_pos, _, world = fk_full(motion)
    names = list(motion.skeleton.names)
    order = [names.index(n) for n in NAMES]
    errors = np.linalg.norm(fk_pos[:, order] - positions, axis=-1).max(axis=1) / height(positions)
    fast, slow = turn_rates(world[:, order], positions)
    return errors.mean(), errors.max(), float(((fast - FLOOR) / np.maximum(slow, FLOOR)).max())


def convert(capsys, tmp_path, positions, *flags):
    """Write ``positions`` to a .npy and run ``mocap from-positions`` on it: the BVH's path."""
    np.save(tmp_path / "in.npy", positions)
    status, err = cli(capsys, "from-positions", tmp_path / "in.npy", "-o", tmp_path / "out.bvh", *flags)
    assert status == 0 and not err, err
    return tmp_path / "out.bvh"


@pytest.mark.parametrize("noise", [0.0, NOISE], ids=["rigid", "noisy"])
def test_positions_come_back_as_they_were(clip, noise, tmp_path, capsys):
    """Every joint of the written clip where the input has it (0.1 % of the height, every frame;
    2 % with 1 % bone-length noise), on every real clip (the bundled walk without the corpus), Y-up
    and Z-up, each at its own rate; no joint turning faster than 2.5x its bones imply."""
    positions = rigid_positions(clip, noise)
    up = "yz"[up_axis(positions, NAMES, {"head": 15, "left": {"ankle": 7, "toe": 10}, "right": {"ankle": 8, "toe": 11}})[0] - 1]
    written = convert(capsys, tmp_path, positions, "--fps", 1 / clip.frame_time, "--up", up)
    mean, worst, excess = measure(positions, written)
    if noise:
        assert mean <= 0.02, (mean, worst)
    else:
        assert worst <= 1e-3, (mean, worst)
    assert excess <= 2.5, excess
    assert mocap.load(written).frame_time == pytest.approx(clip.frame_time, rel=1e-12)


def test_the_up_axis_is_detected_and_up_overrides(tmp_path, capsys):
    """The bundled walk's 22 joints Y-up, and turned a quarter about X (Y onto Z) Z-up: without
    ``--up`` the written rest pose stands along the axis the head rises along (the neck and head
    OFFSETs), with ``--up`` along the one given; the joints come back (1e-9 of the height) either
    way."""
    y_up = rigid_positions(mocap.load(sample_path()))[::6]
    z_up = y_up @ np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # (x, y, z) -> (x, -z, y)
    for positions, axis in ((y_up, "y"), (z_up, "z")):
        for flags, stands in (((), axis), (("--up", "yz"[axis == "y"]), "yz"[axis == "y"])):
            written = convert(capsys, tmp_path, positions, *flags)
            sk = mocap.load(written).skeleton
            names = list(sk.names)
            assert np.argmax(sk.offsets[names.index("neck")] + sk.offsets[names.index("head")]) == "xyz".index(stands)
            assert measure(positions, written)[1] <= 1e-9


def test_the_skeleton_is_humanml3ds():
    """22 joints named as the issue lists them, with SMPL's parents, whatever the file order."""
    from mocap.toolkit.from_positions import HUMANML3D, humanml3d

    assert HUMANML3D == NAMES
    for up in ("y", "z"):
        sk = humanml3d(up)
        names = list(sk.names)
        assert [n for n, e in zip(names, sk.end_site) if not e] != list(NAMES)  # (depth first: the order differs)
        assert sorted(n for n, e in zip(names, sk.end_site) if not e) == sorted(NAMES)
        assert [names[p] if p >= 0 else None for p in sk.parents[[names.index(n) for n in NAMES]]] == \
            [NAMES[p] if p >= 0 else None for p in PARENTS]
        head = sk.offsets[names.index("neck")] + sk.offsets[names.index("head")]
        assert np.argmax(head) == "xyz".index(up)  # standing along up


def test_a_template_gives_any_layout(walk, tmp_path, capsys):
    """The bundled walk's skeleton as the template: its own joints' positions come back (1e-9 of
    the height), on its names (End Sites included) and channels."""
    positions, _, _ = fk_full(walk)
    joints = ~walk.skeleton.end_site
    written = convert(capsys, tmp_path, positions[:, joints], "--skeleton", sample_path(), "--fps", 120)
    out = mocap.load(written)
    assert out.skeleton.names == walk.skeleton.names
    np.testing.assert_array_equal(out.skeleton.rot_axes, walk.skeleton.rot_axes)
    fk_pos, _, _ = fk_full(out)
    h = 2.1 * leg_length(positions, *(walk.skeleton.names.index(n) for n in ("LeftUpLeg", "LeftLeg", "LeftFoot")))
    assert np.abs(fk_pos[:, joints] - positions[:, joints]).max() <= 1e-9 * h  # (End Sites are not given: they follow)


@pytest.mark.parametrize("name", ["bandai1_walk_normal_001.bvh", "bandai2_walk_active_013.bvh", "bandai1_kick_normal_001.bvh"])
def test_a_template_whose_joints_all_have_position_channels(name, tmp_path, capsys):
    """Bandai's skeleton: every joint has six channels, and its ``joint_Root`` stays at the origin
    while its Hips travel (their position channels). The Hips got their OFFSET in every frame
    and ``joint_Root`` turned to aim at them: 189 cm off on the walk (260 on the other, 21 on the
    kick) while the command said nothing. Each joint's place in its parent's frame now goes in
    its position channels: the positions come back (1e-9 of the height), ``joint_Root`` still."""
    path = SHARED / name
    if not path.exists():
        pytest.skip(f"{path} is absent (the shared corpus)")
    clip = mocap.load(path)
    positions, _, _ = fk_full(clip)
    joints = ~clip.skeleton.end_site
    written = convert(capsys, tmp_path, positions[:, joints], "--skeleton", path, "--fps", 30)
    out = mocap.load(written)
    fk_pos, _, _ = fk_full(out)
    h = 2.1 * leg_length(positions, *(clip.skeleton.names.index(n) for n in ("UpperLeg_L", "LowerLeg_L", "Foot_L")))
    assert np.abs(fk_pos[:, joints] - positions[:, joints]).max() <= 1e-9 * h
    root = out.skeleton.rot_cols[0]
    assert np.abs(out.channels[:, root]).max() < 1e-9  # (as the capture has it)


def test_the_shipped_walk_is_the_bundled_walk():
    """``tests/data/walk_humanml3d.npy`` (the README's) is the bundled walk's 22 joints made here,
    at HumanML3D's 20 fps, in metres: every sixth frame of the 120 fps clip."""
    walk = mocap.load(sample_path())
    made = rigid_positions(walk)[::6] * CMU_METRES
    shipped = np.load(WALK_NPY)
    assert shipped.dtype == np.float32 and shipped.shape == made.shape
    np.testing.assert_allclose(shipped, made, atol=1e-6)


def test_batch_converts_a_folder_of_npy(tmp_path, capsys):
    """``mocap batch from-positions`` takes the .npy files of a folder (its BVH files left
    alone) and writes what the one-file command writes."""
    folder = tmp_path / "in"
    folder.mkdir()
    data = np.load(WALK_NPY)
    np.save(folder / "a.npy", data)
    np.save(folder / "b.npy", data[::2])
    (folder / "c.bvh").write_bytes(sample_path().read_bytes())
    status, err = cli(capsys, "batch", "from-positions", folder, "-o", tmp_path / "out")
    assert status == 0, err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.bvh", "b.bvh", "manifest.jsonl"]
    assert cli(capsys, "from-positions", folder / "a.npy", "-o", tmp_path / "a.bvh")[0] == 0
    assert (tmp_path / "a.bvh").read_bytes() == (tmp_path / "out" / "a.bvh").read_bytes()
    assert mocap.load(tmp_path / "out" / "b.bvh").n_frames == (len(data) + 1) // 2


def _npz(path):
    with open(path, "wb") as f:  # (an .npz under a .npy's name)
        np.savez(f, positions=np.zeros((2, 22, 3)))


BAD = {
    "joints": (lambda p: np.save(p, np.zeros((5, 21, 3))), "21 joints; humanml3d has 22 (pelvis, left_hip"),
    "shape": (lambda p: np.save(p, np.zeros((5, 66))), "shape (5, 66); expected (frames, joints, 3)"),
    "empty": (lambda p: np.save(p, np.zeros((0, 22, 3))), "at least one frame"),
    "nan": (lambda p: np.save(p, np.full((3, 22, 3), np.nan)), "198 values are NaN, infinite or beyond"),
    "huge": (lambda p: np.save(p, np.full((1, 22, 3), 1e300)), "66 values are NaN, infinite or beyond"),
    "text": (lambda p: np.save(p, np.full((1, 22, 3), "a")), "<U1 values; expected real numbers"),
    "pickle": (lambda p: np.save(p, np.array([{}, None], object)), "not a .npy array of numbers"),
    "npz": (_npz, "an .npz archive"),
    "garbage": (lambda p: p.write_bytes(b"\x93NUMPY garbage"), "not a .npy array of numbers"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_positions_get_one_line(case, tmp_path, capsys):
    make, words = BAD[case]
    make(tmp_path / "in.npy")
    status, err = cli(capsys, "from-positions", tmp_path / "in.npy", "-o", tmp_path / "out.bvh")
    assert status == 1 and err.startswith("mocap: error: ") and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "out.bvh").exists()


@pytest.mark.parametrize("flags, words", [(["--fps", "0"], "--fps must be above 0"),
                                          (["--skeleton", sample_path(), "--up", "z"], "--up is for --skeleton humanml3d"),
                                          (["-o", "out.npy"], "-o must end in .bvh")])
def test_bad_options_are_usage_errors(flags, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["from-positions", WALK_NPY, *(["-o", "out.bvh"] if "-o" not in flags else []), *flags]
    status, err = cli(capsys, *argv)
    assert status == 2 and words in err, err


def test_a_large_file_is_refused_unread(tmp_path, capsys, monkeypatch):
    from mocap.ops import positions

    monkeypatch.setattr(positions, "NPY_BYTES", 1000)
    status, err = cli(capsys, "from-positions", WALK_NPY, "-o", tmp_path / "out.bvh")
    assert status == 1 and "joint positions are read up to 1,000" in err, err


def test_a_fifo_is_refused(tmp_path, capsys):
    import os

    os.mkfifo(tmp_path / "in.npy")
    status, err = cli(capsys, "from-positions", tmp_path / "in.npy", "-o", tmp_path / "out.bvh")
    assert status == 1 and "not a regular file" in err, err


def test_a_template_of_the_wrong_joint_count(tmp_path, capsys):
    status, err = cli(capsys, "from-positions", WALK_NPY, "-o", tmp_path / "out.bvh", "--skeleton", sample_path())
    assert status == 1 and "22 joints;" in err and "has 31 (Hips, LHipJoint" in err, err
