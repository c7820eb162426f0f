"""Which point of a foot on the ground holds it: the heel or the toe, frame by frame."""

import math

import numpy as np

from .jit import exact_kernel, kernel
from .limb import bend_sines, soft_reach, wrap
from .measures import bend_angles, sharp_dips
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


@exact_kernel(inline=True)
def _least(a, b):
    """np.minimum's: ``a`` where it is no larger or NaN."""
    return a if a <= b or math.isnan(a) else b


@exact_kernel(inline=True)
def _most(a, b):
    """np.maximum's: ``a`` where it is no smaller or NaN."""
    return a if a >= b or math.isnan(a) else b


@exact_kernel(inline=True)
def _clip(x, lo, hi):
    """np.clip's: ``x`` raised to ``lo``, then lowered to ``hi`` (NaN stays)."""
    x = x if math.isnan(x) or x > lo else lo
    return x if math.isnan(x) or x < hi else hi


@exact_kernel(inline=True)
def _length(x, y, z):
    """|(x, y, z)| summed as ``mocap.arrays.norms`` (numpy's einsum) sums it."""
    return math.sqrt((x * x + z * z) + y * y)


@exact_kernel(inline=True)
def _bent(d, upper, lower):
    """Radians a hinge of bones ``upper`` and ``lower`` long is bent (0 straight) with its ends ``d`` apart."""
    return math.pi - math.acos(_clip((upper * upper + lower * lower - d * d) / (2.0 * upper * lower), -1.0, 1.0))


