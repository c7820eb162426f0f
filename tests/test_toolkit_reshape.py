"""trim, resample, mirror and root-motion (issue 27), measured on the files they write by this
file's own means: forward kinematics with scipy (``tests/motion_measures.py``), joints found by
name, the up axis from the head over the feet, "the height" 2.1x the hip-to-ankle leg. Over the
bundled walk, ``tests/data`` and, where present, the shared corpus (Y-up and Z-up, CMU, Bandai,
PyMO, pybvh, assimp skeletons)."""

import json
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motion_measures as mm
from conftest import CLIPS, cli, load_quiet
from mocap import ops
from mocap.batch import batch
from mocap.cli import sample_path

pytestmark = pytest.mark.filterwarnings("ignore::mocap.bvh_reader.BVHWarning")
BY_NAME = {p.stem: p for p in CLIPS}
AT_120 = [p for p in CLIPS if abs(load_quiet(p).frame_time * 120 - 1) < 1e-4]


def _clip(path):
    """``(motion, positions (F, J, 3), table, up, height)`` of a clip, all by this file's means."""
    motion = load_quiet(path)
    pos, _ = mm.fk(motion)
    table = mm.humanoid_table(motion.skeleton.names)
    up = mm.up_axis(pos, motion.skeleton.names, table)
    left = table["left"]
    return motion, pos, table, up, 2.1 * mm.leg_length(pos, left["hip"], left["knee"], left["ankle"])


def _other_side(name):
    """The name of a joint's counterpart by the corpus's spellings (itself on the centre line)."""
    for a, b in (("Left", "Right"), ("Right", "Left")):
        if a in name:
            return name.replace(a, b)
    swap = {"L": "R", "R": "L", "l": "r", "r": "l"}
    if re.fullmatch(r"[LR][A-Z].*|[lr]hand", name):
        return swap[name[0]] + name[1:]
    if re.fullmatch(r".*_[LR]", name):
        return name[:-1] + swap[name[-1]]
    return name


def _counterparts(names):
    """(J,) the index of each joint's counterpart (End Sites by their parent's: ``X{end}``)."""
    index = {n: i for i, n in enumerate(names)}
    out = []
    for n in names:
        joint, brace, end = n.partition("{")
        other = _other_side(joint) + brace + end
        out.append(index[other] if other in index else index[n])
    return np.array(out)


def measure_trim(path, folder):
    """``{"rows", "differing_values"}``: frames [N/4, 3N/4) trimmed, read back, against the
    source's rows bit for bit (-0 is not 0)."""
    source = load_quiet(path)
    n = source.n_frames
    a, b = n // 4, max(n // 4 + 1, 3 * n // 4)
    ops.trim(path, folder / "t.bvh", frames=slice(a, b))
    out = load_quiet(folder / "t.bvh")
    assert out.channels.shape == (b - a, source.channels.shape[1]) and out.frame_time_text == source.frame_time_text
    return {"rows": b - a, "differing_values": int((out.channels.view(np.int64) != source.channels[a:b].view(np.int64)).sum())}


def measure_resample_30(path, folder):
    """``{"fk_error"}``: 120 -> 30 fps, the largest joint distance (of the height) to the source's
    every fourth frame."""
    source, pos, _, _, height = _clip(path)
    ops.resample(path, folder / "r.bvh", fps=30)
    out = load_quiet(folder / "r.bvh")
    assert out.n_frames == len(range(0, source.n_frames, 4)) and out.frame_time == 1 / 30
    return {"fk_error": float(np.abs(mm.fk(out)[0] - pos[::4]).max() / height)}


def _resampled(path, folder, fps):
    """``(source, its positions, its local rotations, height, the clip at fps read back, its
    positions, at (F',) where each frame falls in the source's, in frames, the source frame
    before)``, the frame count and time checked."""
    source, pos, _, _, height = _clip(path)
    ops.resample(path, folder / "r.bvh", fps=fps)
    out = load_quiet(folder / "r.bvh")
    n, ft = source.n_frames, source.frame_time
    assert out.n_frames == int(np.floor((n - 1) * ft * fps)) + 1 and out.frame_time == 1 / fps
    at = np.arange(out.n_frames) / fps / ft
    return source, pos, mm.fk(source)[1], height, out, mm.fk(out)[0], at, np.minimum(np.floor(at + 1e-9).astype(int), n - 2)


GLITCH_DEG = 30.0  # a joint turning more than this between two frames at 120 fps (3,600 degrees/s) is a capture glitch


