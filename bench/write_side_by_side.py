"""BVH writing side by side: the frame rows' text as ``mocap.save`` makes it (``bvh_writer._row_blocks``,
written to /dev/null) with this checkout's ``kernels.bvh_format`` and with ``reference.WRITE_BEFORE``'s,
in turns in one process, best of ROUNDS each (5 x ROUNDS for the clips of under 3 MB): wall time on 1
and 2 threads, and process CPU time on 1 thread (a core's speed, which the other jobs of a shared
machine disturb less). Inputs: the bundled walk tiled to ~100 MB of text (``bench.conftest.tiled_walk``)
and those of the real clips in CLIPS that are present. The texts are checked byte-identical first,
and the two kernels' cached objects to define no symbol alike (``bench.cached_symbols``: else one
would run the other's code).

    .venv/bin/python -m bench.write_side_by_side [ROUNDS]
"""

import io
import os
import sys
from unittest import mock

import numpy as np

import mocap
from bench import cached_symbols, reference
from bench.conftest import tiled_walk
from bench.write_identical import SHARED
from mocap.bvh_writer import _row_blocks
from mocap.kernels import bvh_format

CLIPS = ("assimp_boxing-toes", "bandai1_kick_normal_001", "xia-cmuskel_neutral_01_walk", "pybvh_test3_fingers")
TILED_FRAMES = 158_987  # ~100 MB of the walk's rows


def write(channels, f, format_rows):
    with mock.patch.object(bvh_format, "format_rows", format_rows):
        for block in _row_blocks(channels):
            f.write(block)


def main(rounds=5):
    before = reference.kernels_of(reference.WRITE_BEFORE, "bvh_format").format_rows
    kernels = {"before": before, "here": bvh_format.format_rows}
    inputs = {"walk tiled (100 MB)": tiled_walk(TILED_FRAMES).channels}
    for name in CLIPS:
        if (SHARED / f"{name}.bvh").exists():
            inputs[name] = mocap.load(SHARED / f"{name}.bvh").channels
    print(f"WRITE_BEFORE = {reference.WRITE_BEFORE}; best of {rounds}, MB/s of text")
    print("| rows | MB | threads | clock | before | here | here / before |")
    print("|---|---|---|---|---|---|---|")
    with open(os.devnull, "wb") as sink:
        for name, channels in inputs.items():
            channels = np.ascontiguousarray(channels)
            texts = {}
            for who, kernel in kernels.items():
                texts[who] = io.BytesIO()
                write(channels, texts[who], kernel)
            assert texts["here"].getvalue() == texts["before"].getvalue(), name
            if name == next(iter(inputs)):
                cached_symbols.distinct(reference.WRITE_BEFORE, ("bvh_format.format_rows",))
            size = len(texts["here"].getvalue())
            del texts
            calls = {who: lambda k=k: write(channels, sink, k) for who, k in kernels.items()}
            reference.rate_rows(name, size, calls, rounds)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
