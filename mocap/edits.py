"""Edits of a captured clip: reach a point, keep the feet planted, over frame windows.

Each task works on a half-open frame window ``[start, stop)`` with ease-in, hold and ease-out:
an effector's target is its captured position blended towards the task's target by a smoothstep
weight, so the edit starts and ends on the capture (on the way out, the capture's own effector
positions are the targets, as in the original work's Alg. 4.10). Frames no task touches, and
joints outside the chains a task solves, stay bit-identical.

The body is split as in the original work (``mocap.humanoid``): a hand reaches with its arm alone
(shoulder, elbow, wrist) when the target is within the arm's length of the shoulder, else with
the trunk and arm together from the pelvis (``strategy="trunk"``, or ``"limb"`` to force the
arm alone). Feet keep the knee where the capture bent it (a pole target per frame) and, where
planted, the foot's captured world orientation.
"""

import time
from dataclasses import dataclass

import numpy as np

from mocap.contacts import HEIGHT_FRACTION, SPEED_FRACTION, UP, foot_contacts, horizontal, spans
from mocap.edit_report import quality
from mocap.humanoid import EFFECTORS, humanoid
from mocap.ik import solve_chain, solve_tree, write_rotations
from mocap.rotations import quat_mul, quat_rotate

STRATEGIES = ("auto", "limb", "trunk")  # auto: limb, trunk, or the pelvis moved as well, by distance
ARM_REACH = 0.95  # of the arm's length: where the trunk puts a shoulder for a far target
LEAN = 0.25  # of the spine's length: how far a comfortable lean (about 15 degrees) carries the shoulder
MAX_ROOT_SHIFT = 0.4  # of the leg's length: how far a reach may carry the pelvis (the feet stay)
TOLERANCE = 1e-5  # of the leg's length: the default distance an effector may miss its target by
CLEARANCE = 0.05  # of the leg's length: how far over an obstacle's edge a waypoint goes
REACH_MARGIN = 0.999  # planted feet keep the knee this much short of straight (a straight knee has no bend to keep)
FEET = ("left_foot", "right_foot")
HANDS = ("left_hand", "right_hand")


@dataclass(frozen=True)
class Reach:
    """Move ``effector`` (``left_hand``, ..., ``head`` or a joint name) to ``target``: a world
    point (3,), or one per frame of the window (stop - start, 3), over frames ``[start, stop)``.
    priority: weight of this effector where the trunk is shared (higher gets closer). via:
    waypoints (K, 3) the effector passes through on its way to the target and back (a foot
    above a table's edge before it steps on it); obstacles in its way add their own."""

    effector: str
    target: tuple
    start: int
    stop: int
    ease_in: int = 10
    ease_out: int = 10
    priority: float = 1.0
    strategy: str = "auto"
    via: tuple = ()


@dataclass(frozen=True)
class PlantFeet:
    """Keep feet fixed while the capture has them on the ground, over ``[start, stop)`` (default
    the whole clip). floor: a height to put the ground at (None: where the capture has it);
    slope: (dh/dx, dh/dz) of the ground. Each contact holds the foot at its mean captured place,
    blended over ``blend`` frames before and after it."""

    feet: tuple = FEET
    floor: float = None
    slope: tuple = (0.0, 0.0)
    start: int = 0
    stop: int = None
    blend: int = 5
    height_fraction: float = HEIGHT_FRACTION
    speed_fraction: float = SPEED_FRACTION


@dataclass(frozen=True)
class LookAt:
    """Turn the neck and head so that the face points at ``target``: a world point (3,), or one
    per frame of the window (stop - start, 3), over ``[start, stop)``; never more than
    ``max_angle_deg`` from where the capture looks. The face's direction is the body's forward
    (hips' left-to-right axis across the up axis) carried in the head's frame."""

    target: tuple
    start: int
    stop: int
    ease_in: int = 10
    ease_out: int = 10
    max_angle_deg: float = 80.0


