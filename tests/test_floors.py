"""Soles on the floor asked for (issue 24): measured on the written files by
``tests/motion_measures.py`` (FK of its own; a foot's lowest point over its ankle and every joint
below it, End Sites included), in the stances of the source, on every clip of the corpus."""

from functools import lru_cache

import numpy as np
import pytest

import mocap
import motion_measures as mm
from conftest import CLIPS, load_quiet
from mocap.cli import main, sample_path
from mocap.edit import PlantFeet, edit
from mocap.edit.feet import ANKLE_REST

OFF = 0.02  # of the leg: the farthest a sole may be from the floor asked for (under it in a stance frame, over it all stance long)
SIDES = ("left", "right")


def _written(motion, tmp_path):
    mocap.save(motion, tmp_path / "edited.bvh")
    return load_quiet(tmp_path / "edited.bvh")


class _Source:
    """A source clip measured: its parents, ankles (per side), leg, up axis and first frame of
    motion (from ``like``'s ``motion_measures.Clip``, a clip of the same body with toes, where
    it has none), its feet's stances and its floor (the 2nd percentile over frames of its
    lowest foot point)."""

    def __init__(self, motion, like=None):
        ref = mm.Clip(like or motion)
        names = motion.skeleton.names
        self.parents, self.leg, self.up = np.asarray(motion.skeleton.parents), ref.leg, ref.up
        self.ankles = {s: names.index(ref.names[ref.table[s]["ankle"]]) for s in SIDES}
        P = mm.fk(motion)[0][ref.first:]
        self.stances = {s: mm.stance_spans(P, self.parents, a, ref.frame_time, self.leg, self.up) + ref.first
                        for s, a in self.ankles.items()}
        low = np.min([mm.lowest_foot_points(P, self.parents, a, self.up) for a in self.ankles.values()], axis=0)
        self.floor = float(np.percentile(low, 2))

    def soles(self, motion, floor, slope=(0.0, 0.0)):
        """Per side ``motion_measures.soles_on_floor`` of ``motion`` (this body) in these stances."""
        positions = mm.fk(motion)[0]
        return {s: mm.soles_on_floor(positions, self.stances[s], self.parents, a, self.leg, self.up, floor, slope)
                for s, a in self.ankles.items()}


@lru_cache(maxsize=None)
def _measured(path):
    clip = load_quiet(path)
    return clip, _Source(clip)


FLOORS = {"capture's floor": (0.0, (0.0, 0.0)), "raised": (0.15, (0.0, 0.0)), "lowered": (-0.05, (0.0, 0.0)),
          "sloped": (0.0, (0.05, -0.03))}  # legs over the source's floor, slope
# A window from a clip's first frame, where the limb solver bounds how fast a knee's bend leaves the
# capture's own (as though a frame came before): a foot out of reach there catches up over 8 frames.
@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_the_capture_passes_against_its_own_floor(path, tmp_path):
    """The source's soles sink no deeper than 2 % of the leg under its own floor in any of its
    stances, nor do they planted where no floor is asked (the capture's ground, heights kept)."""
    clip, src = _measured(path)
    edited, _ = edit(clip, [PlantFeet()])
    for name, motion in (("source", clip), ("planted", _written(edited, tmp_path))):
        for s, soles in src.soles(motion, src.floor).items():
            assert soles["sink"] <= OFF, (name, s, soles)


@pytest.mark.parametrize("path, name", [pytest.param(p, n, id=f"{p.stem}-{n}") for p in CLIPS for n in FLOORS])
def test_soles_stand_on_the_floor_asked_for(path, name, tmp_path):
    """On the capture's floor, one raised by 0.15 leg, one lowered by 0.05 leg and a gentle slope:
    in every stance of the source the lowest foot point comes down to within 2 % of the leg of
    the floor asked for and never goes more than that under it; the report agrees."""
    clip, src = _measured(path)
    rise, slope = FLOORS[name]
    asked = src.floor + rise * src.leg
    edited, report = edit(clip, [PlantFeet(floor=asked, slope=slope)])
    assert report["floor"]["new"] == asked and not [u for u in report["unmet"] if "floor asked for" in u], report["unmet"]
    for s, soles in src.soles(_written(edited, tmp_path), asked, slope).items():
        assert soles["sink"] <= OFF and soles["hover"] <= OFF, (s, soles)


def _toeless(end_site):
    """``(clip, walk, kept)``: the bundled walk with its toe joints (and their channels) taken
    out, each ankle ending in an End Site where its toe was (``end_site``) or in nothing; the
    walk itself, and which of its channels the clip kept."""
    text = sample_path().read_text()
    walk = mocap.parse(text.encode())
    sk = walk.skeleton
    cols = []
    for name in ("LeftToeBase", "RightToeBase"):
        j = sk.index(name)
        cols += range(sk.channel_start[j], sk.channel_start[j] + sk.channel_count[j])
        at = text.index(f"JOINT {name}")
        depth, end = 0, text.index("{", at)
        for end in range(end, len(text)):
            depth += {"{": 1, "}": -1}.get(text[end], 0)
            if depth == 0:
                break
        offset = " ".join(f"{v:.5f}" for v in sk.offsets[j])
        text = text[:at] + (f"End Site\n{{\nOFFSET {offset}\n}}" if end_site else "") + text[end + 1:]
    kept = np.setdiff1d(np.arange(walk.channels.shape[1]), cols)
    hierarchy, motion = text.split("MOTION", 1)
    lines = motion.strip().splitlines()
    rows = [" ".join(np.array(line.split())[kept]) for line in lines[2:] if line.strip()]
    return mocap.parse((hierarchy + "MOTION\n" + "\n".join(lines[:2] + rows) + "\n").encode()), walk, kept