def measure_resample_97(path, folder):
    """``{"off_path", "glitch_share"}`` at 97 fps: the largest distance (of the height) of a joint
    from the segment between its two neighbouring source frames' positions, but where a joint
    above it turns more than ``GLITCH_DEG`` between those frames (CMU's thumbs flipping, a
    wrist's jump: interpolated rotations sweep an arc that far from the segment), and the share
    of joint positions so left out."""
    source, pos, local, height, out, got, at, lo = _resampled(path, folder, 97)
    a, d = pos[lo], pos[lo + 1] - pos[lo]
    t = np.clip(np.einsum("fji,fji->fj", got - a, d) / np.maximum(np.einsum("fji,fji->fj", d, d), 1e-300), 0, 1)
    off_path = np.linalg.norm(got - a - t[..., None] * d, axis=-1)
    flip = np.abs(np.einsum("fji,fji->fj", local[1:], local[:-1]))[lo] < np.cos(np.radians(GLITCH_DEG) / 2)
    below = np.zeros_like(flip)
    for j, p in enumerate(source.skeleton.parents):
        if p >= 0:
            below[:, j] = below[:, p] | flip[:, p]
    return {"off_path": float(off_path[~below].max() / height), "glitch_share": float(below.mean())}


def measure_slerp(path, folder):
    """``{"slerp_error"}`` at 97 fps: the largest joint distance (of the height) to the FK of each
    joint's local rotation slerped between the neighbouring source frames (scipy's), local
    translations linear (this file's FK)."""
    source, pos, local, height, out, got, at, lo = _resampled(path, folder, 97)
    w = (at - lo)[:, None]
    r0, r1 = (Rotation.from_quat(q.reshape(-1, 4)) for q in (local[lo], local[lo + 1]))
    turned = r0 * Rotation.from_rotvec((r0.inv() * r1).as_rotvec() * np.repeat(w, local.shape[1], axis=0))
    offsets = mm.local_offsets(source)
    moved = offsets[lo] * (1 - w[..., None]) + offsets[lo + 1] * w[..., None]
    want = _fk(source.skeleton.parents, turned.as_quat().reshape(local[lo].shape), moved)
    return {"slerp_error": float(np.abs(got - want).max() / height)}


def _fk(parents, local, offsets):
    """(F, J, 3) world positions from local quaternions (F, J, 4) scalar-last and translations."""
    pos, world = np.zeros(offsets.shape), [None] * len(parents)
    for j, p in enumerate(parents):
        r = Rotation.from_quat(local[:, j])
        world[j] = r if p < 0 else world[p] * r
        pos[:, j] = offsets[:, j] if p < 0 else pos[:, p] + world[p].apply(offsets[:, j])
    return pos


