"""Bodies keep out of themselves and of the obstacles, judged by FK of the written file with
``tests/motion_measures.py``'s own segment distances (no solver code), against the source's own."""

import numpy as np
import pytest

import motion_measures as mm
from conftest import SHARED, load_quiet
from mocap.cli import main, sample_path
from mocap.edit import PlantFeet, Reach, collide, edit
from mocap.kernels import collide as kernels
from mocap.scene import Box

RNG = np.random.default_rng(24)


def _written(motion, tmp_path, name="e.bvh"):
    import mocap

    mocap.save(motion, tmp_path / name)
    return load_quiet(tmp_path / name)


def _corpus(name):
    path = SHARED / name
    if not path.exists():
        pytest.skip(f"the corpus (../shared/data/bvh) is absent: no {name}")
    return path


class Body:
    """A clip's measures for staging an edit: FK, its name table, up vector, leg and floor."""

    def __init__(self, clip):
        self.clip = clip
        self.pos, _ = mm.fk(clip)
        self.table = mm.humanoid_table(clip.skeleton.names)
        axis, sign = mm.up_axis(self.pos[1:], clip.skeleton.names)
        self.up = np.zeros(3)
        self.up[axis] = sign
        t = self.table["left"]
        self.leg = mm.leg_length(self.pos, t["hip"], t["knee"], t["ankle"])
        feet = [self.table[s][k] for s in ("left", "right") for k in ("ankle", "toe")]
        self.floor = np.percentile(self.pos[1:, feet] @ self.up, 2)

    def flat(self, v):
        v = v - (v @ self.up) * self.up
        return v / np.linalg.norm(v)

    def left(self, frame):
        """(3,) the body's left across the ground at ``frame``."""
        return self.flat(self.pos[frame, self.table["left"]["hip"]] - self.pos[frame, self.table["right"]["hip"]])


def foot_over_box(clip, side, start, height=0.25):
    """A foot put up on a box beside its path (1 s from ``start``, 0.3 s eases), the other foot
    planted: ``(tasks, box, body)``. The box, ``height`` leg high, stands a quarter leg out from
    where the capture has the ankle mid-window; the ankle's target is its captured height above
    the box's top."""
    b = Body(clip)
    frames = int(round(1.0 / clip.frame_time))
    mid = start + frames // 2
    ankle = b.table[side]["ankle"]
    out = b.left(mid) * (1.0 if side == "left" else -1.0)
    forward = np.cross(out, b.up) * (1.0 if side == "left" else -1.0)
    center = b.pos[mid, ankle] - (b.pos[mid, ankle] @ b.up) * b.up + 0.25 * b.leg * out
    corners = np.array([center + i * 0.15 * b.leg * out + k * 0.2 * b.leg * forward for i in (-1, 1) for k in (-1, 1)])
    corners = np.concatenate([corners + b.floor * b.up, corners + (b.floor + height * b.leg) * b.up])
    box = Box("box", tuple(corners.min(0)), tuple(corners.max(0)))
    ankle_height = np.percentile(b.pos[1:, ankle] @ b.up, 2) - b.floor
    target = center + (b.floor + height * b.leg + ankle_height) * b.up
    other = "right" if side == "left" else "left"
    tasks = [PlantFeet(feet=(f"{other}_foot",)), Reach(f"{side}_foot", tuple(target), start, start + frames, ease_in=0.3, ease_out=0.3)]
    return tasks, box, b


def _depth(clip, box, leg):
    """(F,) the deepest point of either shin or foot inside ``box``, of the leg."""
    pos, _ = mm.fk(clip)
    table, parents = mm.humanoid_table(clip.skeleton.names), clip.skeleton.parents
    return np.max([mm.box_depth_of_chain(pos, mm.shin_and_foot(parents, table, s), box.lo, box.hi) for s in ("left", "right")],
                  axis=0) / leg