def default_ease(start, stop):
    """Frames of ease-in and of ease-out a window gets unless told: 10, or a third of a short one."""
    return min(10, (stop - start) // 3)


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def window_weights(n_frames, start, stop, ease_in, ease_out):
    """(F,) blend weights: 0 outside ``[start, stop)``, rising over the first ``ease_in`` frames
    of the window, 1 while held, falling over its last ``ease_out`` frames (smoothstep)."""
    t = np.arange(n_frames, dtype=np.float64)
    w = smoothstep(np.minimum((t - start + 1) / (ease_in + 1), (stop - t) / (ease_out + 1)))
    w[(t < start) | (t >= stop)] = 0.0
    return w


def along(start, via, end, w):
    """(N, 3) points at fraction ``w`` (N,) of the length of the polylines from ``start`` through
    the waypoints ``via`` (K, 3) to ``end`` (N, 3)."""
    points = np.concatenate([start[:, None], np.broadcast_to(via, (len(start),) + via.shape), end[:, None]], axis=1)
    seg = np.linalg.norm(np.diff(points, axis=1), axis=2)
    cum = np.concatenate([np.zeros((len(start), 1)), np.cumsum(seg, axis=1)], axis=1)
    s = w * cum[:, -1]
    k = np.clip((cum[:, 1:] < s[:, None]).sum(1), 0, seg.shape[1] - 1)
    rows = np.arange(len(start))
    t = np.where(seg[rows, k] > 0, (s - cum[rows, k]) / np.maximum(seg[rows, k], 1e-300), 0.0)
    return points[rows, k] + t[:, None] * (points[rows, k + 1] - points[rows, k])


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


def _terrain(task, xz):
    """Ground height under horizontal points (..., 2), the capture's floor left where it is."""
    return task.slope[0] * xz[..., 0] + task.slope[1] * xz[..., 1]


def _raise_root(motion, body, shift):
    """The motion with the pelvis moved up by ``shift`` (F,) in world units."""
    delta = np.zeros((motion.n_frames, 3))
    delta[:, UP] = shift
    return _move_root(motion, body, delta)


def _move_root(motion, body, delta):
    """The motion with the pelvis moved by ``delta`` (F, 3) in world units."""
    sk = motion.skeleton
    j = body.translating_joint()
    if j < 0:
        raise ValueError("cannot move the pelvis: neither it nor an ancestor has three position channels")
    p = sk.parents[j]
    if p >= 0:  # in the parent's frame
        delta = quat_rotate(motion.fk(joints=[int(p)]).rotations[:, -1] * [1.0, -1.0, -1.0, -1.0], delta)
    channels = motion.channels.copy()
    channels[:, sk.pos_cols[j]] += delta
    return motion.with_channels(channels)


def _plant(goals, task, body, motion, pose, source_pose, start, stop, lift, contacts):
    """Targets for planted feet: each contact span holds the ankle at its mean place (on the new
    ground where ``lift`` (the floor's rise) is given), blended in and out around the span."""
    leg = _leg_length(body, source_pose)
    for foot in task.feet:
        if foot not in FEET:
            raise ValueError(f"PlantFeet: feet must be among {FEET}, found {foot!r}")
        j = body.effector(foot)
        contact = foot_contacts(source_pose[:, j], motion.frame_time, leg, task.height_fraction, task.speed_fraction)
        contact[:start] = contact[stop:] = False
        contacts[j] = contact
        where = spans(contact)
        if not len(where):
            continue
        count = (where[:, 1] - where[:, 0])[:, None]
        csum = np.concatenate([np.zeros((1, 3)), np.cumsum(pose.positions[:, j], axis=0)])
        locked = (csum[where[:, 1]] - csum[where[:, 0]]) / count
        if lift is not None:  # the captured height above its floor, on the new ground
            csum = np.concatenate([np.zeros(1), np.cumsum(source_pose[:, j, UP])])
            locked[:, UP] = (csum[where[:, 1]] - csum[where[:, 0]]) / count[:, 0] + lift + _terrain(task, horizontal(locked))
        in_contact = np.flatnonzero(contact)
        goals.add(j, in_contact, locked[np.repeat(np.arange(len(where)), count[:, 0])], np.ones(in_contact.size), "plant")
        for k in range(1, task.blend + 1):
            w = np.full(len(where), smoothstep(1.0 - k / (task.blend + 1)))
            for edge in (where[:, 0] - k, where[:, 1] - 1 + k):
                ok = (edge >= start) & (edge < stop)
                goals.add(j, edge[ok], locked[ok], w[ok], "plant")


def _leg_length(body, positions):
    return float(np.linalg.norm(np.diff(positions[0, body.path("left_hip", "left_ankle")], axis=0), axis=1).sum())


def _floor_shift(task, body, motion, source_pose, start, stop):
    """Raise or tilt the ground: the pelvis follows it. Returns the moved motion, the floor's
    rise and the captured floor height (the 2nd percentile of the lowest foot joint)."""
    feet = [body.effector(f) for f in task.feet]
    feet += [body.joint(f"{f.split('_')[0]}_toe") for f in task.feet if f"{f.split('_')[0]}_toe" in body.joints]
    floor = float(np.percentile(source_pose[:, feet, UP].min(1), 2))
    lift = 0.0 if task.floor is None else float(task.floor) - floor
    shift = lift + _terrain(task, horizontal(source_pose[:, body.joint("pelvis")]))
    shift[:start] = shift[stop:] = 0.0
    return _raise_root(motion, body, shift), lift, floor


def _pelvis_drop(targets, weights, body, positions, frame_time):
    """(F,) how far to lower the pelvis so that every held foot (weight 1) lies within
    ``REACH_MARGIN`` of its leg's length from the hip, smoothed over about 0.1 s (a running
    maximum, then a Gaussian) so that the pelvis does not jerk. Blend frames are transitions:
    where their target is out of reach the leg points at it, straight."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d

    drop = np.zeros(len(positions))
    for foot in FEET:
        j = body.effector(foot)
        if j not in targets:
            continue
        hip = body.joint(f"{foot.split('_')[0]}_hip")
        reach = REACH_MARGIN * np.linalg.norm(np.diff(positions[0, body.path(hip, j)], axis=0), axis=1).sum()
        d = targets[j] - positions[:, hip]
        up = d[:, UP]  # lowering the hip by x: |d + x up|^2 = |d|^2 + 2 x up + x^2 <= reach^2
        disc = up * up - (d * d).sum(1) + reach * reach
        need = -up - np.sqrt(np.maximum(disc, 0.0))
        fixable = (weights[j] == 1.0) & ((d * d).sum(1) > reach * reach) & (disc >= 0)  # disc < 0: too far across
        drop = np.maximum(drop, np.where(fixable, np.maximum(need, 0.0), 0.0))
    if drop.any():
        sigma = max(1.0, 0.05 / frame_time)
        drop = np.maximum(gaussian_filter1d(maximum_filter1d(drop, int(4 * sigma) + 1), sigma, truncate=2.0), drop)
    return drop


def edit(motion, tasks, *, obstacles=(), mapping=None, tolerance=None, max_iterations=50):
    """Apply ``tasks`` (``Reach``, ``PlantFeet``, ``LookAt``) to ``motion``; returns ``(Motion, report)``.

    mapping: the joint-name mapping (see ``mocap.humanoid``; default: detected). tolerance: in
    the skeleton's units (default ``TOLERANCE`` of the leg's length). The report is a JSON-ready dict: per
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
    source_pose = motion.fk().positions
    tolerance = TOLERANCE * _leg_length(body, source_pose) if tolerance is None else float(tolerance)
    report = {"mapping": body.mapping.name, "frames": n, "tolerance": tolerance, "tasks": []}

    plants = [t for t in tasks if isinstance(t, PlantFeet)]
    lift = {}
    for task in plants:
        if task.floor is not None or any(task.slope):
            motion, lift[id(task)], floor = _floor_shift(task, body, motion, source_pose, *_check_window(task, n))
            report["floor"] = {"captured": floor, "new": floor + lift[id(task)], "slope": list(task.slope)}
    pose = motion.fk()
    goals = _Goals(n)
    contacts = {}
    for task in plants:
        _plant(goals, task, body, motion, pose, source_pose, *_check_window(task, n), lift.get(id(task)), contacts)
    if plants:  # lower the pelvis where a planted foot is out of the leg's reach
        drop = _pelvis_drop(*goals.build(pose.positions)[:2], body, pose.positions, motion.frame_time)
        report["max_pelvis_drop"] = float(drop.max())
        if drop.any():
            motion = _raise_root(motion, body, -drop)
            pose = motion.fk()
    priority = {}
    for task in sorted((t for t in tasks if isinstance(t, Reach)), key=lambda t: t.priority):
        j = body.effector(task.effector)
        _reach(goals, task, body, j, pose.positions, obstacles)
        priority[j] = max(priority.get(j, 0.0), task.priority)
    motion, pose, report["max_root_shift"] = _carry_pelvis(motion, pose, goals, priority, body)
    root = {}
    for j in goals.strategy:
        root[j] = goals.strategy[j] == "root"
        goals.strategy[j][root[j]] = "trunk"
    targets, weights, _ = goals.build(pose.positions)

    iterations = {j: np.zeros(n, np.int64) for j in targets}
    # The trunk first, bringing the shoulders within reach (it carries the arms rigidly), then each
    # limb on the updated pose, the arm from where its shoulder went.
    trunk = {j: goals.strategy[j] == "trunk" for j in targets}
    hands = [j for j in targets if trunk[j].any()]
    part = {body.effector(e): e for e in EFFECTORS}
    spine = body.path("pelvis", "chest")
    if hands and spine.size > 2:  # the spine turns from above the pelvis; the legs stay as they are
        frames = np.flatnonzero(np.any([trunk[j] for j in hands], axis=0))
        goal = {}
        for j in hands:  # each shoulder to where its arm, nearly straight, reaches the target
            hand = part[j]
            shoulder = body.limb(hand)[0]
            arm, _ = _arm_and_lean(body, hand, pose.positions[frames])
            away = pose.positions[frames, shoulder] - targets[j][frames]
            dist = np.linalg.norm(away, axis=1, keepdims=True)
            goal[sk.names[shoulder]] = np.where(dist > ARM_REACH * arm[:, None], targets[j][frames] + away / dist * (
                ARM_REACH * arm[:, None]), pose.positions[frames, shoulder])
        motion, rep = solve_tree(motion, goal, int(spine[1]), frames=frames, tolerance=tolerance,
                                 weights={sk.names[body.limb(part[j])[0]]: priority.get(j, 1.0) for j in hands},
                                 max_iterations=max_iterations)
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
        motion, rep = solve_chain(motion, j, base, targets[j][frames], frames=frames, tolerance=tolerance,
                                  max_iterations=max_iterations, pole="capture" if limb else None,
                                  hold_orientation=name in FEET, keep_bend_axis=limb)
        iterations[j][frames] += rep.iterations

    looks, face = {}, None
    for task in (t for t in tasks if isinstance(t, LookAt)):  # last: the head turns on the final trunk
        face = _face_axis(body, source.fk()) if face is None else face
        motion, looks[id(task)] = _look_at(motion, task, body, face)
    quality(report, tasks, body, goals.strategy, root, targets, weights, iterations, contacts, looks, obstacles, motion, source,
            source_pose, tolerance)
    report["time_s"] = time.perf_counter() - t0
    report["frames_per_s"] = n / report["time_s"]
    return motion, report


