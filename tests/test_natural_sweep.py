"""Issue 24's bars where a user varies the harness's scenarios (``bench/issue24_sweep.py``): the
variations that broke them and were fixed, each judged as the harness judges (``natural_scenarios
.judge``: the written file measured by ``tests/motion_measures.py``)."""

import pytest

import natural_scenarios as ns
from conftest import SHARED
from mocap.cli import sample_path
from test_natural_acceptance import source

WALK = sample_path().stem


def _judged(clip, name, tmp_path, **options):
    path = sample_path() if clip == WALK else SHARED / f"{clip}.bvh"
    if not path.exists():
        pytest.skip(f"the corpus (../shared/data/bvh) is absent: no {clip}")
    src = source(path)
    return ns.judge(src, ns.scenario(src, name, **options), tmp_path)


def _failing(judged):
    assert "error" not in judged, judged["error"]
    return {b: v["text"] for b, v in judged["bars"].items() if not v["ok"]}


@pytest.mark.parametrize("clip, name, options", [
    ("bandai2_raise-up-right-hand_active_021", "near_reach", dict(seconds=1.0, ease_s=0.5)),  # IndexError
    ("pybvh_test2_yxz", "far_reach_1s", dict(seconds=0.5)),  # IndexError: 0.3 s eases in a 0.5 s window
    ("bandai1_walk_normal_001", "far_reach_1s", dict(ease_s=0.5)),  # the left elbow 14 degrees backwards
    ("xia-cmuskel_neutral_16_jump", "far_reach_1s", dict(ease_s=0.5)),  # 41 degrees
    (WALK, "far_reach_1s", dict(ease_s=0.5)),
])
def test_a_reach_whose_eases_fill_its_window_meets_every_bar(clip, name, options, tmp_path):
    """Eases in and out that add up to the window leave no frame held: the hand passes by the
    goal. The edit crashed (``_held_short`` of no held frame), or took an unreachable goal for
    a reachable one and bent the elbow backwards."""
    assert _failing(_judged(clip, name, tmp_path, **options)) == {}


@pytest.mark.parametrize("clip", ["xia-cmuskel_depressed_18_in-place", WALK])
def test_a_foot_held_over_a_box_to_the_window_end_meets_every_bar(clip, tmp_path):
    """Eases 0: the foot's hold runs to the window's last frame, so its way back past the box has
    no frame (``reach.along`` of none raised a ValueError); and the foot jumped onto the box in a
    frame (12,290 deg/s at the hip on the angry run, 7,241 at the knee here), where the governor
    now eases it in and out over as long as its speed bound needs (``_slower_foot``)."""
    assert _failing(_judged(clip, "foot_over_box", tmp_path, ease_s=0.0)) == {}


@pytest.mark.parametrize("clip, share", [("pymo_av-8walk-meredith-hvha-rep1", 1.5), ("pymo_av-8walk-meredith-hvha-rep1", 4.0)])
def test_a_reach_down_that_carries_the_pelvis_keeps_the_lifting_foot_over_the_floor(clip, share, tmp_path):
    """The left hand far down: the pelvis is carried down with it, and the left foot, lifting off
    (no longer held), went with the body 0.05 leg under the floor."""
    assert _failing(_judged(clip, "far_reach_0.5s", tmp_path, share=share, direction="down")) == {}


@pytest.mark.parametrize("clip", ["bandai1_walk_normal_001", "bandai1_punch_normal_001"])
def test_a_foot_coming_off_a_high_box_keeps_out_of_it(clip, tmp_path):
    """The right foot onto a box 0.4 leg high: on its way off, its heel went 0.026 (walk) and
    0.022 (punch) leg into the box's top corner: each re-solve of the leg fell short of the push
    out, and three pushes were not enough."""
    assert "boxes" not in _failing(_judged(clip, "foot_over_box", tmp_path, height=0.4))


def test_a_knee_the_capture_straightens_past_straight_at_the_window_end_does_not_snap_back(tmp_path):
    """The left hand far out over 1 s at a quarter of the Xia walk (frames 22-142): the right knee
    straightens through straight to 6.5 degrees past it (about its hinge axis) over the window's
    last five frames, the solve kept it bent forwards (the bend nearest the frame before's), and at
    frame 142, the capture's own, it crossed back in one frame (RightLeg 1,582 deg/s against its
    bar of 994). The window's last frames now bend back as the capture does
    (``mocap.edit.limb.homed_sides``)."""
    path = SHARED / "xia-cmuskel_neutral_01_walk.bvh"
    if not path.exists():
        pytest.skip("the corpus (../shared/data/bvh) is absent: no xia-cmuskel_neutral_01_walk")
    src = source(path)
    centre = src.first + int(round(0.25 * (src.motion.n_frames - src.first)))
    assert _failing(ns.judge(src, ns.scenario(src, "far_reach_1s", centre), tmp_path)) == {}
