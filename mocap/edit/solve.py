"""``edit(motion, tasks)``: every task solved on one working pose, in one pass.

The order: the default eases timed by the way to travel (``mocap.edit.timing``), the ground (a
raised or sloped floor lifts the body), the pelvis carried towards far reach goals, the feet
(contacts held heel and toe, reaching feet, the legs re-solved wherever the pelvis moved, the pelvis
lowered where a held foot is out of reach), the trunk's lean, the arms and other reaching chains
(each limb in closed form from the pose so far, its elbow or knee turning about its own hinge, then
brought within its joint limits; other chains by FABRIK), the head's look-at last, and the quality
report. Frames no task touches, and joints no task moves, stay bit-identical.
"""

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from mocap.anatomy import Anatomy
from mocap.chains import TOLERANCE, check_settings
from mocap.messages import shown
from mocap.edit import collide, feet as feet_
from mocap.up_axis import Up, detect_up
from mocap.edit.limb import BENT, bends, bone_scale, hinge_axis, homed_sides, pole_axes, soft_onset, two_bone
from mocap.edit.limits import limb_checks, limb_roles, set_checked, within_limits
from mocap.edit.look import head_axes, look_at, turn_trunk
from mocap.edit.pose import SAME, WorkingPose, consecutive, gather
from mocap.edit.reach import arc_targets, arm_length, carry_profiles, pelvis_carry, plan_reach, retimed, spine_of, trunk_lean
from mocap.edit.report import EXTRA_DIPS, quality
from mocap.edit.speed import GOVERNOR, MIN_JERK_PEAK, SourceSpeeds, Travel, over_bounds, overspeed, turns
from mocap.edit.tasks import (FEET, HANDS, LookAt, PlantFeet, Reach, blend_frames, ease_frames, finite, window, window_weights)
from mocap.edit.timing import timed
from mocap.humanoid import humanoid
from mocap import threads
from mocap.kernels import feet as kernels_feet, limb as kernels_limb, reach as kernels_reach
from mocap.ik import chain_rotations
from mocap.arrays import norms, percentile
from mocap.rotations import bounds, quat_conj, quat_mul, slerp

FAR_LEGS = 1000  # leg lengths: how far outside the clip's bounding box a target or floor may lie
CARRY_TRIES = 4  # passes that carry the pelvis less where the legs strain or it travels too fast
SWIVEL_SHARE = 0.75  # of the shoulder's (hip's) speed bound: the fastest a limit's swivel of the elbow (knee) turns
PULL_SPEED = 1.0  # leg lengths per second: the fastest a limit pulls a target back towards safety, and lets it go
GOVERN_TRIES = 3  # solves of an out-of-reach arm, each going less of the way where it turned too fast
GOVERN_MARGIN = 0.9  # of the bound: where a governed arm aims its peak speed
GOVERN_EASE = 0.4  # of the window: the longest a governed arm's ease in (and out) grows
GOVERN_ROUNDING = 1e-6  # of the bound: an arm whose elbow the solve's step clamp holds at it measures up to this over it
LEAN_LATENESS = (1.0, 0.75, 0.5, 0.25)  # shares of the way to the arm's shortfall the trunk's lean waits, tried in turn
ROBUST_PERCENTILE = 99.5  # of a joint's speeds in the source: its robust peak (a capture's rare spikes left out)
CARRIES = (1.0, 0.5, 0.35, 0.25, 0.18, 0.1)  # shares of its eases over which an eased hand's correction carries its rate at the hold's
# edge on, tapering it off, tried in turn
HELD_MISS = 0.02  # arm lengths: a held hand this far beyond its tolerance of a goal it reaches misses it (to a viewer)
POSE_STATE = ("positions", "rotations", "local_rot", "rot_changed", "translations", "pos_changed")  # the working pose's arrays (F, ...)
REACH_STATE = ("targets", "iterations", "limited", "governed")  # what the reaches record in an ``EditState``
FOLD = np.radians(20.0)  # an elbow turned this much further from the capture in an ease than at the hold's edge folds
LEG_RANGE = (1e-6, 1e9)  # leg lengths (the clip's units) between which the solver's tolerances and checks hold


@dataclass(eq=False)
class EditState:
    """Everything an edit knows, for the solver's steps and the report: the ``source`` motion,
    its ``body`` (``mocap.humanoid``), ``up`` axis, ``leg`` length, the working ``pose``, and
    what each step asked and did (per effector joint: ``targets`` (F, 3), FABRIK's
    ``iterations`` (F,), frames ``limited`` by the joint limits); FABRIK's settings
    ``(tolerance, max_iterations, min_change)``; the source's joint ``speeds``
    (``mocap.edit.speed.SourceSpeeds``), the pelvis's ``travel`` (``mocap.edit.speed.Travel``) and ``clearances`` (``mocap.edit.collide.Clearances``,
    measured where a step first asks)."""

    source: object
    tasks: list
    obstacles: list
    body: object
    up: Up
    leg: float
    settings: tuple
    pose: WorkingPose
    anatomy: Anatomy
    source_breaks: dict
    speeds: SourceSpeeds
    travel: Travel
    reaches: list = field(default_factory=list)
    feet: dict = field(default_factory=dict)  # foot name -> FootPlan
    plant_tasks: dict = field(default_factory=dict)  # foot name -> the PlantFeet task planting it
    looks: dict = field(default_factory=dict)  # id(task) -> look_at's record
    governed: dict = field(default_factory=dict)  # id(task) -> (share of the way, (ease_in, ease_out) frames) of a governed reach
    targets: dict = field(default_factory=dict)
    iterations: dict = field(default_factory=dict)
    limited: dict = field(default_factory=dict)
    floor: dict | None = None  # the floor asked for: its height and the captured one's, and its slope
    grounds: dict = field(default_factory=dict)  # foot name -> its ``mocap.edit.feet.Ground`` on a floor asked for
    lift: np.ndarray | None = None  # (F,) the body's rise onto a new floor
    carry: np.ndarray | None = None  # (F, 3) the pelvis carried towards far goals
    carries: dict | None = None  # reach index -> (N, 3) its whole carry (``reach.carry_profiles``), before the shares
    drop: np.ndarray | None = None  # (F,) the pelvis lowered for held feet
    lean: np.ndarray | None = None  # (F, 3) the trunk's lean, a rotation vector in world axes
    _hinges: dict = field(default_factory=dict)
    _standing: dict = field(default_factory=dict)
    _leg_checks: dict = field(default_factory=dict)  # foot name -> its leg's ``mocap.edit.limits.limb_checks``
    _tolerances: dict = field(default_factory=dict)

    def tolerance(self, effector):
        """Units: how near its target a task moves ``effector`` (a task's name for it): the
        settings' tolerance, or by default ``mocap.chains.TOLERANCE`` of the chain it is solved on
        (from its limb's base, as every solve's default)."""
        if self.settings.tolerance is not None:
            return self.settings.tolerance
        if effector not in self._tolerances:  # (the solver's and the report's calls: one measure)
            base, _ = self.body.limb(effector)
            chain = self.pose.source.positions[0, self.body.path(base, self.body.effector(effector))]
            self._tolerances[effector] = TOLERANCE * float(norms(np.diff(chain, axis=0)).sum())
        return self._tolerances[effector]

    @cached_property
    def soles(self):
        """``(rests, floor)`` over the source: the feet's ``mocap.edit.feet.sole_rests`` and the
        captured floor at them (``captured_floor``)."""
        src = self.pose.source.positions
        rests = feet_.sole_rests(self.body, FEET, src, self.up, self.leg)
        return rests, feet_.captured_floor(self.body, rests, src, self.up)

    @cached_property
    def clearances(self):
        return collide.Clearances(self.body, self.pose.source.positions, self.speeds.skip)

    def standing(self, foot):
        """(F,) bool: the frames the capture has ``foot`` down (heel or toe; ``PlantFeet``'s defaults
        over the clip), measured where first asked."""
        if foot not in self._standing:
            _, down, _ = feet_.foot_contacts(PlantFeet(), self.body, foot, self.pose.source.positions, self.up, self.leg,
                                             self.pose.frame_time, 0, self.pose.n_frames)
            self._standing[foot] = down[0] | down[1]
        return self._standing[foot]

    def hinge(self, joints):
        """(3,) the hinge axis of a limb's middle joint (``mocap.edit.limb.hinge_axis``) over the source."""
        key = np.asarray(joints, np.int64).tobytes()
        if key not in self._hinges:
            self._hinges[key] = hinge_axis(self.pose.source.positions, self.pose.source.rotations, joints)
        return self._hinges[key]

    @cached_property
    def points(self):
        """``{joint index: name}``: the body's ``point_names`` (the report names joints by them)."""
        return self.body.point_names()

    @cached_property
    def limbs(self):
        """``(limbs (4, 3), hinges (4, 3))``: the left arm, left leg, right arm and right leg
        (upper, middle and end joints) and their ``hinge`` axes (the report's hinge measures)."""
        limbs = np.array([[self.body.joint(f"{side}_{r}") for r in roles] for side in ("left", "right")
                          for roles in (("shoulder", "elbow", "wrist"), ("hip", "knee", "ankle"))])
        return limbs, np.array([self.hinge(limb) for limb in limbs])

    @cached_property
    def poles(self):
        """``{effector joint: (F, 3)}`` the points its elbow or knee turns towards (``Reach.pole``),
        NaN in frames no reach gives one."""
        out = {}
        for plan in (p for p in self.reaches if p.pole is not None):
            out.setdefault(plan.joint, np.full((self.pose.n_frames, 3), np.nan))[plan.frames] = plan.pole
        return out

    def record(self, joint, frames, targets, iterations):
        if joint not in self.targets:
            self.targets[joint], self.iterations[joint] = self.pose.positions[:, joint].copy(), np.zeros(self.pose.n_frames, np.int64)
        self.targets[joint][frames] = targets
        self.iterations[joint][frames] += iterations


