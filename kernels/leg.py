"""A solved leg written into the working pose and checked against its limits in one pass."""

from .anatomy import _cone_out, _hinge_out
from .fk import _refresh_frame
from .jit import kernel, prange
from .pose import _set_frame


@kernel(parallel=True)
def set_and_check(bad, world_pos, world_rot, local_rot, changed, turned, layout, translations, moving, frames, joints, local, same,
                  subtree, hinge, checks, axes, side, neutral, bounds, source_breaks, ankle):
    """``kernels.pose.set_local`` of a limb's ``joints`` (K,) at ``frames`` (N,) (its arguments up to
    ``subtree``), then ``kernels.anatomy.limits_outside``'s R checks (``hinge`` to ``bounds``, on
    the working pose's own columns) at each of those frames.

    bad: (2, N) bool out: ``[0]`` where a check breaks that the capture keeps at that frame
    (``source_breaks`` (R, F) bool, the capture's own breaks of each check: none of them there);
    ``[1]`` where the check at row ``ankle`` breaks and the capture's does not (-1: no such row,
    none)."""
    for i in prange(frames.shape[0]):
        n = frames[i]
        _set_frame(local_rot, changed, turned, n, joints, local[i], same)
        _refresh_frame(world_pos, world_rot, layout, translations, moving, local_rot, n, subtree)
        broken, kept, ankle_bad = False, True, False
        for r in range(hinge.shape[0]):
            a, b, c = checks[r, 0], checks[r, 1], checks[r, 2]
            if hinge[r]:
                out = _hinge_out(world_pos, n, a, b, c, bounds[r, 0], bounds[r, 1])
            else:
                out = _cone_out(world_pos, world_rot, n, a, b, c, axes[r], side[r], neutral[r], bounds[r])
            broken = broken or out
            kept = kept and not source_breaks[r, n]
            if r == ankle:
                ankle_bad = out and not source_breaks[r, n]
        bad[0, i] = broken and kept
        bad[1, i] = ankle_bad
