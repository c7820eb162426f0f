"""BVH reading side by side: ``mocap.load`` of this checkout and that of REV (default
``reference.PARSE_ROWS_BEFORE``), each in a process of its own (numba's cached parallel kernels of
two copies of ``kernels/`` in one process share their loop bodies' symbols: the one loaded second
runs the first's body), taking turns: ROUNDS loads in each process and turn (5 x ROUNDS for the
clips of under 10 MB), the best of TURNS turns: wall time on 1 and 2 threads, and process CPU time
on 1 thread (a core's speed, which the other jobs of a shared machine disturb less). Inputs: the
boxing clip's rows tiled to ~100 MB (``bench.conftest.boxing_files``) and those of the real clips
in CLIPS that are present. The channels are checked bit-identical first.

    .venv/bin/python -m bench.parse_side_by_side [ROUNDS [REV [TURNS]]]
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench import reference
from bench.conftest import boxing_files
from bench.write_identical import SHARED

CLIPS = ("assimp_boxing-toes", "cmu_12_01_walk", "bandai1_kick_normal_001", "pymo_av-8walk-meredith-hvha-rep1",
         "xia-cmuskel_neutral_01_walk", "pybvh_test3_fingers")
MODES = ((1, "wall"), (1, "cpu"), (2, "wall"))

_TIMER = r"""
import hashlib, json, sys, time, warnings
sys.path.insert(0, sys.argv[1])
import numba
import mocap
assert mocap.__file__.startswith(sys.argv[1]), mocap.__file__
warnings.simplefilter("ignore", mocap.BVHWarning)
rounds, paths, out = int(sys.argv[2]), json.loads(sys.argv[3]), {}
for path in paths:
    digest = hashlib.sha256(mocap.load(path).channels.tobytes()).hexdigest()  # (compiles, if it must)
    for threads, clock in %r:
        numba.set_num_threads(threads)
        timer = time.perf_counter if clock == "wall" else time.process_time
        best = float("inf")
        for _ in range(rounds if "100MB" in path else 5 * rounds):
            t0 = timer()
            mocap.load(path)
            best = min(best, timer() - t0)
        out[f"{path} {threads} {clock}"] = best
    out[path] = digest
print(json.dumps(out))
""" % (MODES,)


def timed(root, rounds, paths):
    """``{"PATH THREADS CLOCK": seconds, PATH: channels' sha256}`` of ``mocap`` at ``root`` in a process of its own."""
    run = subprocess.run([sys.executable, "-c", _TIMER, root, str(rounds), json.dumps(paths)], capture_output=True,
                         text=True, check=True)
    return json.loads(run.stdout)


def main(rounds=5, rev=reference.PARSE_ROWS_BEFORE, turns=3):
    roots = {"before": reference.export(rev), "here": str(reference.ROOT)}
    with tempfile.TemporaryDirectory() as tmp:
        inputs = {"boxing tiled (100 MB)": boxing_files(Path(tmp))["100MB"]}
        inputs.update({name: SHARED / f"{name}.bvh" for name in CLIPS if (SHARED / f"{name}.bvh").exists()})
        paths = [str(p) for p in inputs.values()]
        best = {}
        for _ in range(int(turns)):
            for who, root in roots.items():
                for key, value in timed(root, rounds, paths).items():
                    if isinstance(value, str):
                        assert best.setdefault((who, key), value) == value
                    else:
                        best[who, key] = min(best.get((who, key), value), value)
        print(f"before = {rev}; each in its own process, best of {rounds} loads x {turns} turns, MB/s of file")
        print("| file | MB | threads | clock | before | here | here / before |")
        print("|---|---|---|---|---|---|---|")
        for name, path in zip(inputs, paths):
            assert best["before", path] == best["here", path], f"{name}: the channels differ"
            size = os.path.getsize(path)
            for threads, clock in MODES:
                rate = {who: size / best[who, f"{path} {threads} {clock}"] / 1e6 for who in roots}
                print(f"| {name} | {size / 1e6:.1f} | {threads} | {clock} | {rate['before']:.0f} | {rate['here']:.0f} "
                      f"| {rate['here'] / rate['before']:.2f} |", flush=True)


if __name__ == "__main__":
    main(*(int(a) if i != 1 else a for i, a in enumerate(sys.argv[1:4])))
