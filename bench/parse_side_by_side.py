"""BVH reading side by side: ``mocap.load`` of this checkout and that of REV (default
``reference.PARSE_ROWS_BEFORE``), each in a process of its own (``reference.run``: in one
process the kernels called second may run the first's helpers, ``bench.cached_symbols``), taking
turns: ROUNDS loads in each process and turn (5 x ROUNDS for the clips of under 10 MB), the best
of TURNS turns: wall time on 1 and 2 threads, and process CPU time
on 1 thread (a core's speed, which the other jobs of a shared machine disturb less). Inputs: the
boxing clip's rows tiled to ~100 MB (``bench.conftest.boxing_files``) and those of the real clips
in CLIPS that are present. The channels are checked bit-identical first.

    .venv/bin/python -m bench.parse_side_by_side [ROUNDS [REV [TURNS]]]
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench import reference
from bench.conftest import boxing_files
from bench.write_identical import SHARED

CLIPS = ("assimp_boxing-toes", "cmu_12_01_walk", "bandai1_kick_normal_001", "pymo_av-8walk-meredith-hvha-rep1",
         "xia-cmuskel_neutral_01_walk", "pybvh_test3_fingers")
MODES = ((1, "wall"), (1, "cpu"), (2, "wall"))

_TIMER = """
import hashlib, time, warnings
import numba
warnings.simplefilter("ignore", mocap.BVHWarning)
result = {}
for i, path in enumerate(paths.tolist()):
    channels = mocap.load(path).channels  # (compiles, if it must)
    result[str(i)] = np.frombuffer(hashlib.sha256(channels.tobytes()).digest(), np.uint8)
    for threads, clock in %r:
        numba.set_num_threads(threads)
        timer = time.perf_counter if clock == "wall" else time.process_time
        best = float("inf")
        for _ in range(int(rounds) if "100MB" in path else 5 * int(rounds)):
            t0 = timer()
            mocap.load(path)
            best = min(best, timer() - t0)
        result[f"{i} {threads} {clock}"] = best
""" % (MODES,)


def main(rounds=5, rev=reference.PARSE_ROWS_BEFORE, turns=3):
    revs = {"before": rev, "here": None}
    with tempfile.TemporaryDirectory() as tmp:
        inputs = {"boxing tiled (100 MB)": boxing_files(Path(tmp))["100MB"]}
        inputs.update({name: SHARED / f"{name}.bvh" for name in CLIPS if (SHARED / f"{name}.bvh").exists()})
        paths = [str(p) for p in inputs.values()]
        best = reference.best_of_turns(revs, _TIMER, turns, paths=np.array(paths), rounds=np.array(rounds))
        print(f"before = {rev}; each in its own process, best of {rounds} loads x {turns} turns, MB/s of file")
        print("| file | MB | threads | clock | before | here | here / before |")
        print("|---|---|---|---|---|---|---|")
        for i, (name, path) in enumerate(zip(inputs, paths)):
            assert best["before", str(i)] == best["here", str(i)], f"{name}: the channels differ"
            size = os.path.getsize(path)
            for threads, clock in MODES:
                rate = {who: size / best[who, f"{i} {threads} {clock}"] / 1e6 for who in revs}
                print(f"| {name} | {size / 1e6:.1f} | {threads} | {clock} | {rate['before']:.0f} | {rate['here']:.0f} "
                      f"| {rate['here'] / rate['before']:.2f} |", flush=True)


if __name__ == "__main__":
    main(*(int(a) if i != 1 else a for i, a in enumerate(sys.argv[1:4])))
