"""A clip measured as motion-generation papers measure it: each figure by its published
definition (the code the papers ran), in metres and seconds.

The definitions were written for joint positions in metres with the ground at height 0 and Y up
(HumanML3D's 22 SMPL joints at 20 fps; Kimodo's skeletons at their own rate). Here the clip's
world positions are scaled to metres (``metres_per_unit``: given, or detected from the body's
size as ``mocap info`` does), heights are taken along its up axis (detected: the head above the
feet) above the file's own ground, height 0 (HumanML3D puts each clip on its floor by its lowest
joint; a capture standing on the file's ground is the same to a few centimetres, and the report
gives ``lowest_joint_m``), horizontal motion across it. The joints are the body's: the pelvis
and every joint under it (End Sites left out, as the definitions' joint sets have none, and a root
bone above the pelvis, as Bandai's on the floor, too); a foot's toe is its mapped ``toe`` joint (the
toe base, HumanML3D's and Kimodo's "foot"/"ToeBase"), its ankle where it has none. A reference
pose in frame 0 (``mocap.edit.pose.reference_pose``) is not motion and is left out.

- ``humanml3d_skating_ratio``: GMD's ``calculate_skating_ratio`` (korrawe/guided-motion-diffusion,
  ``data_loaders/humanml/utils/metrics.py``; also in OmniControl, DNO, CLoSD), run as on HumanML3D,
  at 20 fps (the positions resampled linearly to 20 fps; 120 fps takes every 6th frame): of the
  frame pairs, the share where a toe is under 5 cm in both frames and its horizontal speed is
  over 0.5 m/s, both its own and its 5-frame mean (``uniform_filter1d``, zero-padded ends).
- ``kimodo_skating_ratio``: Kimodo's ``FootSkateRatio`` (nv-tlabs/kimodo,
  ``kimodo/metrics/foot_skate.py``), at the clip's own rate: of the toe frame pairs under 5 cm in
  both frames (both feet counted), the share whose 3-D toe speed is over 0.2 m/s.
- ``physdiff_penetrate_mm``, ``physdiff_float_mm``, ``physdiff_skate_mm``: PhysDiff's (Yuan et al.,
  ICCV 2023) Penetrate, Float and Skate as CLoSD implements them "based on PhysDiff's
  implementation" (GuyTevet/CLoSD, ``closd/diffusion_planner/data_loaders/humanml/utils/metrics.py``:
  ``calculate_penetration``, ``calculate_floating``, ``calculate_foot_sliding``), at 20 fps as on
  HumanML3D: per frame the lowest joint; its depth more than 5 mm under the ground, its height
  more than 5 mm over it, and, where it is within 5 mm of the ground in a frame and the next, its
  horizontal step to the next frame; each the mean over frames (pairs) in mm.
- ``jitter``: DNO's ``compute_jitter`` (korrawe/Diffusion-Noise-Optimization,
  ``data_loaders/humanml/utils/metrics.py``), at the clip's own rate: the mean over frames and
  joints of the third difference's length times fps cubed, m/s^3.

Against a source (the same skeleton, frames and rate): ``joint_position_error``, the mean over
frames of the largest joint's (End Sites too) distance from the source's, a share of the source's
height (``mocap info``'s); ``contact_error``, 1 less Kimodo's ``FootContactConsistency``
(``kimodo/metrics/foot_skate.py``) with the source's contacts as the truth: contacts of each
ankle and toe by Kimodo's ``foot_detect_from_pos_and_vel`` (``kimodo/motion_rep/feet.py``: speed
under 0.15 m/s, forward differences, and height under 0.10 m), the share of frames (the last
left out) and points where the two clips' disagree.
"""

import numpy as np

HUMANML3D_FPS = 20.0  # HumanML3D's frame rate, at which GMD's skating ratio and PhysDiff's figures are taken
GMD_HEIGHT, GMD_SPEED, GMD_WINDOW = 0.05, 0.5, 5  # m, m/s, frames (calculate_skating_ratio)
KIMODO_HEIGHT, KIMODO_SPEED = 0.05, 0.2  # m, m/s (FootSkateRatio)
KIMODO_CONTACT_HEIGHT, KIMODO_CONTACT_SPEED = 0.10, 0.15  # m, m/s (FootContactConsistency's heuristic contacts)
PHYSDIFF_TOLERANCE = 0.005  # m (calculate_penetration, calculate_floating, calculate_foot_sliding)
ASSUMED_HEIGHT = 1.7  # m: the body's height where its units are none of mocap info's


