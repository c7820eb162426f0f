"""The working pose of an edit: what every task reads and changes, written back once.

Per frame, each joint's local rotation (quaternion) and translation, and the world pose forward
kinematics gives them, kept up to date as tasks change joints (only the frames and the subtree
they touch are recomputed). ``to_motion`` writes Euler channels once, at the end, only for the
(frame, joint) cells whose rotation changed, each as the triple nearest the source's own at that
frame: unchanged cells stay bit-identical and edited curves stay comparable with the source's.
"""

import numpy as np

from mocap.arrays import median
from mocap.kernels import pose as kernels
from mocap.kernels.fk import forward_kinematics_local, working_pose
from mocap.kernels.pose import write_nearest_euler
from mocap.kernels.measures import largest_local_turns
from mocap.motion import WorldPose
from mocap.rotations import quat_conj, quat_rotate

JUMP_DEG = 30.0  # a joint turning more than this in one frame from frame 0 ...
JUMP_RATIO = 10.0  # ... and this many times the clip's median largest turn a frame: frame 0 is a reference pose
SAME = 1e-12  # quaternions this close (1 - |q . q'|) are the source's rotation: the cell is not rewritten


def reference_pose(motion, local=None):
    """Whether frame 0 is a reference pose rather than motion: integer-valued rotations (as the
    cgspeed conversions of CMU put a T-pose there), or a pose the clip leaves at once, as no
    motion does (a retargeted T-pose): some joint turns more than ``JUMP_DEG`` from frame 0 to 1,
    ``JUMP_RATIO`` times the clip's median of the largest turn a frame. local: the clip's local
    rotations (F, J, 4) where already converted (``Motion.local_rotations``)."""
    sk = motion.skeleton
    cols = sk.rot_cols[sk.rot_cols >= 0]
    if motion.n_frames <= 2 or not cols.size:
        return False
    if np.all(motion.channels[0, cols] == np.round(motion.channels[0, cols])):
        return True
    joints = np.flatnonzero((sk.rot_cols >= 0).any(1))

    def turns(rows):  # (rows - 1,) degrees: the largest turn a frame over the first ``rows`` frames
        turn = np.empty(rows - 1)
        if local is None:
            largest_local_turns(turn, np.ascontiguousarray(motion.channels[:rows]), sk.layout, joints)
        else:
            kernels.largest_turns(turn, local[:rows], joints)
        return np.degrees(turn)

    if not turns(2)[0] > JUMP_DEG:  # (the first step alone: the rest only where it jumps)
        return False
    turn = turns(motion.n_frames)
    return bool(turn[0] > JUMP_DEG and turn[0] > JUMP_RATIO * median(turn[1:]))


def consecutive(frames):
    """``frames`` (N,) ascending as a slice where they are consecutive (indexing then copies
    nothing it need not), else as they are."""
    frames = np.asarray(frames)
    if frames.size and frames[-1] - frames[0] == frames.size - 1:
        return slice(int(frames[0]), int(frames[-1]) + 1)
    return frames


def gather(a, rows, columns):
    """``a[rows][:, columns]`` of ``a`` (F, J, D) float64 (``rows`` a slice, as from ``consecutive``, or
    (N,) indices; ``columns`` (K,)), copying only the cells wanted: consecutive rows by numpy's
    ``take`` (a copy of a few columns of a block of rows runs at memory speed), others in one pass
    (``kernels.pose.take``: numpy's indexing of both axes, or of one then the other, cost two
    copies or 2-D fancy indexing)."""
    rows = rows if isinstance(rows, slice) else consecutive(rows)
    if isinstance(rows, slice):
        return np.take(a[rows], columns, axis=1)
    columns = np.asarray(columns, np.int64)
    out = np.empty((rows.size, columns.size, a.shape[2]))
    kernels.take(out, a, rows.astype(np.int64, copy=False), columns)
    return out