FOOT_ON_BOX = [("xia-cmuskel_neutral_01_walk.bvh", "right", 103), ("xia-cmuskel_neutral_01_walk.bvh", "left", 103),
               ("cmu_12_01_walk.bvh", "right", 202), ("cmu_12_01_walk.bvh", "left", 202),
               ("pymo_av-8walk-meredith-hvha-rep1.bvh", "left", 850),
               ("pymo_av-8walk-meredith-hvha-rep1.bvh", "right", 850), ("bandai1_walk_normal_001.bvh", "right", 82),
               ("bandai1_walk_normal_001.bvh", "left", 82)]


@pytest.mark.parametrize("name, side, start", FOOT_ON_BOX, ids=lambda v: str(v).split("_")[0])
def test_a_foot_goes_onto_a_box_and_off_it_without_going_into_it(name, side, start, tmp_path):
    """The issue's bar: no point of a shin or foot more than 1 % of the leg inside the box, on
    the way up, on it and on the way off (the capture never enters it)."""
    clip = load_quiet(sample_path() if name == "cmu_12_01_walk.bvh" else _corpus(name))
    tasks, box, body = foot_over_box(clip, side, start)
    assert _depth(clip, box, body.leg).max() == 0.0
    through = _written(edit(clip, tasks)[0], tmp_path, "through.bvh")  # the same reach not told of the box
    assert _depth(through, box, body.leg).max() > 0.03
    edited, report = edit(clip, tasks, obstacles=[box])
    depth = _depth(_written(edited, tmp_path), box, body.leg)
    assert depth.max() <= 0.01, (np.flatnonzero(depth > 0.01), depth.max())
    assert report["collisions"]["boxes"]["box"]["windows"] == []
    assert not [u for u in report["unmet"] if "into box" in u]  # (a hold short of its goal is reported too, apart)


# A box where the capture walks through it: solid for the whole clip all the same.

ISSUE_BOX = ((-5.0, 0.0, 21.0), (3.0, 4.0, 27.0))  # the review's box on the bundled walk (clip units, Y up)