def measure_mirror(path, folder):
    """``{"pairs", "reflected_error", "twice_error"}``: mirrored, each joint's largest distance
    (of the height) from its counterpart's source position reflected across the issue's plane
    (vertical, through the root in frame 0, its normal the hips' left-right line in frame 0
    across the ground); mirrored twice, from its own source position."""
    source, pos, table, up, height = _clip(path)
    ops.mirror(path, folder / "m.bvh")
    ops.mirror(folder / "m.bvh", folder / "mm.bvh")
    once, twice = (mm.fk(load_quiet(folder / f))[0] for f in ("m.bvh", "mm.bvh"))
    across = mm.horizontal(pos[0, table["left"]["hip"]] - pos[0, table["right"]["hip"]], up)
    origin, normal = pos[0, 0], across / np.linalg.norm(across)
    pair = _counterparts(source.skeleton.names)
    reflected = pos[:, pair] - 2 * ((pos[:, pair] - origin) @ normal)[..., None] * normal
    return {"pairs": int((pair != np.arange(len(pair))).sum() // 2), "reflected_error": float(np.abs(once - reflected).max() / height),
            "twice_error": float(np.abs(twice - pos).max() / height)}


def _floor(source, pos, table, up):
    """The 2nd percentile over frames of the lowest point of the feet (ankles and below)."""
    parents = source.skeleton.parents
    return np.percentile(np.minimum(*(mm.lowest_foot_points(pos, parents, table[s]["ankle"], up) for s in ("left", "right"))), 2)


def measure_root_bone(path, folder):
    """``{"joints_error", "root_rise", "root_off_floor", "root_off_hips"}`` with --root-bone, of
    the height: every original joint's largest distance from its source position; the new
    root's range of heights, its height's distance from the floor (``_floor``), its largest
    distance across the ground from the hips."""
    source, pos, table, up, height = _clip(path)
    ops.root_motion(path, folder / "r.bvh", root_bone=True)
    out = load_quiet(folder / "r.bvh")
    got, _ = mm.fk(out)
    names = out.skeleton.names
    assert out.skeleton.parents[0] == -1 and (out.skeleton.parents[1:] >= 0).all()
    root, hips = got[:, 0], pos[:, table["hips"]]
    return {"joints_error": float(np.abs(got[:, [names.index(n) for n in source.skeleton.names]] - pos).max() / height),
            "root_rise": float(np.ptp(mm.heights(root, up)) / height),
            "root_off_floor": float(abs(mm.heights(root[0], up) - _floor(source, pos, table, up)) / height),
            "root_off_hips": float(np.linalg.norm(mm.horizontal(root - hips, up), axis=1).max() / height)}


def measure_in_place(path, folder):
    """``{"hips_drift", "turn_off_up", "rebuild_error", "skate_ratio"}`` with --in-place --path:
    the hips' largest distance across the ground from where they start (of the height); the
    headings' largest rotation vector component across the ground (radians); the path applied
    to the in-place clip (``p + q x``) against the source, the largest joint distance (of the
    height); the rebuilt feet's pivot skate over the source's (the worse foot, in the source's
    contacts)."""
    source, pos, table, up, height = _clip(path)
    ops.root_motion(path, folder / "p.bvh", folder / "p.npz", in_place=True)
    got, _ = mm.fk(load_quiet(folder / "p.bvh"))
    hips = mm.horizontal(got[:, table["hips"]], up)
    with np.load(folder / "p.npz") as z:
        where, heading, frame_time = z["positions"], z["headings"], float(z["frame_time"])
    n = source.n_frames
    assert where.shape == (n, 3) and heading.shape == (n, 4) and frame_time == source.frame_time
    turn = Rotation.from_quat(heading[:, [1, 2, 3, 0]])
    rebuilt = where[:, None] + np.einsum("fij,fkj->fki", turn.as_matrix(), got)
    floor, leg, ratios = _floor(source, pos, table, up), height / 2.1, []
    for side in ("left", "right"):
        ankle, toe = table[side]["ankle"], table[side]["toe"]
        mask = mm.contacts(pos[:, ankle], frame_time, leg, up, floor) | mm.contacts(pos[:, toe], frame_time, leg, up, floor)
        before, after = (mm.foot_measures(p[:, ankle], p[:, toe], frame_time, leg, up, floor, mask)["pivot_skate"]
                         for p in (pos, rebuilt))
        ratios.append(after / before if before else 1.0 + after)
    return {"hips_drift": float(np.linalg.norm(hips - hips[0], axis=1).max() / height),
            "turn_off_up": float(np.abs(mm.horizontal(turn.as_rotvec(), up)).max()),
            "rebuild_error": float(np.abs(rebuilt - pos).max() / height), "skate_ratio": float(max(ratios))}


EACH = pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)


@EACH
def test_trim_writes_the_rows_as_read(path, tmp_path):
    assert measure_trim(path, tmp_path)["differing_values"] == 0


@pytest.mark.parametrize("path", AT_120, ids=lambda p: p.stem)
def test_resample_120_to_30_takes_every_fourth_frame(path, tmp_path):
    assert measure_resample_30(path, tmp_path)["fk_error"] <= 1e-9


@pytest.mark.parametrize("path", AT_120, ids=lambda p: p.stem)
def test_resample_120_to_97_lies_between_the_source_frames(path, tmp_path):
    got = measure_resample_97(path, tmp_path)
    assert got["off_path"] <= 0.002 and got["glitch_share"] < 0.01, got


@EACH
def test_resample_to_97_slerps_each_joint(path, tmp_path):
    """Every clip (30 fps ones up, 100 and 120 down)."""
    assert measure_slerp(path, tmp_path)["slerp_error"] <= 1e-9


@EACH
def test_mirror_puts_each_left_joint_where_the_right_one_was_reflected(path, tmp_path):
    got = measure_mirror(path, tmp_path)
    assert got["pairs"] >= 4 and got["reflected_error"] <= 1e-6 and got["twice_error"] <= 1e-9, got


@EACH
def test_mirroring_twice_gives_back_the_skeleton_and_every_turn(path, tmp_path):
    """The mirror's mirror: the same OFFSETs and every joint's world rotation (not only where the
    joints are). CMU's shoulders, whose arms' OFFSETs differ left from right by 0.1 units, came
    back with their arms' OFFSETs turned 2 degrees and the shoulders 2.1 degrees turned (the way
    back chose another reflection for them than the way there)."""
    ops.mirror(path, tmp_path / "m.bvh")
    ops.mirror(tmp_path / "m.bvh", tmp_path / "mm.bvh")
    source, twice = load_quiet(path), load_quiet(tmp_path / "mm.bvh")
    scale = np.abs(source.skeleton.offsets).max()
    assert np.abs(twice.skeleton.offsets - source.skeleton.offsets).max() <= 1e-9 * scale
    (_, _, a), (_, _, b) = mm.fk_full(source), mm.fk_full(twice)
    assert np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0).max() <= 1e-12  # (the same turn, either sign)


