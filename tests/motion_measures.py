"""Independent measurements for judging edited motion (foot skate, floor, continuity, peaks).

This module deliberately shares no code with the project's solver or helpers: it uses
``mocap.load`` only to read a BVH file (``motion.skeleton`` fields ``names``, ``parents``,
``offsets``, ``pos_cols``, ``rot_cols``, ``rot_axes``; ``motion.channels``; ``motion.frame_time``)
and computes everything else with numpy and ``scipy.spatial.transform.Rotation``.

Conventions
-----------
* Channels are (F, C) float64, rotations in degrees. A joint's rotation channels compose
  intrinsically in the listed order (listed "ZYX" -> R = Rz @ Ry @ Rx, scipy's uppercase "ZYX").
* Position channels REPLACE the matching OFFSET component (root and any other joint).
* ``parents[i] < i``; End Sites are joints without channels.
* Positions are in the file's length units ("u"); times in seconds; speeds u/s; accelerations
  u/s^2; angular speeds deg/s.
* Quaternions are scipy's scalar-last order (x, y, z, w).
* Frame sets/windows are half-open ``A:B`` = frames A..B-1.
* ``up`` is a pair ``(axis, sign)``: height of a point p is ``sign * p[..., axis]``.

Thresholds (all relative to the leg length L = hip-knee + knee-ankle):
* contact: height above floor <= 6 % L and horizontal speed < 0.3 L/s;
* fast slide: both ankle and toe horizontal speed > 0.25 L/s (20 cm/s for an 80 cm leg);
* below floor: a foot point more than 0.5 % L under the floor.

Natural motion (issue 24): ``acceptance`` judges an edit against its source by the bars in
``BARS`` (hinges, joint speeds, the root's travel, the head, soles on the floor asked for, boxes, shins, hands in
the torso, sharp knee dips); each measure's function says what it measures and how.
"""

import argparse
import json
import sys
import warnings
from functools import cached_property

import numpy as np
from scipy.spatial.transform import Rotation

CONTACT_HEIGHT = 0.06  # of leg length, above the floor
CONTACT_SPEED = 0.3  # leg lengths per second, horizontal
FAST_SLIDE_SPEED = 0.25  # leg lengths per second (20 cm/s at an 80 cm leg)
BELOW_FLOOR = 0.005  # of leg length
FLOOR_PERCENTILE = 2.0
ROBUST_PERCENTILE = 99.5

_AXIS_LETTERS = "XYZ"

# --------------------------------------------------------------------------------------------
# Name table (built from the corpus' hierarchies, independent of mocap/mappings)
# --------------------------------------------------------------------------------------------

# Per side: candidate names with "{S}" = Left/Right, "{s}" = L/R, "{l}" = l/r.
_SIDE_ROLES = {
    "hip": ["{S}UpLeg", "{S}Hip", "UpperLeg_{s}", "{S}Thigh", "{S}UpperLeg"],
    "knee": ["{S}Leg", "{S}Knee", "LowerLeg_{s}", "{S}Shin", "{S}LowerLeg"],
    "ankle": ["{S}Foot", "{S}Ankle", "Foot_{s}"],
    "toe": ["{S}ToeBase", "{S}Toe", "{S}Toes", "Toes_{s}", "{S}ForeFoot", "{S}Toe_End"],
    "wrist": ["{S}Hand", "{S}Wrist", "Hand_{s}", "{l}hand"],
}
_CENTER_ROLES = {
    "hips": ["Hips", "hips", "Pelvis", "pelvis", "Hip"],
    "neck": ["lowerneck", "Neck", "neck", "Neck1"],
    "head": ["Head", "head"],
}


def humanoid_table(names):
    """Joint indices of the body parts this module needs, from the joint ``names`` (J,).

    Returns a dict: ``hips``, ``neck`` (may be None), ``head`` (ints), ``spine`` (list of joints
    strictly between hips and neck -- or head where there is no neck -- on the parent chain),
    and per side ``left``/``right`` dicts with ``hip``, ``knee``, ``ankle``, ``toe``, ``wrist``.
    Raises ``KeyError`` when a required role is missing.
    """
    index = {n: i for i, n in enumerate(names)}

    def find(cands, fmt=None, required=True, role=""):
        for c in cands:
            n = c.format(**fmt) if fmt else c
            if n in index:
                return index[n]
        if required:
            raise KeyError(f"no joint for role {role!r} among {names[:8]}...")
        return None

    table = {}
    for role, cands in _CENTER_ROLES.items():
        table[role] = find(cands, required=(role != "neck"), role=role)
    for side, fmt in (("left", dict(S="Left", s="L", l="l")), ("right", dict(S="Right", s="R", l="r"))):
        table[side] = {role: find(c, fmt, role=f"{side} {role}") for role, c in _SIDE_ROLES.items()}
    return table


def ancestors(parents, j):
    """``j`` and the joints above it, child first."""
    out = []
    while j >= 0:
        out.append(int(j))
        j = parents[j]
    return out


def spine_joints(parents, table):
    """Joints strictly between ``table['hips']`` and the neck (or head), root-side first."""
    top = table["neck"] if table["neck"] is not None else table["head"]
    chain = ancestors(parents, top)[1:]  # strict ancestors of top, child-first
    hips = table["hips"]
    if hips not in chain:
        return []
    return list(reversed(chain[: chain.index(hips)]))


# --------------------------------------------------------------------------------------------
# Forward kinematics
# --------------------------------------------------------------------------------------------


def _qmul(a, b):
    """Hamilton product of (..., 4) scalar-last quaternions."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def _qrot(q, v):
    """Rotate (..., 3) vectors by (..., 4) scalar-last unit quaternions."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def local_rotations(motion):
    """Local joint rotations, (F, J, 4) scalar-last quaternions (x, y, z, w).

    Built per joint with ``Rotation.from_euler(<listed axes, uppercase = intrinsic>, degrees)``;
    joints without rotation channels (End Sites) get the identity.
    """
    sk = motion.skeleton
    ch = np.asarray(motion.channels, np.float64)
    F, J = ch.shape[0], len(sk.names)
    q = np.zeros((F, J, 4))
    q[..., 3] = 1.0
    rot_cols = np.asarray(sk.rot_cols)
    rot_axes = np.asarray(sk.rot_axes)
    for j in range(J):
        cols = [int(c) for c in rot_cols[j] if c >= 0]
        if not cols or F == 0:
            continue
        seq = "".join(_AXIS_LETTERS[int(a)] for a in rot_axes[j][: len(cols)])
        q[:, j] = Rotation.from_euler(seq, ch[:, cols], degrees=True).as_quat()
    return q


def local_offsets(motion):
    """Per-frame local translations (F, J, 3): OFFSETs with position channels replacing their
    matching component (file units)."""
    sk = motion.skeleton
    ch = np.asarray(motion.channels, np.float64)
    F, J = ch.shape[0], len(sk.names)
    off = np.broadcast_to(np.asarray(sk.offsets, np.float64), (F, J, 3)).copy()
    pos_cols = np.asarray(sk.pos_cols)
    for j in range(J):
        for k in range(3):
            c = int(pos_cols[j, k])
            if c >= 0:
                off[:, j, k] = ch[:, c]
    return off


def fk_full(motion):
    """Forward kinematics: ``(positions (F, J, 3) file units, local quats (F, J, 4),
    world quats (F, J, 4))``, quaternions scalar-last."""
    parents = np.asarray(motion.skeleton.parents)
    ql = local_rotations(motion)
    off = local_offsets(motion)
    F, J = ql.shape[:2]
    pos = np.zeros((F, J, 3))
    qw = np.zeros_like(ql)
    for j in range(J):
        p = int(parents[j])
        if p < 0:
            pos[:, j] = off[:, j]
            qw[:, j] = ql[:, j]
        else:
            pos[:, j] = pos[:, p] + _qrot(qw[:, p], off[:, j])
            qw[:, j] = _qmul(qw[:, p], ql[:, j])
    qw /= np.linalg.norm(qw, axis=-1, keepdims=True)
    return pos, ql, qw


def fk(motion):
    """Forward kinematics of a ``Motion``.

    Returns ``(positions, local_rotations)``: world joint positions (F, J, 3) in the file's units
    (End Sites included) and local joint rotations as (F, J, 4) scalar-last quaternions
    (x, y, z, w; ``Rotation.from_quat`` reads them).
    """
    pos, ql, _ = fk_full(motion)
    return pos, ql


# --------------------------------------------------------------------------------------------
# Body frame: up axis, leg length, floor, T-pose
# --------------------------------------------------------------------------------------------


def up_axis(positions, names, table=None, frames=None):
    """World up axis detected from the body: the head above the feet.

    positions (F, J, 3); names (J,) joint names (or pass ``table`` from ``humanoid_table``);
    frames: optional frame indices to use (default all). Returns ``(axis 0/1/2, sign +1/-1)``
    from the median head-minus-mean-feet vector's dominant component.
    """
    t = table or humanoid_table(names)
    feet = [t[s][r] for s in ("left", "right") for r in ("ankle", "toe")]
    P = positions if frames is None else positions[frames]
    v = np.median(P[:, t["head"]] - P[:, feet].mean(axis=1), axis=0)
    axis = int(np.argmax(np.abs(v)))
    return axis, (1 if v[axis] > 0 else -1)


def heights(points, up):
    """Height of points (..., 3) along ``up = (axis, sign)``: ``sign * p[..., axis]``."""
    axis, sign = up
    return sign * points[..., axis]


def horizontal(v, up):
    """Vectors (..., 3) with their up component removed."""
    out = np.array(v, dtype=np.float64, copy=True)
    out[..., up[0]] = 0.0
    return out