@exact_kernel
def knee_shape(targets, ankles, hips, source, joints, knee, hip, weights, rest, floor, slope, up, across, near, slack,
               soft_bend, margin, tolerance, smoothing, passes):
    """A held leg's ankle targets changed so that its knee's change from the capture's bend is
    smooth in time; returns how many frames moved. IEEE-exact: numpy's and scipy's numbers.

    targets: (F, 3) in and out; ankles, hips: (F, 3) the leg's ankle and hip as the legs are;
    source: (F, J, 3) the captured positions; joints: (K,) the foot's joints, its ankle first
    (``knee``, ``hip`` the leg's others); weights: (F,) how firmly each frame holds the foot.
    The frames it moves are those held (``weights`` > 0) whose target lies more than
    ``tolerance`` from the ankle. The foot where its target puts it (its joints moved as the
    ankle) gives each frame's room to sink: its sole's clearance over the floor (``floor`` plus
    the slope (2,) along the ``across`` (2,) axes; ``rest`` (K,) each joint's height over the
    sole) and each joint's height over the lowest it comes to within ``near`` (odd) frames
    about it, held, between 0 and ``slack``. The capture's bend from the source's hip-to-ankle
    distance, never straighter than ``soft_bend``; the bend the target asks, and the least it
    may (the target lowered along ``up`` (3,), an axis, by its room, never further than
    ``margin`` of the leg from the hip where it was nearer); the change between them
    correlated with ``smoothing`` (2 R + 1,) symmetric weights (scipy's order and "nearest"
    edges), brought back within those, ``passes`` times; each frame it moves is lowered along
    ``up`` by what bends its knee that much (at most its room)."""
    n, k, j = targets.shape[0], joints.shape[0], joints[0]
    axis = 0
    for i in range(1, 3):
        if abs(up[i]) > abs(up[axis]):
            axis = i
    sign, h0, h1 = up[axis], across[0], across[1]
    held = np.zeros(n, np.bool_)
    count = 0
    for f in range(n):
        if weights[f] > 0.0:
            dx, dy, dz = abs(targets[f, 0] - ankles[f, 0]), abs(targets[f, 1] - ankles[f, 1]), abs(targets[f, 2] - ankles[f, 2])
            held[f] = not (math.isnan(dx) or math.isnan(dy) or math.isnan(dz)) and (dx > tolerance or dy > tolerance or dz > tolerance)
            count += held[f]
    if count == 0:
        return 0
    half = near // 2
    held_heights, room = np.empty((k, n + 2 * half)), np.empty(n)  # (inf where not held; the edge frames repeated)
    for f in range(n):
        for i in range(k):
            p = joints[i]
            h = sign * (source[f, p, axis] + (targets[f, axis] - source[f, j, axis]))
            held_heights[i, half + f] = h if held[f] else math.inf
            g0 = source[f, p, h0] + (targets[f, h0] - source[f, j, h0])
            g1 = source[f, p, h1] + (targets[f, h1] - source[f, j, h1])
            c = h - rest[i] - floor - (slope[0] * g0 + slope[1] * g1)
            room[f] = c if i == 0 else _least(room[f], c)
    held_heights[:, :half] = held_heights[:, half:half + 1]
    held_heights[:, half + n:] = held_heights[:, half + n - 1:half + n]
    low = np.full((k, n), math.inf)  # each point's lowest over the ``near`` frames about each, held
    for i in range(k):
        for o in range(2 * half + 1):
            for f in range(n):
                x = held_heights[i, f + o]
                low[i, f] = x if x < low[i, f] else low[i, f]
    for f in range(n):
        if held[f]:
            above = 0.0
            for i in range(k):
                a = held_heights[i, half + f] - low[i, f]
                above = a if i == 0 else _least(above, a)
            room[f] = _clip(_least(room[f], above), 0.0, slack)
    thigh = _length(source[0, knee, 0] - source[0, hip, 0], source[0, knee, 1] - source[0, hip, 1], source[0, knee, 2] - source[0, hip, 2])
    shin = _length(source[0, j, 0] - source[0, knee, 0], source[0, j, 1] - source[0, knee, 1], source[0, j, 2] - source[0, knee, 2])
    reach = margin * (thigh + shin)
    captured, rise, d, change, lo = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for f in range(n):
        captured[f] = _most(_bent(_length(source[f, j, 0] - source[f, hip, 0], source[f, j, 1] - source[f, hip, 1],
                                          source[f, j, 2] - source[f, hip, 2]), thigh, shin), soft_bend)
        lx, ly, lz = targets[f, 0] - hips[f, 0], targets[f, 1] - hips[f, 1], targets[f, 2] - hips[f, 2]
        d[f] = _length(lx, ly, lz)
        rise[f] = sign * (lx if axis == 0 else ly if axis == 1 else lz)
        change[f] = _bent(d[f], thigh, shin) - captured[f]
        lowered = math.sqrt(_most(d[f] * d[f] - 2.0 * room[f] * rise[f] + room[f] * room[f], 0.0))
        lo[f] = _bent(_least(lowered, _most(d[f], reach)), thigh, shin) - captured[f] if held[f] else change[f]
    r = (smoothing.shape[0] - 1) // 2
    smooth, padded, step = change.copy(), np.empty(n + 2 * r), np.empty(n)
    for _ in range(passes):  # (scipy's correlate1d: the centre, then the pairs from the outermost in, "nearest" edges)
        padded[:r] = smooth[0]
        padded[r:r + n] = smooth
        padded[r + n:] = smooth[n - 1]
        for f in range(n):
            step[f] = padded[r + f] * smoothing[r]
        for q in range(r, 0, -1):
            for f in range(n):
                step[f] += (padded[r + f - q] + padded[r + f + q]) * smoothing[r - q]
        for f in range(n):
            smooth[f] = _clip(step[f], lo[f], change[f])
    moved = 0
    for f in range(n):
        if smooth[f] != change[f]:
            want = math.sqrt(thigh * thigh + shin * shin + 2.0 * thigh * shin * math.cos(captured[f] + smooth[f]))
            b = rise[f]
            v = _clip(b + math.sqrt(_most(b * b - d[f] * d[f] + want * want, 0.0)), 0.0, room[f])
            for i in range(3):
                targets[f, i] -= v * up[i]
            moved += 1
    return moved


@exact_kernel
def strained_dips(out, positions, rotations, source_positions, source_rotations, legs, hinges, scales, source_scales, lo, hi,
                  inside, w, dip_deg, extra):
    """out (F,) bool, set where a leg's knee dips sharply more often than the capture's by more than ``extra``.

    positions, rotations: (F, J, 3), (F, J, 4) the working pose (world); source_*: the capture's;
    legs: (L, 3) hip, knee and ankle joints; hinges: (L, 3) their hinge axes; scales,
    source_scales: (L,) each leg's bones' lengths multiplied in either pose's frame 0
    (``mocap.edit.limb.bone_scale``). Each knee's signed bends over frames ``[lo, hi)`` in either
    pose (``bend_sines``, ``measures.bend_angles``), their sharp dips (``measures.sharp_dips``, ``w``
    frames either side, ``dip_deg``) counted at the ``inside`` (F,) bool frames; where the working
    pose's count passes the capture's plus ``extra``, its dips there are set in ``out``."""
    n = hi - lo
    if n < 2 * w + 1:
        return
    frames = np.arange(lo, hi)
    sines, bend, dips = np.empty((n, 1)), np.empty((n, 1)), np.empty((n, 1), np.bool_)
    for k in range(legs.shape[0]):
        limb, hinge = legs[k:k + 1], hinges[k:k + 1]
        counts = [0, 0]
        for side in range(2):
            p, r, scale = (source_positions, source_rotations, source_scales) if side == 0 else (positions, rotations, scales)
            bend_sines(sines, p, r, frames, limb, hinge, scale[k:k + 1])
            bend_angles(bend, p, frames, limb, sines, scale[k:k + 1])
            sharp_dips(dips, bend, w, dip_deg)
            for i in range(n):
                if dips[i, 0] and inside[lo + i]:
                    counts[side] += 1
        if counts[1] > counts[0] + extra:
            for i in range(n):
                if dips[i, 0] and inside[lo + i]:
                    out[lo + i] = True