def edit(motion, tasks, *, obstacles=(), mapping=None, tolerance=None, max_iterations=50, min_change=0.0, up=None):
    """Apply ``tasks`` (``Reach``, ``PlantFeet``, ``LookAt``) to ``motion``; returns ``(Motion, report)``.

    mapping: the joint-name mapping (see ``mocap.humanoid``; default: detected). up: the up axis
    (``Up`` or ``"y"``, ``"z"``, ``"-y"`` ...; default: detected from the body). tolerance: in
    the skeleton's units (default ``mocap.chains.TOLERANCE`` of each task's chain, as every
    solve's; the report gives each task's); tolerance,
    max_iterations and min_change as ``mocap.chains.check_settings`` takes them (for effectors
    moved by FABRIK: a hand's or foot's limb is solved in closed form). Tasks are checked first (``check_tasks``). The
    report is a dict (``mocap.edit.report.to_json`` writes it; see ``mocap.edit.report.quality``).
    A clip under ``mocap.threads.SERIAL_FRAMES`` frames is edited on one thread. A skeleton no
    humanoid mapping fits, given only joints' reaches (by the skeleton's joint names), is edited
    by ``mocap.edit.joint_reach`` (its report's ``mapping`` is None).
    """
    with threads.for_frames(motion.n_frames):
        return _edit(motion, tasks, obstacles, mapping, (tolerance, max_iterations, min_change), up)


def _edit(motion, tasks, obstacles, mapping, settings, up):
    t0 = time.perf_counter()
    tasks = list(tasks)
    for task in tasks:
        if not isinstance(task, (Reach, PlantFeet, LookAt)):
            raise TypeError(f"tasks must be Reach, PlantFeet or LookAt, found {type(task).__name__}")
        window(task, motion.n_frames)
    try:
        body = humanoid(motion.skeleton, mapping)
    except ValueError:
        from mocap.edit.joint_reach import joint_tasks, reach_joints

        if mapping is not None or obstacles or not joint_tasks(motion, tasks):
            raise
        return reach_joints(motion, tasks)
    pose = WorkingPose(motion)
    src = pose.source.positions
    up = detect_up(body, src) if up is None else up if isinstance(up, Up) else Up.parse(up)
    leg = feet_.leg_length(body, src)
    if not LEG_RANGE[0] <= leg <= LEG_RANGE[1]:
        raise ValueError(f"the legs are {leg:.3g} units long: edits work on bodies whose legs measure {LEG_RANGE[0]:g} to "
                         f"{LEG_RANGE[1]:g} units (rescale the clip)")
    settings = check_settings(*settings)
    check_tasks(tasks, src, leg, up, pose.frame_time, obstacles)
    anatomy = Anatomy(body, pose.source)
    breaks = anatomy.broken(src, pose.source.rotations)
    speeds = SourceSpeeds(motion, pose.local_rot)  # (the working pose's, still the source's)
    tasks = timed(tasks, body, pose.source, up, pose.frame_time, speeds.skip)  # (default eases by the way to travel)
    travel = Travel(pose.source.positions[:, body.joint("pelvis")], pose.frame_time, leg, speeds.skip)
    shares = np.ones(sum(isinstance(t, Reach) for t in tasks))
    planned = {}  # the reaches and their whole carries, the same in every try (it starts from the same pose)
    for attempt in range(CARRY_TRIES):  # the pelvis carried less where the legs cannot follow within their limits, or
        # where lowered for the held feet too it travels past its bounds
        pose = pose if attempt == 0 else WorkingPose(motion)
        s = EditState(motion, tasks, list(obstacles), body, up, leg, settings, pose, anatomy, breaks, speeds, travel, **planned)
        _move_pelvis(s, shares)
        planned = {"reaches": s.reaches, "carries": s.carries}
        _place_feet(s)
        is_carried = np.abs(s.carry).max(1) > 0
        carried = is_carried.nonzero()[0]
        if not carried.size:
            break
        strained = _strained_legs(s, carried)
        fast = s.travel.over(s.pose.positions[:, body.joint("pelvis")])[2]
        strained[fast[is_carried[fast]]] = True  # (with the drop)
        if not strained.any():
            break
        shares *= [0.5 if strained[plan.frames].any() else 1.0 for plan in s.reaches]  # (each carry as a whole: one move)
    looks = [t for t in tasks if isinstance(t, LookAt)]
    axes = head_axes(body, pose.source, up) if looks else None
    trunks = {id(task): turn_trunk(pose, task, body, anatomy, axes) for task in looks}  # (the reaches then solve on it)
    _lean_and_reach(s)
    for task in looks:  # last: the head turns on the final trunk
        s.looks[id(task)] = look_at(pose, task, body, anatomy, axes) | {"trunk_deg": trunks[id(task)]}
    edited = pose.to_motion()
    pose.positions = pose.rotations = pose.local_rot = None  # done with: the report measures the written motion afresh
    report = quality(s, edited)
    report["time_s"] = time.perf_counter() - t0
    report["frames_per_s"] = motion.n_frames / report["time_s"]
    return edited, report


def check_tasks(tasks, positions, leg, up, frame_time, obstacles=()):
    """``ValueError`` naming the task (``task 2 (reach LeftHand)``, numbered from 1 as in the
    report) whose numbers cannot be edited with: targets, waypoints and floors not finite or more
    than ``FAR_LEGS`` leg lengths outside the bounding box of the clip's ``positions`` (F, J, 3)
    (beyond, rounding swamps the body: a floor at 1e300 broke every joint limit); a slope raising
    the floor as far over that box; blends and eases given longer than the clip; fractions not
    finite and > 0, priorities outside 1e-6 to 1e6; obstacles (``obstacles``: boxes) with a
    corner as far out."""
    room = FAR_LEGS * leg
    lo, hi = bounds(positions)
    lo, hi = lo - room, hi + room
    heights = up.height(np.stack([lo, hi]))
    span = up.horizontal(np.maximum(np.abs(lo), np.abs(hi)))  # (2,) the farthest the box reaches across the ground
    for box in obstacles:
        corners = np.array([box.lo, box.hi], np.float64)
        if not ((corners >= lo) & (corners <= hi)).all():
            raise ValueError(f"obstacle {shown(box.name)}: corners must be finite and within {FAR_LEGS} leg lengths "
                             f"({room:.4g}) of the clip's bounding box, found {shown(corners.tolist())}")
    for i, task in enumerate(tasks, 1):
        kind = f"reach {task.effector}" if isinstance(task, Reach) else "look_at" if isinstance(task, LookAt) else "plant_feet"
        label = f"task {i} ({kind})"
        points = {"target": task.target, "via": getattr(task, "via", ()), "pole": getattr(task, "pole", None)} \
            if not isinstance(task, PlantFeet) else {}
        for key, value in points.items():
            p = np.asarray(() if value is None else value, np.float64)
            if p.size and (p.ndim > 2 or p.shape[-1] != 3):
                raise ValueError(f"{label}: {key} must be points (x, y, z), found shape {p.shape}")
            p = p.reshape(-1, 3)
            p = p[~np.isnan(p).all(1)] if key == "pole" else p  # (a pole's rows of NaN: none in those frames)
            inside = (p >= lo) & (p <= hi)
            if not inside.all():
                bad = (~inside.all(1)).nonzero()[0]
                raise ValueError(f"{label}: {key} must be finite and within {FAR_LEGS} leg lengths ({room:.4g}) of the "
                                 f"clip's bounding box, found {shown(p[bad[0]].tolist())}")
        numbers = {"priority": task.priority} if isinstance(task, Reach) else {}
        if isinstance(task, LookAt) and not (finite(task.chest) and 0 <= task.chest <= 1):
            raise ValueError(f"{label}: chest must be a share from 0 to 1, found {shown(task.chest)}")
        if isinstance(task, PlantFeet):
            numbers = {"height_fraction": task.height_fraction, "speed_fraction": task.speed_fraction}
            if task.reference is not None and (np.shape(task.reference) != positions.shape or
                                               not np.isfinite(task.reference).all()):
                raise ValueError(f"{label}: reference must be finite world positions of shape {positions.shape} (the "
                                 f"clip's frames and joints), found {np.shape(task.reference)}")
            if task.floor is not None and not heights.min() <= task.floor <= heights.max():
                raise ValueError(f"{label}: floor must be finite and within {FAR_LEGS} leg lengths ({room:.4g}) of the "
                                 f"clip's heights, found {shown(task.floor)}")
            slope = np.asarray(task.slope, np.float64)
            if slope.shape != (2,) or not np.abs(slope) @ span <= room:
                raise ValueError(f"{label}: slope must be two finite numbers raising the floor by at most {FAR_LEGS} leg "
                                 f"lengths over the clip, found {shown(task.slope)}")
        for key, value in numbers.items():
            if not (finite(value) and value > 0) or (key == "priority" and not 1e-6 <= value <= 1e6):
                raise ValueError(f"{label}: {key} must be finite and > 0{' (1e-06 to 1e+06)' * (key == 'priority')}, "
                                 f"found {shown(value)}")
        try:
            timing = dict(zip(("ease_in", "ease_out"), ease_frames(task, frame_time))) if not isinstance(task, PlantFeet) \
                else {"blend": blend_frames(task, frame_time)}
        except ValueError as e:
            raise ValueError(f"{label}: {e}") from None
        for key, frames in timing.items():  # (defaults are the clip's to fit: a 0.1 s blend on a 3-frame clip)
            given = (getattr(task, key), getattr(task, f"{key}_frames")) != (None, None)
            if given and frames > len(positions):
                raise ValueError(f"{label}: {key} of {float(frames):.4g} frames is longer than the clip ({len(positions)} frames)")


