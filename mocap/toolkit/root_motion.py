"""Root motion: the path a clip travels on the floor, carried by a root bone or taken away.

The path is the point on the floor under the hips (the mapping's pelvis) and the heading, a
turn about the up axis: the body's left-right line (hips' plus shoulders', as HumanML3D takes
the facing; Guo et al. 2022) across the ground, from where it lies in frame 0. The floor is the
2nd percentile over frames of the feet's lowest joint (ankles and below, End Sites included).
"""

from typing import NamedTuple

import numpy as np

FLOOR_PERCENTILE = 2.0
ROOT_NAME = "Root"


class RootPath(NamedTuple):
    """A clip's path: positions (F, 3) on the floor under the hips; headings (F, 4) ``(w, x, y,
    z)`` turns about the up axis from the facing in frame 0, continuous (no sign flips);
    frame_time in seconds; up the clip's ``Up``."""

    positions: np.ndarray
    headings: np.ndarray
    frame_time: float
    up: object


def root_path(motion, mapping=None, up=None):
    """The ``RootPath`` of ``motion`` (see the module). mapping: its humanoid mapping (a
    ``Mapping``, a file or a shipped name; default detected); up: its ``Up`` (default detected)."""
    from mocap.arrays import percentile
    from mocap.humanoid import humanoid
    from mocap.up_axis import detect_up

    body = humanoid(motion.skeleton, mapping)
    pose = motion.fk(only="positions").positions
    up = detect_up(body, pose) if up is None else up
    u = up.vector
    feet = np.flatnonzero(body.skeleton.subtrees[[body.joint("left_ankle"), body.joint("right_ankle")]].any(0))
    floor = float(percentile(up.height(pose[:, feet]).min(axis=1), FLOOR_PERCENTILE))
    positions = pose[:, body.joint("pelvis")].copy()
    positions[:, up.axis] = up.sign * floor
    across = sum(pose[:, body.joint(f"left_{r}")] - pose[:, body.joint(f"right_{r}")] for r in ("hip", "shoulder"))
    ground = across - (across @ u)[:, None] * u
    angle = np.unwrap(np.arctan2(np.cross(ground[0], ground) @ u, ground @ ground[0])) if len(ground) else np.zeros(0)
    headings = np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * u], axis=1)
    return RootPath(positions, headings, motion.frame_time, up)


def in_place(motion, path):
    """``motion`` on the spot: its first ROOT moved by the inverse of ``path`` (a ``RootPath``),
    so the hips stay over the origin, the floor at height 0, facing as in frame 0 (every joint
    ``q^-1 (x - p)`` of the path's position ``p`` and heading ``q``)."""
    from mocap.ik import write_rotations
    from mocap.rotations import quat_conj, quat_mul, quat_rotate

    sk = motion.skeleton
    if (sk.parents < 0).sum() != 1 or (sk.pos_cols[0] < 0).any() or (sk.rot_cols[0] < 0).any():
        raise ValueError(f"root motion needs a single ROOT with three position and three rotation channels "
                         f"({sk.names[0]!r} has {' '.join(sk.channel_names(0)) or 'none'})")
    back = quat_conj(path.headings)
    channels = motion.channels.copy()
    channels[:, sk.pos_cols[0]] = quat_rotate(back, motion.root_translations - path.positions)
    turned = quat_mul(back, motion.local_rotations[:, 0])
    return write_rotations(motion.with_channels(channels), np.arange(motion.n_frames), np.array([0]), turned[:, None])


def add_root_bone(motion, path, name=ROOT_NAME):
    """``motion`` under a new ROOT ``name`` (a digit added while the skeleton has one of that
    name) that carries ``path`` (a ``RootPath``): its position channels the path's positions, its
    rotations (in the old root's order) the headings; the old root below it is ``in_place``'s,
    so every original joint stays where it was."""
    from dataclasses import replace

    from mocap.ik import write_rotations
    from mocap.skeleton import Skeleton

    inner = in_place(motion, path)
    sk = inner.skeleton
    taken, k = set(sk.names), 1
    while name in taken:
        name, k = f"{name.rstrip('0123456789')}{k}", k + 1

    def shifted(cols):
        return np.where(cols >= 0, cols + 6, -1).astype(np.int32)

    skeleton = Skeleton(
        (name, *sk.names), np.concatenate([[-1], sk.parents + 1]).astype(np.int32),
        np.vstack([np.zeros(3), sk.offsets]), np.concatenate([[False], sk.end_site]),
        np.concatenate([[0], sk.channel_start + 6]).astype(np.int32), np.concatenate([[6], sk.channel_count]).astype(np.int32),
        np.vstack([[0, 1, 2], shifted(sk.pos_cols)]), np.vstack([[3, 4, 5], shifted(sk.rot_cols)]),
        np.vstack([sk.rot_axes[:1], sk.rot_axes]).astype(np.int32))
    channels = np.hstack([path.positions, np.zeros((motion.n_frames, 3)), inner.channels])
    rooted = replace(inner, skeleton=skeleton, channels=channels)
    return write_rotations(rooted, np.arange(motion.n_frames), np.array([0]), path.headings[:, None])
