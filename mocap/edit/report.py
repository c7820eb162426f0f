"""The quality report of an edit: what the solver was asked, what it wrote, and what it kept.

Everything is measured on the written motion (FK of its channels), against the source's own:
residuals to the blended targets, foot skate at the pivot (the slower of heel and toe), the
largest bone-length change, joint limits and hinges, and continuity as each edited joint's peak
angular acceleration against the source's robust peak (its 99.5th percentile, a reference pose
in frame 0 left out), and the pelvis's travel speed and acceleration against the source's
(``mocap.edit.speed.Travel``). ``unmet`` lists what was asked and not done: ``mocap edit --strict`` exits 1
on it.
"""

import json

import numpy as np

from mocap.arrays import norms
from mocap.anatomy import SLACK_DEG
from mocap.edit import collide
from mocap.edit.contacts import spans
from mocap.edit.feet import DIP_DEG, clearance, dip_width
from mocap.edit.limb import BENT
from mocap.edit.look import chest_frames, head_angles
from mocap.edit.pose import consecutive
from mocap.edit.speed import SNAP, SNAP_MIN, TRAVEL_RATIO
from mocap.edit.tasks import LookAt, Reach, ease_frames, window
from mocap.kernels import measures, pose as pose_kernels
from mocap.up_axis import ACROSS

SKATE_SPEED = 0.25  # leg lengths per second: a contact frame sliding faster skates (20 cm/s for an 80 cm leg)
ROBUST = 99.5  # percentile: a source's robust peak
LOOKED = 0.5  # degrees: a look-at this close to its target reached it
HEAD_YAW_DEG = 90.0  # the head turned further than this from the chest is beyond a neck ...
HEAD_STEP_DEG = 20.0  # ... and turning more than this in one frame (relative to the chest) snaps
REACHABLE = 0.9  # of a reach's held frames: met at its goal in this many, it moved to a pose it could reach
HELD_OFF = 0.01  # of the leg: a reach met where its goal was moved, held farther than this from its target, is unmet
OFF_FLOOR = 0.02  # of the leg: a sole farther than this under the floor asked for, or a contact never nearer it, is off it
EXTRA_DIPS = 1  # sharp knee dips an edit may add to a knee's own in the source
_KNEES = np.array([1, 3])  # the legs among ``EditState.limbs`` (left arm, left leg, right arm, right leg)
_HINGES = [f"{side}_{joint}" for side in ("left", "right") for joint in ("elbow", "knee")]  # (``EditState.limbs``' middle joints)
_ACROSS = [np.array(a, np.int64) for a in ACROSS]
_NO_FRAMES, _NO_VECTORS = np.zeros(0, np.int64), np.zeros((0, 3))


def to_json(report):
    """The report as JSON text (its per-frame arrays as lists)."""
    return json.dumps(report, indent=1, default=lambda a: a.tolist())


def _continuity(s, edited, joints, local, rewritten, touched, timed):
    """Per edited joint (``joints`` (K,), their local rotations ``local`` (F, K, 4) in the written
    motion ``edited``, ``rewritten`` (F, K) where they differ from the source's): its peak angular
    speed and acceleration in the frames the edit touched,
    against the source's robust peaks (``ROBUST``th percentile), and its jitter: the mean angular
    acceleration there against the source's in the same frames; and the frames each snaps
    (``SourceSpeeds.snap``; ``timed``: the windows of reachable timed moves)."""
    (w_src, a_src), skip = s.speeds.rates(joints), s.speeds.skip
    w_new, a_new = np.empty_like(w_src), np.empty_like(a_src)
    measures.written_rates(w_new, a_new, local, rewritten, w_src, a_src, float(edited.frame_time))
    robust_w, robust_a = np.zeros(len(joints)), np.zeros(len(joints))
    for r, robust in ((w_src, robust_w), (a_src, robust_a)):
        if r.shape[0] > skip:
            measures.top_percentiles(robust, r, skip, ROBUST)
    peaks, fast = np.empty((4, len(joints))), np.empty(w_new.shape, bool)  # (the steps out of a reference pose left out)
    measures.continuity(peaks, fast, w_new, a_new, a_src, s.speeds.snap(joints, local, timed), touched, skip)
    peak_w, peak_a, mean_new, mean_src = peaks.tolist()
    degrees = np.degrees([peaks[0], robust_w, peaks[1], robust_a]).tolist()
    point, names = s.points, s.body.skeleton.names
    joints = joints.tolist()
    out = {}
    for k, j in enumerate(joints):
        a, robust = peak_a[k], float(robust_a[k])
        out[point[j]] = {"joint": names[j], "peak_speed_deg_s": degrees[0][k], "source_robust_speed_deg_s": degrees[1][k],
                         "peak_acceleration_deg_s2": degrees[2][k], "source_robust_acceleration_deg_s2": degrees[3][k],
                         "acceleration_ratio": a / robust if robust > 0 else 0.0 if a == 0 else np.inf,
                         "jitter_ratio": mean_new[k] / mean_src[k] if mean_src[k] > 0 else 1.0}
    snapped = fast.any(0).tolist()  # (fast (F - 1, K): the steps into f + 1)
    return out, {point[j]: (spans(fast[:, k]) + 1).tolist() for k, j in enumerate(joints) if snapped[k]}


