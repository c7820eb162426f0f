"""The hand's reach and the trunk's lean (``mocap.edit.solve``): the eased hand's checks (its
joints' turns from the capture, the elbow's fold, the blend's speed against the bounds), its carry
tries (each try's carried frames and joint-space layer over the arm at the eases, measured against
the arm's speed bounds and its elbow's side, and the try kept written with its marks, in one pass
over the tries) and each timing of the trunk's lean (the lean, the spine's rotations that lay it
and their peak speeds)."""

import math

import numpy as np

from .jit import exact_kernel
from .rotations import quat_mul, quat_rotate


@exact_kernel
def _quat(local_rot, layers, c, e, f, limb, k):
    """Joint ``limb[k]``'s local rotation at frame ``f`` (the ``e``-th eased row) in try ``c``
    (its layer; -1: the working pose's)."""
    if c >= 0:
        return layers[c, e, k, 0], layers[c, e, k, 1], layers[c, e, k, 2], layers[c, e, k, 3]
    j = limb[k]
    return local_rot[f, j, 0], local_rot[f, j, 1], local_rot[f, j, 2], local_rot[f, j, 3]


@exact_kernel
def _turn(aw, ax, ay, az, bw, bx, by, bz):
    """Radians between unit quaternions a and b, the short way round (``mocap.edit.speed.turns``:
    numpy's einsum adds a 4-vector's products as (0 + 2) + (1 + 3))."""
    return 2.0 * math.acos(min(abs((aw * bw + ay * by) + (ax * bx + az * bz)), 1.0))


@exact_kernel
def _over(local_rot, layers, c, slot, limb, lo, hi, bounds, frame_time):
    """The most any joint of ``limb`` (K,) turns a frame over rows ``lo`` to ``hi`` of
    ``local_rot`` (F, J, 4), try ``c``'s layer at the rows ``slot`` (hi - lo,) names (-1: the
    working pose's), against its bound ``bounds`` (K,) rad/s (``mocap.edit.speed.over_bounds``)."""
    if hi - lo < 2:
        return 0.0
    worst = 0.0
    for k in range(limb.shape[0]):
        peak = -math.inf
        bw, bx, by, bz = _quat(local_rot, layers, c if slot[0] >= 0 else -1, max(slot[0], 0), lo, limb, k)
        for r in range(lo + 1, hi):
            s = slot[r - lo]
            aw, ax, ay, az = _quat(local_rot, layers, c if s >= 0 else -1, max(s, 0), r, limb, k)
            peak = max(peak, _turn(aw, ax, ay, az, bw, bx, by, bz))
            bw, bx, by, bz = aw, ax, ay, az
        ratio = peak / frame_time / bounds[k]
        worst = ratio if k == 0 else max(worst, ratio)
    return worst


@exact_kernel
def _bent_back(local_rot, layers, c, at, positions, rotations, translations, moving, offsets, base, limb, elbow, hinge, scale,
               captured, bent):
    """Whether try ``c``'s arm (``_quat``) bends its elbow backwards at any of the eased frames
    ``at`` (E,) (``mocap.edit.limb.bent_back``: its bend's sine against the ``hinge`` axis (3,) in
    the shoulder's frame, over ``scale``, below -``bent`` and ``bent`` below the ``captured`` (E,)
    one): the arm's forward kinematics from the world pose of ``base`` (the shoulder's parent),
    each joint moved by its translation (``moving``'s column of ``translations`` (F, M, 3), else
    its ``offsets`` (J, 3) row)."""
    last = limb.shape[0] - 1
    for e in range(at.shape[0]):
        f = at[e]
        pw, px, py, pz = rotations[f, base, 0], rotations[f, base, 1], rotations[f, base, 2], rotations[f, base, 3]
        ox, oy, oz = positions[f, base, 0], positions[f, base, 1], positions[f, base, 2]
        sw, sx, sy, sz = 1.0, 0.0, 0.0, 0.0
        p0, p1, p2 = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        for k in range(last + 1):
            j = limb[k]
            m = moving[j]
            if m >= 0:
                tx, ty, tz = translations[f, m, 0], translations[f, m, 1], translations[f, m, 2]
            else:
                tx, ty, tz = offsets[j, 0], offsets[j, 1], offsets[j, 2]
            rx, ry, rz = quat_rotate(pw, px, py, pz, tx, ty, tz)
            ox, oy, oz = ox + rx, oy + ry, oz + rz
            pw, px, py, pz = quat_mul(pw, px, py, pz, *_quat(local_rot, layers, c, e, f, limb, k))
            if k == 0:
                p0, sw, sx, sy, sz = (ox, oy, oz), pw, px, py, pz
            if k == elbow:
                p1 = (ox, oy, oz)
            if k == last:
                p2 = (ox, oy, oz)
        ux, uy, uz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
        vx, vy, vz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
        hx, hy, hz = quat_rotate(sw, sx, sy, sz, hinge[0], hinge[1], hinge[2])
        sine = ((uy * vz - uz * vy) * hx + (uz * vx - ux * vz) * hy + (ux * vy - uy * vx) * hz) / scale
        if sine < -bent and sine < captured[e] - bent:
            return True
    return False


