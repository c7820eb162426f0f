"""The row kernel alone side by side: this checkout's ``kernels.bvh_text.parse_rows`` and REV's (default
``reference.PARSE_ROWS_BEFORE``) on ~20 MB of each real clip's motion rows (its rows repeated), one
chunk, one thread, process CPU time, best of ROUNDS calls in each process and turn, the best of TURNS
turns; the values checked bit-identical. Beside it the careful row loop alone (``_parse_chunk``,
which reads the chunks with an error or a row of another length). Each revision runs in a process
of its own (``reference.run``), in turns: in one process the kernels called second may run the
first's helpers (``bench.cached_symbols``; so it was for ``af303a4``'s ``_parse_blocks`` here).

    .venv/bin/python -m bench.parse_rows_side_by_side [ROUNDS [REV [TURNS]]]
"""

import sys

import numpy as np

from bench import reference
from bench.parse_side_by_side import CLIPS
from bench.write_identical import SHARED
from mocap.bvh_reader import _header, _Source

_TIMER = """
import hashlib, time
import numba
from mocap.kernels import bvh_text as m
numba.set_num_threads(1)


def block_kernel(values, flags, buf):  # the whole row kernel (``_parse_blocks``; ``_parse_chunk`` where it hands over): rows
    outs = [np.empty(1, np.int64) for _ in range(m.parse_rows.py_func.__code__.co_argcount - 6)]  # 6 from issue 28's breaks on
    m.parse_rows(values, flags, *outs, buf, np.array([0, len(buf)]), np.zeros(1, np.int64), 1e12)
    return outs[4][0]


def careful_loop(values, flags, buf):  # the row loop that reads a chunk with an error or a row of another length: rows
    end = (len(values),) if m._parse_chunk.py_func.__code__.co_argcount == 8 else ()  # its row bound, from issue 28's breaks on
    return m._parse_chunk(values, flags, buf, 0, len(buf), 0, *end, 1e12)[4]


result = {}
for i, n_cols in enumerate(columns):
    buf = globals()[f"buf{i}"]
    buf.flags.writeable = False
    values = np.empty((int(np.count_nonzero(buf == 10)) + 1, int(n_cols)))
    for kernel in (block_kernel, careful_loop):
        best = np.inf
        for _ in range(int(rounds) + 1):  # (the first call loads or compiles)
            flags = np.zeros(values.shape, np.uint8)
            t0 = time.process_time()
            n_rows = kernel(values, flags, buf)
            best = min(best, time.process_time() - t0)
        result[f"{i} {kernel.__name__}"] = best
        result[f"{i} {kernel.__name__} values"] = np.frombuffer(hashlib.sha256(values[:n_rows].tobytes()).digest(), np.uint8)
"""


def rows_of(path, size=20e6):
    """``(rows, n_cols)``: the clip's motion rows repeated to about ``size`` bytes, as uint8."""
    data = path.read_bytes()
    head = _header(_Source(data, str(path)), False)
    rows = data[head.rows_at:].rstrip() + b"\n"
    return np.frombuffer(rows * max(1, int(size // len(rows))), np.uint8), head.skeleton.n_channels


def main(rounds=5, rev=reference.PARSE_ROWS_BEFORE, turns=3):
    names = [name for name in CLIPS if (SHARED / f"{name}.bvh").exists()]
    inputs = [rows_of(SHARED / f"{name}.bvh") for name in names]
    arrays = {f"buf{i}": buf for i, (buf, _) in enumerate(inputs)}
    arrays.update(columns=np.array([n_cols for _, n_cols in inputs]), rounds=np.array(rounds))
    best = reference.best_of_turns({"before": rev, "here": None}, _TIMER, turns, **arrays)
    print(f"before = {rev}; each in its own process, best of {rounds} calls x {turns} turns, MB/s of rows, CPU time, 1 thread")
    print("| clip | MB | parse_rows: before | here | here / before | _parse_chunk alone: before | here | here / before |")
    print("|---|---|---|---|---|---|---|---|")
    for i, (name, (buf, _)) in enumerate(zip(names, inputs)):
        cells = []
        for kernel in ("block_kernel", "careful_loop"):
            assert best["before", f"{i} {kernel} values"] == best["here", f"{i} {kernel} values"], f"{name}: the values differ"
            rate = {who: len(buf) / best[who, f"{i} {kernel}"] / 1e6 for who in ("before", "here")}
            cells += [f"{rate['before']:.0f}", f"{rate['here']:.0f}", f"{rate['here'] / rate['before']:.2f}"]
        print(f"| {name} | {len(buf) / 1e6:.1f} | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main(*(a if i == 1 else int(a) for i, a in enumerate(sys.argv[1:4])))
