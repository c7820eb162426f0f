"""The speed governor: how fast an edit may turn each joint, tied to the clip's own speeds.

Every joint gets a bound, ``GOVERNOR`` times its own peak local angular speed in the source (a
reference pose in frame 0 left out), and never below ``MIN_SPEED``; solves keep under it (a
knee's or elbow's bend changes at most that much a frame), an arm reaching out of reach that
would outrun it eases longer and goes less far (``overspeed``), and the report names every
frame past ``SNAP`` as a snap. The pelvis's travel has its bounds too (``Travel``): a reach's
carry keeps within them, and the report names the frames past them.
"""

import numpy as np

from mocap.arrays import percentile
from mocap.edit.pose import reference_pose
from mocap.kernels import carry as carry_kernels, measures, pose as pose_kernels

GOVERNOR = 2.0  # times a joint's own peak speed in the source: the most an edit may turn it
MIN_SPEED = np.radians(300.0)  # rad/s: the bound of a joint the capture hardly turns
MIN_JERK_PEAK = 1.875  # a minimum-jerk move's peak speed, times its mean (size / time)
ALLOWANCE = 1.2  # times a minimum-jerk move's peak: what a timed move to a reachable pose may add
SNAP = 2.5  # times a joint's peak in the source (and at least SNAP_MIN): faster is a snap, unmet
SNAP_MIN = np.radians(360.0)  # rad/s
SNAP_ALLOWANCE = 1.25  # times a minimum-jerk move's peak: what a timed move may add before it snaps
SNAP_SHORTEST_S = 0.1  # seconds: a timed move eased over less is excused no faster than one over this (a 10-frame
# window's default eases, 3 frames at 120 fps, turned a walk's elbow at 6,300 deg/s unreported)
TRAVEL_S = 1.0 / 30.0  # seconds: the steps the pelvis's travel is measured over (a viewer's frame; finer is capture noise)
TRAVEL_RATIO = 1.5  # times the source's robust peak travel speed (acceleration), or its peak: faster is unmet ...
TRAVEL_MIN = (0.5, 3.0)  # ... and at least this (legs/s, legs/s^2: a standing body's brisk shift of its weight)
BIGGEST = np.finfo(np.float64).max  # what np.nan_to_num makes of an infinity
TRAVEL_MARGIN = 0.95  # of the bounds: where a carry aims the pelvis's peak travel (the written file rounds)


def turns(a, b):
    """(...) radians between unit quaternions ``a`` and ``b`` (..., 4), the short way round."""
    return 2.0 * np.arccos(np.minimum(np.abs(np.einsum("...i,...i->...", a, b)), 1.0))


