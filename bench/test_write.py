"""BVH writing throughput: the frame rows' text by ``kernels.bvh_format`` (on 1 and 2 threads)
beside the writer before it (``repr`` per value, ``python_rows`` below), on the same rows in one run."""

import io
import os

import pytest

from bench.conftest import tiled_walk, _walk
from mocap.bvh_writer import _row_blocks


def python_rows(channels):
    """The frame rows as the writer wrote them before its kernel (0.1.0 before issue 28)."""
    out = io.StringIO()
    for row in channels.tolist():
        line = " ".join(map(repr, row)) + " "
        out.write(line.replace(".0 ", " ").rstrip(" "))
        out.write("\n")
    return out.getvalue()


def write_python(channels, f, rows=4096):
    for a in range(0, len(channels), rows):
        f.write(python_rows(channels[a:a + rows]).encode("ascii"))


def write_kernel(channels, f):
    for block in _row_blocks(channels):
        f.write(block)


@pytest.fixture(scope="module")
def write_inputs():
    """The bundled walk (524 frames), and its rows tiled (the walker moving on) to ~100 MB of text."""
    walk = _walk()
    per_frame = len(python_rows(walk.channels)) / walk.n_frames
    return {"walk": walk.channels, "100MB": tiled_walk(int(100e6 / per_frame)).channels}


_before = {}  # the text written before the kernel, by size
WRITERS = {"kernel-1thread": (write_kernel, 1), "kernel-2threads": (write_kernel, 2), "python-repr": (write_python, 1)}


@pytest.mark.parametrize("writer", WRITERS)
@pytest.mark.parametrize("size", ["walk", "100MB"])
def test_write_rows(benchmark, threads, write_inputs, size, writer):
    """The frame rows of ``size`` written to /dev/null (the text made, then handed to the file)."""
    channels = write_inputs[size]
    write, n_threads = WRITERS[writer]
    threads(n_threads)
    rounds = 1 if size == "100MB" and writer == "python-repr" else 5
    with open(os.devnull, "wb") as sink:
        benchmark.pedantic(write, args=(channels, sink), rounds=rounds, iterations=1, warmup_rounds=1 if rounds > 1 else 0)
    if size not in _before:
        _before[size] = io.BytesIO()
        write_python(channels, _before[size])
    ours = io.BytesIO()
    write_kernel(channels, ours)
    assert ours.getvalue() == _before[size].getvalue()  # byte-identical text
    size_bytes = len(ours.getvalue())
    benchmark.extra_info.update(bytes=size_bytes, frames=len(channels), threads=n_threads,
                                mb_per_s=size_bytes / benchmark.stats["min"] / 1e6)
