"""Reaching a point with a hand, a foot or the head, and how much of the body helps.

The target runs from the captured effector to the task's goal (through waypoints, over
obstacles' edges) by the window's weight. For a hand, the original work's Alg. 4.9 becomes
continuous in time: the trunk leans about its lowest spine joint and the pelvis is carried
towards the goal as far as the goal needs. The trunk is timed by the arm's shortfall: it sets in
where the hand's blended target leaves the arm's reach and is all there at the hold (the arm
leads, the trunk follows), eased; the pelvis is carried in one smooth move per window, eased in
and out along the window's weight and held over the hold, at most ``MAX_ROOT_SHIFT`` of the leg
(``UNREACHED_SHIFT`` where the goal stays out of reach) and within what the capture's own travel
leaves it (``mocap.edit.speed.Travel``); so neither ever switches on in one frame, and both end
with the window. The trunk leans at most ``MAX_LEAN``; what is still out of reach the arm points
at, straight, and the report calls unreached.
"""

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from mocap.arrays import norms, unit
from mocap.edit.limb import restarts
from mocap.edit.pose import consecutive
from mocap.kernels import carry as carry_kernels, limb as kernels, reach as kernels_reach
from mocap.edit.feet import sole_rests
from mocap.edit.speed import TRAVEL_S
from mocap.edit.tasks import FEET, HANDS, STRATEGIES, ease_frames, gaussian_weights, smooth_up, smoothstep, window_weights
from mocap.rotations import cross, quat_conj, quat_mul, rotate_about

ARM_REACH = 0.95  # of the arm's length: where the trunk and pelvis put a shoulder for a far target
MAX_LEAN = np.radians(30.0)  # the most the trunk leans about its lowest spine joint
LEAN_ONSET = np.radians(0.1)  # the least lean a hand's blended target must need for the trunk's to set in
MAX_ROOT_SHIFT = 0.3  # of the leg's length: how far a reach may carry the pelvis (the feet stay) ...
UNREACHED_SHIFT = 0.1  # ... and how far where even that leaves the goal out of reach
HELD_SLACK = 1e-6  # reaches (squared, and along up): how far outside its balls and the ground's plane a held carry may end
FIT_STEPS = 8  # halvings that find how much of a carry keeps the pelvis's travel within its bounds (to 1/256)
CLEARANCE = 0.05  # of the leg's length: how far over an obstacle's edge a waypoint goes
PATH_SAMPLES = 32  # points a curve through waypoints is sampled at, per piece
PATH_TENSION = 0.5  # of a Catmull-Rom spline's tangents at the waypoints: how widely the curve rounds each corner
SMOOTH_S = 0.1  # seconds: how the trunk's and the pelvis's share is smoothed over frames
CONE_LEANS = np.radians(np.arange(0.0, 30.1, 2.5))  # leans tried, smallest first, where the shoulder's cone is the limit
CONE_SWIVELS = np.radians(np.arange(0.0, 360.0, 10.0))  # the elbow's places about the shoulder-target line tried for each


class ReachPlan(NamedTuple):
    """One reach: its ``task``, effector ``joint``, window ``frames`` (N,), the effector's
    weights ``w`` (N,) and the pelvis's ``body_w`` (N,) (eased more gently: it carries more
    mass), ``goal`` (N, 3), waypoints ``via`` (K, 3) on the way to it and
    ``via_out`` (K', 3) on the way back (listed, as ``via``, from the capture's side), the
    ``pole`` (N, 3) its elbow or knee turns towards (None: none), and its ``eases`` ``(in, out)``
    frames: the task's, or longer where the speed governor lengthened them (``w`` and ``body_w``
    are over them)."""

    task: object
    joint: int
    frames: np.ndarray
    w: np.ndarray
    body_w: np.ndarray
    goal: np.ndarray
    via: np.ndarray
    via_out: np.ndarray
    pole: np.ndarray | None = None
    eases: tuple = (0, 0)

    def targets(self, start):
        """(N, 3) the blended targets from the effector's positions ``start`` (N, 3): through
        ``via`` until the hold ends, then back through ``via_out``."""
        if not len(self.via) and not len(self.via_out):  # (straight both ways: ``along``'s, in one)
            return start + self.w[:, None] * (self.goal - start)
        out = (self.w >= self.w.max(initial=0.0)).nonzero()[0][-1] + 1 if len(self.w) else 0  # the first frame leaving the hold
        return np.concatenate([along(start[:out], self.via, self.goal[:out], self.w[:out]),
                               along(start[out:], self.via_out, self.goal[out:], self.w[out:])])


