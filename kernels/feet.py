"""Which point of a foot on the ground holds it: the heel or the toe, frame by frame."""

import math

from .jit import kernel
from .limb import soft_reach, wrap
from .rotations import quat_rotate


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
def _ease_onto(offset, weight, landing, points, pivot, a, lo, size):
    """Frames [lo, a) before a hold starting at ``a``: the foot eased from its path onto its first
    pivot's place, arriving at rest."""
    p = points[pivot[a]]
    for f in range(lo, a):
        weight[f] = _smoothstep((f - a + size + 1) / (size + 1))
        landing[f] = a
        for i in range(3):
            offset[f, i] = p[a, i] + offset[a, i] - p[f, i]


@kernel
def hold_offsets(offset, weight, landing, points, pivot, starts, stops, blend, speed, h0, h1):
    """How far to move a foot, and how much, so that it stays put while it is down.

    offset: (F, 3) out, world units added to the captured ankle; weight: (F,) out, how much of
    it applies; landing: (F,) int out, the first frame of the hold each frame eases onto (-1
    where none: held, carried across a lift, leaving a hold or free). points: (2, F, 3) the captured heel and toe;
    pivot: (F,) 0 the heel, 1 the toe holds the foot (``pivots``); holds ``[starts[k], stops[k])``
    (K,). Over a hold each pivot stays put: the first at its mean place over its turn, each next
    where the foot has put it, so the foot never jumps. The foot is eased onto the first hold and onto each next
    (arriving at rest), and off each hold onto its captured path, the hold's last offset fading as
    it lifts off (so it leaves as fast as the capture does: held on at rest, it lagged and
    straightened the knee), over at least ``blend`` frames and no faster than ``speed`` units a
    frame along axes ``h0``, ``h1`` (the ground's); across a lift of at most ``2 blend`` frames it
    is carried from one hold to the next, no faster.
    """
    n, holds = offset.shape[0], starts.shape[0]
    offset[:] = 0.0
    weight[:] = 0.0
    landing[:] = -1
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
            _ease_onto(offset, weight, landing, points, pivot, a, max(a - before, 0), before)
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
        for f in range(b, min(b + out, n)):  # the hold's offset let go as the foot lifts off, at the capture's pace
            weight[f] = 1.0 - _smoothstep((f - b + 1) / (out + 1))
            for i in range(3):
                offset[f, i] = offset[b - 1, i]
        if not last:
            _ease_onto(offset, weight, landing, points, pivot, nxt, nxt - into, into)


@kernel
def heel_rise(targets, turns, ankles, tips, hips, weights, rolls, onset, reach, up, max_rise):
    """Held feet stretched towards a straight knee, softly, frame by frame; returns how many roll.

    targets: (F, 3) in and out, the ankles' targets; turns: (F, 4) out, the world turn of each
    foot (the identity where it does not roll). ankles, tips, hips: (F, 3) the ankles, the toes'
    tips and the hips as the legs are; weights: (F,) how firmly each frame holds its foot (0:
    not at all); rolls: (F,) bool, the toe down; onset: (F,) the hip-to-target distance past
    which the stretch softens; reach: its soft limit (``limb.soft_reach``); up: (3,) unit;
    max_rise: radians. Where a held target lies farther from the hip than ``onset``, the
    distance is brought ``weights`` of the way to the soft limit's: a foot whose toe is down
    turns about the tip of its toes across its length (the foot as it is held: the tip at the
    target's offset from the ankle), heel up, by the smaller such turn and at most ``max_rise``;
    one on its heel alone is lifted straight up."""
    rolled = 0
    for f in range(targets.shape[0]):
        turns[f, 0], turns[f, 1], turns[f, 2], turns[f, 3] = 1.0, 0.0, 0.0, 0.0
        if not weights[f] > 0.0:
            continue
        tx, ty, tz = targets[f, 0], targets[f, 1], targets[f, 2]
        dx, dy, dz = tx - hips[f, 0], ty - hips[f, 1], tz - hips[f, 2]
        far = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not far > onset[f]:
            continue
        near = far - weights[f] * (far - soft_reach(far, onset[f], reach))
        if not rolls[f]:  # the heel lifted straight up (not across the ground) by what brings it that near
            b = dx * up[0] + dy * up[1] + dz * up[2]
            lift = max(-b - math.sqrt(max(b * b - far * far + near * near, 0.0)), 0.0)
            targets[f, 0], targets[f, 1], targets[f, 2] = tx + lift * up[0], ty + lift * up[1], tz + lift * up[2]
            continue
        rolled += 1
        ox, oy, oz = tx + tips[f, 0] - ankles[f, 0], ty + tips[f, 1] - ankles[f, 1], tz + tips[f, 2] - ankles[f, 2]  # the toes
        vx, vy, vz = tx - ox, ty - oy, tz - oz
        cx, cy, cz = hips[f, 0] - ox, hips[f, 1] - oy, hips[f, 2] - oz
        kx, ky, kz = vy * up[2] - vz * up[1], vz * up[0] - vx * up[2], vx * up[1] - vy * up[0]
        size = max(math.sqrt(kx * kx + ky * ky + kz * kz), 1e-300)
        kx, ky, kz = kx / size, ky / size, kz / size  # across the foot: a positive turn about it lifts the heel
        vk = vx * kx + vy * ky + vz * kz
        wx, wy, wz = vk * kx, vk * ky, vk * kz
        a = (vx - wx) * cx + (vy - wy) * cy + (vz - wz) * cz
        b = (ky * vz - kz * vy) * cx + (kz * vx - kx * vz) * cy + (kx * vy - ky * vx) * cz
        q = 0.5 * ((vx * vx + vy * vy + vz * vz) + (cx * cx + cy * cy + cz * cz) - near * near) - (wx * cx + wy * cy + wz * cz)
        base = math.atan2(b, a)
        spread = math.acos(min(max(q / max(math.hypot(a, b), 1e-300), -1.0), 1.0))
        phi = math.inf
        for root in (base - spread, base + spread):  # the turns that make it so, heel up the smaller
            root = wrap(root)
            if root >= 0.0:
                phi = min(phi, root)
        phi = min(phi, max_rise) if math.isfinite(phi) and near < far else 0.0
        c, s = math.cos(0.5 * phi), math.sin(0.5 * phi)
        turns[f, 0], turns[f, 1], turns[f, 2], turns[f, 3] = c, kx * s, ky * s, kz * s
        rx, ry, rz = quat_rotate(c, kx * s, ky * s, kz * s, vx, vy, vz)
        targets[f, 0], targets[f, 1], targets[f, 2] = ox + rx, oy + ry, oz + rz
    return rolled



