"""10-link chains on the issue's two target sets (FK-reachable; uniform in the ball of 0.7 the
reach), one thread, in batches of 30,000, 3,000, 64 and 1: this checkout's ``mocap.solve_chains``
against the release before's (``bench.reference.RELEASE_BEFORE``: its Python checks and
``bone_lengths``, then its kernel) in one process, interleaved, best CPU time of ROUNDS each (a
shared machine's wall clock varies more than the difference; the small batches timed over
``CALLS`` calls a round). Results: this checkout's positions within 1e-12 of the chain's length of
the release before's. The release before's kernels' cached objects are checked to define no
symbol alike with the measured ``mocap``'s (``bench.cached_symbols``: else one would run the other's code).

    .venv/bin/python -m bench.chains_cpu_side_by_side [ROUNDS] [REV]

REV: measure that revision's ``mocap`` (``bench.reference.export``) in place of this checkout's.
"""

import sys
import time
from pathlib import Path

import numba
import numpy as np

from bench import cached_symbols, reference

SIZES = (30_000, 3_000, 64, 1)
CALLS = {30_000: 1, 3_000: 10, 64: 200, 1: 2000}  # calls timed together a round


def main(rounds=40, rev=None):
    if rev is not None:
        sys.path.insert(0, reference.export(rev))
    import mocap
    from bench.test_chains import L, TOL, straight, targets_ball_07, targets_fk  # (it imports mocap: after the path is set)

    print(f"mocap from {Path(mocap.__file__).parent.parent}")
    numba.set_num_threads(1)
    fabrik = reference.kernels_of(reference.RELEASE_BEFORE, "fabrik")
    for label, targets_of in (("FK-reachable targets", targets_fk), ("targets in the ball of 0.7 L", targets_ball_07)):
        print(label)
        side_by_side(mocap.solve_chains, fabrik, targets_of(SIZES[0], np.random.default_rng(1)), straight(SIZES[0]), rounds, L, TOL, rev)


def side_by_side(solve_chains, fabrik, all_targets, all_start, rounds, length, tolerance, rev=None):
    """Print the rates of ``solve_chains`` (here) and of the release before's ``fabrik`` kernels at
    each of ``SIZES``, on the first n chains of ``all_start`` and ``all_targets``, best of ``rounds``,
    and one chain's time over the batch's per chain; ``length``: the chains'; ``rev``: the revision
    of ``solve_chains`` (None: this checkout)."""
    per_chain = {}
    for n in SIZES:
        targets, start = all_targets[:n].copy(), all_start[:n].copy()
        out, iterations, residual = np.empty_like(start), np.empty(n, np.int64), np.empty(n)

        def release_before():  # its mocap.solve_chains for free chains, less the shape checks
            lengths = np.empty((n, start.shape[1] - 1))
            assert np.isfinite(targets).all()
            fabrik.bone_lengths(lengths, start)
            assert np.isfinite(lengths).all() and (lengths > 0).all()
            fabrik.solve_chains(out, iterations, residual, start, lengths, targets, tolerance, 50, 0.0)

        def here():
            return solve_chains(start, targets, tolerance=tolerance, max_iterations=50)

        solved = here()
        release_before()
        assert np.abs(solved.positions - out).max() <= 1e-12 * length
        if n == SIZES[0]:
            cached_symbols.distinct(reference.RELEASE_BEFORE, ("fabrik.solve_chains", "fabrik.bone_lengths"), rev)

        def repeated(call, k=CALLS[n]):
            return lambda: [call() for _ in range(k)]

        best = reference.best_of({"here": repeated(here), "release before": repeated(release_before)}, rounds, time.process_time)
        print(f"{n} chains a call:")
        for name, s in best.items():
            s /= CALLS[n]
            per_chain[name, n] = s / n
            print(f"  {name}: {s * 1e6:.1f} us a call, {n / s / 1e6:.3f} M solves/s")
        print(f"  here / release before: {best['release before'] / best['here']:.3f} of its speed")
    for name in ("here", "release before"):
        print(f"{name}: one chain a call takes {per_chain[name, 1] / per_chain[name, SIZES[0]]:.1f}x the per-chain time in "
              f"a batch of {SIZES[0]:,}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40, *sys.argv[2:3])