@exact_kernel
def held_drop(drop, targets, hips, shift, held, reach, axis, sign, most):
    """drop: (F,) in and out, raised to how far the pelvis must come down for a held foot's
    ankle to lie within ``reach`` of its hip (``mocap.edit.feet.pelvis_drop``'s per foot, at most
    ``most``). targets: (F, 3) the ankle's; hips: (F, 3) the hip's, less ``shift`` (F, 3) where
    that has rows (else (0, 3)); held: (F,) bool; axis, sign: the up axis; numpy's numbers."""
    shifted = shift.shape[0] > 0
    for f in range(targets.shape[0]):
        hx, hy, hz = hips[f, 0], hips[f, 1], hips[f, 2]
        if shifted:
            hx, hy, hz = hx - shift[f, 0], hy - shift[f, 1], hz - shift[f, 2]
        dx, dy, dz = targets[f, 0] - hx, targets[f, 1] - hy, targets[f, 2] - hz
        rise = sign * (dx if axis == 0 else dy if axis == 1 else dz)
        far = (dx * dx + dz * dz) + dy * dy  # (numpy's einsum order)
        disc = rise * rise - far + reach * reach
        need = -rise - math.sqrt(_most(disc, 0.0))
        v = _clip(need, 0.0, most) if held[f] and far > reach * reach and disc >= 0 else 0.0
        drop[f] = _most(drop[f], v)


@exact_kernel
def floor_raise(out, targets, source, joints, rest, floor, slope, sloped, axis, sign, h0, h1):
    """out (F,): how far to raise a foot's ankle ``targets`` (F, 3) for its sole to go no lower
    than the ground nor than the capture's own sole there (``mocap.edit.feet.kept_over_floor``):
    its ``joints`` (K,) in ``source`` (F, J, 3), moved with the ankle, each ``rest`` (K,) above
    the sole; the ground ``floor`` plus, where ``sloped``, ``slope`` (2,) along the axes ``h0``,
    ``h1`` across the up ``axis`` (``sign``); numpy's numbers."""
    for f in range(targets.shape[0]):
        a = source[f, joints[0]]
        mx, my, mz = targets[f, 0] - a[0], targets[f, 1] - a[1], targets[f, 2] - a[2]
        here, moved = math.inf, math.inf
        for k in range(joints.shape[0]):
            p = source[f, joints[k]]
            q0, q1, q2 = p[0] + mx, p[1] + my, p[2] + mz
            q = (q0 if axis == 0 else q1 if axis == 1 else q2)
            c = sign * p[axis] - rest[k] - floor
            d = sign * q - rest[k] - floor
            if sloped:
                c -= slope[0] * p[h0] + slope[1] * p[h1]
                qh0 = q0 if h0 == 0 else q1 if h0 == 1 else q2
                qh1 = q0 if h1 == 0 else q1 if h1 == 1 else q2
                d -= slope[0] * qh0 + slope[1] * qh1
            here = c if k == 0 else _least(here, c)
            moved = d if k == 0 else _least(moved, d)
        out[f] = _most(_least(here, 0.0) - moved, 0.0)