def _root(s):
    j = s.body.translating_joint()
    if j < 0:
        raise ValueError("cannot move the pelvis: neither it nor an ancestor has three position channels")
    return j


def _translate(s, shift):
    """Move the pelvis by ``shift`` (F, 3) world units where it is not zero."""
    frames = (np.abs(shift).max(1) > 0).nonzero()[0]
    if frames.size:
        s.pose.translate(_root(s), frames, shift[frames])


def _strained_legs(s, frames):
    """(F,) bool: which of ``frames`` (N,) a leg breaks a joint limit the capture kept in, a
    held foot was pulled back in to keep one, or a knee dips sharply (``feet.sharp_dips``) more
    often than the capture's there plus ``EXTRA_DIPS`` (the carry stretching a held leg: a
    near-straight knee turns much for little, and the capture's small bends become sharp dips;
    ``kernels.feet.strained_dips``, both legs in one call)."""
    roles = [f"{side}_{r}" for side in ("left", "right") for r in ("hip", "knee", "ankle")]
    at = consecutive(frames)
    broken = s.anatomy.broken(s.pose.positions[at], s.pose.rotations[at], roles)
    out, inside = np.zeros(s.pose.n_frames, bool), np.zeros(s.pose.n_frames, bool)
    out[frames] = np.any([v & ~s.source_breaks[r][frames] for r, v in broken.items()], axis=0)
    inside[frames] = True
    w = feet_.dip_width(s.pose.frame_time)  # (a dip at a frame is judged on the frames w either side of it)
    lo, hi = max(int(frames.min()) - w, s.speeds.skip), min(int(frames.max()) + 1 + w, s.pose.n_frames)
    legs = np.array([[s.body.joint(f"{foot.split('_')[0]}_{r}") for r in ("hip", "knee", "ankle")] for foot in FEET])
    for foot in FEET:
        out[s.limited.get(s.body.effector(foot), np.zeros(0, np.int64))] = True
    pose, src = s.pose, s.pose.source
    kernels_feet.strained_dips(out, pose.positions, pose.rotations, src.positions, src.rotations, legs,
                               np.array([s.hinge(leg) for leg in legs]), bone_scale(pose.positions[0], legs),
                               bone_scale(src.positions[0], legs), lo, hi, inside, w, feet_.DIP_DEG, EXTRA_DIPS)
    return out & inside


def _move_pelvis(s, shares):
    """The body lifted onto a raised or sloped floor, and carried towards far reach goals (each
    reach's carry by its share, ``shares`` (R,), of what it needs)."""
    pose, body, up = s.pose, s.body, s.up
    n, ft = pose.n_frames, pose.frame_time
    lift = np.zeros(n)
    for task in (t for t in s.tasks if isinstance(t, PlantFeet)):
        for foot in task.feet:
            if foot not in FEET:
                raise ValueError(f"PlantFeet: feet must be among {FEET}, found {foot!r}")
            s.plant_tasks[foot] = task
        if task.floor is not None or any(task.slope):
            shift, floor, new, grounds = feet_.floor_lift(task, body, pose.source.positions, up, s.leg, *window(task, n), ft,
                                                          s.speeds.skip)
            lift += shift
            s.floor = {"captured": floor, "new": new, "slope": list(task.slope)}
            s.grounds.update(grounds)
    s.lift = lift
    if lift.any():
        _translate(s, lift[:, None] * up.vector)
    if s.carries is None:  # (the first of CARRY_TRIES)
        s.reaches = [plan_reach(t, body, pose.positions, s.obstacles, ft, s.leg, up) for t in s.tasks if isinstance(t, Reach)]
        s.carries = carry_profiles(s.reaches, body, pose.positions, up, s.leg, ft, s.travel)
    s.carry = pelvis_carry(s.reaches, n, s.carries, shares)
    s.carry[norms(s.carry) < 1e-9 * s.leg] = 0.0  # (rounding is no carry)
    _translate(s, s.carry)