@exact_kernel
def carried_rows(out, weights, first, last, carries):
    """out (C, N): ``mocap.edit.solve._carried``'s signed frames for each of ``carries`` (C,), of a
    window of weights ``weights`` (N,) held from row ``first`` to ``last`` (numpy's numbers:
    ``u ** 4`` is libm's ``pow``, as numpy's)."""
    n = weights.shape[0]
    for c in range(carries.shape[0]):
        carry = carries[c]
        for r in range(n):
            row = float(r)
            side = row - first if row < first else max(row - last, 0.0)
            if carry >= 1.0:
                w = weights[r]
                out[c, r] = side * (w * w * w)
            else:
                span = carry * (first + 1.0 if row < first else float(n - last))
                u = 1.0 - min(abs(side) / span, 1.0)
                sign = 1.0 if side > 0.0 else (-1.0 if side < 0.0 else 0.0)
                out[c, r] = sign * span * (0.5 - u ** 4.0 * (u * (u - 3.0) + 2.5))


@exact_kernel
def eased_turns(angles, local_rot, source_local, before, limb, start, held, eased, fold):
    """Whether the elbow (``limb[1]``) of a hand's arm folds in its eases: turns (``_turn``) from
    the capture's ``before`` (N, K, 4) at the ``eased`` rows (E,) of the window from frame
    ``start`` more than ``fold`` radians further than at the hold's nearer edge (``held`` (H,)
    its held rows). angles (K,) out: each of ``limb``'s (K,) joints' largest turn at the held rows
    from its rotation in ``source_local`` (F, J, 4). local_rot: (F, J, 4) the working pose's."""
    for k in range(limb.shape[0]):
        j, peak = limb[k], -math.inf
        for h in range(held.shape[0]):
            f = start + held[h]
            a, b = local_rot[f, j], source_local[f, j]
            peak = max(peak, _turn(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]))
        angles[k] = peak
    j, h0, h1 = limb[1], held[0], held[-1]
    for e in range(eased.shape[0]):
        r = eased[e]
        edge = h1 if r > h0 else h0
        a, b = local_rot[start + r, j], before[r, 1]
        c, d = local_rot[start + edge, j], before[edge, 1]
        if _turn(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]) > _turn(c[0], c[1], c[2], c[3], d[0], d[1], d[2], d[3]) + fold:
            return True
    return False


@exact_kernel
def blend_over(local_rot, limb, lo, hi, bounds, frame_time):
    """``_over`` of the working pose's own rotations ``local_rot`` (F, J, 4) (no try's layer):
    ``mocap.edit.speed.over_bounds``' number."""
    return _over(local_rot, np.empty((1, 1, 1, 4)), -1, np.full(max(hi - lo, 1), -1, np.int64), limb, lo, hi, bounds, frame_time)


