"""A slow, obviously correct FABRIK (paper Alg. 1), written separately from the kernels."""

import numpy as np


def fabrik(points, target, tolerance, max_iterations):
    """Returns (points, iterations, residual). points: (n, 3) start pose; base fixed at points[0]."""
    p = [np.array(q, float) for q in points]
    lengths = [np.linalg.norm(p[i + 1] - p[i]) for i in range(len(p) - 1)]
    base = p[0].copy()
    target = np.asarray(target, float)
    if np.linalg.norm(target - base) >= sum(lengths):
        for i in range(len(p) - 1):
            lam = lengths[i] / np.linalg.norm(target - p[i])
            p[i + 1] = (1 - lam) * p[i] + lam * target
        return np.array(p), 0, np.linalg.norm(p[-1] - target)
    iterations = 0
    while np.linalg.norm(p[-1] - target) > tolerance and iterations < max_iterations:
        iterations += 1
        p[-1] = target.copy()
        for i in range(len(p) - 2, -1, -1):
            lam = lengths[i] / np.linalg.norm(p[i + 1] - p[i])
            p[i] = (1 - lam) * p[i + 1] + lam * p[i]
        p[0] = base.copy()
        for i in range(len(p) - 1):
            lam = lengths[i] / np.linalg.norm(p[i + 1] - p[i])
            p[i + 1] = (1 - lam) * p[i] + lam * p[i + 1]
    return np.array(p), iterations, np.linalg.norm(p[-1] - target)


def fabrik_tree(points, parents, effectors, targets, weights, iterations):
    """Tree FABRIK with centroid sub-bases, ``iterations`` full iterations, no early stop.

    points: (K, 3), parents: (K,) with parents[k] < k, joint 0 fixed. effectors: joint per target;
    weights: per joint, the total weight of the effectors at and below it.
    """
    p = [np.array(q, float) for q in points]
    lengths = [0.0] + [np.linalg.norm(p[k] - p[parents[k]]) for k in range(1, len(p))]
    base = p[0].copy()
    goal = dict(zip(effectors, np.asarray(targets, float)))
    for _ in range(iterations):
        proposals = {k: [] for k in range(len(p))}
        for k in range(len(p) - 1, 0, -1):
            if k in goal:
                p[k] = goal[k].copy()
            elif proposals[k]:
                p[k] = sum(w * q for w, q in proposals[k]) / sum(w for w, _ in proposals[k])
            d = p[parents[k]] - p[k]
            proposals[parents[k]].append((weights[k], p[k] + d * lengths[k] / np.linalg.norm(d)))
        p[0] = base.copy()
        for k in range(1, len(p)):
            d = p[k] - p[parents[k]]
            p[k] = p[parents[k]] + d * lengths[k] / np.linalg.norm(d)
    return np.array(p)
