"""Play a capture on another humanoid skeleton: other names, joint counts, rest poses, proportions.

Joints are matched by role through the mapping files (``mocap.humanoid``), then by name. Each
target joint follows its source joint's whole orientation, twist included:

    W_target(t) = W_source(t) O,    O = W_source(ref)^-1 A_source A_target^-1 W_target(ref_t),

where ``A`` is the joint's anatomical frame in each skeleton's reference pose (the rest poses
where both stand as a body does, else the source's frame ``reference`` and the target's first
row): its bone (to the next joint down the limb or towards the head) and, square to it, the
forward axis (limbs) or lateral axis (trunk, head) of its part of the body (the pelvis's, from
the hips' line and the pelvis's bone, for the pelvis and the legs; the chest's, from the
shoulders' line and the chest's bone, for the chest, head and arms: Bandai's rest pose turns its
chest a quarter turn against its pelvis), or whichever of those axes the bones run furthest
from. A joint without a bone of its own on either side (Bandai's hands, toes and head end in
zero-length End Sites) takes its nearest matched ancestor's frame. Where
the two rest poses agree (bones parallel, body axes aligned), ``O`` is the rest poses' own
relation instead, so a target that differs only in proportions (``scaled``) gets the source's
joint angles, written as the source's very channel values. Either way a joint turns in world
space exactly as its source joint does, and a round trip comes home.

Target joints between two matched ones (extra spine or neck segments) share the turn between
them; other unmatched joints (fingers) keep their rest pose under their parent, and the report
lists them. The pelvis travels the source's path scaled about the source's floor by the ratio of
leg lengths, lifted so that the target's soles (End Sites included) rest in their contacts where
the target skeleton's own capture has them in its contacts, both found as a viewer sees them (a
sole point still and low for that foot's own stance, ``_stances``), in the target's units, and
lifted again once the feet are planted. The clip plays in the target's world: where the target's
captures stand along another axis than the source (the pybvh rig's +Z against CMU's +Y, each
detected from its body), the source's world is first turned onto the target's. Feet are
planted to remove the skate new proportions bring (``mocap.retarget_feet``: each ankle reaches
a goal that keeps the source's leg extension and, in the source's contacts, the source's own
slide, mapped as the pelvis's path; a round trip gives the feet back). Where the spine or neck has free segments between
matched joints (``direction``), the lower joint lies from the upper in the source's direction,
drawn into the cone of directions the target's segments reach and out of the source's
(``_into_cone``), at the span the target's own capture has for the turn; two free segments or
more start from the bend that capture has for the span's turn (``_bend_as_captured``), so their
FABRIK bend does not flip and a round trip gets its own split of the turn back. Where the source's span there is one rigid bone
(PyMO's chest on its hips), the free joints bend as the target skeleton's own capture bends them
for the span's turn and the upper joint's tilt (``_bend_as_captured``), and so do joints between
the pelvis and a hip (CMU's LHipJoint) where the source's thigh hangs rigidly from its pelvis
(``interpolated`` legs).
"""

import hashlib
import threading
import time
from collections import OrderedDict
from dataclasses import replace
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from mocap.kernels.pose import write_nearest_euler
from mocap.kernels.retarget import compose, local_linear
from mocap.kernels.rotations import euler_to_quat
from mocap.kernels.measures import direction_gaps, turn_gaps
from mocap.edit import Reach, edit
from mocap.arrays import median, percentile
from mocap.edit.contacts import horizontal_speed, point_contacts
from mocap.edit.pose import reference_pose
from mocap.edit.feet import foot_joints, leg_length, lowest_sole, sole_rests
from mocap.edit.tasks import FEET, HEIGHT_FRACTION, SPEED_FRACTION
from mocap.up_axis import Up, detect_up
from mocap import threads
from mocap.humanoid import ROLES, SIDES, humanoid
from mocap.ik import solve_chain, write_rotations
from mocap.motion import Motion, WorldPose
from mocap.retarget_feet import knee_poles, planted_goals
from mocap.retarget_settings import GOALS, TRUNK, settings
from mocap.rotations import cross, matrix_to_quat, quat_conj, quat_mul, quat_rotate

REST_AGREES_DEG = 1.0  # rest poses whose bone and body axes agree this well are taken to be the same pose
ANGLE_DECIMALS = 4  # decimals of a degree a computed rotation channel is written with (CMU's captures' own)
POSITION_SHARE = 1e-5  # of the leg: the finest step a computed position channel is written with
RIGID = 1e-6  # of a span's length: the most it moves in its upper joint's frame and is still rigid
NEAR_WIDTH = np.radians(3.0)  # of turn and tilt: the width of a target capture's frames' say in a free span's bend (``_nearby``)
NEAR_FRAMES = 32  # the most capture frames each frame's bend is fitted over
NEAR_RIDGE = 1e-3  # against the weights (1 on a frame): what draws a bend with no capture frame near to the affine fit's
NEAR_MET = np.radians(0.05)  # of turn and tilt: a capture frame this near takes (1 - 1/e of) its own bend, not the fit's
CAPTURES_KEPT = 2  # target captures a process keeps measured (``_capture``: a folder retargeted onto one reads it once)
BEND_FRAMES = 10  # the fewest frames (past a reference pose) of a target capture its free spine is fitted over
CONE_KNEE = 0.75  # of a span's reachable half-angle: source directions further off its axis are drawn in (``_into_cone``)
SAME = 1e-12  # local rotations this close (1 - |q . q'|) to the source joint's are its own: its channels are copied
SEGMENTS = {  # name -> (upper role, lower role) per side, or the trunk's
    "upper_arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist"), "thigh": ("hip", "knee"), "shin": ("knee", "ankle"),
    "foot": ("ankle", "toe"), "pelvis": ("pelvis", "hip"), "trunk": ("pelvis", "chest"), "neck": ("chest", "head"),
}


def _unit(v):
    """Vectors (..., 3) over their lengths (``np.linalg.norm``'s sums, to the bit, without its checks)."""
    return v / np.maximum(np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True)), 1e-300)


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


TABLE_5_1 = {"upper_arm": 18 / 32, "forearm": 22 / 38, "trunk": 25 / 42, "pelvis": 1.0, "thigh": 32 / 48, "shin": 38 / 51,
             "foot": 10 / 22}  # the original work's smaller character against its source, segment by segment (Table 5.1)
SCALES = (1e-3, 1e3)  # the ratios a skeleton is scaled by (units from metres to millimetres fit)


def check_scale(factors):
    """``ValueError`` unless ``factors`` (``scaled``'s) are ratios within ``SCALES`` of known segments."""
    for segment, ratio in (factors if isinstance(factors, dict) else {None: factors}).items():
        if segment is not None and segment not in SEGMENTS:
            raise ValueError(f"unknown segment {segment!r}; segments are {', '.join(SEGMENTS)}")
        if not SCALES[0] <= ratio <= SCALES[1]:
            what = "the scale" if segment is None else f"segment {segment!r}: the ratio"
            raise ValueError(f"{what} must lie in {SCALES[0]:g} to {SCALES[1]:g}, found {ratio:g}")


def scaled(motion, factors, mapping=None, up=None):
    """A copy of ``motion``'s skeleton with segments scaled: ``factors`` ``{segment: ratio}``
    (segments: upper_arm, forearm, thigh, shin, foot, pelvis, trunk, neck) or one ratio for every bone. The
    clip's rotation channels are kept, position channels below the root scaled with their
    segments, and the pelvis's path scaled about the floor by the legs' ratio, its soles resting
    in contact where the source's do (``_place_pelvis``), so the smaller or taller character
    stands on the same floor. ``up``: the up axis (default: detected from the body)."""
    body = humanoid(motion.skeleton, mapping)
    sk = motion.skeleton
    uniform = not isinstance(factors, dict)
    scale = np.full(sk.n_joints, float(factors)) if uniform else np.ones(sk.n_joints)
    check_scale(factors)
    for segment, ratio in ({} if uniform else factors).items():
        scale[_segment_joints(body, segment)] = ratio
    children = sk.parents >= 0  # a joint's End Site goes with the joint's segment
    for j in np.flatnonzero(sk.end_site):
        scale[j] = scale[sk.parents[j]] if scale[j] == 1.0 else scale[j]
    channels = motion.channels.copy()
    j, axis = np.nonzero((sk.pos_cols >= 0) & children[:, None])
    channels[:, sk.pos_cols[j, axis]] *= scale[j]
    skeleton = replace(sk, offsets=sk.offsets * scale[:, None])
    out = Motion(skeleton, channels, motion.frame_time, motion.frame_time_text, None, motion.warnings)
    if not motion.n_frames or body.translating_joint() < 0:
        return out
    src, small = motion.fk(), humanoid(skeleton, body.mapping)
    up = detect_up(body, src.positions) if up is None else up if isinstance(up, Up) else Up.parse(up)
    return _place_pelvis(out, None, src, body, small, _rest(out), _rest(motion), up, motion.frame_time)[0]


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


