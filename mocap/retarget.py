"""Play a capture on another humanoid skeleton: other names, joint counts, rest poses, proportions.

Joints are matched by role through the mapping files (``mocap.humanoid``), then by name. Rest
poses are not trusted to agree (the Bandai skeletons rest with their bones along +X, CMU's in a
T-pose): where a joint's rest bone and the rest body axes do not agree, in a *reference pose*
(the source's first frame) the target joint is given the world rotation that lays its bone along
the source's bone and its frame's forward (limbs) or lateral (trunk, head) axis along the source
body's; where they agree, the rest poses' own relation is kept. Every frame then turns each
mapped target joint in world space exactly as its source joint turns from the reference:

    W_target(t) = W_source(t) W_source(ref)^-1 W_target(ref),

so world bone directions agree with the source's at every frame, and a target that only
differs in proportions (``scaled``) gets the source's joint angles unchanged. Target joints
between two matched ones (extra spine or neck segments) share the turn between them, the spine
and neck then bent (FABRIK) to put the chest and head along the source's; other unmatched
joints (fingers) keep their rest pose relative to their parent. The pelvis travels as the
source's, scaled by the ratio of leg lengths so the stride fits the new legs, its feet as high
over the ground as the target skeleton's own clip has them. Feet are then planted with the
editing kernels (``mocap.edit.PlantFeet``) to remove the skate new proportions bring.
"""

import time
from dataclasses import replace

import numpy as np

from kernels.retarget import compose
from kernels.rotations import euler_to_quat, matrix_to_quat, quat_to_matrix
from mocap.edit import PlantFeet, Reach, edit
from mocap.humanoid import ROLES, SIDES, humanoid
from mocap.ik import solve_chain, write_rotations
from mocap.motion import Motion
from mocap.rotations import cross, quat_mul, quat_rotate

REST_AGREES_DEG = 1.0  # rest poses whose bone and body axes agree this well are taken to be the same pose
SEGMENTS = {  # name -> (upper role, lower role) per side, or the trunk's
    "arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist"), "thigh": ("hip", "knee"), "leg": ("knee", "ankle"),
    "foot": ("ankle", "toe"), "pelvis": ("pelvis", "hip"), "trunk": ("pelvis", "chest"), "neck": ("chest", "head"),
}


UP = 1  # retargeting still takes the clips as Y-up (BVH's usual axis)

def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def _segment_joints(body, segment):
    """Joints whose OFFSETs make up a segment (both sides where it has two)."""
    upper, lower = SEGMENTS[segment]
    pairs = [(upper, lower)] if segment in ("trunk", "neck") else [
        (upper if upper == "pelvis" else f"{s}_{upper}", f"{s}_{lower}") for s in SIDES]
    out = []
    for top, bottom in pairs:
        if top in body.joints and bottom in body.joints:
            out += list(body.path(top, bottom)[1:])
    return out


def scaled(motion, factors, mapping=None):
    """A copy of ``motion``'s skeleton with segments scaled: ``factors`` ``{segment: ratio}``
    (segments: arm, forearm, thigh, leg, foot, pelvis, trunk, neck) or one ratio for every bone. The
    clip's rows are kept (position channels below the root scaled with their segments)."""
    body = humanoid(motion.skeleton, mapping)
    sk = motion.skeleton
    uniform = not isinstance(factors, dict)
    scale = np.full(sk.n_joints, float(factors)) if uniform else np.ones(sk.n_joints)
    if uniform and not (np.isfinite(factors) and factors > 0):
        raise ValueError(f"the scale must be > 0, found {factors}")
    for segment, ratio in ({} if uniform else factors).items():
        if segment not in SEGMENTS:
            raise ValueError(f"unknown segment {segment!r}; segments are {', '.join(SEGMENTS)}")
        if not (np.isfinite(ratio) and ratio > 0):
            raise ValueError(f"segment {segment!r}: the ratio must be > 0, found {ratio}")
        scale[_segment_joints(body, segment)] = ratio
    children = sk.parents >= 0  # a joint's End Site goes with the joint's segment
    for j in np.flatnonzero(sk.end_site):
        scale[j] = scale[sk.parents[j]] if scale[j] == 1.0 else scale[j]
    channels = motion.channels.copy()
    j, axis = np.nonzero((sk.pos_cols >= 0) & children[:, None])
    channels[:, sk.pos_cols[j, axis]] *= scale[j]
    skeleton = replace(sk, offsets=sk.offsets * scale[:, None])
    return Motion(skeleton, channels, motion.frame_time, motion.frame_time_text, None, motion.warnings)


