"""``kernels.fabrik.solve_span`` of this checkout against REV's (``bench.reference.kernels_of``) in one
process: 10-link straight chains on the issue's two target sets (FK-reachable; the ball of 0.7 the
reach), 30,000 chains in spans of 469 and 3,000 in spans of 47 (what ``solve_chains`` gives one
thread: 64 spans), one thread, best CPU time of ROUNDS each taken in turns. Prints where the two
differ (positions, iterations, residuals).

    .venv/bin/python -m bench.fabrik_span_side_by_side REV [ROUNDS]
"""

import sys
import time

import numba
import numpy as np

from bench import reference
from bench.test_chains import TOL, straight, targets_ball_07, targets_fk


def main(rev, rounds=40):
    from mocap.kernels import fabrik as here

    before = reference.kernels_of(rev, "fabrik")
    numba.set_num_threads(1)
    for n, span in ((30_000, 469), (3_000, 47)):
        for label, targets_of in (("FK-reachable", targets_fk), ("ball of 0.7", targets_ball_07)):
            targets, positions = targets_of(n, np.random.default_rng(1))[None], straight(n)
            poles = np.empty((0, n, 3))
            outs = {}

            def solve(module, name):
                out = np.empty((1,) + positions.shape), np.empty((1, n), np.int64), np.empty((1, n)), np.empty(n, np.int64)
                outs[name] = out

                def run():
                    for lo in range(0, n, span):
                        module.solve_span(*out, positions, targets, poles, TOL, 50, 0.0, lo, min(n, lo + span))
                return run

            calls = {"before": solve(before, "before"), "here": solve(here, "here")}
            for call in calls.values():
                call()
            for what, a, b in zip(("positions", "iterations", "residuals"), outs["before"], outs["here"]):
                if not np.array_equal(a, b):
                    print(f"  {what} differ: {np.mean(a != b):.2%}, by up to {np.abs(a - b).max():.3g}")
            best = reference.best_of(calls, rounds, time.process_time)
            rate = {name: n / s / 1e6 for name, s in best.items()}
            print(f"{n:,} chains, {label}: before {rate['before']:.3f} M solves/s, here {rate['here']:.3f}, "
                  f"here / before {rate['here'] / rate['before']:.3f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:3]))
