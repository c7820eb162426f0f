"""The edit's time on real clips, side by side across checkouts: ``plant_and_reach`` (also
``bench/test_edits.py``'s), the fastest of 15 edits after one warm-up, per clip, with whichever
``mocap`` the Python running it imports (nothing else of this checkout).

``NUMBA_NUM_THREADS=1 OTHER/.venv/bin/python bench/edit_side_by_side.py [--cpu] CLIP.bvh ...`` prints
``{clip: [frames, seconds]}`` as JSON (``--cpu``: the process's CPU time, not wall time); run it with each
checkout's venv in turn, several rounds, on a quiet machine (the figures in
``bench/results/edit-natural-cost.md``)."""

import json
import sys
import time
import warnings
from pathlib import Path

import mocap
from mocap.edit import PlantFeet, Reach, edit
from mocap.humanoid import humanoid


def plant_and_reach(motion):
    """Issue 24's cost case: feet planted and the left hand reaching 0.2 of its forearm-to-shoulder
    line beyond the captured wrist, over 0.5 s in the middle of the clip (default eases)."""
    body = humanoid(motion.skeleton)
    pose = motion.fk().positions
    n = motion.n_frames
    w = max(8, int(0.5 / motion.frame_time))
    a, mid = n // 2 - w // 2, n // 2 - w // 2 + w // 2
    wrist, shoulder = pose[mid, body.joint("left_wrist")], pose[mid, body.joint("left_shoulder")]
    return [PlantFeet(), Reach("left_hand", tuple(wrist + 0.2 * (wrist - shoulder)), a, a + w)]


def warm_case(path):
    """(motion, tasks): the clip at ``path`` loaded and its ``plant_and_reach``, edited once (the
    kernels compiled, the caches warm), warnings kept quiet."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = mocap.load(path)
        tasks = plant_and_reach(motion)
        edit(motion, tasks)
    return motion, tasks


def main(args):
    clock = time.process_time if "--cpu" in args else time.perf_counter
    out = {}
    for path in (a for a in args if a != "--cpu"):
        motion, tasks = warm_case(path)
        best = float("inf")
        for _ in range(15):
            t0 = clock()
            edit(motion, tasks)
            best = min(best, clock() - t0)
        out[Path(path).name] = [motion.n_frames, best]
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1:])