def is_tpose_frame0(motion, positions=None, leg=None):
    """True when frame 0 is a reference pose, not part of the motion: all its rotation values
    are integers (cgspeed's reference pose) or its body pose (root-relative joint positions) is
    far from frame 1's (more than 0.25 leg and 10x the clip's median frame-to-frame change)."""
    ch = np.asarray(motion.channels)
    if ch.shape[0] < 3:
        return False
    sk = motion.skeleton
    cols = np.asarray(sk.rot_cols)
    cols = cols[cols >= 0]
    r0 = ch[0, cols]
    if cols.size and np.all(np.abs(r0 - np.round(r0)) < 1e-9) and np.any(r0 != ch[1, cols]):
        return True
    if positions is None:
        positions, _ = fk(motion)
    rel = positions - positions[:, :1]
    d = np.linalg.norm(rel[1:] - rel[:-1], axis=-1).max(axis=1)  # (F-1,)
    if leg is None:
        leg = np.ptp(rel[1:], axis=1).max()
    return bool(d[0] > 0.25 * leg and d[0] > 10 * np.median(d[1:]))


def leg_length(positions, hip, knee, ankle, skip_first=False):
    """Leg length (file units): median over frames of |hip-knee| + |knee-ankle|.

    positions (F, J, 3); hip/knee/ankle joint indices; skip_first drops frame 0 (a T-pose).
    """
    P = positions[1:] if skip_first and len(positions) > 1 else positions
    a = np.linalg.norm(P[:, hip] - P[:, knee], axis=-1)
    b = np.linalg.norm(P[:, knee] - P[:, ankle], axis=-1)
    return float(np.median(a + b))


def floor_height(foot_points, up, percentile=FLOOR_PERCENTILE):
    """Floor height: the ``percentile`` (2nd) of the lowest foot point per frame.

    foot_points (F, K, 3) (e.g. both ankles and toes); returns a height along ``up``.
    Compute it on the SOURCE clip and pass the same value when measuring an edit.
    """
    return float(np.percentile(heights(foot_points, up).min(axis=1), percentile))


# --------------------------------------------------------------------------------------------
# Contacts and foot measures
# --------------------------------------------------------------------------------------------


def horizontal_speed(point, frame_time, up):
    """Horizontal speed (F,) of a point path (F, 3), u/s, central differences (one-sided at the
    ends; 0 for a single frame)."""
    point = np.asarray(point, np.float64)
    if len(point) < 2:
        return np.zeros(len(point))
    v = np.gradient(point, frame_time, axis=0)
    return np.linalg.norm(horizontal(v, up), axis=-1)


def contacts(point, frame_time, leg, up, floor, height_tol=CONTACT_HEIGHT, speed_tol=CONTACT_SPEED):
    """Contact frames of one foot point: a boolean mask (F,).

    point (F, 3) world path (file units); frame_time s; leg length (units); up (axis, sign);
    floor height along up (units, from the source clip). A frame is a contact when the point is
    at most ``height_tol * leg`` above the floor and its horizontal speed is below
    ``speed_tol * leg`` per second.
    """
    h = heights(np.asarray(point), up) - floor
    s = horizontal_speed(point, frame_time, up)
    return (h <= height_tol * leg) & (s < speed_tol * leg)


def foot_measures(ankle, toe, frame_time, leg, up, floor, contact_mask=None):
    """Skate measures of one foot (ankle and toe paths, each (F, 3) in file units).

    Contacts are detected on these paths unless ``contact_mask`` (F,) is given (e.g. the source
    clip's contacts). Returns a dict:
      contact_frames: number of frames where ankle or toe is in contact;
      pivot_skate: mean over contact frames of min(ankle speed, toe speed), horizontal, u/s
        (0 for a foot pivoting about a fixed heel or toe); pivot_skate_leg: the same in leg/s;
      fast_slides: contact frames where BOTH ankle and toe move faster than 0.25 leg/s;
      below_floor: frames where ankle or toe is more than 0.5 % leg below the floor;
      below_floor_max: deepest penetration (units, >= 0).
    """
    sa = horizontal_speed(ankle, frame_time, up)
    st = horizontal_speed(toe, frame_time, up)
    if contact_mask is None:
        contact_mask = contacts(ankle, frame_time, leg, up, floor) | contacts(toe, frame_time, leg, up, floor)
    c = np.asarray(contact_mask, bool)
    slow = np.minimum(sa, st)
    skate = float(slow[c].mean()) if c.any() else 0.0
    fast = int(np.count_nonzero(c & (sa > FAST_SLIDE_SPEED * leg) & (st > FAST_SLIDE_SPEED * leg)))
    low = np.minimum(heights(np.asarray(ankle), up), heights(np.asarray(toe), up)) - floor
    below = int(np.count_nonzero(low < -BELOW_FLOOR * leg))
    return dict(contact_frames=int(c.sum()), pivot_skate=skate, pivot_skate_leg=skate / leg, fast_slides=fast,
                below_floor=below, below_floor_max=float(max(0.0, -low.min())) if len(low) else 0.0)


# --------------------------------------------------------------------------------------------
# Soles on a floor: the lowest point of each foot, its ankle and every joint below it
# --------------------------------------------------------------------------------------------

STANCE_GAP_S = 0.1  # seconds: contacts closer than this are one stance; stances shorter are left out


def foot_subtree(parents, ankle):
    """The ankle and every joint below it (toes, their End Sites), ankle first (``parents[i] < i``)."""
    out = [int(ankle)]
    for j in range(int(ankle) + 1, len(parents)):
        if parents[j] in out:
            out.append(j)
    return out


def ground_heights(points, up, floor, slope=(0.0, 0.0)):
    """Heights (...,) of points (..., 3) over the ground ``floor + slope[0] * a + slope[1] * b``,
    ``a`` and ``b`` the two horizontal coordinates in axis order (x and z for a Y-up clip)."""
    a, b = [i for i in range(3) if i != up[0]]
    return heights(points, up) - floor - slope[0] * points[..., a] - slope[1] * points[..., b]


def lowest_foot_points(positions, parents, ankle, up, floor=0.0, slope=(0.0, 0.0)):
    """(F,) height over the ground (``ground_heights``) of a foot's lowest joint, of its ankle
    and every joint below it (End Sites included), per frame of ``positions`` (F, J, 3)."""
    return ground_heights(positions[:, foot_subtree(parents, ankle)], up, floor, slope).min(axis=1)


def stance_spans(positions, parents, ankle, frame_time, leg, up):
    """(K, 2) half-open stances of one foot over ``positions`` (F, J, 3): frames where one of its
    joints (``foot_subtree``) lies within ``CONTACT_HEIGHT`` leg lengths of its own low height
    (2nd percentile over frames) and moves slower than ``CONTACT_SPEED`` leg lengths per second
    across the ground; stances closer than ``STANCE_GAP_S`` are merged, shorter ones dropped."""
    down = np.zeros(len(positions), bool)
    for j in foot_subtree(parents, ankle):
        down |= contacts(positions[:, j], frame_time, leg, up, float(np.percentile(heights(positions[:, j], up), 2)))
    edges = np.flatnonzero(np.diff(np.concatenate([[0], down.astype(np.int8), [0]]))).reshape(-1, 2)
    gap = max(1, int(round(STANCE_GAP_S / frame_time)))
    merged = []
    for a, b in edges:
        if merged and a - merged[-1][1] < gap:
            merged[-1][1] = int(b)
        else:
            merged.append([int(a), int(b)])
    return np.array([s for s in merged if s[1] - s[0] >= gap], np.int64).reshape(-1, 2)


def soles_on_floor(positions, stances, parents, ankle, leg, up, floor, slope=(0.0, 0.0)):
    """How one foot's sole sits on the ground ``floor`` (+ ``slope``, as ``ground_heights``) over
    its ``stances`` (K, 2) (``stance_spans``, usually of the source) in ``positions`` (F, J, 3):
    a dict of ``sink``, the deepest its lowest point goes under the ground in any stance frame,
    and ``hover``, the most any stance's lowest point (over the stance) stays above it, both in
    leg lengths (>= 0), with ``sink_frame`` and ``hover_stance`` where they are."""
    low = lowest_foot_points(positions, parents, ankle, up, floor, slope) / leg
    out = dict(sink=0.0, sink_frame=None, hover=0.0, hover_stance=None)
    for a, b in stances:
        i = a + int(np.argmin(low[a:b]))
        if -low[i] > out["sink"]:
            out.update(sink=float(-low[i]), sink_frame=i)
        if low[i] > out["hover"]:
            out.update(hover=float(low[i]), hover_stance=[int(a), int(b)])
    return out


# --------------------------------------------------------------------------------------------
# Edit locality and peaks
# --------------------------------------------------------------------------------------------


def changed_frames(source_channels, edited_channels, atol=0.0):
    """Indices (int array) of frames where any channel value differs by more than ``atol``
    (exact comparison by default). Both arrays (F, C) of the same shape."""
    a = np.asarray(source_channels, np.float64)
    b = np.asarray(edited_channels, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"channel arrays differ in shape: {a.shape} vs {b.shape}")
    return np.nonzero(np.any(np.abs(a - b) > atol, axis=1))[0]


def linear_acceleration(point, frame_time):
    """|second difference| / dt^2 of a path (F, 3): (F,) u/s^2, defined at frames 1..F-2
    (NaN at the ends)."""
    point = np.asarray(point, np.float64)
    a = np.full(len(point), np.nan)
    if len(point) >= 3:
        a[1:-1] = np.linalg.norm(point[2:] - 2 * point[1:-1] + point[:-2], axis=-1) / frame_time**2
    return a