@kernel
def _bend(d, upper, lower):
    """Radians a hinge whose bones are ``upper`` and ``lower`` long is bent (0 straight) where its
    ends lie ``d`` apart."""
    return math.pi - math.acos(min(max((upper * upper + lower * lower - d * d) / (2.0 * upper * lower), -1.0), 1.0))


@kernel
def _apart(p, q):
    """|p - q| of two (3,) rows."""
    x, y, z = p[0] - q[0], p[1] - q[1], p[2] - q[2]
    return math.sqrt(x * x + y * y + z * z)


@kernel
def landing_bends(targets, across, landing, weights, hips, free, upper, lower):
    """Landing feet whose knees change from their free path only as the hold grows, frame by frame.

    targets: (F, 3) in and out, the ankles' targets; across: (F, 3) how far the hold's weight
    pulls each across the ground; landing: (F,) int, the hold's first frame each frame eases
    onto (``hold_offsets``), -1 for frames left as they are; weights: (F,) the hold's; hips:
    (F, 3); free: (F, 3) where each ankle goes without the hold; upper, lower: the thigh's and
    shin's lengths. A landing frame's knee is to be bent as on its free path, plus ``weights``
    of the change the hold makes at its first frame (bends by the hip-to-ankle distance:
    ``_bend``); its target is taken back along ``across`` by the least share of it (0 to 1) that
    puts it that far from the hip, or by the share that comes nearest."""
    for f in range(targets.shape[0]):
        a = landing[f]
        hx, hy, hz = across[f, 0], across[f, 1], across[f, 2]
        size = hx * hx + hy * hy + hz * hz
        if a < 0 or not size > 0.0:
            continue
        change = _bend(_apart(targets[a], hips[a]), upper, lower) - _bend(_apart(free[a], hips[a]), upper, lower)
        bend = min(max(_bend(_apart(free[f], hips[f]), upper, lower) + weights[f] * change, 0.0), math.pi)
        want = math.sqrt(upper * upper + lower * lower + 2.0 * upper * lower * math.cos(bend))
        cx, cy, cz = targets[f, 0] - hips[f, 0], targets[f, 1] - hips[f, 1], targets[f, 2] - hips[f, 2]
        ch = cx * hx + cy * hy + cz * hz
        root = math.sqrt(max(ch * ch - size * (cx * cx + cy * cy + cz * cz - want * want), 0.0))  # |c - s h| = want
        best, miss = 0.0, math.inf
        for s in (0.0, (ch - root) / size, (ch + root) / size, min(max(ch / size, 0.0), 1.0), 1.0):
            if 0.0 <= s <= 1.0:
                x, y, z = cx - s * hx, cy - s * hy, cz - s * hz
                off = abs(math.sqrt(x * x + y * y + z * z) - want)
                if off < miss:
                    best, miss = s, off
        targets[f, 0], targets[f, 1], targets[f, 2] = targets[f, 0] - best * hx, targets[f, 1] - best * hy, targets[f, 2] - best * hz
