"""Edits of a captured clip: ``edit(motion, tasks)`` solves reach, plant-feet and look-at tasks
(``mocap.edit_tasks``) together, over frame windows, and reports on the result.

The order: the ground first (``mocap.planting``: a raised or sloped floor, contacts held, the
pelvis lowered where a held foot is out of reach), then the reaches' targets and strategies
(``mocap.reaching``: the pelvis carried towards far targets, the feet kept), the trunk's lean,
each limb by FABRIK from its captured pose (the elbow or knee bending the way the capture bent
it, then brought within its joint limits by ``mocap.limb_limits``), the head last
(``mocap.look_at``), and the quality report (``mocap.edit_report``). Frames no task touches, and
joints outside the chains a task solves, stay bit-identical.
"""

import time

import numpy as np

from mocap.anatomy import Anatomy
from mocap.edit_report import quality
from mocap.edit_tasks import FEET, HANDS, STRATEGIES, LookAt, PlantFeet, Reach, default_ease, window_weights
from mocap.humanoid import EFFECTORS, humanoid
from mocap.ik import solve_chain, write_rotations
from mocap.limb_limits import bend_hints, within_limits
from mocap.look_at import face_axis, look_at
from mocap.planting import floor_shift, leg_length, pelvis_drop, plan_plants, raise_root
from mocap.reaching import ARM_REACH, along, arm_length, carry_pelvis, lean_towards, plan_reach
from mocap.rotations import quat_mul, rotate_about

__all__ = ["FEET", "HANDS", "STRATEGIES", "LookAt", "PlantFeet", "Reach", "default_ease", "edit", "window_weights"]

TOLERANCE = 1e-5  # of the leg's length: the default distance an effector may miss its target by


class _Goals:
    """What the tasks ask of each effector joint: plans ``(frames, goal, weight, via)`` blended,
    in the order given, from the captured positions (a later plan wins where its weight is
    higher): the target moves a fraction ``weight`` of the way to ``goal``, straight or through
    the waypoints ``via`` (K, 3); and the strategy per frame."""

    def __init__(self, n_frames):
        self.n_frames = n_frames
        self.plans = {}
        self.strategy = {}

    def add(self, joint, frames, goal, w, strategy, via=None):
        self.plans.setdefault(joint, []).append((frames, goal, w, via))
        self.strategy.setdefault(joint, np.full(self.n_frames, "", dtype=object))[frames] = strategy

    def build(self, positions):
        """``({joint: targets (F, 3)}, {joint: weights (F,)}, {joint: goals (F, 3)})`` over
        ``positions`` (F, J, 3): the blended targets, and the unblended goals of the plans
        that won (the captured positions where none acts)."""
        targets, weights, goals = {}, {}, {}
        for j, plans in self.plans.items():
            t, g, w_all = positions[:, j].copy(), positions[:, j].copy(), np.zeros(self.n_frames)
            for frames, goal, w, via in plans:
                better = w > w_all[frames]
                f = frames[better]
                g[f] = np.broadcast_to(goal, (frames.size, 3))[better]
                w_all[f] = w[better]
                if via is None or not len(via):
                    t[f] = positions[f, j] + w_all[f, None] * (g[f] - positions[f, j])
                else:
                    t[f] = along(positions[f, j], via, g[f], w_all[f])
            targets[j], weights[j], goals[j] = t, w_all, g
        return targets, weights, goals


def _check_window(task, n_frames):
    stop = n_frames if task.stop is None else task.stop
    if not 0 <= task.start < stop <= n_frames:
        raise ValueError(f"{type(task).__name__}: frames [{task.start}, {stop}) must lie within [0, {n_frames}) and not be empty")
    return task.start, stop