LIMB_BONES = {"clavicle": "shoulder", "shoulder": "elbow", "elbow": "wrist", "hip": "knee", "knee": "ankle", "ankle": "toe"}


def _bone_child(body, role):
    """The joint a role's bone points to: the next role down a limb, for the pelvis and chest the
    first joint with an offset towards the chest and head, else the first child with an offset;
    None if there is none."""
    sk = body.skeleton
    side, _, part = role.rpartition("_")
    if part in LIMB_BONES and f"{side}_{LIMB_BONES[part]}" in body.joints:
        return body.joint(f"{side}_{LIMB_BONES[part]}")
    j = body.joint(role)
    towards = {"pelvis": "chest", "chest": "head"}.get(role)
    if towards:
        return next((int(c) for c in body.path(role, towards)[1:] if np.linalg.norm(sk.offsets[c]) > 0), None)
    return _descendant(sk, j)


def _descendant(skeleton, j):
    """The first joint below ``j`` (breadth first) with an OFFSET, or None."""
    todo = list(skeleton.children(j))
    while todo:
        c = int(todo.pop(0))
        if np.linalg.norm(skeleton.offsets[c]) > 0:
            return c
        todo += list(skeleton.children(c))
    return None


def _frame(positions, body):
    """(N, 3, 3) per frame: (lateral, up, forward) body axes, from the hips and the spine."""
    lateral = _unit(positions[:, body.joint("left_hip")] - positions[:, body.joint("right_hip")])
    up = positions[:, body.joint("chest")] - positions[:, body.joint("pelvis")]
    up = _unit(up - np.einsum("ni,ni->n", up, lateral)[:, None] * lateral)
    return np.stack([lateral, up, cross(lateral, up)], axis=-1)


def _align(p1, p2, q1, q2):
    """(3, 3) the rotation taking direction p1 onto q1 exactly and p2 as near q2 as that allows."""
    def basis(a, b):
        a = _unit(a)
        b = _unit(b - b.dot(a) * a)
        return np.stack([a, b, cross(a, b)], axis=-1)
    return basis(q1, q2) @ basis(p1, p2).T


def _rest(motion):
    """FK of the clip's first row with every rotation channel at zero (the skeleton's rest pose)."""
    sk = motion.skeleton
    row = motion.channels[:1].copy()
    row[:, sk.rot_cols[sk.rot_cols >= 0]] = 0.0
    return motion.with_channels(row).fk()


def _pairs(src_body, dst_body):
    """``[(source joint, target joint, secondary axis)]``: joints of the same role, then joints
    of the same name that no role claims on either side (so a scaled copy matches whole). The
    secondary axis aligning the reference (0 lateral, 2 forward) is lateral for the trunk and
    head, forward for limbs."""
    pairs = [(src_body.joint(r), dst_body.joint(r), 0 if r in ("pelvis", "chest", "head") else 2)
             for r in ROLES if r in src_body.joints and r in dst_body.joints]
    claimed_src, claimed_dst = set(src_body.joints.values()), set(dst_body.joints.values())
    ssk, tsk = src_body.skeleton, dst_body.skeleton
    for d, name in enumerate(tsk.names):
        s = ssk._index.get(name)
        if s is not None and s not in claimed_src and d not in claimed_dst and not tsk.end_site[d]:
            pairs.append((s, d, 2))
    return pairs


def _child(skeleton, j, body=None):
    """The joint j's bone points to, for aligning (see ``_bone_child``)."""
    role = next((r for r, k in body.joints.items() if k == j), None) if body is not None else None
    return _bone_child(body, role) if role is not None else _descendant(skeleton, j)