def _frame_ranges(frames):
    """``[[start, stop), ...]`` of the runs in ascending ``frames`` (N,)."""
    mask = np.zeros(int(frames[-1]) + 1 if frames.size else 0, bool)
    mask[frames] = True
    return spans(mask).tolist()


def quality(s, edited):
    """The report of the edit ``s`` (a ``mocap.edit.solve.EditState``) that wrote ``edited``."""
    body, sk, up, n = s.body, s.body.skeleton, s.up, edited.n_frames
    rows, columns = np.empty(n, bool), np.empty(sk.n_channels, bool)
    measures.changed_cells(rows, columns, edited.channels, s.source.channels)
    edited_frames = rows.nonzero()[0]
    moved, bones, turned = (np.empty(sk.n_joints, bool) for _ in range(3))
    measures.edited_bones(moved, bones, turned, columns, sk.layout.rot_cols, sk.layout.parents, body.translating_joint())
    joints, bones, turned = moved.nonzero()[0], bones.nonzero()[0], turned.nonzero()[0]  # (the pelvis's translation moves on purpose)
    pos, rot, local, rewritten = _written_pose(s, edited, rows, joints)
    src = s.pose.source.positions
    report = {"mapping": body.mapping.name, "n_frames": n, "up": str(up), "leg_length": s.leg, "tolerance": s.settings.tolerance,
              "tasks": [], "unmet": []}
    if s.floor:
        report["floor"] = {k: s.floor[k] for k in ("captured", "new", "slope")}
    report["max_pelvis_drop"] = float(s.drop.max(initial=0.0))
    report["max_root_shift"] = float(norms(s.carry).max(initial=0.0))
    report["n_edited_frames"] = int(edited_frames.size)
    report["edited_joints"] = [sk.names[j] for j in joints]
    at = consecutive(edited_frames)
    report["max_bone_length_change"] = _bone_length_change(pos, src, edited_frames, turned, sk.parents)
    breaks = s.anatomy.broken(pos[at], rot[at])  # (elsewhere the source's pose, and its breaks)
    counts = np.empty((len(breaks), 2), np.int64)
    measures.new_breaks(counts, np.array(list(breaks.values())), np.array([s.source_breaks[role] for role in breaks]), edited_frames)
    report["limit_violations"] = {role: {"joint": sk.names[body.joint(role)], "edited": e, "source": c}
                                  for role, (e, c) in zip(breaks, counts.tolist())}
    broken = {r: v["edited"] for r, v in report["limit_violations"].items() if v["edited"]}
    if broken:
        report["unmet"].append(f"joint limits broken (frames): {broken}")
    report["penetration"] = {}
    for box in s.obstacles:
        depth = lambda p: collide.box_depth(np.stack([p[at][:, sk.parents[bones]], p[at][:, bones]], axis=2).reshape(-1, 2, 3),  # noqa: E731
                                            box)[0]
        report["penetration"][box.name] = {"edited": float(depth(pos).max(initial=0.0)), "source": float(depth(src).max(initial=0.0))}
    report["collisions"], unmet = collide.report(s, pos, rot)
    report["unmet"] += unmet
    for i, task in enumerate(s.tasks, 1):
        start, stop = window(task, n)
        entry = {"type": type(task).__name__, "window": [start, stop]}
        if isinstance(task, (LookAt, Reach)):
            entry["eases"] = [int(e) for e in _eases(s, task)]  # frames: in, out
        if isinstance(task, LookAt):
            entry.update(_look_entry(s, task, s.looks[id(task)], rot))
            what = "look_at"
        elif isinstance(task, Reach):
            entry.update(_reach_entry(s, task, pos, start, stop, entry["eases"]))
            what = f"reach {entry['effector']}"
        else:
            entry["feet"] = {s.points[s.feet[foot].joint]: _foot_entry(s, foot, pos) for foot in task.feet}
            entry["reached"] = min((f["reached"] for f in entry["feet"].values()), default=1.0)
            what = "plant_feet"
            report["unmet"] += [f"task {i} (plant_feet) {foot}: {f['floor']['unmet']}" for foot, f in entry["feet"].items()
                                if f.get("floor", {}).get("unmet")]
        if entry["reached"] < 1.0:
            report["unmet"].append(f"task {i} ({what}) reached in {entry['reached']:.1%} of its frames")
        elif isinstance(task, Reach) and entry["held_at_goal"] < REACHABLE and entry["max_goal_distance"] > HELD_OFF * s.leg:
            report["unmet"].append(f"task {i} ({what}) held at its target in {entry['held_at_goal']:.0%} of its held frames, up to "
                                   f"{entry['max_goal_distance'] / s.leg:.1%} of the leg from it (its goal moved off it: a box, the "
                                   "other leg, a limit)")
        report["unmet"] += [f"task {i} ({what}): {m}" for m in entry.pop("unmet", ())]
        report["tasks"].append(entry)
    reversed_, report["knee_dips"] = _hinges(s, pos, rot, edited_frames)
    report["hinge_reversals"] = int(sum(f.size for f in reversed_.values()))
    if reversed_:
        report["unmet"].append("knees or elbows bent backwards (frames): "
                               f"{ {name: _frame_ranges(f) for name, f in reversed_.items()} }")
    dipped = {k: v for k, v in report["knee_dips"].items() if len(v["edited"]) > v["source"] + EXTRA_DIPS}
    if dipped:
        report["unmet"].append(f"knees dipping sharply more often than the source's (+{EXTRA_DIPS}): " + ", ".join(
            f"{k} {len(v['edited'])} vs {v['source']} (frames {v['edited']})" for k, v in dipped.items()))
    report["travel"] = _travel_entry(s, pos)
    if report["travel"]["frames"]:
        report["unmet"].append(f"the pelvis travelling faster than its bounds (speed {report['travel']['speed_bound']:.4g}, "
                               f"acceleration {report['travel']['acceleration_bound']:.4g}: {TRAVEL_RATIO:g}x its robust peaks "
                               f"in the source, or its peaks), frames: {report['travel']['frames']}")
    if edited_frames.size and joints.size and n > 2:
        touched = np.zeros(n, bool)
        touched[edited_frames] = True
        timed = [(*window(t, n), min(e["eases"]) * s.pose.frame_time) for t, e in zip(s.tasks, report["tasks"])
                 if _reachable(s, t, e)]
        report["continuity"], snaps = _continuity(s, edited, joints, local, rewritten, touched, timed)
        report["snaps"] = snaps
        if snaps:
            report["unmet"].append(f"joints turning faster than {SNAP:g}x their own peak in the source "
                                   f"(at least {np.degrees(SNAP_MIN):.0f} deg/s), frames: {snaps}")
    return report


