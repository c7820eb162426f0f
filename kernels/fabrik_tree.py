"""FABRIK on trees with several end effectors and sub-bases (paper section 4.1, thesis Alg. 4.8).

The tree is the part of a skeleton the effectors need: K joints in an order where
``parents[k] < k``, joint 0 the fixed base. Per iteration:

- forward stage, leaves to base (descending index): an effector goes onto its target; any other
  joint goes to the weighted centroid of the positions its children propose for it (each child
  proposes the point at bone length on the line towards the joint's current position: a sub-base
  with one child is plain FABRIK); the base is not moved;
- backward stage, base to leaves (ascending index): each joint back onto the line from its
  parent's new position, at bone length.

Children weigh in by the total weight of the effectors below them. The best pose seen (smallest
largest effector distance) is kept; iterations used and that residual are returned.
"""

import math

import numpy as np

from . import prepare
from .fabrik import _copy, _place, toward
from .jit import kernel, prange


@kernel
def solve_tree(points, best, sums, lengths, parents, effector_of, subtree_weight, targets, tolerance,
               max_iterations, min_change):
    """Solve one tree in place.

    points: (K, 3) start pose in, solution out. best: (K, 3) and sums: (K, 4) scratch (sums
    gathers the weighted proposals and, in its last column, their weights). lengths: (K,)
    distance of each joint to its parent (lengths[0] unused). parents: (K,). effector_of: (K,)
    row of ``targets`` for effectors, -1 otherwise. subtree_weight: (K,) weight of the effectors at and below each joint.
    targets: (E, 3). Returns ``(iterations, residual)``, the largest effector distance.
    """
    n = points.shape[0]
    bx, by, bz = points[0, 0], points[0, 1], points[0, 2]
    residual = _largest_distance(points, effector_of, targets)
    _copy(best, points)
    best_residual = residual
    iterations = 0
    while iterations < max_iterations and best_residual > tolerance:
        iterations += 1
        for k in range(n):
            sums[k, 0] = sums[k, 1] = sums[k, 2] = sums[k, 3] = 0.0
        for k in range(n - 1, 0, -1):
            e = effector_of[k]
            if e >= 0:
                points[k, 0], points[k, 1], points[k, 2] = targets[e, 0], targets[e, 1], targets[e, 2]
            elif sums[k, 3] > 0.0:
                points[k, 0] = sums[k, 0] / sums[k, 3]
                points[k, 1] = sums[k, 1] / sums[k, 3]
                points[k, 2] = sums[k, 2] / sums[k, 3]
            p = parents[k]
            x, y, z = toward(points, p, k, lengths[k])  # where this child would put its parent
            w = subtree_weight[k]
            sums[p, 0] += w * x
            sums[p, 1] += w * y
            sums[p, 2] += w * z
            sums[p, 3] += w
        points[0, 0], points[0, 1], points[0, 2] = bx, by, bz
        for k in range(1, n):
            _place(points, k, parents[k], lengths[k])
        new = _largest_distance(points, effector_of, targets)
        if new < best_residual:
            _copy(best, points)
            best_residual = new
        if residual - new < min_change:
            break
        residual = new
    _copy(points, best)
    return iterations, best_residual


@kernel
def _largest_distance(points, effector_of, targets):
    worst = 0.0
    for k in range(points.shape[0]):
        e = effector_of[k]
        if e >= 0:
            d = math.sqrt((points[k, 0] - targets[e, 0]) ** 2 + (points[k, 1] - targets[e, 1]) ** 2
                          + (points[k, 2] - targets[e, 2]) ** 2)
            worst = max(worst, d)
    return worst


@kernel(parallel=True)
def solve_trees(points, iterations, residuals, status, positions, lengths, parents, effector_of, subtree_weight, targets,
                tolerance, max_iterations, min_change):
    """Solve B trees of one topology, each prepared as ``kernels.prepare`` prepares a chain: offsets
    from joint 0 in units of a power of two, targets beyond ``FAR`` times their effector's path
    length from joint 0 pulled in.

    points: (B, K, 3) out. iterations: (B,) int out. residuals: (B,) out, the largest effector
    distance to its target (pulled in). status: (B,) out, each tree's ``kernels.prepare`` status
    (READY, POSITION_NOT_FINITE, SPAN_OVERFLOW or TARGET_OVERFLOW; a tree not READY is not
    solved). positions: (B, K, 3) start poses. lengths: (B, K) each joint's distance to its parent
    (lengths[:, 0] unused). parents, effector_of, subtree_weight: (K,). targets: (B, E, 3).
    tolerance, min_change: in the positions' units.
    """
    n_trees, n = positions.shape[0], positions.shape[1]
    n_blocks = prepare.spans(n_trees)
    placed = points.reshape((1,) + points.shape)
    for block in prange(n_blocks):
        local = np.empty((n, 3))
        best = np.empty((n, 3))
        sums = np.empty((n, 4))
        scaled = np.empty(n)
        goals = np.empty((targets.shape[1], 3))
        for b in range(block * n_trees // n_blocks, (block + 1) * n_trees // n_blocks):
            code, scale = prepare.offsets(local, positions, b)
            bx, by, bz = positions[b, 0, 0], positions[b, 0, 1], positions[b, 0, 2]
            for k in range(n):
                scaled[k] = lengths[b, k] / scale
            for k in range(n):
                e = effector_of[k]
                if e >= 0 and code == prepare.READY:
                    reach = 0.0
                    j = k
                    while j > 0:
                        reach += scaled[j]
                        j = parents[j]
                    goals[e, 0], goals[e, 1], goals[e, 2], _, finite = prepare.goal(targets[b, e, 0], targets[b, e, 1],
                                                                                    targets[b, e, 2], bx, by, bz, scale, reach)
                    if not finite:
                        code = prepare.TARGET_OVERFLOW
            status[b] = code
            if code != prepare.READY:
                continue
            it, res = solve_tree(local, best, sums, scaled, parents, effector_of, subtree_weight, goals, tolerance / scale,
                                 max_iterations, min_change / scale)
            prepare.placed(placed, 0, b, local, scale, bx, by, bz)
            iterations[b] = it
            residuals[b] = res * scale
