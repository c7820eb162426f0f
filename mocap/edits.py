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

from mocap.anatomy import Anatomy
from mocap.contacts import HEIGHT_FRACTION, SPEED_FRACTION, UP, foot_contacts, horizontal, spans
from mocap.edit_report import quality
from mocap.humanoid import EFFECTORS, humanoid
from mocap.ik import solve_chain, write_rotations
from mocap.rotations import quat_mul, quat_rotate

STRATEGIES = ("auto", "limb", "trunk")  # auto: limb, trunk, or the pelvis moved as well, by distance
ARM_REACH = 0.95  # of the arm's length: where the trunk puts a shoulder for a far target
MAX_LEAN = np.radians(30.0)  # the most the trunk leans about its lowest spine joint
MAX_ROOT_SHIFT = 0.4  # of the leg's length: how far a reach may carry the pelvis (the feet stay)
TOLERANCE = 1e-5  # of the leg's length: the default distance an effector may miss its target by
CLEARANCE = 0.05  # of the leg's length: how far over an obstacle's edge a waypoint goes
SWIVELS = sorted(np.radians(np.arange(-180.0, 180.0, 5.0)), key=abs)  # turns of an elbow or knee tried, smallest first
BACK_OFF_STEPS = 8  # bisection steps pulling a target back within the limbs' limits (1/256 of the way)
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
    backed = {}  # per limb effector: frames whose target was brought back within the joints' limits
    anatomy = Anatomy(body, source_fk)
    hints = _bend_hints(anatomy, pose.rotations)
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
            arm = _arm_length(body, hand, pose.positions, frames)
            lean += priority.get(j, 1.0) * _lean(pivot, pose.positions[frames, body.limb(hand)[0]], targets[j][frames],
                                                 ARM_REACH * arm)
            weight += priority.get(j, 1.0)
        lean /= weight
        angle = np.linalg.norm(lean, axis=1)
        # ... the spine bending to carry the chest (the sterno-clavicular sub-base) where the lean takes it, then the
        # chest turned by the lean itself: the clavicles, arms and head go with it as they are
        axis = lean / np.maximum(angle, 1e-300)[:, None]
        leaned = np.concatenate([np.cos(angle / 2)[:, None], axis * np.sin(angle / 2)[:, None]], axis=1)
        was = pose.rotations[frames, chest]
        goal = pivot + _rodrigues(pose.positions[frames, chest] - pivot, axis, angle)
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
            motion, backed[j] = _within_limits(motion, before, solve, anatomy, name, frames, targets[j][frames], source_breaks)

    looks, face = {}, None
    for task in (t for t in tasks if isinstance(t, LookAt)):  # last: the head turns on the final trunk
        face = _face_axis(body, source.fk()) if face is None else face
        motion, looks[id(task)] = _look_at(motion, task, body, face)
    quality(report, tasks, body, goals.strategy, root, targets, weights, iterations, contacts, looks, obstacles, backed,
            anatomy, source_breaks, motion, source, source_fk, tolerance)
    report["time_s"] = time.perf_counter() - t0
    report["frames_per_s"] = n / report["time_s"]
    return motion, report


def _bend_hints(anatomy, rotations):
    """``{hand or foot: (F, 3)}`` which way its elbow or knee points where the capture holds the
    limb straight: knees forward, elbows back and out (in the body frames under ``rotations``)."""
    frames = anatomy.frames(rotations)
    pelvis, chest = frames["pelvis"], frames["chest"]
    out = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        out[f"{side}_foot"] = pelvis[:, :, 2]
        out[f"{side}_hand"] = -chest[:, :, 2] + sign * chest[:, :, 0]
    return out


def _limb_joints(body, name):
    """The limit roles of a hand's or foot's limb: (shoulder, elbow) or (hip, knee)."""
    side = name.split("_")[0]
    return (f"{side}_shoulder", f"{side}_elbow") if name in HANDS else (f"{side}_hip", f"{side}_knee")


def _rodrigues(v, axis, angle):
    """(N, 3) vectors ``v`` turned by ``angle`` (N,) radians about unit ``axis`` (N, 3)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(axis, v) * s + axis * np.einsum("ni,ni->n", axis, v)[:, None] * (1.0 - c)


def _swing(a, b):
    """(N, 4) shortest-arc unit quaternions turning directions ``a`` onto ``b`` (N, 3)."""
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    q = np.concatenate([1.0 + np.einsum("ni,ni->n", a, b)[:, None], np.cross(a, b)], axis=1)
    return q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-300)


def _smooth_up(x, frame_time, seconds=0.05):
    """(N,) ``x`` >= 0 smoothed over about ``seconds`` without going below it anywhere (a running
    maximum, then a Gaussian)."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d

    sigma = max(1.0, seconds / frame_time)
    return np.maximum(gaussian_filter1d(maximum_filter1d(x, int(4 * sigma) + 1), sigma, truncate=2.0), x)


