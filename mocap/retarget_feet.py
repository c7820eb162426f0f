"""Planted feet for a retarget: goals for the ankles that remove the skate new proportions bring,
and that a round trip gives back.

Per foot and frame, from the target's hip and the source's hip, ankle and toe:

    H = hip + k (ankle_s - hip_s)    k: this leg's length, target over source
    g = place(ankle_s)               the source's ankle mapped as the pelvis's path
    e = H - g                        what the two skeletons' hips add as the pelvis turns

``H`` alone keeps the source's leg (a straight knee stays straight) but slides the foot by ``e``
as the pelvis turns; ``g`` alone keeps the source's slide but may lie out of the leg's reach.
The goal is ``g + F(e)``, ``F`` holding ``e`` at its mean over each of the source's contacts (the
source's own slide kept, the hips' share of it taken out) and passing linearly from one contact's
mean to the next's between them (before the first and after the last, that one's), then moved
along the up axis onto the sphere about the hip of radius ``|H - hip|`` (the source's extension).
Between contacts the foot so keeps the source's path too, not ``H``'s: were ``F(e)`` eased back
to ``e`` there, a frame one way of a round trip finds in contact and the other not would be off
by ``e``'s change from its contact's mean (the hips' difference turning with the pelvis, 0.04 leg
within one of CMU-max's contacts on PyMO's skeleton); held throughout, it is off only as much as
the means over the two ways' contacts differ. Where the source's toe holds its foot (down, and slower than the
heel), the same is done from the toe (``H`` plus the target's own foot), so that the foot rolls
about its toe.

``F`` is linear and, on the way back, ``e`` is exactly ``-e / k`` (the same hips seen from the
other side), so a round trip brings the feet home where the contacts found agree, and near it
where they differ by a few frames.

Each knee keeps the side of the hip-to-ankle line it bends to before planting (``knee_poles``):
a capture's knee bends off the hinge axis the edit's leg solver bends it about, and a nearly
straight one bent a few degrees more about that axis swivels by 100 degrees and more about the
line, a turn nothing takes back on the way home.
"""

import numpy as np
from scipy.ndimage import gaussian_filter1d

from mocap.arrays import norms, unit
from mocap.edit.contacts import point_contacts, spans
from mocap.edit.feet import leg_length, toe_joint
from mocap.edit.tasks import BLEND_S

STRAIGHT = 1e-3  # of the leg: a knee this near the line from its hip to its ankle is straight


def heel_and_toe(body, foot):
    """A foot's ankle and toe joints (the ankle twice where it has no toe)."""
    ankle, toe = body.effector(foot), toe_joint(body, foot)
    return ankle, toe if toe >= 0 else ankle


def _leg(body, rest, side):
    """A leg's length, hip to ankle, in a rest pose ``rest`` (J, 3)."""
    return float(np.linalg.norm(np.diff(rest[body.path(f"{side}_hip", f"{side}_ankle")], axis=0), axis=1).sum())


def _held(e, runs):
    """``e`` (F, 3) at its mean over each run ``runs`` (K, 2) of frames ``[a, b)``, from one
    run's mean to the next's linearly between them, the first's before it and the last's after
    it (``e`` itself where there is no run)."""
    if not len(runs):
        return e
    frames = np.arange(len(e))
    knots = (runs - [0, 1]).ravel()
    means = np.repeat([e[a:b].mean(0) for a, b in runs], 2, axis=0)
    return np.stack([np.interp(frames, knots, means[:, i]) for i in range(3)], axis=1)


def _toe_share(src, joints, up, frame_time, leg, blend):
    """(F,) how much the source's toe holds its foot: down, and the heel up or slower."""
    heel, toe = (src[:, j] for j in joints)
    down = [point_contacts(p, up, frame_time, leg) for p in (heel, toe)]
    speed = [gaussian_filter1d(np.linalg.norm(up.horizontal(np.gradient(p, axis=0)), axis=1), blend / 2) for p in (heel, toe)]
    on_toe = down[1] & (~down[0] | (speed[1] < speed[0]))
    return gaussian_filter1d(on_toe.astype(np.float64), blend / 2, mode="nearest")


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
    src_leg = leg_length(src_body, src)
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
        goal = place(src[:, ankle_s]) + _held(reach - place(src[:, ankle_s]), runs)
        if toe_s != ankle_s:
            own = now[:, toe] - now[:, ankle]  # the target's foot, ankle to toe, as the source's turns it
            by_toe = place(src[:, toe_s]) + _held(reach + own - place(src[:, toe_s]), runs) - own
            share = _toe_share(src, (ankle_s, toe_s), up, frame_time, src_leg, blend)[:, None]
            goal = (1.0 - share) * goal + share * by_toe
        d = goal - hip
        rise = d @ up.vector
        across = d - rise[:, None] * up.vector
        height = np.sqrt(np.maximum(np.sum((reach - hip) ** 2, axis=1) - np.sum(across**2, axis=1), 0.0))
        out[foot] = hip + across + np.copysign(height, rise)[:, None] * up.vector
    return out
