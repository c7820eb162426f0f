"""Solved limbs brought back within their anatomical limits (``mocap.anatomy``): the elbow or
knee turned about the limb's line where that suffices, else the target pulled back towards the
capture."""

import numpy as np
from scipy.ndimage import distance_transform_edt, gaussian_filter1d, maximum_filter1d

from mocap.arrays import norms, unit
from mocap.edit.limb import restarts
from mocap.kernels import leg as kernels_leg, limb as kernels
from mocap.edit.pose import SAME, consecutive, gather
from mocap.edit.tasks import FEET, HANDS, smooth_up, smootherstep
from mocap.rotations import cross, quat_mul, rotate_about, swing_between

SWIVELS = sorted(np.radians(np.arange(-90.0, 91.0, 5.0)), key=abs)  # turns of a knee tried, smallest first
ARM_SWIVELS = sorted(np.radians(np.arange(-180.0, 181.0, 5.0)), key=abs)  # an elbow's: it may swing out and up past the side
UNFOLD_MARGIN_DEG = 2.0  # an elbow folded past its limit is opened to this far inside it
UNFOLD_SPEED = 3.0  # of the pull-back's speed: the fastest an unfolding elbow moves the hand out
FLIP = np.radians(90.0)  # a turn keeping the limits that changes more between frames ...
SPIN = np.radians(20.0)  # ... has the solved elbow's or knee's spin about the limb's line, where faster a frame, ...
SPIN_S = 0.3  # ... smoothed over this many seconds (a Gaussian's sigma) first
BACK_OFF_STEPS = 8  # bisection steps pulling a target back within the limbs' limits (1/256 of the way)


def limb_roles(name):
    """The limit roles of a hand's or foot's limb: (shoulder, elbow) or (hip, knee)."""
    side = name.split("_")[0]
    return (f"{side}_shoulder", f"{side}_elbow") if name in HANDS else (f"{side}_hip", f"{side}_knee")


def limb_checks(anatomy, name, source_breaks):
    """A foot's limb's limit checks (``limb_roles`` and, where it has a toe, the ankle) as
    ``kernels.leg.set_and_check`` takes them: ``(hinge, joints, axes, side, neutral, bounds)``
    (``Anatomy.broken``'s), the capture's breaks of each (R, F) bool, and the ankle's row (-1: none)."""
    ankle = f"{name.split('_')[0]}_ankle"
    roles = limb_roles(name) + ((ankle,) if ankle in anatomy.ends else ())
    picked, checks = anatomy.checks(roles)
    return checks, np.stack([source_breaks[r] for r in picked]), picked.index(ankle) if ankle in picked else -1


def set_checked(pose, frames, joints, local, checks):
    """Give a foot's leg ``joints`` (K,) the local rotations ``local`` (N, K, 4) at ``frames`` (N,)
    (``WorkingPose.set_rotations``) and check the limits ``within_limits`` checks first there
    (``checks``: ``limb_checks``), in one kernel call: whether any breaks that the capture keeps
    (``within_limits`` then has something to do; else it changes nothing)."""
    frames, joints = np.asarray(frames, np.int64), np.asarray(joints, np.int64)
    if not frames.size:
        return False
    (hinge, columns, axes, side, neutral, bounds), breaks, ankle = checks
    bad = np.empty((2, frames.size), bool)
    kernels_leg.set_and_check(bad, pose.positions, pose.rotations, pose.local_rot, pose.rot_changed, pose.turned,
                              pose.skeleton.layout, pose.translations, pose.moving, frames, joints,
                              np.ascontiguousarray(local, np.float64), SAME, pose.subtree(joints), hinge, columns, axes, side,
                              neutral, bounds, breaks, ankle)
    return bool(bad.any())