def along(start, via, end, w):
    """(N, 3) points at fraction ``w`` (N,) of the length of the paths from ``start`` through the
    waypoints ``via`` (K, 3) to ``end`` (N, 3): straight without waypoints, else the smooth curve
    through them (``smooth_path``), so the effector never turns a corner in one frame."""
    if not len(via) or not len(start):  # (none: a hold to the window's end, with no ease out)
        return start + w[:, None] * (end - start)
    points = np.concatenate([start[:, None], np.broadcast_to(via, (len(start),) + via.shape), end[:, None]], axis=1)
    curve = smooth_path(points)
    seg = norms(np.diff(curve, axis=1))
    cum = np.concatenate([np.zeros((len(start), 1)), np.cumsum(seg, axis=1)], axis=1)
    s = w * cum[:, -1]
    k = np.clip((cum[:, 1:] < s[:, None]).sum(1), 0, seg.shape[1] - 1)
    rows = np.arange(len(start))
    t = np.where(seg[rows, k] > 0, (s - cum[rows, k]) / np.maximum(seg[rows, k], 1e-300), 0.0)
    return curve[rows, k] + t[:, None] * (curve[rows, k + 1] - curve[rows, k])


def smooth_path(points, samples=PATH_SAMPLES):
    """(N, (P - 1) * samples + 1, 3) the curves through ``points`` (N, P, 3), sampled: cubic
    Hermite pieces whose tangent at each inner point is along the chord of its neighbours, each
    piece's scaled to its own length and by ``PATH_TENSION`` (a chordal cardinal spline: it turns
    each corner smoothly, no longer than the corner's polyline by much, and starts and ends along
    its end pieces)."""
    d = np.diff(points, axis=1)  # (N, P - 1, 3)
    length = norms(d)
    across = points[:, 2:] - points[:, :-2]  # (N, P - 2, 3): the inner points' tangents' directions
    span = np.maximum(length[:, :-1] + length[:, 1:], 1e-300)[..., None]
    inner = PATH_TENSION * across / span  # per unit of a piece's length
    t0 = np.concatenate([d[:, :1], inner * length[:, 1:, None]], axis=1)  # (N, P - 1, 3) each piece's start tangent
    t1 = np.concatenate([inner * length[:, :-1, None], d[:, -1:]], axis=1)  # and end tangent
    u = np.linspace(0.0, 1.0, samples + 1)[:-1]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    a, b = points[:, :-1, None], points[:, 1:, None]  # (N, P - 1, 1, 3)
    pieces = (h00[:, None] * a + h10[:, None] * t0[:, :, None] + h01[:, None] * b + h11[:, None] * t1[:, :, None])
    return np.concatenate([pieces.reshape(len(points), -1, 3), points[:, -1:]], axis=1)


def arc_targets(start, center, goal, w, reach=None):
    """(N, 3) points at fraction ``w`` (N,) of the way from ``start`` to ``goal`` (N, 3) around
    ``center`` (N, 3): the direction from it turned along the great circle (slerp), the distance
    changed linearly, towards at most ``reach`` where given."""
    a, g = start - center, goal - center
    ra, rg = norms(a), norms(g)
    ua, ug = a / np.maximum(ra, 1e-300)[:, None], g / np.maximum(rg, 1e-300)[:, None]
    angle = np.arccos(np.clip(np.einsum("ni,ni->n", ua, ug), -1.0, 1.0))
    sin = np.sin(angle)
    straight = sin < 1e-6  # (nearly) the same or opposite directions: a plain blend
    k0 = np.where(straight, 1.0 - w, np.sin((1.0 - w) * angle) / np.maximum(sin, 1e-300))
    k1 = np.where(straight, w, np.sin(w * angle) / np.maximum(sin, 1e-300))
    direction = k0[:, None] * ua + k1[:, None] * ug
    direction = unit(direction)
    end = rg if reach is None else np.minimum(rg, reach)
    return center + direction * (ra + w * (end - ra))[:, None]