def _frame(positions, body, segment="pelvis"):
    """(N, 3, 3) per frame: (lateral, up, forward) axes of the body's ``segment`` (``"pelvis"``:
    from the hips' line and the pelvis's bone, ``"chest"``: from the shoulders' line and the
    chest's bone; each carried by its joint's rotation where they hang from it). The two differ
    where a skeleton's rest pose turns the chest against the pelvis (Bandai's, a quarter turn)."""
    side = {"pelvis": "hip", "chest": "shoulder"}[segment]
    lateral = _unit(positions[:, body.joint(f"left_{side}")] - positions[:, body.joint(f"right_{side}")])
    up = positions[:, _bone_child(body, segment)] - positions[:, body.joint(segment)]
    up = _unit(up - np.einsum("ni,ni->n", up, lateral)[:, None] * lateral)
    return np.stack([lateral, up, cross(lateral, up)], axis=-1)


def _basis(primary, secondary):
    """(..., 3, 3) columns: ``primary`` (..., 3) made unit, ``secondary`` square to it, and their cross product."""
    a = _unit(primary)
    b = _unit(secondary - np.sum(secondary * a, axis=-1, keepdims=True) * a)
    return np.stack([a, b, cross(a, b)], axis=-1)


def _rest(motion):
    """FK of the clip's first row with every rotation channel at zero (the skeleton's rest pose)."""
    sk = motion.skeleton
    row = motion.channels[:1].copy()
    row[:, sk.rot_cols[sk.rot_cols >= 0]] = 0.0
    return motion.with_channels(row).fk()


def _pairs(src_body, dst_body):
    """``[(source joint, target joint, secondary axis)]``: joints of the same role, then, between
    skeletons of one convention (one mapping), joints of the same name that no role claims on
    either side (so a scaled copy matches whole; across conventions a shared name such as
    ``Spine`` need not be the same segment). The preferred secondary axis of the anatomical
    frame (0 lateral, 2 forward) is lateral for the trunk and head, forward for limbs."""
    pairs = [(src_body.joint(r), dst_body.joint(r), 0 if r in ("pelvis", "chest", "head") else 2)
             for r in ROLES if r in src_body.joints and r in dst_body.joints]
    claimed_src, claimed_dst = set(src_body.joints.values()), set(dst_body.joints.values())
    ssk, tsk = src_body.skeleton, dst_body.skeleton
    for d, name in enumerate(tsk.names if src_body.mapping.name == dst_body.mapping.name else ()):
        s = ssk._index.get(name)
        if s is not None and s not in claimed_src and d not in claimed_dst and not tsk.end_site[d]:
            pairs.append((s, d, 2))
    return pairs


def _child(skeleton, j, body=None):
    """The joint j's bone points to, for aligning (see ``_bone_child``)."""
    role = next((r for r, k in body.joints.items() if k == j), None) if body is not None else None
    return _bone_child(body, role) if role is not None else _descendant(skeleton, j)


def retarget(source, target, *, mapping=None, target_mapping=None, reference=0, plant_feet=True, hands_from=None, up=None,
             pelvis_scale=None, chain_modes=None, goal_blend=None):
    """The clip ``source`` played on ``target``'s skeleton (``target``: a ``Motion`` whose first
    row is its reference pose and gives any position channels below its root; its frames, where
    it has more than one, a capture of that skeleton telling where its soles rest in contact).
    Returns ``(Motion, report)``.

    reference: the source's frame taken as its reference pose. plant_feet: keep the feet on the
    ground as the source's are during its contacts (``mocap.retarget_feet``), removing the skate
    new proportions bring (True, False, or ``{foot: bool}``). hands_from: from this frame on, the hands' goals
    (``goal_blend``, default 1 there: held where the source's were, mapped as the pelvis's path
    is), as the original work's hand constraints from frame 350. up: the source's up axis (``Up``
    or ``"y"``, ``"z"`` ...; default: detected from its body; the target's is detected from its
    captures, and the result stands along it, ``report["up"]``). pelvis_scale, chain_modes,
    goal_blend: the retargeter's controls (``mocap.retarget_settings``).

    The report names body points as every report does (their roles, else their joint names;
    ``joints`` maps each role to the target's joint). It gives the mapping names, the roles
    matched, the legs' length ratio, ``n_frames``, and, before
    the contact edit (whose own report is ``contacts``): per limb bone the largest angle (degrees)
    between its world direction in source and result; per matched target joint the largest
    angle between its world turn from the reference frame and its source joint's
    (``orientation_error_deg``); per joint whose rest pose agrees with its source joint's the
    largest turn between their local rotations (Table 5.1's comparison); the target joints left
    at their rest pose (``at_rest``), the source's floor, where the target should stand and where
    it does (``floor``: ``source``, ``target_capture``, ``target``; heights along the up axis, each
    in its clip's units), the figures of retargeting papers for source and result
    (``literature``: ``mocap.retarget_figures``), time and frames per second. A clip under
    ``mocap.threads.SERIAL_FRAMES`` frames is retargeted on one thread.
    """
    with threads.for_frames(source.n_frames):
        controls = settings(pelvis_scale, chain_modes, goal_blend, plant_feet)
        return _retarget(source, target, mapping, target_mapping, reference, controls, hands_from, up)