class SourceSpeeds:
    """Of ``motion``, from its local rotations ``local`` (F, J, 4) (kept, a copy): ``skip`` (1
    after a reference pose in frame 0, else 0) and, measured for each joint where first asked (an
    edit turns a few of them), its angular speed and acceleration (``rates``) and its ``peak``
    speed over the motion."""

    def __init__(self, motion, local):
        self.local = local.copy()
        self.frame_time = motion.frame_time
        self.skip = 1 if reference_pose(motion, self.local) else 0
        n, k = local.shape[:2]
        self._speed, self._accel = np.empty((max(n - 1, 0), k)), np.empty((max(n - 2, 0), k))
        self._peak, self._known = np.zeros(k), np.zeros(k, bool)

    def rates(self, joints):
        """Angular speed (F - 1, K) rad/s and acceleration (F - 2, K) rad/s^2 of ``joints`` (K,) (``rates``)."""
        self.measure(joints)
        return self._speed[:, joints], self._accel[:, joints]

    def peak(self, joints):
        """rad/s: the peak speed of ``joints`` (an index, or (K,)) over the motion (0 for a joint
        that cannot turn)."""
        self.measure(joints)
        return self._peak[joints]

    def measure(self, joints):
        """Measure ``joints`` (an index, or (K,)) now, those not yet known in one pass."""
        if self._known[joints].all():
            return
        asked = np.zeros_like(self._known)
        asked[joints] = True
        new = (asked & ~self._known).nonzero()[0]  # (ascending, each once)
        pose_kernels.angular_rates(self._speed, self._accel, self.local, new, float(self.frame_time))  # (into their columns)
        moving = self._speed[self.skip:, new]
        self._peak[new] = moving.max(0) if moving.size else 0.0
        self._known[new] = True

    def bound(self, joint, angle=0.0, seconds=np.inf):
        """rad/s: the fastest an edit may turn ``joint``; for a timed move of it by ``angle``
        radians over ``seconds`` (an ease to a reachable pose), also its own peak and what a
        minimum-jerk move of that size and time needs."""
        return float(self.bounds(joint, angle, seconds))

    def bounds(self, joints, angles=0.0, seconds=np.inf):
        """(K,) rad/s: ``bound`` of each of ``joints`` (K,) for its move by ``angles`` (K,)."""
        peak = self.peak(joints)
        timed = peak + ALLOWANCE * MIN_JERK_PEAK * np.asarray(angles, np.float64) / seconds if seconds > 0 else np.inf
        return np.fmax(np.maximum(GOVERNOR * peak, MIN_SPEED), timed)  # (a NaN move asks nothing)

    def snap_bound(self, joints, angles, seconds):
        """(K,) rad/s: past this a timed move of ``joints`` (K,) by ``angles`` (K,) radians over
        ``seconds`` (to a reachable pose) snaps: ``SNAP`` times their peak, at least ``SNAP_MIN``,
        or their peak and ``SNAP_ALLOWANCE`` times what a minimum-jerk move of that size needs."""
        peak = self.peak(joints)
        return np.maximum(np.maximum(SNAP * peak, SNAP_MIN), peak + SNAP_ALLOWANCE * MIN_JERK_PEAK * angles / seconds)

    def snap(self, joints, local, timed=()):
        """(F - 1, K) rad/s: past this the step into each frame snaps, for ``joints`` (K,) whose
        edited local rotations are ``local`` (F, K, 4): ``SNAP`` times their peak, at least
        ``SNAP_MIN``; inside the windows of ``timed`` moves to reachable poses ``(start, stop,
        ease seconds)``, also their peak and ``SNAP_ALLOWANCE`` times what a minimum-jerk move to the pose held
        there needs (each joint's largest turn from the source over the window) over the ease, or
        over ``SNAP_SHORTEST_S`` where the ease is shorter (an ease of 0: a cut asked for, excused)."""
        peak = self.peak(joints)
        out = np.broadcast_to(np.maximum(SNAP * peak, SNAP_MIN), (len(local) - 1, len(joints))).copy()
        for start, stop, seconds in timed:
            if seconds <= 0:
                out[max(start - 1, 0):stop] = np.inf
                continue
            move = self.snap_bound(joints, turns(local[start:stop], self.local[start:stop][:, joints]).max(0),
                                   max(seconds, SNAP_SHORTEST_S))
            out[max(start - 1, 0):stop] = np.maximum(out[max(start - 1, 0):stop], move)
        return out


def travel(path, frame_time):
    """``(speed, acceleration)`` (F,) units/s and units/s^2 of a point's ``path`` (F, 3) over steps
    of ``TRAVEL_S`` (k frames, at least 1): the step from f - k to f at f, the second difference
    over f - k, f, f + k at f; NaN where a step leaves the clip."""
    speed, accel = np.full(len(path), np.nan), np.full(len(path), np.nan)
    k, inside = _steps(path, frame_time)
    speed[k:], accel[k:len(path) - k] = inside
    return speed, accel


def _steps(path, frame_time):
    """``(k, (speed (F - k,), acceleration (F - 2k,)))``: ``travel``'s steps and its values where they
    stay in the clip (from frame k on)."""
    k = max(1, int(round(TRAVEL_S / frame_time)))
    h = k * frame_time
    speed, accel = np.empty(max(len(path) - k, 0)), np.empty(max(len(path) - 2 * k, 0))
    carry_kernels.travel_steps(speed, accel, np.ascontiguousarray(path, np.float64), k, h, h**2)
    return k, (speed, accel)


