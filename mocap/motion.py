"""``Motion``: a skeleton with its frame rows, and forward kinematics over them."""

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from mocap.kernels.fk import forward_kinematics, local_rotations
from mocap.skeleton import Skeleton


class WorldPose(NamedTuple):
    """FK result. positions: (N, K, 3). rotations: (N, K, 4) ``(w, x, y, z)``, joint to world
    (either ``None`` where ``Motion.fk(only=...)`` asked for the other alone).
    joints: (K,) skeleton indices of the K joints. frames: (N,) frame indices. names: the K
    joints' names (End Sites ``<parent>{end}``), so ``pose.positions[:, pose.names.index("LeftHand")]``."""

    positions: np.ndarray
    rotations: np.ndarray
    joints: np.ndarray
    frames: np.ndarray
    names: tuple


@dataclass(frozen=True, eq=False)
class Motion:
    """A clip: ``channels (F, C) float64`` in file order, as read (angles in degrees).

    ``frame_time`` is in seconds; ``frame_time_text`` keeps the header's spelling for the writer.
    ``motion[a:b]`` is the half-open frame range ``[a, b)``: a view sharing the skeleton.
    """

    skeleton: Skeleton
    channels: np.ndarray
    frame_time: float
    frame_time_text: str | None = None
    source: str | None = None
    warnings: tuple = field(default=())

    def __post_init__(self):
        c = self.channels
        if c.ndim != 2 or c.shape[1] != self.skeleton.n_channels or c.dtype != np.float64:
            raise ValueError(
                f"channels must be float64 of shape (frames, {self.skeleton.n_channels}), found {c.dtype} {c.shape}"
            )

    @property
    def n_frames(self):
        return self.channels.shape[0]

    @property
    def duration(self):
        """Seconds covered by the frames: ``n_frames * frame_time``."""
        return self.n_frames * self.frame_time

    def __len__(self):
        return self.n_frames

    def __getitem__(self, frames):
        if not isinstance(frames, slice):
            raise TypeError("index a Motion with a slice of frames, e.g. motion[100:200]")
        return replace(self, channels=self.channels[frames])

    def with_channels(self, channels):
        """The same clip with new frame rows (F', C), e.g. after an edit."""
        return replace(self, channels=np.asarray(channels, np.float64))

    @property
    def local_translations(self):
        """(F, J, 3) translation of each joint in its parent's frame: OFFSETs with position
        channels substituted where the joint has them."""
        sk = self.skeleton
        out = np.broadcast_to(sk.offsets, (self.n_frames,) + sk.offsets.shape).copy()
        j, axis = np.nonzero(sk.pos_cols >= 0)
        out[:, j, axis] = self.channels[:, sk.pos_cols[j, axis]]
        return out

    @property
    def root_translations(self):
        """(F, 3) position of the first ROOT (its position channels, else its OFFSET)."""
        return self.local_translations[:, 0]

    @property
    def euler_angles(self):
        """(F, J, 3) rotation channel values in radians, in each joint's listed order (0-padded)."""
        sk = self.skeleton
        angles = np.where(sk.rot_cols >= 0, self.channels[:, np.maximum(sk.rot_cols, 0)], 0.0)
        return np.deg2rad(angles)

    @property
    def local_rotations(self):
        """(F, J, 4) quaternions ``(w, x, y, z)`` of each joint relative to its parent."""
        out = np.empty((self.n_frames, self.skeleton.n_joints, 4))
        local_rotations(out, np.ascontiguousarray(self.channels), self.skeleton.layout, np.arange(self.skeleton.n_joints))
        return out

    def fk(self, frames=None, joints=None, out=None, only=None):
        """World positions and rotations (batch forward kinematics).

        frames: a slice or an int array of frame indices (default: all). joints: indices or names
        of the joints wanted (default: all); the result covers them *and their ancestors*, which
        is all partial FK needs to compute, listed in ``WorldPose.joints``.
        out: ``(positions (N, K, 3), rotations (N, K, 4))`` C-contiguous float64 buffers to fill
        instead of allocating (for repeated calls: fresh memory costs the OS zeroing it).
        only: ``"positions"`` or ``"rotations"``: that one written (into ``out`` if given: the one
        array), the other left ``None`` in the result: less memory written, none allocated for it.
        """
        if only not in (None, "positions", "rotations"):
            raise ValueError(f'only must be "positions", "rotations" or None, not {only!r}')
        sk = self.skeleton
        if frames is None:
            frames = np.arange(self.n_frames)
        elif isinstance(frames, slice):
            frames = np.arange(self.n_frames)[frames]
        else:
            frames = np.asarray(frames, np.int64)
            if frames.ndim != 1 or (frames.size and (frames.min() < -self.n_frames or frames.max() >= self.n_frames)):
                raise IndexError(f"frame indices must lie in [0, {self.n_frames})")
            frames = frames % max(self.n_frames, 1)
        if joints is None:
            subset = np.arange(sk.n_joints)
            sub_parents = sk.parents
        else:
            joints = [joints] if isinstance(joints, (str, int, np.integer)) else list(joints)
            wanted = [sk.index(j) for j in joints]
            subset = sk.with_ancestors(wanted)
            where = np.full(sk.n_joints, -1, np.int32)
            where[subset] = np.arange(len(subset))
            sub_parents = np.where(sk.parents[subset] >= 0, where[sk.parents[subset]], -1)
        shapes = {"positions": (len(frames), len(subset), 3), "rotations": (len(frames), len(subset), 4)}
        wanted = list(shapes) if only is None else [only]
        if out is None:
            arrays = {name: np.empty(shapes[name]) for name in wanted}
        else:
            given = tuple(out) if only is None else (out,)
            if len(given) != len(wanted):
                raise ValueError(f"out must be {' and '.join(wanted)} arrays, {len(wanted)} of them")
            arrays = dict(zip(wanted, given))
            for name, a in arrays.items():
                if a.shape != shapes[name] or a.dtype != np.float64 or not a.flags.c_contiguous or not a.flags.writeable:
                    raise ValueError(f"out arrays must be writeable C-contiguous float64 of shapes {[shapes[w] for w in wanted]}")
        unwanted = {name: np.empty((0,) + shape[1:]) for name, shape in shapes.items() if name not in arrays}
        channels, rows, layout = _read_by(sk, subset, self.channels, frames)
        forward_kinematics(
            *({**arrays, **unwanted}[name] for name in shapes), channels, rows, subset.astype(np.int32, copy=False),
            sub_parents.astype(np.int32, copy=False), layout,
        )
        return WorldPose(arrays.get("positions"), arrays.get("rotations"), subset, frames, tuple(sk.names[j] for j in subset))