def angular_speed(quats, frame_time):
    """Angular speed (F,) deg/s of a local rotation track (F, 4) scalar-last: the angle of
    q[f-1]^-1 q[f] over dt, stored at frame f (NaN at frame 0)."""
    out = np.full(len(quats), np.nan)
    if len(quats) >= 2:
        r = Rotation.from_quat(quats[:-1]).inv() * Rotation.from_quat(quats[1:])
        out[1:] = np.degrees(r.magnitude()) / frame_time
    return out


def angular_velocity(quats, frame_time):
    """(F, ..., 3) deg/s: the angular velocity of rotation tracks (F, ..., 4) scalar-last, in
    the frame they are given in (a local track: its parent's): the rotation vector of
    q[f] q[f-1]^-1 over dt, stored at frame f (NaN at frame 0)."""
    quats = np.asarray(quats, np.float64)
    out = np.full(quats.shape[:-1] + (3,), np.nan)
    if len(quats) >= 2:
        r = Rotation.from_quat(quats[1:].reshape(-1, 4)) * Rotation.from_quat(quats[:-1].reshape(-1, 4)).inv()
        out[1:] = np.degrees(r.as_rotvec()).reshape(out[1:].shape) / frame_time
    return out


def angular_acceleration(quats, frame_time):
    """(F, ...) deg/s^2: how fast the ``angular_velocity`` of rotation tracks (F, ..., 4) changes,
    |w[f+1] - w[f]| / dt, stored at frame f (NaN at frame 0 and the last): a speed that steps in
    one frame, or turns about another axis, shows here where a speed alone may not."""
    w = angular_velocity(quats, frame_time)
    out = np.full(w.shape[:-1], np.nan)
    out[1:-1] = np.linalg.norm(w[2:] - w[1:-1], axis=-1) / frame_time
    return out


def step_length(point):
    """Per-frame displacement |p[f] - p[f-1]| (F,) units, NaN at frame 0."""
    point = np.asarray(point, np.float64)
    out = np.full(len(point), np.nan)
    if len(point) >= 2:
        out[1:] = np.linalg.norm(point[1:] - point[:-1], axis=-1)
    return out


def peak_tracks(positions, local_quats, frame_time, table, parents):
    """Per-frame tracks whose peaks are compared: dict name -> (F,) array (NaN where undefined).

    ``<side>_wrist_acc`` u/s^2 (world), ``spine:<joint index>`` deg/s (local angular speed),
    ``hips_step`` units per frame.
    """
    tracks = {}
    for side in ("left", "right"):
        tracks[f"{side}_wrist_acc"] = linear_acceleration(positions[:, table[side]["wrist"]], frame_time)
    for j in spine_joints(parents, table):
        tracks[f"spine:{j}"] = angular_speed(local_quats[:, j], frame_time)
    tracks["hips_step"] = step_length(positions[:, table["hips"]])
    return tracks


def head_yaw_from_chest(motion, reference=None, points=None):
    """The head's turn from the chest, per frame: ``{"yaw", "pitch", "roll": (F,) degrees (yaw to
    the left positive, pitch up positive, roll the left ear up positive), "step": (F,) degrees
    the head turns relative to the chest from the frame before (NaN at 0)}``, and with
    ``points`` (F, 3) ``"target_yaw", "target_pitch"``: their direction from the head, in the
    same chest frame.

    The chest is the joint above both shoulders (the upper arm joints); its frame (left, up,
    forward) and the head's straight-ahead are their means over ``reference`` (default
    ``motion``; give the source when measuring an edit): left from the right to the left
    shoulder, up from the chest to the head, the face the chest's forward carried into the head,
    the head's left (for its roll) the chest's left carried into it, square to the face. The roll
    is the head's left against the left square to the face and the chest's up.
    """
    sk = motion.skeleton
    parents = np.asarray(sk.parents)
    t = humanoid_table(sk.names)
    shoulders = [int(parents[parents[t[s]["wrist"]]]) for s in ("left", "right")]
    above = [ancestors(parents, j) for j in shoulders]
    chest = next(j for j in above[0] if j in above[1])
    head = t["head"]

    def frames(m):
        pos, _, world = fk_full(m)
        return pos, Rotation.from_quat(world[:, chest]), Rotation.from_quat(world[:, head])

    pos, rc, rh = frames(motion)
    ref_pos, ref_c, ref_h = (pos, rc, rh) if reference is None else frames(reference)
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    left = unit(ref_c.inv().apply(unit(ref_pos[:, shoulders[0]] - ref_pos[:, shoulders[1]])).mean(0))
    up = ref_c.inv().apply(unit(ref_pos[:, head] - ref_pos[:, chest])).mean(0)
    up = unit(up - up.dot(left) * left)
    forward = np.cross(left, up)
    face = unit(ref_h.inv().apply(ref_c.apply(forward)).mean(0))
    ear = ref_h.inv().apply(ref_c.apply(left)).mean(0)
    ear = unit(ear - ear.dot(face) * face)
    axes = [rc.apply(a) for a in (left, up, forward)]  # (F, 3) each, world
    f, e = rh.apply(face), rh.apply(ear)
    level = unit(np.cross(axes[1], f))  # the left square to the face and the chest's up
    out = {"yaw": np.degrees(np.arctan2(np.sum(f * axes[0], -1), np.sum(f * axes[2], -1))),
           "pitch": np.degrees(np.arcsin(np.clip(np.sum(f * axes[1], -1), -1.0, 1.0))),
           "roll": np.degrees(np.arctan2(np.sum(e * np.cross(f, level), -1), np.sum(e * level, -1)))}
    rel = rc.inv() * rh
    out["step"] = np.concatenate([[np.nan], np.degrees((rel[:-1].inv() * rel[1:]).magnitude())])
    if points is not None:
        d = unit(np.asarray(points, np.float64) - pos[:, head])
        out["target_yaw"] = np.degrees(np.arctan2(np.sum(d * axes[0], -1), np.sum(d * axes[2], -1)))
        out["target_pitch"] = np.degrees(np.arcsin(np.clip(np.sum(d * axes[1], -1), -1.0, 1.0)))
    return out


def window_frames(window, n_frames, pad=1):
    """Frames whose track values touch the half-open window ``(A, B)``: A-pad .. B-1+pad, clipped
    (pad=1 takes in the transitions into and out of the window)."""
    a, b = window
    return np.arange(max(0, a - pad), min(n_frames, b + pad))


def peak(track, frames=None):
    """Max of a track over ``frames`` (default all), ignoring NaN; NaN when nothing is defined."""
    t = track if frames is None else track[np.asarray(frames, int)]
    t = t[np.isfinite(t)]
    return float(t.max()) if t.size else float("nan")


def peak_frame(track, frames=None):
    """Frame index where ``peak`` is reached (None when nothing is defined)."""
    idx = np.arange(len(track)) if frames is None else np.asarray(frames, int)
    t = track[idx]
    ok = np.isfinite(t)
    return int(idx[ok][np.argmax(t[ok])]) if ok.any() else None


def robust_peak(track, skip_first=False, q=ROBUST_PERCENTILE):
    """The ``q`` (99.5th) percentile of a track, ignoring NaN; ``skip_first`` drops the values
    that involve frame 0 (frames 0-1 of a step/speed track, 0-2 of an acceleration track)."""
    t = np.array(track, dtype=np.float64)
    if skip_first:
        t[:2] = np.nan
    t = t[np.isfinite(t)]
    return float(np.percentile(t, q)) if t.size else float("nan")


def _robust_tracks(tracks, tpose):
    out = {}
    for k, t in tracks.items():
        if tpose and k.endswith("_acc"):
            t = t.copy()
            t[:3] = np.nan  # acceleration at frames 1, 2 uses frame 0
        out[k] = robust_peak(t, skip_first=tpose)
    return out


# --------------------------------------------------------------------------------------------
# Natural motion (issue 24): hinges, joint speeds, the head, soles, boxes, the body itself
# --------------------------------------------------------------------------------------------

DEAD_ZONE = 5.0  # deg: a hinge bent backwards by less reads as straight (capture noise, a knee's few degrees)
HYPEREXTENSION = 5.0  # deg a hinge may extend past the source's most extended frame
SPEED_RATIO = 2.5  # a joint may turn this many times faster than its own peak in the source ...
SPEED_FLOOR = 360.0  # ... or this fast (deg/s), whichever is more
MIN_JERK_PEAK = 1.875  # a minimum-jerk move through angle A in time T peaks at 1.875 A / T
ALLOWANCE = 1.25  # headroom on that peak for a reachable target
HEAD_YAW = 90.0  # deg of head twist about the chest's spine axis
HEAD_TURN = 20.0  # deg the head may turn relative to the chest in one frame
SOLE_TOLERANCE = 0.02  # of the leg: how far a sole may be off the floor asked for in contact
BOX_DEPTH = 0.01  # of the leg: how deep a shin or foot may go into a box
SHIN_SHARE = 0.5  # the shins may come this close, as a share of the source's closest
TORSO_RADIUS = 0.5  # the torso capsule's radius, as a share of the hip width
DIP_RISE = 5.0  # deg a knee's flexion must rise on each side of a minimum for a sharp dip ...
DIP_SECONDS = 0.05  # ... within this long
STAND_PERCENTILE = 5.0  # of the ankle's height over the floor: its height when the foot is down
TRAVEL_S = 1.0 / 30.0  # seconds: the steps the root's travel is measured over (a viewer's frame; finer is capture noise)
TRAVEL_RATIO = 1.5  # the root may travel this many times its own robust peak speed (acceleration) in the source ...
TRAVEL_SPEED_FLOOR = 0.5  # ... or the source's own peak, or this fast (legs/s) ...
TRAVEL_ACCELERATION_FLOOR = 3.0  # ... and accelerate this much (legs/s^2): a standing body's brisk weight shift


def descendants(parents, j):
    """Joints below ``j`` (``j`` itself excluded), in index order; int array."""
    below = np.zeros(len(parents), bool)
    for i in range(j + 1, len(parents)):
        p = parents[i]
        below[i] = p == j or (p > j and below[p])
    return np.flatnonzero(below)


