"""Anatomical joint limits of a humanoid, measured on world poses, with defaults per joint type.

Angles are measured in body frames carried by the pelvis and chest joints' rotations (so that
nothing the limbs or the neck do moves them): each joint's frame of (lateral to the left, up,
forward = lateral x up) axes is found once, in the joint's own axes, from a capture (the hips or
shoulders for lateral, the spine or neck for up, averaged over its frames). Conventions (degrees in the tables, radians in
the arrays):

- ``hip``, ``shoulder`` (three-axis, and ``clavicle``, the sterno-clavicular joint): the bone's
  tilt from hanging straight down (the clavicle: from straight out to the side), as the
  irregular cone of ``kernels.fabrik_limits``: the largest tilts towards the front (flexion),
  the outside (abduction; the clavicle: up, elevation), the back (extension) and the inside
  (adduction; the clavicle: down);
- ``ankle``, ``wrist`` (two-axis): the foot's (ankle to toe) or hand's (wrist to its first
  child) tilt, in a frame carried by the knee's or elbow's rotation, from its mean direction in
  the capture: up (dorsiflexion, wrist extension), outward, down, inward;
- ``knee``, ``elbow`` (hinges): the angle between the two bones, ``[min, max]`` (0 is straight);
- ``neck``: the head's turn from the chest (``mocap.edit.look``), from the capture's mean head
  (the yaw from the rest pose's too):
  yaw (rotation) each way, pitch up (extension), pitch down (flexion), roll (lateral flexion)
  each way; a healthy young adult's active ranges of the cervical spine, head and neck together
  (J. Muscolino, "Cervical spine ranges of motion", learnmuscles.com anatomy glossary: rotation
  80, extension 80, flexion 50, lateral flexion 45 degrees).

A mapping file may override any of them in a ``[limits]`` table, e.g. ``knee = [0, 140]`` or
``shoulder = [170, 170, 60, 40]``.
"""

import math
from enum import IntEnum

import numpy as np

from mocap.kernels import anatomy as kernels
from mocap.arrays import unit, unit_vector
from mocap.chains import Limit, neutral_frames
from mocap.rotations import cross, quat_to_matrix, swing_between


CONES = ("hip", "shoulder", "clavicle", "ankle", "wrist")
HINGES = ("knee", "elbow")
DEFAULTS = {  # degrees, roomy: captured motion measured this way reaches past textbook ranges
    "hip": (130.0, 60.0, 40.0, 35.0),  # flexion, abduction, extension, adduction
    "shoulder": (180.0, 180.0, 70.0, 60.0),
    "clavicle": (35.0, 45.0, 35.0, 30.0),  # forward, up, back, down
    "ankle": (55.0, 50.0, 75.0, 50.0),  # about the capture's mean foot: dorsiflexion, eversion, plantarflexion, inversion
    "wrist": (80.0, 80.0, 90.0, 80.0),  # about the capture's mean hand: extension, radial, flexion, ulnar
    "knee": (0.0, 160.0),
    "elbow": (0.0, 160.0),
    "neck": (80.0, 80.0, 50.0, 45.0),  # yaw each way, pitch up, pitch down, roll each way (not roomy: the head holds there)
}
class Neutral(IntEnum):
    """A cone's neutral direction in the body frame (the plain ints ``kernels.anatomy.cone_outside``
    takes): ``DOWN`` (hips, shoulders), ``SIDEWAYS`` (clavicles), ``FORWARD`` (ankles, wrists)."""

    DOWN = kernels.DOWN
    SIDEWAYS = kernels.SIDEWAYS
    FORWARD = kernels.FORWARD


NEUTRAL = {"hip": Neutral.DOWN, "shoulder": Neutral.DOWN, "clavicle": Neutral.SIDEWAYS, "ankle": Neutral.FORWARD,
           "wrist": Neutral.FORWARD}
SLACK_DEG = 1e-6  # measurement noise allowed at a limit's edge


def check_limits(table, where="limits"):
    """A ``{joint type: degrees}`` table merged over the defaults; ``ValueError`` naming a bad entry."""
    out = dict(DEFAULTS)
    for kind, values in table.items():
        if kind not in DEFAULTS:
            raise ValueError(f"{where}: unknown joint type {kind!r}; expected one of {', '.join(DEFAULTS)}")
        size = 2 if kind in HINGES else 4
        ok = isinstance(values, (list, tuple)) and len(values) == size and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if ok and kind not in HINGES:
            ok = all(0 <= v <= 180 for v in values)
        if ok and kind in HINGES:
            ok = 0 <= values[0] <= values[1] <= 180
        if not ok:
            expected = ("[min, max] with 0 <= min <= max <= 180" if kind in HINGES
                        else f"four {'cone ' * (kind in CONES)}angles in [0, 180]")
            raise ValueError(f"{where}: {kind!r}: expected {expected}, found {values!r}")
        out[kind] = tuple(float(v) for v in values)
    return out