def measure(motion, *, against=None, metres_per_unit=None, mapping=None, up=None):
    """The figures of ``motion`` (a humanoid clip) described in the module's docstring, as a
    JSON-ready dict, with what they were measured in: ``metres_per_unit`` and where it came from
    (``units``: given, a unit ``mocap info`` names, or the body assumed ``ASSUMED_HEIGHT`` tall),
    ``up``, ``fps``, ``frames`` ``[start, stop)`` measured and ``lowest_joint_m`` (the lowest any
    joint goes, over the file's ground). against: the source ``Motion`` to compare with (the same
    joint names, frames and frame time). mapping, up: as ``mocap.edit.edit`` takes them."""
    from mocap.edit.pose import reference_pose
    from mocap.humanoid import humanoid
    from mocap.up_axis import Up, detect_up

    body = humanoid(motion.skeleton, mapping)
    n, ft = motion.n_frames, motion.frame_time
    first = 1 if reference_pose(motion) else 0
    if n - first < 4:
        raise ValueError(f"measure needs at least 4 frames of motion, found {n - first}")
    every = motion.fk(only="positions").positions
    up = detect_up(body, every) if up is None else up if isinstance(up, Up) else Up.parse(up)
    scale, units = _metres_per_unit(body, every[first:], metres_per_unit)
    sk = motion.skeleton
    joints = np.flatnonzero(sk.subtrees[body.joint("pelvis")] & ~sk.end_site)
    p = every[first:] * scale
    toes = p[:, [_toe(body, side) for side in ("left", "right")]]
    slow = at_rate(p[:, joints], ft, HUMANML3D_FPS)
    report = {
        "humanml3d_skating_ratio": humanml3d_skating_ratio(at_rate(toes, ft, HUMANML3D_FPS), up),
        "kimodo_skating_ratio": kimodo_skating_ratio(toes, up, ft),
        **physdiff(slow, up),
        "jitter": jitter(p[:, joints], ft),
        "metres_per_unit": scale, "units": units, "up": str(up), "fps": 1.0 / ft, "window": [first, n],
        "lowest_joint_m": float(up.height(p[:, joints]).min()),
    }
    if against is not None:
        report.update(_against(motion, against, body, every, scale, up, first))
    return report


def at_rate(points, frame_time, fps):
    """``points`` (F, ...) sampled every ``frame_time`` s resampled to ``fps``: linearly between
    the two frames about each time ``k / fps`` inside the clip's span (a time within 1e-6 of a
    frame's takes that frame, so 120 -> 20 fps takes every 6th frame as it is)."""
    n = len(points)
    times = np.arange(int(np.floor((n - 1) * frame_time * fps + 1e-6)) + 1) / (fps * frame_time)  # in source frames
    times = np.where(np.abs(times - np.round(times)) < 1e-6, np.round(times), times)
    a = np.minimum(np.floor(times).astype(np.int64), n - 1)
    b = np.minimum(a + 1, n - 1)
    w = (times - a).reshape((-1,) + (1,) * (points.ndim - 1))
    return points[a] * (1.0 - w) + points[b] * w


def humanml3d_skating_ratio(toes, up):
    """GMD's foot skating ratio of toe paths ``toes`` (F, 2, 3) in metres at 20 fps (see the
    module's docstring): the share of frame pairs where a toe under ``GMD_HEIGHT`` in both moves
    faster than ``GMD_SPEED`` across the ground, by its own speed and its ``GMD_WINDOW``-frame mean."""
    from scipy.ndimage import uniform_filter1d

    if len(toes) < 2:
        return 0.0
    speed = np.linalg.norm(up.horizontal(np.diff(toes, axis=0)), axis=-1) * HUMANML3D_FPS
    mean = uniform_filter1d(speed, size=GMD_WINDOW, axis=0, mode="constant", origin=0)
    h = up.height(toes)
    down = (h[:-1] < GMD_HEIGHT) & (h[1:] < GMD_HEIGHT)
    return float((down & (speed > GMD_SPEED) & (mean > GMD_SPEED)).any(axis=1).mean())


def kimodo_skating_ratio(toes, up, frame_time):
    """Kimodo's foot skate ratio of toe paths ``toes`` (F, 2, 3) in metres: of the toe frame pairs
    under ``KIMODO_HEIGHT`` in both, the share moving faster than ``KIMODO_SPEED`` (3-D)."""
    h = up.height(toes)
    down = (h[:-1] < KIMODO_HEIGHT) & (h[1:] < KIMODO_HEIGHT)
    speed = np.linalg.norm(np.diff(toes, axis=0), axis=-1) / frame_time
    return float((down & (speed > KIMODO_SPEED)).sum() / (down.sum() + 1e-6))