def rest_positions(offsets, parents):
    """(J, 3) joint positions of the skeleton's rest pose (every rotation zero, OFFSETs chained)."""
    offsets = np.asarray(offsets, np.float64)
    rest = np.zeros_like(offsets)
    for j, p in enumerate(parents):
        rest[j] = offsets[j] + (rest[p] if p >= 0 else 0.0)
    return rest


def _conj(q):
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def turn_angle(qa, qb):
    """(...,) deg: the angle of the rotation ``qa^-1 qb`` between (..., 4) scalar-last quaternions."""
    r = _qmul(_conj(qa), qb)
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(r[..., :3], axis=-1), np.abs(r[..., 3])))


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def hinges(parents, table):
    """The knees and elbows: name -> ``(upper, mid, lower)`` joint indices (hip, knee, ankle;
    shoulder, elbow, wrist -- the elbow is the wrist's parent, the shoulder the elbow's)."""
    out = {}
    for s in ("left", "right"):
        t = table[s]
        elbow = int(parents[t["wrist"]])
        out[f"{s}_knee"] = (t["hip"], t["knee"], t["ankle"])
        out[f"{s}_elbow"] = (int(parents[elbow]), elbow, t["wrist"])
    return out


def bend_vectors(positions, world_quats, parents, hinge):
    """``(upper, lower)``: a hinge's two bones (F, 3) each, upper->mid and mid->lower, in the frame
    of the joint that turns the upper bone (``parents[mid]``), where its bend axis stays put."""
    a, m, b = hinge
    inv = _conj(world_quats[:, parents[m]])
    return _qrot(inv, positions[:, m] - positions[:, a]), _qrot(inv, positions[:, b] - positions[:, m])


def bend_axis(upper, lower):
    """(3,) unit: a hinge's mean bend axis, the normalised sum over frames of upper^ x lower^ (so
    frames near straight, whose axis is noise, weigh little). Zero for a hinge that never bends."""
    n = np.cross(_unit(upper), _unit(lower)).sum(axis=0)
    size = np.linalg.norm(n)
    return n / size if size > 1e-9 else n


def flexion(upper, lower, axis):
    """(F,) deg: a hinge's signed flexion in the plane normal to ``axis`` (3,) (the source's mean
    bend axis): 0 straight, > 0 bent the source's way, < 0 bent backwards. A bend out of that
    plane counts by its part in the plane."""
    u, v = _unit(upper), _unit(lower)
    return np.degrees(np.arctan2(np.cross(u, v) @ axis, np.einsum("fi,fi->f", u, v)))


def joint_speeds(local_quats, frame_time):
    """(F, J) deg/s: each joint's local angular speed, the turn from frame f-1 to f over dt (NaN
    at frame 0)."""
    out = np.full(local_quats.shape[:2], np.nan)
    out[1:] = turn_angle(local_quats[:-1], local_quats[1:]) / frame_time
    return out


def speed_limits(source_peak, held=None, ease_s=None):
    """(J,) deg/s each joint's speed bar from its source peak (J,) deg/s: the larger of
    ``SPEED_RATIO`` x the peak and ``SPEED_FLOOR``; where a target is reachable in the time the
    script gives, also the peak plus ``ALLOWANCE`` x a minimum-jerk move's peak to the held pose,
    1.875 x ``held`` (J,) deg (the joint's largest turn from the source over the held frames) /
    ``ease_s`` (the ease time, s)."""
    limit = np.maximum(SPEED_RATIO * source_peak, SPEED_FLOOR)
    if held is not None:
        limit = np.maximum(limit, source_peak + ALLOWANCE * MIN_JERK_PEAK * held / ease_s)
    return limit


def chest_joint(parents, table):
    """The joint the neck hangs from: the neck's parent (the head's where there is no neck)."""
    return int(parents[table["neck"] if table["neck"] is not None else table["head"]])


def spine_axis(offsets, parents, chest, head):
    """(3,) unit: the chest's up axis in its own frame, from the chest to the head in the rest
    pose (the OFFSETs on the path between them summed)."""
    v = np.zeros(3)
    j = head
    while j != chest and j >= 0:
        v += np.asarray(offsets[j], np.float64)
        j = parents[j]
    return _unit(v)


def head_in_chest(world_quats, chest, head):
    """(F, 4) the head's rotation in the chest's frame (identity in the rest pose)."""
    return _qmul(_conj(world_quats[:, chest]), world_quats[:, head])


def head_yaw(relative, axis):
    """(F,) deg in (-180, 180]: the twist about ``axis`` (3,) (the chest's spine axis) of the
    head's rotation in the chest's frame ``relative`` (F, 4) (swing-twist decomposition)."""
    twist = np.degrees(2.0 * np.arctan2(relative[:, :3] @ axis, relative[:, 3]))
    return 180.0 - (180.0 - twist) % 360.0


def head_turn(relative):
    """(F,) deg: how far the head turns in the chest's frame from frame f-1 to f, about any axis
    (NaN at frame 0)."""
    out = np.full(len(relative), np.nan)
    out[1:] = turn_angle(relative[:-1], relative[1:])
    return out


def foot_joints(parents, table, side):
    """A foot's joints: its ankle and every joint below it (toes, End Sites)."""
    ankle = table[side]["ankle"]
    return [ankle, *map(int, descendants(parents, ankle))]


def needs_sole(rest, joints, up, leg):
    """Whether a foot has no joint below its ankle in the rest pose (``rest`` (J, 3), its joints
    ankle first): its sole is then estimated under the ankle (``sole_offset``)."""
    h = heights(rest[joints], up)
    return bool(h[1:].size == 0 or h[0] - h[1:].min() < 0.01 * leg)


def sole_offset(ankle_heights, floor, up):
    """(3,) the estimated sole under an ankle, as an offset in the ankle's own frame: straight
    down in the rest pose (where the ankle's frame is the world's), as far as the ankle stands
    over the floor while the foot is down (the ``STAND_PERCENTILE`` of its heights (F,) over
    ``floor``). Fixed to the foot, it is the heel when the foot is flat and goes down with it at
    heel strike."""
    v = np.zeros(3)
    v[up[0]] = -up[1] * max(float(np.percentile(ankle_heights - floor, STAND_PERCENTILE)), 0.0)
    return v


def stance_contacts(cloud, frame_time, leg, up, frames):
    """(F,) bool: the frames where a foot stands, as a viewer sees it, of ``cloud`` (F, K, 3) its
    points (``Clip.foot_cloud``): one of them still (horizontal speed under ``CONTACT_SPEED`` leg
    lengths per second) and low for that foot's own stance, at most ``CONTACT_HEIGHT`` leg lengths
    over the level it rests at (``stance_level``). Not the clip's lowest frames: a kneel's toe
    under every flat step sets no floor for the steps (it counts where it is as low and still).
    frames: (F,) bool, the frames judged (the level and the contacts are of these only)."""
    h = heights(cloud, up)  # (F, K)
    still = point_speeds(cloud, frame_time, up) < CONTACT_SPEED * leg
    level = stance_level(h.min(1), still.any(1) & frames)
    return (still & (h <= level + CONTACT_HEIGHT * leg)).any(1) & frames


def stance_skate(cloud, frame_time, up, frames):
    """A foot's pivot skate over its contacts ``frames`` (F,) bool (``stance_contacts``): the mean
    over them of the horizontal speed of its stillest point of ``cloud`` (F, K, 3) (u/s; 0 for a
    foot rolling about any fixed point of it, heel, toe joint or toe tip; 0 without contacts)."""
    speed = point_speeds(cloud, frame_time, up).min(1)
    return float(speed[frames].mean()) if frames.any() else 0.0


def point_speeds(cloud, frame_time, up):
    """(F, K) the horizontal speeds (u/s, ``horizontal_speed``) of the points ``cloud`` (F, K, 3)."""
    return np.stack([horizontal_speed(cloud[:, k], frame_time, up) for k in range(cloud.shape[1])], 1)


def stance_level(lowest, still):
    """The level a foot rests at: the median of its lowest point's heights ``lowest`` (F,) over
    the frames ``still`` (F,) bool where one of its points is still (every frame where none is)."""
    return float(np.median(lowest[still] if still.any() else lowest))


