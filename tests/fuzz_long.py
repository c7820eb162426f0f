"""The long fuzz run of the BVH reader: ``python tests/fuzz_long.py [--cases 100000] [--seed 0]``.

The mutations of ``test_fuzz.py`` (hostile ones included), seeded, each case checked as there
(loads with finite channels and FK, or a one-line ``path:line:col`` ``BVHParseError``), under a
data-size limit of 1 GiB above the process's start, timed one by one. Writes its tally to
``bench/results/fuzz-reader.md`` with the command; exits 1 if any case failed, took over 1 s
for a file under 1 MB, or ran out of memory.
"""

import argparse
import platform
import random
import resource
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from test_fuzz import KINDS, SEEDS, check, mutate  # noqa: E402

GIB = 1 << 30


def _data_size():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmData:"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    check(SEEDS[0])  # compile the kernels first
    resource.setrlimit(resource.RLIMIT_DATA, (_data_size() + GIB, resource.RLIM_INFINITY))
    rnd = random.Random(args.seed)
    outcomes, slow, failures = {"loaded": 0, "refused": 0}, [], []
    worst = (0.0, 0)
    t_all = time.perf_counter()
    for case in range(args.cases):
        ops = [(rnd.choice(KINDS), rnd.random(), rnd.random()) for _ in range(rnd.randint(1, 4))]
        data = mutate(SEEDS[rnd.randrange(len(SEEDS))], ops)
        t0 = time.perf_counter()
        try:
            outcomes[check(data)] += 1
        except (AssertionError, Exception) as e:  # MemoryError included: all are failures here
            failures.append(f"case {case} ({len(data):,} bytes, ops {ops}): {type(e).__name__}: {str(e)[:200]}")
        dt = time.perf_counter() - t0
        worst = max(worst, (dt, len(data)))
        if dt > 1.0 and len(data) < 1 << 20:
            slow.append(f"case {case}: {dt:.2f} s for {len(data):,} bytes, ops {ops}")
    total = time.perf_counter() - t_all
    command = "python tests/fuzz_long.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [
        "# Long fuzz run of the BVH reader (tests/fuzz_long.py)", "",
        f"Command: `{command.strip()}`; {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {platform.python_version()},",
        "data-size limit 1 GiB above the start (a MemoryError counts as a failure).", "",
        "| cases | loaded | refused with path:line:col | failed | over 1 s (< 1 MB) | slowest case | total |",
        "|---|---|---|---|---|---|---|",
        f"| {args.cases:,} | {outcomes['loaded']:,} | {outcomes['refused']:,} | {len(failures)} | {len(slow)} "
        f"| {worst[0] * 1e3:.0f} ms ({worst[1]:,} bytes) | {total:.0f} s |", "",
        f"Mutations: {', '.join(KINDS)} (1-4 per case) of the seeds in `tests/test_fuzz.py`.",
    ] + [f"- {x}" for x in failures[:20] + slow[:20]]
    out = HERE.parent / "bench" / "results" / "fuzz-reader.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 1 if failures or slow else 0


if __name__ == "__main__":
    sys.exit(main())
