"""The quality report of an edit: what the solver was asked, what it did, and what it kept."""

import json

import numpy as np

from kernels import pose as pose_kernels
from mocap.contacts import foot_skate, spans
from mocap.rotations import quat_rotate

BENT = np.sin(np.radians(5.0))  # an elbow or knee bent less than this has no side to reverse


def angular_rates(motion, joints):
    """The largest angular speed (F - 1,) rad/s and acceleration (F - 2,) rad/s^2 of ``joints``'
    local rotations (each with three rotation channels) between consecutive frames."""
    sk = motion.skeleton
    omega = np.empty((max(motion.n_frames - 1, 0), len(joints), 3))
    pose_kernels.angular_velocities(omega, np.ascontiguousarray(motion.channels), np.ascontiguousarray(sk.rot_cols[joints]),
                                    np.ascontiguousarray(sk.rot_axes[joints]), float(motion.frame_time))
    speed = np.sqrt((omega * omega).sum(-1)).max(1, initial=0.0)
    step = np.diff(omega, axis=0)
    return speed, np.sqrt((step * step).sum(-1)).max(1, initial=0.0) / motion.frame_time


def to_json(report):
    """The report as JSON text (its per-frame arrays as lists)."""
    return json.dumps(report, indent=1, default=lambda a: a.tolist())


