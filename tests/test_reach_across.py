"""A hand reaching across the body (review 14 of issue 24, defect 4): the left hand 0.8 arm
(reachable) or 1.2 arms (out of reach) from its shoulder towards the right and forward
(taken at the window's middle frame), 1 s, default eases, while the body walks on. The hand
and elbow went 0.06-0.115 leg into the torso and the shoulder turned at 1,715-2,976 deg/s. The
arm must go round the torso, or reach less, never through it, at a human speed: no hand in the
torso, every joint within max(2.5x its source peak, 360 deg/s), plus the minimum-jerk allowance
where the goal is reachable (issue 24's bars). Measured on the written file by
``tests/motion_measures.py``'s own FK."""

import pytest

import mocap
import motion_measures as mm
import natural_scenarios as ns
from conftest import SHARED, load_quiet
from mocap.cli import sample_path
from mocap.edit import Reach, edit

CLIPS = {"cmu": sample_path(), **{k: SHARED / f"{v}.bvh" for k, v in (
    ("pymo", "pymo_av-8walk-meredith-hvha-rep1"), ("xia", "xia-cmuskel_neutral_01_walk"), ("bandai", "bandai1_walk_normal_001"),
    ("cmu-max", "cmu-max_131_01_mj-start-walk-stop"), ("z-up-fingers", "pybvh_test3_fingers"))}}
OPEN = {  # still failing: strict, so that a fix shows
    ("cmu", 0.8): "issue 24: the reachable across reach's ease in turns the left forearm at 2,985 deg/s (frame 222; bar 984)",
    ("bandai", 0.8): "issue 24: the hand ends 0.058 leg inside the torso at frames 100-103 (a 30 fps clip: the 1 s window is 30 frames)",
}


def _cases():
    for name in CLIPS:
        for share in (0.8, 1.2):
            reason = OPEN.get((name, share))
            yield pytest.param(name, share, marks=pytest.mark.xfail(strict=True, reason=reason) if reason else ())


@pytest.mark.parametrize("name, share", list(_cases()))
def test_a_hand_reaching_across_the_body_goes_round_the_torso_at_a_human_speed(name, share, tmp_path):
    path = CLIPS[name]
    if not path.exists():
        pytest.skip(f"{path} is absent (the shared corpus)")
    src = mm.Clip(load_quiet(path))
    window = ns.window(src, 1.0)
    mid = (window[0] + window[1]) // 2
    forward, left = (v[mid] for v in ns.body_axes(src))
    wrist = src.table["left"]["wrist"]
    shoulder = src.positions[mid, src.parents[src.parents[wrist]]]
    goal = shoulder + share * ns.arm_length(src) * mm._unit(-left + 0.6 * forward)
    edited, _ = edit(src.motion, [Reach("left_hand", tuple(goal), *window[:2])])
    mocap.save(edited, tmp_path / "out.bvh")
    out = mm.Clip(load_quiet(tmp_path / "out.bvh"), ref=src)
    bars = mm.acceptance(src, out, reach=ns._default_reach(src, window) if share < 1.0 else None)
    assert bars["hands"]["ok"] and bars["speed"]["ok"], {k: bars[k]["text"] for k in ("hands", "speed")}