def _place_feet(s):
    """Targets for both ankles (held while down, on the floor's rise, reaching feet; a foot off
    the ground goes with the body), the pelvis lowered where a held one is out of reach, and the
    legs re-solved. While a reach carries the pelvis, the feet on the ground stay there whether
    or not a ``PlantFeet`` task asks it."""
    pose, body, up, n = s.pose, s.body, s.up, s.pose.n_frames
    src = pose.source.positions
    carried = (np.abs(s.carry).max(1) > 0).nonzero()[0]
    follow = s.lift[:, None] * up.vector + s.carry
    targets, held, weights, implied, unreached, across = {}, {}, {}, set(), {}, {}
    # how far the pelvis may be lowered: by the windows that hold the feet, eased
    influence, reach, carried_by = np.zeros(n), np.zeros(n), np.zeros(n)
    carried_hold = np.zeros(n)  # (the eased windows of the feet held only while a reach carries the pelvis)
    for plan in s.reaches:
        carried_share = norms(s.carry[plan.frames])
        carried_share /= max(carried_share.max(initial=0.0), 1e-300)
        reach[plan.frames] = np.maximum(reach[plan.frames], plan.body_w * carried_share)  # (eased off with the carry)
        carried_by[plan.frames] = np.maximum(carried_by[plan.frames], carried_share)  # (in and out with it)
    for foot in FEET:
        j = body.effector(foot)
        target = src[:, j] + follow
        held[foot], weights[foot] = np.zeros(n, bool), np.zeros(n)
        task = s.plant_tasks.get(foot)
        if task is None and carried.size:  # held where the capture has them down, not moved
            task = PlantFeet(feet=(foot,), start=int(carried[0]), stop=int(carried[-1]) + 1)
            implied.add(foot)
        if task is not None:
            first = s.speeds.skip  # a reference pose in frame 0 is not motion (1 after one)
            start, stop = window(task, n)
            start = max(start, first)
            plan = feet_.plan_foot(task, body, foot, src, up, s.leg, pose.frame_time, start, stop,
                                   None if foot in implied else s.grounds.get(foot), first, foot not in implied)
            plan = plan._replace(offset=np.zeros_like(plan.offset)) if foot in implied else plan  # (the carry eases in itself)
            s.feet[foot] = plan
            step = plan.offset - follow
            if plan.lifted is None:
                target += plan.weight[:, None] * step
            else:  # the height over the new floor in every frame of the window, held or not
                rise = step @ up.vector
                target += plan.weight[:, None] * (step - rise[:, None] * up.vector) + (plan.lifted * rise)[:, None] * up.vector
            held[foot], weights[foot] = plan.weight > 0.0, plan.weight
            if foot not in implied:  # (the hold's pull across the ground, which a landing knee may take back)
                across[foot] = plan.weight[:, None] * (step - (step @ up.vector)[:, None] * up.vector)
            b = blend_frames(task, pose.frame_time)
            w = window_weights(n, start, stop, b if start > 0 else 0, b if stop < n else 0)
            if foot in implied:
                carried_hold = np.maximum(carried_hold, w)
            else:
                influence = np.maximum(influence, w)
        ground = s.grounds.get(foot)
        joints, rest, floor = (ground.joints, ground.rest, ground.height) if ground is not None else \
            (feet_.foot_joints(body, foot), s.soles[0][foot], s.soles[1])
        target += feet_.kept_over_floor(task if ground is not None else None, target, src, joints, rest, floor, up)[:, None] * up.vector
        unreached[foot] = target.copy()  # (before any reach of it)
        for plan in (p for p in s.reaches if p.joint == j):
            target[plan.frames] = plan.targets(target[plan.frames])
        targets[foot] = collide.box_targets(s, foot, target)
    # the drop the held feet need anyway (the carry taken back), and more only inside the reaches' windows;
    # where only a carry holds the feet, what they need anyway fades in proportion to its hold's weight
    # (a capped weight would drop a near-straight capture's pelvis out in a frame or two, and its knees with it)
    # inside a reach the drop grows and fades no faster than the carry's share of its peak (the drop smoothed ahead
    # of the carry lowered the pelvis early and bent a straight held knee 21 degrees, then straightened it: a dip;
    # smoothed behind it, it stayed down after the carry and came up in a frame or two at the window's end)
    drop = feet_.pelvis_drop(targets, held, body, pose.positions, up, pose.frame_time, s.leg)
    plain = drop  # (with no carry to take back, the same)
    if s.carry.any():
        uncarried = {f: t - (1.0 - weights[f])[:, None] * s.carry for f, t in targets.items()}
        plain = feet_.pelvis_drop(uncarried, held, body, pose.positions, up, pose.frame_time, s.leg, s.carry)
    s.drop = np.maximum.reduce([np.minimum(plain, feet_.MAX_DROP * s.leg * influence), plain * carried_hold,
                                np.minimum(drop, np.minimum(feet_.MAX_DROP * s.leg * reach, drop.max(initial=0.0) * carried_by))])
    _translate(s, -s.drop[:, None] * up.vector)
    _airborne(s, targets, unreached, weights)
    laid = []  # (effector, frames) of the eases laid over reaching feet
    for foot in FEET:
        j = body.effector(foot)
        own = norms(src[:, j] - src[:, body.joint(f"{foot.split('_')[0]}_hip")]) if foot in implied else None
        turns = _held_targets(s, foot, targets[foot], weights[foot], own, unreached[foot], across.get(foot))
        frames = (np.abs(targets[foot] - pose.positions[:, j]).max(1) > 1e-9 * s.leg).nonzero()[0]
        if not frames.size:  # held where it is (the report still measures it against its targets)
            s.record(j, frames, targets[foot][frames], np.zeros(0, np.int64))
            continue
        leg = body.path(body.limb(foot)[0], j)
        reaching = [p for p in s.reaches if p.joint == j]  # (its leg before the solves, for a slower solve and the eases)
        before, captured = (gather(pose.local_rot, frames, leg), pose.local_rot[:, leg].copy()) if reaching else (None, None)
        eases = [_ease_s(p, pose.frame_time) for p in reaching]
        _solve_limb(s, foot, frames, targets[foot][frames], hold=True, ease=min(eases) if eases else None,
                    turn_end=None if turns is None else turns[frames])
        slower = _slower_foot(s, foot, unreached[foot]) if reaching else None
        if slower is not None:  # solved again over the longer eases, from the legs as they were
            targets[foot], ease = slower
            pose.set_rotations(frames, leg, before)
            turns = _held_targets(s, foot, targets[foot], weights[foot], own, unreached[foot], across.get(foot))
            frames = (np.abs(targets[foot] - pose.positions[:, j]).max(1) > 1e-9 * s.leg).nonzero()[0]
            _solve_limb(s, foot, frames, targets[foot][frames], hold=True, ease=ease,
                        turn_end=None if turns is None else turns[frames])
        for plan in (p for p in s.reaches if p.joint == j and min(ease_frames(p.task, pose.frame_time)) > 0):
            laid.append((j, _eased_foot(s, plan, leg, captured, weights[foot])))
    collide.clear_legs(s, lambda foot, frames, targets, keep_out=None: _solve_limb(s, foot, frames, targets, True,
                                                                                   keep_out=keep_out))
    for j, frames in laid:  # (an eased foot's targets are where the layer put it, and a push out of a box after it)
        s.targets[j][frames] = s.pose.positions[frames, j]


def _airborne(s, targets, unreached, weights):
    """Feet in the air go down with the pelvis's drop (``s.drop`` (F,)): both feet's ``targets``
    and ``unreached`` (F, 3), changed in place, by the drop times the share of it no foot holds
    (1 - the most of the feet's hold ``weights`` (F,)), never below the floor under the captured
    sole, nor where the foot itself reaches. A drop smoothed across a jump's flight from its
    takeoff and landing (about 0.3 s) otherwise left the feet at their captured heights under a
    lowered body: the knees bent 25 degrees in the air and came back, two sharp dips each."""
    free = s.drop * (1.0 - np.maximum(*(weights[f] for f in FEET)))
    if not free.any():
        return
    rests, floor = s.soles
    src = s.pose.source.positions
    for foot in FEET:
        j = s.body.effector(foot)
        room = feet_.lowest_sole(src, feet_.foot_joints(s.body, foot), rests[foot], s.up) + s.lift - floor
        down = np.clip(np.minimum(free, room), 0.0, None)
        for plan in (p for p in s.reaches if p.joint == j):
            down[plan.frames] = 0.0
        targets[foot] -= down[:, None] * s.up.vector
        unreached[foot] -= down[:, None] * s.up.vector


def _eased_foot(s, plan, leg, captured, planted):
    """A reaching foot's eases laid in joint space (``_layer``, as ``_eased_limb`` lays a hand's)
    over its leg as the edit has it just outside the window (``_moved_capture`` of the leg's
    ``captured`` (F, 3, 4) local rotations), giving way to the solve onto the targets as
    ``planted`` (F,) holds the foot (in one frame it jumped the foot back onto them): its
    ankle's always (a foot in the air turns with its shin as the capture's does, growing into the
    held pose's turn, instead of holding the capture's orientation while the hip and knee swing
    the shin about it: on a still clip that spun the ankle at 466 deg/s), the hip's and knee's too
    where its path (over a box's edge, or from a capture that runs on past the goal) still snaps
    them (``_snaps``) or dips the knee (``_dips``); ``collide.clear_legs`` then takes a foot that
    the layer brings into a box out of it. The report's targets in the eases are where the layer
    puts the ankle (and, after ``clear_legs``, where a push out of a box leaves it): the
    ``frames`` (E,) it laid."""
    pose = s.pose
    held = _held_rows(plan)
    eased = np.flatnonzero((plan.w < 1.0) & (planted[plan.frames] < 1.0))
    layer = _layer(pose, plan, leg, _moved_capture(pose, plan.frames, leg, captured), held, eased)
    whole = _snaps(s, plan, leg[:2]) or _dips(s, plan)
    layered = leg if whole else leg[2:]
    at = plan.frames[eased]  # (as the hold grows, the solve onto the targets takes over from the layer)
    pose.set_rotations(at, layered, slerp(layer[:, -layered.size:], gather(pose.local_rot, at, layered), planted[at, None]))
    s.targets[plan.joint][plan.frames[eased]] = pose.positions[plan.frames[eased], plan.joint]
    return plan.frames[eased]


def _snaps(s, plan, joints):
    """Whether ``joints`` (K,) of the working pose turn faster than they snap in a step into,
    inside or out of a reach's window (``SourceSpeeds.snap_bound`` of a timed move to the pose
    held over the eases the task gives: the issue's bar)."""
    pose, task = s.pose, plan.task
    given = ease_frames(task, pose.frame_time)
    held = np.arange(task.start + given[0], task.stop - given[1])  # (held as the task gives its eases)
    held = held if held.size else plan.frames[_held_rows(plan)]
    angles = turns(gather(pose.local_rot, held, joints), gather(s.speeds.local, held, joints)).max(0)
    a, b = max(int(plan.frames[0]) - 1, s.speeds.skip), min(int(plan.frames[-1]) + 2, pose.n_frames)
    q = pose.local_rot[a:b][:, joints]
    speed = turns(q[1:], q[:-1]).max(0, initial=0.0) / pose.frame_time
    return bool((speed > s.speeds.snap_bound(joints, angles, min(given) * pose.frame_time)).any())