def window_target(task, what, key="target"):
    """The task's target (or another of its points, ``key``; a pole may have rows of NaN), one
    point per frame of its window (stop - start, 3)."""
    goal = np.asarray(getattr(task, key), np.float64)
    given = goal[~np.isnan(goal).all(-1)] if key == "pole" and goal.ndim == 2 else goal
    if goal.shape not in ((3,), (task.stop - task.start, 3)) or not np.isfinite(given).all():
        raise ValueError(f"{what}: {key} must be finite, shaped (3,) or ({task.stop - task.start}, 3); found shape {goal.shape}")
    return np.broadcast_to(goal, (task.stop - task.start, 3))


def waypoints(start, via, end, obstacles, clearance, up):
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
            top = up.height(np.array([box.lo, box.hi], np.float64)).max()  # (along the clip's up axis)
            if up.height(hit) >= top - 1e-9:  # comes in from above: nothing to step over
                continue
            lift = hit + (top + clearance - up.height(hit)) * up.vector
            faces = np.isclose(hit, box.lo) * -1.0 + np.isclose(hit, box.hi) * 1.0
            faces[up.axis] = 0.0
            lift += faces * clearance  # out from the face it came in through
            out.append(lift)
        if k < len(points) - 2:
            out.append(q)
    return np.array(out, np.float64).reshape(-1, 3)


def plan_reach(task, body, positions, obstacles, frame_time, leg, up):
    """The ``ReachPlan`` of a ``Reach`` over the clip's current ``positions`` (F, J, 3)."""
    if task.strategy not in STRATEGIES:
        raise ValueError(f"Reach: strategy must be one of {STRATEGIES}, found {task.strategy!r}")
    if not task.priority > 0:
        raise ValueError(f"Reach {task.effector}: priority must be > 0")
    goal = window_target(task, f"Reach {task.effector}")
    if task.pole is not None and task.effector not in FEET + HANDS:
        raise ValueError(f"Reach {task.effector}: a pole is for a hand or foot (its elbow or knee)")
    pole = None if task.pole is None else window_target(task, f"Reach {task.effector}", "pole")
    via = np.asarray(task.via, np.float64).reshape(-1, 3) if len(task.via) else np.zeros((0, 3))
    if not np.isfinite(via).all():
        raise ValueError(f"Reach {task.effector}: via must be finite points")
    j = body.effector(task.effector)
    ease_in, ease_out = ease_frames(task, frame_time)
    via_out = via
    if obstacles:  # over their edges both ways: a foot's sole (its ankle's rest height under the ankle)
        below = sole_rests(body, (task.effector,), positions, up, leg)[task.effector][0] * up.vector if task.effector in FEET else 0.0
        hold = min(task.start + ease_in, task.stop - 1) - task.start
        leave = max(task.stop - 1 - ease_out, task.start) - task.start
        via, via_out = (waypoints(a - below, v - below, b - below, obstacles, CLEARANCE * leg, up) + below for a, v, b in
                        ((positions[task.start, j], via, goal[hold]), (positions[task.stop - 1, j], via, goal[leave])))
    frames = np.arange(task.start, task.stop)
    w = window_weights(len(positions), task.start, task.stop, ease_in, ease_out)[frames]
    body_w = window_weights(len(positions), task.start, task.stop, ease_in, ease_out, smoothstep)[frames]
    return ReachPlan(task, j, frames, w, body_w, goal, via, via_out, pole, (ease_in, ease_out))


def retimed(plan, eases, n_frames):
    """The ``ReachPlan`` eased in and out over ``eases`` ``(in, out)`` frames instead, in a clip of ``n_frames``."""
    a, b = plan.task.start, plan.task.stop
    return plan._replace(w=window_weights(n_frames, a, b, *eases)[plan.frames],
                         body_w=window_weights(n_frames, a, b, *eases, smoothstep)[plan.frames], eases=tuple(eases))


def arm_length(body, hand, positions):
    """The length of the limb ``hand`` ends (an arm's from the shoulder to the wrist; a foot's leg,
    the head's neck: ``Humanoid.limb``), in the first frame of ``positions`` (N, J, 3) (the bones
    are rigid)."""
    shoulder, wrist = body.limb(hand)
    chain = positions[0, body.path(shoulder, wrist)]
    return float(norms(chain[1:] - chain[:-1]).sum())  # (np.diff's numbers, without its cost: called a few times a reach)