def within_limits(pose, solve, anatomy, name, frames, targets, source_breaks, retreat, up, swivel_rate, pull_speed,
                  keep_out=None, keep_turns=False):
    """Bring a solved limb of the working ``pose`` back within its anatomical limits.

    A hand's target so near its shoulder that the elbow folds past its limit first moves out
    from the shoulder until it does not (``_Limb.unfold``; again after any pull-back below).
    Where the solution breaks a limit of the limb's joints (shoulder and elbow, or hip, knee and,
    the foot held as it was on the ground, ankle) that the capture kept: first turn the elbow or
    knee about the line from the shoulder (hip) to the wrist (ankle), which leaves the hand or
    foot where it is, by the smallest angle that keeps the limits, smoothed over frames (never
    turned exactly at single frames, which snaps; where that turn jumps by more than ``FLIP``
    between frames, measured from a bend that spins about the line, from that bend's spin smoothed
    first: ``_Limb.despun``); where that falls short, pull the target back
    towards ``retreat`` (N, 3), where the effector may safely be, to the largest fraction that
    keeps them (bisection, smoothed). Turns change at most ``swivel_rate(the largest)`` radians a
    frame (through none where they change side) and targets are pulled back and let go at most
    ``pull_speed`` units a frame, easing to none at the edges of ``frames`` (a limit the
    capture's pose next to them keeps), so neither snaps. Before all that, a held foot that would
    break its ankle's limit turns with the shin as far as needed (its hold smoothed below 1),
    where that does not lower its toe (``up``: the clip's ``Up``). ``solve(targets, at,
    pole=None, hold=None)`` solves the limb from where it was before at rows ``at`` of ``frames``:
    ``(joints, local)``. ``keep_out(positions, columns, rows)``: (rows,) bool, the rows of
    ``frames`` where the limb in ``positions`` (its joints at ``columns``) is somewhere it must
    not be (``mocap.edit.collide``), kept out of like a limit. keep_turns: an elbow turned to keep
    them stays turned towards where the turn put it as its target is then pulled back or unfolded
    (an arm swung round its shoulder: solved plain again, it swung back in a frame); without it
    the turn is dropped there, eased out beside the frames that keep it (``_Limb._faded``).
    Returns the frames changed.
    """
    limb = _Limb(pose, solve, anatomy, name, frames, source_breaks, keep_out)
    ankle = limb.hold_ankle(targets, up) if limb.toe is not None else None  # (its check, where it left the limb as it was)
    if name in HANDS:
        targets = limb.unfold(targets, pull_speed)
    full, rot = limb.current()
    bad = limb.breaks(full, rot, ankle=ankle)
    if bad.any():
        turn = limb.smallest_turns(full, rot, bad)
        if (np.abs(np.diff(turn)) > FLIP).any():  # (NaN: no turn keeps them) it jumps or flips sides: the bend spins
            full, rot, bad = limb.despun(full, rot, targets, swivel_rate)
            turn = limb.smallest_turns(full, rot, bad)
        turn = limb.smoothed(np.nan_to_num(turn), swivel_rate)
        at = np.flatnonzero(turn != 0)
        if at.size:
            limb.redo(at, targets[at], limb.turned(full, at, turn[at]))
            if keep_turns:
                limb.poles = np.where((turn != 0)[:, None], limb.current()[0][:, limb.middle], np.nan)
            else:
                limb.fade = np.abs(turn).max(), swivel_rate
        bad = limb.breaks(*limb.current())
    if bad.any():  # the smoothed turn falls short: the target comes back towards the capture
        targets = limb.pull_back(targets, retreat, bad, pull_speed)
        if name in HANDS:  # (back towards the capture may fold the elbow again)
            limb.unfold(targets, pull_speed)
    return np.unique(np.concatenate(limb.changed)) if limb.changed else np.zeros(0, np.int64)