def contact_spans(mask):
    """``[(A, B), ...]``: the half-open runs of True in a boolean mask (F,)."""
    d = np.diff(np.concatenate([[0], np.asarray(mask, np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def box_depth(a, b, lo, hi):
    """(...,) how deep segments ``a`` -> ``b`` (..., 3) go into the box ``[lo, hi]``: the largest
    distance from a point of the segment to the box's nearest face, 0 where it stays outside.
    Exact: along a segment the depth is the least of six linear face distances, so its maximum is
    at an end or where two of them cross."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    d = b - a
    c = np.concatenate([a - lo, hi - a], axis=-1)  # (..., 6) face distances at t = 0 ...
    s = np.concatenate([d, -d], axis=-1)  # ... and their rates along t
    i, j = np.triu_indices(6, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (c[..., j] - c[..., i]) / (s[..., i] - s[..., j])
    t = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)
    t = np.concatenate([np.zeros(t.shape[:-1] + (1,)), np.ones(t.shape[:-1] + (1,)), t], axis=-1)  # (..., 17)
    depth = (c[..., None, :] + s[..., None, :] * t[..., :, None]).min(-1).max(-1)
    return np.maximum(depth, 0.0)


def segment_distance(p1, q1, p2, q2):
    """(...,) the closest distance between segments ``p1 -> q1`` and ``p2 -> q2`` (..., 3) each
    (Ericson, Real-Time Collision Detection 5.1.9; degenerate segments are points)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = np.einsum("...i,...i", d1, d1), np.einsum("...i,...i", d2, d2)
    b, c, f = np.einsum("...i,...i", d1, d2), np.einsum("...i,...i", d1, r), np.einsum("...i,...i", d2, r)
    eps = 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = a * e - b * b
        s = np.where(denom > eps * np.maximum(a * e, eps), np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > eps, (b * s + f) / e, 0.0)
        s = np.where(t < 0.0, np.where(a > eps, np.clip(-c / a, 0.0, 1.0), 0.0), s)
        s = np.where(t > 1.0, np.where(a > eps, np.clip((b - c) / a, 0.0, 1.0), 0.0), s)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p1 + d1 * s[..., None] - p2 - d2 * t[..., None], axis=-1)


def point_segment_distance(points, a, b):
    """(F, K) the distance of points (F, K, 3) to the segment ``a -> b`` (F, 3)."""
    d = (b - a)[:, None]
    t = np.einsum("fki,fki->fk", points - a[:, None], d) / np.maximum(np.einsum("fki,fki->fk", d, d), 1e-12)
    return np.linalg.norm(points - a[:, None] - np.clip(t, 0.0, 1.0)[..., None] * d, axis=-1)


def travel(path, frame_time, seconds=TRAVEL_S):
    """``(speed, acceleration)`` (F,) u/s and u/s^2 of a point's ``path`` (F, 3), over steps of
    k = round(``seconds`` / frame_time) frames (at least 1): |p[f] - p[f-k]| / (k dt) stored at f,
    |p[f+k] - 2 p[f] + p[f-k]| / (k dt)^2 at f; NaN where a step leaves the clip."""
    p = np.asarray(path, np.float64)
    k = max(1, int(round(seconds / frame_time)))
    h = k * frame_time
    speed, accel = np.full(len(p), np.nan), np.full(len(p), np.nan)
    if len(p) > k:
        speed[k:] = np.linalg.norm(p[k:] - p[:-k], axis=-1) / h
    if len(p) > 2 * k:
        accel[k:-k] = np.linalg.norm(p[2 * k:] - 2.0 * p[k:-k] + p[:-2 * k], axis=-1) / h**2
    return speed, accel


def sharp_dips(angle, frame_time):
    """Frames (int array) where a knee's flexion (F,) deg (NaN where not judged) has a sharp dip:
    its lowest value within ``DIP_SECONDS`` either side (strictly lower than the frames before)
    and at least ``DIP_RISE`` deg under the highest on each side within that time."""
    w = max(1, int(round(DIP_SECONDS / frame_time)))
    x = np.concatenate([np.full(w, np.nan), np.asarray(angle, np.float64), np.full(w, np.nan)])
    win = np.lib.stride_tricks.sliding_window_view(x, 2 * w + 1)  # (F, 2w+1), frame f at column w
    mid = win[:, w]
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN side is no dip
        before, after = np.nanmin(win[:, :w], axis=1), np.nanmin(win[:, w + 1:], axis=1)
        rise = np.minimum(np.nanmax(win[:, :w], axis=1), np.nanmax(win[:, w + 1:], axis=1)) - mid
    return np.flatnonzero((mid < before) & (mid <= after) & (rise >= DIP_RISE))


# --------------------------------------------------------------------------------------------
# Whole-clip analysis and comparison
# --------------------------------------------------------------------------------------------


class Clip:
    """A loaded clip and its measurement frame: positions, local quats, table, up, leg, floor.

    ``Clip(motion, ref=None)``: with ``ref`` (the source's ``Clip``) the up axis, leg length and
    floor are taken from the reference so that source and edit share them; so are the natural-
    motion measures' references (hinge bend axes, estimated soles, sole floor, torso radius).
    """

    def __init__(self, motion, ref=None, name=None):
        self.motion = motion
        self.name = name
        sk = motion.skeleton
        self.names = tuple(sk.names)
        self.parents = np.asarray(sk.parents)
        self.frame_time = float(motion.frame_time)
        self.positions, self.local_quats, self.world_quats = fk_full(motion)
        self.ref = ref
        self.table = ref.table if ref is not None else humanoid_table(self.names)
        t = self.table
        if ref is None:
            rough_leg = leg_length(self.positions, t["left"]["hip"], t["left"]["knee"], t["left"]["ankle"])
            self.tpose = is_tpose_frame0(motion, self.positions, rough_leg)
            frames = slice(1, None) if self.tpose else slice(None)
            self.up = up_axis(self.positions[frames], self.names, t)
            legs = [leg_length(self.positions, t[s]["hip"], t[s]["knee"], t[s]["ankle"], skip_first=self.tpose)
                    for s in ("left", "right")]
            self.leg = float(np.mean(legs))
            self.floor = floor_height(self.foot_points()[frames], self.up)
        else:
            self.tpose, self.up, self.leg, self.floor = ref.tpose, ref.up, ref.leg, ref.floor

    def foot_points(self):
        """(F, 4, 3): left ankle, left toe, right ankle, right toe."""
        t = self.table
        return self.positions[:, [t["left"]["ankle"], t["left"]["toe"], t["right"]["ankle"], t["right"]["toe"]]]

    @property
    def first(self):
        """First frame of the motion proper: 1 when frame 0 is a T-pose, else 0."""
        return 1 if self.tpose else 0

    def _foot_paths(self, side):
        P = self.positions[self.first:]
        return P[:, self.table[side]["ankle"]], P[:, self.table[side]["toe"]]

    def contact_masks(self):
        """Per side (ankle or toe in contact) mask over frames ``first..F-1`` on this clip's own
        paths (a T-pose frame 0 is left out)."""
        out = {}
        for s in ("left", "right"):
            a, tt = self._foot_paths(s)
            out[s] = (contacts(a, self.frame_time, self.leg, self.up, self.floor)
                      | contacts(tt, self.frame_time, self.leg, self.up, self.floor))
        return out

    def feet(self, masks=None):
        """Per side ``foot_measures`` over frames ``first..F-1``; ``masks`` (per side, from
        ``contact_masks`` of a clip with the same ``first``) overrides contact detection."""
        out = {}
        for s in ("left", "right"):
            a, tt = self._foot_paths(s)
            out[s] = foot_measures(a, tt, self.frame_time, self.leg, self.up, self.floor,
                                   None if masks is None else masks[s])
        return out

    # Natural motion (issue 24). Per-frame arrays span all F frames; ``judged`` drops a T-pose.

    @property
    def judged(self):
        """(F,) bool: the frames the natural-motion bars judge (all but a T-pose frame 0)."""
        mask = np.ones(len(self.positions), bool)
        mask[: self.first] = False
        return mask

    @cached_property
    def feet_joints(self):
        """Per side the foot's joints: ankle first, then every joint below it."""
        return {s: foot_joints(self.parents, self.table, s) for s in ("left", "right")}

    @cached_property
    def soles(self):
        """Per side the estimated sole's offset (3,) in the ankle's frame, or None where the foot
        has a joint below its ankle in the rest pose (see ``needs_sole``, ``sole_offset``)."""
        if self.ref is not None:
            return self.ref.soles
        rest = rest_positions(self.motion.skeleton.offsets, self.parents)
        joints = self.feet_joints
        floor = np.percentile(np.concatenate([heights(self.positions[self.first:, j], self.up).min(1)
                                              for j in joints.values()]), FLOOR_PERCENTILE)
        return {s: sole_offset(heights(self.positions[self.first:, j[0]], self.up), floor, self.up)
                if needs_sole(rest, j, self.up, self.leg) else None for s, j in joints.items()}

    def foot_cloud(self, side):
        """(F, K, 3) the points of a foot: its joints, then its estimated sole if it has one."""
        j = self.feet_joints[side]
        points = self.positions[:, j]
        if self.soles[side] is None:
            return points
        sole = self.positions[:, j[0]] + _qrot(self.world_quats[:, j[0]], self.soles[side])
        return np.concatenate([points, sole[:, None]], axis=1)

    def lowest(self, side):
        """(F,) height of a foot's lowest point (joints, End Sites, estimated sole)."""
        return heights(self.foot_cloud(side), self.up).min(axis=1)

    @cached_property
    def sole_floor(self):
        """The floor at the soles (units along up): the 2nd percentile over the judged frames of
        the lower foot's lowest point; the reference's for an edit."""
        if self.ref is not None:
            return self.ref.sole_floor
        low = np.minimum(self.lowest("left"), self.lowest("right"))[self.judged]
        return float(np.percentile(low, FLOOR_PERCENTILE))

    def sole_contacts(self, side, floor):
        """(F,) bool: frames where any point of a foot is in contact (``contacts``) with ``floor``."""
        cloud = self.foot_cloud(side)
        mask = np.zeros(len(cloud), bool)
        for k in range(cloud.shape[1]):
            mask |= contacts(cloud[:, k], self.frame_time, self.leg, self.up, floor)
        return mask & self.judged

    def stance_contacts(self, side):
        """(F,) bool: the judged frames where a foot stands on this clip's own paths (``stance_contacts``)."""
        return stance_contacts(self.foot_cloud(side), self.frame_time, self.leg, self.up, self.judged)

    def stance_skate(self, side, frames=None):
        """A foot's pivot skate (``stance_skate``), leg lengths per second, over ``frames`` (F,)
        bool (default: its own ``stance_contacts``)."""
        frames = self.stance_contacts(side) if frames is None else frames
        return stance_skate(self.foot_cloud(side), self.frame_time, self.up, frames) / self.leg

    def contact_level(self, side, frames=None):
        """The height a foot's lowest point rests at over ``frames`` (F,) bool (default: its own
        ``stance_contacts``): their median (the source's contact frames for a retarget)."""
        return float(np.median(self.lowest(side)[self.stance_contacts(side) if frames is None else frames]))

    @cached_property
    def bend_axes(self):
        """Per hinge (``hinges``) the source's mean bend axis (3,), in its upper bone's frame."""
        if self.ref is not None:
            return self.ref.bend_axes
        return {k: bend_axis(*(v[self.judged] for v in bend_vectors(self.positions, self.world_quats, self.parents, h)))
                for k, h in hinges(self.parents, self.table).items()}

    @cached_property
    def flexions(self):
        """Per hinge the signed flexion (F,) deg about the source's bend axis (``flexion``)."""
        return {k: flexion(*bend_vectors(self.positions, self.world_quats, self.parents, h), self.bend_axes[k])
                for k, h in hinges(self.parents, self.table).items()}

    @cached_property
    def rotating(self):
        """Joints with rotation channels (int array)."""
        return np.flatnonzero((np.asarray(self.motion.skeleton.rot_cols) >= 0).any(axis=1))

    @cached_property
    def speeds(self):
        """(F, K) deg/s local angular speed of the ``rotating`` joints; NaN where it involves an
        unjudged frame."""
        s = joint_speeds(self.local_quats[:, self.rotating], self.frame_time)
        s[: self.first + 1] = np.nan
        return s

    @cached_property
    def head_relative(self):
        """(F, 4) the head's rotation in the chest's frame."""
        return head_in_chest(self.world_quats, chest_joint(self.parents, self.table), self.table["head"])

    @cached_property
    def yaw(self):
        """(F,) deg the head's twist about the chest's spine axis (0 in the rest pose)."""
        chest = chest_joint(self.parents, self.table)
        return head_yaw(self.head_relative, spine_axis(self.motion.skeleton.offsets, self.parents, chest, self.table["head"]))

    def leg_segments(self, side):
        """``(a, b)`` (F, K, 3): a leg's shin (knee -> ankle) and every bone of its foot (to the
        toes, End Sites and the estimated sole)."""
        j = self.feet_joints[side]
        a = [self.table[side]["knee"], *(int(self.parents[i]) for i in j[1:])]
        cloud = self.foot_cloud(side)
        return (np.concatenate([self.positions[:, a], cloud[:, :1].repeat(cloud.shape[1] - len(j), 1)], axis=1),
                np.concatenate([cloud[:, :1], cloud[:, 1:]], axis=1))

    @cached_property
    def root_travel(self):
        """``(speed, acceleration)`` (F,) u/s, u/s^2 of the hips joint (``travel``); NaN where a
        step involves an unjudged frame (a T-pose frame 0)."""
        speed, accel = travel(self.positions[:, self.table["hips"]], self.frame_time)
        k = max(1, int(round(TRAVEL_S / self.frame_time)))
        speed[: self.first + k], accel[: self.first + k] = np.nan, np.nan
        return speed, accel

    @cached_property
    def shin_distance(self):
        """(F,) units: the closest distance between the two shins (knee -> ankle segments)."""
        left, right = self.table["left"], self.table["right"]
        P = self.positions
        return segment_distance(P[:, left["knee"]], P[:, left["ankle"]], P[:, right["knee"]], P[:, right["ankle"]])

    @cached_property
    def torso_radius(self):
        """Units: the torso capsule's radius, ``TORSO_RADIUS`` x the hip width (the median distance
        between the hip joints); the reference's for an edit."""
        if self.ref is not None:
            return self.ref.torso_radius
        hips = self.positions[self.judged][:, [self.table["left"]["hip"], self.table["right"]["hip"]]]
        width = np.linalg.norm(hips[:, 0] - hips[:, 1], axis=-1)
        return TORSO_RADIUS * float(np.median(width))

    @cached_property
    def hand_depth(self):
        """(F,) units: how deep the deeper hand goes into the torso capsule (0 outside). The
        capsule (radius ``torso_radius``) runs from the hips joint up towards the midpoint of the
        two shoulder joints (the elbows' parents), its rounded top reaching the shoulder line and
        no higher (the neck and the space in front of the chin are not torso); a hand is its wrist
        and every joint below it (fingers, End Sites)."""
        P = self.positions
        shoulders = [int(self.parents[self.parents[self.table[s]["wrist"]]]) for s in ("left", "right")]
        hips = P[:, self.table["hips"]]
        top = P[:, shoulders].mean(axis=1)
        top = top - self.torso_radius * _unit(top - hips)
        hands = [j for s in ("left", "right") for j in (self.table[s]["wrist"], *descendants(self.parents, self.table[s]["wrist"]))]
        d = point_segment_distance(P[:, hands], hips, top)
        return np.maximum(self.torso_radius - d, 0.0).max(axis=1)

    def tracks(self):
        return peak_tracks(self.positions, self.local_quats, self.frame_time, self.table, self.parents)

    def track_label(self, key):
        if key.startswith("spine:"):
            return "spine " + self.names[int(key.split(":")[1])] + " deg/s"
        return {"left_wrist_acc": "left wrist acc u/s^2", "right_wrist_acc": "right wrist acc u/s^2",
                "hips_step": "hips step u/frame"}.get(key, key)


def compare(source_motion, edited_motion, window=None, source_name=None, edited_name=None):
    """All measures for a source and its edit, as a JSON-ready dict.

    window: optional half-open (A, B) edit window for the locality and peak measures; without it
    the changed frames themselves are reported and peaks are taken over the changed span.
    """
    src = Clip(source_motion, name=source_name)
    edt = Clip(edited_motion, ref=src, name=edited_name)
    F = source_motion.channels.shape[0]
    out = dict(source=source_name, edited=edited_name, frames=F, frame_time=src.frame_time,
               up=dict(axis="XYZ"[src.up[0]], sign=src.up[1]), leg=src.leg, floor=src.floor,
               tpose_frame0=bool(src.tpose),
               joints={k: (src.names[v] if isinstance(v, int) else None) for k, v in src.table.items()
                       if k not in ("left", "right")})
    for s in ("left", "right"):
        out["joints"][s] = {r: src.names[j] for r, j in src.table[s].items()}
    out["joints"]["spine"] = [src.names[j] for j in spine_joints(src.parents, src.table)]

    src_masks = src.contact_masks()
    out["feet"] = dict(source=src.feet(), edited=edt.feet(), edited_on_source_contacts=edt.feet(src_masks))

    if edited_motion.channels.shape != source_motion.channels.shape:
        out["changed"] = dict(error=f"shape {edited_motion.channels.shape} vs {source_motion.channels.shape}")
        return out
    changed = changed_frames(source_motion.channels, edited_motion.channels)
    ch = dict(count=int(changed.size), first=int(changed[0]) if changed.size else None,
              last=int(changed[-1]) if changed.size else None)
    if window is not None:
        a, b = window
        outside = changed[(changed < a) | (changed >= b)]
        ch.update(window=[a, b], outside=int(outside.size), outside_frames=_ranges(outside))
    out["changed"] = ch

    if window is None and changed.size:
        window = (int(changed[0]), int(changed[-1]) + 1)
    if window is not None:
        frames = window_frames(window, F)
        st, et = src.tracks(), edt.tracks()
        robust = _robust_tracks(st, src.tpose)
        if src.tpose:  # values that involve the T-pose frame 0 are not motion
            for tr in (st, et):
                for k, t in tr.items():
                    t[: 3 if k.endswith("_acc") else 2] = np.nan
        peaks = {}
        for k in st:
            pe, ps, r = peak(et[k], frames), peak(st[k], frames), robust[k]
            peaks[k] = dict(label=src.track_label(k), edited_window_peak=pe, edited_peak_frame=peak_frame(et[k], frames),
                            source_window_peak=ps,
                            source_robust_peak=r, ratio=(pe / r) if r and np.isfinite(r) and r > 0 else None,
                            ratio_to_source_window=(pe / ps) if ps and np.isfinite(ps) and ps > 0 else None)
        out["peaks"] = dict(window=list(window), frames=[int(frames[0]), int(frames[-1]) + 1], tracks=peaks)
    return out


BARS = ("backwards", "hyperextension", "speed", "travel", "head_yaw", "head_turn", "soles", "boxes", "shins", "hands",
        "knee_dips")


def _bar(ok, value, limit, frames=(), text=""):
    return dict(ok=bool(ok), value=float(value), limit=float(limit), frames=_ranges(np.flatnonzero(frames) if
                np.asarray(frames).dtype == bool else frames), text=text)


def _hinge_bars(src, edt):
    """Bent backwards where the source is not (frames, all hinges), and hyperextension: how much
    further past straight the edit's most extended frame goes than the source's (deg, the worst
    hinge; a hinge straightened from a bend to 0 is not hyperextended)."""
    judged, back, hyper = src.judged, [], []
    for k, fs in src.flexions.items():
        fe = edt.flexions[k]
        bad = judged & (fe < -DEAD_ZONE) & (fs >= -DEAD_ZONE)
        back.append((int(bad.sum()), k, bad, float(fe[bad].min()) if bad.any() else 0.0))
        worst_s, worst_e = max(0.0, -float(fs[judged].min())), max(0.0, -float(fe[judged].min()))
        hyper.append((worst_e - worst_s, k, -worst_e, -worst_s, judged & (fe < -worst_s - HYPEREXTENSION)))
    n, k, bad, worst = max(back, key=lambda b: b[0])
    total = sum(b[0] for b in back)
    text = f"{k} {n}f (to {worst:.0f} deg)" + (f", {total - n}f more" if total > n else "")
    excess, hk, fe, fs, over = max(hyper, key=lambda h: h[0])
    return (_bar(total == 0, total, 0, np.logical_or.reduce([b[2] for b in back]), text),
            _bar(excess <= HYPEREXTENSION, max(excess, 0.0), HYPEREXTENSION, over, f"{hk} {fe:.0f} vs source {fs:.0f} deg"))


def _held_turn(src, edt, hold):
    """(K,) deg: each rotating joint's largest turn from the source over the held frames."""
    a, b = hold
    q = np.s_[a:b, src.rotating]
    return turn_angle(src.local_quats[q], edt.local_quats[q]).max(axis=0) if b > a else np.zeros(len(src.rotating))


def _speed_bar(src, edt, reach):
    """Every joint's peak local angular speed against ``speed_limits``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a joint with no judged speed
        src_peak = np.nan_to_num(np.nanmax(src.speeds, axis=0))
    held = None if reach is None else _held_turn(src, edt, reach["hold"])
    limit = speed_limits(src_peak, held, None if reach is None else reach["ease_s"])
    speeds = np.nan_to_num(edt.speeds)
    over = speeds > limit
    ratio = speeds.max(axis=0) / limit
    worst = int(np.argmax(ratio))
    j, at = int(src.rotating[worst]), int(np.argmax(speeds[:, worst]))
    failing = int((ratio > 1.0).sum())
    text = f"{src.names[j]} {speeds[at, worst]:.0f}>{limit[worst]:.0f} @{at}" + (f", {failing - 1} joints more" if failing > 1 else "")
    return _bar(failing == 0, ratio[worst], 1.0, over.any(axis=1), text)


def travel_limits(src):
    """``(speed, acceleration)`` u/s, u/s^2: the root's bars from the source's own travel
    (``Clip.root_travel``): the largest of ``TRAVEL_RATIO`` x its robust peak (99.5th
    percentile), its peak, and the floors (``TRAVEL_SPEED_FLOOR``, ``TRAVEL_ACCELERATION_FLOOR``
    legs/s, legs/s^2)."""
    return tuple(max(TRAVEL_RATIO * robust_peak(t), peak(t), floor * src.leg)
                 for t, floor in zip(src.root_travel, (TRAVEL_SPEED_FLOOR, TRAVEL_ACCELERATION_FLOOR)))


def _travel_bar(src, edt):
    """The root's (hips joint's) peak travel speed and acceleration against ``travel_limits``:
    the value is the worse of the two peaks / their limit."""
    texts, over, worst = [], np.zeros(len(src.positions), bool), 0.0
    for what, track, limit in zip(("speed", "acceleration"), edt.root_travel, travel_limits(src)):
        t = np.nan_to_num(track)
        f = int(np.argmax(t))
        worst = max(worst, t[f] / limit)
        over |= t > limit
        if t[f] > limit:
            texts.append(f"{what} {t[f] / src.leg:.2f}>{limit / src.leg:.2f} L/s{'' if what == 'speed' else '2'} @{f}")
    return _bar(not texts, worst, 1.0, over, "; ".join(texts))


def _head_bars(src, edt):
    """The head's yaw from the chest (<= ``HEAD_YAW``) and its largest turn in one frame (<=
    ``HEAD_TURN``, or the source's own largest where that is more: a spinning kick at 30 fps
    turns the head 24 degrees in a frame)."""
    judged = src.judged
    yaw = np.abs(edt.yaw) * judged
    turn, own = (np.nan_to_num(head_turn(c.head_relative)) * judged for c in (edt, src))
    limit = max(HEAD_TURN, float(own.max()))
    fy, ft = int(np.argmax(yaw)), int(np.argmax(turn))
    return (_bar(yaw[fy] <= HEAD_YAW, yaw[fy], HEAD_YAW, yaw > HEAD_YAW, f"{edt.yaw[fy]:.0f} deg @{fy}"),
            _bar(turn[ft] <= limit, turn[ft], limit, turn > limit, f"{turn[ft]:.0f} deg @{ft}"))


def _sole_bar(src, edt, floor, free):
    """Soles on the floor asked for, per foot. Contact frames: the edit's own (found afresh on
    all its foot points against ``floor``) and the source's contact spans that touch its own sole
    floor (within the tolerance), less a foot's ``free`` frames. No contact frame may sink more
    than ``SOLE_TOLERANCE`` leg under ``floor``, and each of those source spans must come within
    it (a foot left hovering over a raised floor fails)."""
    tol, judged = SOLE_TOLERANCE * src.leg, src.judged
    texts, frames, worst = [], np.zeros(len(judged), bool), 0.0
    for side in ("left", "right"):
        moved = np.zeros(len(judged), bool)
        if free and side in free:
            moved[slice(*free[side])] = True
        low_s, low_e = src.lowest(side), edt.lowest(side)
        stood = np.zeros(len(judged), bool)
        hover = []
        for a, b in contact_spans(src.sole_contacts(side, src.sole_floor) & ~moved):
            if low_s[a:b].min() <= src.sole_floor + tol:
                stood[a:b] = True
                off = low_e[a:b].min() - floor
                if off > tol:
                    hover.append((off, a, b))
                    frames[a:b] = True
        contact = (edt.sole_contacts(side, floor) | stood) & judged
        sink = contact & (low_e < floor - tol)
        frames |= sink
        if sink.any():
            depth = floor - low_e[sink].min()
            worst = max(worst, depth / src.leg)
            texts.append(f"{side} {int(sink.sum())}f {depth / src.leg:.3f}L under")
        if hover:
            off = max(h[0] for h in hover)
            worst = max(worst, off / src.leg)
            texts.append(f"{side} {len(hover)} spans {off / src.leg:.3f}L over")
    return _bar(not texts, worst, SOLE_TOLERANCE, frames, "; ".join(texts))


def _box_bar(src, edt, boxes):
    """The deepest a shin or foot bone goes into any of ``boxes`` ((lo, hi) pairs)."""
    depth = np.zeros(len(edt.positions))
    for lo, hi in boxes:
        for side in ("left", "right"):
            depth = np.maximum(depth, box_depth(*edt.leg_segments(side), np.asarray(lo), np.asarray(hi)).max(axis=1))
    depth *= src.judged
    f = int(np.argmax(depth))
    limit = BOX_DEPTH * src.leg
    return _bar(depth[f] <= limit, depth[f] / src.leg, BOX_DEPTH, depth > limit, f"{depth[f] / src.leg:.3f}L @{f}" if boxes else "no box")


def _body_bars(src, edt):
    """Shins no closer than ``SHIN_SHARE`` of the source's closest; no hand in the torso."""
    judged = src.judged
    closest = src.shin_distance[judged].min()
    d = np.where(judged, edt.shin_distance, np.inf)
    f = int(np.argmin(d))
    hand = edt.hand_depth * judged
    h = int(np.argmax(hand))
    return (_bar(d[f] >= SHIN_SHARE * closest, d[f] / max(closest, 1e-12), SHIN_SHARE, d < SHIN_SHARE * closest,
                 f"{d[f] / src.leg:.3f}L vs source {closest / src.leg:.3f}L @{f}"),
            _bar(hand[h] <= 0.0, hand[h] / src.leg, 0.0, hand > 0.0, f"{hand[h] / src.leg:.3f}L deep @{h}"))


