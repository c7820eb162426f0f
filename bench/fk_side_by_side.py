"""Batch FK on the bundled walk tiled to 100,000 and 1,000,000 frames (``bench.conftest.tiled_walk``):
this checkout's ``Motion.fk`` against ``bench.reference.FK_BEFORE``'s kernel (called as its
``Motion.fk`` called it) in one process, interleaved, best wall time of ROUNDS each; into fresh
arrays (``np.empty`` per call, as ``fk()``) and into arrays the caller gives (``fk(out=...)``), on
1 and 2 threads; beside them this checkout's positions alone (``fk(only="positions")``). Results
(and ``kernels.fk.local_rotations``'s): bit for bit FK_BEFORE's. Once both kernels are loaded,
their cached objects are checked to define no symbol alike (``bench.cached_symbols``: else one
would run the other's code).

    .venv/bin/python -m bench.fk_side_by_side [ROUNDS]
"""

import sys

import numba
import numpy as np

from bench import cached_symbols, reference
from bench.conftest import tiled_walk

JOINTS = 31  # real joints of the CMU skeleton (its 7 End Sites are computed too, not counted)


def main(rounds=5):
    fk = reference.kernels_of(reference.FK_BEFORE, "fk")
    forward_kinematics = fk.forward_kinematics
    print(f"FK_BEFORE = {reference.FK_BEFORE}; best of {rounds}, M joint-frames/s ({JOINTS} joints a frame)")
    print("| frames | threads | arrays | before | here | here / before | here, positions alone |")
    print("|---|---|---|---|---|---|---|")
    for n_frames in (100_000, 1_000_000):
        motion = tiled_walk(n_frames)
        sk = motion.skeleton
        shapes = ((n_frames, sk.n_joints, 3), (n_frames, sk.n_joints, 4))
        args = (np.ascontiguousarray(motion.channels), np.arange(n_frames), np.arange(sk.n_joints, dtype=np.int32),
                sk.parents.astype(np.int32), sk.layout)
        if n_frames == 100_000:
            before_local = np.empty((n_frames, sk.n_joints, 4))
            fk.local_rotations(before_local, args[0], sk.layout, np.arange(sk.n_joints))
            assert np.array_equal(motion.local_rotations.view(np.uint64), before_local.view(np.uint64))
        reused = [tuple(np.empty(s) for s in shapes) for _ in range(2)]
        positions_alone = np.empty(shapes[0])

        def before(out):
            pos, rot = out or (np.empty(shapes[0]), np.empty(shapes[1]))
            forward_kinematics(pos, rot, *args)
            return pos, rot

        def here(out):
            pose = motion.fk(out=out)
            return pose.positions, pose.rotations

        for n_threads in (1, 2):
            numba.set_num_threads(n_threads)
            for arrays in ("fresh", "out="):
                calls = {"before": lambda: before(reused[0] if arrays == "out=" else None),
                         "here": lambda: here(reused[1] if arrays == "out=" else None),
                         "alone": lambda: motion.fk(out=positions_alone if arrays == "out=" else None, only="positions")}
                results = {name: call() for name, call in calls.items()}
                alone = results.pop("alone").positions
                assert np.array_equal(alone.view(np.uint64), results["before"][0].view(np.uint64))
                for a, b in zip(results["here"], results["before"]):
                    assert np.array_equal(a.view(np.uint64), b.view(np.uint64))
                del results, alone
                if (n_frames, n_threads, arrays) == (100_000, 1, "fresh"):
                    cached_symbols.distinct(reference.FK_BEFORE, ("fk.forward_kinematics", "fk.local_rotations"))
                best = reference.best_of(calls, rounds)
                rate = {name: JOINTS * n_frames / s / 1e6 for name, s in best.items()}
                print(f"| {n_frames:,} | {n_threads} | {arrays} | {rate['before']:.0f} | {rate['here']:.0f} "
                      f"| {rate['here'] / rate['before']:.2f} | {rate['alone']:.0f} |", flush=True)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
