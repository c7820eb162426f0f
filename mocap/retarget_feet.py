"""Planted feet for a retarget: goals for the ankles that remove the skate new proportions bring,
and that a round trip gives back.

Per foot and frame, from the target's hip and the source's hip, ankle and toe:

    H = hip + k (ankle_s - hip_s)    k: this leg's length, target over source
    g = place(ankle_s)               the source's ankle mapped as the pelvis's path
    e = H - g                        what the two skeletons' hips add as the pelvis turns

``H`` alone keeps the source's leg (a straight knee stays straight) but slides the foot by ``e``
as the pelvis turns; ``g`` alone keeps the source's slide but may lie out of the leg's reach.
The goal is ``g + F(e)``, ``F`` holding ``e`` at its mean over each of the source's contacts (the
source's own slide kept, the hips' share of it taken out) and passing from one contact's mean to
the next's between them along smootherstep, still as the foot pushes off past its contact
(before the first and after the last, that one's), then moved
along the up axis onto the sphere about the hip of radius ``|H - hip|`` (the source's extension).
Between contacts the foot so keeps the source's path too, not ``H``'s: were ``F(e)`` eased back
to ``e`` there, a frame one way of a round trip finds in contact and the other not would be off
by ``e``'s change from its contact's mean (the hips' difference turning with the pelvis, 0.04 leg
within one of CMU-max's contacts on PyMO's skeleton); held throughout, it is off only as much as
the means over the two ways' contacts differ.

In and near its contacts a foot is held by the point the source keeps still (``_pivot_weights``):
the heel (its ankle) as it strikes, the toe joint flat, the toe's tip as it pushes off (where both
feet have a tip of some length; Bandai's have none), each the same way from that point (``H``
plus the target's own foot, ankle to that point, as the source's turns it) and the goals blended
by a soft least of the source's points' speeds. Passing from one point's hold to another's would
move the foot by the two goals' difference (the target's foot is not the source's shape): that
move is taken out (``_rolled``), so the held point moves as the source's does.

``F`` is linear and, on the way back, ``e`` is exactly ``-e / k`` (the same hips seen from the
other side), so a round trip brings the feet home where the contacts found agree, and near it
where they differ by a few frames.

Each knee keeps the side of the hip-to-ankle line it bends to before planting (``knee_poles``):
a capture's knee bends off the hinge axis the edit's leg solver bends it about, and a nearly
straight one bent a few degrees more about that axis swivels by 100 degrees and more about the
line, a turn nothing takes back on the way home.
"""

import numpy as np
from scipy.ndimage import binary_dilation, gaussian_filter1d

from mocap.arrays import norms, unit
from mocap.edit.contacts import points_down, spans
from mocap.edit.feet import leg_length, toe_joint
from mocap.edit.tasks import BLEND_S, smootherstep

STRAIGHT = 1e-3  # of the leg: a knee this near the line from its hip to its ankle is straight
SOFT = 0.05  # legs per second: a foot point this much faster than the stillest holds the foot 1/e as much


def heel_and_toe(body, foot):
    """A foot's ankle and toe joints (the ankle twice where it has no toe)."""
    ankle, toe = body.effector(foot), toe_joint(body, foot)
    return ankle, toe if toe >= 0 else ankle


def _leg(body, rest, side):
    """A leg's length, hip to ankle, in a rest pose ``rest`` (J, 3)."""
    return float(np.linalg.norm(np.diff(rest[body.path(f"{side}_hip", f"{side}_ankle")], axis=0), axis=1).sum())


def _held(e, runs):
    """``e`` (F, C) at its mean over each run ``runs`` (K, 2) of frames ``[a, b)``, from one
    run's mean to the next's along smootherstep between them, the first's before it and the
    last's after it (``e`` itself where there is no run)."""
    if not len(runs):
        return e
    knots = (runs - [0, 1]).ravel()
    sums = np.concatenate([np.zeros((1, e.shape[1])), np.cumsum(e, axis=0)])
    means = np.repeat((sums[runs[:, 1]] - sums[runs[:, 0]]) / (runs[:, 1] - runs[:, 0])[:, None], 2, axis=0)
    at = np.interp(np.arange(len(e)), knots, np.arange(knots.size))  # (F,) where each frame lies among the knots
    k = np.minimum(at.astype(np.int64), knots.size - 1)
    return means[k] + smootherstep(at - k)[:, None] * (means[np.minimum(k + 1, knots.size - 1)] - means[k])


def _toe_tip(body, foot, rest, leg):
    """The End Site at the tip of ``foot``'s toe, -1 where it has none or it lies within
    ``STRAIGHT`` of the leg ``leg`` of its toe joint in the rest pose ``rest`` (J, 3) (Bandai's)."""
    toe = toe_joint(body, foot)
    sk = body.skeleton
    tips = [int(c) for c in (sk.children(toe) if toe >= 0 else ()) if sk.end_site[c]]
    return next((c for c in tips if np.linalg.norm(rest[c] - rest[toe]) > STRAIGHT * leg), -1)