def lean_towards(pivot, shoulder, target, reach):
    """(N, 3) rotation vectors about ``pivot`` (N, 3) that turn ``shoulder`` towards ``target``
    just enough to bring it within ``reach`` (N,) of it, at most ``MAX_LEAN``."""
    a, d = shoulder - pivot, target - pivot
    r, dist = norms(a), norms(d)
    axis = cross(a, d)
    phi = np.arctan2(norms(axis), np.einsum("ni,ni->n", a, d))
    # |shoulder(theta) - target|^2 = r^2 + dist^2 - 2 r dist cos(phi - theta) <= reach^2
    kappa = (r * r + dist * dist - reach * reach) / np.maximum(2.0 * r * dist, 1e-300)
    theta = np.where(kappa <= np.cos(phi), 0.0, np.where(kappa >= 1.0, phi, phi - np.arccos(np.clip(kappa, -1.0, 1.0))))
    theta = np.minimum(theta, MAX_LEAN)
    return unit(axis) * theta[:, None]


@lru_cache(maxsize=16)
def spine_of(body):
    """The spine joints that lean, lowest first (above the pelvis, up to the chest, each with
    three rotation channels); empty where the skeleton has none (worked out once a body: shared)."""
    spine = body.path("pelvis", "chest")[1:]
    return spine[(body.skeleton.rot_cols[spine] >= 0).all(1)]


def _hand_leans(plan, body, positions, blended=(False,)):
    """(B, N, 3) for each of ``blended`` (B,): the lean that would bring the goal (True: the hand's
    blended target) within reach of the shoulder over the plan's window: ``ARM_REACH`` of the arm
    (blended: from as far as the capture's arm reaches, up to that as the hand's weight grows);
    in one ``lean_towards``."""
    spine = spine_of(body)
    if not spine.size:
        return np.zeros((len(blended), plan.frames.size, 3))
    p = positions[consecutive(plan.frames)]  # (a view: the window is consecutive)
    hand = plan.task.effector
    shoulder, reach = p[:, body.limb(hand)[0]], np.full(plan.frames.size, ARM_REACH * arm_length(body, hand, p))
    goals, reaches = [], []
    for b in blended:
        goals.append(plan.targets(p[:, plan.joint]) if b else plan.goal)
        reaches.append(reach + (1.0 - plan.w) * np.maximum(norms(p[:, plan.joint] - shoulder) - reach, 0.0) if b else reach)
    k = len(blended)
    return lean_towards(np.tile(p[:, spine[0]], (k, 1)), np.tile(shoulder, (k, 1)), np.concatenate(goals),
                        np.concatenate(reaches)).reshape(k, -1, 3)


def _leaned_shoulder(plan, body, p, lean):
    """(N, 3) a hand's shoulder over the plan's window once the trunk leans by ``lean`` (N, 3)
    about its lowest spine joint, from the window's positions ``p`` (N, J, 3)."""
    shoulder, spine = p[:, body.limb(plan.task.effector)[0]], spine_of(body)
    if not spine.size:
        return shoulder
    angle = norms(lean)
    pivot = p[:, spine[0]]
    return pivot + rotate_about(shoulder - pivot, lean / np.maximum(angle, 1e-300)[:, None], angle)


def _leaned(plan, body, p, reach):
    """(N, 3) a hand's shoulder over the plan's window once the trunk leans to bring the goal within
    ``reach`` of it, from the window's positions ``p`` (N, J, 3): ``_leaned_shoulder`` of
    ``_hand_leans``' lean, in one pass (``kernels.carry.leaned_shoulder``)."""
    spine, shoulder = spine_of(body), body.limb(plan.task.effector)[0]
    if not spine.size:
        return p[:, shoulder]
    out = np.empty((len(p), 3))
    carry_kernels.leaned_shoulder(out, np.ascontiguousarray(p, np.float64), int(spine[0]), int(shoulder),
                                  np.ascontiguousarray(plan.goal, np.float64), float(reach), MAX_LEAN)
    return out


def _blend(n, plans, values, weights):
    """(..., F, 3) the priority-weighted blend of per-plan values (N_k, 3), each scaled by its
    ``weights`` (..., N_k), never more than the strongest."""
    lead = weights[0].shape[:-1] if plans else ()
    total, weight = np.zeros(lead + (n, 3)), np.zeros(lead + (n,))
    for plan, v, w in zip(plans, values, weights):
        total[..., plan.frames, :] += plan.task.priority * w[..., None] * v
        weight[..., plan.frames] += plan.task.priority * w
    return total / np.maximum(weight, 1.0)[..., None] if plans else total


