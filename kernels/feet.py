"""Which point of a foot on the ground holds it: the heel or the toe, frame by frame."""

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