def _written_pose(s, edited, rows, joints):
    """``(positions (F, J, 3), rotations (F, J, 4), local (F, K, 4), rewritten (F, K))``: the written
    motion ``edited``'s world pose, by FK of its frames that differ from the source (``rows`` (F,) bool),
    elsewhere the source's own (its FK, the same numbers), and the local rotations of ``joints``
    (K,) and where those differ from the source's (``kernels.measures.written_pose``)."""
    source = s.pose.source
    pos, rot = np.empty_like(source.positions), np.empty_like(source.rotations)
    local, rewritten = np.empty((edited.n_frames, len(joints), 4)), np.empty((edited.n_frames, len(joints)), bool)
    measures.written_pose(pos, rot, local, rewritten, np.ascontiguousarray(edited.channels), np.ascontiguousarray(s.source.channels),
                          rows, source.positions, source.rotations, s.speeds.local, edited.skeleton.layout, joints)
    return pos, rot, local, rewritten


def _travel_entry(s, pos):
    """The pelvis's travel on the written positions ``pos`` (F, J, 3) against the source's
    (``mocap.edit.speed.Travel``): peaks and bounds (units/s, units/s^2) and the frames past them."""
    speed, accel, fast = s.travel.over(pos[:, s.body.joint("pelvis")])
    return {"peak_speed": speed, "source_robust_speed": s.travel.robust[0], "source_peak_speed": s.travel.peak[0],
            "speed_bound": s.travel.bounds[0], "peak_acceleration": accel, "source_robust_acceleration": s.travel.robust[1],
            "source_peak_acceleration": s.travel.peak[1], "acceleration_bound": s.travel.bounds[1],
            "frames": _frame_ranges(fast)}


