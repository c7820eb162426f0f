"""pyfabrik in its own environment (its vectormath needs numpy < 2): ``python pyfabrik_peer.py IN OUT``.

IN: an ``.npz`` of start (B, n, 3), targets (B, 3), tolerance and rounds; OUT: an ``.npz`` of the
residuals (B,) and the seconds of the best of ``rounds`` solves of all B, one problem at a time as
pyfabrik is used (no iteration cap). Imports only numpy and pyfabrik.
"""

import sys
import time

import numpy as np


def solve(start, targets, tolerance):
    import pyfabrik
    from vectormath import Vector3

    out = np.empty(len(targets))
    for b, t in enumerate(targets):
        solver = pyfabrik.Fabrik3D([Vector3(*q) for q in start[b]], tolerance)
        solver.move_to(Vector3(*t))
        out[b] = np.linalg.norm(np.array(solver.joints[-1]) - t)
    return out


def main(source, destination):
    data = np.load(source)
    best = np.inf
    for _ in range(int(data["rounds"])):
        t0 = time.perf_counter()
        residuals = solve(data["start"], data["targets"], float(data["tolerance"]))
        best = min(best, time.perf_counter() - t0)
    np.savez(destination, residuals=residuals, seconds=best)


if __name__ == "__main__":
    main(*sys.argv[1:])
