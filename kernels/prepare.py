"""What the FABRIK solves do to a chain before solving it: the checks of its input, its offsets
from its base in units of a power of two, and targets far out of reach pulled in.

- Scale: a chain is solved on its points' offsets from its base (point 0) divided by ``scale``, the
  power of two above the largest (exact: offsets within (-1, 1)), so that no finite input overflows
  a square and the guards against tiny distances are relative to the chain's size; the solution
  is multiplied back (exact) and the base added.
- Far targets: a target or pole farther than ``FAR`` reaches from its chain's base is first moved
  in to that distance along its line (the chain points straight at it as at any target out of
  reach); the residual is measured to the target as given.
- Checks: a status code per chain, the first check it fails in this order (``mocap.chains`` raises
  the first over the batch, with its message): READY (0), ``TARGET_NOT_FINITE``,
  ``POSITION_NOT_FINITE``, ``POLE_NOT_FINITE``, ``SPAN_OVERFLOW`` (offsets from the base reach
  2**1022), ``ZERO_LENGTH`` (a bone, lost in rounding or not), ``TARGET_OVERFLOW`` and
  ``POLE_OVERFLOW`` (the distance from the base overflows), ``FRAME_OFF_BONE`` (limited chains: a
  start frame's z not along its bone). A chain not READY is not solved.

Every helper here is inlined into the solves (``jit.kernel(inline=True)``): called, with the arrays
counted at each call, the preparation of a 10-link chain cost a third more.
"""

import math

from .jit import kernel

FAR = 1e6  # reaches: a target or pole farther than this from its chain's base is moved in along its line
READY = 0
TARGET_NOT_FINITE = 1
POSITION_NOT_FINITE = 2
POLE_NOT_FINITE = 3
SPAN_OVERFLOW = 4
ZERO_LENGTH = 5
TARGET_OVERFLOW = 6
POLE_OVERFLOW = 7
FRAME_OFF_BONE = 8
SPAN = 8  # chains a span at the least: each span allocates its own scratch (at 64 chains, one a span, it cost 15 %)


@kernel(inline=True)
def norm(x, y, z):
    """The length of ``(x, y, z)``; finite wherever it is, however large the components (those
    whose squares overflow are measured scaled)."""
    r = math.sqrt(x * x + y * y + z * z)
    if r == math.inf:
        m = max(abs(x), abs(y), abs(z))
        x, y, z = x / m, y / m, z / m
        r = m * math.sqrt(x * x + y * y + z * z)
    return r


@kernel(inline=True)
def _finite_path(points, b):
    """Whether ``points[:, b]`` (points (F, B, 3)) is finite."""
    for f in range(points.shape[0]):
        if not (math.isfinite(points[f, b, 0]) and math.isfinite(points[f, b, 1]) and math.isfinite(points[f, b, 2])):
            return False
    return True


@kernel(inline=True)
def offsets(local, positions, b):
    """``(status, scale)``: chain ``b`` of ``positions`` (B, n, 3) as offsets from its point 0 over
    ``scale`` into ``local`` (n, 3) (see the module); status POSITION_NOT_FINITE or SPAN_OVERFLOW
    where it cannot be."""
    bx, by, bz = positions[b, 0, 0], positions[b, 0, 1], positions[b, 0, 2]
    extent = 0.0
    finite = True
    for k in range(positions.shape[1]):
        x, y, z = positions[b, k, 0], positions[b, k, 1], positions[b, k, 2]
        finite &= math.isfinite(x) & math.isfinite(y) & math.isfinite(z)
        x, y, z = x - bx, y - by, z - bz
        local[k, 0], local[k, 1], local[k, 2] = x, y, z
        extent = max(extent, abs(x), abs(y), abs(z))
    if not finite:
        return POSITION_NOT_FINITE, 1.0
    if not extent < 2.0 ** 1022:
        return SPAN_OVERFLOW, 1.0
    scale = math.ldexp(1.0, math.frexp(extent)[1])
    inverse = 1.0 / scale  # exact where finite (a power of two): multiplying by it is dividing by scale
    for k in range(local.shape[0]):
        if inverse < math.inf:
            local[k, 0], local[k, 1], local[k, 2] = local[k, 0] * inverse, local[k, 1] * inverse, local[k, 2] * inverse
        else:
            local[k, 0], local[k, 1], local[k, 2] = local[k, 0] / scale, local[k, 1] / scale, local[k, 2] / scale
    return READY, scale