def _arm_and_lean(body, hand, positions):
    """(N,) the arm's length from the shoulder, and how far leaning the spine carries the shoulder."""
    shoulder, wrist = body.limb(hand)
    arm = np.linalg.norm(np.diff(positions[:, body.path(shoulder, wrist)], axis=1), axis=2).sum(1)
    if body.path("pelvis", "chest").size <= 2:  # no spine joint between pelvis and chest: nothing to lean with
        return arm, np.zeros_like(arm)
    spine = body.path("pelvis", shoulder)[1:]
    return arm, LEAN * np.linalg.norm(np.diff(positions[:, spine], axis=1), axis=2).sum(1)


def _root_shift(targets, strategy, priority, body, positions, frame_time):
    """(F, 3) where to move the pelvis so that hands with the ``root`` strategy come within
    the arm's length plus a lean of their targets: along the shortfall, across the ground or
    down (never up, the feet stay on it), priority-weighted over the hands and smoothed over
    about 0.1 s."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d

    total, weight = np.zeros((len(positions), 3)), np.zeros(len(positions))
    for hand in HANDS:
        j = body.effector(hand)
        if j not in targets or not (strategy[j] == "root").any():
            continue
        arm, lean = _arm_and_lean(body, hand, positions)
        d = targets[j] - positions[:, body.limb(hand)[0]]
        dist = np.linalg.norm(d, axis=1)
        need = np.where(strategy[j] == "root", np.maximum(dist - arm - lean, 0.0), 0.0)
        shift = d / np.maximum(dist, 1e-300)[:, None] * need[:, None]
        shift[:, UP] = np.minimum(shift[:, UP], 0.0)
        total += priority[j] * shift
        weight += priority[j] * (need > 0)
    shift = total / np.maximum(weight, 1e-300)[:, None]
    size = np.linalg.norm(shift, axis=1)
    if not size.any():
        return shift
    sigma = max(1.0, 0.1 / frame_time)  # the size smoothed from above (so the shift is never short), the direction plainly
    size = np.maximum(gaussian_filter1d(maximum_filter1d(size, int(2 * sigma) + 1), sigma, truncate=2.0), size)
    direction = gaussian_filter1d(shift, sigma, axis=0, truncate=2.0)
    return direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-300) * size[:, None]


def _carry_pelvis(motion, pose, goals, priority, body, rounds=3):
    """Move the pelvis towards targets out of reach of arm and lean (``_root_shift``), the feet
    held where they were (lowering the pelvis where they need it), in a few rounds since each
    lowering takes the shoulders further. Returns the motion, its FK and the largest shift."""
    start = pose.positions
    total = np.zeros((motion.n_frames, 3))
    held = np.zeros(motion.n_frames, bool)
    cap = MAX_ROOT_SHIFT * _leg_length(body, start)
    for _ in range(rounds):
        shift = _root_shift(goals.build(pose.positions)[0], goals.strategy, priority, body, pose.positions, motion.frame_time)
        size = np.linalg.norm(total + shift, axis=1, keepdims=True)
        shift = (total + shift) * np.minimum(1.0, cap / np.maximum(size, 1e-300)) - total
        if np.abs(shift).max(initial=0.0) < 1e-6 * cap:
            break
        new = np.flatnonzero((np.abs(shift).max(1) > 0) & ~held)
        held[new] = True
        for foot in FEET:  # the feet stay where they were before the pelvis moved
            f = body.effector(foot)
            goals.add(f, new, start[new, f], np.ones(new.size), "plant")
        total += shift
        motion = _move_root(motion, body, shift)
        pose = motion.fk()
        drop = _pelvis_drop(*goals.build(pose.positions)[:2], body, pose.positions, motion.frame_time)
        if drop.any():
            motion = _raise_root(motion, body, -drop)
            pose = motion.fk()
    return motion, pose, float(np.linalg.norm(total, axis=1).max(initial=0.0))


def _face_axis(body, pose):
    """(3,) the face's direction in the head's frame: the body's forward over the clip (the
    hips' left-to-right axis across the up axis), carried into the head's axes."""
    p = pose.positions
    left = p[:, body.joint("left_hip")] - p[:, body.joint("right_hip")]
    up = np.zeros(3)
    up[UP] = 1.0
    forward = np.cross(left, up)
    forward /= np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-300)
    axis = quat_rotate(pose.rotations[:, body.joint("head")] * [1.0, -1.0, -1.0, -1.0], forward).sum(0)
    return axis / np.linalg.norm(axis)


def _turn(v, d, fraction, max_angle):
    """Unit quaternions (N, 4) turning unit directions ``v`` towards ``d`` (N, 3) by ``fraction``
    (N,) of the angle between them, at most ``max_angle`` radians."""
    axis = np.cross(v, d)
    s = np.linalg.norm(axis, axis=1)
    angle = np.minimum(np.arctan2(s, np.einsum("ni,ni->n", v, d)), max_angle) * fraction
    axis = axis / np.maximum(s, 1e-300)[:, None]
    return np.concatenate([np.cos(angle / 2)[:, None], axis * np.sin(angle / 2)[:, None]], axis=1)


def _look_at(motion, task, body, face):
    """The motion with the neck and head turned (a few passes: turning the neck moves the head)."""
    sk = motion.skeleton
    chain = body.path("chest", "head")[1:]
    chain = chain[(sk.rot_cols[chain] >= 0).all(1)]
    if not chain.size:
        raise ValueError("LookAt: no joint from the chest to the head has three rotation channels")
    goal = _window_target(task, "LookAt")
    if not 0 < task.max_angle_deg <= 180:
        raise ValueError(f"LookAt: max_angle_deg must lie in (0, 180], found {task.max_angle_deg}")
    w = window_weights(motion.n_frames, task.start, task.stop, task.ease_in, task.ease_out)
    frames = np.flatnonzero(w > 0)
    w, goal = w[frames], goal[frames - task.start]
    limit = np.radians(task.max_angle_deg)
    head = body.joint("head")
    captured = None
    for _ in range(4):
        pose = motion.fk(frames, joints=[head])
        at = np.searchsorted(pose.joints, np.concatenate([[sk.parents[chain[0]]], chain]))
        rot, pos = pose.rotations[:, at], pose.positions[:, at[-1]]
        gaze = quat_rotate(rot[:, -1], face)
        captured = gaze if captured is None else captured
        to = goal - pos
        to /= np.maximum(np.linalg.norm(to, axis=1, keepdims=True), 1e-300)
        wanted = quat_rotate(_turn(captured, to, w, limit), captured)  # the capture's gaze turned by the weight
        q = _turn(gaze, wanted, np.ones(frames.size), np.pi)
        half, axis = np.arccos(np.clip(q[:, :1], -1.0, 1.0)), q[:, 1:] / np.maximum(np.linalg.norm(q[:, 1:], axis=1, keepdims=True), 1e-300)
        world = [rot[:, 0]]
        for i in range(chain.size):  # joint i turns by (i + 1) / m of the whole, in world axes
            t = (i + 1) / chain.size
            part = np.concatenate([np.cos(t * half), axis * np.sin(t * half)], axis=1)
            world.append(quat_mul(part, rot[:, i + 1]))
        local = np.stack([quat_mul(world[i] * [1.0, -1.0, -1.0, -1.0], world[i + 1]) for i in range(chain.size)], axis=1)
        motion = write_rotations(motion, frames, chain, local)
    pose = motion.fk(frames, joints=[head])
    gaze = quat_rotate(pose.rotations[:, np.searchsorted(pose.joints, head)], face)
    to = goal - pose.positions[:, np.searchsorted(pose.joints, head)]
    error = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", gaze, to / np.linalg.norm(to, axis=1, keepdims=True)), -1, 1)))
    return motion, {"frames": frames, "weights": w, "angle_error_deg": error, "captured_angle_deg": np.degrees(
        np.arccos(np.clip(np.einsum("ni,ni->n", captured, to / np.linalg.norm(to, axis=1, keepdims=True)), -1, 1)))}


def _window_target(task, what):
    """The task's target, one point per frame of its window (stop - start, 3)."""
    goal = np.asarray(task.target, np.float64)
    if goal.shape not in ((3,), (task.stop - task.start, 3)) or not np.isfinite(goal).all():
        raise ValueError(f"{what}: target must be finite, shaped (3,) or ({task.stop - task.start}, 3); found shape {goal.shape}")
    if task.ease_in < 0 or task.ease_out < 0:
        raise ValueError(f"{what}: ease_in and ease_out must be >= 0")
    return np.broadcast_to(goal, (task.stop - task.start, 3))