def retarget(source, target, *, mapping=None, target_mapping=None, reference=0, plant_feet=True, hands_from=None):
    """The clip ``source`` played on ``target``'s skeleton (``target``: a ``Motion`` whose first
    row gives any position channels below its root). Returns ``(Motion, report)``.

    plant_feet: keep the feet fixed during their contacts (``mocap.edit.PlantFeet``), removing
    the skate new proportions bring. hands_from: from this frame on, the hands are held where the
    source's were (scaled like the pelvis's path), as the original work's hand constraints from
    frame 350. The report gives the mapping names, the roles matched, the legs' length ratio,
    per limb bone the largest angle (degrees) between its world direction in source and result,
    per joint whose rest pose agrees with its source joint's the largest turn (degrees) between
    their local rotations (Table 5.1's comparison; both before the contact edit, whose own report, ``contacts``, says which joints it then moved),
    time and frames per second.

    Target joints between two matched ones (extra spine or neck segments) share the turn
    between them, each by its share of the distance; other unmatched joints (fingers) keep their
    rest pose relative to their parent.
    """
    t0 = time.perf_counter()
    src_body = humanoid(source.skeleton, mapping)
    dst_body = humanoid(target.skeleton, target_mapping)
    tsk = target.skeleton
    src = source.fk()
    ref = source[reference:reference + 1].fk()
    rest, src_rest = _rest(target), _rest(source)
    src_axes, dst_axes = _frame(ref.positions, src_body)[0], _frame(rest.positions, dst_body)[0]
    same_rest = np.degrees(np.arccos(np.clip(np.sum(_frame(src_rest.positions, src_body)[0] * dst_axes, axis=0), -1, 1)))
    n, nj = source.n_frames, tsk.n_joints
    source_of = np.full(nj, -1, np.int64)
    same_pose = []  # (source, target) joints whose rest poses agree: their joint angles are comparable
    offsets = np.tile([1.0, 0.0, 0.0, 0.0], (nj, 1))
    for s, d, secondary in _pairs(src_body, dst_body):
        sc, dc = _child(source.skeleton, s, src_body), _child(tsk, d, dst_body)
        if sc is None or dc is None:
            continue
        bone, src_bone = rest.positions[0, dc] - rest.positions[0, d], src_rest.positions[0, sc] - src_rest.positions[0, s]
        parallel = np.degrees(np.arccos(np.clip(_unit(bone).dot(_unit(src_bone)), -1, 1))) < REST_AGREES_DEG
        if parallel and (same_rest < REST_AGREES_DEG).all():  # the rest poses agree here: keep their relation
            offsets[d] = quat_mul(src_rest.rotations[0, s] * [1.0, -1.0, -1.0, -1.0], rest.rotations[0, d])
            same_pose.append((s, d))
        else:  # align in the reference pose: the bone along the source's, the body's axis as near as it goes
            turn = _align(bone, dst_axes[:, secondary], ref.positions[0, sc] - ref.positions[0, s], src_axes[:, secondary])
            dst_ref = matrix_to_quat_one(turn @ quat_to_matrix_one(rest.rotations[0, d]))
            offsets[d] = quat_mul(ref.rotations[0, s] * [1.0, -1.0, -1.0, -1.0], dst_ref)  # W_src(ref)^-1 W_dst(ref)
        source_of[d] = s
    conj = [1.0, -1.0, -1.0, -1.0]
    parents = tsk.parents.astype(np.int64)
    rest_local = quat_mul(np.where(parents[:, None] >= 0, rest.rotations[0, np.maximum(parents, 0)], [1.0, 0, 0, 0]) * conj,
                          rest.rotations[0])
    below = _mapped_below(tsk, source_of >= 0)
    share, rest_chain = np.zeros(nj), np.tile([1.0, 0.0, 0.0, 0.0], (nj, 1))
    for j in np.flatnonzero((below >= 0) & (parents >= 0)):  # each in-between joint's share of the distance
        p, d = parents[j], below[j]
        path = [d]
        while path[-1] != p:
            path.append(int(parents[path[-1]]))
        lengths = np.linalg.norm(rest.positions[0, path[:-1]] - rest.positions[0, path[1:]], axis=1)[::-1]  # p down to d
        share[j] = lengths[: path[::-1].index(j)].sum() / max(lengths.sum(), 1e-300)
        rest_chain[j] = quat_mul(rest.rotations[0, p] * conj, rest.rotations[0, d])
    world, local = np.empty((n, nj, 4)), np.empty((n, nj, 4))
    compose(world, local, src.rotations, source_of, offsets, parents, below.astype(np.int64), share, rest_chain,
            np.ascontiguousarray(rest_local))
    channels = np.repeat(target.channels[:1], n, axis=0)
    turning = np.flatnonzero((tsk.rot_cols >= 0).all(1))
    out = write_rotations(target.with_channels(channels), np.arange(n), turning, np.ascontiguousarray(local[:, turning]))
    for top, bottom in (("pelvis", "chest"), ("chest", "head")):
        out = _match_span(out, src, src_body, dst_body, rest, src_rest, top, bottom, world[:, dst_body.joint(bottom)])
    out, ratio = _place_pelvis(out, source, src, src_body, dst_body, rest, src_rest, target)
    out = replace(out, frame_time=source.frame_time, frame_time_text=source.frame_time_text)
    roles = [r for r in ROLES if r in src_body.joints and r in dst_body.joints]
    report = {"mapping": {"source": src_body.mapping.name, "target": dst_body.mapping.name},
              "roles": roles, "leg_ratio": ratio, "frames": n,
              "bone_direction_error_deg": bone_direction_errors(src, out, roles, src_body, dst_body),
              "joint_angle_difference_deg": joint_angle_differences(source, out, same_pose)}
    tasks = [PlantFeet()] if plant_feet else []
    if hands_from is not None:
        if not 0 <= hands_from < n:
            raise ValueError(f"hands_from must be a frame in [0, {n}), found {hands_from}")
        for hand in ("left_hand", "right_hand"):
            goal = src.positions[hands_from:, src_body.effector(hand)] * ratio  # the source's world, scaled like the pelvis
            goal[:, UP] += _lowest_foot(out, dst_body) - _lowest_foot(source, src_body, src) * ratio
            tasks.append(Reach(hand, goal, hands_from, n, ease_out_frames=0))
    if tasks:
        out, report["contacts"] = edit(out, tasks, mapping=dst_body.mapping)
    report["time_s"] = time.perf_counter() - t0
    report["frames_per_s"] = n / report["time_s"]
    return out, report