def _read_by(skeleton, joints, channels, frames):
    """``(channels, frames, layout)`` as ``forward_kinematics`` takes them for the joints ``joints``
    (K,) at ``frames`` (N,) of ``channels`` (F, C): where those joints read under half the columns
    (a partial FK), only their columns (of those frames where they are few) and a ``Layout``
    pointing the joints into them, so the kernel turns only their angles into half-angle sines
    (the same bits), not every channel of the row; else the clip's own."""
    cols, layout = _columns_of(skeleton, joints)
    if cols is None:
        return np.ascontiguousarray(channels), frames.astype(np.int64, copy=False), layout
    if 4 * frames.size < len(channels):  # (a few frames: those rows first; ``take``: 10x an index's speed on columns)
        return np.take(channels[frames], cols, axis=1), np.arange(frames.size, dtype=np.int64), layout
    return np.take(channels, cols, axis=1), frames.astype(np.int64, copy=False), layout


def _columns_of(skeleton, joints):
    """``(columns (M,), layout)`` the channel columns the joints ``joints`` (K,) read and a
    ``Layout`` pointing them into those columns, or ``(None, skeleton.layout)`` where they read half
    the columns or more; kept with the skeleton (read-only) per set of joints."""
    kept = skeleton.__dict__.setdefault("_columns_of", {})
    key = joints.tobytes()
    if key not in kept:
        cols = np.concatenate([skeleton.pos_cols[joints].ravel(), skeleton.rot_cols[joints].ravel()])
        cols = np.unique(cols[cols >= 0])
        layout = skeleton.layout
        if 2 * cols.size >= skeleton.n_channels:
            kept[key] = None, layout
        else:
            where = np.full(skeleton.n_channels + 1, -1, np.int32)  # (the last: where a -1 column goes)
            where[cols] = np.arange(cols.size)
            reads = np.zeros(skeleton.n_joints, bool)
            reads[joints] = True
            pos, rot = (np.where(reads[:, None], where[c], -1).astype(np.int32) for c in (layout.pos_cols, layout.rot_cols))
            kept[key] = cols, layout._replace(pos_cols=pos, rot_cols=rot)
    return kept[key]