def _within_limits(motion, before, solve, anatomy, name, frames, targets, source_breaks):
    """Bring a solved limb back within its anatomical limits (``mocap.anatomy``).

    Where the solution breaks a limit of the limb's joints (shoulder and elbow, or hip, knee and,
    the foot held as it was on the ground, ankle) that the capture kept: first turn the elbow or knee about the line from the shoulder (hip)
    to the wrist (ankle), which leaves the hand or foot where it is, by the smallest angle that
    keeps the limits, smoothed over frames (then exactly, where the smoothed turn is not
    enough); where no turn does, pull the target back towards the captured effector
    (``before``'s) to the largest fraction that keeps them (bisection, smoothed). ``solve(m,
    targets, frames, pole=None)`` re-solves the limb. Returns the motion and the frames changed.
    """
    from scipy.ndimage import gaussian_filter1d

    body = anatomy.body
    sk = body.skeleton
    roles = _limb_joints(body, name)
    upper, middle, end = body.joint(roles[0]), body.joint(roles[1]), body.effector(name)
    ankle = f"{name.split('_')[0]}_ankle"
    toe = [anatomy.ends[ankle]] if name in FEET and ankle in anatomy.ends else []
    roles += (ankle,) if toe else ()
    needed = sk.with_ancestors([upper, middle, end, body.joint("chest"), body.joint("pelvis")] + toe)
    cols = np.concatenate([np.arange(sk.channel_start[k], sk.channel_start[k] + sk.channel_count[k])
                           for k in body.path(body.limb(name)[0], end)])
    changed = []

    columns = np.full(sk.n_joints, -1)
    columns[needed] = np.arange(needed.size)

    def positions(m, f):
        """(N, K, 3) positions and (N, K, 4) rotations of the joints the limits need (``columns``)."""
        pose = m.fk(f, joints=needed)
        return pose.positions, pose.rotations

    def breaks(pose):
        return np.any(list(anatomy.broken(*pose, roles, columns).values()), axis=0)

    kept = ~np.any([source_breaks[r][frames] for r in roles], axis=0)  # the capture's own are not the edit's

    def redo(motion, at, targets_at, poles=None):
        fixed, _ = solve(before, targets_at, frames[at], pole=poles)
        channels = motion.channels.copy()
        channels[np.ix_(frames[at], cols)] = fixed.channels[np.ix_(frames[at], cols)]
        changed.append(frames[at])
        return motion.with_channels(channels)

    upper, middle, end = columns[upper], columns[middle], columns[end]  # from here on, columns of the pose

    def turned(full, at, angle):
        b, m, e = full[at, upper], full[at, middle], full[at, end]
        axis = (e - b) / np.maximum(np.linalg.norm(e - b, axis=1, keepdims=True), 1e-300)
        return b + _rodrigues(m - b, axis, angle)

    def smallest_turns(pose, bad):
        """(N,) the smallest of ``SWIVELS`` that keeps the limits at ``bad`` frames (NaN: none), 0 elsewhere."""
        full, rot = pose
        todo = np.flatnonzero(bad)
        turn = np.where(bad, np.nan, 0.0)
        if not todo.size:
            return turn
        angles = np.repeat(SWIVELS, todo.size)  # all candidates at once: (len(SWIVELS) * bad,)
        at = np.tile(todo, len(SWIVELS))
        trial, trial_rot = full[at], rot[at]
        trial[:, middle] = turned(full, at, angles)  # turning about the limb's line moves only the middle joint ...
        # ... and swings the lower bone, which carries the ankle's frame
        trial_rot[:, middle] = quat_mul(_swing(full[at, end] - full[at, middle], trial[:, end] - trial[:, middle]),
                                        rot[at, middle])
        ok = ~breaks((trial, trial_rot)).reshape(len(SWIVELS), todo.size)
        turn[todo] = np.where(ok.any(0), np.asarray(SWIVELS)[ok.argmax(0)], np.nan)
        return turn

    pose = positions(motion, frames)
    bad = breaks(pose) & kept
    if not bad.any():
        return motion, np.zeros(0, np.int64)
    turn = np.nan_to_num(smallest_turns(pose, bad))
    size = _smooth_up(np.abs(turn), motion.frame_time)
    sign = np.sign(gaussian_filter1d(turn, max(1.0, 0.05 / motion.frame_time), truncate=2.0))
    smooth = np.where(turn != 0, np.sign(turn), sign) * size
    at = np.flatnonzero(smooth != 0)
    if at.size:
        motion = redo(motion, at, targets[at], turned(pose[0], at, smooth[at]))
    for _ in range(2):  # where the smoothed turn falls short: the exact smallest turn from there, then less reach
        pose = positions(motion, frames)
        bad = breaks(pose) & kept
        if not bad.any():
            break
        turn = smallest_turns(pose, bad)
        at = np.flatnonzero(bad & ~np.isnan(turn))
        if at.size:
            motion = redo(motion, at, targets[at], turned(pose[0], at, turn[at]))
    bad = breaks(positions(motion, frames)) & kept
    if bad.any():  # no turn keeps the limits: the target comes back towards the capture
        captured = positions(before, frames)[0][:, end]
        lo, hi = np.zeros(bad.sum()), np.ones(bad.sum())
        for _ in range(BACK_OFF_STEPS):
            mid = 0.5 * (lo + hi)
            trial, _ = solve(before, captured[bad] + mid[:, None] * (targets[bad] - captured[bad]), frames[bad])
            ok = ~breaks(positions(trial, frames[bad]))
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        share = np.ones(frames.size)
        share[bad] = lo
        share = 1.0 - _smooth_up(1.0 - share, motion.frame_time)
        at = np.flatnonzero(share < 1.0)
        motion = redo(motion, at, captured[at] + share[at, None] * (targets[at] - captured[at]))
    return motion, np.unique(np.concatenate(changed))


