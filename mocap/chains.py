"""Plain-array FABRIK entry point for single chains (for embedding and benchmarks)."""

from typing import NamedTuple

import numpy as np

from kernels import fabrik


class ChainSolution(NamedTuple):
    """positions: (B, n, 3) or (F, B, n, 3). iterations, residual: (B,) or (F, B): iterations
    used and the end effector's true distance to its target (unreachable: distance minus reach)."""

    positions: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray


def _check_finite(name, a, ok):
    if not ok:
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name} must be finite; found {a[tuple(bad)]} at index {tuple(int(i) for i in bad)}")


def solve_chains(positions, targets, *, tolerance, max_iterations=50, min_change=0.0, poles=None):
    """Solve chains with FABRIK.

    positions: (B, n, 3) start poses; joint 0 of each chain is its fixed base and the bone lengths
    are taken from these positions (they must be > 0). targets: (B, 3), one per chain, or
    (F, B, 3), a path of F targets per chain, each step warm-started from the previous solution.
    tolerance: end effector distance to the target that counts as reached, in the positions'
    units (> 0). max_iterations: cap per solve. min_change: an iteration improving the residual
    by less than this ends the solve (after one restart; see ``kernels.fabrik``).
    poles: optional points, shaped like ``targets``, that each solved chain's middle joint (the
    knee or elbow of a three-joint limb) turns towards, about its base-to-end axis.
    Returns a ``ChainSolution``.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    targets = np.ascontiguousarray(targets, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[2] != 3 or positions.shape[1] < 2:
        raise ValueError(f"positions must have shape (B, n, 3) with n >= 2, found {positions.shape}")
    n_chains = positions.shape[0]
    if targets.shape not in ((n_chains, 3),) and not (targets.ndim == 3 and targets.shape[1:] == (n_chains, 3)):
        raise ValueError(f"targets must have shape ({n_chains}, 3) or (F, {n_chains}, 3), found {targets.shape}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0, found {tolerance}")
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError(f"max_iterations must be a whole number >= 1, found {max_iterations}")
    _check_finite("targets", targets, np.isfinite(targets).all())
    lengths = np.empty(positions.shape[:2] - np.array([0, 1]))
    fabrik.bone_lengths(lengths, positions)
    _check_finite("positions", positions, np.isfinite(lengths).all())
    if not (lengths > 0).all():
        b, k = np.argwhere(~(lengths > 0))[0]
        raise ValueError(f"bone {k} of chain {b} has zero length (joints {k} and {k + 1} coincide)")
    args = (positions, lengths, targets, float(tolerance), int(max_iterations), float(min_change))
    if targets.ndim == 2:
        out = np.empty_like(positions)
        iterations = np.empty(n_chains, np.int64)
        residual = np.empty(n_chains)
        fabrik.solve_chains(out, iterations, residual, *args)
    else:
        out = np.empty((targets.shape[0],) + positions.shape)
        iterations = np.empty(targets.shape[:2], np.int64)
        residual = np.empty(targets.shape[:2])
        fabrik.follow_paths(out, iterations, residual, *args)
    if poles is not None:
        poles = np.ascontiguousarray(poles, dtype=np.float64)
        if poles.shape != targets.shape or not np.isfinite(poles).all():
            raise ValueError(f"poles must be finite and shaped like targets {targets.shape}, found {poles.shape}")
        fabrik.apply_poles(out.reshape(-1, *out.shape[-2:]), poles.reshape(-1, 3))
    return ChainSolution(out, iterations, residual)