def _smooth(v, frame_time):
    """(N, ...) ``v`` smoothed over its frames: a Gaussian of ``SMOOTH_S`` (at least a frame),
    ``scipy.ndimage.gaussian_filter1d``'s numbers (truncated at 2 sigma, the ends held) in one pass."""
    v = np.ascontiguousarray(v, np.float64)
    out = np.empty_like(v)
    carry_kernels.smooth_nearest(out.reshape(len(v), -1), v.reshape(len(v), -1), gaussian_weights(max(1.0, SMOOTH_S / frame_time)))
    return out


def _hands(plans, body, strategies):
    return [p for p in plans if p.task.effector in HANDS and p.task.strategy in strategies]


def carry_profiles(plans, body, positions, up, leg, frame_time, travel):
    """{k: (N_k, 3)} the whole carry of the pelvis (``carry_profile``, before any share of it is
    taken back) for each of ``plans`` (by its index) whose hand's goal may lie beyond the arm and
    the trunk's lean (hands with the ``auto`` strategy), over the clip's world ``positions`` (F, J, 3):
    brought within reach of the leaned shoulder, within ``travel``'s bounds
    (``mocap.edit.speed.Travel``)."""
    pelvis, out = positions[:, body.joint("pelvis")], {}
    for i, plan in enumerate(plans):
        if plan.task.effector not in HANDS or plan.task.strategy != "auto":
            continue
        p = positions[consecutive(plan.frames)]
        reach = ARM_REACH * arm_length(body, plan.task.effector, p)
        shoulder = _leaned(plan, body, p, reach)
        k = 2 * max(1, int(round(TRAVEL_S / frame_time)))  # (the steps across the window's edges)
        a, b = max(int(plan.frames[0]) - k, 0), min(int(plan.frames[-1]) + 1 + k, len(positions))
        around = pelvis[a:b].copy()

        def fits(carry, a=a, around=around, at=plan.frames - a, room=travel.room(around, a)):  # the pelvis carried
            moved = around.copy()  # (so travels within its bounds)
            moved[at] += carry
            return travel.within(moved, room, a)

        out[i] = carry_profile(plan.goal - shoulder, reach, plan.w, up, leg, frame_time, fits)
    return out


def pelvis_carry(plans, n_frames, carries, shares):
    """(F, 3) how far to carry the pelvis for hands whose goals lie beyond the arm and the
    trunk's lean, across the ground or down (never up, the feet stay on it): over each window
    one smooth move (``carry_profile``), eased in and out along the reach's weights and held
    still in between, at most ``MAX_ROOT_SHIFT`` of the leg, less for a goal it cannot bring
    within reach (a body does not lunge at what it cannot reach), and keeping the pelvis's
    travel within its bounds. carries: ``carry_profiles(plans, ...)``; shares: (R,) of each of
    ``plans``' carry to keep."""
    kept = [plans[k] for k in carries]
    return _blend(n_frames, kept, [shares[k] * c for k, c in carries.items()], [p.w for p in kept])


def carry_profile(ahead, reach, w, up, leg, frame_time, fits):
    """(N, 3) a window's carry at full weight for a goal ``ahead`` (N, 3) of the shoulder: the
    carry is the body's weights ``w`` (N,) times it, so eased in and out and held while ``w`` is
    1 (a carry that follows the shortfall frame by frame peaks and turns back inside the hold as
    the body walks on, then stops dead).
    Held: the least carry that brings the goal (smoothed over frames) within ``reach`` in every
    held frame (``held_carry``); the ease in from halfway (``w`` 0.5) and the ease out add what
    the goal still needs beyond it, smoothed (a body running past the goal leans in to it and
    after it, and the arm is not left to fold or open at full stretch in a frame at the hold's
    edges). Where no carry within ``MAX_ROOT_SHIFT`` of the ``leg`` holds the goal
    in reach: the held frames' mean shortfall alone, at most that where the median held frame
    needs no more, else ``UNREACHED_SHIFT``. Then scaled down (by bisection, ``FIT_STEPS``)
    until ``fits`` (a carry (N, 3) -> bool) says the pelvis so carried travels within its
    bounds."""
    held = w >= 1.0
    need = _shortfall(ahead, reach, up.vector)
    if not held.any() or not need.any():
        return np.zeros_like(ahead)
    carry = held_carry(_smooth(ahead, frame_time)[held], reach, up.vector) if need[held].any() else np.zeros(3)
    cap = MAX_ROOT_SHIFT * leg
    if carry is None or norms(carry[None])[0] > cap:
        carry = need[held].mean(0)
        cap = cap if np.median(norms(need[held])) <= cap else UNREACHED_SHIFT * leg
        full = np.tile(carry, (len(w), 1))
    else:
        leans = (np.arange(len(w)) > np.flatnonzero(held)[-1]) | (w >= 0.5)  # (the ease in from halfway, and out)
        full = carry + _smooth(_shortfall(ahead - carry, reach, up.vector) * leans[:, None], frame_time)
    full *= min(1.0, cap / max(norms(w[:, None] * full).max(), 1e-300))
    if fits(w[:, None] * full):
        return full
    lo, hi = 0.0, 1.0
    for _ in range(FIT_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid * w[:, None] * full) else (lo, mid)
    return lo * full


