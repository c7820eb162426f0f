"""The tasks an edit is made of and their timing over frame windows.

Each task works on a half-open frame window ``[start, stop)`` with ease-in, hold and ease-out.
Easing is given in seconds (``ease_in``, ``ease_out``), or in frames (``ease_in_frames``,
``ease_out_frames``), so an edit behaves the same at 30 and at 120 fps; given neither, ``edit``
times it by the way to travel (``mocap.edit.timing``), a joint's reach on a skeleton no humanoid
mapping fits by ``EASE_S``. An effector's target is its captured position blended towards the
task's target by the window's smoothstep weight, so the edit starts and ends on the capture.
"""

import sys
from dataclasses import dataclass, field
from enum import StrEnum
from functools import lru_cache

import numpy as np

from mocap.humanoid import EFFECTORS

FEET = ("left_foot", "right_foot")
HANDS = ("left_hand", "right_hand")
EASE_S = 0.3  # seconds of ease-in and of ease-out a window gets unless told or timed (at most a third of it)
BLEND_S = 0.1  # seconds over which a contact's hold blends in and out
HEIGHT_FRACTION = 0.06  # of the leg: a heel or toe this close to its floor height is down ...
SPEED_FRACTION = 0.3  # ... if it moves slower than this many leg lengths per second across the ground
BY_ROLE = {role: name for name, role in EFFECTORS.items()}  # left_wrist -> left_hand ...: an effector by its role


class Strategy(StrEnum):
    """How much of the body a reach may use: ``LIMB`` the arm alone; ``TRUNK`` the trunk leaning
    as needed too; ``AUTO`` the pelvis carried too, as needed. (Members equal their strings.)"""

    AUTO = "auto"
    LIMB = "limb"
    TRUNK = "trunk"


STRATEGIES = tuple(s.value for s in Strategy)


@dataclass(frozen=True)
class Reach:
    """Move ``effector`` (a role: ``left_wrist``, ..., ``head``, or ``left_hand`` ..., or a joint name) to ``target``: a world
    point (3,), or one per frame of the window (stop - start, 3), over frames ``[start, stop)``.
    ease_in, ease_out: seconds, or ease_in_frames, ease_out_frames: frames (default: timed by the
    way to travel, ``mocap.edit.timing``). priority: weight of this effector where the trunk is
    shared (higher gets closer). strategy: a ``Strategy`` (or its string: ``limb``, ``trunk``,
    ``auto``). via: waypoints (K, 3) the
    effector passes on its way to the target and back; obstacles in its way add their own. pole:
    for a hand or foot, a point (3,) or one per frame of the window that its elbow or knee turns
    towards, the limb bending in the plane through its base, its target and the pole (a pole
    vector; rows of NaN, or None: it bends about its own hinge)."""

    effector: str
    target: tuple
    start: int
    stop: int
    ease_in: float | None = None
    ease_out: float | None = None
    priority: float = 1.0
    strategy: Strategy = Strategy.AUTO
    via: tuple = ()
    ease_in_frames: int | None = None
    ease_out_frames: int | None = None
    pole: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "effector", BY_ROLE.get(self.effector, self.effector))


@dataclass(frozen=True)
class PlantFeet:
    """Keep feet fixed while the capture has them on the ground, over ``[start, stop)`` (default
    the whole clip). The heel (ankle) and the toe are each down when low and slow
    (``height_fraction`` of the leg above their floor height, ``speed_fraction`` leg lengths per
    second); the foot pivots about whichever is down, keeping its captured orientation, and
    consecutive contacts blend into each other. floor: a height to put the ground at (None: where
    the capture has it); slope: (dh/dx, dh/dz) of the ground (along the two horizontal axes).
    blend: seconds (default ``BLEND_S``), or blend_frames: frames, over which each hold blends in
    and out; at most the clip's length (``mocap.edit.edit`` refuses more). reference: world
    positions (F, J, 3) of another take of the same motion on the same skeleton, where the
    contacts are detected instead (the clip before a filter; None: the clip edited)."""

    feet: tuple = FEET
    floor: float | None = None
    slope: tuple = (0.0, 0.0)
    start: int = 0
    stop: int | None = None
    blend: float | None = None
    height_fraction: float = HEIGHT_FRACTION
    speed_fraction: float = SPEED_FRACTION
    blend_frames: int | None = None
    reference: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "feet", tuple(BY_ROLE.get(f, f) for f in self.feet))


@dataclass(frozen=True)
class LookAt:
    """Turn the neck and head so that the face points at ``target``: a world point (3,), or one
    per frame of the window (stop - start, 3), over ``[start, stop)``, as far as the neck's limits
    let it (``mocap.edit.look``); max_angle_deg: at most about this far from where the capture
    looks (None: as far as the neck turns). chest: the share, 0 to 1, of the turn that the
    trunk takes, turning about its up axis as a person turning to look far aside does (and
    reaching further round), at most ``mocap.edit.look.TRUNK_YAW_DEG``; 0: the neck alone.
    Easing as for ``Reach``."""

    target: tuple
    start: int
    stop: int
    ease_in: float | None = None
    ease_out: float | None = None
    max_angle_deg: float | None = None
    ease_in_frames: int | None = None
    ease_out_frames: int | None = None
    chest: float = 0.0


