"""Measures over a clip's frames: the largest turn a frame among joints; between two clips (a
retarget's source and result), per pair of joints the largest gap of their turns, bone directions
or positions; and the edit report's measures of a written motion (``mocap.edit.report``): which
cells changed, limbs' bends and sharp dips, joints' peak and mean speeds, a foot's skate, the
pelvis's travel.

Angles in radians, the short way round (the report's bends in degrees); quaternions ``(w, x, y, z)``.
The report's kernels are IEEE-exact (``exact_kernel``) and add in numpy's order where the numbers
were numpy's (``pairwise_sum``; einsum over three components adds x, z, then y), so the report
reads the same numbers bit for bit.
"""

import math

import numpy as np

from .fk import BLOCK, _channel, _half_angles, _local_rotation, _step
from .limb import _dot, _normal
from .jit import exact_kernel, kernel, prange
from .rotations import quat_mul, quat_rotate, sincos_half_deg

DEGREES = 180.0 / math.pi  # np.degrees' factor
_BIG = 1.7976931348623157e308  # what np.nan_to_num makes of an infinity


@kernel(inline=True)
def _angle(dot):
    """The turn between two unit quaternions whose dot product is ``dot``."""
    return 2.0 * math.acos(min(abs(dot), 1.0))


@kernel(parallel=True)
def largest_local_turns(turn, channels, layout, joints):
    """turn: (F - 1,) out: the largest turn, among ``joints`` (K,), of a joint's rotation in its
    parent's frame from each frame to the next. channels: (F, C) BVH rows (degrees); layout: the
    skeleton's ``Layout`` (``mocap.kernels.fk``)."""
    n_steps = turn.shape[0]
    for b in prange((n_steps + BLOCK - 1) // BLOCK):
        cos_half, sin_half = np.empty(channels.shape[1]), np.empty(channels.shape[1])
        before = np.empty((joints.shape[0], 4))
        start = b * BLOCK
        _half_angles(cos_half, sin_half, channels[start])
        for k in range(joints.shape[0]):
            before[k, 0], before[k, 1], before[k, 2], before[k, 3] = _local_rotation(layout, joints[k], cos_half, sin_half)
        for n in range(start, min(n_steps, start + BLOCK)):
            _half_angles(cos_half, sin_half, channels[n + 1])
            largest = 0.0
            for k in range(joints.shape[0]):
                w, x, y, z = _local_rotation(layout, joints[k], cos_half, sin_half)
                largest = max(largest, _angle(w * before[k, 0] + x * before[k, 1] + y * before[k, 2] + z * before[k, 3]))
                before[k, 0], before[k, 1], before[k, 2], before[k, 3] = w, x, y, z
            turn[n] = largest


@kernel(parallel=True)
def written_pose(positions, rotations, local, turned, channels, source_channels, edited, source_positions, source_rotations,
                 source_local, layout, joints):
    """A written motion's pose in one pass over its frames. positions, rotations: (F, J, 3), (F, J,
    4) out, the world pose: FK of the rows ``channels`` (F, C) at the ``edited`` (F,) bool frames
    (``fk.forward_kinematics``' numbers), elsewhere the source's ``source_positions``,
    ``source_rotations`` (the same numbers). local: (F, K, 4) out, the rotations of ``joints`` (K,)
    in their parents' frames (``fk.local_rotations``' numbers); turned: (F, K) bool out, where
    their rotation channels differ from the source's (``source_channels`` (F, C)). Where a joint's
    rotation channels are the source's, its local rotation is the source's
    ``source_local`` (F, J, 4) (the same numbers: only the changed ones are converted; copying
    the unchanged joints' world pose too ran slower than their FK step). layout: the skeleton's
    ``Layout``."""
    n_frames, n_joints = channels.shape[0], positions.shape[1]
    for b in prange((n_frames + BLOCK - 1) // BLOCK):
        cos_half, sin_half = np.empty(channels.shape[1]), np.empty(channels.shape[1])
        changed = np.empty(n_joints, np.bool_)  # (a joint's rotation channels changed in the frame)
        turns = np.empty((n_joints, 4))  # (the changed joints' local rotations in the frame)
        for n in range(b * BLOCK, min(n_frames, (b + 1) * BLOCK)):
            if not edited[n]:
                for j in range(n_joints):
                    for c in range(3):
                        positions[n, j, c] = source_positions[n, j, c]
                    for c in range(4):
                        rotations[n, j, c] = source_rotations[n, j, c]
                for k in range(joints.shape[0]):
                    turned[n, k] = False
                    for c in range(4):
                        local[n, k, c] = source_local[n, joints[k], c]
                continue
            row, old = channels[n], source_channels[n]
            for j in range(n_joints):
                turn = False
                for r in range(3):
                    c = layout.rot_cols[j, r]
                    if c >= 0 and row[c] != old[c]:
                        turn = True
                changed[j] = turn
                if turn:
                    for r in range(3):
                        c = layout.rot_cols[j, r]
                        if c >= 0:
                            sin_half[c], cos_half[c] = sincos_half_deg(row[c])
                    w, x, y, z = _local_rotation(layout, j, cos_half, sin_half)
                    turns[j, 0], turns[j, 1], turns[j, 2], turns[j, 3] = w, x, y, z
                else:
                    w, x, y, z = source_local[n, j, 0], source_local[n, j, 1], source_local[n, j, 2], source_local[n, j, 3]
                tx = _channel(row, layout.pos_cols[j, 0], layout.offsets[j, 0])
                ty = _channel(row, layout.pos_cols[j, 1], layout.offsets[j, 1])
                tz = _channel(row, layout.pos_cols[j, 2], layout.offsets[j, 2])
                _step(positions, rotations, n, j, layout.parents[j], tx, ty, tz, w, x, y, z)
            for k in range(joints.shape[0]):
                j = joints[k]
                turned[n, k] = changed[j]
                for c in range(4):
                    local[n, k, c] = turns[j, c] if changed[j] else source_local[n, j, c]


@kernel(parallel=True)
def turn_gaps(gap, a, b, a_joints, b_joints, reference):
    """gap: (K,) out: per pair ``(a_joints[k], b_joints[k])`` the largest angle over frames
    between the two joints' world turns from frame ``reference``, ``a[n] a[reference]^-1`` and
    ``b[n] b[reference]^-1``; a, b: (F, Ja, 4), (F, Jb, 4) world rotations."""
    for k in prange(gap.shape[0]):
        i, j = a_joints[k], b_joints[k]
        # (a r_a^-1) . (b r_b^-1) = (a^-1 b) . (r_a^-1 r_b): the turns' dot product from the relative rotations
        ra, rb = a[reference, i], b[reference, j]
        w1, x1, y1, z1 = quat_mul(ra[0], -ra[1], -ra[2], -ra[3], rb[0], rb[1], rb[2], rb[3])
        largest = 0.0
        for n in range(a.shape[0]):
            qa, qb = a[n, i], b[n, j]
            w0, x0, y0, z0 = quat_mul(qa[0], -qa[1], -qa[2], -qa[3], qb[0], qb[1], qb[2], qb[3])
            largest = max(largest, _angle(w0 * w1 + x0 * x1 + y0 * y1 + z0 * z1))
        gap[k] = largest


@kernel(parallel=True)
def direction_gaps(gap, a, b, a_bones, b_bones):
    """gap: (K,) out: per pair of bones the largest angle over frames between their directions,
    bone ``k`` from joint ``a_bones[k, 0]`` to ``a_bones[k, 1]`` in ``a`` (F, Ja, 3) and likewise
    in ``b`` (F, Jb, 3) (positions)."""
    for k in prange(gap.shape[0]):
        i0, i1, j0, j1 = a_bones[k, 0], a_bones[k, 1], b_bones[k, 0], b_bones[k, 1]
        largest = 0.0
        for n in range(a.shape[0]):
            ux, uy, uz = a[n, i1, 0] - a[n, i0, 0], a[n, i1, 1] - a[n, i0, 1], a[n, i1, 2] - a[n, i0, 2]
            vx, vy, vz = b[n, j1, 0] - b[n, j0, 0], b[n, j1, 1] - b[n, j0, 1], b[n, j1, 2] - b[n, j0, 2]
            size = math.sqrt((ux * ux + uy * uy + uz * uz) * (vx * vx + vy * vy + vz * vz))
            cos = (ux * vx + uy * vy + uz * vz) / size if size > 0.0 else 1.0
            largest = max(largest, math.acos(max(-1.0, min(cos, 1.0))))
        gap[k] = largest


@kernel
def position_gaps(a, b, a_joints, b_joints, a_origin, b_origin, a_scale, b_scale):
    """``(mean, largest)`` over frames and pairs of the distance between joint ``a_joints[k]``
    of ``a`` (F, Ja, 3) and ``b_joints[k]`` of ``b`` (F, Jb, 3) (positions), each taken from its
    clip's joint ``a_origin`` (``b_origin``) and divided by ``a_scale`` (``b_scale``)."""
    total, largest = 0.0, 0.0
    for n in range(a.shape[0]):
        for k in range(a_joints.shape[0]):
            i, j = a_joints[k], b_joints[k]
            d2 = 0.0
            for c in range(3):
                d = (a[n, i, c] - a[n, a_origin, c]) / a_scale - (b[n, j, c] - b[n, b_origin, c]) / b_scale
                d2 += d * d
            d = math.sqrt(d2)
            total += d
            largest = max(largest, d)
    return total / max(a.shape[0] * a_joints.shape[0], 1), largest


@exact_kernel
def pairwise_sum(a, start, n):
    """The sum of ``a[start:start + n]`` (1-D) as ``np.sum`` adds a contiguous run: halves (at a
    multiple of 8) above 128, the left's sum plus the right's (``_run_sum`` below); without
    recursion (numba's cache does not keep recursive kernels' callers)."""
    if n <= 128:
        return _run_sum(a, start, n)
    starts, counts, joins = np.empty(128, np.int64), np.empty(128, np.int64), np.empty(128, np.bool_)
    sums = np.empty(64)
    starts[0], counts[0], joins[0] = start, n, False
    top, done = 1, 0
    while top:
        top -= 1
        first, count = starts[top], counts[top]
        if joins[top]:  # both halves summed: the left's plus the right's
            sums[done - 2] = sums[done - 2] + sums[done - 1]
            done -= 1
        elif count <= 128:
            sums[done] = _run_sum(a, first, count)
            done += 1
        else:  # join after the right half, which comes after the left
            half = count // 2
            half -= half % 8
            starts[top], counts[top], joins[top] = first, count, True
            starts[top + 1], counts[top + 1], joins[top + 1] = first + half, count - half, False
            starts[top + 2], counts[top + 2], joins[top + 2] = first, half, False
            top += 3
    return sums[0]


@exact_kernel
def _run_sum(a, start, n):
    """``np.sum``'s sum of a run of at most 128: sequential under 8, else in eight lanes."""
    if n < 8:
        total = 0.0
        for i in range(start, start + n):
            total += a[i]
        return total
    r0, r1, r2, r3, r4, r5, r6, r7 = a[start], a[start + 1], a[start + 2], a[start + 3], a[start + 4], a[start + 5], \
        a[start + 6], a[start + 7]
    i = 8
    while i < n - n % 8:
        j = start + i
        r0, r1, r2, r3 = r0 + a[j], r1 + a[j + 1], r2 + a[j + 2], r3 + a[j + 3]
        r4, r5, r6, r7 = r4 + a[j + 4], r5 + a[j + 5], r6 + a[j + 6], r7 + a[j + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for j in range(start + i, start + n):
        total += a[j]
    return total


@exact_kernel(inline=True)
def _nan_max(m, v):
    """``max(m, v)`` as numpy's maximum: NaN once either is."""
    return v if m == m and not v <= m else m


@exact_kernel(inline=True)
def _nan_min(m, v):
    return v if m == m and not v >= m else m


@exact_kernel
def changed_cells(rows, columns, a, b):
    """rows (F,), columns (C,) bool out: the frames and the columns where rows ``a`` and ``b``
    (F, C) differ."""
    columns[:] = False
    for f in range(a.shape[0]):
        changed = False
        for c in range(a.shape[1]):  # (branch-free: the loop vectorizes)
            d = a[f, c] != b[f, c]
            changed |= d
            columns[c] |= d
        rows[f] = changed


@exact_kernel
def bend_angles(out, positions, frames, limbs, sines, scales):
    """out (N, L) degrees: each of L limbs' (L, 3: upper, middle, end joints) bend at ``frames``
    (N,) of ``positions`` (F, J, 3), from its signed ``sines`` (N, L) (``mocap.kernels.limb.bend_sines``
    over ``scales`` (L,), the product of its bones' lengths) and the cosine (the bones' dot
    product over the scale): 0 straight, > 0 the way its hinge bends, < 0 backwards; a bend
    out of that plane counts by its part in it. Summed in numpy's einsum order (x, z, then y)."""
    for i in range(frames.shape[0]):
        p = positions[frames[i]]
        for k in range(limbs.shape[0]):
            a, b, c = limbs[k, 0], limbs[k, 1], limbs[k, 2]
            dot = ((p[b, 0] - p[a, 0]) * (p[c, 0] - p[b, 0]) + (p[b, 2] - p[a, 2]) * (p[c, 2] - p[b, 2])) \
                + (p[b, 1] - p[a, 1]) * (p[c, 1] - p[b, 1])
            out[i, k] = math.atan2(sines[i, k], dot / scales[k]) * DEGREES


@exact_kernel
def limb_scales(out, rest, limbs):
    """out (L,): the product of each of L limbs' (L, 3) two bones' lengths in the pose ``rest`` (J,
    3), at least 1e-300 (``mocap.edit.limb.bone_scale``'s numbers: numpy's einsum adds x, z, then y)."""
    for k in range(limbs.shape[0]):
        a, b, c = limbs[k, 0], limbs[k, 1], limbs[k, 2]
        upper = math.sqrt(((rest[b, 0] - rest[a, 0]) ** 2 + (rest[b, 2] - rest[a, 2]) ** 2) + (rest[b, 1] - rest[a, 1]) ** 2)
        lower = math.sqrt(((rest[c, 0] - rest[b, 0]) ** 2 + (rest[c, 2] - rest[b, 2]) ** 2) + (rest[c, 1] - rest[b, 1]) ** 2)
        out[k] = max(upper * lower, 1e-300)


@exact_kernel
def sharp_dips(out, bends, width, depth):
    """out (N, L) bool: where each column of ``bends`` (N, L) dips sharply: lower than the
    ``width`` values before it, no higher than the ``width`` after, and ``depth`` under the
    highest on each side (``mocap.edit.feet.sharp_dips``; none within ``width`` of either end)."""
    out[:] = False
    for k in range(bends.shape[1]):
        for i in range(width, bends.shape[0] - width):
            mid, low = bends[i, k], np.inf
            for d in range(1, width + 1):  # (each test only where the ones before it hold: most frames fail the first)
                low = _nan_min(low, bends[i - d, k])
            if not mid < low:
                continue
            low = np.inf
            for d in range(1, width + 1):
                low = _nan_min(low, bends[i + d, k])
            if not mid <= low:
                continue
            high_before, high_after = -np.inf, -np.inf
            for d in range(1, width + 1):
                high_before, high_after = _nan_max(high_before, bends[i - d, k]), _nan_max(high_after, bends[i + d, k])
            out[i, k] = _nan_min(high_before, high_after) - mid >= depth


@exact_kernel
def _column_mean(a, rows, k, n, buffer):
    """The mean of column ``k`` of ``a`` (N, K) over its ``rows`` (N,) bool (``n`` of them) as
    ``a[rows].mean(0)`` gives it: frame by frame, or for one column pairwise (``buffer`` (N,))."""
    if a.shape[1] == 1:
        m = 0
        for f in range(a.shape[0]):
            if rows[f]:
                buffer[m] = a[f, k]
                m += 1
        return pairwise_sum(buffer, 0, n) / n
    total = 0.0
    for f in range(a.shape[0]):
        if rows[f]:
            total += a[f, k]
    return total / n


@exact_kernel
def continuity(out, fast, speed, accel, source_accel, snap, touched, skip):
    """The written motion's joint speeds over the frames an edit touched: out (4, K) the peak
    speed over the steps into or out of a ``touched`` (F,) frame, the peak acceleration and the
    mean ``accel`` and ``source_accel`` over the pairs of steps around one (0 where none), none
    out of the first ``skip`` frames (a reference pose); fast (F - 1, K) bool out: those steps
    faster than ``snap`` (F - 1, K). speed (F - 1, K), accel and source_accel (F - 2, K): per joint
    (``mocap.kernels.pose.angular_rates``). Means as numpy's ``mean(0)`` of the rows."""
    n_steps = speed.shape[0]
    steps, steps2 = np.zeros(n_steps, np.bool_), np.zeros(max(n_steps - 1, 0), np.bool_)
    for f in range(n_steps):
        steps[f] = touched[f] or touched[f + 1]
    n2 = 0
    for f in range(n_steps - 1):
        steps2[f] = (steps[f] or steps[f + 1]) and f > skip
        n2 += steps2[f]
    for f in range(min(skip, n_steps)):
        steps[f] = False
    buffer = np.empty(n2)
    for k in range(speed.shape[1]):
        peak = 0.0
        for f in range(n_steps):
            fast[f, k] = steps[f] and speed[f, k] > snap[f, k]
            if steps[f]:
                peak = _nan_max(peak, speed[f, k])
        out[0, k] = peak
        peak = 0.0
        for f in range(n_steps - 1):
            if steps2[f]:
                peak = _nan_max(peak, accel[f, k])
        out[1, k] = peak
        out[2, k] = _column_mean(accel, steps2, k, n2, buffer) if n2 else 0.0
        out[3, k] = _column_mean(source_accel, steps2, k, n2, buffer) if n2 else 0.0


@exact_kernel
def ground_speed(out, positions, heel, toe, across, frame_time):
    """out (F,): how fast a foot's pivot moves across the ground, the slower of joint ``heel``'s
    and ``toe``'s (-1: none) in ``positions`` (F, J, 3) (units/s; ``across``: the two axes across
    the up axis): ``mocap.edit.contacts.horizontal_speed``'s central differences, one-sided at
    the ends."""
    n = positions.shape[0]
    if n < 2:
        out[:] = 0.0
        return
    for f in range(n):
        a, b = max(f - 1, 0), min(f + 1, n - 1)
        speed = _step_speed(positions, heel, a, b, 0 < f < n - 1, across, frame_time)
        if toe >= 0:
            speed = _nan_min(speed, _step_speed(positions, toe, a, b, 0 < f < n - 1, across, frame_time))
        out[f] = speed


@exact_kernel(inline=True)
def _step_speed(positions, j, a, b, central, across, frame_time):
    dx = positions[b, j, across[0]] - positions[a, j, across[0]]
    dy = positions[b, j, across[1]] - positions[a, j, across[1]]
    if central:
        dx, dy = dx / 2.0, dy / 2.0
    return math.sqrt(dx * dx + dy * dy) / frame_time


@exact_kernel
def skate(speed, contact, threshold):
    """``(mean, share, count)``: the mean ``speed`` (F,) over the ``contact`` (F,) frames (as
    ``np.mean``), and the share and number of them faster than ``threshold`` (0 without contacts)."""
    n = 0
    for f in range(contact.shape[0]):
        n += contact[f]
    if n == 0:
        return 0.0, 0.0, 0
    buffer = np.empty(n)
    m, fast = 0, 0
    for f in range(contact.shape[0]):
        if contact[f]:
            buffer[m] = speed[f]
            fast += speed[f] > threshold
            m += 1
    return pairwise_sum(buffer, 0, n) / n, fast / n, fast


@exact_kernel
def travel_over(fast, path, k, h, h2, skip, speed_bound, accel_bound):
    """``(peak speed, peak acceleration)`` of a point's ``path`` (F, 3) over steps of ``k`` frames,
    ``h`` seconds (``h2`` = h**2): the step from f - k to f at f, the second difference over f - k,
    f, f + k at f, 0 where a step leaves the clip and in the first ``skip`` frames; fast (F,) bool
    out: frames past ``speed_bound`` or ``accel_bound`` (``mocap.edit.speed.Travel.over``)."""
    n = path.shape[0]
    top_speed, top_accel = 0.0, 0.0
    for f in range(n):
        speed, accel = 0.0, 0.0
        if f >= skip and f >= k:
            d0, d1, d2 = path[f, 0] - path[f - k, 0], path[f, 1] - path[f - k, 1], path[f, 2] - path[f - k, 2]
            speed = math.sqrt((d0 * d0 + d1 * d1) + d2 * d2) / h
            if f + k < n:
                e0 = (path[f + k, 0] - 2.0 * path[f, 0]) + path[f - k, 0]
                e1 = (path[f + k, 1] - 2.0 * path[f, 1]) + path[f - k, 1]
                e2 = (path[f + k, 2] - 2.0 * path[f, 2]) + path[f - k, 2]
                accel = math.sqrt((e0 * e0 + e1 * e1) + e2 * e2) / h2
        speed = 0.0 if speed != speed else min(speed, _BIG)
        accel = 0.0 if accel != accel else min(accel, _BIG)
        fast[f] = speed > speed_bound or accel > accel_bound
        top_speed, top_accel = max(top_speed, speed), max(top_accel, accel)
    return top_speed, top_accel


@exact_kernel
def top_percentiles(out, a, start, q):
    """out (K,): the ``q``th percentile (near 100) of each column of the finite ``a[start:]`` (N, K), N
    > 0, interpolated between order statistics as ``np.percentile``'s default
    (``mocap.arrays.percentile``'s numbers), from each column's few largest values (the order
    statistics from ``q`` / 100 (N - 1) up, kept sorted as the column is read)."""
    n = a.shape[0] - start
    x = q / 100.0 * (n - 1)
    lo = int(x)
    hi = min(lo + 1, n - 1)
    top = np.empty(n - lo)  # ascending: top[0] is order statistic lo
    for k in range(a.shape[1]):
        m = 0
        for f in range(start, a.shape[0]):
            v = a[f, k]
            if m < top.shape[0]:
                i = m
                m += 1
            elif v > top[0]:
                i = 0
                while i + 1 < m and top[i + 1] < v:
                    top[i] = top[i + 1]
                    i += 1
                top[i] = v
                continue
            else:
                continue
            while i > 0 and top[i - 1] > v:  # (filling: insertion from the top end)
                top[i] = top[i - 1]
                i -= 1
            top[i] = v
        out[k] = top[0] + (x - lo) * (top[hi - lo] - top[0])


@kernel
def hinge_dots(out, positions, rotations, limbs, hinges):
    """out (F, L): each of L limbs' (L, 3: upper, middle, end joints) bend plane's normal (the
    upper bone cross the lower one) along its hinge axis ``hinges`` (L, 3) in the upper joint's
    frame, at every frame of positions (F, J, 3) and world rotations (F, J, 4):
    ``mocap.kernels.limb.bend_sines``' numbers before its division by the bones' lengths."""
    for n in range(positions.shape[0]):
        p = positions[n]
        for k in range(limbs.shape[0]):
            a = limbs[k, 0]
            r = rotations[n, a]
            nx, ny, nz = _normal(p, a, limbs[k, 1], limbs[k, 2])
            hx, hy, hz = quat_rotate(r[0], r[1], r[2], r[3], hinges[k, 0], hinges[k, 1], hinges[k, 2])
            out[n, k] = _dot(nx, ny, nz, hx, hy, hz)


@exact_kernel
def hinge_flags(back, dips, dots, source_dots, positions, source_positions, frames, limbs, legs, skip, width, depth, bent):
    """The report's hinge measures of a written pose against its source. back (N, L) bool out:
    where each of L limbs (L, 3) bends backwards at ``frames`` (N,), its bend's sine (``dots``
    (F, L), ``hinge_dots``, over the source's bones in frame 0) under -``bent`` and ``bent``
    further back than the source's (``source_dots``; ``mocap.edit.limb.bent_back``). dips (2, F -
    ``skip``, G) bool out: where the bend of each of the limbs ``legs`` (G,) (``bend_angles``,
    each pose over its own bones in frame 0) dips sharply (``sharp_dips``), the written pose's
    (positions (F, J, 3)) then the source's."""
    scales = np.empty(limbs.shape[0])
    limb_scales(scales, source_positions[0], limbs)
    for i in range(frames.shape[0]):
        f = frames[i]
        for k in range(limbs.shape[0]):
            sine, captured = dots[f, k] / scales[k], source_dots[f, k] / scales[k]
            back[i, k] = sine < -bent and sine < captured - bent
    n = positions.shape[0] - skip
    rows = np.arange(skip, positions.shape[0])
    chosen = np.empty((legs.shape[0], 3), np.int64)
    for g in range(legs.shape[0]):
        for c in range(3):
            chosen[g, c] = limbs[legs[g], c]
    leg_scales, sines, bends = np.empty(legs.shape[0]), np.empty((n, legs.shape[0])), np.empty((n, legs.shape[0]))
    for pose in range(2):
        p, d = (positions, dots) if pose == 0 else (source_positions, source_dots)
        limb_scales(leg_scales, p[0], chosen)
        for i in range(n):
            for g in range(legs.shape[0]):
                sines[i, g] = d[skip + i, legs[g]] / leg_scales[g]
        bend_angles(bends, p, rows, chosen, sines, leg_scales)
        sharp_dips(dips[pose], bends, width, depth)


@kernel(parallel=True)
def written_rates(speed, accel, local, turned, source_speed, source_accel, frame_time):
    """Angular speeds (F - 1, K) and accelerations (F - 2, K) out of a written motion's local
    rotations ``local`` (F, K, 4) (``mocap.kernels.pose.angular_rates``' numbers): measured where
    a step or a pair of steps meets a ``turned`` (F, K) frame (its rotation rewritten), elsewhere
    the source's ``source_speed``, ``source_accel`` (the same numbers: the same rotations)."""
    n_frames = local.shape[0]
    for k in prange(local.shape[1]):
        px, py, pz = 0.0, 0.0, 0.0
        for n in range(n_frames - 1):
            near = False  # (a turned frame among n - 1 ... n + 2: this step's velocity is read)
            for g in range(max(n - 1, 0), min(n + 3, n_frames)):
                near = near or turned[g, k]
            if not near:
                speed[n, k] = source_speed[n, k]
                if n > 0:
                    accel[n - 1, k] = source_accel[n - 1, k]
                continue
            # (``angular_rates``' step written out again: shared as one helper, it moved the report's last bits in 320 of 475 edits)
            w, x, y, z = quat_mul(local[n, k, 0], -local[n, k, 1], -local[n, k, 2], -local[n, k, 3],
                                  local[n + 1, k, 0], local[n + 1, k, 1], local[n + 1, k, 2], local[n + 1, k, 3])
            if w < 0.0:
                w, x, y, z = -w, -x, -y, -z
            v = math.sqrt(x * x + y * y + z * z)
            f = 2.0 * math.atan2(v, w) / v / frame_time if v >= 1e-15 else 0.0
            x, y, z = x * f, y * f, z * f
            speed[n, k] = math.sqrt(x * x + y * y + z * z)
            if n > 0:
                if turned[n - 1, k] or turned[n, k] or turned[n + 1, k]:
                    accel[n - 1, k] = math.sqrt((x - px) ** 2 + (y - py) ** 2 + (z - pz) ** 2) / frame_time
                else:
                    accel[n - 1, k] = source_accel[n - 1, k]
            px, py, pz = x, y, z


@exact_kernel
def lengths(out, v):
    """out (N,): the lengths of the vectors ``v`` (N, 3), summed in the order numpy's einsum sums
    three adjacent squares, ``sqrt((x x + z z) + y y)``; returns whether any is infinite."""
    big = False
    for n in range(v.shape[0]):
        x, y, z = v[n, 0], v[n, 1], v[n, 2]
        out[n] = math.sqrt((x * x + z * z) + y * y)
        big |= out[n] == math.inf
    return big


@exact_kernel(inline=True)
def _gap3(a, f, j, b, g):
    """The length of ``a[f, j] - b[g]`` (``lengths``' order: ``sqrt((x x + z z) + y y)``)."""
    x, y, z = a[f, j, 0] - b[g, 0], a[f, j, 1] - b[g, 1], a[f, j, 2] - b[g, 2]
    return math.sqrt((x * x + z * z) + y * y)


@exact_kernel
def foot_measures(out, counts, positions, targets, weight, contact, heel_down, toe_down, captured_speed, limited, heel, toe,
                  across, frame_time, threshold, tol):
    """A planted foot's report numbers in one pass (``mocap.edit.report``'s foot entry). out (6,):
    the largest residual of joint ``heel`` in ``positions`` (F, J, 3) to its ``targets`` (F, 3)
    over the held frames (``weight`` (F,) >= 1; 0 where none), the share of them within ``tol``
    (1 where none), then the skate before (``captured_speed`` (F,)) and after (``ground_speed``
    of ``heel`` and ``toe``) over the ``contact`` (F,) frames: mean and share faster than
    ``threshold`` each (``skate``). counts (6,) out: contact, heel-down (``heel_down``) and
    toe-down frames, the skating frames before and after, and the held frames among
    ``limited`` (M,) (frame indices)."""
    n = positions.shape[0]
    held, within, largest = 0, 0, 0.0
    for f in range(n):
        if weight[f] >= 1.0:
            r = _gap3(positions, f, heel, targets, f)
            largest = r if held == 0 else _nan_max(largest, r)
            within += r <= tol
            held += 1
    out[0] = largest
    out[1] = within / held if held else (1.0 if 0.0 <= tol else 0.0)
    counts[0], counts[1], counts[2] = 0, 0, 0
    for f in range(n):
        counts[0] += contact[f]
        counts[1] += heel_down[f]
        counts[2] += toe_down[f]
    speed = np.empty(n)
    ground_speed(speed, positions, heel, toe, across, frame_time)
    out[2], out[3], counts[3] = skate(captured_speed, contact, threshold)
    out[4], out[5], counts[4] = skate(speed, contact, threshold)
    counts[5] = 0
    for i in range(limited.shape[0]):  # (ascending, unique)
        counts[5] += weight[limited[i]] >= 1.0


@exact_kernel
def reach_measures(residual, out, counts, positions, targets, goal, carry, lean, iterations, limited, joint, start, stop,
                   ease_in, ease_out, tol):
    """A reach's report numbers over its window ``[start, stop)`` in one pass (``mocap.edit.report``'s
    reach entry). residual (N,) out: the effector ``joint``'s distance in ``positions`` (F, J, 3)
    to its ``targets`` (F, 3) there. out (7,): the largest residual, the share within ``tol``, the
    largest distance to ``goal`` (1 or N, 3) over the held frames (``window_weights``' smootherstep at 1
    with ``ease_in``, ``ease_out``; 0 where none) and the share within ``tol`` (1 where none), the
    mean ``iterations`` (F,) (empty: 0), the largest ``lean`` (F, 3; empty: 0, radians) and
    ``carry`` (F, 3) vector lengths. counts (2,) out: the held frames, and the window's frames among
    ``limited`` (M,) (ascending, unique frame indices)."""
    m = stop - start
    within, largest = 0, 0.0
    for i in range(m):
        r = _gap3(positions, start + i, joint, targets, start + i)
        residual[i] = r
        largest = r if i == 0 else _nan_max(largest, r)
        within += r <= tol
    out[0], out[1] = largest, within / m
    held, at_goal, off = 0, 0, 0.0
    for i in range(m):
        t = float(start + i)
        x = min((t - start + 1.0) / (ease_in + 1), (stop - t) / (ease_out + 1))
        x = min(max(x, 0.0), 1.0)
        if x * x * x * (x * (6.0 * x - 15.0) + 10.0) >= 1.0:
            d = _gap3(positions, start + i, joint, goal, i if goal.shape[0] > 1 else 0)
            off = _nan_max(off, d)
            at_goal += d <= tol
            held += 1
    out[2], out[3] = off, at_goal / held if held else 1.0
    out[4] = 0.0
    if iterations.shape[0]:  # (whole numbers: their float sum is exact in any order, as numpy's mean has it)
        total = 0
        for f in range(start, stop):
            total += iterations[f]
        out[4] = total / m
    out[5], out[6] = 0.0, 0.0
    for f in range(start, stop):
        if lean.shape[0]:
            out[5] = _nan_max(out[5], math.sqrt((lean[f, 0] * lean[f, 0] + lean[f, 2] * lean[f, 2]) + lean[f, 1] * lean[f, 1]))
        c = math.sqrt((carry[f, 0] * carry[f, 0] + carry[f, 2] * carry[f, 2]) + carry[f, 1] * carry[f, 1])
        out[6] = c if f == start else _nan_max(out[6], c)
    counts[0], counts[1] = held, 0
    for i in range(limited.shape[0]):
        counts[1] += start <= limited[i] < stop


@exact_kernel
def torso_line(out, positions, pelvis, left, right):
    """out (F, 2, 3): the torso's line in ``positions`` (F, J, 3), from joint ``pelvis`` to the
    middle of the ``left`` and ``right`` shoulders (``mocap.edit.collide.torso_line``'s numbers)."""
    for f in range(positions.shape[0]):
        for c in range(3):
            out[f, 0, c] = positions[f, pelvis, c]
            out[f, 1, c] = 0.5 * (positions[f, left, c] + positions[f, right, c])


@exact_kernel
def edited_bones(moved, bones, turned, columns, rot_cols, parents, translating):
    """The joints and bones an edit turned. moved (J,) bool out: the joints with rotation columns
    (``rot_cols`` (J, 3), -1: none, read as column 0 as the report always read it) among the
    changed ``columns`` (C,) bool; bones (J,) bool out: the joints at or below a moved one with a
    parent (the bone to it), but the ``translating`` joint (-1: none); turned (J,) bool out: those
    bones whose parent moved. ``parents`` (J,) come first."""
    carried = np.empty(parents.shape[0], np.bool_)
    for j in range(parents.shape[0]):
        has, changed = False, False
        for r in range(3):
            c = rot_cols[j, r]
            has = has or c >= 0
            changed = changed or columns[max(c, 0)]
        moved[j] = has and changed
        p = parents[j]
        carried[j] = moved[j] or (p >= 0 and carried[p])
        bones[j] = carried[j] and p >= 0 and j != translating
        turned[j] = bones[j] and moved[p]


@exact_kernel
def new_breaks(counts, breaks, source, frames):
    """counts (R, 2) out: per limit check, the ``frames`` (N,) where ``breaks`` (R, N) has it broken
    and the ``source`` (R, F) there does not, and the source's frames broken."""
    for r in range(breaks.shape[0]):
        new, old = 0, 0
        for i in range(frames.shape[0]):
            new += breaks[r, i] and not source[r, frames[i]]
        for f in range(source.shape[1]):
            old += source[r, f]
        counts[r, 0], counts[r, 1] = new, old
