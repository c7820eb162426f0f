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
- ``knee``, ``elbow`` (hinges): the angle between the two bones, ``[min, max]`` (0 is straight).

A mapping file may override any of them in a ``[limits]`` table, e.g. ``knee = [0, 140]`` or
``shoulder = [170, 170, 60, 40]``.
"""

import numpy as np

from kernels import anatomy as kernels
from mocap.rotations import quat_rotate, quat_to_matrix


CONES = ("hip", "shoulder", "clavicle")
HINGES = ("knee", "elbow")
DEFAULTS = {  # degrees, roomy: captured motion measured this way reaches past textbook ranges
    "hip": (130.0, 60.0, 40.0, 35.0),  # flexion, abduction, extension, adduction
    "shoulder": (180.0, 180.0, 70.0, 60.0),
    "clavicle": (35.0, 45.0, 35.0, 30.0),  # forward, up, back, down
    "knee": (0.0, 160.0),
    "elbow": (0.0, 160.0),
}
SLACK_DEG = 1e-6  # measurement noise allowed at a limit's edge


def check_limits(table, where="limits"):
    """A ``{joint type: degrees}`` table merged over the defaults; ``ValueError`` naming a bad entry."""
    out = dict(DEFAULTS)
    for kind, values in table.items():
        if kind not in DEFAULTS:
            raise ValueError(f"{where}: unknown joint type {kind!r}; expected one of {', '.join(DEFAULTS)}")
        size = 4 if kind in CONES else 2
        ok = isinstance(values, (list, tuple)) and len(values) == size and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if ok and kind in CONES:
            ok = all(0 <= v <= 180 for v in values)
        if ok and kind in HINGES:
            ok = 0 <= values[0] <= values[1] <= 180
        if not ok:
            expected = "four cone angles in [0, 180]" if kind in CONES else "[min, max] with 0 <= min <= max <= 180"
            raise ValueError(f"{where}: {kind!r}: expected {expected}, found {values!r}")
        out[kind] = tuple(float(v) for v in values)
    return out


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


class Anatomy:
    """The limits of one skeleton's humanoid and its body frames (from ``pose``, a
    ``WorldPose`` of all joints over some captured frames)."""

    def __init__(self, body, pose):
        self.body = body
        self.limits = body.limits
        p, r = pose.positions, pose.rotations
        neck = body.path("chest", "head")[-1]
        self.axes = {}
        for joint, left, right, high in (("pelvis", "left_hip", "right_hip", body.joint("chest")),
                                         ("chest", "left_shoulder", "right_shoulder", neck)):
            j = body.joint(joint)
            to_local = r[:, j] * [1.0, -1.0, -1.0, -1.0]
            lateral = quat_rotate(to_local, _unit(p[:, body.joint(left)] - p[:, body.joint(right)])).sum(0)
            up = quat_rotate(to_local, _unit(p[:, high] - p[:, j])).sum(0)
            lateral = lateral / np.linalg.norm(lateral)
            up = up - up.dot(lateral) * lateral
            up = up / np.linalg.norm(up)
            self.axes[joint] = np.stack([lateral, up, np.cross(lateral, up)], axis=-1)  # (3, 3) columns

    def frames(self, rotations, columns=None):
        """``{"pelvis", "chest": (N, 3, 3)}`` world body frames (columns lateral, up, forward)
        under the joints' rotations (N, J, 4) (``columns``: where each joint is in them)."""
        out = {}
        for joint, axes in self.axes.items():
            j = self.body.joint(joint)
            q = np.ascontiguousarray(rotations[:, j if columns is None else columns[j]])
            out[joint] = quat_to_matrix(q) @ axes
        return out

    def broken(self, positions, rotations, roles=None, columns=None):
        """``{joint role: (N,) bool}`` frames where a joint is outside its limits, for the hips,
        knees, shoulders, elbows and clavicles (or only ``roles``) of a pose: positions (N, K, 3),
        rotations (N, K, 4), joint j in column ``columns[j]`` (default j)."""
        body, limits = self.body, self.limits
        col = (lambda j: int(j)) if columns is None else (lambda j: int(columns[j]))  # noqa: E731
        positions, rotations = np.ascontiguousarray(positions), np.ascontiguousarray(rotations)
        slack = np.radians(SLACK_DEG)
        out = {}
        for side, sign in (("left", 1.0), ("right", -1.0)):
            j = {r: body.joint(f"{side}_{r}") for r in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")}
            cones = {f"{side}_hip": ("hip", j["hip"], j["knee"], "pelvis"),
                     f"{side}_shoulder": ("shoulder", j["shoulder"], j["elbow"], "chest")}
            if f"{side}_clavicle" in body.joints:
                cones[f"{side}_clavicle"] = ("clavicle", body.joint(f"{side}_clavicle"), j["shoulder"], "chest")
            hinges = {f"{side}_knee": ("knee", j["hip"], j["knee"], j["ankle"]),
                      f"{side}_elbow": ("elbow", j["shoulder"], j["elbow"], j["wrist"])}
            for role, (kind, upper, lower, frame) in cones.items():
                if roles is None or role in roles:
                    out[role] = np.empty(len(positions), bool)
                    kernels.cone_outside(out[role], positions, rotations, col(upper), col(lower), col(body.joint(frame)),
                                         self.axes[frame], sign, kind == "clavicle", np.radians(limits[kind]) + slack)
            for role, (kind, a, b, c) in hinges.items():
                if roles is None or role in roles:
                    out[role] = np.empty(len(positions), bool)
                    lo, hi = np.radians(limits[kind])
                    kernels.hinge_outside(out[role], positions, col(a), col(b), col(c), lo - slack, hi + slack)
        return out