EYE = np.eye(3)  # (a hinge's axes: unused)


class Anatomy:
    """The limits of one skeleton's humanoid and its body frames (from ``pose``, a
    ``WorldPose`` of all joints over some captured frames)."""

    def __init__(self, body, pose):
        self.body = body
        self.limits = body.limits
        step = max(1, len(pose.positions) // 2000)  # means over a couple of thousand frames are plenty
        ends, roles, spans, (self._roles, frame_of, *checks) = body.memo("anatomy", lambda: _layout(body))
        self.ends = dict(ends)  # ankle or wrist role -> the joint its foot or hand points to
        sums = np.empty((len(spans), 3))
        kernels.direction_sums(sums, np.ascontiguousarray(pose.positions), np.ascontiguousarray(pose.rotations), spans, step)
        self.axes = _axes(sums.tolist(), roles)  # joint role -> (3, 3) columns (lateral, up, forward) in that joint's axes
        frame_axes = np.array([self.axes[role] for role in roles] + [EYE])[frame_of]  # (each check's; a hinge's unused)
        self._checks = (checks[0], checks[1], frame_axes, *checks[2:])
        self._picked = {}  # roles asked -> (roles, the checks' arrays): each set's arrays taken once

    def _carrier(self, role):
        """The joint whose rotation carries the frame of ``role``."""
        return _carrier(self.body, role)

    def frames(self, rotations, columns=None):
        """``{"pelvis", "chest": (N, 3, 3)}`` world body frames (columns lateral, up, forward)
        under the joints' rotations (N, J, 4) (``columns``: where each joint is in them)."""
        out = {}
        for role in ("pelvis", "chest"):
            j = self.body.joint(role)
            q = np.ascontiguousarray(rotations[:, j if columns is None else columns[j]])
            out[role] = quat_to_matrix(q) @ self.axes[role]
        return out

    def broken(self, positions, rotations, roles=None, columns=None):
        """``{joint role: (N,) bool}`` frames where a joint is outside its limits, for the hips,
        knees, ankles, shoulders, elbows, wrists and clavicles (or only ``roles``) of a pose: positions (N, K, 3),
        rotations (N, K, 4), joint j in column ``columns[j]`` (default j). In one kernel call."""
        picked, (hinge, joints, axes, side, neutral, bounds) = self.checks(roles)
        joints = joints if columns is None else np.asarray(columns, np.int64)[joints]
        out = np.empty((len(picked), len(positions)), bool)
        kernels.limits_outside(out, np.ascontiguousarray(positions), np.ascontiguousarray(rotations), hinge, joints, axes, side,
                               neutral, bounds)
        return dict(zip(picked, out))

    def checks(self, roles=None):
        """``(roles, (hinge, joints, axes, side, neutral, bounds))``: the limit checks of ``roles``
        (default all) in ``broken``'s order, as ``kernels.anatomy.limits_outside`` takes them
        (worked out once per set of roles)."""
        key = None if roles is None else tuple(roles)
        if key not in self._picked:
            keep = [i for i, role in enumerate(self._roles) if key is None or role in key]
            self._picked[key] = [self._roles[i] for i in keep], [np.ascontiguousarray(a[keep]) for a in self._checks]
        return self._picked[key]

    def chain_limits(self, joints, positions, rotations, columns):
        """The anatomical limits of a chain, for ``mocap.chains.solve_chains``.

        joints: (m + 1,) skeleton joints, base first, posed as ``positions`` (N, m + 1, 3) with
        the pose's rotations (N, K, 4), joint j in column ``columns[j]``. Returns ``(limits,
        starts, limit_frames)``: a ``Limit`` per bone and (N, m, 3, 3) frames (see
        ``solve_chains``). Hip, shoulder and clavicle cones are in the pelvis's or chest's
        frame; an ankle's or wrist's in the knee's or elbow's (for the bone to the foot's or hand's
        end joint); a knee or elbow is a hinge about the axis it bends about in the capture, the
        upper bone free to twist so that it bends the way a target needs. Other joints are free.
        A cone past the chain's first joint is carried by the bone above it (exact for ankles
        and wrists; for a shoulder below a clavicle, as long as the clavicle moves little).
        """
        roles = {int(j): r for r, j in self.body.joints.items()}
        body = self.frames(rotations, columns)
        poles = pointing(body)
        bones = unit(np.diff(positions, axis=1))
        starts = neutral_frames(positions)
        limits, world = [], {}
        for i, j in enumerate(joints[:-1]):
            side, _, kind = roles.get(int(j), "").partition("_")
            if kind in HINGES and i > 0:  # the upper bone starts in the hinge's frame: y against the bend
                upper, lower = bones[:, i - 1], bones[:, i]
                bend = lower - np.sum(lower * upper, -1, keepdims=True) * upper
                pole = poles[f"{side}_{kind}"]  # where the capture holds the limb straight
                hint = -pole + np.sum(pole * upper, -1, keepdims=True) * upper
                bent = np.linalg.norm(bend, axis=-1, keepdims=True) > np.sin(np.radians(5.0))
                y = -unit(np.where(bent, bend, hint))
                starts[:, i - 1] = np.stack([cross(y, upper), y, upper], axis=-1)
                starts[:, i] = quat_to_matrix(swing_between(upper, lower)) @ starts[:, i - 1]
                world[i] = starts[:, i - 1]
                limits.append(Limit.hinge_deg(*self.limits[kind]))
                continue
            cone = kind in ("hip", "shoulder", "clavicle") or (kind in ("ankle", "wrist") and self.ends.get(f"{side}_{kind}") == joints[i + 1])
            if not cone:
                limits.append(Limit.free())
                continue
            if kind in ("ankle", "wrist"):
                carrier = self._carrier(f"{side}_{kind}")
                axes = quat_to_matrix(np.ascontiguousarray(rotations[:, columns[carrier]])) @ self.axes[f"{side}_{kind}"]
            else:
                axes = body["pelvis" if kind == "hip" else "chest"]
            lateral, up, forward = axes[:, :, 0], axes[:, :, 1], axes[:, :, 2]
            sign = 1.0 if side == "left" else -1.0
            z, x = {"hip": (-up, forward), "shoulder": (-up, forward), "clavicle": (sign * lateral, forward)}.get(kind, (forward, up))
            world[i] = np.stack([x, cross(z, x), z], axis=-1)
            front, out, back, inward = self.limits[kind]  # the frame's y is the inside on the left, the outside on the right
            limits.append(Limit.cone_deg(front, inward, back, out) if side == "left" else Limit.cone_deg(front, out, back, inward))
        limit_frames = np.broadcast_to(np.eye(3), starts.shape).copy()
        limit_frames[:, 0] = world.get(0, starts[:, 0])
        for i, frame in world.items():
            if i > 0:
                limit_frames[:, i] = np.swapaxes(starts[:, i - 1], -1, -2) @ frame
        return limits, starts, limit_frames


def _carrier(body, role):
    """The joint whose rotation carries the frame of ``role``."""
    if role.endswith(("ankle", "wrist")):
        return body.joint(role.replace("ankle", "knee").replace("wrist", "elbow"))
    return body.joint(role)


def _layout(body):
    """What ``Anatomy`` takes from the skeleton alone (worked out once per body): ``(ends, roles,
    spans, checks)``: the ankles' and wrists' end joints; the body frames' roles and their
    ``kernels.anatomy.direction_sums`` rows (two a role: its lateral, then its other direction);
    and every limit ``broken`` checks, ``(roles, frame_of, hinge, joints, side, neutral, bounds)``
    as ``kernels.anatomy.limits_outside`` takes them with ``frame_of`` (R,), each check's body
    frame (its index in ``roles``; -1, a hinge: none), in place of its axes: a cone's joints
    (upper, lower, the body frame's joint) and ``cone_outside``'s further arguments, or a hinge's
    (a, b, c) and its bounds (lo, hi)."""
    j, sk = body.joints, body.skeleton
    neck = body.path("chest", "head")[-1]
    hips, shoulders = (j["left_hip"], j["right_hip"], 1), (j["left_shoulder"], j["right_shoulder"], 1)
    frames = {"pelvis": (j["pelvis"], hips, (j["chest"], j["pelvis"], 0)), "chest": (j["chest"], shoulders, (neck, j["chest"], 0))}
    ends = {}
    for side in ("left", "right"):
        wrist = j[f"{side}_wrist"]
        for role, end in {f"{side}_ankle": j.get(f"{side}_toe"),
                          f"{side}_wrist": next((int(c) for c in sk.children(wrist) if np.linalg.norm(sk.offsets[c]) > 0), None)}.items():
            if end is not None:
                ends[role] = end
                frames[role] = (_carrier(body, role), hips if role.endswith("ankle") else shoulders, (end, j[role], 0))
    spans = np.array([(carrier, *d) for carrier, *directions in frames.values() for d in directions], np.int64)
    roles = list(frames)
    slack = np.radians(SLACK_DEG)
    limits = {kind: np.radians(v) for kind, v in body.limits.items()}
    checks = [], [], [], [], [], [], []  # roles, frame_of, hinge, joints, side, neutral, bounds

    def check(*values):
        for column, value in zip(checks, values):
            column.append(value)

    for side_name, sign in (("left", 1.0), ("right", -1.0)):
        s = {r: body.joint(f"{side_name}_{r}") for r in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")}
        cones = {f"{side_name}_hip": ("hip", s["hip"], s["knee"], "pelvis"),
                 f"{side_name}_shoulder": ("shoulder", s["shoulder"], s["elbow"], "chest")}
        if f"{side_name}_clavicle" in body.joints:
            cones[f"{side_name}_clavicle"] = ("clavicle", body.joint(f"{side_name}_clavicle"), s["shoulder"], "chest")
        for part in ("ankle", "wrist"):
            if f"{side_name}_{part}" in ends:
                cones[f"{side_name}_{part}"] = (part, s[part], ends[f"{side_name}_{part}"], f"{side_name}_{part}")
        for role, (kind, upper, lower, frame) in cones.items():
            check(role, roles.index(frame), False, (int(upper), int(lower), int(_carrier(body, frame))), sign, int(NEUTRAL[kind]),
                  limits[kind] + slack)
        for role, (kind, a, b, c) in {f"{side_name}_knee": ("knee", s["hip"], s["knee"], s["ankle"]),
                                      f"{side_name}_elbow": ("elbow", s["shoulder"], s["elbow"], s["wrist"])}.items():
            lo, hi = limits[kind]
            check(role, -1, True, (int(a), int(b), int(c)), 0.0, 0, (float(lo - slack), float(hi + slack), 0.0, 0.0))
    names, frame_of, hinge, joints, side, neutral, bounds = checks
    return ends, roles, spans, (names, np.array(frame_of, np.int64), np.array(hinge, bool), np.array(joints, np.int64),
                                np.array(side, np.float64), np.array(neutral, np.int64), np.array(bounds, np.float64))


def _axes(sums, roles):
    """``{role: (3, 3)}`` columns (lateral, up, forward) in each joint's axes from its summed
    lateral and other direction (``sums``: 2 lists of 3 floats a role,
    ``kernels.anatomy.direction_sums``), made unit and orthonormal: for the pelvis and chest the
    other is up (lateral kept, then up), else forward, the neutral direction (forward kept, then
    lateral). numpy's numbers: ``unit_vector``'s and ``ndarray.dot``'s (summed in order) in
    Python floats, the crosses in one ``mocap.rotations.cross``."""
    kept, pairs = [], []
    for i, role in enumerate(roles):
        side, other = _unit(sums[2 * i]), _unit(sums[2 * i + 1])
        if role in ("pelvis", "chest"):
            d = other[0] * side[0] + other[1] * side[1] + other[2] * side[2]
            other = _unit([o - d * v for o, v in zip(other, side)])
            kept.append((side, other))
            pairs.append((side, other))
        else:
            d = side[0] * other[0] + side[1] * other[1] + side[2] * other[2]
            side = _unit([v - d * o for v, o in zip(side, other)])
            kept.append((side, other))
            pairs.append((other, side))
    crossed = cross(np.array([a for a, _ in pairs]), np.array([b for _, b in pairs])).tolist()
    out = {}
    for role, (side, other), third in zip(roles, kept, crossed):
        columns = (side, other, third) if role in ("pelvis", "chest") else (side, third, other)
        out[role] = np.array(columns).T.copy()
    return out


def _unit(v):
    """``unit_vector`` of 3 floats, as 3 floats."""
    x, y, z = v
    size = math.sqrt((x * x + z * z) + y * y)
    if not math.isfinite(size):
        return unit_vector(np.array(v)).tolist()
    size = max(size, 1e-300)
    return [x / size, y / size, z / size]


def pointing(frames):
    """``{"left_knee", ..., "right_elbow": (N, 3)}`` which way each knee or elbow points where the
    limb is held straight: knees forward, elbows back and out, in the body ``frames`` (``Anatomy.frames``)."""
    pelvis, chest = frames["pelvis"], frames["chest"]
    out = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        out[f"{side}_knee"] = pelvis[:, :, 2]
        out[f"{side}_elbow"] = -chest[:, :, 2] + sign * chest[:, :, 0]
    return out
