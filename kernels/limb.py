"""Three-joint limbs (shoulder, elbow, wrist; hip, knee, ankle): which way the middle joint
points, the upper bone's twist that keeps the capture's bend axis (positions (N, 3, 3) per
problem: base, middle, end), and the closed-form solve that bends and swings a limb onto a
target (``two_bone``)."""

import math

from .jit import exact_kernel, kernel, prange
from .rotations import quat_mul, quat_rotate, swing


@kernel
def _unit(x, y, z):
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-300:
        return 0.0, 0.0, 0.0
    return x / n, y / n, z / n


@kernel
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@kernel
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@kernel
def bentness(limb, bend_sure):
    """0 for a straight limb (3, 3), rising smoothly (smoothstep of the bend's sine) to 1 at
    ``bend_sure`` radians."""
    ux, uy, uz = limb[1, 0] - limb[0, 0], limb[1, 1] - limb[0, 1], limb[1, 2] - limb[0, 2]
    vx, vy, vz = limb[2, 0] - limb[1, 0], limb[2, 1] - limb[1, 1], limb[2, 2] - limb[1, 2]
    cx, cy, cz = _cross(ux, uy, uz, vx, vy, vz)
    scale = math.sqrt(_dot(ux, uy, uz, ux, uy, uz) * _dot(vx, vy, vz, vx, vy, vz))
    x = min(max(math.sqrt(cx * cx + cy * cy + cz * cz) / max(scale, 1e-300) / math.sin(bend_sure), 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@kernel
def _arc(ax, ay, az, bx, by, bz, vx, vy, vz):
    """v turned by the shortest arc from unit a onto unit b (v itself if they are opposite)."""
    tx, ty, tz = _cross(ax, ay, az, bx, by, bz)
    c = _dot(ax, ay, az, bx, by, bz)
    if c <= -1.0 + 1e-9:
        return vx, vy, vz
    k = _dot(tx, ty, tz, vx, vy, vz) / max(1.0 + c, 1e-12)
    wx, wy, wz = _cross(tx, ty, tz, vx, vy, vz)
    return vx * c + wx + tx * k, vy * c + wy + ty * k, vz * c + wz + tz * k


@exact_kernel
def bend_normal(out, positions, rotations, a, b, c):
    """out (3,): the sum over frames of the normal of the plane a limb bends in (the upper bone
    cross the lower one: as long as the bend's sine times the bones' lengths), each in the upper
    joint's frame. positions (F, J, 3), rotations (F, J, 4): world; a, b, c: the upper, middle
    and end joints. IEEE-exact: summed in frame order, as numpy sums them."""
    sx, sy, sz = 0.0, 0.0, 0.0
    for f in range(positions.shape[0]):
        r = rotations[f, a]
        nx, ny, nz = quat_rotate(r[0], -r[1], -r[2], -r[3], *_normal(positions[f], a, b, c))
        sx, sy, sz = sx + nx, sy + ny, sz + nz
    out[0], out[1], out[2] = sx, sy, sz


@kernel
def _normal(p, a, b, c):
    """The upper bone cross the lower one of the limb ``a``, ``b``, ``c`` in positions ``p`` (J, 3)."""
    return _cross(p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2], p[c, 0] - p[b, 0], p[c, 1] - p[b, 1],
                  p[c, 2] - p[b, 2])


@kernel
def bend_sines(out, positions, rotations, frames, limbs, hinges, scales):
    """out (N, L): how far each of L limbs (L, 3: upper, middle, end joints) bends at ``frames``
    (N,) of positions (F, J, 3) and world rotations (F, J, 4), signed: its bend plane's normal
    (``bend_normal``'s) along its hinge axis ``hinges`` (L, 3) in the upper joint's frame, over
    ``scales`` (L,) (the product of its bones' lengths: then the bend's sine)."""
    for i in range(frames.shape[0]):
        p = positions[frames[i]]
        for k in range(limbs.shape[0]):
            a = limbs[k, 0]
            r = rotations[frames[i], a]
            nx, ny, nz = _normal(p, a, limbs[k, 1], limbs[k, 2])
            hx, hy, hz = quat_rotate(r[0], r[1], r[2], r[3], hinges[k, 0], hinges[k, 1], hinges[k, 2])
            out[i, k] = _dot(nx, ny, nz, hx, hy, hz) / scales[k]


@kernel
def soft_reach(d, onset, reach):
    """A distance ``d`` from a limb's base to its end's target eased below its ``reach``:
    unchanged up to ``onset`` (``mocap.edit.limb.soft_onset``), then rising ever more slowly
    towards ``reach`` (soft IK's exponential); held at ``onset`` where that is already past
    ``reach``."""
    if not d > onset:
        return d
    room = max(reach - onset, 0.0)
    return onset + room * (1.0 - math.exp(-(d - onset) / max(room, 1e-12 * reach)))


@kernel(parallel=True)
def capture_poles(poles, limbs, targets, hints, use_hint, bend_sure):
    """Poles (N, 3) out that keep each limb (N, 3, 3) bending where the capture bent it: the
    middle joint's offset across the base-to-end line, carried by the swing of that line onto
    the line to ``targets`` (N, 3); where the limb is nearly straight (``bentness``), turned
    towards ``hints`` (N, 3) instead if ``use_hint``."""
    for n in prange(limbs.shape[0]):
        b, m, e = limbs[n, 0], limbs[n, 1], limbs[n, 2]
        ax, ay, az = _unit(e[0] - b[0], e[1] - b[1], e[2] - b[2])
        ox, oy, oz = m[0] - b[0], m[1] - b[1], m[2] - b[2]
        reach = math.sqrt(ox * ox + oy * oy + oz * oz)
        d = _dot(ox, oy, oz, ax, ay, az)
        ox, oy, oz = _unit(ox - d * ax, oy - d * ay, oz - d * az)
        if use_hint:
            w = bentness(limbs[n], bend_sure)
            hx, hy, hz = hints[n, 0], hints[n, 1], hints[n, 2]
            d = _dot(hx, hy, hz, ax, ay, az)
            hx, hy, hz = _unit(hx - d * ax, hy - d * ay, hz - d * az)
            ox, oy, oz = _unit(w * ox + (1.0 - w) * hx, w * oy + (1.0 - w) * hy, w * oz + (1.0 - w) * hz)
        nx, ny, nz = _unit(targets[n, 0] - b[0], targets[n, 1] - b[1], targets[n, 2] - b[2])
        cx, cy, cz = _arc(ax, ay, az, nx, ny, nz, ox, oy, oz)
        poles[n, 0], poles[n, 1], poles[n, 2] = b[0] + cx * reach, b[1] + cy * reach, b[2] + cz * reach


@kernel(parallel=True)
def bend_twists(twists, captured, solved, bend_sure):
    """Twists (N,) out, radians: the turn of each limb's upper bone about itself that carries the
    captured bend plane's normal, swung with the bone, onto the solved one (the elbow or knee then
    bends about the axis it bent about, in the upper bone's frame); scaled down smoothly where
    either pose is nearly straight. captured, solved: (N, 3, 3)."""
    for n in prange(captured.shape[0]):
        s, t = captured[n], solved[n]
        u0x, u0y, u0z = s[1, 0] - s[0, 0], s[1, 1] - s[0, 1], s[1, 2] - s[0, 2]
        u1x, u1y, u1z = t[1, 0] - t[0, 0], t[1, 1] - t[0, 1], t[1, 2] - t[0, 2]
        n0x, n0y, n0z = _cross(u0x, u0y, u0z, s[2, 0] - s[1, 0], s[2, 1] - s[1, 1], s[2, 2] - s[1, 2])
        n1x, n1y, n1z = _cross(u1x, u1y, u1z, t[2, 0] - t[1, 0], t[2, 1] - t[1, 1], t[2, 2] - t[1, 2])
        ax, ay, az = _unit(u0x, u0y, u0z)
        bx, by, bz = _unit(u1x, u1y, u1z)
        if _dot(ax, ay, az, bx, by, bz) <= -1.0 + 1e-9:  # opposite bones: no arc, no twist
            twists[n] = 0.0
            continue
        mx, my, mz = _arc(ax, ay, az, bx, by, bz, n0x, n0y, n0z)
        cx, cy, cz = _cross(mx, my, mz, n1x, n1y, n1z)
        tau = math.atan2(_dot(bx, by, bz, cx, cy, cz), _dot(mx, my, mz, n1x, n1y, n1z))
        twists[n] = tau * min(bentness(s, bend_sure), bentness(t, bend_sure))


@kernel
def wrap(x):
    """An angle ``x`` within 2 pi of 0, wrapped to (-pi, pi]."""
    return x - 2.0 * math.pi if x > math.pi else (x + 2.0 * math.pi if x <= -math.pi else x)


@kernel
def _turn(ax, ay, az, angle):
    """The quaternion turning by ``angle`` radians about unit ``a``."""
    c, s = math.cos(0.5 * angle), math.sin(0.5 * angle)
    return c, ax * s, ay * s, az * s


@kernel
def two_bone(local, sides, positions, rotations, axis, targets, restart, poles, hold, blend, given_sides, near, max_step,
             straightish):
    """Local rotations that put a limb's end on its target, or as near as it reaches, row by row.

    positions, rotations: (N, 4, 3), (N, 4, 4) world poses of the limb's parent joint, upper,
    middle and end joints (``rotations[:, 0]`` the identity for a limb without a parent).
    axis: (1, 3) the middle joint's hinge axis in the upper joint's frame, or (N, 3) one a row.
    targets: (N, 3). restart: (N,) int, 1 for a row whose frame does not follow the row before's,
    2 for one with no frame before it (the clip's first), else 0. poles: (N, 3), or (0, 3) for
    none: the middle joint turned towards them about the limb's line (a row of NaN: none in that
    row). hold: (N,) how
    much the end keeps its world rotation (1) rather than its local one (0); ``blend``: whether
    any row is below 1 (the end's rotation is then the normalised blend in every row).
    given_sides: (N,) +1 or -1, which way each row's middle joint bends, or (0,) for continuing
    from row to row: of the two bends that make the limb as long as the distance to the target,
    the one keeping the signed bend nearest the row before's; where neither is ``near`` radians
    nearer, and at a restart, the one on the side the joint is bent to (forwards when straighter
    than ``near``), then the smaller. Never a bend further back than the pose solved from, nor
    than ``near`` past straight: a knee or elbow does not cross to the wrong side (a row given the
    backward side whose bend there lies further back bends as far back as allowed, its end short of
    the target). max_step:
    radians a row, the most the bend changes (at a restart, from the pose's own; not at all at
    the clip's first frame, nor at a restart with
    ``given_sides``: a re-solve's row before is another solve's) where that forces it over to the
    other side, until it has caught up, and within ``straightish`` radians of straight, where a
    small move of the target is a large turn of the bend (a soft limit near full extension, in
    time); meanwhile the end lies on the line to its target, short of or past it. max_step 0: no
    bound.
    local: (N, 3, 4) out, the upper, middle and end joints' new local rotations; sides: (N,)
    out, which way each middle joint now bends (straight counts as forwards).
    """
    prev, catching = 0.0, False
    for i in range(targets.shape[0]):
        p, r = positions[i], rotations[i]
        ux, uy, uz = p[2, 0] - p[1, 0], p[2, 1] - p[1, 1], p[2, 2] - p[1, 2]
        vx, vy, vz = p[3, 0] - p[2, 0], p[3, 1] - p[2, 1], p[3, 2] - p[2, 2]
        tx, ty, tz = targets[i, 0] - p[1, 0], targets[i, 1] - p[1, 1], targets[i, 2] - p[1, 2]
        k = i if axis.shape[0] > 1 else 0
        nx, ny, nz = quat_rotate(r[1, 0], r[1, 1], r[1, 2], r[1, 3], axis[k, 0], axis[k, 1], axis[k, 2])
        d = _dot(vx, vy, vz, nx, ny, nz)
        ax, ay, az = vx - d * nx, vy - d * ny, vz - d * nz  # v across the hinge axis
        # |u + turn(v)|^2 = |u|^2 + |v|^2 + 2 (p + q cos t + r sin t): the bend t that makes it |target - hip|^2
        pp = d * _dot(ux, uy, uz, nx, ny, nz)
        qq = _dot(ux, uy, uz, ax, ay, az)
        cx, cy, cz = _cross(nx, ny, nz, ax, ay, az)
        rr = _dot(ux, uy, uz, cx, cy, cz)
        want = 0.5 * (_dot(tx, ty, tz, tx, ty, tz) - _dot(ux, uy, uz, ux, uy, uz) - _dot(vx, vy, vz, vx, vy, vz)) - pp
        phi = math.atan2(rr, qq)
        spread = math.acos(min(max(want / max(math.hypot(qq, rr), 1e-300), -1.0), 1.0))
        t1, t2 = wrap(phi + spread), wrap(phi - spread)
        cx, cy, cz = _cross(ux, uy, uz, ax, ay, az)
        flexed = math.atan2(_dot(cx, cy, cz, nx, ny, nz), _dot(ux, uy, uz, ax, ay, az))
        b1, b2 = flexed + t1, flexed + t2
        if given_sides.shape[0] == 0:
            side = 1.0 if flexed > -near else -1.0
            on1, on2 = side * b1 >= 0.0, side * b2 >= 0.0
            pick1 = abs(t1) <= abs(t2) if on1 == on2 else on1
            if not restart[i] and abs(abs(b1 - prev) - abs(b2 - prev)) > near:
                pick1 = abs(b1 - prev) < abs(b2 - prev)
        else:
            on1, on2 = given_sides[i] * b1 >= 0.0, given_sides[i] * b2 >= 0.0
            pick1 = abs(t1) <= abs(t2) if on1 == on2 else on1
        lowest = min(flexed, -near) - 1e-9  # the furthest back the joint may bend (rounding aside)
        forced = False
        if given_sides.shape[0] and given_sides[i] < 0.0 and (b1 if pick1 else b2) < lowest:
            bend = min(flexed, -near) - flexed  # (asked to bend back, but further than allowed: as far back as allowed)
        else:
            if (b1 >= lowest) != (b2 >= lowest):
                forced = pick1 != (b1 >= lowest)
                pick1 = b1 >= lowest
            bend = t1 if pick1 else t2
        last = flexed if restart[i] else prev  # the bend it comes from (at a restart, the pose's own)
        # (nothing came before the clip's first frame; a re-solve's restart came from another solve)
        bounded = max_step > 0.0 and (restart[i] == 0 or (restart[i] == 1 and given_sides.shape[0] == 0))
        catching = (forced or (catching and not restart[i])) and bounded
        if catching or (bounded and min(abs(last), abs(flexed + bend)) < straightish):
            held = min(max(flexed + bend, last - max_step), last + max_step)
            catching = held != flexed + bend and max_step > 0.0
            bend = held - flexed
        prev = flexed + bend
        sides[i] = 1.0 if flexed + bend >= -near else -1.0
        fw, fx, fy, fz = _turn(nx, ny, nz, bend)
        rx, ry, rz = quat_rotate(fw, fx, fy, fz, vx, vy, vz)
        sw, sx, sy, sz = swing(ux + rx, uy + ry, uz + rz, tx, ty, tz)
        if poles.shape[0] and poles[i, 0] == poles[i, 0]:  # then about the limb's own line, the middle joint towards the pole
            lx, ly, lz = _unit(tx, ty, tz)
            ox, oy, oz = quat_rotate(sw, sx, sy, sz, ux, uy, uz)
            d = _dot(ox, oy, oz, lx, ly, lz)
            ox, oy, oz = ox - d * lx, oy - d * ly, oz - d * lz
            px, py, pz = poles[i, 0] - p[1, 0], poles[i, 1] - p[1, 1], poles[i, 2] - p[1, 2]
            d = _dot(px, py, pz, lx, ly, lz)
            px, py, pz = px - d * lx, py - d * ly, pz - d * lz
            cx, cy, cz = _cross(ox, oy, oz, px, py, pz)
            gw, gx, gy, gz = _turn(lx, ly, lz, math.atan2(_dot(lx, ly, lz, cx, cy, cz), _dot(ox, oy, oz, px, py, pz)))
            sw, sx, sy, sz = quat_mul(gw, gx, gy, gz, sw, sx, sy, sz)
        uw, ux_, uy_, uz_ = quat_mul(sw, sx, sy, sz, r[1, 0], r[1, 1], r[1, 2], r[1, 3])
        mw, mx, my, mz = quat_mul(fw, fx, fy, fz, r[2, 0], r[2, 1], r[2, 2], r[2, 3])
        mw, mx, my, mz = quat_mul(sw, sx, sy, sz, mw, mx, my, mz)
        local[i, 0, 0], local[i, 0, 1], local[i, 0, 2], local[i, 0, 3] = quat_mul(r[0, 0], -r[0, 1], -r[0, 2], -r[0, 3], uw, ux_, uy_, uz_)
        local[i, 1, 0], local[i, 1, 1], local[i, 1, 2], local[i, 1, 3] = quat_mul(uw, -ux_, -uy_, -uz_, mw, mx, my, mz)
        hw, hx, hy, hz = quat_mul(mw, -mx, -my, -mz, r[3, 0], r[3, 1], r[3, 2], r[3, 3])
        if blend:  # towards the end's own local rotation, normalised linear blend
            ow, ox, oy, oz = quat_mul(r[2, 0], -r[2, 1], -r[2, 2], -r[2, 3], r[3, 0], r[3, 1], r[3, 2], r[3, 3])
            k = hold[i]
            o = (k - 1.0) if ow * hw + ox * hx + oy * hy + oz * hz < 0.0 else (1.0 - k)
            hw, hx, hy, hz = k * hw + o * ow, k * hx + o * ox, k * hy + o * oy, k * hz + o * oz
            size = max(math.sqrt(hw * hw + hx * hx + hy * hy + hz * hz), 1e-300)
            hw, hx, hy, hz = hw / size, hx / size, hy / size, hz / size
        local[i, 2, 0], local[i, 2, 1], local[i, 2, 2], local[i, 2, 3] = hw, hx, hy, hz


@kernel
def _correction(solved, before, r, k):
    """solved[r, k] x before[r, k]^-1: the turn laid over the capture's rotation."""
    return quat_mul(solved[r, k, 0], solved[r, k, 1], solved[r, k, 2], solved[r, k, 3], before[r, k, 0], -before[r, k, 1],
                    -before[r, k, 2], -before[r, k, 3])


@kernel
def _from_identity(w, x, y, z, t):
    """The unit quaternion a fraction ``t`` of the way from the identity to unit ``(w, x, y, z)``, the short way round."""
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    angle = math.acos(min(w, 1.0))
    sin = math.sin(angle)
    k0, k1 = (1.0 - t, t) if sin < 1e-9 else (math.sin((1.0 - t) * angle) / sin, math.sin(t * angle) / sin)
    w, x, y, z = k0 + k1 * w, k1 * x, k1 * y, k1 * z
    size = math.sqrt(w * w + x * x + y * y + z * z)
    return w / size, x / size, y / size, z / size


@kernel
def eased_layer(out, before, solved, weights, carried, eased, first, last):
    """out (E, K, 4): the local rotations of a limb's K joints at its ``eased`` (E,) rows of a
    reach's window, a correction laid over the capture's ``before`` (N, K, 4) in joint space:
    the one turning it into ``solved`` (N, K, 4) at the held row next to each (``first`` on the
    way in, ``last`` on the way out), carried on at the rate it changes there (from the held row
    inwards of it) for ``carried`` (N,) frames (signed: negative before the hold), and grown
    along the reach's ``weights`` (N,)."""
    for e in range(eased.shape[0]):
        row = eased[e]
        edge = last if row > first else first
        inner = min(max(edge - 1 if row > first else edge + 1, first), last)
        later, earlier = (edge, inner) if row > first else (inner, edge)
        w = weights[row]
        for k in range(out.shape[1]):
            lw, lx, ly, lz = _correction(solved, before, later, k)
            ew, ex, ey, ez = _correction(solved, before, earlier, k)
            sw, sx, sy, sz = quat_mul(lw, lx, ly, lz, ew, -ex, -ey, -ez)  # its change a frame at the hold's edge
            aw, ax, ay, az = _from_identity(sw, sx, sy, sz, carried[row])
            cw, cx, cy, cz = _correction(solved, before, edge, k)
            aw, ax, ay, az = _from_identity(*quat_mul(aw, ax, ay, az, cw, cx, cy, cz), w)
            out[e, k, 0], out[e, k, 1], out[e, k, 2], out[e, k, 3] = quat_mul(aw, ax, ay, az, before[row, k, 0], before[row, k, 1],
                                                                              before[row, k, 2], before[row, k, 3])


@kernel
def ramped(out, values, restart, rate):
    """out (N,): a profile of corrections ``values`` (N,) >= 0 (an elbow's swivel, a target's
    pull back) that changes at most ``rate`` a row: the smallest above ``values`` (each row's need
    spread to its neighbours), then brought down to ``rate`` at the first and last row of each run
    of consecutive rows (``restart`` (N,) int: 1 a row whose frame does not follow the row
    before's, 2 one with no frame before it (not brought down there), else 0), the frames beyond
    being uncorrected; there it may fall short of ``values``."""
    n = values.shape[0]
    for i in range(n):
        out[i] = values[i] if i == 0 or restart[i] else max(values[i], out[i - 1] - rate)
    for i in range(n - 2, -1, -1):
        if not restart[i + 1]:
            out[i] = max(out[i], out[i + 1] - rate)
    edge = 0.0
    for i in range(n):
        edge = (math.inf if restart[i] == 2 else rate) if i == 0 or restart[i] else edge + rate
        out[i] = min(out[i], edge)
    for i in range(n - 1, -1, -1):
        edge = rate if i == n - 1 or restart[i + 1] else edge + rate
        out[i] = min(out[i], edge)
