"""BVH reading side by side: ``mocap.load`` of this checkout and that of REV (default
``reference.PARSE_ROWS_BEFORE``: its ``bvh_stream.load`` on its ``bvh_reader._parse_rows`` and its row kernels,
``kernels.bvh_text.parse_rows`` and ``count_lines``, swapped in; the rest of the reader this checkout's), in turns in one
process, best of ROUNDS each (5 x ROUNDS for the clips of under 3 MB): wall time on 1 and 2 threads, and process CPU time
on 1 thread (a core's speed, which the other jobs of a shared machine disturb less). Inputs: the boxing clip's rows tiled
to ~100 MB (``bench.conftest.boxing_files``) and those of the real clips in CLIPS that are present. The channels are
checked bit-identical first.

    .venv/bin/python -m bench.parse_side_by_side [ROUNDS [REV]]
"""

import os
import sys
import tempfile
from pathlib import Path
from unittest import mock

import numpy as np

from bench import reference
from bench.conftest import boxing_files
from bench.write_identical import SHARED
from mocap import bvh_reader, bvh_stream
from mocap.kernels import bvh_text

CLIPS = ("assimp_boxing-toes", "cmu_12_01_walk", "bandai1_kick_normal_001", "pymo_av-8walk-meredith-hvha-rep1",
         "xia-cmuskel_neutral_01_walk", "pybvh_test3_fingers")


def load(path, reader):
    """``reader = (bvh_stream, bvh_reader, bvh_text)``: ``bvh_stream.load(path)`` on that ``_parse_rows`` and row kernels."""
    stream, rows, kernels = reader
    with (mock.patch.object(stream, "_parse_rows", rows._parse_rows), mock.patch.object(bvh_text, "parse_rows", kernels.parse_rows),
          mock.patch.object(bvh_text, "count_lines", kernels.count_lines)):
        return stream.load(path)


def main(rounds=5, rev=reference.PARSE_ROWS_BEFORE):
    readers = {"before": tuple(reference.mocap_module_of(rev, name) for name in ("bvh_stream", "bvh_reader"))
               + (reference.kernels_of(rev, "bvh_text"),), "here": (bvh_stream, bvh_reader, bvh_text)}
    with tempfile.TemporaryDirectory() as tmp:
        inputs = {"boxing tiled (100 MB)": boxing_files(Path(tmp))["100MB"]}
        inputs.update({name: SHARED / f"{name}.bvh" for name in CLIPS if (SHARED / f"{name}.bvh").exists()})
        print(f"before = {rev}; best of {rounds}, MB/s of file")
        print("| file | MB | threads | clock | before | here | here / before |")
        print("|---|---|---|---|---|---|---|")
        for name, path in inputs.items():
            channels = {who: load(path, r).channels for who, r in readers.items()}
            assert np.array_equal(channels["here"].view(np.uint64), channels["before"].view(np.uint64)), name
            del channels
            size = os.path.getsize(path)
            calls = {who: lambda r=r: load(path, r) for who, r in readers.items()}
            reference.rate_rows(name, size, calls, rounds)


if __name__ == "__main__":
    main(*(int(a) if i == 0 else a for i, a in enumerate(sys.argv[1:3])))