def _shortfall(ahead, reach, up):
    """(N, 3) how far towards points ``ahead`` (N, 3) a shoulder must go to bring them within
    ``reach``, never along ``up`` (3,, a unit axis: ``Up.vector``); in one pass (``kernels.carry.shortfall``)."""
    axis = 0 if up[0] else 1 if up[1] else 2
    out = np.empty((len(ahead), 3))
    carry_kernels.shortfall(out, np.ascontiguousarray(ahead, np.float64), float(reach), axis, float(up[axis]))
    return out


def held_carry(ahead, reach, up):
    """(3,) the shortest shift, never along ``up`` (3,), that brings every point ``ahead`` (H, 3)
    within ``reach`` of it: the farthest point's own least shift where that does, else
    scipy's SLSQP on the intersection of those balls; None where none does (``HELD_SLACK``; at once
    where ``_beyond`` shows it)."""
    c = ahead / reach  # (in reaches: the balls' radius is 1)
    worst = _shortfall(c[np.argmax(norms(c))][None], 1.0, up)[0]
    if (((c - worst) ** 2).sum(1) <= 1.0 + 1e-9).all():
        return worst * reach
    if _beyond(c, up):
        return None
    from scipy.optimize import minimize  # (only here: its import is 0.2-0.35 s)

    cons = [{"type": "ineq", "fun": lambda x: 1.0 - ((c - x) ** 2).sum(1), "jac": lambda x: 2.0 * (c - x)},
            {"type": "ineq", "fun": lambda x: np.array([-(x @ up)]), "jac": lambda x: -up[None]}]
    x0 = c.mean(0)
    x0 -= max(float(x0 @ up), 0.0) * up
    out = minimize(lambda x: x @ x, x0, jac=lambda x: 2.0 * x, constraints=cons, method="SLSQP")
    x = out.x
    return x * reach if out.success and (((c - x) ** 2).sum(1) <= 1.0 + HELD_SLACK).all() and x @ up <= HELD_SLACK else None


def _beyond(c, up):
    """Whether no shift x with x . up <= ``HELD_SLACK`` comes within 1 + ``HELD_SLACK`` (squared)
    of every point ``c`` (H, 3), shown by two of them (the highest, each paired with itself and
    then along a walk to the farthest point): for any such x, the mean square distance to a pair
    is the pair's spread plus the square distance to its midpoint m, itself at least m . up -
    ``HELD_SLACK`` (a goal too high, or held frames too far apart, for any carry; SLSQP took up to
    15 ms to fail on them)."""
    i = int(np.argmax(c @ up))
    pairs = [(i, i)]
    for _ in range(3):
        j = int(np.argmax(((c - c[i]) ** 2).sum(1)))
        pairs.append((i, j))
        i = j
    for a, b in pairs:
        m, spread = 0.5 * (c[a] + c[b]), 0.25 * ((c[a] - c[b]) ** 2).sum()
        if spread + max(m @ up - HELD_SLACK, 0.0) ** 2 > 1.0 + 2.0 * HELD_SLACK:  # (past it by HELD_SLACK: rounding)
            return True
    return False


