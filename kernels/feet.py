"""Which point of a foot on the ground holds it: the heel or the toe, frame by frame."""

import math

from .jit import kernel


@kernel
def pivots(pivot, down, firm, speed, switch):
    """pivot: (F,) int out: 0 the heel, 1 the toe, -1 neither down. down: (F, 2) bool, each
    point down; firm: (F, 2) bool, down and slower than a contact starts at; speed: (F, 2) their
    speeds. The pivot is whichever is down and slower; it passes to the other only where that one
    is firm and the current one lifts, or the other is ``switch`` times slower."""
    current = -1
    for f in range(down.shape[0]):
        if not (down[f, 0] or down[f, 1]):
            pivot[f] = current = -1
            continue
        best = (1 if speed[f, 1] < speed[f, 0] else 0) if down[f, 0] and down[f, 1] else (1 if down[f, 1] else 0)
        if current < 0 or (best != current and firm[f, best] and (not down[f, current] or speed[f, best] * switch < speed[f, current])):
            current = best
        pivot[f] = current


@kernel
def hold_contacts(out, down, loose, grow, gap):
    """out: (F,) bool: ``down`` (F,) bool with each run of True grown into the ``loose`` (F,)
    frames on either side, at most ``grow`` frames each way, then the runs of False between two
    contacts at most ``gap`` frames long closed."""
    n = down.shape[0]
    out[:] = down
    f = 0
    while f < n:
        if not down[f]:
            f += 1
            continue
        a = f
        while f < n and down[f]:
            f += 1
        lo = a
        while lo > max(a - grow, 0) and loose[lo - 1]:
            lo -= 1
            out[lo] = True
        hi = f
        while hi < min(f + grow, n) and loose[hi]:
            out[hi] = True
            hi += 1
    f = 0
    while f < n:
        if out[f]:
            f += 1
            continue
        a = f
        while f < n and not out[f]:
            f += 1
        if a > 0 and f < n and f - a <= gap:
            out[a:f] = True


@kernel
def _smoothstep(x):
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@kernel
def _fade(d0, d1, blend, speed):
    """Frames over which a hold's offset with horizontal components (d0, d1) fades: ``blend``, or
    more so that the foot moves no faster than ``speed`` units a frame (at the ease's peak)."""
    return max(blend, int(math.ceil(1.5 * math.hypot(d0, d1) / speed)))


@kernel
def _ease_onto(offset, weight, points, pivot, a, lo, size):
    """Frames [lo, a) before a hold starting at ``a``: the foot eased from its path onto its first
    pivot's place, arriving at rest."""
    p = points[pivot[a]]
    for f in range(lo, a):
        weight[f] = _smoothstep((f - a + size + 1) / (size + 1))
        for i in range(3):
            offset[f, i] = p[a, i] + offset[a, i] - p[f, i]


@kernel
def hold_offsets(offset, weight, points, pivot, starts, stops, blend, speed, h0, h1):
    """How far to move a foot, and how much, so that it stays put while it is down.

    offset: (F, 3) out, world units added to the captured ankle; weight: (F,) out, how much of
    it applies. points: (2, F, 3) the captured heel and toe; pivot: (F,) 0 the heel, 1 the toe
    holds the foot (``pivots``); holds ``[starts[k], stops[k])`` (K,). Over a hold each pivot is
    kept still: the first at its mean place over its turn, each next where the foot has put it, so
    the foot never jumps. The foot is eased onto the first hold and, from rest, off each hold onto
    its captured path and onto the next (arriving at rest), over at least ``blend`` frames and
    no faster than ``speed`` units a frame along axes ``h0``, ``h1`` (the ground's); across a
    lift of at most ``2 blend`` frames it is carried from one hold to the next, no faster.
    """
    n, holds = offset.shape[0], starts.shape[0]
    offset[:] = 0.0
    weight[:] = 0.0
    for k in range(holds):
        a, b = starts[k], stops[k]
        u = a
        while u < b:
            v = u + 1
            while v < b and pivot[v] == pivot[u]:
                v += 1
            p = points[pivot[u]]
            for i in range(3):
                if u == a:
                    lock = 0.0
                    for f in range(u, v):
                        lock += p[f, i]
                    lock /= v - u
                else:
                    lock = p[u, i] + offset[u - 1, i]
                for f in range(u, v):
                    offset[f, i] = lock - p[f, i]
            weight[u:v] = 1.0
            u = v
    for k in range(holds):
        a, b = starts[k], stops[k]
        if k == 0:
            before = _fade(offset[a, h0], offset[a, h1], blend, speed)
            _ease_onto(offset, weight, points, pivot, a, max(a - before, 0), before)
        last = k + 1 == holds
        nxt = n if last else starts[k + 1]
        if not last and nxt - b <= 2 * blend:  # a short lift: carried from this hold to the next
            x = max(0, _fade(offset[nxt, h0] - offset[b - 1, h0], offset[nxt, h1] - offset[b - 1, h1], blend, speed) - (nxt - b)) // 2
            x = min(x, (b - a) // 2, (stops[k + 1] - nxt) // 2)
            lo, hi = b - 1 - x, nxt + x
            for f in range(lo + 1, hi):
                s = _smoothstep((f - lo) / (hi - lo))
                weight[f] = 1.0
                for i in range(3):
                    offset[f, i] = (1.0 - s) * offset[lo, i] + s * offset[hi, i]
            continue
        out = _fade(offset[b - 1, h0], offset[b - 1, h1], blend, speed)
        into = 0 if last else _fade(offset[nxt, h0], offset[nxt, h1], blend, speed)
        if not last and out + into > nxt - b:  # a lift too short for both: shared in proportion
            out, into = (nxt - b) * out // (out + into), (nxt - b) - (nxt - b) * out // (out + into)
        p = points[pivot[b - 1]]
        for f in range(b, min(b + out, n)):  # the pivot let go as the foot lifts off: from rest, to its path
            weight[f] = 1.0 - _smoothstep((f - b + 1) / (out + 1))
            for i in range(3):
                offset[f, i] = p[b - 1, i] + offset[b - 1, i] - p[f, i]
        if not last:
            _ease_onto(offset, weight, points, pivot, nxt, nxt - into, into)