def _reachable(s, task, entry):
    """Whether ``task`` (its report ``entry``) moved to a pose it then held: a reach whose goal the
    effector met in most held frames (``REACHABLE``), all the way (governed, if at all, only to ease
    longer), or a look-at met while held."""
    if isinstance(task, Reach):
        governed = entry["governed"]
        return entry["held_at_goal"] >= REACHABLE and (governed is None or governed["share_of_the_way"] >= 1.0)
    return isinstance(task, LookAt) and entry["reached"] >= 1.0


def _eases(s, task):
    """``(ease_in, ease_out)`` frames of a reach or look-at as solved: as given (``ease_frames``), or
    as the speed governor lengthened them."""
    return s.governed[id(task)][1] if id(task) in s.governed else ease_frames(task, s.pose.frame_time)


def _bone_length_change(pos, src, frames, bones, parents):
    """The largest change in length of ``bones`` (K,) between poses ``src`` and ``pos`` (F, J, 3)
    over ``frames`` (N,)."""
    return float(pose_kernels.largest_length_change(pos, src, frames, np.asarray(bones, np.int64), parents.astype(np.int64)))


def _reach_entry(s, task, pos, start, stop, eases):
    """A reach's entry over its window ``[start, stop)`` of the written positions ``pos`` (F, J, 3),
    eased in and out over ``eases`` frames (``_eases``; ``kernels.measures.reach_measures``)."""
    j = s.body.effector(task.effector)
    tol = s.tolerance(task.effector)
    residual, out, counts = np.empty(stop - start), np.empty(7), np.empty(2, np.int64)
    goal = np.ascontiguousarray(np.reshape(task.target, (-1, 3)), np.float64)  # (a point, or one a frame of the window)
    measures.reach_measures(residual, out, counts, pos, s.targets[j], goal, s.carry, _NO_VECTORS if s.lean is None else s.lean,
                            s.iterations.get(j, _NO_FRAMES), s.limited.get(j, _NO_FRAMES), j, start, stop, *eases, tol)
    (largest, reached, off, at_goal, iterations, lean, carry), (held, limited) = out.tolist(), counts.tolist()
    return {"effector": s.points[j], "joint": s.body.skeleton.names[j], "residual": residual, "tolerance": tol,
            "max_residual": largest, "reached": reached, "n_held_frames": held, "max_goal_distance": off, "held_at_goal": at_goal,
            "n_limited_frames": limited, "mean_iterations": iterations, "max_trunk_lean_deg": float(np.degrees(lean)),
            "max_pelvis_carry": carry,
            "governed": dict(zip(("share_of_the_way", "ease_frames"), s.governed[id(task)])) if id(task) in s.governed else None}