def _dip_bar(src, edt):
    """Sharp knee dips per knee, at most the source's plus one."""
    worst, texts, frames = -np.inf, [], []
    for side in ("left", "right"):
        k = f"{side}_knee"
        ns = len(sharp_dips(np.where(src.judged, src.flexions[k], np.nan), src.frame_time))
        dips = sharp_dips(np.where(src.judged, edt.flexions[k], np.nan), src.frame_time)
        worst = max(worst, len(dips) - ns)
        if len(dips) > ns + 1:
            texts.append(f"{k} {len(dips)} vs source {ns}")
            frames.extend(dips.tolist())
    return _bar(not texts, worst, 1, sorted(frames), "; ".join(texts))


def acceptance(src, edt, floor=None, reach=None, boxes=(), free=None):
    """Issue 24's bars for the edit ``edt`` (a ``Clip`` made with ``ref=src``) of ``src``; a
    JSON-ready dict bar -> ``{ok, value, limit, frames, text}`` (``frames``: text ranges of the
    frames that fail it), for the bars in ``BARS``:

    * ``backwards``: hinge frames bent backwards (flexion < -``DEAD_ZONE``) where the source's
      same frame is not (limit 0, all knees and elbows); ``hyperextension``: deg the most extended
      frame goes past the source's most extended (<= ``HYPEREXTENSION``);
    * ``speed``: every joint's peak local angular speed over its limit (``speed_limits``; the
      value is the worst peak / limit);
    * ``travel``: the root's peak travel speed and acceleration over theirs (``travel_limits``;
      the value is the worse peak / limit);
    * ``head_yaw``: |twist| of the head about the chest's spine axis, deg (<= ``HEAD_YAW``);
      ``head_turn``: the most the head turns in the chest's frame in one frame, deg (<=
      ``HEAD_TURN`` or the source's own largest);
    * ``soles``: see ``_sole_bar`` (value: the worst sink or hover, in legs);
    * ``boxes``: the deepest a shin or foot bone goes into a box, legs (<= ``BOX_DEPTH``);
    * ``shins``: the shins' closest distance / the source's closest (>= ``SHIN_SHARE``);
    * ``hands``: the deepest a hand goes into the torso capsule, legs (never inside);
    * ``knee_dips``: per knee, sharp dips (``sharp_dips``) beyond the source's (<= 1).

    floor: the floor asked for (units along up; None: the source's sole floor). reach: where the
    target is reachable in the time the script gives, ``dict(hold=(A, B), ease_s=T)``: the held
    frames and the ease time (s) for the speed allowance. boxes: obstacles as (lo (3,), hi (3,))
    pairs. free: ``{side: (A, B)}``, frames where a foot is moved on purpose (its reach).
    Frame 0 is not judged when it is a T-pose.
    """
    floor = src.sole_floor if floor is None else float(floor)
    out = dict(zip(("backwards", "hyperextension"), _hinge_bars(src, edt)))
    out["speed"] = _speed_bar(src, edt, reach)
    out["travel"] = _travel_bar(src, edt)
    out["head_yaw"], out["head_turn"] = _head_bars(src, edt)
    out["soles"] = _sole_bar(src, edt, floor, free)
    out["boxes"] = _box_bar(src, edt, boxes)
    out["shins"], out["hands"] = _body_bars(src, edt)
    out["knee_dips"] = _dip_bar(src, edt)
    return out


