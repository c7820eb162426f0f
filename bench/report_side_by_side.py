"""The edit report's and the written channels' CPU time alone, side by side across checkouts: per clip,
``edit_side_by_side.plant_and_reach`` edited once, and inside that edit ``mocap.edit.report.quality``
and ``WorkingPose.to_motion`` each run 40 times on the edit's own state, the fastest kept
(``time.process_time``; compile excluded: a warm-up edit first), with whichever ``mocap`` the Python
running it imports.

``NUMBA_NUM_THREADS=1 OTHER/.venv/bin/python bench/report_side_by_side.py OTHER CLIP.bvh ...`` prints
``{clip: {"quality": ms, "to_motion": ms}}`` as JSON; run it with each checkout's venv and root in
turn, several rounds (the figures in ``bench/results/edit-natural-cost.md``, session 16)."""

import json
import sys
import time
import warnings
from pathlib import Path

ROUNDS = 40


def main(root, paths):
    sys.path[:0] = [root, str(Path(__file__).parent)]
    import mocap
    from edit_side_by_side import warm_case
    from mocap.edit import edit, pose, solve

    assert mocap.__file__.startswith(str(Path(root).resolve())), mocap.__file__
    best = {}
    quality, to_motion = solve.quality, pose.WorkingPose.to_motion

    def fastest(name, f, *args):
        for _ in range(ROUNDS):
            t0 = time.process_time()
            out = f(*args)
            best[name] = min(best.get(name, float("inf")), time.process_time() - t0)
        return out

    out = {}
    for path in paths:
        motion, tasks = warm_case(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solve.quality = lambda s, edited: fastest("quality", quality, s, edited)
            pose.WorkingPose.to_motion = lambda self: fastest("to_motion", to_motion, self)
            best.clear()
            try:
                edit(motion, tasks)
            finally:
                solve.quality, pose.WorkingPose.to_motion = quality, to_motion
        out[Path(path).name] = {k: round(v * 1e3, 3) for k, v in best.items()}
    print(json.dumps(out))


if __name__ == "__main__":
    main(str(Path(sys.argv[1]).resolve()), sys.argv[2:])
