"""Three-joint limbs (shoulder, elbow, wrist; hip, knee, ankle): which way the middle joint
points, the upper bone's twist that keeps the capture's bend axis (positions (N, 3, 3) per
problem: base, middle, end), and which of a hinge's two bends to a given reach continues the
frame before's."""

import math

from kernels.jit import kernel, prange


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
def continuous_bends(bend, turn1, turn2, flexed, restart, near):
    """bend: (N,) out, of each row's two turns ``turn1``, ``turn2`` (N,) of a middle joint about
    its hinge (radians), the one that keeps its signed bend (``flexed`` (N,) + the turn) nearest
    the row before's; where neither is ``near`` radians nearer than the other, and at a ``restart`` (N,)
    bool (the rows' first frame, or one after a gap), the one on the side the joint is bent to
    (forwards when it is straighter than ``near``), then the smaller turn."""
    prev = 0.0
    for i in range(bend.shape[0]):
        a, b = flexed[i] + turn1[i], flexed[i] + turn2[i]
        side = 1.0 if flexed[i] > -near else -1.0
        on1, on2 = side * a >= 0.0, side * b >= 0.0
        pick1 = abs(turn1[i]) <= abs(turn2[i]) if on1 == on2 else on1
        if not restart[i]:
            d1, d2 = abs(a - prev), abs(b - prev)
            if abs(d1 - d2) > near:
                pick1 = d1 < d2
        bend[i] = turn1[i] if pick1 else turn2[i]
        prev = flexed[i] + bend[i]