def _ranges(idx):
    """Compact "a-b" text ranges of sorted frame indices."""
    idx = list(map(int, idx))
    if not idx:
        return ""
    parts, start, prev = [], idx[0], idx[0]
    for i in idx[1:] + [None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        parts.append(f"{start}" if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    return ",".join(parts)


# --------------------------------------------------------------------------------------------
# Collisions: limbs against each other, the torso and boxes (sampled; exact point-segment steps)
# --------------------------------------------------------------------------------------------

COLLISION_SAMPLES = 201  # points per segment


def point_to_segment(x, p, q):
    """(...,) the distance of points ``x`` from segments ``p``-``q`` (..., 3)."""
    d = q - p
    t = np.clip(np.einsum("...i,...i->...", x - p, d) / np.maximum(np.einsum("...i,...i->...", d, d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(x - p - t[..., None] * d, axis=-1)


def segment_gap(p1, q1, p2, q2, samples=COLLISION_SAMPLES):
    """(...,) the closest distance between segments ``p1``-``q1`` and ``p2``-``q2`` (..., 3):
    the nearest of ``samples`` points along the first to the second."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    points = p1[..., None, :] + t * (q1 - p1)[..., None, :]
    return point_to_segment(points, p2[..., None, :], q2[..., None, :]).min(-1)


def box_depth_of_chain(positions, joints, lo, hi, samples=COLLISION_SAMPLES):
    """(F,) how deep the polyline through ``joints`` of ``positions`` (F, J, 3) goes into the
    axis-aligned box ``[lo, hi]`` at its deepest sampled point (distance to the nearest face, 0 outside)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    worst = np.zeros(len(positions))
    for a, b in zip(joints, joints[1:]):
        points = positions[:, a, None] + t * (positions[:, b] - positions[:, a])[:, None]
        worst = np.maximum(worst, np.minimum(points - lo, hi - points).min(-1).max(-1))
    return np.maximum(worst, 0.0)


def shin_and_foot(parents, table, side):
    """Joints from the knee down a side's foot to its tip: knee, ankle, toe, the toe's first child (an End Site)."""
    t = table[side]
    tips = [j for j in range(len(parents)) if parents[j] == t["toe"]]
    return [t["knee"], t["ankle"], t["toe"]] + tips[:1]


def shin_gap(positions, table, samples=COLLISION_SAMPLES):
    """(F,) the closest distance between the two shins (knee to ankle)."""
    L, R = table["left"], table["right"]
    return segment_gap(positions[:, L["knee"]], positions[:, L["ankle"]], positions[:, R["knee"]], positions[:, R["ankle"]], samples)


def torso_clearance(positions, parents, table, side):
    """(F,) how near a side's wrist and elbow come to the torso's line (the hips joint to the
    middle of the two shoulders, each the wrist's grandparent)."""
    shoulders = [parents[parents[table[s]["wrist"]]] for s in ("left", "right")]
    a, b = positions[:, table["hips"]], positions[:, shoulders].mean(1)
    wrist = table[side]["wrist"]
    return np.minimum(point_to_segment(positions[:, wrist], a, b), point_to_segment(positions[:, parents[wrist]], a, b))


LEAD_SHARE = 0.1  # of its way or its peak: where a hand's move and the trunk's lean count as begun (and over)


def trunk_turn(src, edt):
    """(F,) deg: how far the edit turns the chest from the source's, in the hips' frame (the
    spine's lean, not the whole body's turn)."""
    chest, hips = chest_joint(src.parents, src.table), src.table["hips"]
    return turn_angle(*(_qmul(_conj(c.world_quats[:, hips]), c.world_quats[:, chest]) for c in (src, edt)))


def reach_lead(src, edt, side, goal, window):
    """How a hand's reach to ``goal`` (3,) over frames ``window`` (A, B) shares out between the arm
    and the trunk, over the window's frames: ``trunk`` (N,) deg (``trunk_turn``), ``progress``
    (N,) the share of the way from the source's wrist to the goal the edit's wrist has come,
    ``extension`` (N,) the wrist's distance from its shoulder over the arm's length, and the
    frames (from A) where the hand's move and the trunk's lean begin (``LEAD_SHARE`` of the way,
    of the trunk's peak) and end; ``lead_in``: frames the trunk begins after the hand (> 0: the
    arm leads), ``lead_out``: frames the trunk is back before the hand (>= 0: it comes back with
    the arm, not after it); ``share_at_half``: the trunk's share of its peak where the hand is
    half way."""
    a, b = window
    w = src.table[side]["wrist"]
    e = int(src.parents[w])
    s = int(src.parents[e])
    trunk = trunk_turn(src, edt)[a:b]
    way = np.linalg.norm(src.positions[a:b, w] - goal, axis=-1)
    progress = 1.0 - np.linalg.norm(edt.positions[a:b, w] - goal, axis=-1) / np.maximum(way, 1e-12)
    arm = np.linalg.norm(src.positions[a:b, w] - src.positions[a:b, e], axis=-1) + np.linalg.norm(
        src.positions[a:b, e] - src.positions[a:b, s], axis=-1)
    extension = np.linalg.norm(edt.positions[a:b, w] - edt.positions[a:b, s], axis=-1) / arm
    peak = float(trunk.max())
    hand = np.flatnonzero(progress >= LEAD_SHARE * progress.max())
    leaned = np.flatnonzero(trunk >= LEAD_SHARE * peak) if peak > 0 else np.zeros(0, int)
    half = int(np.argmax(progress >= 0.5 * progress.max()))
    out = dict(trunk=trunk, progress=progress, extension=extension, peak=peak, hand=(int(hand[0]), int(hand[-1])),
               lean=(int(leaned[0]), int(leaned[-1])) if leaned.size else None, share_at_half=trunk[half] / peak if peak > 0 else 0.0)
    out["lead_in"] = out["lean"][0] - out["hand"][0] if leaned.size else None
    out["lead_out"] = out["hand"][1] - out["lean"][1] if leaned.size else None
    return out


def load_quiet(path):
    """``mocap.load`` with its parser warnings silenced."""
    import mocap

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mocap.load(path)


def format_report(r):
    """Human-readable side-by-side text of a ``compare`` result."""
    L = []
    L.append(f"source {r['source']}  edited {r['edited']}")
    L.append(f"frames {r['frames']}  dt {r['frame_time']:.6g}s  up {'+' if r['up']['sign'] > 0 else '-'}{r['up']['axis']}"
             f"  leg {r['leg']:.4g}  floor {r['floor']:.4g}  T-pose frame 0: {r['tpose_frame0']}")
    f = r["feet"]
    L.append("")
    L.append(f"{'foot':6} {'measure':22} {'source':>10} {'edited':>10} {'edit@src-contacts':>18}")
    for s in ("left", "right"):
        for k, unit in (("contact_frames", ""), ("pivot_skate", " u/s"), ("fast_slides", ""), ("below_floor", ""),
                        ("below_floor_max", " u")):
            a, b, c = f["source"][s][k], f["edited"][s][k], f["edited_on_source_contacts"][s][k]
            fmt = (lambda x: f"{x:10.4g}") if isinstance(a, float) else (lambda x: f"{x:10d}")
            L.append(f"{s:6} {k + unit:22} {fmt(a)} {fmt(b)} {fmt(c):>18}")
    ch = r.get("changed", {})
    L.append("")
    if "error" in ch:
        L.append(f"changed frames: {ch['error']}")
    else:
        L.append(f"changed frames: {ch['count']} (first {ch['first']}, last {ch['last']})")
        if "window" in ch:
            L.append(f"  outside window {ch['window'][0]}:{ch['window'][1]}: {ch['outside']}"
                     + (f"  [{ch['outside_frames']}]" if ch["outside"] else ""))
    if "peaks" in r:
        p = r["peaks"]
        L.append("")
        L.append(f"peaks over frames {p['frames'][0]}:{p['frames'][1]} (window {p['window'][0]}:{p['window'][1]} +-1)")
        L.append(f"{'track':28} {'edit win':>10} {'@frame':>6} {'src win':>10} {'src robust':>10} {'ratio':>7} {'vs win':>7}")
        for k, v in p["tracks"].items():
            ratio = f"{v['ratio']:7.2f}" if v["ratio"] is not None else "      -"
            ratio += f" {v['ratio_to_source_window']:7.2f}" if v["ratio_to_source_window"] is not None else "       -"
            L.append(f"{v['label']:28} {v['edited_window_peak']:10.4g} {str(v['edited_peak_frame']):>6} {v['source_window_peak']:10.4g} "
                     f"{v['source_robust_peak']:10.4g} {ratio}")
    return "\n".join(L)


def _parse_window(text):
    a, b = text.split(":")
    return int(a), int(b)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tests.motion_measures",
                                 description="Independent foot-skate / locality / peak measures of an edited BVH.")
    ap.add_argument("source")
    ap.add_argument("edited")
    ap.add_argument("--window", type=_parse_window, help="half-open edit window A:B")
    ap.add_argument("--json", action="store_true", help="print JSON instead of text")
    args = ap.parse_args(argv)
    r = compare(load_quiet(args.source), load_quiet(args.edited), args.window, args.source, args.edited)
    if args.json:
        print(json.dumps(r, indent=1, default=float))
    else:
        print(format_report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