class _Limb:
    """A limb of the working pose being brought within its limits (``within_limits``): its
    joints' columns in the poses it checks, what it checks, how it is solved again."""

    def __init__(self, pose, solve, anatomy, name, frames, source_breaks, keep_out):
        body = anatomy.body
        roles = limb_roles(name)
        joints = body.joint(roles[0]), body.joint(roles[1]), body.effector(name)
        ankle = f"{name.split('_')[0]}_ankle"
        roles += (ankle,) if name in FEET and ankle in anatomy.ends else ()
        self.toe = anatomy.ends[ankle] if ankle in roles else None
        self.ankle, self.roles = ankle, roles
        self.at = consecutive(frames)
        if isinstance(self.at, slice):  # the working pose's own rows, as views
            self.needed = np.arange(body.skeleton.n_joints)
        else:  # the limits' joints only, copied
            self.needed = body.skeleton.with_ancestors(list(joints) + [body.joint("chest"), body.joint("pelvis")]
                                                       + ([] if self.toe is None else [self.toe]))
        self.columns = np.full(body.skeleton.n_joints, -1)
        self.columns[self.needed] = np.arange(self.needed.size)  # where each joint is in the poses below
        self.upper, self.middle, self.end = (int(self.columns[j]) for j in joints)
        self.pose, self.solve, self.anatomy, self.frames, self.keep_out = pose, solve, anatomy, frames, keep_out
        self.source_breaks = source_breaks
        self.kept = ~np.any([source_breaks[r][self.at] for r in roles], axis=0)  # the capture's own are not the edit's
        self.restart = restarts(frames)
        self.swivels = np.asarray(ARM_SWIVELS if name in HANDS else SWIVELS)
        self.poles = None  # (N, 3) where an elbow was turned: the points it is solved towards from then on (NaN: none)
        self.fade = None  # (the largest turn, swivel_rate) where one was made and is dropped where pulled back
        self.changed = []

    def breaks(self, p, r, rows=slice(None), ankle=None):
        """(rows,) bool: where the limb in positions ``p`` and rotations ``r`` breaks a limit the
        capture kept (or is where ``keep_out`` says it must not be); ``ankle``: the ankle's limit
        already checked there (``anatomy.broken``'s (rows,) bool), None: checked here."""
        roles = self.roles if ankle is None else [r for r in self.roles if r != self.ankle]
        broken = list(self.anatomy.broken(p, r, roles, self.columns).values()) + ([] if ankle is None else [ankle])
        out = np.any(broken, axis=0) & self.kept[rows]
        return out if self.keep_out is None else out | self.keep_out(p, self.columns, rows)

    def redo(self, at, targets_at, poles=None, hold=None):
        poles = self.poles[at] if poles is None and self.poles is not None else poles
        joints, local = self.solve(targets_at, at, poles, hold)
        self.pose.set_rotations(self.frames[at], joints, local)
        self.changed.append(self.frames[at])

    def turned(self, full, at, angle):
        """(N, 3) the middle joint turned by ``angle`` (N,) about the limb's line at rows ``at``."""
        b, m, e = full[at, self.upper], full[at, self.middle], full[at, self.end]
        return b + rotate_about(m - b, unit(e - b), angle)

    def current(self):
        """``(positions, rotations)`` of the limb's frames, its needed joints' columns."""
        pose, at = self.pose, self.at
        if isinstance(at, slice):
            return pose.positions[at], pose.rotations[at]
        return gather(pose.positions, at, self.needed), gather(pose.rotations, at, self.needed)

    def hold_ankle(self, targets, up):
        """A held foot that would break its ankle's limit turns with the shin instead, where its toe
        stays up. Returns the ankle's ``anatomy.broken`` check (N,) bool where it breaks none (the
        limb as it was), else None."""
        pose, frames, toe = self.pose, self.frames, self.toe
        full, rot = self.current()
        broken = self.anatomy.broken(full, rot, (self.ankle,), self.columns)[self.ankle]
        ankle_bad = broken & ~self.source_breaks[self.ankle][frames]
        if not ankle_bad.any():
            return broken
        held = up.height(full[:, self.columns[toe]])
        release = np.minimum(smooth_up(ankle_bad.astype(np.float64), pose.frame_time), 1.0)
        at = np.flatnonzero(release > 0)
        self.redo(at, targets[at], hold=1.0 - release[at])
        lower = up.height(pose.positions[frames, toe]) < held - 1e-9 * np.abs(held).max()
        if lower.any():
            release = np.minimum(release, 1.0 - np.minimum(smooth_up(lower.astype(np.float64), pose.frame_time), 1.0))
            self.redo(at, targets[at], hold=1.0 - release[at])

    def unfold(self, targets, pull_speed):
        """The targets where the elbow folds past its limit moved straight out from the shoulder
        to the nearest place the arm reaches bent within it (an arm folded shut near its
        shoulder instead opens), ramped at ``UNFOLD_SPEED`` times ``pull_speed`` units a frame;
        the limb solved again there. Returns the targets (N, 3), moved."""
        full, rot = self.current()
        role = self.roles[1]
        folded = self.anatomy.broken(full, rot, (role,), self.columns)[role] & self.kept
        if not folded.any():
            return targets
        base, middle, end = full[:, self.upper], full[:, self.middle], full[:, self.end]
        upper, lower = norms(middle - base), norms(end - middle)
        bend = self.anatomy.limits[role.split("_")[1]][1] - UNFOLD_MARGIN_DEG
        nearest = np.sqrt(upper * upper + lower * lower + 2.0 * upper * lower * np.cos(np.radians(bend)))
        out = targets - base
        dist = norms(out)
        way = np.where((dist > 1e-9 * nearest)[:, None], out, end - base)
        push = self.ramp(np.where(self.kept, np.maximum(nearest - dist, 0.0), 0.0), UNFOLD_SPEED * pull_speed)  # (continuous: 0 where it starts)
        at = np.flatnonzero(push > 0)
        if not at.size:
            return targets
        targets = targets.copy()
        targets[at] += push[at, None] * unit(way[at])
        self.redo(at, targets[at])
        return targets

    def despun(self, full, rot, targets, swivel_rate):
        """Where the solved elbow or knee spins about the limb's line faster than ``SPIN`` a frame (a
        target passing near the line the solve takes its bend from: 200 degrees in 4 frames), it
        is turned to the spin smoothed over ``SPIN_S`` (a Gaussian's sigma) within two of those
        of it, so the turns that keep the limits are measured from a bend that moves smoothly;
        the turn grows at most ``swivel_rate(the largest)`` a frame from the ends of ``frames``.
        Returns ``(positions, rotations, breaks)``."""
        b, m, e = full[:, self.upper], full[:, self.middle], full[:, self.end]
        line = unit(e - b)
        across = unit((m - b) - np.einsum("ni,ni->n", m - b, line)[:, None] * line)
        step = np.arctan2(np.einsum("ni,ni->n", cross(across[:-1], across[1:]), line[1:]),
                          np.einsum("ni,ni->n", across[:-1], across[1:]))
        step = np.where(self.restart[1:] != 0, 0.0, step)
        fast = np.abs(step) > SPIN
        if not fast.any():
            return full, rot, self.breaks(full, rot)
        sigma = max(1.0, SPIN_S / self.pose.frame_time)
        spin = np.r_[0.0, np.cumsum(step)]
        near = maximum_filter1d(np.r_[fast, False].astype(np.float64), int(4 * sigma) + 1)
        turn = (gaussian_filter1d(spin, sigma, mode="nearest") - spin) * gaussian_filter1d(near, 0.5 * sigma)
        size = np.abs(turn)
        turn = np.sign(turn) * np.minimum(size, self.ramp(np.full(size.size, np.pi), swivel_rate(size.max())))
        at = np.flatnonzero(np.abs(turn) > 1e-3)
        self.redo(at, targets[at], self.turned(full, at, turn[at]))
        full, rot = self.current()
        return full, rot, self.breaks(full, rot)

    def smallest_turns(self, full, rot, bad):
        """(N,) the smallest of ``self.swivels`` that keeps the limits at ``bad`` frames (NaN: none), 0
        elsewhere, on one side over each run of bad frames where that side can."""
        middle, end = self.middle, self.end
        todo = np.flatnonzero(bad)
        turn = np.where(bad, np.nan, 0.0)
        if not todo.size:
            return turn
        angles = np.repeat(self.swivels, todo.size)  # all candidates at once: (self.swivels.size * bad,)
        at = np.tile(todo, self.swivels.size)
        trial, trial_rot = full[at], rot[at]
        trial[:, middle] = self.turned(full, at, angles)  # turning about the limb's line moves only the middle joint ...
        # ... and swings the lower bone, which carries the ankle's frame
        trial_rot[:, middle] = quat_mul(swing_between(full[at, end] - full[at, middle], trial[:, end] - trial[:, middle]),
                                        rot[at, middle])
        ok = ~self.breaks(trial, trial_rot, at).reshape(self.swivels.size, todo.size)
        cost = np.where(ok, np.abs(self.swivels)[:, None], np.inf)  # (S, bad): each side's smallest, per frame
        sides = np.stack([np.where(self.swivels[:, None] <= 0, cost, np.inf).min(0),
                          np.where(self.swivels[:, None] >= 0, cost, np.inf).min(0)])  # (2, bad): -, +
        # one side over each run of bad frames (the one turning less over it), so the swivel never flips across
        run = np.cumsum(np.diff(todo, prepend=todo[0] - 2) != 1) - 1
        totals = np.stack([np.bincount(run, np.minimum(c, np.pi)) for c in sides])  # (2, runs)
        side = (totals[1] < totals[0]).astype(np.int64)[run]
        pick = sides[side, np.arange(todo.size)]
        other = sides[1 - side, np.arange(todo.size)]
        sign = np.where(np.isfinite(pick), 2 * side - 1, 1 - 2 * side)
        turn[todo] = np.where(np.isfinite(pick), pick, np.where(np.isfinite(other), other, np.nan)) * sign
        return turn

    def ramp(self, x, rate, edges=None):
        """(N,) ``x`` (N,) >= 0 changing at most ``rate`` a frame, none beyond the frames (nor
        across ``edges`` (N,) bool, where a run begins anew)."""
        out = np.empty(self.frames.size)
        starts = self.restart if edges is None else np.maximum(self.restart, edges.astype(np.int8))
        kernels.ramped(out, np.ascontiguousarray(x, np.float64), starts, rate)
        return out

    def smoothed(self, turn, swivel_rate):
        """Each frame's turn on the side of the nearest frame that needs one, through none between sides."""
        need = np.flatnonzero(turn)
        if not need.size:
            return turn
        sign = np.where(np.interp(np.arange(self.frames.size), need, np.sign(turn[need])) >= 0.0, 1.0, -1.0)
        size = smooth_up(np.abs(turn), self.pose.frame_time)
        return sign * self.ramp(size, swivel_rate(size.max(initial=0.0)), np.r_[False, sign[1:] != sign[:-1]])

    def pull_back(self, targets, captured, bad, pull_speed):
        """The targets pulled back towards ``captured`` (N, 3) to the largest share that keeps the
        limits at ``bad`` frames (bisection), smoothed and ramped at ``pull_speed`` units a frame.
        Returns the targets (N, 3), pulled back."""
        rows = np.flatnonzero(bad)
        lo, hi = np.zeros(rows.size), np.ones(rows.size)
        for _ in range(BACK_OFF_STEPS):
            mid = 0.5 * (lo + hi)
            joints, local = self.solve(captured[rows] + mid[:, None] * (targets[rows] - captured[rows]), rows,
                                       None if self.poles is None else self.poles[rows])
            ok = ~self.breaks(*(np.take(a, self.needed, axis=1) for a in self.pose.preview(self.frames[rows], joints, local)), rows)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        share = np.ones(self.frames.size)
        share[rows] = lo
        way = np.sqrt(np.einsum("ni,ni->n", targets - captured, targets - captured)).max()
        share = 1.0 - self.ramp(smooth_up(1.0 - share, self.pose.frame_time), pull_speed / max(way, 1e-300))
        at = np.flatnonzero(share < 1.0)
        targets = targets.copy()
        targets[at] = captured[at] + share[at, None] * (targets[at] - captured[at])
        elbows = self.current()[0][:, self.middle].copy()
        self.redo(at, targets[at])
        if self.poles is None and self.fade is not None:
            self._faded(at, targets[at], elbows)
        return targets

    def _faded(self, at, targets_at, elbows):
        """Rows ``at`` solved plain again (their turn dropped) next to rows not pulled back that keep
        it: the elbow solved towards where it was (``elbows`` (N, 3)) there, easing to plain over the
        frames the largest turn takes at its swivel rate, so that the turn is not dropped in a frame."""
        turn, rate = self.fade
        kept = np.ones(self.frames.size, bool)
        kept[at] = False
        if not kept.any():
            return
        steps = np.ceil(turn / max(rate(turn), 1e-12))
        w = smootherstep(1.0 - distance_transform_edt(~kept)[at] / (steps + 1.0))
        near = np.flatnonzero(w > 0.0)
        if not near.size:
            return
        plain = self.current()[0][at[near], self.middle]
        self.redo(at[near], targets_at[near], w[near, None] * elbows[at[near]] + (1.0 - w[near, None]) * plain)