@EACH
def test_a_mirrored_skeleton_is_its_own_where_it_is_symmetric(path, tmp_path):
    """Each OFFSET of the mirrored file is the source's own, or as far from it as the source's
    left and right differ: no farther than the joint's counterpart's OFFSET is, reflected along
    whichever coordinate axis takes it nearest (or a joint on the centre line's own, along any
    axis square to it). On Bandai's skeleton, whose frames are each bone's own, that is within
    the 0.04 units its legs differ by; the OFFSETs were flipped there (the hips below the root)."""
    source = load_quiet(path)
    ops.mirror(path, tmp_path / "m.bvh")
    out = load_quiet(tmp_path / "m.bvh").skeleton.offsets
    sk = source.skeleton
    pair = _counterparts(sk.names)
    own = sk.offsets
    theirs = own[pair]
    nearest = np.min([np.linalg.norm(theirs * np.where(np.arange(3) == a, -1.0, 1.0) - own, axis=1) for a in range(3)], axis=0)
    nearest[pair == np.arange(len(pair))] = 0.0  # (a centre joint: its own)
    nearest[sk.parents < 0] = 0.0
    assert (np.linalg.norm(out - own, axis=1) <= nearest + 1e-9 * np.abs(own).max()).all(), \
        [(sk.names[j], own[j], out[j]) for j in np.flatnonzero(np.linalg.norm(out - own, axis=1) > nearest + 1e-9)]


@EACH
def test_root_bone_carries_the_path_on_the_floor_under_the_hips(path, tmp_path):
    got = measure_root_bone(path, tmp_path)
    assert got["joints_error"] <= 1e-6 and max(got["root_rise"], got["root_off_floor"], got["root_off_hips"]) <= 1e-9, got


@EACH
def test_in_place_walks_on_the_spot_and_the_path_rebuilds_the_source(path, tmp_path):
    got = measure_in_place(path, tmp_path)
    assert got["hips_drift"] <= 0.05 and got["turn_off_up"] <= 1e-12 and got["rebuild_error"] <= 1e-6, got
    assert got["skate_ratio"] <= 1.5, got


def test_each_operation_runs_over_a_folder(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("cmu_12_01_walk", "pybvh_test3_fingers"):
        (folder / f"{name}.bvh").write_bytes(BY_NAME[name].read_bytes())
    runs = {"trim": {"frames": slice(10, 50)}, "resample": {"fps": 30.0}, "mirror": {}, "root-motion": {"in_place": True}}
    for operation, options in runs.items():
        rows = batch(operation, [str(folder)], tmp_path / operation, jobs=1, **options)
        assert [r["status"] for r in rows] == ["ok", "ok"], rows
        for name in ("cmu_12_01_walk", "pybvh_test3_fingers"):
            load_quiet(tmp_path / operation / f"{name}.bvh")
        if operation == "root-motion":
            assert sorted(p.name for p in (tmp_path / operation).glob("*.npz")) == \
                ["cmu_12_01_walk.path.npz", "pybvh_test3_fingers.path.npz"]
        manifest = [json.loads(line) for line in (tmp_path / operation / "manifest.jsonl").read_text().splitlines()]
        assert len(manifest) == 2


def test_bad_requests_are_one_line_errors(tmp_path, capsys):
    walk, out = sample_path(), tmp_path / "o.bvh"
    for argv, status, says in [
        (["trim", walk, "--frames", "100:900", "-o", out], 1, "0 <= A < B <= 524"),
        (["trim", walk, "--frames", "0:10:2", "-o", out], 2, "no step"),
        (["resample", walk, "--fps", "0", "-o", out], 1, "fps must lie in"),
        (["root-motion", walk, "-o", out], 2, "--root-bone --in-place is required"),
        (["root-motion", walk, "--in-place", "--path", tmp_path / "p.json", "-o", out], 2, "--path must end in .npz"),
        (["mirror", walk, "-o", walk], 1, "input"),
    ]:
        code, err = cli(capsys, *argv)
        assert code == status and says in err.splitlines()[-1], (argv, err)
    assert not out.exists()
