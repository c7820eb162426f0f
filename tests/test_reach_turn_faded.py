"""Where the limit pass pulls an eased reach's targets back and solves those frames plain again
(the elbow's turn to keep the limits dropped), the turn eases out beside the frames that keep it
instead of going in one frame (issue 24, branch spikes24: cmu-max, the left hand 0.8 arm out and
up over 2 s, ``LeftShoulder`` 2,804 deg/s at frame 475 against a bar of 813, one frame). Judged
on the written file by ``tests/motion_measures.py``'s bars."""

from pathlib import Path

import mocap
import motion_measures as mm
import natural_scenarios as ns
from conftest import load_quiet
from mocap.edit import Reach, edit

CLIP = Path(__file__).parent / "data" / "cmu-max_131_01_mj-start-walk-stop.bvh"


def test_a_reach_pulled_back_in_its_hold_keeps_every_bar(tmp_path):
    src = mm.Clip(load_quiet(CLIP))
    window = ns.window(src, 2.0)
    goal = ns.reach_goal(src, window, 0.8)
    edited, _ = edit(src.motion, [Reach("left_hand", tuple(goal), *window[:2])])
    mocap.save(edited, tmp_path / "out.bvh")
    out = mm.Clip(load_quiet(tmp_path / "out.bvh"), ref=src)
    bars = mm.acceptance(src, out, reach=ns._default_reach(src, window))
    assert all(v["ok"] for v in bars.values()), {k: v["text"] for k, v in bars.items() if not v["ok"]}
