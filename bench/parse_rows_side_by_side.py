"""The row kernel alone side by side: this checkout's ``kernels.bvh_text.parse_rows`` and REV's (default
``reference.PARSE_ROWS_BEFORE``) on ~20 MB of each real clip's motion rows (its rows repeated), one
chunk, one thread, process CPU time, in turns, best of ROUNDS; the values checked bit-identical. Beside it the
careful row loop alone (``_parse_chunk``, which reads the chunks with an error or a row of another length).
Both revisions' kernels run in one process: where both come from numba's cache, the ``parse_rows`` loaded second
runs the first's parallel loop body (their symbols are shared), so that column compares only where one of them was
compiled in the run; the ``_parse_chunk`` column (no ``prange``) always compares.

    .venv/bin/python -m bench.parse_rows_side_by_side [ROUNDS [REV]]
"""

import sys
import time

import numba
import numpy as np

from bench import reference
from bench.parse_side_by_side import CLIPS
from bench.write_identical import SHARED
from mocap.bvh_reader import _header, _Source
from mocap.kernels import bvh_text


def rows_of(path, size=20e6):
    """``(rows, n_cols)``: the clip's motion rows repeated to about ``size`` bytes, as uint8."""
    data = path.read_bytes()
    head = _header(_Source(data, str(path)), False)
    rows = data[head.rows_at:].rstrip() + b"\n"
    return np.frombuffer(rows * max(1, int(size // len(rows))), np.uint8), head.skeleton.n_channels


def _arguments(kernel):
    return kernel.py_func.__code__.co_argcount


def main(rounds=5, rev=reference.PARSE_ROWS_BEFORE):
    numba.set_num_threads(1)
    modules = {"before": reference.kernels_of(rev, "bvh_text"), "here": bvh_text}
    print(f"before = {rev}; best of {rounds}, MB/s of rows, CPU time, 1 thread")
    print("| clip | MB | parse_rows: before | here | here / before | _parse_chunk alone: before | here | here / before |")
    print("|---|---|---|---|---|---|---|---|")
    for name in CLIPS:
        if not (SHARED / f"{name}.bvh").exists():
            continue
        buf, n_cols = rows_of(SHARED / f"{name}.bvh")
        buf.flags.writeable = False
        bounds = np.array([0, len(buf)])
        values = np.empty((int(np.count_nonzero(buf == 10)) + 1, n_cols))

        def block_kernel(m, flags):  # the whole row kernel (``_parse_blocks``; ``_parse_chunk`` where it hands over): rows
            outs = [np.empty(1, np.int64) for _ in range(_arguments(m.parse_rows) - 6)]  # 6 from issue 28's breaks on
            m.parse_rows(values, flags, *outs, buf, bounds, np.zeros(1, np.int64), 1e12)
            return outs[4][0]

        def careful_loop(m, flags):  # the row loop that reads a chunk with an error or a row of another length: rows
            end = (len(values),) if _arguments(m._parse_chunk) == 8 else ()  # its row bound, from issue 28's breaks on
            return m._parse_chunk(values, flags, buf, 0, len(buf), 0, *end, 1e12)[4]

        cells = []
        for kernel in (block_kernel, careful_loop):
            best, got = {}, {}
            for _ in range(rounds):
                for who, m in modules.items():
                    flags = np.zeros(values.shape, np.uint8)
                    t0 = time.process_time()
                    n_rows = kernel(m, flags)
                    best[who] = min(best.get(who, np.inf), time.process_time() - t0)
                    got[who] = values[:n_rows].copy()
            assert np.array_equal(got["before"].view(np.uint64), got["here"].view(np.uint64)), name
            rate = {who: len(buf) / s / 1e6 for who, s in best.items()}
            cells += [f"{rate['before']:.0f}", f"{rate['here']:.0f}", f"{rate['here'] / rate['before']:.2f}"]
        print(f"| {name} | {len(buf) / 1e6:.1f} | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main(*(int(a) if i == 0 else a for i, a in enumerate(sys.argv[1:3])))