class Travel:
    """How fast the pelvis travels in the source ``path`` (F, 3) (``travel``; steps out of a
    reference pose in frame 0, ``skip`` frames, left out) and how fast an edit may make it: its
    robust peaks (99.5th percentile) ``robust`` and ``peak`` (speed, acceleration), and the
    ``bounds``: ``TRAVEL_RATIO`` times the robust peak, the peak, or ``TRAVEL_MIN`` of the ``leg``
    (units), whichever is most."""

    def __init__(self, path, frame_time, leg, skip):
        self.frame_time = frame_time
        self.skip = skip + max(1, int(round(TRAVEL_S / frame_time)))
        k, inside = _steps(path, frame_time)
        tracks = [t[self.skip - k:] for t in inside]  # (the frames from skip on)
        tracks = [t[np.isfinite(t)] for t in tracks]
        self.robust = tuple(float(percentile(t, 99.5)) if t.size else 0.0 for t in tracks)
        self.peak = tuple(float(t.max()) if t.size else 0.0 for t in tracks)
        self.bounds = tuple(max(TRAVEL_RATIO * r, p, m * leg) for r, p, m in zip(self.robust, self.peak, TRAVEL_MIN))

    def room(self, source, start=0):
        """``(speed, acceleration)`` the pelvis may reach over frames ``start`` to ``start`` + N where
        the source's path there is ``source`` (N, 3): ``TRAVEL_MARGIN`` of the bounds, or as fast as
        ``source`` travels there (steps out of a reference pose left out)."""
        return tuple(max(TRAVEL_MARGIN * b, o) for o, b in zip(self._peaks(source, start), self.bounds))

    def within(self, path, room, start=0):
        """Whether ``path`` (N, 3), the pelvis's over frames ``start`` to ``start`` + N, travels
        within ``room`` (``room`` of the source's path there)."""
        return all(e <= r for e, r in zip(self._peaks(path, start), room))

    def _peaks(self, path, start):
        """The peak speed and acceleration of ``path`` (N, 3) over frames ``start`` on, NaN (a step
        out of the clip) as 0, steps out of a reference pose left out."""
        k, inside = _steps(path, self.frame_time)  # (values from frame k on)
        return [min(np.fmax.reduce(t[max(self.skip - start - k, 0):], initial=0.0), BIGGEST) for t in inside]  # (np.nan_to_num's)

    def over(self, path):
        """``(speed, acceleration, frames)`` of the edited ``path`` (F, 3): its peaks, and the frames
        (int array) past either bound (``travel``'s numbers, in one pass: ``kernels.measures.travel_over``)."""
        k = max(1, int(round(TRAVEL_S / self.frame_time)))
        h = k * self.frame_time
        fast = np.empty(len(path), bool)
        speed, accel = measures.travel_over(fast, path, k, h, h**2, self.skip, *self.bounds)
        return speed, accel, np.flatnonzero(fast)


def overspeed(local, frames, joints, speeds, frame_time, angles=None, seconds=np.inf):
    """The most any of ``joints`` (K,) turns, against its bound (``SourceSpeeds.bound``, for a
    timed move of ``angles`` (K,) radians over ``seconds`` where given), over the steps into,
    inside and out of ``frames`` (N, consecutive) of the local rotations ``local`` (F, J, 4): 1
    at the bound (``over_bounds``)."""
    return over_bounds(local, frames, joints, speeds.bounds(joints, 0.0 if angles is None else angles, seconds), speeds.skip,
                       frame_time)


def over_bounds(local, frames, joints, bounds, skip, frame_time):
    """``overspeed`` against ``bounds`` (K,) rad/s given (the steps out of a reference pose,
    ``skip`` frames, left out)."""
    a, b = max(int(frames[0]) - 1, skip), min(int(frames[-1]) + 2, len(local))
    q = local[a:b][:, joints]
    if len(q) < 2:
        return 0.0
    speed = turns(q[1:], q[:-1]).max(0) / frame_time
    return float(max((speed / bounds).tolist()))  # (Python's max: NaN as the per-joint loop had it)