@pytest.mark.parametrize("end_site", [True, False], ids=["end-site", "bare-ankle"])
def test_a_foot_without_toes_stands_on_its_sole(end_site, tmp_path):
    """A raised floor under feet with no toe joint. Where the ankle ends in an End Site, that is
    its lowest point (the floor was the ankle's height, and the soles sank under it by 3 to 7
    cm): it stands on the floor. Where it ends in nothing, its sole is taken ``ANKLE_REST`` of
    the leg under it: measured with the walk's own toes put back on the edited ankles, the soles
    never sink under the floor and stand at most that far over it."""
    clip, walk, kept = _toeless(end_site)
    assert not [n for n in clip.skeleton.names if "Toe" in n and not n.endswith("{end}")]
    src = _Source(clip, walk) if end_site else _Source(walk)
    asked = src.floor + 0.15 * src.leg
    edited, report = edit(clip, [PlantFeet(floor=asked)])
    assert not [u for u in report["unmet"] if "floor asked for" in u], report["unmet"]
    if end_site:
        measured = _written(edited, tmp_path)
    else:
        channels = walk.channels.copy()
        channels[:, kept] = edited.channels  # the toes as captured, on the edited legs
        measured = walk.with_channels(channels)
    for s, sole in src.soles(measured, asked).items():
        assert sole["sink"] <= OFF and sole["hover"] <= (OFF if end_site else ANKLE_REST), (s, sole)


def test_a_floor_the_feet_cannot_stand_on_is_unmet(walk, tmp_path):
    """A slope too steep for the legs (0.7 along the walk: the feet a stride apart are half a leg
    apart in height, and the pelvis goes down at most 0.15 leg): the report gives how far the
    soles are off it, with the frames, and counts it as unmet, and ``mocap edit --strict`` exits
    1 on it; on a gentle one (0.05) it exits 0."""
    _, report = edit(walk, [PlantFeet(slope=(0.0, 0.7))])
    floors = [f["floor"] for f in report["tasks"][0]["feet"].values()]
    assert max(f["max_sink"] for f in floors) > OFF * report["leg_length"] and any(f["sunk_windows"] for f in floors)
    assert [u for u in report["unmet"] if "under the floor asked for" in u]
    for slope, code in (("[0.0, 0.7]", 1), ("[0.0, 0.05]", 0)):
        script = tmp_path / "steep.toml"
        script.write_text(f"[[task]]\ntype = 'plant_feet'\nslope = {slope}\n")
        assert main(["edit", str(sample_path()), "--script", str(script), "-o", str(tmp_path / "out.bvh"), "--strict",
                     "--force"]) == code, slope


def test_a_floor_in_a_window_leaves_the_frames_outside_it_alone(walk):
    """A raised floor over frames [150, 400) of the bundled walk: outside them the channels are
    the source's, bit for bit; the feet still stop skating there as they do on the capture's floor."""
    src = _Source(walk)
    edited, report = edit(walk, [PlantFeet(floor=src.floor + 0.15 * src.leg, start=150, stop=400)])
    outside = np.r_[0:150, 400:walk.n_frames]
    assert np.array_equal(edited.channels[outside], walk.channels[outside])
    _, plain = edit(walk, [PlantFeet(start=150, stop=400)])
    for foot, f in report["tasks"][0]["feet"].items():
        assert f["skate_after"]["pivot_skate"] <= 1.1 * plain["tasks"][0]["feet"][foot]["skate_after"]["pivot_skate"] + 1e-3 * src.leg


@pytest.mark.parametrize("legs", [-0.03, 0.1])
def test_a_reference_pose_sets_no_floor_level_and_is_not_moved(walk, legs):
    """The bundled walk starts on a T-pose, its feet low: a floor asked for moved the T-pose
    too and set the next frames' levels by its feet, so the right foot, swinging down to land,
    dropped 1.9 units in frame 1 and came 0.65 back up in frame 2 (the hip at 2,100 deg/s,
    unmet). The reference pose is left as it is, and the feet's heights from frame 1 on change
    from frame to frame as the capture's do (within 1 % of the leg), measured by this file's FK."""
    src = _Source(walk)
    edited, report = edit(walk, [PlantFeet(floor=src.floor + legs * src.leg)])
    assert np.array_equal(edited.channels[0], walk.channels[0])
    p, q = mm.fk(walk)[0], mm.fk(edited)[0]
    for a in src.ankles.values():
        steps = np.diff(mm.heights(q[1:40, a], src.up)) - np.diff(mm.heights(p[1:40, a], src.up))
        assert np.abs(steps).max() <= 0.01 * src.leg, np.abs(steps).max() / src.leg
    assert not report["unmet"], report["unmet"]