def _retarget(source, target, mapping, target_mapping, reference, controls, hands_from, up):
    t0 = time.perf_counter()
    if not source.n_frames or not target.n_frames:
        raise ValueError(f"the {'source' if not source.n_frames else 'target'} has no frames (a target's first row "
                         "gives its reference pose)")
    if not 0 <= reference < source.n_frames:
        raise ValueError(f"reference must be a frame in [0, {source.n_frames}), found {reference}")
    src_body = humanoid(source.skeleton, mapping)
    dst_body = humanoid(target.skeleton, target_mapping)
    tsk = target.skeleton
    src = source.fk()
    up = detect_up(src_body, src.positions) if up is None else up if isinstance(up, Up) else Up.parse(up)
    capture = _capture(target, dst_body)
    if capture.up != up:  # played in the target's world: its captures stand along another axis
        source = _turned(source, up.turn_to(capture.up))
        src, up = source.fk(), capture.up
    dst_ref, rest, src_rest = capture.first, capture.rest, _rest(source)
    rests_agree = (np.sum(_frame(src_rest.positions, src_body)[0] * _frame(rest.positions, dst_body)[0], axis=0)
                   > np.cos(np.radians(REST_AGREES_DEG))).all()
    if _proper(src_rest, src_body) and _proper(rest, dst_body):  # compared in their rest poses (T-poses, mostly) ...
        ref_s, ref_d = src_rest, rest
    else:  # ... or in the source's reference frame and the target's first row
        ref_s, ref_d = source[reference:reference + 1].fk(), dst_ref
    start = 1 if reference_pose(source) else 0  # (a reference pose is not motion)
    folded = any(_folded(r, b, limb) for r, b in ((src_rest, src_body), (rest, dst_body)) for limb in HINGES)
    twists = (_twist_axes(src_body, src, start, src_rest), capture.twist_axes) if folded else None
    source_of, offsets, same_pose = _relations(src_body, dst_body, ref_s, ref_d, rests_agree, src_rest, rest, twists)
    n, nj = source.n_frames, tsk.n_joints
    parents = tsk.parents.astype(np.int64)
    rest_local = quat_mul(quat_conj(np.where(parents[:, None] >= 0, rest.rotations[0, np.maximum(parents, 0)], [1.0, 0, 0, 0])),
                          rest.rotations[0])  # unmatched joints keep their rest pose under their parent ...
    below = _mapped_below(tsk, source_of >= 0)
    share, rest_chain = np.zeros(nj), np.tile([1.0, 0.0, 0.0, 0.0], (nj, 1))
    for j in np.flatnonzero((below >= 0) & (parents >= 0)):  # ... but those between two matched joints turn too
        p, d = parents[j], below[j]
        path = [d]
        while path[-1] != p:
            path.append(int(parents[path[-1]]))
        lengths = np.linalg.norm(rest.positions[0, path[:-1]] - rest.positions[0, path[1:]], axis=1)[::-1]  # p down to d
        if controls.chain_modes.get(_chain(dst_body, d)) != "one_to_one":  # (one to one: it keeps its rest pose)
            share[j] = lengths[: path[::-1].index(j)].sum() / max(lengths.sum(), 1e-300)  # by its distance along the way
        rest_chain[j] = quat_mul(quat_conj(rest.rotations[0, p]), rest.rotations[0, d])
    world, local = np.empty((n, nj, 4)), np.empty((n, nj, 4))
    compose(world, local, src.rotations, source_of, offsets, parents, below.astype(np.int64), share, rest_chain,
            np.ascontiguousarray(rest_local))
    out, copied = _write(source, target, local, source_of)
    as_copied = out.channels.copy()
    for chain, (top, bottom) in zip(TRUNK, (("pelvis", "chest"), ("chest", "head"))):
        if controls.chain_modes[chain] != "direction":
            continue
        rigid = _rigid(src_body, src, top, bottom)  # (the source's span tells nothing of a bend: the target's capture does)
        if rigid or dst_body.path(top, bottom).size > 3:  # (two free joints or more: split as the capture splits the turn)
            out = _bend_as_captured(out, capture, dst_body, top, bottom, world, source_of, start)
        if not rigid:
            out = _match_span(out, src, src_body, dst_body, (rest, src_rest), top, bottom, world, source_of, capture, start)
    for side in SIDES:  # (CMU's hip joints turn between pelvis and thigh; Bandai's and PyMO's thighs hang from the pelvis)
        if controls.chain_modes[f"{side}_leg"] == "interpolated" and _rigid(src_body, src, "pelvis", f"{side}_hip"):
            out = _bend_as_captured(out, capture, dst_body, "pelvis", f"{side}_hip", world, source_of, start)
    out, ratio, place, levels = _place_pelvis(out, capture, src, src_body, dst_body, rest, src_rest, up, source.frame_time,
                                              controls.pelvis_scale)
    out = replace(out, frame_time=source.frame_time, frame_time_text=source.frame_time_text)
    roles = [r for r in ROLES if r in src_body.joints and r in dst_body.joints]
    at_rest = [tsk.names[j] for j in np.flatnonzero((source_of < 0) & (below < 0) & (tsk.rot_cols >= 0).all(1))]
    point = dst_body.point_names()
    posed = out.fk()
    report = {"mapping": {"source": src_body.mapping.name, "target": dst_body.mapping.name},
              "roles": roles, "joints": {point[j]: name for j, name in enumerate(tsk.names) if point[j] != name},
              "leg_ratio": ratio, "n_frames": n, "up": str(up),
              "bone_direction_error_deg": bone_direction_errors(src, posed, roles, src_body, dst_body),
              "orientation_error_deg": orientation_errors(src, posed, source_of, point, reference),
              "joint_angle_difference_deg": joint_angle_differences(source, out, same_pose, point), "at_rest": at_rest,
              "settings": {"pelvis_scale": controls.pelvis_scale, "chain_modes": controls.chain_modes,
                           "goal_blend": controls.goal_blend, "plant_feet": controls.plant_feet}}
    now = posed.positions
    feet = planted_goals(now, src.positions, src_body, dst_body, (rest.positions[0], src_rest.positions[0]), place,
                         controls.planted() if n > 1 else (),  # (one frame: no motion, no skate)
                         _contacts(src_body, src.positions, up, source.frame_time), start, up, source.frame_time)
    poles = knee_poles(now, dst_body, feet)
    tasks = [Reach(f, goal[start:], start, n, ease_in_frames=0, ease_out_frames=0, pole=poles[f][start:]) for f, goal in feet.items()]
    if hands_from is not None and not 0 <= hands_from < n:
        raise ValueError(f"hands_from must be a frame in [0, {n}), found {hands_from}")
    tasks += _goals(out, src, src_body, dst_body, place, controls.goal_blend, start, hands_from)
    if tasks:
        out, report["contacts"] = edit(out, tasks, mapping=dst_body.mapping, up=up)
    kept = copied & (out.channels == as_copied)  # the values copied and not changed since keep their digits
    leg = _leg(dst_body, rest.positions)
    out = out.with_channels(np.where(kept, out.channels, tidy(out, leg)))
    final = out.fk(only="positions").positions
    where = levels[2](final)
    if feet:  # planting moves the soles: the body moved along up stands where it should again (a round trip's two ways cancel)
        lift = levels[1] - where
        out = _move(out, dst_body, np.tile(lift * up.vector, (n, 1)))
        moved = tsk.pos_cols[dst_body.translating_joint()]  # (the only channels moved: no copied value, the rest tidy already)
        out.channels[:, moved] = tidy(out, leg, moved)
        final, where = final + lift * up.vector, where + lift  # (a level moves with the body: its contacts are the same frames)
    report["floor"] = {"source": levels[0], "target_capture": levels[1], "target": where}
    report["literature"] = _literature(src.positions, final, src_body, dst_body, source_of, up, source.frame_time,
                                       (levels[0], levels[3]), start)
    report["time_s"] = time.perf_counter() - t0
    report["frames_per_s"] = n / report["time_s"]
    return out, report


def _literature(src, out, src_body, dst_body, source_of, up, frame_time, floors, start):
    """The report's figures in the literature's units (``mocap.retarget_figures``), of the
    source's positions ``src`` and the result's ``out`` (F, J, 3) from frame ``start`` (past a
    reference pose), each on its floor ``floors`` (source, target; its own units)."""
    from mocap import retarget_figures as figures

    s, o = src[start:], out[start:]
    joints = np.flatnonzero(source_of >= 0)

    def toes(body):
        return [body.joints.get(f"{side}_toe", body.joint(f"{side}_ankle")) for side in SIDES]

    return {"source": figures.clip_figures(s, src_body, toes(src_body), _soles(src_body, s, up), floors[0], up, frame_time),
            "result": figures.clip_figures(o, dst_body, toes(dst_body), _soles(dst_body, o, up), floors[1], up, frame_time),
            "joint_position_error": figures.joint_position_error(s, o, (source_of[joints], joints), src_body, dst_body, up),
            "contact_error": figures.contact_error(_contacts(src_body, s, up, frame_time), _contacts(dst_body, o, up, frame_time))}


def _goals(motion, src, src_body, dst_body, place, blend, start, hands_from):
    """``Reach`` tasks for the effectors with a goal (``goal_blend``; the hands from
    ``hands_from`` on, at 1 unless blended otherwise): each frame the point ``blend`` of the way
    from where ``motion`` (the target's proportions) has the effector to the source's, mapped by
    ``place`` (as the pelvis's path)."""
    tasks = []
    for goal in GOALS:
        first, share = start, blend[goal]
        if hands_from is not None and goal.endswith("hand"):
            first, share = hands_from, share or 1.0
        if share == 0.0:
            continue
        own = motion.fk(joints=[dst_body.effector(goal)]).positions[:, -1]
        point = own + share * (place(src.positions[:, src_body.effector(goal)]) - own)
        tasks.append(Reach(goal, point[first:], first, motion.n_frames, ease_in_frames=0 if first == start else None,
                           ease_out_frames=0))
    return tasks