@exact_kernel
def points_down(down, speeds, positions, joints, axis, sign, h0, h1, frame_time, low, firm, loose, grow, gap):
    """Where each of P points of a foot is down (``mocap.edit.contacts.point_contacts``), and its speed.

    down: (P, F) bool out; speeds: (P, F) out, each point's speed across the ground (central
    differences, one-sided at the ends), units per second. positions: (F, J, 3); joints: (P,);
    axis, sign: the up axis, h0, h1 the axes across it; frame_time: seconds. A point is low within
    ``low`` of the 2nd percentile of its heights; a contact starts where a low point is slower than
    ``firm`` and grows into the low frames slower than ``loose`` (``hold_contacts``: ``grow``,
    ``gap``). numpy's numbers."""
    n = positions.shape[0]
    height, starts, keeps = np.empty(n), np.empty(n, np.bool_), np.empty(n, np.bool_)
    for p in range(joints.shape[0]):
        j = joints[p]
        if n < 2:
            down[p, :] = False
            speeds[p, :] = 0.0
            continue
        for f in range(n):
            height[f] = sign * positions[f, j, axis]
            a, b = max(f - 1, 0), min(f + 1, n - 1)
            x, y = positions[b, j, h0] - positions[a, j, h0], positions[b, j, h1] - positions[a, j, h1]
            if b - a == 2:
                x, y = x / 2.0, y / 2.0
            speeds[p, f] = math.sqrt(x * x + y * y) / frame_time
        order = np.sort(height)
        at = 2.0 / 100.0 * (n - 1)  # (``mocap.arrays.percentile``'s interpolation)
        lo = int(at)
        hi = min(lo + 1, n - 1)
        top = (order[lo] + (at - lo) * (order[hi] - order[lo])) + low
        for f in range(n):
            starts[f] = height[f] <= top and speeds[p, f] <= firm
            keeps[f] = height[f] <= top and speeds[p, f] <= loose
        hold_contacts(down[p], starts, keeps, grow, gap)


@exact_kernel(inline=True)
def _percentile(order, q):
    """The ``q``th percentile of the ascending ``order`` (N,), N > 0 (``mocap.arrays.percentile``'s numbers)."""
    n = order.shape[0]
    at = q / 100.0 * (n - 1)
    lo = int(at)
    hi = min(lo + 1, n - 1)
    return order[lo] + (at - lo) * (order[hi] - order[lo])


@exact_kernel
def ankle_rest(positions, joints, axis, sign, flat):
    """A foot's ankle's height over the lowest of the joints below it (``joints`` (K,), K > 1, the
    ankle first, in ``positions`` (F, J, 3), F > 0; the up ``axis``, ``sign``) in the frames its
    height is at most its ``flat``th percentile: their median, at least 0
    (``mocap.edit.feet._ankle_rest``); numpy's numbers."""
    n = positions.shape[0]
    ankle, over = np.empty(n), np.empty(n)
    for f in range(n):
        ankle[f] = sign * positions[f, joints[0], axis]
    top = _percentile(np.sort(ankle), flat)
    m = 0
    for f in range(n):
        if ankle[f] <= top:
            low = math.inf
            for k in range(1, joints.shape[0]):
                low = min(low, sign * positions[f, joints[k], axis])
            over[m] = ankle[f] - low
            m += 1
    order = np.sort(over[:m])
    k = m // 2
    mid = (order[k - 1] + order[k]) / 2.0 if m % 2 == 0 else order[k]
    return 0.0 if 0.0 > mid else mid  # (Python's max(mid, 0.0))


@exact_kernel
def sole_floor(positions, joints, rest, axis, sign, q):
    """The ``q``th percentile over frames of the lowest sole point of the feet (``joints`` (K,)
    their ``foot_joints``, one foot's after the other's, each ``rest`` (K,) above its sole) in
    ``positions`` (F, J, 3), F > 0 (``mocap.edit.feet.captured_floor``); numpy's numbers."""
    n = positions.shape[0]
    lowest = np.empty(n)
    for f in range(n):
        low = math.inf
        for k in range(joints.shape[0]):
            low = min(low, sign * positions[f, joints[k], axis] - rest[k])
        lowest[f] = low
    return _percentile(np.sort(lowest), q)


@exact_kernel
def lowest_sole(out, positions, joints, rest, axis, sign):
    """out (F,): the height of a foot's lowest sole point, the least over its ``joints`` (K,) of
    their heights (``sign`` times coordinate ``axis``) in ``positions`` (F, J, 3) less ``rest``
    (K,) (``mocap.edit.feet.lowest_sole``; numpy's numbers, a NaN kept)."""
    for f in range(positions.shape[0]):
        low = sign * positions[f, joints[0], axis] - rest[0]
        for k in range(1, joints.shape[0]):
            low = _least(low, sign * positions[f, joints[k], axis] - rest[k])
        out[f] = low