def _pivot_weights(points, down, up, blend, leg, frame_time):
    """(P, F) how much each of a source foot's ``points`` (P, F, 3) (its ankle first, then its toe
    joint and tip) holds the foot: a soft least of their speeds across the ground (smoothed over
    ``blend`` frames; ``SOFT``), the toe's points alone where the toe joint is down and the ankle
    up (a kneel on the toe, the foot still: its points' speeds tell nothing), in the foot's
    contacts ``down`` (F,) bool and, with a tip, ``blend`` frames past them (a foot pushing off
    about its tip is still seen standing after its ankle and toe joint are up), eased out over
    ``blend`` frames; the ankle elsewhere. ``leg``: the source's leg length; ``frame_time``: seconds."""
    speed = gaussian_filter1d(np.linalg.norm(up.horizontal(np.gradient(points, axis=1)), axis=2), blend / 2, axis=1)
    speed /= leg * frame_time
    w = np.exp(-(speed - speed.min(0)) / SOFT)
    w /= w.sum(0)
    heel, toe = points_down(np.ascontiguousarray(points[:2].transpose(1, 0, 2)), [0, 1], up, frame_time, leg)[0]
    on_toe = gaussian_filter1d((toe & ~heel).astype(np.float64), blend / 2, mode="nearest")
    w[1:] *= (1.0 + on_toe * w[0] / np.maximum(w[1:].sum(0), 1e-300))
    near = down if len(points) < 3 else binary_dilation(down, np.r_[np.zeros(blend, bool), np.ones(blend + 1, bool)])
    w[1:] *= gaussian_filter1d(near.astype(np.float64), blend / 2, mode="nearest")
    w[0] = 1.0 - w[1:].sum(0)
    return w


def _rolled(goal, holds, runs):
    """(F, 3) the ankle's goal ``goal`` (F, 3), holding the heel, blended towards other points'
    holds ``[(D (F, 3), w (F,))]`` (each the goal holding that point, less ``goal``, and its
    weight): ``goal + sum(w D)``, less what the weights' changes add, ``sum of D dw`` over the
    frames (passing from one point's hold to another's moves the foot by the two goals'
    difference: the target's foot is not the source's shape), that sum held as ``_held`` holds
    the hips' difference so that a round trip gives it back."""
    out, moved = goal.copy(), np.zeros_like(goal)
    for d, w in holds:
        out += w[:, None] * d
        moved[1:] += np.cumsum(np.diff(w)[:, None] * 0.5 * (d[1:] + d[:-1]), axis=0)
    return out - moved + _held(moved, runs)


def knee_poles(positions, body, feet):
    """``{foot: (F, 3)}`` poles keeping each foot's knee in ``positions`` (F, J, 3) on its side of
    the hip-to-ankle line: a leg's length out from the knee, square to that line; NaN where the
    knee lies within ``STRAIGHT`` of the leg of that line (a straight knee has no side)."""
    out = {}
    for foot in feet:
        hip, knee, ankle = (positions[:, body.joint(f"{foot.split('_')[0]}_{r}")] for r in ("hip", "knee", "ankle"))
        line = unit(ankle - hip)
        off = knee - hip
        off -= np.sum(off * line, axis=1)[:, None] * line
        leg = norms(knee - hip) + norms(ankle - knee)
        size = norms(off)
        out[foot] = np.where((size > STRAIGHT * leg)[:, None], knee + off * (leg / np.maximum(size, 1e-300))[:, None], np.nan)
    return out


def planted_goals(now, src, src_body, dst_body, rests, place, feet, contacts, start, up, frame_time):
    """``{foot: (F, 3)}`` the ankles' goals of the planted ``feet`` (see the module docstring).

    now: (F, J, 3) the retargeted pose before planting; src: (F, Js, 3) the source's; rests: the
    (target, source) rest poses (J, 3); place: maps source positions (F, 3) as the pelvis's path
    was mapped; contacts: ``{foot: (F,) bool}`` the source's; start: the first frame of motion
    (frames before it, a reference pose, keep the target's own pose)."""
    blend = max(1, round(BLEND_S / frame_time))
    src_leg, leg = leg_length(src_body, src), leg_length(dst_body, now)
    out = {}
    for foot in feet:
        side = foot.split("_")[0]
        k = _leg(dst_body, rests[0], side) / _leg(src_body, rests[1], side)
        hip, hip_s = now[:, dst_body.joint(f"{side}_hip")], src[:, src_body.joint(f"{side}_hip")]
        (ankle_s, toe_s), (ankle, toe) = heel_and_toe(src_body, foot), heel_and_toe(dst_body, foot)
        down = contacts[foot].copy()
        down[:start] = False
        runs = spans(down)
        reach = hip + k * (src[:, ankle_s] - hip_s)  # H
        tips = _toe_tip(src_body, foot, rests[1], src_leg), _toe_tip(dst_body, foot, rests[0], leg)
        pairs = [(toe_s, toe)] * (toe_s != ankle_s) + [tips] * (min(tips) >= 0)  # the (source, target) toe points
        # held from a point (``own``: the target's foot from the ankle to it, as the source's turns it), the goal is
        # place(point) + held(H + own - place(point)) - own: the heel's, plus held(d) - d, d = own + heel - place(point)
        heel = place(src[:, ankle_s])
        e = np.concatenate([reach - heel] + [now[:, j] - now[:, ankle] + heel - place(src[:, j_s]) for j_s, j in pairs], axis=1)
        held = _held(e, runs)
        goal = heel + held[:, :3]
        if pairs:
            weights = _pivot_weights(src[:, [ankle_s] + [j for j, _ in pairs]].transpose(1, 0, 2), down, up, blend, src_leg,
                                     frame_time)
            holds = held[:, 3:] - e[:, 3:]
            goal = _rolled(goal, [(holds[:, 3 * i:3 * i + 3], w) for i, w in enumerate(weights[1:])], runs)
        d = goal - hip
        rise = d @ up.vector
        across = d - rise[:, None] * up.vector
        height = np.sqrt(np.maximum(np.sum((reach - hip) ** 2, axis=1) - np.sum(across**2, axis=1), 0.0))
        out[foot] = hip + across + np.copysign(height, rise)[:, None] * up.vector
    return out