def cone_lean(plan, body, anatomy, positions, rotations, frame_time):
    """(N, 3) the lean (as ``lean_towards``'s, towards the target) that lets a hand's upper arm
    point within its shoulder's cone (``anatomy``: ``mocap.anatomy.Anatomy``) at the hand's
    blended targets over the plan's window, with the elbow bent as the target's distance has it
    and swung anywhere about the shoulder-target line: the smallest of ``CONE_LEANS`` that does
    (the largest where none does), smoothed and ramped (``MAX_LEAN`` over the shorter ease at
    most, none beyond the window), its axis smoothed as it leans; none where the pose now admits the targets or its own arm
    breaks the cone, nor for a goal beyond the arm while held or one with waypoints. A body
    walking past a goal above it leans back to it: the chest carries the cone (its back half
    stops short of overhead) and the lean brings the shoulder under the goal. positions,
    rotations: (F, J, 3), (F, J, 4) the clip's world pose."""
    spine, n = spine_of(body), plan.frames.size
    at = consecutive(plan.frames)
    p, r = positions[at], rotations[at]
    shoulder, elbow, wrist = body.path(*body.limb(plan.task.effector))
    upper, lower = norms(p[0, [elbow, wrist]] - p[0, [shoulder, elbow]])
    if not spine.size or len(plan.via) or (norms(plan.goal - p[:, shoulder]) > upper + lower)[plan.w >= 1.0].any():
        return np.zeros((n, 3))  # (a goal out of reach is the reach lean's, and its arm goes round: ``arc_targets``)
    pivot, target, chest = p[:, spine[0]], plan.targets(p[:, plan.joint]), r[:, body.joint("chest")]
    axis = unit(cross(p[:, shoulder] - pivot, target - pivot))
    role = f"{plan.task.effector.split('_')[0]}_shoulder"
    columns = np.full(body.skeleton.n_joints, 2)
    columns[[shoulder, elbow]] = (0, 1)  # (the chest's rotation in column 2: it carries the cone's frame)
    own = anatomy.broken(p, r, (role,))[role]  # (where the arm as it is breaks the cone, the capture's limit is not the edit's)
    need, rows = np.where(own, 0.0, CONE_LEANS[-1]), np.flatnonzero(~own)
    for lean in CONE_LEANS:  # (each on the rows no smaller lean lets in)
        moved = pivot[rows] + rotate_about(p[rows, shoulder] - pivot[rows], axis[rows], np.full(rows.size, lean))
        turn = np.concatenate([np.full((rows.size, 1), np.cos(0.5 * lean)), axis[rows] * np.sin(0.5 * lean)], axis=1)
        way = target[rows] - moved
        dist = norms(way)
        line = way / np.maximum(dist, 1e-300)[:, None]
        cos = (upper * upper + dist * dist - lower * lower) / np.maximum(2.0 * upper * dist, 1e-300)
        bend = np.arccos(np.clip(cos, -1.0, 1.0))[None, :, None]  # (the upper arm's angle from the line)
        side = unit(cross(line, np.eye(3)[np.argmin(np.abs(line), axis=1)]))  # (a direction across the line)
        around = np.cos(CONE_SWIVELS)[:, None, None] * side + np.sin(CONE_SWIVELS)[:, None, None] * cross(line, side)
        elbows = (moved + upper * (np.cos(bend) * line + np.sin(bend) * around)).reshape(-1, 3)  # (S * rows, 3)
        base = np.tile(moved, (CONE_SWIVELS.size, 1))
        chest_turned = np.tile(quat_mul(turn, chest[rows]), (CONE_SWIVELS.size, 1))
        broken = anatomy.broken(np.stack([base, elbows, base], axis=1), np.repeat(chest_turned[:, None], 3, axis=1), (role,),
                                columns)[role].reshape(CONE_SWIVELS.size, rows.size)
        fits = ~broken.all(0)
        need[rows[fits]] = lean
        rows = rows[~fits]
        if not rows.size:
            break
    if not need.any():
        return np.zeros((n, 3))
    out = np.empty(n)  # (rising ahead of the need and back after it within the window, a whole lean over the shorter ease)
    kernels.ramped(out, smooth_up(need, frame_time), restarts(plan.frames), MAX_LEAN / max(min(ease_frames(plan.task, frame_time)), 1))
    return unit(_smooth(axis * out[:, None], frame_time)) * out[:, None]  # (the axis weighted by the lean: no flip where it is slight)