def _foot_entry(s, foot, pos):
    """A planted foot's entry on the written positions ``pos`` (F, J, 3) (``kernels.measures.foot_measures``)."""
    plan = s.feet[foot]
    j, tol = plan.joint, s.tolerance(foot)
    out, counts = np.empty(6), np.empty(6, np.int64)
    measures.foot_measures(out, counts, pos, s.targets[j], plan.weight, plan.contact, plan.heel, plan.toes, plan.speed,
                           s.limited.get(j, _NO_FRAMES), j, plan.toe, _ACROSS[s.up.axis], s.pose.frame_time, SKATE_SPEED * s.leg, tol)
    (largest, reached, *skates), (contact, heel, toe, *skating, limited) = out.tolist(), counts.tolist()
    return {"joint": s.body.skeleton.names[j], "n_contact_frames": contact, "n_heel_frames": heel, "n_toe_frames": toe,
            "contacts": spans(plan.contact).tolist(),
            **{when: {"pivot_skate": skates[2 * k], "skating_ratio": skates[2 * k + 1], "n_skating_frames": skating[k]}
               for k, when in enumerate(("skate_before", "skate_after"))},
            "tolerance": tol, "max_residual": largest, "reached": reached, "n_limited_frames": limited,
            **_floor_entry(s, foot, plan, pos)}


def _floor_entry(s, foot, plan, pos):
    """Where a foot was set down on a floor asked for: how far its sole (``mocap.edit.feet``'s
    lowest sole point, on the written motion) is from that floor over the contact frames the
    floor holds in fully (the window's edges ease it in): the deepest under it and the highest
    over it (length units), the frames more than ``OFF_FLOOR`` of the leg under it and the
    contacts whose sole never comes within that of it; ``unmet`` says so where there are any."""
    if plan.ground is None:
        return {}
    g = plan.ground
    height = clearance(s.plant_tasks[foot], s.up, pos[:, g.joints], g.rest, g.height)
    judged = plan.contact & (plan.lifted >= 1.0)
    off = OFF_FLOOR * s.leg
    sunk = judged & (height < -off)
    hovering = [[int(a), int(b)] for a, b in spans(judged) if height[a:b].min() > off]
    out = {"max_sink": -float(height[judged].min(initial=0.0)), "max_float": float(height[judged].max(initial=0.0)),
           "sunk_windows": spans(sunk).tolist(), "hovering_contacts": hovering}
    said = ([f"more than {OFF_FLOOR:.0%} of the leg under the floor asked for in {sunk.sum()} contact frames (at most "
             f"{out['max_sink']:.4g} under; frames {out['sunk_windows'][:3]})"] if sunk.any() else []) + \
           ([f"never within {OFF_FLOOR:.0%} of the leg of the floor asked for in {len(hovering)} contacts (frames "
             f"{hovering[:3]})"] if hovering else [])
    if said:
        out["unmet"] = "the sole " + "; ".join(said)
    return {"floor": out}