class WorkingPose:
    """The pose of ``motion`` under edit. ``positions`` (F, J, 3) and ``rotations`` (F, J, 4)
    are the world pose, ``local_rot`` (F, J, 4) each joint's rotation in its parent's frame and
    ``translations`` (F, M, 3) the translations of the M joints with position channels
    (``movers``; the others' are their OFFSETs); ``source`` the unedited motion's FK;
    ``rot_changed`` (F, J) the cells whose rotation changed (those written), ``turned`` (F, J)
    every cell given one."""

    def __init__(self, motion):
        sk = motion.skeleton
        n = motion.n_frames
        self.motion = motion
        self.skeleton = sk
        self.movers = (sk.pos_cols >= 0).any(1).nonzero()[0]
        self.moving = np.full(sk.n_joints, -1, np.int64)
        self.moving[self.movers] = np.arange(self.movers.size)
        self.local_rot, self.translations = np.empty((n, sk.n_joints, 4)), np.empty((n, self.movers.size, 3))
        self.positions, self.rotations = np.empty((n, sk.n_joints, 3)), np.empty((n, sk.n_joints, 4))
        source = np.empty_like(self.positions), np.empty_like(self.rotations)
        working_pose(self.positions, self.rotations, self.local_rot, self.translations, *source,
                     np.ascontiguousarray(motion.channels), sk.layout, self.movers, self.moving)
        self.rot_changed = np.zeros(self.local_rot.shape[:2], bool)
        self.turned = np.zeros(self.local_rot.shape[:2], bool)  # (every cell given a rotation, changed or not)
        self.pos_changed = np.zeros(self.translations.shape[:2], bool)
        self.parents = sk.parents.astype(np.int32)
        self._subtrees = {}
        self._none = np.zeros(0, np.int64)
        self.source = WorldPose(*source, np.arange(sk.n_joints), np.arange(n), tuple(sk.names))

    @property
    def n_frames(self):
        return self.motion.n_frames

    @property
    def frame_time(self):
        return self.motion.frame_time

    def subtree(self, joints):
        """(K,) int64: ascending indices of ``joints`` and every joint under them (kept for each set asked)."""
        joints = np.atleast_1d(np.asarray(joints, np.int64))
        key = joints.tobytes()
        if key not in self._subtrees:
            self._subtrees[key] = self.skeleton.subtrees[joints].any(0).nonzero()[0].astype(np.int64)
        return self._subtrees[key]

    def at(self, frames):
        """The world pose at ``frames`` (N,) as a ``WorldPose`` of all joints (copies)."""
        return WorldPose(self.positions[frames], self.rotations[frames], np.arange(self.skeleton.n_joints), frames,
                         tuple(self.skeleton.names))

    def set_rotations(self, frames, joints, local, refresh=True):
        """Give ``joints`` (K,) the local rotations ``local`` (N, K, 4) at ``frames`` (N,), and
        bring the world pose of them and their subtrees up to date (``refresh`` False: not yet,
        for trials read in local rotations only; ``refresh`` them before the world pose is read)."""
        frames, joints = np.asarray(frames, np.int64), np.asarray(joints, np.int64)
        if not frames.size or not joints.size:
            return
        kernels.set_local(self.positions, self.rotations, self.local_rot, self.rot_changed, self.turned, self.skeleton.layout,
                          self.translations, self.moving, frames, joints, np.ascontiguousarray(local, np.float64), SAME,
                          self.subtree(joints) if refresh else self._none)

    def translate(self, joint, frames, delta):
        """Move ``joint`` (one with position channels) by ``delta`` (N, 3) world units at
        ``frames`` (N,) (through its translation in its parent's frame), its subtree with it."""
        frames = np.asarray(frames, np.int64)
        p = self.parents[joint]
        if p >= 0:
            delta = quat_rotate(quat_conj(self.rotations[frames, p]), delta)
        kernels.translate(self.positions, self.rotations, self.translations, self.pos_changed, self.skeleton.layout, self.moving,
                          frames, int(self.moving[joint]), np.ascontiguousarray(delta, np.float64),
                          self.subtree([joint]))

    def refresh(self, frames, joints):
        """Recompute the world pose of ``joints`` and their subtrees at ``frames``."""
        forward_kinematics_local(self.positions, self.rotations, self.skeleton.layout, self.translations, self.moving,
                                 self.local_rot, np.ascontiguousarray(frames, np.int64), self.subtree(joints))

    def preview(self, frames, joints, local):
        """``(positions (N, J, 3), rotations (N, J, 4))``: the world pose at ``frames`` were
        ``joints`` given ``local`` (N, K, 4); nothing is changed."""
        frames = np.asarray(frames, np.int64)
        n = frames.size
        rows = np.arange(n)
        pos, rot = self.positions[frames], self.rotations[frames]
        local_rot, translations = self.local_rot[frames], self.translations[frames]
        local_rot[:, joints] = local
        forward_kinematics_local(pos, rot, self.skeleton.layout, translations, self.moving, local_rot, rows,
                                 self.subtree(joints))
        return pos, rot

    def to_motion(self):
        """The edited ``Motion``: the source's channels with the changed cells rewritten."""
        sk, source = self.skeleton, self.motion
        channels = source.channels.copy()
        changed = self.rot_changed.any(0)
        short = changed & (sk.rot_cols < 0).any(1)
        if short.any():
            raise ValueError(f"joints {[sk.names[j] for j in np.flatnonzero(short)]} have fewer than three rotation channels and "
                             "cannot be re-posed")
        if changed.any():
            write_nearest_euler(channels, self.local_rot, self.rot_changed, sk.rot_cols, sk.rot_axes)
        kernels.write_translations(channels, self.translations, self.pos_changed, sk.pos_cols[self.movers])
        return source.with_channels(channels)