def physdiff(positions, up):
    """PhysDiff's Penetrate, Float and Skate (mm; CLoSD's implementation) of joint positions
    (F, J, 3) in metres at 20 fps: ``{"physdiff_penetrate_mm", "physdiff_float_mm",
    "physdiff_skate_mm"}`` (see the module's docstring)."""
    h = up.height(positions)
    low = h.min(axis=1)
    lowest = np.argmin(h[:-1], axis=1)
    rows = np.arange(len(lowest))
    down = (h[rows, lowest] <= PHYSDIFF_TOLERANCE) & (h[rows + 1, lowest] <= PHYSDIFF_TOLERANCE)
    step = np.linalg.norm(up.horizontal(positions[rows + 1, lowest] - positions[rows, lowest]), axis=-1)
    return {"physdiff_skate_mm": float(np.where(down, step, 0.0).mean() * 1000) if rows.size else 0.0,
            "physdiff_penetrate_mm": float(np.maximum(-(low + PHYSDIFF_TOLERANCE), 0.0).mean() * 1000),
            "physdiff_float_mm": float(np.maximum(low - PHYSDIFF_TOLERANCE, 0.0).mean() * 1000)}


def jitter(positions, frame_time):
    """DNO's jitter of joint positions (F, J, 3) in metres: the mean length of their third
    differences times the frame rate cubed, m/s^3 (0 under 4 frames)."""
    if len(positions) < 4:
        return 0.0
    third = positions[3:] - 3.0 * positions[2:-1] + 3.0 * positions[1:-2] - positions[:-3]
    return float(np.linalg.norm(third, axis=-1).mean() / frame_time**3)


def kimodo_contacts(points, up, frame_time):
    """(F, K) bool: Kimodo's heuristic contacts of foot points (F, K, 3) in metres: speed (forward
    differences, the last repeated) under ``KIMODO_CONTACT_SPEED`` and height under
    ``KIMODO_CONTACT_HEIGHT``."""
    speed = np.linalg.norm(np.diff(points, axis=0), axis=-1) / frame_time
    speed = np.concatenate([speed, speed[-1:]])
    return (speed < KIMODO_CONTACT_SPEED) & (up.height(points) < KIMODO_CONTACT_HEIGHT)


def _against(motion, source, body, positions, scale, up, first):
    """``{"joint_position_error", "contact_error"}`` of ``motion`` (its FK ``positions``) against ``source``."""
    from mocap.up_axis import head_rise, stature

    sk, other = motion.skeleton, source.skeleton
    if sk.names != other.names or source.n_frames != motion.n_frames or not np.isclose(source.frame_time, motion.frame_time):
        raise ValueError(f"the source must have the clip's joints, frames and rate: {other.n_joints} joints, {source.n_frames} "
                         f"frames at {1 / source.frame_time:g} fps against {sk.n_joints}, {motion.n_frames} at "
                         f"{1 / motion.frame_time:g}")
    theirs = source.fk(only="positions").positions
    height = stature(head_rise(body, theirs[first:]))["height"]
    error = np.linalg.norm(positions[first:] - theirs[first:], axis=-1).max(axis=1).mean() / height
    feet = [body.joint(f"{side}_ankle") for side in ("left", "right")] + [_toe(body, side) for side in ("left", "right")]
    mine, truth = (kimodo_contacts(p[first:, feet] * scale, up, motion.frame_time)[:-1] for p in (positions, theirs))
    return {"joint_position_error": float(error), "contact_error": float((mine != truth).mean())}


def _toe(body, side):
    """The joint of a foot's toe (its ankle where the skeleton has none)."""
    return body.joints.get(f"{side}_toe", body.joint(f"{side}_ankle"))


def _metres_per_unit(body, positions, given):
    """``(metres per unit, where it came from)``: ``given``, else from the body's height as
    ``mocap info`` detects it (``mocap.up_axis.stature``)."""
    from mocap.up_axis import STATURES, head_rise, stature

    if given is not None:
        if not (np.isfinite(given) and given > 0):
            raise ValueError(f"metres per unit must be a finite number above 0, found {given!r}")
        return float(given), "given"
    found = stature(head_rise(body, positions))
    if found["units"] is not None:
        return 1.0 / dict(STATURES)[found["units"]], found["units"]
    return ASSUMED_HEIGHT / found["height"], f"none known: the body taken as {ASSUMED_HEIGHT:g} m tall"