@exact_kernel
def carry_tries(layers, local_rot, rot_changed, turned, positions, rotations, translations, moving, offsets, base, limb, elbow, at, lo,
                hi, bounds, frame_time, hinge, scale, captured, bent, same):
    """The carry ``_eased_limb`` keeps, written into the working pose's ``local_rot`` (F, J, 4) at
    the eased frames ``at`` (E,) of the arm's joints ``limb`` (K,): its index in ``layers``
    (C, E, K, 4) (each try's local rotations there), or -1 for the working pose's own (the blend
    of targets, left as it is). The tries run in turn as the pose would take them: each one's turn
    of every joint a frame over rows ``lo`` to ``hi`` (``_over``) against ``bounds`` (K,) rad/s,
    and whether it bends the elbow (``limb[elbow]``) backwards (``_bent_back``), stopping at the
    first within its bounds that does not; kept: the least of (bent back, over its bounds, carry)
    as Python orders them (the blend's: (its own bent back, inf, 0)), the carries falling from try
    to try. rot_changed (F, J) |= the cells any try (and the one kept, last) turns by more than
    ``same`` (1 - |q . q'|) from the one before (``WorkingPose.set_rotations``' marks); turned
    (F, J): those cells set True. The world pose is not refreshed."""
    n_tries = layers.shape[0]
    slot = np.full(max(hi - lo, 0), -1, np.int64)  # (the row of ``at`` of each of rows lo to hi, or -1)
    for e in range(at.shape[0]):
        if lo <= at[e] < hi:
            slot[at[e] - lo] = e
    moved = np.zeros((at.shape[0], limb.shape[0]), np.bool_)
    best_bent = _bent_back(local_rot, layers, -1, at, positions, rotations, translations, moving, offsets, base, limb, elbow,
                           hinge, scale, captured, bent)
    best_over, best, last = math.inf, -1, -1
    for c in range(n_tries):
        _mark(moved, local_rot, layers, last, c, at, limb, same)
        over = _over(local_rot, layers, c, slot, limb, lo, hi, bounds, frame_time)
        back = _bent_back(local_rot, layers, c, at, positions, rotations, translations, moving, offsets, base, limb, elbow, hinge,
                          scale, captured, bent)
        if (best_bent and not back) or (back == best_bent and (over < best_over or (over == best_over and best >= 0))):
            best_bent, best_over, best = back, over, c  # (on a tie a later try's smaller carry, not the blend's 0)
        last = c
        if over <= 1.0 and not back:
            break
    if best != last:
        _mark(moved, local_rot, layers, last, best, at, limb, same)
    for e in range(at.shape[0]):
        f = at[e]
        for k in range(limb.shape[0]):
            j = limb[k]
            if best >= 0:
                for i in range(4):
                    local_rot[f, j, i] = layers[best, e, k, i]
            rot_changed[f, j] = rot_changed[f, j] or moved[e, k]
            turned[f, j] = True
    return best


@exact_kernel
def _mark(moved, local_rot, layers, was, now, at, limb, same):
    """``moved`` (E, K) |= where try ``now``'s rotations turn from try ``was``'s (-1: the working pose's)."""
    for e in range(at.shape[0]):
        for k in range(limb.shape[0]):
            aw, ax, ay, az = _quat(local_rot, layers, was, e, at[e], limb, k)
            bw, bx, by, bz = _quat(local_rot, layers, now, e, at[e], limb, k)
            if 1.0 - abs((aw * bw + ay * by) + (ax * bx + az * bz)) > same:
                moved[e, k] = True


@exact_kernel
def held_miss(positions, at, goals, chain, tolerance):
    """Arm lengths: the farthest the hand (``chain[-1]``) ends beyond ``tolerance`` of its
    ``goals`` (H, 3) at the frames ``at`` (H,) where they lie within its arm's reach (the bones of
    ``chain`` (K,), shoulder to wrist, summed in frame ``at[0]``: ``mocap.edit.reach.arm_length``),
    0 where none does (``mocap.edit.solve._held_short``; lengths in ``norms``' order)."""
    f, arm = at[0], 0.0
    for i in range(1, chain.shape[0]):
        a, b = positions[f, chain[i - 1]], positions[f, chain[i]]
        x, y, z = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        arm += math.sqrt((x * x + z * z) + y * y)
    worst, shoulder, hand = 0.0, chain[0], chain[-1]
    for h in range(at.shape[0]):
        p, q = positions[at[h], shoulder], positions[at[h], hand]
        x, y, z = goals[h, 0] - p[0], goals[h, 1] - p[1], goals[h, 2] - p[2]
        if math.sqrt((x * x + z * z) + y * y) <= arm:
            x, y, z = q[0] - goals[h, 0], q[1] - goals[h, 1], q[2] - goals[h, 2]
            worst = max(worst, (math.sqrt((x * x + z * z) + y * y) - tolerance) / arm)
    return worst