def _look_entry(s, task, look, rot):
    """A look-at's entry, with what it leaves ``unmet``: held frames where the neck's limits (or
    the task's ``max_angle_deg``) keep the face short of the target, and frames where the written head (``rot`` (F, J, 4))
    turns beyond ``HEAD_YAW_DEG`` of yaw from the chest (from the capture's mean head or from the
    rest pose) or more than ``HEAD_STEP_DEG`` in one frame, further than the capture there. ``reached``: the share of the other held frames
    within ``LOOKED`` of the target."""
    held = look["weights"] >= 1.0
    error = look["angle_error_deg"]
    clamped = held & (look["short_deg"] > LOOKED)
    free = held & ~clamped
    frames = look["frames"]
    at = np.arange(max(frames[0] - 1, 0), frames[-1] + 1)  # the window and the step into it
    (yaw, step), (yaw0, step0) = (_head_turn(s, r[at], look["axes"]) for r in (rot, s.pose.source.rotations))
    rest = np.degrees(look["rest_yaw"])  # the yaw counted from the mean head or the rest pose, whichever is further
    yaw, yaw0 = (np.maximum(np.abs(y), np.abs(y - rest)) for y in (yaw, yaw0))
    wide = at[(yaw > HEAD_YAW_DEG) & (yaw > yaw0 + SLACK_DEG)]
    snaps = at[1:][(step > HEAD_STEP_DEG) & (step > step0 + SLACK_DEG)]
    unmet = []
    if clamped.any():
        why = "the neck cannot turn the face that far from the chest" if task.max_angle_deg is None else \
            f"the neck cannot turn the face that far from the chest, or max_angle_deg ({task.max_angle_deg:g}) holds it"
        unmet.append(f"clamped at the neck's limit in {clamped.sum()} held frames {_frame_ranges(frames[clamped])}: {why}")
    if wide.size:
        unmet.append(f"head beyond {HEAD_YAW_DEG:g} degrees of yaw from the chest in {wide.size} frames {_frame_ranges(wide)}")
    if snaps.size:
        unmet.append(f"head turning more than {HEAD_STEP_DEG:g} degrees in one frame at {snaps.size} frames "
                     f"{_frame_ranges(snaps)}")
    return {"angle_error_deg": error, "n_held_frames": int(held.sum()), "n_clamped_frames": int(clamped.sum()),
            "max_held_angle_error_deg": float(error[held].max()) if held.any() else 0.0,
            "reached": float(np.mean(error[free] < LOOKED)) if free.any() else 1.0,
            "max_head_yaw_deg": float(yaw.max()), "max_head_step_deg": float(step.max(initial=0.0)),
            "max_trunk_turn_deg": look["trunk_deg"], "max_paced_deg": look["paced_deg"],
            "n_wide_frames": int(wide.size), "n_snap_frames": int(snaps.size), "unmet": unmet}


def _head_turn(s, rotations, axes):
    """The head's yaw from the chest (N,) degrees, and its turn relative to the chest from each
    frame to the next (N - 1,) degrees, under world ``rotations`` (N, J, 4)."""
    chest = chest_frames(s.anatomy, rotations[:, s.body.joint("chest")])
    yaw, _, _, m = head_angles(chest, rotations[:, s.body.joint("head")], axes)
    cos = (np.einsum("nij,nij->n", m[:-1], m[1:]) - 1.0) / 2.0
    return np.degrees(yaw), np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _hinges(s, pos, rot, frames):
    """``(reversals, knee_dips)`` of the written pose ``pos``, ``rot`` (F, J, 3), (F, J, 4) against
    the source's (``kernels.measures.hinge_flags``). reversals: per elbow or knee (``left_elbow``
    ...), the ``frames`` (N,) where it bends backwards (against the axis the capture bends it
    about over the clip, in its upper bone's frame) by more than ``mocap.edit.limb.BENT``, and
    further back than the capture there; only those that do. knee_dips: per knee (``left_knee``,
    ``right_knee``), the frames where its bend about its hinge dips sharply
    (``mocap.edit.feet.sharp_dips``) in the written pose (``edited``) and how many the
    ``source`` has (a reference pose in frame 0 left out)."""
    (limbs, hinges), source, skip = s.limbs, s.pose.source, s.speeds.skip
    dots = np.empty((2, len(pos), 4))
    measures.hinge_dots(dots[0], pos, rot, limbs, hinges)
    measures.hinge_dots(dots[1], source.positions, source.rotations, limbs, hinges)
    back, dips = np.empty((frames.size, 4), bool), np.empty((2, max(len(pos) - skip, 0), 2), bool)
    measures.hinge_flags(back, dips, dots[0], dots[1], pos, source.positions, frames, limbs, _KNEES, skip,
                         dip_width(s.pose.frame_time), DIP_DEG, BENT)
    reversals = {name: frames[back[:, k]] for k, (name, any_) in enumerate(zip(_HINGES, back.any(0).tolist())) if any_}
    knee_dips = {f"{side}_knee": {"edited": (dips[0, :, k].nonzero()[0] + skip).tolist(), "source": source}
                 for k, (side, source) in enumerate(zip(("left", "right"), np.count_nonzero(dips[1], axis=0).tolist()))}
    return reversals, knee_dips
