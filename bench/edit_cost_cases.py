"""The edit's time on the bundled walk for three cases (the fastest of 12, compile excluded):
``bench/test_edits.py``'s tasks, a 2.5-arm reach over 0.5 s mid-clip, and a 0.3-arm reach over 1 s
asked with eases 0. Run in each tree in turn, side by side: ``NUMBA_NUM_THREADS=1 python -m
bench.edit_cost_cases`` (``bench/results/ease0lean24-lean-and-across.md``)."""

import time

import numpy as np

import mocap
from bench.test_edits import tasks
from mocap.edit import Reach, edit
from mocap.humanoid import humanoid


def main():
    m = mocap.load("mocap/data/cmu_12_01_walk.bvh")
    p, body = m.fk().positions, humanoid(m.skeleton)
    mid = m.n_frames // 2
    shoulder, wrist = p[mid, body.joint("left_shoulder")], p[mid, body.joint("left_wrist")]
    arm, up_out = np.linalg.norm(wrist - shoulder), np.array([0.0, 0.7, 0.7])
    cases = {"test_edits tasks": tasks(m),
             "far reach 2.5 arms 0.5 s": [Reach("left_hand", tuple(shoulder + 4.5 * arm * up_out), mid - 30, mid + 30)],
             "near reach eases 0, 1 s": [Reach("left_hand", tuple(wrist + 0.3 * arm * up_out), mid - 60, mid + 60,
                                               ease_in=0.0, ease_out=0.0)]}
    for name, t in cases.items():
        edit(m, t)
        times = []
        for _ in range(12):
            t0 = time.perf_counter()
            edit(m, t)
            times.append(time.perf_counter() - t0)
        print(f"{name}: {min(times) * 1e3:.1f} ms", flush=True)


if __name__ == "__main__":
    main()