CHAIN_OF = {"pelvis": "spine", "chest": "spine", "head": "neck", "clavicle": "arm", "shoulder": "arm", "elbow": "arm",
            "wrist": "arm", "hip": "leg", "knee": "leg", "ankle": "leg", "toe": "leg"}  # a role's chain, by the joint below


def _chain(body, joint):
    """The chain (``mocap.retarget_settings.CHAINS``) of the joints above the matched ``joint``
    down to it, by its role (None: a joint of no role)."""
    role = next((r for r, k in body.joints.items() if k == joint), None)
    if role is None:
        return None
    side, _, part = role.rpartition("_")
    return f"{side}_{CHAIN_OF[part]}" if side else CHAIN_OF[part]


def _proper(rest, body):
    """Whether a rest pose (a one-frame ``WorldPose``) stands as a body does: hips apart, across
    the pelvis's bone (not, as Bandai's, every bone along one axis)."""
    p = rest.positions[0]
    hips = p[body.joint("left_hip")] - p[body.joint("right_hip")]
    bone = p[_bone_child(body, "pelvis")] - p[body.joint("pelvis")]
    return np.linalg.norm(cross(_unit(hips), _unit(bone))) > 0.5


HINGES = {f"{s}_{limb}": (f"{s}_{upper}", f"{s}_{middle}") for s in SIDES
          for limb, upper, middle in (("leg", "hip", "knee"), ("arm", "shoulder", "elbow"))}  # limb -> its hinge's joints
LIMB_JOINTS = {"leg": ("hip", "knee", "ankle", "toe"), "arm": ("shoulder", "elbow", "wrist")}
HINGE_RANGE_DEG = 10.0  # a hinge whose bends span less than this tells no axis
HINGE_SHARE = 0.7  # ... nor one whose bends lie less than this share along one axis


