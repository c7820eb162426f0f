"""A reachable, eased reach whose blend breaks a joint limit is solved again within the limits;
an elbow turned there to keep them stays turned as the limit pass then pulls a target back
(review 15 of issue 24: solved plain again, the shoulder turned back in one frame, RightArm
6,710 deg/s against a bar of 1,412 with both hands 0.8 arm above their shoulders on the CMU walk).
Both hands 0.8 arm straight above their shoulders (at the window's middle frame), 1 s, default
eases, judged on the written file by ``tests/motion_measures.py``'s bars."""

import mocap
import motion_measures as mm
import natural_scenarios as ns
from conftest import load_quiet
from mocap.cli import sample_path
from mocap.edit import Reach, edit


def test_both_hands_reaching_up_keep_a_human_speed_and_every_bar(tmp_path):
    src = mm.Clip(load_quiet(sample_path()))
    window = ns.window(src, 1.0)
    mid = (window[0] + window[1]) // 2
    tasks = []
    for side in ("left", "right"):
        wrist = src.table[side]["wrist"]
        shoulder = src.positions[mid, src.parents[src.parents[wrist]]]
        goal = shoulder + 0.8 * ns.arm_length(src, side) * ns._up(src)
        tasks.append(Reach(f"{side}_hand", tuple(goal), *window[:2]))
    edited, _ = edit(src.motion, tasks)
    mocap.save(edited, tmp_path / "out.bvh")
    out = mm.Clip(load_quiet(tmp_path / "out.bvh"), ref=src)
    bars = mm.acceptance(src, out, reach=ns._default_reach(src, window))
    assert all(v["ok"] for v in bars.values()), {k: v["text"] for k, v in bars.items() if not v["ok"]}