def edit(motion, tasks, *, obstacles=(), mapping=None, tolerance=None, max_iterations=50):
    """Apply ``tasks`` (``Reach``, ``PlantFeet``, ``LookAt``) to ``motion``; returns ``(Motion, report)``.

    mapping: the joint-name mapping (see ``mocap.humanoid``; default: detected). tolerance: in
    the skeleton's units (default ``TOLERANCE`` of the leg's length). The report is a dict
    (``mocap.edit_report.to_json`` writes it, per-frame numpy arrays as lists): per
    task its frames, residual to its blended target per frame, reached share and iterations; the
    largest bone-length change; foot skate before and after; hinge reversals (elbows and knees
    bent against their capture); the largest angular speed and acceleration of edited joints
    against the source's own; time taken.
    """
    t0 = time.perf_counter()
    source = motion
    sk = motion.skeleton
    body = humanoid(sk, mapping)
    n = motion.n_frames
    tasks = list(tasks)
    for task in tasks:
        if not isinstance(task, (Reach, PlantFeet, LookAt)):
            raise TypeError(f"tasks must be Reach, PlantFeet or LookAt, found {type(task).__name__}")
        _check_window(task, n)
    source_fk = motion.fk()
    source_pose = source_fk.positions
    tolerance = TOLERANCE * leg_length(body, source_pose) if tolerance is None else float(tolerance)
    report = {"mapping": body.mapping.name, "frames": n, "tolerance": tolerance, "tasks": []}

    plants = [t for t in tasks if isinstance(t, PlantFeet)]
    lift = {}
    for task in plants:
        if task.floor is not None or any(task.slope):
            motion, lift[id(task)], floor = floor_shift(task, body, motion, source_pose, *_check_window(task, n))
            report["floor"] = {"captured": floor, "new": floor + lift[id(task)], "slope": list(task.slope)}
    pose = motion.fk()
    goals = _Goals(n)
    contacts = {}
    for task in plants:
        plan_plants(goals, task, body, motion, pose, source_pose, *_check_window(task, n), lift.get(id(task)), contacts)
    if plants:  # lower the pelvis where a planted foot is out of the leg's reach
        drop = pelvis_drop(*goals.build(pose.positions)[:2], body, pose.positions, motion.frame_time)
        report["max_pelvis_drop"] = float(drop.max())
        if drop.any():
            motion = raise_root(motion, body, -drop)
            pose = motion.fk()
    priority = {}
    for task in sorted((t for t in tasks if isinstance(t, Reach)), key=lambda t: t.priority):
        j = body.effector(task.effector)
        plan_reach(goals, task, body, j, pose.positions, obstacles)
        priority[j] = max(priority.get(j, 0.0), task.priority)
    motion, pose, report["max_root_shift"] = carry_pelvis(motion, pose, goals, priority, body)
    root = {}
    for j in goals.strategy:
        root[j] = goals.strategy[j] == "root"
        goals.strategy[j][root[j]] = "trunk"
    targets, weights, _ = goals.build(pose.positions)

    iterations = {j: np.zeros(n, np.int64) for j in targets}
    backed = {}  # per limb effector: frames whose target was brought back within the joints' limits
    anatomy = Anatomy(body, source_fk)
    hints = bend_hints(anatomy, pose.rotations)
    source_breaks = anatomy.broken(source_fk.positions, source_fk.rotations)
    # The trunk first, bringing the shoulders within reach (the spine bends, the chest carries the
    # clavicles and arms rigidly), then each limb on the updated pose, the arm from where its shoulder went.
    trunk = {j: goals.strategy[j] == "trunk" for j in targets}
    hands = [j for j in targets if trunk[j].any()]
    part = {body.effector(e): e for e in EFFECTORS}
    spine = body.path("pelvis", "chest")
    if hands and spine.size > 2:  # the spine turns from above the pelvis; the legs stay as they are
        frames = np.flatnonzero(np.any([trunk[j] for j in hands], axis=0))
        pivot, chest = pose.positions[frames, spine[1]], body.joint("chest")
        lean, weight = np.zeros((frames.size, 3)), 0.0
        for j in hands:  # lean the trunk about its lowest spine joint until the shoulder is in reach ...
            hand = part[j]
            arm = arm_length(body, hand, pose.positions, frames)
            lean += priority.get(j, 1.0) * lean_towards(pivot, pose.positions[frames, body.limb(hand)[0]], targets[j][frames],
                                                 ARM_REACH * arm)
            weight += priority.get(j, 1.0)
        lean /= weight
        angle = np.linalg.norm(lean, axis=1)
        # ... the spine bending to carry the chest (the sterno-clavicular sub-base) where the lean takes it, then the
        # chest turned by the lean itself: the clavicles, arms and head go with it as they are
        axis = lean / np.maximum(angle, 1e-300)[:, None]
        leaned = np.concatenate([np.cos(angle / 2)[:, None], axis * np.sin(angle / 2)[:, None]], axis=1)
        was = pose.rotations[frames, chest]
        goal = pivot + rotate_about(pose.positions[frames, chest] - pivot, axis, angle)
        motion, rep = solve_chain(motion, chest, int(spine[1]), goal, frames=frames, tolerance=tolerance,
                                  max_iterations=max_iterations)
        parent = motion.fk(frames, joints=[int(sk.parents[chest])])
        parent = parent.rotations[:, np.searchsorted(parent.joints, sk.parents[chest])]
        local = quat_mul(parent * [1.0, -1.0, -1.0, -1.0], quat_mul(leaned, was))
        motion = write_rotations(motion, frames, np.array([chest]), local[:, None])
        for j in hands:
            iterations[j][frames] = rep.iterations
    for j in targets:
        frames = np.flatnonzero(weights[j] > 0)
        if not frames.size:
            continue
        name = part.get(j, sk.names[j])
        base, _ = body.limb(name)
        chain = body.path(base, j)
        limb = name in FEET + HANDS and chain.size == 3

        def solve(m, targets, frames, pole=None, j=j, base=base, name=name, limb=limb):
            if pole is None and limb:
                pole = "capture"
            return solve_chain(m, j, base, targets, frames=frames, tolerance=tolerance, max_iterations=max_iterations,
                               pole=pole, bend_hint=hints[name][frames] if isinstance(pole, str) else None,
                               hold_orientation=name in FEET, keep_bend_axis=limb)

        before = motion
        motion, rep = solve(before, targets=targets[j][frames], frames=frames)
        iterations[j][frames] += rep.iterations
        if name in FEET + HANDS:
            motion, backed[j] = within_limits(motion, before, solve, anatomy, name, frames, targets[j][frames], source_breaks)

    looks, face = {}, None
    for task in (t for t in tasks if isinstance(t, LookAt)):  # last: the head turns on the final trunk
        face = face_axis(body, source.fk()) if face is None else face
        motion, looks[id(task)] = look_at(motion, task, body, face)
    quality(report, tasks, body, goals.strategy, root, targets, weights, iterations, contacts, looks, obstacles, backed,
            anatomy, source_breaks, motion, source, source_fk, tolerance)
    report["time_s"] = time.perf_counter() - t0
    report["frames_per_s"] = n / report["time_s"]
    return motion, report
