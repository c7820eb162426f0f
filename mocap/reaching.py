"""Reaching a point with a hand, a foot or the head: the targets along the way (through
waypoints, over obstacles' edges) and, for hands, the strategy of the original work's Alg. 4.9:
the arm alone within its length of the shoulder, the trunk leaning (about its lowest spine joint)
when that brings the shoulder within reach, else the pelvis carried towards the target too."""

import numpy as np

from mocap.contacts import UP
from mocap.edit_tasks import FEET, HANDS, STRATEGIES, smooth_up, window_weights
from mocap.planting import leg_length, move_root, pelvis_drop, raise_root
from mocap.rotations import rotate_about

ARM_REACH = 0.95  # of the arm's length: where the trunk puts a shoulder for a far target
MAX_LEAN = np.radians(30.0)  # the most the trunk leans about its lowest spine joint
MAX_ROOT_SHIFT = 0.4  # of the leg's length: how far a reach may carry the pelvis (the feet stay)
CLEARANCE = 0.05  # of the leg's length: how far over an obstacle's edge a waypoint goes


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


def window_target(task, what):
    """The task's target, one point per frame of its window (stop - start, 3)."""
    goal = np.asarray(task.target, np.float64)
    if goal.shape not in ((3,), (task.stop - task.start, 3)) or not np.isfinite(goal).all():
        raise ValueError(f"{what}: target must be finite, shaped (3,) or ({task.stop - task.start}, 3); found shape {goal.shape}")
    if task.ease_in < 0 or task.ease_out < 0:
        raise ValueError(f"{what}: ease_in and ease_out must be >= 0")
    return np.broadcast_to(goal, (task.stop - task.start, 3))


def waypoints(start, via, end, obstacles, clearance):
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


def plan_reach(goals, task, body, j, positions, obstacles):
    if task.strategy not in STRATEGIES:
        raise ValueError(f"Reach: strategy must be one of {STRATEGIES}, found {task.strategy!r}")
    if not task.priority > 0:
        raise ValueError(f"Reach {task.effector}: priority must be > 0")
    goal = window_target(task, f"Reach {task.effector}")
    via = np.asarray(task.via, np.float64).reshape(-1, 3) if len(task.via) else np.zeros((0, 3))
    if not np.isfinite(via).all():
        raise ValueError(f"Reach {task.effector}: via must be finite points")
    if obstacles:
        hold = min(task.start + task.ease_in, task.stop - 1) - task.start
        clearance = CLEARANCE * leg_length(body, positions)
        via = waypoints(positions[task.start, j], via, goal[hold], obstacles, clearance)
    frames = np.arange(task.start, task.stop)
    w = window_weights(len(positions), task.start, task.stop, task.ease_in, task.ease_out)[frames]
    strategy = np.full(frames.size, task.strategy, dtype=object)
    if task.effector in HANDS and task.strategy == "auto":  # the arm alone where it is long enough (Alg. 4.9)
        arm = arm_length(body, task.effector, positions, frames)
        blended = along(positions[frames, j], via, goal, w)
        d = np.linalg.norm(blended - positions[frames, body.limb(task.effector)[0]], axis=1)
        leaned = np.linalg.norm(blended - leaned_shoulder(body, task.effector, positions, blended, frames), axis=1)
        strategy[:] = np.where(d <= arm, "limb", np.where(leaned <= ARM_REACH * arm * (1 + 1e-6), "trunk", "root"))
    elif task.effector not in HANDS:
        strategy[:] = "limb"
    goals.add(j, frames, goal, w, strategy, via)


def lean_towards(pivot, shoulder, target, reach):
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


def arm_length(body, hand, positions, frames=None):
    """(N,) the arm's length from the shoulder to the wrist in ``positions`` (F, J, 3) at ``frames``."""
    shoulder, wrist = body.limb(hand)
    return np.linalg.norm(np.diff(_at(positions, frames, body.path(shoulder, wrist)), axis=1), axis=2).sum(1)


def leaned_shoulder(body, hand, positions, targets, frames=None):
    """(N, 3) where the shoulder goes when the trunk leans about its lowest spine joint towards
    ``targets`` (N, 3) (``lean_towards``: just enough for the arm, at most ``MAX_LEAN``); where it is
    without a spine joint between pelvis and chest."""
    spine = body.path("pelvis", "chest")
    shoulder = _at(positions, frames, body.limb(hand)[0])
    if spine.size <= 2:
        return shoulder
    pivot = _at(positions, frames, spine[1])
    lean = lean_towards(pivot, shoulder, targets, ARM_REACH * arm_length(body, hand, positions, frames))
    angle = np.linalg.norm(lean, axis=1)
    return pivot + rotate_about(shoulder - pivot, lean / np.maximum(angle, 1e-300)[:, None], angle)


def root_shift(targets, strategy, priority, body, positions, frame_time):
    """(F, 3) where to move the pelvis so that hands with the ``root`` strategy come within
    reach of their targets after the trunk's lean: along the shortfall, across the ground or
    down (never up, the feet stay on it), priority-weighted over the hands and smoothed over
    about 0.1 s."""
    from scipy.ndimage import gaussian_filter1d

    total, weight = np.zeros((len(positions), 3)), np.zeros(len(positions))
    for hand in HANDS:
        j = body.effector(hand)
        if j not in targets or not (strategy[j] == "root").any():
            continue
        d = targets[j] - leaned_shoulder(body, hand, positions, targets[j])
        dist = np.linalg.norm(d, axis=1)
        need = np.where(strategy[j] == "root", np.maximum(dist - ARM_REACH * arm_length(body, hand, positions), 0.0), 0.0)
        shift = d / np.maximum(dist, 1e-300)[:, None] * need[:, None]
        shift[:, UP] = np.minimum(shift[:, UP], 0.0)
        total += priority[j] * shift
        weight += priority[j] * (need > 0)
    shift = total / np.maximum(weight, 1e-300)[:, None]
    size = np.linalg.norm(shift, axis=1)
    if not size.any():
        return shift
    size = smooth_up(size, frame_time, 0.1)  # the size smoothed from above (so the shift is never short), the direction plainly
    direction = gaussian_filter1d(shift, max(1.0, 0.1 / frame_time), axis=0, truncate=2.0)
    return direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-300) * size[:, None]


def carry_pelvis(motion, pose, goals, priority, body, rounds=3):
    """Move the pelvis towards targets out of reach of arm and lean (``root_shift``), the feet
    held where they were (lowering the pelvis where they need it), in a few rounds since each
    lowering takes the shoulders further. Returns the motion, its FK and the largest shift."""
    start = pose.positions
    total = np.zeros((motion.n_frames, 3))
    held = np.zeros(motion.n_frames, bool)
    cap = MAX_ROOT_SHIFT * leg_length(body, start)
    for _ in range(rounds):
        shift = root_shift(goals.build(pose.positions)[0], goals.strategy, priority, body, pose.positions, motion.frame_time)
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
        motion = move_root(motion, body, shift)
        pose = motion.fk()
        drop = pelvis_drop(*goals.build(pose.positions)[:2], body, pose.positions, motion.frame_time)
        if drop.any():
            motion = raise_root(motion, body, -drop)
            pose = motion.fk()
    return motion, pose, float(np.linalg.norm(total, axis=1).max(initial=0.0))