def _match_span(motion, src, src_body, dst_body, rest, src_rest, top, bottom, turned):
    """Bend the joints between ``top`` and ``bottom`` (the spine, the neck) with FABRIK so that
    ``bottom`` lies from ``top`` along the source's direction, at the target's rest distance,
    then give ``bottom`` back its world rotation ``turned`` (N, 4): the chest (head) sits where
    the source's does, however the segments between are split."""
    chain = dst_body.path(top, bottom)
    if chain.size < 3:
        return motion
    span = src.positions[:, src_body.joint(bottom)] - src.positions[:, src_body.joint(top)]
    rest_length = np.linalg.norm(rest.positions[0, chain[-1]] - rest.positions[0, chain[0]])
    src_length = np.linalg.norm(src_rest.positions[0, src_body.joint(bottom)] - src_rest.positions[0, src_body.joint(top)])
    start = motion.fk(joints=[int(chain[0])])
    goal = start.positions[:, -1] + span * (rest_length / max(src_length, 1e-300))
    motion, _ = solve_chain(motion, int(chain[-1]), int(chain[1]), goal, tolerance=1e-6 * rest_length)
    parent = motion.fk(joints=[int(chain[-2])])
    local = quat_mul(parent.rotations[:, -1] * [1.0, -1.0, -1.0, -1.0], turned)
    return write_rotations(motion, np.arange(motion.n_frames), chain[-1:], np.ascontiguousarray(local[:, None]))


def _mapped_below(skeleton, mapped):
    """(J,) for each unmatched joint on a single line down to a matched one, that joint; else -1."""
    out = np.full(skeleton.n_joints, -1)
    for j in range(skeleton.n_joints - 1, -1, -1):
        if mapped[j]:
            continue
        kids = skeleton.children(j)
        hits = [int(c) if mapped[c] else int(out[c]) for c in kids]
        hits = [h for h in hits if h >= 0]
        if len(hits) == 1:
            out[j] = hits[0]
    return out


def matrix_to_quat_one(m):
    out = np.empty((1, 4))
    matrix_to_quat(out, np.ascontiguousarray(m[None]))
    return out[0]


def quat_to_matrix_one(q):
    out = np.empty((1, 3, 3))
    quat_to_matrix(out, np.ascontiguousarray(np.asarray(q, np.float64)[None]))
    return out[0]


def _leg(body, positions):
    return sum(np.linalg.norm(np.diff(positions[0, body.path(f"{s}_hip", f"{s}_ankle")], axis=0), axis=1).sum()
               for s in SIDES) / 2


def _foot_joints(body):
    """The ankles, toes and their End Sites."""
    sk = body.skeleton
    feet = [body.joint(f"{s}_{p}") for s in SIDES for p in ("ankle", "toe") if f"{s}_{p}" in body.joints]
    return feet + [int(c) for f in feet for c in sk.children(f) if sk.end_site[c]]