class TrunkLean(NamedTuple):
    """``trunk_lean``'s lean, each timing of it laid by ``kernels.reach.timed_leans``: ``coned`` (F, 3)
    the cones' blended leans; for each of P hands' plans its window's first frame ``starts`` (P,),
    ``sizes`` (P,), ``priorities`` (P,), ``late`` (P,) bool (timed by the arm's shortfall; else over
    the whole ease whatever the lateness), ``held`` (P, 2) and ``edges`` (P, 2) (``kernels.reach.lean_timing``'s);
    ``ramps`` (sum N,) the windows' linear ramps and ``values`` (sum N, 3) the smoothed leans, the
    plans' rows one after another."""

    coned: np.ndarray
    starts: np.ndarray
    sizes: np.ndarray
    priorities: np.ndarray
    late: np.ndarray
    held: np.ndarray
    edges: np.ndarray
    ramps: np.ndarray
    values: np.ndarray


def trunk_lean(plans, body, anatomy, positions, rotations, frame_time):
    """The ``TrunkLean`` of rotation vectors the trunk leans by (world axes, about its lowest
    spine joint) for hands whose goals lie beyond the arm from where the shoulder now is, timed by
    the arm's shortfall (``kernels.reach.lean_timing``, each lateness): the arm leads, the trunk adds what it
    falls short by (the hand's blended target beyond its reach by ``LEAN_ONSET``) and comes back
    as the arm does. For a goal the arm still cannot reach once leaned, the body goes with the
    arm from the start (over the whole ease, as the pelvis's carry). A goal within reach that the
    shoulder's cone does not admit leans the trunk as its blended targets need (``cone_lean``: the
    ``anatomy``'s cone; ``rotations`` (F, J, 4) the world rotations with ``positions`` (F, J, 3)).
    None where no goal needs a lean."""
    plans = _hands(plans, body, ("auto", "trunk"))
    both = [_hand_leans(plan, body, positions, (False, True)) for plan in plans]  # (to the goal, to the blended target)
    leans = [_smooth(lean, frame_time) for lean, _ in both]
    cones = [cone_lean(plan, body, anatomy, positions, rotations, frame_time) for plan in plans]
    if not any(lean.any() for lean in leans + cones):
        return None  # (no hand's goal needs the trunk: no lean, however late)
    shares, late, ramps = [], [], []
    for plan, lean, (_, towards) in zip(plans, leans, both):
        p = positions[consecutive(plan.frames)]
        held = plan.w >= plan.w.max()
        late.append((norms(plan.goal - _leaned_shoulder(plan, body, p, lean)) <= arm_length(body, plan.task.effector, p))[held].all())
        ramps.append(np.empty(plan.frames.size))
        shares.append(kernels_reach.lean_timing(ramps[-1], plan.task.start, plan.task.stop, *plan.eases, np.ascontiguousarray(towards),
                                                LEAN_ONSET))
    coned = _blend(len(positions), plans, cones, [np.ones(p.frames.size) for p in plans]) if any(c.any() for c in cones) \
        else np.zeros((len(positions), 3))  # (timed by the targets already; none: the blend's zeros)
    return TrunkLean(coned, np.array([p.frames[0] for p in plans], np.int64), np.array([p.frames.size for p in plans], np.int64),
                     np.array([p.task.priority for p in plans], np.float64), np.array(late, bool),
                     np.array([s[:2] for s in shares], np.int64), np.array([s[2:] for s in shares], np.float64),
                     np.concatenate(ramps), np.ascontiguousarray(np.concatenate(leans)))


def lean_rotations(lean, spine, rotations, parent_rotations):
    """(N, S, 4) local rotations of the spine joints (S,) that turn the trunk by ``lean`` (N, 3)
    rotation vectors in world axes, shared evenly: joint i turns by (i + 1) / S of it. rotations:
    (N, S, 4) their world rotations now; parent_rotations: (N, 4) the lowest one's parent's."""
    angle = norms(lean)
    axis = lean / np.maximum(angle, 1e-300)[:, None]
    half = 0.5 * angle[:, None] * np.arange(1, spine.size + 1) / spine.size  # (N, S)
    turn = np.concatenate([np.cos(half)[..., None], axis[:, None] * np.sin(half)[..., None]], axis=-1)
    world = np.concatenate([parent_rotations[:, None], quat_mul(turn, rotations)], axis=1)  # (N, S + 1, 4)
    return quat_mul(quat_conj(world[:, :-1]), world[:, 1:])