def _waypoints(start, via, end, obstacles, clearance):
    """(K', 3) the waypoints ``via`` with one added wherever a leg of the path from ``start``
    through them to ``end`` enters a box from its side: above the point of entry, ``clearance``
    over the top and out from the face, so the effector goes over the box's edge."""
    points = [start, *via, end]
    out = []
    for k, (p, q) in enumerate(zip(points, points[1:])):
        for box in obstacles:
            t = box.entry(p, q)
            if np.isnan(t) or t >= 1.0 - 1e-9:
                continue
            hit = p + t * (q - p)
            if hit[UP] >= box.top - 1e-9:  # comes in from above: nothing to step over
                continue
            lift = hit.copy()
            lift[UP] = box.top + clearance
            faces = np.isclose(hit, box.lo) * -1.0 + np.isclose(hit, box.hi) * 1.0
            faces[UP] = 0.0
            lift += faces * clearance  # out from the face it came in through
            out.append(lift)
        if k < len(points) - 2:
            out.append(q)
    return np.array(out, np.float64).reshape(-1, 3)


def _reach(goals, task, body, j, positions, obstacles):
    if task.strategy not in STRATEGIES:
        raise ValueError(f"Reach: strategy must be one of {STRATEGIES}, found {task.strategy!r}")
    if not task.priority > 0:
        raise ValueError(f"Reach {task.effector}: priority must be > 0")
    goal = _window_target(task, f"Reach {task.effector}")
    via = np.asarray(task.via, np.float64).reshape(-1, 3) if len(task.via) else np.zeros((0, 3))
    if not np.isfinite(via).all():
        raise ValueError(f"Reach {task.effector}: via must be finite points")
    if obstacles:
        hold = min(task.start + task.ease_in, task.stop - 1) - task.start
        clearance = CLEARANCE * _leg_length(body, positions)
        via = _waypoints(positions[task.start, j], via, goal[hold], obstacles, clearance)
    frames = np.arange(task.start, task.stop)
    w = window_weights(len(positions), task.start, task.stop, task.ease_in, task.ease_out)[frames]
    strategy = np.full(frames.size, task.strategy, dtype=object)
    if task.effector in HANDS and task.strategy == "auto":  # the arm alone where it is long enough (Alg. 4.9)
        arm, lean = _arm_and_lean(body, task.effector, positions[frames])
        blended = along(positions[frames, j], via, goal, w)
        d = np.linalg.norm(blended - positions[frames, body.limb(task.effector)[0]], axis=1)
        strategy[:] = np.where(d <= arm, "limb", np.where(d <= arm + lean, "trunk", "root"))
    elif task.effector not in HANDS:
        strategy[:] = "limb"
    goals.add(j, frames, goal, w, strategy, via)