@exact_kernel
def lean_timing(ramp, start, stop, ease_in, ease_out, towards, onset):
    """``(first held, last held, edge in, edge out)``: how the trunk's share of its lean is timed
    over a hand's window of frames ``start`` to ``stop`` (``timed_leans``), ramp (N,) out rising
    from 0 to 1 over each ease of ``ease_in`` / ``ease_out`` frames (1 held;
    ``mocap.edit.tasks.window_weights``' numbers with its ``linear`` curve): in an ease it sets in
    where the arm falls short (the lean ``towards`` (N, 3) the blended target longer than
    ``onset`` radians; ``lateness`` 1, or that share of the way there from the window's edge: the
    ramp's value there, each ease's ``edge``) and grows along the ramp, eased (smoothstep of
    ``(ramp - lateness * edge) / (1 - lateness * edge)``), to all of it at the hold; back the same
    way in the ease out. ``lateness`` 0 eases it over the whole ease."""
    n = ramp.shape[0]
    top = -math.inf
    for r in range(n):
        t = float(start + r)
        x = min((t - start + 1) / (ease_in + 1), (stop - t) / (ease_out + 1))
        ramp[r] = min(max(x, 0.0), 1.0)
        top = max(top, ramp[r])
    h0, h1 = n, -1
    for r in range(n):
        if ramp[r] >= top:
            h0, h1 = min(h0, r), r
    edge_in, edge_out = 0.0, 0.0
    if h0 > 0:  # (each ease from the window's edge: where the arm falls short first, else its last row)
        k = h0 - 1
        for r in range(h0):
            x, y, z = towards[r, 0], towards[r, 1], towards[r, 2]
            if math.sqrt((x * x + z * z) + y * y) > onset:
                k = r
                break
        edge_in = ramp[k - 1] if k else 0.0
    if h1 < n - 1:
        k = n - 2 - h1
        for i in range(n - 1 - h1):
            x, y, z = towards[n - 1 - i, 0], towards[n - 1 - i, 1], towards[n - 1 - i, 2]
            if math.sqrt((x * x + z * z) + y * y) > onset:
                k = i
                break
        edge_out = ramp[n - k] if k else 0.0
    return h0, h1, edge_in, edge_out


@exact_kernel
def _smoothstep(x):
    """``mocap.edit.tasks.smoothstep`` of one value (NaN stays NaN, as ``np.clip`` keeps it)."""
    x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
    return x * x * (3.0 - 2.0 * x)


@exact_kernel
def _share(ramp, n, h0, h1, edge_in, edge_out, lateness):
    """``lean_timing``'s share at row ``n`` of a hand's window (``ramp`` there; held
    from row ``h0`` to ``h1``, the arm short from ``edge_in`` / ``edge_out`` of each ease)."""
    if n < h0:
        onset = lateness * edge_in
    elif n > h1:
        onset = lateness * edge_out
    else:
        return 1.0
    return _smoothstep((ramp - onset) / (1.0 - onset))