@kernel(inline=True)
def bones(lengths, local):
    """``(status, reach)``: the bone lengths of the chain ``local`` (n, 3) into ``lengths`` (n - 1,)
    up to the first of zero length (status ZERO_LENGTH), and their sum."""
    reach = 0.0
    for k in range(local.shape[0] - 1):
        dx = local[k + 1, 0] - local[k, 0]
        dy = local[k + 1, 1] - local[k, 1]
        dz = local[k + 1, 2] - local[k, 2]
        lengths[k] = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not lengths[k] > 0.0:
            return ZERO_LENGTH, reach
        reach += lengths[k]
    return READY, reach


@kernel(inline=True)
def goal(tx, ty, tz, bx, by, bz, scale, reach):
    """``(x, y, z, far, finite)``: the point ``t`` as a solve of the chain based at ``b`` takes it,
    its offset from ``b`` over ``scale``, moved in to ``FAR`` times ``reach`` (in the chain's
    scaled units) along its line if it lies farther (``far``); ``finite``: whether its distance
    from ``b`` is (else the offset is not)."""
    x, y, z = tx - bx, ty - by, tz - bz
    d = norm(x, y, z)
    far = d > FAR * reach * scale
    if far:
        s = FAR * reach * scale / d
        x, y, z = x * s, y * s, z * s
    return x / scale, y / scale, z / scale, far, math.isfinite(d)


@kernel(inline=True)
def _distances_finite(points, b, bx, by, bz):
    """Whether the distance of each of ``points[:, b]`` (points (F, B, 3)) from ``(bx, by, bz)`` is
    finite as ``norm`` measures it (offsets within 2**1022 are: no square root is needed)."""
    for f in range(points.shape[0]):
        x, y, z = points[f, b, 0] - bx, points[f, b, 1] - by, points[f, b, 2] - bz
        if not (max(abs(x), abs(y), abs(z)) < 2.0 ** 1022 or math.isfinite(norm(x, y, z))):
            return False
    return True


@kernel(inline=True)
def chain(local, lengths, positions, targets, poles, b):
    """``(status, scale, reach)``: chain ``b`` of ``positions`` (B, n, 3), checked (see the module)
    against its targets (F, B, 3) and poles (F, B, 3, or 0 rows for none), into ``local`` (n, 3)
    and its bones' lengths (n - 1,) in units of ``scale``, ``reach`` their sum."""
    if not _finite_path(targets, b):
        return TARGET_NOT_FINITE, 1.0, 0.0
    status, scale = offsets(local, positions, b)
    if status != POSITION_NOT_FINITE and not _finite_path(poles, b):
        status = POLE_NOT_FINITE
    if status != READY:
        return status, scale, 0.0
    status, reach = bones(lengths, local)
    if status != READY:
        return status, scale, reach
    bx, by, bz = positions[b, 0, 0], positions[b, 0, 1], positions[b, 0, 2]
    if not _distances_finite(targets, b, bx, by, bz):
        return TARGET_OVERFLOW, scale, reach
    if not _distances_finite(poles, b, bx, by, bz):
        return POLE_OVERFLOW, scale, reach
    return READY, scale, reach


@kernel(inline=True)
def placed(points, f, b, local, scale, bx, by, bz):
    """``points[f, b]`` (points (F, B, n, 3)) = the chain ``local`` (n, 3) in the world: times
    ``scale``, plus its base ``b``."""
    for k in range(local.shape[0]):
        points[f, b, k, 0] = local[k, 0] * scale + bx
        points[f, b, k, 1] = local[k, 1] * scale + by
        points[f, b, k, 2] = local[k, 2] * scale + bz


@kernel(inline=True)
def spans(n_chains):
    """How many spans a solve of ``n_chains`` chains (or trees) is cut into over the threads: up to
    64, of at least ``SPAN`` chains each."""
    return min((n_chains + SPAN - 1) // SPAN, 64)