def _dips(s, plan):
    """Whether a reaching foot's knee dips sharply (``feet.sharp_dips``) more often than the capture's
    in and around the reach's window: its path (over a box's edge, or against a capture that
    swings on) straightens the knee where the capture bends it."""
    pose, side = s.pose, plan.task.effector.split("_")[0]
    joints = [s.body.joint(f"{side}_{r}") for r in ("hip", "knee", "ankle")]
    pad = int(round(feet_.DIP_S / pose.frame_time)) + 1
    frames = np.arange(max(int(plan.frames[0]) - pad, 0), min(int(plan.frames[-1]) + pad + 1, pose.n_frames))
    now, was = (feet_.sharp_dips(feet_.knee_bends(gather(p, frames, joints)), pose.frame_time) for p in (pose.positions, pose.source.positions))
    return now.size > was.size


def _moved_capture(pose, frames, joints, captured):
    """(N, K, 4) the local rotations ``captured`` (F, K, 4) of ``joints`` (K,) at a window's
    ``frames`` (N,, consecutive) turned as the working pose turns them just outside it (a foot
    planted, the pelvis lowered): by the correction there (``pose`` against ``captured``) on
    either side, blended across the window."""
    edges = [f for f in (frames[0] - 1, frames[-1] + 1) if 0 <= f < pose.n_frames]
    if not edges:
        return captured[frames]
    fix = [quat_mul(pose.local_rot[f, joints], quat_conj(captured[f])) for f in edges]
    share = (frames - frames[0] + 1) / (frames.size + 1)
    return quat_mul(slerp(fix[0], fix[-1], share[:, None]), captured[frames])


def _held_rows(plan):
    """(H,) the rows of a reach's window where its weight holds (or its highest, if none does)."""
    held = (plan.w >= 1.0).nonzero()[0]
    return held if held.size else np.array([np.argmax(plan.w)])


def _layer(pose, plan, limb, before, held, eased, carried=None):
    """(E, K, 4) the local rotations of a ``limb``'s K joints at the ``eased`` (E,) rows of a
    reach's window, its correction of the capture ``before`` (N, K, 4) into the working pose at
    the ``held`` rows' edges laid over the capture in joint space, carried on at its rate there
    for ``carried`` (N,) signed frames (one row of ``_carried``; default all of each ease;
    ``kernels.limb.eased_layer``)."""
    layer = np.empty((eased.size, limb.size, 4))
    carried = _carried(plan.w, held)[0] if carried is None else carried
    kernels_limb.eased_layer(layer, before, pose.local_rot[consecutive(plan.frames), limb], plan.w, carried, eased, held[0],
                             held[-1])
    return layer


def _carried(w, held, carries=(1.0,)):
    """(C, N) signed frames: how far each row of a reach's window (its weights ``w`` (N,), held at
    the ``held`` rows (H,)) carries on the rate at which the correction changes at the hold's
    nearer edge (negative before the hold), for each of ``carries`` (C,). All of it next to the
    hold, so that the layer leaves and meets the hold at the hold's own rate, whatever the carry
    (0 to 1]: at 1 the rate run on and back along the eases (with the weights, a quintic
    Hermite's ease into the moving hold), less and less as it turns the correction further; below
    1 tapered off over that share of each ease (``smootherstep``'s integral), then no further."""
    out = np.empty((len(carries), w.size))
    kernels_reach.carried_rows(out, w, int(held[0]), int(held[-1]), np.asarray(carries, np.float64))
    return out


def _slower_foot(s, foot, start):
    """Where a reaching ``foot``'s solved leg turns a joint faster than its bound for the move
    (``SourceSpeeds.bound``; a path over a box's edge is longer than the way to the held pose),
    its reaches ease in and out over longer, up to ``GOVERN_EASE`` of the window each (recorded
    as governed, all the way); a reach asked with no ease is no timed move (its joints keep the
    plain bound) and eases in from the step it would be: ``(targets (F, 3), ease seconds)`` from
    its targets before any reach ``start`` (F, 3), or None where every joint keeps its bound."""
    pose, ft, j = s.pose, s.pose.frame_time, s.body.effector(foot)
    leg = s.body.path(s.body.limb(foot)[0], j)
    target, slowest, changed = start.copy(), np.inf, False
    for i, plan in enumerate(s.reaches):
        if plan.joint != j:
            continue
        held = plan.frames[plan.w >= 1.0]
        angle = turns(gather(pose.local_rot, held, leg), gather(s.speeds.local, held, leg)).max(0, initial=0.0)
        eases = plan.eases
        over = overspeed(pose.local_rot, plan.frames, leg, s.speeds, ft, angle, min(eases) * ft or np.inf)  # (no ease: no timed move)
        need = over / GOVERN_MARGIN * (1.0 if min(eases) else MIN_JERK_PEAK)  # (from a step, an ease of n frames peaks at 1.875 / n of it)
        longer_eases, longer = _longer_eases(eases, need, int(GOVERN_EASE * plan.frames.size))
        if over > 1.0 and longer > 1.0:
            eases = longer_eases
            plan = retimed(plan, eases, pose.n_frames)
            s.reaches[i], s.governed[id(plan.task)], changed = plan, (1.0, eases), True
        target[plan.frames] = plan.targets(target[plan.frames])
        slowest = min(slowest, min(eases) * ft)
    return (collide.box_targets(s, foot, target), slowest) if changed else None


def _longer_eases(eases, need, longest):
    """``(eases, factor)``: frames ``(ease_in, ease_out)`` grown by ``need`` times, at most to
    ``longest`` frames each (and never shorter), and the factor they grew by (at least 1)."""
    longer = max(min(need, longest / max(*eases, 1)), 1.0)
    return tuple(max(min(int(np.ceil(max(e, 1) * longer)), longest), e) for e in eases), longer


def _held_targets(s, foot, targets, weights, own, unreached, across):
    """A foot's targets (F, 3), changed in place, where a hold holds it: stretched softly
    (``_heel_rise``, its ``weights`` and ``own``; returns its turns) and, where nothing but the
    hold moved them from ``unreached`` (F, 3) (no reach, no box), landing softly
    (``_landing_knee``, the hold's pull ``across`` (F, 3); None: none to take back)."""
    untouched = None if across is None else (targets == unreached).all(1)
    turns = _heel_rise(s, foot, targets, weights, own)
    if across is not None:
        _landing_knee(s, foot, targets, unreached - across, across, untouched)
    _knee_shape(s, foot, targets, weights)
    return turns


def _knee_shape(s, foot, targets, weights):
    """A planted leg's targets (F, 3), changed in place where they hold (``weights`` (F,) > 0) and
    move its ankle, so that its knee keeps the capture's flexion shape (``mocap.edit.feet.knee_shape``):
    the capture's bend, read no straighter than where the soft limit begins (``SOFT_BEND``: a knee
    held near straight bends softly, not with the capture's kinks), each target sinking by at most
    ``KNEE_SLACK`` of the leg, its sole never under its floor nor any of its points under the
    lowest that point comes to within about ``KNEE_S`` (a foot on the floor stays as it is,
    neither under it nor, raised, over it). (Not a foot held only while a reach carries the
    pelvis: that one stays where the capture has it.)"""
    task = s.plant_tasks.get(foot)
    if task is None:
        return
    pose, body, j = s.pose, s.body, s.body.effector(foot)
    ground = s.grounds.get(foot)
    if ground is None:
        rests, floor = s.soles
        joints, rest = feet_.foot_joints(body, foot), rests[foot]
    else:
        joints, rest, floor = ground.joints, ground.rest, ground.height
    feet_.knee_shape(targets, pose.positions, pose.source.positions, joints, (body.joint(f"{foot.split('_')[0]}_hip"), pose.parents[j]),
                     weights, rest, floor, task.slope, s.up, s.leg, pose.frame_time)


def _landing_knee(s, foot, targets, free, across, frames):
    """A foot easing onto a hold as an animator's IK/FK blend does: its knee's change from its
    ``free`` path (F, 3) (where it goes without the hold) grows along the hold's weight towards
    the change at the hold's first frame, the ease's pull ``across`` (F, 3) the ground taken back
    as far as that needs (``mocap.kernels.feet.landing_bends``). Arriving at rest pulls a foot
    that lands fast up to a few centimetres ahead of the capture's path, and a near-straight
    knee bends or straightens much for little (a 1 % shorter leg is 13 degrees more bend):
    without this it bends and snaps back just before the foot lands. ``targets`` (F, 3)
    changed in place at ``frames`` (F,) bool."""
    plan, pose = s.feet[foot], s.pose
    j, hip = plan.joint, s.body.joint(f"{foot.split('_')[0]}_hip")
    knee = pose.parents[j]
    rest = pose.source.positions[0]
    thigh, shin = norms(rest[[knee, j]] - rest[[hip, knee]])
    kernels_feet.landing_bends(targets, across, np.where(frames, plan.landing, -1), plan.weight, pose.positions[:, hip],
                               free, thigh, shin)