def _lowest_foot(motion, body, pose=None):
    """The height under the clip's feet: the 2nd percentile over frames of its lowest foot joint."""
    feet = _foot_joints(body)
    pose = motion.fk(joints=feet) if pose is None else pose
    return float(np.percentile(pose.positions[:, np.searchsorted(pose.joints, feet), UP].min(1), 2))


def _place_pelvis(motion, source, src, src_body, dst_body, rest, src_rest, target):
    """Move the target's pelvis along the source's path scaled by the ratio of leg lengths, and
    up or down so that its lowest foot joint is as high above the ground (y = 0) as in the
    target's own clip (where its joints sit over the soles is the skeleton's own)."""
    ratio = _leg(dst_body, rest.positions) / _leg(src_body, src_rest.positions)
    pelvis = dst_body.joint("pelvis")
    feet = _foot_joints(dst_body)
    now = motion.fk(joints=[pelvis] + feet)
    at = np.searchsorted(now.joints, [pelvis] + feet)
    delta = src.positions[:, src_body.joint("pelvis")] * ratio - now.positions[:, at[0]]
    lowest = float(np.percentile((now.positions[:, at[1:], UP] + delta[:, UP, None]).min(1), 2))  # moving the pelvis moves the feet
    delta[:, UP] += _lowest_foot(target, dst_body) - lowest
    return _move(motion, dst_body, delta), ratio


def _move(motion, body, delta):
    """The motion with its pelvis moved by ``delta`` (F, 3) world units (through the position
    channels of the pelvis or its nearest ancestor that has them)."""
    j = body.translating_joint()
    if j < 0:
        raise ValueError("the target's pelvis has no position channels to travel with")
    sk = motion.skeleton
    p = sk.parents[j]
    if p >= 0:
        delta = quat_rotate(motion.fk(joints=[int(p)]).rotations[:, -1] * [1.0, -1.0, -1.0, -1.0], delta)
    channels = motion.channels.copy()
    channels[:, sk.pos_cols[j]] += delta
    return motion.with_channels(channels)


def joint_angle_differences(source, result, pairs):
    """``{target joint name: degrees}`` the largest turn over frames between each pair's local
    rotations (source joint, target joint)."""
    if not pairs:
        return {}
    s, d = (np.array(c) for c in zip(*pairs))
    keep = (source.skeleton.rot_cols[s] >= 0).all(1) & (result.skeleton.rot_cols[d] >= 0).all(1)
    s, d = s[keep], d[keep]
    qs, qd = np.empty((source.n_frames, s.size, 4)), np.empty((result.n_frames, d.size, 4))
    euler_to_quat(qs, np.deg2rad(source.channels[:, source.skeleton.rot_cols[s]]), source.skeleton.rot_axes[s])
    euler_to_quat(qd, np.deg2rad(result.channels[:, result.skeleton.rot_cols[d]]), result.skeleton.rot_axes[d])
    turn = 2.0 * np.degrees(np.arccos(np.clip(np.abs((qs * qd).sum(-1)), 0.0, 1.0)))
    return {result.skeleton.names[j]: float(t) for j, t in zip(d, turn.max(0))}


def bone_direction_errors(a, b, roles, src_body, dst_body):
    """``{role: degrees}`` the largest angle over frames between each limb bone's world
    direction in ``a`` (the source, a ``Motion`` or its full ``WorldPose``) and ``Motion`` ``b``
    (the result); the trunk's joints have no single bone."""
    bones = {r: (_bone_child(src_body, r), _bone_child(dst_body, r)) for r in roles if r.rpartition("_")[2] in LIMB_BONES}
    bones = {r: c for r, c in bones.items() if None not in c}
    if not bones:
        return {}

    def directions(motion, body, children, pose=None):
        joints = [body.joint(r) for r in bones] + children
        pose = motion.fk(joints=joints) if pose is None else pose
        at = lambda j: np.searchsorted(pose.joints, j)  # noqa: E731
        return {r: _unit(pose.positions[:, at(c)] - pose.positions[:, at(body.joint(r))]) for r, c in zip(bones, children)}

    src = directions(None if not isinstance(a, Motion) else a, src_body, [c for c, _ in bones.values()],
                     None if isinstance(a, Motion) else a)
    dst = directions(b, dst_body, [c for _, c in bones.values()])
    return {r: float(np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", src[r], dst[r]), -1, 1))).max()) for r in bones}