def _lean(pivot, shoulder, target, reach):
    """(N, 3) rotation vectors about ``pivot`` (N, 3) that turn ``shoulder`` towards ``target``
    just enough to bring it within ``reach`` (N,) of it, at most ``MAX_LEAN``."""
    a, d = shoulder - pivot, target - pivot
    r, dist = np.linalg.norm(a, axis=1), np.linalg.norm(d, axis=1)
    axis = np.cross(a, d)
    phi = np.arctan2(np.linalg.norm(axis, axis=1), np.einsum("ni,ni->n", a, d))
    # |shoulder(theta) - target|^2 = r^2 + dist^2 - 2 r dist cos(phi - theta) <= reach^2
    kappa = (r * r + dist * dist - reach * reach) / np.maximum(2.0 * r * dist, 1e-300)
    theta = np.where(kappa <= np.cos(phi), 0.0, np.where(kappa >= 1.0, phi, phi - np.arccos(np.clip(kappa, -1.0, 1.0))))
    theta = np.minimum(theta, MAX_LEAN)
    return axis / np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-300) * theta[:, None]


def _at(positions, frames, joints):
    """positions[frames][:, joints] (frames: None for all; joints: an index or an array) without
    copying the other joints."""
    if frames is None:
        return positions[:, joints]
    return positions[frames, joints] if np.ndim(joints) == 0 else positions[frames[:, None], joints]


def _arm_length(body, hand, positions, frames=None):
    """(N,) the arm's length from the shoulder to the wrist in ``positions`` (F, J, 3) at ``frames``."""
    shoulder, wrist = body.limb(hand)
    return np.linalg.norm(np.diff(_at(positions, frames, body.path(shoulder, wrist)), axis=1), axis=2).sum(1)


def _leaned_shoulder(body, hand, positions, targets, frames=None):
    """(N, 3) where the shoulder goes when the trunk leans about its lowest spine joint towards
    ``targets`` (N, 3) (``_lean``: just enough for the arm, at most ``MAX_LEAN``); where it is
    without a spine joint between pelvis and chest."""
    spine = body.path("pelvis", "chest")
    shoulder = _at(positions, frames, body.limb(hand)[0])
    if spine.size <= 2:
        return shoulder
    pivot = _at(positions, frames, spine[1])
    lean = _lean(pivot, shoulder, targets, ARM_REACH * _arm_length(body, hand, positions, frames))
    angle = np.linalg.norm(lean, axis=1)
    return pivot + _rodrigues(shoulder - pivot, lean / np.maximum(angle, 1e-300)[:, None], angle)


def _root_shift(targets, strategy, priority, body, positions, frame_time):
    """(F, 3) where to move the pelvis so that hands with the ``root`` strategy come within
    reach of their targets after the trunk's lean: along the shortfall, across the ground or
    down (never up, the feet stay on it), priority-weighted over the hands and smoothed over
    about 0.1 s."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d

    total, weight = np.zeros((len(positions), 3)), np.zeros(len(positions))
    for hand in HANDS:
        j = body.effector(hand)
        if j not in targets or not (strategy[j] == "root").any():
            continue
        d = targets[j] - _leaned_shoulder(body, hand, positions, targets[j])
        dist = np.linalg.norm(d, axis=1)
        need = np.where(strategy[j] == "root", np.maximum(dist - ARM_REACH * _arm_length(body, hand, positions), 0.0), 0.0)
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
        arm = _arm_length(body, task.effector, positions, frames)
        blended = along(positions[frames, j], via, goal, w)
        d = np.linalg.norm(blended - positions[frames, body.limb(task.effector)[0]], axis=1)
        leaned = np.linalg.norm(blended - _leaned_shoulder(body, task.effector, positions, blended, frames), axis=1)
        strategy[:] = np.where(d <= arm, "limb", np.where(leaned <= ARM_REACH * arm * (1 + 1e-6), "trunk", "root"))
    elif task.effector not in HANDS:
        strategy[:] = "limb"
    goals.add(j, frames, goal, w, strategy, via)