def _heel_rise(s, foot, targets, weights, own=None):
    """Where a held foot's knee would stretch near straight, softly (``mocap.kernels.limb.soft_reach``):
    a foot whose toe is down rolls onto the tip of its toes, one on its heel alone lands a hair
    higher (``mocap.kernels.feet.heel_rise``); a foot held only while a reach carries the pelvis,
    only beyond ``own`` (F,), the source's own distance from hip to ankle (what the capture does
    itself stays). ``targets`` (F, 3) changed in place; returns the feet's turns (F, 4), or None
    where none turns."""
    plan, pose = s.feet.get(foot), s.pose
    if plan is None:
        return None
    j, hip = plan.joint, s.body.joint(f"{foot.split('_')[0]}_hip")
    knee = pose.parents[j]
    rest = pose.source.positions[0]
    thigh, shin = norms(rest[[knee, j]] - rest[[hip, knee]])
    below = feet_.foot_joints(s.body, foot)[1:]
    rolls = plan.toes if plan.toe >= 0 and below.size else np.zeros(pose.n_frames, bool)
    bent = soft_onset(thigh, shin)
    onset = np.full(pose.n_frames, bent) if own is None else np.maximum(bent, own)
    tip = below[np.argmax(norms(rest[below] - rest[j]))] if below.size else j  # the foot rolls about it, nothing goes lower
    turns = np.empty((pose.n_frames, 4))
    rolled = kernels_feet.heel_rise(targets, turns, pose.positions[:, j], pose.positions[:, tip], pose.positions[:, hip],
                                    weights, rolls, onset, feet_.REACH_MARGIN * (thigh + shin), s.up.vector,
                                    feet_.MAX_HEEL_RISE)
    return turns if rolled else None


def _ease_s(plan, frame_time):
    """Seconds: the shorter of a reach's eases (as the plan has them)."""
    return min(plan.eases) * frame_time


def _solve_limb(s, name, frames, targets, hold=False, ease=None, turn_end=None, keep_out=None, keep_turns=False):
    """A hand's or foot's limb (``mocap.edit.limb``, in closed form) or another effector's chain
    (FABRIK) onto ``targets`` (N, 3) at ``frames``, then, for a limb, within its joint limits and,
    where ``keep_out`` says (see ``within_limits``; an arm: out of the torso), out of the body.
    ease: seconds, where the targets ease to a reachable pose in that time (the elbow or knee
    may then turn as fast as that move needs: ``SourceSpeeds.bound``). turn_end: (N, 4) world
    turns of a held end (a foot rolled onto its toe). keep_turns: a hand's elbow turned to keep
    the limits stays turned as its targets are then pulled back (``within_limits``), as always
    for a hand with no ease (an arc)."""
    pose, body = s.pose, s.body
    j = body.effector(name)
    base, _ = body.limb(name)
    chain = body.path(base, j)
    if not (name in FEET + HANDS and chain.size == 3):
        before = pose.at(frames)
        joints, local, rep = chain_rotations(s.source, before, frames, j, targets, base, s.settings, hold_orientation=hold)
        pose.set_rotations(frames, joints, local)
        s.record(j, frames, targets, rep.iterations)
        return
    cols = np.concatenate([[pose.parents[chain[0]]], chain])  # the limb and the joint it hangs from, as they were
    at = consecutive(frames)
    positions, rotations = gather(pose.positions, at, cols), gather(pose.rotations, at, cols)
    if turn_end is not None:
        rotations[:, 3] = quat_mul(turn_end, rotations[:, 3])
    parents, axis = np.array([-1, 0, 1, 2]), s.hinge(chain)
    sides, step = None, 0.0
    poles = s.poles[j][frames] if j in s.poles else None  # (the reaches', NaN where none gives one)
    if poles is not None:  # bent in the plane of the pole
        axis = pole_axes(positions[:, 1], rotations[:, 1], targets, poles, axis)

    def solve(goal, rows, pole=None, keep=None):  # later solves bend the joint the way the first did
        pole = poles[rows] if pole is None and poles is not None else pole
        joints, local, side = two_bone(positions[rows], rotations[rows], parents, (1, 2, 3), axis if poles is None else axis[rows],
                                       goal, frames[rows], pole,
                                       hold if keep is None else keep, None if sides is None else sides[rows], step)
        return cols[joints], local, side

    rows = slice(None)
    s.speeds.measure(chain)  # (the limb's joints in one pass)
    if ease is None:
        step = s.speeds.bound(chain[1]) * pose.frame_time  # radians a frame
        joints, local, found = solve(targets, rows)
    else:  # the timed move unbounded first: how far it turns the elbow or knee sets its bound
        joints, local, found = solve(targets, rows)
        angle = float(turns(local[:, 1], s.speeds.local[frames, chain[1]]).max(initial=0.0))  # (from the capture's)
        step = s.speeds.bound(chain[1], angle, ease) * pose.frame_time
        bends = local[:, 1], np.concatenate([pose.local_rot[frames[:1], chain[1]], local[:-1, 1]])  # each from the one before
        if turns(*bends).max(initial=0.0) > step:  # (rarely: solved again, bounded)
            joints, local, found = solve(targets, rows)
    sides = found
    homed = homed_sides(found, positions, rotations, axis, frames, pose.n_frames) if poles is None else None
    if homed is not None:  # (bent back as the capture does by the frame after the run, the capture's own)
        sides = homed
        joints, local, found = solve(targets, rows)
        sides = found
    checked = name in FEET and keep_out is None  # (a foot's limits checked as it is set: most frames break none)
    if checked:
        if name not in s._leg_checks:
            s._leg_checks[name] = limb_checks(s.anatomy, name, s.source_breaks)
        checked = not set_checked(pose, frames, joints, local, s._leg_checks[name])
    else:
        pose.set_rotations(frames, joints, local)
    s.record(j, frames, targets, np.zeros(frames.size, np.int64))
    if checked:  # within its limits: nothing more to do
        if j not in s.limited:
            s.limited[j] = np.zeros(0, np.int64)
        return
    # a foot backs off towards the capture's place for it (on the new floor), a hand towards where it was
    retreat = pose.source.positions[at, j] + s.lift[at, None] * s.up.vector if hold else positions[:, 3]

    def swivel(turn):  # radians a frame an elbow or knee may swivel by ``turn`` radians at most
        return SWIVEL_SHARE * s.speeds.bound(chain[0], turn, np.inf if ease is None else ease) * pose.frame_time

    keep_out = collide.torso_keep_out(s, name, frames) if name in HANDS and keep_out is None else keep_out
    limited = within_limits(pose, lambda *a, **k: solve(*a, **k)[:2], s.anatomy, name, frames, targets, s.source_breaks, retreat,
                            s.up, swivel, PULL_SPEED * s.leg * pose.frame_time, keep_out, name in HANDS and (ease is None or keep_turns))
    if j not in s.limited or limited.size:  # (``within_limits`` gives them unique and ascending)
        s.limited[j] = limited if j not in s.limited else np.union1d(s.limited[j], limited)