@exact_kernel
def timed_leans(lean, local, turned, peaks, scratch, total, weight, coned, starts, sizes, priorities, late, held, edges, ramps, values,
                latenesses, rows, before, steps, rotations, spine, parent, frame_time):
    """Each of L timings of the trunk's lean (``mocap.edit.reach.trunk_lean``'s ``TrunkLean``; numpy's
    numbers, in its order): lean (L, F, 3) out, its rotation vectors (``coned`` (F, 3) plus the
    priority-weighted blend of the hands' smoothed leans ``values`` (sum N, 3), each plan's rows one
    after another, over frames ``starts`` (P,) + 0 to ``sizes`` (P,), by ``lean_timing``'s share:
    ``held`` (P, 2) its first and last held rows, ``edges`` (P, 2) where the arm falls short in each
    ease, ``ramps`` (sum N,), late (P,) False: over the whole ease whatever the timing); local
    (L, R, S, 4) out, the spine's local rotations (``lean_rotations``) at the ``rows`` (R,) each
    timing turns (turned (L, R) out: a lean not zero there); peaks (L, S) out, rad/s, each spine
    joint's fastest turn a frame (``mocap.edit.speed.turns`` over ``steps``, the rows ``before``
    (R, S, 4) elsewhere). scratch (3, R, S, 4), total (F, 3), weight (F,): scratch. rotations:
    (F, J, 4) the world pose; spine (S,), its joints, lowest first; parent: the lowest one's parent.
    The quaternion products are ``kernels.rotations.quat_mul``'s (fast-math, as numpy's
    ``quat_mul_rows``) of values stored first (products of values just computed, inlined, fuse
    otherwise and move the last bits)."""
    n_frames, n_spine = lean.shape[1], spine.shape[0]
    turn, world, conj = scratch[0], scratch[1], scratch[2]
    for i in range(latenesses.shape[0]):
        total[:] = 0.0
        weight[:] = 0.0
        row = 0
        for k in range(starts.shape[0]):
            x = latenesses[i] if late[k] else 0.0 * latenesses[i]
            p = priorities[k]
            for n in range(sizes[k]):
                w = _share(ramps[row + n], n, held[k, 0], held[k, 1], edges[k, 0], edges[k, 1], x)
                f = starts[k] + n
                pw = p * w
                for c in range(3):
                    total[f, c] += pw * values[row + n, c]
                weight[f] += pw
            row += sizes[k]
        for f in range(n_frames):
            d = max(weight[f], 1.0)
            for c in range(3):
                lean[i, f, c] = coned[f, c] + total[f, c] / d
        for r in range(rows.shape[0]):  # (each frame's turn of the spine, shared evenly: joint k by (k + 1) / S of it)
            f = rows[r]
            lx, ly, lz = lean[i, f, 0], lean[i, f, 1], lean[i, f, 2]
            angle = math.sqrt((lx * lx + lz * lz) + ly * ly)  # (``norms``: einsum's order)
            turned[i, r] = angle > 0.0
            d = max(angle, 1e-300)
            for k in range(n_spine):
                half = 0.5 * angle * (k + 1) / n_spine
                s = math.sin(half)
                turn[r, k, 0], turn[r, k, 1], turn[r, k, 2], turn[r, k, 3] = math.cos(half), lx / d * s, ly / d * s, lz / d * s
        for r in range(rows.shape[0]):
            f = rows[r]
            for k in range(n_spine):
                j = spine[k]
                world[r, k, 0], world[r, k, 1], world[r, k, 2], world[r, k, 3] = quat_mul(
                    turn[r, k, 0], turn[r, k, 1], turn[r, k, 2], turn[r, k, 3], rotations[f, j, 0], rotations[f, j, 1],
                    rotations[f, j, 2], rotations[f, j, 3])
        for r in range(rows.shape[0]):
            f = rows[r]
            conj[r, 0, 0], conj[r, 0, 1] = rotations[f, parent, 0], -rotations[f, parent, 1]
            conj[r, 0, 2], conj[r, 0, 3] = -rotations[f, parent, 2], -rotations[f, parent, 3]
            for k in range(1, n_spine):
                conj[r, k, 0], conj[r, k, 1], conj[r, k, 2], conj[r, k, 3] = (world[r, k - 1, 0], -world[r, k - 1, 1],
                                                                              -world[r, k - 1, 2], -world[r, k - 1, 3])
        for r in range(rows.shape[0]):
            for k in range(n_spine):
                local[i, r, k, 0], local[i, r, k, 1], local[i, r, k, 2], local[i, r, k, 3] = quat_mul(
                    conj[r, k, 0], conj[r, k, 1], conj[r, k, 2], conj[r, k, 3], world[r, k, 0], world[r, k, 1], world[r, k, 2],
                    world[r, k, 3])
        for k in range(n_spine):
            peak = 0.0
            for t in range(steps.shape[0]):
                a, b = steps[t], steps[t] - 1
                qa = local[i, a, k] if turned[i, a] else before[a, k]
                qb = local[i, b, k] if turned[i, b] else before[b, k]
                peak = max(peak, _turn(qa[0], qa[1], qa[2], qa[3], qb[0], qb[1], qb[2], qb[3]))
            peaks[i, k] = peak / frame_time