def _twist_axes(body, pose, start, rest):
    """``{part: (role, (3,))}``: per leg and arm, the axis its knee or elbow bends about
    (``HINGES``), in its upper joint's own frame, signed as the upper bone crossed with the lower
    one: the main axis of the turns between the two joints over ``pose``'s frames from ``start``
    (a ``WorldPose`` of every joint), each against their median turn; where the bends span less
    than ``HINGE_RANGE_DEG`` or lie off one axis (a still capture, a pose) and ``rest`` does not
    fold the limb, the upper bone crossed with the way it bends in ``rest`` (an arm forward, a
    leg back); per clavicle (``"left_clavicle"``...), the chest's forward axis (``_frame`` in
    ``rest``, carried by the chest's rotation) in the clavicle's own frame, averaged over the
    frames. Each is a direction the clip's own rotations carry: the same limbs retargeted keep
    it, so a round trip finds the same axes both ways."""
    out = {}
    p, w = pose.positions[start:], pose.rotations[start:]
    ahead = {k: _frame(rest.positions, body, k)[0][:, 2] for k in ("pelvis", "chest")}  # (the rest pose's forward axes)
    for limb, (upper, middle) in HINGES.items():
        if upper not in body.joints or middle not in body.joints:
            continue
        a, m = body.joint(upper), body.joint(middle)
        below = _bone_child(body, middle)
        if len(p) >= 3:
            turn = quat_mul(quat_conj(w[:, a]), w[:, m])  # the middle joint in the upper one's frame
            ref = turn[np.argsort(np.abs(turn[:, 0]))[len(turn) // 2]]  # (a frame of median bend)
            v = _rotvec(quat_mul(turn, quat_conj(ref)))
            _, sv, vt = np.linalg.svd(v, full_matrices=False)
            if np.degrees(np.ptp(v @ vt[0])) >= HINGE_RANGE_DEG and sv[0] ** 2 >= HINGE_SHARE * (sv**2).sum():
                bend = cross(p[:, m] - p[:, a], p[:, below] - p[:, m])  # (F, 3) world: the bend's axis, by its size
                out[limb] = upper, vt[0] * np.sign(np.sum(quat_rotate(quat_conj(w[:, a]), bend) @ vt[0]) or 1.0)
                continue
        bone = _unit(rest.positions[0, m] - rest.positions[0, a])
        axis = cross(bone, ahead["chest"] if limb.endswith("arm") else -ahead["pelvis"])
        if not _folded(rest, body, limb) and np.linalg.norm(axis) > 0.5:  # (not a bone along the way it bends)
            out[limb] = upper, quat_rotate(quat_conj(rest.rotations[0, a]), _unit(axis))
    rotations, chest = w if len(p) else rest.rotations, body.joint("chest")  # (a reference pose alone: the rest pose)
    forward = quat_rotate(rotations[:, chest], quat_rotate(quat_conj(rest.rotations[0, chest]), ahead["chest"]))
    for side in SIDES:
        if f"{side}_clavicle" in body.joints:
            c = body.joint(f"{side}_clavicle")
            out[f"{side}_clavicle"] = f"{side}_clavicle", _unit(quat_rotate(quat_conj(rotations[:, c]), forward).mean(0))
    return out


def _folded(rest, body, limb):
    """Whether a rest pose (``WorldPose`` of one frame) folds ``limb`` off the ways a model
    stands (a T-pose, arms down): a thigh not hanging from the pelvis (Bandai's left one runs up
    along the spine), an upper arm raised along the chest's bone (Bandai's left one)."""
    side, part = limb.split("_")
    p = rest.positions[0]
    upper, lower, segment, most = ("hip", "knee", "pelvis", -0.5) if part == "leg" else ("shoulder", "elbow", "chest", 0.5)
    bone = _unit(p[body.joint(f"{side}_{lower}")] - p[body.joint(f"{side}_{upper}")])
    return bool(bone @ _unit(p[_bone_child(body, segment)] - p[body.joint(segment)]) > most)


def _relations(src_body, dst_body, ref_s, ref_d, rests_agree, src_rest, dst_rest, twists):
    """``(source_of (J,), offsets (J, 4), same_pose)``: per target joint the source joint it
    follows (-1: none) and the constant turn ``O`` with ``W_target = W_source O`` between the
    reference poses ``ref_s``, ``ref_d`` (one-frame ``WorldPose``; see the module docstring), and
    the (source, target) pairs whose rest poses agree (``rests_agree``: the body axes do).
    twists: the (source, target) ``_twist_axes``, given where either rest pose folds a limb
    (``_folded``: its joints' frames then say nothing of their twist): the limbs' joints are
    squared against their knee's or elbow's axis, the clavicles against the chest's forward axis
    as their clips carry it, wherever both clips give one."""
    ssk, tsk = src_body.skeleton, dst_body.skeleton
    by_twist = {}  # role -> the (source, target) axes in the reference poses, world
    for part in set(twists[0]) & set(twists[1]) if twists else ():
        (role, a), (_, b) = twists[0][part], twists[1][part]
        axes = [quat_rotate(ref.rotations[0, who.joint(role)], v) for ref, who, v in ((ref_s, src_body, a), (ref_d, dst_body, b))]
        side, limb = part.split("_")
        for r in LIMB_JOINTS.get(limb, (limb,)):
            by_twist[f"{side}_{r}"] = axes
    segments = {k: (_frame(ref_s.positions, src_body, k)[0], _frame(ref_d.positions, dst_body, k)[0]) for k in ("pelvis", "chest")}
    role_of = {k: r for r, k in dst_body.joints.items()}
    upper = np.zeros(tsk.n_joints, bool)  # the chest and what hangs from it (the head, the arms) turn with the chest's axes
    for j, p in enumerate(tsk.parents):
        upper[j] = j == dst_body.joint("chest") or (p >= 0 and upper[p])
    source_of = np.full(tsk.n_joints, -1, np.int64)
    offsets = np.tile([1.0, 0.0, 0.0, 0.0], (tsk.n_joints, 1))
    pairs = sorted(_pairs(src_body, dst_body), key=lambda pair: pair[1])  # ancestors first
    ends = [(_child(ssk, s, src_body), _child(tsk, d, dst_body)) for s, d, _ in pairs]
    s_all, d_all = (np.array([p[i] for p in pairs], np.int64).reshape(-1) for i in (0, 1))
    source_of[d_all] = s_all
    boned = np.array([None not in e for e in ends], bool).reshape(-1)
    s, d = s_all[boned], d_all[boned]  # the pairs with a bone each side: their anatomical frames (B, 2, 3, 3) ...
    sc, dc = (np.array([e[i] for e, b in zip(ends, boned) if b], np.int64).reshape(-1) for i in (0, 1))
    bones = np.stack([ref_s.positions[0, sc] - ref_s.positions[0, s], ref_d.positions[0, dc] - ref_d.positions[0, d]], axis=1)
    body = np.array([segments["chest" if upper[j] else "pelvis"] for j in d]).reshape(-1, 2, 3, 3)
    near = np.abs(np.einsum("bpij,bpi->bpj", body, _unit(bones))).max(axis=1)  # (B, 3): each body axis against the bones
    preferred = np.array([p[2] for p, b in zip(pairs, boned) if b], np.int64)
    k = np.where(near[np.arange(len(d)), preferred] < 0.5, preferred, np.argmin(near, axis=1))  # (the axis to square against)
    square = body[np.arange(len(d)), :, :, k]  # (B, 2, 3)
    for i, j in enumerate(d.tolist()):
        if role_of.get(j) in by_twist:
            square[i] = by_twist[role_of[j]]
    basis = _basis(bones, square)
    frames = dict(zip(d.tolist(), basis))
    for j in d_all[~boned].tolist():  # ... the others their nearest matched ancestor's
        a = int(tsk.parents[j])
        while a >= 0 and a not in frames:
            a = int(tsk.parents[a])
        frames[j] = frames[a] if a >= 0 else np.stack(segments["pelvis"])
    rest_bones = _unit(np.stack([src_rest.positions[0, sc] - src_rest.positions[0, s], dst_rest.positions[0, dc] - dst_rest.positions[0, d]], 1))
    agree = np.zeros(len(pairs), bool)
    agree[boned] = rests_agree & (np.sum(rest_bones[:, 0] * rest_bones[:, 1], axis=1) > np.cos(np.radians(REST_AGREES_DEG)))
    same = s_all[agree], d_all[agree]  # (the rest poses' relation)
    offsets[same[1]] = quat_mul(quat_conj(src_rest.rotations[0, same[0]]), dst_rest.rotations[0, same[1]])
    s, d = s_all[~agree], d_all[~agree]
    f = np.array([frames[j] for j in d.tolist()]).reshape(-1, 2, 3, 3)
    offsets[d] = quat_mul(quat_mul(quat_conj(ref_s.rotations[0, s]), matrix_to_quat(f[:, 0] @ np.swapaxes(f[:, 1], -1, -2))),
                          ref_d.rotations[0, d])
    same_pose = list(zip(*(x.tolist() for x in same)))
    return source_of, offsets, same_pose


def _write(source, target, local, source_of):
    """The target's clip with the local rotations ``local`` (F, J, 4): a joint whose rotation is
    its source joint's, in the same Euler order, gets the source's channel values; one in the same
    order otherwise the triple nearest the source's at each frame; the rest triples continuous
    over frames. Other channels are the target's first row. Returns ``(motion, copied)``:
    ``copied`` (F, C) bool, the source's channel values taken as they were."""
    ssk, tsk = source.skeleton, target.skeleton
    channels = np.repeat(target.channels[:1], source.n_frames, axis=0)
    turning = np.flatnonzero((tsk.rot_cols >= 0).all(1))
    s = source_of[turning]
    ordered = (s >= 0) & (ssk.rot_cols[np.maximum(s, 0)] >= 0).all(1) & (ssk.rot_axes[np.maximum(s, 0)] == tsk.rot_axes[turning]).all(1)
    same = np.zeros(turning.size, bool)
    if ordered.any():
        src_local = source.local_rotations[:, s[ordered]]
        same[ordered] = (1.0 - np.abs(np.einsum("nki,nki->nk", src_local, local[:, turning[ordered]])) < SAME).all(0)
        channels[:, tsk.rot_cols[turning[ordered]]] = source.channels[:, ssk.rot_cols[s[ordered]]]
    changed = np.zeros(local.shape[:2], bool)
    changed[:, turning[ordered & ~same]] = True
    write_nearest_euler(channels, np.ascontiguousarray(local), changed, tsk.rot_cols, tsk.rot_axes)
    out = target.with_channels(channels)
    rest = turning[~ordered]
    copied = np.zeros(channels.shape, bool)
    copied[:, tsk.rot_cols[turning[ordered & same]].ravel()] = True
    if rest.size:
        out = write_rotations(out, np.arange(out.n_frames), rest, np.ascontiguousarray(local[:, rest]))
    return out, copied


def tidy(motion, leg, columns=slice(None)):
    """``motion``'s channels ``columns`` as a capture writes them: rotations to ``ANGLE_DECIMALS``
    decimals of a degree, positions to the power of ten under ``POSITION_SHARE`` of the leg ``leg``
    (its units), so their shortest text is short (a computed angle carries 16 digits of rounding
    noise: ``0.02650000000000002``, ``-8.18e-68``); (F, C) or (F, K)."""
    sk = motion.skeleton
    decimals = np.full(motion.channels.shape[1], int(np.ceil(-np.log10(POSITION_SHARE * leg))))
    decimals[sk.rot_cols[sk.rot_cols >= 0]] = ANGLE_DECIMALS
    scale = 10.0 ** decimals[columns]
    return np.round(motion.channels[:, columns] * scale) / scale + 0.0  # (+ 0.0: no negative zero)


def _cone(body, rest, top, bottom):
    """The half-angle (radians) of the directions from ``top`` in which a span can put ``bottom``
    where its first free joint's bone from ``top`` (turning with ``top``) is longer than the free
    chain's rest span from there (Bandai's spine: 15.7 cm to its Spine, 9.0 on to its Chest, 34.9
    degrees about that bone); None where every direction can be reached (CMU's LowerBack at its
    Hips). ``rest``: the skeleton's rest positions (J, 3)."""
    chain = body.path(top, bottom)
    if chain.size < 3:
        return None
    reach, lever = (np.linalg.norm(rest[chain[a]] - rest[chain[b]]) for a, b in ((-1, 1), (1, 0)))
    return float(np.arcsin(reach / lever)) if lever > reach else None


def _into_cone(ray, axis, half, inverse=False):
    """Unit directions ``ray`` (F, 3) drawn into a reachable cone about ``axis`` (F, 3; ``half``:
    its half-angle, ``_cone``, None: no cone) or, ``inverse``, out of it again: within
    ``CONE_KNEE`` of the half-angle as they are, beyond that at ``knee + m (1 - exp(-(angle -
    knee) / m))`` from the axis, ``m`` the rest of the half-angle. Every direction then has one
    the span reaches, and a source's cone drawn out gives back what a target's drew in: a round
    trip comes home (CMU-max's spine leans 42 degrees off Bandai's bone, 34.9 reachable, as the
    clip starts and stops)."""
    if half is None:
        return ray
    knee = CONE_KNEE * half
    cos = np.clip(np.sum(ray * axis, axis=1), -1.0, 1.0)
    angle = np.arccos(cos)
    far = angle > knee
    if not far.any():
        return ray
    m = half - knee
    if inverse:
        new = np.minimum(knee - m * np.log1p(-(np.minimum(angle, half * (1 - 1e-12)) - knee) / m), np.pi)
    else:
        new = knee - m * np.expm1(-(angle - knee) / m)
    side = _unit(ray - cos[:, None] * axis)
    out = ray.copy()
    out[far] = (np.cos(new)[:, None] * axis + np.sin(new)[:, None] * side)[far]
    return out


def _match_span(motion, src, src_body, dst_body, rests, top, bottom, world, source_of, capture, start):
    """Where the joints between ``top`` and ``bottom`` (the spine, the neck) all lack a
    counterpart, bend them with FABRIK so that ``bottom`` lies from ``top`` in the source's
    direction (drawn out of the source's reachable cone and into the target's, ``_into_cone``),
    at the free chain's span from its first joint (whose bone from ``top`` turns with ``top``)
    that the target skeleton's own ``capture`` has for the span's turn (``_captured_reach``),
    then give ``bottom`` back its world rotation (``world``: (N, J, 4) the target's): the chest
    (head) points from the pelvis (chest) as the source's does, however the segments between are
    split, and a round trip through a skeleton with another split comes home. Every matched joint
    keeps its source joint's orientation. rests: the (target, source) rest poses (``WorldPose``);
    start: the source's first frame past its reference pose."""
    chain = dst_body.path(top, bottom)
    if chain.size < 3 or (source_of[chain[1:-1]] >= 0).any():
        return motion
    p, s = src.positions, src_body.path(top, bottom)
    ray = _into_cone(_unit(p[:, s[-1]] - p[:, s[0]]), _unit(p[:, s[min(1, s.size - 1)]] - p[:, s[0]]),
                     _cone(src_body, rests[1].positions[0], top, bottom), inverse=True)
    rest = rests[0].positions[0]
    span = np.linalg.norm(rest[chain[-1]] - rest[chain[1]])  # the free chain's rest span
    reach = _captured_reach(capture, chain, world, span, start)
    pose = motion.fk(joints=[int(chain[1])])
    base, pivot = pose.positions[:, -2], pose.positions[:, -1]  # top, and the free chain's fixed first joint
    ray = _into_cone(ray, _unit(pivot - base), _cone(dst_body, rest, top, bottom))
    along = np.sum((pivot - base) * ray, axis=1)
    gap = reach**2 - np.sum((pivot - base) ** 2, axis=1) + along**2  # > 0 where the ray meets that sphere
    goal = base + ray * (along + np.sqrt(np.maximum(gap, 0.0)))[:, None]
    motion, _ = solve_chain(motion, int(chain[-1]), goal, int(chain[1]), tolerance=1e-6 * span,
                            pole="capture" if chain.size == 4 else None)  # (two free joints: bent as composed, not flipping)
    parent = motion.fk(joints=[int(chain[-2])])
    local = quat_mul(quat_conj(parent.rotations[:, -1]), world[:, chain[-1]])
    return write_rotations(motion, np.arange(motion.n_frames), chain[-1:], np.ascontiguousarray(local[:, None]))


def _span_turns(rotations, chain):
    """(F, 4): the turn from ``chain[0]`` to ``chain[-1]`` (world rotations ``rotations`` (F, J,
    4)) as a rotation vector, and a column of ones (an affine fit's)."""
    v = _rotvec(quat_mul(quat_conj(rotations[:, chain[0]]), rotations[:, chain[-1]]))
    return np.c_[v, np.ones(len(v))]


def _capture(motion, body):
    """The ``_Capture`` of the target clip ``motion`` read as the ``Humanoid`` ``body``: the one
    made for a clip of the same skeleton, channels, frame time and mapping where this process
    keeps it (the last ``CAPTURES_KEPT``), so retargeting a folder onto one target measures it once."""
    sk, digest = motion.skeleton, hashlib.sha256()  # (SHA-256 runs at ~1.4 GB/s here: 0.3 ms for CMU's walk)
    for a in (sk.parents, sk.offsets, sk.end_site, sk.channel_start, sk.channel_count, sk.pos_cols, sk.rot_cols,
              sk.rot_axes, motion.channels):
        digest.update(np.ascontiguousarray(a))
    digest.update(repr((sk.names, motion.frame_time, sorted(body.joints.items()))).encode())
    key = digest.digest()
    with _CAPTURES_LOCK:  # (a threaded Dask worker retargets in threads of one process)
        capture = _CAPTURES.pop(key, None) or _Capture(motion, body)
        _CAPTURES[key] = capture
        while len(_CAPTURES) > CAPTURES_KEPT:
            _CAPTURES.popitem(last=False)
    return capture


_CAPTURES: OrderedDict[bytes, "_Capture"] = OrderedDict()
_CAPTURES_LOCK = threading.Lock()


class _Capture:
    """The target skeleton's own capture (a ``Motion``, its first row the target's reference pose)
    as the retarget reads it through ``body`` (its ``Humanoid``), each measure taken once:
    ``usable`` (more than ``BEND_FRAMES`` frames), ``whole`` its FK (``WorldPose``), of its frames
    past a reference pose ``pose`` (the same rows) and ``local`` rotations (F, J, 4); ``first``:
    its first row's ``WorldPose``; ``rest``: the skeleton's rest pose; ``up``: the axis it stands
    along; ``twist_axes``, ``levels``, and the fits of its free spans (``bend_fit``, ``reach_fit``)."""

    def __init__(self, motion, body):
        self.motion, self.body = motion, body
        self.usable = motion.n_frames > BEND_FRAMES
        self._fits = {}

    @cached_property
    def start(self):
        return 1 if reference_pose(self.motion) else 0

    @cached_property
    def whole(self):
        return self.motion.fk()

    def _rows(self, rows):
        w = self.whole
        return WorldPose(w.positions[rows], w.rotations[rows], w.joints, w.frames[rows] - w.frames[rows][:1], w.names)

    @cached_property
    def pose(self):
        return self._rows(slice(self.start, None))

    @cached_property
    def local(self):
        return self.motion[self.start:].local_rotations

    @cached_property
    def first(self):
        return self._rows(slice(0, 1))

    @cached_property
    def rest(self):
        return _rest(self.motion)

    @cached_property
    def up(self):
        return detect_up(self.body, self.whole.positions)

    @cached_property
    def twist_axes(self):
        return _twist_axes(self.body, self.whole, self.start, self.rest)

    @cached_property
    def levels(self):
        """``(where its soles rest in its contacts, its floor)`` (``_contact_level``, ``_floor_level``)
        along ``up``; one frame: both where that pose has its lower foot's lowest sole."""
        if self.motion.n_frames > 1:
            soles, stances = _stances(self.body, self.whole.positions, self.up, self.motion.frame_time)
            return _contact_level(soles, stances), _floor_level(soles)
        return (_floor_level(_soles(self.body, self.whole.positions, self.up)),) * 2

    def bend_fit(self, chain, free):
        """``(fit (4, 3K), tree, residuals (M, 3K))`` of the free joints ``free`` (K,) of ``chain``
        over the frames past a reference pose (``_bend_as_captured``): the affine fit of their
        rotation vectors to the span's turn (``_span_turns``), a ``cKDTree`` of the frames' turns
        and tilts (``_tilts``), and what the fit leaves of each frame's rotation vectors."""
        key = ("bend", chain.tobytes(), free.tobytes())
        if key not in self._fits:
            own = self.pose.rotations
            turns = _span_turns(own, chain)
            bends = _rotvec(self.local[:, free]).reshape(len(own), -1)
            fit = np.linalg.lstsq(turns, bends, rcond=None)[0]
            self._fits[key] = fit, cKDTree(_tilts(own, turns, chain, self.up)), bends - turns @ fit
        return self._fits[key]

    def reach_fit(self, chain):
        """``(fit (10,), turns' least (4,), most (4,), bones, first)`` of the free ``chain``'s span
        from ``chain[1]`` to ``chain[-1]`` over the frames past a reference pose (``_captured_reach``):
        the quadratic fit of its length to the span's turn, the range of those turns, the length
        of the chain's bones below ``chain[1]``, and the span in the first row."""
        key = ("reach", chain.tobytes())
        if key not in self._fits:
            p = self.pose.positions
            turns = _span_turns(self.pose.rotations, chain)
            fit = np.linalg.lstsq(_quadratic(turns), np.linalg.norm(p[:, chain[-1]] - p[:, chain[1]], axis=1), rcond=None)[0]
            first = self.first.positions[0]
            self._fits[key] = (fit, turns.min(0), turns.max(0), np.linalg.norm(self.motion.skeleton.offsets[chain[2:]], axis=1).sum(),
                               np.linalg.norm(first[chain[-1]] - first[chain[1]]))
        return self._fits[key]


def _quadratic(v):
    """(N, 10) the features of a quadratic fit over ``v`` (N, 4) (a rotation vector and a column of ones)."""
    i, j = np.triu_indices(3)
    return np.c_[v, v[:, i] * v[:, j]]


def _captured_reach(capture, chain, world, span, start):
    """(N,) the distance from ``chain[1]`` to ``chain[-1]`` (a free chain of two or more joints,
    the spine or neck) that the target skeleton's own ``capture`` has for the span's turn of each
    frame (``world``: (N, J, 4) world rotations): a quadratic fit of the turn's rotation vector
    over its frames (past a reference pose), read within the range of their turns and the chain's
    length (a still capture, the pybvh rig's, gives its own span); frames before ``start``
    (the source's reference pose) the capture's first row's. CMU-max's neck shortens up to 2.2 %
    of its rest span as it bends, its spine 0.8 %. ``span`` (the rest span) where the chain has
    one free joint (its span is its bone) or the capture fewer than ``BEND_FRAMES`` frames."""
    if chain.size < 4 or not capture.usable:
        return span
    fit, least, most, bones, first = capture.reach_fit(chain)
    within = np.clip(_span_turns(world, chain), least, most)  # (a fit read past its frames' turns is a guess)
    reach = np.clip(_quadratic(within) @ fit, 0.0, bones)
    reach[:start] = first
    return reach


def _rigid(body, pose, top, bottom):
    """Whether ``bottom`` keeps its place in ``top``'s frame over the clip (``pose``: its full
    ``WorldPose``), as PyMO's chest on its hips and Bandai's thighs on theirs: no joint between
    moves it."""
    j, k = body.joint(top), body.joint(bottom)
    span = quat_rotate(quat_conj(pose.rotations[:, j]), pose.positions[:, k] - pose.positions[:, j])
    return bool(np.ptp(span, axis=0).max() <= RIGID * max(float(np.linalg.norm(span[0])), 1e-300))


def _rotvec(q):
    """(..., 3) rotation vectors of unit quaternions ``q`` (..., 4), the short way round."""
    q = np.where(q[..., :1] < 0.0, -q, q)
    sin = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    return q[..., 1:] * np.where(sin > 1e-12, 2.0 * np.arctan2(sin, q[..., :1]) / np.maximum(sin, 1e-300), 2.0)


def _bend_as_captured(motion, capture, dst_body, top, bottom, world, source_of, start):
    """Where the joints between ``top`` and ``bottom`` (the spine, the neck, pelvis to hip) all lack a
    counterpart and the source's span between them is rigid, bend them as the target skeleton's
    own ``capture`` does for the span's turn: over its frames (past a reference pose, at least
    ``BEND_FRAMES``) each joint's rotation vector fitted as an affine function of the span's
    turn's (``top`` to ``bottom``, world rotations ``world`` (N, J, 4)), and what that leaves
    carried from the capture's frames nearest in the span's turn and ``top``'s tilt from its up axis
    (``_nearby``), ``bottom`` then given back its world rotation; the source's frames before
    ``start`` (its reference pose) take the capture's first row (the target's reference pose).
    CMU's walk flexes its lower back 14 degrees and straightens above, the chest turning little:
    spread along the spine, that bend is lost on a round trip through PyMO's skeleton (its chest
    fixed to its hips), fitted it comes home; CMU-max's spine leans and bends as its chest turns
    and its pelvis tilts (the affine fit alone 6.8 degrees off, its chest 0.5 units). Returns
    ``motion`` as it is where the capture is too short."""
    chain = dst_body.path(top, bottom)
    sk = motion.skeleton
    free = chain[1:-1][(sk.rot_cols[chain[1:-1]] >= 0).all(1)]
    if chain.size < 3 or (source_of[chain[1:-1]] >= 0).any() or not free.size or not capture.usable:
        return motion
    turns = _span_turns(world, chain)
    fit, tree, residuals = capture.bend_fit(chain, free)
    vectors = turns @ fit + _nearby(_tilts(world, turns, chain, capture.up), tree, residuals)
    bend = Rotation.from_rotvec(vectors.reshape(-1, 3)).as_quat(scalar_first=True).reshape(len(world), free.size, 4)
    bend[:start] = capture.motion[:1].local_rotations[:, free]
    above = world[:, chain[0]]
    for k in range(free.size):
        above = quat_mul(above, bend[:, k])
    last = quat_mul(quat_conj(above), world[:, chain[-1]])
    local = np.ascontiguousarray(np.concatenate([bend, last[:, None]], axis=1))
    return write_rotations(motion, np.arange(motion.n_frames), np.r_[free, chain[-1]], local)


def _tilts(rotations, turns, chain, up):
    """(F, 6) the span's turn ``turns`` (``_span_turns``) and the tilt of its top joint
    ``chain[0]`` (world rotations ``rotations`` (F, J, 4)): the up axis in its frame."""
    return np.c_[turns[:, :3], quat_rotate(quat_conj(rotations[:, chain[0]]), up.vector[None])]


def _nearby(query, tree, values):
    """(N, K) ``values`` (M, K) of a capture's frames at the features of ``tree`` (a ``cKDTree`` of
    M points in D) carried to the features ``query`` (N, D): at each query a local linear fit over the ``NEAR_FRAMES`` nearest
    frames within four ``NEAR_WIDTH`` of it, weighted by a Gaussian of that width and ridged
    towards 0, read within the range of those frames' values (a fit over frames strung along one
    path through the features is free across it), a query within about ``NEAR_MET`` of a capture
    frame that frame's very value: a query on a capture frame gets its value, one near none 0,
    and the result changes continuously in between."""
    data = tree.data
    near, at = tree.query(query, k=min(NEAR_FRAMES, len(data)), distance_upper_bound=4.0 * NEAR_WIDTH)
    out = np.empty((len(query), values.shape[1]))
    local_linear(out, np.ascontiguousarray(query), np.ascontiguousarray(data), np.ascontiguousarray(values),
                 np.ascontiguousarray(near.reshape(len(query), -1)), np.ascontiguousarray(at.reshape(len(query), -1)),
                 NEAR_WIDTH, NEAR_RIDGE)
    met = np.exp(-(near.reshape(len(query), -1)[:, 0] / NEAR_MET) ** 2)[:, None]  # (none found: inf, 0)
    nearest = values[np.minimum(at.reshape(len(query), -1)[:, 0], len(data) - 1)]
    return out + met * (nearest - out)  # (a capture frame met again, as on a round trip, gets its own value)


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


def _leg(body, positions):
    return sum(np.linalg.norm(np.diff(positions[0, body.path(f"{s}_hip", f"{s}_ankle")], axis=0), axis=1).sum()
               for s in SIDES) / 2


def _soles(body, positions, up):
    """``{foot: (F,) heights}`` of each foot's lowest sole point along ``up`` in ``positions``
    (F, J, 3) (``mocap.edit.feet.lowest_sole``: End Sites included; a foot without a toe by its
    ankle's rest height), in the clip's own units."""
    rests = sole_rests(body, FEET, positions, up, leg_length(body, positions))
    return {f: lowest_sole(positions, foot_joints(body, f), rests[f], up) for f in FEET}


def _stances(body, positions, up, frame_time):
    """``(soles, stances)`` of ``positions`` (F, J, 3): ``_soles``, and ``{foot: (F,) bool}`` the
    frames where a foot stands as a viewer sees it: one of its sole points (``foot_joints`` less
    their ``sole_rests``) still (slower than ``SPEED_FRACTION`` leg lengths per second across the
    ground) and at most ``HEIGHT_FRACTION`` of the leg over the level the foot rests at, the median
    of its lowest sole over the frames one of its points is still. Not the clip's lowest frames:
    CMU-max's kneeling toe, 0.08-0.1 leg under every flat step, sets no level for the steps."""
    leg = leg_length(body, positions)
    rests = sole_rests(body, FEET, positions, up, leg)
    soles, stances = {}, {}
    for f in FEET:
        joints = foot_joints(body, f)
        h = up.height(positions[:, joints]) - rests[f]  # (F, K)
        still = horizontal_speed(positions[:, joints], up, frame_time) < SPEED_FRACTION * leg
        soles[f] = h.min(1)
        level = median(soles[f][still.any(1)] if still.any() else soles[f])
        stances[f] = (still & (h <= level + HEIGHT_FRACTION * leg)).any(1)
    return soles, stances


def _contacts(body, positions, up, frame_time):
    """``{foot: (F,) bool}`` frames where a foot's ankle or toe is down (``point_contacts``)."""
    leg = leg_length(body, positions)
    return {f: np.any([point_contacts(positions[:, j], up, frame_time, leg) for j in foot_joints(body, f)[:2]], axis=0)
            for f in FEET}


def _contact_level(soles, contacts):
    """The height the soles ``soles`` rest at in ``contacts`` (``_soles``, ``_stances``): the
    mean over the feet of each one's median in its contact frames (its 2nd percentile over all
    frames where it has none)."""
    return float(np.mean([np.median(h[c]) if c.any() else percentile(h, 2) for h, c in
                          ((soles[f], contacts[f]) for f in FEET)]))


def _floor_level(soles):
    """The floor under the soles ``soles`` (``_soles``): the 2nd percentile of the lower one's heights."""
    return float(percentile(np.minimum(*soles.values()), 2))


def _place_pelvis(motion, capture, src, src_body, dst_body, rest, src_rest, up, frame_time, pelvis_scale=None):
    """Move the target's pelvis along the source's path scaled about the source's floor by the
    ratio of leg lengths, then along ``up`` so that its soles rest where the target skeleton's
    own capture ``capture`` (``_Capture``) has them in contact (``_contact_level`` of each over its own
    ``_stances``: Bandai's toe joints, the lowest points of its feet, stand about 4 cm over its
    floor in contact, CMU's End Sites about 2 % of the leg up; the result's own contacts, not the
    source's frames, so that a round trip's two lifts cancel wherever the frames differ), or for
    a target of one frame (a pose, a T-pose) where that pose has its lower foot's lowest sole (and
    a result of one frame is measured so: a pose's other foot may be in the air); with no
    ``capture`` (a scaled copy), its floor on the source's (``_floor_level``).
    pelvis_scale: ``{horizontal, vertical}`` (``mocap.retarget_settings``): the path's travel
    from its first frame and its rise and fall about its median height scaled by these first.
    Returns ``(motion, ratio, place, levels)``: ``place`` maps source positions (F, 3) as the
    pelvis's path was mapped; ``levels`` ``(the source's floor, where the target should stand,
    a function measuring where a pose (F, J, 3) of it stands, the target's floor)``."""
    ratio = _leg(dst_body, rest.positions) / _leg(src_body, src_rest.positions)
    floor = _floor_level(_soles(src_body, src.positions, up))
    if capture is None:
        stands = under = floor

        def level(positions):
            return _floor_level(_soles(dst_body, positions, up))
    else:
        stands, under = capture.levels

        def level(positions):  # (a pose of one frame stands on its lower foot, as a target of one frame does)
            if len(positions) == 1:
                return _floor_level(_soles(dst_body, positions, up))
            return _contact_level(*_stances(dst_body, positions, up, frame_time))
    now = motion.fk(only="positions").positions
    base = floor * up.vector
    path = src.positions[:, src_body.joint("pelvis")]
    shift = 0.0 if pelvis_scale in (None, {"horizontal": 1.0, "vertical": 1.0}) else ratio * (_scaled_path(path, up, pelvis_scale) - path)
    delta = base + (path - base) * ratio + shift - now[:, dst_body.joint("pelvis")]
    lift = (stands - level(now + delta[:, None])) * up.vector  # (the feet move with it)
    return (_move(motion, dst_body, delta + lift), ratio, lambda p: base + (p - base) * ratio + shift + lift,
            (floor, stands, level, under))


def _scaled_path(path, up, scale):
    """The pelvis's path ``path`` (F, 3) with its travel from the first frame scaled by
    ``scale["horizontal"]`` and its rise and fall about its median height by ``scale["vertical"]``."""
    height = path @ up.vector
    flat = path - height[:, None] * up.vector
    mid = np.median(height)
    return (flat[:1] + (flat - flat[:1]) * scale["horizontal"]) + (mid + (height - mid) * scale["vertical"])[:, None] * up.vector


def _turned(motion, turn):
    """The clip with its world turned by ``turn`` (4,) about the origin: each ROOT's rotation and
    position channels (three of each, else ``ValueError``)."""
    sk = motion.skeleton
    roots = np.flatnonzero(sk.parents < 0)
    if (sk.rot_cols[roots] < 0).any() or (sk.pos_cols[roots] < 0).any():
        raise ValueError("the source stands along another axis than the target's captures, and its root has not the three "
                         "position and three rotation channels that would turn it")
    out = write_rotations(motion, np.arange(motion.n_frames), roots, quat_mul(turn, motion.local_rotations[:, roots]))
    cols = sk.pos_cols[roots]
    out.channels[:, cols] = quat_rotate(turn, motion.channels[:, cols])
    return out


def _move(motion, body, delta):
    """The motion with its pelvis moved by ``delta`` (F, 3) world units (through the position
    channels of the pelvis or its nearest ancestor that has them)."""
    j = body.translating_joint()
    if j < 0:
        raise ValueError("the target's pelvis has no position channels to travel with")
    sk = motion.skeleton
    p = sk.parents[j]
    if p >= 0:
        delta = quat_rotate(quat_conj(motion.fk(joints=[int(p)]).rotations[:, -1]), delta)
    channels = motion.channels.copy()
    channels[:, sk.pos_cols[j]] += delta
    return motion.with_channels(channels)


def joint_angle_differences(source, result, pairs, names):
    """``{names[target joint]: degrees}`` the largest turn over frames between each pair's local
    rotations (source joint, target joint)."""
    if not pairs:
        return {}
    s, d = (np.array(c) for c in zip(*pairs))
    keep = (source.skeleton.rot_cols[s] >= 0).all(1) & (result.skeleton.rot_cols[d] >= 0).all(1)
    s, d = s[keep], d[keep]
    cs, cd = source.channels[:, source.skeleton.rot_cols[s]], result.channels[:, result.skeleton.rot_cols[d]]
    turned = ~((source.skeleton.rot_axes[s] == result.skeleton.rot_axes[d]).all(1) & (cs == cd).all((0, 2)))
    qs, qd = np.empty((source.n_frames, turned.sum(), 4)), np.empty((result.n_frames, turned.sum(), 4))
    euler_to_quat(qs, np.deg2rad(cs[:, turned]), source.skeleton.rot_axes[s[turned]])
    euler_to_quat(qd, np.deg2rad(cd[:, turned]), result.skeleton.rot_axes[d[turned]])
    turn = np.zeros(d.size)  # (the same channels: no turn)
    turn[turned] = 2.0 * np.degrees(np.arccos(np.clip(np.abs((qs * qd).sum(-1)), 0.0, 1.0))).max(0, initial=0.0)
    return {names[j]: float(t) for j, t in zip(d, turn)}


def bone_direction_errors(a, b, roles, src_body, dst_body):
    """``{role: degrees}`` the largest angle over frames between each limb bone's world
    direction in ``a`` (the source) and ``b`` (the result), full ``WorldPose``s; the trunk's
    joints have no single bone."""
    bones = {r: (_bone_child(src_body, r), _bone_child(dst_body, r)) for r in roles if r.rpartition("_")[2] in LIMB_BONES}
    bones = {r: c for r, c in bones.items() if None not in c}
    ends = [np.array([[src_body.joint(r), sc] for r, (sc, _) in bones.items()], np.int64).reshape(-1, 2),
            np.array([[dst_body.joint(r), dc] for r, (_, dc) in bones.items()], np.int64).reshape(-1, 2)]
    gap = np.empty(len(bones))
    direction_gaps(gap, a.positions, b.positions, *ends)
    return {r: float(g) for r, g in zip(bones, np.degrees(gap))}


def orientation_errors(src, result, source_of, names, reference):
    """``{names[target joint]: degrees}`` per matched target joint, the largest angle over frames
    between its world turn from the ``reference`` frame and its source joint's (``src``,
    ``result``: full ``WorldPose`` of source and result)."""
    joints = np.flatnonzero(source_of >= 0)
    if not joints.size:
        return {}

    gap = np.empty(joints.size)
    turn_gaps(gap, src.rotations, result.rotations, source_of[joints], joints, reference)
    return {names[j]: float(e) for j, e in zip(joints, np.degrees(gap))}