def _eased_limb(s, plan):
    """A hand onto a goal it reaches while held: its limb solved onto the blended targets; where
    that turns a joint faster than its bound for the move (``SourceSpeeds.bound``) or folds the
    elbow in an ease (``FOLD`` further from the capture than at the hold's edge), the eases
    instead lay a correction over the capture's joint rotations, in joint space as an animator's
    additive layer or IK/FK blend does: the correction that turns the capture into the held
    pose next to the ease (the first held frame's on the way in, the last's on the way out),
    carried on at the rate it changes there and tapered off away from the hold, grown along the
    reach's weights (a minimum-jerk profile). Each joint then turns at most 1.875 times its turn
    to the held pose over the ease faster than the capture does, the capture's own swing goes on
    beneath it, and the hand leaves and meets the hold at the speed the hold gives it, however
    the body moves past a fixed goal meanwhile (a straight line to it from a far hand folds the
    elbow and whips it open). Where carrying that rate on grows the correction past the hold's
    and outruns a bound (a body running past the goal turns the held correction fast), it is
    carried on over less of the ease, still at the hold's rate next to it (``CARRIES``,
    ``_carried``; the least over its bound is kept); so too where it carries a straightening
    elbow on through straight, bending it backwards (``_carry``: the hinge keeps its side;
    where every carry does, the blend itself is kept where it does not).
    Where the blend breaks a joint limit the capture kept, the window is solved again onto where
    the hand is, within them: an elbow turned to keep them solved plain again where a target is
    then pulled back, or kept turned there (plain, the shoulder can turn back in a frame), whichever
    keeps the joints nearer their bounds. The report's targets in the eases are
    where the blend puts the hand."""
    pose, name, j = s.pose, plan.task.effector, plan.joint
    limb = s.body.path(s.body.limb(name)[0], j)
    window = consecutive(plan.frames)
    before = pose.local_rot[window, limb]
    ease = _ease_s(plan, pose.frame_time)
    _solve_limb(s, name, plan.frames, plan.targets(pose.positions[plan.frames, j]), ease=ease)
    if ease <= 0:
        return  # a move not eased at all has no bound to keep (``SourceSpeeds.bound``)
    aimed = s.targets[j][plan.frames]  # (a copy)
    held, eased, angle = _held_rows(plan), (plan.w < 1.0).nonzero()[0], np.empty(limb.size)
    start = int(plan.frames[0])
    folds = kernels_reach.eased_turns(angle, pose.local_rot, s.speeds.local, before, limb, start, held, eased, FOLD)  # (past the hold's edge)
    bounds = s.speeds.bounds(limb, angle, ease)
    if not folds and kernels_reach.blend_over(pose.local_rot, limb, max(start - 1, s.speeds.skip), min(int(plan.frames[-1]) + 2, pose.n_frames),
                                              bounds, float(pose.frame_time)) <= 1.0:
        return  # the straight blend of targets keeps every joint within its bound, the elbow no further than held
    at = plan.frames[eased]
    _carry(s, plan, limb, before, held, eased, bounds)
    broken = s.anatomy.broken(pose.positions[at], pose.rotations[at], limb_roles(name))
    if any((v & ~s.source_breaks[r][at]).any() for r, v in broken.items()):
        blended, hands, solved = pose.local_rot[window, limb], pose.positions[plan.frames, j].copy(), []
        for keep in (False, True):  # (an elbow turned to keep the limits: solved plain where pulled back, or kept turned)
            pose.set_rotations(plan.frames, limb, blended)
            _solve_limb(s, name, plan.frames, hands, ease=ease, keep_turns=keep)
            solved.append((over_bounds(pose.local_rot, plan.frames, limb, bounds, s.speeds.skip, pose.frame_time), keep,
                           pose.local_rot[window, limb]))
        if min(solved)[1] != keep:
            pose.set_rotations(plan.frames, limb, min(solved)[2])
    s.targets[j][at] = pose.positions[at, j]
    s.targets[j][plan.frames[held]] = aimed[held]


def _carry(s, plan, limb, before, held, eased, bounds):
    """The eased hand's ``CARRIES`` tried in turn (``kernels.reach.carry_tries``), the one kept
    laid on the arm's ``limb`` (K,) joints at the ``eased`` rows (E,) of its window (the blend of
    targets, there now, where every carry bends the elbow back and it does not): each try's layer
    (``_layer``'s ``kernels.limb.eased_layer``: it reads the held rows only, which no try changes,
    gathered once; each laid by the kernel called from Python, whose last bits a call from another
    kernel does not keep), the most a joint turns a frame against its ``bounds`` (K,)
    (``over_bounds``) and whether the elbow bends backwards where the capture does not (by more
    than ``mocap.edit.limb.BENT``, as the report's hinge reversals; carried on through straight, it
    bends the wrong way). The kept carry is written into the pose with the marks of each try set in
    turn (``kernels.reach.carry_tries``), then the arm's world pose refreshed."""
    pose, body, name = s.pose, s.body, plan.task.effector
    at = plan.frames[eased]
    carried, working = _carried(plan.w, held, CARRIES), pose.local_rot[consecutive(plan.frames), limb]
    layers = np.empty((len(CARRIES), eased.size, limb.size, 4))
    for layer, rows in zip(layers, carried):
        kernels_limb.eased_layer(layer, before, working, plan.w, rows, eased, held[0], held[-1])
    hinge = np.array([[limb[0], body.joint(limb_roles(name)[1]), limb[-1]]])
    scale = bone_scale(pose.source.positions[0], hinge)
    captured = bends((pose.source.positions, pose.source.rotations), hinge, s.hinge(hinge[0])[None], at, scale)[:, 0]
    lo, hi = max(int(plan.frames[0]) - 1, s.speeds.skip), min(int(plan.frames[-1]) + 2, pose.n_frames)  # (``over_bounds``')
    kernels_reach.carry_tries(layers, pose.local_rot, pose.rot_changed, pose.turned, pose.positions, pose.rotations, pose.translations,
                              pose.moving, pose.skeleton.offsets, int(pose.parents[limb[0]]), limb,
                              int((limb == hinge[0, 1]).nonzero()[0][0]), at, lo, hi, np.asarray(bounds, np.float64),
                              float(pose.frame_time), s.hinge(hinge[0]), float(scale[0]), np.ascontiguousarray(captured), BENT, SAME)
    pose.refresh(at, limb)


def _lean_and_reach(s):
    """The trunk's lean (``_lean_trunk``), then the arms and other chains onto it (``_reach``).
    Where the speed governor eased a hand in and out over longer than its trunk's lean was timed
    over (a reach asked with short eases or none), both again over the hand's eases: the trunk
    leans in as the hand reaches, not in the window's first frame.
    Where a lean timed late leaves a hand short (``HELD_MISS``) of a goal its arm reaches while held (the trunk,
    not yet come to meet the arm in an ease, leaves the shoulder's limit for the limit pass to pull
    the hand back from, on into the hold), both again with the lean over the whole ease, kept where
    that brings the hands nearer."""
    before = _Saved(s) if any(p.task.effector in HANDS for p in s.reaches) else None  # (only hands lean the trunk)
    late = _lean_trunk(s)
    _reach(s, before, redone=s.lean is not None and bool(s.lean.any()))
    slower = {i: s.governed[id(p.task)][1] for i, p in enumerate(s.reaches) if p.task.effector in HANDS
              and id(p.task) in s.governed and np.greater(s.governed[id(p.task)][1], p.eases).any()}
    if slower and s.lean is not None and s.lean.any():
        before.restore()
        for i, eases in slower.items():
            s.reaches[i] = retimed(s.reaches[i], tuple(max(a, b) for a, b in zip(eases, s.reaches[i].eases)), s.pose.n_frames)
        before = _Saved(s)
        late = _lean_trunk(s)
        _reach(s, before)
    for plan in (p for p in s.reaches if p.task.effector in HANDS and id(p.task) not in s.governed):
        if plan.eases != ease_frames(plan.task, s.pose.frame_time):  # (the lean's governor eased it in longer, all the way)
            s.governed[id(plan.task)] = (1.0, plan.eases)
    if not late:
        return
    short = _held_short(s)
    if short <= HELD_MISS:
        return
    leaned_late = _Saved(s, before.kept.nonzero()[0])
    before.restore()
    again = _Saved(s)
    _lean_trunk(s, (0.0,))
    _reach(s, again)
    if _held_short(s) >= short:
        again.restore()
        leaned_late.restore()


class _Saved:
    """What the lean and the reaches change, as it is now (``restore``): the working pose's rows
    at ``frames`` (default the windows of the reaches not of feet, the only frames the lean and
    their solves change) and at those ``keep`` is given before they change (``collide.clear_arms``'
    re-solves), and the reaches' records."""

    def __init__(self, s, frames=None):
        if frames is None:
            feet = {s.body.effector(f) for f in FEET}
            frames = [p.frames for p in s.reaches if p.joint not in feet]
            frames = frames[0] if len(frames) == 1 else np.concatenate(frames + [[]]).astype(np.int64)
        self.s, self.kept, self.rows = s, np.zeros(s.pose.n_frames, bool), []
        self.keep(frames)
        self.records = {k: {j: np.copy(v) if isinstance(v, np.ndarray) else v for j, v in getattr(s, k).items()}
                        for k in REACH_STATE}
        self.lean = s.lean

    def keep(self, frames):
        """Keep the pose's rows at ``frames`` not yet kept, as they are now."""
        new = np.zeros_like(self.kept)
        new[frames] = True
        new = consecutive((new & ~self.kept).nonzero()[0])  # (a slice where consecutive: copied at memory speed)
        if not isinstance(new, slice) and not new.size:
            return
        self.kept[new] = True
        self.rows.append((new, {k: getattr(self.s.pose, k)[new].copy() for k in POSE_STATE}))

    def restore(self):
        """The kept rows and the records back as they were."""
        for frames, arrays in self.rows:
            for k, v in arrays.items():
                getattr(self.s.pose, k)[frames] = v
        for k, v in self.records.items():
            setattr(self.s, k, dict(v))
        self.s.lean = self.lean


def _held_short(s):
    """Arm lengths: the farthest a hand ends beyond its tolerance of a goal within its arm's
    reach, held (at the eases' peak where they fill the window)."""
    short = 0.0
    for plan in (p for p in s.reaches if p.task.effector in HANDS and not len(p.via)):
        held = _held_rows(plan)
        short = max(short, kernels_reach.held_miss(s.pose.positions, plan.frames[held], np.ascontiguousarray(plan.goal[held]),
                                                   s.body.path(*s.body.limb(plan.task.effector)), s.tolerance(plan.task.effector)))
    return short