def quality(report, tasks, body, strategy, root, targets, weights, iterations, contacts, looks, obstacles, limited,
            anatomy, source_breaks, motion, source, source_fk, tolerance):
    """Fill ``report`` (see ``mocap.edits.edit``) from what the edit asked and what it wrote."""
    sk = motion.skeleton
    pos, rot_new = motion.fk()[:2]
    source_pose, source_rot = source_fk.positions, source_fk.rotations
    n = motion.n_frames
    diff = motion.channels != source.channels
    edited_frames = np.flatnonzero(diff.any(1))
    edited = diff.any(0)[np.maximum(sk.rot_cols, 0)].any(1) & (sk.rot_cols >= 0).any(1)
    joints = np.flatnonzero(edited)
    report["edited_frames"] = int(edited_frames.size)
    report["edited_joints"] = [sk.names[j] for j in joints]
    moved = edited.copy()  # bones that moved: below an edited joint (the pelvis's translation is moved on purpose)
    for j in range(sk.n_joints):
        moved[j] |= sk.parents[j] >= 0 and moved[sk.parents[j]]
    bones = np.flatnonzero(moved & (sk.parents >= 0))
    bones = bones[bones != body.translating_joint()]
    turned = bones[edited[sk.parents[bones]]]  # the bones the edit turned, in the frames it edited
    rows = edited_frames[:, None]
    length = lambda p: np.linalg.norm(p[rows, turned] - p[rows, sk.parents[turned]], axis=2)  # noqa: E731
    report["max_bone_length_change"] = float(np.abs(length(pos) - length(source_pose)).max(initial=0.0))
    breaks = anatomy.broken(pos, rot_new)
    report["limit_violations"] = {role: {"edited": int((v & ~source_breaks[role]).sum()), "source": int(source_breaks[role].sum())}
                                  for role, v in breaks.items()}
    report["penetration"] = {}  # how deep the bones that moved go into each obstacle, in the edited frames
    for box in obstacles:
        depth = lambda p: box.segment_depth(p[rows, sk.parents[bones]], p[rows, bones])  # noqa: E731
        report["penetration"][box.name] = {"edited": float(depth(pos).max(initial=0.0)),
                                           "source": float(depth(source_pose).max(initial=0.0))}
    for task in tasks:
        stop = n if task.stop is None else task.stop
        entry = {"type": type(task).__name__, "frames": [task.start, stop]}
        kind = type(task).__name__
        if kind == "LookAt":
            look = looks[id(task)]
            # held: full weight, and the target within the turn allowed from where the capture looks
            held = (look["weights"] == 1.0) & (look["captured_angle_deg"] <= task.max_angle_deg)
            error = look["angle_error_deg"]
            entry.update(angle_error_deg=error, held_frames=int(held.sum()),
                         max_held_angle_error_deg=float(error[held].max()) if held.any() else 0.0,
                         reached=float(np.mean(error[held] < 0.5)) if held.any() else 1.0)
        elif kind == "Reach":
            j = body.effector(task.effector)
            frames = np.arange(task.start, stop)
            residual = np.linalg.norm(pos[frames, j] - targets[j][frames], axis=1)
            entry.update(effector=task.effector, joint=sk.names[j], residual=residual,
                         limited_frames=int(np.isin(frames, limited.get(j, [])).sum()),
                         max_residual=float(residual.max()), reached=float(np.mean(residual <= tolerance)),
                         mean_iterations=float(iterations[j][frames].mean()),
                         strategies={s: int((strategy[j][frames] == s).sum()) for s in ("limb", "trunk")},
                         root_shift_frames=int(root[j][frames].sum()))
        else:
            entry["feet"] = {}
            for foot in task.feet:
                j = body.effector(foot)
                held = np.flatnonzero(contacts[j])
                residual = np.linalg.norm(pos[held, j] - targets[j][held], axis=1) if held.size else np.zeros(1)
                blend = np.flatnonzero((weights.get(j, np.zeros(n)) > 0) & ~contacts[j])
                entry["feet"][foot] = {
                    "contact_frames": int(held.size), "contacts": spans(contacts[j]).tolist(),
                    "skate_before": foot_skate(source_pose[:, j], contacts[j]), "skate_after": foot_skate(pos[:, j], contacts[j]),
                    "max_residual": float(residual.max()), "reached": float(np.mean(residual <= tolerance)),
                    "blend_frames": int(blend.size), "limited_frames": int(np.isin(held, limited.get(j, [])).sum()),
                    "blend_max_residual": float(np.linalg.norm(pos[blend, j] - targets[j][blend], axis=1).max()) if blend.size else 0.0}
        report["tasks"].append(entry)
    reversals = 0  # an elbow or knee bent, in its upper bone's frame, against the way the capture bent it
    for side in ("left", "right"):
        for roles in (("shoulder", "elbow", "wrist"), ("hip", "knee", "ankle")):
            a, b, c = (body.joint(f"{side}_{r}") for r in roles)
            bends = []
            for p, rot in ((source_pose, source_rot), (pos, rot_new)):
                n_world = np.cross(p[:, b] - p[:, a], p[:, c] - p[:, b])
                scale = np.linalg.norm(p[:, b] - p[:, a], axis=1) * np.linalg.norm(p[:, c] - p[:, b], axis=1)
                q = rot[:, a]
                bends.append((quat_rotate(q * [1.0, -1.0, -1.0, -1.0], n_world), np.linalg.norm(n_world, axis=1) > BENT * scale))
            (s_local, s_bent), (e_local, e_bent) = bends
            reversals += int(((np.einsum("ni,ni->n", s_local, e_local) < 0) & s_bent & e_bent).sum())
    report["hinge_reversals"] = reversals
    if edited_frames.size and joints.size and n > 2:
        w_new, a_new = angular_rates(motion, joints)
        w_src, a_src = angular_rates(source, joints)
        touched = np.zeros(n, bool)
        touched[edited_frames] = True
        steps = touched[1:] | touched[:-1]
        steps2 = steps[1:] | steps[:-1]
        report["continuity"] = {
            "max_angular_speed_deg_s": {"edited": float(np.degrees(w_new[steps].max())), "source": float(np.degrees(w_src.max()))},
            "max_angular_acceleration_deg_s2": {"edited": float(np.degrees(a_new[steps2].max())) if steps2.any() else 0.0,
                                                "source": float(np.degrees(a_src.max(initial=0.0)))}}
