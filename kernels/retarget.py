"""Retargeting: the target's world and local rotations from the source's, per frame; local
linear fits of a target capture's values.

Quaternions ``(w, x, y, z)``; see ``mocap.retarget`` for what is matched and why.
"""

import math

import numpy as np

from .jit import kernel, prange
from .rotations import quat_mul


@kernel
def _power(w, x, y, z, f):
    """Unit quaternion to the power ``f``, the short way round."""
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    v = math.sqrt(x * x + y * y + z * z)
    if v < 1e-15:
        return 1.0, 0.0, 0.0, 0.0
    half = math.atan2(v, w) * f
    s = math.sin(half) / v
    return math.cos(half), x * s, y * s, z * s


@kernel(parallel=True)
def compose(world, local, src_world, source_of, offsets, parents, below, share, rest_chain, rest_local):
    """Target rotations, frame by frame.

    world, local: (N, J, 4) out. src_world: (N, Js, 4) the source's world rotations.
    source_of: (J,) the source joint a target joint follows (``W = W_src offset``), or -1.
    offsets: (J, 4). parents: (J,) the target's. below: (J,) for an unmatched joint on a single
    line down to a matched one, that one (else -1): it takes ``share`` (J,) of the turn from its
    parent's frame to that joint's beyond their rest relation ``rest_chain`` (J, 4). Other
    unmatched joints keep ``rest_local`` (J, 4) under their parent.
    """
    for n in prange(world.shape[0]):
        for j in range(world.shape[1]):
            s = source_of[j]
            if s >= 0:
                o = offsets[j]
                world[n, j, 0], world[n, j, 1], world[n, j, 2], world[n, j, 3] = quat_mul(
                    src_world[n, s, 0], src_world[n, s, 1], src_world[n, s, 2], src_world[n, s, 3], o[0], o[1], o[2], o[3])
        for j in range(world.shape[1]):
            p = parents[j]
            if source_of[j] < 0:
                r = rest_local[j]
                w, x, y, z = r[0], r[1], r[2], r[3]
                if p >= 0:
                    pw, px, py, pz = world[n, p, 0], world[n, p, 1], world[n, p, 2], world[n, p, 3]
                    d = below[j]
                    if d >= 0:  # between two matched joints: its share of the turn
                        c = rest_chain[j]
                        tw, tx, ty, tz = quat_mul(pw, -px, -py, -pz, world[n, d, 0], world[n, d, 1], world[n, d, 2], world[n, d, 3])
                        tw, tx, ty, tz = quat_mul(tw, tx, ty, tz, c[0], -c[1], -c[2], -c[3])
                        tw, tx, ty, tz = _power(tw, tx, ty, tz, share[j])
                        w, x, y, z = quat_mul(tw, tx, ty, tz, w, x, y, z)
                    w, x, y, z = quat_mul(pw, px, py, pz, w, x, y, z)
                world[n, j, 0], world[n, j, 1], world[n, j, 2], world[n, j, 3] = w, x, y, z
            if p >= 0:
                local[n, j, 0], local[n, j, 1], local[n, j, 2], local[n, j, 3] = quat_mul(
                    world[n, p, 0], -world[n, p, 1], -world[n, p, 2], -world[n, p, 3],
                    world[n, j, 0], world[n, j, 1], world[n, j, 2], world[n, j, 3])
            else:
                for a in range(4):
                    local[n, j, a] = world[n, j, a]


@kernel(parallel=True)
def local_linear(out, query, data, values, near, at, width, ridge):
    """Per query a local linear fit of the data's values, read at the query.

    out: (N, K) out. query: (N, D) points. data: (M, D) points with ``values`` (M, K). near, at:
    (N, k) each query's nearest data rows (``at``) and their distances (``near``, ascending,
    ``inf`` past the last one found). The fit: over those rows, weights ``exp(-(near / width)^2
    / 2)``, the basis ``1, (data - query) / width``, a ``ridge`` added to the normal equations'
    diagonal (towards 0), read within the range of those rows' values (a fit is free across the
    rows' spread); a query with no row found gets 0.
    """
    p = query.shape[1] + 1
    for n in prange(query.shape[0]):
        gram = np.zeros((p, p))
        rhs = np.zeros((p, values.shape[1]))
        basis = np.empty(p)
        found = 0
        for i in range(near.shape[1]):
            d = near[n, i]
            if not math.isfinite(d):
                break
            found += 1
            w = math.exp(-0.5 * (d / width) ** 2)
            m = at[n, i]
            basis[0] = 1.0
            for c in range(p - 1):
                basis[c + 1] = (data[m, c] - query[n, c]) / width
            for a in range(p):
                wa = w * basis[a]
                for b in range(p):
                    gram[a, b] += wa * basis[b]
                for c in range(values.shape[1]):
                    rhs[a, c] += wa * values[m, c]
        for a in range(p):  # Cholesky, in place (lower), then the two triangular solves
            gram[a, a] += ridge
            for b in range(a):
                gram[a, a] -= gram[a, b] * gram[a, b]
            gram[a, a] = math.sqrt(gram[a, a])
            for r in range(a + 1, p):
                s = gram[r, a]
                for b in range(a):
                    s -= gram[r, b] * gram[a, b]
                gram[r, a] = s / gram[a, a]
        for c in range(values.shape[1]):
            for a in range(p):
                s = rhs[a, c]
                for b in range(a):
                    s -= gram[a, b] * rhs[b, c]
                rhs[a, c] = s / gram[a, a]
            for a in range(p - 1, -1, -1):
                s = rhs[a, c]
                for b in range(a + 1, p):
                    s -= gram[b, a] * rhs[b, c]
                rhs[a, c] = s / gram[a, a]
            low, high = math.inf, -math.inf
            for i in range(found):
                low, high = min(low, values[at[n, i], c]), max(high, values[at[n, i], c])
            out[n, c] = min(max(rhs[0, c], low), high) if found else 0.0