def _lean_trunk(s, latenesses=LEAN_LATENESS):
    """The trunk leaned (the spine sharing the turn) towards hands' goals beyond the arm, as
    late as the arm's shortfall has it (``trunk_lean``), or less late (``latenesses``) where
    that turns a spine joint faster in the windows than both leaning over the whole ease does
    and ``GOVERNOR`` times its robust peak (``ROBUST_PERCENTILE``) in the source: the trunk
    moves like the capture. Where even the lean kept turns a spine joint faster than its speed
    bound (``SourceSpeeds.bounds``: eases asked short, or none), the leaning hands' reaches ease
    in and out over longer (``_slower_leans``, up to ``GOVERN_EASE`` of the window each) and the
    trunk leans again over them. latenesses: those tried in turn (``kernels.reach.lean_timing``). Returns the
    lateness kept (0: over the whole ease, or no lean)."""
    pose, body, ft = s.pose, s.body, s.pose.frame_time
    spine = spine_of(body)
    hands = [p for p in s.reaches if p.task.effector in HANDS]
    if not spine.size or not hands:
        return 0.0
    lean_of = trunk_lean(hands, body, s.anatomy, pose.positions, pose.rotations, ft)
    if lean_of is None:
        s.lean = np.zeros((pose.n_frames, 3))
        return 0.0
    limit = s.speeds.bounds(spine)
    for attempt in range(GOVERN_TRIES):
        tried = _timed_lean(s, lean_of, hands, spine, latenesses)
        need = float((tried[3] / limit).max()) / GOVERN_MARGIN
        if need * GOVERN_MARGIN <= 1.0 or attempt == GOVERN_TRIES - 1 or not _slower_leans(s, need, tried[0]):
            break
        hands = [p for p in s.reaches if p.task.effector in HANDS]
        lean_of = trunk_lean(hands, body, s.anatomy, pose.positions, pose.rotations, ft)
    lean, frames, local, _, lateness = tried
    pose.set_rotations(frames, spine, local)
    s.lean = lean
    return lateness


def _slower_leans(s, need, lean):
    """Whether the hands' reaches whose windows the trunk's ``lean`` (F, 3) turns in were eased
    in and out over longer, by ``need`` times (``_longer_eases``; their plans retimed)."""
    changed = False
    for i, plan in enumerate(s.reaches):
        if plan.task.effector in HANDS and norms(lean[plan.frames]).any():
            eases, longer = _longer_eases(plan.eases, need, int(GOVERN_EASE * plan.frames.size))
            if longer > 1.0 and eases != plan.eases:
                s.reaches[i], changed = retimed(plan, eases, s.pose.n_frames), True
    return changed


def _timed_lean(s, lean_of, hands, spine, latenesses):
    """``(lean (F, 3), frames (M,), local rotations (M, S, 4), peaks (S,) rad/s, lateness)``: the
    lean ``_lean_trunk`` keeps of ``lean_of`` (``trunk_lean``'s ``TrunkLean``) over the ``hands``' windows."""
    pose, body, ft = s.pose, s.body, s.pose.frame_time
    parent = int(body.skeleton.parents[spine[0]])
    spans = [np.arange(max(p.frames[0] - 1, 0), min(p.frames[-1] + 2, pose.n_frames)) for p in hands]
    rows = spans[0] if len(spans) == 1 else np.unique(np.concatenate(spans))
    steps = (rows[1:] - rows[:-1] == 1).nonzero()[0] + 1  # (the rows stepped into from the one before: in and about the windows)
    own = s.speeds.rates(spine)[0][s.speeds.skip:]
    bound = GOVERNOR * percentile(own, ROBUST_PERCENTILE) if len(own) else np.zeros(spine.size)
    before = gather(pose.local_rot, rows, spine)

    def lean_by(lateness):  # for each of (L,): the lean, the frames it turns, their local rotations, each spine joint's peak speed
        n = len(lateness)  # (``kernels.reach.timed_leans``: all L in one pass)
        lean, peaks = np.empty((n, pose.n_frames, 3)), np.empty((n, spine.size))
        local, turned = np.empty((n, rows.size, spine.size, 4)), np.empty((n, rows.size), bool)
        scratch = np.empty((3, rows.size, spine.size, 4)), np.empty((pose.n_frames, 3)), np.empty(pose.n_frames)
        kernels_reach.timed_leans(lean, local, turned, peaks, *scratch, *lean_of, np.asarray(lateness, np.float64), rows, before, steps,
                                  pose.rotations, spine, parent, float(ft))
        return [(lean[i], rows[turned[i]], local[i][turned[i]], peaks[i], lateness[i]) for i in range(n)]

    tried, = lean_by(latenesses[:1])
    if not (tried[3] <= bound).all() and tried[4] > 0.0:  # the rest at once: over the whole ease (the pace to keep), later ones
        whole, *later = lean_by((0.0,) + latenesses[1:])
        bound = np.maximum(bound, whole[3])
        tried = next((t for t in [tried, *later] if (t[3] <= bound).all()), whole)
    return tried


def _reach(s, saved=None, redone=False):
    """Hands, the head and raw joints onto their blended targets (feet were placed with the legs), the
    frames ``collide.clear_arms`` re-solves kept in ``saved`` (a ``_Saved``) first. redone: a hand the
    governor eases in longer is reached again over its longer eases (``_lean_and_reach``: the trunk leans):
    its first try that turns too fast says how much longer, and the governor's further tries are left to
    that pass, which measures them with the trunk leaning as it will. A hand whose
    goal stays out of reach while held (and has no waypoints) travels around its shoulder
    (``arc_targets``): its direction from the shoulder turns towards the goal's while its distance
    heads for the arm's length, so the arm swings up or out as an arm does, instead of folding in on
    a straight line and then snapping straight, and straightens only as the hold begins; the report
    measures the hand against the arc to the goal itself. Where the arc would turn the arm faster
    than its speed bound (``mocap.edit.speed``), it eases in and out over longer (up to
    ``GOVERN_EASE`` of the window each), then goes only a share of the way (``governed``); the arc's
    targets keep out of the torso (``collide.torso_targets``)."""
    feet = {s.body.effector(f) for f in FEET}
    for plan in s.reaches:
        if plan.joint in feet:
            continue
        name, at = plan.task.effector, s.pose.positions[consecutive(plan.frames)]
        shoulder = at[:, s.body.limb(name)[0]] if name in HANDS else None
        arm = arm_length(s.body, name, at) if name in HANDS else None
        if name not in HANDS or len(plan.via) or not (norms(plan.goal - shoulder) > arm)[_held_rows(plan)].any():
            if name in HANDS and not len(plan.via):
                _eased_limb(s, plan)
            else:
                _solve_limb(s, name, plan.frames, plan.targets(at[:, plan.joint]), ease=_ease_s(plan, s.pose.frame_time))
            continue
        start, shoulder = at[:, plan.joint].copy(), shoulder.copy()  # (``at`` is a view the solve moves)
        limb = s.body.path(s.body.limb(name)[0], plan.joint)
        before, share, w = s.pose.local_rot[plan.frames][:, limb], 1.0, plan.w
        eases, longest = plan.eases, int(GOVERN_EASE * plan.frames.size)
        best = None  # (overspeed, attempt, share, eases, the limb's rotations): the slowest solve so far
        for attempt in range(GOVERN_TRIES):  # an arm the goal would whip eases over longer, then reaches less
            _solve_limb(s, name, plan.frames, collide.torso_targets(s, name, plan.frames,
                                                                    arc_targets(start, shoulder, plan.goal, share * w, arm)))
            over = overspeed(s.pose.local_rot, plan.frames, limb, s.speeds, s.pose.frame_time)
            if best is None or over < best[0]:
                best = (over, attempt, share, eases, s.pose.local_rot[plan.frames][:, limb])
            if over <= 1.0 + GOVERN_ROUNDING or attempt == GOVERN_TRIES - 1:
                break
            need = over / GOVERN_MARGIN
            eases, longer = _longer_eases(eases, need, longest)
            share *= longer / need
            if redone and eases != plan.eases:  # (the tries are the redo's, over these eases with the trunk leaning over them)
                s.governed[id(plan.task)] = (share, eases)
                break
            w = window_weights(s.pose.n_frames, plan.task.start, plan.task.stop, *eases)[plan.frames]
            s.pose.set_rotations(plan.frames, limb, before)
        if best[1] != attempt:  # (the limits can make going less of the way turn faster)
            s.pose.set_rotations(plan.frames, limb, best[4])
        _, attempt, share, eases, _ = best
        if attempt:
            s.governed[id(plan.task)] = (share, eases)
        s.targets[plan.joint][plan.frames] = arc_targets(start, shoulder, plan.goal, plan.w)
    def clear(hand, frames, targets):
        if saved is not None:
            saved.keep(frames)
        _solve_limb(s, hand, frames, targets)
    collide.clear_arms(s, clear)