def box_in_the_path(clip, side, height=0.2, half=0.2):
    """A box ``height`` leg high and ``2 half`` leg square around where the capture stands on a
    foot mid-clip (the middle of its middle long contact), and that foot's ankle put onto its top
    over the 0.5 s before, default eases: ``(box, reach, (start, stop) of that contact, source Clip)``."""
    src = mm.Clip(clip)
    spans = [(a + src.first, b + src.first) for a, b in mm.contact_spans(src.contact_masks()[side])]
    long = [(a, b) for a, b in spans if b - a >= 0.2 / src.frame_time and a > 0.3 / src.frame_time] or spans
    a, b = long[len(long) // 2]
    axis, sign = src.up
    up = np.zeros(3)
    up[axis] = sign
    ankle = src.table[side]["ankle"]
    mid = src.positions[(a + b) // 2, ankle]
    flat = mid - (mid @ up) * up
    lo, hi = flat - half * src.leg, flat + half * src.leg
    lo[axis], hi[axis] = sorted((sign * (src.floor - 0.05 * src.leg), sign * (src.floor + height * src.leg)))
    target = flat + (src.floor + (height + 0.02) * src.leg + mid @ up - src.floor) * up
    frames = int(round(0.5 / src.frame_time))
    start = max(a - frames // 2, src.first + 1)
    return Box("box", tuple(lo), tuple(hi)), Reach(f"{side}_foot", tuple(target), start, min(start + frames, len(src.positions))), (a, b), src


def _on_the_box(src, written, box, reach, contact, side):
    """Both legs' deepest point in ``box`` (F,) of the leg, by FK of the ``written`` Clip, and over
    the capture's ``contact`` frames after the reach: how far the foot's lowest point is from the
    top (of the leg, (N,)) and how far its ankle slides across the ground (of the leg)."""
    lo, hi = np.asarray(box.lo), np.asarray(box.hi)
    depth = np.max([mm.box_depth(*written.leg_segments(s), lo, hi).max(1) for s in ("left", "right")], axis=0) / src.leg
    after = np.arange(reach.stop, contact[1])
    top = mm.heights(np.array(hi if src.up[1] > 0 else lo), src.up)
    ankle = written.positions[after, src.table[side]["ankle"]]
    across = np.delete(ankle, src.up[0], axis=1)
    return depth, (written.lowest(side)[after] - top) / src.leg, np.linalg.norm(across - across[0], axis=1).max() / src.leg


def _judge_box_in_the_path(clip, box, reach, contact, src, side, tmp_path):
    src_depth = np.max([mm.box_depth(*src.leg_segments(s), np.asarray(box.lo), np.asarray(box.hi)).max(1) for s in ("left", "right")],
                       axis=0) / src.leg
    assert src_depth.max() > 0.1  # the capture walks through the box
    edited, report = edit(clip, [PlantFeet(), reach], obstacles=[box])
    written = mm.Clip(_written(edited, tmp_path), ref=src)
    depth, over, slide = _on_the_box(src, written, box, reach, contact, side)
    assert depth.max() <= 0.01, (np.flatnonzero(depth > 0.01), depth.max())
    assert not [u for u in report["unmet"] if "into box" in u]  # (a hold short of its goal is reported too, apart)
    assert np.all(np.abs(over) <= 0.02), over  # stands on the top, not on the floor inside it
    src_across = np.delete(src.positions[reach.stop:contact[1], src.table[side]["ankle"]], src.up[0], axis=1)
    assert slide <= np.linalg.norm(src_across - src_across[0], axis=1).max() / src.leg + 0.01  # held where it lands
    bars = mm.acceptance(src, written, boxes=[(box.lo, box.hi)])
    failing = {k: v["text"] for k, v in bars.items() if not v["ok"] and k != "soles"}  # (soles: the floor, not the box's top)
    assert not failing, failing


def test_the_issue_box_on_the_bundled_walk_keeps_both_feet_out_and_the_right_on_top(tmp_path):
    """The review's case: the capture's right foot stands in the box over [311, 433) and its left
    swings through it; the right ankle is put onto the top over [330, 380), feet planted. No
    point of a shin or foot more than 1 % of the leg in the box in any frame (the capture's own
    presence excuses nothing), the right foot standing on the top where it lands after the reach
    (the review saw it sink to the floor on the ease-out), every other bar kept."""
    clip = load_quiet(sample_path())
    src = mm.Clip(clip)
    box = Box("box", *ISSUE_BOX)
    reach = Reach("right_foot", (-1.0, 5.5, 24.5), 330, 380)
    contact = next((a + src.first, b + src.first) for a, b in mm.contact_spans(src.contact_masks()["right"]) if a + src.first <= 380 < b + src.first)
    _judge_box_in_the_path(clip, box, reach, contact, src, "right", tmp_path)


BOX_IN_THE_PATH = [("xia-cmuskel_neutral_01_walk.bvh", "left"), ("bandai1_walk_normal_001.bvh", "right"),
                   ("pymo_av-8walk-meredith-hvha-rep1.bvh", "right"), ("pybvh_test3_fingers.bvh", "left")]


@pytest.mark.parametrize("name, side", BOX_IN_THE_PATH, ids=lambda v: str(v).split("_")[0])
def test_a_box_where_the_capture_stands_is_stood_on(name, side, tmp_path):
    """A box where the capture stands on a foot (a walk steps into it; PyMO's walk; Bandai's in
    centimetres at 30 fps; a Z-up standing clip with fingers): the foot put onto its top keeps both
    legs out of it in every frame and stands on the top, held, after the reach."""
    clip = load_quiet(_corpus(name))
    box, reach, contact, src = box_in_the_path(clip, side)
    _judge_box_in_the_path(clip, box, reach, contact, src, side, tmp_path)


def test_a_foot_in_a_box_the_capture_is_in_too_is_reported(monkeypatch):
    """Without the push out of boxes, the bundled walk's feet stay where the capture has them, in
    the box: the report counts it (the capture walking through a box excuses nothing)."""
    clip = load_quiet(sample_path())
    monkeypatch.setattr(collide, "_out_of_boxes", lambda *a: None)
    _, report = edit(clip, [PlantFeet(), Reach("right_foot", (-1.0, 5.5, 24.5), 330, 380)], obstacles=[Box("box", *ISSUE_BOX)])
    windows = report["collisions"]["boxes"]["box"]["windows"]
    assert any(a <= 400 < b for a, b in windows) and [u for u in report["unmet"] if "into box 'box'" in u]


def test_a_slowed_push_changes_at_most_its_rate_and_never_falls_short():
    from mocap.edit.collide import _slowed

    need = np.zeros((50, 6))
    need[20:24, 3] = [0.3, 0.1, 0.25, 0.05]
    out = _slowed(need, 0.02)
    assert np.all(out >= need) and np.abs(np.diff(out, axis=0)).max() <= 0.02 + 1e-12
    assert out[0, 3] == 0.0 and out[:, [0, 1, 2, 4, 5]].max() == 0.0


def _far_reach(clip, window, direction):
    """The left hand 2.5 arms from the shoulder mid-window, ``direction`` ``"out"`` (to the left)
    or ``"across"`` (to the right), 0.3 s eases."""
    b = Body(clip)
    mid = (window[0] + window[1]) // 2
    wrist = b.table["left"]["wrist"]
    elbow = clip.skeleton.parents[wrist]
    shoulder = clip.skeleton.parents[elbow]
    arm = np.linalg.norm(b.pos[mid, wrist] - b.pos[mid, elbow]) + np.linalg.norm(b.pos[mid, elbow] - b.pos[mid, shoulder])
    side = b.left(mid) * (1.0 if direction == "out" else -1.0)
    return Reach("left_hand", tuple(b.pos[mid, shoulder] + 2.5 * arm * side), *window, ease_in=0.3, ease_out=0.3), b


FAR = [("xia-cmuskel_neutral_01_walk.bvh", (150, 270), "out"), ("xia-cmuskel_neutral_01_walk.bvh", (103, 223), "across"),
       ("xia-cmuskel_neutral_01_walk.bvh", (103, 223), "out"), ("cmu_12_01_walk.bvh", (202, 322), "across"),
       ("cmu_12_01_walk.bvh", (97, 217), "out"), ("pymo_av-8walk-meredith-hvha-rep1.bvh", (684, 804), "out")]


@pytest.mark.parametrize("name, window, direction", FAR, ids=lambda v: str(v).split("_")[0])
def test_a_far_reach_keeps_the_legs_apart(name, window, direction, tmp_path):
    """The carried pelvis takes the swing foot with it; the shins stay no closer than half the
    capture's closest (before, they passed through each other: 0.001 to 0.04 leg apart)."""
    clip = load_quiet(sample_path() if name == "cmu_12_01_walk.bvh" else _corpus(name))
    task, body = _far_reach(clip, window, direction)
    edited, report = edit(clip, [task])
    moving = slice(1, None) if mm.is_tpose_frame0(clip) else slice(None)
    before = mm.shin_gap(body.pos[moving], body.table).min()
    after = mm.shin_gap(mm.fk(_written(edited, tmp_path))[0][moving], body.table)
    assert after.min() >= 0.5 * before, (after.min() / body.leg, before / body.leg, np.flatnonzero(after < 0.5 * before))
    assert report["collisions"]["shins"]["windows"] == []


def carry(clip, window, width=0.2, ahead=0.25):
    """Both hands on the sides of a box ``width`` leg wide carried in front of the chest (its
    middle ``ahead`` leg in front of the shoulders and 0.3 leg below them), the feet planted."""
    b = Body(clip)
    frames = np.arange(*window)
    t = b.table
    shoulders = [clip.skeleton.parents[clip.skeleton.parents[t[s]["wrist"]]] for s in ("left", "right")]
    left = np.array([b.left(f) for f in frames])
    middle = b.pos[frames][:, shoulders].mean(1) + ahead * b.leg * np.cross(left, b.up) - 0.3 * b.leg * b.up
    half = 0.5 * width * b.leg * left
    return [PlantFeet(), Reach("left_hand", middle + half, *window), Reach("right_hand", middle - half, *window)], b


@pytest.mark.parametrize("name", ["bandai1_walk_normal_001.bvh", "cmu_12_01_walk.bvh"], ids=lambda v: v.split("_")[0])
@pytest.mark.parametrize("width, ahead", [(0.1, 0.2), (0.2, 0.25), (0.2, 0.3)])
def test_a_narrow_two_hand_carry_keeps_the_elbows_out_of_the_chest(name, width, ahead, tmp_path):
    """No hand or elbow within the torso (0.12 leg of its line), where the capture keeps them
    out of it; before, the elbows sank to 0.05-0.11 leg of the line."""
    clip = load_quiet(sample_path() if name == "cmu_12_01_walk.bvh" else _corpus(name))
    n = clip.n_frames
    frames = int(round(1.0 / clip.frame_time))
    window = (n // 2 - frames // 2, n // 2 - frames // 2 + frames)
    tasks, body = carry(clip, window, width, ahead)
    edited, report = edit(clip, tasks)
    pos = mm.fk(_written(edited, tmp_path))[0]
    for side in ("left", "right"):
        assert mm.torso_clearance(body.pos, clip.skeleton.parents, body.table, side)[1:].min() > 0.12 * body.leg
        near = mm.torso_clearance(pos, clip.skeleton.parents, body.table, side)
        assert near.min() >= 0.12 * body.leg * (1 - 1e-6), (side, near.min() / body.leg, np.flatnonzero(near < 0.12 * body.leg))
    assert not [u for u in report["unmet"] if "torso" in u]


# Each fault made once on purpose (the solver's avoidance switched off), and reported.

def test_a_foot_in_a_box_is_reported_with_its_frames(monkeypatch, tmp_path, capsys):
    walk = load_quiet(sample_path())
    tasks, box, body = foot_over_box(walk, "right", 202)
    monkeypatch.setattr(collide, "_out_of_boxes", lambda *a: None)
    _, report = edit(walk, tasks, obstacles=[box])
    entry = report["collisions"]["boxes"]["box"]
    assert entry["max_depth"] > 0.01 and entry["windows"] and [u for u in report["unmet"] if "into box 'box'" in u]
    script = tmp_path / "box.toml"
    lo, hi = (", ".join(f"{v:.6f}" for v in c) for c in (box.lo, box.hi))
    reach = tasks[1]
    script.write_text(f'[[obstacle]]\nname = "box"\nmin = [{lo}]\nmax = [{hi}]\n\n[[task]]\ntype = "plant_feet"\nfeet = ["left_foot"]\n\n'
                      f'[[task]]\ntype = "reach"\neffector = "right_foot"\ntarget = [{", ".join(f"{v:.6f}" for v in reach.target)}]\n'
                      f'frames = [{reach.start}, {reach.stop}]\nease_in = 0.3\nease_out = 0.3\n')
    out = tmp_path / "box.bvh"
    assert main(["edit", str(sample_path()), "--script", str(script), "-o", str(out), "--strict"]) == 1 and out.exists()
    assert "into box" in capsys.readouterr().out


def test_crossed_shins_are_reported_with_their_frames(monkeypatch):
    """The right foot sent across to where the left one is, the legs not kept apart."""
    walk = load_quiet(sample_path())
    b = Body(walk)
    left = b.pos[262, b.table["left"]["ankle"]]
    task = Reach("right_foot", tuple(left + 0.3 * b.leg * b.left(262)), 202, 322, ease_in=0.3, ease_out=0.3)
    monkeypatch.setattr(collide, "_apart", lambda *a: None)
    _, report = edit(walk, [task])
    shins = report["collisions"]["shins"]
    assert shins["closest"] < 0.5 * shins["source_closest"] and shins["windows"]
    assert all(202 <= a < b <= 322 for a, b in shins["windows"]) and [u for u in report["unmet"] if "shins" in u]


def test_an_elbow_in_the_chest_is_reported_with_its_frames(monkeypatch):
    walk = load_quiet(sample_path())
    n = walk.n_frames
    tasks, _ = carry(walk, (n // 2 - 60, n // 2 + 60), 0.1, 0.2)
    monkeypatch.setattr(collide, "torso_keep_out", lambda *a: None)
    monkeypatch.setattr(collide, "clear_arms", lambda *a: None)
    _, report = edit(walk, tasks)
    frames = report["collisions"]["left_arm_torso"]["windows"] + report["collisions"]["right_arm_torso"]["windows"]
    assert frames and [u for u in report["unmet"] if "torso" in u]


def test_unedited_frames_and_clean_edits_report_no_collisions():
    walk = load_quiet(sample_path())
    _, report = edit(walk, [PlantFeet(), Reach("left_hand", (5.5, 19.0, 13.0), 220, 300)])
    c = report["collisions"]
    assert not c["shins"]["windows"] and not c["left_arm_torso"]["windows"] and not c["right_arm_torso"]["windows"]
    assert not report["unmet"]


# The kernels against plain sampling, jitted and as Python.

@pytest.mark.parametrize("jitted", [True, False])
def test_segment_gaps_match_dense_sampling(jitted):
    run = kernels.segment_gaps if jitted else kernels.segment_gaps.py_func
    n = 400
    first, second = RNG.normal(size=(n, 2, 3)), RNG.normal(size=(n, 2, 3))
    second[:50, 1] = second[:50, 0]  # points
    second[50:100, 1] = second[50:100, 0] + 2.0 * (first[50:100, 1] - first[50:100, 0])  # parallel
    out = np.empty((n, 1))
    run(out, first, second, np.array([[0, 1, 0, 1]], np.int64))
    want = mm.segment_gap(first[:, 0], first[:, 1], second[:, 0], second[:, 1], samples=4001)
    assert np.all(out[:, 0] <= want + 1e-12) and np.allclose(out[:, 0], want, atol=2e-3)


@pytest.mark.parametrize("jitted", [True, False])
def test_a_hands_gap_is_numpys_point_line_distance_bit_for_bit(jitted):
    run = kernels._hand_gap if jitted else kernels._hand_gap.py_func
    n = 300
    positions = RNG.normal(size=(n + 5, 7, 3)) * RNG.uniform(0.01, 100.0, size=(n + 5, 1, 1))
    positions[:10, 2] = positions[:10, 0]  # the torso's line a point
    frames, points = np.sort(RNG.choice(n + 5, n, replace=False)), np.array([3, 5, 6])
    out = np.array([run(positions[f], points, 0, 1, 2) for f in frames])
    p = positions[frames]
    a, b = p[:, 0], 0.5 * (p[:, 1] + p[:, 2])
    t = np.clip(np.einsum("nki,ni->nk", p[:, points] - a[:, None], b - a) / np.maximum(np.einsum("ni,ni->n", b - a, b - a), 1e-300)[:, None],
                0.0, 1.0)
    want = np.linalg.norm(p[:, points] - (a[:, None] + t[..., None] * (b - a)[:, None]), axis=-1).min(1)
    assert np.array_equal(out, want)


@pytest.mark.parametrize("jitted", [True, False])
def test_chain_box_depth_is_exact_and_its_needs_clear_the_box(jitted):
    run = kernels.chain_box if jitted else kernels.chain_box.py_func
    n, lo, hi = 300, np.array([-1.0, 0.0, -0.5]), np.array([1.0, 0.8, 0.5])
    points = RNG.uniform(-1.5, 1.5, size=(n, 4, 3))
    points[:20, :2] = [[-3.0, 0.4, 0.0], [3.0, 0.4, 0.1]]  # through the box from side to side
    depth, need = np.empty(n), np.empty((n, 6))
    run(depth, need, points, lo, hi)
    want = mm.box_depth_of_chain(points, [0, 1, 2, 3], lo, hi, samples=20001)
    assert (depth > 0).sum() > n // 3 and np.all(depth >= want - 1e-12) and np.allclose(depth, want, atol=1e-3)
    one = np.empty((n, 6))  # the first segment alone: moved by its need along any axis, it leaves the box
    run(np.empty(n), one, np.ascontiguousarray(points[:, :2]), lo, hi)
    assert np.all(one <= need + 1e-12) and np.allclose(one[:20, :2], 4.0)  # (from x = -3 past the far face, x = 1)
    assert np.all(one.min(1) >= mm.box_depth_of_chain(points[:, :2], [0, 1], lo, hi) - 1e-12)
    for k in range(6):
        moved = points[:, :2].copy()
        moved[:, :, k // 2] += (1.0 if k % 2 else -1.0) * (one[:, k] * (1.0 + 1e-9))[:, None]
        assert mm.box_depth_of_chain(moved, [0, 1], lo, hi).max() < 1e-9


def test_a_push_out_of_a_box_eases_in_from_none():
    """A push grown at full speed from the edge of the frames an edit moves starts from none and
    its change a frame grows smoothly there (a linear ramp jumped to full speed in the run's first
    frame); it never changes faster than the rate nor goes over the ramp, and where the run starts
    with the clip it is left as it is."""
    from mocap.edit.collide import _ease_edges

    rate = 0.01
    kept = np.zeros((60, 6))
    kept[10:50, 2] = np.minimum(np.minimum(np.arange(1, 41), np.arange(40, 0, -1)) * rate, 0.12)  # the linear ramp
    eased = kept.copy()
    _ease_edges(eased, np.arange(10, 50), rate)
    step = np.diff(np.concatenate([[0.0], eased[:, 2]]))
    assert eased[10, 2] < 0.25 * rate and np.abs(step).max() <= rate + 1e-12
    assert np.all(np.abs(np.diff(step[8:20])) < 0.5 * rate)  # the speed grows smoothly
    assert np.all(eased[:, 2] <= kept[:, 2]) and eased[:, 2].max() > 0.9 * 0.12  # (never more than the ramp gave)
    first = np.zeros((60, 6))
    first[0:20, 3] = 0.05  # a run from the clip's first frame: nothing before it to ease from
    eased = first.copy()
    _ease_edges(eased, np.arange(0, 30), rate)
    np.testing.assert_array_equal(eased[:20, 3], first[:20, 3])


@pytest.mark.parametrize("jitted", [True, False])
def test_arms_inside_are_the_forearm_and_hand_gaps_against_their_rooms(jitted):
    """Both hands in one pass: a forearm nearer the torso's line than the radius (or the capture's
    clearance, less ``same``), or a hand's nearest point nearer than the radius (or than in the
    capture, less ``same``), numpy's point-line and segment distances."""
    run = kernels.arms_inside if jitted else kernels.arms_inside.py_func
    n_frames, n = 80, 60
    positions, source = (RNG.normal(size=(n_frames, 12, 3)) for _ in range(2))
    frames = np.sort(RNG.choice(n_frames, n, replace=False))
    arms, points = np.array([[3, 4, 5], [6, 7, 8]]), [np.array([5, 9, 10]), np.array([8, 11])]
    own = RNG.uniform(0.0, 2.0, size=(2, n_frames))
    radius, same = 0.8, 1e-3
    inside = np.empty((2, n), bool)
    run(inside, positions, source, frames, np.concatenate(points), np.array([0, 3, 5]), arms, own, 0, 1, 2, radius, same)

    def hand_gap(p, hand):  # (N,) the nearest of the hand's points to the line
        a, b = p[:, 0], 0.5 * (p[:, 1] + p[:, 2])
        t = np.clip(np.einsum("nki,ni->nk", p[:, hand] - a[:, None], b - a) / np.einsum("ni,ni->n", b - a, b - a)[:, None], 0.0, 1.0)
        return np.linalg.norm(p[:, hand] - (a[:, None] + t[..., None] * (b - a)[:, None]), axis=-1).min(1)

    def segment_gap(p, q, a, b, samples=4001):  # (N,) sampled along the forearm, each sample's distance to the line
        u = np.linspace(0.0, 1.0, samples)[:, None, None]
        x = p + u * (q - p)
        t = np.clip(np.einsum("snk,nk->sn", x - a, b - a) / np.einsum("nk,nk->n", b - a, b - a), 0.0, 1.0)
        return np.linalg.norm(x - (a + t[..., None] * (b - a)), axis=-1).min(0)

    p, src = positions[frames], source[frames]
    seen = 0
    for h in range(2):
        near = hand_gap(p, points[h]) < np.minimum(radius, hand_gap(src, points[h]) - same)
        gap = segment_gap(p[:, arms[h, 1]], p[:, arms[h, 2]], p[:, 0], 0.5 * (p[:, 1] + p[:, 2]))
        room = np.minimum(radius, own[h, frames] - same)
        sure = np.abs(gap - room) > 1e-4  # (the sampled forearm's gap is a hair over the closest)
        assert np.array_equal(inside[h][sure], ((gap < room) | near)[sure])
        seen += inside[h].sum()
    assert 0 < seen < 2 * n


def test_an_arm_reaching_through_a_box_is_reported():
    """A crate between the walk's left hand and a point it reaches over frames [232, 292): the
    edit keeps feet and shins out of boxes but not arms, and its report said nothing of the arm
    (``collisions.boxes`` looked at the legs only; 0.44 units of forearm in the crate). Where
    the written arm (shoulder, elbow, wrist, by the tests' own FK) goes more than 1 % of the leg
    into the box, the report's arm windows and ``unmet`` say so."""
    walk = load_quiet(sample_path())
    box = Box("crate", (2.6795, 15.9798, 8.8878), (4.3055, 17.6058, 10.5139))
    edited, report = edit(walk, [Reach("left_hand", (4.2282, 20.4055, 14.8912), 232, 292)], obstacles=[box])
    pos, _ = mm.fk(edited)
    table = mm.humanoid_table(walk.skeleton.names)
    leg = mm.leg_length(pos, table["left"]["hip"], table["left"]["knee"], table["left"]["ankle"], skip_first=True)
    parents = walk.skeleton.parents
    wrist = table["left"]["wrist"]
    arm = [int(parents[parents[wrist]]), int(parents[wrist]), wrist]  # (shoulder, elbow, wrist)
    deep = np.flatnonzero(mm.box_depth_of_chain(pos, arm, box.lo, box.hi) > 0.01 * leg)
    assert deep.size  # (the edit still takes the forearm through it: 0.03 leg)
    entry = report["collisions"]["boxes"]["crate"]
    windows = np.zeros(len(pos), bool)
    for a, b in entry["arm_windows"]:
        windows[a:b] = True
    assert windows[deep].all() and entry["arm_max_depth"] > 0.01
    assert any(u.startswith("an upper arm or forearm goes") and "'crate'" in u for u in report["unmet"]), report["unmet"]
