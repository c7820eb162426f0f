"""A retarget's figures in the literature's units, for the source and the result alike.

- joint position error: matched joints' positions relative to the pelvis, each skeleton's
  divided by its own height (``height``: ``mocap info``'s, from the head's rise over the ankles),
  compared frame by frame (the height-normalised error of retargeting papers, e.g. Aberman et al.
  2020, Skeleton-Aware Networks): mean and max, a share of the height;
- contact error: the share of (foot, frame) pairs whose contact (``mocap.retarget._contacts``:
  ankle or toe down) differs between result and source (Kimodo's foot contact consistency, one
  minus it);
- foot skating as Kimodo defines it (``kimodo/metrics/foot_skate.py``, nv-tlabs/kimodo at
  7330e7e, ``FootSkateFromHeight`` and ``FootSkateRatio``): the toe joints' mean speed over the
  frames a toe is less than ``SKATE_HEIGHT_M`` over the floor (cm/s), and the share of the frames
  a toe is that low in this frame and the next where it moves faster than ``SKATE_SPEED_M_S``;
- penetration share: the share of frames in which a foot's lowest point (End Sites included)
  lies more than ``PENETRATION_M`` below the floor.

Lengths go to metres by the units the skeleton's height suggests (``mocap.up_axis.STATURES``),
else as if it were ``ASSUMED_HEIGHT_M`` tall (CMU's inches / 0.45 are no usual unit: Table 5.1's
smaller character, in the same units, is taken as tall as its source); each clip's floor is given
(its own units).
"""

import numpy as np

from mocap.up_axis import HEAD_RISE, STATURES

SKATE_HEIGHT_M = 0.05  # Kimodo's toe height for a toe on the floor
SKATE_SPEED_M_S = 0.2  # Kimodo's toe speed for a toe on the floor skating
PENETRATION_M = 0.01
ASSUMED_HEIGHT_M = 1.7  # a body whose height suggests none of the usual units
STATURE_M = (1.2, 2.2)  # the heights in metres a person's suggests units by


def height(positions, body, up):
    """A body's height (its units) from its poses (F, J, 3): the head joint's median rise over
    the ankles along ``up`` over ``mocap.up_axis.HEAD_RISE`` (as ``mocap info`` gives it)."""
    ankles = np.mean([up.height(positions[:, body.joint(f"{s}_ankle")]) for s in ("left", "right")], axis=0)
    return float(np.median(up.height(positions[:, body.joint("head")]) - ankles)) / HEAD_RISE


def metres_per_unit(tall):
    """``(metres per unit, units)`` of a body ``tall`` units high: of the usual units, the one
    in which it is a person's height, else ``ASSUMED_HEIGHT_M`` over its height (units None)."""
    for name, per_metre in STATURES:
        if STATURE_M[0] * per_metre <= tall <= STATURE_M[1] * per_metre:
            return 1.0 / per_metre, name
    return ASSUMED_HEIGHT_M / tall, None


def clip_figures(positions, body, toes, soles, floor, up, frame_time):
    """``{foot_skate_cm_s, foot_skate_ratio, penetration_share, metres_per_unit, units}`` of one
    clip: ``positions`` (F, J, 3) of the humanoid ``body``, ``toes`` the two toe joints (the
    ankles where there is no toe), ``soles`` ``{foot: (F,)}`` the feet's lowest points' heights,
    ``floor`` its height (its units)."""
    metres, units = metres_per_unit(height(positions, body, up))
    toe = positions[:, toes]  # (F, 2, 3)
    low = (up.height(toe) - floor) * metres < SKATE_HEIGHT_M
    speed = np.linalg.norm(np.diff(toe, axis=0), axis=-1) * metres / frame_time  # (F - 1, 2) m/s
    on = low[:-1]
    both = low[:-1] & low[1:]
    below = np.any([(h - floor) * metres < -PENETRATION_M for h in soles.values()], axis=0)
    return {"foot_skate_cm_s": 100.0 * float(speed[on].sum() / max(on.sum(), 1)),
            "foot_skate_ratio": float((speed[both] > SKATE_SPEED_M_S).sum() / max(both.sum(), 1)),
            "penetration_share": float(below.mean()) if below.size else 0.0, "metres_per_unit": metres, "units": units}


def joint_position_error(src, out, pairs, src_body, out_body, up):
    """``{mean, max}``: the matched joints ``pairs`` ((K,) source joints, (K,) result joints)
    relative to each pelvis, over each body's height, apart (a share of the height), of the
    source's and the result's positions (F, J, 3) (humanoids ``src_body``, ``out_body``)."""
    from mocap.kernels.measures import position_gaps

    mean, largest = position_gaps(src, out, np.asarray(pairs[0], np.int64), np.asarray(pairs[1], np.int64), src_body.joint("pelvis"),
                                  out_body.joint("pelvis"), height(src, src_body, up), height(out, out_body, up))
    return {"mean": float(mean), "max": float(largest)}


def contact_error(src_contacts, out_contacts):
    """The share of (foot, frame) pairs whose contact (``{foot: (F,) bool}``) differs."""
    return float(np.mean([src_contacts[f] != out_contacts[f] for f in src_contacts]))