def finite(x):
    """Whether the real number ``x`` is finite as a float (not NaN, inf, or an int beyond a float's range)."""
    return abs(x) <= sys.float_info.max


def window(task, n_frames):
    """``(start, stop)`` of a task's window in a clip of ``n_frames``; ``ValueError`` if it does not fit."""
    stop = n_frames if task.stop is None else task.stop
    if not 0 <= task.start < stop <= n_frames:
        raise ValueError(f"{type(task).__name__}: frames [{task.start}, {stop}) must lie within [0, {n_frames}) and not be empty")
    return task.start, stop


def _frames_of(seconds, frames, default_s, frame_time, what):
    if seconds is not None and frames is not None:
        raise ValueError(f"{what}: give it in seconds or in frames, not both")
    if frames is not None:
        if not (finite(frames) and frames >= 0 and int(frames) == frames):
            raise ValueError(f"{what}_frames: expected a whole number >= 0, found {frames!r}")
        return int(frames)
    seconds = default_s if seconds is None else seconds
    if not (finite(seconds) and seconds >= 0 and finite(seconds / frame_time)):
        raise ValueError(f"{what}: expected seconds >= 0 (finite in frames), found {seconds!r}")
    return int(round(seconds / frame_time))


def ease_frames(task, frame_time):
    """``(ease_in, ease_out)`` frames of a ``Reach`` or ``LookAt``: as given, or ``EASE_S``
    seconds capped at a third of the window."""
    third = (task.stop - task.start) // 3
    out = []
    for side in ("ease_in", "ease_out"):
        given = getattr(task, side), getattr(task, f"{side}_frames")
        n = _frames_of(*given, EASE_S, frame_time, f"{type(task).__name__} {side}")
        out.append(min(n, third) if given == (None, None) else n)
    return tuple(out)


def blend_frames(task, frame_time):
    """Frames over which a ``PlantFeet`` hold blends in and out."""
    return _frames_of(task.blend, task.blend_frames, BLEND_S, frame_time, "PlantFeet blend")


def linear(x):
    """The plain ramp: ``x`` clipped to 0 to 1."""
    return np.clip(x, 0.0, 1.0)


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def smootherstep(x):
    """Ken Perlin's quintic ease: starts and stops with no speed and no acceleration."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


CURVES = {linear: 0, smoothstep: 1, smootherstep: 2}  # the curves ``window_weights`` eases along, by their kernel codes


def window_weights(n_frames, start, stop, ease_in, ease_out, curve=smootherstep):
    """(F,) blend weights: 0 outside ``[start, stop)``, rising over the first ``ease_in`` frames
    of the window, 1 while held, falling over its last ``ease_out`` frames along ``curve``
    (``smootherstep``: what a weight moves starts and stops without a jolt; ``smoothstep``: its
    steepest slope is lower, 1.5 against 1.875 per ease; ``linear``), in one kernel call
    (``mocap.kernels.smoothing.window_weights``: numpy's numbers)."""
    from mocap.kernels.smoothing import window_weights as weights

    out = np.empty(n_frames)
    weights(out, float(start), float(stop), float(ease_in + 1), float(ease_out + 1), CURVES[curve])
    return out


def smooth_up(x, frame_time, seconds=0.05):
    """(N,) ``x`` >= 0 smoothed over about ``seconds`` without going below it anywhere (a running
    maximum, then a Gaussian truncated at 2 sigma: scipy's ``maximum_filter1d`` and
    ``gaussian_filter1d``, ``mode="reflect"``, to the bit, in one kernel call,
    ``mocap.kernels.smoothing.smooth_up``)."""
    from mocap.kernels.smoothing import smooth_up as smoothed

    x = np.ascontiguousarray(x, np.float64)
    out = np.empty_like(x)
    if x.size:
        sigma = max(1.0, seconds / frame_time)
        smoothed(out, x, int(4 * sigma) + 1, gaussian_weights(sigma))
    return out


@lru_cache(maxsize=16)
def gaussian_weights(sigma):
    """(2r + 1,) the normalised Gaussian weights ``scipy.ndimage.gaussian_filter1d`` correlates
    with for ``sigma`` (frames; ``truncate`` 2), as it computes them (read-only)."""
    radius = int(2.0 * float(sigma) + 0.5)
    x = np.arange(-radius, radius + 1)
    phi = np.exp(-0.5 / (sigma * sigma) * x ** 2)
    out = (phi / phi.sum())[::-1].copy()
    out.flags.writeable = False
    return out
