"""Issue 24's knee-dip bar over a family of arm reaches, as a user would try them: the left hand
0.8, 1.2 and 2.5 arms up, up-and-out (the harness's direction) and forward from its shoulder,
over 0.5, 1 and 2 s windows in the middle of each clip, default eases. Judged on the written
file by ``tests/motion_measures.py``: per knee the sharp dips (``sharp_dips``) against the
source's (at most one more), the other bars that fail, and whether the library's report lists
knee dips as unmet.

``python -m bench.knee_dip_family [CLIP ...]`` (default: Xia's jump and angry run, Bandai's kick
and punch, the PyMO walk, CMU-max): one line per clip x reach.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import motion_measures as mm  # noqa: E402
import natural_scenarios as ns  # noqa: E402
from bench.review_probe import _path, _shoulder  # noqa: E402

CLIPS = ("xia-cmuskel_neutral_16_jump", "xia-cmuskel_angry_13_run", "bandai1_kick_normal_001", "bandai1_punch_normal_001",
         "pymo_av-8walk-meredith-hvha-rep1", "cmu-max_131_01_mj-start-walk-stop")


def reach(clip, seconds, direction, share):
    """The ``Reach`` of the left hand ``share`` arms along ``direction`` and its window."""
    from mocap.edit import Reach

    w = ns.window(clip, seconds)
    mid = (w[0] + w[1]) // 2
    if direction == "out_up":
        goal = ns.reach_goal(clip, w, share)
    else:
        along = ns._up(clip) if direction == "up" else ns.body_axes(clip)[0][mid]
        goal = _shoulder(clip, "left", mid) + share * ns.arm_length(clip, "left") * along
    return Reach("left_hand", tuple(goal), *w[:2]), w


def run(name, tmp):
    import mocap
    from mocap.edit import edit

    src = mm.Clip(mm.load_quiet(_path(name)), name=name)
    for seconds in (0.5, 1.0, 2.0):
        for direction in ("up", "out_up", "forward"):
            for share in (0.8, 1.2, 2.5):
                task, w = reach(src, seconds, direction, share)
                edited, report = edit(src.motion, [task])
                mocap.save(edited, Path(tmp) / "e.bvh")
                out = mm.Clip(mm.load_quiet(Path(tmp) / "e.bvh"), ref=src)
                dips = {k: (len(mm.sharp_dips(np.where(src.judged, src.flexions[k], np.nan), src.frame_time)),
                            mm.sharp_dips(np.where(src.judged, out.flexions[k], np.nan), src.frame_time).tolist())
                        for k in ("left_knee", "right_knee")}
                bad = [f"{k} {len(d)} vs {n}" for k, (n, d) in dips.items() if len(d) > n + 1]
                listed = any("knees dipping" in u for u in report["unmet"])
                other = [b for b, v in mm.acceptance(src, out).items() if not v["ok"] and b != "knee_dips"]
                print(f"{name} {direction}{share:g}_{seconds:g}s w={w[:2]}: {'FAIL ' + ', '.join(bad) if bad else 'ok'}"
                      f" reported={listed} dips(source, edit)={dips} other failing bars={other}", flush=True)


def main(argv=None):
    names = (sys.argv[1:] if argv is None else argv) or CLIPS
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            run(name, tmp)


if __name__ == "__main__":
    main()
